//! End-to-end: Clarabel (features `sdp`, `blas-src`, `lapack-src`, no
//! provider) solves small SDPs with the BLAS/LAPACK symbols of this crate —
//! no system BLAS is linked. With n ≥ 4 Clarabel's PSD cone goes through
//! `dsyevr_`, `dpotrf_`, `dgemm_`, `dsyrk_`, `dsyr2k_` and `dgesdd_` (n ≤ 3
//! has its own closed forms), which the call counters confirm.

mod common;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use common::{random_sym, rng};
use nalgebra::DMatrix;

/// Index of entry (i, j), i ≤ j, in Clarabel's PSD-triangle vectorisation
/// (upper triangle stacked by columns).
fn tri_index(i: usize, j: usize) -> usize {
    j * (j + 1) / 2 + i
}

/// svec of a symmetric matrix: upper triangle by columns, off-diagonal
/// entries scaled by √2 (so that ⟨svec A, svec B⟩ = trace(A·B)).
fn svec(a: &DMatrix<f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut v = vec![0.0; n * (n + 1) / 2];
    for j in 0..n {
        for i in 0..=j {
            v[tri_index(i, j)] = if i == j {
                a[(i, j)]
            } else {
                a[(i, j)] * 2f64.sqrt()
            };
        }
    }
    v
}

fn smat(v: &[f64], n: usize) -> DMatrix<f64> {
    DMatrix::from_fn(n, n, |i, j| {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        let x = v[tri_index(i, j)];
        if i == j {
            x
        } else {
            x / 2f64.sqrt()
        }
    })
}

fn lambda_min(c: &DMatrix<f64>) -> f64 {
    c.clone().symmetric_eigen().eigenvalues.min()
}

fn settings() -> clarabel::solver::DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .unwrap()
}

/// Primal form: minimise trace(C·X) s.t. trace(X) = 1, X ⪰ 0.
/// Optimum: λ_min(C), attained at X = v·vᵀ.
fn solve_primal(c: &DMatrix<f64>) -> (SolverStatus, f64, DMatrix<f64>) {
    let n = c.nrows();
    let nv = n * (n + 1) / 2;
    let q = svec(c);
    let p = CscMatrix::<f64>::zeros((nv, nv));
    // rows 0..nv: s = x ∈ PSD (A = -I, b = 0); row nv: trace(X) = 1
    let mut dense = vec![vec![0.0; nv]; nv + 1];
    for (k, row) in dense.iter_mut().take(nv).enumerate() {
        row[k] = -1.0;
    }
    for i in 0..n {
        dense[nv][tri_index(i, i)] = 1.0;
    }
    let a = CscMatrix::from(&dense);
    let mut b = vec![0.0; nv];
    b.push(1.0);
    let cones = [
        SupportedConeT::PSDTriangleConeT(n),
        SupportedConeT::ZeroConeT(1),
    ];
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings()).unwrap();
    solver.solve();
    let x = smat(&solver.solution.x, n);
    (solver.solution.status, solver.solution.obj_val, x)
}

/// Dual form: maximise y s.t. C − y·I ⪰ 0 (Clarabel minimises −y).
/// With a banded C the PSD constraint has a chordal sparsity pattern, so
/// Clarabel's chordal decomposition splits it into overlapping cliques.
fn solve_dual(c: &DMatrix<f64>) -> (SolverStatus, f64) {
    let n = c.nrows();
    let p = CscMatrix::<f64>::zeros((1, 1));
    let q = [-1.0];
    // s = svec(C) − svec(I)·y
    let eye = svec(&DMatrix::identity(n, n));
    let dense: Vec<Vec<f64>> = eye.iter().map(|&e| vec![e]).collect();
    let a = CscMatrix::from(&dense);
    let b = svec(c);
    let cones = [SupportedConeT::PSDTriangleConeT(n)];
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings()).unwrap();
    solver.solve();
    (solver.solution.status, -solver.solution.obj_val)
}

#[test]
fn primal_sdp_optimum_is_smallest_eigenvalue() {
    let mut r = rng(21);
    for &n in &[4, 6, 10] {
        let c = random_sym(n, &mut r);
        let (status, obj, x) = solve_primal(&c);
        assert_eq!(status, SolverStatus::Solved, "n={n}");
        let lmin = lambda_min(&c);
        assert!(
            (obj - lmin).abs() < 1e-7,
            "n={n}: obj {obj} vs λ_min {lmin}"
        );
        // the solution is feasible: trace 1, PSD, and attains the objective
        assert!((x.trace() - 1.0).abs() < 1e-7);
        assert!(lambda_min(&x) > -1e-7);
        assert!(((&c * &x).trace() - lmin).abs() < 1e-7);
    }
}

#[test]
fn chordal_dual_sdp_optimum_is_smallest_eigenvalue() {
    let mut r = rng(22);
    let n = 14;
    let full = random_sym(n, &mut r);
    // bandwidth 3: chordal pattern with cliques of size 4
    let c = DMatrix::from_fn(n, n, |i, j| {
        if i.abs_diff(j) <= 3 {
            full[(i, j)]
        } else {
            0.0
        }
    });
    let (status, y) = solve_dual(&c);
    assert_eq!(status, SolverStatus::Solved);
    let lmin = lambda_min(&c);
    assert!((y - lmin).abs() < 1e-7, "y {y} vs λ_min {lmin}");
    // dense dual form of a random matrix, too
    let c = random_sym(8, &mut r);
    let (status, y) = solve_dual(&c);
    assert_eq!(status, SolverStatus::Solved);
    assert!((y - lambda_min(&c)).abs() < 1e-7);
}

/// The solves above went through this crate's symbols (not some other
/// BLAS): the counters of the routines Clarabel's PSD cone uses moved.
#[cfg(all(feature = "faer-provider", not(feature = "system-openblas")))]
#[test]
fn clarabel_calls_the_faer_symbols() {
    let mut r = rng(23);
    let c = random_sym(6, &mut r);
    let before: Vec<u64> = blas_faer::EXPORTED_SYMBOLS
        .iter()
        .map(|s| blas_faer::call_count(s).unwrap())
        .collect();
    let (status, _, _) = solve_primal(&c);
    assert_eq!(status, SolverStatus::Solved);
    for (k, s) in blas_faer::EXPORTED_SYMBOLS.iter().enumerate() {
        let d = blas_faer::call_count(s).unwrap() - before[k];
        if [
            "dgemm_", "dsyrk_", "dsyr2k_", "dpotrf_", "dsyevr_", "dgesdd_",
        ]
        .contains(s)
        {
            assert!(d > 0, "{s} was not called");
        }
    }
}
