//! The error type of `lpv-model`.

use std::path::PathBuf;

/// Everything that can go wrong in `lpv-model`. Messages name the file, the
/// key path (`model.q_min[1]`), and for expressions the column.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The design file could not be read.
    #[error("cannot read design file {}: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The design file is not valid TOML.
    #[error("{}:{line}:{column}: TOML syntax error: {message}", file.display())]
    Syntax {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the TOML parser says.
        message: String,
    },
    /// A key of the design file is missing, unknown, or has a bad value.
    #[error("{}{}: key `{key}`: {message}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Key {
        /// The file.
        file: PathBuf,
        /// The key path, e.g. `model.q_min[1]` or `scheduling.param[0].expr`.
        key: String,
        /// 1-based line of the key, when known.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// An expression in the design file does not compile.
    #[error("{}: key `{key}`: expression `{expr}`, column {column}: {message}", file.display())]
    Expr {
        /// The file.
        file: PathBuf,
        /// The key path of the expression (parameter or matrix entry).
        key: String,
        /// The expression as written.
        expr: String,
        /// 1-based character column in the expression.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// The URDF named by the design could not be loaded.
    #[error("{}: key `robot.urdf`: {source}", file.display())]
    Robot {
        /// The design file.
        file: PathBuf,
        /// The error from `robot-urdf`.
        #[source]
        source: robot_urdf::Error,
    },
    /// A dynamics evaluation failed (e.g. a singular mass matrix at a state).
    #[error("robot dynamics: {0}")]
    Dynamics(#[from] robot_urdf::Error),
    /// A slice or matrix of the wrong size was passed to a function.
    #[error("{what}: expected length {expected}, got {got}")]
    Dimension {
        /// What was passed.
        what: &'static str,
        /// The length expected.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A value is invalid for a reason the message explains.
    #[error("{0}")]
    Invalid(String),
}

impl Error {
    /// `Ok` if `got == expected`, else [`Error::Dimension`] naming `what`.
    pub(crate) fn check_len(what: &'static str, expected: usize, got: usize) -> Result<()> {
        if got == expected {
            Ok(())
        } else {
            Err(Error::Dimension {
                what,
                expected,
                got,
            })
        }
    }
}

/// Result with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
