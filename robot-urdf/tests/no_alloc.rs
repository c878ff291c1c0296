//! No algorithm allocates after `Data::new`: a counting global allocator
//! observes the calls (this file holds a single test, so no other test thread
//! allocates meanwhile).

mod common;

use common::*;
use nalgebra::Vector3;
use robot_urdf::{
    coriolis_centrifugal, coriolis_matrix, crba, external_force_torques, forward_dynamics,
    forward_kinematics, gravity, nonlinear_effects, point_jacobian, rnea, Data, InnerLoopDynamics,
    TwoJointDynamics,
};

#[path = "../../bench-support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations;

#[test]
fn algorithms_do_not_allocate() {
    for path in shipped_files() {
        let model = load(&path);
        let n = model.nv();
        let mut data = Data::new(&model);
        let q: Vec<f64> = (0..n).map(|i| 0.1 * i as f64 - 0.3).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.5 - 0.2 * i as f64).collect();
        let qdd: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        let tau_ext = vec![0.1; n];
        let p = Vector3::new(0.01, 0.02, 0.03);
        let f = Vector3::new(1.0, -2.0, 3.0);
        let short = vec![0.0; n - 1];
        // The closed form of the two-joint head (built before counting).
        let two = TwoJointDynamics::for_model(&model);
        let inner = InnerLoopDynamics::for_model(&model);
        let mut w = nalgebra::DMatrix::zeros(n, n);
        let before = allocations();
        for _ in 0..10 {
            rnea(&model, &mut data, &q, &qd, &qdd).unwrap();
            crba(&model, &mut data, &q).unwrap();
            gravity(&model, &mut data, &q).unwrap();
            nonlinear_effects(&model, &mut data, &q, &qd).unwrap();
            coriolis_matrix(&model, &mut data, &q, &qd).unwrap();
            coriolis_centrifugal(&model, &mut data, &q).unwrap();
            forward_dynamics(&model, &mut data, &q, &qd, &qdd, Some(&tau_ext)).unwrap();
            forward_kinematics(&model, &mut data, &q).unwrap();
            external_force_torques(&model, &mut data, &q, n, &p, &f).unwrap();
            point_jacobian(&model, &mut data, &q, n, &p).unwrap();
            // The error path allocates nothing either.
            assert!(rnea(&model, &mut data, &short, &qd, &qdd).is_err());
            inner
                .forward_dynamics(&model, &mut data, &q, &qd, &qdd)
                .unwrap();
            inner
                .inverse_dynamics(&model, &mut data, &q, &qd, &qdd)
                .unwrap();
            inner
                .inverse_mass_matrix(&model, &mut data, &q, &mut w)
                .unwrap();
            if let Some(two) = &two {
                two.forward_dynamics(&q, &qd, &qdd).unwrap();
                two.inverse_dynamics(&q, &qd, &qdd).unwrap();
                two.inverse_mass_matrix(&q).unwrap();
                assert!(two.forward_dynamics(&short, &qd, &qdd).is_err());
            }
        }
        let after = allocations();
        assert_eq!(after - before, 0, "{path}: {} allocations", after - before);
    }
    // The counter works.
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 100]);
    drop(v);
    assert!(allocations() > before);
}
