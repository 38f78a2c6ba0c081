//! The `shearfree` binary: interface, exit statuses, clear errors, and a
//! snapshot of the human-readable `check` report.

use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_shearfree"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn check_json_has_the_documented_keys() {
    let o = run(&[
        "check",
        "--omega",
        "0.5*erfc((r - Rs)/W)",
        "--param",
        "Rs=1",
        "--param",
        "W=0.1",
        "--at",
        "0.95,0.3",
        "--at",
        "1.05,0.1",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts.len(), 2);
    for key in [
        "coords",
        "theta",
        "kappa1",
        "kappa3",
        "connection",
        "div_closed_form",
        "div_frame",
        "div_cartesian",
    ] {
        assert!(!pts[0][key].is_null(), "missing {key}");
    }
    assert_eq!(pts[0]["connection"].as_array().unwrap().len(), 3);
    assert_eq!(pts[0]["connection"][0][0].as_array().unwrap().len(), 3);
    assert_eq!(pts[1]["coords"], serde_json::json!([1.05, 0.1]));
    assert!(v["summary"]["max_rel_disagreement"].as_f64().unwrap() < 1e-12);
    assert!(v["summary"]["max_abs_disagreement"].is_number());
}

#[test]
fn negative_coordinates_as_typed() {
    for at in [["--at", "-0.2,0.15"], ["--at=-0.2,0.15", ""]] {
        let mut args = vec!["check", "--geometry", "planar", "--theta", "0.3*x - 0.2*z"];
        args.extend(at.iter().filter(|s| !s.is_empty()));
        args.push("--json");
        let o = run(&args);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        assert_eq!(v["points"][0]["coords"], serde_json::json!([-0.2, 0.15]));
    }
}

#[test]
fn grid_and_family_input() {
    let o = run(&[
        "check",
        "--family",
        "B + 0.5*z^2",
        "--label",
        "B",
        "--grid",
        "0.5:1.5:3,0:0.6:4",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["points"].as_array().unwrap().len(), 12);
}

#[test]
fn bad_input_exits_2_with_a_clear_message() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["check", "--omega", "0.5*erfc((r-1)/", "--at", "1,0.2"],
            "expected",
        ),
        (
            &["check", "--omega", "rr - z", "--at", "1,0.2"],
            "unknown name `rr`",
        ),
        (
            &["check", "--omega", "foo(r)", "--at", "1,0.2"],
            "unknown function `foo`",
        ),
        (
            &["check", "--omega", "r", "--pp", "1 +", "--at", "1,0.2"],
            "--pp",
        ),
        (
            &["check", "--omega", "r", "--at", "0,0.2"],
            "on or behind the axis",
        ),
        (&["check", "--omega", "r", "--at", "1"], "two coordinates"),
        (&["check", "--omega", "r", "--at", "1,abc"], "not a number"),
        (
            &["check", "--omega", "r", "--grid", "0:1:0,0:1:3"],
            "at least 1",
        ),
        (
            &["check", "--omega", "r", "--grid", "0:1:100000,0:1:100000"],
            "limit",
        ),
        (
            &["check", "--omega", "r", "--param", "W", "--at", "1,0.2"],
            "NAME=VALUE",
        ),
        (
            &["check", "--omega", "r", "--param", "r=2", "--at", "1,0.2"],
            "coordinate",
        ),
        (
            &["check", "--omega", "r", "--tol", "-1", "--at", "1,0.2"],
            "--tol",
        ),
        (
            &[
                "check",
                "--geometry",
                "spherical",
                "--omega",
                "r",
                "--at",
                "1,0.2",
            ],
            "unknown geometry",
        ),
        (&["check", "--at", "1,0.2"], "required"),
        (
            &["check", "--omega", "r", "--theta", "0", "--at", "1,0.2"],
            "cannot be used",
        ),
        (
            &[
                "check", "--family", "A + z", "--label", "z", "--at", "1,0.2",
            ],
            "clashes",
        ),
    ];
    for (args, needle) in cases {
        let o = run(args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: `{err}` lacks `{needle}`");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        assert!(stdout(&o).is_empty(), "{args:?} printed results");
    }
}

#[test]
fn undefined_points_exit_1_with_reasons() {
    // A grid through the axis, and a degenerate gradient at the ellipses' centre.
    let o = run(&[
        "check",
        "--omega",
        "-((r-1)^2 + (z-0.5)^2)",
        "--grid",
        "0:1:3,0.5:0.5:1",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts[0]["status"], "undefined");
    assert!(pts[0]["reason"].as_str().unwrap().contains("axis"));
    assert_eq!(pts[1]["status"], "ok");
    assert_eq!(pts[2]["status"], "undefined");
    assert!(pts[2]["reason"]
        .as_str()
        .unwrap()
        .contains("grad omega = 0"));
    assert_eq!(v["summary"]["undefined"], 2);
    // A label that does not exist, in the text report.
    let o = run(&["check", "--family", "A^2 + 1", "--at", "0.5,0.1"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stdout(&o).contains("UNDEFINED: no curve of the family passes through this point"));
}

#[test]
fn tolerance_decides_the_verdict() {
    // A tolerance below rounding cannot be resolved: the verdict says so
    // (ill-conditioned), it neither agrees nor claims a disagreement: exit 1.
    let o = run(&[
        "check",
        "--omega",
        "sin(3*r)*cosh(2*z)",
        "--grid",
        "0.5:1.5:4,0:1:4",
        "--tol",
        "1e-30",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stdout(&o).contains("ILL-CONDITIONED"), "{}", stdout(&o));
    // With a tolerance the comparison can resolve, the same points agree.
    let o = run(&[
        "check",
        "--omega",
        "sin(3*r)*cosh(2*z)",
        "--grid",
        "0.5:1.5:4,0:1:4",
        "--tol",
        "1e-10",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
}

#[test]
fn check_report_snapshot() {
    let o = run(&[
        "check",
        "--omega",
        "0.5*erfc((r - 1 + z^2.5)/0.08)",
        "--at",
        "0.95,0.3",
        "--at",
        "1.02,0.1",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path("../../snapshots");
    settings.set_prepend_module_to_snapshot(false);
    // Disagreements are rounding noise; pin only that they are below 1e-13
    // (exactly 0 included: which components round to 0 is the last bit's
    // choice).
    settings.add_filter(r"\d\.\d+e-(1[3-9]|[2-9]\d|\d{3})", "[<1e-13]");
    settings.add_filter(r"(scale: [^)]*)\b0\.0e0\b", "$1[<1e-13]");
    settings.bind(|| insta::assert_snapshot!("check_report_erfc", stdout(&o)));
}

#[test]
fn demo_runs_and_agrees() {
    let o = run(&["demo", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["check"]["undefined"], 0);
    // Every component agrees on its own scale within what its cancellation
    // allows (NOISE_ULPS eps 10^digits lost), and within the tolerance.
    let rel = v["check"]["max_rel_disagreement"].as_f64().unwrap();
    let lost = v["check"]["max_digits_lost"].as_f64().unwrap();
    assert!(
        rel <= shearfree::kernel::check::NOISE_ULPS * f64::EPSILON * 10f64.powf(lost),
        "{rel} {lost}"
    );
    assert!(rel < 1e-10 && v["check"]["ill_conditioned"] == 0);
    assert_eq!(v["check"]["points"], 936);
}

#[test]
fn residual_json_csv_and_svg() {
    let dir = std::env::temp_dir().join(format!("shearfree-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (csv, svg) = (dir.join("r.csv"), dir.join("r.svg"));
    let o = run(&[
        "residual",
        "--omega",
        "0.5*erfc((r-1+z^2.5)/0.08)",
        "--grid",
        "0.8:1.1:7,0.05:0.55:5",
        "--json",
        "--csv",
        csv.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["points"].as_array().unwrap().len(), 35);
    assert_eq!(v["points"][0]["residual"].as_array().unwrap().len(), 3);
    for key in ["max", "rms", "worst_point", "max_relative"] {
        assert!(!v["summary"][key].is_null(), "summary lacks {key}");
    }
    let table = std::fs::read_to_string(&csv).unwrap();
    // The provenance lines (`#`) follow the header; numpy and pandas skip them.
    let lines: Vec<&str> = table.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(lines.len(), 36);
    assert!(lines[0].starts_with("r,z,status,status_code,theta,kappa1,kappa3,R1,R2,R3"));
    assert_eq!(lines[1].split(',').count(), lines[0].split(',').count());
    let pic = std::fs::read_to_string(&svg).unwrap();
    assert!(
        pic.starts_with("<svg") && pic.contains("<polyline") && pic.matches("<rect").count() > 35
    );
    // --svg needs a grid.
    let o = run(&[
        "residual",
        "--omega",
        "r",
        "--at",
        "1,0.2",
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    // A directory is not a file.
    let o = run(&[
        "residual",
        "--omega",
        "r",
        "--at",
        "1,0.2",
        "--csv",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("directory"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn residual_bad_law_input() {
    for (args, needle) in [
        (
            vec![
                "residual", "--omega", "r", "--at", "1,0.2", "--mu", "0.4*thta",
            ],
            "unknown name `thta`",
        ),
        (
            vec![
                "residual",
                "--omega",
                "r",
                "--at",
                "1,0.2",
                "--pressure",
                "1 - q",
            ],
            "--pressure",
        ),
        (
            vec![
                "residual",
                "--omega",
                "r",
                "--at",
                "1,0.2",
                "--incline",
                "0.3",
            ],
            "planar",
        ),
        (
            vec![
                "residual", "--omega", "r", "--at", "1,0.2", "--rho-g", "nan",
            ],
            "finite",
        ),
    ] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn unger_json_and_no_band() {
    let o = run(&["unger", "--height", "0.3", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    for key in ["height", "rs", "rc", "slope_at_bottom", "torque", "curve"] {
        assert!(!v[key].is_null(), "missing {key}");
    }
    let curve = v["curve"].as_array().unwrap();
    assert_eq!(curve[0][0], 0.0);
    // r(0) = Rs to the shooting accuracy (integrator tolerance 1e-11).
    assert!((curve[0][1].as_f64().unwrap() - 1.0).abs() < 1e-9);
    assert_eq!(v["branch"], "open");
    // Above the open band's limit only the dome exists.
    let o = run(&["unger", "--height", "0.9", "--json"]);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["branch"], "dome");
    assert!(v["rc"].is_null() && v["apex_height"].as_f64().unwrap() < 0.9);
    // The open band alone, as before the dome existed.
    let o = run(&["unger", "--height", "0.9", "--branch", "open", "--json"]);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(v["error"].as_str().unwrap().contains("no shear band"));
    let o = run(&[
        "unger",
        "--sweep",
        "0.1:0.9:3",
        "--branch",
        "open",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let arr = v.as_array().unwrap();
    assert_eq!(arr.len(), 3);
    assert!(arr[0]["curve"].is_null() && arr[0]["rc"].is_number());
    assert!(arr[2]["error"].is_string());
    let o = run(&["unger", "--sweep", "0.1:0.9:3", "--json"]);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let branches: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["branch"].as_str().unwrap())
        .collect();
    assert_eq!(branches, ["open", "open", "dome"]);
    let o = run(&["unger", "--sweep", "0.1:0.5"]);
    assert_eq!(o.status.code(), Some(2));
    let o = run(&["unger", "--height", "-1"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn family_scan_and_tension_json() {
    let o = run(&[
        "family-scan",
        "--height",
        "0.6",
        "--alpha",
        "0.3,1",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    for key in [
        "alpha",
        "fitted_exponent",
        "fit_range",
        "leading_order_vanishes",
    ] {
        assert!(!v[0][key].is_null(), "missing {key}");
    }
    assert_eq!(v[1]["leading_order_vanishes"], true);
    let o = run(&["tension", "--alpha", "0.5,1.5", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v[0]["negative_fraction"], 1.0);
    assert_eq!(v[1]["negative_fraction"], 0.0);
    for key in ["alpha", "min_required_pp", "max_required_pp"] {
        assert!(!v[0][key].is_null(), "missing {key}");
    }
    assert_eq!(
        run(&["family-scan", "--alpha", "a,b"]).status.code(),
        Some(2)
    );
    assert_eq!(run(&["tension", "--alpha", "-1"]).status.code(), Some(2));
    let text = stdout(&run(&["family-scan", "--alpha", "0,0.4,1"]));
    assert!(
        text.contains("alpha = 0, 1: the residual stays bounded"),
        "{text}"
    );
}

#[test]
fn small_theta_cli_json_and_figure() {
    let svg = std::env::temp_dir().join(format!("shearfree-fig-{}.svg", std::process::id()));
    let o = run(&[
        "small-theta",
        "--q",
        "1.5",
        "--json",
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    for key in [
        "q",
        "fitted_exponent",
        "expected_exponent",
        "curves",
        "fit_range",
        "full",
    ] {
        assert!(!v[key].is_null(), "missing {key}");
    }
    assert!((v["fitted_exponent"].as_f64().unwrap() - 0.4).abs() < 0.02);
    assert!(v["curves"][0]["points"].as_array().unwrap().len() > 10);
    let pic = std::fs::read_to_string(&svg).unwrap();
    // Two panels with curves, axis labels, the dashed power line.
    assert!(
        pic.matches("<polyline").count() > 20,
        "too few curves drawn"
    );
    assert!(pic.contains("z^0.400"));
    assert!(pic.contains("x (distance from the centre plane)"));
    std::fs::remove_file(&svg).unwrap();
    assert_eq!(run(&["small-theta", "--q", "-2"]).status.code(), Some(2));
    assert_eq!(
        run(&["small-theta", "--q", "1", "--mu", "1 - thta"])
            .status
            .code(),
        Some(2)
    );
}

#[test]
fn derive_command() {
    let f = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/derivations/couette-constant-mu.toml"
    );
    let o = run(&["derive", f]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).contains("r'' = (1 + r'^2) (2/r + r'/(H - z))"));
    let o = run(&["derive", f, "--latex"]);
    assert!(
        stdout(&o).contains("\\kappa_1 = \\frac{2 \\cos\\theta}{r}"),
        "{}",
        stdout(&o)
    );
    let o = run(&["derive", f, "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["pass"], true);
    assert!(v["steps"].as_array().unwrap().len() >= 5);
    assert!(v["checks"][0]["figure"].is_string());
    // A failing check exits 1; bad files exit 2 and name the file.
    let dir = std::env::temp_dir().join(format!("shearfree-derive-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let wrong = dir.join("wrong.toml");
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/derivations/inclined-plane.toml"
    ))
    .unwrap();
    std::fs::write(&wrong, src.replace("mu = \"tan(beta)\"", "mu = \"0.3\"")).unwrap();
    assert_eq!(
        run(&["derive", wrong.to_str().unwrap()]).status.code(),
        Some(1)
    );
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "title = \"t\"\ngeometry = \"planar\"\ngrid = \"0:1:2,0:1:2\"\nfoo = 1\n[foliation]\nomega = \"z\"\n").unwrap();
    let o = run(&["derive", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("bad.toml:4") && stderr(&o).contains("foo"),
        "{}",
        stderr(&o)
    );
    let o = run(&["derive", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("directory"));
    let o = run(&["derive", dir.join("missing.toml").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    std::fs::write(&bad, [0xff, 0xfe, 0x00]).unwrap();
    let o = run(&["derive", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("UTF-8"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn demo_text_has_every_headline() {
    let o = run(&["demo"]);
    let t = stdout(&o);
    for needle in [
        "eq. (18) check",
        "Unger's centre curve",
        "r0 + A z^0.4",
        "eq:27",
        "z^0.40",
        "1/(1+q) = 0.4000",
        "verdict: AGREE",
    ] {
        assert!(t.contains(needle), "demo lacks `{needle}`:\n{t}");
    }
}

#[test]
fn unger_in_fenisteins_cell_and_the_transition() {
    let o = run(&[
        "unger",
        "--sweep",
        "10:50:5",
        "--rs",
        "85",
        "--inner-radius",
        "65",
        "--outer-radius",
        "105",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    for row in v.as_array().unwrap() {
        assert_eq!(row["branch"], "open");
        assert_eq!(row["ends_on"], "the free surface");
        let rc = row["rc"].as_f64().unwrap();
        assert!(rc > 65.0 && rc < 85.0, "{row}");
    }
    let o = run(&[
        "unger",
        "--height",
        "0.7",
        "--inner-radius",
        "0.62",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["branch"], "inner_wall");
    assert_eq!(v["ends_on"], "the inner wall");
    assert!(v["contact_height"].as_f64().unwrap() < 0.7);
    let o = run(&["unger", "--height", "0.5", "--inner-radius", "1.2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--inner-radius"), "{}", stderr(&o));
    let o = run(&["unger", "--transition", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let t = v["transition_height"].as_f64().unwrap();
    let l = v["open_limit"].as_f64().unwrap();
    assert!(t > 0.72 && t < l && (l - 0.7426792).abs() < 1e-6, "{v}");
    assert!(v["apex_height_at_transition"].as_f64().unwrap() > 0.3);
}
