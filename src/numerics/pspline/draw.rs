//! Draws of a fit's own noise: the spline that the same smoothing makes of
//! the data plus a fresh draw of noise of their size: the noise refits of
//! a balance's errors (`studies::balance::refits`) and other Monte Carlo
//! checks.
//!
//! With the smoothing held, the fit is linear in the data, so adding noise
//! e to the data adds the fit of e to the coefficients. In the whitened
//! basis that fit is diagonal: whitened coefficient k moves by
//! sigma sqrt(s_k) xi_k with xi_k independent standard normals and s_k the
//! budget's sandwich weight (the shrinkage squared of a grid fit, gamma w^2
//! of a scattered one, times the diagonal of the nodes' correlation when
//! per-node errors are given), and the coefficients by T times that. No
//! data are needed again, and a draw costs one product with T.
//!
//! sigma is the fit's noise estimate, or with per-node errors their root
//! mean square (the larger of the two, as the budget takes them): a draw
//! has the field's mean noise level, not its local one.

use super::{PSpline, Whitening};
use crate::numerics::rng::SplitMix64;
use nalgebra::{DMatrix, DVector};

impl PSpline {
    /// The noise level of a draw: the estimated noise, or with per-node
    /// errors the larger of that and their root mean square.
    pub fn draw_noise_level(&self) -> f64 {
        match self.node_errors() {
            Some([rms, _]) => rms.max(self.noise.max(0.0)),
            None => self.noise,
        }
    }

    /// Standard normal deviates, one per whitened coefficient: the xi of
    /// [`PSpline::with_noise`], drawn from `rng`.
    pub fn noise_deviates(&self, rng: &mut SplitMix64) -> Vec<f64> {
        (0..self.budget.s.len()).map(|_| rng.normal()).collect()
    }

    /// This fit with `scale` times the noise of the deviates `xi` added
    /// ([`PSpline::noise_deviates`]): the spline the same smoothing would
    /// make of the data with noise of variance `scale^2 sigma^2` more. The
    /// error budget stays the original fit's.
    ///
    /// # Panics
    /// If `xi` does not hold one deviate per coefficient.
    pub fn with_noise(&self, xi: &[f64], scale: f64) -> PSpline {
        let n = self.budget.s.len();
        assert_eq!(xi.len(), n, "one deviate per whitened coefficient");
        let sigma = scale * self.draw_noise_level();
        let white: Vec<f64> = (0..n)
            .map(|k| sigma * self.budget.s[k].max(0.0).sqrt() * xi[k])
            .collect();
        let (kx, kz) = (self.coef.nrows(), self.coef.ncols());
        let delta = match &self.whitening {
            Whitening::Separable { tx, tz } => {
                let w = DMatrix::from_column_slice(tx.ncols(), tz.ncols(), &white);
                tx * w * tz.transpose()
            }
            Whitening::Full { tt } => {
                let c = tt.tr_mul(&DVector::from_vec(white));
                DMatrix::from_column_slice(kx, kz, c.as_slice())
            }
        };
        let mut out = self.clone();
        out.coef += delta;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::pspline::{fit_grid, fit_scattered, PSplineOptions};
    use num_dual::Dual64;

    /// The spread of a value over draws is the fit's own noise error of
    /// that value (the sandwich), on a grid and on scattered data.
    #[test]
    fn draws_spread_as_the_fits_noise_error() {
        let mut rng = SplitMix64(7);
        let xs: Vec<f64> = (0..30).map(|i| i as f64 / 29.0).collect();
        let zs: Vec<f64> = (0..25).map(|i| i as f64 / 24.0).collect();
        let f = |x: f64, z: f64| (3.0 * x).sin() * (1.0 + z * z);
        let y = DMatrix::from_fn(30, 25, |i, j| f(xs[i], zs[j]) + 0.01 * rng.normal());
        let grid = fit_grid(&xs, &zs, &y, &PSplineOptions::default()).unwrap();
        let (mut h, mut z, mut v) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..900 {
            let (a, b) = (rng.unit(), rng.unit());
            h.push(a);
            z.push(b);
            v.push(f(a, b) + 0.01 * rng.normal());
        }
        let scattered = fit_scattered(&h, &z, &v, &PSplineOptions::default()).unwrap();
        for s in [&grid, &scattered] {
            let at = [0.43, 0.61];
            let w = [[0.0, 1.0, 0.0, 0.0, 0.0, 0.0]];
            let expected = s.functional_errors(at[0], at[1], &w)[0].noise;
            let d0 = s.value(seeded(at[0]), Dual64::from(at[1]));
            let draws = 2000;
            let mut ss = 0.0;
            for _ in 0..draws {
                let xi = s.noise_deviates(&mut rng);
                let d = s
                    .with_noise(&xi, 1.0)
                    .value(seeded(at[0]), Dual64::from(at[1]));
                ss += (d.eps - d0.eps).powi(2);
            }
            let spread = (ss / draws as f64).sqrt();
            // 2000 draws: the spread's relative standard error is 1.6 %.
            assert!(
                (spread / expected - 1.0).abs() < 0.06,
                "spread {spread} against the budget's {expected}"
            );
        }
    }

    /// x with its derivative seeded: the value's d_x.
    fn seeded(x: f64) -> Dual64 {
        Dual64::from(x).derivative()
    }
}
