//! [`RuntimeData`]: the workspace and state of the complete scheme, allocated
//! once.

use crate::delay::{InputHistory, RingingDetector};
use crate::{reset, RuntimeModel, StepFlags};
use lpv_model::scheduling::ModelEval;

/// Workspace and state of the complete scheme (observer state `z`, last
/// estimate, last input, disturbance estimate, and scratch). Every buffer is
/// allocated here, once.
#[derive(Debug, Clone)]
pub struct RuntimeData {
    /// The model workspace Φ and gravity are evaluated in (its slot table
    /// and robot-urdf workspace).
    pub(crate) eval: ModelEval,
    /// RUIO state `z(k)` (Eq. 16).
    pub z: Vec<f64>,
    /// State estimate `x̂(k) = [q̇̂; q̂]`.
    pub x_hat: Vec<f64>,
    /// Previous estimate `x̂(k−1)`.
    pub x_hat_prev: Vec<f64>,
    /// Previous model input the disturbance observer sees, the input the
    /// plant received over the last period `u(k−1−d)` (`u(k−1)` without
    /// delay): the applied torque, N·m (torque input, the input of Eq. (13)
    /// and of the EKF), or the acceleration `M̂⁻¹(τ − Ĝ − n̂)` it gave the
    /// model, rad/s² (inertia-normalised).
    pub u_prev: Vec<f64>,
    /// This step's model input (what becomes `u_prev`): see
    /// [`RuntimeData::u_prev`]; set by [`compensate_and_saturate`](crate::compensate_and_saturate).
    pub u_model: Vec<f64>,
    /// Inertia-normalised input: the disturbance estimate in acceleration
    /// units `ŵ`, rad/s² (`τ̂_F = M̂ ŵ`); zero for a torque input.
    pub w_hat: Vec<f64>,
    /// Inertia-normalised input with `nle_compensation`: `n(q̂, q̂̇)`, the
    /// Coriolis and centrifugal torques at the estimate, N·m; else zero.
    pub nle_hat: Vec<f64>,
    /// Inertia-normalised input: `M(q̂)` (row-major, N×N), kg·m².
    pub m_hat: Vec<f64>,
    /// The last `d + 1` commanded model inputs (τ for torque designs),
    /// newest first ([`crate::delay::InputHistory`]).
    pub inputs: InputHistory,
    /// The estimate forwarded by `d` periods, `x̂(k+d|k)`, that the law acts
    /// on (equal to `x̂` without delay; [`crate::delay`]).
    pub x_pred: Vec<f64>,
    /// The delay-augmented state the law acts on with augmented gains,
    /// `[x̂; v₁; …; v_d]`, `v_j = u(k−j) + τ̂_F + ĝ` (torque input; `+ ŵ` for
    /// the inertia-normalised one): `n_x + d n_u` entries, or `n_x` (unused)
    /// otherwise.
    pub x_aug: Vec<f64>,
    /// Timestamp of the last timed step ([`step_at`](crate::step_at)), s; NaN before the first.
    pub t_prev: f64,
    pub(crate) ringing: RingingDetector,
    /// Scheduling parameters Φ at the estimate.
    pub phi: Vec<f64>,
    /// Polytopic weights μ(Φ(k)).
    pub mu: Vec<f64>,
    /// Weights μ(Φ(k−1)).
    pub mu_prev: Vec<f64>,
    /// Disturbance torque estimate `τ̂_F(k)`, N·m (Eq. 13, one-step predictor).
    pub tau_f_hat: Vec<f64>,
    /// Gravity effect `ĝ(k) = −G(q̂(k))`, N·m (the 𝔤 of Eqs. 3 and 27).
    pub g_hat: Vec<f64>,
    /// Shifting variables ψ (Eq. 30), after clamping.
    pub psi: Vec<f64>,
    /// Shifting weights ν(Ψ).
    pub nu_w: Vec<f64>,
    /// State-feedback part `u_c` (Eq. 24 / 28), N·m.
    pub u_c: Vec<f64>,
    /// Commanded (saturated) torque τ(k), N·m (Eqs. 27, 29).
    pub tau: Vec<f64>,
    /// Flags of the last step.
    pub flags: StepFlags,
    /// Last good reference.
    pub q_r_last: Vec<f64>,
    /// Reference velocity q̇_r (rad/s, `n_r`) for the trajectory feedforward.
    pub qd_r: Vec<f64>,
    /// Reference acceleration q̈_r (rad/s², `n_r`) for the trajectory feedforward.
    pub qdd_r: Vec<f64>,
    pub(crate) grav_prev: Vec<f64>,
    pub(crate) grav: Vec<f64>,
    pub(crate) robot_data: robot_urdf::Data,
    pub(crate) m_chol: Vec<f64>,
    pub(crate) m_ok: bool,
    pub(crate) valid_prev: bool,
    pub(crate) faulted: bool,
    // scratch
    pub(crate) m_xy: Vec<f64>,
    /// `E(μ)` (row-major, `n_x × n_y`) and the weights it was blended for
    /// (NaN: none yet).
    pub(crate) e_mu: Vec<f64>,
    pub(crate) e_mu_weights: Vec<f64>,
    pub(crate) m_xx: Vec<f64>,
    pub(crate) m_xu: Vec<f64>,
    pub(crate) m_ux: Vec<f64>,
    pub(crate) m_ur: Vec<f64>,
    pub(crate) m_uu: Vec<f64>,
    pub(crate) v_x: Vec<f64>,
    pub(crate) v_x2: Vec<f64>,
    pub(crate) v_y: Vec<f64>,
    pub(crate) v_u: Vec<f64>,
    pub(crate) w_mn: Vec<f64>,
}

impl RuntimeData {
    /// A workspace for `model`, at the zero state (call [`reset`] to start
    /// from another initial estimate).
    pub fn new(model: &RuntimeModel) -> RuntimeData {
        let (nx, ny, nu, nr) = (model.nx, model.ny, model.nu, model.nr);
        let mut d = RuntimeData {
            eval: ModelEval::new(&model.robot),
            z: vec![0.0; nx],
            x_hat: vec![0.0; nx],
            x_hat_prev: vec![0.0; nx],
            u_prev: vec![0.0; nu],
            u_model: vec![0.0; nu],
            w_hat: vec![0.0; nu],
            nle_hat: vec![0.0; nu],
            m_hat: vec![0.0; nu * nu],
            inputs: InputHistory::new(nu, model.delay),
            x_pred: vec![0.0; nx],
            x_aug: vec![0.0; model.k_cols],
            t_prev: f64::NAN,
            ringing: RingingDetector::new(model.ringing, &model.u_max),
            phi: vec![0.0; model.phi_poly.n_params()],
            mu: vec![0.0; model.n_vert],
            mu_prev: vec![0.0; model.n_vert],
            tau_f_hat: vec![0.0; nu],
            g_hat: vec![0.0; nu],
            psi: vec![1.0; model.n_psi()],
            nu_w: vec![0.0; model.n_shift],
            u_c: vec![0.0; nu],
            tau: vec![0.0; nu],
            flags: StepFlags::EMPTY,
            q_r_last: vec![0.0; nr],
            qd_r: vec![0.0; nr],
            qdd_r: vec![0.0; nr],
            grav_prev: vec![0.0; nu],
            grav: vec![0.0; nu],
            robot_data: robot_urdf::Data::new(&model.robot),
            m_chol: vec![0.0; nu * nu],
            m_ok: false,
            valid_prev: false,
            faulted: false,
            m_xy: vec![0.0; nx * ny],
            e_mu: vec![0.0; nx * ny],
            e_mu_weights: vec![f64::NAN; model.n_vert],
            m_xx: vec![0.0; nx * nx],
            m_xu: vec![0.0; nx * nu],
            m_ux: vec![0.0; nu * model.k_cols],
            m_ur: vec![0.0; nu * nr],
            m_uu: vec![0.0; nu * nu],
            v_x: vec![0.0; nx],
            v_x2: vec![0.0; nx],
            v_y: vec![0.0; ny],
            v_u: vec![0.0; nu],
            w_mn: vec![0.0; model.n_vert * model.n_shift],
        };
        let x0 = vec![0.0; nx];
        reset(model, &mut d, &x0);
        d
    }
}
