//! NumPy `.npz` archives (as `numpy.savez` writes them; `numpy.load` reads
//! them): the coarse-grained fields as 2-D arrays of shape (nh, nz).

use crate::error::{Error, Result};
use crate::particles::CoarseGrained;
use npyz::WriterBuilder;
use std::io::{Cursor, Write};

fn zip_error(e: impl std::fmt::Display) -> Error {
    Error::Invalid(format!("writing the .npz archive: {e}"))
}

/// Append the array `name` of `shape` with `values` (row-major).
fn array<W: Write + std::io::Seek>(
    zip: &mut zip::ZipWriter<W>,
    name: &str,
    shape: &[u64],
    values: &[f64],
) -> Result<()> {
    zip.start_file(
        npyz::npz::file_name_from_array_name(name),
        zip::write::SimpleFileOptions::default(),
    )
    .map_err(zip_error)?;
    let mut w = npyz::WriteOptions::new()
        .default_dtype()
        .shape(shape)
        .writer(&mut *zip)
        .begin_nd()
        .map_err(zip_error)?;
    w.extend(values.iter().copied()).map_err(zip_error)?;
    w.finish().map_err(zip_error)
}

/// The fields as an `.npz`: the node coordinates (`x` or `r`, and `z`,
/// 1-D), every field and every `NAME_std` as arrays of shape (nh, nz)
/// (h index first), NaN where no grain reaches a node.
pub fn coarse_grained_npz(cg: &CoarseGrained) -> Result<Vec<u8>> {
    let g = cg.grid;
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let [hname, zname] = cg.geometry.coordinate_names();
    let h: Vec<f64> = (0..g.h.n).map(|i| g.h.node(i)).collect();
    let z: Vec<f64> = (0..g.z.n).map(|j| g.z.node(j)).collect();
    array(&mut zip, hname, &[h.len() as u64], &h)?;
    array(&mut zip, zname, &[z.len() as u64], &z)?;
    let shape = [g.h.n as u64, g.z.n as u64];
    for (f, v) in cg.fields.iter().zip(&cg.values) {
        array(&mut zip, &f.name(cg.geometry), &shape, v)?;
    }
    if let Some(errors) = &cg.errors {
        for (f, e) in cg.fields.iter().zip(errors) {
            if f.has_error() {
                array(&mut zip, &format!("{}_std", f.name(cg.geometry)), &shape, e)?;
            }
        }
    }
    Ok(zip.finish().map_err(zip_error)?.into_inner())
}
