//! Goodness of fit of residuals with error bars from data: is the residual
//! of eq. (18) consistent with zero within the data's noise?
//!
//! The statistic is T = sum (R / std)^2 over the m residual components
//! with a non-zero error bar. The components are correlated (the smoothing
//! ties neighbouring points together, and the three components at a point
//! share its jet), so T is not chi^2 with m degrees of freedom but close to
//! (m / nu) chi^2_nu with the effective number of independent values
//! nu = m^2 / tr(C^2), C the correlation of the components over noise
//! draws (Satterthwaite's match of the first two moments). With k fitted
//! parameters the degrees of freedom are nu - k, chi^2/dof = (T nu / m) /
//! (nu - k), and the p-value P(chi^2_(nu - k) > T nu / m). Above 300 values
//! tr(C^2) is estimated from a fixed random subset of them (the diagonal
//! exactly, the off-diagonal sum scaled by the number of pairs).

use crate::numerics::chi2::chi2_sf;
use crate::numerics::pspline::{JetWeights, PSpline};
use crate::numerics::rng::SplitMix64;

/// The p-value below which the residual is called inconsistent with the
/// data's noise.
pub const CONSISTENT_P: f64 = 0.01;

/// Most values whose correlations are computed for the effective count.
pub const CORRELATION_SUBSET: usize = 300;

/// One residual component with its error bar and the jet functional whose
/// noise it is (for the correlations).
#[derive(Clone, Copy, Debug)]
pub struct Standardised {
    /// The residual component.
    pub value: f64,
    /// Its error bar (one standard deviation).
    pub std: f64,
    /// Where.
    pub point: [f64; 2],
    /// Its weights over omega's jet there.
    pub weights: JetWeights,
}

/// The goodness of fit.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct GoodnessOfFit {
    /// Residual components with a non-zero error bar (m).
    pub values: usize,
    /// T = sum (R / std)^2.
    pub chi2: f64,
    /// The effective number of independent values, nu = m^2 / tr(C^2).
    pub effective_values: f64,
    /// Fitted parameters (k).
    pub parameters: usize,
    /// Degrees of freedom, nu - k.
    pub dof: f64,
    /// (T nu / m) / (nu - k): about 1 when the residual is noise.
    pub chi2_per_dof: f64,
    /// P(chi^2_dof > T nu / m).
    pub p_value: f64,
    /// Fraction of the components with |R| > 3 std.
    pub beyond_3_sigma: f64,
    /// p >= [`CONSISTENT_P`] with at least one degree of freedom.
    pub consistent: bool,
}

impl GoodnessOfFit {
    /// The verdict in one line.
    pub fn verdict(&self) -> String {
        let what = if self.consistent {
            "consistent with the data's noise"
        } else if self.dof <= 0.0 {
            "UNDECIDED (no degree of freedom left)"
        } else {
            "NOT consistent with the data's noise"
        };
        format!(
            "{what}: chi2/dof = {:.3} over {:.1} effective values (of {}; {} parameter(s) fitted), p = {:.2e}; {:.1} % beyond 3 sigma",
            self.chi2_per_dof,
            self.effective_values,
            self.values,
            self.parameters,
            self.p_value,
            100.0 * self.beyond_3_sigma
        )
    }
}

/// The goodness of fit of `values` (components with std 0 are left out)
/// with `parameters` fitted, the correlations from `spline`'s noise.
/// `None` without any value.
pub fn goodness_of_fit(
    spline: &PSpline,
    values: &[Standardised],
    parameters: usize,
) -> Option<GoodnessOfFit> {
    let used: Vec<&Standardised> = values
        .iter()
        .filter(|v| v.std > 0.0 && v.std.is_finite() && v.value.is_finite())
        .collect();
    let m = used.len();
    if m == 0 {
        return None;
    }
    let chi2: f64 = used.iter().map(|v| (v.value / v.std).powi(2)).sum();
    let beyond = used.iter().filter(|v| v.value.abs() > 3.0 * v.std).count();
    // The subset for the correlations: all, or a fixed random draw.
    let mut idx: Vec<usize> = (0..m).collect();
    if m > CORRELATION_SUBSET {
        let mut rng = SplitMix64(0x5eed);
        for i in 0..CORRELATION_SUBSET {
            let j = i + (rng.next_u64() % (m - i) as u64) as usize;
            idx.swap(i, j);
        }
        idx.truncate(CORRELATION_SUBSET);
    }
    let items: Vec<([f64; 2], JetWeights)> = idx
        .iter()
        .map(|&i| (used[i].point, used[i].weights))
        .collect();
    let c = spline.noise_correlation(&items);
    let s = items.len();
    let off: f64 = (0..s)
        .flat_map(|a| (0..s).filter(move |b| *b != a).map(move |b| (a, b)))
        .map(|(a, b)| c[(a, b)] * c[(a, b)])
        .sum();
    let (mf, sf) = (m as f64, s as f64);
    let pairs = if s > 1 {
        mf * (mf - 1.0) / (sf * (sf - 1.0))
    } else {
        0.0
    };
    let trace = mf + pairs * off;
    let nu = (mf * mf / trace).min(mf);
    let dof = nu - parameters as f64;
    let scaled = chi2 * nu / mf;
    let (chi2_per_dof, p_value) = if dof > 0.0 {
        (scaled / dof, chi2_sf(scaled, dof))
    } else {
        (f64::NAN, f64::NAN)
    };
    Some(GoodnessOfFit {
        values: m,
        chi2,
        effective_values: nu,
        parameters,
        dof,
        chi2_per_dof,
        p_value,
        beyond_3_sigma: beyond as f64 / mf,
        consistent: dof > 0.0 && p_value >= CONSISTENT_P,
    })
}

/// The goodness of fit of a residual report on a sampled foliation (no
/// parameter fitted): every defined point's components with their error
/// bars ([`crate::kernel::uncertainty::residual_functionals`]).
pub fn residual_goodness<S: crate::model::stress::StressModel>(
    fol: &crate::model::sampled::SampledFoliation,
    flip: bool,
    stress: &S,
    body: crate::model::constitutive::BodyForce,
    report: &crate::kernel::residual::ResidualReport,
) -> Option<GoodnessOfFit> {
    let g = report.geometry;
    let mut values = Vec::new();
    for p in &report.points {
        let (Some(v), [h, z]) = (p.outcome.values(), p.coords) else {
            continue;
        };
        let Ok((std, weights)) =
            crate::kernel::uncertainty::residual_functionals(fol, flip, stress, body, g, h, z)
        else {
            continue;
        };
        for c in 0..3 {
            values.push(Standardised {
                value: v.residual[c],
                std: std[c],
                point: [h, z],
                weights: weights[c],
            });
        }
    }
    goodness_of_fit(fol.field.spline(), &values, 0)
}
