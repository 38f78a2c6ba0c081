//! A compiled formula evaluated over [`SpaceParamJet`]s: value, space
//! gradient, parameter derivatives and their mixed derivatives, the numbers
//! of num-dual's nested `DualSVec<DualSVec64<K>, 2>` (what [`Expr::eval`]
//! gives with that type) at a fraction of its cost.
//!
//! Functions of one argument take g, g', g'' at the argument's value from
//! the per-point path's own functions through a scalar second-order dual
//! (`Func::apply`, `special::powf`, as the batched tape does), so their
//! corners are the same; the rare operations of two variable arguments (x^y,
//! atan2, min, max, if) run through num-dual's nested type.

use super::block::{apply_per_point, Unary};
use super::{Expr, Op};
use crate::ad::mixed::SpaceParamJet;
use num_dual::Dual2_64;

/// g, g', g'' of a function of one argument at x.
#[inline]
fn coefficients(u: Unary, x: f64) -> [f64; 3] {
    let d = u.apply(Dual2_64::new(x, 1.0, 0.0));
    [d.re, d.v1, d.v2]
}

impl Expr {
    /// Evaluate at `vars` (one jet per variable, in the bound order): the
    /// same numbers as [`Expr::eval`] with num-dual's nested first-order
    /// dual in space over a first-order dual in K parameters, to rounding.
    #[inline]
    pub fn eval_space_param<const K: usize>(&self, vars: &[SpaceParamJet<K>]) -> SpaceParamJet<K> {
        match self.tape.as_slice() {
            [Op::Const(c)] => return SpaceParamJet::constant(*c),
            [Op::Var(i)] => return vars[*i],
            _ => {}
        }
        let zero = SpaceParamJet::constant(0.0);
        match self.max_stack {
            0..=4 => run(&self.tape, vars, &mut [zero; 4]),
            5..=8 => run(&self.tape, vars, &mut [zero; 8]),
            9..=24 => run(&self.tape, vars, &mut [zero; 24]),
            n => run(&self.tape, vars, &mut vec![zero; n]),
        }
    }
}

fn run<const K: usize>(
    tape: &[Op],
    vars: &[SpaceParamJet<K>],
    stack: &mut [SpaceParamJet<K>],
) -> SpaceParamJet<K> {
    let mut sp = 0usize;
    for op in tape {
        match *op {
            Op::Const(c) => {
                stack[sp] = SpaceParamJet::constant(c);
                sp += 1;
            }
            Op::Var(i) => {
                stack[sp] = vars[i];
                sp += 1;
            }
            Op::Neg => stack[sp - 1] = -stack[sp - 1],
            Op::PowI(n) => {
                let x = stack[sp - 1];
                stack[sp - 1] = x.chain(coefficients(Unary::PowI(n), x.re));
            }
            Op::PowF(c) => {
                let x = stack[sp - 1];
                stack[sp - 1] = x.chain(coefficients(Unary::PowF(c), x.re));
            }
            Op::Call(f) => {
                let x = stack[sp - 1];
                stack[sp - 1] = x.chain(coefficients(Unary::Call(f), x.re));
            }
            Op::Add | Op::Sub | Op::Mul | Op::Div => {
                let b = stack[sp - 1];
                let a = stack[sp - 2];
                sp -= 1;
                stack[sp - 1] = match *op {
                    Op::Add => a + b,
                    Op::Sub => a - b,
                    Op::Mul => a * b,
                    _ => a / b,
                };
            }
            Op::Pow | Op::Atan2 | Op::Min | Op::Max | Op::If => {
                let arity = if matches!(op, Op::If) { 3 } else { 2 };
                sp -= arity - 1;
                let args = &stack[sp - 1..sp - 1 + arity];
                let nested = [
                    args[0].to_nested(),
                    args[1].to_nested(),
                    args[arity - 1].to_nested(),
                ];
                stack[sp - 1] = SpaceParamJet::from_nested(apply_per_point(*op, &nested));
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
}
