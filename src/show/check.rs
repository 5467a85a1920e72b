//! The safety check of a drone light show, as Skybrush Studio checks one.
//!
//! A show (designed or flown) is read through [`ShowFrames`] at the instants
//! t_k = k / fps, k = 0 ..= ⌊duration · fps⌋, plus t = duration when that is not on the
//! grid. Every sample is checked against the [`Limits`]:
//!
//! - `min_distance`: two drones closer than `min_distance_m`, centre to centre, both at
//!   or above `min_nav_altitude_m` (take-off and landing grids are exempt);
//! - `max_altitude`: z above `max_altitude_m`;
//! - `max_speed_xy`: √(vx² + vy²) above `max_speed_xy_mps`;
//! - `max_speed_z_up` / `max_speed_z`: climbing faster than the up limit, descending
//!   faster than `max_speed_z_mps` (two checks, so that each violation has one limit);
//! - `max_accel`: |a| above `max_accel_mps2`;
//! - `non_finite`: a position, velocity or acceleration component that is NaN or
//!   infinite (a broken log must not pass silently).
//!
//! A value passes when it is within [`LIMIT_TOLERANCE`] (relative) of its limit: a
//! design placed exactly at a limit (a 3 m lattice moved by a floating-point offset
//! measures 2.9999999999999996 m) is not a violation. Distances come from the
//! uniform grid of [`crate::spatial`], never from all pairs, and the closest pair of the
//! population is found exactly by widening the grid's radius when no pair lies within
//! the limit. Frames are evaluated in parallel chunks; every accumulated quantity is a
//! minimum, a maximum (ties go to the earlier frame, then the lower drone index) or an
//! integer sum, so the report is the same bits for any number of threads. Memory is
//! O(drones) per thread plus one entry per violating drone or pair.

use std::collections::BTreeMap;
use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;

use crate::Vec3;
use crate::spatial::SpatialGrid;

/// Frames per chunk handed to one worker thread: large enough to keep the grid's
/// sorted order warm between frames, small enough to balance two threads.
const CHUNK_FRAMES: u64 = 16;

/// Relative slack of every limit (10⁻⁹, 3 nm on 3 m): a distance is too small below
/// `min_distance_m · (1 − tol)`, any other value too large above `limit · (1 + tol)`.
pub const LIMIT_TOLERANCE: f64 = 1e-9;

/// Largest number of frames a check accepts (a 20-minute show at 4 fps has 4,801).
pub const MAX_FRAMES: u64 = 100_000_000;

/// Safety limits of a show (Skybrush Studio's defaults). TOML section `[limits]` of a
/// storyboard; also set from the CLI.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// Minimum distance between two drones, centre to centre, m (3.0); checked only
    /// when both are at or above `min_nav_altitude_m`.
    pub min_distance_m: f64,
    /// Minimum navigation altitude, m (2.5).
    pub min_nav_altitude_m: f64,
    /// Maximum altitude, m (150.0).
    pub max_altitude_m: f64,
    /// Maximum horizontal speed, m/s (10.0).
    pub max_speed_xy_mps: f64,
    /// Maximum vertical speed, m/s (2.0), up and down.
    pub max_speed_z_mps: f64,
    /// Optional separate limit going up, m/s (None: max_speed_z_mps).
    pub max_speed_z_up_mps: Option<f64>,
    /// Maximum acceleration |a|, m/s² (4.0).
    pub max_accel_mps2: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            min_distance_m: 3.0,
            min_nav_altitude_m: 2.5,
            max_altitude_m: 150.0,
            max_speed_xy_mps: 10.0,
            max_speed_z_mps: 2.0,
            max_speed_z_up_mps: None,
            max_accel_mps2: 4.0,
        }
    }
}

/// A limit outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LimitsError {
    /// `field` holds `value`, which is outside `allowed`.
    #[error("limits.{field} = {value}: must be {allowed}")]
    OutOfRange {
        /// Field name as in the TOML section, e.g. `min_nav_altitude_m`.
        field: &'static str,
        /// The refused value.
        value: f64,
        /// The allowed range, in words.
        allowed: String,
    },
}

impl Limits {
    /// Checks every field: all finite; distances, speeds and the acceleration > 0;
    /// 0 ≤ `min_nav_altitude_m` < `max_altitude_m`.
    pub fn validate(&self) -> Result<(), LimitsError> {
        let positive = |field: &'static str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(LimitsError::OutOfRange {
                    field,
                    value,
                    allowed: "finite and > 0".into(),
                })
            }
        };
        positive("min_distance_m", self.min_distance_m)?;
        positive("max_altitude_m", self.max_altitude_m)?;
        positive("max_speed_xy_mps", self.max_speed_xy_mps)?;
        positive("max_speed_z_mps", self.max_speed_z_mps)?;
        if let Some(up) = self.max_speed_z_up_mps {
            positive("max_speed_z_up_mps", up)?;
        }
        positive("max_accel_mps2", self.max_accel_mps2)?;
        let nav = self.min_nav_altitude_m;
        if !(nav.is_finite() && nav >= 0.0 && nav < self.max_altitude_m) {
            return Err(LimitsError::OutOfRange {
                field: "min_nav_altitude_m",
                value: nav,
                allowed: format!(
                    "finite, >= 0 and below max_altitude_m ({})",
                    self.max_altitude_m
                ),
            });
        }
        Ok(())
    }

    /// The vertical speed limit going up, m/s: `max_speed_z_up_mps`, else
    /// `max_speed_z_mps`.
    pub fn max_speed_z_up(&self) -> f64 {
        self.max_speed_z_up_mps.unwrap_or(self.max_speed_z_mps)
    }
}

/// Why a check could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CheckError {
    /// The limits are invalid.
    #[error(transparent)]
    Limits(#[from] LimitsError),
    /// The sampling rate is not a positive finite number.
    #[error("fps = {fps}: must be finite and > 0")]
    Fps {
        /// The refused rate, frames per second.
        fps: f64,
    },
    /// The show's duration is not a finite number ≥ 0.
    #[error("show duration = {duration_s} s: must be finite and >= 0")]
    Duration {
        /// The refused duration, seconds.
        duration_s: f64,
    },
    /// duration · fps exceeds [`MAX_FRAMES`].
    #[error("{duration_s} s at {fps} fps is more than {MAX_FRAMES} frames: lower the fps")]
    TooManyFrames {
        /// Show duration, seconds.
        duration_s: f64,
        /// Sampling rate, frames per second.
        fps: f64,
    },
    /// More drones than `u32` indices.
    #[error("{drones} drones: at most {} are supported", u32::MAX)]
    TooManyDrones {
        /// Number of drones of the show.
        drones: usize,
    },
}

/// Result of this module's operations.
pub type Result<T, E = CheckError> = std::result::Result<T, E>;

/// Position, velocity, acceleration of one drone at one instant (world frame, z up).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Kinematics {
    /// Position, m.
    pub p: Vec3,
    /// Velocity, m/s.
    pub v: Vec3,
    /// Acceleration, m/s².
    pub a: Vec3,
}

/// What the check reads: the drones of a show sampled at any time (a designed show
/// evaluates its trajectories; a flown run reads its log). `Sync` because frames are
/// evaluated on several threads at once.
pub trait ShowFrames: Sync {
    /// Number of drones.
    fn drones(&self) -> usize;
    /// Name of drone i (0 ≤ i < drones()), as reported.
    fn name(&self, i: usize) -> String;
    /// Duration of the show, s.
    fn duration_s(&self) -> f64;
    /// Fill `out[i]` (`out.len() == drones()`) with drone i at time t (0 ≤ t ≤ duration).
    fn fill(&self, t: f64, out: &mut [Kinematics]);
}

/// The checks, in report order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    MinDistance,
    MaxAltitude,
    MaxSpeedXy,
    MaxSpeedZUp,
    MaxSpeedZ,
    MaxAccel,
    NonFinite,
}

/// Per-drone checks (all but `MinDistance`), indexing `Acc::drone_runs`.
const DRONE_KINDS: [Kind; 6] = [
    Kind::MaxAltitude,
    Kind::MaxSpeedXy,
    Kind::MaxSpeedZUp,
    Kind::MaxSpeedZ,
    Kind::MaxAccel,
    Kind::NonFinite,
];

impl Kind {
    const ALL: [Kind; 7] = [
        Kind::MinDistance,
        Kind::MaxAltitude,
        Kind::MaxSpeedXy,
        Kind::MaxSpeedZUp,
        Kind::MaxSpeedZ,
        Kind::MaxAccel,
        Kind::NonFinite,
    ];

    fn name(self) -> &'static str {
        match self {
            Kind::MinDistance => "min_distance",
            Kind::MaxAltitude => "max_altitude",
            Kind::MaxSpeedXy => "max_speed_xy",
            Kind::MaxSpeedZUp => "max_speed_z_up",
            Kind::MaxSpeedZ => "max_speed_z",
            Kind::MaxAccel => "max_accel",
            Kind::NonFinite => "non_finite",
        }
    }

    fn limit(self, limits: &Limits) -> f64 {
        match self {
            Kind::MinDistance => limits.min_distance_m,
            Kind::MaxAltitude => limits.max_altitude_m,
            Kind::MaxSpeedXy => limits.max_speed_xy_mps,
            Kind::MaxSpeedZUp => limits.max_speed_z_up(),
            Kind::MaxSpeedZ => limits.max_speed_z_mps,
            Kind::MaxAccel => limits.max_accel_mps2,
            Kind::NonFinite => 0.0,
        }
    }

    /// The value at which `limit` is broken ([`LIMIT_TOLERANCE`]).
    fn threshold(self, limits: &Limits) -> f64 {
        match self {
            Kind::MinDistance => limits.min_distance_m * (1.0 - LIMIT_TOLERANCE),
            other => other.limit(limits) * (1.0 + LIMIT_TOLERANCE),
        }
    }
}

/// One violation: a drone (or a pair) breaking one limit, from its first to its last
/// violating frame (not necessarily in every frame between).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Violation {
    /// "min_distance", "max_altitude", "max_speed_xy", "max_speed_z_up" (climbing),
    /// "max_speed_z" (descending), "max_accel" or "non_finite".
    pub check: String,
    /// The drone, or the two drones of a pair (lower index first).
    pub drones: Vec<String>,
    /// First violating sample, s.
    pub t_first_s: f64,
    /// Last violating sample, s.
    pub t_last_s: f64,
    /// Worst value: the smallest distance (m) for `min_distance`, else the largest
    /// altitude (m), speed (m/s, positive both ways) or |a| (m/s²); 0 for `non_finite`.
    pub worst: f64,
    /// Time of the worst value (its first occurrence), s.
    pub t_worst_s: f64,
    /// The limit broken, in the unit of `worst` (0 for `non_finite`).
    pub limit: f64,
    /// Number of violating samples.
    pub frames: u64,
}

/// The result of [`check`]: extremes of the show, every violation, pass or fail.
/// Extremes are null (None) when there is nothing to measure (no drone; fewer than two
/// drones at or above the minimum navigation altitude for the distance).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Report {
    /// Number of drones.
    pub drones: usize,
    /// Show duration, s.
    pub duration_s: f64,
    /// Sampling rate, frames per second.
    pub fps: f64,
    /// Number of samples checked (including the final instant).
    pub frames: u64,
    /// The limits checked against.
    pub limits: Limits,
    /// Smallest distance between two drones both at or above the minimum navigation
    /// altitude, m.
    pub min_distance_m: Option<f64>,
    /// Names of that pair (lower index first).
    pub min_distance_pair: Option<[String; 2]>,
    /// Time of that distance (first occurrence), s.
    pub min_distance_t_s: Option<f64>,
    /// Highest altitude of any drone, m.
    pub max_altitude_m: Option<f64>,
    /// Drone at the highest altitude.
    pub max_altitude_drone: Option<String>,
    /// Time of the highest altitude, s.
    pub max_altitude_t_s: Option<f64>,
    /// Largest horizontal speed, m/s.
    pub max_speed_xy_mps: Option<f64>,
    /// Drone of the largest horizontal speed.
    pub max_speed_xy_drone: Option<String>,
    /// Time of the largest horizontal speed, s.
    pub max_speed_xy_t_s: Option<f64>,
    /// Largest vertical speed either way, |vz|, m/s.
    pub max_speed_z_mps: Option<f64>,
    /// Drone of the largest vertical speed.
    pub max_speed_z_drone: Option<String>,
    /// Time of the largest vertical speed, s.
    pub max_speed_z_t_s: Option<f64>,
    /// Largest climb rate, m/s (0 when no drone climbs).
    pub max_speed_z_up_mps: Option<f64>,
    /// Drone of the largest climb rate.
    pub max_speed_z_up_drone: Option<String>,
    /// Time of the largest climb rate, s.
    pub max_speed_z_up_t_s: Option<f64>,
    /// Largest descent rate, m/s, positive (0 when no drone descends).
    pub max_speed_z_down_mps: Option<f64>,
    /// Drone of the largest descent rate.
    pub max_speed_z_down_drone: Option<String>,
    /// Time of the largest descent rate, s.
    pub max_speed_z_down_t_s: Option<f64>,
    /// Largest acceleration |a|, m/s².
    pub max_accel_mps2: Option<f64>,
    /// Drone of the largest acceleration.
    pub max_accel_drone: Option<String>,
    /// Time of the largest acceleration, s.
    pub max_accel_t_s: Option<f64>,
    /// Number of distinct pairs ever closer than the minimum distance.
    pub close_pairs: u64,
    /// Largest number of too-close pairs in one frame.
    pub max_close_pairs_in_frame: u64,
    /// Time of that frame (the first such), s; None without close pairs.
    pub max_close_pairs_t_s: Option<f64>,
    /// Number of violations per check name (every check listed, zeros included).
    pub violation_counts: BTreeMap<String, u64>,
    /// Every violation, sorted by first frame, then check name, then drone indices.
    pub violations: Vec<Violation>,
    /// No violation.
    pub passed: bool,
}

impl Report {
    /// The report as pretty-printed JSON (non-finite numbers become null).
    pub fn to_json(&self) -> String {
        // Serializing plain structs, strings and a string-keyed map cannot fail.
        serde_json::to_string_pretty(self)
            .unwrap_or_else(|e| format!("{{\"error\": \"cannot serialize report: {e}\"}}"))
    }

    /// Whether the show passed: no violation.
    pub fn passed(&self) -> bool {
        self.violations.is_empty()
    }
}

/// Sampling instants: frame f < `grid` is at f / fps, the last frame at the duration
/// when `extra`.
#[derive(Debug, Clone, Copy)]
struct Schedule {
    fps: f64,
    duration: f64,
    /// Number of grid frames k / fps ≤ duration.
    grid: u64,
    /// Whether the final instant is an extra frame off the grid.
    extra: bool,
}

impl Schedule {
    fn new(duration: f64, fps: f64) -> Result<Self> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(CheckError::Fps { fps });
        }
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(CheckError::Duration {
                duration_s: duration,
            });
        }
        let last = (duration * fps).floor();
        if last.is_nan() || last >= MAX_FRAMES as f64 {
            return Err(CheckError::TooManyFrames {
                duration_s: duration,
                fps,
            });
        }
        // duration · fps is rounded: step the last grid index to the exact rule k / fps ≤ d.
        let mut k = last as u64;
        while k > 0 && k as f64 / fps > duration {
            k -= 1;
        }
        while (k + 1) as f64 / fps <= duration {
            k += 1;
        }
        Ok(Self {
            fps,
            duration,
            grid: k + 1,
            extra: (k as f64 / fps) < duration,
        })
    }

    fn frames(&self) -> u64 {
        self.grid + u64::from(self.extra)
    }

    fn time(&self, frame: u64) -> f64 {
        if frame < self.grid {
            frame as f64 / self.fps
        } else {
            self.duration
        }
    }
}

/// The largest value seen and where (frame, drone); ties go to the earlier frame, then
/// the lower drone index, so merging is order-independent.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Peak {
    value: f64,
    frame: u64,
    drone: u32,
}

fn offer_peak(slot: &mut Option<Peak>, cand: Peak) {
    let better = match slot {
        None => true,
        Some(cur) => {
            cand.value > cur.value
                || (cand.value == cur.value && (cand.frame, cand.drone) < (cur.frame, cur.drone))
        }
    };
    if better {
        *slot = Some(cand);
    }
}

/// The closest pair seen: lexicographic minimum of (distance, frame, i, j).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Closest {
    d: f64,
    frame: u64,
    i: u32,
    j: u32,
}

fn offer_closest(slot: &mut Option<Closest>, cand: Closest) {
    let better = match slot {
        None => true,
        Some(cur) => {
            cand.d < cur.d
                || (cand.d == cur.d && (cand.frame, cand.i, cand.j) < (cur.frame, cur.i, cur.j))
        }
    };
    if better {
        *slot = Some(cand);
    }
}

/// A violation being accumulated: frames first ..= last, `frames` of them, worst value
/// (largest, or smallest when `low_is_bad`) first reached at `worst_frame`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Run {
    first: u64,
    last: u64,
    frames: u64,
    worst: f64,
    worst_frame: u64,
}

impl Run {
    fn new(frame: u64, value: f64) -> Self {
        Self {
            first: frame,
            last: frame,
            frames: 1,
            worst: value,
            worst_frame: frame,
        }
    }

    fn merge(&mut self, other: &Run, low_is_bad: bool) {
        self.first = self.first.min(other.first);
        self.last = self.last.max(other.last);
        self.frames += other.frames;
        let worse = if low_is_bad {
            other.worst < self.worst
        } else {
            other.worst > self.worst
        };
        if worse || (other.worst == self.worst && other.worst_frame < self.worst_frame) {
            self.worst = other.worst;
            self.worst_frame = other.worst_frame;
        }
    }
}

fn hit(slot: &mut Option<Run>, frame: u64, value: f64, low_is_bad: bool) {
    let new = Run::new(frame, value);
    match slot {
        None => *slot = Some(new),
        Some(run) => run.merge(&new, low_is_bad),
    }
}

/// Peaks tracked per frame (indices into `Acc::peaks`).
const PEAK_ALT: usize = 0;
const PEAK_XY: usize = 1;
const PEAK_UP: usize = 2;
const PEAK_DOWN: usize = 3;
const PEAK_ACC: usize = 4;

/// Everything one worker accumulates over its frames.
#[derive(Debug, Clone, Default)]
struct Acc {
    peaks: [Option<Peak>; 5],
    closest: Option<Closest>,
    /// Per-drone violation runs, `DRONE_KINDS` order.
    drone_runs: [Vec<Option<Run>>; 6],
    /// Too-close pairs (i < j).
    pair_runs: BTreeMap<(u32, u32), Run>,
    /// Largest count of close pairs in a frame and that frame (earliest on ties).
    max_close: Option<(u64, u64)>,
}

impl Acc {
    fn new(drones: usize) -> Self {
        let mut acc = Self::default();
        for runs in &mut acc.drone_runs {
            *runs = vec![None; drones];
        }
        acc
    }

    fn offer_close_count(&mut self, count: u64, frame: u64) {
        let better = match self.max_close {
            None => true,
            Some((c, f)) => count > c || (count == c && frame < f),
        };
        if better {
            self.max_close = Some((count, frame));
        }
    }

    /// Folds `other` in; commutative and associative, so the merge order of the
    /// workers does not matter.
    fn merge(&mut self, other: Acc) {
        for (mine, theirs) in self.peaks.iter_mut().zip(other.peaks) {
            if let Some(p) = theirs {
                offer_peak(mine, p);
            }
        }
        if let Some(c) = other.closest {
            offer_closest(&mut self.closest, c);
        }
        for (mine, theirs) in self.drone_runs.iter_mut().zip(other.drone_runs) {
            for (m, t) in mine.iter_mut().zip(theirs) {
                if let Some(t) = t {
                    match m {
                        None => *m = Some(t),
                        Some(run) => run.merge(&t, false),
                    }
                }
            }
        }
        for (key, t) in other.pair_runs {
            self.pair_runs
                .entry(key)
                .and_modify(|run| run.merge(&t, true))
                .or_insert(t);
        }
        if let Some((count, frame)) = other.max_close {
            self.offer_close_count(count, frame);
        }
    }
}

fn finite(v: &Vec3) -> bool {
    v.x.is_finite() && v.y.is_finite() && v.z.is_finite()
}

/// √(x² + y²), without the cost of `hypot` unless the squares overflow.
fn norm2(x: f64, y: f64) -> f64 {
    let n = (x * x + y * y).sqrt();
    if n.is_finite() { n } else { x.hypot(y) }
}

/// |v|, rescaled when the squares overflow (a wild log value must still count).
fn norm3(v: &Vec3) -> f64 {
    let n = (v.x * v.x + v.y * v.y + v.z * v.z).sqrt();
    if n.is_finite() || !finite(v) {
        return n;
    }
    let m = v.x.abs().max(v.y.abs()).max(v.z.abs());
    let (x, y, z) = (v.x / m, v.y / m, v.z / m);
    m * (x * x + y * y + z * z).sqrt()
}

/// One worker's buffers, reused from frame to frame.
struct Worker<'a> {
    show: &'a dyn ShowFrames,
    limits: &'a Limits,
    kin: Vec<Kinematics>,
    pos: Vec<Vec3>,
    grid: SpatialGrid,
    acc: Acc,
    /// Closest distance of the previous frame (or a lower bound of it), m: the first
    /// radius to try.
    hint: Option<f64>,
}

impl<'a> Worker<'a> {
    fn new(show: &'a dyn ShowFrames, limits: &'a Limits, drones: usize) -> Self {
        Self {
            show,
            limits,
            kin: vec![Kinematics::default(); drones],
            pos: Vec::with_capacity(drones),
            grid: SpatialGrid::new(),
            acc: Acc::new(drones),
            hint: None,
        }
    }

    fn frame(&mut self, frame: u64, t: f64) {
        self.show.fill(t, &mut self.kin);
        self.per_drone(frame);
        self.distances(frame);
    }

    fn per_drone(&mut self, frame: u64) {
        let l = self.limits;
        let [max_alt, max_xy, max_up, max_down, max_acc] = [
            Kind::MaxAltitude,
            Kind::MaxSpeedXy,
            Kind::MaxSpeedZUp,
            Kind::MaxSpeedZ,
            Kind::MaxAccel,
        ]
        .map(|k| k.threshold(l));
        let acc = &mut self.acc;
        for (i, k) in self.kin.iter().enumerate() {
            let drone = i as u32;
            let mut peak = |slot: usize, value: f64| {
                offer_peak(
                    &mut acc.peaks[slot],
                    Peak {
                        value,
                        frame,
                        drone,
                    },
                );
            };
            let z = k.p.z;
            let vz = k.v.z;
            let (xy_ok, a_ok) = (k.v.x.is_finite() && k.v.y.is_finite(), finite(&k.a));
            let vxy = norm2(k.v.x, k.v.y);
            let a = norm3(&k.a);
            // A quantity is checked when its components are finite; a non-finite
            // component is its own violation instead.
            if z.is_finite() {
                peak(PEAK_ALT, z);
            }
            if xy_ok {
                peak(PEAK_XY, vxy);
            }
            if vz.is_finite() {
                peak(PEAK_UP, if vz > 0.0 { vz } else { 0.0 });
                peak(PEAK_DOWN, if vz < 0.0 { -vz } else { 0.0 });
            }
            if a_ok {
                peak(PEAK_ACC, a);
            }
            let runs = &mut acc.drone_runs;
            if z.is_finite() && z > max_alt {
                hit(&mut runs[0][i], frame, z, false);
            }
            if xy_ok && vxy > max_xy {
                hit(&mut runs[1][i], frame, vxy, false);
            }
            if vz.is_finite() && vz > max_up {
                hit(&mut runs[2][i], frame, vz, false);
            }
            if vz.is_finite() && -vz > max_down {
                hit(&mut runs[3][i], frame, -vz, false);
            }
            if a_ok && a > max_acc {
                hit(&mut runs[4][i], frame, a, false);
            }
            if !(finite(&k.p) && finite(&k.v) && a_ok) {
                hit(&mut runs[5][i], frame, 0.0, false);
            }
        }
    }

    fn distances(&mut self, frame: u64) {
        let limit = self.limits.min_distance_m;
        let too_close = Kind::MinDistance.threshold(self.limits);
        let nav = self.limits.min_nav_altitude_m;
        self.pos.clear();
        self.pos.extend(self.kin.iter().map(|k| k.p));
        let eligible =
            |p: &Vec3| p.z >= nav && p.x.is_finite() && p.y.is_finite() && p.z.is_finite();
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        let mut count = 0usize;
        for p in self.pos.iter().filter(|p| eligible(p)) {
            lo = lo.inf(p);
            hi = hi.sup(p);
            count += 1;
        }
        if count < 2 {
            self.hint = None;
            return;
        }
        let diag = crate::spatial::distance(&lo, &hi);
        // Needed: every too-close pair (r ≥ limit), and this frame's closest pair when
        // it could beat or tie the worker's best so far (r up to `target`). The radius
        // starts at the previous frame's closest distance, which moves little from one
        // frame to the next, and doubles while nothing is found; the result does not
        // depend on the schedule, only the cost does.
        let target = self.acc.closest.map_or(f64::INFINITY, |c| c.d).max(limit);
        let mut r = self.hint.unwrap_or(limit).clamp(limit, target);
        let pos = &self.pos;
        loop {
            self.grid.rebuild(pos, r, |i| eligible(&pos[i]));
            let mut close = 0u64;
            let mut best: Option<Closest> = None;
            let pair_runs = &mut self.acc.pair_runs;
            self.grid.for_each_pair(|i, j, d| {
                if d < too_close {
                    close += 1;
                    pair_runs
                        .entry((i, j))
                        .and_modify(|run| run.merge(&Run::new(frame, d), true))
                        .or_insert_with(|| Run::new(frame, d));
                }
                offer_closest(&mut best, Closest { d, frame, i, j });
            });
            if close > 0 {
                self.acc.offer_close_count(close, frame);
            }
            if let Some(b) = best {
                // Every pair within r was seen, so this is the frame's closest pair.
                self.hint = Some(b.d);
                offer_closest(&mut self.acc.closest, b);
                return;
            }
            if r >= target {
                // The frame's closest pair is farther than the worker's best: it cannot
                // win. r is a lower bound of it, a good start for the next frame.
                self.hint = Some(r);
                return;
            }
            // At r ≥ the bounding box diagonal every pair is within r up to rounding,
            // hence the final infinite radius.
            r = if r >= diag {
                f64::INFINITY
            } else {
                (r * 2.0).min(target)
            };
        }
    }
}

/// The number of worker threads [`check`] uses: the machine's parallelism, at most 8.
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(8))
}

/// Checks `show` against `limits` at `fps` samples per second on [`default_threads`]
/// threads; `progress(done, total)` is called with the number of frames checked.
pub fn check(
    show: &dyn ShowFrames,
    limits: &Limits,
    fps: f64,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Report> {
    check_with_threads(show, limits, fps, default_threads(), progress)
}

/// [`check`] on `threads` worker threads (at least 1); the report does not depend on
/// the number.
pub fn check_with_threads(
    show: &dyn ShowFrames,
    limits: &Limits,
    fps: f64,
    threads: usize,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Report> {
    limits.validate()?;
    let drones = show.drones();
    if drones > u32::MAX as usize {
        return Err(CheckError::TooManyDrones { drones });
    }
    let schedule = Schedule::new(show.duration_s(), fps)?;
    let total = schedule.frames();
    let chunks = total.div_ceil(CHUNK_FRAMES);
    let threads = (threads.max(1) as u64).min(chunks).max(1) as usize;

    let next_chunk = AtomicU64::new(0);
    let (tx, rx) = mpsc::channel::<u64>();
    let accs: Vec<Acc> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                let tx = tx.clone();
                let next_chunk = &next_chunk;
                scope.spawn(move || {
                    let mut worker = Worker::new(show, limits, drones);
                    loop {
                        let c = next_chunk.fetch_add(1, Ordering::Relaxed);
                        if c >= chunks {
                            break;
                        }
                        let start = c * CHUNK_FRAMES;
                        let end = (start + CHUNK_FRAMES).min(total);
                        for f in start..end {
                            worker.frame(f, schedule.time(f));
                        }
                        // The receiver outlives the workers; a send error cannot happen.
                        let _ = tx.send(end - start);
                    }
                    worker.acc
                })
            })
            .collect();
        drop(tx);
        let mut done = 0;
        for n in rx {
            done += n;
            progress(done, total);
        }
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    let mut acc = Acc::new(drones);
    for a in accs {
        acc.merge(a);
    }
    Ok(build_report(show, limits, &schedule, acc))
}

/// Sort key of a violation: (first frame, check name, drone indices).
type ViolationKey = (u64, &'static str, [u32; 2]);

fn build_report(show: &dyn ShowFrames, limits: &Limits, s: &Schedule, acc: Acc) -> Report {
    let name = |i: u32| show.name(i as usize);
    let peak = |slot: usize| {
        let p = acc.peaks[slot];
        (
            p.map(|p| p.value),
            p.map(|p| name(p.drone)),
            p.map(|p| s.time(p.frame)),
        )
    };
    let (alt, alt_drone, alt_t) = peak(PEAK_ALT);
    let (xy, xy_drone, xy_t) = peak(PEAK_XY);
    let (up, up_drone, up_t) = peak(PEAK_UP);
    let (down, down_drone, down_t) = peak(PEAK_DOWN);
    let (a, a_drone, a_t) = peak(PEAK_ACC);
    let mut vz_peak = acc.peaks[PEAK_UP];
    if let Some(d) = acc.peaks[PEAK_DOWN] {
        offer_peak(&mut vz_peak, d);
    }

    // (first frame, kind, drone indices) sorts the violations; the kind's name is the
    // tie-break after the frame, as documented on `Report::violations`.
    let mut keyed: Vec<(ViolationKey, Violation)> = Vec::new();
    let mut push = |kind: Kind, ids: &[u32], run: &Run| {
        let key_ids = [ids[0], ids.get(1).copied().unwrap_or(0)];
        keyed.push((
            (run.first, kind.name(), key_ids),
            Violation {
                check: kind.name().to_string(),
                drones: ids.iter().map(|&i| name(i)).collect(),
                t_first_s: s.time(run.first),
                t_last_s: s.time(run.last),
                worst: run.worst,
                t_worst_s: s.time(run.worst_frame),
                limit: kind.limit(limits),
                frames: run.frames,
            },
        ));
    };
    for (&(i, j), run) in &acc.pair_runs {
        push(Kind::MinDistance, &[i, j], run);
    }
    for (kind, runs) in DRONE_KINDS.iter().zip(&acc.drone_runs) {
        for (i, run) in runs.iter().enumerate() {
            if let Some(run) = run {
                push(*kind, &[i as u32], run);
            }
        }
    }
    keyed.sort_by(|x, y| x.0.cmp(&y.0));
    let violations: Vec<Violation> = keyed.into_iter().map(|(_, v)| v).collect();
    let mut violation_counts: BTreeMap<String, u64> = Kind::ALL
        .iter()
        .map(|k| (k.name().to_string(), 0))
        .collect();
    for v in &violations {
        *violation_counts.entry(v.check.clone()).or_insert(0) += 1;
    }

    let (max_close, max_close_t) = match acc.max_close {
        Some((count, frame)) => (count, Some(s.time(frame))),
        None => (0, None),
    };
    Report {
        drones: show.drones(),
        duration_s: s.duration,
        fps: s.fps,
        frames: s.frames(),
        limits: limits.clone(),
        min_distance_m: acc.closest.map(|c| c.d),
        min_distance_pair: acc.closest.map(|c| [name(c.i), name(c.j)]),
        min_distance_t_s: acc.closest.map(|c| s.time(c.frame)),
        max_altitude_m: alt,
        max_altitude_drone: alt_drone,
        max_altitude_t_s: alt_t,
        max_speed_xy_mps: xy,
        max_speed_xy_drone: xy_drone,
        max_speed_xy_t_s: xy_t,
        max_speed_z_mps: vz_peak.map(|p| p.value),
        max_speed_z_drone: vz_peak.map(|p| name(p.drone)),
        max_speed_z_t_s: vz_peak.map(|p| s.time(p.frame)),
        max_speed_z_up_mps: up,
        max_speed_z_up_drone: up_drone,
        max_speed_z_up_t_s: up_t,
        max_speed_z_down_mps: down,
        max_speed_z_down_drone: down_drone,
        max_speed_z_down_t_s: down_t,
        max_accel_mps2: a,
        max_accel_drone: a_drone,
        max_accel_t_s: a_t,
        close_pairs: acc.pair_runs.len() as u64,
        max_close_pairs_in_frame: max_close,
        max_close_pairs_t_s: max_close_t,
        violation_counts,
        passed: violations.is_empty(),
        violations,
    }
}

/// Violations listed in full by the terminal summary.
const SHOWN_VIOLATIONS: usize = 20;

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let l = &self.limits;
        writeln!(
            f,
            "Safety check: {} drones, {:.2} s, {} frames at {} fps",
            self.drones, self.duration_s, self.frames, self.fps
        )?;
        writeln!(
            f,
            "{:<20} {:>12} {:>14}  {:<28} {:>9} {:>10}",
            "check", "extreme", "limit", "drone(s)", "t (s)", "violations"
        )?;
        let count = |check: &str| self.violation_counts.get(check).copied().unwrap_or(0);
        let opt = |v: Option<f64>, unit: &str| match v {
            Some(v) => format!("{v:.3} {unit}"),
            None => "-".to_string(),
        };
        let pair = match &self.min_distance_pair {
            Some([a, b]) => format!("{a} / {b}"),
            None => "-".to_string(),
        };
        let mut row = |label: &str,
                       value: String,
                       limit: String,
                       who: String,
                       t: Option<f64>,
                       check: &str|
         -> fmt::Result {
            let t = t.map_or("-".to_string(), |t| format!("{t:.2}"));
            writeln!(
                f,
                "{label:<20} {value:>12} {limit:>14}  {who:<28} {t:>9} {:>10}",
                count(check)
            )
        };
        let who = |d: &Option<String>| d.clone().unwrap_or_else(|| "-".to_string());
        row(
            "min distance",
            opt(self.min_distance_m, "m"),
            format!(">= {:.3} m", l.min_distance_m),
            pair,
            self.min_distance_t_s,
            "min_distance",
        )?;
        row(
            "max altitude",
            opt(self.max_altitude_m, "m"),
            format!("<= {:.3} m", l.max_altitude_m),
            who(&self.max_altitude_drone),
            self.max_altitude_t_s,
            "max_altitude",
        )?;
        row(
            "horizontal speed",
            opt(self.max_speed_xy_mps, "m/s"),
            format!("<= {:.3} m/s", l.max_speed_xy_mps),
            who(&self.max_speed_xy_drone),
            self.max_speed_xy_t_s,
            "max_speed_xy",
        )?;
        row(
            "climb rate",
            opt(self.max_speed_z_up_mps, "m/s"),
            format!("<= {:.3} m/s", l.max_speed_z_up()),
            who(&self.max_speed_z_up_drone),
            self.max_speed_z_up_t_s,
            "max_speed_z_up",
        )?;
        row(
            "descent rate",
            opt(self.max_speed_z_down_mps, "m/s"),
            format!("<= {:.3} m/s", l.max_speed_z_mps),
            who(&self.max_speed_z_down_drone),
            self.max_speed_z_down_t_s,
            "max_speed_z",
        )?;
        row(
            "acceleration",
            opt(self.max_accel_mps2, "m/s2"),
            format!("<= {:.3} m/s2", l.max_accel_mps2),
            who(&self.max_accel_drone),
            self.max_accel_t_s,
            "max_accel",
        )?;
        if count("non_finite") > 0 {
            row(
                "non-finite samples",
                "-".into(),
                "-".into(),
                "-".into(),
                None,
                "non_finite",
            )?;
        }
        match self.max_close_pairs_t_s {
            Some(t) => writeln!(
                f,
                "close pairs: {} distinct, at most {} in one frame (t = {t:.2} s)",
                self.close_pairs, self.max_close_pairs_in_frame
            )?,
            None => writeln!(f, "close pairs: none")?,
        }
        if !self.violations.is_empty() {
            let shown = self.violations.len().min(SHOWN_VIOLATIONS);
            writeln!(
                f,
                "violations (first {shown} of {}):",
                self.violations.len()
            )?;
            writeln!(
                f,
                "  {:<15} {:<28} {:>9} {:>9} {:>10} {:>9} {:>7}",
                "check", "drone(s)", "first (s)", "last (s)", "worst", "limit", "frames"
            )?;
            for v in &self.violations[..shown] {
                writeln!(
                    f,
                    "  {:<15} {:<28} {:>9.2} {:>9.2} {:>10.3} {:>9.3} {:>7}",
                    v.check,
                    v.drones.join(" / "),
                    v.t_first_s,
                    v.t_last_s,
                    v.worst,
                    v.limit,
                    v.frames
                )?;
            }
        }
        if self.passed() {
            writeln!(f, "PASSED")
        } else {
            writeln!(f, "FAILED: {} violations", self.violations.len())
        }
    }
}

#[cfg(test)]
mod tests {
    //! Contract: the check finds planted violations with the right drones, times and
    //! worst values, exempts drones below the navigation altitude, agrees with a
    //! brute-force all-pairs check on random shows, does not depend on the number of
    //! threads, refuses invalid limits naming the field, and writes the documented
    //! JSON keys.
    use super::*;
    use proptest::prelude::*;

    /// A show given by a function of (drone, t).
    struct FnShow<F: Fn(usize, f64) -> Kinematics + Sync> {
        drones: usize,
        duration: f64,
        f: F,
    }

    impl<F: Fn(usize, f64) -> Kinematics + Sync> ShowFrames for FnShow<F> {
        fn drones(&self) -> usize {
            self.drones
        }
        fn name(&self, i: usize) -> String {
            format!("Drone {}", i + 1)
        }
        fn duration_s(&self) -> f64 {
            self.duration
        }
        fn fill(&self, t: f64, out: &mut [Kinematics]) {
            for (i, k) in out.iter_mut().enumerate() {
                *k = (self.f)(i, t);
            }
        }
    }

    fn at(p: Vec3) -> Kinematics {
        Kinematics {
            p,
            ..Default::default()
        }
    }

    fn run(show: &dyn ShowFrames, limits: &Limits, fps: f64) -> Report {
        check_with_threads(show, limits, fps, 2, &mut |_, _| {}).expect("valid input")
    }

    /// Ten drones on a 5 m row at 10 m altitude.
    fn row(i: usize) -> Vec3 {
        Vec3::new(5.0 * i as f64, 0.0, 10.0)
    }

    #[test]
    fn planted_close_pair_is_found() {
        // Drone 4 (index 3) moves toward drone 5 at 1 m/s between t = 2 and t = 6, then
        // back: distance 5 − (t − 2) down to 1 m at t = 6, below 3 m for 4 < t < 8.
        let show = FnShow {
            drones: 10,
            duration: 10.0,
            f: |i, t: f64| {
                let mut p = row(i);
                if i == 3 {
                    let s = if t < 2.0 {
                        0.0
                    } else if t < 6.0 {
                        t - 2.0
                    } else {
                        (10.0 - t).max(0.0)
                    };
                    p.x += s;
                }
                at(p)
            },
        };
        let r = run(&show, &Limits::default(), 4.0);
        assert_eq!(r.frames, 41);
        assert_eq!(r.violations.len(), 1, "{r}");
        let v = &r.violations[0];
        assert_eq!(v.check, "min_distance");
        assert_eq!(v.drones, vec!["Drone 4", "Drone 5"]);
        assert_eq!(v.t_first_s, 4.25);
        assert_eq!(v.t_last_s, 7.75);
        assert_eq!(v.worst, 1.0);
        assert_eq!(v.t_worst_s, 6.0);
        assert_eq!(v.limit, 3.0);
        assert_eq!(v.frames, 15);
        assert_eq!(r.min_distance_m, Some(1.0));
        assert_eq!(
            r.min_distance_pair,
            Some(["Drone 4".to_string(), "Drone 5".to_string()])
        );
        assert_eq!(r.min_distance_t_s, Some(6.0));
        assert_eq!(r.close_pairs, 1);
        assert_eq!(r.max_close_pairs_in_frame, 1);
        assert_eq!(r.max_close_pairs_t_s, Some(4.25));
        assert!(!r.passed() && !r.passed);
    }

    #[test]
    fn planted_speed_and_altitude_violations_are_found() {
        // Drone 3: horizontal 12 m/s during [1, 2]; drone 7 climbs at 3 m/s during
        // [3, 5] from 149 m up to 155 m (above 150 from t = 3 + 1/3); drone 9 descends at 2.5 m/s
        // and accelerates at 5 m/s² at t = 2.5 only.
        let show = FnShow {
            drones: 10,
            duration: 6.0,
            f: |i, t: f64| {
                let mut k = at(row(i));
                if i == 2 && (1.0..=2.0).contains(&t) {
                    k.v = Vec3::new(12.0, 0.0, 0.0);
                }
                if i == 6 {
                    k.p.z = 149.0 + 3.0 * (t.clamp(3.0, 5.0) - 3.0);
                    if (3.0..=5.0).contains(&t) {
                        k.v.z = 3.0;
                    }
                }
                if i == 8 && t == 2.5 {
                    k.v.z = -2.5;
                    k.a = Vec3::new(3.0, 0.0, 4.0);
                }
                k
            },
        };
        let limits = Limits {
            max_speed_z_up_mps: Some(2.8),
            ..Limits::default()
        };
        let r = run(&show, &limits, 2.0);
        let find = |check: &str| {
            r.violations
                .iter()
                .find(|v| v.check == check)
                .unwrap_or_else(|| panic!("no {check} in\n{r}"))
        };
        let xy = find("max_speed_xy");
        assert_eq!(xy.drones, vec!["Drone 3"]);
        assert_eq!((xy.t_first_s, xy.t_last_s, xy.worst), (1.0, 2.0, 12.0));
        assert_eq!(xy.frames, 3);
        let up = find("max_speed_z_up");
        assert_eq!(up.drones, vec!["Drone 7"]);
        assert_eq!(
            (up.t_first_s, up.t_last_s, up.worst, up.limit),
            (3.0, 5.0, 3.0, 2.8)
        );
        let alt = find("max_altitude");
        assert_eq!(alt.drones, vec!["Drone 7"]);
        assert_eq!((alt.t_first_s, alt.t_last_s, alt.worst), (3.5, 6.0, 155.0));
        assert_eq!(alt.t_worst_s, 5.0);
        let down = find("max_speed_z");
        assert_eq!(down.drones, vec!["Drone 9"]);
        assert_eq!((down.t_first_s, down.t_last_s, down.worst), (2.5, 2.5, 2.5));
        let acc = find("max_accel");
        assert_eq!((acc.t_first_s, acc.worst, acc.limit), (2.5, 5.0, 4.0));
        assert_eq!(r.violations.len(), 5, "{r}");
        // Sorted by first time, then check name.
        let order: Vec<&str> = r.violations.iter().map(|v| v.check.as_str()).collect();
        assert_eq!(
            order,
            [
                "max_speed_xy",
                "max_accel",
                "max_speed_z",
                "max_speed_z_up",
                "max_altitude"
            ]
        );
        assert_eq!(r.max_altitude_m, Some(155.0));
        assert_eq!(r.max_altitude_drone.as_deref(), Some("Drone 7"));
        assert_eq!(r.max_altitude_t_s, Some(5.0));
        assert_eq!(r.max_speed_z_mps, Some(3.0));
        assert_eq!(r.max_speed_z_down_mps, Some(2.5));
        assert_eq!(r.max_speed_xy_mps, Some(12.0));
        assert_eq!(r.max_accel_mps2, Some(5.0));
        assert_eq!(r.violation_counts["max_altitude"], 1);
        assert_eq!(r.violation_counts["min_distance"], 0);
        let text = r.to_string();
        assert!(text.contains("FAILED: 5 violations"), "{text}");
    }

    #[test]
    fn drones_below_nav_altitude_are_not_distance_checked() {
        // A ground grid 1 m apart at z = 0 and two drones 1 m apart just below 2.5 m:
        // no violation, no distance; one drone above: still fewer than two.
        let show = FnShow {
            drones: 6,
            duration: 2.0,
            f: |i, _| match i {
                0..=2 => at(Vec3::new(i as f64, 0.0, 0.0)),
                3 => at(Vec3::new(0.0, 5.0, 2.49)),
                4 => at(Vec3::new(1.0, 5.0, 2.49)),
                _ => at(Vec3::new(0.0, 5.5, 20.0)),
            },
        };
        let r = run(&show, &Limits::default(), 4.0);
        assert!(r.passed(), "{r}");
        assert_eq!(r.min_distance_m, None);
        assert_eq!(r.min_distance_pair, None);
        assert_eq!(r.close_pairs, 0);
        let json: serde_json::Value =
            serde_json::from_str(&r.to_json()).expect("the report is JSON");
        assert!(json["min_distance_m"].is_null() && json["min_distance_pair"].is_null());
        // Raised to the nav altitude exactly, the pair is checked (at or above).
        let show = FnShow {
            drones: 2,
            duration: 0.0,
            f: |i, _| at(Vec3::new(i as f64, 0.0, 2.5)),
        };
        let r = run(&show, &Limits::default(), 4.0);
        assert_eq!(r.frames, 1);
        assert_eq!(r.close_pairs, 1);
    }

    #[test]
    fn closest_pair_is_found_far_above_the_limit() {
        // Two drones 400 m apart: the grid widens until it finds them.
        let show = FnShow {
            drones: 3,
            duration: 1.0,
            f: |i, _| {
                at(Vec3::new(
                    400.0 * i as f64 + if i == 2 { 50.0 } else { 0.0 },
                    0.0,
                    10.0,
                ))
            },
        };
        let r = run(&show, &Limits::default(), 1.0);
        assert_eq!(r.min_distance_m, Some(400.0));
        assert_eq!(r.min_distance_t_s, Some(0.0));
        assert!(r.passed());
    }

    #[test]
    fn schedule_adds_the_final_instant() {
        let s = Schedule::new(1.1, 4.0).expect("valid");
        assert_eq!((s.grid, s.extra, s.frames()), (5, true, 6));
        assert_eq!(s.time(4), 1.0);
        assert_eq!(s.time(5), 1.1);
        let s = Schedule::new(1200.0, 4.0).expect("valid");
        assert_eq!(s.frames(), 4801);
        let s = Schedule::new(0.3, 10.0).expect("valid");
        assert_eq!((s.grid, s.extra), (4, false));
        assert!(matches!(
            Schedule::new(1.0, 0.0),
            Err(CheckError::Fps { .. })
        ));
        assert!(matches!(
            Schedule::new(f64::NAN, 4.0),
            Err(CheckError::Duration { .. })
        ));
        assert!(matches!(
            Schedule::new(1e12, 4.0),
            Err(CheckError::TooManyFrames { .. })
        ));
    }

    #[test]
    fn validate_refuses_nonsense_naming_the_field() {
        assert_eq!(Limits::default().validate(), Ok(()));
        let cases: [(Limits, &str); 8] = [
            (
                Limits {
                    min_distance_m: -1.0,
                    ..Limits::default()
                },
                "min_distance_m",
            ),
            (
                Limits {
                    min_distance_m: f64::NAN,
                    ..Limits::default()
                },
                "min_distance_m",
            ),
            (
                Limits {
                    max_altitude_m: 0.0,
                    ..Limits::default()
                },
                "max_altitude_m",
            ),
            (
                Limits {
                    max_speed_xy_mps: f64::INFINITY,
                    ..Limits::default()
                },
                "max_speed_xy_mps",
            ),
            (
                Limits {
                    max_speed_z_up_mps: Some(-2.0),
                    ..Limits::default()
                },
                "max_speed_z_up_mps",
            ),
            (
                Limits {
                    max_accel_mps2: f64::NAN,
                    ..Limits::default()
                },
                "max_accel_mps2",
            ),
            (
                Limits {
                    min_nav_altitude_m: 150.0,
                    ..Limits::default()
                },
                "min_nav_altitude_m",
            ),
            (
                Limits {
                    min_nav_altitude_m: -0.5,
                    ..Limits::default()
                },
                "min_nav_altitude_m",
            ),
        ];
        for (limits, field) in cases {
            let err = limits.validate().expect_err(field);
            let LimitsError::OutOfRange { field: got, .. } = &err;
            assert_eq!(*got, field);
            assert!(err.to_string().contains(field), "{err}");
        }
        let show = FnShow {
            drones: 1,
            duration: 1.0,
            f: |_, _| Kinematics::default(),
        };
        let bad = Limits {
            max_speed_z_mps: 0.0,
            ..Limits::default()
        };
        assert!(matches!(
            check(&show, &bad, 4.0, &mut |_, _| {}),
            Err(CheckError::Limits(LimitsError::OutOfRange {
                field: "max_speed_z_mps",
                ..
            }))
        ));
    }

    #[test]
    fn limits_toml_shape() {
        // Defaults fill missing fields; unknown fields are refused (JSON stands in for
        // TOML: the same serde attributes apply).
        let l: Limits = serde_json::from_str(r#"{"min_distance_m": 2.0}"#).expect("parses");
        assert_eq!(
            l,
            Limits {
                min_distance_m: 2.0,
                ..Limits::default()
            }
        );
        assert!(serde_json::from_str::<Limits>(r#"{"min_distance": 2.0}"#).is_err());
    }

    #[test]
    fn json_has_the_documented_keys() {
        let show = FnShow {
            drones: 3,
            duration: 1.0,
            f: |i, _| at(row(i)),
        };
        let r = run(&show, &Limits::default(), 4.0);
        let json: serde_json::Value = serde_json::from_str(&r.to_json()).expect("JSON");
        let obj = json.as_object().expect("an object");
        for key in [
            "drones",
            "duration_s",
            "min_distance_m",
            "min_distance_pair",
            "min_distance_t_s",
            "max_altitude_m",
            "max_speed_xy_mps",
            "max_speed_z_mps",
            "max_accel_mps2",
            "violations",
            "passed",
            "frames",
            "fps",
            "close_pairs",
            "max_close_pairs_in_frame",
            "limits",
        ] {
            assert!(obj.contains_key(key), "missing {key}");
        }
        assert_eq!(json["drones"], 3);
        assert_eq!(json["min_distance_m"], 5.0);
        assert_eq!(
            json["min_distance_pair"],
            serde_json::json!(["Drone 1", "Drone 2"])
        );
        assert_eq!(json["passed"], true);
        // A violation object.
        let show = FnShow {
            drones: 1,
            duration: 1.0,
            f: |_, _| at(Vec3::new(0.0, 0.0, 200.0)),
        };
        let r = run(&show, &Limits::default(), 4.0);
        let json: serde_json::Value = serde_json::from_str(&r.to_json()).expect("JSON");
        let v = json["violations"][0].as_object().expect("a violation");
        for key in ["check", "drones", "t_first_s", "t_last_s", "worst", "limit"] {
            assert!(v.contains_key(key), "missing {key}");
        }
        assert_eq!(
            json["violations"][0]["drones"],
            serde_json::json!(["Drone 1"])
        );
        assert_eq!(json["passed"], false);
    }

    #[test]
    fn non_finite_samples_are_violations() {
        let show = FnShow {
            drones: 2,
            duration: 1.0,
            f: |i, t| {
                at(Vec3::new(
                    if i == 1 && t > 0.5 { f64::NAN } else { 0.0 },
                    5.0 * i as f64,
                    10.0,
                ))
            },
        };
        let r = run(&show, &Limits::default(), 4.0);
        assert_eq!(r.violations.len(), 1);
        assert_eq!(r.violations[0].check, "non_finite");
        assert_eq!(r.violations[0].t_first_s, 0.75);
        assert_eq!(r.min_distance_m, Some(5.0));
    }

    #[test]
    fn huge_values_still_count() {
        // Squares overflow f64 here; the norms must not turn into infinities that pass.
        let show = FnShow {
            drones: 1,
            duration: 0.0,
            f: |_, _| Kinematics {
                p: Vec3::new(0.0, 0.0, 10.0),
                v: Vec3::new(1e200, 1e200, 0.0),
                a: Vec3::new(1e300, 1e300, 1e300),
            },
        };
        let r = run(&show, &Limits::default(), 4.0);
        let checks: Vec<&str> = r.violations.iter().map(|v| v.check.as_str()).collect();
        assert_eq!(checks, ["max_accel", "max_speed_xy"]);
        assert!(r.violations.iter().all(|v| v.worst.is_finite()));
        assert!((r.violations[0].worst / (1e300 * 3f64.sqrt()) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn values_at_the_limit_pass() {
        // A 3 m row, turning and moving: rounding makes some
        // distances 3 − 4e−16 m, which must not count; neither does a speed of
        // exactly 10 m/s. 3 mm closer fails.
        for (spacing, passes) in [(3.0, true), (2.997, false)] {
            let show = FnShow {
                drones: 20,
                duration: 5.0,
                f: move |i, t: f64| Kinematics {
                    p: Vec3::new((0.1 * t).cos(), (0.1 * t).sin(), 0.0) * (spacing * i as f64)
                        + Vec3::new(0.37 * t, 0.1, 10.0),
                    v: Vec3::new(6.0, 8.0, 0.0),
                    a: Vec3::zeros(),
                },
            };
            let r = run(&show, &Limits::default(), 4.0);
            assert_eq!(r.passed(), passes, "{r}");
            assert_eq!(r.max_speed_xy_mps, Some(10.0));
            if passes {
                // The case this test is about did occur.
                assert!(r.min_distance_m.is_some_and(|d| d < 3.0), "{r}");
            }
        }
    }

    #[test]
    fn empty_show() {
        let show = FnShow {
            drones: 0,
            duration: 3.0,
            f: |_, _| Kinematics::default(),
        };
        let r = run(&show, &Limits::default(), 4.0);
        assert!(r.passed());
        assert_eq!(r.max_altitude_m, None);
        assert!(r.to_string().contains("PASSED"));
    }

    /// Random show: drones on parabolas p0 + v t + a t² / 2 in a 12 m box, some starting
    /// below the navigation altitude.
    #[derive(Debug, Clone)]
    struct Parabolas {
        p0: Vec<Vec3>,
        v: Vec<Vec3>,
        a: Vec<Vec3>,
        duration: f64,
    }

    impl ShowFrames for Parabolas {
        fn drones(&self) -> usize {
            self.p0.len()
        }
        fn name(&self, i: usize) -> String {
            format!("d{i}")
        }
        fn duration_s(&self) -> f64 {
            self.duration
        }
        fn fill(&self, t: f64, out: &mut [Kinematics]) {
            for (i, k) in out.iter_mut().enumerate() {
                let (p0, v, a) = (self.p0[i], self.v[i], self.a[i]);
                *k = Kinematics {
                    p: p0 + v * t + a * (0.5 * t * t),
                    v: v + a * t,
                    a,
                };
            }
        }
    }

    fn vec3(lo: f64, hi: f64) -> impl Strategy<Value = Vec3> {
        (lo..hi, lo..hi, lo..hi).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    fn parabolas() -> impl Strategy<Value = Parabolas> {
        (0usize..25, 0.0f64..4.0).prop_flat_map(|(n, duration)| {
            (
                prop::collection::vec(vec3(0.0, 12.0), n),
                prop::collection::vec(vec3(-2.0, 2.0), n),
                prop::collection::vec(vec3(-1.0, 1.0), n),
                Just(duration),
            )
                .prop_map(|(p0, v, a, duration)| Parabolas { p0, v, a, duration })
        })
    }

    /// All-pairs reference: closest pair (d, frame, i, j) and the too-close pairs with
    /// first/last frame and worst distance.
    #[allow(clippy::type_complexity)]
    fn brute(
        show: &dyn ShowFrames,
        limits: &Limits,
        fps: f64,
    ) -> (
        Option<(f64, f64, u32, u32)>,
        Vec<((u32, u32), f64, f64, f64)>,
    ) {
        let s = Schedule::new(show.duration_s(), fps).expect("valid");
        let mut kin = vec![Kinematics::default(); show.drones()];
        let mut best: Option<(f64, f64, u32, u32)> = None;
        let mut pairs: BTreeMap<(u32, u32), (f64, f64, f64)> = BTreeMap::new();
        for f in 0..s.frames() {
            let t = s.time(f);
            show.fill(t, &mut kin);
            for i in 0..kin.len() {
                for j in i + 1..kin.len() {
                    let (p, q) = (kin[i].p, kin[j].p);
                    if p.z < limits.min_nav_altitude_m || q.z < limits.min_nav_altitude_m {
                        continue;
                    }
                    let d = crate::spatial::distance(&p, &q);
                    if best.is_none_or(|b| d < b.0) {
                        best = Some((d, t, i as u32, j as u32));
                    }
                    if d < Kind::MinDistance.threshold(limits) {
                        let e = pairs.entry((i as u32, j as u32)).or_insert((t, t, d));
                        e.1 = t;
                        e.2 = e.2.min(d);
                    }
                }
            }
        }
        (
            best,
            pairs
                .into_iter()
                .map(|(k, (a, b, d))| (k, a, b, d))
                .collect(),
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Property "grid check == all-pairs check": the same closest pair (distance,
        /// drones, time) and the same too-close pairs with the same first/last times
        /// and worst distances; and the same report on 1 and 3 threads.
        #[test]
        fn agrees_with_brute_force(
            show in parabolas(),
            fps in prop_oneof![Just(4.0), Just(2.5), Just(10.0)],
            min_distance in 0.5f64..4.0,
        ) {
            let limits = Limits { min_distance_m: min_distance, ..Limits::default() };
            let r1 = check_with_threads(&show, &limits, fps, 1, &mut |_, _| {}).expect("valid");
            let r3 = check_with_threads(&show, &limits, fps, 3, &mut |_, _| {}).expect("valid");
            prop_assert_eq!(&r1, &r3);
            let (best, pairs) = brute(&show, &limits, fps);
            prop_assert_eq!(r1.min_distance_m, best.map(|b| b.0));
            prop_assert_eq!(r1.min_distance_t_s, best.map(|b| b.1));
            prop_assert_eq!(
                r1.min_distance_pair.clone(),
                best.map(|b| [show.name(b.2 as usize), show.name(b.3 as usize)])
            );
            let mut got: Vec<((String, String), f64, f64, f64)> = r1
                .violations
                .iter()
                .filter(|v| v.check == "min_distance")
                .map(|v| ((v.drones[0].clone(), v.drones[1].clone()), v.t_first_s, v.t_last_s, v.worst))
                .collect();
            got.sort_by(|a, b| a.0.cmp(&b.0));
            let mut want: Vec<((String, String), f64, f64, f64)> = pairs
                .iter()
                .map(|&((i, j), a, b, d)| ((show.name(i as usize), show.name(j as usize)), a, b, d))
                .collect();
            want.sort_by(|a, b| a.0.cmp(&b.0));
            prop_assert_eq!(r1.close_pairs, want.len() as u64);
            prop_assert_eq!(got, want);
        }
    }

    #[test]
    fn progress_reaches_the_total() {
        let show = FnShow {
            drones: 4,
            duration: 30.0,
            f: |i, _| at(row(i)),
        };
        let mut last = (0, 0);
        let r = check_with_threads(&show, &Limits::default(), 4.0, 2, &mut |d, t| last = (d, t))
            .expect("valid");
        assert_eq!(last, (r.frames, r.frames));
    }
}
