//! Points and grids in scene coordinates, and `NAME=VALUE` parameters, read
//! from text (`A,B`, `A0:A1:N,B0:B1:M`, `NAME=VALUE`). Errors name the
//! quantity (`point`, `grid`, `parameter`); the front end adds its flag or key.

use crate::error::Error;
use crate::expr::Params;
use crate::quantity::Quantity;

/// Most points one grid may hold.
pub const MAX_GRID_POINTS: usize = 4_000_000;

fn malformed(quantity: Quantity, text: &str, reason: impl Into<String>) -> Error {
    Error::Malformed {
        quantity,
        text: text.to_string(),
        reason: reason.into(),
    }
}

fn number(s: &str, quantity: Quantity, whole: &str) -> Result<f64, Error> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| malformed(quantity, whole, format!("`{s}` is not a number")))?;
    if !v.is_finite() {
        return Err(malformed(quantity, whole, format!("`{s}` is not finite")));
    }
    Ok(v)
}

/// Parse `A,B` into a point.
pub fn parse_point(s: &str) -> Result<[f64; 2], Error> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 2 {
        return Err(malformed(
            Quantity::Point,
            s,
            "expected two coordinates `A,B`, e.g. 0.9,0.3",
        ));
    }
    Ok([
        number(parts[0], Quantity::Point, s)?,
        number(parts[1], Quantity::Point, s)?,
    ])
}

/// One axis of a grid: `n` values from `start` to `end` inclusive, evenly
/// spaced, or evenly spaced in the logarithm (`log`; start and end of one
/// sign, not 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    /// First value.
    pub start: f64,
    /// Last value.
    pub end: f64,
    /// Number of values (1 gives `start` alone).
    pub n: usize,
    /// Geometric spacing (`START:END:Nlog`).
    pub log: bool,
}

impl Axis {
    /// The i-th value.
    pub fn value(&self, i: usize) -> f64 {
        if self.n <= 1 {
            self.start
        } else if !self.log {
            self.start + (self.end - self.start) * i as f64 / (self.n - 1) as f64
        } else if i + 1 == self.n {
            self.end
        } else {
            self.start * (self.end / self.start).powf(i as f64 / (self.n - 1) as f64)
        }
    }
}

/// A tensor-product grid; points run with the second coordinate (z)
/// fastest: (a0, b0), (a0, b1), ..., (a1, b0), ...
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// The horizontal axis (r or x).
    pub a: Axis,
    /// The vertical axis (z).
    pub b: Axis,
}

impl Grid {
    /// At most `n` x `n` of the grid's points, evenly spread over it (for
    /// surveys of a grid too large to hold).
    pub fn sample(&self, n: usize) -> Vec<[f64; 2]> {
        let pick = |axis: &Axis| -> Vec<usize> {
            let m = axis.n.min(n.max(1));
            if m <= 1 {
                return vec![0];
            }
            (0..m).map(|k| k * (axis.n - 1) / (m - 1)).collect()
        };
        let (ia, ib) = (pick(&self.a), pick(&self.b));
        ia.iter()
            .flat_map(|&i| ib.iter().map(move |&j| [self.a.value(i), self.b.value(j)]))
            .collect()
    }

    /// All points, second coordinate fastest.
    pub fn points(&self) -> Vec<[f64; 2]> {
        let mut v = Vec::with_capacity(self.a.n * self.b.n);
        for i in 0..self.a.n {
            for j in 0..self.b.n {
                v.push([self.a.value(i), self.b.value(j)]);
            }
        }
        v
    }
}

fn parse_axis(s: &str) -> Result<Axis, Error> {
    let parts: Vec<&str> = s.split(':').collect();
    if parts.len() != 3 {
        return Err(malformed(
            Quantity::GridAxis,
            s,
            "expected START:END:N (or START:END:Nlog), e.g. 0.5:1.2:8",
        ));
    }
    let count = parts[2].trim();
    let (count, log) = match count.strip_suffix("log") {
        Some(c) => (c.trim(), true),
        None => (count, false),
    };
    let n: usize = count.parse().map_err(|_| {
        malformed(
            Quantity::GridAxis,
            s,
            format!(
                "N = `{}` is not a whole number (or Nlog for log spacing)",
                parts[2]
            ),
        )
    })?;
    if n == 0 {
        return Err(malformed(Quantity::GridAxis, s, "N must be at least 1"));
    }
    let (start, end) = (
        number(parts[0], Quantity::GridAxis, s)?,
        number(parts[1], Quantity::GridAxis, s)?,
    );
    if log && (start * end <= 0.0 || (start * end).is_nan()) {
        return Err(malformed(
            Quantity::GridAxis,
            s,
            "a log-spaced axis needs START and END of one sign, not 0, e.g. 1e-4:0.5:20log",
        ));
    }
    Ok(Axis { start, end, n, log })
}

/// Parse `A0:A1:N,B0:B1:M` (at most [`MAX_GRID_POINTS`] points).
pub fn parse_grid(s: &str) -> Result<Grid, Error> {
    parse_grid_up_to(s, MAX_GRID_POINTS)
}

/// Most points of a streamed grid (a summary that holds no per-point output).
pub const MAX_STREAMED_POINTS: usize = 10_000_000_000;

/// Parse `A0:A1:N,B0:B1:M` with at most `limit` points.
pub fn parse_grid_up_to(s: &str, limit: usize) -> Result<Grid, Error> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 2 {
        return Err(malformed(
            Quantity::Grid,
            s,
            "expected A0:A1:N,B0:B1:M, e.g. 0.5:1.2:8,0.05:0.55:6",
        ));
    }
    let grid = Grid {
        a: parse_axis(parts[0])?,
        b: parse_axis(parts[1])?,
    };
    match grid.a.n.checked_mul(grid.b.n) {
        Some(n) if n <= limit => Ok(grid),
        _ => Err(malformed(
            Quantity::Grid,
            s,
            format!(
                "{} x {} points; the limit is {limit}{}",
                grid.a.n,
                grid.b.n,
                if limit == MAX_GRID_POINTS {
                    " (a streamed summary takes more)"
                } else {
                    ""
                }
            ),
        )),
    }
}

/// Parse repeated `NAME=VALUE` parameters; `reserved` names (coordinates,
/// labels) cannot be parameters.
pub fn parse_params(items: &[String], reserved: &[&str]) -> Result<Params, Error> {
    let mut params = Params::new();
    for item in items {
        let Some((name, value)) = item.split_once('=') else {
            return Err(malformed(
                Quantity::Parameter,
                item,
                "expected NAME=VALUE, e.g. W0=0.08",
            ));
        };
        let name = name.trim();
        let ok_name = name
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok_name {
            return Err(malformed(
                Quantity::Parameter,
                item,
                format!("`{name}` is not a valid name (letters, digits, _)"),
            ));
        }
        if name == "pi" || reserved.contains(&name) {
            return Err(malformed(
                Quantity::Parameter,
                item,
                format!("`{name}` is a coordinate or reserved name here"),
            ));
        }
        let v = number(value, Quantity::Parameter, item)?;
        if params.insert(name.to_string(), v).is_some() {
            return Err(malformed(
                Quantity::Parameter,
                item,
                format!("`{name}` is given twice"),
            ));
        }
    }
    Ok(params)
}

/// A point given explicitly must lie in the scene: r > 0 in the
/// axisymmetric scene. (Grid points on the axis are reported per point.)
pub fn check_explicit_point(
    geometry: crate::model::geometry::Geometry,
    p: [f64; 2],
) -> Result<(), Error> {
    if geometry == crate::model::geometry::Geometry::Axisymmetric && p[0] <= 0.0 {
        return Err(malformed(
            Quantity::Point,
            &format!("{},{}", p[0], p[1]),
            format!(
                "r = {} is on or behind the axis; the axisymmetric scene needs r > 0",
                p[0]
            ),
        ));
    }
    Ok(())
}
