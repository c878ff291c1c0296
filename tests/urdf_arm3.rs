//! The 3-DoF arm of `designs/arm3.toml` (models/arm3.urdf, automatic
//! scheduling reduced to 2 principal components): synthesis certified, and
//! under a constant 1 kg mass at the tool the complete scheme holds the pose
//! while the joint PD alone does not. The plant is robot-urdf's full
//! nonlinear dynamics (RK4), not the reduced LPV model.

#![allow(clippy::print_stderr)]

mod common;

use lpv_model::{Design, LpvModel};
use lpv_sim as sim;
use lpv_sim::scenario::Scenario;
use std::path::Path;

const Q_REF: [f64; 3] = [0.3, 0.5, -0.8];

#[test]
fn arm3_is_certified_and_holds_a_pose_under_a_tip_mass_that_pd_cannot() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/arm3.toml");
    let design = Design::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let model = LpvModel::from_design(&design).unwrap_or_else(|e| panic!("{e}"));
    assert!(model.report.n_vertices <= 16);
    let red = model.report.reduction.as_ref().expect("the design reduces");
    assert!(red.full_params > model.report.n_params);

    // Hold `Q_REF`; from t = 2 s a 1 kg mass hangs at the tool (ramp 0.5 s);
    // the arm starts at rest at the pose.
    let scenario = Scenario::from_file(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/arm3_hold.toml"),
        &sim::joint_box(&design),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let (_, complete, pd) =
        common::hold::certified_runs(&design, &model, "designs/arm3.toml", &scenario);
    let h = common::hold::assert_holds(&complete, &pd, &Q_REF);
    let deg = 1f64.to_radians();
    eprintln!(
        "arm3 hold, last second, max over joints: complete {:.4} deg off ({:.4} deg moved by the mass), PD {:.2} deg off ({:.2} deg moved)",
        h.complete_off / deg,
        h.complete_moved / deg,
        h.pd_off / deg,
        h.pd_moved / deg
    );
}
