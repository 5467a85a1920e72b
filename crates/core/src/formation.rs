//! The communication graph (adjacency a_ij, pinning b_i, connectivity) and generated
//! formations.
//!
//! The graph carries only the consensus terms of the translational law (docs/design.md §3);
//! perception, and so the repulsive field, does not depend on it.

use serde::{Deserialize, Serialize};

use crate::Vec3;

// --- the graph as a scenario gives it ---------------------------------------------

/// An undirected communication edge.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Edge {
    /// One end, a drone id.
    pub a: usize,
    /// The other end, a drone id.
    pub b: usize,
    /// Adjacency weight a_ij = a_ji, dimensionless (1.0).
    #[serde(default = "one")]
    pub weight: f64,
}

fn one() -> f64 {
    1.0
}

/// The communication graph.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraphConfig {
    /// Undirected edges, e.g. `edges = [{ a = 0, b = 1 }, { a = 1, b = 2, weight = 0.5 }]`.
    pub edges: Vec<Edge>,
    /// Pinning gain b_i of each drone, in drone-id order, dimensionless (1 for drones
    /// that know the leader, 0 for the others).
    pub pinning: Vec<f64>,
}

/// One follower.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DroneSpec {
    /// Formation offset Δ_i0, m: the drone's slot is P_i^d(t) = P_0(t) − Δ_i0.
    pub offset: [f64; 3],
    /// Start position, m; when absent, the drone starts in its slot P_0(0) − Δ_i0.
    #[serde(default)]
    pub start: Option<[f64; 3]>,
}

/// An undirected weighted graph over drones 0..n with pinning gains.
#[derive(Debug, Clone, PartialEq)]
pub struct Graph {
    adjacency: Vec<Vec<(usize, f64)>>,
    pinning: Vec<f64>,
}

impl Graph {
    /// The graph of `edges` over `n` drones; `pinning[i]` is b_i. Edges must be valid
    /// (the scenario validation checks them); invalid ones are ignored here.
    pub fn new(n: usize, edges: &[Edge], pinning: &[f64]) -> Self {
        let mut adjacency = vec![Vec::new(); n];
        for e in edges {
            if e.a < n && e.b < n && e.a != e.b {
                adjacency[e.a].push((e.b, e.weight));
                adjacency[e.b].push((e.a, e.weight));
            }
        }
        for list in &mut adjacency {
            // Drone-id order: every reduction over neighbours runs in this order.
            list.sort_by_key(|&(j, _)| j);
            list.dedup_by_key(|&mut (j, _)| j);
        }
        let mut pinning = pinning.to_vec();
        pinning.resize(n, 0.0);
        Self { adjacency, pinning }
    }

    /// Number of drones.
    pub fn n(&self) -> usize {
        self.adjacency.len()
    }

    /// Neighbours of `i` with their weights a_ij, sorted by id.
    pub fn neighbours(&self, i: usize) -> &[(usize, f64)] {
        &self.adjacency[i]
    }

    /// Pinning gain b_i.
    pub fn pinning(&self, i: usize) -> f64 {
        self.pinning[i]
    }

    /// The undirected edges (i < j) with weights, in order.
    pub fn edges(&self) -> Vec<(usize, usize, f64)> {
        let mut out = Vec::new();
        for (i, list) in self.adjacency.iter().enumerate() {
            for &(j, w) in list {
                if i < j {
                    out.push((i, j, w));
                }
            }
        }
        out
    }

    /// The first live drone with no path through live drones to a live pinned drone,
    /// or `None` when every live drone can learn the leader's path.
    pub fn unpinned_component_member(&self, alive: &[bool]) -> Option<usize> {
        let reached = self.reached_from_pinned(alive);
        (0..self.n()).find(|&i| alive[i] && !reached[i])
    }

    /// Every live drone with no path through live drones to a live pinned drone, in id
    /// order (one search from the pinned drones, O(N + E)).
    pub fn unpinned(&self, alive: &[bool]) -> Vec<usize> {
        let reached = self.reached_from_pinned(alive);
        (0..self.n()).filter(|&i| alive[i] && !reached[i]).collect()
    }

    /// Which drones a live pinned drone reaches through live drones.
    fn reached_from_pinned(&self, alive: &[bool]) -> Vec<bool> {
        let n = self.n();
        let mut reached = vec![false; n];
        let mut stack: Vec<usize> = (0..n)
            .filter(|&i| alive[i] && self.pinning[i] > 0.0)
            .collect();
        for &i in &stack {
            reached[i] = true;
        }
        while let Some(i) = stack.pop() {
            for &(j, _) in &self.adjacency[i] {
                if alive[j] && !reached[j] {
                    reached[j] = true;
                    stack.push(j);
                }
            }
        }
        reached
    }

    /// Smallest eigenvalue of L + B over the live drones (the algebraic connectivity
    /// with pinning): positive exactly when every live drone has a path to a pinned one.
    /// Returns 0 when no drone is alive.
    ///
    /// Up to [`DENSE_EIGEN_LIMIT`] live drones this is a dense symmetric
    /// eigendecomposition. Beyond, where that is O(N³) time and O(N²) memory, it is 0
    /// when some live drone cannot reach a pinned one (L + B is then singular), and
    /// otherwise inverse iteration on the sparse matrix, each step a conjugate-gradient
    /// solve, to a relative accuracy of about 10⁻⁸ ([`sparse_min_eigenvalue`]).
    pub fn pinned_connectivity(&self, alive: &[bool]) -> f64 {
        let live: Vec<usize> = (0..self.n()).filter(|&i| alive[i]).collect();
        if live.is_empty() {
            return 0.0;
        }
        let mut index = vec![usize::MAX; self.n()];
        for (r, &i) in live.iter().enumerate() {
            index[i] = r;
        }
        let m = live.len();
        // Rows of L + B over the live drones: (diagonal, [(column, −a_ij)]).
        let rows: Vec<(f64, Vec<(usize, f64)>)> = live
            .iter()
            .map(|&i| {
                let mut diag = self.pinning[i];
                let mut off = Vec::new();
                for &(j, w) in &self.adjacency[i] {
                    if index[j] != usize::MAX {
                        diag += w;
                        off.push((index[j], -w));
                    }
                }
                (diag, off)
            })
            .collect();
        if m > DENSE_EIGEN_LIMIT {
            if self.unpinned_component_member(alive).is_some() {
                return 0.0;
            }
            return sparse_min_eigenvalue(&rows);
        }
        let mut lb = nalgebra::DMatrix::<f64>::zeros(m, m);
        for (r, (diag, off)) in rows.iter().enumerate() {
            lb[(r, r)] += diag;
            for &(c, v) in off {
                lb[(r, c)] += v;
            }
        }
        let eig = lb.symmetric_eigen();
        eig.eigenvalues
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    }
}

/// Live swarm size up to which [`Graph::pinned_connectivity`] decomposes the dense
/// matrix (≈ 0.1 s at 512 here).
pub const DENSE_EIGEN_LIMIT: usize = 512;

/// Smallest eigenvalue of a symmetric positive definite sparse matrix given by rows
/// (diagonal, off-diagonal entries): inverse iteration from the all-ones vector (close to
/// the positive eigenvector of an M-matrix like L + B), each step solving A y = x by
/// conjugate gradients; the Rayleigh quotient once it changes by less than 10⁻¹⁰
/// relative. Deterministic: fixed start, fixed operation order.
pub fn sparse_min_eigenvalue(rows: &[(f64, Vec<(usize, f64)>)]) -> f64 {
    let m = rows.len();
    let apply = |x: &[f64], out: &mut [f64]| {
        for (r, (diag, off)) in rows.iter().enumerate() {
            let mut v = diag * x[r];
            for &(c, a) in off {
                v += a * x[c];
            }
            out[r] = v;
        }
    };
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let scale = 1.0 / (m as f64).sqrt();
    let mut x = vec![scale; m];
    let mut ax = vec![0.0; m];
    apply(&x, &mut ax);
    let mut lambda = dot(&x, &ax);
    let (mut y, mut r, mut p, mut ap) = (vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]);
    for _ in 0..500 {
        // Conjugate gradients for A y = x, from y = x / λ (the fixed point's scale).
        for k in 0..m {
            y[k] = x[k] / lambda;
        }
        apply(&y, &mut ap);
        for k in 0..m {
            r[k] = x[k] - ap[k];
            p[k] = r[k];
        }
        let mut rr = dot(&r, &r);
        let target = 1e-24 * dot(&x, &x) / (lambda * lambda);
        for _ in 0..20 * m.max(50) {
            if rr <= target {
                break;
            }
            apply(&p, &mut ap);
            let alpha = rr / dot(&p, &ap);
            for k in 0..m {
                y[k] += alpha * p[k];
                r[k] -= alpha * ap[k];
            }
            let rr_new = dot(&r, &r);
            let beta = rr_new / rr;
            rr = rr_new;
            for k in 0..m {
                p[k] = r[k] + beta * p[k];
            }
        }
        let norm = dot(&y, &y).sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return lambda;
        }
        for k in 0..m {
            x[k] = y[k] / norm;
        }
        apply(&x, &mut ax);
        let next = dot(&x, &ax);
        let done = (next - lambda).abs() <= 1e-10 * next.abs();
        lambda = next;
        if done {
            break;
        }
    }
    lambda
}

/// Spacing of generated formations, m: beyond 2·R_s and close to R_d, so neighbours
/// feel only a weak, mostly cancelling repulsion in the paper's configuration.
pub const GENERATED_SPACING_M: f64 = 2.5;

/// A generated formation of `n` drones for scenarios that do not list their drones:
///
/// - slots on a horizontal square grid of `cols = ⌈√n⌉` columns, `spacing` metres
///   apart, centred on the leader; row 0 flies in front (+x), columns spread along y.
///   Every size has the same density (10,000 drones make a 250 m square), so the work
///   per drone — neighbours within R_d, graph degree — does not change with N;
/// - the communication graph joins each drone to its 4 nearest (beside, in front,
///   behind; ties by id, [`k_nearest_edges`]), weights 1;
/// - the front row is pinned (b_i = 1); every other drone learns the leader's path
///   through its neighbours.
///
/// Returns the drones (in id order, starting in their slots) and the graph.
pub fn grid_formation(n: usize, spacing: f64) -> (Vec<DroneSpec>, GraphConfig) {
    let cols = (n as f64).sqrt().ceil().max(1.0) as usize;
    let rows = n.div_ceil(cols);
    let centre_r = (rows as f64 - 1.0) / 2.0;
    let centre_c = (cols as f64 - 1.0) / 2.0;
    let mut drones = Vec::with_capacity(n);
    let mut slots = Vec::with_capacity(n);
    let mut pinning = Vec::with_capacity(n);
    for i in 0..n {
        let (r, c) = (i / cols, i % cols);
        // The slot is P_0 − Δ, so Δ is minus the slot's position relative to the leader.
        let slot = Vec3::new(
            (centre_r - r as f64) * spacing,
            (c as f64 - centre_c) * spacing,
            0.0,
        );
        drones.push(DroneSpec {
            offset: [-slot.x, -slot.y, -slot.z],
            start: None,
        });
        slots.push(slot);
        pinning.push(if r == 0 { 1.0 } else { 0.0 });
    }
    let edges = k_nearest_edges(&slots, GENERATED_NEAREST)
        .into_iter()
        .map(|(a, b)| Edge { a, b, weight: 1.0 })
        .collect();
    (drones, GraphConfig { edges, pinning })
}

/// Neighbours each drone of a generated formation is joined to.
pub const GENERATED_NEAREST: usize = 4;

/// Undirected edges joining every drone to its `k` nearest (ties by id), each pair
/// once, in (a, b) order with a < b.
pub fn k_nearest_edges(points: &[Vec3], k: usize) -> Vec<(usize, usize)> {
    let n = points.len();
    let mut edges = std::collections::BTreeSet::new();
    if n < 2 || k == 0 {
        return Vec::new();
    }
    // Grow the search radius until every drone has k candidates: the spatial grid keeps
    // this O(N) for a formation of bounded density.
    let mut grid = crate::spatial::SpatialGrid::new();
    let mut radius = {
        let (lo, hi) = points.iter().fold(
            (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        );
        let extent = (hi - lo).norm().max(1e-3);
        extent / (n as f64).cbrt().max(1.0)
    };
    let want = k.min(n - 1);
    let mut near: Vec<Vec<(f64, usize)>> = vec![Vec::new(); n];
    loop {
        for list in &mut near {
            list.clear();
        }
        grid.rebuild(points, radius, |_| true);
        grid.for_each_pair(|i, j, d| {
            near[i as usize].push((d, j as usize));
            near[j as usize].push((d, i as usize));
        });
        if near.iter().all(|l| l.len() >= want) {
            break;
        }
        radius *= 2.0;
    }
    for (i, list) in near.iter_mut().enumerate() {
        list.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(_, j) in list.iter().take(want) {
            edges.insert((i.min(j), i.max(j)));
        }
    }
    edges.into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn edge(a: usize, b: usize) -> Edge {
        Edge { a, b, weight: 1.0 }
    }

    #[test]
    fn neighbours_are_sorted_and_symmetric() {
        let g = Graph::new(3, &[edge(2, 0), edge(0, 1)], &[1.0, 0.0, 0.0]);
        assert_eq!(g.neighbours(0), &[(1, 1.0), (2, 1.0)]);
        assert_eq!(g.neighbours(2), &[(0, 1.0)]);
        assert_eq!(g.edges(), vec![(0, 1, 1.0), (0, 2, 1.0)]);
    }

    #[test]
    fn unpinned_component_is_found() {
        let g = Graph::new(4, &[edge(0, 1), edge(2, 3)], &[1.0, 0.0, 0.0, 0.0]);
        assert_eq!(g.unpinned_component_member(&[true; 4]), Some(2));
        let connected = Graph::new(
            4,
            &[edge(0, 1), edge(1, 2), edge(2, 3)],
            &[1.0, 0.0, 0.0, 0.0],
        );
        assert_eq!(connected.unpinned_component_member(&[true; 4]), None);
        // Losing drone 1 cuts 2 and 3 off from the pinned drone 0.
        assert_eq!(
            connected.unpinned_component_member(&[true, false, true, true]),
            Some(2)
        );
    }

    #[test]
    fn pinned_connectivity_is_positive_iff_pinned_paths_exist() {
        let g = Graph::new(3, &[edge(0, 1), edge(1, 2)], &[1.0, 0.0, 0.0]);
        assert!(g.pinned_connectivity(&[true; 3]) > 1e-6);
        assert!(g.pinned_connectivity(&[true, false, true]).abs() < 1e-12);
        // A path of 3 with one pinned end: L + B has a known smallest eigenvalue
        // (2 − 2cos(π/7) for the path Laplacian with a pinned end).
        let expected = 2.0 - 2.0 * (std::f64::consts::PI / 7.0).cos();
        assert!((g.pinned_connectivity(&[true; 3]) - expected).abs() < 1e-9);
    }

    #[test]
    fn sparse_smallest_eigenvalue_matches_the_dense_one_and_a_closed_form() {
        // Generated grids (4-neighbour, front row pinned) and a k-nearest graph, below
        // the dense limit: the inverse iteration agrees with the decomposition.
        for n in [2, 9, 50, 200, 400] {
            let (_, g) = grid_formation(n, GENERATED_SPACING_M);
            let graph = Graph::new(n, &g.edges, &g.pinning);
            let alive = vec![true; n];
            let dense = graph.pinned_connectivity(&alive);
            let live: Vec<usize> = (0..n).collect();
            let rows: Vec<(f64, Vec<(usize, f64)>)> = live
                .iter()
                .map(|&i| {
                    let off: Vec<(usize, f64)> =
                        graph.neighbours(i).iter().map(|&(j, w)| (j, -w)).collect();
                    let deg: f64 = graph.neighbours(i).iter().map(|&(_, w)| w).sum();
                    (deg + graph.pinning(i), off)
                })
                .collect();
            let sparse = sparse_min_eigenvalue(&rows);
            assert!(
                (sparse - dense).abs() <= 1e-7 * dense,
                "n = {n}: sparse {sparse}, dense {dense}"
            );
        }
        // A path of 3000 drones with one pinned end, above the dense limit: the
        // smallest eigenvalue is 2 − 2 cos(π / (2n + 1)).
        let n = 3000;
        let edges: Vec<Edge> = (0..n - 1).map(|i| edge(i, i + 1)).collect();
        let mut pinning = vec![0.0; n];
        pinning[0] = 1.0;
        let g = Graph::new(n, &edges, &pinning);
        let want = 2.0 - 2.0 * (std::f64::consts::PI / (2.0 * n as f64 + 1.0)).cos();
        let got = g.pinned_connectivity(&vec![true; n]);
        assert!((got - want).abs() <= 1e-6 * want, "got {got}, want {want}");
        // Cut in the middle: the far half cannot reach the pinned end.
        let mut alive = vec![true; n];
        alive[n / 2] = false;
        assert_eq!(g.pinned_connectivity(&alive), 0.0);
        assert_eq!(g.unpinned(&alive), (n / 2 + 1..n).collect::<Vec<_>>());
    }

    #[test]
    fn generated_grid_is_connected_pinned_and_spaced() {
        for n in [1, 2, 3, 4, 7, 16, 64, 256, 1000, 1500, 2100] {
            let (drones, g) = grid_formation(n, GENERATED_SPACING_M);
            assert_eq!(drones.len(), n);
            let graph = Graph::new(n, &g.edges, &g.pinning);
            assert_eq!(
                graph.unpinned_component_member(&vec![true; n]),
                None,
                "n = {n}"
            );
            assert!(
                (0..n).all(|i| graph.neighbours(i).len() <= crate::msg::MAX_NEIGHBOURS),
                "n = {n}"
            );
            // Interior drones talk to exactly their 4 grid neighbours.
            if n >= 64 {
                let cols = (n as f64).sqrt().ceil() as usize;
                let mid = (cols / 2) * cols + cols / 2;
                let ids: Vec<usize> = graph.neighbours(mid).iter().map(|&(j, _)| j).collect();
                assert_eq!(
                    ids,
                    vec![mid - cols, mid - 1, mid + 1, mid + cols],
                    "n = {n}"
                );
            }
            for i in 0..n {
                for j in 0..i {
                    let d: f64 = (0..3)
                        .map(|k| (drones[i].offset[k] - drones[j].offset[k]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    assert!(
                        d >= GENERATED_SPACING_M - 1e-12,
                        "n = {n}: {i}, {j} {d} m apart"
                    );
                }
            }
        }
    }
}
