//! `swarmshow replay`: fly a recorded run again and compare the state hash.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};

use swarmshow::transport::Layout;

/// Fly a recorded run again: its scenario, plan and show, with every drone it lost to
/// something outside its fault schedule (losses.toml: a process killed or stopped
/// from outside, an answer timeout) as a scheduled crash at that tick, and compare
/// the state hash with the recorded one.
///
/// Exit status: 0 when the replay gives the recorded hash; 1 when it differs or the
/// replay cannot fly; 2 for a directory that is not a completed run.
#[derive(clap::Args)]
pub struct ReplayArgs {
    /// Run directory of a completed run (with summary.json).
    run_dir: PathBuf,
    /// Where the replay's drones run.
    #[arg(long, value_parser = super::shared::layout_parser(), default_value = "sequential")]
    layout: Layout,
    /// Run directory of the replay, outside RUN_DIR; default RUN_DIR-replay-<layout>
    /// beside it.
    #[arg(short, long)]
    out: Option<PathBuf>,
}

/// Fly the run again and say whether the hash is the recorded one.
pub fn replay(args: ReplayArgs) -> Result<ExitCode> {
    let ReplayArgs {
        run_dir,
        layout,
        out,
    } = args;
    let mut opts = swarmshow::launch::replay::ReplayOptions::new(&run_dir);
    opts.layout = layout;
    opts.out = out;
    opts.progress = true;
    let r = swarmshow::launch::replay::replay(&opts)
        .with_context(|| format!("replaying {}", run_dir.display()))?;
    println!("{}", r.replay.summary);
    println!("replay directory  {}", r.replay.dir.display());
    let losses: Vec<String> = r.losses.iter().map(|f| f.describe()).collect();
    println!(
        "replayed losses   {}",
        if losses.is_empty() {
            "none".to_string()
        } else {
            losses.join("; ")
        }
    );
    println!("recorded hash     {}", r.recorded_hash);
    println!("replayed hash     {}", r.replay.summary.hash);
    if r.same() {
        println!("record == replay  yes");
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "swarmshow: the replay diverged: recorded hash {}, replayed {} (layout {})",
            r.recorded_hash,
            r.replay.summary.hash,
            layout.name()
        );
        Ok(ExitCode::from(1))
    }
}
