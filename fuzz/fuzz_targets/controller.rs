//! Fuzz target: the controller-file loader
//! (`lpv_runtime::Controller::from_json_str`, controller.json) and,
//! on every accepted file, `reset` and a few `step`s with ordinary, NaN and
//! huge measurements. Nothing may panic; a rejection is a typed error; an
//! accepted controller's torques are finite and within its limits. Seed the
//! corpus with a controller.json written by `lpvkit synth`.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "controller_body.rs"]
mod body;

fuzz_target!(|data: &[u8]| body::run(data));
