//! `lpv-runtime`: the run-time controller, with no solver in its dependency
//! tree (no lmi-core, Clarabel, blas-faer, faer or toml;
//! `tests/runtime_deps.rs`): the complete scheme of this module
//! ([`RuntimeModel`], [`RuntimeData`], [`step`]), [`Controller`] loading a
//! controller.json, the baselines' runtime ([`baselines`]: PD, PD + gravity,
//! computed torque, EKF), the gain-set schema ([`gains`]) and the loop
//! delay ([`delay`]). Synthesis is `lpv-synth`, the simulator `lpv-sim`.
//!
//! ## Features
//! - `design` (off by default): the constructors from a design file or from
//!   an LPV model built from one (lpv-model's `design` feature, which parses
//!   TOML): the baselines' `from_design`, [`RuntimeModel::from_lpv`] and
//!   [`reference_gains`]. They stay here, beside the types they construct;
//!   `lpv-synth` and `lpv-sim` enable the feature, the deployed runtime
//!   (`lpvkit-ffi`) does not.
//!
//! The run-time control step: what the robot executes every `Ts`.
//!
//! Split as in Pinocchio (and `robot-urdf`): a [`RuntimeModel`] holds the
//! constant data (the gain set's matrices flattened, the polytopes, the
//! torque limits, a prototype of the scheduling function), a [`RuntimeData`]
//! holds the workspace and the observer/controller state, and free functions
//! do the work. After [`RuntimeData::new`] nothing allocates, and no function
//! here panics on any input: bad measurements are flagged in [`StepFlags`].
//!
//! One complete step, [`step`] (Fig. 3 of the paper):
//!
//! 1. **RUIO** (Eq. 16): `x̂(k) = z(k) − E(μ(k−1)) y(k)` with
//!    `E(μ) = Σ μ_n E_n` (per-vertex `E_n`, see `docs/paper-readings.md`, "RUIO"),
//!    the E of the weights `z(k)` was propagated with; then `μ(k)` from Φ at
//!    this *estimated* state, and `z(k)` is re-based on the new weights,
//!    `z(k) ← x̂(k) + E(μ(k)) y(k)`, before it is propagated with
//!    `N(μ(k)), G(μ(k)), L(μ(k))`. Eq. (16) is derived for a frozen vertex,
//!    where `z = x̂ + E y` with one E; forming `x̂` with the new `E(μ(k))`
//!    from a `z` built on the old one would add `(E(μ(k−1)) − E(μ(k))) C x`
//!    to the error at every step (a term in the state, not in the error,
//!    and large where the `E_n` differ much), whereas the re-based form
//!    keeps the frozen-vertex error recursion
//!    `e(k+1) = N(μ(k)) (e(k) − E(μ(k)) v(k)) − L(μ(k)) v(k) + E(μ(k)) v(k+1)`
//!    (noise `v`, model mismatch aside) step by step.
//! 2. **Gravity**: `G(q̂(k))` from `robot-urdf` (through the scheduler's model
//!    workspace). We store the paper's `ĝ` of Eq. (27) as the gravity *effect*
//!    on the joints, `ĝ = −G(q̂)` (the `𝔤` of Eq. 3 expressed as a torque),
//!    so that `τ̂_F + ĝ` is the total torque the disturbances exert and
//!    Eq. (27) `τ = u_c − (τ̂_F + ĝ)` compensates both.
//! 3. **Disturbance observer** (Eq. 13 with the sign of `docs/paper-readings.md`):
//!    `τ̂_F(k−1) = B(μ(k−1))† [x̂(k) − A(μ(k−1)) x̂(k−1) − B(μ(k−1)) u(k−1)] + G(q̂(k−1))`.
//!    The LPV model (Eq. 5) omits gravity (Sec. 2.4), so the residual is
//!    `B (τ_F − G)`; adding `G(q̂(k−1))` back keeps gravity out of `τ̂_F`
//!    (otherwise Eq. 27 would compensate it twice). `B†` is the
//!    least-squares pseudo-inverse `(BᵀB)⁻¹Bᵀ`; `u(k−1)` is the torque that
//!    was actually applied (after saturation) over the last period: with a
//!    loop delay of `d` periods (`RuntimeModel::delay`) that is the command
//!    `u(k−1−d)`, kept in a ring buffer ([`crate::delay`]). One-step predictor:
//!    `τ̂_F(k) = τ̂_F(k−1)`.
//! 4. **Shifting law** (on the estimate forwarded by `d` periods when the
//!    design states a delay, or on `[x̂; v₁; …; v_d]` with gains on the
//!    delay-augmented model, [`crate::delay`]): `ψ_i = (ū_i² − [τ̂_F + ĝ]_i²)/ū_i²` (Eq. 30), clamped
//!    to `[0, 1]` (flagged when clamped), weights ν over the Ψ box (Eq. 10
//!    order), `u_c = −Σ_n μ_n Σ_m ν_m K_{n,m} x̂ + Σ_n μ_n Σ_m ν_m S_{n,m} q_r`
//!    (Eqs. 23, 24, 28, Remark 6).
//! 5. **Active compensation** `τ = u_c − (τ̂_F + ĝ)` (Eq. 27) and saturation
//!    `|τ_i| ≤ ū_i` (Eq. 29), flagged per joint.
//! 6. **RUIO update** `z(k+1) = Σ μ_n [N_n z + G_n u + L_n y]` (Eq. 16a) with
//!    `u = τ(k−d) + τ̂_F(k) + ĝ(k)`: the torque the plant receives over the
//!    coming period (`τ(k)` without delay) plus the disturbance
//!    observer's estimate of the torques the LPV model leaves out. On a
//!    decoupled joint (`observer.unknown_input`) the column of `G_n` is zero
//!    and this changes nothing (the paper's `R_n = B_n`: Eq. 16a exactly). On a
//!    joint whose torque is not decoupled (the TIAGo pan) the observer's model
//!    `x(k+1) = A x + B u` would otherwise miss the disturbance and gravity
//!    torques and carry a bias `(I − N)⁻¹ P B τ_F` in its estimate for as long
//!    as they act (measured: about 1.4 rad/s per N·m of pan torque); with the
//!    estimate fed back the two observers form a disturbance-augmented
//!    observer whose residual is `B (τ_F − τ̂_F)`.
//!
//! # Inertia-normalised input (`[model] input = "inertia_normalised"`)
//! The model's input is then the joint acceleration `v` (rad/s²), its
//! model N decoupled double integrators (one vertex, μ = [1]), and the
//! robot-urdf model of the gain set's chain (constant data here, its
//! workspace in [`RuntimeData`]) maps it to torque at the estimate:
//! `M̂ = M(q̂)` by CRBA, `Ĝ = G(q̂)` and, with `nle_compensation`,
//! `n̂ = n(q̂, q̂̇)` (Coriolis and centrifugal torques). Step 3 estimates the
//! disturbance in acceleration units, `ŵ(k−1) = B† [x̂(k) − A x̂(k−1) − B v(k−1)]`
//! (no gravity term: the torque map compensates it), and reports the torque
//! `τ̂_F = M̂ ŵ`. Step 5 applies `τ = sat(M̂ u_c − (τ̂_F + ĝ − n̂))`, i.e.
//! `τ = M̂ (u_c − ŵ) + Ĝ + n̂` before saturation, which stays in torque
//! (Eq. 29). The model input the disturbance observer sees at the next step,
//! [`RuntimeData::u_model`], is the acceleration the *applied* torque gives
//! the model, `v = M̂⁻¹ (τ − Ĝ − n̂)` (equal to `u_c − ŵ` unless saturated);
//! Step 6 feeds the RUIO `v + ŵ`. Eq. (30)'s ψ_i uses the torque the
//! compensation takes, `[τ̂_F + ĝ − n̂]_i`. With the paper's torque input
//! `n̂ = 0`, `u_model = τ`, and every formula above is the paper's.
//! # What the runtime cannot handle, flagged
//! - **Timing** ([`StepFlags::TIMING`]): the gains and the delay model assume
//!   one step every Ts. [`step_at`] takes the measurement's timestamp and
//!   flags a step whose period since the previous one differs from Ts by more
//!   than `timing_tolerance · Ts` (default 20 %), or whose timestamp is not
//!   finite or not increasing.
//! - **Ringing** ([`StepFlags::RINGING`]): the disturbance estimate τ̂_F of
//!   Eq. (13) swinging back and forth, faster than a quarter second and above
//!   2 % of ū, without decaying, for three cycles
//!   ([`crate::delay::RingingDetector`], parameters in
//!   [`RuntimeModel::ringing`]). This is how a loop delay the design does not
//!   know shows itself (the disturbance-observer/compensation loop of
//!   [`crate::delay`]).
//!
//! # Bad data
//! A measurement vector with a NaN or an infinity (or of the wrong length),
//! or with a value no state in the plausibility box can produce (the design's
//! state box widened by half its width on each side, see
//! [`RuntimeModel::set_state_box`]: e.g. 10 rad or 1e300 for a joint angle),
//! raises [`StepFlags::FAULT`]: the last estimate `x̂`, `τ̂_F` and μ are held,
//! `z` is frozen, the law runs on the held estimate (so the torque is finite
//! and within its limits), and the disturbance observer is paused. On the
//! first good measurement the RUIO is re-initialised at the held estimate
//! with its measured components replaced by the measurement
//! (`x̂ = x̂_held + C⁺ (y − C x̂_held)`, `z = x̂ + E(μ) y`), flagged
//! [`StepFlags::RECOVERED`]; the disturbance observer resumes one step later,
//! when it again has two consecutive estimates. A non-finite reference holds
//! the last good one (and flags a fault). Φ or Ψ outside its box is clamped
//! to the box by the weights ([`StepFlags::PHI_CLAMPED`], [`StepFlags::PSI_CLAMPED`]).
//! An estimate outside the plausibility box (a plausible but wrong
//! measurement, e.g. a glitch, can push it there through the large gains of
//! an unknown-input observer) is projected onto the box and `z` is moved
//! with it ([`StepFlags::ESTIMATE_CLAMPED`]), so a glitch can never leave the
//! observer a state error larger than the box to forget.

pub mod baselines;
pub mod controller;
pub mod delay;
pub mod eig;
pub mod error;
pub mod gains;
pub(crate) mod linalg;
#[cfg(feature = "design")]
pub mod reference_gains;

pub use controller::{Controller, ControllerFile, RobotSpec, SchedulingSpec, FORMAT_VERSION};
pub use error::{Error, Result};

use crate::delay::{InputHistory, RingingDetector, RingingSpec};
use crate::gains::{
    ControllerGains, GainSet, InputScheme, ObserverGains, PlantSpec, Rows, StaticControllerGains,
};
use linalg::*;
#[cfg(feature = "design")]
use lpv_model::LpvModel;
use lpv_model::{Polytope, Scheduler};

/// Status bits of one control step (a small bitflags-like set).
///
/// Bits 0–4 are events, bits `32 + i` say that joint `i`'s torque was
/// saturated (Eq. 29); at most 32 joints are supported.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct StepFlags(u64);

impl StepFlags {
    /// No flag.
    pub const EMPTY: StepFlags = StepFlags(0);
    /// A measurement (or reference) was NaN/∞: the last estimate was held.
    pub const FAULT: StepFlags = StepFlags(1);
    /// Φ was outside the scheduling polytope and was clamped to it.
    pub const PHI_CLAMPED: StepFlags = StepFlags(1 << 1);
    /// Some ψ_i of Eq. (30) was outside `[0, 1]` (or NaN) and was clamped.
    pub const PSI_CLAMPED: StepFlags = StepFlags(1 << 2);
    /// First good step after a fault: the estimator was re-initialised.
    pub const RECOVERED: StepFlags = StepFlags(1 << 3);
    /// (Simulator) a joint hit its position limit during the period.
    pub const HARD_STOP: StepFlags = StepFlags(1 << 4);
    /// The state estimate left the plausibility box and was projected back onto it.
    pub const ESTIMATE_CLAMPED: StepFlags = StepFlags(1 << 5);
    /// (Timed steps, [`step_at`]) the measured period since the last step
    /// differs from Ts by more than [`RuntimeModel::timing_tolerance`]·Ts, or
    /// the timestamp is not finite or not increasing.
    pub const TIMING: StepFlags = StepFlags(1 << 6);
    /// The disturbance estimate τ̂_F is ringing: alternating swings that do
    /// not decay, faster than a quarter second, above 2 % of ū, for three
    /// cycles ([`crate::delay::RingingDetector`]); the sign of a loop whose
    /// delay the design does not know.
    pub const RINGING: StepFlags = StepFlags(1 << 7);
    const SAT_SHIFT: u32 = 32;
    /// Most joints whose saturation bits fit.
    pub const MAX_JOINTS: usize = 32;

    /// The raw bits.
    pub fn bits(self) -> u64 {
        self.0
    }
    /// From raw bits.
    pub fn from_bits(bits: u64) -> StepFlags {
        StepFlags(bits)
    }
    /// Whether every bit of `other` is set.
    pub fn contains(self, other: StepFlags) -> bool {
        self.0 & other.0 == other.0
    }
    /// Sets the bits of `other`.
    pub fn insert(&mut self, other: StepFlags) {
        self.0 |= other.0;
    }
    /// Clears every bit.
    pub fn clear(&mut self) {
        self.0 = 0;
    }
    /// The saturation bit of joint `i`.
    pub fn saturated_joint(i: usize) -> StepFlags {
        if i < Self::MAX_JOINTS {
            StepFlags(1 << (Self::SAT_SHIFT + i as u32))
        } else {
            StepFlags(0)
        }
    }
    /// Whether joint `i` was saturated.
    pub fn saturated(self, i: usize) -> bool {
        i < Self::MAX_JOINTS && self.contains(Self::saturated_joint(i))
    }
    /// Whether any joint was saturated.
    pub fn any_saturated(self) -> bool {
        self.0 >> Self::SAT_SHIFT != 0
    }
    /// Whether a fault was flagged.
    pub fn fault(self) -> bool {
        self.contains(Self::FAULT)
    }
}

/// Which state-feedback law the runtime applies.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ControlLaw {
    /// The shifting controller `K[n][m]`, `S[n][m]` with weights ν(Ψ) (Eq. 28).
    Shifting,
    /// A static controller of the gain set (`fast`, `slow`; Sec. 6.2.3), by name.
    Static(String),
}

/// Constant data of the complete scheme: gains, plant vertices, polytopes,
/// limits. Build once with [`RuntimeModel::new`].
#[derive(Debug, Clone)]
pub struct RuntimeModel {
    /// Number of joints N.
    pub n_joints: usize,
    /// State dimension `n_x = 2N`.
    pub nx: usize,
    /// Measured outputs `n_y`.
    pub ny: usize,
    /// Inputs `n_u = N`.
    pub nu: usize,
    /// Regulated outputs `n_r` (length of `q_r`).
    pub nr: usize,
    /// Scheduling vertices `2^nΦ`.
    pub n_vert: usize,
    /// Shifting vertices of the active law (`2^nΨ`, or 1 for a static law).
    pub n_shift: usize,
    /// Sampling time, s.
    pub ts: f64,
    /// Symmetric torque limits ū, N·m.
    pub u_max: Vec<f64>,
    /// The active law.
    pub law: ControlLaw,
    /// The model's input (gain set's `plant.input`): torque, or the
    /// inertia-normalised acceleration (module docs).
    pub input: InputScheme,
    /// Inertia-normalised input: add `n(q̂, q̂̇)` to the torque.
    pub nle_compensation: bool,
    /// With `controller.feedforward = "trajectory"` (shifting law only): the
    /// joint of each regulated output; the law adds `K_q̇ q̇_r + q̈_r`
    /// ([`set_reference_derivatives`]). Empty: the paper's Eq. (24).
    pub(crate) ff_joint: Vec<usize>,
    /// The robot's chain (constant data of the torque map; also what the
    /// scheduler's gravity uses).
    pub(crate) robot: robot_urdf::Model,
    /// Loop delay `d` in periods (the gain set's `plant.delay_periods`): the
    /// torque computed at `t_k` acts over `[t_{k+d}, t_{k+d+1})`
    /// ([`crate::delay`]).
    pub delay: usize,
    /// Columns of the law's gains: `n_x` (delay-free gains; with `d > 0`
    /// they act on the predicted `x̂(k+d|k)`), or `n_x + d n_u` for gains on
    /// the delay-augmented model (`plant.delay_compensation = "augmented"`),
    /// acting on `[x̂; v₁; …; v_d]` (`lpv_synth::delay_augmented`).
    pub k_cols: usize,
    /// Tolerance of the timing check of [`step_at`], as a fraction of Ts
    /// (default 0.2: a step 2 ms early or late at Ts = 10 ms is flagged
    /// [`StepFlags::TIMING`]).
    pub timing_tolerance: f64,
    /// The ringing detector's parameters ([`StepFlags::RINGING`]).
    pub ringing: RingingSpec,
    pub(crate) a: Vec<f64>,
    pub(crate) b: Vec<f64>,
    pub(crate) c: Vec<f64>,
    pub(crate) c_pinv: Vec<f64>,
    pub(crate) e: Vec<f64>,
    pub(crate) n_obs: Vec<f64>,
    pub(crate) g_obs: Vec<f64>,
    pub(crate) l_obs: Vec<f64>,
    pub(crate) k: Vec<f64>,
    pub(crate) s: Vec<f64>,
    pub(crate) phi_poly: Polytope,
    pub(crate) psi_poly: Polytope,
    pub(crate) scheduler: Scheduler,
    pub(crate) x_lo: Vec<f64>,
    pub(crate) x_hi: Vec<f64>,
    pub(crate) y_lo: Vec<f64>,
    pub(crate) y_hi: Vec<f64>,
}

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
                expected: if ny == 0 { 0 } else { c.len() / ny },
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

    fn check(&self, nx: usize, ny: usize) -> Result<()> {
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

fn flatten(what: &str, m: &Rows, rows: usize, cols: usize, out: &mut Vec<f64>) -> Result<()> {
    if m.len() != rows || m.iter().any(|r| r.len() != cols) {
        return Err(Error::GainSet {
            what: format!(
                "{what} is {}×{}, expected {rows}×{cols}",
                m.len(),
                m.first().map_or(0, Vec::len)
            ),
        });
    }
    for (i, r) in m.iter().enumerate() {
        for (j, v) in r.iter().enumerate() {
            if !v.is_finite() {
                return Err(Error::GainSet {
                    what: format!("{what}[{i}][{j}] = {v} is not finite"),
                });
            }
            out.push(*v);
        }
    }
    Ok(())
}

impl RuntimeModel {
    /// Builds the runtime model from a gain set and the scheduling function Φ(q, q̇)
    /// of the LPV model the gains were designed for. `law` selects the shifting
    /// controller or a static one by name. Every matrix is checked for shape
    /// and finiteness; the scheduler must have as many parameters as the gain
    /// set's scheduling polytope.
    pub fn new(gains: &GainSet, scheduler: Scheduler, law: ControlLaw) -> Result<RuntimeModel> {
        Self::from_specs(
            &gains.plant,
            &gains.observer,
            &gains.controller,
            &gains.static_controllers,
            scheduler,
            law,
        )
    }

    /// [`RuntimeModel::new`] from the parts of a gain set: the plant, the
    /// RUIO gains, the shifting controller and the static controllers (read
    /// only by a [`ControlLaw::Static`] law). The same checks.
    pub fn from_specs(
        p: &PlantSpec,
        o: &ObserverGains,
        cg: &ControllerGains,
        static_controllers: &[StaticControllerGains],
        scheduler: Scheduler,
        law: ControlLaw,
    ) -> Result<RuntimeModel> {
        let robot = scheduler.robot().clone();
        let n = scheduler.n_joints();
        let nx = 2 * n;
        let nu = p.b.first().and_then(|b| b.first()).map_or(0, Vec::len);
        let ny = p.c.len();
        let nr = p.c_r.len();
        // The law's state: x̂, or [x̂; v₁; …; v_d] for gains on the
        // delay-augmented model (lpv_synth::delay_augmented).
        let k_cols = if p.augmented() {
            nx + p.delay_periods * nu
        } else {
            nx
        };
        if n == 0 || n > StepFlags::MAX_JOINTS {
            return Err(Error::Invalid {
                what: "number of joints".into(),
                message: format!("{n} (supported: 1..={})", StepFlags::MAX_JOINTS),
            });
        }
        if nu != n {
            return Err(Error::Dimension {
                what: "inputs of the gain set's B (one torque per joint)".into(),
                expected: n,
                got: nu,
            });
        }
        let n_phi = p.scheduling.names.len();
        if p.scheduling.min.len() != n_phi || p.scheduling.max.len() != n_phi {
            return Err(Error::GainSet {
                what: "scheduling polytope bounds do not match its names".into(),
            });
        }
        if scheduler.n_params() != n_phi {
            return Err(Error::Dimension {
                what: "scheduling parameters (LPV model vs gain set)".into(),
                expected: n_phi,
                got: scheduler.n_params(),
            });
        }
        let phi_poly = Polytope::new(p.scheduling.min.clone(), p.scheduling.max.clone())?;
        let n_vert = phi_poly.n_vertices();
        let count = |what: &str, got: usize| -> Result<()> {
            if got != n_vert {
                Err(Error::GainSet {
                    what: format!(
                        "{what} has {got} vertex matrices, the polytope has {n_vert} vertices"
                    ),
                })
            } else {
                Ok(())
            }
        };
        count("plant.a", p.a.len())?;
        count("plant.b", p.b.len())?;
        count("observer.e", o.e.len())?;
        count("observer.n", o.n.len())?;
        count("observer.g", o.g.len())?;
        count("observer.l", o.l.len())?;
        if p.torque_limits.len() != n
            || p.torque_limits.iter().any(|u| !(u.is_finite() && *u > 0.0))
        {
            return Err(Error::GainSet {
                what: format!(
                    "plant.torque_limits must be {n} positive numbers, got {:?}",
                    p.torque_limits
                ),
            });
        }
        if !(p.ts.is_finite() && p.ts > 0.0) {
            return Err(Error::GainSet {
                what: format!("plant.ts = {} is not a positive sampling time", p.ts),
            });
        }
        let (mut a, mut b, mut c, mut e, mut n_obs, mut g_obs, mut l_obs) = (
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
        );
        for v in 0..n_vert {
            flatten(&format!("plant.a[{v}]"), &p.a[v], nx, nx, &mut a)?;
            flatten(&format!("plant.b[{v}]"), &p.b[v], nx, nu, &mut b)?;
            flatten(&format!("observer.e[{v}]"), &o.e[v], nx, ny, &mut e)?;
            flatten(&format!("observer.n[{v}]"), &o.n[v], nx, nx, &mut n_obs)?;
            flatten(&format!("observer.g[{v}]"), &o.g[v], nx, nu, &mut g_obs)?;
            flatten(&format!("observer.l[{v}]"), &o.l[v], nx, ny, &mut l_obs)?;
        }
        flatten("plant.c", &p.c, ny, nx, &mut c)?;
        let mut c_r = Vec::new();
        flatten("plant.c_r", &p.c_r, nr, nx, &mut c_r)?;
        // C⁺ = Cᵀ (C Cᵀ)⁻¹ (C has full row rank for a sensible output map).
        let cm = nalgebra::DMatrix::from_row_slice(ny, nx, &c);
        let cct = &cm * cm.transpose();
        let inv = cct.clone().try_inverse().ok_or_else(|| Error::GainSet {
            what: "plant.c does not have full row rank (C Cᵀ is singular)".into(),
        })?;
        let pinv = cm.transpose() * inv;
        let c_pinv: Vec<f64> = (0..nx)
            .flat_map(|i| (0..ny).map(move |j| (i, j)))
            .map(|(i, j)| pinv[(i, j)])
            .collect();

        let (k, s, n_shift, psi_poly) = match &law {
            ControlLaw::Shifting => {
                let n_psi = cg.shifting.names.len();
                if n_psi != n && n_psi != 0 {
                    return Err(Error::GainSet {
                        what: format!("controller.shifting has {n_psi} parameters, expected one per joint ({n}, Eq. 30), or none (shifting = false)"),
                    });
                }
                // Without shifting (`controller.shifting = false`) there is one
                // region: ψ is still computed and logged on the unit box, ν = [1].
                let (psi_poly, n_shift) = if n_psi == 0 {
                    (Polytope::unit(n)?, 1)
                } else {
                    let poly = Polytope::new(cg.shifting.min.clone(), cg.shifting.max.clone())?;
                    let count = poly.n_vertices();
                    (poly, count)
                };
                count("controller.k", cg.k.len())?;
                count("controller.s", cg.s.len())?;
                let (mut k, mut s) = (Vec::new(), Vec::new());
                for v in 0..n_vert {
                    if cg.k[v].len() != n_shift || cg.s[v].len() != n_shift {
                        return Err(Error::GainSet {
                            what: format!(
                                "controller.k[{v}] / s[{v}] need {n_shift} shifting vertices"
                            ),
                        });
                    }
                    for m in 0..n_shift {
                        flatten(
                            &format!("controller.k[{v}][{m}]"),
                            &cg.k[v][m],
                            nu,
                            k_cols,
                            &mut k,
                        )?;
                        flatten(
                            &format!("controller.s[{v}][{m}]"),
                            &cg.s[v][m],
                            nu,
                            nr,
                            &mut s,
                        )?;
                    }
                }
                (k, s, n_shift, psi_poly)
            }
            ControlLaw::Static(name) => {
                let sc = static_controllers
                    .iter()
                    .find(|c| &c.name == name)
                    .ok_or_else(|| Error::GainSet {
                        what: format!(
                            "no static controller named `{name}` (available: {})",
                            static_controllers
                                .iter()
                                .map(|c| c.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    })?;
                count(&format!("static controller `{name}` k"), sc.k.len())?;
                count(&format!("static controller `{name}` s"), sc.s.len())?;
                let (mut k, mut s) = (Vec::new(), Vec::new());
                for v in 0..n_vert {
                    flatten(
                        &format!("static `{name}` k[{v}]"),
                        &sc.k[v],
                        nu,
                        k_cols,
                        &mut k,
                    )?;
                    flatten(&format!("static `{name}` s[{v}]"), &sc.s[v], nu, nr, &mut s)?;
                }
                // ψ is still computed (and logged) on the unit box; ν = [1].
                (k, s, 1, Polytope::unit(n)?)
            }
        };
        let ff_joint = if cg.feedforward.is_none() || !matches!(law, ControlLaw::Shifting) {
            vec![]
        } else {
            if p.input != InputScheme::InertiaNormalised {
                return Err(Error::GainSet {
                    what: "controller.feedforward = \"trajectory\" needs plant.input = \"inertia_normalised\"".into(),
                });
            }
            // Each regulated output must be one joint position.
            let mut joints = Vec::with_capacity(nr);
            for r in 0..nr {
                let row = &c_r[r * nx..(r + 1) * nx];
                let nz: Vec<usize> = (0..nx).filter(|&j| row[j] != 0.0).collect();
                match nz.as_slice() {
                    [j] if *j >= n && row[*j] == 1.0 => joints.push(*j - n),
                    _ => {
                        return Err(Error::GainSet {
                            what: format!("controller.feedforward = \"trajectory\": regulated output {r} is not a joint position"),
                        })
                    }
                }
            }
            joints
        };
        Ok(RuntimeModel {
            n_joints: n,
            nx,
            ny,
            nu,
            nr,
            n_vert,
            n_shift,
            ts: p.ts,
            u_max: p.torque_limits.clone(),
            law,
            input: p.input,
            nle_compensation: p.nle_compensation && p.input == InputScheme::InertiaNormalised,
            ff_joint,
            robot,
            delay: p.delay_periods,
            k_cols,
            timing_tolerance: 0.2,
            ringing: RingingSpec::default(),
            a,
            b,
            c,
            c_pinv,
            e,
            n_obs,
            g_obs,
            l_obs,
            k,
            s,
            phi_poly,
            psi_poly,
            scheduler,
            x_lo: vec![f64::NEG_INFINITY; nx],
            x_hi: vec![f64::INFINITY; nx],
            y_lo: vec![f64::NEG_INFINITY; ny],
            y_hi: vec![f64::INFINITY; ny],
        })
    }

    /// Sets the plausibility box from the design's state box `[min, max]`
    /// (`n_x` entries, Eq. 3 order): the box is widened by half its width on
    /// each side; a measurement whose value is outside the image of the
    /// widened box under `C` is treated as a bad measurement
    /// ([`StepFlags::FAULT`]), and an estimate outside the widened box is
    /// projected back onto it ([`StepFlags::ESTIMATE_CLAMPED`]). Without a box
    /// (after [`RuntimeModel::new`]) only non-finite measurements are faults.
    pub fn set_state_box(&mut self, min: &[f64], max: &[f64]) -> Result<()> {
        if min.len() != self.nx || max.len() != self.nx {
            return Err(Error::Dimension {
                what: "state box".into(),
                expected: self.nx,
                got: min.len().min(max.len()),
            });
        }
        let p = Plausibility::from_state_box(&self.c, self.ny, min, max)?;
        self.set_plausibility(&p)
    }

    /// Sets the plausibility thresholds directly (what
    /// [`RuntimeModel::set_state_box`] derives from a state box): a
    /// measurement outside `[y_min, y_max]` is a fault, an estimate outside
    /// `[x_min, x_max]` is projected onto it. Lengths `n_x`, `n_y`; every
    /// bound finite and `min ≤ max`.
    pub fn set_plausibility(&mut self, p: &Plausibility) -> Result<()> {
        p.check(self.nx, self.ny)?;
        self.x_lo.copy_from_slice(&p.x_min);
        self.x_hi.copy_from_slice(&p.x_max);
        self.y_lo.copy_from_slice(&p.y_min);
        self.y_hi.copy_from_slice(&p.y_max);
        Ok(())
    }

    /// The plausibility thresholds in force (±∞ where none was set).
    pub fn plausibility(&self) -> Plausibility {
        Plausibility {
            x_min: self.x_lo.clone(),
            x_max: self.x_hi.clone(),
            y_min: self.y_lo.clone(),
            y_max: self.y_hi.clone(),
        }
    }

    /// [`RuntimeModel::new`] with the scheduler of `lpv`, and the
    /// plausibility box of [`RuntimeModel::set_state_box`] from its state box.
    #[cfg(feature = "design")]
    pub fn from_lpv(gains: &GainSet, lpv: &LpvModel, law: ControlLaw) -> Result<RuntimeModel> {
        let mut m = Self::new(gains, lpv.scheduler(), law)?;
        m.set_state_box(&lpv.state_min, &lpv.state_max)?;
        Ok(m)
    }

    /// Whether the law adds the trajectory feedforward
    /// (`controller.feedforward = "trajectory"`, shifting law only): the
    /// caller then supplies `q̇_r`, `q̈_r` by [`set_reference_derivatives`].
    pub fn has_trajectory_feedforward(&self) -> bool {
        !self.ff_joint.is_empty()
    }

    /// The measured-output matrix `C` (row-major, `n_y × n_x`).
    pub fn c(&self) -> &[f64] {
        &self.c
    }

    /// Number of shifting parameters (= joints).
    pub fn n_psi(&self) -> usize {
        self.psi_poly.n_params()
    }

    /// Number of ν weights logged (`2^N` for both laws: for a static law all
    /// weight is reported on the law's single region, entry 0).
    pub fn n_nu(&self) -> usize {
        self.n_shift
    }
}

/// Workspace and state of the complete scheme (observer state `z`, last
/// estimate, last input, disturbance estimate, and scratch). Every buffer is
/// allocated here, once.
#[derive(Debug, Clone)]
pub struct RuntimeData {
    scheduler: Scheduler,
    /// RUIO state `z(k)` (Eq. 16).
    pub z: Vec<f64>,
    /// State estimate `x̂(k) = [q̇̂; q̂]`.
    pub x_hat: Vec<f64>,
    /// Previous estimate `x̂(k−1)`.
    pub x_hat_prev: Vec<f64>,
    /// Previous model input the disturbance observer sees, the input the
    /// plant received over the last period `u(k−1−d)` (`u(k−1)` without
    /// delay): the applied torque, N·m (torque input, the input of Eq. (13)
    /// and of the EKF), or the acceleration `M̂⁻¹(τ − Ĝ − n̂)` it gave the
    /// model, rad/s² (inertia-normalised).
    pub u_prev: Vec<f64>,
    /// This step's model input (what becomes `u_prev`): see
    /// [`RuntimeData::u_prev`]; set by [`compensate_and_saturate`].
    pub u_model: Vec<f64>,
    /// Inertia-normalised input: the disturbance estimate in acceleration
    /// units `ŵ`, rad/s² (`τ̂_F = M̂ ŵ`); zero for a torque input.
    pub w_hat: Vec<f64>,
    /// Inertia-normalised input with `nle_compensation`: `n(q̂, q̂̇)`, the
    /// Coriolis and centrifugal torques at the estimate, N·m; else zero.
    pub nle_hat: Vec<f64>,
    /// Inertia-normalised input: `M(q̂)` (row-major, N×N), kg·m².
    pub m_hat: Vec<f64>,
    /// The last `d + 1` commanded model inputs (τ for torque designs),
    /// newest first ([`crate::delay::InputHistory`]).
    pub inputs: InputHistory,
    /// The estimate forwarded by `d` periods, `x̂(k+d|k)`, that the law acts
    /// on (equal to `x̂` without delay; [`crate::delay`]).
    pub x_pred: Vec<f64>,
    /// The delay-augmented state the law acts on with augmented gains,
    /// `[x̂; v₁; …; v_d]`, `v_j = u(k−j) + τ̂_F + ĝ` (torque input; `+ ŵ` for
    /// the inertia-normalised one): `n_x + d n_u` entries, or `n_x` (unused)
    /// otherwise.
    pub x_aug: Vec<f64>,
    /// Timestamp of the last timed step ([`step_at`]), s; NaN before the first.
    pub t_prev: f64,
    ringing: RingingDetector,
    /// Scheduling parameters Φ at the estimate.
    pub phi: Vec<f64>,
    /// Polytopic weights μ(Φ(k)).
    pub mu: Vec<f64>,
    /// Weights μ(Φ(k−1)).
    pub mu_prev: Vec<f64>,
    /// Disturbance torque estimate `τ̂_F(k)`, N·m (Eq. 13, one-step predictor).
    pub tau_f_hat: Vec<f64>,
    /// Gravity effect `ĝ(k) = −G(q̂(k))`, N·m (the 𝔤 of Eqs. 3 and 27).
    pub g_hat: Vec<f64>,
    /// Shifting variables ψ (Eq. 30), after clamping.
    pub psi: Vec<f64>,
    /// Shifting weights ν(Ψ).
    pub nu_w: Vec<f64>,
    /// State-feedback part `u_c` (Eq. 24 / 28), N·m.
    pub u_c: Vec<f64>,
    /// Commanded (saturated) torque τ(k), N·m (Eqs. 27, 29).
    pub tau: Vec<f64>,
    /// Flags of the last step.
    pub flags: StepFlags,
    /// Last good reference.
    pub q_r_last: Vec<f64>,
    /// Reference velocity q̇_r (rad/s, `n_r`) for the trajectory feedforward.
    pub qd_r: Vec<f64>,
    /// Reference acceleration q̈_r (rad/s², `n_r`) for the trajectory feedforward.
    pub qdd_r: Vec<f64>,
    grav_prev: Vec<f64>,
    grav: Vec<f64>,
    robot_data: robot_urdf::Data,
    m_chol: Vec<f64>,
    m_ok: bool,
    valid_prev: bool,
    faulted: bool,
    // scratch
    m_xy: Vec<f64>,
    m_xx: Vec<f64>,
    m_xu: Vec<f64>,
    m_ux: Vec<f64>,
    m_ur: Vec<f64>,
    m_uu: Vec<f64>,
    v_x: Vec<f64>,
    v_x2: Vec<f64>,
    v_y: Vec<f64>,
    v_u: Vec<f64>,
    w_mn: Vec<f64>,
}

impl RuntimeData {
    /// A workspace for `model`, at the zero state (call [`reset`] to start
    /// from another initial estimate).
    pub fn new(model: &RuntimeModel) -> RuntimeData {
        let (nx, ny, nu, nr) = (model.nx, model.ny, model.nu, model.nr);
        let mut d = RuntimeData {
            scheduler: model.scheduler.clone(),
            z: vec![0.0; nx],
            x_hat: vec![0.0; nx],
            x_hat_prev: vec![0.0; nx],
            u_prev: vec![0.0; nu],
            u_model: vec![0.0; nu],
            w_hat: vec![0.0; nu],
            nle_hat: vec![0.0; nu],
            m_hat: vec![0.0; nu * nu],
            inputs: InputHistory::new(nu, model.delay),
            x_pred: vec![0.0; nx],
            x_aug: vec![0.0; model.k_cols],
            t_prev: f64::NAN,
            ringing: RingingDetector::new(model.ringing, &model.u_max),
            phi: vec![0.0; model.phi_poly.n_params()],
            mu: vec![0.0; model.n_vert],
            mu_prev: vec![0.0; model.n_vert],
            tau_f_hat: vec![0.0; nu],
            g_hat: vec![0.0; nu],
            psi: vec![1.0; model.n_psi()],
            nu_w: vec![0.0; model.n_shift],
            u_c: vec![0.0; nu],
            tau: vec![0.0; nu],
            flags: StepFlags::EMPTY,
            q_r_last: vec![0.0; nr],
            qd_r: vec![0.0; nr],
            qdd_r: vec![0.0; nr],
            grav_prev: vec![0.0; nu],
            grav: vec![0.0; nu],
            robot_data: robot_urdf::Data::new(&model.robot),
            m_chol: vec![0.0; nu * nu],
            m_ok: false,
            valid_prev: false,
            faulted: false,
            m_xy: vec![0.0; nx * ny],
            m_xx: vec![0.0; nx * nx],
            m_xu: vec![0.0; nx * nu],
            m_ux: vec![0.0; nu * model.k_cols],
            m_ur: vec![0.0; nu * nr],
            m_uu: vec![0.0; nu * nu],
            v_x: vec![0.0; nx],
            v_x2: vec![0.0; nx],
            v_y: vec![0.0; ny],
            v_u: vec![0.0; nu],
            w_mn: vec![0.0; model.n_vert * model.n_shift],
        };
        let x0 = vec![0.0; nx];
        reset(model, &mut d, &x0);
        d
    }

    /// The scheduler workspace (Φ and gravity evaluation).
    pub fn scheduler_mut(&mut self) -> &mut Scheduler {
        &mut self.scheduler
    }
}

/// Computes μ(Φ(x̂)) at the current estimate into `data.mu` (Φ into
/// `data.phi`); returns whether Φ was clamped. On a scheduler error (cannot
/// happen for a consistent model) the weights are left as they were and the
/// step is flagged as clamped.
fn weights_at_estimate(model: &RuntimeModel, data: &mut RuntimeData) -> bool {
    if data
        .scheduler
        .scheduling_state(&data.x_hat, &mut data.phi)
        .is_err()
    {
        return true;
    }
    match model.phi_poly.weights(&data.phi, &mut data.mu) {
        Ok(f) => !f.is_clean(),
        Err(_) => true,
    }
}

/// Projects `x` onto the plausibility box; returns whether it moved.
fn clamp_to_box(model: &RuntimeModel, x: &mut [f64]) -> bool {
    let mut moved = false;
    for ((v, lo), hi) in x.iter_mut().zip(&model.x_lo).zip(&model.x_hi) {
        if *v < *lo {
            *v = *lo;
            moved = true;
        } else if *v > *hi {
            *v = *hi;
            moved = true;
        }
    }
    moved
}

/// Gravity torque `G(q)` at the position part of `x` into `g`; on failure
/// (cannot happen for a consistent model) `g` is left unchanged.
fn gravity_at(model: &RuntimeModel, sched: &mut Scheduler, x: &[f64], g: &mut [f64]) {
    let n = model.n_joints;
    let _ = sched.model_eval().gravity_torque(&x[n..2 * n], g);
}

/// Inertia-normalised input: `M̂ = M(q̂)` (CRBA) and its Cholesky factor,
/// and `n̂ = n(q̂, q̂̇) − G(q̂)` with `nle_compensation` (else 0), at the
/// current estimate (`data.grav` must hold `G(q̂)`). Does nothing for a
/// torque input. On failure (cannot happen for a consistent model) the last
/// good values are kept.
fn dynamics_at_estimate(model: &RuntimeModel, data: &mut RuntimeData) {
    if model.input != InputScheme::InertiaNormalised {
        return;
    }
    let n = model.n_joints;
    let (qd, q) = data.x_hat.split_at(n);
    if let Ok(m) = robot_urdf::crba(&model.robot, &mut data.robot_data, q) {
        for i in 0..n {
            for j in 0..n {
                data.m_chol[i * n + j] = m[(i, j)];
            }
        }
        if cholesky(&mut data.m_chol, n) {
            for i in 0..n {
                for j in 0..n {
                    data.m_hat[i * n + j] = m[(i, j)];
                }
            }
            data.m_ok = true;
        } else if data.m_ok {
            // Restore the last good factor from the last good M̂.
            data.m_chol.copy_from_slice(&data.m_hat);
            let _ = cholesky(&mut data.m_chol, n);
        }
    }
    if model.nle_compensation {
        if let Ok(h) = robot_urdf::nonlinear_effects(&model.robot, &mut data.robot_data, q, qd) {
            for i in 0..n {
                data.nle_hat[i] = h[i] - data.grav[i];
            }
        }
    }
}

/// The reported disturbance torque of an inertia-normalised input,
/// `τ̂_F = M̂ ŵ`.
fn torque_of_w(model: &RuntimeModel, data: &mut RuntimeData) {
    let n = model.n_joints;
    gemv(
        &mut data.tau_f_hat,
        1.0,
        &data.m_hat,
        n,
        n,
        &data.w_hat,
        0.0,
    );
}

/// Re-initialises the estimator at the estimate `x0` (`n_x` entries; a
/// wrong-length or non-finite `x0` is replaced by zero): `x̂ = x0`,
/// `z = x0 + E(μ(x0)) C x0` (consistent with a measurement `y = C x0`),
/// `τ̂_F = 0`, `u(k−1) = 0`, no previous estimate for the disturbance
/// observer. Does not allocate.
pub fn reset(model: &RuntimeModel, data: &mut RuntimeData, x0: &[f64]) {
    let (nx, ny) = (model.nx, model.ny);
    if x0.len() == nx && all_finite(x0) {
        data.x_hat.copy_from_slice(x0);
    } else {
        data.x_hat.fill(0.0);
    }
    data.x_hat_prev.copy_from_slice(&data.x_hat);
    let clamped = weights_at_estimate(model, data);
    if clamped && data.mu.iter().sum::<f64>() == 0.0 {
        data.mu.fill(1.0 / model.n_vert as f64);
    }
    data.mu_prev.copy_from_slice(&data.mu);
    gemv(&mut data.v_y, 1.0, &model.c, ny, nx, &data.x_hat, 0.0);
    blend(&mut data.m_xy, &model.e, &data.mu, nx * ny);
    data.z.copy_from_slice(&data.x_hat);
    gemv(&mut data.z, 1.0, &data.m_xy, nx, ny, &data.v_y, 1.0);
    data.u_prev.fill(0.0);
    data.u_model.fill(0.0);
    data.w_hat.fill(0.0);
    data.nle_hat.fill(0.0);
    data.inputs.clear();
    data.x_pred.copy_from_slice(&data.x_hat);
    data.t_prev = f64::NAN;
    data.ringing.reset();
    data.tau.fill(0.0);
    data.u_c.fill(0.0);
    data.tau_f_hat.fill(0.0);
    gravity_at(model, &mut data.scheduler, &data.x_hat, &mut data.grav);
    data.grav_prev.copy_from_slice(&data.grav);
    dynamics_at_estimate(model, data);
    for (g, v) in data.g_hat.iter_mut().zip(&data.grav) {
        *g = -v;
    }
    data.psi.fill(1.0);
    data.nu_w.fill(0.0);
    data.valid_prev = false;
    data.faulted = false;
    data.flags = StepFlags::EMPTY;
}

/// Projects `data.x_hat` onto the plausibility box, computes μ(k) = μ(Φ(x̂))
/// and re-bases the observer on it, `z = x̂ + E(μ(k)) y` (module docs, step 1),
/// with the clamp flags.
fn settle_estimate(model: &RuntimeModel, data: &mut RuntimeData, y: &[f64]) {
    let (nx, ny) = (model.nx, model.ny);
    if clamp_to_box(model, &mut data.x_hat) {
        data.flags.insert(StepFlags::ESTIMATE_CLAMPED);
    }
    if weights_at_estimate(model, data) {
        data.flags.insert(StepFlags::PHI_CLAMPED);
    }
    blend(&mut data.m_xy, &model.e, &data.mu, nx * ny);
    data.z.copy_from_slice(&data.x_hat);
    gemv(&mut data.z, 1.0, &data.m_xy, nx, ny, y, 1.0);
}

/// Steps 1–3: RUIO output, weights μ, gravity and the disturbance observer,
/// for the measurement `y(k)`. Sets `data.x_hat`, `mu`, `phi`, `g_hat`,
/// `tau_f_hat` and the fault/clamp flags (the flags are cleared first).
pub fn estimate(model: &RuntimeModel, data: &mut RuntimeData, y: &[f64]) {
    let (nx, ny, nu) = (model.nx, model.ny, model.nu);
    data.flags.clear();
    let plausible = y.len() == ny
        && y.iter()
            .zip(model.y_lo.iter().zip(&model.y_hi))
            .all(|(v, (lo, hi))| v.is_finite() && *v >= *lo && *v <= *hi);
    if !plausible {
        data.flags.insert(StepFlags::FAULT);
        data.faulted = true;
        data.valid_prev = false;
        return;
    }
    if data.faulted {
        // Re-initialise at the held estimate with the measured part replaced.
        gemv(&mut data.v_y, -1.0, &model.c, ny, nx, &data.x_hat, 0.0);
        for (r, yi) in data.v_y.iter_mut().zip(y) {
            *r += yi;
        }
        gemv(&mut data.x_hat, 1.0, &model.c_pinv, nx, ny, &data.v_y, 1.0);
        settle_estimate(model, data, y);
        data.faulted = false;
        data.flags.insert(StepFlags::RECOVERED);
    } else {
        // x̂ = z − E(μ(k−1)) y  →  μ(k) = μ(Φ(x̂))  →  z ← x̂ + E(μ(k)) y.
        blend(&mut data.m_xy, &model.e, &data.mu, nx * ny);
        data.v_x.copy_from_slice(&data.z);
        gemv(&mut data.v_x, -1.0, &data.m_xy, nx, ny, y, 1.0);
        if all_finite(&data.v_x) {
            data.x_hat.copy_from_slice(&data.v_x);
            settle_estimate(model, data, y);
        } else {
            // Defensive: an observer blow-up is treated like a bad measurement.
            data.flags.insert(StepFlags::FAULT);
            data.faulted = true;
            data.valid_prev = false;
            data.mu.copy_from_slice(&data.mu_prev);
            return;
        }
    }
    // Gravity at the new estimate (and M̂, n̂ for a normalised input).
    gravity_at(model, &mut data.scheduler, &data.x_hat, &mut data.grav);
    for (g, v) in data.g_hat.iter_mut().zip(&data.grav) {
        *g = -v;
    }
    dynamics_at_estimate(model, data);
    // Disturbance observer (Eq. 13), needs x̂(k−1), u(k−1) of a good step.
    if data.valid_prev {
        // r = x̂(k) − A(μ(k−1)) x̂(k−1) − B(μ(k−1)) u(k−1)
        blend(&mut data.m_xx, &model.a, &data.mu_prev, nx * nx);
        blend(&mut data.m_xu, &model.b, &data.mu_prev, nx * nu);
        data.v_x2.copy_from_slice(&data.x_hat);
        gemv(
            &mut data.v_x2,
            -1.0,
            &data.m_xx,
            nx,
            nx,
            &data.x_hat_prev,
            1.0,
        );
        gemv(&mut data.v_x2, -1.0, &data.m_xu, nx, nu, &data.u_prev, 1.0);
        // τ̂ = (BᵀB)⁻¹ Bᵀ r + G(q̂(k−1))
        gram(&mut data.m_uu, &data.m_xu, nx, nu);
        gemv_t(&mut data.v_u, 1.0, &data.m_xu, nx, nu, &data.v_x2, 0.0);
        if cholesky(&mut data.m_uu, nu) {
            cholesky_solve(&data.m_uu, nu, &mut data.v_u);
            if all_finite(&data.v_u) {
                match model.input {
                    InputScheme::Torque => {
                        for i in 0..nu {
                            data.tau_f_hat[i] = data.v_u[i] + data.grav_prev[i];
                        }
                    }
                    // ŵ(k−1) = B† r in rad/s²: the torque map compensates
                    // gravity, so no G term (module docs).
                    InputScheme::InertiaNormalised => data.w_hat.copy_from_slice(&data.v_u),
                }
            }
        }
        if data.ringing.update(&data.tau_f_hat) {
            data.flags.insert(StepFlags::RINGING);
        }
    }
    if model.input == InputScheme::InertiaNormalised {
        torque_of_w(model, data);
    }
}

/// Steps 4–5 for the shifting (or static) law: ψ, ν, `u_c`, compensation and
/// saturation. Uses `data.x_hat`, `mu`, `tau_f_hat`, `g_hat` (from
/// [`estimate`] or another estimator) and the reference `q_r` (rad, `n_r`).
pub fn shifting_law(model: &RuntimeModel, data: &mut RuntimeData, q_r: &[f64]) {
    let (nx, nu, nr) = (model.nx, model.nu, model.nr);
    if q_r.len() == nr && all_finite(q_r) {
        data.q_r_last.copy_from_slice(q_r);
    } else {
        data.flags.insert(StepFlags::FAULT);
    }
    shifting_weights(model, data);
    // w_{n,m} = μ_n ν_m; K̄ = Σ w K_{n,m}, S̄ = Σ w S_{n,m}.
    for n in 0..model.n_vert {
        for m in 0..model.n_shift {
            data.w_mn[n * model.n_shift + m] = data.mu[n] * data.nu_w[m];
        }
    }
    let kc = model.k_cols;
    blend(&mut data.m_ux, &model.k, &data.w_mn, nu * kc);
    blend(&mut data.m_ur, &model.s, &data.w_mn, nu * nr);
    if model.delay == 0 {
        gemv(&mut data.u_c, -1.0, &data.m_ux, nu, nx, &data.x_hat, 0.0);
    } else if kc > nx {
        augmented_state(model, data);
        gemv(&mut data.u_c, -1.0, &data.m_ux, nu, kc, &data.x_aug, 0.0);
    } else {
        predict(model, data);
        gemv(&mut data.u_c, -1.0, &data.m_ux, nu, nx, &data.x_pred, 0.0);
    }
    gemv(&mut data.u_c, 1.0, &data.m_ur, nu, nr, &data.q_r_last, 1.0);
    // Trajectory feedforward: u_c += K_q̇ q̇_r + q̈_r (regulated joint j).
    for (r, &j) in model.ff_joint.iter().enumerate() {
        for i in 0..nu {
            data.u_c[i] += data.m_ux[i * kc + j] * data.qd_r[r];
        }
        data.u_c[j] += data.qdd_r[r];
    }
    compensate_and_saturate(model, data);
}

/// Sets the reference velocity q̇_r (rad/s) and acceleration q̈_r (rad/s²)
/// of the next steps (`n_r` each, in regulated-output order), read by the
/// trajectory feedforward (`controller.feedforward = "trajectory"`) and
/// ignored otherwise. A wrong length or a non-finite entry sets both to 0.
/// Does not allocate.
pub fn set_reference_derivatives(
    model: &RuntimeModel,
    data: &mut RuntimeData,
    qd_r: &[f64],
    qdd_r: &[f64],
) {
    let nr = model.nr;
    if qd_r.len() == nr && qdd_r.len() == nr && all_finite(qd_r) && all_finite(qdd_r) {
        data.qd_r.copy_from_slice(qd_r);
        data.qdd_r.copy_from_slice(qdd_r);
    } else {
        data.qd_r.fill(0.0);
        data.qdd_r.fill(0.0);
    }
}

/// The input in flight `j` periods ago as the LPV model sees it, into
/// `out`: `v_j = u(k−j) + τ̂_F + ĝ` for a torque input (the commanded torque
/// plus the disturbance and gravity torques held at their current
/// estimates), `v_j = v(k−j) + ŵ` for the inertia-normalised input (the
/// commanded acceleration plus the disturbance in acceleration units).
fn in_flight(
    model: &RuntimeModel,
    inputs: &InputHistory,
    j: usize,
    data_extra: InFlightExtra<'_>,
    out: &mut [f64],
) {
    let u = inputs.ago(j);
    match model.input {
        InputScheme::Torque => {
            for (((v, u), t), g) in out
                .iter_mut()
                .zip(u)
                .zip(data_extra.tau_f_hat)
                .zip(data_extra.g_hat)
            {
                *v = u + t + g;
            }
        }
        InputScheme::InertiaNormalised => {
            for ((v, u), w) in out.iter_mut().zip(u).zip(data_extra.w_hat) {
                *v = u + w;
            }
        }
    }
}

/// The estimates [`in_flight`] adds to the stored inputs.
#[derive(Clone, Copy)]
struct InFlightExtra<'a> {
    tau_f_hat: &'a [f64],
    g_hat: &'a [f64],
    w_hat: &'a [f64],
}

/// `data.x_aug = [x̂; v₁; …; v_d]` for the augmented gains (see
/// [`RuntimeData::x_aug`]). Does not allocate.
fn augmented_state(model: &RuntimeModel, data: &mut RuntimeData) {
    let (nx, nu) = (model.nx, model.nu);
    data.x_aug[..nx].copy_from_slice(&data.x_hat);
    let extra = InFlightExtra {
        tau_f_hat: &data.tau_f_hat,
        g_hat: &data.g_hat,
        w_hat: &data.w_hat,
    };
    for j in 1..=model.delay {
        let out = &mut data.x_aug[nx + (j - 1) * nu..nx + j * nu];
        in_flight(model, &data.inputs, j, extra, out);
    }
}

/// The estimate forwarded by `d` periods into `data.x_pred` ([`crate::delay`]):
/// `x ← A(μ) x + B(μ) v_j` for `j = d, …, 1`, from `x̂(k)`, with the weights
/// μ(k) and the inputs in flight `v_j` of [`RuntimeData::x_aug`]. Does not
/// allocate.
fn predict(model: &RuntimeModel, data: &mut RuntimeData) {
    let (nx, nu) = (model.nx, model.nu);
    blend(&mut data.m_xx, &model.a, &data.mu, nx * nx);
    blend(&mut data.m_xu, &model.b, &data.mu, nx * nu);
    data.x_pred.copy_from_slice(&data.x_hat);
    for j in (1..=model.delay).rev() {
        let extra = InFlightExtra {
            tau_f_hat: &data.tau_f_hat,
            g_hat: &data.g_hat,
            w_hat: &data.w_hat,
        };
        in_flight(model, &data.inputs, j, extra, &mut data.v_u);
        gemv(&mut data.v_x2, 1.0, &data.m_xx, nx, nx, &data.x_pred, 0.0);
        gemv(&mut data.v_x2, 1.0, &data.m_xu, nx, nu, &data.v_u, 1.0);
        if !all_finite(&data.v_x2) {
            data.x_pred.copy_from_slice(&data.x_hat);
            return;
        }
        data.x_pred.copy_from_slice(&data.v_x2);
    }
}

/// ψ (Eq. 30) and ν; for a static law ν = [1].
fn shifting_weights(model: &RuntimeModel, data: &mut RuntimeData) {
    let mut clamped = false;
    for i in 0..model.n_psi() {
        let u2 = model.u_max[i] * model.u_max[i];
        let comp = match model.input {
            InputScheme::Torque => data.tau_f_hat[i] + data.g_hat[i],
            InputScheme::InertiaNormalised => data.tau_f_hat[i] + data.g_hat[i] - data.nle_hat[i],
        };
        let raw = (u2 - comp * comp) / u2;
        let v = if raw.is_nan() {
            0.0
        } else {
            raw.clamp(0.0, 1.0)
        };
        if v != raw {
            clamped = true;
        }
        data.psi[i] = v;
    }
    if model.n_shift == 1 {
        data.nu_w[0] = 1.0;
    } else {
        match model.psi_poly.weights(&data.psi, &mut data.nu_w) {
            Ok(f) => clamped |= !f.is_clean(),
            Err(_) => {
                clamped = true;
                data.nu_w.fill(1.0 / model.n_shift as f64);
            }
        }
    }
    if clamped {
        data.flags.insert(StepFlags::PSI_CLAMPED);
    }
}

/// Eq. (27) and (29): `τ = sat(u_c − (τ̂_F + ĝ))` from `data.u_c`, with the
/// per-joint saturation flags; for an inertia-normalised input `u_c` is an
/// acceleration and `τ = sat(M̂ u_c − (τ̂_F + ĝ − n̂))` (module docs). Sets
/// the model input [`RuntimeData::u_model`]. A non-finite entry (cannot
/// happen with finite gains) is replaced by 0 and flagged as a fault.
pub fn compensate_and_saturate(model: &RuntimeModel, data: &mut RuntimeData) {
    compensate(model, data, false);
}

/// [`compensate_and_saturate`] for a feedback `data.u_c` given in torque
/// whatever the model's input (the PD with active compensation):
/// `τ = sat(u_c − (τ̂_F + ĝ − n̂))`. The same function for a torque input.
pub fn compensate_and_saturate_torque(model: &RuntimeModel, data: &mut RuntimeData) {
    compensate(model, data, true);
}

fn compensate(model: &RuntimeModel, data: &mut RuntimeData, u_c_is_torque: bool) {
    let normalised = model.input == InputScheme::InertiaNormalised;
    let n = model.nu;
    if normalised && !u_c_is_torque {
        gemv(&mut data.v_u, 1.0, &data.m_hat, n, n, &data.u_c, 0.0);
    } else {
        data.v_u.copy_from_slice(&data.u_c);
    }
    for i in 0..model.nu {
        let comp = if normalised {
            data.tau_f_hat[i] + data.g_hat[i] - data.nle_hat[i]
        } else {
            data.tau_f_hat[i] + data.g_hat[i]
        };
        let mut t = data.v_u[i] - comp;
        if !t.is_finite() {
            t = 0.0;
            data.flags.insert(StepFlags::FAULT);
        }
        let lim = model.u_max[i];
        if t > lim {
            t = lim;
            data.flags.insert(StepFlags::saturated_joint(i));
        } else if t < -lim {
            t = -lim;
            data.flags.insert(StepFlags::saturated_joint(i));
        }
        data.tau[i] = t;
    }
    model_input(model, data);
}

/// The model input of this step, the one place that says what the
/// disturbance observer (Eq. 13) and the RUIO's known input see:
/// `u_model = τ` for a torque input; `u_model = M̂⁻¹ (τ − Ĝ − n̂)` for an
/// inertia-normalised one (the acceleration the applied, saturated torque
/// gives the double integrators).
fn model_input(model: &RuntimeModel, data: &mut RuntimeData) {
    match model.input {
        InputScheme::Torque => data.u_model.copy_from_slice(&data.tau),
        InputScheme::InertiaNormalised => {
            for i in 0..model.nu {
                data.u_model[i] = data.tau[i] + data.g_hat[i] - data.nle_hat[i];
            }
            cholesky_solve(&data.m_chol, model.nu, &mut data.u_model);
        }
    }
}

/// Step 6: `z(k+1) = Σ μ_n [N_n z + G_n u + L_n y]` with
/// `u = data.tau + data.tau_f_hat + data.g_hat` (module docs), and the bookkeeping for the next step's disturbance observer.
/// During a fault `z` is frozen.
pub fn propagate(model: &RuntimeModel, data: &mut RuntimeData, y: &[f64]) {
    let (nx, ny, nu) = (model.nx, model.ny, model.nu);
    if !data.faulted && y.len() == ny {
        blend(&mut data.m_xx, &model.n_obs, &data.mu, nx * nx);
        gemv(&mut data.v_x, 1.0, &data.m_xx, nx, nx, &data.z, 0.0);
        // Known input of Eq. (16a): the applied torque plus the disturbance
        // observer's estimate of the rest, u + τ̂_F + ĝ (see the module docs).
        match model.input {
            InputScheme::Torque => {
                // With a delay the plant receives u(k−d) over this period, not τ(k).
                let received = if model.delay == 0 {
                    &data.tau
                } else {
                    data.inputs.ago(model.delay)
                };
                for (((v, u), t), g) in data
                    .v_u
                    .iter_mut()
                    .zip(received)
                    .zip(&data.tau_f_hat)
                    .zip(&data.g_hat)
                {
                    *v = u + t + g;
                }
            }
            // The normalised model's input plus the disturbance in its units
            // (with a delay, the acceleration commanded d periods ago).
            InputScheme::InertiaNormalised => {
                let received = if model.delay == 0 {
                    &data.u_model
                } else {
                    data.inputs.ago(model.delay)
                };
                for i in 0..nu {
                    data.v_u[i] = received[i] + data.w_hat[i];
                }
            }
        }
        blend(&mut data.m_xu, &model.g_obs, &data.mu, nx * nu);
        gemv(&mut data.v_x, 1.0, &data.m_xu, nx, nu, &data.v_u, 1.0);
        blend(&mut data.m_xy, &model.l_obs, &data.mu, nx * ny);
        gemv(&mut data.v_x, 1.0, &data.m_xy, nx, ny, y, 1.0);
        if all_finite(&data.v_x) {
            data.z.copy_from_slice(&data.v_x);
            data.valid_prev = true;
        } else {
            data.faulted = true;
            data.valid_prev = false;
        }
    }
    data.x_hat_prev.copy_from_slice(&data.x_hat);
    data.mu_prev.copy_from_slice(&data.mu);
    data.grav_prev.copy_from_slice(&data.grav);
    record_input(model, data);
}

/// Stores the commanded model input (the torque `data.tau`; for the
/// inertia-normalised input `data.u_model`) as the newest input in flight and
/// sets `data.u_prev` to the input the plant receives over the coming
/// period, `u(k−d)` (the next step's `u(k−1−d)`). [`propagate`] calls it; an
/// external estimator (the EKF variation) that skips [`propagate`] calls it
/// after the law. Does not allocate.
pub fn record_input(model: &RuntimeModel, data: &mut RuntimeData) {
    // The model input: the torque, or the acceleration it gives the
    // inertia-normalised model.
    let u = match model.input {
        InputScheme::Torque => &data.tau,
        InputScheme::InertiaNormalised => &data.u_model,
    };
    data.inputs.push(u);
    if model.delay == 0 {
        data.u_prev.copy_from_slice(u);
    } else {
        let received = data.inputs.ago(model.delay + 1);
        data.u_prev.copy_from_slice(received);
    }
}

/// One complete control step (RUIO + DO + shifting law + compensation +
/// saturation + RUIO update) for measurement `y(k)` (`n_y`) and reference
/// `q_r(k)` (`n_r`, rad). Returns the torque to apply, N·m. Allocates nothing,
/// never panics; see the module docs for bad data.
pub fn step<'d>(
    model: &RuntimeModel,
    data: &'d mut RuntimeData,
    y: &[f64],
    q_r: &[f64],
) -> &'d [f64] {
    estimate(model, data, y);
    shifting_law(model, data, q_r);
    propagate(model, data, y);
    &data.tau
}

/// [`step`] with the caller's timestamp `t` (s, any origin) of the
/// measurement: flags [`StepFlags::TIMING`] when the period since the last
/// timed step differs from Ts by more than `timing_tolerance · Ts`, or `t`
/// is not finite or not after the last one (the step itself runs as
/// [`step`]: the gains assume Ts, and the flag tells the caller they were
/// applied off-period). The first timed step after [`reset`] is not checked.
pub fn step_at<'d>(
    model: &RuntimeModel,
    data: &'d mut RuntimeData,
    y: &[f64],
    q_r: &[f64],
    t: f64,
) -> &'d [f64] {
    estimate(model, data, y);
    check_timing(model, data, t);
    shifting_law(model, data, q_r);
    propagate(model, data, y);
    &data.tau
}

/// The timing check of [`step_at`] on `data.t_prev`; sets the flag.
fn check_timing(model: &RuntimeModel, data: &mut RuntimeData, t: f64) {
    if !t.is_finite() {
        data.flags.insert(StepFlags::TIMING);
        return;
    }
    if data.t_prev.is_finite() {
        let dt = t - data.t_prev;
        if dt <= 0.0 || (dt - model.ts).abs() > model.timing_tolerance * model.ts {
            data.flags.insert(StepFlags::TIMING);
        }
    }
    data.t_prev = t;
}

/// Sets the estimate from an external estimator (the EKF variation): copies
/// `x_hat` and `tau_f_hat`, recomputes μ(Φ(x̂)) and `ĝ = −G(q̂)`, and clears
/// the flags (keeping a fault if `fault`). Does not allocate.
pub fn set_estimate(
    model: &RuntimeModel,
    data: &mut RuntimeData,
    x_hat: &[f64],
    tau_f_hat: &[f64],
    fault: bool,
) {
    data.flags.clear();
    if fault {
        data.flags.insert(StepFlags::FAULT);
    }
    if x_hat.len() == model.nx && all_finite(x_hat) {
        data.x_hat.copy_from_slice(x_hat);
        if clamp_to_box(model, &mut data.x_hat) {
            data.flags.insert(StepFlags::ESTIMATE_CLAMPED);
        }
    }
    if tau_f_hat.len() == model.nu && all_finite(tau_f_hat) {
        data.tau_f_hat.copy_from_slice(tau_f_hat);
        if data.ringing.update(&data.tau_f_hat) {
            data.flags.insert(StepFlags::RINGING);
        }
    }
    if weights_at_estimate(model, data) {
        data.flags.insert(StepFlags::PHI_CLAMPED);
    }
    gravity_at(model, &mut data.scheduler, &data.x_hat, &mut data.grav);
    for (g, v) in data.g_hat.iter_mut().zip(&data.grav) {
        *g = -v;
    }
    dynamics_at_estimate(model, data);
    if model.input == InputScheme::InertiaNormalised && data.m_ok {
        // The external estimator gives torques: ŵ = M̂⁻¹ τ̂_F.
        data.w_hat.copy_from_slice(&data.tau_f_hat);
        cholesky_solve(&data.m_chol, model.nu, &mut data.w_hat);
    }
}

/// Sets the loop state the next [`step`] starts from, as if the previous
/// step had been good: the RUIO state `z(k)`, the previous estimate
/// `x̂(k−1)` (with μ(k−1) and `G(q̂(k−1))` from it) and the previous model
/// input `u(k−1)` ([`RuntimeData::u_prev`]). For the a-posteriori check
/// (`lpv_synth::check`), which linearises the one-period map of the loop in
/// these variables. Lengths must match (`n_x`, `n_x`, `n_u`).
pub fn set_loop_state(
    model: &RuntimeModel,
    data: &mut RuntimeData,
    z: &[f64],
    x_hat_prev: &[f64],
    u_prev: &[f64],
) {
    data.x_hat.copy_from_slice(x_hat_prev);
    data.x_hat_prev.copy_from_slice(x_hat_prev);
    weights_at_estimate(model, data);
    data.mu_prev.copy_from_slice(&data.mu);
    gravity_at(model, &mut data.scheduler, &data.x_hat, &mut data.grav);
    data.grav_prev.copy_from_slice(&data.grav);
    data.z.copy_from_slice(z);
    data.u_prev.copy_from_slice(u_prev);
    data.valid_prev = true;
    data.faulted = false;
    data.flags = StepFlags::EMPTY;
}

/// ψ and ν for logging when a law other than the shifting one runs (PD with
/// active compensation): computed from the current `τ̂_F + ĝ`.
pub fn update_shifting_weights(model: &RuntimeModel, data: &mut RuntimeData) {
    shifting_weights(model, data);
}

#[cfg(test)]
mod tests {
    use super::StepFlags;

    #[test]
    fn flags_are_independent_bits() {
        let mut f = StepFlags::EMPTY;
        assert!(!f.fault() && !f.any_saturated());
        f.insert(StepFlags::FAULT);
        f.insert(StepFlags::saturated_joint(1));
        assert!(f.fault() && f.saturated(1) && !f.saturated(0) && f.any_saturated());
        assert!(!f.contains(StepFlags::PHI_CLAMPED));
        f.insert(StepFlags::saturated_joint(31));
        assert!(f.saturated(31));
        assert_eq!(StepFlags::saturated_joint(32), StepFlags::EMPTY);
        assert_eq!(StepFlags::from_bits(f.bits()), f);
        f.clear();
        assert_eq!(f, StepFlags::EMPTY);
    }
}
