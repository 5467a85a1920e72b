//! `swarmshow plot`: SVG pictures of one flight (plotters, SVG backend).
//!
//! - `top.svg`, `side.svg`: the trajectories P_i(t) in the x–y and x–z planes with the
//!   obstacles (cylinders: discs from above, rectangles from the side, with the R_s
//!   margin dashed), the leader's path P_0 and the slots P_i^d = P_0 − Δ_i0;
//! - `formation_error.svg`: |P̃_i| = |P_i − P_i^d| against time;
//! - `separation.svg`: the smallest inter-drone distance and obstacle clearance against
//!   time, with the R_s and R_d lines;
//! - `attitude.svg`: Θ against the filtered command Θ^d, per axis (6-DOF only);
//! - `eso.svg`: the ESO's D̂ against the true D(t), per axis (with the ESO only);
//! - `lyapunov.svg`: L_formation (and Σ U_rep), L_attitude, L_observer on log axes.
//!
//! No font backend is compiled in: plotters writes text as SVG `<text>` elements that
//! the viewer renders, and sizes labels with its built-in estimate, so the crate needs
//! no system font library. Values outside an axis range are clamped to its edge.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::data::RunData;
use super::lyapunov;
use super::report::{AnalysisError, Result};
use swarmshow_core::Vec3;
use swarmshow_core::dynamics::Model;

/// The ten colours of the drones, cycled for larger swarms (Tableau 10).
const COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Height of one chart of a stack, px.
const PANEL_H: u32 = 333;

/// Drones beyond this many share one legend entry.
const LEGEND_DRONES: usize = 8;

const FONT: &str = "sans-serif";
const GREY: RGBColor = RGBColor(110, 110, 110);
const OBSTACLE: RGBColor = RGBColor(190, 190, 190);
const RS_RED: RGBColor = RGBColor(200, 30, 30);

fn colour(i: usize) -> RGBColor {
    COLOURS[i % COLOURS.len()]
}

/// Draw every plot of the run directory `run_dir` into `out_dir` (created if needed);
/// returns the files written, in the order of the module list.
pub fn plot_run(run_dir: &Path, out_dir: &Path) -> Result<Vec<PathBuf>> {
    let data = RunData::load(run_dir)?;
    plot_data(&data, out_dir)
}

/// [`plot_run`] for a loaded flight.
pub fn plot_data(data: &RunData, out_dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out_dir).map_err(|reason| AnalysisError::Io {
        path: out_dir.display().to_string(),
        reason,
    })?;
    let strategy = data.scenario.control.strategy;
    let mut written = Vec::new();
    let mut emit = |name: &str,
                    size: (u32, u32),
                    draw: &dyn Fn(&DrawingArea<SVGBackend, Shift>) -> DrawResult|
     -> Result<()> {
        let path = out_dir.join(name);
        let shown = path.display().to_string();
        let fail = |message: String| AnalysisError::Plot {
            path: shown.clone(),
            message,
        };
        {
            let root = SVGBackend::new(&path, size).into_drawing_area();
            root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
            draw(&root).map_err(&fail)?;
            root.present().map_err(|e| fail(e.to_string()))?;
        }
        written.push(path);
        Ok(())
    };
    let top = view(data, Plane::Top);
    emit("top.svg", top.size(), &|a| draw_view(a, data, &top))?;
    let side = view(data, Plane::Side);
    emit("side.svg", side.size(), &|a| draw_view(a, data, &side))?;
    emit("formation_error.svg", (1100 + LEGEND_W, 500), &|a| {
        draw_panel(a, &formation_panel(data))
    })?;
    emit("separation.svg", (1100 + LEGEND_W, 500), &|a| {
        draw_panel(a, &separation_panel(data))
    })?;
    if strategy.model() == Model::EulerSixDof {
        emit("attitude.svg", (1100 + LEGEND_W, 3 * PANEL_H), &|a| {
            draw_stack(a, &attitude_panels(data))
        })?;
    }
    if strategy.uses_eso() {
        emit("eso.svg", (1100 + LEGEND_W, 3 * PANEL_H), &|a| {
            draw_stack(a, &eso_panels(data))
        })?;
    }
    let lyapunov = lyapunov_panels(data);
    emit(
        "lyapunov.svg",
        (1100 + LEGEND_W, PANEL_H * lyapunov.len() as u32),
        &|a| draw_stack(a, &lyapunov),
    )?;
    Ok(written)
}

/// Drawing result with the backend's error as text.
type DrawResult = std::result::Result<(), String>;

fn text<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

// --- time series ----------------------------------------------------------------

/// One line of a time-series panel.
struct Line {
    points: Vec<(f64, f64)>,
    colour: RGBColor,
    dashed: bool,
    width: u32,
    label: Option<String>,
}

impl Line {
    fn solid(points: Vec<(f64, f64)>, colour: RGBColor, label: Option<String>) -> Self {
        Self {
            points,
            colour,
            dashed: false,
            width: 2,
            label,
        }
    }

    fn dashed(points: Vec<(f64, f64)>, colour: RGBColor, label: Option<String>) -> Self {
        Self {
            dashed: true,
            ..Self::solid(points, colour, label)
        }
    }
}

/// A horizontal or vertical reference line.
struct Mark {
    at: f64,
    colour: RGBColor,
    label: String,
}

/// One chart of lines against time.
struct Panel {
    title: String,
    y_label: String,
    lines: Vec<Line>,
    /// Horizontal reference lines (e.g. R_s).
    levels: Vec<Mark>,
    /// Vertical reference lines (settling time, path end).
    times: Vec<Mark>,
    log_y: bool,
    /// Upper limit of the y axis, when the data's own would squash what matters.
    y_cap: Option<f64>,
    /// Lower limit of the y axis, when it must include a value (e.g. 0).
    y_floor: Option<f64>,
}

impl Panel {
    fn new(title: impl Into<String>, y_label: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            y_label: y_label.into(),
            lines: Vec::new(),
            levels: Vec::new(),
            times: Vec::new(),
            log_y: false,
            y_cap: None,
            y_floor: None,
        }
    }
}

fn time_marks(data: &RunData) -> Vec<Mark> {
    vec![
        Mark {
            at: data.scenario.simulation.settle_s,
            colour: GREY,
            label: format!("settled ({:.1} s)", data.scenario.simulation.settle_s),
        },
        Mark {
            at: data.path_end_s(),
            colour: BLACK,
            label: format!("leader stops ({:.1} s)", data.path_end_s()),
        },
        Mark {
            at: data.hold_start_s(),
            colour: RGBColor(40, 120, 40),
            label: format!("hold window from {:.1} s", data.hold_start_s()),
        },
    ]
}

/// The y range of a panel: its data and levels, padded, within cap and floor.
fn y_range(p: &Panel) -> (f64, f64) {
    let values = p
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|q| q.1))
        .chain(p.levels.iter().map(|m| m.at))
        .filter(|v| v.is_finite() && (!p.log_y || *v > 0.0));
    let (mut lo, mut hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !lo.is_finite() {
        (lo, hi) = if p.log_y { (1e-6, 1.0) } else { (0.0, 1.0) };
    }
    if let Some(c) = p.y_cap {
        hi = hi.min(c);
    }
    if let Some(f) = p.y_floor {
        lo = lo.min(f);
    }
    if p.log_y {
        // Six decades below the top are enough to see a decay; zero has no logarithm.
        lo = lo.max(hi * 1e-6);
        if hi <= lo {
            hi = lo * 10.0;
        }
        (lo / 1.5, hi * 1.5)
    } else {
        if hi - lo < 1e-9 {
            (lo, hi) = (lo - 0.5, hi + 0.5);
        }
        let pad = 0.05 * (hi - lo);
        (lo - if p.y_floor == Some(lo) { 0.0 } else { pad }, hi + pad)
    }
}

fn draw_stack(area: &DrawingArea<SVGBackend, Shift>, panels: &[Panel]) -> DrawResult {
    let areas = area.split_evenly((panels.len().max(1), 1));
    for (a, p) in areas.iter().zip(panels) {
        draw_panel(a, p)?;
    }
    Ok(())
}

/// Width of the legend strip right of every chart, px.
const LEGEND_W: u32 = 300;

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy)]
enum Swatch {
    Line(RGBColor, u32),
    Dashed(RGBColor, u32),
    Fill(RGBColor),
    Dot(RGBColor),
    Cross(RGBColor),
}

/// One line of a legend.
struct Entry {
    label: String,
    swatch: Swatch,
}

/// Split `area` into the chart (left) and its legend strip (right).
fn with_legend<'a>(
    area: &DrawingArea<SVGBackend<'a>, Shift>,
) -> (
    DrawingArea<SVGBackend<'a>, Shift>,
    DrawingArea<SVGBackend<'a>, Shift>,
) {
    let w = area.dim_in_pixel().0;
    area.split_horizontally(w.saturating_sub(LEGEND_W))
}

/// Draw the entries top-down in a legend strip, below `top` px.
fn draw_legend(area: &DrawingArea<SVGBackend, Shift>, entries: &[Entry], top: i32) -> DrawResult {
    let (x0, x1, step) = (10, 38, 20);
    for (n, e) in entries.iter().enumerate() {
        let y = top + step * n as i32;
        match e.swatch {
            Swatch::Line(c, w) => area
                .draw(&PathElement::new([(x0, y), (x1, y)], c.stroke_width(w)))
                .map_err(text)?,
            Swatch::Dashed(c, w) => area
                .draw(&DashedPathElement::new(
                    [(x0, y), (x1, y)],
                    5,
                    3,
                    c.stroke_width(w),
                ))
                .map_err(text)?,
            Swatch::Fill(c) => area
                .draw(&Rectangle::new([(x0, y - 6), (x1, y + 6)], c.filled()))
                .map_err(text)?,
            Swatch::Dot(c) => area
                .draw(&Circle::new(((x0 + x1) / 2, y), 4, c.filled()))
                .map_err(text)?,
            Swatch::Cross(c) => area
                .draw(&Cross::new(((x0 + x1) / 2, y), 5, c.stroke_width(2)))
                .map_err(text)?,
        }
        area.draw(&Text::new(
            e.label.clone(),
            (x1 + 8, y - 7),
            (FONT, 14).into_font().color(&BLACK),
        ))
        .map_err(text)?;
    }
    Ok(())
}

fn panel_legend(p: &Panel, t_max: f64) -> Vec<Entry> {
    let mut entries = Vec::new();
    for l in &p.lines {
        if let Some(label) = &l.label {
            entries.push(Entry {
                label: label.clone(),
                swatch: if l.dashed {
                    Swatch::Dashed(l.colour, l.width)
                } else {
                    Swatch::Line(l.colour, l.width)
                },
            });
        }
    }
    for m in &p.levels {
        entries.push(Entry {
            label: m.label.clone(),
            swatch: Swatch::Line(m.colour, 2),
        });
    }
    for m in p.times.iter().filter(|m| m.at > 0.0 && m.at < t_max) {
        entries.push(Entry {
            label: m.label.clone(),
            swatch: Swatch::Dashed(m.colour, 1),
        });
    }
    entries
}

/// Tick labels of a log axis: the decades, and 2 and 5 times them when the axis spans
/// less than two decades; the other ticks stay unlabelled.
fn log_label(v: f64, span_decades: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return String::new();
    }
    let e = v.log10().floor();
    let m = v / 10f64.powf(e);
    let near = |x: f64| (m - x).abs() < 1e-6 * x;
    if near(1.0) || near(10.0) || (span_decades < 3.0 && (near(2.0) || near(5.0))) {
        format!("{v:.0e}")
    } else {
        String::new()
    }
}

fn draw_panel(area: &DrawingArea<SVGBackend, Shift>, p: &Panel) -> DrawResult {
    let t_max = p
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|q| q.0))
        .fold(0.0f64, f64::max)
        .max(1e-3);
    let (y0, y1) = y_range(p);
    let (chart_area, legend_area) = with_legend(area);
    draw_legend(&legend_area, &panel_legend(p, t_max), 52)?;
    let mut builder = ChartBuilder::on(&chart_area);
    builder
        .caption(&p.title, (FONT, 20))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(78);
    if p.log_y {
        let mut chart = builder
            .build_cartesian_2d(0.0..t_max, (y0..y1).log_scale())
            .map_err(text)?;
        let span = (y1 / y0).log10();
        chart
            .configure_mesh()
            .x_desc("time t (s)")
            .y_desc(&p.y_label)
            .label_style((FONT, 14))
            .y_label_formatter(&|v| log_label(*v, span))
            // plotters' sub-decade grid crowds into a grey band near a decade's top.
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(text)?;
        draw_lines(&mut chart, p, (y0, y1), t_max)
    } else {
        let mut chart = builder
            .build_cartesian_2d(0.0..t_max, y0..y1)
            .map_err(text)?;
        chart
            .configure_mesh()
            .x_desc("time t (s)")
            .y_desc(&p.y_label)
            .label_style((FONT, 14))
            .draw()
            .map_err(text)?;
        draw_lines(&mut chart, p, (y0, y1), t_max)
    }
}

/// The runs of a line that can be drawn: on a log axis, values at or below its floor
/// (zero, in practice) break the line instead of lying along the bottom edge; other
/// values beyond the range are clamped to its edge.
fn runs(points: &[(f64, f64)], (y0, y1): (f64, f64), log_y: bool) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![Vec::new()];
    for &(t, v) in points {
        let drop = v.is_nan() || (log_y && v <= y0);
        if drop {
            if out.last().is_some_and(|r| !r.is_empty()) {
                out.push(Vec::new());
            }
            continue;
        }
        if let Some(r) = out.last_mut() {
            r.push((t, v.clamp(y0, y1)));
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

fn draw_lines<'a, Y>(
    chart: &mut ChartContext<'a, SVGBackend<'a>, Cartesian2d<RangedCoordf64, Y>>,
    p: &Panel,
    (y0, y1): (f64, f64),
    t_max: f64,
) -> DrawResult
where
    Y: Ranged<ValueType = f64>,
{
    for m in p.times.iter().filter(|m| m.at > 0.0 && m.at < t_max) {
        chart
            .draw_series(DashedLineSeries::new(
                [(m.at, y0), (m.at, y1)],
                4,
                4,
                m.colour.stroke_width(1),
            ))
            .map_err(text)?;
    }
    for m in &p.levels {
        chart
            .draw_series(LineSeries::new(
                [(0.0, m.at), (t_max, m.at)],
                m.colour.stroke_width(2),
            ))
            .map_err(text)?;
    }
    for l in &p.lines {
        let style = l.colour.stroke_width(l.width);
        for run in runs(&l.points, (y0, y1), p.log_y) {
            if l.dashed {
                chart
                    .draw_series(DashedLineSeries::new(run, 6, 4, style))
                    .map_err(text)?;
            } else {
                chart
                    .draw_series(LineSeries::new(run, style))
                    .map_err(text)?;
            }
        }
    }
    Ok(())
}

/// A drone's legend label: named for the first few, one "…" entry for the rest.
fn drone_label(i: usize, n: usize, what: &str) -> Option<String> {
    if i < LEGEND_DRONES {
        Some(format!("drone {i}{what}"))
    } else if i == LEGEND_DRONES {
        Some(format!("drones {i}–{}{what}", n - 1))
    } else {
        None
    }
}

/// `value(k, i)` of drone `i` over the frames where it is alive.
fn trace(data: &RunData, i: usize, value: impl Fn(usize) -> f64) -> Vec<(f64, f64)> {
    (0..data.frames().len())
        .filter(|&k| data.alive(k, i))
        .map(|k| (data.time(k), value(k)))
        .collect()
}

fn formation_panel(data: &RunData) -> Panel {
    let n = data.n();
    let mut p = Panel::new(
        format!(
            "Formation error |P_i − P_i^d| — {} ({})",
            data.scenario.name, data.scenario.control.strategy
        ),
        "formation error (m)",
    );
    p.y_floor = Some(0.0);
    p.times = time_marks(data);
    for i in 0..n {
        p.lines.push(Line::solid(
            trace(data, i, |k| data.tracking_error(k, i).0.norm()),
            colour(i),
            drone_label(i, n, ""),
        ));
    }
    p
}

fn separation_panel(data: &RunData) -> Panel {
    let a = &data.scenario.apf;
    let mut p = Panel::new(
        format!(
            "Closest approach — {} ({})",
            data.scenario.name, data.scenario.control.strategy
        ),
        "distance (m; axis capped at 2 R_d)",
    );
    p.y_floor = Some(0.0);
    // Far from everything the curves say nothing; what matters is near R_s and R_d.
    p.y_cap = Some(2.0 * a.r_d);
    p.times = time_marks(data);
    p.levels.push(Mark {
        at: a.r_s,
        colour: RS_RED,
        label: format!("safety radius R_s = {} m", a.r_s),
    });
    p.levels.push(Mark {
        at: a.r_d,
        colour: RGBColor(150, 150, 220),
        label: format!("detection radius R_d = {} m", a.r_d),
    });
    let frames = data.frames().len();
    let mut pairs = Vec::with_capacity(frames);
    let mut clear = Vec::with_capacity(frames);
    for k in 0..frames {
        let live: Vec<usize> = data.live(k).collect();
        let mut d_min = f64::INFINITY;
        let mut c_min = f64::INFINITY;
        for (x, &i) in live.iter().enumerate() {
            let pi = data.position(k, i);
            for &j in &live[x + 1..] {
                d_min = d_min.min((pi - data.position(k, j)).norm());
            }
            for o in &data.scenario.obstacles {
                c_min = c_min.min(o.signed_distance(pi));
            }
        }
        if d_min.is_finite() {
            pairs.push((data.time(k), d_min));
        }
        if c_min.is_finite() {
            clear.push((data.time(k), c_min));
        }
    }
    if !pairs.is_empty() {
        p.lines.push(Line::solid(
            pairs,
            COLOURS[0],
            Some("min distance between drones".into()),
        ));
    }
    if !clear.is_empty() {
        p.lines.push(Line::solid(
            clear,
            COLOURS[1],
            Some("min clearance to an obstacle surface".into()),
        ));
    }
    p
}

const AXES: [&str; 3] = ["roll φ", "pitch θ", "yaw ψ"];

fn attitude_panels(data: &RunData) -> Vec<Panel> {
    let n = data.n();
    (0..3)
        .map(|a| {
            let mut p = Panel::new(
                format!(
                    "Attitude {} against its command (solid Θ, dashed Θ^d) — {}",
                    AXES[a], data.scenario.control.strategy
                ),
                format!("{} (deg)", AXES[a]),
            );
            p.times = time_marks(data);
            for i in 0..n {
                p.lines.push(Line::solid(
                    trace(data, i, |k| data.attitude(k, i).0[a].to_degrees()),
                    colour(i),
                    drone_label(i, n, " Θ"),
                ));
                p.lines.push(Line::dashed(
                    trace(data, i, |k| {
                        data.frames()[k].commands[i].telemetry.theta_d[a].to_degrees()
                    }),
                    colour(i),
                    drone_label(i, n, " Θ^d"),
                ));
            }
            p
        })
        .collect()
}

fn eso_panels(data: &RunData) -> Vec<Panel> {
    let n = data.n();
    (0..3)
        .map(|a| {
            let mut p = Panel::new(
                format!(
                    "ESO on {}: estimate D̂ (dashed) against the true D(t) (solid)",
                    AXES[a]
                ),
                "disturbance (rad/s²)",
            );
            p.times = time_marks(data);
            for i in 0..n {
                p.lines.push(Line::solid(
                    trace(data, i, |k| data.frames()[k].disturbance[i][a]),
                    colour(i),
                    drone_label(i, n, " D"),
                ));
                p.lines.push(Line::dashed(
                    trace(data, i, |k| data.frames()[k].commands[i].telemetry.d_hat[a]),
                    colour(i),
                    drone_label(i, n, " D̂"),
                ));
            }
            p
        })
        .collect()
}

fn lyapunov_panels(data: &RunData) -> Vec<Panel> {
    let s = lyapunov::series(data);
    let strategy = data.scenario.control.strategy;
    let pts =
        |v: &[f64]| -> Vec<(f64, f64)> { s.t_s.iter().copied().zip(v.iter().copied()).collect() };
    let mut formation = Panel::new(
        format!(
            "L_formation = ½Σ(P̃ᵀK1P̃ + |Ṽ|²){}, P̃ = P − P^d, Ṽ = V − Ṗ^d — {}",
            if strategy.uses_apf() {
                " + ΣU_rep"
            } else {
                ""
            },
            strategy
        ),
        "L_formation (m²/s²)",
    );
    formation.log_y = true;
    formation.times = time_marks(data);
    formation.lines.push(Line::solid(
        pts(&s.formation),
        COLOURS[0],
        Some("L_formation".into()),
    ));
    formation.lines.push(Line::dashed(
        pts(&s.repulsive),
        COLOURS[1],
        Some(format!(
            "ΣU_rep{}",
            if strategy.uses_apf() {
                ""
            } else {
                " (not flown: no APF)"
            }
        )),
    ));
    let mut panels = vec![formation];
    let mut single = |title: &str, y: &str, v: Option<&Vec<f64>>, c: RGBColor| {
        // A term the strategy does not have gets no panel at all.
        if let Some(v) = v {
            let mut p = Panel::new(title, y);
            p.log_y = true;
            p.times = time_marks(data);
            p.lines.push(Line::solid(pts(v), c, Some(y.to_string())));
            panels.push(p);
        }
    };
    single(
        "L_attitude = ½Σ(|Θ − Θ^d|² + |Ω − Ω^r|²)",
        "L_attitude",
        s.attitude.as_ref(),
        COLOURS[2],
    );
    single(
        "L_observer = ½Σ(|Θ − Θ̂|² + |Ω − Ω̂|² + |D − D̂|²), ˆ = ESO estimate",
        "L_observer",
        s.observer.as_ref(),
        COLOURS[3],
    );
    panels
}

// --- trajectory views -------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq)]
enum Plane {
    /// x–y, seen from above.
    Top,
    /// x–z, seen from the side (−y).
    Side,
}

/// A trajectory view: its data ranges and pixel size.
struct View {
    plane: Plane,
    x: (f64, f64),
    y: (f64, f64),
    px: (u32, u32),
}

impl View {
    fn size(&self) -> (u32, u32) {
        self.px
    }

    /// The two plotted coordinates of a 3D point.
    fn project(&self, p: Vec3) -> (f64, f64) {
        match self.plane {
            Plane::Top => (p.x, p.y),
            Plane::Side => (p.x, p.z),
        }
    }
}

const VIEW_MARGINS: (u32, u32) = (90 + LEGEND_W, 110);

/// The ranges that hold every trajectory, the slots, the leader path and the
/// obstacles near them; the top view keeps equal scales on both axes.
fn view(data: &RunData, plane: Plane) -> View {
    let mut v = View {
        plane,
        x: (f64::INFINITY, f64::NEG_INFINITY),
        y: (f64::INFINITY, f64::NEG_INFINITY),
        px: (1200, 600),
    };
    let grow = |q: (f64, f64), x: &mut (f64, f64), y: &mut (f64, f64)| {
        if q.0.is_finite() && q.1.is_finite() {
            *x = (x.0.min(q.0), x.1.max(q.0));
            *y = (y.0.min(q.1), y.1.max(q.1));
        }
    };
    let (mut x, mut y) = (v.x, v.y);
    for k in 0..data.frames().len() {
        grow(v.project(data.leader(k).p), &mut x, &mut y);
        for i in 0..data.n() {
            grow(v.project(data.position(k, i)), &mut x, &mut y);
            grow(v.project(data.desired_position(k, i)), &mut x, &mut y);
        }
    }
    let margin = data.scenario.apf.r_s;
    for o in &data.scenario.obstacles {
        let r = o.radius + margin;
        let (cx, cy) = (o.center[0], o.center[1]);
        // An obstacle is shown when it meets the area flown over (±R_d).
        let reach = data.scenario.apf.r_d;
        let near = cx + r >= x.0 - reach && cx - r <= x.1 + reach;
        if plane == Plane::Top && near && cy + r >= y.0 - reach && cy - r <= y.1 + reach {
            grow((cx - r, cy - r), &mut x, &mut y);
            grow((cx + r, cy + r), &mut x, &mut y);
        }
    }
    if !x.0.is_finite() {
        (x, y) = ((0.0, 1.0), (0.0, 1.0));
    }
    let pad = 1.0;
    x = (x.0 - pad, x.1 + pad);
    y = (y.0 - pad, y.1 + pad);
    if plane == Plane::Side {
        // Heights: from the ground, at least a few metres of headroom.
        y = (y.0.min(0.0).max(y.0 - pad), y.1.max(y.0 + 4.0));
    }
    let width_px = 1100.0;
    if plane == Plane::Top {
        // Equal scales: the height follows the aspect ratio, within sensible bounds;
        // when bounded, the narrower range is widened instead.
        let aspect = (y.1 - y.0) / (x.1 - x.0);
        let h = (width_px * aspect).clamp(300.0, 900.0);
        let want = h / width_px;
        if aspect < want {
            let grow = (want * (x.1 - x.0) - (y.1 - y.0)) / 2.0;
            y = (y.0 - grow, y.1 + grow);
        } else if aspect > want {
            let grow = ((y.1 - y.0) / want - (x.1 - x.0)) / 2.0;
            x = (x.0 - grow, x.1 + grow);
        }
        v.px = (
            width_px as u32 + VIEW_MARGINS.0,
            h.round() as u32 + VIEW_MARGINS.1,
        );
    } else {
        v.px = (width_px as u32 + VIEW_MARGINS.0, 420 + VIEW_MARGINS.1);
    }
    v.x = x;
    v.y = y;
    v
}

fn draw_view(area: &DrawingArea<SVGBackend, Shift>, data: &RunData, v: &View) -> DrawResult {
    let (x_desc, y_desc, title) = match v.plane {
        Plane::Top => ("x (m)", "y (m)", "Top view (x–y)"),
        Plane::Side => ("x (m)", "height z (m)", "Side view (x–z)"),
    };
    let (chart_area, legend_area) = with_legend(area);
    let mut chart = ChartBuilder::on(&chart_area)
        .caption(
            format!(
                "{title} — {} ({})",
                data.scenario.name, data.scenario.control.strategy
            ),
            (FONT, 20),
        )
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(60)
        .build_cartesian_2d(v.x.0..v.x.1, v.y.0..v.y.1)
        .map_err(text)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, 14))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(text)?;
    let clip = |q: (f64, f64)| (q.0.clamp(v.x.0, v.x.1), q.1.clamp(v.y.0, v.y.1));
    let r_s = data.scenario.apf.r_s;
    let mut legend = Vec::new();

    // Obstacles and their R_s margins.
    for o in &data.scenario.obstacles {
        let (cx, cy, r) = (o.center[0], o.center[1], o.radius);
        let outline = |grow: f64| -> Vec<(f64, f64)> {
            match v.plane {
                Plane::Top => (0..=72)
                    .map(|s| {
                        let a = f64::from(s) * std::f64::consts::TAU / 72.0;
                        clip((cx + (r + grow) * a.cos(), cy + (r + grow) * a.sin()))
                    })
                    .collect(),
                Plane::Side => [
                    (cx - r - grow, o.z_min - grow),
                    (cx + r + grow, o.z_min - grow),
                    (cx + r + grow, o.z_max + grow),
                    (cx - r - grow, o.z_max + grow),
                    (cx - r - grow, o.z_min - grow),
                ]
                .into_iter()
                .map(clip)
                .collect(),
            }
        };
        chart
            .draw_series(std::iter::once(Polygon::new(
                outline(0.0),
                OBSTACLE.filled(),
            )))
            .map_err(text)?;
        chart
            .draw_series(DashedLineSeries::new(
                outline(r_s),
                4,
                3,
                RS_RED.stroke_width(1),
            ))
            .map_err(text)?;
    }
    if !data.scenario.obstacles.is_empty() {
        legend.push(Entry {
            label: "obstacle".into(),
            swatch: Swatch::Fill(OBSTACLE),
        });
        legend.push(Entry {
            label: format!("obstacle + R_s = {r_s} m"),
            swatch: Swatch::Dashed(RS_RED, 1),
        });
    }

    // The leader's path, sampled finely from the plan (not only at the frames).
    let steps = 600;
    let duration = data.plan.duration();
    let leader: Vec<(f64, f64)> = (0..=steps)
        .map(|s| {
            clip(
                v.project(
                    data.plan
                        .sample(duration * f64::from(s) / f64::from(steps))
                        .p,
                ),
            )
        })
        .collect();
    chart
        .draw_series(DashedLineSeries::new(leader, 8, 5, BLACK.stroke_width(2)))
        .map_err(text)?;
    legend.push(Entry {
        label: "leader path P_0".into(),
        swatch: Swatch::Dashed(BLACK, 2),
    });
    legend.push(Entry {
        label: "slots P_i^d (thin, dashed)".into(),
        swatch: Swatch::Dashed(GREY, 1),
    });

    let n = data.n();
    let frames = data.frames().len();
    for i in 0..n {
        let c = colour(i);
        let slot: Vec<(f64, f64)> = (0..frames)
            .map(|k| clip(v.project(data.desired_position(k, i))))
            .collect();
        chart
            .draw_series(DashedLineSeries::new(
                slot,
                3,
                4,
                c.mix(0.7).stroke_width(1),
            ))
            .map_err(text)?;
        let path: Vec<(f64, f64)> = (0..frames)
            .filter(|&k| data.alive(k, i))
            .map(|k| clip(v.project(data.position(k, i))))
            .collect();
        if let (Some(&start), Some(&end)) = (path.first(), path.last()) {
            chart
                .draw_series(LineSeries::new(path, c.stroke_width(2)))
                .map_err(text)?;
            chart
                .draw_series([
                    Circle::new(start, 4, c.filled()).into_dyn(),
                    Cross::new(end, 6, c.stroke_width(2)).into_dyn(),
                ])
                .map_err(text)?;
        }
        if let Some(label) = drone_label(i, n, "") {
            legend.push(Entry {
                label,
                swatch: Swatch::Line(c, 2),
            });
        }
    }
    // Where a drone was inside R_s of an obstacle or another live drone.
    let inside: Vec<(f64, f64)> = (0..frames)
        .flat_map(|k| data.live(k).map(move |i| (k, i)))
        .filter(|&(k, i)| {
            let p = data.position(k, i);
            data.scenario
                .obstacles
                .iter()
                .any(|o| o.signed_distance(p) <= r_s)
                || data
                    .live(k)
                    .any(|j| j != i && (p - data.position(k, j)).norm() <= r_s)
        })
        .map(|(k, i)| clip(v.project(data.position(k, i))))
        .collect();
    if !inside.is_empty() {
        chart
            .draw_series(
                inside
                    .into_iter()
                    .map(|q| Circle::new(q, 3, RS_RED.filled())),
            )
            .map_err(text)?;
        legend.push(Entry {
            label: "inside R_s (violation)".into(),
            swatch: Swatch::Dot(RS_RED),
        });
    }
    legend.push(Entry {
        label: "start".into(),
        swatch: Swatch::Dot(GREY),
    });
    legend.push(Entry {
        label: "end (last live frame)".into(),
        swatch: Swatch::Cross(GREY),
    });
    draw_legend(&legend_area, &legend, 52)
}
