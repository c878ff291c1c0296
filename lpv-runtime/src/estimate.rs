//! Steps 1–3 of the complete scheme (the runtime's module docs): the RUIO
//! output (Eq. 16), the weights μ, gravity and the disturbance observer
//! (Eq. 13); [`reset`] and [`set_estimate`] (an external estimator).

use crate::gains::InputScheme;
use crate::linalg::{all_finite, blend, cholesky, cholesky_solve, gemv, gram, matmul};
use crate::{RuntimeData, RuntimeModel, StepFlags};
use lpv_model::scheduling::ModelEval;

/// Computes μ(Φ(x̂)) at the current estimate into `data.mu` (Φ into
/// `data.phi`); returns whether Φ was clamped. On a scheduler error (cannot
/// happen for a consistent model) the weights are left as they were and the
/// step is flagged as clamped.
pub(crate) fn weights_at_estimate(model: &RuntimeModel, data: &mut RuntimeData) -> bool {
    let n = model.n_joints;
    let (qd, q) = data.x_hat.split_at(n);
    if data.eval.fill(q, qd, model.phi_needs).is_err() {
        return true;
    }
    let slots = data.eval.slots();
    for (p, e) in data.phi.iter_mut().zip(&model.phi_exprs) {
        *p = e.eval(slots);
    }
    match model.phi_poly.weights(&data.phi, &mut data.mu) {
        Ok(f) => !f.is_clean(),
        Err(_) => true,
    }
}

/// Projects `x` onto the plausibility box; returns whether it moved.
pub(crate) fn clamp_to_box(model: &RuntimeModel, x: &mut [f64]) -> bool {
    let mut moved = false;
    for ((v, lo), hi) in x.iter_mut().zip(&model.x_lo).zip(&model.x_hi) {
        if *v < *lo {
            *v = *lo;
            moved = true;
        } else if *v > *hi {
            *v = *hi;
            moved = true;
        }
    }
    moved
}

/// Gravity torque `G(q)` at the position part of `x` into `g`; on failure
/// (cannot happen for a consistent model) `g` is left unchanged.
pub(crate) fn gravity_at(model: &RuntimeModel, eval: &mut ModelEval, x: &[f64], g: &mut [f64]) {
    let n = model.n_joints;
    // On failure `g` keeps its last value (see above).
    eval.gravity_torque(&x[n..2 * n], g).ok();
}

/// Inertia-normalised input: `M̂ = M(q̂)` (CRBA) and its Cholesky factor,
/// and `n̂ = n(q̂, q̂̇) − G(q̂)` with `nle_compensation` (else 0), at the
/// current estimate (`data.grav` must hold `G(q̂)`). Does nothing for a
/// torque input. On failure (cannot happen for a consistent model) the last
/// good values are kept.
pub(crate) fn dynamics_at_estimate(model: &RuntimeModel, data: &mut RuntimeData) {
    if model.input != InputScheme::InertiaNormalised {
        return;
    }
    let n = model.n_joints;
    let (qd, q) = data.x_hat.split_at(n);
    if let Ok(m) = robot_urdf::crba(&model.robot, &mut data.robot_data, q) {
        for i in 0..n {
            for j in 0..n {
                data.m_chol[i * n + j] = m[(i, j)];
            }
        }
        if cholesky(&mut data.m_chol, n) {
            for i in 0..n {
                for j in 0..n {
                    data.m_hat[i * n + j] = m[(i, j)];
                }
            }
            data.m_ok = true;
        } else if data.m_ok {
            // Restore the last good factor from the last good M̂.
            data.m_chol.copy_from_slice(&data.m_hat);
            data.m_ok = cholesky(&mut data.m_chol, n);
        }
    }
    if model.nle_compensation {
        if let Ok(h) = robot_urdf::nonlinear_effects(&model.robot, &mut data.robot_data, q, qd) {
            for i in 0..n {
                data.nle_hat[i] = h[i] - data.grav[i];
            }
        }
    }
}

/// The reported disturbance torque of an inertia-normalised input,
/// `τ̂_F = M̂ ŵ`.
fn torque_of_w(model: &RuntimeModel, data: &mut RuntimeData) {
    let n = model.n_joints;
    gemv(
        &mut data.tau_f_hat,
        1.0,
        &data.m_hat,
        n,
        n,
        &data.w_hat,
        0.0,
    );
}

/// Re-initialises the estimator at the estimate `x0` (`n_x` entries; a
/// wrong-length or non-finite `x0` is replaced by zero): `x̂ = x0`,
/// `z = x0 + E(μ(x0)) C x0` (consistent with a measurement `y = C x0`),
/// `τ̂_F = 0`, `u(k−1) = 0`, no previous estimate for the disturbance
/// observer. Does not allocate.
pub fn reset(model: &RuntimeModel, data: &mut RuntimeData, x0: &[f64]) {
    let (nx, ny) = (model.nx, model.ny);
    if x0.len() == nx && all_finite(x0) {
        data.x_hat.copy_from_slice(x0);
    } else {
        data.x_hat.fill(0.0);
    }
    data.x_hat_prev.copy_from_slice(&data.x_hat);
    let clamped = weights_at_estimate(model, data);
    if clamped && data.mu.iter().sum::<f64>() == 0.0 {
        data.mu.fill(1.0 / model.n_vert as f64);
    }
    data.mu_prev.copy_from_slice(&data.mu);
    gemv(&mut data.v_y, 1.0, &model.c, ny, nx, &data.x_hat, 0.0);
    e_of_mu(model, data);
    data.z.copy_from_slice(&data.x_hat);
    gemv(&mut data.z, 1.0, &data.e_mu, nx, ny, &data.v_y, 1.0);
    data.u_prev.fill(0.0);
    data.u_model.fill(0.0);
    data.w_hat.fill(0.0);
    data.nle_hat.fill(0.0);
    data.inputs.clear();
    data.x_pred.copy_from_slice(&data.x_hat);
    data.t_prev = f64::NAN;
    data.ringing.reset();
    data.tau.fill(0.0);
    data.u_c.fill(0.0);
    data.tau_f_hat.fill(0.0);
    gravity_at(model, &mut data.eval, &data.x_hat, &mut data.grav);
    data.grav_prev.copy_from_slice(&data.grav);
    dynamics_at_estimate(model, data);
    for (g, v) in data.g_hat.iter_mut().zip(&data.grav) {
        *g = -v;
    }
    data.psi.fill(1.0);
    data.nu_w.fill(0.0);
    data.valid_prev = false;
    data.faulted = false;
    data.flags = StepFlags::EMPTY;
}

/// Projects `data.x_hat` onto the plausibility box, computes μ(k) = μ(Φ(x̂))
/// and re-bases the observer on it, `z = x̂ + E(μ(k)) y` (module docs, step 1),
/// with the clamp flags.
fn settle_estimate(model: &RuntimeModel, data: &mut RuntimeData, y: &[f64]) {
    let (nx, ny) = (model.nx, model.ny);
    if clamp_to_box(model, &mut data.x_hat) {
        data.flags.insert(StepFlags::ESTIMATE_CLAMPED);
    }
    if weights_at_estimate(model, data) {
        data.flags.insert(StepFlags::PHI_CLAMPED);
    }
    e_of_mu(model, data);
    data.z.copy_from_slice(&data.x_hat);
    gemv(&mut data.z, 1.0, &data.e_mu, nx, ny, y, 1.0);
}

/// `data.e_mu = E(μ) = Σ_n μ_n E_n` for the weights in `data.mu`, blended
/// only when they differ from the weights it was last blended for (the
/// E(μ(k−1)) of step k is the E(μ(k−1)) step k−1 re-based `z` on: the same
/// numbers, not computed twice).
fn e_of_mu(model: &RuntimeModel, data: &mut RuntimeData) {
    if data.e_mu_weights != data.mu {
        blend(&mut data.e_mu, &model.e, &data.mu, model.nx * model.ny);
        data.e_mu_weights.copy_from_slice(&data.mu);
    }
}

/// Steps 1–3: RUIO output, weights μ, gravity and the disturbance observer,
/// for the measurement `y(k)`. Sets `data.x_hat`, `mu`, `phi`, `g_hat`,
/// `tau_f_hat` and the fault/clamp flags (the flags are cleared first).
pub fn estimate(model: &RuntimeModel, data: &mut RuntimeData, y: &[f64]) {
    let (nx, ny, nu) = (model.nx, model.ny, model.nu);
    data.flags.clear();
    let plausible = y.len() == ny
        && y.iter()
            .zip(model.y_lo.iter().zip(&model.y_hi))
            .all(|(v, (lo, hi))| v.is_finite() && *v >= *lo && *v <= *hi);
    if !plausible {
        data.flags.insert(StepFlags::FAULT);
        data.faulted = true;
        data.valid_prev = false;
        return;
    }
    if data.faulted {
        // Re-initialise at the held estimate with the measured part replaced.
        gemv(&mut data.v_y, -1.0, &model.c, ny, nx, &data.x_hat, 0.0);
        for (r, yi) in data.v_y.iter_mut().zip(y) {
            *r += yi;
        }
        gemv(&mut data.x_hat, 1.0, &model.c_pinv, nx, ny, &data.v_y, 1.0);
        settle_estimate(model, data, y);
        data.faulted = false;
        data.flags.insert(StepFlags::RECOVERED);
    } else {
        // x̂ = z − E(μ(k−1)) y  →  μ(k) = μ(Φ(x̂))  →  z ← x̂ + E(μ(k)) y.
        e_of_mu(model, data);
        data.v_x.copy_from_slice(&data.z);
        gemv(&mut data.v_x, -1.0, &data.e_mu, nx, ny, y, 1.0);
        if all_finite(&data.v_x) {
            data.x_hat.copy_from_slice(&data.v_x);
            settle_estimate(model, data, y);
        } else {
            // Defensive: an observer blow-up is treated like a bad measurement.
            data.flags.insert(StepFlags::FAULT);
            data.faulted = true;
            data.valid_prev = false;
            data.mu.copy_from_slice(&data.mu_prev);
            return;
        }
    }
    // Gravity at the new estimate (and M̂, n̂ for a normalised input).
    gravity_at(model, &mut data.eval, &data.x_hat, &mut data.grav);
    for (g, v) in data.g_hat.iter_mut().zip(&data.grav) {
        *g = -v;
    }
    dynamics_at_estimate(model, data);
    // Disturbance observer (Eq. 13), needs x̂(k−1), u(k−1) of a good step.
    if data.valid_prev {
        // r = x̂(k) − A(μ(k−1)) x̂(k−1) − B(μ(k−1)) u(k−1)
        blend(&mut data.m_xx, &model.a, &data.mu_prev, nx * nx);
        blend(&mut data.m_xu, &model.b, &data.mu_prev, nx * nu);
        data.v_x2.copy_from_slice(&data.x_hat);
        gemv(
            &mut data.v_x2,
            -1.0,
            &data.m_xx,
            nx,
            nx,
            &data.x_hat_prev,
            1.0,
        );
        gemv(&mut data.v_x2, -1.0, &data.m_xu, nx, nu, &data.u_prev, 1.0);
        // τ̂ = (BᵀB)⁻¹ Bᵀ r + G(q̂(k−1))
        gram(&mut data.m_uu, &data.m_xu, nx, nu);
        // Bᵀ r as the row vector rᵀ B (1 × nx times nx × nu).
        matmul(&mut data.v_u, &data.v_x2, &data.m_xu, 1, nx, nu);
        if cholesky(&mut data.m_uu, nu) {
            cholesky_solve(&data.m_uu, nu, &mut data.v_u);
            if all_finite(&data.v_u) {
                match model.input {
                    InputScheme::Torque => {
                        for i in 0..nu {
                            data.tau_f_hat[i] = data.v_u[i] + data.grav_prev[i];
                        }
                    }
                    // ŵ(k−1) = B† r in rad/s²: the torque map compensates
                    // gravity, so no G term (module docs).
                    InputScheme::InertiaNormalised => data.w_hat.copy_from_slice(&data.v_u),
                }
            }
        }
        if data.ringing.update(&data.tau_f_hat) {
            data.flags.insert(StepFlags::RINGING);
        }
    }
    if model.input == InputScheme::InertiaNormalised {
        torque_of_w(model, data);
    }
}

/// Sets the estimate from an external estimator (the EKF variation): copies
/// `x_hat` and `tau_f_hat`, recomputes μ(Φ(x̂)) and `ĝ = −G(q̂)`, and clears
/// the flags (keeping a fault if `fault`). Does not allocate.
pub fn set_estimate(
    model: &RuntimeModel,
    data: &mut RuntimeData,
    x_hat: &[f64],
    tau_f_hat: &[f64],
    fault: bool,
) {
    data.flags.clear();
    if fault {
        data.flags.insert(StepFlags::FAULT);
    }
    if x_hat.len() == model.nx && all_finite(x_hat) {
        data.x_hat.copy_from_slice(x_hat);
        if clamp_to_box(model, &mut data.x_hat) {
            data.flags.insert(StepFlags::ESTIMATE_CLAMPED);
        }
    }
    if tau_f_hat.len() == model.nu && all_finite(tau_f_hat) {
        data.tau_f_hat.copy_from_slice(tau_f_hat);
        if data.ringing.update(&data.tau_f_hat) {
            data.flags.insert(StepFlags::RINGING);
        }
    }
    if weights_at_estimate(model, data) {
        data.flags.insert(StepFlags::PHI_CLAMPED);
    }
    gravity_at(model, &mut data.eval, &data.x_hat, &mut data.grav);
    for (g, v) in data.g_hat.iter_mut().zip(&data.grav) {
        *g = -v;
    }
    dynamics_at_estimate(model, data);
    if model.input == InputScheme::InertiaNormalised && data.m_ok {
        // The external estimator gives torques: ŵ = M̂⁻¹ τ̂_F.
        data.w_hat.copy_from_slice(&data.tau_f_hat);
        cholesky_solve(&data.m_chol, model.nu, &mut data.w_hat);
    }
}
