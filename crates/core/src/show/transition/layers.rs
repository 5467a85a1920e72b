//! Takeoff and landing from a home grid tighter than the minimum distance: the drones
//! climb to layers d_min apart in height, the highest layer first (docs/design.md §9).
//!
//! Drones closer than d_min on the ground may not be closer than d_min above the
//! minimum navigation altitude. Each drone gets a layer ℓ: the smallest not used by an
//! earlier drone (in drone order) within d_min of it horizontally, so two drones of a
//! layer stand ≥ d_min apart and climb side by side. Layer ℓ climbs to
//! `altitude + ℓ·d_min`, all layers in one move of T (the top layer's shortest), layer
//! L − 1 leaving first and layer ℓ leaving at δ_ℓ, the smallest multiple of the time
//! quantum at which it stays d_min below layer ℓ + 1 whenever it is above the floor.
//! A drone of layer ℓ is then ≥ d_min below every drone of every higher layer (the
//! gaps add up), and on the ground or in its own layer's plane otherwise; once
//! everybody has arrived the layers are d_min apart. The landing is the same motion
//! reversed in time, lowest layer first. A home grid spaced ≥ d_min has one layer: the
//! synchronised climb.

use super::{TIME_QUANTUM_S, min_move_duration, quantise_up};
use crate::Vec3;
use crate::show::check::Limits;
use crate::show::track::quintic;

/// A takeoff from the homes to their layers.
#[derive(Debug, Clone, PartialEq)]
pub struct Layers {
    /// Where each drone is when the takeoff ends (its home raised to its layer), m.
    pub targets: Vec<Vec3>,
    /// The layer of each drone (0: the takeoff altitude).
    pub layer: Vec<usize>,
    /// Departure delay of each drone's climb, s.
    pub delays: Vec<f64>,
    /// Duration of every drone's climb, s.
    pub move_s: f64,
    /// From the first departure to the last arrival, s.
    pub span_s: f64,
    /// Number of layers.
    pub layers: usize,
}

impl Layers {
    /// Drone i's descent delay in a landing of the same layers: the takeoff reversed.
    pub fn landing_delay(&self, i: usize) -> f64 {
        self.span_s - self.move_s - self.delays[i]
    }
}

/// The layers of a takeoff from `homes` to `altitude_m` above them, within `limits`
/// less their design margin.
pub fn takeoff(homes: &[Vec3], altitude_m: f64, limits: &Limits) -> Layers {
    let d_min = limits.min_distance_m;
    let layer = assign_layers(homes, d_min);
    let layers = layer.iter().copied().max().map_or(1, |m| m + 1);
    let height = |l: usize| altitude_m + l as f64 * d_min;
    let design = limits.for_design();
    // One T for the climb and, reversed, the descent: the slower of the two limits.
    let top = Vec3::new(0.0, 0.0, height(layers - 1));
    let move_s = quantise_up(
        min_move_duration(top, &design)
            .0
            .max(min_move_duration(-top, &design).0),
    )
    .max(TIME_QUANTUM_S);
    let targets: Vec<Vec3> = homes
        .iter()
        .zip(&layer)
        .map(|(h, &l)| h + Vec3::new(0.0, 0.0, height(l)))
        .collect();
    // Ground heights of each layer's drones: the lowest of the upper layer against the
    // highest of the lower one is the tightest case.
    let mut lowest = vec![f64::INFINITY; layers];
    let mut highest = vec![f64::NEG_INFINITY; layers];
    for (h, &l) in homes.iter().zip(&layer) {
        lowest[l] = lowest[l].min(h.z);
        highest[l] = highest[l].max(h.z);
    }
    let mut delay_of = vec![0.0f64; layers];
    for l in (0..layers.saturating_sub(1)).rev() {
        let upper = (lowest[l + 1], height(l + 1), delay_of[l + 1]);
        let lower = (highest[l], height(l));
        delay_of[l] = layer_delay(upper, lower, move_s, limits);
    }
    let delays: Vec<f64> = layer.iter().map(|&l| delay_of[l]).collect();
    let span_s = delay_of[0] + move_s;
    Layers {
        targets,
        layer,
        delays,
        move_s,
        span_s,
        layers,
    }
}

/// The layer of each home: the smallest not used by an earlier home within d_min of it
/// horizontally (greedy colouring in drone order, through the spatial grid: O(N)).
fn assign_layers(homes: &[Vec3], d_min: f64) -> Vec<usize> {
    let flat: Vec<Vec3> = homes.iter().map(|h| Vec3::new(h.x, h.y, 0.0)).collect();
    let mut pairs = Vec::new();
    crate::spatial::pairs_within(&flat, d_min, &mut pairs);
    let close = d_min * (1.0 - 1e-9);
    let mut earlier: Vec<Vec<u32>> = vec![Vec::new(); homes.len()];
    for &(i, j, d) in &pairs {
        if d < close {
            earlier[j as usize].push(i);
        }
    }
    let mut layer = vec![0usize; homes.len()];
    for i in 0..homes.len() {
        let mut used: Vec<usize> = earlier[i].iter().map(|&j| layer[j as usize]).collect();
        used.sort_unstable();
        used.dedup();
        layer[i] = used
            .iter()
            .enumerate()
            .find(|&(k, &l)| k != l)
            .map_or(used.len(), |(k, _)| k);
    }
    layer
}

/// The smallest departure delay (the upper layer's plus a multiple of the quantum)
/// at which a drone climbing from ground `lower.0` by `lower.1` stays d_min below one
/// climbing from `upper.0` by `upper.1` that left at `upper.2`, whenever the lower one
/// is at or above the floor. Leaving when the upper one arrives always works.
fn layer_delay(upper: (f64, f64, f64), lower: (f64, f64), move_s: f64, limits: &Limits) -> f64 {
    let (d_min, floor) = (limits.min_distance_m, limits.min_nav_altitude_m);
    let need = d_min * (1.0 - 1e-9);
    let z = |ground: f64, climb: f64, delay: f64, t: f64| {
        ground + climb * quintic((t - delay) / move_s).0
    };
    let ok = |delay: f64| {
        let gap = |t: f64| {
            let lo = z(lower.0, lower.1, delay, t);
            if lo < floor {
                f64::INFINITY
            } else {
                z(upper.0, upper.1, upper.2, t) - lo
            }
        };
        // Coarse samples over the time both move, then the golden-section minimum
        // around the lowest.
        let (ta, tb) = (delay, upper.2.max(delay) + move_s);
        let (_, best) = super::motion::sampled_min(gap, ta, tb, 256, 48);
        best >= need
    };
    // Leaving later only lowers the lower drone at every instant, so the delays that
    // work are those past one threshold: binary search over the quarter seconds, the
    // last (leaving when the upper one arrives) always working.
    let steps = (move_s / TIME_QUANTUM_S).ceil() as usize;
    let at = |k: usize| upper.2 + k as f64 * TIME_QUANTUM_S;
    let (mut lo, mut hi) = (0usize, steps);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if ok(at(mid)) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    if lo == steps && !ok(at(steps)) {
        upper.2 + move_s
    } else {
        at(lo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(spacing: f64, side: usize) -> Vec<Vec3> {
        (0..side * side)
            .map(|i| {
                Vec3::new(
                    (i % side) as f64 * spacing,
                    (i / side) as f64 * spacing,
                    0.0,
                )
            })
            .collect()
    }

    /// A grid at d_min has one layer and climbs synchronised; at d_min / 2 the greedy
    /// colouring gives the four-colour pattern of a 2 × 2 block, layers d_min apart.
    #[test]
    fn layers_follow_the_spacing() {
        let lim = Limits::default();
        let one = takeoff(&grid(3.0, 6), 10.0, &lim);
        assert_eq!(one.layers, 1);
        assert!(one.delays.iter().all(|&d| d == 0.0));
        let four = takeoff(&grid(1.5, 6), 10.0, &lim);
        assert_eq!(four.layers, 4);
        assert_eq!(&four.layer[..4], &[0, 1, 0, 1]);
        assert_eq!(four.layer[6], 2);
        assert_eq!(four.layer[7], 3);
        for (i, t) in four.targets.iter().enumerate() {
            assert_eq!(t.z, 10.0 + 3.0 * four.layer[i] as f64);
        }
        // Highest layer leaves first, each lower one later.
        let delay = |l: usize| four.delays[four.layer.iter().position(|&x| x == l).unwrap()];
        assert_eq!(delay(3), 0.0);
        assert!(delay(2) > delay(3) && delay(1) > delay(2) && delay(0) > delay(1));
    }

    /// Property "a layered takeoff keeps d_min": sampled densely, no two drones of a
    /// grid at 1–3 m are closer than d_min when both are above the floor.
    #[test]
    fn a_layered_takeoff_keeps_the_minimum_distance() {
        let lim = Limits::default();
        for spacing in [1.0, 1.5, 2.0, 2.5, 2.9] {
            let homes = grid(spacing, 7);
            let l = takeoff(&homes, 8.0, &lim);
            let at = |i: usize, t: f64| {
                let s = quintic((t - l.delays[i]) / l.move_s).0;
                homes[i] + (l.targets[i] - homes[i]) * s
            };
            let mut closest = f64::INFINITY;
            for k in 0..=4000 {
                let t = l.span_s * k as f64 / 4000.0;
                let p: Vec<Vec3> = (0..homes.len()).map(|i| at(i, t)).collect();
                for i in 0..p.len() {
                    for j in i + 1..p.len() {
                        if p[i].z >= lim.min_nav_altitude_m && p[j].z >= lim.min_nav_altitude_m {
                            closest = closest.min((p[i] - p[j]).norm());
                        }
                    }
                }
            }
            assert!(
                closest >= lim.min_distance_m * (1.0 - 1e-6),
                "spacing {spacing}: {closest}"
            );
        }
    }

    /// With a climb limit above the descent limit, one T serves both: the landing (the
    /// takeoff reversed) descends within the descent limit less the margin.
    #[test]
    fn the_reversed_landing_keeps_the_descent_limit() {
        let lim = Limits {
            max_speed_z_mps: 2.0,
            max_speed_z_up_mps: Some(4.0),
            ..Limits::default()
        };
        let l = takeoff(&grid(1.5, 4), 10.0, &lim);
        let top = l.targets.iter().map(|p| p.z).fold(0.0, f64::max);
        let descent = crate::show::track::QUINTIC_PEAK_VEL * top / l.move_s;
        assert!(
            descent <= lim.for_design().max_speed_z_mps + 1e-12,
            "{descent} m/s"
        );
    }
}
