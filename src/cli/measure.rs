//! `shearfree measure`: eq:stressr and mu(theta), nu(theta) on measured stresses.

use crate::cli::args::*;
use crate::cli::gridout::Figure;
use crate::cli::to_json;
use crate::outln;
use serde_json::json;
use shearfree::error::Error;
use shearfree::kernel::residual::run_residual;
use shearfree::model::constitutive::{BodyForce, Constitutive, LawFormulas};
use shearfree::quantity::Quantity;
use shearfree::render::output::write_atomic;
use shearfree::render::report;
use std::process::ExitCode;

/// `--theta-range LO:HI`.
fn parse_theta_range(s: &str) -> Result<[f64; 2], Error> {
    let bad = |reason: &str| Error::Malformed {
        quantity: Quantity::ThetaRange,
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

pub fn measure_cmd(a: MeasureArgs) -> Result<ExitCode, Error> {
    use shearfree::studies::measure::{measure, read_fields, StressSign};
    let g = a.geometry;
    for path in [&a.csv, &a.svg, &a.png, &a.map, &a.balance_map]
        .into_iter()
        .flatten()
    {
        shearfree::render::output::check_writable(path)?;
    }
    crate::cli::gridout::check(&a.grid_out)?;
    let (names, omega_column) = stress_names(&a)?;
    let mut table = crate::cli::input::read_data(&a.data, g, a.window.as_deref())?;
    crate::cli::input::override_correlation_length(&mut table, a.correlation_length)?;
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
    let length = table.correlation_length;
    let opt = measure_options(&a, &fields, length)?;
    let rep = measure(&fields, &opt)?;
    match (&rep.erfc, table.given_error(g, omega_column)) {
        (Some(_), Some((source, _))) => crate::cli::note(&format!(
            "note: --data-model erfc: theta's errors come from the erfc model's tables of Rc(z) and W(z); the file's per-node errors {source}_std are not used"
        )),
        (Some(_), None) => {}
        (None, _) => crate::cli::input::note_given_noise(
            &table,
            g,
            omega_column,
            rep.omega_noise,
            rep.omega_given_noise,
        ),
    }
    let law = match &a.law {
        Some(f) => Some(measure_law(&a, f, &rep)?),
        None => None,
    };
    if let Some(path) = &a.csv {
        let csv = crate::cli::with_provenance(shearfree::render::csv::measure_csv(&rep));
        write_atomic(path, csv.as_bytes())?;
    }
    measure_figures(&a, &rep, law.as_ref(), &fields)?;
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

/// The six stress columns (the scene's names, renamed by `--column
/// KEY=NAME`) and the level function's column (`--column NAME`).
fn stress_names(a: &MeasureArgs) -> Result<([String; 6], Option<&str>), Error> {
    // --column NAME (omega) and --column KEY=NAME (stress renames).
    let g = a.geometry;
    let defaults = shearfree::studies::measure::stress_columns(g);
    let mut names: [String; 6] = defaults.map(str::to_string);
    let mut omega_column = None;
    for c in &a.column {
        match c.split_once('=') {
            Some((key, col)) => {
                let Some(k) = defaults.iter().position(|d| *d == key.trim()) else {
                    return Err(Error::Malformed {
                        quantity: Quantity::Column,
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
    Ok((names, omega_column))
}

/// The measurement's settings from the flags, with `length` the errors'
/// correlation length.
fn measure_options(
    a: &MeasureArgs,
    fields: &shearfree::studies::measure::MeasuredFields,
    length: Option<f64>,
) -> Result<shearfree::studies::measure::MeasureOptions, Error> {
    Ok(shearfree::studies::measure::MeasureOptions {
        bins: a.bins,
        binning: if a.binning == "equal-width" {
            shearfree::studies::measure::Binning::EqualWidth
        } else {
            shearfree::studies::measure::Binning::EqualCount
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
        sheets: if a.data_model == crate::cli::input::DataModel::Erfc {
            shearfree::studies::measure::SheetModel::Erfc
        } else {
            shearfree::studies::measure::SheetModel::Spline
        },
        correlated_nodes: length.map_or(1.0, |l| {
            shearfree::studies::measure::correlated_nodes(l, &fields.omega)
        }),
    })
}

/// The figures and grids asked for: --svg/--png (with the law's curve),
/// --netcdf/--vtk, --map and --balance-map.
fn measure_figures(
    a: &MeasureArgs,
    rep: &shearfree::studies::measure::MeasureReport,
    law: Option<&MeasureLaw>,
    fields: &shearfree::studies::measure::MeasuredFields,
) -> Result<(), Error> {
    let g = a.geometry;
    if let Some(fig) = Figure::asked(&a.svg, &a.png) {
        let curve = match law {
            Some((fit, _)) => {
                let mut fixed = shearfree::expr::Params::new();
                for p in &fit.parameters {
                    fixed.insert(p.name.clone(), p.value);
                }
                Some(
                    shearfree::expr::Expr::parse(&fit.formula, &["theta"], &fixed).map_err(
                        |source| Error::Formula {
                            quantity: Quantity::Law,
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
            rep,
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
        let ds = shearfree::render::grids::measure(rep, &grid, units)?;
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
                shearfree::render::plot::departure_map_svg(rep, &grid, &sheets, component, unit)?;
            Figure::by_extension(path).write(&svg)?;
        }
        if let Some(path) = &a.balance_map {
            let svg = shearfree::render::plot::measured_balance_svg(rep, &grid, &sheets, unit)?;
            Figure::by_extension(path).write(&svg)?;
        }
    }
    Ok(())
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
