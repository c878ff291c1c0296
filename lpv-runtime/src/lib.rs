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
//!   TOML): the baselines' `from_design`, `RuntimeModel::from_lpv` and
//!   `reference_gains`. They stay here, beside the types they construct;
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
//! model N decoupled double integrators (one vertex, μ = \[1\]), and the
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

mod compensation;
mod data;
mod estimate;
mod flags;
mod law;
mod model;
mod plausibility;
mod step;

pub use compensation::{compensate_and_saturate, compensate_and_saturate_torque};
pub use controller::{Controller, ControllerFile, RobotSpec, SchedulingSpec, FORMAT_VERSION};
pub use data::RuntimeData;
pub use error::{Error, Result};
pub use estimate::{estimate, reset, set_estimate};
pub use flags::StepFlags;
pub use law::{set_reference_derivatives, shifting_law, update_shifting_weights};
pub use model::{ControlLaw, RuntimeModel};
pub use plausibility::Plausibility;
pub use step::{propagate, record_input, set_loop_state, step, step_at};
