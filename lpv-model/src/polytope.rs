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
        Error::check_len("scheduling vector Φ", n, phi.len())?;
        Error::check_len("weight vector μ", self.n_vertices(), mu.len())?;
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
            expand_weights(mu, m, eta1);
        }
        Ok(flags)
    }

    /// Σ μ_j ω_j into `phi` (the point the weights represent). Does not allocate.
    pub fn combine(&self, mu: &[f64], phi: &mut [f64]) -> Result<(), Error> {
        Error::check_len("weight vector μ", self.n_vertices(), mu.len())?;
        Error::check_len("scheduling vector Φ", self.n_params(), phi.len())?;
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

/// The polytopic weights of Eq. (10) of a box of `n = t.len()` parameters
/// at normalised coordinates `t` (0 at a parameter's lower bound, 1 at its
/// upper bound; not clamped) into `mu` (`2^n` entries), in Eq. (10)'s vertex
/// order: vertex `j` takes the upper bound of parameter `m` when bit `m` of
/// `j` is set, `μ_j = Π_m (t_m or 1 − t_m)`, the product taken in the order
/// of `m`. [`Polytope::weights`] is this at `t_m = (φ_m − lower_m)/(upper_m −
/// lower_m)`, clamped. Does not allocate.
///
/// # Panics
/// If `mu.len() != 2^t.len()` (the message names both).
#[track_caller]
pub fn box_weights_into(t: &[f64], mu: &mut [f64]) {
    assert_eq!(
        mu.len(),
        1usize << t.len(),
        "box_weights_into: {} weights for {} parameters (needs 2^{})",
        mu.len(),
        t.len(),
        t.len()
    );
    mu[0] = 1.0;
    for (m, &tm) in t.iter().enumerate() {
        expand_weights(mu, m, tm);
    }
}

/// Multiplies parameter `m`'s factor into the weights of its first `2^m`
/// vertices (`mu[..2^m]`, the product over parameters `0..m`), writing
/// `mu[..2^(m+1)]`: `η₁ = t` for the vertices at its upper bound, `1 − t`
/// for those at its lower bound.
fn expand_weights(mu: &mut [f64], m: usize, t: f64) {
    let eta0 = 1.0 - t;
    let half = 1usize << m;
    for j in 0..half {
        mu[j + half] = mu[j] * t;
        mu[j] *= eta0;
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
    fn box_weights_are_the_polytope_weights_and_the_products() {
        let p = Polytope::new(vec![0.0, -1.0, 2.0], vec![2.0, 1.0, 5.0]).unwrap();
        let phi = [0.3, 0.77, 4.1];
        let t: Vec<f64> = (0..3)
            .map(|m| (phi[m] - p.lower[m]) / (p.upper[m] - p.lower[m]))
            .collect();
        let (mut a, mut b) = ([0.0; 8], [0.0; 8]);
        p.weights(&phi, &mut a).unwrap();
        box_weights_into(&t, &mut b);
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
        // The product of the factors in parameter order, bit for bit.
        for (j, w) in b.iter().enumerate() {
            let prod: f64 = (0..3)
                .map(|m| if (j >> m) & 1 == 1 { t[m] } else { 1.0 - t[m] })
                .product();
            assert_eq!(w.to_bits(), prod.to_bits(), "vertex {j}");
        }
    }

    #[test]
    #[should_panic(expected = "3 weights for 2 parameters")]
    fn box_weights_of_the_wrong_length_panic() {
        box_weights_into(&[0.5, 0.5], &mut [0.0; 3]);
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
