//! The alpha in {0, 1} argument: level curves r1(z) = r0(z) + A z^alpha
//! around Unger's centre curve r0 in the Couette cell with constant mu. To
//! lowest order in z the force residual along r1 is A alpha (alpha - 1)
//! z^(alpha - 2) (from r1''), so only alpha = 0 or 1 can balance forces; the
//! scan measures the exponent of |residual| against z with the full residual
//! machinery (AD frame of the family, eq. (18), constitutive law).

use crate::ad::DualF64;
use crate::error::ensure;
use crate::kernel::residual::residual_at;
use crate::model::constitutive::Constitutive;
use crate::model::field::ScalarField;
use crate::model::foliation::CurveFamily;
use crate::model::geometry::Geometry;
use crate::quantity::Quantity;
use crate::studies::unger::{CenterCurve, Curve, UngerError, UngerOptions};

/// The family r = r0(z) + A z^alpha, evaluated as `value(z, A)`.
#[derive(Clone, Debug)]
pub struct PowerLawFamily<'a> {
    /// Unger's centre curve.
    pub r0: &'a CenterCurve,
    /// The exponent.
    pub alpha: f64,
}

impl ScalarField for PowerLawFamily<'_> {
    #[inline]
    fn value<D: DualF64>(&self, z: D, a: D) -> D {
        self.r0.r(z) + a * z.powf(self.alpha)
    }
}

/// Settings of the scan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScanOptions {
    /// Filling height H.
    pub height: f64,
    /// Slit radius Rs.
    pub rs: f64,
    /// Fit range in z as fractions of H.
    pub fit_range: [f64; 2],
    /// Points per curve in the fit range (log-spaced).
    pub points: usize,
    /// Largest slope perturbation |A alpha z^(alpha-1)| allowed in the fit range.
    pub max_slope_perturbation: f64,
    /// Amplitude A of the first curve; `None` picks it so that the slope
    /// perturbation is 1e-3 at the bottom of the fit range.
    pub amplitude: Option<f64>,
}

impl Default for ScanOptions {
    fn default() -> Self {
        ScanOptions {
            height: 0.6,
            rs: 1.0,
            fit_range: [1e-4, 1e-2],
            points: 24,
            max_slope_perturbation: 0.1,
            amplitude: None,
        }
    }
}

/// One level curve of the scan.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ScanCurve {
    /// Its amplitude A.
    pub amplitude: f64,
    /// Fitted exponent of |residual| against z.
    pub fitted_exponent: f64,
    /// (z, |R|) samples.
    pub samples: Vec<[f64; 2]>,
}

/// The scan result for one alpha.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ScanResult {
    /// The exponent of the family.
    pub alpha: f64,
    /// Mean fitted exponent of |residual| over the curves; `None` in the
    /// nonlinear regime.
    pub fitted_exponent: Option<f64>,
    /// What the lowest-order argument predicts when the leading order does not vanish.
    pub expected_if_nonvanishing: f64,
    /// [z_min, z_max] of the fit.
    pub fit_range: [f64; 2],
    /// True when the z^(alpha-2) term is absent (the fit is far from alpha - 2).
    pub leading_order_vanishes: Option<bool>,
    /// Largest |A alpha z^(alpha-1)| over the fit range and curves.
    pub max_slope_perturbation: f64,
    /// `linear` (small perturbation of r0) or `nonlinear` (sheets turn horizontal).
    pub regime: String,
    /// Per curve.
    pub curves: Vec<ScanCurve>,
}

/// Least-squares slope of y against x.
pub fn fit_slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// Scan the family r0 + A z^alpha for each alpha.
pub fn family_scan(
    alphas: &[f64],
    opt: &ScanOptions,
    mu: f64,
) -> Result<Vec<ScanResult>, UngerError> {
    for &alpha in alphas {
        ensure(
            Quantity::Alpha,
            alpha,
            (0.0..=4.0).contains(&alpha),
            "the scan takes 0 <= alpha <= 4",
        )?;
    }
    ensure(
        Quantity::Mu,
        mu,
        mu > 0.0,
        "a friction coefficient must be positive",
    )?;
    let sol = crate::studies::unger::solve(
        opt.height,
        opt.rs,
        &UngerOptions {
            samples: 4001,
            ..UngerOptions::default()
        },
    )?;
    let r0 = CenterCurve::new(&sol);
    let law = Constitutive::constant_mu(mu, opt.height, 1.0);
    let (zlo, zhi) = (opt.fit_range[0] * opt.height, opt.fit_range[1] * opt.height);
    let mut results = Vec::new();
    for &alpha in alphas {
        let a0 = opt.amplitude.unwrap_or(if alpha > 0.0 {
            1e-3 * zlo.powf(1.0 - alpha) / alpha
        } else {
            1e-3 * opt.height
        });
        let slope_pert = |a: f64, z: f64| (a * alpha * z.powf(alpha - 1.0)).abs();
        // Keep only the part of the fit range where the sheets are a small perturbation.
        let amplitudes = [a0, -a0, 3.0 * a0, -3.0 * a0];
        let ok_z = |z: f64| {
            amplitudes
                .iter()
                .all(|&a| slope_pert(a, z) <= opt.max_slope_perturbation)
        };
        let zs: Vec<f64> = (0..opt.points)
            .map(|i| zlo * (zhi / zlo).powf(i as f64 / (opt.points - 1) as f64))
            .filter(|&z| ok_z(z))
            .collect();
        let max_pert = zs
            .iter()
            .flat_map(|&z| amplitudes.iter().map(move |&a| slope_pert(a, z)))
            .fold(0.0, f64::max);
        let linear = zs.len() >= 2 && zs[zs.len() - 1] / zs[0] >= 10.0;
        let mut curves = Vec::new();
        if linear {
            for &a in &amplitudes {
                let fam = CurveFamily {
                    f: PowerLawFamily { r0: &r0, alpha },
                    guess: a,
                };
                let mut samples = Vec::new();
                for &z in &zs {
                    let r = r0.r(z) + a * z.powf(alpha);
                    if let Ok(v) = residual_at(Geometry::Axisymmetric, &fam, &law, r, z)
                        && v.norm > 0.0
                    {
                        samples.push([z, v.norm]);
                    }
                }
                if samples.len() >= 2 {
                    let lx: Vec<f64> = samples.iter().map(|s| s[0].ln()).collect();
                    let ly: Vec<f64> = samples.iter().map(|s| s[1].ln()).collect();
                    curves.push(ScanCurve {
                        amplitude: a,
                        fitted_exponent: fit_slope(&lx, &ly),
                        samples,
                    });
                }
            }
        }
        let fitted = (!curves.is_empty())
            .then(|| curves.iter().map(|c| c.fitted_exponent).sum::<f64>() / curves.len() as f64);
        results.push(ScanResult {
            alpha,
            fitted_exponent: fitted,
            expected_if_nonvanishing: alpha - 2.0,
            fit_range: [
                zs.first().copied().unwrap_or(zlo),
                zs.last().copied().unwrap_or(zhi),
            ],
            leading_order_vanishes: fitted.map(|f| (f - (alpha - 2.0)).abs() > 0.25),
            max_slope_perturbation: max_pert,
            regime: if linear { "linear" } else { "nonlinear" }.into(),
            curves,
        });
    }
    Ok(results)
}
