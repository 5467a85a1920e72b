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
//! sequential (Gauss–Seidel); only the final lower bound runs on threads, over chunks whose
//! results are combined in index order, so nothing depends on thread count or timing. Ties are
//! broken by the smaller index; no hash maps.

use crate::Vec3;
use pathfinding::kuhn_munkres::{Weights, kuhn_munkres_min};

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

/// Quantisation of the exact solver: integer units per m² (1 unit = 1 mm²).
const UNITS_PER_M2: f64 = 1e6;

/// Smallest auction ε, m²: where costs are ~0 (a formation onto itself) the relative gap
/// cannot be met; then the absolute gap is N·1 mm², like the exact solver's quantisation.
/// (The auction also keeps ε ≥ 10⁻¹² of the largest squared distance, so that a raise never
/// vanishes in the rounding of a price.)
const EPS_FLOOR_M2: f64 = 1e-6;

// Auction tuning, each measured at N = 10 000 on four show transitions (`auction_timings`):
/// ε divisor between auction phases (8: same on average, 40 % slower on grid → text).
const EPS_SCALE: f64 = 4.0;

/// Auction candidate-list length (2 to 16 within ±20 %; 4 best on average).
const LIST_LEN: usize = 4;

/// Bids between two refreshes of the k-d tree's tilt bounds, × N (every N/4: no better).
const RETILT_EVERY_N: f64 = 1.0;

/// Whether an auction phase keeps the previous phase's ε-happy pairs (measured 5–20 % slower:
/// the checks cost about what the saved bids would).
const KEEP_PAIRS: bool = false;

/// Matches drones `from` to formation points `to`, minimising Σ|from_i − to_σ(i)|².
///
/// Exact up to [`EXACT_MAX`] drones, auction beyond (see the module doc). Never worse than
/// [`manual`].
pub fn optimal(from: &[Vec3], to: &[Vec3]) -> Result<Assignment> {
    let method = if from.len() <= EXACT_MAX {
        Method::Exact
    } else {
        Method::Auction
    };
    solve_with(from, to, method)
}

/// Like [`optimal`] but with the algorithm forced. `Method::Exact` is O(N³): 2 s at N = 1000,
/// 100 s at N = 4000 on the 2-core machine. Where its quantised sums could overflow i64
/// (N × largest squared distance ≥ 2.3·10¹² m², e.g. 10 000 drones 15 km apart) it uses the
/// auction instead. Never worse than [`manual`].
pub fn solve_with(from: &[Vec3], to: &[Vec3], method: Method) -> Result<Assignment> {
    solve_tuned(from, to, method, AuctionTuning::default())
}

fn solve_tuned(
    from: &[Vec3],
    to: &[Vec3],
    method: Method,
    tuning: AuctionTuning,
) -> Result<Assignment> {
    let (a, b) = validate(from, to)?;
    let n = a.len();
    let identity = manual_unchecked(&a, &b);
    if n <= 1 {
        return Ok(identity);
    }
    let solved = match method {
        Method::Exact if quantised_sums_fit(&a, &b) => exact(&a, &b),
        Method::Exact | Method::Auction => auction(&a, &b, tuning).assignment,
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

// ---------------------------------------------------------------------------------------------
// Exact: Hungarian algorithm of `pathfinding` on integer mm² costs.

/// Quantised squared distance: round(c·10⁶) mm². With |coord| ≤ 10 km, c ≤ 1.2·10⁹ m², whose
/// f64 product with 10⁶ is exact to 0.25 mm², so |q·10⁻⁶ − c| < 10⁻⁶ m² for every pair.
fn quantise(c: f64) -> i64 {
    (c * UNITS_PER_M2).round() as i64
}

/// Whether N × the largest possible quantised cost stays below i64::MAX / 4, so that the
/// Hungarian labels (each within ±max cost) and their sums cannot overflow.
fn quantised_sums_fit(a: &[P3], b: &[P3]) -> bool {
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

fn exact(a: &[P3], b: &[P3]) -> Assignment {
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

// ---------------------------------------------------------------------------------------------
// Auction with ε-scaling and k-d-tree bids.

const NONE: usize = usize::MAX;

/// Result of the auction with its diagnostics.
#[derive(Debug, Clone)]
// The diagnostics are read by the tests and the timing test only.
#[cfg_attr(not(test), allow(dead_code))]
pub(crate) struct AuctionOutcome {
    pub(crate) assignment: Assignment,
    /// Final ε, m²: cost ≤ optimal + N·ε by ε-complementary slackness.
    pub(crate) eps_m2: f64,
    /// Bids made over all phases.
    pub(crate) bids: u64,
    /// k-d-tree searches (bids whose candidate list could not answer, and phase-start checks).
    pub(crate) searches: u64,
    /// ε-scaling phases run.
    pub(crate) phases: u32,
}

/// Tuning of the auction; the defaults are what `optimal` uses.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AuctionTuning {
    /// Stop once cost ≤ (1 + rel_gap) × optimal is proven by ε-CS.
    pub(crate) rel_gap: f64,
    /// ε divisor between phases.
    pub(crate) eps_scale: f64,
    /// Bids between two [`PriceTree::retilt`]s, as a multiple of N.
    pub(crate) retilt_every_n: f64,
    /// Keep ε-happy pairs at a phase start instead of restarting from an empty matching.
    pub(crate) keep_pairs: bool,
}

impl Default for AuctionTuning {
    fn default() -> Self {
        AuctionTuning {
            rel_gap: AUCTION_REL_GAP,
            eps_scale: EPS_SCALE,
            retilt_every_n: RETILT_EVERY_N,
            keep_pairs: KEEP_PAIRS,
        }
    }
}

/// Forward auction (minimisation form: drone i's net cost of point j is c_ij + p_j) with
/// ε-scaling; stops when N·ε ≤ `rel_gap`·(cost − N·ε) or ε reaches [`EPS_FLOOR_M2`].
///
/// It runs on a normalised copy of the problem (see [`Normalised`]) whose optimal matchings are
/// the same, and converts ε and the prices back at the end.
pub(crate) fn auction(a: &[P3], b: &[P3], tuning: AuctionTuning) -> AuctionOutcome {
    let n = a.len();
    if n == 0 {
        return AuctionOutcome {
            assignment: manual_unchecked(a, b),
            eps_m2: 0.0,
            bids: 0,
            searches: 0,
            phases: 0,
        };
    }
    let norm = Normalised::new(a, b);
    let (wa, wb) = (&norm.from, &norm.to);
    let mut tree = PriceTree::new(wb);
    let mut bidders = Bidders::new(n);
    let (lo, hi) = bounding_box(wa.iter().chain(wb));
    let c_max = sq_dist(&lo, &hi);
    // Working-unit costs are s × true costs (+ row and column terms), so ε scales by s too.
    // The relative floor keeps every raise far above the ulp of prices (which stay within a
    // few c_max), so a bid always raises its price and the auction cannot cycle.
    let eps_floor = (EPS_FLOOR_M2 * norm.scale).max(1e-12 * c_max);
    let mut eps = (c_max / tuning.eps_scale).max(eps_floor);
    let mut target_of = vec![NONE; n];
    let mut owner = vec![NONE; n];
    let mut queue = std::collections::VecDeque::with_capacity(n);
    let mut bids = 0u64;
    let mut phases = 0u32;
    let retilt_every = ((n as f64 * tuning.retilt_every_n) as u64).max(64);
    let mut since_retilt = 0u64;
    loop {
        phases += 1;
        queue.clear();
        if phases == 1 || !tuning.keep_pairs {
            target_of.fill(NONE);
            owner.fill(NONE);
            queue.extend(0..n);
        } else {
            // Keep the pairs that are already ε-happy for the new ε (their prices only rise
            // through bids that reassign them, so they stay ε-happy); the rest bid again.
            for i in 0..n {
                let j = target_of[i];
                let (best, _) = bidders.best_two(i, &wa[i], &tree);
                if tree.net_cost(&wa[i], j) > best.v + eps {
                    target_of[i] = NONE;
                    owner[j] = NONE;
                    queue.push_back(i);
                }
            }
        }
        while let Some(i) = queue.pop_front() {
            if since_retilt >= retilt_every {
                tree.retilt(wa, &owner);
                since_retilt = 0;
            }
            let (best, v2) = bidders.best_two(i, &wa[i], &tree);
            // Raise the price until the second-best point is as good (+ε): the largest raise
            // that keeps i ε-happy with j1. With a single point there is no second best.
            let raise = if v2.is_finite() {
                v2 - best.v + eps
            } else {
                eps
            };
            let j = best.j;
            tree.raise_price(best.slot, raise);
            let previous = owner[j];
            if previous != NONE {
                target_of[previous] = NONE;
                queue.push_back(previous);
            }
            owner[j] = i;
            target_of[i] = j;
            bids += 1;
            since_retilt += 1;
        }
        tree.retilt(wa, &owner);
        since_retilt = 0;
        let cost = cost_m2_unchecked(a, b, &target_of);
        let slack = n as f64 * eps / norm.scale;
        if eps <= eps_floor || slack <= tuning.rel_gap * (cost - slack) {
            break;
        }
        eps = (eps / tuning.eps_scale).max(eps_floor);
    }
    let prices = norm.true_prices(&tree.prices());
    let cost = cost_m2_unchecked(a, b, &target_of);
    let lower = dual_lower_bound(a, b, &prices).min(cost);
    AuctionOutcome {
        assignment: Assignment {
            target_of,
            cost_m2: cost,
            lower_bound_m2: lower.max(0.0),
            method: Method::Auction,
        },
        eps_m2: eps / norm.scale,
        bids,
        searches: bidders.searches,
        phases,
    }
}

/// Candidate lists: each drone keeps its [`LIST_LEN`] best targets from its last exact k-d-tree
/// search, and θ_i, the net cost of the next one. Forward-auction prices never decrease, so
/// every target outside the list still costs ≥ θ_i; while the list's second best is < θ_i
/// the list's best two ARE the global best two (same tie-break), and a bid scans only the
/// list. Otherwise the list is rebuilt by a search. Bids stay exact.
struct Bidders {
    /// LIST_LEN slots per drone.
    lists: Vec<usize>,
    len: Vec<usize>,
    /// θ_i, working m²; −∞ forces a search on the first bid.
    theta: Vec<f64>,
    stack: Vec<(usize, f64)>,
    found: Best,
    searches: u64,
}

impl Bidders {
    fn new(n: usize) -> Self {
        Bidders {
            lists: vec![0; n * LIST_LEN],
            len: vec![0; n],
            theta: vec![f64::NEG_INFINITY; n],
            stack: Vec::with_capacity(128),
            found: Best::new(LIST_LEN + 1),
            searches: 0,
        }
    }

    /// Drone i's exact best target and second-best net cost (∞ if there is none).
    fn best_two(&mut self, i: usize, q: &P3, tree: &PriceTree) -> (Candidate, f64) {
        let list = &self.lists[i * LIST_LEN..i * LIST_LEN + self.len[i]];
        let mut best = Candidate::NONE;
        let mut second = Candidate::NONE;
        for &slot in list {
            let c = tree.candidate(q, slot);
            if c.better_than(&best) {
                second = best;
                best = c;
            } else if c.better_than(&second) {
                second = c;
            }
        }
        if best.j != NONE && second.v < self.theta[i] {
            return (best, second.v);
        }
        self.searches += 1;
        tree.best_k(q, &mut self.stack, &mut self.found);
        let found = self.found.as_slice();
        let kept = found.len().min(LIST_LEN);
        for (k, c) in found[..kept].iter().enumerate() {
            self.lists[i * LIST_LEN + k] = c.slot;
        }
        self.len[i] = kept;
        self.theta[i] = found.get(LIST_LEN).map_or(f64::INFINITY, |c| c.v);
        // A tree search is exact: use it as is (a tie at θ would otherwise search again).
        let v2 = found.get(1).map_or(f64::INFINITY, |c| c.v);
        (found[0], v2)
    }
}

/// The problem moved to a frame where the auction's prices stay small.
///
/// Σ_i |A_i − B_σ(i)|² = Σ|A|² + Σ|B|² − 2 Σ_i A_i·B_σ(i), so the optimal σ maximises
/// Σ_i A_i·B_σ(i), which is unchanged by translating either set and by scaling A by s > 0.
/// With Â_i = s (A_i − Ā) and B̃_j = B_j − B̄ (centroids at 0, equal RMS radii), the working
/// costs are c'_ij = |Â_i − B̃_j|² = s·c_ij + f_i + g_j with g_j = (1 − s)|B̃_j|² − 2τ·B̃_j,
/// τ = s(B̄ − Ā). Without this, a formation far from the other needs prices that tilt with
/// position (p_j ≈ 2 d·B_j for an offset d), which the k-d tree's box bound cannot see.
struct Normalised {
    from: Vec<P3>,
    to: Vec<P3>,
    /// s, dimensionless.
    scale: f64,
    /// τ, metres.
    tau: P3,
}

impl Normalised {
    fn new(a: &[P3], b: &[P3]) -> Self {
        let mean = |pts: &[P3]| {
            let n = pts.len().max(1) as f64;
            let mut m = [0.0; 3];
            for p in pts {
                for k in 0..3 {
                    m[k] += p[k];
                }
            }
            m.map(|v| v / n)
        };
        let rms = |pts: &[P3], c: &P3| {
            (pts.iter().map(|p| sq_dist(p, c)).sum::<f64>() / pts.len().max(1) as f64).sqrt()
        };
        let (ma, mb) = (mean(a), mean(b));
        let (ra, rb) = (rms(a, &ma), rms(b, &mb));
        // Degenerate spreads (all points equal) keep s = 1; any s > 0 is correct.
        let scale = if ra > 0.0 && rb > 0.0 {
            (rb / ra).clamp(1e-3, 1e3)
        } else {
            1.0
        };
        let sub = |p: &P3, c: &P3| [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
        Normalised {
            from: a.iter().map(|p| sub(p, &ma).map(|v| v * scale)).collect(),
            to: b.iter().map(|p| sub(p, &mb)).collect(),
            scale,
            tau: [0, 1, 2].map(|k| scale * (mb[k] - ma[k])),
        }
    }

    /// Prices for the true costs c_ij from working prices p'_j: c_ij + (p'_j + g_j)/s =
    /// (c'_ij + p'_j − f_i)/s, so for each drone the ranking of points is unchanged and the
    /// weak-duality bound applies to them as to any prices.
    fn true_prices(&self, working: &[f64]) -> Vec<f64> {
        let s = self.scale;
        working
            .iter()
            .zip(&self.to)
            .map(|(&p, q)| (p + (1.0 - s) * dot(q, q) - 2.0 * dot(&self.tau, q)) / s)
            .collect()
    }
}

fn dot(a: &P3, b: &P3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Weak duality: for ANY prices p, every permutation σ has
/// Σ_i c_iσ(i) = Σ_i (c_iσ(i) + p_σ(i)) − Σ_j p_j ≥ Σ_i min_j (c_ij + p_j) − Σ_j p_j.
/// Brute force over all N² pairs (independent of the k-d tree; 0.1–0.2 s at N = 10 000 on
/// 2 cores), on threads over chunks of rows whose minima are summed in row order, so the value
/// does not depend on the thread count. A margin (n+4)·2⁻⁵²·Σ|terms| covers the rounding of
/// the additions and of the sums.
fn dual_lower_bound(a: &[P3], b: &[P3], prices: &[f64]) -> f64 {
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
    dual_lower_bound_on(a, b, prices, threads.clamp(1, 8))
}

fn dual_lower_bound_on(a: &[P3], b: &[P3], prices: &[f64], threads: usize) -> f64 {
    let n = a.len();
    let row_min = |i: usize| -> f64 {
        b.iter()
            .zip(prices)
            .map(|(q, &p)| sq_dist(&a[i], q) + p)
            .fold(f64::INFINITY, f64::min)
    };
    let chunk = n.div_ceil(threads.max(1)).max(1);
    let ranges: Vec<std::ops::Range<usize>> = (0..n)
        .step_by(chunk)
        .map(|first| first..(first + chunk).min(n))
        .collect();
    let row_min = &row_min;
    let minima: Vec<f64> = std::thread::scope(|s| {
        let started: Vec<_> = ranges
            .iter()
            .map(|r| {
                let r = r.clone();
                std::thread::Builder::new()
                    .spawn_scoped(s, move || r.map(row_min).collect::<Vec<f64>>())
                    .ok()
            })
            .collect();
        ranges
            .iter()
            .zip(started)
            .flat_map(|(r, handle)| match handle.map(|h| h.join()) {
                Some(Ok(rows)) => rows,
                // A thread that could not start (or failed) costs only time: redo its rows here.
                _ => r.clone().map(row_min).collect(),
            })
            .collect()
    });
    let sum_min: f64 = minima.iter().sum();
    let sum_p: f64 = prices.iter().sum();
    let magnitude: f64 =
        minima.iter().map(|m| m.abs()).sum::<f64>() + prices.iter().map(|p| p.abs()).sum::<f64>();
    let margin = (n as f64 + 4.0) * f64::EPSILON * magnitude;
    sum_min - sum_p - margin
}

/// Node of the price k-d tree. A leaf holds slots `start..end`; an inner node its children.
#[derive(Clone)]
struct Node {
    lo: P3,
    hi: P3,
    /// Minimum price in the subtree, working m² (kept exact on every price change).
    min_price: f64,
    /// g: a point of the drones' frame that this subtree's targets serve (mean of the
    /// positions of their current owners at the last [`PriceTree::retilt`]), working m.
    tilt_at: P3,
    /// min over the subtree of |B_j|² + p_j − 2 g·B_j, working m², as of the last retilt; prices
    /// only rise, so it stays a valid (if stale) lower bound between retilts.
    tilt_min: f64,
    left: usize,
    right: usize,
    start: usize,
    end: usize,
}

/// k-d tree over the targets whose nodes carry price information, so that a node's bound
/// (see [`PriceTree::bound`]) is below c_ij + p_j for every target j in it.
struct PriceTree {
    /// x, y, z (working m) and price (working m²) of each slot (leaf order).
    slots: Vec<[f64; 4]>,
    /// Original target index of each slot.
    index: Vec<usize>,
    /// slot_of[j] = slot of target j.
    slot_of: Vec<usize>,
    /// Leaf node of each slot.
    leaf_of: Vec<usize>,
    nodes: Vec<Node>,
    parent: Vec<usize>,
}

/// Targets per leaf: scanning a leaf is cheap next to bounding a node (8 was 1.3–1.7× slower
/// than 32 at N = 10 000; 64 no better).
const LEAF_SIZE: usize = 32;

impl PriceTree {
    fn new(b: &[P3]) -> Self {
        let n = b.len();
        let mut order: Vec<usize> = (0..n).collect();
        let mut tree = PriceTree {
            slots: Vec::new(),
            index: Vec::new(),
            slot_of: vec![0; n],
            leaf_of: vec![0; n],
            nodes: Vec::with_capacity(2 * n.div_ceil(LEAF_SIZE) + 1),
            parent: Vec::with_capacity(2 * n.div_ceil(LEAF_SIZE) + 1),
        };
        tree.build(b, &mut order, 0, NONE);
        tree.slots = order
            .iter()
            .map(|&j| [b[j][0], b[j][1], b[j][2], 0.0])
            .collect();
        for (s, &j) in order.iter().enumerate() {
            tree.slot_of[j] = s;
        }
        tree.index = order;
        tree
    }

    /// Builds the subtree over `order` (target indices), splitting at the median of the
    /// widest axis; returns its node. Ties in a coordinate are ordered by index so the tree,
    /// and with it every search, is deterministic.
    fn build(&mut self, b: &[P3], order: &mut [usize], start: usize, parent: usize) -> usize {
        let (lo, hi) = bounding_box(order.iter().map(|&j| &b[j]));
        let id = self.nodes.len();
        self.nodes.push(Node {
            lo,
            hi,
            min_price: 0.0,
            tilt_at: [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k])),
            tilt_min: f64::NEG_INFINITY,
            left: NONE,
            right: NONE,
            start,
            end: start + order.len(),
        });
        self.parent.push(parent);
        if order.len() <= LEAF_SIZE {
            for s in start..start + order.len() {
                self.leaf_of[s] = id;
            }
            return id;
        }
        let axis = (0..3)
            .max_by(|&x, &y| (hi[x] - lo[x]).total_cmp(&(hi[y] - lo[y])).then(y.cmp(&x)))
            .unwrap_or(0);
        let mid = order.len() / 2;
        order.select_nth_unstable_by(mid, |&x, &y| {
            b[x][axis].total_cmp(&b[y][axis]).then(x.cmp(&y))
        });
        let (left_half, right_half) = order.split_at_mut(mid);
        let left = self.build(b, left_half, start, id);
        let right = self.build(b, right_half, start + mid, id);
        self.nodes[id].left = left;
        self.nodes[id].right = right;
        id
    }

    /// c_ij + p_j of the target in `slot` for a drone at q (working units).
    #[inline(always)]
    fn candidate(&self, q: &P3, slot: usize) -> Candidate {
        let s = &self.slots[slot];
        Candidate {
            v: sq_dist(q, &[s[0], s[1], s[2]]) + s[3],
            j: self.index[slot],
            slot,
        }
    }

    fn net_cost(&self, q: &P3, j: usize) -> f64 {
        self.candidate(q, self.slot_of[j]).v
    }

    /// Prices by target index, working m².
    fn prices(&self) -> Vec<f64> {
        let mut p = vec![0.0; self.slots.len()];
        for (s, &j) in self.index.iter().enumerate() {
            p[j] = self.slots[s][3];
        }
        p
    }

    /// Raises a slot's price and the subtree minima above it (only while they change).
    fn raise_price(&mut self, slot: usize, raise: f64) {
        let p = self.slots[slot][3];
        // At least a few ulps, so the price strictly rises whatever its magnitude.
        self.slots[slot][3] = p + raise.max(4.0 * f64::EPSILON * p.abs());
        let mut node = self.leaf_of[slot];
        let leaf = &self.nodes[node];
        let mut m = self.slots[leaf.start..leaf.end]
            .iter()
            .map(|s| s[3])
            .fold(f64::INFINITY, f64::min);
        loop {
            if self.nodes[node].min_price == m {
                break;
            }
            self.nodes[node].min_price = m;
            let parent = self.parent[node];
            if parent == NONE {
                break;
            }
            let p = &self.nodes[parent];
            m = self.nodes[p.left]
                .min_price
                .min(self.nodes[p.right].min_price);
            node = parent;
        }
    }

    /// Lower bound of c_ij + p_j over the node, the larger of two:
    ///
    /// - box: per-axis box gaps, squared and summed in the same order as `sq_dist`, plus the
    ///   subtree's minimum price. Rounding is monotone, so for every point in the box the
    ///   computed bound ≤ its computed net cost.
    /// - tilt: |q − B|² + p = |q|² + (|B|² + p − 2g·B) − 2(q − g)·B ≥ |q|² + tilt_min −
    ///   2 max_box (q − g)·x. The box bound is blind to prices that slope with position, which
    ///   equilibrium prices do (∇p ≈ 2 × displacement), and then prunes little; this one is
    ///   nearly exact for queries near g, i.e. for the drones this subtree serves. It is less a
    ///   margin of 10⁻¹² of its terms for rounding (far above the few ulps of error), so the
    ///   search stays exact.
    ///
    /// Returns +∞ as soon as the box bound alone exceeds `cut`.
    #[inline(always)]
    fn bound(&self, q: &P3, q2: f64, node: usize, cut: f64) -> f64 {
        let nd = &self.nodes[node];
        let gap = |k: usize| {
            if q[k] < nd.lo[k] {
                nd.lo[k] - q[k]
            } else if q[k] > nd.hi[k] {
                q[k] - nd.hi[k]
            } else {
                0.0
            }
        };
        let (gx, gy, gz) = (gap(0), gap(1), gap(2));
        let boxed = (gx * gx + gy * gy + gz * gz) + nd.min_price;
        if boxed > cut {
            return f64::INFINITY;
        }
        let mut lin = 0.0;
        let mut mag = 0.0;
        for (k, qk) in q.iter().enumerate() {
            let d = qk - nd.tilt_at[k];
            let t = (d * nd.lo[k]).max(d * nd.hi[k]);
            lin += t;
            mag += t.abs();
        }
        let tilted = q2 + nd.tilt_min - 2.0 * lin;
        let margin = 1e-12 * (q2 + nd.tilt_min.abs() + 2.0 * mag);
        boxed.max(tilted - margin)
    }

    /// Recomputes every node's g (mean position of the owners of its targets; kept when it has
    /// none) and tilt_min. O(N log N): each slot is scanned once per tree level.
    fn retilt(&mut self, from: &[P3], owner: &[usize]) {
        for nd in &mut self.nodes {
            let mut sum = [0.0; 3];
            let mut count = 0usize;
            for s in nd.start..nd.end {
                let i = owner[self.index[s]];
                if i != NONE {
                    for k in 0..3 {
                        sum[k] += from[i][k];
                    }
                    count += 1;
                }
            }
            if count > 0 {
                nd.tilt_at = sum.map(|v| v / count as f64);
            }
            let g = nd.tilt_at;
            nd.tilt_min = self.slots[nd.start..nd.end]
                .iter()
                .map(|s| {
                    let b = [s[0], s[1], s[2]];
                    dot(&b, &b) + s[3] - 2.0 * dot(&g, &b)
                })
                .fold(f64::INFINITY, f64::min);
        }
    }

    /// The `out.cap` best (c_ij + p_j, j) over all targets, ascending, ties broken by index
    /// (fewer when there are fewer targets). Exact: a node is skipped only when its bound
    /// exceeds the worst of those kept so far, strictly, as an equal one may hide a smaller
    /// index.
    fn best_k(&self, q: &P3, stack: &mut Vec<(usize, f64)>, out: &mut Best) {
        out.clear();
        stack.clear();
        let q2 = dot(q, q);
        stack.push((0, self.bound(q, q2, 0, f64::INFINITY)));
        while let Some((node, bnd)) = stack.pop() {
            let worst = out.worst();
            if bnd > worst {
                continue;
            }
            let nd = &self.nodes[node];
            if nd.left == NONE {
                // Net costs first, in a loop the compiler vectorises; offers only for the few
                // that can enter the list.
                let leaf = &self.slots[nd.start..nd.end];
                let mut v = [0.0; LEAF_SIZE];
                for (vk, s) in v.iter_mut().zip(leaf) {
                    *vk = sq_dist(q, &[s[0], s[1], s[2]]) + s[3];
                }
                for (k, &vk) in v[..leaf.len()].iter().enumerate() {
                    if vk <= out.worst() {
                        let slot = nd.start + k;
                        out.offer(Candidate {
                            v: vk,
                            j: self.index[slot],
                            slot,
                        });
                    }
                }
            } else {
                let (l, r) = (nd.left, nd.right);
                let (bl, br) = (self.bound(q, q2, l, worst), self.bound(q, q2, r, worst));
                // Push the farther child first so the nearer one is searched first.
                let (near, far) = if bl <= br {
                    ((l, bl), (r, br))
                } else {
                    ((r, br), (l, bl))
                };
                if far.1 <= worst {
                    stack.push(far);
                }
                if near.1 <= worst {
                    stack.push(near);
                }
            }
        }
    }
}

/// A target as seen by one bidder: net cost v = c_ij + p_j (working units), index j, slot.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    v: f64,
    j: usize,
    slot: usize,
}

impl Candidate {
    const NONE: Candidate = Candidate {
        v: f64::INFINITY,
        j: NONE,
        slot: NONE,
    };

    /// Lexicographic (v, j): the tie-break by index that makes results deterministic.
    fn better_than(&self, other: &Candidate) -> bool {
        self.v < other.v || (self.v == other.v && self.j < other.j)
    }
}

/// The best `cap` candidates offered so far, sorted (a fixed array: cap ≤ LIST_LEN + 1).
struct Best {
    items: [Candidate; LIST_LEN + 1],
    len: usize,
    cap: usize,
}

impl Best {
    fn new(cap: usize) -> Self {
        Best {
            items: [Candidate::NONE; LIST_LEN + 1],
            len: 0,
            cap: cap.clamp(1, LIST_LEN + 1),
        }
    }

    fn clear(&mut self) {
        self.len = 0;
    }

    /// The net cost to beat: the cap-th best so far, +∞ until there are cap.
    fn worst(&self) -> f64 {
        if self.len < self.cap {
            f64::INFINITY
        } else {
            self.items[self.cap - 1].v
        }
    }

    #[inline(always)]
    fn offer(&mut self, c: Candidate) {
        if self.len == self.cap {
            if !c.better_than(&self.items[self.cap - 1]) {
                return;
            }
            self.len -= 1;
        }
        let mut k = self.len;
        while k > 0 && c.better_than(&self.items[k - 1]) {
            self.items[k] = self.items[k - 1];
            k -= 1;
        }
        self.items[k] = c;
        self.len += 1;
    }

    fn as_slice(&self) -> &[Candidate] {
        &self.items[..self.len]
    }
}

#[cfg(test)]
mod tests {
    //! Contract: `optimal` is a permutation of minimal Σ|·|² (exact: equal to brute force up to
    //! quantisation; auction: within its stated bound of the exact optimum), never worse than
    //! the identity, deterministic, and refuses bad input with the matching error.
    use super::*;

    /// The project's small seeded generator, with the draws these tests need.
    struct SplitMix(crate::rng::SplitMix64);

    impl SplitMix {
        fn new(seed: u64) -> Self {
            Self(crate::rng::SplitMix64(seed))
        }

        fn next_u64(&mut self) -> u64 {
            self.0.next_u64()
        }

        /// Uniform in [lo, hi).
        fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.0.uniform()
        }

        fn cloud(&mut self, n: usize, half: f64, z0: f64) -> Vec<Vec3> {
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

    fn ground_grid(n: usize, spacing: f64) -> Vec<Vec3> {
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

    fn sphere(n: usize, radius: f64, centre: Vec3) -> Vec<Vec3> {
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

    fn is_permutation(p: &[usize]) -> bool {
        let mut seen = vec![false; p.len()];
        p.iter()
            .all(|&j| j < p.len() && !std::mem::replace(&mut seen[j], true))
    }

    fn brute_force_min(from: &[Vec3], to: &[Vec3]) -> f64 {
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

    /// Property: for N ≤ 7 the exact matching's cost equals the brute-force minimum over all
    /// N! permutations, up to the quantisation (2·N mm²), and its lower bound is below it.
    #[test]
    fn exact_matches_brute_force_for_small_n() {
        let mut rng = SplitMix::new(7);
        for trial in 0..300 {
            let n = 1 + trial % 7;
            let from = rng.cloud(n, 20.0, 0.0);
            let to = rng.cloud(n, 20.0, 10.0);
            let got = optimal(&from, &to).unwrap();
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

    /// The auction also reaches the brute-force optimum (within its bound) on tiny sets, and
    /// its dual lower bound is a true lower bound.
    #[test]
    fn auction_matches_brute_force_for_small_n() {
        let mut rng = SplitMix::new(11);
        for trial in 0..200 {
            let n = 2 + trial % 6;
            let from = rng.cloud(n, 5.0, 0.0);
            let to = rng.cloud(n, 5.0, 1.0);
            let (a, b) = validate(&from, &to).unwrap();
            let out = auction(&a, &b, AuctionTuning::default());
            let best = brute_force_min(&from, &to);
            let got = &out.assignment;
            assert!(is_permutation(&got.target_of));
            assert!(got.lower_bound_m2 <= best + 1e-9, "trial {trial}");
            assert!(
                got.cost_m2 <= best + n as f64 * out.eps_m2 + 1e-9,
                "trial {trial}"
            );
        }
    }

    /// Property: at N = 200..1000 the forced auction is within its stated bounds of the exact
    /// optimum: lower bound ≤ optimum ≤ cost ≤ optimum + N·ε, and cost/bound ≤ 1 + gap.
    #[test]
    fn auction_within_bound_of_exact() {
        let mut rng = SplitMix::new(3);
        for (k, &n) in [200usize, 500, 1000].iter().enumerate() {
            let cases = [
                (
                    ground_grid(n, 3.0),
                    sphere(n, (n as f64).sqrt(), Vec3::new(20.0, 20.0, 60.0)),
                ),
                (rng.cloud(n, 30.0, 0.0), rng.cloud(n, 30.0, 5.0)),
            ];
            for (c, (from, to)) in cases.iter().enumerate() {
                let (a, b) = validate(from, to).unwrap();
                let ex = exact(&a, &b);
                let out = auction(&a, &b, AuctionTuning::default());
                let au = &out.assignment;
                let quant = 2.0 * n as f64 / UNITS_PER_M2;
                assert!(is_permutation(&au.target_of));
                assert!(au.lower_bound_m2 <= ex.cost_m2 + quant, "n {n} case {c}");
                assert!(ex.lower_bound_m2 <= au.cost_m2, "n {n} case {c}");
                assert!(
                    au.cost_m2 <= ex.cost_m2 + n as f64 * out.eps_m2 + quant,
                    "n {n} case {c} ({k})"
                );
                assert!(
                    au.factor_of_optimal() <= 1.0 + 2.0 * AUCTION_REL_GAP,
                    "n {n} case {c}"
                );
            }
        }
    }

    /// The price tree's k-best search, and the candidate-list bids built on it, equal a
    /// brute-force scan, ties by index included.
    #[test]
    fn tree_search_equals_brute_force() {
        let mut rng = SplitMix::new(5);
        let n = 300;
        // A lattice makes many exact ties in distance.
        let to: Vec<P3> = ground_grid(n, 2.0).iter().map(arr).collect();
        let mut tree = PriceTree::new(&to);
        let mut bidders = Bidders::new(4);
        let mut stack = Vec::new();
        for round in 0..3000 {
            let j = (rng.next_u64() % n as u64) as usize;
            if round % 3 == 0 {
                tree.raise_price(tree.slot_of[j], (rng.next_u64() % 4) as f64);
            }
            if round % 500 == 0 {
                // Arbitrary owners: the tilt bound must stay valid for any g.
                let owner: Vec<usize> = (0..n)
                    .map(|j| if j % 3 == 0 { NONE } else { j % 4 })
                    .collect();
                let from: Vec<P3> = (0..4)
                    .map(|k| [k as f64 * 9.0, 30.0 - k as f64, 1.0])
                    .collect();
                tree.retilt(&from, &owner);
            }
            // Four bidders at fixed spots, so their lists age while prices rise.
            let bidder = round % 4;
            let q = if round % 8 < 4 {
                [bidder as f64 * 7.0, 13.0, 0.0]
            } else {
                [
                    rng.uniform(-5.0, 40.0).round(),
                    rng.uniform(-5.0, 40.0).round(),
                    0.0,
                ]
            };
            let prices = tree.prices();
            let mut all: Vec<(f64, usize)> = (0..n)
                .map(|j| (sq_dist(&q, &to[j]) + prices[j], j))
                .collect();
            all.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            for m in [2, LIST_LEN + 1] {
                let mut found = Best::new(m);
                tree.best_k(&q, &mut stack, &mut found);
                let got: Vec<(f64, usize)> = found.as_slice().iter().map(|c| (c.v, c.j)).collect();
                assert_eq!(got, all[..m].to_vec(), "round {round} m {m}");
            }
            if round % 8 < 4 {
                let (best, v2) = bidders.best_two(bidder, &q, &tree);
                assert_eq!(
                    (best.v, best.j, v2),
                    (all[0].0, all[0].1, all[1].0),
                    "round {round}"
                );
            }
        }
        assert!(
            bidders.searches < 1500,
            "lists are reused: {}",
            bidders.searches
        );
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
                let got = solve_with(&from, &to, method).unwrap();
                let id = manual(&from, &to).unwrap();
                assert!(got.cost_m2 <= id.cost_m2, "n {n} {method:?}");
                assert!(got.lower_bound_m2 <= got.cost_m2);
            }
            let same = optimal(&from, &from).unwrap();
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
            let raw = auction(&a, &b, rough).assignment;
            let id = manual(&from, &to).unwrap();
            let got = solve_tuned(&from, &to, Method::Auction, rough).unwrap();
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

    /// Determinism: two calls give identical results, bit for bit, on both paths.
    #[test]
    fn deterministic() {
        let mut rng = SplitMix::new(13);
        let from = rng.cloud(1200, 40.0, 0.0);
        let to = rng.cloud(1200, 40.0, 20.0);
        for method in [Method::Exact, Method::Auction] {
            let x = solve_with(&from[..700], &to[..700], method).unwrap();
            let y = solve_with(&from[..700], &to[..700], method).unwrap();
            assert_eq!(x, y);
            assert_eq!(x.cost_m2.to_bits(), y.cost_m2.to_bits());
        }
        assert_eq!(optimal(&from, &to).unwrap(), optimal(&from, &to).unwrap());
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
                let got = solve_with(&from, &to, method).unwrap();
                prop_assert!(is_permutation(&got.target_of));
                prop_assert!(got.cost_m2 <= best + 2.0 * n as f64 / UNITS_PER_M2 + 1e-9);
                prop_assert!(got.cost_m2 <= id.cost_m2);
                prop_assert!(got.lower_bound_m2 <= best + 1e-9);
                prop_assert_eq!(&got, &solve_with(&from, &to, method).unwrap());
            }
        }
    }

    /// The dual lower bound is the same to the bit whatever the number of threads, and a true
    /// lower bound for arbitrary prices.
    #[test]
    fn lower_bound_independent_of_threads() {
        let mut rng = SplitMix::new(21);
        let a: Vec<P3> = rng.cloud(301, 20.0, 0.0).iter().map(arr).collect();
        let b: Vec<P3> = rng.cloud(301, 20.0, 9.0).iter().map(arr).collect();
        let prices: Vec<f64> = (0..301).map(|_| rng.uniform(-50.0, 50.0)).collect();
        let one = dual_lower_bound_on(&a, &b, &prices, 1);
        for threads in [2, 3, 7, 400] {
            assert_eq!(
                one.to_bits(),
                dual_lower_bound_on(&a, &b, &prices, threads).to_bits()
            );
        }
        let ex = exact(&a, &b);
        assert!(one <= ex.cost_m2);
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
                let got = solve_with(&from[..400], &to[..400], method).unwrap();
                assert!(is_permutation(&got.target_of));
                assert!(got.lower_bound_m2 <= got.cost_m2);
            }
            let got = optimal(from, to).unwrap();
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
            optimal(&p, &p[..2]),
            Err(AssignError::SizeMismatch { from: 3, to: 2 })
        );
        let mut bad = p.clone();
        bad[1].y = f64::NAN;
        assert_eq!(
            optimal(&bad, &p),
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
            optimal(&p, &bad),
            Err(AssignError::OutOfRange {
                index: 1,
                side: "to",
                ..
            })
        ));
        let empty = optimal(&[], &[]).unwrap();
        assert!(empty.target_of.is_empty());
        assert_eq!(cost_m2(&p, &p, &[0, 1, 7]), f64::INFINITY);
    }

    /// "SWARM" in a 5×7 dot-matrix font, random points in the lit cells, in the vertical x–z
    /// plane, ~1 drone per 9 m².
    fn text(n: usize, rng: &mut SplitMix, base: Vec3) -> Vec<Vec3> {
        const GLYPHS: [[&str; 7]; 5] = [
            [
                ".####", "#....", "#....", ".###.", "....#", "....#", "####.",
            ],
            [
                "#...#", "#...#", "#...#", "#.#.#", "#.#.#", "##.##", "#...#",
            ],
            [
                ".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#",
            ],
            [
                "####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#",
            ],
            [
                "#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#",
            ],
        ];
        let mut cells = Vec::new();
        for (g, rows) in GLYPHS.iter().enumerate() {
            for (r, row) in rows.iter().enumerate() {
                for (c, ch) in row.chars().enumerate() {
                    if ch == '#' {
                        cells.push(((g * 6 + c) as f64, (6 - r) as f64));
                    }
                }
            }
        }
        let s = (9.0 * n as f64 / cells.len() as f64).sqrt();
        (0..n)
            .map(|k| {
                let (cx, cz) = cells[k % cells.len()];
                base + Vec3::new(
                    (cx + rng.uniform(0.0, 1.0)) * s,
                    0.0,
                    (cz + rng.uniform(0.0, 1.0)) * s,
                )
            })
            .collect()
    }

    /// CPU seconds of this process, from /proc (the machine is shared: wall time overstates).
    fn cpu_s() -> f64 {
        let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
        let after = stat.rsplit(')').next().unwrap_or("").to_string();
        let f: Vec<&str> = after.split_whitespace().collect();
        let tick = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
        (tick(11) + tick(12)) / 100.0
    }

    /// Timings and auction statistics at show sizes (run with `--ignored --nocapture`, release).
    #[test]
    #[ignore]
    fn auction_timings() {
        let sizes: Vec<usize> = std::env::var("SIZES")
            .ok()
            .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
            .unwrap_or(vec![10_000]);
        let tunings: Vec<(&str, AuctionTuning)> = vec![
            ("default", AuctionTuning::default()),
            (
                "theta8",
                AuctionTuning {
                    eps_scale: 8.0,
                    ..AuctionTuning::default()
                },
            ),
            (
                "keep",
                AuctionTuning {
                    keep_pairs: true,
                    ..AuctionTuning::default()
                },
            ),
            (
                "retilt/4",
                AuctionTuning {
                    retilt_every_n: 0.25,
                    ..AuctionTuning::default()
                },
            ),
            (
                "gap1e-4",
                AuctionTuning {
                    rel_gap: 1e-4,
                    ..AuctionTuning::default()
                },
            ),
        ];
        let only = std::env::var("TUNING").unwrap_or_default();
        for &n in &sizes {
            let mut rng = SplitMix::new(42);
            let side = (n as f64).sqrt().ceil() * 3.0;
            let r = (n as f64).sqrt();
            let grid = ground_grid(n, 3.0);
            let centre = Vec3::new(side / 2.0, side / 2.0, 40.0 + r);
            let cases = [
                ("grid->sphere", grid.clone(), sphere(n, r, centre)),
                (
                    "grid->text",
                    grid.clone(),
                    text(n, &mut rng, Vec3::new(-side, side / 2.0, 40.0)),
                ),
                (
                    "sphere->text",
                    sphere(n, r, centre),
                    text(n, &mut rng, Vec3::new(-side, side / 2.0, 40.0)),
                ),
                (
                    "cloud->cloud",
                    rng.cloud(n, 0.75 * (n as f64).cbrt(), 20.0),
                    rng.cloud(n, 0.75 * (n as f64).cbrt(), 25.0),
                ),
            ];
            for (name, from, to) in &cases {
                let (a, b) = validate(from, to).unwrap();
                for (tname, tuning) in &tunings {
                    if !only.is_empty() && !only.split(',').any(|t| t == *tname) {
                        continue;
                    }
                    let c0 = cpu_s();
                    let out = auction(&a, &b, *tuning);
                    let cpu = cpu_s() - c0;
                    let asg = &out.assignment;
                    eprintln!(
                        "{n:>6} {name:<13} {tname:<9} cpu {cpu:6.2} s  bids/N {:5.1} searches/N {:5.1} phases {:2}  cost {:.6e}  factor {:.9}",
                        out.bids as f64 / n as f64,
                        out.searches as f64 / n as f64,
                        out.phases,
                        asg.cost_m2,
                        asg.factor_of_optimal()
                    );
                }
            }
        }
    }
}
