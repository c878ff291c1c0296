//! A plant apart from the model: a scenario's `[plant]` section.
//!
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

use super::Plant;
use crate::error::{Error, Result};
use crate::scenario::{EffortLimits, JointOverride, PlantSpec, Scenario};
use lpv_model::Design;
use lpv_runtime::baselines::PdGains;
use robot_urdf::{Data, InnerLoopDynamics, Model};

/// What a `[plant]` section adds to the ideal plant (see the module docs).
#[derive(Debug, Clone)]
pub(crate) struct PlantExtra {
    /// Viscous damping per joint, N·m·s/rad (all 0 without `joint_dynamics`).
    pub(super) damping: Vec<f64>,
    /// Coulomb friction per joint, N·m (all 0 without `joint_dynamics`).
    friction: Vec<f64>,
    /// The plant's effort limits, N·m (`None`: unlimited).
    effort: Option<Vec<f64>>,
    /// The servo loop (only for the `pd` and `pd-ac` controllers).
    pub(crate) servo: Option<Servo>,
    /// The design's robot model, for the model-mismatch torque.
    design: Model,
    design_data: Data,
    /// Its closed form if it has two joints, else the general algorithms.
    design_dynamics: InnerLoopDynamics,
    /// Scratch: the actuator torque of the current sub-step, the state at
    /// its start, the RK4 stage torque.
    pub(super) act: Vec<f64>,
    pub(super) q0: Vec<f64>,
    pub(super) qd0: Vec<f64>,
    pub(super) tau_stage: Vec<f64>,
    /// Per period: mean actuator torque, mean mismatch torque, clipped flags.
    pub(crate) applied_mean: Vec<f64>,
    pub(crate) mismatch_mean: Vec<f64>,
    pub(crate) clipped: Vec<bool>,
    /// Scratch of the Coulomb impulse: the inverse mass matrix `W = M⁻¹`,
    /// the impulse `p` and `q̇⁻`.
    w: nalgebra::DMatrix<f64>,
    p: Vec<f64>,
    qd_minus: Vec<f64>,
}

/// The servo's own PD loop (`[plant.servo]`).
#[derive(Debug, Clone)]
pub(crate) struct Servo {
    pd: PdGains,
    /// Run the PD every `every` plant sub-steps.
    every: usize,
    /// Encoder quantum, rad (`None`: the true angle).
    quantum: Option<f64>,
    /// Sub-steps since the start of the run.
    tick: usize,
    /// The reference it received (after the loop delay), rad and rad/s.
    pub(crate) q_r: Vec<f64>,
    pub(crate) qd_r: Vec<f64>,
    /// Its encoder reading at its previous update, rad.
    q_prev: Vec<f64>,
    /// Its torque, held between updates, N·m.
    tau: Vec<f64>,
    /// Scratch for the measured velocity.
    qd_meas: Vec<f64>,
}

impl Plant {
    /// After an RK4 sub-step of length `h`: the Coulomb friction as a bounded
    /// impulse (see the module docs), then the model-mismatch torque of the
    /// sub-step, averaged into the period's mean (`n_sub` sub-steps).
    pub(super) fn coulomb_and_mismatch(&mut self, h: f64, n_sub: usize) -> Result<()> {
        let n = self.n;
        let Some(x) = &mut self.extra else {
            return Ok(());
        };
        if x.friction.iter().any(|f| *f > 0.0) {
            let not_pd = || -> crate::error::Error {
                lpv_runtime::Error::Numerical {
                    what: "plant friction".into(),
                    message: "the plant's mass matrix is not positive definite".into(),
                }
                .into()
            };
            // W = M⁻¹ (the closed form's for two joints).
            self.dynamics
                .inverse_mass_matrix(&self.model, &mut self.data, &self.q, &mut x.w)
                .map_err(|e| match e {
                    robot_urdf::Error::SingularMassMatrix { .. } => not_pd(),
                    e => e.into(),
                })?;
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
        // τ_d into `tau_stage`.
        let tau_d = x.design_dynamics.inverse_dynamics(
            &x.design,
            &mut x.design_data,
            &x.q0,
            &x.qd0,
            &x.tau_stage,
        )?;
        x.tau_stage.copy_from_slice(tau_d.as_slice());
        for i in 0..n {
            x.mismatch_mean[i] += (x.tau_stage[i] - x.act[i] - self.tau_ext[i]) / n_sub as f64;
        }
        Ok(())
    }
}

impl PlantExtra {
    /// The actuator torque of one sub-step into `self.act`: the commanded
    /// torque `tau` plus the servo's PD (updated at its own rate on its own
    /// encoder), clipped at the plant's effort limits.
    pub(super) fn actuate(&mut self, tau: &[f64], q: &[f64], qd: &[f64], h: f64) {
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

/// The plant of a scenario's `[plant]` section and the loop delay in
/// periods, validated against the design (see the module docs).
pub(crate) fn build_plant(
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
        design_dynamics: InnerLoopDynamics::for_model(robot),
        design: robot.clone(),
        act: z(),
        q0: z(),
        qd0: z(),
        tau_stage: z(),
        applied_mean: z(),
        mismatch_mean: z(),
        clipped: vec![false; n],
        w: nalgebra::DMatrix::zeros(n, n),
        p: z(),
        qd_minus: z(),
    });
    Ok((plant, delay))
}
