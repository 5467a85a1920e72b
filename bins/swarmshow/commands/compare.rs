//! `swarmshow compare`: fly a scenario with each control strategy.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};

use super::shared::{load, refuse_dir_over, refuse_over, write_json};

/// Fly a scenario with each control strategy (in parallel threads) and print the
/// paper's Table 3 with measured columns, as Markdown.
#[derive(clap::Args)]
pub struct CompareArgs {
    /// Scenario file (TOML).
    config: PathBuf,
    /// Comma-separated strategies, or `all`: consensus_point_mass, backstepping,
    /// backstepping_apf, proposed.
    #[arg(long, default_value = "all")]
    strategies: String,
    /// Also write the table as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Directory for the strategies' run directories; default runs/<name>-compare.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Fly every strategy and print the table.
pub fn compare(args: CompareArgs) -> Result<ExitCode> {
    let CompareArgs {
        config,
        strategies,
        json,
        out,
    } = args;
    let scenario = load(&config)?;
    let list = swarmshow::analysis::parse_strategies(&strategies)?;
    let out = out.unwrap_or_else(|| Path::new("runs").join(format!("{}-compare", scenario.name)));
    let inputs = swarmshow::show::fly::scenario_inputs(&config);
    refuse_dir_over(&out, &inputs)?;
    if let Some(p) = &json {
        refuse_over(p, &inputs)?;
    }
    let table = swarmshow::compare::compare(&scenario, &list, &out)
        .with_context(|| format!("comparing strategies on {}", config.display()))?;
    print!("{}", table.to_markdown());
    if let Some(p) = json {
        write_json(&p, &table.to_json())?;
    }
    Ok(ExitCode::SUCCESS)
}
