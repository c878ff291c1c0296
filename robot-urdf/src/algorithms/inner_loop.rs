//! The dynamics a simulator or estimator evaluates in its inner loop: the
//! closed form of a two-joint chain where it exists
//! ([`TwoJointDynamics::for_model`]), else the general algorithms in a
//! [`Data`] workspace. The choice is made once, at construction; the two
//! agree to rounding (robot-urdf's `two_joint` tests check 1e-10).

use super::{check_data, crba, forward_dynamics, rnea, TwoJointDynamics};
use crate::data::Data;
use crate::error::{Error, Result};
use crate::model::Model;
use lpv_linalg::cholesky;
use nalgebra::{DMatrix, DVector};

/// Constant data for the inner-loop dynamics of one [`Model`]: its closed
/// form if it has two joints, else nothing (the general algorithms need
/// only the model and a [`Data`]). Every method writes into the `Data`
/// and allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct InnerLoopDynamics {
    two: Option<TwoJointDynamics>,
}

impl InnerLoopDynamics {
    /// The closed form of `model` if [`TwoJointDynamics::for_model`] gives
    /// one, else the general algorithms. Build it again after
    /// [`Model::set_gravity`].
    pub fn for_model(model: &Model) -> InnerLoopDynamics {
        InnerLoopDynamics {
            two: TwoJointDynamics::for_model(model),
        }
    }

    /// Whether the closed form of a two-joint chain is used.
    pub fn is_closed_form(&self) -> bool {
        self.two.is_some()
    }

    /// Forward dynamics `q̈ = M(q)⁻¹ (τ − n(q, q̇))` (Eq. 1; rad/s², `τ` in
    /// N·m), written to and returned from `data`: the closed form's, else
    /// [`forward_dynamics`] without external torques.
    pub fn forward_dynamics<'d>(
        &self,
        model: &Model,
        data: &'d mut Data,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
    ) -> Result<&'d DVector<f64>> {
        match &self.two {
            Some(two) => {
                check_data(model, data)?;
                data.qdd.copy_from(&two.forward_dynamics(q, qd, tau)?);
                Ok(&data.qdd)
            }
            None => forward_dynamics(model, data, q, qd, tau, None),
        }
    }

    /// Inverse dynamics `τ = M(q) q̈ + n(q, q̇)` (Eq. 1; N·m, `q̈` in
    /// rad/s²), written to and returned from `data`: the closed form's,
    /// else [`rnea`].
    pub fn inverse_dynamics<'d>(
        &self,
        model: &Model,
        data: &'d mut Data,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
    ) -> Result<&'d DVector<f64>> {
        match &self.two {
            Some(two) => {
                check_data(model, data)?;
                data.tau.copy_from(&two.inverse_dynamics(q, qd, qdd)?);
                Ok(&data.tau)
            }
            None => rnea(model, data, q, qd, qdd),
        }
    }

    /// `M(q)⁻¹` (1/(kg·m²)) into `out` (`nv × nv`): the closed form's 2 × 2
    /// inverse, else nalgebra's Cholesky of the [`crba`] solved against the
    /// identity, in `data`'s scratch. [`Error::SingularMassMatrix`] if `M`
    /// is not positive definite; [`Error::Dimension`] if `out` is not
    /// `nv × nv`.
    pub fn inverse_mass_matrix(
        &self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        out: &mut DMatrix<f64>,
    ) -> Result<()> {
        let n = model.nv;
        if out.shape() != (n, n) {
            return Err(Error::Dimension {
                what: "M⁻¹ (rows of the output)",
                expected: n,
                got: out.nrows(),
            });
        }
        if let Some(two) = &self.two {
            check_data(model, data)?;
            out.copy_from(&two.inverse_mass_matrix(q)?);
            return Ok(());
        }
        crba(model, data, q)?;
        // nalgebra's Cholesky takes its matrix by value: lend it `chol`.
        let mut m = std::mem::replace(&mut data.chol, DMatrix::zeros(0, 0));
        m.copy_from(&data.mass_matrix);
        let Some(chol) = nalgebra::Cholesky::new(m) else {
            // Name the failing pivot by lpv-linalg's factorisation (which
            // reports it; nalgebra's does not).
            data.chol = data.mass_matrix.clone_owned();
            let (pivot, value) = match cholesky::factor_in_place(&mut data.chol) {
                Err(e) => (e.pivot, e.value),
                Ok(()) => (0, data.mass_matrix[(0, 0)]),
            };
            return Err(Error::SingularMassMatrix { pivot, value });
        };
        out.fill_with_identity();
        chol.solve_mut(out);
        data.chol = chol.unpack_dirty();
        Ok(())
    }
}
