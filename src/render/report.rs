//! Human-readable reports. The library renders; the binary only prints.

use crate::kernel::check::CheckReport;
use crate::kernel::outcome::Outcome;
use crate::studies::demo::DemoReport;
use std::fmt::Write;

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

/// Render the demo report.
pub fn demo_text(d: &DemoReport) -> String {
    let mut out = String::new();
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

/// Render one Unger solution.
pub fn unger_text(s: &crate::studies::unger::UngerSolution) -> String {
    let mut out = String::new();
    let fen = s.fenistein_rc;
    let _ = writeln!(
        out,
        "Unger's centre curve (eq:alpha, constant mu, nu = 1, hydrostatic), H = {}, Rs = {}",
        s.height, s.rs
    );
    let _ = writeln!(
        out,
        "  R_c = r(H)             {:.8}   (1 - R_c/Rs = {:.6e})",
        s.rc,
        1.0 - s.rc / s.rs
    );
    let _ = writeln!(
        out,
        "  Fenistein's law        {:.8}   (1 - R_c/Rs = (H/Rs)^(5/2) = {:.6e})",
        fen,
        1.0 - fen / s.rs
    );
    let _ = writeln!(out, "  r'(0)                  {:.8}", s.slope_at_bottom);
    let _ = writeln!(out, "  torque f[r] (eq:26)    {:.8e}", s.torque);
    for [rc, t] in &s.other_roots {
        let _ = writeln!(
            out,
            "  other solution         R_c = {rc:.8}, torque {t:.8e} (larger: not the minimiser)"
        );
    }
    let _ = writeln!(out, "  curve:");
    curve_rows(&mut out, &s.curve);
    out
}

/// About ten rows of a curve [[z, r], ...], the last included.
fn curve_rows(out: &mut String, curve: &[[f64; 2]]) {
    let _ = writeln!(out, "{:>12} {:>14}", "z", "r");
    let step = (curve.len() / 10).max(1);
    for (i, p) in curve.iter().enumerate() {
        if i % step == 0 || i + 1 == curve.len() {
            let _ = writeln!(out, "{:>12.6} {:>14.8}", p[0], p[1]);
        }
    }
}

/// Render the family scan, with the conclusion in words drawn from the numbers.
pub fn family_scan_text(
    results: &[crate::studies::family_scan::ScanResult],
    opt: &crate::studies::family_scan::ScanOptions,
) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "Power-law family r(z) = r0(z) + A z^alpha around Unger's centre curve r0 (constant mu), H = {}, Rs = {}", opt.height, opt.rs);
    let _ = writeln!(
        out,
        "|force residual| ~ z^p near the bottom, fitted on a log-log range (4 level curves each):"
    );
    let _ = writeln!(
        out,
        "{:>7} {:>10} {:>10} {:>22} {:>12} {:>10}",
        "alpha", "fitted p", "alpha-2", "fit range z", "slope pert.", "leading"
    );
    for r in results {
        let fit = r
            .fitted_exponent
            .map(|f| format!("{f:.4}"))
            .unwrap_or_else(|| "-".into());
        let lead = match r.leading_order_vanishes {
            Some(true) => "vanishes",
            Some(false) => "z^(a-2)",
            None => "nonlinear",
        };
        let _ = writeln!(
            out,
            "{:>7} {:>10} {:>10.4} {:>22} {:>12.1e} {:>10}",
            r.alpha,
            fit,
            r.alpha - 2.0,
            format!("[{:.1e}, {:.1e}]", r.fit_range[0], r.fit_range[1]),
            r.max_slope_perturbation,
            lead
        );
    }
    let vanish: Vec<String> = results
        .iter()
        .filter(|r| r.leading_order_vanishes == Some(true))
        .map(|r| r.alpha.to_string())
        .collect();
    let divergent: Vec<String> = results
        .iter()
        .filter(|r| r.leading_order_vanishes == Some(false))
        .map(|r| r.alpha.to_string())
        .collect();
    let nonlinear: Vec<String> = results
        .iter()
        .filter(|r| r.regime == "nonlinear")
        .map(|r| r.alpha.to_string())
        .collect();
    let _ = writeln!(out);
    if !vanish.is_empty() {
        let _ = writeln!(
            out,
            "alpha = {}: the residual stays bounded as z -> 0; the lowest order balances.",
            vanish.join(", ")
        );
    }
    if !divergent.is_empty() {
        let _ = writeln!(out, "alpha = {}: the residual scales like z^(alpha-2), the unbalanced A alpha (alpha-1) z^(alpha-2) term of r'' (divergent at the bottom for alpha < 2, nonzero for every alpha other than 0 and 1); force balance fails at lowest order.", divergent.join(", "));
    }
    if !nonlinear.is_empty() {
        let _ = writeln!(out, "alpha = {}: the amplitude turns the sheets horizontal over the fit range (nonlinear regime): not fitted.", nonlinear.join(", "));
    }
    let _ = writeln!(out, "conclusion: with constant mu only alpha = 0 or 1 are consistent (reference, after eq:alpha); widening zones r ~ z^alpha with 0 < alpha < 1 are excluded.");
    out
}

/// Render the tension test.
pub fn tension_text(results: &[crate::studies::tension::TensionResult]) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "Planar split-bottom cell, constant mu: balance requires P' kappa1 = rho g sin(theta) (eq:27)");
    if let Some(r) = results.first() {
        let amps: Vec<String> = r.amplitudes.iter().map(|a| a.to_string()).collect();
        let _ = writeln!(
            out,
            "sheets x = A z^alpha, A in ±{{{}}}, {} <= z <= {}:",
            amps.join(", "),
            r.z_range[0],
            r.z_range[1]
        );
    }
    let _ = writeln!(
        out,
        "{:>7} {:>10} {:>16} {:>16} {:>8}",
        "alpha", "P' < 0", "min P'", "max P'", "points"
    );
    for r in results {
        let f = |v: Option<f64>, p: usize| {
            v.map(|x| format!("{x:.*e}", p))
                .unwrap_or_else(|| "-".into())
        };
        let frac = r
            .negative_fraction
            .map(|x| format!("{:.1}%", 100.0 * x))
            .unwrap_or_else(|| "-".into());
        let _ = writeln!(
            out,
            "{:>7} {:>10} {:>16} {:>16} {:>8}",
            r.alpha,
            frac,
            f(r.min_required_pp, 4),
            f(r.max_required_pp, 4),
            r.points
        );
        if r.straight > 0 {
            let _ = writeln!(
                out,
                "{:>7} {} point(s) with kappa1 = 0 (straight sheets): P' unbounded, skipped",
                "", r.straight
            );
        }
    }
    let up: Vec<String> = results
        .iter()
        .filter(|r| r.negative_fraction == Some(1.0))
        .map(|r| r.alpha.to_string())
        .collect();
    let out_ok: Vec<String> = results
        .iter()
        .filter(|r| r.negative_fraction == Some(0.0))
        .map(|r| r.alpha.to_string())
        .collect();
    let _ = writeln!(out);
    if !up.is_empty() {
        let _ = writeln!(out, "alpha = {}: upward-bending sheets need P' < 0 everywhere: tension, impossible without cohesion.", up.join(", "));
    }
    if !out_ok.is_empty() {
        let _ = writeln!(
            out,
            "alpha = {}: outward-bending sheets keep P' > 0 everywhere.",
            out_ok.join(", ")
        );
    }
    out
}

/// Render the small-theta analysis and the full-equation comparison.
pub fn small_theta_text(
    r: &crate::studies::small_theta::SmallThetaReport,
    full: &crate::studies::small_theta::FullComparison,
) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Orientation-dependent friction mu(theta) = mu0 (1 - q theta^2/2), q = {}, H = {}",
        r.q, r.height
    );
    let _ = writeln!(out, "small-theta theory (eq:30), solved by eq:res; level curves dx/dz = tan(theta) (Dormand-Prince, adaptive):");
    match r.fitted_exponent {
        Some(f) => {
            let _ = writeln!(out, "  fitted exponent x ~ z^alpha     {f:.5}");
        }
        None => {
            let _ = writeln!(
                out,
                "  fitted exponent                 - (no curve reached the fit range)"
            );
        }
    }
    let _ = writeln!(
        out,
        "  expected 1/(1+q) (eq:wide)      {:.5}",
        r.expected_exponent
    );
    let _ = writeln!(out, "  fit range                       {:.1e} <= z <= {:.1e}  ({} curves, |theta| <= {:.3} there)",
        r.fit_range[0], r.fit_range[1], r.curves.len(), r.max_theta_in_fit);
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "full equation eq:full by characteristics, mu(theta) = {}:",
        full.mu
    );
    if let Some(f) = full.fitted_exponent {
        let _ = writeln!(
            out,
            "  fitted exponent on the same range {f:.5} (data from eq:res at z = {:.1e})",
            full.boundary_heights[0]
        );
    }
    let _ = writeln!(
        out,
        "  level curves through mid-height offsets (data at z_b = {:.3}):",
        full.boundary_heights[1]
    );
    let _ = writeln!(
        out,
        "{:>10} {:>22} {:>18} {:>22}",
        "x/H at H/2", "max |x/x_small - 1|", "z reached", "theta at the ends"
    );
    for c in &full.curves {
        let _ = writeln!(
            out,
            "{:>10.3} {:>22.3e} {:>18} {:>22}",
            c.start[0] / r.height,
            c.max_rel_deviation,
            format!("[{:.3}, {:.3}]", c.z_reached[0], c.z_reached[1]),
            format!("[{:.3}, {:.3}]", c.theta_at_ends[0], c.theta_at_ends[1])
        );
    }
    let devs: Vec<f64> = full.curves.iter().map(|c| c.max_rel_deviation).collect();
    let monotone = devs.windows(2).all(|w| w[1] >= w[0]);
    let worst = devs.iter().cloned().fold(0.0f64, f64::max);
    let _ = writeln!(
        out,
        "  {}{}",
        if monotone {
            "the deviation from the small-theta curves grows with the distance from the centre (larger theta), as higher orders in theta would"
        } else {
            "the deviation from the small-theta curves does NOT grow steadily with theta: not the pattern of neglected higher orders"
        },
        if worst > 0.5 {
            format!(
                "; it reaches {:.0} %: the small-theta picture does not hold on the outer curves",
                100.0 * worst
            )
        } else {
            String::new()
        }
    );
    for b in &full.breakdowns {
        let _ = writeln!(out, "  breakdown: {b}");
    }
    let _ = writeln!(out, "  below z_b the solution is not computed: near the slit theta grows like z^(alpha-1) along the curves and the");
    let _ = writeln!(out, "  small-angle (and quasi-static) assumptions fail; towards the free surface eq:res diverges like");
    let _ = writeln!(out, "  1/((1 - z/H) ln(1 - z/H)), and the curves end where theta leaves the friction law's range or the fan.");
    out
}

/// The error bars of a data foliation as a table: value +/- one standard
/// deviation of theta, kappa1, kappa3 (and the residual when computed).
pub fn error_bar_text(
    geometry: crate::model::geometry::Geometry,
    points: &[[f64; 2]],
    bars: &[crate::kernel::uncertainty::ErrorBars],
    through: &str,
) -> String {
    let mut out = String::new();
    let [h, z] = geometry.coordinate_names();
    let _ = writeln!(
        out,
        "\nerror bars (one standard deviation: the data noise propagated through {through}, delta method):"
    );
    let with_r = bars.iter().flatten().any(|b| b.residual.is_some());
    let _ = writeln!(
        out,
        "{:>10} {:>10} {:>11} {:>11} {:>11}{}",
        h,
        z,
        "std theta",
        "std kappa1",
        "std kappa3",
        if with_r {
            format!(" {:>11} {:>11} {:>11}", "std R1", "std R2", "std R3")
        } else {
            String::new()
        }
    );
    for (p, b) in points.iter().zip(bars) {
        match b {
            Some(b) => {
                let r = match b.residual {
                    Some(r) => format!(" {:>11.3e} {:>11.3e} {:>11.3e}", r[0], r[1], r[2]),
                    None => String::new(),
                };
                let _ = writeln!(
                    out,
                    "{:>10.4} {:>10.4} {:>11.3e} {:>11.3e} {:>11.3e}{r}",
                    p[0], p[1], b.frame.theta, b.frame.kappa1, b.frame.kappa3
                );
            }
            None => {
                let _ = writeln!(out, "{:>10.4} {:>10.4}   (undefined)", p[0], p[1]);
            }
        }
    }
    out
}

/// The fit diagnostics as text.
pub fn fit_text(r: &crate::studies::fit::FitReport) -> String {
    let s = &r.summary;
    let [h, z] = s.geometry.coordinate_names();
    let mut out = String::new();
    let _ = writeln!(out, "shearfree fit: {} ({} scene)", s.source, s.geometry);
    let layout = match s.grid {
        Some([a, b]) if s.missing > 0 => format!(
            "{a} x {b} grid, {} nodes missing (NaN or absent: weight 0, gaps masked)",
            s.missing
        ),
        Some([a, b]) => format!("{a} x {b} grid"),
        None => format!("{} scattered points", s.samples),
    };
    let _ = writeln!(
        out,
        "  data          {layout}, {h} in [{}, {}], {z} in [{}, {}]",
        s.range[0][0], s.range[0][1], s.range[1][0], s.range[1][1]
    );
    let _ = writeln!(
        out,
        "  model         {} of degree {}, difference penalty of order {}, {} x {} segments",
        s.model, s.degree, s.penalty_order, s.segments[0], s.segments[1]
    );
    let _ = writeln!(
        out,
        "  smoothing     lambda_{h} = {:.3e}, lambda_{z} = {:.3e} ({}){}",
        s.smoothing[0],
        s.smoothing[1],
        s.smoothing_chosen_by,
        if s.smoothing_at_search_edge {
            "  WARNING: at the edge of the searched range 1e-12..1e12"
        } else {
            ""
        }
    );
    let _ = writeln!(
        out,
        "  edf           {:.1} effective parameters for {} values",
        s.edf, s.samples
    );
    let _ = writeln!(
        out,
        "  noise         {:.3e} (std estimated from the residuals)",
        s.noise
    );
    let _ = writeln!(
        out,
        "  residual      RMS {:.3e}, largest {:.2} noise std",
        s.residual_rms, s.max_standardised_residual
    );
    let _ = writeln!(
        out,
        "  frame         defined at {} nodes; masked: {} in the edge band ({:.3e} in {h}, {:.3e} in {z}){}, {} with |grad omega| below the noise gate ({:.2} standard errors), {} otherwise undefined",
        s.nodes_defined,
        s.nodes_near_edge,
        s.edge_margin[0],
        s.edge_margin[1],
        if s.grid.is_none() || s.missing > 0 {
            " or in a gap of the data"
        } else {
            ""
        },
        s.nodes_below_noise,
        s.noise_gate,
        s.nodes_undefined_otherwise
    );
    let _ = writeln!(
        out,
        "  orientation   {}",
        if s.reversed {
            "e1 and e3 reversed against grad omega (theta + pi; kappa1, kappa3 change sign), as every command orients these sheets"
        } else {
            "e3 along grad omega"
        }
    );
    let n = s.samples as f64;
    if s.max_standardised_residual > 3.0 + 2.0 * n.ln().sqrt() {
        let _ = writeln!(
            out,
            "  note          some residuals exceed what Gaussian noise of this size gives: outliers, or structure the spline does not follow (try more --segments)"
        );
    }
    out
}

/// Render a balance fit: the parameters with standard errors, the residual
/// before and after, the correlations, and what is undetermined.
#[cfg(feature = "balance")]
pub fn balance_text(
    r: &crate::studies::balance::BalanceReport,
    header: &str,
    question: &str,
) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "{header}");
    let what = match r.scale {
        crate::studies::balance::ResidualScale::Absolute => "R = div(sigma) - F",
        crate::studies::balance::ResidualScale::Stress => {
            "R relative to the stress (R1/P', R2/tau, R3/P)"
        }
    };
    let _ = writeln!(out, "minimised: the weighted sum of squares of {what}");
    let _ = writeln!(
        out,
        "{} point(s), {} left out (residual undefined at the start); {} residual components depend on the parameters",
        r.points, r.undefined_points, r.residuals_used
    );
    let width = r.parameters.iter().map(|p| p.name.len()).max().unwrap_or(1);
    for p in &r.parameters {
        let value = match (p.value, p.std) {
            (Some(v), Some(s)) => format!("{v:.10} ± {s:.2e}"),
            (Some(v), None) if r.degenerate.is_some() => {
                format!("{v:.10} (no standard error: the balance is degenerate)")
            }
            (Some(v), None) => format!("{v:.10} (no standard error: no degree of freedom left)"),
            (None, _) => format!(
                "undetermined (the optimiser stopped at {:.6e})",
                p.value_at_stop
            ),
        };
        let bound = if p.at_bound { "  AT A BOUND" } else { "" };
        let _ = writeln!(
            out,
            "  {:<width$} = {value}   (start {}){bound}",
            p.name, p.start
        );
    }
    let _ = writeln!(
        out,
        "residual RMS {:.3e} at the start -> {:.3e} (max |R| {:.3e}); {} evaluations",
        r.residual_rms_start, r.residual_rms, r.residual_max, r.iterations
    );
    for u in &r.undetermined {
        let combo: Vec<String> = u
            .combination
            .iter()
            .map(|(n, c)| format!("{c:+.4} d{n}"))
            .collect();
        let _ = writeln!(
            out,
            "UNDETERMINED: the residual does not change along {} (relative singular value {:.1e})",
            combo.join(" "),
            u.relative_singular_value
        );
    }
    if r.parameters.len() > 1 {
        let _ = writeln!(out, "correlation:");
        for (p, row) in r.parameters.iter().zip(&r.correlation) {
            let cells: Vec<String> = row
                .iter()
                .map(|c| {
                    c.map(|c| format!("{c:>+7.4}"))
                        .unwrap_or_else(|| "      -".into())
                })
                .collect();
            let _ = writeln!(out, "  {:<width$} {}", p.name, cells.join(" "));
        }
    }
    if let Some(d) = &r.data {
        let _ = writeln!(
            out,
            "errors from the data: the noise and smoothing bias of the fitted sheets, propagated through the balance at {} points",
            d.points
        );
        for (((p, n), b), s) in r.parameters.iter().zip(&d.noise).zip(&d.bias).zip(&d.std) {
            if let (Some(v), Some(n), Some(b), Some(s)) = (p.value, n, b, s) {
                let scatter = p
                    .scatter_std
                    .map(|x| format!("; the residual's scatter alone says {x:.2e}"))
                    .unwrap_or_default();
                let _ = writeln!(
                    out,
                    "  {:<width$}   noise {n:.2e}, smoothing bias {b:.2e}{scatter}",
                    p.name
                );
                if v.abs() <= 2.0 * s {
                    let _ = writeln!(
                        out,
                        "  {:<width$}   the data do not determine its sign: the 2-sigma interval [{:.4}, {:.4}] contains 0",
                        p.name,
                        v - 2.0 * s,
                        v + 2.0 * s
                    );
                }
            }
        }
        if let Some(g) = &d.goodness {
            let _ = writeln!(out, "goodness of fit: {}", g.verdict());
        }
    }
    let verdict = match (&r.degenerate, r.converged) {
        (Some(_), _) => "DEGENERATE",
        (None, true) => "CONVERGED",
        (None, false) => "NOT CONVERGED",
    };
    let _ = writeln!(out, "{verdict}: {}", r.reason);
    let _ = writeln!(out, "question: {question}");
    let _ = writeln!(out, "answer: {}", crate::studies::balance::answer(r));
    out
}

/// Render a balance's bootstrap: each parameter's spread over the refits
/// beside its standard error.
#[cfg(feature = "balance")]
pub fn bootstrap_text(
    r: &crate::studies::balance::BalanceReport,
    b: &crate::studies::balance::data::Bootstrap,
) -> String {
    let mut out = format!(
        "bootstrap: {} refits of resampled data ({} failed)\n",
        b.draws, b.failed
    );
    for (j, p) in r.parameters.iter().enumerate() {
        let std = p
            .std
            .map(|s| format!("{s:.2e}"))
            .unwrap_or_else(|| "-".into());
        let _ = writeln!(
            out,
            "  {}: spread {:.2e} (standard error {std}), mean shift {:+.2e}",
            p.name, b.std[j], b.shift[j]
        );
    }
    out
}

/// Render a comparison of laws fitted on the same sheets, best first.
#[cfg(feature = "balance")]
pub fn compare_text(
    fits: &[(String, String, crate::studies::balance::BalanceReport)],
    order: &[usize],
    comparable: bool,
) -> String {
    let mut out = String::new();
    let best = order
        .first()
        .map(|i| fits[*i].2.residual_rms)
        .unwrap_or(f64::NAN);
    let _ = writeln!(
        out,
        "{:<4} {:<14} {:>2} {:>12} {:>10} {:>12} {:>12}  converged   parameters",
        "rank", "law", "k", "RMS |R|", "RMS/best", "AIC", "BIC"
    );
    for (rank, i) in order.iter().enumerate() {
        let (name, _, r) = &fits[*i];
        let crit = |c: Option<f64>| {
            c.map(|c| format!("{c:.2}"))
                .unwrap_or_else(|| "-inf".into())
        };
        let values: Vec<String> = r
            .parameters
            .iter()
            .map(|p| match (p.value, p.std) {
                (Some(v), Some(s)) => format!("{} = {v:.6} ± {s:.2e}", p.name),
                (Some(v), None) => format!("{} = {v:.6}", p.name),
                (None, _) => format!("{} undetermined", p.name),
            })
            .collect();
        let _ = writeln!(
            out,
            "{:<4} {:<14} {:>2} {:>12.3e} {:>10.3e} {:>12} {:>12}  {:<10}  {}",
            rank + 1,
            name,
            r.parameters.len(),
            r.residual_rms,
            r.residual_rms / best,
            crit(r.effective_aic().or(r.aic)),
            crit(r.bic),
            match (&r.degenerate, r.converged) {
                (Some(_), _) => "DEGENERATE",
                (None, true) => "yes",
                (None, false) => "NO",
            },
            values.join(", ")
        );
    }
    for (name, formula, r) in fits {
        let _ = writeln!(out, "  {name}: mu = {formula}; {}", r.reason);
        if let Some(g) = r.data.as_ref().and_then(|d| d.goodness.as_ref()) {
            let _ = writeln!(out, "  {name}: {}", g.verdict());
        }
    }
    if fits.iter().all(|f| f.2.effective_aic().is_some()) {
        let _ = writeln!(
            out,
            "AIC here is the data's: chi^2 of the residual over its error bars, scaled to the effective number of independent values, + 2k"
        );
    }
    if !comparable {
        let _ = writeln!(
            out,
            "WARNING: the fits did not use the same points (some are undefined for one law and not another); the criteria are not comparable"
        );
    }
    out
}

/// Render a dome.
pub fn dome_text(d: &crate::studies::dome::DomeSolution) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Unger's dome (eq:26 minimised over surfaces closing on the axis), H = {}, Rs = {}",
        d.height, d.rs
    );
    let _ = writeln!(
        out,
        "  apex height z_a        {:.8}   (z_a/H = {:.6})",
        d.apex_height,
        d.apex_height / d.height
    );
    let _ = writeln!(out, "  torque f (eq:26)       {:.8e}", d.torque);
    for [a, t] in &d.other_roots {
        let _ = writeln!(
            out,
            "  other dome             z_a = {a:.8}, torque {t:.8e} (larger: not the minimiser)"
        );
    }
    let _ = writeln!(out, "  curve (apex to slit):");
    curve_rows(&mut out, &d.curve);
    out
}

/// Render the selection between the open band and the dome.
pub fn selection_text(s: &crate::studies::dome::Selection) -> String {
    use crate::studies::dome::Branch;
    let mut out = String::new();
    let (open_t, dome_t) = (
        s.open.as_ref().map(|o| o.torque),
        s.dome.as_ref().map(|d| d.torque),
    );
    let word = |t: Option<f64>| {
        t.map(|t| format!("{t:.8e}"))
            .unwrap_or_else(|| "none".into())
    };
    let _ = writeln!(
        out,
        "H/Rs = {:.6}: torque of the open band {}, of the dome {}; selected: {} (least torque)",
        s.height / s.rs,
        word(open_t),
        word(dome_t),
        match s.branch {
            Branch::Open => "OPEN BAND",
            Branch::Dome => "DOME",
            Branch::InnerWall => "INNER WALL",
        }
    );
    if let Some(w) = &s.wall {
        let _ = writeln!(
            out,
            "  inner-wall branch: touches the wall R_i = {} at z_w = {:.8}, torque {:.8e} (wall part {:.6e})",
            w.inner_radius, w.contact_height, w.torque, w.wall_torque
        );
    }
    let _ = writeln!(
        out,
        "  the selected shear surface ends on {}",
        s.branch.ends_on()
    );
    match (s.branch, &s.open, &s.dome) {
        (Branch::Open, Some(o), _) => out.push_str(&unger_text(o)),
        (Branch::Dome, _, Some(d)) => {
            out.push_str(&dome_text(d));
            if let Some(o) = &s.open {
                let _ = writeln!(
                    out,
                    "  (the open band, R_c = {:.8}, exists but is metastable: its torque is larger)",
                    o.rc
                );
            }
        }
        _ => {}
    }
    out
}

/// Render the transition.
pub fn transition_text(t: &crate::studies::dome::Transition) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "Unger's open band against the dome, Rs = {}:", t.rs);
    let _ = writeln!(
        out,
        "  transition height      H = {:.9}   (H/Rs = {:.9}): equal torque {:.8e}",
        t.transition_height,
        t.transition_height / t.rs,
        t.torque_at_transition
    );
    let _ = writeln!(
        out,
        "  dome apex there        z_a = {:.9}   (z_a/Rs = {:.9})",
        t.apex_height_at_transition,
        t.apex_height_at_transition / t.rs
    );
    let _ = writeln!(
        out,
        "  open band's limit      H = {:.9}   (H/Rs = {:.9}): metastable between the two",
        t.open_limit,
        t.open_limit / t.rs
    );
    out
}

/// The text of a `measure` report.
pub fn measure_text(r: &crate::studies::measure::MeasureReport, header: &str) -> String {
    let mut s = format!("{header}\n");
    s.push_str(&format!(
        "  frame and stress defined at {} of {} nodes; noise: omega {}, stress components {}\n\n",
        r.defined,
        r.points.len(),
        sci(r.omega_noise),
        r.stress_noise
            .iter()
            .map(|v| sci(*v))
            .collect::<Vec<_>>()
            .join(" ")
    ));
    if r.stress_errors_given {
        s.push_str("  stress errors: the file's per-node NAME_std columns (the noise above is the fields' own estimate, not used)\n");
    }
    if r.correlated_nodes > 1.0 {
        s.push_str(&format!(
            "  correlated errors: {:.1} nodes count as one independent value (bins' errors and chi-square tests)\n",
            r.correlated_nodes
        ));
    }
    if r.stress_errors_given || r.correlated_nodes > 1.0 {
        s.push('\n');
    }
    s.push_str("The stress in the SFS basis against eq:stressr (P = s33; mean +/- standard error, rms against the noise's rms):\n");
    for (name, d) in ["s12/P", "s13/P", "(s22 - s33)/P"].iter().zip(&r.sfs_form) {
        s.push_str(&format!(
            "  {name:<14} mean {} +/- {}   rms {} (noise {})   max |.| {}   chi2/dof against 0: {:.2}\n",
            sci(d.mean),
            sci(d.mean_std),
            sci(d.rms),
            sci(d.rms_noise),
            sci(d.max),
            d.chi2_per_dof
        ));
    }
    let binning = match r.binning {
        crate::studies::measure::Binning::EqualCount => "equal-count",
        crate::studies::measure::Binning::EqualWidth => "equal-width",
    };
    let range = r
        .theta_range
        .map(|[lo, hi]| format!(" (nodes with theta in [{lo}, {hi}] only)"))
        .unwrap_or_default();
    s.push_str(&format!(
        "\nmu = s23/s33 and nu = s11/s33 in {} {binning} bins of theta{range}:\n",
        r.bins.len()
    ));
    s.push_str(&format!(
        "  {:>9} {:>6} {:>10} {:>9} {:>10} {:>9} {:>8} {:>8} {:>8}\n",
        "theta", "count", "mu", "+/-", "nu", "+/-", "chi2/dof", "z split", "sheet"
    ));
    for b in &r.bins {
        s.push_str(&format!(
            "  {:>9.4} {:>6} {:>10.5} {:>9.5} {:>10.5} {:>9.5} {:>8.2} {:>8.2} {:>8.2}\n",
            b.theta,
            b.count,
            b.mu,
            b.mu_std,
            b.nu,
            b.nu_std,
            b.mu_chi2_per_dof,
            b.mu_split_z,
            b.mu_split_sheet
        ));
    }
    let t = &r.theta_alone;
    s.push_str(&format!(
        "\nDo mu and nu depend on theta alone? chi2/dof of mu about the in-bin quadratics {:.3} (z = {:.2}, {} dof), of nu {:.3} (z = {:.2}); mu's split by height z = {:.2}, by sheet z = {:.2}\n",
        t.mu_chi2_per_dof, t.mu_chi2_z, t.dof, t.nu_chi2_per_dof, t.nu_chi2_z, t.mu_split_z, t.mu_split_sheet
    ));
    if t.mixed_zones {
        s.push_str(&format!(
            "  WARNING: {} binned nodes have |theta| > pi/2: the bins mix the sheets of two zones (a second zone, or a zone cut by the data's edge); the test is not passed. --theta-range LO:HI keeps one zone\n",
            t.beyond_vertical
        ));
    }
    s.push_str(&match (t.consistent, t.exact_to) {
        (true, Some(e)) => format!(
            "  consistent, exact to {e:.0e}: the data carry no noise above the resolution floor ({:.0e} of mu and nu), and mu depends on theta alone to {e:.0e} (rms about the in-bin quadratics)\n",
            crate::studies::measure::RESOLUTION
        ),
        (true, None) => "  consistent: the scatter within the bins is the measurement noise, with no trend in height or sheet (every z-score <= 3)\n".to_string(),
        (false, _) => {
        "  NOT consistent: more scatter than the noise, or a trend at fixed theta (a z-score > 3): mu or nu depends on more than theta, or the error bars are too small\n".to_string()
        }
    });
    let b = &r.balance;
    s.push_str(&format!(
        "\nBalance of the measured stress, |div sigma - F| over {} nodes: rms {}, max {}{}\n",
        b.points,
        sci(b.rms),
        sci(b.max),
        b.rms_relative
            .map(|v| format!(" (rms / rho g = {})", sci(v)))
            .unwrap_or_default()
    ));
    s
}

/// The text of a law fit to binned mu(theta), with the residual of the
/// fitted law when it was computed.
#[cfg(feature = "balance")]
pub fn law_fit_text(
    f: &crate::studies::law_fit::LawFit,
    residual: Option<&crate::kernel::residual::ResidualSummary>,
) -> String {
    let mut s = format!(
        "\nThe law mu(theta) = {} fitted to the bins ({}):\n",
        f.formula,
        if f.converged {
            "converged".to_string()
        } else {
            format!("NOT converged: {}", f.reason)
        }
    );
    for (j, p) in f.parameters.iter().enumerate() {
        let naive = f
            .simex
            .as_ref()
            .map(|m| {
                format!(
                    "   (corrected for theta's errors; as measured {})",
                    sci(m.naive.parameters[j].value)
                )
            })
            .unwrap_or_default();
        s.push_str(&format!(
            "  {} = {} +/- {}{naive}\n",
            p.name,
            sci(p.value),
            sci(p.std)
        ));
    }
    s.push_str(&format!(
        "  chi2/dof {:.3} with {} dof ({})\n",
        f.chi2_per_dof,
        f.dof,
        if f.chi2_per_dof <= 1.0 + 3.0 * (2.0 / f.dof.max(1) as f64).sqrt() {
            "the template describes the bins within their errors"
        } else {
            "more scatter about the template than the bins' errors"
        }
    ));
    if let Some(r) = residual {
        s.push_str(&format!(
            "  residual of eq. (18) for this law on the measured sheets: rms |R| {}, max {} over {} points ({} undefined)\n",
            sci(r.rms),
            sci(r.max),
            r.points,
            r.undefined
        ));
    }
    s
}

/// The text of Fenistein's erfc model of a data file.
#[cfg(feature = "balance")]
pub fn erfc_model_text(m: &crate::studies::fenistein::ErfcModel, file: &str) -> String {
    let mut s = format!(
        "shearfree fit --data-model erfc: {file}\n  omega = a + b erfc((h - Rc(z))/W(z))/2 at {} heights ({} skipped), residual RMS {}\n\n",
        m.heights.len(),
        m.skipped.len(),
        sci(m.rms)
    );
    s.push_str(&format!(
        "  {:>9} {:>12} {:>10} {:>12} {:>10} {:>10}\n",
        "z", "Rc", "+/-", "W", "+/-", "rms"
    ));
    for f in &m.heights {
        s.push_str(&format!(
            "  {:>9.4} {:>12.6} {:>10.2e} {:>12.6} {:>10.2e} {:>10.2e}\n",
            f.z, f.rc, f.rc_std, f.w, f.w_std, f.rms
        ));
    }
    for (z, why) in &m.skipped {
        s.push_str(&format!("  {z:>9.4}   skipped: {why}\n"));
    }
    let poly = |name: &str, p: &crate::studies::fenistein::Polynomial| {
        let terms: Vec<String> = p
            .coefficients
            .iter()
            .zip(&p.std)
            .enumerate()
            .map(|(k, (c, e))| format!("({} +/- {}) z^{k}", sci(*c), sci(*e)))
            .collect();
        format!(
            "  {name}(z) = {}   (degree {} = min(5, heights/4), chi2/dof {:.2})\n",
            terms.join(" + "),
            p.coefficients.len() - 1,
            p.chi2_per_dof
        )
    };
    s.push('\n');
    s.push_str(&poly("Rc", &m.rc));
    s.push_str(&poly("W", &m.w));
    s.push_str(&format!(
        "\nThe foliation, for check, residual and balance (or --data FILE --data-model erfc):\n  --omega '{}'\n",
        m.omega
    ));
    s
}
