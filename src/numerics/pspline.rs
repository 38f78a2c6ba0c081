//! Penalised tensor-product B-splines (P-splines; Eilers and Marx, Statist.
//! Sci. 11, 89 (1996)) for values sampled on a rectangular grid, with the two
//! smoothing parameters chosen by generalised cross-validation (GCV) or REML,
//! and the noise-propagated covariance of any linear functional of the fit
//! (value and derivatives at a point).
//!
//! The model is y(x_a, z_b) = sum_ij C_ij Bx_i(x_a) Bz_j(z_b) + noise, with
//! the penalty lambda_x |Dx C|^2_Gz + lambda_z |Dz C|^2_Gx: d-th order
//! differences of the coefficients along each direction, weighted in the
//! other direction by that direction's data Gram matrix G = B^T B. With this
//! weighting the penalised normal equations separate: in the basis that
//! whitens each direction (T^T G T = I, T^T D^T D T = diag(s)) the system is
//! diagonal, 1 + lambda_x sx_i + lambda_z sz_j, so the fit, its effective
//! degrees of freedom, its residual and its posterior covariance cost O(K) per
//! trial smoothing (K coefficients) after two small eigenproblems.

use crate::ad::DualF64;
use crate::error::{Error, Result};
use crate::numerics::bspline::{UniformBasis, MAX_DEGREE};
use nalgebra::DMatrix;
use num_dual::Dual2_64;

/// Most basis functions along one direction (keeps the per-point
/// covariance scratch on the stack).
pub const MAX_BASIS: usize = 128;

/// Settings of a P-spline fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PSplineOptions {
    /// Polynomial degree of the B-splines. Curvatures need second derivatives
    /// of omega and the Cartesian cross-check a third, so the default 5 keeps
    /// them continuous.
    pub degree: usize,
    /// Order of the coefficient differences penalised (default 3: the
    /// penalty leaves quadratics in each direction untouched).
    pub penalty_order: usize,
    /// Segments along (x, z); `None`: about one per two grid lines, at most 40.
    pub segments: Option<[usize; 2]>,
    /// (lambda_x, lambda_z); `None`: chosen by `criterion`.
    pub smoothing: Option<[f64; 2]>,
    /// How the smoothing is chosen from the data.
    pub criterion: Criterion,
}

/// The smoothing-parameter selection criterion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum Criterion {
    /// Restricted maximum likelihood of the mixed-model form of the
    /// P-spline (Reiss and Ogden, JRSS B 71, 505 (2009); Wood, JRSS B 73, 3
    /// (2011)).
    Reml,
    /// Generalised cross-validation, n rss / (n - edf)^2 (the default: on
    /// the synthetic zones of docs/data.md it gave the smaller curvature
    /// errors of the two).
    Gcv,
}

impl Default for PSplineOptions {
    fn default() -> Self {
        PSplineOptions {
            degree: 5,
            penalty_order: 3,
            segments: None,
            smoothing: None,
            criterion: Criterion::Gcv,
        }
    }
}

/// One direction of the tensor product: basis and whitening transform.
#[derive(Clone, Debug)]
struct Direction {
    basis: UniformBasis,
    /// T with T^T G T = I and T^T D^T D T = diag(s).
    t: DMatrix<f64>,
    /// Penalty eigenvalues s (>= 0).
    s: Vec<f64>,
}

/// A fitted P-spline surface y(x, z).
#[derive(Clone, Debug)]
pub struct GridSpline {
    x: Direction,
    z: Direction,
    /// Coefficients C, (number of x functions) x (number of z functions).
    coef: DMatrix<f64>,
    /// Shrinkage f_ij = 1 / (1 + lambda_x sx_i + lambda_z sz_j).
    shrink: DMatrix<f64>,
    /// Chosen (or given) smoothing parameters.
    pub lambda: [f64; 2],
    /// Effective degrees of freedom, trace of the hat matrix.
    pub edf: f64,
    /// Residual sum of squares.
    pub rss: f64,
    /// Noise standard deviation estimated from the residuals, sqrt(rss / (n - edf)).
    pub noise: f64,
    /// GCV score n rss / (n - edf)^2 at the chosen smoothing (whichever
    /// criterion chose it).
    pub gcv: f64,
    /// Number of data values.
    pub n: usize,
    /// Whether the chosen smoothing sits at the edge of the searched range
    /// (10^-12 ... 10^12) in either direction.
    pub smoothing_at_search_edge: bool,
}

fn basis_matrix(b: &UniformBasis, xs: &[f64]) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(xs.len(), b.len());
    let mut v = [0.0; MAX_DEGREE + 1];
    for (a, &x) in xs.iter().enumerate() {
        let s = b.eval(x, &mut v);
        for (k, w) in v[..=b.degree()].iter().enumerate() {
            m[(a, s + k)] = *w;
        }
    }
    m
}

/// D^T D for d-th order differences of k coefficients.
fn difference_penalty(k: usize, order: usize) -> DMatrix<f64> {
    let mut d = DMatrix::<f64>::identity(k, k);
    for _ in 0..order {
        let r = d.nrows();
        d = d.rows(1, r - 1) - d.rows(0, r - 1);
    }
    d.transpose() * d
}

fn direction(
    quantity: &'static str,
    coords: &[f64],
    segments: usize,
    opt: &PSplineOptions,
) -> Result<(Direction, DMatrix<f64>)> {
    let (lo, hi) = coords
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let basis = UniformBasis::new(lo, hi, segments, opt.degree);
    let b = basis_matrix(&basis, coords);
    let g = b.transpose() * &b;
    let Some(chol) = g.cholesky() else {
        return Err(Error::OutOfRange {
            quantity,
            value: segments as f64,
            expected: "too many spline segments for the grid lines in this direction (a basis function without data)",
        });
    };
    let l = chol.l();
    let p = difference_penalty(basis.len(), opt.penalty_order);
    // A = L^-1 P L^-T, symmetric.
    let mut lp = p;
    if !l.solve_lower_triangular_mut(&mut lp) {
        return Err(Error::Invalid(format!(
            "{quantity}: singular spline Gram matrix"
        )));
    }
    let mut a = lp.transpose();
    if !l.solve_lower_triangular_mut(&mut a) {
        return Err(Error::Invalid(format!(
            "{quantity}: singular spline Gram matrix"
        )));
    }
    let a = (&a + a.transpose()) * 0.5;
    let eig = a.symmetric_eigen();
    // T = L^-T U.
    let mut t = eig.eigenvectors;
    if !l.transpose().solve_upper_triangular_mut(&mut t) {
        return Err(Error::Invalid(format!(
            "{quantity}: singular spline Gram matrix"
        )));
    }
    let s = eig.eigenvalues.iter().map(|&v| v.max(0.0)).collect();
    Ok((Direction { basis, t, s }, b))
}

/// Everything GCV needs, in the whitened basis.
struct Whitened<'a> {
    /// y~ = Tx^T Bx^T Y Bz Tz.
    yt: &'a DMatrix<f64>,
    sx: &'a [f64],
    sz: &'a [f64],
    /// Residual sum of squares of the unpenalised least-squares fit.
    rss_ls: f64,
    n: usize,
}

impl Whitened<'_> {
    /// (edf, rss, gcv, reml) at (lambda_x, lambda_z); `reml` is minus twice
    /// the profiled restricted log-likelihood, up to a constant.
    fn score(&self, lx: f64, lz: f64) -> (f64, f64, f64, f64) {
        let (mut edf, mut extra, mut shrunk, mut logdet, mut fixed) = (0.0, 0.0, 0.0, 0.0, 0usize);
        let tiny = |s: &[f64]| 1e-10 * s.iter().copied().fold(0.0, f64::max);
        let (tx, tz) = (tiny(self.sx), tiny(self.sz));
        for (j, &sz) in self.sz.iter().enumerate() {
            for (i, &sx) in self.sx.iter().enumerate() {
                let q = lx * sx + lz * sz;
                let f = 1.0 / (1.0 + q);
                edf += f;
                let yt = self.yt[(i, j)];
                let y = yt * (1.0 - f);
                extra += y * y;
                if sx <= tx && sz <= tz {
                    // Unpenalised (fixed-effect) direction.
                    fixed += 1;
                } else {
                    // y~ ~ N(0, sigma^2 (1 + 1/q)) under the prior.
                    shrunk += yt * yt * (1.0 - f);
                    logdet += (1.0 + 1.0 / q).ln();
                }
            }
        }
        let rss = self.rss_ls + extra;
        let n = self.n as f64;
        let gcv = if n > edf {
            n * rss / ((n - edf) * (n - edf))
        } else {
            f64::INFINITY
        };
        let m = n - fixed as f64;
        let sigma2 = (self.rss_ls + shrunk) / m;
        let reml = if sigma2 > 0.0 {
            m * sigma2.ln() + logdet
        } else {
            f64::NEG_INFINITY
        };
        (edf, rss, gcv, reml)
    }
}

/// Log10 of the searched smoothing range.
const LOG_LAMBDA: [f64; 2] = [-12.0, 12.0];

/// Fit a P-spline surface to `y` (rows along `xs`, columns along `zs`).
/// Needs at least `degree + 2` distinct coordinates in each direction.
pub fn fit_grid(
    xs: &[f64],
    zs: &[f64],
    y: &DMatrix<f64>,
    opt: &PSplineOptions,
) -> Result<GridSpline> {
    if !(1..=MAX_DEGREE).contains(&opt.degree) {
        return Err(Error::OutOfRange {
            quantity: "spline degree",
            value: opt.degree as f64,
            expected: "must lie in 1..=7",
        });
    }
    if opt.penalty_order == 0 || opt.penalty_order > opt.degree + 1 {
        return Err(Error::OutOfRange {
            quantity: "penalty order",
            value: opt.penalty_order as f64,
            expected: "must lie in 1..=degree+1",
        });
    }
    for (quantity, n) in [
        ("grid lines along h", xs.len()),
        ("grid lines along z", zs.len()),
    ] {
        if n < opt.degree + 2 {
            return Err(Error::OutOfRange {
                quantity,
                value: n as f64,
                expected: "a spline fit needs at least degree + 2 (7 for the default quintic) distinct coordinates in each direction",
            });
        }
    }
    if y.nrows() != xs.len() || y.ncols() != zs.len() {
        return Err(Error::Invalid(format!(
            "values: {} x {} array for a {} x {} grid",
            y.nrows(),
            y.ncols(),
            xs.len(),
            zs.len()
        )));
    }
    let auto = |n: usize| ((n - 1) / 2).clamp(1, 40);
    let [mx, mz] = opt.segments.unwrap_or([auto(xs.len()), auto(zs.len())]);
    for (quantity, m) in [
        ("spline segments along h", mx),
        ("spline segments along z", mz),
    ] {
        if m == 0 || m + opt.degree > MAX_BASIS {
            return Err(Error::OutOfRange {
                quantity,
                value: m as f64,
                expected: "must lie in 1..=120",
            });
        }
    }
    let (dx, bx) = direction("spline segments along h", xs, mx, opt)?;
    let (dz, bz) = direction("spline segments along z", zs, mz, opt)?;
    let yt = dx.t.transpose() * bx.transpose() * y * &bz * &dz.t;
    let fitted_ls = &bx * (&dx.t * &yt * dz.t.transpose()) * bz.transpose();
    let rss_ls = (y - fitted_ls).norm_squared();
    let w = Whitened {
        yt: &yt,
        sx: &dx.s,
        sz: &dz.s,
        rss_ls,
        n: xs.len() * zs.len(),
    };
    let (lambda, at_edge) = match opt.smoothing {
        Some(l) => {
            for v in l {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(Error::OutOfRange {
                        quantity: "smoothing",
                        value: v,
                        expected: "must be a finite number >= 0",
                    });
                }
            }
            (l, false)
        }
        None => search(&w, opt.criterion),
    };
    let (edf, rss, gcv, _) = w.score(lambda[0], lambda[1]);
    let shrink = DMatrix::from_fn(dx.s.len(), dz.s.len(), |i, j| {
        1.0 / (1.0 + lambda[0] * dx.s[i] + lambda[1] * dz.s[j])
    });
    let coef = &dx.t * yt.component_mul(&shrink) * dz.t.transpose();
    let n = w.n;
    let dof = n as f64 - edf;
    Ok(GridSpline {
        x: dx,
        z: dz,
        coef,
        shrink,
        lambda,
        edf,
        rss,
        noise: if dof > 0.0 {
            (rss / dof).sqrt()
        } else {
            f64::NAN
        },
        gcv,
        n,
        smoothing_at_search_edge: at_edge,
    })
}

/// Minimise the criterion over log10 lambda in [-12, 12]^2: a coarse grid
/// (step 0.5), then a fine one (step 0.025) around its best cell.
fn search(w: &Whitened, criterion: Criterion) -> ([f64; 2], bool) {
    let mut best = (f64::INFINITY, [0.0, 0.0]);
    let scan = |centre: [f64; 2], half: f64, step: f64, best: &mut (f64, [f64; 2])| {
        let n = (2.0 * half / step).round() as i32;
        for a in 0..=n {
            for b in 0..=n {
                let l = [
                    (centre[0] - half + a as f64 * step).clamp(LOG_LAMBDA[0], LOG_LAMBDA[1]),
                    (centre[1] - half + b as f64 * step).clamp(LOG_LAMBDA[0], LOG_LAMBDA[1]),
                ];
                let (_, _, gcv, reml) = w.score(10f64.powf(l[0]), 10f64.powf(l[1]));
                let g = match criterion {
                    Criterion::Gcv => gcv,
                    Criterion::Reml => reml,
                };
                if g < best.0 {
                    *best = (g, l);
                }
            }
        }
    };
    scan([0.0, 0.0], 12.0, 0.5, &mut best);
    let coarse = best.1;
    scan(coarse, 0.5, 0.025, &mut best);
    let l = best.1;
    let edge = l
        .iter()
        .any(|&v| v <= LOG_LAMBDA[0] + 0.5 || v >= LOG_LAMBDA[1] - 0.5);
    ([10f64.powf(l[0]), 10f64.powf(l[1])], edge)
}

/// Weights of a linear functional of the local jet, in the order
/// (value, d_x, d_z, d_xx, d_xz, d_zz).
pub type JetWeights = [f64; 6];

/// (x-derivative order, z-derivative order) of each jet entry.
const JET_ORDERS: [(usize, usize); 6] = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)];

impl GridSpline {
    /// The surface at (x, z), with the derivatives `D` carries.
    #[inline]
    pub fn value<D: DualF64>(&self, x: D, z: D) -> D {
        let p = self.x.basis.degree();
        let mut bx = [D::zero(); MAX_DEGREE + 1];
        let mut bz = [D::zero(); MAX_DEGREE + 1];
        let sx = self.x.basis.eval(x, &mut bx);
        let sz = self.z.basis.eval(z, &mut bz);
        let mut acc = D::zero();
        for (b, wz) in bz[..=p].iter().enumerate() {
            let mut row = D::zero();
            for (a, wx) in bx[..=p].iter().enumerate() {
                row += *wx * self.coef[(sx + a, sz + b)];
            }
            acc += row * *wz;
        }
        acc
    }

    /// Standard deviations of `Q` linear functionals of the jet at (x, z),
    /// each given by its [`JetWeights`], propagated from the noise:
    /// sqrt(noise^2 sum_ij f_ij^2 m_ij^2) with m the functional in the
    /// whitened basis (the fit is linear in the data, d = f y~ with
    /// Cov(y~) = noise^2 I). This is the frequentist (sandwich) variance; it
    /// leaves out the smoothing bias. The Bayesian posterior variance
    /// (f instead of f^2), which adds the bias on average, was measured too:
    /// on the synthetic zones of tests/data.rs its 2-sigma bands covered the
    /// truth at 98-100 % of the zone's theta, kappa1, kappa3 values (too
    /// wide), these at 88-95 % (nominal 95 %).
    #[allow(clippy::needless_range_loop)] // i, j index the shrinkage and both whitened bases
    pub fn noise_std<const Q: usize>(&self, x: f64, z: f64, w: &[JetWeights; Q]) -> [f64; Q] {
        let p = self.x.basis.degree();
        let (kx, kz) = (self.x.s.len(), self.z.s.len());
        // Basis values and their first and second derivatives, whitened:
        // ux[m][i] = sum_a Tx[(sx + a, i)] d^m Bx_(sx+a)(x).
        let whiten = |d: &Direction, t: f64, out: &mut [[f64; MAX_BASIS]; 3]| {
            let mut b = [Dual2_64::from_re(0.0); MAX_DEGREE + 1];
            let s = d.basis.eval(Dual2_64::from_re(t).derivative(), &mut b);
            for (i, col) in d.t.column_iter().enumerate() {
                let (mut v0, mut v1, mut v2) = (0.0, 0.0, 0.0);
                for (a, bb) in b[..=p].iter().enumerate() {
                    let ti = col[s + a];
                    v0 += ti * bb.re;
                    v1 += ti * bb.v1;
                    v2 += ti * bb.v2;
                }
                out[0][i] = v0;
                out[1][i] = v1;
                out[2][i] = v2;
            }
        };
        let mut ux = [[0.0; MAX_BASIS]; 3];
        let mut uz = [[0.0; MAX_BASIS]; 3];
        whiten(&self.x, x, &mut ux);
        whiten(&self.z, z, &mut uz);
        let mut var = [0.0; Q];
        for j in 0..kz {
            for i in 0..kx {
                let f = self.shrink[(i, j)];
                for (q, wq) in w.iter().enumerate() {
                    let mut m = 0.0;
                    for (k, &(ox, oz)) in JET_ORDERS.iter().enumerate() {
                        if wq[k] != 0.0 {
                            m += wq[k] * ux[ox][i] * uz[oz][j];
                        }
                    }
                    var[q] += f * f * m * m;
                }
            }
        }
        var.map(|v| self.noise * v.sqrt())
    }

    /// Segments along (x, z).
    pub fn segments(&self) -> [usize; 2] {
        [self.x.basis.segments(), self.z.basis.segments()]
    }

    /// Spline degree.
    pub fn degree(&self) -> usize {
        self.x.basis.degree()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, m: usize) -> (Vec<f64>, Vec<f64>) {
        let xs = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
        let zs = (0..m).map(|j| 0.5 * j as f64 / (m - 1) as f64).collect();
        (xs, zs)
    }

    #[test]
    fn reproduces_a_smooth_surface_and_its_derivatives() {
        let (xs, zs) = grid(41, 31);
        let f = |x: f64, z: f64| (2.0 * x - z).sin() + x * z;
        let y = DMatrix::from_fn(41, 31, |i, j| f(xs[i], zs[j]));
        let s = fit_grid(&xs, &zs, &y, &PSplineOptions::default()).unwrap();
        let d = s.value(
            Dual2_64::from_re(0.37).derivative(),
            Dual2_64::from_re(0.21),
        );
        let u: f64 = 2.0 * 0.37 - 0.21;
        assert!((d.re - f(0.37, 0.21)).abs() < 1e-8, "{}", d.re);
        assert!((d.v1 - (2.0 * u.cos() + 0.21)).abs() < 1e-6, "{}", d.v1);
        assert!((d.v2 + 4.0 * u.sin()).abs() < 1e-4, "{}", d.v2);
        assert!(s.noise < 1e-6, "noise {}", s.noise);
    }

    #[test]
    fn estimates_the_noise_it_was_given() {
        let (xs, zs) = grid(61, 41);
        let mut rng = crate::numerics::rng::SplitMix64(7);
        let sigma = 0.01;
        let y = DMatrix::from_fn(61, 41, |i, j| {
            (3.0 * xs[i]).tanh() * zs[j] + sigma * rng.normal()
        });
        let s = fit_grid(&xs, &zs, &y, &PSplineOptions::default()).unwrap();
        assert!((s.noise / sigma - 1.0).abs() < 0.1, "noise {}", s.noise);
        assert!(s.edf > 6.0 && s.edf < 200.0, "edf {}", s.edf);
        // The posterior std of the value is a fraction of the noise.
        let [sd] = s.noise_std(0.5, 0.25, &[[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]]);
        assert!(sd > 0.0 && sd < sigma, "{sd}");
    }

    #[test]
    fn too_few_grid_lines_are_an_error() {
        let (xs, zs) = grid(6, 20);
        let y = DMatrix::zeros(6, 20);
        let e = fit_grid(&xs, &zs, &y, &PSplineOptions::default()).unwrap_err();
        assert!(e.to_string().contains("grid lines along h"), "{e}");
    }
}
