//! One set of axes and its items.

use super::items::*;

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
    pub(super) fn extents(&self) -> Option<(f64, f64, f64, f64)> {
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
pub(super) struct Extents {
    pub(super) x: Option<(f64, f64)>,
    pub(super) y: Option<(f64, f64)>,
}

impl Extents {
    pub(super) fn add(&mut self, x: f64, y: f64) {
        if x.is_finite() && y.is_finite() {
            self.add_x(x);
            self.add_y(y);
        }
    }
    pub(super) fn add_x(&mut self, x: f64) {
        if x.is_finite() {
            self.x = Some(self.x.map_or((x, x), |(a, b)| (a.min(x), b.max(x))));
        }
    }
    pub(super) fn add_y(&mut self, y: f64) {
        if y.is_finite() {
            self.y = Some(self.y.map_or((y, y), |(a, b)| (a.min(y), b.max(y))));
        }
    }
    pub(super) fn get(&self) -> Option<(f64, f64, f64, f64)> {
        match (self.x, self.y) {
            (Some((x0, x1)), Some((y0, y1))) => Some((x0, x1, y0, y1)),
            (Some((x0, x1)), None) => Some((x0, x1, -1.0, 1.0)),
            _ => None,
        }
    }
}
