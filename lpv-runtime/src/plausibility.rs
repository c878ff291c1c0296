//! [`Plausibility`]: the measurement-plausibility thresholds of the runtime
//! (the runtime's module docs, "Bad data").

use crate::{Error, Result};

/// The measurement-plausibility thresholds of the runtime (module docs,
/// "Bad data"): a measurement `y_r` outside `[y_min[r], y_max[r]]` is a
/// fault; an estimate `x̂_j` outside `[x_min[j], x_max[j]]` is projected onto
/// that interval. Units those of `x = [q̇; q]` (rad/s, rad) and of `y = C x`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plausibility {
    /// Lower bounds of the estimate, `n_x`.
    pub x_min: Vec<f64>,
    /// Upper bounds of the estimate, `n_x`.
    pub x_max: Vec<f64>,
    /// Lower bounds of a plausible measurement, `n_y`.
    pub y_min: Vec<f64>,
    /// Upper bounds of a plausible measurement, `n_y`.
    pub y_max: Vec<f64>,
}

impl Plausibility {
    /// The thresholds of a design's state box `[min, max]` (`n_x` entries,
    /// Eq. 3 order) and output matrix `c` (row-major, `n_y × n_x`): the box
    /// widened by half its width on each side (at least 1e-9), and its image
    /// under `C` for the measurements.
    pub fn from_state_box(c: &[f64], ny: usize, min: &[f64], max: &[f64]) -> Result<Plausibility> {
        let nx = min.len();
        if max.len() != nx || c.len() != ny * nx {
            return Err(Error::Dimension {
                what: "state box".into(),
                expected: c.len().checked_div(ny).unwrap_or(0),
                got: min.len().min(max.len()),
            });
        }
        let (mut x_min, mut x_max) = (vec![0.0; nx], vec![0.0; nx]);
        for j in 0..nx {
            if !(min[j].is_finite() && max[j].is_finite() && min[j] <= max[j]) {
                return Err(Error::Invalid {
                    what: "state box".into(),
                    message: format!(
                        "state {j}: [{}, {}] is not a finite interval",
                        min[j], max[j]
                    ),
                });
            }
            let half = 0.5 * (max[j] - min[j]).max(1e-9);
            x_min[j] = min[j] - half;
            x_max[j] = max[j] + half;
        }
        let (mut y_min, mut y_max) = (vec![0.0; ny], vec![0.0; ny]);
        for r in 0..ny {
            let (mut lo, mut hi) = (0.0, 0.0);
            for j in 0..nx {
                let c = c[r * nx + j];
                let (a, b) = (c * x_min[j], c * x_max[j]);
                lo += a.min(b);
                hi += a.max(b);
            }
            y_min[r] = lo;
            y_max[r] = hi;
        }
        Ok(Plausibility {
            x_min,
            x_max,
            y_min,
            y_max,
        })
    }

    pub(crate) fn check(&self, nx: usize, ny: usize) -> Result<()> {
        for (what, lo, hi, len) in [
            ("plausibility.x", &self.x_min, &self.x_max, nx),
            ("plausibility.y", &self.y_min, &self.y_max, ny),
        ] {
            if lo.len() != len || hi.len() != len {
                return Err(Error::Dimension {
                    what: format!("{what}_min / {what}_max"),
                    expected: len,
                    got: lo.len().min(hi.len()),
                });
            }
            for (j, (a, b)) in lo.iter().zip(hi).enumerate() {
                if !(a.is_finite() && b.is_finite() && a <= b) {
                    return Err(Error::Invalid {
                        what: format!("{what}_min[{j}] / {what}_max[{j}]"),
                        message: format!("[{a}, {b}] is not a finite interval"),
                    });
                }
            }
        }
        Ok(())
    }
}
