//! `shearfree balance`: which parameters balance the sheets, and the bootstrap of a fit on data.

use crate::cli::args::*;
use crate::cli::commands::task_bar;
use crate::cli::input::parse_list;
use crate::cli::{status, to_json};
use crate::outln;
use serde_json::json;
use shearfree::error::Error;
use shearfree::quantity::Quantity;
use shearfree::render::output::write_atomic;
use shearfree::render::report;
use shearfree::studies::balance::{
    balance_scene, comparable, point_residuals, rank, BalanceOptions, ResidualScale,
};
use std::process::ExitCode;

pub fn balance_cmd(mut a: BalanceArgs) -> Result<ExitCode, Error> {
    let height_note = crate::cli::input::resolve_height(&mut a.constitutive, &a.scene)?;
    let options = balance_options(&a)?;
    crate::cli::gridout::check(&a.grid_out)?;
    if a.compare && a.grid_out.any() {
        return Err(Error::Invalid(
            "--netcdf and --vtk write one fit's residual; without --compare, fit the law whose residual to write".into(),
        ));
    }
    if a.compare {
        balance_compare(&a, &options, height_note)
    } else {
        balance_one(&a, &options, height_note)
    }
}

/// `--scale`: `absolute` or `stress`.
pub fn parse_scale(s: &str) -> Result<ResidualScale, String> {
    match s {
        "absolute" => Ok(ResidualScale::Absolute),
        "stress" => Ok(ResidualScale::Stress),
        _ => Err(format!("`{s}`: expected absolute or stress")),
    }
}

/// The fit's settings from the flags.
fn balance_options(a: &BalanceArgs) -> Result<BalanceOptions, Error> {
    let w = parse_list(&a.weights, shearfree::Quantity::Weights)?;
    let weights: [f64; 3] = w.as_slice().try_into().map_err(|_| Error::Malformed {
        quantity: Quantity::Weights,
        text: a.weights.clone(),
        reason: "expected three numbers W1,W2,W3".into(),
    })?;
    Ok(BalanceOptions {
        weights,
        tolerance: a.tol,
        max_evaluations: a.max_evaluations,
        scale: a.scale,
        noise_draws: a.noise_draws,
        ..BalanceOptions::default()
    })
}

/// The sheets in one line, for the text report's header.
fn foliation_text(a: &BalanceArgs, sc: &shearfree::model::parametric::ParametricScene) -> String {
    let s = &a.scene;
    let (kind, src) = match (&s.omega, &s.theta, &s.family, &s.data) {
        (_, _, _, Some(p)) => ("data", p.display().to_string()),
        (Some(x), _, _, _) => ("omega", x.clone()),
        (_, Some(x), _, _) => ("theta", x.clone()),
        (_, _, Some(x), _) => ("family", x.clone()),
        _ => ("?", String::new()),
    };
    format!("{} scene, {kind} = {src}", sc.geometry)
}

/// One fit of `--mu` (or the stress fields), with its outputs.
fn balance_one(
    a: &BalanceArgs,
    options: &BalanceOptions,
    height_note: Option<String>,
) -> Result<ExitCode, Error> {
    let scale = options.scale;
    if a.free.is_empty() {
        return Err(Error::Malformed {
            quantity: Quantity::FreeParameter,
            text: String::new(),
            reason: "name at least one parameter to fit, NAME=START".into(),
        });
    }
    let (sc, points, notes) = crate::cli::input::balance_scene(a, &a.constitutive.mu, false)?;
    // The grid alone, without reading --points again (balance_scene read it).
    let grid = (a.scene.grid.as_deref())
        .map(shearfree::model::points::parse_grid)
        .transpose()?;
    let out_grid = crate::cli::gridout::grid_for(&a.grid_out, grid.as_ref(), points.len())?;
    let law = a.pp.is_none().then_some(a.constitutive.mu.as_str());
    let question = shearfree::studies::balance::question(law, &sc.free);
    let r = balance_scene(&sc, &points, options)?;
    let boot = match (&a.scene.data, a.bootstrap) {
        (Some(_), n) if n > 0 => Some(bootstrap_balance(a, &sc, &points, options, &r, n)?),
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
        let header = format!("shearfree balance: {}, {stress}", foliation_text(a, &sc));
        crate::cli::emit(&report::balance_text(&r, &header, &question));
        if let Some(b) = &boot {
            crate::cli::emit(&report::bootstrap_text(&r, b));
        }
    }
    height_note
        .iter()
        .chain(&notes)
        .for_each(|n| crate::cli::note(n));
    Ok(status(r.converged))
}

/// `--compare`: one fit per law template, each with the free names it uses.
fn balance_compare(
    a: &BalanceArgs,
    options: &BalanceOptions,
    height_note: Option<String>,
) -> Result<ExitCode, Error> {
    let mut fits = Vec::new();
    let mut jsons = Vec::new();
    let mut all_notes = Vec::new();
    for item in &a.law {
        let Some((name, formula)) = item.split_once(':') else {
            return Err(Error::Malformed {
                quantity: Quantity::Law,
                text: item.clone(),
                reason: "expected NAME:FORMULA, e.g. quadratic:m*(1 - q*theta^2/2)".into(),
            });
        };
        let (sc, points, notes) = crate::cli::input::balance_scene(a, formula, true)
            .map_err(|e| e.context(format!("--law {name}")))?;
        let r = balance_scene(&sc, &points, options)?;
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

/// `balance --bootstrap N`: the sheets' data refitted N times.
fn bootstrap_balance(
    a: &BalanceArgs,
    sc: &shearfree::model::parametric::ParametricScene,
    points: &[[f64; 2]],
    options: &shearfree::studies::balance::BalanceOptions,
    r: &shearfree::studies::balance::BalanceReport,
    n: usize,
) -> Result<shearfree::studies::balance::data::Bootstrap, Error> {
    let estimate: Vec<f64> = r.parameters.iter().map(|p| p.value_at_stop).collect();
    let bar = task_bar(n, "refits", true);
    let b = shearfree::studies::balance::data::bootstrap(
        sc,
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
