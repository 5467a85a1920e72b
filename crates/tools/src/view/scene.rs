//! What the viewer shows, sampled at the viewer's frame rate: every drone's position
//! and LED colour per frame, the designed positions (ghosts: a show's design, a run's
//! formation slots P_0(t) − offset_i), the checks each drone breaks at each frame, the
//! close pairs, the failsafe action of each drone (runs and flown shows: what its
//! telemetry reported, as changes), the chart series, the events, the violations of the
//! safety check, and the static world (home grid, obstacles, airspace box, leader path).
//!
//! Three sources give a scene: a designed show (a storyboard or a Skybrush zip), the run
//! directory of a flown show ([`FlownShow`]), and the run directory of any other
//! scenario (log.bin, plan.bin, scenario.toml). Frame k is at t_k = k / fps (whole
//! milliseconds, as a Skybrush export samples), plus the end when it is not on the grid.
//! A flown or logged drone at t_k is the last recorded frame at or before t_k.
//!
//! The per-frame checks are the safety check's definitions (`show::check`) evaluated at
//! every viewer frame with the same tolerance ([`LIMIT_TOLERANCE`]): altitude p_z,
//! horizontal speed |v_xy|, climb v_z, descent −v_z, acceleration |a|, and the distance
//! of two drones both at or above the minimum navigation altitude. The list of
//! violations is the check's own report, so the page lists exactly what `swarmshow
//! check` reports; the per-frame flags colour the drones at each moment.

use std::path::Path;
use swarmshow_runtime::files::PlanFile;

use swarmshow_core::Vec3;
use swarmshow_core::geometry::{Airspace, Cylinder};
use swarmshow_core::msg::failsafe as fs;
use swarmshow_core::show::check::{
    self, Kinematics, LIMIT_TOLERANCE, Limits, ShowFrames, Violation,
};
use swarmshow_core::show::{Entry, Show};
use swarmshow_core::spatial::SpatialGrid;
use swarmshow_core::workers::Workers;
use swarmshow_runtime::config::Scenario;
use swarmshow_runtime::log::{Entry as LogEntry, EventKind, LogReader, RunLog};
use swarmshow_runtime::show::flown::{FIRMWARE_DRIFT_LIMIT_M, FlownShow};

use super::ViewError;

/// Largest number of drone-frames (drones × frames) a scene holds: 10,000 drones for
/// 10,000 frames (16 min 40 s at 10 fps). Each costs 15 bytes here and 11 in the page.
pub const MAX_DRONE_FRAMES: u64 = 100_000_000;

/// Check bits of [`Scene::flags`], in the page's legend order.
pub mod bits {
    /// Closer than the minimum distance to another drone (both above the minimum
    /// navigation altitude), or within R_s of another drone in a run.
    pub const MIN_DISTANCE: u8 = 1;
    /// Above the maximum altitude.
    pub const ALTITUDE: u8 = 2;
    /// Faster than the horizontal speed limit.
    pub const SPEED_XY: u8 = 4;
    /// Climbing faster than the climb limit.
    pub const CLIMB: u8 = 8;
    /// Descending faster than the descent limit.
    pub const DESCENT: u8 = 16;
    /// Accelerating harder than the limit.
    pub const ACCEL: u8 = 32;
}

/// What a scene was made from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SceneKind {
    /// A designed show (storyboard or Skybrush zip): no ghosts, no drift.
    Designed,
    /// The run directory of a flown show: ghosts are the design.
    Flown,
    /// The run directory of a scenario without a show: ghosts are the formation slots.
    Run,
}

/// One event of a run, placed on the time slider.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SceneEvent {
    /// Time, s.
    pub t: f64,
    /// The log's event kind (`fault`, `drone_lost`, `spare_takeover`, …).
    pub kind: String,
    /// The drone concerned.
    pub drone: Option<u32>,
    /// The other drone, or an obstacle index.
    pub other: Option<u32>,
    /// The log's detail text.
    pub detail: String,
}

/// The limits drawn on the charts (None: the chart has no limit).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct ChartLimits {
    /// Maximum altitude, m.
    pub altitude_m: Option<f64>,
    /// Minimum navigation altitude, m.
    pub nav_altitude_m: Option<f64>,
    /// Horizontal speed, m/s.
    pub speed_xy_mps: Option<f64>,
    /// Climb rate, m/s.
    pub climb_mps: Option<f64>,
    /// Descent rate, m/s.
    pub descent_mps: Option<f64>,
    /// Acceleration, m/s².
    pub accel_mps2: Option<f64>,
    /// Minimum distance between two drones, m.
    pub min_distance_m: Option<f64>,
    /// Drift from the design, m (show firmware's 3 m).
    pub drift_m: Option<f64>,
}

/// Swarm-wide series per frame over every drone, as the safety check counts them (the
/// drift: over live drones), NaN where nothing is measured (fewer than two drones
/// eligible for the distance, no ghosts for the drift).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct Charts {
    /// Highest altitude, m.
    pub altitude_max_m: Vec<f32>,
    /// Fastest horizontal speed, m/s.
    pub speed_xy_max_mps: Vec<f32>,
    /// Fastest climb (≥ 0), m/s.
    pub climb_max_mps: Vec<f32>,
    /// Fastest descent (≥ 0), m/s.
    pub descent_max_mps: Vec<f32>,
    /// Closest pair, m (a show: drones above the minimum navigation altitude).
    pub closest_m: Vec<f32>,
    /// Largest drift |P − P^d|, m.
    pub drift_max_m: Vec<f32>,
    /// RMS drift, m.
    pub drift_rms_m: Vec<f32>,
}

/// Everything the page shows, sampled at the viewer's frame rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Name of the show or scenario.
    pub name: String,
    /// What it was made from.
    pub kind: SceneKind,
    /// Drone names, in drone order.
    pub names: Vec<String>,
    /// Frame times, s.
    pub times: Vec<f64>,
    /// Positions per frame and drone, m (world frame, z up; f32 keeps 8 µm at 100 m).
    pub positions: Vec<Vec<[f32; 3]>>,
    /// Designed positions (a show's design, a run's slots) per frame and drone, m.
    pub ghosts: Option<Vec<Vec<[f32; 3]>>>,
    /// LED colour per frame and drone (dark when lost).
    pub colours: Vec<Vec<[u8; 3]>>,
    /// When each drone was lost, s.
    pub lost_s: Vec<Option<f64>>,
    /// Home positions, m.
    pub homes: Vec<[f64; 3]>,
    /// Obstacles.
    pub obstacles: Vec<Cylinder>,
    /// The airspace box.
    pub airspace: Option<Airspace>,
    /// The virtual leader's path P_0(t), sampled (runs only), m.
    pub leader: Vec<[f64; 3]>,
    /// The show's timeline (formations and their holds).
    pub timeline: Vec<Entry>,
    /// Events of the run.
    pub events: Vec<SceneEvent>,
    /// The safety check's violations (shows) or the run's R_s entries.
    pub violations: Vec<Violation>,
    /// (frame, drone, check bits) of every drone breaking a check, frame order.
    pub flags: Vec<(u32, u32, u8)>,
    /// (frame, i, j) of every close pair, frame order, i < j.
    pub pairs: Vec<(u32, u32, u32)>,
    /// (frame, drone, action) wherever a drone's failsafe action
    /// (`msg::failsafe::ACTION_*`) differs from the frame before (frame 0: from
    /// `ACTION_NONE`), frame order, then drone order. Empty for a designed show.
    pub failsafe: Vec<(u32, u32, u8)>,
    /// Limits drawn on the charts.
    pub limits: ChartLimits,
    /// Swarm-wide chart series.
    pub charts: Charts,
    /// Frames per second the scene was sampled at.
    pub fps: f64,
}

/// The per-frame checks (module docs).
#[derive(Debug, Clone, Copy)]
struct FrameLimits {
    /// Pairs closer than this are close, m.
    min_distance: f64,
    /// Pairs count only when both are at or above this altitude, m.
    nav_altitude: f64,
    altitude: f64,
    speed_xy: f64,
    climb: f64,
    descent: f64,
    accel: f64,
}

impl FrameLimits {
    fn of_show(l: &Limits) -> Self {
        let over = |x: f64| x * (1.0 + LIMIT_TOLERANCE);
        Self {
            min_distance: l.min_distance_m * (1.0 - LIMIT_TOLERANCE),
            nav_altitude: l.min_nav_altitude_m,
            altitude: over(l.max_altitude_m),
            speed_xy: over(l.max_speed_xy_mps),
            climb: over(l.max_speed_z_up()),
            descent: over(l.max_speed_z_mps),
            accel: over(l.max_accel_mps2),
        }
    }
}

/// Accumulates frames into a scene.
struct Builder {
    scene: Scene,
    limits: FrameLimits,
    grid: SpatialGrid,
    points: Vec<Vec3>,
    pairs: Vec<(u32, u32, f64)>,
    /// Each drone's failsafe action of the last frame pushed.
    actions: Vec<u8>,
}

/// The failsafe action of every drone at each recorded log frame, kept as its changes
/// (a drone's action changes a few times in a flight at most), replayed in frame order.
struct ActionTrack {
    /// (recorded frame, drone, action), frame order.
    changes: Vec<(usize, u32, u8)>,
    /// Actions at the current frame.
    now: Vec<u8>,
    /// Next change to apply.
    next: usize,
    /// Recorded frames seen.
    frames: usize,
}

impl ActionTrack {
    fn new(n: usize) -> Self {
        Self {
            changes: Vec::new(),
            now: vec![fs::ACTION_NONE; n],
            next: 0,
            frames: 0,
        }
    }

    /// Append the next recorded frame's actions.
    fn record(&mut self, actions: impl Iterator<Item = u8>) {
        for (i, (a, last)) in actions.zip(&mut self.now).enumerate() {
            if a != *last {
                self.changes.push((self.frames, i as u32, a));
                *last = a;
            }
        }
        self.frames += 1;
    }

    /// The actions at recorded frame `k`; `k` must not decrease between calls after
    /// [`Self::rewind`].
    fn at(&mut self, k: usize) -> &[u8] {
        while let Some(&(f, i, a)) = self.changes.get(self.next) {
            if f > k {
                break;
            }
            if let Some(x) = self.now.get_mut(i as usize) {
                *x = a;
            }
            self.next += 1;
        }
        &self.now
    }

    /// Back to before the first frame, for replaying.
    fn rewind(&mut self) {
        self.now.fill(fs::ACTION_NONE);
        self.next = 0;
    }

    /// The failsafe actions of a run directory's log, read one record at a time (a
    /// flown show keeps no telemetry).
    fn of_run(dir: &Path, n: usize) -> Result<Self, ViewError> {
        let mut reader = LogReader::open_run(dir)?;
        let mut track = Self::new(n);
        loop {
            match reader.next_entry()? {
                LogEntry::Frame(f) => {
                    if f.commands.len() != n {
                        return Err(ViewError::Input(format!(
                            "{}: frame of tick {} is not {n} drones",
                            dir.join("log.bin").display(),
                            f.tick
                        )));
                    }
                    track.record(f.commands.iter().map(|c| c.telemetry.failsafe_action));
                }
                LogEntry::Event(_) => {}
                LogEntry::End { .. } => break,
            }
        }
        track.rewind();
        Ok(track)
    }
}

/// Frame times at `fps` up to `end_s`, s (whole milliseconds).
fn frame_times(end_s: f64, fps: f64, drones: usize) -> Result<Vec<f64>, ViewError> {
    swarmshow_runtime::show::files::validate_fps("--fps", fps)?;
    if !(end_s.is_finite() && end_s >= 0.0) {
        return Err(ViewError::Input(format!(
            "duration {end_s} s: must be finite and >= 0"
        )));
    }
    let frames = (end_s * fps).floor() as u64 + 2;
    if frames.saturating_mul(drones as u64) > MAX_DRONE_FRAMES {
        return Err(ViewError::TooBig {
            drones,
            frames,
            max: MAX_DRONE_FRAMES,
        });
    }
    Ok(swarmshow_core::show::sample_times_ms(end_s, fps)
        .into_iter()
        .map(|ms| ms as f64 / 1000.0)
        .collect())
}

fn f32x3(p: &Vec3) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

impl Builder {
    fn new(name: &str, kind: SceneKind, names: Vec<String>, fps: f64, limits: FrameLimits) -> Self {
        let n = names.len();
        Self {
            scene: Scene {
                name: name.to_string(),
                kind,
                names,
                times: Vec::new(),
                positions: Vec::new(),
                ghosts: None,
                colours: Vec::new(),
                lost_s: vec![None; n],
                homes: Vec::new(),
                obstacles: Vec::new(),
                airspace: None,
                leader: Vec::new(),
                timeline: Vec::new(),
                events: Vec::new(),
                violations: Vec::new(),
                flags: Vec::new(),
                pairs: Vec::new(),
                failsafe: Vec::new(),
                limits: ChartLimits::default(),
                charts: Charts::default(),
                fps,
            },
            limits,
            grid: SpatialGrid::new(),
            points: Vec::with_capacity(n),
            pairs: Vec::new(),
            actions: vec![fs::ACTION_NONE; n],
        }
    }

    /// The failsafe actions of the frame just pushed: the changes are kept.
    fn failsafe(&mut self, actions: &[u8]) {
        let frame = self.scene.times.len().saturating_sub(1) as u32;
        for (i, (&a, last)) in actions.iter().zip(&mut self.actions).enumerate() {
            if a != *last {
                self.scene.failsafe.push((frame, i as u32, a));
                *last = a;
            }
        }
    }

    /// Add frame `t`: kinematics, colours, liveness and (optionally) the ghosts.
    fn push(
        &mut self,
        t: f64,
        kin: &[Kinematics],
        colours: Vec<[u8; 3]>,
        alive: &[bool],
        ghosts: Option<Vec<[f32; 3]>>,
    ) {
        let frame = self.scene.times.len() as u32;
        let l = self.limits;
        let s = &mut self.scene;
        let (mut alt, mut vxy_max, mut up_max, mut down_max) =
            (f32::NAN, f32::NAN, f32::NAN, f32::NAN);
        let nan_max = |m: f32, x: f64| {
            let x = x as f32;
            if m.is_nan() || x > m { x } else { m }
        };
        let mut bits_of = vec![0u8; kin.len()];
        // Lost drones too, as the safety check counts them: a falling drone is a hazard.
        for (i, k) in kin.iter().enumerate() {
            let vxy = (k.v.x * k.v.x + k.v.y * k.v.y).sqrt();
            let a = k.a.norm();
            alt = nan_max(alt, k.p.z);
            vxy_max = nan_max(vxy_max, vxy);
            up_max = nan_max(up_max, k.v.z.max(0.0));
            down_max = nan_max(down_max, (-k.v.z).max(0.0));
            let b = &mut bits_of[i];
            if k.p.z > l.altitude {
                *b |= bits::ALTITUDE;
            }
            if vxy > l.speed_xy {
                *b |= bits::SPEED_XY;
            }
            if k.v.z > l.climb {
                *b |= bits::CLIMB;
            }
            if -k.v.z > l.descent {
                *b |= bits::DESCENT;
            }
            if a > l.accel {
                *b |= bits::ACCEL;
            }
        }
        // Close pairs, and the closest pair: the radius doubles from the minimum
        // distance until a pair is found (every pair within r is then seen).
        self.points.clear();
        self.points.extend(kin.iter().map(|k| k.p));
        let pts = &self.points;
        let eligible = |i: usize| pts[i].z >= l.nav_altitude;
        let count = (0..pts.len()).filter(|&i| eligible(i)).count();
        let mut closest = f32::NAN;
        if count >= 2 {
            let mut r = l.min_distance.max(1e-3);
            loop {
                self.grid.rebuild(pts, r, eligible);
                self.pairs.clear();
                self.grid.pairs(&mut self.pairs);
                if !self.pairs.is_empty() || r.is_infinite() {
                    break;
                }
                r = if r > 1e6 { f64::INFINITY } else { r * 2.0 };
            }
            let mut best = f64::INFINITY;
            for &(i, j, d) in &self.pairs {
                best = best.min(d);
                if d < l.min_distance {
                    let (i, j) = (i.min(j), i.max(j));
                    s.pairs.push((frame, i, j));
                    bits_of[i as usize] |= bits::MIN_DISTANCE;
                    bits_of[j as usize] |= bits::MIN_DISTANCE;
                }
            }
            if best.is_finite() {
                closest = best as f32;
            }
        }
        for (i, &b) in bits_of.iter().enumerate() {
            if b != 0 {
                s.flags.push((frame, i as u32, b));
            }
        }
        let (mut dmax, mut dsum, mut dn) = (f32::NAN, 0.0f64, 0u64);
        if let Some(g) = &ghosts {
            for (i, k) in kin.iter().enumerate() {
                if alive[i] {
                    let gp = Vec3::new(g[i][0] as f64, g[i][1] as f64, g[i][2] as f64);
                    let d = (k.p - gp).norm();
                    dmax = nan_max(dmax, d);
                    dsum += d * d;
                    dn += 1;
                }
            }
        }
        let c = &mut s.charts;
        c.altitude_max_m.push(alt);
        c.speed_xy_max_mps.push(vxy_max);
        c.climb_max_mps.push(up_max);
        c.descent_max_mps.push(down_max);
        c.closest_m.push(closest);
        c.drift_max_m.push(dmax);
        c.drift_rms_m.push(if dn > 0 {
            (dsum / dn as f64).sqrt() as f32
        } else {
            f32::NAN
        });
        s.times.push(t);
        s.positions.push(kin.iter().map(|k| f32x3(&k.p)).collect());
        s.colours.push(colours);
        if let Some(g) = ghosts {
            s.ghosts.get_or_insert_with(Vec::new).push(g);
        }
    }
}

fn show_chart_limits(l: &Limits, drift: bool) -> ChartLimits {
    ChartLimits {
        altitude_m: Some(l.max_altitude_m),
        nav_altitude_m: Some(l.min_nav_altitude_m),
        speed_xy_mps: Some(l.max_speed_xy_mps),
        climb_mps: Some(l.max_speed_z_up()),
        descent_mps: Some(l.max_speed_z_mps),
        accel_mps2: Some(l.max_accel_mps2),
        min_distance_m: Some(l.min_distance_m),
        drift_m: drift.then_some(FIRMWARE_DRIFT_LIMIT_M),
    }
}

impl Scene {
    /// A designed show sampled at `fps`, checked against `limits` at the same rate (on
    /// `workers`).
    pub fn from_show(
        show: &Show,
        limits: &Limits,
        fps: f64,
        workers: Workers<'_>,
    ) -> Result<Self, ViewError> {
        limits.validate().map_err(check::CheckError::from)?;
        let n = show.drones.len();
        let times = frame_times(show.duration_s, fps, n)?;
        let names = show.drones.iter().map(|d| d.name.clone()).collect();
        let mut b = Builder::new(
            &show.name,
            SceneKind::Designed,
            names,
            fps,
            FrameLimits::of_show(limits),
        );
        let mut kin = vec![Kinematics::default(); n];
        let alive = vec![true; n];
        for &t in &times {
            show.fill(t, &mut kin);
            let colours = (0..n).map(|i| show.colour(i, t)).collect();
            b.push(t, &kin, colours, &alive, None);
        }
        let mut s = b.scene;
        s.homes = show
            .drones
            .iter()
            .map(|d| [d.home.x, d.home.y, d.home.z])
            .collect();
        s.obstacles = show.obstacles.clone();
        s.airspace = show.airspace;
        s.timeline = show.timeline.clone();
        s.limits = show_chart_limits(limits, false);
        s.violations = check::check(show, limits, fps, workers, &mut |_, _| {})?.violations;
        Ok(s)
    }

    /// The run directory of a flown show: the flight, its design as ghosts, the check
    /// of the flight against the show's limits at `fps` (on `workers`), and the run's
    /// events.
    pub fn from_flown_run(dir: &Path, fps: f64, workers: Workers<'_>) -> Result<Self, ViewError> {
        let flown = FlownShow::from_run(dir)?;
        let scenario = Scenario::load(&dir.join("scenario.toml"))?;
        let limits = flown.design.limits.clone();
        let n = flown.design.len();
        let times = frame_times(flown.duration_s(), fps, n)?;
        let mut b = Builder::new(
            &flown.design.name,
            SceneKind::Flown,
            flown.design.names.clone(),
            fps,
            FrameLimits::of_show(&limits),
        );
        let mut track = ActionTrack::of_run(dir, n)?;
        if track.frames != flown.times.len() {
            return Err(ViewError::Input(format!(
                "{}: {} recorded frames read twice as {}",
                dir.join("log.bin").display(),
                flown.times.len(),
                track.frames
            )));
        }
        let mut kin = vec![Kinematics::default(); n];
        for &t in &times {
            let k = flown.times.partition_point(|&x| x <= t).saturating_sub(1);
            flown.fill(t, &mut kin);
            let ghosts = (0..n).map(|i| f32x3(&flown.designed(i, t))).collect();
            b.push(
                t,
                &kin,
                flown.leds[k].clone(),
                &flown.alive[k],
                Some(ghosts),
            );
            b.failsafe(track.at(k));
        }
        let mut s = b.scene;
        s.homes = flown.design.homes.iter().map(|h| [h.x, h.y, h.z]).collect();
        s.obstacles = scenario.obstacles.clone();
        s.airspace = Some(scenario.airspace);
        s.timeline = flown.design.timeline.clone();
        s.limits = show_chart_limits(&limits, true);
        s.violations = check::check(&flown, &limits, fps, workers, &mut |_, _| {})?.violations;
        let events = read_events(dir, scenario.simulation.dt)?;
        s.set_events(events);
        Ok(s)
    }

    /// The run directory of a scenario without a show: the drones from log.bin, their
    /// formation slots P_0(t) − offset_i (ghosts) and the leader's path from plan.bin,
    /// the obstacles and airspace of the scenario. Close pairs are drones within R_s;
    /// the list of violations is the run's R_s entries (proximity events).
    pub fn from_run(dir: &Path, fps: f64) -> Result<Self, ViewError> {
        let scenario = Scenario::load(&dir.join("scenario.toml"))?;
        // The plan's error names its file.
        let plan = swarmshow_core::planning::Plan::load(dir.join("plan.bin"))
            .map_err(|e| ViewError::Input(e.to_string()))?;
        let log_path = dir.join("log.bin");
        let log = RunLog::read_run(dir)?;
        let n = log.header.drones as usize;
        if n != scenario.n() {
            return Err(ViewError::Input(format!(
                "{}: {n} drones, scenario.toml {}",
                log_path.display(),
                scenario.n()
            )));
        }
        if log.frames.is_empty() {
            return Err(ViewError::Input(format!(
                "{}: no recorded frame",
                log_path.display()
            )));
        }
        for f in &log.frames {
            if f.states.len() != n || f.alive.len() != n || f.commands.len() != n {
                return Err(ViewError::Input(format!(
                    "{}: frame of tick {} is not {n} drones",
                    log_path.display(),
                    f.tick
                )));
            }
        }
        let dt = log.header.dt;
        let rec: Vec<f64> = log.frames.iter().map(|f| f.tick as f64 * dt).collect();
        let end = rec.last().copied().unwrap_or(0.0);
        let times = frame_times(end, fps, n)?;
        let r_s = scenario.apf.r_s;
        let top = scenario.airspace.max[2];
        let limits = FrameLimits {
            min_distance: r_s,
            nav_altitude: f64::NEG_INFINITY,
            altitude: top,
            speed_xy: f64::INFINITY,
            climb: f64::INFINITY,
            descent: f64::INFINITY,
            accel: f64::INFINITY,
        };
        let names = (0..n).map(|i| format!("drone {i}")).collect();
        let mut b = Builder::new(&scenario.name, SceneKind::Run, names, fps, limits);
        let offsets: Vec<Vec3> = scenario
            .drones
            .iter()
            .map(|d| swarmshow_core::geometry::v3(d.offset))
            .collect();
        let mut track = ActionTrack::new(n);
        for f in &log.frames {
            track.record(f.commands.iter().map(|c| c.telemetry.failsafe_action));
        }
        track.rewind();
        let mut kin = vec![Kinematics::default(); n];
        for &t in &times {
            let k = rec.partition_point(|&x| x <= t).saturating_sub(1);
            let next = (k + 1).min(rec.len() - 1);
            let (a, bb) = if next > k {
                (k, next)
            } else {
                (k.saturating_sub(1), k)
            };
            let span = rec[bb] - rec[a];
            let f = &log.frames[k];
            for (i, o) in kin.iter_mut().enumerate() {
                let s = &f.states[i];
                let v = |fr: usize| {
                    let s = &log.frames[fr].states[i];
                    Vec3::new(s[3], s[4], s[5])
                };
                *o = Kinematics {
                    p: Vec3::new(s[0], s[1], s[2]),
                    v: Vec3::new(s[3], s[4], s[5]),
                    a: if span > 0.0 {
                        (v(bb) - v(a)) / span
                    } else {
                        Vec3::zeros()
                    },
                };
            }
            let leader = plan.sample(t).p;
            let ghosts = offsets.iter().map(|o| f32x3(&(leader - o))).collect();
            // A run's drones carry no LED: lit white while alive, dark when lost.
            let colours = f
                .alive
                .iter()
                .map(|&a| if a { [235, 235, 235] } else { [0, 0, 0] })
                .collect();
            b.push(t, &kin, colours, &f.alive, Some(ghosts));
            b.failsafe(track.at(k));
        }
        let mut s = b.scene;
        s.homes = (0..n)
            .map(|i| {
                let p = scenario.start_position(i);
                [p.x, p.y, p.z]
            })
            .collect();
        s.obstacles = scenario.obstacles.clone();
        s.airspace = Some(scenario.airspace);
        let steps = 400usize;
        let dur = plan.duration();
        s.leader = (0..=steps)
            .map(|k| {
                let p = plan.sample(dur * k as f64 / steps as f64).p;
                [p.x, p.y, p.z]
            })
            .collect();
        s.limits = ChartLimits {
            altitude_m: Some(top),
            min_distance_m: Some(r_s),
            ..ChartLimits::default()
        };
        let events: Vec<SceneEvent> = log.events.iter().map(|e| scene_event(e, dt)).collect();
        s.violations = proximity_violations(&log.events, dt, r_s);
        s.set_events(events);
        Ok(s)
    }

    /// Keep the events and mark the lost drones.
    fn set_events(&mut self, events: Vec<SceneEvent>) {
        for e in &events {
            if e.kind == "drone_lost"
                && let Some(d) = e.drone
                && let Some(slot) = self.lost_s.get_mut(d as usize)
                && slot.is_none()
            {
                *slot = Some(e.t);
            }
        }
        self.events = events;
    }

    /// Number of drones.
    pub fn drones(&self) -> usize {
        self.names.len()
    }

    /// Each drone's failsafe action (`msg::failsafe::ACTION_*`) at `frame`, replayed
    /// from [`Scene::failsafe`]'s changes.
    pub fn failsafe_at(&self, frame: usize) -> Vec<u8> {
        let mut out = vec![fs::ACTION_NONE; self.drones()];
        for &(f, i, a) in &self.failsafe {
            if f as usize > frame {
                break;
            }
            if let Some(x) = out.get_mut(i as usize) {
                *x = a;
            }
        }
        out
    }
}

/// Whether a failsafe action takes the drone out of the show: it holds, lands, returns
/// or has landed (the page marks it). `continue` (fired, reported, flying on) does not.
pub fn failsafe_marks(action: u8) -> bool {
    matches!(
        action,
        fs::ACTION_HOLD | fs::ACTION_LAND | fs::ACTION_RETURN | fs::ACTION_LANDED
    )
}

fn kind_name(kind: EventKind) -> String {
    serde_json::to_value(kind)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| format!("{kind:?}"))
}

fn scene_event(e: &swarmshow_runtime::log::Event, dt: f64) -> SceneEvent {
    SceneEvent {
        t: e.tick as f64 * dt,
        kind: kind_name(e.kind),
        drone: e.drone,
        other: e.other,
        detail: e.detail.clone(),
    }
}

/// A run's R_s entries as violations (one per event: the time it entered).
fn proximity_violations(
    events: &[swarmshow_runtime::log::Event],
    dt: f64,
    r_s: f64,
) -> Vec<Violation> {
    events
        .iter()
        .filter(|e| {
            matches!(
                e.kind,
                EventKind::DroneProximity | EventKind::ObstacleProximity
            )
        })
        .map(|e| {
            let t = e.tick as f64 * dt;
            let obstacle = e.kind == EventKind::ObstacleProximity;
            let mut drones: Vec<String> = e.drone.iter().map(|d| format!("drone {d}")).collect();
            if let Some(o) = e.other {
                drones.push(if obstacle {
                    format!("obstacle {o}")
                } else {
                    format!("drone {o}")
                });
            }
            Violation {
                check: if obstacle {
                    "obstacle_r_s".into()
                } else {
                    "drone_r_s".into()
                },
                drones,
                t_first_s: t,
                t_last_s: t,
                worst: f64::NAN,
                t_worst_s: t,
                limit: r_s,
                frames: 1,
            }
        })
        .collect()
}

/// The events of a run: summary.json's when it is there, else the log's.
fn read_events(dir: &Path, dt: f64) -> Result<Vec<SceneEvent>, ViewError> {
    let summary = dir.join("summary.json");
    let limit = swarmshow_runtime::launch::SUMMARY_LIMIT;
    let text = match swarmshow_files::read_input_to_string(&summary, limit) {
        Ok(text) => Some(text),
        Err(e) if e.is_refused() => return Err(ViewError::Input(e.to_string())),
        // No summary (a run that did not complete): the log's events.
        Err(_) => None,
    };
    if let Some(text) = text {
        let s: swarmshow_runtime::summary::Summary = serde_json::from_str(&text)
            .map_err(|e| ViewError::Input(format!("{}: {e}", summary.display())))?;
        return Ok(s.events.iter().map(|e| scene_event(e, dt)).collect());
    }
    let log = RunLog::read_run(dir)?;
    Ok(log.events.iter().map(|e| scene_event(e, dt)).collect())
}
