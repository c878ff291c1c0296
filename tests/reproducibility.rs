//! Reproducibility and provenance, through the `lpvkit` binary:
//!
//! - same seed, design and scenario ⇒ bit-identical `trace.csv` and
//!   `metrics.json`, across runs and across thread counts
//!   (`RAYON_NUM_THREADS=1` vs `2`); a different seed changes the trace (so
//!   the comparison can fail);
//! - every output file carries the lpvkit version, the SHA-256 of the design
//!   file (recomputed here) and the seed.
//!
//! The runs use `--reference-gains` (closed-form Riccati gains, no LMI solve)
//! to stay fast; the synthesised path shares the simulator and writer.

use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn lpvkit(args: &[&str], threads: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lpvkit"))
        .args(args)
        .current_dir(root())
        .env("RAYON_NUM_THREADS", threads)
        .stdin(Stdio::null())
        .output()
        .expect("lpvkit runs")
}

fn ok(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what}: exit {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lpvkit-repro-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn design_hash() -> String {
    let bytes = std::fs::read(root().join("designs/tiago_head.toml")).expect("design");
    Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// One `simulate` run into `dir`; returns (trace.csv, metrics.json) bytes.
fn simulate(dir: &Path, controller: &str, seed: u64, threads: &str) -> (Vec<u8>, Vec<u8>) {
    let out_dir = dir.display().to_string();
    let seed = seed.to_string();
    let args = [
        "simulate",
        "--design",
        "designs/tiago_head.toml",
        "--scenario",
        "scenarios/t2_mass.toml",
        "--controller",
        controller,
        "--reference-gains",
        "--seed",
        seed.as_str(),
        "--duration",
        "30",
        "--out",
        out_dir.as_str(),
    ];
    ok(&lpvkit(&args, threads), &format!("lpvkit {}", args.join(" ")));
    (std::fs::read(dir.join("trace.csv")).expect("trace.csv"), std::fs::read(dir.join("metrics.json")).expect("metrics.json"))
}

#[test]
fn simulate_is_bit_identical_across_runs_and_thread_counts() {
    let base = scratch("sim");
    for controller in ["complete", "ekf", "pd-ac"] {
        let a = simulate(&base.join(format!("{controller}-1")), controller, 3, "1");
        let b = simulate(&base.join(format!("{controller}-2")), controller, 3, "2");
        let c = simulate(&base.join(format!("{controller}-2b")), controller, 3, "2");
        assert!(a.0 == b.0 && b.0 == c.0, "{controller}: trace.csv differs between runs / thread counts");
        assert!(a.1 == b.1 && b.1 == c.1, "{controller}: metrics.json differs between runs / thread counts");
        // The comparison can fail: another seed gives another trace.
        let d = simulate(&base.join(format!("{controller}-seed4")), controller, 4, "2");
        assert_ne!(a.0, d.0, "{controller}: the seed does not reach the trace");
    }
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn simulate_outputs_carry_version_design_hash_and_seed() {
    let dir = scratch("prov");
    let (trace, metrics) = simulate(&dir, "complete", 11, "2");
    let trace = String::from_utf8(trace).expect("utf-8");
    let hash = design_hash();
    let version = env!("CARGO_PKG_VERSION");
    let header: Vec<&str> = trace.lines().take_while(|l| l.starts_with('#')).collect();
    for want in [format!("# lpvkit_version: {version}"), format!("# design_hash: {hash}"), "# seed: 11".to_string()] {
        assert!(header.contains(&want.as_str()), "trace.csv header lacks `{want}`: {header:?}");
    }
    let m: serde_json::Value = serde_json::from_slice(&metrics).expect("metrics.json is JSON");
    assert_eq!(m["lpvkit_version"], version);
    assert_eq!(m["design_hash"], hash.as_str());
    assert_eq!(m["seed"], 11);
    let _ = std::fs::remove_dir_all(&dir);
}
