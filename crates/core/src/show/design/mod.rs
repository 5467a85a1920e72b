//! Compiling a [`Storyboard`] into a [`Show`]: home grid → takeoff → formations and
//! travels → landing (docs/shows.md).
//!
//! 1. The home grid gives the drones, in drone order (row by row), named `Drone 1` …
//!    `Drone N`. Takeoff is a vertical climb to `takeoff.altitude_m`, synchronised, or
//!    in layers d_min apart when the grid is tighter than d_min
//!    ([`transition::layers`]).
//! 2. A formation's parts give exactly N points, placed and coloured. Two points closer
//!    than the show's minimum distance (both above the minimum navigation altitude)
//!    are refused. The drones are matched to the points (optimal: minimum Σ d²; or
//!    manual), then [`transition::plan`] gives the shortest plan within the limits
//!    (less the design margin) that keeps the minimum distance — synchronised,
//!    staggered or detoured — or its best plan, whose close pairs the check reports;
//!    the colours fade from the start of the transition. Then the formation is held.
//! 3. A travel plans the virtual leader's path from the formation's centroid to its
//!    destination with the scenario planner (Q-learning or A* on the grid, B-spline,
//!    timing) and moves every drone rigidly along it.
//! 4. Landing: a transition to the home grid at takeoff altitude, in the takeoff's
//!    layers (optimal or each drone to its own home), then the takeoff reversed.
//!
//! [`compile`] is pure: the CSV files the parts name are read first (by the runtime's
//! `show::files::load_formation_files`) into [`FormationFiles`].

use std::collections::BTreeMap;
use std::sync::Arc;

use crate::Vec3;
use crate::planning::{LeaderConfig, PlanError, PlannerConfig, make_plan};
use crate::show::assign::{self, AssignError, Assignment};
use crate::show::samples::FormationPoint;
use crate::show::storyboard::{
    AssignmentKind, Axis, ColourSpec, FormationStep, PartConfig, Plane, ShapeKind, StepConfig,
    Storyboard, TravelStep,
};
use crate::show::track::{ColourTrack, Rgb, Segment, Track};
use crate::show::transition::{self, TransitionError};
use crate::show::{Entry, EntryKind, Show, ShowDrone, shapes};
use crate::workers::Workers;

/// Why a storyboard cannot be compiled into a show.
#[derive(Debug, thiserror::Error)]
pub enum DesignError {
    /// A formation's points are wrong (count, spacing, airspace); `field` names the step.
    #[error("{field}: {message}")]
    Formation {
        /// Dotted path, e.g. `steps[2]` or `steps[2].parts[0]`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A transition cannot be planned within the limits.
    #[error("{field} (transition into \"{name}\"): {message}")]
    Transition {
        /// Dotted path of the step.
        field: String,
        /// Name of the formation.
        name: String,
        /// Why, with the drones named.
        message: String,
        /// The planner's error.
        error: Box<TransitionError>,
    },
    /// A travel's path cannot be planned.
    #[error("{field} (travel \"{name}\"): {error}")]
    Travel {
        /// Dotted path of the step.
        field: String,
        /// Name of the travel.
        name: String,
        /// Why.
        error: Box<PlanError>,
    },
    /// A static-formation CSV could not be read.
    #[error("{field}: {error}")]
    Csv {
        /// Dotted path of the part.
        field: String,
        /// Why, as the format's reader says it.
        error: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The matching failed.
    #[error("{field}: {error}")]
    Assign {
        /// Dotted path of the step.
        field: String,
        /// Why.
        error: AssignError,
    },
}

/// What the compiler did for one stretch of the timeline.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EntryReport {
    /// Name.
    pub name: String,
    /// What it is.
    pub kind: EntryKind,
    /// Start of the move, s.
    pub t_start_s: f64,
    /// Duration of the move (transition, climb or travel), s.
    pub move_s: f64,
    /// Hold after it, s.
    pub hold_s: f64,
    /// Drones whose departure was staggered.
    pub staggered: usize,
    /// What the transition needed (transitions and the landing).
    pub plan: Option<transition::PlanKind>,
    /// Layers of the takeoff and landing (1: the home grid keeps d_min).
    pub layers: Option<usize>,
    /// Time beyond the synchronised straight-line plan, s (transitions).
    pub extra_s: Option<f64>,
    /// Pairs the transition could not keep d_min apart (the check reports them).
    pub close_pairs: usize,
    /// Σ d² of the matching, m² (transitions).
    pub assignment_cost_m2: Option<f64>,
    /// Proven lower bound of the optimal Σ d², m² (optimal transitions).
    pub assignment_lower_bound_m2: Option<f64>,
    /// Closest approach of two drones during the move, m (transitions).
    pub min_distance_m: Option<f64>,
}

/// The compiled show and what the compiler did.
#[derive(Debug, Clone)]
pub struct Design {
    /// The show.
    pub show: Show,
    /// One report per timeline entry.
    pub entries: Vec<EntryReport>,
}

/// The static-formation CSVs of a storyboard, by the `file` string of their parts.
pub type FormationFiles = BTreeMap<String, Vec<FormationPoint>>;

/// The home positions of the storyboard's drones, in drone order: row by row (rows
/// along +y, columns along +x), centred on `home.center`.
pub fn home_grid(board: &Storyboard) -> Vec<Vec3> {
    let h = &board.home;
    let n = board.drones();
    let (cx, cy) = (
        (h.cols as f64 - 1.0) * 0.5 * h.spacing_m,
        (h.rows as f64 - 1.0) * 0.5 * h.spacing_m,
    );
    (0..n)
        .map(|i| {
            let (r, c) = (i / h.cols, i % h.cols);
            Vec3::new(
                h.center[0] + c as f64 * h.spacing_m - cx,
                h.center[1] + r as f64 * h.spacing_m - cy,
                h.altitude_m,
            )
        })
        .collect()
}

/// The points of a formation with each point's colour rule, in part order.
struct Points {
    positions: Vec<Vec3>,
    /// (part index, colour spec) per point, resolved per drone after the matching.
    colour_of: Vec<PointColour>,
}

#[derive(Clone)]
enum PointColour {
    Fixed(Rgb),
    ByIndex(Arc<Vec<Rgb>>),
    Rainbow,
}

/// Compile a validated storyboard into a show. The optimal assignments' lower bounds run
/// on `workers` (the same show on any); `progress(done, total)` is called while a
/// travel's planner trains.
pub fn compile(
    board: &Storyboard,
    files: &FormationFiles,
    workers: Workers<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Design, DesignError> {
    let n = board.drones();
    let lim = &board.limits;
    let homes = home_grid(board);
    let mut tracks: Vec<Track> = homes.iter().map(|&p| Track::at_rest(p)).collect();
    let mut colours: Vec<ColourTrack> = (0..n)
        .map(|_| ColourTrack::constant(board.takeoff.colour))
        .collect();
    let mut timeline = Vec::new();
    let mut entries = Vec::new();

    // Takeoff: everybody straight up, in layers d_min apart when the home grid is
    // tighter than d_min (one layer, synchronised, otherwise).
    check_layers_fit(board, None)?;
    let up = transition::layers::takeoff(&homes, board.takeoff.altitude_m, lim);
    check_layers_fit(board, Some(&up))?;
    let mut current: Vec<Vec3> = up.targets.clone();
    for (i, tr) in tracks.iter_mut().enumerate() {
        tr.hold_until(up.delays[i]);
        tr.push(Segment::Move {
            t0: up.delays[i],
            duration: up.move_s,
            from: homes[i],
            to: current[i],
        });
        tr.hold_until(up.span_s);
    }
    let mut t = up.span_s;
    timeline.push(Entry {
        name: "takeoff".into(),
        kind: EntryKind::Takeoff,
        t_start_s: 0.0,
        t_arrive_s: t,
        t_end_s: t,
    });
    entries.push(EntryReport {
        name: "takeoff".into(),
        kind: EntryKind::Takeoff,
        t_start_s: 0.0,
        move_s: up.span_s,
        hold_s: 0.0,
        staggered: up.delays.iter().filter(|&&d| d > 0.0).count(),
        plan: None,
        layers: Some(up.layers),
        extra_s: None,
        close_pairs: 0,
        assignment_cost_m2: None,
        assignment_lower_bound_m2: None,
        min_distance_m: None,
    });
    let clear =
        |from: &[Vec3], to: &[Vec3]| paths_near_obstacle(from, to, &board.obstacles, lim).is_none();
    let options = |fixed_s: Option<f64>, kind: AssignmentKind| transition::Options {
        fixed_s,
        may_swap: kind == AssignmentKind::Optimal,
        bounds: transition_bounds(board),
        clear: &clear,
    };

    for (k, step) in board.steps.iter().enumerate() {
        let at = format!("steps[{k}]");
        check_show_length(&at, t)?;
        match step {
            StepConfig::Formation(f) => {
                let points = formation_points(board, &at, f, n, files)?;
                check_spacing(&at, &f.name, &points.positions, lim)?;
                check_above_ground(&at, &f.name, &points.positions, board.home.altitude_m)?;
                check_clear_of_obstacles(&at, &f.name, &points.positions, &board.obstacles, lim)?;
                if let Some(air) = &board.airspace {
                    check_airspace(&at, &f.name, &points.positions, air)?;
                }
                let fixed = match f.start_s {
                    Some(s) if s < t => {
                        return Err(DesignError::Formation {
                            field: format!("{at}.start_s"),
                            message: format!("{s} s is before the previous step ends at {t:.2} s"),
                        });
                    }
                    Some(s) => Some(s - t),
                    None => f.transition.duration_s,
                };
                let mut a = matching(
                    &at,
                    f.transition.assignment,
                    &current,
                    &points.positions,
                    workers,
                )?;
                let targets: Vec<Vec3> = a.target_of.iter().map(|&j| points.positions[j]).collect();
                let plan = transition::plan(
                    &current,
                    &targets,
                    t,
                    lim,
                    options(fixed, f.transition.assignment),
                )
                .map_err(|error| transition_error(&at, &f.name, error))?;
                a.target_of = plan.goal.iter().map(|&g| a.target_of[g]).collect();
                for phase in &plan.phases {
                    check_paths_clear(&at, &f.name, &phase.from, &phase.to, &board.obstacles, lim)?;
                }
                transition::append(&plan, &mut tracks);
                let targets: Vec<Vec3> = a.target_of.iter().map(|&j| points.positions[j]).collect();
                let fade = f.transition.fade_s.unwrap_or(plan.duration_s);
                for (i, c) in colours.iter_mut().enumerate() {
                    let rgb = resolve_colour(&points.colour_of[a.target_of[i]], i, n);
                    c.fade(t, t + fade, rgb);
                }
                let arrive = t + plan.duration_s;
                let hold = f.hold_s.unwrap_or(20.0);
                let end = arrive + hold;
                for tr in &mut tracks {
                    tr.hold_until(end);
                }
                timeline.push(Entry {
                    name: f.name.clone(),
                    kind: EntryKind::Formation,
                    t_start_s: t,
                    t_arrive_s: arrive,
                    t_end_s: end,
                });
                entries.push(EntryReport {
                    name: f.name.clone(),
                    kind: EntryKind::Formation,
                    t_start_s: t,
                    move_s: plan.duration_s,
                    hold_s: hold,
                    staggered: plan.staggered,
                    plan: Some(plan.kind),
                    layers: None,
                    extra_s: Some(plan.extra_s()),
                    close_pairs: plan.close_pair_count,
                    assignment_cost_m2: Some(assignment_cost(
                        &plan,
                        &a.target_of,
                        &points.positions,
                    )),
                    assignment_lower_bound_m2: (f.transition.assignment == AssignmentKind::Optimal)
                        .then_some(a.lower_bound_m2),
                    min_distance_m: Some(plan.min_distance_m),
                });
                current = targets;
                t = end;
            }
            StepConfig::Travel(tv) => {
                let plan = travel_plan(board, &at, tv, &current, progress)?;
                let plan = Arc::new(plan);
                let origin = plan.sample(0.0).p;
                for (i, tr) in tracks.iter_mut().enumerate() {
                    tr.push(Segment::Travel {
                        t0: t,
                        start: current[i],
                        origin,
                        plan: plan.clone(),
                    });
                    current[i] = tr.end().1;
                }
                let arrive = t + plan.duration();
                let hold = tv.hold_s.unwrap_or(0.0);
                let end = arrive + hold;
                for tr in &mut tracks {
                    tr.hold_until(end);
                }
                timeline.push(Entry {
                    name: tv.name.clone(),
                    kind: EntryKind::Travel,
                    t_start_s: t,
                    t_arrive_s: arrive,
                    t_end_s: end,
                });
                entries.push(EntryReport {
                    name: tv.name.clone(),
                    kind: EntryKind::Travel,
                    t_start_s: t,
                    move_s: plan.duration(),
                    hold_s: hold,
                    staggered: 0,
                    plan: None,
                    layers: None,
                    extra_s: None,
                    close_pairs: 0,
                    assignment_cost_m2: None,
                    assignment_lower_bound_m2: None,
                    min_distance_m: None,
                });
                t = end;
            }
        }
    }

    // Landing: back above the home grid (in the takeoff's layers), then straight down,
    // the takeoff reversed.
    let above = &up.targets;
    let mut a = matching(
        "landing",
        board.landing.assignment,
        &current,
        above,
        workers,
    )?;
    let targets: Vec<Vec3> = a.target_of.iter().map(|&j| above[j]).collect();
    let plan = transition::plan(
        &current,
        &targets,
        t,
        lim,
        options(None, board.landing.assignment),
    )
    .map_err(|error| transition_error("landing", "landing", error))?;
    a.target_of = plan.goal.iter().map(|&g| a.target_of[g]).collect();
    for phase in &plan.phases {
        check_paths_clear(
            "landing",
            "landing",
            &phase.from,
            &phase.to,
            &board.obstacles,
            lim,
        )?;
    }
    transition::append(&plan, &mut tracks);
    if let Some(c) = board.landing.colour {
        for ct in &mut colours {
            ct.fade(t, t + plan.duration_s, c);
        }
    }
    let landing_start = t;
    let down_t0 = t + plan.duration_s;
    for (i, tr) in tracks.iter_mut().enumerate() {
        let home = a.target_of[i];
        let depart = down_t0 + up.landing_delay(home);
        tr.hold_until(depart);
        tr.push(Segment::Move {
            t0: depart,
            duration: up.move_s,
            from: above[home],
            to: homes[home],
        });
        tr.hold_until(down_t0 + up.span_s);
    }
    let end = down_t0 + up.span_s;
    check_show_length("landing", end)?;
    timeline.push(Entry {
        name: "landing".into(),
        kind: EntryKind::Landing,
        t_start_s: landing_start,
        t_arrive_s: end,
        t_end_s: end,
    });
    entries.push(EntryReport {
        name: "landing".into(),
        kind: EntryKind::Landing,
        t_start_s: landing_start,
        move_s: end - landing_start,
        hold_s: 0.0,
        staggered: plan.staggered,
        plan: Some(plan.kind),
        layers: Some(up.layers),
        extra_s: Some(plan.extra_s()),
        close_pairs: plan.close_pair_count,
        assignment_cost_m2: Some(assignment_cost(&plan, &a.target_of, above)),
        assignment_lower_bound_m2: (board.landing.assignment == AssignmentKind::Optimal)
            .then_some(a.lower_bound_m2),
        min_distance_m: Some(plan.min_distance_m),
    });

    let drones = tracks
        .into_iter()
        .zip(colours)
        .enumerate()
        .map(|(i, (track, colour))| ShowDrone {
            name: drone_name(i),
            home: homes[i],
            track,
            colour,
        })
        .collect();
    Ok(Design {
        show: Show {
            name: board.name.clone(),
            drones,
            timeline,
            limits: lim.clone(),
            obstacles: board.obstacles.clone(),
            airspace: board.airspace,
            duration_s: end,
        },
        entries,
    })
}

fn matching(
    at: &str,
    kind: AssignmentKind,
    from: &[Vec3],
    to: &[Vec3],
    workers: Workers<'_>,
) -> Result<Assignment, DesignError> {
    let r = match kind {
        AssignmentKind::Optimal => assign::optimal(from, to, workers),
        AssignmentKind::Manual => assign::manual(from, to),
    };
    r.map_err(|error| DesignError::Assign {
        field: at.to_string(),
        error,
    })
}

/// Drone names as the show gives them: `Drone 1` is drone 0.
pub fn drone_name(i: usize) -> String {
    format!("Drone {}", i + 1)
}

fn transition_error(at: &str, name: &str, error: TransitionError) -> DesignError {
    DesignError::Transition {
        field: at.to_string(),
        name: name.to_string(),
        message: error.describe(drone_name),
        error: Box::new(error),
    }
}

/// Every point of a formation, placed, with its colour rule; exactly `n` of them.
fn formation_points(
    board: &Storyboard,
    at: &str,
    f: &FormationStep,
    n: usize,
    files: &FormationFiles,
) -> Result<Points, DesignError> {
    // Parts with a fixed count first, so the open part knows what remains.
    let fixed: usize = f.parts.iter().filter_map(|p| fixed_count(p, files)).sum();
    let mut positions = Vec::with_capacity(n);
    let mut colour_of = Vec::with_capacity(n);
    for (j, part) in f.parts.iter().enumerate() {
        let field = format!("{at}.parts[{j}]");
        let err = |message: String| DesignError::Formation {
            field: field.clone(),
            message,
        };
        let remaining = n.saturating_sub(fixed);
        let count = part.count.unwrap_or(remaining);
        let mut csv_colours: Vec<Option<Rgb>> = Vec::new();
        let local: Vec<Vec3> = match part.shape {
            ShapeKind::Grid => shapes::grid(
                part.rows.unwrap_or(0),
                part.cols.unwrap_or(0),
                part.spacing_m.unwrap_or(0.0),
            ),
            ShapeKind::Ring => shapes::ring(count, part.radius_m.unwrap_or(0.0)),
            ShapeKind::Sphere => shapes::sphere(count, part.radius_m.unwrap_or(0.0)),
            ShapeKind::Cube => {
                shapes::cube(part.counts.unwrap_or([0; 3]), part.spacing_m.unwrap_or(0.0))
            }
            ShapeKind::Line => shapes::line(count, part.spacing_m.unwrap_or(0.0)),
            ShapeKind::Text => shapes::text(
                part.text.as_deref().unwrap_or(""),
                part.pixel_m.unwrap_or(0.0),
                part.letter_gap_px.unwrap_or(1),
            )
            .map_err(|e| err(e.to_string()))?,
            ShapeKind::Csv => {
                let file = part.file.as_deref().unwrap_or("");
                let points = files
                    .get(file)
                    .ok_or_else(|| err(format!("{file}: not loaded")))?;
                csv_colours = points.iter().map(|p| p.colour).collect();
                points.iter().map(|p| Vec3::from(p.position)).collect()
            }
        };
        if local.is_empty() {
            return Err(err(format!(
                "shape \"{}\" gives no points ({} drones are left for it)",
                part.shape.name(),
                remaining
            )));
        }
        let placed = place(part, &local);
        let spec = part.colour.clone().or_else(|| f.colour.clone()).unwrap_or(
            if part.shape == ShapeKind::Csv {
                ColourSpec::Csv
            } else {
                ColourSpec::Uniform([255, 255, 255])
            },
        );
        colour_of.extend(point_colours(&spec, &placed, &csv_colours));
        positions.extend(placed);
    }
    if positions.len() != n {
        let parts: Vec<String> = f.parts.iter().map(|p| p.shape.name().to_string()).collect();
        return Err(DesignError::Formation {
            field: at.to_string(),
            message: format!(
                "formation \"{}\" has {} points ({}) for {} drones; every drone needs \
                 exactly one point",
                f.name,
                positions.len(),
                parts.join(" + "),
                n
            ),
        });
    }
    let _ = board;
    Ok(Points {
        positions,
        colour_of,
    })
}

/// The number of points a part gives without looking at the others (None for an
/// open ring, sphere or line).
fn fixed_count(p: &PartConfig, files: &FormationFiles) -> Option<usize> {
    match p.shape {
        ShapeKind::Grid => Some(p.rows.unwrap_or(0) * p.cols.unwrap_or(0)),
        ShapeKind::Cube => Some(p.counts.unwrap_or([0; 3]).iter().product()),
        ShapeKind::Ring | ShapeKind::Sphere | ShapeKind::Line => p.count,
        ShapeKind::Text => shapes::text(
            p.text.as_deref().unwrap_or(""),
            p.pixel_m.unwrap_or(1.0),
            p.letter_gap_px.unwrap_or(1),
        )
        .ok()
        .map(|v| v.len()),
        ShapeKind::Csv => files.get(p.file.as_deref().unwrap_or("")).map(Vec::len),
    }
}

/// Local shape coordinates → world: scale, the plane's axes, yaw about the vertical
/// through the centre, then the centre.
fn place(part: &PartConfig, local: &[Vec3]) -> Vec<Vec3> {
    let plane = part.plane.unwrap_or(match part.shape {
        ShapeKind::Csv | ShapeKind::Sphere | ShapeKind::Cube => Plane::Xy,
        _ => Plane::Xz,
    });
    let (s, c) = part.yaw_deg.to_radians().sin_cos();
    let center = Vec3::from(part.center);
    local
        .iter()
        .map(|q| {
            let q = q * part.scale;
            let w = match plane {
                Plane::Xy => q,
                Plane::Xz => Vec3::new(q.x, -q.z, q.y),
                Plane::Yz => Vec3::new(q.z, q.x, q.y),
            };
            center + Vec3::new(c * w.x - s * w.y, s * w.x + c * w.y, w.z)
        })
        .collect()
}

fn point_colours(spec: &ColourSpec, points: &[Vec3], csv: &[Option<Rgb>]) -> Vec<PointColour> {
    match spec {
        ColourSpec::Uniform(c) => vec![PointColour::Fixed(*c); points.len()],
        ColourSpec::Gradient { axis, from, to } => {
            let k = match axis {
                Axis::X => 0,
                Axis::Y => 1,
                Axis::Z => 2,
            };
            let lo = points.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
            let hi = points
                .iter()
                .map(|p| p[k])
                .fold(f64::NEG_INFINITY, f64::max);
            points
                .iter()
                .map(|p| {
                    let w = if hi > lo {
                        (p[k] - lo) / (hi - lo)
                    } else {
                        0.0
                    };
                    PointColour::Fixed(lerp(*from, *to, w))
                })
                .collect()
        }
        ColourSpec::ByIndex(palette) => {
            vec![PointColour::ByIndex(Arc::new(palette.clone())); points.len()]
        }
        ColourSpec::Rainbow => vec![PointColour::Rainbow; points.len()],
        ColourSpec::Csv => (0..points.len())
            .map(|i| PointColour::Fixed(csv.get(i).copied().flatten().unwrap_or([255; 3])))
            .collect(),
    }
}

fn resolve_colour(c: &PointColour, drone: usize, n: usize) -> Rgb {
    match c {
        PointColour::Fixed(c) => *c,
        PointColour::ByIndex(p) => p[drone % p.len()],
        PointColour::Rainbow => hue(drone as f64 / n as f64),
    }
}

fn lerp(a: Rgb, b: Rgb, w: f64) -> Rgb {
    let m = |x: u8, y: u8| (x as f64 + (y as f64 - x as f64) * w).round() as u8;
    [m(a[0], b[0]), m(a[1], b[1]), m(a[2], b[2])]
}

/// A fully saturated colour of hue `h` ∈ [0, 1) (HSV with S = V = 1).
fn hue(h: f64) -> Rgb {
    let x = (h.rem_euclid(1.0)) * 6.0;
    let f = x - x.floor();
    let (r, g, b) = match x as u32 {
        0 => (1.0, f, 0.0),
        1 => (1.0 - f, 1.0, 0.0),
        2 => (0.0, 1.0, f),
        3 => (0.0, 1.0 - f, 1.0),
        4 => (f, 0.0, 1.0),
        _ => (1.0, 0.0, 1.0 - f),
    };
    let q = |v: f64| (v * 255.0).round() as u8;
    [q(r), q(g), q(b)]
}

/// Where a detour's expanded formations may go: the storyboard's airspace (when it has
/// one) between the minimum navigation altitude and the maximum altitude.
fn transition_bounds(board: &Storyboard) -> transition::Bounds {
    let mut b = transition::Bounds::of_limits(&board.limits);
    if let Some(air) = &board.airspace {
        b.lo = b.lo.sup(&Vec3::from(air.min));
        b.hi = b.hi.inf(&Vec3::from(air.max));
    }
    b
}

/// Σ d² of the matching a plan flies (its goals may have been swapped), m².
fn assignment_cost(plan: &transition::TransitionPlan, target_of: &[usize], points: &[Vec3]) -> f64 {
    let from = plan
        .phases
        .first()
        .map(|p| p.from.as_slice())
        .unwrap_or(&[]);
    from.iter()
        .zip(target_of)
        .map(|(a, &j)| (points[j] - a).norm_squared())
        .sum()
}

fn travel_plan(
    board: &Storyboard,
    at: &str,
    tv: &TravelStep,
    current: &[Vec3],
    progress: &mut dyn FnMut(u64, u64),
) -> Result<crate::planning::Plan, DesignError> {
    let n = current.len().max(1) as f64;
    let centroid = current.iter().fold(Vec3::zeros(), |a, p| a + p) / n;
    let radius = current
        .iter()
        .map(|p| ((p.x - centroid.x).powi(2) + (p.y - centroid.y).powi(2)).sqrt())
        .fold(0.0f64, f64::max);
    let p = &tv.planner;
    let mut cfg = PlannerConfig::new(
        [centroid.x, centroid.y, centroid.z],
        [tv.to[0], tv.to[1], tv.to[2]],
    );
    if let Some(a) = p.algorithm {
        cfg.algorithm = a;
    }
    if let Some(h) = p.resolution_m {
        cfg.resolution_m = h;
    }
    cfg.margin_m = p
        .margin_m
        .unwrap_or(radius + 0.5 * board.limits.min_distance_m);
    if let Some(e) = p.episodes {
        cfg.episodes = e;
    }
    if let Some(m) = p.max_steps {
        cfg.max_steps = m;
    }
    if let Some(a) = p.alpha {
        cfg.alpha = a;
    }
    if let Some(z) = p.zeta {
        cfg.zeta = z;
    }
    if let Some(q) = p.q_init {
        cfg.q_init = q;
    }
    let leader = LeaderConfig {
        v_max: tv
            .v_max_mps
            .unwrap_or(2.0_f64.min(board.limits.max_speed_z_mps)),
        a_max: tv
            .a_max_mps2
            .unwrap_or(1.0_f64.min(board.limits.max_accel_mps2)),
        ..LeaderConfig::default()
    };
    let airspace = board.airspace.unwrap_or(crate::geometry::Airspace {
        min: [0.0; 3],
        max: [0.0; 3],
    });
    make_plan(
        &leader,
        Some(&cfg),
        &board.obstacles,
        &airspace,
        board.seed,
        progress,
    )
    .map_err(|error| DesignError::Travel {
        field: at.to_string(),
        name: tv.name.clone(),
        error: Box::new(error),
    })
}

mod checks;
pub use checks::MAX_SHOW_S;
use checks::{
    check_above_ground, check_airspace, check_clear_of_obstacles, check_layers_fit,
    check_paths_clear, check_show_length, check_spacing, paths_near_obstacle,
};
#[cfg(test)]
mod tests;
