//! Simulation scenarios: joint references (expressions of time, or a CSV
//! trajectory) and an exogenous force as expressions of time, read from TOML
//! (the paper's Appendix D ships in `scenarios/`).
//!
//! # File format
//!
//! ```toml
//! name = "T.2 curves x F.1 mass"
//! description = "free text"
//! duration = 60.0                 # s
//!
//! [params]                        # optional named constants for the expressions
//! t_on = 25.0
//!
//! [reference]                     # one expression per joint, rad
//! q = ["0.7*q1_max*sin(0.04*t)", "0.7*q2_max*sin(0.08*t - 26e-4*t^2)"]
//! # or, instead of q, a trajectory file (see below):
//! # csv = "trajectory.csv"        # relative to this scenario file
//! # spline = "not-a-knot"         # optional, or "clamped"
//!
//! [force]                         # optional: an exogenous force on one link
//! link = "head_2_link"            # optional, default: the tip link of the chain
//! point = "com"                   # "com" (CoM of the link's body) or [x, y, z] m in the link frame
//! magnitude = "9.81*clamp(t - t_on, 0, 1)"   # |F|, N
//! angle_deg = "0"                 # orientation, degrees from the downward vertical
//! plane_axis = [1.0, 0.0, 0.0]    # optional, base-frame axis the angle turns towards
//!
//! [initial]                       # optional, default: at rest at q = 0
//! q = [0.0, 0.0]                  # rad
//! qd = [0.0, 0.0]                 # rad/s
//!
//! [noise]                         # optional, default: the design's sensor noise
//! sigma_position = 1e-4           # rad
//! sigma_velocity = 3e-4           # rad/s
//!
//! [plant]                         # optional: the simulated robot, apart from the design's model
//! urdf = "../models/tiago_head_pal.urdf"  # relative to the scenario file; default: the design's robot
//! base = "torso_lift_link"        # optional, default: the design's base and tip
//! tip = "head_2_link"
//! joint_dynamics = true           # apply the URDF's <dynamics damping friction> (default false)
//! delay = "10 ms"                 # measurement-to-torque delay, a multiple of Ts (default 0)
//! effort_limits = "urdf"          # "none" (default), "urdf" (<limit effort>), or [N*m per joint]
//! joints = { head_1_joint = { friction = "0.5 N*m" } }   # optional per-joint overrides: damping, friction, effort
//!
//! [plant.servo]                   # optional: the PD of `pd` and `pd-ac` runs inside the servo
//! period = "1 ms"                 # its own rate, a multiple of the plant step (default: the plant step)
//! encoder_ticks = 4096            # optional: quantise the servo's encoder to 2π/ticks rad
//! ```
//!
//! With no `[plant]` section the plant is the design's own model, an ideal
//! torque source with no delay (the simulator's historical plant,
//! bit-identical). What each `[plant]` key does to the simulation is in
//! [`crate`]'s docs; [`PlantSpec`] holds the parsed section.
//!
//! Expressions are evalexpr syntax over the time `t` (s), compiled once (see
//! [`TimeExpr`]); names available: `t`, `pi`, `deg` (= π/180), the joint
//! limits `q1_min`, `q1_max`, `q2_min`, … (rad, from the design's state box),
//! and every key of `[params]`.
//!
//! # The reference and its derivatives
//!
//! `reference.q` gives one expression per joint (rad). `reference.csv`
//! names instead a CSV trajectory, columns `t, q1..qN` with a header row,
//! `t` in s and the positions in rad, resolved against the scenario file's
//! directory ([`Scenario::from_file`]; against the current directory for
//! [`Scenario::from_toml_str`]); it is interpolated by a cubic spline
//! (not-a-knot ends by default, `spline = "clamped"` for zero end
//! velocities) and held at its ends ([`Trajectory`]). A malformed file is an
//! error naming the scenario, the key `reference.csv`, the CSV file and its
//! line. Without `[initial] q`, a CSV scenario starts at rest at the
//! trajectory's position at t = 0 (an expression scenario at q = 0).
//!
//! The controllers that need the reference's derivatives (computed torque)
//! get them from [`Scenario::reference_derivatives_into`]: for a CSV
//! trajectory the spline's own derivatives; for expressions central
//! differences with step [`DERIVATIVE_STEP`] (1e-4 s: truncation and
//! rounding errors both about 1e-8 relative for the smooth references of
//! `scenarios/`). A discontinuous expression (a step) gives a velocity and
//! acceleration spike over that ±1e-4 s, i.e. at one control instant.
//!
//! # Force orientation
//!
//! The force direction is `d(φ) = cos φ · ĝ + sin φ · ĥ`, where `ĝ` is the unit
//! vector of gravity in the base frame (straight down) and `ĥ` is `plane_axis`
//! made orthogonal to `ĝ` and normalised. So `φ = 0` is a hanging mass (the
//! paper's F.1), and `φ` is measured from the base's vertical axis in the
//! vertical plane that contains `plane_axis` (for the TIAGo head: the plane
//! spanned by the base's Z and X axes; positive angles lean the force towards
//! +X, i.e. forward). This is our reading of the paper's "orientation w.r.t.
//! the vertical axis of the manipulator base"; the paper does not name the
//! plane.

mod expr;
mod load;
mod plant;
mod trajectory;

pub use expr::TimeExpr;
pub use plant::{EffortLimits, JointOverride, PlantSpec, ServoSpec};
pub use trajectory::{SplineEnds, Trajectory};

/// Step of the central differences that give the derivatives of an
/// expression reference, s (module docs).
pub const DERIVATIVE_STEP: f64 = 1e-4;

/// The joint reference of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// One compiled expression of time per joint, rad (`reference.q`).
    Expressions(Vec<TimeExpr>),
    /// A CSV trajectory, splined (`reference.csv`).
    Csv(Trajectory),
}

impl Reference {
    /// Number of joints.
    pub fn len(&self) -> usize {
        match self {
            Reference::Expressions(e) => e.len(),
            Reference::Csv(t) => t.n_joints(),
        }
    }

    /// Whether it has no joint.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Where on the link the force acts.
#[derive(Debug, Clone, PartialEq)]
pub enum ForcePoint {
    /// The centre of mass of the link's (merged) body — the paper's "CoG of the second link".
    Com,
    /// A point fixed in the link's URDF frame, m.
    Point([f64; 3]),
}

/// The exogenous force of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceSpec {
    /// The link it acts on; `None` = the tip link of the chain.
    pub link: Option<String>,
    /// Point of application.
    pub point: ForcePoint,
    /// `|F|(t)`, N.
    pub magnitude: TimeExpr,
    /// Orientation `φ(t)`, degrees from the downward vertical.
    pub angle_deg: TimeExpr,
    /// Base-frame axis towards which positive angles turn the force.
    pub plane_axis: [f64; 3],
}

/// A compiled scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Short name.
    pub name: String,
    /// Free-text description.
    pub description: String,
    /// Where it was read from (`<string>` if from text).
    pub source: String,
    /// Duration, s.
    pub duration: f64,
    /// The joint reference (expressions or a CSV trajectory), rad.
    pub reference: Reference,
    /// The exogenous force, if any.
    pub force: Option<ForceSpec>,
    /// Initial joint positions, rad.
    pub initial_q: Vec<f64>,
    /// Initial joint velocities, rad/s.
    pub initial_qd: Vec<f64>,
    /// Position-sensor noise standard deviation override, rad (`None`: the design's σ_p).
    pub sigma_position: Option<f64>,
    /// Velocity-sensor noise standard deviation override, rad/s (`None`: the design's σ_v).
    pub sigma_velocity: Option<f64>,
    /// The `[plant]` section; `None`: the design's model, ideal actuators, no delay.
    pub plant: Option<PlantSpec>,
}

/// Joint limits the expressions may name (`q1_min`, `q1_max`, ...), rad.
#[derive(Debug, Clone, PartialEq)]
pub struct JointBox {
    /// Lower position limits, rad.
    pub lower: Vec<f64>,
    /// Upper position limits, rad.
    pub upper: Vec<f64>,
}

impl Scenario {
    /// Number of joints the scenario is written for.
    pub fn n_joints(&self) -> usize {
        self.reference.len()
    }

    /// Writes the joint references `q_r(t)` (rad) into `out`. No allocation.
    pub fn reference_into(&self, t: f64, out: &mut [f64]) {
        match &self.reference {
            Reference::Expressions(exprs) => {
                for (o, e) in out.iter_mut().zip(exprs) {
                    *o = e.eval(t);
                }
            }
            Reference::Csv(traj) => traj.positions(t, out),
        }
    }

    /// Writes `q_r(t)` (rad), `q̇_r(t)` (rad/s) and `q̈_r(t)` (rad/s²) (module
    /// docs: the spline's derivatives, or central differences of the
    /// expressions with step [`DERIVATIVE_STEP`]). No allocation.
    pub fn reference_derivatives_into(
        &self,
        t: f64,
        q: &mut [f64],
        qd: &mut [f64],
        qdd: &mut [f64],
    ) {
        match &self.reference {
            Reference::Expressions(exprs) => {
                let h = DERIVATIVE_STEP;
                for (i, e) in exprs.iter().enumerate() {
                    let (a, b, c) = (e.eval(t - h), e.eval(t), e.eval(t + h));
                    if let Some(o) = q.get_mut(i) {
                        *o = b;
                    }
                    if let Some(o) = qd.get_mut(i) {
                        *o = (c - a) / (2.0 * h);
                    }
                    if let Some(o) = qdd.get_mut(i) {
                        *o = (c - 2.0 * b + a) / (h * h);
                    }
                }
            }
            Reference::Csv(traj) => traj.eval(t, q, qd, qdd),
        }
    }

    /// The force vector in the base frame at time `t` (N), for gravity
    /// direction `down` (unit, base frame). Zero if the scenario has no force.
    pub fn force_vector(&self, t: f64, down: [f64; 3]) -> [f64; 3] {
        let Some(f) = &self.force else {
            return [0.0; 3];
        };
        let mag = f.magnitude.eval(t);
        if mag == 0.0 {
            return [0.0; 3];
        }
        let phi = f.angle_deg.eval(t).to_radians();
        let h = horizontal(f.plane_axis, down);
        let (s, c) = phi.sin_cos();
        [
            mag * (c * down[0] + s * h[0]),
            mag * (c * down[1] + s * h[1]),
            mag * (c * down[2] + s * h[2]),
        ]
    }
}

/// `axis` made orthogonal to `down` and normalised (falls back to a base axis
/// if `axis` is parallel to `down`).
fn horizontal(axis: [f64; 3], down: [f64; 3]) -> [f64; 3] {
    let proj = |a: [f64; 3]| {
        let d = a[0] * down[0] + a[1] * down[1] + a[2] * down[2];
        let v = [a[0] - d * down[0], a[1] - d * down[1], a[2] - d * down[2]];
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        (v, n)
    };
    for cand in [axis, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        let (v, n) = proj(cand);
        if n > 1e-9 {
            return [v[0] / n, v[1] / n, v[2] / n];
        }
    }
    [1.0, 0.0, 0.0]
}

#[cfg(test)]
mod tests;
