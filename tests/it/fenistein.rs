//! Fenistein's per-height erfc model (issue 12): Rc(z) and W(z) with
//! calibrated errors, and the analytic foliation it writes.

use crate::common;
use common::theta_law;
use shearfree::expr::Expr;
use shearfree::kernel::frame::ShearFreeFrame;
use shearfree::kernel::residual::residual_with;
use shearfree::model::foliation::LevelSet;
use shearfree::model::geometry::Geometry;
use shearfree::model::table::GridSamples;
use shearfree::numerics::rng::SplitMix64;
use shearfree::studies::fenistein::erfc_model;

fn rc(z: f64) -> f64 {
    1.0 - 0.5 * z * z
}
fn width(z: f64) -> f64 {
    0.1 + 0.2 * z
}

/// The zone of `samples` as an analytic foliation: Rc = 1 - z^2/2,
/// W = 0.1 + 0.2 z.
fn truth_foliation() -> LevelSet<Expr> {
    LevelSet(
        Expr::parse(
            "0.5*erfc((r - (1 - 0.5*z^2))/(0.1 + 0.2*z))",
            &["r", "z"],
            &Default::default(),
        )
        .unwrap(),
    )
}

fn samples(noise: f64, seed: u64, rising: bool) -> GridSamples {
    let h: Vec<f64> = (0..101).map(|i| 0.5 + 0.01 * i as f64).collect();
    let z: Vec<f64> = (0..31).map(|j| 0.02 * j as f64).collect();
    let mut rng = SplitMix64(seed);
    let mut omega = Vec::new();
    for &r in &h {
        for &zz in &z {
            let u = (r - rc(zz)) / width(zz);
            let u = if rising { -u } else { u };
            omega.push(0.5 * libm::erfc(u) + noise * rng.normal());
        }
    }
    GridSamples {
        geometry: Geometry::Axisymmetric,
        h,
        z,
        omega,
        source: "synthetic".into(),
    }
}

#[test]
fn the_tables_recover_the_zone_within_their_errors() {
    let m = erfc_model(&samples(0.01, 3, false)).unwrap();
    assert_eq!(m.heights.len(), 31, "{:?}", m.skipped);
    assert!((m.rms / 0.01 - 1.0).abs() < 0.1, "{}", m.rms);
    let mut pulls = Vec::new();
    for f in &m.heights {
        pulls.push((f.rc - rc(f.z)) / f.rc_std);
        pulls.push((f.w - width(f.z)) / f.w_std);
        assert!((f.a).abs() < 0.01 && (f.b - 1.0).abs() < 0.02, "{f:?}");
    }
    let rms = (pulls.iter().map(|p| p * p).sum::<f64>() / pulls.len() as f64).sqrt();
    eprintln!("per-height pulls of Rc and W: rms {rms:.3}");
    assert!(pulls.iter().all(|p| p.abs() < 4.0), "{pulls:?}");
    assert!((0.6..1.5).contains(&rms), "rms pull {rms}");
    // The smooth profiles, and their errors against the truth.
    for z in [0.05, 0.3, 0.55] {
        assert!((m.rc.at(z) - rc(z)).abs() < 3e-3, "{z}");
        assert!((m.w.at(z) - width(z)).abs() < 3e-3, "{z}");
    }
    assert!(m.rc.chi2_per_dof < 2.0 && m.w.chi2_per_dof < 2.0, "{m:?}");
}

#[test]
fn the_formula_is_a_foliation_with_the_truths_frame() {
    // Issue 12's accuracy target for data: theta within 0.03 rad at 0.5 % noise.
    let m = erfc_model(&samples(0.005, 4, false)).unwrap();
    let g = Geometry::Axisymmetric;
    let fitted = LevelSet(Expr::parse(&m.omega, &["r", "z"], &Default::default()).unwrap());
    let truth = truth_foliation();
    let mut worst = 0.0f64;
    for z in [0.1, 0.3, 0.5] {
        for du in [-1.0, 0.0, 1.0] {
            let r = rc(z) + du * width(z);
            let a = ShearFreeFrame::at(g, &fitted, r, z).unwrap();
            let b = ShearFreeFrame::at(g, &truth, r, z).unwrap();
            worst = worst.max((a.theta - b.theta).abs());
        }
    }
    assert!(worst < 0.03, "theta off by {worst}");
    // Noise-free samples give the truth's sheets (theta within 2e-3, the target there).
    let m = erfc_model(&samples(0.0, 4, false)).unwrap();
    let exact = LevelSet(Expr::parse(&m.omega, &["r", "z"], &Default::default()).unwrap());
    for z in [0.1, 0.3, 0.5] {
        for du in [-1.0, 0.0, 1.0] {
            let r = rc(z) + du * width(z);
            let a = ShearFreeFrame::at(g, &exact, r, z).unwrap();
            let b = ShearFreeFrame::at(g, &truth, r, z).unwrap();
            assert!((a.theta - b.theta).abs() < 2e-3, "{z} {du}");
            assert!(
                (a.kappa1 - b.kappa1).abs() < 0.02 * b.kappa1.abs().max(1.0),
                "{z} {du}"
            );
        }
    }
}

#[test]
fn a_rising_profile_has_a_negative_width_and_the_same_sheets() {
    let m = erfc_model(&samples(0.0, 5, true)).unwrap();
    for f in &m.heights {
        assert!(f.w < 0.0 && (f.w + width(f.z)).abs() < 1e-6, "{f:?}");
        assert!((f.rc - rc(f.z)).abs() < 1e-6);
    }
}

#[test]
fn data_without_a_zone_are_refused() {
    let mut s = samples(0.0, 6, false);
    s.omega.iter_mut().for_each(|v| *v = 0.3);
    let e = erfc_model(&s).unwrap_err().to_string();
    assert!(e.contains("three or more") && e.contains("constant"), "{e}");
}

#[test]
fn the_command_line_gives_the_tables_and_uses_the_model_as_a_foliation() {
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/data/demo_omega.csv");
    let bin = env!("CARGO_BIN_EXE_shearfree");
    let out = std::process::Command::new(bin)
        .args(["fit", "--data", data, "--data-model", "erfc", "--json"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let heights = v["heights"].as_array().unwrap();
    assert_eq!(heights.len(), 61);
    // The demo zone: Rc = 1 - z^2.5 (make_demo_data.rs).
    for h in heights {
        let z = h["z"].as_f64().unwrap();
        let (rc, s) = (h["rc"].as_f64().unwrap(), h["rc_std"].as_f64().unwrap());
        assert!((rc - (1.0 - z.powf(2.5))).abs() < 5.0 * s + 1e-4, "{h}");
    }
    let omega = v["omega"].as_str().unwrap();
    // The same sheets through --data-model erfc and through --omega.
    let theta = |args: &[&str]| -> f64 {
        let out = std::process::Command::new(bin)
            .args(["residual", "--at", "0.95,0.3", "--json"])
            .args(args)
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["points"][0]["theta"].as_f64().unwrap()
    };
    let a = theta(&["--data", data, "--data-model", "erfc"]);
    // Its error bars: theta's and the residual's (e2 carries the friction
    // law; the default stress has no sheet dependence in e1 and e3 here).
    let out = std::process::Command::new(bin)
        .args([
            "residual",
            "--at",
            "0.95,0.3",
            "--json",
            "--data",
            data,
            "--data-model",
            "erfc",
        ])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let u = &v["points"][0]["uncertainty"];
    let sd = u["theta"].as_f64().unwrap();
    assert!(sd > 0.0 && sd < 0.01, "{u}");
    let r = u["residual"].as_array().unwrap();
    assert!(r[1].as_f64().unwrap() > 0.0, "{u}");
    let b = theta(&["--omega", omega]);
    let exact = theta(&[
        "--omega",
        "0.5*erfc((r - (1 - z^2.5))/(0.08*((z + 0.02)/0.6)^0.4))",
    ]);
    assert_eq!(a, b);
    assert!((a - exact).abs() < 0.03, "{a} {exact}");
    assert!((a - exact).abs() < 4.0 * sd, "{a} {exact} +/- {sd}");
    // The figure of the model: every height's Rc in the SVG's data (one
    // error bar each) and Fenistein's law with Rs = Rc(0); --netcdf belongs
    // to the spline model.
    let dir = std::env::temp_dir().join(format!("shearfree-erfc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("erfc.svg");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "fit",
            "--data",
            data,
            "--data-model",
            "erfc",
            "--length-unit",
            "mm",
        ];
        args.extend_from_slice(extra);
        std::process::Command::new(bin)
            .args(&args)
            .output()
            .unwrap()
    };
    let out = run(&["--svg", svg.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    for label in [
        "Rc [mm]",
        "z [mm]",
        "|W| [mm]",
        "Rs (1 - (z/Rs)^(5/2))",
        "standard error (",
    ] {
        assert!(text.contains(label), "{label} missing from the erfc figure");
    }
    let nc = dir.join("erfc.nc");
    let out = run(&["--netcdf", nc.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(!nc.exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_error_bars_of_the_model_frame_are_calibrated() {
    // Pulls of theta, kappa1, kappa3 against the truth over the zone, for
    // several noise draws: their rms near 1 and the 2-sigma coverage near 95 %.
    let g = Geometry::Axisymmetric;
    let truth = truth_foliation();
    let (mut pulls, mut inside) = (Vec::new(), 0usize);
    let (mut rpulls, mut rinside) = (Vec::new(), 0usize);
    let law = theta_law(g);
    for seed in 10..16 {
        let m = erfc_model(&samples(0.01, seed, false)).unwrap();
        let fitted = LevelSet(Expr::parse(&m.omega, &["r", "z"], &Default::default()).unwrap());
        for z in [0.1, 0.2, 0.3, 0.4, 0.5] {
            for du in [-1.0, -0.5, 0.0, 0.5, 1.0] {
                let r = rc(z) + du * width(z);
                let a = ShearFreeFrame::at(g, &fitted, r, z).unwrap();
                let b = ShearFreeFrame::at(g, &truth, r, z).unwrap();
                let s = m.frame_std(r, z).unwrap();
                for (d, sd) in [
                    (a.theta - b.theta, s.theta),
                    (a.kappa1 - b.kappa1, s.kappa1),
                    (a.kappa3 - b.kappa3, s.kappa3),
                ] {
                    assert!(sd > 0.0 && sd.is_finite());
                    pulls.push(d / sd);
                    inside += usize::from(d.abs() <= 2.0 * sd);
                }
                // The residual of the law on the fitted sheets against that
                // on the true sheets, component by component.
                let ra = residual_with(g, &fitted, &law, law.body, r, z).unwrap();
                let rb = residual_with(g, &truth, &law, law.body, r, z).unwrap();
                let sr = m.residual_std(false, &law, law.body, g, r, z).unwrap();
                for (k, &s) in sr.iter().enumerate() {
                    let d = ra.residual[k] - rb.residual[k];
                    assert!(s > 0.0 && s.is_finite(), "component {k}: std {s}");
                    rpulls.push(d / s);
                    rinside += usize::from(d.abs() <= 2.0 * s);
                }
            }
        }
    }
    let n = pulls.len() as f64;
    let rms = (pulls.iter().map(|p| p * p).sum::<f64>() / n).sqrt();
    let coverage = inside as f64 / n;
    eprintln!(
        "erfc model frame: rms pull {rms:.3}, 2-sigma coverage {coverage:.3} over {n} values"
    );
    assert!((0.7..1.4).contains(&rms), "rms pull {rms}");
    assert!(coverage > 0.85, "2-sigma coverage {coverage}");
    let n = rpulls.len() as f64;
    let rms = (rpulls.iter().map(|p| p * p).sum::<f64>() / n).sqrt();
    let coverage = rinside as f64 / n;
    eprintln!(
        "erfc model residual: rms pull {rms:.3}, 2-sigma coverage {coverage:.3} over {n} values"
    );
    assert!(n >= 100.0, "{n} residual values");
    assert!((0.7..1.4).contains(&rms), "residual rms pull {rms}");
    assert!(
        (0.85..0.995).contains(&coverage),
        "residual 2-sigma coverage {coverage}"
    );
}
