//! The README's arm table (issue 13): on the 6- and 7-DoF models of
//! `models/`, from `lpvkit init`'s design with no edit, the complete scheme
//! beside the joint PD (`pd`), PD with gravity compensation (`pd-g`) and
//! computed torque (`computed-torque`), and the complete scheme with
//! per-joint shifting (`init`'s design with `shifting = true`, docs/arms.md
//! "Shifting on the arms"), on the nonlinear URDF plant with sensor noise:
//!
//! - `scenarios/arm<N>_payload.toml`: hold a pose while a 1.5 kg payload is
//!   ramped in at the tip over 0.5 s; the largest |q_i − q_ref,i| over the
//!   last second, worst joint;
//! - `scenarios/arm<N>_track.toml`: ±0.35 rad sinusoids at 0.10–0.25 Hz on
//!   every joint for 20 s; the RMSE per joint (smallest–largest);
//! - the time any joint's torque is saturated (Eq. 29), summed over joints.
//!
//! It runs the release binary as a user would:
//!
//! ```text
//! lpvkit init --urdf models/arm6.urdf --out d.toml
//! lpvkit synth --design d.toml --out g --quiet
//! lpvkit simulate --design d.toml --gains g/gains.json --scenario scenarios/arm6_payload.toml \
//!   --controller complete --out o      # and pd, pd-g, computed-torque (no gains)
//! ```
//!
//! and reads `trace.csv` and `metrics.json` back. Not a criterion bench and
//! not a test (20 simulations of 5–20 s at 1 kHz): it prints a table.
//!
//! Run: `cargo bench --bench arm_table`; `ARM_TABLE_ARMS=arm6` restricts the
//! arms.

#![allow(clippy::print_stdout, clippy::print_stderr, missing_docs)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn lpvkit(bin: &Path, root: &Path, args: &[&str]) -> String {
    let out = Command::new(bin)
        .args(args)
        .current_dir(root)
        .output()
        .unwrap_or_else(|e| panic!("lpvkit {args:?}: {e}"));
    assert!(
        out.status.success(),
        "lpvkit {args:?} failed ({}): {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Columns of a trace.csv (comment lines skipped): name → values.
fn read_trace(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let names: Vec<String> = lines
        .next()
        .expect("a header")
        .split(',')
        .map(str::to_string)
        .collect();
    let mut cols = vec![vec![]; names.len()];
    for l in lines {
        for (j, v) in l.split(',').enumerate() {
            cols[j].push(v.parse::<f64>().unwrap_or(f64::NAN));
        }
    }
    (names, cols)
}

fn col<'a>(t: &'a (Vec<String>, Vec<Vec<f64>>), name: &str) -> &'a [f64] {
    let j =
        t.0.iter()
            .position(|n| n == name)
            .unwrap_or_else(|| panic!("no column {name}"));
    &t.1[j]
}

struct Row {
    hold_deg: f64,
    hold_joint: usize,
    hold_sat_s: f64,
    rmse_min: f64,
    rmse_max: f64,
    track_sat_s: f64,
}

fn saturated_s(out: &Path) -> f64 {
    let text = std::fs::read_to_string(out.join("metrics.json")).expect("metrics.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    v["saturation_s"]
        .as_array()
        .map_or(f64::NAN, |a| a.iter().filter_map(|x| x.as_f64()).sum())
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_lpvkit"));
    let arms: Vec<String> = std::env::var("ARM_TABLE_ARMS")
        .map(|s| s.split(',').map(str::to_string).collect())
        .unwrap_or_else(|_| vec!["arm6".into(), "arm7".into()]);
    let dir = std::env::temp_dir().join(format!("lpvkit-arm-table-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    let s = |p: &Path| p.display().to_string();
    let ctls = [
        "complete",
        "complete, shifting",
        "pd",
        "pd-g",
        "computed-torque",
    ];
    let mut table = vec![];
    for arm in &arms {
        let design = dir.join(format!("{arm}.toml"));
        let gains = dir.join(format!("{arm}_g"));
        lpvkit(
            &bin,
            &root,
            &[
                "init",
                "--urdf",
                &format!("models/{arm}.urdf"),
                "--out",
                &s(&design),
            ],
        );
        lpvkit(
            &bin,
            &root,
            &[
                "synth",
                "--design",
                &s(&design),
                "--out",
                &s(&gains),
                "--quiet",
            ],
        );
        let gj = gains.join("gains.json");
        // The same design with per-joint shifting on (docs/arms.md,
        // "Shifting on the arms"): the one line `init` writes off.
        let text = std::fs::read_to_string(&design).expect("init wrote the design");
        let shifted = text.replacen("\nshifting = false", "\nshifting = true", 1);
        assert_ne!(
            shifted, text,
            "{arm}: init's design has no `shifting = false`"
        );
        let design_s = dir.join(format!("{arm}_shifting.toml"));
        std::fs::write(&design_s, shifted).expect("write the shifting design");
        let gains_s = dir.join(format!("{arm}_gs"));
        lpvkit(
            &bin,
            &root,
            &[
                "synth",
                "--design",
                &s(&design_s),
                "--out",
                &s(&gains_s),
                "--quiet",
            ],
        );
        let gj_s = gains_s.join("gains.json");
        for ctl in ctls {
            let shifting = ctl == "complete, shifting";
            let (design, gj, ctl_arg) = if shifting {
                (&design_s, &gj_s, "complete")
            } else {
                (&design, &gj, ctl)
            };
            let mut row = Row {
                hold_deg: 0.0,
                hold_joint: 0,
                hold_sat_s: 0.0,
                rmse_min: f64::INFINITY,
                rmse_max: 0.0,
                track_sat_s: 0.0,
            };
            for what in ["payload", "track"] {
                let out = dir.join(format!("{arm}_{}_{what}", ctl.replace(", ", "_")));
                let scenario = format!("scenarios/{arm}_{what}.toml");
                let mut args = vec![
                    "simulate".to_string(),
                    "--design".into(),
                    s(design),
                    "--scenario".into(),
                    scenario,
                    "--controller".into(),
                    ctl_arg.into(),
                    "--out".into(),
                    s(&out),
                ];
                if ctl_arg == "complete" {
                    args.extend(["--gains".into(), s(gj)]);
                }
                let a: Vec<&str> = args.iter().map(String::as_str).collect();
                let line = lpvkit(&bin, &root, &a);
                eprintln!("{arm}: {}", line.trim());
                let tr = read_trace(&out.join("trace.csv"));
                let t = col(&tr, "t");
                let n = (1..)
                    .take_while(|i| tr.0.contains(&format!("q{i}")))
                    .count();
                let t_end = t.last().copied().unwrap_or(0.0);
                let sat = saturated_s(&out);
                for i in 1..=n {
                    let q = col(&tr, &format!("q{i}"));
                    let r = col(&tr, &format!("q_ref{i}"));
                    if what == "payload" {
                        let e = t
                            .iter()
                            .zip(q.iter().zip(r))
                            .filter(|(tk, _)| **tk >= t_end - 1.0)
                            .map(|(_, (a, b))| (a - b).abs())
                            .fold(0.0, f64::max)
                            .to_degrees();
                        if e > row.hold_deg || e.is_nan() {
                            row.hold_deg = e;
                            row.hold_joint = i;
                        }
                    } else {
                        let ss: f64 = q.iter().zip(r).map(|(a, b)| (a - b) * (a - b)).sum();
                        let e = (ss / q.len() as f64).sqrt().to_degrees();
                        row.rmse_min = row.rmse_min.min(e);
                        row.rmse_max = row.rmse_max.max(e);
                    }
                }
                if what == "payload" {
                    row.hold_sat_s = sat;
                } else {
                    row.track_sat_s = sat;
                }
            }
            table.push((arm.clone(), ctl, row));
        }
    }
    println!(
        "\n| arm | controller | payload 1.5 kg: max error, last second (worst joint) | sinusoids, 20 s: RMSE per joint | saturated (payload; sinusoids), joint-s |"
    );
    println!("| --- | --- | --- | --- | --- |");
    for (arm, ctl, r) in &table {
        println!(
            "| {arm} | `{ctl}` | {:.3}° (joint {}) | {:.3}–{:.3}° | {:.2}; {:.2} |",
            r.hold_deg, r.hold_joint, r.rmse_min, r.rmse_max, r.hold_sat_s, r.track_sat_s
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
