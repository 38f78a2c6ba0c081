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

mod draw;
mod given;
mod local;
mod scattered;
mod variance;

pub use given::node_correlation;
pub use scattered::fit_scattered;
pub use variance::{BiasAware, FunctionalError, JetWeights, SumBudget, Variance, BIAS_STEP};

use crate::ad::DualF64;
use crate::error::{Error, Result};
use crate::numerics::bspline::{UniformBasis, MAX_DEGREE};
use crate::quantity::Quantity;
use nalgebra::DMatrix;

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
    /// Segments along (x, z); `None`: [`auto_segments`].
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

/// The basis in which the fit's coefficients are uncorrelated.
#[derive(Clone, Debug)]
enum Whitening {
    /// Grid data: T = Tx (x) Tz, one transform per direction (whitened
    /// coefficient (i, j) at index i + kx j of the [`Budget`]).
    Separable {
        /// Tx.
        tx: DMatrix<f64>,
        /// Tz.
        tz: DMatrix<f64>,
    },
    /// Scattered data: one transform of all K coefficients (flattened
    /// column-major, index i + kx j), stored transposed so that the row of a
    /// coefficient is a contiguous column.
    Full {
        /// T^T, K x K.
        tt: DMatrix<f64>,
    },
}

/// Per whitened coefficient k, the weights of the error budget of a linear
/// functional whose whitened vector is m: the sandwich variance (the spread
/// over noise draws) noise^2 sum s_k m_k^2, the Bayesian posterior variance
/// noise^2 sum p_k m_k^2, the shift of the estimate when the smoothing is
/// made [`variance::BIAS_STEP`] times weaker, sum c_k m_k, and that shift's
/// noise variance noise^2 sum v_k m_k^2.
///
/// Grid fits (fitted whitened coefficient f_k y~_k, Cov(y~) = noise^2 I):
/// s = f^2, p = f, c = (f - f') y~, v = (f - f')^2 with f' the shrinkage at
/// the weaker smoothing. Scattered fits (coefficient y~_k w_k, w_k = 1 /
/// (gamma_k + lambda (1 - gamma_k)), Cov(y~) = noise^2 diag(gamma)):
/// s = gamma w^2, p = w, c = (w - w') y~, v = gamma (w - w')^2.
#[derive(Clone, Debug, Default)]
struct Budget {
    s: Vec<f64>,
    p: Vec<f64>,
    c: Vec<f64>,
    v: Vec<f64>,
    /// The next step's shift and its noise variance (lambda / BIAS_STEP to
    /// lambda / BIAS_STEP^2), as `c` and `v`.
    c2: Vec<f64>,
    v2: Vec<f64>,
}

impl Budget {
    /// A grid fit's budget from its shrinkage f and whitened data y~
    /// (column-major, index i + kx j).
    fn separable(shrink: &DMatrix<f64>, yt: &DMatrix<f64>) -> Self {
        let mut b = Budget::default();
        for (&f, &y) in shrink.iter().zip(yt.iter()) {
            // f = 1 / (1 + q): the weaker smoothings divide q.
            let weaker = |k: f64| 1.0 / (1.0 + (1.0 / f - 1.0) / k);
            let (w1, w2) = (
                weaker(variance::BIAS_STEP),
                weaker(variance::BIAS_STEP.powi(2)),
            );
            b.s.push(f * f);
            b.p.push(f);
            b.c.push((f - w1) * y);
            b.v.push((f - w1) * (f - w1));
            b.c2.push((w1 - w2) * y);
            b.v2.push((w1 - w2) * (w1 - w2));
        }
        b
    }

    /// A scattered fit's budget from its Demmler-Reinsch eigenvalues gamma,
    /// penalty scale lambda and whitened data y~.
    fn demmler(gamma: &[f64], lambda: f64, yt: &[f64]) -> Self {
        let mut b = Budget::default();
        let weight = |l: f64, g: f64| {
            let den = g + l * (1.0 - g);
            if den > 0.0 {
                1.0 / den
            } else {
                0.0
            }
        };
        for (&g, &y) in gamma.iter().zip(yt) {
            let w = weight(lambda, g);
            let w1 = weight(lambda / variance::BIAS_STEP, g);
            let w2 = weight(lambda / variance::BIAS_STEP.powi(2), g);
            b.s.push(g * w * w);
            b.p.push(w);
            b.c.push((w - w1) * y);
            b.v.push(g * (w - w1) * (w - w1));
            b.c2.push((w1 - w2) * y);
            b.v2.push(g * (w1 - w2) * (w1 - w2));
        }
        b
    }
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
    budget: Budget,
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
    /// The smoothing's window along (x, z), in spline segments: the
    /// segments per effective degree of freedom of the fit in that
    /// direction alone (`segments / sum 1 / (1 + lambda s)` over the
    /// direction's penalty eigenvalues s). Within about a window of the
    /// data's edge the fit is constrained from one side and its bias is not
    /// the interior's.
    pub window: [f64; 2],
    /// Per-node errors the budget is propagated from, if the data gave
    /// them ([`PSpline::use_node_errors`]).
    given: Option<given::GivenNoise>,
    /// The per-cell covariance blocks of the error budget, built on first
    /// use ([`local`]).
    local: local::LocalBlocks,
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

/// The whitening of one direction: T with T^T G T = I and T^T P T =
/// diag(s), G = B^T B the Gram matrix and P the difference penalty.
///
/// G itself is ill-conditioned (the end basis functions barely reach the
/// data; condition 10^12 at 1.25 grid lines per segment), so T is not
/// taken from G's Cholesky factor: with M = G + c P (c = tr G / tr P),
/// which is well-conditioned, M = L L^T and L^-1 G L^-T = U diag(g) U^T
/// with 0 <= g <= 1, T = L^-T U diag(g)^-1/2 and s = (1 - g) / (c g). A
/// direction the data hardly see has small g and a large penalty, and its
/// errors stay in it.
fn direction(
    quantity: Quantity,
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
    let p = difference_penalty(basis.len(), opt.penalty_order);
    let c = g.trace() / p.trace();
    let singular = || Error::Invalid(format!("{quantity}: singular spline Gram matrix"));
    let Some(chol) = (&g + &p * c).cholesky() else {
        return Err(singular());
    };
    let l = chol.l();
    // L^-1 G L^-T, symmetric.
    let mut lg = g;
    if !l.solve_lower_triangular_mut(&mut lg) {
        return Err(singular());
    }
    let mut a = lg.transpose();
    if !l.solve_lower_triangular_mut(&mut a) {
        return Err(singular());
    }
    let a = (&a + a.transpose()) * 0.5;
    let eig = a.symmetric_eigen();
    // A basis function without data: G sees nothing of some direction.
    let floor = 1e-14;
    if eig.eigenvalues.iter().any(|&v| v < floor) {
        return Err(Error::OutOfRange {
            quantity,
            value: segments as f64,
            expected: "too many spline segments for the grid lines in this direction (a basis function without data)",
        });
    }
    let mut t = eig.eigenvectors;
    if !l.transpose().solve_upper_triangular_mut(&mut t) {
        return Err(singular());
    }
    for (k, &gk) in eig.eigenvalues.iter().enumerate() {
        t.column_mut(k).scale_mut(1.0 / gk.sqrt());
    }
    let s = eig
        .eigenvalues
        .iter()
        .map(|&gk| ((1.0 - gk) / (c * gk)).max(0.0))
        .collect();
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
    /// With given per-node errors: the noise variance of each whitened
    /// datum (the diagonal of their covariance, `given`), for the
    /// unbiased risk rss + 2 tr(A Sigma).
    noise_variance: Option<&'a DMatrix<f64>>,
}

impl Whitened<'_> {
    /// (edf, rss, gcv, reml) at (lambda_x, lambda_z); `reml` is minus twice
    /// the profiled restricted log-likelihood, up to a constant. With
    /// `noise_variance` the third is the unbiased risk rss + 2 tr(A Sigma)
    /// instead of GCV (Mallows' C_p for correlated noise of known
    /// covariance, which GCV would take for signal).
    fn score(&self, lx: f64, lz: f64) -> (f64, f64, f64, f64) {
        let (mut edf, mut extra, mut shrunk, mut logdet, mut fixed) = (0.0, 0.0, 0.0, 0.0, 0usize);
        let mut trace_a_sigma = 0.0;
        let tiny = |s: &[f64]| 1e-10 * s.iter().copied().fold(0.0, f64::max);
        let (tx, tz) = (tiny(self.sx), tiny(self.sz));
        for (j, &sz) in self.sz.iter().enumerate() {
            for (i, &sx) in self.sx.iter().enumerate() {
                let q = lx * sx + lz * sz;
                let f = 1.0 / (1.0 + q);
                edf += f;
                if let Some(v) = self.noise_variance {
                    trace_a_sigma += f * v[(i, j)];
                }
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
        let gcv = if self.noise_variance.is_some() {
            rss + 2.0 * trace_a_sigma
        } else if n > GCV_GAMMA * edf {
            n * rss / ((n - GCV_GAMMA * edf) * (n - GCV_GAMMA * edf))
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
            quantity: Quantity::SplineDegree,
            value: opt.degree as f64,
            expected: "must lie in 1..=7",
        });
    }
    if opt.penalty_order == 0 || opt.penalty_order > opt.degree + 1 {
        return Err(Error::OutOfRange {
            quantity: Quantity::PenaltyOrder,
            value: opt.penalty_order as f64,
            expected: "must lie in 1..=degree+1",
        });
    }
    if let Some(l) = opt.smoothing {
        for v in l {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::OutOfRange {
                    quantity: Quantity::Smoothing,
                    value: v,
                    expected: "must be a finite number >= 0",
                });
            }
        }
    }
    Ok(())
}

/// Most segments per direction chosen automatically for grid data.
pub const MAX_AUTO_SEGMENTS: usize = 48;

/// Grid spacings per segment of the automatic basis.
pub const LINES_PER_SEGMENT: f64 = 1.25;

/// The automatic number of segments for `n` grid lines: one per
/// [`LINES_PER_SEGMENT`] grid spacings (the penalty, not the basis, sets the
/// smoothness), at most [`MAX_AUTO_SEGMENTS`] and at most n - 1 - degree
/// (a basis function needs data). A coarser basis leaves a bias that no
/// smoothing level shows, so that no error bar covers it: with one segment
/// per two grid spacings, the calibration zones of docs/data.md had
/// |grad omega| 5 standard errors off where the zone is 2 grid spacings
/// wide, and kappa1 up to 10 where it bends near the bottom. The finer
/// basis lets GCV choose a rougher fit, so curvatures are noisier on
/// smooth zones (docs/data.md, "Accuracy"), and their error bars say so.
pub fn auto_segments(n: usize, degree: usize) -> usize {
    let m = ((n.saturating_sub(1)) as f64 / LINES_PER_SEGMENT).round() as usize;
    m.min(MAX_AUTO_SEGMENTS)
        .min(n.saturating_sub(1 + degree))
        .max(1)
}

/// The degrees-of-freedom factor of GCV, n rss / (n - gamma edf)^2: 1,
/// plain GCV. A factor above 1 (Kim and Gu's 1.4) smooths more, and the
/// stronger smoothing along z widens the band along the data's edge
/// where the fit is not trusted (`model::sampled::SampledField::edge_margin`).
pub const GCV_GAMMA: f64 = 1.0;

/// Log10 of the searched smoothing range.
const LOG_LAMBDA: [f64; 2] = [-12.0, 12.0];

/// Fit a P-spline surface to `y` (rows along `xs`, columns along `zs`).
/// Needs at least `degree + 2` distinct coordinates in each direction.
pub fn fit_grid(xs: &[f64], zs: &[f64], y: &DMatrix<f64>, opt: &PSplineOptions) -> Result<PSpline> {
    fit_grid_as(xs, zs, y, opt, None)
}

/// [`fit_grid`] for data with per-node errors `std` (NaN at missing
/// nodes) correlated over `correlation_length`: unless `opt` gives the
/// smoothing, it is chosen by the unbiased risk with their covariance
/// (rms level, diagonal in the whitened basis) instead of `opt.criterion`,
/// and the error budget is propagated from them
/// ([`PSpline::use_node_errors`]).
pub fn fit_grid_with_errors(
    xs: &[f64],
    zs: &[f64],
    y: &DMatrix<f64>,
    opt: &PSplineOptions,
    std: &DMatrix<f64>,
    correlation_length: f64,
) -> Result<PSpline> {
    fit_grid_as(xs, zs, y, opt, Some((std, correlation_length)))
}

fn fit_grid_as(
    xs: &[f64],
    zs: &[f64],
    y: &DMatrix<f64>,
    opt: &PSplineOptions,
    errors: Option<(&DMatrix<f64>, f64)>,
) -> Result<PSpline> {
    let [mx, mz] = grid_segments(xs, zs, y, opt)?;
    let (dx, bx) = direction(Quantity::SegmentsAlongH, xs, mx, opt)?;
    let (dz, bz) = direction(Quantity::SegmentsAlongZ, zs, mz, opt)?;
    let correlated = errors
        .map(|(std, l)| {
            given::Correlated::new((&dx.basis, &dx.t), (&dz.basis, &dz.t), xs, zs, std, l)
        })
        .transpose()?;
    let noise_variance = correlated
        .as_ref()
        .map(given::Correlated::whitened_variance);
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
            noise_variance: noise_variance.as_ref(),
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
    // The whitened data the fit came from (with missing nodes filled by the
    // final fit, whose whitened coefficients are then exactly f y~).
    let yt = dx.t.transpose() * bx.transpose() * &y * &bz * &dz.t;
    let budget = Budget::separable(&shrink, &yt);
    // The residual and the counts over the observed nodes only.
    let (n, rss) = match &missing {
        Some(m) => (m.observed, m.rss(&y, &(&bx * &coef * bz.transpose()))),
        None => (xs.len() * zs.len(), rss),
    };
    let dof = n as f64 - edf;
    let window = [(&dx.s, mx, lambda[0]), (&dz.s, mz, lambda[1])]
        .map(|(s, m, l)| m as f64 / s.iter().map(|s| 1.0 / (1.0 + l * s)).sum::<f64>());
    let mut spline = PSpline {
        bx: dx.basis,
        bz: dz.basis,
        coef,
        whitening: Whitening::Separable { tx: dx.t, tz: dz.t },
        budget,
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
        window,
        given: None,
        local: Default::default(),
    };
    if let (Some(c), Some((std, _))) = (correlated, errors) {
        spline.apply_node_errors(xs, zs, std, c);
    }
    Ok(spline)
}

/// The options, the grid's lines and the values' shape checked, and the
/// segments of a grid fit: `opt.segments`, or [`auto_segments`] in each
/// direction.
fn grid_segments(
    xs: &[f64],
    zs: &[f64],
    y: &DMatrix<f64>,
    opt: &PSplineOptions,
) -> Result<[usize; 2]> {
    validate_options(opt)?;
    for (quantity, n) in [
        (Quantity::GridLinesAlongH, xs.len()),
        (Quantity::GridLinesAlongZ, zs.len()),
    ] {
        if n < opt.degree + 2 {
            return Err(Error::OutOfRange {
                quantity,
                value: n as f64,
                expected: "a spline fit needs at least degree + 2 (7 for the default quintic) distinct coordinates in each direction",
            });
        }
    }
    grid_shape("values", y, xs, zs)?;
    let [mx, mz] = opt.segments.unwrap_or([
        auto_segments(xs.len(), opt.degree),
        auto_segments(zs.len(), opt.degree),
    ]);
    for (quantity, m) in [
        (Quantity::SegmentsAlongH, mx),
        (Quantity::SegmentsAlongZ, mz),
    ] {
        if m == 0 || m + opt.degree > MAX_BASIS {
            return Err(Error::OutOfRange {
                quantity,
                value: m as f64,
                expected: "must lie in 1..=120",
            });
        }
    }
    Ok([mx, mz])
}

/// An error naming `what` unless `m` has a row per x and a column per z.
fn grid_shape(what: &str, m: &DMatrix<f64>, xs: &[f64], zs: &[f64]) -> Result<()> {
    if m.nrows() != xs.len() || m.ncols() != zs.len() {
        return Err(Error::Invalid(format!(
            "{what}: {} x {} array for a {} x {} grid",
            m.nrows(),
            m.ncols(),
            xs.len(),
            zs.len()
        )));
    }
    Ok(())
}

/// Minimise the criterion over log10 lambda in [-12, 12]^2: a coarse grid
/// (step 0.5), then a fine one (step 0.025) around each of its
/// [`REFINED_MINIMA`] best local minima. The criterion is often flat along
/// one lambda with two shallow basins; refining one only would let a
/// change in the data's ninth digit pick the other basin.
fn search(w: &Whitened, criterion: Criterion) -> ([f64; 2], bool) {
    let score = |l: [f64; 2]| {
        let (_, _, gcv, reml) = w.score(10f64.powf(l[0]), 10f64.powf(l[1]));
        match criterion {
            Criterion::Gcv => gcv,
            Criterion::Reml => reml,
        }
    };
    let clamp = |v: f64| v.clamp(LOG_LAMBDA[0], LOG_LAMBDA[1]);
    let steps = ((LOG_LAMBDA[1] - LOG_LAMBDA[0]) / 0.5).round() as usize;
    let at = |i: usize| LOG_LAMBDA[0] + i as f64 * 0.5;
    let coarse: Vec<Vec<f64>> = (0..=steps)
        .map(|a| (0..=steps).map(|b| score([at(a), at(b)])).collect())
        .collect();
    let mut minima: Vec<(f64, [f64; 2])> = Vec::new();
    for a in 0..=steps {
        for b in 0..=steps {
            let g = coarse[a][b];
            let lower = (a.saturating_sub(1)..=(a + 1).min(steps))
                .any(|i| (b.saturating_sub(1)..=(b + 1).min(steps)).any(|j| coarse[i][j] < g));
            if g.is_finite() && !lower {
                minima.push((g, [at(a), at(b)]));
            }
        }
    }
    minima.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut best = (f64::INFINITY, [0.0, 0.0]);
    for &(_, centre) in minima.iter().take(REFINED_MINIMA) {
        for a in 0..=40 {
            for b in 0..=40 {
                let l = [
                    clamp(centre[0] - 0.5 + a as f64 * 0.025),
                    clamp(centre[1] - 0.5 + b as f64 * 0.025),
                ];
                let g = score(l);
                if g < best.0 {
                    best = (g, l);
                }
            }
        }
    }
    let l = best.1;
    let edge = l
        .iter()
        .any(|&v| v <= LOG_LAMBDA[0] + 0.5 || v >= LOG_LAMBDA[1] - 0.5);
    ([10f64.powf(l[0]), 10f64.powf(l[1])], edge)
}

/// How many of the coarse grid's local minima [`search`] refines.
const REFINED_MINIMA: usize = 3;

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

/// Fits the unit tests of the submodules share.
#[cfg(test)]
pub(super) mod fixtures {
    use super::{fit_scattered, PSpline, PSplineOptions};
    use crate::numerics::rng::SplitMix64;

    /// A scattered fit of `n` uniform points of f on [0, 1] x [0, 0.5]
    /// with noise 0.01, on the given segments.
    pub fn scattered(
        rng: &mut SplitMix64,
        n: usize,
        f: impl Fn(f64, f64) -> f64,
        segments: [usize; 2],
    ) -> PSpline {
        let (sx, sz): (Vec<f64>, Vec<f64>) = (0..n)
            .map(|_| (rng.uniform(0.0, 1.0), rng.uniform(0.0, 0.5)))
            .unzip();
        let sy: Vec<f64> = sx
            .iter()
            .zip(&sz)
            .map(|(a, b)| f(*a, *b) + 0.01 * rng.normal())
            .collect();
        let opt = PSplineOptions {
            segments: Some(segments),
            ..Default::default()
        };
        fit_scattered(&sx, &sz, &sy, &opt).unwrap()
    }
}

#[cfg(test)]
mod tests;
