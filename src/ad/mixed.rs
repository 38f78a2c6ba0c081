//! A first-order jet in the two scene coordinates (h, z) and in K free
//! parameters p, with the mixed derivatives d^2 f / (dx_s dp_j): what the
//! residual's Jacobian needs of the stress on sheets that no parameter moves.
//! eq. (18) is linear in the stress and its gradient, so dR/dp follows from
//! the parameter derivatives of the stress's value (`param`) and of its
//! gradient (`mixed`).
//!
//! num-dual's nested `DualSVec<DualSVec64<K>, 2>` carries the same 3 + 3K
//! numbers; this flat form keeps them in fixed arrays without an `Option`
//! at each level, so that an operation is a few straight loops (the cost of
//! the nested type's generic arithmetic and copies was most of the Jacobian's,
//! docs/performance.md). [`SpaceParamJet::to_nested`] and
//! [`SpaceParamJet::from_nested`] convert, for the rare operations that run
//! through num-dual.

use num_dual::{Derivative, DualSVec, DualSVec64};
use std::ops::{Add, Div, Mul, Neg, Sub};

/// f with df/dh, df/dz, df/dp_j and d^2 f/(dh dp_j), d^2 f/(dz dp_j).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpaceParamJet<const K: usize> {
    /// The value f.
    pub re: f64,
    /// [df/dh, df/dz].
    pub grad: [f64; 2],
    /// df/dp_j.
    pub param: [f64; K],
    /// `mixed[s][j]` = d^2 f / (dx_s dp_j), x = (h, z).
    pub mixed: [[f64; K]; 2],
}

impl<const K: usize> SpaceParamJet<K> {
    /// A number: every derivative 0.
    #[inline]
    pub const fn constant(re: f64) -> Self {
        SpaceParamJet {
            re,
            grad: [0.0; 2],
            param: [0.0; K],
            mixed: [[0.0; K]; 2],
        }
    }

    /// A function of position alone, with its gradient (theta on sheets that
    /// no parameter moves; h with [1, 0], z with [0, 1]).
    #[inline]
    pub const fn with_gradient(re: f64, grad: [f64; 2]) -> Self {
        SpaceParamJet {
            re,
            grad,
            param: [0.0; K],
            mixed: [[0.0; K]; 2],
        }
    }

    /// The free parameter number `j` at the value `re` (dp_j/dp_j = 1).
    #[inline]
    pub fn parameter(re: f64, j: usize) -> Self {
        let mut x = Self::constant(re);
        x.param[j] = 1.0;
        x
    }

    /// c f.
    #[inline]
    pub fn scale(self, c: f64) -> Self {
        let mut x = self;
        x.re *= c;
        x.grad[0] *= c;
        x.grad[1] *= c;
        for j in 0..K {
            x.param[j] *= c;
            x.mixed[0][j] *= c;
            x.mixed[1][j] *= c;
        }
        x
    }

    /// g(f) by the chain rule, from g, g', g'' at f's value: the mixed part
    /// is g' f_sj + g'' f_s f_j.
    #[inline]
    pub fn chain(self, [g0, g1, g2]: [f64; 3]) -> Self {
        let mut x = self;
        x.re = g0;
        for s in 0..2 {
            for j in 0..K {
                x.mixed[s][j] = self.mixed[s][j] * g1 + self.grad[s] * self.param[j] * g2;
            }
            x.grad[s] *= g1;
        }
        for p in x.param.iter_mut() {
            *p *= g1;
        }
        x
    }

    /// The same numbers as num-dual's nested first-order dual in (h, z)
    /// over a first-order dual in the parameters.
    pub fn to_nested(self) -> DualSVec<DualSVec64<K>, 2> {
        let inner = |v: f64, d: [f64; K]| DualSVec64::new(v, Derivative::some(d.into()));
        DualSVec::new(
            inner(self.re, self.param),
            Derivative::some(
                [
                    inner(self.grad[0], self.mixed[0]),
                    inner(self.grad[1], self.mixed[1]),
                ]
                .into(),
            ),
        )
    }

    /// From num-dual's nested form (absent derivatives are 0).
    pub fn from_nested(x: DualSVec<DualSVec64<K>, 2>) -> Self {
        use nalgebra::{Const, U1};
        let params = |d: &DualSVec64<K>| {
            let v = d.eps.unwrap_generic(Const::<K>, U1);
            let mut out = [0.0; K];
            out.copy_from_slice(v.as_slice());
            out
        };
        let g = x.eps.unwrap_generic(Const::<2>, U1);
        SpaceParamJet {
            re: x.re.re,
            grad: [g[0].re, g[1].re],
            param: params(&x.re),
            mixed: [params(&g[0]), params(&g[1])],
        }
    }
}

impl<const K: usize> Add for SpaceParamJet<K> {
    type Output = Self;
    #[inline]
    fn add(self, y: Self) -> Self {
        let mut x = self;
        x.re += y.re;
        x.grad[0] += y.grad[0];
        x.grad[1] += y.grad[1];
        for j in 0..K {
            x.param[j] += y.param[j];
            x.mixed[0][j] += y.mixed[0][j];
            x.mixed[1][j] += y.mixed[1][j];
        }
        x
    }
}

impl<const K: usize> Sub for SpaceParamJet<K> {
    type Output = Self;
    #[inline]
    fn sub(self, y: Self) -> Self {
        let mut x = self;
        x.re -= y.re;
        x.grad[0] -= y.grad[0];
        x.grad[1] -= y.grad[1];
        for j in 0..K {
            x.param[j] -= y.param[j];
            x.mixed[0][j] -= y.mixed[0][j];
            x.mixed[1][j] -= y.mixed[1][j];
        }
        x
    }
}

impl<const K: usize> Neg for SpaceParamJet<K> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        self.scale(-1.0)
    }
}

impl<const K: usize> Add<f64> for SpaceParamJet<K> {
    type Output = Self;
    #[inline]
    fn add(self, c: f64) -> Self {
        let mut x = self;
        x.re += c;
        x
    }
}

impl<const K: usize> Mul for SpaceParamJet<K> {
    type Output = Self;
    /// The product rule, in the order of num-dual's (a' b + a b').
    #[inline]
    fn mul(self, y: Self) -> Self {
        let a = self;
        let mut x = a;
        x.re = a.re * y.re;
        for s in 0..2 {
            x.grad[s] = a.grad[s] * y.re + a.re * y.grad[s];
            for j in 0..K {
                x.mixed[s][j] = a.mixed[s][j] * y.re
                    + a.grad[s] * y.param[j]
                    + (a.param[j] * y.grad[s] + a.re * y.mixed[s][j]);
            }
        }
        for j in 0..K {
            x.param[j] = a.param[j] * y.re + a.re * y.param[j];
        }
        x
    }
}

impl<const K: usize> Div for SpaceParamJet<K> {
    type Output = Self;
    /// a / b = a (1/b), with 1/b by the chain rule.
    #[inline]
    fn div(self, b: Self) -> Self {
        let r = 1.0 / b.re;
        self * b.chain([r, -r * r, 2.0 * r * r * r])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::{DualNum, DualStruct};

    type N = DualSVec<DualSVec64<2>, 2>;

    fn jet(re: f64, g: [f64; 2], p: [f64; 2], m: [[f64; 2]; 2]) -> SpaceParamJet<2> {
        SpaceParamJet {
            re,
            grad: g,
            param: p,
            mixed: m,
        }
    }

    fn close(a: SpaceParamJet<2>, b: N) {
        let b = SpaceParamJet::from_nested(b);
        let all = |x: SpaceParamJet<2>| {
            let mut v = vec![x.re, x.grad[0], x.grad[1]];
            v.extend(x.param);
            v.extend(x.mixed.iter().flatten());
            v
        };
        for (u, v) in all(a).iter().zip(all(b)) {
            assert!(
                (u - v).abs() <= 1e-14 * (1.0 + v.abs()),
                "{a:?} against {b:?}"
            );
        }
    }

    #[test]
    fn the_flat_jet_is_the_nested_dual() {
        let a = jet(0.7, [0.3, -1.1], [2.0, 0.5], [[0.25, -0.4], [1.5, 0.125]]);
        let b = jet(-1.3, [0.9, 0.2], [-0.6, 1.7], [[-0.75, 0.3], [0.05, -2.0]]);
        let (na, nb) = (a.to_nested(), b.to_nested());
        assert_eq!(SpaceParamJet::from_nested(na), a);
        close(a + b, na + nb);
        close(a - b, na - nb);
        close(-a, -na);
        close(a * b, na * nb);
        close(a / b, na / nb);
        close(a.scale(3.5), na * 3.5);
        close(a + 2.0, na + 2.0);
        // exp through the chain rule: g = g' = g'' = e^a.
        let e = a.re.exp();
        close(a.chain([e, e, e]), na.exp());
        // sin: g' = cos, g'' = -sin.
        let (s, c) = a.re.sin_cos();
        close(a.chain([s, c, -s]), na.sin());
    }

    #[test]
    fn seeds_carry_one_derivative_each() {
        let p = SpaceParamJet::<3>::parameter(1.5, 1);
        assert_eq!(p.param, [0.0, 1.0, 0.0]);
        assert_eq!((p.re, p.grad, p.mixed), (1.5, [0.0; 2], [[0.0; 3]; 2]));
        let t = SpaceParamJet::<3>::with_gradient(0.2, [0.5, -0.25]);
        // theta * p: the mixed part is grad theta times dp/dp.
        let m = t * p;
        assert_eq!(m.mixed, [[0.0, 0.5, 0.0], [0.0, -0.25, 0.0]]);
        assert_eq!(m.param, [0.0, 0.2, 0.0]);
        assert_eq!(m.grad, [0.75, -0.375]);
        assert!(SpaceParamJet::<1>::constant(2.0).to_nested().re.re() == 2.0);
    }
}
