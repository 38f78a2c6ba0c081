//! `shearfree coarse-grain` on LAMMPS dumps: the fixture cell against an
//! independent binning, the table read back by `measure`, and hostile files
//! (each a clear error naming the file and line, exit 2).

use crate::common::run;
use std::io::Write;
use std::path::{Path, PathBuf};

pub const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/lammps");

/// The fixture dumps, in name order.
pub fn fixtures() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(FIXTURES)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with(".lammpstrj.gz"))
        .collect();
    v.sort();
    v
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("shearfree-particles-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|c| c.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

/// `coarse-grain` of the fixtures (planar) with `extra` flags; asserts success.
fn coarse_grain_fixtures(extra: &[&str]) -> std::process::Output {
    let files: Vec<String> = fixtures().iter().map(|p| p.display().to_string()).collect();
    let mut args: Vec<&str> = vec!["coarse-grain"];
    args.extend(files.iter().map(String::as_str));
    args.extend(["--geometry", "planar"]);
    args.extend(extra);
    let out = run(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The rows of a dump's ATOMS section, parsed independently of the crate.
fn atoms(path: &Path) -> (Vec<String>, Vec<Vec<f64>>, f64) {
    use std::io::Read;
    let mut text = String::new();
    flate2::read::GzDecoder::new(std::fs::File::open(path).unwrap())
        .read_to_string(&mut text)
        .unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let ly: Vec<f64> = lines[6]
        .split_whitespace()
        .map(|w| w.parse().unwrap())
        .collect();
    let cols: Vec<String> = lines[8]
        .split_whitespace()
        .skip(2)
        .map(str::to_string)
        .collect();
    let rows = lines[9..]
        .iter()
        .map(|l| l.split_whitespace().map(|w| w.parse().unwrap()).collect())
        .collect();
    (cols, rows, ly[1] - ly[0])
}

#[test]
fn binning_the_fixture_agrees_with_an_independent_binning() {
    let csv = tmp("bins.csv");
    let files = fixtures();
    assert_eq!(files.len(), 5);
    coarse_grain_fixtures(&[
        "--grid",
        "-7.5:7.5:16,0.5:7.5:8",
        "--kernel",
        "bins",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let (header, rows) = read_csv(&csv);
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    // Independent: each grain's bin of side 1 centred on the nodes,
    // sums over the snapshots, divided by the bin volume and the count.
    let mut mass = vec![0.0; 16 * 8];
    let mut momentum = vec![0.0; 16 * 8];
    let mut sxz = vec![0.0; 16 * 8];
    let (mut px, mut pz, mut mxz) = (vec![0.0; 16 * 8], vec![0.0; 16 * 8], vec![0.0; 16 * 8]);
    let mut volume = 0.0;
    for f in &files {
        let (cols, atoms, ly) = atoms(f);
        let c = |n: &str| cols.iter().position(|h| h == n).unwrap();
        volume = ly;
        for a in atoms {
            let (i, j) = ((a[c("x")] + 8.0).floor(), a[c("z")].floor());
            if (0.0..16.0).contains(&i) && (0.0..8.0).contains(&j) {
                let k = i as usize * 8 + j as usize;
                mass[k] += a[c("mass")];
                momentum[k] += a[c("mass")] * a[c("vy")];
                sxz[k] -= a[c("c_sa[5]")];
                px[k] += a[c("mass")] * a[c("vx")];
                pz[k] += a[c("mass")] * a[c("vz")];
                mxz[k] += a[c("mass")] * a[c("vx")] * a[c("vz")];
            }
        }
    }
    let n = files.len() as f64;
    for (k, row) in rows.iter().enumerate() {
        let rho = mass[k] / (n * volume);
        assert!(
            (row[col("rho")] - rho).abs() <= 1e-12 * rho.max(1.0),
            "rho at row {k}"
        );
        if mass[k] > 0.0 {
            let v = momentum[k] / mass[k];
            assert!((row[col("v_y")] - v).abs() <= 1e-12, "v_y at row {k}");
        }
        // s_xz: the contact part (minus LAMMPS' c_sa[5]) and the kinetic
        // part about the time-averaged velocity.
        let kinetic = if mass[k] > 0.0 {
            mxz[k] - px[k] * pz[k] / mass[k]
        } else {
            0.0
        };
        let s = (sxz[k] + kinetic) / (n * volume);
        let got = row[col("s_xz")];
        assert!(
            (got - s).abs() <= 1e-12 * s.abs().max(1.0),
            "s_xz at row {k}: {got} vs {s}"
        );
    }
    assert!(header.contains(&"v_y_std".to_string()));
}

#[test]
fn the_fields_table_is_read_by_measure() {
    let csv = tmp("lucy.csv");
    let out = coarse_grain_fixtures(&[
        "--grid",
        "-8:8:33,0:8:17",
        "--width",
        "1.5",
        "--json",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let j = crate::common::json(&out);
    assert_eq!(j["snapshots"], 5);
    assert_eq!(j["has_stress"], true);
    let m = run(&[
        "measure",
        "--geometry",
        "planar",
        "--data",
        csv.to_str().unwrap(),
        "--json",
    ]);
    assert_ne!(
        m.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&m.stderr)
    );
    assert_eq!(crate::common::json(&m)["nodes"], 33 * 17);
    // --window keeps the rows inside: x in [-8, 0] is 17 of the 33 columns.
    let data = csv.to_str().unwrap();
    let w = run(&[
        "measure",
        "--geometry",
        "planar",
        "--data",
        data,
        "--window",
        "-8:0,-inf:inf",
        "--bins",
        "3",
        "--json",
    ]);
    assert_ne!(
        w.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&w.stderr)
    );
    assert_eq!(crate::common::json(&w)["nodes"], 17 * 17);
    let none = run(&[
        "fit",
        "--geometry",
        "planar",
        "--data",
        data,
        "--window",
        "20:30,0:1",
    ]);
    assert_eq!(none.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&none.stderr).contains("--window"));
    // theta's errors come from the file's v_y_std, correlated over the
    // kernel's length that coarse-grain declared.
    let f = run(&["fit", "--geometry", "planar", "--data", data, "--json"]);
    assert!(f.status.success());
    let err = String::from_utf8_lossy(&f.stderr);
    assert!(
        err.contains("propagated from the file's per-node errors v_y_std"),
        "{err}"
    );
    let l = crate::common::json(&f)["summary"]["given_noise_correlation_length"]
        .as_f64()
        .unwrap();
    // Lucy: L = sqrt(21 / 55) c.
    assert!(
        (l / (1.5 * (21.0f64 / 55.0).sqrt()) - 1.0).abs() < 1e-6,
        "{l}"
    );
    // A dump given where a table is expected says what to do.
    let d = run(&[
        "fit",
        "--geometry",
        "planar",
        "--data",
        fixtures()[0].to_str().unwrap(),
    ]);
    assert_eq!(d.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&d.stderr).contains("coarse-grain"));
}

const HEADER: &str =
    "ITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp fm\n-2 2\n0 1\n0 4\n";
const COLUMNS: &str = "ITEM: ATOMS id x y z vx vy vz diameter mass\n";
const ROWS: &str = "1 -1 0.5 1 0 0.1 0 1 1\n2 1 0.5 2 0 -0.1 0 1 1\n";

/// Run coarse-grain on `text` (gzipped when `gz`) and return stderr;
/// asserts exit status 2 and that the message names the file.
fn hostile(name: &str, bytes: &[u8]) -> String {
    let path = tmp(name);
    std::fs::write(&path, bytes).unwrap();
    let out = small(path.to_str().unwrap(), &["--width", "1"]);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{name}: {err}");
    assert!(
        err.contains(name),
        "{name}: the error does not name the file: {err}"
    );
    assert!(!err.contains("panicked"), "{name}: {err}");
    err
}

fn gz(text: &str) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(text.as_bytes()).unwrap();
    e.finish().unwrap()
}

#[test]
fn hostile_dumps_are_clear_errors_with_file_and_line() {
    let good = format!("{HEADER}{COLUMNS}{ROWS}");
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("truncated.dump", format!("{HEADER}{COLUMNS}1 -1 0.5 1 0 0.1 0 1 1\n").into_bytes(), ":10|the file ends after 1 of"),
        ("count.dump", format!("{HEADER}{COLUMNS}{ROWS}3 0 0.5 3 0 0 0 1 1\n").into_bytes(), ":12|expected an `ITEM:` line"),
        ("missing.dump", format!("{HEADER}ITEM: ATOMS id x y z vx vy vz diameter\n{ROWS}").into_bytes(), "no column for the mass"),
        ("twice.dump", format!("{HEADER}ITEM: ATOMS id x y z vx vy vz diameter mass x\n{ROWS}").into_bytes(), "appears twice"),
        ("nan.dump", format!("{HEADER}{COLUMNS}1 -1 0.5 nan 0 0.1 0 1 1\n2 1 0.5 2 0 -0.1 0 1 1\n").into_bytes(), ":10|the column `z` is not a finite number"),
        ("inf.dump", format!("{HEADER}{COLUMNS}1 -1 0.5 1 0 inf 0 1 1\n2 1 0.5 2 0 -0.1 0 1 1\n").into_bytes(), "the column `vy` is not a finite"),
        ("zerobox.dump", format!("ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp fm\n-2 2\n1 1\n0 4\n{COLUMNS}{ROWS}").into_bytes(), ":7|the box has zero or negative size along y"),
        ("columns.dump", format!("{good}{}", good.replace(COLUMNS, "ITEM: ATOMS id x y z vx vy vz radius mass\n")).into_bytes(), "differ from the first snapshot's"),
        ("short_row.dump", format!("{HEADER}{COLUMNS}1 -1 0.5 1 0 0.1 0 1\n2 1 0.5 2 0 -0.1 0 1 1\n").into_bytes(), "8 fields where the ATOMS line has 9 columns"),
        ("table.dump", b"x,z,omega\n1,2,3\n".to_vec(), ":1|expected an `ITEM:` line"),
        ("empty.dump", Vec::new(), "holds no snapshot"),
    ];
    for (name, bytes, expect) in cases {
        let err = hostile(name, &bytes);
        let (line, message) = expect.split_once('|').unwrap_or(("", expect));
        assert!(
            err.contains(message),
            "{name}: expected `{message}` in: {err}"
        );
        assert!(
            err.contains(&format!("{name}{line}")),
            "{name}: expected line `{line}` in: {err}"
        );
    }
    // A gzip stream cut short.
    let full = gz(&good.repeat(3));
    let err = hostile("cut.dump.gz", &full[..full.len() / 2]);
    assert!(
        err.contains("cannot be read past this line") || err.contains("ends"),
        "{err}"
    );
}

/// Run `coarse-grain DUMP --geometry planar --grid -2:2:5,0:4:5` with `extra`.
fn small(dump: &str, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "coarse-grain",
        dump,
        "--geometry",
        "planar",
        "--grid",
        "-2:2:5,0:4:5",
    ];
    args.extend(extra);
    run(&args)
}

#[test]
fn the_width_is_required_for_a_smooth_kernel() {
    let path = tmp("w.dump");
    std::fs::write(&path, format!("{HEADER}{COLUMNS}{ROWS}")).unwrap();
    let p = path.to_str().unwrap();
    let out = small(p, &[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--width"));
    let out = small(p, &["--width", "-1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--width"));
    // One snapshot: fields without _std columns, and a note that says so.
    let csv = tmp("one.csv");
    let out = small(p, &["--width", "1", "--csv", csv.to_str().unwrap()]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no time-block errors"));
    let (header, _) = read_csv(&csv);
    assert!(!header.iter().any(|h| h.ends_with("_std")));
}

#[test]
fn mangled_dumps_never_panic_and_errors_name_a_line() {
    // Every cut of a two-snapshot dump, and single-byte substitutions:
    // the reader returns snapshots or an error with file:line, never panics.
    let good = format!("{HEADER}{COLUMNS}{ROWS}{HEADER}{COLUMNS}{ROWS}");
    let map = shearfree::particles::ColumnMap::default();
    let read_all = |text: &[u8]| -> Result<usize, String> {
        let mut r = shearfree::particles::DumpReader::new(text, "m.dump", map.clone());
        let mut n = 0;
        while r.next_snapshot().map_err(|e| e.to_string())?.is_some() {
            n += 1;
        }
        Ok(n)
    };
    let bytes = good.as_bytes();
    for cut in 0..bytes.len() {
        if let Err(e) = read_all(&bytes[..cut]) {
            assert!(e.contains("m.dump:"), "cut {cut}: {e}");
        }
    }
    let mut rng = crate::common::Rng(99);
    for _ in 0..2000 {
        let mut b = bytes.to_vec();
        let at = (rng.unit() * b.len() as f64) as usize % b.len();
        b[at] = b"0123456789 .-eE\nITEMnax"[(rng.unit() * 23.0) as usize % 23];
        if let Err(e) = read_all(&b) {
            assert!(e.contains("m.dump:"), "byte {at}: {e}");
        }
    }
}

#[test]
fn a_fix_ave_chunk_file_is_averaged_over_its_blocks() {
    use shearfree::model::geometry::Geometry;
    use shearfree::model::table::read_data_file;
    let path = Path::new(FIXTURES).join("ave_chunk.txt");
    let t = read_data_file(&path, Geometry::Planar).unwrap();
    let col = |n: &str| t.names.iter().position(|c| c == n).unwrap();
    // Independently: the Ncount-weighted mean of vy over the three blocks.
    let text = std::fs::read_to_string(&path).unwrap();
    let blocks: Vec<Vec<Vec<f64>>> = text
        .lines()
        .skip(3)
        .collect::<Vec<_>>()
        .chunks(129)
        .map(|b| {
            b[1..]
                .iter()
                .map(|l| l.split_whitespace().map(|w| w.parse().unwrap()).collect())
                .collect()
        })
        .collect();
    assert_eq!(blocks.len(), 3);
    for (c, (_, row)) in t.rows.iter().enumerate() {
        let (mut s, mut w) = (0.0, 0.0);
        for b in &blocks {
            s += b[c][3] * b[c][6];
            w += b[c][3];
        }
        let vy = row[col("v_y")];
        if w > 0.0 {
            assert!((vy - s / w).abs() <= 1e-12, "chunk {c}: {vy} vs {}", s / w);
        } else {
            assert!(vy.is_nan());
        }
        let rho: f64 = blocks.iter().map(|b| b[c][4]).sum::<f64>() / 3.0;
        assert!((row[col("rho")] - rho).abs() <= 1e-12);
        assert_eq!(row[col("x")], blocks[0][c][1]);
    }
    assert!(t.names.contains(&"v_y_std".to_string()));
    // fit reads it (the flow v_y is the level function).
    let out = run(&[
        "fit",
        "--geometry",
        "planar",
        "--data",
        path.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("v_y"));
    // Cut short, a block's rows missing: an error with file and line.
    let cut: String = text.lines().take(200).collect::<Vec<_>>().join("\n");
    let bad = tmp("cut_chunk.txt");
    std::fs::write(&bad, cut).unwrap();
    let out = run(&[
        "fit",
        "--geometry",
        "planar",
        "--data",
        bad.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("cut_chunk.txt:133") && err.contains("cut short"),
        "{err}"
    );
}

#[test]
fn files_are_taken_in_time_order_and_a_repeated_snapshot_is_an_error() {
    let files: Vec<String> = fixtures().iter().map(|p| p.display().to_string()).collect();
    let grid = [
        "--geometry",
        "planar",
        "--grid",
        "-8:8:17,0:8:9",
        "--width",
        "1.5",
        "--csv",
    ];
    let csv = |name: &str, order: &[String]| {
        let path = tmp(name);
        let mut args: Vec<&str> = vec!["coarse-grain"];
        args.extend(order.iter().map(String::as_str));
        args.extend(grid);
        args.push(path.to_str().unwrap());
        let out = run(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::read_to_string(&path)
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with("# command"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    let reversed: Vec<String> = files.iter().rev().cloned().collect();
    assert_eq!(csv("forward.csv", &files), csv("reversed.csv", &reversed));
    let twice = [files[0].clone(), files[1].clone(), files[0].clone()];
    let mut args: Vec<&str> = vec!["coarse-grain"];
    args.extend(twice.iter().map(String::as_str));
    args.extend(&grid[..6]);
    let out = run(&args);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("comes after timestep"));
}

#[test]
fn an_axisymmetric_dump_gives_omega_and_the_long_stress_names_measure_reads() {
    // Grains on rings about the axis (x0, y0) = (1, -2), omega = 0.05 + 0.02 z,
    // each with a hydrostatic-like stress (-LAMMPS sign) and a small s_rz.
    let (x0, y0) = (1.0, -2.0);
    let mut rng = crate::common::Rng(5);
    let mut text = String::new();
    for t in 0..3 {
        let n = 3000;
        text += &format!(
            "ITEM: TIMESTEP\n{t}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff ff fm\n-12 14\n-15 11\n0 6\n\
ITEM: ATOMS id x y z vx vy vz radius mass c_p[1] c_p[2] c_p[3] c_p[4] c_p[5] c_p[6]\n"
        );
        for i in 0..n {
            let r = (4.0 + 96.0 * rng.unit()).sqrt();
            let phi = 2.0 * std::f64::consts::PI * rng.unit();
            let z = 6.0 * rng.unit();
            let w = 0.05 + 0.02 * z + 0.01 * r;
            let (c, s) = (phi.cos(), phi.sin());
            let p = 6.0 - z;
            // sigma = p I + 0.1 p (e_r e_z + e_z e_r), as LAMMPS' -sigma V with V = 1.
            let (xz, yz) = (0.1 * p * c, 0.1 * p * s);
            text += &format!(
                "{i} {} {} {z} {} {} 0 0.5 1 {} {} {} 0 {} {}\n",
                x0 + r * c,
                y0 + r * s,
                -w * r * s,
                w * r * c,
                -p,
                -p,
                -p,
                -xz,
                -yz
            );
        }
    }
    let dump = tmp("ring.dump");
    std::fs::write(&dump, text).unwrap();
    let csv = tmp("ring.csv");
    let out = run(&[
        "coarse-grain",
        dump.to_str().unwrap(),
        "--geometry",
        "axisymmetric",
        "--axis",
        "1,-2",
        "--grid",
        "3:9:13,1:5:9",
        "--width",
        "1.5",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (header, rows) = read_csv(&csv);
    for name in [
        "r",
        "omega",
        "v_phi",
        "s_rr",
        "s_phiphi",
        "s_rphi",
        "s_rz",
        "s_phiz",
        "omega_std",
    ] {
        assert!(header.iter().any(|h| h == name), "no {name} in {header:?}");
    }
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    for row in &rows {
        let (r, z) = (row[col("r")], row[col("z")]);
        // The kernel-smoothed truth (Lucy c = 1.5: <dr^2> = 5 c^2 / 56), within
        // 4 time-block errors.
        let want = 0.05 + 0.02 * z + 0.01 * (r * r + 5.0 * 1.5 * 1.5 / 56.0) / r;
        let (got, std) = (row[col("omega")], row[col("omega_std")]);
        assert!(
            (got - want).abs() < 4.0 * std,
            "omega at ({r}, {z}): {got} vs {want} +- {std}"
        );
        // The stress over the solid fraction's volume: s_rz / s_rr = 0.1 exactly.
        assert!((row[col("s_rz")] / row[col("s_rr")] - 0.1).abs() < 1e-12);
        assert!(row[col("s_rphi")].abs() < 1e-12 * row[col("s_rr")]);
    }
    // measure finds s_phiphi, s_rphi, s_phiz under its short names.
    let m = run(&[
        "measure",
        "--data",
        csv.to_str().unwrap(),
        "--bins",
        "2",
        "--json",
    ]);
    let err = String::from_utf8_lossy(&m.stderr);
    assert!(!err.contains("no column"), "{err}");
}
