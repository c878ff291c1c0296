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
mod trajectory;

pub use expr::TimeExpr;
pub use trajectory::{SplineEnds, Trajectory};

use lpv_runtime::error::{Error, Result};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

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

/// The plant's effort (torque) limits, applied to the torque it receives.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum EffortLimits {
    /// No limit of the plant's own (the controllers' Eq. (29) saturation only).
    #[default]
    None,
    /// The plant URDF's `<limit effort>` per joint.
    Urdf,
    /// One limit per joint, N·m.
    Values(Vec<f64>),
}

/// A per-joint override of the plant's URDF values (`[plant] joints`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointOverride {
    /// Viscous damping, N·m·s/rad.
    pub damping: Option<f64>,
    /// Coulomb friction magnitude, N·m.
    pub friction: Option<f64>,
    /// Effort limit, N·m (used when `effort_limits` is not `"none"`).
    pub effort: Option<f64>,
}

/// The servo loop of `[plant.servo]`: the PD of the `pd` and `pd-ac`
/// controllers runs inside the plant (the servo), on its own encoder and at
/// its own rate, and its torque is not known to the observers.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ServoSpec {
    /// The servo's period, s; `None`: the plant's integration step.
    pub period: Option<f64>,
    /// Encoder resolution, ticks per revolution; `None`: the true angle.
    pub encoder_ticks: Option<f64>,
}

/// A scenario's `[plant]` section: how the simulated robot differs from the
/// design's model. The controllers always keep the design's model.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlantSpec {
    /// The plant's URDF (resolved against the scenario file's directory);
    /// `None`: the design's robot model.
    pub urdf: Option<std::path::PathBuf>,
    /// The plant chain's base link; `None`: the design's.
    pub base: Option<String>,
    /// The plant chain's tip link; `None`: the design's.
    pub tip: Option<String>,
    /// Apply the URDF's `<dynamics damping friction>` (viscous + Coulomb).
    pub joint_dynamics: bool,
    /// Measurement-to-torque delay, s: the torque computed from the
    /// measurement at `t_k` is applied from `t_{k+d}`, `d = delay / Ts`.
    pub delay: f64,
    /// The plant's own effort limits.
    pub effort_limits: EffortLimits,
    /// Per-joint overrides, by URDF joint name.
    pub joints: BTreeMap<String, JointOverride>,
    /// The servo loop, if the PD runs inside the servo.
    pub servo: Option<ServoSpec>,
}

impl PlantSpec {
    /// The delay in control periods for a sampling time `ts` (s); an error
    /// naming `plant.delay` (in file `file`) if it is not a multiple of `ts`.
    pub fn delay_steps(&self, ts: f64, file: &str) -> Result<usize> {
        let d = self.delay / ts;
        let k = d.round();
        if !(d.is_finite() && d >= 0.0) || (d - k).abs() > 1e-6 {
            return Err(Error::Scenario {
                file: file.to_string(),
                key: "plant.delay".into(),
                message: format!(
                    "{} ms is not a multiple of the design's sampling time Ts = {} ms",
                    self.delay * 1e3,
                    ts * 1e3
                ),
            });
        }
        Ok(k as usize)
    }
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

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    description: Option<String>,
    duration: f64,
    #[serde(default)]
    params: BTreeMap<String, f64>,
    reference: RawReference,
    force: Option<RawForce>,
    initial: Option<RawInitial>,
    noise: Option<RawNoise>,
    plant: Option<RawPlant>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlant {
    urdf: Option<String>,
    base: Option<String>,
    tip: Option<String>,
    joint_dynamics: Option<bool>,
    delay: Option<toml::Value>,
    effort_limits: Option<toml::Value>,
    joints: Option<BTreeMap<String, RawJointOverride>>,
    servo: Option<RawServo>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJointOverride {
    damping: Option<toml::Value>,
    friction: Option<toml::Value>,
    effort: Option<toml::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawServo {
    period: Option<toml::Value>,
    encoder_ticks: Option<toml::Value>,
}

/// A quantity (number in SI or a string with a unit) of a `[plant]` key, ≥ 0.
fn plant_quantity(
    v: &toml::Value,
    dim: lpv_model::units::Dimension,
    file: &str,
    key: &str,
) -> Result<f64> {
    let err = |message: String| Error::Scenario {
        file: file.to_string(),
        key: key.to_string(),
        message,
    };
    let x = match v {
        toml::Value::Float(x) => *x,
        toml::Value::Integer(i) => *i as f64,
        toml::Value::String(s) => {
            lpv_model::units::parse_quantity(s, dim).map_err(|e| err(format!("`{s}`: {e}")))?
        }
        other => return Err(err(format!("must be {dim}, got {other}"))),
    };
    if !(x.is_finite() && x >= 0.0) {
        return Err(err(format!("must be a finite value >= 0 ({dim}), got {x}")));
    }
    Ok(x)
}

fn parse_plant(raw: RawPlant, source: &str) -> Result<PlantSpec> {
    use lpv_model::units::Dimension;
    let err = |key: &str, message: String| Error::Scenario {
        file: source.to_string(),
        key: key.to_string(),
        message,
    };
    let urdf = raw.urdf.map(|u| {
        let p = std::path::PathBuf::from(&u);
        if p.is_absolute() {
            p
        } else {
            std::path::Path::new(source)
                .parent()
                .map_or(p.clone(), |d| d.join(&p))
        }
    });
    let delay = match &raw.delay {
        None => 0.0,
        Some(v) => plant_quantity(v, Dimension::Time, source, "plant.delay")?,
    };
    let effort_limits = match &raw.effort_limits {
        None => EffortLimits::None,
        Some(toml::Value::String(s)) if s == "none" => EffortLimits::None,
        Some(toml::Value::String(s)) if s == "urdf" => EffortLimits::Urdf,
        Some(toml::Value::Array(a)) => {
            let mut v = Vec::with_capacity(a.len());
            for (i, x) in a.iter().enumerate() {
                let e = plant_quantity(
                    x,
                    Dimension::Torque,
                    source,
                    &format!("plant.effort_limits[{i}]"),
                )?;
                if e == 0.0 {
                    return Err(err(
                        &format!("plant.effort_limits[{i}]"),
                        "an effort limit must be > 0 N*m".into(),
                    ));
                }
                v.push(e);
            }
            EffortLimits::Values(v)
        }
        Some(other) => {
            return Err(err(
                "plant.effort_limits",
                format!("must be \"none\", \"urdf\" or one torque per joint, got {other}"),
            ))
        }
    };
    let mut joints = BTreeMap::new();
    for (name, j) in raw.joints.unwrap_or_default() {
        let key = |k: &str| format!("plant.joints.{name}.{k}");
        let q = |v: &Option<toml::Value>, dim: Dimension, k: &str| -> Result<Option<f64>> {
            v.as_ref()
                .map(|v| plant_quantity(v, dim, source, &key(k)))
                .transpose()
        };
        let o = JointOverride {
            damping: q(&j.damping, Dimension::Damping, "damping")?,
            friction: q(&j.friction, Dimension::Torque, "friction")?,
            effort: q(&j.effort, Dimension::Torque, "effort")?,
        };
        if o.effort == Some(0.0) {
            return Err(err(
                &key("effort"),
                "an effort limit must be > 0 N*m".into(),
            ));
        }
        joints.insert(name, o);
    }
    let servo = match raw.servo {
        None => None,
        Some(sv) => {
            let period = match &sv.period {
                None => None,
                Some(v) => {
                    let p = plant_quantity(v, Dimension::Time, source, "plant.servo.period")?;
                    if p == 0.0 {
                        return Err(err("plant.servo.period", "must be > 0 s".into()));
                    }
                    Some(p)
                }
            };
            let encoder_ticks = match &sv.encoder_ticks {
                None => None,
                Some(v) => {
                    let t = plant_quantity(
                        v,
                        Dimension::Dimensionless,
                        source,
                        "plant.servo.encoder_ticks",
                    )?;
                    if t < 1.0 {
                        return Err(err(
                            "plant.servo.encoder_ticks",
                            format!("must be at least 1 tick per revolution, got {t}"),
                        ));
                    }
                    Some(t)
                }
            };
            Some(ServoSpec {
                period,
                encoder_ticks,
            })
        }
    };
    Ok(PlantSpec {
        urdf,
        base: raw.base,
        tip: raw.tip,
        joint_dynamics: raw.joint_dynamics.unwrap_or(false),
        delay,
        effort_limits,
        joints,
        servo,
    })
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawReference {
    q: Option<Vec<String>>,
    csv: Option<String>,
    spline: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawForce {
    link: Option<String>,
    point: Option<toml::Value>,
    magnitude: String,
    angle_deg: Option<String>,
    plane_axis: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInitial {
    q: Option<Vec<f64>>,
    qd: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNoise {
    sigma_position: Option<f64>,
    sigma_velocity: Option<f64>,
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
    /// Reads and compiles a scenario file for a robot whose joint limits are
    /// `limits`. A `reference.csv` path is resolved against the file's directory.
    pub fn from_file(path: impl AsRef<std::path::Path>, limits: &JointBox) -> Result<Scenario> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: name.clone(),
            source,
        })?;
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        Self::from_toml_str_in(&text, &name, dir, limits)
    }

    /// Parses and compiles a scenario from TOML text; `source` names it in
    /// errors. A relative `reference.csv` path is resolved against the
    /// current directory.
    pub fn from_toml_str(text: &str, source: &str, limits: &JointBox) -> Result<Scenario> {
        Self::from_toml_str_in(text, source, Path::new("."), limits)
    }

    /// As [`Scenario::from_toml_str`], with a relative `reference.csv` path
    /// resolved against `dir`.
    pub fn from_toml_str_in(
        text: &str,
        source: &str,
        dir: &Path,
        limits: &JointBox,
    ) -> Result<Scenario> {
        let err = |key: &str, message: String| Error::Scenario {
            file: source.to_string(),
            key: key.to_string(),
            message,
        };
        let raw: RawScenario = toml::from_str(text).map_err(|e| {
            let msg = e.message().to_string();
            let span = e.span().map(|s| {
                let line = text[..s.start.min(text.len())].lines().count().max(1);
                format!(" (line {line})")
            });
            err("(file)", format!("{msg}{}", span.unwrap_or_default()))
        })?;
        let n = limits.lower.len();
        if limits.upper.len() != n {
            return Err(Error::Dimension {
                what: "joint limit box".into(),
                expected: n,
                got: limits.upper.len(),
            });
        }
        if !(raw.duration.is_finite() && raw.duration > 0.0) {
            return Err(err(
                "duration",
                format!("must be a positive number of seconds, got {}", raw.duration),
            ));
        }
        let reserved = |k: &str| -> bool {
            k == "t"
                || k == "pi"
                || k == "deg"
                || (k.starts_with('q') && (k.ends_with("_min") || k.ends_with("_max")))
        };
        for (k, v) in &raw.params {
            if reserved(k) {
                return Err(err(
                    &format!("params.{k}"),
                    "this name is reserved (t, pi, deg, qN_min, qN_max)".into(),
                ));
            }
            if !v.is_finite() {
                return Err(err(
                    &format!("params.{k}"),
                    format!("must be a finite number, got {v}"),
                ));
            }
        }
        let params = raw.params.clone();
        let lower = limits.lower.clone();
        let upper = limits.upper.clone();
        let constant = move |name: &str| -> Option<f64> {
            match name {
                "pi" => return Some(std::f64::consts::PI),
                "deg" => return Some(std::f64::consts::PI / 180.0),
                _ => {}
            }
            if let Some(v) = params.get(name) {
                return Some(*v);
            }
            let rest = name.strip_prefix('q')?;
            let (idx, is_max) = if let Some(i) = rest.strip_suffix("_min") {
                (i, false)
            } else {
                (rest.strip_suffix("_max")?, true)
            };
            let i: usize = idx.parse().ok()?;
            if i == 0 || i > lower.len() {
                return None;
            }
            Some(if is_max { upper[i - 1] } else { lower[i - 1] })
        };
        let reference = match (&raw.reference.q, &raw.reference.csv) {
            (Some(_), Some(_)) => {
                return Err(err(
                    "reference",
                    "has both `q` (expressions) and `csv` (a trajectory file); give one".into(),
                ))
            }
            (None, None) => {
                return Err(err(
                    "reference",
                    format!(
                        "needs `q` (one expression per joint, {n}) or `csv` (a trajectory file)"
                    ),
                ))
            }
            (Some(q), None) => {
                if raw.reference.spline.is_some() {
                    return Err(err(
                        "reference.spline",
                        "applies to a `reference.csv` trajectory only".into(),
                    ));
                }
                if q.len() != n {
                    return Err(err(
                        "reference.q",
                        format!("needs one expression per joint ({n}), got {}", q.len()),
                    ));
                }
                let mut exprs = Vec::with_capacity(n);
                for (i, s) in q.iter().enumerate() {
                    exprs.push(
                        TimeExpr::compile(s, &constant)
                            .map_err(|m| err(&format!("reference.q[{i}]"), m))?,
                    );
                }
                Reference::Expressions(exprs)
            }
            (None, Some(file)) => {
                let ends = match raw.reference.spline.as_deref() {
                    None | Some("not-a-knot") => SplineEnds::NotAKnot,
                    Some("clamped") => SplineEnds::Clamped,
                    Some(other) => {
                        return Err(err(
                            "reference.spline",
                            format!("`{other}` is not one of \"not-a-knot\", \"clamped\""),
                        ))
                    }
                };
                let path = dir.join(file);
                // Only regular files: a device or a directory would not end.
                let is_file = std::fs::metadata(&path).is_ok_and(|m| m.is_file());
                if !is_file {
                    return Err(err(
                        "reference.csv",
                        format!(
                            "trajectory `{}` (from `{file}`, relative to the scenario's directory) is not a readable file",
                            path.display()
                        ),
                    ));
                }
                let traj = Trajectory::from_csv_file(&path, n, ends)
                    .map_err(|e| err("reference.csv", e.to_string()))?;
                Reference::Csv(traj)
            }
        };
        let force = match raw.force {
            None => None,
            Some(f) => {
                let point = match &f.point {
                    None => ForcePoint::Com,
                    Some(toml::Value::String(s)) if s == "com" => ForcePoint::Com,
                    Some(toml::Value::Array(a)) if a.len() == 3 => {
                        let mut p = [0.0; 3];
                        for (k, v) in a.iter().enumerate() {
                            p[k] = match v {
                                toml::Value::Float(x) => *x,
                                toml::Value::Integer(i) => *i as f64,
                                _ => {
                                    return Err(err(
                                        "force.point",
                                        "entries must be numbers (m)".into(),
                                    ))
                                }
                            };
                        }
                        ForcePoint::Point(p)
                    }
                    Some(other) => {
                        return Err(err(
                            "force.point",
                            format!("must be \"com\" or [x, y, z] in m, got {other}"),
                        ))
                    }
                };
                let magnitude = TimeExpr::compile(&f.magnitude, &constant)
                    .map_err(|m| err("force.magnitude", m))?;
                let angle_deg = match &f.angle_deg {
                    None => TimeExpr::constant(0.0),
                    Some(s) => {
                        TimeExpr::compile(s, &constant).map_err(|m| err("force.angle_deg", m))?
                    }
                };
                let plane_axis = f.plane_axis.unwrap_or([1.0, 0.0, 0.0]);
                if plane_axis.iter().any(|x| !x.is_finite()) || plane_axis.iter().all(|x| *x == 0.0)
                {
                    return Err(err(
                        "force.plane_axis",
                        format!("must be a finite non-zero vector, got {plane_axis:?}"),
                    ));
                }
                Some(ForceSpec {
                    link: f.link,
                    point,
                    magnitude,
                    angle_deg,
                    plane_axis,
                })
            }
        };
        let (mut initial_q, mut initial_qd) = (vec![0.0; n], vec![0.0; n]);
        if let Reference::Csv(traj) = &reference {
            traj.positions(0.0, &mut initial_q);
        }
        if let Some(init) = raw.initial {
            if let Some(q) = init.q {
                if q.len() != n || q.iter().any(|x| !x.is_finite()) {
                    return Err(err(
                        "initial.q",
                        format!("needs {n} finite numbers (rad), got {q:?}"),
                    ));
                }
                initial_q = q;
            }
            if let Some(qd) = init.qd {
                if qd.len() != n || qd.iter().any(|x| !x.is_finite()) {
                    return Err(err(
                        "initial.qd",
                        format!("needs {n} finite numbers (rad/s), got {qd:?}"),
                    ));
                }
                initial_qd = qd;
            }
        }
        let (mut sigma_position, mut sigma_velocity) = (None, None);
        if let Some(nz) = raw.noise {
            if let Some(s) = nz.sigma_position {
                if !(s.is_finite() && s >= 0.0) {
                    return Err(err(
                        "noise.sigma_position",
                        format!("must be ≥ 0 (rad), got {s}"),
                    ));
                }
                sigma_position = Some(s);
            }
            if let Some(s) = nz.sigma_velocity {
                if !(s.is_finite() && s >= 0.0) {
                    return Err(err(
                        "noise.sigma_velocity",
                        format!("must be ≥ 0 (rad/s), got {s}"),
                    ));
                }
                sigma_velocity = Some(s);
            }
        }
        let plant = raw.plant.map(|p| parse_plant(p, source)).transpose()?;
        Ok(Scenario {
            name: raw.name.unwrap_or_else(|| source.to_string()),
            description: raw.description.unwrap_or_default(),
            source: source.to_string(),
            duration: raw.duration,
            reference,
            force,
            initial_q,
            initial_qd,
            sigma_position,
            sigma_velocity,
            plant,
        })
    }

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
mod tests {
    use super::*;

    fn tiago_box() -> JointBox {
        JointBox {
            lower: vec![-75f64.to_radians(), -60f64.to_radians()],
            upper: vec![75f64.to_radians(), 45f64.to_radians()],
        }
    }

    #[test]
    fn parses_and_evaluates() {
        let s = Scenario::from_toml_str(
            r#"
            duration = 60
            [params]
            a = 2.0
            [reference]
            q = ["0.7*q1_max*sin(0.04*t)", "a*t"]
            [force]
            magnitude = "9.81"
            angle_deg = "45*sin(0.17*t)"
            "#,
            "<test>",
            &tiago_box(),
        )
        .unwrap();
        let mut r = [0.0; 2];
        s.reference_into(10.0, &mut r);
        assert!((r[0] - 0.7 * 75f64.to_radians() * 0.4f64.sin()).abs() < 1e-14);
        assert_eq!(r[1], 20.0);
        let f = s.force_vector(0.0, [0.0, 0.0, -1.0]);
        assert!((f[2] + 9.81).abs() < 1e-12 && f[0].abs() < 1e-12);
        // 45 sin(0.17 t) degrees at t with sin = 1.
        let t = std::f64::consts::FRAC_PI_2 / 0.17;
        let f = s.force_vector(t, [0.0, 0.0, -1.0]);
        let h = 9.81 * 45f64.to_radians().sin();
        assert!((f[0] - h).abs() < 1e-9 && (f[2] + 9.81 * 45f64.to_radians().cos()).abs() < 1e-9);
    }

    #[test]
    fn errors_name_the_key() {
        let bad = |text: &str, key: &str| {
            let e = Scenario::from_toml_str(text, "<t>", &tiago_box())
                .unwrap_err()
                .to_string();
            assert!(e.contains(key), "{e} does not name {key}");
        };
        bad("duration = 1\n[reference]\nq = [\"t\"]", "reference.q");
        bad(
            "duration = 1\n[reference]\nq = [\"t\", \"zz\"]",
            "reference.q[1]",
        );
        bad("duration = -1\n[reference]\nq = [\"t\", \"t\"]", "duration");
        bad(
            "duration = 1\nfoo = 2\n[reference]\nq = [\"t\", \"t\"]",
            "foo",
        );
        bad(
            "duration = 1\n[reference]\nq = [\"t\", \"t\"]\n[force]\nmagnitude = \"1\"\npoint = 3",
            "force.point",
        );
        bad(
            "duration = 1\n[params]\nt = 1\n[reference]\nq = [\"t\", \"t\"]",
            "params.t",
        );
    }

    /// Every shipped TIAGo scenario file parses against the TIAGo box (the
    /// `arm*.toml` scenarios belong to other arms' designs and are run by
    /// their tests, `tests/urdf_arm*.rs`).
    #[test]
    fn shipped_scenarios_parse() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios");
        let mut count = 0;
        for entry in std::fs::read_dir(dir).unwrap() {
            let p = entry.unwrap().path();
            let other_arm = p
                .file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("arm"));
            if p.extension().is_some_and(|e| e == "toml") && !other_arm {
                let s = Scenario::from_file(&p, &tiago_box()).unwrap_or_else(|e| panic!("{e}"));
                let mut r = [0.0; 2];
                for k in 0..=(s.duration as usize) {
                    s.reference_into(k as f64, &mut r);
                    assert!(r.iter().all(|x| x.is_finite()), "{}", p.display());
                    let f = s.force_vector(k as f64, [0.0, 0.0, -1.0]);
                    assert!(f.iter().all(|x| x.is_finite()), "{}", p.display());
                }
                count += 1;
            }
        }
        assert!(count >= 5);
    }
}
