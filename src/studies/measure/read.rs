//! The measured fields read from a table: the stress columns by their
//! names, the given error columns, and the correlation length in nodes.
use crate::quantity::Quantity;

use super::*;

/// The coarse-graining's name of an axisymmetric stress column
/// (`particles::Field::name`), for the short names of [`stress_columns`].
pub(super) fn stress_alias(short: &str) -> Option<&'static str> {
    match short {
        "s_pp" => Some("s_phiphi"),
        "s_rp" => Some("s_rphi"),
        "s_zp" => Some("s_phiz"),
        _ => None,
    }
}

/// Read the fields from a table: omega as `--data` reads it (`column`
/// picks another column), and the stress columns `names` (by default
/// [`stress_columns`]). `sign` says how the file signs its stress; when the
/// mean normal stress comes out negative at most nodes the sign is taken
/// to be wrong (an error that says so, with lines).
pub fn read_fields(
    table: &Table,
    name: &str,
    geometry: Geometry,
    column: Option<&str>,
    names: [&str; 6],
    sign: StressSign,
) -> Result<MeasuredFields> {
    let omega = crate::model::sampled::samples_from_table(table, name, geometry, column)?
        .into_full_grid("measure (the stresses are compared node by node)")?;
    let mut stress: Vec<GridSamples> = Vec::with_capacity(6);
    let mut used: Vec<String> = Vec::with_capacity(6);
    for c in names {
        // The long spellings the coarse-graining writes (s_phiphi for s_pp).
        let c = match stress_alias(c) {
            Some(long) if !table.names.iter().any(|n| n == c) => long,
            _ => c,
        };
        let mut g = table.grid_column(geometry, c).map_err(|e| match e {
            Error::Malformed {
                quantity, reason, ..
            } if reason.starts_with("no column") => Error::Malformed {
                quantity,
                text: format!("{name}: {c}"),
                reason: format!(
                    "{reason}; measure needs the stress columns {} (or rename them)",
                    names.join(", ")
                ),
            },
            other => other,
        })?;
        if sign == StressSign::Tension {
            g.omega.iter_mut().for_each(|v| *v = -*v);
        }
        used.push(c.to_string());
        stress.push(g);
    }
    let stress: [GridSamples; 6] = stress
        .try_into()
        .map_err(|_| Error::Invalid("six stress columns".into()))?;
    let n = omega.omega.len();
    let negative = (0..n)
        .filter(|&k| stress[0].omega[k] + stress[1].omega[k] + stress[2].omega[k] < 0.0)
        .count();
    if 2 * negative > n {
        let example = table
            .rows
            .iter()
            .take(3)
            .map(|(l, _)| l.to_string())
            .collect::<Vec<_>>()
            .join(", ");
        return Err(Error::Malformed {
            quantity: Quantity::StressSign,
            text: name.to_string(),
            reason: format!(
                "the mean normal stress (s11 + s22 + s33)/3 is negative at {negative} of {n} nodes (e.g. lines {example}) as read {}: a granular material is compressed, so the file's stress has the other sign; give it as {}",
                match sign {
                    StressSign::Compression => "compression-positive",
                    StressSign::Tension => "tension-positive",
                },
                match sign {
                    StressSign::Compression => "tension",
                    StressSign::Tension => "compression",
                }
            ),
        });
    }
    let stress_std = given_errors(table, geometry, &used)?;
    Ok(MeasuredFields {
        omega,
        stress,
        stress_std,
        omega_std: table.node_errors(geometry, column)?,
    })
}

/// The `NAME_std` columns of the stress columns `used`, on the grid: all
/// six or none (some but not all is an error); a non-positive or missing
/// std is an error that names the column.
pub(super) fn given_errors(
    table: &Table,
    geometry: Geometry,
    used: &[String],
) -> Result<Option<[Vec<f64>; 6]>> {
    let names: Vec<String> = used.iter().map(|c| format!("{c}_std")).collect();
    let present: Vec<&String> = names.iter().filter(|n| table.names.contains(n)).collect();
    if present.is_empty() {
        return Ok(None);
    }
    if present.len() < 6 {
        return Err(Error::Malformed {
            quantity: Quantity::Data,
            text: present
                .iter()
                .map(|s| s.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            reason: format!(
                "per-node errors need all six stress columns' std ({}), or none",
                names.join(", ")
            ),
        });
    }
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(6);
    for n in &names {
        let g = table.grid_column(geometry, n)?;
        if let Some(k) = g.omega.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(Error::Malformed {
                quantity: Quantity::Data,
                text: n.clone(),
                reason: format!(
                    "the error {} at node {k} is not a positive number (per-node errors must be > 0 everywhere)",
                    g.omega[k]
                ),
            });
        }
        out.push(g.omega);
    }
    out.try_into()
        .map(Some)
        .map_err(|_| Error::Invalid("six stress errors".into()))
}

/// Grid nodes per independent value for errors correlated over `length`
/// on the grid of `samples`: pi length^2 / (dh dz), at least 1.
pub fn correlated_nodes(length: f64, samples: &GridSamples) -> f64 {
    let step = |v: &[f64]| {
        if v.len() < 2 {
            f64::INFINITY
        } else {
            (v[v.len() - 1] - v[0]) / (v.len() - 1) as f64
        }
    };
    let cell = step(&samples.h) * step(&samples.z);
    (std::f64::consts::PI * length * length / cell).max(1.0)
}
