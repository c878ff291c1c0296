//! Step 5 of the complete scheme (the runtime's module docs): active
//! compensation (Eq. 27) and saturation (Eq. 29), and the model input the
//! observers see.

use crate::gains::InputScheme;
use crate::linalg::{cholesky_solve, gemv};
use crate::{RuntimeData, RuntimeModel, StepFlags};

/// Eq. (27) and (29): `τ = sat(u_c − (τ̂_F + ĝ))` from `data.u_c`, with the
/// per-joint saturation flags; for an inertia-normalised input `u_c` is an
/// acceleration and `τ = sat(M̂ u_c − (τ̂_F + ĝ − n̂))` (module docs). Sets
/// the model input [`RuntimeData::u_model`]. A non-finite entry (cannot
/// happen with finite gains) is replaced by 0 and flagged as a fault.
pub fn compensate_and_saturate(model: &RuntimeModel, data: &mut RuntimeData) {
    compensate(model, data, false);
}

/// [`compensate_and_saturate`] for a feedback `data.u_c` given in torque
/// whatever the model's input (the PD with active compensation):
/// `τ = sat(u_c − (τ̂_F + ĝ − n̂))`. The same function for a torque input.
pub fn compensate_and_saturate_torque(model: &RuntimeModel, data: &mut RuntimeData) {
    compensate(model, data, true);
}

fn compensate(model: &RuntimeModel, data: &mut RuntimeData, u_c_is_torque: bool) {
    let normalised = model.input == InputScheme::InertiaNormalised;
    let n = model.nu;
    if normalised && !u_c_is_torque {
        gemv(&mut data.v_u, 1.0, &data.m_hat, n, n, &data.u_c, 0.0);
    } else {
        data.v_u.copy_from_slice(&data.u_c);
    }
    for i in 0..model.nu {
        let comp = if normalised {
            data.tau_f_hat[i] + data.g_hat[i] - data.nle_hat[i]
        } else {
            data.tau_f_hat[i] + data.g_hat[i]
        };
        let mut t = data.v_u[i] - comp;
        if !t.is_finite() {
            t = 0.0;
            data.flags.insert(StepFlags::FAULT);
        }
        let lim = model.u_max[i];
        if t > lim {
            t = lim;
            data.flags.insert(StepFlags::saturated_joint(i));
        } else if t < -lim {
            t = -lim;
            data.flags.insert(StepFlags::saturated_joint(i));
        }
        data.tau[i] = t;
    }
    model_input(model, data);
}

/// The model input of this step, the one place that says what the
/// disturbance observer (Eq. 13) and the RUIO's known input see:
/// `u_model = τ` for a torque input; `u_model = M̂⁻¹ (τ − Ĝ − n̂)` for an
/// inertia-normalised one (the acceleration the applied, saturated torque
/// gives the double integrators).
fn model_input(model: &RuntimeModel, data: &mut RuntimeData) {
    match model.input {
        InputScheme::Torque => data.u_model.copy_from_slice(&data.tau),
        InputScheme::InertiaNormalised => {
            for i in 0..model.nu {
                data.u_model[i] = data.tau[i] + data.g_hat[i] - data.nle_hat[i];
            }
            cholesky_solve(&data.m_chol, model.nu, &mut data.u_model);
        }
    }
}
