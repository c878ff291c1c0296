//! A small, dependency-free SVG plotter for the report's figures.
//!
//! A [`Figure`] is a grid of [`Panel`]s (row-major). Each panel has its own
//! axes in data coordinates and draws, in order, its [`Item`]s: lines,
//! markers, horizontal bands (e.g. joint limits), vertical spans (e.g.
//! saturation flags), circles (LMI discs, the unit circle), rectangles (a zoom
//! window) and reference lines. Panels in one column can share the time axis
//! ([`Figure::share_x`]): only the bottom one then carries tick labels.
//!
//! Text is plain UTF-8 with a tiny markup: `_{…}` is a subscript and `^{…}`
//! a superscript (rendered as SVG `tspan`s). The font family is
//! [`FONT_FAMILY`], the face [`super::raster`] embeds for PNG output, with a
//! generic `sans-serif` fallback for viewers that lack it.
//!
//! Dense series are decimated per pixel column (first, min, max, last of each
//! column kept, in order), so a 6000-sample trace renders the same envelope
//! in a fraction of the bytes. Non-finite samples break a line.

use std::fmt::Write as _;

/// The font family written into every SVG (`DejaVu Sans`, embedded for PNG).
pub const FONT_FAMILY: &str = "DejaVu Sans";

/// An sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Color(pub u8, pub u8, pub u8);

impl Color {
    /// Black.
    pub const BLACK: Color = Color(0, 0, 0);
    /// Mid grey (joint-limit bands).
    pub const GREY: Color = Color(128, 128, 128);
    /// Light grey (grid).
    pub const LIGHT_GREY: Color = Color(225, 225, 225);
    /// White.
    pub const WHITE: Color = Color(255, 255, 255);
    /// Blue (RUIO in Fig. 4, saturation flags in Fig. 9).
    pub const BLUE: Color = Color(31, 119, 180);
    /// Orange.
    pub const ORANGE: Color = Color(255, 127, 14);
    /// Green.
    pub const GREEN: Color = Color(44, 160, 44);
    /// Red (controller in Fig. 4).
    pub const RED: Color = Color(214, 39, 40);
    /// Purple.
    pub const PURPLE: Color = Color(148, 103, 189);
    /// Brown.
    pub const BROWN: Color = Color(140, 86, 75);
    /// Pink.
    pub const PINK: Color = Color(227, 119, 194);
    /// Olive.
    pub const OLIVE: Color = Color(188, 189, 34);
    /// Cyan.
    pub const CYAN: Color = Color(23, 190, 207);

    /// The `i`-th colour of a ten-colour qualitative palette (wraps around).
    pub fn palette(i: usize) -> Color {
        const P: [Color; 9] = [
            Color::BLUE,
            Color::ORANGE,
            Color::GREEN,
            Color::RED,
            Color::PURPLE,
            Color::BROWN,
            Color::PINK,
            Color::OLIVE,
            Color::CYAN,
        ];
        P[i % P.len()]
    }

    fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

/// Stroke pattern of a line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Dash {
    /// Solid.
    #[default]
    Solid,
    /// Long dashes.
    Dashed,
    /// Dots.
    Dotted,
    /// Dash-dot.
    DashDot,
}

impl Dash {
    fn attr(self, width: f64) -> String {
        let w = width.max(1.0);
        match self {
            Dash::Solid => String::new(),
            Dash::Dashed => format!(" stroke-dasharray=\"{} {}\"", fmt(6.0 * w), fmt(4.0 * w)),
            Dash::Dotted => format!(" stroke-dasharray=\"{} {}\"", fmt(1.2 * w), fmt(2.5 * w)),
            Dash::DashDot => format!(
                " stroke-dasharray=\"{} {} {} {}\"",
                fmt(6.0 * w),
                fmt(3.0 * w),
                fmt(1.2 * w),
                fmt(3.0 * w)
            ),
        }
    }
}

/// A marker shape for scattered points (poles).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Marker {
    /// A diagonal cross `×` (poles).
    #[default]
    Cross,
    /// A plus `+`.
    Plus,
    /// An open circle `○` (zeros).
    Circle,
    /// A filled dot.
    Dot,
}

/// A polyline through `(x[i], y[i])`.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Legend label (`None`: not in the legend).
    pub label: Option<String>,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates (same length as `x`; non-finite values break the line).
    pub y: Vec<f64>,
    /// Colour.
    pub color: Color,
    /// Stroke width, px.
    pub width: f64,
    /// Stroke pattern.
    pub dash: Dash,
}

impl Line {
    /// A solid 1.5 px line in `color`.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>, color: Color) -> Self {
        let label = label.into();
        Self {
            label: (!label.is_empty()).then_some(label),
            x,
            y,
            color,
            width: 1.5,
            dash: Dash::Solid,
        }
    }
    /// Set the stroke width, px.
    pub fn width(mut self, w: f64) -> Self {
        self.width = w;
        self
    }
    /// Set the stroke pattern.
    pub fn dash(mut self, d: Dash) -> Self {
        self.dash = d;
        self
    }
}

/// Markers at points.
#[derive(Debug, Clone, PartialEq)]
pub struct Markers {
    /// Legend label.
    pub label: Option<String>,
    /// Points `(x, y)`.
    pub points: Vec<(f64, f64)>,
    /// Shape.
    pub marker: Marker,
    /// Colour.
    pub color: Color,
    /// Half-size, px.
    pub size: f64,
}

impl Markers {
    /// Crosses of half-size 4 px.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, color: Color) -> Self {
        let label = label.into();
        Self {
            label: (!label.is_empty()).then_some(label),
            points,
            marker: Marker::Cross,
            color,
            size: 4.0,
        }
    }
    /// Set the shape.
    pub fn marker(mut self, m: Marker) -> Self {
        self.marker = m;
        self
    }
    /// Set the half-size, px.
    pub fn size(mut self, s: f64) -> Self {
        self.size = s;
        self
    }
}

/// A filled horizontal band `y0 ≤ y ≤ y1` across the panel (e.g. beyond a
/// joint limit: `y0 = limit`, `y1 = +∞`). Infinite edges are clipped to the
/// panel; finite edges count for the automatic y range.
#[derive(Debug, Clone, PartialEq)]
pub struct HBand {
    /// Legend label.
    pub label: Option<String>,
    /// Lower edge.
    pub y0: f64,
    /// Upper edge.
    pub y1: f64,
    /// Fill colour.
    pub color: Color,
    /// Fill opacity in [0, 1].
    pub opacity: f64,
}

/// Filled vertical spans `x0 ≤ x ≤ x1` across the panel's height (e.g. the
/// intervals where an actuator saturates).
#[derive(Debug, Clone, PartialEq)]
pub struct VSpans {
    /// Legend label.
    pub label: Option<String>,
    /// Intervals `(x0, x1)`.
    pub spans: Vec<(f64, f64)>,
    /// Fill colour.
    pub color: Color,
    /// Fill opacity in [0, 1].
    pub opacity: f64,
}

impl VSpans {
    /// Merge the samples where `flag[i]` holds into intervals: a run of
    /// flagged samples `i..=j` becomes `[x[i], x[j] + dx]` with `dx` the
    /// sample step (so a single flagged sample has the width of one step).
    pub fn from_flags(
        label: impl Into<String>,
        x: &[f64],
        flag: &[bool],
        color: Color,
        opacity: f64,
    ) -> Self {
        let n = x.len().min(flag.len());
        let dx = if n >= 2 {
            (x[n - 1] - x[0]) / (n - 1) as f64
        } else {
            0.0
        };
        let mut spans = Vec::new();
        let mut start: Option<usize> = None;
        for i in 0..n {
            match (flag[i], start) {
                (true, None) => start = Some(i),
                (false, Some(s)) => {
                    spans.push((x[s], x[i - 1] + dx));
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(s) = start {
            spans.push((x[s], x[n - 1] + dx));
        }
        let label = label.into();
        Self {
            label: (!label.is_empty()).then_some(label),
            spans,
            color,
            opacity,
        }
    }
}

/// A circle (an ellipse if the panel's aspect is not equal) in data
/// coordinates: LMI discs, the unit circle.
#[derive(Debug, Clone, PartialEq)]
pub struct Circle {
    /// Legend label.
    pub label: Option<String>,
    /// Centre abscissa.
    pub cx: f64,
    /// Centre ordinate.
    pub cy: f64,
    /// Radius, data units.
    pub r: f64,
    /// Stroke colour.
    pub stroke: Color,
    /// Stroke width, px.
    pub width: f64,
    /// Stroke pattern.
    pub dash: Dash,
    /// Fill colour and opacity, if filled.
    pub fill: Option<(Color, f64)>,
}

impl Circle {
    /// An unfilled circle with a 1.2 px solid stroke.
    pub fn new(label: impl Into<String>, cx: f64, cy: f64, r: f64, stroke: Color) -> Self {
        let label = label.into();
        Self {
            label: (!label.is_empty()).then_some(label),
            cx,
            cy,
            r,
            stroke,
            width: 1.2,
            dash: Dash::Solid,
            fill: None,
        }
    }
    /// Fill with `color` at `opacity`.
    pub fn fill(mut self, color: Color, opacity: f64) -> Self {
        self.fill = Some((color, opacity));
        self
    }
    /// Set the stroke pattern.
    pub fn dash(mut self, d: Dash) -> Self {
        self.dash = d;
        self
    }
}

/// An axis-aligned rectangle outline in data coordinates (a zoom window).
#[derive(Debug, Clone, PartialEq)]
pub struct Rect {
    /// Legend label.
    pub label: Option<String>,
    /// Left, right, bottom, top.
    pub x0: f64,
    /// Right edge.
    pub x1: f64,
    /// Bottom edge.
    pub y0: f64,
    /// Top edge.
    pub y1: f64,
    /// Stroke colour.
    pub color: Color,
    /// Stroke pattern.
    pub dash: Dash,
}

/// A thin reference line across the panel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RefLine {
    /// `y = value`.
    Horizontal(f64),
    /// `x = value`.
    Vertical(f64),
}

/// One drawable of a panel.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// A polyline.
    Line(Line),
    /// Markers.
    Markers(Markers),
    /// A horizontal band.
    HBand(HBand),
    /// Vertical spans.
    VSpans(VSpans),
    /// A circle.
    Circle(Circle),
    /// A rectangle outline.
    Rect(Rect),
    /// A thin grey reference line (not in the legend).
    RefLine(RefLine),
}

/// Where a panel's legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LegendPos {
    /// No legend.
    None,
    /// Inside, top right.
    #[default]
    TopRight,
    /// Inside, top left.
    TopLeft,
    /// Inside, bottom right.
    BottomRight,
    /// Inside, bottom left.
    BottomLeft,
}

/// One set of axes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Title above the axes (e.g. `(a)`).
    pub title: Option<String>,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Fixed x range; automatic from the items if `None`.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; automatic from the items if `None`.
    pub y_range: Option<(f64, f64)>,
    /// Same scale on both axes (the ranges are widened to fit).
    pub equal_aspect: bool,
    /// Legend position.
    pub legend: LegendPos,
    /// Drawables, in drawing order.
    pub items: Vec<Item>,
}

impl Panel {
    /// An empty panel with axis labels.
    pub fn new(x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Self {
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Self::default()
        }
    }
    /// Set the title.
    pub fn title(mut self, t: impl Into<String>) -> Self {
        self.title = Some(t.into());
        self
    }
    /// Fix the x range.
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }
    /// Fix the y range.
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }
    /// Use the same scale on both axes.
    pub fn equal_aspect(mut self) -> Self {
        self.equal_aspect = true;
        self
    }
    /// Set the legend position.
    pub fn legend(mut self, pos: LegendPos) -> Self {
        self.legend = pos;
        self
    }
    /// Add any item.
    pub fn item(mut self, item: Item) -> Self {
        self.items.push(item);
        self
    }
    /// Add a line.
    pub fn line(self, l: Line) -> Self {
        self.item(Item::Line(l))
    }
    /// Add markers.
    pub fn markers(self, m: Markers) -> Self {
        self.item(Item::Markers(m))
    }
    /// Add a circle.
    pub fn circle(self, c: Circle) -> Self {
        self.item(Item::Circle(c))
    }
    /// Add vertical spans.
    pub fn vspans(self, s: VSpans) -> Self {
        self.item(Item::VSpans(s))
    }
    /// Add a horizontal band.
    pub fn hband(self, label: &str, y0: f64, y1: f64, color: Color, opacity: f64) -> Self {
        self.item(Item::HBand(HBand {
            label: (!label.is_empty()).then(|| label.to_string()),
            y0,
            y1,
            color,
            opacity,
        }))
    }
    /// Shade beyond symmetric-or-not limits: `y ≤ lo` and `y ≥ hi` in grey,
    /// as the paper's Figs. 7 and 8 shade the physical joint limits.
    pub fn limits(self, label: &str, lo: f64, hi: f64) -> Self {
        self.hband(label, hi, f64::INFINITY, Color::GREY, 0.35)
            .hband("", f64::NEG_INFINITY, lo, Color::GREY, 0.35)
    }
    /// Add a reference line.
    pub fn ref_line(self, r: RefLine) -> Self {
        self.item(Item::RefLine(r))
    }
    /// Add a rectangle outline.
    pub fn rect(self, r: Rect) -> Self {
        self.item(Item::Rect(r))
    }

    /// Data extents of the items: `(xmin, xmax, ymin, ymax)`, ignoring
    /// non-finite values; `None` if nothing finite.
    fn extents(&self) -> Option<(f64, f64, f64, f64)> {
        let mut e = Extents::default();
        for it in &self.items {
            match it {
                Item::Line(l) => {
                    for (x, y) in l.x.iter().zip(&l.y) {
                        e.add(*x, *y);
                    }
                }
                Item::Markers(m) => {
                    for (x, y) in &m.points {
                        e.add(*x, *y);
                    }
                }
                Item::HBand(b) => {
                    e.add_y(b.y0);
                    e.add_y(b.y1);
                }
                Item::VSpans(_) | Item::RefLine(_) => {}
                Item::Circle(c) => {
                    e.add(c.cx - c.r, c.cy - c.r);
                    e.add(c.cx + c.r, c.cy + c.r);
                }
                Item::Rect(r) => {
                    e.add(r.x0, r.y0);
                    e.add(r.x1, r.y1);
                }
            }
        }
        e.get()
    }
}

#[derive(Default)]
struct Extents {
    x: Option<(f64, f64)>,
    y: Option<(f64, f64)>,
}

impl Extents {
    fn add(&mut self, x: f64, y: f64) {
        if x.is_finite() && y.is_finite() {
            self.add_x(x);
            self.add_y(y);
        }
    }
    fn add_x(&mut self, x: f64) {
        if x.is_finite() {
            self.x = Some(self.x.map_or((x, x), |(a, b)| (a.min(x), b.max(x))));
        }
    }
    fn add_y(&mut self, y: f64) {
        if y.is_finite() {
            self.y = Some(self.y.map_or((y, y), |(a, b)| (a.min(y), b.max(y))));
        }
    }
    fn get(&self) -> Option<(f64, f64, f64, f64)> {
        match (self.x, self.y) {
            (Some((x0, x1)), Some((y0, y1))) => Some((x0, x1, y0, y1)),
            (Some((x0, x1)), None) => Some((x0, x1, -1.0, 1.0)),
            _ => None,
        }
    }
}

/// A grid of panels.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Width, px.
    pub width: f64,
    /// Height, px.
    pub height: f64,
    /// Figure title (top, centred).
    pub title: Option<String>,
    /// Grid rows.
    pub rows: usize,
    /// Grid columns.
    pub cols: usize,
    /// Relative heights of the rows (`None`: equal).
    pub row_heights: Option<Vec<f64>>,
    /// Panels in row-major order (`rows × cols`; missing cells stay empty).
    pub panels: Vec<Panel>,
    /// Panels of a column share the x range; only the bottom row shows x tick
    /// labels and the x label.
    pub share_x: bool,
}

impl Figure {
    /// A `rows × cols` figure of `width × height` px.
    pub fn new(width: f64, height: f64, rows: usize, cols: usize) -> Self {
        Self {
            width,
            height,
            title: None,
            rows: rows.max(1),
            cols: cols.max(1),
            row_heights: None,
            panels: Vec::new(),
            share_x: false,
        }
    }
    /// A column of panels stacked over a shared x axis (time).
    pub fn stacked(width: f64, height: f64, panels: Vec<Panel>) -> Self {
        let mut f = Self::new(width, height, panels.len(), 1);
        f.panels = panels;
        f.share_x = true;
        f
    }
    /// Set the title.
    pub fn title(mut self, t: impl Into<String>) -> Self {
        self.title = Some(t.into());
        self
    }
    /// Set relative row heights.
    pub fn row_heights(mut self, h: Vec<f64>) -> Self {
        self.row_heights = Some(h);
        self
    }
    /// Add a panel (next cell in row-major order).
    pub fn panel(mut self, p: Panel) -> Self {
        self.panels.push(p);
        self
    }

    /// Render to an SVG document.
    pub fn to_svg(&self) -> String {
        let mut s = String::with_capacity(64 * 1024);
        let (w, h) = (self.width, self.height);
        let _ = writeln!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\">",
            fmt(w),
            fmt(h),
            fmt(w),
            fmt(h)
        );
        let _ = writeln!(
            s,
            "<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"#ffffff\"/>",
            fmt(w),
            fmt(h)
        );
        let _ = writeln!(
            s,
            "<g font-family=\"{FONT_FAMILY}, sans-serif\" font-size=\"{}\" fill=\"#000000\">",
            fmt(FONT)
        );
        let top = if let Some(t) = &self.title {
            text(&mut s, w / 2.0, 20.0, TITLE_FONT, Anchor::Middle, None, t);
            30.0
        } else {
            4.0
        };

        // Shared x ranges per column.
        let mut col_x: Vec<Option<(f64, f64)>> = vec![None; self.cols];
        if self.share_x {
            for (i, p) in self.panels.iter().enumerate() {
                let c = i % self.cols;
                let r = p.x_range.or_else(|| p.extents().map(|e| (e.0, e.1)));
                if let Some((a, b)) = r {
                    col_x[c] = Some(col_x[c].map_or((a, b), |(x0, x1)| (x0.min(a), x1.max(b))));
                }
            }
        }

        let weights: Vec<f64> = match &self.row_heights {
            Some(v) if v.len() == self.rows && v.iter().all(|x| *x > 0.0) => v.clone(),
            _ => vec![1.0; self.rows],
        };
        let wsum: f64 = weights.iter().sum();
        let avail_h = h - top;
        let cell_w = w / self.cols as f64;
        let mut row_top = vec![top; self.rows + 1];
        for r in 0..self.rows {
            row_top[r + 1] = row_top[r] + avail_h * weights[r] / wsum;
        }

        for (i, p) in self.panels.iter().enumerate().take(self.rows * self.cols) {
            let (r, c) = (i / self.cols, i % self.cols);
            let bottom_row = r + 1 == self.rows || i + self.cols >= self.panels.len();
            let show_x = !self.share_x || bottom_row;
            let cell = Cell {
                x: c as f64 * cell_w,
                y: row_top[r],
                w: cell_w,
                h: row_top[r + 1] - row_top[r],
            };
            let xr = if self.share_x {
                p.x_range.or(col_x[c])
            } else {
                p.x_range
            };
            draw_panel(&mut s, p, i, cell, xr, show_x);
        }
        s.push_str("</g>\n</svg>\n");
        s
    }
}

const FONT: f64 = 12.0;
const TICK_FONT: f64 = 11.0;
const TITLE_FONT: f64 = 14.0;

#[derive(Clone, Copy)]
struct Cell {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

/// Maps data to pixels for one panel.
#[derive(Clone, Copy)]
struct Map {
    px0: f64,
    px1: f64,
    py0: f64, // top
    py1: f64, // bottom
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Map {
    fn x(&self, x: f64) -> f64 {
        self.px0 + (x - self.x0) / (self.x1 - self.x0) * (self.px1 - self.px0)
    }
    fn y(&self, y: f64) -> f64 {
        self.py1 - (y - self.y0) / (self.y1 - self.y0) * (self.py1 - self.py0)
    }
    fn sx(&self) -> f64 {
        (self.px1 - self.px0) / (self.x1 - self.x0)
    }
    fn sy(&self) -> f64 {
        (self.py1 - self.py0) / (self.y1 - self.y0)
    }
    /// Clamp a pixel coordinate to a band slightly larger than the plot area
    /// (keeps infinite bands and far-away points finite in the SVG).
    fn cx(&self, px: f64) -> f64 {
        let m = (self.px1 - self.px0).abs();
        px.clamp(self.px0 - m, self.px1 + m)
    }
    fn cy(&self, py: f64) -> f64 {
        let m = (self.py1 - self.py0).abs();
        py.clamp(self.py0 - m, self.py1 + m)
    }
}

fn pad_range((a, b): (f64, f64), frac: f64) -> (f64, f64) {
    if !(a.is_finite() && b.is_finite()) {
        return (0.0, 1.0);
    }
    if (b - a).abs() < 1e-300 || (b - a).abs() < 1e-12 * a.abs().max(b.abs()) {
        let d = if a == 0.0 { 1.0 } else { 0.1 * a.abs() };
        return (a - d, b + d);
    }
    let d = (b - a) * frac;
    (a - d, b + d)
}

fn draw_panel(
    s: &mut String,
    p: &Panel,
    idx: usize,
    cell: Cell,
    shared_x: Option<(f64, f64)>,
    show_x: bool,
) {
    let left = 62.0;
    let right = 14.0;
    let top = if p.title.is_some() { 24.0 } else { 10.0 };
    let bottom = if show_x { 44.0 } else { 10.0 };
    let mut m = Map {
        px0: cell.x + left,
        px1: cell.x + cell.w - right,
        py0: cell.y + top,
        py1: cell.y + cell.h - bottom,
        x0: 0.0,
        x1: 1.0,
        y0: 0.0,
        y1: 1.0,
    };
    if m.px1 - m.px0 < 10.0 || m.py1 - m.py0 < 10.0 {
        return;
    }
    let ext = p.extents();
    let (mut x0, mut x1) = match (p.x_range, shared_x, ext) {
        (Some(r), _, _) => r,
        (None, Some(r), _) => r,
        (None, None, Some(e)) => pad_range((e.0, e.1), 0.0),
        _ => (0.0, 1.0),
    };
    if x1 <= x0 {
        (x0, x1) = pad_range((x0, x0), 0.0);
    }
    let (mut y0, mut y1) = match (p.y_range, ext) {
        (Some(r), _) => r,
        (None, Some(e)) => pad_range((e.2, e.3), 0.05),
        _ => (0.0, 1.0),
    };
    if y1 <= y0 {
        (y0, y1) = pad_range((y0, y0), 0.05);
    }
    if p.equal_aspect {
        let (pw, ph) = (m.px1 - m.px0, m.py1 - m.py0);
        let scale = (pw / (x1 - x0)).min(ph / (y1 - y0));
        let (cxm, cym) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        let (hw, hh) = (pw / scale / 2.0, ph / scale / 2.0);
        (x0, x1, y0, y1) = (cxm - hw, cxm + hw, cym - hh, cym + hh);
    }
    (m.x0, m.x1, m.y0, m.y1) = (x0, x1, y0, y1);

    // Title.
    if let Some(t) = &p.title {
        text(
            s,
            (m.px0 + m.px1) / 2.0,
            cell.y + 16.0,
            FONT,
            Anchor::Middle,
            None,
            t,
        );
    }

    // Grid and ticks.
    let xt = ticks(x0, x1, ((m.px1 - m.px0) / 80.0).clamp(2.0, 10.0) as usize);
    let yt = ticks(y0, y1, ((m.py1 - m.py0) / 40.0).clamp(2.0, 8.0) as usize);
    let grid = Color::LIGHT_GREY.hex();
    for &(v, _) in &xt.0 {
        let px = m.x(v);
        let _ = writeln!(
            s,
            "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{grid}\" stroke-width=\"0.8\"/>",
            fmt(px),
            fmt(m.py0),
            fmt(px),
            fmt(m.py1)
        );
    }
    for &(v, _) in &yt.0 {
        let py = m.y(v);
        let _ = writeln!(
            s,
            "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{grid}\" stroke-width=\"0.8\"/>",
            fmt(m.px0),
            fmt(py),
            fmt(m.px1),
            fmt(py)
        );
    }

    // Items, clipped to the plot area.
    let clip = format!("clip{idx}");
    let _ = writeln!(
        s,
        "<clipPath id=\"{clip}\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath>",
        fmt(m.px0),
        fmt(m.py0),
        fmt(m.px1 - m.px0),
        fmt(m.py1 - m.py0)
    );
    let _ = writeln!(s, "<g clip-path=\"url(#{clip})\">");
    for it in &p.items {
        draw_item(s, it, &m);
    }
    s.push_str("</g>\n");

    // Frame, tick marks and labels.
    let _ = writeln!(
        s,
        "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#000000\" stroke-width=\"1\"/>",
        fmt(m.px0),
        fmt(m.py0),
        fmt(m.px1 - m.px0),
        fmt(m.py1 - m.py0)
    );
    for (v, lab) in &xt.0 {
        let px = m.x(*v);
        let _ = writeln!(
            s,
            "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"#000000\" stroke-width=\"1\"/>",
            fmt(px),
            fmt(m.py1),
            fmt(px),
            fmt(m.py1 - 4.0)
        );
        if show_x {
            text(s, px, m.py1 + 14.0, TICK_FONT, Anchor::Middle, None, lab);
        }
    }
    for (v, lab) in &yt.0 {
        let py = m.y(*v);
        let _ = writeln!(
            s,
            "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"#000000\" stroke-width=\"1\"/>",
            fmt(m.px0),
            fmt(py),
            fmt(m.px0 + 4.0),
            fmt(py)
        );
        text(s, m.px0 - 4.0, py + 4.0, TICK_FONT, Anchor::End, None, lab);
    }
    if show_x && !p.x_label.is_empty() {
        text(
            s,
            (m.px0 + m.px1) / 2.0,
            m.py1 + 34.0,
            FONT,
            Anchor::Middle,
            None,
            &p.x_label,
        );
    }
    if !p.y_label.is_empty() {
        let (x, y) = (cell.x + 14.0, (m.py0 + m.py1) / 2.0);
        text(s, x, y, FONT, Anchor::Middle, Some(-90.0), &p.y_label);
    }
    draw_legend(s, p, &m);
}

fn draw_item(s: &mut String, it: &Item, m: &Map) {
    match it {
        Item::Line(l) => {
            let d = line_path(l, m);
            if !d.is_empty() {
                let _ = writeln!(
                    s,
                    "<path d=\"{d}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\" stroke-linejoin=\"round\"{}/>",
                    l.color.hex(),
                    fmt(l.width),
                    l.dash.attr(l.width)
                );
            }
        }
        Item::Markers(mk) => {
            for &(x, y) in &mk.points {
                if x.is_finite() && y.is_finite() {
                    draw_marker_px(s, mk, m.cx(m.x(x)), m.cy(m.y(y)));
                }
            }
        }
        Item::HBand(b) => {
            let (ya, yb) = (m.cy(m.y(b.y1)), m.cy(m.y(b.y0)));
            if yb > ya {
                let _ = writeln!(
                    s,
                    "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\" fill-opacity=\"{}\"/>",
                    fmt(m.px0),
                    fmt(ya),
                    fmt(m.px1 - m.px0),
                    fmt(yb - ya),
                    b.color.hex(),
                    fmt(b.opacity)
                );
            }
        }
        Item::VSpans(v) => {
            let mut d = String::new();
            for &(a, b) in &v.spans {
                let (xa, xb) = (m.cx(m.x(a)), m.cx(m.x(b)));
                // At least 1.5 px wide, so one-sample flags stay visible.
                let (xa, xb) = if xb - xa < 1.5 {
                    ((xa + xb) / 2.0 - 0.75, (xa + xb) / 2.0 + 0.75)
                } else {
                    (xa, xb)
                };
                let _ = write!(
                    d,
                    "M{} {}H{}V{}H{}Z",
                    fmt(xa),
                    fmt(m.py0),
                    fmt(xb),
                    fmt(m.py1),
                    fmt(xa)
                );
            }
            if !d.is_empty() {
                let _ = writeln!(
                    s,
                    "<path d=\"{d}\" fill=\"{}\" fill-opacity=\"{}\" stroke=\"none\"/>",
                    v.color.hex(),
                    fmt(v.opacity)
                );
            }
        }
        Item::Circle(c) => {
            let (fill, op) = c
                .fill
                .map_or(("none".to_string(), 1.0), |(col, o)| (col.hex(), o));
            let (rx, ry) = ((c.r * m.sx()).abs(), (c.r * m.sy()).abs());
            let big = rx.max(ry) > 4.0 * (m.px1 - m.px0).abs().max((m.py1 - m.py0).abs());
            if big && c.fill.is_none() {
                // A circle far larger than the panel (the unit circle in a
                // zoom): only the visible arc, as a polyline, which keeps
                // the rasteriser from flattening a huge curve.
                let d = arc_path(c, m);
                if !d.is_empty() {
                    let _ = writeln!(
                        s,
                        "<path d=\"{d}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\"{}/>",
                        c.stroke.hex(),
                        fmt(c.width),
                        c.dash.attr(c.width)
                    );
                }
            } else {
                let _ = writeln!(
                    s,
                    "<ellipse cx=\"{}\" cy=\"{}\" rx=\"{}\" ry=\"{}\" fill=\"{fill}\" fill-opacity=\"{}\" stroke=\"{}\" stroke-width=\"{}\"{}/>",
                    fmt(m.x(c.cx)),
                    fmt(m.y(c.cy)),
                    fmt(rx),
                    fmt(ry),
                    fmt(op),
                    c.stroke.hex(),
                    fmt(c.width),
                    c.dash.attr(c.width)
                );
            }
        }
        Item::Rect(r) => {
            let (xa, xb) = (m.cx(m.x(r.x0)), m.cx(m.x(r.x1)));
            let (ya, yb) = (m.cy(m.y(r.y1)), m.cy(m.y(r.y0)));
            let _ = writeln!(
                s,
                "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1\"{}/>",
                fmt(xa.min(xb)),
                fmt(ya.min(yb)),
                fmt((xb - xa).abs()),
                fmt((yb - ya).abs()),
                r.color.hex(),
                r.dash.attr(1.0)
            );
        }
        Item::RefLine(r) => {
            let (x1, y1, x2, y2) = match *r {
                RefLine::Horizontal(v) => (m.px0, m.cy(m.y(v)), m.px1, m.cy(m.y(v))),
                RefLine::Vertical(v) => (m.cx(m.x(v)), m.py0, m.cx(m.x(v)), m.py1),
            };
            let _ = writeln!(
                s,
                "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"#606060\" stroke-width=\"0.8\"/>",
                fmt(x1),
                fmt(y1),
                fmt(x2),
                fmt(y2)
            );
        }
    }
}

/// The part of circle `c` inside the panel (with a margin), sampled finely
/// enough for sub-pixel accuracy, as SVG path data (empty if none is visible).
fn arc_path(c: &Circle, m: &Map) -> String {
    let rpx = (c.r * m.sx()).abs().max((c.r * m.sy()).abs()).max(1.0);
    // Chord error r(1 − cos(Δθ/2)) ≤ 0.1 px.
    let dtheta = (8.0 * 0.1 / rpx).sqrt().min(0.05);
    let n = ((2.0 * std::f64::consts::PI) / dtheta).ceil() as usize;
    let (mx, my) = (0.05 * (m.x1 - m.x0), 0.05 * (m.y1 - m.y0));
    let inside =
        |x: f64, y: f64| x >= m.x0 - mx && x <= m.x1 + mx && y >= m.y0 - my && y <= m.y1 + my;
    let mut pen = PathPen {
        d: String::new(),
        down: false,
    };
    for i in 0..=n {
        let th = i as f64 * dtheta;
        let (x, y) = (c.cx + c.r * th.cos(), c.cy + c.r * th.sin());
        if inside(x, y) {
            pen.to((m.x(x), m.y(y)));
        } else {
            pen.down = false;
        }
    }
    pen.d
}

/// The points of one pixel column of a dense line: first, lowest, highest
/// (in pixels, so "lowest" has the largest y) and last.
#[derive(Clone, Copy)]
struct Bucket {
    col: i64,
    first: (f64, f64),
    lo: (f64, f64),
    hi: (f64, f64),
    last: (f64, f64),
}

/// Appends pen moves to an SVG path.
struct PathPen {
    d: String,
    down: bool,
}

impl PathPen {
    fn to(&mut self, p: (f64, f64)) {
        let _ = write!(
            self.d,
            "{}{} {}",
            if self.down { "L" } else { "M" },
            fmt(p.0),
            fmt(p.1)
        );
        self.down = true;
    }
    /// Draws a bucket's points (first, then the extremes, then last; the
    /// vertical stroke through a column covers both extremes either way).
    fn flush(&mut self, b: &mut Option<Bucket>) {
        if let Some(b) = b.take() {
            self.to(b.first);
            if b.lo != b.first && b.lo != b.last {
                self.to(b.lo);
            }
            if b.hi != b.first && b.hi != b.last && b.hi != b.lo {
                self.to(b.hi);
            }
            if b.last != b.first {
                self.to(b.last);
            }
        }
    }
}

/// The SVG path of a line, decimated per pixel column when dense and broken
/// at non-finite samples.
fn line_path(l: &Line, m: &Map) -> String {
    let n = l.x.len().min(l.y.len());
    let width_px = (m.px1 - m.px0).max(1.0);
    let dense = n as f64 > 4.0 * width_px;
    let mut pen = PathPen {
        d: String::new(),
        down: false,
    };
    let mut bucket: Option<Bucket> = None;
    for i in 0..n {
        let (x, y) = (l.x[i], l.y[i]);
        if !(x.is_finite() && y.is_finite()) {
            pen.flush(&mut bucket);
            pen.down = false;
            continue;
        }
        let p = (m.cx(m.x(x)), m.cy(m.y(y)));
        if !dense {
            pen.to(p);
            continue;
        }
        let col = p.0.floor() as i64;
        match &mut bucket {
            Some(b) if b.col == col => {
                if p.1 > b.lo.1 {
                    b.lo = p;
                }
                if p.1 < b.hi.1 {
                    b.hi = p;
                }
                b.last = p;
            }
            _ => {
                pen.flush(&mut bucket);
                bucket = Some(Bucket {
                    col,
                    first: p,
                    lo: p,
                    hi: p,
                    last: p,
                });
            }
        }
    }
    pen.flush(&mut bucket);
    pen.d
}

fn draw_legend(s: &mut String, p: &Panel, m: &Map) {
    if p.legend == LegendPos::None {
        return;
    }
    enum Swatch {
        Line(Color, Dash, f64),
        Marker(Color, Marker),
        Patch(Color, f64),
        Ring(Color, Dash),
    }
    let mut entries: Vec<(&str, Swatch)> = Vec::new();
    for it in &p.items {
        let e = match it {
            Item::Line(l) => l
                .label
                .as_deref()
                .map(|t| (t, Swatch::Line(l.color, l.dash, l.width))),
            Item::Markers(mk) => mk
                .label
                .as_deref()
                .map(|t| (t, Swatch::Marker(mk.color, mk.marker))),
            Item::HBand(b) => b
                .label
                .as_deref()
                .map(|t| (t, Swatch::Patch(b.color, b.opacity))),
            Item::VSpans(v) => v
                .label
                .as_deref()
                .map(|t| (t, Swatch::Patch(v.color, v.opacity))),
            Item::Circle(c) => c.label.as_deref().map(|t| {
                let sw = match c.fill {
                    Some((col, o)) => Swatch::Patch(col, o.max(0.3)),
                    None => Swatch::Ring(c.stroke, c.dash),
                };
                (t, sw)
            }),
            Item::Rect(r) => r
                .label
                .as_deref()
                .map(|t| (t, Swatch::Ring(r.color, r.dash))),
            Item::RefLine(_) => None,
        };
        if let Some(e) = e {
            entries.push(e);
        }
    }
    if entries.is_empty() {
        return;
    }
    let lh = 15.0;
    let sw = 22.0;
    let tw = entries
        .iter()
        .map(|(t, _)| text_width(t, TICK_FONT))
        .fold(0.0, f64::max);
    let bw = sw + 14.0 + tw;
    let bh = lh * entries.len() as f64 + 6.0;
    let (bx, by) = match p.legend {
        LegendPos::TopLeft => (m.px0 + 6.0, m.py0 + 6.0),
        LegendPos::BottomRight => (m.px1 - 6.0 - bw, m.py1 - 6.0 - bh),
        LegendPos::BottomLeft => (m.px0 + 6.0, m.py1 - 6.0 - bh),
        _ => (m.px1 - 6.0 - bw, m.py0 + 6.0),
    };
    let _ = writeln!(
        s,
        "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#ffffff\" fill-opacity=\"0.92\" stroke=\"#a0a0a0\" stroke-width=\"0.8\"/>",
        fmt(bx),
        fmt(by),
        fmt(bw),
        fmt(bh)
    );
    for (k, (t, swatch)) in entries.iter().enumerate() {
        let cy = by + 3.0 + lh * (k as f64 + 0.5);
        let (x0, x1) = (bx + 5.0, bx + 5.0 + sw);
        match swatch {
            Swatch::Line(c, dsh, w) => {
                let _ = writeln!(
                    s,
                    "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{}\" stroke-width=\"{}\"{}/>",
                    fmt(x0),
                    fmt(cy),
                    fmt(x1),
                    fmt(cy),
                    c.hex(),
                    fmt(*w),
                    dsh.attr(*w)
                );
            }
            Swatch::Marker(c, mk) => {
                let it = Markers::new("", vec![], *c).marker(*mk);
                draw_marker_px(s, &it, (x0 + x1) / 2.0, cy);
            }
            Swatch::Patch(c, o) => {
                let _ = writeln!(
                    s,
                    "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\" fill-opacity=\"{}\"/>",
                    fmt(x0),
                    fmt(cy - 5.0),
                    fmt(sw),
                    fmt(10.0),
                    c.hex(),
                    fmt(*o)
                );
            }
            Swatch::Ring(c, dsh) => {
                let _ = writeln!(
                    s,
                    "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.2\"{}/>",
                    fmt(x0),
                    fmt(cy - 5.0),
                    fmt(sw),
                    fmt(10.0),
                    c.hex(),
                    dsh.attr(1.2)
                );
            }
        }
        text(s, x1 + 6.0, cy + 4.0, TICK_FONT, Anchor::Start, None, t);
    }
}

fn draw_marker_px(s: &mut String, mk: &Markers, px: f64, py: f64) {
    let c = mk.color.hex();
    let a = mk.size;
    match mk.marker {
        Marker::Cross => {
            let _ = writeln!(
                s,
                "<path d=\"M{} {}L{} {}M{} {}L{} {}\" stroke=\"{c}\" stroke-width=\"1.4\" fill=\"none\"/>",
                fmt(px - a),
                fmt(py - a),
                fmt(px + a),
                fmt(py + a),
                fmt(px - a),
                fmt(py + a),
                fmt(px + a),
                fmt(py - a)
            );
        }
        Marker::Plus => {
            let _ = writeln!(
                s,
                "<path d=\"M{} {}L{} {}M{} {}L{} {}\" stroke=\"{c}\" stroke-width=\"1.4\" fill=\"none\"/>",
                fmt(px - a),
                fmt(py),
                fmt(px + a),
                fmt(py),
                fmt(px),
                fmt(py - a),
                fmt(px),
                fmt(py + a)
            );
        }
        Marker::Circle | Marker::Dot => {
            let fill = if mk.marker == Marker::Dot {
                c.as_str()
            } else {
                "none"
            };
            let _ = writeln!(
                s,
                "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"{fill}\" stroke=\"{c}\" stroke-width=\"1.2\"/>",
                fmt(px),
                fmt(py),
                fmt(a)
            );
        }
    }
}

#[derive(Clone, Copy)]
enum Anchor {
    Start,
    Middle,
    End,
}

/// Approximate advance width of `t` in px (DejaVu Sans averages ≈ 0.6 em;
/// markup and combining marks excluded; sub/superscripts at 70 %).
fn text_width(t: &str, size: f64) -> f64 {
    let mut w = 0.0;
    for (seg, small) in markup(t) {
        let n = seg.chars().filter(|c| !is_combining(*c)).count() as f64;
        w += n * 0.6 * size * if small.is_some() { 0.7 } else { 1.0 };
    }
    w
}

fn is_combining(c: char) -> bool {
    ('\u{0300}'..='\u{036F}').contains(&c)
}

/// Split `t` into segments: `(text, None)` normal, `(text, Some(true))`
/// subscript, `(text, Some(false))` superscript.
fn markup(t: &str) -> Vec<(String, Option<bool>)> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut chars = t.chars().peekable();
    while let Some(c) = chars.next() {
        if (c == '_' || c == '^') && chars.peek() == Some(&'{') {
            chars.next();
            let mut inner = String::new();
            let mut depth = 1;
            for d in chars.by_ref() {
                match d {
                    '{' => depth += 1,
                    '}' => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    _ => {}
                }
                inner.push(d);
            }
            if !cur.is_empty() {
                out.push((std::mem::take(&mut cur), None));
            }
            out.push((inner, Some(c == '_')));
        } else {
            cur.push(c);
        }
    }
    if !cur.is_empty() {
        out.push((cur, None));
    }
    out
}

fn escape(t: &str) -> String {
    let mut o = String::with_capacity(t.len());
    for c in t.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            _ => o.push(c),
        }
    }
    o
}

fn text(s: &mut String, x: f64, y: f64, size: f64, anchor: Anchor, rotate: Option<f64>, t: &str) {
    let a = match anchor {
        Anchor::Start => "start",
        Anchor::Middle => "middle",
        Anchor::End => "end",
    };
    let tr = rotate.map_or(String::new(), |r| {
        format!(" transform=\"rotate({} {} {})\"", fmt(r), fmt(x), fmt(y))
    });
    let _ = write!(
        s,
        "<text x=\"{}\" y=\"{}\" font-size=\"{}\" text-anchor=\"{a}\"{tr}>",
        fmt(x),
        fmt(y),
        fmt(size)
    );
    for (seg, small) in markup(t) {
        match small {
            None => s.push_str(&escape(&seg)),
            Some(sub) => {
                let _ = write!(
                    s,
                    "<tspan font-size=\"{}\" baseline-shift=\"{}\">{}</tspan>",
                    fmt(size * 0.7),
                    if sub { "sub" } else { "super" },
                    escape(&seg)
                );
            }
        }
    }
    s.push_str("</text>\n");
}

/// Format a pixel coordinate compactly (two decimals, no trailing zeros).
fn fmt(v: f64) -> String {
    if !v.is_finite() {
        return "0".into();
    }
    let r = (v * 100.0).round() / 100.0;
    let mut t = format!("{r:.2}");
    while t.ends_with('0') {
        t.pop();
    }
    if t.ends_with('.') {
        t.pop();
    }
    if t == "-0" {
        t = "0".into();
    }
    t
}

/// Ticks on `[lo, hi]` at a "nice" step (1, 2, 2.5 or 5 × 10^k) giving about
/// `target` intervals; returns `(value, label)` pairs.
fn ticks(lo: f64, hi: f64, target: usize) -> (Vec<(f64, String)>, f64) {
    // Short axes: ask for more intervals until at least three ticks show.
    let mut t = target.max(1);
    loop {
        let r = ticks_once(lo, hi, t);
        if r.0.len() >= 3 || t >= 4 * target.max(1) + 4 {
            return r;
        }
        t += 1;
    }
}

fn ticks_once(lo: f64, hi: f64, target: usize) -> (Vec<(f64, String)>, f64) {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return (vec![], 0.0);
    }
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let (mant, extra) = if norm <= 1.0 {
        (1.0, 0)
    } else if norm <= 2.0 {
        (2.0, 0)
    } else if norm <= 2.5 {
        (2.5, 1)
    } else if norm <= 5.0 {
        (5.0, 0)
    } else {
        (10.0, 0)
    };
    let step = mant * mag;
    let decimals = (-(step.log10().floor()) as i64 + extra).max(0) as usize;
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    let mut out = Vec::new();
    for k in first..=last {
        let v = k as f64 * step;
        let mut lab = format!("{v:.decimals$}");
        if lab.starts_with('-') && lab[1..].chars().all(|c| c == '0' || c == '.') {
            lab.remove(0);
        }
        out.push((v, lab.replace('-', "−")));
    }
    (out, step)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_nice_and_cover_the_range() {
        let (t, step) = ticks(0.0, 60.0, 6);
        assert_eq!(step, 10.0);
        assert_eq!(t.first().map(|x| x.1.as_str()), Some("0"));
        assert_eq!(t.last().map(|x| x.1.as_str()), Some("60"));
        let (t, step) = ticks(-0.013, 0.027, 4);
        assert!((step - 0.01).abs() < 1e-15);
        assert!(t.iter().any(|x| x.1 == "0.00"));
        assert!(t.iter().any(|x| x.1 == "−0.01"));
        // A short axis still gets at least three ticks.
        assert!(ticks(-47.0, 47.0, 2).0.len() >= 3);
        for (v, _) in &t {
            assert!(*v >= -0.013 - 1e-12 && *v <= 0.027 + 1e-12);
        }
    }

    #[test]
    fn flags_merge_into_spans() {
        let x: Vec<f64> = (0..10).map(|i| i as f64 * 0.5).collect();
        let f = [
            false, true, true, false, false, true, false, false, true, true,
        ];
        let s = VSpans::from_flags("sat", &x, &f, Color::BLUE, 0.3);
        assert_eq!(s.spans, vec![(0.5, 1.5), (2.5, 3.0), (4.0, 5.0)]);
    }

    #[test]
    fn markup_splits_sub_and_superscripts() {
        let m = markup("τ_{F,1} x^{2}");
        assert_eq!(
            m,
            vec![
                ("τ".to_string(), None),
                ("F,1".to_string(), Some(true)),
                (" x".to_string(), None),
                ("2".to_string(), Some(false)),
            ]
        );
    }

    #[test]
    fn decimation_keeps_the_envelope() {
        // A dense square wave: the decimated path must still reach both levels
        // and be much shorter than the raw one.
        let n = 20_000;
        let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let y: Vec<f64> = (0..n)
            .map(|i| if i % 2 == 0 { -1.0 } else { 1.0 })
            .collect();
        let p = Panel::new("t", "y")
            .y_range(-2.0, 2.0)
            .line(Line::new("sq", x, y, Color::BLUE));
        let svg = Figure::new(600.0, 300.0, 1, 1).panel(p).to_svg();
        assert!(svg.len() < 200_000, "svg is {} bytes", svg.len());
        // Both extreme pixel rows appear in the path.
        let m = Map {
            px0: 62.0,
            px1: 586.0,
            py0: 14.0, // figure top 4 + panel top 10
            py1: 256.0,
            x0: 0.0,
            x1: 1.0,
            y0: -2.0,
            y1: 2.0,
        };
        let (top, bot) = (fmt(m.y(1.0)), fmt(m.y(-1.0)));
        assert!(svg.contains(&format!(" {top}")) && svg.contains(&format!(" {bot}")));
    }

    #[test]
    fn non_finite_samples_break_the_line() {
        let l = Line::new(
            "",
            vec![0.0, 1.0, 2.0, 3.0],
            vec![0.0, 1.0, f64::NAN, 1.0],
            Color::RED,
        );
        let m = Map {
            px0: 0.0,
            px1: 100.0,
            py0: 0.0,
            py1: 100.0,
            x0: 0.0,
            x1: 3.0,
            y0: 0.0,
            y1: 1.0,
        };
        let d = line_path(&l, &m);
        assert_eq!(d.matches('M').count(), 2, "{d}");
        assert!(!d.contains("NaN"));
    }

    #[test]
    fn a_huge_circle_becomes_its_visible_arc_on_the_circle() {
        // The unit circle seen through a small window near z = 1.
        let m = Map {
            px0: 0.0,
            px1: 500.0,
            py0: 0.0,
            py1: 500.0,
            x0: 0.95,
            x1: 1.01,
            y0: -0.03,
            y1: 0.03,
        };
        let c = Circle::new("", 0.0, 0.0, 1.0, Color::BLACK);
        let d = arc_path(&c, &m);
        assert!(!d.is_empty());
        let nums: Vec<f64> = d
            .split(['M', 'L', ' '])
            .filter(|t| !t.is_empty())
            .map(|t| t.parse().unwrap())
            .collect();
        assert!(nums.len() >= 10, "{} coordinates", nums.len());
        for p in nums.chunks(2) {
            // Back to data coordinates: on the unit circle to within a pixel.
            let x = m.x0 + p[0] / 500.0 * (m.x1 - m.x0);
            let y = m.y0 + (500.0 - p[1]) / 500.0 * (m.y1 - m.y0);
            assert!(
                ((x * x + y * y).sqrt() - 1.0).abs() < 2.0 * (m.x1 - m.x0) / 500.0,
                "({x}, {y})"
            );
            assert!(y.abs() <= 0.03 * 1.1 + 1e-9);
        }
        // And the SVG uses a path, not a 10 000-px ellipse.
        let svg = Figure::new(600.0, 600.0, 1, 1)
            .panel(
                Panel::new("Re", "Im")
                    .x_range(0.95, 1.01)
                    .y_range(-0.03, 0.03)
                    .circle(c),
            )
            .to_svg();
        assert!(!svg.contains("<ellipse"), "huge circle drawn as an ellipse");
    }
}
