//! Faults injected from outside into real process runs (issue 5, docs/design.md §6–§7): real
//! `swarmshow-plant` and `swarmshow-drone` processes over real iceoryx2 shared memory,
//! hit with real signals.
//!
//! - `kill -9` of a randomly chosen drone at a random moment, several runs of the real
//!   `swarmshow launch` CLI: each run completes (exit 3: an unscheduled loss), the
//!   summary and the log record the loss, the others keep R_s, the log reads back
//!   whole, and nothing is left in shared memory. The seed is printed and can be set
//!   with `SWARMSHOW_FAULT_SEED` to replay a failure.
//! - SIGSTOP of a drone: declared lost after `answer_timeout`, the run completes, the
//!   stopped process is killed and reaped by the launcher.
//! - SIGINT to the real `swarmshow launch` process: exit 130, no process and nothing in
//!   shared memory left.
//!
//! Every test has its own run id and a watchdog that kills its processes and fails
//! instead of hanging.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use swarmshow::analysis::Summary;
use swarmshow::launch::{LaunchOptions, launch, read_summary};
use swarmshow::log::{EventKind, RunLog};

use common::cli::{Cli, RunGuard};
use common::*;
use swarmshow::rng::SplitMix64;

/// Ticks of each faulted run: long enough to hit mid-flight, short enough to stay fast.
const TICKS: u64 = 3000;

/// A uniform draw in `lo..hi` from the project's small seeded generator, so a failing
/// draw can be replayed.
fn range(rng: &mut SplitMix64, lo: u64, hi: u64) -> u64 {
    lo + rng.next_u64() % (hi - lo)
}

/// The seed of the victims and kill moments: `SWARMSHOW_FAULT_SEED` when set (to
/// replay a failure, or to explore others), else a fixed one, so that every run of the
/// suite draws the same victims and moments (never the wall clock).
fn seed() -> u64 {
    const DEFAULT_SEED: u64 = 0x5eed_0005;
    match std::env::var("SWARMSHOW_FAULT_SEED") {
        Ok(s) => s
            .parse()
            .unwrap_or_else(|_| panic!("SWARMSHOW_FAULT_SEED={s:?} is not a u64")),
        Err(_) => DEFAULT_SEED,
    }
}

/// `swarmshow replay DIR --layout LAYOUT`: the recorded run flown again with its
/// unscheduled losses scheduled; returns the replay's summary after checking that the
/// CLI says record == replay.
fn replay(dir: &Path, layout: &str) -> Summary {
    // Beside the run: a replay never writes into the run it replays.
    let name = dir
        .file_name()
        .expect("a run directory name")
        .to_string_lossy();
    let out = dir.with_file_name(format!("{name}-replay-{layout}"));
    let o = Command::new(swarmshow_exe())
        .arg("replay")
        .arg(dir)
        .args(["--layout", layout, "--out"])
        .arg(&out)
        .stdin(Stdio::null())
        .output()
        .expect("run swarmshow replay");
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "replay of {}: {text}\n{}",
        dir.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(text.contains("record == replay  yes"), "{text}");
    read_summary(&out.join("summary.json")).expect("the replay's summary")
}

/// `swarmshow launch CONFIG --out OUT ARGS...` ([`Cli::start`]).
fn launch_cli(test_run: &str, config: &Path, out: &Path, args: &[&str]) -> Cli {
    let config = config.to_string_lossy();
    let out = out.to_string_lossy();
    let mut all = vec!["launch", &*config, "--out", &*out];
    all.extend_from_slice(args);
    Cli::start(test_run, &all, &[])
}

/// Wait until the run's partial log holds at least `bytes`; `false` if the log was
/// completed (renamed) first.
fn wait_for_log(dir: &Path, bytes: u64, quiet: Duration) -> bool {
    let bound = bound(quiet);
    let partial = dir.join("log.bin.partial");
    let started = Instant::now();
    loop {
        if std::fs::metadata(&partial).is_ok_and(|m| m.len() >= bytes) {
            return true;
        }
        if dir.join("log.bin").exists() {
            return false;
        }
        assert!(
            started.elapsed() < bound,
            "the run's log did not reach {bytes} bytes within {bound:?}"
        );
        std::thread::sleep(Duration::from_micros(200));
    }
}

/// The partial log's size now (0 when gone).
fn log_len(dir: &Path) -> u64 {
    std::fs::metadata(dir.join("log.bin.partial")).map_or(0, |m| m.len())
}

/// The log reads back whole and agrees with the summary.
fn assert_log_whole(dir: &Path, summary: &Summary) -> RunLog {
    let log = RunLog::read(&dir.join("log.bin"))
        .unwrap_or_else(|e| panic!("the log of {} does not read back: {e}", dir.display()));
    assert_eq!(log.ticks, summary.ticks, "log ticks vs summary ticks");
    assert_eq!(
        format!("{:016x}", log.hash),
        summary.hash,
        "log hash vs summary hash"
    );
    log
}

/// The one `drone_lost` event of `drone` in the summary (and the same in the log).
fn lost_tick(summary: &Summary, log: &RunLog, drone: u32) -> u64 {
    let lost: Vec<_> = summary
        .events
        .iter()
        .filter(|e| e.kind == EventKind::DroneLost)
        .collect();
    assert_eq!(lost.len(), 1, "one drone_lost event: {:?}", summary.events);
    assert_eq!(lost[0].drone, Some(drone), "{:?}", lost[0]);
    assert!(
        log.events
            .iter()
            .any(|e| e.kind == EventKind::DroneLost && e.drone == Some(drone)),
        "the log records the loss too: {:?}",
        log.events
    );
    lost[0].tick
}

#[test]
fn kill_9_of_a_random_drone_at_a_random_moment() {
    let run = run_id("kill9");
    let base = scratch(&run);
    let run2 = run.clone();
    watchdog(&run, Duration::from_secs(300), move || {
        let seed = seed();
        println!("kill -9 test: seed {seed} (replay with SWARMSHOW_FAULT_SEED={seed})");
        let mut rng = SplitMix64(seed);
        let config = base.join("tiny.toml");
        std::fs::write(&config, tiny_toml(TICKS)).expect("write the scenario");
        let n = tiny(TICKS).n();

        // A clean run first: exit 0, and the log's bytes per tick, to aim the kill at
        // a tick of the flight.
        let clean_dir = base.join("clean");
        let mut cli = launch_cli(&run2, &config, &clean_dir, &[]);
        let mut guard = RunGuard(Some(cli.run_id()));
        let (status, _, err) = cli.wait(Duration::from_secs(120));
        assert_eq!(status.code(), Some(0), "clean run: {err:?}");
        let real = guard.0.take().expect("run id");
        assert_no_leftovers(&real);
        let clean = read_summary(&clean_dir.join("summary.json")).expect("summary");
        assert_eq!(clean.ticks, TICKS);
        assert!(clean.lost_drones.is_empty());
        let log_bytes = std::fs::metadata(clean_dir.join("log.bin"))
            .expect("log")
            .len();
        let per_tick = log_bytes as f64 / TICKS as f64;

        for k in 0..3 {
            let victim = range(&mut rng, 0, n as u64) as usize;
            let at_tick = range(&mut rng, 300, TICKS - 600);
            println!("run {k}: SIGKILL drone {victim} at about tick {at_tick}");
            let dir = base.join(format!("kill-{k}"));
            let mut cli = launch_cli(&run2, &config, &dir, &[]);
            let real = cli.run_id();
            let mut guard = RunGuard(Some(real.clone()));
            let mut pid = None;
            wait_until("the victim's process", Duration::from_secs(60), || {
                pid = drone_pid(&real, victim);
                pid.is_some()
            });
            let pid = pid.expect("found");
            let mid_flight = wait_for_log(
                &dir,
                (at_tick as f64 * per_tick) as u64,
                Duration::from_secs(120),
            );
            assert!(
                mid_flight,
                "seed {seed}: run {k} finished before the kill at tick {at_tick}"
            );
            // SAFETY: SIGKILL to a drone process of this test's run, found by its
            // unique run id and drone index.
            unsafe {
                libc::kill(pid, libc::SIGKILL);
            }
            let killed_at = (log_len(&dir) as f64 / per_tick) as u64;
            let (status, stdout, err) = cli.wait(Duration::from_secs(120));
            assert_eq!(
                status.code(),
                Some(3),
                "seed {seed}: run {k}: an unscheduled loss exits 3: {stdout}\n{err:?}"
            );
            assert!(
                err.iter()
                    .any(|l| l.contains(&format!("drones [{victim}] were lost"))),
                "the launcher names the lost drone: {err:?}"
            );
            let left = run_pids(&real);
            assert!(
                left.is_empty(),
                "processes of the run still alive: {left:?}"
            );
            assert!(!pid_exists(pid), "the killed drone {pid} was not reaped");
            assert_no_leftovers(&real);
            guard.0 = None;

            let summary = read_summary(&dir.join("summary.json")).expect("summary.json");
            assert_eq!(summary.ticks, TICKS, "the run completes");
            assert_eq!(summary.lost_drones, vec![victim as u32]);
            assert_eq!(
                summary.rs_violations, 0,
                "seed {seed}: run {k}: R_s violated, min separation {} m (drones {:?})",
                summary.min_separation_m, summary.min_separation_pair
            );
            let log = assert_log_whole(&dir, &summary);
            let lost = lost_tick(&summary, &log, victim as u32);
            println!(
                "run {k}: drone {victim} killed at about tick {killed_at} (aimed at \
                 {at_tick}), declared lost at tick {lost}; min separation {:.3} m",
                summary.min_separation_m
            );
            // The log lags the flight by at most a write buffer; the loss is declared
            // at the tick the dead drone failed to answer.
            assert!(
                lost + 50 >= at_tick && lost < TICKS,
                "seed {seed}: lost at tick {lost}, killed near {killed_at}"
            );
            // The loss is recorded as the input it was, and replaying the run with it
            // scheduled flies the same flight: record == replay.
            assert_eq!(summary.unscheduled_losses, vec![victim as u32]);
            let losses = swarmshow::run::Losses::load(&dir.join("losses.toml")).expect("losses");
            assert_eq!(
                losses.faults,
                vec![swarmshow::faults::Fault::Crash {
                    drone: victim,
                    tick: lost
                }]
            );
            let replayed = replay(&dir, "sequential");
            assert_eq!(replayed.hash, summary.hash, "seed {seed}: run {k}");
            assert_eq!(replayed.lost_drones, summary.lost_drones);
            assert!(
                replayed.unscheduled_losses.is_empty(),
                "the loss is scheduled now"
            );
        }
    });
}

#[test]
fn sigstop_of_a_drone_is_a_loss_after_the_answer_timeout() {
    let run = run_id("sigstop");
    let dir = scratch(&run).join("run");
    let run2 = run.clone();
    watchdog(&run, Duration::from_secs(180), move || {
        // Long enough that a drone merely slowed by a loaded machine is never taken for
        // the stopped one.
        let answer = Duration::from_millis(2000);
        let victim = 2usize;
        let stop_tick = 1000u64;
        let mut o = LaunchOptions::new(tiny(TICKS));
        o.run_id = Some(run2.clone());
        o.out = Some(dir.clone());
        o.bin_dir = Some(bin_dir());
        o.answer_timeout = Some(answer);
        o.timeout = Some(bound(Duration::from_secs(120)));
        let launcher = std::thread::spawn(move || launch(&o));
        let mut pid = None;
        wait_until("the victim's process", Duration::from_secs(60), || {
            pid = drone_pid(&run2, victim);
            pid.is_some()
        });
        let pid = pid.expect("found");
        // 4 drones, every tick logged: about 1600 bytes a tick.
        assert!(
            wait_for_log(&dir, stop_tick * 1600, Duration::from_secs(120)),
            "the run finished before the stop"
        );
        // SAFETY: SIGSTOP to a drone process of this test's run.
        unsafe {
            libc::kill(pid, libc::SIGSTOP);
        }
        let stopped = Instant::now();
        let report = launcher
            .join()
            .expect("launcher thread")
            .unwrap_or_else(|e| panic!("the run with a stopped drone failed: {e}"));
        let took = stopped.elapsed();
        assert!(report.leftovers.is_empty(), "{:?}", report.leftovers);
        assert_no_leftovers(&run2);
        let left = run_pids(&run2);
        assert!(
            left.is_empty(),
            "processes of the run still alive: {left:?}"
        );
        assert!(!pid_exists(pid), "the stopped drone {pid} outlived the run");
        let exit = report
            .processes
            .iter()
            .find(|p| p.name == format!("drone {victim}"))
            .expect("the victim's exit");
        assert_eq!(
            exit.signal,
            Some(libc::SIGKILL),
            "the launcher kills a stopped drone: {exit}"
        );
        let summary = &report.summary;
        assert_eq!(summary.ticks, TICKS);
        assert_eq!(summary.lost_drones, vec![victim as u32]);
        assert_eq!(summary.rs_violations, 0);
        let log = assert_log_whole(&dir, summary);
        let lost = lost_tick(summary, &log, victim as u32);
        // A timeout is a loss outside the schedule too: replayed on threads, the same.
        assert_eq!(summary.unscheduled_losses, vec![victim as u32]);
        assert_eq!(replay(&dir, "threads").hash, summary.hash);
        // Declared lost only once the answer timeout has run out.
        assert!(
            took >= answer,
            "declared lost and finished {took:?} after the stop"
        );
        println!(
            "SIGSTOP of drone {victim} near tick {stop_tick}: declared lost at tick {lost}, \
             answer timeout {answer:?}; stop to launcher return {took:?}; {exit}"
        );
    });
}

#[test]
fn sigint_to_the_swarmshow_cli_stops_everything() {
    let run = run_id("cliint");
    let base = scratch(&run);
    let run2 = run.clone();
    watchdog(&run, Duration::from_secs(120), move || {
        let config = base.join("long.toml");
        // Long enough to be interrupted in mid-flight; only the interrupted part flies.
        std::fs::write(&config, long_toml(2_000_000)).expect("write the scenario");
        let out: PathBuf = base.join("run");
        let mut cli = launch_cli(&run2, &config, &out, &[]);
        let real = cli.run_id();
        let _guard = RunGuard(Some(real.clone()));
        assert!(wait_for_log(&out, 100_000, Duration::from_secs(60)));
        let children = run_pids(&real);
        assert_eq!(children.len(), 5, "plant and 4 drones: {children:?}");
        // SAFETY: SIGINT to the swarmshow process this test started.
        unsafe {
            libc::kill(cli.pid(), libc::SIGINT);
        }
        let (status, _, err) = cli.wait(Duration::from_secs(30));
        assert_eq!(status.code(), Some(130), "swarmshow after SIGINT: {err:?}");
        assert!(err.iter().any(|l| l.contains("interrupted")), "{err:?}");
        let left = run_pids(&real);
        assert!(
            left.is_empty(),
            "processes of the run still alive: {left:?}"
        );
        for p in children {
            assert!(!pid_exists(p), "child {p} left behind");
        }
        assert_no_leftovers(&real);
        assert!(
            !out.join("summary.json").exists(),
            "an interrupted run writes no summary"
        );
    });
}
