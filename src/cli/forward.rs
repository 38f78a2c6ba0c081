//! `shearfree forward`: the sheets a friction law predicts, from the slit
//! up (`studies::forward`), with their self-consistency check.

use crate::cli::args::{parse_geometry, GridOutputArgs};
use crate::cli::forward_centre;
use crate::cli::gridout::Figure;
use crate::cli::to_json;
use crate::outln;
use clap::Args;
use serde_json::json;
use shearfree::error::Error;
use shearfree::expr::Expr;
use shearfree::expr::Params;
use shearfree::kernel::residual::{run_residual, ResidualReport};
use shearfree::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use shearfree::model::geometry::Geometry;
use shearfree::model::points::{parse_grid, parse_params, Grid};
use shearfree::quantity::Quantity;
use shearfree::render::output::{check_writable, write_atomic};
use shearfree::studies::centre::LawSelection;
use shearfree::studies::forward::{Forward, ForwardOptions};
use std::path::PathBuf;
use std::process::ExitCode;

/// The largest |div sigma - F| / (rho g) of the predicted sheets with their
/// own law that counts as balanced (the integrator's tolerance is 1e-11).
pub const SELF_CONSISTENT: f64 = 1e-6;

#[derive(Args)]
#[command(after_help = "Examples:\n  \
shearfree forward\n  \
shearfree forward --mu '0.4*(1 - q*theta^2/2)' --param q=3 --height 0.5 --svg sheets.svg\n  \
shearfree forward --geometry planar --rs 0 --grid -0.3:0.3:61,0.02:0.55:54 --csv theta.csv\n  \
shearfree forward --mu '0.4*(1 - q*theta^2/2)' --fit fenistein --free q=0\n  \
shearfree forward --mu '0.4*(1 - q*theta^2/2)' --fit rc_of_h.csv --free q=0.2 --json\n  \
shearfree forward --mu '0.4*(1 - q*sin(theta)^2/2)' --param q=0 --scan q=0,0.3 --height 0.7 \
--transition --svg domes.svg\n\n\
With nu = 1 and tau = mu(theta) P, the e2 component of eq. (18) is the field equation \
d ln mu/dx^3 + d theta/dx^1 = sin(theta)/(H - z) + 2 cos(theta)/r (planar: without 2 cos(theta)/r), \
solved by characteristics from the slit's small-angle fan eq:res at z_b (with q = -mu''(0)/mu(0)). \
Points the characteristics do not reach, or where they cross, turn horizontal or leave the law's \
range (mu <= 0), are undefined with the reason. The residual of eq. (18) of the predicted sheets \
with their own law is the self-consistency check. In the axisymmetric cell the centre of the zone \
is the curve of least torque, integral (H - z) mu(theta) r^2 ds (Unger's principle for mu(theta)): \
the open band, which reaches the free surface, or the dome, which closes on the axis below it, \
whichever has the smaller torque (--transition finds the filling where they switch). A curve \
exists only where Legendre's condition mu + mu'' > 0 holds on it (for mu0 (1 - q theta^2/2): \
q < 1); a dome leaves the axis regularly only at an angle where d(mu/sin phi)/dphi = 0. --fit fits the law's --free parameters so that the centre meets Fenistein's law or a \
table, then solves the fitted law. Lengths in any unit (the same for all); angles in radians. \
Exit status: 0 self-consistent (and the fit converged and, with errors, meets the positions), \
1 no point reached, the check failed, or the fit did not converge or does not meet the positions \
within their errors (chi-square p < 1e-3), 2 bad input.")]
pub struct ForwardArgs {
    /// Scene: axisymmetric (r, z; the split-bottom cell, slit at r = Rs) or planar (x, z).
    #[arg(long, default_value = "axisymmetric", value_parser = parse_geometry)]
    pub geometry: Geometry,
    /// The friction law mu(theta) = tau/P, a formula in theta (mu(0) > 0; its curvature q =
    /// -mu''(0)/mu(0) must exceed -1). Default: the reference's eq:28 with mu0 = 0.4, q = 1.5.
    #[arg(
        long,
        value_name = "EXPR",
        default_value = "0.4*(1 - 1.5*theta^2/2)",
        allow_hyphen_values = true
    )]
    pub mu: String,
    /// A named parameter of the law (repeatable).
    #[arg(long = "param", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub params: Vec<String>,
    /// Filling height H (free surface at z = H).
    #[arg(long, value_name = "H", default_value_t = 0.6)]
    pub height: f64,
    /// Position of the slit: Rs in the axisymmetric cell, x of the slit in the planar scene.
    /// Default: 1 (axisymmetric), 0 (planar).
    #[arg(long, value_name = "RS", allow_hyphen_values = true)]
    pub rs: Option<f64>,
    /// The height of the boundary data (the slit's fan eq:res), as a fraction of H.
    #[arg(long, value_name = "FRACTION", default_value_t = 0.02)]
    pub start: f64,
    /// Nodes A0:A1:N,Z0:Z1:M where theta, kappa1, kappa3 and the residual are reported.
    /// Default: Rs -/+ H/2 (widened inward to the centre: its surface radius, or the axis for a dome) by z_b to 0.95 H, 41 x 31.
    #[arg(long, value_name = "A0:A1:N,Z0:Z1:M", allow_hyphen_values = true)]
    pub grid: Option<String>,
    /// Sheets drawn in the figure.
    #[arg(long, value_name = "N", default_value_t = 9)]
    pub sheets: usize,
    /// Write the nodes (theta, kappa1, kappa3, the stress, the residual, status) as CSV to FILE.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Print one JSON object instead of the report.
    #[arg(long)]
    pub json: bool,
    /// Write the map of theta with the predicted sheets to FILE (SVG).
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// The same figure as PNG to FILE.
    #[arg(long, value_name = "FILE")]
    pub png: Option<PathBuf>,
    /// Write the centre's surface position against the filling height, 1 - Rc/Rs against H/Rs
    /// = 0.05..0.75 on log-log axes, beside Fenistein's law and constant mu, to FILE (SVG).
    #[arg(long, value_name = "FILE")]
    pub rc_svg: Option<PathBuf>,
    /// The same figure as PNG to FILE.
    #[arg(long, value_name = "FILE")]
    pub rc_png: Option<PathBuf>,
    /// Draw the figures for several values of one parameter of the law, NAME=V1,V2,...: one
    /// curve each in the Rc(H) figure, one panel each in the sheets figure (--svg/--png).
    #[arg(long, value_name = "NAME=V1,V2,...")]
    pub scan: Option<String>,
    /// Fit the law's --free parameters to centre positions: `fenistein` (1 - Rc/Rs = (H/Rs)^(5/2)
    /// at H/Rs = 0.10, 0.15, ..., 0.60), or a CSV table with columns H,rc[,rc_std] (surface radii,
    /// H and Rc in units of Rs) or z,rc[,rc_std] (the centre inside this cell of --height and
    /// --rs, e.g. `fit --data-model erfc --csv` output).
    #[arg(long, value_name = "fenistein|FILE")]
    pub fit: Option<String>,
    /// A free parameter of the law and its start, NAME=START (repeatable; with --fit).
    #[arg(long = "free", value_name = "NAME=START", allow_hyphen_values = true)]
    pub free: Vec<String>,
    /// The width exponent alpha the experiments report, LO:HI or one value; the fit says
    /// whether its 1/(1+q) falls in the range (within two standard errors).
    #[arg(long, value_name = "LO:HI", default_value = "0.2:0.5")]
    pub alpha: String,
    /// Measured widths instead of --alpha: a CSV table with columns z,w[,w_std] (the zone's
    /// width W(z) in this cell, e.g. `fit --data-model erfc --csv` output); alpha is the slope of
    /// ln W against ln z, with its error, and the fit says whether one q explains it and the centre.
    #[arg(long, value_name = "FILE", requires = "fit")]
    pub widths: Option<PathBuf>,
    /// Also find the filling height where the law's zone switches from the open band to the
    /// dome (the torques cross), scanning H/Rs = 0.05..2 (a few seconds).
    #[arg(long)]
    pub transition: bool,
    #[command(flatten)]
    pub grid_out: GridOutputArgs,
}

/// The scene's grid: `--grid`, or around the slit (and out to the centre's
/// innermost radius `rc`, if any).
fn nodes(a: &ForwardArgs, rs: f64, zb: f64, rc: Option<f64>) -> Result<Grid, Error> {
    match &a.grid {
        Some(g) => parse_grid(g),
        None => {
            let h = a.height;
            let lo = if a.geometry == Geometry::Axisymmetric {
                (rs - 0.5 * h)
                    .min(rc.unwrap_or(rs) - 0.1 * h)
                    .max(0.02 * rs)
            } else {
                rs - 0.5 * h
            };
            parse_grid(&format!(
                "{lo}:{}:41,{}:{}:31",
                rs + 0.5 * h,
                zb * 1.5,
                0.95 * h
            ))
        }
    }
}

pub fn forward_cmd(a: ForwardArgs) -> Result<ExitCode, Error> {
    for p in [&a.csv, &a.svg, &a.png, &a.rc_svg, &a.rc_png]
        .into_iter()
        .flatten()
    {
        check_writable(p)?;
    }
    crate::cli::gridout::check(&a.grid_out)?;
    let mut params = parse_params(&a.params, &["theta"])?;
    let rs = a.rs.unwrap_or(if a.geometry == Geometry::Axisymmetric {
        1.0
    } else {
        0.0
    });
    let fitted = crate::cli::forward_centre::fit(&a, &params, rs)?;
    if let Some(f) = &fitted {
        for p in &f.fit.parameters {
            params.insert(p.name.clone(), p.value);
        }
    }
    let mu = Expr::parse(&a.mu, &["theta"], &params).map_err(|source| Error::Formula {
        quantity: Quantity::FrictionLaw,
        source,
    })?;
    let opt = ForwardOptions {
        geometry: a.geometry,
        height: a.height,
        rs,
        start: a.start,
        ..ForwardOptions::default()
    };
    let centre = crate::cli::commands::with_spinner("the centre of least torque", || {
        forward_centre::centre(&mu, &a, rs)
    });
    let switch = forward_centre::transition(&mu, &a, rs);
    let fwd = Forward::new(mu, &opt)?;
    let rc = forward_centre::selected_reach(&centre);
    let grid = nodes(&a, rs, fwd.start_height(), rc)?;
    let rep = crate::cli::commands::with_spinner("solving the characteristics", || {
        balance_of(&a, &params, &fwd, &grid)
    })?;
    let mut summary = summarise(&fwd, &rep);
    summary["centre"] = forward_centre::centre_json(&centre);
    if let Some(t) = &switch {
        summary["centre"]["transition"] = t.clone();
    }
    if let Some(f) = &fitted {
        summary["fit"] = forward_centre::fit_json(f);
    }
    if let Some(path) = &a.csv {
        let csv = crate::cli::with_provenance(shearfree::render::csv::residual_csv(&rep, None));
        write_atomic(path, csv.as_bytes())?;
    }
    if a.grid_out.any() {
        let units = crate::cli::gridout::units(&a.grid_out);
        let ds = shearfree::render::grids::residual(&rep, None, &grid, units)?;
        crate::cli::gridout::write(&a.grid_out, ds)?;
    }
    if let Some(fig) = Figure::asked(&a.rc_svg, &a.rc_png) {
        let laws =
            crate::cli::commands::with_spinner("the centre against the filling height", || {
                forward_centre::rc_of_height(&a, &params)
            })?;
        fig.write(&shearfree::render::plot::rc_of_height_svg(&laws)?)?;
        summary["rc_of_height"] = laws
            .iter()
            .map(|(label, pts)| json!({"law": label, "h_over_rs_and_rc_over_rs": pts}))
            .collect();
    }
    let centre_lines = forward_centre::centre_text(&centre);
    if let Some(fig) = Figure::asked(&a.svg, &a.png) {
        let (panels, fig_grid) = match &a.scan {
            Some(_) => crate::cli::commands::with_spinner("the sheets of each law", || {
                scan_panels(&a, &params, &opt)
            })?,
            None => (
                vec![LawPanel {
                    label: String::new(),
                    fwd,
                    rep,
                    centre,
                }],
                grid,
            ),
        };
        fig.write(&figure(&a, &panels, &fig_grid)?)?;
    }
    if a.json {
        let mut v = summary.clone();
        v["geometry"] = json!(a.geometry.to_string());
        v["mu"] = json!(a.mu);
        v["height"] = json!(a.height);
        v["rs"] = json!(rs);
        crate::cli::stamp(&mut v);
        outln!("{}", to_json(&v)?);
    } else {
        let mut t = text(&a, rs, &summary);
        t += &centre_lines;
        if let Some(sw) = &switch {
            t += &forward_centre::transition_text(sw);
        }
        if let Some(f) = &fitted {
            t += &forward_centre::fit_text(f);
        }
        crate::cli::emit(&t);
    }
    let ok = summary["self_consistency"]["verdict"] == "PASS"
        && fitted.as_ref().is_none_or(forward_centre::fit_stands);
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// The numbers of the report: the law's q, the fan's start, the
/// breakdowns, the width exponent and the self-consistency residual.
fn summarise(fwd: &Forward, rep: &ResidualReport) -> serde_json::Value {
    let reached: Vec<f64> = rep
        .points
        .iter()
        .filter_map(|p| p.outcome.values().map(|v| v.relative.unwrap_or(v.norm)))
        .collect();
    let worst = reached.iter().cloned().fold(0.0f64, f64::max);
    let nan = reached.iter().any(|r| !r.is_finite());
    let verdict = if reached.is_empty() || nan || worst > SELF_CONSISTENT {
        "FAIL"
    } else {
        "PASS"
    };
    let mut kinds: Vec<(String, f64)> = Vec::new();
    for (z, b) in fwd.breakdowns() {
        let kind = b.summary().to_string();
        if !kinds.iter().any(|(k, _)| *k == kind) {
            kinds.push((kind, *z));
        }
    }
    let alpha = fwd.width_exponent();
    json!({
        "q": fwd.q(),
        "start_height": fwd.start_height(),
        "nodes": rep.points.len(),
        "nodes_reached": reached.len(),
        "self_consistency": {
            "max_residual": if reached.is_empty() { None } else { Some(worst) },
            "limit": SELF_CONSISTENT,
            "verdict": verdict,
        },
        "width_exponent": alpha.map(|(a, _)| a),
        "width_exponent_fit": alpha.map(|(_, r)| json!({"eq_wide": 1.0 / (1.0 + fwd.q()), "fit_range": r})),
        "breakdowns": kinds.iter().map(|(k, z)| json!({"what": k, "lowest_z": z})).collect::<Vec<_>>(),
    })
}

fn text(a: &ForwardArgs, rs: f64, s: &serde_json::Value) -> String {
    let mut t = format!(
        "shearfree forward: {} scene, mu = {}, H = {}, slit at {} = {rs}\n",
        a.geometry,
        a.mu,
        a.height,
        a.geometry.horizontal()
    );
    t += &format!(
        "  the slit's fan eq:res at z_b = {:.6} with q = -mu''(0)/mu(0) = {:.6}\n",
        s["start_height"].as_f64().unwrap_or(f64::NAN),
        s["q"].as_f64().unwrap_or(f64::NAN)
    );
    if let (Some(alpha), Some(w)) = (
        s["width_exponent"].as_f64(),
        s["width_exponent_fit"].as_object(),
    ) {
        t += &format!(
            "  width exponent near the bottom alpha = {alpha:.5} (eq:wide: 1/(1+q) = {:.5}; fitted over z in {:.3e} to {:.3e})\n",
            w["eq_wide"].as_f64().unwrap_or(f64::NAN),
            w["fit_range"][0].as_f64().unwrap_or(f64::NAN),
            w["fit_range"][1].as_f64().unwrap_or(f64::NAN)
        );
    }
    for b in s["breakdowns"].as_array().into_iter().flatten() {
        t += &format!(
            "  breaks down: {} (lowest at z = {:.4})\n",
            b["what"].as_str().unwrap_or(""),
            b["lowest_z"].as_f64().unwrap_or(f64::NAN)
        );
    }
    let sc = &s["self_consistency"];
    t += &format!(
        "  {} of {} nodes reached by the characteristics\n",
        s["nodes_reached"], s["nodes"]
    );
    t += &match sc["max_residual"].as_f64() {
        Some(m) => format!(
            "{}: the predicted sheets balance with their own law: max |div sigma - F| = {m:.2e} rho g (limit {:.0e})\n",
            sc["verdict"].as_str().unwrap_or(""),
            SELF_CONSISTENT
        ),
        None => "FAIL: no node is reached by the characteristics: nothing was compared\n".to_string(),
    };
    t
}

/// The characteristics' stress and its residual at the grid's nodes, for
/// the law of `a` with `params` (nu = 1, hydrostatic pressure).
fn balance_of(
    a: &ForwardArgs,
    params: &Params,
    fwd: &Forward,
    grid: &Grid,
) -> Result<ResidualReport, Error> {
    let law = Constitutive::from_formulas(
        a.geometry,
        LawFormulas {
            mu: &a.mu,
            nu: "1",
            pressure: "hydrostatic",
        },
        a.height,
        BodyForce {
            rho_g: 1.0,
            incline: 0.0,
        },
        params,
    )?;
    Ok(run_residual(a.geometry, fwd, &law, &grid.points()))
}

/// One law's panel of the sheets figure.
struct LawPanel {
    /// The scan's value (`q = 0.3`), empty without `--scan`.
    label: String,
    fwd: Forward,
    rep: ResidualReport,
    centre: Result<Option<LawSelection>, String>,
}

/// With `--scan`: each value's sheets, residual and centre, on a grid that
/// reaches in to the innermost of their centres (or on `--grid`).
fn scan_panels(
    a: &ForwardArgs,
    params: &Params,
    opt: &ForwardOptions,
) -> Result<(Vec<LawPanel>, Grid), Error> {
    let mut laws = Vec::new();
    for (label, p) in forward_centre::scan_variants(a, params)? {
        let mu = Expr::parse(&a.mu, &["theta"], &p).map_err(|source| Error::Formula {
            quantity: Quantity::FrictionLaw,
            source,
        })?;
        let centre = forward_centre::centre(&mu, a, opt.rs);
        laws.push((label, p, mu, centre));
    }
    let reach = laws
        .iter()
        .filter_map(|l| forward_centre::selected_reach(&l.3))
        .reduce(f64::min);
    let mut panels = Vec::new();
    let mut grid = None;
    for (label, p, mu, centre) in laws {
        let fwd = Forward::new(mu, opt)?;
        let g = match &grid {
            Some(g) => g,
            None => grid.insert(nodes(a, opt.rs, fwd.start_height(), reach)?),
        };
        let rep = balance_of(a, &p, &fwd, g)?;
        panels.push(LawPanel {
            label,
            fwd,
            rep,
            centre,
        });
    }
    let grid = grid.ok_or_else(|| Error::Invalid("--scan: no values".into()))?;
    Ok((panels, grid))
}

/// The map of theta over the nodes with the predicted sheets, one panel
/// per law.
fn figure(a: &ForwardArgs, laws: &[LawPanel], grid: &Grid) -> Result<String, Error> {
    use shearfree::render::plot::{axis_label, map::map_figure_svg, MapPanel, Scale, Sheet};
    let unit = a.grid_out.length_unit.as_deref();
    // Fenistein's surface positions, the point (Rc(H), H) for each filling
    // height H up to this one: the curve r = Rs (1 - (z/Rs)^(5/2)).
    let fenistein: Option<Vec<[f64; 2]>> = (a.geometry == Geometry::Axisymmetric).then(|| {
        let rs = a.rs.unwrap_or(1.0);
        (0..=100)
            .map(|i| {
                let z = a.height * i as f64 / 100.0;
                [shearfree::studies::unger::fenistein_rc(z, rs), z]
            })
            .collect()
    });
    type Drawn = (
        Vec<shearfree::render::plot::Cell>,
        Vec<Sheet>,
        Option<(Vec<[f64; 2]>, &'static str)>,
    );
    let drawn: Vec<Drawn> = laws
        .iter()
        .map(|l| {
            let cells = l
                .rep
                .points
                .iter()
                .map(|p| {
                    let v = p.outcome.values().map(|v| v.theta);
                    (p.coords, v, v.is_none())
                })
                .collect();
            let sheets = Sheet::unlabelled(&l.fwd.sheets(a.sheets));
            let centre = forward_centre::selected_curve(&l.centre)
                .map(|c| (c, forward_centre::selected_label(&l.centre)));
            (cells, sheets, centre)
        })
        .collect();
    let panels: Vec<MapPanel> = laws
        .iter()
        .zip(&drawn)
        .map(|(l, (cells, sheets, centre))| MapPanel {
            axes: a.geometry.coordinate_names().map(|n| axis_label(n, unit)),
            grid,
            cells,
            sheets,
            sheets_are: "predicted sheets (integral curves of e1)",
            crossed_are: "not reached (see the breakdowns)",
            title: if l.label.is_empty() {
                format!(
                    "sheets of mu = {} (q = {:.3}), H = {}",
                    a.mu,
                    l.fwd.q() + 0.0,
                    a.height
                )
            } else {
                format!(
                    "mu = {}, {}: -mu''(0)/mu(0) = {:.3}, H = {}",
                    a.mu,
                    l.label,
                    l.fwd.q() + 0.0,
                    a.height
                )
            },
            caption: "theta [rad]".to_string(),
            scale: Scale::Signed,
            highlight: centre.as_ref().map(|(c, what)| (c.as_slice(), *what)),
            reference: fenistein.as_deref().map(|c| {
                (
                    c,
                    "Fenistein's surface positions Rc(H), 1 - Rc/Rs = (H/Rs)^(5/2)",
                )
            }),
        })
        .collect();
    map_figure_svg(None, &panels, 900)
}
