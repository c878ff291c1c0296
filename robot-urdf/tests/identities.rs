//! Identities between the algorithms at random states, on the shipped models
//! and on random chains (2, 3, 6, 7 joints; fixed joints, offsets, rotations,
//! non-unit axes), plus finite-difference checks of Ṁ − 2C and the
//! Christoffel symbols.

mod common;

use common::*;
use nalgebra::{DMatrix, DVector, Vector3};
use robot_urdf::{
    coriolis_centrifugal, coriolis_matrix, crba, forward_dynamics, gravity, nonlinear_effects,
    pair_index, rnea, Data, Model,
};

/// Models under test: the shipped files and random chains.
fn models() -> Vec<(String, Model)> {
    let mut out: Vec<(String, Model)> = shipped_files()
        .into_iter()
        .map(|p| (p.clone(), load(&p)))
        .collect();
    let mut r = rng(7);
    for (i, n) in [2usize, 3, 6, 7, 2, 3, 6, 7].into_iter().enumerate() {
        let xml = random_chain_urdf(&mut r, n, i < 4 || i % 2 == 0);
        let mut m = Model::from_urdf_str(&xml, None, None).unwrap();
        if i >= 4 {
            // A gravity not along −Z, to exercise the gravity parameter.
            m.set_gravity(Vector3::new(1.5, -2.0, -9.0));
        }
        assert_eq!(m.nv(), n);
        out.push((format!("random chain {i} ({n} joints)"), m));
    }
    out
}

fn mp_scale(model: &Model, data: &mut Data, q: &DVector<f64>) -> f64 {
    crba(model, data, q.as_slice()).unwrap().amax()
}

fn scale_of(m: &DMatrix<f64>) -> f64 {
    m.amax().max(1e-3)
}

#[test]
fn eq1_decomposition_reproduces_rnea() {
    let mut r = rng(11);
    for (name, model) in models() {
        let n = model.nv();
        let mut data = Data::new(&model);
        for _ in 0..40 {
            let q = random_state(&mut r, n, 3.0);
            let qd = random_state(&mut r, n, 3.0);
            let qdd = random_state(&mut r, n, 5.0);
            let tau = rnea(
                &model,
                &mut data,
                q.as_slice(),
                qd.as_slice(),
                qdd.as_slice(),
            )
            .unwrap()
            .clone();
            let m = crba(&model, &mut data, q.as_slice()).unwrap().clone();
            let g = gravity(&model, &mut data, q.as_slice()).unwrap().clone();
            let (b, c) = coriolis_centrifugal(&model, &mut data, q.as_slice()).unwrap();
            let (b, c) = (b.clone(), c.clone());
            // [q̇q̇] in lexicographic pair order, [q̇²].
            let mut qq = DVector::zeros(n * (n - 1) / 2);
            for j in 0..n {
                for k in j + 1..n {
                    qq[pair_index(n, j, k).unwrap()] = qd[j] * qd[k];
                }
            }
            let q2 = qd.map(|v| v * v);
            let eq1 = &m * &qdd + &b * &qq + &c * &q2 + &g;
            let scale = tau.amax().max(1.0);
            let e = (&eq1 - &tau).amax() / scale;
            assert!(e < 1e-10, "{name}: Eq. (1) vs RNEA rel. error {e:e}");
            // nle = C(q, q̇) q̇ + G, and = RNEA at q̈ = 0.
            let cm = coriolis_matrix(&model, &mut data, q.as_slice(), qd.as_slice())
                .unwrap()
                .clone();
            let nle = nonlinear_effects(&model, &mut data, q.as_slice(), qd.as_slice())
                .unwrap()
                .clone();
            let e = (&cm * &qd + &g - &nle).amax() / scale;
            assert!(e < 1e-10, "{name}: C q̇ + G vs n rel. error {e:e}");
            let e = (&m * &qdd + &nle - &tau).amax() / scale;
            assert!(e < 1e-10, "{name}: M q̈ + n vs τ rel. error {e:e}");
            // G = RNEA(q, 0, 0).
            let z = DVector::zeros(n);
            let g2 = rnea(&model, &mut data, q.as_slice(), z.as_slice(), z.as_slice()).unwrap();
            assert!(
                (g2 - &g).amax() / g.amax().max(1.0) < 1e-12,
                "{name}: G vs RNEA"
            );
            // M column j = RNEA(q, 0, e_j) − G (independent of the CRBA).
            for j in 0..n {
                let mut e = DVector::zeros(n);
                e[j] = 1.0;
                let t = rnea(&model, &mut data, q.as_slice(), z.as_slice(), e.as_slice()).unwrap();
                let col = t - &g;
                let err = (col - m.column(j)).amax() / scale_of(&m);
                assert!(err < 1e-12, "{name}: M column {j} vs RNEA, {err:e}");
            }
        }
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let mut r = rng(12);
    for (name, model) in models() {
        let n = model.nv();
        let mut data = Data::new(&model);
        for _ in 0..50 {
            let q = random_state(&mut r, n, 3.2);
            let m = crba(&model, &mut data, q.as_slice()).unwrap().clone();
            assert_eq!(m, m.transpose(), "{name}: M not exactly symmetric");
            // Independent check: eigenvalues by nalgebra's symmetric eigensolver.
            let eig = m.clone().symmetric_eigen();
            let min = eig.eigenvalues.min();
            assert!(min > 0.0, "{name}: M not PD, min eigenvalue {min:e}");
        }
    }
}

#[test]
fn mdot_minus_two_c_is_skew_symmetric() {
    let mut r = rng(13);
    let h = 1e-6;
    for (name, model) in models() {
        let n = model.nv();
        let mut data = Data::new(&model);
        for _ in 0..20 {
            let q = random_state(&mut r, n, 3.0);
            let qd = random_state(&mut r, n, 3.0);
            let mp = crba(&model, &mut data, (&q + &qd * h).as_slice())
                .unwrap()
                .clone();
            let mm = crba(&model, &mut data, (&q - &qd * h).as_slice())
                .unwrap()
                .clone();
            let mdot = (mp - mm) / (2.0 * h);
            let c = coriolis_matrix(&model, &mut data, q.as_slice(), qd.as_slice())
                .unwrap()
                .clone();
            let s = &mdot - &c * 2.0;
            // Scale: the size of the terms (|M| |q̇| bounds the finite-difference noise).
            let scale = scale_of(&mdot).max(mp_scale(&model, &mut data, &q) * qd.amax());
            let sym = (&s + s.transpose()).amax() / scale;
            assert!(sym < 1e-8, "{name}: Ṁ − 2C not skew ({sym:e})");
            // Sanity: the test can fail — C alone is not skew-symmetric-making
            // (Ṁ − C is not skew in general).
            let s1 = &mdot - &c;
            let not_skew = (&s1 + s1.transpose()).amax() / scale;
            assert!(not_skew > 1e-3, "{name}: test would not detect a wrong C");
        }
    }
}

#[test]
fn coriolis_matrix_is_the_christoffel_one() {
    // C_ij = Σ_k Γ_ijk q̇_k with Γ_ijk = ½(∂_k M_ij + ∂_j M_ik − ∂_i M_jk), ∂M by
    // central differences.
    let mut r = rng(14);
    let h = 1e-6;
    for (name, model) in models().into_iter().take(8) {
        let n = model.nv();
        let mut data = Data::new(&model);
        for _ in 0..5 {
            let q = random_state(&mut r, n, 3.0);
            let qd = random_state(&mut r, n, 3.0);
            let dm: Vec<DMatrix<f64>> = (0..n)
                .map(|k| {
                    let mut qp = q.clone();
                    let mut qm = q.clone();
                    qp[k] += h;
                    qm[k] -= h;
                    let a = crba(&model, &mut data, qp.as_slice()).unwrap().clone();
                    let b = crba(&model, &mut data, qm.as_slice()).unwrap().clone();
                    (a - b) / (2.0 * h)
                })
                .collect();
            let c_fd = DMatrix::from_fn(n, n, |i, j| {
                (0..n)
                    .map(|k| 0.5 * (dm[k][(i, j)] + dm[j][(i, k)] - dm[i][(j, k)]) * qd[k])
                    .sum::<f64>()
            });
            let c = coriolis_matrix(&model, &mut data, q.as_slice(), qd.as_slice()).unwrap();
            let e = (c - &c_fd).amax() / scale_of(&c_fd);
            assert!(e < 1e-7, "{name}: C vs Christoffel FD {e:e}");
            // Paper's B and C from the same symbols.
            let (b, cc) = coriolis_centrifugal(&model, &mut data, q.as_slice()).unwrap();
            for i in 0..n {
                for j in 0..n {
                    let gamma_ijj = 0.5 * (2.0 * dm[j][(i, j)] - dm[i][(j, j)]);
                    assert!((cc[(i, j)] - gamma_ijj).abs() < 1e-7 * scale_of(&c_fd).max(1.0));
                    for k in j + 1..n {
                        let gamma = 0.5 * (dm[k][(i, j)] + dm[j][(i, k)] - dm[i][(j, k)]);
                        let bv = b[(i, pair_index(n, j, k).unwrap())];
                        assert!((bv - 2.0 * gamma).abs() < 1e-7 * scale_of(&c_fd).max(1.0));
                    }
                }
            }
        }
    }
}

#[test]
fn forward_dynamics_inverts_rnea() {
    let mut r = rng(15);
    for (name, model) in models() {
        let n = model.nv();
        let mut data = Data::new(&model);
        for _ in 0..30 {
            let q = random_state(&mut r, n, 3.0);
            let qd = random_state(&mut r, n, 3.0);
            let qdd = random_state(&mut r, n, 5.0);
            let text = random_state(&mut r, n, 2.0);
            let tau = rnea(
                &model,
                &mut data,
                q.as_slice(),
                qd.as_slice(),
                qdd.as_slice(),
            )
            .unwrap()
            .clone();
            let tau_motor = &tau - &text;
            let a = forward_dynamics(
                &model,
                &mut data,
                q.as_slice(),
                qd.as_slice(),
                tau_motor.as_slice(),
                Some(text.as_slice()),
            )
            .unwrap();
            let e = (a - &qdd).amax() / qdd.amax();
            assert!(e < 1e-9, "{name}: forward dynamics vs RNEA {e:e}");
            let a = forward_dynamics(
                &model,
                &mut data,
                q.as_slice(),
                qd.as_slice(),
                tau.as_slice(),
                None,
            )
            .unwrap();
            assert!((a - &qdd).amax() / qdd.amax() < 1e-9);
        }
    }
}

#[test]
fn pair_order_is_lexicographic() {
    let n = 4;
    let pairs: Vec<(usize, usize)> = (0..n)
        .flat_map(|j| (j + 1..n).map(move |k| (j, k)))
        .collect();
    for (idx, (j, k)) in pairs.iter().enumerate() {
        assert_eq!(pair_index(n, *j, *k), Some(idx));
    }
    assert_eq!(pair_index(n, 2, 2), None);
    assert_eq!(pair_index(n, 3, 1), None);
    assert_eq!(pair_index(n, 1, 4), None);
    assert_eq!(pair_index(n, usize::MAX, 2), None);
}

#[test]
fn dimension_errors_not_panics() {
    let model = load(&manifest_path("tests/data/panda_like.urdf"));
    let mut data = Data::new(&model);
    let z7 = [0.0; 7];
    let z6 = [0.0; 6];
    assert!(matches!(
        rnea(&model, &mut data, &z6, &z7, &z7),
        Err(robot_urdf::Error::Dimension {
            what: "q",
            expected: 7,
            got: 6
        })
    ));
    assert!(rnea(&model, &mut data, &z7, &z6, &z7).is_err());
    assert!(rnea(&model, &mut data, &z7, &z7, &z6).is_err());
    assert!(crba(&model, &mut data, &z6).is_err());
    assert!(gravity(&model, &mut data, &[]).is_err());
    assert!(coriolis_matrix(&model, &mut data, &z7, &z6).is_err());
    assert!(coriolis_centrifugal(&model, &mut data, &z6).is_err());
    assert!(forward_dynamics(&model, &mut data, &z7, &z7, &z7, Some(&z6)).is_err());
    assert!(robot_urdf::external_force_torques(
        &model,
        &mut data,
        &z7,
        8,
        &Vector3::zeros(),
        &Vector3::zeros()
    )
    .is_err());
    assert!(robot_urdf::point_jacobian(&model, &mut data, &z7, 9, &Vector3::zeros()).is_err());
    // A workspace built for another model.
    let other = load(&manifest_path("../models/tiago_head.urdf"));
    let mut other_data = Data::new(&other);
    assert!(rnea(&model, &mut other_data, &z7, &z7, &z7).is_err());
    assert!(model.body_com(8).is_err());
    // A singular configuration cannot occur, but non-finite input is reported.
    let nan = [f64::NAN; 7];
    assert!(forward_dynamics(&model, &mut data, &nan, &z7, &z7, None).is_err());
}
