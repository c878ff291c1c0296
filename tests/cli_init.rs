//! `lpvkit init`: the written design loads unchanged, its values are the
//! URDF's limits (read independently with robot-urdf) or, where the URDF has
//! none usable (continuous joints, ranges beyond a turn, absent velocity and
//! effort), the documented choices; its PD baseline's sampled loop is stable
//! (recomputed with an independent ZOH, a matrix exponential) at random poses
//! of the box; `lpvkit model` and `lpvkit simulate --controller pd-g |
//! computed-torque` run on it, and bad input exits with code 2.

// The measured radius is printed beside the assertion (the test log).
#![allow(clippy::print_stderr)]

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
    init_stdout_with(&["--urdf", urdf])
}

/// `lpvkit init ARGS` (stdout), loaded as [`init_stdout`] does.
fn init_stdout_with(args: &[&str]) -> (String, Design) {
    let urdf = args.join(" ");
    let mut all = vec!["init"];
    all.extend_from_slice(args);
    let out = lpvkit(&all);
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

/// The box init writes for a URDF joint: its limits when finite and at most
/// one turn apart, else one turn around their centre (0 if continuous).
fn expected_box(l: &robot_urdf::JointLimits) -> (f64, f64) {
    let pi = std::f64::consts::PI;
    if l.lower.is_finite() && l.upper.is_finite() && l.upper - l.lower <= 2.0 * pi {
        (l.lower, l.upper)
    } else if l.lower.is_finite() && l.upper.is_finite() {
        let c = 0.5 * (l.lower + l.upper);
        (c - pi, c + pi)
    } else {
        (-pi, pi)
    }
}

/// The design's box, limits, outputs and weights against the URDF, read on
/// its own (velocity and effort only where the URDF gives them).
fn check_against_urdf(design: &Design, urdf: &Path) {
    check_against_urdf_tip(design, urdf, None);
}

/// [`check_against_urdf`] on the chain of `urdf` ending at `tip`.
fn check_against_urdf_tip(design: &Design, urdf: &Path, tip: Option<&str>) {
    let chain = robot_urdf::Model::from_urdf_file(urdf, None, tip).unwrap();
    let n = chain.nv();
    assert_eq!(design.n_joints(), n);
    assert_eq!(design.robot.model.joint_names(), chain.joint_names());
    let m = &design.model;
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
    for (i, l) in chain.joint_limits().iter().enumerate() {
        let (lo, hi) = expected_box(l);
        assert!(close(m.q_min[i], lo), "q_min[{i}] {} vs {lo}", m.q_min[i]);
        assert!(close(m.q_max[i], hi), "q_max[{i}] {} vs {hi}", m.q_max[i]);
        let vel = if l.velocity.is_finite() {
            l.velocity
        } else {
            3.0
        };
        assert!(close(m.qd_max[i], vel), "qd_max[{i}]");
        assert!(close(m.qd_min[i], -vel), "qd_min[{i}]");
        if l.effort.is_finite() {
            assert!(close(m.tau_max[i], l.effort), "tau_max[{i}]");
        }
        // Bryson's maximum admissible values (Eq. 26) are the limits.
        let c = &design.controller;
        assert!(close(c.d_q[i], vel));
        assert!(close(c.d_q[n + i], lo.abs().max(hi.abs())));
        if m.input.is_torque() {
            assert!(close(c.d_r[i], m.tau_max[i]));
        } else {
            // Inertia-normalised (N > 2): admissible accelerations
            // τ_max,i / max_box M_ii, the max at least M_ii at the box centre.
            assert!(close(c.d_r[i] * m.inertia_max[i], m.tau_max[i]), "d_r[{i}]");
            let centre: Vec<f64> = (0..n).map(|j| 0.5 * (m.q_min[j] + m.q_max[j])).collect();
            let mut data = robot_urdf::Data::new(&chain);
            let mm = robot_urdf::crba(&chain, &mut data, &centre).unwrap();
            assert!(
                m.inertia_max[i] >= mm[(i, i)] * (1.0 - 1e-12),
                "inertia_max[{i}]"
            );
        }
        let qc = c.q_c();
        assert!(close(qc[i], 0.99 / (vel * vel)));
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
    // The rule of `--input auto`: the head's embedding is small, the paper's torque input.
    assert!(design.model.input.is_torque(), "the head keeps u = tau");
    assert!(
        model.params.len() <= 4,
        "{} scheduling parameters",
        model.params.len()
    );
    assert!(design.controller.shifting);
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
        let (text, design) = init_stdout(urdf);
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
        assert!(
            text.contains("--input torque"),
            "{urdf}: the design says how to get the paper's scheme"
        );
        assert!(!text.contains("EDIT"), "{urdf}: a placeholder is left");
        // Issue 14: the delay's compensation is written, with its comment.
        assert!(
            text.contains("\ndelay_compensation = \"predictor\" ")
                && text.contains("docs/delay.md"),
            "{urdf}: no delay_compensation"
        );
        assert_eq!(
            design.model.delay_compensation,
            lpv_model::design::DelayCompensation::Predictor
        );
    }
}

/// Issue 13 item 2: on a 2-joint chain whose torque-input embedding is large
/// (the 2-joint prefix of arm7.urdf), `init` writes the inertia-normalised
/// input and says why; `--input torque` writes the paper's scheme, whose
/// embedding has indeed more than 4 parameters; `--input inertia-normalised`
/// forces the normalised input on the head.
#[test]
fn two_joint_chains_with_a_large_embedding_get_the_normalised_input() {
    let (text, design) = init_stdout_with(&["--urdf", "models/arm7.urdf", "--tip", "link2"]);
    assert_eq!(design.n_joints(), 2);
    check_against_urdf_tip(&design, &root().join("models/arm7.urdf"), Some("link2"));
    assert_eq!(
        design.model.input,
        lpv_model::design::InputScheme::InertiaNormalised
    );
    assert!(!design.controller.shifting);
    let (torque_text, torque) = init_stdout_with(&[
        "--urdf",
        "models/arm7.urdf",
        "--tip",
        "link2",
        "--input",
        "torque",
    ]);
    assert!(torque.model.input.is_torque());
    assert!(torque.controller.shifting);
    assert!(!torque_text.contains("inertia_normalised\""));
    let k = LpvModel::from_design(&torque)
        .expect("the torque embedding builds")
        .params
        .len();
    assert!(
        k > 4,
        "{k} parameters: the rule would keep the torque input"
    );
    assert!(
        text.contains(&format!("has {k} scheduling parameters")),
        "the reason names the embedding's size:\n{text}"
    );
    assert!(
        text.contains("--input torque"),
        "how to get the paper's scheme"
    );
    let (_, head) = init_stdout_with(&[
        "--urdf",
        "models/tiago_head.urdf",
        "--input",
        "inertia-normalised",
    ]);
    assert_eq!(
        head.model.input,
        lpv_model::design::InputScheme::InertiaNormalised
    );
    check_against_urdf(&head, &root().join("models/tiago_head.urdf"));
}

/// The sampled PD loop at pose `q`, linearised at rest with gravity
/// compensated, by an independent route: the ZOH of `ẋ = F x + G τ`
/// (`x = [q̇; q]`, `F = [[0, 0], [I, 0]]`, `G = [M⁻¹; 0]`) from the matrix
/// exponential of `[[F, G], [0, 0]] Ts`, closed with `τ = −K_d q̇ − K_p q`.
fn pd_radius(design: &Design, q: &[f64], kp: &[f64], kd: &[f64]) -> f64 {
    use nalgebra::DMatrix;
    let robot = &design.robot.model;
    let n = robot.nv();
    let mut data = robot_urdf::Data::new(robot);
    let minv = robot_urdf::crba(robot, &mut data, q)
        .unwrap()
        .clone()
        .try_inverse()
        .unwrap();
    let ts = design.model.ts;
    let mut aug = DMatrix::<f64>::zeros(3 * n, 3 * n);
    for i in 0..n {
        aug[(n + i, i)] = ts;
        for j in 0..n {
            aug[(i, 2 * n + j)] = minv[(i, j)] * ts;
        }
    }
    let e = aug.exp();
    let phi = e.view((0, 0), (2 * n, 2 * n)).clone_owned();
    let gam = e.view((0, 2 * n), (2 * n, n)).clone_owned();
    let mut k = DMatrix::<f64>::zeros(n, 2 * n);
    for i in 0..n {
        k[(i, i)] = kd[i];
        k[(i, n + i)] = kp[i];
    }
    (phi - gam * k)
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

/// Uniform pseudo-random poses of the design's box (a fixed LCG: no crate).
fn random_poses(design: &Design, count: usize) -> Vec<Vec<f64>> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let m = &design.model;
    (0..count)
        .map(|_| {
            (0..m.q_min.len())
                .map(|i| m.q_min[i] + next() * (m.q_max[i] - m.q_min[i]))
                .collect()
        })
        .collect()
}

/// The PD baseline init writes: critically damped on `1/(M⁻¹)_ii` at the
/// box centre (to the 3 digits written), and its sampled loop stable at
/// random poses of the box (recomputed by a matrix exponential).
fn check_pd_baseline(design: &Design, name: &str) {
    let pd = design.baselines.pd.as_ref().expect("[baselines.pd]");
    assert_eq!((pd.p_scale, pd.d_scale), (Some(1.0), Some(1.0)));
    let (kp, kd) = (&pd.p_register, &pd.d_register);
    let robot = &design.robot.model;
    let n = robot.nv();
    let m = &design.model;
    let centre: Vec<f64> = (0..n).map(|i| 0.5 * (m.q_min[i] + m.q_max[i])).collect();
    let mut data = robot_urdf::Data::new(robot);
    let minv = robot_urdf::crba(robot, &mut data, &centre)
        .unwrap()
        .clone()
        .try_inverse()
        .unwrap();
    let mut hz = Vec::new();
    for i in 0..n {
        // Critically damped, K_d² = 4 m K_p, on an inertia m no larger than
        // the effective inertia 1/(M⁻¹)_ii at the centre (init takes the
        // smallest over its poses, the centre among them).
        let inertia = kd[i] * kd[i] / (4.0 * kp[i]);
        assert!(
            inertia > 0.0 && inertia <= 1.01 / minv[(i, i)],
            "{name} joint {i}: inertia {inertia} vs {}",
            1.0 / minv[(i, i)]
        );
        hz.push((kp[i] / inertia).sqrt() / (2.0 * std::f64::consts::PI));
    }
    // One bandwidth for every joint, at most the 2 Hz start.
    for f in &hz {
        assert!(
            (f / hz[0] - 1.0).abs() < 0.01 && *f <= 2.0 * 1.005,
            "{name}: {hz:?}"
        );
    }
    let worst = random_poses(design, 60)
        .iter()
        .chain(std::iter::once(&centre))
        .map(|q| pd_radius(design, q, kp, kd))
        .fold(0.0, f64::max);
    eprintln!(
        "{name}: PD at {:.3} Hz, sampled-loop radius at 61 random poses <= {worst:.4}",
        hz[0]
    );
    assert!(
        worst < 1.0,
        "{name}: the PD's sampled loop is unstable somewhere ({worst})"
    );
}

#[test]
fn pd_baselines_are_stable_sampled_loops() {
    for urdf in [
        "models/tiago_head.urdf",
        "models/arm3.urdf",
        "models/arm6.urdf",
        "tests/data/arm4_unlimited.urdf",
    ] {
        let (_, design) = init_stdout(urdf);
        check_pd_baseline(&design, urdf);
        let ct = design
            .baselines
            .computed_torque
            .as_ref()
            .expect("[baselines.computed_torque]");
        assert!(ct.bandwidth_hz.iter().all(|f| *f == 2.0) && ct.damping.iter().all(|z| *z == 1.0));
        assert_eq!(ct.velocity_cutoff_hz, 10.0);
    }
}

/// A URDF with no usable limits for most joints: continuous joints and a
/// ±2π range get one turn, absent velocities 3 rad/s, absent efforts
/// `2 max|G| + 10 rad/s² · max M_ii` over the box rounded up to 2 digits
/// (bounded below by its value at the box centre, which init samples, and
/// above by a dense independent sample plus the rounding); the comments and
/// stderr say so, no `EDIT` is left, and the baselines simulate on it.
#[test]
fn limits_the_urdf_lacks_are_chosen_and_documented() {
    let urdf = "tests/data/arm4_unlimited.urdf";
    let out = lpvkit(&["init", "--urdf", urdf]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    let (text, design) = init_stdout(urdf);
    assert!(!text.contains("EDIT"), "{text}");
    check_against_urdf(&design, &root().join(urdf));
    let chain = robot_urdf::Model::from_urdf_file(root().join(urdf), None, None).unwrap();
    for (j, what) in [
        ("joint1", "position limits"),
        ("joint1", "velocity limit"),
        ("joint1", "effort limit"),
        ("joint2", "position limits"),
        ("joint2", "velocity limit"),
        ("joint2", "effort limit"),
        ("joint3", "effort limit"),
        ("joint4", "position limits"),
        ("joint4", "effort limit"),
    ] {
        let phrase = format!("`{j}` has no usable {what}");
        assert!(text.contains(&phrase), "the design does not say {phrase}");
        assert!(err.contains(&phrase), "stderr does not say {phrase}: {err}");
    }
    assert!(
        !text.contains("`joint3` has no usable position")
            && !text.contains("`joint4` has no usable velocity")
    );
    // Effort limits.
    let m = &design.model;
    let robot = &design.robot.model;
    let mut data = robot_urdf::Data::new(robot);
    let effort = |q: &[f64], data: &mut robot_urdf::Data| -> Vec<f64> {
        let g = robot_urdf::gravity(robot, data, q).unwrap().clone();
        let mm = robot_urdf::crba(robot, data, q).unwrap().clone();
        (0..4)
            .map(|i| (g[i].abs(), mm[(i, i)]))
            .map(|(g, mi)| 2.0 * g + 10.0 * mi)
            .collect()
    };
    let centre: Vec<f64> = (0..4).map(|i| 0.5 * (m.q_min[i] + m.q_max[i])).collect();
    let at_centre = effort(&centre, &mut data);
    let (mut gmax, mut mmax) = ([0.0f64; 4], [0.0f64; 4]);
    for q in random_poses(&design, 4000) {
        let g = robot_urdf::gravity(robot, &mut data, &q).unwrap().clone();
        let mm = robot_urdf::crba(robot, &mut data, &q).unwrap().clone();
        for i in 0..4 {
            gmax[i] = gmax[i].max(g[i].abs());
            mmax[i] = mmax[i].max(mm[(i, i)]);
        }
    }
    for i in 0..4 {
        let upper = (2.0 * gmax[i] + 10.0 * mmax[i]) * 1.1 + 1e-12;
        assert!(
            m.tau_max[i] >= at_centre[i] && m.tau_max[i] <= upper,
            "tau_max[{i}] = {} not in [{}, {upper}]",
            m.tau_max[i],
            at_centre[i]
        );
        let l = chain.joint_limits()[i];
        assert!(
            !l.effort.is_finite(),
            "the fixture's joint {i} has an effort limit"
        );
    }
    // The baselines run on it (no gain set, no LPV model needed).
    let dir = tmp_dir("unlimited");
    let file = dir.join("arm4.toml");
    let out = lpvkit(&["init", "--urdf", urdf, "--out", file.to_str().unwrap()]);
    assert!(out.status.success());
    let scen = dir.join("hold.toml");
    std::fs::write(
        &scen,
        "duration = 1.0\n[initial]\nq = [0.1, 0.4, -0.6, 0.2]\n[reference]\nq = [\"0.1 + 0.2*sin(t)\", \"0.4\", \"-0.6\", \"0.2\"]\n",
    )
    .unwrap();
    for ctl in ["pd-g", "computed-torque", "pd"] {
        let run_dir = dir.join(ctl);
        let out = lpvkit(&[
            "simulate",
            "--design",
            file.to_str().unwrap(),
            "--scenario",
            scen.to_str().unwrap(),
            "--controller",
            ctl,
            "--out",
            run_dir.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{ctl}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let metrics: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(run_dir.join("metrics.json")).unwrap())
                .unwrap();
        assert_eq!(metrics["controller"], ctl);
        let rmse: Vec<f64> = metrics["rmse_deg"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        if ctl == "computed-torque" {
            assert!(rmse.iter().all(|e| *e < 1.0), "{ctl}: {rmse:?}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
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

/// The whole text init writes for the 6-joint arm (inertia-normalised input,
/// limits init chose) and the TIAGo head (the paper's torque input), pinned:
/// `tests/data/init_{arm6,tiago_head}.toml` are `lpvkit init --urdf
/// models/NAME.urdf` (stdout, from the repository root) of commit e19160d,
/// before `design_text` became one builder per section, plus the one line
/// `lyapunov = "common"` the vertex-Lyapunov shifting added to arm6's
/// `[controller]` (re-recorded after that merge; the head's text has no
/// shifting block of that kind and is unchanged). A deliberate change of
/// init's text re-records them the same way.
#[test]
fn init_text_is_pinned_for_arm6_and_the_head() {
    for name in ["arm6", "tiago_head"] {
        let (text, _) = init_stdout(&format!("models/{name}.urdf"));
        let want =
            std::fs::read_to_string(root().join(format!("tests/data/init_{name}.toml"))).unwrap();
        if text != want {
            let (k, (got, exp)) = text
                .lines()
                .zip(want.lines())
                .enumerate()
                .find(|(_, (a, b))| a != b)
                .unwrap_or((
                    text.lines().count().min(want.lines().count()),
                    ("(end)", "(end)"),
                ));
            panic!(
                "init's text for models/{name}.urdf differs from tests/data/init_{name}.toml \
                 at line {}:\n got: {got}\nwant: {exp}\n({} vs {} lines)",
                k + 1,
                text.lines().count(),
                want.lines().count()
            );
        }
    }
}
