//! The batch API: the same values as the per-point calls to rounding (the
//! batch runs a formula's tape block by block, with the chain rule in
//! another order of operations), bitwise the same whatever the thread count
//! or the blocking, with undefined points reported in place and for the same
//! reasons.

use crate::common;
use common::theta_law;
use shearfree::prelude::*;
use shearfree::{bulk_frame, bulk_residual};

fn points() -> Vec<[f64; 2]> {
    // A grid across the demo zone, with points on and behind the axis and in
    // the erfc tail, so that undefined points are part of the batch.
    let mut v = Vec::new();
    for i in 0..97 {
        for j in 0..61 {
            v.push([-0.05 + 1.6 * i as f64 / 96.0, 0.02 + 0.6 * j as f64 / 60.0]);
        }
    }
    v
}

/// The zone's omega as given (erfc kept, the formula's tape run as it is)
/// and the same level sets by their argument, whose frame is exact to
/// rounding.
fn scene() -> (FoliationSpec, FoliationSpec, Constitutive) {
    let params = Params::new();
    let vars = ["r", "z"];
    let fol = FoliationSpec::Level(LevelSet(
        Expr::parse("0.5*erfc((r - 1 + z^2.5)/0.02)", &vars, &params).unwrap(),
    ));
    let exact = FoliationSpec::Level(LevelSet(
        Expr::parse("-(r - 1 + z^2.5)", &vars, &params).unwrap(),
    ));
    let law = theta_law(Geometry::Axisymmetric);
    (fol, exact, law)
}

/// Per point, the largest difference between two defined results relative
/// to the point's largest magnitude (so the erfc tail, where everything is
/// small, is compared relatively), or None where one is undefined; when
/// `strict`, panics where only one of them is defined or the reasons differ.
fn rel_diffs<T>(
    a: &[Result<T, Undefined>],
    b: &[Result<T, Undefined>],
    strict: bool,
    fields: impl Fn(&T) -> Vec<f64>,
) -> Vec<Option<f64>> {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| match (x, y) {
            (Ok(x), Ok(y)) => {
                let (x, y) = (fields(x), fields(y));
                let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                Some(x.iter().zip(&y).fold(0.0f64, |m, (u, v)| {
                    assert!(u.is_finite() && v.is_finite());
                    m.max((u - v).abs() / scale)
                }))
            }
            (Err(e), Err(f)) => {
                assert!(!strict || e == f, "{e:?} against {f:?}");
                None
            }
            _ => {
                assert!(!strict, "one defined, the other not");
                None
            }
        })
        .collect()
}

/// The batch is as accurate as the per-point call: its largest error
/// against the exact values (the level sets' argument, without erfc) over
/// the scene is at most twice the per-point call's plus a few ulp. (Point
/// by point the two round the chain rule differently; where omega's
/// Hessian cancels, at u near 0 two and a half digits, either may be the
/// luckier one, so the comparison is over the scene.) Returns the largest
/// batch/per-point difference.
fn as_accurate<T>(
    batch: &[Result<T, Undefined>],
    single: &[Result<T, Undefined>],
    exact: &[Result<T, Undefined>],
    fields: impl Fn(&T) -> Vec<f64> + Copy,
) -> f64 {
    let worst = |d: Vec<Option<f64>>| d.into_iter().flatten().fold(0.0f64, f64::max);
    let b = worst(rel_diffs(batch, exact, false, fields));
    let s = worst(rel_diffs(single, exact, false, fields));
    assert!(
        s > 0.0 && b <= 2.0 * s + ROUNDING,
        "batch error {b:e}, per point {s:e}"
    );
    worst(rel_diffs(batch, single, true, fields))
}

fn residual_fields(v: &ResidualValues) -> Vec<f64> {
    let mut f = vec![
        v.theta,
        v.kappa1,
        v.kappa3,
        v.norm,
        v.relative.unwrap_or(0.0),
    ];
    f.extend(v.stress);
    f.extend(v.residual);
    f
}

fn frame_fields(f: &ShearFreeFrame) -> Vec<f64> {
    let mut v = vec![
        f.theta,
        f.kappa1,
        f.kappa3,
        f.grad_theta[0],
        f.grad_theta[1],
    ];
    v.extend(f.e.iter().flatten());
    v.extend(f.connection.iter().flatten().flatten());
    v
}

/// A few ulp of the point's largest magnitude.
const ROUNDING: f64 = 8.0 * f64::EPSILON;

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn batch_residual_is_the_per_point_call_to_rounding_and_the_same_bits_on_any_split() {
    let (fol, exact, law) = scene();
    let g = Geometry::Axisymmetric;
    let pts = points();
    let per_point = |f: &FoliationSpec| -> Vec<_> {
        pts.iter()
            .map(|p| residual_with(g, f, &law, law.body, p[0], p[1]))
            .collect()
    };
    let (single, exact) = (per_point(&fol), per_point(&exact));
    let undefined = single.iter().filter(|r| r.is_err()).count();
    assert!(undefined > 0 && undefined < pts.len() / 2, "{undefined}");
    let mut seq = vec![Err(Undefined::DegenerateGradient); pts.len()];
    bulk_residual(g, &fol, &law, law.body, &pts, &mut seq).unwrap();
    let d = as_accurate(&seq, &single, &exact, residual_fields);
    assert!(d > 0.0 && d < 1e-11, "batch against per point: {d:e}");
    for threads in [1, 2, 3] {
        let mut out = vec![Err(Undefined::DegenerateGradient); pts.len()];
        in_pool(threads, || {
            residual_into(g, &fol, &law, law.body, &pts, &mut out)
        })
        .unwrap();
        assert!(out == seq, "{threads} threads changed a result");
    }
    // Any split into calls gives the same bits (odd sizes, across blocks).
    let mut pieces = vec![Err(Undefined::DegenerateGradient); pts.len()];
    let mut start = 0;
    for n in [1, 63, 65, 1000, 1025].into_iter().cycle() {
        let end = (start + n).min(pts.len());
        bulk_residual(
            g,
            &fol,
            &law,
            law.body,
            &pts[start..end],
            &mut pieces[start..end],
        )
        .unwrap();
        start = end;
        if start == pts.len() {
            break;
        }
    }
    assert!(pieces == seq, "a split into calls changed a result");
}

#[test]
fn batch_frame_is_the_per_point_call_to_rounding_and_the_same_bits_on_any_thread_count() {
    let (fol, exact, _) = scene();
    let g = Geometry::Axisymmetric;
    let pts = points();
    let per_point = |f: &FoliationSpec| -> Vec<_> {
        pts.iter()
            .map(|p| ShearFreeFrame::at(g, f, p[0], p[1]))
            .collect()
    };
    let (single, exact) = (per_point(&fol), per_point(&exact));
    assert!(single
        .iter()
        .any(|f| matches!(f, Err(Undefined::OnAxis { .. }))));
    let mut seq = vec![Err(Undefined::DegenerateGradient); pts.len()];
    bulk_frame(g, &fol, &pts, &mut seq).unwrap();
    let d = as_accurate(&seq, &single, &exact, frame_fields);
    assert!(d > 0.0 && d < 1e-11, "batch against per point: {d:e}");
    for threads in [1, 2] {
        let mut out = vec![Err(Undefined::DegenerateGradient); pts.len()];
        in_pool(threads, || frame_into(g, &fol, &pts, &mut out)).unwrap();
        assert!(out == seq, "{threads} threads changed a result");
    }
}

#[test]
fn a_wrong_output_length_is_an_error_not_a_panic() {
    let (fol, _, law) = scene();
    let pts = points();
    let mut out = vec![Err(Undefined::DegenerateGradient); pts.len() - 1];
    let e =
        residual_into(Geometry::Axisymmetric, &fol, &law, law.body, &pts, &mut out).unwrap_err();
    assert!(e.to_string().contains("one entry per point"), "{e}");
    let mut frames = vec![Err(Undefined::DegenerateGradient); 3];
    assert!(frame_into(Geometry::Axisymmetric, &fol, &pts, &mut frames).is_err());
}

/// A compiled level set's batch residual is the per-point one bit for bit
/// (both take sin and cos of theta from the unit normal; the demo's omega
/// as written, flipped and not), on and off the zone.
#[test]
fn compiled_level_set_residual_is_the_per_point_one_bit_for_bit() {
    use shearfree::model::foliation::Oriented;
    use shearfree::studies::demo::DemoScene;
    let scene = DemoScene::default();
    let body = BodyForce {
        rho_g: scene.rho_g,
        incline: 0.0,
    };
    let g = Geometry::Axisymmetric;
    let pts = points();
    for flip in [false, true] {
        let fol = Oriented {
            inner: LevelSet(scene.omega()),
            flip,
        };
        let mut batch = vec![Err(Undefined::DegenerateGradient); pts.len()];
        bulk_residual(g, &fol, &scene.stress(), body, &pts, &mut batch).unwrap();
        let mut defined = 0;
        for (p, b) in pts.iter().zip(&batch) {
            let one = residual_with(g, &fol, &scene.stress(), body, p[0], p[1]);
            defined += one.is_ok() as usize;
            assert!(one == *b, "{p:?}: {one:?} against {b:?}");
        }
        assert!(defined > pts.len() / 2, "{defined}");
    }
}

/// The default batch form of `Foliation::theta_jets_into` (point by point),
/// which a curve family takes: each entry is `theta_jet` at its point, the
/// undefined points included.
#[test]
fn the_default_batch_jets_are_the_per_point_jets() {
    let fam = CurveFamily::new(shearfree::scalar_field!(|z, a| a + z * z * 0.5));
    let pts = [[1.1, 0.2], [0.5, 0.7], [f64::NAN, 0.3], [2.0, 0.4]];
    let mut out = vec![Err(Undefined::DegenerateGradient); pts.len()];
    fam.theta_jets_into(&pts, &mut out);
    for (p, o) in pts.iter().zip(&out) {
        assert_eq!(*o, fam.theta_jet(p[0], p[1]), "at {p:?}");
    }
    assert_eq!(out.iter().filter(|o| o.is_ok()).count(), 3);
    // The same through the orientation, as given and reversed.
    for flip in [false, true] {
        let fol = shearfree::model::foliation::Oriented {
            inner: fam.clone(),
            flip,
        };
        let mut out = vec![Err(Undefined::DegenerateGradient); pts.len()];
        fol.theta_jets_into(&pts, &mut out);
        for (p, o) in pts.iter().zip(&out) {
            assert_eq!(*o, fol.theta_jet(p[0], p[1]), "flip {flip}, at {p:?}");
        }
    }
}

/// `Oriented::auto` reverses e3 when more than half of the defined points
/// are clearly backwards (cos(theta) < -0.5): at exactly half it keeps the
/// foliation as given; undefined points are not counted.
#[test]
fn the_orientation_flips_on_a_majority_of_clearly_backward_points_only() {
    use shearfree::model::foliation::Orientation;
    let half = Orientation::survey([Some(0.1), Some(3.0), None], true);
    assert_eq!(
        (half.flip, half.defined, half.backwards_after),
        (false, 2, 1)
    );
    let most = Orientation::survey([Some(0.1), Some(3.0), Some(-2.9), None], true);
    assert_eq!(
        (most.flip, most.defined, most.backwards_after),
        (true, 3, 1)
    );
    let as_given = Orientation::survey([Some(3.0), Some(-2.9)], false);
    assert_eq!((as_given.flip, as_given.backwards_after), (false, 2));
}

/// The reversed frame's angle is theta + pi wrapped to (-pi, pi]: a
/// horizontal e1 (theta = 0) turns to pi, not to -pi.
#[test]
fn a_reversed_frame_of_theta_zero_has_theta_pi() {
    use shearfree::model::foliation::Oriented;
    let fol = Oriented {
        inner: AngleField(shearfree::scalar_field!(|x, z| x * 0.0 + z * 0.0)),
        flip: true,
    };
    assert_eq!(fol.theta_jet(0.5, 0.5).unwrap().re, std::f64::consts::PI);
    let tilted = Oriented {
        inner: AngleField(shearfree::scalar_field!(|x, z| x * 0.0 + z * 0.0 + 0.25)),
        flip: true,
    };
    assert_eq!(
        tilted.theta_jet(0.5, 0.5).unwrap().re,
        0.25 - std::f64::consts::PI
    );
}
