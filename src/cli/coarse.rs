//! `shearfree coarse-grain`: DEM dumps to a table of fields.

use crate::cli::args::CoarseGrainArgs;
use crate::cli::to_json;
use crate::outln;
use serde_json::json;
use shearfree::error::Error;
use shearfree::model::points::{parse_grid, parse_point};
use shearfree::particles::{
    coarse_grain, CoarseGrainSpec, CoarseGrained, ColumnMap, Grid, Kernel, Plateau,
};
use shearfree::render::grids;
use shearfree::render::output::{check_writable, write_atomic};
use std::process::ExitCode;

/// Run `coarse-grain`.
pub fn coarse_grain_cmd(a: CoarseGrainArgs) -> Result<ExitCode, Error> {
    for p in [&a.csv, &a.npz].into_iter().flatten() {
        check_writable(p)?;
    }
    crate::cli::gridout::check(&a.grid_out)?;
    let grid = Grid::from_points(&parse_grid(&a.grid)?).map_err(|e| e.context("--grid"))?;
    let width = match (a.kernel, a.width) {
        (Kernel::Bins, None) => 0.0,
        (Kernel::Bins, Some(_)) => {
            return Err(Error::Invalid(
                "--width: the bins kernel takes the node spacing of --grid as its bins; leave --width out".into(),
            ))
        }
        (_, Some(w)) => w,
        (_, None) => {
            return Err(Error::Invalid(format!(
                "--width: the {:?} kernel needs a width (lucy: cutoff radius, gaussian: standard deviation), in the dump's length unit; 1.5 to 3 grain diameters is usual",
                a.kernel
            )
            .to_lowercase()))
        }
    };
    let spec = CoarseGrainSpec {
        geometry: a.geometry,
        grid,
        kernel: a.kernel,
        width,
        axis: parse_point(&a.axis).map_err(|e| e.context("--axis"))?,
        map: ColumnMap::parse(&a.map)?,
    };
    let bar = crate::cli::commands::task_bar(a.files.len(), "files", a.files.len() > 1);
    let cg = coarse_grain(&a.files, &spec, &mut |k, _| bar.set_position(k as u64))?;
    bar.finish_and_clear();
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    if let Some(p) = &a.csv {
        let text =
            shearfree::render::csv::coarse_grained_csv(&cg, &provenance(&cg, &spec, &command));
        write_atomic(p, text.as_bytes())?;
    }
    if a.npz.is_some() || a.grid_out.any() {
        let mut ds = grids::coarse_grained(&cg, crate::cli::gridout::units(&a.grid_out));
        ds.attributes.extend([
            (
                "kernel".to_string(),
                format!("{:?}", spec.kernel).to_lowercase(),
            ),
            ("kernel_width".to_string(), spec.width.to_string()),
        ]);
        if let Some(p) = &a.npz {
            write_atomic(p, &shearfree::render::npz::dataset_npz(&ds)?)?;
        }
        crate::cli::gridout::write(&a.grid_out, ds)?;
    }
    warn(&cg);
    if a.json {
        outln!("{}", to_json(&summary_json(&cg, &spec, &a))?);
    } else {
        crate::cli::emit(&summary_text(&cg, &spec, &a));
    }
    Ok(ExitCode::SUCCESS)
}

fn warn(cg: &CoarseGrained) {
    if !cg.has_stress {
        crate::cli::note(
            "note: the dumps have no per-atom stress columns (c_NAME[1..6]); the stress is the kinetic part only",
        );
    }
    match cg.blocks.map(|b| b.plateau) {
        None => crate::cli::note("note: one snapshot: no time-block errors (no _std columns)"),
        Some(Plateau::NotReached) => crate::cli::note(
            "warning: the time-block errors still grew at the longest blocks: neighbouring blocks may be correlated and the _std too small (a longer run, or fewer, further-spaced snapshots, settle it)",
        ),
        Some(Plateau::Untested) => crate::cli::note(
            "note: fewer than 16 snapshots: the _std treats them as uncorrelated, untested",
        ),
        Some(Plateau::Reached) => {}
    }
}

fn provenance(cg: &CoarseGrained, spec: &CoarseGrainSpec, command: &str) -> Vec<String> {
    let mut c = vec![
        format!("shearfree {} coarse-grain", env!("CARGO_PKG_VERSION")),
        format!("command: {command}"),
        format!(
            "{} snapshots (timesteps {} to {}), {} grains per snapshot on average",
            cg.snapshots,
            cg.timesteps[0],
            cg.timesteps[1],
            cg.grains / cg.snapshots.max(1)
        ),
        format!(
            "geometry {}, kernel {:?}, width {}",
            spec.geometry, spec.kernel, spec.width
        ),
        "units: the dump's (L, M, T); stress compression-positive (contact + kinetic), M L-1 T-2"
            .into(),
    ];
    c.push(format!(
        "correlation_length: {} (the kernel's; nodes closer than this share grains, so their errors are correlated)",
        cg.correlation_length
    ));
    if let Some(b) = cg.blocks {
        c.push(format!(
            "_std: time-block standard errors, {} blocks of {} snapshots (plateau: {:?})",
            b.blocks, b.snapshots_per_block, b.plateau
        ));
    }
    c
}

fn summary_text(cg: &CoarseGrained, spec: &CoarseGrainSpec, a: &CoarseGrainArgs) -> String {
    let g = &cg.grid;
    let mut s = format!(
        "coarse-grained {} file(s): {} snapshots (timesteps {} to {}), {} grains per snapshot\n",
        a.files.len(),
        cg.snapshots,
        cg.timesteps[0],
        cg.timesteps[1],
        cg.grains / cg.snapshots.max(1)
    );
    let [h, _] = cg.geometry.coordinate_names();
    s += &format!(
        "grid: {h} {}..{} ({} nodes), z {}..{} ({} nodes); kernel {:?}, width {}\n",
        g.h.lo, g.h.hi, g.h.n, g.z.lo, g.z.hi, g.z.n, spec.kernel, spec.width
    );
    match cg.blocks {
        Some(b) => {
            s += &format!(
                "errors: time blocks of {} snapshots, {} blocks (plateau {:?})\n",
                b.snapshots_per_block, b.blocks, b.plateau
            )
        }
        None => s += "errors: none (one snapshot)\n",
    }
    for (f, v) in cg.fields.iter().zip(&cg.values) {
        let finite: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        s += &format!(
            "  {:<16} {:>12.4e} .. {:<12.4e} [{}]{}\n",
            f.name(cg.geometry),
            lo,
            hi,
            crate::cli::gridout::units(&a.grid_out).render(f.unit()),
            if finite.len() < v.len() {
                format!(", {} nodes undefined (no grains)", v.len() - finite.len())
            } else {
                String::new()
            }
        );
    }
    let files = [&a.csv, &a.npz, &a.grid_out.netcdf, &a.grid_out.vtk];
    for p in files.into_iter().flatten() {
        s += &format!("fields written to {}\n", p.display());
    }
    s
}

fn summary_json(
    cg: &CoarseGrained,
    spec: &CoarseGrainSpec,
    a: &CoarseGrainArgs,
) -> serde_json::Value {
    let g = &cg.grid;
    json!({
        "files": a.files.len(),
        "snapshots": cg.snapshots,
        "timesteps": cg.timesteps,
        "grains_per_snapshot": cg.grains as f64 / cg.snapshots.max(1) as f64,
        "geometry": cg.geometry.to_string(),
        "grid": {"h": [g.h.lo, g.h.hi, g.h.n], "z": [g.z.lo, g.z.hi, g.z.n]},
        "kernel": format!("{:?}", spec.kernel).to_lowercase(),
        "width": spec.width,
        "has_stress": cg.has_stress,
        "blocks": cg.blocks,
        "correlation_length": cg.correlation_length,
        "columns": cg.fields.iter().map(|f| json!({"name": f.name(cg.geometry), "unit": crate::cli::gridout::units(&a.grid_out).render(f.unit())})).collect::<Vec<_>>(),
        "csv": a.csv.as_ref().map(|p| p.display().to_string()),
        "npz": a.npz.as_ref().map(|p| p.display().to_string()),
        "netcdf": a.grid_out.netcdf.as_ref().map(|p| p.display().to_string()),
        "vtk": a.grid_out.vtk.as_ref().map(|p| p.display().to_string()),
    })
}
