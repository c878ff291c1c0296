//! The comparison controllers: the paper's (Sec. 6.2) servo's
//! joint-independent PD and the EKF that replaces the RUIO in the "EKF
//! variation", and the two baselines arm users compare against, the PD with
//! gravity compensation (`pd-g`) and computed torque (`computed-torque`).
//! (PD with active compensation and the static fast/slow controllers are
//! assembled from these and [`crate`] (the runtime) by `lpv_sim`.)
//!
//! All of them follow the Pinocchio split of [`crate`] (the runtime): a constant
//! model, a workspace built once, and free functions that allocate nothing.
//!
//! # PD with gravity compensation (`pd-g`)
//!
//! The design's joint PD ([`PdGains`], `[baselines.pd]`) on each joint's own
//! measured position and velocity, plus the gravity torque of the URDF model
//! at the measured position: `τ = sat(K_p e + K_d ė + G(q))`
//! ([`PdGravityModel`], [`pd_gravity_step`]), saturated per Eq. (29). The
//! reference derivative in `ė` is the PD's (below), so on a constant
//! reference `pd-g` differs from `pd` by `G(q)` alone.
//!
//! # Computed torque (`computed-torque`)
//!
//! A PD on the URDF model's inverse dynamics, with no observer:
//! `τ = sat(M(q) v + n(q, q̇))` with
//! `v = q̈_r + K_d (q̇_r − q̇) + K_p (q_r − q)` and `n = C(q, q̇) q̇ + G(q)`
//! (gravity included), evaluated in one RNEA pass `τ = RNEA(q, q̇, v)`
//! ([`ComputedTorqueModel`], [`computed_torque_step`]). On an exact model
//! each joint's error obeys `ë + 2ζω_n ė + ω_n² e = 0` between samples: the
//! gains are `K_p = ω_n²`, `K_d = 2ζω_n` (1/s², 1/s) from the design's
//! `[baselines.computed_torque]` (`bandwidth` f_n in Hz, `ω_n = 2π f_n`;
//! `damping` ζ; defaults 2 Hz and 1 without the section). `q` and `q̇` are
//! the measured outputs `y` of the design (`[model] measured`): every joint
//! position must be measured; for a joint whose velocity is not (the TIAGo
//! pan), `q̇` is a first-order low-pass filtered backward difference of its
//! measured position, `q̇̂(k) = a q̇̂(k−1) + (1 − a)(q(k) − q(k−1))/Ts` with
//! `a = exp(−2π f_c Ts)` and `f_c` = `velocity_cutoff` (default 10 Hz),
//! started at the initial state's velocity. A non-finite measurement holds
//! the last good value of that output (and of the velocity estimate
//! built on it) and flags [`StepFlags::FAULT`]; a non-finite reference holds
//! the last good reference.
//!
//! # Sampled PD loop
//!
//! [`pd_sampled_loop_radius`] is the spectral radius of a joint PD's sampled
//! loop, linearised at a pose at rest with gravity compensated (`lpvkit
//! init` backs its PD gains off until it is below 1 at sampled poses of the
//! box: the inertial coupling can make joint-by-joint gains unstable).
//!
//! # The servo PD and its units (Table 7)
//!
//! The TIAGo head runs Dynamixel MX-64 servos whose PD gains are register
//! values (Table 7: P = 1 / 5, D = 32 / 34 for pan / tilt), not SI gains. The
//! MX-series control table (protocol 1.0) documents `K_p = P/8` and
//! `K_d = D·4/1000`, acting on the position error in encoder ticks and
//! producing a PWM command on the 0–1023 scale (1023 = full duty). We map:
//!
//! - one encoder tick = 2π/4096 rad (the MX-64's 12-bit encoder);
//! - one PWM unit = ū/1023 N·m, with ū the joint's torque limit (6 N·m in
//!   Table 2, which is the MX-64's stall torque at 12 V): full duty at stall
//!   is taken as full torque — the servo is treated as an ideal torque source
//!   proportional to duty, ignoring the back-EMF (the simulated plant has no
//!   motor model either);
//! - **assumption**: the derivative acts on the error rate per second
//!   (ticks/s). The control table does not state the time base; with a
//!   per-millisecond base the D term would be 1000× smaller and the simulated
//!   servo (which has no back-EMF damping) would be an undamped oscillator,
//!   i.e. a baseline made worse by a unit choice.
//!
//! Hence `K_p = (P/8)·(ū/1023)·(4096/2π)` N·m/rad ≈ 0.478·P for ū = 6 N·m, and
//! `K_d = (4D/1000)·(ū/1023)·(4096/2π)` N·m·s/rad ≈ 0.0153·D; for Table 7,
//! `K_p = [0.478, 2.39]` N·m/rad, `K_d = [0.489, 0.520]` N·m·s/rad. A design
//! file's `[baselines.pd] p_scale`, `d_scale` (N·m/rad and N·m·s/rad per
//! register unit) override the derived scales. The gains are not tuned.
//!
//! The PD runs, as in the servo, on each joint's own measurements: its
//! encoder position `q_i` and velocity `q̇_i` (true value plus the same
//! Gaussian sensor noise σ_p, σ_v as the other sensors — the pan servo
//! measures its velocity even though `q̇₁` is not part of the observers'
//! `y`), at the control rate, with the derivative on the error
//! `ė = (q_r(k) − q_r(k−1))/Ts − q̇`. No gravity compensation, no other
//! coupling: `τ_i = sat(K_p,i e_i + K_d,i ė_i)`.
//!
//! # The EKF variation (Sec. 6.2.2)
//!
//! An extended Kalman filter on the augmented state `ξ = [q̇; q; τ_F]` with the
//! constant-disturbance model `τ̇_F = 0` (Mohammadi et al., as the paper
//! assumes), the nonlinear dynamics of `robot-urdf`
//! `q̈ = M⁻¹(τ + τ_F − n(q, q̇))` (gravity included) integrated by RK4 over
//! `Ts` (two sub-steps) with `τ = u(k−1)` held, and the Jacobian of that
//! discrete map by forward finite differences. Measurement `y = [C 0] ξ`.
//! Tuning, from the same noise covariances as the RUIO:
//! `R = R_o` (the sensor variances), the `[q̇; q]` block of `Q` = `Q_o` (the
//! design's observer process noise), and for `τ_F` a random walk whose
//! per-step standard deviation is `ū_i · Ts / T_rise` with `T_rise = 1 s`:
//! the disturbance torque may sweep its whole admissible range ū in one
//! second, the fastest rise among the paper's forces (F.1's 1 s). This rule
//! is fixed before any comparison and not tuned; the design's
//! `[baselines.ekf] disturbance_noise` overrides it. Initial covariance:
//! `diag(q̇_max², σ_p², ū²)` (velocity unknown within its box, positions as
//! measured, disturbance unknown within the torque range). A bad
//! measurement skips the update (prediction only) and flags a fault.

#![allow(clippy::needless_range_loop)] // index loops over small dense arrays read like the maths

use crate::error::{Error, Result};
use crate::linalg::{all_finite, cholesky, cholesky_solve};
use crate::StepFlags;
#[cfg(feature = "design")]
use lpv_model::design::ComputedTorqueBaseline;
#[cfg(feature = "design")]
use lpv_model::Design;
use nalgebra::DMatrix;
use robot_urdf::{Data, Model};

/// MX-64 encoder ticks per revolution.
pub const MX64_TICKS_PER_REV: f64 = 4096.0;
/// Full-scale PWM command of the MX series (protocol 1.0).
pub const MX_PWM_FULL_SCALE: f64 = 1023.0;

/// SI gains of the servo PD, per joint.
#[derive(Debug, Clone, PartialEq)]
pub struct PdGains {
    /// Proportional gains, N·m/rad.
    pub kp: Vec<f64>,
    /// Derivative gains, N·m·s/rad.
    pub kd: Vec<f64>,
    /// Torque limits, N·m.
    pub u_max: Vec<f64>,
    /// Register values they came from (P, D), for the record.
    pub registers: Vec<(f64, f64)>,
}

/// Register → SI scale factors of the MX-64 (see the module docs):
/// `(p_scale, d_scale)` in N·m/rad and N·m·s/rad per register unit for a
/// joint whose full-duty torque is `u_max`.
pub fn mx64_scales(u_max: f64) -> (f64, f64) {
    let nm_per_pwm = u_max / MX_PWM_FULL_SCALE;
    let ticks_per_rad = MX64_TICKS_PER_REV / (2.0 * std::f64::consts::PI);
    (
        nm_per_pwm * ticks_per_rad / 8.0,
        nm_per_pwm * ticks_per_rad * 4.0 / 1000.0,
    )
}

impl PdGains {
    /// The servo PD of the design's `[baselines.pd]` (Table 7), mapped to SI
    /// units as the module docs explain. Errors if the design has no
    /// `[baselines.pd]` or its lengths disagree with the joints.
    #[cfg(feature = "design")]
    pub fn from_design(design: &Design) -> Result<PdGains> {
        let pd = design.baselines.pd.as_ref().ok_or_else(|| Error::Invalid {
            what: "design".into(),
            message: format!(
                "{} has no [baselines.pd] section (the servo PD of Table 7)",
                design.path.display()
            ),
        })?;
        let u_max = &design.model.tau_max;
        let n = u_max.len();
        if pd.p_register.len() != n || pd.d_register.len() != n {
            return Err(Error::Dimension {
                what: "[baselines.pd] p_register / d_register (one per joint)".into(),
                expected: n,
                got: pd.p_register.len().min(pd.d_register.len()),
            });
        }
        let (mut kp, mut kd, mut registers) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..n {
            let (ps, ds) = mx64_scales(u_max[i]);
            kp.push(pd.p_scale.unwrap_or(ps) * pd.p_register[i]);
            kd.push(pd.d_scale.unwrap_or(ds) * pd.d_register[i]);
            registers.push((pd.p_register[i], pd.d_register[i]));
        }
        Ok(PdGains {
            kp,
            kd,
            u_max: u_max.clone(),
            registers,
        })
    }

    /// `τ_i = K_p,i e_i + K_d,i ė_i` with `e = q_r − q`, `ė = q̇_r − q̇`, written
    /// to `out` (not saturated). Non-finite inputs give 0 for that joint.
    pub fn law(&self, q_r: &[f64], qd_r: &[f64], q: &[f64], qd: &[f64], out: &mut [f64]) {
        for i in 0..out.len().min(self.kp.len()) {
            let v = self.kp[i] * (q_r[i] - q[i]) + self.kd[i] * (qd_r[i] - qd[i]);
            out[i] = if v.is_finite() { v } else { 0.0 };
        }
    }
}

/// Eq. (29): clips each `tau[i]` to `[−u_max[i], u_max[i]]`, flagging the
/// saturated joints in `flags`; a non-finite entry becomes 0 and flags a
/// fault.
pub fn saturate(tau: &mut [f64], u_max: &[f64], flags: &mut StepFlags) {
    for (i, (t, &lim)) in tau.iter_mut().zip(u_max).enumerate() {
        if !t.is_finite() {
            *t = 0.0;
            flags.insert(StepFlags::FAULT);
        } else if *t > lim {
            *t = lim;
            flags.insert(StepFlags::saturated_joint(i));
        } else if *t < -lim {
            *t = -lim;
            flags.insert(StepFlags::saturated_joint(i));
        }
    }
}

/// Constant data of the PD with gravity compensation (`pd-g`, module docs).
#[derive(Debug, Clone)]
pub struct PdGravityModel {
    /// The joint PD (the design's `[baselines.pd]`).
    pub pd: PdGains,
    robot: Model,
}

/// Workspace of [`pd_gravity_step`].
#[derive(Debug, Clone)]
pub struct PdGravityData {
    robot: Data,
    /// The PD part `K_p e + K_d ė`, N·m.
    pub u_pd: Vec<f64>,
    /// `G(q)` at the measured position, N·m.
    pub gravity: Vec<f64>,
    /// The applied (saturated) torque, N·m.
    pub tau: Vec<f64>,
    /// Flags of the last step (saturation, fault).
    pub flags: StepFlags,
}

impl PdGravityModel {
    /// `pd-g` for the design: its `[baselines.pd]` and its URDF chain (with
    /// the design's gravity).
    #[cfg(feature = "design")]
    pub fn from_design(design: &Design) -> Result<PdGravityModel> {
        let pd = PdGains::from_design(design)?;
        let robot = design.robot.model.clone();
        if pd.kp.len() != robot.nv() {
            return Err(Error::Dimension {
                what: "[baselines.pd] gains vs the robot's joints".into(),
                expected: robot.nv(),
                got: pd.kp.len(),
            });
        }
        Ok(PdGravityModel { pd, robot })
    }
}

impl PdGravityData {
    /// A workspace for `model`.
    pub fn new(model: &PdGravityModel) -> PdGravityData {
        let n = model.robot.nv();
        PdGravityData {
            robot: Data::new(&model.robot),
            u_pd: vec![0.0; n],
            gravity: vec![0.0; n],
            tau: vec![0.0; n],
            flags: StepFlags::EMPTY,
        }
    }
}

/// One `pd-g` step: `τ = sat(K_p (q_r − q) + K_d (q̇_r − q̇) + G(q))` (rad,
/// rad/s in; N·m out, Eq. 29). A non-finite `q` gives no gravity term for
/// that step and flags a fault. Allocates nothing.
pub fn pd_gravity_step<'d>(
    model: &PdGravityModel,
    data: &'d mut PdGravityData,
    q_r: &[f64],
    qd_r: &[f64],
    q: &[f64],
    qd: &[f64],
) -> &'d [f64] {
    data.flags.clear();
    model.pd.law(q_r, qd_r, q, qd, &mut data.u_pd);
    let g_ok = all_finite(q)
        && match robot_urdf::gravity(&model.robot, &mut data.robot, q) {
            Ok(g) => {
                data.gravity.copy_from_slice(g.as_slice());
                all_finite(&data.gravity)
            }
            Err(_) => false,
        };
    if !g_ok {
        data.gravity.fill(0.0);
        data.flags.insert(StepFlags::FAULT);
    }
    for i in 0..data.tau.len() {
        data.tau[i] = data.u_pd[i] + data.gravity[i];
    }
    saturate(&mut data.tau, &model.pd.u_max, &mut data.flags);
    &data.tau
}

/// Gains of the computed-torque baseline (module docs), per joint.
#[derive(Debug, Clone, PartialEq)]
pub struct ComputedTorqueGains {
    /// `K_p = ω_n²`, 1/s².
    pub kp: Vec<f64>,
    /// `K_d = 2 ζ ω_n`, 1/s.
    pub kd: Vec<f64>,
    /// Cut-off of the velocity filter of unmeasured joints, Hz.
    pub velocity_cutoff_hz: f64,
}

impl ComputedTorqueGains {
    /// `K_p = ω_n²`, `K_d = 2ζω_n` with `ω_n = 2π f_n`, from bandwidths `f_n`
    /// (Hz) and damping ratios ζ.
    pub fn from_bandwidth(
        bandwidth_hz: &[f64],
        damping: &[f64],
        velocity_cutoff_hz: f64,
    ) -> ComputedTorqueGains {
        let w: Vec<f64> = bandwidth_hz
            .iter()
            .map(|f| 2.0 * std::f64::consts::PI * f)
            .collect();
        ComputedTorqueGains {
            kp: w.iter().map(|w| w * w).collect(),
            kd: w.iter().zip(damping).map(|(w, z)| 2.0 * z * w).collect(),
            velocity_cutoff_hz,
        }
    }

    /// The design's `[baselines.computed_torque]`, or its defaults
    /// ([`ComputedTorqueBaseline::defaults`]) without the section.
    #[cfg(feature = "design")]
    pub fn from_design(design: &Design) -> ComputedTorqueGains {
        let n = design.n_joints();
        let c = design
            .baselines
            .computed_torque
            .clone()
            .unwrap_or_else(|| ComputedTorqueBaseline::defaults(n));
        Self::from_bandwidth(&c.bandwidth_hz, &c.damping, c.velocity_cutoff_hz)
    }
}

/// Constant data of the computed-torque baseline (module docs).
#[derive(Debug, Clone)]
pub struct ComputedTorqueModel {
    /// Joints N.
    pub n: usize,
    /// Outputs of `y`.
    pub ny: usize,
    /// Sampling time, s.
    pub ts: f64,
    /// The gains.
    pub gains: ComputedTorqueGains,
    /// Torque limits ū (Eq. 29), N·m.
    pub u_max: Vec<f64>,
    /// Filter coefficient `a = exp(−2π f_c Ts)` of the velocity estimate.
    pub alpha: f64,
    /// Output index of each joint position in `y`.
    pos_out: Vec<usize>,
    /// Output index of each joint velocity in `y`, if measured.
    vel_out: Vec<Option<usize>>,
    robot: Model,
}

/// Workspace and state of the computed-torque baseline.
#[derive(Debug, Clone)]
pub struct ComputedTorqueData {
    robot: Data,
    /// Joint positions used by the last step (measured, last good), rad.
    pub q: Vec<f64>,
    /// Joint velocities used by the last step (measured or filtered), rad/s.
    pub qd: Vec<f64>,
    q_prev: Vec<f64>,
    q_r: Vec<f64>,
    qd_r: Vec<f64>,
    qdd_r: Vec<f64>,
    /// The commanded acceleration `v`, rad/s².
    pub v: Vec<f64>,
    /// The applied (saturated) torque, N·m.
    pub tau: Vec<f64>,
    /// Flags of the last step (saturation, fault).
    pub flags: StepFlags,
    primed: bool,
}

/// The output of `y` that measures exactly state `col` (a row of `C` equal
/// to the unit vector `e_col`).
fn output_of(c: &[f64], ny: usize, nx: usize, col: usize) -> Option<usize> {
    (0..ny).find(|&r| {
        let row = &c[r * nx..(r + 1) * nx];
        row[col] == 1.0 && row.iter().enumerate().all(|(j, v)| j == col || *v == 0.0)
    })
}

impl ComputedTorqueModel {
    /// Computed torque for `robot` (gravity as set in it), output matrix `c`
    /// (row-major `ny × 2N`, `x = [q̇; q]`), sampling time `ts` (s), torque
    /// limits `u_max` (N·m) and `gains`. Errors if a joint position is not
    /// among the outputs, or on sizes, non-positive limits or a bad `ts`.
    pub fn new(
        robot: &Model,
        c: &[f64],
        ny: usize,
        ts: f64,
        u_max: &[f64],
        gains: ComputedTorqueGains,
    ) -> Result<ComputedTorqueModel> {
        let n = robot.nv();
        let nx = 2 * n;
        if c.len() != ny * nx {
            return Err(Error::Dimension {
                what: "computed torque: output matrix C".into(),
                expected: ny * nx,
                got: c.len(),
            });
        }
        for (what, len) in [
            ("computed torque: torque limits", u_max.len()),
            ("computed torque: K_p", gains.kp.len()),
            ("computed torque: K_d", gains.kd.len()),
        ] {
            if len != n {
                return Err(Error::Dimension {
                    what: what.into(),
                    expected: n,
                    got: len,
                });
            }
        }
        if !(ts.is_finite() && ts > 0.0) {
            return Err(Error::Invalid {
                what: "computed torque: sampling time".into(),
                message: format!("{ts} s"),
            });
        }
        if let Some(u) = u_max.iter().find(|u| !(u.is_finite() && **u > 0.0)) {
            return Err(Error::Invalid {
                what: "computed torque: torque limit".into(),
                message: format!("{u} N*m is not a positive number"),
            });
        }
        let fc = gains.velocity_cutoff_hz;
        if !(fc.is_finite() && fc > 0.0) {
            return Err(Error::Invalid {
                what: "computed torque: velocity_cutoff".into(),
                message: format!("{fc} Hz is not a positive frequency"),
            });
        }
        let mut pos_out = Vec::with_capacity(n);
        for i in 0..n {
            pos_out.push(output_of(c, ny, nx, n + i).ok_or_else(|| Error::Invalid {
                what: "computed torque".into(),
                message: format!(
                    "needs every joint position among the measured outputs ([model] measured); q{} (joint `{}`) is not",
                    i + 1,
                    robot.joint_names()[i]
                ),
            })?);
        }
        let vel_out = (0..n).map(|i| output_of(c, ny, nx, i)).collect();
        Ok(ComputedTorqueModel {
            n,
            ny,
            ts,
            alpha: (-2.0 * std::f64::consts::PI * fc * ts).exp(),
            gains,
            u_max: u_max.to_vec(),
            pos_out,
            vel_out,
            robot: robot.clone(),
        })
    }

    /// Computed torque for a design: its URDF chain, measured outputs, Ts,
    /// torque limits and `[baselines.computed_torque]`.
    #[cfg(feature = "design")]
    pub fn from_design(design: &Design) -> Result<ComputedTorqueModel> {
        let n = design.n_joints();
        let c = output_matrix(design);
        Self::new(
            &design.robot.model,
            &c,
            design.model.measured.len(),
            design.model.ts,
            &design.model.tau_max,
            ComputedTorqueGains::from_design(design),
        )
        .and_then(|m| {
            if m.n == n {
                Ok(m)
            } else {
                Err(Error::Dimension {
                    what: "computed torque: joints".into(),
                    expected: n,
                    got: m.n,
                })
            }
        })
    }

    /// Whether joint `i`'s velocity is measured (else it is estimated).
    pub fn velocity_measured(&self, i: usize) -> bool {
        self.vel_out.get(i).is_some_and(|o| o.is_some())
    }
}

/// The design's output matrix `C` (Eq. 14, [`Design::c`]) row-major,
/// `n_y × 2N` over `x = [q̇; q]`.
#[cfg(feature = "design")]
pub fn output_matrix(design: &Design) -> Vec<f64> {
    design.c().transpose().as_slice().to_vec()
}

impl ComputedTorqueData {
    /// A workspace for `model`, at rest at q = 0 (see [`computed_torque_reset`]).
    pub fn new(model: &ComputedTorqueModel) -> ComputedTorqueData {
        let z = || vec![0.0; model.n];
        ComputedTorqueData {
            robot: Data::new(&model.robot),
            q: z(),
            qd: z(),
            q_prev: z(),
            q_r: z(),
            qd_r: z(),
            qdd_r: z(),
            v: z(),
            tau: z(),
            flags: StepFlags::EMPTY,
            primed: false,
        }
    }
}

/// Restarts at the state `x0 = [q̇; q]` (rad/s, rad): the velocity estimate
/// of the unmeasured joints starts at `x0`'s velocity, and the backward
/// difference starts at the first measurement.
pub fn computed_torque_reset(
    model: &ComputedTorqueModel,
    data: &mut ComputedTorqueData,
    x0: &[f64],
) {
    let n = model.n;
    if x0.len() == 2 * n && all_finite(x0) {
        data.qd.copy_from_slice(&x0[..n]);
        data.q.copy_from_slice(&x0[n..]);
        data.q_r.copy_from_slice(&x0[n..]);
    } else {
        data.qd.fill(0.0);
        data.q.fill(0.0);
        data.q_r.fill(0.0);
    }
    data.q_prev.copy_from_slice(&data.q);
    data.qd_r.fill(0.0);
    data.qdd_r.fill(0.0);
    data.primed = false;
}

/// One computed-torque step (module docs) for measurement `y(k)` and the
/// reference `q_r, q̇_r, q̈_r` (rad, rad/s, rad/s²): writes and returns the
/// saturated torque (N·m). Allocates nothing, never panics.
pub fn computed_torque_step<'d>(
    model: &ComputedTorqueModel,
    data: &'d mut ComputedTorqueData,
    y: &[f64],
    q_r: &[f64],
    qd_r: &[f64],
    qdd_r: &[f64],
) -> &'d [f64] {
    let n = model.n;
    data.flags.clear();
    if y.len() != model.ny {
        data.flags.insert(StepFlags::FAULT);
    }
    let get = |o: usize| y.get(o).copied().filter(|v| v.is_finite());
    for i in 0..n {
        let pos = get(model.pos_out[i]);
        match pos {
            Some(p) => data.q[i] = p,
            None => data.flags.insert(StepFlags::FAULT),
        }
        match model.vel_out[i] {
            Some(o) => match get(o) {
                Some(v) => data.qd[i] = v,
                None => data.flags.insert(StepFlags::FAULT),
            },
            // Filtered backward difference; held while the position is bad.
            None if pos.is_some() && data.primed => {
                let raw = (data.q[i] - data.q_prev[i]) / model.ts;
                data.qd[i] = model.alpha * data.qd[i] + (1.0 - model.alpha) * raw;
            }
            None => {}
        }
    }
    data.q_prev.copy_from_slice(&data.q);
    data.primed = true;
    let good_ref = q_r.len() == n
        && qd_r.len() == n
        && qdd_r.len() == n
        && all_finite(q_r)
        && all_finite(qd_r)
        && all_finite(qdd_r);
    if good_ref {
        data.q_r.copy_from_slice(q_r);
        data.qd_r.copy_from_slice(qd_r);
        data.qdd_r.copy_from_slice(qdd_r);
    } else {
        data.flags.insert(StepFlags::FAULT);
    }
    let g = &model.gains;
    for i in 0..n {
        data.v[i] = data.qdd_r[i]
            + g.kd[i] * (data.qd_r[i] - data.qd[i])
            + g.kp[i] * (data.q_r[i] - data.q[i]);
    }
    match robot_urdf::rnea(&model.robot, &mut data.robot, &data.q, &data.qd, &data.v) {
        Ok(t) => data.tau.copy_from_slice(t.as_slice()),
        Err(_) => {
            data.tau.fill(0.0);
            data.flags.insert(StepFlags::FAULT);
        }
    }
    saturate(&mut data.tau, &model.u_max, &mut data.flags);
    &data.tau
}

/// Spectral radius of a joint PD's sampled loop, linearised at a pose at
/// rest with gravity compensated: `τ = −K_d q̇ − K_p q` computed from the
/// state at `t_k` and held over `Ts` (ZOH), on `q̈ = M⁻¹ τ` with `M` the
/// mass matrix at the pose (kg·m², `n × n`), `K_p` in N·m/rad, `K_d` in
/// N·m·s/rad, `ts` in s. The exact discretisation is
/// `q̇⁺ = q̇ + Ts M⁻¹τ`, `q⁺ = q + Ts q̇ + Ts²/2 M⁻¹τ`; the loop is stable at
/// the pose iff the result is below 1. `None` if `M` is singular or the
/// sizes disagree.
pub fn pd_sampled_loop_radius(m: &DMatrix<f64>, kp: &[f64], kd: &[f64], ts: f64) -> Option<f64> {
    let n = m.nrows();
    if m.ncols() != n || kp.len() != n || kd.len() != n {
        return None;
    }
    let w = m.clone().cholesky()?.inverse();
    let mut a = DMatrix::<f64>::identity(2 * n, 2 * n);
    for i in 0..n {
        for j in 0..n {
            // Columns: q̇_j (0..n), q_j (n..2n); τ = −K_d q̇ − K_p q.
            let wd = w[(i, j)] * kd[j];
            let wp = w[(i, j)] * kp[j];
            a[(i, j)] -= ts * wd;
            a[(i, n + j)] -= ts * wp;
            a[(n + i, j)] -= 0.5 * ts * ts * wd;
            a[(n + i, n + j)] -= 0.5 * ts * ts * wp;
        }
        a[(n + i, i)] += ts;
    }
    let r = crate::eig::spectral_radius(&a);
    r.is_finite().then_some(r)
}

/// Tuning of the EKF variation (see the module docs for the defaults).
#[derive(Debug, Clone, PartialEq)]
pub struct EkfTuning {
    /// Process noise variances of `[q̇; q]` per step.
    pub q_state: Vec<f64>,
    /// Process noise variance of the τ_F random walk per step, (N·m)².
    pub q_disturbance: Vec<f64>,
    /// Measurement noise variances (one per output).
    pub r: Vec<f64>,
    /// Initial covariance diagonal of `ξ = [q̇; q; τ_F]`.
    pub p0: Vec<f64>,
}

impl EkfTuning {
    /// The documented default tuning from the design (`Q_o`, `R_o`, ū, Ts, the
    /// velocity box), with the design's `[baselines.ekf]` overrides.
    #[cfg(feature = "design")]
    pub fn from_design(design: &Design) -> Result<EkfTuning> {
        let m = &design.model;
        let n = m.n_joints();
        let o = &design.observer;
        if o.q_o.len() != 2 * n {
            return Err(Error::Dimension {
                what: "observer Q_o diagonal".into(),
                expected: 2 * n,
                got: o.q_o.len(),
            });
        }
        let ekf = design.baselines.ekf.clone().unwrap_or_default();
        let mut q_state = o.q_o.clone();
        if let Some(v) = &ekf.process_noise_qd {
            for (i, s) in v.iter().enumerate().take(n) {
                q_state[i] = s * s;
            }
        }
        if let Some(v) = &ekf.process_noise_q {
            for (i, s) in v.iter().enumerate().take(n) {
                q_state[n + i] = s * s;
            }
        }
        const T_RISE: f64 = 1.0;
        let q_disturbance: Vec<f64> = match &ekf.disturbance_noise {
            Some(v) if v.len() == n => v.iter().map(|s| s * s).collect(),
            Some(v) => {
                return Err(Error::Dimension {
                    what: "[baselines.ekf] disturbance_noise".into(),
                    expected: n,
                    got: v.len(),
                })
            }
            None => m
                .tau_max
                .iter()
                .map(|u| (u * m.ts / T_RISE).powi(2))
                .collect(),
        };
        let mut p0 = Vec::with_capacity(3 * n);
        for i in 0..n {
            p0.push(m.qd_max[i].abs().max(m.qd_min[i].abs()).powi(2));
        }
        for _ in 0..n {
            p0.push(o.sigma_p * o.sigma_p);
        }
        for i in 0..n {
            let s = ekf
                .initial_disturbance_std
                .as_ref()
                .and_then(|v| v.get(i).copied())
                .unwrap_or(m.tau_max[i]);
            p0.push(s * s);
        }
        Ok(EkfTuning {
            q_state,
            q_disturbance,
            r: o.r_o.clone(),
            p0,
        })
    }
}

/// Constant data of the EKF.
#[derive(Debug, Clone)]
pub struct EkfModel {
    /// Joints N.
    pub n: usize,
    /// Augmented state size 3N.
    pub ns: usize,
    /// Outputs.
    pub ny: usize,
    /// Sampling time, s.
    pub ts: f64,
    /// RK4 sub-steps per Ts.
    pub substeps: usize,
    c: Vec<f64>,
    q: Vec<f64>,
    r: Vec<f64>,
    p0: Vec<f64>,
    robot: Model,
}

/// Workspace and state of the EKF. After construction nothing allocates.
#[derive(Debug, Clone)]
pub struct EkfData {
    robot: Data,
    /// Augmented estimate `ξ = [q̇; q; τ_F]`.
    pub xi: Vec<f64>,
    /// Covariance (row-major, ns × ns).
    pub p: Vec<f64>,
    f: Vec<f64>,
    tmp: Vec<f64>,
    k: Vec<f64>,
    s: Vec<f64>,
    pht: Vec<f64>,
    innov: Vec<f64>,
    x0: Vec<f64>,
    x1: Vec<f64>,
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    xs: Vec<f64>,
    tau_buf: Vec<f64>,
    col: Vec<f64>,
}

impl EkfModel {
    /// An EKF for `robot` with output matrix `c` (row-major `ny × 2N`),
    /// sampling time `ts` and tuning `tuning`.
    pub fn new(
        robot: &Model,
        c: &[f64],
        ny: usize,
        ts: f64,
        tuning: &EkfTuning,
    ) -> Result<EkfModel> {
        let n = robot.nv();
        let ns = 3 * n;
        if c.len() != ny * 2 * n {
            return Err(Error::Dimension {
                what: "EKF output matrix C".into(),
                expected: ny * 2 * n,
                got: c.len(),
            });
        }
        if tuning.q_state.len() != 2 * n
            || tuning.q_disturbance.len() != n
            || tuning.r.len() != ny
            || tuning.p0.len() != ns
        {
            return Err(Error::Invalid {
                what: "EKF tuning".into(),
                message: "covariance diagonals do not match the state/output sizes".into(),
            });
        }
        let mut cx = vec![0.0; ny * ns];
        for i in 0..ny {
            for j in 0..2 * n {
                cx[i * ns + j] = c[i * 2 * n + j];
            }
        }
        let mut q = tuning.q_state.clone();
        q.extend_from_slice(&tuning.q_disturbance);
        Ok(EkfModel {
            n,
            ns,
            ny,
            ts,
            substeps: 2,
            c: cx,
            q,
            r: tuning.r.clone(),
            p0: tuning.p0.clone(),
            robot: robot.clone(),
        })
    }
}

impl EkfData {
    /// A workspace for `model`, at ξ = 0 with the initial covariance.
    pub fn new(model: &EkfModel) -> EkfData {
        let (n, ns, ny) = (model.n, model.ns, model.ny);
        let mut d = EkfData {
            robot: Data::new(&model.robot),
            xi: vec![0.0; ns],
            p: vec![0.0; ns * ns],
            f: vec![0.0; ns * ns],
            tmp: vec![0.0; ns * ns],
            k: vec![0.0; ns * ny],
            s: vec![0.0; ny * ny],
            pht: vec![0.0; ns * ny],
            innov: vec![0.0; ny],
            x0: vec![0.0; ns],
            x1: vec![0.0; ns],
            k1: vec![0.0; 2 * n],
            k2: vec![0.0; 2 * n],
            k3: vec![0.0; 2 * n],
            k4: vec![0.0; 2 * n],
            xs: vec![0.0; 2 * n],
            tau_buf: vec![0.0; n],
            col: vec![0.0; ns],
        };
        ekf_reset(model, &mut d, &vec![0.0; 2 * n]);
        d
    }
}

/// Restarts the EKF at state estimate `x0 = [q̇; q]` with `τ̂_F = 0` and the
/// initial covariance.
pub fn ekf_reset(model: &EkfModel, data: &mut EkfData, x0: &[f64]) {
    let ns = model.ns;
    data.xi.fill(0.0);
    if x0.len() == 2 * model.n && all_finite(x0) {
        data.xi[..2 * model.n].copy_from_slice(x0);
    }
    data.p.fill(0.0);
    for i in 0..ns {
        data.p[i * ns + i] = model.p0[i];
    }
}

/// `ẋ = [q̈; q̇]` at `x = [q̇; q]` with total joint torque `tau`.
fn deriv(model: &EkfModel, robot: &mut Data, x: &[f64], tau: &[f64], out: &mut [f64]) -> bool {
    let n = model.n;
    match robot_urdf::forward_dynamics(&model.robot, robot, &x[n..2 * n], &x[..n], tau, None) {
        Ok(qdd) => {
            out[..n].copy_from_slice(qdd.as_slice());
            out[n..2 * n].copy_from_slice(&x[..n]);
            true
        }
        Err(_) => false,
    }
}

/// The discrete prediction map: `ξ⁺ = f(ξ, u)` (RK4 over Ts, τ_F constant).
fn predict_map(model: &EkfModel, d: &mut EkfData, xi_in_is_x0: bool, u: &[f64]) -> bool {
    let n = model.n;
    let src = if xi_in_is_x0 { &d.x0 } else { &d.xi };
    d.x1.copy_from_slice(src);
    for i in 0..n {
        d.tau_buf[i] = u[i] + d.x1[2 * n + i];
    }
    let h = model.ts / model.substeps as f64;
    for _ in 0..model.substeps {
        let nx = 2 * n;
        d.xs.copy_from_slice(&d.x1[..nx]);
        let EkfData {
            robot,
            xs,
            k1,
            k2,
            k3,
            k4,
            x1,
            tau_buf,
            ..
        } = d;
        if !deriv(model, robot, xs, tau_buf, k1) {
            return false;
        }
        for i in 0..nx {
            xs[i] = x1[i] + 0.5 * h * k1[i];
        }
        if !deriv(model, robot, xs, tau_buf, k2) {
            return false;
        }
        for i in 0..nx {
            xs[i] = x1[i] + 0.5 * h * k2[i];
        }
        if !deriv(model, robot, xs, tau_buf, k3) {
            return false;
        }
        for i in 0..nx {
            xs[i] = x1[i] + h * k3[i];
        }
        if !deriv(model, robot, xs, tau_buf, k4) {
            return false;
        }
        for i in 0..nx {
            x1[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    all_finite(&d.x1)
}

/// One EKF cycle at step k: predict from ξ(k−1|k−1) with the applied torque
/// `u_prev` = u(k−1), then update with `y(k)` (skipped, and `false`
/// returned, if `y` is not finite). Does not allocate. On a numerical
/// failure the estimate is held.
pub fn ekf_step(model: &EkfModel, data: &mut EkfData, y: &[f64], u_prev: &[f64]) -> bool {
    let (ns, ny) = (model.ns, model.ny);
    // Jacobian by forward differences around ξ.
    data.x0.copy_from_slice(&data.xi);
    if !predict_map(model, data, true, u_prev) {
        return false;
    }
    data.col.copy_from_slice(&data.x1);
    for j in 0..ns {
        let hstep = 1e-6 * data.xi[j].abs().max(1.0);
        data.x0.copy_from_slice(&data.xi);
        data.x0[j] += hstep;
        if !predict_map(model, data, true, u_prev) {
            return false;
        }
        for i in 0..ns {
            data.f[i * ns + j] = (data.x1[i] - data.col[i]) / hstep;
        }
    }
    data.xi.copy_from_slice(&data.col);
    // P = F P Fᵀ + Q
    crate::linalg::matmul(&mut data.tmp, &data.f, &data.p, ns, ns, ns);
    crate::linalg::matmul_bt(&mut data.p, &data.tmp, &data.f, ns, ns, ns);
    for i in 0..ns {
        data.p[i * ns + i] += model.q[i];
    }
    if y.len() != ny || !all_finite(y) {
        return false;
    }
    // S = C P Cᵀ + R, PCᵀ
    crate::linalg::matmul_bt(&mut data.pht, &data.p, &model.c, ns, ns, ny);
    crate::linalg::matmul(&mut data.s, &model.c, &data.pht, ny, ns, ny);
    for i in 0..ny {
        data.s[i * ny + i] += model.r[i];
    }
    if !cholesky(&mut data.s, ny) {
        return false;
    }
    // K = P Cᵀ S⁻¹ (row by row: S kᵢᵀ = (PCᵀ)ᵢᵀ)
    for i in 0..ns {
        let row = &mut data.k[i * ny..(i + 1) * ny];
        row.copy_from_slice(&data.pht[i * ny..(i + 1) * ny]);
        cholesky_solve(&data.s, ny, row);
    }
    // innovation
    for i in 0..ny {
        let mut s = y[i];
        for j in 0..ns {
            s -= model.c[i * ns + j] * data.xi[j];
        }
        data.innov[i] = s;
    }
    for i in 0..ns {
        let mut s = 0.0;
        for j in 0..ny {
            s += data.k[i * ny + j] * data.innov[j];
        }
        data.xi[i] += s;
    }
    // Joseph form: P = (I − K C) P (I − K C)ᵀ + K R Kᵀ
    for i in 0..ns {
        for j in 0..ns {
            let mut v = if i == j { 1.0 } else { 0.0 };
            for r in 0..ny {
                v -= data.k[i * ny + r] * model.c[r * ns + j];
            }
            data.f[i * ns + j] = v;
        }
    }
    crate::linalg::matmul(&mut data.tmp, &data.f, &data.p, ns, ns, ns);
    crate::linalg::matmul_bt(&mut data.p, &data.tmp, &data.f, ns, ns, ns);
    for i in 0..ns {
        for j in 0..ns {
            let mut v = 0.0;
            for r in 0..ny {
                v += data.k[i * ny + r] * model.r[r] * data.k[j * ny + r];
            }
            data.p[i * ns + j] += v;
        }
    }
    // symmetrise
    for i in 0..ns {
        for j in 0..i {
            let v = 0.5 * (data.p[i * ns + j] + data.p[j * ns + i]);
            data.p[i * ns + j] = v;
            data.p[j * ns + i] = v;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The register mapping by hand: one tick = 2π/4096 rad, one PWM unit =
    /// 6/1023 N·m, K_p = P/8 (PWM per tick), K_d = 4D/1000 (PWM per tick/s).
    #[test]
    fn mx64_register_scales() {
        let (p, d) = mx64_scales(6.0);
        let tick = 2.0 * std::f64::consts::PI / 4096.0;
        let pwm = 6.0 / 1023.0;
        assert!((p - pwm / tick / 8.0).abs() < 1e-12);
        assert!((d - pwm / tick * 0.004).abs() < 1e-12);
        assert!((p - 0.47793).abs() < 1e-4 && (d - 0.015294).abs() < 1e-5);
    }
}
