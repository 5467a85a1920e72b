//! Contract of `make_plan` and the plan: planned paths are collision-free with
//! clearance ≥ margin along the whole curve, pass through their end points, respect
//! v_max and a_max on dense samples, are C² at the knots, are a pure function of the
//! seed, round-trip through the plan file byte for byte, and bad input is refused with
//! a message that names the field.

use super::*;

/// A 24 m × 12 m × 6 m box with three pillars between start and goal.
fn small_map() -> (Vec<Cylinder>, Airspace) {
    let obstacles = vec![
        Cylinder {
            center: [8.0, 6.0],
            radius: 1.5,
            z_min: 0.0,
            z_max: 6.0,
        },
        Cylinder {
            center: [14.0, 3.5],
            radius: 1.0,
            z_min: 0.0,
            z_max: 6.0,
        },
        Cylinder {
            center: [15.0, 9.0],
            radius: 1.2,
            z_min: 0.0,
            z_max: 4.0,
        },
    ];
    (
        obstacles,
        Airspace {
            min: [0.0, 0.0, 0.0],
            max: [24.0, 12.0, 6.0],
        },
    )
}

fn planner() -> PlannerConfig {
    let mut p = PlannerConfig::new([1.5, 6.2, 2.5], [22.5, 5.5, 3.0]);
    p.episodes = 1500;
    p
}

/// The options that reach the A* optimum on a deterministic grid (see the module docs).
fn tuned() -> PlannerConfig {
    let mut p = planner();
    p.zeta = 1.0;
    p.alpha = 1.0;
    p.q_init = QInit::Optimistic;
    p
}

fn plan_with(p: &PlannerConfig) -> Result<Plan> {
    let (obs, air) = small_map();
    make_plan(
        &LeaderConfig::default(),
        Some(p),
        &obs,
        &air,
        42,
        &mut |_, _| {},
    )
}

fn err_with(p: &PlannerConfig) -> String {
    match plan_with(p) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn planned_path_is_safe_and_within_the_limits() {
    let (obs, _) = small_map();
    let leader = LeaderConfig::default();
    for p in [tuned(), {
        let mut a = planner();
        a.algorithm = Algorithm::AStar;
        a
    }] {
        let plan = plan_with(&p).unwrap();
        let margin = p.margin_m;
        assert!(
            plan.min_clearance(&obs) >= margin,
            "clearance {} < {margin}",
            plan.min_clearance(&obs)
        );
        // End points, at rest.
        let (s0, s1) = (plan.sample(0.0), plan.sample(plan.duration()));
        assert!((s0.p - Vec3::from(p.start)).norm() < 1e-9);
        assert!((s1.p - Vec3::from(p.goal)).norm() < 1e-9);
        for s in [
            s0,
            s1,
            plan.sample(-3.0),
            plan.sample(plan.duration() + 3.0),
        ] {
            assert!(s.v.norm() < 1e-12 && s.a.norm() < 1e-12);
        }
        // Limits on dense samples (every 2 ms, the control period).
        let n = (plan.duration() / 0.002).ceil() as usize;
        let (mut vmax, mut amax) = (0.0f64, 0.0f64);
        for i in 0..=n {
            let s = plan.sample(plan.duration() * i as f64 / n as f64);
            vmax = vmax.max(s.v.norm());
            amax = amax.max(s.a.norm());
        }
        assert!(vmax <= leader.v_max * (1.0 + 1e-9), "speed {vmax}");
        assert!(amax <= leader.a_max * (1.0 + 1e-9), "acceleration {amax}");
        // The leader actually moves at a useful fraction of the limit somewhere.
        assert!(vmax > 0.2 * leader.v_max, "speed {vmax}");
    }
}

#[test]
fn velocity_and_acceleration_are_the_derivatives_of_the_path() {
    let plan = plan_with(&tuned()).unwrap();
    let h = 1e-5;
    let mut t = 0.05;
    while t < plan.duration() {
        let s = plan.sample(t);
        let fd_v = (plan.sample(t + h).p - plan.sample(t - h).p) / (2.0 * h);
        let fd_a = (plan.sample(t + h).v - plan.sample(t - h).v) / (2.0 * h);
        assert!((s.v - fd_v).norm() < 1e-6, "t={t}");
        assert!((s.a - fd_a).norm() < 1e-5, "t={t}");
        t += plan.duration() / 97.0;
    }
}

#[test]
fn planned_spline_is_c2_at_the_knots() {
    let plan = plan_with(&tuned()).unwrap();
    let s = plan.spline();
    let eps = 1e-9;
    for &k in &s.knots()[s.degree() + 1..s.knots().len() - s.degree() - 1] {
        let (a, b) = (s.eval_derivs(k - eps), s.eval_derivs(k + eps));
        assert!((a.p - b.p).norm() < 1e-6);
        assert!((a.d1 - b.d1).norm() < 1e-6, "P' jumps at u = {k}");
        assert!((a.d2 - b.d2).norm() < 1e-5, "P'' jumps at u = {k}");
    }
}

#[test]
fn qlearning_on_a_small_map_reaches_the_goal_and_measures_the_ratio() {
    let plan = plan_with(&tuned()).unwrap();
    let st = plan.stats().unwrap();
    assert!(st.reached_goal);
    let ratio = st.ratio.unwrap();
    // Measured: 1.0000 with ζ = 1, α = 1 and the optimistic start on this map.
    assert!((1.0 - 1e-12..=1.05).contains(&ratio), "ratio {ratio}");
    assert!(st.waypoints_after_pruning < st.waypoints_before_pruning);
    let report = plan.report(&small_map().0);
    for key in [
        "Q / A* ratio",
        "greedy success rate",
        "duration",
        "minimum clearance",
    ] {
        assert!(report.contains(key), "{report}");
    }
}

#[test]
fn paper_defaults_either_plan_a_path_or_say_why() {
    // With α = 0.1, ζ = 0.8 and a zero start the greedy roll-out may miss the goal; it
    // must then fail loudly with the statistics, never return a bad path.
    let (obs, _) = small_map();
    match plan_with(&planner()) {
        Ok(plan) => {
            assert!(plan.stats().unwrap().reached_goal);
            assert!(plan.min_clearance(&obs) >= planner().margin_m);
        }
        Err(PlanError::NotConverged { stats }) => {
            assert!(!stats.reached_goal);
            assert_eq!(stats.episodes, planner().episodes);
        }
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn same_seed_gives_the_same_bytes() {
    let a = plan_with(&tuned()).unwrap().to_bytes().unwrap();
    let b = plan_with(&tuned()).unwrap().to_bytes().unwrap();
    assert_eq!(a, b);
    let back = Plan::from_bytes(&a, std::path::Path::new("mem")).unwrap();
    assert_eq!(back.to_bytes().unwrap(), a);
    // Another seed changes the exploration; the stats record the seed, so the bytes
    // differ even where the path happens to be the same.
    let mut other = tuned();
    other.seed = Some(43);
    assert_ne!(plan_with(&other).unwrap().to_bytes().unwrap(), a);
}

#[test]
fn explicit_waypoints_give_a_spline_through_their_ends() {
    let leader = LeaderConfig {
        waypoints: vec![[0.0, 0.0, 3.0], [10.0, 0.0, 3.0]],
        ..LeaderConfig::default()
    };
    let air = Airspace {
        min: [-1.0, -1.0, 0.0],
        max: [11.0, 1.0, 5.0],
    };
    let plan = make_plan(&leader, None, &[], &air, 0, &mut |_, _| {}).unwrap();
    assert!(plan.stats().is_none());
    assert!((plan.sample(plan.duration()).p - Vec3::new(10.0, 0.0, 3.0)).norm() < 1e-12);
    assert!((plan.length() - 10.0).abs() < 1e-9);
    assert_eq!(plan.spline().control_points().len(), 4);
}

#[test]
fn progress_counts_the_episodes() {
    let (obs, air) = small_map();
    let mut p = tuned();
    p.episodes = 20;
    let mut calls = Vec::new();
    let _ = make_plan(
        &LeaderConfig::default(),
        Some(&p),
        &obs,
        &air,
        1,
        &mut |d, t| calls.push((d, t)),
    );
    assert_eq!(calls.len(), 20);
    assert_eq!(calls.last(), Some(&(20, 20)));
}

// --- bad input -------------------------------------------------------------------

#[test]
fn start_or_goal_inside_an_obstacle_is_refused() {
    let mut p = planner();
    p.start = [8.0, 6.0, 2.0];
    let e = err_with(&p);
    assert!(
        e.contains("planner.start") && e.contains("obstacles[0]"),
        "{e}"
    );
    let mut p = planner();
    p.goal = [14.0, 3.5, 1.0];
    let e = err_with(&p);
    assert!(
        e.contains("planner.goal") && e.contains("obstacles[1]"),
        "{e}"
    );
    // Outside the obstacle but within the margin.
    let mut p = planner();
    p.goal = [8.0, 7.8, 2.0];
    let e = err_with(&p);
    assert!(e.contains("planner.goal") && e.contains("margin"), "{e}");
}

#[test]
fn start_or_goal_outside_the_airspace_is_refused() {
    let mut p = planner();
    p.start = [-1.0, 6.0, 2.0];
    let e = err_with(&p);
    assert!(
        e.contains("planner.start") && e.contains("outside the airspace"),
        "{e}"
    );
    let mut p = planner();
    p.goal = [10.0, 6.0, 7.0];
    let e = err_with(&p);
    assert!(
        e.contains("planner.goal") && e.contains("outside the airspace"),
        "{e}"
    );
    let mut p = planner();
    p.goal = [f64::NAN, 6.0, 2.0];
    assert!(err_with(&p).contains("planner.goal"));
}

#[test]
fn unreachable_goal_is_refused() {
    // A full-height ring of pillars around the goal.
    let air = Airspace {
        min: [0.0, 0.0, 0.0],
        max: [20.0, 20.0, 4.0],
    };
    let obs: Vec<Cylinder> = (0..16)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / 16.0;
            Cylinder {
                center: [14.0 + 3.0 * a.cos(), 14.0 + 3.0 * a.sin()],
                radius: 0.8,
                z_min: 0.0,
                z_max: 4.0,
            }
        })
        .collect();
    let p = PlannerConfig::new([2.0, 2.0, 2.0], [14.0, 14.0, 2.0]);
    let e = make_plan(
        &LeaderConfig::default(),
        Some(&p),
        &obs,
        &air,
        0,
        &mut |_, _| {},
    )
    .unwrap_err();
    assert!(matches!(e, PlanError::Unreachable { .. }));
    assert!(e.to_string().contains("planner.goal"), "{e}");
}

#[test]
fn bad_resolution_is_refused() {
    for h in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let mut p = planner();
        p.resolution_m = h;
        let e = err_with(&p);
        assert!(e.contains("planner.resolution_m"), "{e}");
    }
    let mut p = planner();
    p.resolution_m = 7.0; // more than the 6 m height: no cell on that axis
    let e = err_with(&p);
    assert!(
        e.contains("planner.resolution_m") && e.contains("allowed range"),
        "{e}"
    );
}

#[test]
fn grid_too_large_for_memory_is_refused() {
    // 24 × 12 × 6 m at 2 cm: 2.16e8 cells.
    let mut p = planner();
    p.resolution_m = 0.02;
    let e = err_with(&p);
    assert!(
        e.contains("planner.resolution_m") && e.contains("limit"),
        "{e}"
    );
    // Fits the grid limit but not the Q-table limit; A* alone may use it.
    p.resolution_m = 0.08;
    let e = err_with(&p);
    assert!(
        e.contains("planner.resolution_m") && e.contains("Q-table") && e.contains("astar"),
        "{e}"
    );
    p.algorithm = Algorithm::AStar;
    let (obs, air) = small_map();
    assert!(validate_planner(&p, &obs, &air).is_ok());
}

#[test]
fn out_of_range_numbers_name_their_field() {
    type Setter = Box<dyn Fn(&mut PlannerConfig)>;
    let cases: Vec<(&str, Setter)> = vec![
        ("planner.alpha", Box::new(|p| p.alpha = 0.0)),
        ("planner.zeta", Box::new(|p| p.zeta = 1.5)),
        (
            "planner.epsilon_start",
            Box::new(|p| p.epsilon_start = -0.1),
        ),
        ("planner.epsilon_end", Box::new(|p| p.epsilon_end = 1.2)),
        ("planner.epsilon_decay", Box::new(|p| p.epsilon_decay = 0.0)),
        ("planner.goal_reward", Box::new(|p| p.goal_reward = 0.0)),
        ("planner.step_cost", Box::new(|p| p.step_cost = f64::NAN)),
        ("planner.margin_m", Box::new(|p| p.margin_m = -0.5)),
        ("planner.episodes", Box::new(|p| p.episodes = 0)),
        ("planner.max_steps", Box::new(|p| p.max_steps = 0)),
    ];
    for (field, set) in cases {
        let mut p = planner();
        set(&mut p);
        let e = err_with(&p);
        assert!(e.starts_with(field), "{field}: {e}");
    }
}

#[test]
fn bad_leader_settings_name_their_field() {
    let l = LeaderConfig {
        degree: 1,
        ..LeaderConfig::default()
    };
    assert!(
        validate_leader(&l, true)
            .unwrap_err()
            .to_string()
            .contains("leader.degree")
    );
    let l = LeaderConfig {
        v_max: 0.0,
        ..LeaderConfig::default()
    };
    assert!(
        validate_leader(&l, true)
            .unwrap_err()
            .to_string()
            .contains("leader.v_max")
    );
    let l = LeaderConfig {
        a_max: f64::INFINITY,
        ..LeaderConfig::default()
    };
    assert!(
        validate_leader(&l, true)
            .unwrap_err()
            .to_string()
            .contains("leader.a_max")
    );
    let l = LeaderConfig {
        waypoints: vec![[1.0, 2.0, 3.0]],
        ..LeaderConfig::default()
    };
    let e = validate_leader(&l, false).unwrap_err().to_string();
    assert!(
        e.contains("leader.waypoints") && e.contains("at least 2"),
        "{e}"
    );
    assert!(
        validate_leader(&l, true).is_ok(),
        "waypoints are unused with a planner"
    );
    let l = LeaderConfig {
        waypoints: vec![[1.0, 2.0, 3.0]; 3],
        ..LeaderConfig::default()
    };
    assert!(
        validate_leader(&l, false)
            .unwrap_err()
            .to_string()
            .contains("zero length")
    );
}

#[test]
fn configs_parse_with_defaults_and_refuse_unknown_keys() {
    let p: PlannerConfig =
        toml::from_str("start = [1.0, 2.0, 3.0]\ngoal = [4.0, 5.0, 6.0]\n").unwrap();
    assert_eq!(p, PlannerConfig::new([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]));
    assert_eq!(
        (p.alpha, p.zeta, p.algorithm, p.q_init),
        (0.1, 0.8, Algorithm::QLearning, QInit::Zero)
    );
    let p: PlannerConfig =
        toml::from_str("algorithm = \"astar\"\nq_init = \"optimistic\"\nstart = [0.0, 0.0, 0.0]\ngoal = [1.0, 1.0, 1.0]\n")
            .unwrap();
    assert_eq!(
        (p.algorithm, p.q_init),
        (Algorithm::AStar, QInit::Optimistic)
    );
    assert!(
        toml::from_str::<PlannerConfig>(
            "start = [0.0, 0.0, 0.0]\ngoal = [1.0, 1.0, 1.0]\ngamma = 0.9\n"
        )
        .is_err()
    );
    let l: LeaderConfig = toml::from_str("").unwrap();
    assert_eq!(l, LeaderConfig::default());
    assert!(toml::from_str::<LeaderConfig>("speed = 3.0").is_err());
}
