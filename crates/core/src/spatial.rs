//! A uniform spatial grid over points, for "every pair within r" and "every point near
//! q" queries: linear in the number of points at bounded density, plus a sort that is
//! close to linear when the grid is rebuilt for the same points a moment later.
//!
//! The grid is rebuilt for each set of points (one frame of a show, one tick of the
//! simulator): each included point gets the integer key ⌊p / c⌋ of its cubic cell of
//! side c ≥ r; the points are sorted by (key, index), so there is no hashing and the
//! result does not depend on any iteration order. Two points within r of each other lie
//! in the same or in adjacent cells, so a pair query scans each occupied cell against
//! itself and its 13 "forward" neighbours (the half of the 26 that come after it in key
//! order). Cells are found by cursors that only move forward through the sorted cell
//! list: offsetting a key by a constant keeps the lexicographic order.
//!
//! Distances are [`distance`], computed the same way everywhere, and a pair is within
//! r when `distance(a, b) <= r` (inclusive). Points with a non-finite coordinate are
//! skipped: they are never within any distance of anything.
//!
//! Floating point: the key cell c is the requested radius enlarged by a relative 10⁻¹²
//! plus 4 ε max|coordinate|, which bounds the rounding of `p / c` and of the distance so
//! that a pair whose computed distance is ≤ r never lands two cells apart, for any
//! finite coordinates (negative, 10³⁰⁰, exactly on cell borders). The same bound keeps
//! |key| ≤ 2⁵¹, so keys never saturate or overflow.

use crate::Vec3;

/// Distance between two points, metres: √(dx² + dy² + dz²), evaluated in this order,
/// without fused multiply-adds, so that every caller gets the same bits (and
/// `distance(a, b) == distance(b, a)` exactly).
#[inline]
pub fn distance(a: &Vec3, b: &Vec3) -> f64 {
    let dx = a.x - b.x;
    let dy = a.y - b.y;
    let dz = a.z - b.z;
    (dx * dx + dy * dy + dz * dz).sqrt()
}

/// Integer cell coordinates (kx, ky, kz); |k| ≤ 2⁵¹ for included points.
type CellKey = [i64; 3];

/// Sort key of a point that is not in the grid (filtered out or non-finite): after all
/// real keys.
const EXCLUDED: CellKey = [i64::MAX; 3];

/// One occupied cell: its key and its points `start..end` in the sorted arrays.
#[derive(Debug, Clone, Copy)]
struct Cell {
    key: CellKey,
    start: u32,
    end: u32,
}

/// Forward neighbour columns (dx, dy) whose three cells dz = −1, 0, 1 all come after
/// the cell itself in key order; the column (0, 0) contributes only dz = +1, handled
/// apart.
const FORWARD_COLUMNS: [[i64; 2]; 4] = [[0, 1], [1, -1], [1, 0], [1, 1]];

/// Uniform grid over a set of points with reusable buffers (no allocation once warm).
///
/// Usage: [`SpatialGrid::rebuild`] with the points, the radius and a filter, then
/// [`SpatialGrid::for_each_pair`], [`SpatialGrid::pairs`] or [`SpatialGrid::for_each_near`].
#[derive(Debug, Clone, Default)]
pub struct SpatialGrid {
    /// Query radius r, metres.
    radius: f64,
    /// Key cell side c ≥ r, metres.
    cell: f64,
    /// (key, index) of every input point, sorted; excluded points sort last and are
    /// cut off after sorting. Kept across rebuilds: the previous order of a moving set
    /// is nearly sorted, which the stable sort exploits.
    order: Vec<(CellKey, u32)>,
    /// Number of included points (the prefix of `order` in the grid).
    included: usize,
    /// Positions in sorted order, for locality in the pair scan.
    sorted: Vec<Vec3>,
    /// Occupied cells in key order.
    cells: Vec<Cell>,
    /// Cell index of each input point (`u32::MAX` when it is not in the grid).
    cell_of: Vec<u32>,
    /// Per cell, the cells of its 3 × 3 neighbour columns: for column (dx, dy) in
    /// [`NEAR_COLUMNS`] order, the range of cell indices with keys (x+dx, y+dy, z−1..=z+1).
    columns: Vec<[(u32, u32); 9]>,
    /// Whether `cell_of` and `columns` belong to the last rebuild
    /// ([`SpatialGrid::rebuild`], not [`SpatialGrid::rebuild_for_pairs`]).
    indexed: bool,
}

/// The 9 columns (dx, dy) around a cell, in the order `for_each_near` visits them.
const NEAR_COLUMNS: [(i64, i64); 9] = [
    (-1, -1),
    (-1, 0),
    (-1, 1),
    (0, -1),
    (0, 0),
    (0, 1),
    (1, -1),
    (1, 0),
    (1, 1),
];

impl SpatialGrid {
    /// An empty grid (no points, radius 0).
    pub fn new() -> Self {
        Self::default()
    }

    /// Rebins `points` for queries of radius `radius` (metres, inclusive), keeping the
    /// points whose index passes `include` and whose coordinates are all finite. A
    /// negative or NaN radius makes every query empty; an infinite one puts every point
    /// in one cell (all pairs). Also indexes each point's neighbour cells for
    /// [`SpatialGrid::for_each_near_point`].
    ///
    /// Indices are `u32`; points beyond index `u32::MAX` are ignored.
    pub fn rebuild(&mut self, points: &[Vec3], radius: f64, include: impl FnMut(usize) -> bool) {
        self.rebuild_for_pairs(points, radius, include);
        self.index_neighbours();
    }

    /// [`SpatialGrid::rebuild`] without the per-point neighbour index: the same pairs,
    /// near points and cells, for a caller that never asks around its own points (the
    /// index costs more than the rest of a rebuild when most cells hold one point).
    /// [`SpatialGrid::for_each_near_point`] still gives the same calls, by searching the
    /// point's cell first.
    pub fn rebuild_for_pairs(
        &mut self,
        points: &[Vec3],
        radius: f64,
        mut include: impl FnMut(usize) -> bool,
    ) {
        self.indexed = false;
        let n = points.len().min(u32::MAX as usize);
        self.radius = radius;
        let mut max_abs = 0.0f64;
        for p in &points[..n] {
            if is_finite(p) {
                max_abs = max_abs.max(p.x.abs()).max(p.y.abs()).max(p.z.abs());
            }
        }
        // Rounding bound (module docs): c ≥ r (1 + 10⁻¹²) + 4 ε M.
        let r = if radius >= 0.0 { radius } else { 0.0 };
        let mut cell = r * (1.0 + 1e-12) + 4.0 * f64::EPSILON * max_abs;
        if cell <= 0.0 {
            // r = 0 and every point at the origin: any positive cell works.
            cell = 1.0;
        }
        self.cell = cell;

        if self.order.len() != n {
            self.order.clear();
            self.order.extend((0..n as u32).map(|i| (EXCLUDED, i)));
        }
        // `order` always holds all n indices: excluded ones sort to its tail.
        for entry in &mut self.order {
            let i = entry.1 as usize;
            let p = &points[i];
            entry.0 = if is_finite(p) && include(i) {
                [key(p.x, cell), key(p.y, cell), key(p.z, cell)]
            } else {
                EXCLUDED
            };
        }
        // Stable sort on a total order (key, index): the result is the same whatever the
        // previous order was; a nearly sorted input (the same points a moment later)
        // sorts in close to linear time.
        self.order.sort();
        self.included = self.order.partition_point(|e| e.0 != EXCLUDED);

        self.sorted.clear();
        self.sorted.extend(
            self.order[..self.included]
                .iter()
                .map(|&(_, i)| points[i as usize]),
        );
        self.cells.clear();
        let mut start = 0usize;
        while start < self.included {
            let k = self.order[start].0;
            let mut end = start + 1;
            while end < self.included && self.order[end].0 == k {
                end += 1;
            }
            self.cells.push(Cell {
                key: k,
                start: start as u32,
                end: end as u32,
            });
            start = end;
        }
    }

    /// The index [`SpatialGrid::for_each_near_point`] reads: each point's cell and,
    /// per cell, its neighbour columns.
    fn index_neighbours(&mut self) {
        let n = self.order.len();
        self.cell_of.clear();
        self.cell_of.resize(n, u32::MAX);
        for (ci, c) in self.cells.iter().enumerate() {
            for s in c.start..c.end {
                self.cell_of[self.order[s as usize].1 as usize] = ci as u32;
            }
        }
        // Neighbour columns by forward-only cursors: offsetting every key by one constant
        // keeps the key order, so each column's bounds only move forward.
        self.columns.clear();
        let cells = &self.cells;
        let mut lo_cur = [0usize; 9];
        let mut hi_cur = [0usize; 9];
        for c in cells {
            let mut ranges = [(0u32, 0u32); 9];
            for (m, &(dx, dy)) in NEAR_COLUMNS.iter().enumerate() {
                let lo = [c.key[0] + dx, c.key[1] + dy, c.key[2] - 1];
                let hi = [lo[0], lo[1], c.key[2] + 1];
                while lo_cur[m] < cells.len() && cells[lo_cur[m]].key < lo {
                    lo_cur[m] += 1;
                }
                hi_cur[m] = hi_cur[m].max(lo_cur[m]);
                while hi_cur[m] < cells.len() && cells[hi_cur[m]].key <= hi {
                    hi_cur[m] += 1;
                }
                ranges[m] = (lo_cur[m] as u32, hi_cur[m] as u32);
            }
            self.columns.push(ranges);
        }
        self.indexed = true;
    }

    /// The side of the grid's cells, metres (at least the radius).
    pub fn cell_side(&self) -> f64 {
        self.cell
    }

    /// Number of points in the most crowded cell (0 for an empty grid).
    pub fn max_cell_len(&self) -> usize {
        self.cells
            .iter()
            .map(|c| (c.end - c.start) as usize)
            .max()
            .unwrap_or(0)
    }

    /// The input indices of the points in the most crowded cell (the first in key order
    /// when several tie), in the grid's order; empty for an empty grid.
    pub fn most_crowded_cell(&self) -> Vec<u32> {
        let mut best: Option<&Cell> = None;
        for c in &self.cells {
            if best.is_none_or(|b| c.end - c.start > b.end - b.start) {
                best = Some(c);
            }
        }
        best.map_or_else(Vec::new, |c| {
            self.order[c.start as usize..c.end as usize]
                .iter()
                .map(|&(_, i)| i)
                .collect()
        })
    }

    /// The query radius of the last rebuild, metres.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Number of points in the grid (included and finite).
    pub fn len(&self) -> usize {
        self.included
    }

    /// Whether the grid holds no point.
    pub fn is_empty(&self) -> bool {
        self.included == 0
    }

    /// Calls `f(i, j, d)` once for every unordered pair of points in the grid with
    /// i < j and d = [`distance`] ≤ radius. The order is deterministic (by cell, then by
    /// position in the cell) but not sorted; [`SpatialGrid::pairs`] sorts.
    pub fn for_each_pair(&self, mut f: impl FnMut(u32, u32, f64)) {
        let r = self.radius;
        if r.is_nan() || r < 0.0 {
            return;
        }
        let cells = &self.cells;
        let mut cursors = [0usize; FORWARD_COLUMNS.len()];
        for (ci, c) in cells.iter().enumerate() {
            // The cell against itself.
            for a in c.start..c.end {
                for b in a + 1..c.end {
                    self.visit(a, b, r, &mut f);
                }
            }
            // Column (0, 0): only the cell right above, which is the next cell in key
            // order when occupied.
            if let Some(next) = cells.get(ci + 1) {
                let [x, y, z] = c.key;
                if next.key == [x, y, z + 1] {
                    self.visit_cells(c, next, r, &mut f);
                }
            }
            for (col, cursor) in FORWARD_COLUMNS.iter().zip(cursors.iter_mut()) {
                let lo = [c.key[0] + col[0], c.key[1] + col[1], c.key[2] - 1];
                let hi = [lo[0], lo[1], c.key[2] + 1];
                while *cursor < cells.len() && cells[*cursor].key < lo {
                    *cursor += 1;
                }
                let mut k = *cursor;
                while k < cells.len() && cells[k].key <= hi {
                    self.visit_cells(c, &cells[k], r, &mut f);
                    k += 1;
                }
            }
        }
    }

    /// Every pair of [`SpatialGrid::for_each_pair`] as (i, j, distance), sorted by
    /// (i, j); `out` is cleared first.
    pub fn pairs(&self, out: &mut Vec<(u32, u32, f64)>) {
        out.clear();
        self.for_each_pair(|i, j, d| out.push((i, j, d)));
        out.sort_unstable_by_key(|&(i, j, _)| (i, j));
    }

    /// Calls `f(i, d)` for every point i in the grid with d = [`distance`]`(q, p_i)` ≤
    /// radius, in a deterministic order (by cell). Nothing when `q` is not finite.
    pub fn for_each_near(&self, q: &Vec3, mut f: impl FnMut(u32, f64)) {
        let r = self.radius;
        if r.is_nan() || r < 0.0 || !is_finite(q) {
            return;
        }
        let kq = [
            key(q.x, self.cell),
            key(q.y, self.cell),
            key(q.z, self.cell),
        ];
        // A point within r of q has |q| ≤ M + r, hence |q| / c ≤ 2⁵¹ + 1 (module docs):
        // a larger key means nothing is near, and skipping it avoids key overflow.
        if kq.iter().any(|k| k.abs() > 1i64 << 52) {
            return;
        }
        for dx in -1..=1 {
            for dy in -1..=1 {
                let lo = [kq[0] + dx, kq[1] + dy, kq[2] - 1];
                let hi = [lo[0], lo[1], kq[2] + 1];
                let mut k = self.cells.partition_point(|c| c.key < lo);
                while k < self.cells.len() && self.cells[k].key <= hi {
                    let c = &self.cells[k];
                    for s in c.start..c.end {
                        let d = distance(q, &self.sorted[s as usize]);
                        if d <= r {
                            f(self.order[s as usize].1, d);
                        }
                    }
                    k += 1;
                }
            }
        }
    }

    /// [`SpatialGrid::for_each_near`] around point `i` of the last rebuild (itself
    /// included, at distance 0), with the same calls in the same order but no search:
    /// the point's cell and its neighbour columns were found when the grid was built.
    /// Nothing when point `i` is not in the grid.
    pub fn for_each_near_point(&self, points: &[Vec3], i: usize, mut f: impl FnMut(u32, f64)) {
        if !self.indexed {
            // Built for pairs: the point is in the grid when its cell lists it, and its
            // neighbour columns are then those the search visits.
            let Some(q) = points.get(i).filter(|q| is_finite(q)) else {
                return;
            };
            let kq = [
                key(q.x, self.cell),
                key(q.y, self.cell),
                key(q.z, self.cell),
            ];
            let c = self.cells.partition_point(|c| c.key < kq);
            let listed = self.cells.get(c).is_some_and(|c| {
                c.key == kq
                    && self.order[c.start as usize..c.end as usize]
                        .iter()
                        .any(|&(_, j)| j as usize == i)
            });
            if listed {
                self.for_each_near(q, f);
            }
            return;
        }
        let r = self.radius;
        let Some(&ci) = self.cell_of.get(i) else {
            return;
        };
        if ci == u32::MAX || r.is_nan() || r < 0.0 {
            return;
        }
        let q = &points[i];
        for &(a, b) in &self.columns[ci as usize] {
            for c in &self.cells[a as usize..b as usize] {
                for s in c.start..c.end {
                    let d = distance(q, &self.sorted[s as usize]);
                    if d <= r {
                        f(self.order[s as usize].1, d);
                    }
                }
            }
        }
    }

    #[inline(always)]
    fn visit_cells(&self, a: &Cell, b: &Cell, r: f64, f: &mut impl FnMut(u32, u32, f64)) {
        for s in a.start..a.end {
            for t in b.start..b.end {
                self.visit(s, t, r, f);
            }
        }
    }

    /// Sorted slots s and t: report the pair when within r.
    #[inline(always)]
    fn visit(&self, s: u32, t: u32, r: f64, f: &mut impl FnMut(u32, u32, f64)) {
        let (a, b) = (&self.sorted[s as usize], &self.sorted[t as usize]);
        let (dx, dy, dz) = (a.x - b.x, a.y - b.y, a.z - b.z);
        let d2 = dx * dx + dy * dy + dz * dz;
        // Most candidates are clearly out: skip their square root. The factor covers
        // the rounding of r² and of the root, so no pair with `distance <= r` is lost.
        if d2 > r * r * (1.0 + 8.0 * f64::EPSILON) {
            return;
        }
        let d = d2.sqrt();
        if d <= r {
            let i = self.order[s as usize].1;
            let j = self.order[t as usize].1;
            if i < j { f(i, j, d) } else { f(j, i, d) }
        }
    }
}

/// Every unordered pair (i, j, d) of finite `points` with i < j and [`distance`] d ≤
/// `radius`, sorted by (i, j), into `out` (cleared first). Convenience over
/// [`SpatialGrid`]; reuse a grid to avoid its allocations.
pub fn pairs_within(points: &[Vec3], radius: f64, out: &mut Vec<(u32, u32, f64)>) {
    let mut grid = SpatialGrid::new();
    grid.rebuild(points, radius, |_| true);
    grid.pairs(out);
}

#[inline]
fn is_finite(p: &Vec3) -> bool {
    p.x.is_finite() && p.y.is_finite() && p.z.is_finite()
}

/// ⌊x / c⌋ as an integer. |key| ≤ 2⁵¹ for the grid's own points (module docs); the
/// cast saturates for query points far outside, which the caller rejects.
#[inline]
fn key(x: f64, cell: f64) -> i64 {
    (x / cell).floor() as i64
}

#[cfg(test)]
mod tests {
    //! Contract: the grid reports exactly the pairs (and near points) that brute force
    //! finds, with the same distances, in (i, j) order.
    use super::*;
    use proptest::prelude::*;

    fn brute_pairs(points: &[Vec3], r: f64) -> Vec<(u32, u32, f64)> {
        let mut out = Vec::new();
        for i in 0..points.len() {
            for j in i + 1..points.len() {
                if !is_finite(&points[i]) || !is_finite(&points[j]) {
                    continue;
                }
                let d = distance(&points[i], &points[j]);
                if d <= r {
                    out.push((i as u32, j as u32, d));
                }
            }
        }
        out
    }

    /// Coordinates drawn mostly from integer multiples of a small step (so that many
    /// points sit exactly on cell borders and exactly r apart), plus arbitrary values.
    fn coord(cell: f64) -> impl Strategy<Value = f64> {
        prop_oneof![
            (-6i32..6).prop_map(move |k| k as f64 * cell),
            (-12i32..12).prop_map(move |k| k as f64 * cell * 0.5),
            -10.0f64..10.0,
        ]
    }

    fn cloud() -> impl Strategy<Value = (Vec<Vec3>, f64)> {
        prop_oneof![Just(1.0f64), Just(3.0), Just(0.1), Just(0.7)].prop_flat_map(|r| {
            (
                prop::collection::vec(
                    (coord(r), coord(r), coord(r)).prop_map(|(x, y, z)| Vec3::new(x, y, z)),
                    0..60,
                ),
                Just(r),
            )
        })
    }

    proptest! {
        /// Property "grid == brute force": same pairs, same distances, (i, j) order,
        /// with points on cell borders and at distance exactly r.
        #[test]
        fn pairs_equal_brute_force((points, r) in cloud()) {
            let mut out = Vec::new();
            pairs_within(&points, r, &mut out);
            prop_assert_eq!(out, brute_pairs(&points, r));
        }

        /// Property "grid == brute force far from the origin": the same with the cloud
        /// translated by a large offset (rounding at large magnitudes).
        #[test]
        fn pairs_equal_brute_force_offset((points, r) in cloud(), off in prop_oneof![Just(1e6), Just(-3e9), Just(1e15), Just(7e17)]) {
            let moved: Vec<Vec3> = points.iter().map(|p| p + Vec3::new(off, -off, off * 0.5)).collect();
            let mut out = Vec::new();
            pairs_within(&moved, r, &mut out);
            prop_assert_eq!(out, brute_pairs(&moved, r));
        }

        /// Property "near a grid point == near its position": the precomputed
        /// neighbour columns (or, after `rebuild_for_pairs`, the search of the point's
        /// cell) give the same calls, in the same order, as the search, for every point
        /// (in the grid or filtered out), also far from the origin; and both rebuilds
        /// give the same pairs.
        #[test]
        fn near_point_equals_near_query((points, r) in cloud(), off in prop_oneof![Just(0.0), Just(-3e9), Just(7e17)]) {
            let moved: Vec<Vec3> = points.iter().map(|p| p + Vec3::new(off, -off, off * 0.5)).collect();
            let mut pairs = Vec::new();
            for indexed in [true, false] {
                let mut grid = SpatialGrid::new();
                if indexed {
                    grid.rebuild(&moved, r, |i| i % 4 != 3);
                } else {
                    grid.rebuild_for_pairs(&moved, r, |i| i % 4 != 3);
                }
                for (i, p) in moved.iter().enumerate() {
                    let mut by_point = Vec::new();
                    grid.for_each_near_point(&moved, i, |j, d| by_point.push((j, d)));
                    let mut by_query = Vec::new();
                    if i % 4 != 3 {
                        grid.for_each_near(p, |j, d| by_query.push((j, d)));
                    }
                    prop_assert_eq!(by_point, by_query, "point {} (indexed: {})", i, indexed);
                }
                let mut out = Vec::new();
                grid.pairs(&mut out);
                pairs.push(out);
            }
            prop_assert_eq!(&pairs[0], &pairs[1]);
        }

        /// Property "near query == brute force" for query points in and around the cloud.
        #[test]
        fn near_equals_brute_force((points, r) in cloud(), q in (-12.0f64..12.0, -12.0f64..12.0, -12.0f64..12.0)) {
            let q = Vec3::new(q.0, q.1, q.2);
            let mut grid = SpatialGrid::new();
            grid.rebuild(&points, r, |i| i % 3 != 1);
            let mut got = Vec::new();
            grid.for_each_near(&q, |i, d| got.push((i, d)));
            got.sort_by_key(|&(i, _)| i);
            let want: Vec<(u32, f64)> = points.iter().enumerate()
                .filter(|(i, p)| i % 3 != 1 && is_finite(p))
                .map(|(i, p)| (i as u32, distance(&q, p)))
                .filter(|&(_, d)| d <= r)
                .collect();
            prop_assert_eq!(got, want);
        }
    }

    #[test]
    fn filter_and_non_finite_points_are_skipped() {
        let points = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.5, 0.0, 0.0),
            Vec3::new(f64::NAN, 0.0, 0.0),
            Vec3::new(0.0, f64::INFINITY, 0.0),
            Vec3::new(0.0, 0.5, 0.0),
        ];
        let mut grid = SpatialGrid::new();
        grid.rebuild(&points, 1.0, |i| i != 1);
        assert_eq!(grid.len(), 2);
        let mut out = Vec::new();
        grid.pairs(&mut out);
        assert_eq!(out, vec![(0, 4, 0.5)]);
    }

    #[test]
    fn extreme_coordinates_and_radii() {
        let big = 1e300;
        let points = [
            Vec3::new(big, -big, big),
            Vec3::new(big, -big, big),
            Vec3::new(-big, big, -big),
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(f64::MAX, f64::MAX, f64::MAX),
        ];
        for r in [0.0, 1.0, 1e10, 1e300, f64::INFINITY] {
            let mut out = Vec::new();
            pairs_within(&points, r, &mut out);
            assert_eq!(out, brute_pairs(&points, r), "r = {r}");
        }
        for r in [-1.0, f64::NAN] {
            let mut out = Vec::new();
            pairs_within(&points, r, &mut out);
            assert!(out.is_empty());
        }
        // Coincident points at the origin with radius 0.
        let mut out = Vec::new();
        pairs_within(
            &[Vec3::zeros(), Vec3::zeros(), -Vec3::zeros()],
            0.0,
            &mut out,
        );
        assert_eq!(out, vec![(0, 1, 0.0), (0, 2, 0.0), (1, 2, 0.0)]);
    }

    #[test]
    fn rounding_at_a_cell_border() {
        // Computed distance exactly r, yet ⌊x / r⌋ is −1 and 1: two cells apart without
        // the cell's rounding margin.
        let points = [Vec3::new(-5e-324, 0.0, 0.0), Vec3::new(0.1, 0.0, 0.0)];
        assert!((0.1f64 / 0.1).floor() - (-5e-324f64 / 0.1).floor() == 2.0);
        let mut out = Vec::new();
        pairs_within(&points, 0.1, &mut out);
        assert_eq!(out, vec![(0, 1, 0.1)]);
    }

    #[test]
    fn rebuild_reuses_order_without_changing_results() {
        // A lattice moved step by step: the same results as a fresh grid each time.
        let base: Vec<Vec3> = (0..125)
            .map(|k| Vec3::new((k % 5) as f64, ((k / 5) % 5) as f64, (k / 25) as f64) * 1.5)
            .collect();
        let mut grid = SpatialGrid::new();
        let mut a = Vec::new();
        let mut b = Vec::new();
        for step in 0..20 {
            let off = Vec3::new(0.37, -0.21, 0.05) * step as f64;
            let points: Vec<Vec3> = base
                .iter()
                .enumerate()
                .map(|(k, p)| p + off + Vec3::new(0.0, 0.0, 0.01 * (k % 7) as f64 * step as f64))
                .collect();
            grid.rebuild(&points, 1.6, |k| k % 11 != step % 11);
            grid.pairs(&mut a);
            let kept: Vec<Vec3> = points
                .iter()
                .enumerate()
                .map(|(k, p)| {
                    if k % 11 != step % 11 {
                        *p
                    } else {
                        Vec3::repeat(f64::NAN)
                    }
                })
                .collect();
            b = brute_pairs(&kept, 1.6);
            assert_eq!(a, b, "step {step}");
        }
        assert!(!b.is_empty());
    }
}
