//! The closed-loop simulator: the controllers of Sec. 6.2 against the
//! nonlinear robot dynamics, on the scenarios of Appendix D.
//!
//! # Plant
//! The plant is the nonlinear Newton–Euler model of `robot-urdf`
//! (`q̈ = M⁻¹(τ + τ_F − n(q, q̇))`, gravity included) — not the LPV model the
//! controllers were designed on. Each control period `Ts` the controller's
//! torque is held (ZOH) and the plant is integrated by classical RK4 with a
//! fixed step `h = Ts / n_sub`, `n_sub = ceil(plant_rate · Ts)` (≥ 1 kHz by
//! default). The exogenous force vector `F(t)` is evaluated at the start of
//! each sub-step and its joint torques `τ_F = Jᵀ(q) F` at the start of each
//! sub-step (held over the 1 ms sub-step; the error is O(h·q̇), far below the
//! other model errors). The joint position limits of the design's state box
//! are hard stops: after every sub-step a joint beyond a limit is put back on
//! it and its velocity into the stop is zeroed ([`StepFlags::HARD_STOP`]).
//!
//! # Sensors
//! At every control instant each state gets its own Gaussian sensor noise
//! (σ_v on velocities, σ_p on positions; the design's `[observer]` values,
//! or the scenario's `[noise]`), drawn from a ChaCha8 generator seeded with
//! the run's seed (Box–Muller, so the stream does not depend on a
//! distribution crate's algorithm): same seed, bit-identical run. The
//! observers see only `y = C x_meas`; the servo PD sees its own joint's noisy
//! position and velocity. The ground truth is logged beside the estimates.
//!
//! # Trace
//! One row per control instant `t_k = k·Ts`, written before the plant moves
//! on: `t`, `q_ref*`, the true `q*`, `qd*`, the estimates `q_hat*`, `qd_hat*`,
//! the true `tau_f*` (`Jᵀ(q(t_k)) F(t_k)`) and the estimate `tau_f_hat*`, the
//! gravity effect `g_hat*` (= −G(q̂)), the applied torque `tau*`, the
//! state-feedback part `u_c*`, `psi*`, `nu*`, `mu*`, the per-joint saturation
//! flags `sat*`, and `fault`, `recovered`, `phi_clamped`, `psi_clamped`,
//! `hard_stop` (a stop was hit during the period *ending* at `t_k`) and the
//! raw [`StepFlags`] bits. Quantities a controller does not have (the PD's
//! estimates) are NaN (empty fields in the CSV). `pd-g` logs `−G(q)` as
//! `g_hat` and its PD part as `u_c`; `computed-torque` logs the positions
//! and velocities it used (measured, or filtered where the velocity is not
//! measured) as `q_hat`, `qd_hat`.
//!
//! # References
//! The PD baselines (`pd`, `pd-ac`, `pd-g`) differentiate the reference as
//! the servo does, `(q_r(k) − q_r(k−1))/Ts` (0 at k = 0); computed torque
//! takes `q̇_r`, `q̈_r` from the scenario
//! ([`Scenario::reference_derivatives_into`]: the spline's derivatives for a
//! CSV trajectory, central differences of the expressions otherwise).
//!
//! # Metrics
//! - `rmse_deg`: per joint, `sqrt(mean_k (q_i(t_k) − q_r,i(t_k))²)` over every
//!   control instant of the run, in degrees (Tables 8 and 10), with the true
//!   (noise-free) joint angle.
//! - `estimate_rmse`: RMSE of the estimates of every velocity not in `y`
//!   (`qd1` for the head, deg/s) and of every `τ_F,i` (`tau_f1`, `tau_f2`,
//!   N·m) against the simulator's noise-free ground truth at the same instant
//!   (`q̇(t_k)` and `Jᵀ(q(t_k)) F(t_k)`), as Table 9: the reference of the
//!   comparison carries no measurement noise, so the RMSE measures the
//!   estimator (including the noise it lets through), not the sensor.
//!   `null` for `pd` and `pd-g`, which estimate nothing; for
//!   `computed-torque` the velocities only (its filtered differences).
//! - `saturation_s`: per joint, the time during which the commanded torque was
//!   clipped by Eq. (29) (number of saturated control periods × Ts; Fig. 9).

#![allow(clippy::needless_range_loop)] // index loops over small dense arrays read like the maths

use crate::baselines::{
    computed_torque_reset, computed_torque_step, ekf_reset, ekf_step, output_matrix,
    pd_gravity_step, saturate, ComputedTorqueData, ComputedTorqueModel, EkfData, EkfModel,
    EkfTuning, PdGains, PdGravityData, PdGravityModel,
};
use crate::error::{Error, Result};
use crate::gains::GainSet;
use crate::runtime::{self, ControlLaw, RuntimeData, RuntimeModel, StepFlags};
use crate::scenario::{ForcePoint, JointBox, Scenario};
use lpv_model::{Design, LpvModel};
use nalgebra::Vector3;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot_urdf::{Data, Model};
use serde::Serialize;
use std::io::Write;

/// The controllers of Sec. 6.2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ControllerKind {
    /// RUIO + DO + shifting LQR + active compensation (the paper's scheme).
    Complete,
    /// The complete scheme with the RUIO (and DO) replaced by an EKF on `[x; τ_F]`.
    Ekf,
    /// The servo's joint-independent PD (Table 7), no compensation.
    Pd,
    /// The servo PD plus active compensation from the RUIO + DO.
    PdAc,
    /// The static fast controller (Sec. 6.2.3) with RUIO + DO compensation.
    Fast,
    /// The static slow controller (Sec. 6.2.3) with RUIO + DO compensation.
    Slow,
    /// The joint PD plus gravity compensation `G(q)` at the measured position
    /// ([`crate::baselines`], `pd-g`). No observer, no gain set.
    PdG,
    /// Computed torque: PD on the URDF model's inverse dynamics, no observer
    /// ([`crate::baselines`], `computed-torque`). No gain set.
    ComputedTorque,
}

impl ControllerKind {
    /// All kinds, in the CLI's order.
    pub const ALL: [ControllerKind; 8] = [
        ControllerKind::Complete,
        ControllerKind::Ekf,
        ControllerKind::Pd,
        ControllerKind::PdAc,
        ControllerKind::Fast,
        ControllerKind::Slow,
        ControllerKind::PdG,
        ControllerKind::ComputedTorque,
    ];

    /// The CLI name (`complete`, `ekf`, `pd`, `pd-ac`, `fast`, `slow`,
    /// `pd-g`, `computed-torque`).
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Complete => "complete",
            ControllerKind::Ekf => "ekf",
            ControllerKind::Pd => "pd",
            ControllerKind::PdAc => "pd-ac",
            ControllerKind::Fast => "fast",
            ControllerKind::Slow => "slow",
            ControllerKind::PdG => "pd-g",
            ControllerKind::ComputedTorque => "computed-torque",
        }
    }

    /// Whether the controller runs on a synthesised (or reference) gain set
    /// and the LPV model; `pd`, `pd-g` and `computed-torque` need neither
    /// ([`simulate_baseline`]).
    pub fn needs_gains(self) -> bool {
        !matches!(
            self,
            ControllerKind::Pd | ControllerKind::PdG | ControllerKind::ComputedTorque
        )
    }
}

impl std::str::FromStr for ControllerKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        ControllerKind::ALL
            .iter()
            .copied()
            .find(|k| k.name() == s)
            .ok_or_else(|| Error::Invalid {
                what: "controller".into(),
                message: format!(
                    "`{s}` is not one of {}",
                    ControllerKind::ALL.map(ControllerKind::name).join(", ")
                ),
            })
    }
}

/// A window during which one measured output is replaced by a bad value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasurementFault {
    /// Start time, s (inclusive).
    pub start: f64,
    /// End time, s (exclusive).
    pub end: f64,
    /// Index of the output in `y`.
    pub output: usize,
    /// The value reported (NaN, ±∞).
    pub value: f64,
}

/// Options of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// Seed of the sensor-noise generator.
    pub seed: u64,
    /// Plant integration rate, Hz (the RK4 step is `1/plant_rate`, rounded so
    /// that it divides Ts). At least 1000 by default.
    pub plant_rate_hz: f64,
    /// Initial estimate `x̂(0)` handed to the observer; `None` = the true
    /// initial state.
    pub initial_estimate: Option<Vec<f64>>,
    /// Measurement faults to inject.
    pub faults: Vec<MeasurementFault>,
    /// Overrides the scenario's duration, s.
    pub duration: Option<f64>,
    /// Scales the sensor noise (1 = as specified, 0 = noise-free).
    pub noise_scale: f64,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            seed: 0,
            plant_rate_hz: 1000.0,
            initial_estimate: None,
            faults: Vec::new(),
            duration: None,
            noise_scale: 1.0,
        }
    }
}

/// Standard-normal samples from a seeded ChaCha8 stream (Box–Muller).
#[derive(Debug, Clone)]
struct Noise {
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl Noise {
    fn new(seed: u64) -> Noise {
        Noise {
            rng: ChaCha8Rng::seed_from_u64(seed),
            spare: None,
        }
    }
    fn uniform(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// The simulated robot.
#[derive(Debug, Clone)]
struct Plant {
    model: Model,
    data: Data,
    n: usize,
    q: Vec<f64>,
    qd: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    body: usize,
    point: Vector3<f64>,
    down: [f64; 3],
    has_force: bool,
    tau_ext: Vec<f64>,
    tau_tot: Vec<f64>,
    kq: [Vec<f64>; 4],
    kv: [Vec<f64>; 4],
    qs: Vec<f64>,
    qds: Vec<f64>,
}

impl Plant {
    fn new(model: &Model, scenario: &Scenario, lower: &[f64], upper: &[f64]) -> Result<Plant> {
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
            tau_tot: z(),
            kq: [z(), z(), z(), z()],
            kv: [z(), z(), z(), z()],
            qs: z(),
            qds: z(),
        })
    }

    /// `τ_F = Jᵀ(q) F(t)` at the current configuration into `self.tau_ext`.
    fn force_torques(&mut self, scenario: &Scenario, t: f64) -> Result<()> {
        if !self.has_force {
            self.tau_ext.fill(0.0);
            return Ok(());
        }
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

    fn accel(&mut self, stage: usize) -> Result<()> {
        let qdd = robot_urdf::forward_dynamics(
            &self.model,
            &mut self.data,
            &self.qs,
            &self.qds,
            &self.tau_tot,
            None,
        )?;
        self.kv[stage].copy_from_slice(qdd.as_slice());
        self.kq[stage].copy_from_slice(&self.qds);
        Ok(())
    }

    /// Integrates one control period with torque `tau` held. Returns whether a
    /// hard stop was hit.
    fn advance(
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
        for j in 0..n_sub {
            let t = t0 + j as f64 * h;
            self.force_torques(scenario, t)?;
            for i in 0..n {
                self.tau_tot[i] = tau[i] + self.tau_ext[i];
            }
            // RK4
            self.qs.copy_from_slice(&self.q);
            self.qds.copy_from_slice(&self.qd);
            self.accel(0)?;
            for (stage, c) in [(1usize, 0.5), (2, 0.5), (3, 1.0)] {
                for i in 0..n {
                    self.qs[i] = self.q[i] + c * h * self.kq[stage - 1][i];
                    self.qds[i] = self.qd[i] + c * h * self.kv[stage - 1][i];
                }
                self.accel(stage)?;
            }
            for i in 0..n {
                self.q[i] += h / 6.0
                    * (self.kq[0][i] + 2.0 * self.kq[1][i] + 2.0 * self.kq[2][i] + self.kq[3][i]);
                self.qd[i] += h / 6.0
                    * (self.kv[0][i] + 2.0 * self.kv[1][i] + 2.0 * self.kv[2][i] + self.kv[3][i]);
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
                return Err(Error::Numerical {
                    what: "plant integration".into(),
                    message: format!("the state became non-finite at t = {t:.4} s"),
                });
            }
        }
        Ok(hit)
    }
}

/// The controller under test, with its own state (one per run, so the
/// size difference of the variants does not matter).
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)]
enum Ctl {
    Lpv {
        m: RuntimeModel,
        d: RuntimeData,
    },
    PdAc {
        m: RuntimeModel,
        d: RuntimeData,
        pd: PdGains,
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

/// Column layout of a [`Trace`].
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    /// Column names.
    pub names: Vec<String>,
}

impl Columns {
    fn new(n: usize, n_nu: usize, n_mu: usize) -> Columns {
        let mut names = vec!["t".to_string()];
        let mut per = |prefix: &str, count: usize| {
            for i in 1..=count {
                names.push(format!("{prefix}{i}"));
            }
        };
        per("q_ref", n);
        per("q", n);
        per("qd", n);
        per("q_hat", n);
        per("qd_hat", n);
        per("tau_f", n);
        per("tau_f_hat", n);
        per("g_hat", n);
        per("tau", n);
        per("u_c", n);
        per("psi", n);
        per("nu", n_nu);
        per("mu", n_mu);
        per("sat", n);
        names.extend(
            [
                "fault",
                "recovered",
                "phi_clamped",
                "psi_clamped",
                "hard_stop",
                "flags",
            ]
            .map(String::from),
        );
        Columns { names }
    }
    /// Index of a named column.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|c| c == name)
    }
}

/// The per-control-step log of a run (row-major, one row per control instant).
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// Column layout.
    pub columns: Columns,
    /// Row-major values; missing values (estimates of the PD) are NaN.
    pub values: Vec<f64>,
    /// Number of rows.
    pub rows: usize,
}

impl Trace {
    /// Number of columns.
    pub fn n_cols(&self) -> usize {
        self.columns.names.len()
    }
    /// The values of column `name`, or `None` if there is no such column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.columns.index(name)?;
        let nc = self.n_cols();
        Some((0..self.rows).map(|r| self.values[r * nc + j]).collect())
    }
    /// Value of column `name` at row `r`.
    pub fn at(&self, r: usize, name: &str) -> Option<f64> {
        let j = self.columns.index(name)?;
        self.values.get(r * self.n_cols() + j).copied()
    }
    /// Writes the trace as CSV: `# key: value` comment lines with the run's
    /// provenance, a header row, then one row per control instant. Missing
    /// values are empty fields; numbers use Rust's shortest round-trip form.
    pub fn write_csv(&self, w: &mut dyn Write, meta: &RunMeta) -> std::io::Result<()> {
        writeln!(w, "# lpvkit_version: {}", meta.lpvkit_version)?;
        writeln!(w, "# design_hash: {}", meta.design_hash)?;
        writeln!(w, "# seed: {}", meta.seed)?;
        writeln!(w, "# scenario: {}", meta.scenario)?;
        writeln!(w, "# controller: {}", meta.controller)?;
        writeln!(w, "# gains: {}", meta.gains)?;
        writeln!(w, "{}", self.columns.names.join(","))?;
        let nc = self.n_cols();
        let mut line = String::with_capacity(nc * 24);
        for r in 0..self.rows {
            line.clear();
            for j in 0..nc {
                if j > 0 {
                    line.push(',');
                }
                let v = self.values[r * nc + j];
                if v.is_finite() {
                    use std::fmt::Write as _;
                    // `+ 0.0` turns −0 into 0 (same value, no sign noise in the file).
                    let _ = write!(line, "{}", v + 0.0);
                }
            }
            writeln!(w, "{line}")?;
        }
        Ok(())
    }
}

/// Provenance written into every output of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunMeta {
    /// lpvkit version.
    pub lpvkit_version: String,
    /// SHA-256 of the design file, hex.
    pub design_hash: String,
    /// Noise seed.
    pub seed: u64,
    /// Scenario file or name.
    pub scenario: String,
    /// Controller name.
    pub controller: String,
    /// Where the gains came from (`synthesised`, a file, `reference`...).
    pub gains: String,
}

/// RMSE of the estimates (Table 9), `None` where the controller has no estimator.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EstimateRmse {
    /// Per unmeasured velocity: key `qd<i>` (1-based joint), deg/s.
    pub velocities: Vec<(String, f64)>,
    /// Per joint: key `tau_f<i>`, N·m.
    pub tau_f: Vec<(String, f64)>,
}

/// Run metrics (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// Tracking RMSE per joint, degrees.
    pub rmse_deg: Vec<f64>,
    /// Estimate RMSE (deg/s for velocities, N·m for τ_F); `None` for the PD.
    pub estimate_rmse: Option<EstimateRmse>,
    /// Time in saturation per joint, s.
    pub saturation_s: Vec<f64>,
    /// Time during which some joint hit a hard stop, s.
    pub hard_stop_s: f64,
    /// Control steps with a measurement fault.
    pub fault_steps: usize,
    /// Control steps where Φ was clamped.
    pub phi_clamped_steps: usize,
    /// Control steps where Ψ was clamped.
    pub psi_clamped_steps: usize,
    /// Largest |τ_i| commanded over the run, N·m.
    pub max_abs_tau: f64,
    /// Duration simulated, s.
    pub duration_s: f64,
}

impl Metrics {
    /// The metrics as JSON with the run's provenance (keys `rmse_deg`,
    /// `estimate_rmse` {`qd1`, `tau_f1`, `tau_f2`, …}, `saturation_s`, and
    /// `lpvkit_version`, `design_hash`, `seed`, …).
    pub fn to_json(&self, meta: &RunMeta) -> serde_json::Value {
        let est = match &self.estimate_rmse {
            None => serde_json::Value::Null,
            Some(e) => {
                let mut m = serde_json::Map::new();
                for (k, v) in e.velocities.iter().chain(&e.tau_f) {
                    m.insert(k.clone(), json_num(*v));
                }
                serde_json::Value::Object(m)
            }
        };
        serde_json::json!({
            "lpvkit_version": meta.lpvkit_version,
            "design_hash": meta.design_hash,
            "seed": meta.seed,
            "scenario": meta.scenario,
            "controller": meta.controller,
            "gains": meta.gains,
            "duration_s": self.duration_s,
            "rmse_deg": self.rmse_deg.iter().map(|v| json_num(*v)).collect::<Vec<_>>(),
            "estimate_rmse": est,
            "saturation_s": self.saturation_s,
            "hard_stop_s": self.hard_stop_s,
            "fault_steps": self.fault_steps,
            "phi_clamped_steps": self.phi_clamped_steps,
            "psi_clamped_steps": self.psi_clamped_steps,
            "max_abs_tau": self.max_abs_tau,
            "units": {
                "rmse_deg": "deg",
                "estimate_rmse.qd*": "deg/s",
                "estimate_rmse.tau_f*": "N*m",
                "saturation_s": "s",
            },
        })
    }
}

fn json_num(v: f64) -> serde_json::Value {
    serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

/// The result of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimResult {
    /// The per-step log.
    pub trace: Trace,
    /// The metrics.
    pub metrics: Metrics,
}

/// Everything a run needs besides the scenario: the design, its LPV model and
/// a gain set (synthesised or loaded).
#[derive(Debug, Clone, Copy)]
pub struct Setup<'a> {
    /// The design (robot model, limits, noise, baselines).
    pub design: &'a Design,
    /// Its LPV model (scheduling function, C).
    pub lpv: &'a LpvModel,
    /// The gains.
    pub gains: &'a GainSet,
}

/// The joint box of the design, for compiling scenarios.
pub fn joint_box(design: &Design) -> JointBox {
    JointBox {
        lower: design.model.q_min.clone(),
        upper: design.model.q_max.clone(),
    }
}

/// Runs `scenario` in closed loop with `kind`. Deterministic for a given seed.
pub fn simulate(
    setup: Setup<'_>,
    scenario: &Scenario,
    kind: ControllerKind,
    opt: &SimOptions,
) -> Result<SimResult> {
    run(setup.design, Some(setup), scenario, kind, opt)
}

/// Runs `scenario` in closed loop with a controller that needs no gain set
/// nor LPV model (`pd`, `pd-g`, `computed-torque`:
/// [`ControllerKind::needs_gains`] is false), for any design, even one whose
/// LPV model cannot be built. The outputs `y` and Ts come from the design's
/// `[model]`. Same results as [`simulate`] for these kinds.
pub fn simulate_baseline(
    design: &Design,
    scenario: &Scenario,
    kind: ControllerKind,
    opt: &SimOptions,
) -> Result<SimResult> {
    if kind.needs_gains() {
        return Err(Error::Invalid {
            what: "controller".into(),
            message: format!(
                "`{}` needs a gain set and the LPV model: use `simulate`",
                kind.name()
            ),
        });
    }
    run(design, None, scenario, kind, opt)
}

fn run(
    design: &Design,
    setup: Option<Setup<'_>>,
    scenario: &Scenario,
    kind: ControllerKind,
    opt: &SimOptions,
) -> Result<SimResult> {
    let robot = &design.robot.model;
    let n = robot.nv();
    if scenario.n_joints() != n {
        return Err(Error::Dimension {
            what: format!("joints of scenario `{}`", scenario.source),
            expected: n,
            got: scenario.n_joints(),
        });
    }
    let nx = 2 * n;
    let ts = setup.map_or(design.model.ts, |s| s.lpv.ts);
    if !(opt.plant_rate_hz.is_finite() && opt.plant_rate_hz > 0.0) {
        return Err(Error::Invalid {
            what: "plant rate".into(),
            message: format!("{} Hz", opt.plant_rate_hz),
        });
    }
    let n_sub = ((opt.plant_rate_hz * ts) - 1e-9).ceil().max(1.0) as usize;
    let duration = opt.duration.unwrap_or(scenario.duration);
    let steps = (duration / ts + 1e-9).floor() as usize;
    let sigma_p = scenario.sigma_position.unwrap_or(design.observer.sigma_p) * opt.noise_scale;
    let sigma_v = scenario.sigma_velocity.unwrap_or(design.observer.sigma_v) * opt.noise_scale;

    // Controller.
    let mut ctl = build_controller(design, setup, kind)?;
    let (n_nu, n_mu, c, ny) = match &ctl {
        Ctl::Lpv { m, .. } | Ctl::PdAc { m, .. } | Ctl::Ekf { m, .. } => {
            (m.n_nu(), m.n_vert, m.c().to_vec(), m.ny)
        }
        Ctl::Pd { .. } | Ctl::PdG { .. } | Ctl::Ct { .. } => {
            (0, 0, output_matrix(design), design.model.measured.len())
        }
    };
    let x_true0: Vec<f64> = scenario
        .initial_qd
        .iter()
        .chain(&scenario.initial_q)
        .copied()
        .collect();
    let x_hat0 = match &opt.initial_estimate {
        Some(x) if x.len() == nx => x.clone(),
        Some(x) => {
            return Err(Error::Dimension {
                what: "initial estimate".into(),
                expected: nx,
                got: x.len(),
            })
        }
        None => x_true0.clone(),
    };
    match &mut ctl {
        Ctl::Lpv { m, d } | Ctl::PdAc { m, d, .. } => runtime::reset(m, d, &x_hat0),
        Ctl::Ekf { m, d, em, ed } => {
            runtime::reset(m, d, &x_hat0);
            ekf_reset(em, ed, &x_hat0);
        }
        Ctl::Ct { m, d } => computed_torque_reset(m, d, &x_hat0),
        Ctl::Pd { .. } | Ctl::PdG { .. } => {}
    }

    let mut plant = Plant::new(robot, scenario, &design.model.q_min, &design.model.q_max)?;
    let mut noise = Noise::new(opt.seed);
    let cols = Columns::new(n, n_nu, n_mu);
    let nc = cols.names.len();
    let mut values = Vec::with_capacity(steps * nc);
    let mut row = vec![f64::NAN; nc];
    let (mut x_meas, mut y) = (vec![0.0; nx], vec![0.0; ny]);
    let (mut q_r, mut q_r_prev, mut qd_r) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    // The scenario's reference derivatives (computed torque only).
    let (mut ct_q, mut ct_qd, mut ct_qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    scenario.reference_into(0.0, &mut q_r_prev);
    let mut hard_prev = false;
    let mut pd_out = vec![0.0; n];
    let mut tau_cmd = vec![0.0; n];
    for k in 0..steps {
        let t = k as f64 * ts;
        // Sensors.
        for i in 0..n {
            x_meas[i] = plant.qd[i] + sigma_v * noise.normal();
        }
        for i in 0..n {
            x_meas[n + i] = plant.q[i] + sigma_p * noise.normal();
        }
        for r in 0..ny {
            let mut s = 0.0;
            for j in 0..nx {
                s += c[r * nx + j] * x_meas[j];
            }
            y[r] = s;
        }
        for f in &opt.faults {
            if t >= f.start && t < f.end && f.output < ny {
                y[f.output] = f.value;
            }
        }
        scenario.reference_into(t, &mut q_r);
        for i in 0..n {
            qd_r[i] = if k == 0 {
                0.0
            } else {
                (q_r[i] - q_r_prev[i]) / ts
            };
        }
        // Control.
        let flags = match &mut ctl {
            Ctl::Lpv { m, d } => {
                runtime::step(m, d, &y, &q_r);
                tau_cmd.copy_from_slice(&d.tau);
                d.flags
            }
            Ctl::PdAc { m, d, pd } => {
                runtime::estimate(m, d, &y);
                pd.law(&q_r, &qd_r, &x_meas[n..], &x_meas[..n], &mut pd_out);
                d.u_c.copy_from_slice(&pd_out);
                runtime::update_shifting_weights(m, d);
                runtime::compensate_and_saturate(m, d);
                runtime::propagate(m, d, &y);
                tau_cmd.copy_from_slice(&d.tau);
                d.flags
            }
            Ctl::Pd { pd, tau, flags } => {
                flags.clear();
                pd.law(&q_r, &qd_r, &x_meas[n..], &x_meas[..n], tau);
                saturate(tau, &pd.u_max, flags);
                tau_cmd.copy_from_slice(tau);
                *flags
            }
            Ctl::PdG { m, d } => {
                pd_gravity_step(m, d, &q_r, &qd_r, &x_meas[n..], &x_meas[..n]);
                tau_cmd.copy_from_slice(&d.tau);
                d.flags
            }
            Ctl::Ct { m, d } => {
                scenario.reference_derivatives_into(t, &mut ct_q, &mut ct_qd, &mut ct_qdd);
                computed_torque_step(m, d, &y, &ct_q, &ct_qd, &ct_qdd);
                tau_cmd.copy_from_slice(&d.tau);
                d.flags
            }
            Ctl::Ekf { m, d, em, ed } => {
                let good = ekf_step(em, ed, &y, &d.u_prev);
                let bad_y = !y.iter().all(|v| v.is_finite());
                let (xs, tf) = ed.xi.split_at(nx);
                runtime::set_estimate(m, d, xs, tf, bad_y || !good);
                runtime::shifting_law(m, d, &q_r);
                d.u_prev.copy_from_slice(&d.tau);
                tau_cmd.copy_from_slice(&d.tau);
                d.flags
            }
        };
        // Ground truth τ_F at t_k.
        plant.force_torques(scenario, t)?;
        // Log.
        row.fill(f64::NAN);
        row[0] = t;
        let mut j = 1;
        let put = |row: &mut [f64], vals: &[f64], j: &mut usize| {
            row[*j..*j + vals.len()].copy_from_slice(vals);
            *j += vals.len();
        };
        put(&mut row, &q_r, &mut j);
        put(&mut row, &plant.q, &mut j);
        put(&mut row, &plant.qd, &mut j);
        match &ctl {
            Ctl::Lpv { d, .. } | Ctl::PdAc { d, .. } | Ctl::Ekf { d, .. } => {
                put(&mut row, &d.x_hat[n..], &mut j);
                put(&mut row, &d.x_hat[..n], &mut j);
                put(&mut row, &plant.tau_ext, &mut j);
                put(&mut row, &d.tau_f_hat, &mut j);
                put(&mut row, &d.g_hat, &mut j);
                put(&mut row, &tau_cmd, &mut j);
                put(&mut row, &d.u_c, &mut j);
                put(&mut row, &d.psi, &mut j);
                put(&mut row, &d.nu_w, &mut j);
                put(&mut row, &d.mu, &mut j);
            }
            Ctl::Pd { .. } => {
                j += 2 * n;
                put(&mut row, &plant.tau_ext, &mut j);
                j += 2 * n;
                put(&mut row, &tau_cmd, &mut j);
                put(&mut row, &tau_cmd, &mut j);
                j += n + n_nu + n_mu;
            }
            Ctl::PdG { d, .. } => {
                // ĝ is the gravity effect −G(q) (the runtime's convention);
                // u_c the PD part.
                j += 2 * n;
                put(&mut row, &plant.tau_ext, &mut j);
                j += n;
                for i in 0..n {
                    row[j + i] = -d.gravity[i];
                }
                j += n;
                put(&mut row, &tau_cmd, &mut j);
                put(&mut row, &d.u_pd, &mut j);
                j += n + n_nu + n_mu;
            }
            Ctl::Ct { d, .. } => {
                // The positions and velocities it used (velocity filtered
                // where not measured) as its estimates.
                put(&mut row, &d.q, &mut j);
                put(&mut row, &d.qd, &mut j);
                put(&mut row, &plant.tau_ext, &mut j);
                j += 2 * n;
                put(&mut row, &tau_cmd, &mut j);
                put(&mut row, &tau_cmd, &mut j);
                j += n + n_nu + n_mu;
            }
        }
        let mut fl = flags;
        if hard_prev {
            fl.insert(StepFlags::HARD_STOP);
        }
        for i in 0..n {
            row[j + i] = f64::from(u8::from(fl.saturated(i)));
        }
        j += n;
        for (o, f) in [
            StepFlags::FAULT,
            StepFlags::RECOVERED,
            StepFlags::PHI_CLAMPED,
            StepFlags::PSI_CLAMPED,
            StepFlags::HARD_STOP,
        ]
        .iter()
        .enumerate()
        {
            row[j + o] = f64::from(u8::from(fl.contains(*f)));
        }
        row[j + 5] = fl.bits() as f64;
        values.extend_from_slice(&row);
        // Plant.
        hard_prev = plant.advance(scenario, &tau_cmd, t, ts, n_sub)?;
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
    let metrics = compute_metrics(&trace, n, &c, ny, ts, estimates);
    Ok(SimResult { trace, metrics })
}

/// What a controller estimates, for the metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Estimates {
    /// Nothing (`pd`, `pd-g`).
    None,
    /// The unmeasured velocities only (`computed-torque`'s filtered differences).
    Velocities,
    /// Velocities and τ_F (the observers).
    All,
}

fn build_controller(
    design: &Design,
    setup: Option<Setup<'_>>,
    kind: ControllerKind,
) -> Result<Ctl> {
    let law = match kind {
        ControllerKind::Fast => ControlLaw::Static("fast".into()),
        ControllerKind::Slow => ControlLaw::Static("slow".into()),
        _ => ControlLaw::Shifting,
    };
    // The runtime of the gain set, for the kinds that need one.
    let runtime = || -> Result<(RuntimeModel, RuntimeData)> {
        let setup = setup.ok_or_else(|| Error::Invalid {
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
            Ctl::PdAc {
                m,
                d,
                pd: PdGains::from_design(design)?,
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
            let tuning = EkfTuning::from_design(design)?;
            let em = EkfModel::new(&design.robot.model, m.c(), m.ny, m.ts, &tuning)?;
            let ed = EkfData::new(&em);
            Ctl::Ekf { m, d, em, ed }
        }
    })
}

fn rms(it: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut c) = (0.0, 0usize);
    for v in it {
        s += v * v;
        c += 1;
    }
    if c == 0 {
        f64::NAN
    } else {
        (s / c as f64).sqrt()
    }
}

fn compute_metrics(
    trace: &Trace,
    n: usize,
    c: &[f64],
    ny: usize,
    ts: f64,
    estimates: Estimates,
) -> Metrics {
    let nx = 2 * n;
    let col = |name: String| trace.column(&name).unwrap_or_default();
    let mut rmse_deg = Vec::new();
    let mut saturation_s = Vec::new();
    for i in 1..=n {
        let (q, r) = (col(format!("q{i}")), col(format!("q_ref{i}")));
        rmse_deg.push(rms(q.iter().zip(&r).map(|(a, b)| (a - b).to_degrees())));
        saturation_s.push(col(format!("sat{i}")).iter().filter(|v| **v > 0.5).count() as f64 * ts);
    }
    let estimate_rmse = (estimates != Estimates::None).then(|| {
        let mut velocities = Vec::new();
        for i in 0..n {
            let measured = (0..ny).any(|r| c[r * nx + i] != 0.0);
            if !measured {
                let (a, b) = (col(format!("qd_hat{}", i + 1)), col(format!("qd{}", i + 1)));
                velocities.push((
                    format!("qd{}", i + 1),
                    rms(a.iter().zip(&b).map(|(x, y)| (x - y).to_degrees())),
                ));
            }
        }
        let mut tau_f = Vec::new();
        for i in (1..=n).filter(|_| estimates == Estimates::All) {
            let (a, b) = (col(format!("tau_f_hat{i}")), col(format!("tau_f{i}")));
            tau_f.push((
                format!("tau_f{i}"),
                rms(a.iter().zip(&b).map(|(x, y)| x - y)),
            ));
        }
        EstimateRmse { velocities, tau_f }
    });
    let count = |name: &str| col(name.to_string()).iter().filter(|v| **v > 0.5).count();
    let mut max_abs_tau = 0.0f64;
    for i in 1..=n {
        for v in col(format!("tau{i}")) {
            max_abs_tau = max_abs_tau.max(v.abs());
        }
    }
    Metrics {
        rmse_deg,
        estimate_rmse,
        saturation_s,
        hard_stop_s: count("hard_stop") as f64 * ts,
        fault_steps: count("fault"),
        phi_clamped_steps: count("phi_clamped"),
        psi_clamped_steps: count("psi_clamped"),
        max_abs_tau,
        duration_s: trace.rows as f64 * ts,
    }
}
