//! `robot-urdf`: a revolute chain from a URDF and its Newton–Euler dynamics.
//!
//! The paper's Eq. (1),
//!
//! ```text
//! τ = M(q) q̈ + B(q)[q̇q̇] + C(q)[q̇²] + G(q)
//! ```
//!
//! with `M` the mass matrix, `B ∈ R^{N×N(N−1)/2}` the Coriolis terms (pairs
//! `j < k` in lexicographic order), `C ∈ R^{N×N}` the centrifugal terms and `G`
//! the gravity torques, is computed for any serial chain of revolute joints.
//!
//! The split follows Pinocchio: a [`Model`] holds the constant data read from the
//! URDF, a [`Data`] holds preallocated outputs and scratch, and free functions
//! ([`rnea`], [`crba`], [`gravity`], [`nonlinear_effects`], [`coriolis_matrix`],
//! [`coriolis_centrifugal`] (and [`coriolis_centrifugal_columns`],
//! [`crba_coriolis_centrifugal`] for a few of its entries),
//! [`forward_dynamics`], [`external_force_torques`], [`forward_kinematics`],
//! [`point_jacobian`]) compute into the `Data` without
//! allocating and return a reference to the result. Inputs are slices, checked
//! for length (an [`Error::Dimension`], never a panic).
//!
//! ```
//! use robot_urdf::{Data, Model};
//! let xml = std::fs::read_to_string(
//!     concat!(env!("CARGO_MANIFEST_DIR"), "/../models/tiago_head.urdf")).unwrap();
//! let model = Model::from_urdf_str(&xml, None, None).unwrap();
//! let mut data = Data::new(&model);
//! let tau = robot_urdf::rnea(&model, &mut data, &[0.1, -0.2], &[0.5, 0.3], &[1.0, 2.0]).unwrap();
//! assert_eq!(tau.len(), 2);
//! ```
//!
//! ## Parsing
//! [`Model::from_urdf_file`] parses with urdf-rs, selects the chain from a base
//! link to a tip link, merges links attached by fixed joints into their parent
//! body, and treats revolute and continuous joints as the degrees of freedom.
//! Links hanging off the chain through non-fixed joints (other branches) are not
//! part of the model. Bad input gets a [`ParseErrorKind`] that names the element.
//!
//! ## The TIAGo head and the paper's Eq. (2)
//! On `models/tiago_head.urdf` (Table 1, Appendix A) the crate gives Eq. (2a)
//! `M`, (2b) `B` and (2d) `G` exactly as printed. For (2c) it gives the
//! consistent centrifugal coefficient `C₂₁ = Γ₂₁₁ = −½ ∂M₁₁/∂q₂ = −½ B₁₁`, which
//! differs from the printed `m₂(c₂D₂ₓ − s₂D₂ᵧ)(s₂D₂ₓ + c₂D₂ᵧ)` by the inertia term
//! `−(I_xx₂ − I_yy₂) s₂c₂` missing from the print (see docs/paper-readings.md,
//! "robot-urdf: the TIAGo head model vs Eq. (2)"); with it the paper's `B₁₁ = −2 C₂₁` holds exactly.
//!
//! ## Conventions
//! SI units; joint angles in rad. Gravity is a model parameter in the base frame
//! (default `(0, 0, −9.81)` m/s²). Spatial vectors are (angular, linear).

mod algorithms;
mod data;
mod error;
mod model;
mod parse;

pub use algorithms::{
    coriolis_centrifugal, coriolis_centrifugal_columns, coriolis_matrix, crba,
    crba_coriolis_centrifugal, external_force_torques, forward_dynamics, forward_kinematics,
    gravity, nonlinear_effects, pair_index, point_jacobian, rnea, InnerLoopDynamics,
    TwoJointDynamics,
};
pub use data::Data;
pub use error::{Error, ParseErrorKind, Result};
pub use model::{JointDynamics, JointLimits, Model, STANDARD_GRAVITY};
/// The linear-algebra crate of the API types (`DVector`, `DMatrix`, `Vector3`, …).
pub use nalgebra;
