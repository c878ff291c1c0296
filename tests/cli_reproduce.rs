//! `lpvkit reproduce` end to end, on a short horizon: the files it promises,
//! a non-terminal stderr without progress output, the same numbers whatever
//! the thread count, and input errors with exit code 2.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lpvkit"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "lpvkit-cli-reproduce-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn tables(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("tables.json")).expect("tables.json written");
    let v: serde_json::Value = serde_json::from_str(&text).expect("tables.json is JSON");
    serde_json::json!({ "tables": v["tables"], "claims": v["claims"], "synthesis": v["synthesis"] })
}

#[test]
fn reproduce_writes_the_report_and_is_deterministic_across_thread_counts() {
    let mut outs = Vec::new();
    for threads in ["1", "2"] {
        let out = scratch(&format!("t{threads}"));
        let docs = out.join("docs");
        let r = bin()
            .args(["reproduce", "--horizon", "3", "--out"])
            .arg(&out)
            .arg("--docs")
            .arg(&docs)
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .expect("runs");
        assert!(
            r.status.success(),
            "exit {:?}: {}",
            r.status,
            String::from_utf8_lossy(&r.stderr)
        );
        // stderr is a pipe here: no progress bar is drawn.
        assert!(
            r.stderr.is_empty(),
            "stderr: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        for f in [
            "report.md",
            "tables.json",
            "gains.json",
            "README-section.md",
        ] {
            assert!(out.join(f).is_file(), "{f} missing");
        }
        for fig in [
            "fig4",
            "fig6",
            "fig7",
            "fig8",
            "fig9",
            "fig9_paper",
            "fig10",
        ] {
            let svg = std::fs::read_to_string(out.join(format!("{fig}.svg"))).expect("svg");
            assert!(svg.starts_with("<svg"), "{fig}.svg");
            let png = std::fs::read(out.join(format!("{fig}.png"))).expect("png");
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{fig}.png");
            assert_eq!(
                std::fs::read(docs.join(format!("{fig}.png"))).expect("docs copy"),
                png
            );
        }
        let md = std::fs::read_to_string(out.join("report.md")).unwrap();
        for t in [
            "Table 3", "Table 5", "Table 6", "Table 8", "Table 9", "Table 10", "γ_o", "γ_c",
        ] {
            assert!(md.contains(t), "report.md lacks {t}");
        }
        outs.push(out);
    }
    assert_eq!(
        tables(&outs[0]),
        tables(&outs[1]),
        "numbers depend on the thread count"
    );
    for o in outs {
        let _ = std::fs::remove_dir_all(o);
    }
}

#[test]
fn quiet_prints_nothing_and_bad_inputs_exit_2() {
    let out = scratch("bad");
    let r = bin()
        .args([
            "reproduce",
            "--quiet",
            "--design",
            "no/such/design.toml",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(r.stdout.is_empty());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("no/such/design.toml"), "{err}");
    let r = bin()
        .args(["reproduce", "--quiet", "--horizon=0", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--horizon"));
    assert!(!out.exists(), "nothing written on an input error");
}

#[test]
fn solver_flag_reaches_every_synthesis() {
    // The same case study with Clarabel and with the default (Schur, Clarabel
    // as fallback): both certified, the γ's within 1e-4 relative (the two
    // interior-point methods stop at different points of the same optimum),
    // and not bit-identical, which they would be if the flag were ignored.
    let mut syn = Vec::new();
    for solver in ["clarabel", "auto"] {
        let out = scratch(&format!("solver-{solver}"));
        let r = bin()
            .args(["reproduce", "--quiet", "--horizon", "1", "--solver", solver])
            .arg("--out")
            .arg(&out)
            .output()
            .expect("runs");
        assert!(
            r.status.success(),
            "--solver {solver}: exit {:?}: {}",
            r.status,
            String::from_utf8_lossy(&r.stderr)
        );
        let s = tables(&out)["synthesis"].clone();
        for c in s["certificates"].as_array().expect("certificates") {
            assert_eq!(c["certified"], true, "--solver {solver}: {c}");
        }
        syn.push(s);
        let _ = std::fs::remove_dir_all(out);
    }
    for key in ["gamma_o", "gamma_c"] {
        let (a, b) = (
            syn[0][key].as_f64().expect(key),
            syn[1][key].as_f64().expect(key),
        );
        assert!((a - b).abs() <= 1e-4 * a.abs(), "{key}: {a} vs {b}");
    }
    assert_ne!(
        syn[0], syn[1],
        "Clarabel's syntheses equal to the last bit to the default's: --solver ignored?"
    );
    let r = bin()
        .args(["reproduce", "--quiet", "--solver", "mosek"])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--solver"));
}
