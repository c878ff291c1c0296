//! Fuzz target: the scenario loader (`lpv_control::scenario::Scenario::from_toml_str`)
//! against the TIAGo head's joint box, and on every accepted scenario its
//! reference and force at a few times. Nothing may panic; every rejection
//! names the source.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lpv_control::scenario::{JointBox, Scenario};

const NAME: &str = "fuzz-input.toml";

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let limits = JointBox {
        lower: vec![-1.309, -1.047],
        upper: vec![1.309, 0.785],
    };
    match Scenario::from_toml_str(text, NAME, &limits) {
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains(NAME), "error does not name the source: {msg}");
        }
        Ok(s) => {
            let mut r = vec![0.0; s.n_joints()];
            for t in [0.0, 0.01, 1.0, 25.5, s.duration, f64::NAN, -1.0, 1e300] {
                s.reference_into(t, &mut r);
                let _ = s.force_vector(t, [0.0, 0.0, -1.0]);
            }
        }
    }
});
