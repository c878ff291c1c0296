//! `lpvkit model`: the human summary, the JSON document, and input errors.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn lpvkit(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lpvkit"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("lpvkit runs")
}

/// A copy of the shipped design with `from → to`, written to a temp file whose
/// URDF path is absolute (so it resolves from the temp directory).
fn variant(name: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("designs/tiago_head.toml")).unwrap();
    let urdf = root().join("models/tiago_head.urdf");
    let text = text
        .replace(
            "urdf = \"../models/tiago_head.urdf\"",
            &format!("urdf = {:?}", urdf.display().to_string()),
        )
        .replacen(from, to, 1);
    let dir = std::env::temp_dir().join(format!("lpvkit-cli-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn json_document_has_the_agreed_keys() {
    let out = lpvkit(&["model", "--design", "designs/tiago_head.toml", "--json"]);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    for k in [
        "scheduling",
        "vertices",
        "ts",
        "A",
        "B",
        "Ac",
        "Bc",
        "C",
        "exactness",
    ] {
        assert!(v.get(k).is_some(), "key `{k}` missing");
    }
    let s = v["scheduling"].as_array().unwrap();
    assert_eq!(s.len(), 2);
    assert_eq!(s[0]["name"], "phi1");
    assert_eq!(s[0]["expr"], "M11");
    assert_eq!(s[1]["expr"], "C21 * qd1");
    let (lo, hi) = (s[0]["min"].as_f64().unwrap(), s[0]["max"].as_f64().unwrap());
    assert!(0.0055 < lo && lo < hi && hi < 0.0091, "{lo} {hi}");
    assert_eq!(v["vertices"].as_array().unwrap().len(), 4);
    assert_eq!(
        v["vertices"][1][0].as_f64().unwrap(),
        hi,
        "Eq. (10) order: vertex 2 has phi1 at its upper bound"
    );
    assert!((v["ts"].as_f64().unwrap() - 0.01).abs() < 1e-15);
    for k in ["A", "Ac"] {
        let m = v[k].as_array().unwrap();
        assert_eq!(m.len(), 4);
        assert_eq!(m[0].as_array().unwrap().len(), 4);
        assert_eq!(m[0][0].as_array().unwrap().len(), 4);
    }
    for k in ["B", "Bc"] {
        assert_eq!(v[k][0].as_array().unwrap().len(), 4);
        assert_eq!(v[k][0][0].as_array().unwrap().len(), 2);
    }
    assert_eq!(
        v["C"],
        serde_json::json!([
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0]
        ])
    );
    assert!(v["exactness"]["embedding_max_abs"].as_f64().unwrap() < 1e-9);
    // Discrete kinematic rows: A ≈ I + Ts·Ac to first order.
    let a = &v["A"][0];
    assert!((a[2][0].as_f64().unwrap() - 0.01).abs() < 1e-4);
}

#[test]
fn human_summary_names_parameters_and_exactness() {
    let out = lpvkit(&["model", "--design", "designs/tiago_head.toml"]);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = String::from_utf8(out.stdout).unwrap();
    for part in [
        "phi1 = M11",
        "phi2 = C21 * qd1",
        "vertex 4",
        "exactness",
        "A (ZOH)",
        "not affine",
    ] {
        assert!(s.contains(part), "`{part}` missing from:\n{s}");
    }
}

/// A reduced design prints the reduction's error and the two quantities the
/// closed loop relies on (vertex M⁻¹ definiteness, the disturbance
/// observer's loop factor), with the values the README quotes in range.
#[test]
fn reduced_design_reports_the_loop_factor_and_vertex_definiteness() {
    let out = lpvkit(&["model", "--design", "designs/arm6.toml"]);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = String::from_utf8(out.stdout).unwrap();
    let value_after = |key: &str| -> f64 {
        let i = s
            .find(key)
            .unwrap_or_else(|| panic!("`{key}` missing from:\n{s}"));
        s[i + key.len()..]
            .split_whitespace()
            .next()
            .and_then(|w| w.trim_end_matches(',').parse().ok())
            .unwrap_or_else(|| panic!("no number after `{key}`"))
    };
    let loop_factor = value_after("ρ(I − M_red M⁻¹): max");
    assert!(loop_factor > 0.0 && loop_factor < 1.0, "{loop_factor}");
    let min_eig = value_after("smallest eigenvalue of sym(M⁻¹) over the vertices");
    assert!(min_eig > 0.0, "{min_eig}");
    assert!(s.contains("reduction (pca): 1 of 57"), "{s}");
    assert!(!s.contains("warning:"), "{s}");
}

#[test]
fn bad_design_is_an_input_error_naming_the_key() {
    let p = variant(
        "unknown_key.toml",
        "ts = \"10 ms\"",
        "ts = \"10 ms\"\ntsx = 1",
    );
    let out = lpvkit(&["model", "--design", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("model.tsx") && err.contains("unknown_key.toml"),
        "{err}"
    );

    let p = variant(
        "bad_unit.toml",
        "tau_max = \"6 N*m\"",
        "tau_max = \"6 deg\"",
    );
    let out = lpvkit(&["model", "--design", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("model.tau_max") && err.contains("deg"),
        "{err}"
    );

    let p = variant("bad_expr.toml", "\"C21 * qd1\"", "\"C21 * qd1 +\"");
    let out = lpvkit(&["model", "--design", p.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("scheduling.param[1].expr") && err.contains("column 12"),
        "{err}"
    );
    assert!(out.stdout.is_empty());

    let out = lpvkit(&[
        "model",
        "--design",
        Path::new("designs/does_not_exist.toml").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("does_not_exist.toml"));
}
