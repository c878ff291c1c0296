//! Helpers shared by the integration tests.
#![allow(missing_docs)]
#![allow(dead_code)]

use lpv_model::{Design, LpvModel};
use std::path::{Path, PathBuf};

/// The shipped TIAGo head design.
pub fn head_design_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs/tiago_head.toml")
}

/// The shipped head design's text.
pub fn head_text() -> String {
    std::fs::read_to_string(head_design_path()).expect("designs/tiago_head.toml readable")
}

/// Parses a variant of the head design (same directory, so the URDF resolves).
pub fn head_variant(text: &str) -> Result<Design, lpv_model::Error> {
    Design::from_toml_str(text, &head_design_path())
}

/// The head design switched to automatic scheduling.
pub fn head_auto_text() -> String {
    let t = head_text().replace("mode = \"user\"", "mode = \"auto\"");
    let start = t.find("param = [").expect("param list");
    let end = t.find("[scheduling.bounds]").expect("bounds table");
    format!("{}{}", &t[..start], &t[end..])
}

/// Builds the model of a design or panics with the error's message.
pub fn build(d: &Design) -> LpvModel {
    LpvModel::from_design(d).unwrap_or_else(|e| panic!("{e}"))
}

/// The 3-DoF arm test design (automatic scheduling).
pub fn arm3_design() -> Design {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/arm3_auto.toml");
    Design::from_file(p).unwrap_or_else(|e| panic!("{e}"))
}
