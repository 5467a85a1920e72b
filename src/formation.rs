//! The communication graph (adjacency a_ij, pinning b_i, connectivity) and generated
//! formations.
//!
//! The graph carries only the consensus terms of the translational law (DESIGN.md §3);
//! perception, and so the repulsive field, does not depend on it.

use crate::config::{DroneSpec, Edge, GraphConfig};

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
        (0..n).find(|&i| alive[i] && !reached[i])
    }

    /// Every live drone with no path through live drones to a live pinned drone.
    pub fn unpinned(&self, alive: &[bool]) -> Vec<usize> {
        let mut out = Vec::new();
        let mut alive = alive.to_vec();
        while let Some(i) = self.unpinned_component_member(&alive) {
            out.push(i);
            alive[i] = false; // already counted; look for the next one
        }
        out
    }

    /// Smallest eigenvalue of L + B over the live drones (the algebraic connectivity
    /// with pinning): positive exactly when every live drone has a path to a pinned one.
    /// Returns 0 when no drone is alive.
    pub fn pinned_connectivity(&self, alive: &[bool]) -> f64 {
        let live: Vec<usize> = (0..self.n()).filter(|&i| alive[i]).collect();
        if live.is_empty() {
            return 0.0;
        }
        let index = |i: usize| live.iter().position(|&k| k == i);
        let m = live.len();
        let mut lb = nalgebra::DMatrix::<f64>::zeros(m, m);
        for (r, &i) in live.iter().enumerate() {
            lb[(r, r)] += self.pinning[i];
            for &(j, w) in &self.adjacency[i] {
                if let Some(c) = index(j) {
                    lb[(r, r)] += w;
                    lb[(r, c)] -= w;
                }
            }
        }
        let eig = lb.symmetric_eigen();
        eig.eigenvalues
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    }
}

/// Spacing of generated formations, m: beyond 2·R_s and close to R_d, so neighbours
/// feel only a weak, mostly cancelling repulsion in the paper's configuration.
pub const GENERATED_SPACING_M: f64 = 2.5;

/// A generated formation of `n` drones for scenarios that do not list their drones:
///
/// - slots on a horizontal square grid of `cols = ⌈√n⌉` columns, `spacing` metres
///   apart, centred on the leader; row 0 flies in front (+x), columns spread along y;
/// - the communication graph is the grid's 4-neighbourhood (each drone talks to the
///   drones directly beside, in front of and behind it), weights 1, so a drone has at
///   most 4 neighbours and the graph is connected;
/// - the front row is pinned (b_i = 1), every other drone learns the leader's path
///   through its neighbours.
///
/// Returns the drones (in id order, starting in their slots) and the graph.
pub fn grid_formation(n: usize, spacing: f64) -> (Vec<DroneSpec>, GraphConfig) {
    let cols = (n as f64).sqrt().ceil().max(1.0) as usize;
    let rows = n.div_ceil(cols);
    let centre_r = (rows as f64 - 1.0) / 2.0;
    let centre_c = (cols as f64 - 1.0) / 2.0;
    let mut drones = Vec::with_capacity(n);
    let mut edges = Vec::new();
    let mut pinning = Vec::with_capacity(n);
    for i in 0..n {
        let (r, c) = (i / cols, i % cols);
        // The slot is P_0 − Δ, so Δ is minus the slot's position relative to the leader.
        let slot = [
            (centre_r - r as f64) * spacing,
            (c as f64 - centre_c) * spacing,
            0.0,
        ];
        drones.push(DroneSpec {
            offset: [-slot[0], -slot[1], -slot[2]],
            start: None,
        });
        if c + 1 < cols && i + 1 < n {
            edges.push(Edge {
                a: i,
                b: i + 1,
                weight: 1.0,
            });
        }
        if i + cols < n {
            edges.push(Edge {
                a: i,
                b: i + cols,
                weight: 1.0,
            });
        }
        pinning.push(if r == 0 { 1.0 } else { 0.0 });
    }
    (drones, GraphConfig { edges, pinning })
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
    fn generated_grid_is_connected_pinned_and_spaced() {
        for n in [1, 2, 3, 4, 7, 16, 64, 256] {
            let (drones, g) = grid_formation(n, GENERATED_SPACING_M);
            assert_eq!(drones.len(), n);
            let graph = Graph::new(n, &g.edges, &g.pinning);
            assert_eq!(
                graph.unpinned_component_member(&vec![true; n]),
                None,
                "n = {n}"
            );
            assert!((0..n).all(|i| graph.neighbours(i).len() <= 4));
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
