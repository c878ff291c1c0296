//! `lpv-sim`: the scenarios ([`scenario`], TOML) and the closed-loop
//! simulator of the complete scheme (`lpv-runtime`) and the baselines. It
//! takes a gain set; it does not synthesise one (that is `lpv-synth`).
//!
//! The closed-loop simulator: the controllers of Sec. 6.2 against the
//! nonlinear robot dynamics, on the scenarios of Appendix D.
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
//! it and its velocity into the stop is zeroed ([`StepFlags::HARD_STOP`]).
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
//! raw [`StepFlags`] bits. Quantities a controller does not have (the PD's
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

pub mod scenario;

use crate::scenario::{EffortLimits, ForcePoint, JointBox, JointOverride, PlantSpec, Scenario};
use lpv_model::{Design, LpvModel};
use lpv_runtime::baselines::{
    computed_torque_reset, computed_torque_step, ekf_reset, ekf_step, output_matrix,
    pd_gravity_step, saturate, ComputedTorqueData, ComputedTorqueModel, EkfData, EkfModel,
    EkfTuning, PdGains, PdGravityData, PdGravityModel,
};
use lpv_runtime::error::{Error, Result};
use lpv_runtime::gains::GainSet;
use lpv_runtime::{self as runtime, ControlLaw, RuntimeData, RuntimeModel, StepFlags};
use nalgebra::Vector3;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot_urdf::{Data, Model};
use serde::Serialize;
use std::io::Write;

/// The controllers of Sec. 6.2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ControllerKind {
    /// RUIO + DO + shifting LQR + active compensation (the paper's scheme).
    Complete,
    /// The complete scheme with the RUIO (and DO) replaced by an EKF on `[x; τ_F]`.
    Ekf,
    /// The servo's joint-independent PD (Table 7), no compensation.
    Pd,
    /// The servo PD plus active compensation from the RUIO + DO.
    PdAc,
    /// The static fast controller (Sec. 6.2.3) with RUIO + DO compensation.
    Fast,
    /// The static slow controller (Sec. 6.2.3) with RUIO + DO compensation.
    Slow,
    /// The joint PD plus gravity compensation `G(q)` at the measured position
    /// ([`lpv_runtime::baselines`], `pd-g`). No observer, no gain set.
    PdG,
    /// Computed torque: PD on the URDF model's inverse dynamics, no observer
    /// ([`lpv_runtime::baselines`], `computed-torque`). No gain set.
    ComputedTorque,
}

impl ControllerKind {
    /// All kinds, in the CLI's order.
    pub const ALL: [ControllerKind; 8] = [
        ControllerKind::Complete,
        ControllerKind::Ekf,
        ControllerKind::Pd,
        ControllerKind::PdAc,
        ControllerKind::Fast,
        ControllerKind::Slow,
        ControllerKind::PdG,
        ControllerKind::ComputedTorque,
    ];

    /// The CLI name (`complete`, `ekf`, `pd`, `pd-ac`, `fast`, `slow`,
    /// `pd-g`, `computed-torque`).
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Complete => "complete",
            ControllerKind::Ekf => "ekf",
            ControllerKind::Pd => "pd",
            ControllerKind::PdAc => "pd-ac",
            ControllerKind::Fast => "fast",
            ControllerKind::Slow => "slow",
            ControllerKind::PdG => "pd-g",
            ControllerKind::ComputedTorque => "computed-torque",
        }
    }

    /// Whether the controller runs on a synthesised (or reference) gain set
    /// and the LPV model; `pd`, `pd-g` and `computed-torque` need neither
    /// ([`simulate_baseline`]).
    pub fn needs_gains(self) -> bool {
        !matches!(
            self,
            ControllerKind::Pd | ControllerKind::PdG | ControllerKind::ComputedTorque
        )
    }
}

impl std::str::FromStr for ControllerKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        ControllerKind::ALL
            .iter()
            .copied()
            .find(|k| k.name() == s)
            .ok_or_else(|| Error::Invalid {
                what: "controller".into(),
                message: format!(
                    "`{s}` is not one of {}",
                    ControllerKind::ALL.map(ControllerKind::name).join(", ")
                ),
            })
    }
}

/// A window during which one measured output is replaced by a bad value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasurementFault {
    /// Start time, s (inclusive).
    pub start: f64,
    /// End time, s (exclusive).
    pub end: f64,
    /// Index of the output in `y`.
    pub output: usize,
    /// The value reported (NaN, ±∞).
    pub value: f64,
}

/// Options of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// Seed of the sensor-noise generator.
    pub seed: u64,
    /// Plant integration rate, Hz (the RK4 step is `1/plant_rate`, rounded so
    /// that it divides Ts). At least 1000 by default.
    pub plant_rate_hz: f64,
    /// Initial estimate `x̂(0)` handed to the observer; `None` = the true
    /// initial state.
    pub initial_estimate: Option<Vec<f64>>,
    /// Measurement faults to inject.
    pub faults: Vec<MeasurementFault>,
    /// Overrides the scenario's duration, s.
    pub duration: Option<f64>,
    /// Scales the sensor noise (1 = as specified, 0 = noise-free).
    pub noise_scale: f64,
    /// Extra plant input delay, whole control periods, added to the
    /// scenario's `[plant] delay`: the torque computed from the measurement
    /// at `t_k` is applied over `[t_{k+p}, t_{k+p+1})` (a FIFO; zero torque
    /// before the first command arrives). Independent of the design's
    /// `model.delay`, so a mismatch is a robustness test.
    pub plant_delay: usize,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            seed: 0,
            plant_rate_hz: 1000.0,
            initial_estimate: None,
            faults: Vec::new(),
            duration: None,
            noise_scale: 1.0,
            plant_delay: 0,
        }
    }
}

/// Standard-normal samples from a seeded ChaCha8 stream (Box–Muller).
#[derive(Debug, Clone)]
struct Noise {
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl Noise {
    fn new(seed: u64) -> Noise {
        Noise {
            rng: ChaCha8Rng::seed_from_u64(seed),
            spare: None,
        }
    }
    fn uniform(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// The simulated robot.
#[derive(Debug, Clone)]
struct Plant {
    model: Model,
    data: Data,
    n: usize,
    q: Vec<f64>,
    qd: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    body: usize,
    point: Vector3<f64>,
    down: [f64; 3],
    has_force: bool,
    tau_ext: Vec<f64>,
    tau_tot: Vec<f64>,
    kq: [Vec<f64>; 4],
    kv: [Vec<f64>; 4],
    qs: Vec<f64>,
    qds: Vec<f64>,
    /// The `[plant]` section's effects; `None`: the ideal plant.
    extra: Option<PlantExtra>,
}

/// What a `[plant]` section adds to the ideal plant (see the module docs).
#[derive(Debug, Clone)]
struct PlantExtra {
    /// Viscous damping per joint, N·m·s/rad (all 0 without `joint_dynamics`).
    damping: Vec<f64>,
    /// Coulomb friction per joint, N·m (all 0 without `joint_dynamics`).
    friction: Vec<f64>,
    /// The plant's effort limits, N·m (`None`: unlimited).
    effort: Option<Vec<f64>>,
    /// The servo loop (only for the `pd` and `pd-ac` controllers).
    servo: Option<Servo>,
    /// The design's robot model, for the model-mismatch torque.
    design: Model,
    design_data: Data,
    /// Scratch: the actuator torque of the current sub-step, the state at
    /// its start, the RK4 stage torque.
    act: Vec<f64>,
    q0: Vec<f64>,
    qd0: Vec<f64>,
    tau_stage: Vec<f64>,
    /// Per period: mean actuator torque, mean mismatch torque, clipped flags.
    applied_mean: Vec<f64>,
    mismatch_mean: Vec<f64>,
    clipped: Vec<bool>,
    /// Scratch of the Coulomb impulse: the mass matrix (then its Cholesky
    /// factor), its inverse `W = M⁻¹`, the impulse `p` and `q̇⁻`.
    mass: nalgebra::DMatrix<f64>,
    w: nalgebra::DMatrix<f64>,
    p: Vec<f64>,
    qd_minus: Vec<f64>,
}

/// The servo's own PD loop (`[plant.servo]`).
#[derive(Debug, Clone)]
struct Servo {
    pd: PdGains,
    /// Run the PD every `every` plant sub-steps.
    every: usize,
    /// Encoder quantum, rad (`None`: the true angle).
    quantum: Option<f64>,
    /// Sub-steps since the start of the run.
    tick: usize,
    /// The reference it received (after the loop delay), rad and rad/s.
    q_r: Vec<f64>,
    qd_r: Vec<f64>,
    /// Its encoder reading at its previous update, rad.
    q_prev: Vec<f64>,
    /// Its torque, held between updates, N·m.
    tau: Vec<f64>,
    /// Scratch for the measured velocity.
    qd_meas: Vec<f64>,
}

/// A fixed-length FIFO of `d` vectors of length `n` (the loop delay): what
/// goes in at step `k` comes out at step `k + d`; it starts filled with `init`.
#[derive(Debug, Clone)]
struct Fifo {
    d: usize,
    n: usize,
    buf: Vec<f64>,
    head: usize,
}

impl Fifo {
    fn new(d: usize, init: &[f64]) -> Fifo {
        let n = init.len();
        let mut buf = Vec::with_capacity(d * n);
        for _ in 0..d {
            buf.extend_from_slice(init);
        }
        Fifo { d, n, buf, head: 0 }
    }
    /// Pushes `x` and writes the vector pushed `d` steps ago into `out`
    /// (`x` itself when `d = 0`).
    fn push(&mut self, x: &[f64], out: &mut [f64]) {
        if self.d == 0 {
            out.copy_from_slice(x);
            return;
        }
        let slot = &mut self.buf[self.head * self.n..(self.head + 1) * self.n];
        out.copy_from_slice(slot);
        slot.copy_from_slice(x);
        self.head = (self.head + 1) % self.d;
    }
}

impl Plant {
    fn new(model: &Model, scenario: &Scenario, lower: &[f64], upper: &[f64]) -> Result<Plant> {
        let n = model.nv();
        let g = model.gravity();
        let gn = g.norm();
        let down = if gn > 0.0 {
            [g[0] / gn, g[1] / gn, g[2] / gn]
        } else {
            [0.0, 0.0, -1.0]
        };
        let (body, point, has_force) = match &scenario.force {
            None => (n, Vector3::zeros(), false),
            Some(f) => {
                let (body, iso) = match &f.link {
                    None => (n, nalgebra::IsometryMatrix3::identity()),
                    Some(link) => model.link_placement(link).ok_or_else(|| Error::Scenario {
                        file: scenario.source.clone(),
                        key: "force.link".into(),
                        message: format!(
                            "no link `{link}` in the robot model (links: {})",
                            model.link_names().join(", ")
                        ),
                    })?,
                };
                let point = match f.point {
                    ForcePoint::Com => model.body_com(body)?,
                    ForcePoint::Point(p) => iso * nalgebra::Point3::new(p[0], p[1], p[2]).coords,
                };
                (body, point, true)
            }
        };
        let z = || vec![0.0; n];
        Ok(Plant {
            model: model.clone(),
            data: Data::new(model),
            n,
            q: scenario.initial_q.clone(),
            qd: scenario.initial_qd.clone(),
            lower: lower.to_vec(),
            upper: upper.to_vec(),
            body,
            point,
            down,
            has_force,
            tau_ext: z(),
            tau_tot: z(),
            kq: [z(), z(), z(), z()],
            kv: [z(), z(), z(), z()],
            qs: z(),
            qds: z(),
            extra: None,
        })
    }

    /// `τ_F = Jᵀ(q) F(t)` at the current configuration into `self.tau_ext`.
    fn force_torques(&mut self, scenario: &Scenario, t: f64) -> Result<()> {
        if !self.has_force {
            self.tau_ext.fill(0.0);
            return Ok(());
        }
        let f = scenario.force_vector(t, self.down);
        if f == [0.0; 3] {
            self.tau_ext.fill(0.0);
            return Ok(());
        }
        let fv = Vector3::new(f[0], f[1], f[2]);
        let te = robot_urdf::external_force_torques(
            &self.model,
            &mut self.data,
            &self.q,
            self.body,
            &self.point,
            &fv,
        )?;
        self.tau_ext.copy_from_slice(te.as_slice());
        Ok(())
    }

    fn accel(&mut self, stage: usize) -> Result<()> {
        let tau: &[f64] = match &mut self.extra {
            Some(x) if x.damping.iter().any(|b| *b != 0.0) => {
                for i in 0..self.n {
                    x.tau_stage[i] = self.tau_tot[i] - x.damping[i] * self.qds[i];
                }
                &x.tau_stage
            }
            _ => &self.tau_tot,
        };
        let qdd = robot_urdf::forward_dynamics(
            &self.model,
            &mut self.data,
            &self.qs,
            &self.qds,
            tau,
            None,
        )?;
        self.kv[stage].copy_from_slice(qdd.as_slice());
        self.kq[stage].copy_from_slice(&self.qds);
        Ok(())
    }

    /// After an RK4 sub-step of length `h`: the Coulomb friction as a bounded
    /// impulse (see the module docs), then the model-mismatch torque of the
    /// sub-step, averaged into the period's mean (`n_sub` sub-steps).
    fn coulomb_and_mismatch(&mut self, h: f64, n_sub: usize) -> Result<()> {
        let n = self.n;
        let Some(x) = &mut self.extra else {
            return Ok(());
        };
        if x.friction.iter().any(|f| *f > 0.0) {
            // W = M⁻¹ by nalgebra's Cholesky in the preallocated scratch
            // (what `cholesky().inverse()` computes, without allocating).
            let mut m = std::mem::replace(&mut x.mass, nalgebra::DMatrix::zeros(0, 0));
            m.copy_from(robot_urdf::crba(&self.model, &mut self.data, &self.q)?);
            let Some(chol) = nalgebra::Cholesky::new(m) else {
                x.mass = nalgebra::DMatrix::zeros(n, n);
                return Err(Error::Numerical {
                    what: "plant friction".into(),
                    message: "the plant's mass matrix is not positive definite".into(),
                });
            };
            x.w.fill_with_identity();
            chol.solve_mut(&mut x.w);
            x.mass = chol.unpack_dirty();
            let w = &x.w;
            // Maximal dissipation over the box |p_i| <= f_i h (projected
            // Gauss–Seidel on ½ pᵀ W p + pᵀ q̇⁻, W = M⁻¹; exact for one joint).
            let p = &mut x.p;
            p.fill(0.0);
            let qd_minus = &mut x.qd_minus;
            qd_minus.copy_from_slice(&self.qd);
            for _sweep in 0..50 {
                let mut change = 0.0f64;
                for i in 0..n {
                    if x.friction[i] <= 0.0 {
                        continue;
                    }
                    let mut v = qd_minus[i];
                    for k in 0..n {
                        v += w[(i, k)] * p[k];
                    }
                    let c = x.friction[i] * h;
                    let pi = (p[i] - v / w[(i, i)]).clamp(-c, c);
                    change = change.max((pi - p[i]).abs() / c);
                    p[i] = pi;
                }
                if change < 1e-12 {
                    break;
                }
            }
            for i in 0..n {
                let mut v = qd_minus[i];
                for k in 0..n {
                    v += w[(i, k)] * p[k];
                }
                self.qd[i] = v;
                // The friction torque p/h acted over the whole sub-step:
                // its share of the displacement, ½ h Δq̇ (so a stuck joint
                // does not creep under a torque below its friction).
                self.q[i] += 0.5 * h * (v - qd_minus[i]);
            }
        }
        // τ_mis = [M_d q̈ + n_d](q₀, q̇₀, q̈) − τ_act − τ_F over the sub-step,
        // with the plant's mean acceleration q̈ = Δq̇ / h.
        for i in 0..n {
            x.tau_stage[i] = (self.qd[i] - x.qd0[i]) / h;
        }
        let tau_d = robot_urdf::rnea(&x.design, &mut x.design_data, &x.q0, &x.qd0, &x.tau_stage)?;
        for i in 0..n {
            x.mismatch_mean[i] += (tau_d[i] - x.act[i] - self.tau_ext[i]) / n_sub as f64;
        }
        Ok(())
    }

    /// Integrates one control period with torque `tau` held. Returns whether a
    /// hard stop was hit.
    fn advance(
        &mut self,
        scenario: &Scenario,
        tau: &[f64],
        t0: f64,
        ts: f64,
        n_sub: usize,
    ) -> Result<bool> {
        let n = self.n;
        let h = ts / n_sub as f64;
        let mut hit = false;
        if let Some(x) = &mut self.extra {
            x.applied_mean.fill(0.0);
            x.mismatch_mean.fill(0.0);
            x.clipped.fill(false);
        }
        for j in 0..n_sub {
            let t = t0 + j as f64 * h;
            self.force_torques(scenario, t)?;
            match &mut self.extra {
                None => {
                    for i in 0..n {
                        self.tau_tot[i] = tau[i] + self.tau_ext[i];
                    }
                }
                Some(x) => {
                    x.actuate(tau, &self.q, &self.qd, h);
                    for i in 0..n {
                        self.tau_tot[i] = x.act[i] + self.tau_ext[i];
                        x.applied_mean[i] += x.act[i] / n_sub as f64;
                    }
                    x.q0.copy_from_slice(&self.q);
                    x.qd0.copy_from_slice(&self.qd);
                }
            }
            // RK4
            self.qs.copy_from_slice(&self.q);
            self.qds.copy_from_slice(&self.qd);
            self.accel(0)?;
            for (stage, c) in [(1usize, 0.5), (2, 0.5), (3, 1.0)] {
                for i in 0..n {
                    self.qs[i] = self.q[i] + c * h * self.kq[stage - 1][i];
                    self.qds[i] = self.qd[i] + c * h * self.kv[stage - 1][i];
                }
                self.accel(stage)?;
            }
            for i in 0..n {
                self.q[i] += h / 6.0
                    * (self.kq[0][i] + 2.0 * self.kq[1][i] + 2.0 * self.kq[2][i] + self.kq[3][i]);
                self.qd[i] += h / 6.0
                    * (self.kv[0][i] + 2.0 * self.kv[1][i] + 2.0 * self.kv[2][i] + self.kv[3][i]);
            }
            if self.extra.is_some() {
                self.coulomb_and_mismatch(h, n_sub)?;
            }
            for i in 0..n {
                if self.q[i] < self.lower[i] {
                    self.q[i] = self.lower[i];
                    self.qd[i] = self.qd[i].max(0.0);
                    hit = true;
                } else if self.q[i] > self.upper[i] {
                    self.q[i] = self.upper[i];
                    self.qd[i] = self.qd[i].min(0.0);
                    hit = true;
                }
            }
            if !self.q.iter().chain(&self.qd).all(|v| v.is_finite()) {
                return Err(Error::Numerical {
                    what: "plant integration".into(),
                    message: format!("the state became non-finite at t = {t:.4} s"),
                });
            }
        }
        Ok(hit)
    }
}

impl PlantExtra {
    /// The actuator torque of one sub-step into `self.act`: the commanded
    /// torque `tau` plus the servo's PD (updated at its own rate on its own
    /// encoder), clipped at the plant's effort limits.
    fn actuate(&mut self, tau: &[f64], q: &[f64], qd: &[f64], h: f64) {
        let n = tau.len();
        self.act.copy_from_slice(tau);
        if let Some(s) = &mut self.servo {
            if s.tick % s.every == 0 {
                let period = s.every as f64 * h;
                // The encoder reading (quantised if asked), into q_prev after use.
                for i in 0..n {
                    let qe = match s.quantum {
                        Some(dq) => (q[i] / dq).round() * dq,
                        None => q[i],
                    };
                    s.qd_meas[i] = match s.quantum {
                        // The servo differentiates its own encoder.
                        Some(_) if s.tick > 0 => (qe - s.q_prev[i]) / period,
                        Some(_) => 0.0,
                        None => qd[i],
                    };
                    s.q_prev[i] = qe;
                }
                s.pd.law(&s.q_r, &s.qd_r, &s.q_prev, &s.qd_meas, &mut s.tau);
                for i in 0..n {
                    let lim = s.pd.u_max[i];
                    s.tau[i] = s.tau[i].clamp(-lim, lim);
                }
            }
            s.tick += 1;
            for i in 0..n {
                self.act[i] += s.tau[i];
            }
        }
        if let Some(lim) = &self.effort {
            for i in 0..n {
                if self.act[i] > lim[i] {
                    self.act[i] = lim[i];
                    self.clipped[i] = true;
                } else if self.act[i] < -lim[i] {
                    self.act[i] = -lim[i];
                    self.clipped[i] = true;
                }
            }
        }
    }
}

/// The controller under test, with its own state (one per run, so the
/// size difference of the variants does not matter).
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)]
enum Ctl {
    Lpv {
        m: RuntimeModel,
        d: RuntimeData,
    },
    PdAc {
        m: RuntimeModel,
        d: RuntimeData,
        pd: PdGains,
    },
    Pd {
        pd: PdGains,
        tau: Vec<f64>,
        flags: StepFlags,
    },
    Ekf {
        m: RuntimeModel,
        d: RuntimeData,
        em: EkfModel,
        ed: EkfData,
    },
    PdG {
        m: PdGravityModel,
        d: PdGravityData,
    },
    Ct {
        m: ComputedTorqueModel,
        d: ComputedTorqueData,
    },
}

/// Column layout of a [`Trace`].
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    /// Column names.
    pub names: Vec<String>,
}

impl Columns {
    fn new(n: usize, n_nu: usize, n_mu: usize, ny: usize, plant: bool) -> Columns {
        let mut names = vec!["t".to_string()];
        let mut per = |prefix: &str, count: usize| {
            for i in 1..=count {
                names.push(format!("{prefix}{i}"));
            }
        };
        per("q_ref", n);
        per("q", n);
        per("qd", n);
        per("q_hat", n);
        per("qd_hat", n);
        per("tau_f", n);
        per("tau_f_hat", n);
        per("g_hat", n);
        per("tau", n);
        per("u_c", n);
        per("psi", n);
        per("nu", n_nu);
        per("mu", n_mu);
        per("sat", n);
        names.extend(
            [
                "fault",
                "recovered",
                "phi_clamped",
                "psi_clamped",
                "hard_stop",
                "flags",
            ]
            .map(String::from),
        );
        // The measured outputs y(k) = C x(k) + noise (faults applied) the
        // controller received: replaying them and `q_ref` through
        // `runtime::Controller` reproduces `tau`.
        for r in 1..=ny {
            names.push(format!("y{r}"));
        }
        if plant {
            for prefix in ["tau_applied", "tau_mis", "plant_sat"] {
                for i in 1..=n {
                    names.push(format!("{prefix}{i}"));
                }
            }
        }
        Columns { names }
    }
    /// Index of a named column.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|c| c == name)
    }
}

/// The per-control-step log of a run (row-major, one row per control instant).
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// Column layout.
    pub columns: Columns,
    /// Row-major values; missing values (estimates of the PD) are NaN.
    pub values: Vec<f64>,
    /// Number of rows.
    pub rows: usize,
}

impl Trace {
    /// Number of columns.
    pub fn n_cols(&self) -> usize {
        self.columns.names.len()
    }
    /// The values of column `name`, or `None` if there is no such column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.columns.index(name)?;
        let nc = self.n_cols();
        Some((0..self.rows).map(|r| self.values[r * nc + j]).collect())
    }
    /// Value of column `name` at row `r`.
    pub fn at(&self, r: usize, name: &str) -> Option<f64> {
        let j = self.columns.index(name)?;
        self.values.get(r * self.n_cols() + j).copied()
    }
    /// Writes the trace as CSV: `# key: value` comment lines with the run's
    /// provenance, a header row, then one row per control instant. Missing
    /// values are empty fields; numbers use Rust's shortest round-trip form.
    pub fn write_csv(&self, w: &mut dyn Write, meta: &RunMeta) -> std::io::Result<()> {
        writeln!(w, "# lpvkit_version: {}", meta.lpvkit_version)?;
        writeln!(w, "# design_hash: {}", meta.design_hash)?;
        writeln!(w, "# seed: {}", meta.seed)?;
        writeln!(w, "# scenario: {}", meta.scenario)?;
        writeln!(w, "# controller: {}", meta.controller)?;
        writeln!(w, "# gains: {}", meta.gains)?;
        writeln!(w, "{}", self.columns.names.join(","))?;
        let nc = self.n_cols();
        let mut line = String::with_capacity(nc * 24);
        for r in 0..self.rows {
            line.clear();
            for j in 0..nc {
                if j > 0 {
                    line.push(',');
                }
                let v = self.values[r * nc + j];
                if v.is_finite() {
                    use std::fmt::Write as _;
                    // `+ 0.0` turns −0 into 0 (same value, no sign noise in the file).
                    let _ = write!(line, "{}", v + 0.0);
                }
            }
            writeln!(w, "{line}")?;
        }
        Ok(())
    }
}

/// Provenance written into every output of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunMeta {
    /// lpvkit version.
    pub lpvkit_version: String,
    /// SHA-256 of the design file, hex.
    pub design_hash: String,
    /// Noise seed.
    pub seed: u64,
    /// Scenario file or name.
    pub scenario: String,
    /// Controller name.
    pub controller: String,
    /// Where the gains came from (`synthesised`, a file, `reference`...).
    pub gains: String,
}

/// RMSE of the estimates (Table 9), `None` where the controller has no estimator.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EstimateRmse {
    /// Per unmeasured velocity: key `qd<i>` (1-based joint), deg/s.
    pub velocities: Vec<(String, f64)>,
    /// Per joint: key `tau_f<i>`, N·m.
    pub tau_f: Vec<(String, f64)>,
    /// Per joint, with a `[plant]` section only (else empty): key `tau_f<i>`,
    /// N·m, the RMSE against `τ_F + τ_mis`, the exogenous torque plus the
    /// model-mismatch torque (the `tau_mis*` trace columns): what the
    /// estimators, which use the design's model, see as disturbance.
    pub tau_f_with_mismatch: Vec<(String, f64)>,
}

/// Run metrics (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// Tracking RMSE per joint, degrees.
    pub rmse_deg: Vec<f64>,
    /// Estimate RMSE (deg/s for velocities, N·m for τ_F); `None` for the PD.
    pub estimate_rmse: Option<EstimateRmse>,
    /// Time in saturation per joint, s.
    pub saturation_s: Vec<f64>,
    /// Per joint, the time during which the plant clipped the torque it
    /// received at its own effort limits, s (periods with a clipped sub-step
    /// × Ts; all 0 without a `[plant]` section).
    pub plant_saturation_s: Vec<f64>,
    /// Time during which some joint hit a hard stop, s.
    pub hard_stop_s: f64,
    /// Control steps with a measurement fault.
    pub fault_steps: usize,
    /// Control steps where Φ was clamped.
    pub phi_clamped_steps: usize,
    /// Control steps where Ψ was clamped.
    pub psi_clamped_steps: usize,
    /// Largest |τ_i| commanded over the run, N·m.
    pub max_abs_tau: f64,
    /// Duration simulated, s.
    pub duration_s: f64,
}

impl Metrics {
    /// The metrics as JSON with the run's provenance (keys `rmse_deg`,
    /// `estimate_rmse` {`qd1`, `tau_f1`, `tau_f2`, …}, `saturation_s`, and
    /// `lpvkit_version`, `design_hash`, `seed`, …).
    pub fn to_json(&self, meta: &RunMeta) -> serde_json::Value {
        let est = match &self.estimate_rmse {
            None => serde_json::Value::Null,
            Some(e) => {
                let mut m = serde_json::Map::new();
                for (k, v) in e.velocities.iter().chain(&e.tau_f) {
                    m.insert(k.clone(), json_num(*v));
                }
                serde_json::Value::Object(m)
            }
        };
        let mut v = serde_json::json!({
            "lpvkit_version": meta.lpvkit_version,
            "design_hash": meta.design_hash,
            "seed": meta.seed,
            "scenario": meta.scenario,
            "controller": meta.controller,
            "gains": meta.gains,
            "duration_s": self.duration_s,
            "rmse_deg": self.rmse_deg.iter().map(|v| json_num(*v)).collect::<Vec<_>>(),
            "estimate_rmse": est,
            "saturation_s": self.saturation_s,
            "hard_stop_s": self.hard_stop_s,
            "fault_steps": self.fault_steps,
            "phi_clamped_steps": self.phi_clamped_steps,
            "psi_clamped_steps": self.psi_clamped_steps,
            "max_abs_tau": self.max_abs_tau,
            "units": {
                "rmse_deg": "deg",
                "estimate_rmse.qd*": "deg/s",
                "estimate_rmse.tau_f*": "N*m",
                "saturation_s": "s",
            },
        });
        // Only with a `[plant]` section (the ideal plant's file is unchanged).
        if let Some(e) = self
            .estimate_rmse
            .as_ref()
            .filter(|e| !e.tau_f_with_mismatch.is_empty())
        {
            let m: serde_json::Map<_, _> = e
                .tau_f_with_mismatch
                .iter()
                .map(|(k, x)| (k.clone(), json_num(*x)))
                .collect();
            v["estimate_rmse_with_mismatch"] = serde_json::Value::Object(m);
        }
        if self.plant_saturation_s.iter().any(|x| *x > 0.0) {
            v["plant_saturation_s"] = serde_json::json!(self.plant_saturation_s);
        }
        v
    }
}

fn json_num(v: f64) -> serde_json::Value {
    serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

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
    run(setup.design, Some(setup), scenario, kind, opt)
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
        return Err(Error::Invalid {
            what: "controller".into(),
            message: format!(
                "`{}` needs a gain set and the LPV model: use `simulate`",
                kind.name()
            ),
        });
    }
    run(design, None, scenario, kind, opt)
}

fn run(
    design: &Design,
    setup: Option<Setup<'_>>,
    scenario: &Scenario,
    kind: ControllerKind,
    opt: &SimOptions,
) -> Result<SimResult> {
    let robot = &design.robot.model;
    let n = robot.nv();
    if scenario.n_joints() != n {
        return Err(Error::Dimension {
            what: format!("joints of scenario `{}`", scenario.source),
            expected: n,
            got: scenario.n_joints(),
        });
    }
    let nx = 2 * n;
    let ts = setup.map_or(design.model.ts, |s| s.lpv.ts);
    if !(opt.plant_rate_hz.is_finite() && opt.plant_rate_hz > 0.0) {
        return Err(Error::Invalid {
            what: "plant rate".into(),
            message: format!("{} Hz", opt.plant_rate_hz),
        });
    }
    let n_sub = ((opt.plant_rate_hz * ts) - 1e-9).ceil().max(1.0) as usize;
    let duration = opt.duration.unwrap_or(scenario.duration);
    let steps = (duration / ts + 1e-9).floor() as usize;
    let sigma_p = scenario.sigma_position.unwrap_or(design.observer.sigma_p) * opt.noise_scale;
    let sigma_v = scenario.sigma_velocity.unwrap_or(design.observer.sigma_v) * opt.noise_scale;

    // Controller.
    let mut ctl = build_controller(design, setup, kind)?;
    let (n_nu, n_mu, c, ny) = match &ctl {
        Ctl::Lpv { m, .. } | Ctl::PdAc { m, .. } | Ctl::Ekf { m, .. } => {
            (m.n_nu(), m.n_vert, m.c().to_vec(), m.ny)
        }
        Ctl::Pd { .. } | Ctl::PdG { .. } | Ctl::Ct { .. } => {
            (0, 0, output_matrix(design), design.model.measured.len())
        }
    };
    let x_true0: Vec<f64> = scenario
        .initial_qd
        .iter()
        .chain(&scenario.initial_q)
        .copied()
        .collect();
    let x_hat0 = match &opt.initial_estimate {
        Some(x) if x.len() == nx => x.clone(),
        Some(x) => {
            return Err(Error::Dimension {
                what: "initial estimate".into(),
                expected: nx,
                got: x.len(),
            })
        }
        None => x_true0.clone(),
    };
    match &mut ctl {
        Ctl::Lpv { m, d } | Ctl::PdAc { m, d, .. } => runtime::reset(m, d, &x_hat0),
        Ctl::Ekf { m, d, em, ed } => {
            runtime::reset(m, d, &x_hat0);
            ekf_reset(em, ed, &x_hat0);
        }
        Ctl::Ct { m, d } => computed_torque_reset(m, d, &x_hat0),
        Ctl::Pd { .. } | Ctl::PdG { .. } => {}
    }

    let servo_kind = matches!(kind, ControllerKind::Pd | ControllerKind::PdAc);
    let (mut plant, delay) = match &scenario.plant {
        None => (
            Plant::new(robot, scenario, &design.model.q_min, &design.model.q_max)?,
            0,
        ),
        Some(spec) => build_plant(design, scenario, spec, ts, n_sub, servo_kind)?,
    };
    // The scenario's `[plant] delay` plus the run's extra periods.
    let delay = delay + opt.plant_delay;
    let servo_on = plant.extra.as_ref().is_some_and(|x| x.servo.is_some());
    let mut fifo_tau = Fifo::new(delay, &vec![0.0; n]);
    let mut fifo_ref = Fifo::new(delay, &plant.q.clone());
    let mut fifo_vref = Fifo::new(delay, &vec![0.0; n]);
    let mut tau_plant = vec![0.0; n];
    let mut noise = Noise::new(opt.seed);
    let cols = Columns::new(n, n_nu, n_mu, ny, plant.extra.is_some());
    let extra_col = cols.index("tau_applied1");
    let nc = cols.names.len();
    let mut values = Vec::with_capacity(steps * nc);
    let mut row = vec![f64::NAN; nc];
    let (mut x_meas, mut y) = (vec![0.0; nx], vec![0.0; ny]);
    let (mut q_r, mut q_r_prev, mut qd_r) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    // The scenario's reference derivatives (computed torque only).
    let (mut ct_q, mut ct_qd, mut ct_qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    scenario.reference_into(0.0, &mut q_r_prev);
    let mut hard_prev = false;
    let mut pd_out = vec![0.0; n];
    let mut tau_cmd = vec![0.0; n];
    let (mut ff_prev, mut ff_next, mut ff_qd, mut ff_qdd) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for k in 0..steps {
        let t = k as f64 * ts;
        // Sensors.
        for i in 0..n {
            x_meas[i] = plant.qd[i] + sigma_v * noise.normal();
        }
        for i in 0..n {
            x_meas[n + i] = plant.q[i] + sigma_p * noise.normal();
        }
        for r in 0..ny {
            let mut s = 0.0;
            for j in 0..nx {
                s += c[r * nx + j] * x_meas[j];
            }
            y[r] = s;
        }
        for f in &opt.faults {
            if t >= f.start && t < f.end && f.output < ny {
                y[f.output] = f.value;
            }
        }
        scenario.reference_into(t, &mut q_r);
        for i in 0..n {
            qd_r[i] = if k == 0 {
                0.0
            } else {
                (q_r[i] - q_r_prev[i]) / ts
            };
        }
        // Control.
        let flags = match &mut ctl {
            Ctl::Lpv { m, d } => {
                if m.has_trajectory_feedforward() {
                    // The trajectory feedforward's q̇_r, q̈_r: central
                    // differences of the (known in advance) reference.
                    scenario.reference_into(t - ts, &mut ff_prev);
                    scenario.reference_into(t + ts, &mut ff_next);
                    for i in 0..n {
                        ff_qd[i] = (ff_next[i] - ff_prev[i]) / (2.0 * ts);
                        ff_qdd[i] = (ff_next[i] - 2.0 * q_r[i] + ff_prev[i]) / (ts * ts);
                    }
                    runtime::set_reference_derivatives(m, d, &ff_qd, &ff_qdd);
                }
                runtime::step(m, d, &y, &q_r);
                tau_cmd.copy_from_slice(&d.tau);
                d.flags
            }
            Ctl::PdAc { m, d, pd } => {
                runtime::estimate(m, d, &y);
                if servo_on {
                    // The PD runs in the servo: the controller adds the
                    // compensation only, and knows only that.
                    pd_out.fill(0.0);
                } else {
                    pd.law(&q_r, &qd_r, &x_meas[n..], &x_meas[..n], &mut pd_out);
                }
                d.u_c.copy_from_slice(&pd_out);
                runtime::update_shifting_weights(m, d);
                runtime::compensate_and_saturate_torque(m, d);
                runtime::propagate(m, d, &y);
                tau_cmd.copy_from_slice(&d.tau);
                d.flags
            }
            Ctl::Pd { pd, tau, flags } => {
                flags.clear();
                if servo_on {
                    tau.fill(0.0);
                } else {
                    pd.law(&q_r, &qd_r, &x_meas[n..], &x_meas[..n], tau);
                }
                saturate(tau, &pd.u_max, flags);
                tau_cmd.copy_from_slice(tau);
                *flags
            }
            Ctl::PdG { m, d } => {
                pd_gravity_step(m, d, &q_r, &qd_r, &x_meas[n..], &x_meas[..n]);
                tau_cmd.copy_from_slice(&d.tau);
                d.flags
            }
            Ctl::Ct { m, d } => {
                scenario.reference_derivatives_into(t, &mut ct_q, &mut ct_qd, &mut ct_qdd);
                computed_torque_step(m, d, &y, &ct_q, &ct_qd, &ct_qdd);
                tau_cmd.copy_from_slice(&d.tau);
                d.flags
            }
            Ctl::Ekf { m, d, em, ed } => {
                let good = ekf_step(em, ed, &y, &d.u_prev);
                let bad_y = !y.iter().all(|v| v.is_finite());
                let (xs, tf) = ed.xi.split_at(nx);
                runtime::set_estimate(m, d, xs, tf, bad_y || !good);
                runtime::shifting_law(m, d, &q_r);
                runtime::record_input(m, d);
                tau_cmd.copy_from_slice(&d.tau);
                d.flags
            }
        };
        // Ground truth τ_F at t_k.
        plant.force_torques(scenario, t)?;
        // Log.
        row.fill(f64::NAN);
        row[0] = t;
        let mut j = 1;
        let put = |row: &mut [f64], vals: &[f64], j: &mut usize| {
            row[*j..*j + vals.len()].copy_from_slice(vals);
            *j += vals.len();
        };
        put(&mut row, &q_r, &mut j);
        put(&mut row, &plant.q, &mut j);
        put(&mut row, &plant.qd, &mut j);
        match &ctl {
            Ctl::Lpv { d, .. } | Ctl::PdAc { d, .. } | Ctl::Ekf { d, .. } => {
                put(&mut row, &d.x_hat[n..], &mut j);
                put(&mut row, &d.x_hat[..n], &mut j);
                put(&mut row, &plant.tau_ext, &mut j);
                put(&mut row, &d.tau_f_hat, &mut j);
                put(&mut row, &d.g_hat, &mut j);
                put(&mut row, &tau_cmd, &mut j);
                put(&mut row, &d.u_c, &mut j);
                put(&mut row, &d.psi, &mut j);
                put(&mut row, &d.nu_w, &mut j);
                put(&mut row, &d.mu, &mut j);
            }
            Ctl::Pd { .. } => {
                j += 2 * n;
                put(&mut row, &plant.tau_ext, &mut j);
                j += 2 * n;
                put(&mut row, &tau_cmd, &mut j);
                put(&mut row, &tau_cmd, &mut j);
                j += n + n_nu + n_mu;
            }
            Ctl::PdG { d, .. } => {
                // ĝ is the gravity effect −G(q) (the runtime's convention);
                // u_c the PD part.
                j += 2 * n;
                put(&mut row, &plant.tau_ext, &mut j);
                j += n;
                for i in 0..n {
                    row[j + i] = -d.gravity[i];
                }
                j += n;
                put(&mut row, &tau_cmd, &mut j);
                put(&mut row, &d.u_pd, &mut j);
                j += n + n_nu + n_mu;
            }
            Ctl::Ct { d, .. } => {
                // The positions and velocities it used (velocity filtered
                // where not measured) as its estimates.
                put(&mut row, &d.q, &mut j);
                put(&mut row, &d.qd, &mut j);
                put(&mut row, &plant.tau_ext, &mut j);
                j += 2 * n;
                put(&mut row, &tau_cmd, &mut j);
                put(&mut row, &tau_cmd, &mut j);
                j += n + n_nu + n_mu;
            }
        }
        let mut fl = flags;
        if hard_prev {
            fl.insert(StepFlags::HARD_STOP);
        }
        for i in 0..n {
            row[j + i] = f64::from(u8::from(fl.saturated(i)));
        }
        j += n;
        for (o, f) in [
            StepFlags::FAULT,
            StepFlags::RECOVERED,
            StepFlags::PHI_CLAMPED,
            StepFlags::PSI_CLAMPED,
            StepFlags::HARD_STOP,
        ]
        .iter()
        .enumerate()
        {
            row[j + o] = f64::from(u8::from(fl.contains(*f)));
        }
        row[j + 5] = fl.bits() as f64;
        j += 6;
        row[j..j + ny].copy_from_slice(&y);
        if let (Some(c0), Some(x)) = (extra_col, &plant.extra) {
            // The mismatch of the period ending at t_k (0 at k = 0).
            row[c0 + n..c0 + 2 * n].copy_from_slice(&x.mismatch_mean);
        }
        values.extend_from_slice(&row);
        // Plant: the torque (and the servo's reference) of d periods ago.
        match &mut plant.extra {
            None => {
                fifo_tau.push(&tau_cmd, &mut tau_plant);
                hard_prev = plant.advance(scenario, &tau_plant, t, ts, n_sub)?;
            }
            Some(x) => {
                fifo_tau.push(&tau_cmd, &mut tau_plant);
                if let Some(sv) = &mut x.servo {
                    fifo_ref.push(&q_r, &mut sv.q_r);
                    fifo_vref.push(&qd_r, &mut sv.qd_r);
                }
                hard_prev = plant.advance(scenario, &tau_plant, t, ts, n_sub)?;
                if let (Some(c0), Some(x)) = (extra_col, &plant.extra) {
                    let r0 = k * nc;
                    values[r0 + c0..r0 + c0 + n].copy_from_slice(&x.applied_mean);
                    for i in 0..n {
                        values[r0 + c0 + 2 * n + i] = f64::from(u8::from(x.clipped[i]));
                    }
                }
            }
        }
        q_r_prev.copy_from_slice(&q_r);
    }
    let trace = Trace {
        columns: cols,
        values,
        rows: steps,
    };
    let estimates = match kind {
        ControllerKind::Pd | ControllerKind::PdG => Estimates::None,
        ControllerKind::ComputedTorque => Estimates::Velocities,
        _ => Estimates::All,
    };
    let metrics = compute_metrics(&trace, n, &c, ny, ts, estimates);
    Ok(SimResult { trace, metrics })
}

/// What a controller estimates, for the metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Estimates {
    /// Nothing (`pd`, `pd-g`).
    None,
    /// The unmeasured velocities only (`computed-torque`'s filtered differences).
    Velocities,
    /// Velocities and τ_F (the observers).
    All,
}

/// The plant of a scenario's `[plant]` section and the loop delay in
/// periods, validated against the design (see the module docs).
fn build_plant(
    design: &Design,
    scenario: &Scenario,
    spec: &PlantSpec,
    ts: f64,
    n_sub: usize,
    servo_kind: bool,
) -> Result<(Plant, usize)> {
    let file = scenario.source.as_str();
    let err = |key: &str, message: String| Error::Scenario {
        file: file.to_string(),
        key: key.to_string(),
        message,
    };
    let delay = spec.delay_steps(ts, file)?;
    let robot = &design.robot.model;
    let n = robot.nv();
    let model = match &spec.urdf {
        None => robot.clone(),
        Some(path) => {
            let base = spec.base.as_deref().unwrap_or(robot.base_link());
            let tip = spec.tip.as_deref().unwrap_or(robot.tip_link());
            let mut m = Model::from_urdf_file(path, Some(base), Some(tip)).map_err(|e| {
                err(
                    "plant.urdf",
                    format!("cannot load `{}`: {e}", path.display()),
                )
            })?;
            if m.joint_names() != robot.joint_names() {
                return Err(err(
                    "plant.urdf",
                    format!(
                        "the plant's joints ({}) differ from the design's ({})",
                        m.joint_names().join(", "),
                        robot.joint_names().join(", ")
                    ),
                ));
            }
            m.set_gravity(robot.gravity());
            m
        }
    };
    let names = model.joint_names();
    let mut overrides = vec![JointOverride::default(); n];
    for (name, o) in &spec.joints {
        let i = names.iter().position(|j| j == name).ok_or_else(|| {
            err(
                &format!("plant.joints.{name}"),
                format!(
                    "no joint `{name}` in the plant (joints: {})",
                    names.join(", ")
                ),
            )
        })?;
        overrides[i] = o.clone();
    }
    let (mut damping, mut friction) = (vec![0.0; n], vec![0.0; n]);
    if spec.joint_dynamics {
        for (i, jd) in model.joint_dynamics().iter().enumerate() {
            damping[i] = overrides[i].damping.unwrap_or(jd.damping);
            friction[i] = overrides[i].friction.unwrap_or(jd.friction);
        }
    }
    let effort = match &spec.effort_limits {
        EffortLimits::None => None,
        EffortLimits::Urdf => Some(
            model
                .joint_limits()
                .iter()
                .zip(&overrides)
                .map(|(l, o)| o.effort.unwrap_or(l.effort))
                .collect::<Vec<_>>(),
        ),
        EffortLimits::Values(v) => {
            if v.len() != n {
                return Err(err(
                    "plant.effort_limits",
                    format!("needs one torque per joint ({n}), got {}", v.len()),
                ));
            }
            Some(
                v.iter()
                    .zip(&overrides)
                    .map(|(l, o)| o.effort.unwrap_or(*l))
                    .collect(),
            )
        }
    };
    let h = ts / n_sub as f64;
    let servo = match (&spec.servo, servo_kind) {
        (Some(sv), true) => {
            let every = match sv.period {
                None => 1,
                Some(p) => {
                    let m = p / h;
                    if (m - m.round()).abs() > 1e-6 || m.round() < 1.0 {
                        return Err(err(
                            "plant.servo.period",
                            format!(
                                "{} ms is not a multiple of the plant step {} ms",
                                p * 1e3,
                                h * 1e3
                            ),
                        ));
                    }
                    m.round() as usize
                }
            };
            let z = || vec![0.0; n];
            Some(Servo {
                pd: PdGains::from_design(design)?,
                every,
                quantum: sv.encoder_ticks.map(|t| 2.0 * std::f64::consts::PI / t),
                tick: 0,
                q_r: scenario.initial_q.clone(),
                qd_r: z(),
                q_prev: z(),
                tau: z(),
                qd_meas: z(),
            })
        }
        _ => None,
    };
    let (lower, upper): (Vec<f64>, Vec<f64>) = if spec.urdf.is_some() {
        model
            .joint_limits()
            .iter()
            .map(|l| (l.lower, l.upper))
            .unzip()
    } else {
        (design.model.q_min.clone(), design.model.q_max.clone())
    };
    let mut plant = Plant::new(&model, scenario, &lower, &upper)?;
    let z = || vec![0.0; n];
    plant.extra = Some(PlantExtra {
        damping,
        friction,
        effort,
        servo,
        design_data: Data::new(robot),
        design: robot.clone(),
        act: z(),
        q0: z(),
        qd0: z(),
        tau_stage: z(),
        applied_mean: z(),
        mismatch_mean: z(),
        clipped: vec![false; n],
        mass: nalgebra::DMatrix::zeros(n, n),
        w: nalgebra::DMatrix::zeros(n, n),
        p: z(),
        qd_minus: z(),
    });
    Ok((plant, delay))
}

fn build_controller(
    design: &Design,
    setup: Option<Setup<'_>>,
    kind: ControllerKind,
) -> Result<Ctl> {
    let law = match kind {
        ControllerKind::Fast => ControlLaw::Static("fast".into()),
        ControllerKind::Slow => ControlLaw::Static("slow".into()),
        _ => ControlLaw::Shifting,
    };
    // The runtime of the gain set, for the kinds that need one.
    let runtime = || -> Result<(RuntimeModel, RuntimeData)> {
        let setup = setup.ok_or_else(|| Error::Invalid {
            what: "controller".into(),
            message: format!("`{}` needs a gain set and the LPV model", kind.name()),
        })?;
        let m = RuntimeModel::from_lpv(setup.gains, setup.lpv, law.clone())?;
        let d = RuntimeData::new(&m);
        Ok((m, d))
    };
    Ok(match kind {
        ControllerKind::Complete | ControllerKind::Fast | ControllerKind::Slow => {
            let (m, d) = runtime()?;
            Ctl::Lpv { m, d }
        }
        ControllerKind::PdAc => {
            let (m, d) = runtime()?;
            Ctl::PdAc {
                m,
                d,
                pd: PdGains::from_design(design)?,
            }
        }
        ControllerKind::Pd => {
            let pd = PdGains::from_design(design)?;
            let n = pd.kp.len();
            Ctl::Pd {
                pd,
                tau: vec![0.0; n],
                flags: StepFlags::EMPTY,
            }
        }
        ControllerKind::PdG => {
            let m = PdGravityModel::from_design(design)?;
            let d = PdGravityData::new(&m);
            Ctl::PdG { m, d }
        }
        ControllerKind::ComputedTorque => {
            let m = ComputedTorqueModel::from_design(design)?;
            let d = ComputedTorqueData::new(&m);
            Ctl::Ct { m, d }
        }
        ControllerKind::Ekf => {
            let (m, d) = runtime()?;
            if !m.input.is_torque() {
                return Err(Error::Invalid {
                    what: "controller".into(),
                    message: format!(
                        "the EKF variation works on the torque model; this gain set's input is `{}` (use complete, pd-ac, fast, slow, pd, pd-g or computed-torque)",
                        m.input.name()
                    ),
                });
            }
            let tuning = EkfTuning::from_design(design)?;
            let em = EkfModel::new(&design.robot.model, m.c(), m.ny, m.ts, &tuning)?;
            let ed = EkfData::new(&em);
            Ctl::Ekf { m, d, em, ed }
        }
    })
}

fn rms(it: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut c) = (0.0, 0usize);
    for v in it {
        s += v * v;
        c += 1;
    }
    if c == 0 {
        f64::NAN
    } else {
        (s / c as f64).sqrt()
    }
}

fn compute_metrics(
    trace: &Trace,
    n: usize,
    c: &[f64],
    ny: usize,
    ts: f64,
    estimates: Estimates,
) -> Metrics {
    let nx = 2 * n;
    let col = |name: String| trace.column(&name).unwrap_or_default();
    let mut rmse_deg = Vec::new();
    let mut saturation_s = Vec::new();
    for i in 1..=n {
        let (q, r) = (col(format!("q{i}")), col(format!("q_ref{i}")));
        rmse_deg.push(rms(q.iter().zip(&r).map(|(a, b)| (a - b).to_degrees())));
        saturation_s.push(col(format!("sat{i}")).iter().filter(|v| **v > 0.5).count() as f64 * ts);
    }
    let estimate_rmse = (estimates != Estimates::None).then(|| {
        let mut velocities = Vec::new();
        for i in 0..n {
            let measured = (0..ny).any(|r| c[r * nx + i] != 0.0);
            if !measured {
                let (a, b) = (col(format!("qd_hat{}", i + 1)), col(format!("qd{}", i + 1)));
                velocities.push((
                    format!("qd{}", i + 1),
                    rms(a.iter().zip(&b).map(|(x, y)| (x - y).to_degrees())),
                ));
            }
        }
        let mut tau_f = Vec::new();
        for i in (1..=n).filter(|_| estimates == Estimates::All) {
            let (a, b) = (col(format!("tau_f_hat{i}")), col(format!("tau_f{i}")));
            tau_f.push((
                format!("tau_f{i}"),
                rms(a.iter().zip(&b).map(|(x, y)| x - y)),
            ));
        }
        let mut tau_f_with_mismatch = Vec::new();
        if trace.columns.index("tau_mis1").is_some() {
            for i in 1..=n {
                let (a, b, m) = (
                    col(format!("tau_f_hat{i}")),
                    col(format!("tau_f{i}")),
                    col(format!("tau_mis{i}")),
                );
                tau_f_with_mismatch.push((
                    format!("tau_f{i}"),
                    rms(a
                        .iter()
                        .zip(b.iter().zip(&m))
                        .map(|(x, (y, z))| x - (y + z))),
                ));
            }
        }
        EstimateRmse {
            velocities,
            tau_f,
            tau_f_with_mismatch,
        }
    });
    let plant_saturation_s = (1..=n)
        .map(|i| {
            col(format!("plant_sat{i}"))
                .iter()
                .filter(|v| **v > 0.5)
                .count() as f64
                * ts
        })
        .collect();
    let count = |name: &str| col(name.to_string()).iter().filter(|v| **v > 0.5).count();
    let mut max_abs_tau = 0.0f64;
    for i in 1..=n {
        for v in col(format!("tau{i}")) {
            max_abs_tau = max_abs_tau.max(v.abs());
        }
    }
    Metrics {
        rmse_deg,
        estimate_rmse,
        saturation_s,
        plant_saturation_s,
        hard_stop_s: count("hard_stop") as f64 * ts,
        fault_steps: count("fault"),
        phi_clamped_steps: count("phi_clamped"),
        psi_clamped_steps: count("psi_clamped"),
        max_abs_tau,
        duration_s: trace.rows as f64 * ts,
    }
}
