//! Force-balance residuals: R = div(sigma) - F along (e1, e2, e3), with the
//! divergence from eq. (18) and the stress from a constitutive law; the
//! derivatives of mu(theta(x)) and nu(theta(x)) come from AD.

use crate::error::Undefined;
use crate::kernel::divergence::eq18;
use crate::kernel::frame::{grad2, theta_sin_cos_by_chunks, ShearFreeFrame, BLOCK};
use crate::kernel::outcome::{AtPoint, Outcome};
use crate::model::constitutive::{BodyForce, Constitutive};
use crate::model::foliation::Foliation;
use crate::model::geometry::Geometry;
use crate::model::stress::StressModel;
use rayon::prelude::*;

/// Values at a point where the frame is defined.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ResidualValues {
    /// Sheet angle.
    pub theta: f64,
    /// d theta / dx^1.
    pub kappa1: f64,
    /// d theta / dx^3.
    pub kappa3: f64,
    /// [P', P, tau] at the point.
    pub stress: [f64; 3],
    /// [R1, R2, R3] = div(sigma) - F along (e1, e2, e3).
    pub residual: [f64; 3],
    /// |R| (Euclidean norm).
    pub norm: f64,
    /// |R| / (rho g); absent when rho g = 0.
    pub relative: Option<f64>,
}

/// The residual at one point, or why it is undefined.
pub type ResidualPoint = AtPoint<ResidualValues>;

/// Summary over the points.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ResidualSummary {
    /// Points evaluated.
    pub points: usize,
    /// Points where the frame is undefined.
    pub undefined: usize,
    /// Largest |R|.
    pub max: f64,
    /// Largest |R| / (rho g), when rho g != 0.
    pub max_relative: Option<f64>,
    /// Root mean square of |R| over defined points.
    pub rms: f64,
    /// Largest |R_i| per component.
    pub max_component: [f64; 3],
    /// Where |R| is largest (the first such point in order).
    pub worst_point: Option<[f64; 2]>,
}

impl ResidualSummary {
    /// The summary of no points.
    pub fn empty() -> Self {
        ResidualSummary {
            points: 0,
            undefined: 0,
            max: 0.0,
            max_relative: None,
            rms: 0.0,
            max_component: [0.0; 3],
            worst_point: None,
        }
    }
}

/// A residual evaluation over points.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ResidualReport {
    /// The scene.
    pub geometry: Geometry,
    /// Per point.
    pub points: Vec<ResidualPoint>,
    /// Summary.
    pub summary: ResidualSummary,
}

/// R = div(sigma) - F at (h, z) for a constitutive law.
pub fn residual_at<F: Foliation>(
    geometry: Geometry,
    foliation: &F,
    law: &Constitutive,
    h: f64,
    z: f64,
) -> Result<ResidualValues, Undefined> {
    residual_with(geometry, foliation, law, law.body, h, z)
}

/// R = div(sigma) - F at (h, z) for any stress model and body force, with
/// only what eq. (18) needs: theta and its gradient, kappa1, kappa3 and the
/// stress jet (no connection table, no frame vectors).
///
/// ```
/// use shearfree::prelude::*;
/// // The inclined plane: horizontal sheets balance with mu = tan(beta).
/// let beta = 0.3f64;
/// let fol = LevelSet(shearfree::scalar_field!(|x, z| z + x * 0.0));
/// let mut law = Constitutive::constant_mu(beta.tan(), 1.0, 1.0);
/// law.body.incline = beta;
/// let r = residual_with(Geometry::Planar, &fol, &law, law.body, 0.0, 0.4).unwrap();
/// assert!(r.norm < 1e-15, "{:?}", r.residual);
/// ```
pub fn residual_with<F: Foliation, S: StressModel>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    h: f64,
    z: f64,
) -> Result<ResidualValues, Undefined> {
    ShearFreeFrame::check_point(geometry, h, z)?;
    let (theta, sc) = foliation.theta_jet_sin_cos(h, z)?;
    residual_from_theta(geometry, stress, body, [h, z], theta, sc)
}

/// The rest of [`residual_with`] once theta's jet at the (checked) point and
/// (sin theta, cos theta) ([`Foliation::theta_jet_sin_cos`]) are known: what
/// the batch calls run after the foliation's batch evaluation.
#[inline]
pub(crate) fn residual_from_theta<S: StressModel>(
    geometry: Geometry,
    stress: &S,
    body: BodyForce,
    [h, z]: [f64; 2],
    theta: crate::ad::jet::Jet2,
    sc: (f64, f64),
) -> Result<ResidualValues, Undefined> {
    let gt = grad2(theta);
    finite_theta(theta.re, gt)?;
    let (value, grad) = stress.components_jet(h, z, theta);
    let Balance {
        kappa: [kappa1, kappa3],
        residual,
        ..
    } = balance_with_sin_cos(geometry, h, sc, gt, value, grad, body);
    finite_residual(&residual)?;
    let norm = residual.iter().map(|v| v * v).sum::<f64>().sqrt();
    let rho_g = body.rho_g.abs();
    Ok(ResidualValues {
        theta: theta.re,
        kappa1,
        kappa3,
        stress: value,
        residual,
        norm,
        relative: (rho_g > 0.0).then(|| norm / rho_g),
    })
}

/// [`residual_with`] at each point (as many as the shorter slice holds), the
/// foliation evaluated chunk by chunk through its batch form; on the calling
/// thread (`kernel::batch::bulk_residual` checks the lengths).
pub(crate) fn residuals_seq<F: Foliation, S: StressModel>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    points: &[[f64; 2]],
    out: &mut [Result<ResidualValues, Undefined>],
) {
    theta_sin_cos_by_chunks(geometry, foliation, points, out, |p, t, sc| {
        residual_from_theta(geometry, stress, body, p, t, sc)
    });
}

/// [`residuals_seq`] in parallel blocks of [`BLOCK`] points (rayon); each
/// point's result is the same bits on any number of threads.
pub(crate) fn residuals_par<F: Foliation + Sync, S: StressModel + Sync>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    points: &[[f64; 2]],
    out: &mut [Result<ResidualValues, Undefined>],
) {
    out.par_chunks_mut(BLOCK)
        .zip(points.par_chunks(BLOCK))
        .for_each(|(o, p)| residuals_seq(geometry, foliation, stress, body, p, o));
}

/// A [`ResidualSummary`] built point by point, in order (so that it does not
/// depend on how the points were evaluated).
#[derive(Clone, Debug, Default)]
pub struct SummaryAccumulator {
    s: Option<ResidualSummary>,
    sum2: f64,
    defined: usize,
}

impl SummaryAccumulator {
    /// Add a point: its values, or `None` where the residual is undefined.
    pub fn add(&mut self, coords: [f64; 2], values: Option<&ResidualValues>) {
        let s = self.s.get_or_insert_with(ResidualSummary::empty);
        s.points += 1;
        match values {
            Some(v) => {
                self.defined += 1;
                self.sum2 += v.norm * v.norm;
                for (m, r) in s.max_component.iter_mut().zip(v.residual) {
                    *m = m.max(r.abs());
                }
                if s.worst_point.is_none() || v.norm > s.max {
                    s.max = v.norm;
                    s.worst_point = Some(coords);
                    s.max_relative = v.relative;
                }
            }
            None => s.undefined += 1,
        }
    }

    /// The summary of the points added.
    pub fn finish(self) -> ResidualSummary {
        let mut s = self.s.unwrap_or_else(ResidualSummary::empty);
        if self.defined > 0 {
            s.rms = (self.sum2 / self.defined as f64).sqrt();
        }
        s
    }
}

/// The summary of the residual over a grid, streamed: a window of grid
/// points at a time (evaluated in parallel, folded in order), in memory
/// independent of the grid's size. `progress(done, total)` is called after
/// each window.
pub fn summarise_grid<F: Foliation + Sync, S: StressModel + Sync>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    grid: &crate::model::points::Grid,
    progress: &mut dyn FnMut(usize, usize),
) -> ResidualSummary {
    let total = grid.a.n * grid.b.n;
    // The grid's order: z (b) varies fastest, as in `Grid::points`.
    let at = |i: usize| [grid.a.value(i / grid.b.n), grid.b.value(i % grid.b.n)];
    let streamed = stream_by(
        geometry,
        foliation,
        stress,
        body,
        total,
        at,
        &mut |first, p, _| {
            progress(first + p.len(), total);
            Ok::<(), std::convert::Infallible>(())
        },
    );
    match streamed {
        Ok(s) => s.summary,
        Err(never) => match never {},
    }
}

/// The balance at a point: the frame's (sin theta, cos theta), [kappa1,
/// kappa3] and R = div(sigma) - F along (e1, e2, e3).
pub(crate) struct Balance<T> {
    /// (sin theta, cos theta).
    pub(crate) sc: (T, T),
    /// [kappa1, kappa3].
    pub(crate) kappa: [T; 2],
    /// [R1, R2, R3].
    pub(crate) residual: [T; 3],
}

/// The [`Balance`] by eq. (18) from theta, its gradient (d_h, d_z) and the
/// SFS stress [P', P, tau] with its gradients, in any number type (f64, or
/// a dual over parameters): the one assembly of the balance that
/// [`residual_with`] and the parameter Jacobian share.
#[inline]
pub(crate) fn balance_from_jets<T: crate::ad::DualF64>(
    geometry: Geometry,
    h: f64,
    theta: T,
    gt: [T; 2],
    value: [T; 3],
    grad: [[T; 2]; 3],
    body: BodyForce,
) -> Balance<T> {
    balance_with_sin_cos(geometry, h, theta.sin_cos(), gt, value, grad, body)
}

/// [`balance_from_jets`] from (sin theta, cos theta) instead of theta.
#[inline]
pub(crate) fn balance_with_sin_cos<T: crate::ad::DualF64>(
    geometry: Geometry,
    h: f64,
    sc: (T, T),
    gt: [T; 2],
    value: [T; 3],
    grad: [[T; 2]; 3],
    body: BodyForce,
) -> Balance<T> {
    let kappa = [along_e1(sc, gt), along_e3(sc, gt)];
    let div = divergence_in_frame(geometry, h, sc, kappa, value, grad);
    let f = body.along_frame_sc(sc.0, sc.1);
    Balance {
        sc,
        kappa,
        residual: [div[0] - f[0], div[1] - f[1], div[2] - f[2]],
    }
}

/// div(sigma) by eq. (18) from the frame's (sin theta, cos theta), [kappa1,
/// kappa3] and the stress [P', P, tau] with its gradients (d_h, d_z):
/// linear in the stress and its gradients.
#[inline]
pub(crate) fn divergence_in_frame<T: crate::ad::DualF64>(
    geometry: Geometry,
    h: f64,
    sc: (T, T),
    kappa: [T; 2],
    value: [T; 3],
    grad: [[T; 2]; 3],
) -> [T; 3] {
    eq18(
        geometry,
        h,
        sc,
        kappa,
        value,
        [
            along_e1(sc, grad[0]),
            along_e3(sc, grad[2]),
            along_e3(sc, grad[1]),
        ],
    )
}

/// The derivative along e1 = (sin theta, cos theta) from a gradient (d_h, d_z).
#[inline]
fn along_e1<T: crate::ad::DualF64>((s, c): (T, T), g: [T; 2]) -> T {
    s * g[0] + c * g[1]
}

/// The derivative along e3 = (-cos theta, sin theta) from a gradient (d_h, d_z).
#[inline]
fn along_e3<T: crate::ad::DualF64>((s, c): (T, T), g: [T; 2]) -> T {
    -c * g[0] + s * g[1]
}

/// theta and its gradient finite, or the point is undefined.
#[inline]
pub(crate) fn finite_theta<T: crate::ad::DualF64>(theta: T, gt: [T; 2]) -> Result<(), Undefined> {
    if theta.re().is_finite() && gt[0].re().is_finite() && gt[1].re().is_finite() {
        Ok(())
    } else {
        Err(Undefined::NonFinite {
            what: "theta or its gradient",
        })
    }
}

/// The residual finite, or the point is undefined (by the stress or its
/// gradient: theta's jet was checked before).
#[inline]
pub(crate) fn finite_residual<T: crate::ad::DualF64>(r: &[T; 3]) -> Result<(), Undefined> {
    if r.iter().all(|v| v.re().is_finite()) {
        Ok(())
    } else {
        Err(Undefined::NonFinite {
            what: "the stress or its gradient",
        })
    }
}

/// Residuals at every point, with a summary.
pub fn run_residual<F: Foliation + Sync>(
    geometry: Geometry,
    foliation: &F,
    law: &Constitutive,
    points: &[[f64; 2]],
) -> ResidualReport {
    // In parallel blocks through the batch call, in order; the summary
    // below is sequential.
    let points: Vec<ResidualPoint> = points
        .par_chunks(BLOCK)
        .flat_map_iter(|p| {
            let mut values = vec![Err(Undefined::DegenerateGradient); p.len()];
            residuals_seq(geometry, foliation, law, law.body, p, &mut values);
            p.iter().zip(values).map(|(p, v)| ResidualPoint {
                coords: *p,
                outcome: Outcome::from_result(v),
            })
        })
        .collect();
    let mut acc = SummaryAccumulator::default();
    for p in &points {
        match &p.outcome {
            Outcome::Ok(v) => acc.add(p.coords, Some(v)),
            Outcome::Undefined { .. } => acc.add(p.coords, None),
        }
    }
    let s = acc.finish();
    ResidualReport {
        geometry,
        points,
        summary: s,
    }
}

/// How many defined points of a residual report have a stress that no
/// cohesionless granular material supports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StressSigns {
    /// Points with P < 0 (tension).
    pub negative_pressure: usize,
    /// Points with tau/P < 0 (friction against the shear).
    pub negative_friction: usize,
    /// Points with P' < 0.
    pub negative_pp: usize,
}

impl StressSigns {
    /// Count one defined point.
    pub fn add(&mut self, v: &ResidualValues) {
        let [pp, pr, tau] = v.stress;
        self.negative_pressure += usize::from(pr < 0.0);
        self.negative_friction += usize::from(pr != 0.0 && tau / pr < 0.0);
        self.negative_pp += usize::from(pp < 0.0);
    }
}

/// Count the points of `report` whose stress has an unphysical sign.
pub fn stress_signs(report: &ResidualReport) -> StressSigns {
    let mut s = StressSigns::default();
    for p in &report.points {
        if let Outcome::Ok(v) = &p.outcome {
            s.add(v);
        }
    }
    s
}

/// What [`stream_residual`] keeps of the points it handed on.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamedResidual {
    /// The summary, the same as [`run_residual`]'s for the same points.
    pub summary: ResidualSummary,
    /// The stress signs, the same as [`stress_signs`] of that report.
    pub signs: StressSigns,
}

/// Points per window of [`stream_residual`] and of the residual CSV: two
/// blocks per thread (at least four blocks), so every thread has work and a
/// window's values (about 120 bytes a point) stay a few MB.
pub fn stream_window() -> usize {
    BLOCK * (2 * rayon::current_num_threads()).max(4)
}

/// Where [`stream_residual`] hands each window: `(first index, points,
/// values)`, returning an error to stop.
pub type ResidualSink<'a, E> =
    dyn FnMut(usize, &[[f64; 2]], &[Result<ResidualValues, Undefined>]) -> Result<(), E> + 'a;

/// The residual at `points` in bounded memory: window by window in order
/// (each evaluated in parallel blocks through the batch call), handed to
/// `sink(first, points, values)` with the window's first index, then
/// dropped. Returns the summary and the stress signs, folded point by point
/// in order (so they equal [`run_residual`]'s), or the first error of `sink`.
/// The buffers are allocated once.
pub fn stream_residual<F, S, E>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    points: &[[f64; 2]],
    sink: &mut ResidualSink<'_, E>,
) -> Result<StreamedResidual, E>
where
    F: Foliation + Sync,
    S: StressModel + Sync,
{
    stream_by(
        geometry,
        foliation,
        stress,
        body,
        points.len(),
        |i| points[i],
        sink,
    )
}

/// [`stream_residual`] over `total` points given by index (`at(i)`), so
/// that a grid's coordinates are made a window at a time.
fn stream_by<F, S, E>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    total: usize,
    at: impl Fn(usize) -> [f64; 2],
    sink: &mut ResidualSink<'_, E>,
) -> Result<StreamedResidual, E>
where
    F: Foliation + Sync,
    S: StressModel + Sync,
{
    let mut acc = SummaryAccumulator::default();
    let mut signs = StressSigns::default();
    let window_len = stream_window();
    let len = window_len.min(total);
    let mut values = vec![Err(Undefined::DegenerateGradient); len];
    let mut coords = vec![[0.0; 2]; len];
    for first in (0..total).step_by(window_len) {
        let n = window_len.min(total - first);
        let (window, out) = (&mut coords[..n], &mut values[..n]);
        for (k, c) in window.iter_mut().enumerate() {
            *c = at(first + k);
        }
        residuals_par(geometry, foliation, stress, body, window, out);
        for (c, r) in window.iter().zip(out.iter()) {
            let v = r.as_ref().ok();
            acc.add(*c, v);
            if let Some(v) = v {
                signs.add(v);
            }
        }
        sink(first, window, out)?;
    }
    Ok(StreamedResidual {
        summary: acc.finish(),
        signs,
    })
}
