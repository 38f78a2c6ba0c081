//! The speed-against-accuracy chart.

use crate::error::{Error, Result};
use plotters::prelude::*;

/// A labelled point of the chart: (nanoseconds per point, max relative error).
pub struct Marker {
    /// Legend label.
    pub label: String,
    /// ns per point.
    pub ns: f64,
    /// Error.
    pub err: f64,
}

fn err<E: std::fmt::Display>(e: E) -> Error {
    Error::Invalid(format!("drawing the chart failed: {e}"))
}

/// Error (log) against time per point (log): one marker per method, the FD
/// step sweep as a line labelled with h.
pub fn chart_svg(
    title: &str,
    markers: &[Marker],
    fd: &[(f64, f64, f64)],
    floor: f64,
) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let clamp = |e: f64| e.max(floor);
        let xs: Vec<f64> = markers
            .iter()
            .map(|m| m.ns)
            .chain(fd.iter().map(|f| f.1))
            .collect();
        let ys: Vec<f64> = markers
            .iter()
            .map(|m| clamp(m.err))
            .chain(fd.iter().map(|f| clamp(f.2)))
            .collect();
        if xs.is_empty() {
            return Err(Error::Invalid("nothing to chart".into()));
        }
        let (x0, x1) = xs
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(*x), b.max(*x)));
        let (y0, y1) = ys
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), y| (a.min(*y), b.max(*y)));
        let mut ch = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(
                (x0 / 2.0..x1 * 2.0).log_scale(),
                (y0 / 10.0..y1 * 10.0).log_scale(),
            )
            .map_err(err)?;
        ch.configure_mesh()
            .x_labels(6)
            .y_labels(12)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .x_desc("time per point (ns, log)")
            .y_desc("max relative error vs double-double reference (log)")
            .label_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        if !fd.is_empty() {
            ch.draw_series(LineSeries::new(
                fd.iter().map(|f| (f.1, clamp(f.2))),
                RGBColor(200, 80, 0).stroke_width(2),
            ))
            .map_err(err)?
            .label("central finite differences, step h (shear zone |u| < 2)")
            .legend(|(x, y)| {
                PathElement::new(
                    vec![(x, y), (x + 20, y)],
                    RGBColor(200, 80, 0).stroke_width(2),
                )
            });
            for (h, ns, e) in fd {
                ch.draw_series(std::iter::once(Circle::new(
                    (*ns, clamp(*e)),
                    3,
                    RGBColor(200, 80, 0).filled(),
                )))
                .map_err(err)?;
                ch.draw_series(std::iter::once(Text::new(
                    format!("h={h:.0e}"),
                    (*ns * 1.03, clamp(*e) * 1.6),
                    ("sans-serif", 11),
                )))
                .map_err(err)?;
            }
        }
        let palette = [
            BLUE,
            RED,
            GREEN,
            MAGENTA,
            CYAN,
            BLACK,
            RGBColor(120, 60, 160),
            RGBColor(90, 90, 90),
        ];
        for (m, col) in markers.iter().zip(palette.iter().cycle()) {
            let c = *col;
            ch.draw_series(std::iter::once(Circle::new(
                (m.ns, clamp(m.err)),
                7,
                c.filled(),
            )))
            .map_err(err)?
            .label(m.label.clone())
            .legend(move |(x, y)| Circle::new((x + 10, y), 6, c.filled()));
        }
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}
