//! Orientation-dependent friction: eq:res solves eq:30, the neglected terms
//! are O(theta^3), the exponent is 1/(1+q), and the full-equation solver
//! reduces to the small-theta one.

use crate::common;
use common::*;
use shearfree::expr::Params;
use shearfree::kernel::frame::seed2;
use shearfree::kernel::residual::residual_at;
use shearfree::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use shearfree::model::field::ScalarField;
use shearfree::model::foliation::AngleField;
use shearfree::model::geometry::Geometry::Planar;
use shearfree::studies::characteristics::CharacteristicSolver;
use shearfree::studies::small_theta::*;

#[test]
fn eq_res_solves_eq_30_to_rounding() {
    let mut rng = Rng(30);
    for _ in 0..500 {
        let q = rng.uniform(0.1, 4.0);
        let h = rng.uniform(0.5, 2.0);
        let field = ResField { q, height: h };
        let (x, z) = (rng.uniform(-0.5, 0.5) * h, rng.uniform(0.01, 0.95) * h);
        let (xd, zd) = seed2(x, z);
        let (r, scale) = eq30_residual(field.value(xd, zd), z, q, h);
        assert!(
            r.abs() <= 1e-12 * scale,
            "q {q}, ({x}, {z}): {r:e} of {scale:e}"
        );
    }
}

#[test]
fn eq_res_misses_eq_full_by_the_next_order_in_theta() {
    // At fixed z, theta is proportional to x: the eq:full residual of eq:res must
    // fall like theta^3 (the retained terms are O(theta)).
    for q in [0.5, 1.5, 3.0] {
        let field = AngleField(ResField { q, height: 1.0 });
        let mu = quadratic_mu(q).unwrap();
        for z in [0.1, 0.4, 0.7] {
            let xs = [1e-1, 3e-2, 1e-2, 3e-3];
            let mut lt = Vec::new();
            let mut lr = Vec::new();
            for x in xs {
                let (r, _) = full_residual_at(&field, &mu, 1.0, x, z).unwrap();
                let t: f64 = ResField { q, height: 1.0 }.value(x, z);
                lt.push(t.abs().ln());
                lr.push(r.abs().ln());
            }
            let slope = shearfree::studies::family_scan::fit_slope(&lt, &lr);
            assert!(
                (slope - 3.0).abs() < 0.05,
                "q {q}, z {z}: |eq:full residual| ~ theta^{slope}"
            );
        }
    }
}

#[test]
fn eq_full_is_the_e2_balance_divided_by_mu_p() {
    // With nu = 1 and hydrostatic P, eq:full is R2 / (mu P): check it on a field
    // that solves neither.
    let fol = AngleField(expr("0.3*sin(2*x) + 0.2*z*x", &["x", "z"]));
    let mu_src = "0.5*(1 - 0.8*theta^2)";
    let law = Constitutive::from_formulas(
        Planar,
        LawFormulas {
            mu: mu_src,
            nu: "1",
            pressure: "hydrostatic",
        },
        1.0,
        BodyForce {
            rho_g: 1.0,
            incline: 0.0,
        },
        &Params::new(),
    )
    .unwrap();
    let mu = expr(mu_src, &["theta"]);
    let mut rng = Rng(2);
    for _ in 0..50 {
        let (x, z) = (rng.uniform(-1.0, 1.0), rng.uniform(0.05, 0.9));
        let v = residual_at(Planar, &fol, &law, x, z).unwrap();
        let (full, _) = full_residual_at(&fol, &mu, 1.0, x, z).unwrap();
        let mu_v = v.stress[2] / v.stress[1];
        assert!((v.residual[1] / (mu_v * (1.0 - z)) - full).abs() < 1e-12 * (1.0 + full.abs()));
    }
}

#[test]
fn fitted_exponent_is_one_over_one_plus_q() {
    for q in [0.5, 1.0, 1.5, 3.0] {
        let r = small_theta_analysis(&SmallThetaOptions::new(q)).unwrap();
        let fit = r.fitted_exponent.expect("curves reach the fit range");
        assert!((fit - 1.0 / (1.0 + q)).abs() < 0.02, "q {q}: {fit}");
        // The fit range is inside the small-z, small-theta region, and reported.
        assert!(r.fit_range[1] <= 0.02 * r.height && r.fit_range[0] > 0.0);
        assert!(
            r.max_theta_in_fit <= 0.05,
            "theta up to {}",
            r.max_theta_in_fit
        );
        assert_eq!(r.curves.len(), 3);
    }
}

#[test]
fn full_solver_reduces_to_small_theta_and_solves_eq_full() {
    let q = 1.5;
    let res = ResField { q, height: 1.0 };
    let mu = quadratic_mu(q).unwrap();
    let solver = CharacteristicSolver {
        hoop: false,
        mu: mu.clone(),
        height: 1.0,
        zb: 0.01,
        boundary: res,
        tol: 1e-12,
    };
    let mut devs = Vec::new();
    for x in [1e-2, 1e-3] {
        let mut worst = 0.0f64;
        for z in [0.2, 0.5, 0.8] {
            let (jet, _) = solver.jet(x, z, x).unwrap();
            let small: f64 = res.value(x, z);
            worst = worst.max((jet.re / small - 1.0).abs());
            // Its eq:full residual, from the independent AD residual, is at the
            // integrator's tolerance.
            let (r, scale) = full_residual(jet, z, &mu, 1.0).unwrap();
            assert!(
                r.abs() <= 1e-9 * scale,
                "eq:full residual {r:e} (scale {scale:e})"
            );
        }
        devs.push(worst);
    }
    // theta 10x smaller: the relative difference falls like theta^2 (x100).
    assert!(devs[1] < devs[0] / 50.0, "{devs:?}");
    assert!(devs[1] < 1e-4, "{devs:?}");
    // With q theta^2 -> 0 by q -> 0 at fixed theta, too.
    let near = CharacteristicSolver {
        hoop: false,
        mu: quadratic_mu(1e-6).unwrap(),
        height: 1.0,
        zb: 0.01,
        boundary: ResField {
            q: 1e-6,
            height: 1.0,
        },
        tol: 1e-12,
    };
    let (jet, _) = near.jet(1e-3, 0.5, 1e-3).unwrap();
    let small: f64 = ResField {
        q: 1e-6,
        height: 1.0,
    }
    .value(1e-3, 0.5);
    assert!((jet.re / small - 1.0).abs() < 1e-4);
}

#[test]
fn breakdowns_are_reported_not_papered_over() {
    let q = 1.5;
    let res = ResField { q, height: 1.0 };
    let solver = CharacteristicSolver {
        hoop: false,
        mu: quadratic_mu(q).unwrap(),
        height: 1.0,
        zb: 0.01,
        boundary: res,
        tol: 1e-10,
    };
    use shearfree::studies::characteristics::Breakdown;
    assert!(matches!(
        solver.jet(0.01, 1.0, 0.01),
        Err(Breakdown::Surface { .. })
    ));
    assert!(matches!(
        solver.jet(0.01, 0.005, 0.01),
        Err(Breakdown::BelowData { .. })
    ));
    // x = 0.5 at mid-height is still reached (from x0 ~ 0.005); x = 2 lies beyond
    // the fan: the characteristics that would get there turn horizontal first.
    assert!(solver.jet(0.5, 0.5, 0.5).is_ok());
    assert!(matches!(
        solver.jet(2.0, 0.5, 2.0),
        Err(Breakdown::Horizontal { .. })
    ));
    let c = compare_full(
        &SmallThetaOptions::new(q),
        &quadratic_mu(q).unwrap(),
        &[0.02, 0.2],
    );
    assert!(!c.breakdowns.is_empty());
    // Curves with larger theta deviate more from the small-theta ones.
    assert!(c.curves[1].max_rel_deviation > 10.0 * c.curves[0].max_rel_deviation);
    assert!((c.fitted_exponent.unwrap() - 0.4).abs() < 0.02);
}

#[test]
fn small_theta_json_snapshot() {
    let r = small_theta_analysis(&SmallThetaOptions::new(1.5)).unwrap();
    let mut v = serde_json::json!({
        "q": r.q,
        "fitted_exponent": r.fitted_exponent,
        "expected_exponent": r.expected_exponent,
        "fit_range": r.fit_range,
        "max_theta_in_fit": r.max_theta_in_fit,
        "curves": r.curves.iter().map(|c| serde_json::json!({
            "start": c.curve.start,
            "fitted_exponent": c.fitted_exponent,
            "points": c.curve.points.iter().step_by(80).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    });
    round_json(&mut v, 4);
    snapshot_settings().bind(|| insta::assert_json_snapshot!("small_theta_q1.5", v));
}

/// The level curves start where |theta| = fit_theta at the bottom of the
/// fit range (the start is placed by eq:wide), and bad fit ranges are
/// rejected: pinned because mutants of the start point and of the range
/// check went unnoticed (docs/reliability.md).
#[test]
fn level_curves_start_at_the_requested_angle_and_bad_ranges_are_refused() {
    use shearfree::studies::small_theta::{small_theta_analysis, SmallThetaOptions};
    let opt = SmallThetaOptions::new(1.5);
    let rep = small_theta_analysis(&opt).unwrap();
    assert_eq!(rep.curves.len(), opt.fit_theta.len());
    for (c, &t) in rep.curves.iter().zip(&opt.fit_theta) {
        // Largest |theta| over the fit range is at its bottom, on eq:wide.
        assert!(
            (c.max_theta_in_fit / t - 1.0).abs() < 0.05,
            "{} vs {t}",
            c.max_theta_in_fit
        );
        let z0 = opt.fit_range[0] * opt.height;
        assert!((c.curve.start[1] - z0).abs() < 1e-15);
        assert!((c.curve.start[0] - 2.5 * t * z0).abs() < 1e-15);
    }
    for range in [[0.5, 0.1], [0.0, 0.01], [-1e-3, 1e-2]] {
        let mut bad = SmallThetaOptions::new(1.5);
        bad.fit_range = range;
        assert!(small_theta_analysis(&bad).is_err(), "{range:?}");
    }
}

/// A level curve that reaches z = 0 is integrated in z there (ln z would
/// diverge), and ends exactly on the straight sheet of a constant angle.
#[test]
fn level_curves_reach_the_bottom_in_z() {
    use shearfree::model::foliation::AngleField;
    use shearfree::studies::small_theta::level_curve;
    let fol = AngleField(shearfree::scalar_field!(|x, z| x * 0.0 + z * 0.0 + 0.1));
    let c = level_curve(&fol, [0.0, 0.3], [0.0, 0.5], 1.2, 1e-12, 20);
    assert!(c.stopped.is_empty(), "{:?}", c.stopped);
    let (first, last) = (c.points[0], c.points[c.points.len() - 1]);
    assert!(
        first[1].abs() < 1e-15 && (last[1] - 0.5).abs() < 1e-15,
        "{first:?} {last:?}"
    );
    let t = 0.1f64.tan();
    assert!((first[0] + 0.3 * t).abs() < 1e-12, "{first:?}");
    assert!((last[0] - 0.2 * t).abs() < 1e-12, "{last:?}");
}

/// eq:res and eq:full have no length scale but H, so the figure's curves and
/// the full-solution comparison at H = 2 are those at H = 1 scaled by 2,
/// and their deviation figure is the deviation recomputed here from the
/// returned curves (pinned: mutants of the figure's start points, of the
/// fan's top height and of the deviation went unnoticed, docs/reliability.md).
#[test]
fn figure_and_full_comparison_scale_with_the_height() {
    let q = 1.5;
    for &h in &[1.0, 2.0] {
        let curves = figure_curves(q, h, &[0.1]);
        assert_eq!(curves.len(), 2);
        for (c, sign) in curves.iter().zip([1.0, -1.0]) {
            assert_eq!(c.start, [sign * 0.1 * h, 0.5 * h]);
            let top = c.points.last().unwrap()[1];
            assert!(
                (top - 0.97 * h).abs() < 1e-12 * h || !c.stopped.is_empty(),
                "top {top} at H = {h}"
            );
            assert!(c.points.iter().all(|p| p[1] <= 0.97 * h * (1.0 + 1e-12)));
        }
    }
    let at = |h: f64| {
        let mut opt = SmallThetaOptions::new(q);
        opt.height = h;
        compare_full(&opt, &quadratic_mu(q).unwrap(), &[0.02, 0.05, 0.15])
    };
    let (one, two) = (at(1.0), at(2.0));
    let small2 = AngleField(ResField { q, height: 2.0 });
    for (c1, c2) in one.curves.iter().zip(&two.curves) {
        assert!((c2.start[0] - 2.0 * c1.start[0]).abs() < 1e-12);
        assert!((c2.start[1] - 2.0 * c1.start[1]).abs() < 1e-12);
        for k in 0..2 {
            assert!(
                (c2.z_reached[k] - 2.0 * c1.z_reached[k]).abs() < 1e-6,
                "{:?} {:?}",
                c1.z_reached,
                c2.z_reached
            );
        }
        // The fan runs to 0.99 H and the comparison climbs well above mid-height.
        assert!(c2.z_reached[1] <= 0.99 * 2.0 * (1.0 + 1e-12));
        assert!(c2.z_reached[1] > 1.5, "{:?}", c2.z_reached);
        assert!(
            (c2.max_rel_deviation / c1.max_rel_deviation - 1.0).abs() < 1e-3,
            "{} {}",
            c1.max_rel_deviation,
            c2.max_rel_deviation
        );
        // The deviation, recomputed from the returned full curve against the
        // small-theta curve through the same start, integrated to each
        // point's height (no interpolation).
        let mut dev = 0.0f64;
        for p in &c2.full {
            let (z0, z) = (c2.start[1], p[1]);
            let sm = level_curve(&small2, c2.start, [z.min(z0), z.max(z0)], 1.2, 1e-12, 2);
            let end = if z < z0 {
                sm.points.first()
            } else {
                sm.points.last()
            };
            let [xs, zs] = *end.unwrap();
            assert!(
                (zs - z).abs() <= 1e-12 * z && sm.stopped.is_empty(),
                "{zs} {z}"
            );
            dev = dev.max((p[0] / xs - 1.0).abs());
        }
        assert!(dev > 0.0);
        assert!(
            (dev / c2.max_rel_deviation - 1.0).abs() < 1e-8,
            "{dev} vs {}",
            c2.max_rel_deviation
        );
    }
}

/// Corners pinned by mutants that went unnoticed (docs/reliability.md):
/// q = -1 is refused (the exponent 1/(1+q) diverges); the power-law fit
/// keeps the points on the ends of its range and needs three points; a
/// level curve that starts on z = 0 is integrated in z.
#[test]
fn small_theta_corners() {
    assert!(quadratic_mu(-1.0).is_err());
    assert!(quadratic_mu(-0.999).is_ok());
    assert!(small_theta_analysis(&SmallThetaOptions::new(-1.0)).is_err());
    // x = 2 z^0.4 at z = 0.1, 0.2, ..., 0.5: the range [0.1, 0.5] holds all five.
    let pts: Vec<[f64; 2]> = (1..=5)
        .map(|k| {
            let z = 0.1 * k as f64;
            [2.0 * z.powf(0.4), z]
        })
        .collect();
    let (alpha, used) = fit_power_law(&pts, [pts[0][1], pts[4][1]]).unwrap();
    assert_eq!(used, 5);
    assert!((alpha - 0.4).abs() < 1e-12, "{alpha}");
    assert_eq!(fit_power_law(&pts[..3], [0.1, 0.3]).map(|f| f.1), Some(3));
    assert_eq!(fit_power_law(&pts[..2], [0.1, 0.2]), None);
    let fol = AngleField(shearfree::scalar_field!(|x, z| x * 0.0 + z * 0.0 + 0.1));
    let c = level_curve(&fol, [0.0, 0.0], [0.0, 0.5], 1.2, 1e-12, 20);
    assert!(c.stopped.is_empty(), "{:?}", c.stopped);
    let last = c.points[c.points.len() - 1];
    assert!(
        (last[1] - 0.5).abs() < 1e-15 && (last[0] - 0.5 * 0.1f64.tan()).abs() < 1e-12,
        "{last:?}"
    );
}

/// Every bound of the options is strict: the boundary values themselves are
/// refused (mutants of `validate` that let them through went unnoticed).
#[test]
fn the_options_refuse_their_boundary_values() {
    let ok = SmallThetaOptions::new(1.5);
    assert!(ok.validate().is_ok());
    type Change = fn(&mut SmallThetaOptions);
    let cases: [(&str, Change); 6] = [
        ("H = 0", |o| o.height = 0.0),
        ("start = end", |o| o.fit_range = [0.01, 0.01]),
        ("end = 1", |o| o.fit_range = [0.5, 1.0]),
        ("start = 0", |o| o.fit_range = [0.0, 0.01]),
        ("angle = 0", |o| o.fit_theta = [0.005, 0.0, 0.02]),
        ("tol = 0", |o| o.tol = 0.0),
    ];
    for (what, change) in cases {
        let mut o = ok;
        change(&mut o);
        assert!(o.validate().is_err(), "{what} accepted");
        assert!(small_theta_analysis(&o).is_err(), "{what} accepted");
    }
    // Just inside every bound is accepted.
    let mut o = ok;
    o.fit_range = [1e-4, 1.0 - 1e-9];
    o.height = 1e-9;
    o.tol = 1e-300;
    assert!(o.validate().is_ok());
}

/// The small-theta analysis, the figure's curves and the full comparison
/// have no length scale but H: at H = 2 every height is twice that at H = 1
/// and every exponent the same (mutants that divided by H instead of
/// multiplying went unnoticed at H = 1).
#[test]
fn the_analysis_and_the_figure_scale_with_the_height() {
    let q = 1.5;
    let run = |h: f64| {
        let mut o = SmallThetaOptions::new(q);
        o.height = h;
        small_theta_analysis(&o).unwrap()
    };
    let (one, two) = (run(1.0), run(2.0));
    assert_eq!(
        two.fit_range,
        [2.0 * one.fit_range[0], 2.0 * one.fit_range[1]]
    );
    let (e1, e2) = (one.fitted_exponent.unwrap(), two.fitted_exponent.unwrap());
    assert!((e1 - e2).abs() < 1e-9, "{e1} {e2}");
    for (c1, c2) in one.curves.iter().zip(&two.curves) {
        let (t1, t2) = (
            c1.curve.points.last().unwrap(),
            c2.curve.points.last().unwrap(),
        );
        // The curves run from the bottom of the fit range to 0.95 H.
        assert!((t2[1] - 2.0 * t1[1]).abs() < 1e-9 * 2.0, "{t1:?} {t2:?}");
        assert!(
            (t2[0] - 2.0 * t1[0]).abs() < 1e-7 * t2[0].abs().max(1e-12),
            "{t1:?} {t2:?}"
        );
        assert!((c1.max_theta_in_fit / c2.max_theta_in_fit - 1.0).abs() < 1e-9);
    }
    // The figure's curves: every point twice as far from the origin, down
    // to the same fraction of H.
    let (f1, f2) = (figure_curves(q, 1.0, &[0.1]), figure_curves(q, 2.0, &[0.1]));
    for (c1, c2) in f1.iter().zip(&f2) {
        assert_eq!(c1.points.len(), c2.points.len());
        assert_eq!(c1.stopped.len(), c2.stopped.len());
        for (p1, p2) in c1.points.iter().zip(&c2.points) {
            for k in 0..2 {
                assert!((p2[k] - 2.0 * p1[k]).abs() < 1e-9, "{p1:?} {p2:?}");
            }
        }
    }
    // The full comparison: the bottom fan's exponent and the data heights.
    let (c1, c2) = (
        compare_at_height(q, 1.0, &[0.05]),
        compare_at_height(q, 2.0, &[0.05]),
    );
    let (x1, x2) = (c1.fitted_exponent.unwrap(), c2.fitted_exponent.unwrap());
    assert!((x1 - x2).abs() < 1e-6, "{x1} {x2}");
    for k in 0..2 {
        assert!((c2.boundary_heights[k] - 2.0 * c1.boundary_heights[k]).abs() < 1e-12);
    }
}

/// The eq:full comparison at filling height `h` with the quadratic law of `q`.
fn compare_at_height(q: f64, h: f64, offsets: &[f64]) -> FullComparison {
    let mut o = SmallThetaOptions::new(q);
    o.height = h;
    compare_full(&o, &quadratic_mu(q).unwrap(), offsets)
}

/// The full comparison's level curves through mid-height, in units of H:
/// the same curves, deviations from the small-theta curves and end angles
/// at H = 2 as at H = 1. (Written for mutants that added H to the fans'
/// tops or divided the small-theta curve's top by it; those change nothing
/// that this test sees either, docs/reliability.md, seventeenth pass.)
#[test]
fn the_full_comparison_scales_with_the_height() {
    let q = 1.5;
    let offsets = [0.05, 0.2];
    let (c1, c2) = (
        compare_at_height(q, 1.0, &offsets),
        compare_at_height(q, 2.0, &offsets),
    );
    assert_eq!(c1.breakdowns.len(), c2.breakdowns.len());
    // One compared curve per offset at each height, so that the zip below
    // compares every one of them.
    assert_eq!(
        (c1.curves.len(), c2.curves.len()),
        (offsets.len(), offsets.len())
    );
    for (a, b) in c1.curves.iter().zip(&c2.curves) {
        assert_eq!(a.full.len(), b.full.len());
        for (p, r) in a.full.iter().zip(&b.full) {
            for k in 0..2 {
                assert!((r[k] - 2.0 * p[k]).abs() < 1e-9, "{p:?} {r:?}");
            }
        }
        for k in 0..2 {
            assert!((b.z_reached[k] - 2.0 * a.z_reached[k]).abs() < 1e-9);
            assert!((b.theta_at_ends[k] - a.theta_at_ends[k]).abs() < 1e-9);
        }
        let (d1, d2) = (a.max_rel_deviation, b.max_rel_deviation);
        assert!(d1 > 0.0 && (d2 / d1 - 1.0).abs() < 1e-9, "{d1:e} {d2:e}");
    }
}

/// The full solution's theta at the ends of each compared curve is the
/// slope of the returned curve there (a sheet has dx/dz = tan theta): a
/// mutant that looked theta up on the wrong level of the fan went unnoticed.
#[test]
fn the_full_curves_end_with_the_angle_of_their_slope() {
    let q = 1.5;
    let o = SmallThetaOptions::new(q);
    let c = compare_full(&o, &quadratic_mu(q).unwrap(), &[0.05, 0.15]);
    assert_eq!(c.curves.len(), 2);
    for cc in &c.curves {
        let f = &cc.full;
        let n = f.len();
        assert!(n > 100, "{n} points");
        // One-sided differences over one step of the fan: within 0.01 of
        // theta here (the angle changes by about 0.15 along a curve).
        let slope = |a: [f64; 2], b: [f64; 2]| ((b[0] - a[0]) / (b[1] - a[1])).atan();
        let ends = [slope(f[0], f[1]), slope(f[n - 2], f[n - 1])];
        for k in 0..2 {
            assert!(
                (cc.theta_at_ends[k] - ends[k]).abs() < 0.02,
                "end {k}: theta {:?}, slopes {ends:?}",
                cc.theta_at_ends
            );
        }
        assert!((cc.theta_at_ends[0] - cc.theta_at_ends[1]).abs() > 0.1);
    }
}
/// Near the bottom, on the small-theta fit range, the full solution's
/// exponent is the small-theta analysis' to O(theta^2) (|theta| <= 0.02;
/// measured 1.3e-5 apart at q = 1.5): a mutant that widened the full
/// solution's fit range to the whole fan (7e-3 apart) went unnoticed.
#[test]
fn the_full_exponent_near_the_bottom_is_the_small_theta_one() {
    let q = 1.5;
    let o = SmallThetaOptions::new(q);
    let full = compare_full(&o, &quadratic_mu(q).unwrap(), &[0.05]);
    let small = small_theta_analysis(&o).unwrap();
    let (f, s) = (
        full.fitted_exponent.unwrap(),
        small.fitted_exponent.unwrap(),
    );
    assert!((f - s).abs() < 1e-4, "full {f}, small-theta {s}");
}

#[test]
fn the_q_of_a_law_is_minus_its_curvature_over_its_value_at_zero() {
    let q_of = |src: &str| {
        let mu = shearfree::expr::Expr::parse(src, &["theta"], &Params::new()).unwrap();
        law_q(&mu)
    };
    // eq:28, mu0 (1 - q theta^2 / 2): a linear term does not enter q.
    for (src, q) in [
        ("0.6*(1 - 0.5*1.5*theta^2) + 0.2*theta", 1.5),
        ("0.4*cos(theta)", 1.0),
        ("exp(-theta^2)", 2.0),
        ("2 + theta^2", -1.0),
    ] {
        let got = q_of(src).unwrap_or_else(|| panic!("{src}: no q"));
        assert!((got - q).abs() <= 1e-14, "{src}: q = {got}, expected {q}");
    }
    // No q where mu(0) is not positive, or not finite, or has no finite
    // second derivative.
    for src in ["-1 + theta^2", "theta^2", "1/theta", "1 + sqrt(theta)"] {
        assert_eq!(q_of(src), None, "{src}");
    }
}

/// The compared full curves are read off the body's fan of characteristics
/// on its documented levels: 800 heights log-spaced from z_b = 0.01 H to
/// 0.99 H, one point per level and no level skipped.
#[test]
fn the_full_curves_lie_on_the_body_fans_levels() {
    for h in [1.0, 2.0] {
        let c = compare_at_height(1.5, h, &[0.02, 0.1]);
        let (zb, top) = (0.01 * h, 0.99 * h);
        let step = (top / zb).ln() / 799.0;
        for cc in &c.curves {
            assert!(cc.full.len() > 100, "{} points", cc.full.len());
            let levels: Vec<f64> = cc.full.iter().map(|p| (p[1] / zb).ln() / step).collect();
            for (k, w) in levels.windows(2).enumerate() {
                assert!(
                    (w[0] - w[0].round()).abs() < 1e-6 && (w[1] - w[0] - 1.0).abs() < 1e-6,
                    "H = {h}, point {k}: level {} then {}",
                    w[0],
                    w[1]
                );
            }
            assert!(levels.iter().all(|l| *l > -1e-6 && *l < 799.0 + 1e-6));
        }
    }
}

/// The breakdowns of the two fans are reported as the lowest of each kind,
/// lowest first, whichever fan they came from and in whatever order.
#[test]
fn the_lowest_breakdown_of_each_kind_is_reported() {
    use shearfree::studies::characteristics::Breakdown;
    let out = |z: f64, theta: f64| (z, Breakdown::OutOfRange { z, theta });
    let cross = |z: f64| (z, Breakdown::Crossing { z });
    let all = [
        out(0.9, -0.8),
        cross(0.5),
        out(0.2, -0.9),
        cross(0.3),
        out(f64::NAN, 1.0),
    ];
    let got = lowest_of_each_kind(&all);
    assert_eq!(got, vec![all[2].1.to_string(), all[3].1.to_string()]);
    assert!(lowest_of_each_kind(std::iter::empty()).is_empty());
}
