//! The simulated robot: the nonlinear Newton–Euler model of `robot-urdf`
//! (`q̈ = M⁻¹(τ + τ_F − n(q, q̇))`, gravity included), not the LPV model the
//! controllers were designed on.
//!
//! Each control period `Ts` the controller's
//! torque is held (ZOH) and the plant is integrated by classical RK4 with a
//! fixed step `h = Ts / n_sub`, `n_sub = ceil(plant_rate · Ts)` (≥ 1 kHz by
//! default). The exogenous force vector `F(t)` is evaluated at the start of
//! each sub-step and its joint torques `τ_F = Jᵀ(q) F` at the start of each
//! sub-step (held over the 1 ms sub-step; the error is O(h·q̇), far below the
//! other model errors). The joint position limits of the design's state box
//! are hard stops: after every sub-step a joint beyond a limit is put back on
//! it and its velocity into the stop is zeroed ([`lpv_runtime::StepFlags::HARD_STOP`]).
//!
//! A two-joint robot (the TIAGo head) is integrated with its dynamics in
//! closed form ([`robot_urdf::InnerLoopDynamics`]: the same dynamics to
//! rounding, about a sixth of the cost); any other size with
//! `robot_urdf::forward_dynamics`.
//!
//! A scenario's `[plant]` section adds friction, effort limits, a servo
//! loop and a loop delay (the `extra` module).

mod extra;
mod fifo;

pub(crate) use extra::build_plant;
pub(crate) use extra::PlantExtra;
pub(crate) use fifo::Fifo;

use crate::error::{Error, Result};
use crate::scenario::{ForcePoint, Scenario};
use lpv_linalg::ode::Rk4;
use nalgebra::Vector3;
use robot_urdf::{Data, InnerLoopDynamics, Model};

/// The simulated robot.
#[derive(Debug, Clone)]
pub(crate) struct Plant {
    model: Model,
    data: Data,
    /// The closed form of a two-joint model, else the general algorithms.
    dynamics: InnerLoopDynamics,
    n: usize,
    pub(crate) q: Vec<f64>,
    pub(crate) qd: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    body: usize,
    point: Vector3<f64>,
    down: [f64; 3],
    has_force: bool,
    pub(crate) tau_ext: Vec<f64>,
    /// The time and configuration `tau_ext` was computed at (NaN: never):
    /// the log at `t_k` and the first sub-step from `t_k` share them.
    tau_ext_at: (f64, Vec<f64>),
    tau_tot: Vec<f64>,
    /// The RK4 workspace and the state `[q; q̇]` it integrates.
    rk4: Rk4,
    x: Vec<f64>,
    /// The `[plant]` section's effects; `None`: the ideal plant.
    pub(crate) extra: Option<PlantExtra>,
}

impl Plant {
    pub(crate) fn new(
        model: &Model,
        scenario: &Scenario,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<Plant> {
        let n = model.nv();
        let g = model.gravity();
        let gn = g.norm();
        let down = if gn > 0.0 {
            [g[0] / gn, g[1] / gn, g[2] / gn]
        } else {
            [0.0, 0.0, -1.0]
        };
        let (body, point, has_force) = match &scenario.force {
            None => (n, Vector3::zeros(), false),
            Some(f) => {
                let (body, iso) = match &f.link {
                    None => (n, nalgebra::IsometryMatrix3::identity()),
                    Some(link) => model.link_placement(link).ok_or_else(|| Error::Scenario {
                        file: scenario.source.clone(),
                        key: "force.link".into(),
                        message: format!(
                            "no link `{link}` in the robot model (links: {})",
                            model.link_names().join(", ")
                        ),
                    })?,
                };
                let point = match f.point {
                    ForcePoint::Com => model.body_com(body)?,
                    ForcePoint::Point(p) => iso * nalgebra::Point3::new(p[0], p[1], p[2]).coords,
                };
                (body, point, true)
            }
        };
        let z = || vec![0.0; n];
        Ok(Plant {
            model: model.clone(),
            data: Data::new(model),
            dynamics: InnerLoopDynamics::for_model(model),
            n,
            q: scenario.initial_q.clone(),
            qd: scenario.initial_qd.clone(),
            lower: lower.to_vec(),
            upper: upper.to_vec(),
            body,
            point,
            down,
            has_force,
            tau_ext: z(),
            tau_ext_at: (f64::NAN, z()),
            tau_tot: z(),
            rk4: Rk4::new(2 * n),
            x: vec![0.0; 2 * n],
            extra: None,
        })
    }

    /// `τ_F = Jᵀ(q) F(t)` at the current configuration into `self.tau_ext`.
    pub(crate) fn force_torques(&mut self, scenario: &Scenario, t: f64) -> Result<()> {
        if !self.has_force {
            self.tau_ext.fill(0.0);
            return Ok(());
        }
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        if t.to_bits() == self.tau_ext_at.0.to_bits() && same(&self.q, &self.tau_ext_at.1) {
            return Ok(());
        }
        self.tau_ext_at.0 = t;
        self.tau_ext_at.1.copy_from_slice(&self.q);
        let f = scenario.force_vector(t, self.down);
        if f == [0.0; 3] {
            self.tau_ext.fill(0.0);
            return Ok(());
        }
        let fv = Vector3::new(f[0], f[1], f[2]);
        let te = robot_urdf::external_force_torques(
            &self.model,
            &mut self.data,
            &self.q,
            self.body,
            &self.point,
            &fv,
        )?;
        self.tau_ext.copy_from_slice(te.as_slice());
        Ok(())
    }

    /// Integrates one control period with torque `tau` held. Returns whether a
    /// hard stop was hit.
    pub(crate) fn advance(
        &mut self,
        scenario: &Scenario,
        tau: &[f64],
        t0: f64,
        ts: f64,
        n_sub: usize,
    ) -> Result<bool> {
        let n = self.n;
        let h = ts / n_sub as f64;
        let mut hit = false;
        if let Some(x) = &mut self.extra {
            x.applied_mean.fill(0.0);
            x.mismatch_mean.fill(0.0);
            x.clipped.fill(false);
        }
        for j in 0..n_sub {
            let t = t0 + j as f64 * h;
            self.force_torques(scenario, t)?;
            match &mut self.extra {
                None => {
                    for i in 0..n {
                        self.tau_tot[i] = tau[i] + self.tau_ext[i];
                    }
                }
                Some(x) => {
                    x.actuate(tau, &self.q, &self.qd, h);
                    for i in 0..n {
                        self.tau_tot[i] = x.act[i] + self.tau_ext[i];
                        x.applied_mean[i] += x.act[i] / n_sub as f64;
                    }
                    x.q0.copy_from_slice(&self.q);
                    x.qd0.copy_from_slice(&self.qd);
                }
            }
            // RK4 on x = [q; q̇] with the torque held.
            self.x[..n].copy_from_slice(&self.q);
            self.x[n..].copy_from_slice(&self.qd);
            let (model, data, tau_tot, extra) =
                (&self.model, &mut self.data, &self.tau_tot, &mut self.extra);
            let dynamics = &self.dynamics;
            self.rk4.step(&mut self.x, h, |xs, dx| {
                rhs((model, data, dynamics), tau_tot, extra, xs, dx)
            })?;
            self.q.copy_from_slice(&self.x[..n]);
            self.qd.copy_from_slice(&self.x[n..]);
            if self.extra.is_some() {
                self.coulomb_and_mismatch(h, n_sub)?;
            }
            for i in 0..n {
                if self.q[i] < self.lower[i] {
                    self.q[i] = self.lower[i];
                    self.qd[i] = self.qd[i].max(0.0);
                    hit = true;
                } else if self.q[i] > self.upper[i] {
                    self.q[i] = self.upper[i];
                    self.qd[i] = self.qd[i].min(0.0);
                    hit = true;
                }
            }
            if !self.q.iter().chain(&self.qd).all(|v| v.is_finite()) {
                return Err(lpv_runtime::Error::Numerical {
                    what: "plant integration".into(),
                    message: format!("the state became non-finite at t = {t:.4} s"),
                }
                .into());
            }
        }
        Ok(hit)
    }
}

/// The plant's `ẋ = [q̇; q̈]` at `x = [q; q̇]` with the joint torque `tau`
/// (plus the `[plant]` section's viscous damping `−b q̇`, if any), into `dx`.
fn rhs(
    (model, data, dynamics): (&Model, &mut Data, &InnerLoopDynamics),
    tau: &[f64],
    extra: &mut Option<PlantExtra>,
    x: &[f64],
    dx: &mut [f64],
) -> Result<()> {
    let n = tau.len();
    let (q, qd) = x.split_at(n);
    let tau: &[f64] = match extra {
        Some(x) if x.damping.iter().any(|b| *b != 0.0) => {
            for i in 0..n {
                x.tau_stage[i] = tau[i] - x.damping[i] * qd[i];
            }
            &x.tau_stage
        }
        _ => tau,
    };
    dx[..n].copy_from_slice(qd);
    dx[n..].copy_from_slice(
        dynamics
            .forward_dynamics(model, data, q, qd, tau)?
            .as_slice(),
    );
    Ok(())
}
