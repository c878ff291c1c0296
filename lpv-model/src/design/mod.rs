//! Design files: the TOML file that names everything a user chooses.
//!
//! A design file has the sections below. Quantities are SI numbers or strings
//! with a unit (`"-75 deg"`, `"3 rad/s"`, `"6 N*m"`, `"10 ms"`, see
//! [`crate::units`]); a per-joint quantity is either one value for every joint
//! or an array of exactly `N` values. Unknown keys, missing keys, wrong units
//! and wrong shapes are errors that name the file and the key path
//! (`model.q_min[1]`); expression errors add the column in the expression.
//! `designs/tiago_head.toml` is the commented reference with the paper's values;
//! `docs/design-file.md` lists every key with its unit, default and meaning
//! (`tests/docs_keys.rs` holds it to this loader).
//!
//! ```toml
//! [robot]
//! urdf = "../models/tiago_head.urdf"  # relative to the design file
//! base = "base_link"                  # optional: chain start (default: URDF root)
//! tip = "head_2_link"                 # optional: chain end (default: the single chain's end)
//! gravity = [0, 0, "-9.81 m/s^2"]     # optional: base frame, default (0, 0, -9.81)
//!
//! [model]
//! ts = "10 ms"                        # sampling time (Sec. 6.1)
//! delay = "10 ms"                     # optional: measurement-to-torque delay, a multiple of ts (default 0)
//! delay_compensation = "predictor"    # optional, with delay > 0: "predictor" (default; delay-free gains on
//!                                     # x̂(k+d|k)) or "augmented" (controller LMIs on the delay-augmented model)
//! q_min = ["-75 deg", "-60 deg"]      # optional: state box, default URDF limits (Table 2)
//! q_max = ["75 deg", "45 deg"]
//! qd_max = "3 rad/s"                  # optional: |q̇| bound, default URDF velocity limits
//! qd_min = "-3 rad/s"                 # optional: default -qd_max
//! tau_max = "6 N*m"                   # optional: |τ| bound, default URDF effort limits
//! measured = ["qd2", "q1", "q2"]      # y = C x (Eq. 14)
//! regulated = ["q1", "q2"]            # C_r (Eq. 23)
//! input = "torque"                    # optional: "torque" (default, u = τ, Eq. 3) or
//!                                     # "inertia_normalised" (u = v, τ = M(q̂) v + G + n − τ̂_F;
//!                                     # the model is N double integrators: InputScheme)
//! # nle_compensation = true           # inertia_normalised only (default true): add the
//!                                     # Coriolis/centrifugal n(q̂, q̂̇); false leaves them to the DO
//!
//! [scheduling]
//! mode = "user"                       # or "auto"
//! param = [                           # user mode: Eq. (4)
//!   { name = "phi1", expr = "M11" },
//!   { name = "phi2", expr = "C21 * qd1", bounds = [-0.011, 0.011] },  # optional bounds override
//! ]
//! # A (2N×2N) and B (2N×N) of the continuous model, entries numbers or
//! # expressions over the parameters and constant model entries:
//! a = [[0, "2*phi2/phi1", 0, 0], ["-phi2/M22", 0, 0, 0], [1, 0, 0, 0], [0, 1, 0, 0]]
//! b = [["1/phi1", 0], [0, "1/M22"], [0, 0], [0, 0]]
//! [scheduling.bounds]                 # optional
//! samples = 20000                     # dense samples of the state box
//! starts = 4                          # local refinements per extreme
//! [scheduling.exactness]              # optional
//! samples = 200
//! seed = 1
//! [scheduling.reduce]                 # optional, mode = "auto" only (crate::reduce)
//! keep = 3                            # parameters kept: 2^keep vertices
//! method = "rank"                     # or "pca" (principal components)
//! samples = 4000                      # states to rank/fit on, and fresh ones to measure the error
//! seed = 2
//!
//! [observer]                          # the RUIO synthesis (docs/design-file.md)
//! [controller]                        # the shifting controller synthesis
//! [baselines]                         # optional: the comparison controllers
//! [baselines.computed_torque]         # optional (lpv_runtime::baselines), defaults shown
//! bandwidth = "2 Hz"                  # per joint: natural frequency of the error dynamics
//! damping = 1                         # per joint: damping ratio
//! velocity_cutoff = "10 Hz"           # filter of the velocity estimate of unmeasured joints
//! ```
//!
//! Parameter expressions: see [`crate::vars`] for the names they may read and
//! [`crate::expr`] for the syntax.

mod baselines;
mod controller;
mod model;
mod observer;
mod raw;
mod robot;
mod scheduling;
mod spans;

pub use crate::schemes::{DelayCompensation, Feedforward, InputScheme};
pub use baselines::{BaselinesSection, ComputedTorqueBaseline, EkfBaseline, PdBaseline};
pub use controller::{
    ControllerCoordinates, ControllerLyapunov, ControllerSection, StaticController,
};
pub use model::{ModelSection, StateRef, MAX_DELAY_PERIODS};
pub use observer::{DiscRegion, ObserverFormulation, ObserverSection, UnknownInput};
pub use robot::RobotSection;
pub use scheduling::{
    ParamDef, ReduceMethod, ReduceSpec, SchedulingMode, SchedulingSection, UserScheduling,
};

use crate::error::{Error, Result};
use nalgebra::DMatrix;
use raw::RawDesign;
use serde::Deserialize;
use spans::{line_col, serde_error, Ctx, SpanIndex};
use std::path::{Path, PathBuf};

/// A parsed, validated design file. Built by [`Design::from_file`].
#[derive(Debug, Clone)]
pub struct Design {
    /// The design file as given (used in error messages).
    pub path: PathBuf,
    /// The file's text (e.g. to hash it into exported gains).
    pub source_text: String,
    /// `[robot]`.
    pub robot: RobotSection,
    /// `[model]`.
    pub model: ModelSection,
    /// `[scheduling]`.
    pub scheduling: SchedulingSection,
    /// `[observer]`.
    pub observer: ObserverSection,
    /// `[controller]`.
    pub controller: ControllerSection,
    /// `[baselines]` (optional section).
    pub baselines: BaselinesSection,
}

impl Design {
    /// Reads, parses and validates a design file, and loads its URDF
    /// (resolved against the design file's directory).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Design> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Parses and validates design text; `file` names it in errors and its
    /// directory is the base of the relative URDF path.
    pub fn from_toml_str(text: &str, file: &Path) -> Result<Design> {
        // One parse: the span index (key paths and lines of errors) and the
        // raw serde layer read the same table.
        let table = toml::de::DeTable::parse(text).map_err(|e| {
            let (line, column) = line_col(text, e.span().map_or(0, |s| s.start));
            Error::Syntax {
                file: file.to_path_buf(),
                line,
                column,
                message: e.message().to_string(),
            }
        })?;
        let ctx = Ctx {
            file,
            text,
            index: Some(SpanIndex::from_table(&table)),
        };
        let raw = RawDesign::deserialize(toml::de::Deserializer::from(table))
            .map_err(|e| serde_error(&ctx, e))?;
        let robot = robot::build(&ctx, &raw.robot)?;
        let joints: Vec<String> = robot.model.joint_names().to_vec();
        let model = model::build(&ctx, &raw.model, &robot)?;
        let scheduling = scheduling::build(&ctx, &raw.scheduling, joints.len(), model.input)?;
        let observer = observer::build(&ctx, &raw.observer, &model, &joints)?;
        let controller = controller::build(&ctx, &raw.controller, &model, &joints)?;
        let baselines = baselines::build(&ctx, raw.baselines.as_ref(), &joints)?;
        Ok(Design {
            path: file.to_path_buf(),
            source_text: text.to_string(),
            robot,
            model,
            scheduling,
            observer,
            controller,
            baselines,
        })
    }

    /// Number of joints `N`.
    pub fn n_joints(&self) -> usize {
        self.model.n_joints()
    }

    /// The output matrix C of `measured` (Eq. 14).
    pub fn c(&self) -> DMatrix<f64> {
        self.model.selection(&self.model.measured)
    }

    /// The regulated-output matrix C_r of `regulated` (Eq. 23).
    pub fn c_r(&self) -> DMatrix<f64> {
        self.model.selection(&self.model.regulated)
    }

    /// Key path of a matrix entry in user mode, for messages.
    pub fn entry_key(matrix: char, row: usize, col: usize) -> String {
        format!("scheduling.{matrix}[{row}][{col}]")
    }

    /// A key error about this design file (used by [`crate::LpvModel`]).
    pub fn key_error(&self, key: impl Into<String>, message: impl Into<String>) -> Error {
        let ctx = Ctx {
            file: &self.path,
            text: &self.source_text,
            index: SpanIndex::build(&self.source_text),
        };
        ctx.err(key, message)
    }
}
