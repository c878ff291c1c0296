//! `lmi-core`: an LMI modelling layer on Clarabel, reusable for any LPV
//! problem.
//!
//! The layers, each a module with a narrow interface:
//!
//! | module | concept |
//! | --- | --- |
//! | [`expr`] | affine matrix expressions [`Expr`] over decision variables (sum, difference, negation, scalar and constant left/right products, transpose, Kronecker products with constants), shapes checked |
//! | [`block`] | symmetric block matrices given by their upper blocks with `(*)` completion (the Schur-complement LMIs of Eqs. (19a), (32a)), constant blocks (`0`, `±I`, `−R⁻¹`) |
//! | [`region`] | LMI regions of the complex plane (Chilali et al. 1999): `L ⊗ Y + M ⊗ Z + Mᵀ ⊗ Zᵀ ≺ 0` (Eqs. (33), (35)) |
//! | [`polya`] | Polya's relaxation (Appendix C, Sala and Ariño 2007): multi-indices `I⁺(r,h)`, distinct permutations, permutation sums |
//! | [`problem`] | the [`Problem`]: variables, labelled constraints with categories, objective, [`Problem::inspect`] |
//! | `conic` (private) | lowering to the conic standard form: svec of the PSD cones, zero cones, sparse assembly |
//! | [`solve`] | the backends and their dispatch ([`Backend`]): [`SolverSettings`], typed [`SolveResult`], [`Solution`], [`SolveStats`] |
//! | `schur` (private) | the Schur-complement interior-point method (HKM, Mehrotra predictor–corrector) for LMI-only problems |
//! | [`verify`] | a-posteriori verification with own (faer) eigen-decompositions: [`VerifyReport`] |
//! | [`sdpa`] | SDPA sparse export (`.dat-s`) to replay a problem in MOSEK, SDPA or CSDP |
//! | [`linalg`] | dense helpers on faer (eigenvalues) |
//!
//! Conventions. A symmetric n×n variable has n(n+1)/2 scalar unknowns, its
//! upper triangle in column-major order (entry values, no scaling); a full
//! m×n variable has m·n unknowns in column-major order. Strict inequalities
//! `F ≺ 0` and `F ≻ 0` are imposed as `F ≼ −εI` and `F ≽ εI` with a margin
//! ε ([`Problem::set_margin`], per constraint [`Constraint::with_margin`]).
//! Multi-indices are 0-based (the paper's are 1-based).
//!
//! ```
//! use lmi_core::{Category, Problem, SolveResult, SolverSettings, VerifyTolerances, sym_block, STAR};
//! use nalgebra::dmatrix;
//! # fn main() -> Result<(), lmi_core::Error> {
//! // Discrete Lyapunov LMI: AᵀPA − P ≺ 0, P ≻ 0.
//! let a = dmatrix![0.5, 0.2; -0.1, 0.7];
//! let mut p = Problem::new();
//! let pv = p.sym("P", 2);
//! p.add((a.transpose() * &pv * &a - &pv).negdef(), "Lyapunov decrease", Category::MainLmi)?;
//! p.add(pv.clone().posdef(), "P > 0", Category::Definition)?;
//! p.minimize(&pv.trace())?;  // any bounded objective; here the smallest certificate
//! let SolveResult::Solved(sol) = p.solve(&SolverSettings::default())? else { panic!() };
//! assert!(p.verify(&sol, &VerifyTolerances::default())?.passed());
//! let _pval = sol.value(&pv)?;
//! // A Schur-complement block, (*) completed:
//! let m = sym_block![[-&pv, &pv * &a], [STAR, -&pv]]?;
//! assert_eq!(m.shape()?, (4, 4));
//! # Ok(()) }
//! ```

// Link the BLAS/LAPACK provider (faer-based symbols, or the system OpenBLAS
// with the `system-openblas` feature) that Clarabel's SDP path calls.
use blas_faer as _;

pub mod block;
mod conic;
pub mod error;
pub mod expr;
pub mod linalg;
pub mod polya;
pub mod problem;
pub mod region;
mod schur;
pub mod sdpa;
pub mod solve;
pub mod verify;

pub use block::{eye, Block, Entry, IntoEntry, STAR};
pub use error::{Error, Result};
pub use expr::Expr;
pub use nalgebra::DMatrix;
pub use polya::{
    distinct_permutations, multinomial, pair_multiplicities, polya_multi_indices, polya_pair_sums,
    polya_sums, PolyaSum,
};
pub use problem::{
    Category, CategoryCounts, ConeKind, ConeSummary, Constraint, ConstraintId, ConstraintInfo,
    Inspection, Problem, Sense, VarInfo, VarKind,
};
pub use region::Region;
pub use solve::{
    Backend, DirectSolveMethod, Iteration, Observer, Solution, SolveObserver, SolveResult,
    SolveStats, SolverSettings,
};
pub use verify::{ConstraintCheck, VerifyReport, VerifyTolerances};
