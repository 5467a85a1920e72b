//! The detour through expanded formations, for formations spaced below √2·d_min
//! (docs/design.md §9).
//!
//! A formation scaled by λ ≥ 1 about any centre c, every drone on its straight line
//! p_i(t) = a_i + (λ − 1) s(t) (a_i − c) with one shared profile s, keeps every pairwise
//! distance growing: p_i − p_j = (1 + (λ − 1) s(t)) (a_i − a_j). Shrinking it back is the
//! same motion reversed. And the optimal assignment (least Σ |a_i − b_σ(i)|²) between
//! two formations does not change when each is scaled (by its own λ > 0) and moved:
//! Σ |λ_A a_i − λ_B b_σ(i) + c|² differs from λ_A λ_B Σ |a_i − b_σ(i)|² by terms that
//! do not depend on σ. So the transition A → B flies as A → λ_A A → λ_B B → B: the
//! first and last phases cannot bring two drones closer than the formations
//! themselves, and the middle one is CAPT's synchronised straight lines between two
//! formations spaced ≥ √2·d_min with the assignment that is optimal for them, which
//! keeps d_min (Turpin, Michael, Kumar 2014, Theorem 2, applied pair by pair: a pair
//! that is 2-optimal — swapping its goals does not lower Σ d² — keeps d_min). The
//! planner swaps the goals of any pair of the middle phase that is not, which only
//! lowers Σ d², so the repair ends.

use super::Bounds;
use crate::Vec3;

/// Smallest distance between two of `points` (all of them, above the floor or not)
/// if one is below `radius`, else +∞.
pub(super) fn spacing(points: &[Vec3], radius: f64) -> f64 {
    let mut pairs = Vec::new();
    crate::spatial::pairs_within(points, radius, &mut pairs);
    pairs.iter().map(|p| p.2).fold(f64::INFINITY, f64::min)
}

/// `points` scaled by `lambda` (≥ 1) about the centre of their bounding box, moved so
/// that they stay within `bounds` (grown to hold the formation itself); when the
/// bounds cannot hold the formation scaled by `lambda` on some axis, the largest
/// factor they can hold is used. `None` when no scaling is needed or possible.
pub(super) fn scale(points: &[Vec3], lambda: f64, bounds: &Bounds) -> Option<Vec<Vec3>> {
    if points.is_empty() || lambda.is_nan() || lambda <= 1.0 {
        return None;
    }
    let (lo_p, hi_p) = points.iter().fold(
        (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    );
    let lo = bounds.lo.inf(&lo_p);
    let hi = bounds.hi.sup(&hi_p);
    let mut lambda = lambda;
    for k in 0..3 {
        let extent = hi_p[k] - lo_p[k];
        if extent > 0.0 {
            lambda = lambda.min((hi[k] - lo[k]) / extent);
        }
    }
    if lambda.is_nan() || lambda <= 1.0 + 1e-9 {
        return None;
    }
    let mut centre = Vec3::zeros();
    for k in 0..3 {
        let mid = 0.5 * (lo_p[k] + hi_p[k]);
        // c + λ (p − c) within [lo, hi] for the formation's extremes.
        let c_min = (lambda * hi_p[k] - hi[k]) / (lambda - 1.0);
        let c_max = (lambda * lo_p[k] - lo[k]) / (lambda - 1.0);
        centre[k] = if c_min <= c_max {
            mid.clamp(c_min, c_max)
        } else {
            mid
        };
    }
    let scaled = points
        .iter()
        .map(|p| {
            let q = centre + (p - centre) * lambda;
            // Rounding must not carry a point past the bounds.
            q.sup(&lo).inf(&hi)
        })
        .collect();
    Some(scaled)
}

/// Whether swapping the goals of drones i and j (moving from `from` to `to`) lowers
/// Σ |from − to|²: the change is −2 (a_i − a_j)·(b_j − b_i), so a pair for which
/// (a_i − a_j)·(b_j − b_i) > 0 is not 2-optimal. The test is unchanged when either
/// formation is scaled or moved.
pub(super) fn swap_lowers_cost(from: &[Vec3], to: &[Vec3], i: usize, j: usize) -> bool {
    let gain = (from[i] - from[j]).dot(&(to[j] - to[i]));
    let scale = (from[i] - from[j]).norm() * (to[j] - to[i]).norm();
    gain > 1e-12 * scale.max(1e-300)
}
