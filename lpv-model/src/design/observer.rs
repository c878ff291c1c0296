//! `[observer]`: the RUIO synthesis settings and the sensor noise.

use super::model::{ModelSection, StateRef};
use super::raw::{RawFormulation, RawObserver, RawUnknownInput};
use super::spans::Ctx;
use crate::error::Result;
use crate::units::Dimension;

/// `[observer] formulation`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObserverFormulation {
    /// `"per_vertex"`: one E_n per vertex, interpolated with μ (docs/paper-readings.md reading).
    PerVertex,
    /// `"single_e"`: one E for all vertices (Eq. 16b as printed).
    SingleE,
}

/// `[observer] unknown_input`: which joint torques the RUIO decouples, i.e.
/// which columns of `B_n` form its unknown-input matrix `R_n` (Eq. 15).
///
/// Exact decoupling of the torque of a joint whose velocity is not measured
/// (the TIAGo pan: only `q₁` is measured) makes the observer differentiate
/// that joint's position twice over one sample: every decoupling `E` leaves
/// the ZOH sampling zero of that channel (`z ≈ −1`) in the error dynamics,
/// outside every right-half-plane disc, and the LMI can only move it through
/// weak model couplings with very large gains (measured in the README).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnknownInput {
    /// `"all"`: `R_n = B_n`, every joint torque (the paper's choice, Sec. 4).
    All,
    /// `"measured_velocity"` (default): the torques of the joints whose
    /// velocity is measured. The other torques reach the estimate as
    /// unmodelled inputs (weighted by `Q_o`), and the disturbance observer
    /// (Eq. 13) still recovers them from consecutive estimates. Equals `All`
    /// when every velocity is measured.
    MeasuredVelocity,
}

/// A disc of the discrete complex plane, centre on the real axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscRegion {
    /// Centre σ (real).
    pub center: f64,
    /// Radius ρ.
    pub radius: f64,
}

/// `[observer]`: RUIO synthesis settings (issue 5) and sensor noise (issue 6).
#[derive(Debug, Clone)]
pub struct ObserverSection {
    /// `sigma_p`: position sensor noise std, rad (Sec. 6.1: 1e-4).
    pub sigma_p: f64,
    /// `sigma_v`: velocity sensor noise std, rad/s (Sec. 6.1: 3e-4).
    pub sigma_v: f64,
    /// R_o diagonal, one per measured output (Table 4: diag(3², 1², 1²)·1e-8).
    /// `r_o` if given, else σ² of each measured output's sensor.
    pub r_o: Vec<f64>,
    /// Q_o diagonal, one per state (not printed in the paper). `q_o` if given,
    /// else `[process_noise_qd²…, process_noise_q²…]`.
    pub q_o: Vec<f64>,
    /// `polya_r`: Polya degree r of Eq. (21) (paper: 5).
    pub polya_r: usize,
    /// `formulation`.
    pub formulation: ObserverFormulation,
    /// `unknown_input` (default `"measured_velocity"`).
    pub unknown_input: UnknownInput,
    /// `speed_factor`: the observer's disc edge is this many times faster than
    /// the fastest controller pole (Sec. 6.1: 10).
    pub speed_factor: f64,
    /// `region`: an explicit observer disc, overriding the one derived from
    /// `speed_factor` (Table 3 prints σ_o = 0.2990, ρ_o = 0.2890).
    pub region: Option<DiscRegion>,
}

/// Builds `[observer]` for the outputs of `model_section`.
pub(super) fn build(
    ctx: &Ctx<'_>,
    ro: &RawObserver,
    model_section: &ModelSection,
    joints: &[String],
) -> Result<ObserverSection> {
    let n = joints.len();
    let sigma_p = ctx.qty(&ro.sigma_p, "observer.sigma_p", Dimension::Angle)?;
    let sigma_v = ctx.qty(&ro.sigma_v, "observer.sigma_v", Dimension::AngularVelocity)?;
    ctx.positive(&[sigma_p], "observer.sigma_p")?;
    ctx.positive(&[sigma_v], "observer.sigma_v")?;
    let ny = model_section.measured.len();
    let r_o = match &ro.r_o {
        Some(v) => {
            let v = ctx.numbers(v, "observer.r_o", ny, "one variance per measured output")?;
            ctx.positive(&v, "observer.r_o")?;
            v
        }
        None => model_section
            .measured
            .iter()
            .map(|s| match s {
                StateRef::Velocity(_) => sigma_v * sigma_v,
                StateRef::Position(_) => sigma_p * sigma_p,
            })
            .collect(),
    };
    let q_o = match (&ro.q_o, &ro.process_noise_qd, &ro.process_noise_q) {
        (Some(v), None, None) => {
            let v = ctx.numbers(v, "observer.q_o", 2 * n, "one variance per state [qd; q]")?;
            ctx.positive(&v, "observer.q_o")?;
            v
        }
        (None, Some(pv), Some(pp)) => {
            let v = ctx.per_joint(
                pv,
                "observer.process_noise_qd",
                Dimension::AngularVelocity,
                joints,
            )?;
            let p = ctx.per_joint(pp, "observer.process_noise_q", Dimension::Angle, joints)?;
            ctx.positive(&v, "observer.process_noise_qd")?;
            ctx.positive(&p, "observer.process_noise_q")?;
            v.iter().chain(&p).map(|s| s * s).collect()
        }
        (Some(_), _, _) => {
            return Err(ctx.err(
                "observer.q_o",
                "give either `q_o` or both `process_noise_qd` and `process_noise_q`, not both",
            ))
        }
        (None, None, _) => {
            return Err(ctx.err(
                "observer.process_noise_qd",
                "missing key (required unless `q_o` is given)",
            ))
        }
        (None, _, None) => {
            return Err(ctx.err(
                "observer.process_noise_q",
                "missing key (required unless `q_o` is given)",
            ))
        }
    };
    if ro.polya_r < 2 {
        return Err(ctx.err(
            "observer.polya_r",
            format!("Polya degree must be at least 2, got {}", ro.polya_r),
        ));
    }
    if !(ro.speed_factor > 0.0 && ro.speed_factor.is_finite()) {
        return Err(ctx.err(
            "observer.speed_factor",
            format!("must be positive, got {}", ro.speed_factor),
        ));
    }
    let region = match &ro.region {
        None => None,
        Some(r) => {
            if !(r.radius > 0.0 && r.center.abs() + r.radius <= 1.0) {
                return Err(ctx.err(
                    "observer.region",
                    format!("disc centre {} radius {} must have a positive radius and lie inside the unit circle", r.center, r.radius),
                ));
            }
            Some(DiscRegion {
                center: r.center,
                radius: r.radius,
            })
        }
    };
    Ok(ObserverSection {
        sigma_p,
        sigma_v,
        r_o,
        q_o,
        polya_r: ro.polya_r,
        formulation: match ro.formulation {
            RawFormulation::PerVertex => ObserverFormulation::PerVertex,
            RawFormulation::SingleE => ObserverFormulation::SingleE,
        },
        unknown_input: match ro.unknown_input {
            Some(RawUnknownInput::All) => UnknownInput::All,
            Some(RawUnknownInput::MeasuredVelocity) | None => UnknownInput::MeasuredVelocity,
        },
        speed_factor: ro.speed_factor,
        region,
    })
}
