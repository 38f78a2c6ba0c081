//! Second-order dual numbers stored flat: in two variables ([`FlatDual2`]:
//! the value, the gradient (2) and the upper triangle of the Hessian (3) as
//! six plain numbers) and in three ([`FlatDual3`]: 1 + 3 + 6 numbers, for
//! the Cartesian cross-check of a level set).
//!
//! `num-dual`'s `Dual2SVec64<2>` holds the gradient and the Hessian as
//! `Option`al nalgebra matrices (so that a constant costs nothing), and every
//! operation matches on the options and works on the full symmetric 2 x 2
//! Hessian. Compiled Rust level functions are evaluated at every point with
//! all parts present, so [`FlatDual2`] keeps them as fields: no branches, and
//! the Hessian's lower triangle is not computed twice. It implements
//! `num-dual`'s [`DualNum`] through `num-dual`'s own exported macros (every
//! elementary function is `num-dual`'s chain rule, only the storage differs),
//! so any code generic over [`crate::ad::DualF64`] runs on it unchanged.

use num_dual::{DualNum, DualNumFloat, DualStruct};
// The helper macros num-dual's `impl_dual!` and `impl_second_derivatives!`
// expand to, which must be in scope where they are invoked.
use num_dual::{
    chain_rule, first, forward_binop, impl_add_sub_rem, impl_assign_ops, impl_comparisons,
    impl_derivatives, impl_dual, impl_dual_struct, impl_float_const, impl_from_f,
    impl_from_primitive, impl_inv, impl_iterator, impl_neg, impl_num, impl_scalar_op,
    impl_second_derivatives, impl_signed, impl_zero_one, second, third, zeroth,
};
use num_traits::{FloatConst, FromPrimitive, Inv, Num, One, Signed, Zero};
use std::fmt;
use std::iter::{Product, Sum};
use std::ops::{
    Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Rem, RemAssign, Sub, SubAssign,
};

/// A second-order dual number in two variables (a, b): value `re`, gradient
/// (`d0`, `d1`) = (d/da, d/db) and Hessian (`d00`, `d01`, `d11`) =
/// (d^2/da^2, d^2/da db, d^2/db^2).
///
/// ```
/// use shearfree::ad::flat::FlatDual2;
/// let (a, b) = FlatDual2::seed(5.0, 3.0);
/// let w = a * a * b; // a^2 b
/// assert_eq!((w.re, w.d0, w.d1), (75.0, 30.0, 25.0));
/// assert_eq!((w.d00, w.d01, w.d11), (6.0, 10.0, 0.0));
/// ```
#[derive(Clone, Copy, Debug)]
pub struct FlatDual2<T> {
    /// The value.
    pub re: T,
    /// d/da.
    pub d0: T,
    /// d/db.
    pub d1: T,
    /// d^2/da^2.
    pub d00: T,
    /// d^2/da db.
    pub d01: T,
    /// d^2/db^2.
    pub d11: T,
}

impl<T: DualNum> FlatDual2<T> {
    /// A dual number from its six parts.
    #[inline]
    pub fn new(re: T, d0: T, d1: T, d00: T, d01: T, d11: T) -> Self {
        Self {
            re,
            d0,
            d1,
            d00,
            d01,
            d11,
        }
    }

    /// A constant: the value, every derivative zero.
    #[inline]
    pub fn from_re(re: T) -> Self {
        let z = T::zero();
        Self::new(re, z.clone(), z.clone(), z.clone(), z.clone(), z)
    }

    /// f(self) from f and its first two derivatives at the value (the chain
    /// rule to second order, `num-dual`'s `chain_rule` for `Dual2Vec`).
    #[inline]
    fn chain_rule(&self, f0: T, f1: T, f2: T) -> Self {
        Self::new(
            f0,
            self.d0.clone() * &f1,
            self.d1.clone() * &f1,
            self.d00.clone() * &f1 + self.d0.clone() * &self.d0 * &f2,
            self.d01.clone() * &f1 + self.d0.clone() * &self.d1 * &f2,
            self.d11.clone() * f1 + self.d1.clone() * &self.d1 * f2,
        )
    }
}

impl FlatDual2<f64> {
    /// The two variables seeded at (a, b): a = (a, 1, 0, 0, 0, 0) and
    /// b = (b, 0, 1, 0, 0, 0).
    #[inline]
    pub fn seed(a: f64, b: f64) -> (Self, Self) {
        (
            Self::new(a, 1.0, 0.0, 0.0, 0.0, 0.0),
            Self::new(b, 0.0, 1.0, 0.0, 0.0, 0.0),
        )
    }

    /// The same number as `num-dual`'s `Dual2SVec64<2>` (gradient as a row,
    /// Hessian as the full symmetric matrix).
    #[inline]
    pub fn to_dual2_svec(self) -> num_dual::Dual2SVec64<2> {
        use nalgebra::{Matrix1x2, Matrix2};
        num_dual::Dual2SVec64::new(
            self.re,
            num_dual::Derivative::some(Matrix1x2::new(self.d0, self.d1)),
            num_dual::Derivative::some(Matrix2::new(self.d00, self.d01, self.d01, self.d11)),
        )
    }
}

/* product rule */
impl<T: DualNum> Mul<&FlatDual2<T>> for &FlatDual2<T> {
    type Output = FlatDual2<T>;
    #[inline]
    fn mul(self, o: &FlatDual2<T>) -> FlatDual2<T> {
        let (a, b) = (&self.re, &o.re);
        FlatDual2::new(
            a.clone() * b,
            o.d0.clone() * a + self.d0.clone() * b,
            o.d1.clone() * a + self.d1.clone() * b,
            o.d00.clone() * a
                + self.d0.clone() * &o.d0
                + o.d0.clone() * &self.d0
                + self.d00.clone() * b,
            o.d01.clone() * a
                + self.d0.clone() * &o.d1
                + o.d0.clone() * &self.d1
                + self.d01.clone() * b,
            o.d11.clone() * a
                + self.d1.clone() * &o.d1
                + o.d1.clone() * &self.d1
                + self.d11.clone() * b,
        )
    }
}

/* quotient rule */
impl<T: DualNum> Div<&FlatDual2<T>> for &FlatDual2<T> {
    type Output = FlatDual2<T>;
    #[inline]
    fn div(self, o: &FlatDual2<T>) -> FlatDual2<T> {
        // num-dual's Dual2Vec quotient, entry by entry.
        let inv = o.re.recip();
        let inv2 = inv.clone() * &inv;
        let two_q3 = (T::one() + T::one()) * &self.re * &inv2 * &inv;
        let (a, b) = (&self.re, &o.re);
        let hess = |s2: &T, t2: &T, si: &T, sj: &T, ti: &T, tj: &T| {
            s2.clone() * &inv - (t2.clone() * a + si.clone() * tj + ti.clone() * sj) * &inv2
                + ti.clone() * tj * &two_q3
        };
        FlatDual2::new(
            a.clone() * &inv,
            (self.d0.clone() * b - o.d0.clone() * a) * &inv2,
            (self.d1.clone() * b - o.d1.clone() * a) * &inv2,
            hess(&self.d00, &o.d00, &self.d0, &self.d0, &o.d0, &o.d0),
            hess(&self.d01, &o.d01, &self.d0, &self.d1, &o.d0, &o.d1),
            hess(&self.d11, &o.d11, &self.d1, &self.d1, &o.d1, &o.d1),
        )
    }
}

impl<T: DualNum> fmt::Display for FlatDual2<T> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "{} + [{}, {}]ε + [{}, {}, {}]ε²",
            self.re, self.d0, self.d1, self.d00, self.d01, self.d11
        )
    }
}

impl_second_derivatives!(FlatDual2, [d0, d1, d00, d01, d11]);
impl_dual!(FlatDual2, [d0, d1, d00, d01, d11]);

/// A second-order dual number in three variables (a, b, c): value `re`,
/// gradient (`d0`, `d1`, `d2`) and the Hessian's upper triangle (`d00`,
/// `d01`, `d02`, `d11`, `d12`, `d22`), `dij` = d^2/dx_i dx_j. What a level
/// function is evaluated on for the Cartesian cross-check
/// ([`crate::model::foliation::Foliation::theta_cartesian`]): omega's
/// Cartesian gradient and Hessian in one pass, with the embedding r =
/// sqrt(X^2 + Y^2) differentiated by the same arithmetic.
///
/// ```
/// use shearfree::ad::flat::FlatDual3;
/// let [x, y, z] = FlatDual3::seed([1.0, 2.0, 3.0]);
/// let w = x * y * z;
/// assert_eq!((w.re, w.d0, w.d1, w.d2), (6.0, 6.0, 3.0, 2.0));
/// assert_eq!((w.d00, w.d01, w.d02, w.d12), (0.0, 3.0, 2.0, 1.0));
/// ```
#[derive(Clone, Copy, Debug)]
pub struct FlatDual3<T> {
    /// The value.
    pub re: T,
    /// d/da.
    pub d0: T,
    /// d/db.
    pub d1: T,
    /// d/dc.
    pub d2: T,
    /// d^2/da^2.
    pub d00: T,
    /// d^2/da db.
    pub d01: T,
    /// d^2/da dc.
    pub d02: T,
    /// d^2/db^2.
    pub d11: T,
    /// d^2/db dc.
    pub d12: T,
    /// d^2/dc^2.
    pub d22: T,
}

impl<T: DualNum> FlatDual3<T> {
    /// A dual number from its ten parts: value, gradient, Hessian (upper
    /// triangle, row by row).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn new(re: T, d0: T, d1: T, d2: T, d00: T, d01: T, d02: T, d11: T, d12: T, d22: T) -> Self {
        Self {
            re,
            d0,
            d1,
            d2,
            d00,
            d01,
            d02,
            d11,
            d12,
            d22,
        }
    }

    /// A constant: the value, every derivative zero.
    #[inline]
    pub fn from_re(re: T) -> Self {
        let z = T::zero();
        let z9 = || z.clone();
        Self::new(re, z9(), z9(), z9(), z9(), z9(), z9(), z9(), z9(), z)
    }

    /// The gradient (d0, d1, d2).
    #[inline]
    pub fn gradient(&self) -> [T; 3] {
        [self.d0.clone(), self.d1.clone(), self.d2.clone()]
    }

    /// The full symmetric Hessian, row by row.
    #[inline]
    pub fn hessian(&self) -> [[T; 3]; 3] {
        let (a, b, c) = (self.d01.clone(), self.d02.clone(), self.d12.clone());
        [
            [self.d00.clone(), a.clone(), b.clone()],
            [a, self.d11.clone(), c.clone()],
            [b, c, self.d22.clone()],
        ]
    }

    /// f(self) from f and its first two derivatives at the value (the chain
    /// rule to second order).
    #[inline]
    fn chain_rule(&self, f0: T, f1: T, f2: T) -> Self {
        let h = |dij: &T, di: &T, dj: &T| dij.clone() * &f1 + di.clone() * dj * &f2;
        Self::new(
            f0,
            self.d0.clone() * &f1,
            self.d1.clone() * &f1,
            self.d2.clone() * &f1,
            h(&self.d00, &self.d0, &self.d0),
            h(&self.d01, &self.d0, &self.d1),
            h(&self.d02, &self.d0, &self.d2),
            h(&self.d11, &self.d1, &self.d1),
            h(&self.d12, &self.d1, &self.d2),
            h(&self.d22, &self.d2, &self.d2),
        )
    }
}

impl FlatDual3<f64> {
    /// The three variables seeded at `x`: (x0, 1, 0, 0, 0...), (x1, 0, 1,
    /// 0, ...), (x2, 0, 0, 1, ...).
    #[inline]
    pub fn seed(x: [f64; 3]) -> [Self; 3] {
        std::array::from_fn(|i| {
            let mut v = Self::from_re(x[i]);
            match i {
                0 => v.d0 = 1.0,
                1 => v.d1 = 1.0,
                _ => v.d2 = 1.0,
            }
            v
        })
    }
}

/* product rule */
impl<T: DualNum> Mul<&FlatDual3<T>> for &FlatDual3<T> {
    type Output = FlatDual3<T>;
    // The product rule is a sum of products.
    #[allow(clippy::suspicious_arithmetic_impl)]
    #[inline]
    fn mul(self, o: &FlatDual3<T>) -> FlatDual3<T> {
        let (a, b) = (&self.re, &o.re);
        // (s o)_i = s_i o + s o_i; (s o)_ij = s_ij o + s_i o_j + s_j o_i + s o_ij.
        let g = |si: &T, oi: &T| si.clone() * b + oi.clone() * a;
        let h = |sij: &T, oij: &T, [si, sj]: [&T; 2], [oi, oj]: [&T; 2]| {
            sij.clone() * b + si.clone() * oj + sj.clone() * oi + oij.clone() * a
        };
        let (s, t) = (self, o);
        FlatDual3::new(
            a.clone() * b,
            g(&s.d0, &t.d0),
            g(&s.d1, &t.d1),
            g(&s.d2, &t.d2),
            h(&s.d00, &t.d00, [&s.d0, &s.d0], [&t.d0, &t.d0]),
            h(&s.d01, &t.d01, [&s.d0, &s.d1], [&t.d0, &t.d1]),
            h(&s.d02, &t.d02, [&s.d0, &s.d2], [&t.d0, &t.d2]),
            h(&s.d11, &t.d11, [&s.d1, &s.d1], [&t.d1, &t.d1]),
            h(&s.d12, &t.d12, [&s.d1, &s.d2], [&t.d1, &t.d2]),
            h(&s.d22, &t.d22, [&s.d2, &s.d2], [&t.d2, &t.d2]),
        )
    }
}

/* quotient rule: s (1/o), with 1/o by the chain rule. Written apart from
 * FlatDual2's quotient, so that the Cartesian cross-check, which runs on
 * this type, shares no derivative rule with the 2D fast path it checks. */
impl<T: DualNum> Div<&FlatDual3<T>> for &FlatDual3<T> {
    type Output = FlatDual3<T>;
    #[inline]
    fn div(self, o: &FlatDual3<T>) -> FlatDual3<T> {
        let inv = o.re.recip();
        let inv2 = inv.clone() * &inv;
        let recip = o.chain_rule(
            inv.clone(),
            -inv2.clone(),
            (T::one() + T::one()) * inv2 * inv,
        );
        self * &recip
    }
}

impl<T: DualNum> fmt::Display for FlatDual3<T> {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "{} + [{}, {}, {}]ε + [{}, {}, {}, {}, {}, {}]ε²",
            self.re,
            self.d0,
            self.d1,
            self.d2,
            self.d00,
            self.d01,
            self.d02,
            self.d11,
            self.d12,
            self.d22
        )
    }
}

impl_second_derivatives!(FlatDual3, [d0, d1, d2, d00, d01, d02, d11, d12, d22]);
impl_dual!(FlatDual3, [d0, d1, d2, d00, d01, d02, d11, d12, d22]);

#[cfg(test)]
mod tests {
    use super::FlatDual2;
    use crate::ad::jet::seed2_second;
    use crate::ad::{special, DualF64};
    use num_dual::DualNum;

    /// A composite with every kind of operation the scenes use: products,
    /// quotients, powers, exp/ln, trigonometry and the crate's erfc.
    fn composite<D: DualF64>(a: D, b: D) -> D {
        let q = (a * b + 0.3).exp() / (a * a + 1.0);
        let s = (a - b).sin() * b.sqrt() - (a + 2.0).ln();
        let p = special::powf(a, 2.5) + special::erfc((a - b) / 0.1) * b.powi(3);
        (q + s * p).tanh() + a.powf(-0.4) * b.cos()
    }

    fn assert_close(what: &str, flat: f64, reference: f64) {
        let tol = 8.0 * f64::EPSILON * reference.abs().max(1e-300);
        assert!(
            (flat - reference).abs() <= tol,
            "{what}: flat {flat:e} vs Dual2SVec {reference:e}"
        );
    }

    #[test]
    fn agrees_with_num_dual_dual2_vec_on_a_composite() {
        let mut compared = 0;
        for &(a0, b0) in &[(0.7, 0.4), (1.3, 0.9), (0.2, 1.7), (2.5, 0.05)] {
            let (fa, fb) = FlatDual2::seed(a0, b0);
            let f = composite(fa, fb);
            let (va, vb) = seed2_second(a0, b0);
            let g = composite(va, vb);
            let grad =
                g.v1.unwrap_generic(nalgebra::Const::<1>, nalgebra::Const::<2>);
            let hess =
                g.v2.unwrap_generic(nalgebra::Const::<2>, nalgebra::Const::<2>);
            assert!(f.re.is_finite() && f.d00.is_finite() && f.d11.is_finite());
            assert_close("value", f.re, g.re);
            assert_close("d/da", f.d0, grad[(0, 0)]);
            assert_close("d/db", f.d1, grad[(0, 1)]);
            assert_close("d2/da2", f.d00, hess[(0, 0)]);
            assert_close("d2/dadb", f.d01, hess[(0, 1)]);
            assert_close("d2/dbda", f.d01, hess[(1, 0)]);
            assert_close("d2/db2", f.d11, hess[(1, 1)]);
            // The conversion carries every part over unchanged.
            let back = f.to_dual2_svec();
            assert_eq!(back.re, f.re);
            let bh = back
                .v2
                .unwrap_generic(nalgebra::Const::<2>, nalgebra::Const::<2>);
            assert_eq!((bh[(0, 1)], bh[(1, 0)]), (f.d01, f.d01));
            compared += 1;
        }
        assert_eq!(compared, 4);
    }

    #[test]
    fn the_three_variable_dual_agrees_with_num_dual_dual2_vec_on_a_composite() {
        use super::FlatDual3;
        use nalgebra::Const;
        use num_dual::Dual2SVec64;
        // A function of all three variables, with the embedding's sqrt: each
        // Hessian entry is a different non-zero number.
        fn f3<D: DualF64>(x: [D; 3]) -> D {
            let r = (x[0] * x[0] + x[1] * x[1]).sqrt();
            let q = (x[0] * x[1] * 0.3 + x[2]).exp() / (x[0] * x[0] + x[2] + 1.0);
            q * (x[0] * 0.3 - x[1]).cos()
                + r.sqrt() * special::erfc(r - x[2])
                + special::powf(r, 2.5) * (x[2] + 1.0).ln() / (x[1] * x[1] + 2.0)
        }
        let mut compared = 0;
        for x0 in [
            [0.7, 0.2, 0.4],
            [-1.1, 0.6, 0.9],
            [0.3, -1.5, 1.7],
            [2.0, 0.1, 0.05],
        ] {
            let f = f3(FlatDual3::seed(x0));
            let g = f3::<Dual2SVec64<3>>(std::array::from_fn(|i| {
                Dual2SVec64::from_re(x0[i]).derivative(i)
            }));
            let grad = g.v1.unwrap_generic(Const::<1>, Const::<3>);
            let hess = g.v2.unwrap_generic(Const::<3>, Const::<3>);
            assert_close("value", f.re, g.re);
            // The quotient is s (1/o) here, num-dual's is one formula: the
            // two round differently, so the parts are compared on the scale
            // of the largest gradient or Hessian entry, to 16 ulp of it (on
            // the steep composite of the 2D test both are up to about 30 ulp
            // of that scale off the 40-digit value, by mpmath, so it is not
            // used here); a wrong rule is off by O(1) of a term.
            let (fg, fh) = (f.gradient(), f.hessian());
            let gs = grad.abs().max();
            let hs = hess.abs().max();
            for i in 0..3 {
                let d = (fg[i] - grad[(0, i)]).abs();
                assert!(
                    d <= 16.0 * f64::EPSILON * gs,
                    "d{i}: {} vs {}",
                    fg[i],
                    grad[(0, i)]
                );
                for j in 0..3 {
                    assert!(hess[(i, j)].abs() > 1e-3, "a trivial entry ({i}, {j})");
                    let d = (fh[i][j] - hess[(i, j)]).abs();
                    assert!(
                        d <= 16.0 * f64::EPSILON * hs,
                        "d{i}{j}: {} vs {} ({:.1} ulp of the largest)",
                        fh[i][j],
                        hess[(i, j)],
                        d / (f64::EPSILON * hs)
                    );
                }
            }
            compared += 1;
        }
        assert_eq!(compared, 4);
        // Constants carry no derivative; the parts land where `new` puts them.
        let [a, b, c] = FlatDual3::seed([1.5, -2.0, 0.25]);
        let w = a * b * b * c / (c + 1.0);
        let q = 0.25 / 1.25;
        assert_close("d11", w.d11, 2.0 * 1.5 * q);
        assert_close("d01", w.d01, 2.0 * -2.0 * q);
        assert_close("d12", w.d12, 2.0 * 1.5 * -2.0 / (1.25f64 * 1.25));
        assert_eq!((w.d00, FlatDual3::<f64>::from_re(3.0).d22), (0.0, 0.0));
    }

    #[test]
    fn mixed_derivative_is_the_same_in_either_order_and_matches_the_closed_form() {
        // f(a, b) = a^3 b^2 / (1 + b): d2f/da db = 3 a^2 * d/db(b^2/(1+b)).
        let f = |a: FlatDual2<f64>, b: FlatDual2<f64>| a.powi(3) * b * b / (b + 1.0);
        let (a, b) = FlatDual2::seed(1.2, 0.7);
        let w = f(a, b);
        let (b2, a2) = FlatDual2::seed(0.7, 1.2);
        let swapped = f(a2, b2);
        assert_eq!(
            w.d01, swapped.d01,
            "the mixed part must not depend on the seed order"
        );
        assert_eq!((w.d00, w.d11), (swapped.d11, swapped.d00));
        let exact = 3.0 * 1.2f64.powi(2) * (0.7 * (0.7 + 2.0) / (1.7f64 * 1.7));
        assert!(
            (w.d01 - exact).abs() < 1e-14 * exact.abs(),
            "{} vs {exact}",
            w.d01
        );
        // Constants carry no derivative.
        let c = FlatDual2::from_re(2.0) * a;
        assert_eq!((c.d0, c.d1, c.d00), (2.0, 0.0, 0.0));
        assert_eq!(FlatDual2::<f64>::from_re(3.0).re, 3.0);
    }
}
