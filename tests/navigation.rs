//! Contract of navigation and the failsafes (docs/sensors.md §6–7), on the small show:
//! drones that lose RTK corrections fall to float and their positioning failsafe fires
//! on them alone, with an event each and the failsafe colour on their LEDs, and the
//! run completes; with `continue` instead, their drift from the design grows while
//! they fly on float; a geofence breach ends in the configured action (a landing with
//! the motors off, or only a report); and the flown check reports the estimate's error
//! apart from the drift. (The same flight in every layout: `tests/processes.rs`.)

mod common;
mod flying;

use common::{TempDir, repo};
use flying::{log, sequential};
use swarmshow::config::{NavMode, NavigationConfig, ValidScenario};
use swarmshow::faults::Fault;
use swarmshow::log::EventKind;
use swarmshow::msg::failsafe as fs;
use swarmshow::show::files::check_run;
use swarmshow::show::fly::load_scenario;
use swarmshow::workers::Workers;

fn small_wind() -> ValidScenario {
    load_scenario(&repo().join("config/shows/small_wind.toml"), Workers::Here)
        .expect("show scenario")
        .0
}

/// The drones whose corrections are lost, and the window (t = 16–28 s: the wall's
/// transition and hold; the receivers bridge 3 s here, so float from 19 s).
const LOSING: [usize; 2] = [3, 7];
const OUTAGE: [u64; 2] = [8_000, 14_000];

fn outage(action: &str) -> ValidScenario {
    let action = match action {
        "hold" => swarmshow::config::FlightAction::Hold,
        _ => swarmshow::config::FlightAction::Continue,
    };
    small_wind()
        .edited(|s| {
            let mut nav = NavigationConfig {
                mode: NavMode::RtkFixed,
                ..NavigationConfig::default()
            };
            nav.gnss.outage.fixed_to_float_s = 3.0;
            s.navigation = Some(nav);
            let mut f = s.failsafe.clone().unwrap_or_default();
            f.positioning.action = action;
            s.failsafe = Some(f);
            s.simulation.log_every = 5;
            for &d in &LOSING {
                s.faults.push(Fault::RtkLoss {
                    drone: Some(d),
                    ticks: OUTAGE,
                });
            }
        })
        .expect("valid outage scenario")
}

#[test]
fn an_rtk_outage_fires_the_positioning_failsafe_on_the_drones_that_lose_the_fix() {
    let tmp = TempDir::new("nav-outage-hold");
    let s = outage("hold");
    let summary = sequential(&s, None, &tmp.0);
    let ticks = summary.ticks;
    assert!(ticks > OUTAGE[1], "the run completes: {ticks} ticks");
    // Exactly the two drones, once each, positioning → hold, 3 s + 2 s grace (+ the
    // 0.12 s latency of the solution that first said float) after the loss.
    let mut fired: Vec<(u32, &str, &str)> = summary
        .failsafes
        .iter()
        .map(|r| (r.drone, r.kind.as_str(), r.action.as_str()))
        .collect();
    fired.sort();
    assert_eq!(
        fired,
        vec![(3, "positioning", "hold"), (7, "positioning", "hold")],
        "{:?}",
        summary.failsafes
    );
    for r in &summary.failsafes {
        let expected = OUTAGE[0] as f64 * 0.002 + 3.0 + 2.0 + 0.12;
        assert!(
            (r.t_s - expected).abs() < 0.01,
            "{r:?}: expected t ≈ {expected}"
        );
    }
    let events: Vec<_> = summary
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Failsafe)
        .collect();
    assert_eq!(events.len(), 2);
    assert!(
        events
            .iter()
            .all(|e| e.detail.contains("positioning rtk_float") && e.detail.contains("hold")),
        "{events:?}"
    );
    // LEDs: the failsafe colour on the two from the tick they fired, never elsewhere.
    let log = log(&tmp.0);
    let fired_tick = events[0].tick;
    let mut held_frames = 0;
    for f in &log.frames {
        for (i, c) in f.commands.iter().enumerate() {
            let t = &c.telemetry;
            let magenta = t.led == [255, 0, 255, 0];
            if LOSING.contains(&i) && f.tick >= fired_tick && f.alive[i] {
                assert!(magenta, "drone {i} at tick {}: led {:?}", f.tick, t.led);
                assert_eq!(t.failsafe_action, fs::ACTION_HOLD);
                held_frames += 1;
            } else {
                assert!(
                    !magenta,
                    "drone {i} at tick {} shows the failsafe colour",
                    f.tick
                );
                assert_eq!(t.failsafe, 0, "drone {i} at tick {}", f.tick);
            }
        }
    }
    assert!(held_frames > 100);
    // The estimate reports the float mode it flew on during the outage.
    let float_frame = log
        .frames
        .iter()
        .find(|f| f.tick > 10_000)
        .expect("a frame in the outage");
    assert_eq!(
        float_frame.commands[3].telemetry.nav_mode,
        swarmshow::msg::nav_mode::RTK_FLOAT
    );
    assert_eq!(
        float_frame.commands[0].telemetry.nav_mode,
        swarmshow::msg::nav_mode::RTK_FIXED
    );
}

#[test]
fn with_continue_the_drones_that_lose_the_fix_fly_on_and_drift_more() {
    let tmp = TempDir::new("nav-outage-continue");
    let summary = sequential(&outage("continue"), None, &tmp.0);
    assert_eq!(summary.failsafes.len(), 2);
    assert!(summary.failsafes.iter().all(|r| r.action == "continue"));
    let flown = swarmshow::show::flown::FlownShow::from_run(&tmp.0).expect("flown show");
    // RMS drift of the losing drones before the loss (t = 10–16 s) and on float
    // (t = 21–28 s).
    let rms = |i: usize, from: f64, to: f64| {
        let (mut s, mut n) = (0.0, 0);
        for (k, &t) in flown.times.iter().enumerate() {
            if t >= from && t < to {
                s += (flown.positions[k][i] - flown.designed(i, t)).norm_squared();
                n += 1;
            }
        }
        (s / f64::from(n)).sqrt()
    };
    for &i in &LOSING {
        let (before, during) = (rms(i, 10.0, 16.0), rms(i, 21.0, 28.0));
        assert!(
            during > 3.0 * before,
            "drone {i}: drift RMS {before:.4} m before, {during:.4} m on float"
        );
        assert!(flown.failsafe_action(i, 25.0) == fs::ACTION_CONTINUE);
    }
    let (_, drift) = check_run(&tmp.0, |l| l, 4.0, Workers::Here, &mut |_, _| {}).expect("check");
    assert_eq!(drift.navigation, "rtk_fixed");
    assert!(
        drift.estimate_error_rms_m > 0.0 && drift.estimate_error_max_m > drift.estimate_error_rms_m
    );
    assert!(drift.to_string().contains("estimate error"), "{drift}");
}

fn geofenced(action: swarmshow::config::FenceAction) -> ValidScenario {
    small_wind()
        .edited(|s| {
            let mut f = s.failsafe.clone().unwrap_or_default();
            // The sphere reaches 21.6 m: the drones at its top break an 18 m ceiling.
            f.geofence.ceiling_m = Some(18.0);
            f.geofence.action = action;
            s.failsafe = Some(f);
            s.simulation.log_every = 5;
        })
        .expect("valid geofence scenario")
}

#[test]
fn a_geofence_breach_ends_in_the_configured_action() {
    use swarmshow::config::FenceAction;
    let tmp = TempDir::new("nav-fence-land");
    let summary = sequential(&geofenced(FenceAction::Land), None, &tmp.0);
    let breached: Vec<u32> = summary
        .failsafes
        .iter()
        .filter(|r| r.kind == "geofence")
        .map(|r| r.drone)
        .collect();
    assert!(!breached.is_empty(), "{:?}", summary.failsafes);
    assert!(summary.failsafes.iter().all(|r| r.action == "land"));
    let landed_log = log(&tmp.0);
    let last = landed_log.frames.last().expect("frames");
    for &d in &breached {
        let d = d as usize;
        let t = &last.commands[d].telemetry;
        assert_eq!(t.failsafe_action, fs::ACTION_LANDED, "drone {d}");
        assert_eq!(last.commands[d].thrust, 0.0, "drone {d}: motors off");
        assert!(
            last.states[d][2] < 0.05,
            "drone {d} at z = {}",
            last.states[d][2]
        );
        // Above the ceiling only briefly: it broke it, then descended.
        let highest = landed_log
            .frames
            .iter()
            .map(|f| f.states[d][2])
            .fold(f64::MIN, f64::max);
        assert!(highest < 18.0 + 1.0, "drone {d} climbed to {highest}");
    }
    // Reported only: the same drones fire, and fly the show to its end.
    let tmp2 = TempDir::new("nav-fence-report");
    let reported = sequential(&geofenced(FenceAction::Report), None, &tmp2.0);
    let mut again: Vec<u32> = reported.failsafes.iter().map(|r| r.drone).collect();
    let mut first = breached.clone();
    again.sort();
    first.sort();
    assert_eq!(again, first);
    assert!(reported.failsafes.iter().all(|r| r.action == "report"));
    let log2 = log(&tmp2.0);
    let highest = log2
        .frames
        .iter()
        .flat_map(|f| first.iter().map(move |&d| f.states[d as usize][2]))
        .fold(f64::MIN, f64::max);
    assert!(
        highest > 21.0,
        "reporting drones fly on to the sphere's top: {highest}"
    );
}

#[test]
fn sensor_noise_and_rtk_loss_are_refused_in_the_wrong_navigation_mode() {
    let e = small_wind()
        .edited(|s| {
            s.faults.push(Fault::RtkLoss {
                drone: None,
                ticks: [0, 10],
            })
        })
        .expect_err("rtk_loss without sensors");
    assert!(e.to_string().contains("rtk_loss needs the sensors"), "{e}");
    let e = small_wind()
        .edited(|s| {
            s.navigation = Some(NavigationConfig {
                mode: NavMode::RtkFixed,
                ..NavigationConfig::default()
            });
            s.faults.push(Fault::SensorNoise {
                drone: None,
                position_m: 0.1,
                velocity_m_s: 0.0,
                attitude_rad: 0.0,
                rate_rad_s: 0.0,
                ticks: None,
            })
        })
        .expect_err("sensor_noise with sensors");
    assert!(e.to_string().contains("faults[0].kind"), "{e}");
    let e = small_wind()
        .edited(|s| {
            let mut nav = NavigationConfig {
                mode: NavMode::RtkFixed,
                ..NavigationConfig::default()
            };
            nav.gnss.rate_hz = 7.0;
            s.navigation = Some(nav);
        })
        .expect_err("a GNSS period that is not whole ticks");
    assert!(e.to_string().contains("navigation.gnss.rate_hz"), "{e}");
    // A receiver that never fixes, and a failsafe that requires it fixed: every drone
    // would hold at takeoff; refused, naming the field.
    let e = small_wind()
        .edited(|s| {
            s.navigation = Some(NavigationConfig {
                mode: NavMode::RtkFloat,
                ..NavigationConfig::default()
            });
        })
        .expect_err("require better than the mode reaches");
    assert!(
        e.to_string().contains("failsafe.positioning.require"),
        "{e}"
    );
    // In truth mode the GNSS defaults play no part: a control period the 10 Hz epoch
    // is no whole multiple of is accepted as before.
    small_wind()
        .edited(|s| s.simulation.dt = 0.003)
        .expect("truth mode at dt = 0.003");
}
