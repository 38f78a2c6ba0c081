//! The kernel's guards and summaries, pinned down value by value: each test
//! here was written for a mutant that cargo-mutants showed the rest of the
//! suite would not notice (docs/reliability.md, "Mutation testing").

use crate::common;
use common::*;
use shearfree::error::Undefined;
use shearfree::kernel::divergence::{
    div_closed_form, div_frame, div_frame_with_scale, frame_and_stress,
};
use shearfree::kernel::frame::ShearFreeFrame;
use shearfree::kernel::outcome::Outcome;
use shearfree::kernel::residual::{residual_with, run_residual};
use shearfree::model::constitutive::Constitutive;
use shearfree::model::foliation::{AngleField, LevelSet};
use shearfree::model::geometry::Geometry;
use shearfree::scalar_field;

#[test]
fn a_point_with_one_non_finite_coordinate_is_rejected() {
    for g in [Geometry::Planar, Geometry::Axisymmetric] {
        for p in [
            [f64::NAN, 0.5],
            [0.5, f64::NAN],
            [0.5, f64::INFINITY],
            [f64::INFINITY, 0.5],
        ] {
            let e = ShearFreeFrame::check_point(g, p[0], p[1]).unwrap_err();
            assert!(
                matches!(e, Undefined::NonFinite { what: "the point" }),
                "{p:?}: {e:?}"
            );
        }
    }
}

/// theta = sqrt(z) + 0.1 x at z = 0: d_z theta is infinite, d_x theta is
/// fine. One infinite gradient component must make the frame and the
/// residual undefined.
#[test]
fn one_infinite_component_of_grad_theta_is_undefined() {
    let fol = AngleField(scalar_field!(|x, z| z.sqrt() + x * 0.1));
    let e = ShearFreeFrame::at(Geometry::Planar, &fol, 0.3, 0.0).unwrap_err();
    assert!(
        matches!(e, Undefined::NonFinite { what: "grad theta" }),
        "{e:?}"
    );
    let law = Constitutive::constant_mu(0.4, 1.0, 1.0);
    let e = residual_with(Geometry::Planar, &fol, &law, law.body, 0.3, 0.0).unwrap_err();
    assert!(matches!(e, Undefined::NonFinite { .. }), "{e:?}");
    // The same field in x: d_x theta infinite, d_z theta fine.
    let fol = AngleField(scalar_field!(|x, z| x.sqrt() + z * 0.1));
    let e = ShearFreeFrame::at(Geometry::Planar, &fol, 0.0, 0.3).unwrap_err();
    assert!(
        matches!(e, Undefined::NonFinite { what: "grad theta" }),
        "{e:?}"
    );
    let e = residual_with(Geometry::Planar, &fol, &law, law.body, 0.0, 0.3).unwrap_err();
    assert!(matches!(e, Undefined::NonFinite { .. }), "{e:?}");
}

/// omega = z + sqrt(x) sqrt(x) at x = 0: the value is 0, d_x omega is
/// 0 * inf = NaN, d_z omega = 1. The NaN component must be reported as such,
/// not hidden by f64::max in the scale.
#[test]
fn a_nan_gradient_component_is_named() {
    let a = LevelSet(scalar_field!(|x, z| z + x.sqrt() * x.sqrt()));
    let b = LevelSet(scalar_field!(|x, z| x + z.sqrt() * z.sqrt()));
    for e in [
        ShearFreeFrame::at(Geometry::Planar, &a, 0.0, 0.3).unwrap_err(),
        ShearFreeFrame::at(Geometry::Planar, &b, 0.3, 0.0).unwrap_err(),
    ] {
        assert!(
            matches!(e, Undefined::NonFinite { what: "grad omega" }),
            "{e:?}"
        );
    }
}

#[test]
fn the_moving_frame_divergence_is_eq18_for_the_sfs_stress() {
    let g = Geometry::Axisymmetric;
    let fol = foliation("omega", "exp(-r^2/(0.1 + z))", g);
    let stress = default_stress(g);
    let (frame, jet) = frame_and_stress(g, &fol, &stress, 0.7, 0.3).unwrap();
    let a = div_frame(&frame, &jet);
    let (b, scale) = div_frame_with_scale(&frame, &jet);
    let c = div_closed_form(&frame, &jet);
    for k in 0..3 {
        assert_eq!(a[k], b[k]);
        assert!(scale[k] >= a[k].abs());
        assert!(
            (a[k] - c[k]).abs() <= 1e-13 * scale[k].max(1.0),
            "{a:?} {c:?}"
        );
    }
    assert!(a.iter().any(|v| v.abs() > 0.1), "{a:?}");
}

/// The residual's relative figure is |R| / (rho g) for any rho g, and the
/// summary is computed from the points it summarises.
#[test]
fn residual_summary_and_relative_figure_follow_from_the_points() {
    let g = Geometry::Axisymmetric;
    let fol = foliation("omega", "0.5*erfc((r - 1 + z^2.5)/0.08)", g);
    let law = Constitutive::constant_mu(0.4, 0.6, 2.5);
    let pts = [
        [0.9, 0.3],
        [0.95, 0.2],
        [0.99, 0.1],
        [-1.0, 0.2],
        [1.0, 0.4],
    ];
    let rep = run_residual(g, &fol, &law, &pts);
    let vals: Vec<_> = rep
        .points
        .iter()
        .filter_map(|p| p.outcome.values())
        .collect();
    assert_eq!(vals.len(), 4);
    assert!(rep.points[3].outcome.values().is_none());
    assert!(matches!(rep.points[0].outcome, Outcome::Ok(_)));
    for v in &vals {
        assert_eq!(v.relative, Some(v.norm / 2.5));
    }
    let s = &rep.summary;
    assert_eq!((s.points, s.undefined), (5, 1));
    let rms = (vals.iter().map(|v| v.norm * v.norm).sum::<f64>() / 4.0).sqrt();
    assert!((s.rms - rms).abs() <= 1e-15 * rms, "{} {rms}", s.rms);
    let (iw, worst) = vals
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.norm.total_cmp(&b.1.norm))
        .unwrap();
    assert_eq!(s.max, worst.norm);
    assert_eq!(s.max_relative, worst.relative);
    let defined: Vec<[f64; 2]> = rep
        .points
        .iter()
        .filter(|p| p.outcome.values().is_some())
        .map(|p| p.coords)
        .collect();
    assert_eq!(s.worst_point, Some(defined[iw]));
    for k in 0..3 {
        let m = vals.iter().map(|v| v.residual[k].abs()).fold(0.0, f64::max);
        assert_eq!(s.max_component[k], m);
    }
    // The worst point is the largest whatever the order of the points.
    let mut rev = pts;
    rev.reverse();
    assert_eq!(
        run_residual(g, &fol, &law, &rev).summary.worst_point,
        s.worst_point
    );
}

/// A family h = f(z; A) that counts its evaluations.
struct Counting<'a> {
    calls: &'a std::cell::Cell<usize>,
}

impl shearfree::model::field::ScalarField for Counting<'_> {
    fn value<D: shearfree::ad::DualF64>(&self, z: D, a: D) -> D {
        self.calls.set(self.calls.get() + 1);
        // x = A + 0.3 A^3 + 0.5 z^2: monotone in A, mildly nonlinear.
        a + a * a * a * 0.3 + z * z * 0.5
    }
}

/// The label solve's fast path is Newton: from a fair guess it converges in
/// a handful of evaluations (the bracketing fallback would also find the
/// label, but with dozens). Pins the Newton step itself.
#[test]
fn the_label_is_found_by_newton_in_few_evaluations() {
    use shearfree::model::foliation::CurveFamily;
    let calls = std::cell::Cell::new(0);
    let mut fam = CurveFamily::new(Counting { calls: &calls });
    for (h, z, guess) in [(1.2, 0.3, 1.0), (0.4, 0.5, 0.1), (-0.7, 0.2, -0.5)] {
        fam.guess = guess;
        calls.set(0);
        let a = fam.label(h, z).unwrap();
        let want = h - 0.5 * z * z;
        assert!((a + 0.3 * a * a * a - want).abs() < 1e-12, "{a}");
        assert!(
            calls.get() <= 10,
            "{} evaluations for ({h}, {z})",
            calls.get()
        );
    }
}

/// A foliation whose theta jet carries one non-finite gradient component
/// (a hand-made jet: through formulas a NaN derivative spreads to both
/// components, so the guards' `&&` were never tested one at a time).
struct OneBadComponent([f64; 2]);

impl shearfree::model::foliation::Foliation for OneBadComponent {
    fn theta<D: shearfree::ad::DualF64>(&self, _h: D, _z: D) -> Result<D, Undefined> {
        Ok(D::from(0.3))
    }
    fn theta_jet(&self, _h: f64, _z: f64) -> Result<shearfree::ad::jet::Jet2, Undefined> {
        Ok(shearfree::ad::jet::Jet2::new(
            0.3,
            num_dual::Derivative::some(nalgebra::SVector::<f64, 2>::new(self.0[0], self.0[1])),
        ))
    }
}

#[test]
fn one_non_finite_component_of_the_theta_jet_is_undefined() {
    let law = Constitutive::constant_mu(0.4, 1.0, 1.0);
    for bad in [
        [f64::NAN, 0.5],
        [0.5, f64::NAN],
        [f64::INFINITY, 0.5],
        [0.5, f64::NEG_INFINITY],
    ] {
        let fol = OneBadComponent(bad);
        let e = ShearFreeFrame::at(Geometry::Planar, &fol, 0.3, 0.4).unwrap_err();
        assert!(
            matches!(e, Undefined::NonFinite { what: "grad theta" }),
            "{bad:?}: {e:?}"
        );
        let e = residual_with(Geometry::Planar, &fol, &law, law.body, 0.3, 0.4).unwrap_err();
        assert!(
            matches!(
                e,
                Undefined::NonFinite {
                    what: "theta or its gradient"
                }
            ),
            "{bad:?}: {e:?}"
        );
    }
    assert!(ShearFreeFrame::at(Geometry::Planar, &OneBadComponent([0.1, 0.2]), 0.3, 0.4).is_ok());
}

/// Without a body force the relative residual |R| / (rho g) has no scale:
/// it is absent, not infinite or NaN.
#[test]
fn no_relative_residual_without_a_body_force() {
    let g = Geometry::Axisymmetric;
    let fol = foliation("omega", "0.5*erfc((r - 1 + z^2.5)/0.08)", g);
    let law = Constitutive::constant_mu(0.4, 0.6, 0.0);
    let v = residual_with(g, &fol, &law, law.body, 0.95, 0.3).unwrap();
    assert_eq!(v.relative, None);
    assert!(v.norm.is_finite());
}

/// h = f(z; A) with an evaluation counter and a choice of shape.
struct Shaped<'a> {
    calls: &'a std::cell::Cell<usize>,
    shape: u8,
}

impl shearfree::model::field::ScalarField for Shaped<'_> {
    fn value<D: shearfree::ad::DualF64>(&self, z: D, a: D) -> D {
        self.calls.set(self.calls.get() + 1);
        match self.shape {
            // A^3: dg = 0 at the guess 0, so Newton stops at once and the
            // bracketing search must find the label.
            0 => a * a * a + z * 0.0,
            // A + 0.5 sign(A): a jump across A = 0 and no root for |h| < 0.5.
            1 => a + a * 0.5 / (a * a).sqrt() + z * 0.0,
            // Mildly nonlinear and monotone.
            _ => a + a * a * a * 0.3 + z * z * 0.5,
        }
    }
}

/// The three phases of the label solve, each pinned (mutants of its
/// tolerances, its acceptance test and its bracketing went unnoticed,
/// docs/reliability.md): Newton converges in few evaluations also for large
/// and zero labels; when Newton cannot start (dg = 0) the bracket is found
/// on the side where the label is, left or right, far from the guess; a
/// sign change without a root (a jump) is not a label; and a root of a large
/// h is accepted on the scale of h.
#[test]
fn each_phase_of_the_label_solve_does_its_part() {
    use shearfree::model::foliation::CurveFamily;
    let calls = std::cell::Cell::new(0);
    let fam = |shape: u8, guess: f64| {
        let mut f = CurveFamily::new(Shaped {
            calls: &calls,
            shape,
        });
        f.guess = guess;
        f
    };
    let g2 = |a: f64, z: f64| a + 0.3 * a * a * a + 0.5 * z * z;
    // Newton: labels of size 50 and exactly 0, from a fair guess.
    for (want, guess) in [(50.0, 49.0), (-50.0, -49.5), (0.0, 0.3)] {
        let z = 0.4;
        let h = g2(want, z);
        calls.set(0);
        let a = fam(2, guess).label(h, z).unwrap();
        assert!(
            (a - want).abs() <= 1e-12 * (1.0 + want.abs()),
            "{a} vs {want}"
        );
        assert!(
            calls.get() <= 10,
            "{} evaluations for A = {want}",
            calls.get()
        );
    }
    // h = 0 itself: accepted on the absolute scale 1e-11 (1 + |h|), so a
    // label found to rounding, not exactly, is a label.
    for (z, guess) in [(0.0, 0.2), (1.0, -0.4), (0.7, -0.2), (1.3, -0.6)] {
        let a = fam(2, guess).label(0.0, z).unwrap();
        assert!(g2(a, z).abs() < 1e-14, "{a}");
    }
    // dg = 0 at the guess: the bracketing search, to the left and the right,
    // 3 and 30 away from the guess.
    for want in [-3.0f64, 3.0, -30.0, 30.0] {
        calls.set(0);
        let a = fam(0, 0.0).label(want.powi(3), 0.2).unwrap();
        assert!((a - want).abs() <= 1e-12 * want.abs(), "{a} vs {want}");
        assert!(
            calls.get() <= 45,
            "{} evaluations for A = {want}",
            calls.get()
        );
    }
    // A jump from -0.5 to 0.5 at A = 0: the sign of g changes, but there is
    // no root for h = 0.2; the bracket closes on the jump, where |g| ~ 0.3.
    let e = fam(1, 0.7).label(0.2, 0.1).unwrap_err();
    assert!(
        matches!(
            e,
            Undefined::LabelNotFound {
                why: "the solve stopped without reaching f(z; A) = h",
                ..
            }
        ),
        "{e:?}"
    );
    // A large h: the root is accepted though |g| is many ulps of 1 there.
    let want = 149.0;
    let h = g2(want, 0.0);
    assert!(h > 9.0e5);
    let a = fam(2, 1.0).label(h, 0.0).unwrap();
    assert!((a - want).abs() < 1e-9, "{a}");
}
