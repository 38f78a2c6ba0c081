//! Reports of fits to data: the P-spline fit and its error bars, the
//! balance of a law with its bootstrap and comparison, the measured stress,
//! the law fitted to binned angles and the erfc model.

use super::*;
use std::fmt::Write;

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
        data_errors_text(&mut out, r, d, width);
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
    #[cfg(feature = "balance")]
    if let Some(m) = &r.erfc {
        s.push_str(&format!(
            "  sheets: Fenistein's erfc model, omega = {} ({} heights fitted, {} skipped; profile rms {}); theta's errors from the tables of Rc(z) and W(z)\n",
            m.omega,
            m.heights.len(),
            m.skipped.len(),
            sci(m.rms)
        ));
    }
    if let Some([rms, l]) = r.omega_given_noise {
        s.push_str(&format!(
            "  theta errors: from the file's per-node errors of omega (rms {}), correlated over {l}; the smoothing chosen by the unbiased risk with them\n",
            sci(rms)
        ));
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

/// The lines of a balance's errors from the data behind its sheets.
#[cfg(feature = "balance")]
fn data_errors_text(
    out: &mut String,
    r: &crate::studies::balance::BalanceReport,
    d: &crate::studies::balance::data::DataErrors,
    width: usize,
) {
    let how = match d.noise_draws {
        0 => "the noise propagated linearly".to_string(),
        n => format!("the noise from {n} refits over draws of the data's noise"),
    };
    let _ = writeln!(
        out,
        "errors from the data: the noise, smoothing bias and resolution of the fitted sheets through the balance at {} points ({how})",
        d.points
    );
    if let Some(c) = &d.resolution_refits {
        let fewer: Vec<String> = c.fewer.iter().map(|f| f.to_string()).collect();
        let _ = writeln!(
            out,
            "resolution: the spread of the estimate over the sheets' basis and refits with {} segments fewer in each direction",
            fewer.join(" and ")
        );
    }
    for (i, p) in r.parameters.iter().enumerate() {
        if let (Some(v), Some(n), Some(b), Some(s)) = (p.value, d.noise[i], d.bias[i], d.std[i]) {
            let res = d.resolution[i]
                .map(|x| format!(", resolution {x:.2e}"))
                .unwrap_or_default();
            let scatter = p
                .scatter_std
                .map(|x| format!("; the residual's scatter alone says {x:.2e}"))
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "  {:<width$}   noise {n:.2e}, smoothing bias {b:.2e}{res}{scatter}",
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
