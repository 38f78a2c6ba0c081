//! The layout of a table's rows on the scene's coordinates: a grid of
//! distinct values (with missing nodes), or scattered points.

use super::{list, GridSamples, Samples, ScatteredSamples, Table};
use crate::error::{Error, Result};
use crate::model::geometry::Geometry;
use crate::quantity::Quantity;

impl Table {
    /// The rows as samples: a grid when the points fill at least half of
    /// the lattice of their distinct coordinates (the rest, and NaN values
    /// where `allow_missing`, are missing nodes), else scattered (NaN
    /// values dropped).
    pub(super) fn layout_of(
        &self,
        geometry: Geometry,
        [ih, iz]: [usize; 2],
        iv: usize,
        per_r: bool,
        source: String,
        allow_missing: bool,
    ) -> Result<Samples> {
        let hname = geometry.coordinate_names()[0];
        self.check_rows([ih, iz], iv, per_r, allow_missing)?;
        let span = |i: usize| {
            let (lo, hi) = self
                .rows
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, v)| {
                    (a.min(v[i]), b.max(v[i]))
                });
            (hi - lo).max(lo.abs().max(hi.abs())) * 1e-9
        };
        let (th, tz) = (span(ih), span(iz));
        let h = distinct(self.rows.iter().map(|(_, v)| v[ih]).collect(), th);
        let z = distinct(self.rows.iter().map(|(_, v)| v[iz]).collect(), tz);
        // Each row's node on the lattice of distinct coordinates, and the
        // first line that took each node.
        let mut first: std::collections::HashMap<(usize, usize), usize> =
            std::collections::HashMap::with_capacity(self.rows.len());
        let mut nodes = Vec::with_capacity(self.rows.len());
        for (n, v) in &self.rows {
            let (Some(i), Some(j)) = (index(&h, v[ih], th), index(&z, v[iz], tz)) else {
                return Err(Error::Invalid(format!(
                    "data: line {n}: point not on the grid"
                )));
            };
            if let Some(line) = first.insert((i, j), *n) {
                return Err(Error::Malformed {
                    quantity: Quantity::Data,
                    text: format!("lines {line} and {n}"),
                    reason: format!(
                        "the point ({hname}, z) = ({}, {}) appears twice",
                        v[ih], v[iz]
                    ),
                });
            }
            nodes.push(i * z.len() + j);
        }
        let value = |v: &[f64]| if per_r { v[iv] / v[ih] } else { v[iv] };
        let observed = self.rows.iter().filter(|(_, v)| !v[iv].is_nan()).count();
        // A lattice at least half filled is a grid with missing nodes (the
        // grid solver weighs them 0); sparser points are scattered.
        let nodes_total = h.len() * z.len();
        if first.len() < nodes_total && 2 * observed < nodes_total {
            let kept: Vec<&Vec<f64>> = self
                .rows
                .iter()
                .map(|(_, v)| v)
                .filter(|v| !v[iv].is_nan())
                .collect();
            return Ok(Samples::Scattered(ScatteredSamples {
                geometry,
                h: kept.iter().map(|v| v[ih]).collect(),
                z: kept.iter().map(|v| v[iz]).collect(),
                omega: kept.iter().map(|v| value(v)).collect(),
                source,
                distinct: [h.len(), z.len()],
            }));
        }
        let mut omega = vec![f64::NAN; nodes_total];
        for (k, (_, v)) in nodes.iter().zip(&self.rows) {
            omega[*k] = value(v);
        }
        Ok(Samples::Grid(GridSamples {
            geometry,
            h,
            z,
            omega,
            source,
        }))
    }

    /// The rows a layout may use: finite coordinates, a value finite or
    /// (where the table allows missing samples) NaN, r > 0 for omega =
    /// v_phi / r, and more than one row.
    fn check_rows(
        &self,
        [ih, iz]: [usize; 2],
        iv: usize,
        per_r: bool,
        allow_missing: bool,
    ) -> Result<()> {
        // NaN (or an empty field) in the value marks a missing sample where
        // the table allows them; anything else non-finite is an error.
        let bad = |v: &[f64]| {
            [ih, iz].iter().any(|&i| !v[i].is_finite())
                || v[iv].is_infinite()
                || (v[iv].is_nan() && !allow_missing)
        };
        let nan: Vec<usize> = self
            .rows
            .iter()
            .filter(|(_, v)| bad(v))
            .map(|(n, _)| *n)
            .collect();
        if !nan.is_empty() {
            let what = if allow_missing {
                "NaN, empty or infinite coordinates, or an infinite value"
            } else {
                "NaN, empty or infinite values in the columns used"
            };
            return Err(Error::Malformed {
                quantity: Quantity::Data,
                text: format!("{} row(s)", nan.len()),
                reason: format!("{what}, on line(s) {}; remove or fill them", list(&nan)),
            });
        }
        if per_r {
            let axis: Vec<usize> = self
                .rows
                .iter()
                .filter(|(_, v)| v[ih] <= 0.0)
                .map(|(n, _)| *n)
                .collect();
            if !axis.is_empty() {
                return Err(Error::Malformed {
                    quantity: Quantity::Data,
                    text: format!("{} row(s)", axis.len()),
                    reason: format!(
                        "omega = v_phi / r needs r > 0, but r <= 0 on line(s) {}",
                        list(&axis)
                    ),
                });
            }
        }
        if self.rows.len() < 2 {
            return Err(Error::Malformed {
                quantity: Quantity::Data,
                text: "1 row".into(),
                reason: "a foliation needs samples on a grid, not a single point".into(),
            });
        }
        Ok(())
    }
}

/// Distinct values of sorted `v`, merging values closer than `tol`.
fn distinct(mut v: Vec<f64>, tol: f64) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    let mut out: Vec<f64> = Vec::new();
    for x in v {
        if out.last().is_none_or(|&l| x - l > tol) {
            out.push(x);
        }
    }
    out
}

/// The grid index of `x` among the distinct values `axis` (within `tol`).
fn index(axis: &[f64], x: f64, tol: f64) -> Option<usize> {
    let i = axis.partition_point(|&a| a < x - tol);
    (i < axis.len() && (axis[i] - x).abs() <= tol).then_some(i)
}
