//! The errors of parameters fitted on sheets from data: the fit's own
//! uncertainty, propagated through the balance.
//!
//! The fitted parameters p solve F(p, c) = sum_i J_i^T W R_i = 0, with the
//! residual R_i and its Jacobian J_i = dR_i/dp at the points, both
//! depending on the spline's coefficients c only through each point's
//! theta jet (theta, d_h theta, d_z theta). By the implicit function
//! theorem dp = -A^-1 sum_i G_i d(jet_i), A = dF/dp (Gauss-Newton plus the
//! second-order term sum R_i d^2R_i/dp^2), G_i = dF/d(jet_i) =
//! J_i'^T W R_i + J_i^T W R_i' (' the derivative in the jet, by central
//! differences of the residual kernel at that jet), and each jet is
//! linear in the fit. So every parameter is a linear functional of the fit,
//! a sum over the points, and its covariance is the fit's error budget of
//! that sum ([`crate::numerics::pspline::PSpline::sum_budget`]): the noise
//! with the correlation between neighbouring points that the smoothing
//! makes, and the smoothing bias, as for the frame's error bars.
//!
//! The scatter of the residual is not used: where a law does not balance
//! the sheets, the residual is the model's error, not noise, and the
//! parameter that best balances the true sheets is a definite number; its
//! uncertainty is what the data leave. Whether the law balances the sheets
//! within the data's noise is the goodness of fit's question.

use super::{apply_scale, BalanceOptions};
use crate::error::{Result, Undefined};
use crate::kernel::goodness::{goodness_of_fit, GoodnessOfFit, Standardised};
use crate::kernel::jacobian::ResidualJacobian;
use crate::kernel::uncertainty::{residual_jacobian_at_jet, theta_jet_weights};
use crate::model::constitutive::BodyForce;
use crate::model::geometry::Geometry;
use crate::model::parametric::{ParametricStress, MAX_FREE};
use crate::model::sampled::SampledFoliation;
use crate::numerics::pspline::JetWeights;
use nalgebra::DMatrix;

/// The parameters' errors from the data the sheets were fitted to.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct DataErrors {
    /// One standard deviation per parameter, noise and smoothing bias
    /// together (`None` where the parameter is undetermined).
    pub std: Vec<Option<f64>>,
    /// The noise part (the spread over noise draws of the data): from the
    /// refits over draws of the data's noise when `noise_draws > 0`
    /// ([`super::refits`]), else the linear propagation.
    pub noise: Vec<Option<f64>>,
    /// The noise part by the linear propagation, for comparison.
    pub noise_linear: Vec<Option<f64>>,
    /// Refits behind `noise` (0: the linear propagation).
    pub noise_draws: usize,
    /// Refits that did not converge and were left out.
    pub noise_draws_failed: usize,
    /// The estimated smoothing bias of each.
    pub bias: Vec<Option<f64>>,
    /// The resolution part of each: the spread of the estimate over the
    /// fit's basis and two coarser ones ([`super::refits::resolution_refits`]; `None` without them).
    pub resolution: Vec<Option<f64>>,
    /// The coarser fits behind `resolution`.
    pub resolution_refits: Option<super::refits::Resolution>,
    /// Correlation matrix.
    pub correlation: Vec<Vec<Option<f64>>>,
    /// Points that entered the propagation.
    pub points: usize,
    /// Whether the residual at the fitted values is consistent with the
    /// data's noise.
    pub goodness: Option<GoodnessOfFit>,
}

/// The scene of a balance whose sheets are a sampled foliation: what
/// [`data_errors`] needs besides the fit's result.
pub struct DataScene<'a, S> {
    /// The scene.
    pub geometry: Geometry,
    /// The fitted sheets.
    pub foliation: &'a SampledFoliation,
    /// e1 and e3 reversed (theta + pi).
    pub flip: bool,
    /// The stress model with the free parameters.
    pub stress: &'a S,
    /// The body force.
    pub body: BodyForce,
}

/// R and J of one point on the fit's scale and weights, at theta jet `jet`.
fn point<S: ParametricStress>(
    sc: &DataScene<'_, S>,
    params: &[f64],
    options: &BalanceOptions,
    jet: [f64; 3],
    h: f64,
    z: f64,
) -> Result<std::result::Result<ResidualJacobian, Undefined>> {
    let mut out = [residual_jacobian_at_jet(
        sc.geometry,
        jet,
        sc.stress,
        sc.body,
        params,
        h,
        z,
    )?];
    apply_scale(&mut out, &mut Vec::new(), options.scale, params.len());
    Ok(out[0])
}

/// One point's contributions.
struct Contributions {
    /// The Gauss-Newton and second-order parts of A (k x k).
    a: DMatrix<f64>,
    /// G = dF/d(jet) (k x 3).
    g: DMatrix<f64>,
    /// The scaled residual at the fitted values.
    residual: [f64; 3],
    /// dR_c/d(jet_m).
    slope: [[f64; 3]; 3],
}

/// One point's [`Contributions`], or `None` where the residual is
/// undefined at a perturbed jet.
fn contributions<S: ParametricStress>(
    sc: &DataScene<'_, S>,
    params: &[f64],
    options: &BalanceOptions,
    jet: [f64; 3],
    [h, z]: [f64; 2],
) -> Result<Option<Contributions>> {
    let k = params.len();
    let w = options.weights;
    let Ok(v0) = point(sc, params, options, jet, h, z)? else {
        return Ok(None);
    };
    let mut a = DMatrix::zeros(k, k);
    for c in 0..3 {
        for i in 0..k {
            for j in 0..k {
                a[(i, j)] += w[c] * v0.jacobian[c][i] * v0.jacobian[c][j];
            }
        }
    }
    // Second order: sum_c w_c R_c d^2 R_c / dp_i dp_j, by central
    // differences of the (exact, AD) Jacobian in p.
    for j in 0..k {
        let step = 1e-5 * params[j].abs().max(1e-3);
        let (mut up, mut down) = (params.to_vec(), params.to_vec());
        up[j] += step;
        down[j] -= step;
        let (Ok(vu), Ok(vd)) = (
            point(sc, &up, options, jet, h, z)?,
            point(sc, &down, options, jet, h, z)?,
        ) else {
            return Ok(None);
        };
        for c in 0..3 {
            for i in 0..k {
                let d2 = (vu.jacobian[c][i] - vd.jacobian[c][i]) / (2.0 * step);
                a[(i, j)] += w[c] * v0.residual[c] * d2;
            }
        }
    }
    // G = dF/d(jet): F_i = sum_c w_c J_ci R_c.
    let mut g = DMatrix::zeros(k, 3);
    let mut slope = [[0.0; 3]; 3];
    let scale = [1.0, jet[1].abs().max(1.0), jet[2].abs().max(1.0)];
    for m in 0..3 {
        let step = 1e-5 * scale[m];
        let (mut up, mut down) = (jet, jet);
        up[m] += step;
        down[m] -= step;
        let (Ok(vu), Ok(vd)) = (
            point(sc, params, options, up, h, z)?,
            point(sc, params, options, down, h, z)?,
        ) else {
            return Ok(None);
        };
        for i in 0..k {
            let f = |v: &ResidualJacobian| {
                (0..3)
                    .map(|c| w[c] * v.jacobian[c][i] * v.residual[c])
                    .sum::<f64>()
            };
            g[(i, m)] = (f(&vu) - f(&vd)) / (2.0 * step);
        }
        for c in 0..3 {
            slope[c][m] = (vu.residual[c] - vd.residual[c]) / (2.0 * step);
        }
    }
    Ok(Some(Contributions {
        a,
        g,
        residual: v0.residual,
        slope,
    }))
}

/// The errors of the fitted `params` from the data behind the sheets, at
/// `points` (those where the residual is defined); `determined[j]` false
/// leaves parameter j out (an undetermined combination). With `refits`
/// the noise part is their covariance, else the linear propagation's; the
/// smoothing bias is the propagation's in both. With `resolution` its
/// covariance is added.
pub fn data_errors<S: ParametricStress + Sync>(
    sc: &DataScene<'_, S>,
    params: &[f64],
    points: &[[f64; 2]],
    options: &BalanceOptions,
    determined: &[bool],
    refits: Option<&super::refits::NoiseRefits>,
    resolution: Option<&super::refits::Resolution>,
) -> Result<DataErrors> {
    let k = params.len().min(MAX_FREE);
    let keep: Vec<usize> = (0..k).filter(|j| determined[*j]).collect();
    let none = |k: usize| DataErrors {
        std: vec![None; k],
        noise: vec![None; k],
        noise_linear: vec![None; k],
        noise_draws: 0,
        noise_draws_failed: 0,
        bias: vec![None; k],
        resolution: vec![None; k],
        resolution_refits: None,
        correlation: vec![vec![None; k]; k],
        points: 0,
        goodness: None,
    };
    let mut a = DMatrix::zeros(k, k);
    let mut per_point: Vec<([f64; 2], DMatrix<f64>, [JetWeights; 3])> = Vec::new();
    let mut standardised = Vec::new();
    let spline = sc.foliation.field.spline();
    for p in points {
        let Ok((jet, weights)) = theta_jet_weights(sc.foliation, sc.flip, p[0], p[1]) else {
            continue;
        };
        if let Some(ci) = contributions(sc, params, options, jet, *p)? {
            a += &ci.a;
            // The weighted residual components as functionals of the fit.
            let rw: [JetWeights; 3] = std::array::from_fn(|c| {
                let sw = options.weights[c].sqrt();
                std::array::from_fn(|e| {
                    sw * (0..3).map(|m| ci.slope[c][m] * weights[m][e]).sum::<f64>()
                })
            });
            let bars = sc.foliation.field.error_bars(p[0], p[1], &rw);
            for c in 0..3 {
                standardised.push(Standardised {
                    value: options.weights[c].sqrt() * ci.residual[c],
                    std: bars[c],
                    point: *p,
                    weights: rw[c],
                });
            }
            per_point.push((*p, ci.g, weights));
        }
    }
    let kk = keep.len();
    if kk == 0 || per_point.is_empty() {
        return Ok(none(k));
    }
    let ak = DMatrix::from_fn(kk, kk, |i, j| a[(keep[i], keep[j])]);
    let Some(inv) = ak.try_inverse() else {
        return Ok(none(k));
    };
    // dp = -A^-1 G d(jet): each parameter's weights over omega's jet at
    // each point.
    let items: Vec<([f64; 2], Vec<JetWeights>)> = per_point
        .iter()
        .map(|(p, g, w)| {
            let gk = DMatrix::from_fn(kk, 3, |i, m| g[(keep[i], m)]);
            let d = -&inv * gk;
            let weights = (0..kk)
                .map(|j| std::array::from_fn(|e| (0..3).map(|m| d[(j, m)] * w[m][e]).sum::<f64>()))
                .collect();
            (*p, weights)
        })
        .collect();
    let budget = spline.sum_budget(&items, kk);
    let mut total = budget.total();
    let mut noise = budget.noise.clone();
    let mut out = none(k);
    if let Some(r) = refits {
        let drawn = DMatrix::from_fn(kk, kk, |i, l| r.covariance[(keep[i], keep[l])]);
        total += &drawn - &noise;
        noise = drawn;
        out.noise_draws = r.draws;
        out.noise_draws_failed = r.failed;
    }
    if let Some(r) = resolution {
        total += DMatrix::from_fn(kk, kk, |i, l| r.covariance[(keep[i], keep[l])]);
        for (i, &j) in keep.iter().enumerate() {
            out.resolution[j] = Some(r.covariance[(keep[i], keep[i])].sqrt());
        }
        out.resolution_refits = Some(r.clone());
    }
    out.points = per_point.len();
    out.goodness = goodness_of_fit(spline, &standardised, kk);
    for (i, &j) in keep.iter().enumerate() {
        let t = total[(i, i)].max(0.0);
        let n = noise[(i, i)].max(0.0);
        out.std[j] = Some(t.sqrt());
        out.noise[j] = Some(n.sqrt());
        out.noise_linear[j] = Some(budget.noise[(i, i)].max(0.0).sqrt());
        let res = out.resolution[j].map_or(0.0, |r| r * r);
        out.bias[j] = Some((t - n - res).max(0.0).sqrt());
        for (l, &jl) in keep.iter().enumerate() {
            let d = (total[(i, i)] * total[(l, l)]).sqrt();
            out.correlation[j][jl] = (d > 0.0).then(|| total[(i, l)] / d);
        }
    }
    Ok(out)
}

/// The spread of the fitted parameters over refits of resampled data.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Bootstrap {
    /// Refits that gave a converged, determined fit.
    pub draws: usize,
    /// Refits that did not (left out).
    pub failed: usize,
    /// Mean of each parameter over the refits.
    pub mean: Vec<f64>,
    /// Standard deviation of each over the refits.
    pub std: Vec<f64>,
    /// mean - the estimate: how far the refits move on average, an
    /// estimate of the smoothing bias (each refit smooths the already
    /// smoothed field again).
    pub shift: Vec<f64>,
}

/// A parametric bootstrap of a balance on sheets from data: `draws` times,
/// new samples are the fitted field at the sample points the field was
/// fitted to plus Gaussian noise of the fit's estimated size (missing grid
/// nodes stay missing), the spline is fitted anew with the field's own
/// settings (its smoothing chosen again), and the balance refitted from
/// `estimate`. With per-node errors (grid samples) the noise is drawn from
/// them instead, correlated as they are
/// ([`crate::model::synthetic::correlated_noise`]), and each refit takes
/// them as the original fit did. `progress` is called after each draw.
pub fn bootstrap(
    sc: &crate::model::parametric::ParametricScene,
    points: &[[f64; 2]],
    options: &BalanceOptions,
    estimate: &[f64],
    draws: usize,
    seed: u64,
    progress: &mut dyn FnMut(usize),
) -> Result<Bootstrap> {
    use crate::model::field::ScalarField;
    use crate::model::sampled::SampledField;
    use crate::model::table::Samples;
    let Some((fol, _)) = sc.sampled() else {
        return Err(crate::error::Error::Invalid(
            "bootstrap: the sheets do not come from data".into(),
        ));
    };
    let field = &fol.field;
    let Some((samples, errors, fit)) = field.fit_data() else {
        return Err(crate::error::Error::Invalid(
            "bootstrap: the sheets do not keep the data they were fitted to".into(),
        ));
    };
    let noise = field.spline().noise;
    let mut rng = crate::numerics::rng::SplitMix64(seed);
    let mut values: Vec<Vec<f64>> = Vec::new();
    let mut failed = 0;
    let free = super::refits::started_at(sc, estimate);
    for d in 0..draws {
        let mut s = samples.clone();
        match &mut s {
            Samples::Grid(g) => {
                let nz = g.z.len();
                let drawn = errors.map(|e| crate::model::synthetic::correlated_noise(e, &mut rng));
                for (k, w) in g.omega.iter_mut().enumerate() {
                    if !w.is_nan() {
                        let (h, z) = (g.h[k / nz], g.z[k % nz]);
                        let e = match &drawn {
                            Some(d) => d[k],
                            None => noise * rng.normal(),
                        };
                        *w = field.value(h, z) + e;
                    }
                }
            }
            Samples::Scattered(p) => {
                for k in 0..p.omega.len() {
                    p.omega[k] = field.value(p.h[k], p.z[k]) + noise * rng.normal();
                }
            }
        }
        let refit = crate::model::sampled::SampledFoliation::new(SampledField::fit_samples_given(
            &s, errors, fit,
        )?);
        match super::refits::refit_on(sc, refit, &free, points, options) {
            Ok(r) if r.converged => {
                values.push(r.parameters.iter().map(|p| p.value_at_stop).collect())
            }
            _ => failed += 1,
        }
        progress(d + 1);
    }
    let n = values.len();
    let k = estimate.len();
    let mean: Vec<f64> = (0..k)
        .map(|j| values.iter().map(|v| v[j]).sum::<f64>() / n.max(1) as f64)
        .collect();
    let std: Vec<f64> = (0..k)
        .map(|j| {
            let ss: f64 = values.iter().map(|v| (v[j] - mean[j]).powi(2)).sum();
            if n > 1 {
                (ss / (n - 1) as f64).sqrt()
            } else {
                f64::NAN
            }
        })
        .collect();
    Ok(Bootstrap {
        draws: n,
        failed,
        shift: (0..k).map(|j| mean[j] - estimate[j]).collect(),
        mean,
        std,
    })
}
