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
use robot_urdf::{Data, Error, InnerLoopDynamics, Model, TwoJointDynamics};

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
        let m_inv = m.clone().try_inverse().unwrap();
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
        let pairs: [(&str, Vec<f64>, &[f64], f64); 5] = [
            (
                "M",
                two.mass_matrix(q).unwrap().as_slice().to_vec(),
                m.as_slice(),
                inf_norm(m.as_slice()),
            ),
            (
                "M⁻¹",
                two.inverse_mass_matrix(q).unwrap().as_slice().to_vec(),
                m_inv.as_slice(),
                inf_norm(m_inv.as_slice()),
            ),
            (
                "G",
                two.gravity(q).unwrap().as_slice().to_vec(),
                g.as_slice(),
                scale,
            ),
            (
                "n",
                two.nonlinear_effects(q, qd).unwrap().as_slice().to_vec(),
                n.as_slice(),
                scale,
            ),
            (
                "RNEA",
                two.inverse_dynamics(q, qd, qdd)
                    .unwrap()
                    .as_slice()
                    .to_vec(),
                tau_id.as_slice(),
                scale + inf_norm(tau_id.as_slice()),
            ),
        ];
        for (label, fast, general, sc) in pairs {
            close(&what(label), &fast, general, sc);
        }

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

/// A URDF that is not the head: both axes off the frames' axes, offset
/// origins with turned `rpy`, a massive link on a fixed joint between the two
/// moving ones and a tool on a fixed joint after them, non-diagonal inertias.
const SKEWED_CHAIN: &str = "tests/data/skewed_two_joint.urdf";

#[test]
fn the_closed_form_of_other_two_joint_chains_is_the_crba_and_rnea() {
    let gravities = [
        Vector3::new(0.0, 0.0, -9.81),
        Vector3::new(3.0, -4.0, -8.0),
        Vector3::zeros(),
    ];
    let skewed = load(&manifest_path(SKEWED_CHAIN));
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

#[test]
fn inner_loop_dynamics_is_the_closed_form_for_two_joints_and_the_general_algorithms_else() {
    for file in [
        "../models/tiago_head.urdf",
        "../models/arm3.urdf",
        "../models/arm6.urdf",
    ] {
        let model = load(&manifest_path(file));
        let n = model.nv();
        let inner = InnerLoopDynamics::for_model(&model);
        assert_eq!(inner.is_closed_form(), n == 2, "{file}");
        let mut data = Data::new(&model);
        let mut reference = Data::new(&model);
        let q: Vec<f64> = (0..n).map(|i| 0.3 - 0.2 * i as f64).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.4 * i as f64 - 0.5).collect();
        let v: Vec<f64> = (0..n).map(|i| 0.7 + i as f64).collect();
        // The same bits as the path it stands for.
        let (qdd, tau) = match TwoJointDynamics::for_model(&model) {
            Some(two) => (
                two.forward_dynamics(&q, &qd, &v)
                    .unwrap()
                    .as_slice()
                    .to_vec(),
                two.inverse_dynamics(&q, &qd, &v)
                    .unwrap()
                    .as_slice()
                    .to_vec(),
            ),
            None => (
                robot_urdf::forward_dynamics(&model, &mut reference, &q, &qd, &v, None)
                    .unwrap()
                    .as_slice()
                    .to_vec(),
                robot_urdf::rnea(&model, &mut reference, &q, &qd, &v)
                    .unwrap()
                    .as_slice()
                    .to_vec(),
            ),
        };
        let got = inner
            .forward_dynamics(&model, &mut data, &q, &qd, &v)
            .unwrap();
        assert_eq!(got.as_slice(), &qdd[..], "{file}: q̈");
        let got = inner
            .inverse_dynamics(&model, &mut data, &q, &qd, &v)
            .unwrap();
        assert_eq!(got.as_slice(), &tau[..], "{file}: τ");
        // M⁻¹ against the CRBA's M, by the product.
        let mut w = nalgebra::DMatrix::zeros(n, n);
        inner
            .inverse_mass_matrix(&model, &mut data, &q, &mut w)
            .unwrap();
        let m = robot_urdf::crba(&model, &mut reference, &q)
            .unwrap()
            .clone();
        let err = (&m * &w - nalgebra::DMatrix::<f64>::identity(n, n)).amax();
        assert!(err < 1e-10, "{file}: |M M⁻¹ − I| = {err:e}");
        // A wrong output shape is named, not a panic.
        let mut bad = nalgebra::DMatrix::zeros(n + 1, n);
        assert!(matches!(
            inner.inverse_mass_matrix(&model, &mut data, &q, &mut bad),
            Err(Error::Dimension { .. })
        ));
    }
}
