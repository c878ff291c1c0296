//! Drawing a panel into SVG: the data-to-pixel map, axes, items, legend.

use super::items::*;
use super::panel::*;
use super::text::*;

pub(super) const FONT: f64 = 12.0;
pub(super) const TICK_FONT: f64 = 11.0;
pub(super) const TITLE_FONT: f64 = 14.0;

#[derive(Clone, Copy)]
pub(super) struct Cell {
    pub(super) x: f64,
    pub(super) y: f64,
    pub(super) w: f64,
    pub(super) h: f64,
}

/// Maps data to pixels for one panel.
#[derive(Clone, Copy)]
pub(super) struct Map {
    pub(super) px0: f64,
    pub(super) px1: f64,
    pub(super) py0: f64, // top
    pub(super) py1: f64, // bottom
    pub(super) x0: f64,
    pub(super) x1: f64,
    pub(super) y0: f64,
    pub(super) y1: f64,
}

impl Map {
    pub(super) fn x(&self, x: f64) -> f64 {
        self.px0 + (x - self.x0) / (self.x1 - self.x0) * (self.px1 - self.px0)
    }
    pub(super) fn y(&self, y: f64) -> f64 {
        self.py1 - (y - self.y0) / (self.y1 - self.y0) * (self.py1 - self.py0)
    }
    pub(super) fn sx(&self) -> f64 {
        (self.px1 - self.px0) / (self.x1 - self.x0)
    }
    pub(super) fn sy(&self) -> f64 {
        (self.py1 - self.py0) / (self.y1 - self.y0)
    }
    /// Clamp a pixel coordinate to a band slightly larger than the plot area
    /// (keeps infinite bands and far-away points finite in the SVG).
    pub(super) fn cx(&self, px: f64) -> f64 {
        let m = (self.px1 - self.px0).abs();
        px.clamp(self.px0 - m, self.px1 + m)
    }
    pub(super) fn cy(&self, py: f64) -> f64 {
        let m = (self.py1 - self.py0).abs();
        py.clamp(self.py0 - m, self.py1 + m)
    }
}

/// An SVG `<line>` from `a` to `b` (px) with its stroke colour, stroke width
/// (px) and `extra` attributes (a dash pattern, with its leading space; `""`
/// for none).
fn svg_line(s: &mut String, a: (f64, f64), b: (f64, f64), stroke: &str, width: f64, extra: &str) {
    wln!(
        s,
        "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{stroke}\" stroke-width=\"{}\"{extra}/>",
        fmt(a.0),
        fmt(a.1),
        fmt(b.0),
        fmt(b.1),
        fmt(width)
    );
}

/// An SVG `<rect>` with its top left corner at `(x, y)` and size `w × h`
/// (px), then `attrs` (fill and stroke).
fn svg_rect(s: &mut String, (x, y, w, h): (f64, f64, f64, f64), attrs: std::fmt::Arguments<'_>) {
    wln!(
        s,
        "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" {attrs}/>",
        fmt(x),
        fmt(y),
        fmt(w),
        fmt(h)
    );
}

/// An SVG `<path>` with the path data `d`, then `attrs` (fill and stroke).
fn svg_path(s: &mut String, d: impl std::fmt::Display, attrs: std::fmt::Arguments<'_>) {
    wln!(s, "<path d=\"{d}\" {attrs}/>");
}

/// An unfilled SVG `<path>` `d` stroked in `color`, `width` px wide, with
/// `dash`; `join` is a further attribute (with its leading space) or `""`.
fn stroked_path(s: &mut String, d: &str, color: &str, width: f64, dash: Dash, join: &str) {
    svg_path(
        s,
        d,
        format_args!(
            "fill=\"none\" stroke=\"{color}\" stroke-width=\"{}\"{join}{}",
            fmt(width),
            dash.attr(width)
        ),
    );
}

pub(super) fn pad_range((a, b): (f64, f64), frac: f64) -> (f64, f64) {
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

pub(super) fn draw_panel(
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
        svg_line(s, (px, m.py0), (px, m.py1), &grid, 0.8, "");
    }
    for &(v, _) in &yt.0 {
        let py = m.y(v);
        svg_line(s, (m.px0, py), (m.px1, py), &grid, 0.8, "");
    }

    // Items, clipped to the plot area.
    let clip = format!("clip{idx}");
    wln!(
        s,
        "<clipPath id=\"{clip}\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath>",
        fmt(m.px0),
        fmt(m.py0),
        fmt(m.px1 - m.px0),
        fmt(m.py1 - m.py0)
    );
    wln!(s, "<g clip-path=\"url(#{clip})\">");
    for it in &p.items {
        draw_item(s, it, &m);
    }
    s.push_str("</g>\n");

    // Frame, tick marks and labels.
    svg_rect(
        s,
        (m.px0, m.py0, m.px1 - m.px0, m.py1 - m.py0),
        format_args!("fill=\"none\" stroke=\"#000000\" stroke-width=\"1\""),
    );
    for (v, lab) in &xt.0 {
        let px = m.x(*v);
        svg_line(s, (px, m.py1), (px, m.py1 - 4.0), "#000000", 1.0, "");
        if show_x {
            text(s, px, m.py1 + 14.0, TICK_FONT, Anchor::Middle, None, lab);
        }
    }
    for (v, lab) in &yt.0 {
        let py = m.y(*v);
        svg_line(s, (m.px0, py), (m.px0 + 4.0, py), "#000000", 1.0, "");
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

pub(super) fn draw_item(s: &mut String, it: &Item, m: &Map) {
    match it {
        Item::Line(l) => {
            let d = line_path(l, m);
            if !d.is_empty() {
                let join = " stroke-linejoin=\"round\"";
                stroked_path(s, &d, &l.color.hex(), l.width, l.dash, join);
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
                svg_rect(
                    s,
                    (m.px0, ya, m.px1 - m.px0, yb - ya),
                    format_args!(
                        "fill=\"{}\" fill-opacity=\"{}\"",
                        b.color.hex(),
                        fmt(b.opacity)
                    ),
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
                w!(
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
                svg_path(
                    s,
                    &d,
                    format_args!(
                        "fill=\"{}\" fill-opacity=\"{}\" stroke=\"none\"",
                        v.color.hex(),
                        fmt(v.opacity)
                    ),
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
                    stroked_path(s, &d, &c.stroke.hex(), c.width, c.dash, "");
                }
            } else {
                wln!(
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
            svg_rect(
                s,
                (xa.min(xb), ya.min(yb), (xb - xa).abs(), (yb - ya).abs()),
                format_args!(
                    "fill=\"none\" stroke=\"{}\" stroke-width=\"1\"{}",
                    r.color.hex(),
                    r.dash.attr(1.0)
                ),
            );
        }
        Item::RefLine(r) => {
            let (x1, y1, x2, y2) = match *r {
                RefLine::Horizontal(v) => (m.px0, m.cy(m.y(v)), m.px1, m.cy(m.y(v))),
                RefLine::Vertical(v) => (m.cx(m.x(v)), m.py0, m.cx(m.x(v)), m.py1),
            };
            svg_line(s, (x1, y1), (x2, y2), "#606060", 0.8, "");
        }
    }
}

/// The part of circle `c` inside the panel (with a margin), sampled finely
/// enough for sub-pixel accuracy, as SVG path data (empty if none is visible).
pub(super) fn arc_path(c: &Circle, m: &Map) -> String {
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
pub(super) struct Bucket {
    pub(super) col: i64,
    pub(super) first: (f64, f64),
    pub(super) lo: (f64, f64),
    pub(super) hi: (f64, f64),
    pub(super) last: (f64, f64),
}

/// Appends pen moves to an SVG path.
pub(super) struct PathPen {
    pub(super) d: String,
    pub(super) down: bool,
}

impl PathPen {
    pub(super) fn to(&mut self, p: (f64, f64)) {
        w!(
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
    pub(super) fn flush(&mut self, b: &mut Option<Bucket>) {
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
pub(super) fn line_path(l: &Line, m: &Map) -> String {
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

pub(super) fn draw_legend(s: &mut String, p: &Panel, m: &Map) {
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
    svg_rect(
        s,
        (bx, by, bw, bh),
        format_args!(
            "fill=\"#ffffff\" fill-opacity=\"0.92\" stroke=\"#a0a0a0\" stroke-width=\"0.8\""
        ),
    );
    for (k, (t, swatch)) in entries.iter().enumerate() {
        let cy = by + 3.0 + lh * (k as f64 + 0.5);
        let (x0, x1) = (bx + 5.0, bx + 5.0 + sw);
        match swatch {
            Swatch::Line(c, dsh, w) => {
                svg_line(s, (x0, cy), (x1, cy), &c.hex(), *w, &dsh.attr(*w));
            }
            Swatch::Marker(c, mk) => {
                let it = Markers::new("", vec![], *c).marker(*mk);
                draw_marker_px(s, &it, (x0 + x1) / 2.0, cy);
            }
            Swatch::Patch(c, o) => {
                svg_rect(
                    s,
                    (x0, cy - 5.0, sw, 10.0),
                    format_args!("fill=\"{}\" fill-opacity=\"{}\"", c.hex(), fmt(*o)),
                );
            }
            Swatch::Ring(c, dsh) => {
                svg_rect(
                    s,
                    (x0, cy - 5.0, sw, 10.0),
                    format_args!(
                        "fill=\"none\" stroke=\"{}\" stroke-width=\"1.2\"{}",
                        c.hex(),
                        dsh.attr(1.2)
                    ),
                );
            }
        }
        text(s, x1 + 6.0, cy + 4.0, TICK_FONT, Anchor::Start, None, t);
    }
}

pub(super) fn draw_marker_px(s: &mut String, mk: &Markers, px: f64, py: f64) {
    let c = mk.color.hex();
    let a = mk.size;
    match mk.marker {
        Marker::Cross | Marker::Plus => {
            // Two strokes: the diagonals of the marker's square, or its axes.
            let [a0, a1, b0, b1] = if mk.marker == Marker::Cross {
                [
                    (px - a, py - a),
                    (px + a, py + a),
                    (px - a, py + a),
                    (px + a, py - a),
                ]
            } else {
                [(px - a, py), (px + a, py), (px, py - a), (px, py + a)]
            };
            svg_path(
                s,
                format_args!(
                    "M{} {}L{} {}M{} {}L{} {}",
                    fmt(a0.0),
                    fmt(a0.1),
                    fmt(a1.0),
                    fmt(a1.1),
                    fmt(b0.0),
                    fmt(b0.1),
                    fmt(b1.0),
                    fmt(b1.1)
                ),
                format_args!("stroke=\"{c}\" stroke-width=\"1.4\" fill=\"none\""),
            );
        }
        Marker::Circle | Marker::Dot => {
            let fill = if mk.marker == Marker::Dot {
                c.as_str()
            } else {
                "none"
            };
            wln!(
                s,
                "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"{fill}\" stroke=\"{c}\" stroke-width=\"1.2\"/>",
                fmt(px),
                fmt(py),
                fmt(a)
            );
        }
    }
}
