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

mod draw;
mod items;
mod panel;
mod text;

use draw::*;
pub use items::*;
pub use panel::Panel;
use text::*;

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
        wln!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\">",
            fmt(w),
            fmt(h),
            fmt(w),
            fmt(h)
        );
        wln!(
            s,
            "<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"#ffffff\"/>",
            fmt(w),
            fmt(h)
        );
        wln!(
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

#[cfg(test)]
mod tests;
