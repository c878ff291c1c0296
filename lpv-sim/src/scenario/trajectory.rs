//! Joint trajectories from CSV files, interpolated by cubic splines.
//!
//! # File format
//!
//! ```text
//! # comment lines (starting with `#`) and blank lines are skipped
//! t, q1, q2, q3
//! 0.0, 0.0, 0.5, -0.3
//! 0.5, 0.1, 0.52, -0.31
//! ...
//! ```
//!
//! The first other line is a header row naming the columns: the time and
//! one column per joint, in chain order (the names are free; their count is
//! checked). Then one row per knot: time `t` in s, strictly increasing, and
//! the joint positions in **rad**. Fields are separated by commas,
//! surrounding blanks ignored. At least 2 rows.
//!
//! # Interpolation
//!
//! Per joint, a cubic spline through the knots (C² inside the data range),
//! with one of two end conditions ([`SplineEnds`]):
//!
//! - **not-a-knot** (the default; de Boor's, scipy's `CubicSpline` default):
//!   the third derivative is continuous at the second and the next-to-last
//!   knots. It reproduces any cubic polynomial exactly. With 3 knots it is
//!   the parabola through them, with 2 the straight line.
//! - **clamped**: zero velocity at the first and last knots, so the
//!   reference with its holds (below) is C¹ over all time.
//!
//! Before the first knot the trajectory holds the first knot's positions,
//! after the last the last's, with zero velocity and acceleration. With
//! not-a-knot ends a trajectory that does not start and end at rest thus has
//! a velocity step at its ends (choose clamped ends, or end the file at
//! rest, if that matters).
//!
//! Evaluation ([`Trajectory::eval`]) finds the interval by bisection and
//! returns the position, velocity and acceleration of the spline, exactly
//! (not by differences); it allocates nothing.

use crate::error::{Error, Result};
use std::path::Path;

/// End conditions of the spline (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SplineEnds {
    /// Continuous third derivative at the second and next-to-last knots.
    #[default]
    NotAKnot,
    /// Zero first derivative at the first and last knots.
    Clamped,
}

impl SplineEnds {
    /// The name used in scenario files (`"not-a-knot"`, `"clamped"`).
    pub fn name(self) -> &'static str {
        match self {
            SplineEnds::NotAKnot => "not-a-knot",
            SplineEnds::Clamped => "clamped",
        }
    }
}

/// A joint trajectory: knots and, per interval and joint, the cubic's
/// coefficients.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Where it was read from (the CSV path, or the name given).
    pub source: String,
    /// Knot times, s, strictly increasing.
    pub t: Vec<f64>,
    /// Knot positions, rad: `q[k * n + j]` for knot `k`, joint `j`.
    pub q: Vec<f64>,
    /// End conditions.
    pub ends: SplineEnds,
    n: usize,
    /// `coef[(k * n + j) * 4 ..][..4]`: on `[t_k, t_{k+1}]`, with `s = t − t_k`,
    /// `q_j = c0 + c1 s + c2 s² + c3 s³`.
    coef: Vec<f64>,
}

fn csv_error(source: &str, line: usize, message: impl Into<String>) -> Error {
    Error::Csv {
        file: source.to_string(),
        line,
        message: message.into(),
    }
}

impl Trajectory {
    /// Reads a CSV trajectory file for `n` joints.
    pub fn from_csv_file(path: &Path, n: usize, ends: SplineEnds) -> Result<Trajectory> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| csv_error(&name, 0, format!("cannot read the trajectory file: {e}")))?;
        Self::from_csv_str(&text, &name, n, ends)
    }

    /// Parses CSV text (module docs) for `n` joints; `source` names it in
    /// errors, which also give the 1-based line at fault (0: the whole file).
    pub fn from_csv_str(
        text: &str,
        source: &str,
        n: usize,
        ends: SplineEnds,
    ) -> Result<Trajectory> {
        let cols = n + 1;
        let mut header_seen = false;
        let mut t: Vec<f64> = Vec::new();
        let mut q: Vec<f64> = Vec::new();
        let mut last_line = 0;
        for (idx, raw) in text.lines().enumerate() {
            let line = idx + 1;
            let l = raw.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = l.split(',').map(str::trim).collect();
            if !header_seen {
                header_seen = true;
                last_line = line;
                if fields.len() != cols {
                    return Err(csv_error(
                        source,
                        line,
                        format!(
                            "the header has {} columns, expected {cols} (t and one per joint: t, q1..q{n})",
                            fields.len()
                        ),
                    ));
                }
                if fields.iter().all(|f| f.parse::<f64>().is_ok()) {
                    return Err(csv_error(
                        source,
                        line,
                        format!("the first row must be a header naming the columns (t, q1..q{n}); found numbers"),
                    ));
                }
                continue;
            }
            if fields.len() != cols {
                return Err(csv_error(
                    source,
                    line,
                    format!(
                        "has {} columns, expected {cols} (t, q1..q{n})",
                        fields.len()
                    ),
                ));
            }
            for (c, f) in fields.iter().enumerate() {
                let what = if c == 0 {
                    "t".to_string()
                } else {
                    format!("q{c}")
                };
                let v: f64 = f.parse().map_err(|_| {
                    csv_error(
                        source,
                        line,
                        format!("column {what}: `{f}` is not a number"),
                    )
                })?;
                if !v.is_finite() {
                    return Err(csv_error(
                        source,
                        line,
                        format!("column {what}: {f} is not a finite number"),
                    ));
                }
                if c == 0 {
                    if let Some(&prev) = t.last() {
                        if v <= prev {
                            return Err(csv_error(
                                source,
                                line,
                                format!("t = {v} s is not after the previous row's t = {prev} s (times must increase strictly)"),
                            ));
                        }
                    }
                    t.push(v);
                } else {
                    q.push(v);
                }
            }
            last_line = line;
        }
        if !header_seen {
            return Err(csv_error(
                source,
                0,
                format!("the file is empty: expected a header (t, q1..q{n}) and at least 2 rows"),
            ));
        }
        if t.len() < 2 {
            return Err(csv_error(
                source,
                last_line,
                format!("has {} data row(s); a trajectory needs at least 2", t.len()),
            ));
        }
        Self::from_knots(source, t, q, n, ends).map_err(|m| csv_error(source, 0, m))
    }

    /// A spline through knots `t` (s, strictly increasing, at least 2) and
    /// positions `q` (rad, row-major `len(t) × n`). `Err` with a message if
    /// the knots are not usable.
    pub fn from_knots(
        source: &str,
        t: Vec<f64>,
        q: Vec<f64>,
        n: usize,
        ends: SplineEnds,
    ) -> std::result::Result<Trajectory, String> {
        let m = t.len();
        if m < 2 {
            return Err(format!("{m} knots; a trajectory needs at least 2"));
        }
        if q.len() != m * n {
            return Err(format!("{} positions for {m} knots of {n} joints", q.len()));
        }
        if t.iter().chain(&q).any(|v| !v.is_finite()) {
            return Err("a knot is not finite".into());
        }
        if let Some(k) = t.windows(2).position(|w| w[1] <= w[0]) {
            return Err(format!(
                "knot {} is not after knot {k}: times must increase strictly",
                k + 1
            ));
        }
        let mut coef = vec![0.0; (m - 1) * n * 4];
        let mut y = vec![0.0; m];
        let mut s = vec![0.0; m];
        let mut work = SplineWork::new(m);
        for j in 0..n {
            for k in 0..m {
                y[k] = q[k * n + j];
            }
            slopes(&t, &y, ends, &mut work, &mut s);
            for k in 0..m - 1 {
                let h = t[k + 1] - t[k];
                let d = (y[k + 1] - y[k]) / h;
                let c = &mut coef[(k * n + j) * 4..(k * n + j) * 4 + 4];
                c[0] = y[k];
                c[1] = s[k];
                c[2] = (3.0 * d - 2.0 * s[k] - s[k + 1]) / h;
                c[3] = (s[k] + s[k + 1] - 2.0 * d) / (h * h);
            }
        }
        if coef.iter().any(|v| !v.is_finite()) {
            return Err(
                "the spline's coefficients overflow (knots too close for their values)".into(),
            );
        }
        Ok(Trajectory {
            source: source.to_string(),
            t,
            q,
            ends,
            n,
            coef,
        })
    }

    /// Number of joints.
    pub fn n_joints(&self) -> usize {
        self.n
    }

    /// First and last knot times, s.
    pub fn span(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }

    /// Position (rad), velocity (rad/s) and acceleration (rad/s²) of every
    /// joint at time `t` (s), into the slices given (each `n` long, or
    /// shorter to skip joints). Held at the ends (module docs); a NaN `t`
    /// gives NaN. No allocation.
    pub fn eval(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let n = self.n;
        let m = self.t.len();
        let hold = |k: usize, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]| {
            for (j, o) in q.iter_mut().enumerate().take(n) {
                *o = self.q[k * n + j];
            }
            qd.iter_mut().take(n).for_each(|v| *v = 0.0);
            qdd.iter_mut().take(n).for_each(|v| *v = 0.0);
        };
        if t.is_nan() {
            for o in q.iter_mut().chain(qd.iter_mut()).chain(qdd.iter_mut()) {
                *o = f64::NAN;
            }
            return;
        }
        if t <= self.t[0] {
            return hold(0, q, qd, qdd);
        }
        if t >= self.t[m - 1] {
            return hold(m - 1, q, qd, qdd);
        }
        // The interval k with t_k <= t < t_{k+1}.
        let k = self.t.partition_point(|&x| x <= t) - 1;
        let s = t - self.t[k];
        for j in 0..n {
            let c = &self.coef[(k * n + j) * 4..(k * n + j) * 4 + 4];
            if let Some(o) = q.get_mut(j) {
                *o = c[0] + s * (c[1] + s * (c[2] + s * c[3]));
            }
            if let Some(o) = qd.get_mut(j) {
                *o = c[1] + s * (2.0 * c[2] + 3.0 * s * c[3]);
            }
            if let Some(o) = qdd.get_mut(j) {
                *o = 2.0 * c[2] + 6.0 * s * c[3];
            }
        }
    }

    /// Positions only (rad) at time `t`; see [`Trajectory::eval`].
    pub fn positions(&self, t: f64, q: &mut [f64]) {
        self.eval(t, q, &mut [], &mut []);
    }
}

/// Scratch of the tridiagonal solve.
struct SplineWork {
    sub: Vec<f64>,
    diag: Vec<f64>,
    sup: Vec<f64>,
    sup2: Vec<f64>,
}

impl SplineWork {
    fn new(m: usize) -> SplineWork {
        SplineWork {
            sub: vec![0.0; m],
            diag: vec![0.0; m],
            sup: vec![0.0; m],
            sup2: vec![0.0; m],
        }
    }
}

/// The knot slopes `s_k` of the cubic spline through `(x_k, y_k)` with the
/// given ends, into `s` (the C² conditions in slope form, as in de Boor and
/// scipy's `CubicSpline`).
fn slopes(x: &[f64], y: &[f64], ends: SplineEnds, w: &mut SplineWork, s: &mut [f64]) {
    let m = x.len();
    let h = |k: usize| x[k + 1] - x[k];
    let d = |k: usize| (y[k + 1] - y[k]) / (x[k + 1] - x[k]);
    if m == 2 {
        match ends {
            SplineEnds::NotAKnot => {
                s[0] = d(0);
                s[1] = d(0);
            }
            SplineEnds::Clamped => {
                s[0] = 0.0;
                s[1] = 0.0;
            }
        }
        return;
    }
    if m == 3 && ends == SplineEnds::NotAKnot {
        // The parabola through the three knots.
        let (h0, h1) = (h(0), h(1));
        let (d0, d1) = (d(0), d(1));
        let c2 = (d1 - d0) / (h0 + h1); // half the second derivative
        s[0] = d0 - c2 * h0;
        s[1] = d0 + c2 * h0;
        s[2] = d1 + c2 * h1;
        return;
    }
    // Interior rows: h_k s_{k−1} + 2(h_{k−1} + h_k) s_k + h_{k−1} s_{k+1}
    //              = 3 (h_k d_{k−1} + h_{k−1} d_k).
    for k in 1..m - 1 {
        w.sub[k] = h(k);
        w.diag[k] = 2.0 * (h(k - 1) + h(k));
        w.sup[k] = h(k - 1);
        s[k] = 3.0 * (h(k) * d(k - 1) + h(k - 1) * d(k));
    }
    match ends {
        SplineEnds::Clamped => {
            w.diag[0] = 1.0;
            w.sup[0] = 0.0;
            s[0] = 0.0;
            w.sub[m - 1] = 0.0;
            w.diag[m - 1] = 1.0;
            s[m - 1] = 0.0;
        }
        SplineEnds::NotAKnot => {
            let (h0, h1) = (h(0), h(1));
            let e = x[2] - x[0];
            w.diag[0] = h1;
            w.sup[0] = e;
            s[0] = ((h0 + 2.0 * e) * h1 * d(0) + h0 * h0 * d(1)) / e;
            let (ha, hb) = (h(m - 2), h(m - 3)); // last and next-to-last spans
            let e = x[m - 1] - x[m - 3];
            w.sub[m - 1] = e;
            w.diag[m - 1] = hb;
            s[m - 1] = (ha * ha * d(m - 3) + (2.0 * e + ha) * hb * d(m - 2)) / e;
        }
    }
    solve_tridiagonal(w, s);
}

/// Solves the tridiagonal system `(sub, diag, sup)` in place of `b`, by
/// Gaussian elimination with partial pivoting (LAPACK `gtsv`'s scheme: a
/// row swap fills a second super-diagonal). The not-a-knot rows are not
/// diagonally dominant, hence the pivoting.
fn solve_tridiagonal(w: &mut SplineWork, b: &mut [f64]) {
    let m = b.len();
    let (dl, d, du, du2) = (&mut w.sub, &mut w.diag, &mut w.sup, &mut w.sup2);
    // Row k holds dl[k] (col k−1), d[k] (col k), du[k] (col k+1), du2[k] (col k+2).
    for v in du2.iter_mut() {
        *v = 0.0;
    }
    for k in 0..m - 1 {
        // Eliminate the sub-diagonal entry of row k+1 (column k).
        let a = dl[k + 1];
        if d[k].abs() >= a.abs() {
            if d[k] != 0.0 {
                let f = a / d[k];
                d[k + 1] -= f * du[k];
                if k + 2 < m {
                    du[k + 1] -= f * du2[k];
                }
                b[k + 1] -= f * b[k];
            }
            dl[k + 1] = 0.0;
        } else {
            // Swap rows k and k+1.
            let f = d[k] / a;
            d[k] = a;
            let tmp = d[k + 1];
            d[k + 1] = du[k] - f * tmp;
            if k + 2 < m {
                du2[k] = du[k + 1];
                du[k + 1] = -f * du2[k];
            }
            du[k] = tmp;
            b.swap(k, k + 1);
            b[k + 1] -= f * b[k];
            dl[k + 1] = 0.0;
        }
    }
    // Back substitution.
    for k in (0..m).rev() {
        let mut v = b[k];
        if k + 1 < m {
            v -= du[k] * b[k + 1];
        }
        if k + 2 < m {
            v -= du2[k] * b[k + 2];
        }
        b[k] = v / d[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tridiagonal_solve_matches_a_dense_solve() {
        // A non-dominant system that needs pivoting.
        let m = 6;
        let mut w = SplineWork::new(m);
        let sub = [0.0, 3.0, 1.0, 4.0, 1.0, 5.0];
        let diag = [0.1, 1.0, 0.2, 2.0, 0.3, 1.0];
        let sup = [2.0, 1.0, 3.0, 1.0, 2.0, 0.0];
        w.sub.copy_from_slice(&sub);
        w.diag.copy_from_slice(&diag);
        w.sup.copy_from_slice(&sup);
        let x_true = [1.0, -2.0, 0.5, 3.0, -1.0, 2.0];
        let mut b = [0.0; 6];
        for k in 0..m {
            b[k] = diag[k] * x_true[k];
            if k > 0 {
                b[k] += sub[k] * x_true[k - 1];
            }
            if k + 1 < m {
                b[k] += sup[k] * x_true[k + 1];
            }
        }
        solve_tridiagonal(&mut w, &mut b);
        for k in 0..m {
            assert!(
                (b[k] - x_true[k]).abs() < 1e-12,
                "{k}: {} vs {}",
                b[k],
                x_true[k]
            );
        }
    }
}
