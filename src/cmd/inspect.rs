//! `lpvkit inspect`: the constraint counts per category of every synthesis
//! problem and formulation, without solving, beside the paper's Tables 5
//! (controller) and 6 (RUIO).

use crate::cmd::synth::{load, synth_error};
use crate::error::CliError;
use clap::Args as ClapArgs;
use lpv_synth::{self as synth, counts, SynthOptions};
use std::path::PathBuf;

/// Arguments of `lpvkit inspect`.
#[derive(ClapArgs, Debug)]
#[command(after_help = "Example:\n  lpvkit inspect --design designs/tiago_head.toml --json")]
pub struct Args {
    /// The design file (TOML), e.g. designs/tiago_head.toml.
    #[arg(long)]
    pub design: PathBuf,
    /// Polya degree of the Polya rows (default: the paper's, 3 for the controller and 5 for the RUIO).
    #[arg(long)]
    pub polya_r: Option<usize>,
    /// Print one JSON document (`tables`, `design`) instead of the tables.
    #[arg(long)]
    pub json: bool,
}

/// Runs `lpvkit inspect`.
pub fn run(args: Args) -> Result<(), CliError> {
    if let Some(r) = args.polya_r {
        if r < 2 {
            return Err(CliError::input(format!(
                "--polya-r {r}: the Polya degree must be at least 2"
            )));
        }
    }
    let (design, model) = load(&args.design)?;
    let dp = synth::design_problems(&design, &model, &SynthOptions::default())
        .map_err(|e| synth_error(&args.design, e))?;
    let tables = counts::table_rows(&dp, args.polya_r).map_err(|e| synth_error(&args.design, e))?;
    let own = counts::design_rows(&dp).map_err(|e| synth_error(&args.design, e))?;
    let text = if args.json {
        serde_json::to_string_pretty(&serde_json::json!({ "tables": tables, "design": own }))
            .map_err(|e| CliError::other(e.to_string()))?
    } else {
        let mut s =
            String::from("Tables 5 (controller) and 6 (RUIO): our counts beside the paper's\n");
        s.push_str(&counts::format_table(&tables));
        s.push_str("\n\nThe problems of this design\n");
        s.push_str(&counts::format_table(&own));
        s
    };
    crate::cmd::print_stdout(&text)
}
