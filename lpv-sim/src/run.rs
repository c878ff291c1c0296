//! One closed-loop run: sensors → controller → trace row → plant, once per
//! control period, then the metrics.

use crate::controller::{build_controller, StepInput, StepScratch};
use crate::error::Result;
use crate::metrics::{compute_metrics, Estimates};
use crate::options::{ControllerKind, SimOptions};
use crate::plant::{build_plant, Fifo, Plant};
use crate::scenario::Scenario;
use crate::sensors::Sensors;
use crate::trace::{Columns, RowWriter, Trace};
use crate::{Setup, SimResult};
use lpv_model::Design;
use lpv_runtime::StepFlags;

/// Runs `scenario` with `kind` on `design` (and `setup`'s gain set for the
/// kinds that need one).
pub(crate) fn run(
    design: &Design,
    setup: Option<Setup<'_>>,
    scenario: &Scenario,
    kind: ControllerKind,
    opt: &SimOptions,
) -> Result<SimResult> {
    let robot = &design.robot.model;
    let n = robot.nv();
    if scenario.n_joints() != n {
        return Err(lpv_runtime::Error::Dimension {
            what: format!("joints of scenario `{}`", scenario.source),
            expected: n,
            got: scenario.n_joints(),
        }
        .into());
    }
    let nx = 2 * n;
    let ts = setup.map_or(design.model.ts, |s| s.lpv.ts);
    if !(opt.plant_rate_hz.is_finite() && opt.plant_rate_hz > 0.0) {
        return Err(lpv_runtime::Error::Invalid {
            what: "plant rate".into(),
            message: format!("{} Hz", opt.plant_rate_hz),
        }
        .into());
    }
    let n_sub = ((opt.plant_rate_hz * ts) - 1e-9).ceil().max(1.0) as usize;
    let duration = opt.duration.unwrap_or(scenario.duration);
    let steps = (duration / ts + 1e-9).floor() as usize;
    let sigma_p = scenario.sigma_position.unwrap_or(design.observer.sigma_p) * opt.noise_scale;
    let sigma_v = scenario.sigma_velocity.unwrap_or(design.observer.sigma_v) * opt.noise_scale;

    // Controller.
    let mut ctl = build_controller(design, setup, kind, opt.pd_ac_prediction)?;
    let (n_nu, n_mu, c, ny) = ctl.outputs(design);
    let x_true0: Vec<f64> = scenario
        .initial_qd
        .iter()
        .chain(&scenario.initial_q)
        .copied()
        .collect();
    let x_hat0 = match &opt.initial_estimate {
        Some(x) if x.len() == nx => x.clone(),
        Some(x) => {
            return Err(lpv_runtime::Error::Dimension {
                what: "initial estimate".into(),
                expected: nx,
                got: x.len(),
            }
            .into())
        }
        None => x_true0.clone(),
    };
    ctl.reset(&x_hat0);

    let servo_kind = matches!(kind, ControllerKind::Pd | ControllerKind::PdAc);
    let (mut plant, delay) = match &scenario.plant {
        None => (
            Plant::new(robot, scenario, &design.model.q_min, &design.model.q_max)?,
            0,
        ),
        Some(spec) => build_plant(design, scenario, spec, ts, n_sub, servo_kind)?,
    };
    // The scenario's `[plant] delay` plus the run's extra periods.
    let delay = delay + opt.plant_delay;
    let servo_on = plant.extra.as_ref().is_some_and(|x| x.servo.is_some());
    let mut fifo_tau = Fifo::new(delay, &vec![0.0; n]);
    let mut fifo_ref = Fifo::new(delay, &plant.q.clone());
    let mut fifo_vref = Fifo::new(delay, &vec![0.0; n]);
    let mut tau_plant = vec![0.0; n];
    let mut sensors = Sensors::new(opt.seed, (sigma_p, sigma_v), c, n, ny);
    let cols = Columns::new(n, n_nu, n_mu, ny, plant.extra.is_some());
    let extra_col = cols.index("tau_applied1");
    let nc = cols.names.len();
    let mut values = Vec::with_capacity(steps * nc);
    let mut row = vec![f64::NAN; nc];
    let (mut q_r, mut q_r_prev, mut qd_r) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    scenario.reference_into(0.0, &mut q_r_prev);
    let mut hard_prev = false;
    let mut scratch = StepScratch::new(n);
    for k in 0..steps {
        let t = k as f64 * ts;
        sensors.read(&plant.q, &plant.qd, &opt.faults, t);
        scenario.reference_into(t, &mut q_r);
        for i in 0..n {
            qd_r[i] = if k == 0 {
                0.0
            } else {
                (q_r[i] - q_r_prev[i]) / ts
            };
        }
        // Control.
        let input = StepInput {
            scenario,
            t,
            ts,
            q_r: &q_r,
            qd_r: &qd_r,
            y: &sensors.y,
            x_meas: &sensors.x_meas,
            servo_on,
        };
        let flags = ctl.step(&input, &mut scratch);
        let tau_cmd = &scratch.tau_cmd;
        // Ground truth τ_F at t_k.
        plant.force_torques(scenario, t)?;
        // Log.
        row.fill(f64::NAN);
        row[0] = t;
        let mut w = RowWriter::new(&mut row, 1);
        w.put(&q_r);
        w.put(&plant.q);
        w.put(&plant.qd);
        ctl.log(&mut w, &plant.tau_ext, tau_cmd, n_nu, n_mu);
        let mut fl = flags;
        if hard_prev {
            fl.insert(StepFlags::HARD_STOP);
        }
        w.put_flags(fl, n);
        w.put(&sensors.y);
        if let (Some(c0), Some(x)) = (extra_col, &plant.extra) {
            // The mismatch of the period ending at t_k (0 at k = 0).
            row[c0 + n..c0 + 2 * n].copy_from_slice(&x.mismatch_mean);
        }
        values.extend_from_slice(&row);
        // Plant: the torque (and the servo's reference) of d periods ago.
        fifo_tau.push(tau_cmd, &mut tau_plant);
        if let Some(sv) = plant.extra.as_mut().and_then(|x| x.servo.as_mut()) {
            fifo_ref.push(&q_r, &mut sv.q_r);
            fifo_vref.push(&qd_r, &mut sv.qd_r);
        }
        hard_prev = plant.advance(scenario, &tau_plant, t, ts, n_sub)?;
        if let (Some(c0), Some(x)) = (extra_col, &plant.extra) {
            let r0 = k * nc;
            values[r0 + c0..r0 + c0 + n].copy_from_slice(&x.applied_mean);
            for i in 0..n {
                values[r0 + c0 + 2 * n + i] = f64::from(u8::from(x.clipped[i]));
            }
        }
        q_r_prev.copy_from_slice(&q_r);
    }
    let trace = Trace {
        columns: cols,
        values,
        rows: steps,
    };
    let estimates = match kind {
        ControllerKind::Pd | ControllerKind::PdG => Estimates::None,
        ControllerKind::ComputedTorque => Estimates::Velocities,
        _ => Estimates::All,
    };
    let metrics = compute_metrics(&trace, n, &sensors.c, ny, ts, estimates);
    Ok(SimResult { trace, metrics })
}
