//! The noise-propagated covariance of linear functionals of a fitted
//! P-spline's local jet (value and derivatives at a point), in the basis
//! where the fit's coefficients are uncorrelated.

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
const JET_ORDERS: [(usize, usize); 6] = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)];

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
        let sums = match &self.whitening {
            Whitening::Separable { tx, tz } => {
                separable_sums(&self.bx, &self.bz, tx, tz, &self.budget, x, z, w)
            }
            Whitening::Full { tt } => full_sums(&self.bx, &self.bz, tt, &self.budget, x, z, w),
        };
        sums.map(|[s, p, c, v]| FunctionalError {
            noise: self.noise * s.sqrt(),
            posterior: self.noise * p.sqrt(),
            shift: c,
            shift_noise: self.noise * v.sqrt(),
        })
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
        let centre = self.functional_errors(x, z, w);
        let (([x0, x1], dx), ([z0, z1], dz)) = (self.bx.span(), self.bz.span());
        let mut sum = [0.0; Q];
        let mut n = 0.0;
        for a in [-1.0, 0.0, 1.0] {
            for b in [-1.0, 0.0, 1.0] {
                let (xs, zs) = (x + STENCIL * a * dx, z + STENCIL * b * dz);
                if !((x0..=x1).contains(&xs) && (z0..=z1).contains(&zs)) {
                    continue;
                }
                let e = if a == 0.0 && b == 0.0 {
                    centre
                } else {
                    self.functional_errors(xs, zs, w)
                };
                for (acc, e) in sum.iter_mut().zip(&e) {
                    *acc += e.shift * e.shift - e.shift_noise * e.shift_noise;
                }
                n += 1.0;
            }
        }
        std::array::from_fn(|q| BiasAware {
            noise: centre[q].noise,
            bias: (sum[q] / n).max(0.0).sqrt(),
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
        let e = self.functional_errors(x, z, w);
        std::array::from_fn(|q| match (kind[q], self.is_scattered()) {
            (Variance::Sandwich, false) => e[q].noise,
            _ => e[q].posterior,
        })
    }
}

/// Basis values and their first and second derivatives at `t`:
/// (index of the first non-zero function, [d^0, d^1, d^2][a]).
fn basis_jet(b: &UniformBasis, t: f64) -> (usize, [[f64; MAX_DEGREE + 1]; 3]) {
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
    let p = bx.degree();
    // Basis values and their first and second derivatives, whitened:
    // ux[m][i] = sum_a Tx[(sx + a, i)] d^m Bx_(sx+a)(x).
    let whiten = |b: &UniformBasis, t: &DMatrix<f64>, at: f64, out: &mut [[f64; MAX_BASIS]; 3]| {
        let (s, jet) = basis_jet(b, at);
        for (i, col) in t.column_iter().enumerate() {
            for m in 0..3 {
                out[m][i] = (0..=p).map(|a| col[s + a] * jet[m][a]).sum();
            }
        }
    };
    let mut ux = [[0.0; MAX_BASIS]; 3];
    let mut uz = [[0.0; MAX_BASIS]; 3];
    whiten(bx, tx, x, &mut ux);
    whiten(bz, tz, z, &mut uz);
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
    let mut m = [[0.0; MAX_SCATTERED_BASIS]; Q];
    for b in 0..=p {
        for a in 0..=p {
            let row = tt.column((sx + a) + kx * (sz + b));
            for (q, wq) in w.iter().enumerate() {
                let mut c = 0.0;
                for (k, &(ox, oz)) in JET_ORDERS.iter().enumerate() {
                    c += wq[k] * jx[ox][a] * jz[oz][b];
                }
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
