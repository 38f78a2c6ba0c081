//! An exact term algebra: sums of monomials with rational coefficients over
//! the atoms the derivations need (sin(theta), kappa1, 1/r, stress fields and
//! their frame derivatives, ...). Atoms carry integer exponents, negative ones
//! included, so dividing by a monomial is exact.

use num_rational::Rational64;
use std::collections::BTreeMap;

/// The stress-model functions a derivation works with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Field {
    /// P', the normal stress along e1.
    Pp,
    /// P, the normal stress along e2 and e3.
    P,
    /// tau, the shear stress between the sheets.
    Tau,
    /// mu(theta).
    Mu,
    /// mu'(theta) = d mu / d theta.
    MuPrime,
}

/// The atoms of the algebra.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Atom {
    /// sin(theta).
    Sin,
    /// cos(theta).
    Cos,
    /// theta itself (small-angle expansions).
    Theta,
    /// kappa1 = d theta/dx^1.
    Kappa1,
    /// kappa3 = d theta/dx^3.
    Kappa3,
    /// 1/r (the hoop terms of the axisymmetric scene).
    InvR,
    /// rho g.
    RhoG,
    /// H - z.
    Hz,
    /// The curvature q of mu(theta) = mu0 (1 - q theta^2/2).
    Q,
    /// sin(beta) of the incline angle beta.
    SinB,
    /// cos(beta) of the incline angle beta.
    CosB,
    /// d theta/dx (coordinate derivative, planar scene).
    ThetaX,
    /// d theta/dz.
    ThetaZ,
    /// r'(z) of a level curve r(z).
    Rp,
    /// r''(z).
    Rpp,
    /// sqrt(1 + r'^2).
    W,
    /// A stress-model function.
    F(Field),
    /// d/dx^a of a stress-model function, a = 1, 2, 3.
    D(u8, Field),
}

/// A product of atoms with integer exponents (no zero exponents stored).
#[derive(Clone, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Monomial(pub BTreeMap<Atom, i32>);

impl Monomial {
    /// The monomial 1.
    pub fn one() -> Self {
        Monomial::default()
    }

    /// One atom to the power n.
    pub fn atom(a: Atom, n: i32) -> Self {
        let mut m = Monomial::default();
        if n != 0 {
            m.0.insert(a, n);
        }
        m
    }

    /// The product of two monomials.
    pub fn mul(&self, other: &Monomial) -> Monomial {
        let mut m = self.clone();
        for (a, n) in &other.0 {
            let e = m.0.entry(*a).or_insert(0);
            *e += n;
            if *e == 0 {
                m.0.remove(a);
            }
        }
        m
    }

    /// The reciprocal.
    pub fn inv(&self) -> Monomial {
        Monomial(self.0.iter().map(|(a, n)| (*a, -n)).collect())
    }

    /// The exponent of an atom (0 when absent).
    pub fn exp(&self, a: Atom) -> i32 {
        self.0.get(&a).copied().unwrap_or(0)
    }

    /// Without the atom.
    pub fn without(&self, a: Atom) -> Monomial {
        let mut m = self.clone();
        m.0.remove(&a);
        m
    }
}

/// A sum of monomials with rational coefficients, in canonical form (no zero
/// coefficients).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Poly(pub BTreeMap<Monomial, Rational64>);

/// Shorthand for a rational number.
pub fn q(n: i64, d: i64) -> Rational64 {
    Rational64::new(n, d)
}

impl Poly {
    /// 0.
    pub fn zero() -> Self {
        Poly::default()
    }

    /// A rational constant.
    pub fn constant(c: Rational64) -> Self {
        Poly::term(c, Monomial::one())
    }

    /// An integer constant.
    pub fn int(n: i64) -> Self {
        Poly::constant(q(n, 1))
    }

    /// c times a monomial.
    pub fn term(c: Rational64, m: Monomial) -> Self {
        let mut p = Poly::zero();
        if c != q(0, 1) {
            p.0.insert(m, c);
        }
        p
    }

    /// One atom.
    pub fn atom(a: Atom) -> Self {
        Poly::term(q(1, 1), Monomial::atom(a, 1))
    }

    /// One atom to an integer power.
    pub fn atom_pow(a: Atom, n: i32) -> Self {
        Poly::term(q(1, 1), Monomial::atom(a, n))
    }

    /// True for 0.
    pub fn is_zero(&self) -> bool {
        self.0.is_empty()
    }

    fn add_term(&mut self, m: Monomial, c: Rational64) {
        let e = self.0.entry(m.clone()).or_insert(q(0, 1));
        *e += c;
        if *e == q(0, 1) {
            self.0.remove(&m);
        }
    }

    /// Sum.
    pub fn add(&self, o: &Poly) -> Poly {
        let mut p = self.clone();
        for (m, c) in &o.0 {
            p.add_term(m.clone(), *c);
        }
        p
    }

    /// Difference.
    pub fn sub(&self, o: &Poly) -> Poly {
        self.add(&o.neg())
    }

    /// Negation.
    pub fn neg(&self) -> Poly {
        self.scale(q(-1, 1))
    }

    /// Times a rational.
    pub fn scale(&self, c: Rational64) -> Poly {
        let mut p = Poly::zero();
        for (m, k) in &self.0 {
            p.add_term(m.clone(), *k * c);
        }
        p
    }

    /// Times a monomial.
    pub fn mul_monomial(&self, mono: &Monomial) -> Poly {
        let mut p = Poly::zero();
        for (m, k) in &self.0 {
            p.add_term(m.mul(mono), *k);
        }
        p
    }

    /// Product.
    pub fn mul(&self, o: &Poly) -> Poly {
        let mut p = Poly::zero();
        for (m1, c1) in &self.0 {
            for (m2, c2) in &o.0 {
                p.add_term(m1.mul(m2), *c1 * *c2);
            }
        }
        p
    }

    /// Power with a non-negative integer exponent.
    pub fn pow(&self, n: u32) -> Poly {
        (0..n).fold(Poly::int(1), |acc, _| acc.mul(self))
    }

    /// Replace every occurrence of `atom` (with a non-negative exponent) by `by`.
    /// Negative exponents of `atom` are left alone unless `by` is a single
    /// monomial, whose inverse is then used.
    pub fn subst(&self, atom: Atom, by: &Poly) -> Poly {
        let single = (by.0.len() == 1)
            .then(|| by.0.iter().next().map(|(m, c)| (m.clone(), *c)))
            .flatten();
        let mut out = Poly::zero();
        for (m, c) in &self.0 {
            let n = m.exp(atom);
            let rest = Poly::term(*c, m.without(atom));
            let factor = if n >= 0 {
                by.pow(n as u32)
            } else if let Some((bm, bc)) = &single {
                let inv = Poly::term(q(1, 1) / *bc, bm.inv());
                inv.pow((-n) as u32)
            } else {
                Poly::atom_pow(atom, n)
            };
            out = out.add(&rest.mul(&factor));
        }
        out
    }

    /// The parts linear in `atom`: self = atom * a + b, or None if `atom`
    /// appears with another exponent.
    pub fn linear_in(&self, atom: Atom) -> Option<(Poly, Poly)> {
        let (mut a, mut b) = (Poly::zero(), Poly::zero());
        for (m, c) in &self.0 {
            match m.exp(atom) {
                0 => b.add_term(m.clone(), *c),
                1 => a.add_term(m.without(atom), *c),
                _ => return None,
            }
        }
        Some((a, b))
    }

    /// Apply sin^2 + cos^2 = 1 (and W^2 = 1 + r'^2 where asked) until nothing
    /// changes: pairs c m sin^2 + c m cos^2 merge into c m.
    pub fn simplify(&self) -> Poly {
        let mut p = self.clone();
        loop {
            let mut changed = false;
            let keys: Vec<(Monomial, Rational64)> =
                p.0.iter().map(|(m, c)| (m.clone(), *c)).collect();
            for (m, c) in keys {
                if m.exp(Atom::Sin) >= 2 {
                    let mut partner = m.clone();
                    let s = partner.exp(Atom::Sin) - 2;
                    let cc = partner.exp(Atom::Cos) + 2;
                    if s == 0 {
                        partner.0.remove(&Atom::Sin);
                    } else {
                        partner.0.insert(Atom::Sin, s);
                    }
                    partner.0.insert(Atom::Cos, cc);
                    if p.0.get(&partner) == Some(&c) {
                        let mut merged = partner.clone();
                        if cc - 2 == 0 {
                            merged.0.remove(&Atom::Cos);
                        } else {
                            merged.0.insert(Atom::Cos, cc - 2);
                        }
                        p.add_term(m.clone(), -c);
                        p.add_term(partner, -c);
                        p.add_term(merged, c);
                        changed = true;
                        break;
                    }
                }
            }
            if !changed {
                return p;
            }
        }
    }

    /// The largest monomial dividing every term (atoms common to all terms,
    /// at their smallest exponent, when that exponent has the same sign everywhere).
    pub fn common_factor(&self) -> Monomial {
        let mut it = self.0.keys();
        let Some(first) = it.next() else {
            return Monomial::one();
        };
        let mut g = first.clone();
        for m in it {
            let mut next = Monomial::one();
            for (a, n) in &g.0 {
                let k = m.exp(*a);
                if k != 0 && k.signum() == n.signum() {
                    next.0
                        .insert(*a, if *n > 0 { (*n).min(k) } else { (*n).max(k) });
                }
            }
            g = next;
        }
        g
    }

    /// Keep the terms whose weight, the sum of exponent x weight over the
    /// atoms, equals `order`; atoms not listed weigh 0.
    pub fn at_order(&self, weights: &[(Atom, i32)], order: i32) -> Poly {
        let w = |m: &Monomial| -> i32 { weights.iter().map(|(a, k)| m.exp(*a) * k).sum() };
        Poly(
            self.0
                .iter()
                .filter(|(m, _)| w(m) == order)
                .map(|(m, c)| (m.clone(), *c))
                .collect(),
        )
    }

    /// The lowest weight present.
    pub fn lowest_order(&self, weights: &[(Atom, i32)]) -> Option<i32> {
        self.0
            .keys()
            .map(|m| weights.iter().map(|(a, k)| m.exp(*a) * k).sum())
            .min()
    }

    /// The value of each term at the given atom values.
    fn term_values<'a>(&'a self, value: &'a dyn Fn(Atom) -> f64) -> impl Iterator<Item = f64> + 'a {
        self.0.iter().map(move |(m, c)| {
            let coef = *c.numer() as f64 / *c.denom() as f64;
            m.0.iter()
                .fold(coef, |acc, (a, n)| acc * value(*a).powi(*n))
        })
    }

    /// Evaluate with numeric values for the atoms.
    pub fn eval(&self, value: &dyn Fn(Atom) -> f64) -> f64 {
        self.term_values(value).sum()
    }

    /// The sum of |terms| at the given values (the scale of rounding).
    pub fn eval_scale(&self, value: &dyn Fn(Atom) -> f64) -> f64 {
        self.term_values(value).map(f64::abs).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pythagoras_and_substitution() {
        let s = Poly::atom(Atom::Sin);
        let c = Poly::atom(Atom::Cos);
        let k = Poly::atom(Atom::Kappa1);
        let e = s.mul(&s).mul(&k).add(&c.mul(&c).mul(&k)).simplify();
        assert_eq!(e, k);
        let x = Poly::atom(Atom::Rp).add(&Poly::int(1));
        let e = Poly::atom_pow(Atom::Theta, 2).subst(Atom::Theta, &x);
        assert_eq!(e, x.mul(&x));
        let (a, b) = Poly::atom(Atom::Kappa1)
            .mul(&Poly::atom(Atom::Hz))
            .add(&s)
            .linear_in(Atom::Kappa1)
            .unwrap();
        assert_eq!(a, Poly::atom(Atom::Hz));
        assert_eq!(b, s);
    }
}
