//! One function per subcommand: read the arguments, call the library, print.

use crate::cli::args::*;
use crate::cli::gridout::Figure;
use crate::cli::input::parse_list;
use crate::cli::{status, to_json};
use crate::outln;
use serde_json::json;
use shearfree::error::Error;
use shearfree::kernel::check::run_check;
use shearfree::kernel::residual::run_residual;
use shearfree::kernel::uncertainty::{frame_std, residual_std, ErrorBars, PointBars};
use shearfree::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use shearfree::model::foliation::FoliationSpec;
use shearfree::model::stress::FormulaStress;
use shearfree::render::output::write_atomic;
use shearfree::render::report;
use shearfree::studies::demo::{run_demo, DemoScene};
use shearfree::studies::family_scan::{family_scan, ScanOptions};
use shearfree::studies::tension::tension_test;
use shearfree::studies::unger::{self, UngerOptions};
use std::process::ExitCode;

pub fn demo(json: bool) -> Result<ExitCode, Error> {
    let d = run_demo(&DemoScene::default())?;
    if json {
        outln!("{}", to_json(&d)?);
    } else {
        crate::cli::emit(&report::demo_text(&d));
    }
    Ok(status(d.check.agree))
}

pub fn check(a: CheckArgs) -> Result<ExitCode, Error> {
    let g = a.scene.geometry;
    let mut sc = crate::cli::input::scene_core(&a.scene, &[], a.summary)?;
    let sources: Vec<&str> = [
        Some(sc.source.as_str()),
        a.pp.as_deref(),
        a.p.as_deref(),
        a.tau.as_deref(),
    ]
    .into_iter()
    .flatten()
    .collect();
    let unused = crate::cli::input::unused_params(&sc.params, &sources, &[]);
    sc.notes.extend(unused);
    let stress = FormulaStress::from_formulas(
        g,
        a.pp.as_deref(),
        a.p.as_deref(),
        a.tau.as_deref(),
        &sc.params,
    )?;
    if a.summary {
        let Some(grid) = sc.grid else {
            return Err(Error::Invalid(
                "--summary streams a --grid; give one".into(),
            ));
        };
        let bar = progress_bar(grid.a.n * grid.b.n, a.quiet);
        let t0 = std::time::Instant::now();
        let s = shearfree::kernel::check::summarise_grid(
            g,
            &sc.foliation,
            &stress,
            &grid,
            a.tol,
            &mut |d, _| bar.set_position(d as u64),
        )?;
        bar.finish_and_clear();
        if a.json {
            let mut v = json!({"summary": s, "geometry": g.to_string(), "seconds": t0.elapsed().as_secs_f64()});
            crate::cli::stamp(&mut v);
            outln!("{}", to_json(&v)?);
        } else {
            outln!(
                "shearfree check --summary: {g} scene, {} = {}, {} points streamed in {:.2} s",
                sc.kind,
                sc.source,
                s.points,
                t0.elapsed().as_secs_f64()
            );
            outln!(
                "  undefined {}, ill-conditioned {}, disagreeing {}; largest disagreement {:.3e} relative ({:.3e} absolute), up to {:.1} digits lost",
                s.undefined, s.ill_conditioned, s.disagreeing, s.max_rel_disagreement, s.max_abs_disagreement, s.max_digits_lost
            );
            outln!("{}", report::summary_verdict(&s));
        }
        sc.notes.iter().for_each(|n| crate::cli::note(n));
        return Ok(status(s.agree));
    }
    if let Some(path) = &a.csv {
        shearfree::render::output::check_writable(path)?;
    }
    crate::cli::gridout::check(&a.grid_out)?;
    let grid = crate::cli::gridout::grid_for(&a.grid_out, sc.grid.as_ref(), sc.points.len())?;
    let report = run_check(g, &sc.foliation, &stress, &sc.points, a.tol)?;
    if let Some(grid) = grid {
        let units = crate::cli::gridout::units(&a.grid_out);
        let mut ds = shearfree::render::grids::check(&report, &grid, units)?;
        ds.attributes
            .push(("foliation".into(), format!("{} = {}", sc.kind, sc.source)));
        crate::cli::gridout::write(&a.grid_out, ds)?;
    }
    if let Some(path) = &a.csv {
        let csv = crate::cli::with_provenance(shearfree::render::csv::check_csv(&report));
        write_atomic(path, csv.as_bytes())?;
    }
    let bars = error_bars(&sc, g, None);
    if a.json {
        // Streamed a point at a time: a tree of the whole report takes
        // several times its text.
        let mut top = serde_json::Map::new();
        let tree = |v: serde_json::Result<serde_json::Value>| {
            v.map_err(|e| Error::Invalid(format!("JSON output: {e}")))
        };
        top.insert(
            "geometry".into(),
            tree(serde_json::to_value(report.geometry))?,
        );
        top.insert(
            "summary".into(),
            tree(serde_json::to_value(&report.summary))?,
        );
        top.insert("orientation".into(), orientation_json(&sc));
        top.insert("produced_by".into(), crate::cli::provenance());
        let point = |i: usize| {
            let mut v = serde_json::to_value(&report.points[i])?;
            let bar = shearfree::kernel::uncertainty::bars_at(bars.as_deref(), i);
            if let (Some(b), Some(o)) = (bar, v.as_object_mut()) {
                o.insert(
                    "uncertainty".into(),
                    shearfree::render::json::uncertainty_json(&b),
                );
            }
            Ok(v)
        };
        crate::cli::emit_with(|w| {
            let n = report.points.len();
            shearfree::render::json::write_points_json(&mut *w, &top, n, point)?;
            w.write_all(b"\n")
        });
    } else {
        let header = format!(
            "shearfree check: {g} scene, {} = {}, {} point(s)",
            sc.kind,
            sc.source,
            sc.points.len()
        );
        crate::cli::emit(&report::check_text(&report, &header));
        if let Some(b) = &bars {
            crate::cli::emit(&report::error_bar_text(g, &sc.points, b, bars_through(&sc)));
        }
    }
    sc.notes.iter().for_each(|n| crate::cli::note(n));
    Ok(status(report.summary.agree))
}

pub fn residual(mut a: ResidualArgs) -> Result<ExitCode, Error> {
    let height_note = crate::cli::input::resolve_height(&mut a.constitutive, &a.scene)?;
    let g = a.scene.geometry;
    let implied = [
        ("H", a.constitutive.height(), "--height"),
        ("rho_g", a.constitutive.rho_g, "--rho-g"),
    ];
    let mut sc = crate::cli::input::scene_core(&a.scene, &implied, a.summary)?;
    let sources = [
        sc.source.as_str(),
        &a.constitutive.mu,
        &a.constitutive.nu,
        &a.constitutive.pressure,
    ];
    let unused = crate::cli::input::unused_params(&sc.params, &sources, &implied);
    sc.notes.extend(unused);
    sc.notes.extend(height_note);
    let law = Constitutive::from_formulas(
        g,
        LawFormulas {
            mu: &a.constitutive.mu,
            nu: &a.constitutive.nu,
            pressure: &a.constitutive.pressure,
        },
        a.constitutive.height(),
        BodyForce {
            rho_g: a.constitutive.rho_g,
            incline: a.constitutive.incline,
        },
        &sc.params,
    )?;
    if a.summary {
        return residual_summary(&a, &sc, &law);
    }
    for path in [&a.csv, &a.svg, &a.png].into_iter().flatten() {
        shearfree::render::output::check_writable(path)?;
    }
    crate::cli::gridout::check(&a.grid_out)?;
    let figure = Figure::asked(&a.svg, &a.png);
    if figure.is_some() && sc.grid.is_none() {
        return Err(Error::Invalid("--svg draws a map and needs --grid".into()));
    }
    let out_grid = crate::cli::gridout::grid_for(&a.grid_out, sc.grid.as_ref(), sc.points.len())?;
    if figure.is_some() && sc.grid.is_some_and(|g| g.a.n * g.b.n != sc.points.len()) {
        return Err(Error::Invalid(
            "--svg maps the --grid alone; leave out --at and --points for it".into(),
        ));
    }
    if figure.is_some() && sc.grid.is_some_and(|g| g.a.log || g.b.log) {
        return Err(Error::Invalid(
            "--svg draws a map of evenly spaced cells; use a linear --grid for it".into(),
        ));
    }
    let header = format!(
        "shearfree residual: {g} scene, {} = {}, mu = {}, nu = {}, pressure {}, H = {}, rho g = {}",
        sc.kind,
        sc.source,
        a.constitutive.mu,
        a.constitutive.nu,
        a.constitutive.pressure,
        a.constitutive.height(),
        a.constitutive.rho_g
    );
    if let (Some(path), false, None, false) = (&a.csv, a.json, &figure, a.grid_out.any()) {
        return residual_csv_streamed(&a, &sc, &law, path, &header);
    }
    let rep = run_residual(g, &sc.foliation, &law, &sc.points);
    let bars = error_bars(&sc, g, Some(&law));
    let goodness = match &sc.foliation.inner {
        FoliationSpec::Data(d) => shearfree::kernel::goodness::residual_goodness(
            d,
            sc.foliation.flip,
            &law,
            law.body,
            &rep,
        ),
        _ => None,
    };
    if let Some(path) = &a.csv {
        let comment = crate::cli::provenance_comment();
        shearfree::render::output::write_atomic_with(path, |w| {
            shearfree::render::csv::write_residual_csv(w, &rep, bars.as_deref(), &comment)
        })?;
    }
    if let Some(grid) = &out_grid {
        let units = crate::cli::gridout::units(&a.grid_out);
        let mut ds = shearfree::render::grids::residual(&rep, bars.as_deref(), grid, units)?;
        ds.attributes.extend(residual_attributes(&a, &sc));
        crate::cli::gridout::write(&a.grid_out, ds)?;
    }
    if let (Some(fig), Some(grid)) = (&figure, &sc.grid) {
        let sheets = shearfree::studies::trace::sheets_across(g, &sc.foliation, grid, 9);
        let what = match a.map.as_str() {
            "r1" => "R1",
            "r2" => "R2",
            "r3" => "R3",
            _ => "|R|",
        };
        let title = format!(
            "residual {what} = div sigma - F: {} = {}; mu = {}, nu = {}, H = {}",
            sc.kind,
            sc.source,
            a.constitutive.mu,
            a.constitutive.nu,
            a.constitutive.height()
        );
        let component = match a.map.as_str() {
            "r1" => Some(0),
            "r2" => Some(1),
            "r3" => Some(2),
            _ => None,
        };
        let svg = shearfree::render::plot::residual_map_svg(
            &rep,
            grid,
            &shearfree::render::plot::Sheet::unlabelled(&sheets),
            &title,
            component,
            a.grid_out.length_unit.as_deref(),
        )?;
        fig.write(&svg)?;
    }
    if a.json {
        // Streamed: a tree of the points would take several times the text.
        let mut extra = serde_json::Map::new();
        extra.insert("orientation".into(), orientation_json(&sc));
        extra.insert("produced_by".into(), crate::cli::provenance());
        if let Some(gf) = &goodness {
            let mut v = serde_json::to_value(gf).map_err(|e| Error::Invalid(e.to_string()))?;
            v["verdict"] = json!(gf.verdict());
            extra.insert("goodness_of_fit".into(), v);
        }
        crate::cli::emit_with(|w| {
            shearfree::render::json::write_residual_json(&mut *w, &rep, bars.as_deref(), &extra)?;
            w.write_all(b"\n")
        });
    } else {
        let files = [&a.csv, &a.grid_out.netcdf, &a.grid_out.vtk];
        match files.into_iter().flatten().next() {
            // The per-point values are in a file: the terminal gets the summary.
            Some(path) => crate::cli::emit(&csv_summary_text(&header, g, path, &rep.summary)),
            None => {
                crate::cli::emit(&report::residual_text(&rep, &header));
                if let Some(b) = &bars {
                    crate::cli::emit(&report::error_bar_text(g, &sc.points, b, bars_through(&sc)));
                }
            }
        }
        if let Some(gf) = &goodness {
            crate::cli::emit(&format!("goodness of fit: {}\n", gf.verdict()));
        }
    }
    let signs = shearfree::kernel::residual::stress_signs(&rep);
    residual_notes(&a, &sc, &rep.summary, &signs);
    Ok(status(rep.summary.undefined == 0))
}

/// The scene and the law as global attributes of a gridded residual file.
fn residual_attributes(a: &ResidualArgs, sc: &crate::cli::input::Scene) -> Vec<(String, String)> {
    let c = &a.constitutive;
    [
        ("foliation", format!("{} = {}", sc.kind, sc.source)),
        ("mu", c.mu.clone()),
        ("nu", c.nu.clone()),
        ("pressure", c.pressure.clone()),
        ("height", c.height().to_string()),
        ("rho_g", c.rho_g.to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// The terminal's part of a residual run whose per-point values went to `path`.
fn csv_summary_text(
    header: &str,
    g: shearfree::prelude::Geometry,
    path: &std::path::Path,
    s: &shearfree::kernel::residual::ResidualSummary,
) -> String {
    format!(
        "{header}\nper-point values of {} point(s) in {}\n{}",
        s.points,
        path.display(),
        report::residual_summary_text(g, s)
    )
}

/// `residual --csv` without --json or --svg: the points streamed window by
/// window into the file (never all held), the summary on the terminal.
fn residual_csv_streamed(
    a: &ResidualArgs,
    sc: &crate::cli::input::Scene,
    law: &Constitutive,
    path: &std::path::Path,
    header: &str,
) -> Result<ExitCode, Error> {
    let g = a.scene.geometry;
    let bars = error_bars(sc, g, Some(law));
    let comment = crate::cli::provenance_comment();
    let mut streamed = None;
    shearfree::render::output::write_atomic_with(path, |w| {
        let mut csv = shearfree::render::csv::ResidualCsv::new(g, bars.is_some());
        csv.write_header(w, &comment)?;
        let s = shearfree::kernel::residual::stream_residual(
            g,
            &sc.foliation,
            law,
            law.body,
            &sc.points,
            &mut |first, points, values| {
                csv.write_rows(w, first, points.len(), bars.as_deref(), |k| {
                    (points[k], values[k].as_ref())
                })
            },
        )?;
        csv.finish(w)?;
        streamed = Some(s);
        Ok(())
    })?;
    let s = streamed.ok_or_else(|| Error::Invalid("the residual CSV was not written".into()))?;
    crate::cli::emit(&csv_summary_text(header, g, path, &s.summary));
    residual_notes(a, sc, &s.summary, &s.signs);
    Ok(status(s.summary.undefined == 0))
}

/// The notes after a residual run: the scene's, the law's, and where the
/// stress has a sign no cohesionless material supports.
fn residual_notes(
    a: &ResidualArgs,
    sc: &crate::cli::input::Scene,
    summary: &shearfree::kernel::residual::ResidualSummary,
    signs: &shearfree::kernel::residual::StressSigns,
) {
    sc.notes.iter().for_each(|n| crate::cli::note(n));
    if let Some(n) = &sc.law_note {
        crate::cli::note(n);
    }
    let defined = summary.points - summary.undefined;
    if signs.negative_pressure > 0 {
        crate::cli::note(&format!(
            "note: P < 0 at {} of {defined} points (above the free surface z = H = {}, or a pressure that goes negative): a cohesionless material carries no tension there",
            signs.negative_pressure, a.constitutive.height()
        ));
    }
    if signs.negative_friction > 0 {
        crate::cli::note(&format!(
            "note: mu = tau/P < 0 at {} of {defined} points: the law gives a friction against the shear there",
            signs.negative_friction
        ));
    }
    if signs.negative_pp > 0 {
        crate::cli::note(&format!(
            "note: P' < 0 at {} of {defined} points: a tension along e1",
            signs.negative_pp
        ));
    }
}

/// A progress bar on stderr for `total` points: drawn only on a terminal, for
/// at least 1e5 points, and not with --quiet.
fn progress_bar(total: usize, quiet: bool) -> indicatif::ProgressBar {
    task_bar(total, "points", !quiet && total >= 100_000)
}

/// A spinner with `message` on stderr while `work` runs, drawn only on a
/// terminal (one long step, such as a scattered fit, has no count to show).
pub(crate) fn with_spinner<T>(message: &str, work: impl FnOnce() -> T) -> T {
    use std::io::IsTerminal;
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new_spinner().with_message(message.to_string());
        b.enable_steady_tick(std::time::Duration::from_millis(120));
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let out = work();
    bar.finish_and_clear();
    out
}

/// A progress bar on stderr for `total` items of `unit`, drawn when `show`
/// and stderr is a terminal.
pub(crate) fn task_bar(total: usize, unit: &str, show: bool) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    let bar = indicatif::ProgressBar::new(total as u64);
    if show && std::io::stderr().is_terminal() {
        bar.set_style(
            indicatif::ProgressStyle::with_template(&format!(
                "{{bar:40}} {{pos}}/{{len}} {unit}, {{eta}} left"
            ))
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar
}

/// `residual --summary`: the grid streamed in constant memory, a progress bar
/// on a terminal, the summary alone.
fn residual_summary(
    a: &ResidualArgs,
    sc: &crate::cli::input::Scene,
    law: &Constitutive,
) -> Result<ExitCode, Error> {
    let Some(grid) = sc.grid else {
        return Err(Error::Invalid(
            "--summary streams a --grid; give one".into(),
        ));
    };
    let total = grid.a.n * grid.b.n;
    let bar = progress_bar(total, a.quiet);
    let g = a.scene.geometry;
    let t0 = std::time::Instant::now();
    let s = shearfree::kernel::residual::summarise_grid(
        g,
        &sc.foliation,
        law,
        law.body,
        &grid,
        &mut |done, _| bar.set_position(done as u64),
    );
    bar.finish_and_clear();
    let seconds = t0.elapsed().as_secs_f64();
    if a.json {
        let v = json!({
            "summary": s,
            "geometry": g.to_string(),
            "grid": {"points": total, "h": [grid.a.start, grid.a.end, grid.a.n], "z": [grid.b.start, grid.b.end, grid.b.n],
                     "h_log": grid.a.log, "z_log": grid.b.log},
            "seconds": seconds,
            "produced_by": crate::cli::provenance(),
        });
        outln!("{}", to_json(&v)?);
    } else {
        let [hn, zn] = g.coordinate_names();
        outln!(
            "shearfree residual --summary: {g} scene, {} = {}, mu = {}, nu = {}, pressure {}, H = {}, rho g = {}",
            sc.kind, sc.source, a.constitutive.mu, a.constitutive.nu, a.constitutive.pressure, a.constitutive.height(), a.constitutive.rho_g
        );
        outln!(
            "{total} points ({} undefined) in {seconds:.2} s, streamed",
            s.undefined
        );
        outln!(
            "  max |R|        {:.3e}{}",
            s.max,
            s.max_relative
                .map(|x| format!("  ({x:.3e} rho g)"))
                .unwrap_or_default()
        );
        outln!("  RMS |R|        {:.3e}", s.rms);
        outln!(
            "  max |R1|, |R2|, |R3|  {:.3e}, {:.3e}, {:.3e}",
            s.max_component[0],
            s.max_component[1],
            s.max_component[2]
        );
        if let Some(w) = s.worst_point {
            outln!("  largest at     {hn} = {}, {zn} = {}", w[0], w[1]);
        }
    }
    sc.notes.iter().for_each(|n| crate::cli::note(n));
    Ok(status(s.undefined == 0))
}

/// What the error bars were propagated through, for their heading.
fn bars_through(sc: &crate::cli::input::Scene) -> &'static str {
    if sc.erfc.is_some() {
        "the erfc model's tables of Rc(z) and W(z)"
    } else {
        "the P-spline"
    }
}

/// One standard deviation of the frame (and the residual, given a law) at
/// every point, when the foliation comes from data.
fn error_bars(
    sc: &crate::cli::input::Scene,
    g: shearfree::model::geometry::Geometry,
    law: Option<&Constitutive>,
) -> Option<Vec<ErrorBars>> {
    if let Some(m) = &sc.erfc {
        // The erfc model: propagated from its tables of Rc(z) and W(z).
        return Some(
            sc.points
                .iter()
                .map(|p| {
                    let frame = m.frame_std(p[0], p[1]).ok()?;
                    let residual = law.and_then(|l| {
                        m.residual_std(sc.foliation.flip, l, l.body, g, p[0], p[1])
                            .ok()
                    });
                    Some(PointBars { frame, residual })
                })
                .collect(),
        );
    }
    let FoliationSpec::Data(d) = &sc.foliation.inner else {
        return None;
    };
    let g = d.field.geometry;
    Some(
        sc.points
            .iter()
            .map(|p| {
                let frame = frame_std(d, p[0], p[1]).ok()?;
                let residual = law.and_then(|l| {
                    residual_std(d, sc.foliation.flip, l, l.body, g, p[0], p[1]).ok()
                });
                Some(PointBars { frame, residual })
            })
            .collect(),
    )
}

/// `"orientation"` of a report: whether e3 was flipped, and on how many points.
fn orientation_json(sc: &crate::cli::input::Scene) -> serde_json::Value {
    json!({
        "flipped": sc.orientation.flip,
        "e3": if sc.orientation.flip { "-grad omega (theta + pi)" } else { "as given" },
        "defined_points": sc.orientation.defined,
        "cos_theta_negative": sc.orientation.backwards_after,
    })
}

pub fn unger_cmd(a: UngerArgs) -> Result<ExitCode, Error> {
    let opt = UngerOptions {
        tol: a.tol,
        ..UngerOptions::default()
    };
    if let Some(sweep) = &a.sweep {
        let parts: Vec<&str> = sweep.split(':').collect();
        let bad = || {
            Error::Invalid(format!(
                "--sweep `{sweep}`: expected H0:H1:N, e.g. 0.05:0.7:14"
            ))
        };
        if parts.len() != 3 {
            return Err(bad());
        }
        let h0: f64 = parts[0].trim().parse().map_err(|_| bad())?;
        let h1: f64 = parts[1].trim().parse().map_err(|_| bad())?;
        let n: usize = parts[2].trim().parse().map_err(|_| bad())?;
        if !((1..=10_000).contains(&n) && h0.is_finite() && h1.is_finite()) {
            return Err(bad());
        }
        let heights: Vec<f64> = (0..n)
            .map(|i| {
                if n == 1 {
                    h0
                } else {
                    h0 + (h1 - h0) * i as f64 / (n - 1) as f64
                }
            })
            .collect();
        if a.branch != "open" {
            return unger_sweep_branches(&a, &heights, &opt);
        }
        if a.csv.is_some() || a.svg.is_some() || a.png.is_some() {
            return Err(Error::Invalid(
                "--csv, --svg and --png of a sweep draw every branch; leave out --branch open"
                    .into(),
            ));
        }
        let results: Vec<_> = heights
            .iter()
            .map(|&h| (h, unger::solve(h, a.rs, &opt)))
            .collect();
        let mut results = results;
        if let Some(i) = results
            .iter()
            .position(|(_, r)| matches!(r, Err(unger::UngerError::Input(_))))
            && let (_, Err(unger::UngerError::Input(e))) = results.swap_remove(i)
        {
            return Err(e);
        }
        let all_ok = results.iter().all(|(_, r)| r.is_ok());
        if a.json {
            let arr: Vec<serde_json::Value> = results
                .iter()
                .map(|(h, r)| match r {
                    Ok(s) => json!({"height": s.height, "rs": s.rs, "rc": s.rc,
                        "slope_at_bottom": s.slope_at_bottom, "torque": s.torque,
                        "fenistein_rc": s.fenistein_rc}),
                    Err(e) => json!({"height": h, "rs": a.rs, "error": e.to_string()}),
                })
                .collect();
            outln!("{}", to_json(&arr)?);
        } else {
            outln!(
                "Unger's centre curve against Fenistein's law 1 - R_c/Rs = (H/Rs)^(5/2), Rs = {}",
                a.rs
            );
            outln!(
                "{:>8} {:>12} {:>14} {:>12} {:>12}",
                "H/Rs",
                "R_c/Rs",
                "Fenistein",
                "1-R_c/Rs",
                "(H/Rs)^2.5"
            );
            for (h, r) in &results {
                match r {
                    Ok(s) => outln!(
                        "{:>8.4} {:>12.6} {:>14.6} {:>12.4e} {:>12.4e}",
                        h / a.rs,
                        s.rc / a.rs,
                        s.fenistein_rc / s.rs,
                        1.0 - s.rc / s.rs,
                        1.0 - s.fenistein_rc / s.rs
                    ),
                    Err(_) => outln!("{:>8.4}   no band reaches the free surface", h / a.rs),
                }
            }
        }
        return Ok(status(all_ok));
    }
    if a.transition {
        let t = shearfree::studies::dome::transition(a.rs, &opt).map_err(unger_input)?;
        if a.json {
            outln!("{}", to_json(&t)?);
        } else {
            crate::cli::emit(&report::transition_text(&t));
        }
        return Ok(ExitCode::SUCCESS);
    }
    let h = a.height.unwrap_or(f64::NAN);
    let result = match a.branch.as_str() {
        "open" => unger::solve(h, a.rs, &opt).map(|s| (json!(s), report::unger_text(&s))),
        "dome" => shearfree::studies::dome::solve(h, a.rs, &opt)
            .map(|d| (json!(d), report::dome_text(&d))),
        _ => shearfree::studies::dome::select_in(h, unger_cell(&a), &opt).map(|s| {
            (
                shearfree::render::json::selection_json(&s),
                report::selection_text(&s),
            )
        }),
    };
    match result {
        Ok((mut v, text)) => {
            if a.json {
                crate::cli::stamp(&mut v);
                outln!("{}", to_json(&v)?);
            } else {
                crate::cli::emit(&text);
            }
            Ok(ExitCode::SUCCESS)
        }
        Err(unger::UngerError::Input(e)) => Err(e),
        Err(e) => {
            if a.json {
                outln!(
                    "{}",
                    to_json(&json!({"height": h, "rs": a.rs, "error": e.to_string()}))?
                );
            } else {
                outln!("{e}");
            }
            Ok(ExitCode::from(1))
        }
    }
}

/// `unger --sweep` with both branches: the selected one per height, both torques.
fn unger_sweep_branches(
    a: &UngerArgs,
    heights: &[f64],
    opt: &UngerOptions,
) -> Result<ExitCode, Error> {
    use shearfree::studies::dome::{select_in, Branch};
    let mut rows = Vec::new();
    let bar = task_bar(heights.len(), "heights", heights.len() > 1);
    for &h in heights {
        match select_in(h, unger_cell(a), opt) {
            Ok(s) => rows.push((h, Some(s))),
            Err(unger::UngerError::Input(e)) => return Err(e),
            Err(_) => rows.push((h, None)),
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let all_ok = rows.iter().all(|(_, s)| s.is_some());
    if let Some(path) = &a.csv {
        let csv = crate::cli::with_provenance(shearfree::render::csv::unger_sweep_csv(&rows));
        write_atomic(path, csv.as_bytes())?;
    }
    if let Some(fig) = Figure::asked(&a.svg, &a.png) {
        let t = shearfree::studies::dome::transition(a.rs, opt).ok();
        let pts: Vec<shearfree::render::plot::SweepRow> = rows
            .iter()
            .filter_map(|(h, s)| s.as_ref().map(|s| (h, s)))
            .map(|(h, s)| {
                (
                    h / a.rs,
                    s.open.as_ref().map(|o| o.rc / a.rs),
                    s.dome.as_ref().map(|d| d.apex_height / a.rs),
                    s.branch == Branch::Dome,
                )
            })
            .collect();
        let svg = shearfree::render::plot::unger_branches_svg(
            &pts,
            t.map(|t| t.transition_height / a.rs),
            t.map(|t| t.open_limit / a.rs),
        )?;
        fig.write(&svg)?;
    }
    if a.json {
        let arr: Vec<serde_json::Value> = rows
            .iter()
            .map(|(h, s)| match s {
                Some(s) => {
                    let mut v = shearfree::render::json::selection_json(s);
                    v.as_object_mut().map(|o| o.remove("curve"));
                    v["open_torque"] = json!(s.open.as_ref().map(|o| o.torque));
                    v["dome_torque"] = json!(s.dome.as_ref().map(|d| d.torque));
                    v["wall_torque_total"] = json!(s.wall.as_ref().map(|w| w.torque));
                    v
                }
                None => {
                    json!({"height": h, "rs": a.rs, "error": "neither an open band nor a dome"})
                }
            })
            .collect();
        outln!("{}", to_json(&arr)?);
    } else {
        outln!(
            "Unger's open band and dome (least torque selected), against Fenistein's law 1 - R_c/Rs = (H/Rs)^(5/2), Rs = {}",
            a.rs
        );
        outln!(
            "{:>8} {:>10} {:>12} {:>12} {:>12} {:>12} {:>14} {:>14} {:>14}",
            "H/Rs",
            "branch",
            "R_c/Rs",
            "Fenistein",
            "z_a/Rs",
            "z_w/Rs",
            "open torque",
            "dome torque",
            "wall torque"
        );
        let f = |v: Option<f64>, w: usize| {
            v.map(|x| format!("{x:>w$.6}"))
                .unwrap_or_else(|| format!("{:>w$}", "-"))
        };
        let e = |v: Option<f64>| {
            v.map(|x| format!("{x:>14.6e}"))
                .unwrap_or_else(|| format!("{:>14}", "-"))
        };
        for (h, s) in &rows {
            match s {
                Some(s) => outln!(
                    "{:>8.4} {:>10} {} {} {} {} {} {} {}",
                    h / a.rs,
                    match s.branch {
                        Branch::Open => "open",
                        Branch::Dome => "dome",
                        Branch::InnerWall => "inner wall",
                    },
                    f(s.open.as_ref().map(|o| o.rc / a.rs), 12),
                    f(Some(unger::fenistein_rc(*h, a.rs) / a.rs), 12),
                    f(s.dome.as_ref().map(|d| d.apex_height / a.rs), 12),
                    f(s.wall.as_ref().map(|w| w.contact_height / a.rs), 12),
                    e(s.open.as_ref().map(|o| o.torque)),
                    e(s.dome.as_ref().map(|d| d.torque)),
                    e(s.wall.as_ref().map(|w| w.torque)),
                ),
                None => outln!(
                    "{:>8.4}   no shear surface (open band, dome or inner wall)",
                    h / a.rs
                ),
            }
        }
    }
    Ok(status(all_ok))
}

/// The cell of `unger`: the slit and the walls given.
fn unger_cell(a: &UngerArgs) -> shearfree::studies::dome::Cell {
    shearfree::studies::dome::Cell {
        rs: a.rs,
        inner: a.inner_radius,
        outer: a.outer_radius,
    }
}

/// An input error of the Unger solvers is bad input; the others are results.
fn unger_input(e: unger::UngerError) -> Error {
    match e {
        unger::UngerError::Input(e) => e,
        other => Error::Study {
            what: "unger",
            source: Box::new(other),
        },
    }
}

pub fn family_scan_cmd(a: FamilyScanArgs) -> Result<ExitCode, Error> {
    let alphas = parse_list(&a.alpha, "alpha")?;
    let opt = ScanOptions {
        height: a.height,
        rs: a.rs,
        amplitude: a.amplitude,
        ..ScanOptions::default()
    };
    let results = match family_scan(&alphas, &opt, a.mu) {
        Ok(r) => r,
        Err(unger::UngerError::Input(e)) => return Err(e),
        Err(e) => {
            outln!("{e}");
            return Ok(ExitCode::from(1));
        }
    };
    if let Some(path) = &a.csv {
        let csv = crate::cli::with_provenance(shearfree::render::csv::family_scan_csv(&results));
        write_atomic(path, csv.as_bytes())?;
    }
    if a.json {
        outln!("{}", to_json(&results)?);
    } else {
        crate::cli::emit(&report::family_scan_text(&results, &opt));
    }
    Ok(ExitCode::SUCCESS)
}

pub fn tension_cmd(a: TensionArgs) -> Result<ExitCode, Error> {
    let alphas = parse_list(&a.alpha, "alpha")?;
    let results: Vec<_> = alphas
        .iter()
        .map(|&al| {
            tension_test(
                al,
                a.height,
                a.rho_g,
                &shearfree::studies::tension::DEFAULT_AMPLITUDES,
                19,
            )
        })
        .collect::<Result<_, _>>()?;
    if let Some(path) = &a.csv {
        let csv = crate::cli::with_provenance(shearfree::render::csv::tension_csv(&results));
        write_atomic(path, csv.as_bytes())?;
    }
    if a.json {
        outln!("{}", to_json(&results)?);
    } else {
        crate::cli::emit(&report::tension_text(&results));
    }
    Ok(ExitCode::SUCCESS)
}

pub fn small_theta_cmd(a: SmallThetaArgs) -> Result<ExitCode, Error> {
    use shearfree::studies::small_theta::{
        compare_full, figure_curves, quadratic_mu, small_theta_analysis, SmallThetaOptions,
    };
    let mu =
        match &a.mu {
            Some(src) => shearfree::expr::Expr::parse(src, &["theta"], &Default::default())
                .map_err(|e| Error::Formula {
                    quantity: "mu",
                    source: e,
                })?,
            None => quadratic_mu(a.q)?,
        };
    if a.mu.is_some() {
        // eq:res is built from q; eq:full from mu: they must describe one law.
        match shearfree::studies::small_theta::law_q(&mu) {
            Some(q) if (q - a.q).abs() <= 1e-6 * (1.0 + a.q.abs()) => {}
            Some(q) => {
                return Err(Error::Invalid(format!(
                    "--mu has q = -mu''(0)/mu(0) = {} at theta = 0 but --q is {}: eq:res (from --q) and eq:full (from --mu) would describe two different laws; give a mu whose expansion has this q, or leave out --mu",
                    q + 0.0,
                    a.q
                )))
            }
            None => {
                return Err(Error::Invalid(
                    "--mu: mu(0) must be positive (and mu twice differentiable at theta = 0)".into(),
                ))
            }
        }
    }
    for path in [&a.csv, &a.svg, &a.png].into_iter().flatten() {
        shearfree::render::output::check_writable(path)?;
    }
    let opt = SmallThetaOptions {
        height: a.height,
        ..SmallThetaOptions::new(a.q)
    };
    let rep = small_theta_analysis(&opt)?;
    let offsets = shearfree::studies::small_theta::FIGURE_OFFSETS;
    let full = compare_full(&opt, &mu, &offsets[1..5]);
    if let Some(path) = &a.csv {
        let csv = crate::cli::with_provenance(shearfree::render::csv::small_theta_csv(&rep, &full));
        write_atomic(path, csv.as_bytes())?;
    }
    if let Some(fig) = Figure::asked(&a.svg, &a.png) {
        let curves = figure_curves(a.q, a.height, &offsets);
        let full_pts: Vec<Vec<[f64; 2]>> = full.curves.iter().map(|c| c.full.clone()).collect();
        let svg =
            shearfree::render::plot::small_theta_figure_svg(a.q, a.height, &curves, &full_pts)?;
        fig.write(&svg)?;
    }
    if a.json {
        let mut v = serde_json::to_value(&rep).map_err(|e| Error::Invalid(e.to_string()))?;
        let mut f = serde_json::to_value(&full).map_err(|e| Error::Invalid(e.to_string()))?;
        thin_points(&mut v, 100);
        thin_points(&mut f, 100);
        v["full"] = f;
        outln!("{}", to_json(&v)?);
    } else {
        crate::cli::emit(&report::small_theta_text(&rep, &full));
    }
    Ok(status(rep.fitted_exponent.is_some()))
}

pub fn derive_cmd(a: DeriveArgs) -> Result<ExitCode, Error> {
    let scene = shearfree::derivation::scene::Scene::load(&a.file)?;
    let rep = shearfree::derivation::run(&scene)?;
    if a.json {
        outln!("{}", to_json(&rep)?);
    } else {
        crate::cli::emit(&shearfree::derivation::render(&rep, a.latex));
    }
    Ok(status(rep.pass))
}

pub fn bench_cmd(a: BenchArgs) -> Result<ExitCode, Error> {
    use shearfree::bench::suite::{run_bench, table, BenchConfig};
    if let Some(spec) = &a.worker {
        let job =
            serde_json::from_str(spec).map_err(|e| Error::Invalid(format!("--worker: {e}")))?;
        let out = shearfree::bench::run_job(job, a.reps, a.worker_out.as_deref(), a.sample)?;
        outln!(
            "{}",
            serde_json::to_string(&out).map_err(|e| Error::Invalid(e.to_string()))?
        );
        return Ok(ExitCode::SUCCESS);
    }
    if a.jacobian {
        let n = if a.quick { 10_000 } else { 100_000 };
        let mut v = shearfree::bench::jacobian::jacobian_cost(n, a.reps)?;
        v["machine"] = json!(shearfree::bench::suite::machine());
        if a.json {
            outln!("{}", to_json(&v)?);
        } else {
            crate::cli::emit(&format!(
                "machine: {}\n{}",
                v["machine"].as_str().unwrap_or(""),
                shearfree::bench::suite::jacobian_table(&v)
            ));
        }
        return Ok(ExitCode::SUCCESS);
    }
    let mut cfg = if a.quick {
        BenchConfig::quick()
    } else {
        BenchConfig::full()
    };
    cfg.peers = !a.no_peers;
    if let Some(r) = a.rounds {
        cfg.rounds = r;
    }
    let exe = std::env::current_exe()
        .map_err(|e| Error::Invalid(format!("cannot find this binary: {e}")))?;
    let dir = std::env::temp_dir().join(format!("shearfree-bench-{}", std::process::id()));
    let mut log = |m: &str| eprintln!("bench: {m}");
    let result = run_bench(&cfg, &exe, &dir, &mut log);
    let _ = std::fs::remove_dir_all(&dir);
    let mut v = result?;
    let chart = v
        .as_object_mut()
        .and_then(|o| o.remove("chart_svg"))
        .and_then(|c| c.as_str().map(String::from));
    if let (Some(fig), Some(svg)) = (Figure::asked(&a.svg, &a.png), chart) {
        fig.write(&svg)?;
    }
    if a.json {
        outln!("{}", to_json(&v)?);
    } else {
        crate::cli::emit(&table(&v));
    }
    Ok(ExitCode::SUCCESS)
}

/// Keep at most `max` evenly spread entries of every `points` or `full`
/// array of [x, z] pairs in a JSON value (for compact output).
pub fn thin_points(v: &mut serde_json::Value, max: usize) {
    match v {
        serde_json::Value::Object(o) => {
            for (k, x) in o.iter_mut() {
                if (k == "points" || k == "full") && x.is_array() {
                    if let Some(a) = x.as_array_mut() {
                        let n = a.len();
                        if n > max && max >= 2 {
                            let keep: Vec<serde_json::Value> = (0..max)
                                .map(|i| a[i * (n - 1) / (max - 1)].clone())
                                .collect();
                            *a = keep;
                        }
                    }
                } else {
                    thin_points(x, max);
                }
            }
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(|x| thin_points(x, max)),
        _ => {}
    }
}

/// `--theta-range LO:HI`.
fn parse_theta_range(s: &str) -> Result<[f64; 2], Error> {
    let bad = |reason: &str| Error::Malformed {
        quantity: "--theta-range",
        text: s.to_string(),
        reason: reason.to_string(),
    };
    let (lo, hi) = s
        .split_once(':')
        .ok_or_else(|| bad("expected LO:HI in radians"))?;
    let num = |t: &str| {
        t.trim()
            .parse::<f64>()
            .map_err(|_| bad("expected LO:HI in radians"))
    };
    let (lo, hi) = (num(lo)?, num(hi)?);
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(bad("LO and HI must be finite, with LO < HI"));
    }
    Ok([lo, hi])
}

pub fn fit_cmd(a: FitArgs) -> Result<ExitCode, Error> {
    crate::cli::gridout::check(&a.grid_out)?;
    let table = crate::cli::input::read_data(&a.data, a.geometry, a.window.as_deref())?;
    if a.data_model == "erfc" {
        if a.grid_out.netcdf.is_some() || a.grid_out.vtk.is_some() {
            return Err(Error::Invalid(
                "--netcdf and --vtk write the spline fit on the data's grid; with --data-model erfc use --csv for the table of heights".into(),
            ));
        }
        let name = a.data.display().to_string();
        let model = shearfree::studies::fenistein::erfc_model_of_table(
            &table,
            &name,
            a.geometry,
            a.column.as_deref(),
        )?;
        if let Some(path) = &a.csv {
            let csv = crate::cli::with_provenance(shearfree::render::csv::erfc_model_csv(&model));
            write_atomic(path, csv.as_bytes())?;
        }
        if let Some(fig) = Figure::asked(&a.svg, &a.png) {
            let svg = shearfree::render::plot::erfc_model_svg(
                &model,
                a.geometry == shearfree::model::geometry::Geometry::Axisymmetric,
                a.grid_out.length_unit.as_deref(),
            )?;
            fig.write(&svg)?;
        }
        if a.json {
            let mut v = serde_json::to_value(&model).map_err(|e| Error::Invalid(e.to_string()))?;
            v["geometry"] = json!(a.geometry.to_string());
            v["file"] = json!(name);
            crate::cli::stamp(&mut v);
            outln!("{}", to_json(&v)?);
        } else {
            crate::cli::emit(&report::erfc_model_text(&model, &name));
        }
        return Ok(ExitCode::SUCCESS);
    }
    let opt = crate::cli::input::spline_options(
        a.smoothing.as_deref(),
        a.segments.as_deref(),
        Some(&a.criterion),
    )?;
    let name = a.data.display().to_string();
    let auto = a.orientation == "auto";
    if a.grid_out.any() {
        let samples = table.samples(a.geometry, a.column.as_deref())?;
        if matches!(samples, shearfree::model::table::Samples::Scattered(_)) {
            return Err(Error::Invalid(format!(
                "--netcdf and --vtk write the fit on the data's grid, and {name} holds scattered samples: `residual --data {name} --grid A0:A1:N,Z0:Z1:M --netcdf F` writes the fitted frame on a grid"
            )));
        }
    }
    let (fol, orientation, rep) = with_spinner(&format!("fitting {name}"), || {
        shearfree::studies::fit::fit_table(
            &table,
            &name,
            a.geometry,
            a.column.as_deref(),
            &opt,
            auto,
        )
    })?;
    for note in crate::cli::input::orientation_notes(auto, &orientation).0 {
        crate::cli::note(&note);
    }
    crate::cli::input::warn_given_noise(&table, a.geometry, a.column.as_deref(), rep.summary.noise);
    if let Some(path) = &a.csv {
        let csv = crate::cli::with_provenance(shearfree::render::csv::fit_csv(&rep));
        write_atomic(path, csv.as_bytes())?;
    }
    if a.grid_out.any() {
        let units = crate::cli::gridout::units(&a.grid_out);
        let ds = shearfree::render::grids::fit(&rep, units)?;
        crate::cli::gridout::write(&a.grid_out, ds)?;
    }
    if let Some(fig) = Figure::asked(&a.svg, &a.png) {
        let s = &rep.summary;
        // Scattered points are drawn as squares of about their mean spacing.
        let side = (s.samples as f64).sqrt().ceil() as usize;
        let [na, nb] = s.grid.unwrap_or([side, side]);
        let grid = shearfree::model::points::Grid {
            a: shearfree::model::points::Axis {
                start: s.range[0][0],
                end: s.range[0][1],
                n: na,
                log: false,
            },
            b: shearfree::model::points::Axis {
                start: s.range[1][0],
                end: s.range[1][1],
                n: nb,
                log: false,
            },
        };
        let field = &fol.inner.field;
        let sheets: Vec<shearfree::render::plot::Sheet> =
            shearfree::studies::trace::sheets_at_levels(
                a.geometry,
                &fol,
                &grid,
                rep.nodes.iter().map(|n| n.fitted),
                |h, z| field.jet(h, z).0,
            )
            .into_iter()
            .map(|(level, points)| shearfree::render::plot::Sheet::at_level(level, points))
            .collect();
        let svg = shearfree::render::plot::fit_map_svg(
            &rep,
            &grid,
            &sheets,
            a.grid_out.length_unit.as_deref(),
        )?;
        fig.write(&svg)?;
    }
    if a.json {
        outln!("{}", to_json(&rep)?);
    } else {
        crate::cli::emit(&report::fit_text(&rep));
    }
    Ok(ExitCode::SUCCESS)
}

pub fn balance_cmd(mut a: BalanceArgs) -> Result<ExitCode, Error> {
    let height_note = crate::cli::input::resolve_height(&mut a.constitutive, &a.scene)?;
    use shearfree::studies::balance::{
        balance_scene, comparable, point_residuals, rank, BalanceOptions, ResidualScale,
    };
    let scale = if a.scale == "stress" {
        ResidualScale::Stress
    } else {
        ResidualScale::Absolute
    };
    let w = parse_list(&a.weights, "weights")?;
    let weights: [f64; 3] = w.as_slice().try_into().map_err(|_| Error::Malformed {
        quantity: "weights",
        text: a.weights.clone(),
        reason: "expected three numbers W1,W2,W3".into(),
    })?;
    let options = BalanceOptions {
        weights,
        tolerance: a.tol,
        max_evaluations: a.max_evaluations,
        scale,
        ..BalanceOptions::default()
    };
    let foliation_text = |sc: &shearfree::model::parametric::ParametricScene| {
        let s = &a.scene;
        let (kind, src) = match (&s.omega, &s.theta, &s.family, &s.data) {
            (_, _, _, Some(p)) => ("data", p.display().to_string()),
            (Some(x), _, _, _) => ("omega", x.clone()),
            (_, Some(x), _, _) => ("theta", x.clone()),
            (_, _, Some(x), _) => ("family", x.clone()),
            _ => ("?", String::new()),
        };
        format!("{} scene, {kind} = {src}", sc.geometry)
    };
    crate::cli::gridout::check(&a.grid_out)?;
    if a.compare && a.grid_out.any() {
        return Err(Error::Invalid(
            "--netcdf and --vtk write one fit's residual; without --compare, fit the law whose residual to write".into(),
        ));
    }
    if !a.compare {
        if a.free.is_empty() {
            return Err(Error::Malformed {
                quantity: "free parameter",
                text: String::new(),
                reason: "name at least one parameter to fit, NAME=START".into(),
            });
        }
        let (sc, points, notes) = crate::cli::input::balance_scene(&a, &a.constitutive.mu, false)?;
        let (_, grid) = crate::cli::input::scene_points(&a.scene)?;
        let out_grid = crate::cli::gridout::grid_for(&a.grid_out, grid.as_ref(), points.len())?;
        let law = a.pp.is_none().then_some(a.constitutive.mu.as_str());
        let question = shearfree::studies::balance::question(law, &sc.free);
        let r = balance_scene(&sc, &points, &options)?;
        let boot = match (&a.scene.data, a.bootstrap) {
            (Some(path), n) if n > 0 => {
                Some(bootstrap_balance(&a, path, &sc, &points, &options, &r, n)?)
            }
            _ => None,
        };
        if a.csv.is_some() || out_grid.is_some() {
            let at: Vec<f64> = r.parameters.iter().map(|p| p.value_at_stop).collect();
            let rows = point_residuals(
                sc.geometry,
                &sc.foliation,
                &sc.stress,
                sc.body,
                &at,
                &points,
                scale,
            )?;
            let names: Vec<&str> = sc.free.iter().map(|f| f.name.as_str()).collect();
            let relative = scale == ResidualScale::Stress;
            if let Some(path) = &a.csv {
                let csv = crate::cli::with_provenance(shearfree::render::csv::balance_csv(
                    sc.geometry,
                    &points,
                    &rows,
                    &names,
                    relative,
                ));
                write_atomic(path, csv.as_bytes())?;
            }
            if let Some(grid) = &out_grid {
                let units = crate::cli::gridout::units(&a.grid_out);
                let ds = shearfree::render::grids::balance(
                    sc.geometry,
                    grid,
                    &rows,
                    &names,
                    relative,
                    units,
                )?;
                crate::cli::gridout::write(&a.grid_out, ds)?;
            }
        }
        if a.json {
            let mut v = shearfree::render::json::balance_json(&r, &sc, &question)?;
            if let Some(b) = &boot {
                v["bootstrap"] = json!(b);
            }
            crate::cli::stamp(&mut v);
            outln!("{}", to_json(&v)?);
        } else {
            let stress = match (&a.pp, &a.p, &a.tau) {
                (Some(pp), Some(p), Some(tau)) => format!("P' = {pp}, P = {p}, tau = {tau}"),
                _ => format!(
                    "mu = {}, nu = {}, pressure {}, H = {}, rho g = {}",
                    a.constitutive.mu,
                    a.constitutive.nu,
                    a.constitutive.pressure,
                    a.constitutive.height(),
                    a.constitutive.rho_g
                ),
            };
            let header = format!("shearfree balance: {}, {stress}", foliation_text(&sc));
            crate::cli::emit(&report::balance_text(&r, &header, &question));
            if let Some(b) = &boot {
                crate::cli::emit(&report::bootstrap_text(&r, b));
            }
        }
        height_note
            .iter()
            .chain(&notes)
            .for_each(|n| crate::cli::note(n));
        return Ok(status(r.converged));
    }
    // --compare: one fit per law template, each with the free names it uses.
    let mut fits = Vec::new();
    let mut jsons = Vec::new();
    let mut all_notes = Vec::new();
    for item in &a.law {
        let Some((name, formula)) = item.split_once(':') else {
            return Err(Error::Malformed {
                quantity: "law",
                text: item.clone(),
                reason: "expected NAME:FORMULA, e.g. quadratic:m*(1 - q*theta^2/2)".into(),
            });
        };
        let (sc, points, notes) = crate::cli::input::balance_scene(&a, formula, true)
            .map_err(|e| e.context(format!("--law {name}")))?;
        let r = balance_scene(&sc, &points, &options)?;
        let question = shearfree::studies::balance::question(Some(formula), &sc.free);
        let mut j = shearfree::render::json::balance_json(&r, &sc, &question)?;
        j["name"] = json!(name);
        j["mu"] = json!(formula);
        jsons.push(j);
        all_notes.extend(notes);
        fits.push((name.to_string(), formula.to_string(), r));
    }
    let reports: Vec<_> = fits.iter().map(|f| &f.2).collect();
    let order = rank(&reports);
    let same = comparable(&reports);
    let ok = same && reports.iter().all(|r| r.converged);
    if a.json {
        let mut v = json!({
            "laws": jsons,
            "ranking": order.iter().map(|i| &fits[*i].0).collect::<Vec<_>>(),
            "criterion": "aic",
            "comparable": same,
        });
        crate::cli::stamp(&mut v);
        outln!("{}", to_json(&v)?);
    } else {
        crate::cli::emit(&format!(
            "shearfree balance --compare: {} law(s), nu = {}, pressure {}, H = {}\n",
            fits.len(),
            a.constitutive.nu,
            a.constitutive.pressure,
            a.constitutive.height()
        ));
        crate::cli::emit(&report::compare_text(&fits, &order, same));
    }
    all_notes.dedup();
    height_note
        .iter()
        .chain(&all_notes)
        .for_each(|n| crate::cli::note(n));
    Ok(status(ok))
}

/// `balance --bootstrap N`: the data read again, refitted N times.
fn bootstrap_balance(
    a: &BalanceArgs,
    path: &std::path::Path,
    sc: &shearfree::model::parametric::ParametricScene,
    points: &[[f64; 2]],
    options: &shearfree::studies::balance::BalanceOptions,
    r: &shearfree::studies::balance::BalanceReport,
    n: usize,
) -> Result<shearfree::studies::balance::data::Bootstrap, Error> {
    let table = crate::cli::input::read_data(path, a.scene.geometry, a.scene.window.as_deref())?;
    let samples = shearfree::model::sampled::samples_from_table(
        &table,
        &path.display().to_string(),
        a.scene.geometry,
        a.scene.column.as_deref(),
    )?;
    let fit = crate::cli::input::spline_options(
        a.scene.smoothing.as_deref(),
        a.scene.segments.as_deref(),
        None,
    )?;
    let estimate: Vec<f64> = r.parameters.iter().map(|p| p.value_at_stop).collect();
    let bar = task_bar(n, "refits", true);
    let b = shearfree::studies::balance::data::bootstrap(
        sc,
        &samples,
        &fit,
        points,
        options,
        &estimate,
        n,
        a.seed,
        &mut |d| bar.set_position(d as u64),
    )?;
    bar.finish_and_clear();
    Ok(b)
}

pub fn measure_cmd(a: MeasureArgs) -> Result<ExitCode, Error> {
    use shearfree::studies::measure::{
        measure, read_fields, stress_columns, Binning, MeasureOptions, StressSign,
    };
    let g = a.geometry;
    for path in [&a.csv, &a.svg, &a.png, &a.map, &a.balance_map]
        .into_iter()
        .flatten()
    {
        shearfree::render::output::check_writable(path)?;
    }
    crate::cli::gridout::check(&a.grid_out)?;
    // --column NAME (omega) and --column KEY=NAME (stress renames).
    let defaults = stress_columns(g);
    let mut names: [String; 6] = defaults.map(str::to_string);
    let mut omega_column = None;
    for c in &a.column {
        match c.split_once('=') {
            Some((key, col)) => {
                let Some(k) = defaults.iter().position(|d| *d == key.trim()) else {
                    return Err(Error::Malformed {
                        quantity: "column",
                        text: c.clone(),
                        reason: format!(
                            "`{}` is not a stress component of the {g} scene; they are {}",
                            key.trim(),
                            defaults.join(", ")
                        ),
                    }
                    .context("--column"));
                };
                names[k] = col.trim().to_string();
            }
            None => omega_column = Some(c.as_str()),
        }
    }
    let table = crate::cli::input::read_data(&a.data, g, a.window.as_deref())?;
    let file = a.data.display().to_string();
    let sign = if a.stress_sign == "tension" {
        StressSign::Tension
    } else {
        StressSign::Compression
    };
    let name_refs: [&str; 6] = std::array::from_fn(|k| names[k].as_str());
    let fields = read_fields(&table, &file, g, omega_column, name_refs, sign)?;
    // The errors' correlation length: given, else as the file declares it
    // (coarse-grain writes its kernel's), else none.
    let length = a
        .correlation_length
        .or_else(|| shearfree::model::table::declared_correlation_length(&a.data));
    let opt = MeasureOptions {
        bins: a.bins,
        binning: if a.binning == "equal-width" {
            Binning::EqualWidth
        } else {
            Binning::EqualCount
        },
        body: BodyForce {
            rho_g: a.rho_g,
            incline: a.incline,
        },
        spline: crate::cli::input::spline_options(
            a.smoothing.as_deref(),
            a.segments.as_deref(),
            Some(&a.criterion),
        )?,
        theta_range: a
            .theta_range
            .as_deref()
            .map(parse_theta_range)
            .transpose()?,
        correlated_nodes: length.map_or(1.0, |l| {
            shearfree::studies::measure::correlated_nodes(l, &fields.omega)
        }),
    };
    let rep = measure(&fields, &opt)?;
    crate::cli::input::warn_given_noise(&table, g, omega_column, rep.omega_noise);
    let law = match &a.law {
        Some(f) => Some(measure_law(&a, f, &rep)?),
        None => None,
    };
    if let Some(path) = &a.csv {
        let csv = crate::cli::with_provenance(shearfree::render::csv::measure_csv(&rep));
        write_atomic(path, csv.as_bytes())?;
    }
    if let Some(fig) = Figure::asked(&a.svg, &a.png) {
        let curve = match &law {
            Some((fit, _)) => {
                let mut fixed = shearfree::expr::Params::new();
                for p in &fit.parameters {
                    fixed.insert(p.name.clone(), p.value);
                }
                Some(
                    shearfree::expr::Expr::parse(&fit.formula, &["theta"], &fixed).map_err(
                        |source| Error::Formula {
                            quantity: "law",
                            source,
                        },
                    )?,
                )
            }
            None => None,
        };
        let f = |t: f64| curve.as_ref().map_or(f64::NAN, |e| e.eval(&[t]));
        let label = a.law.as_deref().unwrap_or("");
        let svg = shearfree::render::plot::measure_svg(
            &rep,
            curve.as_ref().map(|_| (label, &f as &dyn Fn(f64) -> f64)),
        )?;
        fig.write(&svg)?;
    }
    if a.grid_out.any() {
        let grid = uniform_grid(&fields.omega).ok_or_else(|| {
            Error::Invalid(
                "--netcdf and --vtk write evenly spaced nodes; these data are not on an evenly spaced grid"
                    .into(),
            )
        })?;
        let units = crate::cli::gridout::units(&a.grid_out);
        let ds = shearfree::render::grids::measure(&rep, &grid, units)?;
        crate::cli::gridout::write(&a.grid_out, ds)?;
    }
    if a.map.is_some() || a.balance_map.is_some() {
        let grid = uniform_grid(&fields.omega).ok_or_else(|| {
            Error::Invalid(
                "--map and --balance-map draw evenly spaced cells; these data are not on an evenly spaced grid"
                    .into(),
            )
        })?;
        let sheets = shearfree::render::plot::Sheet::unlabelled(
            &shearfree::studies::trace::sheets_across(g, &rep.foliation, &grid, 9),
        );
        let unit = a.grid_out.length_unit.as_deref();
        if let Some(path) = &a.map {
            let component = match a.departure.as_str() {
                "s12" => 0,
                "s13" => 1,
                _ => 2,
            };
            let svg =
                shearfree::render::plot::departure_map_svg(&rep, &grid, &sheets, component, unit)?;
            Figure::by_extension(path).write(&svg)?;
        }
        if let Some(path) = &a.balance_map {
            let svg = shearfree::render::plot::measured_balance_svg(&rep, &grid, &sheets, unit)?;
            Figure::by_extension(path).write(&svg)?;
        }
    }
    if a.json {
        let mut v = shearfree::render::json::measure_json(&rep);
        v["file"] = json!(file);
        v["stress_sign"] = json!(sign);
        v["stress_columns"] = json!(names);
        if let Some((fit, res)) = &law {
            v["law_fit"] = json!(fit);
            v["law_fit"]["residual"] = json!(res.as_ref().map(|r| &r.summary));
        }
        crate::cli::stamp(&mut v);
        outln!("{}", to_json(&v)?);
    } else {
        let header = format!(
            "shearfree measure: {g} scene, {file} ({} nodes, stress {} positive)",
            rep.points.len(),
            a.stress_sign
        );
        crate::cli::emit(&report::measure_text(&rep, &header));
        if let Some((fit, res)) = &law {
            crate::cli::emit(&report::law_fit_text(fit, res.as_ref().map(|r| &r.summary)));
        }
    }
    if rep.reversed {
        crate::cli::note("note: omega increases outward in these data: e1 and e3 are reversed (theta + pi) so that theta follows the reference's convention; the sign of mu = s23/s33 is that of this frame");
    }
    Ok(ExitCode::SUCCESS)
}

/// The law fit of `measure --law`: the binned mu against the template, and
/// with --height the residual of the fitted law on the measured sheets.
type MeasureLaw = (
    shearfree::studies::law_fit::LawFit,
    Option<shearfree::kernel::residual::ResidualReport>,
);

fn measure_law(
    a: &MeasureArgs,
    formula: &str,
    rep: &shearfree::studies::measure::MeasureReport,
) -> Result<MeasureLaw, Error> {
    let free = shearfree::model::parametric::parse_free(&a.free, &[])?;
    let params = shearfree::expr::Params::new();
    // theta's errors flatten the binned law: the fit is corrected for them
    // (SIMEX), the measured one kept as `naive`.
    let sim = shearfree::studies::law_fit::fit_mu_law(rep, formula, &free, &params, a.bins)
        .map_err(|e| e.context("--law"))?;
    let mut fit = sim.naive.clone();
    for (p, c) in fit.parameters.iter_mut().zip(&sim.corrected) {
        p.value = *c;
    }
    fit.simex = Some(Box::new(sim));
    let Some(height) = a.height else {
        return Ok((fit, None));
    };
    let mut fixed = shearfree::expr::Params::new();
    for p in &fit.parameters {
        fixed.insert(p.name.clone(), p.value);
    }
    let w: f64 = rep.bins.iter().map(|b| b.nu_std.powi(-2)).sum();
    let nu = rep
        .bins
        .iter()
        .map(|b| b.nu * b.nu_std.powi(-2))
        .sum::<f64>()
        / w;
    let law = Constitutive::from_formulas(
        a.geometry,
        LawFormulas {
            mu: formula,
            nu: &format!("{nu}"),
            pressure: "hydrostatic",
        },
        height,
        BodyForce {
            rho_g: a.rho_g,
            incline: a.incline,
        },
        &fixed,
    )?;
    let points: Vec<[f64; 2]> = rep
        .points
        .iter()
        .filter(|p| p.outcome.values().is_some())
        .map(|p| p.coords)
        .collect();
    Ok((
        fit,
        Some(run_residual(a.geometry, &rep.foliation, &law, &points)),
    ))
}

/// The grid of evenly spaced samples (None when the spacing varies).
fn uniform_grid(
    s: &shearfree::model::table::GridSamples,
) -> Option<shearfree::model::points::Grid> {
    use shearfree::model::points::{Axis, Grid};
    let axis = |v: &[f64]| -> Option<Axis> {
        let n = v.len();
        let (a, b) = (v[0], v[n - 1]);
        let step = (b - a) / (n - 1).max(1) as f64;
        let even = v
            .iter()
            .enumerate()
            .all(|(i, x)| (x - (a + step * i as f64)).abs() <= 1e-6 * step.abs().max(1e-300));
        even.then_some(Axis {
            start: a,
            end: b,
            n,
            log: false,
        })
    };
    Some(Grid {
        a: axis(&s.h)?,
        b: axis(&s.z)?,
    })
}
