//! Human-readable reports. The library renders; the binary only prints.
//! The checks, the demo and the residual here; the reference's studies in
//! `studies`, the fits to data in `fits`.

use crate::kernel::check::CheckReport;
use crate::kernel::outcome::Outcome;
use crate::studies::demo::DemoReport;
use std::fmt::Write;

mod fits;
mod studies;

pub use fits::*;
pub use studies::*;

/// A number in a fixed-width scientific format.
pub fn sci(v: f64) -> String {
    // -0 prints as 0.
    let v = if v == 0.0 { 0.0 } else { v };
    format!("{v:>+.6e}")
}

fn vec3(v: &[f64; 3]) -> String {
    format!("[{}, {}, {}]", sci(v[0]), sci(v[1]), sci(v[2]))
}

/// Paper index names of the frame vectors.
const E: [&str; 3] = ["e1", "e2", "e3"];

/// The verdict line of a check.
pub fn verdict(report: &CheckReport) -> String {
    summary_verdict(&report.summary)
}

/// The verdict line of a check's summary (also of a streamed one).
pub fn summary_verdict(s: &crate::kernel::check::CheckSummary) -> String {
    let defined = s.points - s.undefined;
    if s.agree {
        format!(
            "verdict: AGREE - eq. (18), the moving-frame formula and the Cartesian divergence agree to {:.1e} relative (tol {:.0e}) at all {} point(s)",
            s.max_rel_disagreement, s.tol, s.points
        )
    } else if s.points == 0 {
        "verdict: INCOMPLETE - no points were given; nothing was compared".to_string()
    } else if s.disagreeing > 0 {
        format!(
            "verdict: DISAGREE - largest relative disagreement {:.2e} > tol {:.0e} at {:?}; {} of {} point(s) undefined",
            s.max_rel_disagreement, s.tol, s.worst_point.unwrap_or([f64::NAN; 2]), s.undefined, s.points
        )
    } else if s.ill_conditioned > 0 {
        format!(
            "verdict: ILL-CONDITIONED - at {} of {} point(s) rounding keeps the comparison from resolving tol {:.0e} in some component: its summed terms cancel (up to {:.1} digits lost, e.g. the 1/r terms near the axis), or it is far smaller than the divergence, at whose size the Cartesian projection rounds; every well-conditioned point agrees within tol (largest disagreement anywhere {:.1e})",
            s.ill_conditioned, s.points, s.tol, s.max_digits_lost, s.max_rel_disagreement
        )
    } else if defined == 0 {
        format!(
            "verdict: INCOMPLETE - the frame is undefined at all {} point(s); nothing was compared",
            s.points
        )
    } else {
        format!(
            "verdict: INCOMPLETE - {} of {} point(s) undefined; the defined ones agree to {:.1e} relative (tol {:.0e})",
            s.undefined, s.points, s.max_rel_disagreement, s.tol
        )
    }
}

/// Render a check. With few points each is shown in full (frame, non-zero
/// connection coefficients, the three divergences); with many, one table row
/// per point.
pub fn check_text(report: &CheckReport, header: &str) -> String {
    let mut out = String::new();
    let [h, z] = report.geometry.coordinate_names();
    let _ = writeln!(out, "{header}");
    let detailed = report.points.len() <= 4;
    if !detailed {
        let _ = writeln!(
            out,
            "{:>10} {:>10} {:>14} {:>14} {:>14} {:>14} {:>10}",
            h, z, "theta", "kappa1", "kappa3", "|div|", "rel.diff"
        );
    }
    for p in &report.points {
        match (&p.outcome, detailed) {
            (Outcome::Ok(v), true) => {
                let _ = writeln!(out, "\npoint {h} = {}, {z} = {}", p.coords[0], p.coords[1]);
                let _ = writeln!(out, "  theta  = {}", sci(v.theta));
                let _ = writeln!(
                    out,
                    "  kappa1 = {}   kappa3 = {}",
                    sci(v.kappa1),
                    sci(v.kappa3)
                );
                for (name, e) in E.iter().zip([&v.e1, &v.e2, &v.e3]) {
                    let _ = writeln!(out, "  {name} = {}  (e_{h}, e_2, e_z)", vec3(e));
                }
                let _ = writeln!(
                    out,
                    "  connection e_c.(grad_(e_a) e_b), non-zero entries [a][b][c]:"
                );
                for a in 0..3 {
                    for b in 0..3 {
                        for c in 0..3 {
                            let g = v.connection[a][b][c];
                            if g.abs() > 1e-14 {
                                let _ = writeln!(
                                    out,
                                    "    [{}][{}][{}] = {}",
                                    a + 1,
                                    b + 1,
                                    c + 1,
                                    sci(g)
                                );
                            }
                        }
                    }
                }
                let _ = writeln!(out, "  div sigma along (e1, e2, e3):");
                let _ = writeln!(out, "    eq. (18)      {}", vec3(&v.div_closed_form));
                let _ = writeln!(out, "    moving frame  {}", vec3(&v.div_frame));
                let _ = writeln!(out, "    Cartesian     {}", vec3(&v.div_cartesian));
                let _ = writeln!(
                    out,
                    "  disagreement: {:.2e} absolute, {:.2e} relative (per component on its own scale: {:.1e}, {:.1e}, {:.1e})",
                    v.abs_disagreement,
                    v.rel_disagreement,
                    v.rel_by_component[0],
                    v.rel_by_component[1],
                    v.rel_by_component[2]
                );
                if v.ill_conditioned {
                    let worst = v.digits_lost.iter().fold(0.0f64, |m, d| m.max(*d));
                    let _ = writeln!(
                        out,
                        "  ILL-CONDITIONED: rounding keeps the comparison from resolving the tolerance here: a component's summed terms cancel ({worst:.1} digits lost at worst; 1/r terms near the axis), or it is far smaller than the divergence, at whose size the Cartesian projection rounds"
                    );
                }
            }
            (Outcome::Ok(v), false) => {
                let d = v.div_frame;
                let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let _ = writeln!(
                    out,
                    "{:>10.4} {:>10.4} {:>14} {:>14} {:>14} {:>14} {:>10.2e}",
                    p.coords[0],
                    p.coords[1],
                    sci(v.theta),
                    sci(v.kappa1),
                    sci(v.kappa3),
                    sci(norm),
                    v.rel_disagreement
                );
            }
            (Outcome::Undefined { reason, .. }, true) => {
                let _ = writeln!(
                    out,
                    "\npoint {h} = {}, {z} = {}: UNDEFINED: {reason}",
                    p.coords[0], p.coords[1]
                );
            }
            (Outcome::Undefined { reason, .. }, false) => {
                let _ = writeln!(
                    out,
                    "{:>10.4} {:>10.4}   UNDEFINED: {reason}",
                    p.coords[0], p.coords[1]
                );
            }
        }
    }
    let _ = writeln!(out, "\n{}", verdict(report));
    out
}

/// The demo's scene and its eq. (18) check.
fn demo_check_text(out: &mut String, d: &DemoReport) {
    let s = &d.check;
    let _ = writeln!(
        out,
        "shearfree demo: split-bottom Couette cell, erfc foliation"
    );
    let _ = writeln!(out, "  omega(r, z) = {}", d.omega);
    let _ = writeln!(
        out,
        "  stress: P = rho g (H - z), tau = mu P, P' = P  (rho g = {}, mu = {}, H = {})",
        d.scene.rho_g, d.scene.mu, d.scene.height
    );
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "eq. (18) check on a {} x {} grid, r in [{}, {}], z in [{}, {}]:",
        d.grid.a.n, d.grid.b.n, d.grid.a.start, d.grid.a.end, d.grid.b.start, d.grid.b.end
    );
    let _ = writeln!(
        out,
        "  points defined           {} of {}",
        s.points - s.undefined,
        s.points
    );
    let _ = writeln!(
        out,
        "  max |difference|         {:.2e}",
        s.max_abs_disagreement
    );
    let _ = writeln!(
        out,
        "  max relative difference  {:.2e}  (tol {:.0e})",
        s.max_rel_disagreement, s.tol
    );
    let _ = writeln!(
        out,
        "  (eq. (18) vs the moving-frame formula vs d_j sigma_ij of the 3D Cartesian field)"
    );
    let _ = writeln!(out);
}

/// The frame along the centre of the demo's zone.
fn demo_centre_text(out: &mut String, d: &DemoReport) {
    let _ = writeln!(
        out,
        "the frame along the centre of the shear zone, r = Rc(z):"
    );
    let _ = writeln!(
        out,
        "{:>8} {:>10} {:>14} {:>14} {:>14}",
        "z", "r", "theta", "kappa1", "kappa3"
    );
    for row in &d.center_line {
        let _ = writeln!(
            out,
            "{:>8.3} {:>10.5} {:>14} {:>14} {:>14}",
            row[0],
            row[1],
            sci(row[2]),
            sci(row[3]),
            sci(row[4])
        );
    }
    let _ = writeln!(out);
}

/// Why constant mu gives no wide zone: Unger's centre, the family scan, the tension.
fn demo_constant_mu_text(out: &mut String, d: &DemoReport) {
    let _ = writeln!(
        out,
        "constant mu cannot give wide shear zones (constant mu = {}, nu = 1, hydrostatic):",
        d.scene.mu
    );
    match &d.unger {
        Ok(u) => {
            let _ = writeln!(out, "  Unger's centre curve (eq:alpha): R_c = {:.4} at H/Rs = {}; Fenistein's law gives {:.4}; torque f[r] = {:.4e}",
                u.rc, u.height / u.rs, u.fenistein_rc, u.torque);
        }
        Err(e) => {
            let _ = writeln!(out, "  Unger's centre curve: {e}");
        }
    }
    for r in &d.family_scan {
        let fit = r
            .fitted_exponent
            .map(|f| format!("{f:.3}"))
            .unwrap_or_else(|| "-".into());
        let verdict = match r.leading_order_vanishes {
            Some(true) => "bounded: lowest order balances",
            Some(false) if r.alpha < 2.0 => "diverges like z^(alpha-2): force balance fails",
            Some(false) if r.alpha == 2.0 => {
                "tends to a nonzero constant (z^0): force balance fails"
            }
            Some(false) => "decays like z^(alpha-2) but is not zero: force balance fails",
            None => "nonlinear regime",
        };
        let _ = writeln!(
            out,
            "  r0 + A z^{}: |residual| ~ z^{fit} near the bottom (alpha-2 = {:.1}): {verdict}",
            r.alpha,
            r.alpha - 2.0
        );
    }
    for t in &d.tension {
        let frac = t
            .negative_fraction
            .map(|x| format!("{:.0}%", 100.0 * x))
            .unwrap_or_else(|| "-".into());
        let _ = writeln!(
            out,
            "  planar sheets x = A z^{}: P' required by eq:27 is negative on {frac} of the zone",
            t.alpha
        );
    }
    let _ = writeln!(out);
}

/// Why mu(theta) gives one: the small-theta exponent (eq:wide).
fn demo_wide_text(out: &mut String, d: &DemoReport) {
    let _ = writeln!(out, "orientation-dependent friction gives wide zones:");
    {
        let st = &d.small_theta;
        match st.fitted_exponent {
            Some(f) => {
                let _ = writeln!(
                    out,
                    "  mu(theta) = mu0 (1 - q theta^2/2), q = {}: the level curves of eq:res grow as x ~ z^{f:.4} near the bottom; 1/(1+q) = {:.4} (eq:wide)",
                    st.q, st.expected_exponent
                );
            }
            None => {
                let _ = writeln!(out, "  q = {}: no level curve reached the fit range", st.q);
            }
        }
    }
    let _ = writeln!(out);
}

/// Render the demo report.
pub fn demo_text(d: &DemoReport) -> String {
    let mut out = String::new();
    demo_check_text(&mut out, d);
    demo_centre_text(&mut out, d);
    demo_constant_mu_text(&mut out, d);
    demo_wide_text(&mut out, d);
    let s = &d.check;
    let _ = writeln!(
        out,
        "{}",
        if s.agree {
            format!("verdict: AGREE - the three divergences agree to {:.1e} relative everywhere on the grid", s.max_rel_disagreement)
        } else {
            format!(
                "verdict: FAIL - {} undefined point(s), max relative difference {:.2e}",
                s.undefined, s.max_rel_disagreement
            )
        }
    );
    out
}

/// Render a residual evaluation.
pub fn residual_text(r: &crate::kernel::residual::ResidualReport, header: &str) -> String {
    let mut out = String::new();
    let [h, z] = r.geometry.coordinate_names();
    let _ = writeln!(out, "{header}");
    let _ = writeln!(
        out,
        "{:>10} {:>10} {:>14} {:>14} {:>14} {:>14} {:>12}",
        h, z, "theta", "R1", "R2", "R3", "|R|/rho g"
    );
    for p in &r.points {
        match &p.outcome {
            Outcome::Ok(v) => {
                let rel = v
                    .relative
                    .map(|x| format!("{x:.3e}"))
                    .unwrap_or_else(|| "-".into());
                let _ = writeln!(
                    out,
                    "{:>10.4} {:>10.4} {:>14} {:>14} {:>14} {:>14} {:>12}",
                    p.coords[0],
                    p.coords[1],
                    sci(v.theta),
                    sci(v.residual[0]),
                    sci(v.residual[1]),
                    sci(v.residual[2]),
                    rel
                );
            }
            Outcome::Undefined { reason, .. } => {
                let _ = writeln!(
                    out,
                    "{:>10.4} {:>10.4}   UNDEFINED: {reason}",
                    p.coords[0], p.coords[1]
                );
            }
        }
    }
    let _ = writeln!(out);
    out.push_str(&residual_summary_text(r.geometry, &r.summary));
    out
}

/// The summary part of [`residual_text`] (for runs whose per-point values
/// went to a file).
pub fn residual_summary_text(
    geometry: crate::model::geometry::Geometry,
    s: &crate::kernel::residual::ResidualSummary,
) -> String {
    let mut out = String::new();
    let [h, z] = geometry.coordinate_names();
    let _ = writeln!(
        out,
        "summary over {} point(s), {} undefined:",
        s.points, s.undefined
    );
    let _ = writeln!(
        out,
        "  max |R|        {:.3e}{}",
        s.max,
        s.max_relative
            .map(|x| format!("  ({x:.3e} rho g)"))
            .unwrap_or_default()
    );
    let _ = writeln!(out, "  RMS |R|        {:.3e}", s.rms);
    let _ = writeln!(
        out,
        "  max |R1|, |R2|, |R3|  {:.3e}, {:.3e}, {:.3e}",
        s.max_component[0], s.max_component[1], s.max_component[2]
    );
    if let Some(w) = s.worst_point {
        let _ = writeln!(out, "  largest at     {h} = {}, {z} = {}", w[0], w[1]);
    }
    out
}
