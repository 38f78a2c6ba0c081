//! `--data` and `shearfree fit` as the command line runs them: the formats
//! the common writers produce, every bad-input case with its exit status,
//! and `check --data` against `check --omega` of the generating formula.

use crate::common;
use common::{json, run};
use std::path::PathBuf;

/// A file in a fresh per-test directory.
fn write(test: &str, name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("shearfree-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const OMEGA: &str = "0.5*erfc((r - (1 - z^2.5))/(0.05 + 0.05*z))";

fn omega(r: f64, z: f64) -> f64 {
    0.5 * libm::erfc((r - (1.0 - z.powf(2.5))) / (0.05 + 0.05 * z))
}

/// The noise-free erfc zone on r = 0.6..1.2, z = 0..0.6, spacing 0.01, in
/// the given layout: `csv` (r,z,omega), `numpy` (savetxt with `# r z omega`),
/// `pandas` (index column), `tsv`, `vphi` (r,z,v_phi = omega r).
fn table(layout: &str) -> String {
    let mut s = match layout {
        "csv" => "# the zone\nr,z,omega\n".to_string(),
        "numpy" => "# r z omega\n".to_string(),
        "pandas" => ",r,z,omega\n".to_string(),
        "tsv" => "r\tz\tomega\n".to_string(),
        "vphi" => "r,z,v_phi\n".to_string(),
        _ => unreachable!(),
    };
    let mut k = 0;
    for i in 0..=60 {
        for j in 0..=60 {
            let (r, z) = (0.6 + 0.01 * i as f64, 0.01 * j as f64);
            let w = omega(r, z);
            let line = match layout {
                "csv" => format!("{r},{z},{w}\n"),
                "numpy" => format!("{r:.18e} {z:.18e} {w:.18e}\n"),
                "pandas" => format!("{k},{r},{z},{w}\n"),
                "tsv" => format!("{r}\t{z}\t{w}\n"),
                "vphi" => format!("{r},{z},{}\n", w * r),
                _ => unreachable!(),
            };
            s.push_str(&line);
            k += 1;
        }
    }
    s
}

const POINTS: [&str; 4] = ["0.95,0.3", "0.9,0.45", "0.99,0.15", "0.85,0.5"];

fn check(args: &[&str]) -> serde_json::Value {
    let mut a = vec!["check", "--json"];
    for p in &POINTS {
        a.extend(["--at", p]);
    }
    a.extend(args);
    common::run_ok_json(&a)
}

/// Issue 12's accuracy between two `check --json` outputs at the same points:
/// theta within 2e-3, kappa1 and kappa3 within 2 % of max(1, |kappa|).
fn assert_frames_agree(got: &serde_json::Value, want: &serde_json::Value, what: &str) {
    let t = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    for (a, b) in got["points"]
        .as_array()
        .unwrap()
        .iter()
        .zip(want["points"].as_array().unwrap())
    {
        assert!(
            (t(a, "theta") - t(b, "theta")).abs() < 2e-3,
            "{what}: {a} {b}"
        );
        for k in ["kappa1", "kappa3"] {
            let tol = 0.02 * t(b, k).abs().max(1.0);
            assert!(
                (t(a, k) - t(b, k)).abs() < tol,
                "{what} {k}: {} {}",
                t(a, k),
                t(b, k)
            );
        }
    }
}

/// Every layout gives the same frame as the formula, to issue 12's accuracy
/// (theta 2e-3, kappa 2 % of max(1, |kappa|)), and the verdict AGREE.
#[test]
fn check_data_agrees_with_check_omega_in_every_layout() {
    let exact = check(&["--omega", OMEGA]);
    for layout in ["csv", "numpy", "pandas", "tsv", "vphi"] {
        let f = write("layouts", &format!("{layout}.txt"), &table(layout));
        let d = check(&["--data", f.to_str().unwrap()]);
        assert_eq!(d["summary"]["agree"], true, "{layout}");
        assert_frames_agree(&d, &exact, layout);
        for p in d["points"].as_array().unwrap() {
            assert!(p["uncertainty"]["theta"].as_f64().unwrap() >= 0.0, "{p}");
        }
    }
}

fn fails(test: &str, text: &str, extra: &[&str], needle: &str) {
    let f = write(test, "bad.csv", text);
    let mut a = vec!["check", "--data", f.to_str().unwrap(), "--at", "0.9,0.3"];
    a.extend(extra);
    let o = run(&a);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{test}: {err}");
    assert!(o.stdout.is_empty(), "{test}");
    assert!(err.contains(needle), "{test}: `{needle}` not in: {err}");
}

#[test]
fn bad_data_is_an_error_that_says_where() {
    let good = table("csv");
    fails(
        "column",
        "r,z,w\n1,2,3\n",
        &[],
        "no column `omega`, `v_phi`, `v` or `v_y`",
    );
    fails("named", &good, &["--column", "speed"], "no column `speed`");
    fails("coords", "x,z,omega\n1,2,3\n", &[], "no column `r`");
    let dup = format!("{good}0.6,0.0,0.5\n");
    fails("duplicate", &dup, &[], "appears twice");
    // NaN in a value is a missing sample (issue 41, item 6); in a
    // coordinate it is an error.
    let mut lines: Vec<String> = good.lines().map(String::from).collect();
    lines[5] = "0.6,nan,0.5".into();
    fails("nan", &(lines.join("\n") + "\n"), &[], "line(s) 6");
    lines[5] = "0.6,0.03,inf".into();
    fails("inf", &(lines.join("\n") + "\n"), &[], "line(s) 6");
    fails("one row", "r,z,omega\n0.9,0.3,0.5\n", &[], "single point");
    let flat: String = good
        .lines()
        .map(|l| match l.rsplit_once(',') {
            Some((a, _)) if !l.starts_with('#') && !l.starts_with('r') => format!("{a},0.5\n"),
            _ => format!("{l}\n"),
        })
        .collect();
    fails("constant", &flat, &[], "constant has no level sets");
    // Points off a lattice are scattered data: the spline takes them, the
    // erfc model (a profile per height) does not.
    let scattered: String = good
        .lines()
        .enumerate()
        .map(|(k, l)| match l.split_once(',') {
            Some((r, rest)) if k > 1 => {
                format!("{},{rest}\n", r.parse::<f64>().unwrap() + 1e-5 * k as f64)
            }
            _ => format!("{l}\n"),
        })
        .collect();
    fails(
        "scattered",
        &scattered,
        &["--data-model", "erfc"],
        "the erfc model (a profile per height) needs a full grid",
    );
    fails(
        "garbage",
        "r,z,omega\n1,2,three\n",
        &[],
        "`three` is not a number",
    );
    fails(
        "small",
        "r,z,omega\n0.1,0.1,1\n0.2,0.1,2\n0.1,0.2,3\n0.2,0.2,4\n",
        &[],
        "grid lines along h",
    );
    fails("segments", &good, &["--segments", "0,10"], "--segments");
    fails("smoothing", &good, &["--smoothing=-1"], "--smoothing");
    let o = run(&["check", "--data", "/nonexistent/x.csv", "--at", "0.9,0.3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot read"));
}

#[test]
fn fit_reports_the_noise_and_writes_its_files() {
    // 1 % noise from a fixed sequence.
    let mut rng = shearfree::numerics::rng::SplitMix64(9);
    let mut s = "r,z,omega\n".to_string();
    for i in 0..=60 {
        for j in 0..=60 {
            let (r, z) = (0.6 + 0.01 * i as f64, 0.01 * j as f64);
            s.push_str(&format!("{r},{z},{}\n", omega(r, z) + 0.01 * rng.normal()));
        }
    }
    let f = write("fit", "noisy.csv", &s);
    let csv = f.with_file_name("nodes.csv");
    let svg = f.with_file_name("fit.svg");
    let o = run(&[
        "fit",
        "--data",
        f.to_str().unwrap(),
        "--json",
        "--csv",
        csv.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = json(&o);
    let noise = v["summary"]["noise"].as_f64().unwrap();
    assert!((noise / 0.01 - 1.0).abs() < 0.05, "noise {noise}");
    assert_eq!(v["summary"]["grid"], serde_json::json!([61, 61]));
    let nodes = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(
        nodes.lines().filter(|l| !l.starts_with('#')).count(),
        1 + 61 * 61
    );
    assert!(nodes.starts_with("r,z,data,fitted,status,status_code,theta,theta_std"));
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
}

/// Issue 41, item 6: NaN values on a grid, or rows left out of it, are
/// missing samples: the grid solver weighs them 0 (the fit stays a grid
/// fit, close to the fit of the full grid), and a hole they leave is masked
/// like a gap in scattered data.
#[test]
fn missing_grid_nodes_are_weighed_zero_and_their_gaps_masked() {
    let good = table("csv");
    let mut nan = String::new();
    let mut dropped = String::new();
    for (k, l) in good.lines().enumerate() {
        let hole = l.split(',').collect::<Vec<_>>();
        let in_hole = k > 1 && {
            let (r, z): (f64, f64) = (hole[0].parse().unwrap(), hole[1].parse().unwrap());
            (r - 0.95).abs() < 0.035 && (z - 0.3).abs() < 0.035
        };
        // A hole of 7 x 7 nodes, and a few isolated missing nodes.
        let isolated = k > 1 && k % 97 == 0;
        if in_hole || isolated {
            nan.push_str(&format!("{},{},nan\n", hole[0], hole[1]));
        } else {
            nan.push_str(&format!("{l}\n"));
            dropped.push_str(&format!("{l}\n"));
        }
    }
    for (name, text) in [("nan", &nan), ("dropped", &dropped)] {
        let f = write("missing", &format!("{name}.csv"), text);
        let file = f.to_str().unwrap();
        let o = run(&["fit", "--data", file, "--json"]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let v = json(&o);
        assert_eq!(v["summary"]["grid"], serde_json::json!([61, 61]), "{name}");
        let missing = v["summary"]["missing"].as_u64().unwrap();
        assert!(missing > 49 && missing < 49 + 50, "{name}: {missing}");
        // Away from the hole the frame is the full grid's.
        let full = write("missing", "full.csv", &good);
        let at = |data: &str| {
            let mut a = vec!["check", "--json", "--data", data];
            for p in &POINTS[1..] {
                a.extend(["--at", p]);
            }
            json(&run(&a))
        };
        let (d, f) = (at(file), at(full.to_str().unwrap()));
        for (a, b) in d["points"]
            .as_array()
            .unwrap()
            .iter()
            .zip(f["points"].as_array().unwrap())
        {
            let (ta, tb) = (a["theta"].as_f64().unwrap(), b["theta"].as_f64().unwrap());
            assert!((ta - tb).abs() < 1e-3, "{name}: {a} vs {b}");
        }
        // In the hole: masked as a gap.
        let o = run(&["check", "--data", file, "--at", "0.95,0.3", "--json"]);
        assert_eq!(o.status.code(), Some(1));
        let p = &json(&o)["points"][0];
        assert_eq!(p["status"], "undefined", "{p}");
        assert!(
            p["reason"].as_str().unwrap().contains("a gap in the data"),
            "{p}"
        );
    }
}

/// A scene file can take its foliation from data (`[foliation] data = ...`,
/// relative to the scene file); the derivation's checks then run on the
/// fitted field.
#[test]
fn scene_files_take_data() {
    let f = write("scene", "zone.csv", &table("csv"));
    let scene = f.with_file_name("eq18-data.toml");
    std::fs::write(
        &scene,
        r#"title = "eq. (18) on a fitted field"
reference = ["eq:euler"]
geometry = "axisymmetric"
grid = "0.88:0.98:4,0.25:0.4:4"
conclusion = "eq. (18) holds for the fitted sheets."

[foliation]
data = "zone.csv"

[stress]
pp = "1.3 + 0.2*r - 0.4*z^2"
p = "1 + 0.5*z - 0.3*r*z + 0.2*r^2"
tau = "0.4 - 0.1*r + 0.25*z*r"

[[check]]
kind = "divergence"
tol = 1e-10
"#,
    )
    .unwrap();
    let o = run(&["derive", scene.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains("PASS"), "{out}");
    // A missing data file is an error naming the key.
    let bad = f.with_file_name("missing.toml");
    std::fs::write(
        &bad,
        std::fs::read_to_string(&scene)
            .unwrap()
            .replace("zone.csv", "nope.csv"),
    )
    .unwrap();
    let o = run(&["derive", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("key `foliation.data`"));
    // A law on data needs the filling height: the data's unit is unknown.
    let no_height = f.with_file_name("no-height.toml");
    std::fs::write(
        &no_height,
        std::fs::read_to_string(&scene)
            .unwrap()
            .replace("pp = \"1.3 + 0.2*r - 0.4*z^2\"", "mu = \"0.4\""),
    )
    .unwrap();
    let o = run(&["derive", no_height.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("key `stress.height`"));
}

/// Issue 41, item 7: with --data and no --height, H is the top of the data
/// and a note says so (it was the demo's 0.6 in any unit); the same zone in
/// metres and in millimetres gives the same physics: theta equal, kappa in
/// 1/length (a factor 1000), R in units of rho g (equal).
#[test]
fn data_without_height_take_the_top_and_units_do_not_change_the_physics() {
    let metres = table("csv");
    let mut mm = String::from("r,z,omega\n");
    for line in metres.lines().skip(2) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        mm.push_str(&format!("{},{},{}\n", 1000.0 * v[0], 1000.0 * v[1], v[2]));
    }
    let (fm, fmm) = (
        write("units", "m.csv", &metres),
        write("units", "mm.csv", &mm),
    );
    let res = |f: &PathBuf, at: &str, height: Option<&str>| {
        let mut a = vec![
            "residual",
            "--data",
            f.to_str().unwrap(),
            "--at",
            at,
            "--json",
        ];
        a.extend(["--mu", "0.4*(1 - theta^2/2)"]);
        if let Some(h) = height {
            a.extend(["--height", h]);
        }
        let o = run(&a);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        (json(&o), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let (m, note) = res(&fm, "0.95,0.3", None);
    assert!(note.contains("H = 0.6 is the top of the data"), "{note}");
    let (mm_v, note) = res(&fmm, "950,300", None);
    assert!(note.contains("H = 600 is the top of the data"), "{note}");
    // With --height given there is no note.
    let (_, note) = res(&fm, "0.95,0.3", Some("0.6"));
    assert!(!note.contains("top of the data"), "{note}");
    let (pm, pmm) = (&m["points"][0], &mm_v["points"][0]);
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    assert!((f(pm, "theta") - f(pmm, "theta")).abs() < 1e-9);
    for k in ["kappa1", "kappa3"] {
        assert!(
            (f(pm, k) - 1000.0 * f(pmm, k)).abs() < 1e-7 * f(pm, k).abs().max(1.0),
            "{k}"
        );
    }
    for c in 0..3 {
        let (a, b) = (
            pm["residual"][c].as_f64().unwrap(),
            pmm["residual"][c].as_f64().unwrap(),
        );
        assert!(
            (a - b).abs() < 1e-8 * a.abs().max(1.0),
            "R{} {a} {b}",
            c + 1
        );
    }
    let r2 = pm["residual"][1].as_f64().unwrap();
    assert!(
        r2.abs() > 1e-3,
        "a balance that is not trivially zero: {r2}"
    );
}

fn npy_bytes(shape: &[u64], data: &[f64]) -> Vec<u8> {
    use npyz::WriterBuilder;
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut w = npyz::WriteOptions::<f64>::new()
            .default_dtype()
            .shape(shape)
            .writer(&mut buf)
            .begin_nd()
            .unwrap();
        w.extend(data.iter().copied()).unwrap();
        w.finish().unwrap();
    }
    buf.into_inner()
}

fn npz_bytes(members: &[(&str, Vec<u8>)], deflate: bool) -> Vec<u8> {
    use std::io::Write;
    let mut z = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let method = if deflate {
        zip::CompressionMethod::Deflated
    } else {
        zip::CompressionMethod::Stored
    };
    let opt = zip::write::SimpleFileOptions::default().compression_method(method);
    for (name, bytes) in members {
        z.start_file(format!("{name}.npy"), opt).unwrap();
        z.write_all(bytes).unwrap();
    }
    z.finish().unwrap().into_inner()
}

/// NumPy files as numpy.save / savez / savez_compressed write them: the same
/// frame as the text table.
#[test]
fn numpy_files_give_the_same_frame_as_text() {
    let rs: Vec<f64> = (0..=60).map(|i| 0.6 + 0.01 * i as f64).collect();
    let zs: Vec<f64> = (0..=60).map(|j| 0.01 * j as f64).collect();
    let mut grid = Vec::new();
    let mut cols = [vec![], vec![], vec![]];
    let mut rows = Vec::new();
    for &r in &rs {
        for &z in &zs {
            grid.push(omega(r, z));
            cols[0].push(r);
            cols[1].push(z);
            cols[2].push(omega(r, z));
            rows.extend([r, z, omega(r, z)]);
        }
    }
    let files = [
        ("a.npy", npy_bytes(&[61 * 61, 3], &rows)),
        (
            "grid.npz",
            npz_bytes(
                &[
                    ("r", npy_bytes(&[61], &rs)),
                    ("z", npy_bytes(&[61], &zs)),
                    ("omega", npy_bytes(&[61, 61], &grid)),
                ],
                true,
            ),
        ),
        (
            "cols.npz",
            npz_bytes(
                &[
                    ("r", npy_bytes(&[61 * 61], &cols[0])),
                    ("z", npy_bytes(&[61 * 61], &cols[1])),
                    ("omega", npy_bytes(&[61 * 61], &cols[2])),
                ],
                false,
            ),
        ),
    ];
    let text = write("numpy", "zone.csv", &table("csv"));
    let want = check(&["--data", text.to_str().unwrap()]);
    for (name, bytes) in files {
        let p = text.with_file_name(name);
        std::fs::write(&p, bytes).unwrap();
        let got = check(&["--data", p.to_str().unwrap()]);
        for (a, b) in got["points"]
            .as_array()
            .unwrap()
            .iter()
            .zip(want["points"].as_array().unwrap())
        {
            for k in ["theta", "kappa1", "kappa3"] {
                let (x, y) = (a[k].as_f64().unwrap(), b[k].as_f64().unwrap());
                assert!(
                    (x - y).abs() <= 1e-9 * y.abs().max(1.0),
                    "{name} {k}: {x} {y}"
                );
            }
        }
    }
    // A .npy without the (n, 3) shape is an error that says what to give.
    let p = text.with_file_name("bad.npy");
    std::fs::write(&p, npy_bytes(&[61, 61], &grid)).unwrap();
    let o = run(&["check", "--data", p.to_str().unwrap(), "--at", "0.9,0.3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("shape (n, 3)"));
}

/// Issue 12: `check --data` on noise-free samples of the demo foliation
/// (spacing 0.01) agrees with `check --omega` of its formula to theta 2e-3
/// and kappa 2 % of max(1, |kappa|), at points of the zone where its width
/// W(z) is resolved (z >= 0.15: W >= 0.055, five grid spacings). Lower down
/// the zone narrows to W(0) = 0.021 and the targets are missed (docs/data.md).
#[test]
fn check_data_on_the_demo_foliation_agrees_with_its_formula() {
    let demo = |r: f64, z: f64| {
        0.5 * libm::erfc((r - (1.0 - z.powf(2.5))) / (0.08 * ((z + 0.02) / 0.6).powf(0.4)))
    };
    let mut s = "r,z,omega\n".to_string();
    for i in 0..=60 {
        for j in 0..=60 {
            let (r, z) = (0.6 + 0.01 * i as f64, 0.01 * j as f64);
            s.push_str(&format!("{r},{z},{}\n", demo(r, z)));
        }
    }
    let f = write("demo", "demo.csv", &s);
    let exact = check(&[
        "--omega",
        "0.5*erfc((r - (1 - z^2.5))/(0.08*((z + 0.02)/0.6)^0.4))",
    ]);
    let d = check(&["--data", f.to_str().unwrap()]);
    assert_frames_agree(&d, &exact, "demo");
}

/// Scattered points (issue 12): `fit` says so and estimates the noise,
/// `check --data` gives error bars that cover the formula's frame, a point
/// in a hole of the data is undefined with the reason (exit 1), and the
/// paths that need a grid refuse with exit 2. The automatic segments by
/// the box's aspect: a coarser basis (10 x 8) leaves the zone, one segment
/// wide, unresolved, a bias no error bar covers (kappa3 5 standard
/// errors off).
#[test]
fn scattered_points_are_fitted_and_their_gaps_masked() {
    let mut rng = shearfree::numerics::rng::SplitMix64(31);
    let mut s = "# scattered\nr,z,omega\n".to_string();
    let mut n = 0;
    while n < 900 {
        let (r, z) = (rng.uniform(0.6, 1.2), rng.uniform(0.0, 0.6));
        if (r - 0.75).hypot(z - 0.3) < 0.1 {
            continue;
        }
        s.push_str(&format!("{r},{z},{}\n", omega(r, z) + 0.005 * rng.normal()));
        n += 1;
    }
    let f = write("scattered", "points.csv", &s);
    let file = f.to_str().unwrap();
    let o = run(&["fit", "--data", file, "--json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = json(&o);
    assert_eq!(v["summary"]["grid"], serde_json::Value::Null);
    assert_eq!(v["summary"]["samples"], 900);
    let noise = v["summary"]["noise"].as_f64().unwrap();
    assert!((noise / 0.005 - 1.0).abs() < 0.15, "noise {noise}");
    let text = String::from_utf8_lossy(&run(&["fit", "--data", file]).stdout).to_string();
    assert!(text.contains("900 scattered points"), "{text}");
    // In the zone: within three standard deviations of the formula's frame.
    let p = "0.95,0.3";
    let o = run(&["check", "--json", "--data", file, "--at", p]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let d = json(&o)["points"][0].clone();
    let e = json(&run(&["check", "--json", "--omega", OMEGA, "--at", p]))["points"][0].clone();
    for k in ["theta", "kappa1", "kappa3"] {
        let (a, b) = (d[k].as_f64().unwrap(), e[k].as_f64().unwrap());
        let sd = d["uncertainty"][k].as_f64().unwrap();
        assert!(
            sd > 0.0 && (a - b).abs() < 3.0 * sd,
            "{k}: {a} vs {b} +/- {sd}"
        );
    }
    // In the hole.
    let o = run(&["check", "--data", file, "--at", "0.75,0.3"]);
    assert_eq!(o.status.code(), Some(1));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("a gap in the data"), "{out}");
    // The grid-only paths.
    for (cmd, needle) in [
        (
            vec!["fit", "--data", file, "--data-model", "erfc"],
            "needs a full grid",
        ),
        (
            vec!["fit", "--data", file, "--criterion", "reml"],
            "REML is implemented for grid data only",
        ),
    ] {
        let o = run(&cmd);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(needle), "`{needle}` not in {err}");
    }
}

/// `residual --csv` alone streams the points into the file; with `--json` the
/// report is held and then written. Both files are the same, error bars of a
/// data foliation and undefined points included.
#[test]
fn the_streamed_residual_csv_is_the_held_one() {
    let f = write("stream", "zone.csv", &table("csv"));
    let data = f.to_str().unwrap();
    let formula_grid = "0:1.2:40,0.05:0.8:30";
    for (source, value, grid) in [
        ("--data", data, "0.62:1.18:40,0.02:0.58:30"),
        ("--omega", OMEGA, formula_grid),
    ] {
        let file = |name: &str| f.with_file_name(name);
        let (held, streamed) = (file("held.csv"), file("streamed.csv"));
        let base = [
            "residual",
            source,
            value,
            "--grid",
            grid,
            "--mu",
            "0.4 - 0.5*r",
        ];
        let mut a = base.to_vec();
        a.extend(["--json", "--csv", held.to_str().unwrap()]);
        let o = run(&a);
        let held_code = o.status.code();
        let mut a = base.to_vec();
        a.extend(["--csv", streamed.to_str().unwrap()]);
        let o = run(&a);
        assert_eq!(o.status.code(), held_code, "{source}");
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains("per-point values of 1200 point(s)"), "{text}");
        let rows = |p: &PathBuf| -> Vec<String> {
            let t = std::fs::read_to_string(p).unwrap();
            t.lines()
                .filter(|l| !l.starts_with("# command"))
                .map(String::from)
                .collect()
        };
        let (h, s) = (rows(&held), rows(&streamed));
        assert_eq!(h.len(), 1 + 1 + 1200, "{source}: header, provenance, rows");
        assert_eq!(h, s, "{source}");
        if source == "--data" {
            assert!(h[0].contains("theta_std"), "{}", h[0]);
        } else {
            assert!(
                h.iter().any(|l| l.contains("undefined")),
                "r = 0 is undefined"
            );
            let notes = String::from_utf8_lossy(&o.stderr);
            assert!(
                notes.contains("mu = tau/P < 0") && notes.contains("P < 0 at"),
                "{notes}"
            );
        }
    }
}

/// Issue 43, one orientation everywhere: `fit` orients the sheets as every
/// other command does. Data of 1 - omega (omega increasing outward) give
/// the frame of omega: theta and the curvatures of the two fits agree at
/// every node to the fits' resolution (noise-free data, whose smoothing GCV
/// chooses anew for each: theta within 1e-3, kappa1 within 5 %; reversed
/// sheets would be pi and a sign off), with a note; `--orientation as-given`
/// keeps grad omega.
#[test]
fn fit_orients_the_sheets_as_the_other_commands() {
    let text = table("csv");
    let mut flipped = String::from("r,z,omega\n");
    for line in text.lines().skip(2) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        flipped.push_str(&format!("{},{},{}\n", v[0], v[1], 1.0 - v[2]));
    }
    let a = write("fit-orient", "a.csv", &text);
    let b = write("fit-orient", "b.csv", &flipped);
    let frames = |path: &PathBuf, extra: &[&str]| {
        let out = path.with_extension("out.csv");
        let mut args = vec!["fit", "--data", path.to_str().unwrap(), "--csv"];
        args.push(out.to_str().unwrap());
        args.extend_from_slice(extra);
        let o = run(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let csv = std::fs::read_to_string(&out).unwrap();
        let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
        let (t, k1) = (col("theta"), col("kappa1"));
        let rows: Vec<(f64, f64)> = lines
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (
                    f[t].parse().unwrap_or(f64::NAN),
                    f[k1].parse().unwrap_or(f64::NAN),
                )
            })
            .collect();
        (rows, String::from_utf8_lossy(&o.stderr).to_string())
    };
    let (ra, na) = frames(&a, &[]);
    let (rb, nb) = frames(&b, &[]);
    assert!(!na.contains("reversed") && nb.contains("reversed"), "{nb}");
    let mut compared = 0;
    for (x, y) in ra.iter().zip(&rb) {
        if x.0.is_finite() && y.0.is_finite() {
            assert!(
                (x.0 - y.0).abs() < 1e-3 && (x.1 - y.1).abs() < 5e-2 * x.1.abs().max(1.0),
                "{x:?} {y:?}"
            );
            compared += 1;
        }
    }
    assert!(compared > 500, "{compared}");
    // As given: theta + pi and kappa1 of the opposite sign.
    let (rg, _) = frames(&b, &["--orientation", "as-given"]);
    let i = ra
        .iter()
        .position(|x| x.0.is_finite() && x.1.abs() > 0.1)
        .unwrap();
    let turned = rg[i].0 - ra[i].0;
    let off = (turned.abs() - std::f64::consts::PI).abs();
    assert!(off < 1e-4, "{:?} {:?}", rg[i], ra[i]);
    assert!(
        (rg[i].1 + ra[i].1).abs() < 1e-2 * ra[i].1.abs(),
        "{:?} {:?}",
        rg[i],
        ra[i]
    );
}
