//! The progress bar on stderr, and planning a scenario's leader path with one. The
//! bar is the only user of the wall clock here (indicatif's elapsed time and ETA); it
//! never reaches the simulation.

use indicatif::{ProgressBar, ProgressStyle};

use swarmshow_core::planning::{Plan, PlanError};

use crate::config::Scenario;

/// A progress bar on stderr; indicatif draws nothing when stderr is not a terminal.
pub fn progress_bar(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    let style = ProgressStyle::with_template(
        "{msg:>8} [{bar:40}] {pos}/{len} ({percent}%, {elapsed} elapsed, eta {eta})",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar())
    .progress_chars("=> ");
    bar.set_style(style);
    bar.set_message(what.to_string());
    bar
}

/// Plan the leader's path of a scenario (with a progress bar when `progress`).
pub fn plan_scenario(scenario: &Scenario, progress: bool) -> Result<Plan, PlanError> {
    let bar = progress.then(|| progress_bar(0, "training"));
    let mut report = |done: u64, total: u64| {
        if let Some(b) = &bar {
            b.set_length(total);
            b.set_position(done);
        }
    };
    let plan = swarmshow_core::planning::make_plan(
        &scenario.leader,
        scenario.planner.as_ref(),
        &scenario.obstacles,
        &scenario.airspace,
        scenario.simulation.seed,
        &mut report,
    );
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    plan
}
