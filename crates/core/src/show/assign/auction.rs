//! Approximate matching for large swarms: our forward auction (Bertsekas) with ε-scaling, on
//! a normalised copy of the problem ([`Normalised`]), with exact bids from the price k-d tree
//! of [`bids`], and its independent lower bound by weak duality ([`dual_lower_bound`]).

mod bids;

use super::{
    AUCTION_REL_GAP, Assignment, Method, P3, bounding_box, cost_m2_unchecked, manual_unchecked,
    sq_dist,
};
use crate::workers::Workers;
use bids::{Bidders, PriceTree};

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
pub(crate) fn auction(
    a: &[P3],
    b: &[P3],
    tuning: AuctionTuning,
    workers: Workers<'_>,
) -> AuctionOutcome {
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
    let lower = dual_lower_bound(a, b, &prices, workers).min(cost);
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
/// 2 cores), in chunks of rows run on `workers` (one chunk per thread, at most
/// [`MAX_BOUND_JOBS`]) whose minima are summed in row order, so the value does not depend
/// on the thread count. A margin (n+4)·2⁻⁵²·Σ|terms| covers the rounding of the additions
/// and of the sums.
fn dual_lower_bound(a: &[P3], b: &[P3], prices: &[f64], workers: Workers<'_>) -> f64 {
    dual_lower_bound_in(a, b, prices, workers, workers.threads().min(MAX_BOUND_JOBS))
}

/// Most chunks the dual lower bound is split into, whatever the size of the pool.
const MAX_BOUND_JOBS: usize = 8;

/// [`dual_lower_bound`] in `jobs` chunks of rows (at least 1).
fn dual_lower_bound_in(
    a: &[P3],
    b: &[P3],
    prices: &[f64],
    workers: Workers<'_>,
    jobs: usize,
) -> f64 {
    let n = a.len();
    let row_min = |i: usize| -> f64 {
        b.iter()
            .zip(prices)
            .map(|(q, &p)| sq_dist(&a[i], q) + p)
            .fold(f64::INFINITY, f64::min)
    };
    let chunk = n.div_ceil(jobs.max(1)).max(1);
    let minima: Vec<f64> = workers
        .map(n.div_ceil(chunk), |k| {
            (k * chunk..((k + 1) * chunk).min(n))
                .map(row_min)
                .collect::<Vec<f64>>()
        })
        .concat();
    let sum_min: f64 = minima.iter().sum();
    let sum_p: f64 = prices.iter().sum();
    let magnitude: f64 =
        minima.iter().map(|m| m.abs()).sum::<f64>() + prices.iter().map(|p| p.abs()).sum::<f64>();
    let margin = (n as f64 + 4.0) * f64::EPSILON * magnitude;
    sum_min - sum_p - margin
}

#[cfg(test)]
mod tests {
    //! Contract: the auction reaches the brute-force optimum within its bound on tiny sets and
    //! stays within its stated bounds of the exact optimum at N = 200..1000; its dual lower bound
    //! is a true lower bound, the same to the bit on any number of threads.
    use super::*;
    use crate::Vec3;
    use crate::show::assign::hungarian::{UNITS_PER_M2, exact};
    use crate::show::assign::tests::{
        SplitMix, brute_force_min, ground_grid, is_permutation, sphere,
    };
    use crate::show::assign::{arr, validate};
    use crate::workers::test_pool;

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
            let out = auction(&a, &b, AuctionTuning::default(), Workers::Here);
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
                let out = auction(&a, &b, AuctionTuning::default(), Workers::Here);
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

    /// The dual lower bound is the same to the bit whatever the number of chunks and of
    /// threads (the calling thread, pools of 2 and 3), and a true lower bound for
    /// arbitrary prices.
    #[test]
    fn lower_bound_independent_of_threads() {
        let mut rng = SplitMix::new(21);
        let a: Vec<P3> = rng.cloud(301, 20.0, 0.0).iter().map(arr).collect();
        let b: Vec<P3> = rng.cloud(301, 20.0, 9.0).iter().map(arr).collect();
        let prices: Vec<f64> = (0..301).map(|_| rng.uniform(-50.0, 50.0)).collect();
        let one = dual_lower_bound_in(&a, &b, &prices, Workers::Here, 1);
        for workers in [
            Workers::Here,
            Workers::Pool(test_pool(2)),
            Workers::Pool(test_pool(3)),
        ] {
            assert_eq!(
                one.to_bits(),
                dual_lower_bound(&a, &b, &prices, workers).to_bits()
            );
            for jobs in [2, 3, 7, 400] {
                assert_eq!(
                    one.to_bits(),
                    dual_lower_bound_in(&a, &b, &prices, workers, jobs).to_bits(),
                    "{jobs} jobs on {} threads",
                    workers.threads()
                );
            }
        }
        let ex = exact(&a, &b);
        assert!(one <= ex.cost_m2);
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
                    let out = auction(&a, &b, *tuning, Workers::Here);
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
