//! The scenario's `[plant]` section: a plant apart from the design's model
//! (its own URDF, joint friction, loop delay, effort limits, the servo's PD).
//!
//! Oracles: the ideal plant written as a `[plant]` section with its
//! defaults (bit for bit; `tests/cli_plant.rs` checks the ideal plant against
//! the traces of before the section existed), the FIFO's definition (the applied torque
//! is the command of `d` periods before), the PAL head's lumped inertials
//! computed by hand from its URDF, Coulomb/viscous decay laws and gravity
//! differences from robot-urdf.
//!
//! The gains are the closed-form reference set (no LMI solve).

use lpv_model::{Design, LpvModel};
use lpv_runtime::gains::GainSet;
use lpv_runtime::reference_gains::{reference_gains, ReferenceOptions};
use lpv_sim::scenario::Scenario;
use lpv_sim::{joint_box, simulate, ControllerKind, Setup, SimOptions, SimResult};
use robot_urdf::{Data, Model};
use std::sync::OnceLock;

struct Fixture {
    design: Design,
    lpv: LpvModel,
    gains: GainSet,
}

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let design = Design::from_file(format!("{ROOT}/designs/tiago_head.toml")).unwrap();
        let lpv = LpvModel::from_design(&design).unwrap();
        let gains = reference_gains(&design, &lpv, &ReferenceOptions::default()).unwrap();
        Fixture { design, lpv, gains }
    })
}

/// A scenario as if read from `scenarios/<name>` (so relative URDF paths
/// resolve against `scenarios/`).
fn scenario(text: &str) -> Result<Scenario, lpv_sim::Error> {
    let f = fixture();
    Scenario::from_toml_str(
        text,
        &format!("{ROOT}/scenarios/test.toml"),
        &joint_box(&f.design),
    )
}

fn run(s: &Scenario, kind: ControllerKind, opt: &SimOptions) -> Result<SimResult, lpv_sim::Error> {
    let f = fixture();
    simulate(
        Setup {
            design: &f.design,
            lpv: &f.lpv,
            gains: &f.gains,
        },
        s,
        kind,
        opt,
    )
}

/// T.2 × F.1 over 30 s (the mass from 25 s): references, force and noise all
/// exercised.
const BASE: &str = r#"
duration = 30.0
[reference]
q = ["0.7*q1_max*sin(0.04*t)", "0.7*q2_max*sin(0.08*t - 26e-4*t^2)"]
[force]
link = "head_2_link"
magnitude = "9.81*(0.5 - 0.5*cos(pi*clamp(t - 25, 0, 1)))"
angle_deg = "20*sin(t)"
"#;

fn opt() -> SimOptions {
    SimOptions {
        seed: 3,
        ..SimOptions::default()
    }
}

/// A `[plant]` section that states the defaults (the design's URDF, no joint
/// dynamics, no delay, no limits) simulates the same plant: every column the
/// ideal trace has is bit-identical, and the mismatch torque is ~0.
#[test]
fn a_default_plant_section_is_the_ideal_plant() {
    let ideal = scenario(BASE).unwrap();
    let with = scenario(&format!(
        "{BASE}\n[plant]\ndelay = 0\njoint_dynamics = false\n"
    ))
    .unwrap();
    for k in [ControllerKind::Complete, ControllerKind::Pd] {
        let a = run(&ideal, k, &opt()).unwrap();
        let b = run(&with, k, &opt()).unwrap();
        let na = a.trace.n_cols();
        assert_eq!(b.trace.columns.names[..na], a.trace.columns.names[..]);
        for r in 0..a.trace.rows {
            for j in 0..na {
                let (x, y) = (
                    a.trace.values[r * na + j],
                    b.trace.values[r * b.trace.n_cols() + j],
                );
                assert!(
                    x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()),
                    "{}: row {r} column {} differs: {x} vs {y}",
                    k.name(),
                    a.trace.columns.names[j]
                );
            }
        }
        // Same model: what the design's model does not explain is only the
        // sub-step discretisation of q̈ (RK4 within a 1 ms step).
        for i in 1..=2 {
            let m = b.trace.column(&format!("tau_mis{i}")).unwrap();
            let worst = m.iter().fold(0.0f64, |w, v| w.max(v.abs()));
            assert!(
                worst < 2e-3,
                "{}: |tau_mis{i}| up to {worst:e} N·m",
                k.name()
            );
        }
        // The applied torque is the command (no delay, no limit, no servo).
        let (c, ap) = (
            b.trace.column("tau1").unwrap(),
            b.trace.column("tau_applied1").unwrap(),
        );
        // (Up to the rounding of the period's mean over its sub-steps.)
        assert!(c
            .iter()
            .zip(&ap)
            .all(|(x, y)| (x - y).abs() <= 1e-14 * x.abs().max(1e-3)));
    }
}

/// With `delay = d·Ts` the torque applied over period k is the one commanded
/// at k − d (zero before the first command arrives), and the run differs.
#[test]
fn the_delay_is_a_fifo_of_commanded_torques() {
    let ideal = run(&scenario(BASE).unwrap(), ControllerKind::Complete, &opt()).unwrap();
    for (delay, d) in [("\"10 ms\"", 1usize), ("0.02", 2)] {
        let s = scenario(&format!("{BASE}\n[plant]\ndelay = {delay}\n")).unwrap();
        let r = run(&s, ControllerKind::Complete, &opt()).unwrap();
        for i in 1..=2 {
            let cmd = r.trace.column(&format!("tau{i}")).unwrap();
            let ap = r.trace.column(&format!("tau_applied{i}")).unwrap();
            for k in 0..cmd.len() {
                let want = if k < d { 0.0 } else { cmd[k - d] };
                assert!(
                    (ap[k] - want).abs() <= 1e-14 * want.abs().max(1e-3),
                    "d = {d}, joint {i}, step {k}: applied {} vs commanded {want}",
                    ap[k]
                );
            }
        }
        let (a, b) = (
            ideal.trace.column("q2").unwrap(),
            r.trace.column("q2").unwrap(),
        );
        assert!(
            a.iter().zip(&b).any(|(x, y)| (x - y).abs() > 1e-6),
            "d = {d} changed nothing"
        );
    }
}

fn err_of(text: &str, kind: ControllerKind) -> String {
    match scenario(text) {
        Err(e) => e.to_string(),
        Ok(s) => run(&s, kind, &opt())
            .err()
            .map(|e| e.to_string())
            .unwrap_or_else(|| panic!("expected an error for\n{text}")),
    }
}

/// Bad `[plant]` values are errors naming the key and the value.
#[test]
fn bad_plant_values_name_the_key() {
    let cases: [(&str, &[&str]); 8] = [
        ("delay = \"15 ms\"", &["plant.delay", "15 ms", "10 ms"]),
        ("delay = \"3 N*m\"", &["plant.delay"]),
        ("delay = -0.01", &["plant.delay"]),
        (
            "joints = { head_3_joint = { friction = 1.0 } }",
            &["plant.joints.head_3_joint", "head_1_joint, head_2_joint"],
        ),
        (
            "urdf = \"../models/arm3.urdf\"\nbase = \"base_link\"\ntip = \"tool\"",
            &["plant.urdf", "differ from the design's"],
        ),
        (
            "urdf = \"../models/no_such.urdf\"",
            &["plant.urdf", "no_such.urdf"],
        ),
        (
            "effort_limits = [1.0]",
            &["plant.effort_limits", "one torque per joint"],
        ),
        ("effort_limits = \"soft\"", &["plant.effort_limits"]),
    ];
    for (body, needles) in cases {
        let e = err_of(
            &format!("{BASE}\n[plant]\n{body}\n"),
            ControllerKind::Complete,
        );
        for n in needles {
            assert!(
                e.contains(n),
                "`{body}`: the error `{e}` does not name `{n}`"
            );
        }
    }
    let e = err_of(
        &format!("{BASE}\n[plant]\n[plant.servo]\nperiod = \"1.5 ms\"\n"),
        ControllerKind::Pd,
    );
    assert!(e.contains("plant.servo.period"), "{e}");
    let e = err_of(&format!("{BASE}\n[plant]\nspeed = 2\n"), ControllerKind::Pd);
    assert!(e.contains("speed"), "{e}");
}

/// PAL's head loads with the design's base and tip; robot-urdf lumps the
/// camera's fixed links into the tilt body. Oracle: the lumped mass and CoM
/// computed by hand from the URDF's numbers.
#[test]
fn pal_head_loads_with_the_camera_lumped_into_the_tilt_link() {
    let f = fixture();
    let m = Model::from_urdf_file(
        format!("{ROOT}/models/tiago_head_pal.urdf"),
        Some(f.design.robot.model.base_link()),
        Some(f.design.robot.model.tip_link()),
    )
    .unwrap();
    assert_eq!(m.joint_names(), f.design.robot.model.joint_names());
    // head_2_link 0.66123 kg at (0.047, 0.05542, 0.00022); the Xtion 0.2197 kg
    // and five 1 g frames hang on fixed joints. xtion_joint: origin
    // (0.0908, 0.08, 0), rpy (−π/2, 0, 0), which maps (x, y, z) ↦ (x, z, −y).
    let xt = [0.0908, 0.08, 0.0];
    let map = |p: [f64; 3]| [xt[0] + p[0], xt[1] + p[2], xt[2] - p[1]];
    let parts: [(f64, [f64; 3]); 7] = [
        (0.66123, [0.047, 0.05542, 0.00022]),
        (0.2197, map([-0.00936, -0.00003, -0.00273])),
        (0.001, map([0.0, 0.0, 0.0])),   // xtion_optical_frame
        (0.001, map([0.0, 0.047, 0.0])), // xtion_depth_frame
        (0.001, map([0.0, 0.047, 0.0])), // xtion_depth_optical_frame
        (0.001, map([0.0, 0.022, 0.0])), // xtion_rgb_frame
        (0.001, map([0.0, 0.022, 0.0])), // xtion_rgb_optical_frame
    ];
    let mass: f64 = parts.iter().map(|p| p.0).sum();
    assert!(
        (m.body_mass(2).unwrap() - mass).abs() < 1e-12,
        "{}",
        m.body_mass(2).unwrap()
    );
    let com = m.body_com(2).unwrap();
    for a in 0..3 {
        let c: f64 = parts.iter().map(|p| p.0 * p.1[a]).sum::<f64>() / mass;
        assert!((com[a] - c).abs() < 1e-12, "axis {a}: {} vs {c}", com[a]);
    }
    let jd = m.joint_dynamics();
    assert_eq!((jd[0].damping, jd[0].friction), (0.5, 1.0));
    assert_eq!((jd[1].damping, jd[1].friction), (0.5, 1.0));
    assert_eq!(m.joint_limits()[0].effort, 5.197);
    assert_eq!(m.joint_limits()[1].effort, 2.77);
    // The design's URDF has no <dynamics>: zero.
    assert!(f
        .design
        .robot
        .model
        .joint_dynamics()
        .iter()
        .all(|d| d.damping == 0.0 && d.friction == 0.0));
}

/// On PAL's head without joint dynamics, at rest, the mismatch torque is the
/// gravity difference of the two models (robot-urdf's G at the held pose).
#[test]
fn mismatch_torque_at_rest_is_the_gravity_difference() {
    let f = fixture();
    let s = scenario(
        r#"
duration = 6.0
[initial]
q = [0.2, 0.3]
[reference]
q = ["0.2", "0.3"]
[plant]
urdf = "../models/tiago_head_pal.urdf"
"#,
    )
    .unwrap();
    let r = run(&s, ControllerKind::Complete, &opt()).unwrap();
    let pal = Model::from_urdf_file(
        format!("{ROOT}/models/tiago_head_pal.urdf"),
        Some("torso_lift_link"),
        Some("head_2_link"),
    )
    .unwrap();
    let design = &f.design.robot.model;
    let last = r.trace.rows - 1;
    let q = [
        r.trace.at(last, "q1").unwrap(),
        r.trace.at(last, "q2").unwrap(),
    ];
    let gd = robot_urdf::gravity(design, &mut Data::new(design), &q)
        .unwrap()
        .clone();
    let gp = robot_urdf::gravity(&pal, &mut Data::new(&pal), &q)
        .unwrap()
        .clone();
    for i in 0..2 {
        // Mean over the last second (the loop has settled; noise averages out).
        let m = r.trace.column(&format!("tau_mis{}", i + 1)).unwrap();
        let mean = m[m.len() - 100..].iter().sum::<f64>() / 100.0;
        let want = gd[i] - gp[i];
        assert!(
            (mean - want).abs() < 0.02 * want.abs().max(0.05),
            "joint {}: mean mismatch {mean:.5} N·m, gravity difference {want:.5} N·m",
            i + 1
        );
    }
    // The tilt's gravity torque grows with the camera (docs/paper-readings.md: 35–50 %).
    assert!(gp[1].abs() > 1.3 * gd[1].abs(), "{} vs {}", gp[1], gd[1]);
}

/// Coulomb friction in the servo loop, against a 1-DoF oracle: the pan
/// spins at w₀ with the servo PD holding q = 0 (its torque K_p e + K_d ė is
/// known), Coulomb friction f opposing the motion, no damping; it must follow
/// `M₁₁ q̈ = −K_p q − K_d q̇ − f sign(q̇)` and stick for good (zero velocity,
/// exactly) once the PD's torque at rest is below f. The tilt, whose friction
/// (5 N·m) exceeds its gravity and coupling torques, never moves.
#[test]
fn coulomb_friction_decelerates_and_sticks() {
    let f = fixture();
    let design = &f.design.robot.model;
    let (w0, fc) = (2.0, 1.0);
    let s = scenario(&format!(
        r#"
duration = 0.6
[initial]
qd = [{w0}, 0.0]
[reference]
q = ["0", "0"]
[plant]
joint_dynamics = true
joints = {{ head_1_joint = {{ damping = 0.0, friction = {fc} }}, head_2_joint = {{ damping = 0.0, friction = 5.0 }} }}
[plant.servo]
"#
    ))
    .unwrap();
    let r = run(
        &s,
        ControllerKind::Pd,
        &SimOptions {
            noise_scale: 0.0,
            ..opt()
        },
    )
    .unwrap();
    let m11 = robot_urdf::crba(design, &mut Data::new(design), &[0.0, 0.0]).unwrap()[(0, 0)];
    let pd = lpv_runtime::baselines::PdGains::from_design(&f.design).unwrap();
    // Oracle: explicit Euler at 1 µs, the PD held over the servo's 1 ms
    // period as the servo does, friction with exact stiction.
    let (mut q, mut v, dt) = (0.0f64, w0, 1e-6);
    let mut oracle = Vec::new();
    let mut drive = 0.0;
    for k in 0..600_000usize {
        if k % 10_000 == 0 {
            oracle.push(q);
        }
        if k % 1000 == 0 {
            drive = -pd.kp[0] * q - pd.kd[0] * v;
        }
        if v == 0.0 && drive.abs() <= fc {
            continue;
        }
        let dir = if v != 0.0 { v.signum() } else { drive.signum() };
        let vn = v + (drive - fc * dir) / m11 * dt;
        v = if v != 0.0 && vn.signum() != v.signum() {
            0.0
        } else {
            vn
        };
        q += v * dt;
    }
    let (q1, qd1, q2) = (
        r.trace.column("q1").unwrap(),
        r.trace.column("qd1").unwrap(),
        r.trace.column("q2").unwrap(),
    );
    let qmax = oracle.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    // Without friction the pan would travel w₀ M₁₁ / K_d; with it, less.
    assert!(
        qmax < 0.8 * w0 * m11 / pd.kd[0],
        "{qmax} rad: the friction did nothing"
    );
    for k in 0..oracle.len().min(q1.len()) {
        assert!(
            (q1[k] - oracle[k]).abs() < 0.03 * qmax,
            "t = {:.2} s: q1 {:.6} rad vs oracle {:.6} rad",
            k as f64 * 0.01,
            q1[k],
            oracle[k]
        );
    }
    // Zero up to the rounding of the impulse through M⁻¹.
    let v_end = qd1.last().unwrap().abs();
    assert!(v_end < 1e-15, "the pan should stick: {v_end}");
    assert!(
        q2.iter().all(|x| x.abs() < 1e-6),
        "the tilt should not move"
    );
}

/// Runs the pan alone (the tilt held by its 5 N·m friction) under the servo
/// PD from rest at 0 towards `r`, with Coulomb friction `fc` on the pan,
/// no noise, the servo's encoder quantised to `ticks` per revolution (or
/// not). Returns the pan's final angle and speed.
fn servo_pan_to(r: f64, fc: f64, ticks: Option<f64>) -> (f64, f64) {
    let encoder = ticks.map_or(String::new(), |t| format!("encoder_ticks = {t}\n"));
    let s = scenario(&format!(
        r#"
duration = 10.0
[reference]
q = ["{r}", "0"]
[plant]
joint_dynamics = true
joints = {{ head_1_joint = {{ damping = 0.0, friction = {fc} }}, head_2_joint = {{ damping = 0.0, friction = 5.0 }} }}
[plant.servo]
{encoder}"#
    ))
    .unwrap();
    let r = run(
        &s,
        ControllerKind::Pd,
        &SimOptions {
            noise_scale: 0.0,
            ..opt()
        },
    )
    .unwrap();
    let (q1, qd1) = (
        r.trace.column("q1").unwrap(),
        r.trace.column("qd1").unwrap(),
    );
    (*q1.last().unwrap(), *qd1.last().unwrap())
}

/// The servo's encoder quantisation (`[plant.servo] encoder_ticks`), against
/// the stick condition of a PD on a quantised reading. With Coulomb friction
/// `f` the pan comes to rest for good where the PD's torque at rest is
/// below `f`: on the true angle that is `|K_p (r − q)| ≤ f`, within `f/K_p`
/// of the reference; on an encoder of quantum `Δ` it is
/// `|K_p (r − Δ round(q/Δ))| ≤ f`. With `r` on a tick and `f/K_p ≪ Δ/2`
/// the quantised servo sees no error anywhere in the reference's cell
/// `|q − r| < Δ/2` (and no speed between ticks), so once inside it coasts,
/// braked by friction alone, and sticks wherever that stops it: in the
/// cell, but not within `f/K_p` of `r`. A very fine encoder is the true
/// angle again.
#[test]
fn encoder_quantisation_sets_where_the_servo_stops() {
    let f = fixture();
    let pd = lpv_runtime::baselines::PdGains::from_design(&f.design).unwrap();
    let ticks = 64.0;
    let quantum = 2.0 * std::f64::consts::PI / ticks;
    let r = 3.0 * quantum;
    let fc = 0.1 * pd.kp[0] * quantum;
    let band = fc / pd.kp[0];
    // The true angle: at rest within f/K_p of the reference.
    let (q_true, v_true) = servo_pan_to(r, fc, None);
    // The overdamped PD (K_d/K_p ≈ 1 s) creeps towards the edge of the band.
    assert!(v_true.abs() < 1e-4, "the pan should have stopped: {v_true}");
    assert!(
        (q_true - r).abs() <= 1.05 * band,
        "{q_true} vs {r} ± {band}"
    );
    // The quantised encoder: at rest in the reference's cell, not at r.
    let (q_quant, v_quant) = servo_pan_to(r, fc, Some(ticks));
    assert!(v_quant.abs() < 1e-12, "the pan should stick: {v_quant}");
    let reading = (q_quant / quantum).round() * quantum;
    assert!(
        (pd.kp[0] * (r - reading)).abs() <= fc,
        "at rest, the PD's torque on the reading {reading} must be below the friction"
    );
    assert!(
        (q_quant - r).abs() > band,
        "{q_quant}: stopped within f/K_p of r, as if the encoder were exact"
    );
    // A fine encoder (2^30 ticks, 6e-9 rad) is the true angle.
    let (q_fine, _) = servo_pan_to(r, fc, Some(2f64.powi(30)));
    assert!((q_fine - q_true).abs() < 1e-6, "{q_fine} vs {q_true}");
}
