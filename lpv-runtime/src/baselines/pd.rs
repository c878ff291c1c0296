//! The servo's joint PD of the paper (Sec. 6.2) and the PD with gravity
//! compensation (`pd-g`), the saturation of Eq. (29) they share, and the
//! sampled PD loop's spectral radius.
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

#![allow(clippy::needless_range_loop)] // index loops over small dense arrays read like the maths

#[cfg(feature = "design")]
use crate::error::{Error, Result};
use crate::linalg::all_finite;
use crate::StepFlags;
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
