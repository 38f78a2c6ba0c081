//! `forward`: the sheets a friction law predicts (`studies::forward`), at
//! flat points, with the residual of eq. (18) of those sheets with their
//! own law.

use super::{column, columns, coordinate_slices, geometry, params_of, statuses, value_error};
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use shearfree::error::{Error, Undefined};
use shearfree::expr::Expr;
use shearfree::kernel::residual::{run_residual, ResidualValues};
use shearfree::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use shearfree::model::geometry::Geometry;
use shearfree::studies::forward::{Forward, ForwardOptions};
use std::collections::HashMap;

/// theta, kappa1, kappa3, R, |R| and the status at the points, with the
/// law's q, the boundary height and the width exponent near the bottom.
#[pyfunction]
#[pyo3(signature = (h, z, mu, geometry_name, height, rs, start, params))]
#[allow(clippy::too_many_arguments)]
pub fn forward<'py>(
    py: Python<'py>,
    h: PyReadonlyArray1<'py, f64>,
    z: PyReadonlyArray1<'py, f64>,
    mu: &str,
    geometry_name: &str,
    height: f64,
    rs: Option<f64>,
    start: f64,
    params: Option<HashMap<String, f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let g = geometry(geometry_name)?;
    let (a, b) = coordinate_slices(&h, &z)?;
    let pts: Vec<[f64; 2]> = a.iter().zip(b).map(|(&x, &y)| [x, y]).collect();
    let params = params_of(params);
    let law = Expr::parse(mu, &["theta"], &params).map_err(|source| {
        value_error(Error::Formula {
            quantity: "mu",
            source,
        })
    })?;
    let rs = rs.unwrap_or(if g == Geometry::Axisymmetric {
        1.0
    } else {
        0.0
    });
    let opt = ForwardOptions {
        geometry: g,
        height,
        rs,
        start,
        ..ForwardOptions::default()
    };
    let constitutive = Constitutive::from_formulas(
        g,
        LawFormulas {
            mu,
            nu: "1",
            pressure: "hydrostatic",
        },
        height,
        BodyForce {
            rho_g: 1.0,
            incline: 0.0,
        },
        &params,
    )
    .map_err(value_error)?;
    let (fwd, rep, alpha) = py
        .detach(|| -> Result<_, Error> {
            let fwd = Forward::new(law, &opt)?;
            let rep = run_residual(g, &fwd, &constitutive, &pts);
            let alpha = fwd.width_exponent();
            Ok((fwd, rep, alpha))
        })
        .map_err(value_error)?;
    let out: Vec<Result<ResidualValues, Undefined>> = rep
        .points
        .iter()
        .map(|p| p.outcome.as_result().copied())
        .collect();
    if out.len() != pts.len() {
        return Err(PyValueError::new_err("forward: a point was lost"));
    }
    let d = PyDict::new(py);
    d.set_item("theta", column(&out, |v| v.theta).into_pyarray(py))?;
    d.set_item("kappa1", column(&out, |v| v.kappa1).into_pyarray(py))?;
    d.set_item("kappa3", column(&out, |v| v.kappa3).into_pyarray(py))?;
    d.set_item("R", columns(&out, |v| v.residual).into_pyarray(py))?;
    d.set_item("norm", column(&out, |v| v.norm).into_pyarray(py))?;
    let (status, reasons) = statuses(&out);
    d.set_item("status", status.into_pyarray(py))?;
    d.set_item("reasons", reasons)?;
    d.set_item("q", fwd.q())?;
    d.set_item("start_height", fwd.start_height())?;
    d.set_item("width_exponent", alpha.map(|a| a.0))?;
    Ok(d)
}
