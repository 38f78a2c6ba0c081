//! Reports of the reference's studies: Unger's curve and its branches, the
//! family scan, the tension check, the small-angle study.

use std::fmt::Write;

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
