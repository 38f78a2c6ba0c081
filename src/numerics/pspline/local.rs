//! The error budget of a grid or scattered fit from per-cell covariance
//! blocks: the fast path of [`PSpline::bias_aware`] and
//! [`PSpline::noise_std_as`].
//!
//! At a point in spline cell (sx, sz) only the (p + 1)^2 coefficients
//! C_(sx+a, sz+b) are non-zero in the basis, so a linear functional of the
//! jet is m^T C_local with m a local vector of (p + 1)^2 weights, and its
//! variance is m^T B m with B the cell's block of the coefficients'
//! covariance T diag(d) T^T (T the whitening, d one of the budget's
//! weights). The 3 x 3 stencil of [`PSpline::bias_aware`] sits exactly
//! [`super::variance::STENCIL`] = 2 segments apart, so every stencil point
//! has the centre's local basis values shifted by two cells: the stencil's
//! sums of shift^2 and of the shift's noise variance are quadratic forms in
//! the same m, with blocks summed over the stencil's cells. Per cell four
//! blocks are kept (sandwich, posterior, the stencil's sum of Δc Δc^T and of
//! the shift's covariance), built on first use; a point then costs four
//! quadratic forms of size (p + 1)^2 per functional instead of sums over
//! every coefficient at nine points.
//!
//! The blocks cover the fits whose noise is one number (the estimated
//! noise); with per-node errors (their level varies between the stencil's
//! points) and where a point's stencil is not its cell's (a point within
//! rounding of a knot two segments from the edge, or outside the fitted
//! rectangle) the whitened sums of `variance.rs` are used, which give the
//! same numbers to rounding (tested).

use super::{PSpline, Whitening};
use crate::numerics::bspline::{UniformBasis, MAX_DEGREE};
use nalgebra::DMatrix;
use std::sync::OnceLock;

use super::variance::{basis_jet, JetWeights, JET_ORDERS, STENCIL};

/// Most local coefficients, (MAX_DEGREE + 1)^2.
const MAX_LOCAL: usize = (MAX_DEGREE + 1) * (MAX_DEGREE + 1);

/// Which of the stencil's offsets (-1, 0, +1 times [`STENCIL`] segments)
/// lie in the fitted interval, per direction.
type Stencil = [[bool; 3]; 2];

/// One cell's blocks, each the upper triangle of a symmetric
/// (p + 1)^2 x (p + 1)^2 matrix packed by rows (local index a + (p + 1) b).
#[derive(Clone, Debug)]
struct Cell {
    /// The sandwich covariance (budget weight s).
    sandwich: Box<[f64]>,
    /// The posterior covariance (weight p).
    posterior: Box<[f64]>,
    /// Sum over the stencil's cells of Δc Δc^T (Δc the coefficients' shift
    /// to the weaker smoothing).
    shift2: Box<[f64]>,
    /// Sum over the stencil's cells of the shift's covariance (weight v).
    shift_noise2: Box<[f64]>,
    /// The stencil this cell's points have.
    stencil: Stencil,
    /// How many stencil points lie in the rectangle.
    count: f64,
}

/// The per-cell blocks of one fit, each built on first use (safe to share
/// between threads).
#[derive(Clone, Debug, Default)]
pub(super) struct LocalBlocks {
    /// Cells in x-fastest order; empty until the first use.
    cells: OnceLock<Vec<OnceLock<Cell>>>,
    /// Δc, the shift of the coefficients (kx x kz).
    shift: OnceLock<DMatrix<f64>>,
    /// Grid fits: per segment sx along x, the x half of each block
    /// ([`XHalves`]), shared by the cells of that column.
    x_halves: OnceLock<Vec<OnceLock<XHalves>>>,
    /// Scattered fits: the coefficients' covariances T diag(d) T^T (K x K)
    /// for the sandwich, the posterior and the shift's noise.
    covariances: OnceLock<[DMatrix<f64>; 3]>,
}

/// For one segment sx of a grid fit: XD[(a, a')][l] = sum_k X[(a, a')][k]
/// d[k + kx l] with X[(a, a')][k] = sum over the cells c of
/// Tx[c + a, k] Tx[c + a', k], for the sandwich and posterior (c = sx) and
/// the shift's noise (c over the stencil's columns).
#[derive(Clone, Debug)]
struct XHalves {
    sandwich: Vec<f64>,
    posterior: Vec<f64>,
    shift_noise2: Vec<f64>,
}

/// One functional's budget from the blocks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct LocalError {
    /// The sandwich standard deviation.
    pub noise: f64,
    /// The posterior standard deviation.
    pub posterior: f64,
    /// The stencil's sum of shift^2 - shift_noise^2.
    pub bias2_sum: f64,
    /// The stencil's sum of shift_noise^2.
    pub noise2_sum: f64,
    /// The stencil's count.
    pub count: f64,
}

/// Which parts of [`LocalError`] a caller needs (the others are NaN).
#[derive(Clone, Copy, Debug)]
pub(super) struct Want {
    /// `noise`.
    pub sandwich: bool,
    /// `posterior`.
    pub posterior: bool,
    /// `bias2_sum` and `noise2_sum`.
    pub bias: bool,
}

/// The packed index of (r, c), r <= c, in an n x n upper triangle.
#[inline]
fn packed(n: usize, r: usize, c: usize) -> usize {
    r * n - r * (r + 1) / 2 + c
}

/// A zero block of n x n, packed.
fn zero_block(n: usize) -> Box<[f64]> {
    vec![0.0; n * (n + 1) / 2].into_boxed_slice()
}

/// A local vector of [`MAX_LOCAL`] weights.
pub(super) type Local = [f64; MAX_LOCAL];

/// m^T B m for each of `ms`, B packed ([`packed`]): per row, the diagonal
/// and twice the products beyond it.
#[inline]
fn quadratic<const Q: usize>(b: &[f64], n: usize, ms: &[Local; Q]) -> [f64; Q] {
    let mut acc = [0.0; Q];
    let mut start = 0;
    for r in 0..n {
        let row = &b[start..start + n - r];
        for (a, m) in acc.iter_mut().zip(ms) {
            let off = dot(&row[1..], &m[r + 1..n]);
            *a += m[r] * (row[0] * m[r] + 2.0 * off);
        }
        start += n - r;
    }
    acc
}

/// a . b with four partial sums, so that the loop vectorises (a plain
/// sum of products is one dependent chain of additions).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    let mut acc = [0.0; 4];
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// The local vectors of `Q` jet functionals at a point whose basis jets
/// along x and z are `jx`, `jz` ([`basis_jet`]): m[a + (p + 1) b] =
/// sum over the jet entries k of w[k] d^ox B_a(x) d^oz B_b(z), the weights
/// of the coefficients C_(sx+a, sz+b).
pub(super) fn local_weights<const Q: usize>(
    p: usize,
    jx: &[[f64; MAX_DEGREE + 1]; 3],
    jz: &[[f64; MAX_DEGREE + 1]; 3],
    w: &[JetWeights; Q],
) -> [Local; Q] {
    std::array::from_fn(|q| {
        let mut m = [0.0; MAX_LOCAL];
        for (k, &(ox, oz)) in JET_ORDERS.iter().enumerate() {
            let wk = w[q][k];
            if wk == 0.0 {
                continue;
            }
            for b in 0..=p {
                for a in 0..=p {
                    m[a + (p + 1) * b] += wk * jx[ox][a] * jz[oz][b];
                }
            }
        }
        m
    })
}

/// The stencil of a point at `x` in `b`'s interval, as `bias_aware` tests it.
fn point_stencil(b: &UniformBasis, x: f64) -> [bool; 3] {
    let ([x0, x1], dx) = b.span();
    [-1.0, 0.0, 1.0].map(|a| (x0..=x1).contains(&(x + STENCIL * a * dx)))
}

/// The stencil of the points of segment `s` (away from its knots).
fn cell_stencil(b: &UniformBasis, s: usize) -> [bool; 3] {
    [s >= 2, true, s + 2 < b.segments()]
}

impl PSpline {
    /// The budgets of `Q` functionals at (x, z) from the cell's blocks, or
    /// `None` where the blocks do not apply (see the module).
    pub(super) fn local_errors<const Q: usize>(
        &self,
        x: f64,
        z: f64,
        w: &[JetWeights; Q],
        want: Want,
    ) -> Option<[LocalError; Q]> {
        if self.given.is_some() {
            return None;
        }
        let p = self.bx.degree();
        let n = (p + 1) * (p + 1);
        let (sx, jx) = basis_jet(&self.bx, x);
        let (sz, jz) = basis_jet(&self.bz, z);
        let stencil = [point_stencil(&self.bx, x), point_stencil(&self.bz, z)];
        let cell = self.cell(sx, sz);
        if cell.stencil != stencil {
            return None;
        }
        let ms = local_weights(p, &jx, &jz, w);
        let form = |b: &[f64], wanted: bool| {
            if wanted {
                quadratic(b, n, &ms)
            } else {
                [f64::NAN; Q]
            }
        };
        let s = form(&cell.sandwich, want.sandwich);
        let post = form(&cell.posterior, want.posterior);
        let sh2 = form(&cell.shift2, want.bias);
        let sn2 = form(&cell.shift_noise2, want.bias);
        let sigma2 = self.noise * self.noise;
        Some(std::array::from_fn(|q| LocalError {
            noise: self.noise * s[q].sqrt(),
            posterior: self.noise * post[q].sqrt(),
            bias2_sum: sh2[q] - sigma2 * sn2[q],
            noise2_sum: sigma2 * sn2[q],
            count: cell.count,
        }))
    }

    /// The blocks of cell (sx, sz), built on first use.
    fn cell(&self, sx: usize, sz: usize) -> &Cell {
        let (mx, mz) = (self.bx.segments(), self.bz.segments());
        let cells = self
            .local
            .cells
            .get_or_init(|| (0..mx * mz).map(|_| OnceLock::new()).collect());
        cells[sx + mx * sz].get_or_init(|| self.build_cell(sx, sz))
    }

    /// Δc = T c, the coefficients' shift (kx x kz).
    fn coefficient_shift(&self) -> &DMatrix<f64> {
        self.local.shift.get_or_init(|| {
            let (kx, kz) = (self.bx.len(), self.bz.len());
            match &self.whitening {
                Whitening::Separable { tx, tz } => {
                    let c = DMatrix::from_column_slice(kx, kz, &self.budget.c);
                    tx * c * tz.transpose()
                }
                Whitening::Full { tt } => {
                    let c = nalgebra::DVector::from_column_slice(&self.budget.c);
                    let d = tt.transpose() * c;
                    DMatrix::from_column_slice(kx, kz, d.as_slice())
                }
            }
        })
    }

    fn build_cell(&self, sx: usize, sz: usize) -> Cell {
        let p = self.bx.degree();
        let q = p + 1;
        let n = q * q;
        let stencil = [cell_stencil(&self.bx, sx), cell_stencil(&self.bz, sz)];
        let (ox, oz) = (offsets(sx, stencil[0]), offsets(sz, stencil[1]));
        let b = &self.budget;
        let [sandwich, posterior, shift_noise2] = match &self.whitening {
            Whitening::Separable { tx, tz } => {
                let h = self.x_halves(tx, sx, &ox);
                [
                    (&h.sandwich, &[sz][..]),
                    (&h.posterior, &[sz][..]),
                    (&h.shift_noise2, &oz[..]),
                ]
                .map(|(xd, zs)| separable_block(xd, tz, zs, q))
            }
            Whitening::Full { tt } => {
                let c = self.local.covariances.get_or_init(|| {
                    [&b.s, &b.p, &b.v].map(|d| {
                        let scaled =
                            DMatrix::from_fn(tt.nrows(), tt.ncols(), |k, i| tt[(k, i)] * d[k]);
                        tt.transpose() * scaled
                    })
                });
                let kx = self.bx.len();
                [
                    (&c[0], &[sx][..], &[sz][..]),
                    (&c[1], &[sx], &[sz]),
                    (&c[2], &ox, &oz),
                ]
                .map(|(m, xs, zs)| gathered_block(m, kx, xs, zs, q))
            }
        };
        let dc = self.coefficient_shift();
        let mut shift2 = zero_block(n);
        for &cx in &ox {
            for &cz in &oz {
                let v: Vec<f64> = (0..n).map(|l| dc[(cx + l % q, cz + l / q)]).collect();
                for r in 0..n {
                    for c in r..n {
                        shift2[packed(n, r, c)] += v[r] * v[c];
                    }
                }
            }
        }
        Cell {
            sandwich,
            posterior,
            shift2,
            shift_noise2,
            stencil,
            count: (ox.len() * oz.len()) as f64,
        }
    }

    /// The x halves of segment `sx` of a grid fit (`ox`: its stencil's
    /// columns), built on first use.
    fn x_halves(&self, tx: &DMatrix<f64>, sx: usize, ox: &[usize]) -> &XHalves {
        let halves = self
            .local
            .x_halves
            .get_or_init(|| (0..self.bx.segments()).map(|_| OnceLock::new()).collect());
        halves[sx].get_or_init(|| {
            let q = self.bx.degree() + 1;
            let kz = self.bz.len();
            let b = &self.budget;
            XHalves {
                sandwich: x_half(tx, &[sx], &b.s, q, kz),
                posterior: x_half(tx, &[sx], &b.p, q, kz),
                shift_noise2: x_half(tx, ox, &b.v, q, kz),
            }
        })
    }
}

/// The coefficient offsets of a stencil's included cells around `s`:
/// s - 2, s, s + 2 segments.
fn offsets(s: usize, inc: [bool; 3]) -> Vec<usize> {
    inc.iter()
        .zip([s.wrapping_sub(2), s, s + 2])
        .filter(|(i, _)| **i)
        .map(|(_, o)| o)
        .collect()
}

/// P[(a, a')][l] = sum over cs of T[c + a, l] T[c + a', l] (T k x k).
fn pairs(t: &DMatrix<f64>, cs: &[usize], q: usize) -> Vec<f64> {
    let k = t.ncols();
    let mut v = vec![0.0; q * q * k];
    for &c in cs {
        for a2 in 0..q {
            for a in 0..q {
                let out = &mut v[(a + q * a2) * k..(a + q * a2 + 1) * k];
                for (l, o) in out.iter_mut().enumerate() {
                    *o += t[(c + a, l)] * t[(c + a2, l)];
                }
            }
        }
    }
    v
}

/// XD of [`XHalves`]: the x pairs of `cs` contracted with d over k.
fn x_half(tx: &DMatrix<f64>, cs: &[usize], d: &[f64], q: usize, kz: usize) -> Vec<f64> {
    let kx = tx.ncols();
    let x = pairs(tx, cs, q);
    let mut xd = vec![0.0; q * q * kz];
    for pa in 0..q * q {
        let xr = &x[pa * kx..(pa + 1) * kx];
        for l in 0..kz {
            let dl = &d[kx * l..kx * (l + 1)];
            xd[pa * kz + l] = dot(xr, dl);
        }
    }
    xd
}

/// A grid fit's block: sum_l XD[(a, a')][l] Z[(b, b')][l], Z the z pairs
/// of `zs`.
fn separable_block(xd: &[f64], tz: &DMatrix<f64>, zs: &[usize], q: usize) -> Box<[f64]> {
    let kz = tz.ncols();
    let n = q * q;
    let zp = pairs(tz, zs, q);
    let mut out = zero_block(n);
    for r in 0..n {
        let (a, b) = (r % q, r / q);
        for c in r..n {
            let (a2, b2) = (c % q, c / q);
            let xr = &xd[(a + q * a2) * kz..(a + q * a2 + 1) * kz];
            let zr = &zp[(b + q * b2) * kz..(b + q * b2 + 1) * kz];
            out[packed(n, r, c)] = dot(xr, zr);
        }
    }
    out
}

/// A scattered fit's block: the sum over the cells (cx, cz) in xs x zs of
/// the sub-matrix of the coefficients' covariance `m` (K x K, coefficient
/// index i + kx j) over each cell's local coefficients.
fn gathered_block(m: &DMatrix<f64>, kx: usize, xs: &[usize], zs: &[usize], q: usize) -> Box<[f64]> {
    let n = q * q;
    let mut out = zero_block(n);
    for &cx in xs {
        for &cz in zs {
            let idx: Vec<usize> = (0..n).map(|l| (cx + l % q) + kx * (cz + l / q)).collect();
            for r in 0..n {
                for c in r..n {
                    out[packed(n, r, c)] += m[(idx[r], idx[c])];
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::pspline::{fit_grid, PSplineOptions};

    fn fits() -> Vec<PSpline> {
        let mut rng = crate::numerics::rng::SplitMix64(11);
        let f = |x: f64, z: f64| (4.0 * (x - 0.5 + 0.3 * z * z)).tanh() * (1.0 + z);
        let (xs, zs): (Vec<f64>, Vec<f64>) = (
            (0..41).map(|i| i as f64 / 40.0).collect(),
            (0..26).map(|j| 0.5 * j as f64 / 25.0).collect(),
        );
        let y = DMatrix::from_fn(41, 26, |i, j| f(xs[i], zs[j]) + 0.01 * rng.normal());
        // Degree 7 fills the largest local vector (MAX_LOCAL); its
        // automatic segments leave a basis function without data on this
        // grid, so it gets fewer.
        let mut out: Vec<PSpline> = [(5, None), (3, None), (7, Some([16, 10]))]
            .map(|(degree, segments)| {
                let opt = PSplineOptions {
                    degree,
                    segments,
                    ..Default::default()
                };
                fit_grid(&xs, &zs, &y, &opt).unwrap()
            })
            .into();
        out.push(super::super::fixtures::scattered(&mut rng, 900, f, [8, 6]));
        out
    }

    /// The per-cell blocks give the whitened sums' numbers to rounding, at
    /// points inside, on knots, at the edges and outside the rectangle.
    #[test]
    fn the_cell_blocks_give_the_whitened_sums_numbers() {
        let w = [
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.7, -0.3, 0.0, 0.0, 0.0],
            [0.2, 0.0, 1.0, 0.5, -1.5, 0.25],
        ];
        let all = Want {
            sandwich: true,
            posterior: true,
            bias: true,
        };
        for s in fits() {
            let ([x0, x1], dx) = s.bx.span();
            let ([z0, z1], dz) = s.bz.span();
            let (mut fast, mut total) = (0, 0);
            let mut xs: Vec<f64> = (0..=53)
                .map(|i| x0 - 0.05 + 1.1 * (x1 - x0) * i as f64 / 53.0)
                .collect();
            let mut zs: Vec<f64> = (0..=37)
                .map(|j| z0 - 0.02 + 1.08 * (z1 - z0) * j as f64 / 37.0)
                .collect();
            // Knots, and the knots two segments from each end.
            xs.extend([x0 + 2.0 * dx, x1 - 2.0 * dx, x0 + 5.0 * dx, x0, x1]);
            zs.extend([z0 + 2.0 * dz, z1 - 2.0 * dz, z0 + 3.0 * dz, z0, z1]);
            for &x in &xs {
                for &z in &zs {
                    total += 1;
                    let want = s.bias_aware_by_sums(x, z, &w);
                    let e = s.functional_errors(x, z, &w);
                    let got = s.bias_aware_with_posterior(x, z, &w);
                    fast += usize::from(s.local_errors(x, z, &w, all).is_some());
                    for q in 0..3 {
                        let scale = want[q].total().max(1e-300);
                        let (g, post) = got[q];
                        assert!(
                            (g.noise - want[q].noise).abs() <= 1e-9 * scale,
                            "{x} {z} {q}: {g:?} {:?}",
                            want[q]
                        );
                        assert!(
                            (g.bias - want[q].bias).abs() <= 1e-7 * scale,
                            "{x} {z} {q}: {g:?} {:?}",
                            want[q]
                        );
                        assert!(
                            (post - e[q].posterior).abs() <= 1e-9 * e[q].posterior,
                            "{x} {z} {q}"
                        );
                    }
                }
            }
            // Most points take the blocks: the comparison is not of the
            // sums with themselves.
            assert!(fast * 10 > total * 7, "{fast} of {total}");
        }
    }

    /// With per-node errors the blocks stand aside.
    #[test]
    fn per_node_errors_take_the_whitened_sums() {
        let mut s = fits().remove(1);
        let w = [[0.0, 1.0, 0.0, 0.0, 0.0, 0.0]];
        let all = Want {
            sandwich: true,
            posterior: true,
            bias: true,
        };
        assert!(s.local_errors(0.5, 0.25, &w, all).is_some());
        let xs: Vec<f64> = (0..41).map(|i| i as f64 / 40.0).collect();
        let zs: Vec<f64> = (0..26).map(|j| 0.5 * j as f64 / 25.0).collect();
        let std = DMatrix::from_element(41, 26, 0.02);
        s.use_node_errors(&xs, &zs, &std, 0.0).unwrap();
        assert!(s.local_errors(0.5, 0.25, &w, all).is_none());
    }
}
