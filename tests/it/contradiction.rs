//! The constant-mu contradiction: the power-law family scan, the planar
//! tension test, and eq:27 itself.

use crate::common;
use common::*;
use shearfree::expr::Params;
use shearfree::kernel::residual::residual_at;
use shearfree::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use shearfree::model::geometry::Geometry::Planar;
use shearfree::studies::family_scan::{family_scan, ScanOptions};
use shearfree::studies::tension::{tension_test, DEFAULT_AMPLITUDES};

#[test]
fn family_scan_recovers_alpha_minus_two_and_flags_zero_and_one() {
    let res = family_scan(
        &[0.0, 0.2, 0.3, 0.4, 0.5, 1.0],
        &ScanOptions::default(),
        0.4,
    )
    .unwrap();
    for r in &res {
        let fit = r.fitted_exponent.expect("linear regime");
        assert_eq!(r.regime, "linear");
        assert!(r.max_slope_perturbation <= 0.1);
        // The fit range is near the bottom.
        assert!(r.fit_range[1] <= 0.02 * 0.6 && r.fit_range[1] / r.fit_range[0] >= 10.0);
        if r.alpha == 0.0 || r.alpha == 1.0 {
            assert_eq!(r.leading_order_vanishes, Some(true), "alpha {}", r.alpha);
            assert!(
                fit.abs() < 0.05,
                "alpha {}: residual exponent {fit}",
                r.alpha
            );
        } else {
            assert_eq!(r.leading_order_vanishes, Some(false), "alpha {}", r.alpha);
            assert!(
                (fit - (r.alpha - 2.0)).abs() < 0.05,
                "alpha {}: {fit}",
                r.alpha
            );
        }
    }
}

#[test]
fn large_amplitude_is_detected_as_nonlinear() {
    let opt = ScanOptions {
        amplitude: Some(0.5),
        ..ScanOptions::default()
    };
    let res = family_scan(&[0.3], &opt, 0.4).unwrap();
    assert_eq!(res[0].regime, "nonlinear");
    assert_eq!(res[0].fitted_exponent, None);
}

#[test]
fn tension_for_upward_bending_sheets() {
    for alpha in [0.2, 0.4, 0.5, 0.7, 0.9] {
        let t = tension_test(alpha, 1.0, 1.0, &DEFAULT_AMPLITUDES, 19).unwrap();
        assert_eq!(t.negative_fraction, Some(1.0), "alpha {alpha}");
        assert!(t.max_required_pp.unwrap() < 0.0);
        assert_eq!(t.points, 2 * DEFAULT_AMPLITUDES.len() * 19);
    }
    for alpha in [1.5, 2.0, 3.0] {
        let t = tension_test(alpha, 1.0, 1.0, &DEFAULT_AMPLITUDES, 19).unwrap();
        assert_eq!(t.negative_fraction, Some(0.0), "alpha {alpha}");
        assert!(t.min_required_pp.unwrap() > 0.0);
    }
    let straight = tension_test(1.0, 1.0, 1.0, &DEFAULT_AMPLITUDES, 19).unwrap();
    assert_eq!(straight.negative_fraction, None);
    assert_eq!(straight.straight, 2 * DEFAULT_AMPLITUDES.len() * 19);
}

#[test]
fn eq_27_follows_from_the_e2_and_e3_balances() {
    // For constant mu, mu R3 - R2 = mu (rho g sin(theta) - P' kappa1) for any P, P'
    // fields: so R2 = R3 = 0 forces P' kappa1 = rho g sin(theta).
    let mut rng = Rng(4);
    let fol = foliation("family", "A*z^0.5 + 0.1*A^2", Planar);
    for _ in 0..40 {
        let mu = rng.uniform(0.1, 0.8);
        let nu = rng.uniform(0.5, 1.5);
        let (mu_s, nu_s) = (format!("{mu}"), format!("{nu}"));
        let law = LawFormulas {
            mu: &mu_s,
            nu: &nu_s,
            pressure: "2 - z + 0.3*x*z",
        };
        let body = BodyForce {
            rho_g: 1.3,
            incline: 0.0,
        };
        let l = Constitutive::from_formulas(Planar, law, 1.0, body, &Params::new()).unwrap();
        let (x, z) = (rng.uniform(0.05, 0.5), rng.uniform(0.05, 0.9));
        let v = residual_at(Planar, &fol, &l, x, z).unwrap();
        let pp = v.stress[0];
        let lhs = mu * v.residual[2] - v.residual[1];
        let rhs = mu * (1.3 * v.theta.sin() - pp * v.kappa1);
        assert!((lhs - rhs).abs() < 1e-13, "{lhs} vs {rhs}");
    }
}

#[test]
fn family_scan_snapshot() {
    let res = family_scan(&[0.0, 0.3, 0.5, 1.0], &ScanOptions::default(), 0.4).unwrap();
    let mut v = serde_json::to_value(&res).unwrap();
    for r in v.as_array_mut().unwrap() {
        r.as_object_mut().unwrap().remove("curves");
    }
    round_json(&mut v, 3);
    snapshot_settings().bind(|| insta::assert_json_snapshot!("family_scan", v));
}
