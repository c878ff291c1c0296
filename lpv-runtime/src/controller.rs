//! The self-contained controller file (`controller.json`) and the
//! [`Controller`] facade over [`RuntimeModel`] + [`RuntimeData`].
//!
//! `lpvkit synth` writes `controller.json` beside `gains.json`. It holds
//! everything the complete scheme (RUIO + disturbance observer + shifting
//! law + active compensation + saturation, Fig. 3) reads at run time, and
//! loading it reads no other file: the URDF text of the robot (for `G(q)`
//! and, with an inertia-normalised input, `M(q)` and `n(q, q̇)`), the
//! scheduling functions Φ(q, q̇) as compiled postfix programs over the slot
//! table of [`lpv_model::vars`], the discrete vertex systems (Eq. 8), the RUIO
//! gains (Eq. 16), the shifting controller (Eq. 28), the torque limits
//! (Eq. 29), the measurement-plausibility thresholds, the loop delay and the
//! input scheme. `docs/controller.schema.json` is its JSON Schema.
//!
//! Conventions: state `x = [q̇₁..q̇ₙ, q₁..qₙ]` (Eq. 3), SI units (rad, rad/s,
//! N·m, s), matrices as arrays of rows, vertices in Eq. (10) order.

use super::{reset as reset_data, step as step_data, step_at as step_at_data};
use super::{ControlLaw, Plausibility};
use super::{RuntimeData, RuntimeModel, StepFlags};
use crate::delay::RingingSpec;
use crate::error::{Error, Result};
use crate::gains::{ControllerGains, ObserverGains, PlantSpec, Provenance};
use lpv_model::expr::Expr;
use lpv_model::vars::VarLayout;
use lpv_model::Scheduler;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `format_version` this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// The robot chain of a controller file: the URDF text and the chain in it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// The URDF document, verbatim.
    pub urdf: String,
    /// Where the URDF came from (used in error messages only).
    pub source_name: String,
    /// The chain's first link.
    pub base: String,
    /// The chain's last link.
    pub tip: String,
    /// Gravity in the base frame, m/s².
    pub gravity: [f64; 3],
}

/// The scheduling functions Φ(q, q̇) of a controller file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SchedulingSpec {
    /// The names of the slot table the programs read, in slot order
    /// ([`lpv_model::vars::VarLayout`] of the chain: `qd1.., q1.., M11..`);
    /// checked against this build's layout on load.
    pub slots: Vec<String>,
    /// One compiled program per scheduling parameter, in the order of
    /// `plant.scheduling.names`.
    pub params: Vec<Expr>,
}

/// The content of `controller.json` (format [`FORMAT_VERSION`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerFile {
    /// [`FORMAT_VERSION`].
    pub format_version: u32,
    /// Where the gains came from (the design file's hash, lpvkit's version).
    pub provenance: Provenance,
    /// The robot chain (`G(q)`, `M(q)`, `n(q, q̇)` at run time).
    pub robot: RobotSpec,
    /// Φ(q, q̇), compiled.
    pub scheduling: SchedulingSpec,
    /// The discrete polytopic plant: `ts` (s), joint names, the Φ bounds,
    /// `A_n`, `B_n`, `C`, `C_r`, torque limits ū (N·m), input scheme, delay.
    pub plant: PlantSpec,
    /// The RUIO gains `E_n, N_n, G_n, L_n` (Eq. 16).
    pub observer: ObserverGains,
    /// The shifting controller `K[n][m]`, `S[n][m]` and its Ψ box (Eq. 28).
    pub controller: ControllerGains,
    /// The measurement-plausibility thresholds.
    pub plausibility: Plausibility,
    /// Tolerance of the timing check, fraction of Ts.
    pub timing_tolerance: f64,
    /// The ringing detector's parameters.
    pub ringing: RingingSpec,
}

fn file_error(file: &str, key: &str, message: impl Into<String>) -> Error {
    Error::ControllerFile {
        file: file.to_string(),
        key: key.to_string(),
        message: message.into(),
    }
}

impl ControllerFile {
    /// Parses a controller file's text; `file` names it in errors. A
    /// syntax error, a missing or unknown key, or a value of the wrong type
    /// is an [`Error::ControllerFile`] naming the key path (`plant.a[1][0]`).
    pub fn from_json_str_named(text: &str, file: &str) -> Result<ControllerFile> {
        let mut de = serde_json::Deserializer::from_str(text);
        let spec: ControllerFile = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            // serde_path_to_error writes `?` for a key it could not
            // read (the text ended or broke inside a map): name the map.
            let path = e.path().to_string();
            let key = match path.strip_suffix('?') {
                Some("") => ".".to_string(),
                Some(parent) => parent.trim_end_matches('.').to_string(),
                None => path,
            };
            file_error(file, &key, e.into_inner().to_string())
        })?;
        de.end()
            .map_err(|e| file_error(file, ".", format!("trailing characters: {e}")))?;
        Ok(spec)
    }

    /// The JSON text (pretty-printed, as gains.json).
    pub fn to_json_string(&self) -> Result<String> {
        serde_json::to_string_pretty(self).map_err(|e| Error::Invalid {
            what: "controller file".into(),
            message: e.to_string(),
        })
    }
}

/// The complete scheme of a controller file, ready to step: the constant
/// [`RuntimeModel`] and its [`RuntimeData`]. [`Controller::step`] allocates
/// nothing.
#[derive(Debug, Clone)]
pub struct Controller {
    model: RuntimeModel,
    data: RuntimeData,
    /// The state `[0; q0]` of [`Controller::reset`] (allocated once).
    x0: Vec<f64>,
}

impl Controller {
    /// Loads `controller.json` from `path` (no other file is read).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Controller> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: name.clone(),
            source,
        })?;
        Self::load(&text, &name)
    }

    /// Loads a controller file from its text.
    pub fn from_json_str(text: &str) -> Result<Controller> {
        Self::load(text, "<string>")
    }

    fn load(text: &str, file: &str) -> Result<Controller> {
        let spec = ControllerFile::from_json_str_named(text, file)?;
        Self::from_spec_named(&spec, file)
    }

    /// Builds the controller of a parsed controller file, checking every
    /// part (the chain against `plant.joints`, the programs against the slot
    /// table, every matrix's shape and finiteness, the thresholds).
    pub fn from_spec(spec: &ControllerFile) -> Result<Controller> {
        Self::from_spec_named(spec, "<memory>")
    }

    fn from_spec_named(spec: &ControllerFile, file: &str) -> Result<Controller> {
        if spec.format_version != FORMAT_VERSION {
            return Err(file_error(
                file,
                "format_version",
                format!(
                    "{} is not supported (this build reads {FORMAT_VERSION})",
                    spec.format_version
                ),
            ));
        }
        let r = &spec.robot;
        let mut robot = robot_urdf::Model::from_urdf_str_named(
            &r.urdf,
            &r.source_name,
            Some(&r.base),
            Some(&r.tip),
        )
        .map_err(|e| file_error(file, "robot.urdf", e.to_string()))?;
        if r.gravity.iter().any(|g| !g.is_finite()) {
            return Err(file_error(
                file,
                "robot.gravity",
                format!("{:?} is not a finite vector", r.gravity),
            ));
        }
        robot.set_gravity(nalgebra::Vector3::new(
            r.gravity[0],
            r.gravity[1],
            r.gravity[2],
        ));
        if robot.joint_names() != spec.plant.joints.as_slice() {
            return Err(file_error(
                file,
                "plant.joints",
                format!(
                    "{:?} are not the joints of the chain {} → {} ({:?})",
                    spec.plant.joints,
                    r.base,
                    r.tip,
                    robot.joint_names()
                ),
            ));
        }
        let n = robot.nv();
        if n == 0 || n > StepFlags::MAX_JOINTS {
            return Err(file_error(
                file,
                "robot",
                format!(
                    "the chain has {n} joints (supported: 1..={})",
                    StepFlags::MAX_JOINTS
                ),
            ));
        }
        let layout = VarLayout::new(n);
        let names: Vec<String> = (0..layout.len()).map(|s| layout.name_of(s)).collect();
        if spec.scheduling.slots != names {
            return Err(file_error(
                file,
                "scheduling.slots",
                format!(
                    "the slot table of this file ({} slots) is not this build's for {n} joints ({} slots)",
                    spec.scheduling.slots.len(),
                    names.len()
                ),
            ));
        }
        for (m, e) in spec.scheduling.params.iter().enumerate() {
            if let Some(s) = e.slots().find(|&s| s >= layout.len()) {
                return Err(file_error(
                    file,
                    &format!("scheduling.params[{m}].code"),
                    format!("slot {s} is beyond the slot table ({} slots)", layout.len()),
                ));
            }
        }
        if spec.scheduling.params.len() != spec.plant.scheduling.names.len() {
            return Err(file_error(
                file,
                "scheduling.params",
                format!(
                    "{} programs for {} scheduling parameters (plant.scheduling.names)",
                    spec.scheduling.params.len(),
                    spec.plant.scheduling.names.len()
                ),
            ));
        }
        let scheduler = Scheduler::new(&robot, spec.scheduling.params.clone());
        let named = |e: Error| match e {
            e @ Error::ControllerFile { .. } => e,
            e => file_error(file, ".", e.to_string()),
        };
        let mut model = RuntimeModel::from_specs(
            &spec.plant,
            &spec.observer,
            &spec.controller,
            &[],
            scheduler,
            ControlLaw::Shifting,
        )
        .map_err(named)?;
        model
            .set_plausibility(&spec.plausibility)
            .map_err(|e| file_error(file, "plausibility", e.to_string()))?;
        let tt = spec.timing_tolerance;
        if !(tt.is_finite() && tt > 0.0) {
            return Err(file_error(
                file,
                "timing_tolerance",
                format!("{tt} is not a positive fraction of Ts"),
            ));
        }
        model.timing_tolerance = tt;
        let g = &spec.ringing;
        if g.max_half_period == 0
            || g.half_cycles == 0
            || !(g.floor_fraction.is_finite() && g.floor_fraction >= 0.0)
            || !(g.min_growth.is_finite() && g.min_growth >= 0.0)
        {
            return Err(file_error(
                file,
                "ringing",
                format!("{g:?}: periods and cycles must be ≥ 1, fractions finite and ≥ 0"),
            ));
        }
        model.ringing = *g;
        let data = RuntimeData::new(&model);
        let x0 = vec![0.0; model.nx];
        Ok(Controller { model, data, x0 })
    }

    /// Number of measured outputs `n_y` (the length of `y`).
    pub fn n_y(&self) -> usize {
        self.model.ny
    }

    /// Number of regulated outputs `n_r` (the length of `q_ref`).
    pub fn n_ref(&self) -> usize {
        self.model.nr
    }

    /// Number of inputs `n_u = N` (the length of `tau`).
    pub fn n_u(&self) -> usize {
        self.model.nu
    }

    /// Re-initialises the scheme at joint positions `q0` (rad, N entries):
    /// estimate `x̂ = [0; q0]` (zero velocity), zero disturbance estimate,
    /// no input in flight ([`super::reset`]). Does not allocate.
    pub fn reset(&mut self, q0: &[f64]) -> Result<()> {
        let n = self.model.n_joints;
        if q0.len() != n {
            return Err(Error::Dimension {
                what: "q0 of Controller::reset".into(),
                expected: n,
                got: q0.len(),
            });
        }
        if let Some(v) = q0.iter().find(|v| !v.is_finite()) {
            return Err(Error::Invalid {
                what: "q0 of Controller::reset".into(),
                message: format!("{v} is not a finite joint position"),
            });
        }
        self.x0[..n].fill(0.0);
        self.x0[n..].copy_from_slice(q0);
        reset_data(&self.model, &mut self.data, &self.x0);
        Ok(())
    }

    /// Re-initialises the scheme at the full state estimate `x0 = [q̇; q]`
    /// (`n_x` entries): [`Controller::reset`] with a velocity. Does not
    /// allocate.
    pub fn reset_state(&mut self, x0: &[f64]) -> Result<()> {
        if x0.len() != self.model.nx {
            return Err(Error::Dimension {
                what: "x0 of Controller::reset_state".into(),
                expected: self.model.nx,
                got: x0.len(),
            });
        }
        if let Some(v) = x0.iter().find(|v| !v.is_finite()) {
            return Err(Error::Invalid {
                what: "x0 of Controller::reset_state".into(),
                message: format!("{v} is not a finite state"),
            });
        }
        reset_data(&self.model, &mut self.data, x0);
        Ok(())
    }

    /// One complete control step ([`super::step`]): the measurement `y(k)`
    /// (`n_y`), the reference `q_ref(k)` (`n_ref`, rad) in, the torque to
    /// apply `tau` (`n_u`, N·m) out. A wrong length is an error (nothing is
    /// stepped); a NaN, infinite or implausible measurement is not: it is
    /// flagged ([`StepFlags::FAULT`]) and the torque stays finite and within
    /// its limits. Never sets [`StepFlags::TIMING`] (see
    /// [`Controller::step_at`]). Allocates nothing on success.
    pub fn step(&mut self, y: &[f64], q_ref: &[f64], tau: &mut [f64]) -> Result<StepFlags> {
        self.checked_step(y, q_ref, tau, None)
    }

    /// [`Controller::step`] with the measurement's timestamp `t` (s, a
    /// monotonic clock, any origin) ([`super::step_at`]): the same step and
    /// torque, and [`StepFlags::TIMING`] when the period since the last
    /// timed step differs from Ts by more than `timing_tolerance · Ts`
    /// (controller.json), or `t` is not finite or not after the last one.
    /// An off-period `t` is flagged, not an error: the gains assume Ts and
    /// the flag tells the caller they were applied off-period. The first
    /// timed step after a reset is not checked. Allocates nothing on success.
    pub fn step_at(
        &mut self,
        t: f64,
        y: &[f64],
        q_ref: &[f64],
        tau: &mut [f64],
    ) -> Result<StepFlags> {
        self.checked_step(y, q_ref, tau, Some(t))
    }

    /// The length checks and the step of [`Controller::step`] (`t = None`)
    /// and [`Controller::step_at`].
    fn checked_step(
        &mut self,
        y: &[f64],
        q_ref: &[f64],
        tau: &mut [f64],
        t: Option<f64>,
    ) -> Result<StepFlags> {
        let m = &self.model;
        for (what, got, expected) in [
            ("y of Controller::step", y.len(), m.ny),
            ("q_ref of Controller::step", q_ref.len(), m.nr),
            ("tau of Controller::step", tau.len(), m.nu),
        ] {
            if got != expected {
                return Err(Error::Dimension {
                    what: what.into(),
                    expected,
                    got,
                });
            }
        }
        let out = match t {
            None => step_data(&self.model, &mut self.data, y, q_ref),
            Some(t) => step_at_data(&self.model, &mut self.data, y, q_ref, t),
        };
        tau.copy_from_slice(out);
        Ok(self.data.flags)
    }

    /// Sets the reference velocity and acceleration of the trajectory
    /// feedforward (`controller.feedforward = "trajectory"`; ignored
    /// otherwise), see [`super::set_reference_derivatives`].
    pub fn set_reference_derivatives(&mut self, qd_ref: &[f64], qdd_ref: &[f64]) {
        super::set_reference_derivatives(&self.model, &mut self.data, qd_ref, qdd_ref);
    }

    /// The constant data.
    pub fn model(&self) -> &RuntimeModel {
        &self.model
    }

    /// The workspace and state after the last step (estimates, weights, flags).
    pub fn data(&self) -> &RuntimeData {
        &self.data
    }
}
