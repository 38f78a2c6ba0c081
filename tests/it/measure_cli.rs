//! `shearfree measure` end to end: JSON shape, CSV, the .stat reader, and
//! exit status 2 with the line or column for bad files.

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shearfree"))
}

fn dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("shearfree-measure-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const DATA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/examples/data/synthetic_dem.csv"
);

#[test]
fn the_report_has_the_bins_and_the_sfs_form_and_the_csv_every_node() {
    let d = dir("json");
    let csv = d.join("points.csv");
    let out = bin()
        .args(["measure", "--data", DATA, "--bins", "8", "--json", "--csv"])
        .arg(&csv)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let bins = v["bins"].as_array().unwrap();
    assert_eq!(bins.len(), 8);
    for b in bins {
        for k in ["theta", "mu", "mu_std", "nu", "nu_std", "count"] {
            assert!(b[k].is_number(), "{k}: {b}");
        }
        let law = 0.4 * (1.0 - 0.75 * b["theta"].as_f64().unwrap().powi(2));
        assert!((b["mu"].as_f64().unwrap() - law).abs() < 0.01, "{b}");
    }
    for k in [
        "rms_s12_over_p",
        "rms_s13_over_p",
        "rms_s22_minus_s33_over_p",
        "max_s13_over_p",
    ] {
        assert!(v["sfs_form"][k].as_f64().unwrap() < 0.3, "{k}");
    }
    assert_eq!(v["binning"], "equal-count");
    assert_eq!(v["theta_alone"]["consistent"], true);
    assert!(v["produced_by"]["version"].is_string());
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows = text.lines().filter(|l| !l.starts_with('#')).count();
    assert_eq!(rows, 1 + 81 * 41);
    assert!(text.starts_with("r,z,status,status_code,theta,theta_std,omega,P,s12_over_p"));
}

#[test]
fn bad_files_exit_2_with_the_line_or_the_column() {
    let d = dir("bad");
    let text = std::fs::read_to_string(DATA).unwrap();
    // A missing stress column.
    let missing = d.join("missing.csv");
    std::fs::write(&missing, text.replace(",s_zz,", ",sigma_zz,")).unwrap();
    let out = bin()
        .args(["measure", "--data"])
        .arg(&missing)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("s_zz") && err.contains("sigma_zz"), "{err}");
    // ... which a rename fixes.
    let out = bin()
        .args(["measure", "--data"])
        .arg(&missing)
        .args(["--column", "s_zz=sigma_zz"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The wrong sign.
    let out = bin()
        .args(["measure", "--data", DATA, "--stress-sign", "tension"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--stress-sign") && err.contains("negative"),
        "{err}"
    );
    // A NaN row: its line.
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut f: Vec<String> = lines[40].split(',').map(str::to_string).collect();
    f[5] = "nan".into();
    lines[40] = f.join(",");
    let nan = d.join("nan.csv");
    std::fs::write(&nan, lines.join("\n")).unwrap();
    let out = bin()
        .args(["measure", "--data"])
        .arg(&nan)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("41") && err.contains("NaN"), "{err}");
    // An unknown stress key in a rename.
    let out = bin()
        .args(["measure", "--data", DATA, "--column", "s_xx=a"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--column") && err.contains("s_rr"), "{err}");
}

#[test]
fn the_law_fit_and_the_figures() {
    let d = dir("figures");
    let (svg, map, bal) = (d.join("mu.svg"), d.join("map.svg"), d.join("balance.svg"));
    let out = bin()
        .args([
            "measure",
            "--data",
            DATA,
            "--law",
            "mu0*(1 - q*theta^2/2)",
            "--free",
            "mu0=0.3",
        ])
        .args(["--free", "q=1", "--height", "0.7", "--json", "--svg"])
        .arg(&svg)
        .arg("--map")
        .arg(&map)
        .arg("--balance-map")
        .arg(&bal)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let f = &v["law_fit"];
    assert_eq!(f["converged"], true);
    let p = &f["parameters"];
    let (mu0, q) = (&p[0], &p[1]);
    assert!((mu0["value"].as_f64().unwrap() - 0.4).abs() < 3.5 * mu0["std"].as_f64().unwrap());
    assert!((q["value"].as_f64().unwrap() - 1.5).abs() < 3.5 * q["std"].as_f64().unwrap());
    assert!(f["residual"]["rms"].as_f64().unwrap() > 0.0);
    for path in [&svg, &map, &bal] {
        let s = std::fs::read_to_string(path).unwrap();
        assert!(
            s.starts_with("<svg") && s.len() > 10_000,
            "{}",
            path.display()
        );
    }
    // --free without --law is refused by the parser.
    let out = bin()
        .args(["measure", "--data", DATA, "--free", "q=1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// `--theta-range`: a malformed or empty range is exit 2 naming the flag;
/// a valid one says which nodes were binned.
#[test]
fn theta_range_is_checked_and_reported() {
    for bad in ["0.3:0.1", "a:b", "0.1", "-inf:0"] {
        let o = bin()
            .args(["measure", "--data", DATA, "--theta-range", bad])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{bad}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains("--theta-range"), "{bad}: {e}");
    }
    let o = bin()
        .args(["measure", "--data", DATA, "--theta-range", "-0.3:0.1"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("nodes with theta in [-0.3, 0.1] only"),
        "{out}"
    );
}
