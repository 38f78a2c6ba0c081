//! Figures, drawn as SVG with `plotters`: maps of one value per grid cell
//! ([`map`], and each command's map in [`maps`]), curves and points
//! ([`curves`]), the erfc model ([`erfc`]), and legends below the data
//! ([`legend`]).

mod curves;
mod erfc;
pub mod legend;
pub mod map;
mod maps;

pub use curves::{
    measure_svg, rc_of_height_svg, small_theta_figure_svg, unger_branches_svg, SweepRow,
};
pub use erfc::erfc_model_svg;
pub use map::{Cell, MapPanel, Sheet};
pub use maps::{departure_map_svg, fit_map_svg, measured_balance_svg, residual_map_svg};

use crate::error::{Error, Result};
use plotters::prelude::*;

fn plot_err<E: std::fmt::Display>(e: E) -> Error {
    Error::Invalid(format!("drawing the SVG failed: {e}"))
}

/// An axis label: the coordinate's name, with its unit in brackets when
/// one was named (`r [mm]`).
pub fn axis_label(name: &str, unit: Option<&str>) -> String {
    match unit {
        Some(u) => format!("{name} [{u}]"),
        None => name.to_string(),
    }
}

/// How a cell map's values are coloured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scale {
    /// log10 of the value, over at most 12 decades below the largest.
    Log,
    /// The value itself, from the smallest to the largest.
    Linear,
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

/// A raster of one pixel per cell that replaces a large map's cells.
pub(crate) struct Raster {
    /// Pixels across and down.
    pub size: (usize, usize),
    /// 8-bit RGB, row by row from the top.
    pub rgb: Vec<u8>,
    /// The pixel box (x, y, width, height) it fills.
    pub at: (i32, i32, i32, i32),
}

/// Put each raster into `svg` as a PNG image just after the plots'
/// backgrounds and axes (before the first polyline, so that the sheets and
/// crosses stay on top).
fn embed_rasters(svg: String, rasters: &[Raster]) -> Result<String> {
    use base64::Engine as _;
    if rasters.is_empty() {
        return Ok(svg);
    }
    let mut images = String::new();
    for r in rasters {
        let (na, nb) = r.size;
        let (x, y, w, h) = r.at;
        let png_bytes = encode_rgb_png(na as u32, nb as u32, &r.rgb, false)?;
        let data = base64::engine::general_purpose::STANDARD.encode(&png_bytes);
        images.push_str(&format!(
            "<image x=\"{x}\" y=\"{y}\" width=\"{w}\" height=\"{h}\" preserveAspectRatio=\"none\" style=\"image-rendering:pixelated\" href=\"data:image/png;base64,{data}\"/>\n"
        ));
    }
    let at = svg
        .find("<polyline")
        .or_else(|| svg.rfind("</svg>"))
        .unwrap_or(svg.len());
    Ok(format!("{}{images}{}", &svg[..at], &svg[at..]))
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
