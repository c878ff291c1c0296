//! `lpvkit`: the command-line front end of the toolkit.
//!
//! Exit codes: 0 success, 2 usage or input error, 3 infeasible design,
//! 4 solved but not certified, 1 anything else.

mod cmd;
mod error;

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
enum Command {}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result: Result<(), error::CliError> = match cli.command {};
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
