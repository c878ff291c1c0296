//! The limits `init` writes (from the URDF, or chosen where it has none) and
//! the PD baseline's tuning over sampled poses of the box.

use super::robot_error;
use super::text::angle;
use crate::error::CliError;
use lpv_model::bounds::{first_primes, radical_inverse};
use robot_urdf::Model;

/// The per-joint limits used in the design, with the choices `init` made
/// where the URDF's were unusable.
pub(super) struct Limits {
    pub(super) q_min: Vec<f64>,
    pub(super) q_max: Vec<f64>,
    pub(super) qd_max: Vec<f64>,
    pub(super) tau_max: Vec<f64>,
    /// `(joint, what, chosen)` of every limit chosen by `init`.
    pub(super) chosen: Vec<(String, &'static str, String)>,
}

/// Half-width of the position box of a continuous joint, or of one whose
/// URDF range exceeds a turn, rad (one turn in all).
const TURN_HALF: f64 = std::f64::consts::PI;
/// Velocity bound without a URDF velocity limit, rad/s (Table 2's).
pub(super) const DEFAULT_QD: f64 = 3.0;
/// Acceleration of a joint's own inertia in the effort limit chosen without
/// a URDF effort limit, rad/s².
const EFFORT_ACCEL: f64 = 10.0;
/// Sampled poses of the box (besides its centre) at which the effort limits
/// and the PD loop are evaluated.
pub const POSES: usize = 256;
/// Bandwidth the PD baseline's tuning starts at, Hz.
pub const PD_START_HZ: f64 = 2.0;
/// Factor of each back-off step of the PD bandwidth.
pub const PD_BACKOFF: f64 = 0.8;
/// Largest spectral radius of the sampled PD loop accepted: below 1, the
/// sampled loop is stable at every pose checked. (Not much lower: the
/// inertial coupling leaves some modes of a joint-by-joint PD much slower
/// than its bandwidth, so a lower bound is not reached by backing off.)
pub const PD_MAX_RADIUS: f64 = 0.9995;
/// Computed-torque bandwidth and damping written by `init` (the library's
/// defaults).
pub(super) const CT_HZ: f64 = lpv_model::design::ComputedTorqueBaseline::DEFAULT_BANDWIDTH_HZ;
pub(super) const CT_DAMPING: f64 = lpv_model::design::ComputedTorqueBaseline::DEFAULT_DAMPING;
pub(super) const CT_CUTOFF_HZ: f64 =
    lpv_model::design::ComputedTorqueBaseline::DEFAULT_VELOCITY_CUTOFF_HZ;
/// Sampling time written by `init`, s.
pub(super) const TS: f64 = 0.01;

/// The centre of the box and `POSES` Halton points in it (deterministic).
fn sample_poses(q_min: &[f64], q_max: &[f64]) -> Vec<Vec<f64>> {
    let n = q_min.len();
    let bases = first_primes(n);
    let mut out = vec![q_min
        .iter()
        .zip(q_max)
        .map(|(a, b)| 0.5 * (a + b))
        .collect()];
    for k in 1..=POSES {
        out.push(
            (0..n)
                .map(|i| q_min[i] + radical_inverse(k, bases[i]) * (q_max[i] - q_min[i]))
                .collect(),
        );
    }
    out
}

/// `x` rounded up to `digits` significant digits, as the nearest double of
/// a short decimal (so that it prints short).
fn round_up_sig(x: f64, digits: i32) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return x;
    }
    let p = digits - 1 - x.log10().floor() as i32;
    let k = (x * 10f64.powi(p) * (1.0 - 1e-12)).ceil();
    if p >= 0 {
        k / 10f64.powi(p)
    } else {
        k * 10f64.powi(-p)
    }
}

/// `x` rounded to `digits` significant digits (see [`round_up_sig`]).
pub(super) fn round_sig(x: f64, digits: i32) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return x;
    }
    let p = digits - 1 - x.log10().floor() as i32;
    let k = (x * 10f64.powi(p)).round();
    if p >= 0 {
        k / 10f64.powi(p)
    } else {
        k * 10f64.powi(-p)
    }
}

pub(super) fn limits(model: &Model) -> Result<Limits, CliError> {
    let mut l = Limits {
        q_min: vec![],
        q_max: vec![],
        qd_max: vec![],
        tau_max: vec![],
        chosen: vec![],
    };
    let turn = 2.0 * TURN_HALF;
    for (j, lim) in model.joint_names().iter().zip(model.joint_limits()) {
        if lim.lower.is_finite() && lim.upper.is_finite() && lim.upper - lim.lower <= turn {
            l.q_min.push(lim.lower);
            l.q_max.push(lim.upper);
        } else {
            let (c, why) = if lim.lower.is_finite() && lim.upper.is_finite() {
                (
                    0.5 * (lim.lower + lim.upper),
                    format!(
                        "the URDF range [{:.4}, {:.4}] rad exceeds one turn",
                        lim.lower, lim.upper
                    ),
                )
            } else {
                (0.0, "continuous joint".to_string())
            };
            l.q_min.push(c - TURN_HALF);
            l.q_max.push(c + TURN_HALF);
            l.chosen.push((
                j.clone(),
                "position limits",
                format!(
                    "{why}: one turn, [{}, {}] (the dynamics are 2*pi-periodic in q)",
                    angle(c - TURN_HALF).trim_matches('"'),
                    angle(c + TURN_HALF).trim_matches('"')
                ),
            ));
        }
        if lim.velocity.is_finite() && lim.velocity > 0.0 {
            l.qd_max.push(lim.velocity);
        } else {
            l.qd_max.push(DEFAULT_QD);
            l.chosen.push((
                j.clone(),
                "velocity limit",
                format!("{DEFAULT_QD} rad/s (Table 2's)"),
            ));
        }
        l.tau_max.push(lim.effort);
    }
    // Effort limits the URDF lacks, from gravity and inertia over the box.
    if l.tau_max.iter().any(|e| !(e.is_finite() && *e > 0.0)) {
        let n = model.nv();
        let mut data = robot_urdf::Data::new(model);
        let (mut gmax, mut mmax) = (vec![0.0f64; n], vec![0.0f64; n]);
        for q in sample_poses(&l.q_min, &l.q_max) {
            let g = robot_urdf::gravity(model, &mut data, &q).map_err(robot_error)?;
            for i in 0..n {
                gmax[i] = gmax[i].max(g[i].abs());
            }
            let m = robot_urdf::crba(model, &mut data, &q).map_err(robot_error)?;
            for i in 0..n {
                mmax[i] = mmax[i].max(m[(i, i)]);
            }
        }
        for (i, j) in model.joint_names().iter().enumerate() {
            if !(l.tau_max[i].is_finite() && l.tau_max[i] > 0.0) {
                let t = round_up_sig(2.0 * gmax[i] + EFFORT_ACCEL * mmax[i], 2);
                l.tau_max[i] = t;
                l.chosen.push((
                    j.clone(),
                    "effort limit",
                    format!(
                        "{t} N*m = 2 max|G| + {EFFORT_ACCEL} rad/s^2 * max M_ii over the box ({:.3} N*m, {:.4} kg*m^2), rounded up",
                        gmax[i], mmax[i]
                    ),
                ));
            }
        }
    }
    Ok(l)
}

pub(super) fn has_choice(l: &Limits, what: &str) -> bool {
    l.chosen.iter().any(|(_, w, _)| *w == what)
}

/// The PD baseline's gains (module docs) and how they were found.
pub(super) struct PdTuning {
    pub(super) kp: Vec<f64>,
    pub(super) kd: Vec<f64>,
    /// Effective inertias: the smallest `1/(M⁻¹)_ii` over the poses, kg·m².
    pub(super) inertia: Vec<f64>,
    /// The bandwidth written, Hz.
    pub(super) hz: f64,
    /// Back-off steps taken.
    pub(super) steps: usize,
    /// Largest spectral radius over the poses with the written gains.
    pub(super) radius: f64,
}

pub(super) fn tune_pd(model: &Model, l: &Limits) -> Result<PdTuning, CliError> {
    let n = model.nv();
    let mut data = robot_urdf::Data::new(model);
    let poses = sample_poses(&l.q_min, &l.q_max);
    let mut masses = Vec::with_capacity(poses.len());
    for q in &poses {
        masses.push(
            robot_urdf::crba(model, &mut data, q)
                .map_err(robot_error)?
                .clone(),
        );
    }
    // The smallest effective inertia over the poses: gains tuned on a larger
    // one would be too stiff where the joint is lighter.
    let mut inertia = vec![f64::INFINITY; n];
    for m in &masses {
        let inv = m
            .clone()
            .cholesky()
            .ok_or_else(|| {
                CliError::input(
                    "init: a mass matrix of the box is not positive definite".to_string(),
                )
            })?
            .inverse();
        for i in 0..n {
            inertia[i] = inertia[i].min(1.0 / inv[(i, i)]);
        }
    }
    let gains = |hz: f64| {
        let w = 2.0 * std::f64::consts::PI * hz;
        let kp: Vec<f64> = inertia.iter().map(|m| round_sig(m * w * w, 3)).collect();
        let kd: Vec<f64> = inertia.iter().map(|m| round_sig(2.0 * m * w, 3)).collect();
        (kp, kd)
    };
    let radius = |kp: &[f64], kd: &[f64]| {
        masses
            .iter()
            .map(|m| {
                lpv_runtime::baselines::pd_sampled_loop_radius(m, kp, kd, TS)
                    .unwrap_or(f64::INFINITY)
            })
            .fold(0.0, f64::max)
    };
    let mut hz = PD_START_HZ;
    let mut steps = 0;
    // The bandwidth tried with the smallest worst radius, kept in case none
    // passes: backing off further makes every mode slower and drives the
    // radius to 1 from below, so the last one tried is not the best.
    let mut best: Option<(f64, usize, f64)> = None;
    loop {
        let (kp, kd) = gains(hz);
        let r = radius(&kp, &kd);
        if best.is_none_or(|(_, _, rb)| r < rb) {
            best = Some((hz, steps, r));
        }
        if r < PD_MAX_RADIUS || steps >= 40 {
            let (hz, steps, r) = if r < PD_MAX_RADIUS {
                (hz, steps, r)
            } else {
                best.unwrap_or((hz, steps, r))
            };
            let (kp, kd) = gains(hz);
            return Ok(PdTuning {
                kp,
                kd,
                inertia,
                hz,
                steps,
                radius: r,
            });
        }
        hz *= PD_BACKOFF;
        steps += 1;
    }
}
