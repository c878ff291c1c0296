//! The crate's error type.

use thiserror::Error;

/// Everything that can go wrong while writing, solving, verifying or
/// exporting an LMI problem.
///
/// Shapes are printed as `rows×cols`. The type is `Clone` because an
/// [`Expr`](crate::Expr) built with operators carries its first error along
/// until a fallible call (such as [`Problem::add`](crate::Problem::add))
/// reports it.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// An error in one named constraint (the label says which).
    #[error("constraint \"{label}\": {source}")]
    Constraint {
        /// The constraint's label.
        label: String,
        /// What is wrong with it.
        source: Box<Error>,
    },
    /// Two operands of an operation have incompatible shapes.
    #[error("shape mismatch in {op}: left operand is {}×{}, right operand is {}×{}", left.0, left.1, right.0, right.1)]
    ShapeMismatch {
        /// The operation, e.g. `"addition"`, `"product"`.
        op: &'static str,
        /// Shape of the left operand (rows, cols).
        left: (usize, usize),
        /// Shape of the right operand (rows, cols).
        right: (usize, usize),
    },
    /// A matrix that must be square is not.
    #[error("{what} must be square, but it is {}×{}", shape.0, shape.1)]
    NotSquare {
        /// What was expected to be square.
        what: String,
        /// Its shape (rows, cols).
        shape: (usize, usize),
    },
    /// A matrix that must be symmetric is not.
    #[error(
        "{what} must be symmetric, but entry ({row},{col}) differs from its mirror by {diff:e}"
    )]
    NotSymmetric {
        /// What was expected to be symmetric.
        what: String,
        /// Row of the worst asymmetry (0-based).
        row: usize,
        /// Column of the worst asymmetry (0-based).
        col: usize,
        /// Size of the worst asymmetry (largest difference of any coefficient).
        diff: f64,
    },
    /// The product of two expressions that both depend on decision variables
    /// is not affine.
    #[error("product of two non-constant expressions ({}×{} and {}×{}) is not affine", left.0, left.1, right.0, right.1)]
    NotAffine {
        /// Shape of the left factor.
        left: (usize, usize),
        /// Shape of the right factor.
        right: (usize, usize),
    },
    /// Expressions built from variables of two different [`Problem`](crate::Problem)s were combined.
    #[error("{what}: the expression uses variables of another problem")]
    ForeignExpression {
        /// Where it happened.
        what: String,
    },
    /// A block matrix is laid out inconsistently.
    #[error("block matrix: {detail}")]
    BlockLayout {
        /// What is wrong, naming the block (0-based block row, block column).
        detail: String,
    },
    /// An argument is out of its admissible range.
    #[error("invalid argument {name} = {value}: {reason}")]
    InvalidArgument {
        /// Argument name.
        name: String,
        /// Its value, printed.
        value: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A constant contains NaN or an infinity.
    #[error("{what} contains a non-finite value at ({row},{col})")]
    NonFinite {
        /// What contained it.
        what: String,
        /// Row of the first non-finite entry.
        row: usize,
        /// Column of the first non-finite entry.
        col: usize,
    },
    /// A point (vector of scalar decision values) has the wrong length.
    #[error("point has {got} scalar values but the problem has {expected} scalar variables")]
    PointLength {
        /// Number of scalar variables of the problem.
        expected: usize,
        /// Length of the given point.
        got: usize,
    },
    /// The expression is not a single decision variable (needed to assign a value to it).
    #[error("{what}: expression is not a single decision variable")]
    NotAVariable {
        /// Where it happened.
        what: String,
    },
    /// Clarabel rejected the problem data or the settings.
    #[error("Clarabel rejected the problem: {message}")]
    Solver {
        /// Clarabel's message.
        message: String,
    },
    /// The problem was not solved, so it has no values (e.g. asking a primal
    /// infeasible result for its solution).
    #[error("no solution: the solver reported {status}")]
    NoSolution {
        /// The solver outcome, printed.
        status: String,
    },
    /// Writing an export failed.
    #[error("I/O error while writing {what}: {message}")]
    Io {
        /// What was being written.
        what: String,
        /// The OS message.
        message: String,
    },
    /// A dense decomposition (faer) failed to converge.
    #[error("eigen-decomposition of {what} did not converge")]
    Decomposition {
        /// What was decomposed.
        what: String,
    },
}

impl Error {
    /// [`Error::InvalidArgument`]: the argument `name` is `value` (printed),
    /// which is invalid because of `reason`.
    pub fn invalid_argument(name: &str, value: impl std::fmt::Display, reason: &str) -> Error {
        Error::InvalidArgument {
            name: name.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

/// Result alias of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
