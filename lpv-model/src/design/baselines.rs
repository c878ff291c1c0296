//! `[baselines]`: the comparison controllers' tuning (PD, EKF, computed torque).

use super::raw::{PerJoint, RawBaselines};
use super::spans::Ctx;
use crate::error::Result;
use crate::units::Dimension;

/// `[baselines.pd]`: the servo's joint-independent PD (Table 7).
#[derive(Debug, Clone, PartialEq)]
pub struct PdBaseline {
    /// `p_register`: proportional gain register values per joint (Table 7: 1, 5).
    pub p_register: Vec<f64>,
    /// `d_register`: derivative gain register values per joint (Table 7: 32, 34).
    pub d_register: Vec<f64>,
    /// `p_scale`: N·m/rad per P register unit; `None` until the closed-loop
    /// issue decides the mapping. K_p = p_scale · p_register.
    pub p_scale: Option<f64>,
    /// `d_scale`: N·m·s/rad per D register unit; `None` until decided.
    pub d_scale: Option<f64>,
}

/// `[baselines.ekf]`: EKF variation tuning (Sec. 6.2.2). Every key optional;
/// `None` leaves the choice to the closed-loop issue's documented default.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EkfBaseline {
    /// `disturbance_noise`: std of the per-step random walk of τ_F, N·m, per joint.
    pub disturbance_noise: Option<Vec<f64>>,
    /// `initial_disturbance_std`: initial std of τ̂_F, N·m, per joint.
    pub initial_disturbance_std: Option<Vec<f64>>,
    /// `process_noise_qd`: per-step velocity process noise std, rad/s (default: observer's).
    pub process_noise_qd: Option<Vec<f64>>,
    /// `process_noise_q`: per-step position process noise std, rad (default: observer's).
    pub process_noise_q: Option<Vec<f64>>,
}

/// `[baselines.computed_torque]`: the computed-torque baseline, a PD on the
/// URDF model's inverse dynamics (`lpv_runtime::baselines`). Every key is
/// optional; absent keys take the defaults below, which are also what a
/// design without the section gets.
#[derive(Debug, Clone, PartialEq)]
pub struct ComputedTorqueBaseline {
    /// `bandwidth`: natural frequency `f_n` of each joint's error dynamics
    /// `ë + 2ζω_n ė + ω_n² e = 0`, Hz (`ω_n = 2π f_n`), per joint. Default
    /// [`ComputedTorqueBaseline::DEFAULT_BANDWIDTH_HZ`].
    pub bandwidth_hz: Vec<f64>,
    /// `damping`: damping ratio ζ of that error dynamics, per joint (1 =
    /// critically damped, the default).
    pub damping: Vec<f64>,
    /// `velocity_cutoff`: cut-off frequency, Hz, of the first-order filter on
    /// the backward difference of the measured position, for the joints
    /// whose velocity is not measured. Default
    /// [`ComputedTorqueBaseline::DEFAULT_VELOCITY_CUTOFF_HZ`].
    pub velocity_cutoff_hz: f64,
}

impl ComputedTorqueBaseline {
    /// Default bandwidth, Hz: 2 Hz, i.e. `ω_n Ts ≈ 0.13` at the paper's 10 ms.
    pub const DEFAULT_BANDWIDTH_HZ: f64 = 2.0;
    /// Default damping ratio: critically damped.
    pub const DEFAULT_DAMPING: f64 = 1.0;
    /// Default velocity-filter cut-off, Hz.
    pub const DEFAULT_VELOCITY_CUTOFF_HZ: f64 = 10.0;

    /// The defaults for `n` joints.
    pub fn defaults(n: usize) -> ComputedTorqueBaseline {
        ComputedTorqueBaseline {
            bandwidth_hz: vec![Self::DEFAULT_BANDWIDTH_HZ; n],
            damping: vec![Self::DEFAULT_DAMPING; n],
            velocity_cutoff_hz: Self::DEFAULT_VELOCITY_CUTOFF_HZ,
        }
    }
}

/// `[baselines]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BaselinesSection {
    /// `[baselines.pd]`.
    pub pd: Option<PdBaseline>,
    /// `[baselines.ekf]`.
    pub ekf: Option<EkfBaseline>,
    /// `[baselines.computed_torque]` (`None`: the section is absent, the
    /// defaults of [`ComputedTorqueBaseline::defaults`] apply).
    pub computed_torque: Option<ComputedTorqueBaseline>,
}

/// Builds `[baselines]` (absent: every baseline at its defaults).
pub(super) fn build(
    ctx: &Ctx<'_>,
    rb: Option<&RawBaselines>,
    joints: &[String],
) -> Result<BaselinesSection> {
    let n = joints.len();
    let mut baselines = BaselinesSection::default();
    if let Some(rb) = rb {
        if let Some(pd) = &rb.pd {
            let p = ctx.numbers(
                &pd.p_register,
                "baselines.pd.p_register",
                n,
                "one register value per joint",
            )?;
            let d = ctx.numbers(
                &pd.d_register,
                "baselines.pd.d_register",
                n,
                "one register value per joint",
            )?;
            ctx.nonneg(&p, "baselines.pd.p_register")?;
            ctx.nonneg(&d, "baselines.pd.d_register")?;
            let p_scale = pd
                .p_scale
                .as_ref()
                .map(|q| ctx.qty(q, "baselines.pd.p_scale", Dimension::Stiffness))
                .transpose()?;
            let d_scale = pd
                .d_scale
                .as_ref()
                .map(|q| ctx.qty(q, "baselines.pd.d_scale", Dimension::Damping))
                .transpose()?;
            baselines.pd = Some(PdBaseline {
                p_register: p,
                d_register: d,
                p_scale,
                d_scale,
            });
        }
        if let Some(ekf) = &rb.ekf {
            let pj =
                |r: &Option<PerJoint>, key: &str, dim: Dimension| -> Result<Option<Vec<f64>>> {
                    r.as_ref()
                        .map(|r| {
                            let v = ctx.per_joint(r, key, dim, joints)?;
                            ctx.nonneg(&v, key)?;
                            Ok(v)
                        })
                        .transpose()
                };
            baselines.ekf = Some(EkfBaseline {
                disturbance_noise: pj(
                    &ekf.disturbance_noise,
                    "baselines.ekf.disturbance_noise",
                    Dimension::Torque,
                )?,
                initial_disturbance_std: pj(
                    &ekf.initial_disturbance_std,
                    "baselines.ekf.initial_disturbance_std",
                    Dimension::Torque,
                )?,
                process_noise_qd: pj(
                    &ekf.process_noise_qd,
                    "baselines.ekf.process_noise_qd",
                    Dimension::AngularVelocity,
                )?,
                process_noise_q: pj(
                    &ekf.process_noise_q,
                    "baselines.ekf.process_noise_q",
                    Dimension::Angle,
                )?,
            });
        }
        if let Some(ct) = &rb.computed_torque {
            let mut c = ComputedTorqueBaseline::defaults(n);
            if let Some(r) = &ct.bandwidth {
                let key = "baselines.computed_torque.bandwidth";
                c.bandwidth_hz = ctx.per_joint(r, key, Dimension::Frequency, joints)?;
                ctx.positive(&c.bandwidth_hz, key)?;
            }
            if let Some(r) = &ct.damping {
                let key = "baselines.computed_torque.damping";
                c.damping = ctx.per_joint(r, key, Dimension::Dimensionless, joints)?;
                ctx.positive(&c.damping, key)?;
            }
            if let Some(r) = &ct.velocity_cutoff {
                let key = "baselines.computed_torque.velocity_cutoff";
                let f = ctx.qty(r, key, Dimension::Frequency)?;
                if f.is_nan() || f <= 0.0 {
                    return Err(ctx.err(key, format!("must be positive, got {f}")));
                }
                c.velocity_cutoff_hz = f;
            }
            baselines.computed_torque = Some(c);
        }
    }
    Ok(baselines)
}
