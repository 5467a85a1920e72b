//! What several commands share: loading a scenario with the command-line overrides,
//! the flight of `run` and `launch`, the show commands' progress bars and JSON reports.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};

use swarmshow::config::ValidScenario;
use swarmshow::faults::Fault;
use swarmshow::launch::{LaunchOptions, launch};
use swarmshow::transport::Layout;
use swarmshow::workers::Workers;

use crate::exit::EXIT_UNSCHEDULED_LOSS;

/// A scenario file; a show scenario (`[show]`) also loads the show it names, compiled
/// on a pool of one thread per core.
pub fn load(path: &Path) -> Result<ValidScenario> {
    let pool = swarmshow::run::worker_pool()?;
    Ok(swarmshow::show::fly::load_scenario(path, Workers::Pool(&pool))?.0)
}

/// Apply command-line overrides and validate the result again.
pub fn with_overrides(
    scenario: ValidScenario,
    seed: Option<u64>,
    log_every: Option<u64>,
    faults: Vec<Fault>,
    origin: &Path,
) -> Result<ValidScenario> {
    let scenario = scenario
        .edited(|scenario| {
            if let Some(s) = seed {
                scenario.simulation.seed = s;
            }
            if let Some(n) = log_every {
                scenario.simulation.log_every = n;
            }
            scenario.faults.extend(faults);
        })
        .with_context(|| format!("{} with the command-line options", origin.display()))?;
    Ok(scenario)
}

/// What `run` and `launch` share.
#[derive(clap::Args)]
pub struct FlightArgs {
    /// Scenario file (TOML), e.g. config/paper.toml.
    config: PathBuf,
    /// Run directory to write; default runs/<scenario name>.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override the scenario's seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Add a fault, e.g. `crash:drone=3,tick=1500` or
    /// `link_drop:from=2,to=3,ticks=1000..2000,both`; repeatable.
    #[arg(long = "fault", value_name = "KIND:K=V,...", value_parser = Fault::parse)]
    faults: Vec<Fault>,
    /// Override simulation.log_every: record every N-th tick in the log (the state
    /// hash covers every tick). The log is ≈ 450 bytes per drone and recorded frame.
    #[arg(long, value_name = "N")]
    log_every: Option<u64>,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// `run` and `launch`: fly a scenario in `layout` and print its summary. The exit
/// status tells a completed run with drones lost to unscheduled faults apart.
pub fn fly(
    args: FlightArgs,
    layout: Layout,
    drones: Option<usize>,
    answer_timeout_ms: Option<u64>,
    hosts: Option<PathBuf>,
) -> Result<ExitCode> {
    let FlightArgs {
        config,
        out,
        seed,
        faults,
        log_every,
        json,
    } = args;
    let config = config.as_path();
    let scenario = with_overrides(load(config)?, seed, log_every, faults, config)?;
    // The run directory the launch writes (its default as `launch` chooses it) must not
    // be, hold or lie in what it reads: the scenario, its show, the hosts file.
    let out_dir = out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(&scenario.name));
    let mut inputs = swarmshow::show::fly::scenario_inputs(config);
    inputs.extend(hosts.clone());
    refuse_dir_over(&out_dir, &inputs)?;
    if scenario.show.is_some() && drones.is_some() {
        return Err(swarmshow::config::Invalid::new(
            "--drones",
            "a show scenario's drones come from its show; leave --drones out",
        )
        .into());
    }
    let mut opts = LaunchOptions::new(scenario);
    opts.drones = drones;
    opts.layout = layout;
    opts.out = out;
    opts.answer_timeout = answer_timeout_ms.map(std::time::Duration::from_millis);
    opts.progress = true;
    if let Some(path) = &hosts {
        opts.hosts = Some(swarmshow::hosts::HostsFile::load(path)?);
    }
    let report = launch(&opts).with_context(|| format!("flying {}", config.display()))?;
    if json {
        println!("{}", report.summary.to_json());
    } else {
        println!("{}", report.summary);
        println!("run directory     {}", report.dir.display());
        for p in &report.processes {
            println!("process           {p}");
        }
        if let Some(kb) = report.launcher_rss_kb {
            println!(
                "memory            peak RSS from wait4; each includes the launcher's {:.1} MB \
                 resident at spawn",
                kb as f64 / 1024.0
            );
        }
    }
    let unscheduled = &report.summary.unscheduled_losses;
    if !unscheduled.is_empty() {
        eprintln!(
            "swarmshow: the run completed, but drones {unscheduled:?} were lost to faults that \
             were not scheduled; `swarmshow replay {}` flies it again with them scheduled",
            report.dir.display()
        );
        return Ok(ExitCode::from(EXIT_UNSCHEDULED_LOSS));
    }
    Ok(ExitCode::SUCCESS)
}

/// The files a run directory holds as its record ([`swarmshow::run::RECORD_FILES`]):
/// what the commands that read a run read, and none may write over.
pub fn run_inputs(dir: &Path) -> Vec<PathBuf> {
    swarmshow::run::RunDir {
        dir: dir.to_path_buf(),
    }
    .records()
}

/// The files a show input reads: a run directory's record, a storyboard and its CSV
/// parts, or the file itself (a zip).
pub fn show_inputs(path: &Path) -> Vec<PathBuf> {
    if path.is_dir() {
        run_inputs(path)
    } else if path.extension().is_some_and(|e| e == "toml") {
        swarmshow::show::files::storyboard_inputs(path)
    } else {
        vec![path.to_path_buf()]
    }
}

/// Refuse to write the file `output` over any of `inputs` (after symlinks and hard
/// links): exit 2, nothing written.
pub fn refuse_over(output: &Path, inputs: &[PathBuf]) -> Result<()> {
    let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    Ok(swarmshow::files::refuse_output_over_inputs(
        output,
        &inputs,
        &[],
    )?)
}

/// Refuse an output directory that is, lies inside or contains any of `inputs`.
pub fn refuse_dir_over(output_dir: &Path, inputs: &[PathBuf]) -> Result<()> {
    let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    Ok(swarmshow::files::refuse_output_dir_over_inputs(
        output_dir,
        &inputs,
        &[],
    )?)
}

/// A progress bar over `what` for the show commands' long steps.
pub fn show_progress(what: &'static str) -> (indicatif::ProgressBar, impl FnMut(u64, u64)) {
    let bar = swarmshow::run::progress_bar(0, what);
    let b = bar.clone();
    (bar, move |done: u64, total: u64| {
        b.set_length(total);
        b.set_position(done);
    })
}

/// Write a JSON report next to the show commands' output.
pub fn write_json(path: &Path, text: &str) -> Result<()> {
    swarmshow::run::write_atomic(path, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// `--layout`'s values, with the help each shows; the library's [`Layout`] knows no
/// command line.
pub fn layout_parser() -> impl clap::builder::TypedValueParser<Value = Layout> {
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
    PossibleValuesParser::new([
        PossibleValue::new("sequential")
            .help("Plant and drones stepped in one loop, in drone-id order"),
        PossibleValue::new("parallel").help(
            "Plant and drones in one process; the drones and the plant's per-drone work \
             (frames, physics) on a fixed pool of worker threads, one per core. \
             Bit-identical to sequential; the layout for big swarms",
        ),
        PossibleValue::new("threads")
            .help("One thread per drone, crossbeam channels, the plant on the calling thread"),
        PossibleValue::new("processes")
            .help("One OS process per drone and one plant process, iceoryx2 shared memory"),
    ])
    .map(|s| s.parse::<Layout>().expect("a value the parser lists"))
}
