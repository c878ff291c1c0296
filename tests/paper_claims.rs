//! The paper's claims (Sec. 6.2), asserted on our reproduction of its case
//! study: the shipped TIAGo head design, the shipped scenarios, the paper's
//! parameters, the full 60 s horizon. One case study is run and shared by
//! the four tests.
//!
//! A claim that does not reproduce stays here as an `#[ignore = "…"]` test
//! with the reason — never weakened — and is reported in the README.
//!
//! Run with `cargo test --release --test paper_claims`.

use lpv_control::sim::ControllerKind as K;
use lpvkit::report::case::{run_case_study, CaseStudy, Options, ScenarioId, Silent};
use lpvkit::report::output::{mass_offset_deg, MASS_WINDOW};
use std::path::PathBuf;
use std::sync::OnceLock;

fn study() -> &'static CaseStudy {
    static CS: OnceLock<CaseStudy> = OnceLock::new();
    CS.get_or_init(|| {
        let design = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("designs/tiago_head.toml");
        run_case_study(&Options::new(design), &Silent).expect("the case study runs")
    })
}

fn rmse(s: ScenarioId, k: K, joint: usize) -> f64 {
    study()
        .run_kind(s, k)
        .expect("run present")
        .result
        .metrics
        .rmse_deg[joint]
}

fn est(s: ScenarioId, k: K, key: &str) -> f64 {
    let m = &study().run_kind(s, k).expect("run present").result.metrics;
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
                "{:?}/{:?}: RMSE q{} is {v}",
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
#[test]
#[ignore = "does not reproduce: under F.2 the complete scheme and the EKF variation are within 1 % (q1 0.656 vs 0.659 deg, q2 1.276 vs 1.264 deg), and PD + AC tracks far better (~0.01 deg) on our frictionless URDF plant; numbers in report/report.md"]
fn claim1_variant_force_complete_beats_ekf_and_pd_ac() {
    let s = ScenarioId::T2Variant;
    for j in 0..2 {
        let (c, e, p) = (
            rmse(s, K::Complete, j),
            rmse(s, K::Ekf, j),
            rmse(s, K::PdAc, j),
        );
        assert!(
            c < e,
            "q{}: complete {c:.4}° is not below EKF {e:.4}°",
            j + 1
        );
        assert!(
            c < p,
            "q{}: complete {c:.4}° is not below PD+AC {p:.4}°",
            j + 1
        );
    }
}

/// Claim 2 (Table 9): under the variant force the RUIO estimates τ_F with an
/// RMSE at least five times below the EKF's, on both joints.
#[test]
#[ignore = "does not reproduce on the pan joint: under F.2 the RUIO's τ_F,2 RMSE is ~12x below the EKF's but τ_F,1 only ~2.1x (the pan torque is not decoupled, observer.unknown_input); numbers in report/report.md"]
fn claim2_variant_force_ruio_estimates_tau_f_5x_better_than_ekf() {
    let s = ScenarioId::T2Variant;
    for key in ["tau_f1", "tau_f2"] {
        let (r, e) = (est(s, K::Complete, key), est(s, K::Ekf, key));
        assert!(
            5.0 * r <= e,
            "{key}: RUIO {r:.5} N·m is not 5× below EKF {e:.5} N·m (ratio {:.2})",
            e / r
        );
    }
}

/// Claim 3 (Sec. 6.2.2, Fig. 7): under the mass force the servo PD alone
/// keeps an offset on q₂, which the complete scheme removes. The offset is
/// the mean tracking error over the mass plateau minus the same controller's
/// mean error there without force; "keeps" = at least 0.5°, "removes" = at
/// most a tenth of the PD's.
#[test]
fn claim3_mass_force_pd_keeps_an_offset_the_complete_scheme_removes() {
    let cs = study();
    let pd = mass_offset_deg(cs, K::Pd, 1).expect("PD runs");
    let complete = mass_offset_deg(cs, K::Complete, 1).expect("complete runs");
    assert!(
        pd.abs() >= 0.5,
        "PD's q2 offset over {MASS_WINDOW:?} s is only {pd:.3}°"
    );
    assert!(
        complete.abs() <= 0.1 * pd.abs(),
        "the complete scheme's q2 offset {complete:.3}° is not below a tenth of the PD's {pd:.3}°"
    );
}

/// Claim 4 (Sec. 6.2.3, Fig. 9, Table 10): under the half-sinus force the
/// shifting controller spends less time saturated (pan joint) than the fast
/// static controller, and the slow controller has the largest RMSE (both
/// joints).
#[test]
#[ignore = "does not reproduce: on our URDF plant no controller saturates the pan joint under the half-sinus force (0 s each; the paper: 0.01 s shifting, 0.07 s fast, 0.27 s slow), so 'less than fast' cannot hold; the slow controller does have the largest RMSE; numbers in report/report.md"]
fn claim4_half_sinus_shifting_saturates_less_than_fast_and_slow_is_worst() {
    let s = ScenarioId::T1HalfSinus;
    let sat = |k: K| {
        study()
            .run_kind(s, k)
            .expect("run")
            .result
            .metrics
            .saturation_s[0]
    };
    let (c, f) = (sat(K::Complete), sat(K::Fast));
    assert!(
        c < f,
        "pan saturation: shifting {c:.3} s is not below fast {f:.3} s"
    );
    for j in 0..2 {
        let (c, f, sl) = (
            rmse(s, K::Complete, j),
            rmse(s, K::Fast, j),
            rmse(s, K::Slow, j),
        );
        assert!(
            sl > c && sl > f,
            "q{}: slow {sl:.3}° is not the largest (shifting {c:.3}°, fast {f:.3}°)",
            j + 1
        );
    }
}
