//! A small expression language for formulas given as strings.
//!
//! Grammar (usual precedence, `^` right-associative and binding tighter than
//! unary minus, so `-z^2 = -(z^2)` and `2^-1 = 0.5`):
//!
//! ```text
//! expr    := term (('+' | '-') term)*
//! term    := unary (('*' | '/') unary)*
//! unary   := ('-' | '+') unary | power
//! power   := atom (('^' | '**') unary)?
//! atom    := number | name | name '(' expr (',' expr)* ')' | '(' expr ')'
//! ```
//!
//! Names are the scene's variables (bound when the expression is parsed),
//! named parameters (replaced by their values), and the constant `pi`.
//! Functions: sin cos tan asin acos atan atan2 sinh cosh tanh exp ln log
//! log10 sqrt abs pow erf erfc min max (`ln` and `log` are both the natural
//! log; `min` and `max` take two arguments and the derivatives of the one
//! they pick).
//!
//! A parsed [`Expr`] is compiled to a flat tape with constants folded and is
//! evaluated generically over any `num-dual` number, so forward-mode AD gives
//! its derivatives of every order. Errors point at the offending position.

mod block;
mod mixed;
mod parse;

pub(crate) use mixed::FLAT_LANES;
use parse::*;

use crate::ad::monotone::Monotone;
use crate::ad::special;
use crate::ad::DualF64;
use num_dual::{Dual2SVec64, DualSVec64};
use std::collections::BTreeMap;
use std::fmt;

/// Longest formula accepted, in bytes.
pub const MAX_LEN: usize = 10_000;
/// Deepest nesting of parentheses, calls and unary operators accepted.
pub const MAX_DEPTH: usize = 100;

/// A parse error with the position (0-based character index) it refers to.
#[derive(Clone, Debug, PartialEq)]
pub struct ExprError {
    /// The formula as given.
    pub source: String,
    /// Character index of the offending token.
    pub position: usize,
    /// Length of the offending token in characters (at least 1).
    pub width: usize,
    /// What is wrong.
    pub message: String,
    /// The name that is not known here, when that is the error (so that a
    /// front end can say how to give it a value).
    pub unknown: Option<String>,
}

impl fmt::Display for ExprError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let shown: String = self.source.chars().take(200).collect();
        write!(
            f,
            "{} at column {} of the formula\n  {}\n  {}{}",
            self.message,
            self.position + 1,
            shown,
            " ".repeat(self.position.min(200)),
            "^".repeat(self.width.clamp(1, 40))
        )
    }
}

impl std::error::Error for ExprError {}

/// Functions of one argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Func {
    /// sine
    Sin,
    /// cosine
    Cos,
    /// tangent
    Tan,
    /// arcsine
    Asin,
    /// arccosine
    Acos,
    /// arctangent
    Atan,
    /// hyperbolic sine
    Sinh,
    /// hyperbolic cosine
    Cosh,
    /// hyperbolic tangent
    Tanh,
    /// exponential
    Exp,
    /// natural logarithm (`ln` and `log`)
    Ln,
    /// base-10 logarithm
    Log10,
    /// square root
    Sqrt,
    /// absolute value
    Abs,
    /// error function
    Erf,
    /// complementary error function
    Erfc,
    /// the unit step: 0 for x < 0, 1/2 at 0, 1 for x > 0 (numpy's
    /// `heaviside(x, 0.5)`); its derivatives are 0 (the delta at the jump
    /// is not represented)
    Heaviside,
}

impl Func {
    fn from_name(name: &str) -> Option<Func> {
        Some(match name {
            "sin" => Func::Sin,
            "cos" => Func::Cos,
            "tan" => Func::Tan,
            "asin" => Func::Asin,
            "acos" => Func::Acos,
            "atan" => Func::Atan,
            "sinh" => Func::Sinh,
            "cosh" => Func::Cosh,
            "tanh" => Func::Tanh,
            "exp" => Func::Exp,
            "ln" | "log" => Func::Ln,
            "log10" => Func::Log10,
            "sqrt" => Func::Sqrt,
            "abs" => Func::Abs,
            "erf" => Func::Erf,
            "erfc" => Func::Erfc,
            "heaviside" | "step" => Func::Heaviside,
            _ => return None,
        })
    }

    /// The function as a strictly monotone one of the whole real line, if it
    /// is one ([`Monotone`]: what [`Expr::level_core`] may strip).
    fn monotone(self) -> Option<Monotone> {
        Some(match self {
            Func::Erfc => Monotone::Erfc,
            Func::Erf => Monotone::Erf,
            Func::Tanh => Monotone::Tanh,
            Func::Exp => Monotone::Exp,
            Func::Atan => Monotone::Atan,
            Func::Sinh => Monotone::Sinh,
            _ => return None,
        })
    }

    #[inline]
    fn apply<D: DualF64>(self, x: D) -> D {
        match self {
            Func::Sin => x.sin(),
            Func::Cos => x.cos(),
            Func::Tan => x.tan(),
            Func::Asin => x.asin(),
            Func::Acos => x.acos(),
            Func::Atan => x.atan(),
            Func::Sinh => x.sinh(),
            Func::Cosh => x.cosh(),
            Func::Tanh => x.tanh(),
            Func::Exp => special::exp(x),
            Func::Ln => x.ln(),
            Func::Log10 => x.log10(),
            Func::Sqrt => x.sqrt(),
            Func::Abs => x.abs(),
            Func::Erf => special::erf(x),
            Func::Erfc => special::erfc(x),
            Func::Heaviside => D::from(step(x.re())),
        }
    }
}

const FUNCTION_NAMES: &str =
    "sin cos tan asin acos atan atan2 sinh cosh tanh exp ln log log10 sqrt abs pow erf erfc min max heaviside step if";

/// The unit step of a number: 0 below 0, 1/2 at 0, 1 above; NaN stays NaN.
fn step(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        0.0
    } else if x == 0.0 {
        0.5
    } else {
        f64::NAN
    }
}

/// `if(c, a, b)` of any dual type: a where c > 0, b where c <= 0, NaN where
/// c is NaN; the derivatives are those of the branch taken (c's do not
/// enter: the jump at c = 0 is not represented).
#[inline]
fn choose<D: DualF64>(c: D, a: D, b: D) -> D {
    let x = c.re();
    if x.is_nan() {
        c + a + b
    } else if x > 0.0 {
        a
    } else {
        b
    }
}

/// Binary operators of the syntax tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `^`, `**` or `pow(a, b)`
    Pow,
    /// `atan2(y, x)`
    Atan2,
    /// `min(a, b)`: the smaller, with its derivatives (one-sided where a = b)
    Min,
    /// `max(a, b)`
    Max,
}

/// The syntax tree of a formula, with parameters already replaced by numbers.
#[derive(Clone, Debug, PartialEq)]
pub enum Node {
    /// A number (literal, parameter or folded constant).
    Num(f64),
    /// The variable with this index in the binding list.
    Var(usize),
    /// Unary minus.
    Neg(Box<Node>),
    /// A binary operation.
    Bin(BinOp, Box<Node>, Box<Node>),
    /// A function of one argument.
    Call(Func, Box<Node>),
    /// `if(c, a, b)`: a where c > 0, else b.
    If(Box<Node>, Box<Node>, Box<Node>),
}

impl Node {
    fn is_const(&self) -> Option<f64> {
        match self {
            Node::Num(v) => Some(*v),
            _ => None,
        }
    }

    /// Fold constant subtrees into numbers.
    fn fold(self) -> Node {
        match self {
            Node::Neg(a) => {
                let a = a.fold();
                match a.is_const() {
                    Some(v) => Node::Num(-v),
                    None => Node::Neg(Box::new(a)),
                }
            }
            Node::Bin(op, a, b) => {
                let (a, b) = (a.fold(), b.fold());
                match (op, a.is_const(), b.is_const()) {
                    (_, Some(x), Some(y)) => Node::Num(eval_bin(op, x, y)),
                    // Identities that are exact in IEEE arithmetic, values
                    // and derivatives alike (x + 0 only turns -0 into +0):
                    // `1*(...)`, `(z/1)` and `+ 0` cost nothing per point.
                    (BinOp::Mul | BinOp::Div, _, Some(1.0)) => a,
                    (BinOp::Mul, Some(1.0), _) => b,
                    (BinOp::Add | BinOp::Sub, _, Some(0.0)) => a,
                    (BinOp::Add, Some(0.0), _) => b,
                    _ => Node::Bin(op, Box::new(a), Box::new(b)),
                }
            }
            Node::Call(f, a) => {
                let a = a.fold();
                match a.is_const() {
                    Some(x) => Node::Num(f.apply(x)),
                    None => Node::Call(f, Box::new(a)),
                }
            }
            Node::If(c, a, b) => {
                let (c, a, b) = (c.fold(), a.fold(), b.fold());
                match (c.is_const(), a.is_const(), b.is_const()) {
                    (Some(x), Some(y), Some(z)) => Node::Num(choose(x, y, z)),
                    (Some(x), ..) if x > 0.0 => a,
                    (Some(x), ..) if x <= 0.0 => b,
                    _ => Node::If(Box::new(c), Box::new(a), Box::new(b)),
                }
            }
            n => n,
        }
    }
}

fn eval_bin(op: BinOp, x: f64, y: f64) -> f64 {
    match op {
        BinOp::Add => x + y,
        BinOp::Sub => x - y,
        BinOp::Mul => x * y,
        BinOp::Div => x / y,
        BinOp::Pow => x.powf(y),
        BinOp::Atan2 => x.atan2(y),
        BinOp::Min => pick(x, y, true),
        BinOp::Max => pick(x, y, false),
    }
}

/// min (`smaller`) or max of two numbers of any dual type, by their values;
/// a NaN in either gives NaN (never the other argument).
#[inline]
fn pick<D: DualF64>(a: D, b: D, smaller: bool) -> D {
    let (x, y) = (a.re(), b.re());
    if x.is_nan() || y.is_nan() {
        a + b
    } else if (x <= y) == smaller {
        a
    } else {
        b
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Op {
    Const(f64),
    Var(usize),
    Neg,
    Add,
    Sub,
    Mul,
    Div,
    /// x^n, integer n
    PowI(i32),
    /// x^c, constant real c
    PowF(f64),
    /// x^y, both variable
    Pow,
    Atan2,
    Min,
    Max,
    /// if(c, a, b), the three on the stack in that order
    If,
    Call(Func),
}

/// A compiled formula in a fixed list of variables.
#[derive(Clone, Debug)]
pub struct Expr {
    source: String,
    vars: Vec<String>,
    tree: Node,
    tape: Vec<Op>,
    max_stack: usize,
    /// The tape that the flat jets of parameter Jacobians run
    /// (`expr::mixed`), with numbers folded into their operations.
    flat: mixed::FlatTape,
    /// The outer layers stripped by [`Expr::level_core`] when they can
    /// overflow (an exp or sinh among them; empty otherwise), innermost
    /// first, starting with the core's sign: the formula as given is
    /// evaluated from the core's value to tell whether it is finite there.
    unbounded_outer: Vec<Layer>,
}

/// One stripped outer layer: a function, or the affine map x -> a x + b.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Layer {
    Func(Monotone),
    Affine(f64, f64),
}

/// The names a formula mentions (variables, parameters, functions, `pi`), in
/// order of first appearance; empty if it does not tokenize.
pub fn names_in(source: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for t in tokenize(source).unwrap_or_default() {
        if let Tok::Name(n) = t.tok
            && !out.contains(&n)
        {
            out.push(n);
        }
    }
    out
}

/// Named parameter values (`--param NAME=VALUE`).
pub type Params = BTreeMap<String, f64>;

impl Expr {
    /// Parse `source` with the variables `vars` (in the order they are passed
    /// to [`Expr::eval`]) and the named parameters `params`.
    ///
    /// A variable name shadows a parameter of the same name; `pi` is reserved.
    pub fn parse(source: &str, vars: &[&str], params: &Params) -> Result<Expr, ExprError> {
        if source.len() > MAX_LEN {
            return Err(ExprError {
                source: source.chars().take(60).collect(),
                position: 0,
                width: 1,
                message: format!(
                    "formula is {} bytes long; the limit is {MAX_LEN}",
                    source.len()
                ),
                unknown: None,
            });
        }
        let tokens = tokenize(source)?;
        let mut p = Parser {
            source,
            tokens,
            pos: 0,
            vars,
            params,
            depth: 0,
        };
        let tree = p.expr()?;
        if let Some(t) = p.tokens.get(p.pos) {
            return Err(p.error_at(t, "unexpected token after the end of the formula"));
        }
        Ok(Expr::from_tree(
            source.to_string(),
            vars.iter().map(|s| s.to_string()).collect(),
            tree.fold(),
            Vec::new(),
        ))
    }

    /// The formula of a (folded) tree: its tape and stack depth.
    fn from_tree(
        source: String,
        vars: Vec<String>,
        tree: Node,
        unbounded_outer: Vec<Layer>,
    ) -> Expr {
        let mut tape = Vec::new();
        compile(&tree, &mut tape);
        let max_stack = stack_depth(&tape);
        Expr {
            source,
            vars,
            tree,
            flat: mixed::FlatTape::of(&tape),
            tape,
            max_stack,
            unbounded_outer,
        }
    }

    /// A constant formula in the variables `vars`.
    pub fn constant(value: f64, vars: &[&str]) -> Expr {
        Expr {
            source: format!("{value}"),
            vars: vars.iter().map(|s| s.to_string()).collect(),
            tree: Node::Num(value),
            flat: mixed::FlatTape::of(&[Op::Const(value)]),
            tape: vec![Op::Const(value)],
            max_stack: 1,
            unbounded_outer: Vec::new(),
        }
    }

    /// The formula as it was given.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The variable names, in evaluation order.
    pub fn vars(&self) -> &[String] {
        &self.vars
    }

    /// Whether the compiled formula reads variable `index` (after constant
    /// folding), e.g. whether a free parameter bound as a variable enters.
    pub fn uses_var(&self, index: usize) -> bool {
        self.flat.reads(index).unwrap_or_else(|| {
            self.tape
                .iter()
                .any(|op| matches!(op, Op::Var(i) if *i == index))
        })
    }

    /// The value if the formula does not depend on any variable.
    pub fn as_constant(&self) -> Option<f64> {
        self.tree.is_const()
    }

    /// The same level sets with the strictly monotone outer layers removed:
    /// for omega = c f(u) + d, with f one of erfc, erf, tanh, exp, atan,
    /// sinh (strictly monotone on the whole real line, the table
    /// [`Monotone`] that Rust code's `MonotoneOuter` uses too) and c != 0, the level
    /// sets of omega are those of u, and grad omega = c f'(u) grad u points
    /// along s grad u with s = sign(c f'). Returns s u (as `-u` when s < 0:
    /// the orientation is kept), with the source text of the formula as
    /// given; `None` when no such function encloses the rest (affine maps
    /// alone are left as they are, and so are functions that are monotone
    /// only on part of the line: powers, ln, sqrt).
    ///
    /// A level function's frame from the core is the frame of the formula
    /// wherever the formula's own gradient is representable, with fewer
    /// operations and no loss where f saturates (erfc's tails, where omega
    /// is 0 or 1 to every digit and its derivatives underflow).
    pub fn level_core(&self) -> Option<Expr> {
        let mut node = &self.tree;
        let mut sign = 1.0;
        // The layers from the outside in, and how many of them (with the
        // sign) enclose the core: those down to the innermost function.
        let mut layers = Vec::new();
        let mut core = None;
        loop {
            let nonzero = |c: f64| c != 0.0 && c.is_finite();
            let finite = |b: &Node| b.is_const().is_some_and(f64::is_finite);
            let number = |b: &Node| b.is_const().unwrap_or(0.0);
            let (layer, next) = match node {
                Node::Neg(a) => (Layer::Affine(-1.0, 0.0), a),
                Node::Bin(BinOp::Add, a, b) if finite(b) => (Layer::Affine(1.0, number(b)), a),
                Node::Bin(BinOp::Sub, a, b) if finite(b) => (Layer::Affine(1.0, -number(b)), a),
                Node::Bin(BinOp::Add, b, a) if finite(b) => (Layer::Affine(1.0, number(b)), a),
                Node::Bin(BinOp::Sub, b, a) if finite(b) => (Layer::Affine(-1.0, number(b)), a),
                Node::Bin(BinOp::Mul, a, b) | Node::Bin(BinOp::Mul, b, a)
                    if b.is_const().is_some_and(nonzero) =>
                {
                    (Layer::Affine(number(b), 0.0), a)
                }
                Node::Bin(BinOp::Div, a, b) if b.is_const().is_some_and(nonzero) => {
                    (Layer::Affine(1.0 / number(b), 0.0), a)
                }
                Node::Call(f, a) => match f.monotone() {
                    Some(m) => (Layer::Func(m), a),
                    None => break,
                },
                _ => break,
            };
            sign *= match layer {
                Layer::Affine(a, _) => a.signum(),
                Layer::Func(m) => m.direction(),
            };
            layers.push(layer);
            node = next;
            if let Layer::Func(_) = layer {
                core = Some((node, sign, layers.len()));
            }
        }
        let (inner, sign, depth) = core?;
        let tree = if sign < 0.0 {
            Node::Neg(Box::new(inner.clone()))
        } else {
            inner.clone()
        };
        // Innermost first, from the core's value: u = sign * core.
        let mut outer = vec![Layer::Affine(sign, 0.0)];
        outer.extend(layers[..depth].iter().rev());
        let unbounded = outer
            .iter()
            .any(|l| matches!(l, Layer::Func(m) if !m.bounded()));
        Some(Expr::from_tree(
            self.source.clone(),
            self.vars.clone(),
            tree,
            if unbounded { outer } else { Vec::new() },
        ))
    }

    /// Whether the formula as given is finite where the evaluated formula
    /// (its [`Expr::level_core`], if stripped) has the value `value`. The
    /// stripped layers of erfc, erf, tanh and atan are bounded, so only an
    /// exp or sinh among them is evaluated (its overflow makes the point
    /// undefined, as the formula as given would).
    pub fn value_is_finite(&self, value: f64) -> bool {
        if !value.is_finite() {
            return false;
        }
        if self.unbounded_outer.is_empty() {
            return true;
        }
        let mut x = value;
        for l in &self.unbounded_outer {
            x = match *l {
                Layer::Func(f) => f.apply(x),
                Layer::Affine(a, b) => a * x + b,
            };
        }
        x.is_finite()
    }

    /// Evaluate at `vars` (one value per variable, in the bound order).
    ///
    /// Domain errors (sqrt of a negative number, ...) give NaN, as in IEEE
    /// arithmetic; callers check results for finiteness.
    #[inline]
    pub fn eval<D: DualF64>(&self, vars: &[D]) -> D {
        // A constant or a bare variable (mu = 0.4, nu = 1, P' = P) costs
        // nothing per point.
        match self.tape.as_slice() {
            [Op::Const(c)] => return D::from(*c),
            [Op::Var(i)] => return vars[*i],
            _ => {}
        }
        on_stack(self.max_stack, D::from(0.0), |stack| {
            run(&self.tape, vars, stack)
        })
    }
}

/// `f` of an evaluation stack of at least `depth` entries, filled with
/// `zero`. The stack lives on the machine stack, sized in tiers so that a
/// wide number type (a nested parameter dual is hundreds of bytes) is not
/// initialised far beyond the depth the tape needs; deeper tapes get a
/// vector.
#[inline]
fn on_stack<D: Copy, R>(depth: usize, zero: D, f: impl FnOnce(&mut [D]) -> R) -> R {
    match depth {
        0..=4 => f(&mut [zero; 4]),
        5..=8 => f(&mut [zero; 8]),
        9..=24 => f(&mut [zero; 24]),
        n => f(&mut vec![zero; n]),
    }
}

impl Expr {
    /// Value, gradient and Hessian in the formula's two variables at each
    /// point (`out[i]` at `points[i]`, as `eval` of the seeded second-order
    /// dual), by the batched tape (`expr::block`): the same numbers to
    /// rounding, at a fraction of the per-point dispatch, and the same bits
    /// however the points are split into calls. A formula of another number
    /// of variables, a constant or a bare variable is evaluated per point.
    pub(crate) fn eval_hessians(&self, points: &[[f64; 2]], out: &mut [Dual2SVec64<2>]) {
        self.eval_batched::<6, _>(points, out, |p| {
            let (a, b) = crate::ad::jet::seed2_second(p[0], p[1]);
            [a, b]
        })
    }

    /// Value and gradient in the formula's two variables at each point, by
    /// the batched tape (first derivatives only).
    pub(crate) fn eval_gradients(&self, points: &[[f64; 2]], out: &mut [DualSVec64<2>]) {
        self.eval_batched::<3, _>(points, out, |p| {
            let (a, b) = crate::ad::jet::seed2(p[0], p[1]);
            [a, b]
        })
    }

    fn eval_batched<const N: usize, D: block::PointDual<N>>(
        &self,
        points: &[[f64; 2]],
        out: &mut [D],
        seed: impl Fn([f64; 2]) -> [D; 2],
    ) {
        let trivial = matches!(self.tape.as_slice(), [Op::Const(_)] | [Op::Var(_)]);
        // (A call with one point still runs the block, so that the bits do
        // not depend on how a caller splits its points.)
        if self.vars.len() != 2 || trivial {
            for (o, p) in out.iter_mut().zip(points) {
                *o = self.eval(&seed(*p));
            }
            return;
        }
        let mut scratch = block::Block::<N>::new(self.max_stack);
        for (p, o) in points
            .chunks(block::LANES)
            .zip(out.chunks_mut(block::LANES))
        {
            block::eval_points(self, &mut scratch, p, o);
        }
    }
}

#[inline]
fn run<D: DualF64>(tape: &[Op], vars: &[D], stack: &mut [D]) -> D {
    let mut sp = 0usize;
    for op in tape {
        match *op {
            Op::Const(c) => {
                stack[sp] = D::from(c);
                sp += 1;
            }
            Op::Var(i) => {
                stack[sp] = vars[i];
                sp += 1;
            }
            Op::Neg => stack[sp - 1] = -stack[sp - 1],
            Op::PowI(n) => stack[sp - 1] = stack[sp - 1].powi(n),
            Op::PowF(c) => stack[sp - 1] = crate::ad::special::powf(stack[sp - 1], c),
            Op::Call(f) => stack[sp - 1] = f.apply(stack[sp - 1]),
            Op::If => {
                let (c, a, b) = (stack[sp - 3], stack[sp - 2], stack[sp - 1]);
                sp -= 2;
                stack[sp - 1] = choose(c, a, b);
            }
            Op::Add | Op::Sub | Op::Mul | Op::Div | Op::Pow | Op::Atan2 | Op::Min | Op::Max => {
                let b = stack[sp - 1];
                let a = stack[sp - 2];
                sp -= 1;
                stack[sp - 1] = match *op {
                    Op::Add => a + b,
                    Op::Sub => a - b,
                    Op::Mul => a * b,
                    Op::Div => a / b,
                    Op::Pow => a.powd(b),
                    Op::Min => pick(a, b, true),
                    Op::Max => pick(a, b, false),
                    _ => special::atan2(a, b),
                };
            }
        }
    }
    stack[0]
}

fn compile(node: &Node, tape: &mut Vec<Op>) {
    match node {
        Node::Num(v) => tape.push(Op::Const(*v)),
        Node::Var(i) => tape.push(Op::Var(*i)),
        Node::Neg(a) => {
            compile(a, tape);
            tape.push(Op::Neg);
        }
        Node::Call(f, a) => {
            compile(a, tape);
            tape.push(Op::Call(*f));
        }
        Node::If(c, a, b) => {
            compile(c, tape);
            compile(a, tape);
            compile(b, tape);
            tape.push(Op::If);
        }
        Node::Bin(BinOp::Pow, a, b) if b.is_const().is_some() => {
            compile(a, tape);
            let c = b.is_const().unwrap_or(0.0);
            if c.fract() == 0.0 && c.abs() <= i32::MAX as f64 {
                tape.push(Op::PowI(c as i32));
            } else {
                tape.push(Op::PowF(c));
            }
        }
        Node::Bin(op, a, b) => {
            compile(a, tape);
            compile(b, tape);
            tape.push(match op {
                BinOp::Add => Op::Add,
                BinOp::Sub => Op::Sub,
                BinOp::Mul => Op::Mul,
                BinOp::Div => Op::Div,
                BinOp::Pow => Op::Pow,
                BinOp::Atan2 => Op::Atan2,
                BinOp::Min => Op::Min,
                BinOp::Max => Op::Max,
            });
        }
    }
}

/// How an operation changes the depth of the evaluation stack.
fn stack_delta(op: &Op) -> isize {
    match op {
        Op::Const(_) | Op::Var(_) => 1,
        Op::Add | Op::Sub | Op::Mul | Op::Div | Op::Pow | Op::Atan2 | Op::Min | Op::Max => -1,
        Op::If => -2,
        _ => 0,
    }
}

fn stack_depth(tape: &[Op]) -> usize {
    let (mut sp, mut max) = (0isize, 1isize);
    for op in tape {
        sp += stack_delta(op);
        max = max.max(sp);
    }
    max as usize
}

impl fmt::Display for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.source)
    }
}

#[cfg(test)]
mod tests;
