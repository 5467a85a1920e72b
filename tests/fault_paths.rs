//! Contract of the faults that act on the plant and of the lost-drone policies (issue 14):
//!
//! - `sensor_noise` adds zero-mean Gaussian noise of the configured standard deviations
//!   to the measured state of the drone it names, exactly during its half-open window
//!   `[start, end)`, and to nothing else (the true state, the other drones); the drone
//!   flies on the noisy measurement, so the flight differs from the clean one from the
//!   window's first tick on.
//! - `wind_gust` adds exactly its acceleration to the named drone's body during the
//!   periods of its window: the first period changes that drone's velocity by
//!   `accel · dt` and its position by `accel · dt² / 2`, nothing else, and a window one
//!   tick longer first differs one tick later.
//! - `on_drone_loss = "hover"`: a lost drone's body holds the position and attitude it
//!   had when it was declared lost, at rest, and stays an obstacle: it is perceived and
//!   its pairs count in the separation metrics. `"remove"`: it leaves the world: no
//!   frame perceives it and no metric counts it, so a live drone flies through where it
//!   was. Under every policy its neighbours stop using its shares from the next tick.
//! - All of this is the same flight in the sequential, parallel and threads layouts,
//!   and (one scenario per fault kind and policy) as processes.

mod common;
mod flying;

use std::path::Path;
use std::time::Duration;

use swarmshow::Vec3;
use swarmshow::analysis::Summary;
use swarmshow::config::{OnDroneLoss, Scenario, ValidScenario};
use swarmshow::faults::Fault;
use swarmshow::log::{EventKind, RunLog, first_difference};
use swarmshow::msg::Command;
use swarmshow::node::Plant;
use swarmshow::planning::Plan;
use swarmshow::run::plan_scenario;

use common::*;
use flying::*;

fn p(state: &[f64; 12]) -> Vec3 {
    Vec3::new(state[0], state[1], state[2])
}
fn v(state: &[f64; 12]) -> Vec3 {
    Vec3::new(state[3], state[4], state[5])
}

// --- sensor_noise ----------------------------------------------------------------

/// Standard deviations of the noise fault: position, velocity, attitude, rate.
const SIGMA: [f64; 4] = [0.05, 0.1, 0.01, 0.02];
/// Its window of ticks, half-open.
const NOISE_WINDOW: [u64; 2] = [100, 300];
/// The drone it names.
const NOISY: usize = 1;

fn noise_fault(drone: Option<usize>) -> Fault {
    Fault::SensorNoise {
        drone,
        position_m: SIGMA[0],
        velocity_m_s: SIGMA[1],
        attitude_rad: SIGMA[2],
        rate_rad_s: SIGMA[3],
        ticks: Some(NOISE_WINDOW),
    }
}

/// Sample standard deviation of `xs` about zero (the noise is zero-mean).
fn rms(xs: &[f64]) -> f64 {
    (xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64).sqrt()
}

#[test]
fn sensor_noise_perturbs_only_the_named_drones_measurement_within_its_window() {
    // The plant's own view: every frame's measured state against the true state, at
    // every tick of a short run (the bodies fall under zero commands; the noise does
    // not depend on where they are).
    let s = tiny(400)
        .edited(|s| s.faults = vec![noise_fault(Some(NOISY))])
        .expect("valid noise fault");
    let mut plant = Plant::new(&s.params());
    let idle = vec![Command::default(); s.n()];
    let mut samples: [Vec<f64>; 4] = Default::default();
    for k in 0..400 {
        assert_eq!(plant.tick(), k);
        let inside = (NOISE_WINDOW[0]..NOISE_WINDOW[1]).contains(&k);
        for i in 0..s.n() {
            let measured = plant.frame(i).state;
            let truth = plant.bodies()[i].to_array();
            for c in 0..12 {
                let e = measured[c] - truth[c];
                if i == NOISY && inside {
                    // A draw of exactly zero has probability zero: a zero here means the
                    // noise was not added.
                    assert!(e != 0.0, "tick {k}: component {c} of drone {i} not noisy");
                    samples[c / 3].push(e);
                } else {
                    assert_eq!(
                        measured[c].to_bits(),
                        truth[c].to_bits(),
                        "tick {k}: drone {i} component {c} measured off the truth"
                    );
                }
            }
        }
        plant.step(&idle);
    }
    for (g, xs) in samples.iter().enumerate() {
        assert_eq!(xs.len(), 3 * 200);
        let sd = rms(xs);
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        // 600 draws: the sample standard deviation is within 3 % of σ (one standard
        // error); 15 % catches a wrong scale (σ², 2σ, σ/√3) without flaking.
        assert!(
            (sd / SIGMA[g] - 1.0).abs() < 0.15,
            "group {g}: sample σ {sd} for configured {}",
            SIGMA[g]
        );
        assert!(mean.abs() < 0.2 * SIGMA[g], "group {g}: mean {mean}");
        let worst = xs.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(
            worst < 6.0 * SIGMA[g],
            "group {g}: a draw of {worst} is beyond 6 σ"
        );
    }
}

#[test]
fn a_noisy_flight_differs_from_the_clean_one_from_the_windows_first_tick() {
    let base = scratch(&run_id("noiseflight"));
    let s = tiny(400);
    let plan = plan_scenario(&s, false).expect("plan");
    let clean_dir = base.join("clean");
    let clean = sequential(&s, Some(&plan), &clean_dir);
    let s = s
        .edited(|s| s.faults = vec![noise_fault(Some(NOISY))])
        .expect("valid");
    let noisy = in_process_layouts_agree(&s, &plan, &base);
    let noisy_dir = base.join("sequential");
    assert_ne!(clean.hash, noisy.hash, "the noise had no effect");
    // Nothing differs before the window; at its first tick the named drone (and only
    // it) commands something else, because it measured something else.
    assert_eq!(
        first_difference(&log(&clean_dir), &log(&noisy_dir)),
        Some((NOISE_WINDOW[0], NOISY))
    );
    let fault = noisy
        .events
        .iter()
        .find(|e| e.kind == EventKind::Fault)
        .expect("the fault is recorded");
    assert_eq!(fault.tick, NOISE_WINDOW[0]);
    assert_eq!(fault.drone, Some(NOISY as u32));

    // The drone flew on what it measured: its reported tracking errors are those of the
    // noisy state, P̃ = (P + n_p) − P^d and Ṽ = (V + n_v) − Ṗ^d, inside the window only.
    let log = log(&noisy_dir);
    assert_eq!(log.frames.len(), 400, "every tick is logged");
    let mut seen_inside = 0;
    for f in &log.frames {
        let t = f.tick as f64 * s.simulation.dt;
        let leader = plan.sample(t);
        for i in 0..s.n() {
            let tel = &f.commands[i].telemetry;
            let slot = leader.p - Vec3::from(s.drones[i].offset);
            let n_p = Vec3::from(tel.p_err) - (p(&f.states[i]) - slot);
            let n_v = Vec3::from(tel.v_err) - (v(&f.states[i]) - leader.v);
            let inside = i == NOISY && (NOISE_WINDOW[0]..NOISE_WINDOW[1]).contains(&f.tick);
            if inside {
                seen_inside += 1;
                assert!(
                    n_p.norm() > 1e-9 && n_v.norm() > 1e-9,
                    "tick {}: drone {i} flew on a clean measurement",
                    f.tick
                );
                assert!(
                    n_p.amax() < 6.0 * SIGMA[0] && n_v.amax() < 6.0 * SIGMA[1],
                    "tick {}: noise {n_p:?}, {n_v:?} beyond 6 σ",
                    f.tick
                );
            } else {
                // Rounding only: the same subtraction of the same numbers.
                assert!(
                    n_p.amax() < 1e-12 && n_v.amax() < 1e-12,
                    "tick {}: drone {i} measured off the truth by {n_p:?}, {n_v:?}",
                    f.tick
                );
            }
        }
    }
    assert_eq!(seen_inside, 200);
    let _ = std::fs::remove_dir_all(&base);
}

// --- wind_gust -------------------------------------------------------------------

const GUST: [f64; 3] = [0.8, -0.5, 0.3];
const GUST_WINDOW: [u64; 2] = [100, 250];
const GUSTED: usize = 2;

fn gust_fault(ticks: [u64; 2]) -> Fault {
    Fault::WindGust {
        drone: Some(GUSTED),
        accel: GUST,
        ticks,
    }
}

/// The gust's first period, seen between a flight without it (`a`) and one with it
/// (`b`) at tick `k` (one period after it began to act): the gusted drone's velocity
/// changed by exactly accel · dt and its position by accel · dt² / 2, its attitude not at
/// all, and no other drone changed.
fn assert_one_gust_period(a: &RunLog, b: &RunLog, k: u64, dt: f64) {
    let (fa, fb) = (at(a, k), at(b, k));
    let gust = Vec3::from(GUST);
    for i in 0..fa.states.len() {
        let (sa, sb) = (&fa.states[i], &fb.states[i]);
        if i != GUSTED {
            assert_eq!(sa, sb, "tick {k}: drone {i} felt another drone's gust");
            continue;
        }
        let dv = v(sb) - v(sa);
        let dp = p(sb) - p(sa);
        assert!(
            (dv - gust * dt).amax() < 1e-12,
            "tick {k}: Δv = {dv:?}, want accel·dt = {:?}",
            gust * dt
        );
        assert!(
            (dp - gust * (0.5 * dt * dt)).amax() < 1e-12,
            "tick {k}: Δp = {dp:?}, want accel·dt²/2 = {:?}",
            gust * (0.5 * dt * dt)
        );
        assert_eq!(sa[6..], sb[6..], "tick {k}: the gust turned the drone");
    }
}

#[test]
fn a_wind_gust_adds_exactly_its_acceleration_during_its_window() {
    let base = scratch(&run_id("gust"));
    let s = tiny(400);
    let plan = plan_scenario(&s, false).expect("plan");
    let dt = s.simulation.dt;
    let clean_dir = base.join("clean");
    let clean = sequential(&s, Some(&plan), &clean_dir);
    let s = s
        .edited(|s| s.faults = vec![gust_fault(GUST_WINDOW)])
        .expect("valid");
    let gusted = in_process_layouts_agree(&s, &plan, &base.join("gust"));
    let gust_dir = base.join("gust").join("sequential");
    assert_ne!(clean.hash, gusted.hash, "the gust had no effect");
    let (clean_log, gust_log) = (log(&clean_dir), log(&gust_dir));
    // The gust acts on the period that starts at its first tick: the states of that
    // tick are untouched, the next tick's differ.
    assert_eq!(
        first_difference(&clean_log, &gust_log),
        Some((GUST_WINDOW[0] + 1, GUSTED))
    );
    assert_one_gust_period(&clean_log, &gust_log, GUST_WINDOW[0] + 1, dt);

    // The window ends where it says: one tick longer acts on one more period, first
    // seen one tick after the shorter window's end.
    let longer = s
        .clone()
        .edited(|l| l.faults = vec![gust_fault([GUST_WINDOW[0], GUST_WINDOW[1] + 1])])
        .expect("valid");
    let longer_dir = base.join("longer");
    sequential(&longer, Some(&plan), &longer_dir);
    let longer_log = log(&longer_dir);
    assert_eq!(
        first_difference(&gust_log, &longer_log),
        Some((GUST_WINDOW[1] + 1, GUSTED))
    );
    assert_one_gust_period(&gust_log, &longer_log, GUST_WINDOW[1] + 1, dt);
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn noise_and_gusts_on_every_drone_fly_the_same_as_processes() {
    // Both faults without a drone (every drone), as 1 + 4 processes: the plant process
    // draws the same noise and applies the same gusts as the sequential loop.
    let run = run_id("noisegust");
    let base = scratch(&run);
    let run2 = run.clone();
    watchdog(&run, Duration::from_secs(180), move || {
        let mut s = tiny(300).into_inner();
        s.faults = vec![
            noise_fault(None),
            Fault::WindGust {
                drone: None,
                accel: GUST,
                ticks: [50, 200],
            },
        ];
        let s = s.validated().expect("valid faults");
        let plan = plan_scenario(&s, false).expect("plan");
        let seq_dir = base.join("sequential");
        let seq = sequential(&s, Some(&plan), &seq_dir);
        agrees_with::<Processes>(
            "sequential vs processes",
            &s,
            &plan,
            (&seq_dir, &seq),
            &base.join("processes"),
            &run2,
        );
        let clean = s.clone().edited(|c| c.faults.clear()).expect("valid");
        let clean_summary = sequential(&clean, Some(&plan), &base.join("clean"));
        assert_ne!(clean_summary.hash, seq.hash, "the faults had no effect");
        let _ = std::fs::remove_dir_all(&base);
    });
}

// --- on_drone_loss ---------------------------------------------------------------

/// The drone that is lost.
const LOST: usize = 0;
/// The tick it crashes at (and is declared lost at): t = 1 s, the formation at 1.35 m/s.
const LOSS_TICK: u64 = 500;
/// The drone flying behind it, through where it was lost.
const RUNNER: usize = 1;

/// Three drones flying along +x: drone 0 at the leader, drone 1 (the runner) 2.5 m
/// behind it and 0.2 m aside, drone 2 beside drone 0; all pinned, all within R_d of
/// each other at the start. Drone 0 crashes at t = 1 s; the formation flies on, so the
/// runner's slot passes 0.2 m from where drone 0 was lost 1.5 s later.
fn loss_scenario(policy: OnDroneLoss) -> ValidScenario {
    let policy = match policy {
        OnDroneLoss::Fall => "fall",
        OnDroneLoss::Hover => "hover",
        OnDroneLoss::Remove => "remove",
    };
    let toml = format!(
        r#"name = "loss"
[simulation]
dt = 0.002
duration_s = 3.5
log_every = 1
settle_s = 0.1
on_drone_loss = "{policy}"

[graph]
edges = [{{ a = 0, b = 1 }}, {{ a = 1, b = 2 }}, {{ a = 0, b = 2 }}]
pinning = [1.0, 1.0, 1.0]

[[drones]]
offset = [0.0, 0.0, 0.0]
[[drones]]
offset = [2.5, 0.2, 0.0]
[[drones]]
offset = [0.0, 2.5, 0.0]

[airspace]
min = [-30.0, -30.0, 0.0]
max = [60.0, 30.0, 15.0]

[leader]
waypoints = [[2.0, 0.0, 5.0], [6.0, 0.0, 5.0], [10.0, 0.0, 5.0], [14.0, 0.0, 5.0]]
a_max = 4.0

[[faults]]
kind = "crash"
drone = {LOST}
tick = {LOSS_TICK}
"#
    );
    Scenario::from_toml(&toml, "loss scenario").expect("valid loss scenario")
}

/// Fly the loss scenario under `policy` in every in-process layout; returns the
/// sequential summary and log.
fn fly_loss(policy: OnDroneLoss, plan: &Plan, base: &Path) -> (Summary, RunLog) {
    let s = loss_scenario(policy);
    let summary = in_process_layouts_agree(&s, plan, base);
    assert_eq!(summary.lost_drones, vec![LOST as u32]);
    let lost: Vec<_> = summary
        .events
        .iter()
        .filter(|e| e.kind == EventKind::DroneLost)
        .collect();
    assert_eq!(lost.len(), 1);
    assert_eq!(
        (lost[0].tick, lost[0].drone),
        (LOSS_TICK, Some(LOST as u32))
    );
    (summary, log(&base.join("sequential")))
}

/// The runner's closest approach to the point `q`, after the loss: (distance, tick).
fn closest_after_loss(log: &RunLog, q: Vec3) -> (f64, u64) {
    log.frames
        .iter()
        .filter(|f| f.tick >= LOSS_TICK)
        .map(|f| ((p(&f.states[RUNNER]) - q).norm(), f.tick))
        .fold((f64::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a })
}

/// Under every policy the neighbours of the lost drone use its last share at the tick
/// it is lost and drop it from the next tick on.
fn assert_neighbours_stop_using_it(log: &RunLog) {
    for i in [RUNNER, 2] {
        let used = |k: u64| at(log, k).commands[i].telemetry.neighbours_used;
        assert_eq!(used(LOSS_TICK - 1), 2, "drone {i} before the loss");
        assert_eq!(used(LOSS_TICK), 2, "drone {i} at the loss: the last share");
        for k in (LOSS_TICK + 1)..log.ticks {
            assert_eq!(
                used(k),
                1,
                "drone {i} at tick {k} still uses the lost drone"
            );
        }
    }
}

#[test]
fn only_a_removed_drone_leaves_the_perception_of_its_neighbours() {
    // The plant's frames right after the loss, under each policy: the lost drone is no
    // longer alive for its neighbours (they stop using its shares), but it is still a
    // perceived body unless it was removed.
    for policy in [OnDroneLoss::Fall, OnDroneLoss::Hover, OnDroneLoss::Remove] {
        let s = loss_scenario(policy);
        let mut plant = Plant::new(&s.params());
        let sees_lost = |plant: &Plant, i: usize| {
            plant
                .frame(i)
                .perceived_drones()
                .iter()
                .any(|d| d.id as usize == LOST)
        };
        for i in [RUNNER, 2] {
            assert!(
                sees_lost(&plant, i),
                "{policy:?}: drone {i} before the loss"
            );
            // Neighbour lists are sorted: drone 0 is bit 0 of both neighbours' lists.
            assert_eq!(plant.frame(i).neighbour_alive & 1, 1);
        }
        plant.mark_lost(LOST);
        assert!(!plant.alive()[LOST]);
        assert_eq!(plant.present()[LOST], policy != OnDroneLoss::Remove);
        for i in [RUNNER, 2] {
            assert_eq!(
                sees_lost(&plant, i),
                policy != OnDroneLoss::Remove,
                "{policy:?}: does drone {i} perceive the lost drone?"
            );
            assert_eq!(
                plant.frame(i).neighbour_alive & 1,
                0,
                "{policy:?}: drone {i} is still told its lost neighbour is alive"
            );
        }
    }
}

#[test]
fn a_hovering_lost_drone_holds_its_place_and_stays_an_obstacle() {
    let base = scratch(&run_id("hover"));
    let s = loss_scenario(OnDroneLoss::Hover);
    let plan = plan_scenario(&s, false).expect("plan");
    let (hover, log) = fly_loss(OnDroneLoss::Hover, &plan, &base.join("hover"));
    assert_neighbours_stop_using_it(&log);
    // It was flying until the loss ...
    let before = at(&log, LOSS_TICK - 1).states[LOST];
    assert!(
        v(&before).norm() > 0.05,
        "drone 0 was not moving: {before:?}"
    );
    // ... and from the loss on it holds the position and attitude it had, at rest.
    let held = at(&log, LOSS_TICK).states[LOST];
    for f in log.frames.iter().filter(|f| f.tick >= LOSS_TICK) {
        let st = &f.states[LOST];
        assert_eq!(st[0..3], held[0..3], "tick {}: it moved", f.tick);
        assert_eq!(st[6..9], held[6..9], "tick {}: it turned", f.tick);
        assert!(
            st[3..6].iter().chain(&st[9..12]).all(|x| *x == 0.0),
            "tick {}: it is not at rest: {st:?}",
            f.tick
        );
    }
    // Where it was lost is where it had flown to: held, not reset.
    assert!((p(&held) - p(&before)).norm() < 0.01);

    // It is an obstacle: the runner, whose slot passes 0.2 m from it, is pushed off,
    // and that close pair counts in the separation metric.
    let (closest, tick) = closest_after_loss(&log, p(&held));
    assert!(
        closest > 0.35,
        "the runner came within {closest} m of the hovering drone at tick {tick}"
    );
    assert_eq!(hover.min_separation_pair, [LOST as u32, RUNNER as u32]);
    assert!(
        (hover.min_separation_m - closest).abs() < 1e-9,
        "min separation {} m is not the runner's pass at {closest} m",
        hover.min_separation_m
    );
    assert!(hover.min_separation_t_s > LOSS_TICK as f64 * s.simulation.dt);

    // A falling drone, by contrast, does not hold its place.
    let (_, fall) = fly_loss(OnDroneLoss::Fall, &plan, &base.join("fall"));
    let fallen = at(&fall, fall.ticks - 1).states[LOST];
    assert!(
        fallen[2] < 0.5 * held[2],
        "a falling drone is at z = {} m",
        fallen[2]
    );
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_removed_lost_drone_is_neither_perceived_nor_counted() {
    let base = scratch(&run_id("remove"));
    let s = loss_scenario(OnDroneLoss::Remove);
    let plan = plan_scenario(&s, false).expect("plan");
    let (removed, log) = fly_loss(OnDroneLoss::Remove, &plan, &base.join("remove"));
    assert_neighbours_stop_using_it(&log);
    let gone_at = p(&at(&log, LOSS_TICK).states[LOST]);

    // Not perceived: the runner flies straight through where it left the world (its
    // slot passes 0.2 m away), well inside R_s ...
    let (closest, tick) = closest_after_loss(&log, gone_at);
    assert!(
        closest < 0.3,
        "the runner kept {closest} m (tick {tick}) from a drone that left the world"
    );
    assert!(closest < s.apf.r_s);
    // ... and not counted: that pass is neither the minimum separation nor a violation.
    assert_eq!(removed.rs_violations, 0, "{removed}");
    assert!(
        removed.min_separation_m > 2.0,
        "min separation {} m (pair {:?}) counts the removed drone",
        removed.min_separation_m,
        removed.min_separation_pair
    );
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn hover_and_remove_fly_the_same_as_processes() {
    // The crash is real here (the drone process aborts); the plant process applies the
    // policy to its body as the sequential loop does.
    let run = run_id("lossprocs");
    let base = scratch(&run);
    let run2 = run.clone();
    watchdog(&run, Duration::from_secs(240), move || {
        let plan = plan_scenario(&loss_scenario(OnDroneLoss::Hover), false).expect("plan");
        let mut hashes = Vec::new();
        for policy in [OnDroneLoss::Hover, OnDroneLoss::Remove] {
            let s = loss_scenario(policy);
            let name = format!("{policy:?}").to_lowercase();
            let seq_dir = base.join(format!("{name}-sequential"));
            let seq = sequential(&s, Some(&plan), &seq_dir);
            let procs = agrees_with::<Processes>(
                &format!("{name}: sequential vs processes"),
                &s,
                &plan,
                (&seq_dir, &seq),
                &base.join(format!("{name}-processes")),
                &run2,
            );
            assert_eq!(procs.summary.lost_drones, vec![LOST as u32]);
            hashes.push(seq.hash);
        }
        assert_ne!(
            hashes[0], hashes[1],
            "hover and remove flew the same flight"
        );
        let _ = std::fs::remove_dir_all(&base);
    });
}
