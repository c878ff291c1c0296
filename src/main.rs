//! `lpvkit`: the command-line front end of the toolkit.
//!
//! Exit codes: 0 success, 2 usage or input error, 3 infeasible design,
//! 4 solved but not certified, 1 anything else.

use lpvkit::{cmd, error};

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Gain-scheduled (LPV) control of robot manipulators.
#[derive(Parser)]
#[command(name = "lpvkit", version, about, long_about = None,
    after_help = "Exit codes: 0 success, 2 usage or input error, 3 infeasible design, \
                  4 solved but not certified, 1 anything else.")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The subcommands.
#[derive(Subcommand)]
enum Command {
    /// The polytopic LPV model of a design: parameters, bounds, vertices, matrices, exactness.
    Model(cmd::model::Args),
    /// The terms of Eq. (1) (τ, M, G, n, C(q, q̇), B, C) of a URDF chain at given states, as JSON.
    Dynamics(cmd::dynamics::Args),
    /// A textbook LMI problem (LQR by LMI with a disc region) solved with Clarabel and verified.
    LmiDemo(cmd::lmi_demo::Args),
    /// The paper's case study (Sec. 6) in one command: every synthesis and run, tables beside the paper's, figures.
    Reproduce(cmd::reproduce::Args),
    /// One closed-loop run of a scenario with one controller: trace.csv and metrics.json.
    Simulate(cmd::simulate::Args),
    /// LMI synthesis of the RUIO and the shifting controller, verified: gains.json and a ROS 2 gains.yaml.
    Synth(cmd::synth::Args),
    /// Constraint counts of every synthesis problem, without solving, beside the paper's Tables 5 and 6.
    Inspect(cmd::inspect::Args),
    /// A complete, commented starting design file for a URDF chain (limits, outputs, weights, defaults).
    Init(cmd::init::Args),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            e.print().ok(); // clap's own message; nothing better to do if stderr is closed
            return ExitCode::from(code);
        }
    };
    let result: Result<(), error::CliError> = match cli.command {
        Command::Model(args) => cmd::model::run(args),
        Command::Dynamics(args) => cmd::dynamics::run(args),
        Command::LmiDemo(args) => cmd::lmi_demo::run(&args),
        Command::Reproduce(args) => cmd::reproduce::run(args),
        Command::Simulate(args) => cmd::simulate::run(args),
        Command::Synth(args) => cmd::synth::run(args),
        Command::Inspect(args) => cmd::inspect::run(args),
        Command::Init(args) => cmd::init::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            #[allow(clippy::print_stderr)]
            {
                eprintln!("error: {e}");
            }
            ExitCode::from(e.exit_code())
        }
    }
}
