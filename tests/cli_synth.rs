//! `lpvkit synth` and `lpvkit inspect` end to end on the shipped TIAGo head:
//! the files written (gains.json self-contained with the design's SHA-256,
//! gains.yaml a ROS 2 parameter file that parses back to the same numbers,
//! SDPA exports), the counts beside Tables 5 and 6, and the exit codes
//! (2 input, 3 infeasible).

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn lpvkit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lpvkit"))
}

fn design() -> String {
    format!("{}/designs/tiago_head.toml", env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("cli_synth")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

/// Reads `<key>`, `<key>_rows`, `<key>_cols` of a YAML map as a row-major matrix.
fn yaml_matrix(map: &serde_yaml::Value, key: &str) -> Vec<Vec<f64>> {
    let flat: Vec<f64> = map[key]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let rows = map[format!("{key}_rows").as_str()].as_u64().unwrap() as usize;
    let cols = map[format!("{key}_cols").as_str()].as_u64().unwrap() as usize;
    assert_eq!(flat.len(), rows * cols, "{key}");
    flat.chunks(cols).map(<[f64]>::to_vec).collect()
}

/// stderr is not a terminal here: `lpvkit synth` writes one line per solve,
/// `synth: <problem>: <outcome>, <k> iterations, <t> s (<m> rows)`, no
/// escape sequence, nothing else; every problem of the design appears, and
/// the RUIO's scaling solve before the RUIO.
fn progress_lines_are_one_summary_per_solve(stderr: &str) {
    assert!(
        !stderr.contains('\x1b'),
        "escape sequence on stderr:\n{stderr}"
    );
    let mut names = vec![];
    for line in stderr.lines() {
        let rest = line
            .strip_prefix("synth: ")
            .unwrap_or_else(|| panic!("unexpected stderr line {line:?}"));
        let (name, rest) = rest.split_once(": ").unwrap();
        let (outcome, rest) = rest.split_once(", ").unwrap();
        assert!(outcome.starts_with("solved"), "{line}");
        let (iters, rest) = rest.split_once(" iterations, ").unwrap();
        let iters: u32 = iters.parse().unwrap_or_else(|_| panic!("{line}"));
        assert!((1..200).contains(&iters), "{line}");
        let (secs, rows) = rest.split_once(" s (").unwrap();
        let secs: f64 = secs.parse().unwrap_or_else(|_| panic!("{line}"));
        assert!(secs > 0.0 && secs.is_finite(), "{line}");
        let rows: usize = rows
            .strip_suffix(" rows)")
            .and_then(|r| r.parse().ok())
            .unwrap_or_else(|| panic!("{line}"));
        assert!(rows > 0, "{line}");
        names.push(name.to_string());
    }
    for want in ["ruio", "shifting", "static_fast", "static_slow"] {
        assert!(
            names.iter().any(|n| n == want),
            "no summary of {want}:\n{stderr}"
        );
    }
    let first = |n: &str| names.iter().position(|x| x == n).unwrap();
    assert!(first("ruio (scaling)") < first("ruio"), "{stderr}");
}

#[test]
fn synth_writes_certified_self_contained_gains() {
    let out = tmp("tiago");
    let sdpa = out.join("sdpa");
    let res = lpvkit()
        .args(["synth", "--design", &design(), "--out"])
        .arg(&out)
        .arg("--sdpa")
        .arg(&sdpa)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&res.stdout);
    assert!(
        res.status.success(),
        "exit {:?}\nstdout {stdout}\nstderr {}",
        res.status,
        String::from_utf8_lossy(&res.stderr)
    );
    assert!(stdout.contains("CERTIFIED"), "{stdout}");
    progress_lines_are_one_summary_per_solve(&String::from_utf8_lossy(&res.stderr));

    let text = std::fs::read_to_string(out.join("gains.json")).unwrap();
    let g: Value = serde_json::from_str(&text).unwrap();
    // provenance: version and the design file's SHA-256
    let bytes = std::fs::read(design()).unwrap();
    assert_eq!(
        g["provenance"]["design_hash"].as_str().unwrap(),
        sha256_hex(&bytes)
    );
    assert_eq!(
        g["provenance"]["lpvkit_version"].as_str().unwrap(),
        env!("CARGO_PKG_VERSION")
    );
    // self-contained: plant, observer, controller, statics, certificates
    assert_eq!(g["plant"]["a"].as_array().unwrap().len(), 4);
    assert_eq!(g["observer"]["e"].as_array().unwrap().len(), 4);
    assert_eq!(g["controller"]["k"].as_array().unwrap().len(), 4);
    assert_eq!(g["controller"]["k"][0].as_array().unwrap().len(), 4);
    assert_eq!(g["static_controllers"].as_array().unwrap().len(), 2);
    for c in g["certificates"].as_array().unwrap() {
        assert!(c["certified"].as_bool().unwrap(), "{}", c["problem"]);
    }
    // the same structure deserialises into the schema type
    let typed: lpv_runtime::gains::GainSet = serde_json::from_str(&text).unwrap();
    assert_eq!(typed.controller.regions.len(), 4);

    // controller.json: beside gains.json, self-contained: copied alone into
    // an empty directory it loads and steps, with the gain set's matrices.
    let ctl_text = std::fs::read_to_string(out.join("controller.json")).unwrap();
    let c: Value = serde_json::from_str(&ctl_text).unwrap();
    assert_eq!(c["observer"], g["observer"]);
    assert_eq!(c["controller"], g["controller"]);
    assert_eq!(c["plant"], g["plant"]);
    assert_eq!(c["provenance"], g["provenance"]);
    let alone = tmp("tiago_controller_alone");
    std::fs::write(alone.join("controller.json"), &ctl_text).unwrap();
    assert_eq!(std::fs::read_dir(&alone).unwrap().count(), 1);
    let mut ctl = lpv_runtime::Controller::from_file(alone.join("controller.json"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((ctl.n_y(), ctl.n_ref(), ctl.n_u()), (3, 2, 2));
    ctl.reset(&[0.1, -0.2]).unwrap();
    let mut tau = [0.0; 2];
    let mut moved = false;
    for k in 0..100 {
        let flags = ctl
            .step(
                &[0.0, 0.1, -0.2],
                &[0.3 * (k as f64 * 0.05).sin(), 0.2],
                &mut tau,
            )
            .unwrap();
        assert!(!flags.fault(), "step {k}: {flags:?}");
        assert!(tau.iter().all(|t| t.is_finite()), "step {k}: {tau:?}");
        moved |= tau.iter().any(|t| t.abs() > 1e-6);
    }
    assert!(moved, "the loaded controller never commanded a torque");

    // gains.yaml: a ROS 2 parameter file that parses back to the same numbers, bit for bit
    let y: serde_yaml::Value =
        serde_yaml::from_str(&std::fs::read_to_string(out.join("gains.yaml")).unwrap()).unwrap();
    let params = &y["lpvkit_controller"]["ros__parameters"];
    assert!(params.is_mapping(), "no <node>: ros__parameters: map");
    assert_eq!(params["design_hash"].as_str().unwrap(), sha256_hex(&bytes));
    for n in 0..4 {
        assert_eq!(
            yaml_matrix(&params["plant"], &format!("A_{n}")),
            matrix(&g["plant"]["a"][n])
        );
        assert_eq!(
            yaml_matrix(&params["observer"], &format!("E_{n}")),
            matrix(&g["observer"]["e"][n])
        );
        assert_eq!(
            yaml_matrix(&params["observer"], &format!("L_{n}")),
            matrix(&g["observer"]["l"][n])
        );
        for m in 0..4 {
            assert_eq!(
                yaml_matrix(&params["controller"], &format!("K_{n}_{m}")),
                matrix(&g["controller"]["k"][n][m])
            );
            assert_eq!(
                yaml_matrix(&params["controller"], &format!("S_{n}_{m}")),
                matrix(&g["controller"]["s"][n][m])
            );
        }
        assert_eq!(
            yaml_matrix(&params["static_fast"], &format!("K_{n}")),
            matrix(&g["static_controllers"][0]["k"][n])
        );
    }
    assert_eq!(
        params["observer"]["gamma"].as_f64().unwrap(),
        g["observer"]["gamma"].as_f64().unwrap()
    );

    // SDPA exports, one per problem, with the SDPA header lines
    for name in ["shifting", "static_fast", "static_slow", "ruio"] {
        let p = sdpa.join(format!("{name}.dat-s"));
        let s = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let data: Vec<&str> = s
            .lines()
            .filter(|l| !l.starts_with('*') && !l.starts_with('"'))
            .collect();
        let m: usize = data[0].split_whitespace().next().unwrap().parse().unwrap();
        assert!(m > 10, "{name}: {m} variables");
    }
}

#[test]
fn inspect_prints_counts_beside_tables_5_and_6() {
    let res = lpvkit()
        .args(["inspect", "--design", &design(), "--json"])
        .output()
        .unwrap();
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    let v: Value = serde_json::from_slice(&res.stdout).unwrap();
    let rows = v["tables"].as_array().unwrap();
    let find = |problem: &str, row: &str| {
        rows.iter()
            .find(|r| r["problem"] == problem && r["row"].as_str().unwrap().starts_with(row))
            .unwrap()
            .clone()
    };
    let ours = |r: &Value, k: &str| r["ours"][k].as_u64().unwrap();
    // controller, standard: 16 pairs of pole placement and main LMIs
    let r = find("controller", "Standard");
    assert_eq!((ours(&r, "pole_placement"), ours(&r, "main_lmi")), (16, 16));
    assert_eq!(r["paper"]["total"].as_u64().unwrap(), 35);
    // Polya r = 3: C(6,3) = 20 multi-indices, times 4 regions with shifting
    let r = find("controller", "Polya's (r=3), LQR & No");
    assert_eq!((ours(&r, "pole_placement"), ours(&r, "main_lmi")), (20, 20));
    let r = find("controller", "Polya's (r=3), LQR & Shifting");
    assert_eq!((ours(&r, "pole_placement"), ours(&r, "main_lmi")), (80, 80));
    assert_eq!(r["paper"]["main_lmi"].as_u64().unwrap(), 68);
    // RUIO: standard 4/4/16/4 = 28 as the paper; Polya r = 5: C(8,5) = 56 multi-indices
    let r = find("ruio", "Standard");
    assert_eq!(ours(&r, "total"), 28);
    assert_eq!(r["paper"]["total"].as_u64().unwrap(), 28);
    let r = find("ruio", "Polya's (r=5)");
    assert_eq!(
        (
            ours(&r, "definition"),
            ours(&r, "pole_placement"),
            ours(&r, "main_lmi"),
            ours(&r, "equality")
        ),
        (4, 4, 56, 4)
    );

    // text form, and a --polya-r override
    let res = lpvkit()
        .args(["inspect", "--design", &design(), "--polya-r", "4"])
        .output()
        .unwrap();
    assert!(res.status.success());
    let text = String::from_utf8_lossy(&res.stdout);
    assert!(
        text.contains("Tables 5") && text.contains("paper"),
        "{text}"
    );
}

#[test]
fn input_errors_exit_2_and_name_the_file() {
    let res = lpvkit()
        .args(["synth", "--design", "no/such/design.toml", "--out"])
        .arg(tmp("missing"))
        .output()
        .unwrap();
    assert_eq!(res.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&res.stderr).contains("no/such/design.toml"));
    let res = lpvkit()
        .args(["inspect", "--design", &design(), "--polya-r", "1"])
        .output()
        .unwrap();
    assert_eq!(res.status.code(), Some(2));
}

#[test]
fn single_e_is_infeasible_exit_3() {
    let res = lpvkit()
        .args([
            "synth",
            "--design",
            &design(),
            "--formulation",
            "single-e",
            "--unknown-input",
            "all",
            "--out",
        ])
        .arg(tmp("single_e"))
        .output()
        .unwrap();
    assert_eq!(
        res.status.code(),
        Some(3),
        "stderr: {}",
        String::from_utf8_lossy(&res.stderr)
    );
    let err = String::from_utf8_lossy(&res.stderr);
    assert!(
        err.contains("ruio") && err.contains("single_e") && err.contains("rank"),
        "{err}"
    );
}

#[test]
fn impossible_regions_are_infeasible_exit_3() {
    // Regions a polytopic design with one common Y cannot reach: settling in 0.05 … 0.051 s
    // gives discs of radius ≈ 0.004 around z ≈ 0.46, which the bilinear A(μ) − B(μ)K(μ) cannot
    // stay inside over the whole polytope.
    let urdf = format!("{}/models/tiago_head.urdf", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(design())
        .unwrap()
        .replace(
            "settling_time = [\"0.5 s\", \"20 s\"]    # closed-loop",
            "settling_time = [\"0.05 s\", \"0.051 s\"]    # closed-loop",
        )
        // The observer disc follows the controller's by `speed_factor`; so fast a
        // controller would push it below its left edge (an input error, exit 2), so
        // the observer keeps Table 3's disc and only the controller is impossible.
        .replace(
            "# region = { center = 0.2990, radius = 0.2890 }",
            "region = { center = 0.2990, radius = 0.2890 }",
        )
        .replace(
            "urdf = \"../models/tiago_head.urdf\"",
            &format!("urdf = {urdf:?}"),
        );
    assert!(
        text.contains("0.051 s") && text.contains(&urdf) && text.contains("\nregion = {"),
        "the design file's lines changed; update this test"
    );
    let dir = tmp("impossible");
    let path = dir.join("impossible.toml");
    std::fs::write(&path, text).unwrap();
    let res = lpvkit()
        .args(["synth", "--design"])
        .arg(&path)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&res.stderr);
    assert_eq!(res.status.code(), Some(3), "stderr: {err}");
    assert!(err.contains("shifting") && err.contains("relax"), "{err}");
    assert!(!dir.join("out").join("gains.json").exists());
}
