//! A compiled formula evaluated over the flat jets of `ad::mixed`:
//! [`SpaceParamJet`]s (value, space gradient, parameter derivatives and their
//! mixed derivatives, the numbers of num-dual's nested
//! `DualSVec<DualSVec64<K>, 2>`) and [`Space2ParamJet`]s (the same with the
//! space Hessian: nested `Dual2Vec<DualSVec64<K>, Const<2>>`), what
//! [`Expr::eval`] gives with the nested types, at a fraction of their cost.
//!
//! Functions of one argument take their derivatives at the argument's value
//! from the per-point path's own functions through a scalar dual of the
//! order needed (second for the first jets, third for the second)
//! (`Func::apply`, `special::powf`, as the batched tape does), so their
//! corners are the same; x^y of two variable arguments is exp(y ln x), as
//! num-dual's `powd`; atan2, min, max and if run through num-dual's nested
//! type.

use super::block::{apply_per_point, Unary};
use super::{on_stack, Expr, Func, Op};
use crate::ad::mixed::{Space2ParamJet, SpaceParamJet};
use crate::ad::DualF64;
use nalgebra::Const;
use num_dual::{Dual2Vec, Dual2_64, Dual3_64, DualSVec, DualSVec64};

/// The flat jets a tape runs on: their arithmetic, the chain rule from a
/// function's derivatives at the argument, and num-dual's nested form of
/// the same numbers for the operations of two variable arguments.
trait FlatJet:
    Copy
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::Neg<Output = Self>
{
    type Nested: DualF64;
    fn constant(c: f64) -> Self;
    /// u(self) by the chain rule.
    fn apply(self, u: Unary) -> Self;
    fn to_nested(self) -> Self::Nested;
    fn from_nested(x: Self::Nested) -> Self;
}

impl<const K: usize> FlatJet for SpaceParamJet<K> {
    type Nested = DualSVec<DualSVec64<K>, 2>;
    #[inline]
    fn constant(c: f64) -> Self {
        SpaceParamJet::constant(c)
    }
    #[inline]
    fn apply(self, u: Unary) -> Self {
        // g, g', g'' at the argument.
        let d = u.apply(Dual2_64::new(self.re, 1.0, 0.0));
        self.chain([d.re, d.v1, d.v2])
    }
    fn to_nested(self) -> Self::Nested {
        SpaceParamJet::to_nested(self)
    }
    fn from_nested(x: Self::Nested) -> Self {
        SpaceParamJet::from_nested(x)
    }
}

impl<const K: usize> FlatJet for Space2ParamJet<K> {
    type Nested = Dual2Vec<DualSVec64<K>, Const<2>>;
    #[inline]
    fn constant(c: f64) -> Self {
        Space2ParamJet::constant(c)
    }
    #[inline]
    fn apply(self, u: Unary) -> Self {
        // g and its first three derivatives at the argument.
        let d = u.apply(Dual3_64::new(self.parts[0], 1.0, 0.0, 0.0));
        self.chain([d.re, d.v1, d.v2, d.v3])
    }
    fn to_nested(self) -> Self::Nested {
        Space2ParamJet::to_nested(self)
    }
    fn from_nested(x: Self::Nested) -> Self {
        Space2ParamJet::from_nested(x)
    }
}

impl Expr {
    /// Evaluate at `vars` (one jet per variable, in the bound order): the
    /// same numbers as [`Expr::eval`] with num-dual's nested first-order
    /// dual in space over a first-order dual in K parameters, to rounding.
    #[inline]
    pub fn eval_space_param<const K: usize>(&self, vars: &[SpaceParamJet<K>]) -> SpaceParamJet<K> {
        self.eval_flat(|i| vars[i])
    }

    /// [`Expr::eval_space_param`] with variable `i` given by `var(i)`, made
    /// when the tape reads it (no array of every variable's jet per point).
    #[inline]
    pub(crate) fn eval_space_param_with<const K: usize>(
        &self,
        var: impl Fn(usize) -> SpaceParamJet<K>,
    ) -> SpaceParamJet<K> {
        self.eval_flat(var)
    }

    /// Evaluate at `vars` on second-order space jets with parameter
    /// derivatives: the same numbers as [`Expr::eval`] with num-dual's
    /// nested `Dual2Vec<DualSVec64<K>, Const<2>>`, to rounding (what a level
    /// function with free parameters needs for theta's jet).
    #[inline]
    pub fn eval_space2_param<const K: usize>(
        &self,
        vars: &[Space2ParamJet<K>],
    ) -> Space2ParamJet<K> {
        self.eval_flat(|i| vars[i])
    }

    /// [`Expr::eval_space2_param`] with variable `i` given by `var(i)`.
    #[inline]
    pub(crate) fn eval_space2_param_with<const K: usize>(
        &self,
        var: impl Fn(usize) -> Space2ParamJet<K>,
    ) -> Space2ParamJet<K> {
        self.eval_flat(var)
    }

    #[inline]
    fn eval_flat<J: FlatJet>(&self, var: impl Fn(usize) -> J) -> J {
        match self.tape.as_slice() {
            [Op::Const(c)] => return J::constant(*c),
            [Op::Var(i)] => return var(*i),
            _ => {}
        }
        on_stack(self.max_stack, J::constant(0.0), |stack| {
            run(&self.tape, var, stack)
        })
    }
}

fn run<J: FlatJet>(tape: &[Op], var: impl Fn(usize) -> J, stack: &mut [J]) -> J {
    let mut sp = 0usize;
    for op in tape {
        match *op {
            Op::Const(c) => {
                stack[sp] = J::constant(c);
                sp += 1;
            }
            Op::Var(i) => {
                stack[sp] = var(i);
                sp += 1;
            }
            Op::Neg => stack[sp - 1] = -stack[sp - 1],
            Op::PowI(2) => stack[sp - 1] = stack[sp - 1] * stack[sp - 1],
            Op::PowI(n) => stack[sp - 1] = stack[sp - 1].apply(Unary::PowI(n)),
            Op::PowF(c) => stack[sp - 1] = stack[sp - 1].apply(Unary::PowF(c)),
            Op::Call(f) => stack[sp - 1] = stack[sp - 1].apply(Unary::Call(f)),
            Op::Add | Op::Sub | Op::Mul | Op::Div | Op::Pow => {
                let b = stack[sp - 1];
                let a = stack[sp - 2];
                sp -= 1;
                stack[sp - 1] = match *op {
                    Op::Add => a + b,
                    Op::Sub => a - b,
                    Op::Mul => a * b,
                    Op::Div => a / b,
                    // x^y of two variable arguments as num-dual's powd:
                    // exp(y ln x).
                    _ => (a.apply(Unary::Call(Func::Ln)) * b).apply(Unary::Call(Func::Exp)),
                };
            }
            Op::Atan2 | Op::Min | Op::Max | Op::If => {
                let arity = if matches!(op, Op::If) { 3 } else { 2 };
                sp -= arity - 1;
                let args = &stack[sp - 1..sp - 1 + arity];
                let nested = [
                    args[0].to_nested(),
                    args[1].to_nested(),
                    args[arity - 1].to_nested(),
                ];
                stack[sp - 1] = J::from_nested(apply_per_point(*op, &nested));
            }
        }
    }
    stack[0]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::Params;
    use num_dual::{DualSVec, DualSVec64};

    /// Every formula through both types at points with a space gradient and
    /// parameter derivatives in every variable.
    #[test]
    fn the_flat_evaluation_is_the_nested_one() {
        let names = ["theta", "h", "z", "q", "m"];
        let formulas = [
            "m*(1 - q*theta^2/2)",
            "0.5*erfc((h - 1 + z^2.5)/(q*((z + 0.02)/0.6)^0.4))",
            "exp(-h^2/(0.1 + z))*sin(theta)/cos(q*theta) - sqrt(h)*ln(z)",
            "atan2(z, h)*q + h^q + min(theta, z) - max(h, m) + if(q - 1, m, -m)",
            "tanh(q*h)/(1 + z^3) + abs(theta - 0.1) + z^(-2)",
            "0.4",
            "q",
        ];
        let at = [0.3, 0.9, 0.4, 1.5, 0.45];
        // Each variable with a distinct space gradient and parameter derivatives.
        let general: Vec<SpaceParamJet<2>> = at
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                let i = i as f64;
                SpaceParamJet {
                    re: v,
                    grad: [0.3 + 0.1 * i, -0.2 * i + 0.05],
                    param: [0.1 * i - 0.2, 0.7 - 0.15 * i],
                    mixed: [[0.02 * i, -0.01], [0.03, 0.04 * i - 0.1]],
                }
            })
            .collect();
        // As the Jacobian seeds them: theta and the coordinates without
        // parameter derivatives, the parameters without space ones.
        let seeded: Vec<SpaceParamJet<2>> = vec![
            SpaceParamJet::with_gradient(at[0], [0.5, -0.2]),
            SpaceParamJet::with_gradient(at[1], [1.0, 0.0]),
            SpaceParamJet::with_gradient(at[2], [0.0, 1.0]),
            SpaceParamJet::parameter(at[3], 0),
            SpaceParamJet::parameter(at[4], 1),
        ];
        for flat in [&general, &seeded] {
            check_all(&formulas, &names, flat);
        }
        // x^1.5 at 0: its second derivative diverges, so a second-order
        // number is undefined there (special::powf), in both forms alike.
        let e = Expr::parse("(0.4 - z)^1.5*m", &names, &Params::new()).unwrap();
        let nested: Vec<_> = seeded.iter().map(|x| x.to_nested()).collect();
        assert!(!e.eval_space_param(&seeded).re.is_finite());
        assert!(!SpaceParamJet::from_nested(e.eval(&nested)).re.is_finite());
    }

    fn check_all(formulas: &[&str], names: &[&str], flat: &[SpaceParamJet<2>]) {
        let nested: Vec<DualSVec<DualSVec64<2>, 2>> = flat.iter().map(|x| x.to_nested()).collect();
        for src in formulas {
            let e = Expr::parse(src, names, &Params::new()).unwrap();
            let a = e.eval_space_param(flat);
            let b = SpaceParamJet::from_nested(e.eval(&nested));
            let parts = |x: SpaceParamJet<2>| {
                let mut v = vec![x.re, x.grad[0], x.grad[1]];
                v.extend(x.param);
                v.extend(x.mixed.iter().flatten());
                v
            };
            let scale = parts(b).iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (u, v) in parts(a).iter().zip(parts(b)) {
                assert!((u - v).abs() <= 1e-13 * scale, "{src}: {a:?} against {b:?}");
            }
        }
    }

    /// The second-order jets of level functions with parameters, as
    /// `ParamLevelSet` seeds them and with derivatives in every part.
    #[test]
    fn the_flat_second_order_evaluation_is_the_nested_one() {
        let names = ["r", "z", "a", "w"];
        let formulas = [
            "0.5*erfc((r - 1 + z^a)/(w*((z + 0.02)/0.6)^0.4))",
            "tanh((r - 1 + (z/1.1)^2.5)/w) + exp(-a*r*z)/(1 + r^2)",
            "atan2(z, r)*a + r^a - min(r, z) + max(w, z) + if(a - 1, r, z) + sqrt(r)*ln(z)",
            "0.3",
            "w",
        ];
        let at = [0.95, 0.3, 2.5, 0.08];
        let seeded = [
            Space2ParamJet::<2>::coordinate(at[0], 0),
            Space2ParamJet::coordinate(at[1], 1),
            Space2ParamJet::parameter(at[2], 0),
            Space2ParamJet::parameter(at[3], 1),
        ];
        let general: Vec<Space2ParamJet<2>> = at
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                let i = i as f64;
                let mut x = Space2ParamJet::constant(v);
                for k in 1..6 {
                    x.parts[k] = 0.1 * (k as f64) - 0.05 * i;
                }
                x.param = [
                    [0.1 * i, -0.2],
                    [0.03, 0.02 * i],
                    [0.1, 0.0],
                    [0.0, 0.05 * i],
                    [0.01, 0.02],
                    [-0.03 * i, 0.04],
                ];
                x
            })
            .collect();
        for vars in [&seeded[..], &general[..]] {
            let nested: Vec<_> = vars.iter().map(|x| x.to_nested()).collect();
            for src in formulas {
                let e = Expr::parse(src, &names, &Params::new()).unwrap();
                let a = e.eval_space2_param(vars);
                let b = Space2ParamJet::from_nested(e.eval(&nested));
                let parts = |x: Space2ParamJet<2>| {
                    let mut v = x.parts.to_vec();
                    v.extend(x.param.iter().flatten());
                    v
                };
                let scale = parts(b).iter().fold(0.0f64, |m, v| m.max(v.abs()));
                assert!(scale.is_finite() && scale > 0.0, "{src}");
                for (u, v) in parts(a).iter().zip(parts(b)) {
                    assert!((u - v).abs() <= 1e-13 * scale, "{src}: {a:?} against {b:?}");
                }
            }
        }
    }
}
