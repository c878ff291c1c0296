//! Eigenvalues of small dense real matrices, with a bounded iteration:
//! the one routine behind every spectral radius of this crate (the
//! synthesis checks, the delay sweep, the PD baseline's sampled loop, the
//! reference gains).

use nalgebra::{Complex, DMatrix};

/// Eigenvalues of a square real matrix (complex, unordered), by nalgebra's
/// real Schur decomposition.
///
/// nalgebra's unbounded QR iteration (`complex_eigenvalues`) can cycle
/// forever on structured matrices (measured: the RUIO's `N` of the
/// inertia-normalised model, N decoupled double-integrator blocks, never
/// returned). So the iteration is bounded; if it does not converge, it is
/// retried on an orthogonally similar matrix `QᵀMQ` (same eigenvalues,
/// `Q` a fixed dense Householder reflection that breaks the structure), and
/// if that fails too every eigenvalue is NaN, so that a check built on it
/// fails rather than passes.
pub fn eigenvalues(m: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let n = m.nrows();
    let iters = 200 * n.max(1);
    if let Some(s) = m.clone().try_schur(f64::EPSILON, iters) {
        return s.complex_eigenvalues().iter().copied().collect();
    }
    // A clustered spectrum (the decoupled observer's N: 2N eigenvalues in
    // a small disc) may never meet the machine-epsilon deflation test.
    if let Some(s) = m.clone().try_schur(1e-13, iters) {
        return s.complex_eigenvalues().iter().copied().collect();
    }
    let v = nalgebra::DVector::from_fn(n, |i, _| 1.0 + (i as f64 * 0.7548776662).fract());
    let q = DMatrix::identity(n, n) - &v * v.transpose() * (2.0 / v.norm_squared());
    let mq = q.transpose() * m * &q;
    if let Some(s) = mq.try_schur(1e-13, iters) {
        return s.complex_eigenvalues().iter().copied().collect();
    }
    vec![Complex::new(f64::NAN, f64::NAN); n]
}

/// `max(a, b)` that propagates NaN (`f64::max` drops it), for folds over
/// check values that must fail when a value could not be computed.
pub fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// Spectral radius `max |λ|` (NaN if the eigenvalues could not be computed).
pub fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    eigenvalues(m).iter().map(|z| z.norm()).fold(0.0, |a, b| {
        if a.is_nan() || b.is_nan() {
            f64::NAN
        } else {
            a.max(b)
        }
    })
}
