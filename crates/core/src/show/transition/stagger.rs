//! Staggered departures by prioritised planning: the drones in conflict, in a given
//! order, each take the smallest delay that keeps the minimum distance from every drone
//! already placed (docs/design.md §9).

use std::collections::VecDeque;

use super::motion::{Keep, segment_distance};
use super::{MAX_DELAY_CANDIDATES, Phase, TIME_QUANTUM_S};
use crate::Vec3;

/// Delays of one staggering attempt.
#[derive(Debug, Clone)]
pub(super) struct Staggered {
    /// Departure delay of each drone, s.
    pub delays: Vec<f64>,
    /// Whether every drone found a delay without a clash (the attempt did not run out
    /// of candidates or budget). A complete attempt is still scanned again before use.
    pub complete: bool,
    /// Candidate delays tried and pair refinements done.
    pub work: u64,
}

/// The delay step for delays up to `max_delay`: [`TIME_QUANTUM_S`], or a coarser
/// multiple of it when that would mean more than [`MAX_DELAY_CANDIDATES`] candidates.
pub(super) fn delay_step(max_delay: f64) -> f64 {
    super::quantise_up(max_delay / MAX_DELAY_CANDIDATES as f64).max(TIME_QUANTUM_S)
}

/// Stagger `phase` (whose delays are all zero): the drones of `order` are placed one
/// by one, each with the smallest delay — a multiple of [`delay_step`], at most
/// `max_delay` — that keeps [`Keep::limit`] from every placed drone whose path comes
/// within that limit of its own; drones not in `order` keep δ = 0 and count as placed.
/// A drone no delay can place goes before the drone that blocks it at δ = 0 (which is
/// taken out and placed again after it), a bounded number of times; past that it takes
/// the delay whose clash is mildest and the attempt is incomplete. The attempt stops,
/// incomplete, once it has spent `budget` pair refinements.
pub(super) fn stagger(
    phase: &Phase,
    order: &[usize],
    max_delay: f64,
    keep: Keep,
    budget: u64,
) -> Staggered {
    let n = phase.from.len();
    let mut delays = vec![0.0f64; n];
    let mut placed = vec![true; n];
    for &i in order {
        placed[i] = false;
    }
    let step = delay_step(max_delay);
    let max_steps = (max_delay / step + 1e-9).floor().max(0.0) as usize;
    let pad = Vec3::repeat(keep.d_min);
    let boxes: Vec<(Vec3, Vec3)> = (0..n)
        .map(|i| {
            let (a, b) = (phase.from[i], phase.to[i]);
            (a.inf(&b) - pad, a.sup(&b) + pad)
        })
        .collect();
    let overlap = |i: usize, j: usize| {
        let (a, b) = (&boxes[i], &boxes[j]);
        (0..3).all(|k| a.0[k] <= b.1[k] && b.0[k] <= a.1[k])
    };
    let mut work = 0u64;
    let mut complete = true;
    let mut queue: VecDeque<usize> = order.iter().copied().collect();
    let mut bumps_left = 8 * order.len() + 16;
    while let Some(i) = queue.pop_front() {
        if work > budget {
            complete = false;
            break;
        }
        // Only drones whose paths (as sets of points) come within the limit can clash.
        let others: Vec<usize> = (0..n)
            .filter(|&j| {
                j != i
                    && placed[j]
                    && overlap(i, j)
                    && segment_distance(phase.from[i], phase.to[i], phase.from[j], phase.to[j])
                        < keep.limit(phase, i, j)
            })
            .collect();
        // The filter looks at every drone: counted as an evaluation per 16 of them.
        work += (n / 16 + others.len()) as u64;
        // The closest clash at a delay: (other drone, distance).
        let clash_at = |delay: f64, work: &mut u64| {
            let mut clash: Option<(usize, f64)> = None;
            for &j in &others {
                let lo = phase.t0 + delay.min(delays[j]);
                let hi = phase.t0 + delay.max(delays[j]) + phase.move_s;
                let limit = keep.limit(phase, i, j);
                let hit = phase.pair_clash(
                    (i, delay),
                    (j, delays[j]),
                    lo,
                    hi,
                    keep.floor,
                    limit,
                    keep.d_min,
                    work,
                );
                if let Some(d) = hit
                    && clash.is_none_or(|c| d < c.1)
                {
                    clash = Some((j, d));
                }
            }
            clash
        };
        let first = clash_at(0.0, &mut work);
        let mut mildest = first.map(|c| (0.0, c.1));
        let mut chosen = first.is_none().then_some(0.0);
        for m in 1..=max_steps {
            if chosen.is_some() || work > budget {
                break;
            }
            let delay = step * m as f64;
            match clash_at(delay, &mut work) {
                None => chosen = Some(delay),
                Some((_, d)) => {
                    if mildest.is_none_or(|w| d > w.1) {
                        mildest = Some((delay, d));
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
            Some((j, _)) if bumps_left > 0 && !order.is_empty() => {
                // i goes before its blocker: j waits in the queue, i tries again first.
                bumps_left -= 1;
                placed[j] = false;
                delays[j] = 0.0;
                queue.push_front(j);
                queue.push_front(i);
            }
            _ => {
                complete = false;
                delays[i] = mildest.map_or(0.0, |m| m.0);
                placed[i] = true;
            }
        }
    }
    Staggered {
        delays,
        complete,
        work,
    }
}
