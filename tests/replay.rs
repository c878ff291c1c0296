//! Replay equivalence (issue 15, item 5): the complete scheme `lpvkit
//! simulate` runs is exactly the run-time controller of `controller.json`
//! after `reset(q0)` at the scenario's initial position. Replaying the
//! trace's measured outputs `y1..y_ny` and references `q_ref1..q_refN`
//! through [`Controller`], loaded from a directory that holds nothing but
//! controller.json, reproduces the trace's `tau1..tauN` (to 1e-9 relative;
//! the CSV's numbers round-trip, so in practice bit for bit).
//!
//! The controller.json `lpvkit synth` wrote also validates against
//! `docs/controller.schema.json`.
//!
//! Head design, LMI gains from `lpvkit synth`, 4 s of T.2 with the
//! absolute-value F.2 force (non-zero from t = 0, so the disturbance
//! observer and the compensation are exercised).

use lpv_runtime::{Controller, StepFlags};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

#[path = "../lpv-synth/tests/json_schema/mod.rs"]
mod json_schema;

fn lpvkit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lpvkit"))
}

fn root() -> &'static str {
    env!("CARGO_MANIFEST_DIR")
}

fn tmp(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("replay")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run_ok(cmd: &mut Command) {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{cmd:?}: exit {:?}\nstdout {}\nstderr {}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A trace.csv: its header and rows (an empty field is NaN).
fn read_trace(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|f| {
                    if f.is_empty() {
                        f64::NAN
                    } else {
                        f.parse().unwrap()
                    }
                })
                .collect::<Vec<f64>>()
        })
        .collect();
    (header, rows)
}

fn columns(header: &[String], prefix: &str, count: usize) -> Vec<usize> {
    (1..=count)
        .map(|i| {
            let name = format!("{prefix}{i}");
            header
                .iter()
                .position(|h| *h == name)
                .unwrap_or_else(|| panic!("trace has no column `{name}`: {header:?}"))
        })
        .collect()
}

#[test]
fn replaying_a_trace_through_controller_json_reproduces_its_torques() {
    let work = tmp("head");
    let design = format!("{}/designs/tiago_head.toml", root());
    let synth = work.join("synth");
    run_ok(
        lpvkit()
            .args(["synth", "--design", &design, "--out"])
            .arg(&synth),
    );
    let run = work.join("run");
    run_ok(
        lpvkit()
            .args(["simulate", "--design", &design, "--scenario"])
            .arg(format!("{}/scenarios/t2_variant_abs.toml", root()))
            .args(["--controller", "complete", "--seed", "3", "--duration", "4"])
            .arg("--gains")
            .arg(synth.join("gains.json"))
            .arg("--out")
            .arg(&run),
    );

    // The written controller.json validates against the shipped schema.
    let schema: Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{}/docs/controller.schema.json", root())).unwrap(),
    )
    .unwrap();
    let written: Value =
        serde_json::from_str(&std::fs::read_to_string(synth.join("controller.json")).unwrap())
            .unwrap();
    let e = json_schema::errors(&schema, &written);
    assert!(e.is_empty(), "controller.json against its schema: {e:#?}");

    // controller.json alone in a directory.
    let alone = work.join("alone");
    std::fs::create_dir_all(&alone).unwrap();
    std::fs::copy(synth.join("controller.json"), alone.join("controller.json")).unwrap();
    assert_eq!(std::fs::read_dir(&alone).unwrap().count(), 1);
    let mut ctl = Controller::from_file(alone.join("controller.json")).unwrap();
    let (ny, nr, nu) = (ctl.n_y(), ctl.n_ref(), ctl.n_u());

    let (header, rows) = read_trace(&run.join("trace.csv"));
    assert_eq!(rows.len(), 400);
    let (cy, cr, ct, cq, cqd) = (
        columns(&header, "y", ny),
        columns(&header, "q_ref", nr),
        columns(&header, "tau", nu),
        columns(&header, "q", nu),
        columns(&header, "qd", nu),
    );
    let cflags = header.iter().position(|h| h == "flags").unwrap();
    // The scenario starts at rest: reset(q0) is the simulator's initial
    // estimate [q̇0; q0] = [0; q0].
    assert!(cqd.iter().all(|&j| rows[0][j] == 0.0));
    let q0: Vec<f64> = cq.iter().map(|&j| rows[0][j]).collect();
    ctl.reset(&q0).unwrap();

    let (mut y, mut q_ref, mut tau) = (vec![0.0; ny], vec![0.0; nr], vec![0.0; nu]);
    let mut worst = 0.0f64;
    let mut peak = 0.0f64;
    for (k, row) in rows.iter().enumerate() {
        for (v, &j) in y.iter_mut().zip(&cy) {
            *v = row[j];
        }
        for (v, &j) in q_ref.iter_mut().zip(&cr) {
            *v = row[j];
        }
        let flags = ctl.step(&y, &q_ref, &mut tau).unwrap();
        for (i, &j) in ct.iter().enumerate() {
            let (got, want) = (tau[i], row[j]);
            let rel = (got - want).abs() / want.abs().max(f64::MIN_POSITIVE);
            assert!(
                got == want || rel <= 1e-9,
                "row {k} tau{}: replay {got} vs trace {want} (relative {rel:e})",
                i + 1
            );
            if got != want {
                worst = worst.max(rel);
            }
            peak = peak.max(want.abs());
        }
        // The flags too (the trace writes the bits as a double, exact for
        // 32 + N bits), but for HARD_STOP, which the simulator's plant adds.
        let logged =
            StepFlags::from_bits_retain(row[cflags] as u64).bits() & !StepFlags::HARD_STOP.bits();
        assert_eq!(flags.bits(), logged, "row {k} flags");
    }
    assert!(peak > 0.1, "the run commanded almost nothing ({peak} N·m)");
    // Bit for bit in practice (the CSV numbers round-trip).
    assert_eq!(worst, 0.0, "largest relative difference {worst:e}");
}
