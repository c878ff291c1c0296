//! The comparison controllers: the paper's (Sec. 6.2) servo's
//! joint-independent PD and the EKF that replaces the RUIO in the "EKF
//! variation", and the two baselines arm users compare against, the PD with
//! gravity compensation (`pd-g`) and computed torque (`computed-torque`).
//! (PD with active compensation and the static fast/slow controllers are
//! assembled from these and [`crate`] (the runtime) by `lpv_sim`.)
//!
//! All of them follow the Pinocchio split of [`crate`] (the runtime): a constant
//! model, a workspace built once, and free functions that allocate nothing.
//!
//! - the servo PD ([`PdGains`]), `pd-g` ([`PdGravityModel`]),
//!   the saturation of Eq. (29) ([`saturate`]) and [`pd_sampled_loop_radius`];
//! - computed torque ([`ComputedTorqueModel`]);
//! - the EKF variation of Sec. 6.2.2 ([`EkfModel`]);
//! - PD + AC's prediction of τ̂_F over a loop delay ([`DisturbancePrediction`]).

mod computed_torque;
mod ekf;
mod pd;
mod pd_ac;

#[cfg(feature = "design")]
pub use computed_torque::output_matrix;
pub use computed_torque::{
    computed_torque_reset, computed_torque_step, ComputedTorqueData, ComputedTorqueGains,
    ComputedTorqueModel,
};
pub use ekf::{ekf_reset, ekf_step, EkfData, EkfModel, EkfTuning};
pub use pd::{
    min_diagonal_inertia, mx64_scales, pd_gravity_step, pd_sampled_loop_radius, saturate, PdGains,
    PdGravityData, PdGravityModel, DELAY_PHASE_BUDGET_DEG, MX64_TICKS_PER_REV, MX_PWM_FULL_SCALE,
};
pub use pd_ac::{
    disturbance_loop_radius, predict_disturbance, prediction_gain, DisturbancePrediction,
    DisturbancePredictionData, PREDICTION_INERTIA_RANGE, PREDICTION_RADIUS_MAX, PREDICTION_SPAN,
};
