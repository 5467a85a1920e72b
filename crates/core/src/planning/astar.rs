//! A* on the planner's 26-connected grid (docs/design.md §4): the optimality baseline for
//! Q-learning and a planner option of its own (`algorithm = "astar"`).
//!
//! Step costs are the Euclidean move lengths h, √2 h, √3 h; the heuristic is the
//! Euclidean distance between cell centres, which never exceeds the cost of any grid
//! path (admissible) and obeys the triangle inequality (consistent), so the first time
//! the goal leaves the open set its cost is the shortest grid path length.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::grid::{ACTIONS, Grid, action_length};

/// A shortest grid path.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPath {
    /// Cells from start to goal, both included.
    pub cells: Vec<usize>,
    /// Path length, m.
    pub length: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Open {
    f: f64,
    g: f64,
    cell: usize,
}

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        // Min-heap on f, then on larger g (deeper first), then on the cell index, so
        // the expansion order is fully determined.
        other
            .f
            .total_cmp(&self.f)
            .then_with(|| self.g.total_cmp(&other.g))
            .then_with(|| other.cell.cmp(&self.cell))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The shortest 26-connected path from `start` to `goal` through free cells, or `None`
/// when the goal cannot be reached. Both cells must be free.
pub fn shortest_path(grid: &Grid, start: usize, goal: usize) -> Option<GridPath> {
    if grid.is_blocked(start) || grid.is_blocked(goal) {
        return None;
    }
    let h = grid.resolution();
    let goal_c = grid.coords(goal);
    let heuristic = |cell: usize| {
        let c = grid.coords(cell);
        let d: f64 = (0..3)
            .map(|a| {
                let x = c[a] as f64 - goal_c[a] as f64;
                x * x
            })
            .sum();
        d.sqrt() * h
    };
    let n = grid.len();
    let mut g = vec![f64::INFINITY; n];
    let mut parent = vec![u32::MAX; n];
    let mut closed = vec![false; n];
    let mut open = BinaryHeap::new();
    g[start] = 0.0;
    open.push(Open {
        f: heuristic(start),
        g: 0.0,
        cell: start,
    });
    while let Some(Open { g: gc, cell, .. }) = open.pop() {
        if closed[cell] {
            continue;
        }
        closed[cell] = true;
        if cell == goal {
            let mut cells = vec![goal];
            let mut c = goal;
            while c != start {
                c = parent[c] as usize;
                cells.push(c);
            }
            cells.reverse();
            let length = path_length(grid, &cells);
            return Some(GridPath { cells, length });
        }
        for a in 0..ACTIONS.len() {
            let Some(next) = grid.free_step(cell, a) else {
                continue;
            };
            if closed[next] {
                continue;
            }
            let cand = gc + action_length(a) * h;
            if cand < g[next] {
                g[next] = cand;
                parent[next] = cell as u32;
                open.push(Open {
                    f: cand + heuristic(next),
                    g: cand,
                    cell: next,
                });
            }
        }
    }
    None
}

/// Length of a path of neighbouring cells, m, summed in a fixed way (counts of face,
/// edge and corner moves times h, √2 h, √3 h) so equal paths give equal bits.
pub fn path_length(grid: &Grid, cells: &[usize]) -> f64 {
    let mut counts = [0u64; 3];
    for w in cells.windows(2) {
        let (a, b) = (grid.coords(w[0]), grid.coords(w[1]));
        let changed = (0..3).filter(|&i| a[i] != b[i]).count();
        if changed > 0 {
            counts[changed - 1] += 1;
        }
    }
    grid.resolution()
        * (counts[0] as f64
            + counts[1] as f64 * std::f64::consts::SQRT_2
            + counts[2] as f64 * 3f64.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Exhaustive Dijkstra (O(V²), no heap, no heuristic): the reference.
    fn dijkstra(grid: &Grid, start: usize, goal: usize) -> Option<f64> {
        let n = grid.len();
        let mut dist = vec![f64::INFINITY; n];
        let mut done = vec![false; n];
        dist[start] = 0.0;
        loop {
            let mut best = None;
            for c in 0..n {
                if !done[c] && dist[c].is_finite() && best.is_none_or(|b: usize| dist[c] < dist[b])
                {
                    best = Some(c);
                }
            }
            let c = best?;
            if c == goal {
                return Some(dist[c]);
            }
            done[c] = true;
            for a in 0..26 {
                if let Some(nx) = grid.free_step(c, a) {
                    dist[nx] = dist[nx].min(dist[c] + action_length(a) * grid.resolution());
                }
            }
        }
    }

    fn is_valid_path(grid: &Grid, p: &GridPath, start: usize, goal: usize) -> bool {
        p.cells.first() == Some(&start)
            && p.cells.last() == Some(&goal)
            && p.cells.iter().all(|&c| !grid.is_blocked(c))
            && p.cells
                .windows(2)
                .all(|w| (0..26).any(|a| grid.step(w[0], a) == Some(w[1])))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// Property "A* is optimal": on random small grids the A* path length equals
        /// the exhaustive Dijkstra distance, both agree on reachability, and the A* path
        /// is a chain of free neighbouring cells from start to goal.
        #[test]
        fn astar_equals_dijkstra(
            nx in 2usize..7, ny in 2usize..7, nz in 1usize..5,
            density in 0.0f64..0.45, bits in proptest::collection::vec(0.0f64..1.0, 6 * 6 * 4),
            s in 0usize..1000, g in 0usize..1000, h in 0.25f64..2.0,
        ) {
            let n = nx * ny * nz;
            let mut blocked: Vec<bool> = (0..n).map(|i| bits[i] < density).collect();
            let (start, goal) = (s % n, g % n);
            blocked[start] = false;
            blocked[goal] = false;
            let grid = Grid::from_occupancy([nx, ny, nz], h, blocked);
            let a = shortest_path(&grid, start, goal);
            let d = dijkstra(&grid, start, goal);
            match (a, d) {
                (None, None) => {}
                (Some(p), Some(len)) => {
                    prop_assert!((p.length - len).abs() <= 1e-9 * (1.0 + len), "A* {} vs Dijkstra {len}", p.length);
                    prop_assert!(is_valid_path(&grid, &p, start, goal));
                }
                (a, d) => prop_assert!(false, "reachability differs: A* {a:?}, Dijkstra {d:?}"),
            }
        }
    }

    #[test]
    fn open_grid_path_is_the_octile_distance() {
        let grid = Grid::from_occupancy([8, 6, 4], 1.0, vec![false; 8 * 6 * 4]);
        let p = shortest_path(&grid, grid.index([0, 0, 0]), grid.index([7, 5, 3])).unwrap();
        // sorted deltas (7, 5, 3): 2 face + 2 edge + 3 corner moves.
        let want = 2.0 + 2.0 * 2f64.sqrt() + 3.0 * 3f64.sqrt();
        assert!((p.length - want).abs() < 1e-12);
    }

    #[test]
    fn walled_off_goal_is_unreachable() {
        let dims = [5, 5, 1];
        let blocked = (0..25).map(|i| i % 5 == 2).collect();
        let grid = Grid::from_occupancy(dims, 1.0, blocked);
        assert!(shortest_path(&grid, 0, 4).is_none());
    }
}
