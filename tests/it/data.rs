//! Foliations from sampled data: formats, bad input, accuracy against the
//! exact foliation and calibration of the error bars (issue 12).

use crate::common;
use common::*;
use shearfree::kernel::frame::ShearFreeFrame;
use shearfree::kernel::uncertainty::frame_std;
use shearfree::model::field::ScalarField;
use shearfree::model::foliation::LevelSet;
use shearfree::model::geometry::Geometry;
use shearfree::model::sampled::{SampledField, SampledFoliation};
use shearfree::model::table::{GridSamples, Samples, ScatteredSamples};
use shearfree::numerics::pspline::PSplineOptions;

/// Samples of `f` on the grid h0:dh:h1 x z0:dz:z1 with relative noise `noise`
/// (Gaussian, std noise times the field's range 1).
fn sample<F: ScalarField>(
    f: &F,
    g: Geometry,
    h: [f64; 2],
    z: [f64; 2],
    step: f64,
    noise: f64,
    seed: u64,
) -> GridSamples {
    let nh = ((h[1] - h[0]) / step).round() as usize + 1;
    let nz = ((z[1] - z[0]) / step).round() as usize + 1;
    let hs: Vec<f64> = (0..nh).map(|i| h[0] + step * i as f64).collect();
    let zs: Vec<f64> = (0..nz).map(|j| z[0] + step * j as f64).collect();
    let mut rng = Rng(seed);
    let mut omega = Vec::with_capacity(nh * nz);
    for &a in &hs {
        for &b in &zs {
            omega.push(f.value(a, b) + noise * rng.normal());
        }
    }
    GridSamples {
        geometry: g,
        h: hs,
        z: zs,
        omega,
        source: "omega".into(),
    }
}

/// A wider planar tanh zone, for the scattered-data test's coarser spline.
#[derive(Clone, Copy)]
struct WideTanh;
impl ScalarField for WideTanh {
    fn value<D: shearfree::ad::DualF64>(&self, x: D, z: D) -> D {
        let centre = z * z * 0.5;
        let w = z * 0.1 + 0.15;
        (((x - centre) / w).tanh() + 1.0) * 0.5
    }
}

/// A planar tanh zone bending and widening upwards.
#[derive(Clone, Copy)]
struct Tanh;
impl ScalarField for Tanh {
    fn value<D: shearfree::ad::DualF64>(&self, x: D, z: D) -> D {
        let centre = z * z * 0.5;
        let w = z * 0.1 + 0.06;
        (((x - centre) / w).tanh() + 1.0) * 0.5
    }
}

struct Stats {
    theta: Vec<f64>,
    k1: Vec<f64>,
    k3: Vec<f64>,
    covered: usize,
    values: usize,
    /// The same count for |grad omega| (`FrameStd::grad_omega`).
    grad_covered: usize,
    grad_values: usize,
    /// The same for omega itself, with the fit's posterior std (what the
    /// Python binding's `evaluate` returns as `omega_std`).
    value_covered: usize,
}

fn compare<F: ScalarField>(
    exact: &F,
    s: &GridSamples,
    pts: &[[f64; 2]],
    opt: &PSplineOptions,
) -> Stats {
    let field = SampledField::fit(s, opt).unwrap();
    compare_fitted(exact, &SampledFoliation::new(field), pts)
}

/// The fitted frame against the exact one at `pts` in the zone.
fn compare_fitted<F: ScalarField>(exact: &F, fol: &SampledFoliation, pts: &[[f64; 2]]) -> Stats {
    let g = fol.field.geometry;
    let ex = LevelSet(exact);
    let mut st = Stats {
        theta: vec![],
        k1: vec![],
        k3: vec![],
        covered: 0,
        values: 0,
        grad_covered: 0,
        grad_values: 0,
        value_covered: 0,
    };
    for p in pts {
        let w = exact.value(p[0], p[1]);
        if !(0.1..=0.9).contains(&w) {
            continue;
        }
        let (Ok(a), Ok(b), Ok(sd)) = (
            ShearFreeFrame::at(g, fol, p[0], p[1]),
            ShearFreeFrame::at(g, &ex, p[0], p[1]),
            frame_std(fol, p[0], p[1]),
        ) else {
            continue;
        };
        let dt = wrap(a.theta - b.theta).abs();
        let d1 = (a.kappa1 - b.kappa1).abs() / b.kappa1.abs().max(1.0);
        let d3 = (a.kappa3 - b.kappa3).abs() / b.kappa3.abs().max(1.0);
        st.theta.push(dt);
        st.k1.push(d1);
        st.k3.push(d3);
        for (d, s) in [
            (dt, sd.theta),
            ((a.kappa1 - b.kappa1).abs(), sd.kappa1),
            ((a.kappa3 - b.kappa3).abs(), sd.kappa3),
        ] {
            st.values += 1;
            if d <= 2.0 * s {
                st.covered += 1;
            }
        }
        // |grad omega| of the fit against the exact one (central
        // differences of the exact field, error about 1e-9).
        let (v, g, _) = fol.field.jet(p[0], p[1]);
        let sv = fol.field.omega_std(p[0], p[1]);
        st.value_covered += usize::from((v - w).abs() <= 2.0 * sv);
        let d = 1e-5;
        let exact_grad = (exact.value(p[0] + d, p[1]) - exact.value(p[0] - d, p[1]))
            .hypot(exact.value(p[0], p[1] + d) - exact.value(p[0], p[1] - d))
            / (2.0 * d);
        st.grad_values += 1;
        if (g[0].hypot(g[1]) - exact_grad).abs() <= 2.0 * sd.grad_omega {
            st.grad_covered += 1;
        }
    }
    st
}

fn wrap(d: f64) -> f64 {
    (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}
fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}
fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn interior(h: [f64; 2], z: [f64; 2], n: usize) -> Vec<[f64; 2]> {
    let mut pts = vec![];
    for i in 0..n {
        for j in 0..n {
            pts.push([
                h[0] + (h[1] - h[0]) * (i as f64 + 0.5) / n as f64,
                z[0] + (z[1] - z[0]) * (j as f64 + 0.5) / n as f64,
            ]);
        }
    }
    pts
}

/// An erfc zone resolved by the grid (W from 0.05 to 0.08 over 5-8 grid
/// spacings of 0.01), bending like Fenistein's Rc(z).
#[derive(Clone, Copy)]
struct Erfc;
impl ScalarField for Erfc {
    fn value<D: shearfree::ad::DualF64>(&self, r: D, z: D) -> D {
        let rc = -shearfree::ad::special::powf(z, 2.5) + 1.0;
        let w = z * 0.05 + 0.05;
        shearfree::ad::special::erfc((r - rc) / w) * 0.5
    }
}

const ERFC_BOX: ([f64; 2], [f64; 2]) = ([0.6, 1.2], [0.0, 0.6]);
const TANH_BOX: ([f64; 2], [f64; 2]) = ([-0.4, 0.6], [0.0, 0.6]);

fn erfc_stats(noise: f64, seed: u64) -> Stats {
    let (h, z) = ERFC_BOX;
    let s = sample(&Erfc, Geometry::Axisymmetric, h, z, 0.01, noise, seed);
    compare(&Erfc, &s, &interior(h, z, 40), &PSplineOptions::default())
}

fn tanh_stats(noise: f64, seed: u64) -> Stats {
    let (h, z) = TANH_BOX;
    let s = sample(&Tanh, Geometry::Planar, h, z, 0.01, noise, seed);
    compare(&Tanh, &s, &interior(h, z, 40), &PSplineOptions::default())
}

/// Issue 12's accuracy targets, noise-free, grid spacing 0.01: theta within
/// 2e-3 rad, kappa1 and kappa3 within 2 % of max(1, |kappa|) in the zone
/// (0.1 <= omega <= 0.9, away from the masked edge band).
#[test]
fn noise_free_samples_give_the_exact_frame() {
    for (name, st) in [("erfc", erfc_stats(0.0, 1)), ("tanh", tanh_stats(0.0, 1))] {
        assert!(
            st.theta.len() > 200,
            "{name}: only {} zone points",
            st.theta.len()
        );
        assert!(max(&st.theta) < 2e-3, "{name}: theta {:e}", max(&st.theta));
        assert!(max(&st.k1) < 0.02, "{name}: kappa1 {:e}", max(&st.k1));
        assert!(max(&st.k3) < 0.02, "{name}: kappa3 {:e}", max(&st.k3));
    }
}

/// With 0.5 % noise: theta within 0.03 rad, median kappa1 error below 0.25,
/// and the 2-sigma bands covering the truth at >= 75 % of the zone's
/// (theta, kappa1, kappa3) values per seed and 90-98 % over the three
/// seeds of both zones (tests/it/calibration.rs asserts the calibration per
/// quantity on more zones and draws; one seed's coverage is no measure of
/// it, as the fit's errors are correlated across the zone). The bands of
/// |grad omega|, which the noise gate uses, are the larger of the
/// bias-aware error and the posterior, and cover it at 90 % or more on
/// average; those of omega itself (the fit's posterior std) at 90-98 %
/// (measured: 88-97 % per seed; the sandwich gave 80-92 %).
#[test]
fn noisy_samples_within_targets_and_bands_cover_the_truth() {
    let (mut covers, mut grad_covers, mut value_covers) = (vec![], vec![], vec![]);
    for seed in [11, 12, 13] {
        for (name, st) in [
            ("erfc", erfc_stats(0.005, seed)),
            ("tanh", tanh_stats(0.005, seed)),
        ] {
            assert!(
                st.theta.len() > 200,
                "{name}/{seed}: {} points",
                st.theta.len()
            );
            assert!(
                max(&st.theta) < 0.03,
                "{name}/{seed}: theta {:e}",
                max(&st.theta)
            );
            assert!(
                median(&st.k1) < 0.25,
                "{name}/{seed}: kappa1 median {:e}",
                median(&st.k1)
            );
            let cover = st.covered as f64 / st.values as f64;
            assert!(cover >= 0.75, "{name}/{seed}: coverage {cover}");
            covers.push(cover);
            grad_covers.push(st.grad_covered as f64 / st.grad_values as f64);
            let value_cover = st.value_covered as f64 / st.grad_values as f64;
            assert!(
                (0.85..0.99).contains(&value_cover),
                "{name}/{seed}: omega coverage {value_cover}"
            );
            value_covers.push(value_cover);
        }
    }
    let mean = covers.iter().sum::<f64>() / covers.len() as f64;
    assert!(
        (0.90..=0.98).contains(&mean),
        "mean coverage {mean} (nominal 0.95)"
    );
    let mean = grad_covers.iter().sum::<f64>() / grad_covers.len() as f64;
    assert!(mean >= 0.90, "mean |grad omega| coverage {mean}");
    let mean = value_covers.iter().sum::<f64>() / value_covers.len() as f64;
    assert!(
        (0.90..=0.98).contains(&mean),
        "mean omega coverage {mean} (nominal 0.95)"
    );
}

/// The noise estimate recovers the noise that was added.
#[test]
fn the_noise_estimate_is_the_noise_added() {
    for sigma in [0.002, 0.005, 0.02] {
        let (h, z) = ERFC_BOX;
        let s = sample(&Erfc, Geometry::Axisymmetric, h, z, 0.01, sigma, 5);
        let f = SampledField::fit(&s, &PSplineOptions::default()).unwrap();
        let est = f.spline().noise;
        assert!(
            (est / sigma - 1.0).abs() < 0.05,
            "sigma {sigma}: estimated {est}"
        );
    }
}

/// Outside the data, near its edge and in the tails the frame is undefined
/// with the reason; inside the zone it is defined.
#[test]
fn masked_regions_say_why() {
    let (h, z) = ERFC_BOX;
    let s = sample(&Erfc, Geometry::Axisymmetric, h, z, 0.01, 0.005, 3);
    let fol = SampledFoliation::new(SampledField::fit(&s, &PSplineOptions::default()).unwrap());
    use shearfree::error::Undefined;
    let at = |r, z| ShearFreeFrame::at(Geometry::Axisymmetric, &fol, r, z);
    assert!(at(0.95, 0.3).is_ok());
    assert!(matches!(at(1.5, 0.3), Err(Undefined::OutsideData { .. })));
    assert!(matches!(
        at(0.95, 0.595),
        Err(Undefined::NearDataEdge { .. })
    ));
    // Far outside the zone omega is 0 within noise.
    assert!(
        matches!(at(1.15, 0.1), Err(Undefined::BelowNoise { .. })),
        "{:?}",
        at(1.15, 0.1)
    );
}

/// The noise gate compares |grad omega| with the noise of the derivative
/// along the unit normal, so it does not depend on omega's units: data
/// scaled by 4 (exact in binary) give a gradient and a standard deviation
/// 4 times larger, and the same decision.
#[test]
fn the_noise_gate_does_not_depend_on_the_units_of_omega() {
    use shearfree::error::Undefined;
    let (h, z) = ERFC_BOX;
    let s = sample(&Erfc, Geometry::Axisymmetric, h, z, 0.01, 0.005, 3);
    let mut scaled = s.clone();
    scaled.omega.iter_mut().for_each(|w| *w *= 4.0);
    let fit = |s: &GridSamples| {
        SampledFoliation::new(SampledField::fit(s, &PSplineOptions::default()).unwrap())
    };
    let (mut fol, mut fol4) = (fit(&s), fit(&scaled));
    let gate_at = |fol: &mut SampledFoliation, gate: f64, r: f64, z: f64| {
        fol.noise_gate = gate;
        match fol.admit(r, z) {
            Err(Undefined::BelowNoise { gradient, std, .. }) => Some((gradient, std)),
            other => {
                assert!(other.is_ok(), "{other:?}");
                None
            }
        }
    };
    // In the zone (gradient about 9, along h) with a gate too high to pass,
    // and in the tail, below the default gate.
    for (gate, r, z) in [(1e9, 0.95, 0.3), (3.0, 1.15, 0.1)] {
        let (g1, s1) = gate_at(&mut fol, gate, r, z).unwrap();
        let (g4, s4) = gate_at(&mut fol4, gate, r, z).unwrap();
        assert!(s1 > 0.0 && g1 > 0.0, "{g1} {s1}");
        assert!((g4 / g1 / 4.0 - 1.0).abs() < 1e-9, "gradient {g1} -> {g4}");
        assert!((s4 / s1 / 4.0 - 1.0).abs() < 1e-9, "std {s1} -> {s4}");
    }
    // Both pass the default gate in the zone.
    assert_eq!(gate_at(&mut fol, 3.0, 0.95, 0.3), None);
    assert_eq!(gate_at(&mut fol4, 3.0, 0.95, 0.3), None);
    // The gate's standard deviation is the |grad omega| error bar that
    // frame_std reports: the posterior (measured here 0.063; the sandwich,
    // which the gate took before, 0.044).
    let (_, gate_std) = gate_at(&mut fol, 1e9, 0.95, 0.3).unwrap();
    fol.noise_gate = 0.0;
    let bar = frame_std(&fol, 0.95, 0.3).unwrap().grad_omega;
    assert!((gate_std / bar - 1.0).abs() < 1e-12, "{gate_std} {bar}");
}

/// Samples of `f` at `n` points uniform in the box, none within `hole.1` of
/// `hole.0`, with Gaussian noise.
#[allow(clippy::too_many_arguments)]
fn scattered<F: ScalarField>(
    f: &F,
    g: Geometry,
    h: [f64; 2],
    z: [f64; 2],
    n: usize,
    noise: f64,
    seed: u64,
    hole: ([f64; 2], f64),
) -> Samples {
    let mut rng = Rng(seed);
    let (mut hs, mut zs, mut omega) = (vec![], vec![], vec![]);
    while omega.len() < n {
        let (a, b) = (rng.uniform(h[0], h[1]), rng.uniform(z[0], z[1]));
        if (a - hole.0[0]).hypot(b - hole.0[1]) < hole.1 {
            continue;
        }
        hs.push(a);
        zs.push(b);
        omega.push(f.value(a, b) + noise * rng.normal());
    }
    scattered_samples(g, hs, zs, omega)
}

/// Scattered samples of omega at the points (hs[i], zs[i]).
fn scattered_samples(g: Geometry, hs: Vec<f64>, zs: Vec<f64>, omega: Vec<f64>) -> Samples {
    let n = hs.len();
    Samples::Scattered(ScatteredSamples {
        geometry: g,
        h: hs,
        z: zs,
        omega,
        source: "omega".into(),
        distinct: [n, n],
    })
}

/// Scattered samples (issue 12: "points may be a full grid or scattered"):
/// the noise estimate is the noise added, the frame is close to the exact
/// one and its 2-sigma bands cover the truth at about 95 % of the zone's
/// (theta, kappa1, kappa3) values; a hole in the data is masked with the
/// reason. Few segments, because the scattered fit's eigenproblems are slow
/// in unoptimised test builds.
#[test]
fn scattered_samples_give_calibrated_frames_and_mask_their_gaps() {
    let cover: Vec<[f64; 3]> = [21, 22, 23, 24].map(scattered_coverage).to_vec();
    let mean = |k: usize| cover.iter().map(|c| c[k]).sum::<f64>() / cover.len() as f64;
    // Calibrated, not vacuous: bands that covered everything would say
    // nothing (nominal 2-sigma coverage 95 %).
    assert!(
        (0.88..=0.99).contains(&mean(0)),
        "mean coverage {}",
        mean(0)
    );
    // |grad omega| and omega (measured on these seeds: 73-100 % and 75-100 %
    // per seed, 88 % and 89 % on average; over twelve seeds 94.6 % and
    // 94.3 %, `scattered_coverage_over_twelve_seeds`). The errors of a
    // smooth fit are correlated across the zone, so one seed's coverage is
    // near 1 or well below it, and only the mean over seeds is a measure.
    for (k, what) in [(1, "|grad omega|"), (2, "omega")] {
        assert!(
            (0.85..=0.99).contains(&mean(k)),
            "mean {what} coverage {}",
            mean(k)
        );
    }
}

/// The calibration of the scattered fit's bands over twelve noise seeds, as
/// docs/data.md reports it: `cargo test --release --test data --
/// --ignored scattered_coverage_over_twelve_seeds --nocapture` (2 s; in a
/// debug build about 3 min, so it is not in the default run).
#[test]
#[ignore]
fn scattered_coverage_over_twelve_seeds() {
    let cover: Vec<[f64; 3]> = (21..33).map(scattered_coverage).collect();
    println!("seed  frame  |grad omega|  omega");
    for (seed, c) in (21..33).zip(&cover) {
        println!("{seed:4}  {:.3}  {:.3}         {:.3}", c[0], c[1], c[2]);
    }
    let mean = |k: usize| cover.iter().map(|c| c[k]).sum::<f64>() / cover.len() as f64;
    println!(
        "mean  {:.3}  {:.3}         {:.3}",
        mean(0),
        mean(1),
        mean(2)
    );
    for k in 0..3 {
        assert!(
            (0.90..=0.99).contains(&mean(k)),
            "mean coverage {}",
            mean(k)
        );
    }
}

/// The scattered fit of the tanh zone with noise seed `seed`: checks the
/// noise estimate, the accuracy and the gap mask, and returns the 2-sigma
/// coverage of (theta, kappa1, kappa3), |grad omega| and omega.
fn scattered_coverage(seed: u64) -> [f64; 3] {
    use shearfree::error::Undefined;
    let (h, z) = TANH_BOX;
    let opt = PSplineOptions {
        segments: Some(SCATTERED_SEGMENTS),
        ..Default::default()
    };
    let hole = ([0.3, 0.3], 0.1);
    let s = scattered(
        &WideTanh,
        Geometry::Planar,
        h,
        z,
        SCATTERED_POINTS,
        0.005,
        seed,
        hole,
    );
    let field = SampledField::fit_samples(&s, &opt).unwrap();
    assert_eq!(field.grid, None);
    let sigma = field.spline().noise;
    assert!((sigma / 0.005 - 1.0).abs() < 0.1, "noise {sigma}");
    let fol = SampledFoliation::new(field);
    let st = compare_fitted(&WideTanh, &fol, &interior(h, z, 40));
    assert!(st.theta.len() > 100, "{} points", st.theta.len());
    assert!(max(&st.theta) < 0.05, "theta {:e}", max(&st.theta));
    assert!(median(&st.k1) < 0.25, "kappa1 median {:e}", median(&st.k1));
    let cover = st.covered as f64 / st.values as f64;
    assert!(cover >= 0.75, "coverage {cover}");
    let at = |a, b| ShearFreeFrame::at(Geometry::Planar, &fol, a, b);
    assert!(
        matches!(at(0.3, 0.3), Err(Undefined::SparseData { own: 0, .. })),
        "{:?}",
        at(0.3, 0.3)
    );
    assert!(matches!(at(0.7, 0.3), Err(Undefined::OutsideData { .. })));
    let n = st.grad_values as f64;
    [
        cover,
        st.grad_covered as f64 / n,
        st.value_covered as f64 / n,
    ]
}

/// Points of the scattered test and its segments.
const SCATTERED_POINTS: usize = 1200;
const SCATTERED_SEGMENTS: [usize; 2] = [12, 8];

/// A grid fit counts its samples as the grid's values (the fit report and
/// its outlier note read the count), on a grid that is not square.
#[test]
fn a_grid_fit_counts_the_grid_values() {
    let (h, z) = TANH_BOX;
    let g = sample(&Tanh, Geometry::Planar, h, z, 0.02, 0.005, 4);
    let (nh, nz) = (g.h.len(), g.z.len());
    assert!(nh != nz && nh > 2 && nz > 2, "{nh} x {nz}");
    let f = SampledField::fit(&g, &PSplineOptions::default()).unwrap();
    assert_eq!((f.samples, f.grid), (nh * nz, Some([nh, nz])));
}

/// The trusted region of a fit on data away from the origin and not of unit
/// width: `EDGE_SEGMENTS` spline segments inside each of the four edges
/// are masked (each band on its own), the rest is trusted; in scattered
/// data, a hole is masked where it is.
#[test]
fn the_edge_bands_and_the_gaps_are_where_the_data_are() {
    use shearfree::error::Undefined;
    use shearfree::model::sampled::EDGE_SEGMENTS;
    let (h, z) = ([1.0, 3.0], [0.5, 1.5]);
    let g = sample(&Tanh, Geometry::Planar, h, z, 0.05, 0.0, 4);
    let f = SampledField::fit(&g, &PSplineOptions::default()).unwrap();
    let [mh, mz] = f.spline().segments();
    let m = f.edge_margin();
    assert!(
        (m[0] - EDGE_SEGMENTS * 2.0 / mh as f64).abs() < 1e-15,
        "{m:?}"
    );
    assert!(
        (m[1] - EDGE_SEGMENTS * 1.0 / mz as f64).abs() < 1e-15,
        "{m:?}"
    );
    let (hc, zc) = (2.0, 1.0);
    assert!(f.trusted_region(hc, zc).is_ok());
    for (a, b) in [
        (h[0] + 0.5 * m[0], zc),
        (h[1] - 0.5 * m[0], zc),
        (hc, z[0] + 0.5 * m[1]),
        (hc, z[1] - 0.5 * m[1]),
    ] {
        let r = f.trusted_region(a, b);
        assert!(
            matches!(r, Err(Undefined::NearDataEdge { .. })),
            "({a}, {b}): {r:?}"
        );
    }
    // On a band's inner border itself the point is trusted.
    for (a, b) in [
        (h[0] + m[0], zc),
        (h[1] - m[0], zc),
        (hc, z[0] + m[1]),
        (hc, z[1] - m[1]),
    ] {
        assert!(
            f.trusted_region(a, b).is_ok(),
            "({a}, {b}): {:?}",
            f.trusted_region(a, b)
        );
    }
    assert!(f
        .trusted_region(h[0] + 1.01 * m[0], z[1] - 1.01 * m[1])
        .is_ok());
    // Scattered points with a hole: the hole, and only the hole, is a gap.
    let s = scattered(
        &Tanh,
        Geometry::Planar,
        [1.0, 4.0],
        [0.5, 2.5],
        1200,
        0.0,
        7,
        ([2.5, 1.5], 0.3),
    );
    let opt = PSplineOptions {
        segments: Some(SCATTERED_SEGMENTS),
        ..Default::default()
    };
    let f = SampledField::fit_samples(&s, &opt).unwrap();
    assert!(
        matches!(
            f.trusted_region(2.5, 1.5),
            Err(Undefined::SparseData { own: 0, .. })
        ),
        "{:?}",
        f.trusted_region(2.5, 1.5)
    );
    // Just inside each edge band (EDGE_SEGMENTS segments of 0.25) the
    // points are trusted: none of them is near the hole.
    let [m0, m1] = f.edge_margin();
    let (lo, hi) = (
        [1.0 + m0 + 0.05, 0.5 + m1 + 0.05],
        [4.0 - m0 - 0.05, 2.5 - m1 - 0.05],
    );
    for p in [lo, hi, [2.0, hi[1]], [3.0, lo[1]]] {
        assert!(
            f.trusted_region(p[0], p[1]).is_ok(),
            "{p:?}: {:?}",
            f.trusted_region(p[0], p[1])
        );
    }
}

/// The gap mask counts the samples of the 3 x 3 spline cells around a
/// point: with a 3 x 3 block of cells emptied but for k samples in its
/// centre cell, k = 8 is a gap (fewer than `MIN_LOCAL_SAMPLES` = 9) and
/// k = 9 is not.
#[test]
fn a_gap_is_fewer_than_nine_samples_in_the_cells_around_a_point() {
    use shearfree::error::Undefined;
    use shearfree::model::sampled::MIN_LOCAL_SAMPLES;
    assert_eq!(MIN_LOCAL_SAMPLES, 9);
    for k in [8usize, 9] {
        let (mut hs, mut zs) = (vec![0.0, 1.0, 0.0, 1.0], vec![0.0, 0.0, 1.0, 1.0]);
        for i in 0..40 {
            for j in 0..40 {
                let (a, b) = ((i as f64 + 0.5) / 40.0, (j as f64 + 0.5) / 40.0);
                // 10 x 10 cells of 0.1 on [0, 1]^2: empty cells 3-5 both ways.
                if (0.3..0.6).contains(&a) && (0.3..0.6).contains(&b) {
                    continue;
                }
                hs.push(a);
                zs.push(b);
            }
        }
        for n in 0..k {
            hs.push(0.41 + 0.01 * n as f64);
            zs.push(0.43 + 0.005 * n as f64);
        }
        let omega = hs
            .iter()
            .zip(&zs)
            .map(|(a, b)| Tanh.value(*a, *b))
            .collect();
        let s = scattered_samples(Geometry::Planar, hs, zs, omega);
        let opt = PSplineOptions {
            segments: Some([10, 10]),
            ..Default::default()
        };
        let f = SampledField::fit_samples(&s, &opt).unwrap();
        assert_eq!(f.spline().segments(), [10, 10]);
        let r = f.trusted_region(0.45, 0.45);
        if k < 9 {
            assert!(
                matches!(r, Err(Undefined::SparseData { own, .. }) if own as usize == k),
                "k = {k}: {r:?}"
            );
        } else {
            assert!(r.is_ok(), "k = {k}: {r:?}");
        }
        // The emptied cells next to it are gaps with no sample of their own.
        assert!(matches!(
            f.trusted_region(0.35, 0.55),
            Err(Undefined::SparseData { own: 0, .. })
        ));
    }
}

/// A grid read as samples takes the grid fit, to the bit.
#[test]
fn grid_samples_take_the_grid_fit() {
    let (h, z) = TANH_BOX;
    let g = sample(&Tanh, Geometry::Planar, h, z, 0.02, 0.005, 4);
    let a = SampledField::fit(&g, &PSplineOptions::default()).unwrap();
    let b = SampledField::fit_samples(&Samples::Grid(g), &PSplineOptions::default()).unwrap();
    assert_eq!(a.grid, b.grid);
    assert!(!b.spline().is_scattered());
    assert_eq!(a.value(0.1, 0.3), b.value(0.1, 0.3));
}

/// The residual's error bars on grid data (the P-spline path of
/// `residual_std`): the residual of the law on the fitted sheets against
/// that on the exact sheets, component by component, over the zone of both
/// synthetic fields and three noise seeds: rms pull near 1 and 2-sigma
/// coverage near 95 %.
#[test]
fn the_residual_error_bars_of_a_sampled_field_are_calibrated() {
    let (mut pulls, mut inside) = (Vec::new(), 0usize);
    for seed in [11, 12, 13] {
        residual_pulls(
            Erfc,
            Geometry::Axisymmetric,
            ERFC_BOX,
            seed,
            &mut pulls,
            &mut inside,
        );
        residual_pulls(
            Tanh,
            Geometry::Planar,
            TANH_BOX,
            seed,
            &mut pulls,
            &mut inside,
        );
    }
    let n = pulls.len() as f64;
    let rms = (pulls.iter().map(|p| p * p).sum::<f64>() / n).sqrt();
    let coverage = inside as f64 / n;
    eprintln!(
        "P-spline residual: rms pull {rms:.3}, 2-sigma coverage {coverage:.3} over {n} values"
    );
    assert!(n >= 600.0, "{n} residual values");
    assert!((0.7..1.4).contains(&rms), "rms pull {rms}");
    assert!(
        (0.85..0.99).contains(&coverage),
        "2-sigma coverage {coverage}"
    );
}

/// The residual's pulls (fitted minus exact, over its std) at the zone
/// points of a 20 x 20 lattice of `exact` sampled with 0.5 % noise, and how
/// many lie within 2 sigma.
fn residual_pulls<F: ScalarField + Copy>(
    exact: F,
    g: Geometry,
    (h, z): ([f64; 2], [f64; 2]),
    seed: u64,
    pulls: &mut Vec<f64>,
    inside: &mut usize,
) {
    use shearfree::kernel::residual::residual_with;
    use shearfree::kernel::uncertainty::residual_std;
    let law = theta_law(g);
    let s = sample(&exact, g, h, z, 0.01, 0.005, seed);
    let fol = SampledFoliation::new(SampledField::fit(&s, &PSplineOptions::default()).unwrap());
    for p in interior(h, z, 20) {
        if !(0.1..=0.9).contains(&exact.value(p[0], p[1])) {
            continue;
        }
        let (Ok(a), Ok(b), Ok(sd)) = (
            residual_with(g, &fol, &law, law.body, p[0], p[1]),
            residual_with(g, &LevelSet(exact), &law, law.body, p[0], p[1]),
            residual_std(&fol, false, &law, law.body, g, p[0], p[1]),
        ) else {
            continue;
        };
        for (k, &s) in sd.iter().enumerate() {
            let d = a.residual[k] - b.residual[k];
            assert!(s > 0.0 && s.is_finite(), "R{}: std {s}", k + 1);
            pulls.push(d / s);
            *inside += usize::from(d.abs() <= 2.0 * s);
        }
    }
}

/// The batch form of the frame's error bars is the per-point one at each
/// point, bit for bit (undefined points included), and refuses an output of
/// the wrong length.
#[test]
fn bulk_frame_std_is_frame_std_at_each_point() {
    use shearfree::kernel::uncertainty::bulk_frame_std;
    let (h, z) = TANH_BOX;
    let s = sample(&Tanh, Geometry::Planar, h, z, 0.01, 0.005, 5);
    let fol = SampledFoliation::new(SampledField::fit(&s, &PSplineOptions::default()).unwrap());
    // The interior lattice and points past the data's edge.
    let mut pts = interior(h, z, 12);
    pts.extend([[0.59, 0.3], [2.0, 0.3], [0.1, -1.0]]);
    let mut out = vec![Err(shearfree::error::Undefined::DegenerateGradient); pts.len()];
    bulk_frame_std(&fol, &pts, &mut out).unwrap();
    let mut defined = 0;
    for (p, o) in pts.iter().zip(&out) {
        assert_eq!(*o, frame_std(&fol, p[0], p[1]), "at {p:?}");
        defined += usize::from(o.is_ok());
    }
    assert!(
        defined > 20 && defined < pts.len(),
        "{defined} of {} defined",
        pts.len()
    );
    let mut short = vec![Err(shearfree::error::Undefined::DegenerateGradient); 2];
    assert!(bulk_frame_std(&fol, &pts, &mut short).is_err());
}

/// theta = 0.3 + 0.4 z sin(h) + 0.2 z^2 - 0.1 h z (`steep` false) or the
/// steep plane 0.3 + 2e4 (h - h0) - 5e3 (z - z0) (`steep` true), plus `eps`
/// times the `m`-th part of the theta jet at `at`: a constant, (h - h0) or
/// (z - z0).
#[derive(Clone, Copy)]
struct PerturbedAngle {
    m: usize,
    eps: f64,
    at: [f64; 2],
    steep: bool,
}
impl PerturbedAngle {
    /// The jet (theta, d_h theta, d_z theta) of the unperturbed field at `at`.
    fn jet(&self) -> [f64; 3] {
        let [h, z] = self.at;
        if self.steep {
            [0.3, 2e4, -5e3]
        } else {
            [
                0.3 + 0.4 * z * h.sin() + 0.2 * z * z - 0.1 * h * z,
                0.4 * z * h.cos() - 0.1 * z,
                0.4 * h.sin() + 0.4 * z - 0.1 * h,
            ]
        }
    }
}
impl ScalarField for PerturbedAngle {
    fn value<D: shearfree::ad::DualF64>(&self, h: D, z: D) -> D {
        let (dh, dz) = (h - self.at[0], z - self.at[1]);
        let base = if self.steep {
            dh * 2e4 - dz * 5e3 + 0.3
        } else {
            z * h.sin() * 0.4 + z * z * 0.2 - h * z * 0.1 + 0.3
        };
        let part = match self.m {
            0 => h * 0.0 + 1.0,
            1 => dh,
            _ => dz,
        };
        base + part * self.eps
    }
}

/// `residual_jet_sensitivity` is the derivative of the residual in the
/// theta jet (theta, d_h theta, d_z theta): perturbing a curved angle field
/// by a constant, by (h - h0) or by (z - z0) changes R by that column, in
/// both geometries, and on steep sheets (|grad theta| ~ 1e4). (An
/// independent route: the perturbation is added to a field that is not
/// linear, and differenced with its own step.)
#[test]
fn the_residual_sensitivity_is_the_derivative_in_the_theta_jet() {
    use shearfree::kernel::residual::residual_with;
    use shearfree::kernel::uncertainty::residual_jet_sensitivity;
    use shearfree::model::foliation::AngleField;
    for g in [Geometry::Axisymmetric, Geometry::Planar] {
        let law = theta_law(g);
        let cases = [
            ([0.7, 0.2], false),
            ([1.3, 0.45], false),
            ([0.4, 0.05], false),
            ([0.8, 0.3], true),
        ];
        for (at, steep) in cases {
            let field = |m: usize, eps: f64| AngleField(PerturbedAngle { m, eps, at, steep });
            let r = |m: usize, eps: f64| {
                residual_with(g, &field(m, eps), &law, law.body, at[0], at[1])
                    .unwrap()
                    .residual
            };
            let (h, z) = (at[0], at[1]);
            let p0 = field(0, 0.0).0.jet();
            let d = residual_jet_sensitivity(p0, &law, law.body, g, h, z).unwrap();
            for m in 0..3 {
                // R is affine in the gradient of theta (eq. (18) is linear
                // in kappa1, kappa3 and the stress derivatives along the
                // sheets), so on the steep plane a step of 1 is exact to
                // rounding there; the sensitivity's own step must grow with
                // the gradient to keep its digits.
                let eps = if steep && m > 0 { 1.0 } else { 1e-4 };
                let (ra, rb) = (r(m, eps), r(m, -eps));
                for k in 0..3 {
                    let fd = (ra[k] - rb[k]) / (2.0 * eps);
                    // Each entry to 1e-6 of itself (the row's scale only
                    // for entries near 0: a row's largest entry can be 1e5
                    // times its smallest).
                    let scale = d[k].iter().map(|x| x.abs()).fold(1.0, f64::max);
                    let tol = 1e-6 * fd.abs() + 1e-9 * scale;
                    assert!(
                        (d[k][m] - fd).abs() < tol,
                        "{g:?} at {at:?}: dR{}/dp{m} = {} against {fd}",
                        k + 1,
                        d[k][m]
                    );
                }
            }
        }
    }
}
