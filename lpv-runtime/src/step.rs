//! Step 6 of the complete scheme (the RUIO update, Eq. 16a) and the complete
//! step ([`step`], [`step_at`]; Fig. 3 of the paper).

use crate::estimate::{estimate, gravity_at, weights_at_estimate};
use crate::gains::InputScheme;
use crate::law::shifting_law;
use crate::linalg::{all_finite, blend, gemv};
use crate::{RuntimeData, RuntimeModel, StepFlags};

/// Step 6: `z(k+1) = Σ μ_n [N_n z + G_n u + L_n y]` with
/// `u = data.tau + data.tau_f_hat + data.g_hat` (module docs), and the bookkeeping for the next step's disturbance observer.
/// During a fault `z` is frozen.
pub fn propagate(model: &RuntimeModel, data: &mut RuntimeData, y: &[f64]) {
    let (nx, ny, nu) = (model.nx, model.ny, model.nu);
    if !data.faulted && y.len() == ny {
        blend(&mut data.m_xx, &model.n_obs, &data.mu, nx * nx);
        gemv(&mut data.v_x, 1.0, &data.m_xx, nx, nx, &data.z, 0.0);
        // Known input of Eq. (16a): the applied torque plus the disturbance
        // observer's estimate of the rest, u + τ̂_F + ĝ (see the module docs).
        match model.input {
            InputScheme::Torque => {
                // With a delay the plant receives u(k−d) over this period, not τ(k).
                let received = if model.delay == 0 {
                    &data.tau
                } else {
                    data.inputs.ago(model.delay)
                };
                for (((v, u), t), g) in data
                    .v_u
                    .iter_mut()
                    .zip(received)
                    .zip(&data.tau_f_hat)
                    .zip(&data.g_hat)
                {
                    *v = u + t + g;
                }
            }
            // The normalised model's input plus the disturbance in its units
            // (with a delay, the acceleration commanded d periods ago).
            InputScheme::InertiaNormalised => {
                let received = if model.delay == 0 {
                    &data.u_model
                } else {
                    data.inputs.ago(model.delay)
                };
                for ((v, u), w) in data.v_u.iter_mut().zip(received).zip(&data.w_hat) {
                    *v = u + w;
                }
            }
        }
        blend(&mut data.m_xu, &model.g_obs, &data.mu, nx * nu);
        gemv(&mut data.v_x, 1.0, &data.m_xu, nx, nu, &data.v_u, 1.0);
        blend(&mut data.m_xy, &model.l_obs, &data.mu, nx * ny);
        gemv(&mut data.v_x, 1.0, &data.m_xy, nx, ny, y, 1.0);
        if all_finite(&data.v_x) {
            data.z.copy_from_slice(&data.v_x);
            data.valid_prev = true;
        } else {
            data.faulted = true;
            data.valid_prev = false;
        }
    }
    data.x_hat_prev.copy_from_slice(&data.x_hat);
    data.mu_prev.copy_from_slice(&data.mu);
    data.grav_prev.copy_from_slice(&data.grav);
    record_input(model, data);
}

/// Stores the commanded model input (the torque `data.tau`; for the
/// inertia-normalised input `data.u_model`) as the newest input in flight and
/// sets `data.u_prev` to the input the plant receives over the coming
/// period, `u(k−d)` (the next step's `u(k−1−d)`). [`propagate`] calls it; an
/// external estimator (the EKF variation) that skips [`propagate`] calls it
/// after the law. Does not allocate.
pub fn record_input(model: &RuntimeModel, data: &mut RuntimeData) {
    // The model input: the torque, or the acceleration it gives the
    // inertia-normalised model.
    let u = match model.input {
        InputScheme::Torque => &data.tau,
        InputScheme::InertiaNormalised => &data.u_model,
    };
    data.inputs.push(u);
    if model.delay == 0 {
        data.u_prev.copy_from_slice(u);
    } else {
        let received = data.inputs.ago(model.delay + 1);
        data.u_prev.copy_from_slice(received);
    }
}

/// One complete control step (RUIO + DO + shifting law + compensation +
/// saturation + RUIO update) for measurement `y(k)` (`n_y`) and reference
/// `q_r(k)` (`n_r`, rad). Returns the torque to apply, N·m. Allocates nothing,
/// never panics; see the module docs for bad data.
pub fn step<'d>(
    model: &RuntimeModel,
    data: &'d mut RuntimeData,
    y: &[f64],
    q_r: &[f64],
) -> &'d [f64] {
    estimate(model, data, y);
    shifting_law(model, data, q_r);
    propagate(model, data, y);
    &data.tau
}

/// [`step`] with the caller's timestamp `t` (s, any origin) of the
/// measurement: flags [`StepFlags::TIMING`] when the period since the last
/// timed step differs from Ts by more than `timing_tolerance · Ts`, or `t`
/// is not finite or not after the last one (the step itself runs as
/// [`step`]: the gains assume Ts, and the flag tells the caller they were
/// applied off-period). The first timed step after [`reset`](crate::reset) is not checked.
pub fn step_at<'d>(
    model: &RuntimeModel,
    data: &'d mut RuntimeData,
    y: &[f64],
    q_r: &[f64],
    t: f64,
) -> &'d [f64] {
    estimate(model, data, y);
    check_timing(model, data, t);
    shifting_law(model, data, q_r);
    propagate(model, data, y);
    &data.tau
}

/// The timing check of [`step_at`] on `data.t_prev`; sets the flag.
fn check_timing(model: &RuntimeModel, data: &mut RuntimeData, t: f64) {
    if !t.is_finite() {
        data.flags.insert(StepFlags::TIMING);
        return;
    }
    if data.t_prev.is_finite() {
        let dt = t - data.t_prev;
        if dt <= 0.0 || (dt - model.ts).abs() > model.timing_tolerance * model.ts {
            data.flags.insert(StepFlags::TIMING);
        }
    }
    data.t_prev = t;
}

/// Sets the loop state the next [`step`] starts from, as if the previous
/// step had been good: the RUIO state `z(k)`, the previous estimate
/// `x̂(k−1)` (with μ(k−1) and `G(q̂(k−1))` from it) and the previous model
/// input `u(k−1)` ([`RuntimeData::u_prev`]). For the a-posteriori check
/// (`lpv_synth::check`), which linearises the one-period map of the loop in
/// these variables. Lengths must match (`n_x`, `n_x`, `n_u`).
pub fn set_loop_state(
    model: &RuntimeModel,
    data: &mut RuntimeData,
    z: &[f64],
    x_hat_prev: &[f64],
    u_prev: &[f64],
) {
    data.x_hat.copy_from_slice(x_hat_prev);
    data.x_hat_prev.copy_from_slice(x_hat_prev);
    weights_at_estimate(model, data);
    data.mu_prev.copy_from_slice(&data.mu);
    gravity_at(model, &mut data.eval, &data.x_hat, &mut data.grav);
    data.grav_prev.copy_from_slice(&data.grav);
    data.z.copy_from_slice(z);
    data.u_prev.copy_from_slice(u_prev);
    data.valid_prev = true;
    data.faulted = false;
    data.flags = StepFlags::EMPTY;
}
