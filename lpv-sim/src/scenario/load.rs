//! Reading a scenario: the TOML's raw layer and its compilation into a
//! [`Scenario`].

use super::plant::{parse_plant, RawPlant};
use super::{
    ForcePoint, ForceSpec, JointBox, Reference, Scenario, SplineEnds, TimeExpr, Trajectory,
};
use crate::error::{Error, Result};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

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

impl Scenario {
    /// Reads and compiles a scenario file for `design`: [`Scenario::from_file`]
    /// with the design's joint box ([`crate::joint_box`]).
    pub fn for_design(
        path: impl AsRef<std::path::Path>,
        design: &lpv_model::Design,
    ) -> Result<Scenario> {
        Scenario::from_file(path, &crate::joint_box(design))
    }

    /// Reads and compiles a scenario file for a robot whose joint limits are
    /// `limits`. A `reference.csv` path is resolved against the file's directory.
    pub fn from_file(path: impl AsRef<std::path::Path>, limits: &JointBox) -> Result<Scenario> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| lpv_runtime::Error::Io {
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
            return Err(lpv_runtime::Error::Dimension {
                what: "joint limit box".into(),
                expected: n,
                got: limits.upper.len(),
            }
            .into());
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
            for (key, unit, given, out) in [
                ("initial.q", "rad", init.q, &mut initial_q),
                ("initial.qd", "rad/s", init.qd, &mut initial_qd),
            ] {
                if let Some(v) = given {
                    if v.len() != n || v.iter().any(|x| !x.is_finite()) {
                        return Err(err(
                            key,
                            format!("needs {n} finite numbers ({unit}), got {v:?}"),
                        ));
                    }
                    *out = v;
                }
            }
        }
        let (mut sigma_position, mut sigma_velocity) = (None, None);
        if let Some(nz) = raw.noise {
            for (key, unit, given, out) in [
                (
                    "noise.sigma_position",
                    "rad",
                    nz.sigma_position,
                    &mut sigma_position,
                ),
                (
                    "noise.sigma_velocity",
                    "rad/s",
                    nz.sigma_velocity,
                    &mut sigma_velocity,
                ),
            ] {
                if let Some(s) = given {
                    if !(s.is_finite() && s >= 0.0) {
                        return Err(err(key, format!("must be ≥ 0 ({unit}), got {s}")));
                    }
                    *out = Some(s);
                }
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
}
