//! Transitions between formations: the shortest synchronised duration within the
//! show's limits, and staggered departures where straight paths come too close
//! (docs/shows.md).
//!
//! Drone i flies the straight line A_i → B_i on the quintic smoothstep s(τ), τ = (t −
//! t0 − δ_i)/T, so it leaves at rest and arrives at rest. Its peak horizontal speed is
//! 1.875 |d_xy|/T, its peak vertical speed 1.875 |d_z|/T and its peak acceleration
//! 5.774 |d|/T² (d = B_i − A_i), so the shortest T within the limits is
//!
//! ```text
//! T_i = max(1.875 |d_xy| / v_xy, 1.875 |d_z| / v_z, √(5.774 |d| / a_max))
//! ```
//!
//! with v_z the up limit when the drone climbs. A synchronised transition uses
//! T = max_i T_i (rounded up to [`TIME_QUANTUM_S`]) for every drone and δ_i = 0: with
//! the squared-distance assignment and formations spaced ≥ √2·d_min this keeps d_min
//! (CAPT, Turpin et al. 2014). Otherwise pairs can come closer than d_min; the planner
//! finds every such pair (spatial grid on samples, then a refined minimum per
//! candidate pair). The drones of those pairs are then placed one by one in drone
//! order (prioritised planning), each with the smallest delay δ_i — a multiple of
//! [`TIME_QUANTUM_S`], up to 2T — that keeps d_min from every drone already placed whose
//! path box comes within d_min of its own; drones in no conflict keep δ_i = 0. A drone
//! no delay can place goes before the drone blocking it (which is placed again after
//! it), within a budget; past that the transition is refused, naming the pair, the
//! time and the distance. Where CAPT's spacing holds, none of this triggers.

use std::collections::BTreeMap;

use crate::Vec3;
use crate::show::check::Limits;
use crate::show::track::{QUINTIC_PEAK_ACC, QUINTIC_PEAK_VEL, Segment, Track, quintic};

/// Transition durations and stagger delays are multiples of this, s (a quarter second:
/// a Skybrush frame at its default 4 fps).
pub const TIME_QUANTUM_S: f64 = 0.25;
/// Share of its end gap a pair that starts or ends closer than d_min keeps in transit.
pub const TIGHT_PAIR_SHARE: f64 = 0.9;
/// Largest delay tried for one drone, in move durations T.
const MAX_DELAY_MOVES: f64 = 2.0;
/// Longest move of one drone in a transition, s (a day: as long as the longest hold a
/// storyboard allows). A move is ∝ distance / speed limit, so this bounds the work a
/// small speed limit implies.
pub const MAX_MOVE_S: f64 = 86_400.0;
/// Most drone positions one sampling pass of the conflict search evaluates (drones ×
/// samples): 10⁹, a 10,000-drone transition of an hour at a quarter-second step being
/// 1.4·10⁸. The sample step is ∝ `min_distance_m` / peak speed, so this bounds the work
/// a small minimum distance implies.
pub const MAX_TRANSITION_SAMPLES: u64 = 1_000_000_000;
/// Most candidate delays tried for one drone: beyond that the delay step grows past
/// [`TIME_QUANTUM_S`] (only for moves longer than 1,250 s).
pub const MAX_DELAY_CANDIDATES: u64 = 10_000;

/// Why a transition cannot be planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TransitionError {
    /// A fixed duration is shorter than the limits allow for some drone.
    #[error(
        "drone #{drone} needs at least {needed_s:.2} s to move {distance_m:.2} m within the \
         limits ({binding}), but the transition is fixed at {fixed_s:.2} s"
    )]
    TooShort {
        /// The drone with the longest minimum duration (index).
        drone: usize,
        /// The shortest duration within the limits, s.
        needed_s: f64,
        /// The fixed duration, s.
        fixed_s: f64,
        /// Length of the drone's move, m.
        distance_m: f64,
        /// Which limit binds: "horizontal speed", "vertical speed" or "acceleration".
        binding: &'static str,
    },
    /// Staggering could not keep two drones apart.
    #[error(
        "drones #{a} and #{b} come {distance_m:.3} m apart at t = {t_s:.2} s (minimum \
         distance {min_distance_m} m) and staggered departures cannot separate them"
    )]
    Conflict {
        /// First drone (index).
        a: usize,
        /// Second drone (index).
        b: usize,
        /// Time of the closest approach, s.
        t_s: f64,
        /// The closest approach, m.
        distance_m: f64,
        /// The show's minimum distance, m.
        min_distance_m: f64,
    },
    /// A drone's move within the limits would take longer than [`MAX_MOVE_S`].
    #[error(
        "drone #{drone} needs {needed_s:.0} s to move {distance_m:.2} m within the limits \
         (limits.{field} = {value}); a transition may take at most {MAX_MOVE_S} s: raise the limit"
    )]
    TooLong {
        /// The drone with the longest move (index).
        drone: usize,
        /// Its shortest duration within the limits, s.
        needed_s: f64,
        /// Length of its move, m.
        distance_m: f64,
        /// The binding limit's field in `[limits]`.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The conflict search would evaluate more than [`MAX_TRANSITION_SAMPLES`] positions.
    #[error(
        "limits.min_distance_m = {min_distance_m} m at a peak speed of {peak_speed_mps:.3} m/s \
         implies a sample step of {step_s:.3e} s: {samples} samples × {drones} drones over \
         {span_s:.2} s, more than the budget of {MAX_TRANSITION_SAMPLES} positions"
    )]
    TooManySamples {
        /// The show's minimum distance, m.
        min_distance_m: f64,
        /// Fastest drone of the move, m/s.
        peak_speed_mps: f64,
        /// The sample step it implies, s.
        step_s: f64,
        /// Samples of one pass.
        samples: u64,
        /// Drones.
        drones: usize,
        /// The time searched, s.
        span_s: f64,
    },
    /// Staggering needs more time than the fixed duration gives.
    #[error(
        "staggered departures need {needed_s:.2} s but the transition is fixed at {fixed_s:.2} s"
    )]
    StaggerTooLong {
        /// The staggered transition's duration, s.
        needed_s: f64,
        /// The fixed duration, s.
        fixed_s: f64,
    },
}

impl TransitionError {
    /// The message with drone names instead of indices.
    pub fn describe(&self, name: impl Fn(usize) -> String) -> String {
        match self {
            TransitionError::TooShort {
                drone,
                needed_s,
                fixed_s,
                distance_m,
                binding,
            } => format!(
                "{} needs at least {needed_s:.2} s to move {distance_m:.2} m within the \
                 limits ({binding}), but the transition is fixed at {fixed_s:.2} s",
                name(*drone)
            ),
            TransitionError::Conflict {
                a,
                b,
                t_s,
                distance_m,
                min_distance_m,
            } => format!(
                "{} and {} come {distance_m:.3} m apart at t = {t_s:.2} s (minimum distance \
                 {min_distance_m} m) and staggered departures cannot separate them",
                name(*a),
                name(*b)
            ),
            TransitionError::TooLong {
                drone,
                needed_s,
                distance_m,
                field,
                value,
            } => format!(
                "{} needs {needed_s:.0} s to move {distance_m:.2} m within the limits \
                 (limits.{field} = {value}); a transition may take at most {MAX_MOVE_S} s: \
                 raise the limit",
                name(*drone)
            ),
            TransitionError::StaggerTooLong { .. } | TransitionError::TooManySamples { .. } => {
                self.to_string()
            }
        }
    }
}

/// A planned transition: every drone moves for `move_s`, drone i leaving at t0 + δ_i.
#[derive(Debug, Clone, PartialEq)]
pub struct TransitionPlan {
    /// Start of the transition, s.
    pub t0: f64,
    /// Duration of every drone's move T, s.
    pub move_s: f64,
    /// Departure delay δ_i of each drone, s (all 0 when synchronised).
    pub delays: Vec<f64>,
    /// From the start until the last drone arrives, s (max δ_i + T, or the fixed duration).
    pub duration_s: f64,
    /// Drones whose departure was delayed.
    pub staggered: usize,
    /// Closest approach of two drones above the minimum navigation altitude during the
    /// transition, m (+∞ when no pair is within the search radius).
    pub min_distance_m: f64,
    /// Work done: sample frames of the conflict search, candidate delays tried and pair
    /// refinements (bounded through [`MAX_TRANSITION_SAMPLES`] and
    /// [`MAX_DELAY_CANDIDATES`]; counted, so tests bound it without a clock).
    pub iterations: u64,
}

/// The shortest time for one straight move `d` within the limits, and which limit binds.
pub fn min_move_duration(d: Vec3, limits: &Limits) -> (f64, &'static str) {
    let dxy = (d.x * d.x + d.y * d.y).sqrt();
    let vz = if d.z > 0.0 {
        limits.max_speed_z_up_mps.unwrap_or(limits.max_speed_z_mps)
    } else {
        limits.max_speed_z_mps
    };
    let candidates = [
        (
            QUINTIC_PEAK_VEL * dxy / limits.max_speed_xy_mps,
            "horizontal speed",
        ),
        (QUINTIC_PEAK_VEL * d.z.abs() / vz, "vertical speed"),
        (
            (QUINTIC_PEAK_ACC * d.norm() / limits.max_accel_mps2).sqrt(),
            "acceleration",
        ),
    ];
    candidates
        .into_iter()
        .fold((0.0, "none"), |best, c| if c.0 > best.0 { c } else { best })
}

/// `t` rounded up to a multiple of [`TIME_QUANTUM_S`] (with a tolerance for rounding).
pub fn quantise_up(t: f64) -> f64 {
    (t / TIME_QUANTUM_S - 1e-9).ceil().max(0.0) * TIME_QUANTUM_S
}

/// The moving drones of one transition, evaluated at any time.
struct Motion<'a> {
    from: &'a [Vec3],
    to: &'a [Vec3],
    t0: f64,
    move_s: f64,
}

impl Motion<'_> {
    fn at(&self, i: usize, delay: f64, t: f64) -> Vec3 {
        let (s, _, _) = quintic((t - self.t0 - delay) / self.move_s);
        self.from[i] + (self.to[i] - self.from[i]) * s
    }

    /// An upper bound of drone i's speed over [ta, tb]: |d_i| ṡ(τ)/T, whose maximum on
    /// an interval is at an end or at the profile's peak τ = ½.
    fn speed_bound(&self, i: usize, delay: f64, ta: f64, tb: f64) -> f64 {
        let len = (self.to[i] - self.from[i]).norm() / self.move_s;
        let ua = ((ta - self.t0 - delay) / self.move_s).clamp(0.0, 1.0);
        let ub = ((tb - self.t0 - delay) / self.move_s).clamp(0.0, 1.0);
        let peak = if ua <= 0.5 && ub >= 0.5 {
            QUINTIC_PEAK_VEL
        } else {
            quintic(ua).1.max(quintic(ub).1)
        };
        len * peak
    }

    /// Closest approach of drones i and j (with their delays) over [ta, tb] above the
    /// altitude floor: coarse samples, then a golden-section refinement.
    fn pair_min(
        &self,
        (i, di): (usize, f64),
        (j, dj): (usize, f64),
        ta: f64,
        tb: f64,
        floor: f64,
    ) -> (f64, f64) {
        let dist = |t: f64| {
            let (a, b) = (self.at(i, di, t), self.at(j, dj, t));
            if a.z >= floor && b.z >= floor {
                (a - b).norm()
            } else {
                f64::INFINITY
            }
        };
        const COARSE: usize = 8;
        let h = (tb - ta) / COARSE as f64;
        let (mut best_t, mut best) = (ta, dist(ta));
        for k in 1..=COARSE {
            let t = ta + h * k as f64;
            let d = dist(t);
            if d < best {
                (best_t, best) = (t, d);
            }
        }
        if !best.is_finite() || h <= 0.0 {
            return (best_t, best);
        }
        let (mut lo, mut hi) = ((best_t - h).max(ta), (best_t + h).min(tb));
        const PHI: f64 = 0.618_033_988_749_895;
        for _ in 0..32 {
            let m1 = hi - PHI * (hi - lo);
            let m2 = lo + PHI * (hi - lo);
            if dist(m1) < dist(m2) {
                hi = m2;
            } else {
                lo = m1;
            }
        }
        let t = 0.5 * (lo + hi);
        let d = dist(t);
        if d < best { (t, d) } else { (best_t, best) }
    }
}

/// Plan the transition of drones from `from[i]` to `to[i]` starting at `t0`: the
/// shortest synchronised duration within `limits` (or `fixed_s`), staggered where
/// straight paths bring two drones closer than `limits.min_distance_m`.
pub fn plan(
    from: &[Vec3],
    to: &[Vec3],
    t0: f64,
    limits: &Limits,
    fixed_s: Option<f64>,
) -> Result<TransitionPlan, TransitionError> {
    debug_assert_eq!(from.len(), to.len());
    let n = from.len();
    let (mut needed, mut worst) = (0.0f64, (0usize, "none"));
    for i in 0..n {
        let (t, binding) = min_move_duration(to[i] - from[i], limits);
        if t > needed {
            needed = t;
            worst = (i, binding);
        }
    }
    let move_s = match fixed_s {
        Some(f) if f + 1e-9 < needed => {
            return Err(TransitionError::TooShort {
                drone: worst.0,
                needed_s: needed,
                fixed_s: f,
                distance_m: (to[worst.0] - from[worst.0]).norm(),
                binding: worst.1,
            });
        }
        Some(f) => f,
        None => quantise_up(needed).max(TIME_QUANTUM_S),
    };
    if move_s > MAX_MOVE_S {
        let d = to[worst.0] - from[worst.0];
        let (field, value) = match worst.1 {
            "horizontal speed" => ("max_speed_xy_mps", limits.max_speed_xy_mps),
            "vertical speed" if d.z > 0.0 && limits.max_speed_z_up_mps.is_some() => {
                ("max_speed_z_up_mps", limits.max_speed_z_up())
            }
            "vertical speed" => ("max_speed_z_mps", limits.max_speed_z_mps),
            _ => ("max_accel_mps2", limits.max_accel_mps2),
        };
        return Err(TransitionError::TooLong {
            drone: worst.0,
            needed_s: move_s,
            distance_m: d.norm(),
            field,
            value,
        });
    }
    let motion = Motion {
        from,
        to,
        t0,
        move_s,
    };
    // Two drones exactly d_min apart (a formation spaced at d_min) are not a conflict,
    // whatever the last bit of their computed distance says.
    let d_min = limits.min_distance_m;
    let floor = limits.min_nav_altitude_m;
    let d_bad = d_min * (1.0 - 1e-9);
    // A pair already closer than d_min where it starts or ends (a tight home grid) is
    // the formations' fault, not the paths': timing cannot change it and the safety
    // check reports it. Such a pair must only keep [`TIGHT_PAIR_SHARE`] of its tighter
    // end gap in transit (a synchronised parallel move keeps all of it).
    let limit = |i: usize, j: usize| {
        let gap = |a: Vec3, b: Vec3| {
            if a.z >= floor && b.z >= floor {
                (a - b).norm()
            } else {
                f64::INFINITY
            }
        };
        let ends = gap(from[i], from[j]).min(gap(to[i], to[j]));
        if ends < d_bad {
            TIGHT_PAIR_SHARE * ends
        } else {
            d_bad
        }
    };
    let v_peak = (0..n)
        .map(|i| QUINTIC_PEAK_VEL * (to[i] - from[i]).norm() / move_s)
        .fold(0.0f64, f64::max);
    // Sample step: between samples two drones close in by at most 2·v_peak·h/2.
    let h = if v_peak > 0.0 {
        (0.5 * d_min / v_peak).min(TIME_QUANTUM_S)
    } else {
        TIME_QUANTUM_S
    };
    let radius = d_min + v_peak * h;
    // The longest pass searches the whole staggered span: refuse before sampling when
    // it would exceed the budget.
    let longest = (1.0 + MAX_DELAY_MOVES) * move_s;
    let samples = (longest / h).ceil() + 1.0;
    if !samples.is_finite() || samples * n as f64 > MAX_TRANSITION_SAMPLES as f64 {
        return Err(TransitionError::TooManySamples {
            min_distance_m: d_min,
            peak_speed_mps: v_peak,
            step_s: h,
            samples: samples.min(u64::MAX as f64) as u64,
            drones: n,
            span_s: longest,
        });
    }
    let mut iterations = 0u64;
    // Candidate delays: every quarter second up to twice the move (a coarser multiple
    // of the quarter second for a move so long that this would exceed the cap).
    let step =
        quantise_up(MAX_DELAY_MOVES * move_s / MAX_DELAY_CANDIDATES as f64).max(TIME_QUANTUM_S);
    let max_steps = (MAX_DELAY_MOVES * move_s / step).ceil() as usize;
    let mut delays = vec![0.0f64; n];
    let mut grid = crate::spatial::SpatialGrid::new();
    let mut points = vec![Vec3::zeros(); n];
    let mut pairs = Vec::new();
    let (synced, _, frames) = find_conflicts(
        &motion,
        &delays,
        move_s,
        h,
        radius,
        d_min,
        floor,
        &mut grid,
        &mut points,
        &mut pairs,
    );
    iterations += frames;
    // Prioritised staggering: drones in no conflict keep δ = 0; the others, in drone
    // order, each take the smallest delay (a multiple of the stagger step) that keeps
    // d_min from every drone already placed whose path box comes within d_min of its
    // own (drones whose boxes stay apart cannot meet). A drone no delay can place
    // takes precedence over the drone that blocks it at δ = 0: the blocker is taken
    // out and placed again after it, within a budget of such bumps.
    let mut conflicted: Vec<usize> = synced
        .iter()
        .filter(|&(&(i, j), c)| c.1 < limit(i, j))
        .flat_map(|(&(i, j), _)| [i, j])
        .collect();
    conflicted.sort_unstable();
    conflicted.dedup();
    let mut placed = vec![true; n];
    for &i in &conflicted {
        placed[i] = false;
    }
    let boxes: Vec<(Vec3, Vec3)> = (0..n)
        .map(|i| {
            let pad = Vec3::repeat(d_min);
            (from[i].inf(&to[i]) - pad, from[i].sup(&to[i]) + pad)
        })
        .collect();
    let overlap = |i: usize, j: usize| {
        let (a, b) = (&boxes[i], &boxes[j]);
        (0..3).all(|k| a.0[k] <= b.1[k] && b.0[k] <= a.1[k])
    };
    let mut queue: std::collections::VecDeque<usize> = conflicted.iter().copied().collect();
    let mut bumps_left = 8 * conflicted.len() + 16;
    while let Some(i) = queue.pop_front() {
        let others: Vec<usize> = (0..n)
            .filter(|&j| j != i && placed[j] && overlap(i, j))
            .collect();
        // The closest clash at each delay: (other drone, time, distance).
        let mut clash_at = |delay: f64| {
            let mut clash: Option<(usize, f64, f64)> = None;
            iterations += 1 + others.len() as u64;
            for &j in &others {
                let lo = t0 + delay.min(delays[j]);
                let hi = t0 + delay.max(delays[j]) + move_s;
                let (tm, d) = motion.pair_min((i, delay), (j, delays[j]), lo, hi, floor);
                if d < limit(i, j) && clash.is_none_or(|c| d < c.2) {
                    clash = Some((j, tm, d));
                }
            }
            clash
        };
        let first = clash_at(0.0);
        let mut best_miss = first;
        let mut chosen = first.is_none().then_some(0.0);
        for m in 1..=max_steps {
            if chosen.is_some() {
                break;
            }
            let delay = step * m as f64;
            match clash_at(delay) {
                None => chosen = Some(delay),
                Some(c) => {
                    if best_miss.is_none_or(|w| c.2 > w.2) {
                        best_miss = Some(c);
                    }
                }
            }
        }
        if let Some(delay) = chosen {
            delays[i] = delay;
            placed[i] = true;
            continue;
        }
        match first {
            Some((j, _, _)) if bumps_left > 0 => {
                // i goes before its blocker: j waits in the queue, i tries again first.
                bumps_left -= 1;
                placed[j] = false;
                delays[j] = 0.0;
                queue.push_front(j);
                queue.push_front(i);
            }
            _ => {
                let (j, t_s, distance_m) = best_miss.unwrap_or((i, t0, 0.0));
                return Err(TransitionError::Conflict {
                    a: i.min(j),
                    b: i.max(j),
                    t_s,
                    distance_m,
                    min_distance_m: d_min,
                });
            }
        }
    }
    let span = delays.iter().copied().fold(0.0f64, f64::max) + move_s;
    let (check, closest, frames) = find_conflicts(
        &motion,
        &delays,
        span,
        h,
        radius,
        d_min,
        floor,
        &mut grid,
        &mut points,
        &mut pairs,
    );
    iterations += frames;
    if let Some(((a, b), (t_s, distance_m))) = check
        .into_iter()
        .filter(|&((i, j), c)| c.1 < limit(i, j))
        .min_by(|x, y| x.1.1.total_cmp(&y.1.1).then(x.0.cmp(&y.0)))
    {
        // Only reachable when the refined minimum of a pair differs between the two
        // searches by less than their tolerance: refuse rather than fly it.
        return Err(TransitionError::Conflict {
            a,
            b,
            t_s,
            distance_m,
            min_distance_m: d_min,
        });
    }
    let staggered = delays.iter().filter(|d| **d > 0.0).count();
    let duration_s = match fixed_s {
        Some(f) if span > f + 1e-9 => {
            return Err(TransitionError::StaggerTooLong {
                needed_s: span,
                fixed_s: f,
            });
        }
        Some(f) => f,
        None => span,
    };
    Ok(TransitionPlan {
        t0,
        move_s,
        delays,
        duration_s,
        staggered,
        min_distance_m: closest,
        iterations,
    })
}

/// Pairs (i < j) → (time, distance) of their refined closest approach.
type Conflicts = BTreeMap<(usize, usize), (f64, f64)>;

/// The pairs that may come closer than `d_min` during the transition, with the time
/// and distance of their refined closest approach, and the closest approach of any
/// pair seen (m). A pair is refined when its sampled distance is below d_min plus
/// what the two can close in within one sample step at their speeds there. The third
/// value is the number of sample frames and pair refinements done.
#[allow(clippy::too_many_arguments)]
fn find_conflicts(
    motion: &Motion<'_>,
    delays: &[f64],
    span: f64,
    h: f64,
    radius: f64,
    d_min: f64,
    floor: f64,
    grid: &mut crate::spatial::SpatialGrid,
    points: &mut [Vec3],
    pairs: &mut Vec<(u32, u32, f64)>,
) -> (Conflicts, f64, u64) {
    let mut out = Conflicts::new();
    let mut work = 0u64;
    let mut closest = f64::INFINITY;
    let n = points.len();
    let mut speed = vec![0.0f64; n];
    let samples = (span / h).ceil() as usize;
    for k in 0..=samples {
        work += 1;
        let t = motion.t0 + (k as f64 * h).min(span);
        for (i, p) in points.iter_mut().enumerate() {
            *p = motion.at(i, delays[i], t);
            speed[i] = motion.speed_bound(i, delays[i], t - h, t + h);
        }
        let pts: &[Vec3] = points;
        grid.rebuild(pts, radius, |i| pts[i].z >= floor);
        grid.pairs(pairs);
        for &(i, j, d) in pairs.iter() {
            let (i, j) = (i as usize, j as usize);
            if d >= d_min + (speed[i] + speed[j]) * h {
                closest = closest.min(d);
                continue;
            }
            let lo = (t - h).max(motion.t0);
            let hi = (t + h).min(motion.t0 + span);
            let (tm, d) = motion.pair_min((i, delays[i]), (j, delays[j]), lo, hi, floor);
            work += 1;
            closest = closest.min(d);
            let e = out.entry((i, j)).or_insert((tm, d));
            if d < e.1 {
                *e = (tm, d);
            }
        }
    }
    (out, closest, work)
}

/// Append the planned moves to the drones' tracks: each holds until its departure,
/// moves, then holds until the transition ends.
pub fn append(plan: &TransitionPlan, to: &[Vec3], tracks: &mut [Track]) {
    for (i, track) in tracks.iter_mut().enumerate() {
        let depart = plan.t0 + plan.delays[i];
        track.hold_until(depart);
        let (t_end, from) = track.end();
        debug_assert!((t_end - depart).abs() < 1e-9);
        if from != to[i] {
            track.push(Segment::Move {
                t0: t_end,
                duration: plan.move_s,
                from,
                to: to[i],
            });
        }
        track.hold_until(plan.t0 + plan.duration_s);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Limits {
        Limits::default()
    }

    /// Every drone's move stays within the speed and acceleration limits at every sample.
    #[test]
    fn synchronised_transition_stays_within_limits() {
        let from: Vec<Vec3> = (0..20)
            .map(|i| Vec3::new(3.0 * (i % 5) as f64, 3.0 * (i / 5) as f64, 5.0))
            .collect();
        // The grid, spread out, tilted and moved: straight paths that never cross.
        let to: Vec<Vec3> = from
            .iter()
            .map(|p| Vec3::new(40.0 + 1.5 * p.x, -10.0 + 1.5 * p.y, 20.0 + 0.5 * p.x))
            .collect();
        let lim = limits();
        let p = plan(&from, &to, 10.0, &lim, None).expect("plan");
        let mut tracks: Vec<Track> = from.iter().map(|&p| Track::at_rest(p)).collect();
        for t in &mut tracks {
            t.hold_until(10.0);
        }
        append(&p, &to, &mut tracks);
        let mut peak = [0.0f64; 3];
        for k in 0..=4000 {
            let t = 10.0 + p.duration_s * k as f64 / 4000.0;
            for tr in &tracks {
                let s = tr.eval(t);
                peak[0] = peak[0].max((s.v.x * s.v.x + s.v.y * s.v.y).sqrt());
                peak[1] = peak[1].max(s.v.z.abs());
                peak[2] = peak[2].max(s.a.norm());
            }
        }
        assert!(peak[0] <= lim.max_speed_xy_mps, "xy {peak:?}");
        assert!(peak[1] <= lim.max_speed_z_mps, "z {peak:?}");
        assert!(peak[2] <= lim.max_accel_mps2, "a {peak:?}");
        // The binding limit is nearly reached: the duration is the shortest one.
        let binding = [
            peak[0] / lim.max_speed_xy_mps,
            peak[1] / lim.max_speed_z_mps,
            peak[2] / lim.max_accel_mps2,
        ];
        let most = binding.iter().copied().fold(0.0, f64::max);
        assert!(most > 0.9, "slack: {binding:?} over {} s", p.duration_s);
        for (i, tr) in tracks.iter().enumerate() {
            assert_eq!(tr.eval(10.0 + p.duration_s).p, to[i]);
        }
    }

    /// Two drones swapping places head-on cross at the midpoint when synchronised; the
    /// staggered plan keeps the minimum distance that the straight one broke.
    #[test]
    fn staggering_repairs_a_crossing() {
        // Crossing paths: A goes +x, B goes +y, both through (10, 10, 20) at mid-time.
        let from = vec![Vec3::new(0.0, 10.0, 20.0), Vec3::new(10.0, 0.0, 20.0)];
        let to = vec![Vec3::new(20.0, 10.0, 20.0), Vec3::new(10.0, 20.0, 20.0)];
        let lim = limits();
        let p = plan(&from, &to, 0.0, &lim, None).expect("staggered plan");
        assert_eq!(p.staggered, 1, "{p:?}");
        let motion = Motion {
            from: &from,
            to: &to,
            t0: 0.0,
            move_s: p.move_s,
        };
        // Synchronised, they meet.
        let (_, sync) = motion.pair_min((0, 0.0), (1, 0.0), 0.0, p.move_s, 0.0);
        assert!(sync < 0.1, "{sync}");
        // Staggered, dense sampling never sees them closer than d_min.
        let mut closest = f64::INFINITY;
        for k in 0..=20_000 {
            let t = p.duration_s * k as f64 / 20_000.0;
            let d = (motion.at(0, p.delays[0], t) - motion.at(1, p.delays[1], t)).norm();
            closest = closest.min(d);
        }
        assert!(closest >= lim.min_distance_m, "{closest}");
        assert!(
            (closest - p.min_distance_m).abs() < 1e-3,
            "{closest} {}",
            p.min_distance_m
        );
    }

    /// A fixed duration below the limits' minimum is refused naming the drone and limit.
    #[test]
    fn too_short_fixed_duration_is_refused() {
        let from = vec![Vec3::new(0.0, 0.0, 10.0)];
        let to = vec![Vec3::new(100.0, 0.0, 10.0)];
        match plan(&from, &to, 0.0, &limits(), Some(5.0)) {
            Err(TransitionError::TooShort {
                drone: 0,
                needed_s,
                binding,
                ..
            }) => {
                assert!((needed_s - 18.75).abs() < 1e-9, "{needed_s}");
                assert_eq!(binding, "horizontal speed");
            }
            other => panic!("{other:?}"),
        }
    }

    /// A drone that stays on the other's path from start to end cannot be passed by
    /// timing: refused with the pair.
    #[test]
    fn unresolvable_conflict_is_refused_with_the_pair() {
        let from = vec![Vec3::new(0.0, 0.0, 10.0), Vec3::new(8.0, 0.0, 10.0)];
        let to = vec![Vec3::new(20.0, 0.0, 10.0), Vec3::new(12.0, 0.0, 10.0)];
        match plan(&from, &to, 0.0, &limits(), None) {
            Err(TransitionError::Conflict {
                a: 0,
                b: 1,
                distance_m,
                ..
            }) => {
                assert!(distance_m < 3.0)
            }
            other => panic!("{other:?}"),
        }
    }

    /// A move that would take more than a day within the limits is refused naming the
    /// binding limit's field and value, before any sampling.
    #[test]
    fn a_move_longer_than_a_day_is_refused_naming_the_limit() {
        let from = vec![Vec3::new(0.0, 0.0, 10.0)];
        let to = vec![Vec3::new(0.0, 0.0, 10_000.0)];
        let lim = Limits {
            max_speed_z_mps: 0.1,
            ..limits()
        };
        match plan(&from, &to, 0.0, &lim, None) {
            Err(e @ TransitionError::TooLong { field, .. }) => {
                assert_eq!(field, "max_speed_z_mps");
                let text = e.describe(|i| format!("Drone {}", i + 1));
                assert!(text.contains("limits.max_speed_z_mps = 0.1"), "{text}");
                assert!(text.contains("86400"), "{text}");
            }
            other => panic!("{other:?}"),
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(32))]

        /// Property "the planner's work is bounded": for any limits at the low end of
        /// their allowed ranges and any crossing moves of a few drones, `plan` returns
        /// (a plan or a refusal) after at most its stated budget of sample frames,
        /// candidate delays and refinements: per pass at most
        /// MAX_TRANSITION_SAMPLES / n frames, per conflicted drone and bump at most
        /// MAX_DELAY_CANDIDATES + 1 candidates of n pair searches each.
        #[test]
        fn planner_work_is_bounded_for_small_limits(
            d_min in 0.1f64..0.5,
            v_xy in 0.1f64..0.5,
            v_z in 0.1f64..0.5,
            a in 0.1f64..0.5,
            spread in 1.0f64..20.0,
        ) {
            let lim = Limits {
                min_distance_m: d_min,
                max_speed_xy_mps: v_xy,
                max_speed_z_mps: v_z,
                max_accel_mps2: a,
                ..limits()
            };
            proptest::prop_assert!(lim.validate().is_ok());
            // Four drones crossing through one point (conflicts to stagger).
            let from: Vec<Vec3> = (0..4)
                .map(|i| {
                    let ang = std::f64::consts::FRAC_PI_2 * i as f64;
                    Vec3::new(spread * ang.cos(), spread * ang.sin(), 10.0)
                })
                .collect();
            let to: Vec<Vec3> = from.iter().map(|p| Vec3::new(-p.x, -p.y, p.z + 1.0)).collect();
            let n = from.len() as u64;
            let passes = 2 * (MAX_TRANSITION_SAMPLES / n + 1);
            let bumps = 8 * n + 16;
            let budget = passes * (1 + n * n) + (n + bumps) * (MAX_DELAY_CANDIDATES + 1) * (1 + n);
            match plan(&from, &to, 0.0, &lim, None) {
                Ok(p) => proptest::prop_assert!(p.iterations <= budget, "{} > {budget}", p.iterations),
                Err(TransitionError::Conflict { .. })
                | Err(TransitionError::TooLong { .. })
                | Err(TransitionError::TooManySamples { .. }) => {}
                Err(other) => proptest::prop_assert!(false, "{other:?}"),
            }
        }
    }
}
