//! The decoupling condition (19b), `(I + E_n C) R_n = 0`, and its exact
//! elimination.

use crate::common::PlantData;
use crate::linalg;
use lmi_core::Expr;
use nalgebra::DMatrix;

/// How the decoupling condition (19b) enters the problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decoupling {
    /// As printed: variables `S_n` and the equality constraints (19b).
    Equality,
    /// Eliminated exactly: every solution of (19b) is `S_n = X_n E₀,n + Z_n N_nᵀ`
    /// with `E₀,n = −B_n (C B_n)⁺` and `N_n` a basis of the left null space
    /// of `C B_n`, so `X_n + S_n C = X_n P₀,n + Z_n N_nᵀ C` with the constant
    /// projection `P₀,n = I + E₀,n C`. The feasible set in `(X, E, W)` is the
    /// same, there are no equality constraints, and the large terms of `X A`
    /// and `S C A` that cancel in `(X + S C) A` cancel in the data instead of
    /// inside the solver (for the TIAGo head this is what makes the SDP
    /// solvable to certification).
    Eliminated,
}

/// `(E₀, N)`: the minimum-norm solution `E₀ = −R (C R)⁺` of `E C R = −R`,
/// and a basis `N` (n_y × q) of the left null space of `C R`; `None` if
/// `rank(C R) < rank(R)` (no E exists).
pub fn decoupling_basis(
    r: &DMatrix<f64>,
    c: &DMatrix<f64>,
) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    if r.ncols() == 0 {
        // Nothing to decouple: E₀ = 0 and every E is free.
        return Some((
            DMatrix::zeros(r.nrows(), c.nrows()),
            DMatrix::identity(c.nrows(), c.nrows()),
        ));
    }
    let cr = c * r;
    let rank_cr = linalg::rank(&cr, 1e-9);
    if rank_cr < linalg::rank(r, 1e-9) {
        return None;
    }
    let pinv = cr.clone().pseudo_inverse(1e-12 * linalg::norm2(&cr)).ok()?;
    let e0 = -(r * pinv);
    let ny = c.nrows();
    // Left null space of C R: the columns of U (in C R = U Σ Vᵀ, with C R
    // padded to ny columns) beyond the rank, by decreasing singular value.
    let mut full = DMatrix::zeros(ny, cr.ncols().max(ny));
    full.view_mut((0, 0), (ny, cr.ncols())).copy_from(&cr);
    let svd = full.svd(true, false);
    let u = svd.u?;
    let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
    order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let cols: Vec<usize> = order.into_iter().skip(rank_cr).take(ny - rank_cr).collect();
    let mut null = DMatrix::zeros(ny, cols.len());
    for (j, &k) in cols.iter().enumerate() {
        null.set_column(j, &u.column(k));
    }
    Some((e0, null))
}

/// The columns `cols` of `b` (the unknown-input matrix `R_n` of Eq. 15).
pub fn unknown_input_matrix(b: &DMatrix<f64>, cols: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(b.nrows(), cols.len(), |i, j| b[(i, cols[j])])
}

/// One group of the eliminated decoupling (`S_n = X_n E₀ + Z Nᵀ` for every
/// vertex `n` of the group).
pub(super) struct EliminatedGroup {
    pub(super) vertices: Vec<usize>,
    pub(super) z: Option<Expr>,
    pub(super) e0: DMatrix<f64>,
    pub(super) null: DMatrix<f64>,
}

/// Ranks of the single-E existence condition: `(rank(C R), rank(R))` with
/// `R = [R₁ … R_h]`, `R_n` the columns `cols` of `B_n`. A single E with
/// `(I + E C) R_n = 0` for all n exists iff they are equal.
pub fn single_e_ranks(plant: &PlantData, cols: &[usize]) -> (usize, usize) {
    let nu = cols.len();
    let h = plant.b.len();
    let mut r = DMatrix::zeros(plant.nx(), nu * h);
    for (n, b) in plant.b.iter().enumerate() {
        r.view_mut((0, n * nu), (plant.nx(), nu))
            .copy_from(&unknown_input_matrix(b, cols));
    }
    (linalg::rank(&(&plant.c * &r), 1e-9), linalg::rank(&r, 1e-9))
}
