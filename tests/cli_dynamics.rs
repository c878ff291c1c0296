//! `lpvkit dynamics` end to end: the built binary on the shipped TIAGo head,
//! checked against the paper's closed form (Eq. 2), and input errors (exit 2,
//! message naming the file).

use serde_json::Value;
use std::process::Command;

fn lpvkit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lpvkit"))
}

fn tiago() -> String {
    format!("{}/models/tiago_head.urdf", env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli_dynamics");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

#[test]
fn tiago_states_file_matches_eq2() {
    let states = tmp("states.json");
    std::fs::write(
        &states,
        r#"[{"q": [0.3, -0.5], "qd": [1.2, -0.7], "qdd": [2.0, 1.0]},
            {"q": [-1.0, 0.6], "qd": [-2.5, 0.4], "qdd": [0.0, -3.0]},
            {"q": [0.0, 0.0]}]"#,
    )
    .unwrap();
    let out = lpvkit()
        .args(["dynamics", "--urdf", &tiago(), "--states"])
        .arg(&states)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        doc["joints"],
        serde_json::json!(["head_1_joint", "head_2_joint"])
    );
    assert_eq!(doc["b_pairs"], serde_json::json!([[0, 1]]));
    let st = doc["states"].as_array().unwrap();
    assert_eq!(st.len(), 3);
    let (m2, dx, dy) = (0.661, 0.047, 0.055);
    let (izz1, ixx2, iyy2, izz2) = (0.889e-3, 4.620e-3, 4.861e-3, 3.132e-3);
    for s in st {
        let q: Vec<f64> = s["q"].as_array().unwrap().iter().map(f).collect();
        let qd: Vec<f64> = s["qd"].as_array().unwrap().iter().map(f).collect();
        let qdd: Vec<f64> = s["qdd"].as_array().unwrap().iter().map(f).collect();
        let (s2, c2) = q[1].sin_cos();
        let m11 = izz1 + m2 * (s2 * dy - c2 * dx).powi(2) + ixx2 * s2 * s2 + iyy2 * c2 * c2;
        let m22 = izz2 + m2 * (dx * dx + dy * dy);
        let b11 =
            2.0 * m2 * (s2 * dx + c2 * dy) * (s2 * dy - c2 * dx) + 2.0 * (ixx2 - iyy2) * s2 * c2;
        let g2 = m2 * (c2 * dx - s2 * dy) * 9.81;
        assert!((f(&s["M"][0][0]) - m11).abs() < 1e-12);
        assert!((f(&s["M"][1][1]) - m22).abs() < 1e-12);
        assert!(f(&s["M"][0][1]).abs() < 1e-12);
        assert!((f(&s["B"][0][0]) - b11).abs() < 1e-12);
        assert!((f(&s["C"][1][0]) + 0.5 * b11).abs() < 1e-12);
        assert!((f(&s["G"][1]) - g2).abs() < 1e-12);
        let tau1 = m11 * qdd[0] + b11 * qd[0] * qd[1];
        let tau2 = m22 * qdd[1] - 0.5 * b11 * qd[0] * qd[0] + g2;
        assert!((f(&s["tau"][0]) - tau1).abs() < 1e-12);
        assert!((f(&s["tau"][1]) - tau2).abs() < 1e-12);
        // nle = C(q, q̇) q̇ + G
        for i in 0..2 {
            let cq: f64 = (0..2).map(|j| f(&s["coriolis_matrix"][i][j]) * qd[j]).sum();
            assert!((f(&s["nle"][i]) - cq - f(&s["G"][i])).abs() < 1e-12);
        }
    }
}

#[test]
fn one_state_from_flags_and_gravity() {
    let out = lpvkit()
        .args([
            "dynamics",
            "--urdf",
            &tiago(),
            "--q",
            "0.2,-0.4",
            "--qd",
            "-1,0.5",
            "--gravity",
            "0,0,-1.62",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: Value = serde_json::from_slice(&out.stdout).unwrap();
    let s = &doc["states"][0];
    let (s2, c2) = (-0.4f64).sin_cos();
    let g2 = 0.661 * (c2 * 0.047 - s2 * 0.055) * 1.62;
    assert!((f(&s["G"][1]) - g2).abs() < 1e-12);
    assert_eq!(s["qdd"], serde_json::json!([0.0, 0.0]));
}

#[test]
fn malformed_urdf_is_an_input_error_naming_the_file() {
    let bad = tmp("broken_model.urdf");
    std::fs::write(&bad, "<robot name=\"x\"><link name=\"a\"></robot>").unwrap();
    let out = lpvkit()
        .args(["dynamics", "--urdf"])
        .arg(&bad)
        .args(["--q", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken_model.urdf"), "{err}");
    assert!(out.stdout.is_empty());
}

#[test]
fn bad_states_are_input_errors() {
    let states = tmp("bad_states.json");
    std::fs::write(&states, r#"[{"q": [0.1, 0.2, 0.3]}]"#).unwrap();
    let out = lpvkit()
        .args(["dynamics", "--urdf", &tiago(), "--states"])
        .arg(&states)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad_states.json") && err.contains("state 0"),
        "{err}"
    );
    let out = lpvkit()
        .args(["dynamics", "--urdf", &tiago(), "--q", "0.1,x"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--q"));
    let out = lpvkit()
        .args(["dynamics", "--urdf", "no/such/file.urdf", "--q", "0,0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such/file.urdf"));
}
