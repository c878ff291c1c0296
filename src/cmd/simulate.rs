//! `lpvkit simulate`: one closed-loop run of a scenario with one of the
//! paper's controllers, against the nonlinear robot dynamics.
//!
//! Writes `DIR/trace.csv` (one row per control period: time, references, true
//! and estimated states, true and estimated τ_F, ĝ, torques, ψ, ν, μ, flags,
//! and `y1..y_ny`, the measured outputs the controller received, so that
//! replaying `y` and `q_ref` through the controller.json of the gains
//! reproduces `tau`; `#` comment lines carry the lpvkit version, the design's SHA-256, the seed,
//! the scenario, the controller and the gains' origin) and `DIR/metrics.json`
//! (`rmse_deg` per joint, `estimate_rmse` {`qd1`, `tau_f1`, `tau_f2`},
//! `saturation_s` per joint, with the same provenance).
//!
//! Gains: `--gains FILE` loads a `gains.json` written by `lpvkit synth`;
//! without it the design is synthesised first (LMI synthesis, certified;
//! exit code 3 if infeasible, 4 if not certified). `--reference-gains` uses
//! instead the closed-form Riccati gain set of
//! `lpv_runtime::reference_gains` (uncertified; for exercising the
//! loop when the LMI design is not available). The baselines that have no
//! observer — the servo PD (`--controller pd`), the PD with gravity
//! compensation (`pd-g`) and computed torque (`computed-torque`) — need no
//! gains and no LPV model, so they run on any design that loads
//! (`lpv_sim::simulate_baseline`); `--gains` and
//! `--reference-gains` are ignored for them.

use super::synth::synth_error;
use crate::digest::sha256_hex;
use crate::error::CliError;
use clap::builder::PossibleValue;
use clap::{Args as ClapArgs, ValueEnum};
use lpv_model::{Design, LpvModel};
use lpv_runtime::gains::{GainSet, Provenance};
use lpv_runtime::reference_gains::{reference_gains, ReferenceOptions};
use lpv_sim::scenario::Scenario;
use lpv_sim::{self as sim, ControllerKind, RunMeta, Setup, SimOptions};
use lpv_synth::{self as synth, SynthOptions};
use std::path::{Path, PathBuf};

/// The controller to run: a [`ControllerKind`], by its name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Controller(pub ControllerKind);

impl Controller {
    const ALL: [Controller; ControllerKind::ALL.len()] = {
        let k = ControllerKind::ALL;
        [
            Controller(k[0]),
            Controller(k[1]),
            Controller(k[2]),
            Controller(k[3]),
            Controller(k[4]),
            Controller(k[5]),
            Controller(k[6]),
            Controller(k[7]),
        ]
    };
}

impl ValueEnum for Controller {
    fn value_variants<'a>() -> &'a [Self] {
        &Self::ALL
    }
    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(self.0.name()).help(self.0.summary()))
    }
}

/// Arguments of `lpvkit simulate`.
#[derive(ClapArgs, Debug)]
#[command(
    after_help = "Example:\n  lpvkit simulate --design designs/tiago_head.toml \
                        --scenario scenarios/t2_variant.toml --controller complete --seed 1 --out out/run"
)]
pub struct Args {
    /// The design file (TOML), e.g. designs/tiago_head.toml.
    #[arg(long)]
    pub design: PathBuf,
    /// The scenario file (TOML), e.g. scenarios/t2_mass.toml.
    #[arg(long)]
    pub scenario: PathBuf,
    /// The controller.
    #[arg(long, value_enum)]
    pub controller: Controller,
    /// Seed of the sensor noise (same seed, bit-identical run).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A gains.json from `lpvkit synth` (default: synthesise the design now).
    #[arg(long, conflicts_with = "reference_gains")]
    pub gains: Option<PathBuf>,
    /// Use the closed-form (Riccati) reference gains instead of the LMI synthesis (uncertified).
    #[arg(long)]
    pub reference_gains: bool,
    /// Output directory for trace.csv and metrics.json (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Plant integration rate, Hz (RK4 sub-steps per control period).
    #[arg(long, default_value_t = 1000.0)]
    pub plant_rate: f64,
    /// Override the scenario's duration, s.
    #[arg(long)]
    pub duration: Option<f64>,
}

fn load_gains(path: &Path, design_hash: &str) -> Result<GainSet, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::input(format!("cannot read gains file {}: {e}", path.display())))?;
    let gains: GainSet = serde_json::from_str(&text).map_err(|e| {
        CliError::input(format!(
            "gains file {} is not a valid gains.json: {e}",
            path.display()
        ))
    })?;
    if !gains.provenance.design_hash.is_empty() && gains.provenance.design_hash != design_hash {
        #[allow(clippy::print_stderr)]
        {
            eprintln!(
                "warning: {} was synthesised for a design with SHA-256 {}, not this design file ({design_hash})",
                path.display(),
                gains.provenance.design_hash
            );
        }
    }
    Ok(gains)
}

/// Runs `lpvkit simulate`.
pub fn run(args: Args) -> Result<(), CliError> {
    let bytes = std::fs::read(&args.design).map_err(|e| {
        CliError::input(format!(
            "cannot read design file {}: {e}",
            args.design.display()
        ))
    })?;
    let design_hash = sha256_hex(&bytes);
    let design = Design::from_file(&args.design).map_err(|e| CliError::input(e.to_string()))?;
    let scenario = Scenario::for_design(&args.scenario, &design)
        .map_err(|e| CliError::input(e.to_string()))?;
    let kind = args.controller.0;
    let version = env!("CARGO_PKG_VERSION").to_string();
    let opt = SimOptions {
        seed: args.seed,
        plant_rate_hz: args.plant_rate,
        duration: args.duration,
        ..SimOptions::default()
    };
    let sim_error = |e: sim::Error| match e {
        sim::Error::Scenario { .. }
        | sim::Error::Runtime(lpv_runtime::Error::GainSet { .. })
        | sim::Error::Runtime(lpv_runtime::Error::Dimension { .. }) => {
            CliError::input(e.to_string())
        }
        // A design that lacks what the controller needs (e.g. [baselines.pd]).
        sim::Error::Runtime(lpv_runtime::Error::Invalid { .. }) => {
            CliError::input(format!("{}: {e}", args.design.display()))
        }
        other => CliError::other(format!(
            "simulation of {}: {other}",
            args.scenario.display()
        )),
    };
    let (result, source) = if kind.needs_gains() {
        let lpv = LpvModel::from_design(&design).map_err(|e| match e {
            lpv_model::Error::Key { .. } | lpv_model::Error::Expr { .. } => {
                CliError::input(e.to_string())
            }
            other => CliError::other(format!("{}: {other}", args.design.display())),
        })?;
        let (gains, source) = if let Some(path) = &args.gains {
            (load_gains(path, &design_hash)?, path.display().to_string())
        } else if args.reference_gains {
            let g = reference_gains(&design, &lpv, &ReferenceOptions::default()).map_err(|e| {
                CliError::other(format!("{}: reference gains: {e}", args.design.display()))
            })?;
            (
                g,
                "reference (closed-form Riccati, uncertified)".to_string(),
            )
        } else {
            let provenance = Provenance {
                lpvkit_version: version.clone(),
                design_hash: design_hash.clone(),
                design_file: args.design.display().to_string(),
                seed: Some(args.seed),
            };
            let out = synth::synthesize(&design, &lpv, provenance, &SynthOptions::default())
                .map_err(|e| synth_error(&args.design, e))?;
            if !synth::all_certified(&out.gains.certificates) {
                return Err(CliError::not_certified(format!(
                    "{}: the synthesised gains did not pass certification; run `lpvkit synth` for the margins",
                    args.design.display()
                )));
            }
            (out.gains, "synthesised (LMI, certified)".to_string())
        };
        let setup = Setup {
            design: &design,
            lpv: &lpv,
            gains: &gains,
        };
        let result = sim::simulate(setup, &scenario, kind, &opt).map_err(sim_error)?;
        (result, source)
    } else {
        // No observer, no gain set: the design's [model] and [baselines] suffice.
        let source = match kind {
            ControllerKind::Pd => "none (servo PD)".to_string(),
            other => format!("none ({})", other.name()),
        };
        let result = sim::simulate_baseline(&design, &scenario, kind, &opt).map_err(sim_error)?;
        (result, source)
    };
    std::fs::create_dir_all(&args.out).map_err(|e| CliError::cannot_create(&args.out, e))?;
    let meta = RunMeta {
        lpvkit_version: version,
        design_hash,
        seed: args.seed,
        scenario: args.scenario.display().to_string(),
        controller: kind.name().to_string(),
        gains: source,
    };
    let trace_path = args.out.join("trace.csv");
    let file =
        std::fs::File::create(&trace_path).map_err(|e| CliError::cannot_write(&trace_path, e))?;
    let mut w = std::io::BufWriter::new(file);
    result
        .trace
        .write_csv(&mut w, &meta)
        .and_then(|()| std::io::Write::flush(&mut w))
        .map_err(|e| CliError::cannot_write(&trace_path, e))?;
    let metrics_path = args.out.join("metrics.json");
    let json = serde_json::to_string_pretty(&result.metrics.to_json(&meta)).unwrap_or_default();
    std::fs::write(&metrics_path, json + "\n")
        .map_err(|e| CliError::cannot_write(&metrics_path, e))?;
    let m = &result.metrics;
    {
        let line = format!(
            "{} on {} ({:.1} s, seed {}): RMSE {} deg; saturated {} s; wrote {} and {}",
            kind.name(),
            scenario.name,
            m.duration_s,
            args.seed,
            m.rmse_deg
                .iter()
                .map(|v| format!("{v:.3}"))
                .collect::<Vec<_>>()
                .join(" / "),
            m.saturation_s
                .iter()
                .map(|v| format!("{v:.2}"))
                .collect::<Vec<_>>()
                .join(" / "),
            trace_path.display(),
            metrics_path.display()
        );
        crate::cmd::print_stdout(&line)
    }
}
