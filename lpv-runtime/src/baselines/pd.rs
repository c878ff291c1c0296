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
//! # Under a loop delay ([`PdGains::for_delay`])
//!
//! When the PD runs in a control loop whose torque reaches the motor `d`
//! periods after the measurement (`[model] delay`, `crate::delay`), its
//! velocity loop `M_ii q̈_i = −K_d,i q̇_i` crosses over at
//! `ω_c,i = K_d,i / M_ii` and the delay plus the zero-order hold's half
//! period cost it `ω_c,i (d + ½) Ts` of phase out of its 90° of margin. The
//! delay-aware PD caps that phase at [`DELAY_PHASE_BUDGET_DEG`]:
//! `K_d,i(d) = min(K_d,i, φ M_ii,min / ((d + ½) Ts))`, with `M_ii,min` the
//! smallest diagonal inertia over sampled poses of the joint box
//! ([`min_diagonal_inertia`]: the fastest crossover); `K_p` is unchanged and
//! `d = 0` returns the gains untouched. For the TIAGo head (Table 7's
//! registers, `M₁₁` 0.0057–0.0089 kg·m², `M₂₂` 0.0066 kg·m²) the cap leaves
//! `d = 1` as it is and scales `K_d` by 0.61 (pan) and 0.66 (tilt) at
//! `d = 2`, where the unchanged PD's loop is unstable (docs/delay.md, "PD +
//! AC under delay"). The compensation PD + AC adds predicts the disturbance
//! estimate over the delay ([`crate::baselines::DisturbancePrediction`]).
//!

#![allow(clippy::needless_range_loop)] // index loops over small dense arrays read like the maths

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

/// The phase, degrees, a loop delay may cost the PD's velocity loop at its
/// crossover ([`PdGains::for_delay`]): 75°, leaving 15° of margin, about
/// what Table 7's pan gains spend at one period on the head's lightest pose
/// (74°: `ω_c = K_d/M₁₁ ≈ 87 rad/s` over `(1 + ½) · 10 ms`). Measured on
/// the head (docs/delay.md): 60° costs at one period and 90° does not bound
/// two. For the sampled velocity loop `v(k+1) = v(k) − a v(k−d)`,
/// `a = Ts K_d / M`, the cap is `a ≤ φ / (d + ½)`, inside its stability
/// bound `2 sin(π / (4d + 2))` for every `d`.
pub const DELAY_PHASE_BUDGET_DEG: f64 = 75.0;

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

    /// The gains for a loop delay of `delay` periods of `ts` seconds (module
    /// docs, "Under a loop delay"): `K_d,i` capped at
    /// `φ M_ii,min / ((d + ½) Ts)`, φ = [`DELAY_PHASE_BUDGET_DEG`], with
    /// `m_min[i]` the smallest diagonal inertia `M_ii` (kg·m²) of the joint
    /// ([`min_diagonal_inertia`]); `K_p`, the limits and the registers
    /// unchanged. `delay = 0` returns the gains as they are (bit for bit).
    /// Errors if `m_min` has the wrong length, or `ts` or an entry of
    /// `m_min` is not positive and finite.
    pub fn for_delay(&self, delay: usize, ts: f64, m_min: &[f64]) -> Result<PdGains> {
        let mut out = self.clone();
        if delay == 0 {
            return Ok(out);
        }
        if m_min.len() != self.kd.len() {
            return Err(Error::Dimension {
                what: "PD under delay: smallest inertia per joint".into(),
                expected: self.kd.len(),
                got: m_min.len(),
            });
        }
        if !(ts.is_finite() && ts > 0.0) {
            return Err(Error::Invalid {
                what: "PD under delay".into(),
                message: format!("sampling period Ts = {ts} s is not positive"),
            });
        }
        let phase = DELAY_PHASE_BUDGET_DEG.to_radians();
        let lag = (delay as f64 + 0.5) * ts;
        for (i, (kd, &m)) in out.kd.iter_mut().zip(m_min).enumerate() {
            if !(m.is_finite() && m > 0.0) {
                return Err(Error::Invalid {
                    what: "PD under delay".into(),
                    message: format!(
                        "joint {}: smallest inertia M_ii = {m} kg·m² is not positive",
                        i + 1
                    ),
                });
            }
            *kd = kd.min(phase * m / lag);
        }
        Ok(out)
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

/// The smallest diagonal entry `M_ii(q)` of the mass matrix, per joint
/// (kg·m²), over sampled poses of the joint box `[q_min, q_max]` (rad): its
/// centre, each joint at either bound with the others at the centre, and,
/// for up to 8 joints, every corner. The PD's velocity loop crosses over
/// fastest where `M_ii` is smallest ([`PdGains::for_delay`]). Errors if the
/// bounds do not match the robot's joints or the mass matrix cannot be
/// evaluated.
pub fn min_diagonal_inertia(robot: &Model, q_min: &[f64], q_max: &[f64]) -> Result<Vec<f64>> {
    let n = robot.nv();
    if q_min.len() != n || q_max.len() != n {
        return Err(Error::Dimension {
            what: "joint box (q_min, q_max) vs the robot's joints".into(),
            expected: n,
            got: q_min.len().min(q_max.len()),
        });
    }
    let centre: Vec<f64> = q_min
        .iter()
        .zip(q_max)
        .map(|(a, b)| 0.5 * (a + b))
        .collect();
    let mut poses = vec![centre.clone()];
    for i in 0..n {
        for bound in [q_min[i], q_max[i]] {
            let mut q = centre.clone();
            q[i] = bound;
            poses.push(q);
        }
    }
    if n <= 8 {
        for corner in 0..(1usize << n) {
            poses.push(
                (0..n)
                    .map(|i| {
                        if corner >> i & 1 == 1 {
                            q_max[i]
                        } else {
                            q_min[i]
                        }
                    })
                    .collect(),
            );
        }
    }
    let mut data = Data::new(robot);
    let mut m_min = vec![f64::INFINITY; n];
    for q in &poses {
        let m = robot_urdf::crba(robot, &mut data, q).map_err(|e| Error::Invalid {
            what: "mass matrix".into(),
            message: format!("at q = {q:?} rad: {e}"),
        })?;
        for (i, v) in m_min.iter_mut().enumerate() {
            *v = v.min(m[(i, i)]);
        }
    }
    Ok(m_min)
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

    fn gains() -> PdGains {
        PdGains {
            kp: vec![0.478, 2.39],
            kd: vec![0.489, 0.520],
            u_max: vec![6.0, 6.0],
            registers: vec![(1.0, 32.0), (5.0, 34.0)],
        }
    }

    /// The delay cap by hand: φ M / ((d + ½) Ts) with φ = 75°; without
    /// delay the gains come back bit for bit, whatever the inertia.
    #[test]
    fn delay_caps_the_derivative_gain_by_the_phase_budget() {
        let g = gains();
        assert_eq!(g.for_delay(0, 0.01, &[1e-9, 1e-9]).unwrap(), g);
        let m = [0.005650652, 0.006591674];
        let phi = 75.0f64.to_radians();
        let one = g.for_delay(1, 0.01, &m).unwrap();
        // At one period the caps (0.4931, 0.5753) are above Table 7's K_d.
        assert_eq!(one, g);
        let two = g.for_delay(2, 0.01, &m).unwrap();
        for i in 0..2 {
            let cap = phi * m[i] / (2.5 * 0.01);
            assert!((two.kd[i] - cap).abs() < 1e-15, "{} vs {cap}", two.kd[i]);
            assert!(two.kd[i] < g.kd[i]);
        }
        assert_eq!(
            (&two.kp, &two.u_max, &two.registers),
            (&g.kp, &g.u_max, &g.registers)
        );
        assert!((two.kd[0] / g.kd[0] - 0.605).abs() < 1e-3);
        assert!((two.kd[1] / g.kd[1] - 0.664).abs() < 1e-3);
    }

    /// The capped sampled velocity loop `z^{d+1} − z^d + a` is stable:
    /// `a = Ts K_d / M ≤ φ / (d + ½)` lies below the bound
    /// `2 sin(π / (4d + 2))` of that delay equation, and its companion has a spectral
    /// radius below 1 (a single joint of inertia `M`, `K_p = 0`).
    #[test]
    fn delay_cap_keeps_the_sampled_velocity_loop_stable() {
        let (m, ts) = (0.005, 0.01);
        let g = PdGains {
            kp: vec![0.0],
            kd: vec![10.0],
            u_max: vec![6.0],
            registers: vec![(0.0, 0.0)],
        };
        for d in 1..=20usize {
            let capped = g.for_delay(d, ts, &[m]).unwrap();
            let a = ts * capped.kd[0] / m;
            let bound = 2.0 * (std::f64::consts::PI / (4 * d + 2) as f64).sin();
            assert!(a < bound, "d = {d}: a = {a}, bound {bound}");
            // Companion matrix of z^{d+1} − z^d + a.
            let mut c = DMatrix::<f64>::zeros(d + 1, d + 1);
            c[(0, 0)] = 1.0;
            c[(0, d)] = -a;
            for i in 1..=d {
                c[(i, i - 1)] = 1.0;
            }
            let rho = crate::eig::spectral_radius(&c);
            assert!(rho < 1.0, "d = {d}: a = {a}, radius {rho}");
            // The uncapped a = 20 breaks every d.
            c[(0, d)] = -ts * g.kd[0] / m;
            assert!(crate::eig::spectral_radius(&c) > 1.0, "d = {d}");
        }
    }

    #[test]
    fn delay_cap_rejects_bad_input() {
        let g = gains();
        assert!(matches!(
            g.for_delay(1, 0.01, &[0.005]),
            Err(Error::Dimension {
                expected: 2,
                got: 1,
                ..
            })
        ));
        let e = g.for_delay(1, 0.01, &[0.005, 0.0]).unwrap_err().to_string();
        assert!(e.contains("joint 2"), "{e}");
        let e = g
            .for_delay(1, f64::NAN, &[0.005, 0.005])
            .unwrap_err()
            .to_string();
        assert!(e.contains("Ts"), "{e}");
    }
}
