//! `lpv-linalg`: the small dense numerics shared by robot-urdf, lpv-model,
//! the controller crates and the CLI, written once (nalgebra for small dense
//! work; faer stays where a decomposition is large, in the synthesis).
//!
//! Conventions: a shape mismatch is a programming error and panics with
//! both shapes (`#[track_caller]`, so the message names the caller's line);
//! a numerical failure (a matrix that is not positive definite, an
//! iteration that does not converge) is a value the caller handles: a
//! `Result`, or NaN where a check built on the value must then fail.

pub mod cholesky;
pub mod eig;
pub mod ode;
pub mod riccati;
