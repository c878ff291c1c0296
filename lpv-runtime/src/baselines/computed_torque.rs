//! The computed-torque baseline (`computed-torque`).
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

#![allow(clippy::needless_range_loop)] // index loops over small dense arrays read like the maths

use super::pd::saturate;
use crate::error::{Error, Result};
use crate::linalg::all_finite;
use crate::StepFlags;
#[cfg(feature = "design")]
use lpv_model::design::ComputedTorqueBaseline;
#[cfg(feature = "design")]
use lpv_model::Design;
use robot_urdf::{Data, Model};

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
