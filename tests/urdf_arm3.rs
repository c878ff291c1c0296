//! The 3-DoF arm of `designs/arm3.toml` (models/arm3.urdf, automatic
//! scheduling reduced to 2 principal components): synthesis certified, and
//! under a constant 1 kg mass at the tool the complete scheme holds the pose
//! while the joint PD alone does not. The plant is robot-urdf's full
//! nonlinear dynamics (RK4), not the reduced LPV model.

use lpv_control::gains::Provenance;
use lpv_control::scenario::Scenario;
use lpv_control::sim::{self, ControllerKind, Setup, SimOptions, Trace};
use lpv_control::synth::{self, SynthOptions};
use lpv_model::{Design, LpvModel};
use std::path::Path;

const Q_REF: [f64; 3] = [0.3, 0.5, -0.8];

/// Hold `Q_REF`; from t = 2 s a 1 kg mass hangs at the tool (ramp 0.5 s);
/// the arm starts at rest at the pose.
const SCENARIO: &str = r#"
name = "arm3 hold under a tip mass"
duration = 8.0
[params]
mass = 1.0
g = 9.81
[initial]
q = [0.3, 0.5, -0.8]
[reference]
q = ["0.3", "0.5", "-0.8"]
[force]
link = "tool"
point = "com"
magnitude = "mass*g*clamp((t - 2)/0.5, 0, 1)"
angle_deg = "0"
plane_axis = [1.0, 0.0, 0.0]
"#;

/// Mean joint positions over `t ∈ [t0, t1)`, rad.
fn mean_pose(trace: &Trace, t0: f64, t1: f64) -> Vec<f64> {
    let t = trace.column("t").expect("t column");
    (0..Q_REF.len())
        .map(|i| {
            let q = trace.column(&format!("q{}", i + 1)).expect("q column");
            let w: Vec<f64> = t
                .iter()
                .zip(&q)
                .filter(|(ti, _)| **ti >= t0 && **ti < t1)
                .map(|(_, qi)| *qi)
                .collect();
            assert!(!w.is_empty());
            w.iter().sum::<f64>() / w.len() as f64
        })
        .collect()
}

/// max_i |a_i − b_i|.
fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn arm3_is_certified_and_holds_a_pose_under_a_tip_mass_that_pd_cannot() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/arm3.toml");
    let design = Design::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let model = LpvModel::from_design(&design).unwrap_or_else(|e| panic!("{e}"));
    assert!(model.report.n_vertices <= 16);
    let red = model.report.reduction.as_ref().expect("the design reduces");
    assert!(red.full_params > model.report.n_params);

    let out = synth::synthesize(
        &design,
        &model,
        Provenance {
            lpvkit_version: "test".into(),
            design_hash: String::new(),
            design_file: "designs/arm3.toml".into(),
            seed: None,
        },
        &SynthOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    out.require_certified().unwrap_or_else(|e| panic!("{e}"));
    assert!(synth::all_certified(&out.gains.certificates));

    let scenario = Scenario::from_toml_str(SCENARIO, "arm3 hold", &sim::joint_box(&design))
        .unwrap_or_else(|e| panic!("{e}"));
    let setup = Setup {
        design: &design,
        lpv: &model,
        gains: &out.gains,
    };
    let run = |kind| {
        sim::simulate(setup, &scenario, kind, &SimOptions::default())
            .unwrap_or_else(|e| panic!("{e}"))
            .trace
    };
    let complete = run(ControllerKind::Complete);
    let pd = run(ControllerKind::Pd);
    let (c_before, c_after) = (
        mean_pose(&complete, 1.0, 2.0),
        mean_pose(&complete, 7.0, 8.0),
    );
    let (p_before, p_after) = (mean_pose(&pd, 1.0, 2.0), mean_pose(&pd, 7.0, 8.0));
    let deg = 1f64.to_radians();
    // The complete scheme holds the pose with and without the mass.
    let (ec_before, ec_after) = (dist(&c_before, &Q_REF), dist(&c_after, &Q_REF));
    assert!(
        ec_before < 0.2 * deg,
        "complete before the mass: {ec_before} rad"
    );
    assert!(
        ec_after < 0.2 * deg,
        "complete with the mass: {ec_after} rad"
    );
    // The PD alone (no gravity compensation) sags under the arm's weight
    // and the mass moves it further: a clearly larger offset.
    let ep_after = dist(&p_after, &Q_REF);
    assert!(ep_after > 2.0 * deg, "pd with the mass: {ep_after} rad");
    assert!(
        ep_after > 20.0 * ec_after,
        "pd {ep_after} vs complete {ec_after}"
    );
    let (moved_pd, moved_c) = (dist(&p_after, &p_before), dist(&c_after, &c_before));
    assert!(
        moved_pd > 0.5 * deg,
        "the mass moves the PD's pose by {moved_pd} rad"
    );
    assert!(
        moved_c < 0.1 * deg,
        "the mass moves the complete scheme's pose by {moved_c} rad"
    );
    assert!(
        moved_pd > 10.0 * moved_c,
        "pd moved {moved_pd}, complete {moved_c}"
    );
}
