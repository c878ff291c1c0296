//! `[robot]`: which URDF, which chain of it, and gravity.

use super::raw::RawRobot;
use super::spans::Ctx;
use crate::error::{Error, Result};
use crate::units::Dimension;
use std::path::{Path, PathBuf};

/// `[robot]`: which URDF and which chain of it.
#[derive(Debug, Clone)]
pub struct RobotSection {
    /// `urdf` as written in the design file.
    pub urdf_as_written: String,
    /// The URDF path resolved against the design file's directory.
    pub urdf: PathBuf,
    /// `base`: the chain's first link (None: the URDF root).
    pub base: Option<String>,
    /// `tip`: the chain's last link (None: the end of the single chain).
    pub tip: Option<String>,
    /// `gravity`: acceleration in the base frame, m/s² (applied to `model`).
    pub gravity: [f64; 3],
    /// The loaded chain, with `gravity` set.
    pub model: robot_urdf::Model,
}

/// Builds `[robot]`: resolves and loads the URDF chain, sets its gravity.
pub(super) fn build(ctx: &Ctx<'_>, rr: &RawRobot) -> Result<RobotSection> {
    let file = ctx.file;
    let base_dir = file.parent().unwrap_or(Path::new("."));
    let urdf = base_dir.join(&rr.urdf);
    let gravity = match &rr.gravity {
        None => [0.0, 0.0, -robot_urdf::STANDARD_GRAVITY],
        Some(g) => {
            let v = ctx.qty_list(g, "robot.gravity", &[Dimension::Acceleration; 3])?;
            [v[0], v[1], v[2]]
        }
    };
    let mut model = robot_urdf::Model::from_urdf_file(&urdf, rr.base.as_deref(), rr.tip.as_deref())
        .map_err(|source| Error::Robot {
            file: file.to_path_buf(),
            source,
        })?;
    model.set_gravity(nalgebra::Vector3::new(gravity[0], gravity[1], gravity[2]));
    let joints: Vec<String> = model.joint_names().to_vec();
    let n = joints.len();
    if n == 0 {
        return Err(ctx.err("robot.urdf", "the selected chain has no revolute joint"));
    }
    Ok(RobotSection {
        urdf_as_written: rr.urdf.clone(),
        urdf,
        base: rr.base.clone(),
        tip: rr.tip.clone(),
        gravity,
        model,
    })
}
