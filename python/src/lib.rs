//! `shearfree._native`: the Rust side of the Python package.
//!
//! Every function here takes flat, contiguous float64 arrays of equal length
//! (the Python layer in `shearfree/__init__.py` broadcasts, copies
//! non-contiguous input and reshapes the results), releases the GIL while it
//! computes (`Python::detach`), evaluates in parallel through the library's
//! batch calls, and returns a dict of flat numpy arrays owned by numpy (the
//! Rust vectors are handed over, not copied).
//!
//! Errors: the library's `Error` becomes `ValueError` with the library's
//! message, with the Python argument that gave the value in front (the
//! library names the quantity, this layer the keyword: ripgrep's rule).
//! A point where the frame is undefined is not an error: its `status` is
//! the code of `Undefined::code` and its reason is listed.

use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use shearfree::error::{Error, Undefined};
use shearfree::expr::Params;
use shearfree::kernel::batch::{frame_into, residual_into};
use shearfree::kernel::check::run_check;
use shearfree::kernel::frame::ShearFreeFrame;
use shearfree::kernel::residual::ResidualValues;
use shearfree::kernel::uncertainty::{frame_std, residual_std};
use shearfree::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use shearfree::model::foliation::{FoliationSpec, Orientation, Oriented};
use shearfree::model::geometry::Geometry;
use shearfree::model::parametric::{
    BuildOptions, FoliationInput, FreeParameter, ParametricScene, StressInput,
};
use shearfree::model::sampled::{SampledField, SampledFoliation};
use shearfree::model::stress::FormulaStress;
use shearfree::model::table::Table;
use shearfree::numerics::pspline::{Criterion, PSplineOptions};
use std::collections::HashMap;

/// The Python keyword that gives a quantity, for error messages.
fn keyword_for(quantity: &str) -> Option<&'static str> {
    Some(match quantity {
        "omega" => "omega",
        "theta" => "theta",
        "family" => "family",
        "label" => "label",
        "mu" => "mu",
        "nu" => "nu",
        "pressure" => "pressure",
        "P'" => "pp",
        "P" => "p",
        "tau" => "tau",
        "height" => "height",
        "rho_g" => "rho_g",
        "incline" => "incline",
        "rs" => "rs",
        "inner radius" => "inner_radius",
        "outer radius" => "outer_radius",
        "tol" | "tolerance" => "tol",
        "point" | "points" => "r, z",
        "parameter" => "params",
        "free parameter" | "free parameters" => "free",
        "bound" => "bounds",
        "weights" => "weights",
        "data" => "omega samples",
        "smoothing" => "smoothing",
        "spline segments along h" | "spline segments along z" => "segments",
        _ => return None,
    })
}

/// The library error as a `ValueError`, with the keyword in front and, for
/// an unknown name in a formula, how to give it a value.
fn value_error(e: Error) -> PyErr {
    let hint = e
        .unknown_name()
        .map(|n| format!("\n  (give `{n}` a value with params={{\"{n}\": VALUE}})"));
    let e = match &e {
        Error::Context { .. } => e,
        _ => match e.quantity().and_then(keyword_for) {
            Some(k) => e.context(format!("argument `{k}`")),
            None => e,
        },
    };
    PyValueError::new_err(format!("{e}{}", hint.unwrap_or_default()))
}

fn geometry(name: &str) -> PyResult<Geometry> {
    match name {
        "axisymmetric" => Ok(Geometry::Axisymmetric),
        "planar" => Ok(Geometry::Planar),
        other => Err(PyValueError::new_err(format!(
            "argument `geometry`: `{other}` is not a scene; expected \"axisymmetric\" or \"planar\""
        ))),
    }
}

/// The points (h, z) of two flat arrays of equal length.
fn points(h: &PyReadonlyArray1<'_, f64>, z: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<[f64; 2]>> {
    let (h, z) = (h.as_slice()?, z.as_slice()?);
    if h.len() != z.len() {
        return Err(PyValueError::new_err(format!(
            "the coordinate arrays have {} and {} points; they must have the same number",
            h.len(),
            z.len()
        )));
    }
    Ok(h.iter().zip(z).map(|(&a, &b)| [a, b]).collect())
}

/// A fitted field as Python sees it: `shearfree.fit` returns one, and every
/// function takes it as `data=`.
#[pyclass(name = "SampledFoliation", module = "shearfree._native", frozen)]
struct PySampled {
    foliation: SampledFoliation,
    criterion: &'static str,
}

#[pymethods]
impl PySampled {
    /// The scene of the data: "axisymmetric" or "planar".
    #[getter]
    fn geometry(&self) -> String {
        self.foliation.field.geometry.to_string()
    }

    /// The smoothing model: "spline" (a tensor-product P-spline).
    #[getter]
    fn model(&self) -> &'static str {
        "spline"
    }

    /// How the smoothing was chosen: "gcv", "reml" or "given".
    #[getter]
    fn criterion(&self) -> &'static str {
        self.criterion
    }

    /// The smoothing parameters (lambda_h, lambda_z).
    #[getter]
    fn smoothing(&self) -> (f64, f64) {
        let l = self.foliation.field.spline().lambda;
        (l[0], l[1])
    }

    /// The estimated standard deviation of the noise of omega.
    #[getter]
    fn noise_std(&self) -> f64 {
        self.foliation.field.spline().noise
    }

    /// Effective degrees of freedom of the fit.
    #[getter]
    fn edf(&self) -> f64 {
        self.foliation.field.spline().edf
    }

    /// Spline segments (along h, along z).
    #[getter]
    fn segments(&self) -> (usize, usize) {
        let s = self.foliation.field.spline().segments();
        (s[0], s[1])
    }

    /// Grid lines of the samples (along h, along z).
    #[getter]
    fn grid(&self) -> (usize, usize) {
        let g = self.foliation.field.grid;
        (g[0], g[1])
    }

    /// The rectangle the data cover, ((h0, h1), (z0, z1)).
    #[getter]
    fn range(&self) -> ((f64, f64), (f64, f64)) {
        let [[a, b], [c, d]] = self.foliation.field.range;
        ((a, b), (c, d))
    }

    /// The band along each edge where the fit is not trusted (h, z).
    #[getter]
    fn edge_margin(&self) -> (f64, f64) {
        let m = self.foliation.field.edge_margin();
        (m[0], m[1])
    }

    /// |grad omega| must exceed this many of its standard deviations.
    #[getter]
    fn noise_gate(&self) -> f64 {
        self.foliation.noise_gate
    }

    /// Whether the smoothing search stopped at the edge of its range.
    #[getter]
    fn smoothing_at_search_edge(&self) -> bool {
        self.foliation.field.spline().smoothing_at_search_edge
    }

    /// The fitted omega and its standard deviation at flat points.
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        h: PyReadonlyArray1<'py, f64>,
        z: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let pts = points(&h, &z)?;
        let field = &self.foliation.field;
        let (value, std): (Vec<f64>, Vec<f64>) = py.detach(|| {
            pts.par_iter()
                .map(|p| {
                    if field.contains(p[0], p[1]) {
                        let (v, ..) = field.jet(p[0], p[1]);
                        let [s] =
                            field
                                .spline()
                                .noise_std(p[0], p[1], &[[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]]);
                        (v, s)
                    } else {
                        (f64::NAN, f64::NAN)
                    }
                })
                .unzip()
        });
        let d = PyDict::new(py);
        d.set_item("omega", value.into_pyarray(py))?;
        d.set_item("omega_std", std.into_pyarray(py))?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let f = &self.foliation.field;
        let s = f.spline();
        format!(
            "SampledFoliation(model='spline', geometry='{}', grid={}x{}, segments={}x{}, smoothing=({:.3e}, {:.3e}) by {}, edf={:.1}, noise_std={:.3e}, source='{}')",
            f.geometry,
            f.grid[0],
            f.grid[1],
            s.segments()[0],
            s.segments()[1],
            s.lambda[0],
            s.lambda[1],
            self.criterion,
            s.edf,
            s.noise,
            f.source
        )
    }
}

/// Fit a P-spline to grid samples of omega given as flat columns.
#[pyfunction]
#[pyo3(signature = (h, z, omega, geometry_name, smoothing=None, segments=None, criterion="gcv", noise_gate=3.0))]
#[allow(clippy::too_many_arguments)]
fn fit(
    py: Python<'_>,
    h: PyReadonlyArray1<'_, f64>,
    z: PyReadonlyArray1<'_, f64>,
    omega: PyReadonlyArray1<'_, f64>,
    geometry_name: &str,
    smoothing: Option<(f64, f64)>,
    segments: Option<(usize, usize)>,
    criterion: &str,
    noise_gate: f64,
) -> PyResult<PySampled> {
    let g = geometry(geometry_name)?;
    let pts = points(&h, &z)?;
    let w = omega.as_slice()?;
    if w.len() != pts.len() {
        return Err(PyValueError::new_err(format!(
            "omega has {} values for {} points",
            w.len(),
            pts.len()
        )));
    }
    let mut opt = PSplineOptions::default();
    let mut label = "gcv";
    match criterion {
        "gcv" => {}
        "reml" => {
            opt.criterion = Criterion::Reml;
            label = "reml";
        }
        other => {
            return Err(PyValueError::new_err(format!(
                "argument `criterion`: `{other}`; expected \"gcv\" or \"reml\""
            )))
        }
    }
    if let Some((a, b)) = smoothing {
        if !(a.is_finite() && b.is_finite() && a > 0.0 && b > 0.0) {
            return Err(PyValueError::new_err(format!(
                "argument `smoothing`: ({a}, {b}); both lambdas must be positive and finite"
            )));
        }
        opt.smoothing = Some([a, b]);
        label = "given";
    }
    if let Some((a, b)) = segments {
        if !((1..=120).contains(&a) && (1..=120).contains(&b)) {
            return Err(PyValueError::new_err(format!(
                "argument `segments`: ({a}, {b}); expected whole numbers in 1..=120"
            )));
        }
        opt.segments = Some([a, b]);
    }
    if !(noise_gate.is_finite() && noise_gate >= 0.0) {
        return Err(PyValueError::new_err(format!(
            "argument `noise_gate`: {noise_gate}; must be a finite number >= 0"
        )));
    }
    let [hn, zn] = g.coordinate_names();
    // The samples as a table, so that the checks of data files (NaN rows,
    // duplicates, scattered points, constant omega) apply; "lines" are the
    // flat indices of the input, 0-based.
    let table = Table {
        names: vec![hn.to_string(), zn.to_string(), "omega".to_string()],
        rows: pts
            .iter()
            .zip(w)
            .enumerate()
            .map(|(i, (p, &v))| (i, vec![p[0], p[1], v]))
            .collect(),
    };
    let fol = py.detach(|| {
        let mut samples = table.grid_samples(g, None)?;
        samples.source = "omega from arrays".to_string();
        SampledField::fit(&samples, &opt).map(SampledFoliation::new)
    });
    let mut foliation =
        fol.map_err(|e| value_error(e.context("the samples (flat index where a line is named)")))?;
    foliation.noise_gate = noise_gate;
    Ok(PySampled {
        foliation,
        criterion: label,
    })
}

/// The foliation arguments of every function.
struct FoliationArgs<'a> {
    kind: &'a str,
    source: &'a str,
    label: &'a str,
    data: Option<&'a PySampled>,
}

fn params_of(params: Option<HashMap<String, f64>>) -> Params {
    params.unwrap_or_default().into_iter().collect()
}

/// The formula's foliation (or the fitted one), oriented over the points.
fn foliation(
    g: Geometry,
    f: &FoliationArgs<'_>,
    params: &Params,
    pts: &[[f64; 2]],
    orientation: &str,
) -> PyResult<(Oriented<FoliationSpec>, Orientation)> {
    let spec = match f.data {
        Some(d) => {
            if d.foliation.field.geometry != g {
                return Err(PyValueError::new_err(format!(
                    "argument `data`: the samples were fitted in the {} scene, not the {g} one",
                    d.foliation.field.geometry
                )));
            }
            FoliationSpec::Data(Box::new(d.foliation.clone()))
        }
        None => FoliationSpec::from_formula(f.kind, f.source, g, f.label, params)
            .map_err(value_error)?,
    };
    Ok(match orientation {
        "auto" => Oriented::auto(spec, pts),
        "as-given" | "as_given" => Oriented::as_given(spec, pts),
        other => {
            return Err(PyValueError::new_err(format!(
                "argument `orientation`: `{other}`; expected \"auto\" or \"as-given\""
            )))
        }
    })
}

fn orientation_dict<'py>(py: Python<'py>, o: &Orientation) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    // The keys of the command line's JSON.
    d.set_item("flipped", o.flip)?;
    d.set_item(
        "e3",
        if o.flip {
            "-grad omega (theta + pi)"
        } else {
            "as given"
        },
    )?;
    d.set_item("defined_points", o.defined)?;
    d.set_item("cos_theta_negative", o.backwards_after)?;
    Ok(d)
}

/// Status codes and the reasons of the undefined points, (flat index, text).
fn statuses<T>(out: &[Result<T, Undefined>]) -> (Vec<u8>, Vec<(usize, String)>) {
    let status = out
        .iter()
        .map(|o| o.as_ref().err().map_or(0, Undefined::code))
        .collect();
    let reasons = out
        .iter()
        .enumerate()
        .filter_map(|(i, o)| o.as_ref().err().map(|e| (i, e.to_string())))
        .collect();
    (status, reasons)
}

/// A flat column of one number per point, NaN where undefined.
fn column<T>(out: &[Result<T, Undefined>], f: impl Fn(&T) -> f64 + Sync) -> Vec<f64>
where
    T: Sync,
{
    out.par_iter()
        .map(|o| o.as_ref().map_or(f64::NAN, &f))
        .collect()
}

/// `n` numbers per point, flattened, NaN where undefined.
fn columns<T, const N: usize>(
    out: &[Result<T, Undefined>],
    f: impl Fn(&T) -> [f64; N] + Sync,
) -> Vec<f64>
where
    T: Sync,
{
    out.par_iter()
        .flat_map_iter(|o| o.as_ref().map_or([f64::NAN; N], &f))
        .collect()
}

fn flatten27(c: &[[[f64; 3]; 3]; 3]) -> [f64; 27] {
    let mut out = [0.0; 27];
    for (k, v) in c.iter().flatten().flatten().enumerate() {
        out[k] = *v;
    }
    out
}

/// The SFS frame at flat points.
#[pyfunction]
#[pyo3(signature = (h, z, geometry_name, kind, source, label, data, params, orientation))]
#[allow(clippy::too_many_arguments)]
fn frame<'py>(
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
) -> PyResult<Bound<'py, PyDict>> {
    let g = geometry(geometry_name)?;
    let pts = points(&h, &z)?;
    let params = params_of(params);
    let args = FoliationArgs {
        kind,
        source,
        label,
        data: data.as_deref(),
    };
    let (fol, found) = foliation(g, &args, &params, &pts, orientation)?;
    let mut out: Vec<Result<ShearFreeFrame, Undefined>> =
        vec![Err(Undefined::DegenerateGradient); pts.len()];
    let stds = py.detach(|| -> Result<_, Error> {
        frame_into(g, &fol, &pts, &mut out)?;
        Ok(match &fol.inner {
            FoliationSpec::Data(d) => Some(
                pts.par_iter()
                    .map(|p| frame_std(d, p[0], p[1]))
                    .collect::<Vec<_>>(),
            ),
            _ => None,
        })
    });
    let stds = stds.map_err(value_error)?;
    let d = PyDict::new(py);
    d.set_item("theta", column(&out, |f| f.theta).into_pyarray(py))?;
    d.set_item("kappa1", column(&out, |f| f.kappa1).into_pyarray(py))?;
    d.set_item("kappa3", column(&out, |f| f.kappa3).into_pyarray(py))?;
    for (k, name) in ["e1", "e2", "e3"].iter().enumerate() {
        d.set_item(*name, columns(&out, |f| f.e[k]).into_pyarray(py))?;
    }
    d.set_item(
        "connection",
        columns(&out, |f| flatten27(&f.connection)).into_pyarray(py),
    )?;
    if let Some(s) = &stds {
        d.set_item("theta_std", column(s, |b| b.theta).into_pyarray(py))?;
        d.set_item("kappa1_std", column(s, |b| b.kappa1).into_pyarray(py))?;
        d.set_item("kappa3_std", column(s, |b| b.kappa3).into_pyarray(py))?;
    }
    let (status, reasons) = statuses(&out);
    d.set_item("status", status.into_pyarray(py))?;
    d.set_item("reasons", reasons)?;
    d.set_item("orientation", orientation_dict(py, &found)?)?;
    Ok(d)
}

/// Checks of the scene numbers with the keyword named.
fn body(rho_g: f64, incline: f64) -> BodyForce {
    BodyForce { rho_g, incline }
}

/// R = div(sigma) - F at flat points for a constitutive law.
#[pyfunction]
#[pyo3(signature = (h, z, geometry_name, kind, source, label, data, params, orientation, mu, nu, pressure, height, rho_g, incline))]
#[allow(clippy::too_many_arguments)]
fn residual<'py>(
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
    height: f64,
    rho_g: f64,
    incline: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let g = geometry(geometry_name)?;
    let pts = points(&h, &z)?;
    let params = params_of(params);
    let args = FoliationArgs {
        kind,
        source,
        label,
        data: data.as_deref(),
    };
    let (fol, found) = foliation(g, &args, &params, &pts, orientation)?;
    let law = Constitutive::from_formulas(
        g,
        LawFormulas { mu, nu, pressure },
        height,
        body(rho_g, incline),
        &params,
    )
    .map_err(value_error)?;
    let mut out: Vec<Result<ResidualValues, Undefined>> =
        vec![Err(Undefined::DegenerateGradient); pts.len()];
    let bars = py.detach(|| -> Result<_, Error> {
        residual_into(g, &fol, &law, law.body, &pts, &mut out)?;
        Ok(match &fol.inner {
            FoliationSpec::Data(d) => Some(
                pts.par_iter()
                    .map(|p| {
                        let r = residual_std(d, fol.flip, &law, law.body, g, p[0], p[1])?;
                        Ok((r, frame_std(d, p[0], p[1])?))
                    })
                    .collect::<Vec<_>>(),
            ),
            _ => None,
        })
    });
    let bars = bars.map_err(value_error)?;
    let d = PyDict::new(py);
    d.set_item("R", columns(&out, |v| v.residual).into_pyarray(py))?;
    d.set_item("norm", column(&out, |v| v.norm).into_pyarray(py))?;
    d.set_item("theta", column(&out, |v| v.theta).into_pyarray(py))?;
    d.set_item("kappa1", column(&out, |v| v.kappa1).into_pyarray(py))?;
    d.set_item("kappa3", column(&out, |v| v.kappa3).into_pyarray(py))?;
    d.set_item("P_prime", column(&out, |v| v.stress[0]).into_pyarray(py))?;
    d.set_item("P", column(&out, |v| v.stress[1]).into_pyarray(py))?;
    d.set_item("tau", column(&out, |v| v.stress[2]).into_pyarray(py))?;
    if let Some(b) = &bars {
        d.set_item("R_std", columns(b, |s| s.0).into_pyarray(py))?;
        d.set_item("theta_std", column(b, |s| s.1.theta).into_pyarray(py))?;
        d.set_item("kappa1_std", column(b, |s| s.1.kappa1).into_pyarray(py))?;
        d.set_item("kappa3_std", column(b, |s| s.1.kappa3).into_pyarray(py))?;
    }
    let (status, reasons) = statuses(&out);
    d.set_item("status", status.into_pyarray(py))?;
    d.set_item("reasons", reasons)?;
    d.set_item("orientation", orientation_dict(py, &found)?)?;
    Ok(d)
}

/// eq. (18) against the moving-frame formula and the Cartesian divergence.
#[pyfunction]
#[pyo3(signature = (h, z, geometry_name, kind, source, label, data, params, orientation, pp, p, tau, tol))]
#[allow(clippy::too_many_arguments)]
fn check<'py>(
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
    pp: Option<&str>,
    p: Option<&str>,
    tau: Option<&str>,
    tol: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let g = geometry(geometry_name)?;
    let pts = points(&h, &z)?;
    let params = params_of(params);
    let args = FoliationArgs {
        kind,
        source,
        label,
        data: data.as_deref(),
    };
    let (fol, found) = foliation(g, &args, &params, &pts, orientation)?;
    let stress = FormulaStress::from_formulas(g, pp, p, tau, &params).map_err(value_error)?;
    let report = py
        .detach(|| run_check(g, &fol, &stress, &pts, tol))
        .map_err(value_error)?;
    let out: Vec<Result<&shearfree::kernel::check::PointValues, Undefined>> = report
        .points
        .iter()
        .map(|pc| match &pc.outcome {
            shearfree::kernel::outcome::Outcome::Ok(v) => Ok(&**v),
            shearfree::kernel::outcome::Outcome::Undefined { detail, .. } => Err(*detail),
        })
        .collect();
    let d = PyDict::new(py);
    d.set_item(
        "div_closed_form",
        columns(&out, |v| v.div_closed_form).into_pyarray(py),
    )?;
    d.set_item("div_frame", columns(&out, |v| v.div_frame).into_pyarray(py))?;
    d.set_item(
        "div_cartesian",
        columns(&out, |v| v.div_cartesian).into_pyarray(py),
    )?;
    d.set_item(
        "abs_disagreement",
        column(&out, |v| v.abs_disagreement).into_pyarray(py),
    )?;
    d.set_item(
        "rel_disagreement",
        column(&out, |v| v.rel_disagreement).into_pyarray(py),
    )?;
    d.set_item(
        "rel_by_component",
        columns(&out, |v| v.rel_by_component).into_pyarray(py),
    )?;
    d.set_item(
        "digits_lost",
        columns(&out, |v| v.digits_lost).into_pyarray(py),
    )?;
    let ill: Vec<bool> = out
        .iter()
        .map(|o| o.as_ref().is_ok_and(|v| v.ill_conditioned))
        .collect();
    d.set_item("ill_conditioned", ill.into_pyarray(py))?;
    d.set_item("theta", column(&out, |v| v.theta).into_pyarray(py))?;
    d.set_item("kappa1", column(&out, |v| v.kappa1).into_pyarray(py))?;
    d.set_item("kappa3", column(&out, |v| v.kappa3).into_pyarray(py))?;
    let (status, reasons) = statuses(&out);
    d.set_item("status", status.into_pyarray(py))?;
    d.set_item("reasons", reasons)?;
    d.set_item("orientation", orientation_dict(py, &found)?)?;
    let summary = serde_json::to_string(&report.summary)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    d.set_item("summary_json", summary)?;
    d.set_item("verdict", shearfree::render::report::verdict(&report))?;
    d.set_item("agree", report.summary.agree)?;
    Ok(d)
}

/// Unger's torque-minimising curve (`eq:alpha`) as the CLI's JSON text.
#[pyfunction]
#[pyo3(signature = (height, rs, branch, inner_radius, outer_radius, tol))]
fn unger(
    py: Python<'_>,
    height: f64,
    rs: f64,
    branch: &str,
    inner_radius: Option<f64>,
    outer_radius: Option<f64>,
    tol: f64,
) -> PyResult<(bool, String)> {
    use shearfree::studies::dome;
    use shearfree::studies::unger::{self as u, UngerError, UngerOptions};
    let opt = UngerOptions {
        tol,
        ..UngerOptions::default()
    };
    let result = py.detach(|| match branch {
        "open" => u::solve(height, rs, &opt).map(serde_json::to_value),
        "dome" => dome::solve(height, rs, &opt).map(serde_json::to_value),
        "auto" => dome::select_in(
            height,
            dome::Cell {
                rs,
                inner: inner_radius,
                outer: outer_radius,
            },
            &opt,
        )
        .map(|s| Ok(shearfree::render::json::selection_json(&s))),
        _ => Ok(serde_json::to_value(())),
    });
    if !matches!(branch, "open" | "dome" | "auto") {
        return Err(PyValueError::new_err(format!(
            "argument `branch`: `{branch}`; expected \"auto\", \"open\" or \"dome\""
        )));
    }
    match result {
        Ok(v) => {
            let v = v.map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            Ok((true, v.to_string()))
        }
        Err(UngerError::Input(e)) => Err(value_error(e)),
        Err(e) => Ok((false, e.to_string())),
    }
}

/// A Levenberg-Marquardt fit of free parameters, as the CLI's JSON text.
#[pyfunction]
#[pyo3(signature = (h, z, geometry_name, kind, source, label, data, params, orientation, mu, nu, pressure, height, rho_g, incline, fields, free, weights, scale, tol, max_evaluations))]
#[allow(clippy::too_many_arguments)]
fn balance<'py>(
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
    height: f64,
    rho_g: f64,
    incline: f64,
    fields: Option<(String, String, String)>,
    free: Vec<(String, f64, f64, f64)>,
    weights: (f64, f64, f64),
    scale: &str,
    tol: f64,
    max_evaluations: usize,
) -> PyResult<(bool, String)> {
    use shearfree::studies::balance::{balance as fit_balance, BalanceOptions, ResidualScale};
    let g = geometry(geometry_name)?;
    let pts = points(&h, &z)?;
    let params = params_of(params);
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
    let foliation = match data.as_deref() {
        Some(d) => FoliationInput::Given(FoliationSpec::Data(Box::new(d.foliation.clone()))),
        None => FoliationInput::Formula {
            kind: match kind {
                "omega" => "omega",
                "theta" => "theta",
                "family" => "family",
                other => {
                    return Err(PyValueError::new_err(format!(
                        "unknown foliation kind `{other}`"
                    )))
                }
            },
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
    let orient = match orientation {
        "auto" => true,
        "as-given" | "as_given" => false,
        other => {
            return Err(PyValueError::new_err(format!(
                "argument `orientation`: `{other}`; expected \"auto\" or \"as-given\""
            )))
        }
    };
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
        .detach(|| {
            fit_balance(
                sc.geometry,
                &sc.foliation,
                &sc.stress,
                sc.body,
                &sc.free,
                &pts,
                &options,
            )
        })
        .map_err(value_error)?;
    let v = shearfree::render::json::balance_json(&report, &sc).map_err(value_error)?;
    Ok((report.converged, v.to_string()))
}

/// The codes of `status` and the kinds of reason they stand for.
#[pyfunction]
fn status_codes() -> Vec<(u8, &'static str)> {
    let mut v = vec![(0, "ok")];
    v.extend(Undefined::KINDS);
    v
}

/// The version of the Rust library.
#[pyfunction]
fn library_version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySampled>()?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(frame, m)?)?;
    m.add_function(wrap_pyfunction!(residual, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(unger, m)?)?;
    m.add_function(wrap_pyfunction!(balance, m)?)?;
    m.add_function(wrap_pyfunction!(status_codes, m)?)?;
    m.add_function(wrap_pyfunction!(library_version, m)?)?;
    Ok(())
}
