//! What a run is asked to do: the controller ([`ControllerKind`]), the run's
//! options ([`SimOptions`]) and the measurement faults it injects.

use crate::error::{Error, Result};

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
    /// ([`lpv_runtime::baselines`], `pd-g`). No observer, no gain set.
    PdG,
    /// Computed torque: PD on the URDF model's inverse dynamics, no observer
    /// ([`lpv_runtime::baselines`], `computed-torque`). No gain set.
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

    /// A one-line description (the CLI's help for `--controller`).
    pub fn summary(self) -> &'static str {
        match self {
            ControllerKind::Complete => {
                "RUIO + disturbance observer + shifting LQR + active compensation"
            }
            ControllerKind::Ekf => "The complete scheme with an EKF on [x; τ_F] instead of the RUIO",
            ControllerKind::Pd => "The servo's joint-independent PD (Table 7), no compensation",
            ControllerKind::PdAc => {
                "The servo PD with active compensation (RUIO + disturbance observer)"
            }
            ControllerKind::Fast => {
                "The static fast state-feedback controller (with compensation)"
            }
            ControllerKind::Slow => {
                "The static slow state-feedback controller (with compensation)"
            }
            ControllerKind::PdG => {
                "The joint PD plus gravity compensation G(q) at the measured position (no observer)"
            }
            ControllerKind::ComputedTorque => {
                "Computed torque: PD on the URDF model's inverse dynamics, no observer (gains: [baselines.computed_torque], default 2 Hz, damping 1)"
            }
        }
    }

    /// Whether the controller runs on a synthesised (or reference) gain set
    /// and the LPV model; `pd`, `pd-g` and `computed-torque` need neither
    /// ([`crate::simulate_baseline`]).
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
            .ok_or_else(|| {
                lpv_runtime::Error::Invalid {
                    what: "controller".into(),
                    message: format!(
                        "`{s}` is not one of {}",
                        ControllerKind::ALL.map(ControllerKind::name).join(", ")
                    ),
                }
                .into()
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
    /// Extra plant input delay, whole control periods, added to the
    /// scenario's `[plant] delay`: the torque computed from the measurement
    /// at `t_k` is applied over `[t_{k+p}, t_{k+p+1})` (a FIFO; zero torque
    /// before the first command arrives). Independent of the design's
    /// `model.delay`, so a mismatch is a robustness test.
    pub plant_delay: usize,
    /// How PD + AC (`pd-ac`) predicts the disturbance estimate τ̂_F over the
    /// runtime's loop delay ([`lpv_runtime::baselines::DisturbancePrediction`]);
    /// `None`: the shipped rule for the runtime's delay
    /// ([`DisturbancePrediction::for_delay`](lpv_runtime::baselines::DisturbancePrediction::for_delay);
    /// the hold without delay). Other controllers ignore it.
    pub pd_ac_prediction: Option<lpv_runtime::baselines::DisturbancePrediction>,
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
            plant_delay: 0,
            pd_ac_prediction: None,
        }
    }
}
