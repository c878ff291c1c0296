//! Total energy is conserved in free, unforced, undamped motion integrated
//! finely with RK4 (forward dynamics with gravity), and is *not* conserved when
//! the velocity terms are dropped (so the test can fail).

mod common;

use common::*;
use nalgebra::DVector;
use robot_urdf::{crba, forward_dynamics, gravity, Data, Model};

fn energy(
    model: &Model,
    data: &mut Data,
    oracle: &Oracle,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> f64 {
    let m = crba(model, data, q.as_slice()).unwrap();
    0.5 * qd.dot(&(m * qd)) + oracle.potential(q.as_slice())
}

/// q̈ from the full forward dynamics, or with the velocity terms dropped.
fn accel(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    full: bool,
) -> DVector<f64> {
    let n = model.nv();
    let zero = vec![0.0; n];
    if full {
        forward_dynamics(model, data, q.as_slice(), qd.as_slice(), &zero, None)
            .unwrap()
            .clone()
    } else {
        let g = gravity(model, data, q.as_slice()).unwrap().clone();
        let m = crba(model, data, q.as_slice()).unwrap().clone();
        m.cholesky().unwrap().solve(&(-g))
    }
}

fn simulate(
    model: &Model,
    oracle: &Oracle,
    q0: &DVector<f64>,
    qd0: &DVector<f64>,
    dt: f64,
    steps: usize,
    full: bool,
) -> (f64, f64) {
    let mut data = Data::new(model);
    let (mut q, mut qd) = (q0.clone(), qd0.clone());
    let e0 = energy(model, &mut data, oracle, &q, &qd);
    let mut drift: f64 = 0.0;
    for _ in 0..steps {
        let k1v = accel(model, &mut data, &q, &qd, full);
        let k1q = qd.clone();
        let (q2, qd2) = (&q + &k1q * (dt / 2.0), &qd + &k1v * (dt / 2.0));
        let k2v = accel(model, &mut data, &q2, &qd2, full);
        let k2q = qd2;
        let (q3, qd3) = (&q + &k2q * (dt / 2.0), &qd + &k2v * (dt / 2.0));
        let k3v = accel(model, &mut data, &q3, &qd3, full);
        let k3q = qd3;
        let (q4, qd4) = (&q + &k3q * dt, &qd + &k3v * dt);
        let k4v = accel(model, &mut data, &q4, &qd4, full);
        let k4q = qd4;
        q += (k1q + &k2q * 2.0 + &k3q * 2.0 + k4q) * (dt / 6.0);
        qd += (k1v + &k2v * 2.0 + &k3v * 2.0 + k4v) * (dt / 6.0);
        drift = drift.max((energy(model, &mut data, oracle, &q, &qd) - e0).abs());
    }
    (drift, (&qd - qd0).amax())
}

#[test]
fn energy_is_conserved_in_free_motion() {
    let mut r = rng(31);
    let mut cases: Vec<(String, String)> = shipped_files()
        .into_iter()
        .map(|p| (p.clone(), read(&p)))
        .collect();
    cases.push(("random 4-DoF".into(), random_chain_urdf(&mut r, 4, true)));
    for (name, xml) in cases {
        let model = Model::from_urdf_str(&xml, None, None).unwrap();
        let oracle = Oracle::new(&xml);
        let n = model.nv();
        let q0 = random_state(&mut r, n, 1.5);
        let qd0 = random_state(&mut r, n, 2.0);
        let mut data = Data::new(&model);
        // Energy scale: kinetic energy plus the potential swing of the motion.
        let t0 = {
            let m = crba(&model, &mut data, q0.as_slice()).unwrap();
            0.5 * qd0.dot(&(m * &qd0))
        };
        let (drift, moved) = simulate(&model, &oracle, &q0, &qd0, 2e-4, 2500, true);
        assert!(moved > 0.05, "{name}: the motion is trivial");
        assert!(
            drift < 1e-8 * t0.max(1e-3),
            "{name}: energy drift {drift:e} (T0 = {t0:e})"
        );
        let (bad, _) = simulate(&model, &oracle, &q0, &qd0, 2e-4, 2500, false);
        assert!(
            bad > 1e3 * drift.max(1e-12),
            "{name}: dropping C did not break energy ({bad:e})"
        );
    }
}
