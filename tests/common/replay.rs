//! Replay equivalence in process (issue 15, item 5) for a design whose
//! controller reads the reference's derivatives (`feedforward =
//! "trajectory"`), which a trace does not carry: they are recomputed here as
//! the simulator computes them, central differences of the scenario's
//! reference at `t ± Ts`.
#![allow(dead_code)]

use lpv_model::LpvModel;
use lpv_runtime::Controller;
use lpv_sim::scenario::Scenario;
use lpv_sim::Trace;
use lpv_synth::SynthOutput;

/// Replays `trace` (a run of the complete scheme on `scenario` with the
/// gains of `out`) through a [`Controller`] loaded from the controller.json
/// text `lpvkit synth` would write for `out`: reset at the scenario's initial
/// state, then per row the trace's `y` and `q_ref` and, before the step, the
/// reference derivatives. Asserts each torque to 1e-9 relative and returns
/// the largest relative difference and the largest torque.
pub fn replay_with_reference_derivatives(
    model: &LpvModel,
    out: &SynthOutput,
    urdf: &std::path::Path,
    scenario: &Scenario,
    trace: &Trace,
) -> (f64, f64) {
    let urdf_text = std::fs::read_to_string(urdf).unwrap_or_else(|e| panic!("{e}"));
    let text = lpv_synth::export::controller_file(&out.gains, model, &urdf_text, "robot.urdf")
        .and_then(|f| f.to_json_string())
        .unwrap_or_else(|e| panic!("{e}"));
    let mut ctl = Controller::from_json_str(&text).unwrap_or_else(|e| panic!("{e}"));
    let (ny, nr, nu) = (ctl.n_y(), ctl.n_ref(), ctl.n_u());
    let col = |name: String| {
        trace
            .column(&name)
            .unwrap_or_else(|| panic!("trace has no column `{name}`"))
    };
    let ys: Vec<Vec<f64>> = (1..=ny).map(|i| col(format!("y{i}"))).collect();
    let refs: Vec<Vec<f64>> = (1..=nr).map(|i| col(format!("q_ref{i}"))).collect();
    let taus: Vec<Vec<f64>> = (1..=nu).map(|i| col(format!("tau{i}"))).collect();
    let x0: Vec<f64> = scenario
        .initial_qd
        .iter()
        .chain(&scenario.initial_q)
        .copied()
        .collect();
    ctl.reset_state(&x0).unwrap_or_else(|e| panic!("{e}"));
    let ts = model.ts;
    let (mut y, mut q_r, mut tau) = (vec![0.0; ny], vec![0.0; nr], vec![0.0; nu]);
    let (mut prev, mut next) = (vec![0.0; nr], vec![0.0; nr]);
    let (mut qd_r, mut qdd_r) = (vec![0.0; nr], vec![0.0; nr]);
    let (mut worst, mut peak) = (0.0f64, 0.0f64);
    for k in 0..taus[0].len() {
        for (v, c) in y.iter_mut().zip(&ys) {
            *v = c[k];
        }
        for (v, c) in q_r.iter_mut().zip(&refs) {
            *v = c[k];
        }
        let t = k as f64 * ts;
        scenario.reference_into(t - ts, &mut prev);
        scenario.reference_into(t + ts, &mut next);
        for i in 0..nr {
            qd_r[i] = (next[i] - prev[i]) / (2.0 * ts);
            qdd_r[i] = (next[i] - 2.0 * q_r[i] + prev[i]) / (ts * ts);
        }
        ctl.set_reference_derivatives(&qd_r, &qdd_r);
        ctl.step(&y, &q_r, &mut tau)
            .unwrap_or_else(|e| panic!("{e}"));
        for (i, (got, c)) in tau.iter().zip(&taus).enumerate() {
            let want = c[k];
            let rel = (got - want).abs() / want.abs().max(f64::MIN_POSITIVE);
            assert!(
                *got == want || rel <= 1e-9,
                "row {k} tau{}: replay {got} vs trace {want} (relative {rel:e})",
                i + 1
            );
            if *got != want {
                worst = worst.max(rel);
            }
            peak = peak.max(want.abs());
        }
    }
    (worst, peak)
}
