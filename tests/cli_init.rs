//! `lpvkit init`: the written design loads unchanged, its values are the
//! URDF's limits (read independently with robot-urdf), `lpvkit model` runs on
//! it, and bad input exits with code 2.

use lpv_model::design::StateRef;
use lpv_model::{Design, LpvModel};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn lpvkit(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lpvkit"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("lpvkit runs")
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lpvkit-cli-init-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `lpvkit init` on a URDF (stdout) and loads the text as a design file
/// placed in the repository root (where its relative `urdf` path resolves).
fn init_stdout(urdf: &str) -> (String, Design) {
    let out = lpvkit(&["init", "--urdf", urdf]);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let design = Design::from_toml_str(&text, &root().join("init-output.toml"))
        .unwrap_or_else(|e| panic!("the design of {urdf} does not load: {e}\n{text}"));
    (text, design)
}

/// The design's box, limits, outputs and weights against the URDF, read on its own.
fn check_against_urdf(design: &Design, urdf: &Path) {
    let chain = robot_urdf::Model::from_urdf_file(urdf, None, None).unwrap();
    let n = chain.nv();
    assert_eq!(design.n_joints(), n);
    assert_eq!(design.robot.model.joint_names(), chain.joint_names());
    let m = &design.model;
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
    for (i, l) in chain.joint_limits().iter().enumerate() {
        assert!(
            close(m.q_min[i], l.lower),
            "q_min[{i}] {} vs {}",
            m.q_min[i],
            l.lower
        );
        assert!(
            close(m.q_max[i], l.upper),
            "q_max[{i}] {} vs {}",
            m.q_max[i],
            l.upper
        );
        assert!(close(m.qd_max[i], l.velocity), "qd_max[{i}]");
        assert!(close(m.qd_min[i], -l.velocity), "qd_min[{i}]");
        assert!(close(m.tau_max[i], l.effort), "tau_max[{i}]");
        // Bryson's maximum admissible values (Eq. 26) are the limits.
        let c = &design.controller;
        assert!(close(c.d_q[i], l.velocity));
        assert!(close(c.d_q[n + i], l.lower.abs().max(l.upper.abs())));
        if m.input.is_torque() {
            assert!(close(c.d_r[i], l.effort));
        } else {
            // Inertia-normalised (N > 2): admissible accelerations
            // τ_max,i / max_box M_ii, the max at least M_ii at the box centre.
            assert!(close(c.d_r[i] * m.inertia_max[i], l.effort), "d_r[{i}]");
            let centre: Vec<f64> = (0..n).map(|j| 0.5 * (m.q_min[j] + m.q_max[j])).collect();
            let mut data = robot_urdf::Data::new(&chain);
            let mm = robot_urdf::crba(&chain, &mut data, &centre).unwrap();
            assert!(
                m.inertia_max[i] >= mm[(i, i)] * (1.0 - 1e-12),
                "inertia_max[{i}]"
            );
        }
        let qc = c.q_c();
        assert!(close(qc[i], 0.99 / (l.velocity * l.velocity)));
    }
    // Every velocity and position measured, the positions regulated.
    let want: Vec<StateRef> = (0..n)
        .map(StateRef::Velocity)
        .chain((0..n).map(StateRef::Position))
        .collect();
    assert_eq!(m.measured, want);
    assert_eq!(
        m.regulated,
        (0..n).map(StateRef::Position).collect::<Vec<_>>()
    );
    assert!(matches!(
        design.scheduling.mode,
        lpv_model::design::SchedulingMode::Auto
    ));
    assert_eq!(design.observer.r_o.len(), 2 * n);
}

#[test]
fn tiago_design_loads_builds_a_model_and_runs_lpvkit_model() {
    let urdf = "models/tiago_head.urdf";
    let (text, design) = init_stdout(urdf);
    check_against_urdf(&design, &root().join(urdf));
    // Commented: every key line carries a comment.
    for l in text
        .lines()
        .filter(|l| l.contains(" = ") && !l.starts_with('#'))
    {
        assert!(l.contains(" # "), "uncommented line: {l}");
    }
    let model = LpvModel::from_design(&design).expect("auto embedding of the head");
    assert_eq!(model.n_joints, 2);
    assert_eq!(model.vertices.len(), 1 << model.params.len());
    assert_eq!(model.c.nrows(), 4);

    // --out: the urdf path is relative to the written file, and `lpvkit model` reads it.
    let dir = tmp_dir("tiago").join("sub");
    let file = dir.join("tiago.toml");
    let out = lpvkit(&["init", "--urdf", urdf, "--out", file.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stdout.is_empty(),
        "the design goes to the file, not stdout"
    );
    let written = std::fs::read_to_string(&file).unwrap();
    let from_file = Design::from_file(&file).expect("the --out file loads");
    assert_eq!(
        from_file.robot.urdf.canonicalize().unwrap(),
        root().join(urdf).canonicalize().unwrap()
    );
    assert!(!from_file.robot.urdf_as_written.starts_with('/') || cfg!(windows));
    assert!(written.contains("relative to this file's directory"));
    let m = lpvkit(&["model", "--design", file.to_str().unwrap(), "--json"]);
    assert!(m.status.success(), "{}", String::from_utf8_lossy(&m.stderr));
    let v: serde_json::Value = serde_json::from_slice(&m.stdout).unwrap();
    assert_eq!(v["joints"].as_array().unwrap().len(), 2);
    assert_eq!(
        v["vertices"].as_array().unwrap().len(),
        model.vertices.len()
    );
    let _ = std::fs::remove_dir_all(dir.parent().unwrap());
}

#[test]
fn arm3_and_arm6_designs_load_with_the_urdf_limits() {
    for urdf in ["models/arm3.urdf", "models/arm6.urdf"] {
        let (_, design) = init_stdout(urdf);
        check_against_urdf(&design, &root().join(urdf));
        assert!(
            !design.controller.shifting,
            "{urdf}: shifting off for N > 2"
        );
        assert_eq!(
            design.model.input,
            lpv_model::design::InputScheme::InertiaNormalised,
            "{urdf}: the inertia-normalised input for N > 2"
        );
    }
}

#[test]
fn bad_input_exits_2_with_a_message() {
    let out = lpvkit(&["init", "--urdf", "models/does_not_exist.urdf"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("does_not_exist.urdf"), "{err}");
    assert!(out.stdout.is_empty());

    let out = lpvkit(&[
        "init",
        "--urdf",
        "models/arm3.urdf",
        "--tip",
        "no_such_link",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no_such_link"), "{err}");

    let out = lpvkit(&["init"]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "missing --urdf is a usage error"
    );
}

#[test]
fn help_has_an_example() {
    let out = lpvkit(&["init", "--help"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("lpvkit init --urdf models/tiago_head.urdf"),
        "{text}"
    );
}
