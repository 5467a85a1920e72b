//! `swarmshow analyze`: the metrics of one flight computed from its run log
//! (docs/design.md §3 and §8).
//!
//! - formation error |P̃_i| = |P_i − P_i^d| with P_i^d = P_0 − Δ_i0 (in a show run, the
//!   drone's designed trajectory: [`RunData`]), per drone and over
//!   the swarm, RMS and maximum, in three windows: the whole run, after the settling
//!   time `simulation.settle_s`, and the hold after the leader's path has ended (the
//!   drones hover in their slots: what is left there is the disturbance's doing);
//! - safety: minimum inter-drone distance with the pair and the time, minimum obstacle
//!   clearance, and every R_s violation (entry into d ≤ R_s) with its duration;
//! - attitude tracking Θ̃ = Θ − Θ^d, Θ^d from the drone's telemetry (6-DOF only);
//! - the ESO: D − D̂ per axis against the true D(t) the plant applied (`proposed` only);
//! - control effort: |U^P|, |F^APF|, the moments U^Θ and the thrust T;
//! - the Lyapunov terms L_formation, L_attitude, L_observer ([`super::lyapunov`]).
//!
//! Frame-based metrics see the ticks the log recorded (every `log_every` ticks); the
//! plant's own every-tick safety metrics from `summary.json` are shown beside them,
//! because a brief violation can fall between two frames. Only live drones count
//! (`frame.alive`); a pair of drones counts while both are alive.

use std::fmt;
use std::path::Path;

use serde::Serialize;

use super::data::{EveryTick, RunData};
use super::lyapunov::{self, LyapunovStats};
use swarmshow_core::Vec3;
use swarmshow_core::control::strategy::Strategy;
use swarmshow_core::dynamics::Model;
use swarmshow_core::msg::Telemetry;
use swarmshow_core::planning::PlanError;
use swarmshow_runtime::config::ConfigError;
use swarmshow_runtime::log::{LogError, StateHash};
use swarmshow_runtime::run::RunError;

/// Why an analysis, a plot or a comparison failed.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// The log could not be read (the error names the file).
    #[error(transparent)]
    Log(#[from] LogError),
    /// The scenario stored in the log or given to `compare` is not valid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The plan could not be read or made.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// A file could not be read or written.
    #[error("{path}: {reason}")]
    Io {
        /// The file or directory.
        path: String,
        /// The underlying error.
        reason: std::io::Error,
    },
    /// A file of the run directory does not fit the rest (damaged, wrong shape).
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A plot could not be drawn.
    #[error("{path}: cannot draw: {message}")]
    Plot {
        /// The SVG file.
        path: String,
        /// The drawing backend's message.
        message: String,
    },
    /// One flight of a comparison failed.
    #[error("strategy {strategy}: {source}")]
    Run {
        /// The strategy that was flying.
        strategy: String,
        /// Why its run failed.
        #[source]
        source: RunError,
    },
    /// A flight thread of a comparison panicked (a bug, not a user error).
    #[error("strategy {strategy}: the flight thread panicked")]
    Panicked {
        /// The strategy that was flying.
        strategy: String,
    },
    /// The request itself cannot be carried out (e.g. no strategy to compare).
    #[error("{0}")]
    Invalid(String),
}

impl AnalysisError {
    /// Whether the input is at fault (a damaged or foreign file, an invalid scenario):
    /// the CLI exits 2 for these, 1 when writing or drawing failed.
    pub fn is_bad_input(&self) -> bool {
        match self {
            AnalysisError::Log(e) => e.is_bad_input(),
            // A plan that does not read is a damaged file of the run directory.
            AnalysisError::Plan(e) => matches!(e, PlanError::Format { .. }),
            AnalysisError::Config(_) | AnalysisError::Format { .. } => true,
            _ => false,
        }
    }
}

/// Result of an analysis step.
pub type Result<T> = std::result::Result<T, AnalysisError>;

/// RMS and maximum of a magnitude over a set of samples (live drone × frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stat {
    /// Root mean square; `None` without samples.
    pub rms: Option<f64>,
    /// Largest value; `None` without samples.
    pub max: Option<f64>,
    /// Number of samples.
    pub samples: u64,
}

/// Accumulates a [`Stat`].
#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    sum_sq: f64,
    max: f64,
    n: u64,
}

impl Acc {
    fn add(&mut self, x: f64) {
        self.sum_sq += x * x;
        // NaN (a diverged flight) must show, not vanish under f64::max.
        self.max = if self.n == 0 || x.is_nan() || x > self.max {
            x
        } else {
            self.max
        };
        self.n += 1;
    }

    fn stat(&self) -> Stat {
        let some = |v: f64| (self.n > 0).then_some(v);
        Stat {
            rms: some((self.sum_sq / self.n as f64).sqrt()),
            max: some(self.max),
            samples: self.n,
        }
    }
}

/// A magnitude in the three windows of the analysis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Windows {
    /// Over the whole run.
    pub whole: Stat,
    /// From the settling time `simulation.settle_s` on.
    pub settled: Stat,
    /// In the hold: from `settle_s` after the end of the leader's path on.
    pub hold: Stat,
}

/// Accumulates [`Windows`].
#[derive(Debug, Clone, Copy, Default)]
struct WinAcc {
    whole: Acc,
    settled: Acc,
    hold: Acc,
}

impl WinAcc {
    fn add(&mut self, x: f64, settled: bool, hold: bool) {
        self.whole.add(x);
        if settled {
            self.settled.add(x);
        }
        if hold {
            self.hold.add(x);
        }
    }

    fn windows(&self) -> Windows {
        Windows {
            whole: self.whole.stat(),
            settled: self.settled.stat(),
            hold: self.hold.stat(),
        }
    }
}

/// What was flown.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunInfo {
    /// Scenario name.
    pub scenario: String,
    /// Control strategy (the config name, e.g. `proposed`).
    pub strategy: Strategy,
    /// Number of drones N.
    pub drones: usize,
    /// Control period dt, s.
    pub dt_s: f64,
    /// Ticks flown.
    pub ticks: u64,
    /// A frame was recorded every `log_every` ticks.
    pub log_every: u64,
    /// Frames in the log.
    pub frames: usize,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Settling time excluded from the settled window, s.
    pub settle_s: f64,
    /// End of the leader's path, s.
    pub path_end_s: f64,
    /// Start of the hold window, s: `path_end_s + settle_s`.
    pub hold_from_s: f64,
    /// What the formation error is measured against.
    pub reference: Reference,
    /// Streaming state hash of the log, 16 hex digits.
    pub hash: String,
}

/// The desired positions P_i^d the formation error is measured against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Reference {
    /// The leader's path minus the formation offsets, P_0 − Δ_i0.
    LeaderOffsets,
    /// The designed show (`show.bin`), spares' takeovers included.
    ShowDesign,
}

impl fmt::Display for Reference {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Reference::LeaderOffsets => "P_i^d = P_0 − Δ_i0 (the leader's path minus the offsets)",
            Reference::ShowDesign => "the designed show (show.bin), spares' takeovers included",
        })
    }
}

/// Formation error |P_i − P_i^d| of one drone, m.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DroneFormation {
    /// Drone id.
    pub drone: usize,
    /// |P̃_i| in the three windows, m.
    pub error_m: Windows,
    /// |P̃_i| at the last frame where it was alive, m.
    pub final_m: Option<f64>,
}

/// Formation tracking error of live drones.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FormationStats {
    /// |P̃| over all live drones and frames, m.
    pub overall_m: Windows,
    /// Per drone, in id order.
    pub per_drone: Vec<DroneFormation>,
    /// Largest |P̃_i| among live drones at the last frame, m.
    pub final_m: Option<f64>,
}

/// The closest approach of two drones.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ClosestPair {
    /// The pair `[i, j]`, i < j.
    pub drones: [usize; 2],
    /// Distance between their centres, m.
    pub distance_m: f64,
    /// When, s.
    pub t_s: f64,
}

/// The closest approach of a drone to an obstacle surface.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ClosestObstacle {
    /// Drone id.
    pub drone: usize,
    /// Obstacle index in the scenario.
    pub obstacle: usize,
    /// Signed clearance to its surface, m (negative inside).
    pub clearance_m: f64,
    /// When, s.
    pub t_s: f64,
}

/// What a drone came within R_s of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Intruder {
    /// Another drone (its id).
    Drone(usize),
    /// An obstacle (its index).
    Obstacle(usize),
}

/// One R_s violation: a stretch of frames during which a pair stayed within d ≤ R_s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Violation {
    /// The drone (the lower id for a drone pair).
    pub drone: usize,
    /// What it came too close to.
    pub other: Intruder,
    /// First frame inside, s.
    pub start_s: f64,
    /// First frame outside again (or the last frame if it never left), s.
    pub end_s: f64,
    /// `end_s − start_s`, s (0 for a violation seen in one frame only).
    pub duration_s: f64,
    /// Smallest distance or clearance during it, m.
    pub closest_m: f64,
}

/// Safety against the safety radius R_s.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SafetyStats {
    /// Safety radius R_s, m.
    pub r_s: f64,
    /// Closest pair of live drones over the frames (none with fewer than two).
    pub closest_pair: Option<ClosestPair>,
    /// Closest approach of a live drone to an obstacle over the frames (none without
    /// obstacles).
    pub closest_obstacle: Option<ClosestObstacle>,
    /// Every violation seen in the frames, in order of start.
    pub violations: Vec<Violation>,
    /// Violations between two drones.
    pub drone_violations: usize,
    /// Violations of an obstacle's R_s.
    pub obstacle_violations: usize,
    /// Time with at least one pair inside R_s, s (frames × log_every × dt).
    pub violation_time_s: f64,
    /// The plant's metrics over every tick (from `summary.json`), when present.
    pub every_tick: Option<EveryTickSafety>,
}

/// The plant's safety metrics over every tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EveryTickSafety {
    /// Minimum distance between two drones, m.
    pub min_separation_m: f64,
    /// The pair at the minimum.
    pub min_separation_pair: [u32; 2],
    /// When, s.
    pub min_separation_t_s: f64,
    /// Minimum obstacle clearance, m.
    pub min_obstacle_clearance_m: Option<f64>,
    /// Entries into R_s between drones.
    pub drone_violations: u64,
    /// Entries into an obstacle's R_s.
    pub obstacle_violations: u64,
    /// Time with at least one pair inside R_s, s.
    pub violation_time_s: f64,
}

/// Attitude tracking Θ̃ = Θ − Θ^d of live drones (6-DOF strategies only).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AttitudeStats {
    /// |Θ̃| over the three axes, rad.
    pub overall_rad: Windows,
    /// |φ̃|, |θ̃|, |ψ̃| per axis, rad.
    pub per_axis_rad: [Windows; 3],
}

/// The ESO's estimate D̂ against the true attitude disturbance D(t) (`proposed` only).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EsoStats {
    /// |D − D̂| per axis, rad/s².
    pub error: [Windows; 3],
    /// |D| per axis, the disturbance the estimate chases, rad/s².
    pub disturbance: [Windows; 3],
    /// Mean |D − D̂| over live drones at the last frame, per axis, rad/s².
    pub final_error: [f64; 3],
}

/// Control effort of live drones.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EffortStats {
    /// |U^P|, the virtual control, m/s².
    pub u_p: Windows,
    /// |F^APF|, the repulsive part of U^P, m/s².
    pub f_apf: Windows,
    /// |τ_φ|, |τ_θ|, |τ_ψ|, N·m (6-DOF only).
    pub moments: Option<[Windows; 3]>,
    /// Collective thrust T, N (6-DOF only).
    pub thrust: Option<Windows>,
}

/// Everything `swarmshow analyze` reports about one flight.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Analysis {
    /// What was flown.
    pub run: RunInfo,
    /// Formation tracking error.
    pub formation: FormationStats,
    /// Distances against R_s.
    pub safety: SafetyStats,
    /// Attitude tracking (none for the point-mass model).
    pub attitude: Option<AttitudeStats>,
    /// ESO estimate against the true disturbance (none without the ESO).
    pub eso: Option<EsoStats>,
    /// Control effort.
    pub effort: EffortStats,
    /// The Lyapunov terms over time.
    pub lyapunov: LyapunovStats,
}

impl Analysis {
    /// Pretty JSON, for `--json`.
    pub fn to_json(&self) -> String {
        // Plain data: serialisation cannot fail (NaN becomes null).
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

/// Analyse the run directory `run_dir` (`log.bin`, `plan.bin`, and `summary.json`
/// when present).
pub fn analyze(run_dir: &Path) -> Result<Analysis> {
    Ok(analyze_data(&RunData::load(run_dir)?))
}

/// Analyse a loaded flight.
pub fn analyze_data(data: &RunData) -> Analysis {
    Analysis {
        run: run_info(data),
        formation: formation(data),
        safety: safety(data),
        attitude: (data.scenario.control.strategy.model() == Model::EulerSixDof)
            .then(|| attitude(data)),
        eso: data.scenario.control.strategy.uses_eso().then(|| eso(data)),
        effort: effort(data),
        lyapunov: lyapunov::stats(data, &lyapunov::series(data)),
    }
}

fn run_info(data: &RunData) -> RunInfo {
    let h = &data.log.header;
    RunInfo {
        scenario: data.scenario.name.clone(),
        strategy: data.scenario.control.strategy,
        drones: data.n(),
        dt_s: h.dt,
        ticks: data.log.ticks,
        log_every: h.log_every,
        frames: data.frames().len(),
        duration_s: data.log.ticks as f64 * h.dt,
        settle_s: data.scenario.simulation.settle_s,
        path_end_s: data.path_end_s(),
        hold_from_s: data.hold_start_s(),
        reference: if data.is_show() {
            Reference::ShowDesign
        } else {
            Reference::LeaderOffsets
        },
        hash: StateHash::hex(data.log.hash),
    }
}

/// Fold `value(k, i)` over every live drone i of every frame k into the three windows.
fn over_live(data: &RunData, mut value: impl FnMut(usize, usize) -> f64) -> Windows {
    let mut acc = WinAcc::default();
    for k in 0..data.frames().len() {
        let (settled, hold) = (data.is_settled(k), data.is_hold(k));
        for i in data.live(k) {
            acc.add(value(k, i), settled, hold);
        }
    }
    acc.windows()
}

fn telemetry(data: &RunData, k: usize, i: usize) -> &Telemetry {
    &data.frames()[k].commands[i].telemetry
}

fn formation(data: &RunData) -> FormationStats {
    let err = |k: usize, i: usize| data.tracking_error(k, i).0.norm();
    let frames = data.frames().len();
    let per_drone = (0..data.n())
        .map(|i| {
            let mut acc = WinAcc::default();
            let mut last = None;
            for k in (0..frames).filter(|&k| data.alive(k, i)) {
                let e = err(k, i);
                acc.add(e, data.is_settled(k), data.is_hold(k));
                last = Some(e);
            }
            DroneFormation {
                drone: i,
                error_m: acc.windows(),
                final_m: last,
            }
        })
        .collect();
    let last = frames - 1;
    FormationStats {
        overall_m: over_live(data, err),
        per_drone,
        final_m: data.live(last).map(|i| err(last, i)).reduce(f64::max),
    }
}

/// Tracks one pair's stay inside R_s across frames.
#[derive(Debug, Clone, Copy)]
struct Open {
    start_s: f64,
    closest_m: f64,
}

fn safety(data: &RunData) -> SafetyStats {
    let r_s = data.scenario.apf.r_s;
    let n = data.n();
    let obstacles = &data.scenario.obstacles;
    let m = obstacles.len();
    let mut closest_pair: Option<ClosestPair> = None;
    let mut closest_obstacle: Option<ClosestObstacle> = None;
    // Open violations: drone pairs (i < j) inside R_s, and drone × obstacle.
    let mut open_pairs: std::collections::BTreeMap<(usize, usize), Open> = Default::default();
    let mut open_obstacles: Vec<Option<Open>> = vec![None; n * m];
    let mut violations = Vec::new();
    let mut frames_inside = 0u64;
    let frames = data.frames().len();
    let mut grid = swarmshow_core::spatial::SpatialGrid::new();
    let mut positions = vec![Vec3::zeros(); n];
    let mut inside_now: Vec<(usize, usize, f64)> = Vec::new();

    for k in 0..frames {
        let t = data.time(k);
        for (i, p) in positions.iter_mut().enumerate() {
            *p = data.position(k, i);
        }
        let alive = |i: usize| data.alive(k, i);
        // Pairs of live drones: only those closer than max(R_s, the closest so far) can
        // change a result, so a grid of that radius finds them in O(N) (the results and
        // their order are those of the all-pairs scan, drone i against every j > i).
        let radius = match &closest_pair {
            Some(c) => c.distance_m.max(r_s),
            None => swarmshow_core::metrics::closest_pair_bound(&positions, alive, |i, j| {
                alive(i) && alive(j)
            })
            .map_or(r_s, |d| d.max(r_s)),
        };
        grid.rebuild(&positions, radius, alive);
        let mut best: Option<(f64, usize, usize)> = None;
        inside_now.clear();
        grid.for_each_pair(|a, b, d| {
            let (i, j) = (a.min(b) as usize, a.max(b) as usize);
            if best.is_none_or(|(bd, bi, bj)| d < bd || (d == bd && (i, j) < (bi, bj))) {
                best = Some((d, i, j));
            }
            if d <= r_s {
                inside_now.push((i, j, d));
            }
        });
        if let Some((d, i, j)) = best
            && closest_pair.is_none_or(|c| d < c.distance_m)
        {
            closest_pair = Some(ClosestPair {
                drones: [i, j],
                distance_m: d,
                t_s: t,
            });
        }
        inside_now.sort_unstable_by_key(|&(i, j, _)| (i, j));
        // Violations that end at this frame, in the scan's order: by drone, its pairs
        // (by the other drone) before its obstacles.
        let mut ended: Vec<((usize, u8, usize), Violation)> = Vec::new();
        let mut any_inside = !inside_now.is_empty();
        open_pairs.retain(|&(i, j), v| {
            let keep = inside_now
                .binary_search_by_key(&(i, j), |&(a, b, _)| (a, b))
                .is_ok();
            if !keep {
                ended.push(((i, 0, j), close(i, Intruder::Drone(j), *v, t)));
            }
            keep
        });
        for &(i, j, d) in &inside_now {
            open_pairs
                .entry((i, j))
                .and_modify(|o| o.closest_m = o.closest_m.min(d))
                .or_insert(Open {
                    start_s: t,
                    closest_m: d,
                });
        }
        for i in 0..n {
            for (o, cyl) in obstacles.iter().enumerate() {
                let d = if alive(i) {
                    cyl.signed_distance(positions[i])
                } else {
                    f64::INFINITY
                };
                if alive(i) && closest_obstacle.is_none_or(|c| d < c.clearance_m) {
                    closest_obstacle = Some(ClosestObstacle {
                        drone: i,
                        obstacle: o,
                        clearance_m: d,
                        t_s: t,
                    });
                }
                let inside = d <= r_s;
                any_inside |= inside;
                let slot = &mut open_obstacles[i * m + o];
                match (slot.as_mut(), inside) {
                    (Some(v), true) => v.closest_m = v.closest_m.min(d),
                    (None, true) => {
                        *slot = Some(Open {
                            start_s: t,
                            closest_m: d,
                        })
                    }
                    (Some(_), false) => {
                        if let Some(v) = slot.take() {
                            ended.push(((i, 1, o), close(i, Intruder::Obstacle(o), v, t)));
                        }
                    }
                    (None, false) => {}
                }
            }
        }
        ended.sort_by_key(|(key, _)| *key);
        violations.extend(ended.into_iter().map(|(_, v)| v));
        frames_inside += u64::from(any_inside);
    }
    // Violations still open at the end close at the last frame, in the same order.
    let t_end = data.time(frames - 1);
    let mut ended: Vec<((usize, u8, usize), Violation)> = open_pairs
        .into_iter()
        .map(|((i, j), v)| ((i, 0, j), close(i, Intruder::Drone(j), v, t_end)))
        .collect();
    for (slot, v) in open_obstacles.into_iter().enumerate() {
        if let Some(v) = v {
            let (i, o) = (slot / m.max(1), slot % m.max(1));
            ended.push(((i, 1, o), close(i, Intruder::Obstacle(o), v, t_end)));
        }
    }
    ended.sort_by_key(|(key, _)| *key);
    violations.extend(ended.into_iter().map(|(_, v)| v));
    violations.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
    let drone_violations = violations
        .iter()
        .filter(|v| matches!(v.other, Intruder::Drone(_)))
        .count();
    let dt = data.dt();
    SafetyStats {
        r_s,
        closest_pair,
        closest_obstacle,
        drone_violations,
        obstacle_violations: violations.len() - drone_violations,
        violations,
        violation_time_s: frames_inside as f64 * data.log.header.log_every as f64 * dt,
        every_tick: data.every_tick.as_ref().map(|e| every_tick(e, dt)),
    }
}

fn close(drone: usize, other: Intruder, v: Open, end_s: f64) -> Violation {
    Violation {
        drone,
        other,
        start_s: v.start_s,
        end_s,
        duration_s: end_s - v.start_s,
        closest_m: v.closest_m,
    }
}

fn every_tick(e: &EveryTick, dt: f64) -> EveryTickSafety {
    EveryTickSafety {
        min_separation_m: e.min_separation_m,
        min_separation_pair: e.min_separation_pair,
        min_separation_t_s: e.min_separation_t_s,
        min_obstacle_clearance_m: e.min_obstacle_clearance_m,
        drone_violations: e.drone_violations(),
        obstacle_violations: e.obstacle_violations(),
        violation_time_s: e.rs_violation_ticks as f64 * dt,
    }
}

/// Θ̃_i = Θ_i − Θ^d_i at frame `k`, rad.
pub(crate) fn attitude_error(data: &RunData, k: usize, i: usize) -> Vec3 {
    data.attitude(k, i).0 - Vec3::from(telemetry(data, k, i).theta_d)
}

fn attitude(data: &RunData) -> AttitudeStats {
    let axis = |a: usize| over_live(data, |k, i| attitude_error(data, k, i)[a].abs());
    AttitudeStats {
        overall_rad: over_live(data, |k, i| attitude_error(data, k, i).norm()),
        per_axis_rad: [axis(0), axis(1), axis(2)],
    }
}

/// D_i − D̂_i at frame `k`, rad/s².
fn eso_error(data: &RunData, k: usize, i: usize) -> Vec3 {
    Vec3::from(data.frames()[k].disturbance[i]) - Vec3::from(telemetry(data, k, i).d_hat)
}

fn eso(data: &RunData) -> EsoStats {
    let err = |a: usize| over_live(data, |k, i| eso_error(data, k, i)[a].abs());
    let dist = |a: usize| over_live(data, |k, i| data.frames()[k].disturbance[i][a].abs());
    let last = data.frames().len() - 1;
    let live: Vec<usize> = data.live(last).collect();
    let mut final_error = [0.0; 3];
    for (a, f) in final_error.iter_mut().enumerate() {
        *f = live
            .iter()
            .map(|&i| eso_error(data, last, i)[a].abs())
            .sum::<f64>()
            / live.len().max(1) as f64;
    }
    EsoStats {
        error: [err(0), err(1), err(2)],
        disturbance: [dist(0), dist(1), dist(2)],
        final_error,
    }
}

fn effort(data: &RunData) -> EffortStats {
    let six_dof = data.scenario.control.strategy.model() == Model::EulerSixDof;
    let cmd = |k: usize, i: usize| &data.frames()[k].commands[i];
    let moment = |a: usize| over_live(data, |k, i| cmd(k, i).moments[a].abs());
    EffortStats {
        u_p: over_live(data, |k, i| Vec3::from(telemetry(data, k, i).u_p).norm()),
        f_apf: over_live(data, |k, i| Vec3::from(telemetry(data, k, i).f_apf).norm()),
        moments: six_dof.then(|| [moment(0), moment(1), moment(2)]),
        thrust: six_dof.then(|| over_live(data, |k, i| cmd(k, i).thrust)),
    }
}

// --- the readable table --------------------------------------------------------

/// A number with `d` decimals, or `-` when absent.
pub(crate) fn num(v: Option<f64>, d: usize) -> String {
    v.map_or_else(|| "-".to_string(), |x| format!("{x:.d$}"))
}

fn windows_row(f: &mut fmt::Formatter<'_>, name: &str, w: &Windows, d: usize) -> fmt::Result {
    writeln!(
        f,
        "  {name:<22} {:>10} {:>10} {:>10} {:>10} {:>10}",
        num(w.whole.rms, d),
        num(w.whole.max, d),
        num(w.settled.rms, d),
        num(w.settled.max, d),
        num(w.hold.rms, d),
    )
}

fn windows_header(f: &mut fmt::Formatter<'_>, title: &str) -> fmt::Result {
    writeln!(
        f,
        "{title:<24} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "RMS", "max", "RMS set.", "max set.", "RMS hold"
    )
}

impl fmt::Display for Analysis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = &self.run;
        writeln!(
            f,
            "run               {} ({}), {} drones, {:.2} s, {} frames (every {} ticks of {} s)",
            r.scenario, r.strategy, r.drones, r.duration_s, r.frames, r.log_every, r.dt_s
        )?;
        writeln!(
            f,
            "windows           whole run; settled from {:.1} s; hold from {:.2} s \
             (path end {:.2} s + settling)",
            r.settle_s, r.hold_from_s, r.path_end_s
        )?;
        writeln!(f, "state hash        {}", r.hash)?;
        writeln!(f, "measured against  {}", r.reference)?;
        writeln!(f)?;

        windows_header(f, "formation error (m)")?;
        windows_row(f, "all drones", &self.formation.overall_m, 4)?;
        for d in &self.formation.per_drone {
            windows_row(f, &format!("drone {}", d.drone), &d.error_m, 4)?;
        }
        writeln!(
            f,
            "  final (worst live drone) {} m",
            num(self.formation.final_m, 4)
        )?;
        writeln!(f)?;

        let s = &self.safety;
        writeln!(f, "safety (R_s = {} m), from the log frames", s.r_s)?;
        match &s.closest_pair {
            Some(c) => writeln!(
                f,
                "  min separation       {:.3} m (drones {} and {}, t = {:.2} s)",
                c.distance_m, c.drones[0], c.drones[1], c.t_s
            )?,
            None => writeln!(f, "  min separation       - (fewer than two live drones)")?,
        }
        match &s.closest_obstacle {
            Some(c) => writeln!(
                f,
                "  min clearance        {:.3} m (drone {}, obstacle {}, t = {:.2} s)",
                c.clearance_m, c.drone, c.obstacle, c.t_s
            )?,
            None => writeln!(f, "  min clearance        - (no obstacles)")?,
        }
        writeln!(
            f,
            "  R_s violations       {} with obstacles, {} between drones, {:.2} s inside",
            s.obstacle_violations, s.drone_violations, s.violation_time_s
        )?;
        for v in &s.violations {
            let other = match v.other {
                Intruder::Drone(j) => format!("drone {j}"),
                Intruder::Obstacle(o) => format!("obstacle {o}"),
            };
            writeln!(
                f,
                "    drone {} / {other:<11} {:7.2} – {:7.2} s ({:.2} s), closest {:.3} m",
                v.drone, v.start_s, v.end_s, v.duration_s, v.closest_m
            )?;
        }
        if let Some(e) = &s.every_tick {
            writeln!(
                f,
                "  every tick (plant)   min separation {:.3} m (drones {} and {}, t = {:.2} s), \
                 min clearance {} m, violations {} obstacle / {} drone, {:.3} s inside",
                e.min_separation_m,
                e.min_separation_pair[0],
                e.min_separation_pair[1],
                e.min_separation_t_s,
                num(e.min_obstacle_clearance_m, 3),
                e.obstacle_violations,
                e.drone_violations,
                e.violation_time_s
            )?;
        }
        writeln!(f)?;

        match &self.attitude {
            Some(a) => {
                windows_header(f, "attitude error (rad)")?;
                windows_row(f, "|Θ − Θ^d|", &a.overall_rad, 5)?;
                for (name, w) in ["φ", "θ", "ψ"].iter().zip(&a.per_axis_rad) {
                    windows_row(f, name, w, 5)?;
                }
            }
            None => writeln!(f, "attitude error       - (point-mass model)")?,
        }
        writeln!(f)?;

        match &self.eso {
            Some(e) => {
                windows_header(f, "ESO |D − D̂| (rad/s²)")?;
                for (a, name) in ["φ", "θ", "ψ"].iter().enumerate() {
                    windows_row(f, &format!("{name} error"), &e.error[a], 4)?;
                    windows_row(f, &format!("{name} |D| (for scale)"), &e.disturbance[a], 4)?;
                }
                writeln!(
                    f,
                    "  final |D − D̂|        {:.4} / {:.4} / {:.4} rad/s²",
                    e.final_error[0], e.final_error[1], e.final_error[2]
                )?;
            }
            None => writeln!(f, "ESO                  - (strategy has no observer)")?,
        }
        writeln!(f)?;

        windows_header(f, "control effort")?;
        windows_row(f, "|U^P| (m/s²)", &self.effort.u_p, 4)?;
        windows_row(f, "|F^APF| (m/s²)", &self.effort.f_apf, 4)?;
        if let Some(m) = &self.effort.moments {
            for (name, w) in ["|τ_φ| (N·m)", "|τ_θ| (N·m)", "|τ_ψ| (N·m)"].iter().zip(m) {
                windows_row(f, name, w, 5)?;
            }
        }
        if let Some(t) = &self.effort.thrust {
            windows_row(f, "T (N)", t, 3)?;
        }
        writeln!(f)?;
        write!(f, "{}", self.lyapunov)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accumulator_rms_max_and_windows() {
        let mut w = WinAcc::default();
        // 3, 4 before settling; 1 settled; 2 settled and in the hold.
        for (x, settled, hold) in [
            (3.0, false, false),
            (4.0, false, false),
            (1.0, true, false),
            (2.0, true, true),
        ] {
            w.add(x, settled, hold);
        }
        let s = w.windows();
        assert!((s.whole.rms.unwrap() - (30.0f64 / 4.0).sqrt()).abs() < 1e-12);
        assert_eq!(s.whole.max, Some(4.0));
        assert!((s.settled.rms.unwrap() - 2.5f64.sqrt()).abs() < 1e-12);
        assert_eq!((s.settled.max, s.settled.samples), (Some(2.0), 2));
        assert_eq!((s.hold.rms, s.hold.samples), (Some(2.0), 1));
        assert_eq!(Acc::default().stat().rms, None, "no samples, no number");
    }

    #[test]
    fn a_diverged_sample_shows_as_nan() {
        let mut a = Acc::default();
        for x in [1.0, f64::NAN, 2.0] {
            a.add(x);
        }
        let s = a.stat();
        assert!(s.rms.unwrap().is_nan() && s.max.unwrap().is_nan());
    }
}
