//! The paper's claims, checked on our runs.

use super::metrics::*;
use crate::report::case::{CaseStudy, ScenarioId, Variant, World};
use lpv_sim::ControllerKind as K;
use serde::Serialize;

/// One of the paper's claims, checked on our runs.
#[derive(Debug, Clone, Serialize)]
pub struct Claim {
    /// 1–4, as in the issue.
    pub id: u8,
    /// The world it was evaluated in ([`World::label`]).
    pub world: String,
    /// The claim.
    pub statement: String,
    /// Whether our runs satisfy it (`false` also when a number is missing).
    pub holds: bool,
    /// The numbers it rests on.
    pub evidence: String,
}

pub(super) fn lt(a: Option<f64>, b: Option<f64>) -> bool {
    matches!((a, b), (Some(a), Some(b)) if a < b)
}

/// `d` decimals, or three significant digits in exponent form when the
/// value is too large or too small for fixed point to read well.
pub(super) fn f(v: Option<f64>, d: usize) -> String {
    match v {
        None => "—".into(),
        Some(x)
            if x.is_finite()
                && x != 0.0
                && (x.abs() >= 1e4 || x.abs() < 10f64.powi(-(d as i32))) =>
        {
            format!("{x:.2e}")
        }
        Some(x) => format!("{x:.d$}"),
    }
}

/// The four claims of the issue (Sec. 6.2), evaluated on the case study.
/// `tests/paper_claims.rs` asserts the same comparisons on its own.
pub fn claims(cs: &CaseStudy) -> Vec<Claim> {
    World::MAIN.iter().flat_map(|w| claims_in(cs, *w)).collect()
}

/// The four claims evaluated on the runs of `world`.
pub fn claims_in(cs: &CaseStudy, w: World) -> Vec<Claim> {
    let v = ScenarioId::T2Variant;
    let rmse = |cs: &CaseStudy, s: ScenarioId, v: Variant, j: usize| {
        joint_metric(cs, w, s, v, j, JointMetric::Rmse)
    };
    let sat = |cs: &CaseStudy, s: ScenarioId, v: Variant, j: usize| {
        joint_metric(cs, w, s, v, j, JointMetric::Saturation)
    };
    let r = |k: K, j: usize| rmse(cs, v, Variant::Kind(k), j);
    let c1 =
        (0..2).all(|j| lt(r(K::Complete, j), r(K::Ekf, j)) && lt(r(K::Complete, j), r(K::PdAc, j)));
    let ev1 = (0..2)
        .map(|j| {
            format!(
                "q{}: complete {} °, EKF {} °, PD+AC {} °",
                j + 1,
                f(r(K::Complete, j), 3),
                f(r(K::Ekf, j), 3),
                f(r(K::PdAc, j), 3)
            )
        })
        .collect::<Vec<_>>()
        .join("; ");

    let (ru, ek) = (
        cs.run_kind_in(w, v, K::Complete),
        cs.run_kind_in(w, v, K::Ekf),
    );
    let keys = ["tau_f1", "tau_f2"];
    let c2 = keys
        .iter()
        .all(|k| matches!((est(ru, k), est(ek, k)), (Some(a), Some(b)) if 5.0 * a <= b));
    let ev2 = keys
        .iter()
        .map(|k| {
            let (a, b) = (est(ru, k), est(ek, k));
            let ratio = match (a, b) {
                (Some(a), Some(b)) if a > 0.0 => Some(b / a),
                _ => None,
            };
            format!(
                "{k}: RUIO {} N·m, EKF {} N·m (EKF/RUIO = {})",
                f(a, 4),
                f(b, 4),
                f(ratio, 1)
            )
        })
        .collect::<Vec<_>>()
        .join("; ");

    let (opd, oc) = (
        mass_offset_deg_in(cs, w, K::Pd, 1),
        mass_offset_deg_in(cs, w, K::Complete, 1),
    );
    let c3 = matches!((opd, oc), (Some(p), Some(c)) if p.abs() >= 0.5 && c.abs() <= 0.1 * p.abs());
    let ev3 = format!(
        "offset of q2 added by the mass (mean error over {}–{} s under F.1 minus the same without force): PD {} °, \
         complete {} ° (criterion: PD ≥ 0.5 °, complete ≤ 10 % of PD)",
        MASS_WINDOW.0,
        MASS_WINDOW.1,
        f(opd, 3),
        f(oc, 3)
    );

    let h = ScenarioId::T1HalfSinus;
    let s = |k: K, j: usize| sat(cs, h, Variant::Kind(k), j);
    let rr = |k: K, j: usize| rmse(cs, h, Variant::Kind(k), j);
    let c4a = lt(s(K::Complete, 0), s(K::Fast, 0));
    let c4b = (0..2)
        .all(|j| lt(rr(K::Complete, j), rr(K::Slow, j)) && lt(rr(K::Fast, j), rr(K::Slow, j)));
    let ev4 = format!(
        "pan saturation: shifting {} s, fast {} s, slow {} s; RMSE q1 (shifting/fast/slow) {}/{}/{} °, q2 {}/{}/{} °",
        f(s(K::Complete, 0), 2),
        f(s(K::Fast, 0), 2),
        f(s(K::Slow, 0), 2),
        f(rr(K::Complete, 0), 2),
        f(rr(K::Fast, 0), 2),
        f(rr(K::Slow, 0), 2),
        f(rr(K::Complete, 1), 2),
        f(rr(K::Fast, 1), 2),
        f(rr(K::Slow, 1), 2)
    );
    vec![
        Claim {
            id: 1,
            world: w.label(),
            statement: "Variant force: the complete scheme's RMSE is below the EKF variation's and below PD + AC's, on both joints"
                .into(),
            holds: c1,
            evidence: ev1,
        },
        Claim {
            id: 2,
            world: w.label(),
            statement: "Variant force: the RUIO's τ_F estimation RMSE is at least 5× below the EKF's, on both joints".into(),
            holds: c2,
            evidence: ev2,
        },
        Claim {
            id: 3,
            world: w.label(),
            statement: "Mass force: PD alone keeps an offset on q₂ that the complete scheme removes".into(),
            holds: c3,
            evidence: ev3,
        },
        Claim {
            id: 4,
            world: w.label(),
            statement: "Half-sinus force: the shifting controller spends less time saturated than the fast static one, \
                        and the slow controller has the largest RMSE"
                .into(),
            holds: c4a && c4b,
            evidence: ev4,
        },
    ]
}
