//! The CLI contract, asserted by running the `lpvkit` binary:
//!
//! - data on stdout, messages on stderr (an error leaves stdout empty);
//! - `--json` output parses as exactly one JSON document;
//! - no ANSI escape sequences when the streams are not terminals (they are
//!   pipes here), neither in data nor in messages nor in clap's usage errors;
//! - exit codes: 0 success, 2 usage or input error, 3 infeasible design,
//!   4 solved but not certified, 1 anything else — each on a real case;
//! - every subcommand accepts `--help` and shows an example invocation, and
//!   `lpvkit --help` lists the exit codes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs `lpvkit args…` in the repository root with piped (non-terminal) streams.
fn lpvkit(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_lpvkit"))
        .args(args)
        .current_dir(root())
        .stdin(Stdio::null())
        .output()
        .expect("lpvkit runs");
    assert_no_ansi(&out, args);
    out
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn assert_no_ansi(out: &Output, args: &[&str]) {
    for (name, s) in [("stdout", &out.stdout), ("stderr", &out.stderr)] {
        assert!(
            !s.contains(&0x1b),
            "`lpvkit {}` wrote an escape sequence to {name} although it is not a terminal:\n{}",
            args.join(" "),
            text(s)
        );
    }
}

fn code(out: &Output) -> i32 {
    out.status.code().expect("exited (not killed by a signal)")
}

/// Asserts the exit code, and for a failure that stdout is empty and stderr
/// holds the message.
fn expect_code(out: &Output, want: i32, args: &[&str]) {
    assert_eq!(
        code(out),
        want,
        "`lpvkit {}`: exit code {}, expected {want}\nstdout:\n{}\nstderr:\n{}",
        args.join(" "),
        code(out),
        text(&out.stdout),
        text(&out.stderr)
    );
    if want != 0 {
        assert!(
            !out.stderr.is_empty(),
            "`lpvkit {}` failed without a message on stderr",
            args.join(" ")
        );
        if want == 2 {
            assert!(
                out.stdout.is_empty(),
                "`lpvkit {}` wrote data to stdout on an input error:\n{}",
                args.join(" "),
                text(&out.stdout)
            );
        }
    }
}

/// A scratch directory of this test process.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lpvkit-cli-contract-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// A copy of the shipped design with each `(from, to)` replaced once, in a
/// temp dir, with the URDF path made absolute so that it resolves there.
fn design_variant(dir: &Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut t =
        std::fs::read_to_string(root().join("designs/tiago_head.toml")).expect("shipped design");
    let urdf = root().join("models/tiago_head.urdf");
    t = t.replacen(
        "urdf = \"../models/tiago_head.urdf\"",
        &format!("urdf = {:?}", urdf.display().to_string()),
        1,
    );
    for (from, to) in edits {
        assert!(t.contains(from), "the shipped design has no `{from}`");
        t = t.replacen(from, to, 1);
    }
    let p = dir.join(name);
    std::fs::write(&p, t).expect("write variant");
    p
}

/// The subcommands listed by `lpvkit --help`.
fn subcommands() -> Vec<String> {
    let out = lpvkit(&["--help"]);
    expect_code(&out, 0, &["--help"]);
    let help = text(&out.stdout);
    let mut names = vec![];
    let mut in_cmds = false;
    for line in help.lines() {
        if line.trim_end() == "Commands:" {
            in_cmds = true;
            continue;
        }
        if in_cmds {
            if line.trim().is_empty() || !line.starts_with("  ") {
                break;
            }
            let name = line.split_whitespace().next().unwrap_or_default();
            if name != "help" {
                names.push(name.to_string());
            }
        }
    }
    names
}

#[test]
fn top_level_help_lists_the_exit_codes() {
    let out = lpvkit(&["--help"]);
    expect_code(&out, 0, &["--help"]);
    let help = text(&out.stdout);
    for want in [
        "Exit codes",
        "0 success",
        "2 usage or input error",
        "3 infeasible design",
        "4 solved but not certified",
        "1 anything else",
    ] {
        assert!(
            help.contains(want),
            "`lpvkit --help` does not say `{want}`:\n{help}"
        );
    }
    let v = lpvkit(&["--version"]);
    expect_code(&v, 0, &["--version"]);
    assert!(text(&v.stdout).contains(env!("CARGO_PKG_VERSION")));
}

#[test]
fn every_subcommand_has_help_with_an_example() {
    let subs = subcommands();
    assert!(
        subs.len() >= 4,
        "expected the subcommands in `lpvkit --help`, got {subs:?}"
    );
    for s in &subs {
        let out = lpvkit(&[s, "--help"]);
        expect_code(&out, 0, &[s, "--help"]);
        let help = text(&out.stdout);
        let example = format!("lpvkit {s}");
        assert!(
            help.contains("Example") && help.contains(&example),
            "`lpvkit {s} --help` shows no example invocation (`Example…: {example} …`):\n{help}"
        );
        assert!(out.stderr.is_empty(), "help went to stderr");
    }
}

#[test]
fn usage_errors_exit_2_with_a_message_on_stderr() {
    for args in [
        &["--no-such-flag"][..],
        &["no-such-command"],
        &[],
        &["model"],
        &["model", "--design"],
        &["model", "--design", "designs/tiago_head.toml", "--bogus"],
        &["lmi-demo", "--ts", "abc"],
        &["lmi-demo", "--ts", "-1"],
        &[
            "dynamics",
            "--urdf",
            "models/tiago_head.urdf",
            "--q",
            "0.1,zz",
        ],
    ] {
        let out = lpvkit(args);
        expect_code(&out, 2, args);
    }
    // A --ros-node that ROS 2 would refuse is rejected before any synthesis, naming the rule.
    for (node, why) in [("9lives", "digit"), ("my-node", "`-`"), ("", "empty")] {
        let args = [
            "synth",
            "--design",
            "designs/tiago_head.toml",
            "--out",
            "target/never-written",
            "--ros-node",
            node,
        ];
        let out = lpvkit(&args);
        expect_code(&out, 2, &args);
        let err = text(&out.stderr);
        assert!(
            err.contains("--ros-node") && err.contains(why),
            "{node}: {err}"
        );
    }
    // Every subcommand rejects an unknown flag with 2.
    for s in subcommands() {
        let args = [s.as_str(), "--definitely-not-a-flag"];
        expect_code(&lpvkit(&args), 2, &args);
    }
}

#[test]
fn input_errors_exit_2_and_name_the_file() {
    let dir = scratch("input");
    // A missing file.
    let args = ["model", "--design", "designs/no_such_design.toml"];
    let out = lpvkit(&args);
    expect_code(&out, 2, &args);
    assert!(
        text(&out.stderr).contains("no_such_design.toml"),
        "{}",
        text(&out.stderr)
    );
    // A TOML syntax error: file, line and column.
    let bad = dir.join("syntax.toml");
    std::fs::write(&bad, "[robot]\nurdf = \"x.urdf\"\n[model\n").unwrap();
    let b = bad.display().to_string();
    let args = ["model", "--design", b.as_str()];
    let out = lpvkit(&args);
    expect_code(&out, 2, &args);
    let msg = text(&out.stderr);
    assert!(msg.contains("syntax.toml:3:"), "{msg}");
    // A bad value: file and key.
    let p = design_variant(
        &dir,
        "badkey.toml",
        &[("ts = \"10 ms\"", "ts = \"-10 ms\"")],
    );
    let ps = p.display().to_string();
    let args = ["model", "--design", ps.as_str()];
    let out = lpvkit(&args);
    expect_code(&out, 2, &args);
    let msg = text(&out.stderr);
    assert!(
        msg.contains("badkey.toml") && msg.contains("model.ts"),
        "{msg}"
    );
    // A bad expression: file, key and column.
    let p = design_variant(
        &dir,
        "badexpr.toml",
        &[("expr = \"C21 * qd1\"", "expr = \"C21 * * qd1\"")],
    );
    let ps = p.display().to_string();
    let args = ["model", "--design", ps.as_str()];
    let out = lpvkit(&args);
    expect_code(&out, 2, &args);
    let msg = text(&out.stderr);
    assert!(
        msg.contains("badexpr.toml")
            && msg.contains("scheduling.param[1].expr")
            && msg.contains("column"),
        "{msg}"
    );
    // A broken URDF through `dynamics`.
    let urdf = dir.join("broken.urdf");
    std::fs::write(&urdf, "<robot name=\"r\"><link name=\"a\"></robot>").unwrap();
    let u = urdf.display().to_string();
    let args = ["dynamics", "--urdf", u.as_str(), "--q", "0"];
    let out = lpvkit(&args);
    expect_code(&out, 2, &args);
    assert!(
        text(&out.stderr).contains("broken.urdf"),
        "{}",
        text(&out.stderr)
    );
    // The same design errors through the design-reading subcommands that exist.
    let p = dir.join("badkey.toml").display().to_string();
    for s in subcommands() {
        if ["synth", "inspect", "simulate"].contains(&s.as_str()) {
            let mut args = vec![s.as_str(), "--design", p.as_str()];
            let out_dir = dir.join(format!("out-{s}")).display().to_string();
            if s != "inspect" {
                args.extend(["--out", out_dir.as_str()]);
            }
            if s == "simulate" {
                args.extend([
                    "--scenario",
                    "scenarios/t2_curves.toml",
                    "--controller",
                    "complete",
                    "--reference-gains",
                ]);
            }
            let out = lpvkit(&args);
            expect_code(&out, 2, &args);
            assert!(
                text(&out.stderr).contains("model.ts"),
                "{}",
                text(&out.stderr)
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn json_outputs_are_one_document_on_stdout() {
    let mut cases: Vec<Vec<&str>> = vec![
        vec!["model", "--design", "designs/tiago_head.toml", "--json"],
        vec![
            "dynamics",
            "--urdf",
            "models/tiago_head.urdf",
            "--q",
            "0.1,-0.2",
            "--qd",
            "0.3,0.1",
        ],
    ];
    let subs = subcommands();
    if subs.iter().any(|s| s == "inspect") {
        cases.push(vec![
            "inspect",
            "--design",
            "designs/tiago_head.toml",
            "--json",
        ]);
    }
    for args in &cases {
        let out = lpvkit(args);
        expect_code(&out, 0, args);
        let s = text(&out.stdout);
        // `from_str` rejects trailing non-whitespace: exactly one document.
        let v: serde_json::Value = serde_json::from_str(&s).unwrap_or_else(|e| {
            panic!(
                "`lpvkit {}` stdout is not one JSON document: {e}\n{s}",
                args.join(" ")
            )
        });
        assert!(v.is_object() || v.is_array());
    }
}

#[test]
fn exit_1_on_an_unwritable_output() {
    // The SDPA export path is in a directory that cannot be created (under a regular file).
    let dir = scratch("exit1");
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let target = file.join("sub").join("demo.dat-s").display().to_string();
    let args = ["lmi-demo", "--sdpa", target.as_str()];
    let out = lpvkit(&args);
    expect_code(&out, 1, &args);
    assert!(
        text(&out.stderr).contains("demo.dat-s"),
        "{}",
        text(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Output into a full device (Linux `/dev/full`): a write error is exit 1 with
/// a message, never a panic (exit 101).
#[test]
#[cfg(target_os = "linux")]
fn exit_1_when_stdout_cannot_be_written() {
    if !Path::new("/dev/full").exists() {
        return;
    }
    let mut cases: Vec<Vec<&str>> = vec![
        vec!["model", "--design", "designs/tiago_head.toml", "--json"],
        vec![
            "dynamics",
            "--urdf",
            "models/tiago_head.urdf",
            "--q",
            "0.1,-0.2",
        ],
        vec!["lmi-demo"],
    ];
    if subcommands().iter().any(|s| s == "inspect") {
        cases.push(vec![
            "inspect",
            "--design",
            "designs/tiago_head.toml",
            "--json",
        ]);
    }
    let sim_dir = scratch("full-sim");
    let sim_out = sim_dir.display().to_string();
    cases.push(vec![
        "simulate",
        "--design",
        "designs/tiago_head.toml",
        "--scenario",
        "scenarios/t2_curves.toml",
        "--controller",
        "pd",
        "--duration",
        "0.5",
        "--out",
        sim_out.as_str(),
    ]);
    let synth_out = sim_dir.join("gains").display().to_string();
    cases.push(vec![
        "synth",
        "--design",
        "designs/tiago_head.toml",
        "--out",
        synth_out.as_str(),
    ]);
    for args in &cases {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full");
        let out = Command::new(env!("CARGO_BIN_EXE_lpvkit"))
            .args(args)
            .current_dir(root())
            .stdin(Stdio::null())
            .stdout(full)
            .stderr(Stdio::piped())
            .output()
            .expect("runs");
        assert_eq!(
            code(&out),
            1,
            "`lpvkit {}` > /dev/full: exit {}\nstderr:\n{}",
            args.join(" "),
            code(&out),
            text(&out.stderr)
        );
        assert!(
            !text(&out.stderr).contains("panicked"),
            "{}",
            text(&out.stderr)
        );
    }
}

#[test]
fn lmi_demo_succeeds_with_data_on_stdout() {
    let out = lpvkit(&["lmi-demo"]);
    expect_code(&out, 0, &["lmi-demo"]);
    assert!(text(&out.stdout).contains("certified"));
}

/// Exit 3: a design whose regions cannot be met — the static `fast`
/// controller asked to settle within 20–21 ms (two sampling periods) with
/// its torques bounded by the LQR weights: its LMIs are infeasible.
#[test]
fn exit_3_on_an_infeasible_design() {
    let dir = scratch("exit3");
    let p = design_variant(
        &dir,
        "impossible_region.toml",
        &[(
            "settling_time = [\"0.5 s\", \"1 s\"]",
            "settling_time = [\"0.02 s\", \"0.021 s\"]",
        )],
    );
    let ps = p.display().to_string();
    let out_dir = dir.join("out").display().to_string();
    let args = ["synth", "--design", ps.as_str(), "--out", out_dir.as_str()];
    let out = lpvkit(&args);
    expect_code(&out, 3, &args);
    let msg = text(&out.stderr);
    assert!(
        msg.contains("infeasible") && msg.contains("impossible_region.toml"),
        "{msg}"
    );
    assert!(
        !Path::new(&out_dir).join("gains.json").exists(),
        "gains written for an infeasible design"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Exit 4: the shipped design solves, but a certificate that demands an LMI
/// margin of 1e-3 (`synth --min-margin`; the LMIs are solved with a margin of
/// about 1e-6) fails: solved, not certified. The gains go to
/// `gains.uncertified.json` only.
#[test]
fn exit_4_when_solved_but_not_certified() {
    let dir = scratch("exit4");
    let out_dir = dir.join("out");
    let o = out_dir.display().to_string();
    let args = [
        "synth",
        "--design",
        "designs/tiago_head.toml",
        "--out",
        o.as_str(),
        "--min-margin",
        "1e-3",
    ];
    let out = lpvkit(&args);
    expect_code(&out, 4, &args);
    let msg = text(&out.stderr);
    assert!(
        msg.contains("not certified") && msg.contains("tiago_head.toml"),
        "{msg}"
    );
    assert!(out_dir.join("gains.uncertified.json").exists());
    assert!(
        !out_dir.join("gains.json").exists() && !out_dir.join("gains.yaml").exists(),
        "uncertified gains exported as certified"
    );
    // The default certificate passes: exit 0, gains on disk, summary on stdout.
    let args = [
        "synth",
        "--design",
        "designs/tiago_head.toml",
        "--out",
        o.as_str(),
    ];
    let out = lpvkit(&args);
    expect_code(&out, 0, &args);
    assert!(out_dir.join("gains.json").exists() && out_dir.join("gains.yaml").exists());
    assert!(text(&out.stdout).contains("CERTIFIED"));
    // A negative or non-finite margin is an input error.
    let args = [
        "synth",
        "--design",
        "designs/tiago_head.toml",
        "--out",
        o.as_str(),
        "--min-margin",
        "-1",
    ];
    expect_code(&lpvkit(&args), 2, &args);
    let _ = std::fs::remove_dir_all(&dir);
}
