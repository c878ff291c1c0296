//! The raw (serde) layer of design files: what the TOML says, before units,
//! shapes and cross-section rules are checked by the section builders.

use super::{DelayCompensation, Feedforward, InputScheme};
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt;

/// A number (SI) or a string with a unit.
#[derive(Debug, Clone)]
pub(super) enum RawQty {
    Num(f64),
    Str(String),
}

impl<'de> Deserialize<'de> for RawQty {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = RawQty;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number (SI units) or a string with a unit such as \"-75 deg\"")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<RawQty, E> {
                Ok(RawQty::Num(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<RawQty, E> {
                Ok(RawQty::Num(v as f64))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<RawQty, E> {
                Ok(RawQty::Num(v))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<RawQty, E> {
                Ok(RawQty::Str(v.to_string()))
            }
        }
        d.deserialize_any(V)
    }
}

/// One quantity for all joints, or an array of them.
#[derive(Debug, Clone)]
pub(super) enum PerJoint {
    One(RawQty),
    Many(Vec<RawQty>),
}

impl<'de> Deserialize<'de> for PerJoint {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = PerJoint;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(
                    "a quantity (number or string with unit) or an array with one per joint",
                )
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<PerJoint, E> {
                Ok(PerJoint::One(RawQty::Num(v as f64)))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<PerJoint, E> {
                Ok(PerJoint::One(RawQty::Num(v as f64)))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<PerJoint, E> {
                Ok(PerJoint::One(RawQty::Num(v)))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<PerJoint, E> {
                Ok(PerJoint::One(RawQty::Str(v.to_string())))
            }
            fn visit_seq<A: SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> std::result::Result<PerJoint, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<RawQty>()? {
                    v.push(x);
                }
                Ok(PerJoint::Many(v))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawDesign {
    pub(super) robot: RawRobot,
    pub(super) model: RawModel,
    pub(super) scheduling: RawScheduling,
    pub(super) observer: RawObserver,
    pub(super) controller: RawController,
    pub(super) baselines: Option<RawBaselines>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRobot {
    pub(super) urdf: String,
    pub(super) base: Option<String>,
    pub(super) tip: Option<String>,
    pub(super) gravity: Option<Vec<RawQty>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawModel {
    pub(super) ts: RawQty,
    pub(super) delay: Option<RawQty>,
    pub(super) delay_compensation: Option<DelayCompensation>,
    pub(super) q_min: Option<PerJoint>,
    pub(super) q_max: Option<PerJoint>,
    pub(super) qd_min: Option<PerJoint>,
    pub(super) qd_max: Option<PerJoint>,
    pub(super) tau_max: Option<PerJoint>,
    pub(super) measured: Vec<String>,
    pub(super) regulated: Vec<String>,
    pub(super) input: Option<InputScheme>,
    pub(super) nle_compensation: Option<bool>,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub(super) enum RawMode {
    User,
    Auto,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScheduling {
    pub(super) mode: RawMode,
    #[serde(default)]
    pub(super) param: Vec<RawParam>,
    pub(super) a: Option<Vec<Vec<RawQty>>>,
    pub(super) b: Option<Vec<Vec<RawQty>>>,
    pub(super) constant_tol: Option<f64>,
    pub(super) max_vertices: Option<usize>,
    pub(super) bounds: Option<RawBounds>,
    pub(super) exactness: Option<RawExactness>,
    pub(super) reduce: Option<RawReduce>,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum RawReduceMethod {
    Rank,
    Pca,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawReduce {
    pub(super) keep: usize,
    pub(super) method: Option<RawReduceMethod>,
    pub(super) samples: Option<usize>,
    pub(super) seed: Option<u64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawParam {
    pub(super) name: String,
    pub(super) expr: String,
    pub(super) bounds: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawBounds {
    pub(super) samples: Option<usize>,
    pub(super) starts: Option<usize>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawExactness {
    pub(super) samples: Option<usize>,
    pub(super) seed: Option<u64>,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum RawFormulation {
    PerVertex,
    SingleE,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum RawUnknownInput {
    All,
    MeasuredVelocity,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawObserver {
    pub(super) sigma_p: RawQty,
    pub(super) sigma_v: RawQty,
    pub(super) r_o: Option<Vec<f64>>,
    pub(super) q_o: Option<Vec<f64>>,
    pub(super) process_noise_qd: Option<PerJoint>,
    pub(super) process_noise_q: Option<PerJoint>,
    pub(super) polya_r: usize,
    pub(super) formulation: RawFormulation,
    pub(super) unknown_input: Option<RawUnknownInput>,
    pub(super) speed_factor: f64,
    pub(super) region: Option<RawRegion>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRegion {
    pub(super) center: f64,
    pub(super) radius: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawController {
    pub(super) delta_q: Vec<f64>,
    pub(super) d_q: Option<Vec<RawQty>>,
    pub(super) delta_r: Vec<f64>,
    pub(super) d_r: Option<PerJoint>,
    pub(super) settling_time: Vec<RawQty>,
    pub(super) kappa: RawQty,
    pub(super) overlap_p: f64,
    pub(super) polya_r: usize,
    pub(super) shifting: bool,
    pub(super) coordinates: Option<RawCoordinates>,
    pub(super) feedforward: Option<Feedforward>,
    pub(super) lyapunov: Option<RawLyapunov>,
    #[serde(default, rename = "static")]
    pub(super) statics: BTreeMap<String, RawStatic>,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum RawCoordinates {
    Plant,
    Balanced,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum RawLyapunov {
    Common,
    Vertex,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawStatic {
    pub(super) settling_time: Vec<RawQty>,
    pub(super) polya_r: Option<usize>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawBaselines {
    pub(super) pd: Option<RawPd>,
    pub(super) ekf: Option<RawEkf>,
    pub(super) computed_torque: Option<RawComputedTorque>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawComputedTorque {
    pub(super) bandwidth: Option<PerJoint>,
    pub(super) damping: Option<PerJoint>,
    pub(super) velocity_cutoff: Option<RawQty>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPd {
    pub(super) p_register: Vec<f64>,
    pub(super) d_register: Vec<f64>,
    pub(super) p_scale: Option<RawQty>,
    pub(super) d_scale: Option<RawQty>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawEkf {
    pub(super) disturbance_noise: Option<PerJoint>,
    pub(super) initial_disturbance_std: Option<PerJoint>,
    pub(super) process_noise_qd: Option<PerJoint>,
    pub(super) process_noise_q: Option<PerJoint>,
}
