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

mod checks;
pub mod scene;
mod steps;

pub use checks::figure;
use checks::*;
pub use steps::{Step, STEPS};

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
    for st in &scene.file.steps {
        let name = st.get_ref().as_str();
        let fail = |what: &str| Error::Invalid(format!("{}: step `{name}`: {what}", scene.path));
        let step = Step::named(name).ok_or_else(|| fail(&format!("unknown step `{name}`")))?;
        let (desc, exact) = apply_step(step, &mut eqs, scene, incline, &fail)?;
        steps.push((name.to_string(), desc, eqs.clone(), exact));
    }
    Ok(Derived { steps })
}

/// Apply `step` to the equations: its description and whether it is exact.
fn apply_step(
    step: Step,
    eqs: &mut Vec<Equation>,
    scene: &Scene,
    incline: bool,
    fail: &dyn Fn(&str) -> Error,
) -> Result<(String, bool)> {
    let need_law = || {
        scene.law.as_ref().ok_or_else(|| {
            Error::Invalid(format!(
                "{}: step `{}` needs a constitutive law (`stress.mu`)",
                scene.path,
                step.name()
            ))
        })
    };
    let three = |eqs: &Vec<Equation>| -> Result<[Equation; 3]> {
        eqs.clone()
            .try_into()
            .map_err(|_| fail("needs the three balance equations"))
    };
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
    Ok(match step {
        Step::Constitutive | Step::Hydrostatic => {
            law_step(step, eqs, need_law()?, incline, &three, fail)?
        }
        Step::HorizontalSheets => {
            *eqs = derive::horizontal_sheets(&three(eqs)?).to_vec();
            (
                "straight sheets z = const: theta = pi/2, kappa1 = kappa3 = 0".into(),
                true,
            )
        }
        Step::NoGravity => {
            *eqs = eqs
                .iter()
                .map(|e| e.subst(Atom::RhoG, &Poly::zero()))
                .collect();
            ("no gravity: rho g = 0".into(), true)
        }
        Step::SolveKappa1 => {
            let e = derive::solve_for(&e2(eqs)?, Atom::Kappa1)
                .ok_or_else(|| fail("e2 is not linear in kappa1 with a monomial coefficient"))?;
            replace_e2(eqs, e);
            (
                "e2 solved for the curvature kappa1 of the sheets".into(),
                true,
            )
        }
        Step::Curve => {
            let c = derive::curve_form(&e2(eqs)?);
            let e = derive::solve_for(&c, Atom::Rpp)
                .ok_or_else(|| fail("the curve form is not linear in r''"))?;
            replace_e2(eqs, e);
            ("a sheet as a curve r(z): sin(theta) = r'/W, cos(theta) = 1/W, kappa1 = r''/W^3, W = sqrt(1 + r'^2) (eq:25)".into(), true)
        }
        Step::EliminateDp3 => {
            let src = e2(eqs)?;
            let tgt = eqs
                .iter()
                .find(|e| e.component == 2)
                .cloned()
                .ok_or_else(|| fail("no e3 equation"))?;
            let e = derive::eliminate(&src, &tgt, Atom::D(3, Field::P))
                .ok_or_else(|| fail("cannot solve e2 for dP/dx^3"))?;
            *eqs = vec![e];
            ("dP/dx^3 from e2 substituted into e3".into(), true)
        }
        Step::DivideByTau => {
            let m = Monomial::atom(Atom::F(Field::Mu), 1)
                .mul(&Monomial::atom(Atom::RhoG, 1))
                .mul(&Monomial::atom(Atom::Hz, 1));
            let e = derive::divide(&e2(eqs)?, &m, 1);
            replace_e2(eqs, e);
            eqs.retain(|e| e.component == 1 || !e.is_identity());
            ("e2 divided by tau = mu rho g (H - z): mu' kappa3/mu = d ln mu/dx^3, kappa1 = d theta/dx^1".into(), true)
        }
        Step::SolveMu => {
            let e = derive::solve_for(&e2(eqs)?, Atom::F(Field::Mu))
                .ok_or_else(|| fail("e2 is not linear in mu"))?;
            replace_e2(eqs, e);
            ("e2 solved for the friction mu".into(), true)
        }
        Step::SmallAngle => {
            let e = derive::small_angle(&e2(eqs)?);
            *eqs = vec![e];
            (
                "small theta with mu = mu0 (1 - q theta^2/2) (eq:28): mu'/mu = -q theta + O(theta^3), lowest order with theta ~ d_z theta ~ eps, d_x theta ~ 1".into(),
                false,
            )
        }
    })
}

/// The steps that need the scene's law: the constitutive relation and the
/// hydrostatic pressure.
fn law_step(
    step: Step,
    eqs: &mut Vec<Equation>,
    law: &crate::model::constitutive::Constitutive,
    incline: bool,
    three: &dyn Fn(&Vec<Equation>) -> Result<[Equation; 3]>,
    fail: &dyn Fn(&str) -> Error,
) -> Result<(String, bool)> {
    Ok(match step {
        Step::Constitutive => {
            let nu_one = law.nu.as_constant() == Some(1.0);
            let mu_c = law.mu.as_constant().is_some();
            *eqs = derive::constitutive(&three(eqs)?, nu_one, mu_c).to_vec();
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
        Step::Hydrostatic => {
            if !matches!(law.pressure, Pressure::Hydrostatic) {
                return Err(fail("the stress section's pressure is not `hydrostatic`"));
            }
            *eqs = derive::hydrostatic(&three(eqs)?, incline).to_vec();
            (
                if incline {
                    "hydrostatic overburden P = rho g cos(beta) (H - z)".to_string()
                } else {
                    "hydrostatic pressure P = rho g (H - z): dP/dx^a = -rho g e_a . e_z".to_string()
                },
                true,
            )
        }
        _ => return Err(fail("needs no constitutive law")),
    })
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
mod tests;
