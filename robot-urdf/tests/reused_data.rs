//! A `Data` reused across calls gives, bit for bit, what a fresh `Data`
//! gives: the sin/cos of each joint angle is kept in `Data` and recomputed
//! only when that angle changes, so a stale entry would show here. The
//! sequence of configurations repeats whole configurations, changes one
//! joint at a time, and flips the sign of a zero angle (`0.0` and `-0.0`
//! have the same sine magnitude but are different numbers).

mod common;

use common::*;
use nalgebra::Vector3;
use robot_urdf::{
    crba, external_force_torques, forward_dynamics, forward_kinematics, gravity, nonlinear_effects,
    rnea, Data, Model,
};

/// Every algorithm that reads `q` through the sin/cos cache, on `data`;
/// the results as raw bits.
fn outputs(model: &Model, data: &mut Data, q: &[f64], qd: &[f64]) -> Vec<u64> {
    let n = model.nv();
    let qdd: Vec<f64> = (0..n).map(|i| 0.3 - 0.1 * i as f64).collect();
    let tau: Vec<f64> = (0..n).map(|i| 0.2 * i as f64 - 0.1).collect();
    let p = Vector3::new(0.01, -0.02, 0.03);
    let f = Vector3::new(1.0, 2.0, -3.0);
    let mut v: Vec<f64> = Vec::new();
    v.extend(rnea(model, data, q, qd, &qdd).unwrap().iter());
    v.extend(
        forward_dynamics(model, data, q, qd, &tau, None)
            .unwrap()
            .iter(),
    );
    v.extend(crba(model, data, q).unwrap().iter());
    v.extend(gravity(model, data, q).unwrap().iter());
    v.extend(nonlinear_effects(model, data, q, qd).unwrap().iter());
    v.extend(
        external_force_torques(model, data, q, n, &p, &f)
            .unwrap()
            .iter(),
    );
    for pose in forward_kinematics(model, data, q).unwrap() {
        v.extend(pose.to_homogeneous().iter());
    }
    v.into_iter().map(f64::to_bits).collect()
}

#[test]
fn a_reused_data_gives_the_bits_of_a_fresh_one() {
    let mut r = rng(17);
    for path in shipped_files() {
        let model = load(&path);
        let n = model.nv();
        let mut reused = Data::new(&model);
        let base = random_state(&mut r, n, 1.5);
        let qd = random_state(&mut r, n, 1.0);
        let mut seq: Vec<Vec<f64>> = vec![vec![0.0; n], vec![-0.0; n], base.as_slice().to_vec()];
        // The same configuration twice, then one joint at a time.
        seq.push(base.as_slice().to_vec());
        for i in 0..n {
            let mut q = seq.last().unwrap().clone();
            q[i] += 0.25;
            seq.push(q);
        }
        seq.push(base.as_slice().to_vec());
        seq.push(random_state(&mut r, n, 3.0).as_slice().to_vec());
        seq.push(vec![0.0; n]);
        for (k, q) in seq.iter().enumerate() {
            let a = outputs(&model, &mut reused, q, qd.as_slice());
            let b = outputs(&model, &mut Data::new(&model), q, qd.as_slice());
            assert!(a == b, "{path}: configuration {k} of the sequence differs");
        }
    }
}
