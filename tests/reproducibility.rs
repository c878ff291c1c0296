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
    Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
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
    ok(
        &lpvkit(&args, threads),
        &format!("lpvkit {}", args.join(" ")),
    );
    (
        std::fs::read(dir.join("trace.csv")).expect("trace.csv"),
        std::fs::read(dir.join("metrics.json")).expect("metrics.json"),
    )
}

#[test]
fn simulate_is_bit_identical_across_runs_and_thread_counts() {
    let base = scratch("sim");
    for controller in ["complete", "ekf", "pd-ac"] {
        let a = simulate(&base.join(format!("{controller}-1")), controller, 3, "1");
        let b = simulate(&base.join(format!("{controller}-2")), controller, 3, "2");
        let c = simulate(&base.join(format!("{controller}-2b")), controller, 3, "2");
        assert!(
            a.0 == b.0 && b.0 == c.0,
            "{controller}: trace.csv differs between runs / thread counts"
        );
        assert!(
            a.1 == b.1 && b.1 == c.1,
            "{controller}: metrics.json differs between runs / thread counts"
        );
        // The comparison can fail: another seed gives another trace.
        let d = simulate(
            &base.join(format!("{controller}-seed4")),
            controller,
            4,
            "2",
        );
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
    for want in [
        format!("# lpvkit_version: {version}"),
        format!("# design_hash: {hash}"),
        "# seed: 11".to_string(),
    ] {
        assert!(
            header.contains(&want.as_str()),
            "trace.csv header lacks `{want}`: {header:?}"
        );
    }
    let m: serde_json::Value = serde_json::from_slice(&metrics).expect("metrics.json is JSON");
    assert_eq!(m["lpvkit_version"], version);
    assert_eq!(m["design_hash"], hash.as_str());
    assert_eq!(m["seed"], 11);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Drops the wall-clock parts of an output: JSON members named `timings_s`
/// and entries whose label says they hold a time; text lines that report one.
fn without_timings(file: &str, bytes: &[u8]) -> String {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.remove("timings_s");
                for x in m.values_mut() {
                    strip(x);
                }
            }
            serde_json::Value::Array(a) => {
                a.retain(|x| {
                    !x.get("label")
                        .and_then(|l| l.as_str())
                        .is_some_and(|l| l.contains("time"))
                });
                for x in a {
                    strip(x);
                }
            }
            _ => {}
        }
    }
    let text = String::from_utf8_lossy(bytes).into_owned();
    if file.ends_with(".json") {
        let mut v: serde_json::Value =
            serde_json::from_str(&text).unwrap_or_else(|e| panic!("{file}: {e}"));
        strip(&mut v);
        v.to_string()
    } else if file.ends_with(".md") {
        text.lines()
            .filter(|l| !l.contains(" s wall") && !l.contains("took"))
            .collect::<Vec<_>>()
            .join("\n")
    } else {
        text
    }
}

/// `lpvkit reproduce` on a short horizon with 1 and 2 rayon threads: every
/// figure is byte-identical, every other output identical up to its
/// wall-clock timings; the outputs carry the version, design hash and seed.
#[test]
fn reproduce_is_identical_across_thread_counts() {
    let base = scratch("reproduce");
    let mut outs = vec![];
    for threads in ["1", "2"] {
        let dir = base.join(format!("t{threads}"));
        let d = dir.display().to_string();
        let args = [
            "reproduce",
            "--horizon",
            "2",
            "--seed",
            "5",
            "--quiet",
            "--out",
            d.as_str(),
        ];
        ok(
            &lpvkit(&args, threads),
            &format!("RAYON_NUM_THREADS={threads} lpvkit {}", args.join(" ")),
        );
        outs.push(dir);
    }
    let mut names: Vec<String> = std::fs::read_dir(&outs[0])
        .expect("output dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert!(
        names.iter().any(|n| n == "tables.json") && names.iter().any(|n| n.ends_with(".svg")),
        "{names:?}"
    );
    for n in &names {
        let a = std::fs::read(outs[0].join(n)).expect("file");
        let b =
            std::fs::read(outs[1].join(n)).unwrap_or_else(|_| panic!("{n} missing with 2 threads"));
        if n.ends_with(".svg") || n.ends_with(".png") {
            assert!(a == b, "{n} differs between 1 and 2 threads");
        } else {
            assert_eq!(
                without_timings(n, &a),
                without_timings(n, &b),
                "{n} differs between 1 and 2 threads"
            );
        }
    }
    // Provenance of the report.
    let hash = design_hash();
    let version = env!("CARGO_PKG_VERSION");
    let t: serde_json::Value =
        serde_json::from_slice(&std::fs::read(outs[0].join("tables.json")).expect("tables.json"))
            .expect("JSON");
    assert_eq!(t["lpvkit_version"], version);
    assert_eq!(t["design_hash"], hash.as_str());
    assert_eq!(t["seed"], 5);
    let md = std::fs::read_to_string(outs[0].join("report.md")).expect("report.md");
    assert!(
        md.contains(version) && md.contains(&hash[..16]) && md.contains("seed 5"),
        "report.md lacks its provenance"
    );
    let g: serde_json::Value =
        serde_json::from_slice(&std::fs::read(outs[0].join("gains.json")).expect("gains.json"))
            .expect("JSON");
    assert_eq!(g["provenance"]["lpvkit_version"], version);
    assert_eq!(g["provenance"]["design_hash"], hash.as_str());
    let _ = std::fs::remove_dir_all(&base);
}

/// `lpvkit synth` output carries the lpvkit version and the design hash.
#[test]
fn synth_gains_carry_version_and_design_hash() {
    let dir = scratch("synth");
    let d = dir.display().to_string();
    let args = [
        "synth",
        "--design",
        "designs/tiago_head.toml",
        "--out",
        d.as_str(),
    ];
    ok(&lpvkit(&args, "2"), "lpvkit synth");
    let hash = design_hash();
    let version = env!("CARGO_PKG_VERSION");
    let g: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("gains.json")).expect("gains.json"))
            .expect("JSON");
    assert_eq!(g["provenance"]["lpvkit_version"], version);
    assert_eq!(g["provenance"]["design_hash"], hash.as_str());
    let y = std::fs::read_to_string(dir.join("gains.yaml")).expect("gains.yaml");
    assert!(
        y.contains(version) && y.contains(&hash),
        "gains.yaml lacks its provenance"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 9 asks every output, gains included, to carry the seed; and the same
/// design to give the same bytes. A synthesis draws no random numbers, so its
/// seed is `null`; the certificate records iteration counts, not times.
/// The four syntheses run concurrently (issue 17): two runs on two rayon
/// threads and one serial run on one thread give the same bytes.
#[test]
fn synth_gains_carry_the_seed_and_are_bit_identical() {
    let dir = scratch("synth-seed");
    let mut bytes = vec![];
    for (k, threads) in ["2", "2", "1"].into_iter().enumerate() {
        let d = dir.join(format!("r{k}")).display().to_string();
        let args = [
            "synth",
            "--design",
            "designs/tiago_head.toml",
            "--out",
            d.as_str(),
        ];
        ok(&lpvkit(&args, threads), "lpvkit synth");
        bytes
            .push(std::fs::read(dir.join(format!("r{k}")).join("gains.json")).expect("gains.json"));
    }
    let g: serde_json::Value = serde_json::from_slice(&bytes[0]).expect("JSON");
    assert!(
        g["provenance"].get("seed").is_some(),
        "gains.json has no seed"
    );
    assert!(
        bytes[0] == bytes[1],
        "gains.json differs between two runs of the same design"
    );
    assert!(
        bytes[0] == bytes[2],
        "gains.json differs between the parallel (2 threads) and the serial (1 thread) synthesis"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
