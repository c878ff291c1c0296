//! [`Model`]: the constant data of a revolute chain.

use crate::error::{Error, Result};
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};
use std::collections::HashMap;

/// Standard gravity used by default, m/s².
pub const STANDARD_GRAVITY: f64 = 9.81;

/// Limits of one joint, read from its URDF `<limit>`.
///
/// `lower`/`upper` in rad (continuous joints: `-inf`/`+inf`), `velocity` in
/// rad/s, `effort` in N·m. A velocity or effort given as 0 (or omitted) is read
/// as "no limit" (`+inf`): urdf-rs cannot tell an omitted attribute from a 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower position limit, rad.
    pub lower: f64,
    /// Upper position limit, rad.
    pub upper: f64,
    /// Velocity limit (magnitude), rad/s.
    pub velocity: f64,
    /// Effort (torque) limit (magnitude), N·m.
    pub effort: f64,
}

/// The joint's `<dynamics damping friction>` (URDF), zero when absent.
///
/// The URDF convention (as Gazebo reads it): a viscous torque `−damping · q̇`
/// (N·m·s/rad) and a Coulomb (dry) friction of magnitude `friction` (N·m)
/// opposing the motion. robot-urdf only reads them; the dynamics algorithms
/// do not apply them (a simulator does, see `lpv_sim`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointDynamics {
    /// Viscous damping coefficient, N·m·s/rad (≥ 0).
    pub damping: f64,
    /// Coulomb friction torque magnitude, N·m (≥ 0).
    pub friction: f64,
}

/// A signed permutation matrix: column `j` is `sign[j] · e_{idx[j]}`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SignedPerm {
    pub idx: [usize; 3],
    pub sign: [f64; 3],
}

/// The fixed placement of joint `i` (internal frames, see [`Model`]).
#[derive(Debug, Clone)]
pub(crate) struct JointModel {
    /// Rotation parent (internal) frame ← joint frame at `q = 0`.
    pub rot: Matrix3<f64>,
    /// `Some` when `rot` is a signed permutation (e.g. URDF `rpy` in multiples
    /// of π/2): the algorithms then skip its multiplications.
    pub perm: Option<SignedPerm>,
    /// Origin of the joint frame in the parent (internal) frame, m.
    pub trans: Vector3<f64>,
}

/// The inertia of one merged body, in its internal frame.
#[derive(Debug, Clone)]
pub(crate) struct BodyModel {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the internal frame, m.
    pub com: Vector3<f64>,
    /// Rotational inertia about the CoM, internal axes, kg·m².
    pub inertia: Matrix3<f64>,
    /// `R_a`: coordinates in the URDF link frame = `R_a` · internal coordinates.
    /// The internal frame has the same origin and its z axis on the joint axis.
    pub frame_rot: Matrix3<f64>,
}

/// Constant data of a serial chain of revolute joints built from a URDF.
///
/// Bodies are numbered `0..=nv()`: body 0 is the fixed base (the base link and
/// everything fixed to it), body `i ≥ 1` is moved by joint `i − 1` (0-based joint
/// index `i − 1`, i.e. the `i`-th joint). Links attached by fixed joints are merged
/// into the body of their parent (mass, CoM, inertia combined with the
/// parallel-axis theorem and the rotations of the fixed joints).
///
/// The *frame of body `i`* is the URDF frame of its primary link (the child link
/// of its joint; the base link for body 0). All public positions and rotations
/// use these frames; internally each body frame is rotated so that its joint
/// axis is its z axis (a constant rotation, invisible from the API), which makes
/// every joint a rotation about z.
///
/// Gravity is a model parameter expressed in the base frame, default
/// `(0, 0, −9.81)` m/s².
#[derive(Debug, Clone)]
pub struct Model {
    pub(crate) nv: usize,
    pub(crate) joint_names: Vec<String>,
    pub(crate) limits: Vec<JointLimits>,
    pub(crate) dynamics: Vec<JointDynamics>,
    pub(crate) gravity: Vector3<f64>,
    /// `nv` joint placements.
    pub(crate) joints: Vec<JointModel>,
    /// `nv + 1` bodies (body 0 is the base: mass 0, identity frame rotation).
    pub(crate) bodies: Vec<BodyModel>,
    /// Primary link of each body (`nv + 1`).
    pub(crate) body_links: Vec<String>,
    /// Every link merged into the model: (body, placement in the body's URDF frame).
    pub(crate) links: HashMap<String, (usize, IsometryMatrix3<f64>)>,
    /// Joint axes as unit vectors in the URDF frame of the joint's body.
    pub(crate) axes: Vec<Vector3<f64>>,
    pub(crate) tip_link: String,
    pub(crate) source_name: String,
}

impl Model {
    /// Parses a URDF from a string and selects the chain `base → tip`.
    ///
    /// `base` defaults to the root link; `tip` defaults to the end of the chain
    /// when the moving joints below `base` form a single chain (otherwise the
    /// error lists the candidate tips). Errors name `<string>` as the source.
    pub fn from_urdf_str(xml: &str, base: Option<&str>, tip: Option<&str>) -> Result<Self> {
        crate::parse::build(xml, "<string>", base, tip)
    }

    /// Like [`Model::from_urdf_str`], with `source_name` (e.g. a path) used in error messages.
    pub fn from_urdf_str_named(
        xml: &str,
        source_name: &str,
        base: Option<&str>,
        tip: Option<&str>,
    ) -> Result<Self> {
        crate::parse::build(xml, source_name, base, tip)
    }

    /// Reads and parses a URDF file; errors name the file.
    pub fn from_urdf_file(
        path: impl AsRef<std::path::Path>,
        base: Option<&str>,
        tip: Option<&str>,
    ) -> Result<Self> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: name.clone(),
            source,
        })?;
        let xml = String::from_utf8(bytes).map_err(|e| Error::Urdf {
            source_name: name.clone(),
            kind: crate::error::ParseErrorKind::Xml(format!("not UTF-8 text: {e}")),
        })?;
        crate::parse::build(&xml, &name, base, tip)
    }

    /// Number of degrees of freedom `N` (revolute and continuous joints in the chain).
    pub fn nv(&self) -> usize {
        self.nv
    }

    /// Names of the `N` joints, base to tip.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// Limits of the `N` joints (rad, rad/s, N·m), base to tip.
    pub fn joint_limits(&self) -> &[JointLimits] {
        &self.limits
    }

    /// The `<dynamics damping friction>` of the `N` joints, base to tip (zero
    /// where the URDF has none).
    pub fn joint_dynamics(&self) -> &[JointDynamics] {
        &self.dynamics
    }

    /// Gravity acceleration in the base frame, m/s² (default `(0, 0, −9.81)`).
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Sets the gravity acceleration in the base frame, m/s².
    pub fn set_gravity(&mut self, g: Vector3<f64>) {
        self.gravity = g;
    }

    /// The primary link of each body `0..=N` (the base link, then the child link
    /// of each joint).
    pub fn link_names(&self) -> &[String] {
        &self.body_links
    }

    /// The base link name.
    pub fn base_link(&self) -> &str {
        &self.body_links[0]
    }

    /// The tip link name (the link the chain was selected to end at; it may be
    /// fixed to the last moving body).
    pub fn tip_link(&self) -> &str {
        &self.tip_link
    }

    /// The source the model was read from (a file path, or `<string>`).
    pub fn source_name(&self) -> &str {
        &self.source_name
    }

    /// The body a link belongs to (links fixed to a body belong to it), or `None`
    /// if the link is not part of the model.
    pub fn body_index(&self, link: &str) -> Option<usize> {
        self.links.get(link).map(|(b, _)| *b)
    }

    /// The body a link belongs to and the link's frame placement in that body's
    /// frame (identity for a body's primary link).
    pub fn link_placement(&self, link: &str) -> Option<(usize, IsometryMatrix3<f64>)> {
        self.links.get(link).copied()
    }

    fn check_body(&self, body: usize) -> Result<&BodyModel> {
        self.bodies.get(body).ok_or(Error::BodyIndex {
            body,
            last: self.nv,
        })
    }

    /// Mass of the merged body, kg (0 for the base, whose mass plays no role).
    pub fn body_mass(&self, body: usize) -> Result<f64> {
        Ok(self.check_body(body)?.mass)
    }

    /// Centre of mass of the merged body in the body's frame, m.
    pub fn body_com(&self, body: usize) -> Result<Vector3<f64>> {
        let b = self.check_body(body)?;
        Ok(b.frame_rot * b.com)
    }

    /// Rotational inertia of the merged body about its CoM, in the body frame's
    /// axes, kg·m².
    pub fn body_inertia(&self, body: usize) -> Result<Matrix3<f64>> {
        let b = self.check_body(body)?;
        Ok(b.frame_rot * b.inertia * b.frame_rot.transpose())
    }

    /// Axis of joint `j` (0-based) as a unit vector in the frame of body `j + 1`
    /// (the URDF `<axis>`, normalised).
    pub fn joint_axis(&self, joint: usize) -> Option<Vector3<f64>> {
        self.axes.get(joint).copied()
    }

    /// Placement of joint `j`'s frame (at `q_j = 0`) in the frame of body `j`
    /// (the composition of the fixed joints' and the joint's `<origin>`).
    pub fn joint_placement(&self, joint: usize) -> Option<IsometryMatrix3<f64>> {
        let jm = self.joints.get(joint)?;
        let ra_parent = &self.bodies[joint].frame_rot;
        let ra_child = &self.bodies[joint + 1].frame_rot;
        let rot = ra_parent * jm.rot * ra_child.transpose();
        let trans = ra_parent * jm.trans;
        Some(IsometryMatrix3::from_parts(
            Translation3::from(trans),
            Rotation3::from_matrix_unchecked(rot),
        ))
    }
}
