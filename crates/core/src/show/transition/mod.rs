//! Transitions between formations: within the show's limits (less the design margin),
//! the shortest plan that keeps the minimum distance, found among three kinds
//! (docs/design.md §9, docs/shows.md).
//!
//! Drone i flies straight lines on the quintic smoothstep s(τ), τ = (t − t0 − δ_i)/T,
//! so it leaves at rest and arrives at rest. Its peak horizontal speed is
//! 1.875 |d_xy|/T, its peak vertical speed 1.875 |d_z|/T and its peak acceleration
//! 5.774 |d|/T² (d = B_i − A_i), so the shortest T within the limits is
//!
//! ```text
//! T_i = max(1.875 |d_xy| / v_xy, 1.875 |d_z| / v_z, √(5.774 |d| / a_max))
//! ```
//!
//! with v_z the up limit when the drone climbs, every limit taken `design_margin`
//! below the check's ([`Limits::for_design`]). The plans, by kind:
//!
//! 1. **Synchronised**: every drone A_i → B_i in one move of T = max_i T_i (rounded up
//!    to [`TIME_QUANTUM_S`]). With the least-Σd² assignment and formations spaced
//!    ≥ √2·d_min this keeps d_min (CAPT, Turpin, Michael, Kumar 2014). A pair that
//!    comes too close and whose goals, swapped, lower Σd² (the assignment was not
//!    2-optimal for it) swaps them first.
//! 2. **Staggered**: the drones of the pairs still too close leave late, placed one by
//!    one by prioritised planning (`stagger.rs`), each with the smallest delay that
//!    keeps d_min from those placed; several orders are tried (drone order, longest
//!    move first, shortest first, reverse), and the shortest plan is kept.
//! 3. **Detoured**: A → λ_A·A → λ_B·B → B, each formation scaled about its centre just
//!    enough to be spaced √2·d_min (`expand.rs`). Guaranteed to keep d_min when both
//!    formations keep it, the scaled ones fit within the bounds and the assignment is
//!    the optimal one (swaps allowed); where that fails, the middle phase's remaining
//!    pairs are staggered.
//!
//! Of the plans that keep d_min the shortest wins (ties in the order above). When none
//! does, the plan whose closest pair is farthest apart is returned with its close
//! pairs, and the show's check reports them: a transition is never left unplanned.

mod expand;
pub mod layers;
mod motion;
mod stagger;
#[cfg(test)]
mod tests;

use crate::Vec3;
use crate::show::check::Limits;
use crate::show::track::{QUINTIC_PEAK_ACC, QUINTIC_PEAK_VEL, Segment, Track};
use motion::{Keep, Scan, Scratch, scan};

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
/// Pairwise distance evaluations one staggering attempt may spend before it gives up
/// (10⁷, about a tenth of a second here): a bound on the work, counted, never timed.
/// Staggering that needs more is beaten by the detour in every case measured.
pub const STAGGER_BUDGET: u64 = 10_000_000;
/// Rounds of goal swaps that repair pairs the assignment left not 2-optimal.
const MAX_REPAIR_ROUNDS: usize = 32;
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
            TransitionError::TooManySamples { .. } => self.to_string(),
        }
    }
}

/// What a transition needed to keep the minimum distance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanKind {
    /// Every drone on its straight line, all leaving together.
    Synchronised,
    /// Straight lines, some drones leaving late.
    Staggered,
    /// Through expanded formations (paths that leave the straight line).
    Detoured,
}

impl PlanKind {
    /// The word the reports use.
    pub fn as_str(self) -> &'static str {
        match self {
            PlanKind::Synchronised => "synchronised",
            PlanKind::Staggered => "staggered",
            PlanKind::Detoured => "detoured",
        }
    }
}

/// One phase of a transition: every drone flies `from[i]` → `to[i]` in `move_s`,
/// leaving at `t0 + delays[i]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Phase {
    /// Start of the phase, s.
    pub t0: f64,
    /// Duration of every drone's move T, s.
    pub move_s: f64,
    /// Where each drone starts, m.
    pub from: Vec<Vec3>,
    /// Where each drone ends, m.
    pub to: Vec<Vec3>,
    /// Departure delay δ_i of each drone, s (all 0 when synchronised).
    pub delays: Vec<f64>,
}

impl Phase {
    fn synchronised(t0: f64, move_s: f64, from: Vec<Vec3>, to: Vec<Vec3>) -> Self {
        let delays = vec![0.0; from.len()];
        Self {
            t0,
            move_s,
            from,
            to,
            delays,
        }
    }

    /// From the phase's start until its last drone arrives, s.
    pub fn span_s(&self) -> f64 {
        self.delays.iter().copied().fold(0.0f64, f64::max) + self.move_s
    }
}

/// Two drones closer than the minimum distance in a planned transition.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ClosePair {
    /// First drone (index), a < b.
    pub a: usize,
    /// Second drone (index).
    pub b: usize,
    /// Time of their closest approach, s.
    pub t_s: f64,
    /// Their closest approach, m.
    pub distance_m: f64,
}

/// A planned transition: its phases, flown one after the other.
#[derive(Debug, Clone, PartialEq)]
pub struct TransitionPlan {
    /// Start of the transition, s.
    pub t0: f64,
    /// The phases (one for synchronised and staggered plans, up to three detoured).
    pub phases: Vec<Phase>,
    /// From the start until the transition ends, s (the last arrival, or the fixed
    /// duration).
    pub duration_s: f64,
    /// What the plan needed.
    pub kind: PlanKind,
    /// Drones whose departure was delayed (in any phase).
    pub staggered: usize,
    /// Duration of the synchronised straight-line plan within the same limits, s (the
    /// fixed duration when the storyboard fixes one).
    pub straight_s: f64,
    /// Closest approach of two drones above the minimum navigation altitude during the
    /// transition, m (+∞ when no pair is within the search radius).
    pub min_distance_m: f64,
    /// Pairs closer than the minimum distance (empty unless no plan keeps it), closest
    /// first, at most [`MAX_CLOSE_PAIRS`].
    pub close_pairs: Vec<ClosePair>,
    /// Pairs closer than the minimum distance, all of them.
    pub close_pair_count: usize,
    /// `goal[i]`: the index into the planner's `to` where drone i ends (the identity
    /// unless goals were swapped).
    pub goal: Vec<usize>,
    /// Work done: sample frames of the conflict searches, candidate delays tried and
    /// pair refinements (bounded, and counted so tests bound it without a clock).
    pub iterations: u64,
}

impl TransitionPlan {
    /// Time the plan takes beyond the synchronised straight-line plan, s.
    pub fn extra_s(&self) -> f64 {
        (self.duration_s - self.straight_s).max(0.0)
    }
}

/// Close pairs a plan lists (the count says how many there were).
pub const MAX_CLOSE_PAIRS: usize = 100;

/// The box the detour's expanded formations must stay in (grown to hold the formations
/// themselves), m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lowest corner.
    pub lo: Vec3,
    /// Highest corner.
    pub hi: Vec3,
}

impl Bounds {
    /// Everywhere between the minimum navigation altitude and the maximum altitude.
    pub fn of_limits(limits: &Limits) -> Self {
        Self {
            lo: Vec3::new(
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
                limits.min_nav_altitude_m,
            ),
            hi: Vec3::new(f64::INFINITY, f64::INFINITY, limits.max_altitude_m),
        }
    }
}

/// Whether straight paths `from[i]` → `to[i]` keep clear of the site's obstacles.
pub type PathsClear<'a> = &'a dyn Fn(&[Vec3], &[Vec3]) -> bool;

/// How a transition may be planned.
#[derive(Clone, Copy)]
pub struct Options<'a> {
    /// A duration the storyboard fixes, s (None: the shortest).
    pub fixed_s: Option<f64>,
    /// Whether the planner may swap two drones' goals (an optimal assignment: yes; a
    /// manual one: no).
    pub may_swap: bool,
    /// Where the detour's expanded formations may go.
    pub bounds: Bounds,
    /// Whether a phase's straight paths keep clear of obstacles (a detour that does not
    /// is not used).
    pub clear: PathsClear<'a>,
}

impl Options<'static> {
    /// The shortest duration, swaps allowed, bounds of the limits, no obstacles.
    pub fn new(limits: &Limits) -> Self {
        Self {
            fixed_s: None,
            may_swap: true,
            bounds: Bounds::of_limits(limits),
            clear: &|_, _| true,
        }
    }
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

/// The longest minimum move duration of drones `from[i]` → `to[i]` within `limits`:
/// (duration, drone, binding limit).
fn longest_move(from: &[Vec3], to: &[Vec3], limits: &Limits) -> (f64, usize, &'static str) {
    let mut worst = (0.0f64, 0usize, "none");
    for i in 0..from.len() {
        let (t, binding) = min_move_duration(to[i] - from[i], limits);
        if t > worst.0 {
            worst = (t, i, binding);
        }
    }
    worst
}

/// A plan under consideration.
struct Candidate {
    kind: PlanKind,
    phases: Vec<Phase>,
    goal: Vec<usize>,
    /// Conflicts of every phase, closest first.
    conflicts: Vec<ClosePair>,
    closest: f64,
}

impl Candidate {
    fn duration(&self, t0: f64) -> f64 {
        self.phases.last().map_or(0.0, |p| p.t0 + p.span_s() - t0)
    }

    fn clean(&self) -> bool {
        self.conflicts.is_empty()
    }
}

/// The planner's state for one transition.
struct Planner<'a> {
    design: Limits,
    keep: Keep,
    opts: Options<'a>,
    scratch: Scratch,
    work: u64,
    n: usize,
}

impl Planner<'_> {
    /// Scan a phase over its whole span.
    fn scan(&mut self, phase: &Phase) -> Scan {
        let s = scan(phase, phase.span_s(), self.keep, &mut self.scratch);
        self.work += s.work;
        s
    }

    /// Whether a phase's conflict search fits the sample budget.
    fn affordable(&self, phase: &Phase, span: f64) -> bool {
        let samples = (span / phase.sample_step(self.keep.d_min)).ceil() + 1.0;
        samples.is_finite() && samples * self.n as f64 <= MAX_TRANSITION_SAMPLES as f64
    }

    /// The shortest synchronised move from `from[i]` to `to[i]` within the design limits.
    fn move_s(&self, from: &[Vec3], to: &[Vec3]) -> f64 {
        quantise_up(longest_move(from, to, &self.design).0).max(TIME_QUANTUM_S)
    }

    /// Swap the goals of close pairs that are not 2-optimal (`goal` follows), until none
    /// is left or a round swaps nothing; the phase's final scan.
    fn repair(&mut self, phase: &mut Phase, goal: &mut [usize]) -> Scan {
        let mut s = self.scan(phase);
        if !self.opts.may_swap {
            return s;
        }
        let mut touched = vec![false; self.n];
        for _ in 0..MAX_REPAIR_ROUNDS {
            touched.fill(false);
            let mut swapped = false;
            for c in &s.conflicts {
                let (a, b) = (c.a, c.b);
                if !touched[a]
                    && !touched[b]
                    && expand::swap_lowers_cost(&phase.from, &phase.to, a, b)
                {
                    phase.to.swap(a, b);
                    goal.swap(a, b);
                    touched[a] = true;
                    touched[b] = true;
                    swapped = true;
                }
            }
            if !swapped {
                break;
            }
            s = self.scan(phase);
        }
        s
    }

    /// The orders staggering tries for the drones of `conflicts`.
    fn orders(phase: &Phase, conflicts: &[ClosePair]) -> Vec<Vec<usize>> {
        let mut drones: Vec<usize> = conflicts.iter().flat_map(|c| [c.a, c.b]).collect();
        drones.sort_unstable();
        drones.dedup();
        let len = |i: usize| (phase.to[i] - phase.from[i]).norm();
        let mut longest = drones.clone();
        longest.sort_by(|&a, &b| len(b).total_cmp(&len(a)).then(a.cmp(&b)));
        let mut shortest = drones.clone();
        shortest.sort_by(|&a, &b| len(a).total_cmp(&len(b)).then(a.cmp(&b)));
        let reverse: Vec<usize> = drones.iter().rev().copied().collect();
        vec![drones, longest, shortest, reverse]
    }

    /// The shortest staggering of `phase` (all delays zero, with `conflicts`) whose
    /// delays stay within `max_delay` and which scans clean; else, when `fallback`, the
    /// first attempt as it is, with its conflicts.
    fn stagger(
        &mut self,
        phase: &Phase,
        conflicts: &[ClosePair],
        max_delay: f64,
        fallback: bool,
    ) -> Option<(Phase, Scan)> {
        if max_delay < TIME_QUANTUM_S {
            return None;
        }
        let mut best: Option<(Phase, Scan)> = None;
        let mut first: Option<Phase> = None;
        for order in Self::orders(phase, conflicts) {
            let st = stagger::stagger(phase, &order, max_delay, self.keep, STAGGER_BUDGET);
            self.work += st.work;
            let mut p = phase.clone();
            p.delays = st.delays;
            if !st.complete {
                if first.is_none() {
                    first = Some(p);
                }
                continue;
            }
            if best.as_ref().is_some_and(|b| b.0.span_s() <= p.span_s()) {
                continue;
            }
            let s = self.scan(&p);
            if s.conflicts.is_empty() {
                let shortest = p.span_s() <= phase.move_s + stagger::delay_step(max_delay) + 1e-9;
                best = Some((p, s));
                if shortest {
                    break;
                }
            } else if first.is_none() {
                first = Some(p);
            }
        }
        if best.is_some() || !fallback {
            return best;
        }
        let p = first?;
        let s = self.scan(&p);
        Some((p, s))
    }

    /// The detour A → λ_A·A → λ_B·B → B, or None when neither formation needs
    /// spreading, a phase would cross an obstacle or exceed the sample budget.
    fn detour(&mut self, t0: f64, from: &[Vec3], to: &[Vec3], goal: &[usize]) -> Option<Candidate> {
        let d_min = self.keep.d_min;
        let wanted = std::f64::consts::SQRT_2 * d_min;
        let factor = |points: &[Vec3]| {
            let s = expand::spacing(points, wanted);
            if s >= wanted {
                1.0
            } else {
                // Just past √2·d_min, and at most 4 (points almost on each other are
                // not a formation the check passes anyway).
                (wanted / s.max(wanted / 4.0)) * (1.0 + 1e-6)
            }
        };
        let bounds = self.opts.bounds;
        let spread_a = expand::scale(from, factor(from), &bounds);
        let spread_b = expand::scale(to, factor(to), &bounds);
        if spread_a.is_none() && spread_b.is_none() {
            return None;
        }
        let a1: Vec<Vec3> = spread_a.unwrap_or_else(|| from.to_vec());
        // Scaled goal formation, by point index of `to`.
        let b1: Vec<Vec3> = spread_b.unwrap_or_else(|| to.to_vec());
        let mut goal = goal.to_vec();
        let mut phases = Vec::new();
        let mut t = t0;
        if a1.as_slice() != from {
            let p = Phase::synchronised(t, self.move_s(from, &a1), from.to_vec(), a1.clone());
            t += p.span_s();
            phases.push(p);
        }
        let mid_to: Vec<Vec3> = goal.iter().map(|&g| b1[g]).collect();
        let mut mid = Phase::synchronised(t, self.move_s(&a1, &mid_to), a1, mid_to);
        let mut conflicts = Vec::new();
        let mut closest = f64::INFINITY;
        for p in &phases {
            if !(self.opts.clear)(&p.from, &p.to) || !self.affordable(p, p.move_s) {
                return None;
            }
            let s = self.scan(p);
            closest = closest.min(s.closest);
            conflicts.extend(s.conflicts);
        }
        if !self.affordable(&mid, (1.0 + MAX_DELAY_MOVES) * mid.move_s) {
            return None;
        }
        let mut s = self.repair(&mut mid, &mut goal);
        if !s.conflicts.is_empty()
            && let Some((p, st)) = self.stagger(
                &mid,
                &s.conflicts.clone(),
                MAX_DELAY_MOVES * mid.move_s,
                true,
            )
            && st.conflicts.len() <= s.conflicts.len()
        {
            mid = p;
            s = st;
        }
        if !(self.opts.clear)(&mid.from, &mid.to) {
            return None;
        }
        closest = closest.min(s.closest);
        conflicts.extend(s.conflicts);
        t = mid.t0 + mid.span_s();
        let last_from = mid.to.clone();
        phases.push(mid);
        let last_to: Vec<Vec3> = goal.iter().map(|&g| to[g]).collect();
        if last_from != last_to {
            let p = Phase::synchronised(t, self.move_s(&last_from, &last_to), last_from, last_to);
            if !(self.opts.clear)(&p.from, &p.to) || !self.affordable(&p, p.move_s) {
                return None;
            }
            let s = self.scan(&p);
            closest = closest.min(s.closest);
            conflicts.extend(s.conflicts);
            phases.push(p);
        }
        sort_pairs(&mut conflicts);
        Some(Candidate {
            kind: PlanKind::Detoured,
            phases,
            goal,
            conflicts,
            closest,
        })
    }
}

fn sort_pairs(pairs: &mut [ClosePair]) {
    pairs.sort_by(|x, y| {
        x.distance_m
            .total_cmp(&y.distance_m)
            .then((x.a, x.b).cmp(&(y.a, y.b)))
    });
}

/// Plan the transition of drones from `from[i]` to `to[i]` starting at `t0` within
/// `limits` (less their design margin): the shortest of the synchronised, staggered and
/// detoured plans that keeps `limits.min_distance_m`, or the best of them with its
/// close pairs when none does (module docs). Errors only for what no plan can change:
/// a fixed duration too short for the limits, a move longer than [`MAX_MOVE_S`], a
/// search beyond [`MAX_TRANSITION_SAMPLES`].
pub fn plan(
    from: &[Vec3],
    to: &[Vec3],
    t0: f64,
    limits: &Limits,
    opts: Options<'_>,
) -> Result<TransitionPlan, TransitionError> {
    debug_assert_eq!(from.len(), to.len());
    let n = from.len();
    let design = limits.for_design();
    let (needed, worst, binding) = longest_move(from, to, &design);
    if let Some(f) = opts.fixed_s {
        // A fixed duration is refused only when it breaks the check's own limits.
        let (raw, drone, binding) = longest_move(from, to, limits);
        if f + 1e-9 < raw {
            return Err(TransitionError::TooShort {
                drone,
                needed_s: raw,
                fixed_s: f,
                distance_m: (to[drone] - from[drone]).norm(),
                binding,
            });
        }
    }
    let shortest_s = quantise_up(needed).max(TIME_QUANTUM_S);
    if shortest_s > MAX_MOVE_S && opts.fixed_s.is_none_or(|f| f > MAX_MOVE_S) {
        let d = to[worst] - from[worst];
        let (field, value) = match binding {
            "horizontal speed" => ("max_speed_xy_mps", limits.max_speed_xy_mps),
            "vertical speed" if d.z > 0.0 && limits.max_speed_z_up_mps.is_some() => {
                ("max_speed_z_up_mps", limits.max_speed_z_up())
            }
            "vertical speed" => ("max_speed_z_mps", limits.max_speed_z_mps),
            _ => ("max_accel_mps2", limits.max_accel_mps2),
        };
        return Err(TransitionError::TooLong {
            drone: worst,
            needed_s: shortest_s,
            distance_m: d.norm(),
            field,
            value,
        });
    }
    let move_s = opts.fixed_s.unwrap_or(shortest_s);
    let keep = Keep {
        d_min: limits.min_distance_m,
        floor: limits.min_nav_altitude_m,
    };
    let mut planner = Planner {
        design,
        keep,
        opts,
        scratch: Scratch::default(),
        work: 0,
        n,
    };
    let mut straight = Phase::synchronised(t0, move_s, from.to_vec(), to.to_vec());
    // The longest search is the staggered one over (1 + MAX_DELAY_MOVES) moves: refuse
    // before sampling when it would exceed the budget.
    let longest = (1.0 + MAX_DELAY_MOVES) * move_s.max(shortest_s);
    if !planner.affordable(&straight, longest) {
        let h = straight.sample_step(keep.d_min);
        let samples = (longest / h).ceil() + 1.0;
        return Err(TransitionError::TooManySamples {
            min_distance_m: keep.d_min,
            peak_speed_mps: straight.peak_speed(),
            step_s: h,
            samples: samples.min(u64::MAX as f64) as u64,
            drones: n,
            span_s: longest,
        });
    }
    let mut goal: Vec<usize> = (0..n).collect();
    let s = planner.repair(&mut straight, &mut goal);
    let mut candidates = vec![Candidate {
        kind: PlanKind::Synchronised,
        phases: vec![straight.clone()],
        goal: goal.clone(),
        conflicts: s.conflicts.clone(),
        closest: s.closest,
    }];
    if !s.conflicts.is_empty() {
        let to_now: Vec<Vec3> = goal.iter().map(|&g| to[g]).collect();
        let detour = planner.detour(t0, from, to, &goal);
        // Whatever is planned must end within a fixed duration.
        let room = opts.fixed_s.map_or(f64::INFINITY, |f| f - shortest_s);
        // Staggering can only win by ending before the clean detour does.
        let beat = detour
            .as_ref()
            .filter(|d| d.clean())
            .map_or(f64::INFINITY, |d| {
                d.duration(t0) - shortest_s - TIME_QUANTUM_S
            });
        // With a fixed duration the straight move above was stretched to it; the
        // staggered plans fly the shortest move and hold at the end.
        let base = Phase::synchronised(t0, shortest_s, from.to_vec(), to_now);
        let base_scan = if move_s != shortest_s {
            planner.scan(&base)
        } else {
            s.clone()
        };
        let stagger_room = (MAX_DELAY_MOVES * shortest_s).min(room);
        let staggered = |p: Phase, st: Scan| Candidate {
            kind: PlanKind::Staggered,
            phases: vec![p],
            goal: goal.clone(),
            conflicts: st.conflicts,
            closest: st.closest,
        };
        if base_scan.conflicts.is_empty() {
            candidates.push(Candidate {
                kind: PlanKind::Synchronised,
                phases: vec![base.clone()],
                goal: goal.clone(),
                conflicts: Vec::new(),
                closest: base_scan.closest,
            });
        } else if let Some((p, st)) =
            planner.stagger(&base, &base_scan.conflicts, stagger_room.min(beat), false)
        {
            candidates.push(staggered(p, st));
        }
        candidates.extend(detour);
        if !candidates.iter().any(Candidate::clean)
            && !base_scan.conflicts.is_empty()
            && let Some((p, st)) = planner.stagger(&base, &base_scan.conflicts, stagger_room, true)
        {
            // Best effort: no plan keeps d_min; the staggering as it came out.
            candidates.push(staggered(p, st));
        }
    }
    let fixed_ok = |c: &Candidate| opts.fixed_s.is_none_or(|f| c.duration(t0) <= f + 1e-9);
    let chosen = candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| c.clean() && fixed_ok(c))
        .min_by(|(i, a), (j, b)| a.duration(t0).total_cmp(&b.duration(t0)).then(i.cmp(j)))
        .map(|(i, _)| i)
        .unwrap_or_else(|| {
            // None keeps d_min: the one whose closest pair is farthest apart, then the
            // one with the fewest close pairs.
            candidates
                .iter()
                .enumerate()
                .filter(|(_, c)| fixed_ok(c))
                .max_by(|(i, a), (j, b)| {
                    let da = a.conflicts.first().map_or(f64::INFINITY, |c| c.distance_m);
                    let db = b.conflicts.first().map_or(f64::INFINITY, |c| c.distance_m);
                    da.total_cmp(&db)
                        .then(b.conflicts.len().cmp(&a.conflicts.len()))
                        .then(j.cmp(i))
                })
                .map_or(0, |(i, _)| i)
        });
    let c = candidates.swap_remove(chosen);
    let duration_s = opts.fixed_s.unwrap_or_else(|| c.duration(t0));
    let staggered = (0..n)
        .filter(|&i| c.phases.iter().any(|p| p.delays[i] > 0.0))
        .count();
    let close_pair_count = c.conflicts.len();
    let mut close_pairs = c.conflicts;
    close_pairs.truncate(MAX_CLOSE_PAIRS);
    let kind = if c.kind == PlanKind::Synchronised && staggered > 0 {
        PlanKind::Staggered
    } else {
        c.kind
    };
    Ok(TransitionPlan {
        t0,
        phases: c.phases,
        duration_s,
        kind,
        staggered,
        straight_s: move_s,
        min_distance_m: c.closest,
        close_pairs,
        close_pair_count,
        goal: c.goal,
        iterations: planner.work,
    })
}

/// Append the planned phases to the drones' tracks: in each phase a drone holds until
/// its departure, moves, then holds until the phase ends; then it holds until the
/// transition ends.
pub fn append(plan: &TransitionPlan, tracks: &mut [Track]) {
    for phase in &plan.phases {
        let end = phase.t0 + phase.span_s();
        for (i, track) in tracks.iter_mut().enumerate() {
            let depart = phase.t0 + phase.delays[i];
            track.hold_until(depart);
            let (t_end, from) = track.end();
            debug_assert!((t_end - depart).abs() < 1e-9);
            debug_assert!((from - phase.from[i]).norm() < 1e-9);
            if from != phase.to[i] {
                track.push(Segment::Move {
                    t0: t_end,
                    duration: phase.move_s,
                    from,
                    to: phase.to[i],
                });
            }
            track.hold_until(end);
        }
    }
    for track in tracks.iter_mut() {
        track.hold_until(plan.t0 + plan.duration_s);
    }
}
