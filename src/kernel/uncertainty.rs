//! Error bars of the frame of a sampled field: the P-spline's noise
//! covariance ([`crate::numerics::pspline`]) propagated to theta, kappa1 and
//! kappa3 by the delta method. The sensitivities of those quantities to
//! omega's local jet (gradient and Hessian) come from AD through the same
//! formulas the frame uses ([`level_set_angle`], [`curvatures`]); the jet is
//! linear in the spline coefficients, so no step size enters anywhere.
//!
//! The residual's error bar goes through theta and its gradient: R at a
//! point depends on the foliation only through (theta, d_h theta, d_z theta)
//! (eq. (18) with the stress law evaluated at theta), so dR/d(theta jet) is
//! taken by central differences of the residual kernel in those three
//! numbers (relative step 1e-5, truncation error ~1e-10 relative: far below
//! what an error bar needs), then chained with the AD sensitivities of the
//! theta jet to omega's jet. (The kernel is not generic over a parameter
//! dual yet; when it is, this step becomes AD too.)
//!
//! Linearisation is the approximation: it holds while the standard
//! deviations are small against the quantities' own scales (theta's std
//! well below 1 rad). The bands are calibrated on synthetic data with known
//! truth in `tests/it/data.rs`.

use crate::ad::DualF64;
use crate::error::Undefined;
use crate::kernel::frame::curvatures;
use crate::kernel::jacobian::{residual_jacobian, ResidualJacobian};
use crate::kernel::residual::residual_with;
use crate::model::constitutive::BodyForce;
use crate::model::field::ScalarField;
use crate::model::foliation::{level_set_angle, turn, AngleField};
use crate::model::geometry::Geometry;
use crate::model::parametric::{Fixed, ParametricStress};
use crate::model::sampled::{grad_omega_weights, SampledFoliation};
use crate::model::stress::StressModel;
use crate::numerics::pspline::JetWeights;
use nalgebra::{Const, U1};
use num_dual::DualSVec64;

/// One standard deviation of each frame quantity at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct FrameStd {
    /// Of theta (rad).
    pub theta: f64,
    /// Of kappa1.
    pub kappa1: f64,
    /// Of kappa3.
    pub kappa3: f64,
    /// Of |grad omega| (the error bar the noise gate compares it with).
    pub grad_omega: f64,
    /// The noise part of theta's (its spread over noise draws, without the
    /// smoothing bias): what a simulation of theta's noise adds. Not in
    /// the reports, which give the whole error bar.
    #[cfg_attr(feature = "serde", serde(skip))]
    pub theta_noise: f64,
}

type S = DualSVec64<5>;

/// The error bars at one point: the frame's, and the residual's when a law
/// was given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointBars {
    /// Frame quantities.
    pub frame: FrameStd,
    /// Residual components (R1, R2, R3).
    pub residual: Option<[f64; 3]>,
}

/// Per point: `None` where the point is undefined.
pub type ErrorBars = Option<PointBars>;

/// The error bars of point `i`: `None` without bars, past their end, or
/// where the point has none.
pub fn bars_at(bars: Option<&[ErrorBars]>, i: usize) -> Option<PointBars> {
    bars.and_then(|b| b.get(i).copied().flatten())
}

/// theta and its gradient as duals over omega's jet (g_h, g_z, h_hh, h_hz, h_zz).
fn theta_sensitivity(fol: &SampledFoliation, h: f64, z: f64) -> ([f64; 2], S, [S; 2]) {
    let (_, g, hs) = fol.field.jet(h, z);
    let (theta, grad) = theta_duals(g, hs);
    (g, theta, grad)
}

/// theta and its gradient as duals over the jet entries, from omega's
/// gradient `g` and Hessian `hs` (h_hh, h_hz, h_zz).
fn theta_duals(g: [f64; 2], hs: [f64; 3]) -> (S, [S; 2]) {
    let seed = |v: f64, i: usize| S::from_re(v).derivative(i);
    level_set_angle(
        [seed(g[0], 0), seed(g[1], 1)],
        [seed(hs[0], 2), seed(hs[1], 3), seed(hs[2], 4)],
    )
}

/// Weights over the jet (value, d_h, d_z, d_hh, d_hz, d_zz) of a dual over
/// the five derivative entries.
fn weights(d: S) -> [f64; 6] {
    let e = d.eps.unwrap_generic(Const::<5>, U1);
    [0.0, e[0], e[1], e[2], e[3], e[4]]
}

/// The standard deviations of theta, kappa1, kappa3 and |grad omega| of a
/// sampled foliation at (h, z); undefined where the foliation is.
///
/// Each is the noise's spread over draws (the sandwich) combined with the
/// smoothing bias that the change of the fit between its smoothing and a
/// ten times weaker one shows, averaged over the neighbouring segments
/// ([`crate::numerics::pspline::PSpline::bias_aware`]): on synthetic zones
/// with known truth (docs/data.md, "Calibration") the sandwich alone
/// covered the truth at 84-94 % (2 sigma) where the zone bends near the
/// bottom, with kappa1 off by up to 17 standard deviations.
pub fn frame_std(fol: &SampledFoliation, h: f64, z: f64) -> Result<FrameStd, Undefined> {
    // One evaluation of the budget for the gate and the bars: |grad
    // omega|'s error bar is the cautious one of `SampledField::grad_omega_std`.
    let ([t, k1, k3], grad_omega) = fol.admit_with(h, z, |g, hs| {
        let (theta, grad) = theta_duals(g, hs);
        let [k1, k3] = curvatures(theta, grad);
        let ws = [
            weights(theta),
            weights(k1),
            weights(k3),
            grad_omega_weights(g),
        ];
        let [t, k1, k3, (b, posterior)] = fol.field.spline().bias_aware_with_posterior(h, z, &ws);
        let grad_omega = posterior.max(b.total());
        (grad_omega, ([t.0, k1.0, k3.0], grad_omega))
    })?;
    Ok(FrameStd {
        theta: t.total(),
        kappa1: k1.total(),
        kappa3: k3.total(),
        grad_omega,
        theta_noise: t.noise,
    })
}

/// [`frame_std`] at each point, on the calling thread; `out` must have the
/// points' length.
pub fn bulk_frame_std(
    fol: &SampledFoliation,
    points: &[[f64; 2]],
    out: &mut [Result<FrameStd, Undefined>],
) -> crate::error::Result<()> {
    crate::kernel::batch::same_length(points.len(), out.len())?;
    for (o, p) in out.iter_mut().zip(points) {
        *o = frame_std(fol, p[0], p[1]);
    }
    Ok(())
}

/// theta(h, z) = t0 + th (h - h0) + tz (z - z0): an angle field with a given
/// jet at (h0, z0).
struct LinearAngle {
    jet: [f64; 3],
    at: [f64; 2],
}

impl ScalarField for LinearAngle {
    fn value<D: DualF64>(&self, h: D, z: D) -> D {
        (h - self.at[0]) * self.jet[1] + (z - self.at[1]) * self.jet[2] + self.jet[0]
    }
}

/// The theta jet p = (theta, d_h theta, d_z theta) of a sampled foliation
/// at (h, z), theta turned by pi when `flip`, and the weights of each over
/// omega's jet (its linear change with the fit, [`JetWeights`]).
pub fn theta_jet_weights(
    fol: &SampledFoliation,
    flip: bool,
    h: f64,
    z: f64,
) -> Result<([f64; 3], [JetWeights; 3]), Undefined> {
    fol.admit(h, z)?;
    let (_, theta, grad) = theta_sensitivity(fol, h, z);
    let t0 = if flip { turn(theta.re) } else { theta.re };
    Ok((
        [t0, grad[0].re, grad[1].re],
        [weights(theta), weights(grad[0]), weights(grad[1])],
    ))
}

/// R and dR/dp at (h, z) on sheets whose theta jet there is `jet`
/// (theta, d_h theta, d_z theta), for the parameters `params` of `stress`:
/// what [`crate::kernel::jacobian::residual_jacobian`] gives on a
/// foliation with that jet.
pub fn residual_jacobian_at_jet<S2: ParametricStress>(
    geometry: Geometry,
    jet: [f64; 3],
    stress: &S2,
    body: BodyForce,
    params: &[f64],
    h: f64,
    z: f64,
) -> crate::error::Result<Result<ResidualJacobian, Undefined>> {
    let f = Fixed(AngleField(LinearAngle { jet, at: [h, z] }));
    residual_jacobian(geometry, &f, stress, body, params, h, z)
}

/// dR_k/dp_m, the sensitivity of the residual components to the theta jet
/// p = (theta, d_h theta, d_z theta) at (h, z), by central differences of
/// the residual kernel (relative step 1e-5; the residual depends on the
/// foliation only through this jet). Shared by the error bars of every data
/// model.
pub fn residual_jet_sensitivity<S2: StressModel>(
    p0: [f64; 3],
    stress: &S2,
    body: BodyForce,
    geometry: Geometry,
    h: f64,
    z: f64,
) -> Result<[[f64; 3]; 3], Undefined> {
    let scale = [1.0, p0[1].abs().max(1.0), p0[2].abs().max(1.0)];
    let r = |p: [f64; 3]| {
        let f = AngleField(LinearAngle { jet: p, at: [h, z] });
        residual_with(geometry, &f, stress, body, h, z).map(|v| v.residual)
    };
    let mut d = [[0.0; 3]; 3];
    for m in 0..3 {
        let step = 1e-5 * scale[m];
        let (mut a, mut b) = (p0, p0);
        a[m] += step;
        b[m] -= step;
        let (ra, rb) = (r(a)?, r(b)?);
        for k in 0..3 {
            d[k][m] = (ra[k] - rb[k]) / (2.0 * step);
        }
    }
    Ok(d)
}

/// d^2 R_k / dp_a dp_b, the curvature of the residual components in the
/// theta jet p = (theta, d_h theta, d_z theta) at (h, z), by central
/// differences of the residual kernel (relative step 1e-3: truncation
/// ~1e-6 relative, ample for the second-order term of a variance).
pub fn residual_jet_curvature<S2: StressModel>(
    p0: [f64; 3],
    stress: &S2,
    body: BodyForce,
    geometry: Geometry,
    h: f64,
    z: f64,
) -> Result<[[[f64; 3]; 3]; 3], Undefined> {
    let step = [1.0, p0[1].abs().max(1.0), p0[2].abs().max(1.0)].map(|s| 1e-3 * s);
    let r = |da: [f64; 3]| {
        let p = [p0[0] + da[0], p0[1] + da[1], p0[2] + da[2]];
        let f = AngleField(LinearAngle { jet: p, at: [h, z] });
        residual_with(geometry, &f, stress, body, h, z).map(|v| v.residual)
    };
    let at = |a: usize, sa: f64, b: usize, sb: f64| {
        let mut d = [0.0; 3];
        d[a] += sa * step[a];
        d[b] += sb * step[b];
        r(d)
    };
    let mut out = [[[0.0; 3]; 3]; 3];
    let centre = r([0.0; 3])?;
    for a in 0..3 {
        for b in a..3 {
            let v: [f64; 3] = if a == b {
                let (p, m) = (at(a, 1.0, a, 0.0)?, at(a, -1.0, a, 0.0)?);
                std::array::from_fn(|k| (p[k] - 2.0 * centre[k] + m[k]) / (step[a] * step[a]))
            } else {
                let (pp, pm) = (at(a, 1.0, b, 1.0)?, at(a, 1.0, b, -1.0)?);
                let (mp, mm) = (at(a, -1.0, b, 1.0)?, at(a, -1.0, b, -1.0)?);
                std::array::from_fn(|k| (pp[k] - pm[k] - mp[k] + mm[k]) / (4.0 * step[a] * step[b]))
            };
            for k in 0..3 {
                out[k][a][b] = v[k];
                out[k][b][a] = v[k];
            }
        }
    }
    Ok(out)
}

/// The standard deviations of the residual components (R1, R2, R3) of a
/// sampled foliation with the stress law `stress` at (h, z); `flip` as in
/// [`crate::model::foliation::Oriented`] (e1, e3 reversed: theta + pi).
pub fn residual_std<S2: StressModel>(
    fol: &SampledFoliation,
    flip: bool,
    stress: &S2,
    body: BodyForce,
    geometry: Geometry,
    h: f64,
    z: f64,
) -> Result<[f64; 3], Undefined> {
    residual_functionals(fol, flip, stress, body, geometry, h, z).map(|(s, _)| s)
}

/// [`residual_std`] with the residual components' weights over omega's
/// jet (their first-order change with the fit, for correlations).
pub fn residual_functionals<S2: StressModel>(
    fol: &SampledFoliation,
    flip: bool,
    stress: &S2,
    body: BodyForce,
    geometry: Geometry,
    h: f64,
    z: f64,
) -> Result<([f64; 3], [JetWeights; 3]), Undefined> {
    fol.admit(h, z)?;
    let (_, theta, grad) = theta_sensitivity(fol, h, z);
    let t0 = if flip { turn(theta.re) } else { theta.re };
    let d = residual_jet_sensitivity([t0, grad[0].re, grad[1].re], stress, body, geometry, h, z)?;
    let p = [theta, grad[0], grad[1]];
    let w = |k: usize| {
        let mut acc = [0.0; 6];
        for (m, pm) in p.iter().enumerate() {
            for (a, wa) in acc.iter_mut().zip(weights(*pm)) {
                *a += d[k][m] * wa;
            }
        }
        acc
    };
    let ws = [w(0), w(1), w(2)];
    let first = fol.field.error_bars(h, z, &ws);
    // The second order in the jet's errors d (covariance C, noise and
    // bias), with H the residual's curvature in the jet: R is not linear in
    // the jet where a term is a product of two small estimates (with nu =
    // 1 + c theta, R3 = -c theta P kappa1 near theta = 0), and there the
    // first-order bar alone was 20 times too small on the calibration zones.
    // The quadratic term d^T H d / 2 has variance tr((H C)^2) / 2, and the
    // first-order term is taken with the slope at the estimate, which is
    // itself off by H d; tr((H C)^2) in all, half for each, kept the largest
    // pull of R on the calibration zones below 4 (1/2 alone: 5.8).
    let cov = jet_covariance(
        fol,
        h,
        z,
        [weights(theta), weights(grad[0]), weights(grad[1])],
    );
    let hess = residual_jet_curvature([t0, grad[0].re, grad[1].re], stress, body, geometry, h, z)?;
    let std = std::array::from_fn(|k| {
        // tr((H C)^2) = tr(M M), M = H C.
        let m = mul3(&hess[k], &cov);
        let mm = mul3(&m, &m);
        let trace: f64 = (0..3).map(|a| mm[a][a]).sum();
        (first[k] * first[k] + trace.max(0.0)).sqrt()
    });
    Ok((std, ws))
}

/// The covariance of three functionals of omega's jet (their bias-aware
/// error bars; the off-diagonal terms from the bars of the pairwise sums,
/// var(a + b) = var(a) + var(b) + 2 cov(a, b)).
fn jet_covariance(fol: &SampledFoliation, h: f64, z: f64, w: [[f64; 6]; 3]) -> [[f64; 3]; 3] {
    let sum = |a: usize, b: usize| -> [f64; 6] { std::array::from_fn(|e| w[a][e] + w[b][e]) };
    let [s0, s1, s2, s01, s02, s12] =
        fol.field
            .error_bars(h, z, &[w[0], w[1], w[2], sum(0, 1), sum(0, 2), sum(1, 2)]);
    let var = [s0 * s0, s1 * s1, s2 * s2];
    let cov = |sab: f64, a: usize, b: usize| {
        // Bias-aware bars are no exact quadratic form: keep |corr| <= 1.
        let c = 0.5 * (sab * sab - var[a] - var[b]);
        let m = (var[a] * var[b]).sqrt();
        c.clamp(-m, m)
    };
    let (c01, c02, c12) = (cov(s01, 0, 1), cov(s02, 0, 2), cov(s12, 1, 2));
    [[var[0], c01, c02], [c01, var[1], c12], [c02, c12, var[2]]]
}

fn mul3(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}
