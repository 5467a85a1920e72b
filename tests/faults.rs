//! Contract: a scheduled fault is an input. A faulted flight is as reproducible as a
//! clean one (same hash in the sequential and threads layouts; the process layout is
//! checked in tests/processes.rs), lost drones are declared at their scheduled tick,
//! the swarm stays safe under 30 % packet loss, and the loss of the only pinned drone
//! is reported and behaves as config/faults/crash_pinned.toml documents.

mod common;
mod flying;

use common::TempDir;
use std::path::Path;

use swarmshow::analysis::Summary;
use swarmshow::config::{Scenario, ValidScenario};
use swarmshow::faults::Fault;
use swarmshow::log::{EventKind, RunLog};

use flying::{Threads, agrees_with, plan, sequential};

fn scenario(rel: &str) -> ValidScenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)).expect("valid scenario")
}

/// `s` logged at every tick flies the same in the threads layout as sequentially
/// (frame by frame), each run planning its own path; returns the sequential summary.
fn same_in_both_layouts(s: ValidScenario, name: &str) -> Summary {
    let s = s.edited(|s| s.simulation.log_every = 1).expect("valid");
    let (a, b) = (
        TempDir::new(&format!("{name}-seq")),
        TempDir::new(&format!("{name}-thr")),
    );
    let seq = sequential(&s, None, &a.0);
    let what = format!("{name}: sequential vs threads");
    agrees_with::<Threads>(&what, &s, &plan(&s), (&a.0, &seq), &b.0, "");
    seq
}

fn shortened(s: ValidScenario, seconds: f64) -> ValidScenario {
    s.edited(|s| s.simulation.duration_s = Some(seconds))
        .expect("a shorter flight is valid")
}

#[test]
fn crash_is_declared_at_its_tick_in_every_layout() {
    let s = shortened(scenario("config/faults/crash_pinned.toml"), 10.0);
    let summary = same_in_both_layouts(s, "crash");
    assert_eq!(summary.lost_drones, vec![0]);
    let lost: Vec<_> = summary
        .events
        .iter()
        .filter(|e| e.kind == EventKind::DroneLost)
        .collect();
    assert_eq!(lost.len(), 1);
    assert_eq!(lost[0].tick, 4000);
    assert_eq!(lost[0].drone, Some(0));
}

#[test]
fn link_drop_delay_and_packet_loss_are_layout_independent() {
    for (file, name) in [
        ("config/faults/dropped_link.toml", "drop"),
        ("config/faults/delayed_link.toml", "delay"),
        ("config/faults/packet_loss_30.toml", "loss"),
    ] {
        let s = shortened(scenario(file), 8.0);
        let summary = same_in_both_layouts(s.clone(), name);
        assert!(summary.lost_drones.is_empty(), "{name}");
        // The fault really changed the flight: the clean scenario flies differently.
        let clean = s.edited(|c| c.faults.clear()).expect("valid");
        let dir = TempDir::new(&format!("{name}-clean"));
        assert_ne!(
            sequential(&clean, None, &dir.0).hash,
            summary.hash,
            "{name} had no effect"
        );
    }
}

#[test]
fn freeze_is_declared_lost_and_the_run_completes() {
    let s = shortened(scenario("config/faults/freeze.toml"), 12.0);
    let summary = same_in_both_layouts(s, "freeze");
    assert_eq!(summary.lost_drones, vec![2]);
    assert_eq!(summary.rs_violations, 0, "{summary}");
    assert!(
        summary
            .events
            .iter()
            .any(|e| e.kind == EventKind::DroneLost && e.tick == 5000)
    );
}

#[test]
fn thirty_percent_packet_loss_keeps_sixteen_drones_in_formation() {
    let base = scenario("config/paper.toml");
    // An open field: the generated 7.5 m wide grid would otherwise fly through the
    // paper's obstacles, which is not what this test is about.
    let s = base
        .with_generated_swarm(16)
        .expect("16 drones fit")
        .edited(|s| {
            s.obstacles.clear();
            s.simulation.duration_s = Some(20.0);
        })
        .expect("valid");
    let dir_clean = TempDir::new("loss16-clean");
    let clean = sequential(&s, None, &dir_clean.0);
    let s = s
        .edited(|s| {
            s.faults = vec![Fault::PacketLoss {
                p: 0.3,
                from: None,
                to: None,
                both: false,
                ticks: None,
            }]
        })
        .expect("valid");
    let dir = TempDir::new("loss16");
    let lossy = sequential(&s, None, &dir.0);
    assert_ne!(clean.hash, lossy.hash);
    assert_eq!(lossy.rs_violations, 0, "{lossy}");
    // Bound: measured RMS with 30 % loss stays within 10 % of the clean flight (plus
    // 1 cm); `hold` replaces a lost share by the previous one, 2 ms older.
    assert!(
        lossy.rms_formation_error_m < 1.1 * clean.rms_formation_error_m + 0.01,
        "lossy {} m vs clean {} m",
        lossy.rms_formation_error_m,
        clean.rms_formation_error_m
    );
}

#[test]
fn losing_the_only_pinned_drone_is_reported_and_the_rest_coast_together() {
    let s = scenario("config/faults/crash_pinned.toml");
    let dir = TempDir::new("pinned");
    let summary = sequential(&s, None, &dir.0);
    assert_eq!(summary.lost_drones, vec![0]);
    let first = summary.connectivity.first().expect("initial point");
    let last = summary.connectivity.last().expect("after the loss");
    assert!(first.lambda_min > 0.0 && first.unpinned.is_empty());
    assert!(
        last.lambda_min.abs() < 1e-9,
        "pinning lost: λ_min = {}",
        last.lambda_min
    );
    assert_eq!(last.unpinned, vec![1, 2]);
    assert!(
        summary
            .events
            .iter()
            .any(|e| e.kind == EventKind::GraphChange)
    );
    // As documented: 1 and 2 keep their relative formation but drift from the show.
    let log = RunLog::read(&dir.0.join("log.bin")).expect("log");
    let end = log.frames.last().expect("frames");
    let p = |i: usize| nalgebra::Vector3::new(end.states[i][0], end.states[i][1], end.states[i][2]);
    let off = |i: usize| nalgebra::Vector3::from(s.drones[i].offset);
    // Relative slot error between 1 and 2: (P1 − P2) − (Δ2 − Δ1).
    let relative = ((p(1) - p(2)) - (off(2) - off(1))).norm();
    assert!(relative < 0.3, "relative formation error {relative} m");
    assert!(summary.final_formation_error_m > 1.0, "{summary}");
}

#[test]
fn a_bad_fault_on_the_command_line_is_refused_before_flying() {
    let paper = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/paper.toml");
    let dir = TempDir::new("bad-fault");
    for (fault, field) in [
        ("crash:drone=9,tick=10", "faults[0].drone"),
        ("crash:drone=1,tick=99999999", "faults[0].tick"),
        ("packet_loss:p=1.5", "faults[0].p"),
        ("link_drop:from=0,to=0,ticks=1..2", "faults[0].from"),
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_swarmshow"))
            .args(["run", paper.to_str().expect("utf-8 path"), "--out"])
            .arg(&dir.0)
            .args(["--fault", fault])
            .output()
            .expect("swarmshow runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{fault}: {stderr}");
        assert!(
            stderr.contains(field),
            "{fault}: message does not name {field}: {stderr}"
        );
        assert!(
            !dir.0.join("log.bin").exists(),
            "{fault}: a log was written"
        );
    }
}
