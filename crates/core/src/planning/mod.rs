//! The virtual leader's path P_0(t) (docs/design.md §4): occupancy grid, Q-learning or A*,
//! pruned waypoints, clamped B-spline, clearance repair and time parametrisation.
//!
//! [`make_plan`] is the one entry point. Without a `[planner]` section the spline runs
//! over the scenario's explicit `leader.waypoints`; with one:
//!
//! 1. [`grid::Grid`] over the airspace at resolution h, obstacles inflated by the margin;
//! 2. [`astar::shortest_path`], always, as the optimal baseline (and the path itself
//!    when `algorithm = "astar"`);
//! 3. [`qlearning::QLearner`] trains and its greedy roll-out gives the cells
//!    (`algorithm = "qlearning"`); a roll-out that misses the goal is an error carrying
//!    the training statistics;
//! 4. start point, cell centres, goal point; collinear points pruned; segments longer
//!    than [`smooth::MAX_SEGMENT_CELLS`] cells split evenly (points on the segments);
//! 5. [`smooth::safe_spline`]: the B-spline over those control points, with points
//!    inserted where it cuts a corner until its clearance is ≥ the margin;
//! 6. [`timing::TimeMap`]: u(t) keeping |Ṗ_0| ≤ v_max and |P̈_0| ≤ a_max.
//!
//! On ζ, α and the Q-table start (measured with `planning::bench`, release build;
//! numbers in the `planner` docs of the scenarios and in the project README):
//!
//! - With the paper's ζ = 0.8 and a step cost the goal reward is worth 0.8^n after n
//!   steps, so the optimum of the discounted problem saves step cost early and pays it
//!   late instead of taking the shortest path: solved exactly by value iteration
//!   ([`qlearning::QLearner::solve_exactly`]), its greedy path is 1.158 × the A* length
//!   on `config/city.toml` (1.253 × with a 0.5 m margin). No number of episodes brings
//!   ζ = 0.8 to the 1.05 target there; ζ = 0.99 gives 1.004 and ζ = 1 (undiscounted;
//!   the task is episodic, so the return is R_goal − c·length) the shortest path itself.
//! - From a zero Q-table with α = 0.1, ζ = 0.8 the greedy roll-out does not reach the
//!   goal on the paper's map after 3 000 or 30 000 episodes (the exploring agent does);
//!   on the city map the exploring agent never reaches it in 3 000 episodes.
//! - `q_init = "optimistic"` (an upper bound of the optimal value from the obstacle-free
//!   geometry, which leaves the optimum unchanged) keeps the paper's α and ζ and reaches
//!   the A* length on the paper's map from the first episode.
//! - The grid is deterministic, so α = 1 is exact; with ζ = 1 and the optimistic start
//!   the greedy path on the city map settles on the A* optimum (ratio 1.0000) after
//!   ≈ 37 700 episodes for five seeds, where with α = 0.1 the greedy roll-out still
//!   misses the goal after 100 000 episodes.
//!
//! The paper's values stay the defaults; [`PlannerStats`] states the ratio to A* on
//! every run.

pub mod astar;
pub mod bspline;
mod config;
pub mod file;
pub mod grid;
mod plan;
pub mod qlearning;
pub mod smooth;
pub mod timing;
mod validate;

pub use config::*;
pub use plan::*;
pub use validate::*;

use std::path::PathBuf;

use crate::Vec3;
use crate::geometry::{Airspace, Cylinder};
use bspline::BSpline;
use grid::Grid;
use timing::TimeMap;

/// Why a plan could not be made, loaded or written.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// A configuration value is out of range; `field` is its dotted path.
    #[error("{field}: {message}")]
    Invalid {
        /// Dotted path of the field, e.g. `planner.resolution_m`.
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// No collision-free grid path joins start and goal.
    #[error(
        "planner.goal: no collision-free path from planner.start {start:?} to planner.goal {goal:?} \
         on the {} × {} × {} grid ({free} of {cells} cells free); move start or goal, or lower \
         planner.margin_m or planner.resolution_m",
        dims[0], dims[1], dims[2]
    )]
    Unreachable {
        /// Start point, m.
        start: [f64; 3],
        /// Goal point, m.
        goal: [f64; 3],
        /// Grid cells per axis.
        dims: [usize; 3],
        /// Free cells.
        free: usize,
        /// All cells.
        cells: usize,
    },
    /// The greedy Q-learning roll-out does not reach the goal after training.
    #[error(
        "planner.episodes: the greedy Q-learning roll-out does not reach the goal after {} episodes \
         (the exploring agent reached it in {} of them); raise planner.episodes or planner.max_steps, \
         or see planner.zeta and planner.q_init\n{stats}",
        stats.episodes, stats.episodes_reaching_goal
    )]
    NotConverged {
        /// The training statistics.
        stats: Box<PlannerStats>,
    },
    /// The clearance repair could not keep the curve `margin_m` away from obstacles.
    #[error(
        "planner.margin_m: no B-spline with clearance ≥ {margin_m} m found (best {clearance_m:.4} m \
         after {rounds} rounds, {control_points} control points)"
    )]
    NoSafeCurve {
        /// Smallest clearance of the last curve, m.
        clearance_m: f64,
        /// Required clearance, m.
        margin_m: f64,
        /// Repair rounds run.
        rounds: usize,
        /// Control points of the last curve.
        control_points: usize,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A plan file is not a plan of a supported version, or it is damaged.
    #[error("{}: {reason}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

impl PlanError {
    /// An [`PlanError::Invalid`] for `field`.
    pub fn invalid(field: &str, message: impl Into<String>) -> Self {
        Self::Invalid {
            field: field.to_string(),
            message: message.into(),
        }
    }
}

/// Result of a planning operation.
pub type Result<T> = std::result::Result<T, PlanError>;

/// The leader's plan: the B-spline over `leader.waypoints` when `planner` is `None`,
/// otherwise grid → Q-learning or A* → pruned waypoints → safe B-spline → timing.
/// `seed` is the scenario seed (used when `planner.seed` is unset); `progress(done,
/// total)` is called after every training episode.
pub fn make_plan(
    leader: &LeaderConfig,
    planner: Option<&PlannerConfig>,
    obstacles: &[Cylinder],
    airspace: &Airspace,
    seed: u64,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Plan> {
    validate(leader, planner, obstacles, airspace)?;
    let Some(cfg) = planner else {
        let points: Vec<Vec3> = leader.waypoints.iter().map(|w| Vec3::from(*w)).collect();
        let ctrl = smooth::ensure_min_points(&points, leader.degree + 1);
        let spline = BSpline::clamped_uniform(
            ctrl.iter().map(|p| [p.x, p.y, p.z]).collect(),
            leader.degree,
        )?;
        let time_map = TimeMap::fit(&spline, leader.v_max, leader.a_max)?;
        return Plan::new(spline, time_map, leader.waypoints.clone(), None);
    };
    let seed = cfg.seed.unwrap_or(seed);
    let grid = Grid::new(airspace, obstacles, cfg.resolution_m, cfg.margin_m)?;
    let (start_p, goal_p) = (Vec3::from(cfg.start), Vec3::from(cfg.goal));
    let snap = |field: &str, p: Vec3| -> Result<usize> {
        match grid.cell_of(p) {
            Some(c) if !grid.is_blocked(c) => Ok(c),
            _ => Err(PlanError::invalid(
                field,
                format!("{:?} does not lie in a free grid cell", [p.x, p.y, p.z]),
            )),
        }
    };
    let start = snap("planner.start", start_p)?;
    let goal = snap("planner.goal", goal_p)?;
    let unreachable = || PlanError::Unreachable {
        start: cfg.start,
        goal: cfg.goal,
        dims: grid.dims(),
        free: grid.free_cells(),
        cells: grid.len(),
    };
    let best = astar::shortest_path(&grid, start, goal).ok_or_else(unreachable)?;
    let mut stats = PlannerStats {
        algorithm: cfg.algorithm,
        grid_dims: grid.dims(),
        resolution_m: grid.resolution(),
        free_cells: grid.free_cells(),
        seed,
        zeta: cfg.zeta,
        q_init: cfg.q_init,
        episodes: 0,
        steps: 0,
        episodes_reaching_goal: 0,
        greedy_success_rate: 0.0,
        first_greedy_success: None,
        settled_episode: None,
        reached_goal: true,
        q_length_m: None,
        astar_length_m: best.length,
        ratio: None,
        waypoints_before_pruning: 0,
        waypoints_after_pruning: 0,
        control_points: 0,
        repair_rounds: 0,
    };
    let cells = match cfg.algorithm {
        Algorithm::AStar => best.cells,
        Algorithm::QLearning => {
            let mut agent = qlearning::QLearner::new(&grid, start, goal, cfg)?;
            let t = agent.train(cfg, seed, progress);
            let path = agent.greedy_path(cfg.max_steps);
            stats.episodes = t.episodes;
            stats.steps = t.steps;
            stats.episodes_reaching_goal = t.episodes_reaching_goal;
            stats.greedy_success_rate = t.greedy_successes as f64 / t.episodes.max(1) as f64;
            stats.first_greedy_success = t.first_greedy_success;
            stats.settled_episode = t.settled_episode;
            stats.reached_goal = path.is_some();
            let Some(path) = path else {
                return Err(PlanError::NotConverged {
                    stats: Box::new(stats),
                });
            };
            let len = astar::path_length(&grid, &path);
            stats.q_length_m = Some(len);
            stats.ratio = Some(len / best.length);
            path
        }
    };
    let mut points = vec![start_p];
    points.extend(cells.iter().map(|&c| grid.center(c)));
    points.push(goal_p);
    let points = smooth::dedupe(&points);
    let pruned = smooth::prune_collinear(&points);
    let even = smooth::split_long(&pruned, smooth::MAX_SEGMENT_CELLS * grid.resolution());
    let (spline, rounds) = smooth::safe_spline(&even, leader.degree, obstacles, cfg.margin_m)?;
    stats.waypoints_before_pruning = points.len();
    stats.waypoints_after_pruning = pruned.len();
    stats.control_points = spline.control_points().len();
    stats.repair_rounds = rounds;
    let time_map = TimeMap::fit(&spline, leader.v_max, leader.a_max)?;
    Plan::new(
        spline,
        time_map,
        pruned.iter().map(|p| [p.x, p.y, p.z]).collect(),
        Some(stats),
    )
}

#[cfg(test)]
mod bench;
#[cfg(test)]
mod tests;
