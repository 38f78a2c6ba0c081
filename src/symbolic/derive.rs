//! Derivations: from the frame ansatz to the connection coefficients, from
//! the general moving-frame divergence to the component equations of
//! div(sigma) = F, and the reference's steps from there (constitutive law,
//! hydrostatic pressure, solving for kappa1, the curve form, eliminating
//! dP/dx^3, the small-angle expansion).

use super::term::{q, Atom, Field, Monomial, Poly};
use crate::model::geometry::Geometry;

/// An equation lhs = rhs together with the factors that relate it to the
/// force balance it came from: lhs - rhs = sum_c factors[c] R_c, where
/// R = div(sigma) - F along (e1, e2, e3). The numeric checks use them.
#[derive(Clone, Debug, PartialEq)]
pub struct Equation {
    /// Left-hand side.
    pub lhs: Poly,
    /// Right-hand side.
    pub rhs: Poly,
    /// Which component of div(sigma) = F it mainly is (0, 1, 2 for e1, e2, e3).
    pub component: usize,
    /// lhs - rhs = sum_c factors[c] R_c.
    pub factors: [Poly; 3],
}

impl Equation {
    /// lhs - rhs.
    pub fn residual(&self) -> Poly {
        self.lhs.sub(&self.rhs)
    }

    /// True when lhs - rhs is identically zero.
    pub fn is_identity(&self) -> bool {
        self.residual().simplify().is_zero()
    }

    fn map(&self, f: impl Fn(&Poly) -> Poly) -> Equation {
        Equation {
            lhs: f(&self.lhs).simplify(),
            rhs: f(&self.rhs).simplify(),
            component: self.component,
            factors: self.factors.clone().map(|p| f(&p).simplify()),
        }
    }

    /// Substitute an atom everywhere.
    pub fn subst(&self, a: Atom, by: &Poly) -> Equation {
        self.map(|p| p.subst(a, by))
    }
}

/// The SFS frame ansatz in local components (e_h, e_2, e_z):
/// e1 = sin(theta) e_h + cos(theta) e_z, e2 = e_2, e3 = -cos(theta) e_h + sin(theta) e_z.
pub fn frame_ansatz() -> [[Poly; 3]; 3] {
    let (s, c) = (Poly::atom(Atom::Sin), Poly::atom(Atom::Cos));
    let (z, o) = (Poly::zero(), Poly::int(1));
    [
        [s.clone(), z.clone(), c.clone()],
        [z.clone(), o, z.clone()],
        [c.neg(), z, s],
    ]
}

/// d/dtheta of a frame component (a polynomial in sin and cos).
fn d_theta(p: &Poly) -> Poly {
    let mut out = Poly::zero();
    for (m, c) in &p.0 {
        let (ns, nc) = (m.exp(Atom::Sin), m.exp(Atom::Cos));
        let rest = m.without(Atom::Sin).without(Atom::Cos);
        if ns != 0 {
            let mono = rest
                .mul(&Monomial::atom(Atom::Sin, ns - 1))
                .mul(&Monomial::atom(Atom::Cos, nc + 1));
            out = out.add(&Poly::term(*c * q(ns as i64, 1), mono));
        }
        if nc != 0 {
            let mono = rest
                .mul(&Monomial::atom(Atom::Sin, ns + 1))
                .mul(&Monomial::atom(Atom::Cos, nc - 1));
            out = out.add(&Poly::term(-*c * q(nc as i64, 1), mono));
        }
    }
    out
}

/// d theta / dx^a: kappa1, 0 (symmetry), kappa3.
fn d_theta_along(a: usize) -> Poly {
    match a {
        0 => Poly::atom(Atom::Kappa1),
        2 => Poly::atom(Atom::Kappa3),
        _ => Poly::zero(),
    }
}

/// The connection coefficients connection[a][b][c] = e_c . (grad_{e_a} e_b),
/// derived from the frame ansatz: grad_{e_a} e_b = (d e_b/d theta) d theta/dx^a
/// + the hoop term (u^phi / r)(v^r e_phi - v^phi e_r) of the axisymmetric scene.
pub fn connection(geometry: Geometry) -> [[[Poly; 3]; 3]; 3] {
    let e = frame_ansatz();
    let inv_r = Poly::atom(Atom::InvR);
    std::array::from_fn(|a| {
        std::array::from_fn(|b| {
            let mut d: [Poly; 3] =
                std::array::from_fn(|k| d_theta(&e[b][k]).mul(&d_theta_along(a)));
            if geometry == Geometry::Axisymmetric {
                let u_phi = e[a][1].mul(&inv_r);
                d[0] = d[0].sub(&u_phi.mul(&e[b][1]));
                d[1] = d[1].add(&u_phi.mul(&e[b][0]));
            }
            std::array::from_fn(|c| {
                (0..3)
                    .fold(Poly::zero(), |acc, k| acc.add(&e[c][k].mul(&d[k])))
                    .simplify()
            })
        })
    })
}

/// d_a of an SFS stress component s_ab (a symbolic derivative atom).
fn d_stress(a: usize, f: Option<Field>) -> Poly {
    match (a, f) {
        (1, _) | (_, None) => Poly::zero(), // d/dx^2 = 0 by symmetry
        (_, Some(f)) => Poly::atom(Atom::D(a as u8 + 1, f)),
    }
}

/// Which field sits at s_ab of `eq:stressr`.
fn sfs_field(a: usize, b: usize) -> Option<Field> {
    match (a.min(b), a.max(b)) {
        (0, 0) => Some(Field::Pp),
        (1, 1) | (2, 2) => Some(Field::P),
        (1, 2) => Some(Field::Tau),
        _ => None,
    }
}

/// The components of div(sigma) = F in the SFS basis for sigma of
/// `eq:stressr`, from the general moving-frame formula and the derived
/// connection coefficients. `incline` tilts gravity along e2 (planar inclined plane).
// The index loops mirror the moving-frame formula term by term.
#[allow(clippy::needless_range_loop)]
pub fn balance(geometry: Geometry, incline: bool) -> [Equation; 3] {
    let gam = connection(geometry);
    let s = |a: usize, b: usize| {
        sfs_field(a, b)
            .map(|f| Poly::atom(Atom::F(f)))
            .unwrap_or_default()
    };
    let div_e: Vec<Poly> = (0..3)
        .map(|a| (0..3).fold(Poly::zero(), |acc, i| acc.add(&gam[i][a][i])))
        .collect();
    let rho_g = Poly::atom(Atom::RhoG);
    let (cb, sb) = if incline {
        (Poly::atom(Atom::CosB), Poly::atom(Atom::SinB))
    } else {
        (Poly::int(1), Poly::zero())
    };
    // F = -rho g (cos(beta) e_z + sin(beta) e2), projected: e_c . e_z = ansatz z-component.
    let e = frame_ansatz();
    std::array::from_fn(|c| {
        let mut lhs = Poly::zero();
        for a in 0..3 {
            lhs = lhs.add(&d_stress(a, sfs_field(a, c)));
            lhs = lhs.add(&s(a, c).mul(&div_e[a]));
            for b in 0..3 {
                lhs = lhs.add(&s(a, b).mul(&gam[a][b][c]));
            }
        }
        let along_2 = if c == 1 { sb.clone() } else { Poly::zero() };
        let rhs = rho_g.mul(&cb.mul(&e[c][2]).add(&along_2)).neg();
        Equation {
            lhs: lhs.simplify(),
            rhs: rhs.simplify(),
            component: c,
            factors: std::array::from_fn(|k| if k == c { Poly::int(1) } else { Poly::zero() }),
        }
    })
}

/// The constitutive law `eq:23`: tau = mu(theta) P (d tau/dx^a = mu' kappa_a P
/// + mu dP/dx^a); with `nu_one`, P' = P; with `mu_constant`, mu' = 0.
pub fn constitutive(eqs: &[Equation; 3], nu_one: bool, mu_constant: bool) -> [Equation; 3] {
    let mu = Poly::atom(Atom::F(Field::Mu));
    let mup = Poly::atom(Atom::F(Field::MuPrime));
    let p = Poly::atom(Atom::F(Field::P));
    eqs.clone().map(|eq| {
        let mut e = eq.subst(Atom::F(Field::Tau), &mu.mul(&p));
        for a in [1u8, 3] {
            let dtheta = d_theta_along(a as usize - 1);
            let dtau = mup
                .mul(&dtheta)
                .mul(&p)
                .add(&mu.mul(&Poly::atom(Atom::D(a, Field::P))));
            e = e.subst(Atom::D(a, Field::Tau), &dtau);
            if nu_one {
                e = e.subst(Atom::D(a, Field::Pp), &Poly::atom(Atom::D(a, Field::P)));
            }
        }
        if nu_one {
            e = e.subst(Atom::F(Field::Pp), &p);
        }
        if mu_constant {
            e = e.subst(Atom::F(Field::MuPrime), &Poly::zero());
        }
        e
    })
}

/// Hydrostatic pressure P = rho g cos(beta) (H - z): dP/dx^a = -rho g cos(beta) e_a . e_z.
pub fn hydrostatic(eqs: &[Equation; 3], incline: bool) -> [Equation; 3] {
    let cb = if incline {
        Poly::atom(Atom::CosB)
    } else {
        Poly::int(1)
    };
    let rg = Poly::atom(Atom::RhoG).mul(&cb);
    let e = frame_ansatz();
    eqs.clone().map(|eq| {
        let mut eq = eq.subst(Atom::F(Field::P), &rg.mul(&Poly::atom(Atom::Hz)));
        for a in [0usize, 2] {
            eq = eq.subst(Atom::D(a as u8 + 1, Field::P), &rg.mul(&e[a][2]).neg());
        }
        eq
    })
}

/// Straight sheets z = const (theta = pi/2, kappa1 = kappa3 = 0).
pub fn horizontal_sheets(eqs: &[Equation; 3]) -> [Equation; 3] {
    eqs.clone().map(|eq| {
        eq.subst(Atom::Sin, &Poly::int(1))
            .subst(Atom::Cos, &Poly::zero())
            .subst(Atom::Kappa1, &Poly::zero())
            .subst(Atom::Kappa3, &Poly::zero())
    })
}

/// Solve an equation linear in `atom` for it: atom = -B/A, with A a single monomial.
pub fn solve_for(eq: &Equation, atom: Atom) -> Option<Equation> {
    let (a, b) = eq.residual().simplify().linear_in(atom)?;
    if a.0.len() != 1 {
        return None;
    }
    let (m, c) = a.0.iter().next().map(|(m, c)| (m.clone(), *c))?;
    let inv = Poly::term(q(1, 1) / c, m.inv());
    Some(Equation {
        lhs: Poly::atom(atom),
        rhs: b.neg().mul(&inv).simplify(),
        component: eq.component,
        factors: eq.factors.clone().map(|f| f.mul(&inv).simplify()),
    })
}

/// Divide both sides by a monomial (and flip signs with `sign`).
pub fn divide(eq: &Equation, by: &Monomial, sign: i64) -> Equation {
    let inv = Poly::term(q(sign, 1), by.inv());
    eq.map(|p| p.mul(&inv))
}

/// The curve form `eq:25`: sin(theta) = r'/W, cos(theta) = 1/W, kappa1 = r''/W^3,
/// W = sqrt(1 + r'^2); multiplied through by W^3.
pub fn curve_form(eq: &Equation) -> Equation {
    let w = |n: i32| Poly::atom_pow(Atom::W, n);
    eq.subst(Atom::Sin, &Poly::atom(Atom::Rp).mul(&w(-1)))
        .subst(Atom::Cos, &w(-1))
        .subst(Atom::Kappa1, &Poly::atom(Atom::Rpp).mul(&w(-3)))
        .map(|p| p.mul(&w(3)))
}

/// Eliminate `atom` from `target` with `source` solved for it. The result
/// is target - (a_t / A) source, where a_t and A are the coefficients of the
/// atom in target and source.
pub fn eliminate(source: &Equation, target: &Equation, atom: Atom) -> Option<Equation> {
    let solved = solve_for(source, atom)?;
    let (a_t, _) = target.residual().simplify().linear_in(atom)?;
    let (a_s, _) = source.residual().simplify().linear_in(atom)?;
    let (m, c) = a_s.0.iter().next().map(|(m, c)| (m.clone(), *c))?;
    let ratio = a_t.mul(&Poly::term(q(1, 1) / c, m.inv()));
    let mut e = target.subst(atom, &solved.rhs);
    e.factors = std::array::from_fn(|k| {
        target.factors[k]
            .sub(&ratio.mul(&source.factors[k]))
            .simplify()
    });
    Some(e)
}

/// The small-angle expansion of `eq:full` for mu = mu0 (1 - q theta^2/2)
/// (`eq:28`): mu'/mu = -q theta - q^2 theta^3/2 + ..., sin, cos to third
/// order, kappa1 = sin d_x theta + cos d_z theta, kappa3 = -cos d_x theta +
/// sin d_z theta; keeps the lowest order with weights theta ~ d_z theta ~ eps,
/// d_x theta ~ 1 (theta = x g(z) with x small).
pub fn small_angle(eq: &Equation) -> Equation {
    let t = Poly::atom(Atom::Theta);
    let (tx, tz) = (Poly::atom(Atom::ThetaX), Poly::atom(Atom::ThetaZ));
    let qq = Poly::atom(Atom::Q);
    let (s, c) = (Poly::atom(Atom::Sin), Poly::atom(Atom::Cos));
    let mu = Poly::atom(Atom::F(Field::Mu));
    let dlnmu = qq
        .mul(&t)
        .neg()
        .sub(&qq.mul(&qq).mul(&t.pow(3)).scale(q(1, 2)));
    let sin3 = t.sub(&t.pow(3).scale(q(1, 6)));
    let cos2 = Poly::int(1).sub(&t.pow(2).scale(q(1, 2)));
    let e = eq
        .subst(Atom::F(Field::MuPrime), &mu.mul(&dlnmu))
        .subst(Atom::Kappa1, &s.mul(&tx).add(&c.mul(&tz)))
        .subst(Atom::Kappa3, &c.mul(&tx).neg().add(&s.mul(&tz)))
        .subst(Atom::Sin, &sin3)
        .subst(Atom::Cos, &cos2);
    let weights = [(Atom::Theta, 1), (Atom::ThetaZ, 1), (Atom::ThetaX, 0)];
    let r = e.residual();
    let order = r.lowest_order(&weights).unwrap_or(0);
    Equation {
        lhs: r.at_order(&weights, order),
        rhs: Poly::zero(),
        component: eq.component,
        factors: e.factors,
    }
}
