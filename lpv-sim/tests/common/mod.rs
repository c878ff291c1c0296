//! Shared by the closed-loop test files: the LMI-synthesised gains of a design.

use lpv_model::{Design, LpvModel};
use lpv_runtime::gains::{GainSet, Provenance};
use lpv_synth::{synthesize, SynthOptions};

/// Synthesises `design` with the default options and returns its gain set,
/// panicking unless every problem is certified (a test fixture).
pub fn certified_gains(design: &Design, lpv: &LpvModel) -> GainSet {
    let provenance = Provenance {
        lpvkit_version: "test".into(),
        design_hash: String::new(),
        design_file: design.path.display().to_string(),
        seed: None,
    };
    let out = synthesize(design, lpv, provenance, &SynthOptions::default()).expect("synthesis");
    out.require_certified().expect("certified gains");
    out.gains
}
