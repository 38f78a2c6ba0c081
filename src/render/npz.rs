//! NumPy `.npz` archives (as `numpy.savez` writes them; `numpy.load` reads
//! them): a gridded dataset's variables as 2-D arrays of shape (nh, nz).

use crate::error::{Error, Result};
use crate::render::dataset::GridDataset;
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

/// A gridded dataset as an `.npz`: the node coordinates (`x` or `r`, and
/// `z`, 1-D), then every variable (and `NAME_std`) as an array of shape
/// (nh, nz), h index first, NaN where undefined; `status` (0 where
/// defined, else the code of [`crate::error::Undefined::KINDS`]) as a
/// float array of the same shape when the dataset has one.
pub fn dataset_npz(ds: &GridDataset) -> Result<Vec<u8>> {
    ds.validate()?;
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    for a in &ds.axes {
        array(&mut zip, a.name, &[a.nodes.len() as u64], &a.nodes)?;
    }
    let [nh, nz] = ds.shape();
    let shape = [nh as u64, nz as u64];
    for v in &ds.variables {
        array(&mut zip, &v.name, &shape, &v.values)?;
    }
    if let Some(s) = &ds.status {
        let codes: Vec<f64> = s.codes.iter().map(|&c| f64::from(c)).collect();
        array(&mut zip, "status", &shape, &codes)?;
    }
    Ok(zip.finish().map_err(zip_error)?.into_inner())
}
