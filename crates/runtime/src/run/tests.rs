//! Contract of the sinks: a flight that reports only to a [`MetricsSink`] writes no
//! file and returns the same summary as the standard flight (same state hash, same
//! separation, formation error, losses and events), except for what only the other
//! sinks know (the log's size and period).

use std::sync::Arc;

use swarmshow_core::node::DroneNode;
use swarmshow_transport::Layout;
use swarmshow_transport::sequential::SequentialLink;

use super::*;
use crate::config::Scenario;

/// The tests' tiny scenario (`tests/fixtures/tiny.toml`: four drones along a
/// three-waypoint path in wind, log at every tick) with drone 2 crashing at tick 120,
/// so the run has a fault, a loss and a graph change.
fn tiny(ticks: u64) -> ValidScenario {
    let toml = include_str!("../../../../tests/fixtures/tiny.toml")
        .replace("DURATION_S", &(ticks as f64 * 0.002).to_string())
        + "\n[[faults]]\nkind = \"crash\"\ndrone = 2\ntick = 120\n";
    Scenario::from_toml(&toml, "tiny test scenario").expect("the tiny scenario is valid")
}

#[test]
fn a_flight_with_only_the_metrics_sink_writes_nothing_and_summarises_the_same() {
    let s = tiny(400);
    let plan = plan_scenario(&s, false).expect("plan");
    let dir = std::env::temp_dir().join(format!("swarmshow-sinks-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let full = run_in_process(&s, Some(plan.clone()), Layout::Sequential, &dir, false)
        .expect("the standard flight");
    assert!(dir.join("log.bin").exists() && dir.join("summary.json").exists());
    std::fs::remove_dir_all(&dir).expect("remove the run directory");

    let plan = Arc::new(plan);
    let swarm = s.params();
    let nodes = (0..s.n())
        .map(|i| DroneNode::new(&swarm, plan.clone(), i))
        .collect();
    let sinks: Vec<Box<dyn FlightSink>> = vec![Box::new(MetricsSink::new(&s))];
    let flight = Flight::with_sinks(&s, plan, Layout::Sequential, None, sinks).expect("the flight");
    let only = flight
        .fly(&mut SequentialLink::new(nodes), &mut |_, _| {})
        .expect("the summary-only flight");
    assert!(
        !dir.exists(),
        "the summary-only flight wrote {}",
        dir.display()
    );

    assert_eq!(only.log_bytes, 0);
    assert_eq!(only.log_every, 0);
    assert!(full.log_bytes > 0);
    assert!(
        full.events
            .iter()
            .any(|e| e.kind == crate::log::EventKind::DroneLost)
            && full.lost_drones == [2],
        "the crash is in the flight: {:?}",
        full.events
    );
    assert!(full.min_separation_m.is_finite() && full.rms_formation_error_m.is_finite());
    assert_eq!(
        only,
        Summary {
            log_bytes: 0,
            log_every: 0,
            ..full
        },
        "the same hash, separation, formation error, losses and events"
    );
}
