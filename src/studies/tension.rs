//! The planar tension contradiction (`eq:27`): in the linear split-bottom cell
//! with constant mu, the e2 and e3 balances combine to P' kappa1 = rho g sin(theta).
//! For upward-bending sheets x = A z^alpha (0 < alpha < 1) kappa1 and theta
//! have opposite signs, so the P' balance requires is negative (tension),
//! impossible for a cohesionless material; for alpha > 1 it stays positive.

use crate::error::ensure;
use crate::kernel::frame::ShearFreeFrame;
use crate::model::foliation::CurveFamily;
use crate::model::geometry::Geometry;
use crate::quantity::Quantity;
use crate::scalar_field;

/// The test for one alpha.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct TensionResult {
    /// Exponent of the sheets x = A z^alpha.
    pub alpha: f64,
    /// Fraction of the sampled shear zone where the required P' < 0.
    pub negative_fraction: Option<f64>,
    /// Smallest required P'.
    pub min_required_pp: Option<f64>,
    /// Largest required P'.
    pub max_required_pp: Option<f64>,
    /// Points where P' was computed.
    pub points: usize,
    /// Points skipped because kappa1 = 0 there (straight sheets: P' unbounded).
    pub straight: usize,
    /// The sampled curves' amplitudes (each with both signs).
    pub amplitudes: Vec<f64>,
    /// The sampled heights, [z_min, z_max].
    pub z_range: [f64; 2],
}

/// Amplitudes A of the curves the command line samples.
pub const DEFAULT_AMPLITUDES: [f64; 4] = [0.05, 0.1, 0.2, 0.4];

/// Sampled heights as fractions of H.
const Z_FRACTIONS: [f64; 2] = [0.05, 0.95];

/// Sample the shear zone by the curves x = A z^alpha, A in `amplitudes` (both
/// signs), at `nz` heights from 0.05 H to 0.95 H, and compute the P' that
/// `eq:27` requires, P' = rho g sin(theta)/kappa1, with theta and kappa1 by AD.
pub fn tension_test(
    alpha: f64,
    height: f64,
    rho_g: f64,
    amplitudes: &[f64],
    nz: usize,
) -> crate::error::Result<TensionResult> {
    ensure(
        Quantity::Alpha,
        alpha,
        alpha > 0.0,
        "sheets x = A z^alpha need alpha > 0",
    )?;
    ensure(Quantity::Height, height, height > 0.0, "must be positive")?;
    ensure(Quantity::RhoG, rho_g, true, "must be a finite number")?;
    if nz < 2 || amplitudes.is_empty() {
        return Err(crate::error::Error::Invalid(
            "the tension test needs at least one amplitude and two heights".into(),
        ));
    }
    let fam = CurveFamily::new(scalar_field!([alpha], |z, a| a * z.powf(alpha)));
    let mut req = Vec::new();
    let mut straight = 0;
    for &a0 in amplitudes {
        for a in [a0, -a0] {
            for j in 0..nz {
                let t = j as f64 / (nz.max(2) - 1) as f64;
                let z = height * (Z_FRACTIONS[0] + (Z_FRACTIONS[1] - Z_FRACTIONS[0]) * t);
                let x = a * z.powf(alpha);
                match ShearFreeFrame::at(
                    Geometry::Planar,
                    &CurveFamily {
                        guess: a,
                        ..fam.clone()
                    },
                    x,
                    z,
                ) {
                    Ok(f) if f.kappa1.abs() > 1e-12 * (1.0 / height) => {
                        req.push(rho_g * f.theta.sin() / f.kappa1)
                    }
                    Ok(_) => straight += 1,
                    Err(_) => straight += 1,
                }
            }
        }
    }
    let n = req.len();
    let stat =
        |f: fn(f64, f64) -> f64, init: f64| (n > 0).then(|| req.iter().cloned().fold(init, f));
    Ok(TensionResult {
        alpha,
        negative_fraction: (n > 0)
            .then(|| req.iter().filter(|p| **p < 0.0).count() as f64 / n as f64),
        min_required_pp: stat(f64::min, f64::INFINITY),
        max_required_pp: stat(f64::max, f64::NEG_INFINITY),
        points: n,
        straight,
        amplitudes: amplitudes.to_vec(),
        z_range: [Z_FRACTIONS[0] * height, Z_FRACTIONS[1] * height],
    })
}
