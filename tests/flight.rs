//! Contract: the paper scenario flown with the `proposed` strategy keeps every
//! distance above R_s and returns the followers to their slots; a flight is a pure
//! function of its scenario and seed (run A == run B, sequential == threads, bit for
//! bit), and another seed gives another flight.

mod common;
mod flying;

use common::TempDir;
use std::path::Path;

use swarmshow::analysis::Summary;
use swarmshow::config::{Scenario, ValidScenario};
use swarmshow::log::RunLog;

use flying::{Threads, agrees_with, assert_same_flight, plan, sequential};

fn paper() -> ValidScenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/paper.toml");
    Scenario::load(&path).expect("config/paper.toml is valid")
}

#[test]
fn paper_scenario_is_safe_and_returns_to_formation() {
    let dir = TempDir::new("paper-safe");
    let s = paper();
    let summary = sequential(&s, None, &dir.0);
    assert_eq!(summary.drones, 3);
    assert_eq!(summary.rs_violations, 0, "{summary}");
    assert!(summary.min_separation_m > s.apf.r_s, "{summary}");
    let clearance = summary
        .min_obstacle_clearance_m
        .expect("the paper field has obstacles");
    assert!(clearance > s.apf.r_s, "{summary}");
    // The repulsive field must have acted: some follower came well inside R_d.
    assert!(
        clearance < 0.5 * s.apf.r_d,
        "no follower came near an obstacle: {summary}"
    );
    // Bounds measured on this scenario (RMS 0.45 m after settling, with the
    // avoidance manoeuvres; final 0.13 m), with a margin: they catch a controller that
    // diverges or never returns its followers to their slots.
    assert!(summary.rms_formation_error_m < 0.8, "{summary}");
    assert!(summary.final_formation_error_m < 0.3, "{summary}");
    // Files of the run directory are all there and whole.
    for f in ["scenario.toml", "plan.bin", "log.bin", "summary.json"] {
        assert!(dir.0.join(f).is_file(), "{f} missing");
    }
    let log = RunLog::read(&dir.0.join("log.bin")).expect("log reads back");
    assert_eq!(log.ticks, summary.ticks);
    assert_eq!(format!("{:016x}", log.hash), summary.hash);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.0.join("summary.json")).unwrap())
            .unwrap();
    for key in [
        "hash",
        "ticks",
        "drones",
        "min_separation_m",
        "min_obstacle_clearance_m",
        "rs_violations",
        "rms_formation_error_m",
        "final_formation_error_m",
    ] {
        assert!(json.get(key).is_some(), "summary.json lacks {key}");
    }
}

fn short(s: ValidScenario) -> ValidScenario {
    s.edited(|s| {
        s.simulation.duration_s = Some(6.0);
        s.simulation.log_every = 1;
    })
    .expect("a 6 s flight is valid")
}

#[test]
fn two_runs_give_the_same_hash() {
    // Each run plans its own path: the planner is part of the pure function.
    let s = short(paper());
    let (a, b) = (TempDir::new("det-a"), TempDir::new("det-b"));
    let ra = sequential(&s, None, &a.0);
    let rb = sequential(&s, None, &b.0);
    assert_same_flight("run A vs run B", (&a.0, &ra), (&b.0, &rb));
    assert_eq!(ra.hash, rb.hash);
}

#[test]
fn threads_give_the_sequential_hash() {
    let s = short(paper());
    let (a, b) = (TempDir::new("lay-seq"), TempDir::new("lay-thr"));
    let seq = sequential(&s, None, &a.0);
    // Planned again for the threads run, as each run plans its own.
    let thr = agrees_with::<Threads>(
        "sequential vs threads",
        &s,
        &plan(&s),
        (&a.0, &seq),
        &b.0,
        "",
    );
    assert_eq!(seq.hash, thr.summary.hash);
}

#[test]
fn another_seed_gives_another_hash() {
    let s = short(paper());
    let other = s
        .clone()
        .edited(|o| o.simulation.seed += 1)
        .expect("another seed is valid");
    let (a, b) = (TempDir::new("seed-a"), TempDir::new("seed-b"));
    assert_ne!(
        sequential(&s, None, &a.0).hash,
        sequential(&other, None, &b.0).hash
    );
}

#[test]
fn a_single_drone_flight_round_trips_its_summary() {
    // With one drone there is no pair: the minimum separation is infinite, which JSON
    // cannot hold. summary.json must still read back (the launcher reads it).
    let s = short(paper())
        .with_generated_swarm(1)
        .expect("one drone is valid")
        .edited(|s| s.simulation.log_every = 100)
        .expect("valid");
    let dir = TempDir::new("single");
    let flown = sequential(&s, None, &dir.0);
    assert!(flown.min_separation_m.is_infinite());
    let text = std::fs::read_to_string(dir.0.join("summary.json")).expect("summary");
    let back: Summary = serde_json::from_str(&text).expect("summary.json reads back");
    assert_eq!(back.hash, flown.hash);
    assert!(back.min_separation_m.is_infinite());
}

#[test]
fn a_flight_shorter_than_the_settling_time_round_trips_its_summary() {
    // No settled samples: the settled RMS is NaN, written as null, read back as NaN.
    let s = paper()
        .edited(|s| {
            s.simulation.duration_s = Some(1.0);
            s.simulation.settle_s = 5.0;
        })
        .expect("valid");
    let dir = TempDir::new("unsettled");
    let flown = sequential(&s, None, &dir.0);
    assert!(flown.rms_formation_error_m.is_nan());
    let text = std::fs::read_to_string(dir.0.join("summary.json")).expect("summary");
    let back: Summary = serde_json::from_str(&text).expect("summary.json reads back");
    assert!(back.rms_formation_error_m.is_nan());
    assert_eq!(back.hash, flown.hash);
}

/// The translational observer is told the acceleration the drone can deliver, not the
/// U^P it was asked for: in a steady wind stronger than the tilt limit lets the drones
/// resist (3 m/s² against at most g·tan 10° = 1.73 m/s²), they are blown away with the
/// command saturated for the whole flight, and ŵ must still converge to the wind. Told
/// the unsaturated U^P, ŵ would take the unachieved part of the command for wind too.
#[test]
fn the_translational_observer_estimates_the_wind_while_the_tilt_saturates() {
    let wind = [3.0, 0.0, 0.0];
    let s = Scenario::from_toml(&common::tiny_toml(5000), "tiny")
        .expect("tiny scenario")
        .edited(|s| {
            s.wind.mean = wind;
            s.wind.gust_sigma = [0.0; 3];
            s.drone.tilt_max_deg = 10.0;
            s.control.translational_observer_rad_s = Some(1.5);
            s.simulation.log_every = 50;
            s.airspace.min = [-500.0, -500.0, 0.0];
            s.airspace.max = [500.0, 500.0, 100.0];
        })
        .expect("valid");
    let dir = TempDir::new("tdo-saturated");
    let summary = sequential(&s, None, &dir.0);
    let log = RunLog::read(&dir.0.join("log.bin")).expect("log");
    let last = log.frames.last().expect("frames");
    assert!(last.alive.iter().all(|&a| a), "every drone flew to the end");
    // The tilt limit did bind: the drones could not hold their slots.
    assert!(summary.final_formation_error_m > 20.0, "{summary}");
    for (i, c) in last.commands.iter().enumerate() {
        let w_hat = c.telemetry.w_hat;
        let err = ((w_hat[0] - wind[0]).powi(2)
            + (w_hat[1] - wind[1]).powi(2)
            + (w_hat[2] - wind[2]).powi(2))
        .sqrt();
        assert!(
            err < 0.1,
            "drone {i}: ŵ = {w_hat:?} at t = 10 s against the wind {wind:?}"
        );
    }
}
