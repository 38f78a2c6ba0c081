//! Unger's centre curve: convergence, small-H asymptotics, the singular
//! surface, the Euler-Lagrange equivalence and the no-band case.

use crate::common;
use common::*;
use num_dual::DualNum;
use shearfree::studies::unger::{self, Curve, UngerError, UngerOptions};

fn solve(h: f64, tol: f64) -> unger::UngerSolution {
    unger::solve(
        h,
        1.0,
        &UngerOptions {
            tol,
            ..Default::default()
        },
    )
    .unwrap()
}

#[test]
fn converges_under_tolerance_refinement() {
    let rcs: Vec<f64> = [1e-6, 1e-8, 1e-10, 1e-12]
        .iter()
        .map(|&t| solve(0.6, t).rc)
        .collect();
    let diffs: Vec<f64> = rcs.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    assert!(diffs[2] < 1e-9, "{diffs:?}");
    assert!(diffs[1] < 1e-7, "{diffs:?}");
    assert!(diffs[2] <= diffs[0], "no convergence: {diffs:?}");
    // The series start does not matter either.
    let a = unger::solve(
        0.6,
        1.0,
        &UngerOptions {
            series_start: 1e-3,
            ..Default::default()
        },
    )
    .unwrap();
    let b = unger::solve(
        0.6,
        1.0,
        &UngerOptions {
            series_start: 1e-5,
            ..Default::default()
        },
    )
    .unwrap();
    assert!((a.rc - b.rc).abs() < 1e-9);
}

#[test]
fn small_height_limit() {
    // For H << Rs the curve is r = Rc + (H - z)^2/(2 Rc) to leading order, so
    // Rs = Rc + H^2/(2 Rc) and 1 - Rc/Rs -> (H/Rs)^2 / 2.
    for h in [0.002, 0.01, 0.03] {
        let s = solve(h, 1e-12);
        let shift = 1.0 - s.rc;
        let rel = (shift / (h * h / 2.0) - 1.0).abs();
        assert!(
            rel < h * h,
            "H = {h}: 1 - Rc = {shift:e}, H^2/2 = {:e}",
            h * h / 2.0
        );
    }
}

#[test]
fn naive_integration_into_the_surface_fails() {
    // Shooting upward from the bottom with the exact slope r'(0) and RK4: the
    // last step evaluates r'/(H - z) at z = H, a 0/0: the slope there is garbage
    // (NaN or infinite) although the true curve is flat there.
    let s = solve(0.6, 1e-12);
    // The same integrator is sound below the surface: shot to the solver's
    // nodes up to 0.9 H, it lands on them. So what fails at the surface is
    // the singular point, not the integration.
    let mut compared = 0;
    for (c, p) in s.curve.iter().zip(&s.slope) {
        let [z, r] = *c;
        if z <= 0.0 || z > 0.9 * s.height {
            continue;
        }
        let (rn, pn) = unger::naive_shot(s.height, s.rs, s.slope_at_bottom, z, 1000);
        assert!(
            (rn - r).abs() < 1e-10 && (pn - p).abs() < 1e-10,
            "z = {z}: naive ({rn}, {pn}), solver ({r}, {p})"
        );
        compared += 1;
    }
    assert!(compared >= 5, "{compared} nodes compared");
    let naive = unger::naive_slope_at_surface(0.6, 1.0, s.slope_at_bottom, 1000);
    assert!(
        !naive.is_finite() || naive.abs() > 1.0,
        "naive slope at the surface {naive}"
    );
    // The series start gives a regular curve, flat at the surface.
    let last = s.slope.last().copied().unwrap();
    assert!(last.abs() < 1e-12);
}

#[test]
fn no_band_for_deep_layers_is_reported() {
    for h in [0.8, 1.0, 2.0] {
        let e = unger::solve(h, 1.0, &UngerOptions::default()).unwrap_err();
        assert!(matches!(e, UngerError::NoBand { .. }), "{e:?}");
    }
    assert!(matches!(
        unger::solve(-1.0, 1.0, &UngerOptions::default()),
        Err(UngerError::Input(_))
    ));
}

/// A random smooth trial curve r(z) = c0 + c1 z + c2 z^2 + c3 sin(c4 z).
struct Trial([f64; 5]);

impl Curve for Trial {
    fn r<D: DualNum<Primitive = f64> + Copy>(&self, z: D) -> D {
        let c = self.0;
        z * z * c[2] + z * c[1] + c[0] + (z * c[4]).sin() * c[3]
    }
}

#[test]
fn euler_lagrange_of_the_torque_is_eq_alpha() {
    let mut rng = Rng(21);
    let h = 0.7;
    for _ in 0..200 {
        let trial = Trial([
            rng.uniform(0.5, 1.5),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-0.2, 0.2),
            rng.uniform(0.5, 5.0),
        ]);
        let z = rng.uniform(0.0, 0.95 * h);
        let el = unger::euler_lagrange(&trial, z, h);
        let ode = unger::alpha_residual(&trial, z, h);
        let c = trial.r(num_dual::Dual64::from_re(z).derivative());
        let factor = unger::euler_lagrange_factor(z, c.re, c.eps, h);
        assert!(
            (el * factor - ode).abs() <= 1e-12 * (1.0 + ode.abs()),
            "EL*factor {} vs {ode}",
            el * factor
        );
    }
}

#[test]
fn sweep_snapshot() {
    let rows: Vec<serde_json::Value> = [0.1, 0.3, 0.5, 0.7, 0.9]
        .iter()
        .map(|&h| match unger::solve(h, 1.0, &UngerOptions::default()) {
            Ok(s) => {
                serde_json::json!({"height": h, "rc": s.rc, "slope_at_bottom": s.slope_at_bottom,
                "torque": s.torque, "fenistein_rc": unger::fenistein_rc(h, 1.0)})
            }
            Err(e) => serde_json::json!({"height": h, "error": e.to_string()}),
        })
        .collect();
    let mut v = serde_json::Value::Array(rows);
    round_json(&mut v, 6);
    snapshot_settings().bind(|| insta::assert_json_snapshot!("unger_sweep", v));
}

/// Just below the fold both roots lie between two scan samples (issue 11,
/// item 5): the sampled minimum of r(0) - Rs is bracketed and minimised, and
/// the two roots found on either side (oracle: R_c = 0.39014 and 0.39504,
/// min gap -5.636e-6).
#[test]
fn roots_between_two_samples_near_the_fold_are_found() {
    let s = solve(0.742675, 1e-11);
    let mut rcs: Vec<f64> = s.other_roots.iter().map(|r| r[0]).collect();
    rcs.push(s.rc);
    rcs.sort_by(f64::total_cmp);
    assert_eq!(rcs.len(), 2, "{rcs:?}");
    assert!((rcs[0] - 0.39014).abs() < 5e-5, "{rcs:?}");
    assert!((rcs[1] - 0.39504).abs() < 5e-5, "{rcs:?}");
    let (_, gap) = unger::min_gap(0.742675, 1.0, &UngerOptions::default()).unwrap();
    assert!((gap + 5.636e-6).abs() < 0.01e-6, "min gap {gap:e}");
}

/// The largest H/Rs with an open band, by the oracle 0.7426792.
#[test]
fn open_band_limit_matches_the_oracle() {
    let h = unger::open_band_limit(1.0, &UngerOptions::default()).unwrap();
    assert!((h - 0.7426792).abs() < 1e-6, "limit {h}");
    // On either side of it, the solver agrees with the limit.
    assert!(unger::solve(h - 2e-7, 1.0, &UngerOptions::default()).is_ok());
    assert!(matches!(
        unger::solve(h + 2e-7, 1.0, &UngerOptions::default()),
        Err(UngerError::NoBand { .. })
    ));
}

/// The limit is a ratio: the same H/Rs for Rs = 2 (a mutant that divided
/// the trial H/Rs by Rs instead of multiplying went unnoticed with Rs = 1).
#[test]
fn open_band_limit_is_a_ratio_to_rs() {
    let h = unger::open_band_limit(2.0, &UngerOptions::default()).unwrap();
    assert!((h - 0.7426792).abs() < 1e-6, "limit {h} for Rs = 2");
}

/// The no-band report names H/Rs, also for Rs != 1 (a mutant that
/// multiplied by Rs, or took the remainder, went unnoticed with Rs = 1).
#[test]
fn the_no_band_report_gives_h_over_rs() {
    for (h, rs) in [(1.6, 2.0), (3.0, 1.5)] {
        match unger::solve(h, rs, &UngerOptions::default()) {
            Err(UngerError::NoBand { ratio, min_gap }) => {
                assert_eq!(ratio, h / rs);
                assert!(min_gap > 0.0, "{min_gap}");
            }
            other => panic!("H = {h}, Rs = {rs}: {other:?}"),
        }
    }
}

/// The inputs' boundary values are refused, each naming its quantity: H
/// and Rs must be positive, the tolerance must lie in (0, 1e-2).
#[test]
fn the_inputs_refuse_their_boundary_values() {
    let with_tol = |tol: f64| UngerOptions {
        tol,
        ..Default::default()
    };
    for (h, rs, tol, quantity) in [
        (0.0, 1.0, 1e-10, "height"),
        (0.5, 0.0, 1e-10, "rs"),
        (0.5, 1.0, 0.0, "tol"),
        (0.5, 1.0, 1e-2, "tol"),
        (0.5, 1.0, 0.5, "tol"),
    ] {
        match unger::solve(h, rs, &with_tol(tol)) {
            Err(UngerError::Input(e)) => assert_eq!(e.quantity(), Some(quantity), "{e}"),
            other => panic!("H = {h}, Rs = {rs}, tol = {tol}: {other:?}"),
        }
    }
    // Just inside: accepted.
    assert!(unger::solve(0.5, 1.0, &with_tol(0.99e-2)).is_ok());
}

#[test]
fn the_centre_curve_integrates_from_node_to_node_to_the_solvers_accuracy() {
    // CenterCurve::state runs RK4 (steps of H/1e4) from the node below z.
    // Just below the next node it must land on that node, as the adaptive
    // solver stored it: r(z1 - d) = r1 - r'(z1) d and r'(z1 - d) = r'(z1) -
    // r''(z1) d, to O(d^2) with d = 1e-9.
    let sol = solve(0.6, 1e-12);
    let centre = unger::CenterCurve::new(&sol);
    let d = 1e-9;
    let (mut worst, mut compared) = (0.0f64, 0);
    // The last node is the surface itself, where eq:alpha is 0/0.
    for k in 0..sol.curve.len() - 2 {
        let [z1, r1] = sol.curve[k + 1];
        let p1 = sol.slope[k + 1];
        if z1 - d <= sol.curve[k][0] {
            continue;
        }
        let (r, p) = centre.state(z1 - d);
        let r2 = unger::alpha_rhs(z1, r1, p1, sol.height);
        // (f64::max drops a NaN: check first)
        assert!(
            r.is_finite() && p.is_finite(),
            "state at {}: ({r}, {p})",
            z1 - d
        );
        worst = worst
            .max((r - (r1 - p1 * d)).abs())
            .max((p - (p1 - r2 * d)).abs());
        compared += 1;
    }
    assert!(compared > 10, "{compared} nodes compared");
    assert!(worst < 1e-12, "worst {worst:e}");
    eprintln!("centre curve node to node: worst {worst:e}");
}

#[test]
fn the_centre_curves_derivatives_are_those_of_its_values() {
    // r0 as a truncated Taylor series: r0' = state's slope, r0'' = eq:alpha,
    // r0''' by AD of eq:alpha's right-hand side. Each must be the central
    // difference of the one below it (h = 1e-4 H: O(h^2) ~ 1e-8 relative).
    let sol = solve(0.6, 1e-12);
    let centre = unger::CenterCurve::new(&sol);
    let jet = |z: f64| centre.r(num_dual::Dual3_64::new(z, 1.0, 0.0, 0.0));
    let h = 1e-4 * sol.height;
    for z in [0.05, 0.2, 0.35, 0.5] {
        let (m, c, p) = (jet(z - h), jet(z), jet(z + h));
        assert_eq!(c.re, centre.state(z).0);
        let diffs = [
            (c.v1, (p.re - m.re) / (2.0 * h)),
            (c.v2, (p.v1 - m.v1) / (2.0 * h)),
            (c.v3, (p.v2 - m.v2) / (2.0 * h)),
        ];
        for (k, (ad, fd)) in diffs.iter().enumerate() {
            assert!(
                (ad - fd).abs() <= 1e-6 * (1.0 + ad.abs()),
                "z = {z}, derivative {}: AD {ad:e}, difference {fd:e}",
                k + 1
            );
        }
    }
}

#[test]
fn a_chebyshev_interpolant_reproduces_a_smooth_curve_on_any_interval() {
    // On [0.2, 0.9] (not starting at 0): 20 points interpolate exp(z) to
    // rounding; its first and second derivatives by AD lose digits towards
    // the ends, as derivatives of interpolants do (worst 1.1e-12 and 2.2e-10
    // at the ends, 1e-11 and 1e-8 allowed).
    let cheb = unger::ChebyshevCurve::fit(f64::exp, 0.2, 0.9, 20);
    for z in [0.2, 0.35, 0.5, 0.77, 0.9] {
        let d = cheb.r(num_dual::Dual2_64::new(z, 1.0, 0.0));
        let e = z.exp();
        assert!(
            (d.re - e).abs() < 1e-14 * e,
            "r({z}) = {} against {e}",
            d.re
        );
        assert!(
            (d.v1 - e).abs() < 1e-11 * e,
            "r'({z}) = {} against {e}",
            d.v1
        );
        assert!(
            (d.v2 - e).abs() < 1e-8 * e,
            "r''({z}) = {} against {e}",
            d.v2
        );
    }
}
