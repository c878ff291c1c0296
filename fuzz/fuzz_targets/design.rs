//! Fuzz target: the design-file loader (`lpv_model::Design::from_toml_str`),
//! resolved in the shipped `designs/` directory (so `../models/*.urdf`
//! exists), and on every accepted design the LPV model with the sampling
//! budgets capped (so an iteration stays short). Nothing may panic; every
//! loader rejection names the file.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lpv_model::design::SchedulingMode;
use lpv_model::{Design, LpvModel};
use std::path::Path;

const FILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../designs/fuzz-input.toml");

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Design::from_toml_str(text, Path::new(FILE)) {
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains("fuzz-input.toml"),
                "error does not name the file: {msg}"
            );
        }
        Ok(mut design) => {
            // The model builds 2^nΦ vertex systems: keep an iteration short by
            // building it only where nΦ is small (user mode: ≤ 6 parameters;
            // auto mode derives O(N²) parameters: 2-joint chains only).
            let small = match &design.scheduling.mode {
                SchedulingMode::User(u) => u.params.len() <= 6,
                SchedulingMode::Auto => design.n_joints() <= 2,
            };
            if !small {
                return;
            }
            let s = &mut design.scheduling;
            s.bound_samples = s.bound_samples.min(64);
            s.bound_starts = s.bound_starts.min(1);
            s.exactness_samples = s.exactness_samples.min(4);
            let _ = LpvModel::from_design(&design);
        }
    }
});
