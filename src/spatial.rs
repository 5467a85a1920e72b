//! TEMPORARY stub until the spatial grid lands.
use crate::Vec3;
/// Grid.
pub struct SpatialGrid {
    _cell: f64,
}
impl SpatialGrid {
    /// new
    pub fn new(cell: f64) -> Self {
        Self { _cell: cell }
    }
    /// pairs
    pub fn pairs_within(
        &mut self,
        points: &[Vec3],
        radius: f64,
        keep: impl Fn(&Vec3) -> bool,
        out: &mut Vec<(u32, u32, f64)>,
    ) {
        for i in 0..points.len() {
            if !keep(&points[i]) {
                continue;
            }
            for j in i + 1..points.len() {
                if !keep(&points[j]) {
                    continue;
                }
                let d = (points[i] - points[j]).norm();
                if d <= radius {
                    out.push((i as u32, j as u32, d));
                }
            }
        }
    }
}
