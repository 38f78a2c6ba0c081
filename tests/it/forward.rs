//! The forward problem (issue 44): the sheets a law mu(theta) predicts by
//! characteristics from the slit's fan, in the axisymmetric cell and the
//! planar scene.

use shearfree::expr::Expr;
use shearfree::model::geometry::Geometry;
use shearfree::studies::characteristics::CharacteristicSolver;
use shearfree::studies::forward::{Forward, ForwardOptions};

fn law(src: &str) -> Expr {
    Expr::parse(src, &["theta"], &Default::default()).unwrap()
}

/// Constant mu: every characteristic is a sheet obeying eq:alpha, so the
/// characteristic started on Unger's centre curve stays on it (1e-9 Rs).
#[test]
fn constant_mu_characteristics_follow_unger_s_centre_curve() {
    use shearfree::studies::unger::{solve, CenterCurve, UngerOptions};
    let (h, rs) = (0.5, 1.0);
    let sol = solve(h, rs, &UngerOptions::default()).unwrap();
    let curve = CenterCurve::new(&sol);
    let zb = 0.02;
    let (r0, p0) = curve.state(zb);
    let boundary =
        Expr::parse(&format!("{}", p0.atan()), &["r", "z"], &Default::default()).unwrap();
    let solver = CharacteristicSolver {
        mu: law("0.4"),
        hoop: true,
        height: h,
        zb,
        boundary,
        tol: 1e-12,
    };
    let mut worst = 0.0f64;
    for k in 1..=40 {
        let z = zb + (0.9 * h - zb) * k as f64 / 40.0;
        let y = solver.trace(r0, z).unwrap();
        let (r, p) = curve.state(z);
        worst = worst
            .max((y[0] - r).abs() / rs)
            .max((y[1] - p.atan()).abs());
    }
    assert!(worst < 1e-9, "off Unger's curve by {worst:e}");
}

/// The predicted foliation balances with its own law: the residual of
/// eq. (18) (the existing kernel) at every reached point of a grid is at
/// the integrator's tolerance, far below 1e-6 rho g.
#[test]
fn the_predicted_sheets_balance_with_their_own_law() {
    use shearfree::kernel::residual::run_residual;
    use shearfree::model::constitutive::{BodyForce, Constitutive, LawFormulas};
    let mu = "0.4*(1 - 1.5*theta^2/2)";
    for geometry in [Geometry::Axisymmetric, Geometry::Planar] {
        let opt = ForwardOptions {
            geometry,
            height: 0.5,
            rs: if geometry == Geometry::Axisymmetric {
                1.0
            } else {
                0.0
            },
            ..ForwardOptions::default()
        };
        let fwd = Forward::new(law(mu), &opt).unwrap();
        assert!((fwd.q() - 1.5).abs() < 1e-12);
        let c = Constitutive::from_formulas(
            geometry,
            LawFormulas {
                mu,
                nu: "1",
                pressure: "hydrostatic",
            },
            0.5,
            BodyForce {
                rho_g: 1.0,
                incline: 0.0,
            },
            &Default::default(),
        )
        .unwrap();
        let mut points = Vec::new();
        for i in 0..13 {
            for j in 0..9 {
                points.push([opt.rs - 0.15 + 0.025 * i as f64, 0.03 + 0.05 * j as f64]);
            }
        }
        let rep = run_residual(geometry, &fwd, &c, &points);
        let norms: Vec<f64> = rep
            .points
            .iter()
            .filter_map(|p| p.outcome.values().map(|v| v.norm))
            .collect();
        assert!(
            norms.len() > 60,
            "{geometry}: only {} points reached",
            norms.len()
        );
        let worst = norms.iter().cloned().fold(0.0, f64::max);
        assert!(worst < 1e-7, "{geometry}: max |R| = {worst:e}");
        // Shear stress is there: the balance is not the trivial one.
        assert!(rep
            .points
            .iter()
            .filter_map(|p| p.outcome.values())
            .all(|v| v.stress[2] > 0.0));
    }
}

/// Near the bottom the hoop term is negligible: the width of the slit's
/// fan grows as z^(1/(1+q)) (eq:wide) in both scenes, to 1e-3; and far from
/// the axis (Rs = 1e4 H) the axisymmetric angles are the planar ones.
#[test]
fn the_width_exponent_is_eq_wide_s_and_the_planar_limit_holds() {
    for q in [0.5, 1.5, 3.0] {
        let mu = law(&format!("0.4*(1 - {q}*theta^2/2)"));
        for (geometry, rs) in [(Geometry::Axisymmetric, 1.0), (Geometry::Planar, 0.0)] {
            let opt = ForwardOptions {
                geometry,
                height: 0.5,
                rs,
                ..ForwardOptions::default()
            };
            let fwd = Forward::new(mu.clone(), &opt).unwrap();
            let (alpha, _) = fwd.width_exponent().unwrap();
            let want = 1.0 / (1.0 + q);
            assert!(
                (alpha - want).abs() < 1e-3 * want,
                "q {q} {geometry}: alpha {alpha}, 1/(1+q) {want}"
            );
        }
        // The hoop term shifts theta by O(H/Rs): 1e-4 at Rs = 5000, ten
        // times less at Rs = 50000.
        let planar = ForwardOptions {
            geometry: Geometry::Planar,
            height: 0.5,
            rs: 0.0,
            ..ForwardOptions::default()
        };
        let b = Forward::new(mu.clone(), &planar).unwrap();
        let off = |rs: f64| {
            let far = ForwardOptions {
                height: 0.5,
                rs,
                ..ForwardOptions::default()
            };
            let a = Forward::new(mu.clone(), &far).unwrap();
            [(0.01, 0.1), (-0.02, 0.2), (0.03, 0.3), (0.0, 0.4)]
                .iter()
                .map(|&(x, z)| (a.jet(rs + x, z).unwrap().re - b.jet(x, z).unwrap().re).abs())
                .fold(0.0, f64::max)
        };
        let (near, far) = (off(5000.0), off(50000.0));
        assert!(
            near < 1e-3 && far < near / 5.0,
            "q {q}: {near:e} at Rs = 5000, {far:e} at 50000"
        );
    }
}

/// `shearfree forward`: the JSON's numbers are the library's, the CSV and
/// the netCDF hold the nodes, the verdict is PASS only where nodes were
/// reached and balance, and bad input exits 2.
#[test]
fn the_forward_command_reports_its_check_and_writes_the_nodes() {
    use crate::common::run;
    let dir = std::env::temp_dir().join(format!("shearfree-forward-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (csv, nc) = (dir.join("f.csv"), dir.join("f.nc"));
    let out = run(&[
        "forward",
        "--mu",
        "0.4*(1 - q*theta^2/2)",
        "--param",
        "q=3",
        "--height",
        "0.5",
        "--grid",
        "0.8:1.2:21,0.02:0.3:15",
        "--json",
        "--csv",
        csv.to_str().unwrap(),
        "--netcdf",
        nc.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((v["q"].as_f64().unwrap() - 3.0).abs() < 1e-12);
    let alpha = v["width_exponent"]["alpha"].as_f64().unwrap();
    assert!((alpha - 0.25).abs() < 1e-3, "{alpha}");
    // Fitted near the bottom: z in [1e-5, 1e-3] H.
    let range = &v["width_exponent"]["fit_range"];
    assert!((range[0].as_f64().unwrap() - 5e-6).abs() < 1e-18, "{range}");
    assert!((range[1].as_f64().unwrap() - 5e-4).abs() < 1e-16, "{range}");
    let reached = v["nodes_reached"].as_u64().unwrap();
    assert!(reached > 50 && v["nodes"] == 315, "{v}");
    assert_eq!(v["self_consistency"]["verdict"], "PASS");
    assert!(v["self_consistency"]["max_residual"].as_f64().unwrap() < 1e-9);
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    assert!(
        rows[0].starts_with("r,z,status,status_code,theta,kappa1,kappa3"),
        "{}",
        rows[0]
    );
    assert_eq!(rows.len(), 316);
    assert_eq!(
        rows.iter().filter(|r| r.contains(",ok,")).count() as u64,
        reached
    );
    assert!(nc.exists());
    // No node reached: nothing was compared, so no PASS.
    let out = run(&["forward", "--grid", "5:6:3,0.1:0.2:3"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stdout).contains("FAIL: no node is reached"));
    // A law without positive friction at theta = 0, or a curvature q <= -1.
    for mu in ["-0.1", "0.4*(1 + theta^2)"] {
        let out = run(&["forward", "--mu", mu]);
        assert_eq!(out.status.code(), Some(2), "{mu}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("friction law"));
    }
    std::fs::remove_dir_all(&dir).ok();
}
