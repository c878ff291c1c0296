//! The control step allocates nothing: a counting global allocator sees no
//! allocation across many complete steps (good, faulty and recovering
//! measurements, clamped scheduling parameters, saturated torques), nor
//! across EKF steps.

use lpv_model::{Design, LpvModel};
use lpv_runtime::baselines::{ekf_step, EkfData, EkfModel, EkfTuning};
use lpv_runtime::reference_gains::{reference_gains, ReferenceOptions};
use lpv_runtime::{self as runtime, ControlLaw, RuntimeData, RuntimeModel, StepFlags};

#[path = "../../bench-support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations;

#[test]
fn control_step_does_not_allocate() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let design = Design::from_file(format!("{root}/designs/tiago_head.toml")).unwrap();
    let lpv = LpvModel::from_design(&design).unwrap();
    let gains = reference_gains(&design, &lpv, &ReferenceOptions::default()).unwrap();
    for law in [ControlLaw::Shifting, ControlLaw::Static("fast".into())] {
        let model = RuntimeModel::from_lpv(&gains, &lpv, law).unwrap();
        let mut data = RuntimeData::new(&model);
        // Inputs prepared before counting.
        let ys: Vec<[f64; 3]> = (0..400)
            .map(|k| {
                let t = k as f64 * 0.01;
                match k {
                    100..=104 => [f64::NAN, 0.1, 0.0],
                    150 => [0.0, f64::INFINITY, 0.0],
                    // far outside the box: q̇ and Φ clamped, torques saturated
                    200..=210 => [50.0, 1.2, -1.0],
                    _ => [
                        0.3 * (2.0 * t).cos(),
                        0.5 * (0.7 * t).sin(),
                        0.2 * (1.3 * t).sin(),
                    ],
                }
            })
            .collect();
        let qr = [0.6, 0.3];
        let mut seen = StepFlags::EMPTY;
        // Warm up (first calls may touch lazily initialised std state).
        runtime::step(&model, &mut data, &ys[0], &qr);
        let before = allocations();
        for y in &ys {
            let tau = runtime::step(&model, &mut data, y, &qr);
            assert!(tau.iter().all(|t| t.is_finite()));
            seen.insert(data.flags);
        }
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "the control step allocated {} times",
            after - before
        );
        assert!(seen.contains(StepFlags::FAULT) && seen.contains(StepFlags::RECOVERED));
        assert!(seen.any_saturated());
    }
    // With two periods of loop delay (ring buffer + predictor) and timed
    // steps (one late), nothing allocates either.
    let mut delayed = gains.clone();
    delayed.plant.delay_periods = 2;
    let model = RuntimeModel::from_lpv(&delayed, &lpv, ControlLaw::Shifting).unwrap();
    let mut data = RuntimeData::new(&model);
    let ys: Vec<[f64; 3]> = (0..200)
        .map(|k| {
            let t = k as f64 * 0.01;
            [0.3 * (2.0 * t).cos(), 0.5 * (0.7 * t).sin(), 0.2 * t.sin()]
        })
        .collect();
    let qr = [0.6, 0.3];
    runtime::step_at(&model, &mut data, &ys[0], &qr, 0.0);
    let mut seen = StepFlags::EMPTY;
    let before = allocations();
    for (k, y) in ys.iter().enumerate().skip(1) {
        let t = k as f64 * 0.01 + if k >= 100 { 0.005 } else { 0.0 };
        let tau = runtime::step_at(&model, &mut data, y, &qr, t);
        assert!(tau.iter().all(|t| t.is_finite()));
        seen.insert(data.flags);
    }
    assert_eq!(
        allocations() - before,
        0,
        "the delayed, timed control step allocated"
    );
    assert!(seen.contains(StepFlags::TIMING));
    // The facade over the same step, loaded from a controller file.
    let urdf = std::fs::read_to_string(&design.robot.urdf).unwrap();
    let text = lpv_synth::export::controller_file(&gains, &lpv, &urdf, "head.urdf")
        .unwrap()
        .to_json_string()
        .unwrap();
    let mut ctl = lpv_runtime::Controller::from_json_str(&text).unwrap();
    let mut tau = [0.0; 2];
    ctl.reset(&[0.1, -0.2]).unwrap();
    ctl.step(&ys[0], &qr, &mut tau).unwrap();
    let before = allocations();
    for y in &ys {
        let flags = ctl.step(y, &qr, &mut tau).unwrap();
        assert!(tau.iter().all(|t| t.is_finite()) && !flags.contains(StepFlags::TIMING));
    }
    ctl.reset(&[0.0, 0.3]).unwrap();
    ctl.step(&[f64::NAN, 0.0, 0.0], &qr, &mut tau).unwrap();
    // The timed step, with one period missed.
    let ts = ctl.model().ts;
    let mut timing = StepFlags::EMPTY;
    for (k, y) in ys.iter().enumerate() {
        let t = (k + usize::from(k >= 10)) as f64 * ts;
        timing.insert(ctl.step_at(t, y, &qr, &mut tau).unwrap());
    }
    assert_eq!(
        allocations() - before,
        0,
        "Controller::step / step_at / reset allocated"
    );
    assert!(timing.contains(StepFlags::TIMING));
    // The EKF cycle of the EKF variation.
    let tuning = EkfTuning::from_design(&design).unwrap();
    let c: Vec<f64> = (0..lpv.c.nrows())
        .flat_map(|i| (0..lpv.c.ncols()).map(move |j| (i, j)))
        .map(|(i, j)| lpv.c[(i, j)])
        .collect();
    let em = EkfModel::new(&design.robot.model, &c, lpv.c.nrows(), lpv.ts, &tuning).unwrap();
    let mut ed = EkfData::new(&em);
    let u = [0.1, -0.2];
    ekf_step(&em, &mut ed, &[0.0, 0.0, 0.0], &u);
    let before = allocations();
    for k in 0..50 {
        let y = if k == 20 {
            [f64::NAN, 0.0, 0.0]
        } else {
            [0.01 * k as f64, 0.001 * k as f64, 0.0]
        };
        ekf_step(&em, &mut ed, &y, &u);
    }
    assert_eq!(allocations() - before, 0, "the EKF step allocated");
}
