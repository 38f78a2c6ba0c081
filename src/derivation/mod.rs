//! Running a scene file: the symbolic derivation step by step, then every
//! numerical check with its measured figure, then a verdict.

use crate::error::{Error, Result};
use crate::expr::Expr;
use crate::kernel::check::run_check;
use crate::kernel::divergence::{div_cartesian, frame_and_stress};
use crate::kernel::frame::ShearFreeFrame;
use crate::kernel::residual::run_residual;
use crate::model::constitutive::Pressure;
use crate::model::foliation::{Foliation, LevelSet};
use crate::model::geometry::Geometry;
use crate::model::stress::StressModel;
use crate::numerics::rng::SplitMix64 as Rng;
use crate::symbolic::derive::{self, Equation};
use crate::symbolic::print::{self, Style};
use crate::symbolic::term::{Atom, Field, Monomial, Poly};
use num_dual::Dual64;
use scene::{CheckSpec, Scene};
use serde::Serialize;

pub mod scene;
mod steps;
pub use steps::STEPS;

/// One printed equation.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct PrintedEquation {
    /// e1, e2 or e3.
    pub component: String,
    /// Plain text.
    pub text: String,
    /// LaTeX.
    pub latex: String,
    /// Satisfied identically (0 = 0).
    pub identity: bool,
}

/// One step of the derivation.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct StepReport {
    /// Step name.
    pub name: String,
    /// What it does.
    pub description: String,
    /// The equations after it.
    pub equations: Vec<PrintedEquation>,
    /// Whether the step is exact (checked numerically) or an approximation.
    pub exact: bool,
}

/// One numerical check.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct CheckReport {
    /// Kind of check.
    pub kind: String,
    /// What was measured, in words and figures.
    pub figure: String,
    /// Pass or fail.
    pub pass: bool,
}

/// The whole derivation.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct DerivationReport {
    /// The scene file.
    pub file: String,
    /// Its title.
    pub title: String,
    /// Reference labels.
    pub reference: Vec<String>,
    /// The scene in words.
    pub scene: String,
    /// The derived connection coefficients, "[a][b][c] = ..." (paper indices).
    pub connection: Vec<String>,
    /// The steps.
    pub steps: Vec<StepReport>,
    /// The checks.
    pub checks: Vec<CheckReport>,
    /// True when every check passes.
    pub pass: bool,
    /// The conclusion (printed when every check passes).
    pub conclusion: Option<String>,
}

fn printed(eq: &Equation, arrange: bool) -> PrintedEquation {
    let (l, r) = if arrange {
        print::arrange(&eq.lhs, &eq.rhs)
    } else {
        (eq.lhs.clone(), eq.rhs.clone())
    };
    let identity = eq.is_identity();
    let show = |s: Style| {
        if identity {
            "satisfied identically".to_string()
        } else {
            format!("{} = {}", print::side(&l, s), print::factored(&r, s))
        }
    };
    PrintedEquation {
        component: format!("e{}", eq.component + 1),
        text: show(Style::Text),
        latex: show(Style::Latex),
        identity,
    }
}

struct Derived {
    steps: Vec<(String, String, Vec<Equation>, bool)>,
}

fn run_steps(scene: &Scene) -> Result<Derived> {
    let name = &scene.path;
    let incline = scene.law.as_ref().is_some_and(|l| l.body.incline != 0.0);
    let mut eqs: Vec<Equation> = derive::balance(scene.geometry, incline).to_vec();
    let gravity = if incline {
        "F = -rho g (cos(beta) e_z + sin(beta) e2)"
    } else {
        "F = -rho g e_z"
    };
    let mut steps = vec![(
        "balance".to_string(),
        format!("div(sigma) = F in the SFS basis, {gravity}, from the general moving-frame formula and the derived connection"),
        eqs.clone(),
        true,
    )];
    let need_law = |step: &str| {
        scene.law.as_ref().ok_or_else(|| {
            Error::Invalid(format!(
                "{name}: step `{step}` needs a constitutive law (`stress.mu`)"
            ))
        })
    };
    for st in &scene.file.steps {
        let st = st.get_ref().as_str();
        let fail = |what: &str| Error::Invalid(format!("{name}: step `{st}`: {what}"));
        let e2 = |eqs: &Vec<Equation>| {
            eqs.iter()
                .find(|e| e.component == 1)
                .cloned()
                .ok_or_else(|| fail("no e2 equation left"))
        };
        let replace_e2 = |eqs: &mut Vec<Equation>, e: Equation| {
            if let Some(slot) = eqs.iter_mut().find(|x| x.component == 1) {
                *slot = e;
            }
        };
        let (desc, exact) = match st {
            "constitutive" => {
                let law = need_law(st)?;
                let nu_one = law.nu.as_constant() == Some(1.0);
                let mu_c = law.mu.as_constant().is_some();
                let arr: [Equation; 3] = eqs
                    .clone()
                    .try_into()
                    .map_err(|_| fail("needs the three balance equations"))?;
                eqs = derive::constitutive(&arr, nu_one, mu_c).to_vec();
                let mut d = String::from("tau = mu(theta) P (eq:23)");
                if nu_one {
                    d.push_str(", P' = P (nu = 1)");
                }
                d.push_str(if mu_c {
                    ", mu constant"
                } else {
                    ", mu depends on theta: dmu/dx^a = mu' kappa_a"
                });
                (d, true)
            }
            "hydrostatic" => {
                let law = need_law(st)?;
                if !matches!(law.pressure, Pressure::Hydrostatic) {
                    return Err(fail("the stress section's pressure is not `hydrostatic`"));
                }
                let arr: [Equation; 3] = eqs
                    .clone()
                    .try_into()
                    .map_err(|_| fail("needs the three balance equations"))?;
                eqs = derive::hydrostatic(&arr, incline).to_vec();
                (
                    if incline {
                        "hydrostatic overburden P = rho g cos(beta) (H - z)".to_string()
                    } else {
                        "hydrostatic pressure P = rho g (H - z): dP/dx^a = -rho g e_a . e_z"
                            .to_string()
                    },
                    true,
                )
            }
            "horizontal-sheets" => {
                let arr: [Equation; 3] = eqs
                    .clone()
                    .try_into()
                    .map_err(|_| fail("needs the three balance equations"))?;
                eqs = derive::horizontal_sheets(&arr).to_vec();
                (
                    "straight sheets z = const: theta = pi/2, kappa1 = kappa3 = 0".into(),
                    true,
                )
            }
            "no-gravity" => {
                eqs = eqs
                    .iter()
                    .map(|e| e.subst(Atom::RhoG, &Poly::zero()))
                    .collect();
                ("no gravity: rho g = 0".into(), true)
            }
            "solve-kappa1" => {
                let e = derive::solve_for(&e2(&eqs)?, Atom::Kappa1).ok_or_else(|| {
                    fail("e2 is not linear in kappa1 with a monomial coefficient")
                })?;
                replace_e2(&mut eqs, e);
                (
                    "e2 solved for the curvature kappa1 of the sheets".into(),
                    true,
                )
            }
            "curve" => {
                let c = derive::curve_form(&e2(&eqs)?);
                let e = derive::solve_for(&c, Atom::Rpp)
                    .ok_or_else(|| fail("the curve form is not linear in r''"))?;
                replace_e2(&mut eqs, e);
                ("a sheet as a curve r(z): sin(theta) = r'/W, cos(theta) = 1/W, kappa1 = r''/W^3, W = sqrt(1 + r'^2) (eq:25)".into(), true)
            }
            "eliminate-dP/dx3" => {
                let src = e2(&eqs)?;
                let tgt = eqs
                    .iter()
                    .find(|e| e.component == 2)
                    .cloned()
                    .ok_or_else(|| fail("no e3 equation"))?;
                let e = derive::eliminate(&src, &tgt, Atom::D(3, Field::P))
                    .ok_or_else(|| fail("cannot solve e2 for dP/dx^3"))?;
                eqs = vec![e];
                ("dP/dx^3 from e2 substituted into e3".into(), true)
            }
            "divide-by-tau" => {
                let m = Monomial::atom(Atom::F(Field::Mu), 1)
                    .mul(&Monomial::atom(Atom::RhoG, 1))
                    .mul(&Monomial::atom(Atom::Hz, 1));
                let e = derive::divide(&e2(&eqs)?, &m, 1);
                replace_e2(&mut eqs, e);
                eqs.retain(|e| e.component == 1 || !e.is_identity());
                ("e2 divided by tau = mu rho g (H - z): mu' kappa3/mu = d ln mu/dx^3, kappa1 = d theta/dx^1".into(), true)
            }
            "solve-mu" => {
                let e = derive::solve_for(&e2(&eqs)?, Atom::F(Field::Mu))
                    .ok_or_else(|| fail("e2 is not linear in mu"))?;
                replace_e2(&mut eqs, e);
                ("e2 solved for the friction mu".into(), true)
            }
            "small-angle" => {
                let e = derive::small_angle(&e2(&eqs)?);
                eqs = vec![e];
                (
                    "small theta with mu = mu0 (1 - q theta^2/2) (eq:28): mu'/mu = -q theta + O(theta^3), lowest order with theta ~ d_z theta ~ eps, d_x theta ~ 1".into(),
                    false,
                )
            }
            other => return Err(fail(&format!("unknown step `{other}`"))),
        };
        steps.push((st.to_string(), desc, eqs.clone(), exact));
    }
    Ok(Derived { steps })
}

/// Numeric values of the atoms at a point, from the AD frame and stress.
struct AtomValues {
    theta: f64,
    kappa: [f64; 2],
    inv_r: f64,
    rho_g: f64,
    hz: f64,
    incline: f64,
    stress: [f64; 3],
    d: [[f64; 3]; 3],
    mu: [f64; 2],
}

impl AtomValues {
    fn get(&self, a: Atom) -> f64 {
        let (s, c) = self.theta.sin_cos();
        match a {
            Atom::Sin => s,
            Atom::Cos => c,
            Atom::Theta => self.theta,
            Atom::Kappa1 => self.kappa[0],
            Atom::Kappa3 => self.kappa[1],
            Atom::InvR => self.inv_r,
            Atom::RhoG => self.rho_g,
            Atom::Hz => self.hz,
            Atom::SinB => self.incline.sin(),
            Atom::CosB => self.incline.cos(),
            Atom::Rp => s / c,
            Atom::W => 1.0 / c,
            Atom::Rpp => self.kappa[0] / (c * c * c),
            Atom::F(Field::Pp) => self.stress[0],
            Atom::F(Field::P) => self.stress[1],
            Atom::F(Field::Tau) => self.stress[2],
            Atom::F(Field::Mu) => self.mu[0],
            Atom::F(Field::MuPrime) => self.mu[1],
            Atom::D(a, f) => {
                let k = match f {
                    Field::Pp => 0,
                    Field::P => 1,
                    Field::Tau => 2,
                    _ => return f64::NAN,
                };
                self.d[k][(a - 1) as usize]
            }
            Atom::Q | Atom::ThetaX | Atom::ThetaZ => f64::NAN,
        }
    }
}

/// Print a small figure as a bound when it is at rounding level, so that
/// reports are stable across machines.
pub fn figure(v: f64, floor: f64) -> String {
    if v == 0.0 {
        "0 (exactly)".to_string()
    } else if v.is_nan() {
        "NaN (a value was not a number)".to_string()
    } else if v < floor {
        format!("< {floor:.0e}")
    } else {
        format!("{v:.2e}")
    }
}

/// The larger of two figures, with NaN latching: once a NaN is seen the
/// figure stays NaN, so that `worst <= tol` fails (`f64::max` drops NaN).
fn worse(worst: f64, x: f64) -> f64 {
    if worst.is_nan() || x.is_nan() {
        f64::NAN
    } else {
        worst.max(x)
    }
}

/// The difference of `value` from `reference` on the mixed scale
/// 1 + |reference|: absolute for references below 1, relative above. The
/// connection table and the Euler-Lagrange check report this figure.
fn mixed_difference(value: f64, reference: f64) -> f64 {
    (value - reference).abs() / (1.0 + reference.abs())
}

fn atoms_at<F: Foliation, S: StressModel>(
    scene: &Scene,
    fol: &F,
    stress: &S,
    mu: Option<&Expr>,
    h: f64,
    z: f64,
) -> Option<(AtomValues, [f64; 3])> {
    let g = scene.geometry;
    let (frame, jet) = frame_and_stress(g, fol, stress, h, z).ok()?;
    let law = scene.law.as_ref();
    let rho_g = law.map(|l| l.body.rho_g).unwrap_or(1.0);
    let incline = law.map(|l| l.body.incline).unwrap_or(0.0);
    let height = law.map(|l| l.height).unwrap_or(0.6);
    let div = div_cartesian(
        g,
        fol,
        stress,
        h,
        z,
        crate::kernel::check::CARTESIAN_AZIMUTH,
    )
    .ok()?;
    let f = crate::model::constitutive::BodyForce { rho_g, incline }.along_frame(frame.theta);
    let r = [div[0] - f[0], div[1] - f[1], div[2] - f[2]];
    let d = std::array::from_fn(|k| std::array::from_fn(|a| frame.d(a, jet.grad[k])));
    let mu = mu
        .map(|m| {
            let v = m.eval(&[Dual64::from_re(frame.theta).derivative()]);
            [v.re, v.eps]
        })
        .unwrap_or([f64::NAN; 2]);
    let vals = AtomValues {
        theta: frame.theta,
        kappa: [frame.kappa1, frame.kappa3],
        inv_r: if g == Geometry::Axisymmetric {
            1.0 / h
        } else {
            f64::NAN
        },
        rho_g,
        hz: height - z,
        incline,
        stress: jet.value,
        d,
        mu,
    };
    Some((vals, r))
}

fn check_steps(scene: &Scene, derived: &Derived, points: usize, tol: f64) -> CheckReport {
    let mut rng = Rng(2006);
    let gr = scene.grid;
    let mut worst = 0.0f64;
    let mut n = 0usize;
    let mut compared = 0usize;
    for _ in 0..points * 4 {
        if n >= points {
            break;
        }
        let h = rng.uniform(gr.a.start.min(gr.a.end), gr.a.start.max(gr.a.end));
        let z = rng.uniform(gr.b.start.min(gr.b.end), gr.b.start.max(gr.b.end));
        let at = match &scene.law {
            Some(l) => atoms_at(scene, &scene.foliation, l, Some(&l.mu), h, z),
            None => atoms_at(scene, &scene.foliation, &scene.fields, None, h, z),
        };
        let Some((vals, r)) = at else { continue };
        n += 1;
        let value = |a: Atom| vals.get(a);
        for (_, _, eqs, exact) in &derived.steps {
            if !exact {
                continue;
            }
            for eq in eqs {
                let sym = eq.residual().eval(&value);
                let expect: f64 = (0..3).map(|c| eq.factors[c].eval(&value) * r[c]).sum();
                let scale = eq.lhs.eval_scale(&value) + eq.rhs.eval_scale(&value) + expect.abs();
                if !(sym.is_finite() && expect.is_finite()) {
                    worst = f64::INFINITY;
                    continue;
                }
                compared += 1;
                if scale > 0.0 {
                    worst = worse(worst, (sym - expect).abs() / scale);
                }
            }
        }
    }
    CheckReport {
        kind: "steps".into(),
        figure: format!(
            "every exact step vs the numerical residual (d_j sigma_ij of the 3D Cartesian field by AD) at {n} random points ({compared} comparisons): max relative difference {} (tol {tol:.0e})",
            figure(worst, 1e-12)
        ),
        pass: n > 0 && compared > 0 && worst <= tol,
    }
}

// The index loops mirror connection[a][b][c] as the paper writes it.
#[allow(clippy::needless_range_loop)]
fn check_connection(g: Geometry, points: usize) -> CheckReport {
    check_connection_table(g, &derive::connection(g), points)
}

// The index loops mirror connection[a][b][c] as the paper writes it.
#[allow(clippy::needless_range_loop)]
fn check_connection_table(g: Geometry, sym: &[[[Poly; 3]; 3]; 3], points: usize) -> CheckReport {
    let mut rng = Rng(18);
    let mut worst = 0.0f64;
    let mut n = 0usize;
    let [hn, zn] = g.coordinate_names();
    while n < points {
        let c: Vec<f64> = (0..6).map(|_| rng.uniform(-1.5, 1.5)).collect();
        let src = format!(
            "{}*sin({}*{hn} + {}*{zn}) + {}*{hn}*{zn} - {hn} + {}*{zn}^2 + {}*cos({zn})",
            c[0], c[1], c[2], c[3], c[4], c[5]
        );
        let Ok(e) = Expr::parse(&src, &[hn, zn], &Default::default()) else {
            continue;
        };
        let fol = LevelSet(e);
        let (h, z) = (rng.uniform(0.2, 2.0), rng.uniform(-1.0, 1.0));
        let Ok(f) = ShearFreeFrame::at(g, &fol, h, z) else {
            continue;
        };
        n += 1;
        let (s, co) = f.theta.sin_cos();
        let value = |a: Atom| match a {
            Atom::Sin => s,
            Atom::Cos => co,
            Atom::Kappa1 => f.kappa1,
            Atom::Kappa3 => f.kappa3,
            Atom::InvR => 1.0 / h,
            _ => f64::NAN,
        };
        for a in 0..3 {
            for b in 0..3 {
                for cc in 0..3 {
                    let d = mixed_difference(sym[a][b][cc].eval(&value), f.connection[a][b][cc]);
                    worst = worse(worst, d);
                }
            }
        }
    }
    CheckReport {
        kind: "connection".into(),
        figure: format!(
            "derived connection coefficients vs AD at {n} random points of random level-set foliations: max difference {}",
            figure(worst, 1e-12)
        ),
        pass: n > 0 && worst <= 1e-12,
    }
}

/// A check that could not run (its parameters were rejected): it fails, with
/// the reason as its figure.
fn not_run(kind: &str, e: Error) -> CheckReport {
    CheckReport {
        kind: kind.into(),
        figure: format!("could not run: {e}"),
        pass: false,
    }
}

fn run_check_spec(scene: &Scene, derived: &Derived, spec: &CheckSpec) -> CheckReport {
    let g = scene.geometry;
    match spec {
        CheckSpec::Divergence { tol } => {
            let pts = scene.grid.points();
            let rep = match &scene.law {
                Some(l) => run_check(g, &scene.foliation, l, &pts, *tol),
                None => run_check(g, &scene.foliation, &scene.fields, &pts, *tol),
            };
            let rep = match rep {
                Ok(r) => r,
                Err(e) => return not_run("divergence", e),
            };
            let s = rep.summary;
            CheckReport {
                kind: "divergence".into(),
                figure: format!(
                    "eq. (18), moving frame and Cartesian divergence at {} grid points ({} undefined, {} ill-conditioned; up to {:.1} digits lost to cancellation): max relative difference per component {} (tol {tol:.0e})",
                    s.points, s.undefined, s.ill_conditioned, s.max_digits_lost, figure(s.max_rel_disagreement, 1e-12)
                ),
                pass: s.agree,
            }
        }
        CheckSpec::Connection { points } => check_connection(g, *points),
        CheckSpec::Steps { points, tol } => check_steps(scene, derived, *points, *tol),
        CheckSpec::Residual { max } => match &scene.law {
            None => CheckReport {
                kind: "residual".into(),
                figure: "needs a constitutive law (stress.mu)".into(),
                pass: false,
            },
            Some(l) => {
                let rep = run_residual(g, &scene.foliation, l, &scene.grid.points());
                let s = rep.summary;
                CheckReport {
                    kind: "residual".into(),
                    figure: format!(
                        "force residual |div(sigma) - F| on {} grid points ({} undefined): max {} (allowed {max:.0e})",
                        s.points, s.undefined, figure(s.max, 1e-12)
                    ),
                    pass: s.undefined == 0 && s.max <= *max,
                }
            }
        },
        CheckSpec::Unger { height, rs } => {
            use crate::studies::unger::{solve, CenterCurve, ChebyshevCurve, Curve, UngerOptions};
            // The study's default options: the check is of what `shearfree unger` runs.
            match solve(*height, *rs, &UngerOptions::default()) {
                Err(e) => CheckReport {
                    kind: "unger".into(),
                    figure: e.to_string(),
                    pass: false,
                },
                Ok(sol) => {
                    let r0 = CenterCurve::new(&sol);
                    let cheb = ChebyshevCurve::fit(|z| r0.state(z).0, 0.0, *height, 40);
                    // eq:24 along the interpolated curve, with kappa1 from the data.
                    let mut worst = 0.0f64;
                    for i in 1..40 {
                        let z = height * (0.05 + 0.85 * i as f64 / 40.0);
                        let c = cheb.r(num_dual::Dual2_64::from_re(z).derivative());
                        let w = (1.0 + c.v1 * c.v1).sqrt();
                        let kappa1 = c.v2 / (w * w * w);
                        let rhs = 2.0 / (c.re * w) + (c.v1 / w) / (height - z);
                        worst = worse(worst, (kappa1 - rhs).abs());
                    }
                    let fen = crate::studies::unger::fenistein_rc(*height, *rs);
                    CheckReport {
                        kind: "unger".into(),
                        figure: format!(
                            "Unger's centre curve for H/Rs = {}: R_c/Rs = {:.4} (Fenistein {:.4}), r'(0) = {:.4}, torque {:.4e}; eq:24 along it: max |kappa1 - 2 cos/r - sin/(H - z)| {}",
                            height / rs, sol.rc / rs, fen / rs, sol.slope_at_bottom, sol.torque, figure(worst, 1e-8)
                        ),
                        pass: worst <= 1e-7,
                    }
                }
            }
        }
        CheckSpec::EulerLagrange { curves } => {
            use crate::studies::unger::{
                alpha_residual, euler_lagrange, euler_lagrange_factor, Curve,
            };
            struct Trial([f64; 4]);
            impl Curve for Trial {
                fn r<D: num_dual::DualNum<Primitive = f64> + Copy>(&self, z: D) -> D {
                    let c = self.0;
                    z * z * c[2] + z * c[1] + c[0] + (z * 3.0).sin() * c[3]
                }
            }
            let mut rng = Rng(26);
            let mut worst = 0.0f64;
            for _ in 0..*curves {
                let t = Trial([
                    rng.uniform(0.5, 1.5),
                    rng.uniform(-1.0, 1.0),
                    rng.uniform(-1.0, 1.0),
                    rng.uniform(-0.2, 0.2),
                ]);
                let z = rng.uniform(0.0, 0.55);
                let c = t.r(Dual64::from_re(z).derivative());
                let el = euler_lagrange(&t, z, 0.6) * euler_lagrange_factor(z, c.re, c.eps, 0.6);
                let ode = alpha_residual(&t, z, 0.6);
                worst = worse(worst, mixed_difference(el, ode));
            }
            CheckReport {
                kind: "euler-lagrange".into(),
                figure: format!(
                    "Euler-Lagrange expression of eq:26 (AD on the Lagrangian) x (1 + r'^2)^(3/2)/((H - z) r^2) vs the eq:alpha residual on {curves} random trial curves: max relative difference {}",
                    figure(worst, 1e-12)
                ),
                pass: worst <= 1e-12,
            }
        }
        CheckSpec::FamilyScan { alpha, tol, height } => {
            let opt = crate::studies::family_scan::ScanOptions {
                height: *height,
                ..Default::default()
            };
            let mu = scene
                .law
                .as_ref()
                .and_then(|l| l.mu.as_constant())
                .unwrap_or(0.4);
            match crate::studies::family_scan::family_scan(alpha, &opt, mu) {
                Err(e) => CheckReport {
                    kind: "family-scan".into(),
                    figure: e.to_string(),
                    pass: false,
                },
                Ok(res) => {
                    let mut pass = true;
                    let mut parts = Vec::new();
                    for r in &res {
                        let fit = r.fitted_exponent.unwrap_or(f64::NAN);
                        let special = r.alpha == 0.0 || r.alpha == 1.0;
                        let ok = if special {
                            r.leading_order_vanishes == Some(true)
                        } else {
                            r.leading_order_vanishes == Some(false)
                                && (fit - (r.alpha - 2.0)).abs() <= *tol
                        };
                        pass &= ok;
                        parts.push(format!(
                            "alpha {}: |R| ~ z^{fit:.3}{}",
                            r.alpha,
                            if special { " (bounded)" } else { "" }
                        ));
                    }
                    CheckReport {
                        kind: "family-scan".into(),
                        figure: format!(
                            "{}; expected alpha - 2 within {tol} except alpha = 0, 1",
                            parts.join(", ")
                        ),
                        pass,
                    }
                }
            }
        }
        CheckSpec::Tension { alpha } => {
            let mut pass = true;
            let mut parts = Vec::new();
            for &a in alpha {
                let t = crate::studies::tension::tension_test(
                    a,
                    1.0,
                    1.0,
                    &crate::studies::tension::DEFAULT_AMPLITUDES,
                    19,
                );
                let t = match t {
                    Ok(t) => t,
                    Err(e) => return not_run("tension", e),
                };
                // Straight sheets (alpha = 1: kappa1 = 0 everywhere) leave P'
                // undetermined; no point compared is a failure, not a pass.
                let Some(frac) = t.negative_fraction else {
                    pass = false;
                    parts.push(format!(
                        "alpha {a}: kappa1 = 0 at all {} points (straight sheets), nothing compared",
                        t.straight
                    ));
                    continue;
                };
                let expect = if a < 1.0 { 1.0 } else { 0.0 };
                pass &= frac == expect;
                parts.push(format!(
                    "alpha {a}: P' < 0 on {:.0}% of the zone",
                    100.0 * frac
                ));
            }
            CheckReport {
                kind: "tension".into(),
                figure: format!(
                    "{} (expected 100% for alpha < 1, 0% for alpha > 1)",
                    parts.join(", ")
                ),
                pass,
            }
        }
        CheckSpec::SmallTheta { q, tol } => {
            use crate::model::field::ScalarField;
            use crate::studies::small_theta::{
                eq30_residual, small_theta_analysis, ResField, SmallThetaOptions,
            };
            let mut pass = true;
            let mut parts = Vec::new();
            let mut rng = Rng(30);
            let mut worst = 0.0f64;
            for &qq in q {
                let field = ResField { q: qq, height: 1.0 };
                for _ in 0..100 {
                    let (x, z) = (rng.uniform(-0.5, 0.5), rng.uniform(0.01, 0.95));
                    let (xd, zd) = crate::kernel::frame::seed2(x, z);
                    let (r, scale) = eq30_residual(field.value(xd, zd), z, qq, 1.0);
                    worst = worse(worst, r.abs() / scale);
                }
                let rep = match small_theta_analysis(&SmallThetaOptions::new(qq)) {
                    Ok(r) => r,
                    Err(e) => return not_run("small-theta", e),
                };
                let fit = rep.fitted_exponent.unwrap_or(f64::NAN);
                pass &= (fit - rep.expected_exponent).abs() <= *tol;
                parts.push(format!(
                    "q {qq}: z^{fit:.4} vs 1/(1+q) = {:.4}",
                    rep.expected_exponent
                ));
            }
            pass &= worst <= 1e-12;
            CheckReport {
                kind: "small-theta".into(),
                figure: format!(
                    "eq:res in eq:30 at 100 random points per q: max relative residual {}; level curves: {}",
                    figure(worst, 1e-12),
                    parts.join(", ")
                ),
                pass,
            }
        }
    }
}

/// Run a scene: derive, check, judge.
pub fn run(scene: &Scene) -> Result<DerivationReport> {
    let derived = run_steps(scene)?;
    let conn = derive::connection(scene.geometry);
    let mut connection = Vec::new();
    for (a, row) in conn.iter().enumerate() {
        for (b, col) in row.iter().enumerate() {
            for (c, p) in col.iter().enumerate() {
                if !p.is_zero() {
                    connection.push(format!(
                        "[{}][{}][{}] = {}",
                        a + 1,
                        b + 1,
                        c + 1,
                        print::poly(p, Style::Text)
                    ));
                }
            }
        }
    }
    let steps = derived
        .steps
        .iter()
        .map(|(name, desc, eqs, exact)| StepReport {
            name: name.clone(),
            description: desc.clone(),
            equations: eqs
                .iter()
                .map(|e| printed(e, name != "balance" && name != "constitutive"))
                .collect(),
            exact: *exact,
        })
        .collect();
    let checks: Vec<CheckReport> = scene
        .file
        .check
        .iter()
        .map(|c| run_check_spec(scene, &derived, c))
        .collect();
    // A file with no numerical check proves nothing: it does not pass.
    let pass = !checks.is_empty() && checks.iter().all(|c| c.pass);
    let fol = &scene.foliation;
    let law = match &scene.law {
        Some(l) => format!(
            "tau = mu(theta) P, P' = nu(theta) P with mu = {}, nu = {}, {}, H = {}, rho g = {}{}",
            l.mu.source(),
            l.nu.source(),
            match &l.pressure {
                Pressure::Hydrostatic => "hydrostatic P".to_string(),
                Pressure::Field(e) => format!("P = {}", e.source()),
            },
            l.height,
            l.body.rho_g,
            if l.body.incline != 0.0 {
                format!(", incline {}", l.body.incline)
            } else {
                String::new()
            }
        ),
        None => format!(
            "P' = {}, P = {}, tau = {}",
            scene.fields.pp.source(),
            scene.fields.p.source(),
            scene.fields.tau.source()
        ),
    };
    Ok(DerivationReport {
        file: scene.path.clone(),
        title: scene.file.title.clone(),
        reference: scene.file.reference.clone(),
        scene: format!(
            "{} scene, {} = {}; stress: {law}",
            scene.geometry,
            fol.kind(),
            fol.source()
        ),
        connection,
        steps,
        checks,
        pass,
        conclusion: scene.file.conclusion.clone(),
    })
}

/// Render a derivation report as text (or with LaTeX equations).
pub fn render(r: &DerivationReport, latex: bool) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(out, "{}", r.title);
    let _ = writeln!(out, "  file: {}", r.file);
    if !r.reference.is_empty() {
        let _ = writeln!(out, "  reference: {}", r.reference.join(", "));
    }
    let _ = writeln!(out, "  {}", r.scene);
    let _ = writeln!(out);
    let _ = writeln!(out, "frame ansatz: e1 = sin(theta) e_h + cos(theta) e_z, e2 = flow direction, e3 = -cos(theta) e_h + sin(theta) e_z");
    let _ = writeln!(out, "connection coefficients e_c . (grad_(e_a) e_b), derived (non-zero entries, paper indices):");
    for c in &r.connection {
        let _ = writeln!(out, "  {c}");
    }
    for (i, s) in r.steps.iter().enumerate() {
        let _ = writeln!(out);
        let _ = writeln!(
            out,
            "{}. {}: {}{}",
            i + 1,
            s.name,
            s.description,
            if s.exact { "" } else { " [approximation]" }
        );
        for e in &s.equations {
            let _ = writeln!(
                out,
                "   {}: {}",
                e.component,
                if latex && !e.identity {
                    &e.latex
                } else {
                    &e.text
                }
            );
        }
    }
    let _ = writeln!(out);
    let _ = writeln!(out, "numerical verification:");
    for c in &r.checks {
        let _ = writeln!(
            out,
            "  [{}] {}: {}",
            if c.pass { "pass" } else { "FAIL" },
            c.kind,
            c.figure
        );
    }
    let passed = r.checks.iter().filter(|c| c.pass).count();
    let _ = writeln!(out);
    if r.pass {
        let _ = writeln!(out, "verdict: PASS ({passed} of {} checks)", r.checks.len());
        if let Some(c) = &r.conclusion {
            let _ = writeln!(out, "conclusion: {c}");
        }
    } else {
        let _ = writeln!(
            out,
            "verdict: FAIL ({passed} of {} checks pass); the conclusion does not follow",
            r.checks.len()
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_planted_wrong_coefficient_fails_the_connection_check() {
        for g in [Geometry::Axisymmetric, Geometry::Planar] {
            let good = derive::connection(g);
            assert!(check_connection_table(g, &good, 50).pass);
            // [1][1][3] = -kappa1 in the paper's indices; plant q - kappa1 (an
            // atom with no value here: NaN) and kappa3 instead (a wrong value).
            let mut nan = good.clone();
            nan[0][0][2] = Poly::atom(Atom::Q).sub(&Poly::atom(Atom::Kappa1));
            let r = check_connection_table(g, &nan, 50);
            assert!(!r.pass && r.figure.contains("NaN"), "{}", r.figure);
            let mut wrong = good.clone();
            wrong[0][0][2] = Poly::atom(Atom::Kappa3);
            assert!(!check_connection_table(g, &wrong, 50).pass);
            assert!(
                !check_connection_table(g, &good, 0).pass,
                "zero points is not agreement"
            );
        }
    }

    #[test]
    fn nan_latches_in_the_worst_figure() {
        assert!(worse(worse(0.0, f64::NAN), 1.0).is_nan());
        let passes = worse(0.0, f64::NAN) <= 1e-12;
        assert!(!passes);
        assert_eq!(figure(0.0, 1e-12), "0 (exactly)");
    }

    /// The figure's scale is 1 + |reference|: absolute below 1, relative
    /// above, and never negative (pinned: mutants of the scale in the
    /// connection and Euler-Lagrange checks went unnoticed, docs/reliability.md).
    #[test]
    fn mixed_difference_is_absolute_below_one_and_relative_above() {
        assert_eq!(mixed_difference(0.25, 0.0), 0.25);
        assert_eq!(mixed_difference(-3.0, -2.0), 1.0 / 3.0);
        assert_eq!(mixed_difference(5.0, 3.0), 0.5);
        assert_eq!(mixed_difference(1.0, -1.0), 1.0);
        assert!(mixed_difference(f64::NAN, 1.0).is_nan());
    }

    use num_rational::Rational64;

    const EQ18: &str = include_str!("../../derivations/couette-eq18.toml");
    const SMALL_THETA: &str = include_str!("../../derivations/small-theta.toml");

    fn eq18_scene() -> Scene {
        Scene::parse("couette-eq18.toml", EQ18).unwrap()
    }

    const CONSTANT_MU: &str = include_str!("../../derivations/couette-constant-mu.toml");

    /// A law scene with rho g = `k`: its stress and body force are
    /// proportional to rho g.
    fn with_rho_g(src: &str, height: &str, k: f64) -> Scene {
        let line = format!("pressure = \"hydrostatic\"\nheight = {height}\n");
        let scaled = src.replace(&line, &format!("{line}rho_g = {k}\n"));
        assert_ne!(scaled, src);
        Scene::parse("scaled.toml", &scaled).unwrap()
    }

    fn small_theta_scene(k: f64) -> Scene {
        with_rho_g(SMALL_THETA, "1.0", k)
    }

    /// The first exact step's first equation, with `f` applied to its lhs.
    fn plant(derived: &mut Derived, f: impl Fn(&Poly) -> Poly) {
        let (_, _, eqs, _) = derived
            .steps
            .iter_mut()
            .find(|(_, _, eqs, exact)| *exact && !eqs.is_empty())
            .unwrap();
        eqs[0].lhs = f(&eqs[0].lhs);
    }

    /// Every equation of every exact step, with `f` applied to its lhs.
    fn plant_all(derived: &mut Derived, f: impl Fn(&Poly) -> Poly) {
        for (_, _, eqs, exact) in derived.steps.iter_mut() {
            if *exact {
                for e in eqs.iter_mut() {
                    e.lhs = f(&e.lhs);
                }
            }
        }
    }

    fn steps_figure(r: &CheckReport) -> &str {
        let tail = r.figure.split("max relative difference ").nth(1).unwrap();
        tail.split(" (tol").next().unwrap()
    }

    /// A planted error of relative size 1e-3 in one step fails the check, and
    /// the figure is relative to the magnitudes of the terms: the same when
    /// rho g is 8 times larger (the stress and the body force are proportional
    /// to it, so is every term). Pinned because mutants of the scale (`/ scale` -> `* scale`, one
    /// `+` of the scale -> `*`) went unnoticed (docs/reliability.md).
    #[test]
    fn a_planted_step_fails_with_a_figure_relative_to_its_terms() {
        // Sheets that balance (small theta: a residual near 0) and sheets
        // that do not (constant mu on the demo's: the residual is of the
        // order of the terms).
        for (src, height) in [(SMALL_THETA, "1.0"), (CONSTANT_MU, "0.6")] {
            let mut figures = Vec::new();
            for k in [1.0, 8.0] {
                let scene = with_rho_g(src, height, k);
                let mut derived = run_steps(&scene).unwrap();
                let good = check_steps(&scene, &derived, 30, 1e-12);
                assert!(good.pass, "{}", good.figure);
                plant_all(&mut derived, |p| p.add(&p.scale(Rational64::new(1, 1000))));
                let bad = check_steps(&scene, &derived, 30, 1e-12);
                assert!(!bad.pass, "{}", bad.figure);
                // The planted difference is 1e-3 |lhs|, and the scale is at
                // least 2 |lhs|: the lhs's terms give |lhs|, and the rhs's
                // terms with the residual |lhs - rhs| give |lhs| again. So
                // the figure is at most 5e-4 (it reaches it where the terms
                // do not cancel).
                let v: f64 = steps_figure(&bad).parse().unwrap();
                assert!(v > 1e-5 && v <= 5e-4, "{}", bad.figure);
                figures.push(steps_figure(&bad).to_string());
            }
            assert_eq!(figures[0], figures[1]);
        }
    }

    /// A pass needs defined points and compared numbers; a step that is not
    /// a number at the points is reported as infinite, not compared.
    #[test]
    fn the_steps_check_needs_comparisons_and_refuses_non_numbers() {
        let scene = eq18_scene();
        let derived = run_steps(&scene).unwrap();
        let none = check_steps(&scene, &derived, 0, 1e-12);
        assert!(
            !none.pass && none.figure.contains("at 0 random points"),
            "{}",
            none.figure
        );
        let mut inexact = run_steps(&scene).unwrap();
        for step in &mut inexact.steps {
            step.3 = false;
        }
        let r = check_steps(&scene, &inexact, 10, 1e-12);
        assert!(
            !r.pass && r.figure.contains("(0 comparisons)"),
            "{}",
            r.figure
        );
        let mut nan = run_steps(&scene).unwrap();
        // q has no value in the checks of eq. (18): a NaN in one side.
        plant(&mut nan, |p| p.add(&Poly::atom(Atom::Q)));
        let all = check_steps(&scene, &derived, 10, 1e-12);
        let r = check_steps(&scene, &nan, 10, 1e-12);
        assert!(!r.pass && steps_figure(&r) == "inf", "{}", r.figure);
        let count = |r: &CheckReport| -> usize {
            let t = r.figure.split(" comparisons)").next().unwrap();
            t.rsplit('(').next().unwrap().parse().unwrap()
        };
        assert_eq!(count(&r) + 10, count(&all), "{} / {}", r.figure, all.figure);
    }

    #[test]
    fn a_figure_at_its_floor_is_printed() {
        assert_eq!(figure(1e-12, 1e-12), "1.00e-12");
        assert_eq!(figure(0.99e-12, 1e-12), "< 1e-12");
        assert!(figure(f64::NAN, 1e-12).starts_with("NaN"));
    }

    /// Dividing e2 by tau drops the identities and keeps the other equations
    /// that say something (here e1 and e3, when the hydrostatic step has not
    /// made them identities first).
    #[test]
    fn dividing_by_tau_keeps_the_other_components() {
        for (steps, expect) in [
            ("[\"constitutive\", \"divide-by-tau\"]", vec![0, 2]),
            (
                "[\"constitutive\", \"hydrostatic\", \"divide-by-tau\"]",
                vec![],
            ),
        ] {
            let src = SMALL_THETA.replace(
                "steps = [\"constitutive\", \"hydrostatic\", \"divide-by-tau\", \"small-angle\"]",
                &format!("steps = {steps}"),
            );
            assert_ne!(src, SMALL_THETA);
            let scene = Scene::parse("small-theta-steps.toml", &src).unwrap();
            let derived = run_steps(&scene).unwrap();
            let (_, _, eqs, _) = derived.steps.last().unwrap();
            let others: Vec<usize> = eqs
                .iter()
                .filter(|e| e.component != 1)
                .map(|e| e.component)
                .collect();
            assert_eq!(others, expect, "{steps}");
            assert!(eqs.iter().any(|e| e.component == 1 && !e.is_identity()));
        }
    }

    /// Each study check fails when one of its parts misses its tolerance
    /// (the verdicts accumulate with `&=`; mutants with `|=` and `||` went
    /// unnoticed, docs/reliability.md), and passes at the shipped ones.
    #[test]
    fn a_study_check_fails_when_one_part_misses() {
        let scene = small_theta_scene(1.0);
        let derived = run_steps(&scene).unwrap();
        let run = |spec: CheckSpec| run_check_spec(&scene, &derived, &spec);
        let scan = |tol: f64| CheckSpec::FamilyScan {
            alpha: vec![0.0, 0.5],
            tol,
            height: 0.6,
        };
        assert!(run(scan(0.05)).pass, "{}", run(scan(0.05)).figure);
        // alpha = 0 still passes (bounded); alpha = 0.5 misses 1e-9.
        assert!(!run(scan(1e-9)).pass);
        let small = |tol: f64| CheckSpec::SmallTheta { q: vec![1.5], tol };
        assert!(run(small(0.02)).pass, "{}", run(small(0.02)).figure);
        // The exponent misses 1e-9; eq:res still solves eq:30.
        let r = run(small(1e-9));
        assert!(
            !r.pass && r.figure.contains("max relative residual <"),
            "{}",
            r.figure
        );
        // Tension: alpha = 1 compares nothing (a failure); an exponent after
        // it whose fraction is the expected one must not turn that into a pass.
        let tension = |alpha: Vec<f64>| run(CheckSpec::Tension { alpha });
        let ok = tension(vec![0.5, 1.5]);
        assert!(ok.pass, "{}", ok.figure);
        for alpha in [vec![1.0, 0.5], vec![1.0, 1.5], vec![0.5, 1.0, 1.5]] {
            let r = tension(alpha.clone());
            assert!(
                !r.pass && r.figure.contains("nothing compared"),
                "{alpha:?}: {}",
                r.figure
            );
        }
    }

    /// Where half of the grid is undefined (r < 0 is not in the cell), the
    /// check draws up to four samples per point asked for, so it still
    /// compares at every point asked for.
    #[test]
    fn the_steps_check_draws_past_undefined_samples() {
        let src = EQ18.replace("grid = \"0.8:1.1:7", "grid = \"-1.0:1.1:7");
        assert_ne!(src, EQ18);
        let scene = Scene::parse("couette-eq18-wide.toml", &src).unwrap();
        let derived = run_steps(&scene).unwrap();
        let r = check_steps(&scene, &derived, 50, 1e-12);
        assert!(
            r.pass && r.figure.contains("at 50 random points"),
            "{}",
            r.figure
        );
    }

    /// The family-scan check scans at the height it is given: its figure
    /// is the scan's own at that height, which differs from the default's.
    #[test]
    fn the_family_scan_check_uses_its_height() {
        use crate::studies::family_scan::{family_scan, ScanOptions};
        let scene = small_theta_scene(1.0);
        let derived = run_steps(&scene).unwrap();
        let expected = |height: f64| {
            let opt = ScanOptions {
                height,
                ..Default::default()
            };
            let r = &family_scan(&[0.5], &opt, 0.4).unwrap()[0];
            format!("alpha 0.5: |R| ~ z^{:.3}", r.fitted_exponent.unwrap())
        };
        assert_ne!(expected(0.4), expected(ScanOptions::default().height));
        let spec = CheckSpec::FamilyScan {
            alpha: vec![0.5],
            tol: 0.05,
            height: 0.4,
        };
        let r = run_check_spec(&scene, &derived, &spec);
        assert!(r.pass && r.figure.contains(&expected(0.4)), "{}", r.figure);
    }
}
