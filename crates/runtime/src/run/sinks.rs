//! What the flight loop reports to: the step reports, it writes nothing itself.
//!
//! [`Flight::fly`](super::Flight::fly) steps the plant and hands each tick to its
//! sinks, in the order they were given; what a run records is the caller's choice.
//! The standard run ([`standard_sinks`]) attaches, in this order:
//!
//! - [`MetricsSink`]: the safety and formation metrics over every tick, from true
//!   states (docs/design.md §8), which raise the proximity events;
//! - [`LogSink`]: `log.bin`, a frame every `log_every` ticks, every event, and the end
//!   record with the state hash over every tick;
//! - [`ShowCheckSink`] (show scenarios): the flight as written to `log.bin`, checked
//!   and compared with its design;
//! - [`RunFilesSink`]: `losses.toml` and `summary.json`.
//!
//! A run that needs only the summary numbers attaches only a [`MetricsSink`]
//! ([`Flight::with_sinks`](super::Flight::with_sinks)) and writes nothing.

use std::path::{Path, PathBuf};

use swarmshow_core::Vec3;
use swarmshow_core::faults::Fault;
use swarmshow_core::metrics::FlightMetrics;
use swarmshow_core::msg::{Command, SensorFrame, StateVector};
use swarmshow_core::node::PlantView;
use swarmshow_core::workers::Workers;
use swarmshow_transport::Layout;

use super::{Losses, RunDir, RunError, write_atomic};
use crate::config::{Scenario, ValidScenario};
use crate::log::{Event, LogFrame, LogHeader, LogOrigin, Record, Recorder};
use crate::summary::{ShowSummary, Summary};

/// What one tick produced, handed to every sink after the drones answered and before
/// the plant steps: the states are those before this tick's physics (docs/design.md
/// §2.2, step 6).
#[derive(Clone, Copy)]
pub struct TickView<'a> {
    /// The tick k.
    pub tick: u64,
    /// Its time t = k·dt, s.
    pub t_s: f64,
    /// The plant, not yet stepped (its bodies integrate while the sinks run): liveness,
    /// obstacles, perception grid, disturbances.
    pub plant: PlantView<'a>,
    /// The frames sent this tick, one per live drone in id order (spares' takeovers
    /// stamped).
    pub frames: &'a [SensorFrame],
    /// Each drone's true 12-state, in id order.
    pub states: &'a [StateVector],
    /// Each drone's command of this tick (zero for drones that are not live).
    pub commands: &'a [Command],
    /// Each drone's true position, world frame, m.
    pub positions: &'a [Vec3],
    /// Each drone's desired position P_i^d(t), world frame, m: its formation slot, its
    /// designed show trajectory, or the takeover path of a spare.
    pub desired: &'a [Vec3],
    /// Which drones are live (answered every tick so far).
    pub alive: &'a [bool],
}

/// How the flight ended, handed to every sink's [`FlightSink::finish`].
#[derive(Clone, Copy)]
pub struct FlightEnd<'a> {
    /// Ticks flown.
    pub ticks: u64,
    /// The state hash over every tick (docs/design.md §5.3).
    pub hash: u64,
    /// The losses outside the fault schedule, as the crashes that replay them, in loss
    /// order.
    pub unscheduled: &'a [Fault],
}

/// Something the flight loop reports to.
///
/// The loop calls, per tick, [`event`](Self::event) for each event of the tick as it
/// happens (faults starting, frames cut short, losses, spare takeovers, graph
/// changes), then [`tick`](Self::tick) of each sink in order; an event a sink raises
/// in its `tick` is handed to every sink's `event` right after that `tick` returns, so
/// a recorder placed after the metrics writes it in the tick it happened, before the
/// tick's frame. After the last tick, [`finish`](Self::finish) of each sink in order,
/// each completing the summary the earlier ones left. A sink is `Send`: in the
/// parallel layout its `tick` runs on a worker while the bodies integrate.
pub trait FlightSink: Send {
    /// One tick, after the drones answered, while the plant steps; push into
    /// `raised` any event it finds.
    fn tick(&mut self, tick: &TickView<'_>, raised: &mut Vec<Event>) -> Result<(), RunError>;

    /// One event, in the order they happen.
    fn event(&mut self, _event: &Event) -> Result<(), RunError> {
        Ok(())
    }

    /// The flight is over: add what this sink measured to `summary`, finish its files.
    fn finish(&mut self, end: &FlightEnd<'_>, summary: &mut Summary) -> Result<(), RunError>;
}

/// The sinks of a standard run into `dir`, in the order they must run (see the module
/// documentation): metrics, log, show check (when `show`), run files.
pub fn standard_sinks(
    scenario: &ValidScenario,
    layout: Layout,
    dir: &RunDir,
    ticks: u64,
    show: bool,
) -> Result<Vec<Box<dyn FlightSink>>, RunError> {
    let mut sinks: Vec<Box<dyn FlightSink>> = vec![
        Box::new(MetricsSink::new(scenario)),
        Box::new(LogSink::create(&dir.log(), scenario, layout, ticks)?),
    ];
    if show {
        sinks.push(Box::new(ShowCheckSink::new(&dir.dir)));
    }
    sinks.push(Box::new(RunFilesSink::new(dir)));
    Ok(sinks)
}

/// The plant-side safety and formation metrics over every tick (docs/design.md §8):
/// the summary's separation, clearance, R_s violation and formation error figures.
pub struct MetricsSink {
    metrics: FlightMetrics,
    /// The control period, s: the time of a tick is tick · dt.
    dt: f64,
}

impl MetricsSink {
    /// Metrics of a flight of `scenario`; the settled figures start at `settle_s`.
    pub fn new(scenario: &Scenario) -> Self {
        let sim = &scenario.simulation;
        let settle_tick = (sim.settle_s / sim.dt).round() as u64;
        Self {
            metrics: FlightMetrics::new(
                scenario.n(),
                scenario.obstacles.len(),
                scenario.apf.r_s,
                settle_tick,
            ),
            dt: sim.dt,
        }
    }
}

impl FlightSink for MetricsSink {
    fn tick(&mut self, v: &TickView<'_>, raised: &mut Vec<Event>) -> Result<(), RunError> {
        raised.extend(self.metrics.update_with(
            v.tick,
            v.positions,
            v.alive,
            v.plant.present(),
            v.desired,
            v.plant.obstacles(),
            Some(v.plant.perception_grid()),
        ));
        Ok(())
    }

    fn finish(&mut self, _end: &FlightEnd<'_>, s: &mut Summary) -> Result<(), RunError> {
        let m = &self.metrics;
        s.min_separation_m = m.min_separation;
        s.min_separation_pair = [m.min_separation_at.0, m.min_separation_at.1];
        s.min_separation_t_s = m.min_separation_at.2 as f64 * self.dt;
        s.min_obstacle_clearance_m = m.min_clearance.is_finite().then_some(m.min_clearance);
        s.rs_violations = m.rs_violations;
        s.rs_violation_ticks = m.violation_ticks;
        s.rms_formation_error_m = m.rms_settled();
        s.rms_formation_error_whole_m = m.rms_whole();
        s.max_formation_error_settled_m = m.max_settled_error;
        s.final_formation_error_m = m.final_error;
        Ok(())
    }
}

/// `log.bin` (docs/design.md §8): the header, a frame every `log_every` ticks (true
/// states before the tick's physics, commands, liveness, disturbances), every event
/// as it happens, and the end record with the state hash over every tick. Written to
/// `log.bin.partial` and renamed when the flight finishes.
pub struct LogSink {
    recorder: Option<Recorder>,
    path: PathBuf,
    log_every: u64,
}

impl LogSink {
    /// Start the log of a flight of `ticks` ticks of `scenario` in `layout` at `path`,
    /// bound to the `scenario.toml`, `plan.bin` and `show.bin` beside it ([`LogOrigin`]).
    pub fn create(
        path: &Path,
        scenario: &ValidScenario,
        layout: Layout,
        ticks: u64,
    ) -> Result<Self, RunError> {
        let sim = &scenario.simulation;
        let header = LogHeader {
            scenario_toml: scenario.to_toml(),
            seed: sim.seed,
            drones: scenario.n() as u32,
            dt: sim.dt,
            ticks,
            log_every: sim.log_every,
            layout: layout.name().to_string(),
            software_version: env!("CARGO_PKG_VERSION").to_string(),
            origin: LogOrigin::of_run_dir(path.parent().unwrap_or(Path::new(".")))?,
        };
        Ok(Self {
            recorder: Some(Recorder::create(path, header)?),
            path: path.to_path_buf(),
            log_every: sim.log_every,
        })
    }

    fn recorder(&mut self) -> Result<&mut Recorder, RunError> {
        self.recorder.as_mut().ok_or_else(|| {
            RunError::Invalid(format!(
                "{}: the log is already finished",
                self.path.display()
            ))
        })
    }
}

impl FlightSink for LogSink {
    fn tick(&mut self, v: &TickView<'_>, _raised: &mut Vec<Event>) -> Result<(), RunError> {
        if v.tick.is_multiple_of(self.log_every) {
            let frame = LogFrame {
                tick: v.tick,
                states: v.states.to_vec(),
                commands: v.commands.to_vec(),
                alive: v.alive.to_vec(),
                disturbance: (0..v.states.len())
                    .map(|i| v.plant.disturbance(i, v.t_s).into())
                    .collect(),
            };
            self.recorder()?.write(&Record::Frame(frame))?;
        }
        Ok(())
    }

    fn event(&mut self, e: &Event) -> Result<(), RunError> {
        self.recorder()?.write(&Record::Event(e.clone()))?;
        Ok(())
    }

    fn finish(&mut self, end: &FlightEnd<'_>, s: &mut Summary) -> Result<(), RunError> {
        if let Some(r) = self.recorder.take() {
            r.finish(end.ticks, end.hash)?;
        }
        s.log_bytes = std::fs::metadata(&self.path).map_or(0, |m| m.len());
        s.log_every = self.log_every;
        Ok(())
    }
}

/// The show check of a show run (docs/design.md §9): the flight as written to the run
/// directory's `log.bin`, checked for safety and compared with its design. It reads
/// the finished log, so it comes after the [`LogSink`] of the same directory.
pub struct ShowCheckSink {
    dir: PathBuf,
}

impl ShowCheckSink {
    /// Check the show flown into the run directory `dir`.
    pub fn new(dir: &Path) -> Self {
        Self {
            dir: dir.to_path_buf(),
        }
    }
}

impl FlightSink for ShowCheckSink {
    fn tick(&mut self, _v: &TickView<'_>, _raised: &mut Vec<Event>) -> Result<(), RunError> {
        Ok(())
    }

    fn finish(&mut self, _end: &FlightEnd<'_>, s: &mut Summary) -> Result<(), RunError> {
        // The check runs on a pool of one thread per core, built for it: the core starts
        // no thread of its own.
        let pool = super::worker_pool()?;
        let (report, drift) = crate::show::files::check_run(
            &self.dir,
            |l| l,
            swarmshow_core::show::DEFAULT_FPS,
            Workers::Pool(&pool),
            &mut |_, _| {},
        )
        .map_err(|e| RunError::Show(e.to_string()))?;
        s.show = Some(ShowSummary {
            drift_rms_m: drift.rms_m,
            drift_max_m: drift.max_m,
            drift_max_drone: drift.max_drone,
            drift_holds_rms_m: drift.holds_rms_m,
            drift_transitions_rms_m: drift.transitions_rms_m,
            min_distance_m: report.min_distance_m,
            violations: report.violations.len(),
            safety_passed: report.passed(),
        });
        Ok(())
    }
}

/// The run directory's `losses.toml` and `summary.json`, written whole when the
/// flight finishes. It writes the summary as the earlier sinks completed it, so it
/// comes last.
pub struct RunFilesSink {
    dir: RunDir,
}

impl RunFilesSink {
    /// Write into the run directory `dir`.
    pub fn new(dir: &RunDir) -> Self {
        Self { dir: dir.clone() }
    }
}

impl FlightSink for RunFilesSink {
    fn tick(&mut self, _v: &TickView<'_>, _raised: &mut Vec<Event>) -> Result<(), RunError> {
        Ok(())
    }

    fn finish(&mut self, end: &FlightEnd<'_>, s: &mut Summary) -> Result<(), RunError> {
        Losses {
            faults: end.unscheduled.to_vec(),
        }
        .save(&self.dir.losses())?;
        write_atomic(&self.dir.summary(), s.to_json().as_bytes())
    }
}
