//! Step 4 of the complete scheme (the runtime's module docs): the shifting
//! law (Eqs. 23, 24, 28, 30, Remark 6) on the estimate, forwarded by the loop
//! delay when there is one ([`crate::delay`]).

use crate::compensation::compensate_and_saturate;
use crate::delay::InputHistory;
use crate::gains::InputScheme;
use crate::linalg::{all_finite, blend, gemv};
use crate::{RuntimeData, RuntimeModel, StepFlags};

/// Steps 4–5 for the shifting (or static) law: ψ, ν, `u_c`, compensation and
/// saturation. Uses `data.x_hat`, `mu`, `tau_f_hat`, `g_hat` (from
/// [`estimate`](crate::estimate) or another estimator) and the reference `q_r` (rad, `n_r`).
pub fn shifting_law(model: &RuntimeModel, data: &mut RuntimeData, q_r: &[f64]) {
    let (nx, nu, nr) = (model.nx, model.nu, model.nr);
    if q_r.len() == nr && all_finite(q_r) {
        data.q_r_last.copy_from_slice(q_r);
    } else {
        data.flags.insert(StepFlags::FAULT);
    }
    shifting_weights(model, data);
    // w_{n,m} = μ_n ν_m; K̄ = Σ w K_{n,m}, S̄ = Σ w S_{n,m}.
    for n in 0..model.n_vert {
        for m in 0..model.n_shift {
            data.w_mn[n * model.n_shift + m] = data.mu[n] * data.nu_w[m];
        }
    }
    let kc = model.k_cols;
    blend(&mut data.m_ux, &model.k, &data.w_mn, nu * kc);
    blend(&mut data.m_ur, &model.s, &data.w_mn, nu * nr);
    if model.delay == 0 {
        gemv(&mut data.u_c, -1.0, &data.m_ux, nu, nx, &data.x_hat, 0.0);
    } else if kc > nx {
        augmented_state(model, data);
        gemv(&mut data.u_c, -1.0, &data.m_ux, nu, kc, &data.x_aug, 0.0);
    } else {
        predict(model, data);
        gemv(&mut data.u_c, -1.0, &data.m_ux, nu, nx, &data.x_pred, 0.0);
    }
    gemv(&mut data.u_c, 1.0, &data.m_ur, nu, nr, &data.q_r_last, 1.0);
    // Trajectory feedforward: u_c += K_q̇ q̇_r + q̈_r (regulated joint j).
    for (r, &j) in model.ff_joint.iter().enumerate() {
        for i in 0..nu {
            data.u_c[i] += data.m_ux[i * kc + j] * data.qd_r[r];
        }
        data.u_c[j] += data.qdd_r[r];
    }
    compensate_and_saturate(model, data);
}

/// Sets the reference velocity q̇_r (rad/s) and acceleration q̈_r (rad/s²)
/// of the next steps (`n_r` each, in regulated-output order), read by the
/// trajectory feedforward (`controller.feedforward = "trajectory"`) and
/// ignored otherwise. A wrong length or a non-finite entry sets both to 0.
/// Does not allocate.
pub fn set_reference_derivatives(
    model: &RuntimeModel,
    data: &mut RuntimeData,
    qd_r: &[f64],
    qdd_r: &[f64],
) {
    let nr = model.nr;
    if qd_r.len() == nr && qdd_r.len() == nr && all_finite(qd_r) && all_finite(qdd_r) {
        data.qd_r.copy_from_slice(qd_r);
        data.qdd_r.copy_from_slice(qdd_r);
    } else {
        data.qd_r.fill(0.0);
        data.qdd_r.fill(0.0);
    }
}

/// The input in flight `j` periods ago as the LPV model sees it, into
/// `out`: `v_j = u(k−j) + τ̂_F + ĝ` for a torque input (the commanded torque
/// plus the disturbance and gravity torques held at their current
/// estimates), `v_j = v(k−j) + ŵ` for the inertia-normalised input (the
/// commanded acceleration plus the disturbance in acceleration units).
fn in_flight(
    model: &RuntimeModel,
    inputs: &InputHistory,
    j: usize,
    data_extra: InFlightExtra<'_>,
    out: &mut [f64],
) {
    let u = inputs.ago(j);
    match model.input {
        InputScheme::Torque => {
            for (((v, u), t), g) in out
                .iter_mut()
                .zip(u)
                .zip(data_extra.tau_f_hat)
                .zip(data_extra.g_hat)
            {
                *v = u + t + g;
            }
        }
        InputScheme::InertiaNormalised => {
            for ((v, u), w) in out.iter_mut().zip(u).zip(data_extra.w_hat) {
                *v = u + w;
            }
        }
    }
}

/// The estimates [`in_flight`] adds to the stored inputs.
#[derive(Clone, Copy)]
struct InFlightExtra<'a> {
    tau_f_hat: &'a [f64],
    g_hat: &'a [f64],
    w_hat: &'a [f64],
}

/// `data.x_aug = [x̂; v₁; …; v_d]` for the augmented gains (see
/// [`RuntimeData::x_aug`]). Does not allocate.
fn augmented_state(model: &RuntimeModel, data: &mut RuntimeData) {
    let (nx, nu) = (model.nx, model.nu);
    data.x_aug[..nx].copy_from_slice(&data.x_hat);
    let extra = InFlightExtra {
        tau_f_hat: &data.tau_f_hat,
        g_hat: &data.g_hat,
        w_hat: &data.w_hat,
    };
    for j in 1..=model.delay {
        let out = &mut data.x_aug[nx + (j - 1) * nu..nx + j * nu];
        in_flight(model, &data.inputs, j, extra, out);
    }
}

/// The estimate forwarded by `d` periods into `data.x_pred` ([`crate::delay`]):
/// `x ← A(μ) x + B(μ) v_j` for `j = d, …, 1`, from `x̂(k)`, with the weights
/// μ(k) and the inputs in flight `v_j` of [`RuntimeData::x_aug`]. Does not
/// allocate.
fn predict(model: &RuntimeModel, data: &mut RuntimeData) {
    let (nx, nu) = (model.nx, model.nu);
    blend(&mut data.m_xx, &model.a, &data.mu, nx * nx);
    blend(&mut data.m_xu, &model.b, &data.mu, nx * nu);
    data.x_pred.copy_from_slice(&data.x_hat);
    for j in (1..=model.delay).rev() {
        let extra = InFlightExtra {
            tau_f_hat: &data.tau_f_hat,
            g_hat: &data.g_hat,
            w_hat: &data.w_hat,
        };
        in_flight(model, &data.inputs, j, extra, &mut data.v_u);
        gemv(&mut data.v_x2, 1.0, &data.m_xx, nx, nx, &data.x_pred, 0.0);
        gemv(&mut data.v_x2, 1.0, &data.m_xu, nx, nu, &data.v_u, 1.0);
        if !all_finite(&data.v_x2) {
            data.x_pred.copy_from_slice(&data.x_hat);
            return;
        }
        data.x_pred.copy_from_slice(&data.v_x2);
    }
}

/// ψ (Eq. 30) and ν; for a static law ν = [1].
fn shifting_weights(model: &RuntimeModel, data: &mut RuntimeData) {
    let mut clamped = false;
    for i in 0..model.n_psi() {
        let u2 = model.u_max[i] * model.u_max[i];
        let comp = match model.input {
            InputScheme::Torque => data.tau_f_hat[i] + data.g_hat[i],
            InputScheme::InertiaNormalised => data.tau_f_hat[i] + data.g_hat[i] - data.nle_hat[i],
        };
        let raw = (u2 - comp * comp) / u2;
        let v = if raw.is_nan() {
            0.0
        } else {
            raw.clamp(0.0, 1.0)
        };
        if v != raw {
            clamped = true;
        }
        data.psi[i] = v;
    }
    if model.n_shift == 1 {
        data.nu_w[0] = 1.0;
    } else {
        match model.psi_poly.weights(&data.psi, &mut data.nu_w) {
            Ok(f) => clamped |= !f.is_clean(),
            Err(_) => {
                clamped = true;
                data.nu_w.fill(1.0 / model.n_shift as f64);
            }
        }
    }
    if clamped {
        data.flags.insert(StepFlags::PSI_CLAMPED);
    }
}

/// ψ and ν for logging when a law other than the shifting one runs (PD with
/// active compensation): computed from the current `τ̂_F + ĝ`.
pub fn update_shifting_weights(model: &RuntimeModel, data: &mut RuntimeData) {
    shifting_weights(model, data);
}
