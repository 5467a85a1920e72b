//! Every leader and planner value checked before anything is planned; the first failure
//! names its field and the allowed range.

use crate::Vec3;
use crate::geometry::{Airspace, Cylinder};

use super::*;

/// Most Q-learning steps (episodes × max_steps) a plan may train for: 10¹⁰, over a
/// thousand times the default's 6·10⁶, a few minutes of training.
pub const MAX_TRAINING_STEPS: u64 = 10_000_000_000;

fn in_range(field: &str, v: f64, lo: f64, hi: f64, lo_open: bool, unit: &str) -> Result<()> {
    let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
    if ok {
        return Ok(());
    }
    let open = if lo_open { "(" } else { "[" };
    let hi_s = if hi.is_infinite() {
        "∞)".to_string()
    } else {
        format!("{hi}]")
    };
    Err(PlanError::invalid(
        field,
        format!("{v} is outside the allowed range {open}{lo}, {hi_s}{unit}"),
    ))
}

fn check_point(
    field: &str,
    p: [f64; 3],
    obstacles: &[Cylinder],
    airspace: &Airspace,
) -> Result<()> {
    if p.iter().any(|c| !c.is_finite()) {
        return Err(PlanError::invalid(field, format!("{p:?} must be finite")));
    }
    let v = Vec3::from(p);
    if !airspace.contains(v) {
        return Err(PlanError::invalid(
            field,
            format!(
                "{p:?} is outside the airspace {:?} .. {:?}",
                airspace.min, airspace.max
            ),
        ));
    }
    for (i, c) in obstacles.iter().enumerate() {
        if c.signed_distance(v) <= 0.0 {
            return Err(PlanError::invalid(
                field,
                format!("{p:?} is inside obstacles[{i}]"),
            ));
        }
    }
    Ok(())
}

/// Checks `[leader]`: degree in 2..=5, finite positive limits, finite waypoints, and
/// (when `has_planner` is false) at least 2 waypoints that do not all coincide.
pub fn validate_leader(leader: &LeaderConfig, has_planner: bool) -> Result<()> {
    if !(bspline::MIN_DEGREE..=bspline::MAX_DEGREE).contains(&leader.degree) {
        return Err(PlanError::invalid(
            "leader.degree",
            format!(
                "{} is outside the allowed range [{}, {}]",
                leader.degree,
                bspline::MIN_DEGREE,
                bspline::MAX_DEGREE
            ),
        ));
    }
    in_range(
        "leader.v_max",
        leader.v_max,
        0.0,
        f64::INFINITY,
        true,
        " m/s",
    )?;
    in_range(
        "leader.a_max",
        leader.a_max,
        0.0,
        f64::INFINITY,
        true,
        " m/s²",
    )?;
    in_range(
        "leader.yaw_deg",
        leader.yaw_deg,
        -360.0,
        360.0,
        false,
        " degrees",
    )?;
    if let Some(i) = leader
        .waypoints
        .iter()
        .position(|w| w.iter().any(|c| !c.is_finite()))
    {
        return Err(PlanError::invalid(
            &format!("leader.waypoints[{i}]"),
            "every coordinate must be finite",
        ));
    }
    if !has_planner {
        if leader.waypoints.len() < 2 {
            return Err(PlanError::invalid(
                "leader.waypoints",
                format!(
                    "{} point(s) given; at least 2 are needed when there is no [planner] section",
                    leader.waypoints.len()
                ),
            ));
        }
        let first = Vec3::from(leader.waypoints[0]);
        if leader
            .waypoints
            .iter()
            .all(|w| (Vec3::from(*w) - first).norm() <= 1e-9)
        {
            return Err(PlanError::invalid(
                "leader.waypoints",
                "all points coincide: the path has zero length",
            ));
        }
    }
    Ok(())
}

/// Checks `[planner]` against the scenario's obstacles and airspace: every number in
/// range, start and goal finite, inside the airspace, outside every obstacle and in a
/// free grid cell (farther than the margin), in different cells, and a grid (and for
/// Q-learning a Q-table) within the memory limits.
pub fn validate_planner(
    p: &PlannerConfig,
    obstacles: &[Cylinder],
    airspace: &Airspace,
) -> Result<()> {
    in_range(
        "planner.resolution_m",
        p.resolution_m,
        0.0,
        f64::INFINITY,
        true,
        " m",
    )?;
    in_range("planner.margin_m", p.margin_m, 0.0, 1e3, false, " m")?;
    in_range("planner.alpha", p.alpha, 0.0, 1.0, true, "")?;
    in_range("planner.zeta", p.zeta, 0.0, 1.0, false, "")?;
    in_range(
        "planner.epsilon_start",
        p.epsilon_start,
        0.0,
        1.0,
        false,
        "",
    )?;
    in_range(
        "planner.epsilon_end",
        p.epsilon_end,
        0.0,
        p.epsilon_start,
        false,
        " (at most planner.epsilon_start)",
    )?;
    in_range("planner.epsilon_decay", p.epsilon_decay, 0.0, 1.0, true, "")?;
    in_range("planner.step_cost", p.step_cost, 0.0, 1e6, false, " per m")?;
    in_range("planner.goal_reward", p.goal_reward, 0.0, 1e12, true, "")?;
    in_range(
        "planner.obstacle_penalty",
        p.obstacle_penalty,
        0.0,
        1e12,
        false,
        "",
    )?;
    if p.algorithm == Algorithm::QLearning && !(1..=u64::from(u32::MAX)).contains(&p.episodes) {
        return Err(PlanError::invalid(
            "planner.episodes",
            format!(
                "{} is outside the allowed range [1, {}]",
                p.episodes,
                u32::MAX
            ),
        ));
    }
    if !(1..=1_000_000_000).contains(&p.max_steps) {
        return Err(PlanError::invalid(
            "planner.max_steps",
            format!(
                "{} is outside the allowed range [1, 1000000000]",
                p.max_steps
            ),
        ));
    }
    // Training runs up to episodes × max_steps steps: bounded before it starts.
    let steps = p.episodes.saturating_mul(p.max_steps);
    if p.algorithm == Algorithm::QLearning && steps > MAX_TRAINING_STEPS {
        return Err(PlanError::invalid(
            "planner.episodes",
            format!(
                "{} episodes of up to {} steps (planner.max_steps) are {steps} training steps; \
                 allowed at most {MAX_TRAINING_STEPS} (the default is 3000 × 2000 = 6000000)",
                p.episodes, p.max_steps
            ),
        ));
    }
    let dims = grid::grid_dims(airspace, p.resolution_m, "planner.resolution_m")?;
    let cells = dims[0] * dims[1] * dims[2];
    if p.algorithm == Algorithm::QLearning {
        let bytes = qlearning::q_table_bytes(cells);
        if bytes > qlearning::MAX_Q_TABLE_BYTES as f64 {
            let max_cells = qlearning::MAX_Q_TABLE_BYTES as f64 / qlearning::q_table_bytes(1);
            return Err(PlanError::invalid(
                "planner.resolution_m",
                format!(
                    "{} m gives {} × {} × {} = {cells} cells whose Q-table needs {:.0} MiB, more than \
                     the limit of {} MiB; use a resolution of at least {:.3} m (or algorithm = \"astar\")",
                    p.resolution_m,
                    dims[0],
                    dims[1],
                    dims[2],
                    bytes / (1u64 << 20) as f64,
                    qlearning::MAX_Q_TABLE_BYTES >> 20,
                    grid::min_resolution(airspace, max_cells)
                ),
            ));
        }
    }
    check_point("planner.start", p.start, obstacles, airspace)?;
    check_point("planner.goal", p.goal, obstacles, airspace)?;
    let start_cell = cell_of(airspace, dims, p.resolution_m, p.start);
    let goal_cell = cell_of(airspace, dims, p.resolution_m, p.goal);
    for (field, point, cell) in [
        ("planner.start", p.start, start_cell),
        ("planner.goal", p.goal, goal_cell),
    ] {
        let center = cell_center(airspace, p.resolution_m, cell);
        if let Some(i) = obstacles
            .iter()
            .position(|c| grid::cube_meets_inflated(center, p.resolution_m, c, p.margin_m))
        {
            return Err(PlanError::invalid(
                field,
                format!(
                    "{point:?} lies in a grid cell within planner.margin_m = {} m of obstacles[{i}]; \
                     move it away or lower the margin",
                    p.margin_m
                ),
            ));
        }
    }
    if start_cell == goal_cell {
        return Err(PlanError::invalid(
            "planner.goal",
            format!(
                "{:?} is in the same grid cell as planner.start {:?}",
                p.goal, p.start
            ),
        ));
    }
    Ok(())
}

/// Both sections together, as the scenario validation needs them.
pub fn validate(
    leader: &LeaderConfig,
    planner: Option<&PlannerConfig>,
    obstacles: &[Cylinder],
    airspace: &Airspace,
) -> Result<()> {
    validate_leader(leader, planner.is_some())?;
    if let Some(p) = planner {
        validate_planner(p, obstacles, airspace)?;
    }
    Ok(())
}

fn cell_of(airspace: &Airspace, dims: [usize; 3], h: f64, p: [f64; 3]) -> [usize; 3] {
    std::array::from_fn(|i| {
        let x = ((p[i] - airspace.min[i]) / h).floor().max(0.0) as usize;
        x.min(dims[i] - 1)
    })
}

fn cell_center(airspace: &Airspace, h: f64, c: [usize; 3]) -> Vec3 {
    Vec3::new(
        airspace.min[0] + (c[0] as f64 + 0.5) * h,
        airspace.min[1] + (c[1] as f64 + 0.5) * h,
        airspace.min[2] + (c[2] as f64 + 0.5) * h,
    )
}
