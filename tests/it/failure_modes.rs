//! Where methods lose accuracy or break, and how the tool says so.

use crate::common;
use common::*;
use shearfree::bench::{closed_form, fd, points, reference, zone_u};
use shearfree::error::Undefined;
use shearfree::kernel::frame::ShearFreeFrame;
use shearfree::model::foliation::Foliation;
use shearfree::model::geometry::Geometry::{Axisymmetric, Planar};
use shearfree::studies::demo::DemoScene;

fn fd_error(h: f64, pts: &[[f64; 2]], refs: &[[f64; 6]], col: usize) -> f64 {
    let s = DemoScene::default();
    let norm = refs.iter().map(|r| r[col].abs()).fold(0.0, f64::max);
    pts.iter()
        .zip(refs)
        .filter_map(|(p, r)| {
            fd::w1_point(&s, 1.0, h, p[0], p[1]).map(|o| (o[col] - r[col]).abs() / norm)
        })
        .fold(0.0, f64::max)
}

#[test]
fn finite_differences_have_a_v_curve_and_second_derivatives_are_worse() {
    // In the shear zone, where FD works at all.
    let pts: Vec<[f64; 2]> = points(4000)
        .into_iter()
        .filter(|p| zone_u(*p).abs() < 2.0)
        .take(300)
        .collect();
    let refs = reference(&pts);
    let hs: Vec<f64> = (1..=10).map(|k| 10f64.powi(-k)).collect();
    let theta: Vec<f64> = hs.iter().map(|&h| fd_error(h, &pts, &refs, 0)).collect();
    let kappa: Vec<f64> = hs.iter().map(|&h| fd_error(h, &pts, &refs, 1)).collect();
    let best = |e: &[f64]| {
        e.iter().cloned().enumerate().fold(
            (0, f64::INFINITY),
            |a, (i, v)| if v < a.1 { (i, v) } else { a },
        )
    };
    let (it, et) = best(&theta);
    let (ik, ek) = best(&kappa);
    // V shape: truncation error on the large-h side, round-off on the small-h side.
    assert!(
        it > 0 && it < hs.len() - 1,
        "theta: best step at the edge, {theta:?}"
    );
    assert!(
        theta[0] > 100.0 * et && theta[hs.len() - 1] > 100.0 * et,
        "{theta:?}"
    );
    // First derivatives (theta) do better than second (kappa1), and at a smaller step.
    assert!(ek > 10.0 * et, "theta {et:e}, kappa1 {ek:e}");
    assert!(
        hs[ik] >= hs[it],
        "kappa1's best step {} is below theta's {}",
        hs[ik],
        hs[it]
    );
    // Round-off of second differences ~ eps/h^2: at h = 1e-10 kappa is garbage.
    assert!(kappa[9] > 1.0);
}

#[test]
fn finite_differences_fail_in_the_erfc_tails_where_ad_does_not() {
    // Far outside the zone omega saturates to 0 or 1 in f64, the differences vanish
    // and FD has no direction at all; AD still gets the derivatives from erfc'.
    let s = DemoScene::default();
    let p = [0.5, 0.05];
    assert!(zone_u(p).abs() > 10.0);
    assert!(fd::w1_point(&s, 1.0, 1e-5, p[0], p[1]).is_none());
    let ad = ShearFreeFrame::at(
        Axisymmetric,
        &shearfree::model::foliation::LevelSet(s.omega()),
        p[0],
        p[1],
    )
    .unwrap();
    let exact = reference(&[p])[0];
    assert!(
        (ad.theta - exact[0]).abs() < 1e-14
            && (ad.kappa1 - exact[1]).abs() < 1e-12 * exact[1].abs().max(1.0)
    );
}

#[test]
fn gradient_underflow_in_the_erfc_tails_is_detected_and_stripping_the_erfc_avoids_it() {
    use shearfree::{Expr, LevelSet, Params};
    let g = Axisymmetric;
    // omega = 0.5 erfc((r - 1)/0.02), evaluated as written: at r = 1.53, u = 26.5,
    // |grad omega| ~ 1e-305 (subnormal range); at r = 1.6, u = 30, it underflows to 0.
    let as_written = |src: &str| LevelSet(Expr::parse(src, &["r", "z"], &Params::new()).unwrap());
    let erfc = as_written("0.5*erfc((r - 1)/0.02)");
    let under = ShearFreeFrame::at(g, &erfc, 1.53, 0.3).unwrap_err();
    assert!(
        matches!(under, Undefined::GradientUnderflow { .. }),
        "{under:?}"
    );
    assert!(under.to_string().contains("better-scaled level function"));
    // Value, gradient and Hessian all underflowed: said so, not "no normal".
    let zero = ShearFreeFrame::at(g, &erfc, 1.6, 0.3).unwrap_err();
    assert!(
        matches!(zero, Undefined::FlatOrUnderflow { .. }),
        "{zero:?}"
    );
    assert!(zero.to_string().contains("underflowed"));
    // A formula from the command line or a scene file is differentiated through
    // the argument of its monotone outer function: erfc is decreasing, so the
    // sheets are those of -u, defined everywhere, and the frame is the argument's
    // to the bit.
    let stripped = foliation("omega", "0.5*erfc((r - 1)/0.02)", g);
    let arg = foliation("omega", "-((r - 1)/0.02)", g);
    for r in [1.05, 1.53, 1.6, 3.0] {
        let f = ShearFreeFrame::at(g, &stripped, r, 0.3).unwrap();
        let a = ShearFreeFrame::at(g, &arg, r, 0.3).unwrap();
        assert_eq!(f.theta, 0.0);
        assert_eq!(f, a);
    }
    // Where the formula as written is defined, the same frame.
    let a = ShearFreeFrame::at(g, &erfc, 1.05, 0.3).unwrap();
    let b = ShearFreeFrame::at(g, &stripped, 1.05, 0.3).unwrap();
    assert!((a.theta - b.theta).abs() < 1e-15 && (a.kappa1 - b.kappa1).abs() < 1e-12);
    // An erfc that is not the outermost operation is not stripped, and its
    // underflow is still reported.
    let product = foliation("omega", "0.5*erfc((r - 1)/0.02)*(1 + z^2)", g);
    let zero = ShearFreeFrame::at(g, &product, 1.6, 0.3).unwrap_err();
    assert!(
        matches!(zero, Undefined::FlatOrUnderflow { .. }),
        "{zero:?}"
    );
}

#[test]
fn near_the_axis_hoop_terms_blow_up_and_are_reported() {
    let g = Axisymmetric;
    let fol = foliation("omega", "-r - 0.3*z^2", g);
    let stress = default_stress(g);
    // Close to the axis the hoop terms grow like 1/r and cancel: the three
    // divergences agree within what that cancellation allows, and where it
    // cannot resolve the tolerance the point says so (ill-conditioned); at
    // r = 1e-310 (subnormal) 1/r overflows: reported.
    for r in [1e-3, 1e-8] {
        let p = shearfree::kernel::check::check_point(
            g,
            &fol,
            &stress,
            r,
            0.4,
            shearfree::kernel::check::DEFAULT_TOL,
        );
        let shearfree::Outcome::Ok(v) = p.outcome else {
            panic!("r = {r}: {:?}", p.outcome)
        };
        let lost = v.digits_lost.iter().fold(0.0f64, |m, d| m.max(*d));
        let allowed = shearfree::kernel::check::NOISE_ULPS * f64::EPSILON * 10f64.powf(lost);
        assert!(
            v.rel_disagreement <= allowed.max(1e-12),
            "r = {r}: {} (allowed {allowed:e})",
            v.rel_disagreement
        );
        // The default stress is not regular at the axis: its hoop terms cost
        // about 5 digits at r = 1e-3 and 10 at 1e-8, more than tol 1e-10 allows.
        assert!(
            v.ill_conditioned && lost > -r.log10() + 1.0,
            "r = {r}: {lost} digits lost"
        );
        assert!(v.connection[1][1][2].abs() > 0.9 / r);
    }
    let p = shearfree::kernel::check::check_point(
        g,
        &fol,
        &stress,
        1e-310,
        0.4,
        shearfree::kernel::check::DEFAULT_TOL,
    );
    assert!(
        matches!(p.outcome, shearfree::Outcome::Undefined { .. }),
        "{:?}",
        p.outcome
    );
}

#[test]
fn at_the_free_surface_the_small_theta_field_diverges_and_is_reported() {
    use shearfree::studies::small_theta::{full_residual_at, level_curve, quadratic_mu, ResField};
    let field = shearfree::model::foliation::AngleField(ResField {
        q: 1.5,
        height: 1.0,
    });
    // ln(1 - z/H) = ln 0 at z = H: not a number, reported per point.
    assert!(field
        .theta(0.1_f64, 1.0_f64)
        .map(|t| !t.is_finite())
        .unwrap_or(true));
    let e = full_residual_at(&field, &quadratic_mu(1.5).unwrap(), 1.0, 0.1, 1.0);
    assert!(matches!(e, Err(Undefined::NonFinite { .. })), "{e:?}");
    let f = ShearFreeFrame::at(Planar, &field, 0.1, 1.0);
    assert!(f.is_err(), "{f:?}");
    // A level curve heading for the surface stops and says why.
    let c = level_curve(&field, [0.05, 0.5], [0.1, 0.999999], 1.2, 1e-10, 200);
    assert!(!c.stopped.is_empty(), "{:?}", c.points.last());
    assert!(c.stopped[0].contains("theta") || c.stopped[0].contains("undefined"));
}

#[test]
fn power_law_families_near_the_bottom() {
    // x = A z^alpha: near z = 0 the sheets turn horizontal (theta -> pi/2) and the
    // derivatives grow like powers of 1/z. theta = atan(u) with u = alpha x / z, so
    // d theta/dx = (alpha/z)/(1 + u^2) and d theta/dz = -(alpha x/z^2)/(1 + u^2):
    // the frame follows them while they are numbers (at z = 1e-100, d theta/dz is
    // -2.5e41), and is reported undefined, not infinite, once A's derivatives
    // overflow (z^-1.4 at z = 1e-300 is 1e420).
    let fol = foliation("family", "A*z^0.4", Planar);
    let alpha = 0.4;
    for z in [1e-6_f64, 1e-100] {
        let x = 0.1 * z.powf(alpha);
        let f = ShearFreeFrame::at(Planar, &fol, x, z).unwrap();
        let u = alpha * x / z;
        let want = [
            (alpha / z) / (1.0 + u * u),
            -(alpha * x / (z * z)) / (1.0 + u * u),
        ];
        assert!((f.theta - u.atan()).abs() <= 1e-15, "z = {z}: {f:?}");
        for k in 0..2 {
            assert!(
                (f.grad_theta[k] - want[k]).abs() <= 1e-12 * want[k].abs(),
                "z = {z}: grad theta {:?} against {want:?}",
                f.grad_theta
            );
        }
    }
    let f = ShearFreeFrame::at(Planar, &fol, 0.1 * 1e-6f64.powf(0.4), 1e-6).unwrap();
    assert!(
        f.kappa3.is_finite() && f.kappa3.abs() > 1e3,
        "kappa3 = {}",
        f.kappa3
    );
    let z = 1e-300_f64;
    let bad = ShearFreeFrame::at(Planar, &fol, 0.1 * z.powf(0.4), z);
    assert!(bad.is_err(), "z = {z}: {bad:?}");
    let at_zero = ShearFreeFrame::at(Planar, &fol, 0.0, 0.0);
    assert!(at_zero.is_err());
}

#[test]
fn closed_form_and_reference_agree_to_f64_rounding() {
    // The double-double reference is the closed form at higher precision: they
    // agree to f64 rounding, and AD agrees with both (the benchmark's accuracy claim).
    let pts = points(500);
    let refs = reference(&pts);
    let s = DemoScene::default();
    let fol = shearfree::model::foliation::LevelSet(s.omega());
    for (p, r) in pts.iter().zip(&refs) {
        let c = closed_form::w1_point::<f64>(&s, 1.0, p[0], p[1]);
        assert!((c[0] - r[0]).abs() < 1e-15, "{c:?} vs {r:?}");
        let f = ShearFreeFrame::at(Axisymmetric, &fol, p[0], p[1]).unwrap();
        assert!((f.theta - r[0]).abs() < 1e-14);
        assert!((f.kappa1 - r[1]).abs() <= 1e-12 * r[1].abs().max(1.0));
    }
}

/// The demo zone and beyond its tails: 40 x 20 points.
fn zone_and_tails() -> Vec<[f64; 2]> {
    let mut pts = Vec::new();
    for i in 0..40 {
        for j in 0..20 {
            pts.push([0.5 + 2.5 * i as f64 / 39.0, 0.05 + 0.5 * j as f64 / 19.0]);
        }
    }
    pts
}

/// Check omega as written and its stripped or declared form on the demo
/// zone and beyond its tails, and compare point by point: where both are
/// defined the same theta, kappa1 and kappa3; never defined as written
/// only; most points defined both ways, the tails only stripped; the
/// stripped check agrees with no point undefined. Returns the check as
/// written and the number of points defined only stripped.
fn written_against_stripped<A, B, S>(
    written: &A,
    stripped: &B,
    stress: &S,
) -> (shearfree::CheckReport, usize)
where
    A: Foliation + Sync,
    B: Foliation + Sync,
    S: shearfree::StressModel + Sync,
{
    let (g, pts) = (Axisymmetric, zone_and_tails());
    let a = shearfree::run_check(g, written, stress, &pts, 1e-8).unwrap();
    let b = shearfree::run_check(g, stripped, stress, &pts, 1e-8).unwrap();
    let (mut both, mut only_b) = (0, 0);
    for (p, q) in a.points.iter().zip(&b.points) {
        match (&p.outcome, &q.outcome) {
            (shearfree::Outcome::Ok(x), shearfree::Outcome::Ok(y)) => {
                both += 1;
                assert!((x.theta - y.theta).abs() < 1e-13, "{:?}", p.coords);
                let k = x.kappa1.abs().max(x.kappa3.abs()).max(1.0);
                assert!((x.kappa1 - y.kappa1).abs() < 1e-11 * k, "{:?}", p.coords);
                assert!((x.kappa3 - y.kappa3).abs() < 1e-11 * k, "{:?}", p.coords);
            }
            (shearfree::Outcome::Undefined { .. }, shearfree::Outcome::Ok(_)) => only_b += 1,
            (shearfree::Outcome::Ok(_), shearfree::Outcome::Undefined { .. }) => {
                panic!("defined as written only, at {:?}", p.coords)
            }
            _ => {}
        }
    }
    assert!(both > 300 && only_b > 50, "{both} {only_b}");
    assert!(
        b.summary.agree && b.summary.undefined == 0,
        "{:?}",
        b.summary
    );
    (a, only_b)
}

#[test]
fn stripping_the_outer_erfc_keeps_frames_and_verdicts_where_the_formula_is_defined() {
    use shearfree::{Expr, FoliationSpec, LevelSet, Params};
    let g = Axisymmetric;
    let src = "0.5*erfc((r - 1 + z^2.5)/(0.08*((z + 0.02)/0.6)^0.4))";
    let stripped = foliation("omega", src, g);
    let as_written = FoliationSpec::Level(LevelSet(
        Expr::parse(src, &["r", "z"], &Params::new()).unwrap(),
    ));
    // Most of the grid is defined either way; the tails only when stripped,
    // where the check as written is undefined.
    let (a, only_stripped) = written_against_stripped(&as_written, &stripped, &default_stress(g));
    assert!(!a.summary.agree && a.summary.undefined == only_stripped);
    // A non-monotone outer function is left alone: sin(u) is evaluated as written.
    let wave = foliation("omega", "sin(3*(r - 1 + z^2.5))", g);
    let f = ShearFreeFrame::at(g, &wave, 1.0, 0.3).unwrap();
    let direct = ShearFreeFrame::at(
        g,
        &LevelSet(Expr::parse("sin(3*(r - 1 + z^2.5))", &["r", "z"], &Params::new()).unwrap()),
        1.0,
        0.3,
    )
    .unwrap();
    assert_eq!(f, direct);
}

/// Rust code with its monotone outer function declared (`MonotoneOuter`) has
/// the frame of the code as written, orientation included, for every
/// function and either sign of the factor; the demo's declared erfc has the
/// demo's frames and verdicts where the code as written is defined, and
/// frames in the tails where it is not; an overflowing exp still makes the
/// point undefined; a zero factor is refused.
#[test]
fn declaring_the_monotone_outer_function_of_rust_code_keeps_frames_and_orientation() {
    use shearfree::ad::special;
    use shearfree::model::field::{Monotone, MonotoneOuter, ScalarField};
    use shearfree::{DualF64, LevelSet};

    /// f(u) as written, in any number type.
    fn outer<D: DualF64>(f: Monotone, u: D) -> D {
        match f {
            Monotone::Erfc => special::erfc(u),
            Monotone::Erf => special::erf(u),
            Monotone::Tanh => u.tanh(),
            Monotone::Exp => u.exp(),
            Monotone::Atan => u.atan(),
            Monotone::Sinh => u.sinh(),
        }
    }
    #[derive(Clone, Copy)]
    struct Written(Monotone, f64);
    impl ScalarField for Written {
        fn value<D: DualF64>(&self, r: D, z: D) -> D {
            outer(self.0, (r - z * 0.3 - 1.0) * 4.0) * self.1 + 0.25
        }
    }
    let core = shearfree::scalar_field!(|r, z| (r - z * 0.3 - 1.0) * 4.0);
    let g = Axisymmetric;
    let all = [
        Monotone::Erfc,
        Monotone::Erf,
        Monotone::Tanh,
        Monotone::Exp,
        Monotone::Atan,
        Monotone::Sinh,
    ];
    for f in all {
        for factor in [0.5, -2.0] {
            let declared = LevelSet(MonotoneOuter::new(f, factor, core, 0.25).unwrap());
            let written = LevelSet(Written(f, factor));
            for (h, z) in [(1.1, 0.2), (0.95, 0.4), (1.3, 0.05)] {
                let a = ShearFreeFrame::at(g, &declared, h, z).unwrap();
                let b = ShearFreeFrame::at(g, &written, h, z).unwrap();
                // The same angle, so e3 points the same way (not theta + pi).
                assert!(
                    (a.theta - b.theta).abs() < 1e-14,
                    "{f:?} {factor}: {a:?} {b:?}"
                );
                assert!((a.kappa1 - b.kappa1).abs() < 1e-13 * a.kappa1.abs().max(1.0));
                assert!((a.kappa3 - b.kappa3).abs() < 1e-13 * a.kappa3.abs().max(1.0));
            }
        }
    }
    // exp(u) overflows beyond u = 709.78: undefined as the code as written
    // is (u = 709.9 at r = 178.535, z = 0.2; 709.6 at r = 178.46); sinh
    // overflows on both sides; erfc there is bounded and the frame defined.
    let nonfinite = Some(Undefined::NonFinite { what: "omega" });
    let exp = LevelSet(MonotoneOuter::new(Monotone::Exp, 1.0, core, 0.0).unwrap());
    assert_eq!(exp.theta_jet(178.535, 0.2).err(), nonfinite);
    assert!(exp.theta_jet(178.46, 0.2).is_ok());
    assert!(exp.theta_jet(-178.0, 0.2).is_ok());
    let sinh = LevelSet(MonotoneOuter::new(Monotone::Sinh, -1.0, core, 0.0).unwrap());
    assert_eq!(sinh.theta_jet(178.7, 0.2).err(), nonfinite);
    assert_eq!(sinh.theta_jet(-178.0, 0.2).err(), nonfinite);
    assert!(sinh.theta_jet(178.46, 0.2).is_ok());
    let erfc = LevelSet(MonotoneOuter::new(Monotone::Erfc, 1.0, core, 0.0).unwrap());
    assert!(erfc.theta_jet(179.0, 0.2).is_ok());
    // omega as given, from the core's value.
    for f in all {
        let m = MonotoneOuter::new(f, -1.5, core, 0.25).unwrap();
        for u in [-0.7f64, 0.1, 1.3] {
            assert_eq!(m.omega_of_core(u), -1.5 * outer(f, u) + 0.25, "{f:?}");
            assert_eq!(m.sign(), if f == Monotone::Erfc { 1.0 } else { -1.0 });
        }
    }
    // The batch forms are the per-point ones: second order through a level
    // set, first order through an angle field.
    let pts: Vec<[f64; 2]> = (0..50)
        .map(|i| [0.9 + 0.01 * i as f64, 0.05 + 0.009 * i as f64])
        .collect();
    let declared = MonotoneOuter::new(Monotone::Erfc, 0.5, core, 0.0).unwrap();
    let level = LevelSet(declared);
    let angle = shearfree::AngleField(declared);
    let mut batch = vec![Err(Undefined::DegenerateGradient); pts.len()];
    level.theta_jets_into(&pts, &mut batch);
    for (p, b) in pts.iter().zip(&batch) {
        assert_eq!(
            b.as_ref().ok(),
            level.theta_jet(p[0], p[1]).ok().as_ref(),
            "{p:?}"
        );
    }
    angle.theta_jets_into(&pts, &mut batch);
    for (p, b) in pts.iter().zip(&batch) {
        assert_eq!(
            b.as_ref().ok(),
            angle.theta_jet(p[0], p[1]).ok().as_ref(),
            "{p:?}"
        );
    }
    for (factor, offset) in [(0.0, 0.0), (f64::NAN, 0.0), (1.0, f64::INFINITY)] {
        assert!(MonotoneOuter::new(Monotone::Tanh, factor, core, offset).is_err());
    }

    // The demo: declared against as written, over the zone and its tails.
    let s = DemoScene::default();
    let (declared, written) = (
        LevelSet(s.omega_through_erfc().unwrap()),
        LevelSet(s.omega()),
    );
    written_against_stripped(&written, &declared, &s.stress());
}
