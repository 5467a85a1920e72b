//! Storyboard files: a show designed as a sequence of formations (TOML, every table
//! `deny_unknown_fields`), and their validation.
//!
//! ```toml
//! name = "example"
//! [limits]                 # safety limits (Skybrush Studio's defaults)
//! min_distance_m = 3.0
//! [home]                   # the ground grid the drones take off from and land on
//! rows = 10
//! cols = 10
//! spacing_m = 4.0
//! [takeoff]
//! altitude_m = 6.0
//! [[steps]]                # formations and travels, in order
//! kind = "formation"
//! name = "ring"
//! hold_s = 10.0
//! transition = { assignment = "optimal", fade_s = 4.0 }
//! colour = { uniform = [255, 40, 0] }
//! [[steps.parts]]          # a formation is one or more generated or imported shapes
//! shape = "ring"
//! radius_m = 30.0
//! center = [0.0, 0.0, 40.0]
//! ```
//!
//! Compiling a storyboard into per-drone trajectories is [`super::design::compile`]; this module
//! only reads and checks the file. Field paths in errors are dotted like
//! `steps[2].parts[0].radius_m`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::geometry::{Airspace, Cylinder};
use crate::planning::{Algorithm, QInit};
use crate::show::check::Limits;
use crate::show::track::Rgb;
pub use crate::validation::ConfigError;

/// Why a storyboard could not be read: the scenario loader's error (the file, then
/// the parser's message with its line, or the field and the allowed range).
pub type StoryboardError = ConfigError;

/// A whole storyboard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Storyboard {
    /// Short name of the show.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Seed of the travel planner's exploration (0).
    #[serde(default)]
    pub seed: u64,
    /// Safety limits, used to design the transitions and to check the show.
    #[serde(default)]
    pub limits: Limits,
    /// The ground grid of home positions: the drones, in drone order.
    pub home: HomeConfig,
    /// The vertical climb from the home grid.
    #[serde(default)]
    pub takeoff: TakeoffConfig,
    /// The return to the home grid.
    #[serde(default)]
    pub landing: LandingConfig,
    /// Formations and travels, in show order (at least one).
    pub steps: Vec<StepConfig>,
    /// Vertical cylindrical obstacles the travels plan around.
    #[serde(default)]
    pub obstacles: Vec<Cylinder>,
    /// The airspace box; required by travels (their planning grid covers it).
    #[serde(default)]
    pub airspace: Option<Airspace>,
}

/// The ground grid of home positions (`[home]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HomeConfig {
    /// Rows of the grid (along y), ≥ 1.
    pub rows: usize,
    /// Columns of the grid (along x), ≥ 1.
    pub cols: usize,
    /// Distance between neighbouring home positions, m (e.g. 4.0).
    pub spacing_m: f64,
    /// Number of drones, ≤ rows × cols; the last row is partly filled (rows × cols).
    #[serde(default)]
    pub count: Option<usize>,
    /// Centre of the grid (x, y), m, world frame ([0, 0]).
    #[serde(default)]
    pub center: [f64; 2],
    /// Ground height z of the grid, m (0.0).
    #[serde(default)]
    pub altitude_m: f64,
}

/// The climb from the home grid (`[takeoff]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TakeoffConfig {
    /// Height above the home grid reached straight up before the first transition, m
    /// (5.0; must clear limits.min_nav_altitude_m).
    pub altitude_m: f64,
    /// LED colour on the ground and during the climb ([255, 255, 255]).
    pub colour: Rgb,
}

impl Default for TakeoffConfig {
    fn default() -> Self {
        Self {
            altitude_m: 5.0,
            colour: [255, 255, 255],
        }
    }
}

/// The return to the home grid (`[landing]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LandingConfig {
    /// Which home position each drone lands on: `"optimal"` (the assignment minimising
    /// Σ d², any free home) or `"manual"` (every drone back to its own home) ("optimal").
    pub assignment: AssignmentKind,
    /// Colour faded to during the return (None: keep the last formation's colours).
    pub colour: Option<Rgb>,
}

impl Default for LandingConfig {
    fn default() -> Self {
        Self {
            assignment: AssignmentKind::Optimal,
            colour: None,
        }
    }
}

/// One step of the show: a formation to fly to and hold, or a travel of the current
/// formation along a planned path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StepConfig {
    /// Transition into a formation, then hold it.
    Formation(FormationStep),
    /// Move the current formation as a whole along the virtual leader's planned path.
    Travel(TravelStep),
}

/// A formation (`kind = "formation"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormationStep {
    /// Name, shown in reports.
    pub name: String,
    /// How long the formation is held once reached, s (20.0, Skybrush's default), ≥ 0.
    #[serde(default)]
    pub hold_s: Option<f64>,
    /// Time the formation must be reached, s from show start (None: as soon as the
    /// limits allow). Fixes the transition's duration.
    #[serde(default)]
    pub start_s: Option<f64>,
    /// How the drones get there.
    #[serde(default)]
    pub transition: TransitionConfig,
    /// Colour of the parts that set none (white).
    #[serde(default)]
    pub colour: Option<ColourSpec>,
    /// The shapes the formation is made of; together exactly one point per drone.
    pub parts: Vec<PartConfig>,
}

/// How a transition is planned (`transition = { … }`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TransitionConfig {
    /// `"optimal"` (minimum Σ of squared distances) or `"manual"` (n-th drone to the
    /// n-th point) ("optimal").
    pub assignment: AssignmentKind,
    /// Fixed duration, s (None: the shortest within the limits, staggered if needed).
    pub duration_s: Option<f64>,
    /// Colour fade from the start of the transition, s (None: the whole transition).
    pub fade_s: Option<f64>,
}

impl Default for TransitionConfig {
    fn default() -> Self {
        Self {
            assignment: AssignmentKind::Optimal,
            duration_s: None,
            fade_s: None,
        }
    }
}

/// Drone → point matching of a transition.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AssignmentKind {
    /// Minimum sum of squared distances.
    Optimal,
    /// The n-th drone to the n-th point.
    Manual,
}

/// A travel (`kind = "travel"`): the formation's centroid follows the leader's path
/// planned from where it is to `to` (Q-learning or A* on the grid, B-spline, timing),
/// and every drone keeps its place relative to it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TravelStep {
    /// Name, shown in reports.
    pub name: String,
    /// Where the formation's centroid goes (x, y, z), m, world frame.
    pub to: [f64; 3],
    /// Hold at the destination, s (0.0).
    #[serde(default)]
    pub hold_s: Option<f64>,
    /// Speed limit of the travel |Ṗ_0|, m/s (2.0; at most both speed limits).
    #[serde(default)]
    pub v_max_mps: Option<f64>,
    /// Acceleration limit of the travel |P̈_0|, m/s² (1.0; at most limits.max_accel_mps2).
    #[serde(default)]
    pub a_max_mps2: Option<f64>,
    /// The grid planner; every field optional, defaults as the scenario's `[planner]`
    /// except `margin_m`.
    #[serde(default)]
    pub planner: TravelPlanner,
}

/// Planner settings of a travel (`planner = { … }`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TravelPlanner {
    /// `"qlearning"` or `"astar"` ("qlearning").
    pub algorithm: Option<Algorithm>,
    /// Grid resolution h, m (1.0).
    pub resolution_m: Option<f64>,
    /// Obstacle inflation, m (the formation's horizontal radius about its centroid plus
    /// limits.min_distance_m / 2, so every drone keeps clear, not only the centroid).
    pub margin_m: Option<f64>,
    /// Training episodes (3000).
    pub episodes: Option<u64>,
    /// Step cap per episode (2000).
    pub max_steps: Option<u64>,
    /// Learning rate α (0.1).
    pub alpha: Option<f64>,
    /// Discount ζ (0.8).
    pub zeta: Option<f64>,
    /// `"zero"` or `"optimistic"` ("zero").
    pub q_init: Option<QInit>,
}

/// Which generated or imported shape a part is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    /// rows × cols points at `spacing_m` (needs rows, cols, spacing_m).
    Grid,
    /// `count` points on a circle of `radius_m`.
    Ring,
    /// `count` points on a sphere of `radius_m` (Fibonacci lattice).
    Sphere,
    /// A lattice of `counts` = [nx, ny, nz] points at `spacing_m`.
    Cube,
    /// `count` points on a straight line at `spacing_m`.
    Line,
    /// `text` in the built-in 5×7 dot font, dots `pixel_m` apart.
    Text,
    /// Points of a static-formation CSV `file` (`Name,x_m,y_m,z_m,Red,Green,Blue`).
    Csv,
}

impl ShapeKind {
    /// The name used in the file.
    pub fn name(self) -> &'static str {
        match self {
            ShapeKind::Grid => "grid",
            ShapeKind::Ring => "ring",
            ShapeKind::Sphere => "sphere",
            ShapeKind::Cube => "cube",
            ShapeKind::Line => "line",
            ShapeKind::Text => "text",
            ShapeKind::Csv => "csv",
        }
    }

    /// The shape-specific fields this shape requires and accepts.
    fn fields(self) -> (&'static [&'static str], &'static [&'static str]) {
        match self {
            ShapeKind::Grid => (&["rows", "cols", "spacing_m"], &[]),
            ShapeKind::Ring => (&["radius_m"], &["count"]),
            ShapeKind::Sphere => (&["radius_m"], &["count"]),
            ShapeKind::Cube => (&["counts", "spacing_m"], &[]),
            ShapeKind::Line => (&["spacing_m"], &["count"]),
            ShapeKind::Text => (&["text", "pixel_m"], &["letter_gap_px"]),
            ShapeKind::Csv => (&["file"], &[]),
        }
    }
}

/// The plane a flat shape is drawn in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Plane {
    /// Horizontal: local (x, y, z) → world (x, y, z).
    Xy,
    /// Vertical, readable from the −y side: local (x, y, z) → world (x, −z, y).
    Xz,
    /// Vertical, readable from the +x side: local (x, y, z) → world (z, x, y).
    Yz,
}

/// One shape of a formation (`[[steps.parts]]`). Fields a shape does not use are
/// refused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartConfig {
    /// The shape.
    pub shape: ShapeKind,
    /// Points of a ring, sphere or line (the drones no other part takes).
    #[serde(default)]
    pub count: Option<usize>,
    /// Rows of a grid.
    #[serde(default)]
    pub rows: Option<usize>,
    /// Columns of a grid.
    #[serde(default)]
    pub cols: Option<usize>,
    /// Points per axis [nx, ny, nz] of a cube lattice.
    #[serde(default)]
    pub counts: Option<[usize; 3]>,
    /// Distance between neighbouring points of a grid, cube or line, m.
    #[serde(default)]
    pub spacing_m: Option<f64>,
    /// Radius of a ring or sphere, m.
    #[serde(default)]
    pub radius_m: Option<f64>,
    /// The text of a text shape (the font's characters; `\n` starts a line).
    #[serde(default)]
    pub text: Option<String>,
    /// Distance between two dots of the font, m.
    #[serde(default)]
    pub pixel_m: Option<f64>,
    /// Empty dot columns between letters (1).
    #[serde(default)]
    pub letter_gap_px: Option<usize>,
    /// A static-formation CSV, relative to the storyboard file.
    #[serde(default)]
    pub file: Option<String>,
    /// Where the shape's centre goes (x, y, z), m, world frame; a CSV's points are
    /// offset by it ([0, 0, 0]).
    #[serde(default)]
    pub center: [f64; 3],
    /// Plane of a flat shape ("xz" for grid, ring, line and text: vertical, facing the
    /// −y side; "xy" for CSV points, which keep their own frame).
    #[serde(default)]
    pub plane: Option<Plane>,
    /// Rotation about the vertical axis through `center`, degrees (0).
    #[serde(default)]
    pub yaw_deg: f64,
    /// Scale applied to the shape before it is placed (1.0).
    #[serde(default = "one")]
    pub scale: f64,
    /// Colour of this part's points (the formation's colour when unset).
    #[serde(default)]
    pub colour: Option<ColourSpec>,
}

fn one() -> f64 {
    1.0
}

/// How a part's drones are coloured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ColourSpec {
    /// One colour: `{ uniform = [255, 0, 0] }`.
    Uniform(Rgb),
    /// Linear from `from` at the part's lowest coordinate on `axis` to `to` at its
    /// highest: `{ gradient = { axis = "z", from = […], to = […] } }`.
    Gradient {
        /// World axis of the gradient.
        axis: Axis,
        /// Colour at the low end.
        from: Rgb,
        /// Colour at the high end.
        to: Rgb,
    },
    /// Drone i takes `palette[i mod len]`, following the drone, not the point:
    /// `{ by_index = [[…], […]] }`.
    ByIndex(Vec<Rgb>),
    /// A hue wheel over drone indices: `"rainbow"`.
    Rainbow,
    /// The colours of the CSV's points: `"csv"` (the default for CSV parts).
    Csv,
}

/// A world axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// x (north).
    X,
    /// y (west).
    Y,
    /// z (up).
    Z,
}

/// Largest show a storyboard may describe (drones).
pub const MAX_SHOW_DRONES: usize = 100_000;
/// Largest storyboard file read, bytes.
pub const MAX_FILE_BYTES: u64 = 16 << 20;

impl Storyboard {
    /// Parse and validate storyboard TOML; `origin` names the file in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, StoryboardError> {
        let board: Storyboard = toml::from_str(text).map_err(|e| StoryboardError::Parse {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        board
            .validate()
            .map_err(|(field, message)| StoryboardError::Invalid {
                path: origin.to_string(),
                field,
                message,
            })?;
        Ok(board)
    }

    /// Number of drones (the home grid's).
    pub fn drones(&self) -> usize {
        self.home.count.unwrap_or(self.home.rows * self.home.cols)
    }

    /// Check every value's range; the error is (field, message).
    pub fn validate(&self) -> Result<(), (String, String)> {
        let bad = |f: &str, m: String| Err((f.to_string(), m));
        if let Err(e) = self.limits.validate() {
            return bad("limits", e.to_string());
        }
        let h = &self.home;
        if h.rows == 0 || h.cols == 0 {
            return bad("home", "rows and cols must be at least 1".into());
        }
        let cells = h.rows.saturating_mul(h.cols);
        if cells > MAX_SHOW_DRONES && h.count.is_none() {
            return bad(
                "home",
                format!("{cells} drones; a show may have 1 to {MAX_SHOW_DRONES}"),
            );
        }
        if let Some(c) = h.count
            && (c == 0 || c > cells || c > MAX_SHOW_DRONES)
        {
            return bad(
                "home.count",
                format!(
                    "{c}; allowed 1 to rows × cols = {}",
                    cells.min(MAX_SHOW_DRONES)
                ),
            );
        }
        finite_range("home.spacing_m", h.spacing_m, 0.1, 1000.0)?;
        finite_range("home.center[0]", h.center[0], -1e5, 1e5)?;
        finite_range("home.center[1]", h.center[1], -1e5, 1e5)?;
        finite_range("home.altitude_m", h.altitude_m, -1e4, 1e4)?;
        let lim = &self.limits;
        finite_range(
            "takeoff.altitude_m",
            self.takeoff.altitude_m,
            lim.min_nav_altitude_m,
            lim.max_altitude_m - h.altitude_m,
        )?;
        if self.takeoff.altitude_m + h.altitude_m <= lim.min_nav_altitude_m {
            return bad(
                "takeoff.altitude_m",
                format!(
                    "{} m above a ground at {} m stays below limits.min_nav_altitude_m {} m",
                    self.takeoff.altitude_m, h.altitude_m, lim.min_nav_altitude_m
                ),
            );
        }
        if self.steps.is_empty() {
            return bad("steps", "a show needs at least one formation".into());
        }
        if !matches!(self.steps[0], StepConfig::Formation(_)) {
            return bad(
                "steps[0]",
                "the first step must be a formation (a travel moves a formation)".into(),
            );
        }
        for (k, o) in self.obstacles.iter().enumerate() {
            let f = format!("obstacles[{k}]");
            finite_range(&format!("{f}.radius"), o.radius, 1e-3, 1e4)?;
            finite_range(&format!("{f}.center[0]"), o.center[0], -1e5, 1e5)?;
            finite_range(&format!("{f}.center[1]"), o.center[1], -1e5, 1e5)?;
            if o.z_max <= o.z_min
                || !o.z_max.is_finite()
                || !o.z_min.is_finite()
                || o.z_max.is_nan()
            {
                return bad(
                    &f,
                    format!("z_max {} must exceed z_min {}", o.z_max, o.z_min),
                );
            }
        }
        if let Some(a) = &self.airspace
            && !(0..3).all(|i| a.min[i].is_finite() && a.max[i].is_finite() && a.min[i] < a.max[i])
        {
            return bad("airspace", "min must be below max on every axis".into());
        }
        for (k, step) in self.steps.iter().enumerate() {
            match step {
                StepConfig::Formation(f) => self.validate_formation(k, f)?,
                StepConfig::Travel(t) => self.validate_travel(k, t)?,
            }
        }
        Ok(())
    }

    fn validate_formation(&self, k: usize, f: &FormationStep) -> Result<(), (String, String)> {
        let at = format!("steps[{k}]");
        if let Some(hold) = f.hold_s {
            finite_range(&format!("{at}.hold_s"), hold, 0.0, 86_400.0)?;
        }
        if let Some(s) = f.start_s {
            finite_range(&format!("{at}.start_s"), s, 0.0, 86_400.0)?;
            if f.transition.duration_s.is_some() {
                return Err((
                    format!("{at}.start_s"),
                    "set either start_s or transition.duration_s, not both".into(),
                ));
            }
        }
        if let Some(d) = f.transition.duration_s {
            finite_range(&format!("{at}.transition.duration_s"), d, 0.0, 86_400.0)?;
        }
        if let Some(d) = f.transition.fade_s {
            finite_range(&format!("{at}.transition.fade_s"), d, 0.0, 86_400.0)?;
        }
        if let Some(c) = &f.colour {
            validate_colour(&format!("{at}.colour"), c, false)?;
        }
        if f.parts.is_empty() {
            return Err((
                format!("{at}.parts"),
                "a formation needs at least one part".into(),
            ));
        }
        let open = f
            .parts
            .iter()
            .filter(|p| {
                matches!(
                    p.shape,
                    ShapeKind::Ring | ShapeKind::Sphere | ShapeKind::Line
                ) && p.count.is_none()
            })
            .count();
        if open > 1 {
            return Err((
                format!("{at}.parts"),
                "at most one part may leave its count unset (it takes the remaining drones)".into(),
            ));
        }
        for (j, p) in f.parts.iter().enumerate() {
            validate_part(&format!("{at}.parts[{j}]"), p)?;
        }
        Ok(())
    }

    fn validate_travel(&self, k: usize, t: &TravelStep) -> Result<(), (String, String)> {
        let at = format!("steps[{k}]");
        let Some(air) = &self.airspace else {
            return Err((
                at,
                "a travel plans its path on a grid over the airspace: add [airspace]".into(),
            ));
        };
        for i in 0..3 {
            finite_range(&format!("{at}.to[{i}]"), t.to[i], air.min[i], air.max[i])?;
        }
        if let Some(h) = t.hold_s {
            finite_range(&format!("{at}.hold_s"), h, 0.0, 86_400.0)?;
        }
        let lim = &self.limits;
        let vmax = lim.max_speed_xy_mps.min(lim.max_speed_z_mps);
        if let Some(v) = t.v_max_mps {
            finite_range(&format!("{at}.v_max_mps"), v, 0.01, vmax)?;
        }
        if let Some(a) = t.a_max_mps2 {
            finite_range(&format!("{at}.a_max_mps2"), a, 0.01, lim.max_accel_mps2)?;
        }
        let p = &t.planner;
        if let Some(h) = p.resolution_m {
            finite_range(&format!("{at}.planner.resolution_m"), h, 0.05, 100.0)?;
        }
        if let Some(m) = p.margin_m {
            finite_range(&format!("{at}.planner.margin_m"), m, 0.0, 1000.0)?;
        }
        Ok(())
    }

    /// Resolve a part's CSV path against the storyboard's directory.
    pub fn resolve(base: &Path, file: &str) -> PathBuf {
        let p = Path::new(file);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            base.join(p)
        }
    }
}

fn validate_part(at: &str, p: &PartConfig) -> Result<(), (String, String)> {
    let (required, optional) = p.shape.fields();
    let present: [(&str, bool); 9] = [
        ("count", p.count.is_some()),
        ("rows", p.rows.is_some()),
        ("cols", p.cols.is_some()),
        ("counts", p.counts.is_some()),
        ("spacing_m", p.spacing_m.is_some()),
        ("radius_m", p.radius_m.is_some()),
        ("text", p.text.is_some()),
        ("pixel_m", p.pixel_m.is_some()),
        ("letter_gap_px", p.letter_gap_px.is_some()),
    ];
    let present_file = ("file", p.file.is_some());
    for (name, set) in present.iter().copied().chain([present_file]) {
        let needed = required.contains(&name);
        let allowed = needed || optional.contains(&name);
        if set && !allowed {
            return Err((
                format!("{at}.{name}"),
                format!("not a field of shape \"{}\"", p.shape.name()),
            ));
        }
        if !set && needed {
            return Err((
                format!("{at}.{name}"),
                format!("shape \"{}\" needs it", p.shape.name()),
            ));
        }
    }
    let count_ok = |f: &str, v: usize| {
        if v == 0 || v > MAX_SHOW_DRONES {
            Err((
                format!("{at}.{f}"),
                format!("{v}; allowed 1 to {MAX_SHOW_DRONES}"),
            ))
        } else {
            Ok(())
        }
    };
    if let Some(c) = p.count {
        count_ok("count", c)?;
    }
    if let Some(r) = p.rows {
        count_ok("rows", r)?;
    }
    if let Some(c) = p.cols {
        count_ok("cols", c)?;
    }
    if let Some(c) = p.counts {
        for (i, v) in c.iter().enumerate() {
            count_ok(&format!("counts[{i}]"), *v)?;
        }
        let total = c.iter().try_fold(1usize, |a, &b| a.checked_mul(b));
        if total.is_none_or(|t| t > MAX_SHOW_DRONES) {
            return Err((
                format!("{at}.counts"),
                format!("{c:?} makes more than {MAX_SHOW_DRONES} points"),
            ));
        }
    }
    if let (Some(r), Some(c)) = (p.rows, p.cols)
        && r.checked_mul(c).is_none_or(|t| t > MAX_SHOW_DRONES)
    {
        return Err((
            format!("{at}.rows"),
            format!("{r} × {c} makes more than {MAX_SHOW_DRONES} points"),
        ));
    }
    if let Some(s) = p.spacing_m {
        finite_range(&format!("{at}.spacing_m"), s, 0.01, 1e4)?;
    }
    if let Some(r) = p.radius_m {
        finite_range(&format!("{at}.radius_m"), r, 0.01, 1e4)?;
    }
    if let Some(px) = p.pixel_m {
        finite_range(&format!("{at}.pixel_m"), px, 0.01, 1e3)?;
    }
    if let Some(g) = p.letter_gap_px
        && g > 20
    {
        return Err((
            format!("{at}.letter_gap_px"),
            format!("{g}; allowed 0 to 20"),
        ));
    }
    if let Some(t) = &p.text
        && t.trim().is_empty()
    {
        return Err((format!("{at}.text"), "empty".into()));
    }
    for i in 0..3 {
        finite_range(&format!("{at}.center[{i}]"), p.center[i], -1e5, 1e5)?;
    }
    finite_range(&format!("{at}.yaw_deg"), p.yaw_deg, -360.0, 360.0)?;
    finite_range(&format!("{at}.scale"), p.scale, 1e-3, 1e3)?;
    if let Some(c) = &p.colour {
        validate_colour(&format!("{at}.colour"), c, p.shape == ShapeKind::Csv)?;
    }
    Ok(())
}

fn validate_colour(at: &str, c: &ColourSpec, csv: bool) -> Result<(), (String, String)> {
    match c {
        ColourSpec::ByIndex(p) if p.is_empty() => {
            Err((at.to_string(), "by_index needs at least one colour".into()))
        }
        ColourSpec::Csv if !csv => Err((
            at.to_string(),
            "\"csv\" colours only a part with shape = \"csv\"".into(),
        )),
        _ => Ok(()),
    }
}

fn finite_range(field: &str, v: f64, lo: f64, hi: f64) -> Result<(), (String, String)> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err((field.to_string(), format!("{v}; allowed {lo} to {hi}")))
    }
}
