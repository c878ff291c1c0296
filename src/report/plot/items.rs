//! What a panel draws: colours, dashes, markers, lines, bands, spans,
//! circles, rectangles and reference lines.

use super::text::*;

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

    pub(super) fn hex(self) -> String {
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
    pub(super) fn attr(self, width: f64) -> String {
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

/// An item's legend label: `None` for an empty one (not in the legend).
fn legend_label(label: impl Into<String>) -> Option<String> {
    let label = label.into();
    (!label.is_empty()).then_some(label)
}

impl Line {
    /// A solid 1.5 px line in `color`.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>, color: Color) -> Self {
        Self {
            label: legend_label(label),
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
        Self {
            label: legend_label(label),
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
        Self {
            label: legend_label(label),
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
        Self {
            label: legend_label(label),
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
