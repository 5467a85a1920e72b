//! Drone → formation-point matching for a show transition.
//!
//! Minimises the sum of SQUARED distances Σ_i |A_i − B_σ(i)|² over permutations σ. Squared
//! costs matter: with synchronised straight-line paths, a matching that minimises Σ|·|² gives
//! paths that do not cross and keep the formations' spacing (Turpin, Michael, Kumar, "CAPT",
//! IJRR 2014); a plain-distance optimum does not.
//!
//! Methods by size N (timings: CPU seconds on the shared 2-vCPU machine, release build):
//!
//! - N ≤ [`EXACT_MAX`] = 500: exact, by the Hungarian (Kuhn–Munkres) solver of the
//!   `pathfinding` crate. It needs `Ord` weights, so costs are quantised to integer mm²
//!   (|error| < 1 mm² per pair, so the result is within 2·N mm² of the true optimum), and
//!   computed on the fly: nothing of size N² is stored. `lower_bound_m2` = quantised optimum
//!   − N mm². Measured 0.25 s at N = 500, 2 s at 1000, 13 s at 2000, 100 s at 4000 (N³).
//! - N > [`EXACT_MAX`]: our forward auction (Bertsekas) with ε-scaling, on a normalised copy
//!   of the problem with the same optimal matchings (`Normalised`). Bids are exact (best and
//!   second-best over ALL targets) but cost ~O(log N): a k-d tree over the targets carries, per
//!   node, the minimum price and a "tilt" bound that follows the slope of equilibrium prices
//!   (`PriceTree::bound`), and each drone keeps a short candidate list that is provably
//!   still its best while the prices beyond it have not caught up (`Bidders`). Phases stop
//!   once N·ε ≤ [`AUCTION_REL_GAP`]·(cost − N·ε), which ε-complementary slackness turns into
//!   cost ≤ (1 + 10⁻⁶) × optimal (or optimal + N·1 mm² when the optimum is ~0, e.g. a formation
//!   onto itself). Then `lower_bound_m2` is computed independently, by weak duality from the
//!   final prices over all N² pairs: Σ_i min_j (c_ij + p_j) − Σ_j p_j, less a rounding margin.
//!   Measured at N = 10 000: 0.7–2 s per assignment (ground grid → sphere, sphere → grid,
//!   ring → text, sphere → rotated sphere, random clouds), 2.8 s for ground grid → vertical
//!   text, 5.9 s for the worst case tried (a vertical ring → text in the perpendicular vertical
//!   plane). Perpendicular formations are degenerate: a coordinate that only one of them
//!   spans does not change the cost, so many matchings are equally good and the auction bids
//!   longer. Proven cost / lower bound ≤ 1 + 6·10⁻⁷ in every case measured. At N = 1000–4000
//!   it found the exact solver's optimum to the mm² while running 40–170× faster.
//!
//! Every result is compared with the identity matching ([`manual`]) and the cheaper one is
//! returned, so `optimal` is never worse than flying drone n to point n.
//!
//! Deterministic: the same inputs give the same permutation bit for bit. The auction is
//! sequential (Gauss–Seidel); only the final lower bound runs in parallel, on the threads of
//! the [`Workers`] the caller hands in (none of its own), over chunks whose results are
//! combined in index order, so nothing depends on thread count or timing. Ties are broken by
//! the smaller index; no hash maps.
//!
//! The exact solver is in `hungarian`, the auction in `auction`; this module holds the shared
//! types, the entry points that pick one, and the cost functions both use.

use crate::Vec3;
use crate::workers::Workers;

mod auction;
mod hungarian;

use auction::{AuctionTuning, auction};
use hungarian::{exact, quantised_sums_fit};

/// Why an assignment could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AssignError {
    /// The two formations have different numbers of points.
    #[error("cannot match {from} drones to {to} formation points: the counts must be equal")]
    SizeMismatch {
        /// Number of drones (start points).
        from: usize,
        /// Number of formation (target) points.
        to: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("{side} point {index} has a non-finite coordinate")]
    NonFinite {
        /// Index of the offending point in its slice.
        index: usize,
        /// `"from"` or `"to"`.
        side: &'static str,
    },
    /// A coordinate is farther from the show origin than [`MAX_COORD_M`].
    #[error(
        "{side} point {index} has a coordinate of {value_m} m, beyond the ±{limit_m} m the matcher accepts"
    )]
    OutOfRange {
        /// Index of the offending point in its slice.
        index: usize,
        /// `"from"` or `"to"`.
        side: &'static str,
        /// The offending coordinate, metres.
        value_m: f64,
        /// The allowed magnitude, metres ([`MAX_COORD_M`]).
        limit_m: f64,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, AssignError>;

/// Which algorithm produced an [`Assignment`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Exact optimum (Hungarian algorithm on mm²-quantised costs); also the label of [`manual`]'s
    /// identity matching, whose `lower_bound_m2` is then only 0.
    Exact,
    /// ε-scaled auction: within a proven factor of the optimum, see `lower_bound_m2`.
    Auction,
}

/// A matching of drones to formation points.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// `target_of[i]` = index of the point drone i flies to (a permutation).
    pub target_of: Vec<usize>,
    /// Σ |from_i − to_(`target_of[i]`)|², m².
    pub cost_m2: f64,
    /// A proven lower bound of the optimal Σ, m² (equal to cost for Exact, up to the quantisation).
    pub lower_bound_m2: f64,
    /// The algorithm that produced `target_of`.
    pub method: Method,
}

impl Assignment {
    /// cost / lower bound: a proven upper bound of the factor by which this matching exceeds
    /// the optimum (1.0 when both are 0; infinite when only the bound is 0).
    pub fn factor_of_optimal(&self) -> f64 {
        if self.cost_m2 <= self.lower_bound_m2 {
            1.0
        } else {
            self.cost_m2 / self.lower_bound_m2.max(0.0)
        }
    }
}

/// Size up to which `optimal` uses the exact solver.
///
/// Chosen by measurement (CPU s, 2-vCPU machine): the Hungarian solver takes 0.25 s at
/// N = 500 and grows as N³ (2 s at 1000), while the auction is within 10⁻⁶ of optimal and
/// takes 0.02 s at 500 and 0.05 s at 1000.
pub const EXACT_MAX: usize = 500;

/// Largest accepted coordinate magnitude, metres (10 km): far beyond any show area, and it
/// keeps quantised costs (≤ 3·(2·10⁴ m)² = 1.2·10⁹ m² = 1.2·10¹⁵ mm²) and their sums over
/// N ≤ [`EXACT_MAX`] drones far inside i64.
pub const MAX_COORD_M: f64 = 10_000.0;

/// Relative optimality gap at which the auction stops: cost ≤ (1 + gap) × optimal, or
/// optimal + N·ε_min where that is larger (ε_min: 1 mm², or 10⁻¹² of the largest squared
/// distance when that is larger).
pub const AUCTION_REL_GAP: f64 = 1e-6;

/// Matches drones `from` to formation points `to`, minimising Σ|from_i − to_σ(i)|².
///
/// Exact up to [`EXACT_MAX`] drones, auction beyond (see the module doc); the auction's
/// lower bound runs on `workers` (the same bits on any). Never worse than [`manual`].
pub fn optimal(from: &[Vec3], to: &[Vec3], workers: Workers<'_>) -> Result<Assignment> {
    let method = if from.len() <= EXACT_MAX {
        Method::Exact
    } else {
        Method::Auction
    };
    solve_with(from, to, method, workers)
}

/// Like [`optimal`] but with the algorithm forced. `Method::Exact` is O(N³): 2 s at N = 1000,
/// 100 s at N = 4000 on the 2-core machine. Where its quantised sums could overflow i64
/// (N × largest squared distance ≥ 2.3·10¹² m², e.g. 10 000 drones 15 km apart) it uses the
/// auction instead. Never worse than [`manual`].
pub fn solve_with(
    from: &[Vec3],
    to: &[Vec3],
    method: Method,
    workers: Workers<'_>,
) -> Result<Assignment> {
    solve_tuned(from, to, method, AuctionTuning::default(), workers)
}

fn solve_tuned(
    from: &[Vec3],
    to: &[Vec3],
    method: Method,
    tuning: AuctionTuning,
    workers: Workers<'_>,
) -> Result<Assignment> {
    let (a, b) = validate(from, to)?;
    let n = a.len();
    let identity = manual_unchecked(&a, &b);
    if n <= 1 {
        return Ok(identity);
    }
    let solved = match method {
        Method::Exact if quantised_sums_fit(&a, &b) => exact(&a, &b),
        Method::Exact | Method::Auction => auction(&a, &b, tuning, workers).assignment,
    };
    Ok(no_worse_than(solved, identity))
}

/// The cheaper of a solver's result and the identity. The exact optimum never costs more than
/// the identity (up to quantisation); an approximate one can. The solver's lower bound stays
/// valid: it bounds the optimum, whichever matching is returned.
fn no_worse_than(solved: Assignment, identity: Assignment) -> Assignment {
    if identity.cost_m2 < solved.cost_m2 {
        // Keeps the solver's method: its guarantee holds all the more for a cheaper matching.
        Assignment {
            lower_bound_m2: solved.lower_bound_m2.min(identity.cost_m2),
            method: solved.method,
            ..identity
        }
    } else {
        solved
    }
}

/// The identity matching: drone n flies to point n (a show tool's "manual" transition).
pub fn manual(from: &[Vec3], to: &[Vec3]) -> Result<Assignment> {
    let (a, b) = validate(from, to)?;
    Ok(manual_unchecked(&a, &b))
}

/// Σ_i |from_i − to_`target_of[i]`|², m². `target_of` must index into `to`; pairs beyond the
/// shorter of `from` and `target_of` are ignored, and an out-of-range target counts as +∞.
pub fn cost_m2(from: &[Vec3], to: &[Vec3], target_of: &[usize]) -> f64 {
    from.iter()
        .zip(target_of)
        .map(|(f, &j)| match to.get(j) {
            Some(t) => sq_dist(&arr(f), &arr(t)),
            None => f64::INFINITY,
        })
        .sum()
}

type P3 = [f64; 3];

fn arr(v: &Vec3) -> P3 {
    [v.x, v.y, v.z]
}

/// The one cost function every part of this module uses, so that bounds and costs agree to the
/// bit. Written without fused multiply-adds (house rule: identical results on every target).
#[inline(always)]
fn sq_dist(a: &P3, b: &P3) -> f64 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    let dz = a[2] - b[2];
    dx * dx + dy * dy + dz * dz
}

fn validate(from: &[Vec3], to: &[Vec3]) -> Result<(Vec<P3>, Vec<P3>)> {
    if from.len() != to.len() {
        return Err(AssignError::SizeMismatch {
            from: from.len(),
            to: to.len(),
        });
    }
    let check = |pts: &[Vec3], side: &'static str| -> Result<Vec<P3>> {
        pts.iter()
            .enumerate()
            .map(|(index, p)| {
                let c = arr(p);
                if c.iter().any(|v| !v.is_finite()) {
                    return Err(AssignError::NonFinite { index, side });
                }
                if let Some(&value_m) = c.iter().find(|v| v.abs() > MAX_COORD_M) {
                    return Err(AssignError::OutOfRange {
                        index,
                        side,
                        value_m,
                        limit_m: MAX_COORD_M,
                    });
                }
                Ok(c)
            })
            .collect()
    };
    Ok((check(from, "from")?, check(to, "to")?))
}

fn manual_unchecked(a: &[P3], b: &[P3]) -> Assignment {
    let cost: f64 = a.iter().zip(b).map(|(p, q)| sq_dist(p, q)).sum();
    Assignment {
        target_of: (0..a.len()).collect(),
        cost_m2: cost,
        // Only a trivial bound: the identity is not known to be optimal. For N ≤ 1 it is.
        lower_bound_m2: if a.len() <= 1 { cost } else { 0.0 },
        method: Method::Exact,
    }
}

fn cost_m2_unchecked(a: &[P3], b: &[P3], target_of: &[usize]) -> f64 {
    a.iter()
        .zip(target_of)
        .map(|(p, &j)| sq_dist(p, &b[j]))
        .sum()
}

fn bounding_box<'a>(pts: impl Iterator<Item = &'a P3>) -> (P3, P3) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in pts {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    //! Contract: `optimal` is a permutation of minimal Σ|·|² (exact: equal to brute force up to
    //! quantisation; auction: within its stated bound of the exact optimum), never worse than
    //! the identity, deterministic, and refuses bad input with the matching error.
    use super::hungarian::UNITS_PER_M2;
    use super::*;
    use crate::workers::test_pool;

    /// The project's small seeded generator, with the draws these tests need.
    pub(super) struct SplitMix(crate::rng::SplitMix64);

    impl SplitMix {
        pub(super) fn new(seed: u64) -> Self {
            Self(crate::rng::SplitMix64(seed))
        }

        pub(super) fn next_u64(&mut self) -> u64 {
            self.0.next_u64()
        }

        /// Uniform in [lo, hi).
        pub(super) fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.0.uniform()
        }

        pub(super) fn cloud(&mut self, n: usize, half: f64, z0: f64) -> Vec<Vec3> {
            (0..n)
                .map(|_| {
                    Vec3::new(
                        self.uniform(-half, half),
                        self.uniform(-half, half),
                        z0 + self.uniform(0.0, 2.0 * half),
                    )
                })
                .collect()
        }
    }

    pub(super) fn ground_grid(n: usize, spacing: f64) -> Vec<Vec3> {
        let side = (n as f64).sqrt().ceil() as usize;
        (0..n)
            .map(|k| {
                Vec3::new(
                    (k % side) as f64 * spacing,
                    (k / side) as f64 * spacing,
                    0.0,
                )
            })
            .collect()
    }

    pub(super) fn sphere(n: usize, radius: f64, centre: Vec3) -> Vec<Vec3> {
        // Fibonacci sphere: near-uniform spacing.
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        (0..n)
            .map(|k| {
                let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let t = golden * k as f64;
                centre + radius * Vec3::new(r * t.cos(), r * t.sin(), z)
            })
            .collect()
    }

    pub(super) fn is_permutation(p: &[usize]) -> bool {
        let mut seen = vec![false; p.len()];
        p.iter()
            .all(|&j| j < p.len() && !std::mem::replace(&mut seen[j], true))
    }

    pub(super) fn brute_force_min(from: &[Vec3], to: &[Vec3]) -> f64 {
        fn rec(k: usize, perm: &mut Vec<usize>, from: &[Vec3], to: &[Vec3], best: &mut f64) {
            if k == perm.len() {
                *best = best.min(cost_m2(from, to, perm));
                return;
            }
            for s in k..perm.len() {
                perm.swap(k, s);
                rec(k + 1, perm, from, to, best);
                perm.swap(k, s);
            }
        }
        let mut perm: Vec<usize> = (0..from.len()).collect();
        let mut best = f64::INFINITY;
        rec(0, &mut perm, from, to, &mut best);
        best
    }

    /// Never worse than the identity, on either path; on a formation onto itself the identity
    /// (cost 0) comes back.
    #[test]
    fn never_worse_than_identity() {
        let mut rng = SplitMix::new(9);
        for &n in &[5usize, 50, 1500] {
            let from = rng.cloud(n, 25.0, 0.0);
            let to: Vec<Vec3> = from.iter().map(|p| p + Vec3::new(0.01, 0.0, 0.0)).collect();
            for method in [Method::Exact, Method::Auction] {
                let got = solve_with(&from, &to, method, Workers::Here).unwrap();
                let id = manual(&from, &to).unwrap();
                assert!(got.cost_m2 <= id.cost_m2, "n {n} {method:?}");
                assert!(got.lower_bound_m2 <= got.cost_m2);
            }
            let same = optimal(&from, &from, Workers::Here).unwrap();
            assert_eq!(same.cost_m2, 0.0);
        }
    }

    /// The fallback itself: a solver result worse than the identity is replaced by it. Forced
    /// with an auction stopped after its first, roughest phase (nearly a greedy matching) on
    /// small random sets, where that is now and then worse than the identity (7 of 400 here).
    #[test]
    fn fallback_returns_identity_when_cheaper() {
        let rough = AuctionTuning {
            rel_gap: 1e6,
            ..AuctionTuning::default()
        };
        let mut rng = SplitMix::new(17);
        let mut replaced = 0;
        for trial in 0..400 {
            let n = 3 + trial % 6;
            let from = rng.cloud(n, 10.0, 0.0);
            let to = rng.cloud(n, 10.0, 0.0);
            let (a, b) = validate(&from, &to).unwrap();
            let raw = auction(&a, &b, rough, Workers::Here).assignment;
            let id = manual(&from, &to).unwrap();
            let got = solve_tuned(&from, &to, Method::Auction, rough, Workers::Here).unwrap();
            assert!(got.cost_m2 <= id.cost_m2);
            assert!(got.cost_m2 <= raw.cost_m2);
            if raw.cost_m2 > id.cost_m2 {
                replaced += 1;
                assert_eq!(got.target_of, id.target_of);
                assert_eq!(got.method, Method::Auction);
                assert_eq!(got.lower_bound_m2, raw.lower_bound_m2.min(id.cost_m2));
            }
        }
        assert!(replaced > 0, "no rough result was worse than the identity");
    }

    /// Determinism: two calls give identical results, bit for bit, on both paths, on the
    /// calling thread and on pools of 2 and 3 threads.
    #[test]
    fn deterministic() {
        let mut rng = SplitMix::new(13);
        let from = rng.cloud(1200, 40.0, 0.0);
        let to = rng.cloud(1200, 40.0, 20.0);
        for method in [Method::Exact, Method::Auction] {
            let x = solve_with(&from[..700], &to[..700], method, Workers::Here).unwrap();
            let y = solve_with(
                &from[..700],
                &to[..700],
                method,
                Workers::Pool(test_pool(2)),
            )
            .unwrap();
            assert_eq!(x, y);
            assert_eq!(x.cost_m2.to_bits(), y.cost_m2.to_bits());
        }
        let here = optimal(&from, &to, Workers::Here).unwrap();
        let pooled = optimal(&from, &to, Workers::Pool(test_pool(3))).unwrap();
        assert_eq!(here, pooled);
        assert_eq!(
            here.lower_bound_m2.to_bits(),
            pooled.lower_bound_m2.to_bits()
        );
    }

    fn coarse_points(max: usize) -> impl Strategy<Value = Vec<Vec3>> {
        // Coordinates on a 0.5 m lattice: duplicates and exact ties are common.
        proptest::collection::vec((-8i32..8, -8i32..8, 0i32..6), max).prop_map(|v| {
            v.into_iter()
                .map(|(x, y, z)| Vec3::new(x as f64, y as f64, z as f64) * 0.5)
                .collect()
        })
    }

    use proptest::prelude::{Strategy, prop_assert, prop_assert_eq};

    proptest::proptest! {
        /// Property: on small sets with duplicate points and ties, both methods return a
        /// permutation whose cost is the brute-force optimum (within the quantisation, resp.
        /// N·ε), never above the identity, with lower bound ≤ optimum.
        #[test]
        fn both_methods_optimal_on_tied_sets(
            (from, to) in (0usize..7).prop_flat_map(|n| (coarse_points(n), coarse_points(n)))
        ) {
            let n = from.len();
            let best = brute_force_min(&from, &to);
            let id = manual(&from, &to).unwrap();
            for method in [Method::Exact, Method::Auction] {
                let got = solve_with(&from, &to, method, Workers::Here).unwrap();
                prop_assert!(is_permutation(&got.target_of));
                prop_assert!(got.cost_m2 <= best + 2.0 * n as f64 / UNITS_PER_M2 + 1e-9);
                prop_assert!(got.cost_m2 <= id.cost_m2);
                prop_assert!(got.lower_bound_m2 <= best + 1e-9);
                prop_assert_eq!(&got, &solve_with(&from, &to, method, Workers::Here).unwrap());
            }
        }
    }

    /// Degenerate inputs terminate with a valid permutation: all points equal, one set a
    /// single point repeated, and formations at the edge of the accepted range.
    #[test]
    fn degenerate_inputs() {
        let n = 700;
        let same = vec![Vec3::new(1.0, 2.0, 3.0); n];
        let mut rng = SplitMix::new(23);
        let spread = rng.cloud(n, 30.0, 0.0);
        let far: Vec<Vec3> = spread
            .iter()
            .map(|p| p * 0.01 + Vec3::repeat(0.99 * MAX_COORD_M))
            .collect();
        let near_origin: Vec<Vec3> = spread
            .iter()
            .map(|p| -p * 0.01 - Vec3::repeat(0.99 * MAX_COORD_M))
            .collect();
        for (from, to) in [
            (&same, &same),
            (&same, &spread),
            (&spread, &same),
            (&far, &near_origin),
        ] {
            for method in [Method::Exact, Method::Auction] {
                let got = solve_with(&from[..400], &to[..400], method, Workers::Here).unwrap();
                assert!(is_permutation(&got.target_of));
                assert!(got.lower_bound_m2 <= got.cost_m2);
            }
            let got = optimal(from, to, Workers::Here).unwrap();
            assert!(is_permutation(&got.target_of));
            assert!(
                got.factor_of_optimal() <= 1.0 + 2.0 * AUCTION_REL_GAP,
                "{}",
                got.factor_of_optimal()
            );
        }
    }

    /// Bad input is refused with the variant naming the side and index.
    #[test]
    fn refuses_bad_input() {
        let p = vec![Vec3::zeros(); 3];
        assert_eq!(
            optimal(&p, &p[..2], Workers::Here),
            Err(AssignError::SizeMismatch { from: 3, to: 2 })
        );
        let mut bad = p.clone();
        bad[1].y = f64::NAN;
        assert_eq!(
            optimal(&bad, &p, Workers::Here),
            Err(AssignError::NonFinite {
                index: 1,
                side: "from"
            })
        );
        bad[1].y = f64::INFINITY;
        assert_eq!(
            manual(&p, &bad),
            Err(AssignError::NonFinite {
                index: 1,
                side: "to"
            })
        );
        bad[1].y = 2.0 * MAX_COORD_M;
        assert!(matches!(
            optimal(&p, &bad, Workers::Here),
            Err(AssignError::OutOfRange {
                index: 1,
                side: "to",
                ..
            })
        ));
        let empty = optimal(&[], &[], Workers::Here).unwrap();
        assert!(empty.target_of.is_empty());
        assert_eq!(cost_m2(&p, &p, &[0, 1, 7]), f64::INFINITY);
    }
}
