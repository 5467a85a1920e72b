//! `swarmshow`: the command-line interface. Each subcommand parses its arguments,
//! loads the scenario and calls one library function.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use swarmshow::config::Scenario;
use swarmshow::faults::Fault;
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
    /// Plan the virtual leader's path (Q-learning or A*, then a B-spline) and report it.
    Plan {
        /// Scenario file (TOML) with a [planner] section or explicit [leader] waypoints.
        config: PathBuf,
        /// Write the plan (bincode, versioned) here.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Write the plan as JSON (degree, knots, control points, time map) here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Write samples t,x,y,z,vx,vy,vz,ax,ay,az at the scenario's dt here.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Override the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
    },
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
        /// Add a fault, e.g. `crash:drone=3,tick=1500` or
        /// `link_drop:from=2,to=3,ticks=1000..2000,both`; repeatable.
        #[arg(long = "fault", value_name = "KIND:K=V,...", value_parser = Fault::parse)]
        faults: Vec<Fault>,
    },
    /// Metrics of a finished run, from its log: a table, or JSON for scripts.
    Analyze {
        /// Run directory (holds scenario.toml, plan.bin, log.bin).
        run_dir: PathBuf,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// SVG plots of a finished run: trajectories, formation error, separation,
    /// attitude, ESO estimate, Lyapunov terms.
    Plot {
        /// Run directory.
        run_dir: PathBuf,
        /// Where to write the SVG files; default RUN_DIR/plots.
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
    /// Fly a scenario with each control strategy (in parallel threads) and print the
    /// paper's Table 3 with measured columns, as Markdown.
    Compare {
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
    },
}

fn load(path: &Path) -> Result<Scenario> {
    Ok(Scenario::load(path)?)
}

/// Apply command-line overrides and validate the result again.
fn with_overrides(
    mut scenario: Scenario,
    seed: Option<u64>,
    faults: Vec<Fault>,
    origin: &Path,
) -> Result<Scenario> {
    if let Some(s) = seed {
        scenario.simulation.seed = s;
    }
    scenario.faults.extend(faults);
    scenario
        .validate()
        .with_context(|| format!("{} with the command-line options", origin.display()))?;
    Ok(scenario)
}

fn default_out(scenario: &Scenario) -> PathBuf {
    Path::new("runs").join(&scenario.name)
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Plan {
            config,
            output,
            json,
            csv,
            seed,
        } => {
            let mut scenario = load(&config)?;
            if let Some(s) = seed {
                scenario.simulation.seed = s;
            }
            let started = std::time::Instant::now();
            let plan = swarmshow::run::plan_scenario(&scenario, true)
                .with_context(|| format!("planning {}", config.display()))?;
            let elapsed = started.elapsed().as_secs_f64();
            println!("scenario:             {}", scenario.name);
            println!("planning time:        {elapsed:.3} s");
            println!("{}", plan.report(&scenario.obstacles));
            if let Some(p) = output {
                plan.save(&p)
                    .with_context(|| format!("writing {}", p.display()))?;
                println!("plan written to       {}", p.display());
            }
            if let Some(p) = json {
                plan.write_json(&p)
                    .with_context(|| format!("writing {}", p.display()))?;
                println!("JSON written to       {}", p.display());
            }
            if let Some(p) = csv {
                plan.write_csv(&p, scenario.simulation.dt)
                    .with_context(|| format!("writing {}", p.display()))?;
                println!("CSV written to        {}", p.display());
            }
        }
        Command::Run {
            config,
            out,
            layout,
            seed,
            json,
            faults,
        } => {
            let scenario = with_overrides(load(&config)?, seed, faults, &config)?;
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
        Command::Analyze { run_dir, json } => {
            let analysis = swarmshow::analysis::analyze(&run_dir)?;
            if json {
                println!("{}", analysis.to_json());
            } else {
                println!("{analysis}");
            }
        }
        Command::Plot { run_dir, out } => {
            let out = out.unwrap_or_else(|| run_dir.join("plots"));
            let files = swarmshow::analysis::plot_run(&run_dir, &out)?;
            for f in files {
                println!("{}", f.display());
            }
        }
        Command::Compare {
            config,
            strategies,
            json,
            out,
        } => {
            let scenario = load(&config)?;
            let list = swarmshow::analysis::parse_strategies(&strategies)?;
            let out =
                out.unwrap_or_else(|| Path::new("runs").join(format!("{}-compare", scenario.name)));
            let table = swarmshow::analysis::compare(&scenario, &list, &out)
                .with_context(|| format!("comparing strategies on {}", config.display()))?;
            print!("{}", table.to_markdown());
            if let Some(p) = json {
                swarmshow::run::write_atomic(&p, table.to_json().as_bytes())
                    .with_context(|| format!("writing {}", p.display()))?;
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
