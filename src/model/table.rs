//! Sampled fields as users have them: delimited text tables (numpy.savetxt,
//! pandas.to_csv, lab software) with a header row naming the columns, read
//! into samples of omega on the scene's coordinates.
//!
//! Format: comma-, tab- or whitespace-separated values; `#` starts a
//! comment line; the header is the first non-comment line, or, when that
//! line is already numbers, the last comment line before it (numpy.savetxt
//! writes `# r z omega`). Empty fields and `nan` are NaN. Axisymmetric
//! tables have columns `r`, `z` and `omega`, or a velocity `v_phi` (or `v`)
//! from which omega = v_phi / r; planar tables `x`, `z` and `omega` or `v`
//! (or `v_y`: the velocity along e2, used as it is). Another column can be named as
//! the level function.

use crate::error::{Error, Result};
use crate::model::geometry::Geometry;
use crate::quantity::Quantity;

/// A parsed table: column names and numeric rows with their line numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column names from the header.
    pub names: Vec<String>,
    /// (1-based line number, values) per data row.
    pub rows: Vec<(usize, Vec<f64>)>,
    /// The length over which the nodes' errors are correlated, as a
    /// comment line `# correlation_length: L` declares it (`coarse-grain`
    /// writes one: its kernel's), in the data's unit.
    pub correlation_length: Option<f64>,
}

fn split(line: &str, delim: Option<char>) -> Vec<&str> {
    match delim {
        Some(d) => line.split(d).map(str::trim).collect(),
        None => line.split_whitespace().collect(),
    }
}

fn number(field: &str) -> Option<f64> {
    let f = field.trim().trim_matches('"');
    if f.is_empty() || f.eq_ignore_ascii_case("nan") {
        return Some(f64::NAN);
    }
    f.parse().ok()
}

/// Parse delimited text. `name` names the source in errors, which are
/// about the quantity `data` (the samples); [`parse_table_of`] for a table
/// of something else.
pub fn parse_table(text: &str, name: &str) -> Result<Table> {
    parse_table_of(Quantity::Data, text, name)
}

/// [`parse_table`] for a table of `quantity` (e.g. `widths`), which its
/// errors name.
pub fn parse_table_of(quantity: Quantity, text: &str, name: &str) -> Result<Table> {
    let malformed = |line: usize, reason: String| Error::Malformed {
        quantity,
        text: format!("{name}:{line}"),
        reason,
    };
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty())
        .collect();
    let first = lines
        .iter()
        .position(|(_, l)| !l.trim_start().starts_with('#'))
        .ok_or_else(|| malformed(0, "no data rows".into()))?;
    let delim_of = |l: &str| {
        if l.contains(',') {
            Some(',')
        } else if l.contains('\t') {
            Some('\t')
        } else {
            None
        }
    };
    let (header_line, header, data_start) = {
        let (n, l) = lines[first];
        let delim = delim_of(l);
        if split(l, delim).iter().all(|f| number(f).is_some()) {
            // numpy.savetxt: the header is the last comment line.
            match first.checked_sub(1).map(|i| lines[i]) {
                Some((hn, h)) => (hn, h.trim_start().trim_start_matches('#').trim(), first),
                None => {
                    return Err(malformed(
                        n,
                        "no header row naming the columns (e.g. `r,z,omega`)".into(),
                    ))
                }
            }
        } else {
            (n, l, first + 1)
        }
    };
    let delim = delim_of(header);
    let names: Vec<String> = split(header, delim)
        .iter()
        .map(|s| s.trim_matches('"').to_string())
        .collect();
    for (i, a) in names.iter().enumerate() {
        if !a.is_empty() && names[..i].contains(a) {
            return Err(malformed(
                header_line,
                format!("column `{a}` appears twice in the header"),
            ));
        }
    }
    let mut rows = Vec::new();
    for &(n, l) in &lines[data_start..] {
        if l.trim_start().starts_with('#') {
            continue;
        }
        let fields = split(l, delim);
        if fields.len() != names.len() {
            return Err(malformed(
                n,
                format!(
                    "{} fields where the header has {} columns",
                    fields.len(),
                    names.len()
                ),
            ));
        }
        let mut v = Vec::with_capacity(fields.len());
        for f in fields {
            v.push(number(f).ok_or_else(|| malformed(n, format!("`{f}` is not a number")))?);
        }
        rows.push((n, v));
    }
    if rows.is_empty() {
        return Err(malformed(
            header_line,
            "no data rows after the header".into(),
        ));
    }
    let correlation_length = lines[..first]
        .iter()
        .find_map(|(_, l)| comment_correlation_length(l));
    Ok(Table {
        names,
        rows,
        correlation_length,
    })
}

/// L from a comment line `# correlation_length: L ...`, if it is one and L
/// is finite and >= 0.
fn comment_correlation_length(line: &str) -> Option<f64> {
    let rest = line.trim_start().strip_prefix('#')?.trim_start();
    let v = rest.strip_prefix("correlation_length:")?;
    v.split_whitespace()
        .next()?
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite() && *v >= 0.0)
}

/// Read a data file: `.npy`/`.npz` as NumPy arrays (feature `npy`), `.stat`
/// as MercuryCG statistics (`model::stat`), LAMMPS `fix ave/chunk` output
/// (`model::chunk`), anything else as delimited text. Errors name the file.
pub fn read_data_file(path: &std::path::Path, geometry: Geometry) -> Result<Table> {
    let name = path.display().to_string();
    let io = |source| Error::Io {
        action: "read",
        path: path.to_path_buf(),
        source,
    };
    if name.ends_with(".npy") || name.ends_with(".npz") {
        #[cfg(feature = "npy")]
        {
            let bytes = std::fs::read(path).map_err(io)?;
            return crate::model::npy::read_numpy(&bytes, &name, geometry);
        }
        #[cfg(not(feature = "npy"))]
        {
            let _ = geometry;
            return Err(Error::Invalid(format!(
                "{name}: NumPy files need the `npy` feature of shearfree"
            )));
        }
    }
    let bytes = std::fs::read(path).map_err(io)?;
    let not_a_table = |reason: &str| Error::Malformed {
        quantity: Quantity::Data,
        text: name.clone(),
        reason: reason.to_string(),
    };
    if bytes.starts_with(&[0x1f, 0x8b]) {
        return Err(not_a_table(
            "the file is gzip-compressed: a table must be plain text; a gzipped LAMMPS dump of particles is read by `shearfree coarse-grain`, which writes the fields as a table",
        ));
    }
    let text = String::from_utf8(bytes)
        .map_err(|_| not_a_table("the file is not UTF-8 text (nor .npy/.npz)"))?;
    if looks_like_lammps_dump(&text) {
        return Err(not_a_table(
            "this is a LAMMPS/LIGGGHTS dump of particles (ITEM: lines), not a table of fields: coarse-grain it first with `shearfree coarse-grain FILES --geometry ... --grid ...`, which writes a table this command reads",
        ));
    }
    if crate::model::chunk::is_ave_chunk(&text) {
        let (names, rows) = crate::model::chunk::parse_ave_chunk(&text, &name, geometry)?;
        return Ok(Table {
            names,
            rows,
            correlation_length: None,
        });
    }
    if name.ends_with(".stat") {
        let (names, rows) = crate::model::stat::parse_stat(&text, &name, geometry)?;
        return Ok(Table {
            names,
            rows,
            correlation_length: None,
        });
    }
    parse_table(&text, &name)
}

/// Whether `text` starts as a LAMMPS text dump does (`ITEM: TIMESTEP`).
fn looks_like_lammps_dump(text: &str) -> bool {
    text.lines()
        .find(|l| !l.trim().is_empty())
        .is_some_and(|l| l.trim_start().starts_with("ITEM:"))
}

/// Samples of the level function omega on a rectangular grid; NaN marks a
/// node without a sample (a missing node, which the grid fit weighs 0).
#[derive(Clone, Debug, PartialEq)]
pub struct GridSamples {
    /// The scene.
    pub geometry: Geometry,
    /// Distinct h coordinates (r or x), ascending.
    pub h: Vec<f64>,
    /// Distinct z coordinates, ascending.
    pub z: Vec<f64>,
    /// omega[i][j] at (h[i], z[j]), row-major in h; NaN where missing.
    pub omega: Vec<f64>,
    /// Which column gave omega, and how (`omega`, `v_phi / r`, ...).
    pub source: String,
}

impl GridSamples {
    /// omega at grid node (i, j) (NaN where missing).
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.omega[i * self.z.len() + j]
    }

    /// Number of nodes without a sample.
    pub fn missing(&self) -> usize {
        self.omega.iter().filter(|v| v.is_nan()).count()
    }
}

/// The per-node errors of the level function on a grid
/// ([`Table::node_errors`]).
#[derive(Clone, Debug, PartialEq)]
pub struct NodeErrors {
    /// The column they came from (`omega_std`, `v_y_std`, ...).
    pub column: String,
    /// Distinct h coordinates, ascending (those of the samples).
    pub h: Vec<f64>,
    /// Distinct z coordinates, ascending.
    pub z: Vec<f64>,
    /// The standard error at (h[i], z[j]), row-major in h; NaN where the
    /// node has no sample.
    pub std: Vec<f64>,
    /// The length over which they are correlated, if the table declares it.
    pub correlation_length: Option<f64>,
}

/// Samples of omega at scattered points (a grid with holes, a mesh,
/// particle positions): no two at the same point.
#[derive(Clone, Debug, PartialEq)]
pub struct ScatteredSamples {
    /// The scene.
    pub geometry: Geometry,
    /// h (r or x) of each point.
    pub h: Vec<f64>,
    /// z of each point.
    pub z: Vec<f64>,
    /// omega at each point.
    pub omega: Vec<f64>,
    /// Which column gave omega, and how.
    pub source: String,
    /// Distinct h and z coordinates, which a full grid would have
    /// multiplied out (for the report that says why this is not one).
    pub distinct: [usize; 2],
}

/// Samples of omega as a data file gives them: on a full grid or scattered.
#[derive(Clone, Debug, PartialEq)]
pub enum Samples {
    /// A full rectangular grid.
    Grid(GridSamples),
    /// Any other layout.
    Scattered(ScatteredSamples),
}

impl Samples {
    /// The scene.
    pub fn geometry(&self) -> Geometry {
        match self {
            Samples::Grid(g) => g.geometry,
            Samples::Scattered(s) => s.geometry,
        }
    }

    /// Where omega came from.
    pub fn source(&self) -> &str {
        match self {
            Samples::Grid(g) => &g.source,
            Samples::Scattered(s) => &s.source,
        }
    }

    /// Mutable access to the source text.
    pub fn source_mut(&mut self) -> &mut String {
        match self {
            Samples::Grid(g) => &mut g.source,
            Samples::Scattered(s) => &mut s.source,
        }
    }

    /// The values of omega (grid nodes row-major in h).
    pub fn omega(&self) -> &[f64] {
        match self {
            Samples::Grid(g) => &g.omega,
            Samples::Scattered(s) => &s.omega,
        }
    }

    /// Number of values, missing grid nodes included.
    pub fn len(&self) -> usize {
        self.omega().len()
    }

    /// Number of values that are samples (missing grid nodes excluded).
    pub fn observed(&self) -> usize {
        self.omega().iter().filter(|v| !v.is_nan()).count()
    }

    /// Whether there are no samples (never, for samples read from a table).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every sample as (h, z, omega), grid nodes row-major in h.
    pub fn points(&self) -> Vec<[f64; 3]> {
        match self {
            Samples::Grid(g) => {
                let mut out = Vec::with_capacity(g.omega.len());
                for (i, &h) in g.h.iter().enumerate() {
                    for (j, &z) in g.z.iter().enumerate() {
                        out.push([h, z, g.at(i, j)]);
                    }
                }
                out
            }
            Samples::Scattered(s) => (0..s.omega.len())
                .map(|k| [s.h[k], s.z[k], s.omega[k]])
                .collect(),
        }
    }

    /// The grid (missing nodes allowed), or an error saying that `what`
    /// needs one.
    pub fn into_grid(self, what: &str) -> Result<GridSamples> {
        match self {
            Samples::Grid(g) => Ok(g),
            Samples::Scattered(s) => Err(not_a_grid(s.geometry, s.omega.len(), s.distinct, what)),
        }
    }

    /// The grid with a sample at every node, or an error saying that `what`
    /// needs one.
    pub fn into_full_grid(self, what: &str) -> Result<GridSamples> {
        let g = self.into_grid(what)?;
        match g.missing() {
            0 => Ok(g),
            m => Err(Error::Malformed {
                quantity: Quantity::Data,
                text: format!("{m} missing node(s)"),
                reason: format!(
                    "{what} needs a sample at every node of the grid, and {m} of {} are missing (NaN or absent): fill them",
                    g.omega.len()
                ),
            }),
        }
    }
}

fn not_a_grid(geometry: Geometry, filled: usize, [nh, nz]: [usize; 2], what: &str) -> Error {
    let hname = geometry.coordinate_names()[0];
    Error::Malformed {
        quantity: Quantity::Data,
        text: format!("{filled} rows"),
        reason: format!(
            "the points do not form a full grid ({nh} distinct {hname} x {nz} distinct z = {} nodes, {filled} filled); {what} needs a full grid (the spline model of fit, check and residual takes scattered points): resample onto a rectangular grid",
            nh * nz
        ),
    }
}

fn list(lines: &[usize]) -> String {
    let shown: Vec<String> = lines.iter().take(8).map(|l| l.to_string()).collect();
    let more = if lines.len() > 8 {
        format!(" and {} more", lines.len() - 8)
    } else {
        String::new()
    };
    format!("{}{more}", shown.join(", "))
}

/// A rectangle of the (h, z) plane, `H0:H1,Z0:Z1`: the part of a data
/// file a command uses (one zone of a cell with two, away from a wall).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    /// [h0, h1] (r or x).
    pub h: [f64; 2],
    /// [z0, z1].
    pub z: [f64; 2],
}

impl std::str::FromStr for Window {
    type Err = Error;

    /// `H0:H1,Z0:Z1`, each pair with lo < hi (`-inf`/`inf` leave a side open).
    fn from_str(s: &str) -> Result<Window> {
        let bad = |reason: &str| Error::Malformed {
            quantity: Quantity::Window,
            text: s.to_string(),
            reason: reason.to_string(),
        };
        let pair = |t: &str| -> Result<[f64; 2]> {
            let (a, b) = t
                .split_once(':')
                .ok_or_else(|| bad("expected H0:H1,Z0:Z1, e.g. -10:0,0:15"))?;
            let (a, b): (f64, f64) = (
                a.trim()
                    .parse()
                    .map_err(|_| bad("a bound is not a number"))?,
                b.trim()
                    .parse()
                    .map_err(|_| bad("a bound is not a number"))?,
            );
            if a.is_nan() || b.is_nan() || a >= b {
                return Err(bad("each pair needs lo < hi"));
            }
            Ok([a, b])
        };
        let (h, z) = s
            .split_once(',')
            .ok_or_else(|| bad("expected H0:H1,Z0:Z1, e.g. -10:0,0:15"))?;
        Ok(Window {
            h: pair(h)?,
            z: pair(z)?,
        })
    }
}

impl Table {
    /// The rows whose (h, z) lie in `window` (bounds included); an error
    /// when none do. Rows with a missing coordinate are kept (the readers
    /// report them).
    pub fn window(self, geometry: Geometry, window: Window, name: &str) -> Result<Table> {
        let [hname, zname] = geometry.coordinate_names();
        let (ih, iz) = (self.require(hname)?, self.require(zname)?);
        let inside = |v: f64, [a, b]: [f64; 2]| v.is_nan() || (a..=b).contains(&v);
        let total = self.rows.len();
        let rows: Vec<(usize, Vec<f64>)> = self
            .rows
            .into_iter()
            .filter(|(_, r)| inside(r[ih], window.h) && inside(r[iz], window.z))
            .collect();
        if rows.is_empty() {
            return Err(Error::Malformed {
                quantity: Quantity::Window,
                text: format!(
                    "{}:{},{}:{}",
                    window.h[0], window.h[1], window.z[0], window.z[1]
                ),
                reason: format!("none of the {total} rows of {name} lies inside"),
            });
        }
        Ok(Table {
            correlation_length: self.correlation_length,
            names: self.names,
            rows,
        })
    }

    /// The column of the level function: `column` if given, else `omega`,
    /// else a velocity (`v_phi`, `v` or `v_y`; divided by r in the
    /// axisymmetric scene, `per_r`); with the name the samples carry.
    fn level_column(
        &self,
        geometry: Geometry,
        column: Option<&str>,
    ) -> Result<(usize, bool, String)> {
        Ok(match column {
            Some(c) => (self.require(c)?, false, c.to_string()),
            None => match (
                self.column("omega"),
                self.column("v_phi"),
                self.column("v").or_else(|| self.column("v_y")),
            ) {
                (Some(i), _, _) => (i, false, "omega".to_string()),
                (None, Some(i), _) | (None, None, Some(i)) => {
                    let name = &self.names[i];
                    if geometry == Geometry::Axisymmetric {
                        (i, true, format!("{name} / r"))
                    } else {
                        (i, false, name.clone())
                    }
                }
                _ => {
                    return Err(Error::Malformed {
                        quantity: Quantity::Data,
                        text: "omega".into(),
                        reason: format!(
                            "no column `omega`, `v_phi`, `v` or `v_y` (name another with --column); the table has: {}",
                            self.columns_present()
                        ),
                    })
                }
            },
        })
    }

    /// The level function's column (as [`Table::samples`] picks it from
    /// `column`) and the median of the finite positive values of its
    /// `NAME_std` column: the per-node error the file gives for it, if any
    /// (none for a velocity divided by r).
    pub fn given_error(&self, geometry: Geometry, column: Option<&str>) -> Option<(String, f64)> {
        let (iv, per_r, _) = self.level_column(geometry, column).ok()?;
        if per_r {
            return None;
        }
        let name = self.names[iv].clone();
        let i = self.column(&format!("{name}_std"))?;
        let mut v: Vec<f64> = self
            .rows
            .iter()
            .map(|(_, r)| r[i])
            .filter(|x| x.is_finite() && *x > 0.0)
            .collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        Some((name, v[v.len() / 2]))
    }

    /// Set the length over which the nodes' errors are correlated,
    /// overriding the file's `# correlation_length:` line; it must be
    /// finite and >= 0.
    pub fn set_correlation_length(&mut self, l: f64) -> Result<()> {
        crate::error::ensure(
            Quantity::CorrelationLength,
            l,
            l >= 0.0,
            "must be a finite length >= 0",
        )?;
        self.correlation_length = Some(l);
        Ok(())
    }

    /// The per-node errors of the level function (as [`Table::samples`]
    /// picks it from `column`): its `NAME_std` column on the same grid
    /// (divided by r where omega is v_phi / r), with the table's
    /// correlation length. `None` without such a column or when the samples
    /// are scattered. A node with a sample but a missing, infinite or
    /// non-positive error is an error naming the lines.
    pub fn node_errors(
        &self,
        geometry: Geometry,
        column: Option<&str>,
    ) -> Result<Option<NodeErrors>> {
        let (iv, per_r, _) = self.level_column(geometry, column)?;
        let name = format!("{}_std", self.names[iv]);
        let Some(is) = self.column(&name) else {
            return Ok(None);
        };
        let bad: Vec<usize> = self
            .rows
            .iter()
            .filter(|(_, v)| {
                let given = v[is].is_finite() && v[is] > 0.0;
                !v[iv].is_nan() && !given
            })
            .map(|(n, _)| *n)
            .collect();
        if !bad.is_empty() {
            return Err(Error::Malformed {
                quantity: Quantity::Data,
                text: format!("{} row(s)", bad.len()),
                reason: format!(
                    "`{name}` is missing, infinite or not positive where `{}` has a value, on line(s) {}",
                    self.names[iv],
                    list(&bad)
                ),
            });
        }
        let hname = geometry.coordinate_names()[0];
        let layout = [self.require(hname)?, self.require("z")?];
        match self.layout_of(geometry, layout, is, per_r, name.clone(), true)? {
            Samples::Grid(g) => Ok(Some(NodeErrors {
                column: name,
                h: g.h,
                z: g.z,
                std: g.omega,
                correlation_length: self.correlation_length,
            })),
            Samples::Scattered(_) => Ok(None),
        }
    }

    fn column(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The index of the column `name`, or an error that lists the columns.
    fn require(&self, name: &str) -> Result<usize> {
        self.column(name).ok_or_else(|| Error::Malformed {
            quantity: Quantity::Data,
            text: name.to_string(),
            reason: format!(
                "no column `{name}`; the table has: {}",
                self.columns_present()
            ),
        })
    }

    fn columns_present(&self) -> String {
        let named: Vec<&str> = self
            .names
            .iter()
            .filter(|n| !n.is_empty())
            .map(String::as_str)
            .collect();
        named.join(", ")
    }

    /// The table's rows as points of the scene: the columns named by the
    /// scene's coordinates (r or x, and z), other columns ignored; a
    /// non-finite coordinate is an error that names its line.
    pub fn points(&self, geometry: Geometry, name: &str) -> Result<Vec<[f64; 2]>> {
        let [hname, zname] = geometry.coordinate_names();
        let col = |c: &str| {
            self.column(c).ok_or_else(|| Error::Malformed {
                quantity: Quantity::Points,
                text: name.to_string(),
                reason: format!("no column `{c}`; the table has: {}", self.columns_present()),
            })
        };
        let (ih, iz) = (col(hname)?, col(zname)?);
        let mut out = Vec::with_capacity(self.rows.len());
        for (line, row) in &self.rows {
            let p = [row[ih], row[iz]];
            if !(p[0].is_finite() && p[1].is_finite()) {
                return Err(Error::Malformed {
                    quantity: Quantity::Points,
                    text: format!("{name}:{line}"),
                    reason: "a coordinate is missing or not finite".into(),
                });
            }
            out.push(p);
        }
        if out.is_empty() {
            return Err(Error::Malformed {
                quantity: Quantity::Points,
                text: name.to_string(),
                reason: "no data rows".into(),
            });
        }
        Ok(out)
    }

    /// The samples of omega in `geometry` on a full grid: as
    /// [`Table::samples`], and scattered points are an error.
    pub fn grid_samples(&self, geometry: Geometry, column: Option<&str>) -> Result<GridSamples> {
        self.samples(geometry, column)?.into_grid("this path")
    }

    /// The samples of omega in `geometry`: coordinates from `r`/`x` and `z`,
    /// omega from `column` if given, else `omega`, else a velocity (`v_phi`
    /// or `v`, divided by r in the axisymmetric scene); a full grid when the
    /// points form one, else scattered. Rows with NaN in a used column,
    /// duplicated points, a single row and a constant omega are errors that
    /// name the lines.
    pub fn samples(&self, geometry: Geometry, column: Option<&str>) -> Result<Samples> {
        let hname = geometry.coordinate_names()[0];
        let need = |name: &str| self.require(name);
        let ih = need(hname)?;
        let iz = need("z")?;
        let (iv, per_r, source) = self.level_column(geometry, column)?;
        let samples = self.layout_of(geometry, [ih, iz], iv, per_r, source, true)?;
        if samples.observed() < 2 {
            return Err(Error::Malformed {
                quantity: Quantity::Data,
                text: format!("{} row(s)", samples.observed()),
                reason: "a foliation needs samples on a grid, not a single value".into(),
            });
        }
        let (lo, hi) = samples
            .omega()
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &w| {
                (a.min(w), b.max(w))
            });
        if lo == hi {
            return Err(Error::Malformed {
                quantity: Quantity::Data,
                text: samples.source().to_string(),
                reason: format!("omega = {lo} at every point: a constant has no level sets"),
            });
        }
        Ok(samples)
    }

    /// Another column of the table on the grid of the coordinates (e.g. a
    /// stress component), with the checks of [`Table::grid_samples`] (NaN
    /// rows, duplicates, a full grid) but no requirement that it vary; the
    /// values are in `omega` of the result.
    pub fn grid_column(&self, geometry: Geometry, column: &str) -> Result<GridSamples> {
        let [hname, zname] = geometry.coordinate_names();
        let (ih, iz, iv) = (
            self.require(hname)?,
            self.require(zname)?,
            self.require(column)?,
        );
        self.layout_of(geometry, [ih, iz], iv, false, column.to_string(), false)?
            .into_full_grid("a stress column")
    }
}

mod layout;
#[cfg(test)]
mod tests;
