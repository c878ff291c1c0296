//! The simulator's error type: what can go wrong in a scenario or a CSV
//! trajectory, plus every error of the runtime it drives
//! ([`lpv_runtime::Error`], whose messages it shows unchanged).

use thiserror::Error;

/// Everything that can go wrong in `lpv-sim`. Messages name the file, key,
/// line or value at fault.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Error {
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
    /// The runtime (controllers, gain sets, the robot and LPV models under
    /// it) reported an error; shown as the runtime shows it.
    #[error(transparent)]
    Runtime(#[from] lpv_runtime::Error),
}

impl From<robot_urdf::Error> for Error {
    fn from(e: robot_urdf::Error) -> Self {
        Error::Runtime(e.into())
    }
}

impl From<lpv_model::Error> for Error {
    fn from(e: lpv_model::Error) -> Self {
        Error::Runtime(e.into())
    }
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
