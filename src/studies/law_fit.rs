//! A law of theta fitted to measured points (theta_i, y_i +/- sigma_i): the
//! binned mu(theta) or nu(theta) of `measure` against a template such as
//! `mu0*(1 - q*theta^2/2)` (`eq:23`'s small-angle form), by weighted least
//! squares with Levenberg-Marquardt (the `levenberg-marquardt` crate, feature
//! `balance`) and the Jacobian by forward AD through the formula (one dual
//! slot per free parameter). Standard errors are from (J^T W J)^-1 with the
//! points' own errors (not rescaled); chi2/dof says whether the template
//! describes the points within those errors.

use crate::error::{Error, Result};
use crate::expr::{Expr, Params};
use crate::model::parametric::FreeParameter;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra_lm::{storage::Owned, DMatrix as LmMatrix, DVector as LmVector, Dyn};
use num_dual::DualSVec64;

/// Most free parameters of a law template.
pub const MAX_FREE: usize = 8;

/// One fitted parameter.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct LawParameter {
    /// Its name in the template.
    pub name: String,
    /// Fitted value.
    pub value: f64,
    /// Standard error.
    pub std: f64,
    /// Start.
    pub start: f64,
}

/// The fit of a template to points.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct LawFit {
    /// The template.
    pub formula: String,
    /// The parameters, in the order given.
    pub parameters: Vec<LawParameter>,
    /// Their correlation matrix.
    pub correlation: Vec<Vec<f64>>,
    /// Weighted sum of squares over degrees of freedom.
    pub chi2_per_dof: f64,
    /// Points minus parameters.
    pub dof: usize,
    /// Whether the optimiser converged.
    pub converged: bool,
    /// Why it stopped.
    pub reason: String,
}

/// The template and its parameters' derivatives at theta, for K slots.
fn eval_k<const K: usize>(e: &Expr, theta: f64, p: &[f64]) -> (f64, [f64; MAX_FREE]) {
    let mut args: Vec<DualSVec64<K>> = Vec::with_capacity(1 + p.len());
    args.push(DualSVec64::<K>::from_re(theta));
    for (j, v) in p.iter().enumerate() {
        args.push(DualSVec64::<K>::from_re(*v).derivative(j));
    }
    let y = e.eval(&args);
    let mut d = [0.0; MAX_FREE];
    if let Some(eps) = y.eps.0 {
        for (j, dj) in d.iter_mut().enumerate().take(p.len()) {
            *dj = eps[j];
        }
    }
    (y.re, d)
}

fn eval(e: &Expr, theta: f64, p: &[f64]) -> (f64, [f64; MAX_FREE]) {
    match p.len() {
        0 | 1 => eval_k::<1>(e, theta, p),
        2 => eval_k::<2>(e, theta, p),
        3 | 4 => eval_k::<4>(e, theta, p),
        _ => eval_k::<8>(e, theta, p),
    }
}

struct Curve<'a> {
    e: &'a Expr,
    x: &'a [f64],
    y: &'a [f64],
    s: &'a [f64],
    p: Vec<f64>,
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Curve<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &LmVector<f64>) {
        self.p.copy_from_slice(x.as_slice());
    }

    fn params(&self) -> LmVector<f64> {
        LmVector::from_column_slice(&self.p)
    }

    fn residuals(&self) -> Option<LmVector<f64>> {
        let r: Vec<f64> = (0..self.x.len())
            .map(|i| (self.y[i] - eval(self.e, self.x[i], &self.p).0) / self.s[i])
            .collect();
        r.iter()
            .all(|v| v.is_finite())
            .then(|| LmVector::from_vec(r))
    }

    fn jacobian(&self) -> Option<LmMatrix<f64>> {
        let k = self.p.len();
        let mut j = LmMatrix::zeros(self.x.len(), k);
        for i in 0..self.x.len() {
            let (_, d) = eval(self.e, self.x[i], &self.p);
            for c in 0..k {
                j[(i, c)] = -d[c] / self.s[i];
            }
        }
        j.iter().all(|v| v.is_finite()).then_some(j)
    }
}

/// Fit `formula` (of `theta`, the `free` names and the fixed `params`) to
/// (x, y +/- s).
pub fn fit_law(
    formula: &str,
    free: &[FreeParameter],
    params: &Params,
    x: &[f64],
    y: &[f64],
    s: &[f64],
) -> Result<LawFit> {
    let k = free.len();
    if k == 0 || k > MAX_FREE {
        return Err(Error::Malformed {
            quantity: "free parameters",
            text: format!("{k}"),
            reason: format!("a law fit needs 1 to {MAX_FREE} free parameters"),
        });
    }
    let mut vars = vec!["theta"];
    vars.extend(free.iter().map(|f| f.name.as_str()));
    let e = Expr::parse(formula, &vars, params).map_err(|source| Error::Formula {
        quantity: "law",
        source,
    })?;
    let used = crate::expr::names_in(formula);
    if let Some(f) = free.iter().find(|f| !used.contains(&f.name)) {
        return Err(Error::Malformed {
            quantity: "free parameter",
            text: f.name.clone(),
            reason: format!("the law `{formula}` does not use it"),
        });
    }
    if x.len() <= k {
        return Err(Error::Invalid(format!(
            "{} points cannot determine {k} parameters",
            x.len()
        )));
    }
    let start: Vec<f64> = free.iter().map(|f| f.start).collect();
    let problem = Curve {
        e: &e,
        x,
        y,
        s,
        p: start.clone(),
    };
    if problem.residuals().is_none() {
        return Err(Error::Invalid(format!(
            "the law `{formula}` is not finite at the starting values"
        )));
    }
    let (solved, report) = LevenbergMarquardt::new()
        .with_ftol(1e-14)
        .with_xtol(1e-14)
        .minimize(problem);
    let converged = report.termination.was_successful();
    let reason = format!("{:?}", report.termination);
    let p = solved.p.clone();
    let jac = solved
        .jacobian()
        .ok_or_else(|| Error::Invalid(format!("the law `{formula}` is not finite at the fit")))?;
    let chi2: f64 = solved
        .residuals()
        .map(|r| r.iter().map(|v| v * v).sum())
        .unwrap_or(f64::NAN);
    let jtj = nalgebra::DMatrix::from_fn(k, k, |a, b| {
        (0..x.len()).map(|i| jac[(i, a)] * jac[(i, b)]).sum::<f64>()
    });
    let cov = jtj
        .try_inverse()
        .unwrap_or_else(|| nalgebra::DMatrix::from_element(k, k, f64::NAN));
    let std: Vec<f64> = (0..k).map(|a| cov[(a, a)].sqrt()).collect();
    let correlation = (0..k)
        .map(|a| (0..k).map(|b| cov[(a, b)] / (std[a] * std[b])).collect())
        .collect();
    let dof = x.len() - k;
    Ok(LawFit {
        formula: formula.to_string(),
        parameters: free
            .iter()
            .zip(&p)
            .zip(&std)
            .map(|((f, v), s)| LawParameter {
                name: f.name.clone(),
                value: *v,
                std: *s,
                start: f.start,
            })
            .collect(),
        correlation,
        chi2_per_dof: chi2 / dof as f64,
        dof,
        converged,
        reason,
    })
}
