//! `swarmshow replay RUN_DIR`: fly a recorded run again, with every loss it suffered
//! outside its fault schedule (a process killed or stopped from outside, an answer
//! timeout) as a scheduled crash at the tick it was noticed (`losses.toml`), and compare
//! the state hash with the recorded one: record == replay, in any layout.

use crate::files::PlanFile;
use std::path::{Path, PathBuf};

use super::{LaunchOptions, LaunchReport, Result, invalid, launch, read_summary};
use crate::config::Scenario;
use crate::run::{Losses, RunDir};
use swarmshow_core::faults::Fault;
use swarmshow_core::planning::Plan;
use swarmshow_transport::Layout;

/// What `swarmshow replay` is asked to do.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    /// The recorded run.
    pub run_dir: PathBuf,
    /// The layout of the replay (any: the recorded hash holds in every layout).
    pub layout: Layout,
    /// Where the replay goes; default `<RUN_DIR>-replay-<layout>` ([`default_out`]).
    pub out: Option<PathBuf>,
    /// Where `swarmshow-plant` and `swarmshow-drone` are (processes layout).
    pub bin_dir: Option<PathBuf>,
    /// Run id of a process replay; default a fresh one.
    pub run_id: Option<String>,
    /// Echo the processes' stderr.
    pub echo_stderr: bool,
    /// Progress bars.
    pub progress: bool,
}

impl ReplayOptions {
    /// Replay `run_dir` sequentially into `<RUN_DIR>-replay-sequential`.
    pub fn new(run_dir: &Path) -> Self {
        Self {
            run_dir: run_dir.to_path_buf(),
            layout: Layout::Sequential,
            out: None,
            bin_dir: None,
            run_id: None,
            echo_stderr: true,
            progress: false,
        }
    }
}

/// Where a replay goes by default: `<RUN_DIR>-replay-<layout>`, beside the run (never
/// inside it).
pub fn default_out(run_dir: &Path, layout: Layout) -> PathBuf {
    let dir = match run_dir.file_name() {
        Some(_) => run_dir.to_path_buf(),
        // `.` or `..`: name the directory itself.
        None => run_dir
            .canonicalize()
            .unwrap_or_else(|_| run_dir.to_path_buf()),
    };
    let name = dir
        .file_name()
        .map_or("run".into(), |n| n.to_string_lossy().into_owned());
    dir.with_file_name(format!("{name}-replay-{}", layout.name()))
}

/// The outcome of a replay.
#[derive(Debug, Clone)]
pub struct ReplayReport {
    /// The recorded run's state hash (its `summary.json`).
    pub recorded_hash: String,
    /// The losses flown as scheduled crashes.
    pub losses: Vec<Fault>,
    /// The replay itself.
    pub replay: LaunchReport,
}

impl ReplayReport {
    /// Whether the replay flew the recorded flight.
    pub fn same(&self) -> bool {
        self.replay.summary.hash == self.recorded_hash
    }
}

/// Refuse a recorded run whose `log.bin` is damaged, belongs to another run (its header
/// does not match the directory's scenario, plan and show) or ends with another hash
/// than `summary.json`'s: what would be replayed is not what was recorded.
fn check_log(recorded: &RunDir, summary_hash: &str) -> Result<()> {
    let bad = |e: crate::log::LogError| invalid("RUN_DIR", e.to_string());
    let (_, hash) = crate::log::LogReader::open_run(&recorded.dir)
        .and_then(crate::log::LogReader::verify)
        .map_err(bad)?;
    let logged = crate::log::StateHash::hex(hash);
    if logged != summary_hash {
        return Err(invalid(
            "RUN_DIR",
            format!(
                "{}: its end record holds the state hash {logged}, {} says {summary_hash}: \
                 the log and the summary are of different runs",
                recorded.log().display(),
                recorded.summary().display()
            ),
        ));
    }
    Ok(())
}

/// Fly `opts.run_dir` again with its unscheduled losses as scheduled crashes.
pub fn replay(opts: &ReplayOptions) -> Result<ReplayReport> {
    let recorded = RunDir {
        dir: opts.run_dir.clone(),
    };
    if !recorded.dir.is_dir() {
        return Err(invalid(
            "RUN_DIR",
            format!("{} is not a run directory", recorded.dir.display()),
        ));
    }
    let summary = read_summary(&recorded.summary()).map_err(|e| {
        invalid(
            "RUN_DIR",
            format!("{e} (a run that did not complete has no state hash to replay)"),
        )
    })?;
    let losses = Losses::load(&recorded.losses())?;
    let scenario = Scenario::load(&recorded.scenario())?;
    // The show a show run flew is in its run directory, not beside its scenario. A
    // show.bin that does not read is a damaged file of the run: bad input.
    let show = recorded
        .show_of(&scenario)
        .map_err(|e| invalid("RUN_DIR", e.to_string()))?;
    let n = scenario.n();
    if let Some(f) = losses
        .faults
        .iter()
        .find(|f| f.drone().is_none_or(|d| d >= n))
    {
        return Err(invalid(
            "losses.toml",
            format!("{}: the run has drones 0..{n}", f.describe()),
        ));
    }
    let scenario = scenario
        .edited(|s| {
            s.show_flight = show;
            s.faults.extend(losses.faults.iter().cloned());
        })
        .map_err(|e| invalid("losses.toml", e.to_string()))?;
    // A plan.bin that is missing, unreadable or damaged is a fault of the run
    // directory: bad input.
    let plan = Plan::load(recorded.plan()).map_err(|e| invalid("RUN_DIR", e.to_string()))?;
    check_log(&recorded, &summary.hash)?;
    let out = opts
        .out
        .clone()
        .unwrap_or_else(|| default_out(&recorded.dir, opts.layout));
    // The replay never writes into the run it replays: a replay that diverged must not
    // erase the evidence.
    crate::files::refuse_output_dir_over_inputs(&out, &[], &[&recorded.dir])
        .map_err(|e| invalid("--out", e.to_string()))?;
    let mut o = LaunchOptions::new(scenario);
    o.layout = opts.layout;
    o.plan = Some(plan);
    o.out = Some(out);
    o.bin_dir = opts.bin_dir.clone();
    o.run_id = opts.run_id.clone();
    o.echo_stderr = opts.echo_stderr;
    o.progress = opts.progress;
    let replay = launch(&o)?;
    Ok(ReplayReport {
        recorded_hash: summary.hash,
        losses: losses.faults,
        replay,
    })
}
