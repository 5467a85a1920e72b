//! Safety and tracking metrics accumulated tick by tick over true states.
//!
//! - separation: minimum distance between drone centres, with the pair and tick;
//! - clearance: minimum signed distance from a drone centre to an obstacle surface;
//! - R_s violations: each time a pair (drone–drone or drone–obstacle) enters d ≤ R_s
//!   counts once, however long it stays;
//! - formation error |P_i − P_i^d| of live drones: RMS after the settling time and over
//!   the whole run, maximum after settling, and the largest at the last tick.

use crate::Vec3;
use crate::config::Cylinder;
use crate::log::{Event, EventKind};

/// Online accumulator of the summary metrics.
#[derive(Debug, Clone)]
pub struct FlightMetrics {
    r_s: f64,
    settle_tick: u64,
    n: usize,
    /// Minimum distance between two drones, m.
    pub min_separation: f64,
    /// The pair and tick of `min_separation`.
    pub min_separation_at: (u32, u32, u64),
    /// Minimum clearance to an obstacle surface, m (infinite without obstacles).
    pub min_clearance: f64,
    /// Drone, obstacle and tick of `min_clearance`.
    pub min_clearance_at: (u32, u32, u64),
    /// Number of entries into d ≤ R_s.
    pub rs_violations: u64,
    /// Ticks during which at least one pair was within R_s.
    pub violation_ticks: u64,
    pair_inside: Vec<bool>,
    obstacle_inside: Vec<bool>,
    settled_sq: f64,
    settled_count: u64,
    whole_sq: f64,
    whole_count: u64,
    /// Largest formation error of a live drone after settling, m.
    pub max_settled_error: f64,
    /// Largest formation error among live drones at the last tick, m.
    pub final_error: f64,
    /// Ticks accumulated.
    pub ticks: u64,
}

impl FlightMetrics {
    /// Metrics for `n` drones and `obstacles` obstacles with safety radius `r_s`;
    /// formation errors before `settle_tick` only count in the whole-run RMS.
    pub fn new(n: usize, obstacles: usize, r_s: f64, settle_tick: u64) -> Self {
        Self {
            r_s,
            settle_tick,
            n,
            min_separation: f64::INFINITY,
            min_separation_at: (0, 0, 0),
            min_clearance: f64::INFINITY,
            min_clearance_at: (0, 0, 0),
            rs_violations: 0,
            violation_ticks: 0,
            pair_inside: vec![false; n * n],
            obstacle_inside: vec![false; n * obstacles],
            settled_sq: 0.0,
            settled_count: 0,
            whole_sq: 0.0,
            whole_count: 0,
            max_settled_error: 0.0,
            final_error: 0.0,
            ticks: 0,
        }
    }

    /// Fold in one tick of true positions; returns the proximity events that began.
    ///
    /// A pair of drones counts while both bodies are in the world (`present`) and at
    /// least one is alive (a live drone must not fly into a fallen or hovering one);
    /// obstacle clearance and formation error count live drones only.
    pub fn update(
        &mut self,
        tick: u64,
        positions: &[Vec3],
        alive: &[bool],
        present: &[bool],
        desired: &[Vec3],
        obstacles: &[Cylinder],
    ) -> Vec<Event> {
        let mut events = Vec::new();
        let mut any_inside = false;
        for i in 0..self.n {
            for j in 0..i {
                if !(present[i] && present[j] && (alive[i] || alive[j])) {
                    self.pair_inside[i * self.n + j] = false;
                    continue;
                }
                let d = (positions[i] - positions[j]).norm();
                if d < self.min_separation {
                    self.min_separation = d;
                    self.min_separation_at = (j as u32, i as u32, tick);
                }
                let inside = d <= self.r_s;
                any_inside |= inside;
                let was = &mut self.pair_inside[i * self.n + j];
                if inside && !*was {
                    self.rs_violations += 1;
                    events.push(Event {
                        tick,
                        kind: EventKind::DroneProximity,
                        drone: Some(j as u32),
                        other: Some(i as u32),
                        detail: format!("drones {j} and {i} {d:.3} m apart (R_s = {})", self.r_s),
                    });
                }
                *was = inside;
            }
            for (k, o) in obstacles.iter().enumerate() {
                if !alive[i] {
                    self.obstacle_inside[i * obstacles.len() + k] = false;
                    continue;
                }
                let d = o.signed_distance(positions[i]);
                if d < self.min_clearance {
                    self.min_clearance = d;
                    self.min_clearance_at = (i as u32, k as u32, tick);
                }
                let inside = d <= self.r_s;
                any_inside |= inside;
                let was = &mut self.obstacle_inside[i * obstacles.len() + k];
                if inside && !*was {
                    self.rs_violations += 1;
                    events.push(Event {
                        tick,
                        kind: EventKind::ObstacleProximity,
                        drone: Some(i as u32),
                        other: Some(k as u32),
                        detail: format!(
                            "drone {i} {d:.3} m from obstacle {k} (R_s = {})",
                            self.r_s
                        ),
                    });
                }
                *was = inside;
            }
        }
        if any_inside {
            self.violation_ticks += 1;
        }

        let mut worst: f64 = 0.0;
        for i in (0..self.n).filter(|&i| alive[i]) {
            let e = (positions[i] - desired[i]).norm();
            worst = worst.max(e);
            self.whole_sq += e * e;
            self.whole_count += 1;
            if tick >= self.settle_tick {
                self.settled_sq += e * e;
                self.settled_count += 1;
                self.max_settled_error = self.max_settled_error.max(e);
            }
        }
        self.final_error = worst;
        self.ticks += 1;
        events
    }

    /// RMS formation error of live drones after the settling time, m (NaN if the run
    /// ended before it).
    pub fn rms_settled(&self) -> f64 {
        (self.settled_sq / self.settled_count as f64).sqrt()
    }

    /// RMS formation error of live drones over the whole run, m.
    pub fn rms_whole(&self) -> f64 {
        (self.whole_sq / self.whole_count as f64).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separation_and_violations_on_a_known_approach() {
        let mut m = FlightMetrics::new(2, 0, 0.5, 0);
        let desired = [Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0)];
        // Two drones approach to 0.4 m (inside R_s), leave, and come back: two entries.
        for (t, gap) in [1.0, 0.6, 0.4, 0.45, 0.8, 0.3, 1.0].iter().enumerate() {
            let p = [Vec3::zeros(), Vec3::new(*gap, 0.0, 0.0)];
            m.update(t as u64, &p, &[true, true], &[true, true], &desired, &[]);
        }
        assert_eq!(m.rs_violations, 2);
        assert_eq!(m.violation_ticks, 3);
        assert!((m.min_separation - 0.3).abs() < 1e-12);
        assert_eq!(m.min_separation_at, (0, 1, 5));
    }

    #[test]
    fn formation_error_counts_live_drones_after_settling() {
        let mut m = FlightMetrics::new(2, 0, 0.1, 2);
        let desired = [Vec3::zeros(), Vec3::new(5.0, 0.0, 0.0)];
        for t in 0..4 {
            // Drone 0 is 3 m off before settling and 1 m off after; drone 1 is dead
            // and 100 m off, which must not count.
            let e0 = if t < 2 { 3.0 } else { 1.0 };
            let p = [Vec3::new(e0, 0.0, 0.0), Vec3::new(105.0, 0.0, 0.0)];
            m.update(t, &p, &[true, false], &[true, true], &desired, &[]);
        }
        assert!((m.rms_settled() - 1.0).abs() < 1e-12);
        assert!((m.rms_whole() - 5.0f64.sqrt()).abs() < 1e-12);
        assert!((m.final_error - 1.0).abs() < 1e-12);
    }

    #[test]
    fn clearance_to_a_cylinder() {
        let o = Cylinder {
            center: [0.0, 0.0],
            radius: 1.0,
            z_min: 0.0,
            z_max: 10.0,
        };
        let mut m = FlightMetrics::new(1, 1, 0.5, 0);
        m.update(
            0,
            &[Vec3::new(2.5, 0.0, 5.0)],
            &[true],
            &[true],
            &[Vec3::zeros()],
            &[o],
        );
        m.update(
            1,
            &[Vec3::new(0.0, 1.2, 5.0)],
            &[true],
            &[true],
            &[Vec3::zeros()],
            &[o],
        );
        assert!((m.min_clearance - 0.2).abs() < 1e-12);
        assert_eq!(m.rs_violations, 1);
    }
}
