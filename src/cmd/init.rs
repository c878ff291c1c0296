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
//!
//! The written design synthesises as it stands: where the URDF has no usable
//! limit, `init` chooses one and says so in the file's comments (and in a
//! note on stderr):
//!
//! - **position box**: a `continuous` joint, or one whose URDF range is wider
//!   than a turn (e.g. ±2π), gets a box of one turn, ±180° around the centre
//!   of its URDF range (0 for a continuous joint). The dynamics are
//!   2π-periodic in each joint angle, so one turn covers every configuration;
//!   a wider box would only dilute the Bryson weight of that position (and
//!   the simulator's hard stops sit at the box).
//! - **velocity limit** (absent, or 0, in the URDF): 3 rad/s, Table 2's.
//! - **effort limit** (absent, or 0): `2 max|G_i| + 10 rad/s² · max M_ii`
//!   over the poses below (twice the largest gravity torque, plus the torque
//!   that accelerates the joint's own inertia at 10 rad/s²), rounded up to 2
//!   significant digits.
//!
//! It also writes the baselines' gains (`[baselines.pd]`, used by `lpvkit
//! simulate --controller pd | pd-g`, and `[baselines.computed_torque]`),
//! tuned from the inertias: a joint PD critically damped on each joint's
//! effective inertia (the smallest `1/(M⁻¹)_ii` over the poses below), all joints at
//! one bandwidth, starting at [`PD_START_HZ`] and backed off by
//! [`PD_BACKOFF`] until the spectral radius of the linearised sampled PD loop
//! ([`lpv_runtime::baselines::pd_sampled_loop_radius`]) is below
//! [`PD_MAX_RADIUS`] at the centre and at every one of [`POSES`] sampled poses
//! of the box (a Halton sequence): joint-by-joint gains can make the sampled
//! loop unstable through the inertial coupling.
//! If no bandwidth tried passes, it keeps the one whose worst radius was
//! smallest (backing off further only drives the radius to 1 from below)
//! and says so in the design.

use crate::error::CliError;
use clap::Args as ClapArgs;
use lpv_model::design::Design;
use lpv_model::LpvModel;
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
    /// The controller's input: `auto` writes the paper's torque input (Eq. 3) when its
    /// automatic embedding has at most 4 scheduling parameters (16 vertices, e.g. the
    /// TIAGo head) and the inertia-normalised input otherwise.
    #[arg(long, value_enum, default_value_t = InputArg::Auto)]
    pub input: InputArg,
}

/// `lpvkit init --input`: which input scheme the design is written for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum InputArg {
    /// The torque input if its automatic embedding is small, else inertia-normalised.
    Auto,
    /// The paper's `u = τ` (Eq. 3), scheduled on `M⁻¹` and the Coriolis terms.
    Torque,
    /// A joint acceleration `v` mapped to torque by `τ = M(q) v + G + n − τ_F`.
    InertiaNormalised,
}

/// Most scheduling parameters of the torque input's automatic embedding for
/// which `init --input auto` writes the torque input: 4 (16 vertices, the
/// TIAGo head's). The 2-joint prefix of `models/arm7.urdf` has 7 (128
/// vertices), and its torque-input synthesis ran over 10 minutes at 5.7 GB.
pub const MAX_TORQUE_PARAMS: usize = 4;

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

/// The per-joint limits used in the design, with the choices `init` made
/// where the URDF's were unusable.
struct Limits {
    q_min: Vec<f64>,
    q_max: Vec<f64>,
    qd_max: Vec<f64>,
    tau_max: Vec<f64>,
    /// `(joint, what, chosen)` of every limit chosen by `init`.
    chosen: Vec<(String, &'static str, String)>,
}

/// Half-width of the position box of a continuous joint, or of one whose
/// URDF range exceeds a turn, rad (one turn in all).
const TURN_HALF: f64 = std::f64::consts::PI;
/// Velocity bound without a URDF velocity limit, rad/s (Table 2's).
const DEFAULT_QD: f64 = 3.0;
/// Acceleration of a joint's own inertia in the effort limit chosen without
/// a URDF effort limit, rad/s².
const EFFORT_ACCEL: f64 = 10.0;
/// Sampled poses of the box (besides its centre) at which the effort limits
/// and the PD loop are evaluated.
pub const POSES: usize = 256;
/// Bandwidth the PD baseline's tuning starts at, Hz.
pub const PD_START_HZ: f64 = 2.0;
/// Factor of each back-off step of the PD bandwidth.
pub const PD_BACKOFF: f64 = 0.8;
/// Largest spectral radius of the sampled PD loop accepted: below 1, the
/// sampled loop is stable at every pose checked. (Not much lower: the
/// inertial coupling leaves some modes of a joint-by-joint PD much slower
/// than its bandwidth, so a lower bound is not reached by backing off.)
pub const PD_MAX_RADIUS: f64 = 0.9995;
/// Computed-torque bandwidth and damping written by `init` (the library's
/// defaults).
const CT_HZ: f64 = lpv_model::design::ComputedTorqueBaseline::DEFAULT_BANDWIDTH_HZ;
const CT_DAMPING: f64 = lpv_model::design::ComputedTorqueBaseline::DEFAULT_DAMPING;
const CT_CUTOFF_HZ: f64 = lpv_model::design::ComputedTorqueBaseline::DEFAULT_VELOCITY_CUTOFF_HZ;
/// Sampling time written by `init`, s.
const TS: f64 = 0.01;

/// The first `n` primes (Halton bases).
fn primes(n: usize) -> Vec<u32> {
    let mut p = Vec::with_capacity(n);
    let mut c = 2u32;
    while p.len() < n {
        if p.iter().all(|q| c % q != 0) {
            p.push(c);
        }
        c += 1;
    }
    p
}

/// The radical inverse of `i` in base `b` (the Halton sequence), in [0, 1).
fn radical_inverse(mut i: u64, b: u32) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    let b = u64::from(b);
    while i > 0 {
        f /= b as f64;
        r += f * (i % b) as f64;
        i /= b;
    }
    r
}

/// The centre of the box and `POSES` Halton points in it (deterministic).
fn sample_poses(q_min: &[f64], q_max: &[f64]) -> Vec<Vec<f64>> {
    let n = q_min.len();
    let bases = primes(n);
    let mut out = vec![q_min
        .iter()
        .zip(q_max)
        .map(|(a, b)| 0.5 * (a + b))
        .collect()];
    for k in 1..=POSES as u64 {
        out.push(
            (0..n)
                .map(|i| q_min[i] + radical_inverse(k, bases[i]) * (q_max[i] - q_min[i]))
                .collect(),
        );
    }
    out
}

/// `x` rounded up to `digits` significant digits, as the nearest double of
/// a short decimal (so that it prints short).
fn round_up_sig(x: f64, digits: i32) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return x;
    }
    let p = digits - 1 - x.log10().floor() as i32;
    let k = (x * 10f64.powi(p) * (1.0 - 1e-12)).ceil();
    if p >= 0 {
        k / 10f64.powi(p)
    } else {
        k * 10f64.powi(-p)
    }
}

/// `x` rounded to `digits` significant digits (see [`round_up_sig`]).
fn round_sig(x: f64, digits: i32) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return x;
    }
    let p = digits - 1 - x.log10().floor() as i32;
    let k = (x * 10f64.powi(p)).round();
    if p >= 0 {
        k / 10f64.powi(p)
    } else {
        k * 10f64.powi(-p)
    }
}

fn limits(model: &Model) -> Result<Limits, CliError> {
    let mut l = Limits {
        q_min: vec![],
        q_max: vec![],
        qd_max: vec![],
        tau_max: vec![],
        chosen: vec![],
    };
    let turn = 2.0 * TURN_HALF;
    for (j, lim) in model.joint_names().iter().zip(model.joint_limits()) {
        if lim.lower.is_finite() && lim.upper.is_finite() && lim.upper - lim.lower <= turn {
            l.q_min.push(lim.lower);
            l.q_max.push(lim.upper);
        } else {
            let (c, why) = if lim.lower.is_finite() && lim.upper.is_finite() {
                (
                    0.5 * (lim.lower + lim.upper),
                    format!(
                        "the URDF range [{:.4}, {:.4}] rad exceeds one turn",
                        lim.lower, lim.upper
                    ),
                )
            } else {
                (0.0, "continuous joint".to_string())
            };
            l.q_min.push(c - TURN_HALF);
            l.q_max.push(c + TURN_HALF);
            l.chosen.push((
                j.clone(),
                "position limits",
                format!(
                    "{why}: one turn, [{}, {}] (the dynamics are 2*pi-periodic in q)",
                    angle(c - TURN_HALF).trim_matches('"'),
                    angle(c + TURN_HALF).trim_matches('"')
                ),
            ));
        }
        if lim.velocity.is_finite() && lim.velocity > 0.0 {
            l.qd_max.push(lim.velocity);
        } else {
            l.qd_max.push(DEFAULT_QD);
            l.chosen.push((
                j.clone(),
                "velocity limit",
                format!("{DEFAULT_QD} rad/s (Table 2's)"),
            ));
        }
        l.tau_max.push(lim.effort);
    }
    // Effort limits the URDF lacks, from gravity and inertia over the box.
    if l.tau_max.iter().any(|e| !(e.is_finite() && *e > 0.0)) {
        let n = model.nv();
        let mut data = robot_urdf::Data::new(model);
        let (mut gmax, mut mmax) = (vec![0.0f64; n], vec![0.0f64; n]);
        for q in sample_poses(&l.q_min, &l.q_max) {
            let g = robot_urdf::gravity(model, &mut data, &q).map_err(robot_error)?;
            for i in 0..n {
                gmax[i] = gmax[i].max(g[i].abs());
            }
            let m = robot_urdf::crba(model, &mut data, &q).map_err(robot_error)?;
            for i in 0..n {
                mmax[i] = mmax[i].max(m[(i, i)]);
            }
        }
        for (i, j) in model.joint_names().iter().enumerate() {
            if !(l.tau_max[i].is_finite() && l.tau_max[i] > 0.0) {
                let t = round_up_sig(2.0 * gmax[i] + EFFORT_ACCEL * mmax[i], 2);
                l.tau_max[i] = t;
                l.chosen.push((
                    j.clone(),
                    "effort limit",
                    format!(
                        "{t} N*m = 2 max|G| + {EFFORT_ACCEL} rad/s^2 * max M_ii over the box ({:.3} N*m, {:.4} kg*m^2), rounded up",
                        gmax[i], mmax[i]
                    ),
                ));
            }
        }
    }
    Ok(l)
}

fn has_choice(l: &Limits, what: &str) -> bool {
    l.chosen.iter().any(|(_, w, _)| *w == what)
}

/// The PD baseline's gains (module docs) and how they were found.
struct PdTuning {
    kp: Vec<f64>,
    kd: Vec<f64>,
    /// Effective inertias: the smallest `1/(M⁻¹)_ii` over the poses, kg·m².
    inertia: Vec<f64>,
    /// The bandwidth written, Hz.
    hz: f64,
    /// Back-off steps taken.
    steps: usize,
    /// Largest spectral radius over the poses with the written gains.
    radius: f64,
}

fn tune_pd(model: &Model, l: &Limits) -> Result<PdTuning, CliError> {
    let n = model.nv();
    let mut data = robot_urdf::Data::new(model);
    let poses = sample_poses(&l.q_min, &l.q_max);
    let mut masses = Vec::with_capacity(poses.len());
    for q in &poses {
        masses.push(
            robot_urdf::crba(model, &mut data, q)
                .map_err(robot_error)?
                .clone(),
        );
    }
    // The smallest effective inertia over the poses: gains tuned on a larger
    // one would be too stiff where the joint is lighter.
    let mut inertia = vec![f64::INFINITY; n];
    for m in &masses {
        let inv = m
            .clone()
            .cholesky()
            .ok_or_else(|| {
                CliError::input(
                    "init: a mass matrix of the box is not positive definite".to_string(),
                )
            })?
            .inverse();
        for i in 0..n {
            inertia[i] = inertia[i].min(1.0 / inv[(i, i)]);
        }
    }
    let gains = |hz: f64| {
        let w = 2.0 * std::f64::consts::PI * hz;
        let kp: Vec<f64> = inertia.iter().map(|m| round_sig(m * w * w, 3)).collect();
        let kd: Vec<f64> = inertia.iter().map(|m| round_sig(2.0 * m * w, 3)).collect();
        (kp, kd)
    };
    let radius = |kp: &[f64], kd: &[f64]| {
        masses
            .iter()
            .map(|m| {
                lpv_runtime::baselines::pd_sampled_loop_radius(m, kp, kd, TS)
                    .unwrap_or(f64::INFINITY)
            })
            .fold(0.0, f64::max)
    };
    let mut hz = PD_START_HZ;
    let mut steps = 0;
    // The bandwidth tried with the smallest worst radius, kept in case none
    // passes: backing off further makes every mode slower and drives the
    // radius to 1 from below, so the last one tried is not the best.
    let mut best: Option<(f64, usize, f64)> = None;
    loop {
        let (kp, kd) = gains(hz);
        let r = radius(&kp, &kd);
        if best.is_none_or(|(_, _, rb)| r < rb) {
            best = Some((hz, steps, r));
        }
        if r < PD_MAX_RADIUS || steps >= 40 {
            let (hz, steps, r) = if r < PD_MAX_RADIUS {
                (hz, steps, r)
            } else {
                best.unwrap_or((hz, steps, r))
            };
            let (kp, kd) = gains(hz);
            return Ok(PdTuning {
                kp,
                kd,
                inertia,
                hz,
                steps,
                radius: r,
            });
        }
        hz *= PD_BACKOFF;
        steps += 1;
    }
}

/// The design text for `model`, with `urdf` written as `urdf_path` and
/// `urdf_note` explaining what that path is relative to.
fn design_text(
    model: &Model,
    lim: &Limits,
    pd: &PdTuning,
    urdf_given: &Path,
    urdf_path: &str,
    urdf_note: &str,
    normalised: Option<&str>,
) -> String {
    let names = model.joint_names();
    let n = names.len();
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
    for (j, what, chosen) in &lim.chosen {
        let _ = writeln!(
            s,
            "# Joint `{j}` has no usable {what} in the URDF; init chose {chosen}."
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
    line(
        &mut s,
        "delay_compensation",
        "\"predictor\"",
        "with delay > 0: \"predictor\" (the delay-free gains on the estimate forwarded by d periods) or \"augmented\" (controller LMIs on [x; u(k-1); ...; u(k-d)]); see docs/delay.md",
    );
    let ang = |v: &[f64]| list(&v.iter().map(|x| angle(*x)).collect::<Vec<_>>());
    let box_note = if has_choice(lim, "position limits") {
        "URDF lower limits; one turn for continuous joints and ranges beyond a turn (see the top)"
            .to_string()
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
    let vel_note = if has_choice(lim, "velocity limit") {
        format!(
            "URDF velocity limits, |qd_i| <= qd_max; {DEFAULT_QD} rad/s where the URDF has none"
        )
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
    let tau_note = if has_choice(lim, "effort limit") {
        "URDF effort limits, the saturation of Eq. (29); chosen from G and M where the URDF has none (see the top)".to_string()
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
    // `normalised` carries the reason `run` chose the inertia-normalised input.
    if let Some(reason) = normalised {
        let _ = writeln!(s, "{reason}");
        let _ = writeln!(
            s,
            "# The controller's input is a joint acceleration v (rad/s^2), mapped to torque at the\n\
             # estimate by tau = M(q) v + G(q) + n(q, qd) - tau_F from the URDF: the model in v is N\n\
             # decoupled double integrators, one polytope vertex whatever N. \"torque\" is the paper's\n\
             # u = tau, scheduled on M^-1 and the Coriolis terms (2^O(N^2) vertices for N > 2)."
        );
        line(
            &mut s,
            "input",
            "\"inertia_normalised\"",
            "or \"torque\" (the paper's u = tau, Eq. 3)",
        );
        line(
            &mut s,
            "nle_compensation",
            "true",
            "add the Coriolis/centrifugal torques n(q, qd); false leaves them to the disturbance observer",
        );
    }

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
    let normalised = normalised.is_some();
    if normalised {
        let _ = writeln!(
            s,
            "# d_r (admissible accelerations, rad/s^2) defaults to tau_max_i / max M_ii over the box"
        );
        line(
            &mut s,
            "feedforward",
            "\"trajectory\"",
            "add K_qd qd_r + qdd_r to u = -K x + S q_r (Eq. 24) to track moving references; \"none\": the paper's law",
        );
    } else {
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
    }
    if normalised {
        // Table 4's weights make the position pole slow (sqrt(Q_q/Q_qd) ≈
        // 0.05 rad/s over a ±2π box): the slow edge of the region sets the
        // position bandwidth instead (measured: 20 s lets a tip payload
        // deflect a wrist by 3.7° and the pose come back over 10 s).
        line(
            &mut s,
            "settling_time",
            "[\"0.1 s\", \"2 s\"]",
            "closed-loop settling-time range [fastest, slowest]; the paper's 0.5-20 s holds an arm's pose too softly",
        );
    } else {
        line(
            &mut s,
            "settling_time",
            "[\"0.5 s\", \"20 s\"]",
            "closed-loop settling-time range [fastest, slowest] (Sec. 6.1)",
        );
    }
    line(
        &mut s,
        "kappa",
        "\"2 %\"",
        "settling band of that settling time (Sec. 6.1)",
    );
    if normalised {
        // With 0.1-2 s the paper's -1.3 leaves the slow and fast regions
        // 2.6 1/s of a 37 1/s range in common: each joint's two-region
        // problem (one Y) is then nearly infeasible (Clarabel: almost
        // solved, LMIs off by 5e-6); measured on arm6 and arm7, -3 to -8
        // still miss the margin on some joint and -10 is certified on both
        // (docs/arms.md, "Shifting on the arms"). Without shifting p is
        // not used (one region over the whole range).
        line(
            &mut s,
            "overlap_p",
            "-10",
            "overlap p of the regions, Eq. (31): lower = more overlap (Sec. 6.1: -1.3 for 0.5-20 s; -1.3 is too little overlap for 0.1-2 s)",
        );
    } else {
        line(
            &mut s,
            "overlap_p",
            "-1.3",
            "overlap p of the regions, Eq. (31): lower = more overlap (Sec. 6.1: -1.3)",
        );
    }
    line(
        &mut s,
        "polya_r",
        "2",
        "Polya degree of Eq. (34) (paper: 3 with 4 vertices); raise it if synthesis is infeasible",
    );
    // Per-joint shifting is certified with this overlap, but measured
    // stiffer than the single region and more often at the torque limit
    // (docs/arms.md, "Shifting on the arms"): off by default.
    line(
        &mut s,
        "shifting",
        if normalised { "false" } else { "true" },
        if normalised {
            "true: one shifting parameter psi_i per joint (Eqs. 28, 30), each shifting only its own joint's gains (2 regions per joint; certified with overlap_p = -10, see docs/arms.md)"
        } else {
            "one shifting parameter psi_i per joint (Eqs. 28, 30): 2^N regions"
        },
    );
    line(
        &mut s,
        "coordinates",
        if normalised { "\"balanced\"" } else { "\"plant\"" },
        "coordinates of the controller LMIs: \"plant\" (rad, N*m) or \"balanced\" (an exact rescaling that conditions arms whose joints differ much in inertia and torque)",
    );
    let _ = writeln!(
        s,
        "\n# Static comparison controllers (Sec. 6.2.3), one LMI region each, for example:\n\
         # [controller.static.fast]\n\
         # settling_time = [\"0.5 s\", \"1 s\"]"
    );

    // [baselines.pd]
    let _ = writeln!(s, "\n[baselines.pd]");
    let centre: Vec<String> = lim
        .q_min
        .iter()
        .zip(&lim.q_max)
        .map(|(a, b)| format!("{:.3}", 0.5 * (a + b)))
        .collect();
    let inertia: Vec<String> = pd.inertia.iter().map(|m| format!("{m:.3e}")).collect();
    let backoff = if pd.radius >= PD_MAX_RADIUS {
        format!(
            "kept the bandwidth with the smallest worst radius of the 41 tried from {PD_START_HZ} Hz down by {PD_BACKOFF}x; none brought"
        )
    } else if pd.steps == 0 {
        format!("no back-off was needed from {PD_START_HZ} Hz")
    } else {
        format!(
            "started at {PD_START_HZ} Hz and backed off {} times by {PD_BACKOFF}x",
            pd.steps
        )
    };
    let _ = writeln!(
        s,
        "# The joint PD of `lpvkit simulate --controller pd` (alone) and `pd-g` (plus gravity\n\
         # compensation G(q)), in SI units: K_p = p_register * p_scale, K_d = d_register * d_scale.\n\
         # Critically damped on each joint's effective inertia, the smallest 1/(M^-1)_ii over the\n\
         # box centre q = ({}) rad and the sampled poses below: {} kg*m^2,\n\
         # every joint at {} Hz: init {backoff} until the spectral radius of the linearised\n\
         # sampled loop (10 ms ZOH, gravity compensated) was below {PD_MAX_RADIUS} at the centre and at\n\
         # {POSES} sampled poses of the box: {:.4} at most. Through the inertial coupling, joint-by-joint\n\
         # gains at a higher bandwidth can make the sampled loop unstable.",
        centre.join(", "),
        inertia.join(", "),
        round_sig(pd.hz, 3),
        pd.radius
    );
    if pd.radius >= PD_MAX_RADIUS {
        let _ = writeln!(
            s,
            "# WARNING: no bandwidth tried (41, from {PD_START_HZ} Hz down by {PD_BACKOFF}x) gave a radius below {PD_MAX_RADIUS}; these gains are those of the bandwidth with the smallest worst radius."
        );
    }
    let num = |v: &[f64]| list(&v.iter().map(|x| format!("{x}")).collect::<Vec<_>>());
    line(
        &mut s,
        "p_register",
        &num(&pd.kp),
        "K_p per joint, N*m/rad (with p_scale = 1)",
    );
    line(
        &mut s,
        "d_register",
        &num(&pd.kd),
        "K_d per joint, N*m*s/rad (with d_scale = 1)",
    );
    line(
        &mut s,
        "p_scale",
        "\"1 N*m/rad\"",
        "SI gains (the TIAGo head's servo registers need the MX-64 scales)",
    );
    line(&mut s, "d_scale", "\"1 N*m*s/rad\"", "SI gains");

    // [baselines.computed_torque]
    let _ = writeln!(s, "\n[baselines.computed_torque]");
    let w = 2.0 * std::f64::consts::PI * CT_HZ;
    let one = nalgebra::DMatrix::<f64>::identity(1, 1);
    let ct_radius =
        lpv_runtime::baselines::pd_sampled_loop_radius(&one, &[w * w], &[2.0 * CT_DAMPING * w], TS)
            .unwrap_or(f64::NAN);
    let _ = writeln!(
        s,
        "# `lpvkit simulate --controller computed-torque`: tau = M(q) v + n(q, qd) from the URDF model, with\n\
         # v = qdd_r + K_d (qd_r - qd) + K_p (q_r - q), K_p = (2 pi f)^2, K_d = 2 zeta (2 pi f). On an exact\n\
         # model each joint's error is a sampled double integrator: spectral radius {ct_radius:.4} at 10 ms."
    );
    line(
        &mut s,
        "bandwidth",
        &qty(CT_HZ, "Hz"),
        "f: natural frequency of every joint's error dynamics",
    );
    line(
        &mut s,
        "damping",
        &format!("{CT_DAMPING}"),
        "zeta: damping ratio (1 = critically damped)",
    );
    line(
        &mut s,
        "velocity_cutoff",
        &qty(CT_CUTOFF_HZ, "Hz"),
        "filter of the position difference that estimates an unmeasured velocity",
    );
    s
}

/// How to get the paper's scheme back, written under the reason.
const TORQUE_HOW: &str =
    "# `lpvkit init --input torque` writes the paper's scheme instead (u = tau, Eq. 3, with the\n\
     # automatic embedding, shifting on, Sec. 6.1's settling times).";

/// The input scheme `init` writes: `None` for the paper's torque input, or the
/// reason (a design comment) for the inertia-normalised one. With
/// `InputArg::Auto` the rule is the size of the torque input's automatic
/// embedding: at most [`MAX_TORQUE_PARAMS`] scheduling parameters keeps the
/// torque input (built here from the design `init` would write for it).
fn choose_input(
    model: &Model,
    lim: &Limits,
    pd: &PdTuning,
    urdf: &Path,
    input: InputArg,
) -> Result<Option<String>, CliError> {
    let n = model.nv();
    let rule = format!(
        "torque only while that embedding has at most {MAX_TORQUE_PARAMS} parameters ({} vertices)",
        1usize << MAX_TORQUE_PARAMS
    );
    match input {
        InputArg::Torque => Ok(None),
        InputArg::InertiaNormalised => Ok(Some(format!(
            "# init: the inertia-normalised input, as asked (--input inertia-normalised).\n{TORQUE_HOW}"
        ))),
        InputArg::Auto if n > 2 => Ok(Some(format!(
            "# init: {n} joints: the torque input's automatic embedding has O(N^2) scheduling parameters\n\
             # (2^nPhi vertices), hence the inertia-normalised input ({rule}).\n{TORQUE_HOW}"
        ))),
        InputArg::Auto => {
            let abs = urdf.canonicalize().map_err(|e| {
                CliError::input(format!("init: cannot resolve {}: {e}", urdf.display()))
            })?;
            let probe = design_text(
                model,
                lim,
                pd,
                urdf,
                &abs.display().to_string(),
                "",
                None,
            );
            let params = Design::from_toml_str(&probe, Path::new("init-torque-probe.toml"))
                .map_err(|e| e.to_string())
                .and_then(|d| LpvModel::from_design(&d).map_err(|e| e.to_string()))
                .map(|m| m.params.len());
            match params {
                Ok(k) if k <= MAX_TORQUE_PARAMS => Ok(None),
                Ok(k) => Ok(Some(format!(
                    "# init: the torque input's automatic embedding of this chain has {k} scheduling parameters\n\
                     # ({} vertices), hence the inertia-normalised input ({rule}).\n{TORQUE_HOW}",
                    1u128 << k.min(127)
                ))),
                Err(e) => Ok(Some(format!(
                    "# init: the torque input's automatic embedding failed ({}),\n\
                     # hence the inertia-normalised input.\n{TORQUE_HOW}",
                    e.replace('\n', " ")
                ))),
            }
        }
    }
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
    let lim = limits(&model)?;
    let pd = tune_pd(&model, &lim)?;
    let normalised = choose_input(&model, &lim, &pd, &args.chain.urdf, args.input)?;
    let text = design_text(
        &model,
        &lim,
        &pd,
        &args.chain.urdf,
        &urdf_path,
        &note,
        normalised.as_deref(),
    );
    let mut msg = format!(
        "init: {n} joints ({}) from {}, chain {} -> {}",
        model.joint_names().join(", "),
        args.chain.urdf.display(),
        model.base_link(),
        model.tip_link()
    );
    for (j, what, chosen) in &lim.chosen {
        let _ = write!(
            msg,
            "\nnote: joint `{j}` has no usable {what} in the URDF; chose {chosen}"
        );
    }
    let _ = write!(
        msg,
        "\nnote: PD baseline at {} Hz (sampled-loop spectral radius {:.4} over {} poses)",
        round_sig(pd.hz, 3),
        pd.radius,
        POSES + 1
    );
    if pd.radius >= PD_MAX_RADIUS {
        let _ = write!(
            msg,
            "\nwarning: the PD baseline's sampled loop is not below radius {PD_MAX_RADIUS} at any bandwidth tried"
        );
    }
    if let Some(reason) = &normalised {
        let why: Vec<&str> = reason.lines().map(|l| l.trim_start_matches("# ")).collect();
        let _ = write!(
            msg,
            "\nnote: wrote input = \"inertia_normalised\" (one polytope vertex): {}",
            why.join(" ")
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
