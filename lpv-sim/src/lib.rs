//! `lpv-sim`: the scenarios ([`scenario`], TOML) and the closed-loop
//! simulator of the complete scheme (`lpv-runtime`) and the baselines. It
//! takes a gain set; it does not synthesise one (that is `lpv-synth`).
//!
//! The closed-loop simulator: the controllers of Sec. 6.2 ([`ControllerKind`])
//! against the nonlinear robot dynamics, on the scenarios of Appendix D.
//! Each control period: the sensors read the plant, the controller steps,
//! the [`Trace`] gets a row, the plant moves on by one period (RK4 with the
//! torque held; a scenario's `[plant]` section adds friction, effort limits,
//! a servo loop and a loop delay); the run's [`Metrics`] come from the trace.
//!
//! # Plant
//! The plant is the nonlinear Newton–Euler model of `robot-urdf`
//! (`q̈ = M⁻¹(τ + τ_F − n(q, q̇))`, gravity included) — not the LPV model the
//! controllers were designed on. Each control period `Ts` the controller's
//! torque is held (ZOH) and the plant is integrated by classical RK4 with a
//! fixed step `h = Ts / n_sub`, `n_sub = ceil(plant_rate · Ts)` (≥ 1 kHz by
//! default). The exogenous force vector `F(t)` is evaluated at the start of
//! each sub-step and its joint torques `τ_F = Jᵀ(q) F` at the start of each
//! sub-step (held over the 1 ms sub-step; the error is O(h·q̇), far below the
//! other model errors). The joint position limits of the design's state box
//! are hard stops: after every sub-step a joint beyond a limit is put back on
//! it and its velocity into the stop is zeroed ([`lpv_runtime::StepFlags::HARD_STOP`]).
//!
//! # A plant apart from the model (`[plant]`)
//! With a scenario's `[plant]` section ([`crate::scenario::PlantSpec`]) the
//! plant differs from the design's model; the controllers keep the design's.
//! - `urdf`, `base`, `tip`: the plant's own robot (same joint names as the
//!   design's, else an error naming `plant.urdf`), with the design's gravity;
//!   its URDF's position limits are the hard stops. Fixed joints are lumped
//!   into their parent body by robot-urdf (as Gazebo's URDF import does).
//! - `joint_dynamics`: the URDF's `<dynamics damping friction>` (with the
//!   per-joint overrides of `joints`). The viscous torque `−b q̇` enters every
//!   RK4 stage. The Coulomb friction is **not smoothed**: after each RK4
//!   sub-step it is applied as the impulse `p`, `|p_i| ≤ f_i h`, that removes
//!   the most kinetic energy (maximal dissipation, the velocity-level model of
//!   time-stepping simulators such as ODE, Gazebo's default engine; projected
//!   Gauss–Seidel on `½ pᵀM⁻¹p + pᵀq̇`). A joint whose speed the friction
//!   can cancel within the sub-step stops exactly (stiction), otherwise it
//!   loses `f_i h` of momentum. Why not `f tanh(q̇/v_s)`: with RK4 at
//!   h = 1 ms and the head's inertias (~6e-3 kg·m²) the smoothed law is
//!   stable only for `v_s ≳ 2.8⁻¹ f h / I ≈ 0.06 rad/s`, a band wider than
//!   the T.2 pan speeds (≤ 0.037 rad/s), where it would act as a 17 N·m·s/rad
//!   viscous term instead of dry friction.
//! - `delay`: `d = delay / Ts` periods (a multiple of Ts, else an error
//!   naming `plant.delay`): the torque computed from the measurement at `t_k`
//!   is applied from `t_{k+d}` to `t_{k+d+1}` (a FIFO; zero torque until the
//!   first command arrives).
//! - `effort_limits`: the plant clips the torque it receives (the sum of the
//!   command and the servo's PD) at its own limits, per sub-step.
//! - `[plant.servo]`: for the `pd` and `pd-ac` controllers, the servo PD of
//!   [`lpv_runtime::baselines::PdGains`] runs inside the plant, every
//!   `period / h` sub-steps, on the servo's own encoder (the true angle, or
//!   quantised to `2π/encoder_ticks` and differentiated over its period),
//!   with the reference the controller sent `d` periods before. The
//!   controller then commands only the active compensation (`pd-ac`) or
//!   nothing (`pd`), and its observers know only what it commanded: the
//!   servo's torque is, to them, part of the disturbance.
//!
//! The trace then has three more groups of columns: `tau_applied*` (the
//! mean torque the actuators applied over the period starting at `t_k`),
//! `tau_mis*` (the model-mismatch torque over the period ending at `t_k`,
//! `M_d q̈ + n_d − τ_applied − τ_F` with the design's `M_d`, `n_d` along the
//! true trajectory and the plant's mean sub-step acceleration: the camera's
//! mass, the friction, everything the design's model does not explain) and
//! `plant_sat*` (the plant clipped the torque during the period starting at
//! `t_k`). Without `[plant]`, none of this runs and the trace is the ideal
//! plant's, bit for bit.
//!
//! # Sensors
//! At every control instant each state gets its own Gaussian sensor noise
//! (σ_v on velocities, σ_p on positions; the design's `[observer]` values,
//! or the scenario's `[noise]`), drawn from a ChaCha8 generator seeded with
//! the run's seed (Box–Muller, so the stream does not depend on a
//! distribution crate's algorithm): same seed, bit-identical run. The
//! observers see only `y = C x_meas`; the servo PD sees its own joint's noisy
//! position and velocity. The ground truth is logged beside the estimates.
//!
//! # Trace
//! One row per control instant `t_k = k·Ts`, written before the plant moves
//! on: `t`, `q_ref*`, the true `q*`, `qd*`, the estimates `q_hat*`, `qd_hat*`,
//! the true `tau_f*` (`Jᵀ(q(t_k)) F(t_k)`) and the estimate `tau_f_hat*`, the
//! gravity effect `g_hat*` (= −G(q̂)), the applied torque `tau*`, the
//! state-feedback part `u_c*`, `psi*`, `nu*`, `mu*`, the per-joint saturation
//! flags `sat*`, and `fault`, `recovered`, `phi_clamped`, `psi_clamped`,
//! `hard_stop` (a stop was hit during the period *ending* at `t_k`) and the
//! raw [`lpv_runtime::StepFlags`] bits. Quantities a controller does not have (the PD's
//! estimates) are NaN (empty fields in the CSV). `pd-g` logs `−G(q)` as
//! `g_hat` and its PD part as `u_c`; `computed-torque` logs the positions
//! and velocities it used (measured, or filtered where the velocity is not
//! measured) as `q_hat`, `qd_hat`.
//!
//! # References
//! The PD baselines (`pd`, `pd-ac`, `pd-g`) differentiate the reference as
//! the servo does, `(q_r(k) − q_r(k−1))/Ts` (0 at k = 0); computed torque
//! takes `q̇_r`, `q̈_r` from the scenario
//! ([`Scenario::reference_derivatives_into`]: the spline's derivatives for a
//! CSV trajectory, central differences of the expressions otherwise).
//!
//! # Metrics
//! - `rmse_deg`: per joint, `sqrt(mean_k (q_i(t_k) − q_r,i(t_k))²)` over every
//!   control instant of the run, in degrees (Tables 8 and 10), with the true
//!   (noise-free) joint angle.
//! - `estimate_rmse`: RMSE of the estimates of every velocity not in `y`
//!   (`qd1` for the head, deg/s) and of every `τ_F,i` (`tau_f1`, `tau_f2`,
//!   N·m) against the simulator's noise-free ground truth at the same instant
//!   (`q̇(t_k)` and `Jᵀ(q(t_k)) F(t_k)`), as Table 9: the reference of the
//!   comparison carries no measurement noise, so the RMSE measures the
//!   estimator (including the noise it lets through), not the sensor.
//!   `null` for `pd` and `pd-g`, which estimate nothing; for
//!   `computed-torque` the velocities only (its filtered differences).
//! - `saturation_s`: per joint, the time during which the commanded torque was
//!   clipped by Eq. (29) (number of saturated control periods × Ts; Fig. 9).

#![allow(clippy::needless_range_loop)] // index loops over small dense arrays read like the maths

pub mod error;
pub mod scenario;

mod controller;
mod metrics;
mod options;
mod plant;
mod run;
mod sensors;
mod trace;

pub use error::{Error, Result};
pub use metrics::{EstimateRmse, Metrics};
pub use options::{ControllerKind, MeasurementFault, SimOptions};
pub use trace::{Columns, RunMeta, Trace};

use crate::scenario::{JointBox, Scenario};
use lpv_model::{Design, LpvModel};
use lpv_runtime::gains::GainSet;

/// The result of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimResult {
    /// The per-step log.
    pub trace: Trace,
    /// The metrics.
    pub metrics: Metrics,
}

/// Everything a run needs besides the scenario: the design, its LPV model and
/// a gain set (synthesised or loaded).
#[derive(Debug, Clone, Copy)]
pub struct Setup<'a> {
    /// The design (robot model, limits, noise, baselines).
    pub design: &'a Design,
    /// Its LPV model (scheduling function, C).
    pub lpv: &'a LpvModel,
    /// The gains.
    pub gains: &'a GainSet,
}

/// The joint box of the design, for compiling scenarios.
pub fn joint_box(design: &Design) -> JointBox {
    JointBox {
        lower: design.model.q_min.clone(),
        upper: design.model.q_max.clone(),
    }
}

/// Runs `scenario` in closed loop with `kind`. Deterministic for a given seed.
pub fn simulate(
    setup: Setup<'_>,
    scenario: &Scenario,
    kind: ControllerKind,
    opt: &SimOptions,
) -> Result<SimResult> {
    run::run(setup.design, Some(setup), scenario, kind, opt)
}

/// Runs `scenario` in closed loop with a controller that needs no gain set
/// nor LPV model (`pd`, `pd-g`, `computed-torque`:
/// [`ControllerKind::needs_gains`] is false), for any design, even one whose
/// LPV model cannot be built. The outputs `y` and Ts come from the design's
/// `[model]`. Same results as [`simulate`] for these kinds.
pub fn simulate_baseline(
    design: &Design,
    scenario: &Scenario,
    kind: ControllerKind,
    opt: &SimOptions,
) -> Result<SimResult> {
    if kind.needs_gains() {
        return Err(lpv_runtime::Error::Invalid {
            what: "controller".into(),
            message: format!(
                "`{}` needs a gain set and the LPV model: use `simulate`",
                kind.name()
            ),
        }
        .into());
    }
    run::run(design, None, scenario, kind, opt)
}
