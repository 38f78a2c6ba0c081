//! NumPy files as tables: `.npy` (one float64 array of shape (n, 3), columns
//! in the order h, z, omega) and `.npz` (named arrays, as `numpy.savez` and
//! `numpy.savez_compressed` write them). Read with `npyz`, the archive with
//! `zip` (deflate only, pure Rust).
//!
//! In an `.npz`, arrays of equal size are columns (flattened in C or Fortran
//! order as stored). When `r` (or `x`) and `z` are one-dimensional with
//! lengths n and m and the other arrays have n m values (shape (n, m), as
//! `numpy.meshgrid(r, z, indexing="ij")` gives), the coordinates are expanded
//! to the grid. Errors say "row" for the flattened index + 1.

use crate::error::{Error, Result};
use crate::model::geometry::Geometry;
use crate::model::table::Table;
use crate::quantity::Quantity;
use std::io::{Cursor, Read};

fn malformed(name: &str, reason: String) -> Error {
    Error::Malformed {
        quantity: Quantity::Data,
        text: name.to_string(),
        reason,
    }
}

/// One array: its shape and its values in C order.
fn read_array<R: Read>(r: R, name: &str) -> Result<(Vec<u64>, Vec<f64>)> {
    let npy = npyz::NpyFile::new(r)
        .map_err(|e| malformed(name, format!("not a NumPy .npy array: {e}")))?;
    let shape = npy.shape().to_vec();
    let order = npy.order();
    let v: Vec<f64> = npy
        .into_vec()
        .map_err(|e| malformed(name, format!("the array must be float64: {e}")))?;
    let v = match (order, shape.as_slice()) {
        (npyz::Order::Fortran, [a, b]) => {
            let (a, b) = (*a as usize, *b as usize);
            (0..a * b).map(|k| v[(k % b) * a + k / b]).collect()
        }
        _ => v,
    };
    Ok((shape, v))
}

/// Read a `.npy` or `.npz` file (by its bytes; `name` ends in the
/// extension) as a table in `geometry`'s column names.
pub fn read_numpy(bytes: &[u8], name: &str, geometry: Geometry) -> Result<Table> {
    let [hname, _] = geometry.coordinate_names();
    if name.ends_with(".npy") {
        let (shape, v) = read_array(Cursor::new(bytes), name)?;
        return match shape.as_slice() {
            [n, 3] => Ok(Table {
                correlation_length: None,
                names: vec![hname.into(), "z".into(), "omega".into()],
                rows: (0..*n as usize)
                    .map(|i| (i + 1, v[3 * i..3 * i + 3].to_vec()))
                    .collect(),
            }),
            _ => Err(malformed(
                name,
                format!("a .npy array has no column names: give shape (n, 3) with columns {hname}, z, omega (this one has shape {shape:?}), or an .npz with named arrays"),
            )),
        };
    }
    let mut zip = zip::ZipArchive::new(Cursor::new(bytes))
        .map_err(|e| malformed(name, format!("not a NumPy .npz archive: {e}")))?;
    let mut arrays: Vec<(String, Vec<u64>, Vec<f64>)> = Vec::new();
    for i in 0..zip.len() {
        let file = zip
            .by_index(i)
            .map_err(|e| malformed(name, format!("archive member {i}: {e}")))?;
        let member = file
            .name()
            .map_err(|e| malformed(name, format!("archive member {i}: {e}")))?
            .trim_end_matches(".npy")
            .to_string();
        let (shape, v) = read_array(file, &format!("{name}:{member}"))?;
        arrays.push((member, shape, v));
    }
    let find = |n: &str| arrays.iter().position(|a| a.0 == n);
    let (ih, iz) = (find(hname), find("z"));
    // Grid form: 1D coordinates, 2D values.
    if let (Some(ih), Some(iz)) = (ih, iz) {
        let (n, m) = (arrays[ih].2.len(), arrays[iz].2.len());
        let others: Vec<usize> = (0..arrays.len()).filter(|&k| k != ih && k != iz).collect();
        if arrays[ih].1.len() == 1
            && arrays[iz].1.len() == 1
            && !others.is_empty()
            && others.iter().all(|&k| arrays[k].2.len() == n * m)
            && n * m != n
        {
            let mut names = vec![hname.to_string(), "z".to_string()];
            names.extend(others.iter().map(|&k| arrays[k].0.clone()));
            let rows = (0..n * m)
                .map(|k| {
                    let mut row = vec![arrays[ih].2[k / m], arrays[iz].2[k % m]];
                    row.extend(others.iter().map(|&o| arrays[o].2[k]));
                    (k + 1, row)
                })
                .collect();
            return Ok(Table {
                names,
                rows,
                correlation_length: None,
            });
        }
    }
    let len = arrays.first().map(|a| a.2.len()).unwrap_or(0);
    if len == 0 || arrays.iter().any(|a| a.2.len() != len) {
        let sizes: Vec<String> = arrays
            .iter()
            .map(|a| format!("{} {:?}", a.0, a.1))
            .collect();
        return Err(malformed(
            name,
            format!("the arrays must all have the same number of values, or be 1D {hname} and z with the others shaped (len({hname}), len(z)); found {}", sizes.join(", ")),
        ));
    }
    Ok(Table {
        correlation_length: None,
        names: arrays.iter().map(|a| a.0.clone()).collect(),
        rows: (0..len)
            .map(|k| (k + 1, arrays.iter().map(|a| a.2[k]).collect()))
            .collect(),
    })
}
