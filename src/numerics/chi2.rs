//! The chi-square distribution's upper tail, for p-values of goodness of
//! fit: P(chi2_nu > x) = Q(nu / 2, x / 2), the regularised upper incomplete
//! gamma function, by its series below a + 1 and its continued fraction
//! above (Numerical Recipes, 3rd ed., section 6.2; relative accuracy about
//! 1e-14), with ln Gamma by the Lanczos approximation (g = 7, 9 terms).

/// ln Gamma(x) for x > 0.
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Gamma(x) Gamma(1 - x) = pi / sin(pi x).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + G + 0.5;
    let mut a = C[0];
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Q(a, x), the regularised upper incomplete gamma function, a > 0, x >= 0.
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let lead = (-x + a * x.ln() - ln_gamma(a)).exp();
    if x < a + 1.0 {
        // P by its series; Q = 1 - P.
        let (mut sum, mut term, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (1.0 - sum * lead).max(0.0)
    } else {
        // Q by the continued fraction (modified Lentz).
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (lead * h).clamp(0.0, 1.0)
    }
}

/// P(chi2 with `dof` degrees of freedom > x).
pub fn chi2_sf(x: f64, dof: f64) -> f64 {
    gamma_q(0.5 * dof, 0.5 * x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_known_values() {
        // ln Gamma at integers and halves.
        assert!((ln_gamma(1.0)).abs() < 1e-14);
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-14);
        // chi2 with 2 dof is exponential: P(> x) = exp(-x / 2).
        for x in [0.1, 1.0, 5.0, 30.0] {
            assert!(
                (chi2_sf(x, 2.0) / (-0.5 * x).exp() - 1.0).abs() < 1e-12,
                "{x}"
            );
        }
        // Tabulated quantiles: P(chi2_1 > 3.841459) = 0.05, P(chi2_10 > 18.307038) = 0.05,
        // P(chi2_30 > 50.892181) = 0.01, P(chi2_100 > 124.342113) = 0.05.
        for (x, nu, p) in [
            (3.841_458_820_694_124, 1.0, 0.05),
            (18.307_038_053_275_146, 10.0, 0.05),
            (50.892_181_311_517_77, 30.0, 0.01),
            (124.342_113_404_201_6, 100.0, 0.05),
        ] {
            let q = chi2_sf(x, nu);
            assert!((q / p - 1.0).abs() < 1e-9, "{x} {nu}: {q}");
        }
        assert_eq!(chi2_sf(0.0, 3.0), 1.0);
        assert!(chi2_sf(1e4, 10.0) < 1e-300 || chi2_sf(1e4, 10.0) == 0.0);
    }
}
