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
pub(crate) use mixed::FLAT_LANES;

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

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Num(f64),
    Name(String),
    Sym(&'static str),
}

#[derive(Clone, Debug)]
struct Token {
    tok: Tok,
    pos: usize,
    width: usize,
}

fn tokenize(source: &str) -> Result<Vec<Token>, ExprError> {
    let chars: Vec<char> = source.chars().collect();
    let err = |pos: usize, width: usize, message: String| ExprError {
        source: source.to_string(),
        position: pos,
        width,
        message,
        unknown: None,
    };
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        let start = i;
        if c.is_ascii_digit() || (c == '.' && chars.get(i + 1).is_some_and(|d| d.is_ascii_digit()))
        {
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
                let mut j = i + 1;
                if j < chars.len() && (chars[j] == '+' || chars[j] == '-') {
                    j += 1;
                }
                if j < chars.len() && chars[j].is_ascii_digit() {
                    while j < chars.len() && chars[j].is_ascii_digit() {
                        j += 1;
                    }
                    i = j;
                }
            }
            let text: String = chars[start..i].iter().collect();
            let v: f64 = text
                .parse()
                .map_err(|_| err(start, i - start, format!("malformed number `{text}`")))?;
            if !v.is_finite() {
                return Err(err(start, i - start, format!("number `{text}` overflows")));
            }
            out.push(Token {
                tok: Tok::Num(v),
                pos: start,
                width: i - start,
            });
            continue;
        }
        if c.is_ascii_alphabetic() || c == '_' {
            while i < chars.len() && (chars[i].is_ascii_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            out.push(Token {
                tok: Tok::Name(chars[start..i].iter().collect()),
                pos: start,
                width: i - start,
            });
            continue;
        }
        let sym = match c {
            '*' if chars.get(i + 1) == Some(&'*') => {
                i += 1;
                "^"
            }
            '+' => "+",
            '-' => "-",
            '*' => "*",
            '/' => "/",
            '^' => "^",
            '(' => "(",
            ')' => ")",
            ',' => ",",
            _ => {
                return Err(err(
                    start,
                    1,
                    format!(
                        "unexpected character `{c}` (allowed: numbers, names, + - * / ^ ( ) ,)"
                    ),
                ))
            }
        };
        i += 1;
        out.push(Token {
            tok: Tok::Sym(sym),
            pos: start,
            width: i - start,
        });
    }
    Ok(out)
}

struct Parser<'a> {
    source: &'a str,
    tokens: Vec<Token>,
    pos: usize,
    vars: &'a [&'a str],
    params: &'a Params,
    depth: usize,
}

impl Parser<'_> {
    fn error_at(&self, t: &Token, message: &str) -> ExprError {
        ExprError {
            source: self.source.to_string(),
            position: t.pos,
            width: t.width,
            message: message.to_string(),
            unknown: None,
        }
    }

    fn error_end(&self, message: &str) -> ExprError {
        ExprError {
            source: self.source.to_string(),
            position: self.source.chars().count(),
            width: 1,
            message: message.to_string(),
            unknown: None,
        }
    }

    fn peek_sym(&self) -> Option<&'static str> {
        match self.tokens.get(self.pos) {
            Some(Token {
                tok: Tok::Sym(s), ..
            }) => Some(s),
            _ => None,
        }
    }

    fn enter(&mut self) -> Result<(), ExprError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            let t = self.tokens[self.pos.min(self.tokens.len() - 1)].clone();
            return Err(self.error_at(
                &t,
                &format!("formula is nested more than {MAX_DEPTH} levels deep"),
            ));
        }
        Ok(())
    }

    fn expect(&mut self, sym: &str, what: &str) -> Result<(), ExprError> {
        match self.tokens.get(self.pos) {
            Some(Token {
                tok: Tok::Sym(s), ..
            }) if *s == sym => {
                self.pos += 1;
                Ok(())
            }
            Some(t) => {
                let t = t.clone();
                Err(self.error_at(&t, &format!("expected {what}")))
            }
            None => Err(self.error_end(&format!("expected {what}, found the end of the formula"))),
        }
    }

    fn expr(&mut self) -> Result<Node, ExprError> {
        let mut lhs = self.term()?;
        while let Some(s @ ("+" | "-")) = self.peek_sym() {
            self.pos += 1;
            let rhs = self.term()?;
            let op = if s == "+" { BinOp::Add } else { BinOp::Sub };
            lhs = Node::Bin(op, Box::new(lhs), Box::new(rhs));
        }
        Ok(lhs)
    }

    fn term(&mut self) -> Result<Node, ExprError> {
        let mut lhs = self.unary()?;
        while let Some(s @ ("*" | "/")) = self.peek_sym() {
            self.pos += 1;
            let rhs = self.unary()?;
            let op = if s == "*" { BinOp::Mul } else { BinOp::Div };
            lhs = Node::Bin(op, Box::new(lhs), Box::new(rhs));
        }
        Ok(lhs)
    }

    fn unary(&mut self) -> Result<Node, ExprError> {
        self.enter()?;
        let node = match self.peek_sym() {
            Some("-") => {
                self.pos += 1;
                Node::Neg(Box::new(self.unary()?))
            }
            Some("+") => {
                self.pos += 1;
                self.unary()?
            }
            _ => self.power()?,
        };
        self.depth -= 1;
        Ok(node)
    }

    fn power(&mut self) -> Result<Node, ExprError> {
        let base = self.atom()?;
        if self.peek_sym() == Some("^") {
            self.pos += 1;
            let exp = self.unary()?;
            return Ok(Node::Bin(BinOp::Pow, Box::new(base), Box::new(exp)));
        }
        Ok(base)
    }

    fn atom(&mut self) -> Result<Node, ExprError> {
        let Some(t) = self.tokens.get(self.pos).cloned() else {
            return Err(
                self.error_end("expected a number, a name or `(`, found the end of the formula")
            );
        };
        self.pos += 1;
        match &t.tok {
            Tok::Num(v) => Ok(Node::Num(*v)),
            Tok::Sym("(") => {
                self.enter()?;
                let e = self.expr()?;
                self.expect(")", "`)` to close the `(`")?;
                self.depth -= 1;
                Ok(e)
            }
            Tok::Sym(_) => Err(self.error_at(&t, "expected a number, a name or `(`")),
            Tok::Name(name) => {
                if self.peek_sym() == Some("(") {
                    return self.call(name, &t);
                }
                if let Some(i) = self.vars.iter().position(|v| v == name) {
                    return Ok(Node::Var(i));
                }
                if name == "pi" {
                    return Ok(Node::Num(std::f64::consts::PI));
                }
                if let Some(v) = self.params.get(name.as_str()) {
                    return Ok(Node::Num(*v));
                }
                if Func::from_name(name).is_some()
                    || ["atan2", "pow", "min", "max", "if"].contains(&name.as_str())
                {
                    return Err(self.error_at(
                        &t,
                        &format!("function `{name}` needs arguments in parentheses"),
                    ));
                }
                let mut known: Vec<String> = self.vars.iter().map(|s| s.to_string()).collect();
                known.extend(self.params.keys().cloned());
                known.push("pi".into());
                let mut e = self.error_at(
                    &t,
                    &format!(
                        "unknown name `{name}` (known here: {}; any other name needs a value as a parameter)",
                        known.join(", ")
                    ),
                );
                e.unknown = Some(name.clone());
                Err(e)
            }
        }
    }

    fn call(&mut self, name: &str, t: &Token) -> Result<Node, ExprError> {
        self.enter()?;
        self.pos += 1; // '('
        let mut args = vec![self.expr()?];
        while self.peek_sym() == Some(",") {
            self.pos += 1;
            args.push(self.expr()?);
        }
        self.expect(")", "`)` or `,` in the argument list")?;
        self.depth -= 1;
        let arity = |n: usize| -> Result<(), ExprError> {
            if args.len() == n {
                Ok(())
            } else {
                Err(self.error_at(
                    t,
                    &format!("`{name}` takes {n} argument(s), got {}", args.len()),
                ))
            }
        };
        match name {
            "if" => {
                arity(3)?;
                let b = args.pop().unwrap_or(Node::Num(0.0));
                let a = args.pop().unwrap_or(Node::Num(0.0));
                let c = args.pop().unwrap_or(Node::Num(0.0));
                Ok(Node::If(Box::new(c), Box::new(a), Box::new(b)))
            }
            "atan2" | "pow" | "min" | "max" => {
                arity(2)?;
                let b = args.pop().unwrap_or(Node::Num(0.0));
                let a = args.pop().unwrap_or(Node::Num(0.0));
                let op = match name {
                    "pow" => BinOp::Pow,
                    "min" => BinOp::Min,
                    "max" => BinOp::Max,
                    _ => BinOp::Atan2,
                };
                Ok(Node::Bin(op, Box::new(a), Box::new(b)))
            }
            _ => match Func::from_name(name) {
                Some(f) => {
                    arity(1)?;
                    Ok(Node::Call(
                        f,
                        Box::new(args.pop().unwrap_or(Node::Num(0.0))),
                    ))
                }
                None => Err(self.error_at(
                    t,
                    &format!("unknown function `{name}` (known: {FUNCTION_NAMES})"),
                )),
            },
        }
    }
}

impl fmt::Display for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.source)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_and_branches_take_the_value_and_the_derivatives_of_the_branch() {
        use num_dual::Dual64;
        let p = Params::new();
        let e = Expr::parse("if(r - 1, z^2, -r) + heaviside(z - 0.5)", &["r", "z"], &p).unwrap();
        let at = |r: f64, z: f64| e.eval(&[r, z]);
        assert_eq!(at(2.0, 0.3), 0.09);
        assert_eq!(at(0.5, 0.7), 0.5);
        assert_eq!(at(1.0, 0.5), -0.5); // c = 0 takes b; heaviside(0) = 1/2
        assert!(at(f64::NAN, 0.3).is_nan());
        // d/dz of z^2 on the branch taken; the step adds nothing.
        let d = e.eval(&[Dual64::from_re(2.0), Dual64::from_re(0.6).derivative()]);
        assert_eq!((d.re, d.eps), (0.6 * 0.6 + 1.0, 1.2));
        let d = e.eval(&[Dual64::from_re(0.5).derivative(), Dual64::from_re(0.3)]);
        assert_eq!((d.re, d.eps), (-0.5, -1.0));
        // Constant conditions fold the branch away.
        let f = Expr::parse("if(c, r, 1/0)", &["r"], &[("c".to_string(), 1.0)].into()).unwrap();
        assert_eq!(f.eval(&[3.0]), 3.0);
        assert_eq!(f.tape, vec![Op::Var(0)]);
        // A condition of 0 or below takes the second branch, folded too.
        for c in [0.0, -1.0] {
            let f = Expr::parse("if(c, 1/0, r)", &["r"], &[("c".to_string(), c)].into()).unwrap();
            assert_eq!((f.eval(&[3.0]), f.tape.clone()), (3.0, vec![Op::Var(0)]));
        }
        assert_eq!(
            Expr::parse("step(2)", &[], &p).unwrap().as_constant(),
            Some(1.0)
        );
        // Arity is checked.
        let err = Expr::parse("if(r, 1)", &["r"], &p).unwrap_err().to_string();
        assert!(err.contains("`if` takes 3 argument(s), got 2"), "{err}");
        assert!(Expr::parse("heaviside", &["r"], &p).is_err());
    }
    use num_dual::Dual64;

    fn ev(src: &str, x: f64) -> f64 {
        Expr::parse(src, &["x"], &Params::new()).unwrap().eval(&[x])
    }

    #[test]
    fn min_and_max_pick_by_value_carry_derivatives_and_keep_nan() {
        assert_eq!(ev("min(x, 0.5)", 0.3), 0.3);
        assert_eq!(ev("max(x, 0.5)", 0.3), 0.5);
        assert_eq!(ev("max(min(x, 1), 0)", 2.0), 1.0);
        let e = Expr::parse("min(x^2, 0.5)", &["x"], &Params::new()).unwrap();
        assert_eq!(e.eval(&[Dual64::from_re(0.5).derivative()]).eps, 1.0);
        assert_eq!(e.eval(&[Dual64::from_re(0.9).derivative()]).eps, 0.0);
        assert!(ev("min(sqrt(x), 1)", -1.0).is_nan());
        assert!(ev("max(1, sqrt(x))", -1.0).is_nan());
        assert_eq!(
            Expr::parse("min(2, 3)", &["x"], &Params::new())
                .unwrap()
                .as_constant(),
            Some(2.0)
        );
        assert!(Expr::parse("min(x)", &["x"], &Params::new()).is_err());
    }

    #[test]
    fn precedence_and_associativity() {
        assert_eq!(ev("-x^2", 3.0), -9.0);
        assert_eq!(ev("2^3^2", 0.0), 512.0);
        assert_eq!(ev("2^-1", 0.0), 0.5);
        assert_eq!(ev("1 - 2 - 3", 0.0), -4.0);
        assert_eq!(ev("8 / 4 / 2", 0.0), 1.0);
        assert_eq!(ev("2 * x + 1", 3.0), 7.0);
        assert_eq!(ev("(x + 1) * 2", 3.0), 8.0);
        assert_eq!(ev("x**2", 3.0), 9.0);
        assert_eq!(ev("-(-x)", 3.0), 3.0);
        assert!((ev("pi", 0.0) - std::f64::consts::PI).abs() < 1e-16);
        assert!((ev("1.5e-3 * 2E+2", 0.0) - 0.3).abs() < 1e-15);
        assert_eq!(ev(".5", 0.0), 0.5);
    }

    #[test]
    fn functions_and_derivatives() {
        let e = Expr::parse(
            "atan2(x, 1) + pow(x, 3) + log(x) + erfc(x)",
            &["x"],
            &Params::new(),
        )
        .unwrap();
        let d = e.eval(&[Dual64::from_re(0.5).derivative()]);
        let x: f64 = 0.5;
        let expected = 1.0 / (1.0 + x * x) + 3.0 * x * x + 1.0 / x
            - std::f64::consts::FRAC_2_SQRT_PI * (-x * x).exp();
        assert!((d.eps - expected).abs() < 1e-14);
    }

    #[test]
    fn level_core_strips_monotone_outer_functions_and_keeps_the_orientation() {
        let vars = ["r", "z"];
        let p = Params::new();
        let core = |src: &str| Expr::parse(src, &vars, &p).unwrap().level_core();
        let pts = [[0.3, 0.1], [0.9, 0.4], [1.2, 0.05], [0.7, 0.6]];
        // (formula, its core written out): the core keeps the sign of c f'.
        for (src, expect) in [
            ("0.5*erfc((r - 1 + z^2.5)/0.1)", "-((r - 1 + z^2.5)/0.1)"),
            ("2 - exp(-(r - z))", "r - z"),
            ("-0.5*tanh(3*(r - z)) + 1", "-(3*(r - z))"),
            ("erf(r*z)/(-4) - 7", "-(r*z)"),
            ("atan(sinh(r + z^2))", "r + z^2"),
            ("3 + 1*erfc(-(r - z))", "-(-(r - z))"),
            ("-erfc(r - z)", "r - z"),
            ("1 - erfc(r - z)", "r - z"),
            ("2 + tanh(r*z)", "r*z"),
            ("exp(r - z)/(-2)", "-(r - z)"),
        ] {
            let c = core(src).unwrap_or_else(|| panic!("{src} not stripped"));
            let e = Expr::parse(expect, &vars, &p).unwrap();
            assert_eq!(c.source(), src);
            for q in pts {
                let (a, b) = (c.eval(&[q[0], q[1]]), e.eval(&[q[0], q[1]]));
                assert_eq!(a, b, "{src} at {q:?}");
                // The gradients point the same way as the formula's own.
                let full = Expr::parse(src, &vars, &p).unwrap();
                let grad = |f: &Expr| {
                    let (h, z) = crate::ad::jet::seed2(q[0], q[1]);
                    crate::ad::jet::grad2(f.eval(&[h, z]))
                };
                let (g, k) = (grad(&full), grad(&c));
                let dot = g[0] * k[0] + g[1] * k[1];
                let cross = g[0] * k[1] - g[1] * k[0];
                assert!(
                    dot > 0.0 && cross.abs() <= 1e-12 * dot,
                    "{src} at {q:?}: {g:?} {k:?}"
                );
            }
        }
        // The formula as given stays the judge of finiteness: exp overflows
        // where its argument does not; bounded outer functions never do.
        let big = core("exp(1000*r)").unwrap();
        assert!(!big.value_is_finite(big.eval(&[1.0, 0.2])));
        assert!(big.value_is_finite(big.eval(&[0.5, 0.2])));
        let dec = core("2 - sinh(-(r - z))").unwrap();
        assert!(!dec.value_is_finite(dec.eval(&[-800.0, 0.0])));
        assert!(!dec.value_is_finite(dec.eval(&[800.0, 0.0])));
        assert!(dec.value_is_finite(dec.eval(&[0.5, 0.0])));
        // Each affine layer applied with its own sign and size: the shift of
        // `- c` decides finiteness here (exp(709.7) = 1.65e308), and so does
        // the scale of `/ c`.
        let shifted = core("exp(709.7*r) - 1.7e308").unwrap();
        assert!(shifted.value_is_finite(shifted.eval(&[1.0, 0.0])));
        let shifted = core("exp(709.7*r) + 1.7e308").unwrap();
        assert!(!shifted.value_is_finite(shifted.eval(&[1.0, 0.0])));
        let shifted = core("-1.7e308 + exp(709.7*r)").unwrap();
        assert!(shifted.value_is_finite(shifted.eval(&[1.0, 0.0])));
        let scaled = core("exp(r)/1e-300").unwrap();
        assert!(!scaled.value_is_finite(scaled.eval(&[20.0, 0.0])));
        assert!(scaled.value_is_finite(scaled.eval(&[-20.0, 0.0])));
        let zone = core("0.5*erfc((r - 1)/0.02)").unwrap();
        assert!(zone.value_is_finite(zone.eval(&[1e6, 0.0])));
        assert!(!zone.value_is_finite(f64::NAN));
        // Not monotone on the whole line, not the outermost operation, an
        // affine map alone, or a zero factor: left as given.
        for src in [
            "sin(r - z)",
            "(r - z)^2",
            "ln(r)",
            "sqrt(r + z)",
            "erfc(r)*z",
            "erfc(r) + z",
            "z + erfc(r)",
            "z - erfc(r)",
            "erfc(r)/z",
            "z*erfc(r)",
            "2*(r - z) + 1",
            "0*erfc(r)",
            "r",
        ] {
            assert!(core(src).is_none(), "{src}");
        }
    }

    #[test]
    fn params_and_folding() {
        let mut p = Params::new();
        p.insert("a".into(), 2.0);
        let e = Expr::parse("a * 3 + sin(0)", &["x"], &p).unwrap();
        assert_eq!(e.as_constant(), Some(6.0));
        // Exact identities leave the bare variable (one tape op); x*0 is not
        // folded (0 * inf is NaN), nor 0 - x (its sign).
        let e = Expr::parse("(1*x*1/1 + 0 - 0 + (a - 2))*(a/2)", &["x"], &p).unwrap();
        assert_eq!(e.tape, vec![Op::Var(0)]);
        assert_eq!(
            Expr::parse("0 + x", &["x"], &p).unwrap().tape,
            vec![Op::Var(0)]
        );
        // A constant condition folds too, NaN included (to NaN).
        let nan = Expr::parse("if(0/0, 1, 2)", &["x"], &p).unwrap();
        assert!(nan.as_constant().is_some_and(f64::is_nan));
        // A NaN condition takes neither branch: the value is NaN.
        let nan = Expr::parse("if(0/0, x, 2*x)", &["x"], &p).unwrap();
        assert!(nan.eval(&[1.0_f64]).is_nan());
        assert_eq!(Expr::parse("x*0", &["x"], &p).unwrap().tape.len(), 3);
        assert_eq!(Expr::parse("0 - x", &["x"], &p).unwrap().tape.len(), 3);
        assert!(Expr::parse("x*0", &["x"], &p)
            .unwrap()
            .eval(&[f64::INFINITY])
            .is_nan());
    }

    #[test]
    fn if_takes_its_arguments_from_any_depth_of_the_stack() {
        // if() with 0 to 3 values below its arguments on the stack: the
        // arguments are the top three, and the two below stay.
        let p = Params::new();
        let branches = |r: f64, z: f64| if r - 0.5 > 0.0 { 3.0 * z } else { 7.0 * z };
        // Each formula with what it adds around the if().
        type Outer = fn(f64) -> f64;
        let cases: [(&str, Outer); 4] = [
            ("if(r - 0.5, 3*z, 7*z)", |b| b),
            ("1 + if(r - 0.5, 3*z, 7*z)", |b| 1.0 + b),
            ("1 + (2 + if(r - 0.5, 3*z, 7*z))", |b| 1.0 + (2.0 + b)),
            ("1 + (2 + (4 + if(r - 0.5, 3*z, 7*z)))", |b| {
                1.0 + (2.0 + (4.0 + b))
            }),
        ];
        for (depth, (src, outer)) in cases.into_iter().enumerate() {
            let e = Expr::parse(src, &["r", "z"], &p).unwrap();
            assert_eq!(e.max_stack, depth + 4, "{src}");
            for r in [0.3, 0.5, 0.8] {
                let z = 0.7;
                assert_eq!(e.eval(&[r, z]), outer(branches(r, z)), "{src} at r = {r}");
            }
        }
        // The stack is as deep as the deepest point of the tape, no deeper:
        // if() and the binary operations pop what they take (3 values to 1,
        // 2 to 1), so the values pushed after them reuse the slots.
        for (src, depth) in [
            ("if(r - 0.5, 1, 2) + (z + (z + z))", 4),
            ("(r + z) * (r - z) + (r / z) * (r ^ z)", 4),
            ("if(r, if(z, 1, 2), 3) + (z + z)", 4),
        ] {
            let e = Expr::parse(src, &["r", "z"], &p).unwrap();
            assert_eq!(e.max_stack, depth, "{src}");
        }
    }

    /// Each operator and function folds to its own value (a sum that
    /// folded as a difference would pass with a 0 on either side).
    #[test]
    fn constants_fold_to_the_value_of_each_operation() {
        let p = Params::new();
        let folded = |src: &str| Expr::parse(src, &["x"], &p).unwrap().as_constant();
        for (src, value) in [
            ("2 + 3", 5.0),
            ("2 - 3", -1.0),
            ("2 * 3", 6.0),
            ("3 / 2", 1.5),
            ("2 ^ 3", 8.0),
            ("2 ^ 0.5", 2f64.sqrt()),
            ("atan2(1, 2)", 1f64.atan2(2.0)),
            ("min(2, 3)", 2.0),
            ("max(2, 3)", 3.0),
            ("-(2 + 3)", -5.0),
            ("exp(0.5)", 0.5f64.exp()),
            ("if(1, 2, 3)", 2.0),
            ("if(-1, 2, 3)", 3.0),
            ("(2 + 3) * (4 - 1)", 15.0),
        ] {
            assert_eq!(folded(src), Some(value), "{src}");
        }
    }

    #[test]
    fn errors_point_at_the_problem() {
        let err = Expr::parse("0.5*erfc(rr-1)", &["r", "z"], &Params::new()).unwrap_err();
        assert_eq!((err.position, err.width), (9, 2));
        assert!(err.message.contains("unknown name `rr`"), "{}", err.message);
        let err = Expr::parse("sin(r", &["r"], &Params::new()).unwrap_err();
        assert!(err.message.contains("`)`"));
        let err = Expr::parse("r +* 2", &["r"], &Params::new()).unwrap_err();
        assert_eq!((err.position, err.width), (3, 1));
        let err = Expr::parse("r + **2", &["r"], &Params::new()).unwrap_err();
        assert_eq!((err.position, err.width), (4, 2), "{err:?}");
        // A `)` is expected, and no other symbol stands in for it.
        let err = Expr::parse("(r + 1, 2", &["r"], &Params::new()).unwrap_err();
        assert_eq!(err.position, 6, "{err:?}");
        assert!(err.message.contains("`)` to close the `(`"), "{err:?}");
        let err = Expr::parse("foo(r)", &["r"], &Params::new()).unwrap_err();
        assert!(err.message.contains("unknown function"));
        let err = Expr::parse("atan2(r)", &["r"], &Params::new()).unwrap_err();
        assert!(err.message.contains("2 argument"));
        let deep = "(".repeat(500) + "r" + &")".repeat(500);
        assert!(Expr::parse(&deep, &["r"], &Params::new())
            .unwrap_err()
            .message
            .contains("nested"));
        assert!(Expr::parse("", &["r"], &Params::new()).is_err());
        assert!(Expr::parse("r $ 2", &["r"], &Params::new()).is_err());
        assert!(Expr::parse("1e999", &["r"], &Params::new()).is_err());
        // The caret covers the whole number: one that overflows, and one
        // that is a token too many.
        let err = Expr::parse("r + 1e999", &["r"], &Params::new()).unwrap_err();
        assert_eq!((err.position, err.width), (4, 5), "{err:?}");
        let err = Expr::parse("r + 1 2.5", &["r"], &Params::new()).unwrap_err();
        assert_eq!((err.position, err.width), (6, 3), "{err:?}");
        assert!(err.message.contains("after the end"), "{err:?}");
    }

    /// The names a formula mentions, each once, in order of first
    /// appearance (what the parameter fit and the CLI's name check read);
    /// none if it does not tokenize.
    #[test]
    fn names_in_lists_each_name_once_in_order() {
        assert_eq!(
            names_in("a*x + sin(b_2) - a + pi*x"),
            ["a", "x", "sin", "b_2", "pi"]
        );
        assert!(names_in("1 + 2.5e-3").is_empty());
        assert!(names_in("a $ b").is_empty());
    }

    /// The length limit is inclusive: a formula of exactly `MAX_LEN` bytes
    /// parses, one more byte is refused with the length in the message.
    #[test]
    fn a_formula_of_the_length_limit_parses_and_one_byte_more_does_not() {
        let at_limit = "x".to_string() + &" ".repeat(MAX_LEN - 1);
        let e = Expr::parse(&at_limit, &["x"], &Params::new()).unwrap();
        assert_eq!(e.eval(&[2.0]), 2.0);
        let over = at_limit + " ";
        let err = Expr::parse(&over, &["x"], &Params::new()).unwrap_err();
        assert!(
            err.message.contains(&format!(
                "{} bytes long; the limit is {MAX_LEN}",
                MAX_LEN + 1
            )),
            "{}",
            err.message
        );
    }

    /// A constant integer exponent that fits an i32 compiles to `powi`; a
    /// larger one (or a fractional one) to `powf`, so that an even exponent
    /// beyond i32 is not cut to an odd one: (-1)^(2^31) = 1.
    #[test]
    fn integer_exponents_take_powi_up_to_the_i32_range() {
        let tape = |src: &str| Expr::parse(src, &["x"], &Params::new()).unwrap().tape;
        assert_eq!(tape("x^3"), vec![Op::Var(0), Op::PowI(3)]);
        assert_eq!(tape("x^-2"), vec![Op::Var(0), Op::PowI(-2)]);
        assert_eq!(tape("x^2147483647"), vec![Op::Var(0), Op::PowI(i32::MAX)]);
        assert_eq!(
            tape("x^2147483648"),
            vec![Op::Var(0), Op::PowF(2147483648.0)]
        );
        assert_eq!(tape("x^2.5"), vec![Op::Var(0), Op::PowF(2.5)]);
        assert_eq!(ev("x^2147483648", -1.0), 1.0);
        assert_eq!(ev("x^2147483647", -1.0), -1.0);
    }

    /// The nesting limit: the deepest formula that parses and one level
    /// more, which is refused with the reason; a formula that reaches the
    /// limit on its last token is refused too, not a panic.
    #[test]
    fn the_nesting_limit_is_exact_and_refuses_cleanly() {
        let nested = |n: usize| "(".repeat(n) + "r" + &")".repeat(n);
        let deepest = (1..MAX_DEPTH)
            .take_while(|&n| Expr::parse(&nested(n), &["r"], &Params::new()).is_ok())
            .last()
            .unwrap();
        // Each parenthesis is one level, and so is the operand in it.
        assert_eq!(deepest, (MAX_DEPTH - 1) / 2);
        let err = Expr::parse(&nested(deepest + 1), &["r"], &Params::new()).unwrap_err();
        assert!(err.message.contains("nested more than 100"), "{err:?}");
        // A unary minus is one level, and so is its operand: 99 of them
        // before `r` make 100 levels, the limit.
        let minus = |n: usize| "-".repeat(n) + "r";
        let e = Expr::parse(&minus(MAX_DEPTH - 1), &["r"], &Params::new()).unwrap();
        assert_eq!(e.eval(&[2.0]), -2.0);
        let err = Expr::parse(&minus(MAX_DEPTH), &["r"], &Params::new()).unwrap_err();
        assert!(err.message.contains("nested more than 100"), "{err:?}");
        // The level is given back at each closing parenthesis: many groups
        // side by side are not deep.
        let wide = vec!["(r)"; 3 * MAX_DEPTH].join("+");
        let e = Expr::parse(&wide, &["r"], &Params::new()).unwrap();
        assert_eq!(e.eval(&[1.0]), 3.0 * MAX_DEPTH as f64);
        // And at each closing parenthesis of a call.
        let calls = vec!["abs(r)"; 3 * MAX_DEPTH].join("+");
        let e = Expr::parse(&calls, &["r"], &Params::new()).unwrap();
        assert_eq!(e.eval(&[-1.0]), 3.0 * MAX_DEPTH as f64);
        for n in [deepest, deepest + 1, deepest + 2] {
            let err = Expr::parse(&"(".repeat(n), &["r"], &Params::new()).unwrap_err();
            assert!(
                err.message.contains("nested") || err.message.contains("end of the formula"),
                "{err:?}"
            );
        }
    }

    /// Tests written for mutants the suite missed (docs/reliability.md).
    #[test]
    fn small_corners_of_the_language() {
        // abs, unary plus, the variable list.
        assert_eq!(ev("abs(x)", -2.5), 2.5);
        assert_eq!(ev("+x", 3.0), 3.0);
        assert_eq!(ev("-+-x", 3.0), 3.0);
        let e = Expr::parse("x + z", &["x", "z"], &Params::new()).unwrap();
        assert_eq!(e.vars(), ["x", "z"]);
        // A number cut off after its exponent sign is an error, not a panic;
        // the caret covers the whole malformed number.
        for src in ["2e", "2e+", "x*1e-"] {
            assert!(Expr::parse(src, &["x"], &Params::new()).is_err(), "{src}");
        }
        assert_eq!(ev("2.5e-1*x", 2.0), 0.5);
        let err = Expr::parse("x + 1.2.3", &["x"], &Params::new()).unwrap_err();
        assert_eq!((err.position, err.width), (4, 5), "{err:?}");
        // A function name without its parentheses says so.
        let err = Expr::parse("sin + 1", &["x"], &Params::new()).unwrap_err();
        assert!(
            err.message.contains("needs arguments in parentheses"),
            "{err:?}"
        );
        let err = Expr::parse("pow + 1", &["x"], &Params::new()).unwrap_err();
        assert!(
            err.message.contains("needs arguments in parentheses"),
            "{err:?}"
        );
        // A formula deeper than the inline evaluation stack (24) still
        // evaluates, on the heap.
        let deep = (0..40).fold("x".to_string(), |acc, _| format!("x+({acc})"));
        assert_eq!(ev(&deep, 1.0), 41.0);
    }
}
