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

use nalgebra::{Const, RowSVector, SMatrix, U1};
use num_dual::{Derivative, Dual2Vec, DualSVec, DualSVec64};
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

    /// From a value and a gradient in the parameter dual (theta's jet as
    /// the foliations give it).
    pub fn from_parameter_duals(re: DualSVec64<K>, grad: [DualSVec64<K>; 2]) -> Self {
        let d = |y: &DualSVec64<K>| {
            let mut out = [0.0; K];
            out.copy_from_slice(y.eps.unwrap_generic(Const::<K>, U1).as_slice());
            out
        };
        SpaceParamJet {
            re: re.re,
            grad: [grad[0].re, grad[1].re],
            param: d(&re),
            mixed: [d(&grad[0]), d(&grad[1])],
        }
    }

    /// The value and the gradient as parameter duals.
    pub fn to_parameter_duals(self) -> (DualSVec64<K>, [DualSVec64<K>; 2]) {
        let p = |v: f64, d: [f64; K]| DualSVec64::new(v, Derivative::some(d.into()));
        (
            p(self.re, self.param),
            [
                p(self.grad[0], self.mixed[0]),
                p(self.grad[1], self.mixed[1]),
            ],
        )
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

/// A second-order jet in (h, z) with the first derivatives of each of its
/// six parts in K parameters: what a level function omega(h, z; p) needs
/// for theta's jet and its parameter derivatives (theta reads omega's
/// gradient, its gradient omega's Hessian). The same numbers as num-dual's
/// nested `Dual2Vec<DualSVec64<K>, Const<2>>`, in flat arrays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Space2ParamJet<const K: usize> {
    /// f, f_h, f_z, f_hh, f_hz, f_zz.
    pub parts: [f64; 6],
    /// `param[i][j]` = d parts[i] / dp_j.
    pub param: [[f64; K]; 6],
}

/// A value with its K parameter derivatives: one part of a
/// [`Space2ParamJet`], and the number type in which the angle of a level
/// function with free parameters is taken (a first-order dual in the
/// parameters, num-dual's `DualSVec64<K>` without its `Option`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamDual<const K: usize> {
    /// The value.
    pub re: f64,
    /// The derivatives with respect to the parameters.
    pub eps: [f64; K],
}

impl<const K: usize> ParamDual<K> {
    /// c x.
    #[inline]
    pub fn scale(self, c: f64) -> Self {
        ParamDual {
            re: self.re * c,
            eps: self.eps.map(|d| d * c),
        }
    }
}

impl<const K: usize> Add for ParamDual<K> {
    type Output = Self;
    #[inline]
    fn add(self, y: Self) -> Self {
        let mut x = self;
        x.re += y.re;
        for j in 0..K {
            x.eps[j] += y.eps[j];
        }
        x
    }
}

impl<const K: usize> Sub for ParamDual<K> {
    type Output = Self;
    #[inline]
    fn sub(self, y: Self) -> Self {
        let mut x = self;
        x.re -= y.re;
        for j in 0..K {
            x.eps[j] -= y.eps[j];
        }
        x
    }
}

impl<const K: usize> Neg for ParamDual<K> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        self.scale(-1.0)
    }
}

impl<const K: usize> Mul for ParamDual<K> {
    type Output = Self;
    /// The product rule, in the order of num-dual's (a' b + a b').
    #[inline]
    fn mul(self, y: Self) -> Self {
        let mut x = self;
        x.re = self.re * y.re;
        for j in 0..K {
            x.eps[j] = self.eps[j] * y.re + self.re * y.eps[j];
        }
        x
    }
}

impl<const K: usize> Div for ParamDual<K> {
    type Output = Self;
    /// The quotient rule, as num-dual's: (a' b - a b') / b^2.
    #[inline]
    fn div(self, y: Self) -> Self {
        let inv = 1.0 / y.re;
        let inv2 = inv * inv;
        let mut x = self;
        x.re = self.re * inv;
        for j in 0..K {
            x.eps[j] = (self.eps[j] * y.re - self.re * y.eps[j]) * inv2;
        }
        x
    }
}

impl<const K: usize> Space2ParamJet<K> {
    /// A number.
    #[inline]
    pub const fn constant(v: f64) -> Self {
        Space2ParamJet {
            parts: [v, 0.0, 0.0, 0.0, 0.0, 0.0],
            param: [[0.0; K]; 6],
        }
    }

    /// The coordinate number `s` (0 for h, 1 for z) at the value `v`.
    #[inline]
    pub fn coordinate(v: f64, s: usize) -> Self {
        let mut x = Self::constant(v);
        x.parts[1 + s] = 1.0;
        x
    }

    /// The free parameter number `j` at the value `v`.
    #[inline]
    pub fn parameter(v: f64, j: usize) -> Self {
        let mut x = Self::constant(v);
        x.param[0][j] = 1.0;
        x
    }

    /// Part `i` (f, f_h, f_z, f_hh, f_hz, f_zz) with its parameter
    /// derivatives.
    #[inline]
    pub fn part(&self, i: usize) -> ParamDual<K> {
        ParamDual {
            re: self.parts[i],
            eps: self.param[i],
        }
    }

    #[inline]
    fn from_parts(p: [ParamDual<K>; 6]) -> Self {
        Space2ParamJet {
            parts: p.map(|x| x.re),
            param: p.map(|x| x.eps),
        }
    }

    /// c f.
    #[inline]
    pub fn scale(self, c: f64) -> Self {
        let mut x = self;
        for i in 0..6 {
            x.parts[i] *= c;
            for j in 0..K {
                x.param[i][j] *= c;
            }
        }
        x
    }

    /// f + c.
    #[inline]
    pub fn shift(self, c: f64) -> Self {
        let mut x = self;
        x.parts[0] += c;
        x
    }

    /// g(f) by the chain rule, from g and its first three derivatives at
    /// f's value (the parameter derivative of the k-th derivative of g at f
    /// is the (k+1)-th times df/dp): the Hessian is g' f_st + g'' f_s f_t.
    #[inline]
    pub fn chain(self, g: [f64; 4]) -> Self {
        let x0 = self.part(0);
        let gk = |k: usize| ParamDual {
            re: g[k],
            eps: x0.eps.map(|d| g[k + 1] * d),
        };
        let (g1, g2) = (gk(1), gk(2));
        let x = |i: usize| self.part(i);
        Self::from_parts([
            gk(0),
            g1.mul(x(1)),
            g1.mul(x(2)),
            g1.mul(x(3)).add(g2.mul(x(1).mul(x(1)))),
            g1.mul(x(4)).add(g2.mul(x(1).mul(x(2)))),
            g1.mul(x(5)).add(g2.mul(x(2).mul(x(2)))),
        ])
    }

    /// The same numbers as num-dual's nested second-order dual in (h, z)
    /// over a first-order dual in the parameters.
    pub fn to_nested(self) -> Dual2Vec<DualSVec64<K>, Const<2>> {
        let p = |i: usize| DualSVec64::new(self.parts[i], Derivative::some(self.param[i].into()));
        Dual2Vec::new(
            p(0),
            Derivative::some(RowSVector::<DualSVec64<K>, 2>::new(p(1), p(2))),
            Derivative::some(SMatrix::<DualSVec64<K>, 2, 2>::new(p(3), p(4), p(4), p(5))),
        )
    }

    /// From num-dual's nested form (absent derivatives are 0).
    pub fn from_nested(x: Dual2Vec<DualSVec64<K>, Const<2>>) -> Self {
        let g = x.v1.unwrap_generic(U1, Const::<2>);
        let h = x.v2.unwrap_generic(Const::<2>, Const::<2>);
        let all = [x.re, g[0], g[1], h[(0, 0)], h[(0, 1)], h[(1, 1)]];
        let d = |y: &DualSVec64<K>| {
            let mut out = [0.0; K];
            out.copy_from_slice(y.eps.unwrap_generic(Const::<K>, U1).as_slice());
            out
        };
        Space2ParamJet {
            parts: all.map(|y| y.re),
            param: all.map(|y| d(&y)),
        }
    }
}

impl<const K: usize> Add for Space2ParamJet<K> {
    type Output = Self;
    #[inline]
    fn add(self, y: Self) -> Self {
        let mut x = self;
        for i in 0..6 {
            x.parts[i] += y.parts[i];
            for j in 0..K {
                x.param[i][j] += y.param[i][j];
            }
        }
        x
    }
}

impl<const K: usize> Sub for Space2ParamJet<K> {
    type Output = Self;
    #[inline]
    fn sub(self, y: Self) -> Self {
        let mut x = self;
        for i in 0..6 {
            x.parts[i] -= y.parts[i];
            for j in 0..K {
                x.param[i][j] -= y.param[i][j];
            }
        }
        x
    }
}

impl<const K: usize> Neg for Space2ParamJet<K> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        let mut x = self;
        for i in 0..6 {
            x.parts[i] = -x.parts[i];
            for j in 0..K {
                x.param[i][j] = -x.param[i][j];
            }
        }
        x
    }
}

impl<const K: usize> Mul for Space2ParamJet<K> {
    type Output = Self;
    /// The second-order product rule, each part a parameter dual.
    #[inline]
    fn mul(self, y: Self) -> Self {
        let (a, b) = (|i: usize| self.part(i), |i: usize| y.part(i));
        Self::from_parts([
            a(0).mul(b(0)),
            a(1).mul(b(0)).add(a(0).mul(b(1))),
            a(2).mul(b(0)).add(a(0).mul(b(2))),
            a(3).mul(b(0))
                .add(a(1).mul(b(1)))
                .add(a(1).mul(b(1)))
                .add(a(0).mul(b(3))),
            a(4).mul(b(0))
                .add(a(1).mul(b(2)))
                .add(a(2).mul(b(1)))
                .add(a(0).mul(b(4))),
            a(5).mul(b(0))
                .add(a(2).mul(b(2)))
                .add(a(2).mul(b(2)))
                .add(a(0).mul(b(5))),
        ])
    }
}

impl<const K: usize> Div for Space2ParamJet<K> {
    type Output = Self;
    /// a / b = a (1/b), with 1/b by the chain rule.
    #[inline]
    fn div(self, b: Self) -> Self {
        let r = 1.0 / b.parts[0];
        let r2 = r * r;
        self * b.chain([r, -r2, 2.0 * r2 * r, -6.0 * r2 * r2])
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
        let (v, g) = a.to_parameter_duals();
        assert_eq!(SpaceParamJet::from_parameter_duals(v, g), a);
        assert_eq!((v.re, g[1].re), (a.re, a.grad[1]));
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

    fn close2(a: Space2ParamJet<2>, b: Dual2Vec<DualSVec64<2>, Const<2>>) {
        let b = Space2ParamJet::from_nested(b);
        let all = |x: Space2ParamJet<2>| {
            let mut v = x.parts.to_vec();
            v.extend(x.param.iter().flatten());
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
    fn the_flat_second_order_jet_is_the_nested_dual() {
        let a = Space2ParamJet {
            parts: [0.7, 0.3, -1.1, 0.4, -0.2, 0.9],
            param: [
                [2.0, 0.5],
                [0.25, -0.4],
                [1.5, 0.125],
                [0.3, 0.1],
                [-0.7, 0.2],
                [0.05, 1.1],
            ],
        };
        let b = Space2ParamJet {
            parts: [-1.3, 0.9, 0.2, -0.6, 0.35, 0.15],
            param: [
                [-0.6, 1.7],
                [-0.75, 0.3],
                [0.05, -2.0],
                [0.4, 0.6],
                [0.1, -0.3],
                [0.8, 0.2],
            ],
        };
        let (na, nb) = (a.to_nested(), b.to_nested());
        assert_eq!(Space2ParamJet::from_nested(na), a);
        close2(a + b, na + nb);
        close2(a - b, na - nb);
        close2(-a, -na);
        close2(a * b, na * nb);
        close2(a / b, na / nb);
        let e = a.parts[0].exp();
        close2(a.chain([e, e, e, e]), na.exp());
        let (s, c) = a.parts[0].sin_cos();
        close2(a.chain([s, c, -s, -c]), na.sin());
        let h = Space2ParamJet::<2>::coordinate(0.5, 0) * Space2ParamJet::parameter(2.0, 1);
        assert_eq!(h.parts, [1.0, 2.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(h.param[0], [0.0, 0.5]);
        assert_eq!(h.param[1], [0.0, 1.0]);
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
