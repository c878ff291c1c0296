//! Checks against an independent oracle (tests/common: plain homogeneous
//! transforms from urdf-rs, every link separately, no merging): Euler–Lagrange
//! by finite differences of the kinetic energy, gravity as the gradient of the
//! potential, forward kinematics, point Jacobians and `Jᵀ F` by virtual work.

mod common;

use common::*;
use nalgebra::{DVector, Vector3};
use robot_urdf::{
    crba, external_force_torques, forward_kinematics, gravity, point_jacobian, rnea, Data, Model,
};

/// (name, xml, a link to apply forces at) for serial chains.
fn chains() -> Vec<(String, String, String)> {
    let mut out = vec![
        (
            "arm3".to_string(),
            read(&manifest_path("../models/arm3.urdf")),
            "tool".to_string(),
        ),
        (
            "tiago".to_string(),
            read(&manifest_path("../models/tiago_head.urdf")),
            "head_2_link".to_string(),
        ),
        (
            "arm6".to_string(),
            read(&manifest_path("../models/arm6.urdf")),
            "gripper".to_string(),
        ),
        (
            "panda".to_string(),
            read(&manifest_path("tests/data/panda_like.urdf")),
            "hand".to_string(),
        ),
    ];
    let mut r = rng(21);
    for n in [3usize, 3, 5] {
        out.push((
            format!("random {n}-DoF chain"),
            random_chain_urdf(&mut r, n, true),
            "tool".to_string(),
        ));
    }
    out
}

#[test]
fn lagrangian_by_finite_differences_agrees_with_rnea() {
    let mut r = rng(22);
    for (name, xml, _) in chains() {
        let model = Model::from_urdf_str(&xml, None, None).unwrap();
        let oracle = Oracle::new(&xml);
        let n = model.nv();
        assert_eq!(oracle.nv(), n);
        let mut data = Data::new(&model);
        for _ in 0..8 {
            let q = random_state(&mut r, n, 2.5);
            let qd = random_state(&mut r, n, 2.0);
            let qdd = random_state(&mut r, n, 3.0);
            let tau = rnea(
                &model,
                &mut data,
                q.as_slice(),
                qd.as_slice(),
                qdd.as_slice(),
            )
            .unwrap()
            .clone();
            let tl = oracle.lagrange_torque(q.as_slice(), qd.as_slice(), qdd.as_slice(), 1e-5);
            let e = (&tau - &tl).amax() / tau.amax().max(1.0);
            assert!(e < 1e-7, "{name}: RNEA vs Lagrange {e:e}\n{tau}\n{tl}");
            // Mass matrix from the kinetic energy (polarisation, exact).
            let m = crba(&model, &mut data, q.as_slice()).unwrap();
            let mo = oracle.mass_matrix(q.as_slice());
            let e = (m - &mo).amax() / mo.amax();
            assert!(e < 1e-12, "{name}: CRBA vs kinetic energy {e:e}");
        }
    }
}

#[test]
fn gravity_is_the_gradient_of_the_potential() {
    let mut r = rng(23);
    let h = 1e-6;
    for (name, xml, _) in chains() {
        let mut model = Model::from_urdf_str(&xml, None, None).unwrap();
        let mut oracle = Oracle::new(&xml);
        let n = model.nv();
        for g in [Vector3::new(0.0, 0.0, -9.81), Vector3::new(3.0, -1.0, 2.0)] {
            model.set_gravity(g);
            oracle.gravity = g;
            let mut data = Data::new(&model);
            for _ in 0..10 {
                let q = random_state(&mut r, n, 3.0);
                let gq = gravity(&model, &mut data, q.as_slice()).unwrap();
                let fd = DVector::from_fn(n, |i, _| {
                    let mut qp = q.clone();
                    let mut qm = q.clone();
                    qp[i] += h;
                    qm[i] -= h;
                    (oracle.potential(qp.as_slice()) - oracle.potential(qm.as_slice())) / (2.0 * h)
                });
                let e = (gq - &fd).amax() / fd.amax().max(1e-3);
                assert!(e < 1e-7, "{name}: G vs ∇V {e:e}");
            }
        }
    }
}

#[test]
fn forward_kinematics_and_link_placements_match_the_oracle() {
    let mut r = rng(24);
    for (name, xml, tip) in chains() {
        let model = Model::from_urdf_str(&xml, None, None).unwrap();
        let oracle = Oracle::new(&xml);
        let n = model.nv();
        let mut data = Data::new(&model);
        for _ in 0..10 {
            let q = random_state(&mut r, n, 3.0);
            let poses = forward_kinematics(&model, &mut data, q.as_slice())
                .unwrap()
                .to_vec();
            for (b, link) in model.link_names().iter().enumerate() {
                let (ro, po) = oracle.link_pose(q.as_slice(), link);
                assert!(
                    (poses[b].rotation.matrix() - ro).amax() < 1e-12,
                    "{name}: R of {link}"
                );
                assert!(
                    (poses[b].translation.vector - po).amax() < 1e-12,
                    "{name}: p of {link}"
                );
            }
            // A merged link (e.g. the tool) through its placement in its body.
            let (b, placement) = model.link_placement(&tip).unwrap();
            let p = Vector3::new(0.01, -0.02, 0.03);
            let world = poses[b] * (placement * nalgebra::Point3::from(p));
            let po = oracle.point(q.as_slice(), &tip, &p);
            assert!((world.coords - po).amax() < 1e-12, "{name}: point on {tip}");
        }
    }
}

#[test]
fn point_jacobian_and_external_torques_by_virtual_work() {
    let mut r = rng(25);
    let h = 1e-6;
    for (name, xml, link) in chains() {
        let model = Model::from_urdf_str(&xml, None, None).unwrap();
        let oracle = Oracle::new(&xml);
        let n = model.nv();
        let mut data = Data::new(&model);
        let (body, placement) = model.link_placement(&link).unwrap();
        for _ in 0..10 {
            let q = random_state(&mut r, n, 3.0);
            let dq = random_state(&mut r, n, 1.0);
            let f = Vector3::from(
                random_state(&mut r, 3, 10.0)
                    .fixed_rows::<3>(0)
                    .into_owned(),
            );
            let p_link =
                Vector3::from(random_state(&mut r, 3, 0.1).fixed_rows::<3>(0).into_owned());
            let p_body = (placement * nalgebra::Point3::from(p_link)).coords;
            // δp along δq by central differences of the oracle's kinematics.
            let dp = (oracle.point((&q + &dq * h).as_slice(), &link, &p_link)
                - oracle.point((&q - &dq * h).as_slice(), &link, &p_link))
                / (2.0 * h);
            let j = point_jacobian(&model, &mut data, q.as_slice(), body, &p_body)
                .unwrap()
                .clone();
            let e = (&j * &dq - dp).amax() / dp.amax().max(1e-3);
            assert!(e < 1e-7, "{name}: J δq vs δp {e:e}");
            // Virtual work: τ_F · δq = F · δp.
            let tau =
                external_force_torques(&model, &mut data, q.as_slice(), body, &p_body, &f).unwrap();
            let lhs = tau.dot(&dq);
            let rhs = f.dot(&dp);
            assert!(
                (lhs - rhs).abs() < 1e-7 * rhs.abs().max(1.0),
                "{name}: virtual work {lhs} vs {rhs}"
            );
            // And τ_F = Jᵀ F.
            assert!((j.transpose() * f - tau).amax() < 1e-12);
        }
    }
}

#[test]
fn tiago_force_at_cog_of_link2() {
    // The downstream simulator's use: a world force at the CoG of link 2.
    let model = load(&manifest_path("../models/tiago_head.urdf"));
    let mut data = Data::new(&model);
    let b = model.body_index("head_2_link").unwrap();
    let cog = model.body_com(b).unwrap();
    let m = 1.0;
    let f = Vector3::new(0.0, 0.0, -9.81 * m); // a 1 kg mass hanging at the CoG
    let q = [0.4, -0.3];
    let tau = external_force_torques(&model, &mut data, &q, b, &cog, &f)
        .unwrap()
        .clone();
    // Same as the gravity torque of an extra point mass at the CoG: −(m/m2) G.
    let g = gravity(&model, &mut data, &q).unwrap().clone();
    let m2 = model.body_mass(b).unwrap();
    assert!((tau + g * (m / m2)).amax() < 1e-12);
}
