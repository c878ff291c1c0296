//! The a-posteriori nonlinear check of a gain set (issue 13: "the
//! certificate must say what it covers").
//!
//! The LMI certificate covers the polytopic LPV model over its box. This
//! check looks at what the robot runs: the coupled *sampled* closed loop of
//! the nonlinear URDF plant (integrated over each period Ts by RK4 with the
//! torque held, as a ZOH) and the complete runtime step of
//! [`lpv_runtime`] (RUIO, disturbance observer, shifting law,
//! compensation, saturation). Its state is
//! `ξ = [x (plant), z (RUIO), x̂(k−1), u(k−1), …, u(k−1−d), τ(k−1), …, τ(k−p)]`
//! (`3 n_x + (d + 1) n_u + p n_u` entries): the runtime's `d + 1` model
//! inputs in flight for a design delay of `d` periods
//! ([`lpv_runtime::delay::InputHistory`]; `u(k−1−d)` is the input of
//! Eq. (13)), and the `p` torques on their way to a plant with `p` periods
//! of input delay, which receives `τ(k−p)` over period `k`
//! ([`CheckOptions::plant_delay`]; by default `p = d`, the loop the design
//! assumes; without delay `ξ = [x, z, x̂(k−1), u(k−1)]`). The one-period map
//! `ξ(k+1) = F(ξ(k))` is linearised by central differences about sampled
//! states of the design's box, and the spectral radius of each Jacobian is
//! recorded:
//!
//! - **equilibria**: `q` sampled in the box, `q̇ = 0`, reference `q_r = q`,
//!   estimator consistent (`x̂ = x`, `z = x + E C x`, every input in flight
//!   the one that holds the pose); a spectral radius below 1 means the nonlinear sampled
//!   loop is locally asymptotically stable at that pose;
//! - **moving states**: `(q, q̇)` sampled in the box, reference `q_r = q`;
//!   the spectral radius is the local growth of perturbations over one
//!   period along the motion: an indicator, not a proof.
//!
//! No external force, no sensor noise. The check is deterministic (seeded).

use crate::linalg::spectral_radius;
use lpv_model::{Design, LpvModel};
use lpv_runtime::error::{Error, Result};
use lpv_runtime::gains::{GainSet, InputScheme, NonlinearCheck, NonlinearSample};
use lpv_runtime::{self as runtime, ControlLaw, RuntimeData, RuntimeModel};
use nalgebra::DMatrix;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How many states the check samples, and how it integrates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckOptions {
    /// Equilibria (the box centre first, then random poses).
    pub equilibria: usize,
    /// Moving states (random `(q, q̇)` in the box).
    pub moving: usize,
    /// RK4 substeps per period.
    pub substeps: usize,
    /// Seed of the sampled states.
    pub seed: u64,
    /// Periods of input delay of the plant the loop is closed with: `None`
    /// the design's (`plant.delay_periods` of the gain set, what
    /// `lpvkit synth` records), `Some(p)` another, e.g. a delay-free design
    /// against one period.
    pub plant_delay: Option<usize>,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            equilibria: 8,
            moving: 8,
            substeps: 10,
            seed: 13,
            plant_delay: None,
        }
    }
}

/// The loop of one gain set on one plant: runtime model and workspace, the
/// plant's model and workspace.
struct Loop<'a> {
    m: RuntimeModel,
    d: RuntimeData,
    robot: &'a robot_urdf::Model,
    rd: robot_urdf::Data,
    substeps: usize,
    n: usize,
    /// The runtime's delay `d` (model inputs in flight: `d + 1`).
    delay: usize,
    /// The plant's delay `p` (torques in flight).
    plant_delay: usize,
}

impl Loop<'_> {
    fn nxi(&self) -> usize {
        3 * 2 * self.n + self.n * (self.delay + 1 + self.plant_delay)
    }

    fn plant_rhs(&mut self, x: &[f64], tau: &[f64], out: &mut [f64]) -> Result<()> {
        let n = self.n;
        let (qd, q) = x.split_at(n);
        let a = robot_urdf::forward_dynamics(self.robot, &mut self.rd, q, qd, tau, None)?;
        out[..n].copy_from_slice(a.as_slice());
        out[n..].copy_from_slice(qd);
        Ok(())
    }

    /// One period of the closed loop: `ξ → F(ξ)` with reference `q_r`.
    fn map(&mut self, xi: &[f64], q_r: &[f64], out: &mut [f64]) -> Result<()> {
        let n = self.n;
        let nx = 2 * n;
        let (x, rest) = xi.split_at(nx);
        let (z, rest) = rest.split_at(nx);
        let (xh, rest) = rest.split_at(nx);
        let (hist, in_flight) = rest.split_at(n * (self.delay + 1));
        // u(k−1−d), the oldest model input, is the one Eq. (13) sees.
        runtime::set_loop_state(&self.m, &mut self.d, z, xh, &hist[self.delay * n..]);
        if self.delay > 0 {
            self.d.inputs.clear();
            for u in hist.chunks(n).rev() {
                self.d.inputs.push(u);
            }
        }
        let ny = self.m.ny;
        let c = self.m.c();
        let y: Vec<f64> = (0..ny)
            .map(|r| (0..nx).map(|j| c[r * nx + j] * x[j]).sum())
            .collect();
        let tau = runtime::step(&self.m, &mut self.d, &y, q_r).to_vec();
        // The plant receives τ(k − p) over this period.
        let p = self.plant_delay;
        let applied = if p == 0 {
            tau.clone()
        } else {
            in_flight[(p - 1) * n..].to_vec()
        };
        // RK4 of the plant with τ held over Ts.
        let h = self.m.ts / self.substeps as f64;
        let mut s = x.to_vec();
        let mut rk4 = lpv_linalg::ode::Rk4::new(nx);
        for _ in 0..self.substeps {
            rk4.step(&mut s, h, |xs, dx| self.plant_rhs(xs, &applied, dx))?;
        }
        out[..nx].copy_from_slice(&s);
        out[nx..2 * nx].copy_from_slice(&self.d.z);
        out[2 * nx..3 * nx].copy_from_slice(&self.d.x_hat_prev);
        let h0 = 3 * nx;
        if self.delay == 0 {
            out[h0..h0 + n].copy_from_slice(&self.d.u_prev);
        } else {
            for j in 0..=self.delay {
                out[h0 + j * n..h0 + (j + 1) * n].copy_from_slice(self.d.inputs.ago(j + 1));
            }
        }
        let t0 = h0 + n * (self.delay + 1);
        if p > 0 {
            out[t0..t0 + n].copy_from_slice(&tau);
            out[t0 + n..].copy_from_slice(&in_flight[..(p - 1) * n]);
        }
        Ok(())
    }

    /// The consistent loop state at plant state `x`: `x̂ = x`,
    /// `z = x + E(μ(x)) C x`, every model input in flight the one that holds
    /// the pose (torque input: `G(q)`; normalised: 0), and every torque in
    /// flight `G(q)`.
    fn consistent(&mut self, x: &[f64]) -> Vec<f64> {
        let n = self.n;
        runtime::reset(&self.m, &mut self.d, x);
        let mut xi = Vec::with_capacity(self.nxi());
        xi.extend_from_slice(x);
        xi.extend_from_slice(&self.d.z);
        xi.extend_from_slice(x);
        for _ in 0..=self.delay {
            match self.m.input {
                InputScheme::Torque => {
                    for g in &self.d.g_hat {
                        xi.push(-g);
                    }
                }
                InputScheme::InertiaNormalised => xi.extend(std::iter::repeat_n(0.0, n)),
            }
        }
        for _ in 0..self.plant_delay {
            for g in &self.d.g_hat {
                xi.push(-g);
            }
        }
        debug_assert_eq!(xi.len(), self.nxi());
        xi
    }

    /// Central-difference Jacobian of the one-period map at `xi`.
    fn jacobian(&mut self, xi: &[f64], q_r: &[f64]) -> Result<DMatrix<f64>> {
        let m = xi.len();
        let mut jac = DMatrix::zeros(m, m);
        let (mut fp, mut fm) = (vec![0.0; m], vec![0.0; m]);
        let mut p = xi.to_vec();
        for j in 0..m {
            let h = 1e-6 * (1.0 + xi[j].abs());
            p[j] = xi[j] + h;
            self.map(&p, q_r, &mut fp)?;
            p[j] = xi[j] - h;
            self.map(&p, q_r, &mut fm)?;
            p[j] = xi[j];
            for i in 0..m {
                jac[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        Ok(jac)
    }
}

/// Runs the check of `gains` (law `law`) on the design's URDF model over the
/// LPV model's state box, with the plant delayed by
/// [`CheckOptions::plant_delay`] periods (default: the design's delay).
pub fn nonlinear_check(
    design: &Design,
    lpv: &LpvModel,
    gains: &GainSet,
    law: ControlLaw,
    opts: &CheckOptions,
) -> Result<NonlinearCheck> {
    let m = RuntimeModel::new(gains, lpv.scheduler(), law)?;
    let d = RuntimeData::new(&m);
    let delay = m.delay;
    let plant_delay = opts.plant_delay.unwrap_or(delay);
    let robot = &design.robot.model;
    let n = robot.nv();
    if n != m.n_joints {
        return Err(Error::Dimension {
            what: "joints (design vs gain set)".into(),
            expected: n,
            got: m.n_joints,
        });
    }
    let mut lp = Loop {
        m,
        d,
        robot,
        rd: robot_urdf::Data::new(robot),
        substeps: opts.substeps.max(1),
        n,
        delay,
        plant_delay,
    };
    let (lo, hi) = (&lpv.state_min, &lpv.state_max);
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut uniform = |a: f64, b: f64| -> f64 {
        let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        a + u * (b - a)
    };
    let mut samples: Vec<NonlinearSample> = Vec::new();
    for k in 0..opts.equilibria + opts.moving {
        let equilibrium = k < opts.equilibria;
        let mut x = vec![0.0; 2 * n];
        for j in 0..2 * n {
            x[j] = if k == 0 {
                0.5 * (lo[j] + hi[j])
            } else {
                uniform(lo[j], hi[j])
            };
        }
        if equilibrium {
            x[..n].fill(0.0);
        }
        let q_r = x[n..].to_vec();
        let xi = lp.consistent(&x);
        let jac = lp.jacobian(&xi, &q_r)?;
        let rho = spectral_radius(&jac);
        if !rho.is_finite() {
            return Err(Error::Numerical {
                what: "nonlinear check".into(),
                message: format!("the one-period Jacobian at x = {x:?} is not finite"),
            });
        }
        samples.push(NonlinearSample {
            state: x,
            equilibrium,
            spectral_radius: rho,
        });
    }
    let max_of = |eq: bool| {
        samples
            .iter()
            .filter(|s| s.equilibrium == eq)
            .map(|s| s.spectral_radius)
            .fold(0.0, f64::max)
    };
    let worst = samples
        .iter()
        .max_by(|a, b| a.spectral_radius.total_cmp(&b.spectral_radius))
        .cloned()
        .ok_or_else(|| Error::Invalid {
            what: "nonlinear check".into(),
            message: "no sample (equilibria = moving = 0)".into(),
        })?;
    let fails: Vec<NonlinearSample> = samples
        .iter()
        .filter(|s| s.spectral_radius >= 1.0)
        .cloned()
        .collect();
    let ok = samples
        .iter()
        .filter(|s| s.equilibrium)
        .all(|s| s.spectral_radius < 1.0);
    Ok(NonlinearCheck {
        samples: samples.len(),
        max_spectral_radius_equilibria: max_of(true),
        max_spectral_radius_moving: max_of(false),
        worst,
        n_failures: fails.len(),
        failures: fails.into_iter().take(10).collect(),
        seed: opts.seed,
        ok,
    })
}
