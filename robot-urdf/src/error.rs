//! The crate's error type.

use std::fmt;

/// Everything that can go wrong in `robot-urdf`.
///
/// Parsing errors carry the name of the source (a file path, or `<string>`) and a
/// [`ParseErrorKind`] naming the element at fault; algorithm errors report a
/// dimension mismatch. No function of this crate panics on user input.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The URDF file could not be read.
    #[error("cannot read URDF file '{path}': {source}")]
    Io {
        /// The path that was opened.
        path: String,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// The URDF text is malformed or describes an unusable model.
    #[error("{source_name}: {kind}")]
    Urdf {
        /// The file path (or `<string>`) the URDF came from.
        source_name: String,
        /// What is wrong, naming the element.
        kind: ParseErrorKind,
    },
    /// An input slice or the workspace has the wrong length for the model.
    #[error("{what}: expected length {expected}, got {got}")]
    Dimension {
        /// Which argument (e.g. `"q"`, `"qd"`, `"data (built for another model)"`).
        what: &'static str,
        /// The length the model needs.
        expected: usize,
        /// The length that was passed.
        got: usize,
    },
    /// A body index outside `0..=nv`.
    #[error("body index {body} out of range: the model has bodies 0..={last}")]
    BodyIndex {
        /// The index that was passed.
        body: usize,
        /// The last valid body index (`nv`).
        last: usize,
    },
    /// The mass matrix could not be factorised (not positive definite at this
    /// configuration, or non-finite inputs).
    #[error("mass matrix is not positive definite (pivot {pivot} = {value:e}); are q and the model finite?")]
    SingularMassMatrix {
        /// The index of the failing Cholesky pivot.
        pivot: usize,
        /// The pivot value.
        value: f64,
    },
}

/// What is wrong with a URDF, naming the element at fault.
#[derive(Debug, Clone, PartialEq)]
pub enum ParseErrorKind {
    /// The XML could not be parsed (message from the XML/URDF parser).
    Xml(String),
    /// Unexpanded xacro: a `<xacro:...>` element or a `${...}` / `$(...)` substitution.
    Xacro {
        /// 1-based line of the first occurrence.
        line: usize,
        /// The offending text.
        snippet: String,
    },
    /// Two links or two joints share a name.
    Duplicate {
        /// `"link"` or `"joint"`.
        element: &'static str,
        /// The repeated name.
        name: String,
    },
    /// A joint names a link that does not exist, or `--base` / `--tip` does.
    UnknownLink {
        /// Where the name came from (e.g. `"joint 'j1' <parent>"`, `"base"`).
        referenced_by: String,
        /// The missing link name.
        name: String,
    },
    /// A link is the child of more than one joint.
    MultipleParents {
        /// The link.
        link: String,
        /// The joints claiming it as child.
        joints: Vec<String>,
    },
    /// The joints form a cycle.
    Cycle {
        /// The joints on the cycle.
        joints: Vec<String>,
    },
    /// The base/tip selection is ambiguous or impossible.
    Chain(String),
    /// A joint of a type other than revolute, continuous or fixed lies in the chain.
    UnsupportedJoint {
        /// The joint name.
        joint: String,
        /// Its type as written in the URDF.
        joint_type: String,
    },
    /// A joint axis of zero length (or non-finite).
    Axis {
        /// The joint name.
        joint: String,
        /// The axis as written.
        xyz: [f64; 3],
    },
    /// A mass that is missing (a moving body with no `<inertial>`), negative,
    /// zero with a non-zero inertia, or not finite.
    Mass {
        /// The link name.
        link: String,
        /// The explanation.
        reason: String,
    },
    /// An inertia tensor that is not positive definite, violates the triangle
    /// inequality of principal moments, or is not finite.
    Inertia {
        /// The link name.
        link: String,
        /// The explanation, with the principal moments.
        reason: String,
    },
    /// A non-finite number in an origin, or invalid joint limits.
    Value {
        /// The element (e.g. `"joint 'j1' <origin>"`).
        element: String,
        /// The explanation.
        reason: String,
    },
}

impl fmt::Display for ParseErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Xml(m) => write!(f, "malformed URDF/XML: {m}"),
            Self::Xacro { line, snippet } => write!(
                f,
                "line {line}: unexpanded xacro ('{snippet}'); run `xacro` first to produce a plain URDF"
            ),
            Self::Duplicate { element, name } => {
                write!(f, "{element} '{name}' is defined more than once")
            }
            Self::UnknownLink { referenced_by, name } => {
                write!(f, "{referenced_by} names link '{name}', which does not exist")
            }
            Self::MultipleParents { link, joints } => write!(
                f,
                "link '{link}' is the child of several joints ({}); a URDF must be a tree",
                joints.join(", ")
            ),
            Self::Cycle { joints } => {
                write!(f, "the joints {} form a cycle", joints.join(" -> "))
            }
            Self::Chain(m) => f.write_str(m),
            Self::UnsupportedJoint { joint, joint_type } => write!(
                f,
                "joint '{joint}' of type '{joint_type}' lies in the chain; only revolute, continuous and fixed joints are supported"
            ),
            Self::Axis { joint, xyz } => write!(
                f,
                "joint '{joint}' <axis xyz=\"{} {} {}\"> has zero length or is not finite",
                xyz[0], xyz[1], xyz[2]
            ),
            Self::Mass { link, reason } => write!(f, "link '{link}' <inertial><mass>: {reason}"),
            Self::Inertia { link, reason } => {
                write!(f, "link '{link}' <inertial><inertia>: {reason}")
            }
            Self::Value { element, reason } => write!(f, "{element}: {reason}"),
        }
    }
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, Error>;
