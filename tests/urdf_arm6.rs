//! The 6-DoF arm of `designs/arm6.toml` (models/arm6.urdf, 57 automatic
//! scheduling parameters reduced to 1 principal component over a working
//! box around a pick pose, balanced controller coordinates): the reduction
//! keeps what the disturbance observer needs, synthesis is certified, and
//! under a constant 2 kg mass at the gripper the complete scheme holds the
//! pose while the joint PD alone does not. The plant is robot-urdf's full
//! nonlinear dynamics (RK4), not the reduced LPV model.
//!
//! `-- --nocapture` prints the measured pose errors and PD loop radii the
//! README quotes.
#![allow(clippy::print_stderr)]

mod common;

use lpv_model::{Design, LpvModel};
use lpv_sim as sim;
use lpv_sim::scenario::Scenario;
use std::path::Path;

const Q_REF: [f64; 6] = [0.5, 0.3, -0.6, 0.4, 0.5, 0.2];

fn load() -> (Design, LpvModel) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/arm6.toml");
    let design = Design::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let model = LpvModel::from_design(&design).unwrap_or_else(|e| panic!("{e}"));
    (design, model)
}

#[test]
fn arm6_reduction_keeps_what_the_disturbance_observer_needs() {
    let (_, model) = load();
    let r = &model.report;
    let red = r.reduction.as_ref().expect("the design reduces");
    assert_eq!(red.full_params, 57);
    assert_eq!(r.n_params, 1);
    // M⁻¹ positive definite at both vertices (hence on the whole polytope).
    assert!(r.vertex_input_min_eig > 0.0, "{}", r.vertex_input_min_eig);
    // The compensation loop converges everywhere in the box.
    assert!(red.do_loop_max < 1.0, "{}", red.do_loop_max);
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
}

#[test]
fn arm6_is_certified_and_holds_a_pose_under_a_tip_mass_that_pd_cannot() {
    let (design, model) = load();
    // Hold `Q_REF`; from t = 2 s a 2 kg mass hangs at the gripper (ramp
    // 0.5 s); the arm starts at rest at the pose.
    let scenario = Scenario::from_file(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/arm6_hold.toml"),
        &sim::joint_box(&design),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let (out, complete, pd) =
        common::hold::certified_runs(&design, &model, "designs/arm6.toml", &scenario);
    assert!(out.speed_ratio >= 10.0, "{}", out.speed_ratio);
    // Every problem solved by the Schur-complement method at the requested
    // tolerances, no fallback to Clarabel (session 11: the shifting solve
    // ended at reduced accuracy before its gap measure became ⟨X, Z⟩).
    for (name, info) in [
        ("ruio", &out.ruio.solve),
        ("shifting", &out.controller.solve),
    ] {
        assert_eq!(info.backend, lmi_core::Backend::Schur, "{name}: {info:?}");
        assert!(!info.reduced_accuracy, "{name}: {info:?}");
    }
    let h = common::hold::assert_holds(&complete, &pd, &Q_REF);
    let deg = 1f64.to_radians();
    eprintln!(
        "arm6 hold, last second, max over joints: complete {:.3} deg off ({:.3} deg moved by the mass), PD {:.2} deg off ({:.2} deg moved)",
        h.complete_off / deg,
        h.complete_moved / deg,
        h.pd_off / deg,
        h.pd_moved / deg
    );
    // No torque of the complete scheme reaches its limit.
    for j in 1..=6 {
        let sat = complete.column(&format!("sat{j}")).expect("sat column");
        assert!(sat.iter().all(|s| *s == 0.0), "joint {j} saturates");
    }
}

/// Spectral radius of the sampled joint-PD loop at `Q_REF`, linearised:
/// `q̇⁺ = q̇ − Ts M⁻¹ (K_d q̇ + K_p q)`, `q⁺ = q + Ts q̇` (explicit Euler at
/// the design's Ts, M from robot-urdf's CRBA at the pose).
fn pd_loop_radius(design: &Design, kp: &[f64], kd: &[f64]) -> f64 {
    use nalgebra::DMatrix;
    let robot = &design.robot.model;
    let n = robot.nv();
    let mut data = robot_urdf::Data::new(robot);
    let minv = robot_urdf::crba(robot, &mut data, &Q_REF)
        .expect("crba")
        .clone()
        .try_inverse()
        .expect("M invertible");
    let ts = design.model.ts;
    let mut a = DMatrix::<f64>::identity(2 * n, 2 * n);
    let kd_m = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(kd));
    let kp_m = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(kp));
    a.view_mut((0, 0), (n, n))
        .copy_from(&(DMatrix::identity(n, n) - &minv * kd_m * ts));
    a.view_mut((0, n), (n, n))
        .copy_from(&(-(&minv * kp_m) * ts));
    a.view_mut((n, 0), (n, n))
        .copy_from(&(DMatrix::<f64>::identity(n, n) * ts));
    a.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

/// The PD baseline is not a straw man: its sampled loop is stable at the
/// pose, and critically damped gains at 1.5 Hz on every joint would not be
/// (the inertial coupling), which is why the wrist and the shoulder are
/// tuned apart.
#[test]
fn arm6_pd_baseline_is_a_stable_sampled_loop_at_the_pose() {
    let (design, _) = load();
    let pd = design.baselines.pd.as_ref().expect("[baselines.pd]");
    let (ps, ds) = (pd.p_scale.unwrap_or(1.0), pd.d_scale.unwrap_or(1.0));
    let kp: Vec<f64> = pd.p_register.iter().map(|v| v * ps).collect();
    let kd: Vec<f64> = pd.d_register.iter().map(|v| v * ds).collect();
    let shipped = pd_loop_radius(&design, &kp, &kd);
    // Critically damped at 1.5 Hz on the diagonal of M at the pose.
    let robot = &design.robot.model;
    let mut data = robot_urdf::Data::new(robot);
    let m = robot_urdf::crba(robot, &mut data, &Q_REF)
        .expect("crba")
        .clone();
    let w = 2.0 * std::f64::consts::PI * 1.5;
    let kp15: Vec<f64> = (0..6).map(|i| m[(i, i)] * w * w).collect();
    let kd15: Vec<f64> = (0..6).map(|i| 2.0 * m[(i, i)] * w).collect();
    let stiffer = pd_loop_radius(&design, &kp15, &kd15);
    eprintln!("arm6 PD loop spectral radius at the pose: shipped {shipped:.4}, every joint at 1.5 Hz {stiffer:.4}");
    assert!(shipped < 1.0, "{shipped}");
    assert!(stiffer > 1.0, "{stiffer}");
}
