//! The controller file `lpvkit synth` writes validates against the shipped
//! JSON Schema (`docs/controller.schema.json`), and the schema rejects what
//! the loader rejects for the keys it describes. (The file `lpvkit synth`
//! writes to disk is checked likewise by `tests/replay.rs`.)
//!
//! The validator is `json_schema/mod.rs` (a subset of JSON Schema; a
//! keyword outside it fails the test).

use lpv_model::{Design, LpvModel};
use lpv_runtime::reference_gains::{reference_gains, ReferenceOptions};
use lpv_synth::export::controller_file;
use serde_json::Value;

mod json_schema;
use json_schema::errors;

#[test]
fn written_controller_file_validates_against_the_schema() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let schema: Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{root}/docs/controller.schema.json")).unwrap(),
    )
    .unwrap();
    for design in ["tiago_head", "arm6"] {
        let design = Design::from_file(format!("{root}/designs/{design}.toml")).unwrap();
        let lpv = LpvModel::from_design(&design).unwrap();
        let gains = reference_gains(&design, &lpv, &ReferenceOptions::default()).unwrap();
        let urdf = std::fs::read_to_string(&design.robot.urdf).unwrap();
        let spec = controller_file(&gains, &lpv, &urdf, &design.robot.urdf_as_written).unwrap();
        let v: Value = serde_json::from_str(&spec.to_json_string().unwrap()).unwrap();
        let e = errors(&schema, &v);
        assert!(e.is_empty(), "{}: {e:#?}", design.path.display());
        // The schema is not vacuous: it rejects broken files.
        for (edit, want) in [
            (("format_version", Value::from(2)), "$.format_version"),
            (
                ("timing_tolerance", Value::from(-1.0)),
                "$.timing_tolerance",
            ),
            (("robot", serde_json::json!({"urdf": 1})), "$.robot"),
            (("extra", Value::from(0)), "unknown key `extra`"),
        ] {
            let mut w = v.clone();
            w[edit.0] = edit.1;
            let e = errors(&schema, &w);
            assert!(e.iter().any(|m| m.contains(want)), "{want}: {e:?}");
        }
        let mut w = v.clone();
        w["scheduling"]["params"][0]["code"][0] = serde_json::json!({"call1": "frobnicate"});
        assert!(!errors(&schema, &w).is_empty());
    }
}
