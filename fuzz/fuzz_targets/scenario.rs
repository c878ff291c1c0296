//! Fuzz target: the scenario loader (`lpv_sim::scenario::Scenario::from_toml_str`)
//! against the TIAGo head's joint box, and on every accepted scenario its
//! reference (with its derivatives) and force at a few times; and the same
//! bytes as a CSV trajectory (`Trajectory::from_csv_str`, 2 joints, both end
//! conditions), evaluated likewise. Nothing may panic; every rejection names
//! the source.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lpv_sim::scenario::{JointBox, Scenario, SplineEnds, Trajectory};

const NAME: &str = "fuzz-input.toml";
const CSV: &str = "fuzz-input.csv";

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
            let n = s.n_joints();
            let (mut r, mut v, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            for t in [0.0, 0.01, 1.0, 25.5, s.duration, f64::NAN, -1.0, 1e300] {
                s.reference_into(t, &mut r);
                s.reference_derivatives_into(t, &mut r, &mut v, &mut a);
                let _ = s.force_vector(t, [0.0, 0.0, -1.0]);
            }
        }
    }
    for ends in [SplineEnds::NotAKnot, SplineEnds::Clamped] {
        match Trajectory::from_csv_str(text, CSV, 2, ends) {
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains(CSV), "error does not name the file: {msg}");
            }
            Ok(tr) => {
                let (t0, t1) = tr.span();
                let (mut q, mut v, mut a) = ([0.0; 2], [0.0; 2], [0.0; 2]);
                for t in [t0, 0.5 * (t0 + t1), t1, t0 - 1.0, t1 + 1.0, f64::NAN, 1e300] {
                    tr.eval(t, &mut q, &mut v, &mut a);
                }
            }
        }
    }
});
