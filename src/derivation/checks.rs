//! The numerical checks of a derivation: each step against the previous at
//! random points, the connection table against the kernel's, and the
//! file's `[[check]]` specs.

use super::*;

/// Numeric values of the atoms at a point, from the AD frame and stress.
pub(super) struct AtomValues {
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
pub(super) fn worse(worst: f64, x: f64) -> f64 {
    if worst.is_nan() || x.is_nan() {
        f64::NAN
    } else {
        worst.max(x)
    }
}

/// The difference of `value` from `reference` on the mixed scale
/// 1 + |reference|: absolute for references below 1, relative above. The
/// connection table and the Euler-Lagrange check report this figure.
pub(super) fn mixed_difference(value: f64, reference: f64) -> f64 {
    (value - reference).abs() / (1.0 + reference.abs())
}

pub(super) fn atoms_at<F: Foliation, S: StressModel>(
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

pub(super) fn check_steps(
    scene: &Scene,
    derived: &Derived,
    points: usize,
    tol: f64,
) -> CheckReport {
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
pub(super) fn check_connection(g: Geometry, points: usize) -> CheckReport {
    check_connection_table(g, &derive::connection(g), points)
}

// The index loops mirror connection[a][b][c] as the paper writes it.
#[allow(clippy::needless_range_loop)]
pub(super) fn check_connection_table(
    g: Geometry,
    sym: &[[[Poly; 3]; 3]; 3],
    points: usize,
) -> CheckReport {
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
pub(super) fn not_run(kind: &str, e: Error) -> CheckReport {
    CheckReport {
        kind: kind.into(),
        figure: format!("could not run: {e}"),
        pass: false,
    }
}

pub(super) fn run_check_spec(scene: &Scene, derived: &Derived, spec: &CheckSpec) -> CheckReport {
    let g = scene.geometry;
    match spec {
        CheckSpec::Divergence { tol } => check_divergence(scene, tol),
        CheckSpec::Connection { points } => check_connection(g, *points),
        CheckSpec::Steps { points, tol } => check_steps(scene, derived, *points, *tol),
        CheckSpec::Residual { max } => check_residual(scene, max),
        CheckSpec::Unger { height, rs } => check_unger(height, rs),
        CheckSpec::EulerLagrange { curves } => check_euler_lagrange(curves),
        CheckSpec::FamilyScan { alpha, tol, height } => {
            check_family_scan(scene, alpha, tol, height)
        }
        CheckSpec::Tension { alpha } => check_tension(alpha),
        CheckSpec::SmallTheta { q, tol } => check_small_theta(q, tol),
    }
}

/// eq. (18) against the moving-frame formula and the Cartesian divergence on the grid.
fn check_divergence(scene: &Scene, tol: &f64) -> CheckReport {
    let g = scene.geometry;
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

/// The force residual of the scene's law on the grid, within `max`.
fn check_residual(scene: &Scene, max: &f64) -> CheckReport {
    let g = scene.geometry;
    match &scene.law {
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
    }
}

/// Unger's centre curve for the height and slit radius, and eq:24 along it.
fn check_unger(height: &f64, rs: &f64) -> CheckReport {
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

/// The Euler-Lagrange expression of eq:26 against the eq:alpha residual on random trial curves.
fn check_euler_lagrange(curves: &usize) -> CheckReport {
    use crate::studies::unger::{alpha_residual, euler_lagrange, euler_lagrange_factor, Curve};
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

/// The power-law family scan: |R| ~ z^(alpha - 2) except alpha = 0, 1.
fn check_family_scan(scene: &Scene, alpha: &[f64], tol: &f64, height: &f64) -> CheckReport {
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
                    r.leading_order_vanishes == Some(false) && (fit - (r.alpha - 2.0)).abs() <= *tol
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

/// The planar tension test: P' < 0 across the zone for alpha < 1, nowhere for alpha > 1.
fn check_tension(alpha: &[f64]) -> CheckReport {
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

/// eq:res solves eq:30, and the level curves grow as z^(1/(1+q)).
fn check_small_theta(q: &[f64], tol: &f64) -> CheckReport {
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
