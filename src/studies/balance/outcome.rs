//! What a finished fit says: which parameters the residual determines,
//! their Gauss-Newton errors, the verdict and the information criteria.

use super::covariance::{covariance, parameter_size};
use super::{
    degeneracy, reason_text, sums, BalanceOptions, BalanceReport, FittedParameter, Terms,
    Undetermined,
};
use crate::error::Undefined;
use crate::kernel::jacobian::ResidualJacobian;
use crate::model::parametric::{FreeParameter, MAX_FREE};
use levenberg_marquardt::TerminationReason;

/// The residual at each defined point at the end of a fit.
type Rows = [std::result::Result<ResidualJacobian, Undefined>];

/// The state at the end of a fit.
pub(super) struct End<'a> {
    /// The free parameters.
    pub free: &'a [FreeParameter],
    /// Their values at the end.
    pub p: Vec<f64>,
    /// Component weights, and their square roots.
    pub weights: [f64; 3],
    pub sqrt_w: [f64; 3],
    /// Why the optimiser stopped (`None`: nothing was free).
    pub termination: Option<TerminationReason>,
    /// Residual evaluations.
    pub iterations: usize,
    /// The weighted sum of squares at the start.
    pub ssr0: f64,
    /// Points asked for, and those where the residual was defined.
    pub points: usize,
    pub defined: usize,
}

impl End<'_> {
    /// The report of the fit whose residuals at the end are `out` (with
    /// the magnitudes `terms` of their derivatives' parts).
    pub fn report(
        &self,
        out: &mut Rows,
        terms: &[Terms],
        options: &BalanceOptions,
    ) -> BalanceReport {
        let (k, w, n) = (self.free.len(), self.weights, self.defined);
        let all_defined = out.iter().all(|o| o.is_ok());
        let (ssr, max) = sums(out, w);
        let rounding = self.negligible_columns(out, terms);
        let (jac, ssr_used) = self.used_rows(out, &rounding);
        let m = jac.nrows();
        let stats = covariance(&jac, ssr_used, options.rank_tol);
        let undetermined: Vec<Undetermined> = stats
            .null
            .iter()
            .map(|(v, s)| Undetermined {
                combination: self
                    .free
                    .iter()
                    .zip(v)
                    .filter(|(_, c)| c.abs() >= 1e-3)
                    .map(|(f, c)| (f.name.clone(), *c))
                    .collect(),
                relative_singular_value: *s,
            })
            .collect();
        let degenerate = degeneracy(out);
        let parameters = self.fitted(&stats, degenerate.is_some());
        let finite = self.p.iter().all(|v| v.is_finite()) && ssr.is_finite();
        let (converged, reason) = self.verdict(
            finite,
            all_defined,
            degenerate.as_deref(),
            undetermined.len(),
        );
        // The criteria count every weighted component at the defined
        // points, so that laws with different parameters compare on the
        // same data.
        let m_all = n * w.iter().filter(|x| **x > 0.0).count();
        let mf = m_all as f64;
        let (aic, bic) = if ssr > 0.0 && m_all > 0 {
            let l = mf * (ssr / mf).ln();
            (Some(l + 2.0 * k as f64), Some(l + k as f64 * mf.ln()))
        } else {
            (None, None)
        };
        BalanceReport {
            scale: options.scale,
            parameters,
            correlation: stats.correlation,
            residual_rms_start: (self.ssr0 / n as f64).sqrt(),
            residual_rms: (ssr / n as f64).sqrt(),
            residual_max: max,
            iterations: self.iterations,
            converged,
            reason,
            points: self.points,
            undefined_points: self.points - n,
            residuals_used: m,
            residuals: m_all,
            residual_variance: (m > k).then(|| ssr_used / (m - k) as f64),
            aic,
            bic,
            undetermined,
            data: None,
            degenerate,
        }
    }

    /// Which parameters' derivatives are zero but for rounding.
    ///
    /// A derivative far below the magnitude of the terms it is made of (as
    /// for an overall factor of mu on the relative scale) counts as zero.
    /// A parameter whose whole size moves the residual by less than 1e-10
    /// of what the most effective parameter's does (q in m (1 - q
    /// theta^2/2) when m -> 0) is not determined either: the
    /// column-normalised SVD is blind to a column's magnitude. The size is
    /// |p| (at the end or the start; the width of the bounds, or 1, when
    /// both are 0), so that the test does not depend on the parameters'
    /// units.
    fn negligible_columns(&self, out: &Rows, terms: &[Terms]) -> Vec<bool> {
        let (k, w) = (self.free.len(), self.weights);
        let mut signal = [0.0f64; MAX_FREE];
        let mut size = [0.0f64; MAX_FREE];
        for (v, t) in out.iter().zip(terms) {
            if let Ok(v) = v {
                for c in 0..3 {
                    for j in 0..k {
                        signal[j] += w[c] * v.jacobian[c][j].powi(2);
                        size[j] += w[c] * t[c][j].powi(2);
                    }
                }
            }
        }
        let effect: Vec<f64> = (0..k)
            .map(|j| signal[j].sqrt() * parameter_size(&self.free[j], self.p[j]))
            .collect();
        let top = effect.iter().copied().fold(0.0, f64::max);
        (0..k)
            .map(|j| signal[j].sqrt() <= 1e-10 * size[j].sqrt() || effect[j] <= 1e-10 * top)
            .collect()
    }

    /// The weighted Jacobian rows of the components that depend on the
    /// parameters (the `rounding` columns zeroed in `out`), and their
    /// weighted sum of squares.
    fn used_rows(&self, out: &mut Rows, rounding: &[bool]) -> (nalgebra::DMatrix<f64>, f64) {
        let k = self.free.len();
        for v in out.iter_mut().flatten() {
            for row in v.jacobian.iter_mut() {
                for j in 0..k {
                    if rounding[j] {
                        row[j] = 0.0;
                    }
                }
            }
        }
        let mut rows: Vec<[f64; MAX_FREE]> = Vec::new();
        let mut ssr_used = 0.0;
        for v in out.iter().flatten() {
            for ((jc, rc), (wc, sw)) in v
                .jacobian
                .iter()
                .zip(v.residual)
                .zip(self.weights.iter().zip(self.sqrt_w))
            {
                let row = jc.map(|x| x * sw);
                if *wc > 0.0 && row[..k].iter().any(|x| *x != 0.0) {
                    rows.push(row);
                    ssr_used += wc * rc * rc;
                }
            }
        }
        let jac = nalgebra::DMatrix::from_fn(rows.len(), k, |i, j| rows[i][j]);
        (jac, ssr_used)
    }

    /// Each parameter's value (none in an undetermined combination) and
    /// error (none for a degenerate balance, which has no meaningful one).
    fn fitted(
        &self,
        stats: &super::covariance::Covariance,
        degenerate: bool,
    ) -> Vec<FittedParameter> {
        self.free
            .iter()
            .enumerate()
            .map(|(j, f)| {
                let p = self.p[j];
                let scale = 1e-9 * (1.0 + p.abs());
                let std = stats.std[j].filter(|_| !degenerate);
                FittedParameter {
                    name: f.name.clone(),
                    value: (!stats.in_null[j]).then_some(p),
                    value_at_stop: p,
                    std,
                    scatter_std: std,
                    start: f.start,
                    at_bound: (p - f.lower).abs() <= scale || (f.upper - p).abs() <= scale,
                }
            })
            .collect()
    }

    /// Whether the fit converged, and why it stopped.
    fn verdict(
        &self,
        finite: bool,
        all_defined: bool,
        degenerate: Option<&str>,
        undetermined: usize,
    ) -> (bool, String) {
        let (mut converged, mut reason) = match &self.termination {
            None => (
                true,
                "no free parameter: the residual at the given values".to_string(),
            ),
            Some(t) => (t.was_successful(), reason_text(t)),
        };
        if !finite {
            converged = false;
            reason = format!("{reason}; a non-finite value appeared");
        }
        if !all_defined {
            converged = false;
            reason = format!("{reason}; the residual is undefined at some points at the end");
        }
        if let Some(why) = degenerate {
            converged = false;
            reason = format!("{reason}; but {why}");
        }
        if undetermined > 0 {
            converged = false;
            reason = format!(
                "{reason}; but {undetermined} parameter combination(s) are not determined by the residual"
            );
        }
        (converged, reason)
    }
}
