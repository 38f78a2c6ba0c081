//! The noise-propagated covariance of linear functionals of a fitted
//! P-spline's local jet (value and derivatives at a point), in the basis
//! where the fit's coefficients are uncorrelated.

use super::local::{local_weights, LocalError, Want};
use super::{Budget, PSpline, Whitening, MAX_BASIS, MAX_SCATTERED_BASIS};
use crate::numerics::bspline::{UniformBasis, MAX_DEGREE};
use nalgebra::DMatrix;
use num_dual::Dual2_64;

/// Weights of a linear functional of the local jet, in the order
/// (value, d_x, d_z, d_xx, d_xz, d_zz).
pub type JetWeights = [f64; 6];

/// Which variance of a grid fit a standard deviation propagates
/// ([`PSpline::noise_std_as`]). Scattered fits always take the posterior.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variance {
    /// The frequentist delta method, noise^2 T diag(f^2) T^T: the spread of
    /// the fit over noise draws, without the smoothing bias.
    Sandwich,
    /// The Bayesian posterior, noise^2 T diag(f) T^T: adds the smoothing bias
    /// on average.
    Posterior,
}

/// How many times weaker the smoothing of the comparison fit is: the change
/// of an estimate between the chosen smoothing lambda and lambda /
/// BIAS_STEP estimates its smoothing bias ([`FunctionalError::bias`]).
pub const BIAS_STEP: f64 = 10.0;

/// The detection threshold of [`PSpline::bias_aware`]: the smoothing bias
/// is counted where the stencil's mean of shift^2 - shift_noise^2 exceeds
/// this times the mean shift_noise^2. Clipping that mean at 0 alone, the
/// noise in the estimate made the bars cautious where there is no bias
/// (2-sigma 98.7-99.1 % on the smooth calibration zones); at 0.5, 94-98 %
/// with no value beyond 5 standard deviations (docs/data.md).
pub const BIAS_DETECTION: f64 = 0.5;

/// The largest ratio of successive smoothing shifts [`SumBudget::total`]
/// takes: the bias it reports is at most 1 / (1 - this) times the first
/// shift.
pub const MAX_BIAS_RATIO: f64 = 0.75;

/// The spacing of [`PSpline::bias_aware`]'s 3 x 3 stencil, in spline
/// segments.
pub const STENCIL: f64 = 2.0;

/// The error budget of a linear functional of the fit's jet at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FunctionalError {
    /// The spread over noise draws (the sandwich: the delta method of the
    /// linear smoother), one standard deviation.
    pub noise: f64,
    /// The Bayesian posterior standard deviation, which adds the smoothing
    /// bias on average over the prior.
    pub posterior: f64,
    /// L(lambda) - L(lambda / [`BIAS_STEP`]): how far the estimate moves
    /// when the smoothing is made that much weaker. Its expectation is the
    /// part of the smoothing bias that the weaker smoothing removes.
    pub shift: f64,
    /// The standard deviation of `shift` from the noise alone.
    pub shift_noise: f64,
}

impl FunctionalError {
    /// The smoothing bias that the shift shows beyond its own noise:
    /// sqrt(max(0, shift^2 - shift_noise^2)), an estimate of |bias| that is
    /// 0 on average where there is none.
    pub fn bias(&self) -> f64 {
        (self.shift * self.shift - self.shift_noise * self.shift_noise)
            .max(0.0)
            .sqrt()
    }

    /// The standard error with the smoothing bias: sqrt(noise^2 + bias^2).
    pub fn total(&self) -> f64 {
        self.noise.hypot(self.bias())
    }
}

/// A functional's standard error with its smoothing bias
/// ([`PSpline::bias_aware`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BiasAware {
    /// The spread over noise draws (sandwich), one standard deviation.
    pub noise: f64,
    /// The estimated smoothing bias (its magnitude).
    pub bias: f64,
}

impl BiasAware {
    /// sqrt(noise^2 + bias^2).
    pub fn total(&self) -> f64 {
        self.noise.hypot(self.bias)
    }
}

/// The four sums of the budget over a functional's whitened vector, before
/// the noise factor: [sandwich, posterior, shift, shift variance].
type Sums = [f64; 4];

impl Budget {
    /// Add whitened coefficient k with the functional's component m.
    #[inline]
    fn add(&self, k: usize, m: f64, acc: &mut Sums) {
        let m2 = m * m;
        acc[0] += self.s[k] * m2;
        acc[1] += self.p[k] * m2;
        acc[2] += self.c[k] * m;
        acc[3] += self.v[k] * m2;
    }
}

/// (x-derivative order, z-derivative order) of each jet entry.
pub(super) const JET_ORDERS: [(usize, usize); 6] = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)];

impl PSpline {
    /// The error budgets of `Q` linear functionals of the jet at (x, z),
    /// each given by its [`JetWeights`]: the noise (sandwich), posterior and
    /// smoothing-shift parts of [`FunctionalError`].
    pub fn functional_errors<const Q: usize>(
        &self,
        x: f64,
        z: f64,
        w: &[JetWeights; Q],
    ) -> [FunctionalError; Q] {
        let given = self.given_noise_std(x, z, w);
        self.budget_errors(x, z, w, given)
    }

    /// [`PSpline::functional_errors`] with the noise part from `given` when
    /// it is there (per-node errors), else from the budget's sums.
    fn budget_errors<const Q: usize>(
        &self,
        x: f64,
        z: f64,
        w: &[JetWeights; Q],
        given: Option<[f64; Q]>,
    ) -> [FunctionalError; Q] {
        let sums = match &self.whitening {
            Whitening::Separable { tx, tz } => {
                separable_sums(&self.bx, &self.bz, tx, tz, &self.budget, x, z, w)
            }
            Whitening::Full { tt } => full_sums(&self.bx, &self.bz, tt, &self.budget, x, z, w),
        };
        let sigma = self.noise_at(x, z);
        let mut errors = sums.map(|[s, p, c, v]| FunctionalError {
            noise: sigma * s.sqrt(),
            posterior: sigma * p.sqrt(),
            shift: c,
            shift_noise: sigma * v.sqrt(),
        });
        if let Some(noise) = given {
            for (e, n) in errors.iter_mut().zip(noise) {
                e.noise = n;
            }
        }
        errors
    }

    /// The standard errors of `Q` linear functionals of the jet at (x, z)
    /// with their smoothing bias: the noise part is the sandwich, and
    /// bias^2 is the mean of shift^2 - shift_noise^2 ([`FunctionalError`])
    /// of the same functionals over the 3 x 3 stencil of points one spline
    /// segment apart around (x, z) (those inside the fitted rectangle),
    /// clipped at 0. The bias varies smoothly, so the mean estimates it with
    /// less noise than the point's own shift; subtracting the shift's noise
    /// variance leaves it 0 on average where there is no bias.
    ///
    /// Calibrated on synthetic zones with known truth in
    /// `studies::calibration` (docs/data.md, "Calibration").
    pub fn bias_aware<const Q: usize>(
        &self,
        x: f64,
        z: f64,
        w: &[JetWeights; Q],
    ) -> [BiasAware; Q] {
        if let Some(local) = self.local_errors(
            x,
            z,
            w,
            Want {
                sandwich: true,
                posterior: false,
                bias: true,
            },
        ) {
            return local.map(|l| detect_bias(&l));
        }
        self.bias_aware_by_sums(x, z, w)
    }

    /// [`PSpline::bias_aware`] with each functional's Bayesian posterior
    /// standard deviation too, in one pass over the per-cell blocks.
    pub fn bias_aware_with_posterior<const Q: usize>(
        &self,
        x: f64,
        z: f64,
        w: &[JetWeights; Q],
    ) -> [(BiasAware, f64); Q] {
        let want = Want {
            sandwich: true,
            posterior: true,
            bias: true,
        };
        if let Some(local) = self.local_errors(x, z, w, want) {
            return local.map(|l| (detect_bias(&l), l.posterior));
        }
        let b = self.bias_aware_by_sums(x, z, w);
        let e = self.functional_errors(x, z, w);
        std::array::from_fn(|q| (b[q], e[q].posterior))
    }

    /// [`PSpline::bias_aware`] from the whitened sums at the stencil's
    /// nine points (the path the per-cell blocks are checked against).
    pub(super) fn bias_aware_by_sums<const Q: usize>(
        &self,
        x: f64,
        z: f64,
        w: &[JetWeights; Q],
    ) -> [BiasAware; Q] {
        let centre = self.functional_errors(x, z, w);
        let (([x0, x1], dx), ([z0, z1], dz)) = (self.bx.span(), self.bz.span());
        let (mut sum, mut noise2) = ([0.0; Q], [0.0; Q]);
        let mut n = 0.0;
        for a in [-1.0, 0.0, 1.0] {
            for b in [-1.0, 0.0, 1.0] {
                let (xs, zs) = (x + STENCIL * a * dx, z + STENCIL * b * dz);
                if !((x0..=x1).contains(&xs) && (z0..=z1).contains(&zs)) {
                    continue;
                }
                // The neighbours give only the shift and its noise (from
                // the budget's sums, also with per-node errors).
                let e = if a == 0.0 && b == 0.0 {
                    centre
                } else {
                    self.budget_errors(xs, zs, w, None)
                };
                for ((acc, v), e) in sum.iter_mut().zip(noise2.iter_mut()).zip(&e) {
                    *acc += e.shift * e.shift - e.shift_noise * e.shift_noise;
                    *v += e.shift_noise * e.shift_noise;
                }
                n += 1.0;
            }
        }
        // A bias is counted where the stencil shows it: its squared estimate
        // above BIAS_DETECTION times the shifts' own noise variance.
        std::array::from_fn(|q| {
            let b2 = sum[q] / n;
            BiasAware {
                noise: centre[q].noise,
                bias: if b2 > BIAS_DETECTION * noise2[q] / n {
                    b2.sqrt()
                } else {
                    0.0
                },
            }
        })
    }

    /// Standard deviations of `Q` linear functionals of the jet at (x, z),
    /// each given by its [`JetWeights`], propagated from the noise: grid
    /// data the sandwich (the spread over noise draws, without the
    /// smoothing bias), scattered data the Bayesian posterior (coarser fits,
    /// whose smoothing bias is larger: over six noise seeds each, on a
    /// narrow tanh zone (20 x 20 segments) and a wide one (12 x 8), the
    /// sandwich's 2-sigma bands covered the truth at 89 % and 87 % of the
    /// zone's theta, kappa1, kappa3 values on average, the posterior's at
    /// 95.5 % and 96.4 %).
    pub fn noise_std<const Q: usize>(&self, x: f64, z: f64, w: &[JetWeights; Q]) -> [f64; Q] {
        self.noise_std_as(x, z, w, &[Variance::Sandwich; Q])
    }

    /// [`PSpline::noise_std`] with the variance of a grid fit chosen per
    /// functional (`kind[q]` for `w[q]`). The posterior suits a functional
    /// whose smoothing bias is not small against its spread, such as
    /// |grad omega| (see `kernel::uncertainty::frame_std`). Scattered fits
    /// ignore `kind`: they always take the posterior.
    pub fn noise_std_as<const Q: usize>(
        &self,
        x: f64,
        z: f64,
        w: &[JetWeights; Q],
        kind: &[Variance; Q],
    ) -> [f64; Q] {
        let grid_sandwich = !self.is_scattered() && kind.contains(&Variance::Sandwich);
        let want = Want {
            sandwich: grid_sandwich,
            posterior: !grid_sandwich || kind.contains(&Variance::Posterior),
            bias: false,
        };
        if let Some(l) = self.local_errors(x, z, w, want) {
            return std::array::from_fn(|q| match (kind[q], self.is_scattered()) {
                (Variance::Sandwich, false) => l[q].noise,
                _ => l[q].posterior,
            });
        }
        let e = self.functional_errors(x, z, w);
        std::array::from_fn(|q| match (kind[q], self.is_scattered()) {
            (Variance::Sandwich, false) => e[q].noise,
            _ => e[q].posterior,
        })
    }
}

/// The bias-aware error of one functional from its stencil's sums, as
/// [`PSpline::bias_aware`] counts it.
fn detect_bias(l: &LocalError) -> BiasAware {
    let b2 = l.bias2_sum / l.count;
    BiasAware {
        noise: l.noise,
        bias: if b2 > BIAS_DETECTION * l.noise2_sum / l.count {
            b2.sqrt()
        } else {
            0.0
        },
    }
}

/// The error budget of k functionals of the fit that are sums over points
/// ([`PSpline::sum_budget`]): the same parts as [`FunctionalError`], as
/// k x k covariances.
#[derive(Clone, Debug, PartialEq)]
pub struct SumBudget {
    /// The covariance over noise draws (sandwich).
    pub noise: DMatrix<f64>,
    /// The Bayesian posterior covariance.
    pub posterior: DMatrix<f64>,
    /// The shift of each functional to a [`BIAS_STEP`] times weaker
    /// smoothing.
    pub shift: Vec<f64>,
    /// The shifts' covariance over noise draws.
    pub shift_noise: DMatrix<f64>,
    /// The next step's shift (from lambda / BIAS_STEP to lambda /
    /// BIAS_STEP^2) of each functional.
    pub next_shift: Vec<f64>,
    /// Its variance over noise draws.
    pub next_shift_noise: Vec<f64>,
}

impl SumBudget {
    /// The covariance with the smoothing bias: noise + (b b^T - shift_noise
    /// g g^T), b the shift scaled by g = 1 / (1 - rho) for the bias the
    /// first step leaves, the bias part clipped to be positive
    /// semi-definite. rho, the next step's shift over the first's (noise
    /// corrected, at most [`MAX_BIAS_RATIO`]), is how slowly the bias goes
    /// away: a sum over many points averages the noise but not the bias,
    /// so the bias must be estimated whole, not bounded by one step.
    pub fn total(&self) -> DMatrix<f64> {
        if self.shift.is_empty() {
            return self.noise.clone();
        }
        let g: Vec<f64> = (0..self.shift.len())
            .map(|j| {
                let first = self.shift[j].powi(2) - self.shift_noise[(j, j)];
                let next = self.next_shift[j].powi(2) - self.next_shift_noise[j];
                let rho = if first > 0.0 && next > 0.0 {
                    (next / first).sqrt().min(MAX_BIAS_RATIO)
                } else {
                    0.0
                };
                1.0 / (1.0 - rho)
            })
            .collect();
        let k = g.len();
        let s = nalgebra::DVector::from_fn(k, |j, _| self.shift[j] * g[j]);
        let bias = &s * s.transpose()
            - DMatrix::from_fn(k, k, |a, b| self.shift_noise[(a, b)] * g[a] * g[b]);
        let eig = nalgebra::SymmetricEigen::new((&bias + bias.transpose()) * 0.5);
        let clipped = eig.eigenvalues.map(|v| v.max(0.0));
        let b = &eig.eigenvectors * DMatrix::from_diagonal(&clipped) * eig.eigenvectors.transpose();
        &self.noise + b
    }
}

impl PSpline {
    /// The error budget of `k` functionals each of which is a sum over
    /// `items` of jet functionals: item (point, w) adds w[j] at the point to
    /// functional j (`w.len() == k`).
    pub fn sum_budget(&self, items: &[([f64; 2], Vec<JetWeights>)], k: usize) -> SumBudget {
        let n = self.budget.s.len();
        let m = self.sum_budget_vectors(items, k);
        // With per-node errors, their mean square over the summed points.
        let n2 = match items.len() {
            0 => self.noise * self.noise,
            len => {
                items
                    .iter()
                    .map(|([x, z], _)| self.noise_at(*x, *z).powi(2))
                    .sum::<f64>()
                    / len as f64
            }
        };
        let quad = |weights: &[f64]| {
            DMatrix::from_fn(k, k, |a, b| {
                n2 * (0..n).map(|c| weights[c] * m[a][c] * m[b][c]).sum::<f64>()
            })
        };
        SumBudget {
            noise: quad(&self.budget.s),
            posterior: quad(&self.budget.p),
            shift: m
                .iter()
                .map(|mj| mj.iter().zip(&self.budget.c).map(|(a, b)| a * b).sum())
                .collect(),
            shift_noise: quad(&self.budget.v),
            next_shift: m
                .iter()
                .map(|mj| mj.iter().zip(&self.budget.c2).map(|(a, b)| a * b).sum())
                .collect(),
            next_shift_noise: m
                .iter()
                .map(|mj| {
                    n2 * mj
                        .iter()
                        .zip(&self.budget.v2)
                        .map(|(a, v)| a * a * v)
                        .sum::<f64>()
                })
                .collect(),
        }
    }

    /// The whitened vectors of `k` sums of jet functionals over `items`.
    #[allow(clippy::needless_range_loop)] // a, b index both directions' jets
    fn sum_budget_vectors(&self, items: &[([f64; 2], Vec<JetWeights>)], k: usize) -> Vec<Vec<f64>> {
        let n = self.budget.s.len();
        let mut m = vec![vec![0.0; n]; k];
        for ([x, z], w) in items {
            match &self.whitening {
                Whitening::Separable { tx, tz } => {
                    let ux = whitened_jet(&self.bx, tx, *x);
                    let uz = whitened_jet(&self.bz, tz, *z);
                    let kx = tx.ncols();
                    for (mj, wj) in m.iter_mut().zip(w) {
                        for (e, &(ox, oz)) in JET_ORDERS.iter().enumerate() {
                            if wj[e] == 0.0 {
                                continue;
                            }
                            for l in 0..tz.ncols() {
                                let c = wj[e] * uz[oz][l];
                                for i in 0..kx {
                                    mj[i + kx * l] += c * ux[ox][i];
                                }
                            }
                        }
                    }
                }
                Whitening::Full { tt } => {
                    let p = self.bx.degree();
                    let kx = self.bx.len();
                    let (sx, jx) = basis_jet(&self.bx, *x);
                    let (sz, jz) = basis_jet(&self.bz, *z);
                    for b in 0..=p {
                        for a in 0..=p {
                            let row = tt.column((sx + a) + kx * (sz + b));
                            for (mj, wj) in m.iter_mut().zip(w) {
                                let c: f64 = JET_ORDERS
                                    .iter()
                                    .enumerate()
                                    .map(|(e, &(ox, oz))| wj[e] * jx[ox][a] * jz[oz][b])
                                    .sum();
                                if c != 0.0 {
                                    mj.iter_mut().zip(row.iter()).for_each(|(v, t)| *v += c * t);
                                }
                            }
                        }
                    }
                }
            }
        }
        m
    }
}

impl PSpline {
    /// The correlation matrix over noise draws (the sandwich) of single
    /// jet functionals, each at its own point.
    pub fn noise_correlation(&self, items: &[([f64; 2], JetWeights)]) -> DMatrix<f64> {
        let n = self.budget.s.len();
        let vectors: Vec<Vec<f64>> = items
            .iter()
            .map(|(p, w)| {
                let b = self.sum_budget_vectors(&[(*p, vec![*w])], 1);
                b.into_iter().next().unwrap_or_else(|| vec![0.0; n])
            })
            .collect();
        let m = items.len();
        let mut c = DMatrix::from_fn(m, m, |a, b| {
            if b < a {
                return 0.0;
            }
            (0..n)
                .map(|k| self.budget.s[k] * vectors[a][k] * vectors[b][k])
                .sum::<f64>()
        });
        for a in 0..m {
            for b in 0..a {
                c[(a, b)] = c[(b, a)];
            }
        }
        let d: Vec<f64> = (0..m)
            .map(|a| c[(a, a)].max(f64::MIN_POSITIVE).sqrt())
            .collect();
        DMatrix::from_fn(m, m, |a, b| c[(a, b)] / (d[a] * d[b]))
    }
}

/// The whitened basis jet along one direction at `at`: out[m][i] =
/// sum_a T[(s + a, i)] d^m B_(s+a)(at).
pub(super) fn whitened_jet(b: &UniformBasis, t: &DMatrix<f64>, at: f64) -> [[f64; MAX_BASIS]; 3] {
    let p = b.degree();
    let (s, jet) = basis_jet(b, at);
    let mut out = [[0.0; MAX_BASIS]; 3];
    for (i, col) in t.column_iter().enumerate() {
        for (m, o) in out.iter_mut().enumerate() {
            o[i] = (0..=p).map(|a| col[s + a] * jet[m][a]).sum();
        }
    }
    out
}

/// Basis values and their first and second derivatives at `t`:
/// (index of the first non-zero function, [d^0, d^1, d^2][a]).
pub(super) fn basis_jet(b: &UniformBasis, t: f64) -> (usize, [[f64; MAX_DEGREE + 1]; 3]) {
    let mut v = [Dual2_64::from_re(0.0); MAX_DEGREE + 1];
    let s = b.eval(Dual2_64::from_re(t).derivative(), &mut v);
    let mut out = [[0.0; MAX_DEGREE + 1]; 3];
    for (a, d) in v[..=b.degree()].iter().enumerate() {
        out[0][a] = d.re;
        out[1][a] = d.v1;
        out[2][a] = d.v2;
    }
    (s, out)
}

/// The budget's sums for grid fits.
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)] // i, j index both whitened bases
fn separable_sums<const Q: usize>(
    bx: &UniformBasis,
    bz: &UniformBasis,
    tx: &DMatrix<f64>,
    tz: &DMatrix<f64>,
    budget: &Budget,
    x: f64,
    z: f64,
    w: &[JetWeights; Q],
) -> [Sums; Q] {
    let ux = whitened_jet(bx, tx, x);
    let uz = whitened_jet(bz, tz, z);
    let kx = tx.ncols();
    let mut sums = [[0.0; 4]; Q];
    for j in 0..tz.ncols() {
        for i in 0..kx {
            for (q, wq) in w.iter().enumerate() {
                let mut m = 0.0;
                for (k, &(ox, oz)) in JET_ORDERS.iter().enumerate() {
                    if wq[k] != 0.0 {
                        m += wq[k] * ux[ox][i] * uz[oz][j];
                    }
                }
                budget.add(i + kx * j, m, &mut sums[q]);
            }
        }
    }
    sums
}

/// The budget's sums for scattered fits.
#[allow(clippy::needless_range_loop)] // a, b index both directions' jets
fn full_sums<const Q: usize>(
    bx: &UniformBasis,
    bz: &UniformBasis,
    tt: &DMatrix<f64>,
    budget: &Budget,
    x: f64,
    z: f64,
    w: &[JetWeights; Q],
) -> [Sums; Q] {
    let p = bx.degree();
    let kx = bx.len();
    let (sx, jx) = basis_jet(bx, x);
    let (sz, jz) = basis_jet(bz, z);
    let local = local_weights(p, &jx, &jz, w);
    let mut m = [[0.0; MAX_SCATTERED_BASIS]; Q];
    for b in 0..=p {
        for a in 0..=p {
            let row = tt.column((sx + a) + kx * (sz + b));
            for (q, lq) in local.iter().enumerate() {
                let c = lq[a + (p + 1) * b];
                if c != 0.0 {
                    for (mk, t) in m[q].iter_mut().zip(row.iter()) {
                        *mk += c * t;
                    }
                }
            }
        }
    }
    let mut sums = [[0.0; 4]; Q];
    for (q, mq) in m.iter().enumerate() {
        for (k, mk) in mq[..tt.nrows()].iter().enumerate() {
            budget.add(k, *mk, &mut sums[q]);
        }
    }
    sums
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::pspline::{fit_grid, PSplineOptions};

    fn fits() -> Vec<PSpline> {
        let mut rng = crate::numerics::rng::SplitMix64(5);
        let f = |x: f64, z: f64| (3.0 * (x - 0.5)).tanh() * (1.0 + z);
        let (xs, zs): (Vec<f64>, Vec<f64>) = (
            (0..31).map(|i| i as f64 / 30.0).collect(),
            (0..21).map(|j| 0.5 * j as f64 / 20.0).collect(),
        );
        let y = DMatrix::from_fn(31, 21, |i, j| f(xs[i], zs[j]) + 0.01 * rng.normal());
        let grid = fit_grid(&xs, &zs, &y, &PSplineOptions::default()).unwrap();
        vec![
            grid,
            super::super::fixtures::scattered(&mut rng, 800, f, [6, 5]),
        ]
    }

    /// The budget of a sum over points is that of each point's functional
    /// for one point, and the covariance of two sums is what the variance of
    /// their sum says (var(a + b) = var(a) + var(b) + 2 cov(a, b)).
    #[test]
    fn a_sum_budget_adds_the_points_functionals() {
        let w1 = [0.0, 1.0, 0.5, 0.0, 0.0, 0.0];
        let w2 = [0.3, 0.0, 0.0, 1.0, -0.5, 0.2];
        let sum =
            |a: JetWeights, b: JetWeights| -> JetWeights { std::array::from_fn(|e| a[e] + b[e]) };
        for s in fits() {
            let (p, q) = ([0.4, 0.2], [0.6, 0.3]);
            let single = s.sum_budget(&[(p, vec![w1])], 1);
            let [e] = s.functional_errors(p[0], p[1], &[w1]);
            assert!((single.noise[(0, 0)].sqrt() - e.noise).abs() < 1e-12 * e.noise);
            assert!((single.posterior[(0, 0)].sqrt() - e.posterior).abs() < 1e-12 * e.posterior);
            assert!((single.shift[0] - e.shift).abs() < 1e-12 * e.shift.abs().max(1e-300));
            assert!(
                (single.shift_noise[(0, 0)].sqrt() - e.shift_noise).abs() < 1e-12 * e.shift_noise
            );
            // Two functionals, each a sum over two points.
            let two = s.sum_budget(&[(p, vec![w1, w2]), (q, vec![w2, w1])], 2);
            let both = s.sum_budget(&[(p, vec![sum(w1, w2)]), (q, vec![sum(w2, w1)])], 1);
            let cov = 0.5 * (both.noise[(0, 0)] - two.noise[(0, 0)] - two.noise[(1, 1)]);
            assert!(
                (cov - two.noise[(0, 1)]).abs() < 1e-9 * both.noise[(0, 0)],
                "{cov} {}",
                two.noise[(0, 1)]
            );
            assert!((both.shift[0] - two.shift[0] - two.shift[1]).abs() < 1e-12);
        }
    }
}
