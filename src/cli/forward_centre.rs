//! The centre of the zone in `shearfree forward`: the least-torque curve of
//! the law (`studies::centre`) and `--fit`, the law's free parameters
//! fitted to centre positions (`studies::rc_fit`).

use crate::cli::forward::ForwardArgs;
use serde_json::{json, Value};
use shearfree::error::Error;
use shearfree::expr::{Expr, Params};
use shearfree::model::geometry::Geometry;
use shearfree::model::parametric::parse_free;
use shearfree::model::table::parse_table_of;
use shearfree::quantity::Quantity;
use shearfree::studies::centre::{self, AngleLaw, Centre, LawDome, LawSelection};
use shearfree::studies::dome::Branch;
use shearfree::studies::rc_fit::{self, RcFit, RcTarget};
use shearfree::studies::unger::{fenistein_rc, UngerOptions};
use shearfree::studies::width_exponent::{WidthExponent, Widths};

/// The smallest chi-square p-value of a fit that counts as consistent.
const CONSISTENT_P: f64 = 1e-3;

/// A fit of the law to centre positions, with what it was fitted to.
pub struct Fitted {
    /// The fit.
    pub fit: RcFit,
    /// `fenistein` or the table's path.
    pub source: String,
    /// Table lines left out (no value).
    pub skipped: Vec<usize>,
    /// The experiments' alpha range.
    pub alpha_range: [f64; 2],
    /// With `--widths`: alpha measured from the widths, and the table's
    /// lines left out.
    pub widths: Option<(WidthExponent, Vec<usize>)>,
}

fn parse_range(text: &str) -> Result<[f64; 2], Error> {
    let bad = |reason: &str| Error::Malformed {
        quantity: Quantity::AlphaRange,
        text: text.to_string(),
        reason: reason.to_string(),
    };
    let number = |t: &str, what: &str| -> Result<f64, Error> {
        t.trim()
            .parse()
            .map_err(|_| bad(&format!("{what} is not a number")))
    };
    let [lo, hi] = match text.split_once(':') {
        Some((lo, hi)) => [number(lo, "LO")?, number(hi, "HI")?],
        None => {
            let a = number(text, "the exponent")?;
            [a, a]
        }
    };
    if !(lo > 0.0 && hi >= lo && hi <= 1.0) {
        return Err(bad("need 0 < LO <= HI <= 1 (LO:HI, or one value)"));
    }
    Ok([lo, hi])
}

/// `--fit`: None without it; the free parameters fitted to the target.
pub fn fit(a: &ForwardArgs, params: &Params, rs: f64) -> Result<Option<Fitted>, Error> {
    let alpha_range = parse_range(&a.alpha)?;
    let Some(source) = &a.fit else {
        if !a.free.is_empty() {
            return Err(Error::Invalid(
                "--free names parameters to fit; it needs --fit fenistein|FILE".into(),
            ));
        }
        return Ok(None);
    };
    if a.geometry != Geometry::Axisymmetric {
        return Err(Error::Invalid(
            "--fit fits the centre of the axisymmetric cell; the planar scene has none".into(),
        ));
    }
    let free = parse_free(&a.free, &[])?;
    if free.is_empty() {
        return Err(Error::Invalid(
            "--fit needs at least one --free NAME=START (a parameter of --mu)".into(),
        ));
    }
    let mut vars = vec!["theta"];
    vars.extend(free.iter().map(|f| f.name.as_str()));
    let mut fixed = params.clone();
    for f in &free {
        fixed.remove(&f.name);
    }
    let expr = Expr::parse(&a.mu, &vars, &fixed).map_err(|source| Error::Formula {
        quantity: Quantity::FrictionLaw,
        source,
    })?;
    let used = shearfree::expr::names_in(&a.mu);
    if let Some(f) = free.iter().find(|f| !used.contains(&f.name)) {
        return Err(Error::Invalid(format!(
            "--free {}: the law `{}` does not use it",
            f.name, a.mu
        )));
    }
    let starts: Vec<f64> = free.iter().map(|f| f.start).collect();
    let law = AngleLaw::new(expr, starts.clone())?;
    let (target, skipped) = if source == "fenistein" {
        (rc_fit::fenistein_target(), vec![])
    } else {
        let path = std::path::Path::new(source);
        let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
            action: "read",
            path: path.to_path_buf(),
            source: e,
        })?;
        let table = parse_table_of(Quantity::CentrePositions, &text, source)?;
        RcTarget::from_table(&table, source, a.height, rs)?
    };
    let widths = a.widths.as_deref().map(measured_widths).transpose()?;
    let names: Vec<String> = free.iter().map(|f| f.name.clone()).collect();
    let fit = crate::cli::commands::with_spinner("fitting the law to the centre", || {
        rc_fit::fit_centre(&law, &names, &starts, &target, &UngerOptions::default())
    })?;
    Ok(Some(Fitted {
        fit,
        source: source.clone(),
        skipped,
        alpha_range,
        widths,
    }))
}

/// `--widths FILE`: the width exponent of the table's W(z).
fn measured_widths(path: &std::path::Path) -> Result<(WidthExponent, Vec<usize>), Error> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
        action: "read",
        path: path.to_path_buf(),
        source: e,
    })?;
    let name = path.display().to_string();
    let table = parse_table_of(Quantity::Widths, &text, &name)?;
    let w = Widths::from_table(&table, &name)?;
    Ok((w.exponent()?, w.skipped))
}

/// Whether the fit's alpha = 1/(1+q) agrees with the widths: within two
/// standard errors of the difference from the measured exponent, or (without
/// `--widths`) falling in the experiments' range within two of its own.
fn alpha_agrees(f: &Fitted) -> bool {
    let [a, s] = f.fit.alpha;
    if let Some((w, _)) = &f.widths {
        return w.agrees_with(f.fit.alpha);
    }
    let [lo, hi] = f.alpha_range;
    a + 2.0 * s >= lo && a - 2.0 * s <= hi
}

/// The fit as JSON (`parameters.NAME.value`, `.std`).
pub fn fit_json(f: &Fitted) -> Value {
    let mut params = serde_json::Map::new();
    for p in &f.fit.parameters {
        params.insert(p.name.clone(), json!({"value": p.value, "std": p.std}));
    }
    let [lo, hi] = f.alpha_range;
    json!({
        "target": f.source,
        "skipped_lines": f.skipped,
        "parameters": params,
        "correlation": f.fit.correlation,
        "predicted": f.fit.predicted,
        "rms": f.fit.rms,
        "max_misfit": f.fit.max_misfit,
        "chi2_per_dof": f.fit.chi2_per_dof,
        "p_value": f.fit.p_value,
        "consistent": f.fit.p_value.map(|p| p >= CONSISTENT_P),
        "dof": f.fit.dof,
        "errors_from": if f.fit.errors_from_misfit { "misfit" } else { "given errors" },
        "q": {"value": f.fit.q[0], "std": f.fit.q[1]},
        "alpha": {"value": f.fit.alpha[0], "std": f.fit.alpha[1], "experiments": [lo, hi],
                  "q_range": [1.0 / hi - 1.0, 1.0 / lo - 1.0], "one_q_explains_both": alpha_agrees(f),
                  "widths": f.widths.as_ref().map(|(w, skipped)| {
                      let mut v = w.report();
                      v["skipped_lines"] = json!(skipped);
                      v
                  })},
        "converged": f.fit.converged,
        "iterations": f.fit.iterations,
    })
}

/// The fit as text.
pub fn fit_text(f: &Fitted) -> String {
    let fit = &f.fit;
    let mut t = format!(
        "  fit of the centre to {} ({} positions{}):\n",
        if f.source == "fenistein" {
            "Fenistein's law 1 - Rc/Rs = (H/Rs)^(5/2), H/Rs = 0.10..0.60"
        } else {
            f.source.as_str()
        },
        fit.predicted.len(),
        if f.skipped.is_empty() {
            String::new()
        } else {
            format!("; lines {:?} without a value left out", f.skipped)
        }
    );
    for p in &fit.parameters {
        t += &format!("    {} = {:.6} +/- {:.6}\n", p.name, p.value, p.std);
    }
    t += &format!(
        "    misfit: rms {:.3e}, max {:.3e}{}\n",
        fit.rms,
        fit.max_misfit,
        match fit.chi2_per_dof {
            Some(c) => format!(", chi2/dof = {c:.3} ({} dof)", fit.dof),
            None => " (no errors given: the errors are scaled by this misfit, a measure of how far the law's family is from the curve, not a confidence interval)".to_string(),
        }
    );
    if let Some(p) = fit.p_value {
        t += &if p >= CONSISTENT_P {
            format!("    consistent: the law's centre meets the positions within their errors (p = {p:.3})\n")
        } else {
            format!(
                "    NOT CONSISTENT: the law's centre does not meet the positions within their errors ({}); the errors above assume it does and are not confidence intervals\n",
                if p < 1e-16 { "p < 1e-16".to_string() } else { format!("p = {p:.1e}") }
            )
        };
    }
    let [lo, hi] = f.alpha_range;
    t += &format!(
        "    q = -mu''(0)/mu(0) = {:.4} +/- {:.4}: width exponent alpha = 1/(1+q) = {:.4} +/- {:.4}\n",
        fit.q[0], fit.q[1], fit.alpha[0], fit.alpha[1]
    );
    if let Some((w, _)) = &f.widths {
        t += &widths_text(f, w);
        return t + not_converged(fit);
    }
    t += &if alpha_agrees(f) {
        format!("    one q explains both: alpha lies in the experiments' {lo}-{hi}\n")
    } else {
        format!(
            "    no single q explains both: the widths' alpha = {lo}-{hi} needs q in {:.3}-{:.3}, the centre wants q = {:.4}\n",
            1.0 / hi - 1.0,
            1.0 / lo - 1.0,
            fit.q[0]
        )
    };
    t + not_converged(fit)
}

fn not_converged(fit: &RcFit) -> &'static str {
    if fit.converged {
        ""
    } else {
        "    NOT CONVERGED: the fit stopped after 100 iterations\n"
    }
}

/// The measured exponent against the centre's, as text.
fn widths_text(f: &Fitted, w: &WidthExponent) -> String {
    let mut t = format!(
        "    measured widths: alpha = {:.4} +/- {:.4} (ln W against ln z, {} heights, z = {:.4}..{:.4}{}), q = 1/alpha - 1 = {:.4}\n",
        w.alpha,
        w.std,
        w.points,
        w.z_range[0],
        w.z_range[1],
        match (w.chi2_per_dof, w.p_value) {
            (Some(c), Some(p)) => format!("; chi2/dof = {c:.3}, p = {p:.3}"),
            _ => "; no errors given: the error is scaled by the scatter".into(),
        },
        1.0 / w.alpha - 1.0
    );
    if w.p_value.is_some_and(|p| p < CONSISTENT_P) {
        t += "    NOT A POWER LAW: ln W is not a straight line in ln z within the widths' errors; alpha is the line's slope only\n";
    }
    let [a, s] = f.fit.alpha;
    t += &if alpha_agrees(f) {
        format!("    one q explains both: the centre's alpha {a:.4} +/- {s:.4} agrees with the widths' within two standard errors\n")
    } else {
        format!(
            "    no single q explains both: the centre's alpha {a:.4} +/- {s:.4} differs from the widths' by {:.1} standard errors\n",
            w.separation(f.fit.alpha)
        )
    };
    t
}

/// The centre of the law `mu` (axisymmetric only): the open band and the
/// dome at this height, the one of least torque selected.
pub fn centre(mu: &Expr, a: &ForwardArgs, rs: f64) -> Result<Option<LawSelection>, String> {
    if a.geometry != Geometry::Axisymmetric {
        return Ok(None);
    }
    let law = AngleLaw::new(mu.clone(), vec![]).map_err(|e| e.to_string())?;
    centre::select(&law, a.height, rs, &UngerOptions::default())
        .map(Some)
        .map_err(|e| e.to_string())
}

/// `--transition`: the height where the law's zone switches from the open
/// band to the dome (none without the flag or in the planar scene).
pub fn transition(mu: &Expr, a: &ForwardArgs, rs: f64) -> Option<Value> {
    if !a.transition || a.geometry != Geometry::Axisymmetric {
        return None;
    }
    let law = AngleLaw::new(mu.clone(), vec![]).ok()?;
    let t = crate::cli::commands::with_spinner("the open band's switch to the dome", || {
        centre::transition(&law, rs, &UngerOptions::default())
    });
    Some(centre::transition_report(&t))
}

/// The smallest radius of the selected branch's curve (the open band's
/// surface radius, the dome's axis), for the default grid.
pub fn selected_reach(c: &Result<Option<LawSelection>, String>) -> Option<f64> {
    selected_curve(c)?.iter().map(|p| p[0]).reduce(f64::min)
}

/// The selected branch's curve, [[r, z], ...].
pub fn selected_curve(c: &Result<Option<LawSelection>, String>) -> Option<Vec<[f64; 2]>> {
    let Ok(Some(s)) = c else { return None };
    let curve = match s.branch? {
        Branch::Open => &s.open.as_ref().ok()?.curve,
        _ => &s.dome.as_ref().ok()?.curve,
    };
    Some(curve.iter().map(|p| [p[1], p[0]]).collect())
}

/// What the selected branch's curve is, for a figure's legend.
pub fn selected_label(c: &Result<Option<LawSelection>, String>) -> &'static str {
    match c {
        Ok(Some(s)) if s.branch == Some(Branch::Dome) => {
            "the zone's dome (least torque), closing on the axis"
        }
        _ => "centre of the zone (least torque)",
    }
}

/// The centre as JSON (`centre.branch`, `centre.rc_surface`, ...).
pub fn centre_json(c: &Result<Option<LawSelection>, String>) -> Value {
    match c {
        Ok(Some(s)) => s.report(),
        Ok(None) => {
            json!({"none": "the planar scene's centre is not computed (the torque principle is axisymmetric)"})
        }
        Err(why) => json!({"none": why}),
    }
}

/// The centre as text lines.
pub fn centre_text(c: &Result<Option<LawSelection>, String>) -> String {
    let s = match c {
        Ok(Some(s)) => s,
        Ok(None) => return String::new(),
        Err(why) => return format!("  no centre of the zone: {why}\n"),
    };
    let open = s.open.as_ref().ok();
    let dome = s.dome.as_ref().ok();
    let open_line = |o: &Centre| {
        format!(
            "Rc = {:.6} at the surface (Fenistein's law: {:.6}), r'(0) = {:.4}, torque {:.6e}, Legendre margin {:.3}",
            o.rc,
            fenistein_rc(o.height, o.rs),
            o.slope_at_bottom,
            o.torque,
            o.legendre_margin
        )
    };
    let dome_line =
        |d: &LawDome| {
            format!(
            "a dome closing on the axis at z_a = {:.6} ({}), torque {:.6e}, Legendre margin {:.3}",
            d.apex_height,
            if d.apex_cone_angle == 0.0 {
                "leaving it horizontally".to_string()
            } else {
                format!("on a cone {:.4} rad below the horizontal", d.apex_cone_angle)
            },
            d.torque,
            d.legendre_margin
        )
        };
    match (s.branch, open, dome) {
        (Some(Branch::Open), Some(o), d) => {
            let mut t = format!("  centre of the zone (least torque): {}\n", open_line(o));
            if let Some(d) = d {
                t += &format!("    metastable: {}\n", dome_line(d));
            }
            t
        }
        (Some(_), o, Some(d)) => {
            let mut t = format!("  centre of the zone (least torque): {}\n", dome_line(d));
            t += &match (o, &s.open) {
                (Some(o), _) => format!("    metastable: the open band, {}\n", open_line(o)),
                (None, Err(e)) => format!("    no open band: {e}\n"),
                _ => String::new(),
            };
            t
        }
        _ => format!("  no centre of the zone: {}\n", s.neither()),
    }
}

/// `--transition` as a text line.
pub fn transition_text(t: &Value) -> String {
    match t["height"].as_f64() {
        Some(h) => format!(
            "  the zone switches from the open band to a dome at H = {h:.9} (the torques cross; apex z_a = {:.9})\n",
            t["apex_height"].as_f64().unwrap_or(f64::NAN)
        ),
        None => format!(
            "  no switch to a dome found: {}\n",
            t["none"].as_str().unwrap_or("")
        ),
    }
}

/// The laws of `--scan NAME=V1,V2,...` as (label, parameters), or the law
/// as given (labelled `mu = ...`) without it.
pub fn scan_variants(a: &ForwardArgs, params: &Params) -> Result<Vec<(String, Params)>, Error> {
    let Some(scan) = &a.scan else {
        return Ok(vec![(format!("mu = {}", a.mu), params.clone())]);
    };
    let bad = |reason: &str| Error::Malformed {
        quantity: Quantity::ParameterScan,
        text: scan.clone(),
        reason: reason.to_string(),
    };
    let (name, values) = scan
        .split_once('=')
        .ok_or_else(|| bad("expected NAME=V1,V2,..., e.g. q=0,0.2,0.4"))?;
    let name = name.trim();
    if !shearfree::expr::names_in(&a.mu).iter().any(|n| n == name) {
        return Err(bad("the law does not use this name"));
    }
    let mut variants = Vec::new();
    for v in values.split(',') {
        let v: f64 = v
            .trim()
            .parse()
            .map_err(|_| bad("a value is not a number"))?;
        let mut p = params.clone();
        p.insert(name.to_string(), v);
        variants.push((format!("{name} = {v}"), p));
    }
    Ok(variants)
}

/// One law's surface radii: (label, [[H/Rs, Rc/Rs], ...]).
pub type LawCurve = (String, Vec<[f64; 2]>);

/// The laws of the Rc(H) figure: constant mu (Unger), then the law (at
/// each value of `--scan`, or as given), each as (label, [[H/Rs, Rc/Rs]])
/// over the heights where it has a centre.
pub fn rc_of_height(a: &ForwardArgs, params: &Params) -> Result<Vec<LawCurve>, Error> {
    let ratios: Vec<f64> = (0..29).map(|i| 0.05 + 0.025 * i as f64).collect();
    let variants = scan_variants(a, params)?;
    let mut laws = vec![(
        "constant mu (Unger)".to_string(),
        Expr::constant(1.0, &["theta"]),
    )];
    for (label, p) in variants {
        let e = Expr::parse(&a.mu, &["theta"], &p).map_err(|source| Error::Formula {
            quantity: Quantity::FrictionLaw,
            source,
        })?;
        laws.push((label, e));
    }
    let opt = UngerOptions::default();
    let mut out = Vec::new();
    for (label, e) in laws {
        let law = AngleLaw::new(e, vec![])?;
        let pts = centre::surface_radii(&law, &ratios, &opt)
            .into_iter()
            .zip(&ratios)
            .filter_map(|(rc, h)| rc.ok().map(|rc| [*h, rc]))
            .collect();
        out.push((label, pts));
    }
    Ok(out)
}

/// Whether the fit stands: converged, and consistent with the positions'
/// errors where they were given.
pub fn fit_stands(f: &Fitted) -> bool {
    f.fit.converged && f.fit.p_value.is_none_or(|p| p >= CONSISTENT_P)
}
