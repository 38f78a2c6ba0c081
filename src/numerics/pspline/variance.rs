//! The noise-propagated covariance of linear functionals of a fitted
//! P-spline's local jet (value and derivatives at a point), in the basis
//! where the fit's coefficients are uncorrelated.

use super::{PSpline, Whitening, MAX_BASIS, MAX_SCATTERED_BASIS};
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

/// (x-derivative order, z-derivative order) of each jet entry.
const JET_ORDERS: [(usize, usize); 6] = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)];

impl PSpline {
    /// Standard deviations of `Q` linear functionals of the jet at (x, z),
    /// each given by its [`JetWeights`], propagated from the noise:
    /// sqrt(noise^2 sum_k w_k m_k^2) with m the functional in the whitened
    /// basis, where the fit's coefficients are uncorrelated.
    ///
    /// Grid data: w = f_ij^2, the squared shrinkage, the frequentist
    /// (sandwich) variance, which leaves out the smoothing bias. The
    /// Bayesian posterior variance (f instead of f^2), which adds the bias on
    /// average, was measured too: on the synthetic zones of tests/data.rs its
    /// 2-sigma bands covered the truth at 98-100 % of the zone's theta,
    /// kappa1, kappa3 values (too wide), the sandwich's at 88-95 % (nominal
    /// 95 %).
    ///
    /// Scattered data: w_k = 1 / (gamma_k + lambda (1 - gamma_k)), the
    /// Bayesian posterior variance. Scattered fits are coarser (at most 20
    /// segments), so their smoothing bias is larger: over six noise seeds
    /// each, on a narrow tanh zone (20 x 20 segments) and a wide one
    /// (12 x 8), the sandwich's 2-sigma bands covered the truth at 89 % and
    /// 87 % of the zone's theta, kappa1, kappa3 values on average, the
    /// posterior's at 95.5 % and 96.4 %.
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
        let var = match &self.whitening {
            Whitening::Separable { tx, tz, shrink } => {
                separable_variance(&self.bx, &self.bz, tx, tz, shrink, x, z, w, kind)
            }
            Whitening::Full { tt, weight } => {
                full_variance(&self.bx, &self.bz, tt, weight, x, z, w)
            }
        };
        var.map(|v| self.noise * v.sqrt())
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

/// noise_std's sum for grid fits, before the noise factor.
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)] // i, j index the shrinkage and both whitened bases
fn separable_variance<const Q: usize>(
    bx: &UniformBasis,
    bz: &UniformBasis,
    tx: &DMatrix<f64>,
    tz: &DMatrix<f64>,
    shrink: &DMatrix<f64>,
    x: f64,
    z: f64,
    w: &[JetWeights; Q],
    kind: &[Variance; Q],
) -> [f64; Q] {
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
    let mut var = [0.0; Q];
    for j in 0..tz.ncols() {
        for i in 0..tx.ncols() {
            let f = shrink[(i, j)];
            let weight = |k: Variance| match k {
                Variance::Sandwich => f * f,
                Variance::Posterior => f,
            };
            for (q, wq) in w.iter().enumerate() {
                let mut m = 0.0;
                for (k, &(ox, oz)) in JET_ORDERS.iter().enumerate() {
                    if wq[k] != 0.0 {
                        m += wq[k] * ux[ox][i] * uz[oz][j];
                    }
                }
                var[q] += weight(kind[q]) * m * m;
            }
        }
    }
    var
}

/// noise_std's sum for scattered fits, before the noise factor.
#[allow(clippy::needless_range_loop)] // a, b index both directions' jets
fn full_variance<const Q: usize>(
    bx: &UniformBasis,
    bz: &UniformBasis,
    tt: &DMatrix<f64>,
    weight: &[f64],
    x: f64,
    z: f64,
    w: &[JetWeights; Q],
) -> [f64; Q] {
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
    let mut var = [0.0; Q];
    for (q, mq) in m.iter().enumerate() {
        var[q] = mq.iter().zip(weight).map(|(mk, wk)| wk * mk * mk).sum();
    }
    var
}
