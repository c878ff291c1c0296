//! Eigenvalues of small dense real matrices, with a bounded iteration:
//! the one routine behind every spectral radius of the workspace (the
//! synthesis checks, the delay sweep, the PD baseline's sampled loop, the
//! reference gains, the parameter reduction's conditioning, the report's
//! pole maps).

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
/// fails rather than passes. A reducible matrix (exact zeros decoupling
/// groups of indices, as in the per-joint loops) is first split into the
/// diagonal blocks of its block-triangular form, each solved on its own:
/// those are where the iteration cycled, and the split is exact.
pub fn eigenvalues(m: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let n = m.nrows();
    let iters = 200 * n.max(1);
    // A reducible matrix (the decoupled per-joint loops, and the delay
    // sweep's closed loops built from them, have exact zeros between the
    // joints): its eigenvalues are those of the diagonal blocks of its
    // block-triangular form, one per strongly connected component of its
    // sparsity graph, each small and unstructured.
    let comps = components(m);
    if comps.len() > 1 {
        let mut out = Vec::with_capacity(n);
        for c in &comps {
            let sub = DMatrix::from_fn(c.len(), c.len(), |i, j| m[(c[i], c[j])]);
            out.extend(eigenvalues(&sub));
        }
        return out;
    }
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

/// The strongly connected components of the graph with an edge `i → j`
/// where `m_ij ≠ 0` (Tarjan, iterative), each a sorted index list. Ordered
/// topologically they put `m` in block-triangular form.
fn components(m: &DMatrix<f64>) -> Vec<Vec<usize>> {
    let n = m.nrows();
    let mut index = vec![usize::MAX; n];
    let mut low = vec![0usize; n];
    let mut on_stack = vec![false; n];
    let mut stack = vec![];
    let mut comps = vec![];
    let mut next = 0;
    for root in 0..n {
        if index[root] != usize::MAX {
            continue;
        }
        // (node, next neighbour to visit)
        let mut work = vec![(root, 0usize)];
        index[root] = next;
        low[root] = next;
        next += 1;
        stack.push(root);
        on_stack[root] = true;
        while let Some(top) = work.len().checked_sub(1) {
            let (v, w) = work[top];
            if w < n {
                work[top].1 += 1;
                if w == v || m[(v, w)] == 0.0 {
                    continue;
                }
                if index[w] == usize::MAX {
                    index[w] = next;
                    low[w] = next;
                    next += 1;
                    stack.push(w);
                    on_stack[w] = true;
                    work.push((w, 0));
                } else if on_stack[w] {
                    low[v] = low[v].min(index[w]);
                }
            } else {
                work.pop();
                if let Some(&(u, _)) = work.last() {
                    low[u] = low[u].min(low[v]);
                }
                if low[v] == index[v] {
                    let mut c = vec![];
                    while let Some(w) = stack.pop() {
                        on_stack[w] = false;
                        c.push(w);
                        if w == v {
                            break;
                        }
                    }
                    c.sort_unstable();
                    comps.push(c);
                }
            }
        }
    }
    comps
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
    eigenvalues(m).iter().map(|z| z.norm()).fold(0.0, nan_max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigenvalues_of_a_rotation_and_a_jordan_block() {
        let (c, s) = (0.6f64, 0.8f64);
        let r = DMatrix::from_row_slice(2, 2, &[0.5 * c, -0.5 * s, 0.5 * s, 0.5 * c]);
        let ev = eigenvalues(&r);
        assert_eq!(ev.len(), 2);
        for z in &ev {
            assert!((z.norm() - 0.5).abs() < 1e-14, "{z}");
            assert!(
                (z.re - 0.3).abs() < 1e-14 && (z.im.abs() - 0.4).abs() < 1e-14,
                "{z}"
            );
        }
        let j = DMatrix::from_row_slice(2, 2, &[0.9, 1.0, 0.0, 0.9]);
        assert!((spectral_radius(&j) - 0.9).abs() < 1e-12);
    }

    #[test]
    fn decoupled_double_integrators_return() {
        // N decoupled discrete double integrators with a small feedback: the
        // structure on which nalgebra's unbounded iteration cycled.
        let n = 4;
        let mut m = DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            m[(i, i)] = 0.5;
            m[(n + i, i)] = 0.01;
            m[(n + i, n + i)] = 1.0 - 1e-3 * (i + 1) as f64;
        }
        let rho = spectral_radius(&m);
        assert!((rho - (1.0 - 1e-3)).abs() < 1e-12, "{rho}");
    }

    #[test]
    fn nan_propagates() {
        assert!(nan_max(1.0, f64::NAN).is_nan());
        assert!(nan_max(f64::NAN, 1.0).is_nan());
        assert_eq!(nan_max(1.0, 2.0), 2.0);
        let m = DMatrix::from_row_slice(1, 1, &[f64::NAN]);
        assert!(spectral_radius(&m).is_nan());
    }

    /// A permuted block-triangular matrix splits into its components, and
    /// their eigenvalues are the matrix's.
    #[test]
    fn components_of_a_reducible_matrix() {
        // Blocks {0, 2} (eigenvalues 0.5 ± 0.2i) and {1} (0.9), coupled one way.
        let m = DMatrix::from_row_slice(3, 3, &[0.5, 0.0, 0.2, 0.3, 0.9, 0.0, -0.2, 0.0, 0.5]);
        let mut c = components(&m);
        c.sort();
        assert_eq!(c, vec![vec![0, 2], vec![1]]);
        let mut ev: Vec<f64> = eigenvalues(&m).iter().map(|z| z.norm()).collect();
        ev.sort_by(f64::total_cmp);
        let r = (0.25f64 + 0.04).sqrt();
        assert!((ev[0] - r).abs() < 1e-12 && (ev[1] - r).abs() < 1e-12);
        assert!((ev[2] - 0.9).abs() < 1e-12);
        assert_eq!(components(&DMatrix::from_element(2, 2, 1.0)).len(), 1);
    }
}
