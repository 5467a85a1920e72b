//! A run directory loaded for analysis: the log, the scenario it was flown with, the
//! leader's plan, and the plant's every-tick metrics from `summary.json` (docs/design.md §8).
//!
//! The desired trajectory of drone i is rebuilt exactly as the drones and the plant
//! compute it (docs/design.md §3): P_i^d(t) = P_0(t) − Δ_i0 and Ṗ_i^d(t) = Ṗ_0(t), with P_0
//! sampled from the plan at t = tick · dt. In a show run (its scenario has `[show]`) it
//! is the drone's designed trajectory from `show.bin` instead (docs/design.md §9), and
//! for a spare that took a lost drone's slot (a `spare_takeover` event in the log) its
//! way into the slot and then the slot's trajectory, as the plant and `swarmshow check`
//! measure the drift. Frames are the ticks the log recorded
//! (every `log_every` ticks); the plant's `summary.json` holds the metrics it computed
//! over every tick, which the analysis shows beside the frame-based ones.
//!
//! Windows: the whole run; settled, from `settle_s`; the hold, from the end of the
//! leader's path plus `settle_s` again (steady hover) to the end.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use swarmshow_runtime::files::PlanFile;
use swarmshow_runtime::show::fly::ShowFile;

use super::report::{AnalysisError, Result};
use swarmshow_core::Vec3;
use swarmshow_core::planning::{PathSample, Plan};
use swarmshow_runtime::config::{Scenario, v3};
use swarmshow_runtime::log::{LogFrame, RunLog};
use swarmshow_runtime::show::fly::{ShowFlight, Takeover};

/// Why a run directory has no `log.bin`, in words.
fn missing_log(log_path: &Path) -> String {
    if swarmshow_runtime::log::partial_path(log_path).exists() {
        "no log.bin in this run directory (only log.bin.partial: the run did not finish)".into()
    } else {
        "no log.bin in this run directory (not a run directory, or an empty one)".into()
    }
}

/// The plant's own metrics over every tick: its `summary.json`.
pub type EveryTick = swarmshow_runtime::summary::Summary;

/// A flight ready for analysis: the log with the scenario and plan that produced it.
#[derive(Debug, Clone)]
pub struct RunData {
    /// Where it came from (the run directory, or a name for an in-memory log).
    pub source: PathBuf,
    /// The scenario exactly as flown (from the log header).
    pub scenario: Scenario,
    /// The leader's path.
    pub plan: Plan,
    /// The log.
    pub log: RunLog,
    /// The plant's every-tick metrics, when `summary.json` is there.
    pub every_tick: Option<EveryTick>,
    leader: Vec<PathSample>,
    offsets: Vec<Vec3>,
    design: Option<Design>,
}

/// The designed show of a show run, with the spares' takeovers read from its log.
#[derive(Debug, Clone)]
struct Design {
    show: Arc<ShowFlight>,
    takeovers: Vec<Option<Takeover>>,
}

impl RunData {
    /// Load `log.bin`, `plan.bin` and (when present) `summary.json` of a run directory.
    /// The scenario is the one stored in the log header, i.e. exactly what was flown.
    pub fn load(run_dir: &Path) -> Result<Self> {
        if !run_dir.is_dir() {
            return Err(AnalysisError::Format {
                path: run_dir.display().to_string(),
                message: "not a run directory (a directory holding log.bin, plan.bin and \
                          scenario.toml)"
                    .into(),
            });
        }
        let log_path = run_dir.join("log.bin");
        if !log_path.exists() {
            return Err(AnalysisError::Format {
                path: run_dir.display().to_string(),
                message: missing_log(&log_path),
            });
        }
        let log = RunLog::read_run(run_dir)?;
        let origin = format!("{} (header)", log_path.display());
        let scenario = Scenario::from_toml(&log.header.scenario_toml, &origin)?;
        let plan = Plan::load(run_dir.join("plan.bin"))?;
        let summary_path = run_dir.join("summary.json");
        let limit = swarmshow_runtime::launch::SUMMARY_LIMIT;
        let every_tick = match swarmshow_files::read_input_to_string(&summary_path, limit) {
            Ok(text) => Some(
                serde_json::from_str(&text).map_err(|e| AnalysisError::Format {
                    path: summary_path.display().to_string(),
                    message: format!("not a run summary: {e}"),
                })?,
            ),
            Err(e) if e.is_not_found() => None,
            Err(e) if e.is_refused() => {
                return Err(AnalysisError::Format {
                    path: summary_path.display().to_string(),
                    message: e.reason(),
                });
            }
            Err(e) => {
                return Err(AnalysisError::Io {
                    path: summary_path.display().to_string(),
                    reason: e.into_io_error(),
                });
            }
        };
        let is_show = scenario.show.is_some();
        let data = Self::new(run_dir, scenario.into_inner(), plan, log, every_tick)?;
        if !is_show {
            return Ok(data);
        }
        let show_path = run_dir.join("show.bin");
        let show = ShowFlight::load(&show_path).map_err(|e| AnalysisError::Format {
            path: show_path.display().to_string(),
            message: format!("the design of this show run: {e}"),
        })?;
        data.with_design(Arc::new(show))
    }

    /// Measure the flight against the designed show `show` (a show run): drone i's
    /// desired trajectory becomes its designed one, or a spare's takeover once the log
    /// records it. The show must have one drone per drone of the log.
    pub fn with_design(mut self, show: Arc<ShowFlight>) -> Result<Self> {
        if show.len() != self.n() {
            return Err(AnalysisError::Format {
                path: self.source.join("show.bin").display().to_string(),
                message: format!("the show has {} drones, the log {}", show.len(), self.n()),
            });
        }
        let takeovers =
            swarmshow_runtime::show::flown::takeovers_of(&show, &self.log.events, self.dt());
        self.design = Some(Design { show, takeovers });
        Ok(self)
    }

    /// Whether the flight is measured against a designed show ([`Self::with_design`]).
    pub fn is_show(&self) -> bool {
        self.design.is_some()
    }

    /// Assemble a flight from its parts, checking that the log fits the scenario:
    /// at least one frame, and every frame carrying one entry per drone. `source`
    /// names it in errors.
    pub fn new(
        source: &Path,
        scenario: Scenario,
        plan: Plan,
        log: RunLog,
        every_tick: Option<EveryTick>,
    ) -> Result<Self> {
        let shown = || source.join("log.bin").display().to_string();
        let n = scenario.n();
        if log.frames.is_empty() {
            return Err(AnalysisError::Format {
                path: shown(),
                message: "the log holds no frame".into(),
            });
        }
        if log.header.drones as usize != n {
            return Err(AnalysisError::Format {
                path: shown(),
                message: format!(
                    "the header says {} drones, its scenario has {n}",
                    log.header.drones
                ),
            });
        }
        if !(log.header.dt.is_finite() && log.header.dt > 0.0) {
            return Err(AnalysisError::Format {
                path: shown(),
                message: format!("control period dt = {} s in the header", log.header.dt),
            });
        }
        for f in &log.frames {
            f.check_width(n).map_err(|message| AnalysisError::Format {
                path: shown(),
                message,
            })?;
        }
        let dt = log.header.dt;
        let leader = log
            .frames
            .iter()
            .map(|f| plan.sample(f.tick as f64 * dt))
            .collect();
        let offsets = scenario.drones.iter().map(|d| v3(d.offset)).collect();
        Ok(Self {
            source: source.to_path_buf(),
            scenario,
            plan,
            log,
            every_tick,
            leader,
            offsets,
            design: None,
        })
    }

    /// Number of drones N.
    pub fn n(&self) -> usize {
        self.offsets.len()
    }

    /// Control period dt, s.
    pub fn dt(&self) -> f64 {
        self.log.header.dt
    }

    /// The recorded frames, in tick order.
    pub fn frames(&self) -> &[LogFrame] {
        &self.log.frames
    }

    /// Simulation time of frame `k`, s.
    pub fn time(&self, k: usize) -> f64 {
        self.log.frames[k].tick as f64 * self.dt()
    }

    /// The first tick counted as settled: the plant's rule, round(settle_s / dt).
    pub fn settle_tick(&self) -> u64 {
        (self.scenario.simulation.settle_s / self.dt()).round() as u64
    }

    /// Whether frame `k` is after the settling time.
    pub fn is_settled(&self, k: usize) -> bool {
        self.log.frames[k].tick >= self.settle_tick()
    }

    /// Time the leader's path ends, s; the hold (hover) phase follows.
    pub fn path_end_s(&self) -> f64 {
        self.plan.duration()
    }

    /// Start of the hold window, s: the leader's path has ended and the settling time
    /// `settle_s` has passed once more, so the swarm hovers in steady state (the detours
    /// and the stop are behind it).
    pub fn hold_start_s(&self) -> f64 {
        self.path_end_s() + self.scenario.simulation.settle_s
    }

    /// Whether frame `k` is in the hold window ([`Self::hold_start_s`] on).
    pub fn is_hold(&self, k: usize) -> bool {
        self.time(k) >= self.hold_start_s()
    }

    /// The leader P_0, Ṗ_0, P̈_0 at frame `k`.
    pub fn leader(&self, k: usize) -> PathSample {
        self.leader[k]
    }

    /// The slot of drone `i` at frame `k`, m: P_i^d = P_0 − Δ_i0, or in a show run the
    /// drone's designed position.
    pub fn desired_position(&self, k: usize, i: usize) -> Vec3 {
        self.desired(k, i).0
    }

    /// (P_i^d, Ṗ_i^d) of drone `i` at frame `k`.
    fn desired(&self, k: usize, i: usize) -> (Vec3, Vec3) {
        match &self.design {
            Some(d) => {
                let t = self.time(k);
                let kin = swarmshow_runtime::show::flown::designed_kinematics(
                    &d.show,
                    d.takeovers[i].as_ref(),
                    i,
                    t,
                );
                (kin.p, kin.v)
            }
            None => (self.leader[k].p - self.offsets[i], self.leader[k].v),
        }
    }

    /// Position P_i of drone `i` at frame `k`, m.
    pub fn position(&self, k: usize, i: usize) -> Vec3 {
        part(&self.log.frames[k].states[i], 0)
    }

    /// Tracking errors (P̃_i, Ṽ_i) = (P_i − P_i^d, V_i − Ṗ_i^d) of drone `i` at frame `k`.
    pub fn tracking_error(&self, k: usize, i: usize) -> (Vec3, Vec3) {
        let s = &self.log.frames[k].states[i];
        let (p, v) = self.desired(k, i);
        (part(s, 0) - p, part(s, 1) - v)
    }

    /// Euler angles Θ_i and rates Ω_i of drone `i` at frame `k`, rad and rad/s.
    pub fn attitude(&self, k: usize, i: usize) -> (Vec3, Vec3) {
        let s = &self.log.frames[k].states[i];
        (part(s, 2), part(s, 3))
    }

    /// Whether drone `i` is alive at frame `k`.
    pub fn alive(&self, k: usize, i: usize) -> bool {
        self.log.frames[k].alive[i]
    }

    /// Live drones at frame `k`, in id order.
    pub fn live(&self, k: usize) -> impl Iterator<Item = usize> + '_ {
        (0..self.n()).filter(move |&i| self.alive(k, i))
    }
}

/// Component `k` (0 = P, 1 = V, 2 = Θ, 3 = Ω) of a 12-state vector.
fn part(s: &[f64; 12], k: usize) -> Vec3 {
    Vec3::new(s[3 * k], s[3 * k + 1], s[3 * k + 2])
}
