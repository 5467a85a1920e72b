//! The lockstep contract (docs/design.md §2.2, §6.5, §7), one suite run against every
//! backend: `sequential`, `parallel`, `threads`, `processes` and, with the cargo feature
//! `multi-host`, the process backend over two and three "hosts" on loopback joined by
//! the Zenoh bridge (`bridge_2`, `bridge_3`).
//!
//! Each contract below is a function generic over the backend (`fn same_flight<B:
//! Backend>()`, the factories are in tests/flying/backend.rs); [`conformance!`] makes one
//! test per (contract, backend). Every backend flies through the same entry point,
//! [`swarmshow::launch::launch`], passes its own end-of-run checks (each process exited
//! cleanly, nothing left in /dev/shm or any iceoryx2 root) and is compared with the
//! reference: the sequential flight of the same scenario and plan, frame by frame
//! ([`flying::same_as_sequential`]). The contracts:
//!
//! - **same flight**: a clean flight gives the reference's hash and frames;
//! - **crash**: a scheduled crash is declared lost at its tick, once, as a scheduled
//!   loss, and the flight is the reference's;
//! - **freeze**: likewise for a drone that stays alive but answers nothing;
//! - **link faults**: lost, delayed and dropped shares are applied by the receiver, the
//!   same in every backend, and really change the flight;
//! - **stop**: the run ends at its last tick with every drone stopped, each process
//!   exiting 0 and nothing left in shared memory.
//!
//! Every backend runs every contract. The `parallel` layout steps on its worker pool
//! only from 128 drones on (`run::PARALLEL_MIN_DRONES`); below that it is the sequential
//! loop. So its contracts fly a generated 160-drone version of each scenario (with the
//! same faults, [`Backend::shape`]), against the sequential flight of that version. The
//! bridges fly the 4-drone path 0–1–2–3 split {0, 1} | {2, 3} (two hosts: the crash of
//! drone 2 is declared by host 1's agent, the cut edge 1–2 carries lossy shares) or
//! {0, 1} | {2} | {3} (three hosts: the shares between drones 2 and 3 travel through
//! host 0).

mod common;
mod flying;

use std::time::Duration;

use swarmshow::analysis::Summary;
use swarmshow::config::ValidScenario;
use swarmshow::faults::Fault;
use swarmshow::log::{EventKind, RunLog};

use common::*;
use flying::*;

/// Ticks of every contract flight.
const TICKS: u64 = 300;

/// The contract's scenario for backend `B`: the tiny 4-drone swarm with `faults`, in
/// `B`'s shape. Answers may take a second on a loaded machine before a silent drone is
/// declared lost.
fn scenario<B: Backend>(faults: &[Fault]) -> ValidScenario {
    B::shape(tiny(TICKS))
        .edited(|s| {
            s.faults = faults.to_vec();
            s.simulation.answer_timeout_ms = 2000;
            s.simulation.log_every = 1;
        })
        .expect("a valid contract scenario")
}

/// Fly the contract scenario in `B` and the reference (sequential) and check they are
/// the same flight, frame by frame; returns `B`'s summary.
fn same_as_reference<B: Backend>(faults: &[Fault], tag: &str) -> Summary {
    let run = run_id(&format!("{tag}-{}", B::NAME));
    let base = scratch(&run);
    let run2 = run.clone();
    let faults = faults.to_vec();
    watchdog(&run, Duration::from_secs(300), move || {
        let s = scenario::<B>(&faults);
        let c = same_as_sequential::<B>(&s, &base, &run2);
        assert_eq!(
            c.flown.summary.ticks, TICKS,
            "the run ends at its last tick"
        );
        let _ = std::fs::remove_dir_all(&base);
        c.flown.summary
    })
}

/// The `drone_lost` events: (tick, drone).
fn losses(s: &Summary) -> Vec<(u64, Option<u32>)> {
    s.events
        .iter()
        .filter(|e| e.kind == EventKind::DroneLost)
        .map(|e| (e.tick, e.drone))
        .collect()
}

fn same_flight<B: Backend>() {
    let s = same_as_reference::<B>(&[], "same");
    assert!(s.lost_drones.is_empty() && s.events.is_empty(), "{s}");
}

fn crash<B: Backend>() {
    let s = same_as_reference::<B>(
        &[Fault::Crash {
            drone: 2,
            tick: 120,
        }],
        "crash",
    );
    assert_eq!(losses(&s), vec![(120, Some(2))]);
    assert_eq!(s.lost_drones, vec![2]);
    assert!(s.unscheduled_losses.is_empty(), "a scheduled loss");
}

fn freeze<B: Backend>() {
    let s = same_as_reference::<B>(
        &[Fault::Freeze {
            drone: 1,
            tick: 150,
        }],
        "freeze",
    );
    assert_eq!(losses(&s), vec![(150, Some(1))]);
    assert!(s.unscheduled_losses.is_empty(), "a scheduled loss");
}

fn link_faults<B: Backend>() {
    let faults = [
        Fault::parse("packet_loss:p=0.3").expect("fault"),
        Fault::parse("delay:from=0,to=1,extra=3,ticks=50..150,both").expect("fault"),
        Fault::parse("link_drop:from=2,to=3,ticks=80..120").expect("fault"),
    ];
    let faulted = same_as_reference::<B>(&faults, "links");
    assert!(faulted.lost_drones.is_empty());
    // The faults really act: the clean flight of the same scenario is another one.
    let clean = same_as_reference::<B>(&[], "links-clean");
    assert_ne!(faulted.hash, clean.hash, "the link faults changed nothing");
}

fn stop<B: Backend>() {
    // Every process exits 0 and nothing is left (the backend's checks in `fly`); the
    // flight has exactly its ticks and the log reads back whole with the summary's hash.
    let run = run_id(&format!("stop-{}", B::NAME));
    let base = scratch(&run);
    let run2 = run.clone();
    watchdog(&run, Duration::from_secs(300), move || {
        let s = scenario::<B>(&[]);
        let dir = base.join("run");
        let summary = fly::<B>(&s, &plan(&s), &dir, &run2).summary;
        assert_eq!(summary.ticks, TICKS);
        let log = RunLog::read(&dir.join("log.bin")).expect("the log reads back");
        assert_eq!(log.ticks, TICKS);
        assert_eq!(format!("{:016x}", log.hash), summary.hash);
        assert_eq!(log.frames.len() as u64, TICKS, "log_every = 1: every tick");
        let losses = swarmshow::run::Losses::load(&dir.join("losses.toml")).expect("losses");
        assert!(losses.faults.is_empty(), "no loss to record");
        let _ = std::fs::remove_dir_all(&base);
    });
}

/// One test per (contract, backend); the bridges only in a build with `multi-host`.
macro_rules! conformance {
    ($($contract:ident),* $(,)?) => {
        $(
            mod $contract {
                use super::*;
                #[test]
                fn sequential() {
                    super::$contract::<Sequential>()
                }
                #[test]
                fn parallel() {
                    super::$contract::<Parallel>()
                }
                #[test]
                fn threads() {
                    super::$contract::<Threads>()
                }
                #[test]
                fn processes() {
                    super::$contract::<Processes>()
                }
                #[cfg(feature = "multi-host")]
                #[test]
                fn bridge_2() {
                    super::$contract::<Bridge<2>>()
                }
                #[cfg(feature = "multi-host")]
                #[test]
                fn bridge_3() {
                    super::$contract::<Bridge<3>>()
                }
            }
        )*
    };
}

conformance!(same_flight, crash, freeze, link_faults, stop);

/// The bridges split the contract swarm as the module docs say, so that the crash is
/// declared across the bridge and, on three hosts, shares are relayed by host 0.
#[cfg(feature = "multi-host")]
#[test]
fn the_bridges_split_the_contract_swarm_as_documented() {
    use swarmshow::hosts::Placement;
    use swarmshow::transport::iox::Topology;
    let s = scenario::<Sequential>(&[]);
    let topology = Topology::of(&s.graph());
    let dir = std::env::temp_dir()
        .join("swarmshow-tests")
        .join("placement");
    for (hosts, want) in [(2, [0, 0, 1, 1]), (3, [0, 0, 1, 2])] {
        let p = Placement::for_hosts(&hosts_file(hosts, &dir), &topology.neighbours)
            .expect("placement");
        assert_eq!(p.as_slice(), want, "{hosts} hosts");
    }
}
