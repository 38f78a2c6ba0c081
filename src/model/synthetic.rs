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
