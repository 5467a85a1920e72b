//! The plant loop over any [`PlantLink`] (docs/design.md §2.2): each tick it builds
//! and sends the frames, collects the commands, handles losses (spares, graph
//! changes), folds the tick into the state hash and hands it to its sinks
//! ([`FlightSink`]), then steps the plant. It writes nothing itself.

use std::sync::Arc;

use rayon::prelude::*;

use swarmshow_core::Vec3;
use swarmshow_core::faults::{Fault, FaultSchedule};
use swarmshow_core::formation::Graph;
use swarmshow_core::msg::{
    Command, MAX_PERCEIVED_DRONES, MAX_PERCEIVED_OBSTACLES, SensorFrame, StateVector,
};
use swarmshow_core::node::Plant;
use swarmshow_core::planning::Plan;
use swarmshow_transport::{Layout, PlantLink};

use super::dir::check_flight;
use super::layout::{PARALLEL_MIN_DRONES, worker_pool};
use super::sinks::{FlightEnd, FlightSink, TickView, standard_sinks};
use super::{RunDir, RunError, tick_count};
use crate::config::{ValidScenario, v3};
use crate::log::{Event, EventKind, StateHash};
use crate::show::fly::{ShowFlight, Takeover};
use crate::summary::{Connectivity, FailsafeRecord, NavigationSummary, Summary};
use swarmshow_core::msg::{failsafe as fs, nav_mode};

/// Everything the plant side keeps during a flight.
pub struct Flight {
    scenario: ValidScenario,
    plan: Arc<Plan>,
    plant: Plant,
    offsets: Vec<Vec3>,
    show: Option<Arc<ShowFlight>>,
    sinks: Sinks,
    /// The state hash over every tick (docs/design.md §5.3): the flight's own, so every
    /// run publishes one whatever its sinks.
    hash: StateHash,
    ticks: u64,
    layout: Layout,
    /// The worker pool of the parallel layout (frames and physics are built on it).
    pool: Option<Arc<rayon::ThreadPool>>,
}

/// The sinks of a flight, in order, and every event handed to them.
struct Sinks {
    sinks: Vec<Box<dyn FlightSink>>,
    /// Every event so far, in the order it happened.
    events: Vec<Event>,
    /// Events a sink raised in its last `tick`, waiting to be handed to every sink.
    raised: Vec<Event>,
}

impl Sinks {
    /// Hand `e` to every sink and keep it for the summary.
    fn event(&mut self, e: Event) -> Result<(), RunError> {
        for sink in &mut self.sinks {
            sink.event(&e)?;
        }
        self.events.push(e);
        Ok(())
    }

    /// Hand the tick to each sink in order, and what each raised to every sink before
    /// the next one's tick.
    fn tick(&mut self, view: &TickView<'_>) -> Result<(), RunError> {
        for s in 0..self.sinks.len() {
            self.sinks[s].tick(view, &mut self.raised)?;
            for e in std::mem::take(&mut self.raised) {
                self.event(e)?;
            }
        }
        Ok(())
    }

    /// Finish each sink in order, each completing the summary the earlier ones left.
    fn finish(&mut self, end: &FlightEnd<'_>, summary: &mut Summary) -> Result<(), RunError> {
        for sink in &mut self.sinks {
            sink.finish(end, summary)?;
        }
        Ok(())
    }
}

/// The bookkeeping of losses over a flight.
struct LossTally {
    /// Every drone lost, in loss order.
    lost_ever: Vec<u32>,
    /// The losses outside the fault schedule, as the crashes that replay them.
    unscheduled: Vec<Fault>,
    /// The live graph: one point at the start and one at every change.
    connectivity: Vec<Connectivity>,
    /// Per drone, the lost slot it flies as a spare (with its takeover path).
    takeovers: Vec<Option<(usize, Takeover)>>,
}

/// What the flight tallies of the drones' navigation and failsafes, every tick.
struct NavTally {
    /// Per drone, the failsafe bits its last command carried.
    fired: Vec<u8>,
    /// Every failsafe that fired.
    records: Vec<FailsafeRecord>,
    /// Σ |p̂ − p|² and the count of its terms.
    sum_sq: f64,
    count: u64,
    /// The largest |p̂ − p|, its drone and tick.
    max: (f64, u32, u64),
}

impl Flight {
    /// Prepare a flight of `scenario` along `plan` into the run directory `dir`, with
    /// the standard sinks ([`standard_sinks`]: metrics, `log.bin`, the show check of
    /// a show, `losses.toml` and `summary.json`).
    pub fn new(
        scenario: &ValidScenario,
        plan: Arc<Plan>,
        layout: Layout,
        dir: &RunDir,
    ) -> Result<Self, RunError> {
        let ticks = tick_count(scenario, &plan);
        check_flight(scenario, ticks)?;
        let show = dir.show_of(scenario)?;
        let sinks = standard_sinks(scenario, layout, dir, ticks, show.is_some())?;
        Self::assemble(scenario, plan, layout, show, sinks, ticks)
    }

    /// Prepare a flight of `scenario` along `plan` that reports only to `sinks`, in
    /// their order; `show` is the designed show of a show scenario (`None` without
    /// `[show]`). With only a [`super::MetricsSink`] it writes no file and returns the
    /// summary's numbers.
    pub fn with_sinks(
        scenario: &ValidScenario,
        plan: Arc<Plan>,
        layout: Layout,
        show: Option<Arc<ShowFlight>>,
        sinks: Vec<Box<dyn FlightSink>>,
    ) -> Result<Self, RunError> {
        let ticks = tick_count(scenario, &plan);
        check_flight(scenario, ticks)?;
        match (&scenario.show, &show) {
            (Some(_), Some(s)) if s.len() != scenario.n() => {
                return Err(RunError::Show(format!(
                    "the show has {} drones, the scenario {}",
                    s.len(),
                    scenario.n()
                )));
            }
            (Some(_), None) => {
                return Err(RunError::Show(
                    "a show scenario needs its designed show".into(),
                ));
            }
            (None, Some(_)) => {
                return Err(RunError::Show(
                    "a designed show was given for a scenario without [show]".into(),
                ));
            }
            _ => {}
        }
        Self::assemble(scenario, plan, layout, show, sinks, ticks)
    }

    fn assemble(
        scenario: &ValidScenario,
        plan: Arc<Plan>,
        layout: Layout,
        show: Option<Arc<ShowFlight>>,
        sinks: Vec<Box<dyn FlightSink>>,
        ticks: u64,
    ) -> Result<Self, RunError> {
        Ok(Self {
            scenario: scenario.clone(),
            offsets: scenario.drones.iter().map(|d| v3(d.offset)).collect(),
            show,
            plant: Plant::new(&scenario.params()),
            plan,
            sinks: Sinks {
                sinks,
                events: Vec::new(),
                raised: Vec::new(),
            },
            hash: StateHash::new(),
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

    /// Fly every tick over `link`, then finish every sink (the standard ones write the
    /// log's end, `losses.toml` and `summary.json`) and return the summary.
    /// `progress(done, total)` is called every tick.
    pub fn fly(
        mut self,
        link: &mut dyn PlantLink,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<Summary, RunError> {
        let n = self.scenario.n();
        let dt = self.plant.dt();
        let mut frames: Vec<SensorFrame> = Vec::with_capacity(n);
        let mut commands = vec![Command::default(); n];
        let mut states = vec![[0.0; 12]; n];
        let mut positions = vec![Vec3::zeros(); n];
        let mut desired = vec![Vec3::zeros(); n];
        let schedule = FaultSchedule::new(&self.scenario.faults, self.scenario.simulation.seed);
        // Per drone, which of `CUT_FLAGS` its previous frame had.
        let mut cut_before = vec![0u32; n];
        let graph = self.scenario.graph();
        let mut losses = LossTally {
            lost_ever: Vec::new(),
            unscheduled: Vec::new(),
            connectivity: vec![self.connectivity_point(&graph, 0)],
            takeovers: vec![None; n],
        };
        let mut fault_starts: Vec<(u64, usize)> = self
            .scenario
            .faults
            .iter()
            .enumerate()
            .map(|(n, f)| (f.start_tick(), n))
            .collect();
        fault_starts.sort();
        let mut next_fault = 0;
        let mut nav = NavTally {
            fired: vec![0; n],
            records: Vec::new(),
            sum_sq: 0.0,
            count: 0,
            max: (0.0, 0, 0),
        };
        let pool = self.pool.clone();
        for k in 0..self.ticks {
            self.note_faults(k, &fault_starts, &mut next_fault)?;
            self.plant.frames_into(&mut frames, pool.as_deref());
            self.note_cut_frames(k, &frames, &mut cut_before)?;
            for f in &mut frames {
                if let Some((slot, _)) = &losses.takeovers[f.drone as usize] {
                    f.takeover = *slot as u32 + 1;
                }
            }
            link.send_frames(&frames)?;
            let lost = link.collect(k, self.plant.alive(), &mut commands)?;
            self.handle_losses(k, lost, &schedule, &graph, &mut losses)?;
            silence_lost(k, self.plant.alive(), &mut commands);

            let t = k as f64 * dt;
            self.measure(
                t,
                &losses.takeovers,
                &mut states,
                &mut positions,
                &mut desired,
            );
            self.note_navigation(k, &commands, &positions, &mut nav)?;
            // The hash and the sinks (metrics, log, show check) read the tick while the
            // bodies integrate beside them (`Plant::step_beside`).
            let (sinks, hash) = (&mut self.sinks, &mut self.hash);
            let (frames, states, commands_ref) = (&frames, &states, &commands);
            let (positions_ref, desired_ref) = (&positions, &desired);
            self.plant
                .step_beside(&commands, pool.as_deref(), |plant| {
                    hash.tick(k, plant.alive(), states, commands_ref);
                    sinks.tick(&TickView {
                        tick: k,
                        t_s: t,
                        plant,
                        frames,
                        states,
                        commands: commands_ref,
                        positions: positions_ref,
                        desired: desired_ref,
                        alive: plant.alive(),
                    })
                })?;
            progress(k + 1, self.ticks);
        }
        link.finish(self.ticks, self.plant.alive())?;
        self.finish(losses, nav)
    }

    /// Tally the estimate's error of every live drone at tick `k`, and record a
    /// `failsafe` event for each failsafe a drone's command says has newly fired.
    fn note_navigation(
        &mut self,
        k: u64,
        commands: &[Command],
        positions: &[Vec3],
        nav: &mut NavTally,
    ) -> Result<(), RunError> {
        let alive = self.plant.alive();
        let mut new = Vec::new();
        for (i, c) in commands.iter().enumerate() {
            if !alive[i] {
                continue;
            }
            let tel = &c.telemetry;
            let e = (v3(tel.nav_p) - positions[i]).norm();
            nav.sum_sq += e * e;
            nav.count += 1;
            if e > nav.max.0 {
                nav.max = (e, i as u32, k);
            }
            let started = tel.failsafe & !nav.fired[i];
            nav.fired[i] |= tel.failsafe;
            for bit in [
                fs::POSITIONING,
                fs::GEOFENCE,
                fs::NO_SHARES,
                fs::LOW_BATTERY,
            ] {
                if started & bit != 0 {
                    new.push((i, bit, *tel));
                }
            }
        }
        if new.is_empty() {
            return Ok(());
        }
        let config = self.scenario.failsafe.clone().unwrap_or_default();
        let t = k as f64 * self.plant.dt();
        for (i, bit, tel) in new {
            let (reason, action) = match bit {
                fs::POSITIONING => (
                    format!(
                        "positioning {} for {} s (requires {})",
                        nav_mode::name(tel.nav_mode),
                        config.positioning.grace_s,
                        config.positioning.require.name()
                    ),
                    serde_name(&config.positioning.action),
                ),
                fs::GEOFENCE => (
                    format!(
                        "estimate ({:.2}, {:.2}, {:.2}) m outside the geofence",
                        tel.nav_p[0], tel.nav_p[1], tel.nav_p[2]
                    ),
                    serde_name(&config.geofence.action),
                ),
                fs::LOW_BATTERY => {
                    let left = self.plant.battery(i).map_or(0.0, |b| b.remaining_pct);
                    let reserve = self.scenario.drone.battery.map_or(0.0, |b| b.reserve_pct);
                    (
                        format!("battery {left:.1} % at its reserve of {reserve} %"),
                        serde_name(&config.low_battery.action),
                    )
                }
                _ => (
                    format!(
                        "no share from any neighbour for {} s",
                        config.no_shares.grace_s
                    ),
                    serde_name(&config.no_shares.action),
                ),
            };
            let kind = fs::kind_name(bit);
            nav.records.push(FailsafeRecord {
                kind: kind.to_string(),
                drone: i as u32,
                t_s: t,
                action: action.clone(),
            });
            self.event(Event {
                tick: k,
                kind: EventKind::Failsafe,
                drone: Some(i as u32),
                other: None,
                detail: format!(
                    "{kind}: {reason} → {action} (in force: {})",
                    fs::action_name(tel.failsafe_action)
                ),
            })?;
        }
        Ok(())
    }

    /// Hand `e` to every sink and keep it for the summary.
    fn event(&mut self, e: Event) -> Result<(), RunError> {
        self.sinks.event(e)
    }

    /// A `fault` event for each scheduled fault that starts at `k`; `starts` is every
    /// fault's (start tick, index) in order, `next` the first not yet started.
    fn note_faults(
        &mut self,
        k: u64,
        starts: &[(u64, usize)],
        next: &mut usize,
    ) -> Result<(), RunError> {
        while *next < starts.len() && starts[*next].0 <= k {
            let f = self.scenario.faults[starts[*next].1].clone();
            self.event(Event {
                tick: k,
                kind: EventKind::Fault,
                drone: f.drone().map(|d| d as u32),
                other: None,
                detail: f.describe(),
            })?;
            *next += 1;
        }
        Ok(())
    }

    /// A frame that cannot carry every drone or obstacle surface within R_d keeps the
    /// nearest; each time a drone's perception starts being cut short (of drones, of
    /// obstacles) is an event.
    fn note_cut_frames(
        &mut self,
        k: u64,
        frames: &[SensorFrame],
        cut_before: &mut [u32],
    ) -> Result<(), RunError> {
        for f in frames {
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
        Ok(())
    }

    /// The drones that did not answer tick `k`: each is marked lost (and, outside the
    /// schedule, kept as the crash that replays it), recorded, and its show slot given
    /// to a spare; then a change of the live graph is recorded.
    fn handle_losses(
        &mut self,
        k: u64,
        lost: Vec<usize>,
        schedule: &FaultSchedule,
        graph: &Graph,
        losses: &mut LossTally,
    ) -> Result<(), RunError> {
        for i in lost {
            self.plant.mark_lost(i);
            losses.lost_ever.push(i as u32);
            if schedule.drone_fault(i, k).is_none() {
                losses.unscheduled.push(Fault::Crash { drone: i, tick: k });
            }
            self.event(Event {
                tick: k,
                kind: EventKind::DroneLost,
                drone: Some(i as u32),
                other: None,
                detail: format!("drone {i} did not answer tick {k}"),
            })?;
            self.assign_spare(i, k, &mut losses.takeovers)?;
        }
        if losses
            .connectivity
            .last()
            .is_some_and(|c| c.live != live_count(self.plant.alive()))
        {
            let point = self.connectivity_point(graph, k);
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
            losses.connectivity.push(point);
        }
        Ok(())
    }

    /// The true state, position and desired position P_i^d(t) of every drone at `t`,
    /// before this tick's physics (on the worker pool when there is one).
    fn measure(
        &self,
        t: f64,
        takeovers: &[Option<(usize, Takeover)>],
        states: &mut [StateVector],
        positions: &mut [Vec3],
        desired: &mut [Vec3],
    ) {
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
        match self.pool.as_deref() {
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
    }

    /// The summary of what the flight itself knows; each sink's `finish` adds its part.
    fn finish(mut self, losses: LossTally, nav: NavTally) -> Result<Summary, RunError> {
        let dt = self.plant.dt();
        let hash = self.hash.value();
        let mut summary = Summary {
            scenario: self.scenario.name.clone(),
            layout: self.layout.name().to_string(),
            strategy: self.scenario.control.strategy.name().to_string(),
            seed: self.scenario.simulation.seed,
            hash: StateHash::hex(hash),
            ticks: self.ticks,
            drones: self.scenario.n() as u32,
            duration_s: self.ticks as f64 * dt,
            // Without a `MetricsSink` nothing was measured: no pair, no error.
            min_separation_m: f64::INFINITY,
            min_separation_pair: [0, 0],
            min_separation_t_s: 0.0,
            min_obstacle_clearance_m: None,
            rs_violations: 0,
            rs_violation_ticks: 0,
            rms_formation_error_m: f64::NAN,
            rms_formation_error_whole_m: f64::NAN,
            max_formation_error_settled_m: 0.0,
            final_formation_error_m: 0.0,
            settle_s: self.scenario.simulation.settle_s,
            lost_drones: losses.lost_ever,
            unscheduled_losses: losses
                .unscheduled
                .iter()
                .filter_map(|f| f.drone().map(|d| d as u32))
                .collect(),
            connectivity: losses.connectivity,
            events: std::mem::take(&mut self.sinks.events),
            show: None,
            // Without a `LogSink` there is no log.
            log_bytes: 0,
            log_every: 0,
            navigation: NavigationSummary {
                mode: self
                    .scenario
                    .navigation
                    .as_ref()
                    .map_or("truth", |n| n.mode.name())
                    .to_string(),
                estimate_error_rms_m: if nav.count > 0 {
                    (nav.sum_sq / nav.count as f64).sqrt()
                } else {
                    0.0
                },
                estimate_error_max_m: nav.max.0,
                estimate_error_max_drone: (nav.count > 0).then_some(nav.max.1),
                estimate_error_max_t_s: nav.max.2 as f64 * dt,
            },
            failsafes: nav.records,
            energy: self.plant.energy().map(|e| crate::summary::EnergySummary {
                min_remaining_pct: e.min_remaining_pct,
                min_remaining_drone: e.min_remaining_drone,
                mean_used_wh: e.mean_used_wh,
                reserve_pct: e.reserve_pct,
                under_reserve: e.under_reserve,
            }),
        };
        let end = FlightEnd {
            ticks: self.ticks,
            hash,
            unscheduled: &losses.unscheduled,
        };
        self.sinks.finish(&end, &mut summary)?;
        Ok(summary)
    }

    fn connectivity_point(&self, graph: &Graph, tick: u64) -> Connectivity {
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
}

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

/// The name serde gives an enum value (`hold`, `report`, …).
fn serde_name<T: serde::Serialize>(value: &T) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// Zero the commands of drones that are not live: whatever a lost drone's slot holds
/// never reaches the plant.
fn silence_lost(k: u64, alive: &[bool], commands: &mut [Command]) {
    for (i, c) in commands.iter_mut().enumerate() {
        if !alive[i] {
            *c = Command {
                tick: k,
                drone: i as u32,
                ..Command::default()
            };
        }
    }
}

fn live_count(alive: &[bool]) -> u32 {
    alive.iter().filter(|a| **a).count() as u32
}
