//! `swarmshow launch`: fly a scenario as one process per drone.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

use swarmshow::transport::Layout;

use super::shared::{FlightArgs, fly};

/// Fly a scenario as real processes: one clock/plant process and one process per
/// drone over iceoryx2 shared memory (or, with --layout, threads or one loop).
///
/// Exit status: 0 when the run completed and every lost drone was lost to a
/// scheduled fault; 3 when it completed but drones were lost to faults that were
/// not scheduled (a process killed from outside, a drone that stopped answering);
/// 1 when the run could not complete; 2 for bad input (nothing is flown); 130 when
/// interrupted (every child is stopped and the shared memory removed).
#[derive(clap::Args)]
pub struct LaunchArgs {
    #[command(flatten)]
    flight: FlightArgs,
    /// Where the drones run.
    #[arg(long, value_parser = super::shared::layout_parser(), default_value = "processes")]
    layout: Layout,
    /// Replace the scenario's drones by a generated grid formation of N drones
    /// (4-neighbour grid graph, front row pinned).
    #[arg(long)]
    drones: Option<usize>,
    /// Override simulation.answer_timeout_ms: a drone silent this long is lost.
    #[arg(long, value_name = "MS")]
    answer_timeout_ms: Option<u64>,
    /// Spread the drone processes over the hosts of this file (docs/multi-host.md),
    /// keeping graph neighbours together; Zenoh carries what crosses hosts. Every
    /// host is started on this machine, each in its own iceoryx2 domain; to span
    /// machines, start each host by hand (scripts/launch.sh --hosts). Needs a build
    /// with `--features multi-host`.
    #[arg(long, value_name = "HOSTS_TOML")]
    hosts: Option<PathBuf>,
}

/// Fly it and print the summary.
pub fn launch(args: LaunchArgs) -> Result<ExitCode> {
    let LaunchArgs {
        flight,
        layout,
        drones,
        answer_timeout_ms,
        hosts,
    } = args;
    fly(flight, layout, drones, answer_timeout_ms, hosts)
}
