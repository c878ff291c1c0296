//! The body of the `controller` fuzz target, a plain function so that a
//! normal test (`lpvkit-ffi`'s unit tests) runs it over the head's
//! controller.json and mutations of it on stable Rust.

use lpv_runtime::Controller;

/// Loads `data` as a controller.json; on an accepted file, `reset` and a few
/// `step`s with ordinary, NaN and huge measurements. Panics (the fuzzer's
/// finding) if a step refuses right-length inputs or a torque is not finite
/// or beyond its limit.
pub fn run(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(mut c) = Controller::from_json_str(text) else {
        return;
    };
    let (ny, nr, nu) = (c.n_y(), c.n_ref(), c.n_u());
    let mut tau = vec![0.0; nu];
    let u_max = c.model().u_max.clone();
    c.reset(&vec![0.1; nu]).expect("q0 has n_u finite entries");
    for k in 0..8 {
        let y: Vec<f64> = (0..ny)
            .map(|r| match k {
                3 => f64::NAN,
                5 => 1e300,
                _ => 0.05 * (k + r) as f64,
            })
            .collect();
        c.step(&y, &vec![0.2; nr], &mut tau)
            .expect("lengths are right");
        for (t, u) in tau.iter().zip(&u_max) {
            assert!(
                t.is_finite() && t.abs() <= *u,
                "tau {t} beyond the limit {u}"
            );
        }
    }
}
