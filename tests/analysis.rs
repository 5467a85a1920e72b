//! Contract of the analysis layer (docs/design.md §3, §8): every metric of `analyze`
//! reproduces a known answer on a constructed log — two drones at known distances, an
//! obstacle passed at a known clearance, a known formation error in each window, a
//! known attitude error, a known disturbance against a known estimate, known control
//! effort and known Lyapunov values; a lost drone never counts; bad run directories are
//! refused with the file named; `plot_run` writes every SVG with axes and legends; and
//! `compare` flies the same table twice, with verdicts that follow their rules.

mod common;

use common::TempDir;
use std::path::Path;

use swarmshow::analysis::report::{Intruder, analyze_data};
use swarmshow::analysis::{AnalysisError, RunData, analyze, plot_run};
use swarmshow::compare::compare;
use swarmshow::config::{Scenario, ValidScenario};
use swarmshow::control::Strategy;
use swarmshow::files::PlanFile;
use swarmshow::log::{LogFrame, LogHeader, LogOrigin, Record, Recorder, RunLog};
use swarmshow::msg::Command;
use swarmshow::planning::{PathSample, Plan, make_plan};

fn config(name: &str) -> ValidScenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config")
        .join(name);
    Scenario::load(&path).expect("config file is valid")
}

// --- constructed logs --------------------------------------------------------------

const DT: f64 = 0.004;
const LOG_EVERY: u64 = 25;

/// Two drones with slots 5 m either side of a leader flying 10 m along x at z = 5,
/// settled from 1 s, a 2 s hold, and `extra` TOML (obstacles) appended.
fn scenario(strategy: Strategy, extra: &str) -> ValidScenario {
    let text = format!(
        r#"
name = "constructed"
[simulation]
dt = {DT}
log_every = {LOG_EVERY}
settle_s = 1.0
hold_s = 2.0
[control]
strategy = "{}"
k1_p = [5.0, 5.0, 2.0]
[apf]
eta = 0.7
r_s = 0.5
r_d = 3.0
[graph]
edges = [{{ a = 0, b = 1 }}]
pinning = [1.0, 1.0]
[[drones]]
offset = [0.0, -5.0, 0.0]
[[drones]]
offset = [0.0, 5.0, 0.0]
[airspace]
min = [-20.0, -20.0, 0.0]
max = [40.0, 20.0, 20.0]
[leader]
waypoints = [[0.0, 0.0, 5.0], [10.0, 0.0, 5.0]]
{extra}
"#,
        strategy.name()
    );
    Scenario::from_toml(&text, "constructed.toml").expect("valid constructed scenario")
}

fn plan(s: &ValidScenario) -> Plan {
    make_plan(
        &s.leader,
        None,
        &s.obstacles,
        &s.airspace,
        1,
        &mut |_, _| {},
    )
    .expect("plan")
}

/// What one drone looks like at one frame.
#[derive(Debug, Clone, Copy, Default)]
struct Sample {
    state: [f64; 12],
    command: Command,
    alive: bool,
    disturbance: [f64; 3],
}

/// A log with a frame every `LOG_EVERY` ticks up to the end of the hold; `f(k, t, i,
/// leader)` gives drone i at frame k.
fn log(
    s: &ValidScenario,
    plan: &Plan,
    f: impl Fn(usize, f64, usize, &PathSample) -> Sample,
) -> RunLog {
    let ticks = ((plan.duration() + s.simulation.hold_s) / DT).ceil() as u64;
    let frames = (0..ticks)
        .step_by(LOG_EVERY as usize)
        .enumerate()
        .map(|(k, tick)| {
            let t = tick as f64 * DT;
            let leader = plan.sample(t);
            let samples: Vec<Sample> = (0..s.n()).map(|i| f(k, t, i, &leader)).collect();
            LogFrame {
                tick,
                states: samples.iter().map(|x| x.state).collect(),
                commands: samples.iter().map(|x| x.command).collect(),
                alive: samples.iter().map(|x| x.alive).collect(),
                disturbance: samples.iter().map(|x| x.disturbance).collect(),
            }
        })
        .collect();
    RunLog {
        header: header(s, ticks),
        frames,
        events: Vec::new(),
        ticks,
        hash: 0x1234,
    }
}

fn header(s: &ValidScenario, ticks: u64) -> LogHeader {
    LogHeader {
        scenario_toml: s.to_toml(),
        seed: 1,
        drones: s.n() as u32,
        dt: DT,
        ticks,
        log_every: LOG_EVERY,
        layout: "sequential".into(),
        software_version: "test".into(),
        origin: LogOrigin::default(),
    }
}

/// Drone `i` exactly in its slot, level, at the leader's velocity.
fn in_slot(s: &ValidScenario, i: usize, leader: &PathSample) -> Sample {
    let o = s.drones[i].offset;
    let mut state = [0.0; 12];
    for a in 0..3 {
        state[a] = leader.p[a] - o[a];
        state[3 + a] = leader.v[a];
    }
    Sample {
        state,
        alive: true,
        ..Sample::default()
    }
}

fn data(s: ValidScenario, plan: Plan, log: RunLog) -> RunData {
    RunData::new(Path::new("constructed"), s.into_inner(), plan, log, None).expect("consistent log")
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + b.abs())
}

#[test]
fn separation_and_violations_of_two_drones_at_known_distances() {
    let s = scenario(Strategy::Proposed, "");
    let p = plan(&s);
    // Drone 1 sits on a fixed point; drone 0 at a scripted distance from it along x.
    let gaps = [2.0, 0.6, 0.4, 0.45, 0.8, 0.3, 1.0, 0.35];
    let log = log(&s, &p, |k, _, i, _| {
        let mut state = [0.0; 12];
        state[2] = 5.0;
        if i == 0 {
            state[0] = gaps.get(k).copied().unwrap_or(4.0);
        }
        Sample {
            state,
            alive: true,
            ..Sample::default()
        }
    });
    let frames = log.frames.len();
    let d = data(s, p, log);
    let a = analyze_data(&d);
    let frame_s = LOG_EVERY as f64 * DT;
    let c = a.safety.closest_pair.expect("two live drones");
    assert_eq!(c.drones, [0, 1]);
    assert!(close(c.distance_m, 0.3), "{c:?}");
    assert!(close(c.t_s, 5.0 * frame_s), "{c:?}");
    // Entries at frames 2 (0.4, 0.45 → out at 4) and 5 (0.3 → out at 6) and 7 (0.35 →
    // out at 8): three violations, 2 + 1 + 1 frames inside.
    let v = &a.safety.violations;
    assert_eq!(a.safety.drone_violations, 3, "{v:?}");
    assert_eq!(a.safety.obstacle_violations, 0);
    assert_eq!(v[0].other, Intruder::Drone(1));
    assert!(close(v[0].start_s, 2.0 * frame_s) && close(v[0].end_s, 4.0 * frame_s));
    assert!(close(v[0].duration_s, 2.0 * frame_s) && close(v[0].closest_m, 0.4));
    assert!(close(v[1].start_s, 5.0 * frame_s) && close(v[1].duration_s, frame_s));
    assert!(close(a.safety.violation_time_s, 4.0 * frame_s));
    assert!(
        frames > 8,
        "the script needs frames after its last violation"
    );
    assert!(a.safety.closest_obstacle.is_none(), "no obstacles");
    assert!(a.safety.every_tick.is_none(), "no summary.json");
}

#[test]
fn clearance_to_an_obstacle_passed_at_a_known_distance() {
    // A cylinder of radius 1 at (5, 6.2): drone 0's slot (P_0 − (0, −5, 0), so y = 5)
    // passes 0.2 m from its surface, inside R_s, and drone 1's (y = −5) far away.
    let s = scenario(
        Strategy::Proposed,
        "[[obstacles]]\ncenter = [5.0, 6.2]\nradius = 1.0\nz_max = 12.0\n",
    );
    let p = plan(&s);
    let log = log(&s, &p, |_, _, i, l| in_slot(&s, i, l));
    let d = data(s.clone(), p, log);
    let a = analyze_data(&d);
    let c = a.safety.closest_obstacle.expect("an obstacle");
    assert_eq!((c.drone, c.obstacle), (0, 0));
    // The frames sample the pass, so the closest frame is within one frame's travel
    // (≤ 0.1 s at ≤ 2 m/s) of the closest point: at most 0.2 m, at least 0.2 m.
    assert!(c.clearance_m >= 0.2 - 1e-9 && c.clearance_m < 0.25, "{c:?}");
    assert_eq!(a.safety.obstacle_violations, 1);
    let v = a.safety.violations[0];
    assert_eq!((v.drone, v.other), (0, Intruder::Obstacle(0)));
    assert!(v.duration_s > 0.0 && close(v.closest_m, c.clearance_m));
    assert_eq!(a.safety.drone_violations, 0);
    assert!(close(a.safety.closest_pair.unwrap().distance_m, 10.0));
}

#[test]
fn formation_error_in_each_window_and_a_lost_drone_does_not_count() {
    let s = scenario(Strategy::Proposed, "");
    let p = plan(&s);
    let end = p.duration();
    // Drone 0: 3 m off before settling, 1 m until the leader stops, 0.5 m in the hold
    // (along z, so K1 = 2 weighs it in L_formation). Drone 1 is lost from frame 10 on
    // and then 100 m off: it must not count.
    let err = |t: f64| {
        if t < 1.0 {
            3.0
        } else if t < end {
            1.0
        } else {
            0.5
        }
    };
    let log = log(&s, &p, |k, t, i, l| {
        let mut x = in_slot(&s, i, l);
        if i == 0 {
            x.state[2] += err(t);
        } else if k >= 10 {
            x.alive = false;
            x.state[0] += 100.0;
        }
        x
    });
    let times: Vec<f64> = log.frames.iter().map(|f| f.tick as f64 * DT).collect();
    let d = data(s, p, log);
    let a = analyze_data(&d);
    let f = &a.formation;
    // Expected values from the script: drone 0's samples in each window, plus drone 1's
    // (zero error) while alive.
    let rms = |xs: &[f64]| (xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64).sqrt();
    let e0: Vec<f64> = times.iter().map(|&t| err(t)).collect();
    let settled0: Vec<f64> = times
        .iter()
        .filter(|&&t| t >= 1.0)
        .map(|&t| err(t))
        .collect();
    let d0 = &f.per_drone[0].error_m;
    assert!(close(d0.whole.rms.unwrap(), rms(&e0)));
    assert!(close(d0.settled.rms.unwrap(), rms(&settled0)));
    assert!(close(d0.hold.rms.unwrap(), 0.5));
    assert!(close(d0.whole.max.unwrap(), 3.0) && close(d0.settled.max.unwrap(), 1.0));
    assert_eq!(f.per_drone[0].final_m, Some(0.5));
    let d1 = &f.per_drone[1].error_m;
    assert_eq!(d1.whole.samples, 10);
    assert!(close(d1.whole.max.unwrap(), 0.0));
    assert_eq!(d1.hold.samples, 0, "drone 1 is lost before the hold");
    // Overall: drone 0's samples and drone 1's ten zeros.
    let mut all = e0.clone();
    all.extend(std::iter::repeat_n(0.0, 10));
    assert!(close(f.overall_m.whole.rms.unwrap(), rms(&all)));
    assert!(
        close(f.final_m.unwrap(), 0.5),
        "the lost drone is not the worst"
    );
    // L_formation = ½ K1_z e² for drone 0 alone once drone 1 is lost (no U_rep: 10 m
    // apart, beyond R_d). Velocity errors are zero.
    let last = a.lyapunov.formation.unwrap().last;
    assert!(close(last, 0.5 * 2.0 * 0.25), "{last}");
}

#[test]
fn attitude_error_against_a_known_command() {
    let s = scenario(Strategy::Backstepping, "");
    let p = plan(&s);
    let (e_th, e_om) = ([0.01, -0.02, 0.0], [0.1, 0.0, -0.2]);
    let log = log(&s, &p, |_, t, i, l| {
        let mut x = in_slot(&s, i, l);
        // Any command; the attitude sits a fixed error away from it.
        let theta_d = [0.1 * t.sin(), -0.05 * t.cos(), 0.0];
        let omega_r = [0.3 * t, 0.0, 0.1];
        for a in 0..3 {
            x.state[6 + a] = theta_d[a] + e_th[a];
            x.state[9 + a] = omega_r[a] + e_om[a];
        }
        x.command.telemetry.theta_d = theta_d;
        x.command.telemetry.omega_r = omega_r;
        x.command.moments = [0.03, -0.04, 0.0];
        x.command.thrust = 12.0;
        x.command.telemetry.u_p = [3.0, 0.0, 4.0];
        x
    });
    let d = data(s, p, log);
    let a = analyze_data(&d);
    let att = a.attitude.as_ref().expect("6-DOF strategy");
    for (axis, e) in e_th.iter().enumerate() {
        assert!(close(att.per_axis_rad[axis].whole.rms.unwrap(), e.abs()));
        assert!(close(att.per_axis_rad[axis].hold.rms.unwrap(), e.abs()));
    }
    let norm = (0.01f64.powi(2) + 0.02f64.powi(2)).sqrt();
    assert!(close(att.overall_rad.settled.rms.unwrap(), norm));
    // L_attitude = ½ Σ (|Θ̃|² + |Ω̃|²) over two drones, at every frame.
    let l = a.lyapunov.attitude.expect("6-DOF strategy");
    let expect = 2.0 * 0.5 * (norm * norm + 0.01 + 0.04);
    assert!(close(l.last, expect) && close(l.max, expect), "{l:?}");
    assert!(
        l.non_increasing && l.rises == 0,
        "a constant is not rising: {l:?}"
    );
    // Control effort: |U^P| = 5, |τ_θ| = 0.04, T = 12.
    let eff = &a.effort;
    assert!(close(eff.u_p.whole.rms.unwrap(), 5.0));
    let m = eff.moments.as_ref().expect("6-DOF");
    assert!(close(m[1].whole.rms.unwrap(), 0.04) && close(m[2].whole.max.unwrap(), 0.0));
    assert!(close(eff.thrust.unwrap().settled.rms.unwrap(), 12.0));
    assert!(a.eso.is_none(), "backstepping has no observer");
    assert!(a.lyapunov.observer.is_none());
}

#[test]
fn point_mass_has_no_attitude_metrics() {
    let s = scenario(Strategy::ConsensusPointMass, "");
    let p = plan(&s);
    let log = log(&s, &p, |_, _, i, l| in_slot(&s, i, l));
    let a = analyze_data(&data(s, p, log));
    assert!(a.attitude.is_none() && a.eso.is_none() && a.effort.moments.is_none());
    assert!(a.lyapunov.attitude.is_none() && a.lyapunov.observer.is_none());
    assert!(close(a.formation.overall_m.whole.max.unwrap(), 0.0));
}

#[test]
fn eso_estimate_against_a_known_disturbance() {
    let s = scenario(Strategy::Proposed, "");
    let p = plan(&s);
    let err = [0.3, -0.4, 0.0];
    let log = log(&s, &p, |_, t, i, l| {
        let mut x = in_slot(&s, i, l);
        let dist = [2.0 + (3.0 * t).sin(), -1.0, 0.5];
        x.disturbance = dist;
        for a in 0..3 {
            x.command.telemetry.d_hat[a] = dist[a] - err[a];
        }
        // The observer's attitude and rate estimates are exact here.
        x.command.telemetry.theta_hat = [x.state[6], x.state[7], x.state[8]];
        x.command.telemetry.omega_hat = [x.state[9], x.state[10], x.state[11]];
        x
    });
    let d = data(s, p, log);
    let a = analyze_data(&d);
    let e = a.eso.as_ref().expect("proposed has the ESO");
    for (axis, want) in err.iter().enumerate() {
        assert!(close(e.error[axis].whole.rms.unwrap(), want.abs()));
        assert!(close(e.final_error[axis], want.abs()));
    }
    assert!(close(e.disturbance[1].hold.rms.unwrap(), 1.0));
    assert!(close(e.disturbance[2].whole.max.unwrap(), 0.5));
    // L_observer = ½ Σ |D − D̂|² = ½ · 2 drones · 0.25.
    let l = a.lyapunov.observer.expect("proposed has the ESO");
    assert!(close(l.initial, 0.25) && close(l.last, 0.25), "{l:?}");
}

#[test]
fn repulsive_potential_counts_each_pair_once() {
    // Drone 1 is held 1.2 m from drone 0 (inside R_d = 3, outside R_s = 0.5), both far
    // from every obstacle: Σ U_rep = ½ η (1/(d − R_s) − 1/(R_d − R_s))² once.
    let s = scenario(Strategy::BacksteppingApf, "");
    let p = plan(&s);
    let log = log(&s, &p, |_, _, i, l| {
        let mut x = in_slot(&s, 0, l);
        x.state[0] += 1.2 * i as f64;
        x
    });
    let a = analyze_data(&data(s, p, log));
    let u = 0.5 * 0.7 * (1.0f64 / (1.2 - 0.5) - 1.0 / (3.0 - 0.5)).powi(2);
    let rep = a.lyapunov.repulsive.unwrap();
    assert!(close(rep.max, u) && close(rep.last, u), "{rep:?} vs {u}");
    // Drone 1 is 1.2 m along x from its own slot's x and 10 m in y: its tracking error
    // enters L_formation with K1 = 5 along x and y, plus the potential (APF strategy).
    let e1 = (1.2f64.powi(2) + 10.0f64.powi(2)) * 5.0 * 0.5;
    assert!(close(a.lyapunov.formation.unwrap().last, e1 + u));
}

#[test]
fn log_that_does_not_fit_its_scenario_is_refused() {
    let s = scenario(Strategy::Proposed, "");
    let p = plan(&s);
    let mut bad = log(&s, &p, |_, _, i, l| in_slot(&s, i, l));
    bad.frames[3].alive.pop();
    let err = RunData::new(Path::new("somewhere"), (*s).clone(), p.clone(), bad, None)
        .expect_err("a frame with one liveness entry for two drones");
    let msg = err.to_string();
    assert!(
        msg.contains("somewhere") && msg.contains("log.bin"),
        "{msg}"
    );
    let mut empty = log(&s, &p, |_, _, i, l| in_slot(&s, i, l));
    empty.frames.clear();
    assert!(RunData::new(Path::new("x"), s.into_inner(), p, empty, None).is_err());
}

/// Write a constructed flight as a run directory (scenario.toml, plan.bin, then
/// log.bin bound to them).
fn write_run(dir: &Path, s: &ValidScenario, plan: &Plan, log: &RunLog) {
    std::fs::create_dir_all(dir).unwrap();
    plan.save(dir.join("plan.bin")).unwrap();
    std::fs::write(dir.join("scenario.toml"), s.to_toml()).unwrap();
    let mut header = log.header.clone();
    header.origin = LogOrigin::of_run_dir(dir).unwrap();
    let mut r = Recorder::create(&dir.join("log.bin"), header).unwrap();
    for f in &log.frames {
        r.write(&Record::Frame(f.clone())).unwrap();
    }
    r.finish(log.ticks, log.hash).unwrap();
}

#[test]
fn run_directory_errors_name_the_file() {
    let tmp = TempDir::new("errors");
    let missing = analyze(&tmp.0.join("nothing")).expect_err("no run directory");
    assert!(missing.to_string().contains("log.bin"), "{missing}");

    let s = scenario(Strategy::Proposed, "");
    let p = plan(&s);
    let log = log(&s, &p, |_, _, i, l| in_slot(&s, i, l));
    write_run(&tmp.0, &s, &p, &log);
    let a = analyze(&tmp.0).expect("a whole run directory without summary.json");
    assert_eq!(a.run.frames, log.frames.len());
    assert_eq!(a.run.hash, "0000000000001234");
    std::fs::write(tmp.0.join("summary.json"), "{ not json").unwrap();
    match analyze(&tmp.0) {
        Err(e @ AnalysisError::Format { .. }) => {
            assert!(e.to_string().contains("summary.json"), "{e}")
        }
        other => panic!("a damaged summary.json must be refused: {other:?}"),
    }
    std::fs::remove_file(tmp.0.join("plan.bin")).unwrap();
    let e = analyze(&tmp.0).expect_err("no plan");
    assert!(e.to_string().contains("plan.bin"), "{e}");
}

#[test]
fn plots_are_written_with_axes_and_legends() {
    let tmp = TempDir::new("plots");
    let s = scenario(
        Strategy::Proposed,
        "[[obstacles]]\ncenter = [5.0, 6.2]\nradius = 1.0\nz_max = 12.0\n",
    );
    let p = plan(&s);
    let flight = log(&s, &p, |_, t, i, l| {
        let mut x = in_slot(&s, i, l);
        x.disturbance = [1.0, 0.0, 0.0];
        x.command.telemetry.d_hat = [1.0 - (-t).exp(), 0.0, 0.0];
        x
    });
    let run = tmp.0.join("run");
    write_run(&run, &s, &p, &flight);
    let out = tmp.0.join("plots");
    let files = plot_run(&run, &out).expect("plots");
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for want in [
        "top.svg",
        "side.svg",
        "formation_error.svg",
        "separation.svg",
        "attitude.svg",
        "eso.svg",
        "lyapunov.svg",
    ] {
        assert!(names.iter().any(|n| n == want), "{want} missing: {names:?}");
    }
    let read = |n: &str| std::fs::read_to_string(out.join(n)).unwrap();
    let top = read("top.svg");
    assert!(top.starts_with("<svg") || top.contains("<svg"));
    for label in [
        "x (m)",
        "y (m)",
        "leader path P_0",
        "drone 1",
        "obstacle + R_s",
        "inside R_s",
    ] {
        assert!(top.contains(label), "top.svg lacks {label:?}");
    }
    let sep = read("separation.svg");
    for label in ["time t (s)", "safety radius R_s = 0.5 m", "min clearance"] {
        assert!(sep.contains(label), "separation.svg lacks {label:?}");
    }
    assert!(read("eso.svg").contains("drone 0 D̂"));
    assert!(read("lyapunov.svg").contains("L_observer"));

    // The point mass has no attitude, observer or their plots.
    let s = scenario(Strategy::ConsensusPointMass, "");
    let p = plan(&s);
    let log = log(&s, &p, |_, _, i, l| in_slot(&s, i, l));
    let run = tmp.0.join("pm");
    write_run(&run, &s, &p, &log);
    let files = plot_run(&run, &tmp.0.join("pm-plots")).expect("plots");
    assert_eq!(files.len(), 5, "{files:?}");
}

// --- flown comparisons ---------------------------------------------------------------

/// The paper scenario cut short: a 6 m leader path (explicit waypoints instead of the
/// planner) past the big obstacle (followers' tracks 2.5 m from it, inside R_d),
/// settled from 1 s, and a 5 s hold: a 4 s hold window, longer than one 3.3 s period of
/// D(t), so the disturbance verdict is judged.
fn short_paper() -> ValidScenario {
    config("paper.toml")
        .edited(|s| {
            s.planner = None;
            s.leader.waypoints = vec![[2.0, 0.0, 5.0], [8.0, 0.0, 5.0]];
            s.simulation.hold_s = 5.0;
            s.simulation.settle_s = 1.0;
        })
        .expect("the short paper scenario is valid")
}

#[test]
fn compare_gives_the_same_table_twice() {
    let s = short_paper();
    let (a, b) = (TempDir::new("cmp-a"), TempDir::new("cmp-b"));
    let ca = compare(&s, &Strategy::ALL, &a.0).expect("first comparison");
    let cb = compare(&s, &Strategy::ALL, &b.0).expect("second comparison");
    assert_eq!(ca.to_markdown(), cb.to_markdown());
    assert_eq!(ca.rows.len(), 4);
    for (ra, rb) in ca.rows.iter().zip(&cb.rows) {
        assert_eq!(ra.hash, rb.hash, "{}", ra.strategy);
        assert_eq!(
            ra.rms_formation_error_m.to_bits(),
            rb.rms_formation_error_m.to_bits()
        );
        assert_eq!(
            ra.rms_attitude_error_rad.map(f64::to_bits),
            rb.rms_attitude_error_rad.map(f64::to_bits)
        );
        assert_eq!(ra.collision_avoidance, rb.collision_avoidance);
        assert_eq!(ra.disturbance_rejection, rb.disturbance_rejection);
    }
    // Rows in the order asked, each from its own flight.
    let order: Vec<Strategy> = ca.rows.iter().map(|r| r.strategy).collect();
    assert_eq!(order, Strategy::ALL.to_vec());
    let hashes: std::collections::BTreeSet<&str> =
        ca.rows.iter().map(|r| r.hash.as_str()).collect();
    assert_eq!(hashes.len(), 4, "four different flights");

    // The JSON carries the keys scripts rely on, once per strategy.
    let json: serde_json::Value = serde_json::from_str(&ca.to_json()).unwrap();
    let rows = json["rows"].as_array().expect("rows");
    for (row, s) in rows.iter().zip(Strategy::ALL) {
        assert_eq!(row["strategy"], s.name());
        for key in [
            "rs_violations",
            "min_separation_m",
            "min_obstacle_clearance_m",
            "rms_formation_error_m",
            "rms_attitude_error_rad",
        ] {
            assert!(row.get(key).is_some(), "{} lacks {key}", s.name());
        }
    }

    // Verdicts follow their rules from the row's own numbers.
    for r in &ca.rows {
        assert_eq!(r.collision_avoidance.yes, r.rs_violations == 0, "{r:?}");
        let v = &r.disturbance_rejection;
        match (r.hold_rms_formation_error_m, r.hold_attitude_residual) {
            (Some(f), Some(rho)) => {
                let (f_ok, r_ok) = (
                    f <= ca.rules.formation_tolerance_m,
                    rho <= ca.rules.attitude_residual_max,
                );
                assert_eq!(v.yes, f_ok && r_ok, "{r:?}");
                assert_eq!(v.label == "attitude only", r_ok && !f_ok, "{r:?}");
            }
            _ => assert!(!v.yes, "a point mass never rejects D(t): {r:?}"),
        }
        let a = analyze(&r.run_dir).expect("each row's run directory analyses");
        // The frames are a subset of the ticks the plant measured.
        let frames_min = a.safety.closest_pair.unwrap().distance_m;
        assert!(
            frames_min >= r.min_separation_m - 1e-12,
            "{frames_min} {r:?}"
        );
        assert_eq!(a.run.strategy, r.strategy);
    }
    // Without the ESO the attitude loop feels the whole disturbance (ρ ≈ 1).
    let bs = &ca.rows[1];
    assert!(
        (bs.hold_attitude_residual.unwrap() - 1.0).abs() < 0.1,
        "{bs:?}"
    );
    assert!(ca.rows[0].rms_attitude_error_rad.is_none(), "point mass");
}

#[test]
fn compare_refuses_an_empty_or_repeated_list() {
    let tmp = TempDir::new("cmp-bad");
    let s = short_paper();
    assert!(compare(&s, &[], &tmp.0).is_err());
    let e = compare(&s, &[Strategy::Proposed, Strategy::Proposed], &tmp.0).unwrap_err();
    assert!(e.to_string().contains("twice"), "{e}");
}

/// A few sentences comparing the ESO row with the row without it, from the numbers.
fn reading(s: &ValidScenario, c: &swarmshow::analysis::Comparison) -> String {
    let row = |st: Strategy| c.rows.iter().find(|r| r.strategy == st);
    let (Some(apf), Some(eso)) = (row(Strategy::BacksteppingApf), row(Strategy::Proposed)) else {
        return String::new();
    };
    let num = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |x| format!("{x:.3}"));
    // What the linearised ESO leaves of a sinusoid at ω: |s(s² + β1 s + β2)| /
    // |s³ + β1 s² + β2 s + β3| at s = iω (control::eso).
    let omega = std::f64::consts::TAU * s.disturbance.frequency_hz;
    let [b1, b2, b3] = [
        s.control.eso_beta1[0],
        s.control.eso_beta2[0],
        s.control.eso_beta3[0],
    ];
    let z = nalgebra::Complex::new(0.0, omega);
    let left = (z * (z * z + z * b1 + b2)).norm() / (z * z * z + z * z * b1 + z * b2 + b3).norm();
    let mut out = String::from("\nReading");
    if eso.disturbance_rejection.label == "untested" {
        out.push_str(&format!(
            " (not a judgement: {})",
            eso.disturbance_rejection.reason
        ));
    }
    out.push_str(&format!(
        ": with the ESO, the hold formation error is {} m against {} m without it, the \
         attitude residual ρ {} against {}, and the observer's RMS error |D − D̂| in the hold \
         {} rad/s². The constant bias is learned; the {:.1} Hz sinusoid is not: at \
         {omega:.2} rad/s the linearised observer leaves |D − D̂|/|D| = {left:.3} of it.",
        num(eso.hold_rms_formation_error_m),
        num(apf.hold_rms_formation_error_m),
        num(eso.hold_attitude_residual),
        num(apf.hold_attitude_residual),
        num(eso.hold_rms_eso_error),
        s.disturbance.frequency_hz,
    ));
    let w = s.wind.mean;
    let w_norm = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    if w_norm > 0.0 {
        // Steady state of the consensus law under a uniform acceleration w:
        // (L + B) ⊗ K1 P̃ = w, so P̃_i = [(L + B)⁻¹ 1]_i · w / K1 (K1 equal on the axes).
        let g = s.graph();
        let n = s.n();
        let mut m = nalgebra::DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            m[(i, i)] += g.pinning(i);
            for &(j, a) in g.neighbours(i) {
                m[(i, i)] += a;
                m[(i, j)] -= a;
            }
        }
        if let Some(x) = m.lu().solve(&nalgebra::DVector::from_element(n, 1.0)) {
            let k1 = s.control.k1_p[0];
            let rms = (x.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt() * w_norm / k1;
            out.push_str(&format!(
                " The steady wind |w| = {w_norm:.2} m/s² alone predicts a formation offset of \
                 RMS {rms:.3} m, (L+B)⁻¹1 · |w| / K1^P, with or without the observer: the ESO \
                 acts on the attitude, the wind on the translation."
            ));
        }
    }
    out.push('\n');
    out
}

/// `config/paper_compare.toml` is what its header says: `config/paper.toml` with a
/// longer hold, and nothing else changed (so its table speaks for the paper scenario).
#[test]
fn paper_compare_is_paper_with_a_longer_hold() {
    let paper = config("paper.toml");
    let mut sibling = config("paper_compare.toml").into_inner();
    assert!(
        sibling.simulation.hold_s > 3.0 * 9.9,
        "three ESO time constants"
    );
    sibling.name = paper.name.clone();
    sibling.description = paper.description.clone();
    sibling.simulation.hold_s = paper.simulation.hold_s;
    assert_eq!(
        sibling, *paper,
        "config/paper_compare.toml drifted from config/paper.toml: copy paper.toml's change"
    );
}

/// Regenerates the README assets: `docs/table3.md` (the paper scenario, its sibling with
/// a longer hold, and the sibling in a steady wind), every
/// plot of the `proposed` flight of `config/paper.toml` under `docs/plots/proposed/`,
/// and the views and separation of the `backstepping` flight (no APF: it violates R_s)
/// under `docs/plots/backstepping/`. Slow in a debug build (twelve full flights):
/// `cargo test --release --test analysis -- --ignored --nocapture regenerate_docs`.
#[test]
#[ignore]
fn regenerate_docs() {
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    let out = TempDir::new("docs");
    let mut table = String::from(
        "# Table 3, measured\n\nGenerated by `cargo test --release --test analysis -- --ignored \
         regenerate_docs`; `swarmshow compare CONFIG` prints the same tables.\n",
    );
    // The third table adds a steady wind to paper_compare.toml: 0.5 m/s² (a moderate
    // breeze on a 1.3 kg drone), horizontal and perpendicular to the steady acceleration
    // error that the uncompensated attitude bias leaves, g·(θ̃, −φ̃) ∝ (−15, −20)/600, so
    // the two offsets add in quadrature and neither masks the other.
    let windy = config("paper_compare.toml")
        .edited(|w| w.wind.mean = [0.4, -0.3, 0.0])
        .expect("valid");
    let cases = [
        (
            "paper.toml",
            "`config/paper.toml`".to_string(),
            config("paper.toml"),
        ),
        (
            "paper_compare.toml",
            "`config/paper_compare.toml` (30 s hold)".to_string(),
            config("paper_compare.toml"),
        ),
        (
            "wind",
            "`config/paper_compare.toml` with a steady wind `wind.mean = [0.4, -0.3, 0.0]` m/s²"
                .to_string(),
            windy,
        ),
    ];
    for (file, title, s) in cases {
        let c = compare(&s, &Strategy::ALL, &out.0.join(file)).expect("comparison flies");
        table.push_str(&format!("\n## {title}\n\n{}", c.to_markdown()));
        table.push_str(&reading(&s, &c));
        for r in &c.rows {
            let a = analyze(&r.run_dir).expect("analysis");
            println!("{a}\n");
        }
        if file != "paper.toml" {
            continue;
        }
        for (strategy, keep) in [
            (Strategy::Proposed, None),
            (
                Strategy::Backstepping,
                Some(["top.svg", "side.svg", "separation.svg"]),
            ),
        ] {
            let row = c.rows.iter().find(|r| r.strategy == strategy).expect("row");
            let dir = docs.join("plots").join(strategy.name());
            let _ = std::fs::remove_dir_all(&dir);
            let all = out.0.join("plots").join(strategy.name());
            for f in plot_run(&row.run_dir, &all).expect("plots") {
                let name = f
                    .file_name()
                    .expect("file name")
                    .to_string_lossy()
                    .into_owned();
                if keep.is_none_or(|k| k.contains(&name.as_str())) {
                    std::fs::create_dir_all(&dir).expect("docs/plots");
                    std::fs::copy(&f, dir.join(&name)).expect("copy plot");
                    println!("{}", dir.join(&name).display());
                }
            }
        }
    }
    std::fs::write(docs.join("table3.md"), &table).expect("docs/table3.md");
    println!("{table}");
}
