//! Which parameters balance a foliation: minimise the weighted sum of
//! squared residual components, sum over points and c of w_c R_c(p)^2, with
//! R = div(sigma) - F from eq. (18) (`eq:euler`) and dR/dp from one AD
//! evaluation ([`crate::kernel::jacobian`]), by Levenberg-Marquardt (the
//! MINPACK port of the `levenberg-marquardt` crate).
//!
//! * Bounds by the MINUIT transformations: an internal unbounded u with
//!   p = lo + (hi - lo)(sin u + 1)/2 (both bounds), p = lo - 1 + sqrt(u^2 + 1)
//!   (lower only), p = hi + 1 - sqrt(u^2 + 1) (upper only). The optimiser
//!   sees dR/du = dR/dp dp/du; errors are reported in p.
//! * Standard errors from the Gauss-Newton covariance at the end,
//!   cov = s^2 (J^T W J)^-1, s^2 = SSR_used / (m_used - k), where the sums run
//!   over the residual components that depend on the parameters (a component
//!   that no parameter moves, such as R1 and R3 of a hydrostatic law with
//!   nu = 1, carries no information about them and would only dilute s^2).
//!   The residual of a formula foliation is not random: s^2 then measures the
//!   model error, and the standard error is a scale, not a calibrated
//!   interval (docs/theory.md).
//! * Identifiability: the singular values of J with unit-norm columns; a
//!   direction with s_min / s_max below [`BalanceOptions::rank_tol`] is a
//!   combination of parameters that the residual does not determine. It is
//!   reported, the parameters in it get no value or error, and the fit does
//!   not count as converged.
//! * A point where the residual is undefined at the start is left out (and
//!   counted); one that becomes undefined at a trial step rejects the step.
//! * [`ResidualScale`]: the residual as a force density (default) or each
//!   component relative to the stress it balances (R1/P', R2/tau, R3/P).
//!   On the absolute scale tau -> 0 always balances e2, so an overall factor
//!   of mu runs to its lower bound when the sheets cannot be balanced; on the
//!   relative scale such a factor drops out and is reported undetermined.

// Index loops over (component, parameter) read like the formulas.
#![allow(clippy::needless_range_loop)]

mod covariance;
pub mod data;
mod outcome;
pub mod refits;

use crate::error::{Error, Result, Undefined};
use crate::kernel::jacobian::{residual_jacobian_into, ResidualJacobian};
use crate::model::constitutive::BodyForce;
use crate::model::geometry::Geometry;
use crate::model::parametric::{FreeParameter, ParametricFoliation, ParametricStress, MAX_FREE};
use crate::quantity::Quantity;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use nalgebra_lm::{storage::Owned, DMatrix as LmMatrix, DVector as LmVector, Dyn};

/// What is minimised: the residual as a force density, or relative to the
/// stress each component balances.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum ResidualScale {
    /// R = div(sigma) - F (units of rho g). A law's overall factor then
    /// scales R2, and the least-squares optimum of a law that cannot balance
    /// the sheets runs to tau -> 0.
    Absolute,
    /// (R1/P', R2/tau, R3/P) (units 1/length): the e2 balance of `eq:euler`
    /// divided by tau is d ln(tau)/dx^3 + kappa1 - 2 cos(theta)/r, which no
    /// overall factor of mu changes (such a factor is then undetermined).
    Stress,
}

/// Per point, component and parameter: the magnitude of the terms that make
/// up dR/dp (to detect a derivative that is zero but for rounding).
type Terms = [[f64; MAX_FREE]; 3];

/// `v` with its residual and Jacobian divided by the stress each component
/// balances (quotient rule), with the magnitudes of the quotient rule's two
/// terms, or `None` where that stress is 0.
fn relative(v: &ResidualJacobian, k: usize) -> Option<(ResidualJacobian, Terms)> {
    let mut out = *v;
    let mut terms = [[0.0; MAX_FREE]; 3];
    // e1 balances P', e2 tau, e3 P.
    for (c, s) in [(0, 0), (1, 2), (2, 1)] {
        let sv = v.stress[s];
        if sv == 0.0 || !sv.is_finite() {
            return None;
        }
        out.residual[c] = v.residual[c] / sv;
        for j in 0..k {
            let (a, b) = (
                v.jacobian[c][j] / sv,
                v.residual[c] * v.stress_jacobian[s][j] / (sv * sv),
            );
            out.jacobian[c][j] = a - b;
            terms[c][j] = a.abs() + b.abs();
        }
    }
    Some((out, terms))
}

/// Apply `scale` to every evaluated point in place; `terms` receives the
/// magnitudes of the terms of each derivative (|dR/dp| itself on the
/// absolute scale).
fn apply_scale(
    out: &mut [std::result::Result<ResidualJacobian, Undefined>],
    terms: &mut Vec<Terms>,
    scale: ResidualScale,
    k: usize,
) {
    terms.clear();
    for o in out.iter_mut() {
        let t = match (scale, &*o) {
            (_, Err(_)) => [[0.0; MAX_FREE]; 3],
            (ResidualScale::Absolute, Ok(v)) => v.jacobian.map(|row| row.map(f64::abs)),
            (ResidualScale::Stress, Ok(v)) => match relative(v, k) {
                Some((r, t)) => {
                    *o = Ok(r);
                    t
                }
                None => {
                    *o = Err(Undefined::NonFinite {
                        what: "the residual relative to the stress (a stress component is 0 here)",
                    });
                    [[0.0; MAX_FREE]; 3]
                }
            },
        };
        terms.push(t);
    }
}

/// Settings of a balance fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BalanceOptions {
    /// Weights w_c of the components (R1, R2, R3); non-negative, not all 0.
    pub weights: [f64; 3],
    /// The residual as a force density or relative to the stress.
    pub scale: ResidualScale,
    /// Relative tolerance of the objective and of the parameters (MINPACK's
    /// ftol and xtol).
    pub tolerance: f64,
    /// Most residual evaluations.
    pub max_evaluations: usize,
    /// Relative singular value below which a parameter combination counts as
    /// undetermined.
    pub rank_tol: f64,
    /// With sheets from data: refits over draws of the data's noise that
    /// give the noise part of the errors ([`refits`]); 0 takes the linear
    /// propagation ([`data`]).
    pub noise_draws: usize,
}

impl Default for BalanceOptions {
    fn default() -> Self {
        BalanceOptions {
            weights: [1.0; 3],
            scale: ResidualScale::Absolute,
            tolerance: 1e-12,
            max_evaluations: 400,
            rank_tol: 1e-8,
            noise_draws: refits::DEFAULT_NOISE_DRAWS,
        }
    }
}

/// One fitted parameter.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct FittedParameter {
    /// Its name.
    pub name: String,
    /// The value found; `None` when it lies in an undetermined combination.
    pub value: Option<f64>,
    /// Where the optimiser stopped (also for undetermined parameters).
    pub value_at_stop: f64,
    /// Standard error; `None` when undetermined or when no degree of freedom
    /// is left (m_used <= k). With sheets from data, the data's
    /// ([`BalanceReport::data`]); else the residual scatter's.
    pub std: Option<f64>,
    /// The standard error from the scatter of the residual, s^2 (J^T W
    /// J)^-1, which treats the residual as independent noise.
    pub scatter_std: Option<f64>,
    /// The starting value.
    pub start: f64,
    /// Within 1e-9 (relative) of a bound at the end.
    pub at_bound: bool,
}

/// A combination sum_j c_j dp_j that the residual does not see.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Undetermined {
    /// (parameter, coefficient): the residual does not change (to the rank
    /// tolerance) along dp proportional to these coefficients, in the
    /// parameters' own units, unit norm; coefficients below 1e-3 left out.
    pub combination: Vec<(String, f64)>,
    /// s / s_max of this direction.
    pub relative_singular_value: f64,
}

/// The result of [`balance`].
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct BalanceReport {
    /// What was minimised.
    pub scale: ResidualScale,
    /// The free parameters in the order given.
    pub parameters: Vec<FittedParameter>,
    /// Correlation matrix of the determined parameters (`None` entries for
    /// undetermined ones).
    pub correlation: Vec<Vec<Option<f64>>>,
    /// sqrt(sum_points sum_c w_c R_c^2 / points) at the start.
    pub residual_rms_start: f64,
    /// The same at the end.
    pub residual_rms: f64,
    /// Largest sqrt(sum_c w_c R_c^2) over the points at the end.
    pub residual_max: f64,
    /// Residual evaluations (each also gives the Jacobian).
    pub iterations: usize,
    /// The optimiser stopped on a convergence test, every value is finite
    /// and every parameter is determined.
    pub converged: bool,
    /// Why it stopped, in words.
    pub reason: String,
    /// Points given.
    pub points: usize,
    /// Points left out because the residual is undefined there at the start.
    pub undefined_points: usize,
    /// Residual components that depend on the parameters (m_used), the
    /// ones the standard errors use.
    pub residuals_used: usize,
    /// Weighted residual components at the defined points (m), the ones the
    /// information criteria count.
    pub residuals: usize,
    /// s^2 = SSR_used / (m_used - k), when m_used > k.
    pub residual_variance: Option<f64>,
    /// Akaike's criterion, m ln(SSR/m) + 2k over all weighted components
    /// (`None` when SSR = 0).
    pub aic: Option<f64>,
    /// Schwarz's criterion, m ln(SSR/m) + k ln(m).
    pub bic: Option<f64>,
    /// Combinations the residual does not determine.
    pub undetermined: Vec<Undetermined>,
    /// With sheets from data: the parameters' errors from the data
    /// ([`data::data_errors`]); `parameters[j].std` is then the larger of
    /// `data.std[j]` and the residual scatter's `parameters[j].scatter_std`.
    pub data: Option<data::DataErrors>,
    /// Why the balance found is trivial, when it is: the fitted stress has
    /// no shear stress at the points (tau = 0: an isotropic stress, which
    /// shears nothing and balances any sheets), or no stress at all. Such a
    /// fit does not count as converged.
    pub degenerate: Option<String>,
}

/// The question a balance fit answers, in words: does the law `mu` (or,
/// with `None`, the given stress fields), with the free parameters fitted,
/// balance the sheets at the points?
pub fn question(mu: Option<&str>, free: &[FreeParameter]) -> String {
    let names: Vec<&str> = free.iter().map(|f| f.name.as_str()).collect();
    let what = match mu {
        Some(mu) => format!("mu = {mu}"),
        None => "these stress fields".into(),
    };
    format!(
        "does {what}, with {} fitted, balance the sheets at these points?",
        names.join(", ")
    )
}

/// The answer of a fit to [`question`], in words.
pub fn answer(r: &BalanceReport) -> String {
    match (&r.degenerate, r.converged) {
        (Some(_), _) => "no balance with a shear stress: the least-squares optimum is the trivial stress with tau = 0, which balances any sheets; to fit the law's shape without its overall factor, minimise the residual relative to the stress (R1/P', R2/tau, R3/P)".into(),
        (None, true) => match r.data.as_ref().and_then(|d| d.goodness.as_ref()) {
            Some(g) if g.consistent => format!(
                "yes, within the data's noise (chi2/dof = {:.3}, p = {:.2e}); the residual RMS is {:.3e}",
                g.chi2_per_dof, g.p_value, r.residual_rms
            ),
            Some(g) if g.dof > 0.0 => format!(
                "no: the best balance of this form leaves a residual beyond the data's noise (chi2/dof = {:.3}, p = {:.2e}; RMS {:.3e})",
                g.chi2_per_dof, g.p_value, r.residual_rms
            ),
            _ => format!(
                "the best balance of this form leaves a residual RMS of {:.3e} (in rho g; {:.3e} at the start)",
                r.residual_rms, r.residual_rms_start
            ),
        },
        (None, false) => format!("undecided: {}", r.reason),
    }
}

/// Relative shear stress max |tau| / max(|P|, |P'|) over the points at or
/// below which the fitted stress counts as having no shear stress.
pub const DEGENERATE_SHEAR: f64 = 1e-9;

/// Why the stress at `out` is degenerate for a balance, if it is: no stress
/// at all, or no shear stress (see [`BalanceReport::degenerate`]).
fn degeneracy(out: &[std::result::Result<ResidualJacobian, Undefined>]) -> Option<String> {
    let (mut tau, mut p) = (0.0f64, 0.0f64);
    for v in out.iter().flatten() {
        tau = tau.max(v.stress[2].abs());
        p = p.max(v.stress[0].abs()).max(v.stress[1].abs());
    }
    if tau == 0.0 && p == 0.0 {
        Some("the fitted stress vanishes at every point".into())
    } else if tau <= DEGENERATE_SHEAR * p {
        Some(format!(
            "the fitted law has no shear stress at the points (max |tau|/P = {:.1e}): the stress is isotropic, shears nothing and balances any sheets",
            tau / p
        ))
    } else {
        None
    }
}

/// The map from the optimiser's unbounded u to a parameter p in [lo, hi].
#[derive(Clone, Copy, Debug)]
enum Transform {
    Free,
    Both(f64, f64),
    Lower(f64),
    Upper(f64),
}

impl Transform {
    fn of(f: &FreeParameter) -> Self {
        match (f.lower.is_finite(), f.upper.is_finite()) {
            (true, true) => Transform::Both(f.lower, f.upper),
            (true, false) => Transform::Lower(f.lower),
            (false, true) => Transform::Upper(f.upper),
            (false, false) => Transform::Free,
        }
    }

    /// p(u) and dp/du.
    fn forward(self, u: f64) -> (f64, f64) {
        match self {
            Transform::Free => (u, 1.0),
            Transform::Both(lo, hi) => {
                let (s, c) = u.sin_cos();
                (lo + 0.5 * (hi - lo) * (s + 1.0), 0.5 * (hi - lo) * c)
            }
            Transform::Lower(lo) => {
                let q = (u * u + 1.0).sqrt();
                (lo - 1.0 + q, u / q)
            }
            Transform::Upper(hi) => {
                let q = (u * u + 1.0).sqrt();
                (hi + 1.0 - q, -u / q)
            }
        }
    }

    fn inverse(self, p: f64) -> f64 {
        match self {
            Transform::Free => p,
            Transform::Both(lo, hi) => (2.0 * (p - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0).asin(),
            Transform::Lower(lo) => ((p - lo + 1.0).powi(2) - 1.0).max(0.0).sqrt(),
            Transform::Upper(hi) => ((hi - p + 1.0).powi(2) - 1.0).max(0.0).sqrt(),
        }
    }
}

struct Problem<'a, F, S> {
    geometry: Geometry,
    foliation: &'a F,
    stress: &'a S,
    body: BodyForce,
    points: Vec<[f64; 2]>,
    sqrt_w: [f64; 3],
    transforms: Vec<Transform>,
    u: Vec<f64>,
    p: Vec<f64>,
    dp_du: Vec<f64>,
    out: Vec<std::result::Result<ResidualJacobian, Undefined>>,
    terms: Vec<Terms>,
    /// The value given to a component at a point that became undefined: large
    /// enough that the step is rejected.
    penalty: f64,
    scale: ResidualScale,
}

impl<F: ParametricFoliation + Sync, S: ParametricStress + Sync> Problem<'_, F, S> {
    fn evaluate(&mut self) {
        for (j, t) in self.transforms.iter().enumerate() {
            let (p, d) = t.forward(self.u[j]);
            self.p[j] = p;
            self.dp_du[j] = d;
        }
        // The lengths match by construction and k <= MAX_FREE was checked.
        let _ = residual_jacobian_into(
            self.geometry,
            self.foliation,
            self.stress,
            self.body,
            &self.p,
            &self.points,
            &mut self.out,
        );
        apply_scale(&mut self.out, &mut self.terms, self.scale, self.u.len());
    }
}

impl<F: ParametricFoliation + Sync, S: ParametricStress + Sync> LeastSquaresProblem<f64, Dyn, Dyn>
    for Problem<'_, F, S>
{
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &LmVector<f64>) {
        self.u.copy_from_slice(x.as_slice());
        self.evaluate();
    }

    fn params(&self) -> LmVector<f64> {
        LmVector::from_column_slice(&self.u)
    }

    fn residuals(&self) -> Option<LmVector<f64>> {
        let mut r = LmVector::zeros(3 * self.points.len());
        for (i, o) in self.out.iter().enumerate() {
            for c in 0..3 {
                r[3 * i + c] = match o {
                    Ok(v) => self.sqrt_w[c] * v.residual[c],
                    Err(_) => self.penalty,
                };
            }
        }
        Some(r)
    }

    fn jacobian(&self) -> Option<LmMatrix<f64>> {
        let k = self.u.len();
        let mut jac = LmMatrix::zeros(3 * self.points.len(), k);
        for (i, o) in self.out.iter().enumerate() {
            // Only accepted steps ask for the Jacobian, and an accepted step
            // has every point defined.
            let v = o.as_ref().ok()?;
            for c in 0..3 {
                for j in 0..k {
                    jac[(3 * i + c, j)] = self.sqrt_w[c] * v.jacobian[c][j] * self.dp_du[j];
                }
            }
        }
        Some(jac)
    }
}

fn reason_text(t: &TerminationReason) -> String {
    match t {
        TerminationReason::User(what) => format!("the {what} could not be evaluated"),
        TerminationReason::Numerical(what) => format!("a non-finite {what} appeared"),
        TerminationReason::ResidualsZero => "the residual is exactly zero".into(),
        TerminationReason::Orthogonal => {
            "the residual is orthogonal to the Jacobian's columns (gradient test)".into()
        }
        TerminationReason::Converged { ftol, xtol } => match (ftol, xtol) {
            (true, true) => {
                "converged: relative change of the objective and of the parameters below tolerance"
                    .into()
            }
            (true, false) => "converged: relative change of the objective below tolerance".into(),
            _ => "converged: relative change of the parameters below tolerance".into(),
        },
        TerminationReason::NoImprovementPossible(what) => {
            format!("no further improvement possible at machine precision ({what})")
        }
        TerminationReason::LostPatience => "stopped at the limit of residual evaluations".into(),
        TerminationReason::NoParameters => "no parameters".into(),
        TerminationReason::NoResiduals => "no residuals".into(),
        TerminationReason::WrongDimensions(what) => format!("wrong dimensions of the {what}"),
    }
}

/// Weighted sum of squares and the largest point norm over `out`.
fn sums(out: &[std::result::Result<ResidualJacobian, Undefined>], w: [f64; 3]) -> (f64, f64) {
    let (mut ssr, mut max) = (0.0, 0.0f64);
    for v in out.iter().flatten() {
        let s: f64 = (0..3).map(|c| w[c] * v.residual[c] * v.residual[c]).sum();
        ssr += s;
        max = max.max(s.sqrt());
    }
    (ssr, max)
}

/// Fit the free parameters so that the residual of eq. (18) vanishes at
/// `points` as nearly as it can, in the sense of least squares.
///
/// Errors (bad input): no free parameter, more than
/// [`crate::model::parametric::MAX_FREE`], bad weights or options, no point
/// where the residual is defined at the start.
#[allow(clippy::too_many_arguments)]
pub fn balance<F, S>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    free: &[FreeParameter],
    points: &[[f64; 2]],
    options: &BalanceOptions,
) -> Result<BalanceReport>
where
    F: ParametricFoliation + Sync,
    S: ParametricStress + Sync,
{
    check_options(options)?;
    let w = options.weights;
    let k = free.len();
    let start: Vec<f64> = free.iter().map(|f| f.start).collect();
    let mut out0 = vec![Err(Undefined::DegenerateGradient); points.len()];
    residual_jacobian_into(geometry, foliation, stress, body, &start, points, &mut out0)?;
    apply_scale(&mut out0, &mut Vec::new(), options.scale, k);
    let defined: Vec<[f64; 2]> = points
        .iter()
        .zip(&out0)
        .filter(|(_, o)| o.is_ok())
        .map(|(p, _)| *p)
        .collect();
    if defined.is_empty() {
        return Err(Error::Invalid(format!(
            "the residual is undefined at all {} points at the starting values: nothing to fit",
            points.len()
        )));
    }
    let out0: Vec<_> = out0.into_iter().filter(|o| o.is_ok()).collect();
    let n = defined.len();
    let (ssr0, _) = sums(&out0, w);
    let transforms: Vec<Transform> = free.iter().map(Transform::of).collect();
    let u0: Vec<f64> = transforms
        .iter()
        .zip(&start)
        .map(|(t, p)| t.inverse(*p))
        .collect();
    let mut problem = Problem {
        geometry,
        foliation,
        stress,
        body,
        points: defined,
        sqrt_w: w.map(f64::sqrt),
        transforms,
        u: u0.clone(),
        p: start.clone(),
        dp_du: vec![1.0; k],
        out: out0,
        terms: Vec::new(),
        penalty: 1e3 * (ssr0.sqrt() + 1.0),
        scale: options.scale,
    };
    let (iterations, termination) = if k == 0 {
        (1, None)
    } else {
        problem.set_params(&LmVector::from_column_slice(&u0));
        let lm = LevenbergMarquardt::new()
            .with_ftol(options.tolerance)
            .with_xtol(options.tolerance)
            .with_gtol(0.0)
            .with_patience(options.max_evaluations.div_ceil(k + 1).max(1));
        let (solved, report) = lm.minimize(problem);
        problem = solved;
        (report.number_of_evaluations, Some(report.termination))
    };
    // Evaluate once more at the final parameters: the optimiser may stop
    // after a rejected trial step.
    let u_end = problem.u.clone();
    problem.set_params(&LmVector::from_column_slice(&u_end));
    let end = outcome::End {
        free,
        p: problem.p.clone(),
        weights: w,
        sqrt_w: problem.sqrt_w,
        termination,
        iterations,
        ssr0,
        points: points.len(),
        defined: n,
    };
    Ok(end.report(&mut problem.out, &problem.terms, options))
}

/// The weights and the tolerance, checked.
fn check_options(options: &BalanceOptions) -> Result<()> {
    let w = options.weights;
    if w.iter().any(|v| !(v.is_finite() && *v >= 0.0)) || w.iter().all(|v| *v == 0.0) {
        return Err(Error::Malformed {
            quantity: Quantity::Weights,
            text: format!("{},{},{}", w[0], w[1], w[2]),
            reason: "must be three finite non-negative numbers, not all 0".into(),
        });
    }
    crate::error::ensure(
        Quantity::Tolerance,
        options.tolerance,
        options.tolerance > 0.0 && options.tolerance < 1.0,
        "must lie in (0, 1)",
    )?;
    Ok(())
}

/// The seed of the noise draws of [`refits::noise_refits`] (fixed: the
/// same data give the same errors).
pub const NOISE_SEED: u64 = 0x5eed;

/// [`balance`] of a parametric scene at `points`; with sheets from data,
/// the standard errors and correlations are the data's
/// ([`BalanceReport::use_data_errors`]), their noise part from
/// `options.noise_draws` refits ([`refits`]).
pub fn balance_scene(
    sc: &crate::model::parametric::ParametricScene,
    points: &[[f64; 2]],
    options: &BalanceOptions,
) -> Result<BalanceReport> {
    let mut r = balance(
        sc.geometry,
        &sc.foliation,
        &sc.stress,
        sc.body,
        &sc.free,
        points,
        options,
    )?;
    if let Some((fol, flip)) = sc.sampled() {
        let at: Vec<f64> = r.parameters.iter().map(|p| p.value_at_stop).collect();
        let defined = defined_points(sc, &at, points, options.scale)?;
        let ds = data::DataScene {
            geometry: sc.geometry,
            foliation: fol,
            flip,
            stress: &sc.stress,
            body: sc.body,
        };
        let (drawn, coarser) = match (options.noise_draws, &r.degenerate) {
            (_, Some(_)) => (None, None),
            (n, None) => (
                match n {
                    0 => None,
                    n => refits::noise_refits(sc, &defined, options, &at, n, NOISE_SEED)?,
                },
                refits::resolution_refits(sc, &defined, options, &at)?,
            ),
        };
        r.use_data_errors(&ds, &defined, options, drawn.as_ref(), coarser.as_ref())?;
    }
    Ok(r)
}

/// The `points` where the residual of `sc` is defined at the parameter
/// values `at` (e.g. the fitted ones), on `scale`.
pub fn defined_points(
    sc: &crate::model::parametric::ParametricScene,
    at: &[f64],
    points: &[[f64; 2]],
    scale: ResidualScale,
) -> Result<Vec<[f64; 2]>> {
    let rows = point_residuals(
        sc.geometry,
        &sc.foliation,
        &sc.stress,
        sc.body,
        at,
        points,
        scale,
    )?;
    Ok(points
        .iter()
        .zip(&rows)
        .filter(|(_, r)| r.is_ok())
        .map(|(p, _)| *p)
        .collect())
}

impl BalanceReport {
    /// Akaike's criterion with the data's effective count: T nu / m + 2 k,
    /// the chi^2 of the residual over its error bars scaled to the
    /// effective number of independent values (`kernel::goodness`); `None`
    /// without sheets from data.
    pub fn effective_aic(&self) -> Option<f64> {
        let g = self.data.as_ref()?.goodness.as_ref()?;
        Some(g.chi2 * g.effective_values / g.values as f64 + 2.0 * self.parameters.len() as f64)
    }

    /// Replace the standard errors and correlations by those from the data
    /// behind the sheets `sc` ([`data::data_errors`]), at the points where
    /// the residual is defined at the fitted values.
    pub fn use_data_errors<S: ParametricStress + Sync>(
        &mut self,
        sc: &data::DataScene<'_, S>,
        points: &[[f64; 2]],
        options: &BalanceOptions,
        refits: Option<&refits::NoiseRefits>,
        resolution: Option<&refits::Resolution>,
    ) -> Result<()> {
        if self.degenerate.is_some() {
            return Ok(());
        }
        let params: Vec<f64> = self.parameters.iter().map(|p| p.value_at_stop).collect();
        let determined: Vec<bool> = self.parameters.iter().map(|p| p.value.is_some()).collect();
        let e = data::data_errors(
            sc,
            &params,
            points,
            options,
            &determined,
            refits,
            resolution,
        )?;
        // The larger of the data's error and the residual scatter's: the
        // propagation linearises at the estimate and its bias estimate can
        // miss a smoothing bias that the residual's scatter shows (on a
        // planar zone with a law that balances it, q was 2 standard errors
        // of the data off on average, within the scatter's error).
        for (p, s) in self.parameters.iter_mut().zip(&e.std) {
            p.std = match (*s, p.scatter_std) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            };
        }
        self.correlation = e.correlation.clone();
        self.data = Some(e);
        Ok(())
    }
}

/// The residual at each point for parameter values `params` (e.g. the
/// fitted ones), on `scale`: R, theta and dR/dp per point, or why it is
/// undefined.
#[allow(clippy::too_many_arguments)]
pub fn point_residuals<F, S>(
    geometry: Geometry,
    foliation: &F,
    stress: &S,
    body: BodyForce,
    params: &[f64],
    points: &[[f64; 2]],
    scale: ResidualScale,
) -> Result<Vec<std::result::Result<ResidualJacobian, Undefined>>>
where
    F: ParametricFoliation + Sync,
    S: ParametricStress + Sync,
{
    let mut out = vec![Err(Undefined::DegenerateGradient); points.len()];
    residual_jacobian_into(geometry, foliation, stress, body, params, points, &mut out)?;
    apply_scale(&mut out, &mut Vec::new(), scale, params.len());
    Ok(out)
}

/// Laws fitted on the same sheets and points, ranked: the order of
/// `reports` by Akaike's criterion, with sheets from data the effective one
/// ([`BalanceReport::effective_aic`]), else over the used residual
/// components (an exactly zero residual, AIC = None, ranks first), ties by
/// residual RMS;
/// degenerate fits (no shear stress: a trivial balance) rank last.
/// Only meaningful when [`comparable`] holds.
pub fn rank(reports: &[&BalanceReport]) -> Vec<usize> {
    // With sheets from data every fit has the effective criterion.
    let effective = reports.iter().all(|r| r.effective_aic().is_some());
    let key = |r: &BalanceReport| match effective {
        true => r.effective_aic().unwrap_or(f64::INFINITY),
        false => r.aic.unwrap_or(f64::NEG_INFINITY),
    };
    let mut order: Vec<usize> = (0..reports.len()).collect();
    order.sort_by(|&a, &b| {
        let (ra, rb) = (reports[a], reports[b]);
        ra.degenerate
            .is_some()
            .cmp(&rb.degenerate.is_some())
            .then(key(ra).total_cmp(&key(rb)))
            .then(ra.residual_rms.total_cmp(&rb.residual_rms))
    });
    order
}

/// Whether information criteria of these fits can be compared: the same
/// points and the same number of weighted residual components.
pub fn comparable(reports: &[&BalanceReport]) -> bool {
    reports.windows(2).all(|w| {
        w[0].points == w[1].points
            && w[0].undefined_points == w[1].undefined_points
            && w[0].residuals == w[1].residuals
    })
}
