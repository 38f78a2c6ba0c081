//! The gridded output files (`--netcdf`, `--vtk`) of any command, from one
//! [`GridDataset`].

use crate::cli::args::GridOutputArgs;
use shearfree::error::Error;
use shearfree::render::dataset::{GridDataset, Units};
use shearfree::render::output::check_writable;

/// The unit symbols the user named.
pub fn units(a: &GridOutputArgs) -> Units {
    Units {
        length: a.length_unit.clone(),
    }
}

/// Check before computing that the files asked for can be written.
pub fn check(a: &GridOutputArgs) -> Result<(), Error> {
    for p in [&a.netcdf, &a.vtk].into_iter().flatten() {
        check_writable(p)?;
    }
    Ok(())
}

/// Write the files asked for, with the command line as the history.
pub fn write(a: &GridOutputArgs, mut ds: GridDataset) -> Result<(), Error> {
    ds.history = crate::cli::command_line();
    if let Some(p) = &a.netcdf {
        shearfree::render::netcdf::write_netcdf(p, &ds)?;
    }
    if let Some(p) = &a.vtk {
        shearfree::render::vtk::write_vtk(p, &ds)?;
    }
    Ok(())
}
