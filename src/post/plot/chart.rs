//! Line charts: several series against a common horizontal axis, drawn with plotters.

use super::scale::{Axes, Axis, Rect, Scale};
use super::{
    Area, BLACK, DrawError, GRID, Image, MARKER, PALETTE, Rgb, TEXT_SIZE, TITLE_SIZE, WHITE,
    text_style, text_width,
};
use plotters::backend::BitMapBackend;
use plotters::chart::{ChartBuilder, ChartContext, LabelAreaPosition, SeriesLabelPosition};
use plotters::coord::cartesian::Cartesian2d;
use plotters::element::{
    Circle, DashedPathElement, EmptyElement, MultiLineText, PathElement, Rectangle, Text,
};
use plotters::series::DashedLineSeries;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{Color, FontTransform, RGBColor, ShapeStyle};

/// Default chart width in pixels.
pub const CHART_WIDTH: usize = 960;
/// Default chart height in pixels.
pub const CHART_HEIGHT: usize = 600;
/// Width of chart lines in pixels.
pub const LINE_WIDTH: u32 = 2;
/// Dash of dashed lines: pixels drawn, pixels skipped.
const DASH: (u32, u32) = (10, 6);
/// Radius of the dots of [`Chart::point_markers`] in pixels.
const POINT_RADIUS: i32 = 4;
/// Length of the tick marks in pixels.
const TICK_LEN: i64 = 6;
/// Outer padding of the image in pixels.
const PAD: i64 = 12;
/// Space above the plot area, for the title.
const TOP_MARGIN: i64 = 16 + 27 + 16;
/// Space right of the plot area.
const RIGHT_MARGIN: i64 = 30;
/// Inner margin of the legend box in pixels.
const LEGEND_MARGIN: i64 = 8;
/// Width of the line sample in the legend in pixels.
const LEGEND_SAMPLE: i64 = 36;

/// How a line is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LineStyle {
    /// A continuous line.
    Solid,
    /// A dashed line.
    Dashed,
}

/// One data series of a chart.
#[derive(Clone, Debug)]
pub struct Line {
    /// Legend text.
    pub label: String,
    /// Data points (x, y), drawn in order; non-finite points break the line.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: Rgb,
    /// Solid or dashed.
    pub style: LineStyle,
}

/// A vertical dashed line across the plot at a given x, with a label at its top.
#[derive(Clone, Debug)]
pub struct Marker {
    /// Data x.
    pub x: f64,
    /// Label.
    pub label: String,
}

/// A line chart: several series against a common horizontal axis.
#[derive(Clone, Debug)]
pub struct Chart {
    /// Title above the plot.
    pub title: String,
    /// Horizontal axis label, with units.
    pub x_label: String,
    /// Vertical axis label, with units.
    pub y_label: String,
    /// The series, drawn in order.
    pub lines: Vec<Line>,
    /// Vertical marker lines.
    pub markers: Vec<Marker>,
    /// Horizontal range shown; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    /// Vertical range shown; `None` fits the data within the horizontal range.
    pub y_range: Option<(f64, f64)>,
    /// A logarithmic horizontal axis (points with x ≤ 0 are left out).
    pub x_log: bool,
    /// A logarithmic vertical axis (points with y ≤ 0 are left out).
    pub y_log: bool,
    /// Mark every data point with a dot, besides the line through them.
    pub point_markers: bool,
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
}

/// Width of the space left of a plot area whose vertical axis is `y`: padding, the rotated
/// axis label, a gap, the widest tick label, a gap and the ticks.
pub(super) fn left_margin(y: &Scale) -> i64 {
    let widest = y
        .ticks()
        .iter()
        .map(|&v| text_width(&y.label(v), TEXT_SIZE))
        .max()
        .unwrap_or(0);
    PAD + TEXT_SIZE as i64 + 12 + widest + 6 + TICK_LEN
}

/// Height of the space under a plot area: ticks, tick labels, the axis label, padding.
pub(super) const BOTTOM_MARGIN: i64 = TICK_LEN + 6 + 18 + 8 + 18 + 8;

impl Chart {
    /// An empty chart of the default size.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Chart {
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            lines: Vec::new(),
            markers: Vec::new(),
            x_range: None,
            y_range: None,
            x_log: false,
            y_log: false,
            point_markers: false,
            width: CHART_WIDTH,
            height: CHART_HEIGHT,
        }
    }

    /// Adds a solid series in the next colour of [`PALETTE`].
    pub fn push(&mut self, label: &str, points: Vec<(f64, f64)>) -> &mut Chart {
        let color = PALETTE[self.lines.len() % PALETTE.len()];
        self.lines.push(Line {
            label: label.into(),
            points,
            color,
            style: LineStyle::Solid,
        });
        self
    }

    /// Data range of the lines: x over all points, y over the points inside `x_range`.
    fn data_range(&self) -> ((f64, f64), (f64, f64)) {
        let (mut xr, mut yr) = ((f64::MAX, f64::MIN), (f64::MAX, f64::MIN));
        let inside = |x: f64| self.x_range.is_none_or(|(a, b)| x >= a && x <= b);
        for &(x, y) in self.lines.iter().flat_map(|l| l.points.iter()) {
            if !(x.is_finite() && y.is_finite())
                || (self.x_log && x <= 0.0)
                || (self.y_log && y <= 0.0)
            {
                continue;
            }
            xr = (xr.0.min(x), xr.1.max(x));
            if inside(x) {
                yr = (yr.0.min(y), yr.1.max(y));
            }
        }
        (xr, yr)
    }

    /// Whether every y value is a whole number (counts such as PPE iterations).
    fn integral_y(&self) -> bool {
        let mut ys = self.lines.iter().flat_map(|l| l.points.iter().map(|p| p.1));
        ys.all(|y| !y.is_finite() || y.fract() == 0.0)
    }

    /// The plot area and axes of the rendered image.
    pub fn axes(&self) -> Axes {
        let (xd, yd) = self.data_range();
        let x = match (self.x_range, self.x_log) {
            (Some((a, b)), true) => Scale {
                lo: a,
                hi: b,
                ..Scale::log(a, b)
            },
            (None, true) => Scale::log(xd.0, xd.1),
            (Some((a, b)), false) => Scale::fixed(a, b, 8),
            (None, false) => Scale::auto_to_max(xd.0, xd.1, 8),
        };
        let y = match self.y_range {
            Some((a, b)) if self.y_log => Scale {
                lo: a,
                hi: b,
                ..Scale::log(a, b)
            },
            None if self.y_log => Scale::log(yd.0, yd.1),
            Some((a, b)) => Scale::fixed(a, b, 6),
            None if self.integral_y() && yd.0 <= yd.1 && yd.1 - yd.0 < 6.0 => {
                let lo = yd.0.floor();
                Scale {
                    lo,
                    hi: yd.1.ceil().max(lo + 1.0),
                    step: 1.0,
                    log: false,
                }
            }
            None => Scale::auto(yd.0, yd.1, 6),
        };
        let area = Rect {
            x0: left_margin(&y),
            y0: TOP_MARGIN,
            x1: self.width as i64 - RIGHT_MARGIN,
            y1: self.height as i64 - BOTTOM_MARGIN,
        };
        Axes { area, x, y }
    }

    /// The pixels of the points of line `k` that fall inside the plot area.
    pub fn pixels_of(&self, k: usize) -> Vec<(i64, i64)> {
        let axes = self.axes();
        self.lines[k]
            .points
            .iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|&(x, y)| axes.pixel(x, y))
            .filter(|&(px, py)| axes.area.contains(px, py))
            .collect()
    }

    /// Draws the chart: grid, frame, ticks and labels, markers, the lines (clipped to the plot
    /// area), the legend when there is more than one line, and the title.
    pub fn render(&self) -> Image {
        Image::draw(self.width, self.height, WHITE, |root| self.draw(root))
    }

    fn draw<'a>(&self, root: &Area<'a>) -> Result<(), DrawError<'a>> {
        let axes = self.axes();
        let a = axes.area;
        let mut chart = chart_on(root, &axes, self.width, self.height)?;
        let (xs, ys) = (axes.x, axes.y);
        let x_fmt = move |v: &f64| xs.label(*v);
        let y_fmt = move |v: &f64| ys.label(*v);
        chart
            .configure_mesh()
            .bold_line_style(RGBColor::from(GRID))
            .axis_style(RGBColor::from(BLACK))
            .set_all_tick_mark_size(TICK_LEN as u32)
            .label_style(text_style(TEXT_SIZE, BLACK))
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .draw()?;
        frame(root, &a)?;
        axis_labels(root, &a, &self.x_label, &self.y_label)?;
        for m in &self.markers {
            let (px, _) = axes.pixel(m.x, ys.lo);
            if !(a.x0..a.x1).contains(&px) {
                continue;
            }
            let (top, bottom) = ((a.y0) as i32, (a.y1 - 1) as i32);
            let style = ShapeStyle::from(RGBColor::from(MARKER)).stroke_width(1);
            root.draw(&DashedPathElement::new(
                vec![(px as i32, top), (px as i32, bottom)],
                6,
                4,
                style,
            ))?;
            root.draw(&Text::new(
                m.label.clone(),
                (px as i32 + 5, top + 6),
                text_style(TEXT_SIZE, MARKER),
            ))?;
        }
        for l in &self.lines {
            let color = RGBColor::from(l.color);
            let style = ShapeStyle::from(color).stroke_width(LINE_WIDTH);
            let mut runs = clip(&l.points, &axes);
            if runs.is_empty() {
                // Nothing inside the axes: still in the legend.
                runs.push(Vec::new());
            }
            for (k, run) in runs.into_iter().enumerate() {
                let series = match l.style {
                    // Segment by segment: a polyline's mitred joins spike at sharp turns.
                    LineStyle::Solid => chart.draw_series(
                        run.windows(2)
                            .map(|w| PathElement::new(vec![w[0], w[1]], style)),
                    )?,
                    LineStyle::Dashed => {
                        chart.draw_series(DashedLineSeries::new(run, DASH.0, DASH.1, style))?
                    }
                };
                if k == 0 {
                    // The legend's line sample: one stroke, or two dashes for a dashed line.
                    let style = style.stroke_width(LINE_WIDTH + 1);
                    let w = LEGEND_SAMPLE as i32;
                    let (a, b) = match l.style {
                        LineStyle::Solid => (w / 2, w / 2),
                        LineStyle::Dashed => (w * 2 / 5, w * 3 / 5),
                    };
                    series.label(l.label.as_str()).legend(move |p| {
                        EmptyElement::at(p)
                            + PathElement::new(vec![(0, 0), (a, 0)], style)
                            + PathElement::new(vec![(b, 0), (w, 0)], style)
                    });
                }
            }
            if self.point_markers {
                let dots = l
                    .points
                    .iter()
                    .filter(|&&(x, y)| {
                        let (px, py) = axes.pixel(x, y);
                        x.is_finite() && y.is_finite() && a.contains(px, py)
                    })
                    .map(|&p| Circle::new(p, POINT_RADIUS, color.filled()));
                chart.draw_series(dots)?;
            }
        }
        if self.lines.len() > 1 {
            let corner = self.legend_box(&axes);
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::Coordinate(
                    (corner.x0 - a.x0) as i32,
                    (corner.y0 - a.y0) as i32,
                ))
                .margin(LEGEND_MARGIN as u32)
                .legend_area_size((LEGEND_SAMPLE + 8) as u32)
                .background_style(RGBColor::from(WHITE))
                .border_style(RGBColor::from(BLACK))
                .label_font(text_style(TEXT_SIZE, BLACK))
                .draw()?;
        }
        let title_size = fitting_size(&self.title, TITLE_SIZE, a.width());
        root.draw(&Text::new(
            self.title.clone(),
            (((a.x0 + a.x1) / 2) as i32, (TOP_MARGIN / 2) as i32),
            text_style(title_size, BLACK).pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
        Ok(())
    }

    /// Size of the legend box in pixels, as plotters lays it out.
    pub fn legend_size(&self) -> (i64, i64) {
        let style = text_style(TEXT_SIZE, BLACK);
        let mut text = MultiLineText::<_, &str>::new((0, 0), &style);
        for l in &self.lines {
            text.push_line(l.label.as_str());
        }
        let (w, h) = text.estimate_dimension().unwrap_or((
            self.lines
                .iter()
                .map(|l| text_width(&l.label, TEXT_SIZE) as i32)
                .max()
                .unwrap_or(0),
            (self.lines.len() as f64 * 1.25 * TEXT_SIZE) as i32,
        ));
        (
            w as i64 + LEGEND_SAMPLE + 8 + 2 * LEGEND_MARGIN,
            h as i64 + 2 * LEGEND_MARGIN,
        )
    }

    /// The corner of the plot area (top right, top left, bottom right, bottom left) whose
    /// legend box would hide the fewest line pixels.
    fn legend_box(&self, axes: &Axes) -> Rect {
        let (w, h) = self.legend_size();
        let a = axes.area;
        let inset = 10;
        let corners = [
            Rect::new(a.x1 - inset - w, a.y0 + inset, w, h),
            Rect::new(a.x0 + inset, a.y0 + inset, w, h),
            Rect::new(a.x1 - inset - w, a.y1 - inset - h, w, h),
            Rect::new(a.x0 + inset, a.y1 - inset - h, w, h),
        ];
        let mut hidden = [0usize; 4];
        for l in &self.lines {
            let px: Vec<(f64, f64)> = l
                .points
                .iter()
                .map(|&(x, y)| {
                    let (px, py) = axes.pixel(x, y);
                    if x.is_finite() && y.is_finite() {
                        (px as f64, py as f64)
                    } else {
                        (f64::NAN, f64::NAN)
                    }
                })
                .collect();
            for seg in px.windows(2) {
                for (x, y) in sample_segment(seg[0], seg[1], 6.0) {
                    for (k, r) in corners.iter().enumerate() {
                        hidden[k] += usize::from(r.contains(x, y));
                    }
                }
            }
            if self.point_markers {
                // A hidden data point weighs as much as a long stretch of line.
                for &(x, y) in &px {
                    if x.is_finite() && y.is_finite() {
                        let (x, y) = (x as i64, y as i64);
                        for (k, r) in corners.iter().enumerate() {
                            let near =
                                r.x0 - 4 <= x && x < r.x1 + 4 && r.y0 - 4 <= y && y < r.y1 + 4;
                            hidden[k] += 1000 * usize::from(near);
                        }
                    }
                }
            }
        }
        let best = (0..4).min_by_key(|&k| hidden[k]).unwrap_or(0);
        corners[best]
    }
}

/// The one-pixel black frame around the plot area `a`.
/// The plotters chart of `axes` on `root`, an image `width` × `height` pixels: its plot area
/// placed by the margins around `axes.area`.
pub(super) fn chart_on<'a>(
    root: &Area<'a>,
    axes: &Axes,
    width: usize,
    height: usize,
) -> Result<PlotChart<'a>, DrawError<'a>> {
    let a = axes.area;
    ChartBuilder::on(root)
        .margin_top(a.y0 as u32)
        .margin_right((width as i64 - a.x1).max(0) as u32)
        .set_label_area_size(LabelAreaPosition::Left, a.x0 as u32)
        .set_label_area_size(
            LabelAreaPosition::Bottom,
            (height as i64 - a.y1).max(0) as u32,
        )
        .build_cartesian_2d(Axis(axes.x), Axis(axes.y))
}

/// A chart as [`chart_on`] builds it.
pub(super) type PlotChart<'a> = ChartContext<'a, BitMapBackend<'a>, Cartesian2d<Axis, Axis>>;

/// The axes of `chart` with their ticks and labels, without grid lines.
pub(super) fn draw_plain_axes<'a>(
    chart: &mut PlotChart<'a>,
    axes: &Axes,
) -> Result<(), DrawError<'a>> {
    let (xs, ys) = (axes.x, axes.y);
    let x_fmt = move |v: &f64| xs.label(*v);
    let y_fmt = move |v: &f64| ys.label(*v);
    chart
        .configure_mesh()
        .disable_mesh()
        .axis_style(RGBColor::from(BLACK))
        .set_all_tick_mark_size(TICK_LEN as u32)
        .label_style(text_style(TEXT_SIZE, BLACK))
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .draw()
}

pub(super) fn frame<'a>(root: &Area<'a>, a: &Rect) -> Result<(), DrawError<'a>> {
    root.draw(&Rectangle::new(
        [
            ((a.x0 - 1) as i32, (a.y0 - 1) as i32),
            (a.x1 as i32, a.y1 as i32),
        ],
        ShapeStyle::from(RGBColor::from(BLACK)).stroke_width(1),
    ))
}

/// The axis labels of plot area `a`: `x` centred under the tick labels, `y` rotated, centred
/// left of them.
pub(super) fn axis_labels<'a>(
    root: &Area<'a>,
    a: &Rect,
    x: &str,
    y: &str,
) -> Result<(), DrawError<'a>> {
    let centre = Pos::new(HPos::Center, VPos::Center);
    root.draw(&Text::new(
        x.to_string(),
        (
            ((a.x0 + a.x1) / 2) as i32,
            (a.y1 + TICK_LEN + 6 + 18 + 8 + 9) as i32,
        ),
        text_style(TEXT_SIZE, BLACK).pos(centre),
    ))?;
    root.draw(&Text::new(
        y.to_string(),
        (
            (PAD + TEXT_SIZE as i64 / 2) as i32,
            ((a.y0 + a.y1) / 2) as i32,
        ),
        text_style(TEXT_SIZE, BLACK)
            .transform(FontTransform::Rotate270)
            .pos(centre),
    ))
}

/// The largest text size up to `size` at which `text` fits in `width` pixels.
pub(super) fn fitting_size(text: &str, size: f64, width: i64) -> f64 {
    let w = text_width(text, size).max(1);
    if w <= width {
        size
    } else {
        (size * width as f64 / w as f64).max(8.0)
    }
}

/// The parts of a polyline inside the axes' ranges: non-finite or undrawable points (x or y
/// ≤ 0 on a logarithmic axis) break it, and each segment is cut to the plot area (in the
/// axes' fraction space, where both kinds of axis are linear).
fn clip(points: &[(f64, f64)], axes: &Axes) -> Vec<Vec<(f64, f64)>> {
    let back = |(fx, fy): (f64, f64)| (axes.x.value_at(fx), axes.y.value_at(fy));
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let mut end = |current: &mut Vec<(f64, f64)>| {
        if !current.is_empty() {
            runs.push(std::mem::take(current));
        }
    };
    // The previous point: its fractions along the axes, and its data.
    let mut prev: Option<((f64, f64), (f64, f64))> = None;
    for &p in points {
        let f = (axes.x.fraction(p.0), axes.y.fraction(p.1));
        if !(f.0.is_finite() && f.1.is_finite()) {
            end(&mut current);
            prev = None;
            continue;
        }
        match prev {
            None if inside(f) => current.push(p),
            None => {}
            Some((qf, qp)) => match clip_segment(qf, f) {
                Some((s, e)) => {
                    // Points inside keep their data; only cut ends are computed.
                    if current.is_empty() {
                        current.push(if s == qf { qp } else { back(s) });
                    }
                    current.push(if e == f { p } else { back(e) });
                    if e != f {
                        end(&mut current);
                    }
                }
                None => end(&mut current),
            },
        }
        prev = Some((f, p));
    }
    end(&mut current);
    runs
}

fn inside((x, y): (f64, f64)) -> bool {
    (0.0..=1.0).contains(&x) && (0.0..=1.0).contains(&y)
}

/// Segment `a`–`b` cut to the unit square (Liang–Barsky), if any of it is inside.
fn clip_segment(a: (f64, f64), b: (f64, f64)) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-dx, a.0), (dx, 1.0 - a.0), (-dy, a.1), (dy, 1.0 - a.1)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| {
        if t == 0.0 {
            a
        } else if t == 1.0 {
            b
        } else {
            (a.0 + t * dx, a.1 + t * dy)
        }
    };
    Some((at(t0), at(t1)))
}

/// Pixels along segment `a`–`b`, about `spacing` apart, ends included.
fn sample_segment(a: (f64, f64), b: (f64, f64), spacing: f64) -> Vec<(i64, i64)> {
    if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
        return Vec::new();
    }
    let len = ((b.0 - a.0).hypot(b.1 - a.1) / spacing)
        .ceil()
        .min(10_000.0) as usize;
    (0..=len.max(1))
        .map(|k| {
            let s = k as f64 / len.max(1) as f64;
            let x = a.0 + s * (b.0 - a.0);
            let y = a.1 + s * (b.1 - a.1);
            (x.round() as i64, y.round() as i64)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_keeps_the_inside_part() {
        let r = clip_segment((-1.0, 0.5), (2.0, 0.5)).unwrap();
        assert_eq!(r, ((0.0, 0.5), (1.0, 0.5)));
        assert!(clip_segment((-1.0, -0.5), (-0.1, -0.1)).is_none());
        let axes = Axes {
            area: Rect::new(0, 0, 100, 100),
            x: Scale::fixed(0.0, 10.0, 5),
            y: Scale::fixed(0.0, 10.0, 5),
        };
        // In, out and back in: two runs, cut at the edge; a NaN breaks the line.
        let runs = clip(
            &[
                (1.0, 1.0),
                (5.0, 5.0),
                (5.0, 20.0),
                (6.0, 5.0),
                (7.0, f64::NAN),
                (8.0, 5.0),
                (9.0, 5.0),
            ],
            &axes,
        );
        assert_eq!(runs.len(), 3, "{runs:?}");
        assert_eq!(runs[0], [(1.0, 1.0), (5.0, 5.0), (5.0, 10.0)]);
        assert!((runs[1][0].1 - 10.0).abs() < 1e-12 && runs[1][1] == (6.0, 5.0));
        assert_eq!(runs[2], [(8.0, 5.0), (9.0, 5.0)]);
    }
}
