//! Fuzz target: the URDF loader (`robot_urdf::Model::from_urdf_str_named`)
//! and, on every accepted model, the dynamics algorithms at a fixed state.
//! Nothing may panic; every rejection names the source.
#![no_main]

use libfuzzer_sys::fuzz_target;
use robot_urdf::nalgebra::Vector3;
use robot_urdf::{
    crba, forward_dynamics, forward_kinematics, gravity, nonlinear_effects, Data, Model,
};

const NAME: &str = "fuzz-input.urdf";

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Model::from_urdf_str_named(text, NAME, None, None) {
        Err(e) => {
            let msg = e.to_string();
            assert!(!msg.is_empty());
            if matches!(e, robot_urdf::Error::Urdf { .. }) {
                assert!(msg.contains(NAME), "error does not name the source: {msg}");
            }
        }
        Ok(model) => {
            let n = model.nv();
            if n > 64 {
                return;
            }
            let mut d = Data::new(&model);
            let q: Vec<f64> = (0..n).map(|i| 0.1 * (i as f64 + 1.0)).collect();
            let qd: Vec<f64> = (0..n).map(|i| -0.2 * (i as f64 + 1.0)).collect();
            let tau = vec![0.5; n];
            let _ = crba(&model, &mut d, &q);
            let _ = gravity(&model, &mut d, &q);
            let _ = nonlinear_effects(&model, &mut d, &q, &qd);
            let _ = forward_dynamics(&model, &mut d, &q, &qd, &tau, None);
            let _ = forward_kinematics(&model, &mut d, &q);
            let _ = robot_urdf::external_force_torques(
                &model,
                &mut d,
                &q,
                n,
                &Vector3::zeros(),
                &Vector3::new(0.0, 0.0, -1.0),
            );
        }
    }
});
