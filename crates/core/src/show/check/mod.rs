//! The safety check of a drone light show, as Skybrush Studio checks one.
//!
//! A show (designed or flown) is read through [`ShowFrames`] at the instants
//! t_k = k / fps, k = 0 ..= ⌊duration · fps⌋, plus t = duration when that is not on the
//! grid. Every sample is checked against the [`Limits`]:
//!
//! - `min_distance`: two drones closer than `min_distance_m`, centre to centre, both at
//!   or above `min_nav_altitude_m` (take-off and landing grids are exempt);
//! - `downwash`: a drone in another's wake, inside the vertical cylinder hanging under it:
//!   horizontal distance √(dx² + dy²) below `downwash_radius_m` and height difference
//!   0 < z_upper − z_lower below `downwash_depth_m`, both at or above `min_nav_altitude_m`
//!   (exempt as for `min_distance`; `downwash_depth_m = 0` turns the rule off);
//! - `max_altitude`: z above `max_altitude_m`;
//! - `max_speed_xy`: √(vx² + vy²) above `max_speed_xy_mps`;
//! - `max_speed_z_up` / `max_speed_z`: climbing faster than the up limit, descending
//!   faster than `max_speed_z_mps` (two checks, so that each violation has one limit);
//! - `max_accel`: |a| above `max_accel_mps2`;
//! - `below_ground`: z more than [`GROUND_TOLERANCE_M`] below the show's ground
//!   ([`ShowFrames::ground_m`]: the lowest of z = 0 and the drones' home positions);
//! - `non_finite`: a position, velocity or acceleration component that is NaN or
//!   infinite (a broken log must not pass silently).
//!
//! A value passes when it is within [`LIMIT_TOLERANCE`] (relative) of its limit: a
//! design placed exactly at a limit (a 3 m lattice moved by a floating-point offset
//! measures 2.9999999999999996 m) is not a violation. A show read from a file whose
//! positions are rounded to ±q ([`ShowFrames::rounding_m`]: half a millimetre for a
//! Skybrush CSV) is read with velocities and accelerations from windowed differences
//! ([`crate::show::track::SAMPLED_WINDOW_S`]) and each limit gets the absolute slack that
//! rounding can cause ([`rounding_slack`]), so the verdict does not depend on the rate
//! the file was sampled at (docs/design.md, "Checking a sampled show"). Distances come from the
//! uniform grid of [`crate::spatial`], never from all pairs, and the closest pair of the
//! population is found exactly by widening the grid's radius when no pair lies within
//! the limit. The wakes come from a second grid over the positions (x, y, k·z), k the
//! largest power of two with k · depth ≤ radius, queried at √2 · radius: the cylinder
//! fits in that ball, the power of two keeps every vertical difference exact, and each
//! candidate is then tested exactly in the original coordinates. Frames are evaluated
//! in chunks, in parallel on the threads of the [`Workers`] the caller hands in (the
//! check starts none); every accumulated quantity is a minimum, a maximum (ties go to
//! the earlier frame, then the lower drone index) or an integer sum, so the report is
//! the same bits for any number of threads. Memory is O(drones) per job plus one entry
//! per violating drone or pair.
//!
//! The frame-by-frame work of the check (sampling instants, one worker's evaluation and
//! accumulators) is in `worker`; the rendering of the [`Report`] as text and JSON in
//! `report`.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::Vec3;
use crate::show::track::SAMPLED_WINDOW_S;
use crate::workers::Workers;

mod report;
mod worker;

use worker::{
    Acc, PEAK_ACC, PEAK_ALT, PEAK_DOWN, PEAK_UP, PEAK_XY, Run, Schedule, Worker, offer_peak,
};

/// Frames per chunk handed to one job: large enough to keep the grid's
/// sorted order warm between frames, small enough to balance two threads.
const CHUNK_FRAMES: u64 = 16;

/// Relative slack of every limit (10⁻⁹, 3 nm on 3 m): a distance is too small below
/// `min_distance_m · (1 − tol)`, any other value too large above `limit · (1 + tol)`.
pub const LIMIT_TOLERANCE: f64 = 1e-9;

/// How far below the ground a drone may be before it counts, m (1 cm: drones stand on
/// the ground at take-off and landing, and a sampled curve may dip by a few millimetres
/// between its samples there).
pub const GROUND_TOLERANCE_M: f64 = 0.01;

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
    /// Radius of the wake under a drone, horizontal, m (1.0): a drone lower by less
    /// than `downwash_depth_m` and closer than this horizontally is in its downwash.
    /// Checked only when both are at or above `min_nav_altitude_m`.
    ///
    /// The defaults (1 m radius, 3 m deep) are this project's choice, not a standard:
    /// Skybrush Studio's safety check has no downwash rule, and Crazyswarm keeps its
    /// Crazyflies outside an ellipsoid of radii 0.125, 0.125 and 0.375 m around each
    /// other (vertical 3 × horizontal); a cylinder of 1 m radius and 3 m depth keeps
    /// that ratio at the scale of a show drone. Tune both to the airframe.
    pub downwash_radius_m: f64,
    /// Depth of the wake under a drone, vertical, m (3.0; 0: no downwash check).
    pub downwash_depth_m: f64,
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
    /// Share of the speed and acceleration limits the designer keeps in reserve (0.05):
    /// `design` plans every move at (1 − margin) of them, so a drone tracking its design
    /// under wind, whose speed overshoots by a few mm/s, stays within the limits the show
    /// is checked against. Not used by the check.
    pub design_margin: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            min_distance_m: 3.0,
            min_nav_altitude_m: 2.5,
            downwash_radius_m: 1.0,
            downwash_depth_m: 3.0,
            max_altitude_m: 150.0,
            max_speed_xy_mps: 10.0,
            max_speed_z_mps: 2.0,
            max_speed_z_up_mps: None,
            max_accel_mps2: 4.0,
            design_margin: 0.05,
        }
    }
}

/// Allowed range of each limit (field, lowest, highest, unit). The lowest values are far
/// below any show's (Skybrush's defaults are 3 m, 10 m/s, 2 m/s, 4 m/s²; indoor shows
/// of small drones keep 0.3 m) and keep the planner's work bounded; the highest are far
/// above any drone's. The wake is bounded the same way (its grid's cells are ∝ the
/// radius, so a radius near zero would only cost); its depth may also be 0 (off).
pub const LIMIT_RANGES: [(&str, f64, f64, &str); 8] = [
    ("min_distance_m", 0.1, 1000.0, "m"),
    ("downwash_radius_m", 0.01, 100.0, "m"),
    ("downwash_depth_m", 0.1, 1000.0, "m"),
    ("max_altitude_m", 1.0, 10_000.0, "m"),
    ("max_speed_xy_mps", 0.1, 100.0, "m/s"),
    ("max_speed_z_mps", 0.1, 100.0, "m/s"),
    ("max_speed_z_up_mps", 0.1, 100.0, "m/s"),
    ("max_accel_mps2", 0.1, 100.0, "m/s²"),
];

/// Largest `design_margin`: half of every limit.
pub const MAX_DESIGN_MARGIN: f64 = 0.5;

fn limit_range(field: &str) -> (f64, f64, &'static str) {
    LIMIT_RANGES
        .iter()
        .find(|r| r.0 == field)
        .map_or((0.0, f64::INFINITY, ""), |r| (r.1, r.2, r.3))
}

/// A limit outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LimitsError {
    /// `field` holds `value`, which is outside `allowed`.
    #[error("limits.{field} = {}: must be {allowed}", crate::validation::number(*value))]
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
    /// Checks every field against its range ([`LIMIT_RANGES`]): all finite, within the
    /// range of real shows (`downwash_depth_m` may also be 0: no downwash check);
    /// 0 ≤ `min_nav_altitude_m` < `max_altitude_m`. The lower ends bound the work a
    /// limit implies: the transition planner samples every move at a
    /// step ∝ `min_distance_m` / speed, and a move takes ∝ distance / speed limit, so a
    /// limit near zero would make it sample without end.
    pub fn validate(&self) -> Result<(), LimitsError> {
        let within = |field: &'static str, value: f64| {
            let (lo, hi, unit) = limit_range(field);
            if value.is_finite() && value >= lo && value <= hi {
                Ok(())
            } else {
                Err(LimitsError::OutOfRange {
                    field,
                    value,
                    allowed: format!("finite, from {lo} to {hi} {unit}"),
                })
            }
        };
        within("min_distance_m", self.min_distance_m)?;
        within("downwash_radius_m", self.downwash_radius_m)?;
        if self.downwash_depth_m != 0.0 {
            within("downwash_depth_m", self.downwash_depth_m).map_err(|e| match e {
                LimitsError::OutOfRange {
                    field,
                    value,
                    allowed,
                } => LimitsError::OutOfRange {
                    field,
                    value,
                    allowed: format!("0 (no downwash check) or {allowed}"),
                },
            })?;
        }
        within("max_altitude_m", self.max_altitude_m)?;
        within("max_speed_xy_mps", self.max_speed_xy_mps)?;
        within("max_speed_z_mps", self.max_speed_z_mps)?;
        if let Some(up) = self.max_speed_z_up_mps {
            within("max_speed_z_up_mps", up)?;
        }
        within("max_accel_mps2", self.max_accel_mps2)?;
        let m = self.design_margin;
        if !(m.is_finite() && (0.0..=MAX_DESIGN_MARGIN).contains(&m)) {
            return Err(LimitsError::OutOfRange {
                field: "design_margin",
                value: m,
                allowed: format!("finite, from 0 to {MAX_DESIGN_MARGIN} (a share of each limit)"),
            });
        }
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

    /// The limits a design plans its moves to: every speed and the acceleration
    /// `design_margin` below these (the minimum distance and altitudes unchanged), with
    /// no margin of their own.
    pub fn for_design(&self) -> Limits {
        let k = 1.0 - self.design_margin;
        Limits {
            max_speed_xy_mps: k * self.max_speed_xy_mps,
            max_speed_z_mps: k * self.max_speed_z_mps,
            max_speed_z_up_mps: self.max_speed_z_up_mps.map(|v| k * v),
            max_accel_mps2: k * self.max_accel_mps2,
            design_margin: 0.0,
            ..self.clone()
        }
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
/// evaluated on several threads at once (those of the pool the check is handed).
pub trait ShowFrames: Sync {
    /// Number of drones.
    fn drones(&self) -> usize;
    /// Name of drone i (0 ≤ i < drones()), as reported.
    fn name(&self, i: usize) -> String;
    /// Duration of the show, s.
    fn duration_s(&self) -> f64;
    /// Fill `out[i]` (`out.len() == drones()`) with drone i at time t (0 ≤ t ≤ duration).
    fn fill(&self, t: f64, out: &mut [Kinematics]);
    /// The ground, m: a drone more than [`GROUND_TOLERANCE_M`] below it is a
    /// `below_ground` violation (None: not checked).
    fn ground_m(&self) -> Option<f64> {
        None
    }
    /// Half the resolution the positions were rounded to, m (0: exact trajectories;
    /// 0.0005 for a Skybrush CSV's millimetres): the limits get [`rounding_slack`].
    fn rounding_m(&self) -> f64 {
        0.0
    }
}

/// The most rounding of positions to ±`q` m (per axis) can change what the check
/// measures of `kind`: a distance by 2√3·q; the vertical gap of a `downwash` pair by
/// 2q (its horizontal distance by 2√2·q, [`WAKE_RADIUS_SLACK`]); an altitude or height
/// by q; a velocity from windowed differences over W = [`SAMPLED_WINDOW_S`] by q/W per
/// axis (√2·q/W horizontally); an acceleration (a second difference with both steps
/// ≥ W) by 4q/W² per axis, 4√3·q/W² in norm. At q = 0.5 mm: 1.7 mm, 1 mm (and 1.4 mm
/// across the wake), 0.5 mm, 2.8 and 2 mm/s, 0.055 m/s².
pub fn rounding_slack(kind_name: &str, q: f64) -> f64 {
    let w = SAMPLED_WINDOW_S;
    match kind_name {
        "min_distance" => 2.0 * 3f64.sqrt() * q,
        "downwash" => 2.0 * q,
        "max_altitude" | "below_ground" => q,
        "max_speed_xy" => 2f64.sqrt() * q / w,
        "max_speed_z_up" | "max_speed_z" => q / w,
        "max_accel" => 4.0 * 3f64.sqrt() * q / (w * w),
        _ => 0.0,
    }
}

/// How much rounding positions to ±q can change a horizontal distance, in units of q
/// (2√2: dx and dy each by 2q): the `downwash` radius gets this slack times q.
pub const WAKE_RADIUS_SLACK: f64 = 2.0 * std::f64::consts::SQRT_2;

/// The checks, in report order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    MinDistance,
    Downwash,
    MaxAltitude,
    MaxSpeedXy,
    MaxSpeedZUp,
    MaxSpeedZ,
    MaxAccel,
    NonFinite,
    BelowGround,
}

/// Per-drone checks (all but the pair checks `MinDistance` and `Downwash`), indexing
/// `Acc::drone_runs`.
const DRONE_KINDS: [Kind; 7] = [
    Kind::MaxAltitude,
    Kind::MaxSpeedXy,
    Kind::MaxSpeedZUp,
    Kind::MaxSpeedZ,
    Kind::MaxAccel,
    Kind::NonFinite,
    Kind::BelowGround,
];

impl Kind {
    const ALL: [Kind; 9] = [
        Kind::MinDistance,
        Kind::Downwash,
        Kind::MaxAltitude,
        Kind::MaxSpeedXy,
        Kind::MaxSpeedZUp,
        Kind::MaxSpeedZ,
        Kind::MaxAccel,
        Kind::NonFinite,
        Kind::BelowGround,
    ];

    fn name(self) -> &'static str {
        match self {
            Kind::MinDistance => "min_distance",
            Kind::Downwash => "downwash",
            Kind::MaxAltitude => "max_altitude",
            Kind::MaxSpeedXy => "max_speed_xy",
            Kind::MaxSpeedZUp => "max_speed_z_up",
            Kind::MaxSpeedZ => "max_speed_z",
            Kind::MaxAccel => "max_accel",
            Kind::NonFinite => "non_finite",
            Kind::BelowGround => "below_ground",
        }
    }

    fn limit(self, limits: &Limits) -> f64 {
        match self {
            Kind::MinDistance => limits.min_distance_m,
            Kind::Downwash => limits.downwash_depth_m,
            Kind::MaxAltitude => limits.max_altitude_m,
            Kind::MaxSpeedXy => limits.max_speed_xy_mps,
            Kind::MaxSpeedZUp => limits.max_speed_z_up(),
            Kind::MaxSpeedZ => limits.max_speed_z_mps,
            Kind::MaxAccel => limits.max_accel_mps2,
            // The ground is the show's, not a limit's: `Violation::limit` takes it from
            // the show.
            Kind::NonFinite | Kind::BelowGround => 0.0,
        }
    }

    /// The value at which `limit` is broken ([`LIMIT_TOLERANCE`], and the
    /// [`rounding_slack`] of positions rounded to ±`q`).
    fn threshold(self, limits: &Limits, q: f64) -> f64 {
        let slack = rounding_slack(self.name(), q);
        match self {
            Kind::MinDistance | Kind::Downwash => {
                self.limit(limits) * (1.0 - LIMIT_TOLERANCE) - slack
            }
            other => other.limit(limits) * (1.0 + LIMIT_TOLERANCE) + slack,
        }
    }
}

/// The wake of the `downwash` rule as tested, m: (horizontal radius, depth) below which
/// a drone under another is in its wake ([`LIMIT_TOLERANCE`], and the slack of
/// positions rounded to ±`q`: [`WAKE_RADIUS_SLACK`]·q and [`rounding_slack`]).
fn wake_thresholds(limits: &Limits, q: f64) -> (f64, f64) {
    (
        limits.downwash_radius_m * (1.0 - LIMIT_TOLERANCE) - WAKE_RADIUS_SLACK * q,
        Kind::Downwash.threshold(limits, q),
    )
}

/// One violation: a drone (or a pair) breaking one limit, from its first to its last
/// violating frame (not necessarily in every frame between).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Violation {
    /// "min_distance", "downwash", "max_altitude", "max_speed_xy", "max_speed_z_up"
    /// (climbing), "max_speed_z" (descending), "max_accel", "non_finite" or
    /// "below_ground".
    pub check: String,
    /// The drone, or the two drones of a pair: lower index first for `min_distance`; for
    /// `downwash` the drone below, then the drone above it (the other way round is
    /// another violation).
    pub drones: Vec<String>,
    /// First violating sample, s.
    pub t_first_s: f64,
    /// Last violating sample, s.
    pub t_last_s: f64,
    /// Worst value: the smallest distance (m) for `min_distance`, the smallest vertical
    /// gap (m) for `downwash`, else the largest altitude (m), speed (m/s, positive both
    /// ways) or |a| (m/s²); 0 for `non_finite`; the lowest height (m) for
    /// `below_ground`.
    pub worst: f64,
    /// Time of the worst value (its first occurrence), s.
    pub t_worst_s: f64,
    /// The limit broken, in the unit of `worst` (`downwash_depth_m` for `downwash`, 0 for
    /// `non_finite`, the ground's height for `below_ground`).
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
    /// The ground a drone must not go below, m (None: not checked).
    pub ground_m: Option<f64>,
    /// Half the resolution of the show's positions, m (0 for exact trajectories): the
    /// limits were widened by what that rounding can cause.
    pub rounding_m: f64,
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
    /// Smallest vertical gap of a drone in another's wake, m (None: no drone ever was,
    /// or the rule is off): the worst `downwash` violation.
    pub downwash_gap_m: Option<f64>,
    /// That pair: the drone below, then the drone above.
    pub downwash_pair: Option<[String; 2]>,
    /// Time of that gap (first occurrence), s.
    pub downwash_t_s: Option<f64>,
    /// Number of violations per check name (every check listed, zeros included).
    pub violation_counts: BTreeMap<String, u64>,
    /// Every violation, sorted by first frame, then check name, then drone indices.
    pub violations: Vec<Violation>,
    /// No violation.
    pub passed: bool,
}

impl Report {
    /// Whether the show passed: no violation.
    pub fn passed(&self) -> bool {
        self.violations.is_empty()
    }
}

/// Most jobs [`check`] runs at once, whatever the size of the pool it is handed (the cap
/// of 8 threads the check had when it started its own).
pub const MAX_JOBS: usize = 8;

/// About how many batches a check's frames are split into (fewer when a batch would
/// have under [`MIN_BATCH_CHUNKS_PER_JOB`] chunks per job); `progress` is called after
/// each.
const PROGRESS_STEPS: u64 = 64;

/// Fewest chunks per job in one batch: the jobs of a batch wait for its last chunk, so a
/// batch must be several chunks per job for that wait to stay small.
const MIN_BATCH_CHUNKS_PER_JOB: u64 = 4;

/// Checks `show` against `limits` at `fps` samples per second on the threads of
/// `workers` (at most [`MAX_JOBS`] jobs; [`Workers::Here`]: on the calling thread);
/// the report is the same bits whatever `workers` is. `progress(done, total)` is called
/// on the calling thread with the number of frames checked, after each batch of frames.
pub fn check(
    show: &dyn ShowFrames,
    limits: &Limits,
    fps: f64,
    workers: Workers<'_>,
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
    let jobs = (workers.threads().min(MAX_JOBS) as u64).min(chunks).max(1);
    let batch = chunks
        .div_ceil(PROGRESS_STEPS)
        .max(jobs * MIN_BATCH_CHUNKS_PER_JOB);

    // One worker per job, kept from batch to batch (its buffers and its hint of the
    // closest distance stay warm); within a batch the jobs pull chunks from a shared
    // counter, so which job checks which frame depends on timing; the merged report
    // does not.
    let mut states: Vec<Worker> = (0..jobs)
        .map(|_| Worker::new(show, limits, drones))
        .collect();
    let next_chunk = AtomicU64::new(0);
    let mut first = 0;
    while first < chunks {
        let end_chunk = (first + batch).min(chunks);
        next_chunk.store(first, Ordering::Relaxed);
        workers.each_mut(&mut states, |_, worker| {
            loop {
                let c = next_chunk.fetch_add(1, Ordering::Relaxed);
                if c >= end_chunk {
                    break;
                }
                let start = c * CHUNK_FRAMES;
                for f in start..(start + CHUNK_FRAMES).min(total) {
                    worker.frame(f, schedule.time(f));
                }
            }
        });
        first = end_chunk;
        progress((first * CHUNK_FRAMES).min(total), total);
    }
    let mut acc = Acc::new(drones);
    for w in states {
        acc.merge(w.acc);
    }
    Ok(build_report(show, limits, &schedule, acc))
}

/// Sort key of a violation: (first frame, check name, drone indices).
type ViolationKey = (u64, &'static str, [u32; 2]);

fn build_report(show: &dyn ShowFrames, limits: &Limits, s: &Schedule, acc: Acc) -> Report {
    let name = |i: u32| show.name(i as usize);
    // Asked once: a designed show finds it by looking at every drone.
    let ground_m = show.ground_m();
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
                limit: match kind {
                    Kind::BelowGround => ground_m.unwrap_or(0.0),
                    _ => kind.limit(limits),
                },
                frames: run.frames,
            },
        ));
    };
    for (&(i, j), run) in &acc.pair_runs {
        push(Kind::MinDistance, &[i, j], run);
    }
    for (&(lower, upper), run) in &acc.wake_runs {
        push(Kind::Downwash, &[lower, upper], run);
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

    // The worst wake: lexicographic minimum of (gap, frame, lower, upper).
    let worst_wake = acc
        .wake_runs
        .iter()
        .min_by(|a, b| {
            a.1.worst
                .total_cmp(&b.1.worst)
                .then((a.1.worst_frame, a.0).cmp(&(b.1.worst_frame, b.0)))
        })
        .map(|(&(lower, upper), run)| (lower, upper, *run));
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
        ground_m,
        rounding_m: show.rounding_m(),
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
        downwash_gap_m: worst_wake.map(|w| w.2.worst),
        downwash_pair: worst_wake.map(|w| [name(w.0), name(w.1)]),
        downwash_t_s: worst_wake.map(|w| s.time(w.2.worst_frame)),
        violation_counts,
        passed: violations.is_empty(),
        violations,
    }
}

#[cfg(test)]
mod downwash_tests;
#[cfg(test)]
mod tests;
