//! Maps of one value per grid cell: a panel with its colour bar, the
//! sheets drawn over it (labelled where their level is known), the cells
//! that are undefined or masked crossed, and the legend below the data.

use super::legend::{self, Entry, Glyph};
use super::{
    bar_caption_size, diverging, embed_rasters, plot_err, Raster, Scale, MAX_VECTOR_CELLS,
};
use crate::error::Result;
use crate::model::points::Grid;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The colour of the crosses on undefined or masked cells.
const CROSS: RGBColor = RGBColor(140, 140, 140);

/// One cell of a map: its centre (h, z), its value (None: drawn white), and
/// whether it is crossed (undefined or masked, so that it cannot be
/// mistaken for a small value).
pub type Cell = ([f64; 2], Option<f64>, bool);

/// A sheet drawn over a map, and its label (its level, where known).
#[derive(Clone, Debug, PartialEq)]
pub struct Sheet {
    /// The sheet's points (h, z).
    pub points: Vec<[f64; 2]>,
    /// Written beside the sheet, e.g. `0.3` for the level omega = 0.3.
    pub label: Option<String>,
}

impl Sheet {
    /// The sheet of a level, labelled by it (six significant digits at
    /// most, without trailing zeros).
    pub fn at_level(level: f64, points: Vec<[f64; 2]>) -> Sheet {
        let digits = (5 - level.abs().log10().floor() as i32).clamp(0, 12) as usize;
        let text = format!("{level:.digits$}");
        let text = if text.contains('.') {
            text.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            text
        };
        Sheet {
            points,
            label: Some(text),
        }
    }

    /// Unlabelled sheets from traced curves.
    pub fn unlabelled(curves: &[Vec<[f64; 2]>]) -> Vec<Sheet> {
        curves
            .iter()
            .map(|c| Sheet {
                points: c.clone(),
                label: None,
            })
            .collect()
    }
}

/// One panel of a map figure.
pub struct MapPanel<'a> {
    /// The axis labels (h and z, with their unit).
    pub axes: [String; 2],
    /// The grid whose cells are drawn.
    pub grid: &'a Grid,
    /// The cells.
    pub cells: &'a [Cell],
    /// The sheets drawn over the cells.
    pub sheets: &'a [Sheet],
    /// What the sheets are, for the legend.
    pub sheets_are: &'a str,
    /// What a cross means, for the legend (`undefined or masked`).
    pub crossed_are: &'a str,
    /// The panel's title.
    pub title: String,
    /// The colour bar's caption.
    pub caption: String,
    /// How the values are coloured.
    pub scale: Scale,
    /// A curve drawn bold over the sheets (h, z), e.g. the centre of the
    /// zone, and what it is, for the legend.
    pub highlight: Option<(&'a [[f64; 2]], &'a str)>,
    /// A curve drawn dashed over the sheets (h, z) for comparison, e.g.
    /// the experiments' centre, and what it is, for the legend.
    pub reference: Option<(&'a [[f64; 2]], &'a str)>,
}

/// The colour of a highlighted curve.
const HIGHLIGHT: RGBColor = RGBColor(0, 110, 40);

/// The range of the colour bar: log10 values over at most 12 decades, the
/// data's range, or symmetric about 0.
fn range(scale: Scale, vals: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let fin = vals.filter(|v| v.is_finite());
    let widen = |(a, b): (f64, f64)| if b > a { (a, b) } else { (a - 0.5, a + 0.5) };
    match scale {
        Scale::Log => {
            let pos = fin.filter(|v| *v > 0.0);
            let vmax = pos.clone().fold(0.0f64, f64::max);
            let vmin = pos.fold(f64::INFINITY, f64::min);
            if vmax <= 0.0 {
                return (-1.0, 0.0);
            }
            let top = vmax.log10().ceil();
            let bottom = vmin.log10().floor().max(top - 12.0);
            if bottom >= top {
                (top - 1.0, top)
            } else {
                (bottom, top)
            }
        }
        Scale::Linear => {
            let lo = fin.clone().fold(f64::INFINITY, f64::min);
            let hi = fin.fold(f64::NEG_INFINITY, f64::max);
            if lo.is_finite() {
                widen((lo, hi))
            } else {
                (0.0, 1.0)
            }
        }
        Scale::Signed => {
            let m = fin.fold(0.0f64, |m, v| m.max(v.abs()));
            let m = if m > 0.0 { m } else { 1.0 };
            (-m, m)
        }
    }
}

/// The colour of t in [0, 1] on the scale's colour map.
fn colour_at(scale: Scale, t: f64) -> RGBColor {
    match scale {
        Scale::Signed => diverging(t),
        _ => ViridisRGB::get_color(t.clamp(0.0, 1.0)),
    }
}

/// One map figure: the panels side by side (`width` pixels each), with an
/// overall title when there are several.
pub fn map_figure_svg(title: Option<&str>, panels: &[MapPanel], width: u32) -> Result<String> {
    let strip = panels
        .iter()
        .map(|p| legend::strip_height(&entries(p), width))
        .max()
        .unwrap_or(0);
    let top = if title.is_some() { 34 } else { 0 };
    let height = 640 + strip + top;
    let mut svg = String::new();
    let mut rasters = Vec::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width * panels.len() as u32, height))
            .into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let body = match title {
            Some(t) => root.titled(t, ("sans-serif", 19)).map_err(plot_err)?,
            None => root.clone(),
        };
        let areas = body.split_evenly((1, panels.len().max(1)));
        for (panel, area) in panels.iter().zip(&areas) {
            let (plot, below) = area.split_vertically(640);
            rasters.extend(draw_panel(&plot, panel)?);
            legend::draw(&below, &entries(panel))?;
        }
        root.present().map_err(plot_err)?;
    }
    embed_rasters(svg, &rasters)
}

/// The legend entries of a panel: the crossed cells (with their count) and
/// the sheets.
fn entries(p: &MapPanel) -> Vec<Entry> {
    let mut out = Vec::new();
    let crossed = p.cells.iter().filter(|c| c.2).count();
    if crossed > 0 {
        out.push((
            Glyph::Cross(CROSS),
            format!("{crossed} cells {}", p.crossed_are),
        ));
    }
    if !p.sheets.is_empty() {
        out.push((Glyph::Line(BLACK, 1), p.sheets_are.to_string()));
    }
    if let Some((_, what)) = p.highlight {
        out.push((Glyph::Line(HIGHLIGHT, 3), what.to_string()));
    }
    if let Some((_, what)) = p.reference {
        out.push((Glyph::Dashed(BLACK), what.to_string()));
    }
    out
}

/// Draw one panel (the map and its colour bar) on `area`; the raster that
/// replaces the cells of a large map, if any.
fn draw_panel(area: &DrawingArea<SVGBackend, Shift>, p: &MapPanel) -> Result<Option<Raster>> {
    let (w, _) = area.dim_in_pixel();
    let bar_width = 130.min(w / 5);
    let (main, bar) = area.split_horizontally(w - bar_width);
    let (bottom, top) = range(p.scale, p.cells.iter().filter_map(|c| c.1));
    let colour = |v: f64| {
        let l = match p.scale {
            Scale::Log if v > 0.0 => v.log10(),
            Scale::Log => bottom,
            Scale::Linear | Scale::Signed => v,
        };
        colour_at(p.scale, (l - bottom) / (top - bottom))
    };
    let g = p.grid;
    let pad = |a: f64, b: f64| {
        if a == b {
            (a - 0.5, b + 0.5)
        } else {
            (a.min(b), a.max(b))
        }
    };
    let ((h0, h1), (z0, z1)) = (pad(g.a.start, g.a.end), pad(g.b.start, g.b.end));
    let mut chart = ChartBuilder::on(&main)
        .caption(
            &p.title,
            ("sans-serif", title_size(&p.title, w - bar_width)),
        )
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(h0..h1, z0..z1)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(p.axes[0].as_str())
        .y_desc(p.axes[1].as_str())
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(plot_err)?;
    let step = |ax: &crate::model::points::Axis, full: f64| {
        if ax.n > 1 {
            (ax.end - ax.start).abs() / (ax.n - 1) as f64
        } else {
            full
        }
    };
    let (dh, dz) = (step(&g.a, h1 - h0), step(&g.b, z1 - z0));
    let mut raster = None;
    if p.cells.len() <= MAX_VECTOR_CELLS {
        chart
            .draw_series(p.cells.iter().map(|(c, v, _)| {
                let style = v.map_or(WHITE.filled(), |v| colour(v).filled());
                Rectangle::new(
                    [
                        (c[0] - dh / 2.0, c[1] - dz / 2.0),
                        (c[0] + dh / 2.0, c[1] + dz / 2.0),
                    ],
                    style,
                )
            }))
            .map_err(plot_err)?;
    } else {
        // One pixel per cell, put in place after the SVG is written (below
        // the sheets and crosses).
        let (na, nb) = (g.a.n.max(1), g.b.n.max(1));
        let mut rgb = vec![255u8; 3 * na * nb];
        let index = |x: f64, lo: f64, d: f64, n: usize| -> Option<usize> {
            let k = if n > 1 { ((x - lo) / d).round() } else { 0.0 };
            (k >= 0.0 && (k as usize) < n).then_some(k as usize)
        };
        for (c, v, _) in p.cells {
            let (Some(i), Some(j), Some(v)) = (index(c[0], h0, dh, na), index(c[1], z0, dz, nb), v)
            else {
                continue;
            };
            let at = 3 * ((nb - 1 - j) * na + i);
            let k = colour(*v);
            rgb[at..at + 3].copy_from_slice(&[k.0, k.1, k.2]);
        }
        let corner = [
            (h0 - dh / 2.0, z0 + (nb as f64 - 0.5) * dz),
            (h0 + (na as f64 - 0.5) * dh, z0 - dz / 2.0),
        ];
        let ((x0, y0), (x1, y1)) = (
            chart.backend_coord(&corner[0]),
            chart.backend_coord(&corner[1]),
        );
        raster = Some(Raster {
            size: (na, nb),
            rgb,
            at: (x0, y0, x1 - x0, y1 - y0),
        });
    }
    chart
        .draw_series(
            p.cells
                .iter()
                .filter(|c| c.2)
                .map(|c| Cross::new((c.0[0], c.0[1]), 3, CROSS)),
        )
        .map_err(plot_err)?;
    draw_curves(&mut chart, p, [h0, h1, z0, z1])?;
    label_sheets(&mut chart, p.sheets, [z0, z1])?;
    colour_bar(&bar, &p.caption, p.scale, (bottom, top))?;
    Ok(raster)
}

/// The sheets, the highlighted curve and the dashed reference over the
/// map, curves inside the map `[h0, h1, z0, z1]` only (no strokes along its
/// edges).
fn draw_curves<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    p: &MapPanel,
    [h0, h1, z0, z1]: [f64; 4],
) -> Result<()> {
    for s in p.sheets {
        let line = || s.points.iter().map(|q| (q[0], q[1]));
        chart
            .draw_series(LineSeries::new(line(), WHITE.mix(0.9).stroke_width(2)))
            .map_err(plot_err)?;
        chart
            .draw_series(LineSeries::new(line(), BLACK.stroke_width(1)))
            .map_err(plot_err)?;
    }
    let inside = |q: &&[f64; 2]| q[0] >= h0 && q[0] <= h1 && q[1] >= z0 && q[1] <= z1;
    if let Some((curve, _)) = p.highlight {
        let line = || curve.iter().filter(|q| inside(q)).map(|q| (q[0], q[1]));
        chart
            .draw_series(LineSeries::new(line(), WHITE.mix(0.9).stroke_width(5)))
            .map_err(plot_err)?;
        chart
            .draw_series(LineSeries::new(line(), HIGHLIGHT.stroke_width(3)))
            .map_err(plot_err)?;
    }
    if let Some((curve, _)) = p.reference {
        let line = curve.iter().filter(|q| inside(q)).map(|q| (q[0], q[1]));
        chart
            .draw_series(DashedLineSeries::new(line, 8, 5, BLACK.stroke_width(2)))
            .map_err(plot_err)?;
    }
    Ok(())
}

/// The font size (at most 17 px) at which a panel's title fits its width.
fn title_size(title: &str, width: u32) -> u32 {
    bar_caption_size(title, width).clamp(11, 17) + u32::from(title.chars().count() < 60) * 2
}

/// Each labelled sheet's label on a white patch, at the sheet's point
/// nearest to one of three heights in turn near the top of its extent in
/// `[z0, z1]` (so that the labels of neighbouring sheets do not overlap).
fn label_sheets<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    sheets: &[Sheet],
    [z0, z1]: [f64; 2],
) -> Result<()> {
    let style = ("sans-serif", 12)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Center));
    let labels = sheets.iter().enumerate().filter_map(|(k, s)| {
        let label = s.label.as_ref()?;
        // Within the sheet's own height, clipped to the panel's.
        let (lo, hi) = s
            .points
            .iter()
            .fold((z1, z0), |(a, b), q| (a.min(q[1]), b.max(q[1])));
        let z_at = lo + (0.9 - 0.08 * (k % 3) as f64) * (hi - lo);
        let q = s
            .points
            .iter()
            .min_by(|a, b| (a[1] - z_at).abs().total_cmp(&(b[1] - z_at).abs()))?;
        let half = (3.4 * label.chars().count() as f64).ceil() as i32 + 3;
        Some(
            EmptyElement::at((q[0], q[1]))
                + Rectangle::new([(-half, -8), (half, 8)], WHITE.mix(0.85).filled())
                + Text::new(label.clone(), (0, 0), style.clone()),
        )
    });
    chart.draw_series(labels).map_err(plot_err)?;
    Ok(())
}

/// The colour bar of a panel, with its caption fitted to the bar's column.
fn colour_bar(
    bar: &DrawingArea<SVGBackend, Shift>,
    caption: &str,
    scale: Scale,
    (bottom, top): (f64, f64),
) -> Result<()> {
    let (w, _) = bar.dim_in_pixel();
    let mut cb = ChartBuilder::on(bar)
        .margin_top(40)
        .margin_bottom(57)
        .margin_right(10)
        .y_label_area_size(55)
        .caption(caption, ("sans-serif", bar_caption_size(caption, w)))
        .build_cartesian_2d(0.0..1.0, bottom..top)
        .map_err(plot_err)?;
    let span = top - bottom;
    let tick = move |v: &f64| {
        // No "-0.0": values within rounding of 0 print as 0.
        let v = if v.abs() < 1e-9 * span { 0.0 } else { *v };
        if span >= 5.0 {
            format!("{v:.0}")
        } else if span >= 0.5 {
            format!("{v:.1}")
        } else if span >= 0.05 {
            format!("{v:.2}")
        } else {
            format!("{v:.2e}")
        }
    };
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_label_formatter(&tick)
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(plot_err)?;
    let steps = 100;
    cb.draw_series((0..steps).map(|i| {
        let a = bottom + span * i as f64 / steps as f64;
        let b = bottom + span * (i + 1) as f64 / steps as f64;
        let c = colour_at(scale, i as f64 / (steps - 1) as f64);
        Rectangle::new([(0.0, a), (1.0, b)], c.filled())
    }))
    .map_err(plot_err)?;
    Ok(())
}
