//! Fuzz target: the controller-file loader
//! (`lpv_runtime::Controller::from_json_str`, controller.json) and,
//! on every accepted file, `reset` and a few `step`s with ordinary, NaN and
//! huge measurements. Nothing may panic; a rejection is a typed error; an
//! accepted controller's torques are finite and within its limits. Seed the
//! corpus with a controller.json written by `lpvkit synth`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lpv_runtime::Controller;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(mut c) = Controller::from_json_str(text) else {
        return;
    };
    let (ny, nr, nu) = (c.n_y(), c.n_ref(), c.n_u());
    let mut tau = vec![0.0; nu];
    let u_max = c.model().u_max.clone();
    let _ = c.reset(&vec![0.1; nu]);
    for k in 0..8 {
        let y: Vec<f64> = (0..ny)
            .map(|r| match k {
                3 => f64::NAN,
                5 => 1e300,
                _ => 0.05 * (k + r) as f64,
            })
            .collect();
        let flags = c.step(&y, &vec![0.2; nr], &mut tau).expect("lengths are right");
        let _ = flags;
        for (t, u) in tau.iter().zip(&u_max) {
            assert!(t.is_finite() && t.abs() <= *u, "tau {t} beyond the limit {u}");
        }
    }
});
