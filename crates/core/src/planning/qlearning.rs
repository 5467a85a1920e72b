//! Tabular Q-learning on the planner's grid (docs/design.md §4, the paper's TD rule
//! Q(s,a) ← Q(s,a) + α [r + ζ max_a' Q(s',a') − Q(s,a)]).
//!
//! Reward r = r_act(d) + r_env(s') with r_act = −c·d for the attempted step length
//! d ∈ {h, √2 h, √3 h}; r_env = +R_goal when s' is the goal (the episode ends, no
//! bootstrap), −R_obs for a move into a blocked cell or out of the grid (the agent
//! stays where it was), 0 otherwise. Exploration is ε-greedy with
//! ε_{e+1} = max(ε_end, ε_e · decay) per episode; the exploration draw of step `k` of
//! episode `e` comes from `KeyedRng::new(seed, Exploration, e, k)`, and greedy ties go
//! to the lowest action index, so training is a pure function of the configuration.
//! The Q-table is one flat `Vec<f64>` of `cells × 26` values.

use super::grid::{ACTIONS, Grid, action_length};
use super::{PlanError, PlannerConfig, QInit, Result};
use crate::rng::{KeyedRng, Purpose};

/// Largest Q-table the planner allocates, bytes (256 MiB ≈ 1.29 million cells).
pub const MAX_Q_TABLE_BYTES: usize = 256 << 20;

const NA: usize = ACTIONS.len();

/// What training did, for the statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct Training {
    /// Episodes run.
    pub episodes: u64,
    /// Environment steps over all episodes.
    pub steps: u64,
    /// Episodes in which the exploring agent reached the goal.
    pub episodes_reaching_goal: u64,
    /// Episodes after which the greedy roll-out reached the goal.
    pub greedy_successes: u64,
    /// First episode (1-based) after which the greedy roll-out reached the goal.
    pub first_greedy_success: Option<u64>,
    /// Episode (1-based) from which the greedy path length stayed at its final value.
    pub settled_episode: Option<u64>,
}

/// A Q-learning agent on one grid, start and goal.
#[derive(Debug, Clone)]
pub struct QLearner<'g> {
    grid: &'g Grid,
    start: usize,
    goal: usize,
    q: Vec<f64>,
    alpha: f64,
    zeta: f64,
    step_cost: f64,
    goal_reward: f64,
    obstacle_penalty: f64,
    /// Visit stamps of the greedy roll-out (loop detection without clearing).
    stamp: Vec<u32>,
    epoch: u32,
}

/// Bytes of the Q-table for a grid of `cells` cells.
pub fn q_table_bytes(cells: usize) -> f64 {
    cells as f64 * NA as f64 * std::mem::size_of::<f64>() as f64
}

impl<'g> QLearner<'g> {
    /// A fresh agent; the table starts as `cfg.q_init` says. Refuses grids whose table
    /// would exceed [`MAX_Q_TABLE_BYTES`].
    pub fn new(grid: &'g Grid, start: usize, goal: usize, cfg: &PlannerConfig) -> Result<Self> {
        let bytes = q_table_bytes(grid.len());
        if bytes > MAX_Q_TABLE_BYTES as f64 {
            let d = grid.dims();
            return Err(PlanError::invalid(
                "planner.resolution_m",
                format!(
                    "the {} × {} × {} grid needs a {:.0} MiB Q-table, more than the limit of {} MiB; \
                     use a coarser resolution",
                    d[0],
                    d[1],
                    d[2],
                    bytes / (1u64 << 20) as f64,
                    MAX_Q_TABLE_BYTES >> 20
                ),
            ));
        }
        let mut me = Self {
            grid,
            start,
            goal,
            q: vec![0.0; grid.len() * NA],
            alpha: cfg.alpha,
            zeta: cfg.zeta,
            step_cost: cfg.step_cost,
            goal_reward: cfg.goal_reward,
            obstacle_penalty: cfg.obstacle_penalty,
            stamp: vec![0; grid.len()],
            epoch: 0,
        };
        if cfg.q_init == QInit::Optimistic {
            me.init_optimistic();
        }
        Ok(me)
    }

    /// Q(s, a) starts at the one-step look-ahead r(s, a) + ζ V̂(s') on the grid, where
    /// V̂ bounds the optimal value from above using the obstacle-free geometry alone:
    /// reaching the goal from x takes at least k steps (Chebyshev distance in cells),
    /// each at least h long and together at least the Euclidean distance D, so
    /// V*(x) ≤ V̂(x) = ζ^{k−1} R_goal − c·max(h (1−ζ^k)/(1−ζ), ζ^{k−1} D) (the second
    /// term only while R_goal ≥ c·D, where it bounds every longer path too). Moves out
    /// of the grid or into obstacles start at their real penalty, so a greedy roll-out
    /// never follows an untried bump. The fixed point, hence the learned policy, does
    /// not depend on the initial values.
    fn init_optimistic(&mut self) {
        let h = self.grid.resolution();
        let gc = self.grid.coords(self.goal);
        let dims = self.grid.dims();
        let kmax = dims.iter().max().copied().unwrap_or(1) + 2;
        // ζ^k by repeated multiplication: exact and the same on every platform.
        let mut pow = vec![1.0f64; kmax + 1];
        for k in 1..=kmax {
            pow[k] = pow[k - 1] * self.zeta;
        }
        let (c, r, z) = (self.step_cost, self.goal_reward, self.zeta);
        let v_hat = |x: usize| -> f64 {
            let xc = self.grid.coords(x);
            let delta: [f64; 3] = std::array::from_fn(|i| (xc[i] as f64 - gc[i] as f64).abs());
            let k = delta.iter().fold(0.0f64, |m, &v| m.max(v)) as usize;
            if k == 0 {
                return 0.0;
            }
            let dist = (delta[0] * delta[0] + delta[1] * delta[1] + delta[2] * delta[2]).sqrt() * h;
            let zk1 = pow[k - 1];
            let steps_cost = if z < 1.0 {
                h * (1.0 - pow[k]) / (1.0 - z)
            } else {
                h * k as f64
            };
            let cost = if r >= c * dist {
                steps_cost.max(zk1 * dist)
            } else {
                steps_cost
            };
            zk1 * r - c * cost
        };
        let values: Vec<f64> = (0..self.grid.len()).map(v_hat).collect();
        for s in 0..self.grid.len() {
            for a in 0..NA {
                let (n, rew, done) = self.transition(s, a);
                self.q[s * NA + a] = if done { rew } else { rew + z * values[n] };
            }
        }
    }

    /// The Q-table, `cells × 26`, row-major by cell.
    pub fn table(&self) -> &[f64] {
        &self.q
    }

    /// The greedy action in `s` (ties to the lowest index).
    fn greedy(&self, s: usize) -> usize {
        let row = &self.q[s * NA..(s + 1) * NA];
        let mut best = 0;
        for a in 1..NA {
            if row[a] > row[best] {
                best = a;
            }
        }
        best
    }

    fn max_q(&self, s: usize) -> f64 {
        self.q[s * NA..(s + 1) * NA]
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// One environment step: (next state, reward, episode over).
    fn transition(&self, s: usize, a: usize) -> (usize, f64, bool) {
        let act = -self.step_cost * action_length(a) * self.grid.resolution();
        match self.grid.free_step(s, a) {
            None => (s, act - self.obstacle_penalty, false),
            Some(n) if n == self.goal => (n, act + self.goal_reward, true),
            Some(n) => (n, act, false),
        }
    }

    /// Runs `cfg.episodes` episodes of at most `cfg.max_steps` steps, seeded by `seed`,
    /// calling `progress(done, total)` after each episode.
    pub fn train(
        &mut self,
        cfg: &PlannerConfig,
        seed: u64,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Training {
        let mut t = Training {
            episodes: 0,
            steps: 0,
            episodes_reaching_goal: 0,
            greedy_successes: 0,
            first_greedy_success: None,
            settled_episode: None,
        };
        let mut eps = cfg.epsilon_start;
        let mut last_len: Option<u64> = None;
        for e in 0..cfg.episodes {
            let mut s = self.start;
            for k in 0..cfg.max_steps {
                let mut rng = KeyedRng::new(seed, Purpose::Exploration, e as u32, k);
                let a = if rng.uniform() < eps {
                    rng.below(NA as u64) as usize
                } else {
                    self.greedy(s)
                };
                let (n, r, done) = self.transition(s, a);
                let target = if done {
                    r
                } else {
                    r + self.zeta * self.max_q(n)
                };
                let q = &mut self.q[s * NA + a];
                *q += self.alpha * (target - *q);
                t.steps += 1;
                s = n;
                if done {
                    t.episodes_reaching_goal += 1;
                    break;
                }
            }
            eps = (eps * cfg.epsilon_decay).max(cfg.epsilon_end);
            t.episodes = e + 1;
            let len = self
                .greedy_path(cfg.max_steps)
                .map(|p| super::astar::path_length(self.grid, &p).to_bits());
            if len.is_some() {
                t.greedy_successes += 1;
                t.first_greedy_success.get_or_insert(e + 1);
            }
            if len != last_len || t.settled_episode.is_none() {
                t.settled_episode = Some(e + 1);
            }
            last_len = len;
            progress(e + 1, cfg.episodes);
        }
        if last_len.is_none() {
            t.settled_episode = None;
        }
        t
    }

    /// The greedy roll-out from the start: the cells to the goal, or `None` when it
    /// loops, bumps into a wall (it then stays, which is a loop) or exceeds `max_steps`.
    pub fn greedy_path(&mut self, max_steps: u64) -> Option<Vec<usize>> {
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.stamp.iter_mut().for_each(|s| *s = 0);
            self.epoch = 1;
        }
        let mut s = self.start;
        let mut cells = vec![s];
        self.stamp[s] = self.epoch;
        for _ in 0..max_steps {
            let (n, _, done) = self.transition(s, self.greedy(s));
            if done {
                cells.push(n);
                return Some(cells);
            }
            if self.stamp[n] == self.epoch {
                return None;
            }
            self.stamp[n] = self.epoch;
            cells.push(n);
            s = n;
        }
        None
    }

    /// Replaces the table by the exact optimum Q* of the same MDP (value iteration by
    /// Gauss–Seidel sweeps in cell order until the largest change is below `tol`, at most
    /// `max_sweeps` sweeps); returns the sweeps used. A diagnostic: the greedy path of Q*
    /// is what Q-learning converges to with these rewards and this ζ.
    pub fn solve_exactly(&mut self, tol: f64, max_sweeps: usize) -> usize {
        for sweep in 1..=max_sweeps {
            let mut change = 0.0f64;
            for s in 0..self.grid.len() {
                if s == self.goal || self.grid.is_blocked(s) {
                    continue;
                }
                for a in 0..NA {
                    let (n, r, done) = self.transition(s, a);
                    let v = if done {
                        r
                    } else {
                        r + self.zeta * self.max_q(n)
                    };
                    change = change.max((v - self.q[s * NA + a]).abs());
                    self.q[s * NA + a] = v;
                }
            }
            if change < tol {
                return sweep;
            }
        }
        max_sweeps
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::astar;

    fn cfg() -> PlannerConfig {
        PlannerConfig::new([0.0; 3], [0.0; 3])
    }

    /// A 12 × 10 × 3 grid with a wall across x = 6 that has a gap at large y.
    fn wall_grid() -> (Grid, usize, usize) {
        let dims = [12, 10, 3];
        let mut blocked = vec![false; 12 * 10 * 3];
        for k in 0..3 {
            for j in 0..7 {
                blocked[6 + 12 * (j + 10 * k)] = true;
            }
        }
        let g = Grid::from_occupancy(dims, 1.0, blocked);
        let (s, goal) = (g.index([1, 1, 1]), g.index([10, 1, 1]));
        (g, s, goal)
    }

    fn collision_free(g: &Grid, cells: &[usize]) -> bool {
        cells.iter().all(|&c| !g.is_blocked(c))
            && cells
                .windows(2)
                .all(|w| (0..26).any(|a| g.step(w[0], a) == Some(w[1])))
    }

    #[test]
    fn learns_a_collision_free_path_on_a_small_map() {
        let (g, s, goal) = wall_grid();
        let mut c = cfg();
        c.episodes = 400;
        let mut q = QLearner::new(&g, s, goal, &c).unwrap();
        let t = q.train(&c, 11, &mut |_, _| {});
        let path = q
            .greedy_path(c.max_steps)
            .expect("greedy roll-out reaches the goal");
        assert!(collision_free(&g, &path));
        assert_eq!(*path.last().unwrap(), goal);
        let a = astar::shortest_path(&g, s, goal).unwrap();
        let ratio = astar::path_length(&g, &path) / a.length;
        assert!(ratio >= 1.0 - 1e-12);
        assert!(t.greedy_successes > 0 && t.episodes == 400);
        eprintln!(
            "paper ζ: ratio {ratio:.4}, settled at {:?}",
            t.settled_episode
        );
    }

    #[test]
    fn optimistic_start_with_zeta_one_finds_the_shortest_path() {
        let (g, s, goal) = wall_grid();
        let mut c = cfg();
        c.zeta = 1.0;
        c.alpha = 1.0;
        c.q_init = QInit::Optimistic;
        c.episodes = 300;
        let mut q = QLearner::new(&g, s, goal, &c).unwrap();
        q.train(&c, 3, &mut |_, _| {});
        let path = q.greedy_path(c.max_steps).unwrap();
        let a = astar::shortest_path(&g, s, goal).unwrap();
        let ratio = astar::path_length(&g, &path) / a.length;
        assert!(collision_free(&g, &path));
        assert!(ratio <= 1.05, "ratio {ratio}");
    }

    #[test]
    fn optimistic_values_bound_the_optimum() {
        let (g, s, goal) = wall_grid();
        for zeta in [0.8, 0.95, 1.0] {
            let mut c = cfg();
            c.zeta = zeta;
            c.q_init = QInit::Optimistic;
            let q0 = QLearner::new(&g, s, goal, &c).unwrap().table().to_vec();
            let mut exact = QLearner::new(&g, s, goal, &c).unwrap();
            exact.solve_exactly(1e-12, 10_000);
            for cell in 0..g.len() {
                if g.is_blocked(cell) || cell == goal {
                    continue;
                }
                for a in 0..NA {
                    if g.free_step(cell, a).is_some() {
                        let (b, v) = (q0[cell * NA + a], exact.table()[cell * NA + a]);
                        assert!(
                            b >= v - 1e-9,
                            "ζ={zeta} cell {cell} a {a}: bound {b} < Q* {v}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn training_is_a_pure_function_of_the_seed() {
        let (g, s, goal) = wall_grid();
        let mut c = cfg();
        c.episodes = 50;
        let run = |seed| {
            let mut q = QLearner::new(&g, s, goal, &c).unwrap();
            q.train(&c, seed, &mut |_, _| {});
            q.table().iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        };
        assert_eq!(run(5), run(5));
        assert_ne!(run(5), run(6));
    }

    #[test]
    fn progress_reports_every_episode() {
        let (g, s, goal) = wall_grid();
        let mut c = cfg();
        c.episodes = 7;
        let mut q = QLearner::new(&g, s, goal, &c).unwrap();
        let mut seen = Vec::new();
        q.train(&c, 1, &mut |d, t| seen.push((d, t)));
        assert_eq!(seen, (1..=7).map(|d| (d, 7)).collect::<Vec<_>>());
    }
}
