//! `lpvkit reproduce`: the paper's whole case study (Sec. 6) in one command —
//! every synthesis, every scenario × controller, the tables beside the
//! paper's, the figures as SVG and PNG.

use crate::error::CliError;
use clap::Args as ClapArgs;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lpv_synth::SynthError;
use lpvkit::report::case::{self, Options, Progress};
use lpvkit::report::output;
use lpvkit::report::ReportError;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `lpvkit reproduce`.
#[derive(ClapArgs, Debug)]
#[command(
    after_help = "Example:\n  lpvkit reproduce --design designs/tiago_head.toml --out report --seed 1"
)]
pub struct Args {
    /// The design file (TOML).
    #[arg(long, default_value = "designs/tiago_head.toml")]
    pub design: PathBuf,
    /// Output directory for report.md, tables.json and the figures.
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
    /// Directory with the scenario files (t2_curves.toml, t2_mass.toml, t2_variant.toml, t1_steps.toml,
    /// t1_half_sinus.toml); default: the shipped ones, compiled in.
    #[arg(long)]
    pub scenarios: Option<PathBuf>,
    /// Simulated horizon of every run, s (default: each scenario's duration, 60 s).
    #[arg(long, value_name = "S")]
    pub horizon: Option<f64>,
    /// Sensor-noise seed (the same for every run).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also copy the key figures' PNGs into DIR (the README shows them).
    #[arg(long, value_name = "DIR", num_args = 0..=1, default_missing_value = "docs/figures")]
    pub docs: Option<PathBuf>,
    /// Override the design's `observer.unknown_input` (which torques the RUIO decouples;
    /// `all` is the paper's R_n = B_n).
    #[arg(long, value_enum)]
    pub unknown_input: Option<crate::cmd::synth::UnknownInputArg>,
    /// The paper-like world's plant URDF (default: `tiago_head_pal.urdf` beside the design's URDF).
    #[arg(long, value_name = "FILE")]
    pub paper_urdf: Option<PathBuf>,
    /// The LMI solver of every synthesis, as `lpvkit synth --solver` (default: Schur with Clarabel as
    /// fallback). Another solver moves the gains, and so the tables, in the last digits.
    #[arg(long, value_enum, default_value = "auto")]
    pub solver: crate::cmd::synth::SolverArg,
    /// No progress bar and no summary.
    #[arg(long)]
    pub quiet: bool,
}

struct Bar(ProgressBar);

impl Progress for Bar {
    fn begin(&self, total: u64) {
        self.0.set_length(total);
    }
    fn step(&self, what: &str) {
        self.0.set_message(what.to_string());
        self.0.inc(1);
    }
}

/// The exit code of a report error: bad input 2, infeasible 3, not certified 4, else 1.
fn to_cli(e: ReportError) -> CliError {
    let msg = e.to_string();
    match e {
        ReportError::Input(_) => CliError::input(msg),
        ReportError::Synthesis { source, .. } => match *source {
            SynthError::Infeasible { .. } => CliError::infeasible(msg),
            SynthError::NotCertified { .. } => CliError::not_certified(msg),
            SynthError::Input(_) => CliError::input(msg),
            _ => CliError::other(msg),
        },
        _ => CliError::other(msg),
    }
}

/// Runs `lpvkit reproduce`.
pub fn run(args: Args) -> Result<(), CliError> {
    let t0 = Instant::now();
    let show = !args.quiet && std::io::stderr().is_terminal();
    let pb = if show {
        let pb = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
        pb.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} {wide_msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        pb
    } else {
        ProgressBar::hidden()
    };
    let bar = Bar(pb);
    let opts = Options {
        design: args.design.clone(),
        scenarios_dir: args.scenarios.clone(),
        horizon: args.horizon,
        seed: args.seed,
        unknown_input: args
            .unknown_input
            .map(crate::cmd::synth::UnknownInputArg::lower),
        paper_urdf: args.paper_urdf.clone(),
        backend: args.solver.lower(),
    };
    let cs = case::run_case_study(&opts, &bar).map_err(|e| {
        bar.0.finish_and_clear();
        to_cli(e)
    })?;
    bar.0.set_message("figures and report");
    let written = output::write_report(&cs, &args.out, args.docs.as_deref()).map_err(to_cli)?;
    bar.0.finish_and_clear();
    if !args.quiet {
        let claims = output::claims(&cs);
        let held = claims.iter().filter(|c| c.holds).count();
        {
            let t = &cs.timings;
            let mut text = format!(
                "wrote {} files to {} ({} runs, {held}/{} claims hold) in {:.2} s \
                 (model {:.2} s, syntheses {:.2} s, runs {:.2} s, figures and report {:.2} s)",
                written.files.len(),
                args.out.display(),
                cs.runs.len(),
                claims.len(),
                t0.elapsed().as_secs_f64(),
                t.model_s,
                t.synthesis_s,
                t.simulation_s,
                written.render_s
            );
            for c in &claims {
                text.push_str(&format!(
                    "\n  claim {} ({}): {} — {}",
                    c.id,
                    c.world,
                    if c.holds { "holds" } else { "DOES NOT HOLD" },
                    c.evidence
                ));
            }
            crate::cmd::print_stdout(&text)?;
        }
    }
    Ok(())
}
