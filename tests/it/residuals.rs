//! Residuals vanish for exact solutions of the force balance.

use crate::common;
use common::*;
use shearfree::expr::Params;
use shearfree::kernel::residual::{residual_at, run_residual};
use shearfree::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use shearfree::model::foliation::{CurveFamily, LevelSet};
use shearfree::model::geometry::Geometry::{self, Axisymmetric, Planar};
use shearfree::studies::unger::{self, CenterCurve, Curve, UngerOptions};

fn law(g: Geometry, mu: &str, pressure: &str, h: f64, rho_g: f64, incline: f64) -> Constitutive {
    let law = LawFormulas {
        mu,
        nu: "1",
        pressure,
    };
    Constitutive::from_formulas(g, law, h, BodyForce { rho_g, incline }, &Params::new()).unwrap()
}

#[test]
fn hydrostatic_rest_has_no_residual_for_any_sheets() {
    // tau = 0 (mu = 0), P' = P = rho g (H - z): div(sigma) = F whatever the sheets.
    let mut rng = Rng(5);
    for (g, src) in [
        (Axisymmetric, "sin(3*r)*cosh(2*z) - z^3"),
        (Planar, "-(x^2 + 4*(z - 0.5)^2)"),
    ] {
        let fol = foliation("omega", src, g);
        let l = law(g, "0", "hydrostatic", 1.0, 2.5, 0.0);
        for _ in 0..50 {
            let (h, z) = (rng.uniform(0.2, 1.5), rng.uniform(0.0, 0.9));
            let v = residual_at(g, &fol, &l, h, z).unwrap();
            assert!(v.norm <= 1e-14 * 2.5, "{g} at ({h}, {z}): {:?}", v.residual);
        }
    }
}

#[test]
fn planar_shear_straight_sheets() {
    // No gravity, constant pressure, horizontal sheets, constant mu: exact.
    let fol = foliation("omega", "z", Planar);
    let l = law(Planar, "0.45", "1.7", 1.0, 0.0, 0.0);
    let rep = run_residual(Planar, &fol, &l, &[[0.1, 0.2], [-3.0, 0.7], [2.0, 0.99]]);
    assert_eq!(rep.summary.undefined, 0);
    assert!(rep.summary.max <= 1e-15, "{:?}", rep.summary);
    // With a friction that is not constant along x the balance fails: the test can fail.
    let bad = law(Planar, "0.45", "1.7 + 0.1*x", 1.0, 0.0, 0.0);
    assert!(residual_at(Planar, &fol, &bad, 0.1, 0.2).unwrap().norm > 1e-3);
}

#[test]
fn inclined_plane_needs_mu_equal_tan_beta() {
    // z normal to the incline, gravity tilted by beta along e2: mu = tan(beta) is exact.
    for beta in [0.2_f64, 0.4, 0.55] {
        let fol = foliation("omega", "z", Planar);
        let exact = law(
            Planar,
            &format!("tan({beta})"),
            "hydrostatic",
            1.0,
            1.0,
            beta,
        );
        for (x, z) in [(0.0, 0.1), (1.3, 0.5), (-2.0, 0.9)] {
            let v = residual_at(Planar, &fol, &exact, x, z).unwrap();
            assert!(v.norm <= 1e-15, "beta {beta}: {:?}", v.residual);
        }
        // Any other friction leaves an e2 imbalance of rho g |sin(beta) - mu cos(beta)|.
        let off = law(Planar, "0.3", "hydrostatic", 1.0, 1.0, beta);
        let v = residual_at(Planar, &fol, &off, 0.0, 0.5).unwrap();
        assert!((v.residual[1].abs() - (beta.sin() - 0.3 * beta.cos()).abs()).abs() < 1e-14);
    }
}

/// Largest |R2| of constant-mu flow along a Chebyshev interpolant of the
/// values of Unger's numerical centre curve (integrator tolerance `tol`):
/// kappa1 comes from the interpolated data, not from eq:alpha.
fn r2_along_interpolated_unger_curve(tol: f64) -> f64 {
    let h = 0.6;
    let sol = unger::solve(
        h,
        1.0,
        &UngerOptions {
            tol,
            samples: 41,
            ..Default::default()
        },
    )
    .unwrap();
    let r0 = CenterCurve::new(&sol);
    let cheb = unger::ChebyshevCurve::fit(|z| r0.state(z).0, 0.0, h, 40);
    struct Shift<'a>(&'a unger::ChebyshevCurve);
    impl shearfree::model::field::ScalarField for Shift<'_> {
        fn value<D: num_dual::DualNum<Primitive = f64> + Copy>(&self, z: D, a: D) -> D {
            self.0.r(z) + a
        }
    }
    let fam = CurveFamily::new(Shift(&cheb));
    let l = Constitutive::constant_mu(0.4, h, 1.0);
    (1..40)
        .map(|i| {
            let z = h * (0.05 + 0.85 * i as f64 / 40.0);
            let v = residual_at(Axisymmetric, &fam, &l, cheb.r(z), z).unwrap();
            assert!(v.residual[0].abs() < 1e-14 && v.residual[2].abs() < 1e-14);
            v.residual[1].abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn unger_centre_curve_balances_forces_to_the_ode_tolerance() {
    // R1 and R3 vanish identically (hydrostatic P, nu = 1); R2 vanishes to the
    // accuracy of the numerical solution and shrinks as the tolerance does, down
    // to a floor of about 2e-11 set by rounding in the interpolant's second derivative.
    let loose = r2_along_interpolated_unger_curve(1e-4);
    let tight = r2_along_interpolated_unger_curve(1e-12);
    assert!(tight < 1e-8, "R2 along the tight solution: {tight:e}");
    eprintln!("R2 along the interpolated curve: tol 1e-4 {loose:e}, tol 1e-12 {tight:e}");
    // (Measured: 8.3e-10 -> 1.7e-11; the loose run is limited by its output
    // spacing, which caps the step at H/40, as much as by its tolerance.)
    assert!(
        tight < loose / 20.0,
        "no convergence: {loose:e} -> {tight:e}"
    );
}

#[test]
fn the_residual_pipeline_reproduces_eq_alpha_along_unger_curve() {
    // CenterCurve takes r0'' from eq:alpha itself, so along it R2 = 0 tests the
    // pipeline (label solve, AD kappa1, eq. (18), hydrostatic P): eq:24 with eq:25
    // is eq:alpha. R1 and R3 vanish identically.
    let h = 0.6;
    let sol = unger::solve(
        h,
        1.0,
        &UngerOptions {
            tol: 1e-12,
            samples: 2001,
            ..Default::default()
        },
    )
    .unwrap();
    let r0 = CenterCurve::new(&sol);
    let fam = CurveFamily::new(shearfree::studies::family_scan::PowerLawFamily {
        r0: &r0,
        alpha: 0.0,
    });
    let l = Constitutive::constant_mu(0.4, h, 1.0);
    let mut worst = 0.0f64;
    for i in 1..40 {
        let z = h * i as f64 / 41.0;
        let v = residual_at(Axisymmetric, &fam, &l, r0.r(z), z).unwrap();
        assert!(v.residual[0].abs() < 1e-14 && v.residual[2].abs() < 1e-14);
        worst = worst.max(v.residual[1].abs());
    }
    assert!(worst < 1e-13, "largest R2 along r0: {worst:e}");
    // Off the curve (a shifted neighbour) it does not vanish.
    let v = residual_at(Axisymmetric, &fam, &l, r0.r(0.3) + 0.05, 0.3).unwrap();
    assert!(v.residual[1].abs() > 1e-3);
}

#[test]
fn friction_derivatives_enter_through_ad() {
    // With mu(theta), d mu/dx^3 = mu'(theta) kappa3 appears in R2; compare the AD
    // residual with the hand-expanded e2 balance at random points.
    let g = Planar;
    let fol = LevelSet(expr("-(x^2 + 4*(z - 0.5)^2)", &["x", "z"]));
    let l = law(g, "0.5*(1 - 0.75*theta^2)", "hydrostatic", 1.0, 1.0, 0.0);
    let mut rng = Rng(9);
    for _ in 0..30 {
        let (x, z) = (rng.uniform(0.2, 1.5), rng.uniform(0.0, 0.9));
        let v = residual_at(g, &fol, &l, x, z).unwrap();
        let (t, k1, k3) = (v.theta, v.kappa1, v.kappa3);
        let p = 1.0 - z;
        let mu = 0.5 * (1.0 - 0.75 * t * t);
        let dmu = -0.75 * t;
        // d tau/dx^3 = mu' kappa3 P + mu dP/dx^3 with dP/dx^3 = -sin(theta).
        let r2 = dmu * k3 * p - mu * t.sin() + k1 * mu * p;
        assert!(
            (v.residual[1] - r2).abs() < 1e-13,
            "{} vs {r2}",
            v.residual[1]
        );
    }
}

/// The streamed residual hands on every point once, in order, window by
/// window, with the held run's values, summary and stress signs.
#[test]
fn the_streamed_residual_is_the_held_one() {
    use shearfree::kernel::residual::{stream_residual, stream_window, stress_signs};
    let g = Axisymmetric;
    let fol = foliation("omega", "0.5*erfc((r - 1 + z^2.5)/0.08)", g);
    // P < 0 above H = 0.6, tau/P < 0 where mu < 0 (r > 1.25); r = 0 is undefined.
    let l = law(g, "0.5 - 0.4*r", "hydrostatic", 0.6, 1.0, 0.0);
    let n = 2 * stream_window() + 777;
    let points: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let r = if i % 1000 == 0 {
                0.0
            } else {
                0.5 + (i % 97) as f64 / 96.0
            };
            [r, 0.05 + 0.7 * (i % 89) as f64 / 88.0]
        })
        .collect();
    let held = run_residual(g, &fol, &l, &points);
    let mut next = 0;
    let streamed = stream_residual(g, &fol, &l, l.body, &points, &mut |first, p, v| {
        assert_eq!(first, next, "windows in order, none skipped");
        assert_eq!(p, &points[first..first + p.len()]);
        assert_eq!(p.len(), v.len());
        for (k, r) in v.iter().enumerate() {
            assert_eq!(r.as_ref().ok(), held.points[first + k].outcome.values());
        }
        next = first + p.len();
        Ok::<(), ()>(())
    })
    .unwrap();
    assert_eq!(next, n);
    assert_eq!(streamed.summary, held.summary);
    assert_eq!(streamed.signs, stress_signs(&held));
    assert!(held.summary.undefined > 0);
    let s = streamed.signs;
    assert!(s.negative_pressure > 0 && s.negative_friction > 0, "{s:?}");
    // A sink's error stops the run and is returned.
    let mut calls = 0;
    let r = stream_residual(g, &fol, &l, l.body, &points, &mut |_, _, _| {
        calls += 1;
        Err("full")
    });
    assert_eq!((r.unwrap_err(), calls), ("full", 1));
}

/// Each unphysical sign is counted on its own, at exactly the points that
/// have it: P < 0, tau/P < 0 (not where P = 0 or tau = 0), P' < 0.
#[test]
fn stress_signs_count_each_sign_at_its_points() {
    use shearfree::kernel::residual::{ResidualValues, StressSigns};
    let at = |stress: [f64; 3]| ResidualValues {
        theta: 0.3,
        kappa1: 0.1,
        kappa3: -0.2,
        stress,
        residual: [0.0; 3],
        norm: 0.0,
        relative: None,
    };
    // [P', P, tau] and the expected (negative pressure, negative friction,
    // negative P') of that point alone.
    // The last two are tiny stresses whose product tau P underflows to -0:
    // the sign is that of tau/P all the same.
    let cases: [([f64; 3], [usize; 3]); 12] = [
        ([1.0, 1.0, 1.0], [0, 0, 0]),
        ([-1.0, 1.0, 1.0], [0, 0, 1]),
        ([1.0, -1.0, 1.0], [1, 1, 0]),
        ([1.0, -1.0, -1.0], [1, 0, 0]),
        ([1.0, 2.0, -0.5], [0, 1, 0]),
        ([1.0, 0.0, 1.0], [0, 0, 0]),
        ([1.0, 0.0, -1.0], [0, 0, 0]),
        ([0.0, 1.0, 0.0], [0, 0, 0]),
        ([1.0, -0.5, 0.0], [1, 0, 0]),
        ([-2.0, -3.0, 0.25], [1, 1, 1]),
        ([1.0, 1e-200, -1e-200], [0, 1, 0]),
        ([1.0, -1e-200, 1e-200], [1, 1, 0]),
    ];
    let mut total = StressSigns::default();
    let mut expect = [0usize; 3];
    for (stress, e) in cases {
        let mut one = StressSigns::default();
        one.add(&at(stress));
        let got = [
            one.negative_pressure,
            one.negative_friction,
            one.negative_pp,
        ];
        assert_eq!(got, e, "{stress:?}");
        total.add(&at(stress));
        for (x, y) in expect.iter_mut().zip(e) {
            *x += y;
        }
    }
    let got = [
        total.negative_pressure,
        total.negative_friction,
        total.negative_pp,
    ];
    assert_eq!(got, expect);
    assert_eq!(expect, [5, 5, 2]);
}

/// The summary's worst point is the first of the largest |R|, and its
/// maxima and RMS are those of the defined points added.
#[test]
fn the_summary_keeps_the_first_of_equal_worst_points() {
    use shearfree::kernel::residual::{ResidualValues, SummaryAccumulator};
    let at = |residual: [f64; 3], relative: f64| ResidualValues {
        theta: 0.3,
        kappa1: 0.1,
        kappa3: -0.2,
        stress: [1.0; 3],
        residual,
        norm: residual.iter().map(|r| r * r).sum::<f64>().sqrt(),
        relative: Some(relative),
    };
    let mut acc = SummaryAccumulator::default();
    acc.add([0.1, 0.2], Some(&at([0.0, 3.0, 4.0], 5.0)));
    acc.add([0.3, 0.4], None);
    acc.add([0.5, 0.6], Some(&at([4.0, 0.0, -3.0], 2.5)));
    acc.add([0.7, 0.8], Some(&at([1.0, 0.0, 0.0], 1.0)));
    let s = acc.finish();
    assert_eq!(s.worst_point, Some([0.1, 0.2]));
    assert_eq!((s.max, s.max_relative), (5.0, Some(5.0)));
    assert_eq!((s.points, s.undefined), (4, 1));
    assert_eq!(s.max_component, [4.0, 3.0, 4.0]);
    assert_eq!(s.rms, (51.0f64 / 3.0).sqrt());
}

/// The streamed grid summary is the summary of the grid's points in the
/// grid's order (z fastest), with progress reported as points done out of
/// the grid's total, ending at the total; a grid of undefined points only
/// has an RMS of 0, not NaN.
#[test]
fn the_grid_summary_is_the_summary_of_the_grid_points() {
    use shearfree::kernel::residual::{stream_window, summarise_grid};
    use shearfree::model::points::parse_grid;
    let g = Axisymmetric;
    let fol = foliation("omega", "0.5*erfc((r - 1 + z^2.5)/0.08)", g);
    let l = law(g, "0.5 - 0.4*r", "hydrostatic", 0.6, 1.0, 0.0);
    // More points than one window, so that progress is reported twice; the
    // two axes have different lengths, so that i / n and i % n matter.
    let nz = 7;
    let nr = stream_window() / nz + 3;
    for spec in [
        format!("0.5:1.4:{nr},0.05:0.7:{nz}"),
        "0.2:1.3:5,0.1:0.5:3".to_string(),
    ] {
        let grid = parse_grid(&spec).unwrap();
        let held = run_residual(g, &fol, &l, &grid.points());
        let mut calls = Vec::new();
        let s = summarise_grid(g, &fol, &l, l.body, &grid, &mut |done, total| {
            calls.push((done, total))
        });
        assert_eq!(s, held.summary, "{spec}");
        assert_eq!(s.points, grid.a.n * grid.b.n);
        let total = grid.a.n * grid.b.n;
        let windows = total.div_ceil(stream_window());
        let expect: Vec<(usize, usize)> = (1..=windows)
            .map(|w| ((w * stream_window()).min(total), total))
            .collect();
        assert_eq!(calls, expect, "{spec}");
    }
    // Every point on the axis: all undefined, and the RMS of none is 0.
    let axis = parse_grid("0:0:3,0.1:0.5:4").unwrap();
    let s = summarise_grid(g, &fol, &l, l.body, &axis, &mut |_, _| {});
    assert_eq!((s.points, s.undefined, s.rms), (12, 12, 0.0));
    assert_eq!(s.worst_point, None);
}

/// A stress with P' = P = sqrt(z - z0) and tau = 0.3 P: finite at z0 with an
/// infinite gradient there, and not a number below it.
struct RootPressure(f64);

impl shearfree::StressModel for RootPressure {
    fn components<D: shearfree::DualF64>(&self, _h: D, z: D, _theta: D) -> [D; 3] {
        let p = (z - self.0).sqrt();
        [p, p, p * 0.3]
    }
}

#[test]
fn a_stress_that_is_not_finite_or_has_no_finite_gradient_leaves_the_point_undefined() {
    use shearfree::{residual_with, Undefined};
    let fol = LevelSet(shearfree::scalar_field!(|x, z| z + x * 0.0));
    let body = BodyForce {
        rho_g: 1.0,
        incline: 0.0,
    };
    let stress = RootPressure(0.4);
    // Above z0 the residual is defined (and finite).
    let ok = residual_with(Planar, &fol, &stress, body, 0.1, 0.6).unwrap();
    assert!(ok.norm.is_finite() && ok.norm > 0.0, "{:?}", ok.residual);
    // At z0 (infinite dP/dz) and below it (P is NaN) the point is undefined,
    // by the stress: never a residual that is not a number.
    for z in [0.4, 0.3] {
        match residual_with(Planar, &fol, &stress, body, 0.1, z) {
            Err(Undefined::NonFinite { what }) => {
                assert_eq!(what, "the stress or its gradient", "z = {z}")
            }
            other => panic!("z = {z}: {other:?}"),
        }
    }
}

/// The streaming window is two blocks per thread of the pool it runs in, and
/// at least four blocks (its documented size: whole blocks, work for every
/// thread, a few MB a window).
#[test]
fn the_streaming_window_is_two_blocks_per_thread_and_at_least_four() {
    use shearfree::kernel::frame::BLOCK;
    use shearfree::kernel::residual::stream_window;
    for threads in [1, 2, 3, 8] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let w = pool.install(stream_window);
        assert_eq!(w % BLOCK, 0, "{threads} threads: {w}");
        assert_eq!(w / BLOCK, (2 * threads).max(4), "{threads} threads: {w}");
    }
}
