//! Legends drawn in a strip of their own, below the data, so that no entry
//! covers a point, a cell or a curve.

use super::plot_err;
use crate::error::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// How a legend entry's series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Glyph {
    /// A line of the colour and width.
    Line(RGBColor, u32),
    /// A dashed line of the colour.
    Dashed(RGBColor),
    /// A cross of the colour (cells undefined or masked, dome apexes).
    Cross(RGBColor),
    /// A filled circle of the colour and radius.
    Dot(RGBColor, i32),
    /// An open circle of the colour and radius.
    Ring(RGBColor, i32),
    /// A filled triangle of the colour.
    Triangle(RGBColor),
    /// A vertical error bar with its centre dot.
    ErrorBar(RGBColor),
}

/// One entry: the glyph and its text.
pub type Entry = (Glyph, String);

const FONT: u32 = 14;
const ROW: i32 = 22;
const GLYPH: i32 = 26;
const GAP: i32 = 22;

/// The width in pixels of an entry (glyph, text and the gap after it).
fn entry_width(text: &str) -> i32 {
    GLYPH + (0.56 * FONT as f64 * text.chars().count() as f64).ceil() as i32 + GAP
}

/// The rows of entries laid out left to right within `width` pixels.
fn rows(entries: &[Entry], width: i32) -> Vec<Vec<&Entry>> {
    let mut out: Vec<Vec<&Entry>> = Vec::new();
    let mut used = width;
    for e in entries {
        let w = entry_width(&e.1);
        if used + w > width - 12 && !out.last().is_some_and(|r| r.is_empty()) {
            out.push(Vec::new());
            used = 0;
        }
        if let Some(r) = out.last_mut() {
            r.push(e);
        }
        used += w;
    }
    out
}

/// The height in pixels of the strip that holds `entries` in `width`
/// pixels (0 without entries).
pub fn strip_height(entries: &[Entry], width: u32) -> u32 {
    match rows(entries, width as i32).len() {
        0 => 0,
        n => (n as i32 * ROW + 10) as u32,
    }
}

/// Draw the entries in their strip `area` (as tall as [`strip_height`]).
pub fn draw(area: &DrawingArea<SVGBackend, Shift>, entries: &[Entry]) -> Result<()> {
    let (width, _) = area.dim_in_pixel();
    let text = ("sans-serif", FONT)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (k, row) in rows(entries, width as i32).iter().enumerate() {
        let y = 5 + ROW / 2 + k as i32 * ROW;
        let mut x = 12;
        for (glyph, label) in row {
            draw_glyph(area, *glyph, (x, y))?;
            area.draw(&Text::new(label.as_str(), (x + GLYPH, y), text.clone()))
                .map_err(plot_err)?;
            x += entry_width(label);
        }
    }
    Ok(())
}

fn draw_glyph(area: &DrawingArea<SVGBackend, Shift>, g: Glyph, (x, y): (i32, i32)) -> Result<()> {
    let c = (x + 10, y);
    let line = |colour: RGBColor, w: u32| {
        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(w))
    };
    match g {
        Glyph::Line(colour, w) => area.draw(&line(colour, w)),
        Glyph::Dashed(colour) => {
            area.draw(&PathElement::new(
                vec![(x, y), (x + 7, y)],
                colour.stroke_width(2),
            ))
            .map_err(plot_err)?;
            area.draw(&PathElement::new(
                vec![(x + 13, y), (x + 20, y)],
                colour.stroke_width(2),
            ))
        }
        Glyph::Cross(colour) => area.draw(&Cross::new(c, 4, colour.stroke_width(2))),
        Glyph::Dot(colour, r) => area.draw(&Circle::new(c, r, colour.filled())),
        Glyph::Ring(colour, r) => area.draw(&Circle::new(c, r, colour.stroke_width(2))),
        Glyph::Triangle(colour) => area.draw(&TriangleMarker::new(c, 7, colour.filled())),
        Glyph::ErrorBar(colour) => {
            area.draw(&PathElement::new(
                vec![(x + 10, y - 7), (x + 10, y + 7)],
                colour.stroke_width(1),
            ))
            .map_err(plot_err)?;
            area.draw(&Circle::new(c, 3, colour.filled()))
        }
    }
    .map_err(plot_err)
}
