//! The paper's TIAGo head embedding (Eq. 4) and the automatic one.

mod common;

use common::*;
use lpv_model::{DMatrix, LpvModel};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot_urdf::{Data, Model};

fn true_f(model: &Model, data: &mut Data, x: &[f64], u: &[f64]) -> Vec<f64> {
    let n = model.nv();
    let (qd, q) = x.split_at(n);
    let qdd = robot_urdf::forward_dynamics(model, data, q, qd, u, None).unwrap();
    qdd.iter().copied().chain(qd.iter().copied()).collect()
}

/// g(x) = [−M⁻¹G; 0], computed independently with nalgebra.
fn gravity_term(model: &Model, data: &mut Data, x: &[f64]) -> Vec<f64> {
    let n = model.nv();
    let q = &x[n..];
    let m = robot_urdf::crba(model, data, q).unwrap().clone();
    let g = robot_urdf::gravity(model, data, q).unwrap().clone();
    let mg = m.cholesky().unwrap().solve(&g);
    (0..n)
        .map(|i| -mg[i])
        .chain(std::iter::repeat_n(0.0, n))
        .collect()
}

fn polytopic_f(lpv: &LpvModel, x: &[f64], u: &[f64], gx: &[f64]) -> Vec<f64> {
    let n = lpv.n_joints;
    let mut sched = lpv.scheduler();
    let mut phi = vec![0.0; lpv.params.len()];
    sched.scheduling(&x[n..], &x[..n], &mut phi).unwrap();
    let mut mu = vec![0.0; lpv.polytope.n_vertices()];
    let flags = lpv.polytope.weights(&phi, &mut mu).unwrap();
    assert!(
        flags.is_clean(),
        "Φ(x) inside its bounds for x in the box: {phi:?}"
    );
    let a = LpvModel::interpolate(&lpv.ac, &mu);
    let b = LpvModel::interpolate(&lpv.bc, &mu);
    let f = a * DMatrix::from_column_slice(2 * n, 1, x) + b * DMatrix::from_column_slice(n, 1, u);
    (0..2 * n).map(|i| f[i] + gx[i]).collect()
}

fn random_state(rng: &mut ChaCha8Rng, lpv: &LpvModel) -> (Vec<f64>, Vec<f64>) {
    let x = (0..2 * lpv.n_joints)
        .map(|i| rng.random_range(lpv.state_min[i]..=lpv.state_max[i]))
        .collect();
    let u = lpv
        .tau_max
        .iter()
        .map(|t| rng.random_range(-t..=*t))
        .collect();
    (x, u)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

#[test]
fn user_embedding_is_the_papers() {
    let d = head_variant(&head_text()).unwrap();
    let lpv = build(&d);
    assert_eq!(lpv.params.len(), 2);
    assert_eq!(lpv.vertices.len(), 4);
    assert_eq!(lpv.params[0].expr, "M11");
    assert_eq!(lpv.params[1].expr, "C21 * qd1");
    // Eq. (10) order: vertex 1 all lower, vertex 2 phi1 upper, vertex 3 phi2 upper.
    let (p1, p2) = (&lpv.params[0], &lpv.params[1]);
    assert_eq!(lpv.vertices[1], vec![p1.max, p2.min]);
    assert_eq!(lpv.vertices[2], vec![p1.min, p2.max]);
    // The non-affine entries are named.
    let na = &lpv.report.non_affine_entries;
    assert!(na.iter().any(|e| e.starts_with("A[0][1]")), "{na:?}");
    assert!(na.iter().any(|e| e.starts_with("B[0][0]")), "{na:?}");
    assert_eq!(na.len(), 2, "{na:?}");
    assert!(lpv.report.warnings.is_empty(), "{:?}", lpv.report.warnings);
    // C selects [qd2, q1, q2] (Eq. 14); C_r selects [q1, q2].
    let c = DMatrix::from_row_slice(3, 4, &[0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.]);
    assert_eq!(lpv.c, c);
    assert_eq!(
        lpv.c_r,
        DMatrix::from_row_slice(2, 4, &[0., 0., 1., 0., 0., 0., 0., 1.])
    );
    assert!((lpv.ts - 0.01).abs() < 1e-15);
}

#[test]
fn head_bounds_match_an_independent_dense_grid() {
    let d = head_variant(&head_text()).unwrap();
    let lpv = build(&d);
    let model = &d.robot.model;
    let mut data = Data::new(model);
    // φ1 = M11(q2), φ2 = C21(q2)·q̇1: extremes of φ2 at q̇1 = ±3 (linear in q̇1).
    let (lo, hi) = (-60f64.to_radians(), 45f64.to_radians());
    let k = 200_001;
    let (mut m_lo, mut m_hi, mut c_abs) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for i in 0..k {
        let q2 = lo + (hi - lo) * i as f64 / (k - 1) as f64;
        let q = [0.3, q2];
        let m11 = robot_urdf::crba(model, &mut data, &q).unwrap()[(0, 0)];
        let c21 = robot_urdf::coriolis_centrifugal(model, &mut data, &q)
            .unwrap()
            .1[(1, 0)];
        m_lo = m_lo.min(m11);
        m_hi = m_hi.max(m11);
        c_abs = c_abs.max(c21.abs());
    }
    let (p1, p2) = (&lpv.params[0], &lpv.params[1]);
    let tol = |v: f64| 1e-9 * v.abs();
    // Ours are at least as extreme as the grid's and agree to the grid's resolution.
    assert!(
        p1.min <= m_lo + 1e-18 && (p1.min - m_lo).abs() < tol(m_lo),
        "{} vs {m_lo}",
        p1.min
    );
    assert!(
        p1.max >= m_hi - 1e-18 && (p1.max - m_hi).abs() < tol(m_hi),
        "{} vs {m_hi}",
        p1.max
    );
    assert!(
        (p2.max - 3.0 * c_abs).abs() < tol(c_abs),
        "{} vs {}",
        p2.max,
        3.0 * c_abs
    );
    assert!(
        (p2.min + 3.0 * c_abs).abs() < tol(c_abs),
        "{} vs {}",
        p2.min,
        -3.0 * c_abs
    );
    // The argmin/argmax states attain the bounds.
    let mut s = lpv.scheduler();
    let mut phi = [0.0; 2];
    for (m, p) in lpv.params.iter().enumerate() {
        for (x, v) in [(&p.argmin, p.min), (&p.argmax, p.max)] {
            s.scheduling_state(x, &mut phi).unwrap();
            assert!(
                (phi[m] - v).abs() <= 1e-15 * v.abs().max(1e-3),
                "{} at {x:?}",
                p.name
            );
            for (i, xi) in x.iter().enumerate() {
                assert!(*xi >= lpv.state_min[i] && *xi <= lpv.state_max[i]);
            }
        }
    }
    // Table 2 contains our φ1 range (and φ2's, by a factor ~2.1: see the README).
    assert!(0.0055 <= p1.min && p1.max <= 0.0091);
    assert!(-0.0110 <= p2.min && p2.max <= 0.0110);
}

#[test]
fn head_user_embedding_exact_where_it_should_be() {
    let d = head_variant(&head_text()).unwrap();
    let lpv = build(&d);
    let model = &d.robot.model;
    let mut data = Data::new(model);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut worst_row0 = 0.0f64;
    for _ in 0..300 {
        let (x, u) = random_state(&mut rng, &lpv);
        let f = true_f(model, &mut data, &x, &u);
        let gx = gravity_term(model, &mut data, &x);
        let mut gs = [0.0; 4];
        lpv.scheduler().gravity_term(&x, &mut gs).unwrap();
        assert!(
            max_abs_diff(&gs, &gx) < 1e-12 * gx[1].abs().max(1.0),
            "gravity term {gs:?} vs {gx:?}"
        );
        let scale = f[..2].iter().fold(1.0f64, |m, v| m.max(v.abs()));
        // 1. The quasi-LPV model A(Φ(x))x + B(Φ(x))u + g(x) is exact everywhere.
        let mut s = lpv.scheduler();
        let mut phi = [0.0; 2];
        s.scheduling_state(&x, &mut phi).unwrap();
        let (a, b) = lpv.continuous_at(&phi).unwrap();
        let fe =
            a * DMatrix::from_column_slice(4, 1, &x) + b * DMatrix::from_column_slice(2, 1, &u);
        let fe: Vec<f64> = (0..4).map(|i| fe[i] + gx[i]).collect();
        assert!(
            max_abs_diff(&fe, &f) < 1e-12 * scale,
            "embedding error at {x:?}"
        );
        // 2. The polytopic model: the rows affine in Φ (q̈2: −φ2/M22, 1/M22; and
        //    the kinematic rows) are exact everywhere; the q̈1 row interpolates
        //    2φ2/φ1 and 1/φ1 and is not.
        let fp = polytopic_f(&lpv, &x, &u, &gx);
        for i in 1..4 {
            assert!(
                (fp[i] - f[i]).abs() < 1e-12 * scale,
                "row {i} at {x:?}: {} vs {}",
                fp[i],
                f[i]
            );
        }
        worst_row0 = worst_row0.max((fp[0] - f[0]).abs() / scale);
    }
    assert!(
        worst_row0 > 1e-4,
        "the q̈1 row should show the interpolation error, got {worst_row0:e}"
    );
    // 3. At its definition points — φ1 at a bound, i.e. q2 at argmin/argmax φ1
    //    (the polytope's φ1 faces, where φ2 enters affinely) — it is exact.
    let p1 = lpv.params[0].clone();
    for q2 in [p1.argmin[3], p1.argmax[3]] {
        for _ in 0..50 {
            let (mut x, u) = random_state(&mut rng, &lpv);
            x[3] = q2;
            let f = true_f(model, &mut data, &x, &u);
            let gx = gravity_term(model, &mut data, &x);
            let fp = polytopic_f(&lpv, &x, &u, &gx);
            let scale = f[..2].iter().fold(1.0f64, |m, v| m.max(v.abs()));
            assert!(
                max_abs_diff(&fp, &f) < 1e-11 * scale,
                "at φ1 bound, x = {x:?}: {fp:?} vs {f:?}"
            );
        }
    }
    // The report agrees.
    let e = &lpv.exactness;
    assert!(e.embedding_max_abs < 1e-9, "{e:?}");
    assert!(
        e.continuous_row_max_abs[0] > 1.0 && e.continuous_row_max_abs[1] < 1e-9,
        "{e:?}"
    );
}

#[test]
fn head_auto_embedding_is_exact() {
    let d = head_variant(&head_auto_text()).unwrap();
    let lpv = build(&d);
    // −M⁻¹C has three non-constant entries (C22 = 0), M⁻¹ one (M22 constant).
    assert_eq!(lpv.params.len(), 4, "{:?}", lpv.params);
    assert_eq!(lpv.vertices.len(), 16);
    assert!(lpv.report.non_affine_entries.is_empty());
    let model = &d.robot.model;
    let mut data = Data::new(model);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..200 {
        let (x, u) = random_state(&mut rng, &lpv);
        let f = true_f(model, &mut data, &x, &u);
        let gx = gravity_term(model, &mut data, &x);
        let fp = polytopic_f(&lpv, &x, &u, &gx);
        let scale = f[..2].iter().fold(1.0f64, |m, v| m.max(v.abs()));
        assert!(max_abs_diff(&fp, &f) < 1e-12 * scale, "x = {x:?}");
    }
    assert!(
        lpv.exactness.continuous_max_rel < 1e-12,
        "{:?}",
        lpv.exactness
    );
}

#[test]
fn discrete_error_is_second_order_in_ts_for_the_exact_embedding() {
    // In the asymptotic regime (at 10 ms full torque changes q̇ by ~10 rad/s per
    // step, so higher orders still matter there): 2 ms against 1 ms.
    let t = head_auto_text();
    let e2 = build(&head_variant(&t.replace("ts = \"10 ms\"", "ts = \"2 ms\"")).unwrap()).exactness;
    let e1 = build(&head_variant(&t.replace("ts = \"10 ms\"", "ts = \"1 ms\"")).unwrap()).exactness;
    let ratio = e2.discrete_max_abs / e1.discrete_max_abs;
    assert!(
        (3.5..4.6).contains(&ratio),
        "halving Ts should divide the local error by ~4, got {ratio}"
    );
}

/// Φ = (M11, C21 q̇1) reads one unit-velocity pass of the paper's B, C
/// (`C21` is `Γ_211`, pass 0): the scheduler skips pass 1, and its Φ has the
/// bits of the parameters evaluated on every slot filled.
#[test]
fn head_scheduler_fills_only_the_pass_it_reads() {
    use lpv_model::scheduling::{ModelEval, Needs};
    let d = head_variant(&head_text()).unwrap();
    let lpv = build(&d);
    let mut sched = lpv.scheduler();
    let needs = sched.needs();
    assert!(needs.mass && needs.paper_bc && !needs.inverse && !needs.gravity && !needs.coriolis);
    assert_eq!(needs.paper_skip, 0b10, "{needs:?}");
    assert!(needs.paper_pass(0) && !needs.paper_pass(1));
    let mut all = ModelEval::new(sched.robot());
    let params = sched.params().to_vec();
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let mut phi = [0.0; 2];
    for _ in 0..200 {
        let (x, _) = random_state(&mut rng, &lpv);
        let (qd, q) = x.split_at(lpv.n_joints);
        sched.scheduling(q, qd, &mut phi).unwrap();
        all.fill(q, qd, Needs::all()).unwrap();
        for (p, e) in phi.iter().zip(&params) {
            assert_eq!(
                p.to_bits(),
                e.eval(all.slots()).to_bits(),
                "Φ at q = {q:?}, q̇ = {qd:?}"
            );
        }
    }
    // The union of two needs skips only what neither reads.
    let none = Needs {
        paper_bc: true,
        paper_skip: 0b01,
        ..Needs::default()
    };
    assert_eq!(needs.union(none).paper_skip, 0);
    assert_eq!(needs.union(Needs::default()).paper_skip, 0b10);
}
