//! The crate's error type: one enum for every fallible operation of
//! `lpv-runtime` and of `lpv-synth` (gain sets, controller files, runtime
//! construction). The simulator's scenarios and trajectories have their own
//! (`lpv_sim::Error`, which wraps this one).
//!
//! Construction-time checks return these errors; the control step itself
//! never fails (bad data is flagged in [`crate::StepFlags`]).

use thiserror::Error;

/// Everything that can go wrong in `lpv-runtime` or `lpv-synth`.
/// Messages name the file, key, element or value at fault.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read or written.
    #[error("cannot access `{path}`: {source}")]
    Io {
        /// The path as given.
        path: String,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// A controller file (controller.json) is not valid JSON, misses a key,
    /// has an unknown one, or has a value of the wrong type or out of range.
    #[error("controller file `{file}`, key `{key}`: {message}")]
    ControllerFile {
        /// The file (or `<string>`).
        file: String,
        /// The JSON key path at fault, e.g. `plant.a[2][0][1]` (`.` for the root).
        key: String,
        /// What is wrong, one sentence.
        message: String,
    },
    /// A gain set is inconsistent with itself or with the robot / LPV model it
    /// is used with (wrong matrix shape, vertex count, non-finite entry...).
    #[error("gain set: {what}")]
    GainSet {
        /// What is inconsistent, naming the matrix and index.
        what: String,
    },
    /// Two objects handed to a constructor disagree in size.
    #[error("dimension mismatch for {what}: expected {expected}, got {got}")]
    Dimension {
        /// What was being checked.
        what: String,
        /// Expected size.
        expected: usize,
        /// Size found.
        got: usize,
    },
    /// A value is outside what the operation accepts.
    #[error("invalid {what}: {message}")]
    Invalid {
        /// The parameter or setting at fault.
        what: String,
        /// Why it is rejected.
        message: String,
    },
    /// The robot dynamics library reported an error.
    #[error("robot model: {0}")]
    Robot(#[from] robot_urdf::Error),
    /// The LPV model library reported an error.
    #[error("LPV model: {0}")]
    Model(#[from] lpv_model::Error),
    /// A numerical procedure failed (a Riccati iteration that did not
    /// converge, a singular matrix where an inverse is needed).
    #[error("numerical failure in {what}: {message}")]
    Numerical {
        /// The procedure.
        what: String,
        /// What happened.
        message: String,
    },
}

/// Result alias of the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
