//! ZOH discretisation against fine RK4 integration of the augmented system.

mod common;

use common::*;
use lpv_model::{zoh, DMatrix};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Φ(Ts) of Ẋ = M X, X(0) = I, by RK4 with `steps` steps (independent of `exp`).
fn rk4_transition(m: &DMatrix<f64>, ts: f64, steps: usize) -> DMatrix<f64> {
    let n = m.nrows();
    let h = ts / steps as f64;
    let mut x = DMatrix::<f64>::identity(n, n);
    for _ in 0..steps {
        let k1 = m * &x;
        let k2 = m * (&x + &k1 * (0.5 * h));
        let k3 = m * (&x + &k2 * (0.5 * h));
        let k4 = m * (&x + &k3 * h);
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    }
    x
}

/// The ZOH by RK4: integrate ẋ = A x + B u over [0, Ts] for x(0) = e_i, u = 0
/// (columns of A_d) and x(0) = 0, u = e_j (columns of B_d).
fn zoh_rk4(a: &DMatrix<f64>, b: &DMatrix<f64>, ts: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    let mut aug = DMatrix::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(a);
    aug.view_mut((0, n), (n, m)).copy_from(b);
    let t = rk4_transition(&aug, ts, 2000);
    (
        t.view((0, 0), (n, n)).into_owned(),
        t.view((0, n), (n, m)).into_owned(),
    )
}

fn check(a: &DMatrix<f64>, b: &DMatrix<f64>, ts: f64) {
    let (ad, bd) = zoh(a, b, ts).unwrap();
    let (ar, br) = zoh_rk4(a, b, ts);
    let ea = (&ad - &ar).amax();
    let eb = (&bd - &br).amax();
    assert!(
        ea < 1e-10 && eb < 1e-10,
        "ZOH vs RK4: |ΔA| = {ea:e}, |ΔB| = {eb:e}"
    );
}

#[test]
fn zoh_matches_rk4_on_the_head_vertices() {
    for text in [head_text(), head_auto_text()] {
        let lpv = build(&head_variant(&text).unwrap());
        for (ac, bc) in lpv.ac.iter().zip(&lpv.bc) {
            check(ac, bc, lpv.ts);
        }
        // And the stored discrete matrices are those of `zoh`.
        let (a0, b0) = zoh(&lpv.ac[0], &lpv.bc[0], lpv.ts).unwrap();
        assert_eq!(a0, lpv.a[0]);
        assert_eq!(b0, lpv.b[0]);
    }
}

#[test]
fn zoh_matches_rk4_on_random_systems() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..20 {
        let n = rng.random_range(1..7usize);
        let m = rng.random_range(1..4usize);
        let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-20.0..20.0));
        let b = DMatrix::from_fn(n, m, |_, _| rng.random_range(-100.0..100.0));
        check(&a, &b, 0.01);
    }
}

#[test]
fn zoh_rejects_bad_input() {
    let a = DMatrix::<f64>::zeros(2, 3);
    let b = DMatrix::<f64>::zeros(2, 1);
    assert!(zoh(&a, &b, 0.01).is_err());
    let a = DMatrix::<f64>::zeros(2, 2);
    assert!(zoh(&a, &b, 0.0).is_err());
    assert!(zoh(&a, &DMatrix::<f64>::zeros(3, 1), 0.01).is_err());
    let mut bad = a.clone();
    bad[(0, 0)] = f64::NAN;
    assert!(zoh(&bad, &b, 0.01).is_err());
}
