//! The closed form of a two-joint chain ([`TwoJointDynamics`]) against the
//! general algorithms: `q̈` against `M⁻¹(τ − n)` from the CRBA, the RNEA and
//! the Cholesky solve of `forward_dynamics`, and `M`, `G`, `n`, `τ` against
//! the CRBA, the gravity torques, the nonlinear effects and the RNEA, to
//! 1e-10 relative, on the shipped heads and other two-joint chains (skewed
//! axes, offset and turned origins, fixed links lumped in, non-diagonal
//! inertias, turned and zero gravity; and random chains). And the choice:
//! [`TwoJointDynamics::for_model`] takes it for two joints only.

mod common;

use common::{load, manifest_path, random_chain_urdf, random_state, rng};
use nalgebra::Vector3;
use robot_urdf::{Data, Error, Model, TwoJointDynamics};

/// `|a − b| ≤ tol · max(1, |b|_∞)` entry by entry.
fn close(what: &str, a: &[f64], b: &[f64], scale: f64) {
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 1e-10 * scale.max(1e-300),
            "{what}[{i}]: closed form {x:e}, general {y:e} (scale {scale:e})"
        );
    }
}

fn inf_norm(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

fn check_model(name: &str, model: &Model, seed: u64) {
    let two = TwoJointDynamics::new(model).unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut data = Data::new(model);
    let mut r = rng(seed);
    for k in 0..300 {
        let q = random_state(&mut r, 2, 4.0);
        let qd = random_state(&mut r, 2, 3.0);
        let qdd = random_state(&mut r, 2, 5.0);
        let tau = random_state(&mut r, 2, 2.0);
        let (q, qd, qdd, tau) = (q.as_slice(), qd.as_slice(), qdd.as_slice(), tau.as_slice());
        let what = |s: &str| format!("{name}, state {k}: {s}");

        let m = robot_urdf::crba(model, &mut data, q).unwrap().clone();
        let m_fast = two.mass_matrix(q).unwrap();
        close(
            &what("M"),
            m_fast.as_slice(),
            m.as_slice(),
            inf_norm(m.as_slice()),
        );
        let m_inv = m.clone().try_inverse().unwrap();
        let w = two.inverse_mass_matrix(q).unwrap();
        close(
            &what("M⁻¹"),
            w.as_slice(),
            m_inv.as_slice(),
            inf_norm(m_inv.as_slice()),
        );

        let g = robot_urdf::gravity(model, &mut data, q).unwrap().clone();
        let n = robot_urdf::nonlinear_effects(model, &mut data, q, qd)
            .unwrap()
            .clone();
        let tau_id = robot_urdf::rnea(model, &mut data, q, qd, qdd)
            .unwrap()
            .clone();
        // The torque scale: gravity and the velocity products of a unit
        // inertia, so a zero-gravity chain still has a meaningful tolerance.
        let scale = inf_norm(n.as_slice()) + inf_norm(m.as_slice()) * 25.0;
        close(
            &what("G"),
            two.gravity(q).unwrap().as_slice(),
            g.as_slice(),
            scale,
        );
        close(
            &what("n"),
            two.nonlinear_effects(q, qd).unwrap().as_slice(),
            n.as_slice(),
            scale,
        );
        close(
            &what("RNEA"),
            two.inverse_dynamics(q, qd, qdd).unwrap().as_slice(),
            tau_id.as_slice(),
            scale + inf_norm(tau_id.as_slice()),
        );

        let a = robot_urdf::forward_dynamics(model, &mut data, q, qd, tau, None)
            .unwrap()
            .clone();
        let a_fast = two.forward_dynamics(q, qd, tau).unwrap();
        close(
            &what("q̈"),
            a_fast.as_slice(),
            a.as_slice(),
            inf_norm(a.as_slice()) + inf_norm(m_inv.as_slice()) * (scale + 2.0),
        );
    }
}

#[test]
fn the_closed_form_of_the_heads_is_the_crba_and_rnea() {
    for file in ["../models/tiago_head.urdf", "../models/tiago_head_pal.urdf"] {
        let model = load(&manifest_path(file));
        check_model(file, &model, 11);
        // A turned gravity (the plant sets the design's): built again, it follows.
        let mut turned = model.clone();
        turned.set_gravity(Vector3::new(1.5, -2.0, -9.0));
        check_model(&format!("{file}, turned gravity"), &turned, 12);
    }
}

/// Not the head: both axes off the frames' axes, offset origins with turned
/// `rpy`, a massive link on a fixed joint between the two moving ones and a
/// tool on a fixed joint after them, non-diagonal inertias.
const SKEWED_CHAIN: &str = r#"<robot name="skewed"><link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0.12 -0.07 0.31" rpy="0.4 -0.9 1.3"/><axis xyz="0.3 -0.5 0.8"/>
    <limit lower="-3" upper="3" effort="5" velocity="2"/></joint>
  <link name="l1"><inertial><origin xyz="0.05 0.02 -0.04" rpy="0.2 0.1 -0.3"/><mass value="1.3"/>
    <inertia ixx="0.021" ixy="0.003" ixz="-0.004" iyy="0.018" iyz="0.002" izz="0.015"/></inertial></link>
  <joint name="f1" type="fixed"><parent link="l1"/><child link="m1"/>
    <origin xyz="0.0 0.09 0.05" rpy="-0.6 0.3 0.2"/></joint>
  <link name="m1"><inertial><origin xyz="0.01 -0.02 0.03" rpy="0 0 0"/><mass value="0.6"/>
    <inertia ixx="0.004" ixy="-0.001" ixz="0.0005" iyy="0.005" iyz="0.0008" izz="0.003"/></inertial></link>
  <joint name="j2" type="continuous"><parent link="m1"/><child link="l2"/>
    <origin xyz="-0.04 0.06 0.11" rpy="1.1 0.2 -0.7"/><axis xyz="-0.6 0.7 0.2"/></joint>
  <link name="l2"><inertial><origin xyz="0.07 0.01 0.02" rpy="-0.4 0.5 0.1"/><mass value="0.8"/>
    <inertia ixx="0.006" ixy="-0.0012" ixz="0.0009" iyy="0.007" iyz="0.0006" izz="0.005"/></inertial></link>
  <joint name="tool" type="fixed"><parent link="l2"/><child link="t"/>
    <origin xyz="0.1 0.0 -0.05" rpy="0.3 0.3 0.3"/></joint>
  <link name="t"><inertial><origin xyz="0.0 0.02 0.0" rpy="0 0 0"/><mass value="0.25"/>
    <inertia ixx="0.0004" ixy="0.0001" ixz="0" iyy="0.0005" iyz="-0.0001" izz="0.0003"/></inertial></link>
</robot>"#;

#[test]
fn the_closed_form_of_other_two_joint_chains_is_the_crba_and_rnea() {
    let gravities = [
        Vector3::new(0.0, 0.0, -9.81),
        Vector3::new(3.0, -4.0, -8.0),
        Vector3::zeros(),
    ];
    let skewed = Model::from_urdf_str(SKEWED_CHAIN, None, None).unwrap();
    assert_eq!(skewed.nv(), 2);
    for (k, g) in gravities.iter().enumerate() {
        let mut m = skewed.clone();
        m.set_gravity(*g);
        check_model(&format!("skewed chain, gravity {g:?}"), &m, 50 + k as u64);
    }
    let mut r = rng(2027);
    for c in 0..12 {
        let xml = random_chain_urdf(&mut r, 2, c % 2 == 1);
        let mut model = Model::from_urdf_str(&xml, None, None).unwrap();
        model.set_gravity(gravities[c as usize % 2]);
        check_model(&format!("random chain {c}"), &model, 100 + c);
    }
}

#[test]
fn the_closed_form_is_chosen_for_two_joints_only() {
    for file in ["../models/tiago_head.urdf", "../models/tiago_head_pal.urdf"] {
        assert!(
            TwoJointDynamics::for_model(&load(&manifest_path(file))).is_some(),
            "{file}"
        );
    }
    for file in [
        "../models/arm3.urdf",
        "../models/arm6.urdf",
        "../models/arm7.urdf",
    ] {
        assert!(
            TwoJointDynamics::for_model(&load(&manifest_path(file))).is_none(),
            "{file} has more joints: the general algorithms"
        );
    }
    let one = Model::from_urdf_str(&random_chain_urdf(&mut rng(5), 1, false), None, None).unwrap();
    assert!(TwoJointDynamics::for_model(&one).is_none());
}

#[test]
fn the_closed_form_rejects_other_sizes_and_bad_lengths_by_name() {
    let arm = load(&manifest_path("../models/arm3.urdf"));
    match TwoJointDynamics::new(&arm) {
        Err(Error::Dimension { expected, got, .. }) => assert_eq!((expected, got), (2, 3)),
        other => panic!("expected a dimension error, got {other:?}"),
    }
    let head = load(&manifest_path("../models/tiago_head.urdf"));
    let two = TwoJointDynamics::new(&head).unwrap();
    match two.forward_dynamics(&[0.0, 0.0], &[0.0], &[0.0, 0.0]) {
        Err(Error::Dimension {
            what,
            expected,
            got,
        }) => {
            assert_eq!((what, expected, got), ("qd", 2, 1))
        }
        other => panic!("expected a dimension error naming qd, got {other:?}"),
    }
    match two.inverse_dynamics(&[0.0, 0.0], &[0.0, 0.0], &[0.0, 0.0, 0.0]) {
        Err(Error::Dimension { what, .. }) => assert_eq!(what, "qdd"),
        other => panic!("expected a dimension error naming qdd, got {other:?}"),
    }
    // A non-finite angle gives a non-finite M: a typed error, not a panic.
    match two.forward_dynamics(&[0.0, f64::NAN], &[0.0, 0.0], &[0.0, 0.0]) {
        Err(Error::SingularMassMatrix { .. }) => {}
        other => panic!("expected a singular-mass-matrix error, got {other:?}"),
    }
}
