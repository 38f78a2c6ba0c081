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
use crate::quantity::Quantity;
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
    /// Where the parameters are corrected for the errors in theta: the
    /// correction, with the uncorrected fit (`simex.naive`).
    pub simex: Option<Box<SimexFit>>,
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

/// The template averaged over each bin's thetas against the bins' means
/// (the mean of a curved law over a bin is not its value at the bin's mean
/// theta).
struct Curve<'a> {
    e: &'a Expr,
    x: &'a [Vec<f64>],
    y: &'a [f64],
    s: &'a [f64],
    p: Vec<f64>,
}

impl Curve<'_> {
    /// The template and its parameter derivatives averaged over bin i.
    fn mean(&self, i: usize) -> (f64, [f64; MAX_FREE]) {
        let (mut v, mut d) = (0.0, [0.0; MAX_FREE]);
        for &t in &self.x[i] {
            let (a, b) = eval(self.e, t, &self.p);
            v += a;
            for (d, b) in d.iter_mut().zip(b) {
                *d += b;
            }
        }
        let n = self.x[i].len() as f64;
        (v / n, d.map(|d| d / n))
    }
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
            .map(|i| (self.y[i] - self.mean(i).0) / self.s[i])
            .collect();
        r.iter()
            .all(|v| v.is_finite())
            .then(|| LmVector::from_vec(r))
    }

    fn jacobian(&self) -> Option<LmMatrix<f64>> {
        let k = self.p.len();
        let mut j = LmMatrix::zeros(self.x.len(), k);
        for i in 0..self.x.len() {
            let (_, d) = self.mean(i);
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
    let x: Vec<Vec<f64>> = x.iter().map(|x| vec![*x]).collect();
    fit_law_binned(formula, free, params, &x, y, s)
}

/// Fit `formula` to binned points: bin i holds the thetas `members[i]` and
/// the mean y[i] +/- s[i] of their values; the template is averaged over
/// each bin's thetas, which removes the binning's own bias (on exact data
/// of mu = 0.4 (1 - 0.75 theta^2) in ten bins, q came out 1.4915 from the
/// bins' mean thetas against 1.5).
pub fn fit_law_binned(
    formula: &str,
    free: &[FreeParameter],
    params: &Params,
    members: &[Vec<f64>],
    y: &[f64],
    s: &[f64],
) -> Result<LawFit> {
    let x = members;
    if x.iter().any(|m| m.is_empty()) || x.len() != y.len() || y.len() != s.len() {
        return Err(Error::Invalid(format!(
            "a law fit takes as many bins ({}) as values ({}) and errors ({}), none empty",
            x.len(),
            y.len(),
            s.len()
        )));
    }
    let k = free.len();
    if k == 0 || k > MAX_FREE {
        return Err(Error::Malformed {
            quantity: Quantity::FreeParameters,
            text: format!("{k}"),
            reason: format!("a law fit needs 1 to {MAX_FREE} free parameters"),
        });
    }
    let mut vars = vec!["theta"];
    vars.extend(free.iter().map(|f| f.name.as_str()));
    let e = Expr::parse(formula, &vars, params).map_err(|source| Error::Formula {
        quantity: Quantity::Law,
        source,
    })?;
    let used = crate::expr::names_in(formula);
    if let Some(f) = free.iter().find(|f| !used.contains(&f.name)) {
        return Err(Error::Malformed {
            quantity: Quantity::FreeParameter,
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
        simex: None,
    })
}

/// One measured point for the errors-in-variables fit: theta with its
/// standard deviation and the measured stress in the SFS basis at theta.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThetaPoint {
    /// The measured theta.
    pub theta: f64,
    /// Its standard deviation.
    pub theta_std: f64,
    /// s_ab = e_a . sigma . e_b in the frame at theta.
    pub sfs: [[f64; 3]; 3],
}

impl ThetaPoint {
    /// (theta + d, mu = s23 / s33 in the frame turned by d about e2).
    fn turned(&self, d: f64) -> (f64, f64) {
        let (s, c) = d.sin_cos();
        // Rows: e1' = c e1 - s e3, e2' = e2, e3' = s e1 + c e3.
        let r = [[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]];
        let at = |a: usize, b: usize| {
            let mut acc = 0.0;
            for i in 0..3 {
                for j in 0..3 {
                    acc += r[a][i] * self.sfs[i][j] * r[b][j];
                }
            }
            acc
        };
        (self.theta + d, at(1, 2) / at(2, 2))
    }
}

/// The law fit corrected for the errors in theta (SIMEX).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct SimexFit {
    /// The fit to the measured bins, theta's errors ignored.
    pub naive: LawFit,
    /// The parameters extrapolated to no error in theta.
    pub corrected: Vec<f64>,
    /// The added error variances, in units of theta's own (lambda).
    pub lambdas: Vec<f64>,
    /// The mean parameters at each lambda.
    pub path: Vec<Vec<f64>>,
}

/// SIMEX's extrapolation: least squares of p(lambda) = a + b lambda + c
/// lambda^2 through lambda = 0 (`measured`) and the means `path` at
/// [`SIMEX_LAMBDAS`], evaluated at lambda = -1 (no error), per parameter.
pub fn simex_extrapolate(measured: &[f64], path: &[Vec<f64>]) -> Vec<f64> {
    let mut lam = vec![0.0];
    lam.extend(&SIMEX_LAMBDAS[..path.len()]);
    let design = nalgebra::DMatrix::from_fn(lam.len(), 3, |i, j| lam[i].powi(j as i32));
    (0..measured.len())
        .map(|j| {
            let mut v = vec![measured[j]];
            v.extend(path.iter().map(|p| p[j]));
            let y = nalgebra::DVector::from_vec(v);
            let coef = (design.transpose() * &design)
                .try_inverse()
                .map(|inv| inv * design.transpose() * y)
                .unwrap_or_else(|| nalgebra::DVector::from_element(3, f64::NAN));
            coef[0] - coef[1] + coef[2]
        })
        .collect()
}

/// Bins points (theta, mu): each bin's thetas and its mean mu.
pub type Binner<'a> = dyn Fn(&[(f64, f64)]) -> Vec<(Vec<f64>, f64)> + 'a;

/// The added variance factors of [`fit_law_simex`].
pub const SIMEX_LAMBDAS: [f64; 4] = [0.5, 1.0, 1.5, 2.0];

/// SIMEX (Cook and Stefanski 1994) for a law of theta fitted to binned
/// points whose theta is measured with error: noise in theta moves points
/// between bins and turns the frame in which mu = s23/s33 is read, which
/// flattens the fitted law (q low by 4 standard errors on the tests' zone
/// with 2 % noise). The points' theta is given `replicates` extra errors
/// of variance lambda theta_std^2 for each lambda in [`SIMEX_LAMBDAS`], mu
/// read in the turned frame, the points binned again by `bin` (each bin's
/// thetas and mean mu) and the law refitted (with the bins' errors `s` of the measured fit); the mean
/// parameters, quadratic in lambda, are extrapolated to lambda = -1, no
/// error. The standard errors are the measured fit's.
#[allow(clippy::too_many_arguments)]
pub fn fit_law_simex(
    formula: &str,
    free: &[FreeParameter],
    params: &Params,
    points: &[ThetaPoint],
    bin: &Binner<'_>,
    s: &[f64],
    replicates: usize,
    seed: u64,
) -> Result<SimexFit> {
    let split = |b: Vec<(Vec<f64>, f64)>| -> (Vec<Vec<f64>>, Vec<f64>) { b.into_iter().unzip() };
    let base: Vec<(f64, f64)> = points.iter().map(|p| p.turned(0.0)).collect();
    let (x, y) = split(bin(&base));
    let naive = fit_law_binned(formula, free, params, &x, &y, s)?;
    let start: Vec<FreeParameter> = free
        .iter()
        .zip(&naive.parameters)
        .map(|(f, p)| FreeParameter {
            start: p.value,
            ..f.clone()
        })
        .collect();
    let k = free.len();
    let mut rng = crate::numerics::rng::SplitMix64(seed);
    let mut path = Vec::new();
    for lambda in SIMEX_LAMBDAS {
        let mut sum = vec![0.0; k];
        let mut n = 0usize;
        for _ in 0..replicates {
            let moved: Vec<(f64, f64)> = points
                .iter()
                .map(|p| p.turned(lambda.sqrt() * p.theta_std * rng.normal()))
                .collect();
            let (x, y) = split(bin(&moved));
            if x.len() != s.len() {
                continue;
            }
            if let Ok(f) = fit_law_binned(formula, &start, params, &x, &y, s) {
                for (a, p) in sum.iter_mut().zip(&f.parameters) {
                    *a += p.value;
                }
                n += 1;
            }
        }
        if n == 0 {
            return Err(Error::Invalid(
                "the errors-in-variables correction: no replicate could be fitted".into(),
            ));
        }
        path.push(sum.iter().map(|v| v / n as f64).collect::<Vec<f64>>());
    }
    let measured: Vec<f64> = naive.parameters.iter().map(|p| p.value).collect();
    let corrected = simex_extrapolate(&measured, &path);
    Ok(SimexFit {
        naive,
        corrected,
        lambdas: SIMEX_LAMBDAS.to_vec(),
        path,
    })
}

/// The law fit of `formula` to a report's bins of mu, corrected for the
/// errors in theta ([`fit_law_simex`], 16
/// replicates per added variance).
pub fn fit_mu_law(
    r: &crate::studies::measure::MeasureReport,
    formula: &str,
    free: &[FreeParameter],
    params: &Params,
    bins: usize,
) -> Result<SimexFit> {
    let points: Vec<ThetaPoint> = r
        .points
        .iter()
        .filter_map(|p| p.outcome.values())
        .filter(|p| crate::studies::theta_bins::in_theta_range(r.theta_range, p.theta))
        .map(|p| ThetaPoint {
            theta: p.theta,
            theta_std: p.theta_noise_std,
            sfs: p.sfs,
        })
        .collect();
    let s: Vec<f64> = r.bins.iter().map(|b| b.mu_std).collect();
    let binning = r.binning;
    fit_law_simex(
        formula,
        free,
        params,
        &points,
        &|p| crate::studies::theta_bins::bin_means(p, bins, binning),
        &s,
        16,
        1,
    )
}
