//! The map of each command's report: the residual, the fit, the
//! departures from `eq:stressr` and the measured balance.

use super::map::{map_figure_svg, Cell, MapPanel, Sheet};
use super::{axis_label, Scale};
use crate::error::Result;
use crate::kernel::outcome::Outcome;
use crate::kernel::residual::ResidualReport;
use crate::model::geometry::Geometry;
use crate::model::points::Grid;

/// The axis labels of a scene, with the length unit where one was named.
fn axes(geometry: Geometry, length_unit: Option<&str>) -> [String; 2] {
    geometry
        .coordinate_names()
        .map(|n| axis_label(n, length_unit))
}

/// Width in pixels of a figure of one map panel.
const ONE_PANEL: u32 = 900;

/// The residual map: log10 |R| (relative to rho g where known) per grid
/// cell on a viridis scale, or with `component` the signed R1, R2 or R3
/// (0-based) on a diverging scale; a colour bar, undefined cells crossed, the
/// traced sheets drawn over it, and a legend.
pub fn residual_map_svg(
    report: &ResidualReport,
    grid: &Grid,
    sheets: &[Sheet],
    title: &str,
    component: Option<usize>,
    length_unit: Option<&str>,
) -> Result<String> {
    let relative = report
        .points
        .iter()
        .any(|p| matches!(&p.outcome, Outcome::Ok(v) if v.relative.is_some()));
    let rho_g = |v: &crate::kernel::residual::ResidualValues| match v.relative {
        Some(r) if v.norm > 0.0 => v.norm / r,
        _ => 1.0,
    };
    let cells: Vec<Cell> = report
        .points
        .iter()
        .map(|p| {
            let v = match &p.outcome {
                Outcome::Ok(v) => Some(match component {
                    None => v.relative.unwrap_or(v.norm),
                    Some(c) => v.residual[c.min(2)] / rho_g(v),
                }),
                Outcome::Undefined { .. } => None,
            };
            (p.coords, v, v.is_none())
        })
        .collect();
    let caption = match (component, relative) {
        (None, true) => "log10 |R|/(rho g)".to_string(),
        (None, false) => "log10 |R|".to_string(),
        (Some(c), true) => format!("R{}/(rho g)", c.min(2) + 1),
        (Some(c), false) => format!("R{}", c.min(2) + 1),
    };
    let scale = if component.is_some() {
        Scale::Signed
    } else {
        Scale::Log
    };
    let panel = MapPanel {
        axes: axes(report.geometry, length_unit),
        grid,
        cells: &cells,
        sheets,
        sheets_are: "sheets (traced level sets)",
        crossed_are: "undefined",
        title: title.to_string(),
        caption,
        scale,
        highlight: None,
        reference: None,
    };
    map_figure_svg(None, &[panel], ONE_PANEL)
}

/// The map of one departure from `eq:stressr` over the grid, in units of
/// its standard deviation (`component`: 0 s12/P, 1 s13/P, 2 (s22 -
/// s33)/P), with the measured sheets drawn over it and the nodes where the
/// frame is undefined crossed.
pub fn departure_map_svg(
    r: &crate::studies::measure::MeasureReport,
    grid: &Grid,
    sheets: &[Sheet],
    component: usize,
    length_unit: Option<&str>,
) -> Result<String> {
    let names = ["s12/P", "s13/P", "(s22 - s33)/P"];
    let cells: Vec<Cell> = r
        .points
        .iter()
        .map(|p| match p.outcome.values() {
            Some(v) => (
                p.coords,
                Some(v.departures[component] / v.departures_std[component]),
                false,
            ),
            None => (p.coords, None, true),
        })
        .collect();
    let panel = MapPanel {
        axes: axes(r.geometry, length_unit),
        grid,
        cells: &cells,
        sheets,
        sheets_are: "measured sheets",
        crossed_are: "frame undefined",
        title: format!(
            "departure from eq:stressr: {} over its standard deviation",
            names[component]
        ),
        caption: format!("{} / std", names[component]),
        scale: Scale::Signed,
        highlight: None,
        reference: None,
    };
    map_figure_svg(None, &[panel], ONE_PANEL)
}

/// The map of |div sigma - F| of the measured stress per node (log scale),
/// with the measured sheets; nodes where the stress fit is not trusted
/// (near the data's edge) crossed.
pub fn measured_balance_svg(
    r: &crate::studies::measure::MeasureReport,
    grid: &Grid,
    sheets: &[Sheet],
    length_unit: Option<&str>,
) -> Result<String> {
    let cells: Vec<Cell> = r
        .points
        .iter()
        .zip(&r.balance_points)
        .map(|(p, b)| match b {
            Some(b) => (
                p.coords,
                Some((b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt()),
                false,
            ),
            None => (p.coords, None, true),
        })
        .collect();
    let panel = MapPanel {
        axes: axes(r.geometry, length_unit),
        grid,
        cells: &cells,
        sheets,
        sheets_are: "measured sheets",
        crossed_are: "near the data's edge (stress fit not trusted)",
        title: "balance of the measured stress: |div sigma - F| from the smoothed components"
            .to_string(),
        caption: "log10 |div sigma - F|".to_string(),
        scale: Scale::Log,
        highlight: None,
        reference: None,
    };
    map_figure_svg(None, &[panel], ONE_PANEL)
}

/// The fit map of `shearfree fit`: the fitted field with its sheets
/// labelled by level (left), and the standardised residual (data - fit) /
/// noise on a signed scale with the nodes where the frame is masked (near
/// the edge, within the noise) crossed (right).
pub fn fit_map_svg(
    report: &crate::studies::fit::FitReport,
    grid: &Grid,
    sheets: &[Sheet],
    length_unit: Option<&str>,
) -> Result<String> {
    let s = &report.summary;
    let fitted: Vec<Cell> = report
        .nodes
        .iter()
        .map(|n| (n.coords, n.fitted.is_finite().then_some(n.fitted), false))
        .collect();
    let standardised: Vec<Cell> = report
        .nodes
        .iter()
        .map(|n| {
            let v = (s.noise > 0.0 && n.data.is_finite()).then(|| (n.data - n.fitted) / s.noise);
            (n.coords, v, n.status != "ok")
        })
        .collect();
    let kind = if s.grid.is_none() {
        "scattered points"
    } else {
        "grid"
    };
    let title = format!(
        "P-spline fit of {} ({kind}, {} samples, noise {:.3e})",
        s.source, s.samples, s.noise
    );
    let panels = [
        MapPanel {
            axes: axes(s.geometry, length_unit),
            grid,
            cells: &fitted,
            sheets,
            sheets_are: "sheets: level sets of the fit, labelled by level",
            crossed_are: "",
            title: "fitted field with its sheets".to_string(),
            caption: "fitted value".to_string(),
            scale: Scale::Linear,
            highlight: None,
            reference: None,
        },
        MapPanel {
            axes: axes(s.geometry, length_unit),
            grid,
            cells: &standardised,
            sheets: &[],
            sheets_are: "",
            crossed_are: "frame masked (edge, gap, within the noise)",
            title: "standardised residual (data - fit) / noise".to_string(),
            caption: "residual / noise".to_string(),
            scale: Scale::Signed,
            highlight: None,
            reference: None,
        },
    ];
    map_figure_svg(Some(&title), &panels, 720)
}
