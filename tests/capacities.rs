//! Contract of the message capacities (crates/core/src/msg.rs) at and just beyond each limit a
//! scenario file can reach (issue 14):
//!
//! - `MAX_NEIGHBOURS` = 16: a complete graph of 17 drones (every drone has 16
//!   neighbours) flies the same in the sequential, parallel, threads and processes
//!   layouts — the processes' share services are sized by it — and every drone uses all
//!   16 neighbours' shares at every tick; a drone with 17 neighbours is refused with
//!   exit status 2, naming `graph.edges` and the limit, before anything is written or
//!   started.
//! - `MAX_PERCEIVED_DRONES` = 32 and `MAX_PERCEIVED_OBSTACLES` = 16: with 32 other drones
//!   and 16 obstacles within R_d every frame carries them all, no truncation is reported,
//!   and the full frames fly the same in every layout, processes included; with 33 and
//!   17 a frame carries the nearest 32 drones and 16 obstacles, and each drone's first
//!   cut frame is a `perception_truncated` event naming the 33 drones, and another
//!   naming the 17 obstacle surfaces.
//! - `MAX_DELAY_TICKS` = 32: a link delayed by `comm_delay_ticks` = 16 plus a fault's
//!   `extra` = 16 delivers the share of exactly tick k − 32 at every tick k ≥ 32 (and
//!   none before), in every layout, processes included; 17 base ticks, or an `extra`
//!   one beyond 32 in total, is refused naming the field and its range.
//! - `MAX_DRONES` = 65,536: a scenario file with that many drones flies; one more is
//!   refused with exit status 2, naming `drones` and the range, before anything is
//!   written.

mod common;
mod flying;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use swarmshow::Vec3;
use swarmshow::config::{Cylinder, Edge, Scenario, ValidScenario};
use swarmshow::formation::grid_formation;
use swarmshow::log::EventKind;
use swarmshow::msg::{
    MAX_DELAY_TICKS, MAX_DRONES, MAX_NEIGHBOURS, MAX_PERCEIVED_DRONES, MAX_PERCEIVED_OBSTACLES,
    SensorFrame,
};
use swarmshow::node::Plant;
use swarmshow::run::plan_scenario;

use common::*;
use flying::*;

/// Run `swarmshow ARGS` in `dir`, bounded; returns (exit code, stderr).
fn swarmshow(dir: &Path, args: &[&str], bound: Duration) -> (Option<i32>, String) {
    let mut child = Command::new(swarmshow_exe())
        .current_dir(dir)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start swarmshow");
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut err);
    }
    let status = wait_child(&mut child, "swarmshow", bound);
    (status.code(), err)
}

/// Write `toml` to `dir/name.toml` and fly it with `swarmshow <command> … --out
/// dir/name-run`; the scenario must be refused with exit status 2 and a message naming
/// every one of `needles`, and nothing may be written.
fn assert_refused(dir: &Path, name: &str, toml: &str, command: &[&str], needles: &[&str]) {
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, toml).expect("write the scenario");
    let out = dir.join(format!("{name}-run"));
    let mut args = vec![command[0], file.to_str().expect("utf-8 path")];
    args.extend_from_slice(&command[1..]);
    args.extend_from_slice(&["--out", out.to_str().expect("utf-8 path")]);
    let (code, err) = swarmshow(dir, &args, Duration::from_secs(120));
    assert_eq!(code, Some(2), "{name}: {err}");
    for n in needles {
        assert!(
            err.contains(n),
            "{name}: the message does not name `{n}`: {err}"
        );
    }
    assert!(!out.exists(), "{name}: a run directory was written");
}

// --- MAX_NEIGHBOURS --------------------------------------------------------------

/// Every pair of `0..n` once.
fn complete_graph(n: usize) -> Vec<Edge> {
    (0..n)
        .flat_map(|a| (a + 1..n).map(move |b| Edge { a, b, weight: 1.0 }))
        .collect()
}

/// The tiny scenario with `n` generated drones and the edges `edges` (validated).
fn with_graph(ticks: u64, n: usize, edges: Vec<Edge>) -> ValidScenario {
    tiny(ticks)
        .with_generated_swarm(n)
        .expect("generated swarm")
        .edited(|s| s.graph.edges = edges)
        .expect("a valid graph")
}

#[test]
fn a_complete_graph_of_seventeen_drones_flies_the_same_in_every_layout() {
    let s = with_graph(200, MAX_NEIGHBOURS + 1, complete_graph(MAX_NEIGHBOURS + 1));
    s.validate().expect("16 neighbours each fit");
    let g = s.graph();
    assert!((0..s.n()).all(|i| g.neighbours(i).len() == MAX_NEIGHBOURS));
    let run = run_id("k17");
    let base = scratch(&run);
    let run2 = run.clone();
    watchdog(&run, Duration::from_secs(240), move || {
        let plan = plan_scenario(&s, false).expect("plan");
        let seq = in_process_layouts_agree(&s, &plan, &base);
        let seq_dir = base.join("sequential");
        let proc_dir = base.join("processes");
        agrees_with::<Processes>(
            "sequential vs processes",
            &s,
            &plan,
            (&seq_dir, &seq),
            &proc_dir,
            &run2,
        );
        // Every share reached all 16 subscribers: from tick 1 on (the first tick with a
        // share one tick old) every drone used 16 neighbours, in the process run too.
        for dir in [&seq_dir, &proc_dir] {
            let log = log(dir);
            for f in log.frames.iter().skip(1) {
                for (i, c) in f.commands.iter().enumerate() {
                    assert_eq!(
                        c.telemetry.neighbours_used as usize,
                        MAX_NEIGHBOURS,
                        "{}: tick {}, drone {i}",
                        dir.display(),
                        f.tick
                    );
                }
            }
        }
        let _ = std::fs::remove_dir_all(&base);
    });
}

#[test]
fn a_drone_with_seventeen_neighbours_is_refused_before_anything_starts() {
    let dir = scratch(&run_id("n17"));
    // 18 generated drones, drone 0 joined to every other one.
    let star = |n: usize| {
        let mut s = tiny(200)
            .with_generated_swarm(n)
            .expect("generated swarm")
            .into_inner();
        let g = s.graph();
        for j in 1..n {
            if !g.neighbours(0).iter().any(|&(k, _)| k == j) {
                s.graph.edges.push(Edge {
                    a: 0,
                    b: j,
                    weight: 1.0,
                });
            }
        }
        s
    };
    // At the limit the same construction is a valid scenario.
    let at = star(MAX_NEIGHBOURS + 1);
    assert_eq!(at.graph().neighbours(0).len(), MAX_NEIGHBOURS);
    Scenario::from_toml(&at.to_toml(), "16 neighbours").expect("16 neighbours fit");
    let over = star(MAX_NEIGHBOURS + 2);
    assert_eq!(over.graph().neighbours(0).len(), MAX_NEIGHBOURS + 1);
    let needles = [
        "graph.edges",
        "drone 0 has 17 neighbours",
        "at most 16 fit in a message",
    ];
    for (name, command) in [
        ("run", &["run"][..]),
        ("launch", &["launch", "--layout", "processes"][..]),
    ] {
        assert_refused(&dir, name, &over.to_toml(), command, &needles);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// --- MAX_PERCEIVED_DRONES and MAX_PERCEIVED_OBSTACLES ----------------------------

/// Detection radius of the perception scenarios, m: wide enough that a 4 × 3 × 3 lattice
/// 1 m apart (4.1 m across) and a ring of obstacles around it are all within it.
const R_D: f64 = 6.0;

/// `drones` drones on a 4 × 3 × 3 lattice 1 m apart around the leader's start, every
/// one within R_D of every other, and `obstacles` thin columns on a 3.5 m circle around
/// them, every one within R_D of every drone; 20 ticks.
fn crowd(drones: usize, obstacles: usize) -> ValidScenario {
    assert!(drones <= 36);
    let mut s = tiny(20)
        .with_generated_swarm(drones)
        .expect("generated swarm")
        .into_inner();
    s.apf.r_d = R_D;
    for (i, d) in s.drones.iter_mut().enumerate() {
        let (x, y, z) = ((i % 4) as f64, ((i / 4) % 3) as f64, (i / 12) as f64);
        // The slot is P_0 − Δ: Δ is minus the lattice point relative to the leader.
        d.offset = [1.5 - x, 1.0 - y, 1.0 - z];
    }
    let c = s.leader_start();
    s.obstacles = (0..obstacles)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / obstacles as f64;
            Cylinder {
                center: [c.x + 3.5 * a.cos(), c.y + 3.5 * a.sin()],
                radius: 0.05,
                z_min: 0.0,
                z_max: 12.0,
            }
        })
        .collect();
    s.validated().expect("valid crowd")
}

/// The ids of the `MAX_PERCEIVED_DRONES` other drones nearest drone `i` (ties by id),
/// and how many others are within R_D.
fn nearest_drones(plant: &Plant, i: usize) -> (Vec<u32>, usize) {
    let me = plant.bodies()[i].p;
    let mut near: Vec<(f64, usize)> = (0..plant.bodies().len())
        .filter(|&j| j != i)
        .map(|j| ((plant.bodies()[j].p - me).norm(), j))
        .filter(|&(d, _)| d <= R_D)
        .collect();
    let within = near.len();
    near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    near.truncate(MAX_PERCEIVED_DRONES);
    (near.iter().map(|&(_, j)| j as u32).collect(), within)
}

/// The surface points of the `MAX_PERCEIVED_OBSTACLES` obstacles nearest drone `i`, and
/// how many are within R_D.
fn nearest_obstacles(s: &ValidScenario, plant: &Plant, i: usize) -> (Vec<[f64; 3]>, usize) {
    let me: Vec3 = plant.bodies()[i].p;
    let mut near: Vec<(f64, usize, [f64; 3])> = s
        .obstacles
        .iter()
        .enumerate()
        .map(|(k, o)| (o.signed_distance(me), k, o.nearest_surface(me).0.into()))
        .filter(|o| o.0 <= R_D)
        .collect();
    let within = near.len();
    near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    near.truncate(MAX_PERCEIVED_OBSTACLES);
    (near.iter().map(|o| o.2).collect(), within)
}

/// Every frame of tick 0 of `s` carries the nearest drones and obstacles, and says
/// whether it had to leave drones or obstacles out; returns whether any frame did.
fn check_frames(s: &ValidScenario, others: usize, obstacles: usize) -> bool {
    let plant = Plant::new(&s.params());
    let mut any_cut = false;
    for i in 0..s.n() {
        let f = plant.frame(i);
        let (want_drones, within) = nearest_drones(&plant, i);
        assert_eq!(within, others, "drone {i}: drones within R_d");
        let got: Vec<u32> = f.perceived_drones().iter().map(|d| d.id).collect();
        assert_eq!(got, want_drones, "drone {i}: perceived drones");
        let cut = f.flags & SensorFrame::FLAG_PERCEPTION_TRUNCATED != 0;
        assert_eq!(
            cut,
            others > MAX_PERCEIVED_DRONES,
            "drone {i}: truncation flag"
        );
        any_cut |= cut;
        let (want_obstacles, within) = nearest_obstacles(s, &plant, i);
        assert_eq!(within, obstacles, "drone {i}: obstacles within R_d");
        let got: Vec<[f64; 3]> = f.perceived_obstacles().iter().map(|o| o.point).collect();
        assert_eq!(got, want_obstacles, "drone {i}: perceived obstacles");
        let cut = f.flags & SensorFrame::FLAG_OBSTACLES_TRUNCATED != 0;
        assert_eq!(
            cut,
            obstacles > MAX_PERCEIVED_OBSTACLES,
            "drone {i}: obstacle truncation flag"
        );
        assert_eq!(plant.obstacles_within_rd(i), obstacles, "drone {i}");
        any_cut |= cut;
    }
    any_cut
}

#[test]
fn full_frames_carry_every_drone_and_obstacle_and_fly_the_same_in_every_layout() {
    let s = crowd(MAX_PERCEIVED_DRONES + 1, MAX_PERCEIVED_OBSTACLES);
    let cut = check_frames(&s, MAX_PERCEIVED_DRONES, MAX_PERCEIVED_OBSTACLES);
    assert!(!cut);
    let plant = Plant::new(&s.params());
    assert!((0..s.n()).all(|i| {
        let f = plant.frame(i);
        f.n_drones as usize == MAX_PERCEIVED_DRONES
            && f.n_obstacles as usize == MAX_PERCEIVED_OBSTACLES
    }));
    let run = run_id("fullframes");
    let base = scratch(&run);
    let run2 = run.clone();
    watchdog(&run, Duration::from_secs(300), move || {
        let plan = plan_scenario(&s, false).expect("plan");
        let seq = in_process_layouts_agree(&s, &plan, &base);
        assert!(
            !seq.events
                .iter()
                .any(|e| e.kind == EventKind::PerceptionTruncated),
            "a full frame was reported cut: {:?}",
            seq.events
        );
        agrees_with::<Processes>(
            "sequential vs processes",
            &s,
            &plan,
            (&base.join("sequential"), &seq),
            &base.join("processes"),
            &run2,
        );
        let _ = std::fs::remove_dir_all(&base);
    });
}

#[test]
fn one_drone_and_one_obstacle_too_many_keep_the_nearest_and_report_the_cut() {
    let s = crowd(MAX_PERCEIVED_DRONES + 2, MAX_PERCEIVED_OBSTACLES + 1);
    let cut = check_frames(&s, MAX_PERCEIVED_DRONES + 1, MAX_PERCEIVED_OBSTACLES + 1);
    assert!(cut);
    let base = scratch(&run_id("overfull"));
    let plan = plan_scenario(&s, false).expect("plan");
    let seq = in_process_layouts_agree(&s, &plan, &base);
    let cut: Vec<_> = seq
        .events
        .iter()
        .filter(|e| e.kind == EventKind::PerceptionTruncated)
        .collect();
    // One event per drone for the drones left out, one for the obstacles left out.
    for (what, needles) in [
        (
            "drones",
            ["has 33 drones within R_d", "carries the nearest 32"],
        ),
        (
            "obstacles",
            [
                "has 17 obstacle surfaces within R_d",
                "carries the nearest 16",
            ],
        ),
    ] {
        let of_kind: Vec<_> = cut
            .iter()
            .filter(|e| e.detail.contains(needles[0]))
            .collect();
        let mut drones: Vec<u32> = of_kind.iter().filter_map(|e| e.drone).collect();
        drones.sort_unstable();
        assert_eq!(
            drones,
            (0..s.n() as u32).collect::<Vec<_>>(),
            "one {what} event per drone"
        );
        for e in &of_kind {
            assert_eq!(e.tick, 0);
            assert!(e.detail.contains(needles[1]), "{}", e.detail);
        }
    }
    assert_eq!(cut.len(), 2 * s.n(), "no other cut: {cut:?}");
    let _ = std::fs::remove_dir_all(&base);
}

// --- MAX_DELAY_TICKS -------------------------------------------------------------

/// Base delay at its largest, `comm_delay_ticks` = MAX_DELAY_TICKS / 2.
const BASE_DELAY: u64 = MAX_DELAY_TICKS as u64 / 2;
/// The delay fault's window, receiving ticks.
const DELAY_WINDOW: [u64; 2] = [0, 250];

/// The tiny scenario with the largest base delay, stale shares dropped (so a share that
/// is not there is never replaced by an older one), and `extra` ticks more on the link
/// 0 ↔ 1 during [`DELAY_WINDOW`].
fn delayed_toml(base: u64, extra: u64) -> String {
    tiny_toml(300).replace(
        "settle_s = 0.1",
        &format!(
            "settle_s = 0.1\ncomm_delay_ticks = {base}\n\n[control]\nstale_neighbour = \"drop\""
        ),
    ) + &format!(
        "\n[[faults]]\nkind = \"delay\"\nfrom = 0\nto = 1\nextra = {extra}\nticks = [{}, {}]\nboth = true\n",
        DELAY_WINDOW[0], DELAY_WINDOW[1]
    )
}

fn delayed(base: u64, extra: u64) -> ValidScenario {
    Scenario::from_toml(&delayed_toml(base, extra), "delayed tiny").expect("valid delay")
}

/// The delay of the link j → i at receiving tick k in [`delayed`]`(BASE_DELAY, extra)`.
fn link_delay(j: usize, i: usize, k: u64, extra: u64) -> u64 {
    let faulted = (j.min(i), j.max(i)) == (0, 1) && (DELAY_WINDOW[0]..DELAY_WINDOW[1]).contains(&k);
    BASE_DELAY + if faulted { extra } else { 0 }
}

#[test]
fn a_link_delayed_by_the_full_history_delivers_exactly_that_old_share_in_every_layout() {
    let extra = MAX_DELAY_TICKS as u64 - BASE_DELAY;
    let s = delayed(BASE_DELAY, extra);
    let run = run_id("delay32");
    let base = scratch(&run);
    let run2 = run.clone();
    watchdog(&run, Duration::from_secs(180), move || {
        let plan = plan_scenario(&s, false).expect("plan");
        let seq = in_process_layouts_agree(&s, &plan, &base);
        let seq_dir = base.join("sequential");
        let proc_dir = base.join("processes");
        agrees_with::<Processes>(
            "sequential vs processes",
            &s,
            &plan,
            (&seq_dir, &seq),
            &proc_dir,
            &run2,
        );
        // With stale shares dropped, a neighbour counts at tick k only when its share of
        // exactly tick k − delay is on the board: none before tick `delay`, all after.
        let g = s.graph();
        for dir in [&seq_dir, &proc_dir] {
            let log = log(dir);
            assert_eq!(log.frames.len(), 300);
            for f in &log.frames {
                for i in 0..s.n() {
                    let want = g
                        .neighbours(i)
                        .iter()
                        .filter(|&&(j, _)| f.tick >= link_delay(j, i, f.tick, extra))
                        .count();
                    assert_eq!(
                        f.commands[i].telemetry.neighbours_used as usize,
                        want,
                        "{}: tick {}, drone {i}",
                        dir.display(),
                        f.tick
                    );
                }
            }
        }
        // The 32nd tick of delay is real: one tick less is another flight.
        let shorter = delayed(BASE_DELAY, extra - 1);
        let other = sequential(&shorter, Some(&plan), &base.join("31"));
        assert_ne!(other.hash, seq.hash, "a delay of 31 flew like one of 32");
        let _ = std::fs::remove_dir_all(&base);
    });
}

#[test]
fn delays_beyond_the_message_history_are_refused_with_the_range() {
    let dir = scratch(&run_id("delay33"));
    // At the limits the scenarios are valid.
    delayed(BASE_DELAY, MAX_DELAY_TICKS as u64 - BASE_DELAY);
    delayed(1, MAX_DELAY_TICKS as u64 - 1);
    // One beyond: the base delay, and the fault's extra on top of each base.
    let cases = [
        (
            "base17",
            delayed_toml(BASE_DELAY + 1, 1),
            vec!["simulation.comm_delay_ticks", "[1, 16]"],
        ),
        (
            "extra17",
            delayed_toml(BASE_DELAY, MAX_DELAY_TICKS as u64 - BASE_DELAY + 1),
            vec!["faults[0].extra", "[1, 16]"],
        ),
        (
            "extra32",
            delayed_toml(1, MAX_DELAY_TICKS as u64),
            vec!["faults[0].extra", "[1, 31]"],
        ),
    ];
    for (name, toml, needles) in &cases {
        assert_refused(&dir, name, toml, &["run"], needles);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// --- MAX_DRONES ------------------------------------------------------------------

/// The tiny scenario, one tick long, with `n` generated drones (not validated here: the
/// binary validates it).
fn swarm_toml(n: usize) -> String {
    let mut s = tiny(1).into_inner();
    let (drones, graph) = grid_formation(n, swarmshow::formation::GENERATED_SPACING_M);
    s.drones = drones;
    s.graph = graph;
    s.to_toml()
}

#[test]
fn the_largest_swarm_flies_and_one_drone_more_is_refused() {
    let dir = scratch(&run_id("maxdrones"));
    assert_refused(
        &dir,
        "over",
        &swarm_toml(MAX_DRONES + 1),
        &["run"],
        &["drones", "65537 drones given; allowed 1..=65536"],
    );
    // At the cap: one tick, in this process's layout, exit 0 and a summary of them all.
    let file = dir.join("max.toml");
    std::fs::write(&file, swarm_toml(MAX_DRONES)).expect("write the scenario");
    let out = dir.join("max-run");
    let (code, err) = swarmshow(
        &dir,
        &[
            "run",
            file.to_str().expect("utf-8 path"),
            "--out",
            out.to_str().expect("utf-8 path"),
        ],
        Duration::from_secs(600),
    );
    assert_eq!(code, Some(0), "{err}");
    let summary = swarmshow::launch::read_summary(&out.join("summary.json")).expect("summary");
    assert_eq!(summary.drones as usize, MAX_DRONES);
    assert_eq!(summary.ticks, 1);
    assert!(summary.lost_drones.is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}
