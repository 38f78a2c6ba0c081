//! SVG figures (drawn with `plotters`).

use crate::error::{Error, Result};
use crate::kernel::outcome::Outcome;
use crate::kernel::residual::ResidualReport;
use crate::model::points::Grid;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

fn plot_err<E: std::fmt::Display>(e: E) -> Error {
    Error::Invalid(format!("drawing the SVG failed: {e}"))
}

/// The residual map: log10 |R| (relative to rho g where known) per grid
/// cell on a viridis scale, or with `component` the signed R1, R2 or R3
/// (0-based) on a diverging scale; a colour bar, undefined cells crossed, the
/// traced sheets drawn over it, and a legend.
pub fn residual_map_svg(
    report: &ResidualReport,
    grid: &Grid,
    sheets: &[Vec<[f64; 2]>],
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
    let cells: Vec<([f64; 2], Option<f64>, bool)> = report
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
    let [h, z] = report
        .geometry
        .coordinate_names()
        .map(|n| axis_label(n, length_unit));
    cell_map_svg([&h, &z], grid, &cells, sheets, title, &caption, scale)
}

/// An axis label: the coordinate's name, with its unit in brackets when
/// one was named (`r [mm]`).
pub fn axis_label(name: &str, unit: Option<&str>) -> String {
    match unit {
        Some(u) => format!("{name} [{u}]"),
        None => name.to_string(),
    }
}

/// The fit map of `shearfree fit`: |data - fit| / noise per node (linear,
/// 0 to 4), the fitted sheets, and the nodes where the frame is masked
/// (near the edge, within the noise) crossed.
pub fn fit_map_svg(
    report: &crate::studies::fit::FitReport,
    grid: &Grid,
    sheets: &[Vec<[f64; 2]>],
) -> Result<String> {
    let noise = report.summary.noise;
    let cells: Vec<([f64; 2], Option<f64>, bool)> = report
        .nodes
        .iter()
        .map(|n| {
            let v = (noise > 0.0).then(|| (n.data - n.fitted).abs() / noise);
            (n.coords, v, n.status != "ok")
        })
        .collect();
    let title = if report.summary.grid.is_none() {
        "P-spline fit of scattered points: |data - fit| / noise; x = frame masked (edge, gap, noise)"
    } else {
        "P-spline fit: |data - fit| / noise; x = frame masked (edge, noise)"
    };
    cell_map_svg(
        report.summary.geometry.coordinate_names(),
        grid,
        &cells,
        sheets,
        title,
        "|data - fit| / noise",
        Scale::Linear(4.0),
    )
}

/// How a cell map's values are coloured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scale {
    /// log10 of the value, over at most 12 decades below the largest.
    Log,
    /// The value itself, from 0 to the given top (values above are clipped).
    Linear(f64),
    /// A signed value on a diverging scale (blue < 0 < red), symmetric about
    /// 0 up to the largest |value|.
    Signed,
}

/// The diverging colour of t in [0, 1] (0 blue, 1/2 white, 1 red), the end
/// colours of Moreland's cool-warm map.
fn diverging(t: f64) -> RGBColor {
    let (lo, mid, hi) = (
        [59.0, 76.0, 192.0],
        [242.0, 242.0, 242.0],
        [180.0, 4.0, 38.0],
    );
    let t = t.clamp(0.0, 1.0);
    let (a, b, u) = if t < 0.5 {
        (lo, mid, 2.0 * t)
    } else {
        (mid, hi, 2.0 * t - 1.0)
    };
    let c = |k: usize| (a[k] + (b[k] - a[k]) * u).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

/// A map of one value per grid cell (None: drawn white), a grey cross on
/// the cells flagged (undefined or masked, so that they cannot be mistaken
/// for small values), a colour bar, and curves (sheets) drawn over it.
pub fn cell_map_svg(
    [hname, zname]: [&str; 2],
    grid: &Grid,
    cells: &[([f64; 2], Option<f64>, bool)],
    sheets: &[Vec<[f64; 2]>],
    title: &str,
    caption: &str,
    scale: Scale,
) -> Result<String> {
    let vals: Vec<Option<f64>> = cells.iter().map(|c| c.1).collect();
    let vmax = vals.iter().flatten().cloned().fold(0.0f64, f64::max);
    let (bottom, top) = match scale {
        Scale::Log => {
            let top = if vmax > 0.0 { vmax.log10().ceil() } else { 0.0 };
            let floor_pos = vals
                .iter()
                .flatten()
                .cloned()
                .filter(|v| *v > 0.0)
                .fold(f64::INFINITY, f64::min);
            let bottom = if floor_pos.is_finite() {
                floor_pos.log10().floor().max(top - 12.0)
            } else {
                top - 1.0
            };
            (if bottom >= top { top - 1.0 } else { bottom }, top)
        }
        Scale::Linear(t) => (0.0, t),
        Scale::Signed => {
            let m = vals.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            let m = if m > 0.0 { m } else { 1.0 };
            (-m, m)
        }
    };
    let colour = |v: f64| {
        let l = match scale {
            Scale::Log if v > 0.0 => v.log10(),
            Scale::Log => bottom,
            Scale::Linear(_) | Scale::Signed => v,
        };
        let t = ((l - bottom) / (top - bottom)).clamp(0.0, 1.0);
        match scale {
            Scale::Signed => diverging(t),
            _ => ViridisRGB::get_color(t),
        }
    };

    let mut svg = String::new();
    let mut raster: Option<(usize, usize, Vec<u8>)> = None;
    let mut pixel_box: Option<((i32, i32), (i32, i32))> = None;
    {
        let root = SVGBackend::with_string(&mut svg, (900, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (main, bar) = root.split_horizontally(MAP_WIDTH);
        let (h0, h1) = (grid.a.start.min(grid.a.end), grid.a.start.max(grid.a.end));
        let (z0, z1) = (grid.b.start.min(grid.b.end), grid.b.start.max(grid.b.end));
        let pad = |a: f64, b: f64| if a == b { (a - 0.5, b + 0.5) } else { (a, b) };
        let ((h0, h1), (z0, z1)) = (pad(h0, h1), pad(z0, z1));
        let mut chart = ChartBuilder::on(&main)
            .caption(title, ("sans-serif", 17))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(h0..h1, z0..z1)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(hname)
            .y_desc(zname)
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(plot_err)?;
        let dh = if grid.a.n > 1 {
            (grid.a.end - grid.a.start).abs() / (grid.a.n - 1) as f64
        } else {
            h1 - h0
        };
        let dz = if grid.b.n > 1 {
            (grid.b.end - grid.b.start).abs() / (grid.b.n - 1) as f64
        } else {
            z1 - z0
        };
        if cells.len() <= MAX_VECTOR_CELLS {
            chart
                .draw_series(cells.iter().map(|(p, v, _)| {
                    let [h, z] = *p;
                    let style = match v {
                        Some(v) => colour(*v).filled(),
                        None => RGBColor(255, 255, 255).filled(),
                    };
                    Rectangle::new(
                        [(h - dh / 2.0, z - dz / 2.0), (h + dh / 2.0, z + dz / 2.0)],
                        style,
                    )
                }))
                .map_err(plot_err)?;
        } else {
            // One pixel per cell in a PNG, put in place of a marker rectangle
            // after the SVG is written (so that sheets and crosses stay on top).
            let (na, nb) = (grid.a.n.max(1), grid.b.n.max(1));
            let mut rgb = vec![255u8; 3 * na * nb];
            let index = |x: f64, lo: f64, d: f64, n: usize| -> Option<usize> {
                let k = if n > 1 { ((x - lo) / d).round() } else { 0.0 };
                (k >= 0.0 && (k as usize) < n).then_some(k as usize)
            };
            let (a_lo, b_lo) = (grid.a.start.min(grid.a.end), grid.b.start.min(grid.b.end));
            for (p, v, _) in cells {
                let (Some(i), Some(j), Some(v)) =
                    (index(p[0], a_lo, dh, na), index(p[1], b_lo, dz, nb), v)
                else {
                    continue;
                };
                let c = colour(*v);
                let row = nb - 1 - j; // z upwards
                let at = 3 * (row * na + i);
                rgb[at..at + 3].copy_from_slice(&[c.0, c.1, c.2]);
            }
            raster = Some((na, nb, rgb));
            let corner = [
                (a_lo - dh / 2.0, b_lo + (nb as f64 - 0.5) * dz),
                (a_lo + (na as f64 - 0.5) * dh, b_lo - dz / 2.0),
            ];
            pixel_box = Some((
                chart.backend_coord(&corner[0]),
                chart.backend_coord(&corner[1]),
            ));
        }
        let crossed = cells.iter().filter(|(_, _, c)| *c).count();
        let marks = chart
            .draw_series(
                cells
                    .iter()
                    .filter(|(_, _, crossed)| *crossed)
                    .map(|(p, _, _)| Cross::new((p[0], p[1]), 4, RGBColor(120, 120, 120))),
            )
            .map_err(plot_err)?;
        if crossed > 0 {
            marks
                .label(format!("x: {crossed} cells undefined or masked"))
                .legend(|(x, y)| Cross::new((x + 10, y), 4, RGBColor(120, 120, 120)));
        }
        for (k, s) in sheets.iter().enumerate() {
            chart
                .draw_series(LineSeries::new(
                    s.iter().map(|p| (p[0], p[1])),
                    WHITE.mix(0.9).stroke_width(2),
                ))
                .map_err(plot_err)?;
            let line = chart
                .draw_series(LineSeries::new(
                    s.iter().map(|p| (p[0], p[1])),
                    BLACK.stroke_width(1),
                ))
                .map_err(plot_err)?;
            if k == 0 {
                line.label("sheets (traced level sets)").legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(1))
                });
            }
        }
        if crossed > 0 || !sheets.is_empty() {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(plot_err)?;
        }
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(40)
            .margin_bottom(57)
            .margin_right(10)
            .y_label_area_size(55)
            .caption(
                caption,
                ("sans-serif", bar_caption_size(caption, 900 - MAP_WIDTH)),
            )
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
            let a = bottom + (top - bottom) * i as f64 / steps as f64;
            let b = bottom + (top - bottom) * (i + 1) as f64 / steps as f64;
            let t = i as f64 / (steps - 1) as f64;
            let c = match scale {
                Scale::Signed => diverging(t),
                _ => ViridisRGB::get_color(t),
            };
            Rectangle::new([(0.0, a), (1.0, b)], c.filled())
        }))
        .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    if let (Some((na, nb, rgb)), Some(((x0, y0), (x1, y1)))) = (raster, pixel_box) {
        svg = embed_raster(svg, na, nb, &rgb, (x0, y0, x1 - x0, y1 - y0))?;
    }
    Ok(svg)
}

/// Width in pixels of a map's plot; the colour bar takes the rest of 900.
const MAP_WIDTH: u32 = 770;

/// The font size (at most 15 px) at which a colour bar's caption fits the
/// bar's column of `width` pixels (sans-serif glyphs average about 0.56 em).
fn bar_caption_size(caption: &str, width: u32) -> u32 {
    let n = caption.chars().count().max(1) as f64;
    ((f64::from(width) - 8.0) / (0.56 * n))
        .floor()
        .clamp(9.0, 15.0) as u32
}

/// Maps with more cells than this are drawn as an embedded raster image (one
/// pixel per cell) instead of one SVG rectangle per cell, so that a
/// 1000 x 1000 map stays a few MB.
pub const MAX_VECTOR_CELLS: usize = 10_000;

/// Put a PNG of `na` x `nb` RGB pixels into `svg` at the pixel box (x, y,
/// width, height), just after the plot's background and axes (before the
/// first polyline, so that the sheets stay on top).
fn embed_raster(
    svg: String,
    na: usize,
    nb: usize,
    rgb: &[u8],
    (x, y, w, h): (i32, i32, i32, i32),
) -> Result<String> {
    use base64::Engine as _;
    let png_bytes = encode_rgb_png(na as u32, nb as u32, rgb, false)?;
    let data = base64::engine::general_purpose::STANDARD.encode(&png_bytes);
    let image = format!(
        "<image x=\"{x}\" y=\"{y}\" width=\"{w}\" height=\"{h}\" preserveAspectRatio=\"none\" style=\"image-rendering:pixelated\" href=\"data:image/png;base64,{data}\"/>\n"
    );
    let at = svg
        .find("<polyline")
        .or_else(|| svg.rfind("</svg>"))
        .unwrap_or(svg.len());
    let mut out = String::with_capacity(svg.len() + image.len());
    out.push_str(&svg[..at]);
    out.push_str(&image);
    out.push_str(&svg[at..]);
    Ok(out)
}

/// `rgb` (8-bit RGB, row by row from the top) as a PNG of `width` x
/// `height`; `best`: the strongest compression with the Paeth filter (for
/// files), else the encoder's defaults (for small embedded images).
pub(crate) fn encode_rgb_png(width: u32, height: u32, rgb: &[u8], best: bool) -> Result<Vec<u8>> {
    let fail = |e: png::EncodingError| Error::Invalid(format!("PNG: {e}"));
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        if best {
            enc.set_compression(png::Compression::Best);
            enc.set_filter(png::FilterType::Paeth);
        }
        let mut writer = enc.write_header().map_err(fail)?;
        writer.write_image_data(rgb).map_err(fail)?;
    }
    Ok(bytes)
}

/// The reference's figure of the small-theta solution: the constant-omega
/// lines x(z) (left) and the same curves on log-log axes with the power
/// 1/(1+q) as a dashed line (right). `full` adds the level curves of the full
/// `eq:full` solution, dotted, where given.
pub fn small_theta_figure_svg(
    q: f64,
    height: f64,
    curves: &[crate::studies::small_theta::LevelCurve],
    full: &[Vec<[f64; 2]>],
) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1100, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let root = root
            .titled(
                &format!("constant-omega lines of the small-theta solution eq:res, q = {q} (mu = mu0 (1 - q theta^2/2))"),
                ("sans-serif", 19),
            )
            .map_err(plot_err)?;
        let (left, right) = root.split_horizontally(560);
        let xmax = curves
            .iter()
            .flat_map(|c| c.points.iter().map(|p| p[0].abs()))
            .fold(0.0f64, f64::max)
            .max(1e-9)
            * 1.05;
        let mut ch = ChartBuilder::on(&left)
            .margin(14)
            .x_label_area_size(45)
            .y_label_area_size(55)
            .caption(
                "x(z): sheets (lines), full eq:full (dotted)",
                ("sans-serif", 15),
            )
            .build_cartesian_2d(-xmax..xmax, 0.0..height)
            .map_err(plot_err)?;
        ch.configure_mesh()
            .x_desc("x (distance from the centre plane)")
            .y_desc("z")
            .label_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(plot_err)?;
        for c in curves {
            ch.draw_series(LineSeries::new(
                c.points.iter().map(|p| (p[0], p[1])),
                BLUE.stroke_width(2),
            ))
            .map_err(plot_err)?;
        }
        for f in full {
            ch.draw_series(
                f.iter()
                    .step_by(12)
                    .map(|p| Circle::new((p[0], p[1]), 3, RED.filled())),
            )
            .map_err(plot_err)?;
        }
        // Right: log-log of |x| against z for the x > 0 curves, and the power 1/(1+q).
        let pos: Vec<&crate::studies::small_theta::LevelCurve> =
            curves.iter().filter(|c| c.start[0] > 0.0).collect();
        let pts: Vec<(f64, f64)> = pos
            .iter()
            .flat_map(|c| {
                c.points
                    .iter()
                    .filter(|p| p[0] > 0.0 && p[1] > 0.0)
                    .map(|p| (p[1], p[0]))
            })
            .collect();
        let (zmin, zmax) = pts.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
        let (xmin, xmx) = pts.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
        if pts.is_empty() {
            return Err(Error::Invalid("no level curve to draw".into()));
        }
        let mut lg = ChartBuilder::on(&right)
            .margin(14)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .caption(
                format!("log-log, dashed: z^{:.3} = z^(1/(1+q))", 1.0 / (1.0 + q)),
                ("sans-serif", 15),
            )
            .build_cartesian_2d(
                (zmin..zmax).log_scale(),
                (xmin * 0.8..xmx * 1.25).log_scale(),
            )
            .map_err(plot_err)?;
        lg.configure_mesh()
            .x_desc("z")
            .y_desc("x")
            .label_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(plot_err)?;
        for c in &pos {
            lg.draw_series(LineSeries::new(
                c.points
                    .iter()
                    .filter(|p| p[0] > 0.0 && p[1] > 0.0)
                    .map(|p| (p[1], p[0])),
                BLUE.stroke_width(2),
            ))
            .map_err(plot_err)?;
        }
        // The reference power through the middle curve's lowest point, dashed.
        if let Some(mid) = pos.get(pos.len() / 2)
            && let Some(p0) = mid.points.iter().find(|p| p[0] > 0.0 && p[1] > 0.0)
        {
            let a = 1.0 / (1.0 + q);
            let n = 60;
            let line: Vec<(f64, f64)> = (0..=n)
                .map(|i| {
                    let z = zmin * (zmax / zmin).powf(i as f64 / n as f64);
                    (z, p0[0] * (z / p0[1]).powf(a) * 0.7)
                })
                .collect();
            for seg in line.chunks(2) {
                if seg.len() == 2 {
                    lg.draw_series(LineSeries::new(seg.to_vec(), BLACK.stroke_width(2)))
                        .map_err(plot_err)?;
                }
            }
        }
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// One height of an Unger sweep for [`unger_branches_svg`]: H/Rs, the open
/// band's R_c/Rs, the dome's apex z_a/Rs (where they exist), and whether the
/// dome is selected.
pub type SweepRow = (f64, Option<f64>, Option<f64>, bool);

/// Unger's two branches against the filling height: R_c/Rs of the open band
/// (filled where the torque selects it, open circles where it is
/// metastable), the dome's apex z_a/Rs, Fenistein's law 1 - (H/Rs)^(5/2),
/// and the transition height as a vertical line.
pub fn unger_branches_svg(
    rows: &[SweepRow],
    transition: Option<f64>,
    open_limit: Option<f64>,
) -> Result<String> {
    if rows.is_empty() {
        return Err(Error::Invalid("no heights to draw".into()));
    }
    let hmin = rows.iter().map(|r| r.0).fold(f64::INFINITY, f64::min);
    let hmax = rows
        .iter()
        .map(|r| r.0)
        .fold(0.0f64, f64::max)
        .max(hmin + 1e-6);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut ch = ChartBuilder::on(&root)
            .caption(
                "Unger's minimum-torque shear surface (eq:26): open band and dome",
                ("sans-serif", 20),
            )
            .margin(14)
            .x_label_area_size(50)
            .y_label_area_size(60)
            .build_cartesian_2d(hmin..hmax, 0.0..1.05)
            .map_err(plot_err)?;
        ch.configure_mesh()
            .x_desc("H/Rs")
            .y_desc("R_c/Rs (open band), z_a/Rs (dome apex)")
            .label_style(("sans-serif", 16))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(plot_err)?;
        let n = 200;
        ch.draw_series(LineSeries::new(
            (0..=n).map(|i| {
                let h = hmin + (hmax - hmin) * i as f64 / n as f64;
                (h, 1.0 - h.powf(2.5))
            }),
            BLACK.stroke_width(2),
        ))
        .map_err(plot_err)?
        .label("Fenistein's law 1 - (H/Rs)^(5/2)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        ch.draw_series(rows.iter().filter_map(|r| {
            r.1.filter(|_| !r.3)
                .map(|rc| Circle::new((r.0, rc), 5, BLUE.filled()))
        }))
        .map_err(plot_err)?
        .label("open band R_c/Rs (selected)")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, BLUE.filled()));
        ch.draw_series(rows.iter().filter_map(|r| {
            r.1.filter(|_| r.3)
                .map(|rc| Circle::new((r.0, rc), 5, BLUE.stroke_width(2)))
        }))
        .map_err(plot_err)?
        .label("open band R_c/Rs (metastable)")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, BLUE.stroke_width(2)));
        ch.draw_series(rows.iter().filter_map(|r| {
            r.2.filter(|_| r.3)
                .map(|za| TriangleMarker::new((r.0, za), 7, RED.filled()))
        }))
        .map_err(plot_err)?
        .label("dome apex z_a/Rs (selected)")
        .legend(|(x, y)| TriangleMarker::new((x + 10, y), 7, RED.filled()));
        ch.draw_series(rows.iter().filter_map(|r| {
            r.2.filter(|_| !r.3)
                .map(|za| Cross::new((r.0, za), 6, RED.stroke_width(2)))
        }))
        .map_err(plot_err)?
        .label("dome apex z_a/Rs (not selected)")
        .legend(|(x, y)| Cross::new((x + 10, y), 6, RED.stroke_width(2)));
        if let Some(t) = transition.filter(|t| *t >= hmin && *t <= hmax) {
            ch.draw_series(LineSeries::new(
                vec![(t, 0.0), (t, 1.05)],
                RGBColor(120, 120, 120).stroke_width(2),
            ))
            .map_err(plot_err)?
            .label(format!("transition H/Rs = {t:.6}"))
            .legend(|(x, y)| {
                PathElement::new(
                    vec![(x, y), (x + 20, y)],
                    RGBColor(120, 120, 120).stroke_width(2),
                )
            });
        }
        if let Some(l) = open_limit.filter(|l| *l >= hmin && *l <= hmax) {
            ch.draw_series(LineSeries::new(
                vec![(l, 0.0), (l, 1.05)],
                RGBColor(200, 160, 60).stroke_width(1),
            ))
            .map_err(plot_err)?
            .label(format!("open band's limit H/Rs = {l:.6}"))
            .legend(|(x, y)| {
                PathElement::new(
                    vec![(x, y), (x + 20, y)],
                    RGBColor(200, 160, 60).stroke_width(1),
                )
            });
        }
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .position(SeriesLabelPosition::LowerLeft)
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// The figure of `measure`: mu(theta) and nu(theta) per bin with their
/// standard errors (one standard error up and down), the measured points
/// faintly behind them, and a fitted law when there is one (`law`: theta
/// to mu).
pub fn measure_svg(
    r: &crate::studies::measure::MeasureReport,
    law: Option<(&str, &dyn Fn(f64) -> f64)>,
) -> Result<String> {
    if r.bins.is_empty() {
        return Err(Error::Invalid("no bins to draw".into()));
    }
    let pts: Vec<&crate::studies::measure::MeasuredPoint> =
        r.points.iter().filter_map(|p| p.outcome.values()).collect();
    let tmin = r
        .bins
        .iter()
        .map(|b| b.theta_range[0])
        .fold(f64::INFINITY, f64::min);
    let tmax = r
        .bins
        .iter()
        .map(|b| b.theta_range[1])
        .fold(f64::NEG_INFINITY, f64::max);
    let pad = 0.03 * (tmax - tmin).max(1e-9);
    let (t0, t1) = (tmin - pad, tmax + pad);
    let range = |f: &dyn Fn(&crate::studies::measure::Bin) -> (f64, f64)| {
        let (lo, hi) = r
            .bins
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                let (v, s) = f(x);
                (a.min(v - 4.0 * s), b.max(v + 4.0 * s))
            });
        let span = (hi - lo).max(1e-6);
        (lo - 0.4 * span, hi + 0.4 * span)
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1100, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (left, right) = root.split_horizontally(550);
        type Get = fn(&crate::studies::measure::Bin) -> (f64, f64);
        type Point = fn(&crate::studies::measure::MeasuredPoint) -> f64;
        let panels: [(&str, &str, Get, Point, _); 2] = [
            (
                "mu = s23/s33 (tau / P) per theta bin, +/- 1 standard error",
                "mu",
                |b| (b.mu, b.mu_std),
                |p| p.mu,
                &left,
            ),
            (
                "nu = s11/s33 (P' / P) per theta bin, +/- 1 standard error",
                "nu",
                |b| (b.nu, b.nu_std),
                |p| p.nu,
                &right,
            ),
        ];
        for (k, (title, name, get, point, area)) in panels.into_iter().enumerate() {
            let (y0, y1) = range(&get);
            let mut ch = ChartBuilder::on(area)
                .caption(title, ("sans-serif", 15))
                .margin(12)
                .x_label_area_size(45)
                .y_label_area_size(60)
                .build_cartesian_2d(t0..t1, y0..y1)
                .map_err(plot_err)?;
            ch.configure_mesh()
                .x_desc("theta (rad)")
                .y_desc(name)
                .label_style(("sans-serif", 14))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(plot_err)?;
            ch.draw_series(
                pts.iter()
                    .filter(|p| (y0..=y1).contains(&point(p)))
                    .map(|p| Circle::new((p.theta, point(p)), 1, RGBColor(190, 190, 210).filled())),
            )
            .map_err(plot_err)?
            .label("measured points")
            .legend(|(x, y)| Circle::new((x + 10, y), 2, RGBColor(190, 190, 210).filled()));
            ch.draw_series(r.bins.iter().map(|b| {
                let (v, s) = get(b);
                plotters::element::ErrorBar::new_vertical(
                    b.theta,
                    v - s,
                    v,
                    v + s,
                    BLUE.filled(),
                    8,
                )
            }))
            .map_err(plot_err)?
            .label(format!("bin mean ({} bins)", r.bins.len()))
            .legend(|(x, y)| Circle::new((x + 10, y), 4, BLUE.filled()));
            ch.draw_series(
                r.bins
                    .iter()
                    .map(|b| Circle::new((b.theta, get(b).0), 3, BLUE.filled())),
            )
            .map_err(plot_err)?;
            if let (0, Some((formula, f))) = (k, law.as_ref()) {
                let n = 200;
                ch.draw_series(LineSeries::new(
                    (0..=n).map(|i| {
                        let t = tmin + (tmax - tmin) * i as f64 / n as f64;
                        (t, f(t))
                    }),
                    RED.stroke_width(2),
                ))
                .map_err(plot_err)?
                .label(format!("fitted {formula}"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
            }
            ch.configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .position(SeriesLabelPosition::LowerLeft)
                .draw()
                .map_err(plot_err)?;
        }
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// The map of one departure from `eq:stressr` over the grid, in units of
/// its standard deviation (`component`: 0 s12/P, 1 s13/P, 2 (s22 -
/// s33)/P), with the measured sheets drawn over it and the nodes where the
/// frame is undefined crossed.
pub fn departure_map_svg(
    r: &crate::studies::measure::MeasureReport,
    grid: &Grid,
    sheets: &[Vec<[f64; 2]>],
    component: usize,
) -> Result<String> {
    let names = ["s12/P", "s13/P", "(s22 - s33)/P"];
    let cells: Vec<([f64; 2], Option<f64>, bool)> = r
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
    let title = format!(
        "departure from eq:stressr: {} over its standard deviation; x = frame undefined",
        names[component]
    );
    cell_map_svg(
        r.geometry.coordinate_names(),
        grid,
        &cells,
        sheets,
        &title,
        &format!("{} / std", names[component]),
        Scale::Signed,
    )
}

/// The map of |div sigma - F| of the measured stress per node (log scale),
/// with the measured sheets; nodes where the stress fit is not trusted
/// (near the data's edge) crossed.
pub fn measured_balance_svg(
    r: &crate::studies::measure::MeasureReport,
    grid: &Grid,
    sheets: &[Vec<[f64; 2]>],
) -> Result<String> {
    let cells: Vec<([f64; 2], Option<f64>, bool)> = r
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
    cell_map_svg(
        r.geometry.coordinate_names(),
        grid,
        &cells,
        sheets,
        "balance of the measured stress: |div sigma - F| from the smoothed components; x = near the data's edge",
        "log10 |div sigma - F|",
        Scale::Log,
    )
}
