//! The forward problem (issue 44): the sheets a law mu(theta) predicts by
//! characteristics from the slit's fan, in the axisymmetric cell and the
//! planar scene.

use crate::common::run;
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
    let alpha = v["width_exponent"].as_f64().unwrap();
    assert!((alpha - 0.25).abs() < 1e-3, "{alpha}");
    // Fitted near the bottom: z in [1e-5, 1e-3] H.
    let range = &v["width_exponent_fit"]["fit_range"];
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

/// A table `H,rc,rc_std` of surface radii of mu = 0.4 (1 - 0.2 theta^2/2)
/// at seven heights with fixed deviates of 0.002, and a row without a
/// value (line 9), written into `dir`.
fn surface_radii_table(dir: &std::path::Path) -> std::path::PathBuf {
    use shearfree::studies::centre::AngleLaw;
    use shearfree::studies::rc_fit::RcTarget;
    use shearfree::studies::unger::UngerOptions;
    let e = Expr::parse(
        "0.4*(1 - q*theta^2/2)",
        &["theta", "q"],
        &Default::default(),
    )
    .unwrap();
    let truth = AngleLaw::new(e, vec![0.2]).unwrap();
    let ratios = [0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45];
    let blank = RcTarget::Surface {
        ratios: ratios.to_vec(),
        rc: vec![0.0; 7],
        std: None,
    };
    let exact = blank.predict(&truth, &UngerOptions::default()).unwrap();
    let z = [0.5, -1.0, 1.3, -0.2, 0.7, -1.4, 0.3];
    let mut table = String::from("H,rc,rc_std\n");
    for ((h, rc), z) in ratios.iter().zip(&exact).zip(z) {
        table += &format!("{h},{},0.002\n", rc + 0.002 * z);
    }
    table += "0.5,nan,0.002\n";
    let path = dir.join("rc.csv");
    std::fs::write(&path, table).unwrap();
    path
}

/// `forward --fit`: the law's q fitted to a table of surface radii made
/// from a known q (recovered within its error), the centre in the JSON at
/// the fitted law, and the inputs that make no sense refused (exit 2).
#[test]
fn forward_fits_the_law_to_a_table_of_surface_radii() {
    let dir = std::env::temp_dir().join(format!("sf_forward_fit_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = surface_radii_table(&dir);
    let p = path.to_str().unwrap();
    let mu = "0.4*(1 - q*theta^2/2)";
    let out = run(&[
        "forward", "--mu", mu, "--fit", p, "--free", "q=0", "--height", "0.4", "--json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let q = &v["fit"]["parameters"]["q"];
    let (qv, qs) = (q["value"].as_f64().unwrap(), q["std"].as_f64().unwrap());
    assert!((qv - 0.2).abs() < 3.0 * qs && qs < 0.02, "{q}");
    assert_eq!(v["fit"]["skipped_lines"], serde_json::json!([9]));
    assert_eq!(v["fit"]["errors_from"], "given errors");
    assert_eq!(v["fit"]["alpha"]["one_q_explains_both"], false);
    // The sheets and the centre are those of the fitted law.
    assert!((v["q"].as_f64().unwrap() - qv).abs() < 1e-12);
    let rc = v["centre"]["rc_surface"].as_f64().unwrap();
    // Between the centres of q = 0.1 and 0.3 at H/Rs = 0.4.
    assert!(rc > 0.8605 && rc < 0.9006, "{rc}");
    // Refused: --free without --fit, --fit in the planar scene, a table
    // without the columns, a malformed alpha range.
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "x,rc\n0.1,0.99\n").unwrap();
    for args in [
        vec!["forward", "--mu", mu, "--free", "q=0"],
        vec![
            "forward",
            "--mu",
            mu,
            "--geometry",
            "planar",
            "--fit",
            "fenistein",
            "--free",
            "q=0",
        ],
        vec![
            "forward",
            "--mu",
            mu,
            "--fit",
            bad.to_str().unwrap(),
            "--free",
            "q=0",
        ],
        vec![
            "forward",
            "--mu",
            mu,
            "--fit",
            "fenistein",
            "--free",
            "q=0",
            "--alpha",
            "0.5:0.2",
        ],
        vec!["forward", "--mu", mu, "--fit", "fenistein", "--free", "m=0"],
    ] {
        let out = run(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(!out.stderr.is_empty());
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `forward --fit ... --widths FILE`: alpha measured from W(z) with its
/// error, against the centre's 1/(1+q): widths made with the centre's
/// alpha agree, widths of half the exponent do not, and a width that has
/// no logarithm is refused with its line (exit 2).
#[test]
fn forward_compares_the_centres_alpha_with_measured_widths() {
    let dir = std::env::temp_dir().join(format!("sf_forward_widths_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rc = surface_radii_table(&dir);
    let deviates = [0.3, -1.1, 0.8, 0.2, -0.6, 1.2, -0.4, 0.9, -1.3, 0.1];
    let widths = |alpha: f64, name: &str| {
        let mut t = String::from("z,rc,rc_std,w,w_std\n");
        for (i, d) in deviates.iter().enumerate() {
            let z = 0.04 * (i + 1) as f64;
            let w = 0.05 * z.powf(alpha);
            t += &format!("{z},0.9,0.01,{},{}\n", w * (1.0 + 0.02 * d), 0.02 * w);
        }
        let path = dir.join(name);
        std::fs::write(&path, t).unwrap();
        path
    };
    let mu = "0.4*(1 - q*theta^2/2)";
    let with_widths = |w: &std::path::Path| {
        let (rc, w) = (rc.to_str().unwrap(), w.to_str().unwrap());
        run(&[
            "forward", "--mu", mu, "--fit", rc, "--free", "q=0", "--height", "0.4", "--widths", w,
            "--json",
        ])
    };
    let fit = |w: &std::path::Path| {
        let out = with_widths(w);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{err}");
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["fit"]["alpha"].clone()
    };
    let a = fit(&widths(1.0 / 1.2, "same.csv"));
    let measured = &a["widths"];
    let value = measured["value"].as_f64().unwrap();
    let std = measured["std"].as_f64().unwrap();
    assert!(
        (value - 1.0 / 1.2).abs() < 3.0 * std && std < 0.02,
        "{measured}"
    );
    assert_eq!(measured["points"], 10);
    assert_eq!(measured["errors_from"], "given errors");
    assert_eq!(a["one_q_explains_both"], true, "{a}");
    let b = fit(&widths(0.4, "half.csv"));
    let half = b["widths"]["value"].as_f64().unwrap();
    assert!((half - 0.4).abs() < 0.03, "{b}");
    assert_eq!(b["one_q_explains_both"], false, "{b}");
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "z,w\n0.1,0.02\n0.2,-0.01\n0.3,0.03\n").unwrap();
    let out = with_widths(&bad);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 3"));
    std::fs::remove_dir_all(&dir).ok();
}

/// The centre in `forward`'s JSON: present where Legendre's condition
/// holds (q < 1), and absent with the reason where it does not.
#[test]
fn forward_reports_the_centre_or_why_there_is_none() {
    let out = run(&[
        "forward",
        "--mu",
        "0.4*(1 - 0.3*theta^2/2)",
        "--height",
        "0.4",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let c = &v["centre"];
    let rc = c["rc_surface"].as_f64().unwrap();
    assert!(rc > 0.8 && rc < 0.9128, "{c}");
    assert!(c["legendre_margin"].as_f64().unwrap() > 0.0);
    let out = run(&["forward", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        v["centre"]["none"].as_str().unwrap().contains("Legendre"),
        "{v}"
    );
}

/// `forward --fit` on `fit --data-model erfc --csv` output (the centre
/// Rc(z) inside one cell): the demo zone's centre 1 - z^2.5 leaves the slit
/// vertically, which no least-torque curve does, so the fit is reported
/// NOT CONSISTENT and exits 1 rather than quoting its q as an answer.
#[test]
fn forward_fit_reads_the_erfc_fit_and_says_when_the_centre_does_not_fit() {
    let dir = std::env::temp_dir().join(format!("sf_forward_erfc_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("erfc.csv");
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/data/demo_omega.csv");
    let out = run(&[
        "fit",
        "--data",
        data,
        "--data-model",
        "erfc",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mu = "0.4*(1 - q*theta^2/2)";
    let args = [
        "forward",
        "--mu",
        mu,
        "--fit",
        csv.to_str().unwrap(),
        "--free",
        "q=0",
    ];
    let out = run(&[&args[..], &["--height", "0.6", "--json"]].concat());
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let fit = &v["fit"];
    assert_eq!(fit["consistent"], false, "{fit}");
    assert!(fit["chi2_per_dof"].as_f64().unwrap() > 100.0);
    assert_eq!(fit["predicted"].as_array().unwrap().len(), 61);
    let out = run(&[&args[..], &["--height", "0.6"]].concat());
    assert!(String::from_utf8_lossy(&out.stdout).contains("NOT CONSISTENT"));
    std::fs::remove_dir_all(&dir).ok();
}
