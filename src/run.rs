//! Flying a scenario end to end: the run directory, the plant loop over any
//! [`PlantLink`], the log, the metrics and the summary.
//!
//! A run directory (`runs/<name>/`) holds `scenario.toml` (the config used),
//! `plan.bin` (the leader's path), `log.bin` and `summary.json` (docs/design.md §8).

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use crate::Vec3;
use crate::analysis::summary::Connectivity;
use crate::analysis::{FlightMetrics, Summary};
use crate::config::{MAX_TICKS, Scenario, ValidScenario, v3};
use crate::log::{Event, EventKind, LogError, LogFrame, LogHeader, Record, Recorder, StateHash};
use crate::msg::{
    Command, MAX_PERCEIVED_DRONES, MAX_PERCEIVED_OBSTACLES, SensorFrame, StateVector,
};
use crate::node::{DroneNode, Plant};
use crate::planning::{Plan, PlanError};
use crate::show::fly::{ShowFlight, Takeover};
use crate::transport::local::ThreadedSwarm;
use crate::transport::sequential::SequentialLink;
use crate::transport::{Layout, PlantLink, TransportError};

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The leader's path could not be planned.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The log could not be written.
    #[error(transparent)]
    Log(#[from] LogError),
    /// The lockstep exchange failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// A file of the run directory could not be written.
    #[error("{path}: {reason}")]
    Io {
        /// The file or directory.
        path: String,
        /// The underlying error.
        reason: std::io::Error,
    },
    /// The scenario does not fit the flight (e.g. a fault after the last tick).
    #[error("{0}")]
    Invalid(String),
    /// The show of a show scenario is missing or does not fit it.
    #[error("{0}")]
    Show(String),
    /// The layout cannot be flown by this function.
    #[error("{0}")]
    Unsupported(String),
}

/// The files of one run.
#[derive(Debug, Clone)]
pub struct RunDir {
    /// The directory.
    pub dir: PathBuf,
}

impl RunDir {
    /// Create `dir` (and parents) and write the scenario and the plan into it.
    /// Faults scheduled after the last tick are refused here, before any file is
    /// written or any process started.
    pub fn create(dir: &Path, scenario: &ValidScenario, plan: &Plan) -> Result<Self, RunError> {
        let ticks = tick_count(scenario, plan);
        check_flight(scenario, ticks)?;
        check_log_size(scenario, ticks, dir)?;
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let rd = Self {
            dir: dir.to_path_buf(),
        };
        write_atomic(&rd.scenario(), scenario.to_toml().as_bytes())?;
        plan.save(rd.plan())?;
        if let Some(show) = &scenario.show_flight {
            show.save(&rd.show())
                .map_err(|e| RunError::Show(e.to_string()))?;
        }
        Ok(rd)
    }

    /// `show.bin`: the designed show of a show scenario.
    pub fn show(&self) -> PathBuf {
        self.dir.join("show.bin")
    }

    /// The designed show a show scenario flies: the one it carries, or `show.bin` of
    /// this directory (as the plant and drone processes read it). `None` for a scenario
    /// without `[show]`.
    pub fn show_of(&self, scenario: &Scenario) -> Result<Option<Arc<ShowFlight>>, RunError> {
        if scenario.show.is_none() {
            return Ok(None);
        }
        let show = match &scenario.show_flight {
            Some(s) => s.clone(),
            None => {
                Arc::new(ShowFlight::load(&self.show()).map_err(|e| RunError::Show(e.to_string()))?)
            }
        };
        if show.len() != scenario.n() {
            return Err(RunError::Show(format!(
                "{}: {} drones, the scenario has {}",
                self.show().display(),
                show.len(),
                scenario.n()
            )));
        }
        Ok(Some(show))
    }

    /// `scenario.toml`.
    pub fn scenario(&self) -> PathBuf {
        self.dir.join("scenario.toml")
    }
    /// `plan.bin`.
    pub fn plan(&self) -> PathBuf {
        self.dir.join("plan.bin")
    }
    /// `log.bin`.
    pub fn log(&self) -> PathBuf {
        self.dir.join("log.bin")
    }
    /// `summary.json`.
    pub fn summary(&self) -> PathBuf {
        self.dir.join("summary.json")
    }

    /// `losses.toml`: the drones the run lost to something outside its fault schedule,
    /// as the scheduled crashes that replay them ([`Losses`]).
    pub fn losses(&self) -> PathBuf {
        self.dir.join("losses.toml")
    }
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |reason| RunError::Io {
        path: path.display().to_string(),
        reason,
    }
}

/// Write a file through a temporary name, so it is either whole or absent
/// ([`crate::files::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    crate::files::write_atomic(path, bytes).map_err(|(path, reason)| RunError::Io {
        path: path.display().to_string(),
        reason,
    })
}

/// A progress bar on stderr; indicatif draws nothing when stderr is not a terminal.
pub fn progress_bar(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    let style = ProgressStyle::with_template(
        "{msg:>8} [{bar:40}] {pos}/{len} ({percent}%, {elapsed} elapsed, eta {eta})",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar())
    .progress_chars("=> ");
    bar.set_style(style);
    bar.set_message(what.to_string());
    bar
}

/// Plan the leader's path of a scenario (with a progress bar when `progress`).
pub fn plan_scenario(scenario: &Scenario, progress: bool) -> Result<Plan, PlanError> {
    let bar = progress.then(|| progress_bar(0, "training"));
    let mut report = |done: u64, total: u64| {
        if let Some(b) = &bar {
            b.set_length(total);
            b.set_position(done);
        }
    };
    let plan = crate::planning::make_plan(
        &scenario.leader,
        scenario.planner.as_ref(),
        &scenario.obstacles,
        &scenario.airspace,
        scenario.simulation.seed,
        &mut report,
    );
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    plan
}

/// Check the number of ticks actually flown (known only once the leader's path, and so
/// the duration, is planned) against [`MAX_TICKS`], and the scenario's faults against it.
fn check_flight(scenario: &Scenario, ticks: u64) -> Result<(), RunError> {
    if ticks > MAX_TICKS {
        let dt = scenario.simulation.dt;
        return Err(RunError::Invalid(format!(
            "the flight would be {ticks} ticks ({:.0} s at dt = {dt} s); allowed at most \
             {MAX_TICKS} ticks: shorten simulation.duration_s or simulation.hold_s, or \
             raise the leader's speed limits",
            ticks as f64 * dt
        )));
    }
    crate::faults::validate(
        &scenario.faults,
        &scenario.graph(),
        Some(ticks),
        scenario.simulation.comm_delay_ticks,
    )
    .map_err(|e| RunError::Invalid(format!("{e}")))
}

/// The size of the log a flight of `ticks` ticks will write, bytes (an upper estimate).
pub fn log_size(scenario: &Scenario, ticks: u64) -> u64 {
    let frames = ticks.div_ceil(scenario.simulation.log_every.max(1));
    frames.saturating_mul(crate::log::LogFrame::encoded_bytes(scenario.n()))
}

/// Free bytes on the file system that holds `dir` (or its nearest existing ancestor).
fn free_bytes(dir: &Path) -> Option<u64> {
    let mut at = Some(dir);
    while let Some(d) = at {
        if d.exists() || d.as_os_str().is_empty() {
            let d = if d.as_os_str().is_empty() {
                Path::new(".")
            } else {
                d
            };
            let c = std::ffi::CString::new(d.as_os_str().as_encoded_bytes()).ok()?;
            // SAFETY: a valid NUL-terminated path and a zeroed struct for the result.
            let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
            if unsafe { libc::statvfs(c.as_ptr(), &mut st) } != 0 {
                return None;
            }
            return Some(st.f_bavail as u64 * st.f_frsize as u64);
        }
        at = d.parent();
    }
    None
}

/// Refuse, before anything is written, a flight whose log would exceed
/// `simulation.log_budget_mb` or the free space of the disk, naming the `log_every`
/// that would fit.
fn check_log_size(scenario: &Scenario, ticks: u64, dir: &Path) -> Result<(), RunError> {
    let bytes = log_size(scenario, ticks);
    let budget = scenario.simulation.log_budget_mb.saturating_mul(1_000_000);
    let free = free_bytes(dir);
    let (limit, what) = match free {
        Some(f) if f < budget => (f, format!("the {:.0} MB free on its disk", f as f64 / 1e6)),
        _ => (
            budget,
            format!(
                "simulation.log_budget_mb = {}",
                scenario.simulation.log_budget_mb
            ),
        ),
    };
    if bytes <= limit {
        return Ok(());
    }
    let every = scenario.simulation.log_every;
    let fits = (every as f64 * bytes as f64 / limit.max(1) as f64).ceil() as u64;
    let per_s = bytes as f64 / 1e6 / (ticks as f64 * scenario.simulation.dt);
    Err(RunError::Invalid(format!(
        "the log of {} drones over {ticks} ticks would be {:.0} MB ({per_s:.1} MB per \
         simulated second, recording every {every} ticks), more than {what}; set \
         simulation.log_every to {fits} or more (`--log-every {fits}`), or raise \
         simulation.log_budget_mb",
        scenario.n(),
        bytes as f64 / 1e6,
    )))
}

/// Number of ticks a scenario flies with a given plan.
pub fn tick_count(scenario: &Scenario, plan: &Plan) -> u64 {
    (scenario.duration(plan.duration()) / scenario.simulation.dt).ceil() as u64
}

/// Everything the plant side keeps during a flight.
pub struct Flight {
    scenario: ValidScenario,
    plan: Arc<Plan>,
    plant: Plant,
    offsets: Vec<Vec3>,
    show: Option<Arc<ShowFlight>>,
    metrics: FlightMetrics,
    hash: StateHash,
    recorder: Recorder,
    events: Vec<Event>,
    ticks: u64,
    layout: Layout,
    /// The worker pool of the parallel layout (frames and physics are built on it).
    pool: Option<Arc<rayon::ThreadPool>>,
}

/// Smallest swarm the parallel layout hands to its worker pool: below it, waking the
/// workers several times a tick costs more than the drones' work (measured: 64 drones
/// took 330 µs a tick on the pool, 124 µs in id order), so smaller swarms are stepped
/// in id order on the plant's thread — the same bits either way.
pub const PARALLEL_MIN_DRONES: usize = 128;

/// A pool of one worker thread per core, for the parallel layout.
pub fn worker_pool() -> Result<Arc<rayon::ThreadPool>, RunError> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|k| format!("swarmshow-worker-{k}"))
        .build()
        .map(Arc::new)
        .map_err(|e| RunError::Io {
            path: "worker threads".into(),
            reason: std::io::Error::other(e),
        })
}

impl Flight {
    /// Prepare a flight of `scenario` along `plan`, logging into `dir`.
    pub fn new(
        scenario: &ValidScenario,
        plan: Arc<Plan>,
        layout: Layout,
        dir: &RunDir,
    ) -> Result<Self, RunError> {
        let ticks = tick_count(scenario, &plan);
        let sim = &scenario.simulation;
        check_flight(scenario, ticks)?;
        let header = LogHeader {
            scenario_toml: scenario.to_toml(),
            seed: sim.seed,
            drones: scenario.n() as u32,
            dt: sim.dt,
            ticks,
            log_every: sim.log_every,
            layout: layout.name().to_string(),
            software_version: env!("CARGO_PKG_VERSION").to_string(),
        };
        let settle_tick = (sim.settle_s / sim.dt).round() as u64;
        Ok(Self {
            scenario: scenario.clone(),
            offsets: scenario.drones.iter().map(|d| v3(d.offset)).collect(),
            show: dir.show_of(scenario)?,
            metrics: FlightMetrics::new(
                scenario.n(),
                scenario.obstacles.len(),
                scenario.apf.r_s,
                settle_tick,
            ),
            plant: Plant::new(scenario),
            plan,
            hash: StateHash::new(),
            recorder: Recorder::create(&dir.log(), header)?,
            events: Vec::new(),
            ticks,
            layout,
            pool: if layout == Layout::Parallel && scenario.n() >= PARALLEL_MIN_DRONES {
                Some(worker_pool()?)
            } else {
                None
            },
        })
    }

    /// The worker pool of the parallel layout.
    pub fn pool(&self) -> Option<&Arc<rayon::ThreadPool>> {
        self.pool.as_ref()
    }

    /// Ticks this flight will run.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    fn connectivity_point(&self, graph: &crate::formation::Graph, tick: u64) -> Connectivity {
        let alive = self.plant.alive();
        Connectivity {
            tick,
            live: live_count(alive),
            lambda_min: graph.pinned_connectivity(alive),
            unpinned: graph
                .unpinned(alive)
                .into_iter()
                .map(|i| i as u32)
                .collect(),
        }
    }

    fn event(&mut self, e: Event) -> Result<(), RunError> {
        self.recorder.write(&Record::Event(e.clone()))?;
        self.events.push(e);
        Ok(())
    }

    /// A show drone lost at tick `k`: the nearest live, free spare takes its slot from
    /// the frames of tick k + 1 on (recorded as an event).
    fn assign_spare(
        &mut self,
        lost: usize,
        k: u64,
        takeovers: &mut [Option<(usize, Takeover)>],
    ) -> Result<(), RunError> {
        let Some(show) = self.show.clone() else {
            return Ok(());
        };
        if show.is_spare(lost) || show.first_spare == show.len() {
            return Ok(());
        }
        let t = (k + 1) as f64 * self.plant.dt();
        let positions: Vec<Vec3> = self.plant.bodies().iter().map(|b| b.p).collect();
        let alive = self.plant.alive().to_vec();
        let spare = crate::show::fly::nearest_spare(&show, lost, t, &positions, |s| {
            alive[s] && takeovers[s].is_none()
        });
        if let Some(s) = spare {
            let tk = Takeover::new(&show, s, lost, t);
            let detail = format!(
                "{} takes the slot of {} from t = {t:.3} s, in it at t = {:.3} s",
                show.names[s], show.names[lost], tk.arrive_s
            );
            takeovers[s] = Some((lost, tk));
            self.event(Event {
                tick: k,
                kind: EventKind::SpareTakeover,
                drone: Some(s as u32),
                other: Some(lost as u32),
                detail,
            })?;
        }
        Ok(())
    }

    /// Fly every tick over `link`, then write the log's end and `summary.json`.
    pub fn fly(
        mut self,
        link: &mut dyn PlantLink,
        dir: &RunDir,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<Summary, RunError> {
        let n = self.scenario.n();
        let dt = self.plant.dt();
        let log_every = self.scenario.simulation.log_every;
        let mut frames: Vec<SensorFrame> = Vec::with_capacity(n);
        let mut commands = vec![Command::default(); n];
        let mut states = vec![[0.0; 12]; n];
        let mut positions = vec![Vec3::zeros(); n];
        let mut desired = vec![Vec3::zeros(); n];
        let mut lost_ever = Vec::new();
        let mut unscheduled = Vec::new();
        let schedule =
            crate::faults::FaultSchedule::new(&self.scenario.faults, self.scenario.simulation.seed);
        let mut takeovers: Vec<Option<(usize, Takeover)>> = vec![None; n];
        // Per drone, which of `CUT_FLAGS` its previous frame had.
        let mut cut_before = vec![0u32; n];
        let graph = self.scenario.graph();
        let mut connectivity = vec![self.connectivity_point(&graph, 0)];
        let mut fault_starts: Vec<(u64, usize)> = self
            .scenario
            .faults
            .iter()
            .enumerate()
            .map(|(n, f)| (f.start_tick(), n))
            .collect();
        fault_starts.sort();
        let mut next_fault = 0;
        let pool = self.pool.clone();
        for k in 0..self.ticks {
            while next_fault < fault_starts.len() && fault_starts[next_fault].0 <= k {
                let f = self.scenario.faults[fault_starts[next_fault].1].clone();
                self.event(Event {
                    tick: k,
                    kind: EventKind::Fault,
                    drone: f.drone().map(|d| d as u32),
                    other: None,
                    detail: f.describe(),
                })?;
                next_fault += 1;
            }
            self.plant.frames_into(&mut frames, pool.as_deref());
            // A frame that cannot carry every drone or obstacle surface within R_d keeps
            // the nearest; each time a drone's perception starts being cut short (of
            // drones, of obstacles) is an event.
            for f in &frames {
                let i = f.drone as usize;
                let started = f.flags & !cut_before[i];
                cut_before[i] = f.flags & CUT_FLAGS;
                for &(flag, what, capacity, within) in &CUTS {
                    if started & flag != 0 {
                        let within = within(&self.plant, i);
                        self.event(Event {
                            tick: k,
                            kind: EventKind::PerceptionTruncated,
                            drone: Some(i as u32),
                            other: None,
                            detail: format!(
                                "drone {i} has {within} {what} within R_d = {} m; its frame carries the nearest {capacity}",
                                self.scenario.apf.r_d
                            ),
                        })?;
                    }
                }
            }
            for f in &mut frames {
                if let Some((slot, _)) = &takeovers[f.drone as usize] {
                    f.takeover = *slot as u32 + 1;
                }
            }
            link.send_frames(&frames)?;
            let lost = link.collect(k, self.plant.alive(), &mut commands)?;
            for i in lost {
                self.plant.mark_lost(i);
                lost_ever.push(i as u32);
                if schedule.drone_fault(i, k).is_none() {
                    unscheduled.push(crate::faults::Fault::Crash { drone: i, tick: k });
                }
                self.event(Event {
                    tick: k,
                    kind: EventKind::DroneLost,
                    drone: Some(i as u32),
                    other: None,
                    detail: format!("drone {i} did not answer tick {k}"),
                })?;
                self.assign_spare(i, k, &mut takeovers)?;
            }
            if connectivity
                .last()
                .is_some_and(|c| c.live != live_count(self.plant.alive()))
            {
                let point = self.connectivity_point(&graph, k);
                self.event(Event {
                    tick: k,
                    kind: EventKind::GraphChange,
                    drone: None,
                    other: None,
                    detail: format!(
                        "{} live drones, λ_min(L+B) = {:.4}, cut off from pinning: {:?}",
                        point.live, point.lambda_min, point.unpinned
                    ),
                })?;
                connectivity.push(point);
            }
            for (i, c) in commands.iter_mut().enumerate() {
                if !self.plant.alive()[i] {
                    *c = Command {
                        tick: k,
                        drone: i as u32,
                        ..Command::default()
                    };
                }
            }

            let t = k as f64 * dt;
            let leader = self.plan.sample(t).p;
            let bodies = self.plant.bodies();
            let (show, offsets) = (&self.show, &self.offsets);
            let record = |i: usize, (s, (p, d)): (&mut StateVector, (&mut Vec3, &mut Vec3))| {
                *s = bodies[i].to_array();
                *p = bodies[i].p;
                *d = match (show, &takeovers[i]) {
                    (_, Some((_, tk))) => tk.at(t).p,
                    (Some(show), None) => show.tracks[i].eval(t).p,
                    (None, None) => leader - offsets[i],
                };
            };
            match pool.as_deref() {
                None => states
                    .iter_mut()
                    .zip(positions.iter_mut().zip(desired.iter_mut()))
                    .enumerate()
                    .for_each(|(i, x)| record(i, x)),
                Some(pool) => pool.install(|| {
                    states
                        .par_iter_mut()
                        .zip(positions.par_iter_mut().zip(desired.par_iter_mut()))
                        .enumerate()
                        .with_min_len(64)
                        .for_each(|(i, x)| record(i, x));
                }),
            }
            self.hash.tick(k, self.plant.alive(), &states, &commands);
            let new_events = self.metrics.update_with(
                k,
                &positions,
                self.plant.alive(),
                self.plant.present(),
                &desired,
                self.plant.obstacles(),
                Some(self.plant.perception_grid()),
            );
            for e in new_events {
                self.event(e)?;
            }
            if k % log_every == 0 {
                let frame = LogFrame {
                    tick: k,
                    states: states.clone(),
                    commands: commands.clone(),
                    alive: self.plant.alive().to_vec(),
                    disturbance: (0..n)
                        .map(|i| self.plant.disturbance(i, t).into())
                        .collect(),
                };
                self.recorder.write(&Record::Frame(frame))?;
            }
            self.plant.step_on(&commands, pool.as_deref());
            progress(k + 1, self.ticks);
        }
        link.finish(self.ticks, self.plant.alive())?;

        let hash = self.hash.value();
        self.recorder.finish(self.ticks, hash)?;
        let m = &self.metrics;
        let summary = Summary {
            scenario: self.scenario.name.clone(),
            layout: self.layout.name().to_string(),
            strategy: self.scenario.control.strategy.name().to_string(),
            seed: self.scenario.simulation.seed,
            hash: StateHash::hex(hash),
            ticks: self.ticks,
            drones: n as u32,
            duration_s: self.ticks as f64 * dt,
            min_separation_m: m.min_separation,
            min_separation_pair: [m.min_separation_at.0, m.min_separation_at.1],
            min_separation_t_s: m.min_separation_at.2 as f64 * dt,
            min_obstacle_clearance_m: m.min_clearance.is_finite().then_some(m.min_clearance),
            rs_violations: m.rs_violations,
            rs_violation_ticks: m.violation_ticks,
            rms_formation_error_m: m.rms_settled(),
            rms_formation_error_whole_m: m.rms_whole(),
            max_formation_error_settled_m: m.max_settled_error,
            final_formation_error_m: m.final_error,
            settle_s: self.scenario.simulation.settle_s,
            lost_drones: lost_ever,
            unscheduled_losses: unscheduled
                .iter()
                .filter_map(|f| f.drone().map(|d| d as u32))
                .collect(),
            connectivity,
            events: self.events,
            show: None,
            log_bytes: std::fs::metadata(dir.log()).map_or(0, |m| m.len()),
            log_every,
        };
        let mut summary = summary;
        if self.show.is_some() {
            // The flight as written to the log, checked and compared with the design.
            let (report, drift) = crate::show::files::check_run(
                &dir.dir,
                |l| l,
                crate::show::DEFAULT_FPS,
                &mut |_, _| {},
            )
            .map_err(|e| RunError::Show(e.to_string()))?;
            summary.show = Some(crate::analysis::summary::ShowSummary {
                drift_rms_m: drift.rms_m,
                drift_max_m: drift.max_m,
                drift_max_drone: drift.max_drone,
                drift_holds_rms_m: drift.holds_rms_m,
                drift_transitions_rms_m: drift.transitions_rms_m,
                min_distance_m: report.min_distance_m,
                violations: report.violations.len(),
                safety_passed: report.passed(),
            });
        }
        Losses {
            faults: unscheduled,
        }
        .save(&dir.losses())?;
        write_atomic(&dir.summary(), summary.to_json().as_bytes())?;
        Ok(summary)
    }
}

/// The drones a run lost to something outside its fault schedule (killed or stopped
/// from outside, too slow to answer), each recorded as the input it was: a crash of
/// that drone at the tick it did not answer. A scheduled crash at tick k and a loss
/// noticed while collecting tick k are the same event for the flight (the drone's
/// tick-k command never counts, its neighbours drop it from frame k + 1 on), so flying
/// the scenario with these as faults replays the run (`swarmshow replay`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Losses {
    /// One `kind = "crash"` fault per loss, in loss order.
    #[serde(default)]
    pub faults: Vec<crate::faults::Fault>,
}

impl Losses {
    /// Largest `losses.toml` read: 64 MiB (a loss is ≈ 40 bytes; a run of 65,536 drones
    /// losing every one is 3 MB).
    pub const MAX_BYTES: u64 = 64 << 20;

    /// Write `losses.toml` atomically, with a header saying what it is.
    pub fn save(&self, path: &Path) -> Result<(), RunError> {
        let body = toml::to_string(self).map_err(|e| RunError::Invalid(e.to_string()))?;
        let text = format!(
            "# Drones this run lost to something outside its fault schedule, as the \
             scheduled\n# crashes that replay them: `swarmshow replay RUN_DIR`. Empty \
             when there were none.\n{body}"
        );
        write_atomic(path, text.as_bytes())
    }

    /// Read `losses.toml` (bounded); a run directory without one lost nothing
    /// unscheduled.
    pub fn load(path: &Path) -> Result<Self, RunError> {
        use std::io::Read;
        let file = match std::fs::File::open(path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Self::default()),
            Err(e) => return Err(io_err(path)(e)),
        };
        let mut text = String::new();
        file.take(Self::MAX_BYTES + 1)
            .read_to_string(&mut text)
            .map_err(io_err(path))?;
        if text.len() as u64 > Self::MAX_BYTES {
            return Err(RunError::Invalid(format!(
                "{}: larger than {} MiB",
                path.display(),
                Self::MAX_BYTES >> 20
            )));
        }
        let losses: Self = toml::from_str(&text)
            .map_err(|e| RunError::Invalid(format!("{}: {e}", path.display())))?;
        if let Some(f) = losses
            .faults
            .iter()
            .find(|f| !matches!(f, crate::faults::Fault::Crash { .. }))
        {
            return Err(RunError::Invalid(format!(
                "{}: a loss is recorded as kind = \"crash\", found {}",
                path.display(),
                f.describe()
            )));
        }
        Ok(losses)
    }
}

/// Default bound on how long the plant waits for one drone's command (the scenario's
/// `simulation.answer_timeout_ms` overrides it).
pub const DEFAULT_ANSWER_TIMEOUT: Duration = Duration::from_secs(2);

/// The ways a frame is cut short: its flag, what it left out, how many it carries, and
/// how many there were within R_d.
type Cut = (u32, &'static str, usize, fn(&Plant, usize) -> usize);

/// Every [`Cut`], in the order their events are recorded.
const CUTS: [Cut; 2] = [
    (
        SensorFrame::FLAG_PERCEPTION_TRUNCATED,
        "drones",
        MAX_PERCEIVED_DRONES,
        Plant::bodies_within_rd,
    ),
    (
        SensorFrame::FLAG_OBSTACLES_TRUNCATED,
        "obstacle surfaces",
        MAX_PERCEIVED_OBSTACLES,
        Plant::obstacles_within_rd,
    ),
];

/// The flags of [`CUTS`].
const CUT_FLAGS: u32 =
    SensorFrame::FLAG_PERCEPTION_TRUNCATED | SensorFrame::FLAG_OBSTACLES_TRUNCATED;

fn live_count(alive: &[bool]) -> u32 {
    alive.iter().filter(|a| **a).count() as u32
}

/// Drone `i` of a show tracks its own designed trajectory and colour.
pub fn with_show(node: DroneNode, show: Option<&Arc<ShowFlight>>, i: usize) -> DroneNode {
    match show {
        Some(s) => {
            let node = node.with_reference(crate::node::drone::Reference::Show {
                track: Arc::new(s.tracks[i].clone()),
                colour: Arc::new(s.colours[i].clone()),
            });
            if s.is_spare(i) {
                node.as_spare(s.clone())
            } else {
                node
            }
        }
        None => node,
    }
}

/// Fly `scenario` in one process (`sequential`, `parallel` or `threads`), writing the run
/// directory `out`. The plan is made first unless given.
pub fn run_in_process(
    scenario: &ValidScenario,
    plan: Option<Plan>,
    layout: Layout,
    out: &Path,
    progress: bool,
) -> Result<Summary, RunError> {
    let plan = match plan {
        Some(p) => p,
        None => plan_scenario(scenario, progress)?,
    };
    let dir = RunDir::create(out, scenario, &plan)?;
    let bar = progress.then(|| progress_bar(tick_count(scenario, &plan), "flying"));
    let mut report = |done: u64, total: u64| {
        if let Some(b) = &bar
            && (done.is_multiple_of(256) || done == total)
        {
            b.set_position(done);
        }
    };
    let summary = fly_in_process(scenario, plan, layout, &dir, &mut report)?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(summary)
}

/// Fly `scenario` along `plan` into the run directory `dir` (already created) in the
/// `sequential`, `parallel` or `threads` layout; `progress(done, total)` is called every tick.
pub fn fly_in_process(
    scenario: &ValidScenario,
    plan: Plan,
    layout: Layout,
    dir: &RunDir,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Summary, RunError> {
    let plan = Arc::new(plan);
    let show = dir.show_of(scenario)?;
    let graph = scenario.graph();
    let nodes: Vec<DroneNode> = (0..scenario.n())
        .map(|i| {
            let node = DroneNode::with_graph(scenario, &graph, plan.clone(), i);
            with_show(node, show.as_ref(), i)
        })
        .collect();
    let flight = Flight::new(scenario, plan, layout, dir)?;
    match layout {
        Layout::Sequential => {
            let mut link = SequentialLink::new(nodes);
            flight.fly(&mut link, dir, progress)
        }
        Layout::Parallel => {
            let mut link = match flight.pool() {
                Some(pool) => SequentialLink::parallel(nodes, pool.clone()),
                None => SequentialLink::new(nodes),
            };
            flight.fly(&mut link, dir, progress)
        }
        Layout::Threads => {
            let timeout = Duration::from_millis(scenario.simulation.answer_timeout_ms);
            let mut link =
                ThreadedSwarm::spawn(nodes, timeout).map_err(io_err(Path::new("drone threads")))?;
            flight.fly(&mut link, dir, progress)
        }
        Layout::Processes => Err(RunError::Unsupported(
            "the processes layout is started by `swarmshow launch`".into(),
        )),
    }
}
