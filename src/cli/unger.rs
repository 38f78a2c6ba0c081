//! `shearfree unger`: Unger's centre curve, one height or a sweep of heights.

use crate::cli::args::*;
use crate::cli::commands::task_bar;
use crate::cli::gridout::Figure;
use crate::cli::{status, to_json};
use crate::outln;
use serde_json::json;
use shearfree::error::Error;
use shearfree::render::output::write_atomic;
use shearfree::render::report;
use shearfree::studies::unger::{self, UngerOptions};
use std::process::ExitCode;

/// Which branch of Unger's principle `unger` solves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BranchChoice {
    /// Both, and the one of least torque selected.
    Auto,
    /// The open band alone (it reaches the free surface).
    Open,
    /// The dome alone (it closes on the axis).
    Dome,
}

pub fn unger_cmd(a: UngerArgs) -> Result<ExitCode, Error> {
    let opt = UngerOptions {
        tol: a.tol,
        ..UngerOptions::default()
    };
    if let Some(sweep) = &a.sweep {
        let heights = sweep_heights(sweep)?;
        if a.branch != BranchChoice::Open {
            return unger_sweep_branches(&a, &heights, &opt);
        }
        return unger_sweep_open(&a, &heights, &opt);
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
    unger_at_height(&a, &opt)
}

/// `--sweep H0:H1:N`: N filling heights from H0 to H1.
fn sweep_heights(sweep: &str) -> Result<Vec<f64>, Error> {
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
    Ok((0..n)
        .map(|i| {
            if n == 1 {
                h0
            } else {
                h0 + (h1 - h0) * i as f64 / (n - 1) as f64
            }
        })
        .collect())
}

/// `unger --sweep ... --branch open`: Unger's centre against Fenistein's law.
fn unger_sweep_open(a: &UngerArgs, heights: &[f64], opt: &UngerOptions) -> Result<ExitCode, Error> {
    if a.csv.is_some() || a.svg.is_some() || a.png.is_some() {
        return Err(Error::Invalid(
            "--csv, --svg and --png of a sweep draw every branch; leave out --branch open".into(),
        ));
    }
    let mut results: Vec<_> = heights
        .iter()
        .map(|&h| (h, unger::solve(h, a.rs, opt)))
        .collect();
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
        return Ok(status(all_ok));
    }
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
    Ok(status(all_ok))
}

/// `unger --height H`: the chosen branch (or both, selected by torque).
fn unger_at_height(a: &UngerArgs, opt: &UngerOptions) -> Result<ExitCode, Error> {
    let h = a.height.unwrap_or(f64::NAN);
    let result = match a.branch {
        BranchChoice::Open => {
            unger::solve(h, a.rs, opt).map(|s| (json!(s), report::unger_text(&s)))
        }
        BranchChoice::Dome => {
            shearfree::studies::dome::solve(h, a.rs, opt).map(|d| (json!(d), report::dome_text(&d)))
        }
        BranchChoice::Auto => shearfree::studies::dome::select_in(h, unger_cell(a), opt).map(|s| {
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
