//! Contract of a flown show: in calm air with feedforward every drone of the small
//! show stays within a drift bound and the flight passes the safety check; under a
//! steady wind the translational observer cuts the hold drift of the paper's law
//! (with feedforward); every drone reports the LED colour of its design; a drone that
//! crashes mid-show goes dark from the tick it is lost while the others go on and keep
//! the minimum distance. (The same flight in every layout: `tests/processes.rs`.)

mod common;
mod flying;

use common::{TempDir, repo};
use flying::sequential;
use swarmshow::config::ValidScenario;
use swarmshow::faults::Fault;
use swarmshow::show::files::check_run;
use swarmshow::show::flown::FlownShow;
use swarmshow::show::fly::load_scenario;
use swarmshow::workers::Workers;

fn scenario(name: &str) -> ValidScenario {
    load_scenario(&repo().join("config/shows").join(name), Workers::Here)
        .expect("show scenario")
        .0
}

/// Measured 0.007 m (release, seed 1); the bound leaves room for other seeds and
/// platforms while staying far below any show tolerance.
const CALM_DRIFT_BOUND_M: f64 = 0.05;

#[test]
fn calm_show_stays_within_the_drift_bound_and_passes_the_check() {
    let tmp = TempDir::new("show-calm");
    sequential(&scenario("small_calm.toml"), None, &tmp.0);
    let (report, drift) =
        check_run(&tmp.0, |l| l, 4.0, Workers::Here, &mut |_, _| {}).expect("check");
    for d in &drift.drones {
        assert!(
            d.all.max_m < CALM_DRIFT_BOUND_M,
            "{} drifts {:.4} m at t = {:.2} s (bound {CALM_DRIFT_BOUND_M} m)",
            d.drone,
            d.all.max_m,
            d.all.t_max_s
        );
        assert!(d.holds.frames > 0 && d.transitions.frames > 0);
    }
    assert!(report.passed(), "{report}");
    assert!(drift.over_limit.is_empty());
}

/// The example show (100 drones) flown under the wind scenario (steady wind, gusts, the
/// paper's attitude disturbance) with feedforward and the translational observer, the
/// README's flown example: designed 5 % inside its limits, it passes the check it was
/// designed against with no violation (designed at the limits, it broke the vertical
/// speed limit 25 times by up to 0.007 m/s).
#[test]
fn the_example_show_flown_under_wind_passes_the_check() {
    let tmp = TempDir::new("show-example-wind");
    let s = scenario("example_wind.toml");
    assert_eq!(s.n(), 100);
    sequential(&s, None, &tmp.0);
    let (report, _) = check_run(&tmp.0, |l| l, 4.0, Workers::Here, &mut |_, _| {}).expect("check");
    assert!(report.frames > 900, "{report}");
    assert!(report.passed(), "{report}");
}

#[test]
fn translational_observer_cuts_the_hold_drift_under_steady_wind() {
    let tmp = TempDir::new("show-wind");
    let with = scenario("small_wind.toml");
    let without = with
        .clone()
        .edited(|w| {
            w.control.translational_observer_rad_s = None;
            w.name = "small_wind_no_observer".into();
        })
        .expect("valid");
    let (a, b) = (tmp.0.join("observer"), tmp.0.join("paper_law"));
    sequential(&with, None, &a);
    sequential(&without, None, &b);
    let da = FlownShow::from_run(&a).expect("read").drift();
    let db = FlownShow::from_run(&b).expect("read").drift();
    // The paper's law holds an offset of about |w|/K1 = 0.67/2 ≈ 0.3 m per axis scale;
    // the observer learns w within seconds and removes it.
    assert!(
        da.holds_rms_m < 0.25 * db.holds_rms_m,
        "hold drift RMS: {:.4} m with the observer, {:.4} m with the paper's law + feedforward",
        da.holds_rms_m,
        db.holds_rms_m
    );
    assert!(
        db.holds_rms_m > 0.05,
        "the wind must matter: {:.4} m",
        db.holds_rms_m
    );
}

#[test]
fn drones_report_their_designed_led_colour() {
    let tmp = TempDir::new("show-led");
    sequential(&scenario("small_calm.toml"), None, &tmp.0);
    let flown = FlownShow::from_run(&tmp.0).expect("read");
    let mut lit = 0;
    for (k, &t) in flown.times.iter().enumerate() {
        for i in 0..flown.design.len() {
            assert_eq!(
                flown.leds[k][i],
                flown.design.colour(i, t),
                "drone {i} at t = {t}"
            );
            lit += usize::from(flown.leds[k][i] != [0, 0, 0]);
        }
    }
    assert!(lit > 0);
}

#[test]
fn a_drone_crashing_mid_show_goes_dark_and_the_others_keep_their_distance() {
    let tmp = TempDir::new("show-crash");
    // Drone 5 crashes during the ring's hold (t ≈ 30 s).
    let tick = 15_000;
    let s = scenario("small_calm.toml")
        .edited(|s| s.faults.push(Fault::Crash { drone: 5, tick }))
        .expect("valid");
    sequential(&s, None, &tmp.0);
    let flown = FlownShow::from_run(&tmp.0).expect("read");
    let dt = 0.002;
    for (k, &t) in flown.times.iter().enumerate() {
        if t >= tick as f64 * dt {
            assert!(!flown.alive[k][5], "drone 5 alive at t = {t}");
            assert_eq!(flown.leds[k][5], [0, 0, 0], "drone 5 lit at t = {t}");
        }
    }
    let (report, _) = check_run(&tmp.0, |l| l, 4.0, Workers::Here, &mut |_, _| {}).expect("check");
    let lost = flown.design.names[5].clone();
    for v in report
        .violations
        .iter()
        .filter(|v| v.check == "min_distance")
    {
        assert!(
            v.drones.contains(&lost),
            "live drones {:?} came {:.3} m apart",
            v.drones,
            v.worst
        );
    }
}

/// Export → import of a flown run gives the flown samples back (positions to the
/// exporter's millimetre, colours exactly).
#[test]
fn exported_flight_reads_back_as_the_flown_samples() {
    let tmp = TempDir::new("show-export");
    let run = tmp.0.join("run");
    sequential(&scenario("small_wind.toml"), None, &run);
    let zip = tmp.0.join("flown.zip");
    let n = swarmshow::show::files::export_run(&run, &zip, 4.0, false).expect("export");
    assert_eq!(n, 16);
    let read = swarmshow::show::skybrush::read_zip(&zip).expect("read back");
    let flown = FlownShow::from_run(&run).expect("read run").to_samples(4.0);
    assert_eq!(read.len(), flown.len());
    for (r, f) in read.iter().zip(&flown) {
        assert_eq!(r.name, f.name);
        assert_eq!(r.times_ms, f.times_ms);
        assert_eq!(r.colours, f.colours, "{}", r.name);
        for (a, b) in r.positions.iter().zip(&f.positions) {
            for k in 0..3 {
                assert!(
                    (a[k] - b[k]).abs() <= 0.0005 + 1e-12,
                    "{}: {a:?} vs {b:?}",
                    r.name
                );
            }
        }
    }
    // The designed export is the design, not the flight.
    let designed = tmp.0.join("designed.zip");
    swarmshow::show::files::export_run(&run, &designed, 4.0, true).expect("export");
    assert!(std::fs::read(&designed).expect("zip") != std::fs::read(&zip).expect("zip"));
}

/// With spares, the nearest takes a crashed drone's slot: recorded as an event, in the
/// slot at the time the takeover states (the shortest move within the limits), within
/// the calm drift bound of the slot 5 s later and to the end, with the slot's colour.
/// (The spare arrives at rest where the slot is; here the slot is in a transition
/// then, so the spare starts a few cm behind it: 0.053 m 3 s after arriving.)
#[test]
fn a_spare_takes_the_slot_of_a_crashed_drone() {
    let tmp = TempDir::new("show-spare");
    let s = scenario("small_spare.toml");
    assert_eq!(s.n(), 18, "16 show drones + 2 spares");
    sequential(&s, None, &tmp.0);
    let flown = FlownShow::from_run(&tmp.0).expect("read");
    let (spare, tk) = flown
        .takeovers
        .iter()
        .enumerate()
        .find_map(|(i, t)| t.as_ref().map(|t| (i, t.clone())))
        .expect("a spare took the slot");
    assert!(flown.design.is_spare(spare));
    let loss_t = 15_000.0 * 0.002;
    assert!(tk.lead.t0() > loss_t && tk.lead.t0() < loss_t + 0.01);
    // The slot is taken within the shortest move the limits allow (quantised to 0.25 s).
    assert!(
        tk.arrive_s - tk.lead.t0() < 12.0,
        "{} s",
        tk.arrive_s - tk.lead.t0()
    );
    let mut checked = 0;
    for (k, &t) in flown.times.iter().enumerate() {
        if t >= tk.arrive_s + 5.0 && t <= flown.design.duration_s {
            let d = (flown.positions[k][spare] - tk.at(t).p).norm();
            assert!(
                d < CALM_DRIFT_BOUND_M,
                "spare {d:.3} m off the slot at t = {t}"
            );
            assert_eq!(flown.leds[k][spare], tk.led(t), "spare LED at t = {t}");
            checked += 1;
        }
        if t < tk.arrive_s {
            assert_eq!(flown.leds[k][spare], [0, 0, 0], "spare lit before arriving");
        }
    }
    assert!(checked > 100, "{checked} frames in the slot");
}

/// `swarmshow analyze` measures a show run against its design (and a spare, once it has
/// taken a slot, against its takeover), as the plant's every-tick metrics do: the
/// logged frames are a subset of the plant's ticks with the same desired positions, so
/// their settled maximum is at most the plant's and, the error being smooth, close to
/// it. Against the leader's path minus the offsets it would be metres off.
#[test]
fn analyze_measures_a_show_run_against_its_design() {
    let tmp = TempDir::new("show-analyze");
    sequential(&scenario("small_spare.toml"), None, &tmp.0);
    let data = swarmshow::analysis::RunData::load(&tmp.0).expect("load the run");
    assert!(data.is_show());
    let analysis = swarmshow::analysis::analyze_data(&data);
    assert_eq!(
        analysis.run.reference,
        swarmshow::analysis::Reference::ShowDesign
    );
    let plant = data.every_tick.as_ref().expect("summary.json");
    let settled = &analysis.formation.overall_m.settled;
    let (max, rms) = (settled.max.expect("max"), settled.rms.expect("rms"));
    let plant_max = plant.max_formation_error_settled_m;
    let plant_rms = plant.rms_formation_error_m;
    eprintln!("settled max {max} m (plant {plant_max}), rms {rms} m (plant {plant_rms})");
    assert!(max <= plant_max * (1.0 + 1e-9), "{max} > plant {plant_max}");
    assert!(max >= 0.8 * plant_max, "{max} far below plant {plant_max}");
    assert!(
        (rms - plant_rms).abs() <= 0.1 * plant_rms,
        "{rms} vs plant {plant_rms}"
    );
    assert!(max < 1.0, "{max} m: not measured against the design");
}
