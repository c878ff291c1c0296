//! The crate's error type: one enum for every fallible operation of
//! `lpv-runtime` and the crates above it (gain sets, runtime construction,
//! scenarios, simulation).
//!
//! Construction-time checks return these errors; the control step itself
//! never fails (bad data is flagged in [`crate::StepFlags`]).

use thiserror::Error;

/// Everything that can go wrong in `lpv-runtime`, `lpv-synth` or `lpv-sim`.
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
    /// A scenario file is malformed: a missing, unknown or ill-typed key, or a
    /// bad expression.
    #[error("scenario `{file}`, key `{key}`: {message}")]
    Scenario {
        /// The scenario file (or `<string>`).
        file: String,
        /// The TOML key at fault (dotted path).
        key: String,
        /// What is wrong, one sentence.
        message: String,
    },
    /// A CSV trajectory file is unreadable or malformed (a missing file,
    /// wrong column count, an unparsable or non-finite number, times that do
    /// not increase, fewer than 2 rows).
    #[error("{}", csv_message(file, *line, message))]
    Csv {
        /// The CSV file.
        file: String,
        /// The 1-based line at fault; 0 for the whole file.
        line: usize,
        /// What is wrong, one sentence.
        message: String,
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

fn csv_message(file: &str, line: usize, message: &str) -> String {
    if line == 0 {
        format!("trajectory `{file}`: {message}")
    } else {
        format!("trajectory `{file}`, line {line}: {message}")
    }
}

/// Result alias of the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
