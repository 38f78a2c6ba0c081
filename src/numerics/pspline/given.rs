//! Per-node errors that come with grid data (a coarse-graining's time-block
//! standard errors), and the spatial correlation of those errors.
//!
//! A kernel-smoothed field's neighbouring nodes share grains, so their
//! errors are correlated: Cov(e_a, e_b) = sigma_a sigma_b rho(|x_a - x_b|).
//! The spline, which sees only the residuals, takes such noise for signal
//! and estimates a noise far below the nodes' real errors. With the errors
//! given, the fit's error budget is propagated from them instead:
//!
//! - rho(d) = exp(-d^2 / L^2), which integrates to pi L^2, the area a
//!   kernel of correlation length L averages over (`particles::kernel`);
//!   it factors into rho_x rho_z, so in the whitened basis of a grid fit
//!   the covariance of the whitened data is sigma^2 Kx (x) Kz with
//!   K = T^T B^T C B T per direction (C_ab = exp(-(x_a - x_b)^2 / L^2)).
//! - The budget keeps only the diagonal kx_i kz_j of that covariance (the
//!   whitened modes are close to Fourier modes, in which a stationary
//!   correlation is diagonal); each whitened coefficient's noise weights
//!   are multiplied by it. With L = 0 it is 1 (independent nodes).
//! - sigma is the nodes' own error near the point (bilinear in the grid
//!   of given errors), not one level for the whole field.
//! - Where the residuals scatter more than the given errors allow (a model
//!   that does not fit, or errors that are too small), the factor is never
//!   below (estimated noise / rms given error)^2: the larger of the two
//!   noises counts.

use super::variance::{whitened_jet, JetWeights, JET_ORDERS};
use super::{basis_matrix, PSpline, Whitening};
use crate::error::{Error, Result};
use crate::numerics::bspline::UniformBasis;
use crate::quantity::Quantity;
use nalgebra::DMatrix;

/// The per-node errors a grid fit's error budget is propagated from.
#[derive(Clone, Debug)]
pub(super) struct GivenNoise {
    xs: Vec<f64>,
    zs: Vec<f64>,
    /// sigma at node (i, j), missing nodes filled with the median.
    std: DMatrix<f64>,
    /// Root mean square of the given errors.
    rms: f64,
    /// L of rho(d) = exp(-d^2 / L^2).
    correlation_length: f64,
    /// K = T^T B^T C B T along x and along z.
    kx: DMatrix<f64>,
    kz: DMatrix<f64>,
    /// The fit's shrinkage f of each whitened coefficient (index i + kx j).
    shrink: DMatrix<f64>,
    /// The least factor of the noise variance: (estimated noise / rms)^2.
    floor: f64,
}

impl GivenNoise {
    /// sigma at (x, z), bilinear between the nodes (constant beyond them).
    fn at(&self, x: f64, z: f64) -> f64 {
        let (i, a) = bracket(&self.xs, x);
        let (j, b) = bracket(&self.zs, z);
        let s = |di: usize, dj: usize| self.std[(i + di, j + dj)];
        (1.0 - a) * ((1.0 - b) * s(0, 0) + b * s(0, 1)) + a * ((1.0 - b) * s(1, 0) + b * s(1, 1))
    }
}

/// The index k with v[k] <= t <= v[k + 1] (clamped) and the fraction of the
/// way from v[k] to v[k + 1]; a single coordinate gives (0, 0).
fn bracket(v: &[f64], t: f64) -> (usize, f64) {
    if v.len() < 2 {
        return (0, 0.0);
    }
    let k = v.partition_point(|&x| x <= t).clamp(1, v.len() - 1) - 1;
    let f = ((t - v[k]) / (v[k + 1] - v[k])).clamp(0.0, 1.0);
    (k, f)
}

/// The correlation exp(-d^2 / L^2) between the nodes `v` (the identity for
/// L = 0): the model of the nodes' errors this module propagates and
/// `model::synthetic::correlated_noise` draws from.
pub fn node_correlation(v: &[f64], l: f64) -> DMatrix<f64> {
    DMatrix::from_fn(v.len(), v.len(), |a, b| {
        if l > 0.0 {
            (-((v[a] - v[b]) / l).powi(2)).exp()
        } else {
            f64::from(u8::from(a == b))
        }
    })
}

/// T^T B^T C B T along one direction: the covariance of the whitened
/// coefficients of unit-variance noise with correlation exp(-d^2 / L^2)
/// between the nodes `xs`.
fn noise_covariance(b: &UniformBasis, t: &DMatrix<f64>, xs: &[f64], l: f64) -> DMatrix<f64> {
    let u = basis_matrix(b, xs) * t;
    u.transpose() * node_correlation(xs, l) * u
}

/// Per-node errors checked against the grid, with their whitened
/// covariance along each direction: built once for both the choice of the
/// smoothing and the error budget.
pub(super) struct Correlated {
    kx: DMatrix<f64>,
    kz: DMatrix<f64>,
    median: f64,
    rms: f64,
    correlation_length: f64,
}

impl Correlated {
    /// Check `std` (rows along `xs`, columns along `zs`, NaN at missing
    /// nodes: finite and > 0 elsewhere) and `l` (finite, >= 0), and take
    /// the covariance in the whitened bases `(bx, tx)`, `(bz, tz)`.
    #[allow(clippy::too_many_arguments)] // two bases, their nodes, the errors
    pub(super) fn new(
        (bx, tx): (&UniformBasis, &DMatrix<f64>),
        (bz, tz): (&UniformBasis, &DMatrix<f64>),
        xs: &[f64],
        zs: &[f64],
        std: &DMatrix<f64>,
        l: f64,
    ) -> Result<Self> {
        super::grid_shape("per-node errors", std, xs, zs)?;
        if !(l.is_finite() && l >= 0.0) {
            return Err(Error::OutOfRange {
                quantity: Quantity::CorrelationLength,
                value: l,
                expected: "finite and >= 0",
            });
        }
        let (median, rms) = checked_rms(std)?;
        Ok(Correlated {
            kx: noise_covariance(bx, tx, xs, l),
            kz: noise_covariance(bz, tz, zs, l),
            median,
            rms,
            correlation_length: l,
        })
    }

    /// The variance of each whitened datum at the errors' rms level:
    /// rms^2 Kx_ii Kz_jj.
    pub(super) fn whitened_variance(&self) -> DMatrix<f64> {
        let r2 = self.rms * self.rms;
        DMatrix::from_fn(self.kx.nrows(), self.kz.nrows(), |i, j| {
            r2 * self.kx[(i, i)] * self.kz[(j, j)]
        })
    }
}

/// (median, rms) of the given errors (NaN entries skipped); an error
/// unless every other entry is finite and > 0.
fn checked_rms(std: &DMatrix<f64>) -> Result<(f64, f64)> {
    let mut given: Vec<f64> = std.iter().copied().filter(|v| !v.is_nan()).collect();
    if given.is_empty() || given.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(Error::Invalid(
            "per-node errors: every given error must be finite and > 0".into(),
        ));
    }
    given.sort_by(f64::total_cmp);
    let rms = (given.iter().map(|v| v * v).sum::<f64>() / given.len() as f64).sqrt();
    Ok((given[given.len() / 2], rms))
}

impl PSpline {
    /// Propagate the fit's error budget from per-node errors `std` (rows
    /// along `xs`, columns along `zs`, NaN at missing nodes) correlated
    /// over `correlation_length` (0: independent nodes), as the module
    /// describes. Grid fits only.
    pub fn use_node_errors(
        &mut self,
        xs: &[f64],
        zs: &[f64],
        std: &DMatrix<f64>,
        correlation_length: f64,
    ) -> Result<()> {
        let Whitening::Separable { tx, tz } = &self.whitening else {
            return Err(Error::Invalid(
                "per-node errors: only a fit on a grid takes them".into(),
            ));
        };
        let c = Correlated::new(
            (&self.bx, tx),
            (&self.bz, tz),
            xs,
            zs,
            std,
            correlation_length,
        )?;
        self.apply_node_errors(xs, zs, std, c);
        Ok(())
    }

    /// [`PSpline::use_node_errors`] with the errors checked and their
    /// covariance taken (`c`, from the same `std`).
    pub(super) fn apply_node_errors(
        &mut self,
        xs: &[f64],
        zs: &[f64],
        std: &DMatrix<f64>,
        c: Correlated,
    ) {
        // NaN (no residual degrees of freedom) leaves no floor.
        let floor = (self.noise / c.rms).powi(2).max(0.0);
        let (nx, nz) = (c.kx.nrows(), c.kz.nrows());
        let shrink = DMatrix::from_fn(nx, nz, |i, j| self.budget.p[i + nx * j]);
        let b = &mut self.budget;
        for j in 0..nz {
            for i in 0..nx {
                let k = i + nx * j;
                let f = (c.kx[(i, i)] * c.kz[(j, j)]).max(floor);
                b.s[k] *= f;
                b.p[k] *= f;
                b.v[k] *= f;
                b.v2[k] *= f;
            }
        }
        let median = c.median;
        // The budget changed: blocks built from the old one are stale.
        self.local = Default::default();
        self.given = Some(GivenNoise {
            xs: xs.to_vec(),
            zs: zs.to_vec(),
            std: std.map(|v| if v.is_nan() { median } else { v }),
            rms: c.rms,
            correlation_length: c.correlation_length,
            kx: c.kx,
            kz: c.kz,
            shrink,
            floor,
        });
    }

    /// With per-node errors, the exact noise standard deviation of the
    /// linear functionals `w` of the jet at (x, z) over correlated noise:
    /// sigma^2 tr(M^T Kx M Kz), M_ij = f_ij m_ij with m the functional's
    /// whitened vector, and never below the floor times its value for
    /// independent noise.
    pub(super) fn given_noise_std<const Q: usize>(
        &self,
        x: f64,
        z: f64,
        w: &[JetWeights; Q],
    ) -> Option<[f64; Q]> {
        let g = self.given.as_ref()?;
        let Whitening::Separable { tx, tz } = &self.whitening else {
            return None;
        };
        let ux = whitened_jet(&self.bx, tx, x);
        let uz = whitened_jet(&self.bz, tz, z);
        let sigma = g.at(x, z);
        Some(std::array::from_fn(|q| {
            let m = DMatrix::from_fn(g.kx.nrows(), g.kz.nrows(), |i, j| {
                let v: f64 = JET_ORDERS
                    .iter()
                    .zip(&w[q])
                    .filter(|&(_, &wk)| wk != 0.0)
                    .map(|(&(ox, oz), &wk)| wk * ux[ox][i] * uz[oz][j])
                    .sum();
                v * g.shrink[(i, j)]
            });
            let correlated = (&g.kx * &m * &g.kz).component_mul(&m).sum();
            let independent = m.norm_squared();
            sigma * correlated.max(g.floor * independent).max(0.0).sqrt()
        }))
    }

    /// The noise level the error budget at (x, z) scales with: the given
    /// per-node error there ([`PSpline::use_node_errors`]), else the
    /// estimated [`PSpline::noise`].
    pub fn noise_at(&self, x: f64, z: f64) -> f64 {
        match &self.given {
            Some(g) => g.at(x, z),
            None => self.noise,
        }
    }

    /// With per-node errors: their root mean square and correlation length.
    pub fn node_errors(&self) -> Option<[f64; 2]> {
        self.given.as_ref().map(|g| [g.rms, g.correlation_length])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::pspline::{fit_grid, PSplineOptions};

    /// A fit of sin(3x - z) on an n x n grid of the unit square, with noise
    /// of std `noise` correlated as exp(-d^2 / L^2) (white noise smoothed
    /// by a Gaussian of width L / 2).
    fn fit(n: usize, noise: f64, l: f64) -> (Vec<f64>, Vec<f64>, PSpline) {
        let xs: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
        let zs = xs.clone();
        let mut rng = crate::numerics::rng::SplitMix64(7);
        let white = DMatrix::from_fn(n + 40, n + 40, |_, _| rng.normal());
        // Kernel width in nodes (a floor keeps the noise-free case finite).
        let w = (0.5 * l / xs[1]).max(0.1);
        let k = |d: f64| (-0.5 * (d / w).powi(2)).exp();
        let norm: f64 = (-20..=20)
            .flat_map(|a| (-20..=20).map(move |b| (k(a as f64) * k(b as f64)).powi(2)))
            .sum::<f64>()
            .sqrt();
        let y = DMatrix::from_fn(n, n, |i, j| {
            let mut e = 0.0;
            for a in -20..=20_i32 {
                for b in -20..=20_i32 {
                    let (u, v) = ((i as i32 + 20 + a) as usize, (j as i32 + 20 + b) as usize);
                    e += k(a as f64) * k(b as f64) * white[(u, v)];
                }
            }
            (3.0 * xs[i] - zs[j]).sin() + noise * e / norm
        });
        let s = fit_grid(&xs, &zs, &y, &PSplineOptions::default()).unwrap();
        (xs, zs, s)
    }

    #[test]
    fn the_given_errors_are_bilinear_between_the_nodes() {
        // A bilinear sigma is reproduced exactly between the nodes (it
        // varies along both directions, so a wrong neighbour shows).
        let (xs, zs, mut s) = fit(9, 0.0, 0.0);
        let sigma = |x: f64, z: f64| 1.0 + x + 2.0 * z + 3.0 * x * z;
        let std = DMatrix::from_fn(9, 9, |i, j| sigma(xs[i], zs[j]));
        s.use_node_errors(&xs, &zs, &std, 0.0).unwrap();
        for (x, z) in [(0.3, 0.7), (0.06, 0.94), (0.51, 0.13), (0.0, 1.0)] {
            let got = s.noise_at(x, z);
            assert!((got - sigma(x, z)).abs() < 1e-12, "({x}, {z}): {got}");
        }
        // Constant beyond the nodes.
        assert!((s.noise_at(1.5, 0.5) - sigma(1.0, 0.5)).abs() < 1e-12);
    }

    #[test]
    fn independent_errors_scale_the_budget_by_the_given_level() {
        let (xs, zs, s) = fit(25, 0.0, 0.0);
        let mut g = s.clone();
        let std = DMatrix::from_element(25, 25, 0.01);
        g.use_node_errors(&xs, &zs, &std, 0.0).unwrap();
        let w = [[0.0, 1.0, 0.0, 0.0, 0.0, 0.0]];
        // The noise-free fit's own estimate is far below 0.01: no floor.
        let (a, b) = (s.noise_std(0.4, 0.6, &w)[0], g.noise_std(0.4, 0.6, &w)[0]);
        assert!((b / a - 0.01 / s.noise).abs() < 1e-6 * b / a, "{a} {b}");
        let [rms, l] = g.node_errors().unwrap();
        assert!((rms - 0.01).abs() < 1e-15 && l == 0.0, "{rms} {l}");
    }

    #[test]
    fn correlated_errors_propagate_through_the_full_covariance() {
        // The variance of the fitted value and slope at a point under
        // correlated noise, m^T F (Kx (x) Kz) F m, from covariances built
        // here node by node.
        let l = 0.08;
        let (xs, zs, s) = fit(31, 0.02, l);
        let mut g = s.clone();
        g.use_node_errors(&xs, &zs, &DMatrix::from_element(31, 31, 1.0), l)
            .unwrap();
        let Whitening::Separable { tx, tz } = &s.whitening else {
            unreachable!()
        };
        let full = |b: &UniformBasis, t: &DMatrix<f64>, v: &[f64]| {
            let u = basis_matrix(b, v) * t;
            let c = DMatrix::from_fn(v.len(), v.len(), |a, c| {
                (-((v[a] - v[c]) / l).powi(2)).exp()
            });
            u.transpose() * c * u
        };
        let (kx, kz) = (full(&s.bx, tx, &xs), full(&s.bz, tz, &zs));
        for (x, z) in [(0.5, 0.5), (0.3, 0.7), (0.2, 0.25)] {
            for w in [
                [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
            ] {
                let ux = whitened_jet(&s.bx, tx, x);
                let uz = whitened_jet(&s.bz, tz, z);
                let (nx, nz) = (kx.nrows(), kz.nrows());
                let order = if w[1] != 0.0 { 1 } else { 0 };
                let m = DMatrix::from_fn(nx, nz, |i, j| {
                    ux[order][i] * uz[0][j] * s.budget.p[i + nx * j]
                });
                let exact = (&kx * &m * &kz).component_mul(&m).sum().sqrt();
                let given = g.noise_std(x, z, &[w])[0];
                assert!(
                    (given / exact - 1.0).abs() < 1e-9,
                    "({x}, {z}) {w:?}: {given} against {exact}"
                );
            }
        }
    }
}
