//! Issue 13: a 6-DoF and a 7-DoF URDF (`models/arm6.urdf`,
//! `models/arm7.urdf`) to certified gains and a working closed loop, from
//! `lpvkit init`'s design with no hand edits. Beyond 2 joints `init`
//! writes `[model] input = "inertia_normalised"`: the LPV model in the
//! acceleration input `v` is N double integrators (one vertex), the runtime
//! maps `v` to torque with the URDF's `M(q̂)`, `G(q̂)`, `n(q̂, q̂̇)`.
//!
//! The plant is robot-urdf's full nonlinear dynamics (RK4 at 1 kHz), with
//! sensor noise. Asserted for each arm:
//! - every LMI certificate, and the a-posteriori nonlinear check (the
//!   sampled loop linearised on the URDF model) contracting at every
//!   sampled equilibrium;
//! - a 1.5 kg payload at the tip, ramped in over 0.5 s: the complete scheme
//!   holds the pose to < 0.5° on every joint over the last second;
//! - sinusoids of ±0.35 rad at 0.10–0.25 Hz on every joint: RMSE < 2° per
//!   joint (over 10 s here, 20 s in the scenario file / README);
//! - no torque chatter at its limit: no step saturated at the opposite
//!   limit from the step before, at most 2 saturation episodes per joint.
//!
//! `-- --nocapture` prints the measured numbers.
#![allow(clippy::print_stderr)]

#[allow(dead_code)] // the pose-hold helpers of tests/common/hold.rs serve other tests
mod common;

use common::arms::{self, deg};
use common::replay;
use lpv_model::design::{Feedforward, InputScheme};
use lpv_sim::ControllerKind;

fn arm(urdf: &str, payload: &str, track: &str, track_seconds: f64) {
    let (text, design, model) = arms::init_design(urdf);
    let n = model.n_joints;
    assert!(n > 2);
    // init chose the scheme that scales: one vertex, whatever N.
    assert_eq!(design.model.input, InputScheme::InertiaNormalised, "{text}");
    assert!(design.model.nle_compensation);
    assert_eq!(design.controller.feedforward, Feedforward::Trajectory);
    assert!(!text.contains("EDIT"), "init wrote a placeholder:\n{text}");
    assert_eq!(model.report.n_vertices, 1);
    assert!(
        model.report.warnings.is_empty(),
        "{:?}",
        model.report.warnings
    );
    // With n(q, q̇) compensated the double integrators are exact in the
    // continuous model (rounding only).
    assert!(
        model.exactness.continuous_max_abs < 1e-6,
        "{:?}",
        model.exactness
    );

    let out = arms::certified(&design, &model);
    let nc = out
        .gains
        .nonlinear_check
        .as_ref()
        .expect("synthesize runs the nonlinear check");
    assert!(nc.ok, "{nc:?}");
    assert!(nc.max_spectral_radius_equilibria < 1.0, "{nc:?}");
    eprintln!(
        "{urdf}: γ_o = {:.3e}, γ_c = {:.3e}, speed ratio {:.1}; nonlinear check over {} samples: ρ ≤ {:.4} at equilibria, ≤ {:.4} at moving states",
        out.gains.observer.gamma,
        out.gains.controller.gamma,
        out.speed_ratio,
        nc.samples,
        nc.max_spectral_radius_equilibria,
        nc.max_spectral_radius_moving
    );

    // gains.yaml says how a ROS 2 node maps the law's acceleration to torque.
    let yaml = lpv_synth::ros2::to_ros2_yaml(&out.gains, "arm");
    let y: serde_yaml::Value = serde_yaml::from_str(&yaml).expect("gains.yaml parses");
    let params = &y["arm"]["ros__parameters"];
    assert_eq!(
        params["plant"]["input"].as_str(),
        Some("inertia_normalised")
    );
    assert_eq!(params["plant"]["nle_compensation"].as_bool(), Some(true));
    assert_eq!(
        params["controller"]["feedforward"].as_str(),
        Some("trajectory")
    );

    // Payload hold.
    let sc = arms::scenario(&design, payload);
    // The EKF variation models torque: asked to run on this design it is a
    // typed error naming the input, not a silent run of the wrong model.
    let setup = lpv_sim::Setup {
        design: &design,
        lpv: &model,
        gains: &out.gains,
    };
    match lpv_sim::simulate(
        setup,
        &sc,
        ControllerKind::Ekf,
        &lpv_sim::SimOptions::default(),
    ) {
        Err(lpv_sim::Error::Runtime(lpv_runtime::Error::Invalid { what, message })) => {
            assert_eq!(what, "controller");
            assert!(message.contains("inertia_normalised"), "{message}");
        }
        Err(e) => panic!("the EKF on {urdf}: expected Error::Invalid, got {e}"),
        Ok(_) => panic!("the EKF ran on an inertia-normalised design ({urdf})"),
    }
    let dur = sc.duration;
    let tr = arms::run(&design, &model, &out, &sc, ControllerKind::Complete, None);
    let err = arms::max_error_after(&tr, n, dur - 1.0);
    eprintln!(
        "{urdf} payload, last second, max |q − q_ref| per joint (deg): {:?}",
        deg(&err)
    );
    arms::assert_each_below_deg(&err, 0.5, "max |q − q_ref| in the last second");
    for (i, (ep, rev)) in arms::chatter(&tr, n).into_iter().enumerate() {
        assert!(
            ep <= 2 && rev == 0,
            "payload, joint {}: {ep} saturation episodes, {rev} reversals",
            i + 1
        );
    }

    // Sinusoid tracking.
    let sc = arms::scenario(&design, track);
    let tr = arms::run(
        &design,
        &model,
        &out,
        &sc,
        ControllerKind::Complete,
        Some(track_seconds),
    );
    let rmse = arms::rmse(&tr, n);
    eprintln!(
        "{urdf} tracking over {track_seconds} s, RMSE per joint (deg): {:?}",
        deg(&rmse)
    );
    // Replay equivalence with the trajectory feedforward (issue 15.5): the
    // run-time controller of controller.json, given the trace's y, q_ref and
    // the reference derivatives, reproduces the trace's torques.
    let (worst, peak) =
        replay::replay_with_reference_derivatives(&model, &out, &design.robot.urdf, &sc, &tr);
    assert!(peak > 0.1, "the run commanded almost nothing ({peak} N·m)");
    assert_eq!(worst, 0.0, "replay: largest relative difference {worst:e}");
    arms::assert_each_below_deg(&rmse, 2.0, "tracking RMSE");
    let ch = arms::chatter(&tr, n);
    for (i, (ep, rev)) in ch.iter().enumerate() {
        assert!(
            *ep <= 2 && *rev == 0,
            "tracking, joint {}: {ep} saturation episodes, {rev} reversals",
            i + 1
        );
    }
}

#[test]
fn arm6_from_init_is_certified_holds_a_payload_and_tracks() {
    arm(
        "models/arm6.urdf",
        "arm6_payload.toml",
        "arm6_track.toml",
        10.0,
    );
}

#[test]
fn arm7_from_init_is_certified_holds_a_payload_and_tracks() {
    arm(
        "models/arm7.urdf",
        "arm7_payload.toml",
        "arm7_track.toml",
        10.0,
    );
}

/// Seconds saturated (Eq. 29) per joint over a trace (its `sat` columns).
fn saturated_seconds(tr: &lpv_sim::Trace, n: usize) -> Vec<f64> {
    let t = tr.column("t").expect("t");
    let dt = t[1] - t[0];
    (1..=n)
        .map(|i| {
            let s = tr.column(&format!("sat{i}")).expect("sat");
            s.iter().filter(|v| **v > 0.5).count() as f64 * dt
        })
        .collect()
}

/// The arm6 sinusoids (`scenarios/arm6_track.toml`) for 5 s: RMSE < 2° on
/// every joint (printed with `what`).
fn track_5s(
    design: &lpv_model::Design,
    model: &lpv_model::LpvModel,
    out: &lpv_synth::SynthOutput,
    what: &str,
) {
    let sc = arms::scenario(design, "arm6_track.toml");
    let tr = arms::run(design, model, out, &sc, ControllerKind::Complete, Some(5.0));
    let rmse = arms::rmse(&tr, model.n_joints);
    eprintln!("arm6, {what}, tracking 5 s: RMSE (deg) {:?}", deg(&rmse));
    arms::assert_each_below_deg(&rmse, 2.0, "tracking RMSE");
}

/// Shifting on the arms (docs/arms.md, "Shifting on the arms"): `init`'s
/// arm6 design with `shifting = true` (its `overlap_p = -10`) is certified
/// with each joint's ψ_i shifting only its own gains: the 2^6 vertex gains
/// of Eq. (28) are products, row i of `K_m` depends on bit i of `m` alone,
/// and the two gains of a joint differ. It holds the payload and tracks as
/// the single-region design does; near the shoulder's torque limit
/// (`scenarios/arm6_limit.toml`) both stay bounded, and the measured
/// saturation is printed, not asserted to improve: the certified shifting
/// gains are stiffer than the single region's (the finding of
/// docs/arms.md).
#[test]
fn arm6_per_joint_shifting_is_certified_and_factors_per_joint() {
    let (text, off_design, model) = arms::init_design("models/arm6.urdf");
    assert!(!off_design.controller.shifting);
    assert!(text.contains("\noverlap_p = -10 "), "{text}");
    let on_text = text.replacen("\nshifting = false", "\nshifting = true", 1);
    assert_ne!(on_text, text);
    let design = lpv_model::Design::from_toml_str(&on_text, &arms::root().join("init-output.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(design.controller.shifting);
    let n = model.n_joints;
    let out = arms::certified(&design, &model);
    let k = &out.gains.controller.k[0];
    assert_eq!(k.len(), 1 << n);
    let nx = 2 * n;
    for (m, km) in k.iter().enumerate() {
        for i in 0..n {
            let own = &k[m & (1 << i)];
            for j in 0..nx {
                assert_eq!(km[i][j], own[i][j], "vertex {m}, joint {}", i + 1);
            }
        }
    }
    for i in 0..n {
        let (slow, fast) = (&k[0][i], &k[1 << i][i]);
        let diff = (0..nx)
            .map(|j| (slow[j] - fast[j]).abs())
            .fold(0.0, f64::max);
        let size = (0..nx).map(|j| fast[j].abs()).fold(0.0, f64::max);
        assert!(
            diff > 1e-3 * size,
            "joint {}: one gain for both regions",
            i + 1
        );
    }
    let nc = out.gains.nonlinear_check.as_ref().expect("nonlinear check");
    assert!(nc.max_spectral_radius_equilibria < 1.0, "{nc:?}");

    let sc = arms::scenario(&design, "arm6_payload.toml");
    let tr = arms::run(&design, &model, &out, &sc, ControllerKind::Complete, None);
    let err = arms::max_error_after(&tr, n, sc.duration - 1.0);
    eprintln!(
        "arm6, per-joint shifting, payload: last second max |e| (deg) {:?}",
        deg(&err)
    );
    assert!(err.iter().all(|e| e.to_degrees() < 0.5), "{:?}", deg(&err));
    track_5s(&design, &model, &out, "per-joint shifting");

    let off = arms::certified(&off_design, &model);
    let sc = arms::scenario(&design, "arm6_limit.toml");
    for (what, d, o) in [
        ("shifting", &design, &out),
        ("one region", &off_design, &off),
    ] {
        let tr = arms::run(d, &model, o, &sc, ControllerKind::Complete, None);
        let rmse = arms::rmse(&tr, n);
        let sat = saturated_seconds(&tr, n);
        let ch = arms::chatter(&tr, n);
        eprintln!(
            "arm6 near the limit, {what}: RMSE (deg) {:?}, saturated (s) {sat:?}, (episodes, reversals) {ch:?}",
            deg(&rmse)
        );
        assert!(
            rmse.iter().all(|e| e.to_degrees() < 5.0),
            "{what}: {:?}",
            deg(&rmse)
        );
    }
}

/// The vertex-Lyapunov form (docs/arms.md, "Vertex Lyapunov matrices"):
/// `init`'s arm6 design with `shifting = true`, the paper's
/// `overlap_p = -1.3` and `lyapunov = "vertex"` is certified (each joint's
/// problem with its own `S_slow`, `S_fast` and a common slack `G`; the
/// assembled law checked at full size at all 64² vertex pairs), and the
/// gains shift: every joint's slow position gain is below 0.6 of its fast
/// one (the common-`Y` design only certifies at p = −10, where they are
/// within 0.66–1.11× of each other). The targets hold (payload, 5 s
/// of tracking); near the shoulder's torque limit the time saturated is
/// printed, not asserted to improve (measured no better than the single
/// region: docs/arms.md).
#[test]
fn arm6_vertex_lyapunov_shifting_certifies_the_papers_overlap() {
    let (text, _, model) = arms::init_design("models/arm6.urdf");
    let mut on = text.clone();
    for (from, to) in [
        ("\nshifting = false", "\nshifting = true"),
        ("\noverlap_p = -10 ", "\noverlap_p = -1.3 "),
        ("\nlyapunov = \"common\"", "\nlyapunov = \"vertex\""),
    ] {
        assert!(on.contains(from), "init wrote no `{from}`:\n{text}");
        on = on.replacen(from, to, 1);
    }
    let design = lpv_model::Design::from_toml_str(&on, &arms::root().join("init-output.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(design.controller.overlap_p, -1.3);
    let n = model.n_joints;
    let out = arms::certified(&design, &model);
    let cert = out
        .gains
        .certificates
        .iter()
        .find(|c| c.problem == "shifting")
        .expect("the shifting certificate");
    let full: Vec<_> = cert
        .pole_checks
        .iter()
        .filter(|m| m.label.starts_with("full size, assembled"))
        .collect();
    assert_eq!(full.len(), 3, "{:#?}", cert.pole_checks);
    assert!(full.iter().all(|m| m.ok && m.value < 0.0), "{full:#?}");
    let k = &out.gains.controller.k[0];
    assert_eq!(k.len(), 1 << n);
    for i in 0..n {
        let (slow, fast) = (k[0][i][n + i], k[1 << i][i][n + i]);
        eprintln!(
            "arm6, vertex Lyapunov, p = −1.3, joint {}: K_q slow {slow:.1}, fast {fast:.1}",
            i + 1
        );
        assert!(
            slow > 0.0 && slow < 0.6 * fast,
            "joint {}: slow {slow}, fast {fast}",
            i + 1
        );
    }

    let sc = arms::scenario(&design, "arm6_payload.toml");
    let tr = arms::run(&design, &model, &out, &sc, ControllerKind::Complete, None);
    let err = arms::max_error_after(&tr, n, sc.duration - 1.0);
    eprintln!(
        "arm6, vertex Lyapunov, payload: last second max |e| (deg) {:?}",
        deg(&err)
    );
    arms::assert_each_below_deg(&err, 0.5, "max |q − q_ref| in the last second");
    track_5s(&design, &model, &out, "vertex Lyapunov");

    let sc = arms::scenario(&design, "arm6_limit.toml");
    let tr = arms::run(&design, &model, &out, &sc, ControllerKind::Complete, None);
    let rmse = arms::rmse(&tr, n);
    eprintln!(
        "arm6 near the limit, vertex Lyapunov p = −1.3: RMSE (deg) {:?}, saturated (s) {:?}, (episodes, reversals) {:?}",
        deg(&rmse),
        saturated_seconds(&tr, n),
        arms::chatter(&tr, n)
    );
    arms::assert_each_below_deg(&rmse, 5.0, "RMSE near the torque limit");
}
