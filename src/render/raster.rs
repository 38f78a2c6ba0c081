//! PNG figures: an SVG figure rasterised by `resvg` (text set in the
//! system's fonts, found through fontconfig), at twice the SVG's size in
//! pixels so that labels stay sharp on slides and in notebooks.

use crate::error::{Error, Result};

/// Pixels per SVG unit.
pub const SCALE: f32 = 2.0;

/// Sans-serif families tried, in order, for the figures' `sans-serif`.
const SANS_FAMILIES: [&str; 6] = [
    "DejaVu Sans",
    "Liberation Sans",
    "Arial",
    "Helvetica",
    "Noto Sans",
    "FreeSans",
];

/// A rasterised figure.
#[derive(Clone, Debug)]
pub struct Png {
    /// The encoded PNG.
    pub bytes: Vec<u8>,
    /// Width and height in pixels.
    pub size: [u32; 2],
    /// Whether any font was found for the text (without one the figure
    /// has no labels).
    pub has_fonts: bool,
}

/// `svg` as a PNG of [`SCALE`] pixels per SVG unit, on white.
pub fn svg_to_png(svg: &str) -> Result<Png> {
    let fail = |what: &str, e: String| Error::Invalid(format!("rendering the PNG: {what}: {e}"));
    let mut opt = usvg::Options::default();
    let db = opt.fontdb_mut();
    db.load_system_fonts();
    // The figures ask for the generic `sans-serif`, which fontdb maps to
    // Arial unless told: map it to the first sans family installed.
    let installed = |name: &str| {
        db.faces()
            .any(|f| f.families.iter().any(|(family, _)| family == name))
    };
    let sans = SANS_FAMILIES.iter().find(|name| installed(name)).copied();
    let fallback = db
        .faces()
        .next()
        .and_then(|f| f.families.first().map(|(n, _)| n.clone()));
    if let Some(name) = sans.map(str::to_string).or(fallback) {
        db.set_sans_serif_family(name);
    }
    let has_fonts = !db.is_empty();
    let tree = usvg::Tree::from_str(svg, &opt).map_err(|e| fail("the SVG", e.to_string()))?;
    let size = tree.size();
    let [w, h] = [size.width(), size.height()].map(|v| (v * SCALE).ceil() as u32);
    let mut pixmap = tiny_skia::Pixmap::new(w, h)
        .ok_or_else(|| fail("the size", format!("{w} x {h} pixels")))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(SCALE, SCALE),
        &mut pixmap.as_mut(),
    );
    // Opaque on white, so RGB is the whole image: a quarter smaller than
    // RGBA before compression.
    let rgb: Vec<u8> = pixmap
        .data()
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    let bytes = crate::render::plot::encode_rgb_png(w, h, &rgb, true)?;
    Ok(Png {
        bytes,
        size: [w, h],
        has_fonts,
    })
}
