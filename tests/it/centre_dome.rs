//! The dome for a law mu(theta) (issue 44): the closed branch of the
//! generalised minimum-torque principle against Unger's constant-mu dome
//! and transition, the Euler-Lagrange expression by nested AD on the
//! Lagrangian, and the apex's regularity condition.

use crate::centre::law;
use shearfree::studies::centre::{self, euler_lagrange};
use shearfree::studies::dome::{self, Branch};
use shearfree::studies::unger::{UngerError, UngerOptions};

/// Constant mu: the law's dome is Unger's (`dome::solve`, m = 1 and the
/// horizontal apex written in) to 1e-9, with mu times its torque.
#[test]
fn constant_mu_reproduces_unger_s_dome() {
    let opt = UngerOptions::default();
    for h in [0.72, 0.8] {
        let d = dome::solve(h, 1.0, &opt).unwrap();
        let l = centre::solve_dome(&law("0.4"), h, 1.0, &opt).unwrap();
        assert!((l.apex_height - d.apex_height).abs() < 1e-9, "H {h}: {l:?}");
        assert!((l.torque - 0.4 * d.torque).abs() < 1e-9 * d.torque);
        assert_eq!(l.apex_cone_angle, 0.0);
        assert!((l.legendre_margin - 1.0).abs() < 1e-15);
        let end = l.curve.last().unwrap();
        assert!(
            end[0].abs() < 1e-12 && (end[1] - 1.0).abs() < 1e-9,
            "{end:?}"
        );
        assert_eq!(l.curve[0], [l.apex_height, 0.0]);
    }
}

/// Constant mu: the selection and the transition are Unger's (H/Rs =
/// 0.725634354, apex 0.371017131).
#[test]
fn constant_mu_reproduces_unger_s_transition() {
    let opt = UngerOptions::default();
    let t = centre::transition(&law("0.4"), 1.0, &opt).unwrap();
    let u = dome::transition(1.0, &opt).unwrap();
    assert!(
        (t.transition_height - u.transition_height).abs() < 1e-7,
        "{t:?} {u:?}"
    );
    assert!((t.apex_height_at_transition - u.apex_height_at_transition).abs() < 1e-6);
    for (h, branch) in [(0.72, Branch::Open), (0.73, Branch::Dome)] {
        let s = centre::select(&law("0.4"), h, 1.0, &opt).unwrap();
        assert_eq!(s.branch, Some(branch), "H {h}");
        assert_eq!(dome::select(h, 1.0, &opt).unwrap().branch, branch);
        // Between the transition and the fold both branches exist.
        assert!(s.open.is_ok() && s.dome.is_ok());
    }
}

/// r' and r'' of a sampled curve [[z, r], ...] at i by the three-point
/// formulas on a non-uniform grid.
fn jet(curve: &[[f64; 2]], i: usize) -> [f64; 3] {
    let ([z0, r0], [z1, r1], [z2, r2]) = (curve[i - 1], curve[i], curve[i + 1]);
    let (h0, h1) = (z1 - z0, z2 - z1);
    let d0 = (r1 - r0) / h0;
    let d1 = (r2 - r1) / h1;
    let pp = 2.0 * (d1 - d0) / (h0 + h1);
    let p = (d0 * h1 + d1 * h0) / (h0 + h1);
    [r1, p, pp]
}

/// A law smooth across the horizontal (mu' = 0 there) has a dome that
/// leaves the axis horizontally, and the dome's curve makes the
/// Euler-Lagrange expression of L = (H - z) mu(atan r') r^2 sqrt(1 + r'^2),
/// by nested AD on L, vanish below the apex; constant mu's expression on
/// the same curve does not.
#[test]
fn a_law_s_dome_is_stationary_for_its_torque() {
    let opt = UngerOptions {
        samples: 4001,
        ..UngerOptions::default()
    };
    let l = law("0.4*(1 - 0.3*sin(theta)^2/2)");
    let h = 0.7;
    let d = centre::solve_dome(&l, h, 1.0, &opt).unwrap();
    assert_eq!(d.apex_cone_angle, 0.0);
    let unit = law("0.4");
    let (mut worst, mut other, mut n) = (0.0f64, 0.0f64, 0);
    for i in 1..d.curve.len() - 1 {
        let z = d.curve[i][0];
        // The z leg (evenly spaced in z, below the switch from arclength),
        // away from the bottom.
        let (h0, h1) = (d.curve[i - 1][0] - z, z - d.curve[i + 1][0]);
        if z > d.apex_height - 0.05 || z < 0.02 || (h0 - h1).abs() > 1e-6 * h1 {
            continue;
        }
        let j = jet(&d.curve, i);
        let scale = (h - z) * j[0] * j[0] * 0.4 * j[2].abs().max(1.0);
        worst = worst.max(euler_lagrange(&l, z, j, h).abs() / scale);
        other = other.max(euler_lagrange(&unit, z, j, h).abs() / scale);
        n += 1;
    }
    assert!(n > 1000, "{n} points checked");
    assert!(worst < 1e-7, "EL residual {worst:e}");
    assert!(other > 1e-2, "constant-mu EL residual {other:e}");
    // Its torque is the functional's trapezoid rule on the returned curve.
    let mut f = 0.0;
    for w in d.curve.windows(2) {
        let ([za, ra], [zb, rb]) = (w[0], w[1]);
        let ds = ((rb - ra).powi(2) + (zb - za).powi(2)).sqrt();
        let theta = ((rb - ra) / (zb - za)).atan();
        let mu = l.angle_terms(theta)[0];
        f += 0.5 * ((h - za) * ra * ra + (h - zb) * rb * rb) * mu * ds;
    }
    assert!(
        (f - d.torque).abs() < 2e-4 * d.torque,
        "{f} vs {}",
        d.torque
    );
}

/// The reference's law: for q < 0 (friction highest at the horizontal, with
/// a corner there) the dome leaves the axis on a cone, at the angle where
/// d(mu/sin phi)/dphi = 0; for q > 0 no angle is regular and the solver
/// says so rather than return a curve.
#[test]
fn the_apex_is_regular_only_where_mu_over_sin_is_stationary() {
    let opt = UngerOptions::default();
    let d = centre::solve_dome(&law("0.4*(1 + 0.25*theta^2/2)"), 1.0, 1.0, &opt).unwrap();
    // The cone's angle phi_a solves m cos(phi) = m' sin(phi), theta = phi - pi.
    let phi = std::f64::consts::FRAC_PI_2 + d.apex_cone_angle;
    let u = phi - std::f64::consts::PI;
    let (m, m1) = (1.0 + 0.125 * u * u, 0.25 * u);
    assert!(d.apex_cone_angle > 0.1, "{d:?}");
    assert!((m * phi.cos() - m1 * phi.sin()).abs() < 1e-12);
    // The curve leaves the apex along the cone.
    let [z1, r1] = d.curve[1];
    let along = (d.apex_height - z1) / r1;
    assert!((along - d.apex_cone_angle.tan()).abs() < 1e-3, "{along}");
    match centre::solve_dome(&law("0.4*(1 - 0.25*theta^2/2)"), 0.8, 1.0, &opt) {
        Err(UngerError::SingularApex { dmu }) => {
            assert!((dmu - 0.4 * 0.25 * std::f64::consts::FRAC_PI_2).abs() < 1e-12)
        }
        other => panic!("expected SingularApex, got {other:?}"),
    }
    // At no filling height, so the transition says why at once.
    assert!(matches!(
        centre::transition(&law("0.4*(1 - 0.25*theta^2/2)"), 1.0, &opt),
        Err(UngerError::SingularApex { .. })
    ));
    let s = centre::select(&law("0.4*(1 - 0.25*theta^2/2)"), 0.8, 1.0, &opt).unwrap();
    assert_eq!(s.branch, None);
    assert!(s.torque().is_nan());
}

/// `forward` selects the branch: above Unger's transition constant mu's
/// centre is the dome (`dome::solve`'s apex to 1e-9, no surface radius),
/// the open band is reported absent with its reason, and `--transition`
/// gives Unger's switch.
#[test]
fn forward_reports_the_dome_above_the_transition() {
    let out = crate::common::run(&[
        "forward",
        "--mu",
        "0.4",
        "--height",
        "0.8",
        "--transition",
        "--grid",
        "0.8:1.2:3,0.05:0.3:3",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let c = &v["centre"];
    let d = dome::solve(0.8, 1.0, &UngerOptions::default()).unwrap();
    assert_eq!(c["branch"], "dome", "{c}");
    assert!(c["rc_surface"].is_null() && c["slope_at_bottom"].is_null());
    assert!((c["apex_height"].as_f64().unwrap() - d.apex_height).abs() < 1e-9);
    assert!((c["torque"].as_f64().unwrap() - 0.4 * d.torque).abs() < 1e-9);
    assert!(c["absent"]["open"]
        .as_str()
        .unwrap()
        .contains("no shear band reaches the free surface"));
    let u = dome::transition(1.0, &UngerOptions::default()).unwrap();
    let t = c["transition"]["height"].as_f64().unwrap();
    assert!((t - u.transition_height).abs() < 1e-7, "{t}");
    let curve = c["curve"].as_array().unwrap();
    assert_eq!(curve.last().unwrap()[0], 0.0);
}

/// The sheets figure: one panel per `--scan` value, each with its law's
/// centre (the dome where it is selected, named so) and Fenistein's
/// surface positions dashed.
#[test]
fn forward_draws_one_panel_per_scanned_law_with_its_centre() {
    let dir = std::env::temp_dir().join(format!("sf_dome_fig_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("sheets.svg");
    crate::common::run(&[
        "forward",
        "--mu",
        "0.4*(1 - q*sin(theta)^2/2)",
        "--param",
        "q=0",
        "--scan",
        "q=0,0.3",
        "--height",
        "0.7",
        "--svg",
        svg.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.contains("q = 0: -mu&apos;&apos;(0)/mu(0) = 0.000"),
        "no q = 0 panel"
    );
    assert!(
        text.contains("q = 0.3: -mu&apos;&apos;(0)/mu(0) = 0.300"),
        "no q = 0.3 panel"
    );
    // q = 0 at H/Rs = 0.7 is still open (Unger's switch is at 0.7256), q = 0.3 a dome.
    assert_eq!(text.matches("centre of the zone (least torque)").count(), 1);
    assert_eq!(
        text.matches("the zone&apos;s dome (least torque)").count(),
        1
    );
    assert_eq!(
        text.matches("Fenistein&apos;s surface positions").count(),
        2
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The apex angle is a property of the law's shape: an overall factor of
/// mu (1e-9) leaves the dome unchanged; a steep cone (q = -10, far from the
/// horizontal) is found as the first angle below the horizontal where
/// d(mu/sin phi)/dphi = 0; and a law that is not positive at the
/// horizontal is refused by name.
#[test]
fn the_apex_angle_depends_on_the_law_s_shape_only() {
    let opt = UngerOptions::default();
    let d = centre::solve_dome(&law("0.4*(1 + 0.25*theta^2/2)"), 1.0, 1.0, &opt).unwrap();
    let tiny = centre::solve_dome(&law("4e-10*(1 + 0.25*theta^2/2)"), 1.0, 1.0, &opt).unwrap();
    assert!(
        (tiny.apex_cone_angle - d.apex_cone_angle).abs() < 1e-12,
        "{tiny:?}"
    );
    assert!((tiny.apex_height - d.apex_height).abs() < 1e-9);
    assert_eq!(
        centre::apex_cone_angles(&law("0.4*(1 + 0.25*theta^2/2)")).unwrap(),
        vec![d.apex_cone_angle]
    );
    // q = -10: A = mu cos(phi) - mu' sin(phi) stays positive from the
    // horizontal to about 0.4 rad from the vertical.
    let steep = centre::apex_cone_angles(&law("0.4*(1 + 10*theta^2/2)")).unwrap();
    let a = |phi: f64| {
        let u = phi - std::f64::consts::PI;
        (1.0 + 5.0 * u * u) * phi.cos() - 10.0 * u * phi.sin()
    };
    assert_eq!(steep.len(), 1, "{steep:?}");
    let phi = std::f64::consts::FRAC_PI_2 + steep[0];
    assert!(
        steep[0] > 1.1 && steep[0] < std::f64::consts::FRAC_PI_2,
        "{steep:?}"
    );
    assert!(a(phi).abs() < 1e-12);
    for k in 1..100 {
        let before = std::f64::consts::FRAC_PI_2 + steep[0] * k as f64 / 100.0;
        assert!(a(before) > 0.0, "A <= 0 at {before} before the root {phi}");
    }
    match centre::solve_dome(&law("0.4*(1 - 0.5*theta^2)"), 0.8, 1.0, &opt) {
        Err(UngerError::Input(e)) => assert!(e.to_string().contains("at the horizontal"), "{e}"),
        other => panic!("expected a refusal, got {other:?}"),
    }
}
