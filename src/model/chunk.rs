//! LAMMPS `fix ave/chunk` output files (LAMMPS' own coarse-graining onto
//! spatial bins, `compute chunk/atom bin/2d`), as the columns of a
//! `model::table::Table` (which dispatches files that start with
//! `# Chunk-averaged data` here).
//!
//! Layout, as LAMMPS writes it:
//!
//! ```text
//! # Chunk-averaged data for fix avc and group flow
//! # Timestep Number-of-chunks Total-count
//! # Chunk Coord1 Coord2 Ncount density/mass vx vy vz c_sa[1] ...
//! 41000 640 510
//!   1 -7.5 0.5 0 0 0 0 0 ...
//!   ...                               (one row a chunk)
//! 42000 640 510                       (the next block)
//! ```
//!
//! The blocks are averaged over time: per-volume columns (`density/mass`,
//! `density/number`) and `Ncount` plainly, per-atom columns (velocities,
//! computes) weighted by each block's `Ncount` (a block whose chunk was
//! empty carries no value for it). With two blocks or more, each column
//! gets a `NAME_std`, the standard error of that average over the blocks
//! (taken as independent: blocks of `fix ave/chunk` usually span many
//! correlation times; a table that needs more care is better made by
//! `shearfree coarse-grain` from the dumps, whose blocking analysis tests
//! it). Columns are renamed for the scene: `Coord1` -> `x` or `r`,
//! `Coord2` -> `z`, `Ncount` -> `count`, `density/mass` -> `rho`, and in
//! the planar scene `vx vy vz` -> `v_x v_y v_z` (so `v_y` is the flow).
//! Per-atom stress computes (`c_ID[k]`) keep their names: they are
//! per-atom averages of stress times volume, not a stress; coarse-grain
//! the dumps for the stress.

use crate::error::Result;
use crate::model::geometry::Geometry;
use crate::model::stat::{malformed, numbered_lines, Columns};

/// Whether `text` is a `fix ave/chunk` file.
pub fn is_ave_chunk(text: &str) -> bool {
    text.starts_with("# Chunk-averaged data")
}

/// The scene's name of a column of the file.
fn rename(c: &str, geometry: Geometry) -> String {
    let [h, _] = geometry.coordinate_names();
    match (c, geometry) {
        ("Coord1", _) => h.to_string(),
        ("Coord2", _) => "z".into(),
        ("Ncount", _) => "count".into(),
        ("density/mass", _) => "rho".into(),
        ("vx", Geometry::Planar) => "v_x".into(),
        ("vy", Geometry::Planar) => "v_y".into(),
        ("vz", Geometry::Planar) => "v_z".into(),
        (other, _) => other.to_string(),
    }
}

/// Sums over the blocks of one chunk: per column the (weighted) sum, the
/// sum of squares and the weight.
#[derive(Clone)]
struct Acc {
    line: usize,
    coords: [f64; 2],
    sum: Vec<f64>,
    sq: Vec<f64>,
    weight: Vec<f64>,
    blocks: Vec<usize>,
}

/// Parse a `fix ave/chunk` file into the table's columns; `name` names it
/// in errors.
pub fn parse_ave_chunk(text: &str, name: &str, geometry: Geometry) -> Result<Columns> {
    let lines = numbered_lines(text);
    let header = lines
        .iter()
        .take(3)
        .find(|(_, l)| l.starts_with("# Chunk "))
        .ok_or_else(|| malformed(name, 3, "no `# Chunk Coord1 Coord2 ...` header line".into()))?;
    let cols: Vec<&str> = header
        .1
        .trim_start_matches('#')
        .split_whitespace()
        .collect();
    let (Some(i1), Some(i2)) = (
        cols.iter().position(|c| *c == "Coord1"),
        cols.iter().position(|c| *c == "Coord2"),
    ) else {
        return Err(malformed(
            name,
            header.0,
            "the chunks have no Coord1 and Coord2: only 2-d spatial bins (compute chunk/atom bin/2d) make a grid".into(),
        ));
    };
    let icount = cols.iter().position(|c| *c == "Ncount");
    let mut chunks: Vec<Acc> = Vec::new();
    let mut k = 3.min(lines.len());
    let mut blocks = 0usize;
    while k < lines.len() {
        let (line, l) = lines[k];
        let head: Vec<f64> = l
            .split_whitespace()
            .filter_map(|w| w.parse().ok())
            .collect();
        if head.len() != 3 || l.split_whitespace().count() != 3 {
            return Err(malformed(
                name,
                line,
                format!("expected a block's `Timestep Number-of-chunks Total-count`, found `{l}`"),
            ));
        }
        let n = head[1] as usize;
        if head[1] != n as f64 || (blocks > 0 && n != chunks.len()) {
            return Err(malformed(
                name,
                line,
                format!("{} chunks, where {} were expected", head[1], chunks.len()),
            ));
        }
        if n >= lines.len() - k {
            return Err(malformed(
                name,
                line,
                format!(
                    "the block of {n} chunks is cut short: the file ends after {} rows",
                    lines.len() - k - 1
                ),
            ));
        }
        for c in 0..n {
            let (line, row) = lines[k + 1 + c];
            let v = chunk_values(name, line, row, &cols)?;
            if blocks == 0 {
                chunks.push(Acc {
                    line,
                    coords: [v[i1], v[i2]],
                    sum: vec![0.0; cols.len()],
                    sq: vec![0.0; cols.len()],
                    weight: vec![0.0; cols.len()],
                    blocks: vec![0; cols.len()],
                });
            }
            let acc = &mut chunks[c];
            if acc.coords != [v[i1], v[i2]] {
                return Err(malformed(
                    name,
                    line,
                    format!(
                        "chunk {} has moved from ({}, {}) to ({}, {})",
                        c + 1,
                        acc.coords[0],
                        acc.coords[1],
                        v[i1],
                        v[i2]
                    ),
                ));
            }
            acc.add(&v, &cols, icount, [i1, i2]);
        }
        blocks += 1;
        k += n + 1;
    }
    if blocks == 0 {
        return Err(malformed(
            name,
            lines.len(),
            "no block of chunk rows".into(),
        ));
    }
    Ok(averaged(&cols, &chunks, blocks, geometry))
}

/// The numbers of one chunk row: as many as the header has columns, each
/// finite.
fn chunk_values(name: &str, line: usize, row: &str, cols: &[&str]) -> Result<Vec<f64>> {
    let v: Vec<f64> = row
        .split_whitespace()
        .map(|w| w.parse().unwrap_or(f64::NAN))
        .collect();
    if v.len() != cols.len() {
        return Err(malformed(
            name,
            line,
            format!(
                "{} fields where the header has {} columns",
                v.len(),
                cols.len()
            ),
        ));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(malformed(
            name,
            line,
            format!("the column `{}` is not a finite number", cols[i]),
        ));
    }
    Ok(v)
}

impl Acc {
    /// Add one block's row: per-volume columns (densities, the count) and
    /// the coordinates with weight 1, the others weighted by the chunk's
    /// count (a chunk with no atoms adds nothing).
    fn add(&mut self, v: &[f64], cols: &[&str], icount: Option<usize>, coords: [usize; 2]) {
        let per_volume = |c: &str| matches!(c, "density/mass" | "density/number" | "Ncount");
        let count = icount.map_or(1.0, |i| v[i]);
        for (j, x) in v.iter().enumerate() {
            let w = if per_volume(cols[j]) || coords.contains(&j) {
                1.0
            } else {
                count
            };
            if w > 0.0 {
                self.sum[j] += w * x;
                self.sq[j] += w * x * x;
                self.weight[j] += w;
                self.blocks[j] += 1;
            }
        }
    }
}

/// The time averages (and their standard errors with two blocks or more).
fn averaged(cols: &[&str], chunks: &[Acc], blocks: usize, geometry: Geometry) -> Columns {
    let keep: Vec<usize> = (0..cols.len()).filter(|&j| cols[j] != "Chunk").collect();
    let mut names: Vec<String> = keep.iter().map(|&j| rename(cols[j], geometry)).collect();
    let coords = |j: usize| matches!(cols[j], "Coord1" | "Coord2");
    let with_std: Vec<usize> = if blocks >= 2 {
        keep.iter().copied().filter(|&j| !coords(j)).collect()
    } else {
        Vec::new()
    };
    names.extend(
        with_std
            .iter()
            .map(|&j| format!("{}_std", rename(cols[j], geometry))),
    );
    let rows = chunks
        .iter()
        .map(|a| {
            let mean = |j: usize| {
                if a.weight[j] > 0.0 {
                    a.sum[j] / a.weight[j]
                } else {
                    f64::NAN
                }
            };
            let mut row: Vec<f64> = keep.iter().map(|&j| mean(j)).collect();
            row.extend(with_std.iter().map(|&j| {
                let (m, nb) = (mean(j), a.blocks[j] as f64);
                if nb < 2.0 {
                    return f64::NAN;
                }
                // The weighted spread over the blocks, over sqrt(blocks - 1).
                let var = (a.sq[j] / a.weight[j] - m * m).max(0.0);
                (var / (nb - 1.0)).sqrt()
            }));
            (a.line, row)
        })
        .collect();
    (names, rows)
}
