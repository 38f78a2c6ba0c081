//! From the zone's centre back to the law: the free parameters of a law
//! mu(theta; p) fitted so that its centre curve ([`crate::studies::centre`])
//! meets measured positions, either the surface radius against the filling
//! height (Rc(H)/Rs against H/Rs, e.g. Fenistein's 1 - Rc/Rs = (H/Rs)^(5/2))
//! or the centre Rc(z) inside one cell (the `fit --data-model erfc`
//! output).
//!
//! The fit is Levenberg-Marquardt on r_i = (Rc_model - Rc_i)/sigma_i, with
//! the Jacobian by forward-mode AD through the shooting problem
//! ([`centre::sensitivity`]: the curve and its start differentiated along
//! Rc and each parameter, the root's derivative by the implicit function
//! theorem). The loop is written here rather than taken from the
//! `levenberg-marquardt` crate because a trial step may leave the law's
//! admissible region (Legendre's condition, mu > 0): there the model is
//! undefined, and the loop must back off (raise the damping) instead of
//! stopping. Standard errors are from (J^T J)^-1 with the given errors;
//! without errors (Fenistein's law is a curve, not data) they are scaled by
//! the misfit's s^2 = SSR/(m - k), which measures how far the law's family
//! is from the curve: a scale, not a confidence interval, and the report
//! says so.

use crate::error::{Error, Result};
use crate::quantity::Quantity;
use crate::studies::centre::{self, AngleLaw};
use crate::studies::unger::{UngerError, UngerOptions};
use nalgebra::{DMatrix, DVector};

/// What the centre is fitted to.
#[derive(Clone, Debug, PartialEq)]
pub enum RcTarget {
    /// Surface radii: Rc/Rs at each H/Rs.
    Surface {
        /// H/Rs.
        ratios: Vec<f64>,
        /// Rc/Rs.
        rc: Vec<f64>,
        /// Standard errors of Rc/Rs, if known.
        std: Option<Vec<f64>>,
    },
    /// The centre curve Rc(z) inside one cell of height H and slit radius Rs
    /// (lengths in one unit).
    Curve {
        /// Filling height H.
        height: f64,
        /// Slit radius Rs.
        rs: f64,
        /// Heights z.
        z: Vec<f64>,
        /// Rc(z).
        rc: Vec<f64>,
        /// Standard errors of Rc, if known.
        std: Option<Vec<f64>>,
    },
}

/// Fenistein's law 1 - Rc/Rs = (H/Rs)^(5/2) sampled at H/Rs = 0.10, 0.15,
/// ..., 0.60 (the range it was measured over), without errors.
pub fn fenistein_target() -> RcTarget {
    let ratios: Vec<f64> = (0..11).map(|i| 0.1 + 0.05 * i as f64).collect();
    let rc = ratios.iter().map(|h| 1.0 - h.powf(2.5)).collect();
    RcTarget::Surface {
        ratios,
        rc,
        std: None,
    }
}

impl RcTarget {
    /// Number of measured positions.
    fn count(&self) -> usize {
        self.values().len()
    }

    /// The measured positions.
    pub fn values(&self) -> &[f64] {
        match self {
            RcTarget::Surface { rc, .. } | RcTarget::Curve { rc, .. } => rc,
        }
    }

    /// Their standard errors, if given.
    pub fn errors(&self) -> Option<&[f64]> {
        match self {
            RcTarget::Surface { std, .. } | RcTarget::Curve { std, .. } => std.as_deref(),
        }
    }

    /// The law's predicted positions at the target's abscissae.
    pub fn predict(
        &self,
        law: &AngleLaw,
        opt: &UngerOptions,
    ) -> std::result::Result<Vec<f64>, UngerError> {
        match self {
            RcTarget::Surface { ratios, .. } => centre::surface_radii(law, ratios, opt)
                .into_iter()
                .collect(),
            RcTarget::Curve { height, rs, z, .. } => {
                let c = centre::solve(law, *height, *rs, &fine(opt))?;
                Ok(z.iter()
                    .map(|&z| hermite(&c, &radii(&c), &c.slope, z))
                    .collect())
            }
        }
    }

    /// The derivatives of [`RcTarget::predict`] with respect to the law's
    /// parameters (one column each), by [`centre::sensitivity`].
    pub fn jacobian(
        &self,
        law: &AngleLaw,
        opt: &UngerOptions,
    ) -> std::result::Result<DMatrix<f64>, UngerError> {
        let k = law.values().len();
        match self {
            RcTarget::Surface { ratios, .. } => {
                let quick = UngerOptions { samples: 2, ..*opt };
                let mut j = DMatrix::zeros(ratios.len(), k);
                for (i, &h) in ratios.iter().enumerate() {
                    let c = centre::solve(law, h, 1.0, &quick)?;
                    let d = centre::sensitivity(law, &c, &quick)?;
                    for (col, v) in d.rc.iter().enumerate() {
                        j[(i, col)] = *v;
                    }
                }
                Ok(j)
            }
            RcTarget::Curve { height, rs, z, .. } => {
                let fine = fine(opt);
                let c = centre::solve(law, *height, *rs, &fine)?;
                let d = centre::sensitivity(law, &c, &fine)?;
                Ok(DMatrix::from_fn(z.len(), k, |i, col| {
                    hermite(&c, &d.curve[col], &d.slope[col], z[i])
                }))
            }
        }
    }

    /// The target from a table: columns `H,rc[,rc_std]` (surface radii,
    /// H and Rc in units of Rs) or `z,rc[,rc_std]` (the centre inside one
    /// cell of `height` and slit radius `rs`, e.g. `fit --data-model erfc
    /// --csv` output, whose other columns are ignored). Rows whose rc (or
    /// rc_std) is NaN are left out; their line numbers are returned.
    pub fn from_table(
        table: &crate::model::table::Table,
        name: &str,
        height: f64,
        rs: f64,
    ) -> Result<(RcTarget, Vec<usize>)> {
        let col = |c: &str| table.names.iter().position(|n| n == c);
        let bad = |reason: String| Error::Malformed {
            quantity: Quantity::CentrePositions,
            text: name.to_string(),
            reason,
        };
        let rc = col("rc").ok_or_else(|| bad("no column `rc`".into()))?;
        let (x, surface) = match (col("H"), col("z")) {
            (Some(h), None) => (h, true),
            (None, Some(z)) => (z, false),
            _ => {
                return Err(bad(
                    "need one of the columns `H` (surface radii against the filling height, in units of Rs) or `z` (the centre inside one cell)".into(),
                ))
            }
        };
        let sd = col("rc_std");
        let (mut xs, mut ys, mut ss, mut skipped) = (vec![], vec![], vec![], vec![]);
        for (line, row) in &table.rows {
            let (xv, yv) = (row[x], row[rc]);
            let sv = sd.map(|c| row[c]);
            if yv.is_nan() || sv.is_some_and(f64::is_nan) {
                skipped.push(*line);
                continue;
            }
            if !xv.is_finite() || !yv.is_finite() || sv.is_some_and(|s| !(s > 0.0 && s.is_finite()))
            {
                return Err(bad(format!(
                    "line {line}: {} = {xv}, rc = {yv}{}: heights and radii must be finite and errors positive",
                    table.names[x],
                    sv.map_or(String::new(), |s| format!(", rc_std = {s}"))
                )));
            }
            xs.push(xv);
            ys.push(yv);
            ss.extend(sv);
        }
        let std = sd.map(|_| ss);
        let target = if surface {
            RcTarget::Surface {
                ratios: xs,
                rc: ys,
                std,
            }
        } else {
            RcTarget::Curve {
                height,
                rs,
                z: xs,
                rc: ys,
                std,
            }
        };
        Ok((target, skipped))
    }

    fn check(&self) -> Result<()> {
        let (abscissa, n) = match self {
            RcTarget::Surface { ratios, rc, .. } => (ratios, rc.len()),
            RcTarget::Curve { z, rc, .. } => (z, rc.len()),
        };
        if abscissa.len() != n || self.errors().is_some_and(|s| s.len() != n) {
            return Err(Error::Invalid(
                "centre positions: as many heights, radii and errors are needed".into(),
            ));
        }
        if let Some(s) = self.errors()
            && let Some(bad) = s.iter().find(|s| !(**s > 0.0 && s.is_finite()))
        {
            return Err(Error::Invalid(format!(
                "centre positions: a standard error of {bad} (they must be positive)"
            )));
        }
        Ok(())
    }
}

/// The options of a centre inside one cell: 801 points on the curve.
fn fine(opt: &UngerOptions) -> UngerOptions {
    UngerOptions {
        samples: 801,
        ..*opt
    }
}

/// The centre curve's radii.
fn radii(c: &centre::Centre) -> Vec<f64> {
    c.curve.iter().map(|p| p[1]).collect()
}

/// A quantity `v` with z-derivative `dv` sampled at the centre curve's
/// heights, at height z: cubic Hermite from the bracketing points (error of
/// order dz^4 times the fourth derivative).
fn hermite(c: &centre::Centre, v: &[f64], dv: &[f64], z: f64) -> f64 {
    let k = c
        .curve
        .partition_point(|p| p[0] <= z)
        .clamp(1, c.curve.len() - 1);
    let (z0, z1) = (c.curve[k - 1][0], c.curve[k][0]);
    let h = z1 - z0;
    crate::studies::characteristics::hermite(v[k - 1], dv[k - 1], v[k], dv[k], h, (z - z0) / h).0
}

/// One fitted parameter.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RcParameter {
    /// Its name in the law.
    pub name: String,
    /// Fitted value.
    pub value: f64,
    /// Standard error (see [`RcFit::errors_from_misfit`]).
    pub std: f64,
}

/// The law fitted to centre positions.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RcFit {
    /// The parameters, in the order given.
    pub parameters: Vec<RcParameter>,
    /// Their correlation matrix.
    pub correlation: Vec<Vec<f64>>,
    /// The predicted positions at the fit.
    pub predicted: Vec<f64>,
    /// RMS of predicted - measured.
    pub rms: f64,
    /// Largest |predicted - measured|.
    pub max_misfit: f64,
    /// Sum of squared weighted residuals over (positions - parameters),
    /// with the given errors; None without errors.
    pub chi2_per_dof: Option<f64>,
    /// Positions minus parameters.
    pub dof: usize,
    /// The chi-square p-value of the misfit with the given errors (None
    /// without errors): below 1e-3 the law's centre does not describe the
    /// positions, and the parameters' errors, which assume it does, are
    /// not confidence intervals.
    pub p_value: Option<f64>,
    /// Whether the errors are scaled by the misfit (no errors were given).
    pub errors_from_misfit: bool,
    /// The law's curvature q = -mu''(0)/mu(0) at the fit and its error.
    pub q: [f64; 2],
    /// The width exponent alpha = 1/(1+q) near the bottom (`eq:wide`) at the fit, and its error.
    pub alpha: [f64; 2],
    /// Whether the optimiser converged (relative step and reduction below 1e-10).
    pub converged: bool,
    /// Levenberg-Marquardt iterations.
    pub iterations: usize,
}

/// Fit the law's `names` (its variables after theta) from `start` to the
/// target.
pub fn fit_centre(
    law: &AngleLaw,
    names: &[String],
    start: &[f64],
    target: &RcTarget,
    opt: &UngerOptions,
) -> Result<RcFit> {
    target.check()?;
    let (m, k) = (target.count(), start.len());
    if k == 0 || names.len() != k || law.values().len() != k {
        return Err(Error::Invalid(format!(
            "centre fit: {} free parameters named, {} starts, {} in the law (need one or more, all equal)",
            names.len(),
            k,
            law.values().len()
        )));
    }
    if m <= k {
        return Err(Error::Invalid(format!(
            "centre fit: {m} positions cannot determine {k} parameters (need more positions than parameters)"
        )));
    }
    let sigma: Vec<f64> = target.errors().map_or(vec![1.0; m], <[f64]>::to_vec);
    let residual = |p: &[f64]| -> Option<DVector<f64>> {
        let pred = target.predict(&law.with_values(p), opt).ok()?;
        let r: Vec<f64> = (0..m)
            .map(|i| (pred[i] - target.values()[i]) / sigma[i])
            .collect();
        r.iter()
            .all(|v| v.is_finite())
            .then(|| DVector::from_vec(r))
    };
    let start_r = residual(start).ok_or_else(|| {
        Error::Invalid(format!(
            "centre fit: the law has no centre curve at the start {start:?} at some of the positions (try another start)"
        ))
    })?;
    let weighted_jacobian = |p: &[f64]| -> Option<DMatrix<f64>> {
        let mut j = target.jacobian(&law.with_values(p), opt).ok()?;
        for (i, s) in sigma.iter().enumerate() {
            j.row_mut(i).scale_mut(1.0 / s);
        }
        j.iter().all(|v| v.is_finite()).then_some(j)
    };
    let j0 = weighted_jacobian(start).ok_or_else(|| undefined_derivative(start))?;
    determined(&j0, start, names)?;
    let (p, r, jac, iterations, converged) =
        levenberg_marquardt(&residual, &weighted_jacobian, start, start_r)?;
    determined(&jac, &p, names)?;
    summarise(law, names, target, &p, &r, &jac, iterations, converged)
}

/// Fails where the positions do not determine a parameter: its whole
/// size (max(|p|, 1)) moves them by less than 1e-5 of what the most
/// effective parameter's does (an overall factor of mu, which the torque
/// principle cannot see, is the typical case), or the columns scaled to
/// unit norm are dependent (singular values below 1e-6 of the largest).
fn determined(j: &DMatrix<f64>, p: &[f64], names: &[String]) -> Result<()> {
    let effect: Vec<f64> = (0..p.len())
        .map(|c| j.column(c).norm() * p[c].abs().max(1.0))
        .collect();
    let most = effect.iter().cloned().fold(0.0f64, f64::max);
    if let Some(c) = (0..p.len()).find(|&c| effect[c].is_nan() || effect[c] <= 1e-5 * most) {
        return Err(Error::Invalid(format!(
            "centre fit: the centre positions do not determine `{}` (it moves them by {:.1e} of what the most effective parameter does; an overall factor of mu does not move the centre): give it a value instead",
            names[c],
            if most > 0.0 { effect[c] / most } else { 0.0 }
        )));
    }
    let mut unit = j.clone();
    for c in 0..p.len() {
        let n = unit.column(c).norm();
        unit.column_mut(c).scale_mut(1.0 / n);
    }
    let sv = unit.singular_values();
    let (lo, hi) = (sv.min(), sv.max());
    if lo.is_nan() || lo <= 1e-6 * hi {
        return Err(Error::Invalid(format!(
            "centre fit: the centre positions determine only a combination of {names:?} (singular values {lo:.1e} and {hi:.1e} of the scaled Jacobian)"
        )));
    }
    Ok(())
}

/// The centre's derivatives could not be computed at `p`.
fn undefined_derivative(p: &[f64]) -> Error {
    Error::Invalid(format!(
        "centre fit: the centre's derivatives with respect to the parameters are undefined at {p:?} (the root is at a fold, or the sensitivities did not integrate)"
    ))
}

type LmOutcome = (Vec<f64>, DVector<f64>, DMatrix<f64>, usize, bool);

/// Damped Gauss-Newton (Marquardt's scaling), backing off where the model
/// is undefined.
fn levenberg_marquardt(
    residual: &dyn Fn(&[f64]) -> Option<DVector<f64>>,
    jacobian: &dyn Fn(&[f64]) -> Option<DMatrix<f64>>,
    start: &[f64],
    mut r: DVector<f64>,
) -> Result<LmOutcome> {
    let mut p = start.to_vec();
    let mut lambda = 1e-3;
    let mut j = jacobian(&p).ok_or_else(|| undefined_derivative(&p))?;
    for it in 1..=100 {
        let a = j.transpose() * &j;
        let g = j.transpose() * &r;
        let ssr = r.norm_squared();
        let mut accepted = false;
        while lambda < 1e12 {
            let mut damped = a.clone();
            for i in 0..p.len() {
                damped[(i, i)] += lambda * a[(i, i)].max(1e-300);
            }
            let Some(step) = damped.lu().solve(&(-&g)) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = p.iter().zip(step.iter()).map(|(p, s)| p + s).collect();
            match residual(&trial) {
                Some(rt) if rt.norm_squared() <= ssr => {
                    let small = step
                        .iter()
                        .zip(&p)
                        .all(|(s, p)| s.abs() <= 1e-10 * p.abs().max(1e-8));
                    let reduction = (ssr - rt.norm_squared()) / ssr.max(1e-300);
                    p = trial;
                    r = rt;
                    lambda = (lambda / 10.0).max(1e-12);
                    accepted = true;
                    if small || reduction <= 1e-14 {
                        let j = jacobian(&p).ok_or_else(|| undefined_derivative(&p))?;
                        return Ok((p, r, j, it, true));
                    }
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        if !accepted {
            // No step lowers the sum of squares: a minimum to the
            // model's accuracy.
            return Ok((p, r, j, it, true));
        }
        j = jacobian(&p).ok_or_else(|| undefined_derivative(&p))?;
    }
    Ok((p, r, j, 100, false))
}

#[allow(clippy::too_many_arguments)]
fn summarise(
    law: &AngleLaw,
    names: &[String],
    target: &RcTarget,
    p: &[f64],
    r: &DVector<f64>,
    j: &DMatrix<f64>,
    iterations: usize,
    converged: bool,
) -> Result<RcFit> {
    let (m, k) = (r.len(), p.len());
    let dof = m - k;
    let ssr = r.norm_squared();
    let from_misfit = target.errors().is_none();
    let scale = if from_misfit { ssr / dof as f64 } else { 1.0 };
    let cov = (j.transpose() * j).try_inverse().ok_or_else(|| {
        Error::Invalid(
            "centre fit: the positions do not determine the parameters (J^T J is singular)".into(),
        )
    })? * scale;
    let std: Vec<f64> = (0..k).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
    let correlation = (0..k)
        .map(|a| (0..k).map(|b| cov[(a, b)] / (std[a] * std[b])).collect())
        .collect();
    // The residual r_i = (predicted_i - measured_i)/sigma_i at the fit.
    let sigma = target.errors();
    let predicted: Vec<f64> = (0..m)
        .map(|i| r[i] * sigma.map_or(1.0, |s| s[i]) + target.values()[i])
        .collect();
    let misfit: Vec<f64> = predicted
        .iter()
        .zip(target.values())
        .map(|(a, b)| a - b)
        .collect();
    let rms = (misfit.iter().map(|d| d * d).sum::<f64>() / m as f64).sqrt();
    let (q, dq) = curvature_with_error(law, p, &cov)?;
    let alpha = 1.0 / (1.0 + q);
    Ok(RcFit {
        parameters: names
            .iter()
            .zip(p)
            .zip(&std)
            .map(|((n, v), s)| RcParameter {
                name: n.clone(),
                value: *v,
                std: *s,
            })
            .collect(),
        correlation,
        predicted,
        rms,
        max_misfit: misfit.iter().fold(0.0f64, |a, d| a.max(d.abs())),
        chi2_per_dof: (!from_misfit).then(|| ssr / dof as f64),
        p_value: (!from_misfit).then(|| crate::numerics::chi2::chi2_sf(ssr, dof as f64)),
        dof,
        errors_from_misfit: from_misfit,
        q: [q, dq],
        alpha: [alpha, dq * alpha * alpha],
        converged,
        iterations,
    })
}

/// q = -mu''(0)/mu(0) at p and its error through the parameters'
/// covariance (its gradient by AD in the parameters).
fn curvature_with_error(law: &AngleLaw, p: &[f64], cov: &DMatrix<f64>) -> Result<(f64, f64)> {
    use num_dual::{Dual2, Dual64};
    let law = law.with_values(p);
    let q = law_q(&law)?;
    let mut grad = DVector::zeros(p.len());
    for c in 0..p.len() {
        let values: Vec<Dual2<Dual64>> = p
            .iter()
            .enumerate()
            .map(|(j, v)| Dual2::from_re(Dual64::new(*v, if j == c { 1.0 } else { 0.0 })))
            .collect();
        let m = law.mu_with(
            Dual2::<Dual64>::from_re(Dual64::from(0.0)).derivative(),
            &values,
        );
        grad[c] = (-m.v2 / m.re).eps;
    }
    Ok((q, (grad.transpose() * cov * &grad)[(0, 0)].max(0.0).sqrt()))
}

/// The law's q = -mu''(0)/mu(0), by AD (`small_theta::q_of_jet`).
pub fn law_q(law: &AngleLaw) -> Result<f64> {
    let m = law.mu(num_dual::Dual2_64::from_re(0.0).derivative());
    crate::studies::small_theta::q_of_jet(m).ok_or_else(|| {
        Error::Invalid(format!(
            "friction law: mu(0) = {} must be positive (and mu''(0) finite)",
            m.re
        ))
    })
}
