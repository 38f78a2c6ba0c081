//! netCDF-3 classic files (CF-1.8) of a [`GridDataset`], written in pure
//! Rust by the `netcdf3` crate; `xarray.open_dataset` (scipy or netCDF4
//! engine), ncdump and ParaView's netCDF reader open them.
//!
//! Layout: dimensions `x` or `r`, and `z`; a coordinate variable for each,
//! with `units`, `long_name` and `axis`; every variable as a double of
//! shape (h, z) with `units` and `long_name`, NaN where undefined (no
//! `_FillValue` attribute: the `netcdf3` crate compares attributes by
//! value, and NaN equals nothing), linked to its standard error by `ancillary_variables`; the
//! per-node `status` as a byte flag variable (`flag_values`,
//! `flag_meanings`); global `Conventions`, `title`, `source`, `history`
//! (the command), `references`, `geometry` and `length_unit`.

use crate::error::{Error, Result};
use crate::render::dataset::GridDataset;
use netcdf3::{DataSet, FileWriter, Version};
use std::path::Path;

fn invalid(e: impl std::fmt::Debug) -> Error {
    Error::Invalid(format!("writing the netCDF file: {e:?}"))
}

/// The netCDF header (dimensions, variables, attributes) of `ds`.
fn definition(ds: &GridDataset) -> Result<DataSet> {
    let mut nc = DataSet::new();
    let dims: [&str; 2] = [ds.axes[0].name, ds.axes[1].name];
    for a in &ds.axes {
        nc.add_fixed_dim(a.name, a.nodes.len()).map_err(invalid)?;
        nc.add_var_f64(a.name, &[a.name]).map_err(invalid)?;
        let (long, axis) = match a.name {
            "z" => ("height above the bottom", "Z"),
            "r" => ("distance from the axis", "X"),
            _ => ("horizontal coordinate across the flow", "X"),
        };
        nc.add_var_attr_string(a.name, "units", ds.units.length_symbol())
            .map_err(invalid)?;
        nc.add_var_attr_string(a.name, "long_name", long)
            .map_err(invalid)?;
        nc.add_var_attr_string(a.name, "axis", axis)
            .map_err(invalid)?;
    }
    for v in &ds.variables {
        nc.add_var_f64(&v.name, &dims).map_err(invalid)?;
        nc.add_var_attr_string(&v.name, "long_name", &v.long_name)
            .map_err(invalid)?;
        nc.add_var_attr_string(&v.name, "units", &v.units)
            .map_err(invalid)?;
        if let Some(e) = &v.error {
            nc.add_var_attr_string(&v.name, "ancillary_variables", e)
                .map_err(invalid)?;
        }
    }
    if ds.status.is_some() {
        let (values, meanings) = crate::render::dataset::GridStatus::flags();
        nc.add_var_i8("status", &dims).map_err(invalid)?;
        let attrs = [
            (
                "long_name",
                "status of the node: ok, or why it is undefined",
            ),
            ("units", "1"),
            ("flag_meanings", meanings.as_str()),
        ];
        for (k, text) in attrs {
            nc.add_var_attr_string("status", k, text).map_err(invalid)?;
        }
        let values = values.iter().map(|&c| c as i8).collect();
        nc.add_var_attr_i8("status", "flag_values", values)
            .map_err(invalid)?;
    }
    global_attributes(&mut nc, ds)?;
    Ok(nc)
}

fn global_attributes(nc: &mut DataSet, ds: &GridDataset) -> Result<()> {
    let source = format!("shearfree {}", env!("CARGO_PKG_VERSION"));
    let mut attrs: Vec<(&str, String)> = vec![
        ("Conventions", "CF-1.8".into()),
        ("title", ds.title.clone()),
        ("source", source),
        ("history", ds.history.clone()),
        (
            "references",
            "M. Depken, M. van Hecke and W. van Saarloos, Continuum approach to wide shear zones in quasi-static granular matter, Phys. Rev. E 73, 031302 (2006)".into(),
        ),
        ("geometry", ds.geometry.to_string()),
        ("length_unit", ds.units.length_attribute()),
    ];
    attrs.extend(ds.attributes.iter().map(|(k, v)| (k.as_str(), v.clone())));
    for (k, v) in attrs {
        nc.add_global_attr_string(k, v).map_err(invalid)?;
    }
    Ok(())
}

/// Write `ds` to `path` as netCDF-3 classic, atomically (a temporary file
/// renamed over the target).
pub fn write_netcdf(path: &Path, ds: &GridDataset) -> Result<()> {
    ds.validate()?;
    let nc = definition(ds)?;
    crate::render::output::write_atomic_file(path, |tmp| {
        let mut w = FileWriter::open(tmp).map_err(invalid)?;
        w.set_def(&nc, Version::Classic, 0).map_err(invalid)?;
        for a in &ds.axes {
            w.write_var_f64(a.name, &a.nodes).map_err(invalid)?;
        }
        for v in &ds.variables {
            w.write_var_f64(&v.name, &v.values).map_err(invalid)?;
        }
        if let Some(s) = &ds.status {
            let codes: Vec<i8> = s.codes.iter().map(|&c| c as i8).collect();
            w.write_var_i8("status", &codes).map_err(invalid)?;
        }
        w.close().map_err(invalid)
    })
}
