//! The metrics of a run, computed from its trace:
//!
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

use crate::trace::{RunMeta, Trace};
use serde::Serialize;

/// RMSE of the estimates (Table 9), `None` where the controller has no estimator.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EstimateRmse {
    /// Per unmeasured velocity: key `qd<i>` (1-based joint), deg/s.
    pub velocities: Vec<(String, f64)>,
    /// Per joint: key `tau_f<i>`, N·m.
    pub tau_f: Vec<(String, f64)>,
    /// Per joint, with a `[plant]` section only (else empty): key `tau_f<i>`,
    /// N·m, the RMSE against `τ_F + τ_mis`, the exogenous torque plus the
    /// model-mismatch torque (the `tau_mis*` trace columns): what the
    /// estimators, which use the design's model, see as disturbance.
    pub tau_f_with_mismatch: Vec<(String, f64)>,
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
    /// Per joint, the time during which the plant clipped the torque it
    /// received at its own effort limits, s (periods with a clipped sub-step
    /// × Ts; all 0 without a `[plant]` section).
    pub plant_saturation_s: Vec<f64>,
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
        let mut v = serde_json::json!({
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
        });
        // Only with a `[plant]` section (the ideal plant's file is unchanged).
        if let Some(e) = self
            .estimate_rmse
            .as_ref()
            .filter(|e| !e.tau_f_with_mismatch.is_empty())
        {
            let m: serde_json::Map<_, _> = e
                .tau_f_with_mismatch
                .iter()
                .map(|(k, x)| (k.clone(), json_num(*x)))
                .collect();
            v["estimate_rmse_with_mismatch"] = serde_json::Value::Object(m);
        }
        if self.plant_saturation_s.iter().any(|x| *x > 0.0) {
            v["plant_saturation_s"] = serde_json::json!(self.plant_saturation_s);
        }
        v
    }
}

fn json_num(v: f64) -> serde_json::Value {
    serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

/// What a controller estimates, for the metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Estimates {
    /// Nothing (`pd`, `pd-g`).
    None,
    /// The unmeasured velocities only (`computed-torque`'s filtered differences).
    Velocities,
    /// Velocities and τ_F (the observers).
    All,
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

pub(crate) fn compute_metrics(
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
        let mut tau_f_with_mismatch = Vec::new();
        if trace.columns.index("tau_mis1").is_some() {
            for i in 1..=n {
                let (a, b, m) = (
                    col(format!("tau_f_hat{i}")),
                    col(format!("tau_f{i}")),
                    col(format!("tau_mis{i}")),
                );
                tau_f_with_mismatch.push((
                    format!("tau_f{i}"),
                    rms(a
                        .iter()
                        .zip(b.iter().zip(&m))
                        .map(|(x, (y, z))| x - (y + z))),
                ));
            }
        }
        EstimateRmse {
            velocities,
            tau_f,
            tau_f_with_mismatch,
        }
    });
    let plant_saturation_s = (1..=n)
        .map(|i| {
            col(format!("plant_sat{i}"))
                .iter()
                .filter(|v| **v > 0.5)
                .count() as f64
                * ts
        })
        .collect();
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
        plant_saturation_s,
        hard_stop_s: count("hard_stop") as f64 * ts,
        fault_steps: count("fault"),
        phi_clamped_steps: count("phi_clamped"),
        psi_clamped_steps: count("psi_clamped"),
        max_abs_tau,
        duration_s: trace.rows as f64 * ts,
    }
}
