//! `swarmshow bench --shows N,…`: how long designing, checking and writing a show of N
//! drones takes on this machine (wall clock; this module is the only show code that
//! reads a clock, and nothing it measures feeds back into a show).
//!
//! The benchmark show is generated for any N: a home grid at 4.5 m → a horizontal
//! grid at 4.5 m → a sphere → the grid turned by 45° and spread to 5 m → landing, with the
//! optimal assignment in every transition, each formation held 6 minutes so that the
//! show lasts over 20 minutes (the check then covers 20 minutes at 4 fps). Its ceiling is raised to 400 m so that a
//! 10,000-drone sphere at a 3 m minimum distance fits.

use std::time::Instant;

use swarmshow_core::show::check;
use swarmshow_core::show::design::{Design, FormationFiles, compile};
use swarmshow_core::show::storyboard::Storyboard;
use swarmshow_core::workers::Workers;
use swarmshow_formats::skybrush;
use swarmshow_runtime::show::files::ShowError;

/// One measurement of the show tools.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ShowBench {
    /// Drones.
    pub drones: usize,
    /// Formations flown (landing excluded).
    pub formations: usize,
    /// Duration of the designed show, s.
    pub duration_s: f64,
    /// Compiling the storyboard (assignments, transitions, staggering), s.
    pub design_s: f64,
    /// The safety check at 4 fps, s.
    pub check_s: f64,
    /// Frames checked.
    pub frames: u64,
    /// Writing the Skybrush zip at 4 fps as `design` writes it (streamed, on the same
    /// workers), into a sink that only counts the bytes (no disk), s.
    pub write_s: f64,
    /// Size of the zip, bytes.
    pub zip_bytes: usize,
    /// Largest Σd² / lower bound over the transitions (1 = proven optimal).
    pub worst_assignment_factor: f64,
    /// Drones staggered over all transitions.
    pub staggered: usize,
    /// Whether the show passed the check.
    pub passed: bool,
}

/// A seekable sink that keeps nothing but the length of what was written: the
/// benchmark's zip is measured, not stored (427 MB for 10,000 drones).
#[derive(Debug, Default)]
struct ByteCount {
    position: u64,
    len: u64,
}

impl std::io::Write for ByteCount {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.position += buf.len() as u64;
        self.len = self.len.max(self.position);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl std::io::Seek for ByteCount {
    fn seek(&mut self, to: std::io::SeekFrom) -> std::io::Result<u64> {
        let target = match to {
            std::io::SeekFrom::Start(p) => Some(p),
            std::io::SeekFrom::End(d) => self.len.checked_add_signed(d),
            std::io::SeekFrom::Current(d) => self.position.checked_add_signed(d),
        };
        self.position = target.ok_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "seek before the start")
        })?;
        Ok(self.position)
    }
}

/// The most nearly square rows × cols = n (rows ≤ cols).
pub fn grid_dims(n: usize) -> (usize, usize) {
    let mut rows = (n as f64).sqrt().floor() as usize;
    while rows > 1 && !n.is_multiple_of(rows) {
        rows -= 1;
    }
    (rows.max(1), n / rows.max(1))
}

/// The benchmark storyboard for `n` drones (module docs).
pub fn storyboard(n: usize) -> Result<Storyboard, ShowError> {
    let (rows, cols) = grid_dims(n);
    // Every formation spaced ≥ √2 × 3 m (CAPT: synchronised optimal transitions keep
    // 3 m); the sphere's radius from its spacing rule (≥ 0.916 of the ideal spacing for
    // N ≥ 100), with 10 % margin.
    let radius = (0.308 * 4.3 * 1.1 * (n as f64).sqrt()).max(8.0);
    let text = format!(
        r#"name = "bench-{n}"
[limits]
max_altitude_m = 400.0
[home]
rows = {rows}
cols = {cols}
spacing_m = 4.5
[takeoff]
altitude_m = 6.0
[[steps]]
kind = "formation"
name = "grid"
hold_s = 360.0
[[steps.parts]]
shape = "grid"
rows = {rows}
cols = {cols}
spacing_m = 4.5
plane = "xy"
center = [0.0, 0.0, 30.0]
[[steps]]
kind = "formation"
name = "sphere"
hold_s = 360.0
colour = "rainbow"
[[steps.parts]]
shape = "sphere"
radius_m = {radius}
center = [0.0, 0.0, {z}]
[[steps]]
kind = "formation"
name = "turned grid"
hold_s = 360.0
[[steps.parts]]
shape = "grid"
rows = {rows}
cols = {cols}
spacing_m = 5.0
plane = "xy"
yaw_deg = 45.0
center = [0.0, 0.0, 40.0]
"#,
        z = radius + 20.0
    );
    Ok(Storyboard::from_toml(&text, "bench storyboard")?)
}

/// Design, check and write the benchmark show of `n` drones on `workers`, timing each
/// step.
pub fn measure(n: usize, workers: Workers<'_>) -> Result<ShowBench, ShowError> {
    let board = storyboard(n)?;
    let started = Instant::now();
    let Design { show, entries } = compile(&board, &FormationFiles::new(), workers, &mut |_, _| {})
        .map_err(|error| ShowError::Design {
            path: "bench storyboard".into(),
            error: Box::new(error),
        })?;
    let design_s = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let report = check::check(&show, &show.limits, 4.0, workers, &mut |_, _| {})?;
    let check_s = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let samples = skybrush::ShowSamples::new(&show, 4.0);
    let zip = skybrush::write_zip_to(ByteCount::default(), &samples, "bench", workers)?;
    let write_s = started.elapsed().as_secs_f64();
    let worst_assignment_factor = entries
        .iter()
        .filter_map(
            |e| match (e.assignment_cost_m2, e.assignment_lower_bound_m2) {
                (Some(c), Some(lb)) if lb > 0.0 => Some(c / lb),
                _ => None,
            },
        )
        .fold(1.0f64, f64::max);
    Ok(ShowBench {
        drones: n,
        formations: entries
            .iter()
            .filter(|e| e.kind == swarmshow_core::show::EntryKind::Formation)
            .count(),
        duration_s: show.duration_s,
        design_s,
        check_s,
        frames: report.frames,
        write_s,
        zip_bytes: zip.len as usize,
        worst_assignment_factor,
        staggered: entries.iter().map(|e| e.staggered).sum(),
        passed: report.passed(),
    })
}

/// The table `swarmshow bench --shows` prints.
pub fn table(rows: &[ShowBench]) -> String {
    let mut out = format!(
        "{:>7} {:>6} {:>10} {:>10} {:>9} {:>8} {:>9} {:>10} {:>11} {:>9} {:>6}\n",
        "drones",
        "forms",
        "show (s)",
        "design s",
        "check s",
        "frames",
        "write s",
        "zip MB",
        "Σd²/bound",
        "staggered",
        "check"
    );
    for r in rows {
        out += &format!(
            "{:>7} {:>6} {:>10.1} {:>10.2} {:>9.2} {:>8} {:>9.2} {:>10.2} {:>11.4} {:>9} {:>6}\n",
            r.drones,
            r.formations,
            r.duration_s,
            r.design_s,
            r.check_s,
            r.frames,
            r.write_s,
            r.zip_bytes as f64 / 1e6,
            r.worst_assignment_factor,
            r.staggered,
            if r.passed { "pass" } else { "FAIL" }
        );
    }
    out
}

/// One measurement of the transition planner (`swarmshow bench --transitions N,…`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TransitionBench {
    /// Drones.
    pub drones: usize,
    /// Spacing of both formations, m.
    pub spacing_m: f64,
    /// The optimal assignment, s.
    pub assign_s: f64,
    /// Planning the transition (conflict searches, staggering, detour), s.
    pub plan_s: f64,
    /// What the plan needed.
    pub plan: &'static str,
    /// The synchronised straight-line plan's duration, s.
    pub straight_s: f64,
    /// The plan's duration, s.
    pub duration_s: f64,
    /// Drones staggered.
    pub staggered: usize,
    /// Pairs closer than the minimum distance in the plan.
    pub close_pairs: usize,
    /// Closest approach in the plan, m.
    pub min_distance_m: f64,
}

/// The formations of the transition benchmark for `n` drones `spacing` apart: a
/// horizontal grid at 20 m (rows × cols of [`grid_dims`]) and a cubic lattice (side
/// ⌈∛n⌉, the last layer part full) whose bottom is at 40 m, both centred on the z axis.
/// Straight paths from a plane into a volume converge: at the minimum distance they
/// conflict, at √2 times it (CAPT) they cannot.
pub fn transition_formations(
    n: usize,
    spacing: f64,
) -> (Vec<swarmshow_core::Vec3>, Vec<swarmshow_core::Vec3>) {
    use swarmshow_core::Vec3;
    let (rows, cols) = grid_dims(n);
    let grid = (0..n)
        .map(|i| {
            let (r, c) = ((i / cols) as f64, (i % cols) as f64);
            Vec3::new(
                (c - 0.5 * (cols as f64 - 1.0)) * spacing,
                (r - 0.5 * (rows as f64 - 1.0)) * spacing,
                20.0,
            )
        })
        .collect();
    let side = (n as f64).cbrt().ceil() as usize;
    let half = 0.5 * (side as f64 - 1.0);
    let cube = (0..n)
        .map(|i| {
            let (x, y, z) = (i % side, i / side % side, i / (side * side));
            Vec3::new(
                (x as f64 - half) * spacing,
                (y as f64 - half) * spacing,
                40.0 + z as f64 * spacing,
            )
        })
        .collect();
    (grid, cube)
}

/// Assign and plan the benchmark transition of `n` drones at `spacing_factor` × the
/// default minimum distance, timing each (wall clock).
pub fn measure_transition(
    n: usize,
    spacing_factor: f64,
    workers: Workers<'_>,
) -> Result<TransitionBench, ShowError> {
    use swarmshow_core::show::{assign, transition};
    let limits = check::Limits {
        max_altitude_m: 400.0,
        ..check::Limits::default()
    };
    let spacing = spacing_factor * limits.min_distance_m;
    let (from, points) = transition_formations(n, spacing);
    let started = Instant::now();
    let a = assign::optimal(&from, &points, workers).map_err(|e| ShowError::Invalid {
        field: "--transitions".into(),
        message: e.to_string(),
    })?;
    let assign_s = started.elapsed().as_secs_f64();
    let to: Vec<_> = a.target_of.iter().map(|&j| points[j]).collect();
    let started = Instant::now();
    let plan = transition::plan(&from, &to, 0.0, &limits, transition::Options::new(&limits))
        .map_err(|e| ShowError::Invalid {
            field: "--transitions".into(),
            message: e.to_string(),
        })?;
    let plan_s = started.elapsed().as_secs_f64();
    Ok(TransitionBench {
        drones: n,
        spacing_m: spacing,
        assign_s,
        plan_s,
        plan: plan.kind.as_str(),
        straight_s: plan.straight_s,
        duration_s: plan.duration_s,
        staggered: plan.staggered,
        close_pairs: plan.close_pair_count,
        min_distance_m: plan.min_distance_m,
    })
}

/// The table `swarmshow bench --transitions` prints.
pub fn transition_table(rows: &[TransitionBench]) -> String {
    let mut out = format!(
        "{:>7} {:>9} {:>9} {:>8} {:>13} {:>11} {:>10} {:>9} {:>9} {:>6} {:>9}\n",
        "drones",
        "spacing",
        "assign s",
        "plan s",
        "plan",
        "straight s",
        "duration s",
        "extra s",
        "staggered",
        "close",
        "closest"
    );
    for r in rows {
        out += &format!(
            "{:>7} {:>7.3} m {:>9.2} {:>8.2} {:>13} {:>11.2} {:>10.2} {:>9.2} {:>9} {:>6} {:>7.3} m\n",
            r.drones,
            r.spacing_m,
            r.assign_s,
            r.plan_s,
            r.plan,
            r.straight_s,
            r.duration_s,
            r.duration_s - r.straight_s,
            r.staggered,
            r.close_pairs,
            r.min_distance_m
        );
    }
    out
}
