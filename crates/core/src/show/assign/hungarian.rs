//! Exact matching for N ≤ [`EXACT_MAX`](super::EXACT_MAX): the Hungarian (Kuhn–Munkres)
//! solver of the `pathfinding` crate on costs quantised to integer mm², computed on demand
//! (nothing of size N² is stored).

use super::{Assignment, Method, P3, bounding_box, cost_m2_unchecked, sq_dist};
use pathfinding::kuhn_munkres::{Weights, kuhn_munkres_min};

/// Quantisation of the exact solver: integer units per m² (1 unit = 1 mm²).
pub(super) const UNITS_PER_M2: f64 = 1e6;

/// Quantised squared distance: round(c·10⁶) mm². With |coord| ≤ 10 km, c ≤ 1.2·10⁹ m², whose
/// f64 product with 10⁶ is exact to 0.25 mm², so |q·10⁻⁶ − c| < 10⁻⁶ m² for every pair.
fn quantise(c: f64) -> i64 {
    (c * UNITS_PER_M2).round() as i64
}

/// Whether N × the largest possible quantised cost stays below i64::MAX / 4, so that the
/// Hungarian labels (each within ±max cost) and their sums cannot overflow.
pub(super) fn quantised_sums_fit(a: &[P3], b: &[P3]) -> bool {
    let (lo, hi) = bounding_box(a.iter().chain(b));
    let diag2 = sq_dist(&lo, &hi);
    (a.len() as f64) * diag2 * UNITS_PER_M2 < (i64::MAX / 4) as f64
}

/// Costs computed on demand (no N² matrix), negated by a flag as `Weights::neg` requires.
struct QuantisedCosts<'a> {
    from: &'a [P3],
    to: &'a [P3],
    negated: bool,
}

impl Weights<i64> for QuantisedCosts<'_> {
    fn rows(&self) -> usize {
        self.from.len()
    }

    fn columns(&self) -> usize {
        self.to.len()
    }

    fn at(&self, row: usize, col: usize) -> i64 {
        let q = quantise(sq_dist(&self.from[row], &self.to[col]));
        if self.negated { -q } else { q }
    }

    fn neg(&self) -> Self {
        Self {
            negated: !self.negated,
            ..*self
        }
    }
}

pub(super) fn exact(a: &[P3], b: &[P3]) -> Assignment {
    let costs = QuantisedCosts {
        from: a,
        to: b,
        negated: false,
    };
    // Square, finite, overflow-free (quantised_sums_fit): none of kuhn_munkres's panics apply.
    let (total_units, target_of) = kuhn_munkres_min(&costs);
    let cost = cost_m2_unchecked(a, b, &target_of);
    let n = a.len() as f64;
    Assignment {
        target_of,
        cost_m2: cost,
        // Every σ has true cost ≥ Q(σ)·10⁻⁶ − N·10⁻⁶ ≥ Q*·10⁻⁶ − N·10⁻⁶.
        lower_bound_m2: (total_units as f64 / UNITS_PER_M2 - n / UNITS_PER_M2)
            .max(0.0)
            .min(cost),
        method: Method::Exact,
    }
}

#[cfg(test)]
mod tests {
    //! Contract: the exact matching is a permutation whose cost equals the brute-force
    //! minimum up to the quantisation.
    use super::*;
    use crate::show::assign::tests::{SplitMix, brute_force_min, is_permutation};
    use crate::show::assign::{cost_m2, optimal};
    use crate::workers::Workers;

    /// Property: for N ≤ 7 the exact matching's cost equals the brute-force minimum over all
    /// N! permutations, up to the quantisation (2·N mm²), and its lower bound is below it.
    #[test]
    fn exact_matches_brute_force_for_small_n() {
        let mut rng = SplitMix::new(7);
        for trial in 0..300 {
            let n = 1 + trial % 7;
            let from = rng.cloud(n, 20.0, 0.0);
            let to = rng.cloud(n, 20.0, 10.0);
            let got = optimal(&from, &to, Workers::Here).unwrap();
            assert!(is_permutation(&got.target_of));
            assert_eq!(got.method, Method::Exact);
            let best = brute_force_min(&from, &to);
            let tol = 2.0 * n as f64 / UNITS_PER_M2;
            assert!(
                got.cost_m2 <= best + tol,
                "trial {trial}: {} > {best}",
                got.cost_m2
            );
            assert!(got.lower_bound_m2 <= best + 1e-9, "trial {trial}");
            assert!((got.cost_m2 - cost_m2(&from, &to, &got.target_of)).abs() < 1e-9);
        }
    }
}
