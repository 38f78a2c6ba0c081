//! The output files every command shares: gridded (`--netcdf`, `--vtk`,
//! from one [`GridDataset`]) and figures (`--svg`, `--png`).

use crate::cli::args::GridOutputArgs;
use shearfree::error::Error;
use shearfree::model::points::Grid;
use shearfree::render::dataset::{GridDataset, Units};
use shearfree::render::output::{check_writable, write_atomic};
use std::path::{Path, PathBuf};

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

/// The grid the files asked for are written on: `None` when none was
/// asked for; an error when the points are not those of a `--grid` alone.
pub fn grid_for(
    a: &GridOutputArgs,
    grid: Option<&Grid>,
    points: usize,
) -> Result<Option<Grid>, Error> {
    match grid {
        _ if !a.any() => Ok(None),
        Some(g) if g.a.n * g.b.n == points => Ok(Some(*g)),
        _ => Err(Error::Invalid(
            "--netcdf and --vtk write the nodes of a --grid; give one, without --at or --points"
                .into(),
        )),
    }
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

/// The figure files asked for: `--svg` and `--png` (the same figure).
pub struct Figure<'a> {
    svg: Option<&'a Path>,
    png: Option<&'a Path>,
}

impl<'a> Figure<'a> {
    /// One figure file, SVG or PNG by its extension (`.png`, any case).
    pub fn by_extension(path: &'a Path) -> Self {
        let png = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png"));
        Figure {
            svg: (!png).then_some(path),
            png: png.then_some(path),
        }
    }

    /// `Some` when `--svg` or `--png` was given.
    pub fn asked(svg: &'a Option<PathBuf>, png: &'a Option<PathBuf>) -> Option<Self> {
        (svg.is_some() || png.is_some()).then_some(Figure {
            svg: svg.as_deref(),
            png: png.as_deref(),
        })
    }

    /// Write the figure `svg` to the SVG file and, rasterised, to the PNG.
    pub fn write(&self, svg: &str) -> Result<(), Error> {
        if let Some(p) = self.svg {
            write_atomic(p, svg.as_bytes())?;
        }
        if let Some(p) = self.png {
            let png = shearfree::render::raster::svg_to_png(svg)?;
            if !png.has_fonts {
                crate::cli::note(
                    "warning: no fonts found on this system: the PNG's text is missing (the SVG has it; install e.g. fonts-dejavu-core)",
                );
            }
            write_atomic(p, &png.bytes)?;
        }
        Ok(())
    }
}
