//! Uniform B-spline bases, evaluated generically over the dual types so that
//! AD differentiates a fitted spline exactly (its derivatives are those of
//! the piecewise polynomial, not of an interpolation stencil).

use crate::ad::DualF64;

/// Largest supported degree (the fixed-size buffers below hold degree + 1
/// values).
pub const MAX_DEGREE: usize = 7;

/// B-splines of degree `degree` on `[lo, hi]` cut into `segments` equal
/// segments, with the knots continued uniformly beyond both ends (the
/// P-spline basis of Eilers and Marx): `segments + degree` functions, each
/// non-zero on `degree + 1` consecutive segments.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UniformBasis {
    lo: f64,
    step: f64,
    segments: usize,
    degree: usize,
}

impl UniformBasis {
    /// The basis; `lo < hi`, `segments >= 1`, `1 <= degree <= MAX_DEGREE`
    /// (checked by the caller, which knows what the quantities are called).
    pub fn new(lo: f64, hi: f64, segments: usize, degree: usize) -> Self {
        UniformBasis {
            lo,
            step: (hi - lo) / segments as f64,
            segments,
            degree,
        }
    }

    /// Number of basis functions.
    pub fn len(&self) -> usize {
        self.segments + self.degree
    }

    /// Always false: a basis has at least `degree + 1 >= 2` functions.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Polynomial degree.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// Number of segments.
    pub fn segments(&self) -> usize {
        self.segments
    }

    /// The interval [lo, hi] the segments cover, and one segment's width.
    pub fn span(&self) -> ([f64; 2], f64) {
        (
            [self.lo, self.lo + self.step * self.segments as f64],
            self.step,
        )
    }

    /// The `degree + 1` basis functions that are non-zero at `x`, written to
    /// `out[..=degree]`; returns the index of the first. Outside `[lo, hi]`
    /// the end segment's polynomials are continued. Cox-de Boor recursion
    /// (Piegl and Tiller, algorithm A2.2) with uniform knots, where every
    /// denominator is the recursion level itself.
    #[inline]
    #[allow(clippy::needless_range_loop)] // the recursion reads and writes out[r] and out[j]
    pub fn eval<D: DualF64>(&self, x: D, out: &mut [D; MAX_DEGREE + 1]) -> usize {
        let t = (x - self.lo) / self.step;
        let span = t.re().floor().clamp(0.0, (self.segments - 1) as f64);
        let u = t - span;
        let p = self.degree;
        out[0] = D::one();
        for j in 1..=p {
            let mut saved = D::zero();
            let inv = 1.0 / j as f64;
            for r in 0..j {
                let temp = out[r] * inv;
                // right[r + 1] = r + 1 - u, left[j - r] = u + j - r - 1
                out[r] = saved + temp * (-u + (r + 1) as f64);
                saved = temp * (u + (j - r - 1) as f64);
            }
            out[j] = saved;
        }
        span as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual2_64;

    #[test]
    fn partition_of_unity_and_exact_polynomials() {
        let b = UniformBasis::new(-1.0, 2.0, 7, 5);
        let mut v = [0.0; MAX_DEGREE + 1];
        for i in 0..=30 {
            let x = -1.0 + 3.0 * i as f64 / 30.0;
            let s = b.eval(x, &mut v);
            assert!(s + 5 < b.len());
            let sum: f64 = v[..=5].iter().sum();
            assert!((sum - 1.0).abs() < 1e-14, "{x}: {sum}");
            assert!(v[..=5].iter().all(|&w| w >= -1e-15));
        }
        // The derivative of the sum is 0: through AD of the recursion.
        let mut d = [Dual2_64::from_re(0.0); MAX_DEGREE + 1];
        b.eval(Dual2_64::from_re(0.3).derivative(), &mut d);
        let (d1, d2): (f64, f64) = d[..=5]
            .iter()
            .fold((0.0, 0.0), |a, w| (a.0 + w.v1, a.1 + w.v2));
        assert!(d1.abs() < 1e-12 && d2.abs() < 1e-10, "{d1} {d2}");
    }

    #[test]
    fn cubic_basis_matches_the_closed_form() {
        // Uniform cubic B-spline pieces at local u: (1-u)^3/6, (3u^3-6u^2+4)/6, ...
        let b = UniformBasis::new(0.0, 4.0, 4, 3);
        let mut v = [0.0; MAX_DEGREE + 1];
        let s = b.eval(1.25, &mut v);
        let u: f64 = 0.25;
        let want = [
            (1.0 - u).powi(3) / 6.0,
            (3.0 * u.powi(3) - 6.0 * u * u + 4.0) / 6.0,
            (-3.0 * u.powi(3) + 3.0 * u * u + 3.0 * u + 1.0) / 6.0,
            u.powi(3) / 6.0,
        ];
        assert_eq!(s, 1);
        for (a, w) in v[..4].iter().zip(want) {
            assert!((a - w).abs() < 1e-15, "{v:?}");
        }
    }
}
