//! Box polytopes of scheduling parameters: vertices in Eq. (10) order and the
//! interpolation weights μ(Φ) (Eqs. 6–10); the same type serves the shifting
//! parameters Ψ ∈ [0, 1]^N and their weights ν (Eqs. 28, 30).

use crate::error::Error;

/// Most parameters a polytope may have (its vertex count is `2^n`).
pub const MAX_PARAMS: usize = 30;

/// Which parameters were outside their interval (or not a number) when the
/// weights were computed. Bit `m` stands for parameter `m` (0-based).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ClampFlags {
    /// Parameters below their lower bound, clamped to it.
    pub below: u32,
    /// Parameters above their upper bound, clamped to it.
    pub above: u32,
    /// Parameters that were NaN; their weights were split evenly (η₀ = η₁ = ½),
    /// i.e. the parameter was taken at the middle of its interval.
    pub invalid: u32,
}

impl ClampFlags {
    /// True when every parameter was inside its interval.
    pub fn is_clean(&self) -> bool {
        self.below == 0 && self.above == 0 && self.invalid == 0
    }
    /// True when parameter `m` was clamped or invalid.
    pub fn is_flagged(&self, m: usize) -> bool {
        ((self.below | self.above | self.invalid) >> m) & 1 == 1
    }
}

/// An axis-aligned box `[lower_m, upper_m]` of `n` parameters and its `2^n`
/// vertices.
///
/// Vertex ordering (Eq. 10): vertex `n` (1-based) takes for parameter `m`
/// (1-based) the lower bound when `mod(n, 2^m) ∈ {1, …, 2^(m−1)}`, else the
/// upper bound. With 0-based indices: vertex `j` takes the upper bound of
/// parameter `m` exactly when bit `m` of `j` is set. Hence vertex 0 is all-lower
/// and parameter 0 alternates fastest.
#[derive(Debug, Clone, PartialEq)]
pub struct Polytope {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Polytope {
    /// A box from its bounds. Errors if the lengths differ, a bound is not
    /// finite, `lower > upper`, or there are more than [`MAX_PARAMS`] parameters.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self, Error> {
        if lower.len() != upper.len() {
            return Err(Error::Dimension {
                what: "polytope upper bounds",
                expected: lower.len(),
                got: upper.len(),
            });
        }
        if lower.len() > MAX_PARAMS {
            return Err(Error::Invalid(format!(
                "a polytope of {} parameters has 2^{} vertices; at most {MAX_PARAMS} parameters are supported",
                lower.len(),
                lower.len()
            )));
        }
        for (m, (l, u)) in lower.iter().zip(&upper).enumerate() {
            if !l.is_finite() || !u.is_finite() || l > u {
                return Err(Error::Invalid(format!(
                    "polytope parameter {} has bounds [{l}, {u}], which is not a finite interval",
                    m + 1
                )));
            }
        }
        Ok(Polytope { lower, upper })
    }

    /// The unit box `[0, 1]^n` of shifting parameters Ψ (Eqs. 28, 30).
    pub fn unit(n: usize) -> Result<Self, Error> {
        Self::new(vec![0.0; n], vec![1.0; n])
    }

    /// Number of parameters `n`.
    pub fn n_params(&self) -> usize {
        self.lower.len()
    }

    /// Number of vertices `2^n`.
    pub fn n_vertices(&self) -> usize {
        1usize << self.lower.len()
    }

    /// Lower bounds.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper bounds.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// Whether vertex `j` (0-based) takes the upper bound of parameter `m`.
    pub fn is_upper(j: usize, m: usize) -> bool {
        (j >> m) & 1 == 1
    }

    /// Writes vertex `j` (0-based, Eq. 10 order) into `out` (length `n`).
    pub fn vertex_into(&self, j: usize, out: &mut [f64]) {
        for (m, o) in out.iter_mut().enumerate().take(self.n_params()) {
            *o = if Self::is_upper(j, m) {
                self.upper[m]
            } else {
                self.lower[m]
            };
        }
    }

    /// Vertex `j` (0-based, Eq. 10 order).
    pub fn vertex(&self, j: usize) -> Vec<f64> {
        let mut v = vec![0.0; self.n_params()];
        self.vertex_into(j, &mut v);
        v
    }

    /// All vertices ω₁ … ω_{2^n} in Eq. (10) order.
    pub fn vertices(&self) -> Vec<Vec<f64>> {
        (0..self.n_vertices()).map(|j| self.vertex(j)).collect()
    }

    /// The polytopic weights μ(Φ) of Eq. (10): `μ_j = Π_m η^m`, with
    /// `η₀^m = (upper_m − φ_m)/(upper_m − lower_m)` for vertices at the lower
    /// bound of `m` and `η₁^m = 1 − η₀^m` for those at the upper bound.
    ///
    /// Σμ = 1, μ ≥ 0, and Σ μ_j ω_j = Φ for Φ in the box. A φ outside its
    /// interval is clamped to it and flagged; a NaN φ is taken at the middle
    /// and flagged `invalid`. A degenerate interval (`lower = upper`) gives all
    /// weight to its lower-bound vertices. Does not allocate.
    ///
    /// Errors only on a length mismatch (`phi` must have `n` entries, `mu` `2^n`).
    pub fn weights(&self, phi: &[f64], mu: &mut [f64]) -> Result<ClampFlags, Error> {
        let n = self.n_params();
        if phi.len() != n {
            return Err(Error::Dimension {
                what: "scheduling vector Φ",
                expected: n,
                got: phi.len(),
            });
        }
        if mu.len() != self.n_vertices() {
            return Err(Error::Dimension {
                what: "weight vector μ",
                expected: self.n_vertices(),
                got: mu.len(),
            });
        }
        let mut flags = ClampFlags::default();
        mu[0] = 1.0;
        for (m, &phi_m) in phi.iter().enumerate() {
            let (lo, hi) = (self.lower[m], self.upper[m]);
            let mut p = phi_m;
            if p.is_nan() {
                flags.invalid |= 1 << m;
                p = 0.5 * (lo + hi);
            } else if p < lo {
                flags.below |= 1 << m;
                p = lo;
            } else if p > hi {
                flags.above |= 1 << m;
                p = hi;
            }
            let width = hi - lo;
            let eta1 = if width > 0.0 {
                ((p - lo) / width).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let eta0 = 1.0 - eta1;
            let half = 1usize << m;
            for j in 0..half {
                mu[j + half] = mu[j] * eta1;
                mu[j] *= eta0;
            }
        }
        Ok(flags)
    }

    /// Σ μ_j ω_j into `phi` (the point the weights represent). Does not allocate.
    pub fn combine(&self, mu: &[f64], phi: &mut [f64]) -> Result<(), Error> {
        if mu.len() != self.n_vertices() {
            return Err(Error::Dimension {
                what: "weight vector μ",
                expected: self.n_vertices(),
                got: mu.len(),
            });
        }
        if phi.len() != self.n_params() {
            return Err(Error::Dimension {
                what: "scheduling vector Φ",
                expected: self.n_params(),
                got: phi.len(),
            });
        }
        for (m, p) in phi.iter_mut().enumerate() {
            *p = mu
                .iter()
                .enumerate()
                .map(|(j, w)| {
                    w * if Self::is_upper(j, m) {
                        self.upper[m]
                    } else {
                        self.lower[m]
                    }
                })
                .sum();
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq10_order() {
        let p = Polytope::new(vec![0.0, 10.0], vec![1.0, 20.0]).unwrap();
        assert_eq!(
            p.vertices(),
            vec![
                vec![0.0, 10.0],
                vec![1.0, 10.0],
                vec![0.0, 20.0],
                vec![1.0, 20.0]
            ]
        );
        // Eq. (10) literally, 1-based n and m.
        let p3 = Polytope::new(vec![0.0; 3], vec![1.0; 3]).unwrap();
        for n in 1..=8usize {
            for m in 1..=3usize {
                let r = n % (1 << m);
                let lower = (1..=(1 << (m - 1))).contains(&r);
                assert_eq!(p3.vertex(n - 1)[m - 1] == 0.0, lower, "n={n} m={m}");
            }
        }
    }

    #[test]
    fn weights_clamp_and_flag() {
        let p = Polytope::new(vec![0.0, -1.0], vec![2.0, 1.0]).unwrap();
        let mut mu = [0.0; 4];
        let f = p.weights(&[3.0, -2.0], &mut mu).unwrap();
        assert_eq!(f.above, 1);
        assert_eq!(f.below, 2);
        assert_eq!(mu, [0.0, 1.0, 0.0, 0.0]);
        let f = p.weights(&[f64::NAN, 0.0], &mut mu).unwrap();
        assert_eq!(f.invalid, 1);
        assert!((mu.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!(p.weights(&[0.0], &mut mu).is_err());
        assert!(Polytope::new(vec![1.0], vec![0.0]).is_err());
    }
}
