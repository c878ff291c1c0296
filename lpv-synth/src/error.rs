//! The error type of the synthesis module.

/// Why a synthesis failed.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// A design value is missing, out of range or inconsistent (names the key or value).
    #[error("{0}")]
    Input(String),
    /// The LMI modelling layer rejected a construction (an internal inconsistency,
    /// e.g. a shape mismatch), with the problem it happened in.
    #[error("{problem}: building the LMI problem failed: {source}")]
    Lmi {
        /// Problem name (`ruio`, `shifting`, `static_fast`, …).
        problem: String,
        /// The modelling layer's error.
        #[source]
        source: lmi_core::Error,
    },
    /// The LMI problem has no solution (or the solver could not find one).
    #[error("{problem} ({formulation}) is infeasible: {status}; to relax it: {relax}")]
    Infeasible {
        /// Problem name (`ruio`, `shifting`, `static_fast`, …).
        problem: String,
        /// Formulation (e.g. `per_vertex, Polya r = 5`).
        formulation: String,
        /// The solver's status, or the structural reason found before solving.
        status: String,
        /// What the user may relax.
        relax: String,
    },
    /// The solver returned a solution, but the a-posteriori verification failed.
    #[error("{problem} ({formulation}) was solved but is not certified: {detail}")]
    NotCertified {
        /// Problem name.
        problem: String,
        /// Formulation.
        formulation: String,
        /// The constraint or check that failed, with its margin.
        detail: String,
    },
}
