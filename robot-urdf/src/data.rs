//! [`Data`]: the preallocated workspace of the algorithms.

use crate::model::Model;
use nalgebra::{DMatrix, DVector, IsometryMatrix3, Matrix3, Vector3};

/// Per-joint scratch of the body-frame (local) recursions (RNEA).
#[derive(Debug, Clone, Default)]
pub(crate) struct LocalScratch {
    /// Rotation parent ← body at the current `q` (the RNEA fills it only for
    /// a joint whose fixed rotation is not a signed permutation).
    pub rot: Matrix3<f64>,
    /// `sin q`, `cos q` of the joint at the current `q`.
    pub s: f64,
    pub c: f64,
    /// Spatial force transmitted by the joint (angular / linear), body frame.
    pub fa: Vector3<f64>,
    pub fl: Vector3<f64>,
}

/// `sin q_i`, `cos q_i` of the last joint angle `q_i` an algorithm saw, reused
/// while the next `q_i` is the same number (bit for bit), so the results are
/// those of a fresh `sin_cos` (one forward-dynamics call evaluates its
/// kinematics twice, in the CRBA and the RNEA, at the same `q`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct SinCos {
    pub q: f64,
    pub s: f64,
    pub c: f64,
}

impl Default for SinCos {
    fn default() -> Self {
        let (s, c) = 0.0f64.sin_cos();
        Self { q: 0.0, s, c }
    }
}

/// Per-joint scratch of the base-frame (world) recursions (CRBA, gravity,
/// Coriolis matrix, Jacobians). Spatial quantities are in base coordinates at
/// the base origin.
#[derive(Debug, Clone, Default)]
pub(crate) struct WorldScratch {
    /// Rotation base ← internal body frame.
    pub rot: Matrix3<f64>,
    /// Body (joint) origin in the base frame.
    pub pos: Vector3<f64>,
    /// Joint axis `z` and moment `l = pos × z`: the motion subspace `S = (z, l)`.
    pub z: Vector3<f64>,
    pub l: Vector3<f64>,
    /// Body inertia about the base origin: mass, first moment `h = m c`, rotational inertia.
    pub m: f64,
    pub h: Vector3<f64>,
    pub io: Matrix3<f64>,
    /// Composite (this body and all after it) of the same.
    pub cm: f64,
    pub ch: Vector3<f64>,
    pub cio: Matrix3<f64>,
    /// Spatial velocity (angular, linear at base origin) and `Ṡ = v × S`.
    pub wa: Vector3<f64>,
    pub wl: Vector3<f64>,
    pub sda: Vector3<f64>,
    pub sdl: Vector3<f64>,
    /// Coriolis "B" blocks (top-left 3×3 and the linear momentum giving the
    /// bottom-left `−[f]×`), per body then composite.
    pub tl: Matrix3<f64>,
    pub fm: Vector3<f64>,
    /// Per-joint vectors of the Coriolis assembly.
    pub pa: Vector3<f64>,
    pub pl: Vector3<f64>,
    pub u: Vector3<f64>,
    pub wwa: Vector3<f64>,
    pub wwl: Vector3<f64>,
}

/// The workspace of the algorithms: preallocated outputs and scratch.
///
/// Build one per model with [`Data::new`]; every algorithm writes its result
/// here and returns a reference to it. After construction no algorithm
/// allocates.
#[derive(Debug, Clone)]
pub struct Data {
    pub(crate) nv: usize,
    pub(crate) tau: DVector<f64>,
    pub(crate) mass_matrix: DMatrix<f64>,
    pub(crate) gravity_torque: DVector<f64>,
    pub(crate) nle: DVector<f64>,
    pub(crate) coriolis_matrix: DMatrix<f64>,
    pub(crate) coriolis_b: DMatrix<f64>,
    pub(crate) centrifugal_c: DMatrix<f64>,
    pub(crate) qdd: DVector<f64>,
    pub(crate) tau_ext: DVector<f64>,
    pub(crate) point_jacobian: DMatrix<f64>,
    pub(crate) body_poses: Vec<IsometryMatrix3<f64>>,
    pub(crate) local: Vec<LocalScratch>,
    pub(crate) world: Vec<WorldScratch>,
    pub(crate) sincos: Vec<SinCos>,
    pub(crate) chol: DMatrix<f64>,
    pub(crate) tmp_n: DVector<f64>,
}

impl Data {
    /// A workspace sized for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.nv();
        let npairs = n * n.saturating_sub(1) / 2;
        Self {
            nv: n,
            tau: DVector::zeros(n),
            mass_matrix: DMatrix::zeros(n, n),
            gravity_torque: DVector::zeros(n),
            nle: DVector::zeros(n),
            coriolis_matrix: DMatrix::zeros(n, n),
            coriolis_b: DMatrix::zeros(n, npairs),
            centrifugal_c: DMatrix::zeros(n, n),
            qdd: DVector::zeros(n),
            tau_ext: DVector::zeros(n),
            point_jacobian: DMatrix::zeros(3, n),
            body_poses: vec![IsometryMatrix3::identity(); n + 1],
            local: vec![LocalScratch::default(); n],
            world: vec![WorldScratch::default(); n],
            sincos: vec![SinCos::default(); n],
            chol: DMatrix::zeros(n, n),
            tmp_n: DVector::zeros(n),
        }
    }

    /// Number of degrees of freedom this workspace was built for.
    pub fn nv(&self) -> usize {
        self.nv
    }

    /// Joint torques of the last [`rnea`](crate::rnea), N·m.
    pub fn tau(&self) -> &DVector<f64> {
        &self.tau
    }

    /// Mass matrix `M(q)` of the last [`crba`](crate::crba) (symmetric, full), kg·m².
    pub fn mass_matrix(&self) -> &DMatrix<f64> {
        &self.mass_matrix
    }

    /// Gravity torques `G(q)` of the last [`gravity`](crate::gravity), N·m.
    pub fn gravity_torque(&self) -> &DVector<f64> {
        &self.gravity_torque
    }

    /// Nonlinear effects `n(q, q̇) = C(q, q̇) q̇ + G(q)` of the last
    /// [`nonlinear_effects`](crate::nonlinear_effects) or
    /// [`forward_dynamics`](crate::forward_dynamics), N·m.
    pub fn nle(&self) -> &DVector<f64> {
        &self.nle
    }

    /// Christoffel-consistent Coriolis matrix `C(q, q̇)` of the last
    /// [`coriolis_matrix`](crate::coriolis_matrix), N·m·s.
    pub fn coriolis_matrix(&self) -> &DMatrix<f64> {
        &self.coriolis_matrix
    }

    /// The paper's Coriolis terms `B(q)` ∈ R^{N×N(N−1)/2} (Eq. 1; pairs `(j, k)`,
    /// `j < k`, in lexicographic order) of the last
    /// [`coriolis_centrifugal`](crate::coriolis_centrifugal), kg·m².
    pub fn coriolis_b(&self) -> &DMatrix<f64> {
        &self.coriolis_b
    }

    /// The paper's centrifugal terms `C(q)` ∈ R^{N×N} (Eq. 1) of the last
    /// [`coriolis_centrifugal`](crate::coriolis_centrifugal), kg·m².
    pub fn centrifugal_c(&self) -> &DMatrix<f64> {
        &self.centrifugal_c
    }

    /// Joint accelerations of the last [`forward_dynamics`](crate::forward_dynamics), rad/s².
    pub fn qdd(&self) -> &DVector<f64> {
        &self.qdd
    }

    /// Joint torques `Jᵀ F` of the last
    /// [`external_force_torques`](crate::external_force_torques), N·m.
    pub fn tau_ext(&self) -> &DVector<f64> {
        &self.tau_ext
    }

    /// Linear point Jacobian (3 × N, base frame) of the last
    /// [`point_jacobian`](crate::point_jacobian), m/rad.
    pub fn point_jacobian(&self) -> &DMatrix<f64> {
        &self.point_jacobian
    }

    /// Poses of the body frames `0..=N` in the base frame, from the last
    /// [`forward_kinematics`](crate::forward_kinematics).
    pub fn body_poses(&self) -> &[IsometryMatrix3<f64>] {
        &self.body_poses
    }
}
