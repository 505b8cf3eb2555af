//! Raster figures of runs, drawn with plotters into an RGB buffer and encoded by the `png`
//! crate: line [`Chart`]s (linear or logarithmic axes, theory and reference overlays, legend,
//! markers), particle [`Snapshot`]s coloured by pressure with a colour bar, and the
//! [`PressureMap`] of a body's outline over time. Text is set in
//! DejaVu Sans, shipped in `assets/fonts/` (its licence beside it) and compiled in, so no
//! system font library is needed.
//!
//! [`plot_run`] reads an output directory (`series.csv`, `summary.json`, `case.toml`,
//! `frames/`) and writes its plots into `plots/`; [`compare`] overlays one column of several
//! runs.

mod chart;
mod figures;
mod map;
mod profiles;
mod scale;
mod snapshot;

pub use crate::post::compare::{CompareOptions, compare, compare_chart};
pub use crate::post::data::{Cloud, Region, Run, Table, read_pvd};
pub use chart::{CHART_HEIGHT, CHART_WIDTH, Chart, LINE_WIDTH, Line, LineStyle, Marker};
pub use figures::{
    Figure, PlotOptions, plot_run, plot_run_with, quantity, run_charts, run_figures, run_snapshots,
};
pub use map::PressureMap;
pub use scale::{Axes, Axis, Rect, Scale, format_tick, log_mantissas};
pub use snapshot::{SNAPSHOT_WIDTH, Snapshot};

use plotters::backend::BitMapBackend;
use plotters::coord::Shift;
use plotters::drawing::{DrawingArea, DrawingAreaErrorKind, IntoDrawingArea};
use plotters::style::{FontStyle, IntoFont, RGBColor, TextStyle};
use std::fs;
use std::path::Path;
use std::sync::Once;

// ---------------------------------------------------------------------------------------------
// Colours
// ---------------------------------------------------------------------------------------------

/// A colour: red, green, blue.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// The colour a fraction `t` (0..1) of the way from `self` to `other`.
    pub fn lerp(self, other: Rgb, t: f64) -> Rgb {
        let t = t.clamp(0.0, 1.0);
        let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * t).round() as u8;
        Rgb(
            mix(self.0, other.0),
            mix(self.1, other.1),
            mix(self.2, other.2),
        )
    }
}

/// Background.
pub const WHITE: Rgb = Rgb(255, 255, 255);
/// Axes, text and free-surface particles.
pub const BLACK: Rgb = Rgb(0, 0, 0);
/// Wall particles of a body in snapshots.
pub const GREY: Rgb = Rgb(110, 110, 110);
/// Dummy particles of a body in snapshots.
pub const BODY_DUMMY: Rgb = Rgb(165, 165, 165);
/// Tank wall and dummy particles in snapshots.
pub const TANK: Rgb = Rgb(205, 205, 205);
/// Grid lines.
pub const GRID: Rgb = Rgb(228, 228, 228);
/// Vertical marker lines (e.g. the entry time).
pub const MARKER: Rgb = Rgb(120, 120, 120);

/// Colours given to the lines of a chart, in order.
pub const PALETTE: [Rgb; 8] = [
    Rgb(28, 99, 178),
    Rgb(214, 78, 28),
    Rgb(36, 148, 72),
    Rgb(148, 58, 168),
    Rgb(222, 158, 0),
    Rgb(18, 160, 196),
    Rgb(186, 38, 92),
    Rgb(120, 90, 40),
];

/// Control points of [`colormap`]: dark violet, blue, teal, green, yellow, with lightness
/// rising steadily so that the ramp reads in grey as well.
const RAMP: [Rgb; 5] = [
    Rgb(46, 16, 86),
    Rgb(50, 86, 146),
    Rgb(28, 146, 138),
    Rgb(104, 196, 86),
    Rgb(246, 226, 44),
];

/// The perceptual colour map used for pressure: `t` in 0..1 (clamped) from dark violet to
/// yellow, linear between five control points.
pub fn colormap(t: f64) -> Rgb {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = t * (RAMP.len() - 1) as f64;
    let k = (s.floor() as usize).min(RAMP.len() - 2);
    RAMP[k].lerp(RAMP[k + 1], s - k as f64)
}

impl From<Rgb> for RGBColor {
    fn from(c: Rgb) -> RGBColor {
        RGBColor(c.0, c.1, c.2)
    }
}

// ---------------------------------------------------------------------------------------------
// Text
// ---------------------------------------------------------------------------------------------

/// The font file of every text of the figures.
const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
/// The family name the font is registered under (plotters' default family).
const FAMILY: &str = "sans-serif";
/// Size of labels, ticks and legend text in pixels.
pub const TEXT_SIZE: f64 = 16.0;
/// Size of chart titles in pixels.
pub const TITLE_SIZE: f64 = 22.0;

/// Registers [`FONT`] with plotters, once; drawing text reports a missing font if this failed.
fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are compiled in and parsed by the tests; a failure shows as a font error
        // when text is drawn.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// The text style of `size` pixels in colour `c`.
fn text_style(size: f64, c: Rgb) -> TextStyle<'static> {
    register_font();
    (FAMILY, size).into_font().color(&RGBColor::from(c))
}

/// Width of `s` set at `size` pixels (estimated from the size if the font cannot measure it).
fn text_width(s: &str, size: f64) -> i64 {
    register_font();
    (FAMILY, size)
        .into_font()
        .box_size(s)
        .map_or((0.6 * size * s.chars().count() as f64) as i64, |b| {
            b.0 as i64
        })
}

// ---------------------------------------------------------------------------------------------
// Images
// ---------------------------------------------------------------------------------------------

/// A drawn figure: RGB pixels, rows from the top, or the error that stopped the drawing.
#[derive(Clone, Debug)]
pub struct Image {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
    error: Option<String>,
}

/// The drawing area plotters draws a figure on.
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
/// What a failed plotters call returns.
pub type DrawError<'a> =
    DrawingAreaErrorKind<<BitMapBackend<'a> as plotters::prelude::DrawingBackend>::ErrorType>;

impl Image {
    /// A `width` × `height` image filled with `background`, then drawn on by `draw`. A drawing
    /// error is kept and reported by [`Image::to_png`] and [`Image::save`].
    pub fn draw(
        width: usize,
        height: usize,
        background: Rgb,
        draw: impl for<'b> FnOnce(&Area<'b>) -> Result<(), DrawError<'b>>,
    ) -> Image {
        let mut rgb = [background.0, background.1, background.2].repeat(width * height);
        let error = {
            let root = BitMapBackend::with_buffer(&mut rgb, (width as u32, height as u32))
                .into_drawing_area();
            let result = draw(&root).and_then(|()| root.present());
            result.err().map(|e| format!("drawing failed: {e}"))
        };
        Image {
            width,
            height,
            rgb,
            error,
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The pixels, RGB, rows from the top.
    pub fn rgb(&self) -> &[u8] {
        &self.rgb
    }

    /// The colour at pixel (`x`, `y`), if inside.
    pub fn get(&self, x: i64, y: i64) -> Option<Rgb> {
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            return None;
        }
        let k = 3 * (y as usize * self.width + x as usize);
        Some(Rgb(self.rgb[k], self.rgb[k + 1], self.rgb[k + 2]))
    }

    /// The image as an 8-bit RGB PNG file, compressed by the `png` crate with adaptive row
    /// filters.
    pub fn to_png(&self) -> Result<Vec<u8>, String> {
        if let Some(e) = &self.error {
            return Err(e.clone());
        }
        let mut out = Vec::new();
        let mut enc = png::Encoder::new(&mut out, self.width as u32, self.height as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Best);
        enc.set_filter(png::FilterType::Paeth);
        enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        let mut w = enc.write_header().map_err(|e| format!("PNG: {e}"))?;
        w.write_image_data(&self.rgb)
            .map_err(|e| format!("PNG: {e}"))?;
        w.finish().map_err(|e| format!("PNG: {e}"))?;
        Ok(out)
    }

    /// Writes the image as a PNG file.
    pub fn save(&self, path: &Path) -> Result<(), String> {
        let png = self
            .to_png()
            .map_err(|e| format!("{}: {e}", path.display()))?;
        fs::write(path, png).map_err(|e| format!("cannot write {}: {e}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colormap_rises_in_lightness() {
        let lum = |c: Rgb| 0.3 * c.0 as f64 + 0.59 * c.1 as f64 + 0.11 * c.2 as f64;
        let l: Vec<f64> = (0..=20).map(|k| lum(colormap(k as f64 / 20.0))).collect();
        assert!(l.windows(2).all(|w| w[1] > w[0]));
        assert_eq!(colormap(-1.0), RAMP[0]);
        assert_eq!(colormap(2.0), RAMP[4]);
    }

    #[test]
    fn the_shipped_font_measures_text() {
        let w = text_width("velocity", TEXT_SIZE);
        assert!(w > 40 && w < 100, "{w}");
        assert!(text_width("velocity after entry", TEXT_SIZE) > 2 * w);
    }
}
