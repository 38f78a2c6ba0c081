//! The output files every command shares: gridded (`--netcdf`, `--vtk`,
//! from one [`GridDataset`]) and figures (`--svg`, `--png`).

use clap::Args;
use shearfree::error::Error;
use shearfree::model::points::Grid;
use shearfree::render::dataset::{GridDataset, Units};
use shearfree::render::output::{check_writable, write_atomic};
use std::path::{Path, PathBuf};

/// Gridded output files, the same variables in each: netCDF (xarray,
/// ncdump), VTK (ParaView), with the length unit in their metadata.
#[derive(Args, Clone, Debug, Default)]
pub struct GridOutputArgs {
    /// Write the gridded results as netCDF-3 classic (CF-1.8: units, long names, the status as a
    /// flag variable, the error bars as ancillary variables; `xarray.open_dataset(FILE)` reads it).
    #[arg(long, value_name = "FILE")]
    pub netcdf: Option<PathBuf>,
    /// Write the gridded results as a legacy VTK rectilinear grid for ParaView (x the horizontal
    /// coordinate, z up; with theta, the frame vectors e1 and e3 for glyphs or streamlines).
    #[arg(long, value_name = "FILE")]
    pub vtk: Option<PathBuf>,
    /// The length unit of the data (e.g. mm, m, d for grain diameters), written into the metadata
    /// of every output: kappa in UNIT-1, stresses in rho_g UNIT. It changes no number. Default: none
    /// (the metadata say "L, the data's length unit").
    #[arg(long, value_name = "UNIT", value_parser = parse_length_unit)]
    pub length_unit: Option<String>,
}

impl GridOutputArgs {
    /// Whether any gridded file was asked for.
    pub fn any(&self) -> bool {
        self.netcdf.is_some() || self.vtk.is_some()
    }
}

/// A unit symbol: a letter, then letters, digits, `_`, `.`, `^`, `/` only (it goes into
/// UDUNITS-style strings such as `mm-1`).
fn parse_length_unit(s: &str) -> Result<String, String> {
    let ok = !s.is_empty()
        && s.len() <= 32
        && s.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_.^/".contains(c));
    if ok {
        Ok(s.to_string())
    } else {
        Err(format!(
            "`{s}` is not a unit symbol: start with a letter, then letters, digits, _ . ^ / (e.g. mm, m, d)"
        ))
    }
}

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
