//! The `[plant]` section of a scenario: how the simulated robot differs
//! from the design's model (what each key does: the crate's docs).

use crate::error::{Error, Result};
use serde::Deserialize;
use std::collections::BTreeMap;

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

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPlant {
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

pub(super) fn parse_plant(raw: RawPlant, source: &str) -> Result<PlantSpec> {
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
