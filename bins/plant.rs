//! `swarmshow-plant`: the clock/plant process of a multi-process run.
//!
//! `swarmshow-plant --run ID --dir RUN_DIR` flies the run directory's scenario with one
//! drone process per drone (started separately: `swarmshow launch` or
//! `scripts/launch.sh`). Two plumbing modes serve `scripts/launch.sh`:
//! `--prepare CONFIG --dir RUN_DIR [--drones N]` plans and writes the run directory, and
//! `--cleanup --run ID` removes what a killed run of that id left in shared memory.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::Parser;

use swarmshow::config::Scenario;
use swarmshow::launch::{self, LaunchError, PlantProcessOptions};

#[derive(Parser)]
#[command(
    name = "swarmshow-plant",
    version,
    about = "The clock/plant process of a swarmshow run"
)]
struct Args {
    /// Run id: names the iceoryx2 services and prefix of this run ([A-Za-z0-9-], ≤ 40).
    #[arg(long)]
    run: Option<String>,
    /// Run directory holding scenario.toml and plan.bin.
    #[arg(long)]
    dir: Option<PathBuf>,
    /// A drone that does not answer a tick within this is declared lost, ms; default
    /// the scenario's simulation.answer_timeout_ms.
    #[arg(long)]
    answer_timeout_ms: Option<u64>,
    /// Longest wait for every drone to report ready, ms.
    #[arg(long, default_value_t = 60_000)]
    startup_timeout_ms: u64,
    /// Plumbing: plan the scenario CONFIG, write the run directory --dir, and exit.
    #[arg(long, value_name = "CONFIG", conflicts_with_all = ["run", "cleanup"])]
    prepare: Option<PathBuf>,
    /// With --prepare: replace the scenario's drones by a generated formation of N.
    #[arg(long, requires = "prepare")]
    drones: Option<usize>,
    /// This run spans the hosts of RUN_DIR/hosts.toml: fly host 0's drones here and
    /// the others' through their agents (`swarmshow host-agent`; feature multi-host).
    #[arg(long)]
    hosts: bool,
    /// Plumbing: remove the shared-memory resources of run --run, and exit.
    #[arg(long, requires = "run")]
    cleanup: bool,
}

fn run(args: Args) -> Result<()> {
    if let Some(config) = &args.prepare {
        let Some(dir) = &args.dir else {
            bail!("--prepare needs --dir RUN_DIR")
        };
        let mut scenario = Scenario::load(config)?;
        if let Some(n) = args.drones {
            scenario = launch::with_drones(&scenario, n)?;
        }
        launch::prepare_run_dir(&scenario, dir, false)
            .with_context(|| format!("preparing {} from {}", dir.display(), config.display()))?;
        println!("{}", scenario.n());
        return Ok(());
    }
    let Some(run_id) = args.run else {
        bail!("--run ID is required")
    };
    if args.cleanup {
        let r = launch::cleanup_run(&run_id)?;
        eprintln!(
            "run {run_id}: removed {} dead node(s) and {} file(s)",
            r.dead_nodes,
            r.files.len()
        );
        return Ok(());
    }
    // A killed launcher (or shell) must not leave the plant flying on its own.
    launch::terminate_with_parent();
    let Some(dir) = args.dir else {
        bail!("--dir RUN_DIR is required")
    };
    if args.hosts {
        // Host 0's iceoryx2 root, for the plant (no thread runs yet).
        swarmshow::bridge::adopt_host_root(&dir, 0)?;
    }
    let opts = PlantProcessOptions {
        run_id: run_id.clone(),
        dir: dir.clone(),
        answer_timeout: args.answer_timeout_ms.map(Duration::from_millis),
        startup_timeout: Duration::from_millis(args.startup_timeout_ms),
        progress: true,
        hosts: args.hosts,
    };
    let (summary, stats) = launch::run_plant_process(&opts)
        .with_context(|| format!("run {run_id} in {}", dir.display()))?;
    eprintln!(
        "run {run_id}: {} drones ready after {:.0} ms; {} ticks at {:.1} µs/tick; hash {}",
        stats.drones, stats.startup_ms, stats.ticks, stats.us_per_tick, summary.hash
    );
    Ok(())
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("swarmshow-plant: error: {e:#}");
            let code = e
                .downcast_ref::<LaunchError>()
                .map_or(1, LaunchError::exit_code);
            ExitCode::from(code)
        }
    }
}
