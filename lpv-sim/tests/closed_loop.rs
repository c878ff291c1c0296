//! Closed-loop claims of the runtime, the baselines and the simulator on the
//! TIAGo head, each against an independent oracle where one exists.
//!
//! The gains are the closed-form reference set
//! ([`lpv_runtime::reference_gains`]); the runtime and simulator do
//! not depend on how the gains were obtained.

mod common;

use common::Head;
use lpv_model::{Design, LpvModel};
use lpv_runtime::baselines::PdGains;
use lpv_runtime::gains::GainSet;
use lpv_runtime::reference_gains::{reference_gains, ReferenceOptions};
use lpv_sim::scenario::Scenario;
use lpv_sim::{
    joint_box, simulate, ControllerKind, MeasurementFault, Setup, SimOptions, SimResult,
};
use nalgebra::Vector3;
use std::sync::OnceLock;

fn fixture() -> &'static Head {
    static F: OnceLock<Head> = OnceLock::new();
    F.get_or_init(|| {
        Head::load(|d, l| reference_gains(d, l, &ReferenceOptions::default()).unwrap())
    })
}

fn scenario(text: &str) -> Scenario {
    let f = fixture();
    Scenario::from_toml_str(text, "<test>", &joint_box(&f.design)).unwrap()
}

/// The LMI-synthesised, certified gain set of the shipped design.
fn synthesized_gains() -> &'static GainSet {
    static G: OnceLock<GainSet> = OnceLock::new();
    G.get_or_init(|| {
        let f = fixture();
        common::certified_gains(&f.design, &f.lpv)
    })
}

fn run(s: &Scenario, kind: ControllerKind, opt: &SimOptions) -> SimResult {
    run_with(&fixture().gains, s, kind, opt)
}

fn run_with(gains: &GainSet, s: &Scenario, kind: ControllerKind, opt: &SimOptions) -> SimResult {
    let f = fixture();
    simulate(
        Setup {
            design: &f.design,
            lpv: &f.lpv,
            gains,
        },
        s,
        kind,
        opt,
    )
    .unwrap()
}

/// Mean of column `name` over the rows with `t ∈ [t0, t1)`.
fn mean(r: &SimResult, name: &str, t0: f64, t1: f64) -> f64 {
    let t = r.trace.column("t").unwrap();
    let v = r.trace.column(name).unwrap();
    let sel: Vec<f64> = t
        .iter()
        .zip(&v)
        .filter(|(t, _)| **t >= t0 && **t < t1)
        .map(|(_, v)| *v)
        .collect();
    sel.iter().sum::<f64>() / sel.len() as f64
}

/// Static equilibrium of the servo PD on the tilt joint under gravity and an
/// optional downward force at the link-2 CoM: solves
/// `K_p (q_r − q₂) = G₂(q) − τ_F,2(q)` for q₂ (pan at `q1`) by bisection on
/// the robot-urdf dynamics. The independent oracle of the PD offsets.
fn pd_tilt_equilibrium(q1: f64, q2_ref: f64, kp: f64, force_n: f64) -> f64 {
    let f = fixture();
    let m = &f.design.robot.model;
    let mut d = robot_urdf::Data::new(m);
    let body = m.body_index("head_2_link").unwrap();
    let com = m.body_com(body).unwrap();
    let mut residual = |q2: f64| {
        let q = [q1, q2];
        let g = robot_urdf::gravity(m, &mut d, &q).unwrap()[1];
        let tf = robot_urdf::external_force_torques(
            m,
            &mut d,
            &q,
            body,
            &com,
            &Vector3::new(0.0, 0.0, -force_n),
        )
        .unwrap()[1];
        kp * (q2_ref - q2) - (g - tf)
    };
    let (mut lo, mut hi) = (q2_ref - 1.5, q2_ref + 0.5);
    assert!(residual(lo) > 0.0 && residual(hi) < 0.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if residual(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// No force, T.1 steps: every controller reaches each step level; the LPV
/// controllers (which compensate gravity) with a small steady error, the
/// PD alone with the gravity offset its stiffness predicts (static
/// equilibrium oracle) on the tilt and a small error on the pan.
#[test]
fn t1_steps_every_controller_tracks() {
    let f = fixture();
    // T.1's levels with 10 s holds (the shipped t1_steps.toml holds 5 s, the
    // paper's reading, within which the slow controller, settling in up to
    // 20 s, does not reach the 2 % band): this test is about reaching the
    // levels, not the paper's timing.
    let s = scenario(
        r#"
duration = 25.0
[reference]
q = [
  "-0.5*q1_min*if(t/20 - floor(t/20) < 0.5, 1, -1)",
  "0.5*q2_max*if((t-5)/20 - floor((t-5)/20) < 0.5, 1, -1)",
]
"#,
    );
    let opt = SimOptions {
        duration: Some(25.0),
        ..SimOptions::default()
    };
    let pd = PdGains::from_design(&f.design).unwrap();
    // Each level is held 10 s; check each joint over the last 0.5 s of its
    // full holds: (joint, window, level).
    let lvl1 = 0.5 * 75f64.to_radians();
    let lvl2 = 0.5 * 45f64.to_radians();
    let holds = [
        (1, 9.5, 10.0, lvl1),
        (1, 19.5, 20.0, -lvl1),
        (2, 14.5, 15.0, lvl2),
        (2, 24.5, 25.0, -lvl2),
    ];
    for kind in ControllerKind::ALL {
        let r = run(&s, kind, &opt);
        for &(j, t0, t1, level) in &holds {
            let q = mean(&r, &format!("q{j}"), t0, t1);
            let e = (q - level).to_degrees();
            if kind == ControllerKind::Pd && j == 2 {
                let q1 = mean(&r, "q1", t0, t1);
                let q2_eq = pd_tilt_equilibrium(q1, level, pd.kp[1], 0.0);
                assert!(
                    e.abs() > 3.0,
                    "pd: the tilt should sag under gravity, error {e:.3} deg"
                );
                assert!(
                    (q - q2_eq).abs().to_degrees() < 0.1,
                    "pd: tilt {:.3} deg vs static equilibrium {:.3} deg at t={t1}",
                    q.to_degrees(),
                    q2_eq.to_degrees()
                );
            } else {
                // The design's settling band: κ = 2 % of the step (75° pan, 45° tilt).
                let band = 0.02 * (2.0 * level.abs()).to_degrees();
                assert!(
                    e.abs() < band,
                    "{}: joint {j} steady error {e:.3} deg at t={t1} (band {band:.2})",
                    kind.name()
                );
            }
        }
        assert!(r
            .trace
            .column("tau1")
            .unwrap()
            .iter()
            .all(|t| t.is_finite() && t.abs() <= 6.0));
    }
}

const MASS_SCENARIO: &str = r#"
    duration = 12.0
    [reference]
    q = ["0.3", "0.2"]
    [force]
    link = "head_2_link"
    point = "com"
    magnitude = "9.81*(0.5 - 0.5*cos(pi*clamp(t - 2, 0, 1)))"
    angle_deg = "0"
"#;

/// A constant 1 kg mass: the PD alone keeps the tilt offset that the static
/// equilibrium predicts; the complete scheme removes it, and its τ̂_F
/// converges to the true joint torque `Jᵀ F` of the force.
#[test]
fn mass_force_pd_offset_complete_removes_it() {
    let f = fixture();
    let s = scenario(MASS_SCENARIO);
    let opt = SimOptions::default();
    let pd = PdGains::from_design(&f.design).unwrap();
    let r = run(&s, ControllerKind::Pd, &opt);
    let q2 = mean(&r, "q2", 11.0, 12.0);
    let q2_eq = pd_tilt_equilibrium(0.3, 0.2, pd.kp[1], 9.81);
    assert!(
        (0.2 - q2).to_degrees() > 10.0,
        "pd offset only {:.2} deg",
        (0.2 - q2).to_degrees()
    );
    assert!(
        (q2 - q2_eq).abs().to_degrees() < 0.1,
        "pd tilt {:.3} deg vs oracle {:.3} deg",
        q2.to_degrees(),
        q2_eq.to_degrees()
    );

    for kind in [
        ControllerKind::Complete,
        ControllerKind::PdAc,
        ControllerKind::Ekf,
    ] {
        let r = run(&s, kind, &opt);
        let e2 = (mean(&r, "q2", 11.0, 12.0) - 0.2).to_degrees();
        assert!(
            e2.abs() < 0.05,
            "{}: tilt offset {e2:.4} deg under the mass",
            kind.name()
        );
        // τ̂_F vs the true Jᵀ F (noise-free ground truth), averaged over the last second.
        let (est, truth) = (
            mean(&r, "tau_f_hat2", 11.0, 12.0),
            mean(&r, "tau_f2", 11.0, 12.0),
        );
        assert!(truth < -0.3, "the mass should load the tilt: {truth}");
        assert!(
            (est - truth).abs() < 0.01 * truth.abs(),
            "{}: tau_f_hat2 {est:.5} vs true {truth:.5}",
            kind.name()
        );
        // The vertical force exerts no torque on the vertical pan axis.
        assert!(mean(&r, "tau_f_hat1", 11.0, 12.0).abs() < 2e-3);
    }
}

/// RUIO: from a wrong initial estimate of the (unmeasured) pan velocity,
/// with a force that loads the pan joint, the estimate converges — the
/// initial-state error dies out (compared with the same-seed run started from
/// the true state) — and then stays within a bounded band around the truth.
///
/// With the reference observer (partial decoupling, see
/// `runtime::reference_gains`) the band includes a small bias proportional
/// to the pan torque of the force; an exactly decoupled RUIO would not have it.
#[test]
fn ruio_pan_velocity_converges_with_force() {
    pan_velocity_converges_with_force(&fixture().gains);
}

/// The same with the LMI-synthesised RUIO (tilt torque decoupled, pan torque
/// left to Q_o and the disturbance observer; docs/paper-readings.md, "The RUIO's unknown input").
#[test]
fn synthesized_ruio_pan_velocity_converges_with_force() {
    pan_velocity_converges_with_force(synthesized_gains());
}

fn pan_velocity_converges_with_force(gains: &GainSet) {
    let s = scenario(
        r#"
        duration = 10.0
        [reference]
        q = ["0.8*sin(0.5*t)", "0.2"]
        [force]
        link = "head_2_link"
        magnitude = "8"
        angle_deg = "45"
        "#,
    );
    let wrong = SimOptions {
        initial_estimate: Some(vec![1.0, 0.0, 0.0, 0.0]),
        ..SimOptions::default()
    };
    let a = run_with(gains, &s, ControllerKind::Complete, &wrong);
    let b = run_with(gains, &s, ControllerKind::Complete, &SimOptions::default());
    assert!(
        (a.trace.at(0, "qd_hat1").unwrap() - 1.0).abs() < 0.1,
        "the run starts from the wrong estimate"
    );
    // The force does load the pan joint once q1 ≠ 0.
    let tf1 = a.trace.column("tau_f1").unwrap();
    assert!(tf1.iter().map(|v| v.abs()).fold(0.0, f64::max) > 0.1);
    let err = |r: &SimResult| -> Vec<f64> {
        let (h, q) = (
            r.trace.column("qd_hat1").unwrap(),
            r.trace.column("qd1").unwrap(),
        );
        h.iter().zip(&q).map(|(x, y)| x - y).collect()
    };
    let (ea, eb) = (err(&a), err(&b));
    let t = a.trace.column("t").unwrap();
    let late = |k: usize| t[k] >= 0.5;
    let conv = (0..t.len())
        .filter(|&k| late(k))
        .map(|k| (ea[k] - eb[k]).abs())
        .fold(0.0, f64::max);
    assert!(
        conv < 0.02,
        "initial-state error still {conv:.4} rad/s after 0.5 s"
    );
    let band = (0..t.len())
        .filter(|&k| late(k))
        .map(|k| ea[k].abs())
        .fold(0.0, f64::max);
    assert!(
        band < 0.1,
        "pan velocity estimate error {band:.4} rad/s after 0.5 s"
    );
    let est = a.metrics.estimate_rmse.as_ref().unwrap();
    assert_eq!(est.velocities[0].0, "qd1");
    assert!(
        est.velocities[0].1 < 4.0,
        "qd1 RMSE {:.3} deg/s",
        est.velocities[0].1
    );
}

/// NaN and ∞ measurements: no NaN torque, torques within limits, fault
/// flagged exactly during the bad samples, recovery afterwards.
#[test]
fn bad_measurements_are_flagged_and_recovered() {
    let f = fixture();
    let s = Scenario::from_file(
        concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/t2_mass.toml"),
        &joint_box(&f.design),
    )
    .unwrap();
    let faults = vec![
        MeasurementFault {
            start: 3.0,
            end: 3.5,
            output: 1,
            value: f64::NAN,
        },
        MeasurementFault {
            start: 6.0,
            end: 6.05,
            output: 0,
            value: f64::INFINITY,
        },
        MeasurementFault {
            start: 27.0,
            end: 27.3,
            output: 2,
            value: f64::NEG_INFINITY,
        },
    ];
    let base = SimOptions {
        duration: Some(32.0),
        ..SimOptions::default()
    };
    let bad = SimOptions {
        faults: faults.clone(),
        ..base.clone()
    };
    for kind in [
        ControllerKind::Complete,
        ControllerKind::Ekf,
        ControllerKind::PdAc,
    ] {
        let clean = run(&s, kind, &base);
        let r = run(&s, kind, &bad);
        let t = r.trace.column("t").unwrap();
        let fault = r.trace.column("fault").unwrap();
        for i in 1..=2 {
            for v in r.trace.column(&format!("tau{i}")).unwrap() {
                assert!(
                    v.is_finite() && v.abs() <= 6.0,
                    "{}: torque {v}",
                    kind.name()
                );
            }
        }
        for (k, tk) in t.iter().enumerate() {
            let in_window = faults.iter().any(|f| *tk >= f.start && *tk < f.end);
            assert_eq!(
                fault[k] > 0.5,
                in_window,
                "{}: fault flag at t = {tk}",
                kind.name()
            );
        }
        if kind != ControllerKind::Ekf {
            let rec = r.trace.column("recovered").unwrap();
            assert_eq!(
                rec.iter().filter(|v| **v > 0.5).count(),
                3,
                "{}: one recovery per fault window",
                kind.name()
            );
        }
        // Recovered: one second after the last fault the run is back on the clean one.
        for i in 1..=2 {
            let q = format!("q{i}");
            let qa = r.trace.column(&q).unwrap();
            let qb = clean.trace.column(&q).unwrap();
            let worst = t
                .iter()
                .zip(qa.iter().zip(&qb))
                .filter(|(t, _)| **t >= 28.5)
                .map(|(_, (a, b))| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(
                worst.to_degrees() < 0.2,
                "{}: joint {i} off the clean run by {:.3} deg after recovery",
                kind.name(),
                worst.to_degrees()
            );
        }
    }
}

/// Same seed, bit-identical trace and metrics (and CSV bytes); another seed differs.
#[test]
fn same_seed_is_bit_identical() {
    let f = fixture();
    let s = Scenario::from_file(
        concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/t2_variant.toml"),
        &joint_box(&f.design),
    )
    .unwrap();
    let opt = SimOptions {
        seed: 7,
        duration: Some(25.0),
        ..SimOptions::default()
    };
    let meta = lpv_sim::RunMeta {
        lpvkit_version: "test".into(),
        design_hash: "h".into(),
        seed: 7,
        scenario: "t2_variant".into(),
        controller: "complete".into(),
        gains: "reference".into(),
    };
    for kind in [ControllerKind::Complete, ControllerKind::Ekf] {
        let a = run(&s, kind, &opt);
        let b = run(&s, kind, &opt);
        assert!(a
            .trace
            .values
            .iter()
            .zip(&b.trace.values)
            .all(|(x, y)| x.to_bits() == y.to_bits()));
        assert_eq!(a.metrics, b.metrics);
        let (mut ca, mut cb) = (Vec::new(), Vec::new());
        a.trace.write_csv(&mut ca, &meta).unwrap();
        b.trace.write_csv(&mut cb, &meta).unwrap();
        assert_eq!(ca, cb);
        assert_eq!(
            a.metrics.to_json(&meta).to_string(),
            b.metrics.to_json(&meta).to_string()
        );
        let c = run(
            &s,
            kind,
            &SimOptions {
                seed: 8,
                ..opt.clone()
            },
        );
        assert_ne!(a.metrics.rmse_deg, c.metrics.rmse_deg);
    }
}

/// A design without shifting (`controller.shifting = false`: one region, one
/// gain per scheduling vertex) runs in the complete scheme and settles on steps
/// (its one region spans the whole 0.5–20 s settling range, so it is given 40 s).
#[test]
fn non_shifting_design_runs_the_complete_scheme() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../designs/tiago_head.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let line = "shifting = true ";
    assert!(
        text.contains(line),
        "the shipped design changed; update this test"
    );
    let design = Design::from_toml_str(
        &text.replacen(line, "shifting = false ", 1),
        std::path::Path::new(path),
    )
    .unwrap();
    let lpv = LpvModel::from_design(&design).unwrap();
    let gains = common::certified_gains(&design, &lpv);
    assert!(gains.controller.shifting.names.is_empty());
    let s = Scenario::from_toml_str(
        r#"
        duration = 40.0
        [reference]
        q = ["if(t < 1, 0, 0.3)", "if(t < 1, 0, -0.2)"]
        "#,
        "<test>",
        &joint_box(&design),
    )
    .unwrap();
    let r = simulate(
        Setup {
            design: &design,
            lpv: &lpv,
            gains: &gains,
        },
        &s,
        ControllerKind::Complete,
        &SimOptions::default(),
    )
    .unwrap();
    for (j, want) in [(1, 0.3), (2, -0.2)] {
        let q = mean(&r, &format!("q{j}"), 35.0, 40.0);
        assert!((q - want).abs() < 0.01, "q{j} settles at {q}, not {want}");
    }
}
