//! The batch API: the same values as the per-point calls, whatever the
//! thread count, with undefined points reported in place.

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

fn scene() -> (FoliationSpec, Constitutive) {
    let params = Params::new();
    let fol = FoliationSpec::from_formula(
        "omega",
        "0.5*erfc((r - 1 + z^2.5)/0.02)",
        Geometry::Axisymmetric,
        "A",
        &params,
    )
    .unwrap();
    let law = Constitutive::from_formulas(
        Geometry::Axisymmetric,
        shearfree::model::constitutive::LawFormulas {
            mu: "0.4*(1 - 0.75*theta^2)",
            nu: "1 + 0.1*theta",
            pressure: "hydrostatic",
        },
        0.6,
        BodyForce {
            rho_g: 1.0,
            incline: 0.0,
        },
        &params,
    )
    .unwrap();
    (fol, law)
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn batch_residual_equals_the_per_point_call_on_any_thread_count() {
    let (fol, law) = scene();
    let g = Geometry::Axisymmetric;
    let pts = points();
    let single: Vec<_> = pts
        .iter()
        .map(|p| residual_with(g, &fol, &law, law.body, p[0], p[1]))
        .collect();
    let undefined = single.iter().filter(|r| r.is_err()).count();
    assert!(undefined > 0 && undefined < pts.len() / 2, "{undefined}");
    for threads in [1, 2, 3] {
        let mut out = vec![Err(Undefined::DegenerateGradient); pts.len()];
        in_pool(threads, || {
            residual_into(g, &fol, &law, law.body, &pts, &mut out)
        })
        .unwrap();
        assert_eq!(out, single, "{threads} threads");
    }
    let mut seq = vec![Err(Undefined::DegenerateGradient); pts.len()];
    bulk_residual(g, &fol, &law, law.body, &pts, &mut seq).unwrap();
    assert_eq!(seq, single);
}

#[test]
fn batch_frame_equals_the_per_point_call_on_any_thread_count() {
    let (fol, _) = scene();
    let g = Geometry::Axisymmetric;
    let pts = points();
    let single: Vec<_> = pts
        .iter()
        .map(|p| ShearFreeFrame::at(g, &fol, p[0], p[1]))
        .collect();
    assert!(single
        .iter()
        .any(|f| matches!(f, Err(Undefined::OnAxis { .. }))));
    for threads in [1, 2] {
        let mut out = vec![Err(Undefined::DegenerateGradient); pts.len()];
        in_pool(threads, || frame_into(g, &fol, &pts, &mut out)).unwrap();
        assert_eq!(out, single, "{threads} threads");
    }
    let mut seq = vec![Err(Undefined::DegenerateGradient); pts.len()];
    bulk_frame(g, &fol, &pts, &mut seq).unwrap();
    assert_eq!(seq, single);
}

#[test]
fn a_wrong_output_length_is_an_error_not_a_panic() {
    let (fol, law) = scene();
    let pts = points();
    let mut out = vec![Err(Undefined::DegenerateGradient); pts.len() - 1];
    let e =
        residual_into(Geometry::Axisymmetric, &fol, &law, law.body, &pts, &mut out).unwrap_err();
    assert!(e.to_string().contains("one entry per point"), "{e}");
    let mut frames = vec![Err(Undefined::DegenerateGradient); 3];
    assert!(frame_into(Geometry::Axisymmetric, &fol, &pts, &mut frames).is_err());
}
