//! The arm baselines in closed loop on the nonlinear URDF plant
//! (`lpv_runtime::baselines`, `sim::simulate_baseline`): PD with gravity
//! compensation holds a pose the joint PD cannot (and the PD's offset is the
//! static balance `K_p e = G(q)`, recomputed with robot-urdf); computed
//! torque on the exact model tracks a smooth reference to the limit of the
//! sampling (the error shrinks with Ts); on the TIAGo head, whose pan
//! velocity is not measured, its filtered backward difference; faults; and
//! the no-gain-set path gives the same runs as the full one.
#![allow(clippy::print_stderr)]

use lpv_model::{Design, LpvModel};
use lpv_runtime::baselines::{
    computed_torque_reset, computed_torque_step, ComputedTorqueData, ComputedTorqueModel, PdGains,
    PdGravityModel,
};
use lpv_runtime::reference_gains::{reference_gains, ReferenceOptions};
use lpv_runtime::StepFlags;
use lpv_sim::scenario::Scenario;
use lpv_sim::{self as sim, ControllerKind, SimOptions, SimResult};
use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

fn design(name: &str) -> Design {
    Design::from_file(root().join("designs").join(name)).unwrap_or_else(|e| panic!("{e}"))
}

fn scenario(design: &Design, text: &str) -> Scenario {
    Scenario::from_toml_str(text, "<test>", &sim::joint_box(design))
        .unwrap_or_else(|e| panic!("{e}"))
}

fn run(design: &Design, s: &Scenario, kind: ControllerKind, noise: f64) -> SimResult {
    let opt = SimOptions {
        noise_scale: noise,
        seed: 3,
        ..SimOptions::default()
    };
    sim::simulate_baseline(design, s, kind, &opt).unwrap_or_else(|e| panic!("{e}"))
}

fn last(r: &SimResult, col: &str) -> f64 {
    r.trace.at(r.trace.rows - 1, col).unwrap()
}

const ARM3_POSE: [f64; 3] = [0.3, 0.5, -0.8];

/// `pd-g` holds the arm6 pick pose (noise-free: to 1e-6 rad) where the joint
/// PD sags; and on the TIAGo head, whose tilt PD (Table 7) sags inside its
/// box, the PD's final offset is the static balance `K_p (q_r − q) = G(q)`
/// at its final pose, evaluated independently with robot-urdf, while pd-g
/// has none. (Not on `designs/arm3.toml`: its PD's sampled loop is unstable
/// at the pose, spectral radius 1.34 by `pd_sampled_loop_radius`; the PD
/// alone is held by the shoulder's stop, and pd-g limit-cycles.)
#[test]
fn pd_g_holds_a_pose_against_gravity_that_pd_cannot() {
    let d = design("arm6.toml");
    let pose = [0.5, 0.3, -0.6, 0.4, 0.5, 0.2];
    let s = scenario(
        &d,
        &format!(
            "duration = 6.0\n[initial]\nq = {pose:?}\n[reference]\nq = {:?}\n",
            pose.map(|v| v.to_string())
        ),
    );
    let pd = run(&d, &s, ControllerKind::Pd, 0.0);
    let pdg = run(&d, &s, ControllerKind::PdG, 0.0);
    let off = |r: &SimResult, pose: &[f64]| {
        (0..pose.len())
            .map(|i| (pose[i] - last(r, &format!("q{}", i + 1))).abs())
            .fold(0.0, f64::max)
    };
    let (e_pd, e_pdg) = (off(&pd, &pose), off(&pdg, &pose));
    eprintln!(
        "arm6 hold without a mass: pd off by {:.2} deg, pd-g by {:.2e} deg",
        e_pd.to_degrees(),
        e_pdg.to_degrees()
    );
    assert!(
        e_pd > 1f64.to_radians(),
        "the PD alone sags by more than 1 deg"
    );
    assert!(e_pdg < 1e-6, "pd-g off by {e_pdg} rad");
    // pd-g logs the gravity effect −G(q) it compensates.
    assert!(last(&pdg, "g_hat2").abs() > 0.1);

    // The head: hold q = (0, 0) for 10 s.
    let h = design("tiago_head.toml");
    let s = scenario(&h, "duration = 10.0\n[reference]\nq = [\"0\", \"0\"]\n");
    let pd = run(&h, &s, ControllerKind::Pd, 0.0);
    let pdg = run(&h, &s, ControllerKind::PdG, 0.0);
    assert_eq!(pd.metrics.hard_stop_s, 0.0);
    let gains = PdGains::from_design(&h).unwrap();
    let q: Vec<f64> = (1..=2).map(|i| last(&pd, &format!("q{i}"))).collect();
    let mut data = robot_urdf::Data::new(&h.robot.model);
    let g = robot_urdf::gravity(&h.robot.model, &mut data, &q)
        .unwrap()
        .clone();
    for i in 0..2 {
        assert!(
            last(&pd, &format!("qd{}", i + 1)).abs() < 1e-6,
            "joint {i} still moves"
        );
        let lhs = gains.kp[i] * (0.0 - q[i]);
        assert!(
            (lhs - g[i]).abs() <= 1e-6 * g.amax().max(1e-3),
            "joint {i}: K_p e = {lhs} vs G = {}",
            g[i]
        );
    }
    assert!(q[1].abs() > 1f64.to_radians(), "the tilt sags: {}", q[1]);
    assert!(off(&pdg, &[0.0, 0.0]) < 1e-6);
    // pd-g on a constant reference is the PD plus G: with gravity switched
    // off both runs are the same.
    let mut flat = h.clone();
    flat.robot.model.set_gravity(nalgebra::Vector3::zeros());
    let a = run(&flat, &s, ControllerKind::Pd, 1.0);
    let b = run(&flat, &s, ControllerKind::PdG, 1.0);
    assert_eq!(a.trace.column("tau1"), b.trace.column("tau1"));
    assert_eq!(a.trace.column("q2"), b.trace.column("q2"));
}

/// A smooth reference that starts at rest at the scenario's initial pose.
fn smooth_text(duration: f64) -> String {
    format!(
        "duration = {duration}\n[initial]\nq = {ARM3_POSE:?}\n[reference]\nq = [\
         \"{} + 0.4*(1 - cos(1.5*t))\", \"{} - 0.3*(1 - cos(2.0*t))\", \"{} + 0.5*(1 - cos(1.2*t))\"]\n",
        ARM3_POSE[0], ARM3_POSE[1], ARM3_POSE[2]
    )
}

fn max_error(r: &SimResult, n: usize) -> f64 {
    (1..=n)
        .flat_map(|i| {
            let q = r.trace.column(&format!("q{i}")).unwrap();
            let qr = r.trace.column(&format!("q_ref{i}")).unwrap();
            q.into_iter()
                .zip(qr)
                .map(|(a, b)| (a - b).abs())
                .collect::<Vec<_>>()
        })
        .fold(0.0, f64::max)
}

/// Computed torque on the exact model, noise-free, tracks a smooth
/// reference to the limit of the sampling: the remaining error is that of
/// holding `τ(t_k)` over Ts while the reference moves on, first order in Ts
/// (halving Ts halves it: a consistent discretisation error, not a model
/// error); and it is far below pd-g's.
#[test]
fn computed_torque_tracks_to_the_sampling_limit() {
    let d = design("arm3.toml");
    let s = scenario(&d, &smooth_text(4.0));
    let ct = run(&d, &s, ControllerKind::ComputedTorque, 0.0);
    let pdg = run(&d, &s, ControllerKind::PdG, 0.0);
    let e10 = max_error(&ct, 3);
    let mut half = d.clone();
    half.model.ts = 0.005;
    let e5 = max_error(&run(&half, &s, ControllerKind::ComputedTorque, 0.0), 3);
    let e_pdg = max_error(&pdg, 3);
    eprintln!(
        "arm3 smooth reference, max |q - q_r|: computed torque {e10:.3e} rad at 10 ms, {e5:.3e} at 5 ms; pd-g {e_pdg:.3e}"
    );
    // First order in Ts: the torque is held while the reference moves on.
    assert!(e10 < 2e-3, "{e10}");
    let ratio = e5 / e10;
    assert!((0.4..0.6).contains(&ratio), "halving Ts: {e5} vs {e10}");
    assert!(e10 < 1e-2 * e_pdg, "{e10} vs pd-g {e_pdg}");
    assert_eq!(ct.metrics.saturation_s, vec![0.0; 3]);
}

/// The same through a CSV trajectory: the spline's derivatives feed the
/// feed-forward, and the tracking is as good as with the analytic reference.
#[test]
fn computed_torque_tracks_a_csv_trajectory() {
    let d = design("arm3.toml");
    let dir = std::env::temp_dir().join(format!("lpvkit-baselines-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut csv = String::from("t, q1, q2, q3\n");
    for k in 0..=40 {
        let t = 0.1 * k as f64;
        let _ = std::fmt::Write::write_fmt(
            &mut csv,
            format_args!(
                "{t}, {}, {}, {}\n",
                ARM3_POSE[0] + 0.4 * (1.0 - (1.5 * t).cos()),
                ARM3_POSE[1] - 0.3 * (1.0 - (2.0 * t).cos()),
                ARM3_POSE[2] + 0.5 * (1.0 - (1.2 * t).cos())
            ),
        );
    }
    std::fs::write(dir.join("smooth.csv"), csv).unwrap();
    std::fs::write(
        dir.join("smooth.toml"),
        "duration = 4.0\nreference.csv = \"smooth.csv\"\n",
    )
    .unwrap();
    let s = Scenario::from_file(dir.join("smooth.toml"), &sim::joint_box(&d)).unwrap();
    assert_eq!(s.initial_q, ARM3_POSE.to_vec());
    let ct = run(&d, &s, ControllerKind::ComputedTorque, 0.0);
    let e = max_error(&ct, 3);
    let e_expr = max_error(
        &run(
            &d,
            &scenario(&d, &smooth_text(4.0)),
            ControllerKind::ComputedTorque,
            0.0,
        ),
        3,
    );
    eprintln!("arm3 CSV trajectory, computed torque max |q - q_r| {e:.3e} rad (expressions: {e_expr:.3e})");
    assert!(e < 2.0 * e_expr + 1e-6, "{e} vs {e_expr}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The TIAGo head measures q̇₂, q₁, q₂ only: computed torque estimates q̇₁
/// by a filtered backward difference. With noise the estimate stays close
/// to the truth, and the loop tracks T.2; noise-free, the estimate is the
/// filter of the exact differences (an independent recomputation).
#[test]
fn computed_torque_on_the_head_estimates_the_pan_velocity() {
    let d = design("tiago_head.toml");
    let m = ComputedTorqueModel::from_design(&d).unwrap();
    assert!(!m.velocity_measured(0) && m.velocity_measured(1));
    let s =
        Scenario::from_file(root().join("scenarios/t2_curves.toml"), &sim::joint_box(&d)).unwrap();
    let opt = SimOptions {
        duration: Some(30.0),
        seed: 1,
        ..SimOptions::default()
    };
    let r = sim::simulate_baseline(&d, &s, ControllerKind::ComputedTorque, &opt).unwrap();
    let est = r
        .metrics
        .estimate_rmse
        .as_ref()
        .expect("velocity estimates");
    assert_eq!(est.velocities.len(), 1);
    assert!(est.tau_f.is_empty());
    let (name, qd1_rmse) = &est.velocities[0];
    eprintln!(
        "head T.2, computed torque: RMSE {:?} deg, {name} estimate RMSE {qd1_rmse:.4} deg/s",
        r.metrics.rmse_deg
    );
    assert_eq!(name, "qd1");
    // σ_p = 1e-4 rad: the raw difference has σ = √2·1e-4/Ts ≈ 0.81 deg/s.
    assert!(*qd1_rmse < 0.5, "{qd1_rmse} deg/s");
    assert!(
        r.metrics.rmse_deg.iter().all(|e| *e < 0.1),
        "{:?}",
        r.metrics.rmse_deg
    );

    // Noise-free: qd_hat1 is exactly the filter of the logged q1 differences.
    let opt0 = SimOptions {
        duration: Some(2.0),
        noise_scale: 0.0,
        ..SimOptions::default()
    };
    let r0 = sim::simulate_baseline(&d, &s, ControllerKind::ComputedTorque, &opt0).unwrap();
    let q1 = r0.trace.column("q1").unwrap();
    let qd_hat = r0.trace.column("qd_hat1").unwrap();
    let (ts, a) = (d.model.ts, m.alpha);
    let mut v = s.initial_qd[0];
    for k in 1..q1.len() {
        v = a * v + (1.0 - a) * (q1[k] - q1[k - 1]) / ts;
        assert!(
            (v - qd_hat[k]).abs() < 1e-12,
            "step {k}: {v} vs {}",
            qd_hat[k]
        );
    }
}

/// A bad measurement holds the last good value and flags a fault; the torque
/// stays finite and within its limits, and tracking resumes.
#[test]
fn computed_torque_rides_through_bad_measurements() {
    let d = design("tiago_head.toml");
    let m = ComputedTorqueModel::from_design(&d).unwrap();
    let mut data = ComputedTorqueData::new(&m);
    computed_torque_reset(&m, &mut data, &[0.0, 0.0, 0.1, -0.1]);
    let q_r = [0.1, -0.1];
    let z = [0.0, 0.0];
    computed_torque_step(&m, &mut data, &[0.0, 0.1, -0.1], &q_r, &z, &z);
    assert!(!data.flags.fault());
    for y in [[f64::NAN, 0.1, -0.1], [0.0, f64::INFINITY, -0.1]] {
        let tau = computed_torque_step(&m, &mut data, &y, &q_r, &z, &z).to_vec();
        assert!(data.flags.contains(StepFlags::FAULT));
        assert!(tau
            .iter()
            .zip(&m.u_max)
            .all(|(t, u)| t.is_finite() && t.abs() <= *u));
        assert_eq!(data.q, vec![0.1, -0.1]);
    }
    // Wrong length, and a non-finite reference: held.
    computed_torque_step(&m, &mut data, &[0.0, 0.1], &q_r, &z, &z);
    assert!(data.flags.fault());
    let tau =
        computed_torque_step(&m, &mut data, &[0.0, 0.1, -0.1], &[f64::NAN, 0.0], &z, &z).to_vec();
    assert!(data.flags.fault() && tau.iter().all(|t| t.is_finite()));
    computed_torque_step(&m, &mut data, &[0.0, 0.1, -0.1], &q_r, &z, &z);
    assert!(!data.flags.fault());
    // A demanding reference saturates the torque (Eq. 29), flagged per joint.
    let tau = computed_torque_step(
        &m,
        &mut data,
        &[0.0, 0.1, -0.1],
        &[1.2, 0.7],
        &z,
        &[1e4, -1e4],
    )
    .to_vec();
    assert!(data.flags.any_saturated());
    assert!(tau.iter().zip(&m.u_max).all(|(t, u)| t.abs() <= *u));
}

/// What the baselines need and do not find is a clear error: computed torque
/// without a measured position, pd-g without `[baselines.pd]`, and the
/// observer-based controllers through `simulate_baseline`.
#[test]
fn missing_inputs_are_clear_errors() {
    let mut d = design("tiago_head.toml");
    d.model
        .measured
        .retain(|s| *s != lpv_model::design::StateRef::Position(0));
    let e = ComputedTorqueModel::from_design(&d)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("q1") && e.contains("head_1_joint") && e.contains("measured"),
        "{e}"
    );
    let mut d = design("tiago_head.toml");
    d.baselines.pd = None;
    let e = PdGravityModel::from_design(&d).unwrap_err().to_string();
    assert!(e.contains("[baselines.pd]"), "{e}");
    let s =
        Scenario::from_file(root().join("scenarios/t2_curves.toml"), &sim::joint_box(&d)).unwrap();
    let e = sim::simulate_baseline(&d, &s, ControllerKind::Complete, &SimOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("complete") && e.contains("gain set"), "{e}");
}

/// `simulate_baseline` (no LPV model, no gain set) gives bit-identical runs
/// to `simulate` for the baselines, and the design's own `[baselines.pd]`
/// (Table 7 for the head) is what `pd` and `pd-g` use.
#[test]
fn the_no_gain_path_is_the_same_run() {
    let d = design("tiago_head.toml");
    let lpv = LpvModel::from_design(&d).unwrap();
    let gains = reference_gains(&d, &lpv, &ReferenceOptions::default()).unwrap();
    let s =
        Scenario::from_file(root().join("scenarios/t2_mass.toml"), &sim::joint_box(&d)).unwrap();
    let opt = SimOptions {
        duration: Some(3.0),
        seed: 7,
        ..SimOptions::default()
    };
    for kind in [
        ControllerKind::Pd,
        ControllerKind::PdG,
        ControllerKind::ComputedTorque,
    ] {
        assert!(!kind.needs_gains());
        let setup = sim::Setup {
            design: &d,
            lpv: &lpv,
            gains: &gains,
        };
        let a = sim::simulate(setup, &s, kind, &opt).unwrap();
        let b = sim::simulate_baseline(&d, &s, kind, &opt).unwrap();
        assert_eq!(a.trace.values.len(), b.trace.values.len());
        assert!(
            a.trace
                .values
                .iter()
                .zip(&b.trace.values)
                .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan())),
            "{}",
            kind.name()
        );
    }
    for name in ["pd-g", "computed-torque"] {
        let k: ControllerKind = name.parse().unwrap();
        assert_eq!(k.name(), name);
    }
}

/// The shipped CSV scenario (`scenarios/arm6_pick.toml`, a planner's
/// waypoints every 0.1 s) on the 6-DoF arm: it loads against the design's
/// box, starts at its first waypoint, stays inside the box, and computed
/// torque follows it (with sensor noise) far closer than pd-g.
#[test]
fn arm6_follows_the_shipped_csv_trajectory() {
    let d = design("arm6.toml");
    let s = Scenario::from_file(root().join("scenarios/arm6_pick.toml"), &sim::joint_box(&d))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.initial_q, vec![0.5, 0.3, -0.6, 0.4, 0.5, 0.2]);
    let mut r = [0.0; 6];
    for k in 0..=700 {
        s.reference_into(0.01 * k as f64, &mut r);
        for (i, ri) in r.iter().enumerate() {
            assert!(
                *ri >= d.model.q_min[i] && *ri <= d.model.q_max[i],
                "joint {i} at step {k}"
            );
        }
    }
    let ct = run(&d, &s, ControllerKind::ComputedTorque, 1.0);
    let pdg = run(&d, &s, ControllerKind::PdG, 1.0);
    eprintln!(
        "arm6 pick (CSV), RMSE per joint, deg: computed torque {:?}; pd-g {:?}",
        ct.metrics.rmse_deg, pdg.metrics.rmse_deg
    );
    assert!(
        ct.metrics.rmse_deg.iter().all(|e| *e < 0.05),
        "{:?}",
        ct.metrics.rmse_deg
    );
    let worst = |m: &[f64]| m.iter().copied().fold(0.0, f64::max);
    assert!(worst(&ct.metrics.rmse_deg) < 0.2 * worst(&pdg.metrics.rmse_deg));
    assert_eq!(ct.metrics.hard_stop_s, 0.0);
}
