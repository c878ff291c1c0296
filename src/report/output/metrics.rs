//! The numbers the tables and claims read off the runs: RMSE, estimation
//! errors, saturation, the mass-change offset, torque ringing.

use crate::report::case::{CaseStudy, Run, ScenarioId, Variant, World};
use lpv_sim::ControllerKind as K;

/// A per-joint metric of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum JointMetric {
    /// Tracking RMSE, degrees.
    Rmse,
    /// Time the commanded torque was saturated (Eq. 29), s.
    Saturation,
    /// Time the plant clipped the torque at its own limits, s.
    PlantSaturation,
}

/// Metric `m` of joint `joint` in the run of `v` on `s` in world `w`.
pub(super) fn joint_metric(
    cs: &CaseStudy,
    w: World,
    s: ScenarioId,
    v: Variant,
    joint: usize,
    m: JointMetric,
) -> Option<f64> {
    let metrics = &cs.run_in(w, s, v)?.result.metrics;
    let per_joint = match m {
        JointMetric::Rmse => &metrics.rmse_deg,
        JointMetric::Saturation => &metrics.saturation_s,
        JointMetric::PlantSaturation => &metrics.plant_saturation_s,
    };
    per_joint.get(joint).copied()
}

pub(super) fn est(run: Option<&Run>, key: &str) -> Option<f64> {
    let e = run?.result.metrics.estimate_rmse.as_ref()?;
    e.velocities
        .iter()
        .chain(&e.tau_f)
        .find(|(k, _)| k == key)
        .map(|(_, v)| *v)
}

/// The τ_F estimate RMSE against `τ_F + τ_mis` (the second truth of Table 9;
/// `None` on the ideal plant, which has no mismatch).
pub(super) fn est_mis(run: Option<&Run>, key: &str) -> Option<f64> {
    let e = run?.result.metrics.estimate_rmse.as_ref()?;
    e.tau_f_with_mismatch
        .iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| *v)
}

/// Mean of `q_j − q_ref,j` (degrees) over `t ∈ [t0, t1]` of a run's trace
/// (`None` if the run is missing or the window is empty).
pub fn mean_error_deg(run: Option<&Run>, joint: usize, t0: f64, t1: f64) -> Option<f64> {
    let tr = &run?.result.trace;
    let (t, q, r) = (
        tr.column("t")?,
        tr.column(&format!("q{}", joint + 1))?,
        tr.column(&format!("q_ref{}", joint + 1))?,
    );
    let (mut s, mut n) = (0.0, 0usize);
    for i in 0..t.len() {
        if t[i] >= t0 && t[i] <= t1 {
            s += (q[i] - r[i]).to_degrees();
            n += 1;
        }
    }
    (n > 0).then(|| s / n as f64)
}

/// The window over which F.1's mass is fully applied and settled, s: from
/// 2 s after its 25 s onset (1 s rise + 1 s) to its 34 s release.
pub const MASS_WINDOW: (f64, f64) = (27.0, 34.0);

/// The offset the mass force adds to joint `joint` for a controller: the
/// mean tracking error over [`MASS_WINDOW`] under F.1 minus the same under no
/// force (so the controller's own tracking lag on the T.2 curve cancels), deg.
pub fn mass_offset_deg(cs: &CaseStudy, kind: K, joint: usize) -> Option<f64> {
    mass_offset_deg_in(cs, World::Ideal, kind, joint)
}

/// [`mass_offset_deg`] in `world`.
pub fn mass_offset_deg_in(cs: &CaseStudy, world: World, kind: K, joint: usize) -> Option<f64> {
    let (a, b) = MASS_WINDOW;
    let with = mean_error_deg(cs.run_kind_in(world, ScenarioId::T2Mass, kind), joint, a, b)?;
    let without = mean_error_deg(cs.run_kind_in(world, ScenarioId::T2None, kind), joint, a, b)?;
    Some(with - without)
}

/// The torque's ringing on joint `joint` of a run: the RMS of the second
/// difference of the applied torque, `τ(k) − 2τ(k−1) + τ(k−2)`, N·m (a
/// smooth torque gives ~0, a period-2 oscillation of amplitude a gives 4a).
pub fn torque_ringing(run: Option<&Run>, joint: usize) -> Option<f64> {
    let tr = &run?.result.trace;
    let tau = tr
        .column(&format!("tau_applied{}", joint + 1))
        .or_else(|| tr.column(&format!("tau{}", joint + 1)))?;
    if tau.len() < 3 {
        return None;
    }
    let mut s = 0.0;
    for k in 2..tau.len() {
        let d = tau[k] - 2.0 * tau[k - 1] + tau[k - 2];
        s += d * d;
    }
    Some((s / (tau.len() - 2) as f64).sqrt())
}
