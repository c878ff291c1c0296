//! `[model]`: sampling time, loop delay, state box, torque limits, outputs
//! and the input scheme.

use super::raw::RawModel;
use super::robot::RobotSection;
use super::spans::Ctx;
use super::{DelayCompensation, InputScheme};
use crate::error::{Error, Result};
use crate::units::Dimension;
use nalgebra::DMatrix;

/// A state component named in `measured` / `regulated`: `qdI` or `qI`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateRef {
    /// Velocity of joint `i` (0-based), state index `i`.
    Velocity(usize),
    /// Position of joint `i` (0-based), state index `N + i`.
    Position(usize),
}

impl StateRef {
    /// Index in the state `x = [q̇₁..q̇ₙ, q₁..qₙ]` (Eq. 3).
    pub fn state_index(&self, n: usize) -> usize {
        match *self {
            StateRef::Velocity(i) => i,
            StateRef::Position(i) => n + i,
        }
    }
    /// The name as written (`qd2`, `q1`).
    pub fn name(&self) -> String {
        match *self {
            StateRef::Velocity(i) => format!("qd{}", i + 1),
            StateRef::Position(i) => format!("q{}", i + 1),
        }
    }
}

/// Most control periods of loop delay a design may state (`model.delay`).
pub const MAX_DELAY_PERIODS: usize = 16;

/// `[model]`: sampling time, state box, torque limits, outputs.
#[derive(Debug, Clone)]
pub struct ModelSection {
    /// `ts`: sampling time, s (Sec. 6.1: 10 ms).
    pub ts: f64,
    /// `delay`: the loop delay in whole control periods `d` (default 0): the
    /// torque computed from the measurement at `t_k` acts on the plant over
    /// `[t_{k+d}, t_{k+d+1})`. The file gives it as a time, a multiple of `ts`
    /// (`"10 ms"` with `ts = "10 ms"` is `d = 1`).
    pub delay_periods: usize,
    /// `delay_compensation`: how the controller accounts for the `d` inputs
    /// in flight (default [`DelayCompensation::Predictor`]; ignored when
    /// `d = 0`).
    pub delay_compensation: DelayCompensation,
    /// `q_min`: lower position bounds, rad (Table 2).
    pub q_min: Vec<f64>,
    /// `q_max`: upper position bounds, rad (Table 2).
    pub q_max: Vec<f64>,
    /// `qd_min`: lower velocity bounds, rad/s (default `−qd_max`).
    pub qd_min: Vec<f64>,
    /// `qd_max`: upper velocity bounds, rad/s (Table 2: 3 rad/s).
    pub qd_max: Vec<f64>,
    /// `tau_max`: torque magnitude limits ū_i, N·m (Table 2, Eq. 29: 6 N·m).
    pub tau_max: Vec<f64>,
    /// `measured`: the outputs `y = C x` (Eq. 14), in order.
    pub measured: Vec<StateRef>,
    /// `regulated`: the outputs `C_r x` tracked by the controller (Eq. 23).
    pub regulated: Vec<StateRef>,
    /// `input`: the model's input (default `"torque"`, the paper's `u = τ`).
    pub input: InputScheme,
    /// `nle_compensation` (only with `input = "inertia_normalised"`,
    /// default true): the runtime adds `n(q̂, q̂̇)`, the Coriolis and
    /// centrifugal torques from robot-urdf at the estimate, to the torque.
    /// With `false` those torques are left to the disturbance observer (they
    /// enter the model in `v` as an unknown input `−M⁻¹ n`, which the
    /// exactness report measures); the model stays the double integrators.
    pub nle_compensation: bool,
    /// `max_box M_ii` over the position box (kg·m², sampled with CRBA) for
    /// an inertia-normalised design; empty for a torque design. Gives the
    /// default admissible accelerations `d_r = τ_max,i / max M_ii`.
    pub inertia_max: Vec<f64>,
}

impl ModelSection {
    /// Number of joints `N`.
    pub fn n_joints(&self) -> usize {
        self.q_min.len()
    }
    /// Lower corner of the state box in state order `[q̇; q]`.
    pub fn state_min(&self) -> Vec<f64> {
        self.qd_min.iter().chain(&self.q_min).copied().collect()
    }
    /// Upper corner of the state box in state order `[q̇; q]`.
    pub fn state_max(&self) -> Vec<f64> {
        self.qd_max.iter().chain(&self.q_max).copied().collect()
    }
    /// The selection matrix of `refs` (rows) over the 2N states.
    pub fn selection(&self, refs: &[StateRef]) -> DMatrix<f64> {
        let n = self.n_joints();
        let mut c = DMatrix::zeros(refs.len(), 2 * n);
        for (r, s) in refs.iter().enumerate() {
            c[(r, s.state_index(n))] = 1.0;
        }
        c
    }
}

/// Builds `[model]` for the chain of `robot`.
pub(super) fn build(ctx: &Ctx<'_>, rm: &RawModel, robot: &RobotSection) -> Result<ModelSection> {
    let file = ctx.file;
    let model = &robot.model;
    let joints: Vec<String> = model.joint_names().to_vec();
    let n = joints.len();
    let limits = model.joint_limits().to_vec();
    let ts = ctx.qty(&rm.ts, "model.ts", Dimension::Time)?;
    if ts.is_nan() || ts <= 0.0 {
        return Err(ctx.err("model.ts", format!("must be positive, got {ts} s")));
    }
    let delay_periods = match &rm.delay {
        None => 0,
        Some(r) => {
            let delay = ctx.qty(r, "model.delay", Dimension::Time)?;
            let periods = delay / ts;
            let whole = periods.round();
            if !(delay.is_finite() && delay >= 0.0) {
                return Err(ctx.err(
                    "model.delay",
                    format!("must be a non-negative time, got {delay} s"),
                ));
            }
            if (periods - whole).abs() > 1e-6 * periods.max(1.0) {
                return Err(ctx.err(
                    "model.delay",
                    format!(
                        "{delay} s is not a whole number of sampling periods (ts = {ts} s: {periods:.4} periods); give a multiple of ts"
                    ),
                ));
            }
            if whole > MAX_DELAY_PERIODS as f64 {
                return Err(ctx.err(
                    "model.delay",
                    format!(
                        "{delay} s is {whole} periods; at most {MAX_DELAY_PERIODS} periods are supported"
                    ),
                ));
            }
            whole as usize
        }
    };
    let from_urdf = |key: &str,
                     what: &str,
                     f: &dyn Fn(&robot_urdf::JointLimits) -> f64|
     -> Result<Vec<f64>> {
        limits
            .iter()
            .zip(&joints)
            .map(|(l, j)| {
                let v = f(l);
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(ctx.err(
                        key,
                        format!("not given, and joint `{j}` has no finite {what} in the URDF; give `{key}` in the design file"),
                    ))
                }
            })
            .collect()
    };
    let q_min = match &rm.q_min {
        Some(r) => ctx.per_joint(r, "model.q_min", Dimension::Angle, &joints)?,
        None => from_urdf("model.q_min", "lower position limit", &|l| l.lower)?,
    };
    let q_max = match &rm.q_max {
        Some(r) => ctx.per_joint(r, "model.q_max", Dimension::Angle, &joints)?,
        None => from_urdf("model.q_max", "upper position limit", &|l| l.upper)?,
    };
    let qd_max = match &rm.qd_max {
        Some(r) => ctx.per_joint(r, "model.qd_max", Dimension::AngularVelocity, &joints)?,
        None => from_urdf("model.qd_max", "velocity limit", &|l| l.velocity)?,
    };
    let qd_min = match &rm.qd_min {
        Some(r) => ctx.per_joint(r, "model.qd_min", Dimension::AngularVelocity, &joints)?,
        None => qd_max.iter().map(|v| -v).collect(),
    };
    let tau_max = match &rm.tau_max {
        Some(r) => ctx.per_joint(r, "model.tau_max", Dimension::Torque, &joints)?,
        None => from_urdf("model.tau_max", "effort limit", &|l| l.effort)?,
    };
    for i in 0..n {
        for (key, unit, lo, hi) in [
            ("model.q_min", "rad", &q_min, &q_max),
            ("model.qd_min", "rad/s", &qd_min, &qd_max),
        ] {
            if lo[i] > hi[i] {
                return Err(ctx.err(
                    format!("{key}[{i}]"),
                    format!(
                        "lower bound {} {unit} is above the upper bound {} {unit} (joint `{}`)",
                        lo[i], hi[i], joints[i]
                    ),
                ));
            }
        }
    }
    ctx.positive(&tau_max, "model.tau_max")?;
    let refs = |list: &[String], key: &str| -> Result<Vec<StateRef>> {
        if list.is_empty() {
            return Err(ctx.err(key, "must name at least one state"));
        }
        list.iter()
            .enumerate()
            .map(|(i, s)| {
                parse_state_ref(s, n).ok_or_else(|| {
                    ctx.err(
                        format!("{key}[{i}]"),
                        format!("`{s}` is not a state; use qd1..qd{n} or q1..q{n}"),
                    )
                })
            })
            .collect()
    };
    let measured = refs(&rm.measured, "model.measured")?;
    let regulated = refs(&rm.regulated, "model.regulated")?;
    let input = rm.input.unwrap_or_default();
    let nle_compensation = match (input, rm.nle_compensation) {
        (InputScheme::Torque, Some(_)) => {
            return Err(ctx.err(
                "model.nle_compensation",
                "applies only to `input = \"inertia_normalised\"` (with `input = \"torque\"` the LPV model carries the Coriolis terms itself)",
            ))
        }
        (InputScheme::Torque, None) => false,
        (InputScheme::InertiaNormalised, v) => v.unwrap_or(true),
    };
    let inertia_max = match input {
        InputScheme::Torque => vec![],
        InputScheme::InertiaNormalised => {
            max_inertia_diag(model, &q_min, &q_max).map_err(|source| Error::Robot {
                file: file.to_path_buf(),
                source,
            })?
        }
    };
    Ok(ModelSection {
        ts,
        delay_periods,
        delay_compensation: rm.delay_compensation.unwrap_or_default(),
        q_min,
        q_max,
        qd_min,
        qd_max,
        tau_max,
        measured,
        regulated,
        input,
        nle_compensation,
        inertia_max,
    })
}

/// `max M_ii` over the position box `[q_min, q_max]` (kg·m²): CRBA at the
/// box centre, at every corner (up to 12 joints) and at 4096 deterministic
/// pseudo-random points.
fn max_inertia_diag(
    model: &robot_urdf::Model,
    q_min: &[f64],
    q_max: &[f64],
) -> std::result::Result<Vec<f64>, robot_urdf::Error> {
    let n = q_min.len();
    let mut data = robot_urdf::Data::new(model);
    let mut best = vec![0.0f64; n];
    let mut q = vec![0.0; n];
    let mut visit =
        |q: &[f64], data: &mut robot_urdf::Data| -> std::result::Result<(), robot_urdf::Error> {
            let m = robot_urdf::crba(model, data, q)?;
            for (i, b) in best.iter_mut().enumerate() {
                *b = b.max(m[(i, i)]);
            }
            Ok(())
        };
    for (i, v) in q.iter_mut().enumerate() {
        *v = 0.5 * (q_min[i] + q_max[i]);
    }
    visit(&q, &mut data)?;
    if n <= 12 {
        for c in 0..(1usize << n) {
            for (i, v) in q.iter_mut().enumerate() {
                *v = if (c >> i) & 1 == 1 {
                    q_max[i]
                } else {
                    q_min[i]
                };
            }
            visit(&q, &mut data)?;
        }
    }
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    for _ in 0..4096 {
        for (i, v) in q.iter_mut().enumerate() {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            *v = q_min[i] + u * (q_max[i] - q_min[i]);
        }
        visit(&q, &mut data)?;
    }
    Ok(best)
}

fn parse_state_ref(s: &str, n: usize) -> Option<StateRef> {
    let (vel, idx) = if let Some(r) = s.strip_prefix("qd") {
        (true, r)
    } else {
        (false, s.strip_prefix('q')?)
    };
    let i: usize = idx.parse().ok()?;
    if i == 0 || i > n {
        return None;
    }
    Some(if vel {
        StateRef::Velocity(i - 1)
    } else {
        StateRef::Position(i - 1)
    })
}
