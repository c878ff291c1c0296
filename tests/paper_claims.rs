//! The paper's claims (Sec. 6.2), asserted on our reproduction of its case
//! study: the shipped TIAGo head design, the shipped scenarios, the paper's
//! parameters, the full 60 s horizon, in both worlds of `lpvkit reproduce`:
//! the ideal plant (the design's model) and the paper-like plant (PAL's head,
//! joint friction, one period of delay, the servo PD in the servo). One case
//! study is run and shared by the tests; each claim has one test per world.
//!
//! A claim that does not reproduce stays here as an `#[ignore = "…"]` test
//! with the reason — never weakened — and is reported in the README.
//!
//! Run with `cargo test --release --test paper_claims`.

use lpv_sim::ControllerKind as K;
use lpvkit::report::case::{run_case_study, CaseStudy, Options, ScenarioId, Silent, World};
use lpvkit::report::output::{mass_offset_deg_in, MASS_WINDOW};
use std::path::PathBuf;
use std::sync::OnceLock;

fn study() -> &'static CaseStudy {
    static CS: OnceLock<CaseStudy> = OnceLock::new();
    CS.get_or_init(|| {
        let design = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("designs/tiago_head.toml");
        run_case_study(&Options::new(design), &Silent).expect("the case study runs")
    })
}

const IDEAL: World = World::Ideal;
const PAPER: World = World::PaperLike { delay: 1 };

fn rmse(w: World, s: ScenarioId, k: K, joint: usize) -> f64 {
    study()
        .run_kind_in(w, s, k)
        .expect("run present")
        .result
        .metrics
        .rmse_deg[joint]
}

fn est(w: World, s: ScenarioId, k: K, key: &str) -> f64 {
    let m = &study()
        .run_kind_in(w, s, k)
        .expect("run present")
        .result
        .metrics;
    let e = m.estimate_rmse.as_ref().expect("the controller estimates");
    e.velocities
        .iter()
        .chain(&e.tau_f)
        .find(|(n, _)| n == key)
        .expect("estimate key")
        .1
}

#[test]
fn every_gain_set_is_certified_and_every_run_finite() {
    let cs = study();
    for c in &cs.synth.gains.certificates {
        assert!(
            c.certified,
            "{} is not certified (worst LMI {:e})",
            c.problem, c.worst_lmi
        );
    }
    assert_eq!(
        cs.runs.len(),
        lpvkit::report::case::jobs().len(),
        "every job ran"
    );
    for r in &cs.runs {
        for (j, v) in r.result.metrics.rmse_deg.iter().enumerate() {
            assert!(
                v.is_finite(),
                "{:?}/{:?}/{:?}: RMSE q{} is {v}",
                r.world,
                r.scenario,
                r.variant,
                j + 1
            );
        }
    }
}

/// Claim 1 (Sec. 6.2.2, Table 8): under the variant force the complete
/// scheme tracks better than the EKF variation and than PD with active
/// compensation, on both joints.
fn claim1(w: World) {
    let s = ScenarioId::T2Variant;
    for j in 0..2 {
        let (c, e, p) = (
            rmse(w, s, K::Complete, j),
            rmse(w, s, K::Ekf, j),
            rmse(w, s, K::PdAc, j),
        );
        assert!(
            c < e,
            "{w:?} q{}: complete {c:.4}° is not below EKF {e:.4}°",
            j + 1
        );
        assert!(
            c < p,
            "{w:?} q{}: complete {c:.4}° is not below PD+AC {p:.4}°",
            j + 1
        );
    }
}

/// Claim 2 (Table 9): under the variant force the RUIO estimates τ_F with an
/// RMSE at least five times below the EKF's, on both joints.
fn claim2(w: World) {
    let s = ScenarioId::T2Variant;
    for key in ["tau_f1", "tau_f2"] {
        let (r, e) = (est(w, s, K::Complete, key), est(w, s, K::Ekf, key));
        assert!(
            5.0 * r <= e,
            "{w:?} {key}: RUIO {r:.5} N·m is not 5× below EKF {e:.5} N·m (ratio {:.2})",
            e / r
        );
    }
}

/// Claim 3 (Sec. 6.2.2, Fig. 7): under the mass force the servo PD alone
/// keeps an offset on q₂, which the complete scheme removes. The offset is
/// the mean tracking error over the mass plateau minus the same controller's
/// mean error there without force; "keeps" = at least 0.5°, "removes" = at
/// most a tenth of the PD's.
fn claim3(w: World) {
    let cs = study();
    let pd = mass_offset_deg_in(cs, w, K::Pd, 1).expect("PD runs");
    let complete = mass_offset_deg_in(cs, w, K::Complete, 1).expect("complete runs");
    assert!(
        pd.abs() >= 0.5,
        "{w:?}: PD's q2 offset over {MASS_WINDOW:?} s is only {pd:.3}°"
    );
    assert!(
        complete.abs() <= 0.1 * pd.abs(),
        "{w:?}: the complete scheme's q2 offset {complete:.3}° is not below a tenth of the PD's {pd:.3}°"
    );
}

/// Claim 4 (Sec. 6.2.3, Fig. 9, Table 10): under the half-sinus force the
/// shifting controller spends less time saturated (pan joint, Eq. 29's
/// flag) than the fast static controller, and the slow controller has the
/// largest RMSE (both joints).
fn claim4(w: World) {
    let s = ScenarioId::T1HalfSinus;
    let sat = |k: K| {
        study()
            .run_kind_in(w, s, k)
            .expect("run")
            .result
            .metrics
            .saturation_s[0]
    };
    let (c, f) = (sat(K::Complete), sat(K::Fast));
    assert!(
        c < f,
        "{w:?} pan saturation: shifting {c:.3} s is not below fast {f:.3} s"
    );
    for j in 0..2 {
        let (c, f, sl) = (
            rmse(w, s, K::Complete, j),
            rmse(w, s, K::Fast, j),
            rmse(w, s, K::Slow, j),
        );
        assert!(
            sl > c && sl > f,
            "{w:?} q{}: slow {sl:.3}° is not the largest (shifting {c:.3}°, fast {f:.3}°)",
            j + 1
        );
    }
}

#[test]
#[ignore = "does not reproduce on the ideal plant: under F.2 PD + AC tracks to 0.081 / 0.102 deg, ten times better than the complete scheme (0.871 / 1.694 deg; EKF 1.000 / 1.698 deg): an ideal torque source with no friction or delay; lpvkit reproduce, claims"]
fn claim1_ideal_plant() {
    claim1(IDEAL);
}

#[test]
fn claim1_paper_like_plant() {
    claim1(PAPER);
}

#[test]
#[ignore = "does not reproduce on the ideal plant: EKF/RUIO tau_F RMSE ratio 2.1 (pan, 0.0187 vs 0.0090 N m) and 1.4 (tilt, 0.0057 vs 0.0041 N m) under F.2 in radians; lpvkit reproduce, claims"]
fn claim2_ideal_plant() {
    claim2(IDEAL);
}

#[test]
#[ignore = "does not reproduce on the paper-like plant: against tau_F both estimators err by ~0.93 N m (ratio 1.0), since both estimate tau_F plus the model mismatch (friction, camera); against tau_F + tau_mis the ratio is 1.7 (pan, 0.0162 vs 0.0095 N m) and 1.0 (tilt); lpvkit reproduce, Table 9 paper-like"]
fn claim2_paper_like_plant() {
    claim2(PAPER);
}

#[test]
fn claim3_ideal_plant() {
    claim3(IDEAL);
}

#[test]
fn claim3_paper_like_plant() {
    claim3(PAPER);
}

#[test]
#[ignore = "does not reproduce on the ideal plant: no controller saturates the pan under the half-sinus force (0 s each; the paper 0.01 / 0.07 / 0.27 s); the slow controller does have the largest RMSE (34.9 / 21.8 deg); lpvkit reproduce, claims"]
fn claim4_ideal_plant() {
    claim4(IDEAL);
}

#[test]
#[ignore = "does not reproduce on the paper-like plant: no saturation either (Eq. 29 flag and the plant effort limits, 0 s each, with one or two periods of delay); the slow controller has the largest RMSE (43.7 / 22.7 deg); lpvkit reproduce, saturation_paper and delay2 tables"]
fn claim4_paper_like_plant() {
    claim4(PAPER);
}
