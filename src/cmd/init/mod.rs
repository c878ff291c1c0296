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

mod design_text;
mod limits;
mod text;

pub use limits::{PD_BACKOFF, PD_MAX_RADIUS, PD_START_HZ, POSES};

use crate::error::CliError;
use clap::Args as ClapArgs;
use design_text::design_text;
use limits::{limits, round_sig, tune_pd, Limits, PdTuning};
use lpv_model::design::Design;
use lpv_model::LpvModel;
use robot_urdf::Model;
use std::path::{Path, PathBuf};
use text::relative_to;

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
        w!(
            msg,
            "\nnote: joint `{j}` has no usable {what} in the URDF; chose {chosen}"
        );
    }
    w!(
        msg,
        "\nnote: PD baseline at {} Hz (sampled-loop spectral radius {:.4} over {} poses)",
        round_sig(pd.hz, 3),
        pd.radius,
        POSES + 1
    );
    if pd.radius >= PD_MAX_RADIUS {
        w!(
            msg,
            "\nwarning: the PD baseline's sampled loop is not below radius {PD_MAX_RADIUS} at any bandwidth tried"
        );
    }
    if let Some(reason) = &normalised {
        let why: Vec<&str> = reason.lines().map(|l| l.trim_start_matches("# ")).collect();
        w!(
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
            w!(
                msg,
                "\nwrote {} (urdf = {urdf_path:?}, relative to its directory)",
                out.display()
            );
            eprint_msg(&msg);
            Ok(())
        }
        None => {
            if args.chain.urdf.is_relative() {
                w!(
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
