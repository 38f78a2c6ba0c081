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

mod fits;
mod forward;
mod sampled;
mod scene;

use fits::{balance, measure};
use sampled::{fit, PySampled};
use scene::{
    body, coordinate_slices, foliation, geometry, note_pairs, orientation_mode, params_of, points,
    scene, value_error, FoliationArgs,
};

use numpy::{IntoPyArray, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use shearfree::app::{LawSpec, OrientationMode};
use shearfree::error::Undefined;
use shearfree::kernel::batch::{bulk_frame, bulk_residual};
use shearfree::kernel::check::run_check;
use shearfree::kernel::frame::ShearFreeFrame;
use shearfree::kernel::residual::ResidualValues;
use shearfree::kernel::uncertainty::{frame_std, residual_std, FrameStd};
use shearfree::model::constitutive::LawFormulas;
use shearfree::model::foliation::{FoliationSpec, Orientation, Oriented};
use shearfree::model::parametric::{
    BuildOptions, FoliationInput, FreeParameter, ParametricScene, StressInput,
};
use shearfree::model::sampled::{SampledField, SampledFoliation};
use shearfree::model::stress::FormulaStress;
use shearfree::model::table::Table;
use shearfree::numerics::pspline::{Criterion, PSplineOptions};
use std::collections::HashMap;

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

/// Points per parallel block of the columnar evaluation.
const BLOCK: usize = shearfree::kernel::batch::BLOCK;

/// Per-point results written straight into columns: `widths[c]` numbers
/// per point in column `c` (NaN where the point is undefined), the status
/// code of each point and the undefined points' reasons. Blocks of points
/// are evaluated in parallel, each writing its own slices, so nothing of
/// size N but the outputs is allocated.
struct Columns {
    data: Vec<Vec<f64>>,
    status: Vec<u8>,
    undefined: Vec<(usize, Undefined)>,
}

/// A block's index, its slices of the columns and of the status.
type Job<'a> = (usize, Vec<&'a mut [f64]>, &'a mut [u8]);

fn evaluate_columns<T>(
    (hs, zs): (&[f64], &[f64]),
    widths: &[usize],
    eval: impl Fn(&[[f64; 2]]) -> Vec<Result<T, Undefined>> + Sync,
    write: impl Fn(&T, &mut [&mut [f64]], usize) + Sync,
) -> Columns {
    let n = hs.len();
    // Zeroed allocations come from the system as untouched pages, so the
    // first writes (page faults included) happen inside the parallel jobs.
    let mut data: Vec<Vec<f64>> = widths.iter().map(|w| vec![0.0; n * w]).collect();
    let mut status = vec![0u8; n];
    // One job per block: its index, and its slice of every column.
    let mut jobs: Vec<Job<'_>> = status
        .chunks_mut(BLOCK)
        .enumerate()
        .map(|(b, st)| (b, Vec::with_capacity(widths.len()), st))
        .collect();
    for (col, w) in data.iter_mut().zip(widths) {
        for (job, chunk) in jobs.iter_mut().zip(col.chunks_mut(BLOCK * w)) {
            job.1.push(chunk);
        }
    }
    let undefined: Vec<(usize, Undefined)> = jobs
        .into_par_iter()
        .flat_map_iter(|(b, mut cols, st)| {
            let base = b * BLOCK;
            let mut bad = Vec::new();
            // The block's points in one call: the library's batch form.
            let points: Vec<[f64; 2]> = (0..st.len())
                .map(|i| [hs[base + i], zs[base + i]])
                .collect();
            for (i, r) in eval(&points).into_iter().enumerate() {
                match r {
                    Ok(v) => write(&v, &mut cols, i),
                    Err(u) => {
                        st[i] = u.code();
                        for (col, w) in cols.iter_mut().zip(widths) {
                            col[i * w..(i + 1) * w].fill(f64::NAN);
                        }
                        bad.push((base + i, u));
                    }
                }
            }
            bad
        })
        .collect();
    Columns {
        data,
        status,
        undefined,
    }
}

/// Store `values` as point `i`'s entries of a column of width `N`.
#[inline]
fn put<const N: usize>(col: &mut [f64], i: usize, values: [f64; N]) {
    col[i * N..(i + 1) * N].copy_from_slice(&values);
}

/// The output columns a caller asked for (`outputs=`) out of a function's
/// `all` (name, width): theta always (the orientation survey reads it),
/// the others where asked for, all of them without `outputs`.
struct Selection {
    names: Vec<&'static str>,
    widths: Vec<usize>,
    /// The column of each of `all`, None where it is not wanted.
    slot: Vec<Option<usize>>,
}

impl Selection {
    fn new(
        all: &[(&'static str, usize)],
        wanted: Option<&[String]>,
        function: &str,
        data_only: &[&str],
    ) -> PyResult<Self> {
        if let Some(w) = wanted {
            for name in w {
                if !all.iter().any(|(a, _)| a == name) {
                    let known: Vec<&str> = all.iter().map(|(a, _)| *a).collect();
                    let why = if data_only.contains(&name.as_str()) {
                        " (error bars come with data= only)".to_string()
                    } else {
                        format!("; expected some of {}", known.join(", "))
                    };
                    return Err(PyValueError::new_err(format!(
                        "argument `outputs`: `{name}` is not an output of {function}{why}"
                    )));
                }
            }
        }
        let mut sel = Selection {
            names: Vec::new(),
            widths: Vec::new(),
            slot: Vec::new(),
        };
        for (k, &(name, width)) in all.iter().enumerate() {
            let keep = k == 0 || wanted.is_none_or(|w| w.iter().any(|n| n == name));
            sel.slot.push(keep.then_some(sel.names.len()));
            if keep {
                sel.names.push(name);
                sel.widths.push(width);
            }
        }
        Ok(sel)
    }

    /// Whether any of `all[k]` for k in `ks` is wanted.
    fn any(&self, ks: std::ops::Range<usize>) -> bool {
        ks.into_iter()
            .any(|k| self.slot.get(k).copied().flatten().is_some())
    }

    /// Store `values` as point `i`'s entries of `all[k]`, if wanted.
    #[inline]
    fn put<const N: usize>(&self, c: &mut [&mut [f64]], k: usize, i: usize, values: [f64; N]) {
        if let Some(Some(col)) = self.slot.get(k) {
            put(c[*col], i, values);
        }
    }
}

/// Evaluate as given, then, if the reference's convention reverses e1 and
/// e3 (`Orientation::survey` of the angles just computed, as
/// `Oriented::auto` decides), once more reversed: the orientation costs a
/// second pass only when it flips.
fn oriented_columns<T>(
    fol: FoliationSpec,
    auto: bool,
    coords: (&[f64], &[f64]),
    widths: &[usize],
    theta_column: usize,
    eval: impl Fn(&Oriented<FoliationSpec>, &[[f64; 2]]) -> Vec<Result<T, Undefined>> + Sync,
    write: impl Fn(&T, &mut [&mut [f64]], usize) + Sync,
) -> (Columns, Orientation, Oriented<FoliationSpec>) {
    let mut oriented = Oriented {
        inner: fol,
        flip: false,
    };
    let mut cols = evaluate_columns(coords, widths, |p| eval(&oriented, p), &write);
    let thetas = cols.data[theta_column]
        .iter()
        .map(|t| t.is_finite().then_some(*t));
    let found = Orientation::survey(thetas, auto);
    if found.flip {
        oriented.flip = true;
        cols = evaluate_columns(coords, widths, |p| eval(&oriented, p), &write);
    }
    (cols, found, oriented)
}

/// Put the columns into the dict under `names`, with status and reasons.
fn into_dict<'py>(
    py: Python<'py>,
    d: &Bound<'py, PyDict>,
    cols: Columns,
    names: &[&str],
) -> PyResult<()> {
    for (name, col) in names.iter().zip(cols.data) {
        d.set_item(*name, col.into_pyarray(py))?;
    }
    d.set_item("status", cols.status.into_pyarray(py))?;
    let reasons: Vec<(usize, String)> = cols
        .undefined
        .iter()
        .map(|(i, u)| (*i, u.to_string()))
        .collect();
    d.set_item("reasons", reasons)?;
    Ok(())
}

/// The SFS frame at flat points.
#[pyfunction]
#[pyo3(signature = (h, z, geometry_name, kind, source, label, data, params, orientation, outputs=None))]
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
    outputs: Option<Vec<String>>,
) -> PyResult<Bound<'py, PyDict>> {
    let g = geometry(geometry_name)?;
    let coords = coordinate_slices(&h, &z)?;
    let auto = orientation_mode(orientation)? == OrientationMode::Auto;
    let args = FoliationArgs {
        kind,
        source,
        label,
        data: data.as_deref(),
    };
    let spec = scene(g, &args, params_of(params), None)?.foliation;
    let sampled = matches!(spec, FoliationSpec::Data(_));
    let mut all = vec![
        ("theta", 1),
        ("kappa1", 1),
        ("kappa3", 1),
        ("e1", 3),
        ("e2", 3),
        ("e3", 3),
        ("connection", 27),
    ];
    let bar_names = ["theta_std", "kappa1_std", "kappa3_std"];
    if sampled {
        all.extend(bar_names.map(|n| (n, 1)));
    }
    let sel = Selection::new(&all, outputs.as_deref(), "frame", &bar_names)?;
    let want_bars = sel.any(7..10);
    type Bars = Option<Result<FrameStd, Undefined>>;
    let (cols, found, _) = py.detach(|| {
        oriented_columns(
            spec,
            auto,
            coords,
            &sel.widths,
            0,
            |fol, pts| -> Vec<Result<(ShearFreeFrame, Bars), Undefined>> {
                let mut frames = vec![Err(Undefined::DegenerateGradient); pts.len()];
                // The lengths match by construction.
                let _ = bulk_frame(g, fol, pts, &mut frames);
                frames
                    .into_iter()
                    .zip(pts)
                    .map(|(f, p)| {
                        let bars = match &fol.inner {
                            FoliationSpec::Data(d) if want_bars => Some(frame_std(d, p[0], p[1])),
                            _ => None,
                        };
                        Ok((f?, bars))
                    })
                    .collect()
            },
            |(f, bars), c, i| {
                sel.put(c, 0, i, [f.theta]);
                sel.put(c, 1, i, [f.kappa1]);
                sel.put(c, 2, i, [f.kappa3]);
                sel.put(c, 3, i, f.e[0]);
                sel.put(c, 4, i, f.e[1]);
                sel.put(c, 5, i, f.e[2]);
                if sel.any(6..7) {
                    sel.put(c, 6, i, flatten27(&f.connection));
                }
                match bars {
                    Some(Ok(b)) => {
                        sel.put(c, 7, i, [b.theta]);
                        sel.put(c, 8, i, [b.kappa1]);
                        sel.put(c, 9, i, [b.kappa3]);
                    }
                    Some(Err(_)) => (7..10).for_each(|k| sel.put(c, k, i, [f64::NAN])),
                    None => {}
                }
            },
        )
    });
    let d = PyDict::new(py);
    into_dict(py, &d, cols, &sel.names)?;
    d.set_item("orientation", orientation_dict(py, &found)?)?;
    Ok(d)
}

/// R = div(sigma) - F at flat points for a constitutive law.
#[pyfunction]
#[pyo3(signature = (h, z, geometry_name, kind, source, label, data, params, orientation, mu, nu, pressure, height, rho_g, incline, outputs=None))]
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
    height: Option<f64>,
    rho_g: f64,
    incline: f64,
    outputs: Option<Vec<String>>,
) -> PyResult<Bound<'py, PyDict>> {
    let g = geometry(geometry_name)?;
    let coords = coordinate_slices(&h, &z)?;
    let auto = orientation_mode(orientation)? == OrientationMode::Auto;
    let args = FoliationArgs {
        kind,
        source,
        label,
        data: data.as_deref(),
    };
    let law = LawSpec {
        mu: mu.into(),
        nu: nu.into(),
        pressure: pressure.into(),
        height,
        rho_g,
        incline,
    };
    let built = scene(g, &args, params_of(params), Some(law))?;
    let (scene_notes, height) = (note_pairs(&built.notes), built.height);
    let spec = built.foliation;
    let law = built
        .law
        .ok_or_else(|| PyRuntimeError::new_err("residual: the scene has no law"))?;
    let sampled = matches!(spec, FoliationSpec::Data(_));
    let bar_names = ["R_std", "theta_std", "kappa1_std", "kappa3_std"];
    let all = residual_outputs(sampled);
    let sel = Selection::new(&all, outputs.as_deref(), "residual", &bar_names)?;
    let (want_r_std, want_frame_std) = (sel.any(9..10), sel.any(10..13));
    type Bars = Option<([f64; 3], FrameStd)>;
    let (cols, found, _) = py.detach(|| {
        oriented_columns(
            spec,
            auto,
            coords,
            &sel.widths,
            0,
            |fol, pts| -> Vec<Result<(ResidualValues, Bars), Undefined>> {
                let mut values = vec![Err(Undefined::DegenerateGradient); pts.len()];
                // The lengths match by construction.
                let _ = bulk_residual(g, fol, &law, law.body, pts, &mut values);
                values
                    .into_iter()
                    .zip(pts)
                    .map(|(v, p)| {
                        let bars = match &fol.inner {
                            FoliationSpec::Data(d) if want_r_std || want_frame_std => {
                                Some(residual_bars(
                                    d,
                                    fol.flip,
                                    &law,
                                    g,
                                    *p,
                                    [want_r_std, want_frame_std],
                                ))
                            }
                            _ => None,
                        };
                        Ok((v?, bars))
                    })
                    .collect()
            },
            |(v, bars), c, i| {
                sel.put(c, 0, i, [v.theta]);
                sel.put(c, 1, i, [v.kappa1]);
                sel.put(c, 2, i, [v.kappa3]);
                sel.put(c, 3, i, v.residual);
                sel.put(c, 4, i, [v.norm]);
                sel.put(c, 5, i, [v.stress[0]]);
                sel.put(c, 6, i, [v.stress[1]]);
                sel.put(c, 7, i, [v.stress[2]]);
                sel.put(c, 8, i, [v.relative.unwrap_or(f64::NAN)]);
                if let Some((r, f)) = bars {
                    sel.put(c, 9, i, *r);
                    sel.put(c, 10, i, [f.theta]);
                    sel.put(c, 11, i, [f.kappa1]);
                    sel.put(c, 12, i, [f.kappa3]);
                }
            },
        )
    });
    let d = PyDict::new(py);
    into_dict(py, &d, cols, &sel.names)?;
    d.set_item("orientation", orientation_dict(py, &found)?)?;
    d.set_item("notes", scene_notes)?;
    d.set_item("height", height)?;
    Ok(d)
}

/// The residual's output columns (name, numbers a point), with the error
/// bars' where the sheets come from data.
fn residual_outputs(sampled: bool) -> Vec<(&'static str, usize)> {
    let mut all = vec![
        ("theta", 1),
        ("kappa1", 1),
        ("kappa3", 1),
        ("R", 3),
        ("norm", 1),
        ("P_prime", 1),
        ("P", 1),
        ("tau", 1),
        ("relative", 1),
    ];
    if sampled {
        all.extend([
            ("R_std", 3),
            ("theta_std", 1),
            ("kappa1_std", 1),
            ("kappa3_std", 1),
        ]);
    }
    all
}

/// The residual's and the frame's error bars at `p` from the fitted
/// sheets, each only where `want` = [R, frame] asks for it; NaN where
/// either is undefined.
fn residual_bars(
    d: &SampledFoliation,
    flip: bool,
    law: &shearfree::model::constitutive::Constitutive,
    g: shearfree::model::geometry::Geometry,
    p: [f64; 2],
    [want_r, want_frame]: [bool; 2],
) -> ([f64; 3], FrameStd) {
    let nan = FrameStd {
        theta: f64::NAN,
        kappa1: f64::NAN,
        kappa3: f64::NAN,
        grad_omega: f64::NAN,
        theta_noise: f64::NAN,
    };
    let bars = || -> Result<_, Undefined> {
        let r = match want_r {
            true => residual_std(d, flip, law, law.body, g, p[0], p[1])?,
            false => [f64::NAN; 3],
        };
        let f = match want_frame {
            true => frame_std(d, p[0], p[1])?,
            false => nan,
        };
        Ok((r, f))
    };
    bars().unwrap_or(([f64::NAN; 3], nan))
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
        .map(|pc| pc.outcome.as_result().map(|v| &**v))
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

/// DEM dumps coarse-grained onto a grid (`shearfree coarse-grain`), as
/// JSON text: the nodes, each field and its `_std`, and how they were made.
#[pyfunction]
#[pyo3(signature = (files, geometry_name, grid, kernel, axis, map))]
fn coarse_grain(
    py: Python<'_>,
    files: Vec<String>,
    geometry_name: &str,
    grid: &str,
    kernel: (String, Option<f64>),
    axis: (f64, f64),
    map: Vec<String>,
) -> PyResult<String> {
    let (kernel, width) = kernel;
    use shearfree::particles::{self as p, CoarseGrainSpec, ColumnMap, Grid, Kernel};
    let geometry = geometry(geometry_name)?;
    let kernel: Kernel = kernel.parse().map_err(value_error)?;
    let grid = shearfree::model::points::parse_grid(grid)
        .and_then(|g| Grid::from_points(&g))
        .map_err(value_error)?;
    let width = match (kernel, width) {
        (Kernel::Bins, _) => 0.0,
        (_, Some(w)) => w,
        (_, None) => {
            return Err(PyValueError::new_err(
                "argument `width`: the lucy and gaussian kernels need a width (lucy: cutoff radius, gaussian: standard deviation)",
            ))
        }
    };
    let spec = CoarseGrainSpec {
        geometry,
        grid,
        kernel,
        width,
        axis: [axis.0, axis.1],
        map: ColumnMap::parse(&map).map_err(value_error)?,
    };
    let paths: Vec<std::path::PathBuf> = files.iter().map(Into::into).collect();
    let cg = py
        .detach(|| p::coarse_grain(&paths, &spec, &mut |_, _| {}))
        .map_err(value_error)?;
    let [hname, zname] = geometry.coordinate_names();
    let g = cg.grid;
    let mut fields = serde_json::Map::new();
    for (k, f) in cg.fields.iter().enumerate() {
        let name = f.name(geometry);
        fields.insert(name.clone(), serde_json::json!(cg.values[k]));
        if let Some(e) = cg.errors.as_ref().filter(|_| f.has_error()) {
            fields.insert(format!("{name}_std"), serde_json::json!(e[k]));
        }
    }
    let v = serde_json::json!({
        "coordinates": [hname, zname],
        "h": (0..g.h.n).map(|i| g.h.node(i)).collect::<Vec<_>>(),
        "z": (0..g.z.n).map(|j| g.z.node(j)).collect::<Vec<_>>(),
        "fields": fields,
        "units": cg.fields.iter().map(|f| (f.name(geometry), f.unit())).collect::<std::collections::BTreeMap<_, _>>(),
        "snapshots": cg.snapshots,
        "timesteps": cg.timesteps,
        "has_stress": cg.has_stress,
        "blocks": cg.blocks,
        "correlation_length": cg.correlation_length,
    });
    Ok(v.to_string())
}

/// The codes of `status` and the kinds of reason they stand for.
#[pyfunction]
fn status_codes() -> Vec<(u8, &'static str)> {
    let mut v = vec![(0, "ok")];
    v.extend(Undefined::KINDS);
    v
}

/// The long name and units of every per-point quantity, by name, with the
/// length unit `length_unit` (or `L`, the data's unit): the attributes the
/// netCDF files give the same variables.
#[pyfunction]
#[pyo3(signature = (length_unit=None))]
fn variable_attributes(length_unit: Option<String>) -> Vec<(&'static str, &'static str, String)> {
    let units = shearfree::render::dataset::Units {
        length: length_unit,
    };
    shearfree::render::grids::POINT_VARIABLES
        .iter()
        .map(|&(name, long, u)| (name, long, units.render(u)))
        .collect()
}

/// The length symbol (`length_unit`, or `L`) and the global `length_unit`
/// attribute that explains it, as the netCDF files give them.
#[pyfunction]
#[pyo3(signature = (length_unit=None))]
fn length_metadata(length_unit: Option<String>) -> (String, String) {
    let units = shearfree::render::dataset::Units {
        length: length_unit,
    };
    (units.length_symbol().to_string(), units.length_attribute())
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
    m.add_function(wrap_pyfunction!(measure, m)?)?;
    m.add_function(wrap_pyfunction!(coarse_grain, m)?)?;
    m.add_function(wrap_pyfunction!(forward::forward, m)?)?;
    m.add_function(wrap_pyfunction!(forward::centre, m)?)?;
    m.add_function(wrap_pyfunction!(forward::fit_centre, m)?)?;
    m.add_function(wrap_pyfunction!(forward::width_exponent, m)?)?;
    m.add_function(wrap_pyfunction!(status_codes, m)?)?;
    m.add_function(wrap_pyfunction!(library_version, m)?)?;
    m.add_function(wrap_pyfunction!(scene::parse_angle, m)?)?;
    m.add_function(wrap_pyfunction!(variable_attributes, m)?)?;
    m.add_function(wrap_pyfunction!(length_metadata, m)?)?;
    Ok(())
}
