//! `lpv-model`: from robot dynamics to a polytopic discrete-time LPV model,
//! driven by a design file (the paper's Section 2 as a reusable layer).
//!
//! A revolute chain from `robot-urdf` becomes the quasi-LPV model
//! `ẋ = A^c(Φ) x + B^c(Φ) u + g(x)` with state `x = [q̇₁..q̇ₙ, q₁..qₙ]` and
//! input `u = τ` (Eq. 3), whose signs follow from
//! `q̈ = M⁻¹(τ − B[q̇q̇] − C[q̇²] − G)`. Bounded scheduling parameters Φ give a
//! box polytope of `2^nΦ` vertex systems with weights μ(Φ) (Eqs. 6–10), which
//! are discretised by zero-order hold at Ts (Sec. 6.1). The gravity term g(x)
//! is kept out of the polytope (Sec. 2.4) and reported beside it.
//!
//! - [`Design`]: the design TOML (`designs/tiago_head.toml`), every key validated.
//! - [`LpvModel`]: parameters with bounds and where they are attained, vertices,
//!   `ac`, `bc`, `a`, `b` per vertex, `c`, `c_r`, `ts`, and an [`ExactnessReport`].
//! - [`Scheduler`]: `scheduling(q, qd, &mut phi)` without allocation.
//! - [`Polytope`]: vertices in Eq. (10) order, `weights(phi, &mut mu) -> ClampFlags`;
//!   also the shifting box Ψ ∈ [0, 1]^N (Eqs. 28, 30).
//! - [`zoh`]: ZOH by the matrix exponential of `[[A, B], [0, 0]]·Ts`.
//!
//! ## Scheduling modes
//! *User* (`mode = "user"`): parameters are expressions over `q`, `q̇` and the
//! model's entries ([`vars`]), and A^c(Φ), B^c(Φ) are expressions over the
//! parameters and constant model entries. The paper's head embedding (Eq. 4)
//! is `φ₁ = M11`, `φ₂ = C21·q̇₁`, `A12 = 2φ₂/φ₁`, `A21 = −φ₂/M22`,
//! `B^c = diag(1/φ₁, 1/M22)`. Because `2φ₂/φ₁` and `1/φ₁` are not affine in Φ,
//! the polytope (which interpolates the vertex matrices multilinearly) is
//! exact only where φ₁ sits at a bound; the [`ExactnessReport`] quantifies the
//! error elsewhere.
//!
//! *Automatic* (`mode = "auto"`): for any chain, the velocity block of A^c is
//! `−M⁻¹ C(q, q̇)` (Christoffel Coriolis matrix, `C(q,q̇) q̇ = n − G`) and the
//! velocity rows of B^c are `M⁻¹`; each entry that is not constant over the
//! state box becomes a parameter (entries equal or opposite over the box share
//! one; `M⁻¹`'s symmetric pairs share one). A(Φ), B(Φ) are then affine in Φ and
//! the polytopic model reproduces the continuous dynamics to rounding. This is
//! one factorisation among many: `C(q,q̇) q̇` admits other splittings into
//! `A(x) x` (the paper's, through B and C of Eq. 1, needs 2 parameters for the
//! head against 4 here), and the count grows as O(N²), so the report warns when
//! `2^nΦ` exceeds `scheduling.max_vertices`.
//!
//! ## Parameter reduction
//! `[scheduling] reduce = { keep = k, method = "rank" | "pca" }` (auto mode)
//! replaces the automatic parameters by `k` of them (the most influential,
//! the others frozen at mid-range) or by `k` principal components; the
//! reduced A(ρ), B(ρ) stay affine. The error it introduces over the state box
//! is measured against the exact embedding and the forward dynamics, in
//! [`ModelReport::reduction`] ([`ReductionReport`]); see [`reduce`].
//!
//! ## Features
//! `design` (default): the design-file parser ([`Design`], on `toml`), the
//! LPV model built from it ([`LpvModel`]) and parameter reduction. Without
//! it the crate keeps what a run-time controller reads: [`Scheduler`],
//! [`Polytope`], [`expr`], [`vars`], [`units`], [`bounds`], [`zoh`] and the
//! run-time enums of [`schemes`].
//!
//! ## Bounds
//! See [`bounds`]: dense sampling of the state box plus compass-search
//! refinement, with the state where each extreme is attained.

pub mod bounds;
#[cfg(feature = "design")]
pub mod design;
/// Without the `design` feature (no design-file parser, no TOML): only the
/// run-time enums of the design file's sections ([`crate::schemes`]).
#[cfg(not(feature = "design"))]
pub mod design {
    pub use crate::schemes::{DelayCompensation, Feedforward, InputScheme};
}
mod error;
/// The compiled expressions of design files and the controller file: the
/// [`lpv_expr`] crate, in its arithmetic dialect ([`expr::Expr::compile`]).
pub use lpv_expr as expr;
#[cfg(feature = "design")]
mod model;
pub mod polytope;
#[cfg(feature = "design")]
pub mod reduce;
pub mod scheduling;
pub mod schemes;
pub mod units;
pub mod vars;
mod zoh;

#[cfg(feature = "design")]
pub use design::Design;
pub use error::{Error, Result};
#[cfg(feature = "design")]
pub use model::{EmbeddingKind, ExactnessReport, LpvModel, ModelReport, SchedulingParam};
/// nalgebra's dynamic matrix, the type of the vertex matrices (re-exported for users).
pub use nalgebra::DMatrix;
pub use polytope::{ClampFlags, Polytope};
#[cfg(feature = "design")]
pub use reduce::{ParamScore, ReductionReport};
pub use scheduling::Scheduler;
pub use zoh::zoh;
