//! `shearfree fit`: the P-spline (or erfc) model of sampled omega, with its diagnostics, maps and
//! gridded files.

use crate::cli::args::*;
use crate::cli::commands::with_spinner;
use crate::cli::gridout::Figure;
use crate::cli::to_json;
use crate::outln;
use serde_json::json;
use shearfree::error::Error;
use shearfree::render::output::write_atomic;
use shearfree::render::report;
use std::process::ExitCode;

pub fn fit_cmd(a: FitArgs) -> Result<ExitCode, Error> {
    crate::cli::gridout::check(&a.grid_out)?;
    let mut table = crate::cli::input::read_data(&a.data, a.geometry, a.window.as_deref())?;
    crate::cli::input::override_correlation_length(&mut table, a.correlation_length)?;
    if a.data_model == crate::cli::input::DataModel::Erfc {
        return fit_erfc(&a, &table);
    }
    let opt = crate::cli::input::spline_options(
        a.smoothing.as_deref(),
        a.segments.as_deref(),
        Some(&a.criterion),
    )?;
    let name = a.data.display().to_string();
    let auto = a.orientation == crate::cli::input::OrientationChoice::Auto;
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
    crate::cli::input::note_given_noise(
        &table,
        a.geometry,
        a.column.as_deref(),
        rep.summary.noise,
        fol.inner.field.spline().node_errors(),
    );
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
        fig.write(&fit_map(&a, &fol, &rep)?)?;
    }
    if a.json {
        outln!("{}", to_json(&rep)?);
    } else {
        crate::cli::emit(&report::fit_text(&rep));
    }
    Ok(ExitCode::SUCCESS)
}

/// `fit --data-model erfc`: Fenistein's per-height fit, its tables and figure.
fn fit_erfc(a: &FitArgs, table: &shearfree::model::table::Table) -> Result<ExitCode, Error> {
    if a.grid_out.netcdf.is_some() || a.grid_out.vtk.is_some() {
        return Err(Error::Invalid(
            "--netcdf and --vtk write the spline fit on the data's grid; with --data-model erfc use --csv for the table of heights".into(),
        ));
    }
    let name = a.data.display().to_string();
    let model = shearfree::studies::fenistein::erfc_model_of_table(
        table,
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
    Ok(ExitCode::SUCCESS)
}

/// The map of the fit with its traced sheets (SVG text).
fn fit_map(
    a: &FitArgs,
    fol: &shearfree::model::foliation::Oriented<shearfree::model::sampled::SampledFoliation>,
    rep: &shearfree::studies::fit::FitReport,
) -> Result<String, Error> {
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
    let sheets: Vec<shearfree::render::plot::Sheet> = shearfree::studies::trace::sheets_at_levels(
        a.geometry,
        fol,
        &grid,
        rep.nodes.iter().map(|n| n.fitted),
        |h, z| field.jet(h, z).0,
    )
    .into_iter()
    .map(|(level, points)| shearfree::render::plot::Sheet::at_level(level, points))
    .collect();
    let svg = shearfree::render::plot::fit_map_svg(
        rep,
        &grid,
        &sheets,
        a.grid_out.length_unit.as_deref(),
    )?;
    Ok(svg)
}
