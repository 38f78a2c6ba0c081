//! Frames with known closed forms, and the three input kinds giving the same
//! frame where they describe the same sheets.

use crate::common;
use approx::assert_relative_eq;
use common::*;
use shearfree::error::Undefined;
use shearfree::kernel::frame::ShearFreeFrame;
use shearfree::model::foliation::{CurveFamily, Foliation};
use shearfree::model::geometry::Geometry::{self, Axisymmetric, Planar};

fn frame(g: Geometry, kind: &str, src: &str, h: f64, z: f64) -> ShearFreeFrame {
    ShearFreeFrame::at(g, &foliation(kind, src, g), h, z).unwrap()
}

fn only_nonzero(f: &ShearFreeFrame, expected: &[((usize, usize, usize), f64)]) {
    for a in 0..3 {
        for b in 0..3 {
            for c in 0..3 {
                let want = expected
                    .iter()
                    .find(|(k, _)| *k == (a, b, c))
                    .map(|(_, v)| *v)
                    .unwrap_or(0.0);
                let got = f.connection[a][b][c];
                assert!(
                    (got - want).abs() < 1e-14,
                    "connection[{a}][{b}][{c}] = {got}, want {want}"
                );
            }
        }
    }
}

#[test]
fn planar_shear_straight_horizontal_sheets() {
    // Planar shear: sheets parallel to the walls z = const; e3 = e_z, theta = pi/2.
    for (h, z) in [(0.3, 0.2), (-1.0, 0.9)] {
        let f = frame(Planar, "omega", "z", h, z);
        assert_relative_eq!(f.theta, std::f64::consts::FRAC_PI_2, epsilon = 1e-15);
        assert_eq!((f.kappa1, f.kappa3), (0.0, 0.0));
        only_nonzero(&f, &[]);
    }
}

#[test]
fn inclined_plane_and_tilted_plane_constant_theta() {
    // Sheets parallel to a plane inclined by beta: omega = -x cos(b) + z sin(b) gives theta = b.
    for beta in [0.3_f64, -0.8, 1.2] {
        let src = format!("-x*cos({beta}) + z*sin({beta})");
        for (h, z) in [(0.1, 0.1), (2.0, -0.5)] {
            let f = frame(Planar, "omega", &src, h, z);
            assert_relative_eq!(f.theta, beta, epsilon = 1e-15);
            assert!(f.kappa1.abs() < 1e-15 && f.kappa3.abs() < 1e-15);
            only_nonzero(&f, &[]);
        }
        // The same sheets as an angle field and as a family x = A + z tan(beta).
        let t = frame(Planar, "theta", &format!("{beta}"), 0.4, 0.2);
        let c = frame(Planar, "family", &format!("A + z*tan({beta})"), 0.4, 0.2);
        assert_relative_eq!(t.theta, beta, epsilon = 1e-15);
        assert_relative_eq!(c.theta, beta, epsilon = 1e-15);
        only_nonzero(&c, &[]);
    }
}

#[test]
fn concentric_cylinders_only_hoop_terms() {
    for r in [0.2, 1.0, 3.5] {
        let f = frame(Axisymmetric, "omega", "-r^2 + 0*z", r, 0.4);
        assert_eq!(f.theta, 0.0);
        assert_eq!((f.kappa1, f.kappa3), (0.0, 0.0));
        // (paper indices) [2][2][3] = cos/r, [2][3][2] = -cos/r; sin(theta) = 0.
        only_nonzero(&f, &[((1, 1, 2), 1.0 / r), ((1, 2, 1), -1.0 / r)]);
    }
}

#[test]
fn axisymmetric_hoop_terms_for_tilted_cones() {
    // Cones omega = -r cos(b) + z sin(b): straight generators (kappa = 0), theta = b,
    // and the four hoop terms of conventions.md.
    let b = 0.6_f64;
    let r = 1.7;
    let f = frame(
        Axisymmetric,
        "omega",
        &format!("-r*cos({b}) + z*sin({b})"),
        r,
        0.3,
    );
    assert_relative_eq!(f.theta, b, epsilon = 1e-15);
    only_nonzero(
        &f,
        &[
            ((1, 1, 0), -b.sin() / r),
            ((1, 0, 1), b.sin() / r),
            ((1, 1, 2), b.cos() / r),
            ((1, 2, 1), -b.cos() / r),
        ],
    );
}

fn assert_same_frame(a: &ShearFreeFrame, b: &ShearFreeFrame) {
    assert_relative_eq!(a.theta, b.theta, epsilon = 1e-13);
    assert_relative_eq!(a.kappa1, b.kappa1, epsilon = 1e-12, max_relative = 1e-12);
    assert_relative_eq!(a.kappa3, b.kappa3, epsilon = 1e-12, max_relative = 1e-12);
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                assert_relative_eq!(
                    a.connection[i][j][k],
                    b.connection[i][j][k],
                    epsilon = 1e-12
                );
            }
        }
    }
}

#[test]
fn three_input_kinds_give_the_same_frame() {
    // r = A + z^2/2: label A = r - z^2/2, omega = -A, tan(theta) = z.
    // r = A exp(z): label A = r exp(-z), omega = -A, tan(theta) = A exp(z) = r.
    let cases = [
        (Axisymmetric, "A + 0.5*z^2", "-(r - 0.5*z^2)", "atan(z)"),
        (Axisymmetric, "A*exp(z)", "-r*exp(-z)", "atan(r)"),
        (Planar, "A + 0.5*z^2", "-(x - 0.5*z^2)", "atan(z)"),
        (Planar, "A^3 + z^3", "-(x - z^3)", "atan(3*z^2)"),
    ];
    let mut rng = Rng(11);
    for (g, family, omega, theta) in cases {
        for _ in 0..20 {
            let (h, z) = (rng.uniform(0.3, 2.0), rng.uniform(-0.8, 0.8));
            let f = frame(g, "family", family, h, z);
            let o = frame(g, "omega", omega, h, z);
            let t = frame(g, "theta", theta, h, z);
            assert_same_frame(&f, &o);
            assert_same_frame(&f, &t);
        }
    }
}

#[test]
fn label_solve_needs_bracketing_and_reports_failure() {
    // r = A^3 + 1: Newton from A = 0 stalls (dr/dA = 0 there); bracketing finds the label.
    let fam = CurveFamily::new(expr("A^3 + 1 + 0*z", &["z", "A"]));
    let a = fam.label(9.0, 0.1).unwrap();
    assert_relative_eq!(a, 2.0, epsilon = 1e-13);
    // r = A^2 + 1 never reaches r = 0.5: the label does not exist.
    let fam = CurveFamily::new(expr("A^2 + 1 + 0*z", &["z", "A"]));
    let err = fam.theta(0.5_f64, 0.1_f64).unwrap_err();
    assert!(matches!(err, Undefined::LabelNotFound { .. }), "{err:?}");
}

#[test]
fn undefined_points_are_reported() {
    let g = Axisymmetric;
    let on_axis = ShearFreeFrame::at(g, &foliation("omega", "-r", g), 0.0, 0.3).unwrap_err();
    assert!(matches!(on_axis, Undefined::OnAxis { .. }));
    // grad omega = 0 at the centre of the ellipses.
    let degenerate = ShearFreeFrame::at(
        g,
        &foliation("omega", "-((r-1)^2 + (z-0.5)^2)", g),
        1.0,
        0.5,
    )
    .unwrap_err();
    assert_eq!(degenerate, Undefined::DegenerateGradient);
    let nan = ShearFreeFrame::at(g, &foliation("theta", "sqrt(z)", g), 1.0, -0.5).unwrap_err();
    assert!(matches!(nan, Undefined::NonFinite { .. }));
}

#[test]
fn theta_near_vertical_e1_is_smooth() {
    // Sheets through theta = pi/2 (e1 horizontal): the derivatives stay finite and
    // the divergences still agree.
    let g = Planar;
    let fol = foliation("omega", "z - 0.3*x^2", g);
    let stress = default_stress(g);
    let p = shearfree::kernel::check::check_point(
        g,
        &fol,
        &stress,
        0.0,
        0.4,
        shearfree::kernel::check::DEFAULT_TOL,
    );
    let shearfree::Outcome::Ok(v) = p.outcome else {
        panic!("{:?}", p.outcome)
    };
    assert_relative_eq!(v.theta, std::f64::consts::FRAC_PI_2, epsilon = 1e-15);
    assert!(v.rel_disagreement < 1e-13);
    // Curvature 0.6 of z = 0.3 x^2 at its vertex; moving along e1 = e_x the sheet turns
    // towards +z, so theta (measured from e_z towards e_x) decreases: kappa1 = -0.6.
    assert_relative_eq!(v.kappa1, -0.6, epsilon = 1e-14);
}
