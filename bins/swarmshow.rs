//! `swarmshow`: the command-line interface. Each subcommand parses its arguments,
//! loads the scenario and calls one library function.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use swarmshow::config::Scenario;
use swarmshow::run::run_in_process;
use swarmshow::transport::Layout;

#[derive(Parser)]
#[command(
    name = "swarmshow",
    version,
    about = "Formation drone light-show simulator: \
    Q-learning leader path, consensus + APF followers, ESO-backstepping attitude control, \
    one process per drone over iceoryx2 shared memory"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fly a scenario in this process and write its run directory.
    Run {
        /// Scenario file (TOML), e.g. config/paper.toml.
        config: PathBuf,
        /// Run directory to write; default runs/<scenario name>.
        #[arg(long)]
        out: Option<PathBuf>,
        /// In-process layout: one loop, or one thread per drone.
        #[arg(long, value_enum, default_value = "sequential")]
        layout: Layout,
        /// Override the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Print the summary as JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
}

fn load(path: &Path) -> Result<Scenario> {
    Ok(Scenario::load(path)?)
}

fn default_out(scenario: &Scenario) -> PathBuf {
    Path::new("runs").join(&scenario.name)
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run {
            config,
            out,
            layout,
            seed,
            json,
        } => {
            let mut scenario = load(&config)?;
            if let Some(s) = seed {
                scenario.simulation.seed = s;
            }
            let out = out.unwrap_or_else(|| default_out(&scenario));
            let summary = run_in_process(&scenario, None, layout, &out, true)
                .with_context(|| format!("flying {}", config.display()))?;
            if json {
                println!("{}", summary.to_json());
            } else {
                println!("{summary}");
                println!("run directory     {}", out.display());
            }
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("swarmshow: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
