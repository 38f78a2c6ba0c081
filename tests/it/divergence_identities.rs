//! The three divergences of the SFS stress agree, and the frame is sane, for
//! non-trivial foliations of every input kind in both scenes.

use crate::common;
use common::*;
use shearfree::kernel::check::check_point;
use shearfree::kernel::frame::ShearFreeFrame;
use shearfree::model::geometry::Geometry::{self, Axisymmetric, Planar};
use shearfree::Outcome;

/// (geometry, kind, formula, h range, z range): strongly curved sheets and
/// theta far from 0 included (ellipses cover all angles; theta fields up to ±1.5).
/// (scene, input kind, formula, h range, z range).
type Case = (Geometry, &'static str, &'static str, [f64; 2], [f64; 2]);

const CASES: &[Case] = &[
    (
        Axisymmetric,
        "omega",
        "0.5*erfc((r - 1 + z^2.5)/(0.08*((z+0.02)/0.6)^0.4))",
        [0.8, 1.1],
        [0.05, 0.55],
    ),
    (
        Axisymmetric,
        "omega",
        "-(r^2 + 4*(z - 0.5)^2)",
        [0.1, 2.0],
        [0.0, 1.0],
    ),
    (
        Axisymmetric,
        "omega",
        "sin(3*r)*cosh(2*z) - z^3 + r*z",
        [0.2, 1.5],
        [-0.5, 0.8],
    ),
    (
        Axisymmetric,
        "theta",
        "1.2*sin(2*r + z) + 0.3*r*z",
        [0.1, 2.0],
        [-1.0, 1.0],
    ),
    (
        Axisymmetric,
        "theta",
        "1.5*tanh(3*(r - 1)) - 0.4*z^2",
        [0.3, 2.0],
        [0.0, 1.0],
    ),
    (
        Axisymmetric,
        "family",
        "A*(1 + z^2) + 0.3*sin(3*z)",
        [0.5, 2.0],
        [0.0, 1.0],
    ),
    (
        Axisymmetric,
        "family",
        "A*exp(z) + 0.2*A^3",
        [0.2, 2.0],
        [-0.5, 0.5],
    ),
    (
        Planar,
        "omega",
        "sin(3*x)*cosh(2*z) - z^3",
        [-1.0, 1.0],
        [-0.5, 0.8],
    ),
    (
        Planar,
        "omega",
        "-(x^2 + 4*(z - 0.5)^2)",
        [-2.0, 2.0],
        [0.0, 1.0],
    ),
    (
        Planar,
        "theta",
        "1.4*sin(2*x - z) + 0.2*x*z",
        [-1.0, 1.0],
        [-1.0, 1.0],
    ),
    (
        Planar,
        "family",
        "A + 0.5*sin(2*z)*A + z^3",
        [-1.0, 1.0],
        [0.0, 1.0],
    ),
    (Planar, "family", "A*z^0.4 + A^3", [0.1, 1.0], [0.05, 1.0]),
];

#[test]
fn three_divergences_agree_within_their_conditioning() {
    // On each component's own scale the three agree to within the rounding
    // that the cancellation of that component's terms allows
    // (NOISE_ULPS eps 10^digits lost), and to 1e-12 where nothing cancels.
    let mut rng = Rng(42);
    let mut checked = 0;
    for (g, kind, src, hr, zr) in CASES {
        let fol = foliation(kind, src, *g);
        let stress = default_stress(*g);
        let mut worst = 0.0f64;
        let mut worst_excess = 0.0f64;
        for _ in 0..60 {
            let (h, z) = (rng.uniform(hr[0], hr[1]), rng.uniform(zr[0], zr[1]));
            let p = check_point(
                *g,
                &fol,
                &stress,
                h,
                z,
                shearfree::kernel::check::DEFAULT_TOL,
            );
            let Outcome::Ok(v) = p.outcome else {
                panic!(
                    "{kind} {src}: frame undefined at ({h}, {z}): {:?}",
                    p.outcome
                );
            };
            let lost = v.digits_lost.iter().fold(0.0f64, |m, d| m.max(*d));
            let allowed =
                (shearfree::kernel::check::NOISE_ULPS * f64::EPSILON * 10f64.powf(lost)).max(1e-12);
            worst = worst.max(v.rel_disagreement);
            worst_excess = worst_excess.max(v.rel_disagreement / allowed);
            checked += 1;
        }
        assert!(
            worst_excess <= 1.0,
            "{g} {kind} {src}: relative disagreement {worst:e} beyond its conditioning ({worst_excess})"
        );
    }
    assert_eq!(checked, 60 * CASES.len());
}

#[test]
fn theta_ranges_are_far_from_zero() {
    // The cases really exercise large angles: some sheet is steeper than 60 degrees.
    let mut rng = Rng(7);
    let mut max_theta = 0.0f64;
    for (g, kind, src, hr, zr) in CASES {
        let fol = foliation(kind, src, *g);
        for _ in 0..60 {
            let (h, z) = (rng.uniform(hr[0], hr[1]), rng.uniform(zr[0], zr[1]));
            let f = ShearFreeFrame::at(*g, &fol, h, z).unwrap();
            max_theta = max_theta.max(f.theta.abs());
        }
    }
    assert!(max_theta > 1.2, "largest |theta| sampled {max_theta}");
}

#[test]
fn frame_is_orthonormal_right_handed_and_connection_antisymmetric() {
    let mut rng = Rng(3);
    for (g, kind, src, hr, zr) in CASES {
        let fol = foliation(kind, src, *g);
        for _ in 0..30 {
            let (h, z) = (rng.uniform(hr[0], hr[1]), rng.uniform(zr[0], zr[1]));
            let f = ShearFreeFrame::at(*g, &fol, h, z).unwrap();
            for i in 0..3 {
                for j in 0..3 {
                    let dot: f64 = (0..3).map(|k| f.e[i][k] * f.e[j][k]).sum();
                    let expect = if i == j { 1.0 } else { 0.0 };
                    assert!((dot - expect).abs() < 1e-15, "e{i}.e{j} = {dot}");
                }
            }
            // e1 = e2 x e3
            let (e2, e3) = (f.e[1], f.e[2]);
            let cross = [
                e2[1] * e3[2] - e2[2] * e3[1],
                e2[2] * e3[0] - e2[0] * e3[2],
                e2[0] * e3[1] - e2[1] * e3[0],
            ];
            for (c, e) in cross.iter().zip(f.e[0]) {
                assert!((c - e).abs() < 1e-15);
            }
            for a in 0..3 {
                for b in 0..3 {
                    for c in 0..3 {
                        let (x, y) = (f.connection[a][b][c], f.connection[a][c][b]);
                        assert!((x + y).abs() <= 1e-14 * (1.0 + x.abs()), "[{a}][{b}][{c}]");
                    }
                }
            }
            // kappa1 and kappa3 are entries of the table (conventions.md).
            assert!((f.connection[0][0][2] + f.kappa1).abs() <= 1e-14 * (1.0 + f.kappa1.abs()));
            assert!((f.connection[2][2][0] - f.kappa3).abs() <= 1e-14 * (1.0 + f.kappa3.abs()));
        }
    }
}

#[test]
fn the_cartesian_divergence_returns_the_theta_of_the_frame() {
    // div_cartesian_and_theta's theta (from the 3D evaluation) is the frame's
    // theta to rounding, at any azimuth, and its divergence is div_cartesian's.
    let mut rng = Rng(7);
    for (g, kind, src, hr, zr) in CASES {
        let fol = foliation(kind, src, *g);
        let stress = default_stress(*g);
        for _ in 0..20 {
            let (h, z) = (rng.uniform(hr[0], hr[1]), rng.uniform(zr[0], zr[1]));
            let phi = rng.uniform(0.0, 6.0);
            let (d, theta) = shearfree::kernel::divergence::div_cartesian_and_theta(
                *g, &fol, &stress, h, z, phi,
            )
            .unwrap();
            let f = ShearFreeFrame::at(*g, &fol, h, z).unwrap();
            assert!(
                (theta - f.theta).abs() <= 1e-14 * (1.0 + f.theta.abs()),
                "{kind} {src}"
            );
            let plain = shearfree::div_cartesian(*g, &fol, &stress, h, z, phi).unwrap();
            assert_eq!(d, plain);
        }
    }
}
