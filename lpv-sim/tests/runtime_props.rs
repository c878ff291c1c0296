//! The complete control step (RUIO + DO + shifting law + compensation +
//! saturation) under bad inputs, as property tests.
//!
//! 1. Open loop: thousands of steps of measurements mixing good values with
//!    NaN, ±∞, huge values, values far outside the joint limits and sudden
//!    jumps, and bad references: the commanded torque is always finite and
//!    within `|τ_i| ≤ ū_i`, every non-finite measurement or reference raises
//!    `FAULT`, the first good step after one raises `RECOVERED`.
//! 2. Closed loop with the simulator's plant (the nonlinear Newton–Euler
//!    model, `sim::simulate`), with windows of such bad measurements injected
//!    into `y`: the same torque bounds at every step, `FAULT` at every step of
//!    a non-finite window, and once good measurements return the estimate
//!    and the tracking re-converge to those of the fault-free run.
//!
//! The gains are the LMI-synthesised, certified gain set of the shipped
//! design (one synthesis per test binary, a few seconds in release).
//! Allocation-freedom of the step is asserted in `tests/alloc.rs`.

mod common;

use lpv_model::{Design, LpvModel};
use lpv_runtime::gains::GainSet;
use lpv_runtime::{self as runtime, ControlLaw, RuntimeData, RuntimeModel, StepFlags};
use lpv_sim::scenario::Scenario;
use lpv_sim::{self as sim, ControllerKind, MeasurementFault, SimOptions, SimResult};
use proptest::prelude::*;
use std::sync::OnceLock;

struct Fixture {
    design: Design,
    lpv: LpvModel,
    gains: GainSet,
    scenario: Scenario,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
        // The LMI-synthesised, certified gains of the shipped design.
        let common::Head { design, lpv, gains } = common::Head::load(common::certified_gains);
        let scenario = Scenario::from_file(
            format!("{root}/scenarios/t2_curves.toml"),
            &sim::joint_box(&design),
        )
        .expect("scenario");
        Fixture {
            design,
            lpv,
            gains,
            scenario,
        }
    })
}

/// A bad (or good) value of one measured output, relative to its true value.
#[derive(Debug, Clone, Copy)]
enum Bad {
    Nan,
    PosInf,
    NegInf,
    /// A huge finite value (±1e300, ±1e12).
    Huge(f64),
    /// Far outside the joint box (±10 rad / ±1000 rad/s).
    OutOfLimits(f64),
    /// A sudden jump of the true value by this much.
    Jump(f64),
}

impl Bad {
    fn value(self, truth: f64) -> f64 {
        match self {
            Bad::Nan => f64::NAN,
            Bad::PosInf => f64::INFINITY,
            Bad::NegInf => f64::NEG_INFINITY,
            Bad::Huge(v) | Bad::OutOfLimits(v) => v,
            Bad::Jump(d) => truth + d,
        }
    }
}

fn bad() -> impl Strategy<Value = Bad> {
    prop_oneof![
        Just(Bad::Nan),
        Just(Bad::PosInf),
        Just(Bad::NegInf),
        prop::sample::select(vec![1e300, -1e300, 1e12, -1e12, f64::MAX, -f64::MAX])
            .prop_map(Bad::Huge),
        prop::sample::select(vec![10.0, -10.0, 1000.0, -1000.0]).prop_map(Bad::OutOfLimits),
        (-1.5f64..1.5).prop_map(Bad::Jump),
    ]
}

fn assert_torque_ok(tau: &[f64], u_max: &[f64], k: usize) {
    for (i, (t, u)) in tau.iter().zip(u_max).enumerate() {
        assert!(t.is_finite(), "step {k}: τ{} = {t} is not finite", i + 1);
        assert!(
            t.abs() <= *u,
            "step {k}: |τ{}| = {} exceeds ū = {u}",
            i + 1,
            t.abs()
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]

    /// Open loop: 3000 steps per case of a smooth measured trajectory with
    /// random bad samples and bad references.
    #[test]
    fn step_torque_is_finite_and_bounded(
        events in prop::collection::vec((0usize..3000, 0usize..3, bad(), 1usize..40), 1..30),
        bad_refs in prop::collection::vec((0usize..3000, prop::sample::select(vec![f64::NAN, f64::INFINITY, -1e308])), 0..5),
        shifting in any::<bool>(),
    ) {
        let f = fixture();
        let law = if shifting { ControlLaw::Shifting } else { ControlLaw::Static("fast".into()) };
        let model = RuntimeModel::from_lpv(&f.gains, &f.lpv, law).expect("runtime model");
        let mut data = RuntimeData::new(&model);
        let ny = model.ny;
        let mut y = vec![0.0; ny];
        let mut seen_fault = false;
        // Plausibility intervals of y = [qd2, q1, q2] (selection rows of C).
        let (lo, hi) = (&f.lpv.state_min, &f.lpv.state_max);
        let widen = |j: usize| (lo[j] - 0.5 * (hi[j] - lo[j]), hi[j] + 0.5 * (hi[j] - lo[j]));
        let plaus = [widen(1), widen(2), widen(3)];
        for k in 0..3000 {
            let t = k as f64 * model.ts;
            // y = [qd2, q1, q2] of a smooth trajectory inside the box.
            let truth = [0.3 * (0.7 * t).cos(), 0.5 * (0.4 * t).sin(), 0.3 * (0.7 * t).sin()];
            y.copy_from_slice(&truth[..ny]);
            for &(start, out, b, len) in &events {
                if k >= start && k < start + len {
                    y[out % ny] = b.value(truth[out % ny]);
                }
            }
            // A measurement is bad when it is non-finite or outside the
            // plausibility box (the design's state box widened by half its
            // width on each side, `RuntimeModel::set_state_box`); judged on
            // the value finally written (events may overlap).
            let non_finite = y.iter().zip(&plaus).any(|(v, (lo, hi))| !(v.is_finite() && v >= lo && v <= hi));
            let mut q_r = [0.4 * (0.1 * t).sin(), 0.2];
            let mut bad_ref = false;
            for &(at, v) in &bad_refs {
                if k == at {
                    q_r[0] = v;
                    bad_ref = !v.is_finite();
                }
            }
            let was_faulted = seen_fault;
            let tau = runtime::step(&model, &mut data, &y, &q_r).to_vec();
            assert_torque_ok(&tau, &model.u_max, k);
            let flags = data.flags;
            if non_finite || bad_ref {
                prop_assert!(flags.contains(StepFlags::FAULT), "step {}: bad input {:?}/{:?} not flagged ({:?})", k, y, q_r, flags);
            }
            if non_finite {
                seen_fault = true;
            } else if was_faulted {
                prop_assert!(flags.contains(StepFlags::RECOVERED), "step {}: first good step after a fault not flagged RECOVERED", k);
                seen_fault = false;
            }
            prop_assert!(data.x_hat.iter().all(|v| v.is_finite()), "step {}: the estimate is not finite", k);
        }
    }
}

fn run(faults: Vec<MeasurementFault>, duration: f64) -> SimResult {
    let f = fixture();
    let setup = sim::Setup {
        design: &f.design,
        lpv: &f.lpv,
        gains: &f.gains,
    };
    let opt = SimOptions {
        seed: 7,
        duration: Some(duration),
        faults,
        ..SimOptions::default()
    };
    sim::simulate(setup, &f.scenario, ControllerKind::Complete, &opt).expect("simulation runs")
}

const DURATION: f64 = 12.0;
const LAST_FAULT_END: f64 = 7.0;
/// The window over which re-convergence is judged.
const SETTLED: f64 = 10.0;

/// Largest |estimate − truth| and |q − q_ref| over the rows with `t ≥ from`.
fn errors_after(r: &SimResult, from: f64) -> (f64, f64, f64) {
    let t = r.trace.column("t").expect("t");
    let col = |s: &str| r.trace.column(s).unwrap_or_else(|| panic!("column {s}"));
    let (mut eq, mut eqd, mut etrack) = (0.0f64, 0.0f64, 0.0f64);
    for i in 1..=2 {
        let (q, qh, qd, qdh, qr) = (
            col(&format!("q{i}")),
            col(&format!("q_hat{i}")),
            col(&format!("qd{i}")),
            col(&format!("qd_hat{i}")),
            col(&format!("q_ref{i}")),
        );
        for k in 0..t.len() {
            if t[k] >= from {
                eq = eq.max((qh[k] - q[k]).abs());
                eqd = eqd.max((qdh[k] - qd[k]).abs());
                etrack = etrack.max((q[k] - qr[k]).abs());
            }
        }
    }
    (eq, eqd, etrack)
}

fn baseline() -> &'static (SimResult, (f64, f64, f64)) {
    static B: OnceLock<(SimResult, (f64, f64, f64))> = OnceLock::new();
    B.get_or_init(|| {
        let r = run(vec![], DURATION);
        let e = errors_after(&r, SETTLED);
        (r, e)
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, failure_persistence: None, ..ProptestConfig::default() })]

    /// Closed loop on the nonlinear plant with windows of bad measurements
    /// (1200 control steps per case).
    #[test]
    fn closed_loop_survives_bad_measurements_and_reconverges(
        windows in prop::collection::vec((0.2f64..LAST_FAULT_END, 0.01f64..1.0, 0usize..3, bad()), 1..6),
    ) {
        let f = fixture();
        let faults: Vec<MeasurementFault> = windows
            .iter()
            .map(|&(start, len, output, b)| {
                let value = match b {
                    // A jump relative to a typical value of the output (the simulator injects constants).
                    Bad::Jump(d) => d,
                    other => other.value(0.0),
                };
                MeasurementFault { start, end: (start + len).min(LAST_FAULT_END), output, value }
            })
            .collect();
        let r = run(faults.clone(), DURATION);
        let u_max = &f.design.model.tau_max;
        let t = r.trace.column("t").expect("t");
        let fault = r.trace.column("fault").expect("fault column");
        let taus = [r.trace.column("tau1").expect("tau1"), r.trace.column("tau2").expect("tau2")];
        for k in 0..t.len() {
            assert_torque_ok(&[taus[0][k], taus[1][k]], u_max, k);
            // The simulator applies the windows in order, so where windows on one
            // output overlap the last one decides the measured value.
            for out in 0..3 {
                let applied = faults
                    .iter()
                    .rfind(|w| w.output == out && t[k] >= w.start && t[k] < w.end);
                if let Some(w) = applied {
                    if !w.value.is_finite() {
                        prop_assert!(fault[k] > 0.5, "t = {}: non-finite y[{}] not flagged", t[k], w.output);
                    }
                }
            }
        }
        let (eq, eqd, etrack) = errors_after(&r, SETTLED);
        let (_, (bq, bqd, btrack)) = baseline();
        // Re-converged: within a small multiple of the fault-free run's errors
        // (plus a floor of the sensor-noise scale).
        prop_assert!(eq <= 3.0 * bq + 1e-3, "position estimate error {} rad after recovery (fault-free {})", eq, bq);
        prop_assert!(eqd <= 3.0 * bqd + 1e-2, "velocity estimate error {} rad/s after recovery (fault-free {})", eqd, bqd);
        prop_assert!(etrack <= 1.5 * btrack + 2e-3, "tracking error {} rad after recovery (fault-free {})", etrack, btrack);
    }
}

/// The fault-free closed loop itself converges (the oracle of the property above).
#[test]
fn fault_free_closed_loop_tracks() {
    let (r, (eq, eqd, etrack)) = baseline();
    assert_eq!(r.metrics.fault_steps, 0);
    assert!(
        *eq < 5e-3 && *eqd < 5e-2,
        "fault-free estimate errors {eq} rad, {eqd} rad/s"
    );
    assert!(*etrack < 0.05, "fault-free tracking error {etrack} rad");
}
