//! The baselines' control steps allocate nothing (as `alloc.rs` checks for
//! the complete step): a counting global allocator sees no allocation across
//! many `pd-g` and computed-torque steps (good, faulty and saturating
//! measurements), nor in evaluating a CSV trajectory's spline and an
//! expression reference's derivatives. One test per binary: the counter is
//! global.

use lpv_model::Design;
use lpv_runtime::baselines::{
    computed_torque_reset, computed_torque_step, pd_gravity_step, ComputedTorqueData,
    ComputedTorqueModel, PdGravityData, PdGravityModel,
};
use lpv_runtime::StepFlags;
use lpv_sim::scenario::{JointBox, Scenario, SplineEnds, Trajectory};

#[path = "../../bench-support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations;

#[test]
fn baseline_steps_do_not_allocate() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let design = Design::from_file(format!("{root}/designs/arm3.toml")).unwrap();
    let pdg = PdGravityModel::from_design(&design).unwrap();
    let mut pdg_data = PdGravityData::new(&pdg);
    let ct = ComputedTorqueModel::from_design(&design).unwrap();
    let mut ct_data = ComputedTorqueData::new(&ct);
    computed_torque_reset(&ct, &mut ct_data, &[0.0; 6]);
    let traj = Trajectory::from_knots(
        "alloc",
        vec![0.0, 0.5, 1.2, 2.0, 3.0],
        vec![
            0.0, 0.0, 0.0, 0.2, 0.1, -0.1, 0.3, 0.4, -0.3, 0.1, 0.2, -0.2, 0.0, 0.0, 0.0,
        ],
        3,
        SplineEnds::NotAKnot,
    )
    .unwrap();
    let ys: Vec<[f64; 6]> = (0..300)
        .map(|k| {
            let t = k as f64 * 0.01;
            match k {
                50..=53 => [f64::NAN, 0.0, 0.0, 0.1, 0.2, -0.3],
                // far from the reference: torques saturate
                100..=105 => [0.0, 0.0, 0.0, 2.5, -1.4, 2.0],
                _ => [0.1 * t.cos(), 0.0, -0.1, 0.2 * t.sin(), 0.3, -0.2 * t],
            }
        })
        .collect();
    let scen = Scenario::from_toml_str(
        "duration = 3\n[reference]\nq = [\"0.3*sin(t)\", \"0.1*t^2\", \"-0.2\"]\n",
        "<alloc>",
        &JointBox {
            lower: vec![-1.0; 3],
            upper: vec![1.0; 3],
        },
    )
    .unwrap();
    let (mut q, mut qd, mut qdd) = ([0.0; 3], [0.0; 3], [0.0; 3]);
    let (mut eq, mut eqd, mut eqdd) = ([0.0; 3], [0.0; 3], [0.0; 3]);
    let mut seen = StepFlags::EMPTY;
    // Warm up.
    pd_gravity_step(&pdg, &mut pdg_data, &q, &qd, &ys[0][3..], &ys[0][..3]);
    computed_torque_step(&ct, &mut ct_data, &ys[0], &q, &qd, &qdd);
    let before = allocations();
    for (k, y) in ys.iter().enumerate() {
        let t = k as f64 * 0.012 - 0.5;
        traj.eval(t, &mut q, &mut qd, &mut qdd);
        scen.reference_derivatives_into(t, &mut eq, &mut eqd, &mut eqdd);
        assert!(eqd.iter().chain(&eqdd).all(|v| v.is_finite()));
        let a = pd_gravity_step(&pdg, &mut pdg_data, &q, &qd, &y[3..], &y[..3]);
        assert!(a.iter().all(|v| v.is_finite()));
        seen.insert(pdg_data.flags);
        let b = computed_torque_step(&ct, &mut ct_data, y, &q, &qd, &qdd);
        assert!(b.iter().all(|v| v.is_finite()));
        seen.insert(ct_data.flags);
    }
    let after = allocations();
    assert_eq!(
        after - before,
        0,
        "the baselines allocated {} times",
        after - before
    );
    assert!(seen.contains(StepFlags::FAULT) && seen.any_saturated());
}
