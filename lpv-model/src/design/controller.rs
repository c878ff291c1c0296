//! `[controller]`: the shifting LQR synthesis settings and the static
//! comparison controllers.

use super::model::{ModelSection, StateRef};
use super::raw::{RawController, RawCoordinates, RawLyapunov};
use super::spans::Ctx;
use super::{Feedforward, InputScheme};
use crate::error::Result;
use crate::units::Dimension;
use std::collections::BTreeMap;

/// One static (non-shifting) comparison controller (Sec. 6.2.3).
#[derive(Debug, Clone, PartialEq)]
pub struct StaticController {
    /// `settling_time`: [fastest, slowest] settling time, s.
    pub settling_time: [f64; 2],
    /// `polya_r`: Polya degree (default: the controller's).
    pub polya_r: usize,
}

/// `[controller] coordinates`: the coordinates the controller LMIs are
/// written in. Both give the same γ_c and gains up to the solver's accuracy
/// and its strictness margin (the change of coordinates is exact); they
/// differ in conditioning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerCoordinates {
    /// `"plant"` (default): `x = [q̇; q]` in rad/s and rad, torques in N·m,
    /// with a cost scaling only (the TIAGo head's Table 3 values).
    Plant,
    /// `"balanced"`: diagonal state scaling from the Riccati solution of the
    /// averaged plant and Bryson-normalised torques (`R̃ = I`); for arms
    /// whose joints differ by orders of magnitude in inertia and torque
    /// limit (a 6-DoF arm's shoulder against its wrist).
    Balanced,
}

/// `[controller] lyapunov`: the Lyapunov function the shifting controller
/// is certified with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerLyapunov {
    /// `"common"` (default): one `Y` for every shifting vertex, Eqs. (32)–(34)
    /// as the paper writes them (`V = xᵀ Y⁻¹ x`).
    Common,
    /// `"vertex"`: one `S_i` per shifting vertex and a common slack `G`,
    /// `K_i = W_i G⁻¹` (the extended LMIs of de Oliveira–Bernussou–Geromel;
    /// `V = xᵀ S(ψ)⁻¹ x`, certified for arbitrarily fast ψ). Per-joint
    /// shifting of the inertia-normalised input only; with `shifting =
    /// false` (one region, one vertex) it is the common form.
    Vertex,
}

/// `[controller]`: shifting LQR synthesis settings (issue 5).
#[derive(Debug, Clone)]
pub struct ControllerSection {
    /// `delta_q`: Bryson weights Δ_Qc, one per state (Table 4: 0.99, 0.99, 0.01, 0.01).
    pub delta_q: Vec<f64>,
    /// `d_q`: maximum admissible state values D̄ (first N rad/s, then N rad);
    /// Q_c = Δ_Qc / D̄² (Eq. 26). Default: `max(|qd_min|, |qd_max|)` and
    /// `max(|q_min|, |q_max|)`. Table 4: 3, 3, 1.31, 1.05.
    pub d_q: Vec<f64>,
    /// `delta_r`: Bryson weights Δ_Rc, one per joint (Table 4: 0.9, 0.9).
    pub delta_r: Vec<f64>,
    /// `d_r`: maximum admissible inputs D̄_Rc of Eq. (26). With `input =
    /// "torque"`: torques, N·m (default `tau_max`; Table 4: 6). With `input =
    /// "inertia_normalised"`: accelerations, rad/s² (default
    /// `τ_max,i / max_box M_ii`, the acceleration the full torque gives joint
    /// i alone at its heaviest configuration of the box).
    pub d_r: Vec<f64>,
    /// `settling_time`: [fastest, slowest] closed-loop settling time, s (Sec. 6.1: [0.5, 20]).
    pub settling_time: [f64; 2],
    /// `kappa`: settling band κ as a fraction (2 % = 0.02).
    pub kappa: f64,
    /// `overlap_p`: region overlap p of Eq. (31) (paper: −1.3).
    pub overlap_p: f64,
    /// `polya_r`: Polya degree r of Eq. (34) (paper: 3).
    pub polya_r: usize,
    /// `shifting`: use the shifting parameters Ψ (Eq. 28).
    pub shifting: bool,
    /// `coordinates`: the coordinates the controller LMIs are solved in
    /// (default `"plant"`).
    pub coordinates: ControllerCoordinates,
    /// `feedforward`: what the law adds to Eq. (24)'s `u = −K x̂ + S q_r`
    /// (default `"none"`, the paper's law).
    pub feedforward: Feedforward,
    /// `lyapunov`: the Lyapunov function of the shifting controller's
    /// certificate (default `"common"`).
    pub lyapunov: ControllerLyapunov,
    /// `[controller.static.NAME]`: static comparison controllers (Sec. 6.2.3).
    pub statics: BTreeMap<String, StaticController>,
}

impl ControllerSection {
    /// Diagonal of Q_c = Δ_Qc · diag(1/D̄²) (Eq. 26, Table 4).
    pub fn q_c(&self) -> Vec<f64> {
        weight_diagonal(&self.delta_q, &self.d_q)
    }
    /// Diagonal of R_c = Δ_Rc · diag(1/D̄²) (Eq. 26, Table 4).
    pub fn r_c(&self) -> Vec<f64> {
        weight_diagonal(&self.delta_r, &self.d_r)
    }
}

/// Eq. (26): the diagonal `Δ_i / D̄_i²` of a weight scaled by the largest
/// admissible values `D̄`.
fn weight_diagonal(delta: &[f64], d_max: &[f64]) -> Vec<f64> {
    delta.iter().zip(d_max).map(|(d, m)| d / (m * m)).collect()
}

/// Builds `[controller]` for the box and input of `model_section`.
pub(super) fn build(
    ctx: &Ctx<'_>,
    rc: &RawController,
    model_section: &ModelSection,
    joints: &[String],
) -> Result<ControllerSection> {
    let n = joints.len();
    let input = model_section.input;
    let delta_q = ctx.numbers(
        &rc.delta_q,
        "controller.delta_q",
        2 * n,
        "one weight per state [qd; q]",
    )?;
    ctx.nonneg(&delta_q, "controller.delta_q")?;
    let d_q = match &rc.d_q {
        Some(v) => {
            let dims: Vec<Dimension> = (0..2 * n)
                .map(|i| {
                    if i < n {
                        Dimension::AngularVelocity
                    } else {
                        Dimension::Angle
                    }
                })
                .collect();
            ctx.qty_list(v, "controller.d_q", &dims)?
        }
        None => {
            let m = &model_section;
            (0..n)
                .map(|i| m.qd_min[i].abs().max(m.qd_max[i].abs()))
                .chain((0..n).map(|i| m.q_min[i].abs().max(m.q_max[i].abs())))
                .collect()
        }
    };
    ctx.positive(&d_q, "controller.d_q")?;
    let delta_r = ctx.numbers(&rc.delta_r, "controller.delta_r", n, "one weight per joint")?;
    ctx.positive(&delta_r, "controller.delta_r")?;
    let d_r = match (&rc.d_r, input) {
        (Some(r), InputScheme::Torque) => {
            ctx.per_joint(r, "controller.d_r", Dimension::Torque, joints)?
        }
        (Some(r), InputScheme::InertiaNormalised) => {
            ctx.per_joint(r, "controller.d_r", Dimension::AngularAcceleration, joints)?
        }
        (None, InputScheme::Torque) => model_section.tau_max.clone(),
        // The admissible acceleration of joint i: its torque limit over
        // its largest inertia over the box (the acceleration a full
        // torque gives the joint alone at its heaviest configuration).
        (None, InputScheme::InertiaNormalised) => model_section
            .tau_max
            .iter()
            .zip(&model_section.inertia_max)
            .map(|(t, m)| t / m)
            .collect(),
    };
    ctx.positive(&d_r, "controller.d_r")?;
    let settling_time = ctx.settling(&rc.settling_time, "controller.settling_time")?;
    let kappa = ctx.qty(&rc.kappa, "controller.kappa", Dimension::Dimensionless)?;
    if !(kappa > 0.0 && kappa < 1.0) {
        return Err(ctx.err(
            "controller.kappa",
            format!("settling band must be in (0, 1) (e.g. \"2 %\"), got {kappa}"),
        ));
    }
    if !rc.overlap_p.is_finite() {
        return Err(ctx.err("controller.overlap_p", "must be a finite number"));
    }
    if rc.polya_r < 2 {
        return Err(ctx.err(
            "controller.polya_r",
            format!("Polya degree must be at least 2, got {}", rc.polya_r),
        ));
    }
    let mut statics = BTreeMap::new();
    for (name, s) in &rc.statics {
        let key = format!("controller.static.{name}");
        let st = ctx.settling(&s.settling_time, &format!("{key}.settling_time"))?;
        let r = s.polya_r.unwrap_or(rc.polya_r);
        if r < 2 {
            return Err(ctx.err(
                format!("{key}.polya_r"),
                format!("Polya degree must be at least 2, got {r}"),
            ));
        }
        statics.insert(
            name.clone(),
            StaticController {
                settling_time: st,
                polya_r: r,
            },
        );
    }
    Ok(ControllerSection {
        delta_q,
        d_q,
        delta_r,
        d_r,
        settling_time,
        kappa,
        overlap_p: rc.overlap_p,
        polya_r: rc.polya_r,
        shifting: rc.shifting,
        coordinates: match rc.coordinates {
            Some(RawCoordinates::Balanced) => ControllerCoordinates::Balanced,
            Some(RawCoordinates::Plant) | None => ControllerCoordinates::Plant,
        },
        feedforward: {
            let ff = rc.feedforward.unwrap_or_default();
            if ff == Feedforward::Trajectory {
                if input != InputScheme::InertiaNormalised {
                    return Err(ctx.err(
                        "controller.feedforward",
                        "\"trajectory\" needs `model.input = \"inertia_normalised\"` (its acceleration feedforward is in the model's input units)",
                    ));
                }
                if model_section
                    .regulated
                    .iter()
                    .any(|r| matches!(r, StateRef::Velocity(_)))
                {
                    return Err(ctx.err(
                        "controller.feedforward",
                        "\"trajectory\" needs every regulated output to be a joint position (q1..qN)",
                    ));
                }
            }
            ff
        },
        lyapunov: match rc.lyapunov {
            Some(RawLyapunov::Vertex) => {
                if input != InputScheme::InertiaNormalised {
                    return Err(ctx.err(
                        "controller.lyapunov",
                        "\"vertex\" needs `model.input = \"inertia_normalised\"` (it certifies the per-joint shifting blocks)",
                    ));
                }
                ControllerLyapunov::Vertex
            }
            Some(RawLyapunov::Common) | None => ControllerLyapunov::Common,
        },
        statics,
    })
}
