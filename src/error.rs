//! The CLI's error type and its mapping to exit codes.

use std::fmt;
use std::path::Path;

/// What kind of failure ended a command; decides the exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// Bad file, bad flag, bad value: exit code 2.
    Input,
    /// The LMI design is infeasible: exit code 3.
    Infeasible,
    /// Solved, but a-posteriori verification failed: exit code 4.
    NotCertified,
    /// Anything else (I/O, internal): exit code 1.
    Other,
}

/// An error printed by the CLI as one sentence naming what is at fault.
#[derive(Debug)]
pub struct CliError {
    /// The kind, which decides the exit code.
    pub kind: ErrorKind,
    /// The message, one sentence that names the file, element or value at fault.
    pub message: String,
}

impl CliError {
    /// An input error (exit code 2).
    pub fn input(message: impl Into<String>) -> Self {
        Self {
            kind: ErrorKind::Input,
            message: message.into(),
        }
    }
    /// An infeasible design (exit code 3).
    pub fn infeasible(message: impl Into<String>) -> Self {
        Self {
            kind: ErrorKind::Infeasible,
            message: message.into(),
        }
    }
    /// Solved but not certified (exit code 4).
    pub fn not_certified(message: impl Into<String>) -> Self {
        Self {
            kind: ErrorKind::NotCertified,
            message: message.into(),
        }
    }
    /// Any other failure (exit code 1).
    pub fn other(message: impl Into<String>) -> Self {
        Self {
            kind: ErrorKind::Other,
            message: message.into(),
        }
    }
    /// A file or directory the command writes could not be written (exit
    /// code 1): `cannot write PATH: ERROR`.
    pub fn cannot_write(path: &Path, error: impl fmt::Display) -> Self {
        Self::other(format!("cannot write {}: {error}", path.display()))
    }
    /// A file or directory the command writes could not be created (exit
    /// code 1): `cannot create PATH: ERROR`.
    pub fn cannot_create(path: &Path, error: impl fmt::Display) -> Self {
        Self::other(format!("cannot create {}: {error}", path.display()))
    }
    /// The process exit code for this error.
    pub fn exit_code(&self) -> u8 {
        match self.kind {
            ErrorKind::Input => 2,
            ErrorKind::Infeasible => 3,
            ErrorKind::NotCertified => 4,
            ErrorKind::Other => 1,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for CliError {}
