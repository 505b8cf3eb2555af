//! Particle snapshots: the particles of one frame in a region, coloured by pressure, with a
//! colour bar and a key of the other particle colours.

use super::chart::{
    BOTTOM_MARGIN, axis_labels, chart_on, draw_plain_axes, fitting_size, frame, left_margin,
};
use super::scale::{Axes, Rect, Scale};
use super::{
    Area, BLACK, BODY_DUMMY, DrawError, GREY, Image, Rgb, TANK, TEXT_SIZE, WHITE, colormap,
    text_style, text_width,
};
use crate::post::data::{Cloud, Region};
use plotters::element::{Circle, Rectangle, Text};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{Color, FontTransform, RGBColor, ShapeStyle};

/// Default snapshot width in pixels (the height follows the region's aspect ratio).
pub const SNAPSHOT_WIDTH: usize = 960;
/// Largest height of the plot area in pixels.
const MAX_AREA_H: f64 = 720.0;
/// Outer padding in pixels.
const PAD: i64 = 12;
/// Row of the title's centre.
const TITLE_Y: i64 = PAD + 12;
/// Row of the key's centre, under the title.
const KEY_Y: i64 = TITLE_Y + 30;
/// Space above the plot area: title and key.
const TOP_MARGIN: i64 = KEY_Y + 24;
/// Width of the colour bar in pixels.
const COLORBAR_W: i64 = 24;
/// Gap between the plot area and the colour bar.
const COLORBAR_GAP: i64 = 24;
/// Length of the colour bar's ticks.
const TICK_LEN: i64 = 6;
/// Space right of the plot area: gap, colour bar, ticks, labels, rotated label.
const COLORBAR_SPACE: i64 = COLORBAR_GAP + COLORBAR_W + TICK_LEN + 6 + 64 + 8 + 20 + PAD;

/// Particles coloured by pressure in a region, with a colour bar: fluid particles by the
/// [`colormap`], free-surface fluid particles black, body wall particles grey (body dummies
/// lighter), tank particles light grey.
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// Title.
    pub title: String,
    /// The particles (cropped to about the region).
    pub cloud: Cloud,
    /// Region shown (m), at equal scale in x and y.
    pub region: Region,
    /// Pressure at the bottom and top of the colour bar (Pa).
    pub pressure: (f64, f64),
    /// Radius of a drawn particle (m), usually l0/2.
    pub radius: f64,
    /// Image width in pixels.
    pub width: usize,
}

impl Snapshot {
    fn scales(&self) -> (Scale, Scale) {
        let r = &self.region;
        (Scale::fixed(r.x0, r.x1, 7), Scale::fixed(r.y0, r.y1, 5))
    }

    /// The plot area and axes, and the image height: the region at equal scale in x and y,
    /// as wide as the image allows and at most [`MAX_AREA_H`] high.
    fn layout(&self) -> (Axes, usize) {
        let (x, y) = self.scales();
        let left = left_margin(&y);
        let avail_w = (self.width as i64 - left - COLORBAR_SPACE).max(50) as f64;
        let (xr, yr) = (x.hi - x.lo, y.hi - y.lo);
        let px_per_m = (avail_w / xr).min(MAX_AREA_H / yr);
        let (aw, ah) = (
            (px_per_m * xr).round() as i64,
            (px_per_m * yr).round() as i64,
        );
        let area = Rect::new(left, TOP_MARGIN, aw.max(2), ah.max(2));
        let height = (area.y1 + BOTTOM_MARGIN) as usize;
        (Axes { area, x, y }, height)
    }

    /// The plot area and axes of the rendered image.
    pub fn axes(&self) -> Axes {
        self.layout().0
    }

    /// Image size in pixels (width, height).
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.layout().1)
    }

    /// The colour bar's pixels: its top row is the colour of the highest pressure, its bottom
    /// row that of the lowest.
    pub fn colorbar(&self) -> Rect {
        let a = self.axes().area;
        Rect::new(a.x1 + COLORBAR_GAP, a.y0, COLORBAR_W, a.height())
    }

    /// Radius of a drawn particle in pixels: `radius` times √2, rounded up, so that the discs of
    /// four particles on a square of side 2·`radius` cover its centre and the packed fluid shows
    /// no gaps between them.
    pub fn radius_px(&self) -> i32 {
        let axes = self.axes();
        let px_per_m = (axes.area.width() - 1) as f64 / (axes.x.hi - axes.x.lo);
        (self.radius * std::f64::consts::SQRT_2 * px_per_m)
            .ceil()
            .max(1.0) as i32
    }

    /// The colour particle `i` is drawn in.
    pub fn color_of(&self, i: usize) -> Rgb {
        let c = &self.cloud;
        match (c.kind[i], c.body[i] >= 0) {
            (0, _) if c.surface[i] => BLACK,
            (0, _) => {
                let (lo, hi) = self.pressure;
                colormap((c.p[i] - lo) / (hi - lo))
            }
            (1, true) => GREY,
            (_, true) => BODY_DUMMY,
            _ => TANK,
        }
    }

    /// Drawing order: tank and body dummies, fluid, free surface, body wall on top.
    fn layer_of(&self, i: usize) -> u8 {
        let c = &self.cloud;
        match (c.kind[i], c.body[i] >= 0) {
            (0, _) if c.surface[i] => 2,
            (0, _) => 1,
            (1, true) => 3,
            _ => 0,
        }
    }

    /// Draws the snapshot: the particles (layer by layer, cut at the plot area), the frame,
    /// axes, colour bar, title and key.
    pub fn render(&self) -> Image {
        let (w, h) = self.size();
        Image::draw(w, h, WHITE, |root| self.draw(root))
    }

    fn draw<'a>(&self, root: &Area<'a>) -> Result<(), DrawError<'a>> {
        let (axes, height) = self.layout();
        let a = axes.area;
        let mut chart = chart_on(root, &axes, self.width, height)?;
        let r = self.radius_px();
        for layer in 0..4 {
            let c = &self.cloud;
            let dots = (0..c.len())
                .filter(|&i| self.layer_of(i) == layer)
                .map(|i| {
                    let color = RGBColor::from(self.color_of(i));
                    Circle::new((c.x[i], c.y[i]), r, color.filled())
                });
            chart.draw_series(dots)?;
        }
        // Particles at the edge reach past the plot area: the margins are cleared again.
        let (w, h) = (self.width as i32, height as i32);
        for [p, q] in [
            [(0, 0), (w, a.y0 as i32)],
            [(0, a.y1 as i32), (w, h)],
            [(0, 0), (a.x0 as i32, h)],
            [(a.x1 as i32, 0), (w, h)],
        ] {
            root.draw(&Rectangle::new([p, q], RGBColor::from(WHITE).filled()))?;
        }
        draw_plain_axes(&mut chart, &axes)?;
        frame(root, &a)?;
        axis_labels(root, &a, "x (m)", "y (m)")?;
        self.draw_colorbar(root)?;
        let size = fitting_size(&self.title, TEXT_SIZE, self.width as i64 - a.x0 - PAD);
        root.draw(&Text::new(
            self.title.clone(),
            (a.x0 as i32, TITLE_Y as i32),
            text_style(size, BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
        self.draw_key(root, a.x0)
    }

    /// The key under the title: the particle colours other than pressure, for the kinds
    /// present.
    fn draw_key<'a>(&self, root: &Area<'a>, x: i64) -> Result<(), DrawError<'a>> {
        let mut x = x as i32;
        let y = KEY_Y as i32;
        for (color, label) in [
            (BLACK, "free surface"),
            (GREY, "body wall"),
            (BODY_DUMMY, "body dummy"),
            (TANK, "tank wall"),
        ] {
            if !(0..self.cloud.len()).any(|i| self.color_of(i) == color) {
                continue;
            }
            let square = [(x, y - 6), (x + 12, y + 6)];
            root.draw(&Rectangle::new(square, RGBColor::from(color).filled()))?;
            root.draw(&Rectangle::new(square, RGBColor::from(BLACK)))?;
            root.draw(&Text::new(
                label,
                (x + 18, y),
                text_style(TEXT_SIZE, BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
            ))?;
            x += 18 + text_width(label, TEXT_SIZE) as i32 + 24;
        }
        Ok(())
    }

    /// The colour bar right of the plot area, labelled in kPa.
    fn draw_colorbar<'a>(&self, root: &Area<'a>) -> Result<(), DrawError<'a>> {
        draw_colorbar(root, self.colorbar(), self.pressure)
    }
}

/// A pressure colour bar in `bar`, from `pressure.0` at its bottom row to `pressure.1` at its
/// top (Pa), with ticks and labels in kPa right of it.
pub(super) fn draw_colorbar<'a>(
    root: &Area<'a>,
    bar: Rect,
    pressure: (f64, f64),
) -> Result<(), DrawError<'a>> {
    let rows = (bar.height() - 1).max(1) as f64;
    for y in bar.y0..bar.y1 {
        let t = (bar.y1 - 1 - y) as f64 / rows;
        root.draw(&Rectangle::new(
            [(bar.x0 as i32, y as i32), (bar.x1 as i32, y as i32 + 1)],
            RGBColor::from(colormap(t)).filled(),
        ))?;
    }
    frame(root, &bar)?;
    let (lo, hi) = (pressure.0 * 1e-3, pressure.1 * 1e-3);
    let s = Scale::fixed(lo, hi, 6);
    let black = ShapeStyle::from(RGBColor::from(BLACK)).stroke_width(1);
    let mut widest = 0;
    for v in s.ticks() {
        let y = ((bar.y1 - 1) as f64 - s.fraction(v) * rows).round() as i32;
        let x = bar.x1 as i32 + 1;
        root.draw(&plotters::element::PathElement::new(
            vec![(x, y), (x + TICK_LEN as i32 - 1, y)],
            black,
        ))?;
        let label = s.label(v);
        widest = widest.max(text_width(&label, TEXT_SIZE));
        root.draw(&Text::new(
            label,
            (x + TICK_LEN as i32 + 6, y),
            text_style(TEXT_SIZE, BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
    }
    let x = bar.x1 + 1 + TICK_LEN + 6 + widest.max(24) + 8 + 10;
    root.draw(&Text::new(
        "p (kPa)",
        (x as i32, ((bar.y0 + bar.y1) / 2) as i32),
        text_style(TEXT_SIZE, BLACK)
            .transform(FontTransform::Rotate270)
            .pos(Pos::new(HPos::Center, VPos::Center)),
    ))
}
