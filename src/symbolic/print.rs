//! Printing terms in the reference's notation, as plain text or LaTeX.

use super::term::{Atom, Field, Monomial, Poly};
use num_rational::Rational64;
use std::collections::BTreeMap;

/// Output style.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// Plain text: `dP'/dx^1 + (P - P') (kappa3 - sin(theta)/r)`.
    Text,
    /// LaTeX: `\frac{dP'}{dx^1} + (P - P') (\kappa_3 - \frac{\sin\theta}{r})`.
    Latex,
}

fn field_name(f: Field, s: Style) -> &'static str {
    match (f, s) {
        (Field::Pp, _) => "P'",
        (Field::P, _) => "P",
        (Field::Tau, Style::Text) => "tau",
        (Field::Tau, Style::Latex) => "\\tau",
        (Field::Mu, Style::Text) => "mu",
        (Field::Mu, Style::Latex) => "\\mu",
        (Field::MuPrime, Style::Text) => "mu'",
        (Field::MuPrime, Style::Latex) => "\\mu'",
    }
}

/// The printed name of an atom at exponent 1 (`InvR` prints as `r`, for denominators).
fn atom_name(a: Atom, s: Style) -> String {
    let t = s == Style::Text;
    match a {
        Atom::Sin => if t { "sin(theta)" } else { "\\sin\\theta" }.into(),
        Atom::Cos => if t { "cos(theta)" } else { "\\cos\\theta" }.into(),
        Atom::Theta => if t { "theta" } else { "\\theta" }.into(),
        Atom::Kappa1 => if t { "kappa1" } else { "\\kappa_1" }.into(),
        Atom::Kappa3 => if t { "kappa3" } else { "\\kappa_3" }.into(),
        Atom::InvR => "r".into(),
        Atom::RhoG => if t { "rho g" } else { "\\rho g" }.into(),
        Atom::Hz => "(H - z)".into(),
        Atom::Q => "q".into(),
        Atom::SinB => if t { "sin(beta)" } else { "\\sin\\beta" }.into(),
        Atom::CosB => if t { "cos(beta)" } else { "\\cos\\beta" }.into(),
        Atom::ThetaX => if t { "d_x theta" } else { "\\partial_x\\theta" }.into(),
        Atom::ThetaZ => if t { "d_z theta" } else { "\\partial_z\\theta" }.into(),
        Atom::Rp => "r'".into(),
        Atom::Rpp => "r''".into(),
        Atom::W => "(1 + r'^2)".into(),
        Atom::F(f) => field_name(f, s).into(),
        Atom::D(d, f) => {
            if t {
                format!("d{}/dx^{d}", field_name(f, s))
            } else {
                format!("\\frac{{d{}}}{{dx^{d}}}", field_name(f, s))
            }
        }
    }
}

fn power(base: String, n: i32, a: Atom, s: Style) -> String {
    // W = sqrt(1 + r'^2): even powers are integer powers of (1 + r'^2).
    let (base, n_str) = if a == Atom::W {
        if n % 2 == 0 {
            (base, (n / 2).to_string())
        } else {
            (base, format!("{n}/2"))
        }
    } else {
        (base, n.to_string())
    };
    if n_str == "1" {
        return base;
    }
    let needs_paren = base.contains(' ') && !base.starts_with('(') || base.contains("/dx");
    let b = if needs_paren {
        format!("({base})")
    } else {
        base
    };
    match s {
        Style::Text => format!(
            "{b}^{}",
            if n_str.contains('/') {
                format!("({n_str})")
            } else {
                n_str
            }
        ),
        Style::Latex => format!("{b}^{{{n_str}}}"),
    }
}

fn display_order(a: Atom) -> u8 {
    match a {
        Atom::Q => 0,
        Atom::RhoG => 1,
        Atom::F(Field::Mu) | Atom::F(Field::MuPrime) => 2,
        Atom::D(..) => 3,
        Atom::Rpp => 4,
        Atom::F(_) => 6,
        _ => 5,
    }
}

/// Whether an atom is a derivative (of a field, of theta, or of a curve).
fn is_derivative(a: Atom) -> bool {
    matches!(
        a,
        Atom::D(..) | Atom::Kappa1 | Atom::Kappa3 | Atom::ThetaX | Atom::ThetaZ | Atom::Rpp
    )
}

/// Rearrange lhs = 0 so that terms without derivatives stand on the right,
/// and make the first coefficient on the left positive.
pub fn arrange(lhs: &Poly, rhs: &Poly) -> (Poly, Poly) {
    let (mut l, mut r) = (lhs.clone(), rhs.clone());
    if r.is_zero() {
        let mut keep = Poly::zero();
        for (m, c) in &l.0 {
            let t = Poly::term(*c, m.clone());
            if m.0.keys().any(|a| is_derivative(*a)) {
                keep = keep.add(&t);
            } else {
                r = r.sub(&t);
            }
        }
        if !keep.is_zero() {
            l = keep;
        } else {
            r = Poly::zero();
        }
    }
    let zero = Rational64::new(0, 1);
    let all_neg = |p: &Poly| !p.is_zero() && p.0.values().all(|c| *c < zero);
    if all_neg(&l) && (r.is_zero() || all_neg(&r)) {
        (l.neg(), r.neg())
    } else {
        (l, r)
    }
}

/// A sum with terms that differ only by parameter atoms (q) collected:
/// `theta d_x theta + q theta d_x theta` prints as `(1 + q) theta d_x theta`;
/// None when no two terms collect.
pub fn collected(p: &Poly, s: Style) -> Option<String> {
    let mut groups: BTreeMap<Monomial, Poly> = BTreeMap::new();
    for (m, c) in &p.0 {
        let key = m.without(Atom::Q);
        let co = groups.entry(key).or_default();
        *co = co.add(&Poly::term(*c, Monomial::atom(Atom::Q, m.exp(Atom::Q))));
    }
    if groups.values().all(|co| co.0.len() == 1) {
        return None;
    }
    let mut parts = Vec::new();
    for (m, co) in &groups {
        let body = if co.0.len() > 1 {
            let rest = poly(&Poly::term(Rational64::new(1, 1), m.clone()), s);
            format!("({}) {rest}", poly(co, s))
        } else {
            poly(&co.mul_monomial(m), s)
        };
        parts.push(body);
    }
    parts.sort_by_key(|t| (!t.starts_with('('), t.len()));
    let mut out = String::new();
    for (i, t) in parts.iter().enumerate() {
        match (i, t.strip_prefix('-')) {
            (0, _) => out.push_str(t),
            (_, Some(st)) => {
                out.push_str(" - ");
                out.push_str(st);
            }
            (_, None) => {
                out.push_str(" + ");
                out.push_str(t);
            }
        }
    }
    Some(out)
}

/// An equation side: collected by parameters if possible, else grouped by stress field.
pub fn side(p: &Poly, s: Style) -> String {
    collected(p, s).unwrap_or_else(|| grouped(p, s))
}

/// A monomial without its coefficient: (numerator, denominator) factor lists.
fn factors(m: &Monomial, s: Style) -> (Vec<String>, Vec<String>) {
    let mut atoms: Vec<(&Atom, &i32)> = m.0.iter().collect();
    atoms.sort_by_key(|(a, _)| display_order(**a));
    let (mut num, mut den) = (Vec::new(), Vec::new());
    for (a, n) in atoms {
        // 1/r is stored as InvR^+1.
        let n = if *a == Atom::InvR { -*n } else { *n };
        let name = atom_name(*a, s);
        if n > 0 {
            num.push(power(name, n, *a, s));
        } else {
            den.push(power(name, -n, *a, s));
        }
    }
    (num, den)
}

fn coef_str(c: Rational64) -> String {
    if *c.denom() == 1 {
        c.numer().to_string()
    } else {
        format!("{}/{}", c.numer(), c.denom())
    }
}

/// One term with a non-negative coefficient `c` (the sign is printed by the caller).
fn term_str(c: Rational64, m: &Monomial, s: Style) -> String {
    let (num, den) = factors(m, s);
    let one = Rational64::new(1, 1);
    let mut numer = num.join(" ");
    if c != one || numer.is_empty() {
        let cs = coef_str(c);
        numer = if numer.is_empty() {
            cs
        } else {
            format!("{cs} {numer}")
        };
    }
    if den.is_empty() {
        return numer;
    }
    let d = den.join(" ");
    match s {
        Style::Text => {
            let d = if den.len() > 1 { format!("({d})") } else { d };
            format!("{numer}/{d}")
        }
        Style::Latex => format!("\\frac{{{numer}}}{{{d}}}"),
    }
}

fn sort_terms(p: &Poly) -> Vec<(Monomial, Rational64)> {
    let mut v: Vec<(Monomial, Rational64)> = p.0.iter().map(|(m, c)| (m.clone(), *c)).collect();
    v.sort_by_key(|(m, _)| {
        let first = m.0.keys().map(|a| display_order(*a)).min().unwrap_or(0);
        let deg: i32 = m.0.values().map(|n| n.abs()).sum();
        (first, deg, format!("{m:?}"))
    });
    v
}

/// A sum, with signs, terms in a readable order.
pub fn poly(p: &Poly, s: Style) -> String {
    if p.is_zero() {
        return "0".into();
    }
    let mut out = String::new();
    let zero = Rational64::new(0, 1);
    for (i, (m, c)) in sort_terms(p).iter().enumerate() {
        let neg = *c < zero;
        let t = term_str(if neg { -*c } else { *c }, m, s);
        match (i, neg) {
            (0, false) => out.push_str(&t),
            (0, true) => {
                out.push('-');
                out.push_str(&t);
            }
            (_, false) => {
                out.push_str(" + ");
                out.push_str(&t);
            }
            (_, true) => {
                out.push_str(" - ");
                out.push_str(&t);
            }
        }
    }
    out
}

fn paren(p: &Poly, s: Style) -> String {
    let t = poly(p, s);
    if p.0.len() > 1 {
        format!("({t})")
    } else {
        t
    }
}

/// The largest common monomial of a sum of two or more terms, and the rest.
fn common_split(p: &Poly) -> Option<(Monomial, Poly)> {
    let g = p.common_factor();
    (!g.0.is_empty() && p.0.len() >= 2).then(|| {
        let rest = p.mul_monomial(&g.inv());
        (g, rest)
    })
}

/// A sum with the largest common monomial factored out: `(1 + r'^2) (2/r + r'/(H - z))`.
pub fn factored(p: &Poly, s: Style) -> String {
    match common_split(p) {
        Some((g, rest)) => {
            let gs = poly(&Poly::term(Rational64::new(1, 1), g), s);
            format!("{gs} {}", paren(&rest, s))
        }
        None => poly(p, s),
    }
}

/// `factored` when a common factor exists, else the sum in parentheses.
fn factored_or_paren(p: &Poly, s: Style) -> String {
    if common_split(p).is_some() {
        factored(p, s)
    } else {
        paren(p, s)
    }
}

/// A sum grouped by stress field, in the way the reference writes eq. (18):
/// terms carrying P', P or tau (to the first power, not differentiated) are
/// collected per field, and P and -P' with the same cofactor print as (P - P').
pub fn grouped(p: &Poly, s: Style) -> String {
    let fields = [Field::Pp, Field::P, Field::Tau];
    let mut by_field: BTreeMap<Field, Poly> = BTreeMap::new();
    let mut rest = Poly::zero();
    for (m, c) in &p.0 {
        let hit = fields
            .iter()
            .find(|f| m.exp(Atom::F(**f)) == 1 && m.0.keys().all(|a| !matches!(a, Atom::D(..))));
        match hit {
            Some(f) => {
                let co = by_field.entry(*f).or_default();
                *co = co.add(&Poly::term(*c, m.without(Atom::F(*f))));
            }
            None => rest = rest.add(&Poly::term(*c, m.clone())),
        }
    }
    let mut parts: Vec<String> = Vec::new();
    if !rest.is_zero() {
        parts.push(poly(&rest, s));
    }
    let pp = by_field.get(&Field::Pp).cloned();
    let pr = by_field.get(&Field::P).cloned();
    let mut done = Vec::new();
    if let (Some(a), Some(b)) = (&pp, &pr)
        && a.neg() == *b
    {
        parts.push(format!("(P - P') {}", factored_or_paren(b, s)));
        done.extend([Field::Pp, Field::P]);
    }
    for f in fields {
        if done.contains(&f) {
            continue;
        }
        if let Some(co) = by_field.get(&f) {
            let name = field_name(f, s);
            let body = if co.0.len() == 1 {
                let (m, c) =
                    co.0.iter()
                        .next()
                        .map(|(m, c)| (m.clone(), *c))
                        .unwrap_or_default();
                poly(&Poly::term(c, m.mul(&Monomial::atom(Atom::F(f), 1))), s)
            } else {
                format!("{} {name}", factored_or_paren(co, s))
            };
            parts.push(body);
        }
    }
    let mut out = String::new();
    for (i, part) in parts.iter().enumerate() {
        if i == 0 {
            out.push_str(part);
        } else if let Some(stripped) = part.strip_prefix('-') {
            out.push_str(" - ");
            out.push_str(stripped);
        } else {
            out.push_str(" + ");
            out.push_str(part);
        }
    }
    if out.is_empty() {
        "0".into()
    } else {
        out
    }
}
