//! The plan: the leader's time-parametrised B-spline, sampled as P_0(t), and the
//! planner's statistics.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::Vec3;
use crate::geometry::Cylinder;

use super::*;

/// The leader's P_0(t), Ṗ_0(t), P̈_0(t).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathSample {
    /// Position, m, world frame.
    pub p: Vec3,
    /// Velocity, m/s.
    pub v: Vec3,
    /// Acceleration, m/s².
    pub a: Vec3,
}

/// What the grid planner did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannerStats {
    /// The planner that gave the waypoints.
    pub algorithm: Algorithm,
    /// Grid cells per axis.
    pub grid_dims: [usize; 3],
    /// Grid resolution h, m.
    pub resolution_m: f64,
    /// Free cells of the grid.
    pub free_cells: usize,
    /// Exploration seed used.
    pub seed: u64,
    /// Discount factor ζ used.
    pub zeta: f64,
    /// Initial Q-table used.
    pub q_init: QInit,
    /// Training episodes run (0 for A*).
    pub episodes: u64,
    /// Environment steps over all episodes.
    pub steps: u64,
    /// Episodes in which the exploring agent reached the goal.
    pub episodes_reaching_goal: u64,
    /// Fraction of episodes after which the greedy roll-out reached the goal, [0, 1].
    pub greedy_success_rate: f64,
    /// First episode (1-based) after which the greedy roll-out reached the goal.
    pub first_greedy_success: Option<u64>,
    /// Episode (1-based) from which the greedy path length stayed at its final value.
    pub settled_episode: Option<u64>,
    /// Whether the final greedy roll-out reached the goal.
    pub reached_goal: bool,
    /// Length of the Q-learning grid path, m.
    pub q_length_m: Option<f64>,
    /// Length of the A* grid path (the optimum on this grid), m.
    pub astar_length_m: f64,
    /// `q_length_m / astar_length_m`.
    pub ratio: Option<f64>,
    /// Waypoints before pruning collinear points (start, cell centres, goal).
    pub waypoints_before_pruning: usize,
    /// Waypoints after pruning.
    pub waypoints_after_pruning: usize,
    /// Control points of the final spline (after clearance repair).
    pub control_points: usize,
    /// Rounds of control-point insertion the clearance repair needed.
    pub repair_rounds: usize,
}

impl fmt::Display for PlannerStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let d = self.grid_dims;
        let name = match self.algorithm {
            Algorithm::QLearning => "qlearning",
            Algorithm::AStar => "astar",
        };
        writeln!(f, "planner:              {name}")?;
        writeln!(
            f,
            "grid:                 {} × {} × {} cells at {} m ({} free)",
            d[0], d[1], d[2], self.resolution_m, self.free_cells
        )?;
        if self.algorithm == Algorithm::QLearning {
            let init = match self.q_init {
                QInit::Zero => "zero",
                QInit::Optimistic => "optimistic",
            };
            writeln!(
                f,
                "seed, ζ, Q init:      {}, {}, {init}",
                self.seed, self.zeta
            )?;
            writeln!(
                f,
                "episodes:             {} ({} steps)",
                self.episodes, self.steps
            )?;
            writeln!(
                f,
                "greedy success rate:  {:.1} % of episodes (first after episode {}, path settled at {})",
                100.0 * self.greedy_success_rate,
                opt(self.first_greedy_success),
                opt(self.settled_episode)
            )?;
            writeln!(
                f,
                "exploring agent:      reached the goal in {} episodes",
                self.episodes_reaching_goal
            )?;
            writeln!(
                f,
                "greedy roll-out:      {}",
                if self.reached_goal {
                    "reaches the goal"
                } else {
                    "misses the goal"
                }
            )?;
            match self.q_length_m {
                Some(q) => writeln!(f, "Q-learning length:    {q:.3} m")?,
                None => writeln!(f, "Q-learning length:    -")?,
            }
        }
        writeln!(f, "A* length:            {:.3} m", self.astar_length_m)?;
        if let Some(r) = self.ratio {
            writeln!(f, "Q / A* ratio:         {r:.4}")?;
        }
        writeln!(
            f,
            "waypoints:            {} → {} after pruning",
            self.waypoints_before_pruning, self.waypoints_after_pruning
        )?;
        write!(
            f,
            "control points:       {} ({} repair rounds)",
            self.control_points, self.repair_rounds
        )
    }
}

fn opt(v: Option<u64>) -> String {
    v.map_or_else(|| "-".to_string(), |v| v.to_string())
}

/// The leader's timed path: B-spline, time map, the waypoints it came from, and the
/// planner's statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    spline: BSpline,
    time_map: TimeMap,
    waypoints: Vec<[f64; 3]>,
    stats: Option<PlannerStats>,
}

impl Plan {
    /// A plan from its parts; fails when the time map does not cover the spline.
    pub fn new(
        spline: BSpline,
        time_map: TimeMap,
        waypoints: Vec<[f64; 3]>,
        stats: Option<PlannerStats>,
    ) -> Result<Self> {
        let plan = Self {
            spline,
            time_map,
            waypoints,
            stats,
        };
        plan.check().map_err(|e| PlanError::invalid("plan", e))?;
        Ok(plan)
    }

    /// The invariants a plan read from a file must keep.
    pub(crate) fn check(&self) -> std::result::Result<(), String> {
        self.spline.check()?;
        self.time_map.check()?;
        let span = self.spline.u_max() - self.spline.u_min();
        if (span - self.time_map.u_max).abs() > 1e-12 * span.max(1.0) {
            return Err(format!(
                "time map ends at u = {}, the spline at {span}",
                self.time_map.u_max
            ));
        }
        Ok(())
    }

    /// The leader at time `t` (s): before 0 at the start point at rest, after
    /// [`Plan::duration`] at the end point at rest.
    pub fn sample(&self, t: f64) -> PathSample {
        let tp = self.time_map.eval(t);
        let s = self.spline.eval_derivs(self.spline.u_min() + tp.u);
        PathSample {
            p: s.p,
            v: s.d1 * tp.u_dot,
            a: s.d2 * (tp.u_dot * tp.u_dot) + s.d1 * tp.u_ddot,
        }
    }

    /// Duration of the path, s.
    pub fn duration(&self) -> f64 {
        self.time_map.duration()
    }

    /// Arc length of the curve, m (Gauss–Legendre quadrature of |P'(u)|).
    pub fn length(&self) -> f64 {
        // 5-point Gauss–Legendre nodes and weights on [−1, 1].
        const X: [f64; 5] = [
            0.0,
            0.538_469_310_105_683,
            -0.538_469_310_105_683,
            0.906_179_845_938_664,
            -0.906_179_845_938_664,
        ];
        const W: [f64; 5] = [
            0.568_888_888_888_889,
            0.478_628_670_499_366,
            0.478_628_670_499_366,
            0.236_926_885_056_189,
            0.236_926_885_056_189,
        ];
        const PIECES: usize = 8;
        let mut total = 0.0;
        for (_, a, b) in self.spline.span_intervals() {
            let w = (b - a) / PIECES as f64;
            for piece in 0..PIECES {
                let mid = a + (piece as f64 + 0.5) * w;
                for (x, wt) in X.iter().zip(W) {
                    total += wt * 0.5 * w * self.spline.eval_derivs(mid + 0.5 * w * x).d1.norm();
                }
            }
        }
        total
    }

    /// Smallest distance from the curve to any obstacle surface, m, sampled every
    /// [`smooth::CLEARANCE_STEP_M`] or closer (+∞ without obstacles, negative inside one).
    pub fn min_clearance(&self, obstacles: &[Cylinder]) -> f64 {
        smooth::clearance(&self.spline, obstacles, f64::NEG_INFINITY).0
    }

    /// The B-spline P(u).
    pub fn spline(&self) -> &BSpline {
        &self.spline
    }

    /// The time map u(t).
    pub fn time_map(&self) -> &TimeMap {
        &self.time_map
    }

    /// The waypoints the spline was built from (after pruning, before clearance
    /// repair), m.
    pub fn waypoints(&self) -> &[[f64; 3]] {
        &self.waypoints
    }

    /// The planner's statistics (`None` for explicit waypoints).
    pub fn stats(&self) -> Option<&PlannerStats> {
        self.stats.as_ref()
    }

    /// A readable report: the planner statistics, then spline length, duration and
    /// minimum clearance to `obstacles`.
    pub fn report(&self, obstacles: &[Cylinder]) -> String {
        let mut out = String::new();
        if let Some(s) = &self.stats {
            out.push_str(&s.to_string());
            out.push('\n');
        } else {
            out.push_str(&format!(
                "path:                 {} explicit waypoints\n",
                self.waypoints.len()
            ));
        }
        let clear = self.min_clearance(obstacles);
        out.push_str(&format!(
            "spline:               degree {}, {} control points, length {:.3} m\n",
            self.spline.degree(),
            self.spline.control_points().len(),
            self.length()
        ));
        out.push_str(&format!("duration:             {:.3} s\n", self.duration()));
        if clear.is_finite() {
            out.push_str(&format!("minimum clearance:    {clear:.3} m"));
        } else {
            out.push_str("minimum clearance:    - (no obstacles)");
        }
        out
    }
}
