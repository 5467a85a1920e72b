//! `swarmshow analyze`: the metrics of a finished run.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

/// Metrics of a finished run, from its log: a table, or JSON for scripts.
#[derive(clap::Args)]
pub struct AnalyzeArgs {
    /// Run directory (holds scenario.toml, plan.bin, log.bin).
    run_dir: PathBuf,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
}

/// Print the metrics.
pub fn analyze(args: AnalyzeArgs) -> Result<ExitCode> {
    let analysis = swarmshow::analysis::analyze(&args.run_dir)?;
    if args.json {
        println!("{}", analysis.to_json());
    } else {
        println!("{analysis}");
    }
    Ok(ExitCode::SUCCESS)
}
