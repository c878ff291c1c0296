//! Small dense helpers on nalgebra used by the synthesis checks (independent
//! of the solver and of `lmi-core`'s own eigen-decompositions).

use nalgebra::{Complex, DMatrix};

pub use lpv_runtime::eig::{eigenvalues, nan_max, spectral_radius};

/// The eigenvalues of the symmetric part `(M + Mᵀ)/2` of `m`.
fn sym_eigenvalues(m: &DMatrix<f64>) -> nalgebra::DVector<f64> {
    ((m + m.transpose()) * 0.5).symmetric_eigenvalues()
}

/// Largest eigenvalue of a symmetric matrix (symmetrised first).
pub fn sym_max_eig(m: &DMatrix<f64>) -> f64 {
    sym_eigenvalues(m).fold(f64::NEG_INFINITY, f64::max)
}

/// Smallest eigenvalue of a symmetric matrix (symmetrised first).
pub fn sym_min_eig(m: &DMatrix<f64>) -> f64 {
    sym_eigenvalues(m).fold(f64::INFINITY, f64::min)
}

/// Numerical rank: singular values above `rel_tol · σ_max`.
pub fn rank(m: &DMatrix<f64>, rel_tol: f64) -> usize {
    if m.is_empty() {
        return 0;
    }
    let sv = m.clone().svd(false, false).singular_values;
    let smax = sv.iter().copied().fold(0.0, f64::max);
    if smax == 0.0 {
        return 0;
    }
    sv.iter().filter(|&&s| s > rel_tol * smax).count()
}

/// Largest singular value (the spectral norm).
pub fn norm2(m: &DMatrix<f64>) -> f64 {
    if m.is_empty() {
        return 0.0;
    }
    m.clone()
        .svd(false, false)
        .singular_values
        .iter()
        .copied()
        .fold(0.0, f64::max)
}

/// Inverse of a square matrix by LU; `None` if singular.
pub fn inverse(m: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    m.clone().try_inverse()
}

/// Solve `m · x = rhs` by LU; `None` if singular.
pub fn solve(m: &DMatrix<f64>, rhs: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    m.clone().lu().solve(rhs)
}

/// Diagonal matrix from a slice.
pub fn diag(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(v))
}

/// Distance of a point from a disc, positive outside: `|z − σ| − ρ`.
pub fn disc_excess(z: Complex<f64>, sigma: f64, rho: f64) -> f64 {
    (z - Complex::new(sigma, 0.0)).norm() - rho
}

/// Max-abs entry.
pub fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0, |a, &x| a.max(x.abs()))
}

/// Convex combination `Σ w_n M_n`.
pub fn combine(ws: &[f64], ms: &[DMatrix<f64>]) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(ms[0].nrows(), ms[0].ncols());
    for (w, m) in ws.iter().zip(ms) {
        out += m * *w;
    }
    out
}

/// Polytopic weights of a box of `n` parameters at normalised coordinates
/// `t ∈ [0, 1]^n` (0 = lower bound), in Eq. (10) order: vertex `j` takes the
/// upper bound of parameter `m` when bit `m` of `j` is set.
pub fn box_weights(t: &[f64]) -> Vec<f64> {
    let mut mu = vec![0.0; 1usize << t.len()];
    lpv_model::polytope::box_weights_into(t, &mut mu);
    mu
}

pub use lpv_linalg::riccati::dare;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_weights_sum_to_one_and_hit_vertices() {
        let w = box_weights(&[0.3, 0.8]);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert_eq!(box_weights(&[1.0, 0.0]), vec![0.0, 1.0, 0.0, 0.0]);
    }

    #[test]
    fn rank_of_a_rank_one_matrix() {
        let m = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        assert_eq!(rank(&m, 1e-10), 1);
    }
}
