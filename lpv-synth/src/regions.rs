//! Circular LMI regions from settling-time ranges (Eq. 31, Table 3), the
//! observer's disc (Sec. 6.1), and the association of shifting vertices with
//! regions (Sec. 5.2).
//!
//! # Eq. (31), as we read it
//!
//! The printed Eq. (31) lost symbols; the reading of `docs/paper-readings.md` is:
//!
//! * `τ̄ = −ln κ / T_min`, `τ̲ = −ln κ / T_max` — decay rates (s⁻¹) of the
//!   fastest and slowest admissible settling times to the `κ` band;
//! * `m = (τ̲ + τ̄)/2`, `χ̲ = m + p`, `χ̄ = m − p` (the overlap parameter
//!   `p < 0` pushes `χ̲` below and `χ̄` above the middle, so neighbouring
//!   regions overlap);
//! * for region `k` with compliance level `s_k ∈ [0, 1]`:
//!   `α_k = (1 − s_k) χ̲ + s_k τ̲`, `β_k = (1 − s_k) τ̄ + s_k χ̄`, i.e. the
//!   region holds the decay rates `[α_k, β_k]`; on the real axis it spans
//!   `[e^(−β_k Ts), e^(−α_k Ts)]`, so
//!   `ρ_k = (e^(−α_k Ts) − e^(−β_k Ts))/2` and `σ_k = ρ_k + e^(−β_k Ts)`.
//!
//! In Table 3's own order, `s_k = popcount(k − 1)/n_Ψ` (`k` 1-based):
//! `k = 1` (`s = 0`) is the fast region (decay 2.71 … 7.82 s⁻¹ for the
//! paper's inputs) and `k = 2^n_Ψ` (`s = 1`) the slow one (0.196 … 5.31 s⁻¹).
//! [`shifting_regions_table3`] returns them in that order and reproduces
//! Table 3 to the printed digits.
//!
//! # Which shifting vertex gets which region
//!
//! Eq. (30) defines `ψ_i = (ū_i² − (τ̂_F + ĝ)_i²)/ū_i²`: `ψ_i = 1` with no
//! load on joint `i`, `ψ_i = 0` when the compensated torque reaches the
//! saturation limit. Sec. 5.2 asks for *more compliance* (a slower closed
//! loop, less feedback effort) as the compensated torque grows, i.e. as `ψ_i`
//! falls. In the Eq. (10) ordering of the shifting polytope (0-based vertex
//! index `m`), `ψ_i` is at its lower bound (0, loaded) when bit `i` of `m` is
//! clear. So shifting vertex `m` gets the region whose compliance level is
//! `s = (number of ψ_i at their lower bound)/n_Ψ = (n_Ψ − popcount(m))/n_Ψ`:
//! vertex 0 (every joint near saturation) gets the slowest region, vertex
//! `2^n_Ψ − 1` (no load) the fastest. [`region_for_shifting_vertex`]
//! implements this; [`shifting_regions_by_vertex`] lists the regions in
//! shifting-vertex order, which is the order of `ControllerGains::regions`
//! and of the second index of `ControllerGains::k`. For `n_Ψ = 2` this is
//! Table 3 reversed.

use super::error::SynthError;
use lpv_runtime::gains::Disc;

/// A settling-time range `[t_min, t_max]` (s) to the `κ` band (Eq. 31).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettlingRange {
    /// Fastest admissible settling time, s.
    pub t_min: f64,
    /// Slowest admissible settling time, s.
    pub t_max: f64,
}

/// The inputs of Eq. (31) for the shifting controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShiftingRegionSpec {
    /// Closed-loop settling-time range, s (the paper: [0.5, 20]).
    pub settling: SettlingRange,
    /// Settling band κ as a fraction (the paper: 0.02 for 2 %).
    pub kappa: f64,
    /// Overlap parameter `p` of Eq. (31), s⁻¹ (the paper: −1.3; lower values
    /// mean more overlap).
    pub p: f64,
    /// Sampling time `Ts`, s.
    pub ts: f64,
    /// Number of shifting parameters `n_Ψ` (regions: `2^n_Ψ`).
    pub n_psi: usize,
}

/// A disc together with the decay-rate interval it was built from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecayRegion {
    /// Slowest decay rate `α` in the region, s⁻¹ (right edge `e^(−α Ts)`).
    pub alpha: f64,
    /// Fastest decay rate `β` in the region, s⁻¹ (left edge `e^(−β Ts)`).
    pub beta: f64,
    /// The disc on the discrete complex plane.
    pub disc: Disc,
}

/// Decay rate `−ln κ / T` (s⁻¹) of a first-order mode that settles to the
/// `κ` band in `T` seconds.
pub fn decay_rate(kappa: f64, t: f64) -> f64 {
    -kappa.ln() / t
}

/// The disc whose real-axis span is `[e^(−β Ts), e^(−α Ts)]` (Eq. 31a–b).
pub fn disc_from_decay(alpha: f64, beta: f64, ts: f64) -> Disc {
    let right = (-alpha * ts).exp();
    let left = (-beta * ts).exp();
    let rho = (right - left) / 2.0;
    Disc {
        sigma: rho + left,
        rho,
    }
}

/// The disc spanning `[left, right]` on the real axis.
pub fn disc_from_span(left: f64, right: f64) -> Disc {
    let rho = (right - left) / 2.0;
    Disc {
        sigma: left + rho,
        rho,
    }
}

fn check_spec(spec: &ShiftingRegionSpec) -> Result<(), SynthError> {
    let s = spec.settling;
    let bad =
        |what: &str, v: f64| SynthError::Input(format!("Eq. (31): {what} = {v} is not admissible"));
    if !(s.t_min.is_finite() && s.t_min > 0.0) {
        return Err(bad("settling time t_min (s)", s.t_min));
    }
    if !(s.t_max.is_finite() && s.t_max >= s.t_min) {
        return Err(bad("settling time t_max (s, must be ≥ t_min)", s.t_max));
    }
    if !(spec.kappa > 0.0 && spec.kappa < 1.0) {
        return Err(bad(
            "settling band kappa (a fraction in (0, 1))",
            spec.kappa,
        ));
    }
    if !(spec.ts.is_finite() && spec.ts > 0.0) {
        return Err(bad("sampling time Ts (s)", spec.ts));
    }
    if !spec.p.is_finite() {
        return Err(bad("overlap p (1/s)", spec.p));
    }
    if spec.n_psi > 16 {
        return Err(bad("number of shifting parameters", spec.n_psi as f64));
    }
    Ok(())
}

/// The region of compliance level `s ∈ [0, 1]` (0 = fastest, 1 = slowest), Eq. (31).
pub fn shifting_region(spec: &ShiftingRegionSpec, s: f64) -> Result<DecayRegion, SynthError> {
    check_spec(spec)?;
    let tau_hi = decay_rate(spec.kappa, spec.settling.t_min);
    let tau_lo = decay_rate(spec.kappa, spec.settling.t_max);
    let m = 0.5 * (tau_lo + tau_hi);
    let chi_lo = m + spec.p;
    let chi_hi = m - spec.p;
    let alpha = (1.0 - s) * chi_lo + s * tau_lo;
    let beta = (1.0 - s) * tau_hi + s * chi_hi;
    if !(alpha > 0.0 && beta > alpha) {
        return Err(SynthError::Input(format!(
            "Eq. (31): the region of compliance level s = {s} has decay rates [{alpha}, {beta}] 1/s, \
             which is empty or not stable; choose p in ({}, {}) 1/s or a wider settling range",
            -m,
            0.5 * (tau_hi - tau_lo)
        )));
    }
    Ok(DecayRegion {
        alpha,
        beta,
        disc: disc_from_decay(alpha, beta, spec.ts),
    })
}

/// Compliance level of Table 3's region `k` (0-based): `popcount(k)/n_Ψ`.
pub fn table3_level(k: usize, n_psi: usize) -> f64 {
    if n_psi == 0 {
        0.0
    } else {
        f64::from(k.count_ones()) / n_psi as f64
    }
}

/// Compliance level of shifting vertex `m` (0-based, Eq. 10 order): the
/// fraction of shifting parameters at their lower (loaded) bound,
/// `(n_Ψ − popcount(m))/n_Ψ`. See the module docs.
pub fn shifting_vertex_level(m: usize, n_psi: usize) -> f64 {
    if n_psi == 0 {
        0.0
    } else {
        (n_psi as f64 - f64::from(m.count_ones())) / n_psi as f64
    }
}

/// The `2^n_Ψ` regions in Table 3's order (region `k` has level `popcount(k)/n_Ψ`).
pub fn shifting_regions_table3(spec: &ShiftingRegionSpec) -> Result<Vec<DecayRegion>, SynthError> {
    (0..1usize << spec.n_psi)
        .map(|k| shifting_region(spec, table3_level(k, spec.n_psi)))
        .collect()
}

/// The region of shifting vertex `m` (0-based): level `(n_Ψ − popcount(m))/n_Ψ`.
pub fn region_for_shifting_vertex(
    spec: &ShiftingRegionSpec,
    m: usize,
) -> Result<DecayRegion, SynthError> {
    shifting_region(spec, shifting_vertex_level(m, spec.n_psi))
}

/// The `2^n_Ψ` regions in shifting-vertex order: entry `m` is the region of
/// shifting vertex `m` (the order of `ControllerGains::regions`).
pub fn shifting_regions_by_vertex(
    spec: &ShiftingRegionSpec,
) -> Result<Vec<DecayRegion>, SynthError> {
    (0..1usize << spec.n_psi)
        .map(|m| region_for_shifting_vertex(spec, m))
        .collect()
}

/// The single region of a static controller over a settling range (Sec. 6.2.3):
/// decay rates `[τ̲, τ̄]` of its own range.
pub fn static_region(
    settling: SettlingRange,
    kappa: f64,
    ts: f64,
) -> Result<DecayRegion, SynthError> {
    check_spec(&ShiftingRegionSpec {
        settling,
        kappa,
        p: 0.0,
        ts,
        n_psi: 0,
    })?;
    let alpha = decay_rate(kappa, settling.t_max);
    let beta = decay_rate(kappa, settling.t_min);
    Ok(DecayRegion {
        alpha,
        beta,
        disc: disc_from_decay(alpha, beta, ts),
    })
}

/// The observer's disc (Sec. 6.1, Table 3): real-axis span
/// `[left_edge, e^(−speed_factor · β_slowest · Ts)]`, where `β_slowest` is the
/// fast edge (largest decay rate) of the slowest shifting region, so the
/// observer's dominant poles are `speed_factor` times faster than that edge.
/// `left_edge` (the paper: 0.01) keeps the observer poles in the right half plane.
pub fn observer_disc(
    spec: &ShiftingRegionSpec,
    speed_factor: f64,
    left_edge: f64,
) -> Result<Disc, SynthError> {
    let slow = shifting_region(spec, 1.0)?;
    let right = (-speed_factor * slow.beta * spec.ts).exp();
    if !(speed_factor > 0.0 && left_edge >= 0.0 && left_edge < right) {
        return Err(SynthError::Input(format!(
            "observer disc: left edge {left_edge} must lie in [0, {right}) (the right edge from speed factor {speed_factor})"
        )));
    }
    Ok(disc_from_span(left_edge, right))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> ShiftingRegionSpec {
        ShiftingRegionSpec {
            settling: SettlingRange {
                t_min: 0.5,
                t_max: 20.0,
            },
            kappa: 0.02,
            p: -1.3,
            ts: 0.01,
            n_psi: 2,
        }
    }

    #[test]
    fn vertex_levels_are_reversed_table3() {
        for m in 0..4 {
            assert_eq!(shifting_vertex_level(m, 2), table3_level(3 - m, 2));
        }
        assert_eq!(shifting_vertex_level(0, 2), 1.0);
        assert_eq!(shifting_vertex_level(3, 2), 0.0);
    }

    #[test]
    fn region_contains_its_decay_span() {
        let r = shifting_region(&paper(), 0.5).unwrap();
        let right = (-r.alpha * 0.01f64).exp();
        let left = (-r.beta * 0.01f64).exp();
        assert!((r.disc.sigma + r.disc.rho - right).abs() < 1e-15);
        assert!((r.disc.sigma - r.disc.rho - left).abs() < 1e-15);
    }

    #[test]
    fn bad_overlap_is_an_error() {
        let mut s = paper();
        s.p = 10.0;
        assert!(shifting_region(&s, 0.0).is_err());
    }
}
