//! What one job of the check does: the sampling instants ([`Schedule`]), the
//! evaluation of a frame against the limits ([`Worker`]), and the accumulators (peaks, the
//! closest pair, violation runs) that the workers' results are merged with ([`Acc`]).
//! The `downwash` rule's grid (module docs of `check`) is [`Worker::downwash`], its
//! exact test [`in_wake`].

use std::collections::BTreeMap;

use super::{CheckError, Kind, Kinematics, Limits, MAX_FRAMES, Result, ShowFrames};
use crate::Vec3;
use crate::spatial::SpatialGrid;

/// Sampling instants: frame f < `grid` is at f / fps, the last frame at the duration
/// when `extra`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Schedule {
    pub(super) fps: f64,
    pub(super) duration: f64,
    /// Number of grid frames k / fps ≤ duration.
    pub(super) grid: u64,
    /// Whether the final instant is an extra frame off the grid.
    pub(super) extra: bool,
}

impl Schedule {
    pub(super) fn new(duration: f64, fps: f64) -> Result<Self> {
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

    pub(super) fn frames(&self) -> u64 {
        self.grid + u64::from(self.extra)
    }

    pub(super) fn time(&self, frame: u64) -> f64 {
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
pub(super) struct Peak {
    pub(super) value: f64,
    pub(super) frame: u64,
    pub(super) drone: u32,
}

pub(super) fn offer_peak(slot: &mut Option<Peak>, cand: Peak) {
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
pub(super) struct Closest {
    pub(super) d: f64,
    pub(super) frame: u64,
    pub(super) i: u32,
    pub(super) j: u32,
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
pub(super) struct Run {
    pub(super) first: u64,
    pub(super) last: u64,
    pub(super) frames: u64,
    pub(super) worst: f64,
    pub(super) worst_frame: u64,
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
pub(super) const PEAK_ALT: usize = 0;
pub(super) const PEAK_XY: usize = 1;
pub(super) const PEAK_UP: usize = 2;
pub(super) const PEAK_DOWN: usize = 3;
pub(super) const PEAK_ACC: usize = 4;

/// Index of `below_ground` in `Acc::drone_runs` (`DRONE_KINDS` order).
const BELOW_GROUND_RUNS: usize = 6;

/// Everything one worker accumulates over its frames.
#[derive(Debug, Clone, Default)]
pub(super) struct Acc {
    pub(super) peaks: [Option<Peak>; 5],
    pub(super) closest: Option<Closest>,
    /// Per-drone violation runs, `DRONE_KINDS` order.
    pub(super) drone_runs: [Vec<Option<Run>>; 7],
    /// Too-close pairs (i < j).
    pub(super) pair_runs: BTreeMap<(u32, u32), Run>,
    /// Drones in another's wake, (lower, upper); the run's value is the vertical gap.
    pub(super) wake_runs: BTreeMap<(u32, u32), Run>,
    /// Largest count of close pairs in a frame and that frame (earliest on ties).
    pub(super) max_close: Option<(u64, u64)>,
}

impl Acc {
    pub(super) fn new(drones: usize) -> Self {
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
    pub(super) fn merge(&mut self, other: Acc) {
        for (mine, theirs) in self.peaks.iter_mut().zip(other.peaks) {
            if let Some(p) = theirs {
                offer_peak(mine, p);
            }
        }
        if let Some(c) = other.closest {
            offer_closest(&mut self.closest, c);
        }
        for (k, (mine, theirs)) in self.drone_runs.iter_mut().zip(other.drone_runs).enumerate() {
            // Lower is worse only below the ground.
            let low_is_bad = k == BELOW_GROUND_RUNS;
            for (m, t) in mine.iter_mut().zip(theirs) {
                if let Some(t) = t {
                    match m {
                        None => *m = Some(t),
                        Some(run) => run.merge(&t, low_is_bad),
                    }
                }
            }
        }
        for (mine, theirs) in [
            (&mut self.pair_runs, other.pair_runs),
            (&mut self.wake_runs, other.wake_runs),
        ] {
            // A smaller distance or gap is worse.
            for (key, t) in theirs {
                mine.entry(key)
                    .and_modify(|run| run.merge(&t, true))
                    .or_insert(t);
            }
        }
        if let Some((count, frame)) = other.max_close {
            self.offer_close_count(count, frame);
        }
    }
}

fn finite(v: &Vec3) -> bool {
    v.x.is_finite() && v.y.is_finite() && v.z.is_finite()
}

/// Whether a drone at `p` takes part in the pair checks: finite, at or above `nav`.
fn eligible(p: &Vec3, nav: f64) -> bool {
    p.z >= nav && finite(p)
}

/// Records one violating frame of a pair in `runs` (smaller values are worse).
fn hit_pair(runs: &mut BTreeMap<(u32, u32), Run>, key: (u32, u32), frame: u64, value: f64) {
    runs.entry(key)
        .and_modify(|run| run.merge(&Run::new(frame, value), true))
        .or_insert_with(|| Run::new(frame, value));
}

/// The exact `downwash` test of drones `i` at `p` and `j` at `q`: (lower, upper, gap)
/// when one is below the other by 0 < gap < `depth` and √(dx² + dy²) < `radius`.
pub(super) fn in_wake(
    i: u32,
    p: &Vec3,
    j: u32,
    q: &Vec3,
    radius: f64,
    depth: f64,
) -> Option<(u32, u32, f64)> {
    let (dx, dy) = (p.x - q.x, p.y - q.y);
    // A NaN distance (a non-finite position) is in no wake: `<` is false.
    let within = (dx * dx + dy * dy).sqrt() < radius;
    // fl(a − b) = −fl(b − a): the gap has the same bits whichever drone comes first.
    let dz = p.z - q.z;
    let (lower, upper, gap) = if dz > 0.0 { (j, i, dz) } else { (i, j, -dz) };
    (within && gap > 0.0 && gap < depth).then_some((lower, upper, gap))
}

/// The vertical scale k of the wake grid: the largest power of two with
/// k · `depth` ≤ `radius` (1 when either is not positive). A power of two, so that
/// k·z₁ − k·z₂ = k·(z₁ − z₂) to the bit.
pub(super) fn wake_scale(radius: f64, depth: f64) -> f64 {
    if !(radius > 0.0 && depth > 0.0 && radius.is_finite() && depth.is_finite()) {
        return 1.0;
    }
    let mut k = 1.0f64;
    while k * depth > radius {
        k *= 0.5;
    }
    while 2.0 * k * depth <= radius {
        k *= 2.0;
    }
    k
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
pub(super) struct Worker<'a> {
    show: &'a dyn ShowFrames,
    limits: &'a Limits,
    /// The show's [`ShowFrames::rounding_m`] and [`ShowFrames::ground_m`], asked once:
    /// a designed show finds them by looking at every drone.
    rounding_m: f64,
    ground_m: Option<f64>,
    kin: Vec<Kinematics>,
    pos: Vec<Vec3>,
    grid: SpatialGrid,
    /// Positions (x, y, k·z) for the wake grid, k = `wake_scale`.
    wake_pos: Vec<Vec3>,
    wake_grid: SpatialGrid,
    wake_scale: f64,
    pub(super) acc: Acc,
    /// Closest distance of the previous frame (or a lower bound of it), m: the first
    /// radius to try.
    hint: Option<f64>,
}

impl<'a> Worker<'a> {
    pub(super) fn new(show: &'a dyn ShowFrames, limits: &'a Limits, drones: usize) -> Self {
        Self {
            show,
            limits,
            rounding_m: show.rounding_m(),
            ground_m: show.ground_m(),
            kin: vec![Kinematics::default(); drones],
            pos: Vec::with_capacity(drones),
            grid: SpatialGrid::new(),
            wake_pos: Vec::with_capacity(drones),
            wake_grid: SpatialGrid::new(),
            wake_scale: wake_scale(limits.downwash_radius_m, limits.downwash_depth_m),
            acc: Acc::new(drones),
            hint: None,
        }
    }

    pub(super) fn frame(&mut self, frame: u64, t: f64) {
        self.show.fill(t, &mut self.kin);
        self.per_drone(frame);
        self.distances(frame);
        self.downwash(frame);
    }

    fn per_drone(&mut self, frame: u64) {
        let l = self.limits;
        let q = self.rounding_m;
        let [max_alt, max_xy, max_up, max_down, max_acc] = [
            Kind::MaxAltitude,
            Kind::MaxSpeedXy,
            Kind::MaxSpeedZUp,
            Kind::MaxSpeedZ,
            Kind::MaxAccel,
        ]
        .map(|k| k.threshold(l, q));
        let ground = self
            .ground_m
            .map(|g| g - super::GROUND_TOLERANCE_M - super::rounding_slack("below_ground", q));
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
            if let Some(g) = ground
                && z.is_finite()
                && z < g
            {
                hit(&mut runs[BELOW_GROUND_RUNS][i], frame, z, true);
            }
        }
    }

    fn distances(&mut self, frame: u64) {
        let limit = self.limits.min_distance_m;
        let too_close = Kind::MinDistance.threshold(self.limits, self.rounding_m);
        let nav = self.limits.min_nav_altitude_m;
        self.pos.clear();
        self.pos.extend(self.kin.iter().map(|k| k.p));
        let eligible = |p: &Vec3| eligible(p, nav);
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
            self.grid.rebuild_for_pairs(pos, r, |i| eligible(&pos[i]));
            let mut close = 0u64;
            let mut best: Option<Closest> = None;
            let pair_runs = &mut self.acc.pair_runs;
            self.grid.for_each_pair(|i, j, d| {
                if d < too_close {
                    close += 1;
                    hit_pair(pair_runs, (i, j), frame, d);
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

    /// The `downwash` rule on this frame: every drone in another's wake.
    ///
    /// A pair in the wake has horizontal distance h < r and gap v < D, so in the scaled
    /// positions (x, y, k·z), k·D ≤ r, it lies within √(h² + k²v²) < √2·r: the grid at
    /// that radius (enlarged by 10⁻¹², which covers the few roundings of the sum and the
    /// root, k·v being exact) yields every such pair, each tested by [`in_wake`] in the
    /// original coordinates. Its cells are √2·r wide and up to 2√2·D tall, so at bounded
    /// density a frame costs O(N) (plus the nearly linear sort of the grid).
    fn downwash(&mut self, frame: u64) {
        let l = self.limits;
        if l.downwash_depth_m == 0.0 {
            return;
        }
        let (radius, depth) = super::wake_thresholds(l, self.rounding_m);
        if !(radius > 0.0 && depth > 0.0) {
            return;
        }
        let nav = l.min_nav_altitude_m;
        let k = self.wake_scale;
        self.wake_pos.clear();
        self.wake_pos
            .extend(self.kin.iter().map(|s| Vec3::new(s.p.x, s.p.y, k * s.p.z)));
        let kin = &self.kin;
        let query = std::f64::consts::SQRT_2 * l.downwash_radius_m * (1.0 + 1e-12);
        self.wake_grid
            .rebuild_for_pairs(&self.wake_pos, query, |i| eligible(&kin[i].p, nav));
        let runs = &mut self.acc.wake_runs;
        self.wake_grid.for_each_pair(|i, j, _| {
            if let Some((lower, upper, gap)) =
                in_wake(i, &kin[i as usize].p, j, &kin[j as usize].p, radius, depth)
            {
                hit_pair(runs, (lower, upper), frame, gap);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    //! Contract: the sampling instants end at the duration; the grid search finds the same
    //! closest pair and too-close pairs as a brute-force all-pairs check on random shows (on
    //! any number of threads), exempts drones below the navigation altitude, widens until it
    //! finds a far pair; non-finite samples and values whose squares overflow still count.
    use super::*;
    use crate::show::check::check;
    use crate::show::check::tests::{FnShow, at, run};
    use crate::workers::{Workers, test_pool};
    use proptest::prelude::*;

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
                    if d < Kind::MinDistance.threshold(limits, 0.0) {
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
        /// and worst distances; and the same report (to the bit) on the calling thread
        /// and on a pool of 3 threads.
        #[test]
        fn agrees_with_brute_force(
            show in parabolas(),
            fps in prop_oneof![Just(4.0), Just(2.5), Just(10.0)],
            min_distance in 0.5f64..4.0,
        ) {
            let limits = Limits { min_distance_m: min_distance, ..Limits::default() };
            let r1 = check(&show, &limits, fps, Workers::Here, &mut |_, _| {}).expect("valid");
            let r3 = check(&show, &limits, fps, Workers::Pool(test_pool(3)), &mut |_, _| {})
                .expect("valid");
            prop_assert_eq!(format!("{r1:?}"), format!("{r3:?}"));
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
}
