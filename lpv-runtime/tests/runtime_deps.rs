//! The run-time build (issue 15, item 1): `lpv-runtime` (default features)
//! is the control step, the baselines' runtime and the controller.json
//! loader, and its dependency tree holds no solver and no TOML parser: no
//! lmi-core, Clarabel, blas-faer (the Fortran BLAS symbols that would shadow
//! a host program's BLAS), faer or toml. Its `design` feature adds the TOML
//! parser but still no solver. Checked on `cargo tree -e normal` (the
//! resolved normal dependencies), with `lpv-synth` as the control that the
//! check can fail.

use std::collections::BTreeSet;
use std::process::Command;

/// The crate names in `cargo tree -p <package> -e normal` with `features`.
fn tree(package: &str, features: &[&str]) -> BTreeSet<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/../Cargo.toml");
    let out = Command::new(cargo)
        .args(["tree", "--offline", "--manifest-path", manifest])
        .args(["-p", package, "-e", "normal", "--prefix", "none"])
        .args(["--format", "{p}"])
        .args(features)
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "cargo tree {features:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(String::from)
        .collect()
}

const SOLVER_OR_TOML: &[&str] = &["lmi-core", "clarabel", "blas-faer", "faer", "toml"];

#[test]
fn runtime_build_has_no_solver_and_no_toml() {
    let runtime = tree("lpv-runtime", &[]);
    for want in [
        "lpv-runtime",
        "lpv-model",
        "robot-urdf",
        "nalgebra",
        "serde_json",
    ] {
        assert!(runtime.contains(want), "{want} missing from {runtime:?}");
    }
    let is_solver = |c: &str| SOLVER_OR_TOML[..4].contains(&c) || c.starts_with("faer");
    let bad: Vec<&String> = runtime
        .iter()
        .filter(|c| is_solver(c) || c.starts_with("toml"))
        .collect();
    assert!(bad.is_empty(), "the run-time build depends on {bad:?}");

    // The `design` feature parses design files (toml), still without a solver.
    let design = tree("lpv-runtime", &["--features", "design"]);
    assert!(design.contains("toml"), "design lacks toml: {design:?}");
    let bad: Vec<&String> = design.iter().filter(|c| is_solver(c)).collect();
    assert!(bad.is_empty(), "lpv-runtime/design depends on {bad:?}");

    // The control: the synthesis crate has them all.
    let full = tree("lpv-synth", &[]);
    for c in SOLVER_OR_TOML {
        assert!(full.contains(*c), "the default build lacks {c}: {full:?}");
    }
}
