//! `swarmshow clean`: remove what killed runs left in shared memory.

use std::process::ExitCode;

use anyhow::{Context, Result};

use swarmshow::launch::clean::{RunLeftovers, clean as find_and_clean};

/// List the shared-memory segments (/dev/shm) and iceoryx2 files (its root,
/// SWARMSHOW_IOX_ROOT or /tmp/iceoryx2) that runs left behind, by run id, with
/// their processes and whether those are alive, and remove those of dead runs. A
/// run with a live process (an iceoryx2 node, a process started with `--run ID`,
/// its launcher) is listed and never touched.
///
/// Exit status: 0 when every dead run's files are gone (or with --dry-run); 1
/// when a file cannot be listed or removed; 2 for a bad --run.
#[derive(clap::Args)]
pub struct CleanArgs {
    /// Only list what would be removed.
    #[arg(long)]
    dry_run: bool,
    /// Only this run id.
    #[arg(long, value_name = "ID")]
    run: Option<String>,
}

/// Find, print, remove.
pub fn clean(args: CleanArgs) -> Result<ExitCode> {
    let runs = find_and_clean(None, args.run.as_deref(), args.dry_run)
        .context("looking for what runs left in shared memory")?;
    if runs.is_empty() {
        println!("nothing left by any run");
    }
    for run in &runs {
        println!("{}", describe(run, args.dry_run));
    }
    Ok(ExitCode::SUCCESS)
}

/// `run R: 3 segments and 9 files; nodes plant (pid 12, dead), …; removed`.
fn describe(run: &RunLeftovers, dry_run: bool) -> String {
    let segments = run.segments();
    let mut s = format!(
        "run {}: {segments} shared-memory segment(s) and {} iceoryx2 file(s)",
        run.run_id,
        run.files.len() - segments
    );
    if !run.nodes.is_empty() {
        const SHOWN: usize = 4;
        let mut nodes: Vec<String> = run
            .nodes
            .iter()
            .take(SHOWN)
            .map(|n| {
                let name = if n.name.is_empty() {
                    "unnamed"
                } else {
                    &n.name
                };
                let pid = n.pid.map_or(String::new(), |p| format!("pid {p}, "));
                format!("{name} ({pid}{})", if n.alive { "alive" } else { "dead" })
            })
            .collect();
        if run.nodes.len() > SHOWN {
            nodes.push(format!("and {} more", run.nodes.len() - SHOWN));
        }
        s.push_str(&format!("; nodes {}", nodes.join(", ")));
    }
    if run.live() {
        let pids: Vec<String> = run.live_pids.iter().map(|p| p.to_string()).collect();
        s.push_str(&format!(
            "; live (pids {}): kept",
            if pids.is_empty() {
                "unknown".to_string()
            } else {
                pids.join(", ")
            }
        ));
    } else if dry_run {
        s.push_str("; dead: would be removed");
    } else {
        s.push_str(&format!("; dead: removed {} file(s)", run.removed.len()));
    }
    s
}
