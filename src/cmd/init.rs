//! `lpvkit init`: a complete, commented starting design file for a URDF chain.
//!
//! Reads the chain `base → tip` of a URDF and writes a design TOML (the schema
//! of `lpv_model::design`, loadable unchanged by `Design::from_file`): the
//! state box and torque limits from the URDF's `<limit>`s, every joint
//! velocity and position as a measured output, the positions as regulated
//! outputs, weighted Bryson weights from the limits (Eq. 26, Table 4 style),
//! the paper's settling-time range, κ, overlap p and sensor noise (Sec. 6.1),
//! low Polya degrees, and `mode = "auto"` scheduling. Every value is
//! commented so that a user edits rather than writes.
//!
//! The design goes to stdout (messages to stderr), or to `--out FILE`. A
//! design file resolves its `urdf` path against its own directory: on
//! stdout the path is written as given (relative to the directory `init`
//! ran in); with `--out` it is written relative to FILE's directory.
//! A URDF joint without a finite limit gets a placeholder value marked
//! `EDIT` in the file and a warning on stderr.

use crate::error::CliError;
use clap::Args as ClapArgs;
use robot_urdf::Model;
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};

/// Arguments of `lpvkit init`.
#[derive(ClapArgs, Debug)]
#[command(after_help = "Examples:\n  \
    lpvkit init --urdf models/tiago_head.urdf --base torso_lift_link --tip head_2_link > tiago.toml\n  \
    lpvkit init --urdf models/arm3.urdf --out designs/arm3.toml\n\n\
    Without --out the design goes to stdout and its `urdf` path is written as given, i.e. relative \
    to the current directory: save the file there (design files resolve `urdf` against their own \
    directory). With --out FILE the path is written relative to FILE's directory.")]
pub struct Args {
    /// The URDF chain.
    #[command(flatten)]
    pub chain: super::ChainArgs,
    /// Write the design to FILE (its directory is created if missing) instead of stdout;
    /// the `urdf` path is then written relative to FILE's directory.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// A TOML basic string with the quotes.
fn toml_str(s: &str) -> String {
    let mut o = String::with_capacity(s.len() + 2);
    o.push('"');
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            '\n' => o.push_str("\\n"),
            '\t' => o.push_str("\\t"),
            '\r' => o.push_str("\\r"),
            c if c.is_control() => {
                let _ = write!(o, "\\u{:04X}", c as u32);
            }
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

/// An angle in rad as a design quantity: `"-75 deg"` when the value is a
/// round number of degrees (two decimals), else the SI number, lossless.
fn angle(v: f64) -> String {
    let d = v.to_degrees();
    let r = (d * 100.0).round() / 100.0;
    if (d - r).abs() < 1e-9 {
        format!("\"{r} deg\"")
    } else {
        format!("{v}")
    }
}

/// A quantity with a unit, e.g. `"3 rad/s"` (shortest round-trip number).
fn qty(v: f64, unit: &str) -> String {
    format!("\"{v} {unit}\"")
}

fn list(items: &[String]) -> String {
    format!("[{}]", items.join(", "))
}

/// A line `key = value` with its comment aligned at column 38.
fn line(out: &mut String, key: &str, value: &str, comment: &str) {
    let kv = format!("{key} = {value}");
    if comment.is_empty() {
        let _ = writeln!(out, "{kv}");
    } else {
        let _ = writeln!(out, "{kv:<37} # {comment}");
    }
}

/// The lexical path from directory `from` to `to` (both absolute, canonical).
fn relative_to(to: &Path, from: &Path) -> Option<PathBuf> {
    let t: Vec<Component> = to.components().collect();
    let f: Vec<Component> = from.components().collect();
    // Different roots (e.g. Windows drives): no relative path.
    if t.first() != f.first() {
        return None;
    }
    let common = t.iter().zip(&f).take_while(|(a, b)| a == b).count();
    let mut p = PathBuf::new();
    for _ in common..f.len() {
        p.push("..");
    }
    for c in &t[common..] {
        p.push(c.as_os_str());
    }
    Some(p)
}

/// The per-joint limits used in the design, with the joints whose URDF
/// limits were missing.
struct Limits {
    q_min: Vec<f64>,
    q_max: Vec<f64>,
    qd_max: Vec<f64>,
    tau_max: Vec<f64>,
    /// `(joint, what)` of every placeholder.
    placeholders: Vec<(String, &'static str)>,
}

/// Placeholder position box of a continuous joint, rad (one turn).
const CONTINUOUS_Q: f64 = std::f64::consts::PI;
/// Placeholder velocity bound without a URDF velocity limit, rad/s (Table 2's).
const DEFAULT_QD: f64 = 3.0;
/// Placeholder torque bound without a URDF effort limit, N·m.
const DEFAULT_TAU: f64 = 10.0;

fn limits(model: &Model) -> Limits {
    let mut l = Limits {
        q_min: vec![],
        q_max: vec![],
        qd_max: vec![],
        tau_max: vec![],
        placeholders: vec![],
    };
    for (j, lim) in model.joint_names().iter().zip(model.joint_limits()) {
        if lim.lower.is_finite() && lim.upper.is_finite() && lim.lower <= lim.upper {
            l.q_min.push(lim.lower);
            l.q_max.push(lim.upper);
        } else {
            l.q_min.push(-CONTINUOUS_Q);
            l.q_max.push(CONTINUOUS_Q);
            l.placeholders.push((j.clone(), "position limits"));
        }
        if lim.velocity.is_finite() && lim.velocity > 0.0 {
            l.qd_max.push(lim.velocity);
        } else {
            l.qd_max.push(DEFAULT_QD);
            l.placeholders.push((j.clone(), "velocity limit"));
        }
        if lim.effort.is_finite() && lim.effort > 0.0 {
            l.tau_max.push(lim.effort);
        } else {
            l.tau_max.push(DEFAULT_TAU);
            l.placeholders.push((j.clone(), "effort limit"));
        }
    }
    l
}

fn has_placeholder(l: &Limits, joint: &str, what: &str) -> bool {
    l.placeholders.iter().any(|(j, w)| j == joint && *w == what)
}

/// The design text for `model`, with `urdf` written as `urdf_path` and
/// `urdf_note` explaining what that path is relative to.
fn design_text(model: &Model, urdf_given: &Path, urdf_path: &str, urdf_note: &str) -> String {
    let names = model.joint_names();
    let n = names.len();
    let lim = limits(model);
    let vel: Vec<String> = (1..=n).map(|i| format!("qd{i}")).collect();
    let pos: Vec<String> = (1..=n).map(|i| format!("q{i}")).collect();
    let quoted = |v: &[String]| -> Vec<String> { v.iter().map(|s| toml_str(s)).collect() };
    let mut s = String::new();

    let _ = writeln!(
        s,
        "# Starting design for the {n}-joint chain {} -> {} of {}, written by `lpvkit init`.",
        model.base_link(),
        model.tip_link(),
        urdf_given.display()
    );
    let _ = writeln!(
        s,
        "# Every value is a default to edit (designs/tiago_head.toml has the paper's values).\n\
         #\n\
         # Quantities are SI numbers or strings with a unit (\"-75 deg\", \"3 rad/s\", \"6 N*m\",\n\
         # \"10 ms\"); a per-joint quantity is one value for every joint or an array with one\n\
         # per joint, in chain order. The state is x = [qd1..qd{n}, q1..q{n}] (Eq. 3).\n\
         # Joints: {}.",
        names
            .iter()
            .enumerate()
            .map(|(i, j)| format!("{} = {j}", i + 1))
            .collect::<Vec<_>>()
            .join(", ")
    );
    for (j, what) in &lim.placeholders {
        let _ = writeln!(
            s,
            "# EDIT: joint `{j}` has no finite {what} in the URDF; a placeholder is written below."
        );
    }

    // [robot]
    let _ = writeln!(s, "\n[robot]");
    let _ = writeln!(s, "# {urdf_note}");
    line(
        &mut s,
        "urdf",
        &toml_str(urdf_path),
        "the URDF (plain, no xacro)",
    );
    line(
        &mut s,
        "base",
        &toml_str(model.base_link()),
        "frame {0}: the fixed link the chain starts at",
    );
    line(
        &mut s,
        "tip",
        &toml_str(model.tip_link()),
        "the chain's last link",
    );
    line(
        &mut s,
        "gravity",
        "[0, 0, \"-9.81 m/s^2\"]",
        "in the base frame: edit if the base is not upright",
    );

    // [model]
    let _ = writeln!(s, "\n[model]");
    line(
        &mut s,
        "ts",
        "\"10 ms\"",
        "sampling time Ts of the discrete model and the controller (Sec. 6.1)",
    );
    line(
        &mut s,
        "delay",
        "\"0 ms\"",
        "measurement-to-torque delay, a multiple of Ts: \"10 ms\" if the torque computed from y(k) acts one period later (a ROS control loop)",
    );
    let ang = |v: &[f64]| list(&v.iter().map(|x| angle(*x)).collect::<Vec<_>>());
    let box_note = if lim
        .placeholders
        .iter()
        .any(|(_, w)| *w == "position limits")
    {
        format!(
            "URDF lower limits; EDIT: continuous joints get -{} deg",
            CONTINUOUS_Q.to_degrees()
        )
    } else {
        "URDF lower position limits (state box, Table 2 style)".to_string()
    };
    line(&mut s, "q_min", &ang(&lim.q_min), &box_note);
    line(
        &mut s,
        "q_max",
        &ang(&lim.q_max),
        "URDF upper position limits; narrow the box to the working range for a tighter polytope",
    );
    let vel_note = if names
        .iter()
        .any(|j| has_placeholder(&lim, j, "velocity limit"))
    {
        format!("URDF velocity limits, |qd_i| <= qd_max; EDIT: {DEFAULT_QD} rad/s where the URDF has none")
    } else {
        "URDF velocity limits: |qd_i| <= qd_max (qd_min defaults to -qd_max)".to_string()
    };
    line(
        &mut s,
        "qd_max",
        &list(
            &lim.qd_max
                .iter()
                .map(|v| qty(*v, "rad/s"))
                .collect::<Vec<_>>(),
        ),
        &vel_note,
    );
    let tau_note = if names
        .iter()
        .any(|j| has_placeholder(&lim, j, "effort limit"))
    {
        format!("URDF effort limits, the saturation of Eq. (29); EDIT: {DEFAULT_TAU} N*m where the URDF has none")
    } else {
        "URDF effort limits: |tau_i| <= tau_max, the saturation of Eq. (29)".to_string()
    };
    line(
        &mut s,
        "tau_max",
        &list(
            &lim.tau_max
                .iter()
                .map(|v| qty(*v, "N*m"))
                .collect::<Vec<_>>(),
        ),
        &tau_note,
    );
    let mut measured = quoted(&vel);
    measured.extend(quoted(&pos));
    line(
        &mut s,
        "measured",
        &list(&measured),
        "y = C x (Eq. 14): every velocity and position; drop the velocities you do not measure",
    );
    line(
        &mut s,
        "regulated",
        &list(&quoted(&pos)),
        "C_r: the joint positions track the reference q_r (Eq. 23)",
    );

    // [scheduling]
    let _ = writeln!(s, "\n[scheduling]");
    let _ = writeln!(
        s,
        "# \"auto\": every non-constant entry of -M^-1 C(q, qd) and M^-1 over the state box becomes a\n\
         # scheduling parameter (2^nPhi polytope vertices); run `lpvkit model --design THIS_FILE` to\n\
         # see them. For more than two joints that is many vertices: switch to mode = \"user\" with\n\
         # your own parameters, a and b (see designs/tiago_head.toml)."
    );
    line(
        &mut s,
        "mode",
        "\"auto\"",
        "\"user\" takes param, a and b from this file (Eq. 4)",
    );
    line(
        &mut s,
        "max_vertices",
        "64",
        "warn above this many polytope vertices",
    );

    let _ = writeln!(s, "\n[scheduling.bounds]");
    line(
        &mut s,
        "samples",
        "20000",
        "dense samples of the state box for the parameter bounds",
    );
    line(
        &mut s,
        "starts",
        "4",
        "local (compass-search) refinements per parameter and direction",
    );

    let _ = writeln!(s, "\n[scheduling.exactness]");
    line(
        &mut s,
        "samples",
        "200",
        "random states of the model's exactness report",
    );
    line(&mut s, "seed", "1", "seed of those states");

    // [observer]
    let _ = writeln!(s, "\n[observer]");
    line(
        &mut s,
        "sigma_p",
        "\"1e-4 rad\"",
        "position sensor noise std (Sec. 6.1); R_o = sigma^2 of each measured output",
    );
    line(
        &mut s,
        "sigma_v",
        "\"3e-4 rad/s\"",
        "velocity sensor noise std (Sec. 6.1)",
    );
    line(
        &mut s,
        "process_noise_qd",
        "\"3e-4 rad/s\"",
        "per-step velocity process noise std, per joint: Q_o = diag(sigma_qd^2.., sigma_q^2..)",
    );
    line(
        &mut s,
        "process_noise_q",
        "\"1e-4 rad\"",
        "per-step position process noise std, per joint",
    );
    line(
        &mut s,
        "polya_r",
        "2",
        "Polya degree of Eq. (21): C(h+r-1, r) LMIs over h vertices (paper: 5 with h = 4)",
    );
    line(
        &mut s,
        "formulation",
        "\"per_vertex\"",
        "one E_n per vertex; \"single_e\" = Eq. (16b) as printed",
    );
    line(
        &mut s,
        "unknown_input",
        "\"measured_velocity\"",
        "decouple the torques of joints whose velocity is measured (here: all); \"all\" = R_n = B_n",
    );
    line(
        &mut s,
        "speed_factor",
        "10",
        "observer disc edge this many times faster than the fastest controller pole (Sec. 6.1)",
    );

    // [controller]
    let _ = writeln!(s, "\n[controller]");
    let _ = writeln!(
        s,
        "# Weighted Bryson rule (Eq. 26): Q_c = diag(delta_q / d_q^2), R_c = diag(delta_r / d_r^2),\n\
         # d_q and d_r the largest admissible values (here the state box and the torque limits)."
    );
    let mut dq_w = vec!["0.99".to_string(); n];
    dq_w.extend(vec!["0.01".to_string(); n]);
    line(
        &mut s,
        "delta_q",
        &list(&dq_w),
        "weights per state [qd; q], Table 4's pattern: velocities 0.99, positions 0.01",
    );
    let mut dq: Vec<String> = lim.qd_max.iter().map(|v| qty(*v, "rad/s")).collect();
    dq.extend(
        lim.q_min
            .iter()
            .zip(&lim.q_max)
            .map(|(a, b)| angle(a.abs().max(b.abs()))),
    );
    line(
        &mut s,
        "d_q",
        &list(&dq),
        "max |qd_i| = qd_max, max |q_i| = max(|q_min|, |q_max|)",
    );
    line(
        &mut s,
        "delta_r",
        &list(&vec!["0.9".to_string(); n]),
        "weights per joint torque (Table 4: 0.9)",
    );
    line(
        &mut s,
        "d_r",
        &list(
            &lim.tau_max
                .iter()
                .map(|v| qty(*v, "N*m"))
                .collect::<Vec<_>>(),
        ),
        "max |tau_i| = tau_max",
    );
    line(
        &mut s,
        "settling_time",
        "[\"0.5 s\", \"20 s\"]",
        "closed-loop settling-time range [fastest, slowest] (Sec. 6.1)",
    );
    line(
        &mut s,
        "kappa",
        "\"2 %\"",
        "settling band of that settling time (Sec. 6.1)",
    );
    line(
        &mut s,
        "overlap_p",
        "-1.3",
        "overlap p of the regions, Eq. (31): lower = more overlap (Sec. 6.1: -1.3)",
    );
    line(
        &mut s,
        "polya_r",
        "2",
        "Polya degree of Eq. (34) (paper: 3 with 4 vertices); raise it if synthesis is infeasible",
    );
    let shifting = n <= 2;
    line(
        &mut s,
        "shifting",
        if shifting { "true" } else { "false" },
        if shifting {
            "one shifting parameter psi_i per joint (Eqs. 28, 30): 2^N regions"
        } else {
            "true: one shifting parameter per joint (Eqs. 28, 30), 2^N regions; off for N > 2"
        },
    );
    line(
        &mut s,
        "coordinates",
        if shifting { "\"plant\"" } else { "\"balanced\"" },
        "coordinates of the controller LMIs: \"plant\" (rad, N*m) or \"balanced\" (an exact rescaling that conditions arms whose joints differ much in inertia and torque)",
    );
    let _ = writeln!(
        s,
        "\n# Static comparison controllers (Sec. 6.2.3), one LMI region each, for example:\n\
         # [controller.static.fast]\n\
         # settling_time = [\"0.5 s\", \"1 s\"]\n\
         #\n\
         # [baselines.pd] (the servo PD of Table 7) is needed only by `lpvkit simulate --controller pd`;\n\
         # see designs/tiago_head.toml."
    );
    s
}

fn robot_error(e: robot_urdf::Error) -> CliError {
    CliError::input(format!("init: {e}"))
}

/// Runs `lpvkit init`.
pub fn run(args: Args) -> Result<(), CliError> {
    let model = args.chain.load().map_err(robot_error)?;
    let n = model.nv();
    if n == 0 {
        return Err(CliError::input(format!(
            "init: the chain {} -> {} of {} has no revolute joint",
            model.base_link(),
            model.tip_link(),
            args.chain.urdf.display()
        )));
    }
    let (urdf_path, note) = match &args.out {
        None => (
            args.chain.urdf.display().to_string(),
            if args.chain.urdf.is_absolute() {
                "`urdf` is the absolute path given to `lpvkit init`.".to_string()
            } else {
                "`urdf` is written as given to `lpvkit init`, i.e. relative to the directory it ran in;\n\
                 # a design file resolves it against its own directory: keep this file there or edit the path."
                    .to_string()
            },
        ),
        Some(out) => {
            let dir = out
                .parent()
                .filter(|p| !p.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            std::fs::create_dir_all(dir).map_err(|e| {
                CliError::other(format!("init: cannot create {}: {e}", dir.display()))
            })?;
            let canon = |p: &Path| {
                p.canonicalize().map_err(|e| {
                    CliError::input(format!("init: cannot resolve {}: {e}", p.display()))
                })
            };
            let urdf_abs = canon(&args.chain.urdf)?;
            let dir_abs = canon(dir)?;
            match relative_to(&urdf_abs, &dir_abs) {
                Some(rel) => (
                    rel.display().to_string(),
                    "`urdf` is relative to this file's directory.".to_string(),
                ),
                None => (
                    urdf_abs.display().to_string(),
                    "`urdf` is absolute (no relative path from this file's directory).".to_string(),
                ),
            }
        }
    };
    let text = design_text(&model, &args.chain.urdf, &urdf_path, &note);
    let mut msg = format!(
        "init: {n} joints ({}) from {}, chain {} -> {}",
        model.joint_names().join(", "),
        args.chain.urdf.display(),
        model.base_link(),
        model.tip_link()
    );
    for (j, what) in limits(&model).placeholders {
        let _ = write!(
            msg,
            "\nwarning: joint `{j}` has no finite {what} in the URDF; wrote a placeholder marked EDIT"
        );
    }
    if n > 2 {
        let _ = write!(
            msg,
            "\nnote: the automatic embedding of a {n}-joint arm has many scheduling parameters (2^nPhi vertices); \
             check them with `lpvkit model` before synthesising"
        );
    }
    match &args.out {
        Some(out) => {
            std::fs::write(out, &text).map_err(|e| {
                CliError::other(format!("init: cannot write {}: {e}", out.display()))
            })?;
            let _ = write!(
                msg,
                "\nwrote {} (urdf = {urdf_path:?}, relative to its directory)",
                out.display()
            );
            eprint_msg(&msg);
            Ok(())
        }
        None => {
            if args.chain.urdf.is_relative() {
                let _ = write!(
                    msg,
                    "\nnote: urdf = {urdf_path:?} is relative to the current directory; save the design here, or use --out FILE"
                );
            }
            eprint_msg(&msg);
            crate::cmd::print_stdout(text.trim_end())
        }
    }
}

#[allow(clippy::print_stderr)]
fn eprint_msg(msg: &str) {
    eprintln!("{msg}");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths() {
        let r = relative_to(Path::new("/a/b/models/x.urdf"), Path::new("/a/b/designs"));
        assert_eq!(r, Some(PathBuf::from("../models/x.urdf")));
        let r = relative_to(Path::new("/a/x.urdf"), Path::new("/a"));
        assert_eq!(r, Some(PathBuf::from("x.urdf")));
        let r = relative_to(Path::new("/x.urdf"), Path::new("/a/b"));
        assert_eq!(r, Some(PathBuf::from("../../x.urdf")));
    }

    #[test]
    fn angles_round_trip() {
        assert_eq!(angle(-1.3089969389957472), "\"-75 deg\"");
        assert_eq!(angle(std::f64::consts::FRAC_PI_4), "\"45 deg\"");
        assert_eq!(angle(0.123456789), "0.123456789");
        assert_eq!(toml_str("a\"b\\c"), "\"a\\\"b\\\\c\"");
    }
}
