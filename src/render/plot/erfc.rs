//! The figure of the erfc model (`fit --data-model erfc`): the centre
//! Rc(z) and the width W(z) of each height's profile with their standard
//! errors, the polynomials that smooth them, and Fenistein's law.

use super::legend::{self, Entry, Glyph};
use super::{axis_label, plot_err};
use crate::error::{Error, Result};
use crate::studies::fenistein::{ErfcModel, Polynomial};
use plotters::element::ErrorBar;
use plotters::prelude::*;

/// One panel's quantity: its name, the value and its standard error at a
/// height, and the polynomial that smooths it.
struct Quantity<'a> {
    name: String,
    value: fn(&crate::studies::fenistein::HeightFit) -> (f64, f64),
    smooth: &'a Polynomial,
    sign: f64,
}

/// Rc(z) (left) and |W(z)| (right) with one-standard-error bars per
/// height, the smoothing polynomials with their one-standard-error band,
/// and, in an axisymmetric cell, Fenistein's law Rc = Rs (1 - (z/Rs)^(5/2))
/// with Rs the smoothed Rc at z = 0 (the law is Fenistein's for the
/// surface, Rc(H); drawn against z as a guide to the shape).
pub fn erfc_model_svg(
    m: &ErfcModel,
    axisymmetric: bool,
    length_unit: Option<&str>,
) -> Result<String> {
    if m.heights.is_empty() {
        return Err(Error::Invalid("no height with an erfc fit to draw".into()));
    }
    let z0 = m.heights.iter().map(|f| f.z).fold(f64::INFINITY, f64::min);
    let z1 = m
        .heights
        .iter()
        .map(|f| f.z)
        .fold(f64::NEG_INFINITY, f64::max);
    let pad = 0.04 * (z1 - z0).max(1e-9);
    let zr = (z0 - pad, z1 + pad);
    let h = if axisymmetric { "r" } else { "x" };
    let sign = m.w.at(0.5 * (z0 + z1)).signum();
    let quantities = [
        Quantity {
            name: format!("Rc, the centre ({h} where omega is halfway)"),
            value: |f| (f.rc, f.rc_std),
            smooth: &m.rc,
            sign: 1.0,
        },
        Quantity {
            name: "|W|, the width".to_string(),
            value: |f| (f.w.abs(), f.w_std),
            smooth: &m.w,
            sign: if sign == 0.0 { 1.0 } else { sign },
        },
    ];
    let mut entries: Vec<Entry> = vec![
        (
            Glyph::ErrorBar(BLUE),
            format!(
                "per height, +/- 1 standard error ({} heights)",
                m.heights.len()
            ),
        ),
        (
            Glyph::Line(BLACK, 2),
            "smoothing polynomial, +/- 1 standard error band".into(),
        ),
    ];
    let rs = m.rc.at(0.0);
    let fenistein = axisymmetric && rs > 0.0;
    if fenistein {
        entries.push((
            Glyph::Dashed(RED),
            format!("Fenistein's law Rs (1 - (z/Rs)^(5/2)), Rs = Rc(0) = {rs:.4}"),
        ));
    }
    if !m.skipped.is_empty() {
        entries.push((
            Glyph::Cross(RGBColor(120, 120, 120)),
            format!(
                "{} heights skipped (no zone; at the left edge)",
                m.skipped.len()
            ),
        ));
    }
    let width = 1100;
    let strip = legend::strip_height(&entries, width);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, 560 + strip)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (top, below) = root.split_vertically(560);
        let top = top
            .titled(
                &format!(
                    "erfc model: omega = a + b erfc(({h} - Rc(z))/W(z))/2 per height, RMS {:.3e}",
                    m.rms
                ),
                ("sans-serif", 19),
            )
            .map_err(plot_err)?;
        let (left, right) = top.split_horizontally(width / 2);
        for (k, (q, area)) in quantities.iter().zip([&left, &right]).enumerate() {
            let with_law = fenistein && k == 0;
            draw_quantity(area, q, m, zr, with_law.then_some(rs), length_unit)?;
        }
        legend::draw(&below, &entries)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// One panel: the quantity horizontally, z up.
fn draw_quantity(
    area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    q: &Quantity,
    m: &ErfcModel,
    (z0, z1): (f64, f64),
    rs: Option<f64>,
    unit: Option<&str>,
) -> Result<()> {
    let n = 120;
    let zs: Vec<f64> = (0..=n)
        .map(|i| z0 + (z1 - z0) * i as f64 / n as f64)
        .collect();
    let smooth = |z: f64| q.sign * q.smooth.at(z);
    let band: Vec<(f64, f64, f64)> = zs
        .iter()
        .map(|&z| (z, smooth(z), q.smooth.std_at(z)))
        .collect();
    let law = |rs: f64, z: f64| rs * (1.0 - (z.max(0.0) / rs).powf(2.5));
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for f in &m.heights {
        let (v, e) = (q.value)(f);
        lo = lo.min(v - e);
        hi = hi.max(v + e);
    }
    for &(_, v, e) in &band {
        lo = lo.min(v - e);
        hi = hi.max(v + e);
    }
    if let Some(rs) = rs {
        for &z in &zs {
            lo = lo.min(law(rs, z));
            hi = hi.max(law(rs, z));
        }
    }
    let span = (hi - lo).max(1e-9);
    let mut ch = ChartBuilder::on(area)
        .caption(&q.name, ("sans-serif", 16))
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(lo - 0.05 * span..hi + 0.05 * span, z0..z1)
        .map_err(plot_err)?;
    let name = q.name.split(',').next().unwrap_or("");
    ch.configure_mesh()
        .x_desc(axis_label(name, unit))
        .y_desc(axis_label("z", unit))
        .label_style(("sans-serif", 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(plot_err)?;
    let mut outline: Vec<(f64, f64)> = band.iter().map(|&(z, v, e)| (v - e, z)).collect();
    outline.extend(band.iter().rev().map(|&(z, v, e)| (v + e, z)));
    ch.draw_series(std::iter::once(Polygon::new(
        outline,
        RGBColor(200, 200, 200).mix(0.6).filled(),
    )))
    .map_err(plot_err)?;
    ch.draw_series(LineSeries::new(
        band.iter().map(|&(z, v, _)| (v, z)),
        BLACK.stroke_width(2),
    ))
    .map_err(plot_err)?;
    if let Some(rs) = rs {
        let pts: Vec<(f64, f64)> = zs.iter().map(|&z| (law(rs, z), z)).collect();
        for seg in pts.chunks(3) {
            let seg: Vec<(f64, f64)> = seg.iter().take(2).copied().collect();
            ch.draw_series(LineSeries::new(seg, RED.stroke_width(2)))
                .map_err(plot_err)?;
        }
    }
    ch.draw_series(m.heights.iter().map(|f| {
        let (v, e) = (q.value)(f);
        ErrorBar::new_horizontal(f.z, v - e, v, v + e, BLUE.filled(), 6)
    }))
    .map_err(plot_err)?;
    ch.draw_series(
        m.heights
            .iter()
            .map(|f| Circle::new(((q.value)(f).0, f.z), 3, BLUE.filled())),
    )
    .map_err(plot_err)?;
    // The skipped heights, at the panel's left edge.
    ch.draw_series(
        m.skipped
            .iter()
            .filter(|(z, _)| (z0..=z1).contains(z))
            .map(|(z, _)| {
                Cross::new(
                    (lo - 0.02 * span, *z),
                    4,
                    RGBColor(120, 120, 120).stroke_width(2),
                )
            }),
    )
    .map_err(plot_err)?;
    Ok(())
}
