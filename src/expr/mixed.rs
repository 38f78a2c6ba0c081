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
use super::{on_stack, stack_delta, Expr, Func, Op};
use crate::ad::mixed::{Space2ParamJet, SpaceParamJet};
use crate::ad::DualF64;
use nalgebra::Const;
use num_dual::{Dual2Vec, Dual2_64, Dual3_64, DualSVec, DualSVec64};

/// One operation of the tape that the flat jets run: the formula's tape
/// with every number that is an operand of +, -, * or / folded into that
/// operation, so that the number's jet is never built and the operation is
/// a scale or a shift of one jet instead of a product of two (`x/RS`,
/// `1 - x`, `RS*x` of a level function are most of its arithmetic).
#[derive(Clone, Copy, Debug, PartialEq)]
enum FlatOp {
    /// An operation of the formula's tape.
    Op(Op),
    /// x (op) c, op one of `Add`, `Sub`, `Mul`, `Div`.
    Right(Op, f64),
    /// c (op) x.
    Left(Op, f64),
}

/// A formula's tape for the flat jets ([`FlatOp`]), its stack depth, and
/// which of the first 64 variables it reads.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct FlatTape {
    ops: Vec<FlatOp>,
    depth: usize,
    reads: u64,
}

impl FlatTape {
    /// The flat tape of `tape`: a number pushed as an operand of +, -, *, /
    /// whose other operand is not a number is folded into the operation.
    pub(super) fn of(tape: &[Op]) -> FlatTape {
        // For each entry of the evaluation stack: the position and value of
        // the `Const` that pushed it, if it is a bare number.
        let mut stack: Vec<Option<(usize, f64)>> = Vec::with_capacity(tape.len());
        let mut ops: Vec<Option<FlatOp>> = tape.iter().map(|o| Some(FlatOp::Op(*o))).collect();
        let mut reads = 0u64;
        for (i, op) in tape.iter().enumerate() {
            match *op {
                Op::Const(c) => stack.push(Some((i, c))),
                Op::Add | Op::Sub | Op::Mul | Op::Div => {
                    let b = stack.pop().flatten();
                    let a = stack.pop().flatten();
                    match (a, b) {
                        (None, Some((j, c))) => {
                            ops[j] = None;
                            ops[i] = Some(FlatOp::Right(*op, c));
                        }
                        (Some((j, c)), None) => {
                            ops[j] = None;
                            ops[i] = Some(FlatOp::Left(*op, c));
                        }
                        _ => {}
                    }
                    stack.push(None);
                }
                _ => {
                    if let Op::Var(v) = *op
                        && v < 64
                    {
                        reads |= 1 << v;
                    }
                    let delta = stack_delta(op);
                    for _ in 0..(1 - delta).max(0) {
                        stack.pop();
                    }
                    stack.push(None);
                }
            }
        }
        let ops: Vec<FlatOp> = ops.into_iter().flatten().collect();
        let (mut sp, mut depth) = (0isize, 1isize);
        for op in &ops {
            if let FlatOp::Op(o) = op {
                sp += stack_delta(o);
            }
            depth = depth.max(sp);
        }
        FlatTape {
            ops,
            depth: depth as usize,
            reads,
        }
    }

    /// Whether the tape reads variable `index` (`None` past the first 64).
    pub(super) fn reads(&self, index: usize) -> Option<bool> {
        (index < 64).then(|| self.reads & (1 << index) != 0)
    }
}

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
    /// c self.
    fn scale(self, c: f64) -> Self;
    /// self + c.
    fn shift(self, c: f64) -> Self;
    /// self / c: the value divided by c (as the per-point path's), the
    /// derivatives scaled by 1/c.
    fn over(self, c: f64) -> Self;
    /// c / self by the chain rule.
    fn under(self, c: f64) -> Self;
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
    fn scale(self, c: f64) -> Self {
        SpaceParamJet::scale(self, c)
    }
    #[inline]
    fn shift(self, c: f64) -> Self {
        self + c
    }
    #[inline]
    fn over(self, c: f64) -> Self {
        let v = self.re / c;
        let mut x = self.scale(1.0 / c);
        x.re = v;
        x
    }
    #[inline]
    fn under(self, c: f64) -> Self {
        let r = 1.0 / self.re;
        let cr2 = c * r * r;
        self.chain([c / self.re, -cr2, 2.0 * cr2 * r])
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
    fn scale(self, c: f64) -> Self {
        Space2ParamJet::scale(self, c)
    }
    #[inline]
    fn shift(self, c: f64) -> Self {
        Space2ParamJet::shift(self, c)
    }
    #[inline]
    fn over(self, c: f64) -> Self {
        let v = self.parts[0] / c;
        let mut x = self.scale(1.0 / c);
        x.parts[0] = v;
        x
    }
    #[inline]
    fn under(self, c: f64) -> Self {
        let r = 1.0 / self.parts[0];
        let cr2 = c * r * r;
        self.chain([c / self.parts[0], -cr2, 2.0 * cr2 * r, -6.0 * cr2 * r * r])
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

    /// [`Expr::eval_space2_param`] at `out.len()` <= [`FLAT_LANES`]
    /// points at once: `var(i, lanes)` writes the jets of variable `i` at
    /// the points into `lanes`, `out[l]` is the formula's at point `l`. Each
    /// operation runs as one loop over the points (numexpr's design, as
    /// `expr::block`), the same numbers as the per-point evaluation bit for
    /// bit. `scratch` is the evaluation stack, grown to the tape's depth on the
    /// first call and reused (no allocation per block).
    pub(crate) fn eval_space2_param_block<const K: usize>(
        &self,
        var: impl Fn(usize, &mut [Space2ParamJet<K>]),
        out: &mut [Space2ParamJet<K>],
        scratch: &mut Vec<[Space2ParamJet<K>; FLAT_LANES]>,
    ) {
        let n = out.len().min(FLAT_LANES);
        match self.tape.as_slice() {
            [Op::Const(c)] => out[..n].fill(Space2ParamJet::constant(*c)),
            [Op::Var(i)] => var(*i, &mut out[..n]),
            _ => {
                let flat = &self.flat;
                if scratch.len() < flat.depth {
                    scratch.resize(flat.depth, [Space2ParamJet::constant(0.0); FLAT_LANES]);
                }
                run_block(&flat.ops, n, var, scratch);
                out[..n].copy_from_slice(&scratch[0][..n]);
            }
        }
    }

    #[inline]
    fn eval_flat<J: FlatJet>(&self, var: impl Fn(usize) -> J) -> J {
        match self.tape.as_slice() {
            [Op::Const(c)] => return J::constant(*c),
            [Op::Var(i)] => return var(*i),
            _ => {}
        }
        let flat = &self.flat;
        on_stack(flat.depth, J::constant(0.0), |stack| {
            run(&flat.ops, var, stack)
        })
    }
}

/// Points per block of [`Expr::eval_space2_param_block`]: a stack of depth
/// 8 of second-order jets with two parameters is 8 x 16 x 144 bytes (18
/// KiB), inside the L1 cache.
pub(crate) const FLAT_LANES: usize = 16;

/// [`run`] over the first `n` lanes of a block: one dispatch per operation.
fn run_block<J: FlatJet>(
    tape: &[FlatOp],
    n: usize,
    var: impl Fn(usize, &mut [J]),
    stack: &mut [[J; FLAT_LANES]],
) {
    let mut sp = 0usize;
    for fop in tape {
        let op = match fop {
            FlatOp::Op(op) => op,
            FlatOp::Right(op, c) => {
                let (x, c) = (&mut stack[sp - 1][..n], *c);
                match op {
                    Op::Add => lanes(x, |x| x.shift(c)),
                    Op::Sub => lanes(x, |x| x.shift(-c)),
                    Op::Mul => lanes(x, |x| x.scale(c)),
                    _ => lanes(x, |x| x.over(c)),
                }
                continue;
            }
            FlatOp::Left(op, c) => {
                let (x, c) = (&mut stack[sp - 1][..n], *c);
                match op {
                    Op::Add => lanes(x, |x| x.shift(c)),
                    Op::Sub => lanes(x, |x| (-x).shift(c)),
                    Op::Mul => lanes(x, |x| x.scale(c)),
                    _ => lanes(x, |x| x.under(c)),
                }
                continue;
            }
        };
        match *op {
            Op::Const(c) => {
                stack[sp][..n].fill(J::constant(c));
                sp += 1;
            }
            Op::Var(i) => {
                var(i, &mut stack[sp][..n]);
                sp += 1;
            }
            Op::Neg | Op::PowI(_) | Op::PowF(_) | Op::Call(_) => {
                let x = &mut stack[sp - 1][..n];
                match *op {
                    Op::Neg => lanes(x, |x| -x),
                    Op::PowI(2) => lanes(x, |x| x * x),
                    Op::PowI(k) => lanes(x, |x| x.apply(Unary::PowI(k))),
                    Op::PowF(c) => lanes(x, |x| x.apply(Unary::PowF(c))),
                    Op::Call(f) => lanes(x, |x| x.apply(Unary::Call(f))),
                    _ => {}
                }
            }
            Op::Add | Op::Sub | Op::Mul | Op::Div | Op::Pow => {
                let (lo, hi) = stack.split_at_mut(sp - 1);
                let (a, b) = (&mut lo[sp - 2][..n], &hi[0][..n]);
                match *op {
                    Op::Add => lanes2(a, b, |a, b| a + b),
                    Op::Sub => lanes2(a, b, |a, b| a - b),
                    Op::Mul => lanes2(a, b, |a, b| a * b),
                    Op::Div => lanes2(a, b, |a, b| a / b),
                    _ => lanes2(a, b, pow),
                }
                sp -= 1;
            }
            Op::Atan2 | Op::Min | Op::Max | Op::If => {
                let arity = if matches!(op, Op::If) { 3 } else { 2 };
                sp -= arity - 1;
                // Lane l of three slots: an index reads closer than zips.
                #[allow(clippy::needless_range_loop)]
                for l in 0..n {
                    let arg = |k: usize| stack[sp - 1 + k.min(arity - 1)][l].to_nested();
                    let nested = [arg(0), arg(1), arg(2)];
                    stack[sp - 1][l] = J::from_nested(apply_per_point(*op, &nested));
                }
            }
        }
    }
}

/// x = f(x) in each lane.
#[inline(always)]
fn lanes<J: Copy>(x: &mut [J], f: impl Fn(J) -> J) {
    for x in x.iter_mut() {
        *x = f(*x);
    }
}

/// a = f(a, b) in each lane.
#[inline(always)]
fn lanes2<J: Copy>(a: &mut [J], b: &[J], f: impl Fn(J, J) -> J) {
    for (a, b) in a.iter_mut().zip(b) {
        *a = f(*a, *b);
    }
}

/// A function of one argument of the tape (`Neg`, `PowI`, `PowF`, `Call`).
#[inline]
fn unary<J: FlatJet>(op: Op, x: J) -> J {
    match op {
        Op::Neg => -x,
        Op::PowI(2) => x * x,
        Op::PowI(n) => x.apply(Unary::PowI(n)),
        Op::PowF(c) => x.apply(Unary::PowF(c)),
        Op::Call(f) => x.apply(Unary::Call(f)),
        _ => x,
    }
}

/// An arithmetic operation of two jets (`Add`, `Sub`, `Mul`, `Div`, `Pow`).
#[inline]
fn binary<J: FlatJet>(op: Op, a: J, b: J) -> J {
    match op {
        Op::Add => a + b,
        Op::Sub => a - b,
        Op::Mul => a * b,
        Op::Div => a / b,
        _ => pow(a, b),
    }
}

/// x^y of two variable arguments as num-dual's powd: exp(y ln x).
#[inline]
fn pow<J: FlatJet>(x: J, y: J) -> J {
    (x.apply(Unary::Call(Func::Ln)) * y).apply(Unary::Call(Func::Exp))
}

fn run<J: FlatJet>(tape: &[FlatOp], var: impl Fn(usize) -> J, stack: &mut [J]) -> J {
    let mut sp = 0usize;
    for fop in tape {
        let op = match fop {
            FlatOp::Op(op) => op,
            FlatOp::Right(op, c) => {
                let x = stack[sp - 1];
                stack[sp - 1] = match op {
                    Op::Add => x.shift(*c),
                    Op::Sub => x.shift(-c),
                    Op::Mul => x.scale(*c),
                    _ => x.over(*c),
                };
                continue;
            }
            FlatOp::Left(op, c) => {
                let x = stack[sp - 1];
                stack[sp - 1] = match op {
                    Op::Add => x.shift(*c),
                    Op::Sub => (-x).shift(*c),
                    Op::Mul => x.scale(*c),
                    _ => x.under(*c),
                };
                continue;
            }
        };
        match *op {
            Op::Const(c) => {
                stack[sp] = J::constant(c);
                sp += 1;
            }
            Op::Var(i) => {
                stack[sp] = var(i);
                sp += 1;
            }
            Op::Neg | Op::PowI(_) | Op::PowF(_) | Op::Call(_) => {
                stack[sp - 1] = unary(*op, stack[sp - 1]);
            }
            Op::Add | Op::Sub | Op::Mul | Op::Div | Op::Pow => {
                let b = stack[sp - 1];
                let a = stack[sp - 2];
                sp -= 1;
                stack[sp - 1] = binary(*op, a, b);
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
            // Numbers on either side of each of + - * / (the folded ones).
            "2.5/(h*q) - 0.7*z/3 + (z - 0.3)*(0.7 - h) + (1.5 + theta) + (m + 2)*4",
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

    /// Each number beside +, -, * or / is folded into its operation, on
    /// either side; numbers elsewhere stay on the tape.
    #[test]
    fn numbers_fold_into_their_operations() {
        let names = ["h", "z"];
        let flat =
            |src: &str| FlatTape::of(&Expr::parse(src, &names, &Params::new()).unwrap().tape);
        let t = flat("0.5*(h - 1)/(2 - z) + 3/h + exp(2)*h^2 + atan2(0.5, z)");
        let folded: Vec<FlatOp> = t
            .ops
            .iter()
            .copied()
            .filter(|o| !matches!(o, FlatOp::Op(_)))
            .collect();
        assert_eq!(
            folded,
            [
                FlatOp::Right(Op::Sub, 1.0),
                FlatOp::Left(Op::Mul, 0.5),
                FlatOp::Left(Op::Sub, 2.0),
                FlatOp::Left(Op::Div, 3.0),
                FlatOp::Left(Op::Mul, 2f64.exp()),
            ]
        );
        // atan2's number stays a number on the stack.
        assert!(t.ops.contains(&FlatOp::Op(Op::Const(0.5))));
        assert_eq!(
            (t.reads(0), t.reads(1), t.reads(2)),
            (Some(true), Some(true), Some(false))
        );
        assert_eq!(t.reads(64), None);
    }

    /// Variables from index 64 on are past the tape's bit set: the tape
    /// still compiles, says nothing of them, and `uses_var` reads the
    /// tape instead.
    #[test]
    fn variables_past_the_first_64_are_read_from_the_tape() {
        let names: Vec<String> = (0..66).map(|i| format!("v{i}")).collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let e = Expr::parse("v63*v64 + v2", &names, &Params::new()).unwrap();
        let t = FlatTape::of(&e.tape);
        assert_eq!(
            (t.reads(63), t.reads(62), t.reads(64)),
            (Some(true), Some(false), None)
        );
        assert!(e.uses_var(64) && e.uses_var(63) && e.uses_var(2));
        assert!(!e.uses_var(65) && !e.uses_var(0));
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
            "2.5/(r*a) - 0.7*z/3 + (z - 0.3)*(0.7 - r) + (1.5 + w) + (a + 2)*4",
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

    /// A block of points gives each point's per-point jet bit for bit, in
    /// full blocks and in a short last one, the scratch (new for each
    /// formula, so that it is exactly the tape's depth) reused between them.
    #[test]
    fn the_block_evaluation_is_the_per_point_one() {
        let names = ["r", "z", "a", "w"];
        let formulas = [
            "(r - 1.2*(1 - (z/1.2)^a))/(w*((z + 0.02)/0.6)^0.4)",
            "atan2(z, r)*a + r^a - min(r, z) + max(w, z) + if(a - 1, r, z) + sqrt(r)*ln(z)",
            "2.5/(r*a) - 0.7*z/3 + (z - 0.3)*(0.7 - r) + (1.5 + w) - -r^2 + r^3",
            // Every number folded on either side of each operation.
            "(r + z)*3 - (z - r)/4 + 2/(r + z) + 3 - 5*(z*w) + (1 - r) + (2 + r*a) - (a - 0.5)",
            // Numbers that stay on the stack, as arguments of two-argument functions.
            "atan2(0.5, z) + min(r, 2) + max(1, z*a) + if(a - 1, 2, r)",
            // Squares of jets with second and mixed parameter derivatives.
            "(r*z - a)^2 + (w*r^a)^2",
            // A two-argument function with the stack full: only its own slots are read.
            "max(r, z)",
            "0.3",
            "w",
            "z",
        ];
        let pts: Vec<[f64; 2]> = (0..FLAT_LANES + 5)
            .map(|i| [0.9 + 0.01 * i as f64, 0.1 + 0.02 * i as f64])
            .collect();
        let p = [
            Space2ParamJet::<2>::parameter(2.5, 0),
            Space2ParamJet::parameter(0.08, 1),
        ];
        let jet = |i: usize, at: [f64; 2]| match i {
            0 | 1 => Space2ParamJet::coordinate(at[i], i),
            _ => p[i - 2],
        };
        // The formulas run every kind of operation of the flat tape.
        let ops: Vec<FlatOp> = formulas
            .iter()
            .flat_map(|src| {
                let e = Expr::parse(src, &names, &Params::new()).unwrap();
                e.flat.ops.clone()
            })
            .collect();
        for op in [Op::Add, Op::Sub, Op::Mul, Op::Div] {
            assert!(
                ops.iter()
                    .any(|o| matches!(o, FlatOp::Right(p, _) if *p == op)),
                "{op:?}"
            );
            assert!(
                ops.iter()
                    .any(|o| matches!(o, FlatOp::Left(p, _) if *p == op)),
                "{op:?}"
            );
        }
        assert!(ops.iter().any(|o| matches!(o, FlatOp::Op(Op::Const(_)))));
        for src in formulas {
            let e = Expr::parse(src, &names, &Params::new()).unwrap();
            let mut scratch = Vec::new();
            let mut out = vec![Space2ParamJet::constant(f64::NAN); pts.len()];
            for (b, o) in pts.chunks(FLAT_LANES).zip(out.chunks_mut(FLAT_LANES)) {
                let var = |i: usize, lanes: &mut [Space2ParamJet<2>]| {
                    for (x, at) in lanes.iter_mut().zip(b) {
                        *x = jet(i, *at);
                    }
                };
                e.eval_space2_param_block(var, o, &mut scratch);
            }
            for (at, o) in pts.iter().zip(&out) {
                let single = e.eval_space2_param_with(|i| jet(i, *at));
                assert_eq!(*o, single, "{src} at {at:?}");
            }
        }
    }
}
