//! The pose-hold check shared by the arm tests: a complete-scheme trace and
//! a joint-PD trace of the same scenario (at rest at `q_ref` until a tip
//! mass comes in at t = 2 s), compared over the second before the mass
//! (t ∈ [1, 2)) and the last second (t ∈ [7, 8)).

use lpv_model::{Design, LpvModel};
use lpv_runtime::gains::Provenance;
use lpv_sim::scenario::Scenario;
use lpv_sim::{self as sim, ControllerKind, Setup, SimOptions, Trace};
use lpv_synth::{self as synth, SynthOptions, SynthOutput};

/// Synthesises `design` (asserting every certificate) and runs `scenario`
/// with the complete scheme and with the joint PD: `(gains, complete, pd)`.
pub fn certified_runs(
    design: &Design,
    model: &LpvModel,
    design_file: &str,
    scenario: &Scenario,
) -> (SynthOutput, Trace, Trace) {
    let out = synth::synthesize(
        design,
        model,
        Provenance {
            lpvkit_version: "test".into(),
            design_hash: String::new(),
            design_file: design_file.into(),
            seed: None,
        },
        &SynthOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    out.require_certified().unwrap_or_else(|e| panic!("{e}"));
    assert!(synth::all_certified(&out.gains.certificates));
    let setup = Setup {
        design,
        lpv: model,
        gains: &out.gains,
    };
    let run = |kind| {
        sim::simulate(setup, scenario, kind, &SimOptions::default())
            .unwrap_or_else(|e| panic!("{e}"))
            .trace
    };
    let (complete, pd) = (run(ControllerKind::Complete), run(ControllerKind::Pd));
    (out, complete, pd)
}

/// Pose errors of the two runs, rad, max over joints.
#[derive(Debug)]
pub struct Hold {
    /// Complete scheme, last second: |q − q_ref|.
    pub complete_off: f64,
    /// Complete scheme: how far the mass moved the mean pose.
    pub complete_moved: f64,
    /// Joint PD, last second: |q − q_ref|.
    pub pd_off: f64,
    /// Joint PD: how far the mass moved the mean pose.
    pub pd_moved: f64,
}

/// Mean joint positions over `t ∈ [t0, t1)`, rad.
fn mean_pose(trace: &Trace, n: usize, t0: f64, t1: f64) -> Vec<f64> {
    let t = trace.column("t").expect("t column");
    (0..n)
        .map(|i| {
            let q = trace.column(&format!("q{}", i + 1)).expect("q column");
            let w: Vec<f64> = t
                .iter()
                .zip(&q)
                .filter(|(ti, _)| **ti >= t0 && **ti < t1)
                .map(|(_, qi)| *qi)
                .collect();
            assert!(!w.is_empty());
            w.iter().sum::<f64>() / w.len() as f64
        })
        .collect()
}

/// max_i |a_i − b_i|.
fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Asserts that the complete scheme holds `q_ref` to 0.2° with and without
/// the mass and that the mass moves it by less than 0.1°, while the PD is
/// more than 2° and 20× further off and the mass moves it by more than 0.5°
/// and 10× further; returns the measured errors.
pub fn assert_holds(complete: &Trace, pd: &Trace, q_ref: &[f64]) -> Hold {
    let n = q_ref.len();
    let (c_before, c_after) = (
        mean_pose(complete, n, 1.0, 2.0),
        mean_pose(complete, n, 7.0, 8.0),
    );
    let (p_before, p_after) = (mean_pose(pd, n, 1.0, 2.0), mean_pose(pd, n, 7.0, 8.0));
    let deg = 1f64.to_radians();
    // The complete scheme holds the pose with and without the mass.
    let (ec_before, ec_after) = (dist(&c_before, q_ref), dist(&c_after, q_ref));
    assert!(
        ec_before < 0.2 * deg,
        "complete before the mass: {ec_before} rad"
    );
    assert!(
        ec_after < 0.2 * deg,
        "complete with the mass: {ec_after} rad"
    );
    // The PD alone (no gravity compensation) sags under the arm's weight
    // and the mass moves it further: a clearly larger offset.
    let ep_after = dist(&p_after, q_ref);
    assert!(ep_after > 2.0 * deg, "pd with the mass: {ep_after} rad");
    assert!(
        ep_after > 20.0 * ec_after,
        "pd {ep_after} vs complete {ec_after}"
    );
    let (moved_pd, moved_c) = (dist(&p_after, &p_before), dist(&c_after, &c_before));
    assert!(
        moved_pd > 0.5 * deg,
        "the mass moves the PD's pose by {moved_pd} rad"
    );
    assert!(
        moved_c < 0.1 * deg,
        "the mass moves the complete scheme's pose by {moved_c} rad"
    );
    assert!(
        moved_pd > 10.0 * moved_c,
        "pd moved {moved_pd}, complete {moved_c}"
    );
    Hold {
        complete_off: ec_after,
        complete_moved: moved_c,
        pd_off: ep_after,
        pd_moved: moved_pd,
    }
}
