//! Shared by the closed-loop test files: the shipped TIAGo head with a gain
//! set, and the LMI-synthesised gains of a design.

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

/// The shipped TIAGo head (`designs/tiago_head.toml`), its LPV model and a
/// gain set: the fixture of the closed-loop test files.
pub struct Head {
    /// The design.
    pub design: Design,
    /// Its LPV model.
    pub lpv: LpvModel,
    /// The gains `Head::load` was given a recipe for.
    pub gains: GainSet,
}

impl Head {
    /// Loads the head's design and model, with the gains `gains` makes of
    /// them (panicking on failure: a test fixture).
    pub fn load(gains: impl FnOnce(&Design, &LpvModel) -> GainSet) -> Head {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
        let design = Design::from_file(format!("{root}/designs/tiago_head.toml")).unwrap();
        let lpv = LpvModel::from_design(&design).unwrap();
        let gains = gains(&design, &lpv);
        Head { design, lpv, gains }
    }
}
