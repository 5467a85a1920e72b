//! Measurement harness for the planner (not a test of behaviour): plans a scenario
//! file with overrides from the environment and prints the report, so the numbers in
//! the README come from a real run. Timing is taken outside, around the process:
//!
//! ```text
//! SWARMSHOW_BENCH_CONFIG=config/city.toml SWARMSHOW_BENCH_SET="zeta=1,q_init=optimistic" \
//!   cargo test --release --lib planning::bench -- --ignored --nocapture
//! ```
//!
//! Without a `[planner]` section the scenario's first and last leader waypoints become
//! start and goal. `SWARMSHOW_BENCH_EXACT=1` also solves the same MDP exactly (value
//! iteration) and prints the length of its greedy path: the limit Q-learning converges
//! to with those rewards and that ζ.

use super::*;
use serde::Deserialize;

/// The sections of a scenario file the planner needs (other sections are ignored, so
/// the harness does not depend on the rest of the scenario schema).
#[derive(Deserialize)]
struct Scenario {
    #[serde(default)]
    simulation: Simulation,
    #[serde(default)]
    obstacles: Vec<Cylinder>,
    airspace: Airspace,
    #[serde(default)]
    leader: LeaderConfig,
    planner: Option<PlannerConfig>,
}

#[derive(Deserialize, Default)]
struct Simulation {
    #[serde(default)]
    seed: u64,
}

impl Scenario {
    fn load(path: &std::path::Path) -> std::result::Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
        toml::from_str(&text).map_err(|e| e.to_string())
    }
}

fn apply(cfg: &mut PlannerConfig, set: &str) {
    for kv in set.split(',').filter(|s| !s.trim().is_empty()) {
        let (k, v) = kv.split_once('=').expect("key=value");
        let (k, v) = (k.trim(), v.trim());
        let f = || v.parse::<f64>().expect("number");
        let u = || v.parse::<u64>().expect("integer");
        match k {
            "zeta" => cfg.zeta = f(),
            "alpha" => cfg.alpha = f(),
            "episodes" => cfg.episodes = u(),
            "max_steps" => cfg.max_steps = u(),
            "resolution_m" => cfg.resolution_m = f(),
            "margin_m" => cfg.margin_m = f(),
            "epsilon_start" => cfg.epsilon_start = f(),
            "epsilon_end" => cfg.epsilon_end = f(),
            "epsilon_decay" => cfg.epsilon_decay = f(),
            "step_cost" => cfg.step_cost = f(),
            "goal_reward" => cfg.goal_reward = f(),
            "obstacle_penalty" => cfg.obstacle_penalty = f(),
            "seed" => cfg.seed = Some(u()),
            "q_init" => {
                cfg.q_init = if v == "optimistic" {
                    QInit::Optimistic
                } else {
                    QInit::Zero
                }
            }
            "algorithm" => {
                cfg.algorithm = if v == "astar" {
                    Algorithm::AStar
                } else {
                    Algorithm::QLearning
                }
            }
            other => panic!("unknown override {other}"),
        }
    }
}

#[test]
#[ignore = "measurement harness; run by hand with SWARMSHOW_BENCH_CONFIG"]
fn bench() {
    let Ok(path) = std::env::var("SWARMSHOW_BENCH_CONFIG") else {
        eprintln!("set SWARMSHOW_BENCH_CONFIG");
        return;
    };
    let sc = Scenario::load(std::path::Path::new(&path)).unwrap_or_else(|e| panic!("{e}"));
    let mut cfg = sc.planner.clone().unwrap_or_else(|| {
        let w = &sc.leader.waypoints;
        PlannerConfig::new(w[0], w[w.len() - 1])
    });
    apply(
        &mut cfg,
        &std::env::var("SWARMSHOW_BENCH_SET").unwrap_or_default(),
    );
    let seed = sc.simulation.seed;
    match make_plan(
        &sc.leader,
        Some(&cfg),
        &sc.obstacles,
        &sc.airspace,
        seed,
        &mut |_, _| {},
    ) {
        Ok(plan) => println!("{}\n{}", path, plan.report(&sc.obstacles)),
        Err(e) => println!("{path}: error: {e}"),
    }
    if std::env::var("SWARMSHOW_BENCH_EXACT").is_ok() {
        let grid =
            grid::Grid::new(&sc.airspace, &sc.obstacles, cfg.resolution_m, cfg.margin_m).unwrap();
        let s = grid.cell_of(Vec3::from(cfg.start)).unwrap();
        let g = grid.cell_of(Vec3::from(cfg.goal)).unwrap();
        let best = astar::shortest_path(&grid, s, g).unwrap();
        let mut q = qlearning::QLearner::new(&grid, s, g, &cfg).unwrap();
        let sweeps = q.solve_exactly(1e-13, 100_000);
        match q.greedy_path(cfg.max_steps) {
            Some(p) => {
                let len = astar::path_length(&grid, &p);
                println!(
                    "exact optimum (ζ = {}): {sweeps} sweeps, greedy length {len:.3} m, ratio to A* {:.4}",
                    cfg.zeta,
                    len / best.length
                );
            }
            None => println!(
                "exact optimum (ζ = {}): {sweeps} sweeps, greedy roll-out misses the goal",
                cfg.zeta
            ),
        }
    }
}
