//! The planner's 3D occupancy grid over the airspace box (docs/design.md §4).
//!
//! Cell (i, j, k) is the cube of side h centred at `min + ((i, j, k) + ½) h`; the grid
//! has ⌊extent / h⌋ cells per axis, starting at the box's lower corner, so every cell
//! lies inside the airspace. A cell is blocked when its closed cube meets an obstacle
//! inflated by the margin (radius + margin, z range widened by the margin both ways).
//! Every point of a free cube is then farther than the margin from every obstacle, and
//! so is the straight segment between the centres of two neighbouring free cells,
//! which stays inside the two cubes. The 26 actions move to the face, edge and corner
//! neighbours, with lengths h, √2 h and √3 h.

use super::{PlanError, Result};
use crate::Vec3;
use crate::geometry::{Airspace, Cylinder};

/// Largest grid the planner builds, cells (the A* baseline keeps ≈ 14 bytes per cell).
pub const MAX_GRID_CELLS: usize = 16_000_000;

/// The 26 moves, in a fixed order (ties between equal values go to the lower index):
/// lexicographic in (dx, dy, dz) ∈ {−1, 0, 1}³ without (0, 0, 0).
pub const ACTIONS: [[i8; 3]; 26] = {
    let mut out = [[0i8; 3]; 26];
    let mut n = 0;
    let mut code = 0;
    while code < 27 {
        let d = [
            (code / 9) as i8 - 1,
            ((code / 3) % 3) as i8 - 1,
            (code % 3) as i8 - 1,
        ];
        if !(d[0] == 0 && d[1] == 0 && d[2] == 0) {
            out[n] = d;
            n += 1;
        }
        code += 1;
    }
    out
};

/// Length of action `a` in cell units: 1, √2 or √3.
pub fn action_length(a: usize) -> f64 {
    match ACTIONS[a].iter().filter(|&&d| d != 0).count() {
        1 => 1.0,
        2 => std::f64::consts::SQRT_2,
        _ => 3f64.sqrt(),
    }
}

/// A 3D occupancy grid (cells are indexed `i + nx (j + ny k)`).
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    origin: Vec3,
    h: f64,
    dims: [usize; 3],
    blocked: Vec<bool>,
}

/// Number of cells per axis for `airspace` at resolution `h`, or an error naming
/// `field` (the resolution) when an axis has no cell or the grid is too large.
pub fn grid_dims(airspace: &Airspace, h: f64, field: &str) -> Result<[usize; 3]> {
    if !(h.is_finite() && h > 0.0) {
        return Err(PlanError::invalid(
            field,
            format!("{h} must be finite and > 0 m"),
        ));
    }
    let mut dims = [0usize; 3];
    let mut min_extent = f64::INFINITY;
    for (axis, dim) in dims.iter_mut().enumerate() {
        let extent = airspace.max[axis] - airspace.min[axis];
        if !extent.is_finite() || extent <= 0.0 {
            return Err(PlanError::invalid(
                "airspace",
                format!(
                    "max must exceed min on axis {axis} ({} .. {})",
                    airspace.min[axis], airspace.max[axis]
                ),
            ));
        }
        min_extent = min_extent.min(extent);
        // A tiny tolerance so that an extent that is a multiple of h in decimal still
        // gives the whole number of cells.
        let n = (extent / h * (1.0 + 1e-12)).floor();
        *dim = if n > MAX_GRID_CELLS as f64 {
            MAX_GRID_CELLS + 1
        } else {
            n as usize
        };
    }
    if dims.contains(&0) {
        return Err(PlanError::invalid(
            field,
            format!(
                "{h} m leaves an airspace axis without a cell; allowed range (0, {min_extent}] m"
            ),
        ));
    }
    let cells = dims.iter().map(|&d| d as f64).product::<f64>();
    if cells > MAX_GRID_CELLS as f64 {
        return Err(PlanError::invalid(
            field,
            format!(
                "{h} m gives a grid of {} × {} × {} = {cells:.0} cells, more than the limit of \
                 {MAX_GRID_CELLS}; use a resolution of at least {:.3} m",
                dims[0],
                dims[1],
                dims[2],
                min_resolution(airspace, MAX_GRID_CELLS as f64)
            ),
        ));
    }
    Ok(dims)
}

/// Smallest resolution whose grid has at most `cells` cells (approximately: by volume).
pub(crate) fn min_resolution(airspace: &Airspace, cells: f64) -> f64 {
    let vol: f64 = (0..3).map(|i| airspace.max[i] - airspace.min[i]).product();
    (vol / cells).cbrt() * 1.001
}

/// Whether the closed cube of side `h` centred at `center` meets cylinder `c` inflated
/// by `margin` (radius + margin, z range widened by the margin at both ends).
pub fn cube_meets_inflated(center: Vec3, h: f64, c: &Cylinder, margin: f64) -> bool {
    let half = 0.5 * h;
    if center.z + half < c.z_min - margin || center.z - half > c.z_max + margin {
        return false;
    }
    let r = c.radius + margin;
    let dx = ((c.center[0] - center.x).abs() - half).max(0.0);
    let dy = ((c.center[1] - center.y).abs() - half).max(0.0);
    dx * dx + dy * dy <= r * r
}

impl Grid {
    /// The grid over `airspace` at resolution `h` (m) with obstacles inflated by
    /// `margin` (m).
    pub fn new(airspace: &Airspace, obstacles: &[Cylinder], h: f64, margin: f64) -> Result<Self> {
        let dims = grid_dims(airspace, h, "planner.resolution_m")?;
        let origin = Vec3::new(airspace.min[0], airspace.min[1], airspace.min[2]);
        let mut grid = Self {
            origin,
            h,
            dims,
            blocked: vec![false; dims[0] * dims[1] * dims[2]],
        };
        for c in obstacles {
            grid.block(c, margin);
        }
        Ok(grid)
    }

    fn block(&mut self, c: &Cylinder, margin: f64) {
        let r = c.radius + margin;
        let lo = [c.center[0] - r, c.center[1] - r, c.z_min - margin];
        let hi = [c.center[0] + r, c.center[1] + r, c.z_max + margin];
        // Index ranges of the cubes that meet the inflated bounding box.
        let mut range = [(0usize, 0usize); 3];
        for axis in 0..3 {
            let a = ((lo[axis] - self.origin[axis]) / self.h - 1.0)
                .floor()
                .max(0.0);
            let b = ((hi[axis] - self.origin[axis]) / self.h + 1.0).ceil();
            let b = b.min(self.dims[axis] as f64);
            if b <= a {
                return;
            }
            range[axis] = (a as usize, b as usize);
        }
        for k in range[2].0..range[2].1 {
            for j in range[1].0..range[1].1 {
                for i in range[0].0..range[0].1 {
                    let idx = self.index([i, j, k]);
                    if !self.blocked[idx]
                        && cube_meets_inflated(self.center(idx), self.h, c, margin)
                    {
                        self.blocked[idx] = true;
                    }
                }
            }
        }
    }

    /// Cells per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Resolution h, m.
    pub fn resolution(&self) -> f64 {
        self.h
    }

    /// Total number of cells.
    pub fn len(&self) -> usize {
        self.blocked.len()
    }

    /// Whether the grid has no cell (never true for a grid built by [`Grid::new`]).
    pub fn is_empty(&self) -> bool {
        self.blocked.is_empty()
    }

    /// Number of free cells.
    pub fn free_cells(&self) -> usize {
        self.blocked.iter().filter(|&&b| !b).count()
    }

    /// Flat index of cell (i, j, k).
    pub fn index(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    /// (i, j, k) of a flat index.
    pub fn coords(&self, idx: usize) -> [usize; 3] {
        let i = idx % self.dims[0];
        let j = (idx / self.dims[0]) % self.dims[1];
        let k = idx / (self.dims[0] * self.dims[1]);
        [i, j, k]
    }

    /// Centre of a cell, m.
    pub fn center(&self, idx: usize) -> Vec3 {
        let c = self.coords(idx);
        self.origin + Vec3::new(c[0] as f64 + 0.5, c[1] as f64 + 0.5, c[2] as f64 + 0.5) * self.h
    }

    /// The cell whose cube contains `p` (points on the far faces of the grid snap to the
    /// last cell), or `None` when `p` is outside the grid.
    pub fn cell_of(&self, p: Vec3) -> Option<usize> {
        let mut c = [0usize; 3];
        for axis in 0..3 {
            let x = (p[axis] - self.origin[axis]) / self.h;
            if !(x >= 0.0 && x <= self.dims[axis] as f64) {
                return None;
            }
            c[axis] = (x.floor() as usize).min(self.dims[axis] - 1);
        }
        Some(self.index(c))
    }

    /// Whether a cell is blocked.
    pub fn is_blocked(&self, idx: usize) -> bool {
        self.blocked[idx]
    }

    /// The neighbour reached by action `a`, or `None` when it lies outside the grid.
    pub fn step(&self, idx: usize, a: usize) -> Option<usize> {
        let c = self.coords(idx);
        let mut n = [0usize; 3];
        for axis in 0..3 {
            let v = c[axis] as isize + ACTIONS[a][axis] as isize;
            if v < 0 || v >= self.dims[axis] as isize {
                return None;
            }
            n[axis] = v as usize;
        }
        Some(self.index(n))
    }

    /// The free neighbour reached by action `a`: `None` outside the grid or blocked.
    pub fn free_step(&self, idx: usize, a: usize) -> Option<usize> {
        self.step(idx, a).filter(|&n| !self.blocked[n])
    }

    /// A grid with explicit occupancy (tests and benchmarks): `blocked[index]`.
    #[cfg(test)]
    pub(crate) fn from_occupancy(dims: [usize; 3], h: f64, blocked: Vec<bool>) -> Self {
        assert_eq!(blocked.len(), dims[0] * dims[1] * dims[2]);
        Self {
            origin: Vec3::zeros(),
            h,
            dims,
            blocked,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn airspace() -> Airspace {
        Airspace {
            min: [0.0, 0.0, 0.0],
            max: [10.0, 8.0, 4.0],
        }
    }

    #[test]
    fn actions_are_the_26_neighbours_with_their_lengths() {
        let mut seen = std::collections::BTreeSet::new();
        for (a, d) in ACTIONS.iter().enumerate() {
            assert!(seen.insert(*d));
            let n2: i32 = d.iter().map(|&x| i32::from(x) * i32::from(x)).sum();
            assert!((action_length(a) - f64::from(n2).sqrt()).abs() < 1e-15);
        }
        assert_eq!(seen.len(), 26);
    }

    #[test]
    fn free_cells_keep_the_margin() {
        let cyl = Cylinder {
            center: [5.0, 4.0],
            radius: 1.0,
            z_min: 0.0,
            z_max: 3.0,
        };
        let margin = 0.5;
        let g = Grid::new(&airspace(), &[cyl], 0.5, margin).unwrap();
        assert_eq!(g.dims(), [20, 16, 8]);
        let mut free = 0;
        for idx in 0..g.len() {
            let c = g.center(idx);
            if g.is_blocked(idx) {
                // Blocked cells really meet the inflated cylinder: some point of the cube
                // is within radius + margin horizontally.
                let dx = ((c.x - 5.0).abs() - 0.25).max(0.0);
                let dy = ((c.y - 4.0).abs() - 0.25).max(0.0);
                assert!(dx * dx + dy * dy <= 1.5 * 1.5 + 1e-12);
            } else {
                free += 1;
                // Every corner of a free cube is farther than the margin.
                for corner in 0..8 {
                    let off = Vec3::new(
                        if corner & 1 == 0 { -0.25 } else { 0.25 },
                        if corner & 2 == 0 { -0.25 } else { 0.25 },
                        if corner & 4 == 0 { -0.25 } else { 0.25 },
                    );
                    assert!(
                        cyl.signed_distance(c + off) > margin,
                        "cell {:?}",
                        g.coords(idx)
                    );
                }
            }
        }
        assert_eq!(free, g.free_cells());
        assert!(free < g.len());
    }

    #[test]
    fn snapping_and_indexing_round_trip() {
        let g = Grid::new(&airspace(), &[], 1.0, 0.0).unwrap();
        for idx in [0, 7, 79, g.len() - 1] {
            assert_eq!(g.index(g.coords(idx)), idx);
            assert_eq!(g.cell_of(g.center(idx)), Some(idx));
        }
        assert_eq!(g.cell_of(Vec3::new(10.0, 8.0, 4.0)), Some(g.len() - 1));
        assert_eq!(g.cell_of(Vec3::new(-0.1, 1.0, 1.0)), None);
        assert_eq!(g.step(0, 0), None);
        assert_eq!(g.step(0, 25), Some(g.index([1, 1, 1])));
    }

    #[test]
    fn resolution_errors_name_the_field() {
        let e = Grid::new(&airspace(), &[], 0.0, 0.5)
            .unwrap_err()
            .to_string();
        assert!(e.contains("planner.resolution_m"), "{e}");
        let e = Grid::new(&airspace(), &[], 20.0, 0.5)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("planner.resolution_m") && e.contains("allowed range"),
            "{e}"
        );
        let e = Grid::new(&airspace(), &[], 1e-3, 0.5)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("planner.resolution_m") && e.contains("limit"),
            "{e}"
        );
    }
}
