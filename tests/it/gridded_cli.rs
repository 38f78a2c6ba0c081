//! `--netcdf`, `--vtk` and `--length-unit` on `check`, `residual` and
//! `coarse-grain`: each file read back (netCDF by the `netcdf3` reader, VTK
//! by `vtkio`'s legacy parser) against the same run's CSV, the units in the
//! metadata, and the same physics in millimetres and in metres.

use crate::common::run;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("shearfree-gridded-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn ok(args: &[&str]) -> std::process::Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A CSV's numeric columns by name (empty or text cells as NaN).
fn csv_columns(path: &Path) -> HashMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let mut cols: HashMap<String, Vec<f64>> = header.iter().map(|h| (h.clone(), vec![])).collect();
    for l in lines {
        for (h, c) in header.iter().zip(l.split(',')) {
            cols.get_mut(h).unwrap().push(c.parse().unwrap_or(f64::NAN));
        }
    }
    cols
}

/// Every variable of a netCDF file, its text attributes and the globals.
struct Nc {
    vars: HashMap<String, Vec<f64>>,
    status: Option<Vec<i8>>,
    ds: netcdf3::DataSet,
}

fn read_nc(path: &Path) -> Nc {
    let mut r = netcdf3::FileReader::open(path).unwrap();
    let names = r.data_set().get_var_names();
    let mut vars = HashMap::new();
    let mut status = None;
    for n in names {
        if n == "status" {
            status = Some(r.read_var_i8(&n).unwrap());
        } else {
            vars.insert(n.clone(), r.read_var_f64(&n).unwrap());
        }
    }
    let (ds, version) = r.close();
    assert_eq!(version, netcdf3::Version::Classic);
    Nc { vars, status, ds }
}

impl Nc {
    fn attr(&self, var: &str, name: &str) -> String {
        self.ds
            .get_var_attr_as_string(var, name)
            .unwrap_or_else(|| panic!("{var}:{name} missing"))
    }
    fn global(&self, name: &str) -> String {
        self.ds.get_global_attr_as_string(name).unwrap()
    }
}

/// The point arrays of a legacy VTK rectilinear grid: dims, coordinates and
/// arrays by name (as f64, with their component count).
/// The arrays of a VTK file: name to (components, values).
type Arrays = HashMap<String, (u32, Vec<f64>)>;

fn read_vtk(path: &Path) -> ([u32; 3], [Vec<f64>; 3], Arrays) {
    use vtkio::model::{Attribute, DataSet, Extent, Piece};
    let bytes = std::fs::read(path).unwrap();
    let vtk = vtkio::Vtk::parse_legacy_be(&bytes[..]).unwrap();
    let DataSet::RectilinearGrid { pieces, .. } = vtk.data else {
        panic!("not a rectilinear grid")
    };
    let Piece::Inline(p) = &pieces[0] else {
        panic!("not inline")
    };
    let Extent::Dims(dims) = p.extent.clone() else {
        panic!("no dims")
    };
    let c = &p.coords;
    let coords = [&c.x, &c.y, &c.z].map(|b| b.cast_into::<f64>().unwrap());
    let mut arrays = HashMap::new();
    for a in &p.data.point {
        match a {
            Attribute::DataArray(d) => {
                arrays.insert(d.name.clone(), (3, d.data.cast_into::<f64>().unwrap()));
            }
            Attribute::Field { data_array, .. } => {
                for f in data_array {
                    arrays.insert(f.name.clone(), (f.elem, f.data.cast_into::<f64>().unwrap()));
                }
            }
        }
    }
    (dims, coords, arrays)
}

fn same(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x == y || (x.is_nan() && y.is_nan()))
}

const OMEGA_M: &str = "0.5*erfc((r - 1 + z^2.5)/0.08)";

#[test]
fn residual_netcdf_and_vtk_hold_the_csv_values_with_units_and_status() {
    let (csv, nc, vtk) = (tmp("res.csv"), tmp("res.nc"), tmp("res.vtk"));
    let (csv_s, nc_s, vtk_s) = (
        csv.to_str().unwrap(),
        nc.to_str().unwrap(),
        vtk.to_str().unwrap(),
    );
    // r reaches 0 at the first node: the axis is undefined there, and the
    // run says so by its exit status 1.
    let out = run(&[
        "residual",
        "--omega",
        OMEGA_M,
        "--grid",
        "0:1.1:12,0.05:0.55:6",
        "--csv",
        csv_s,
        "--netcdf",
        nc_s,
        "--vtk",
        vtk_s,
        "--length-unit",
        "mm",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let table = csv_columns(&csv);
    let f = read_nc(&nc);
    assert_eq!(f.ds.dim_size("r"), Some(12));
    assert_eq!(f.ds.dim_size("z"), Some(6));
    assert_eq!(f.vars["r"].len(), 12);
    assert!((f.vars["z"][5] - 0.55).abs() < 1e-15);
    // (r, z) with z fastest, as the CSV's rows.
    for (nc_name, csv_name) in [("theta", "theta"), ("kappa1", "kappa1"), ("R2", "R2")] {
        assert!(same(&f.vars[nc_name], &table[csv_name]), "{nc_name}");
    }
    let status = f.status.as_ref().unwrap();
    assert_eq!(status.len(), 72);
    let codes: Vec<i8> = table["status_code"].iter().map(|&c| c as i8).collect();
    assert_eq!(status, &codes);
    assert!(
        status[..6].iter().all(|&c| c == 1),
        "the axis nodes are on_axis"
    );
    assert!(f.vars["theta"][0].is_nan() && status[6] == 0);
    assert_eq!(
        f.attr("status", "flag_meanings").split(' ').nth(1),
        Some("on_axis")
    );
    assert_eq!(f.ds.get_var_attr_i8("status", "flag_values").unwrap()[1], 1);
    assert_eq!(f.attr("kappa1", "units"), "mm-1");
    assert_eq!(f.attr("P", "units"), "rho_g mm");
    assert_eq!(f.attr("R2", "units"), "rho_g");
    assert_eq!(f.attr("theta", "units"), "rad");
    assert_eq!(f.attr("r", "units"), "mm");
    assert_eq!(f.attr("z", "axis"), "Z");
    assert_eq!(f.global("Conventions"), "CF-1.8");
    assert_eq!(f.global("length_unit"), "mm");
    for name in f.ds.get_var_names() {
        assert!(!f.attr(&name, "long_name").is_empty(), "{name}");
        assert!(!f.attr(&name, "units").is_empty(), "{name}");
    }
    assert!(
        f.global("history").contains("--netcdf"),
        "{}",
        f.global("history")
    );
    assert!(f.global("source").starts_with("shearfree "));

    let (dims, coords, arrays) = read_vtk(&vtk);
    assert_eq!(dims, [12, 1, 6]);
    assert!(same(&coords[0], &f.vars["r"]) && same(&coords[2], &f.vars["z"]));
    assert_eq!(coords[1], vec![0.0]);
    // VTK's order: x (r) fastest.
    let transpose = |v: &[f64]| -> Vec<f64> {
        (0..6)
            .flat_map(|j| (0..12).map(move |i| v[i * 6 + j]))
            .collect()
    };
    for name in ["theta", "kappa3", "norm", "tau"] {
        assert!(same(&arrays[name].1, &transpose(&f.vars[name])), "{name}");
    }
    let theta = transpose(&f.vars["theta"]);
    let (n1, e1) = &arrays["e1"];
    let (n3, e3) = &arrays["e3"];
    assert_eq!((*n1, *n3), (3, 3));
    for (k, t) in theta.iter().enumerate() {
        let want = if t.is_finite() {
            [t.sin(), 0.0, t.cos(), -t.cos(), 0.0, t.sin()]
        } else {
            [0.0; 6]
        };
        let got = [
            e1[3 * k],
            e1[3 * k + 1],
            e1[3 * k + 2],
            e3[3 * k],
            e3[3 * k + 1],
            e3[3 * k + 2],
        ];
        assert_eq!(got, want, "node {k}");
    }
}

#[test]
fn millimetres_and_metres_give_the_same_physics_with_their_labels() {
    let (m, mm, mm_svg) = (tmp("m.nc"), tmp("mm.nc"), tmp("mm.svg"));
    let omega_mm = "0.5*erfc((r/1000 - 1 + (z/1000)^2.5)/0.08)";
    ok(&[
        "residual",
        "--omega",
        OMEGA_M,
        "--grid",
        "0.85:1.05:5,0.1:0.5:5",
        "--height",
        "0.6",
        "--netcdf",
        m.to_str().unwrap(),
        "--length-unit",
        "m",
    ]);
    ok(&[
        "residual",
        "--omega",
        omega_mm,
        "--grid",
        "850:1050:5,100:500:5",
        "--height",
        "600",
        "--netcdf",
        mm.to_str().unwrap(),
        "--length-unit",
        "mm",
        "--svg",
        mm_svg.to_str().unwrap(),
    ]);
    let (a, b) = (read_nc(&m), read_nc(&mm));
    let close = |x: &[f64], y: &[f64], scale: f64| {
        x.iter()
            .zip(y)
            .all(|(p, q)| (p * scale - q).abs() <= 1e-9 * (1.0 + q.abs()))
    };
    assert!(close(&a.vars["theta"], &b.vars["theta"], 1.0));
    assert!(
        close(&a.vars["kappa1"], &b.vars["kappa1"], 1e-3),
        "kappa in 1/length"
    );
    assert!(
        close(&a.vars["P"], &b.vars["P"], 1e3),
        "stress in rho g times length"
    );
    assert!(close(&a.vars["R2"], &b.vars["R2"], 1.0), "R in rho g");
    assert!(
        a.vars["R2"].iter().any(|r| r.abs() > 1e-2),
        "a residual to compare"
    );
    assert_eq!(
        (a.attr("kappa1", "units"), b.attr("kappa1", "units")),
        ("m-1".into(), "mm-1".into())
    );
    assert_eq!(b.attr("z", "units"), "mm");
    let svg = std::fs::read_to_string(&mm_svg).unwrap();
    assert!(
        svg.contains("r [mm]") && svg.contains("z [mm]"),
        "axis labels with the unit"
    );
}

#[test]
fn check_netcdf_holds_the_three_divergences() {
    let nc = tmp("check.nc");
    ok(&[
        "check",
        "--omega",
        OMEGA_M,
        "--grid",
        "0.8:1.1:4,0.1:0.5:3",
        "--netcdf",
        nc.to_str().unwrap(),
    ]);
    let f = read_nc(&nc);
    for k in 1..=3 {
        let (a, b) = (
            &f.vars[&format!("div_eq18_{k}")],
            &f.vars[&format!("div_cartesian_{k}")],
        );
        assert!(a
            .iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 1e-9 * (1.0 + y.abs())));
    }
    assert!(f.vars["div_eq18_1"].iter().any(|v| v.abs() > 1e-3));
    // No unit named: the symbol L, explained in the globals.
    assert_eq!(f.attr("kappa1", "units"), "L-1");
    assert!(f
        .global("length_unit")
        .starts_with("L: the data's length unit"));
}

#[test]
fn coarse_grain_netcdf_and_vtk_hold_the_csv_fields() {
    let files: Vec<String> = crate::particles_cli::fixtures()
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let (csv, nc, vtk) = (tmp("cg.csv"), tmp("cg.nc"), tmp("cg.vtk"));
    let mut args = vec!["coarse-grain"];
    args.extend(files.iter().map(String::as_str));
    args.extend([
        "--geometry",
        "planar",
        "--grid",
        "-8:8:9,0:8:5",
        "--width",
        "1.5",
        "--length-unit",
        "d",
        "--csv",
        csv.to_str().unwrap(),
        "--netcdf",
        nc.to_str().unwrap(),
        "--vtk",
        vtk.to_str().unwrap(),
    ]);
    ok(&args);
    let table = csv_columns(&csv);
    let f = read_nc(&nc);
    let close = |a: &[f64], b: &[f64]| {
        a.len() == b.len()
            && a.iter().zip(b).all(|(x, y)| {
                (x - y).abs() <= 1e-12 * x.abs().max(y.abs()) || (x.is_nan() && y.is_nan())
            })
    };
    for name in ["phi", "v_y", "s_xz", "s_xz_std", "inertial_number"] {
        assert!(close(&f.vars[name], &table[name]), "{name}");
    }
    assert!(f.vars["s_xz"].iter().any(|v| v.abs() > 0.0));
    assert_eq!(f.attr("s_xz", "ancillary_variables"), "s_xz_std");
    assert_eq!(f.attr("rho", "units"), "M d-3");
    assert_eq!(f.attr("v_y", "units"), "d T-1");
    assert_eq!(f.global("kernel"), "lucy");
    assert_eq!(f.global("snapshots"), "5");
    let (dims, _, arrays) = read_vtk(&vtk);
    assert_eq!(dims, [9, 1, 5]);
    assert_eq!(arrays["phi"].1.len(), 45);
    assert!(!arrays.contains_key("e1"), "no theta, no frame vectors");
}

#[test]
fn gridded_files_need_a_grid_and_a_unit_symbol() {
    let nc = tmp("bad.nc");
    let out = run(&[
        "residual",
        "--omega",
        OMEGA_M,
        "--at",
        "0.9,0.2",
        "--netcdf",
        nc.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--grid"));
    assert!(!nc.exists());
    let out = run(&[
        "check",
        "--omega",
        OMEGA_M,
        "--grid",
        "0.8:1:3,0.1:0.3:3",
        "--at",
        "0.9,0.2",
        "--vtk",
        tmp("bad.vtk").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = run(&[
        "residual",
        "--omega",
        OMEGA_M,
        "--grid",
        "0.8:1:3,0.1:0.3:3",
        "--netcdf",
        nc.to_str().unwrap(),
        "--length-unit",
        "m m",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unit symbol"));
}

/// The `width` and `height` of an SVG's root element.
fn svg_size(svg: &str) -> [f64; 2] {
    let attr = |name: &str| -> f64 {
        let at = svg.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
        svg[at..].split('"').next().unwrap().parse().unwrap()
    };
    [attr("width"), attr("height")]
}

#[test]
fn png_figures_decode_at_twice_the_svg_size_with_ink_in_them() {
    let (svg, png) = (tmp("map.svg"), tmp("map.png"));
    ok(&[
        "residual",
        "--omega",
        OMEGA_M,
        "--grid",
        "0.8:1.1:16,0.05:0.55:11",
        "--svg",
        svg.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    let [w, h] = svg_size(&std::fs::read_to_string(&svg).unwrap());
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(
        [info.width, info.height],
        [(2.0 * w) as u32, (2.0 * h) as u32]
    );
    let px = &buf[..info.buffer_size()];
    let channels = info.color_type.samples();
    let dark = px
        .chunks(channels)
        .filter(|p| p[..3].iter().all(|&c| c < 60))
        .count();
    let white = px
        .chunks(channels)
        .filter(|p| p[..3].iter().all(|&c| c > 250))
        .count();
    let n = px.len() / channels;
    // A map over most of it, black text, axes and sheets, a white margin.
    assert!(white > n / 50 && white < n / 2, "{white} white of {n}");
    assert!(dark > n / 1000, "{dark} dark pixels of {n}");
    // A second kind of figure, as PNG alone.
    let fig = tmp("small_theta.png");
    ok(&["small-theta", "--q", "1.5", "--png", fig.to_str().unwrap()]);
    assert!(std::fs::metadata(&fig).unwrap().len() > 10_000);
}

#[test]
fn fit_netcdf_puts_the_csv_rows_on_the_data_grid() {
    // omega of the demo zone on a 21 x 17 grid, with a little deterministic noise.
    let data = tmp("omega_grid.csv");
    let mut text = String::from("r,z,omega\n");
    let mut rng = crate::common::Rng(7);
    for i in 0..21 {
        for j in 0..17 {
            let (r, z) = (0.7 + 0.03 * i as f64, 0.02 + 0.03 * j as f64);
            let w = 0.08 * ((z + 0.02) / 0.6f64).powf(0.4);
            let omega = 0.5 * libm::erfc((r - 1.0 + z.powf(2.5)) / w) + 0.003 * rng.normal();
            text += &format!("{r},{z},{omega}\n");
        }
    }
    std::fs::write(&data, text).unwrap();
    let data = data.to_str().unwrap();
    let (csv, nc) = (tmp("fit.csv"), tmp("fit.nc"));
    ok(&[
        "fit",
        "--data",
        data,
        "--csv",
        csv.to_str().unwrap(),
        "--netcdf",
        nc.to_str().unwrap(),
    ]);
    let table = csv_columns(&csv);
    let f = read_nc(&nc);
    let (r, z) = (&f.vars["r"], &f.vars["z"]);
    let nz = z.len();
    assert_eq!(r.len() * nz, table["r"].len(), "every node a sample");
    let status = f.status.as_ref().unwrap();
    for (k, (rk, zk)) in table["r"].iter().zip(&table["z"]).enumerate() {
        let i = r.iter().position(|v| v == rk).unwrap();
        let j = z.iter().position(|v| v == zk).unwrap();
        let at = i * nz + j;
        for name in [
            "data",
            "fitted",
            "theta",
            "theta_std",
            "kappa1_std",
            "kappa3",
        ] {
            let (a, b) = (f.vars[name][at], table[name][k]);
            assert!(
                a == b || (a.is_nan() && b.is_nan()),
                "{name} at row {k}: {a} {b}"
            );
        }
        assert_eq!(f64::from(status[at]), table["status_code"][k]);
    }
    assert!(status.contains(&0) && status.iter().any(|&c| c != 0));
    assert_eq!(f.attr("theta", "ancillary_variables"), "theta_std");
    let scattered = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/data/scattered_omega.csv"
    );
    let out = run(&[
        "fit",
        "--data",
        scattered,
        "--netcdf",
        tmp("s.nc").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("residual --data"));
}

#[test]
fn measure_netcdf_and_vtk_hold_the_csv_values() {
    let data = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/data/synthetic_dem.csv"
    );
    let (csv, nc, vtk) = (tmp("m.csv"), tmp("m.nc"), tmp("m.vtk"));
    ok(&[
        "measure",
        "--data",
        data,
        "--length-unit",
        "d",
        "--csv",
        csv.to_str().unwrap(),
        "--netcdf",
        nc.to_str().unwrap(),
        "--vtk",
        vtk.to_str().unwrap(),
    ]);
    let table = csv_columns(&csv);
    let f = read_nc(&nc);
    for name in [
        "theta",
        "theta_std",
        "mu",
        "mu_std",
        "nu",
        "s13_over_p",
        "balance_r",
    ] {
        assert!(same(&f.vars[name], &table[name]), "{name}");
    }
    assert!(f.vars["mu"].iter().filter(|v| v.is_finite()).count() > 100);
    assert_eq!(f.attr("mu", "ancillary_variables"), "mu_std");
    assert_eq!(f.attr("balance_r", "units"), "S d-1");
    assert_eq!(f.attr("r", "units"), "d");
    let codes: Vec<f64> = f.status.unwrap().iter().map(|c| f64::from(*c)).collect();
    assert!(same(&codes, &table["status_code"]));
    let (dims, _, arrays) = read_vtk(&vtk);
    assert_eq!(dims[0] as usize * dims[2] as usize, table["theta"].len());
    // VTK's order: x (r) fastest.
    let (nr, nz) = (dims[0] as usize, dims[2] as usize);
    let transposed: Vec<f64> = (0..nz)
        .flat_map(|j| (0..nr).map(move |i| (i, j)))
        .map(|(i, j)| table["mu"][i * nz + j])
        .collect();
    assert!(same(&arrays["mu"].1, &transposed));
    assert_eq!(arrays["e1"].0, 3);
}

/// The fit figure: the fitted field with its labelled sheets, the
/// standardised residual beside it, the length unit on both panels' axes,
/// and the legend below the data (past the axis labels).
#[test]
fn the_fit_figure_labels_its_sheets_and_keeps_the_legend_off_the_data() {
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/data/demo_omega.csv");
    let svg = tmp("fit.svg");
    ok(&[
        "fit",
        "--data",
        data,
        "--svg",
        svg.to_str().unwrap(),
        "--length-unit",
        "mm",
    ]);
    let text = std::fs::read_to_string(&svg).unwrap();
    let texts: Vec<&str> = text
        .split("<text")
        .skip(1)
        .filter_map(|t| {
            t.split_once('>')
                .and_then(|(_, r)| r.split_once('<'))
                .map(|(v, _)| v.trim())
        })
        .collect();
    assert_eq!(texts.iter().filter(|t| **t == "r [mm]").count(), 2);
    assert!(texts.iter().any(|t| t.starts_with("standardised residual")));
    // The legend's texts sit below every axis label of the panels.
    let y_of = |needle: &str| -> f64 {
        let at = text.find(needle).unwrap();
        let tag = &text[text[..at].rfind("<text").unwrap()..at];
        let y = tag.split("y=\"").nth(1).unwrap();
        y[..y.find('"').unwrap()].parse().unwrap()
    };
    assert!(y_of("cells frame masked") > y_of("r [mm]"));
    assert!(y_of("labelled by level") > y_of("r [mm]"));
}

/// The sheets of the fit figure lie on their levels: round levels 0.1 to
/// 0.9 of omega = erfc(...)/2, each traced sheet within 1e-3 of its level
/// at every point, labelled without rounding noise.
#[test]
fn sheets_at_levels_lie_on_their_round_levels() {
    use shearfree::expr::Expr;
    use shearfree::model::foliation::LevelSet;
    use shearfree::model::geometry::Geometry;
    use shearfree::render::plot::Sheet;
    use shearfree::studies::trace::sheets_at_levels;
    let omega = Expr::parse(OMEGA_M, &["r", "z"], &Default::default()).unwrap();
    let grid = shearfree::model::points::parse_grid("0.6:1.3:36,0.05:0.55:26").unwrap();
    let nodes = grid.points();
    let values = nodes.iter().map(|p| omega.eval(&[p[0], p[1]]));
    let fol = LevelSet(omega.clone());
    let sheets = sheets_at_levels(Geometry::Axisymmetric, &fol, &grid, values, |r, z| {
        omega.eval(&[r, z])
    });
    let levels: Vec<f64> = sheets.iter().map(|s| s.0).collect();
    assert_eq!(levels.len(), 9, "{levels:?}");
    for (k, (level, points)) in sheets.iter().enumerate() {
        assert!((level - 0.1 * (k + 1) as f64).abs() < 1e-12, "{levels:?}");
        assert!(points.len() > 50);
        let off = points
            .iter()
            .map(|p| (omega.eval(&[p[0], p[1]]) - level).abs())
            .fold(0.0, f64::max);
        assert!(off < 1e-3, "level {level}: off by {off}");
        let label = Sheet::at_level(*level, points.clone()).label.unwrap();
        assert_eq!(label, format!("{:.1}", level));
    }
}

/// balance --netcdf: the residual at the fitted parameters on the grid, the
/// same values as its CSV; refused with --compare (which fits several).
#[test]
fn balance_netcdf_holds_the_residual_at_the_fitted_parameters() {
    let (csv, nc) = (tmp("b.csv"), tmp("b.nc"));
    let base = [
        "balance",
        "--geometry",
        "planar",
        "--theta",
        "-x/(2.5*(1 - z)*ln(1 - z))",
        "--mu",
        "0.4*(1 - q*theta^2/2)",
        "--height",
        "1",
        "--free",
        "q=0",
        "--grid",
        "-0.01:0.01:9,0.2:0.62:7",
        "--netcdf",
        nc.to_str().unwrap(),
    ];
    let mut args = base.to_vec();
    args.extend(["--csv", csv.to_str().unwrap()]);
    ok(&args);
    let table = csv_columns(&csv);
    let f = read_nc(&nc);
    for name in ["theta", "R1", "R2", "R3", "norm", "dR2_dq"] {
        assert!(same(&f.vars[name], &table[name]), "{name}");
    }
    assert!(f.vars["dR2_dq"].iter().any(|v| v.abs() > 1e-6));
    assert_eq!(f.attr("R2", "units"), "rho_g");
    let mut args = base.to_vec();
    args.extend(["--compare", "--law", "c:m", "--free", "m=0.4"]);
    let out = run(&args);
    assert_eq!(out.status.code(), Some(2));
}
