//! Loop delay: the torques in flight, the predictor, the delay sweep, and
//! the runtime's ringing detector.
//!
//! # The delay model
//! A design's `model.delay = d` periods says that the torque computed from
//! the measurement at `t_k` acts on the plant over `[t_{k+d}, t_{k+d+1})`
//! (a ROS control loop that reads, computes and writes one period later is
//! `d = 1`). The exact discrete-time model of the LPV plant (Eq. 8) with
//! that delay is the augmented system
//!
//! ```text
//! x̃(k) = [x(k); u(k−1); …; u(k−d)],
//! x(k+1) = A(Φ) x(k) + B(Φ) u(k−d),   u(k−1) ← u(k), u(k−j−1) ← u(k−j),
//! ```
//!
//! whose extra states are the controller's **own past commands**: known
//! exactly, never estimated. The runtime keeps them in an [`InputHistory`]
//! (a fixed ring buffer, no allocation) and uses them twice:
//!
//! - **What the plant received.** The disturbance observer (Eq. 13), the
//!   RUIO's known input (Eq. 16a) and the EKF use the torque the plant
//!   received over the last period, `u(k−1−d)`, not the last command
//!   `u(k−1)`. With the last command in Eq. (13) the disturbance observer and
//!   the compensation of Eq. (27) form a loop with characteristic equation
//!   `z^{d+1} − z^d + r = 0` (r = model/true inertia), marginal at `d = 1`;
//!   with the received torque the residual of Eq. (13) no longer contains
//!   the compensation and that loop is gone. Because the augmented states
//!   are known, the observer of the augmented system is the RUIO of `x` with
//!   known input `u(k−d)`: its error dynamics `e(k+1) = N(μ) e(k)` and
//!   therefore its LMIs (Eqs. 19–21, 35) are those of the delay-free model.
//! - **Prediction.** The control law (Eq. 24/28) acts on the estimate
//!   forwarded by `d` periods through the LPV model at the current weights,
//!   with the inputs already in flight:
//!   `x̂_p = x̂(k+d|k)`, `x ← A(μ) x + B(μ) (u(k−j) + τ̂_F + ĝ)` for
//!   `j = d, …, 1` (the disturbance and gravity torques held at their
//!   current estimates, as the one-step predictor of Eq. 13 does). On the
//!   frozen-vertex LPV model this places the delayed loop's poles at the
//!   delay-free ones plus `d` poles at 0 (a state predictor / Smith
//!   predictor): the delay-free certificate of the control LMIs carries over
//!   to the predicted state, and the gains do not change with `d`
//!   (`model.delay_compensation = "predictor"`, the default).
//! - **Or augmented gains** (`model.delay_compensation = "augmented"`): the controller LMIs are solved on the augmented model itself
//!   (`lpv_synth::delay_augmented`) and the law is
//!   `u_c = −K_x x̂ − Σ_j K_uj v_j` with the same inputs in flight
//!   `v_j = u(k−j) + τ̂_F + ĝ`; the predictor is the special case
//!   `K̃ = K [A^d, B, …, A^{d−1}B]`.
//!
//! **Inertia-normalised input** (`[model] input = "inertia_normalised"`):
//! the model input is the acceleration `v`, and the ring buffer keeps the
//! commanded `v = M̂⁻¹(τ − Ĝ − n̂)` of each step. The plant receives
//! `τ(k−d)`, which in the model's coordinates at the current state is
//! `v(k−d)` up to the change of `M̂`, `Ĝ`, `n̂` over `d` periods (about
//! `d Ts ‖q̇‖ ‖∂M/∂q‖`, small against the disturbance observer's bandwidth):
//! the disturbance observer uses `v(k−1−d)`, the RUIO `v(k−d) + ŵ`, and the
//! predictor forwards the exact double integrators with `v(k−j) + ŵ`.
//!
//! What is certified: the RUIO's LMIs are the delay-free ones (unchanged by
//! `d`, see above); the controller's LMIs are the delay-free ones with the
//! predictor, and cover the delayed state-feedback loop with augmented gains
//! (`lpv_synth::delay_augmented`, "What the certificate covers"). The delayed *loop* — plant with `p`
//! periods of input delay, RUIO, disturbance observer, compensation,
//! predictor and law together — is checked by [`delay_sweep`]: the spectral
//! radius of the linear closed loop frozen at every scheduling vertex and
//! every shifting vertex, for `p = 0, 1, 2, …` (a frozen-parameter check,
//! not a certificate for arbitrarily fast parameter variation).

use crate::error::{Error, Result};
use crate::gains::{to_dmatrix, DelayMargin, GainSet};
use nalgebra::DMatrix;

/// The last `d + 1` model inputs the controller commanded, newest first: a
/// fixed ring buffer (allocated once, never again).
///
/// "Model input" is what the LPV model's `B` multiplies besides the
/// disturbance: the joint torque τ for the torque designs. After
/// [`InputHistory::push`] of `u(k)`, [`InputHistory::ago`]`(j)` is `u(k+1−j)`
/// seen from step `k + 1`, i.e. `u(k+1−j)` for `j = 1 ..= d + 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct InputHistory {
    nu: usize,
    len: usize,
    buf: Vec<f64>,
    newest: usize,
}

impl InputHistory {
    /// A history of `delay + 1` inputs of size `nu`, all zero.
    pub fn new(nu: usize, delay: usize) -> InputHistory {
        let len = delay + 1;
        InputHistory {
            nu,
            len,
            buf: vec![0.0; nu * len],
            newest: 0,
        }
    }
    /// The delay `d` it was built for.
    pub fn delay(&self) -> usize {
        self.len - 1
    }
    /// Sets every stored input to zero.
    pub fn clear(&mut self) {
        self.buf.fill(0.0);
        self.newest = 0;
    }
    /// Stores `u` as the newest input (the oldest one is dropped). A `u` of
    /// the wrong length stores zeros. Does not allocate.
    pub fn push(&mut self, u: &[f64]) {
        self.newest = (self.newest + self.len - 1) % self.len;
        let slot = &mut self.buf[self.newest * self.nu..(self.newest + 1) * self.nu];
        if u.len() == slot.len() {
            slot.copy_from_slice(u);
        } else {
            slot.fill(0.0);
        }
    }
    /// The input pushed `j` pushes ago (`j = 1`: the newest), `1 ≤ j ≤ d + 1`;
    /// `j` outside that range is clamped to it.
    pub fn ago(&self, j: usize) -> &[f64] {
        let j = j.clamp(1, self.len);
        let slot = (self.newest + j - 1) % self.len;
        &self.buf[slot * self.nu..(slot + 1) * self.nu]
    }
}

/// Parameters of the ringing detector (see [`RingingDetector`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RingingSpec {
    /// Longest half-cycle counted, control periods (default 25: a quarter
    /// of a second at Ts = 10 ms; the disturbance-observer loop rings with
    /// half-cycles of 2–5 periods, the paper's disturbances swing over
    /// seconds).
    pub max_half_period: usize,
    /// Consecutive qualifying half-cycles that raise the flag (default 6,
    /// three full cycles).
    pub half_cycles: usize,
    /// Smallest swing counted, as a fraction of the joint's torque limit ū_i
    /// (default 0.02: 0.12 N·m for the head, above the estimate's noise).
    pub floor_fraction: f64,
    /// A half-cycle qualifies if its swing is at least this fraction of the
    /// previous one (default 0.9: not decaying; a decaying oscillation is
    /// a healthy transient).
    pub min_growth: f64,
}

impl Default for RingingSpec {
    fn default() -> Self {
        RingingSpec {
            max_half_period: 25,
            half_cycles: 6,
            floor_fraction: 0.02,
            min_growth: 0.9,
        }
    }
}

/// Detects a ringing loop on a per-joint signal (the runtime feeds it the
/// disturbance estimate τ̂_F): the signal's extrema alternate, and the swing
/// between consecutive extrema, `s_j = |v(extremum j) − v(extremum j−1)|`,
/// is larger than `floor_fraction · ū_i`, at least `min_growth · s_{j−1}`,
/// and reached within `max_half_period` steps, for `half_cycles`
/// consecutive half-cycles. A slow or decaying oscillation, or one below the
/// floor, resets the count. Allocated once; [`RingingDetector::update`]
/// does not allocate.
#[derive(Debug, Clone, PartialEq)]
pub struct RingingDetector {
    spec: RingingSpec,
    entries: Vec<RingingEntry>,
    started: bool,
}

/// The state of one entry of a [`RingingDetector`].
#[derive(Debug, Clone, Copy, PartialEq)]
struct RingingEntry {
    /// Smallest swing counted, `floor_fraction · ū_i`.
    floor: f64,
    /// The previous sample.
    last: f64,
    /// Sign of the last nonzero change (0: none yet).
    sign: i8,
    /// The value at the last extremum.
    extremum: f64,
    /// The last half-cycle's swing.
    swing: f64,
    /// Steps since the last extremum.
    since: usize,
    /// Consecutive qualifying half-cycles.
    count: usize,
}

impl RingingEntry {
    /// Feeds one sample; returns whether the entry is ringing.
    fn update(&mut self, spec: &RingingSpec, v: f64) -> bool {
        if !v.is_finite() {
            self.sign = 0;
            self.count = 0;
            return false;
        }
        let delta = v - self.last;
        let prev = self.last;
        self.last = v;
        self.since = self.since.saturating_add(1);
        let s: i8 = if delta > 0.0 {
            1
        } else if delta < 0.0 {
            -1
        } else {
            0
        };
        if s != 0 {
            if self.sign != 0 && s != self.sign {
                // `prev` was an extremum.
                let swing = (prev - self.extremum).abs();
                let qualifies = swing > self.floor
                    && self.since - 1 <= spec.max_half_period
                    && swing >= spec.min_growth * self.swing;
                self.count = if qualifies { self.count + 1 } else { 0 };
                self.swing = swing;
                self.extremum = prev;
                self.since = 1;
            }
            self.sign = s;
        }
        if self.since > spec.max_half_period + 1 {
            self.count = 0;
        }
        self.count >= spec.half_cycles
    }
}

impl RingingDetector {
    /// A detector for signals whose scale per entry is `scale` (the torque
    /// limits ū_i).
    pub fn new(spec: RingingSpec, scale: &[f64]) -> RingingDetector {
        RingingDetector {
            spec,
            entries: scale
                .iter()
                .map(|s| RingingEntry {
                    floor: spec.floor_fraction * s.abs(),
                    last: 0.0,
                    sign: 0,
                    extremum: 0.0,
                    swing: 0.0,
                    since: 0,
                    count: 0,
                })
                .collect(),
            started: false,
        }
    }
    /// Forgets the history.
    pub fn reset(&mut self) {
        for e in &mut self.entries {
            e.sign = 0;
            e.swing = 0.0;
            e.since = 0;
            e.count = 0;
        }
        self.started = false;
    }
    /// The spec it runs with.
    pub fn spec(&self) -> RingingSpec {
        self.spec
    }
    /// Feeds one sample per entry; returns whether some entry is ringing.
    /// A non-finite sample resets that entry.
    pub fn update(&mut self, v: &[f64]) -> bool {
        if v.len() != self.entries.len() {
            return false;
        }
        if !self.started {
            for (e, &x) in self.entries.iter_mut().zip(v) {
                e.last = x;
                e.extremum = x;
            }
            self.started = true;
            return false;
        }
        let mut ringing = false;
        for (e, &x) in self.entries.iter_mut().zip(v) {
            ringing |= e.update(&self.spec, x);
        }
        ringing
    }
}

/// The frozen-vertex matrices the sweep needs (vertex `n`, shifting vertex `m`).
struct Vertex {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    e: DMatrix<f64>,
    n: DMatrix<f64>,
    g: DMatrix<f64>,
    l: DMatrix<f64>,
    k: DMatrix<f64>,
}

fn mat(gains_what: &str, rows: &crate::gains::Rows) -> Result<DMatrix<f64>> {
    to_dmatrix(rows).ok_or_else(|| Error::GainSet {
        what: format!("{gains_what} is not a rectangular matrix"),
    })
}

/// The linear closed loop of the complete scheme at one frozen vertex with
/// a runtime built for `design_delay` periods and a plant that receives each
/// torque `plant_delay` periods after the measurement it was computed from.
///
/// State `s(k) = [x(k); z(k); x̂(k−1); τ(k−1); …; τ(k−m)]`,
/// `m = max(plant_delay, design_delay + 1)`; gravity and disturbances are
/// zero (the loop is linear in what remains), the reference is zero and
/// nothing saturates. One step, in the runtime's order:
/// `y = C x`, `x̂ = z − E y`, `τ̂_F = B†(x̂ − A x̂(k−1) − B τ(k−1−d))`,
/// `x̂_p = A^d x̂ + Σ_{j=1..d} A^{j−1} B (τ(k−j) + τ̂_F)`,
/// `τ(k) = −K x̂_p − τ̂_F`, `z⁺ = N z + G (τ(k−d) + τ̂_F) + L y`,
/// `x⁺ = A x + B τ(k−p)`. With gains on the delay-augmented model
/// (`K = [K_x, K_u1 … K_ud]`, `n_x + d n_u` columns) the law is
/// `τ(k) = −K_x x̂ − Σ_j K_uj (τ(k−j) + τ̂_F) − τ̂_F` instead (no predictor).
/// `None` if `BᵀB` is singular or `K` has neither `n_x` nor `n_x + d n_u`
/// columns.
fn closed_loop(
    v: &Vertex,
    c: &DMatrix<f64>,
    design_delay: usize,
    plant_delay: usize,
) -> Option<DMatrix<f64>> {
    let (nx, nu) = (v.a.nrows(), v.b.ncols());
    let d = design_delay;
    let m = plant_delay.max(d + 1);
    let dim = 3 * nx + m * nu;
    let block = |r0: usize, rows: usize| {
        let mut p = DMatrix::zeros(rows, dim);
        for i in 0..rows {
            p[(i, r0 + i)] = 1.0;
        }
        p
    };
    let px = block(0, nx);
    let pz = block(nx, nx);
    let pxp = block(2 * nx, nx);
    let tsel = |j: usize| block(3 * nx + (j - 1) * nu, nu);
    let y = c * &px;
    let xh = &pz - &v.e * &y;
    let btb = v.b.transpose() * &v.b;
    let bpinv = btb.try_inverse()? * v.b.transpose();
    let tau_f = &bpinv * (&xh - &v.a * &pxp - &v.b * tsel(d + 1));
    let tau = if v.k.ncols() == nx {
        let mut xp = xh.clone();
        for j in (1..=d).rev() {
            xp = &v.a * &xp + &v.b * (tsel(j) + &tau_f);
        }
        -(&v.k * &xp) - &tau_f
    } else if d > 0 && v.k.ncols() == nx + d * nu {
        let mut acc = v.k.columns(0, nx) * &xh;
        for j in 1..=d {
            acc += v.k.columns(nx + (j - 1) * nu, nu) * (tsel(j) + &tau_f);
        }
        -acc - &tau_f
    } else {
        return None;
    };
    let x_next = &v.a * &px
        + &v.b
            * if plant_delay == 0 {
                tau.clone()
            } else {
                tsel(plant_delay)
            };
    let u_ruio = if d == 0 { tau.clone() } else { tsel(d) };
    let z_next = &v.n * &pz + &v.g * (u_ruio + &tau_f) + &v.l * &y;
    let mut f = DMatrix::zeros(dim, dim);
    f.rows_mut(0, nx).copy_from(&x_next);
    f.rows_mut(nx, nx).copy_from(&z_next);
    f.rows_mut(2 * nx, nx).copy_from(&xh);
    f.rows_mut(3 * nx, nu).copy_from(&tau);
    for j in 1..m {
        f.rows_mut(3 * nx + j * nu, nu).copy_from(&tsel(j));
    }
    Some(f)
}

/// The worst spectral radius, over every scheduling vertex and every
/// shifting vertex of `gains`, of the frozen linear closed loop of the
/// complete scheme (see `closed_loop` in the source: plant + RUIO +
/// disturbance observer + compensation + predictor + shifting law) with a
/// runtime built for `design_delay` periods and a plant delay of
/// `plant_delay` periods. Errors on a malformed gain set.
pub fn loop_spectral_radius(
    gains: &GainSet,
    design_delay: usize,
    plant_delay: usize,
) -> Result<f64> {
    let p = &gains.plant;
    let o = &gains.observer;
    let c = mat("plant.c", &p.c)?;
    let mut worst = 0.0f64;
    for nv in 0..p.a.len() {
        let get = |what: &str, list: &[crate::gains::Rows]| -> Result<DMatrix<f64>> {
            list.get(nv)
                .ok_or_else(|| Error::GainSet {
                    what: format!("{what} has no vertex {nv}"),
                })
                .and_then(|r| mat(&format!("{what}[{nv}]"), r))
        };
        let ks = gains.controller.k.get(nv).ok_or_else(|| Error::GainSet {
            what: format!("controller.k has no vertex {nv}"),
        })?;
        for (mv, k) in ks.iter().enumerate() {
            let v = Vertex {
                a: get("plant.a", &p.a)?,
                b: get("plant.b", &p.b)?,
                e: get("observer.e", &o.e)?,
                n: get("observer.n", &o.n)?,
                g: get("observer.g", &o.g)?,
                l: get("observer.l", &o.l)?,
                k: mat(&format!("controller.k[{nv}][{mv}]"), k)?,
            };
            let f =
                closed_loop(&v, &c, design_delay, plant_delay).ok_or_else(|| Error::GainSet {
                    what: format!(
                        "plant.b[{nv}] has no left inverse (BᵀB singular), or controller.k[{nv}][{mv}] has neither n_x nor n_x + d·n_u columns (d = {design_delay})"
                    ),
                })?;
            // Bounded iteration: nalgebra's own can cycle forever on the
            // decoupled (per-joint) loops of the inertia-normalised designs.
            let rho = crate::eig::spectral_radius(&f);
            worst = worst.max(if rho.is_finite() { rho } else { f64::INFINITY });
        }
    }
    Ok(worst)
}

/// The delay sweep recorded in `gains.json` and printed by `lpvkit synth`:
/// [`loop_spectral_radius`] with the runtime built for the gain set's
/// `plant.delay_periods = d`, for every plant delay `p = 0 ..= max_periods`.
/// The largest tolerated delay is the largest `p ≥ d` such that every plant
/// delay in `d ..= p` gives a spectral radius below 1 (`None` if the loop is
/// not stable even at `p = d`). A plant *faster* than the design (`p < d`)
/// is reported in the radii, not in the margin.
pub fn delay_sweep(gains: &GainSet, max_periods: usize) -> Result<DelayMargin> {
    let d = gains.plant.delay_periods;
    let mut spectral_radius = Vec::new();
    for p in 0..=max_periods.max(d) {
        spectral_radius.push(loop_spectral_radius(gains, d, p)?);
    }
    let mut max_tolerated = None;
    for (p, rho) in spectral_radius.iter().enumerate().skip(d) {
        if *rho < 1.0 {
            max_tolerated = Some(p);
        } else {
            break;
        }
    }
    Ok(DelayMargin {
        design_delay_periods: d,
        max_tolerated_periods: max_tolerated,
        spectral_radius,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn history_is_a_fifo_of_the_last_d_plus_one_inputs() {
        let mut h = InputHistory::new(2, 2);
        for k in 1..=5 {
            h.push(&[k as f64, -(k as f64)]);
        }
        assert_eq!(h.ago(1), &[5.0, -5.0]);
        assert_eq!(h.ago(2), &[4.0, -4.0]);
        assert_eq!(h.ago(3), &[3.0, -3.0]);
        assert_eq!(h.ago(9), &[3.0, -3.0]);
        let mut h0 = InputHistory::new(1, 0);
        h0.push(&[7.0]);
        assert_eq!(h0.ago(1), &[7.0]);
        h0.push(&[8.0]);
        assert_eq!(h0.ago(1), &[8.0]);
    }

    /// A growing oscillation of period 6 is flagged after three cycles; a
    /// decaying one, a slow one and noise below the floor are not.
    #[test]
    fn ringing_detector_on_synthetic_signals() {
        let run = |f: &dyn Fn(usize) -> f64, steps: usize| {
            let mut d = RingingDetector::new(RingingSpec::default(), &[6.0]);
            (0..steps).map(|k| d.update(&[f(k)])).collect::<Vec<_>>()
        };
        let w = std::f64::consts::PI / 3.0;
        let growing = run(&|k| 0.2 * 1.05f64.powi(k as i32) * (w * k as f64).cos(), 60);
        let first = growing.iter().position(|b| *b).expect("flagged");
        assert!((15..=30).contains(&first), "first flag at step {first}");
        let steady = run(&|k| 0.5 * (w * k as f64).cos(), 60);
        assert!(steady.iter().any(|b| *b), "a sustained oscillation rings");
        let decaying = run(&|k| 2.0 * 0.8f64.powi(k as i32) * (w * k as f64).cos(), 80);
        assert!(!decaying.iter().any(|b| *b));
        let slow = run(
            &|k| 3.0 * 1.01f64.powi(k as i32) * (0.02 * k as f64).cos(),
            600,
        );
        assert!(!slow.iter().any(|b| *b));
        let tiny = run(&|k| 0.05 * (w * k as f64).cos(), 60);
        assert!(!tiny.iter().any(|b| *b));
    }
}
