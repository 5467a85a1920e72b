//! `swarmshow hosts`: where the drones of a multi-host run directory fly.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

use super::shared::load;

/// Where the drones of a multi-host run directory fly (its hosts.toml and scenario):
/// each host's drones and the graph edges the split cuts; with --host, only that
/// host's drone ids, one line (for scripts/launch.sh).
#[derive(clap::Args)]
pub struct HostsArgs {
    /// Run directory holding scenario.toml and hosts.toml.
    run_dir: PathBuf,
    /// Print only this host's drone ids, space-separated.
    #[arg(long)]
    host: Option<usize>,
}

/// Print the listing.
pub fn hosts(args: HostsArgs) -> Result<ExitCode> {
    let HostsArgs { run_dir, host } = args;
    let scenario = load(&run_dir.join("scenario.toml"))?;
    let topology = swarmshow::transport::iox::Topology::of(&scenario.graph());
    let run = swarmshow::bridge::HostsRun::load(&run_dir, &topology)?;
    print!("{}", run.listing(&topology, host)?);
    Ok(ExitCode::SUCCESS)
}
