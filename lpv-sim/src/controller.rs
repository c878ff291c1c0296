//! The controller under test, one of [`ControllerKind`], built from the
//! design (and the gain set, for the kinds that need one), and its step.
//!
//! References: the PD baselines (`pd`, `pd-ac`, `pd-g`) differentiate the reference as
//! the servo does, `(q_r(k) − q_r(k−1))/Ts` (0 at k = 0); computed torque
//! takes `q̇_r`, `q̈_r` from the scenario
//! ([`Scenario::reference_derivatives_into`]: the spline's derivatives for a
//! CSV trajectory, central differences of the expressions otherwise).

use crate::error::Result;
use crate::options::ControllerKind;
use crate::scenario::Scenario;
use crate::trace::RowWriter;
use crate::Setup;
use lpv_model::Design;
use lpv_runtime::baselines::{
    computed_torque_reset, computed_torque_step, ekf_reset, ekf_step, min_diagonal_inertia,
    output_matrix, pd_gravity_step, predict_disturbance, saturate, ComputedTorqueData,
    ComputedTorqueModel, DisturbancePrediction, DisturbancePredictionData, EkfData, EkfModel,
    EkfTuning, PdGains, PdGravityData, PdGravityModel,
};
use lpv_runtime::{self as runtime, ControlLaw, RuntimeData, RuntimeModel, StepFlags};

/// The controller under test, with its own state (one per run, so the
/// size difference of the variants does not matter).
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)]
pub(crate) enum Ctl {
    Lpv {
        m: RuntimeModel,
        d: RuntimeData,
    },
    PdAc {
        m: RuntimeModel,
        d: RuntimeData,
        pd: PdGains,
        /// τ̂_F predicted over the loop delay for the compensation
        /// (the hold without delay), its state and its output.
        pred: DisturbancePrediction,
        pred_data: DisturbancePredictionData,
        tau_f_pred: Vec<f64>,
    },
    Pd {
        pd: PdGains,
        tau: Vec<f64>,
        flags: StepFlags,
    },
    Ekf {
        m: RuntimeModel,
        d: RuntimeData,
        em: EkfModel,
        ed: EkfData,
    },
    PdG {
        m: PdGravityModel,
        d: PdGravityData,
    },
    Ct {
        m: ComputedTorqueModel,
        d: ComputedTorqueData,
    },
}

/// What one control step reads.
pub(crate) struct StepInput<'a> {
    /// The scenario (for the reference's derivatives).
    pub(crate) scenario: &'a Scenario,
    /// The control instant `t_k`, s.
    pub(crate) t: f64,
    /// The control period Ts, s.
    pub(crate) ts: f64,
    /// The reference `q_r(t_k)` and its backward difference, rad, rad/s.
    pub(crate) q_r: &'a [f64],
    pub(crate) qd_r: &'a [f64],
    /// The measured outputs `y(k)`.
    pub(crate) y: &'a [f64],
    /// The noisy state `[q̇; q]` (what the PD baselines read).
    pub(crate) x_meas: &'a [f64],
    /// Whether the plant's servo runs the PD (`[plant.servo]`).
    pub(crate) servo_on: bool,
}

/// The buffers of the control step, allocated once per run.
#[derive(Debug, Clone)]
pub(crate) struct StepScratch {
    /// The commanded torque of the step, N·m.
    pub(crate) tau_cmd: Vec<f64>,
    pd_out: Vec<f64>,
    ff_prev: Vec<f64>,
    ff_next: Vec<f64>,
    ff_qd: Vec<f64>,
    ff_qdd: Vec<f64>,
    ct_q: Vec<f64>,
    ct_qd: Vec<f64>,
    ct_qdd: Vec<f64>,
}

impl StepScratch {
    /// Buffers for `n` joints.
    pub(crate) fn new(n: usize) -> StepScratch {
        let z = || vec![0.0; n];
        StepScratch {
            tau_cmd: z(),
            pd_out: z(),
            ff_prev: z(),
            ff_next: z(),
            ff_qd: z(),
            ff_qdd: z(),
            ct_q: z(),
            ct_qd: z(),
            ct_qdd: z(),
        }
    }
}

impl Ctl {
    /// The sizes the trace needs and the output matrix: `(n_ν, n_μ, C, ny)`
    /// (`C` row-major `ny × 2n`).
    pub(crate) fn outputs(&self, design: &Design) -> (usize, usize, Vec<f64>, usize) {
        match self {
            Ctl::Lpv { m, .. } | Ctl::PdAc { m, .. } | Ctl::Ekf { m, .. } => {
                (m.n_nu(), m.n_vert, m.c().to_vec(), m.ny)
            }
            Ctl::Pd { .. } | Ctl::PdG { .. } | Ctl::Ct { .. } => {
                (0, 0, output_matrix(design), design.model.measured.len())
            }
        }
    }

    /// Resets the controller's state to the initial estimate `x̂(0)`.
    pub(crate) fn reset(&mut self, x_hat0: &[f64]) {
        match self {
            Ctl::Lpv { m, d } => runtime::reset(m, d, x_hat0),
            Ctl::PdAc {
                m, d, pred_data, ..
            } => {
                runtime::reset(m, d, x_hat0);
                pred_data.reset();
            }
            Ctl::Ekf { m, d, em, ed } => {
                runtime::reset(m, d, x_hat0);
                ekf_reset(em, ed, x_hat0);
            }
            Ctl::Ct { m, d } => computed_torque_reset(m, d, x_hat0),
            Ctl::Pd { .. } | Ctl::PdG { .. } => {}
        }
    }

    /// One control step: the torque into `s.tau_cmd`; returns the step's flags.
    pub(crate) fn step(&mut self, inp: &StepInput<'_>, s: &mut StepScratch) -> StepFlags {
        let StepInput {
            scenario,
            t,
            ts,
            q_r,
            qd_r,
            y,
            x_meas,
            servo_on,
        } = *inp;
        let n = q_r.len();
        let nx = 2 * n;
        let tau_cmd = &mut s.tau_cmd;
        match self {
            Ctl::Lpv { m, d } => {
                if m.has_trajectory_feedforward() {
                    // The trajectory feedforward's q̇_r, q̈_r: central
                    // differences of the (known in advance) reference.
                    scenario.reference_into(t - ts, &mut s.ff_prev);
                    scenario.reference_into(t + ts, &mut s.ff_next);
                    for i in 0..n {
                        s.ff_qd[i] = (s.ff_next[i] - s.ff_prev[i]) / (2.0 * ts);
                        s.ff_qdd[i] = (s.ff_next[i] - 2.0 * q_r[i] + s.ff_prev[i]) / (ts * ts);
                    }
                    runtime::set_reference_derivatives(m, d, &s.ff_qd, &s.ff_qdd);
                }
                runtime::step(m, d, y, q_r);
                tau_cmd.copy_from_slice(&d.tau);
                d.flags
            }
            Ctl::PdAc {
                m,
                d,
                pd,
                pred,
                pred_data,
                tau_f_pred,
            } => {
                runtime::estimate(m, d, y);
                if servo_on {
                    // The PD runs in the servo: the controller adds the
                    // compensation only, and knows only that.
                    s.pd_out.fill(0.0);
                } else {
                    pd.law(q_r, qd_r, &x_meas[n..], &x_meas[..n], &mut s.pd_out);
                }
                d.u_c.copy_from_slice(&s.pd_out);
                runtime::update_shifting_weights(m, d);
                if pred.is_hold() {
                    runtime::compensate_and_saturate_torque(m, d);
                } else {
                    // Eq. (27) with τ̂_F predicted over the delay; the
                    // observers and the log keep the estimate itself.
                    predict_disturbance(pred, pred_data, &d.tau_f_hat, tau_f_pred);
                    std::mem::swap(&mut d.tau_f_hat, tau_f_pred);
                    runtime::compensate_and_saturate_torque(m, d);
                    std::mem::swap(&mut d.tau_f_hat, tau_f_pred);
                }
                runtime::propagate(m, d, y);
                tau_cmd.copy_from_slice(&d.tau);
                d.flags
            }
            Ctl::Pd { pd, tau, flags } => {
                flags.clear();
                if servo_on {
                    tau.fill(0.0);
                } else {
                    pd.law(q_r, qd_r, &x_meas[n..], &x_meas[..n], tau);
                }
                saturate(tau, &pd.u_max, flags);
                tau_cmd.copy_from_slice(tau);
                *flags
            }
            Ctl::PdG { m, d } => {
                pd_gravity_step(m, d, q_r, qd_r, &x_meas[n..], &x_meas[..n]);
                tau_cmd.copy_from_slice(&d.tau);
                d.flags
            }
            Ctl::Ct { m, d } => {
                scenario.reference_derivatives_into(t, &mut s.ct_q, &mut s.ct_qd, &mut s.ct_qdd);
                computed_torque_step(m, d, y, &s.ct_q, &s.ct_qd, &s.ct_qdd);
                tau_cmd.copy_from_slice(&d.tau);
                d.flags
            }
            Ctl::Ekf { m, d, em, ed } => {
                let good = ekf_step(em, ed, y, &d.u_prev);
                let bad_y = !y.iter().all(|v| v.is_finite());
                let (xs, tf) = ed.xi.split_at(nx);
                runtime::set_estimate(m, d, xs, tf, bad_y || !good);
                runtime::shifting_law(m, d, q_r);
                runtime::record_input(m, d);
                tau_cmd.copy_from_slice(&d.tau);
                d.flags
            }
        }
    }

    /// The controller's columns of a trace row, from `q_hat*` to `mu*`:
    /// its estimates (NaN where it has none), the true `τ_F` of the plant
    /// (`tau_ext`), the torque it commanded and its internal signals.
    pub(crate) fn log(
        &self,
        w: &mut RowWriter<'_>,
        tau_ext: &[f64],
        tau_cmd: &[f64],
        n_nu: usize,
        n_mu: usize,
    ) {
        let n = tau_cmd.len();
        match self {
            Ctl::Lpv { d, .. } | Ctl::PdAc { d, .. } | Ctl::Ekf { d, .. } => {
                w.put(&d.x_hat[n..]);
                w.put(&d.x_hat[..n]);
                w.put(tau_ext);
                w.put(&d.tau_f_hat);
                w.put(&d.g_hat);
                w.put(tau_cmd);
                w.put(&d.u_c);
                w.put(&d.psi);
                w.put(&d.nu_w);
                w.put(&d.mu);
            }
            Ctl::Pd { .. } => {
                w.skip(2 * n);
                w.put(tau_ext);
                w.skip(2 * n);
                w.put(tau_cmd);
                w.put(tau_cmd);
                w.skip(n + n_nu + n_mu);
            }
            Ctl::PdG { d, .. } => {
                // ĝ is the gravity effect −G(q) (the runtime's convention);
                // u_c the PD part.
                w.skip(2 * n);
                w.put(tau_ext);
                w.skip(n);
                w.put_map(&d.gravity[..n], |g| -g);
                w.put(tau_cmd);
                w.put(&d.u_pd);
                w.skip(n + n_nu + n_mu);
            }
            Ctl::Ct { d, .. } => {
                // The positions and velocities it used (velocity filtered
                // where not measured) as its estimates.
                w.put(&d.q);
                w.put(&d.qd);
                w.put(tau_ext);
                w.skip(2 * n);
                w.put(tau_cmd);
                w.put(tau_cmd);
                w.skip(n + n_nu + n_mu);
            }
        }
    }
}

pub(crate) fn build_controller(
    design: &Design,
    setup: Option<Setup<'_>>,
    kind: ControllerKind,
    pd_ac_prediction: Option<DisturbancePrediction>,
) -> Result<Ctl> {
    let law = match kind {
        ControllerKind::Fast => ControlLaw::Static("fast".into()),
        ControllerKind::Slow => ControlLaw::Static("slow".into()),
        _ => ControlLaw::Shifting,
    };
    // The runtime of the gain set, for the kinds that need one.
    let runtime = || -> Result<(RuntimeModel, RuntimeData)> {
        let setup = setup.ok_or_else(|| lpv_runtime::Error::Invalid {
            what: "controller".into(),
            message: format!("`{}` needs a gain set and the LPV model", kind.name()),
        })?;
        let m = RuntimeModel::from_lpv(setup.gains, setup.lpv, law.clone())?;
        let d = RuntimeData::new(&m);
        Ok((m, d))
    };
    Ok(match kind {
        ControllerKind::Complete | ControllerKind::Fast | ControllerKind::Slow => {
            let (m, d) = runtime()?;
            Ctl::Lpv { m, d }
        }
        ControllerKind::PdAc => {
            let (m, d) = runtime()?;
            // The servo PD for the runtime's loop delay (its derivative gain
            // capped for the delay's phase; unchanged without delay).
            let pd = PdGains::from_design(design)?;
            let pd = if m.delay == 0 {
                pd
            } else {
                let m_min = min_diagonal_inertia(
                    &design.robot.model,
                    &design.model.q_min,
                    &design.model.q_max,
                )?;
                pd.for_delay(m.delay, m.ts, &m_min)?
            };
            // τ̂_F predicted over the delay (the hold without delay).
            let pred = match pd_ac_prediction {
                Some(p) => DisturbancePrediction {
                    delay: m.delay,
                    ..p
                },
                None => DisturbancePrediction::for_delay(m.delay),
            };
            let n = m.nu;
            Ctl::PdAc {
                m,
                d,
                pd,
                pred,
                pred_data: DisturbancePredictionData::new(n),
                tau_f_pred: vec![0.0; n],
            }
        }
        ControllerKind::Pd => {
            let pd = PdGains::from_design(design)?;
            let n = pd.kp.len();
            Ctl::Pd {
                pd,
                tau: vec![0.0; n],
                flags: StepFlags::EMPTY,
            }
        }
        ControllerKind::PdG => {
            let m = PdGravityModel::from_design(design)?;
            let d = PdGravityData::new(&m);
            Ctl::PdG { m, d }
        }
        ControllerKind::ComputedTorque => {
            let m = ComputedTorqueModel::from_design(design)?;
            let d = ComputedTorqueData::new(&m);
            Ctl::Ct { m, d }
        }
        ControllerKind::Ekf => {
            let (m, d) = runtime()?;
            if !m.input.is_torque() {
                return Err(lpv_runtime::Error::Invalid {
                    what: "controller".into(),
                    message: format!(
                        "the EKF variation works on the torque model; this gain set's input is `{}` (use complete, pd-ac, fast, slow, pd, pd-g or computed-torque)",
                        m.input.name()
                    ),
                }.into());
            }
            let tuning = EkfTuning::from_design(design)?;
            let em = EkfModel::new(&design.robot.model, m.c(), m.ny, m.ts, &tuning)?;
            let ed = EkfData::new(&em);
            Ctl::Ekf { m, d, em, ed }
        }
    })
}
