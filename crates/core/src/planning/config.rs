//! What a scenario says about the leader's path: explicit waypoints and limits
//! ([`LeaderConfig`]), or a grid planner ([`PlannerConfig`]).

use serde::{Deserialize, Serialize};

/// The leader's path without a planner, and the limits of its timing (`[leader]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LeaderConfig {
    /// Explicit B-spline control points (x, y, z), m, world frame; used when the
    /// scenario has no `[planner]` (then at least 2). Default: none.
    pub waypoints: Vec<[f64; 3]>,
    /// B-spline degree l, 2..=5 (3: C² at the knots).
    pub degree: usize,
    /// Speed limit of the leader |Ṗ_0|, m/s (2.0).
    pub v_max: f64,
    /// Acceleration limit of the leader |P̈_0|, m/s² (1.0).
    pub a_max: f64,
    /// Desired yaw ψ^d of the show, degrees (0.0).
    pub yaw_deg: f64,
}

impl Default for LeaderConfig {
    fn default() -> Self {
        Self {
            waypoints: Vec::new(),
            degree: 3,
            v_max: 2.0,
            a_max: 1.0,
            yaw_deg: 0.0,
        }
    }
}

/// Which grid planner gives the leader's waypoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Algorithm {
    /// Tabular Q-learning (the paper).
    #[serde(rename = "qlearning")]
    QLearning,
    /// A* on the same grid (the optimal baseline).
    #[serde(rename = "astar")]
    AStar,
}

/// How the Q-table starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum QInit {
    /// All zeros (the paper is silent; the textbook default).
    #[serde(rename = "zero")]
    Zero,
    /// An upper bound of the optimal return from the obstacle-free geometry (Chebyshev
    /// steps and Euclidean distance to the goal): optimistic initialisation. It leaves
    /// the optimum unchanged and only speeds up exploration.
    #[serde(rename = "optimistic")]
    Optimistic,
}

/// The grid planner (`[planner]`). Defaults are the paper's Table 2 where it has a value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerConfig {
    /// `"qlearning"` (the paper) or `"astar"` ("qlearning").
    #[serde(default = "d::algorithm")]
    pub algorithm: Algorithm,
    /// Leader start point P_0(0) (x, y, z), m, world frame; required.
    pub start: [f64; 3],
    /// Leader goal point (x, y, z), m, world frame; required.
    pub goal: [f64; 3],
    /// Grid resolution h, m (1.0).
    #[serde(default = "d::resolution_m")]
    pub resolution_m: f64,
    /// Obstacle inflation for the grid and the required clearance of the curve, m (0.5 = R_s).
    #[serde(default = "d::margin_m")]
    pub margin_m: f64,
    /// Training episodes (3000).
    #[serde(default = "d::episodes")]
    pub episodes: u64,
    /// Step cap per episode and for the greedy roll-out (2000).
    #[serde(default = "d::max_steps")]
    pub max_steps: u64,
    /// Learning rate α, (0, 1] (0.1, Table 2). The grid is deterministic, so 1 is exact.
    #[serde(default = "d::alpha")]
    pub alpha: f64,
    /// Discount factor ζ, [0, 1] (0.8, Table 2). 1 makes the optimum the shortest path;
    /// below 1 it is not (module docs).
    #[serde(default = "d::zeta")]
    pub zeta: f64,
    /// Exploration rate of the first episode ε_0, [0, 1] (1.0).
    #[serde(default = "d::epsilon_start")]
    pub epsilon_start: f64,
    /// Floor of the exploration rate ε_end, [0, epsilon_start] (0.05).
    #[serde(default = "d::epsilon_end")]
    pub epsilon_end: f64,
    /// Per-episode factor ε_{e+1} = max(ε_end, ε_e · decay), (0, 1] (0.995).
    #[serde(default = "d::epsilon_decay")]
    pub epsilon_decay: f64,
    /// Step cost c in r_act = −c·d, per metre of step, ≥ 0 (1.0).
    #[serde(default = "d::step_cost")]
    pub step_cost: f64,
    /// Goal reward R_goal, > 0 (100.0).
    #[serde(default = "d::goal_reward")]
    pub goal_reward: f64,
    /// Obstacle or out-of-airspace penalty R_obs, ≥ 0 (100.0).
    #[serde(default = "d::obstacle_penalty")]
    pub obstacle_penalty: f64,
    /// Initial Q-table: `"zero"` or `"optimistic"` ("zero"; the paper does not say).
    #[serde(default = "d::q_init")]
    pub q_init: QInit,
    /// Exploration seed; `None` uses the scenario seed (None).
    #[serde(default)]
    pub seed: Option<u64>,
}

/// Serde defaults of [`PlannerConfig`].
mod d {
    use super::{Algorithm, QInit};
    pub fn algorithm() -> Algorithm {
        Algorithm::QLearning
    }
    pub fn resolution_m() -> f64 {
        1.0
    }
    pub fn margin_m() -> f64 {
        0.5
    }
    pub fn episodes() -> u64 {
        3000
    }
    pub fn max_steps() -> u64 {
        2000
    }
    pub fn alpha() -> f64 {
        0.1
    }
    pub fn zeta() -> f64 {
        0.8
    }
    pub fn epsilon_start() -> f64 {
        1.0
    }
    pub fn epsilon_end() -> f64 {
        0.05
    }
    pub fn epsilon_decay() -> f64 {
        0.995
    }
    pub fn step_cost() -> f64 {
        1.0
    }
    pub fn goal_reward() -> f64 {
        100.0
    }
    pub fn obstacle_penalty() -> f64 {
        100.0
    }
    pub fn q_init() -> super::QInit {
        QInit::Zero
    }
}

impl PlannerConfig {
    /// A planner from `start` to `goal` (m) with every other field at its default.
    pub fn new(start: [f64; 3], goal: [f64; 3]) -> Self {
        Self {
            algorithm: d::algorithm(),
            start,
            goal,
            resolution_m: d::resolution_m(),
            margin_m: d::margin_m(),
            episodes: d::episodes(),
            max_steps: d::max_steps(),
            alpha: d::alpha(),
            zeta: d::zeta(),
            epsilon_start: d::epsilon_start(),
            epsilon_end: d::epsilon_end(),
            epsilon_decay: d::epsilon_decay(),
            step_cost: d::step_cost(),
            goal_reward: d::goal_reward(),
            obstacle_penalty: d::obstacle_penalty(),
            q_init: d::q_init(),
            seed: None,
        }
    }
}
