//! `swarmshow run`: fly a scenario in this process (one loop, or threads).

use std::process::ExitCode;

use anyhow::Result;

use swarmshow::transport::Layout;

use super::shared::{FlightArgs, fly};

/// Fly a scenario and write its run directory: in this process by default (one
/// loop, or threads); `--layout processes` is `swarmshow launch`.
#[derive(clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    flight: FlightArgs,
    /// Where the drones run.
    #[arg(long, value_parser = super::shared::layout_parser(), default_value = "sequential")]
    layout: Layout,
}

/// Fly it and print the summary.
pub fn run(args: RunArgs) -> Result<ExitCode> {
    fly(args.flight, args.layout, None, None, None)
}
