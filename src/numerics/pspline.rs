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

/// Most coefficients of a scattered-data fit (keeps its per-point
/// covariance scratch on the stack and its eigenproblems below a second).
pub const MAX_SCATTERED_BASIS: usize = 625;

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

/// The basis in which the fit's covariance is diagonal.
#[derive(Clone, Debug)]
enum Whitening {
    /// Grid data: T = Tx (x) Tz, one transform per direction; the
    /// coefficients' covariance is noise^2 Tx diag(f_ij^2) Tz^T.
    Separable {
        /// Tx.
        tx: DMatrix<f64>,
        /// Tz.
        tz: DMatrix<f64>,
        /// Shrinkage f_ij = 1 / (1 + lambda_x sx_i + lambda_z sz_j).
        shrink: DMatrix<f64>,
    },
    /// Scattered data: one transform of all K coefficients (flattened
    /// column-major, index i + kx j), stored transposed so that the row of a
    /// coefficient is a contiguous column; the posterior covariance of the
    /// coefficients is noise^2 T diag(w) T^T.
    Full {
        /// T^T, K x K.
        tt: DMatrix<f64>,
        /// Variance weights w_k = 1 / (gamma_k + lambda (1 - gamma_k)).
        weight: Vec<f64>,
    },
}

/// A fitted P-spline surface y(x, z), from grid ([`fit_grid`]) or scattered
/// ([`fit_scattered`]) samples.
#[derive(Clone, Debug)]
pub struct PSpline {
    bx: UniformBasis,
    bz: UniformBasis,
    /// Coefficients C, (number of x functions) x (number of z functions).
    coef: DMatrix<f64>,
    whitening: Whitening,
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

fn validate_options(opt: &PSplineOptions) -> Result<()> {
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
    if let Some(l) = opt.smoothing {
        for v in l {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::OutOfRange {
                    quantity: "smoothing",
                    value: v,
                    expected: "must be a finite number >= 0",
                });
            }
        }
    }
    Ok(())
}

/// Log10 of the searched smoothing range.
const LOG_LAMBDA: [f64; 2] = [-12.0, 12.0];

/// Fit a P-spline surface to `y` (rows along `xs`, columns along `zs`).
/// Needs at least `degree + 2` distinct coordinates in each direction.
pub fn fit_grid(xs: &[f64], zs: &[f64], y: &DMatrix<f64>, opt: &PSplineOptions) -> Result<PSpline> {
    validate_options(opt)?;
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
    let missing = crate::numerics::missing::Missing::of(y)?;
    let mut y = y.clone();
    if let Some(m) = &missing {
        m.fill_mean(&mut y);
    }
    // With missing nodes: choose the smoothing on the data with the missing
    // nodes filled by the current fit (the separable search needs a full
    // grid), solve the weighted problem exactly at that smoothing, and
    // repeat; three rounds settle it for the few-percent gaps this is for.
    let rounds = if missing.is_some() && opt.smoothing.is_none() {
        3
    } else {
        1
    };
    let mut state = None;
    for _ in 0..rounds {
        let yt = dx.t.transpose() * bx.transpose() * &y * &bz * &dz.t;
        let fitted_ls = &bx * (&dx.t * &yt * dz.t.transpose()) * bz.transpose();
        let rss_ls = (&y - fitted_ls).norm_squared();
        let w = Whitened {
            yt: &yt,
            sx: &dx.s,
            sz: &dz.s,
            rss_ls,
            n: xs.len() * zs.len(),
        };
        let (lambda, at_edge) = match opt.smoothing {
            Some(l) => (l, false),
            None => search(&w, opt.criterion),
        };
        let (edf, rss, gcv, _) = w.score(lambda[0], lambda[1]);
        let shrink = DMatrix::from_fn(dx.s.len(), dz.s.len(), |i, j| {
            1.0 / (1.0 + lambda[0] * dx.s[i] + lambda[1] * dz.s[j])
        });
        let mut coef = &dx.t * yt.component_mul(&shrink) * dz.t.transpose();
        if let Some(m) = &missing {
            let pen = crate::numerics::missing::Penalised {
                bx: &bx,
                bz: &bz,
                tx: &dx.t,
                tz: &dz.t,
                shrink: &shrink,
                lambda,
                px: difference_penalty(dx.t.nrows(), opt.penalty_order),
                pz: difference_penalty(dz.t.nrows(), opt.penalty_order),
            };
            coef = pen.solve(m, &y, coef);
            m.fill_from(&mut y, &(&bx * &coef * bz.transpose()));
        }
        state = Some((lambda, at_edge, edf, rss, gcv, shrink, coef));
    }
    let Some((lambda, at_edge, edf, rss, gcv, shrink, coef)) = state else {
        return Err(Error::Invalid("values: no fit was made".into()));
    };
    // The residual and the counts over the observed nodes only.
    let (n, rss) = match &missing {
        Some(m) => (m.observed, m.rss(&y, &(&bx * &coef * bz.transpose()))),
        None => (xs.len() * zs.len(), rss),
    };
    let dof = n as f64 - edf;
    Ok(PSpline {
        bx: dx.basis,
        bz: dz.basis,
        coef,
        whitening: Whitening::Separable {
            tx: dx.t,
            tz: dz.t,
            shrink,
        },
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

/// log10 (lambda_z / lambda_x) tried for scattered data before the best is
/// refined a factor 10 either way.
const LOG_RATIOS: [f64; 7] = [-6.0, -4.0, -2.0, 0.0, 2.0, 4.0, 6.0];

/// Most spline segments per direction chosen automatically for scattered
/// data: (20 + 5)^2 = 625 quintic coefficients.
const MAX_SCATTERED_SEGMENTS: usize = 20;

/// The eigen-decomposition of the scattered fit for one penalty
/// P = a Px (x) I + b I (x) Pz: M = G + P = L L^T, L^-1 G L^-T = U diag(gamma) U^T,
/// T = L^-T U, so that T^T G T = diag(gamma) and T^T P T = I - diag(gamma).
struct Demmler {
    /// T, K x K.
    t: DMatrix<f64>,
    /// gamma_k in [0, 1].
    gamma: Vec<f64>,
    /// y~ = T^T B^T y.
    yt: Vec<f64>,
}

impl Demmler {
    fn new(g: &DMatrix<f64>, p: &DMatrix<f64>, bty: &[f64]) -> Result<Self> {
        let m = g + p;
        let Some(chol) = m.cholesky() else {
            return Err(Error::Invalid(
                "data: the scattered points do not determine the spline (too few points, or all on a few lines); add points or lower the segments".into(),
            ));
        };
        let l = chol.l();
        let mut a = g.clone();
        let singular = || Error::Invalid("data: singular spline normal matrix".into());
        if !l.solve_lower_triangular_mut(&mut a) {
            return Err(singular());
        }
        let mut a = a.transpose();
        if !l.solve_lower_triangular_mut(&mut a) {
            return Err(singular());
        }
        let a = (&a + a.transpose()) * 0.5;
        let eig = a.symmetric_eigen();
        let mut t = eig.eigenvectors;
        if !l.transpose().solve_upper_triangular_mut(&mut t) {
            return Err(singular());
        }
        let gamma: Vec<f64> = eig.eigenvalues.iter().map(|&v| v.clamp(0.0, 1.0)).collect();
        let yt = (t.transpose() * nalgebra::DVector::from_column_slice(bty))
            .iter()
            .copied()
            .collect();
        Ok(Demmler { t, gamma, yt })
    }

    /// (edf, rss, gcv) at penalty scale `lambda`; the rss is |y|^2 minus the
    /// fitted part (`yy` = |y|^2), accurate to rounding of |y|^2.
    fn score(&self, lambda: f64, yy: f64, n: usize) -> (f64, f64, f64) {
        let (mut edf, mut fit) = (0.0, 0.0);
        for (&g, &y) in self.gamma.iter().zip(&self.yt) {
            let den = g + lambda * (1.0 - g);
            if den > 0.0 {
                edf += g / den;
                fit += y * y * (2.0 / den - g / (den * den));
            }
        }
        let rss = (yy - fit).max(0.0);
        let n = n as f64;
        let gcv = if n > edf {
            n * rss / ((n - edf) * (n - edf))
        } else {
            f64::INFINITY
        };
        (edf, rss, gcv)
    }

    /// Best log10 lambda over [-12, 12] by GCV: step 0.25, then 0.01.
    fn search(&self, yy: f64, n: usize) -> (f64, f64) {
        let scan = |lo: f64, hi: f64, step: f64, best: &mut (f64, f64)| {
            let k = ((hi - lo) / step).round() as i32;
            for i in 0..=k {
                let l = (lo + i as f64 * step).clamp(LOG_LAMBDA[0], LOG_LAMBDA[1]);
                let (_, _, gcv) = self.score(10f64.powf(l), yy, n);
                if gcv < best.0 {
                    *best = (gcv, l);
                }
            }
        };
        let mut best = (f64::INFINITY, 0.0);
        scan(LOG_LAMBDA[0], LOG_LAMBDA[1], 0.25, &mut best);
        let c = best.1;
        scan(c - 0.25, c + 0.25, 0.01, &mut best);
        best
    }
}

/// Fit a P-spline surface to scattered samples y_a at (xs_a, zs_a) (any
/// layout: a grid with holes, a mesh, particle positions).
///
/// The penalty is lambda_x |Dx C|^2 + lambda_z |Dz C|^2 with unweighted
/// coefficient differences (the data Gram matrix is not a tensor product
/// here, so the grid fit's separation does not apply, and the smoothing
/// values are not comparable with a grid fit's). The fit is solved in the
/// Demmler-Reinsch basis of G + P (G = B^T B), which exists also where a
/// basis function has no data (holes are filled by the penalty), so one
/// K x K eigenproblem gives every trial lambda in O(K). The smoothing is
/// chosen by GCV: the ratio lambda_z / lambda_x over 10^-6 ... 10^6
/// (seven ratios a factor 100 apart, then the two neighbours of the best a
/// factor 10 from it; a ratio of 10^7 or 10^-7 counts as the edge of the
/// search), the scale over 10^-12 ... 10^12 for each. REML is
/// not implemented for scattered data (an error). Segments: `opt.segments`,
/// or about one per two points along each direction of a square grid
/// holding the same number of points, at most 20 (625 quintic coefficients).
pub fn fit_scattered(xs: &[f64], zs: &[f64], y: &[f64], opt: &PSplineOptions) -> Result<PSpline> {
    validate_options(opt)?;
    let n = y.len();
    if xs.len() != n || zs.len() != n {
        return Err(Error::Invalid(format!(
            "values: {} values at {} x and {} z coordinates",
            n,
            xs.len(),
            zs.len()
        )));
    }
    if opt.smoothing.is_none() && opt.criterion == Criterion::Reml {
        return Err(Error::Malformed {
            quantity: "smoothing criterion",
            text: "reml".into(),
            reason: "REML is implemented for grid data only; scattered data use GCV".into(),
        });
    }
    let p = opt.degree;
    let need = (p + 2) * (p + 2);
    if n < need {
        return Err(Error::OutOfRange {
            quantity: "scattered points",
            value: n as f64,
            expected: "a spline fit of scattered data needs at least (degree + 2)^2 points (49 for the default quintic)",
        });
    }
    let span = |v: &[f64]| {
        v.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            })
    };
    let ((x0, x1), (z0, z1)) = (span(xs), span(zs));
    if !(x1 > x0 && z1 > z0) {
        return Err(Error::Invalid(
            "data: the scattered points span no area (all on one line)".into(),
        ));
    }
    let auto =
        (((n as f64).sqrt() as usize).saturating_sub(1) / 2).clamp(1, MAX_SCATTERED_SEGMENTS);
    let [mx, mz] = opt.segments.unwrap_or([auto, auto]);
    for (quantity, m) in [
        ("spline segments along h", mx),
        ("spline segments along z", mz),
    ] {
        if m == 0 {
            return Err(Error::OutOfRange {
                quantity,
                value: 0.0,
                expected: "must be at least 1",
            });
        }
    }
    let (kx, kz) = (mx + p, mz + p);
    if kx * kz > MAX_SCATTERED_BASIS {
        return Err(Error::OutOfRange {
            quantity: "spline coefficients",
            value: (kx * kz) as f64,
            expected: "a scattered-data fit takes at most 625 coefficients ((segments along h + degree) x (segments along z + degree))",
        });
    }
    let bx = UniformBasis::new(x0, x1, mx, p);
    let bz = UniformBasis::new(z0, z1, mz, p);
    let k = kx * kz;
    let mut g = DMatrix::<f64>::zeros(k, k);
    let mut bty = vec![0.0; k];
    let mut yy = 0.0;
    let (mut vx, mut vz) = ([0.0; MAX_DEGREE + 1], [0.0; MAX_DEGREE + 1]);
    let mut idx = [0usize; (MAX_DEGREE + 1) * (MAX_DEGREE + 1)];
    let mut val = [0.0; (MAX_DEGREE + 1) * (MAX_DEGREE + 1)];
    for a in 0..n {
        let sx = bx.eval(xs[a], &mut vx);
        let sz = bz.eval(zs[a], &mut vz);
        let mut c = 0;
        for (j, wz) in vz[..=p].iter().enumerate() {
            for (i, wx) in vx[..=p].iter().enumerate() {
                idx[c] = (sx + i) + kx * (sz + j);
                val[c] = wx * wz;
                c += 1;
            }
        }
        for u in 0..c {
            bty[idx[u]] += val[u] * y[a];
            for v in 0..c {
                g[(idx[u], idx[v])] += val[u] * val[v];
            }
        }
        yy += y[a] * y[a];
    }
    let (px, pz) = (
        difference_penalty(kx, opt.penalty_order),
        difference_penalty(kz, opt.penalty_order),
    );
    // Scale the penalties to the data so that lambda = 1 is a middling
    // smoothing: trace P = trace G for each.
    let tg: f64 = g.diagonal().sum();
    let (ix, iz) = (DMatrix::identity(kx, kx), DMatrix::identity(kz, kz));
    // Differences along x act on the index i of C_ij: I (x) Px on vec(C).
    let pen_x = iz.kronecker(&px) * (tg / (px.trace() * kz as f64));
    let pen_z = pz.kronecker(&ix) * (tg / (pz.trace() * kx as f64));
    let (lambda, scale, dm, at_edge) = match opt.smoothing {
        Some([lx, lz]) => {
            let dm = Demmler::new(&g, &(&pen_x * lx + &pen_z * lz), &bty)?;
            ([lx, lz], 1.0, dm, false)
        }
        None => {
            let fit = |log_ratio: f64| -> Result<(f64, f64, Demmler)> {
                let r = 10f64.powf(log_ratio);
                let dm = Demmler::new(&g, &(&pen_x + &pen_z * r), &bty)?;
                let (gcv, l) = dm.search(yy, n);
                Ok((gcv, l, dm))
            };
            let mut best: Option<(f64, f64, f64, Demmler)> = None;
            let consider = |lr: f64, best: &mut Option<(f64, f64, f64, Demmler)>| -> Result<()> {
                let (gcv, l, dm) = fit(lr)?;
                if best.as_ref().is_none_or(|b| gcv < b.0) {
                    *best = Some((gcv, lr, l, dm));
                }
                Ok(())
            };
            for lr in LOG_RATIOS {
                consider(lr, &mut best)?;
            }
            let centre = best.as_ref().map_or(0.0, |b| b.1);
            for lr in [centre - 1.0, centre + 1.0] {
                consider(lr, &mut best)?;
            }

            let Some((_, lr, l, dm)) = best else {
                return Err(Error::Invalid("data: no smoothing was tried".into()));
            };
            let at_edge = l <= LOG_LAMBDA[0] + 0.5
                || l >= LOG_LAMBDA[1] - 0.5
                || lr.abs() >= LOG_RATIOS[LOG_RATIOS.len() - 1] + 1.0;
            let s = 10f64.powf(l);
            ([s, s * 10f64.powf(lr)], s, dm, at_edge)
        }
    };
    let (edf, _, gcv) = dm.score(scale, yy, n);
    let mut d = vec![0.0; k];
    let mut weight = vec![0.0; k];
    for q in 0..k {
        let gq = dm.gamma[q];
        let den = gq + scale * (1.0 - gq);
        if den > 0.0 {
            d[q] = dm.yt[q] / den;
            weight[q] = 1.0 / den;
        }
    }
    let c = &dm.t * nalgebra::DVector::from_vec(d);
    let coef = DMatrix::from_column_slice(kx, kz, c.as_slice());
    let mut spline = PSpline {
        bx,
        bz,
        coef,
        whitening: Whitening::Full {
            tt: dm.t.transpose(),
            weight,
        },
        lambda,
        edf,
        rss: 0.0,
        noise: f64::NAN,
        gcv,
        n,
        smoothing_at_search_edge: at_edge,
    };
    // The residual directly (the search's difference formula loses digits
    // when the fit is close to the data).
    let rss: f64 = (0..n)
        .map(|a| {
            let e = y[a] - spline.value(xs[a], zs[a]);
            e * e
        })
        .sum();
    let dof = n as f64 - edf;
    spline.rss = rss;
    spline.noise = if dof > 0.0 {
        (rss / dof).sqrt()
    } else {
        f64::NAN
    };
    Ok(spline)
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
    /// The surface at (x, z), with the derivatives `D` carries.
    #[inline]
    pub fn value<D: DualF64>(&self, x: D, z: D) -> D {
        let p = self.bx.degree();
        let mut bx = [D::zero(); MAX_DEGREE + 1];
        let mut bz = [D::zero(); MAX_DEGREE + 1];
        let sx = self.bx.eval(x, &mut bx);
        let sz = self.bz.eval(z, &mut bz);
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

    /// Segments along (x, z).
    pub fn segments(&self) -> [usize; 2] {
        [self.bx.segments(), self.bz.segments()]
    }

    /// Spline degree.
    pub fn degree(&self) -> usize {
        self.bx.degree()
    }

    /// Whether the fit came from scattered samples ([`fit_scattered`]).
    pub fn is_scattered(&self) -> bool {
        matches!(self.whitening, Whitening::Full { .. })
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

    fn scattered(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = crate::numerics::rng::SplitMix64(seed);
        (0..n)
            .map(|_| (rng.uniform(0.0, 1.0), rng.uniform(0.0, 0.5)))
            .unzip()
    }

    #[test]
    fn scattered_fit_reproduces_a_smooth_surface_and_its_derivatives() {
        let (xs, zs) = scattered(1500, 3);
        let f = |x: f64, z: f64| (2.0 * x - z).sin() + x * z;
        let y: Vec<f64> = xs.iter().zip(&zs).map(|(&x, &z)| f(x, z)).collect();
        // Few segments: the eigenproblems are slow in unoptimised test builds.
        let opt = PSplineOptions {
            segments: Some([8, 8]),
            ..Default::default()
        };
        let s = fit_scattered(&xs, &zs, &y, &opt).unwrap();
        assert!(s.is_scattered());
        let d = s.value(
            Dual2_64::from_re(0.37).derivative(),
            Dual2_64::from_re(0.21),
        );
        let u: f64 = 2.0 * 0.37 - 0.21;
        assert!((d.re - f(0.37, 0.21)).abs() < 1e-7, "{}", d.re);
        assert!((d.v1 - (2.0 * u.cos() + 0.21)).abs() < 1e-5, "{}", d.v1);
        assert!((d.v2 + 4.0 * u.sin()).abs() < 1e-3, "{}", d.v2);
        assert!(s.noise < 1e-6, "noise {}", s.noise);
    }

    /// The noise estimate and the value's error bar on scattered data with
    /// known noise: the truth within 2 sigma at about 95 % of test points
    /// over repeated fits.
    #[test]
    fn scattered_fit_estimates_its_noise_and_calibrated_error_bars() {
        let sigma = 0.01;
        let f = |x: f64, z: f64| (3.0 * (x - 0.5)).tanh() * (1.0 + z);
        let (mut inside, mut total) = (0usize, 0usize);
        let opt = PSplineOptions {
            segments: Some([6, 6]),
            ..Default::default()
        };
        for seed in 0..5 {
            let (xs, zs) = scattered(1500, 100 + seed);
            let mut rng = crate::numerics::rng::SplitMix64(900 + seed);
            let y: Vec<f64> = xs
                .iter()
                .zip(&zs)
                .map(|(&x, &z)| f(x, z) + sigma * rng.normal())
                .collect();
            let s = fit_scattered(&xs, &zs, &y, &opt).unwrap();
            assert!((s.noise / sigma - 1.0).abs() < 0.1, "noise {}", s.noise);
            for i in 1..10 {
                for j in 1..5 {
                    let (x, z) = (0.1 * i as f64, 0.1 * j as f64);
                    let [sd, sdx] = s.noise_std(
                        x,
                        z,
                        &[
                            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                            [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
                        ],
                    );
                    assert!(sd > 0.0 && sd < sigma && sdx > sd, "{sd} {sdx}");
                    let v: f64 = s.value(x, z);
                    total += 1;
                    if (v - f(x, z)).abs() <= 2.0 * sd {
                        inside += 1;
                    }
                }
            }
        }
        let cover = inside as f64 / total as f64;
        assert!((0.88..=0.99).contains(&cover), "2-sigma coverage {cover}");
    }

    #[test]
    fn scattered_fit_refuses_reml_too_few_points_and_a_line() {
        let (xs, zs) = scattered(200, 1);
        let y = vec![0.0; 200];
        let reml = PSplineOptions {
            criterion: Criterion::Reml,
            ..Default::default()
        };
        let e = fit_scattered(&xs, &zs, &y, &reml).unwrap_err();
        assert!(e.to_string().contains("REML"), "{e}");
        let e =
            fit_scattered(&xs[..40], &zs[..40], &y[..40], &PSplineOptions::default()).unwrap_err();
        assert!(e.to_string().contains("at least"), "{e}");
        let line = vec![0.25; 200];
        let e = fit_scattered(&xs, &line, &y, &PSplineOptions::default()).unwrap_err();
        assert!(e.to_string().contains("one line"), "{e}");
    }

    /// Missing nodes (NaN) get zero weight: the fit at a given smoothing is
    /// the exact solution of the weighted normal equations (a dense solve
    /// here), and a few missing nodes change a noisy fit by a fraction of
    /// its own error.
    #[test]
    fn missing_nodes_have_zero_weight() {
        let (xs, zs) = grid(15, 12);
        let f = |x: f64, z: f64| (2.0 * x - z).sin() + x * z;
        let mut rng = crate::numerics::rng::SplitMix64(3);
        let full = DMatrix::from_fn(15, 12, |i, j| f(xs[i], zs[j]) + 0.01 * rng.normal());
        let mut y = full.clone();
        for (i, j) in [(3, 4), (3, 5), (4, 4), (10, 2), (14, 11), (0, 0)] {
            y[(i, j)] = f64::NAN;
        }
        let lambda = [0.3, 2.0];
        let opt = PSplineOptions {
            segments: Some([5, 4]),
            smoothing: Some(lambda),
            ..Default::default()
        };
        let s = fit_grid(&xs, &zs, &y, &opt).unwrap();
        // The dense weighted solve, vec(C) column-major.
        let bx = basis_matrix(&UniformBasis::new(0.0, 1.0, 5, 5), &xs);
        let bz = basis_matrix(&UniformBasis::new(0.0, 0.5, 4, 5), &zs);
        let (gx, gz) = (bx.transpose() * &bx, bz.transpose() * &bz);
        let (px, pz) = (difference_penalty(10, 3), difference_penalty(9, 3));
        let design = bz.kronecker(&bx);
        let w = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
            180,
            y.iter().map(|v| if v.is_nan() { 0.0 } else { 1.0 }),
        ));
        let yw = nalgebra::DVector::from_iterator(
            180,
            y.iter().map(|v| if v.is_nan() { 0.0 } else { *v }),
        );
        let a = design.transpose() * &w * &design
            + gz.kronecker(&px) * lambda[0]
            + pz.kronecker(&gx) * lambda[1];
        let c = a.lu().solve(&(design.transpose() * yw)).unwrap();
        let coef = DMatrix::from_column_slice(10, 9, c.as_slice());
        for (x, z) in [(0.2, 0.1), (0.25, 0.17), (0.7, 0.05), (0.99, 0.49)] {
            let exact: f64 = {
                let mut vx = [0.0; MAX_DEGREE + 1];
                let mut vz = [0.0; MAX_DEGREE + 1];
                let sx = s.bx.eval(x, &mut vx);
                let sz = s.bz.eval(z, &mut vz);
                (0..6)
                    .flat_map(|a| (0..6).map(move |b| (a, b)))
                    .map(|(a, b)| vx[a] * vz[b] * coef[(sx + a, sz + b)])
                    .sum()
            };
            let v: f64 = s.value(x, z);
            assert!((v - exact).abs() < 1e-10, "({x}, {z}): {v} vs {exact}");
        }
        assert_eq!(s.n, 180 - 6);
        // GCV-chosen smoothing: the missing nodes move the fit by far less
        // than the noise.
        let auto = PSplineOptions::default();
        let (a, b) = (
            fit_grid(&xs, &zs, &y, &auto).unwrap(),
            fit_grid(&xs, &zs, &full, &auto).unwrap(),
        );
        for (x, z) in [(0.2, 0.15), (0.5, 0.25), (0.8, 0.4)] {
            let (va, vb): (f64, f64) = (a.value(x, z), b.value(x, z));
            assert!((va - vb).abs() < 0.005, "({x}, {z}): {va} vs {vb}");
        }
        assert!((a.noise / 0.01 - 1.0).abs() < 0.25, "noise {}", a.noise);
    }

    #[test]
    fn too_few_grid_lines_are_an_error() {
        let (xs, zs) = grid(6, 20);
        let y = DMatrix::zeros(6, 20);
        let e = fit_grid(&xs, &zs, &y, &PSplineOptions::default()).unwrap_err();
        assert!(e.to_string().contains("grid lines along h"), "{e}");
    }
}
