//! Helpers of the arm tests of issue 13: a design straight from `lpvkit
//! init` (the CLI binary, no hand edits), its synthesis, and the measures
//! the tests assert (pose error, per-joint tracking RMSE, torque chatter at
//! the limit).
#![allow(dead_code)]

use lpv_model::{Design, LpvModel};
use lpv_runtime::gains::Provenance;
use lpv_sim::scenario::Scenario;
use lpv_sim::{self as sim, ControllerKind, Setup, SimOptions, Trace};
use lpv_synth::{self as synth, SynthOptions, SynthOutput};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `lpvkit init --urdf <urdf>` (stdout), loaded as a design placed in the
/// repository root (where its relative `urdf` path resolves): the design
/// text and its model.
pub fn init_design(urdf: &str) -> (String, Design, LpvModel) {
    let out = Command::new(env!("CARGO_BIN_EXE_lpvkit"))
        .args(["init", "--urdf", urdf])
        .current_dir(root())
        .output()
        .expect("lpvkit runs");
    assert!(
        out.status.success(),
        "lpvkit init --urdf {urdf}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("utf-8");
    let design = Design::from_toml_str(&text, &root().join("init-output.toml"))
        .unwrap_or_else(|e| panic!("the design of {urdf} does not load: {e}\n{text}"));
    let model = LpvModel::from_design(&design).unwrap_or_else(|e| panic!("{e}"));
    (text, design, model)
}

/// Synthesises `design`, asserting every certificate.
pub fn certified(design: &Design, model: &LpvModel) -> SynthOutput {
    let out = synth::synthesize(
        design,
        model,
        Provenance {
            lpvkit_version: "test".into(),
            design_hash: String::new(),
            design_file: "init-output.toml".into(),
            seed: None,
        },
        &SynthOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    out.require_certified().unwrap_or_else(|e| panic!("{e}"));
    assert!(synth::all_certified(&out.gains.certificates));
    out
}

/// A scenario file of `scenarios/`.
pub fn scenario(design: &Design, file: &str) -> Scenario {
    Scenario::for_design(root().join("scenarios").join(file), design)
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Runs `scenario` with `kind` for `duration` s (None: the scenario's).
pub fn run(
    design: &Design,
    model: &LpvModel,
    out: &SynthOutput,
    scenario: &Scenario,
    kind: ControllerKind,
    duration: Option<f64>,
) -> Trace {
    let setup = Setup {
        design,
        lpv: model,
        gains: &out.gains,
    };
    let opt = SimOptions {
        duration,
        ..SimOptions::default()
    };
    sim::simulate(setup, scenario, kind, &opt)
        .unwrap_or_else(|e| panic!("{e}"))
        .trace
}

fn col(trace: &Trace, name: &str) -> Vec<f64> {
    trace
        .column(name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// Per joint, max over `t ≥ t0` of `|q_i − q_ref,i|`, rad.
pub fn max_error_after(trace: &Trace, n: usize, t0: f64) -> Vec<f64> {
    let t = col(trace, "t");
    (1..=n)
        .map(|i| {
            let (q, r) = (
                col(trace, &format!("q{i}")),
                col(trace, &format!("q_ref{i}")),
            );
            t.iter()
                .zip(q.iter().zip(&r))
                .filter(|(tk, _)| **tk >= t0)
                .map(|(_, (a, b))| (a - b).abs())
                .fold(0.0, f64::max)
        })
        .collect()
}

/// Per joint, RMS over the whole run of `q_i − q_ref,i`, rad.
pub fn rmse(trace: &Trace, n: usize) -> Vec<f64> {
    (1..=n)
        .map(|i| {
            let (q, r) = (
                col(trace, &format!("q{i}")),
                col(trace, &format!("q_ref{i}")),
            );
            let s: f64 = q.iter().zip(&r).map(|(a, b)| (a - b) * (a - b)).sum();
            (s / q.len() as f64).sqrt()
        })
        .collect()
}

/// Torque chatter at the limit, per joint: `(episodes, reversals)`, where an
/// episode is an entry into saturation (Eq. 29: `|τ_i| = ū_i`, the `sat`
/// column) and a reversal a step saturated at the opposite limit from the
/// step before (bang-bang). A chattering torque has many of both.
pub fn chatter(trace: &Trace, n: usize) -> Vec<(usize, usize)> {
    (1..=n)
        .map(|i| {
            let sat = col(trace, &format!("sat{i}"));
            let tau = col(trace, &format!("tau{i}"));
            let (mut episodes, mut reversals) = (0, 0);
            for k in 1..sat.len() {
                let (s0, s1) = (sat[k - 1] > 0.5, sat[k] > 0.5);
                if s1 && !s0 {
                    episodes += 1;
                }
                if s1 && s0 && tau[k].signum() != tau[k - 1].signum() {
                    reversals += 1;
                }
            }
            (episodes, reversals)
        })
        .collect()
}

/// Asserts that every joint's value of `per_joint` (rad) is below
/// `limit_deg` degrees; the message names the joint, `what` and the value.
pub fn assert_each_below_deg(per_joint: &[f64], limit_deg: f64, what: &str) {
    for (i, e) in per_joint.iter().enumerate() {
        assert!(
            e.to_degrees() < limit_deg,
            "joint {}: {what} {} deg (limit {limit_deg})",
            i + 1,
            e.to_degrees()
        );
    }
}

/// Degrees of a list of radians, for messages.
pub fn deg(v: &[f64]) -> Vec<String> {
    v.iter().map(|x| format!("{:.3}", x.to_degrees())).collect()
}

/// Whether a path exists relative to the root (for skipping nothing: a
/// missing model is a failure).
pub fn exists(p: &str) -> bool {
    Path::new(&root()).join(p).exists()
}
