//! `balance` and `measure`: a law's parameters fitted to sheets, and a
//! measured stress field judged in the SFS basis.

use super::*;
use shearfree::app::OrientationMode;

/// A Levenberg-Marquardt fit of free parameters, as the CLI's JSON text.
#[pyfunction]
#[pyo3(signature = (h, z, geometry_name, kind, source, label, data, params, orientation, mu, nu, pressure, height, rho_g, incline, fields, free, weights, scale, tol, max_evaluations, noise_draws))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn balance<'py>(
    py: Python<'py>,
    h: PyReadonlyArray1<'py, f64>,
    z: PyReadonlyArray1<'py, f64>,
    geometry_name: &str,
    kind: &str,
    source: &str,
    label: &str,
    data: Option<PyRef<'py, PySampled>>,
    params: Option<HashMap<String, f64>>,
    orientation: &str,
    mu: &str,
    nu: &str,
    pressure: &str,
    height: Option<f64>,
    rho_g: f64,
    incline: f64,
    fields: Option<(String, String, String)>,
    free: Vec<(String, f64, f64, f64)>,
    weights: (f64, f64, f64),
    scale: &str,
    tol: f64,
    max_evaluations: usize,
    noise_draws: usize,
) -> PyResult<(bool, String, Vec<crate::scene::NotePair>)> {
    use shearfree::studies::balance::{
        balance_scene as fit_balance, BalanceOptions, ResidualScale,
    };
    let g = geometry(geometry_name)?;
    let pts = points(&h, &z)?;
    let mut params = params_of(params);
    if free.is_empty() {
        return Err(PyValueError::new_err(
            "argument `free`: name at least one parameter to fit, {NAME: START}",
        ));
    }
    let free: Vec<FreeParameter> = free
        .into_iter()
        .map(|(name, start, lower, upper)| FreeParameter {
            name,
            start,
            lower,
            upper,
        })
        .collect();
    // The scene's rules (app): H given, else the data's top (with a
    // note), else the default; H and rho_g by name unless fitted.
    let data_top = data.as_deref().map(|d| d.foliation.field.range[1][1]);
    let (height, note) = shearfree::app::filling_height(height, data_top);
    let free_names: Vec<&str> = free.iter().map(|f| f.name.as_str()).collect();
    shearfree::app::add_law_names(&mut params, height, rho_g, &free_names).map_err(value_error)?;
    let notes = crate::scene::note_pairs(note.as_slice());
    let foliation = match data.as_deref() {
        Some(d) => FoliationInput::Given(FoliationSpec::Data(Box::new(d.foliation.clone()))),
        None => FoliationInput::Formula {
            kind: kind
                .parse::<shearfree::model::foliation::FoliationKind>()
                .map_err(value_error)?
                .name(),
            source,
            label,
        },
    };
    let stress = match &fields {
        Some((pp, p, tau)) => StressInput::Fields { pp, p, tau },
        None => StressInput::Law {
            law: LawFormulas { mu, nu, pressure },
            height,
        },
    };
    let orient = orientation_mode(orientation)? == OrientationMode::Auto;
    let scale = match scale {
        "absolute" => ResidualScale::Absolute,
        "stress" => ResidualScale::Stress,
        other => {
            return Err(PyValueError::new_err(format!(
                "argument `scale`: `{other}`; expected \"absolute\" or \"stress\""
            )))
        }
    };
    let options = BalanceOptions {
        weights: [weights.0, weights.1, weights.2],
        tolerance: tol,
        max_evaluations,
        scale,
        noise_draws,
        ..BalanceOptions::default()
    };
    let sc = ParametricScene::from_formulas(
        g,
        foliation,
        stress,
        body(rho_g, incline),
        &params,
        free,
        &pts,
        BuildOptions {
            orient,
            drop_unused: false,
        },
    )
    .map_err(value_error)?;
    let report = py
        .detach(|| fit_balance(&sc, &pts, &options))
        .map_err(value_error)?;
    let question = shearfree::studies::balance::question(fields.is_none().then_some(mu), &sc.free);
    let v = shearfree::render::json::balance_json(&report, &sc, &question).map_err(value_error)?;
    Ok((report.converged, v.to_string(), notes))
}

/// `measure` on flat columns: coordinates, omega and the six stress
/// components (in the order of `stress_columns`), as the CLI's JSON text
/// and per-point columns.
#[pyfunction]
#[pyo3(signature = (h, z, omega, stress, geometry_name, stress_sign, bins, binning, rho_g, incline, theta_range=None, stress_std=None, correlation_length=None, omega_std=None, data_model="spline"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn measure<'py>(
    py: Python<'py>,
    h: PyReadonlyArray1<'py, f64>,
    z: PyReadonlyArray1<'py, f64>,
    omega: PyReadonlyArray1<'py, f64>,
    stress: PyReadonlyArray1<'py, f64>,
    geometry_name: &str,
    stress_sign: &str,
    bins: usize,
    binning: &str,
    rho_g: f64,
    incline: f64,
    theta_range: Option<(f64, f64)>,
    stress_std: Option<PyReadonlyArray1<'py, f64>>,
    correlation_length: Option<f64>,
    omega_std: Option<PyReadonlyArray1<'py, f64>>,
    data_model: &str,
) -> PyResult<Bound<'py, PyDict>> {
    use shearfree::studies::measure::{
        correlated_nodes, measure as run, read_fields, stress_columns, Binning, MeasureOptions,
        StressSign,
    };
    let g = geometry(geometry_name)?;
    let (hs, zs) = coordinate_slices(&h, &z)?;
    let (w, s) = (omega.as_slice()?, stress.as_slice()?);
    if w.len() != hs.len() || s.len() != 6 * hs.len() {
        return Err(PyValueError::new_err(format!(
            "omega has {} values and the stress {} for {} points; the stress needs 6 per point (last axis)",
            w.len(),
            s.len(),
            hs.len()
        )));
    }
    let sign = match stress_sign {
        "compression" => StressSign::Compression,
        "tension" => StressSign::Tension,
        other => {
            return Err(PyValueError::new_err(format!(
                "argument `stress_sign`: `{other}`; expected \"compression\" or \"tension\""
            )))
        }
    };
    let binning = match binning {
        "equal-count" => Binning::EqualCount,
        "equal-width" => Binning::EqualWidth,
        other => {
            return Err(PyValueError::new_err(format!(
                "argument `binning`: `{other}`; expected \"equal-count\" or \"equal-width\""
            )))
        }
    };
    let errors = same_length(stress_std.as_ref(), s.len(), "stress_std", "the stress")?;
    let omega_errors = same_length(omega_std.as_ref(), w.len(), "omega_std", "omega")?;
    let cols = stress_columns(g);
    let mut table = measure_table(g, (hs, zs, w, s), errors, omega_errors);
    if let Some(l) = correlation_length {
        table.set_correlation_length(l).map_err(value_error)?;
    }
    let sheets = match data_model {
        "spline" => shearfree::studies::measure::SheetModel::Spline,
        "erfc" => shearfree::studies::measure::SheetModel::Erfc,
        other => {
            return Err(PyValueError::new_err(format!(
                "argument `data_model`: `{other}`; expected \"spline\" or \"erfc\""
            )))
        }
    };
    let opt = MeasureOptions {
        sheets,
        bins,
        binning,
        body: body(rho_g, incline),
        theta_range: theta_range.map(|(lo, hi)| [lo, hi]),
        ..MeasureOptions::default()
    };
    let rep = py
        .detach(|| {
            let fields = read_fields(
                &table,
                "arrays (flat index where a line is named)",
                g,
                None,
                cols,
                sign,
            )?;
            let opt = MeasureOptions {
                correlated_nodes: correlation_length
                    .map_or(1.0, |l| correlated_nodes(l, &fields.omega)),
                ..opt
            };
            run(&fields, &opt)
        })
        .map_err(value_error)?;
    measure_dict(py, &rep)
}

/// `arr` where given, checked to hold `len` values (`name` and `what` for
/// the message).
fn same_length<'a>(
    arr: Option<&'a PyReadonlyArray1<'_, f64>>,
    len: usize,
    name: &str,
    what: &str,
) -> PyResult<Option<&'a [f64]>> {
    let Some(e) = arr else { return Ok(None) };
    let e = e.as_slice()?;
    if e.len() != len {
        return Err(PyValueError::new_err(format!(
            "argument `{name}`: {} values where {what} has {len}",
            e.len()
        )));
    }
    Ok(Some(e))
}

/// The table `measure` reads: coordinates, omega, the six stress
/// components, and their errors where given.
fn measure_table(
    g: shearfree::model::geometry::Geometry,
    (hs, zs, w, s): (&[f64], &[f64], &[f64], &[f64]),
    errors: Option<&[f64]>,
    omega_errors: Option<&[f64]>,
) -> Table {
    let cols = shearfree::studies::measure::stress_columns(g);
    let [hn, zn] = g.coordinate_names();
    let mut names = vec![hn.to_string(), zn.to_string(), "omega".to_string()];
    names.extend(cols.iter().map(|c| c.to_string()));
    if errors.is_some() {
        names.extend(cols.iter().map(|c| format!("{c}_std")));
    }
    if omega_errors.is_some() {
        names.push("omega_std".to_string());
    }
    Table {
        correlation_length: None,
        names,
        rows: (0..hs.len())
            .map(|i| {
                let mut row = vec![hs[i], zs[i], w[i]];
                row.extend_from_slice(&s[6 * i..6 * i + 6]);
                if let Some(e) = errors {
                    row.extend_from_slice(&e[6 * i..6 * i + 6]);
                }
                if let Some(e) = omega_errors {
                    row.push(e[i]);
                }
                (i, row)
            })
            .collect(),
    }
}

/// `measure`'s report as the Python layer takes it: the JSON text and the
/// per-node columns.
fn measure_dict<'py>(
    py: Python<'py>,
    rep: &shearfree::studies::measure::MeasureReport,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(
        "json",
        shearfree::render::json::measure_json(rep).to_string(),
    )?;
    let out: Vec<Result<shearfree::studies::measure::MeasuredPoint, Undefined>> = rep
        .points
        .iter()
        .map(|p| p.outcome.as_result().copied())
        .collect();
    // The nodes in the order of the fit's grid (h major), with their coordinates.
    d.set_item(
        "h",
        rep.points
            .iter()
            .map(|p| p.coords[0])
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    d.set_item(
        "z",
        rep.points
            .iter()
            .map(|p| p.coords[1])
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    d.set_item("theta", column(&out, |v| v.theta).into_pyarray(py))?;
    d.set_item("theta_std", column(&out, |v| v.theta_std).into_pyarray(py))?;
    d.set_item("P", column(&out, |v| v.p).into_pyarray(py))?;
    d.set_item("mu", column(&out, |v| v.mu).into_pyarray(py))?;
    d.set_item("mu_std", column(&out, |v| v.mu_std).into_pyarray(py))?;
    d.set_item("nu", column(&out, |v| v.nu).into_pyarray(py))?;
    d.set_item("nu_std", column(&out, |v| v.nu_std).into_pyarray(py))?;
    d.set_item(
        "departures",
        columns(&out, |v| v.departures).into_pyarray(py),
    )?;
    d.set_item(
        "departures_std",
        columns(&out, |v| v.departures_std).into_pyarray(py),
    )?;
    let (status, reasons) = statuses(&out);
    d.set_item("status", status.into_pyarray(py))?;
    d.set_item("reasons", reasons)?;
    Ok(d)
}
