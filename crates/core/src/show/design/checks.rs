//! The checks a storyboard's formations, paths and home grid must pass while they are
//! compiled: spacing, ground, obstacles, airspace, the layered takeoff's ceiling and the
//! show's length. Each refusal names the step and what to change.

use super::{DesignError, drone_name, transition};
use crate::Vec3;
use crate::show::storyboard::Storyboard;

/// Refuse two points of a formation closer than the minimum distance.
pub(super) fn check_spacing(
    at: &str,
    name: &str,
    points: &[Vec3],
    lim: &crate::show::check::Limits,
) -> Result<(), DesignError> {
    let mut grid = crate::spatial::SpatialGrid::new();
    let mut pairs = Vec::new();
    let floor = lim.min_nav_altitude_m;
    grid.rebuild_for_pairs(points, lim.min_distance_m, |i| points[i].z >= floor);
    grid.pairs(&mut pairs);
    // Points exactly d_min apart are allowed, whatever their last bit says.
    let bad = lim.min_distance_m * (1.0 - 1e-9);
    let worst = pairs
        .iter()
        .filter(|p| p.2 < bad)
        .min_by(|a, b| a.2.total_cmp(&b.2).then((a.0, a.1).cmp(&(b.0, b.1))));
    if let Some(&(i, j, d)) = worst {
        let close = pairs.iter().filter(|p| p.2 < bad).count();
        return Err(DesignError::Formation {
            field: at.to_string(),
            message: format!(
                "formation \"{name}\": points {i} and {j} are {d:.3} m apart, below \
                 limits.min_distance_m {} m ({close} pairs too close); spread the shape \
                 (radius, spacing, pixel_m, scale)",
                lim.min_distance_m
            ),
        });
    }
    Ok(())
}

/// Longest show a storyboard may design, s (a day: the latest sample time a Skybrush
/// file may hold; the record shows last about 20 minutes). Checked as the timeline
/// grows, so a storyboard of many long holds is refused before it is sampled.
pub const MAX_SHOW_S: f64 = 86_400.0;

pub(super) fn check_show_length(at: &str, t: f64) -> Result<(), DesignError> {
    if t.is_finite() && t <= MAX_SHOW_S {
        return Ok(());
    }
    Err(DesignError::Formation {
        field: at.to_string(),
        message: format!(
            "the show reaches t = {t:.2} s here, past the longest show allowed, {MAX_SHOW_S} s \
             (24 h): shorten the holds and transitions"
        ),
    })
}

/// Refuse a formation point below the ground: the lower of z = 0 and the home grid's
/// altitude (what the safety check takes as the ground, `ShowFrames::ground_m`).
pub(super) fn check_above_ground(
    at: &str,
    name: &str,
    points: &[Vec3],
    home_altitude_m: f64,
) -> Result<(), DesignError> {
    let ground = home_altitude_m.min(0.0);
    let lowest = points
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.z.total_cmp(&b.1.z).then(a.0.cmp(&b.0)));
    if let Some((i, p)) = lowest
        && p.z < ground
    {
        let below = points.iter().filter(|p| p.z < ground).count();
        return Err(DesignError::Formation {
            field: at.to_string(),
            message: format!(
                "formation \"{name}\": point {i} is at z = {:.3} m, below the ground at \
                 {ground} m ({below} points below it); raise the parts' center",
                p.z
            ),
        });
    }
    Ok(())
}

/// How close a formation point or a transition path may come to an obstacle's
/// surface: half the minimum distance between drones.
pub(super) fn obstacle_margin(lim: &crate::show::check::Limits) -> f64 {
    0.5 * lim.min_distance_m
}

/// Refuse a formation point within the obstacle margin of an obstacle (or inside one).
pub(super) fn check_clear_of_obstacles(
    at: &str,
    name: &str,
    points: &[Vec3],
    obstacles: &[crate::geometry::Cylinder],
    lim: &crate::show::check::Limits,
) -> Result<(), DesignError> {
    let margin = obstacle_margin(lim);
    for (i, p) in points.iter().enumerate() {
        for (k, o) in obstacles.iter().enumerate() {
            let d = o.signed_distance(*p);
            if d < margin {
                return Err(DesignError::Formation {
                    field: at.to_string(),
                    message: format!(
                        "formation \"{name}\": point {i} at ({:.2}, {:.2}, {:.2}) is {d:.2} m \
                         from obstacles[{k}] (at least min_distance_m / 2 = {margin} m)",
                        p.x, p.y, p.z
                    ),
                });
            }
        }
    }
    Ok(())
}

/// The first drone whose straight path `from[i]` → `to[i]` comes within the obstacle
/// margin of an obstacle: (drone, obstacle, distance, where).
pub(super) fn paths_near_obstacle(
    from: &[Vec3],
    to: &[Vec3],
    obstacles: &[crate::geometry::Cylinder],
    lim: &crate::show::check::Limits,
) -> Option<(usize, usize, f64, Vec3)> {
    let margin = obstacle_margin(lim);
    for (i, (a, b)) in from.iter().zip(to).enumerate() {
        // Samples at most margin / 4 apart along the path.
        let steps = ((b - a).norm() / (0.25 * margin)).ceil().max(1.0) as usize;
        for (k, o) in obstacles.iter().enumerate() {
            for s in 0..=steps {
                let p = a + (b - a) * (s as f64 / steps as f64);
                let d = o.signed_distance(p);
                if d < margin {
                    return Some((i, k, d, p));
                }
            }
        }
    }
    None
}

/// Refuse a transition whose straight path brings a drone within the obstacle margin
/// of an obstacle (transitions fly straight lines; travels plan around obstacles).
pub(super) fn check_paths_clear(
    at: &str,
    name: &str,
    from: &[Vec3],
    to: &[Vec3],
    obstacles: &[crate::geometry::Cylinder],
    lim: &crate::show::check::Limits,
) -> Result<(), DesignError> {
    let margin = obstacle_margin(lim);
    match paths_near_obstacle(from, to, obstacles, lim) {
        None => Ok(()),
        Some((i, k, d, p)) => Err(DesignError::Formation {
            field: at.to_string(),
            message: format!(
                "the straight path of {} into \"{name}\" passes {d:.2} m from \
                 obstacles[{k}] at ({:.2}, {:.2}, {:.2}) (at least \
                 min_distance_m / 2 = {margin} m); move the formations apart or \
                 go around it with a travel",
                drone_name(i),
                p.x,
                p.y,
                p.z
            ),
        }),
    }
}

/// Refuse a home grid whose layered takeoff would climb above the ceiling (the
/// limits' maximum altitude, or the airspace's top) or take longer than a transition
/// move may: before the layers are computed, with the fewest layers the grid's
/// spacing implies (the home points in a square of side d_min/√2 are all closer than
/// d_min: (⌊d_min/(√2·s)⌋ + 1)² of them, within the grid's rows and columns), and
/// after, with the layers found.
pub(super) fn check_layers_fit(
    board: &Storyboard,
    layers: Option<&transition::layers::Layers>,
) -> Result<(), DesignError> {
    let lim = &board.limits;
    let h = &board.home;
    let d = lim.min_distance_m;
    let ceiling = board
        .airspace
        .map_or(lim.max_altitude_m, |a| a.max[2].min(lim.max_altitude_m));
    let (count, top) = match layers {
        None => {
            let k =
                (d * (1.0 - 1e-9) / (std::f64::consts::SQRT_2 * h.spacing_m)).floor() as usize + 1;
            let count = k.min(h.rows.max(1)) * k.min(h.cols.max(1));
            let top = h.altitude_m + board.takeoff.altitude_m + (count as f64 - 1.0) * d;
            (count, top)
        }
        Some(l) => (
            l.layers,
            l.targets
                .iter()
                .map(|p| p.z)
                .fold(f64::NEG_INFINITY, f64::max),
        ),
    };
    if top > ceiling {
        return Err(DesignError::Formation {
            field: "home.spacing_m".into(),
            message: format!(
                "{} m apart, the home grid is closer than limits.min_distance_m {d} m, so it \
                 takes off in {}{count} layers {d} m apart, up to z = {top:.1} m, above the \
                 ceiling at {ceiling} m; spread the home grid or lower takeoff.altitude_m",
                h.spacing_m,
                if layers.is_none() { "at least " } else { "" },
            ),
        });
    }
    if let Some(l) = layers
        && l.move_s > transition::MAX_MOVE_S
    {
        return Err(DesignError::Formation {
            field: "takeoff.altitude_m".into(),
            message: format!(
                "the climb to the top layer takes {:.0} s within the limits; a move may take \
                 at most {} s: raise the vertical speed limits or lower the takeoff",
                l.move_s,
                transition::MAX_MOVE_S
            ),
        });
    }
    Ok(())
}

pub(super) fn check_airspace(
    at: &str,
    name: &str,
    points: &[Vec3],
    air: &crate::geometry::Airspace,
) -> Result<(), DesignError> {
    if let Some((i, p)) = points.iter().enumerate().find(|(_, p)| !air.contains(**p)) {
        return Err(DesignError::Formation {
            field: at.to_string(),
            message: format!(
                "formation \"{name}\": point {i} at ({:.2}, {:.2}, {:.2}) lies outside the \
                 airspace {:?} – {:?}",
                p.x, p.y, p.z, air.min, air.max
            ),
        });
    }
    Ok(())
}
