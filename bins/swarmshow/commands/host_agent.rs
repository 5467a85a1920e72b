//! `swarmshow host-agent`: one host's part of a multi-host run.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

/// One host's agent of a multi-host run (docs/multi-host.md): starts the host's
/// drone processes, plays the plant for them in the host's own iceoryx2 domain, and
/// bridges them to host 0 over Zenoh. `swarmshow launch --hosts` starts it; on a
/// real cluster run it on each host but host 0 (scripts/launch.sh --hosts).
///
/// Exit status: 0 when host 0 stopped the run; 3 when host 0 went away; 2 for bad
/// input; 1 otherwise.
#[derive(clap::Args)]
pub struct HostAgentArgs {
    /// Run id, the same on every host.
    #[arg(long)]
    run: String,
    /// This host's index in RUN_DIR/hosts.toml (1 or more).
    #[arg(long)]
    host: usize,
    /// The run directory (copied from host 0: scenario.toml, plan.bin, hosts.toml).
    #[arg(long)]
    dir: PathBuf,
    /// Longest wait for the drones and for host 0's first frames, ms.
    #[arg(long, default_value_t = 60_000)]
    startup_timeout_ms: u64,
}

/// Run this host's part until host 0 stops the run or goes away.
#[cfg(feature = "multi-host")]
pub fn host_agent(args: HostAgentArgs) -> Result<ExitCode> {
    use swarmshow::launch::agent::{HostAgentOptions, run_host_agent};
    let HostAgentArgs {
        run,
        host,
        dir,
        startup_timeout_ms,
    } = args;
    // A killed launcher must not leave the agent (and so its drones) running.
    swarmshow::launch::terminate_with_parent();
    // This host's iceoryx2 root, for the agent and its drones (no thread runs yet).
    swarmshow::bridge::adopt_host_root(&dir, host)?;
    let opts = HostAgentOptions {
        run_id: run.clone(),
        host,
        dir,
        startup_timeout: std::time::Duration::from_millis(startup_timeout_ms),
        bin_dir: None,
        echo_stderr: true,
    };
    match run_host_agent(&opts) {
        Ok(report) => {
            eprintln!(
                "host {host} of run {run}: {} ticks; {} drone process(es) stopped",
                report.ticks,
                report.processes.len()
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            // The agent's own status, not `exit::exit_code`: it keeps the 3 of a host 0
            // that went away, which the launcher reads.
            eprintln!("swarmshow host-agent: error: host {host} of run {run}: {e}");
            Ok(ExitCode::from(e.exit_code()))
        }
    }
}

/// `swarmshow host-agent` in a build without the feature.
#[cfg(not(feature = "multi-host"))]
pub fn host_agent(_: HostAgentArgs) -> Result<ExitCode> {
    Err(swarmshow::launch::multi_host_not_built("host-agent").into())
}
