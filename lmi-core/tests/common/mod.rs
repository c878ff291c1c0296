//! Shared helpers of the integration tests: independent oracles on nalgebra.
#![allow(dead_code)]

use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// ZOH-discretised double integrator with sampling time `ts`: x = [position, velocity].
pub fn double_integrator(ts: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let a = DMatrix::from_row_slice(2, 2, &[1.0, ts, 0.0, 1.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.5 * ts * ts, ts]);
    (a, b)
}

/// Solves the discrete algebraic Riccati equation
/// `P = Q + AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA` by iterating it from `P = Q`
/// to convergence; returns `(P, K)` with `K = (R + BᵀPB)⁻¹ BᵀPA` (u = −Kx).
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut p = q.clone();
    for _ in 0..2_000_000 {
        let s = r + b.transpose() * &p * b;
        let k = s
            .clone()
            .lu()
            .solve(&(b.transpose() * &p * a))
            .expect("R + BᵀPB is invertible");
        let next = q + a.transpose() * &p * a - a.transpose() * &p * b * &k;
        let next = (&next + next.transpose()) * 0.5;
        let diff = (&next - &p).amax();
        p = next;
        if diff <= 1e-15 * p.amax() {
            break;
        }
    }
    let s = r + b.transpose() * &p * b;
    let k = s
        .lu()
        .solve(&(b.transpose() * &p * a))
        .expect("R + BᵀPB is invertible");
    (p, k)
}

/// Eigenvalues (re, im) by nalgebra's Schur decomposition (independent of faer).
pub fn eig(m: &DMatrix<f64>) -> Vec<(f64, f64)> {
    m.complex_eigenvalues()
        .iter()
        .map(|c| (c.re, c.im))
        .collect()
}

/// Spectral radius by nalgebra.
pub fn rho(m: &DMatrix<f64>) -> f64 {
    eig(m)
        .into_iter()
        .map(|(re, im)| re.hypot(im))
        .fold(0.0, f64::max)
}

/// Symmetric eigenvalues by nalgebra, ascending.
pub fn sym_eig(m: &DMatrix<f64>) -> Vec<f64> {
    let s = (m + m.transpose()) * 0.5;
    let mut v: Vec<f64> = s.symmetric_eigenvalues().iter().copied().collect();
    v.sort_by(f64::total_cmp);
    v
}

/// Seeded random number generator.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// Random matrix with entries uniform in [−1, 1].
pub fn rand_mat(rng: &mut ChaCha8Rng, r: usize, c: usize) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |_, _| rng.random_range(-1.0..1.0))
}

/// Random matrix scaled to spectral radius `target`.
pub fn rand_with_radius(rng: &mut ChaCha8Rng, n: usize, target: f64) -> DMatrix<f64> {
    let m = rand_mat(rng, n, n);
    let r = rho(&m);
    m * (target / r)
}

/// Relative Frobenius error ‖a − b‖ / ‖b‖.
pub fn rel_err(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm()
}
