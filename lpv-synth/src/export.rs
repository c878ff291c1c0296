//! Writes the self-contained controller file (`controller.json`,
//! [`lpv_runtime::ControllerFile`]) of a certified gain set.

use lpv_model::vars::VarLayout;
use lpv_model::LpvModel;
use lpv_runtime::delay::RingingSpec;
use lpv_runtime::error::{Error, Result};
use lpv_runtime::gains::GainSet;
use lpv_runtime::{ControllerFile, Plausibility, RobotSpec, SchedulingSpec, FORMAT_VERSION};

/// The controller file of `gains`, designed on `lpv`, whose robot chain was
/// loaded from the URDF document `urdf_text` (named `urdf_name` in the
/// loader's messages, e.g. the design's `robot.urdf` as written): the scheduling functions of
/// `lpv` compiled, the plausibility thresholds of its state box (widened by
/// half its width, [`Plausibility::from_state_box`]), the default timing
/// tolerance (0.2 Ts) and ringing detector.
pub fn controller_file(
    gains: &GainSet,
    lpv: &LpvModel,
    urdf_text: &str,
    urdf_name: &str,
) -> Result<ControllerFile> {
    let scheduler = lpv.scheduler();
    let robot = scheduler.robot();
    let n = robot.nv();
    let layout = VarLayout::new(n);
    let p = &gains.plant;
    let ny = p.c.len();
    let c: Vec<f64> = p.c.iter().flatten().copied().collect();
    if c.len() != ny * 2 * n {
        return Err(Error::GainSet {
            what: format!("plant.c is not {ny}×{}", 2 * n),
        });
    }
    let g = robot.gravity();
    Ok(ControllerFile {
        format_version: FORMAT_VERSION,
        provenance: gains.provenance.clone(),
        robot: RobotSpec {
            urdf: urdf_text.to_string(),
            source_name: urdf_name.to_string(),
            base: robot.base_link().to_string(),
            tip: robot.tip_link().to_string(),
            gravity: [g[0], g[1], g[2]],
        },
        scheduling: SchedulingSpec {
            slots: (0..layout.len()).map(|s| layout.name_of(s)).collect(),
            params: scheduler.params().to_vec(),
        },
        plant: p.clone(),
        observer: gains.observer.clone(),
        controller: gains.controller.clone(),
        plausibility: Plausibility::from_state_box(&c, ny, &lpv.state_min, &lpv.state_max)?,
        timing_tolerance: 0.2,
        ringing: RingingSpec::default(),
    })
}
