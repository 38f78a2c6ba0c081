//! Legacy VTK files (binary, big-endian, as the format requires) of a
//! [`GridDataset`], written by the `vtkio` crate: a `RECTILINEAR_GRID` in
//! the plane y = 0, with x the horizontal coordinate (x or r) and z the
//! height, so that ParaView shows the cell's cross-section upright.
//!
//! Every variable is a point array of the same name, and `status` (0 where
//! defined) too, all in one `FIELD` block (legacy readers take every array
//! of it). Where the dataset has `theta`, the frame vectors
//! `e1 = (sin theta, 0, cos theta)` (along the sheets, in the plane; the
//! active `VECTORS`) and `e3 = (-cos theta, 0, sin theta)` (across them) are
//! point arrays too, so glyphs or streamlines of e1 draw the shear-free sheets
//! (conventions.md: e1 = sin(theta) e_h + cos(theta) e_z).

use crate::error::{Error, Result};
use crate::render::dataset::GridDataset;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, Coordinates, DataSet, Extent, FieldArray, Piece,
    RectilinearGridPiece, Version, Vtk,
};

/// The values of node (i, j) in VTK's order (x fastest, then z), from the
/// dataset's (h index first, z fastest).
fn vtk_order(values: &[f64], [nh, nz]: [usize; 2]) -> Vec<f64> {
    let mut out = Vec::with_capacity(nh * nz);
    for j in 0..nz {
        for i in 0..nh {
            out.push(values[i * nz + j]);
        }
    }
    out
}

/// The frame vectors e1 and e3 at the nodes (VTK order), from theta; zero
/// where theta is undefined.
fn frame_vectors(theta: &[f64]) -> [Vec<f64>; 2] {
    let mut e1 = Vec::with_capacity(3 * theta.len());
    let mut e3 = Vec::with_capacity(3 * theta.len());
    for &t in theta {
        // Zero where theta is undefined: glyphs vanish, streamlines stop.
        let (s, c) = if t.is_finite() {
            t.sin_cos()
        } else {
            (0.0, 0.0)
        };
        e1.extend([s, 0.0, c]);
        e3.extend([-c, 0.0, s]);
    }
    [e1, e3]
}

/// The VTK model of `ds`.
pub fn dataset_vtk(ds: &GridDataset) -> Result<Vtk> {
    ds.validate()?;
    let shape = ds.shape();
    // One FIELD block of every variable: legacy readers take all of its
    // arrays (of several SCALARS blocks they read only the first).
    let scalar = |name: &str, values: Vec<f64>| FieldArray {
        name: name.to_string(),
        elem: 1,
        data: values.into(),
    };
    let mut arrays: Vec<FieldArray> = ds
        .variables
        .iter()
        .map(|v| scalar(&v.name, vtk_order(&v.values, shape)))
        .collect();
    if let Some(s) = &ds.status {
        let codes: Vec<f64> = s.codes.iter().map(|&c| f64::from(c)).collect();
        arrays.push(scalar("status", vtk_order(&codes, shape)));
    }
    let mut point = Vec::new();
    if let Some(theta) = ds.variable("theta") {
        let [e1, e3] = frame_vectors(&vtk_order(&theta.values, shape));
        // e1 as the active vectors (glyphs and streamlines take it at once).
        point.push(Attribute::vectors("e1").with_data(e1));
        arrays.push(FieldArray {
            name: "e3".into(),
            elem: 3,
            data: e3.into(),
        });
    }
    point.push(Attribute::Field {
        name: "FieldData".into(),
        data_array: arrays,
    });
    let dims = [shape[0], 1, shape[1]].map(|n| n as u32);
    let piece = RectilinearGridPiece {
        extent: Extent::Dims(dims),
        coords: Coordinates {
            x: ds.axes[0].nodes.clone().into(),
            y: vec![0.0f64].into(),
            z: ds.axes[1].nodes.clone().into(),
        },
        data: Attributes {
            point,
            cell: Vec::new(),
        },
    };
    let title = format!(
        "shearfree {}: {} scene, {} = horizontal, lengths in {}",
        ds.title,
        ds.geometry,
        ds.axes[0].name,
        ds.units.length_symbol()
    );
    Ok(Vtk {
        version: Version::new_legacy(3, 0),
        // The legacy header line holds at most 256 characters.
        title: title.chars().take(255).collect(),
        byte_order: ByteOrder::BigEndian,
        data: DataSet::RectilinearGrid {
            extent: Extent::Dims(dims),
            meta: None,
            pieces: vec![Piece::Inline(Box::new(piece))],
        },
        file_path: None,
    })
}

/// Write `ds` to `path` as a legacy binary VTK file, atomically.
pub fn write_vtk(path: &std::path::Path, ds: &GridDataset) -> Result<()> {
    let vtk = dataset_vtk(ds)?;
    let mut bytes = Vec::new();
    vtk.write_legacy(&mut bytes)
        .map_err(|e| Error::Invalid(format!("writing the VTK file: {e}")))?;
    crate::render::output::write_atomic(path, &bytes)
}
