//! The active compensation of PD + AC under a loop delay: the disturbance
//! estimate τ̂_F (Eq. 13) predicted over the periods the compensation of
//! Eq. (27) lags it.
//!
//! # The lag
//!
//! τ̂_F(k) estimates the disturbance over `[t_{k−1}, t_k]`; with a loop delay
//! of `d` periods its compensation acts over `[t_{k+d}, t_{k+d+1}]`, `d + 1`
//! periods later instead of one. A first-order extrapolation over the `d`
//! extra periods,
//!
//! `τ̂_p(k) = τ̂_F(k) + α d D(k)`,
//! `D(k) = β D(k−1) + (1 − β) (τ̂_F(k) − τ̂_F(k−s)) / s`
//!
//! (the rate over `s` = 1 or 2 periods; β = 0: no low-pass, `0 < β < 1`: a
//! first-order low-pass on it), removes most of that lag on a disturbance
//! that turns smoothly.
//!
//! # Its cost: the disturbance-observer loop
//!
//! On a joint whose true inertia is `M/r` (`M` the model's, `r` = model /
//! plant inertia), Eq. (13) reads `τ̂_F(k) = r τ_F + (r − 1) u(k−1−d)`, and
//! the compensation `u(k) = u_c(k) − τ̂_p(k)` closes the loop
//! `1 + (r − 1) z^{−(d+1)} P(z) = 0`, `P(z) = 1 + α d (1 − β)(1 − z^{−s}) / (s (1 − β z^{−1}))`,
//! i.e. with `g = α d (1 − β)/s` and `N = d + 1 + s`
//!
//! `z^N − β z^{N−1} + (r − 1) [(1 + g) z^s − β z^{s−1} − g] = 0`
//!
//! (`s = 1`, β = 0: `z^{d+2} + (r − 1)(1 + α d) z − (r − 1) α d = 0`; α = 0,
//! the hold τ̂_p = τ̂_F: `z^{d+1} = 1 − r` (times `z^s`), stable for every
//! `0 < r < 2` and every `d`, with radius `|1 − r|^{1/(d+1)}`).
//! [`disturbance_loop_radius`] is that loop's spectral radius (the companion
//! matrix's eigenvalues).
//!
//! A joint stuck in static friction is the limit `r → 0`: the whole applied
//! torque shows as disturbance, and the hold's `d + 1` roots approach the
//! unit circle at `e^{2πjm/(d+1)}`. The prediction is a phase lead, its
//! gain `|P|` above 1 between DC and the Nyquist frequency: with the plain
//! difference (`s = 1`) `P(−1) = 1 + 2 α d (1 − β)/(1 + β)` pushes the root
//! at `−1` (`d = 1`) outside, for every α > 0; the central difference
//! (`s = 2`) has `P(−1) = 1` and leaves it where the hold does. For `d ≥ 2`
//! the hold's roots at `e^{±2πj/(d+1)}` meet `|P| > 1` whatever `s`.
//!
//! # The rule
//!
//! [`prediction_gain`]: the largest α in `[0, 1]` whose loop is, at every
//! `r` of a stated range `[r_lo, r_hi]` (sampled every 0.01 and at both
//! ends), no slower than the hold or than a margin: radius ≤
//! `max(|1 − r|^{1/(d+1)}, ρ_max)`. The shipped rule
//! [`DisturbancePrediction::for_delay`] takes the central difference, no
//! low-pass, [`PREDICTION_INERTIA_RANGE`] (every plant heavier than the model,
//! down to a stuck joint, and 1.5× lighter) and [`PREDICTION_RADIUS_MAX`]:
//! it gives α(1) ≈ 0.37 and α(d) = 0, the hold, for `d ≥ 2`.

use crate::error::{Error, Result};
use nalgebra::DMatrix;

/// The range of the model/plant inertia ratio `r` over which the shipped
/// prediction rule keeps the disturbance-observer loop no slower than the
/// hold or [`PREDICTION_RADIUS_MAX`]: `[0.01, 1.5]`, every plant heavier than
/// the model (PAL's head against Table 1's: about 0.67) down to a joint
/// stuck in static friction (`r → 0`), and down to 1.5× lighter.
pub const PREDICTION_INERTIA_RANGE: (f64, f64) = (0.01, 1.5);

/// The margin of the shipped rule: where the hold's loop is faster, the
/// predicted loop's spectral radius stays at or below 0.85 (an error decays
/// to 10 % within 15 periods). The bound binds at the lighter end of the
/// range, `r = 1.5`. Measured on the head (docs/delay.md): 0.9 gives
/// α(1) = 0.555, which doubles the pan's error on T.1 × F.3 (a scenario in
/// saturation; α ≤ 0.4 does not).
pub const PREDICTION_RADIUS_MAX: f64 = 0.85;

/// The difference span of the shipped rule: 2 periods, the central
/// difference (module docs).
pub const PREDICTION_SPAN: usize = 2;

/// How PD + AC predicts τ̂_F over the loop delay (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbancePrediction {
    /// The loop delay `d`, periods.
    pub delay: usize,
    /// The prediction gain α (0: the hold τ̂_F(k)).
    pub alpha: f64,
    /// The low-pass pole β of the difference, `0 ≤ β < 1` (0: none).
    pub beta: f64,
    /// The span `s` of the difference, periods: 1 (`τ̂_F(k) − τ̂_F(k−1)`) or
    /// 2 (the central difference `(τ̂_F(k) − τ̂_F(k−2))/2`, whose zero at
    /// the Nyquist frequency keeps the loop stable on a stuck joint).
    pub span: usize,
}

impl DisturbancePrediction {
    /// The hold: τ̂_F(k) as it is (α = 0), what the compensation of Eq. (27)
    /// uses without delay.
    pub fn hold(delay: usize) -> DisturbancePrediction {
        DisturbancePrediction {
            delay,
            alpha: 0.0,
            beta: 0.0,
            span: 2,
        }
    }

    /// A prediction with gain `alpha`, low-pass pole `beta` and difference
    /// span `span` for a delay of `delay` periods. Errors if `alpha` is
    /// negative or not finite, `beta` is outside `[0, 1)` or `span` is not 1
    /// or 2.
    pub fn new(delay: usize, alpha: f64, beta: f64, span: usize) -> Result<DisturbancePrediction> {
        if !(alpha.is_finite() && alpha >= 0.0) {
            return Err(Error::Invalid {
                what: "disturbance prediction".into(),
                message: format!("gain α = {alpha} is not a finite number ≥ 0"),
            });
        }
        if !(beta.is_finite() && (0.0..1.0).contains(&beta)) {
            return Err(Error::Invalid {
                what: "disturbance prediction".into(),
                message: format!("low-pass pole β = {beta} is not in [0, 1)"),
            });
        }
        if !(span == 1 || span == 2) {
            return Err(Error::Invalid {
                what: "disturbance prediction".into(),
                message: format!("difference span {span} is not 1 or 2 periods"),
            });
        }
        Ok(DisturbancePrediction {
            delay,
            alpha,
            beta,
            span,
        })
    }

    /// The shipped rule (module docs): the central difference
    /// ([`PREDICTION_SPAN`]), no low-pass, α = [`prediction_gain`] over
    /// [`PREDICTION_INERTIA_RANGE`] with [`PREDICTION_RADIUS_MAX`]; the hold
    /// for `d = 0` (and, by the rule, for `d ≥ 2`).
    pub fn for_delay(delay: usize) -> DisturbancePrediction {
        if delay == 0 {
            return DisturbancePrediction::hold(0);
        }
        let (lo, hi) = PREDICTION_INERTIA_RANGE;
        DisturbancePrediction {
            delay,
            alpha: prediction_gain(delay, 0.0, PREDICTION_SPAN, lo, hi, PREDICTION_RADIUS_MAX),
            beta: 0.0,
            span: PREDICTION_SPAN,
        }
    }

    /// Whether it is the hold (α = 0 or `d = 0`): τ̂_F used as it is.
    pub fn is_hold(&self) -> bool {
        self.alpha == 0.0 || self.delay == 0
    }
}

/// The state of the prediction: the last τ̂_F and the filtered difference.
/// Allocated once; [`predict_disturbance`] allocates nothing.
#[derive(Debug, Clone)]
pub struct DisturbancePredictionData {
    /// τ̂_F(k−1), τ̂_F(k−2).
    prev: [Vec<f64>; 2],
    rate: Vec<f64>,
    /// How many past estimates `prev` holds (0 … 2).
    primed: usize,
}

impl DisturbancePredictionData {
    /// A state for `n` joints, empty (the first step predicts the hold).
    pub fn new(n: usize) -> DisturbancePredictionData {
        DisturbancePredictionData {
            prev: [vec![0.0; n], vec![0.0; n]],
            rate: vec![0.0; n],
            primed: 0,
        }
    }

    /// Forgets the history (after a reset or a fault).
    pub fn reset(&mut self) {
        for p in &mut self.prev {
            p.fill(0.0);
        }
        self.rate.fill(0.0);
        self.primed = 0;
    }
}

/// One step of the prediction (module docs): from the estimate `tau_f_hat`
/// (N·m) writes `τ̂_p = τ̂_F + α d D` to `out` and updates the state. The
/// first `s` steps after [`DisturbancePredictionData::new`] or `reset`, and
/// any step with a non-finite estimate (which also resets the state), write
/// the estimate as it is. Allocates nothing.
pub fn predict_disturbance(
    p: &DisturbancePrediction,
    s: &mut DisturbancePredictionData,
    tau_f_hat: &[f64],
    out: &mut [f64],
) {
    out.copy_from_slice(tau_f_hat);
    if p.is_hold() {
        return;
    }
    if !tau_f_hat.iter().all(|v| v.is_finite()) {
        s.reset();
        return;
    }
    let span = p.span.clamp(1, 2);
    if s.primed >= span {
        let gain = p.alpha * p.delay as f64;
        let past = &s.prev[span - 1];
        for i in 0..out.len() {
            let diff = (tau_f_hat[i] - past[i]) / span as f64;
            s.rate[i] = p.beta * s.rate[i] + (1.0 - p.beta) * diff;
            out[i] = tau_f_hat[i] + gain * s.rate[i];
        }
    }
    let [p1, p2] = &mut s.prev;
    std::mem::swap(p1, p2);
    p1.copy_from_slice(tau_f_hat);
    s.primed = (s.primed + 1).min(2);
}

/// The monic characteristic polynomial of the disturbance-observer loop
/// (module docs), coefficients of `z^{N−1}, …, z^0` after the leading `z^N`,
/// `N = d + 1 + s`.
fn loop_polynomial(p: &DisturbancePrediction, r: f64) -> Vec<f64> {
    let (d, s) = (p.delay, p.span.clamp(1, 2));
    let g = p.alpha * d as f64 * (1.0 - p.beta) / s as f64;
    // z^N − β z^{N−1} + (r − 1) [(1 + g) z^s − β z^{s−1} − g].
    let mut c = vec![0.0; d + s + 1];
    c[0] = -p.beta;
    c[d] += (r - 1.0) * (1.0 + g);
    c[d + 1] += -(r - 1.0) * p.beta;
    c[d + s] += -(r - 1.0) * g;
    c
}

/// The spectral radius of the disturbance-observer loop of PD + AC with the
/// prediction `p` on a joint of model/plant inertia ratio `r` (module
/// docs): the companion matrix of
/// `z^N − β z^{N−1} + (r − 1) [(1 + g) z^s − β z^{s−1} − g]`,
/// `g = α d (1 − β)/s`, `N = d + 1 + s`.
pub fn disturbance_loop_radius(p: &DisturbancePrediction, r: f64) -> f64 {
    let c = loop_polynomial(p, r);
    let n = c.len();
    let mut m = DMatrix::<f64>::zeros(n, n);
    for (j, cj) in c.iter().enumerate() {
        m[(0, j)] = -cj;
    }
    for i in 1..n {
        m[(i, i - 1)] = 1.0;
    }
    crate::eig::spectral_radius(&m)
}

/// Whether the loop with `p` is, at every `r` in `[r_lo, r_hi]` (sampled
/// every 0.01 and at both ends), no slower than the hold or `rho_max`.
fn within_margin(p: &DisturbancePrediction, r_lo: f64, r_hi: f64, rho_max: f64) -> bool {
    let steps = ((r_hi - r_lo) / 0.01).ceil().max(1.0) as usize;
    let hold = 1.0 / (p.delay as f64 + 1.0);
    (0..=steps).all(|i| {
        let r = (r_lo + i as f64 * 0.01).min(r_hi);
        disturbance_loop_radius(p, r) <= (1.0 - r).abs().powf(hold).max(rho_max) + 1e-12
    })
}

/// The prediction rule (module docs): the largest α in `[0, 1]` (to 1e-4)
/// for a delay of `delay` periods, low-pass pole `beta` and difference span
/// `span` whose disturbance-observer loop, at every model/plant inertia
/// ratio `r` in `[r_lo, r_hi]`, has a spectral radius at most
/// `max(|1 − r|^{1/(d+1)}, rho_max)` (no slower than the hold, or within
/// the margin); 0 (the hold) if even α = 0.01 fails, or `delay = 0`. α is
/// scanned upwards in steps of 0.01 to its first failure, then bisected.
pub fn prediction_gain(
    delay: usize,
    beta: f64,
    span: usize,
    r_lo: f64,
    r_hi: f64,
    rho_max: f64,
) -> f64 {
    if delay == 0 {
        return 0.0;
    }
    let ok = |alpha: f64| {
        within_margin(
            &DisturbancePrediction {
                delay,
                alpha,
                beta,
                span,
            },
            r_lo,
            r_hi,
            rho_max,
        )
    };
    let mut lo = 0.0;
    let mut hi = None;
    for i in 1..=100 {
        let a = i as f64 * 0.01;
        if ok(a) {
            lo = a;
        } else {
            hi = Some(a);
            break;
        }
    }
    let Some(mut hi) = hi else {
        return lo;
    };
    if lo == 0.0 {
        return 0.0;
    }
    while hi - lo > 1e-4 {
        let mid = 0.5 * (lo + hi);
        if ok(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Complex;

    /// An independent root computation (Durand–Kerner on the complex
    /// plane) of the monic polynomial with coefficients `c`.
    fn roots(c: &[f64]) -> Vec<Complex<f64>> {
        let n = c.len();
        let eval = |z: Complex<f64>| {
            let mut p = Complex::new(1.0, 0.0);
            for &cj in c {
                p = p * z + cj;
            }
            p
        };
        let mut z: Vec<Complex<f64>> = (0..n)
            .map(|k| Complex::new(0.4, 0.9).powu(k as u32))
            .collect();
        for _ in 0..500 {
            for i in 0..n {
                let mut den = Complex::new(1.0, 0.0);
                for j in 0..n {
                    if j != i {
                        den *= z[i] - z[j];
                    }
                }
                let step = eval(z[i]) / den;
                z[i] -= step;
            }
        }
        z
    }

    /// The loop's spectral radius agrees with an independent root finder,
    /// and its roots are roots of the polynomials of the module docs written
    /// out by hand (β = 0).
    #[test]
    fn loop_radius_matches_the_roots() {
        for d in 1..=3usize {
            for span in [1, 2] {
                for &alpha in &[0.0, 0.25, 1.0] {
                    for &beta in &[0.0, 0.5] {
                        for &r in &[0.2, 0.5, 0.67, 1.3, 1.9] {
                            let p = DisturbancePrediction::new(d, alpha, beta, span).unwrap();
                            let c = loop_polynomial(&p, r);
                            let z = roots(&c);
                            let rho = z.iter().map(|z| z.norm()).fold(0.0, f64::max);
                            let got = disturbance_loop_radius(&p, r);
                            assert!(
                                (got - rho).abs() < 1e-6,
                                "d {d} s {span} α {alpha} β {beta} r {r}: {got} vs {rho}"
                            );
                            if beta != 0.0 {
                                continue;
                            }
                            let a = alpha * d as f64;
                            for z in z {
                                // s = 1: z^{d+2} + (r − 1)(1 + αd) z − (r − 1) αd;
                                // s = 2: z^{d+3} + (r − 1)[(1 + αd/2) z² − αd/2].
                                let v = if span == 1 {
                                    z.powu(d as u32 + 2) + (r - 1.0) * (1.0 + a) * z - (r - 1.0) * a
                                } else {
                                    z.powu(d as u32 + 3)
                                        + (r - 1.0) * ((1.0 + a / 2.0) * z * z - a / 2.0)
                                };
                                assert!(v.norm() < 1e-8, "{v}");
                            }
                        }
                    }
                }
            }
        }
    }

    /// The hold's loop `z^{d+1} = 1 − r`: radius `|1 − r|^{1/(d+1)}`.
    #[test]
    fn hold_loop_by_hand() {
        for d in 1..=4usize {
            for &r in &[0.1, 0.5, 1.5, 1.9] {
                let want = (1.0f64 - r).abs().powf(1.0 / (d as f64 + 1.0));
                let got = disturbance_loop_radius(&DisturbancePrediction::hold(d), r);
                assert!((got - want).abs() < 1e-9, "d {d} r {r}: {got} vs {want}");
            }
        }
    }

    /// The rule: at one period its α keeps the loop within the margin over
    /// the range and 1e-3 more does not, and it stays stable on a stuck
    /// joint (r → 0); the plain difference breaks the stuck joint for every
    /// α > 0, so its rule is the hold; two and three periods get the hold.
    #[test]
    fn prediction_gain_is_the_largest_within_the_margin() {
        let (lo, hi) = PREDICTION_INERTIA_RANGE;
        let rho = PREDICTION_RADIUS_MAX;
        let p = DisturbancePrediction::for_delay(1);
        assert_eq!((p.beta, p.span), (0.0, 2));
        assert!(p.alpha > 0.3 && p.alpha < 0.45, "{}", p.alpha);
        assert!(within_margin(&p, lo, hi, rho));
        let more = DisturbancePrediction {
            alpha: p.alpha + 1e-3,
            ..p
        };
        assert!(!within_margin(&more, lo, hi, rho));
        assert!(disturbance_loop_radius(&p, 1e-3) < 1.0);
        let plain = DisturbancePrediction { span: 1, ..p };
        assert!(disturbance_loop_radius(&plain, 1e-3) > 1.0);
        for alpha in [0.01, 0.1, 0.5] {
            let plain = DisturbancePrediction { alpha, ..plain };
            assert!(disturbance_loop_radius(&plain, 0.01) > 0.995f64.sqrt() + 1e-6);
        }
        assert_eq!(prediction_gain(1, 0.0, 1, lo, hi, rho), 0.0);
        for d in [0, 2, 3] {
            let p = DisturbancePrediction::for_delay(d);
            assert!(p.is_hold(), "d {d}: {p:?}");
            // Even a small gain is slower than the hold on a stuck joint.
            let small = DisturbancePrediction { alpha: 0.01, ..p };
            if d > 0 {
                assert!(!within_margin(&small, lo, hi, rho), "d {d}");
            }
        }
    }

    /// The prediction by hand: `τ̂ + α d (τ̂(k) − τ̂(k−s))/s`, the estimate
    /// itself until `s` past ones are known and after a non-finite one, the
    /// low-pass `D = β D + (1 − β) Δ`, and the hold unchanged.
    #[test]
    fn prediction_extrapolates_a_ramp() {
        let mut out = [0.0];
        let p = DisturbancePrediction::new(2, 0.5, 0.0, 1).unwrap();
        let mut s = DisturbancePredictionData::new(1);
        predict_disturbance(&p, &mut s, &[1.0], &mut out);
        assert_eq!(out, [1.0]);
        predict_disturbance(&p, &mut s, &[1.5], &mut out);
        assert_eq!(out, [1.5 + 0.5 * 2.0 * 0.5]);
        predict_disturbance(&p, &mut s, &[f64::NAN], &mut out);
        assert!(out[0].is_nan());
        predict_disturbance(&p, &mut s, &[2.0], &mut out);
        assert_eq!(out, [2.0]);
        let p = DisturbancePrediction::new(1, 1.0, 0.0, 2).unwrap();
        let mut s = DisturbancePredictionData::new(1);
        for (tau, want) in [(0.0, 0.0), (1.0, 1.0), (2.0, 3.0), (2.0, 2.5)] {
            predict_disturbance(&p, &mut s, &[tau], &mut out);
            assert_eq!(out, [want], "{tau}");
        }
        s.reset();
        predict_disturbance(&p, &mut s, &[5.0], &mut out);
        assert_eq!(out, [5.0]);
        let h = DisturbancePrediction::hold(2);
        predict_disturbance(&h, &mut s, &[3.0], &mut out);
        assert_eq!(out, [3.0]);
        let p = DisturbancePrediction::new(1, 1.0, 0.5, 1).unwrap();
        let mut s = DisturbancePredictionData::new(1);
        for (tau, want) in [(0.0, 0.0), (1.0, 1.5), (2.0, 2.75)] {
            predict_disturbance(&p, &mut s, &[tau], &mut out);
            assert!((out[0] - want).abs() < 1e-15, "{tau}: {}", out[0]);
        }
    }

    #[test]
    fn prediction_rejects_bad_parameters() {
        assert!(DisturbancePrediction::new(1, -0.1, 0.0, 2).is_err());
        assert!(DisturbancePrediction::new(1, f64::NAN, 0.0, 2).is_err());
        let e = DisturbancePrediction::new(1, 0.2, 1.0, 2)
            .unwrap_err()
            .to_string();
        assert!(e.contains("β"), "{e}");
        let e = DisturbancePrediction::new(1, 0.2, 0.0, 3)
            .unwrap_err()
            .to_string();
        assert!(e.contains("span"), "{e}");
    }
}
