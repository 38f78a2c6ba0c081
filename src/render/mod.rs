//! Presentation: text reports, CSV tables, gridded datasets (`.npz`, netCDF,
//! VTK), SVG figures, and safe file writes.
//!
//! Rendering formats values that the kernel and the studies computed; it
//! never computes physics itself.

pub mod csv;
pub mod dataset;
pub mod grids;
#[cfg(feature = "serde")]
pub mod json;
#[cfg(feature = "netcdf")]
pub mod netcdf;
#[cfg(feature = "npy")]
pub mod npz;
pub mod output;
#[cfg(feature = "plot")]
pub mod plot;
#[cfg(feature = "raster")]
pub mod raster;
pub mod report;
#[cfg(feature = "vtk")]
pub mod vtk;
