//! The centre of the zone for a law mu(theta) (issue 44): Unger's
//! minimum-torque principle generalised, against Unger's constant-mu
//! solver, the Euler-Lagrange expression by nested AD, and Legendre's
//! condition.

use shearfree::expr::Expr;
use shearfree::studies::centre::{euler_lagrange, solve, AngleLaw};
use shearfree::studies::unger::{self, UngerError, UngerOptions};

pub(crate) fn law(src: &str) -> AngleLaw {
    AngleLaw::new(
        Expr::parse(src, &["theta"], &Default::default()).unwrap(),
        vec![],
    )
    .unwrap()
}

/// Constant mu: the generalised solver (g, g', g'' by AD) gives Unger's
/// curve (eq:alpha written by hand) to 1e-9 Rs, and mu times its torque.
#[test]
fn constant_mu_reproduces_unger_s_centre_curve() {
    let opt = UngerOptions::default();
    for h in [0.2, 0.45, 0.6] {
        let u = unger::solve(h, 1.0, &opt).unwrap();
        let c = solve(&law("0.4"), h, 1.0, &opt).unwrap();
        assert!((c.rc - u.rc).abs() < 1e-9, "H {h}: {} vs {}", c.rc, u.rc);
        assert_eq!(c.curve.len(), u.curve.len());
        for (a, b) in c.curve.iter().zip(&u.curve) {
            assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-9);
        }
        assert!((c.torque - 0.4 * u.torque).abs() < 1e-9 * u.torque);
        assert!(c.surface_angle.abs() < 1e-15);
    }
}

/// The solver's curve makes the Euler-Lagrange expression of the torque
/// Lagrangian, by nested AD on L itself, vanish: r'' from central
/// differences of the solver's slopes, so the check does not reuse the
/// solver's form of the equation.
#[test]
fn the_centre_curve_is_stationary_for_the_torque_of_its_law() {
    let opt = UngerOptions {
        samples: 4001,
        ..UngerOptions::default()
    };
    let l = law("0.4*(1 - 0.3*theta^2/2) + 0.02*theta");
    let h = 0.3;
    let c = solve(&l, h, 1.0, &opt).unwrap();
    let unger_law = law("0.4");
    let (mut worst, mut other) = (0.0f64, 0.0f64);
    for i in 1..c.curve.len() - 1 {
        let z = c.curve[i][0];
        if z > 0.9 * h {
            break;
        }
        let (zl, zr) = (c.curve[i - 1][0], c.curve[i + 1][0]);
        let pp = (c.slope[i + 1] - c.slope[i - 1]) / (zr - zl);
        let el = euler_lagrange(&l, z, [c.curve[i][1], c.slope[i], pp], h);
        // Scale: the size of the terms, (H - z) r^2 mu r''.
        let scale = (h - z) * c.curve[i][1].powi(2) * 0.4 * pp.abs().max(1.0);
        worst = worst.max(el.abs() / scale);
        let el_u = euler_lagrange(&unger_law, z, [c.curve[i][1], c.slope[i], pp], h);
        other = other.max(el_u.abs() / scale);
    }
    assert!(worst < 1e-6, "EL residual {worst:e}");
    // The same curve is far from stationary for constant mu.
    assert!(other > 1e-2, "constant-mu EL residual {other:e}");
    // The law is odd in part: the curve meets the surface at a tilt where
    // d(mu/cos)/d tan = 0, not vertically.
    assert!(c.surface_angle.abs() > 1e-3);
}

/// Legendre's condition: mu0 (1 - q theta^2/2) has mu + mu'' = mu0 (1 - q)
/// at theta = 0, so for q >= 1 there is no smooth minimiser; for q < 1
/// there is, and a positive q moves the surface radius away from Unger's.
#[test]
fn legendre_condition_decides_whether_a_centre_exists() {
    let opt = UngerOptions::default();
    for q in [1.0, 1.5, 3.0] {
        match solve(&law(&format!("0.4*(1 - {q}*theta^2/2)")), 0.4, 1.0, &opt) {
            Err(UngerError::NoMinimum { theta, margin }) => {
                assert!(
                    theta.abs() < 1e-12 && margin <= 0.0,
                    "q {q}: {theta} {margin}"
                )
            }
            other => panic!("q {q}: expected NoMinimum, got {other:?}"),
        }
    }
    // A friction falling with |theta| favours steeper sheets: the centre
    // moves further in than Unger's, the more so the larger q.
    let u = unger::solve(0.3, 1.0, &opt).unwrap();
    let mut last = u.rc;
    for q in [0.1, 0.3, 0.5] {
        let c = solve(&law(&format!("0.4*(1 - {q}*theta^2/2)")), 0.3, 1.0, &opt).unwrap();
        assert!(c.legendre_margin > 0.0);
        assert!(c.rc < last - 1e-3, "q {q}: Rc {} after {last}", c.rc);
        last = c.rc;
    }
}

fn template() -> AngleLaw {
    let e = Expr::parse(
        "0.4*(1 - q*theta^2/2)",
        &["theta", "q"],
        &Default::default(),
    )
    .unwrap();
    AngleLaw::new(e, vec![0.0]).unwrap()
}

/// Synthetic surface radii from a known q with Gaussian noise of a stated
/// size: the fit recovers q within its error, chi2/dof is of order 1, and
/// the fitted alpha is 1/(1+q).
#[test]
fn the_fit_recovers_a_known_q_from_noisy_surface_radii() {
    use shearfree::studies::rc_fit::{fit_centre, RcTarget};
    let opt = UngerOptions::default();
    let ratios: Vec<f64> = (0..11).map(|i| 0.1 + 0.04 * i as f64).collect();
    let truth = template().with_values(&[0.3]);
    let blank = RcTarget::Surface {
        ratios: ratios.clone(),
        rc: vec![0.0; 11],
        std: None,
    };
    let exact = blank.predict(&truth, &opt).unwrap();
    // Exact data: q to the finite differences' accuracy.
    let t = RcTarget::Surface {
        ratios: ratios.clone(),
        rc: exact.clone(),
        std: Some(vec![1e-3; 11]),
    };
    let f = fit_centre(&template(), &["q".into()], &[0.0], &t, &opt).unwrap();
    assert!((f.parameters[0].value - 0.3).abs() < 1e-6, "{f:?}");
    // One noisy draw (fixed normal deviates, sigma = 2e-3).
    let z = [0.3, -1.2, 0.8, 1.5, -0.4, -0.9, 0.1, 2.0, -1.6, 0.6, -0.2];
    let rc: Vec<f64> = exact.iter().zip(z).map(|(v, z)| v + 2e-3 * z).collect();
    let t = RcTarget::Surface {
        ratios,
        rc,
        std: Some(vec![2e-3; 11]),
    };
    let f = fit_centre(&template(), &["q".into()], &[0.0], &t, &opt).unwrap();
    let p = &f.parameters[0];
    assert!(f.converged && !f.errors_from_misfit);
    assert!(
        (p.value - 0.3).abs() < 3.0 * p.std,
        "{} +/- {}",
        p.value,
        p.std
    );
    assert!(p.std > 1e-4 && p.std < 1e-2, "{}", p.std);
    let chi2 = f.chi2_per_dof.unwrap();
    assert!(chi2 > 0.2 && chi2 < 3.0, "{chi2}");
    assert!((f.alpha[0] - 1.0 / (1.0 + p.value)).abs() < 1e-12);
}

/// Fenistein's law: the centre wants a small positive q (its Rc moves in
/// faster than Unger's at large H), far from the q >= 1 that the width
/// exponents 0.2-0.5 need; without errors the error is the misfit's.
#[test]
fn fenistein_s_law_wants_a_small_q() {
    use shearfree::studies::rc_fit::{fenistein_target, fit_centre};
    let f = fit_centre(
        &template(),
        &["q".into()],
        &[0.0],
        &fenistein_target(),
        &UngerOptions::default(),
    )
    .unwrap();
    let q = f.parameters[0].value;
    assert!(f.converged && f.errors_from_misfit && f.chi2_per_dof.is_none());
    assert!(q > 0.05 && q < 0.2, "{q}");
    assert!(f.rms > 1e-3 && f.rms < 1e-2, "{}", f.rms);
    assert!(f.alpha[0] > 0.8);
}

/// An overall factor of mu does not move the centre: a fit that frees it
/// is refused, naming it, instead of returning an arbitrary value.
#[test]
fn the_fit_refuses_a_parameter_the_centre_cannot_see() {
    use shearfree::studies::rc_fit::{fenistein_target, fit_centre};
    let e = Expr::parse(
        "m*(1 - q*theta^2/2)",
        &["theta", "q", "m"],
        &Default::default(),
    )
    .unwrap();
    let law = AngleLaw::new(e, vec![0.0, 0.4]).unwrap();
    let names = ["q".to_string(), "m".to_string()];
    let err = fit_centre(
        &law,
        &names,
        &[0.0, 0.4],
        &fenistein_target(),
        &UngerOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("do not determine `m`"), "{err}");
}

/// A law that is not even in theta tilts the sheet at the surface: the
/// centre starts where g'(p_H) = 0, i.e. tan(theta_H) = -mu'(theta_H) /
/// mu(theta_H), which bisection on the closed form gives independently of
/// the solver's Newton on AD derivatives.
#[test]
fn a_tilted_law_starts_the_centre_at_its_own_surface_angle() {
    let mu = |t: f64| 0.4 - 0.04 * t * t + 0.04 * t;
    let dmu = |t: f64| -0.08 * t + 0.04;
    let f = |t: f64| t.tan() * mu(t) + dmu(t);
    let (mut lo, mut hi) = (-0.5, 0.0);
    assert!(f(lo) < 0.0 && f(hi) > 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let c = solve(
        &law("0.4*(1 - 0.1*theta^2) + 0.04*theta"),
        0.3,
        1.0,
        &UngerOptions::default(),
    )
    .unwrap();
    assert!(
        (c.surface_angle - lo).abs() < 1e-12,
        "surface angle {} against {lo}",
        c.surface_angle
    );
    assert!(lo < -0.1, "the tilt {lo} is not a first Newton step");
}

/// The fit's Jacobian by AD through the shooting problem equals central
/// differences of re-solved centres (step 1e-5) to 1e-6 (3e-8 measured), for
/// surface radii and for a centre inside one cell, with two parameters;
/// at the slit, where r(0) = Rs whatever the law, the curve's derivative
/// vanishes.
#[test]
fn the_centre_s_ad_sensitivities_equal_differences_of_re_solved_centres() {
    use shearfree::studies::centre::sensitivity;
    use shearfree::studies::rc_fit::RcTarget;
    let law = AngleLaw::new(
        Expr::parse(
            "0.4*(1 - q*theta^2/2) + b*theta",
            &["theta", "q", "b"],
            &Default::default(),
        )
        .unwrap(),
        vec![0.3, 0.02],
    )
    .unwrap();
    let opt = UngerOptions::default();
    let targets = [
        RcTarget::Surface {
            ratios: vec![0.1, 0.2, 0.35],
            rc: vec![0.0; 3],
            std: None,
        },
        RcTarget::Curve {
            height: 0.4,
            rs: 1.0,
            z: vec![0.05, 0.2, 0.35, 0.4],
            rc: vec![0.0; 4],
            std: None,
        },
    ];
    for t in &targets {
        let j = t.jacobian(&law, &opt).unwrap();
        for c in 0..2 {
            let h = 1e-5;
            let (mut a, mut b) = (law.values().to_vec(), law.values().to_vec());
            a[c] += h;
            b[c] -= h;
            let pa = t.predict(&law.with_values(&a), &opt).unwrap();
            let pb = t.predict(&law.with_values(&b), &opt).unwrap();
            for i in 0..pa.len() {
                let fd = (pa[i] - pb[i]) / (2.0 * h);
                assert!(
                    (j[(i, c)] - fd).abs() <= 1e-6 * fd.abs().max(1e-2),
                    "{t:?} row {i} col {c}: AD {} FD {fd}",
                    j[(i, c)]
                );
            }
        }
    }
    let c = solve(&law, 0.4, 1.0, &opt).unwrap();
    let s = sensitivity(&law, &c, &opt).unwrap();
    for k in 0..2 {
        assert!(s.curve[k][0].abs() < 1e-7, "{}", s.curve[k][0]);
        assert_eq!(*s.curve[k].last().unwrap(), s.rc[k]);
        assert!(s.rc[k].abs() > 1e-3);
    }
}
