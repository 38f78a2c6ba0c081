//! MercuryDPM's MercuryCG statistics files (`.stat`, the `StatisticsVector`
//! text format that its `loadstatistics.m` reads), as the columns of a
//! `model::table::Table` (which dispatches `.stat` files here) with the
//! scene's column names, so that `measure` (and `--data`) read them like
//! any other table.
//!
//! Layout, as MercuryDPM documents it for `loadstatistics`:
//!
//! 1. line 1: the names of the variables, whitespace-separated
//!    (`Nu Density MomentumX MomentumY MomentumZ MomentumFluxXX ...`);
//! 2. line 2: the coarse-graining parameters (`w 0.05 ...`), not used here;
//! 3. line 3: the time interval averaged over, `t_min t_max`;
//! 4. then one row per coarse-graining point: the coordinates `x y z`
//!    followed by one value per variable of line 1.
//!
//! A further time interval (a row of two numbers) starts another data set;
//! only files with one set are read (average the sets first).
//!
//! Fields read: `Density`, `MomentumX/Y/Z`, `MomentumFlux*` (six
//! components), `NormalStress*` and `TangentialStress*` (six or nine
//! components). The total stress is the contact stress plus the kinetic
//! stress, sigma = NormalStress + TangentialStress + (MomentumFlux -
//! Momentum Momentum / Density), as MercuryDPM's `loadstatistics.m` forms
//! `Stress*`; it is compression-positive (pressure = tr(sigma)/3 > 0). The
//! velocity along e2 is MomentumY / Density. Coordinates and indices map to
//! the scene as: planar, x -> x and X, Y, Z -> x, y, z; axisymmetric
//! (MercuryCG's cylindrical statistics), x -> r and X, Y, Z -> r, phi, z.
//! The table has the columns `r` (or `x`), `z`, `v_phi` (or `v`) and the
//! six components of [`stress_columns`].

use crate::error::{Error, Result};
use crate::model::geometry::Geometry;
use crate::quantity::Quantity;

/// The columns of the stress tensor in the scene's coordinates, in the
/// order (hh, 22, zz, hz, h2, z2): axisymmetric `s_rr, s_pp, s_zz, s_rz,
/// s_rp, s_zp` (p = phi), planar `s_xx, s_yy, s_zz, s_xz, s_xy, s_yz`.
pub fn stress_columns(geometry: Geometry) -> [&'static str; 6] {
    match geometry {
        Geometry::Axisymmetric => ["s_rr", "s_pp", "s_zz", "s_rz", "s_rp", "s_zp"],
        Geometry::Planar => ["s_xx", "s_yy", "s_zz", "s_xz", "s_xy", "s_yz"],
    }
}

/// A data error at `name:line`.
pub(crate) fn malformed(name: &str, line: usize, reason: String) -> Error {
    Error::Malformed {
        quantity: Quantity::Data,
        text: format!("{name}:{line}"),
        reason,
    }
}

/// Column names and (line number, values) rows.
pub type Columns = (Vec<String>, Vec<(usize, Vec<f64>)>);

/// The non-blank lines of `text`, trimmed, with their 1-based numbers.
pub(crate) fn numbered_lines(text: &str) -> Vec<(usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty())
        .collect()
}

/// Parse a MercuryCG `.stat` file into the table's columns; `name` names
/// it in errors.
pub fn parse_stat(text: &str, name: &str, geometry: Geometry) -> Result<Columns> {
    let lines = numbered_lines(text);
    if lines.len() < 4 {
        return Err(malformed(
            name,
            lines.len(),
            "a .stat file has three header lines (variable names, parameters, time) and then data rows".into(),
        ));
    }
    let names: Vec<&str> = lines[0].1.split_whitespace().collect();
    let col = |n: &str| names.iter().position(|x| *x == n);
    let need = |n: &str| {
        col(n).ok_or_else(|| {
            malformed(
                name,
                lines[0].0,
                format!(
                    "no variable `{n}` in the names of line 1 (has: {})",
                    names.join(" ")
                ),
            )
        })
    };
    // A tensor's columns, XX XY XZ YY YZ ZZ (symmetric) or all nine.
    let tensor = |base: &str| -> Result<[[usize; 2]; 6]> {
        let get = |a: &str| col(&format!("{base}{a}"));
        let pair = |a: &str, b: &str| -> Result<[usize; 2]> {
            let i = get(a).ok_or_else(|| {
                malformed(
                    name,
                    lines[0].0,
                    format!("no variable `{base}{a}` in the names of line 1"),
                )
            })?;
            Ok([i, get(b).unwrap_or(i)])
        };
        Ok([
            pair("XX", "XX")?,
            pair("YY", "YY")?,
            pair("ZZ", "ZZ")?,
            pair("XZ", "ZX")?,
            pair("XY", "YX")?,
            pair("YZ", "ZY")?,
        ])
    };
    let density = need("Density")?;
    let momentum = [need("MomentumX")?, need("MomentumY")?, need("MomentumZ")?];
    let flux = tensor("MomentumFlux")?;
    let normal = tensor("NormalStress")?;
    let tangential = tensor("TangentialStress")?;
    check_time_line(name, lines[2])?;
    let width = 3 + names.len();
    let [hname, zname] = geometry.coordinate_names();
    let velocity = if geometry == Geometry::Axisymmetric {
        "v_phi"
    } else {
        "v"
    };
    let columns = stress_columns(geometry);
    let mut out_names = vec![hname.to_string(), zname.to_string(), velocity.to_string()];
    out_names.extend(columns.iter().map(|c| c.to_string()));
    let mut rows = Vec::new();
    for &(n, l) in &lines[3..] {
        let v: Vec<f64> = l
            .split_whitespace()
            .map(|f| {
                if f.eq_ignore_ascii_case("nan") || f.eq_ignore_ascii_case("-nan") {
                    Ok(f64::NAN)
                } else {
                    f.parse::<f64>()
                }
            })
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| malformed(name, n, "a field is not a number".into()))?;
        if v.len() == 2 {
            return Err(malformed(
                name,
                n,
                "a second time interval: the file holds several data sets; average them into one first".into(),
            ));
        }
        if v.len() != width {
            return Err(malformed(
                name,
                n,
                format!(
                    "{} fields, expected {width} (x y z and the {} variables of line 1)",
                    v.len(),
                    names.len()
                ),
            ));
        }
        let f = |i: usize| v[3 + i];
        let rho = f(density);
        let m = [f(momentum[0]), f(momentum[1]), f(momentum[2])];
        // Component k of the kinetic stress: MomentumFlux - m m / rho.
        let axes = [[0, 0], [1, 1], [2, 2], [0, 2], [0, 1], [1, 2]];
        let mut row = vec![v[0], v[2], m[1] / rho];
        for k in 0..6 {
            let sym = |t: &[[usize; 2]; 6]| 0.5 * (f(t[k][0]) + f(t[k][1]));
            let [a, b] = axes[k];
            let kinetic = sym(&flux) - m[a] * m[b] / rho;
            row.push(sym(&normal) + sym(&tangential) + kinetic);
        }
        rows.push((n, row));
    }
    Ok((out_names, rows))
}

/// Line 3 of a `.stat` file: the time interval `t_min t_max`.
fn check_time_line(name: &str, (line, text): (usize, &str)) -> Result<()> {
    let time: Vec<f64> = text
        .split_whitespace()
        .map(str::parse)
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| {
            malformed(
                name,
                line,
                "line 3 must be the time interval `t_min t_max`".into(),
            )
        })?;
    if time.len() != 2 {
        return Err(malformed(
            name,
            line,
            format!(
                "line 3 must be the time interval `t_min t_max`, not {} numbers",
                time.len()
            ),
        ));
    }
    Ok(())
}

/// Write a `.stat` file in the layout [`parse_stat`] reads (for tests and
/// the synthetic example): `rows` are (x, z, Density, Momentum (3),
/// MomentumFlux (6: XX XY XZ YY YZ ZZ), NormalStress (6), TangentialStress
/// (6)) at y = 0.
pub fn write_stat(rows: &[[f64; 24]], width: f64) -> String {
    let mut s = String::new();
    let tensor = |b: &str| {
        ["XX", "XY", "XZ", "YY", "YZ", "ZZ"]
            .iter()
            .map(|c| format!("{b}{c}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    s.push_str(&format!(
        "Density MomentumX MomentumY MomentumZ {} {} {}\n",
        tensor("MomentumFlux"),
        tensor("NormalStress"),
        tensor("TangentialStress")
    ));
    s.push_str(&format!("w {width} gaussian\n"));
    s.push_str("0 1\n");
    for r in rows {
        let mut line = format!("{:e} 0 {:e}", r[0], r[1]);
        for v in &r[2..] {
            line.push_str(&format!(" {v:e}"));
        }
        s.push_str(&line);
        s.push('\n');
    }
    s
}
