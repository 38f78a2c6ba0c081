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
