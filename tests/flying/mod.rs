//! Flying helpers shared by the tests: one scenario along one plan in any backend of the
//! lockstep contract ([`Backend`], one factory per backend), and "fly, then compare with
//! the sequential flight" written once: the flights are compared frame by frame, the
//! first tick where they differ is named, and each backend's own end-of-run checks
//! (process exits, nothing left in /dev/shm or the iceoryx2 root) run on every flight.
#![allow(dead_code)]

mod backend;

use std::path::Path;

pub use backend::*;

use swarmshow::analysis::Summary;
use swarmshow::config::ValidScenario;
use swarmshow::launch::LaunchReport;
use swarmshow::log::{LogFrame, RunLog, first_difference};
use swarmshow::planning::Plan;

/// The leader's plan of `s`, made once so that every flight of a comparison flies it.
pub fn plan(s: &ValidScenario) -> Plan {
    swarmshow::run::plan_scenario(s, false).expect("plan")
}

/// Fly `s` along `plan` in backend `B` into `dir` (run id `run` for the process
/// backends); the flight must complete and pass `B`'s own end-of-run checks.
pub fn fly<B: Backend>(s: &ValidScenario, plan: &Plan, dir: &Path, run: &str) -> LaunchReport {
    let flight = Flight {
        scenario: s,
        plan,
        dir,
        run,
    };
    let report = B::fly(&flight).unwrap_or_else(|e| {
        panic!(
            "{} flight of run {run:?} into {} failed: {e}",
            B::NAME,
            dir.display()
        )
    });
    B::check(&flight, &report);
    report
}

/// The reference flight of `s` along `plan` (planned here when `None`) into `dir`: the
/// sequential loop ([`fly`] in [`Sequential`], which has no run id).
pub fn sequential(s: &ValidScenario, plan: Option<&Plan>, dir: &Path) -> Summary {
    match plan {
        Some(p) => fly::<Sequential>(s, p, dir, "").summary,
        None => fly::<Sequential>(s, &self::plan(s), dir, "").summary,
    }
}

/// The log of the run in `dir`.
pub fn log(dir: &Path) -> RunLog {
    RunLog::read(&dir.join("log.bin"))
        .unwrap_or_else(|e| panic!("{}: log does not read back: {e}", dir.display()))
}

/// The frame of tick `k` in a log written with `log_every = 1`.
pub fn at(log: &RunLog, k: u64) -> &LogFrame {
    let f = &log.frames[k as usize];
    assert_eq!(f.tick, k, "the log must hold every tick");
    f
}

/// Two runs (a run directory and its summary each) are the same flight: the same
/// recorded frames (states and commands), hash, ticks, losses and events. On a
/// mismatch, name the first differing tick and drone.
pub fn assert_same_flight(what: &str, a: (&Path, &Summary), b: (&Path, &Summary)) {
    let (la, lb) = (log(a.0), log(b.0));
    if let Some((tick, drone)) = first_difference(&la, &lb) {
        panic!(
            "{what}: the runs differ first at tick {tick}, drone {drone} (hash {} vs {})",
            a.1.hash, b.1.hash
        );
    }
    assert_eq!(
        la.hash, lb.hash,
        "{what}: the logs' hashes, though their frames agree"
    );
    assert_eq!(
        a.1.hash, b.1.hash,
        "{what}, though the recorded frames agree"
    );
    assert_eq!(a.1.ticks, b.1.ticks, "{what}");
    assert_eq!(a.1.lost_drones, b.1.lost_drones, "{what}");
    assert_eq!(a.1.events, b.1.events, "{what}");
}

/// Fly `s` along `plan` in backend `B` into `dir` ([`fly`]) and check it is the flight
/// of `reference` (a run directory and its summary); returns `B`'s report.
pub fn agrees_with<B: Backend>(
    what: &str,
    s: &ValidScenario,
    plan: &Plan,
    reference: (&Path, &Summary),
    dir: &Path,
    run: &str,
) -> LaunchReport {
    let flown = fly::<B>(s, plan, dir, run);
    assert_same_flight(what, reference, (dir, &flown.summary));
    flown
}

/// A flight in a backend and the sequential flight it was compared with.
pub struct Compared {
    /// The backend's flight, in `<base>/<B::NAME>`.
    pub flown: LaunchReport,
    /// The reference, in `<base>/reference`.
    pub reference: LaunchReport,
}

/// Fly `s` sequentially into `base/reference` and in backend `B` into `base/<B::NAME>`
/// (run id `run`), each flight planning its own path (the planner is part of what must
/// agree); they must be the same flight ([`assert_same_flight`]) and `B`'s flight must
/// pass its end-of-run checks.
pub fn same_as_sequential<B: Backend>(s: &ValidScenario, base: &Path, run: &str) -> Compared {
    let (a, b) = (base.join("reference"), base.join(B::NAME));
    let reference = fly::<Sequential>(s, &plan(s), &a, run);
    let flown = agrees_with::<B>(
        &format!("sequential vs {}", B::NAME),
        s,
        &plan(s),
        (&a, &reference.summary),
        &b,
        run,
    );
    Compared { flown, reference }
}

/// Fly `s` sequential, parallel and threads into `base/<backend>`; all three must be the
/// same flight. Returns the sequential summary (its run is `base/sequential`).
pub fn in_process_layouts_agree(s: &ValidScenario, plan: &Plan, base: &Path) -> Summary {
    let seq_dir = base.join(Sequential::NAME);
    let seq = fly::<Sequential>(s, plan, &seq_dir, "").summary;
    let reference = (seq_dir.as_path(), &seq);
    agrees_with::<Parallel>(
        "sequential vs parallel",
        s,
        plan,
        reference,
        &base.join(Parallel::NAME),
        "",
    );
    agrees_with::<Threads>(
        "sequential vs threads",
        s,
        plan,
        reference,
        &base.join(Threads::NAME),
        "",
    );
    seq
}
