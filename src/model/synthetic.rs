//! Synthetic samples: a known field of the scene's coordinates with
//! Gaussian noise, on a grid or at random points, for the calibrations
//! (`studies::calibration`) and the zones of laws
//! (`studies::balanced_zone`).

use crate::model::geometry::Geometry;
use crate::model::table::{GridSamples, Samples, ScatteredSamples};
use crate::numerics::rng::SplitMix64;

/// One noise draw of `value` over the rectangle `[h, z]`: on a grid of
/// step `step`, or at `scattered` uniform random points when `step` is
/// `None`, with Gaussian noise of standard deviation `noise`.
pub fn draw_samples(
    value: &dyn Fn(f64, f64) -> f64,
    geometry: Geometry,
    [h, z]: [[f64; 2]; 2],
    step: Option<f64>,
    scattered: usize,
    noise: f64,
    seed: u64,
) -> Samples {
    let mut rng = SplitMix64(seed);
    let Some(step) = step else {
        let (mut hs, mut zs, mut omega) = (vec![], vec![], vec![]);
        for _ in 0..scattered {
            let a = rng.uniform(h[0], h[1]);
            let b = rng.uniform(z[0], z[1]);
            hs.push(a);
            zs.push(b);
            omega.push(value(a, b) + noise * rng.normal());
        }
        return Samples::Scattered(ScatteredSamples {
            geometry,
            h: hs,
            z: zs,
            omega,
            source: "omega".into(),
            distinct: [scattered, scattered],
        });
    };
    let n = |a: [f64; 2]| ((a[1] - a[0]) / step).round() as usize + 1;
    let hs: Vec<f64> = (0..n(h)).map(|i| h[0] + step * i as f64).collect();
    let zs: Vec<f64> = (0..n(z)).map(|j| z[0] + step * j as f64).collect();
    let mut omega = Vec::with_capacity(hs.len() * zs.len());
    for &a in &hs {
        for &b in &zs {
            omega.push(value(a, b) + noise * rng.normal());
        }
    }
    Samples::Grid(GridSamples {
        geometry,
        h: hs,
        z: zs,
        omega,
        source: "omega".into(),
    })
}

/// One draw of noise with the per-node errors `e`: Gaussian, of std
/// `e.std` at each node, correlated between nodes as exp(-d^2 / L^2) with
/// L = `e.correlation_length` (independent when `None` or 0), the model
/// `numerics::pspline` propagates them with. Row-major in h as `e.std`;
/// NaN where `e.std` is NaN. The correlation factors along h and z, so the
/// draw is D (Lh Xi Lz^T) with L the Cholesky factors of the two 1D
/// correlation matrices and Xi white.
pub fn correlated_noise(e: &crate::model::table::NodeErrors, rng: &mut SplitMix64) -> Vec<f64> {
    use nalgebra::DMatrix;
    let l = e.correlation_length.unwrap_or(0.0);
    let factor = |v: &[f64]| {
        // A little on the diagonal keeps a nearly singular correlation
        // (L many spacings) factorable; it adds 1e-9 of white noise.
        let c = crate::numerics::pspline::node_correlation(v, l)
            + DMatrix::identity(v.len(), v.len()) * 1e-9;
        c.cholesky()
            .map(|f| f.l())
            .unwrap_or_else(|| DMatrix::identity(v.len(), v.len()))
    };
    let (lh, lz) = (factor(&e.h), factor(&e.z));
    let (nh, nz) = (e.h.len(), e.z.len());
    let white = DMatrix::from_fn(nh, nz, |_, _| rng.normal());
    let draw = &lh * white * lz.transpose();
    (0..nh * nz)
        .map(|k| e.std[k] * draw[(k / nz, k % nz)])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn correlated_noise_has_the_given_std_and_correlation() {
        let h: Vec<f64> = (0..40).map(|i| i as f64 * 0.1).collect();
        let e = crate::model::table::NodeErrors {
            column: "omega_std".into(),
            h: h.clone(),
            z: h,
            std: vec![0.5; 1600],
            correlation_length: Some(0.2),
        };
        let mut rng = SplitMix64(3);
        let (mut var, mut cov, mut far, mut n) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..200 {
            let d = correlated_noise(&e, &mut rng);
            for i in 0..39 {
                for j in 0..40 {
                    let k = i * 40 + j;
                    var += d[k] * d[k];
                    // One spacing along h: exp(-(0.1 / 0.2)^2) = 0.7788.
                    cov += d[k] * d[k + 40];
                    far += d[k] * d[(k + 400) % 1600];
                    n += 1.0;
                }
            }
        }
        let (var, cov, far) = (var / n, cov / n, far / n);
        assert!((var / 0.25 - 1.0).abs() < 0.02, "{var}");
        assert!((cov / var - (-0.25f64).exp()).abs() < 0.02, "{}", cov / var);
        assert!((far / var).abs() < 0.02, "{}", far / var);
    }
}
