//! `controller.json` and the [`Controller`] facade: the file carries the
//! complete scheme (a controller loaded from its text alone steps exactly
//! as the runtime built from the design and the gain set), and a bad file
//! is a typed error naming the key at fault.

use lpv_model::{Design, LpvModel};
use lpv_runtime::reference_gains::{reference_gains, ReferenceOptions};
use lpv_runtime::Error;
use lpv_runtime::{self as runtime, ControlLaw, Controller, RuntimeData, RuntimeModel, StepFlags};
use lpv_synth::export::controller_file;

fn head() -> (Design, LpvModel, String) {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let design = Design::from_file(format!("{root}/designs/tiago_head.toml")).unwrap();
    let lpv = LpvModel::from_design(&design).unwrap();
    let gains = reference_gains(&design, &lpv, &ReferenceOptions::default()).unwrap();
    let urdf = std::fs::read_to_string(&design.robot.urdf).unwrap();
    let spec = controller_file(&gains, &lpv, &urdf, &design.robot.urdf_as_written).unwrap();
    let text = spec.to_json_string().unwrap();
    (design, lpv, text)
}

fn measurements(k: usize) -> [f64; 3] {
    let t = k as f64 * 0.01;
    match k {
        60..=62 => [f64::NAN, 0.1, 0.0],
        90..=95 => [50.0, 1.2, -1.0],
        _ => [
            0.3 * (2.0 * t).cos(),
            0.5 * (0.7 * t).sin(),
            0.2 * (1.3 * t).sin(),
        ],
    }
}

#[test]
fn loaded_controller_steps_as_the_runtime_of_the_design() {
    let (design, lpv, text) = head();
    let gains = reference_gains(&design, &lpv, &ReferenceOptions::default()).unwrap();
    let model = RuntimeModel::from_lpv(&gains, &lpv, ControlLaw::Shifting).unwrap();
    let mut data = RuntimeData::new(&model);
    let mut ctl = Controller::from_json_str(&text).unwrap();
    assert_eq!((ctl.n_y(), ctl.n_ref(), ctl.n_u()), (3, 2, 2));
    let q0 = [0.2, -0.3];
    ctl.reset(&q0).unwrap();
    runtime::reset(&model, &mut data, &[0.0, 0.0, 0.2, -0.3]);
    let mut tau = [0.0; 2];
    let mut seen = StepFlags::EMPTY;
    for k in 0..200 {
        let y = measurements(k);
        let qr = [0.6 * (0.01 * k as f64).sin(), 0.3];
        let flags = ctl.step(&y, &qr, &mut tau).unwrap();
        let want = runtime::step(&model, &mut data, &y, &qr);
        // Bit for bit: the same programs, matrices and chain.
        assert_eq!(tau.as_slice(), want, "step {k}");
        assert_eq!(flags, data.flags, "step {k}");
        seen.insert(flags);
    }
    assert!(seen.fault() && seen.any_saturated() && seen.contains(StepFlags::RECOVERED));
    // The file on disk, read with nothing beside it.
    let dir = std::env::temp_dir().join(format!("lpvkit-ctlfile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("controller.json");
    std::fs::write(&path, &text).unwrap();
    let mut from_file = Controller::from_file(&path).unwrap();
    from_file.reset(&q0).unwrap();
    let mut fresh = Controller::from_json_str(&text).unwrap();
    fresh.reset(&q0).unwrap();
    let (mut t1, mut t2) = ([0.0; 2], [0.0; 2]);
    for k in 0..50 {
        let y = measurements(k);
        from_file.step(&y, &[0.1, 0.2], &mut t1).unwrap();
        fresh.step(&y, &[0.1, 0.2], &mut t2).unwrap();
        assert_eq!(t1, t2);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn step_and_reset_reject_wrong_lengths_and_flag_bad_measurements() {
    let (_, _, text) = head();
    let mut ctl = Controller::from_json_str(&text).unwrap();
    let mut tau = [0.0; 2];
    assert!(matches!(
        ctl.step(&[0.0; 2], &[0.0; 2], &mut tau),
        Err(Error::Dimension {
            expected: 3,
            got: 2,
            ..
        })
    ));
    assert!(matches!(
        ctl.step(&[0.0; 3], &[0.0; 1], &mut tau),
        Err(Error::Dimension {
            expected: 2,
            got: 1,
            ..
        })
    ));
    assert!(matches!(
        ctl.step(&[0.0; 3], &[0.0; 2], &mut [0.0; 3]),
        Err(Error::Dimension {
            expected: 2,
            got: 3,
            ..
        })
    ));
    assert!(matches!(ctl.reset(&[0.0]), Err(Error::Dimension { .. })));
    assert!(matches!(
        ctl.reset(&[0.0, f64::NAN]),
        Err(Error::Invalid { .. })
    ));
    ctl.reset(&[0.1, 0.2]).unwrap();
    let flags = ctl
        .step(&[f64::NAN, 0.0, 0.0], &[0.0; 2], &mut tau)
        .unwrap();
    assert!(flags.fault());
    assert!(tau.iter().all(|t| t.is_finite()));
    // Reset puts the estimate at [0; q0].
    ctl.reset(&[0.1, 0.2]).unwrap();
    assert_eq!(ctl.data().x_hat, vec![0.0, 0.0, 0.1, 0.2]);
}

fn key_of(text: &str) -> String {
    match Controller::from_json_str(text) {
        Err(Error::ControllerFile { key, .. }) => key,
        Err(e) => panic!("not a controller-file error: {e}"),
        Ok(_) => panic!("accepted"),
    }
}

#[test]
fn load_errors_name_the_key() {
    let (_, _, text) = head();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let edit = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut w = v.clone();
        f(&mut w);
        serde_json::to_string(&w).unwrap()
    };
    assert_eq!(
        key_of(&edit(&|w| w["plant"]["a"][1][2][3] = "x".into())),
        "plant.a[1][2][3]"
    );
    assert_eq!(
        key_of(&edit(&|w| {
            w.as_object_mut().unwrap().remove("observer");
        })),
        "."
    );
    assert_eq!(
        key_of(&edit(&|w| w["format_version"] = 7.into())),
        "format_version"
    );
    assert_eq!(key_of(&edit(&|w| w["extra"] = 1.into())), "extra");
    assert_eq!(
        key_of(&edit(
            &|w| w["scheduling"]["params"][0]["code"] = serde_json::json!(["neg"])
        )),
        "scheduling.params[0]"
    );
    assert_eq!(
        key_of(&edit(
            &|w| w["scheduling"]["params"][1]["code"] = serde_json::json!([{"slot": 999}])
        )),
        "scheduling.params[1].code"
    );
    assert_eq!(
        key_of(&edit(&|w| w["robot"]["urdf"] = "<robot".into())),
        "robot.urdf"
    );
    assert_eq!(
        key_of(&edit(&|w| w["plant"]["joints"][0] = "nope".into())),
        "plant.joints"
    );
    assert_eq!(
        key_of(&edit(&|w| w["plausibility"]["y_min"][0] = 1e9.into())),
        "plausibility"
    );
    // A matrix of the wrong shape is named by the runtime's check.
    let bad = edit(&|w| {
        w["observer"]["l"][0].as_array_mut().unwrap().pop();
    });
    match Controller::from_json_str(&bad) {
        Err(e) => assert!(e.to_string().contains("observer.l[0]"), "{e}"),
        Ok(_) => panic!("accepted a ragged L"),
    }
    assert_eq!(key_of("{"), ".");
    assert_eq!(key_of(&format!("{text} x")), ".");
    let missing = std::env::temp_dir().join("lpvkit-no-such-dir/controller.json");
    match Controller::from_file(&missing) {
        Err(Error::Io { path, .. }) => assert!(path.contains("lpvkit-no-such-dir")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn step_at_flags_an_off_period_step_and_otherwise_steps_as_step() {
    let (_, _, text) = head();
    let mut plain = Controller::from_json_str(&text).unwrap();
    let mut timed = Controller::from_json_str(&text).unwrap();
    let ts = timed.model().ts;
    let tol = timed.model().timing_tolerance;
    assert!(ts > 0.0 && tol > 0.0 && tol < 1.0);
    let q0 = [0.2, -0.3];
    plain.reset(&q0).unwrap();
    timed.reset(&q0).unwrap();
    let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
    let t0 = 12.5;
    let mut t = t0;
    let mut step = |k: usize, t: f64, plain: &mut Controller, timed: &mut Controller| {
        let y = measurements(k);
        let qr = [0.6 * (0.01 * k as f64).sin(), 0.3];
        let fa = plain.step(&y, &qr, &mut a).unwrap();
        let fb = timed.step_at(t, &y, &qr, &mut b).unwrap();
        // The same step, bit for bit; only the timing flag may differ.
        assert_eq!(a, b, "step {k}");
        assert!(!fa.contains(StepFlags::TIMING));
        let mut rest = fb;
        rest.remove(StepFlags::TIMING);
        assert_eq!(fa, rest, "step {k}");
        fb.contains(StepFlags::TIMING)
    };
    // On time (the first timed step is not checked): never flagged.
    for k in 0..40 {
        assert!(!step(k, t, &mut plain, &mut timed), "step {k} at {t}");
        t += ts;
    }
    // Within the tolerance: not flagged.
    t += 0.5 * tol * ts;
    assert!(!step(40, t, &mut plain, &mut timed));
    t += ts;
    assert!(!step(41, t, &mut plain, &mut timed));
    // One period missed: the step at 2·Ts is flagged, the next on-time one not.
    t += 2.0 * ts;
    assert!(step(42, t, &mut plain, &mut timed));
    t += ts;
    assert!(!step(43, t, &mut plain, &mut timed));
    // A repeated, a backwards and a non-finite timestamp are flagged, not errors.
    assert!(step(44, t, &mut plain, &mut timed));
    assert!(step(45, t - ts, &mut plain, &mut timed));
    assert!(step(46, f64::NAN, &mut plain, &mut timed));
    // After a reset the first timed step is not checked.
    plain.reset(&q0).unwrap();
    timed.reset(&q0).unwrap();
    assert!(!step(0, t0, &mut plain, &mut timed));
    assert!(step(1, t0 + 3.0 * ts, &mut plain, &mut timed));
    // A wrong length is an error as for step.
    assert!(matches!(
        timed.step_at(t0, &[0.0; 2], &[0.0; 2], &mut b),
        Err(Error::Dimension {
            expected: 3,
            got: 2,
            ..
        })
    ));
}
