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
use shearfree::model::constitutive::Constitutive;
use shearfree::model::foliation::FoliationSpec;
use shearfree::model::stress::FormulaStress;
use shearfree::quantity::Quantity;
use shearfree::render::output::write_atomic;
use shearfree::render::report;
use shearfree::studies::demo::{run_demo, DemoScene};
use shearfree::studies::family_scan::{family_scan, ScanOptions};
use shearfree::studies::tension::tension_test;
use shearfree::studies::unger;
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
    let mut sc = crate::cli::input::scene_core(&a.scene, None, a.summary)?;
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
    sc.notes.append(&mut sc.scene_notes);
    let stress = FormulaStress::from_formulas(
        g,
        a.pp.as_deref(),
        a.p.as_deref(),
        a.tau.as_deref(),
        &sc.params,
    )?;
    if a.summary {
        return check_summary(&a, &sc, &stress);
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

/// `check --summary`: the grid streamed, one line of counts.
fn check_summary(
    a: &CheckArgs,
    sc: &crate::cli::input::Scene,
    stress: &FormulaStress,
) -> Result<ExitCode, Error> {
    let g = a.scene.geometry;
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
        stress,
        &grid,
        a.tol,
        &mut |d, _| bar.set_position(d as u64),
    )?;
    bar.finish_and_clear();
    if a.json {
        let mut v =
            json!({"summary": s, "geometry": g.to_string(), "seconds": t0.elapsed().as_secs_f64()});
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
    Ok(status(s.agree))
}

pub fn residual(mut a: ResidualArgs) -> Result<ExitCode, Error> {
    let g = a.scene.geometry;
    let law = crate::cli::input::law_spec(&a.constitutive);
    let mut sc = crate::cli::input::scene_core(&a.scene, Some(law), a.summary)?;
    a.constitutive.height = sc.height;
    let sources = [
        sc.source.as_str(),
        &a.constitutive.mu,
        &a.constitutive.nu,
        &a.constitutive.pressure,
    ];
    let unused = crate::cli::input::unused_params(&sc.params, &sources, &shearfree::app::LAW_NAMES);
    sc.notes.extend(unused);
    sc.notes.append(&mut sc.scene_notes);
    let law = sc
        .law
        .take()
        .ok_or_else(|| Error::Invalid("residual: the scene has no law".into()))?;
    if a.summary {
        return residual_summary(&a, &sc, &law);
    }
    for path in [&a.csv, &a.svg, &a.png].into_iter().flatten() {
        shearfree::render::output::check_writable(path)?;
    }
    crate::cli::gridout::check(&a.grid_out)?;
    let figure = Figure::asked(&a.svg, &a.png);
    check_residual_figure(figure.is_some(), &sc)?;
    let out_grid = crate::cli::gridout::grid_for(&a.grid_out, sc.grid.as_ref(), sc.points.len())?;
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
        residual_map(&a, &sc, &rep, fig, grid)?;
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

/// What `residual --map` shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MapShows {
    /// log10 |R|.
    Norm,
    /// R1, signed, on a diverging scale.
    R1,
    /// R2, signed.
    R2,
    /// R3, signed.
    R3,
}

/// `--svg`/`--png` of the residual need a full linear `--grid` alone.
fn check_residual_figure(figure: bool, sc: &crate::cli::input::Scene) -> Result<(), Error> {
    if figure && sc.grid.is_none() {
        return Err(Error::Invalid("--svg draws a map and needs --grid".into()));
    }
    if figure && sc.grid.is_some_and(|g| g.a.n * g.b.n != sc.points.len()) {
        return Err(Error::Invalid(
            "--svg maps the --grid alone; leave out --at and --points for it".into(),
        ));
    }
    if figure && sc.grid.is_some_and(|g| g.a.log || g.b.log) {
        return Err(Error::Invalid(
            "--svg draws a map of evenly spaced cells; use a linear --grid for it".into(),
        ));
    }
    Ok(())
}

/// The map of the residual (`--map`: r1, r2, r3 or the norm) over `grid`,
/// with the sheets drawn across it.
fn residual_map(
    a: &ResidualArgs,
    sc: &crate::cli::input::Scene,
    rep: &shearfree::kernel::residual::ResidualReport,
    fig: &Figure,
    grid: &shearfree::model::points::Grid,
) -> Result<(), Error> {
    let g = a.scene.geometry;
    let sheets = shearfree::studies::trace::sheets_across(g, &sc.foliation, grid, 9);
    let (what, component) = match a.map {
        MapShows::R1 => ("R1", Some(0)),
        MapShows::R2 => ("R2", Some(1)),
        MapShows::R3 => ("R3", Some(2)),
        MapShows::Norm => ("|R|", None),
    };
    let title = format!(
        "residual {what} = div sigma - F: {} = {}; mu = {}, nu = {}, H = {}",
        sc.kind,
        sc.source,
        a.constitutive.mu,
        a.constitutive.nu,
        a.constitutive.height()
    );
    let svg = shearfree::render::plot::residual_map_svg(
        rep,
        grid,
        &shearfree::render::plot::Sheet::unlabelled(&sheets),
        &title,
        component,
        a.grid_out.length_unit.as_deref(),
    )?;
    fig.write(&svg)?;
    Ok(())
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

pub fn family_scan_cmd(a: FamilyScanArgs) -> Result<ExitCode, Error> {
    let alphas = parse_list(&a.alpha, shearfree::Quantity::Alpha)?;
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
    let alphas = parse_list(&a.alpha, shearfree::Quantity::Alpha)?;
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
                    quantity: Quantity::Mu,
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

/// The bench report's `python` section: measured with `--python`, else why not.
fn python_section(a: &BenchArgs) -> serde_json::Value {
    let (n, rounds) = if a.quick {
        (100_000, 2)
    } else {
        (1_000_000, 3)
    };
    match &a.python {
        Some(py) => {
            eprintln!("bench: Python frame overhead ({n} points, {rounds} rounds)");
            shearfree::bench::data::python_overhead(py, n, rounds)
        }
        None => json!({"skipped": "no --python given"}),
    }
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
    if a.data {
        let n = if a.quick { 10_000 } else { 100_000 };
        // The full report's keys: data.*, python.*.
        let sizes = match a.quick {
            true => (
                vec![1_000, 10_000],
                vec![1_000, 10_000],
                vec![10_000, 100_000],
            ),
            false => (
                vec![1_000, 10_000, 100_000],
                vec![1_000, 10_000, 100_000],
                vec![10_000, 100_000, 1_000_000],
            ),
        };
        eprintln!("bench: data path; then time and memory against size");
        let mut data = shearfree::bench::data::data_cost(n, a.reps)?;
        data["scaling"] = shearfree::bench::data::scaling(&sizes.0, &sizes.1, &sizes.2)?;
        let v = json!({
            "data": data,
            "python": python_section(&a),
            "machine": shearfree::bench::suite::machine(),
        });
        if a.json {
            outln!("{}", to_json(&v)?);
        } else {
            let py = shearfree::bench::data::python_line(&v["python"]).unwrap_or_default();
            crate::cli::emit(&format!(
                "machine: {}\n{}{py}\n{}",
                v["machine"].as_str().unwrap_or(""),
                shearfree::bench::data::data_table(&v["data"]),
                shearfree::bench::data::scaling_table(&v["data"]["scaling"])
            ));
        }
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
    v["python"] = python_section(&a);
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
