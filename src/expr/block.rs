//! Batched evaluation of a compiled formula in two variables (numexpr's
//! design): the tape runs once per block of [`LANES`] points, and every
//! operation is a plain loop over the block in structure-of-arrays form,
//! instead of one dispatch and one copy of a dual number per operation and
//! point.
//!
//! Two orders, as the caller needs them: first derivatives (value and
//! gradient: three components per point, what an angle field needs) and
//! second (value, gradient and the Hessian's three entries: six components,
//! what a level function needs). The components of a block are, in order,
//! `f, f_a, f_b, f_aa, f_ab, f_bb` for the formula's two variables (a, b).
//!
//! * Functions of one argument (sin, erfc, x^c, ...) give their derivative
//!   coefficients f(x0), f'(x0), f''(x0) per point through a scalar dual
//!   number, with the same code as the per-point path (`Func::apply`,
//!   `special::powf`), so that its corners (powers at 0, the error
//!   functions' tails) are the same; the chain rule then runs over the block.
//! * +, -, *, / follow num-dual's own product and quotient rules, term by
//!   term, and a number on either side (`2*x`, `x + 1`) costs no derivative
//!   work.
//! * The rare operations of two variable arguments (x^y, atan2, min, max,
//!   if) run point by point through the per-point path's own functions.
//!
//! Results equal the per-point evaluation ([`Expr::eval`]) to rounding;
//! `tests` compares them.

// The lane loops index several arrays of the block at the same lane; an
// index reads closer to the formulas than zipped iterators.
#![allow(clippy::needless_range_loop)]

use super::{choose, pick, Expr, Func, Op};
use crate::ad::DualF64;
use crate::ad::{special, vmath};
use nalgebra::{Const, RowSVector, SMatrix, U1};
use num_dual::{Derivative, Dual2SVec64, Dual2_64, Dual64, DualSVec64};

/// Points per block: the scratch of a formula of stack depth 8 at second
/// order is 8 x 6 x 64 doubles (24 KiB), inside the L1 cache.
pub const LANES: usize = 64;

type Lanes = [f64; LANES];

/// What a stack entry holds: a number (no per-point data) or a block of
/// jets in its slot.
#[derive(Clone, Copy, Debug)]
enum Kind {
    Num(f64),
    Jet,
}

/// The per-point dual type of each order, for the operations that run point
/// by point: loading and storing the `N` components of one point.
pub(super) trait PointDual<const N: usize>: DualF64 {
    fn load(c: [f64; N]) -> Self;
    fn store(self) -> [f64; N];
    /// f, f', f'' of a function of one argument at x (f'' = 0 at first order).
    fn coefficients(u: Unary, x: f64) -> [f64; 3];
}

impl PointDual<3> for DualSVec64<2> {
    #[inline]
    fn load(c: [f64; 3]) -> Self {
        DualSVec64::new(
            c[0],
            Derivative::some(SMatrix::<f64, 2, 1>::new(c[1], c[2])),
        )
    }
    #[inline]
    fn store(self) -> [f64; 3] {
        let g = self.eps.unwrap_generic(Const::<2>, U1);
        [self.re, g[0], g[1]]
    }
    #[inline]
    fn coefficients(u: Unary, x: f64) -> [f64; 3] {
        if let Unary::PowF(n) = u
            && let Some([f0, f1, _]) = special::powf_derivatives(x, n)
        {
            return [f0, f1, 0.0];
        }
        let d = u.apply(Dual64::new(x, 1.0));
        [d.re, d.eps, 0.0]
    }
}

impl PointDual<6> for Dual2SVec64<2> {
    #[inline]
    fn load(c: [f64; 6]) -> Self {
        Dual2SVec64::new(
            c[0],
            Derivative::some(RowSVector::<f64, 2>::new(c[1], c[2])),
            Derivative::some(SMatrix::<f64, 2, 2>::new(c[3], c[4], c[4], c[5])),
        )
    }
    #[inline]
    fn store(self) -> [f64; 6] {
        let g = self.v1.unwrap_generic(U1, Const::<2>);
        let h = self.v2.unwrap_generic(Const::<2>, Const::<2>);
        [self.re, g[0], g[1], h[(0, 0)], h[(0, 1)], h[(1, 1)]]
    }
    #[inline]
    fn coefficients(u: Unary, x: f64) -> [f64; 3] {
        if let Unary::PowF(n) = u
            && let Some(f) = special::powf_derivatives(x, n)
        {
            return f;
        }
        let d = u.apply(Dual2_64::new(x, 1.0, 0.0));
        [d.re, d.v1, d.v2]
    }
}

/// The operations of one argument.
#[derive(Clone, Copy, Debug)]
pub(super) enum Unary {
    PowI(i32),
    PowF(f64),
    Call(Func),
}

impl Unary {
    #[inline]
    pub(super) fn apply<D: DualF64>(self, x: D) -> D {
        match self {
            Unary::PowI(n) => x.powi(n),
            Unary::PowF(c) => special::powf(x, c),
            Unary::Call(f) => f.apply(x),
        }
    }
}

/// The first- and second-order jets of a formula in two variables over
/// blocks of points: the scratch stack of the batched tape, reused from
/// block to block (allocated once per call, never per point).
pub(super) struct Block<const N: usize> {
    slots: Vec<[Lanes; N]>,
    kinds: Vec<Kind>,
    a: Lanes,
    b: Lanes,
}

impl<const N: usize> Block<N> {
    pub(super) fn new(depth: usize) -> Self {
        Block {
            slots: vec![[[0.0; LANES]; N]; depth.max(1)],
            kinds: vec![Kind::Num(0.0); depth.max(1)],
            a: [0.0; LANES],
            b: [0.0; LANES],
        }
    }
}

/// Evaluate `expr` at up to [`LANES`] points into `out` (one per point),
/// as the per-point dual type `D` of order N.
pub(super) fn eval_points<const N: usize, D: PointDual<N>>(
    expr: &Expr,
    block: &mut Block<N>,
    points: &[[f64; 2]],
    out: &mut [D],
) {
    debug_assert!(points.len() <= LANES && points.len() == out.len());
    let m = points.len();
    if m == 0 {
        return;
    }
    // Unused lanes repeat the first point: every lane holds a valid input,
    // and the loops keep their fixed length.
    for j in 0..LANES {
        let p = points[if j < m { j } else { 0 }];
        block.a[j] = p[0];
        block.b[j] = p[1];
    }
    let Block { slots, kinds, a, b } = block;
    run::<N, D>(&expr.tape, a, b, slots, kinds);
    match kinds[0] {
        Kind::Num(c) => {
            let mut comps = [0.0; N];
            comps[0] = c;
            for o in out.iter_mut() {
                *o = D::load(comps);
            }
        }
        Kind::Jet => {
            let s = &slots[0];
            for (j, o) in out.iter_mut().enumerate() {
                let mut comps = [0.0; N];
                for (k, c) in comps.iter_mut().enumerate() {
                    *c = s[k][j];
                }
                *o = D::load(comps);
            }
        }
    }
}

/// The tape over one block; the result is in `slots[0]` (as `kinds[0]`).
fn run<const N: usize, D: PointDual<N>>(
    tape: &[Op],
    a: &Lanes,
    b: &Lanes,
    slots: &mut [[Lanes; N]],
    kinds: &mut [Kind],
) {
    let mut sp = 0usize;
    for op in tape {
        match *op {
            Op::Const(c) => {
                kinds[sp] = Kind::Num(c);
                sp += 1;
            }
            Op::Var(i) => {
                let s = &mut slots[sp];
                s[0] = if i == 0 { *a } else { *b };
                for (k, comp) in s.iter_mut().enumerate().skip(1) {
                    let unit = (k == 1 && i == 0) || (k == 2 && i == 1);
                    *comp = [if unit { 1.0 } else { 0.0 }; LANES];
                }
                kinds[sp] = Kind::Jet;
                sp += 1;
            }
            Op::Neg => match kinds[sp - 1] {
                Kind::Num(c) => kinds[sp - 1] = Kind::Num(-c),
                Kind::Jet => {
                    for comp in slots[sp - 1].iter_mut() {
                        for x in comp.iter_mut() {
                            *x = -*x;
                        }
                    }
                }
            },
            Op::PowI(2) => {
                if let Kind::Num(c) = kinds[sp - 1] {
                    kinds[sp - 1] = Kind::Num(c.powi(2));
                } else {
                    square(&mut slots[sp - 1]);
                }
            }
            Op::PowI(n) => unary::<N, D>(Unary::PowI(n), &mut slots[sp - 1], &mut kinds[sp - 1]),
            Op::PowF(c) => unary::<N, D>(Unary::PowF(c), &mut slots[sp - 1], &mut kinds[sp - 1]),
            Op::Call(f) => unary::<N, D>(Unary::Call(f), &mut slots[sp - 1], &mut kinds[sp - 1]),
            Op::Add | Op::Sub | Op::Mul | Op::Div => {
                sp -= 1;
                let (lo, hi) = slots.split_at_mut(sp);
                let (x, y) = (&mut lo[sp - 1], &hi[0]);
                kinds[sp - 1] = arithmetic(*op, x, kinds[sp - 1], y, kinds[sp]);
            }
            Op::Pow | Op::Atan2 | Op::Min | Op::Max | Op::If => {
                let arity = if matches!(op, Op::If) { 3 } else { 2 };
                sp -= arity - 1;
                per_point::<N, D>(
                    *op,
                    &mut slots[sp - 1..sp - 1 + arity],
                    &mut kinds[sp - 1..],
                );
            }
        }
    }
}

/// f(x) over the block by the chain rule, from the coefficients f, f', f''
/// at each point.
fn unary<const N: usize, D: PointDual<N>>(u: Unary, s: &mut [Lanes; N], kind: &mut Kind) {
    if let Kind::Num(c) = *kind {
        *kind = Kind::Num(u.apply(c));
        return;
    }
    let mut f = [[0.0; LANES]; 3];
    if matches!(u, Unary::Call(Func::Exp)) {
        exp_coefficients::<N>(&s[0], &mut f);
    } else {
        for j in 0..LANES {
            let c = D::coefficients(u, s[0][j]);
            f[0][j] = c[0];
            f[1][j] = c[1];
            f[2][j] = c[2];
        }
    }
    chain(s, &f);
}

/// e^x's coefficients for the whole block at once (vectorised): every
/// coefficient is e^x. These are the per-point `special::exp`'s numbers in
/// every lane: where e^x is not a normal number `exp_into` gives libm's value
/// and the per-point path num-dual's exp, whose coefficients are all that
/// value too (tested with overflowing, subnormal and vanishing lanes). Kept
/// out of line so that the other functions' blocks in [`unary`] do not pay
/// for it.
#[inline(never)]
fn exp_coefficients<const N: usize>(x: &Lanes, f: &mut [Lanes; 3]) {
    vmath::exp_into(x, &mut f[0]);
    f[1] = f[0];
    if N == 6 {
        f[2] = f[0];
    }
}

/// x -> f(x) with coefficients f = [f, f', f''] per point (num-dual's chain
/// rule: the Hessian is x_ij f' + x_i x_j f'').
#[inline]
fn chain<const N: usize>(s: &mut [Lanes; N], f: &[Lanes; 3]) {
    if N == 6 {
        for j in 0..LANES {
            let (xa, xb) = (s[1][j], s[2][j]);
            s[3][j] = s[3][j] * f[1][j] + xa * xa * f[2][j];
            s[4][j] = s[4][j] * f[1][j] + xa * xb * f[2][j];
            s[5][j] = s[5][j] * f[1][j] + xb * xb * f[2][j];
        }
    }
    for j in 0..LANES {
        s[0][j] = f[0][j];
        s[1][j] *= f[1][j];
        s[2][j] *= f[1][j];
    }
}

/// x^2 by the product rule.
fn square<const N: usize>(s: &mut [Lanes; N]) {
    if N == 6 {
        for j in 0..LANES {
            let (v, xa, xb) = (s[0][j], s[1][j], s[2][j]);
            s[3][j] = s[3][j] * v + xa * xa + xa * xa + s[3][j] * v;
            s[4][j] = s[4][j] * v + xa * xb + xa * xb + s[4][j] * v;
            s[5][j] = s[5][j] * v + xb * xb + xb * xb + s[5][j] * v;
        }
    }
    for j in 0..LANES {
        let v = s[0][j];
        s[1][j] = s[1][j] * v + s[1][j] * v;
        s[2][j] = s[2][j] * v + s[2][j] * v;
        s[0][j] = v * v;
    }
}

/// x op y into x's slot, for +, -, * and /.
fn arithmetic<const N: usize>(
    op: Op,
    x: &mut [Lanes; N],
    kx: Kind,
    y: &[Lanes; N],
    ky: Kind,
) -> Kind {
    match (kx, ky) {
        (Kind::Num(p), Kind::Num(q)) => Kind::Num(match op {
            Op::Add => p + q,
            Op::Sub => p - q,
            Op::Mul => p * q,
            _ => p / q,
        }),
        (Kind::Jet, Kind::Num(c)) => {
            match op {
                Op::Add => x[0].iter_mut().for_each(|v| *v += c),
                Op::Sub => x[0].iter_mut().for_each(|v| *v -= c),
                Op::Mul => x.iter_mut().flatten().for_each(|v| *v *= c),
                _ => {
                    // num-dual: x re/c, x_i c / c^2, x_ij / c
                    let inv = c.recip();
                    let inv2 = inv * inv;
                    x[0].iter_mut().for_each(|v| *v *= inv);
                    x[1..3]
                        .iter_mut()
                        .flatten()
                        .for_each(|v| *v = *v * c * inv2);
                    x[3..].iter_mut().flatten().for_each(|v| *v *= inv);
                }
            }
            Kind::Jet
        }
        (Kind::Num(c), Kind::Jet) => {
            match op {
                Op::Add => {
                    *x = *y;
                    x[0].iter_mut().for_each(|v| *v += c);
                }
                Op::Sub => {
                    for (xk, yk) in x.iter_mut().zip(y) {
                        for (v, w) in xk.iter_mut().zip(yk) {
                            *v = -*w;
                        }
                    }
                    for (v, w) in x[0].iter_mut().zip(&y[0]) {
                        *v = c - *w;
                    }
                }
                Op::Mul => {
                    for (xk, yk) in x.iter_mut().zip(y) {
                        for (v, w) in xk.iter_mut().zip(yk) {
                            *v = *w * c;
                        }
                    }
                }
                _ => divide_number(c, x, y),
            }
            Kind::Jet
        }
        (Kind::Jet, Kind::Jet) => {
            match op {
                Op::Add => add(x, y, 1.0),
                Op::Sub => add(x, y, -1.0),
                Op::Mul => multiply(x, y),
                _ => divide(x, y),
            }
            Kind::Jet
        }
    }
}

fn add<const N: usize>(x: &mut [Lanes; N], y: &[Lanes; N], sign: f64) {
    for (xk, yk) in x.iter_mut().zip(y) {
        for (v, w) in xk.iter_mut().zip(yk) {
            if sign > 0.0 {
                *v += *w;
            } else {
                *v -= *w;
            }
        }
    }
}

/// num-dual's product rule, term by term.
fn multiply<const N: usize>(x: &mut [Lanes; N], y: &[Lanes; N]) {
    if N == 6 {
        for j in 0..LANES {
            let (xv, yv) = (x[0][j], y[0][j]);
            let (xa, xb, ya, yb) = (x[1][j], x[2][j], y[1][j], y[2][j]);
            x[3][j] = y[3][j] * xv + xa * ya + ya * xa + x[3][j] * yv;
            x[4][j] = y[4][j] * xv + xa * yb + ya * xb + x[4][j] * yv;
            x[5][j] = y[5][j] * xv + xb * yb + yb * xb + x[5][j] * yv;
        }
    }
    for j in 0..LANES {
        let (xv, yv) = (x[0][j], y[0][j]);
        x[1][j] = y[1][j] * xv + x[1][j] * yv;
        x[2][j] = y[2][j] * xv + x[2][j] * yv;
        x[0][j] = xv * yv;
    }
}

/// num-dual's quotient rule x / y, term by term.
fn divide<const N: usize>(x: &mut [Lanes; N], y: &[Lanes; N]) {
    for j in 0..LANES {
        let (xv, yv) = (x[0][j], y[0][j]);
        let inv = yv.recip();
        let inv2 = inv * inv;
        let (xa, xb, ya, yb) = (x[1][j], x[2][j], y[1][j], y[2][j]);
        if N == 6 {
            let t = 2.0 * xv * inv2 * inv;
            x[3][j] = x[3][j] * inv - (y[3][j] * xv + xa * ya + ya * xa) * inv2 + ya * ya * t;
            x[4][j] = x[4][j] * inv - (y[4][j] * xv + xa * yb + ya * xb) * inv2 + ya * yb * t;
            x[5][j] = x[5][j] * inv - (y[5][j] * xv + xb * yb + yb * xb) * inv2 + yb * yb * t;
        }
        x[1][j] = (xa * yv - ya * xv) * inv2;
        x[2][j] = (xb * yv - yb * xv) * inv2;
        x[0][j] = xv * inv;
    }
}

/// c / y into x, a number over a jet (num-dual's quotient rule with the
/// numerator's derivatives absent).
fn divide_number<const N: usize>(c: f64, x: &mut [Lanes; N], y: &[Lanes; N]) {
    for j in 0..LANES {
        let yv = y[0][j];
        let inv = yv.recip();
        let inv2 = inv * inv;
        let (ya, yb) = (y[1][j], y[2][j]);
        if N == 6 {
            let t = 2.0 * c * inv2 * inv;
            x[3][j] = -(y[3][j] * c) * inv2 + ya * ya * t;
            x[4][j] = -(y[4][j] * c) * inv2 + ya * yb * t;
            x[5][j] = -(y[5][j] * c) * inv2 + yb * yb * t;
        }
        x[1][j] = -(ya * c) * inv2;
        x[2][j] = -(yb * c) * inv2;
        x[0][j] = c * inv;
    }
}

/// x^y, atan2, min, max and if, point by point with the per-point path's
/// functions; the arguments are in `s` (and `kinds`) in stack order, the
/// result goes to the first.
fn per_point<const N: usize, D: PointDual<N>>(op: Op, s: &mut [[Lanes; N]], kinds: &mut [Kind]) {
    let arity = s.len();
    let arg = |s: &[[Lanes; N]], kinds: &[Kind], i: usize, j: usize| -> D {
        match kinds[i] {
            Kind::Num(c) => D::from(c),
            Kind::Jet => {
                let mut comps = [0.0; N];
                for (k, c) in comps.iter_mut().enumerate() {
                    *c = s[i][k][j];
                }
                D::load(comps)
            }
        }
    };
    if kinds[..arity].iter().all(|k| matches!(k, Kind::Num(_))) {
        let v = apply_per_point(
            op,
            &[
                arg(s, kinds, 0, 0),
                arg(s, kinds, 1, 0),
                arg(s, kinds, arity - 1, 0),
            ],
        );
        kinds[0] = Kind::Num(v.re());
        return;
    }
    for j in 0..LANES {
        let args = [
            arg(s, kinds, 0, j),
            arg(s, kinds, 1, j),
            arg(s, kinds, arity - 1, j),
        ];
        let comps = apply_per_point(op, &args).store();
        for (k, c) in comps.into_iter().enumerate() {
            s[0][k][j] = c;
        }
    }
    kinds[0] = Kind::Jet;
}

#[inline]
pub(super) fn apply_per_point<D: DualF64>(op: Op, args: &[D; 3]) -> D {
    let [a, b, c] = *args;
    match op {
        Op::Pow => a.powd(b),
        Op::Atan2 => special::atan2(a, b),
        Op::Min => pick(a, b, true),
        Op::Max => pick(a, b, false),
        _ => choose(a, b, c),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::Params;
    use crate::numerics::rng::SplitMix64;

    /// Within `tol` relative to `scale` (the largest component at the
    /// point: no floor, so tails of erfc are compared relatively), or both non-finite (where a
    /// derivative diverges the per-point dual may hold an absent Hessian,
    /// the block an explicit 0, so inf against NaN; both mark the point).
    fn close(a: f64, b: f64, scale: f64, tol: f64) -> bool {
        if !a.is_finite() || !b.is_finite() {
            return !a.is_finite() && !b.is_finite();
        }
        (a - b).abs() <= tol * scale
    }

    /// The components of a second-order dual, read without `store` (the
    /// code under test).
    fn parts2(d: &Dual2SVec64<2>) -> [f64; 6] {
        let g = d.v1.unwrap_generic(U1, Const::<2>);
        let h = d.v2.unwrap_generic(Const::<2>, Const::<2>);
        [d.re, g[0], g[1], h[(0, 0)], h[(0, 1)], h[(1, 1)]]
    }

    fn parts1(d: &DualSVec64<2>) -> [f64; 3] {
        let g = d.eps.unwrap_generic(Const::<2>, U1);
        [d.re, g[0], g[1]]
    }

    fn compare(src: &str, points: &[[f64; 2]]) {
        let e = Expr::parse(src, &["r", "z"], &Params::new()).unwrap();
        let mut h = vec![Dual2SVec64::<2>::from_re(0.0); points.len()];
        let mut g = vec![DualSVec64::<2>::from_re(0.0); points.len()];
        e.eval_hessians(points, &mut h);
        e.eval_gradients(points, &mut g);
        for (i, p) in points.iter().enumerate() {
            let one = e.eval(&[
                Dual2SVec64::<2>::from_re(p[0]).derivative(0),
                Dual2SVec64::<2>::from_re(p[1]).derivative(1),
            ]);
            let (a, b) = (parts2(&one), parts2(&h[i]));
            let scale = a
                .iter()
                .filter(|v| v.is_finite())
                .fold(0.0f64, |m, v| m.max(v.abs()));
            for k in 0..6 {
                assert!(
                    close(a[k], b[k], scale, 4.0 * f64::EPSILON),
                    "{src} at {p:?}, component {k}: per point {} batched {}",
                    a[k],
                    b[k]
                );
            }
            let one = e.eval(&[
                DualSVec64::<2>::from_re(p[0]).derivative(0),
                DualSVec64::<2>::from_re(p[1]).derivative(1),
            ]);
            let (a, b) = (parts1(&one), parts1(&g[i]));
            for k in 0..3 {
                assert!(
                    close(a[k], b[k], scale, 4.0 * f64::EPSILON),
                    "{src} at {p:?}, first order, component {k}: per point {} batched {}",
                    a[k],
                    b[k]
                );
            }
        }
    }

    #[test]
    fn the_batched_tape_gives_the_per_point_jets() {
        let mut rng = SplitMix64(7);
        // 200 points: three full blocks and a partial one.
        let mut points: Vec<[f64; 2]> = (0..200)
            .map(|_| [0.05 + 1.5 * rng.unit(), -0.2 + 1.2 * rng.unit()])
            .collect();
        // Corners: z = 0 (powers at 0), r = z, a negative argument.
        points.extend([[0.7, 0.0], [0.3, 0.3], [1.0, -0.5], [0.0, 0.0]]);
        for src in [
            "0.5*erfc((r - 1*(1 - (z/1)^2.5))/(0.08*((z + 0.02)/0.6)^0.4))",
            "-(r - sqrt(z^2 + 1))",
            "2*r - z/3 + 1 - r*z + 4/(1 + r^2) - (z - 2)",
            "r^3 - z^-2 + z^0 + r^1 + z^2.5 + sqrt(z) + z*z*sqrt(z)",
            "exp(-r^2/(0.1 + z)) + ln(r) + log10(r + 2) + tanh(r - z) + erf(z)",
            "sin(r)*cos(z) + tan(0.3*r) + atan(z) + asin(0.5*r - 0.3) + acos(0.2*z)",
            "sinh(z) + cosh(r) + abs(r - z) + heaviside(r - 0.7) + step(z)",
            "atan2(z - 0.4, r - 0.6) + pow(r, z) + r^z",
            "min(r, z) + max(r^2, z) + if(r - z, r^2, -z) + min(2, r) + if(1, z, r)",
            "-(-r) + (-z)^2 + 1/r - r/1 - 3/(r*z + 1)",
            "sqrt(z - 0.3) + ln(z)",
            // Squares of terms with every first and second derivative
            // non-zero (the other formulas square r, z and -z only).
            "(r*z + sin(r) - cos(z))^2 + 2*(exp(r)*z^3)^2",
            // A number on the right of * (the others have it on the left).
            "r*3 - (z*r^2)*0.5 + sin(z)*(-2)",
            // A number over a jet with every second derivative non-zero.
            "2/(1 + z^2 + r^2*z)",
            "(((((r + 1)*(z + 2) + 3)*(r + 4) + 5)*(z + 6) + 7)*(r + 8) + 9)/(1 + (r*(z*(r*(z*(r*(z*(r + 1) + 1) + 1) + 1) + 1) + 1) + 1))",
        ] {
            compare(src, &points);
        }
    }

    /// e^x over a block is `vmath::exp_into`, the per-point path's
    /// `special::exp` is `vmath::exp`: the same bits in the value of any
    /// formula with e^x outermost, in every component of e^r, and the
    /// per-point numbers where e^x overflows or underflows (lanes of the
    /// kernel and of libm in one block).
    #[test]
    fn exp_in_the_batched_tape_is_the_per_point_exp_bit_for_bit() {
        let points: Vec<[f64; 2]> = (0..150)
            .map(|i| [i as f64 / 100.0, 0.3 + (i % 7) as f64 * 0.1])
            .collect();
        let per_point = |e: &Expr, p: &[f64; 2]| {
            parts2(&e.eval(&[
                Dual2SVec64::<2>::from_re(p[0]).derivative(0),
                Dual2SVec64::<2>::from_re(p[1]).derivative(1),
            ]))
        };
        // (formula, c where the formula is e^(r + c) and every component is
        // compared; r - 730 and r - 746 put every lane where e^x is
        // subnormal or 0, beyond the kernel's range.)
        for (src, shift) in [
            ("exp(r)", Some(0.0)),
            ("exp(r - 730)", Some(-730.0)),
            ("exp(r - 746)", Some(-746.0)),
            ("exp(-r^2/(0.1 + z))", None),
            ("exp(800*r - 400)", None),
        ] {
            let e = Expr::parse(src, &["r", "z"], &Params::new()).unwrap();
            let mut h = vec![Dual2SVec64::<2>::from_re(0.0); points.len()];
            e.eval_hessians(&points, &mut h);
            let (mut over, mut under, mut subnormal) = (0, 0, 0);
            for (p, h) in points.iter().zip(&h) {
                let (a, b) = (per_point(&e, p), parts2(h));
                assert_eq!(a[0].to_bits(), b[0].to_bits(), "{src} at {p:?}");
                if let Some(c) = shift {
                    let x = p[0] + c;
                    assert_eq!(b[0].to_bits(), vmath::exp(x).to_bits(), "{src} at {p:?}");
                    let bits = |v: [f64; 6]| v.map(f64::to_bits);
                    assert_eq!(bits(a), bits(b), "{src} at {p:?}");
                }
                over += usize::from(b[0] == f64::INFINITY);
                under += usize::from(b[0] == 0.0);
                subnormal += usize::from(b[0] != 0.0 && !b[0].is_normal() && b[0].is_finite());
            }
            if src == "exp(r - 730)" {
                assert_eq!(subnormal, points.len(), "every lane subnormal");
            }
            if src == "exp(r - 746)" {
                assert!(
                    subnormal > 0 && under > 0,
                    "{subnormal} subnormal, {under} zero"
                );
            }
            if src == "exp(800*r - 400)" {
                // The top end leaves the kernel: e^(800 r - 400) overflows
                // from r = 1.39 on (libm's infinity, from exp_into beyond its kernel),
                // and no lane underflows to 0 (e^-400 is normal).
                assert!(
                    over > 0 && under == 0,
                    "{over} overflowed, {under} underflowed"
                );
            }
        }
    }

    /// Tapes that the parser never emits (it folds constants) still run:
    /// numbers through -, ^2, the arithmetic and the per-point operations,
    /// against the per-point tape.
    #[test]
    fn unfolded_tapes_of_numbers_run_as_numbers() {
        use crate::expr::{Node, Op};
        let tape_of = |tape: Vec<Op>| Expr {
            source: String::new(),
            vars: vec!["r".into(), "z".into()],
            tree: Node::Num(0.0),
            max_stack: super::super::stack_depth(&tape),
            flat: crate::expr::mixed::FlatTape::of(&tape),
            tape,
            unbounded_outer: Vec::new(),
        };
        let pts = [[0.5, 0.25], [0.75, 1.5]];
        for (tape, value) in [
            (vec![Op::Const(3.0), Op::Neg, Op::Var(0), Op::Add], -2.5),
            (vec![Op::Const(3.0), Op::PowI(2), Op::Var(0), Op::Mul], 4.5),
            (
                vec![Op::Const(2.0), Op::Const(3.0), Op::Sub, Op::Var(0), Op::Add],
                -0.5,
            ),
            (
                vec![Op::Const(2.0), Op::Const(4.0), Op::Div, Op::Var(0), Op::Mul],
                0.25,
            ),
            (
                vec![Op::Const(2.0), Op::Const(3.0), Op::Add, Op::Var(0), Op::Add],
                5.5,
            ),
            (
                vec![Op::Const(2.0), Op::Const(3.0), Op::Mul, Op::Var(0), Op::Add],
                6.5,
            ),
            (
                vec![Op::Const(2.0), Op::Const(3.0), Op::Pow, Op::Var(0), Op::Add],
                8.5,
            ),
            (
                vec![
                    Op::Const(1.0),
                    Op::Const(2.0),
                    Op::Const(3.0),
                    Op::If,
                    Op::Var(0),
                    Op::Add,
                ],
                2.5,
            ),
            (
                vec![Op::Const(2.0), Op::Call(Func::Exp), Op::Var(0), Op::Mul],
                0.5 * 2f64.exp(),
            ),
        ] {
            let e = tape_of(tape);
            let mut h = vec![Dual2SVec64::<2>::from_re(0.0); pts.len()];
            e.eval_hessians(&pts, &mut h);
            assert!(
                (h[0].re - value).abs() < 1e-14 * value.abs(),
                "{:?}: {}",
                e.tape,
                h[0].re
            );
            let mut g = vec![DualSVec64::<2>::from_re(0.0); pts.len()];
            e.eval_gradients(&pts, &mut g);
            for (i, p) in pts.iter().enumerate() {
                let one = e.eval(&[
                    DualSVec64::<2>::from_re(p[0]).derivative(0),
                    DualSVec64::<2>::from_re(p[1]).derivative(1),
                ]);
                assert_eq!(parts1(&one), parts1(&g[i]), "{:?}", e.tape);
            }
        }
    }

    #[test]
    fn constants_variables_and_single_points() {
        for src in ["0.4", "r", "z", "2*3"] {
            compare(src, &[[0.5, 0.25], [0.75, 1.5], [1.0, 0.0]]);
        }
        compare("r*z + erfc(r)", &[[0.5, 0.25]]);
        compare("r*z + erfc(r)", &[]);
    }
}
