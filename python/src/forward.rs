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
            quantity: shearfree::Quantity::Mu,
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

/// The law's centre of the zone (least torque) at one filling height: the
/// open band or the dome, as `LawSelection::report` writes it (JSON text),
/// with `transition` the height where the branches switch.
#[pyfunction]
#[pyo3(signature = (mu, height, rs, params, transition))]
pub fn centre(
    py: Python<'_>,
    mu: &str,
    height: f64,
    rs: f64,
    params: Option<HashMap<String, f64>>,
    transition: bool,
) -> PyResult<String> {
    use shearfree::studies::centre::{self, AngleLaw};
    use shearfree::studies::unger::{UngerError, UngerOptions};
    let params = params_of(params);
    let law = Expr::parse(mu, &["theta"], &params).map_err(|source| {
        value_error(Error::Formula {
            quantity: shearfree::Quantity::Mu,
            source,
        })
    })?;
    let law = AngleLaw::new(law, vec![]).map_err(value_error)?;
    let opt = UngerOptions::default();
    let (sel, switch) = py.detach(|| {
        let sel = centre::select(&law, height, rs, &opt);
        let switch = transition.then(|| centre::transition(&law, rs, &opt));
        (sel, switch)
    });
    let sel = sel.map_err(|e| match e {
        UngerError::Input(e) => value_error(e),
        other => PyValueError::new_err(other.to_string()),
    })?;
    let mut v = sel.report();
    if let Some(t) = &switch {
        v["transition"] = centre::transition_report(t);
    }
    Ok(v.to_string())
}

/// The law's free parameters fitted so that its centre meets the target:
/// `fenistein`, or surface radii (`H`, `rc`, optional `rc_std`, in units of
/// Rs), or a centre inside one cell (`z`, `rc`, optional `rc_std`, with
/// `height` and `rs`).
#[pyfunction]
#[pyo3(signature = (mu, free, target, abscissa, rc, rc_std, height, rs, params))]
#[allow(clippy::too_many_arguments)]
pub fn fit_centre<'py>(
    py: Python<'py>,
    mu: &str,
    free: Vec<(String, f64)>,
    target: &str,
    abscissa: Option<Vec<f64>>,
    rc: Option<Vec<f64>>,
    rc_std: Option<Vec<f64>>,
    height: f64,
    rs: f64,
    params: Option<HashMap<String, f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    use shearfree::studies::centre::AngleLaw;
    use shearfree::studies::rc_fit::{fenistein_target, fit_centre, RcTarget};
    use shearfree::studies::unger::UngerOptions;
    let mut params = params_of(params);
    let names: Vec<String> = free.iter().map(|f| f.0.clone()).collect();
    for n in &names {
        params.remove(n);
    }
    let mut vars = vec!["theta"];
    vars.extend(names.iter().map(String::as_str));
    let e = Expr::parse(mu, &vars, &params).map_err(|source| {
        value_error(Error::Formula {
            quantity: shearfree::Quantity::Mu,
            source,
        })
    })?;
    let starts: Vec<f64> = free.iter().map(|f| f.1).collect();
    let law = AngleLaw::new(e, starts.clone()).map_err(value_error)?;
    let need = |v: Option<Vec<f64>>| {
        v.ok_or_else(|| PyValueError::new_err("centre positions need the heights and rc"))
    };
    let t = match target {
        "fenistein" => fenistein_target(),
        "surface" => RcTarget::Surface {
            ratios: need(abscissa)?,
            rc: need(rc)?,
            std: rc_std,
        },
        "curve" => RcTarget::Curve {
            height,
            rs,
            z: need(abscissa)?,
            rc: need(rc)?,
            std: rc_std,
        },
        other => {
            return Err(PyValueError::new_err(format!(
                "centre target `{other}`: expected fenistein, surface or curve"
            )))
        }
    };
    let f = py
        .detach(|| fit_centre(&law, &names, &starts, &t, &UngerOptions::default()))
        .map_err(value_error)?;
    let d = PyDict::new(py);
    let ps = PyDict::new(py);
    for p in &f.parameters {
        let one = PyDict::new(py);
        one.set_item("value", p.value)?;
        one.set_item("std", p.std)?;
        ps.set_item(&p.name, one)?;
    }
    d.set_item("parameters", ps)?;
    d.set_item("predicted", f.predicted.clone().into_pyarray(py))?;
    d.set_item("rms", f.rms)?;
    d.set_item("max_misfit", f.max_misfit)?;
    d.set_item("chi2_per_dof", f.chi2_per_dof)?;
    d.set_item("p_value", f.p_value)?;
    d.set_item("dof", f.dof)?;
    d.set_item(
        "errors_from",
        if f.errors_from_misfit {
            "misfit"
        } else {
            "given errors"
        },
    )?;
    d.set_item("q", f.q.to_vec())?;
    d.set_item("alpha", f.alpha.to_vec())?;
    d.set_item("converged", f.converged)?;
    Ok(d)
}

/// The width exponent of measured widths W(z) (`studies::width_exponent`)
/// as its report's JSON text, and with `centre_alpha` ([value, std])
/// whether it agrees with it.
#[pyfunction]
#[pyo3(signature = (z, w, w_std, centre_alpha))]
pub fn width_exponent(
    py: Python<'_>,
    z: Vec<f64>,
    w: Vec<f64>,
    w_std: Option<Vec<f64>>,
    centre_alpha: Option<(f64, f64)>,
) -> PyResult<String> {
    use shearfree::studies::width_exponent::fit_width_exponent;
    let f = py
        .detach(|| fit_width_exponent(&z, &w, w_std.as_deref()))
        .map_err(value_error)?;
    let mut v = f.report();
    if let Some((a, s)) = centre_alpha {
        v["one_q_explains_both"] = serde_json::json!(f.agrees_with([a, s]));
    }
    Ok(v.to_string())
}
