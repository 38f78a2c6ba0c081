//! Figures of curves and points: the small-theta solution, Unger's
//! branches, and `measure`'s mu(theta) and nu(theta) per bin.

use super::legend::{self, Entry, Glyph};
use super::plot_err;
use crate::error::{Error, Result};
use plotters::prelude::*;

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
        sheets_panel(&left, curves, full, height)?;
        power_panel(&right, curves, q)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// The left panel of [`small_theta_figure_svg`]: the sheets x(z) and the
/// full solution's points.
fn sheets_panel(
    area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    curves: &[crate::studies::small_theta::LevelCurve],
    full: &[Vec<[f64; 2]>],
    height: f64,
) -> Result<()> {
    let xmax = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p[0].abs()))
        .fold(0.0f64, f64::max)
        .max(1e-9)
        * 1.05;
    let mut ch = ChartBuilder::on(area)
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
    Ok(())
}

/// The right panel of [`small_theta_figure_svg`]: log-log of |x| against z
/// for the x > 0 curves, and the power 1/(1+q).
fn power_panel(
    area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    curves: &[crate::studies::small_theta::LevelCurve],
    q: f64,
) -> Result<()> {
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
    let mut lg = ChartBuilder::on(area)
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
    Ok(())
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
    let grey = RGBColor(120, 120, 120);
    let gold = RGBColor(200, 160, 60);
    let mut entries: Vec<Entry> = vec![
        (
            Glyph::Line(BLACK, 2),
            "Fenistein's law 1 - (H/Rs)^(5/2)".into(),
        ),
        (Glyph::Dot(BLUE, 5), "open band R_c/Rs (selected)".into()),
        (Glyph::Ring(BLUE, 5), "open band R_c/Rs (metastable)".into()),
        (Glyph::Triangle(RED), "dome apex z_a/Rs (selected)".into()),
        (Glyph::Cross(RED), "dome apex z_a/Rs (not selected)".into()),
    ];
    let transition = transition.filter(|t| *t >= hmin && *t <= hmax);
    let open_limit = open_limit.filter(|l| *l >= hmin && *l <= hmax);
    if let Some(t) = transition {
        entries.push((Glyph::Line(grey, 2), format!("transition H/Rs = {t:.6}")));
    }
    if let Some(l) = open_limit {
        entries.push((
            Glyph::Line(gold, 1),
            format!("open band's limit H/Rs = {l:.6}"),
        ));
    }
    let strip = legend::strip_height(&entries, 900);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600 + strip)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (plot, below) = root.split_vertically(600);
        legend::draw(&below, &entries)?;
        let mut ch = ChartBuilder::on(&plot)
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
        .map_err(plot_err)?;
        ch.draw_series(rows.iter().filter_map(|r| {
            r.1.filter(|_| !r.3)
                .map(|rc| Circle::new((r.0, rc), 5, BLUE.filled()))
        }))
        .map_err(plot_err)?;
        ch.draw_series(rows.iter().filter_map(|r| {
            r.1.filter(|_| r.3)
                .map(|rc| Circle::new((r.0, rc), 5, BLUE.stroke_width(2)))
        }))
        .map_err(plot_err)?;
        ch.draw_series(rows.iter().filter_map(|r| {
            r.2.filter(|_| r.3)
                .map(|za| TriangleMarker::new((r.0, za), 7, RED.filled()))
        }))
        .map_err(plot_err)?;
        ch.draw_series(rows.iter().filter_map(|r| {
            r.2.filter(|_| !r.3)
                .map(|za| Cross::new((r.0, za), 6, RED.stroke_width(2)))
        }))
        .map_err(plot_err)?;
        if let Some(t) = transition {
            ch.draw_series(LineSeries::new(
                vec![(t, 0.0), (t, 1.05)],
                grey.stroke_width(2),
            ))
            .map_err(plot_err)?;
        }
        if let Some(l) = open_limit {
            ch.draw_series(LineSeries::new(
                vec![(l, 0.0), (l, 1.05)],
                gold.stroke_width(1),
            ))
            .map_err(plot_err)?;
        }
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
    let (tmin, tmax) = theta_span(&r.bins);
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
    let cloud = RGBColor(190, 190, 210);
    let mut entries: Vec<Entry> = vec![
        (Glyph::Dot(cloud, 2), "measured points".into()),
        (
            Glyph::ErrorBar(BLUE),
            format!("bin mean +/- 1 standard error ({} bins)", r.bins.len()),
        ),
    ];
    if let Some((formula, _)) = &law {
        entries.push((Glyph::Line(RED, 2), format!("fitted mu(theta) = {formula}")));
    }
    let strip = legend::strip_height(&entries, 1100);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1100, 520 + strip)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (plot, below) = root.split_vertically(520);
        legend::draw(&below, &entries)?;
        let (left, right) = plot.split_horizontally(550);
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
                    .map(|p| Circle::new((p.theta, point(p)), 1, cloud.filled())),
            )
            .map_err(plot_err)?;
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
            .map_err(plot_err)?;
            ch.draw_series(
                r.bins
                    .iter()
                    .map(|b| Circle::new((b.theta, get(b).0), 3, BLUE.filled())),
            )
            .map_err(plot_err)?;
            if let (0, Some((_, f))) = (k, law.as_ref()) {
                let n = 200;
                ch.draw_series(LineSeries::new(
                    (0..=n).map(|i| {
                        let t = tmin + (tmax - tmin) * i as f64 / n as f64;
                        (t, f(t))
                    }),
                    RED.stroke_width(2),
                ))
                .map_err(plot_err)?;
            }
        }
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// The theta range the bins cover, (smallest, largest).
fn theta_span(bins: &[crate::studies::measure::Bin]) -> (f64, f64) {
    bins.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x.theta_range[0]), b.max(x.theta_range[1]))
        })
}

/// The centre's surface position against the filling height for several
/// laws: 1 - Rc/Rs against H/Rs on log-log axes (a power law is a straight
/// line), each law's curve as (label, [[H/Rs, Rc/Rs], ...]) with the
/// heights where it has no centre left out, beside Fenistein's
/// 1 - Rc/Rs = (H/Rs)^(5/2) (slope 5/2).
pub fn rc_of_height_svg(laws: &[(String, Vec<[f64; 2]>)]) -> Result<String> {
    let pts = laws.iter().flat_map(|l| l.1.iter());
    let hs: Vec<f64> = pts.clone().map(|p| p[0]).filter(|h| *h > 0.0).collect();
    let gaps: Vec<f64> = pts.map(|p| 1.0 - p[1]).filter(|g| *g > 0.0).collect();
    if hs.is_empty() || gaps.is_empty() {
        return Err(Error::Invalid(
            "no law has a centre at any height: nothing to draw".into(),
        ));
    }
    let (h0, h1) = (
        hs.iter().cloned().fold(f64::INFINITY, f64::min),
        hs.iter().cloned().fold(0.0f64, f64::max),
    );
    let fen = |h: f64| h.powf(2.5);
    let g0 = gaps.iter().cloned().fold(fen(h0), f64::min) * 0.8;
    let g1 = gaps.iter().cloned().fold(fen(h1), f64::max) * 1.25;
    let palette = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(23, 190, 207),
    ];
    let mut entries: Vec<Entry> = vec![(
        Glyph::Dashed(BLACK),
        "Fenistein's law 1 - Rc/Rs = (H/Rs)^(5/2)".into(),
    )];
    for (k, (label, _)) in laws.iter().enumerate() {
        entries.push((Glyph::Line(palette[k % palette.len()], 2), label.clone()));
    }
    let strip = legend::strip_height(&entries, 900);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600 + strip)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (plot, below) = root.split_vertically(600);
        legend::draw(&below, &entries)?;
        let mut ch = ChartBuilder::on(&plot)
            .caption(
                "centre of the zone (least torque) at the surface against the filling height",
                ("sans-serif", 20),
            )
            .margin(14)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d((h0 * 0.95..h1 * 1.05).log_scale(), (g0..g1).log_scale())
            .map_err(plot_err)?;
        ch.configure_mesh()
            .x_desc("H/Rs")
            .y_desc("1 - Rc/Rs")
            .x_label_formatter(&|v| format!("{v:.2}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .label_style(("sans-serif", 16))
            .light_line_style(RGBColor(245, 245, 245))
            .draw()
            .map_err(plot_err)?;
        let n = 100;
        let fen_line = (0..=n).map(|i| {
            let h = h0 * (h1 / h0).powf(i as f64 / n as f64);
            (h, fen(h))
        });
        ch.draw_series(DashedLineSeries::new(fen_line, 8, 5, BLACK.stroke_width(2)))
            .map_err(plot_err)?;
        for (k, (_, curve)) in laws.iter().enumerate() {
            let c = palette[k % palette.len()];
            let line: Vec<(f64, f64)> = curve
                .iter()
                .filter(|p| p[1] < 1.0)
                .map(|p| (p[0], 1.0 - p[1]))
                .collect();
            ch.draw_series(LineSeries::new(line.clone(), c.stroke_width(2)))
                .map_err(plot_err)?;
            ch.draw_series(line.iter().map(|p| Circle::new(*p, 3, c.filled())))
                .map_err(plot_err)?;
        }
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}
