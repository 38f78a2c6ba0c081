//! Grid samples with missing nodes (NaN: no sample there) for the separable
//! P-spline fit of [`crate::numerics::pspline::fit_grid`].
//!
//! A missing node has weight 0, so the normal equations lose their tensor
//! product: (Bx^T (W o (Bx C Bz^T)) Bz) + lambda_x Px C Gz + lambda_z Gx C Pz
//! = Bx^T (W o Y) Bz, with W the 0/1 weights and the penalties weighted by
//! the full grid's Gram matrices as in the full fit. They are solved by
//! conjugate gradients preconditioned with the full grid's separable
//! solve, which differs from them by the missing nodes' rank-one terms
//! only, so a few iterations per missing node's neighbourhood suffice and
//! the fit keeps the grid solver's cost.

use crate::error::{Error, Result};
use nalgebra::DMatrix;

/// The missing nodes of a grid of values.
#[derive(Clone, Debug)]
pub struct Missing {
    /// Whether each node holds a sample.
    observed_at: DMatrix<bool>,
    /// (i, j) of every missing node.
    nodes: Vec<(usize, usize)>,
    /// Number of nodes with a sample.
    pub observed: usize,
}

impl Missing {
    /// The NaN nodes of `y`, or `None` when every node holds a finite value.
    /// Infinite values, or no finite value at all, are errors.
    pub fn of(y: &DMatrix<f64>) -> Result<Option<Self>> {
        if y.iter().any(|v| v.is_infinite()) {
            return Err(Error::Invalid(
                "values: an infinite value on the grid (NaN marks a missing sample)".into(),
            ));
        }
        let observed_at = y.map(|v| !v.is_nan());
        let mut nodes = Vec::new();
        for j in 0..y.ncols() {
            for i in 0..y.nrows() {
                if !observed_at[(i, j)] {
                    nodes.push((i, j));
                }
            }
        }
        if nodes.is_empty() {
            return Ok(None);
        }
        let observed = y.len() - nodes.len();
        if observed == 0 {
            return Err(Error::Invalid(
                "values: every node of the grid is missing (NaN)".into(),
            ));
        }
        Ok(Some(Missing {
            observed_at,
            nodes,
            observed,
        }))
    }

    /// Put the mean of the observed values at the missing nodes.
    pub fn fill_mean(&self, y: &mut DMatrix<f64>) {
        let sum: f64 = y.iter().filter(|v| !v.is_nan()).sum();
        let mean = sum / self.observed as f64;
        for &(i, j) in &self.nodes {
            y[(i, j)] = mean;
        }
    }

    /// Put `fitted`'s values at the missing nodes.
    pub fn fill_from(&self, y: &mut DMatrix<f64>, fitted: &DMatrix<f64>) {
        for &(i, j) in &self.nodes {
            y[(i, j)] = fitted[(i, j)];
        }
    }

    /// The residual sum of squares over the observed nodes.
    pub fn rss(&self, y: &DMatrix<f64>, fitted: &DMatrix<f64>) -> f64 {
        y.iter()
            .zip(fitted.iter())
            .zip(self.observed_at.iter())
            .filter(|(_, o)| **o)
            .map(|((a, b), _)| (a - b) * (a - b))
            .sum()
    }

    /// `m` with the missing nodes set to zero (W o m).
    fn weigh(&self, m: &mut DMatrix<f64>) {
        for &(i, j) in &self.nodes {
            m[(i, j)] = 0.0;
        }
    }
}

/// The weighted penalised problem at one smoothing: the bases, the full
/// grid's whitening transforms and shrinkage (the preconditioner), and the
/// difference penalties.
pub struct Penalised<'a> {
    /// Basis matrix along x (grid lines x functions).
    pub bx: &'a DMatrix<f64>,
    /// Basis matrix along z.
    pub bz: &'a DMatrix<f64>,
    /// Tx with Tx^T Gx Tx = I, Tx^T Px Tx = diag(sx).
    pub tx: &'a DMatrix<f64>,
    /// Tz likewise.
    pub tz: &'a DMatrix<f64>,
    /// 1 / (1 + lambda_x sx_i + lambda_z sz_j).
    pub shrink: &'a DMatrix<f64>,
    /// (lambda_x, lambda_z).
    pub lambda: [f64; 2],
    /// Px = Dx^T Dx.
    pub px: DMatrix<f64>,
    /// Pz = Dz^T Dz.
    pub pz: DMatrix<f64>,
}

/// Most conjugate-gradient iterations.
const MAX_ITERATIONS: usize = 2000;

/// Relative size of the preconditioned residual at which the solve stops.
const TOLERANCE: f64 = 1e-13;

fn dot(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    a.iter().zip(b.iter()).map(|(x, y)| x * y).sum()
}

impl Penalised<'_> {
    /// The full grid's normal matrix applied to C, inverted:
    /// Tx ((Tx^T R Tz) o shrink) Tz^T.
    fn precondition(&self, r: &DMatrix<f64>) -> DMatrix<f64> {
        let d = (self.tx.transpose() * r * self.tz).component_mul(self.shrink);
        self.tx * d * self.tz.transpose()
    }

    /// The weighted normal matrix applied to C.
    fn apply(
        &self,
        m: &Missing,
        c: &DMatrix<f64>,
        gx: &DMatrix<f64>,
        gz: &DMatrix<f64>,
    ) -> DMatrix<f64> {
        let mut f = self.bx * c * self.bz.transpose();
        m.weigh(&mut f);
        self.bx.transpose() * f * self.bz
            + &self.px * c * gz * self.lambda[0]
            + gx * c * &self.pz * self.lambda[1]
    }

    /// The coefficients of the fit to the observed nodes of `y` (missing
    /// nodes hold anything finite), by preconditioned conjugate gradients
    /// from `start`.
    pub fn solve(&self, m: &Missing, y: &DMatrix<f64>, start: DMatrix<f64>) -> DMatrix<f64> {
        let gx = self.bx.transpose() * self.bx;
        let gz = self.bz.transpose() * self.bz;
        let mut wy = y.clone();
        m.weigh(&mut wy);
        let b = self.bx.transpose() * wy * self.bz;
        let mut c = start;
        let mut r = &b - self.apply(m, &c, &gx, &gz);
        let mut z = self.precondition(&r);
        let mut p = z.clone();
        let mut rz = dot(&r, &z);
        let scale = dot(&b, &self.precondition(&b)).max(f64::MIN_POSITIVE);
        for _ in 0..MAX_ITERATIONS {
            if rz <= TOLERANCE * TOLERANCE * scale {
                break;
            }
            let ap = self.apply(m, &p, &gx, &gz);
            let alpha = rz / dot(&p, &ap);
            if !alpha.is_finite() {
                break;
            }
            c += &p * alpha;
            r -= &ap * alpha;
            z = self.precondition(&r);
            let rz_next = dot(&r, &z);
            p = &z + &p * (rz_next / rz);
            rz = rz_next;
        }
        c
    }
}
