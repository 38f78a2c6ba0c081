//! The noise part of a balance's errors on sheets from data, by refits
//! over draws of the data's noise.
//!
//! Each draw adds a fresh draw of the data's noise to the fitted sheets,
//! the smoothing held ([`crate::model::sampled::SampledFoliation::with_noise`]:
//! the spline that the same smoothing makes of the data plus the noise,
//! one product with the whitening, no data needed), and the balance is
//! refitted from the estimate. The covariance of the refitted parameters
//! is the noise part of their errors.
//!
//! The linear propagation of [`super::data`] gives the same where the
//! balance is linear in the sheets' jet, but a law parameter such as q in
//! mu0 (1 - q theta^2/2) multiplies products of theta and its derivatives:
//! on the cell zone of a law with q = 0.5 (docs/theory.md), the linear
//! noise part was 1.3 to 2 times the spread of the refits, which matched
//! the spread of q over independent noise draws of the data (0.30), and
//! the reported errors covered q at 1 sigma in 91 % of draws, far above
//! the 68 % an honest error gives.

use super::{balance, BalanceOptions, BalanceReport};
use crate::error::Result;
use crate::model::foliation::FoliationSpec;
use crate::model::parametric::{Fixed, FormulaFoliation, FreeParameter, ParametricScene};
use crate::model::sampled::SampledFoliation;
use crate::numerics::rng::SplitMix64;
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Refits by default ([`BalanceOptions::noise_draws`]): the standard
/// deviation of a standard deviation from 40 draws is 11 % of it.
pub const DEFAULT_NOISE_DRAWS: usize = 40;

/// Fewest converged refits that give a covariance; with fewer the linear
/// propagation is kept.
pub const MIN_NOISE_DRAWS: usize = 10;

/// The refits' covariance of the parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseRefits {
    /// Covariance of the refitted parameters (k x k, all parameters).
    pub covariance: DMatrix<f64>,
    /// Refits that converged.
    pub draws: usize,
    /// Refits that did not (left out).
    pub failed: usize,
}

/// Refit the balance of `sc` at `points` from `estimate` on `draws` draws
/// of the data's noise (seeded by `seed`); `None` when the sheets do not
/// come from data or fewer than [`MIN_NOISE_DRAWS`] refits converge.
pub fn noise_refits(
    sc: &ParametricScene,
    points: &[[f64; 2]],
    options: &BalanceOptions,
    estimate: &[f64],
    draws: usize,
    seed: u64,
) -> Result<Option<NoiseRefits>> {
    let Some((fol, _)) = sc.sampled() else {
        return Ok(None);
    };
    let free = started_at(sc, estimate);
    let mut rng = SplitMix64(seed);
    let deviates: Vec<Vec<f64>> = (0..draws)
        .map(|_| fol.field.spline().noise_deviates(&mut rng))
        .collect();
    let refits: Vec<Option<Vec<f64>>> = deviates
        .par_iter()
        .map(|xi| -> Result<Option<Vec<f64>>> {
            let r = refit_on(sc, fol.with_noise(xi, 1.0), &free, points, options)?;
            Ok((r.converged && r.degenerate.is_none())
                .then(|| r.parameters.iter().map(|p| p.value_at_stop).collect()))
        })
        .collect::<Result<_>>()?;
    let values: Vec<Vec<f64>> = refits.into_iter().flatten().collect();
    Ok(
        covariance(&values, estimate.len()).map(|covariance| NoiseRefits {
            covariance,
            draws: values.len(),
            failed: draws - values.len(),
        }),
    )
}

/// Segments fewer in each direction of the refits behind the resolution
/// error ([`resolution_refits`]).
pub const RESOLUTION_STEPS: [usize; 2] = [1, 2];

/// The parameters' change when the sheets' data are fitted on coarser
/// bases.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Resolution {
    /// Segments fewer in each direction, per refit that converged.
    pub fewer: Vec<usize>,
    /// The refitted parameters, one row per entry of `fewer`.
    pub values: Vec<Vec<f64>>,
    /// The sample covariance of the estimate and the refits (k x k): the
    /// resolution part of the parameters' covariance.
    #[cfg_attr(feature = "serde", serde(skip))]
    pub covariance: DMatrix<f64>,
}

/// The balance of `sc` refitted from `estimate` on sheets fitted to the
/// same data with [`RESOLUTION_STEPS`] segments fewer in each direction.
///
/// What a law's parameter says about sheets from data can depend on the
/// basis that represents them as much as on the data's noise: on the
/// planar zone of a law (docs/theory.md) q moved by 0.4 to 1.7 between
/// fits with one and two segments fewer, while the noise moved it by 0.6,
/// and neither the noise nor the smoothing step of the error budget sees
/// that. The parameters' spread over the three bases (the sample
/// covariance of the estimate and the refits) is that part of the error;
/// on that zone it brought 2-sigma coverage from 52 % to 94 %. `None` when the
/// sheets do not come from data kept with them or no refit converges.
pub fn resolution_refits(
    sc: &ParametricScene,
    points: &[[f64; 2]],
    options: &BalanceOptions,
    estimate: &[f64],
) -> Result<Option<Resolution>> {
    let Some((fol, _)) = sc.sampled() else {
        return Ok(None);
    };
    let free = started_at(sc, estimate);
    let mut fewer = Vec::new();
    let mut values = Vec::new();
    for step in RESOLUTION_STEPS {
        let Some(Ok(field)) = fol.field.refit_coarser(step) else {
            continue;
        };
        let sheets = SampledFoliation {
            field,
            noise_gate: fol.noise_gate,
        };
        let r = refit_on(sc, sheets, &free, points, options)?;
        if r.converged && r.degenerate.is_none() {
            fewer.push(step);
            values.push(
                r.parameters
                    .iter()
                    .map(|p| p.value_at_stop)
                    .collect::<Vec<f64>>(),
            );
        }
    }
    if values.is_empty() {
        return Ok(None);
    }
    let mut all = values.clone();
    all.push(estimate.to_vec());
    let covariance = sample_covariance(&all, estimate.len());
    Ok(Some(Resolution {
        fewer,
        values,
        covariance,
    }))
}

/// The free parameters of `sc` started at `estimate`, clamped to their
/// bounds: where refits start.
pub(super) fn started_at(sc: &ParametricScene, estimate: &[f64]) -> Vec<FreeParameter> {
    let mut free = sc.free.clone();
    for (f, e) in free.iter_mut().zip(estimate) {
        f.start = e.clamp(f.lower, f.upper);
    }
    free
}

/// The balance of `sc` with its sheets replaced by `sheets`, from `free`.
pub(super) fn refit_on(
    sc: &ParametricScene,
    sheets: SampledFoliation,
    free: &[FreeParameter],
    points: &[[f64; 2]],
    options: &BalanceOptions,
) -> Result<BalanceReport> {
    let mut scene = sc.clone();
    scene.foliation.inner = FormulaFoliation::Fixed(Fixed(FoliationSpec::Data(Box::new(sheets))));
    balance(
        scene.geometry,
        &scene.foliation,
        &scene.stress,
        scene.body,
        free,
        points,
        options,
    )
}

/// The sample covariance of `values` (draws x k), `None` below
/// [`MIN_NOISE_DRAWS`].
fn covariance(values: &[Vec<f64>], k: usize) -> Option<DMatrix<f64>> {
    (values.len() >= MIN_NOISE_DRAWS).then(|| sample_covariance(values, k))
}

/// The unbiased sample covariance of `values` (at least two rows of k).
fn sample_covariance(values: &[Vec<f64>], k: usize) -> DMatrix<f64> {
    let n = values.len();
    let mean: Vec<f64> = (0..k)
        .map(|j| values.iter().map(|v| v[j]).sum::<f64>() / n as f64)
        .collect();
    DMatrix::from_fn(k, k, |a, b| {
        values
            .iter()
            .map(|v| (v[a] - mean[a]) * (v[b] - mean[b]))
            .sum::<f64>()
            / (n - 1) as f64
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_covariance_is_the_unbiased_sample_covariance() {
        let values: Vec<Vec<f64>> = (0..12)
            .map(|i| vec![i as f64, 2.0 * i as f64 + 1.0])
            .collect();
        let c = covariance(&values, 2).unwrap();
        // Var(0..11) = 13 with n - 1.
        assert!((c[(0, 0)] - 13.0).abs() < 1e-12);
        assert!((c[(0, 1)] - 26.0).abs() < 1e-12);
        assert!((c[(1, 1)] - 52.0).abs() < 1e-12);
        assert!(covariance(&values[..MIN_NOISE_DRAWS - 1], 2).is_none());
    }
}
