//! A command line for real studies (issue 14, items 2-4): physically
//! meaningless input is refused or noted, H and rho_g are names in
//! formulas, unused parameters are noted, log-spaced grids and point files.

use crate::common;
use common::run;

const OMEGA: &str = "0.5*erfc((r-1+z^2.5)/0.08)";

fn residual(extra: &[&str]) -> (Option<i32>, String, String) {
    let mut args = vec!["residual", "--omega", OMEGA, "--at", "0.95,0.3"];
    args.extend_from_slice(extra);
    let o = run(&args);
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn physically_meaningless_numbers_are_bad_input() {
    for (extra, needle) in [
        (&["--height", "-0.6"][..], "--height"),
        (&["--mu", "-0.4"][..], "--mu"),
        (&["--nu", "-1"][..], "--nu"),
        (&["--rho-g", "-1"][..], "--rho-g"),
        (&["--pressure", "-4"][..], "--pressure"),
        (&["--geometry", "planar", "--incline", "30"][..], "30deg"),
        (&["--geometry", "planar", "--incline", "2"][..], "--incline"),
        (
            &["--geometry", "planar", "--incline", "30degrees"][..],
            "not an angle",
        ),
    ] {
        let mut args = extra.to_vec();
        if extra.contains(&"planar") {
            // The planar scene needs an x formula.
            let o = run(&[
                &["residual", "--omega", "z", "--at", "0,0.3"][..],
                &args[..],
            ]
            .concat());
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
            assert!(err.contains(needle), "{extra:?}: {err}");
            continue;
        }
        args.insert(0, "--json");
        let (code, _, err) = residual(&args);
        assert_eq!(code, Some(2), "{extra:?}: {err}");
        assert!(err.contains(needle), "{extra:?}: {err}");
    }
}

#[test]
fn an_incline_in_degrees_is_the_same_as_in_radians() {
    let get = |beta: &str, mu: &str| {
        let o = run(&[
            "residual",
            "--geometry",
            "planar",
            "--omega",
            "z",
            "--incline",
            beta,
            "--mu",
            mu,
            "--at",
            "0,0.3",
            "--json",
        ]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        common::json(&o)["summary"]["max"].as_f64().unwrap()
    };
    // Balanced at mu = tan(beta) whichever unit beta is typed in...
    assert!(get("30deg", "tan(pi/6)") < 1e-15);
    assert!(get("0.5235987755982988rad", "tan(pi/6)") < 1e-15);
    // ... and not at the radian reading of the number 30 (refused anyway) or 0.3.
    assert!(get("0.3", "tan(pi/6)") > 1e-2);
}

#[test]
fn points_above_the_free_surface_and_negative_friction_are_noted() {
    let (code, _, err) = residual(&["--at", "0.95,0.7"]);
    assert_eq!(code, Some(0));
    assert!(err.contains("P < 0 at 1 of 2 points"), "{err}");
    let (_, _, err) = residual(&["--mu", "0.1 - theta^2"]);
    assert!(err.contains("mu = tau/P < 0 at 1 of 1 points"), "{err}");
    let (_, _, quiet) = residual(&[]);
    assert!(!quiet.contains("note:"), "{quiet}");
}

#[test]
fn h_and_rho_g_are_names_in_formulas_and_given_once() {
    let json = |extra: &[&str]| {
        let (code, out, err) = residual(&[&["--json"][..], extra].concat());
        assert_eq!(code, Some(0), "{err}");
        serde_json::from_str::<serde_json::Value>(&out).unwrap()
    };
    // The pressure written out with H and rho_g is the hydrostatic one.
    let a = json(&["--height", "0.7", "--rho-g", "2"]);
    let b = json(&[
        "--height",
        "0.7",
        "--rho-g",
        "2",
        "--pressure",
        "rho_g*(H - z)",
    ]);
    assert_eq!(a["points"][0]["residual"], b["points"][0]["residual"]);
    let (code, _, err) = residual(&["--param", "H=0.5"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("`H` is given twice"), "{err}");
    // The same value twice is not a contradiction.
    assert_eq!(residual(&["--param", "H=0.6"]).0, Some(0));
}

#[test]
fn unused_parameters_and_near_misses_are_named() {
    let (code, _, err) = residual(&["--param", "W=3"]);
    assert_eq!(code, Some(0));
    assert!(
        err.contains("--param W=3 is not used by any formula"),
        "{err}"
    );
    let (_, _, used) = residual(&["--param", "W=0.08", "--mu", "W*5"]);
    assert!(!used.contains("not used"), "{used}");
    let (code, _, err) = residual(&["--pressure", "hydrostatik"]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("did you mean `--pressure hydrostatic`"),
        "{err}"
    );
    let o = run(&[
        "residual",
        "--family",
        "A + 0.5*z^2",
        "--label",
        "B",
        "--at",
        "1,0.2",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.contains("--label A"), "{err}");
}

#[test]
fn log_spaced_grids_and_point_files() {
    let o = run(&[
        "residual",
        "--omega",
        OMEGA,
        "--grid",
        "0.9:0.9:1,1e-4:0.1:4log",
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = common::json(&o);
    let z: Vec<f64> = v["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["coords"][1].as_f64().unwrap())
        .collect();
    let want = [1e-4, 1e-3, 1e-2, 0.1];
    for (a, b) in z.iter().zip(want) {
        assert!((a - b).abs() <= 1e-15 * b, "{z:?}");
    }
    let bad = run(&["residual", "--omega", OMEGA, "--grid", "0.9:1:2,0:0.1:4log"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("one sign"));
    // A point file: the coordinate columns by name, other columns ignored.
    let dir = std::env::temp_dir().join(format!("shearfree-study-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("pts.csv");
    std::fs::write(&f, "id,z,r\n1,0.3,0.95\n2,0.2,0.9\n").unwrap();
    let o = run(&[
        "residual",
        "--omega",
        OMEGA,
        "--points",
        f.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = common::json(&o);
    assert_eq!(v["points"][0]["coords"][0].as_f64(), Some(0.95));
    assert_eq!(v["points"][1]["coords"][1].as_f64(), Some(0.2));
    std::fs::write(&f, "r,z\n0.9,0.3\n0.9,nan\n").unwrap();
    let o = run(&[
        "residual",
        "--omega",
        OMEGA,
        "--points",
        f.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.contains("--points") && err.contains(":3"), "{err}");
}

/// Run the binary and poll its peak resident memory (VmHWM, kB) until it ends.
fn peak_rss_kb(args: &[&str]) -> (std::process::Output, u64) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_shearfree"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let status = format!("/proc/{}/status", child.id());
    let mut peak = 0u64;
    loop {
        if let Ok(text) = std::fs::read_to_string(&status)
            && let Some(line) = text.lines().find(|l| l.starts_with("VmHWM:"))
        {
            let kb: u64 = line
                .split_whitespace()
                .nth(1)
                .and_then(|v| v.parse().ok())
                .unwrap_or(0);
            peak = peak.max(kb);
        }
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    (child.wait_with_output().unwrap(), peak)
}

#[test]
fn a_streamed_summary_runs_in_memory_independent_of_the_grid() {
    let run_grid = |grid: &str| {
        peak_rss_kb(&[
            "residual",
            "--omega",
            OMEGA,
            "--grid",
            grid,
            "--summary",
            "--json",
        ])
    };
    // Both runs last long enough for the polling to see their peak (a run of
    // a few milliseconds can end before its first sample, which then reads
    // the 4 kB of a process that has not yet been exec'd).
    let (small, small_kb) = run_grid("0.8:1.1:500,0.05:0.55:300");
    let (large, large_kb) = run_grid("0.8:1.1:2000,0.05:0.55:300");
    assert!(
        small_kb > 1024,
        "the small run was not sampled: {small_kb} kB"
    );
    assert_eq!(
        small.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&small.stderr)
    );
    assert_eq!(large.status.code(), Some(0));
    // 4 times the points, the same memory (to the allocator's slack), and far below
    // what 6e5 held points would take (~150 MB as JSON values).
    assert!(
        large_kb < small_kb + 4096 && large_kb < 50 * 1024,
        "{small_kb} kB -> {large_kb} kB"
    );
    let v: serde_json::Value = serde_json::from_slice(&large.stdout).unwrap();
    assert_eq!(v["summary"]["points"].as_u64(), Some(600_000));
    assert_eq!(v["grid"]["points"].as_u64(), Some(600_000));
    assert!(v["produced_by"]["command"].as_array().unwrap().len() > 3);
    // The streamed summary is the held one's.
    let held = run(&[
        "residual",
        "--omega",
        OMEGA,
        "--grid",
        "0.8:1.1:500,0.05:0.55:300",
        "--json",
    ]);
    let h: serde_json::Value = serde_json::from_slice(&held.stdout).unwrap();
    let s: serde_json::Value = serde_json::from_slice(&small.stdout).unwrap();
    assert_eq!(h["summary"], s["summary"]);
    // A grid too large to hold is still refused without --summary.
    let o = run(&[
        "residual",
        "--omega",
        OMEGA,
        "--grid",
        "0.8:1.1:4001,0.05:0.55:1001",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("a streamed summary takes more"));
}

#[test]
fn outputs_say_what_produced_them_and_bad_paths_fail_before_computing() {
    let dir = std::env::temp_dir().join(format!("shearfree-prov-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("r.csv");
    let o = run(&[
        "residual",
        "--omega",
        OMEGA,
        "--grid",
        "0.9:1:3,1e-3:0.3:4log",
        "--csv",
        f.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(&f).unwrap();
    let mut lines = text.lines();
    // The header first (numpy's genfromtxt takes its names from the first line), then the
    // provenance as # lines, which numpy and pandas skip.
    assert!(lines.next().unwrap().starts_with("r,z,status"));
    assert!(lines
        .next()
        .unwrap()
        .starts_with("# produced by shearfree "));
    let cmd = lines.next().unwrap();
    assert!(
        cmd.starts_with("# command: ")
            && cmd.contains("--grid")
            && cmd.contains("'0.5*erfc((r-1+z^2.5)/0.08)'"),
        "{cmd}"
    );
    assert_eq!(lines.count(), 12);
    let o = run(&["residual", "--omega", OMEGA, "--at", "0.9,0.3", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["produced_by"]["program"], "shearfree");
    // An unwritable output path is an error before anything is computed.
    let o = run(&[
        "residual",
        "--omega",
        OMEGA,
        "--at",
        "0.9,0.3",
        "--csv",
        "/nonexistent/dir/x.csv",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(o.stdout.is_empty(), "nothing computed or printed");
    assert!(String::from_utf8_lossy(&o.stderr).contains("directory does not exist"));
}

#[test]
fn laws_may_depend_on_the_position_and_use_min_and_max() {
    let get = |mu: &str| {
        let (code, out, err) = residual(&["--mu", mu, "--json"]);
        assert_eq!(code, Some(0), "{mu}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        v["points"][0]["stress"][2].as_f64().unwrap()
            / v["points"][0]["stress"][1].as_f64().unwrap()
    };
    // tau/P is the law at the point (0.95, 0.3).
    assert!((get("0.4 + 0.1*r") - 0.495).abs() < 1e-12);
    assert!((get("0.4 - 0.2*z") - 0.34).abs() < 1e-12);
    assert!((get("min(0.5, 0.3 + r)") - 0.5).abs() < 1e-15);
    assert!((get("max(0.1, 0.4*cos(theta))") - 0.4 * (-0.3897750f64).cos()).abs() < 1e-6);
}

#[test]
fn table_commands_write_csv_that_numpy_reads() {
    let dir = std::env::temp_dir().join(format!("shearfree-tables-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (args, cols, rows) in [
        (vec!["unger", "--sweep", "0.6:0.8:5"], 9usize, 5usize),
        (vec!["tension", "--alpha", "0.3,0.5"], 8, 2),
        (vec!["family-scan", "--alpha", "0,0.4"], 8, 2),
        (
            vec!["check", "--omega", OMEGA, "--grid", "0.5:1:3,0.1:0.3:2"],
            21,
            6,
        ),
    ] {
        let f = dir.join(format!("{}.csv", args[0]));
        let mut a = args.clone();
        a.extend(["--csv", f.to_str().unwrap()]);
        let o = run(&a);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let text = std::fs::read_to_string(&f).unwrap();
        let data: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(data.len(), rows + 1, "{args:?}");
        for l in &data {
            // No cell holds the delimiter (reasons and regimes are plain text).
            assert_eq!(l.split(',').count(), cols, "{args:?}: {l}");
        }
    }
    let o = run(&[
        "unger",
        "--sweep",
        "0.6:0.8:5",
        "--branch",
        "open",
        "--csv",
        "/tmp/x.csv",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn large_maps_are_an_embedded_raster_and_stay_small() {
    let dir = std::env::temp_dir().join(format!("shearfree-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("map.svg");
    let o = run(&[
        "residual",
        "--omega",
        OMEGA,
        "--grid",
        "0.8:1.1:400,0.05:0.55:400",
        "--svg",
        f.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let svg = std::fs::read_to_string(&f).unwrap();
    assert!(svg.len() < 2_000_000, "{} bytes", svg.len());
    assert!(svg.contains("data:image/png;base64,"));
    // The sheets are drawn after (above) the image.
    assert!(svg.find("<image").unwrap() < svg.rfind("<polyline").unwrap());
    assert!(svg.matches("<rect").count() < 1000);
}

#[test]
fn the_signed_component_map_has_a_legend_and_no_negative_zero() {
    let dir = std::env::temp_dir().join(format!("shearfree-signed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("r2.svg");
    let o = run(&[
        "residual",
        "--omega",
        OMEGA,
        "--mu",
        "0.4*(1 - 0.75*theta^2)",
        "--grid",
        "0.8:1.1:31,0.05:0.55:26",
        "--svg",
        f.to_str().unwrap(),
        "--map",
        "r2",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let svg = std::fs::read_to_string(&f).unwrap();
    assert!(svg.contains("R2/(rho g)"));
    assert!(svg.contains("sheets (traced level sets)"));
    assert!(svg.contains("mu = 0.4*(1 - 0.75*theta^2)") && svg.contains("H = 0.6"));
    assert!(!svg.contains(">-0.0<") && !svg.contains(">-0<"));
    // Both signs of R2 occur on this grid: blue and red cells (cool-warm end colours).
    let o = run(&[
        "residual",
        "--omega",
        OMEGA,
        "--grid",
        "0.8:1.1:3,0.05:0.55:3",
        "--map",
        "r2",
    ]);
    assert_eq!(o.status.code(), Some(2), "--map needs --svg");
}

#[test]
fn small_theta_refuses_a_mu_that_contradicts_q() {
    let o = run(&["small-theta", "--q", "1.5", "--mu", "0.4"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("q = -mu''(0)/mu(0) = 0 ") && err.contains("--q is 1.5"),
        "{err}"
    );
    // The same law written differently is accepted: mu0 cos(theta)^q has q at theta = 0.
    let o = run(&[
        "small-theta",
        "--q",
        "1.5",
        "--mu",
        "0.4*cos(theta)^1.5",
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn check_summary_streams_and_gives_the_verdict_of_the_full_check() {
    let grid = "0.8:1.1:40,0.05:0.55:30";
    let full = run(&["check", "--omega", OMEGA, "--grid", grid, "--json"]);
    let streamed = run(&[
        "check",
        "--omega",
        OMEGA,
        "--grid",
        grid,
        "--summary",
        "--json",
    ]);
    assert_eq!(full.status.code(), streamed.status.code());
    let f: serde_json::Value = serde_json::from_slice(&full.stdout).unwrap();
    let s: serde_json::Value = serde_json::from_slice(&streamed.stdout).unwrap();
    assert_eq!(f["summary"], s["summary"]);
    let text = run(&["check", "--omega", OMEGA, "--grid", grid, "--summary"]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("verdict: "));
}

#[test]
fn steps_and_branches_in_formulas() {
    // A friction that switches with the sheet angle, and a level function made
    // of two pieces: the branch taken gives the value and the derivatives.
    let o = run(&[
        "residual",
        "--omega",
        "if(r - 1, -2*r + 1, -r) + 0*z",
        "--mu",
        "0.4 + 0.1*heaviside(theta - 0.1)",
        "--at",
        "0.5,0.3",
        "--at",
        "1.5,0.3",
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for p in v["points"].as_array().unwrap() {
        // Vertical sheets: theta = 0, so mu = 0.4 on both pieces.
        assert_eq!(p["theta"], 0.0, "{p}");
        assert!(
            (p["stress"][2].as_f64().unwrap() - 0.4 * 0.3).abs() < 1e-15,
            "{p}"
        );
    }
    let o = run(&["residual", "--omega", "if(r, z)", "--at", "0.5,0.3"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.contains("`if` takes 3 argument(s), got 2"), "{err}");
}

#[test]
fn small_theta_writes_its_level_curves_as_csv() {
    let path =
        std::env::temp_dir().join(format!("shearfree-small-theta-{}.csv", std::process::id()));
    let o = run(&["small-theta", "--q", "1.5", "--csv", path.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    assert_eq!(lines.next(), Some("curve,equation,x0,z0,x,z"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    for eq in ["eq:res", "eq:full"] {
        assert!(rows.iter().filter(|r| r[1] == eq).count() > 100, "{eq}");
    }
    // Every row is numbers but the equation's name.
    for r in &rows {
        assert_eq!(r.len(), 6);
        for (k, v) in r.iter().enumerate() {
            assert!(k == 1 || v.parse::<f64>().is_ok(), "{r:?}");
        }
    }
    assert!(text.contains("# command:"));
    std::fs::remove_file(&path).ok();
}
