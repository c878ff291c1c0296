//! Eq. (1) of a two-joint chain in closed form, for the simulators' inner
//! loops (the plant's RK4 stages, the EKF's prediction).
//!
//! For a fixed-base chain of two revolute joints every term of Eq. (1) is a
//! trigonometric polynomial of low degree in the joint angles:
//! - `M(q)` does not depend on `q₁` (the kinetic energy is invariant under
//!   a rotation of the whole chain about the first axis), and each entry is
//!   of degree 2 in `q₂` (`R S Rᵀ` and `m r rᵀ` with `R = P Rz(q₂)` and `r`
//!   affine in `(cos q₂, sin q₂)`);
//! - `G(q)` is of degree 1 in each of `q₁` and `q₂` (the potential energy
//!   is affine in every joint's `(cos, sin)`);
//! - the Coriolis and centrifugal torques follow from `D = ∂M/∂q₂` by the
//!   Christoffel symbols: `n₁ = D₁₁ q̇₁ q̇₂ + D₁₂ q̇₂² + G₁`,
//!   `n₂ = −½ D₁₁ q̇₁² + ½ D₂₂ q̇₂² + G₂` (1-based indices, as the paper).
//!
//! [`TwoJointDynamics::new`] takes the coefficients of these polynomials
//! from the CRBA and the gravity torques sampled on a grid of angles (a
//! discrete Fourier transform, exact for these degrees up to rounding), so
//! it serves any two-joint URDF, any joint placement and any gravity. Its
//! numbers agree with [`crate::forward_dynamics`], [`crate::crba`] and
//! [`crate::rnea`] to rounding (the tests check 1e-10 relative), not bit
//! for bit: the general algorithms stay the reference, and
//! this is the fast path for the TIAGo head (34 ns against
//! `forward_dynamics`' 211 ns, `cargo bench --workspace --bench dynamics --
//! tiago_head_cpu`).

use super::{check_len, crba, gravity};
use crate::data::Data;
use crate::error::{Error, Result};
use crate::model::Model;
use nalgebra::{Matrix2, Vector2};
use std::f64::consts::PI;

/// Samples per angle of the fit: a DFT of `K` samples recovers a
/// trigonometric polynomial of degree below `K / 2` exactly.
const K: usize = 8;

/// `M(q)`, `G(q)` and `n(q, q̇)` of a two-joint chain as trigonometric
/// polynomials (see the module docs), with the model's gravity at
/// construction.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoJointDynamics {
    /// `M₁₁, M₁₂, M₂₂` as `a₀ + a₁ cos q₂ + b₁ sin q₂ + a₂ cos 2q₂ + b₂ sin 2q₂`
    /// (kg·m²), in the order `[a₀, a₁, b₁, a₂, b₂]`.
    mass: [[f64; 5]; 3],
    /// `G₁, G₂` (N·m) as `Σ_uv g_uv U_u(q₁) V_v(q₂)` with
    /// `U = (1, cos q₁, sin q₁)`, `V = (1, cos q₂, sin q₂)`, index `3u + v`.
    grav: [[f64; 9]; 2],
    /// Whether `G` depends on `q₁` (not for a vertical first axis, as the
    /// head's pan): without, `sin q₁` and `cos q₁` are not evaluated.
    gravity_turns_with_q1: bool,
}

/// `(sin, cos)` of both joint angles.
#[derive(Debug, Clone, Copy)]
struct Angles {
    s1: f64,
    c1: f64,
    s2: f64,
    c2: f64,
}

impl Angles {
    /// The angles of `q`; `sin q₁`, `cos q₁` only `with_q1` (else 0: every
    /// coefficient they multiply is 0).
    #[inline(always)]
    fn of(q: &[f64], with_q1: bool) -> Angles {
        let (s1, c1) = if with_q1 { q[0].sin_cos() } else { (0.0, 0.0) };
        let (s2, c2) = q[1].sin_cos();
        Angles { s1, c1, s2, c2 }
    }
}

/// Sets the coefficients of `p` below `1e-14` of its largest to 0: the
/// rounding noise of the fit where the true coefficient is 0 (a term the
/// geometry does not have, as `G`'s dependence on a vertical first axis).
fn clean(p: &mut [f64]) {
    let big = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for v in p.iter_mut() {
        if v.abs() <= 1e-14 * big {
            *v = 0.0;
        }
    }
}

impl TwoJointDynamics {
    /// The closed form where it is exact, for a simulator to choose it
    /// automatically: `Some` for a model of exactly two joints (every
    /// [`Model`] is a fixed-base chain of revolute or continuous joints, so
    /// every two-joint model is one the closed form describes), `None` for
    /// any other size, which then takes the general algorithms
    /// ([`crate::forward_dynamics`] and the others).
    pub fn for_model(model: &Model) -> Option<TwoJointDynamics> {
        if model.nv() == 2 {
            TwoJointDynamics::new(model).ok()
        } else {
            None
        }
    }

    /// The closed form of `model`'s dynamics (gravity as the model has it
    /// now: build it again after [`Model::set_gravity`]). An
    /// [`Error::Dimension`] unless the model has two joints; the errors of
    /// the CRBA otherwise.
    pub fn new(model: &Model) -> Result<TwoJointDynamics> {
        if model.nv() != 2 {
            return Err(Error::Dimension {
                what: "joints of the model (the closed form is for two)",
                expected: 2,
                got: model.nv(),
            });
        }
        let mut data = Data::new(model);
        let theta = |k: usize| 2.0 * PI * k as f64 / K as f64;
        // M(0, θ): its three entries' Fourier coefficients in θ.
        let mut mass = [[0.0; 5]; 3];
        for k in 0..K {
            let t = theta(k);
            let m = crba(model, &mut data, &[0.0, t])?;
            let basis = [
                1.0,
                2.0 * t.cos(),
                2.0 * t.sin(),
                2.0 * (2.0 * t).cos(),
                2.0 * (2.0 * t).sin(),
            ];
            for (e, (i, j)) in [(0, 0), (0, 1), (1, 1)].into_iter().enumerate() {
                for (c, b) in mass[e].iter_mut().zip(basis) {
                    *c += m[(i, j)] * b / K as f64;
                }
            }
        }
        // G(θ₁, θ₂) on the K × K grid: degree 1 in each angle.
        let mut grav = [[0.0; 9]; 2];
        for k1 in 0..K {
            let t1 = theta(k1);
            let u = [1.0, 2.0 * t1.cos(), 2.0 * t1.sin()];
            for k2 in 0..K {
                let t2 = theta(k2);
                let v = [1.0, 2.0 * t2.cos(), 2.0 * t2.sin()];
                let g = gravity(model, &mut data, &[t1, t2])?;
                for (i, gi) in grav.iter_mut().enumerate() {
                    for a in 0..3 {
                        for b in 0..3 {
                            gi[3 * a + b] += g[i] * u[a] * v[b] / (K * K) as f64;
                        }
                    }
                }
            }
        }
        for p in &mut mass {
            clean(p);
        }
        for p in &mut grav {
            clean(p);
        }
        let gravity_turns_with_q1 = grav.iter().any(|p| p[3..].iter().any(|v| *v != 0.0));
        Ok(TwoJointDynamics {
            mass,
            grav,
            gravity_turns_with_q1,
        })
    }

    /// `M` and `D = ∂M/∂q₂` at the angles `a`.
    #[inline(always)]
    fn mass_and_derivative(&self, a: &Angles) -> (Matrix2<f64>, [f64; 3]) {
        let (s, c) = (a.s2, a.c2);
        let (c2, s2) = (c * c - s * s, 2.0 * s * c);
        let val = |p: &[f64; 5]| p[0] + p[1] * c + p[2] * s + p[3] * c2 + p[4] * s2;
        let der = |p: &[f64; 5]| p[2] * c - p[1] * s + 2.0 * (p[4] * c2 - p[3] * s2);
        let [m11, m12, m22] = &self.mass;
        let (a11, a12, a22) = (val(m11), val(m12), val(m22));
        (
            Matrix2::new(a11, a12, a12, a22),
            [der(m11), der(m12), der(m22)],
        )
    }

    /// `G` at the angles `a`.
    #[inline(always)]
    fn gravity_at(&self, a: &Angles) -> Vector2<f64> {
        let u = [1.0, a.c1, a.s1];
        let v = [1.0, a.c2, a.s2];
        let g = |p: &[f64; 9]| {
            let mut s = 0.0;
            for (i, ui) in u.iter().enumerate() {
                s += ui * (p[3 * i] * v[0] + p[3 * i + 1] * v[1] + p[3 * i + 2] * v[2]);
            }
            s
        };
        Vector2::new(g(&self.grav[0]), g(&self.grav[1]))
    }

    /// `M(q)` and `n(q, q̇)` (Coriolis, centrifugal and gravity torques).
    #[inline(always)]
    fn terms(&self, q: &[f64], qd: &[f64]) -> (Matrix2<f64>, Vector2<f64>) {
        let a = Angles::of(q, self.gravity_turns_with_q1);
        let (m, [d11, d12, d22]) = self.mass_and_derivative(&a);
        let g = self.gravity_at(&a);
        let (v1, v2) = (qd[0], qd[1]);
        let n = Vector2::new(
            (d11 * v1 + d12 * v2) * v2 + g[0],
            0.5 * (d22 * v2 * v2 - d11 * v1 * v1) + g[1],
        );
        (m, n)
    }

    fn check(what: &'static str, x: &[f64]) -> Result<()> {
        check_len(what, x, 2)
    }

    /// Joint-space mass matrix `M(q)` (Eq. 1), kg·m²; `q` in rad.
    pub fn mass_matrix(&self, q: &[f64]) -> Result<Matrix2<f64>> {
        Self::check("q", q)?;
        Ok(self.mass_and_derivative(&Angles::of(q, false)).0)
    }

    /// `M(q)⁻¹` (1/(kg·m²)), by the 2 × 2 inverse; the errors of
    /// [`TwoJointDynamics::forward_dynamics`].
    pub fn inverse_mass_matrix(&self, q: &[f64]) -> Result<Matrix2<f64>> {
        inverse_spd(&self.mass_matrix(q)?)
    }

    /// Gravity torques `G(q)` (Eq. 1), N·m.
    pub fn gravity(&self, q: &[f64]) -> Result<Vector2<f64>> {
        Self::check("q", q)?;
        Ok(self.gravity_at(&Angles::of(q, self.gravity_turns_with_q1)))
    }

    /// Nonlinear effects `n(q, q̇) = C(q, q̇) q̇ + G(q)` (N·m); `q̇` in rad/s.
    pub fn nonlinear_effects(&self, q: &[f64], qd: &[f64]) -> Result<Vector2<f64>> {
        Self::check("q", q)?;
        Self::check("qd", qd)?;
        Ok(self.terms(q, qd).1)
    }

    /// Inverse dynamics `τ = M(q) q̈ + n(q, q̇)` (Eq. 1), N·m; `q̈` in rad/s².
    pub fn inverse_dynamics(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<Vector2<f64>> {
        Self::check("q", q)?;
        Self::check("qd", qd)?;
        Self::check("qdd", qdd)?;
        let (m, n) = self.terms(q, qd);
        Ok(m * Vector2::new(qdd[0], qdd[1]) + n)
    }

    /// Forward dynamics `q̈ = M(q)⁻¹ (τ − n(q, q̇))` (rad/s²; `τ` in N·m),
    /// by the 2 × 2 inverse. [`Error::SingularMassMatrix`] if `M` is not
    /// positive definite (pivot 0: `M₁₁`, pivot 1: the Schur complement
    /// `M₂₂ − M₁₂² / M₁₁`).
    pub fn forward_dynamics(&self, q: &[f64], qd: &[f64], tau: &[f64]) -> Result<Vector2<f64>> {
        Self::check("q", q)?;
        Self::check("qd", qd)?;
        Self::check("tau", tau)?;
        let (m, n) = self.terms(q, qd);
        let inv = inverse_spd(&m)?;
        Ok(inv * Vector2::new(tau[0] - n[0], tau[1] - n[1]))
    }
}

/// `M⁻¹` of a symmetric positive definite 2 × 2 `M`, or the
/// [`Error::SingularMassMatrix`] naming the failing pivot.
#[inline(always)]
fn inverse_spd(m: &Matrix2<f64>) -> Result<Matrix2<f64>> {
    let (a, b, d) = (m[(0, 0)], m[(0, 1)], m[(1, 1)]);
    if !(a > 0.0 && a.is_finite()) {
        return Err(Error::SingularMassMatrix { pivot: 0, value: a });
    }
    // With M₁₁ > 0: det > 0 ⇔ the Schur complement det / M₁₁ > 0 (formed
    // only for the error).
    let det = a * d - b * b;
    if !(det > 0.0 && det.is_finite()) {
        return Err(Error::SingularMassMatrix {
            pivot: 1,
            value: det / a,
        });
    }
    let r = 1.0 / det;
    Ok(Matrix2::new(d * r, -b * r, -b * r, a * r))
}
