//! The fitted parameters' covariance from the Gauss-Newton matrix, with
//! the undetermined directions found from its singular values, and each
//! parameter's size for the relative tolerances.

use super::*;

pub(super) struct Covariance {
    pub(super) std: Vec<Option<f64>>,
    pub(super) correlation: Vec<Vec<Option<f64>>>,
    pub(super) null: Vec<(Vec<f64>, f64)>,
    pub(super) in_null: Vec<bool>,
}

impl Covariance {
    /// Nothing known (the SVD did not give its vectors).
    pub(super) fn none(k: usize) -> Self {
        Covariance {
            std: vec![None; k],
            correlation: vec![vec![None; k]; k],
            null: vec![(vec![1.0 / (k as f64).sqrt(); k], f64::NAN)],
            in_null: vec![true; k],
        }
    }
}

/// The size of a parameter for [`balance`]'s test of a negligible effect:
/// max(|p|, |start|), else the width of finite bounds, else 1.
pub(super) fn parameter_size(f: &FreeParameter, p: f64) -> f64 {
    let size = p.abs().max(f.start.abs());
    if size > 0.0 {
        size
    } else if (f.upper - f.lower).is_finite() {
        f.upper - f.lower
    } else {
        1.0
    }
}

/// Standard errors, correlations and undetermined directions from the
/// weighted Jacobian `jac` (m x k) and the used sum of squares.
pub(super) fn covariance(jac: &nalgebra::DMatrix<f64>, ssr_used: f64, rank_tol: f64) -> Covariance {
    let (m, k) = jac.shape();
    let norms: Vec<f64> = (0..k).map(|j| jac.column(j).norm()).collect();
    let mut scaled = jac.clone();
    for (j, nj) in norms.iter().enumerate() {
        if *nj > 0.0 {
            scaled.column_mut(j).scale_mut(1.0 / nj);
        }
    }
    // Zero rows up to k, so that the SVD has k singular values (a zero
    // column, a parameter the residual does not see, gives s = 0 with v = e_j).
    let scaled = scaled.resize_vertically(m.max(k), 0.0);
    let mut null = Vec::new();
    let mut in_null = vec![false; k];
    let mut inv_scaled = nalgebra::DMatrix::<f64>::zeros(k, k);
    if k > 0 {
        let svd = scaled.svd(false, true);
        let Some(vt) = svd.v_t else {
            return Covariance::none(k);
        };
        let smax = svd.singular_values.max();
        for (i, s) in svd.singular_values.iter().enumerate() {
            let row: Vec<f64> = vt.row(i).iter().copied().collect();
            if smax > 0.0 && *s > rank_tol * smax {
                // Pseudo-inverse of S^T S on the determined subspace.
                for a in 0..k {
                    for b in 0..k {
                        inv_scaled[(a, b)] += row[a] * row[b] / (s * s);
                    }
                }
            } else {
                for (j, c) in row.iter().enumerate() {
                    in_null[j] |= c.abs() >= 1e-3;
                }
                // In parameter units: dp_j = v_j / |column j| (a column of
                // zeros makes the direction that parameter alone).
                let zero: Vec<usize> = (0..k)
                    .filter(|j| norms[*j] == 0.0 && row[*j].abs() >= 1e-3)
                    .collect();
                let mut dir: Vec<f64> = if zero.is_empty() {
                    (0..k).map(|j| row[j] / norms[j]).collect()
                } else {
                    (0..k)
                        .map(|j| if zero.contains(&j) { row[j] } else { 0.0 })
                        .collect()
                };
                let len = dir.iter().map(|c| c * c).sum::<f64>().sqrt();
                dir.iter_mut().for_each(|c| *c /= len);
                null.push((dir, if smax > 0.0 { s / smax } else { 0.0 }));
            }
        }
    }
    let s2 = (m > k).then(|| ssr_used / (m - k) as f64);
    let std: Vec<Option<f64>> = (0..k)
        .map(|j| {
            let c = inv_scaled[(j, j)];
            match s2 {
                Some(s2) if !in_null[j] && norms[j] > 0.0 => Some((s2 * c).sqrt() / norms[j]),
                _ => None,
            }
        })
        .collect();
    let correlation = (0..k)
        .map(|a| {
            (0..k)
                .map(|b| {
                    if in_null[a] || in_null[b] {
                        return None;
                    }
                    let d = (inv_scaled[(a, a)] * inv_scaled[(b, b)]).sqrt();
                    (d > 0.0).then(|| inv_scaled[(a, b)] / d)
                })
                .collect()
        })
        .collect();
    Covariance {
        std,
        correlation,
        null,
        in_null,
    }
}
