//! The ideal plant is unchanged by the `[plant]` work: `lpvkit simulate` on
//! a scenario without a `[plant]` section writes the trace it wrote before
//! the section existed. The hashes below are SHA-256 of `trace.csv` without
//! its `# key: value` provenance lines, taken with the `lpvkit` binary of
//! `main` at commit 153669f (before the `[plant]` section) on
//! `tests/data/ideal_plant.toml`, with the same flags.
//!
//! Also: a shipped paper-like scenario (`scenarios/pal_*.toml`) runs
//! through the CLI and its trace carries the plant's columns.

use sha2::{Digest, Sha256};
use std::path::PathBuf;
use std::process::{Command, Stdio};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lpvkit-plant-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn simulate(scenario: &str, controller: &str, out: &PathBuf) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_lpvkit"))
        .args([
            "simulate",
            "--design",
            "designs/tiago_head.toml",
            "--scenario",
            scenario,
            "--controller",
            controller,
            "--seed",
            "3",
            "--reference-gains",
            "--out",
        ])
        .arg(out)
        .current_dir(root())
        .stdin(Stdio::null())
        .output()
        .expect("lpvkit runs");
    assert!(
        o.status.success(),
        "{controller}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::read_to_string(out.join("trace.csv")).expect("trace.csv")
}

/// SHA-256 of the trace's data rows and header, without the measured
/// outputs `y1..y_ny` (columns added after these hashes were recorded, for
/// replay; issue 15): every column the hashes cover is still bit-identical.
fn data_hash(csv: &str) -> String {
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let keep: Vec<bool> = header
        .iter()
        .map(|c| !(c.len() > 1 && c.starts_with('y') && c[1..].bytes().all(|b| b.is_ascii_digit())))
        .collect();
    assert!(keep.iter().any(|k| !k), "the trace has no y columns");
    let mut h = Sha256::new();
    let mut put = |fields: &mut dyn Iterator<Item = &str>| {
        let kept: Vec<&str> = fields
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(f, _)| f)
            .collect();
        h.update(kept.join(",").as_bytes());
        h.update(b"\n");
    };
    put(&mut header.iter().copied());
    for line in lines {
        put(&mut line.split(','));
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

#[test]
fn no_plant_section_gives_the_trace_of_before() {
    // The traces of the ideal plant before the `[plant]` section existed, with
    // `--reference-gains`. Re-recorded in session 8 when the reference gains'
    // Riccati solve became the one DARE of the workspace
    // (`lpv_linalg::riccati::dare`): against the hashes of before, the
    // complete and PD + AC traces moved by at most 2.3e-13 (absolute), the
    // EKF's by 6.6e-9; PD, which uses no reference gain, is unchanged.
    // Re-recorded in session 11 when the plant and the EKF's prediction of
    // the two-joint head took its dynamics in closed form
    // (`robot_urdf::TwoJointDynamics`, equal to the CRBA + RNEA + Cholesky
    // to rounding): against main's binary at a4a1529, every column moved by
    // at most 2.0e-13 (complete), 1.3e-13 (PD + AC), 8.9e-16 (PD) and
    // 5.5e-9 (EKF, whose Jacobian is by finite differences), absolute.
    let before = [
        (
            "complete",
            "b96d15922de5a693c0a08fd89022df4c7419299fe998c88d9b72588b9fd44a6e",
        ),
        (
            "ekf",
            "b4bbd291f29d46a3b95531cf62727d73cb6bc15c4adf7b963eb68c5b3abf97c0",
        ),
        (
            "pd-ac",
            "2d49e58dc1f58c2ca225866393ec504ba5aeda60aa1f3654e319bccae2051f15",
        ),
        (
            "pd",
            "6f6959452b32599c22dfe5899666d043786f26f32e80451252331d8caefc01a8",
        ),
    ];
    let dir = scratch("ideal");
    for (c, want) in before {
        let csv = simulate("tests/data/ideal_plant.toml", c, &dir.join(c));
        assert_eq!(
            data_hash(&csv),
            want,
            "{c}: the ideal plant's trace changed"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_shipped_paper_like_scenario_runs_with_the_plant_columns() {
    let dir = scratch("pal");
    let csv = simulate("scenarios/pal_t2_variant.toml", "pd-ac", &dir);
    let header = csv.lines().find(|l| !l.starts_with('#')).expect("header");
    for c in ["tau_applied1", "tau_mis2", "plant_sat1"] {
        assert!(
            header.split(',').any(|h| h == c),
            "no column {c} in {header}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
