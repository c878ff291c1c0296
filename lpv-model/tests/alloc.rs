//! The run-time paths allocate nothing: Φ(q, q̇), μ(Φ), ν(Ψ).

mod common;

use common::*;

#[path = "../../bench-support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations;

#[test]
fn scheduling_and_weights_do_not_allocate() {
    for text in [head_text(), head_auto_text()] {
        let lpv = build(&head_variant(&text).unwrap());
        let mut s = lpv.scheduler();
        let shift = lpv.shifting_polytope();
        let mut phi = vec![0.0; lpv.params.len()];
        let mut mu = vec![0.0; lpv.polytope.n_vertices()];
        let mut nu = vec![0.0; shift.n_vertices()];
        let mut g = vec![0.0; 2];
        let mut qdd = vec![0.0; 2];
        let mut gx = vec![0.0; 4];
        let (q, qd, x) = ([0.2, -0.3], [1.0, -0.5], [1.0, -0.5, 0.2, -0.3]);
        s.scheduling(&q, &qd, &mut phi).unwrap();
        let before = allocations();
        for k in 0..1000 {
            let t = k as f64 * 1e-3;
            s.scheduling(&[q[0] + t, q[1] - t], &qd, &mut phi).unwrap();
            s.scheduling_state(&x, &mut phi).unwrap();
            let flags = lpv.polytope.weights(&phi, &mut mu).unwrap();
            assert!(flags.is_clean());
            shift.weights(&[0.3, 1.2], &mut nu).unwrap();
            s.model_eval().gravity_torque(&q, &mut g).unwrap();
            s.gravity_term(&x, &mut gx).unwrap();
            s.model_eval()
                .forward_dynamics(&q, &qd, &[0.1, 0.2], &mut qdd)
                .unwrap();
        }
        let after = allocations();
        assert_eq!(after - before, 0, "allocations in the run-time path");
    }
}
