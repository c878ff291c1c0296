//! Issue 14 for the arms' inertia-normalised designs (`lpvkit init`'s
//! design of `models/arm3.urdf`, `[model] input = "inertia_normalised"`,
//! 3 joints so the test takes seconds): with `model.delay = 1 period` the
//! runtime keeps the commanded accelerations `v` in its ring buffer (the
//! disturbance observer sees `v(k−1−d)`, the RUIO `v(k−d) + ŵ`), and the
//! delay sweep runs on the normalised model. Against a plant that applies
//! each torque one period late (the URDF dynamics,
//! `SimOptions::plant_delay = 1`), the design that knows the delay (the
//! predictor, the default) holds the 1 kg tip-mass pose of
//! `scenarios/arm3_hold.toml` (< 0.5° on every joint over the last second,
//! the bound of `tests/urdf_arms.rs`) without ringing, and the delay-free
//! design is flagged by the sweep. `-- --nocapture` prints the numbers,
//! with the delay-free design against the same plant for comparison.
#![allow(clippy::print_stderr)]

#[allow(dead_code)] // the pose-hold helpers of tests/common/hold.rs serve other tests
mod common;

use common::arms::{self, deg};
use lpv_model::{Design, LpvModel};
use lpv_runtime::gains::DelayCompensation;
use lpv_runtime::StepFlags;
use lpv_sim::{self as sim, ControllerKind, Setup, SimOptions, Trace};
use lpv_synth::SynthOutput;

fn run_delayed(
    design: &Design,
    model: &LpvModel,
    out: &SynthOutput,
    scenario: &str,
    plant_delay: usize,
) -> Trace {
    let sc = arms::scenario(design, scenario);
    sim::simulate(
        Setup {
            design,
            lpv: model,
            gains: &out.gains,
        },
        &sc,
        ControllerKind::Complete,
        &SimOptions {
            plant_delay,
            ..SimOptions::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"))
    .trace
}

fn ringing(tr: &Trace) -> usize {
    tr.column("flags")
        .unwrap()
        .iter()
        .filter(|b| StepFlags::from_bits_retain(**b as u64).contains(StepFlags::RINGING))
        .count()
}

#[test]
fn arm3_normalised_design_for_one_period_holds_a_delayed_plant() {
    let (_, mut design, model) = arms::init_design("models/arm3.urdf");
    assert!(!model.input.is_torque(), "lpvkit init's arm design");
    let n = model.n_joints;
    let out0 = arms::certified(&design, &model);
    let m0 = out0
        .gains
        .delay_margin
        .clone()
        .expect("the sweep runs on normalised designs");
    design.model.delay_periods = 1;
    let out1 = arms::certified(&design, &model);
    assert_eq!(
        out1.gains.plant.delay_compensation,
        Some(DelayCompensation::Predictor)
    );
    let m1 = out1.gains.delay_margin.clone().expect("sweep");
    eprintln!("arm3 sweep, design d = 0: {m0:?}\narm3 sweep, design d = 1: {m1:?}");
    assert!(m0.spectral_radius[0] < 1.0, "{m0:?}");
    assert_eq!(m0.max_tolerated_periods, Some(0), "flagged: {m0:?}");
    assert!(m1.max_tolerated_periods >= Some(1), "{m1:?}");

    let file = "arm3_hold.toml";
    let hold = arms::scenario(&design, file);
    let t0 = hold.duration - 1.0;
    let tr = run_delayed(&design, &model, &out1, file, 1);
    let err = arms::max_error_after(&tr, n, t0);
    let blind = run_delayed(&design, &model, &out0, file, 1);
    let err_blind = arms::max_error_after(&blind, n, t0);
    eprintln!(
        "arm3 hold, plant delay 1, last second, max |q − q_ref| (deg): design d = 1 {:?} ({} ringing steps); design d = 0 {:?} ({} ringing steps)",
        deg(&err),
        ringing(&tr),
        deg(&err_blind),
        ringing(&blind)
    );
    arms::assert_each_below_deg(&err, 0.5, "max |q − q_ref| in the last second");
    assert_eq!(ringing(&tr), 0);
}
