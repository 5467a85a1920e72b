//! Geometry shared by the plant, the planner, the shows and the analysis: vertical
//! cylindrical obstacles, the airspace box, and `[f64; 3]` arrays as vectors. A leaf:
//! it depends on nothing else of the crate.

use serde::{Deserialize, Serialize};

use crate::Vec3;

/// Convert a `[f64; 3]` config array into a vector.
pub fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

/// A vertical cylindrical obstacle of finite height.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cylinder {
    /// Axis position (x, y), m, world frame.
    pub center: [f64; 2],
    /// Radius, m (0.8).
    pub radius: f64,
    /// Bottom of the cylinder, m (0.0).
    #[serde(default)]
    pub z_min: f64,
    /// Top of the cylinder, m (12.0).
    pub z_max: f64,
}

impl Cylinder {
    /// Nearest point of the solid cylinder's surface to `p` and the unit outward
    /// normal there. The signed clearance is `(p - point) · normal`, negative inside.
    pub fn nearest_surface(&self, p: Vec3) -> (Vec3, Vec3) {
        let (cx, cy) = (self.center[0], self.center[1]);
        let (dx, dy) = (p.x - cx, p.y - cy);
        let r = (dx * dx + dy * dy).sqrt();
        // Horizontal unit direction from the axis; +x on the axis itself (a fixed,
        // deterministic choice for a degenerate case).
        let (ux, uy) = if r > 0.0 {
            (dx / r, dy / r)
        } else {
            (1.0, 0.0)
        };
        let inside_z = p.z >= self.z_min && p.z <= self.z_max;
        if inside_z && r <= self.radius {
            // Inside: the nearest of the side wall and the two caps.
            let to_side = self.radius - r;
            let to_top = self.z_max - p.z;
            let to_bottom = p.z - self.z_min;
            if to_side <= to_top && to_side <= to_bottom {
                let point = Vec3::new(cx + ux * self.radius, cy + uy * self.radius, p.z);
                return (point, Vec3::new(ux, uy, 0.0));
            }
            if to_top <= to_bottom {
                return (Vec3::new(p.x, p.y, self.z_max), Vec3::z());
            }
            return (Vec3::new(p.x, p.y, self.z_min), -Vec3::z());
        }
        let z = p.z.clamp(self.z_min, self.z_max);
        let rr = r.min(self.radius);
        let point = Vec3::new(cx + ux * rr, cy + uy * rr, z);
        let diff = p - point;
        let n = diff.norm();
        let normal = if n > 0.0 {
            diff / n
        } else {
            Vec3::new(ux, uy, 0.0)
        };
        (point, normal)
    }

    /// Whether `p` is certainly farther than `d` (≥ 0) from the cylinder: a cheap test
    /// on squared horizontal distance and height, with a margin far above rounding, so
    /// that a point it passes would also be found farther than `d` by
    /// [`Cylinder::nearest_surface`]. Lets callers skip the exact computation.
    pub fn surely_farther_than(&self, p: Vec3, d: f64) -> bool {
        let margin = 1e-6 * (1.0 + d + self.radius + p.abs().max());
        let reach = self.radius + d + margin;
        let (dx, dy) = (p.x - self.center[0], p.y - self.center[1]);
        dx * dx + dy * dy > reach * reach
            || p.z > self.z_max + d + margin
            || p.z < self.z_min - d - margin
    }

    /// Signed distance from `p` to the cylinder surface, m (negative inside).
    pub fn signed_distance(&self, p: Vec3) -> f64 {
        let (point, normal) = self.nearest_surface(p);
        (p - point).dot(&normal)
    }
}

/// The airspace box the show may use.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Airspace {
    /// Lower corner (x, y, z), m.
    pub min: [f64; 3],
    /// Upper corner (x, y, z), m.
    pub max: [f64; 3],
}

impl Airspace {
    /// Whether `p` lies inside the box (boundary included).
    pub fn contains(&self, p: Vec3) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Property: the cheap "surely farther" test never skips an obstacle the exact
        /// clearance puts within d, including points on the border of the test.
        #[test]
        fn surely_farther_never_skips_a_near_obstacle(
            x in -20.0f64..20.0, y in -20.0f64..20.0, z in -5.0f64..25.0,
            radius in 0.1f64..5.0, d in 0.0f64..6.0, snap in any::<bool>(),
        ) {
            let o = Cylinder { center: [1.0, -2.0], radius, z_min: 0.0, z_max: 15.0 };
            // Some points exactly d from the side wall, where rounding matters most.
            let p = if snap {
                let h = Vec3::new(x - 1.0, y + 2.0, 0.0);
                let u = if h.norm() > 0.0 { h / h.norm() } else { Vec3::x() };
                Vec3::new(1.0 + u.x * (radius + d), -2.0 + u.y * (radius + d), z.clamp(0.0, 15.0))
            } else {
                Vec3::new(x, y, z)
            };
            let (point, normal) = o.nearest_surface(p);
            let clearance = (p - point).dot(&normal);
            if o.surely_farther_than(p, d) {
                prop_assert!(clearance > d, "skipped at clearance {} ≤ {}", clearance, d);
            }
        }
    }
}
