//! Exact bids in about O(log N): the k-d tree over the targets whose nodes carry price bounds
//! ([`PriceTree`]), and each drone's short candidate list ([`Bidders`]).

use super::{LIST_LEN, NONE, dot};
use crate::show::assign::{P3, bounding_box, sq_dist};

/// Candidate lists: each drone keeps its [`LIST_LEN`] best targets from its last exact k-d-tree
/// search, and θ_i, the net cost of the next one. Forward-auction prices never decrease, so
/// every target outside the list still costs ≥ θ_i; while the list's second best is < θ_i
/// the list's best two ARE the global best two (same tie-break), and a bid scans only the
/// list. Otherwise the list is rebuilt by a search. Bids stay exact.
pub(super) struct Bidders {
    /// LIST_LEN slots per drone.
    lists: Vec<usize>,
    len: Vec<usize>,
    /// θ_i, working m²; −∞ forces a search on the first bid.
    theta: Vec<f64>,
    stack: Vec<(usize, f64)>,
    found: Best,
    pub(super) searches: u64,
}

impl Bidders {
    pub(super) fn new(n: usize) -> Self {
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
    pub(super) fn best_two(&mut self, i: usize, q: &P3, tree: &PriceTree) -> (Candidate, f64) {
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
pub(super) struct PriceTree {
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
    pub(super) fn new(b: &[P3]) -> Self {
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

    pub(super) fn net_cost(&self, q: &P3, j: usize) -> f64 {
        self.candidate(q, self.slot_of[j]).v
    }

    /// Prices by target index, working m².
    pub(super) fn prices(&self) -> Vec<f64> {
        let mut p = vec![0.0; self.slots.len()];
        for (s, &j) in self.index.iter().enumerate() {
            p[j] = self.slots[s][3];
        }
        p
    }

    /// Raises a slot's price and the subtree minima above it (only while they change).
    pub(super) fn raise_price(&mut self, slot: usize, raise: f64) {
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
    pub(super) fn retilt(&mut self, from: &[P3], owner: &[usize]) {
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
pub(super) struct Candidate {
    pub(super) v: f64,
    pub(super) j: usize,
    pub(super) slot: usize,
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
    //! Contract: the price tree's k-best search and the candidate-list bids equal a brute-force
    //! scan, ties by index included.
    use super::*;
    use crate::show::assign::arr;
    use crate::show::assign::tests::{SplitMix, ground_grid};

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
}
