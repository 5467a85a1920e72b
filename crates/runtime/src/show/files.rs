//! Shows in and out of files: a storyboard (compiled), a Skybrush zipped CSV (read as
//! samples), and the design and check reports the CLI prints and writes.

use std::path::{Path, PathBuf};

use swarmshow_core::show::check::{self, Limits, Report};
use swarmshow_core::show::design::FormationFiles;
use swarmshow_core::show::design::{self, Design, DesignError, EntryReport};
use swarmshow_core::show::storyboard::{self, StepConfig, Storyboard, StoryboardError};
use swarmshow_core::show::transition::PlanKind;
use swarmshow_core::show::{EntryKind, Show};
use swarmshow_core::workers::Workers;
use swarmshow_formats::skybrush::parse_formation_csv;
use swarmshow_formats::skybrush::{self, SkybrushError};

/// Why a show could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum ShowError {
    /// The storyboard cannot be compiled into a show.
    #[error("{path}: {error}")]
    Design {
        /// The storyboard file.
        path: String,
        /// Why.
        error: Box<DesignError>,
    },
    /// A storyboard, or the scenario of a show flight, is unreadable or invalid.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// A Skybrush file is unreadable or invalid.
    #[error(transparent)]
    Skybrush(#[from] SkybrushError),
    /// The path is not a kind of show this build reads.
    #[error("{path}: {message}")]
    Unsupported {
        /// The path given.
        path: String,
        /// What is read instead.
        message: String,
    },
    /// The check refused its inputs (limits, rate, duration).
    #[error(transparent)]
    Check(#[from] check::CheckError),
    /// A value given on the command line is out of range.
    #[error("{field}: {message}")]
    Invalid {
        /// The option.
        field: String,
        /// What is allowed.
        message: String,
    },
    /// An output file could not be written.
    #[error("{path}: cannot write: {reason}")]
    Write {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
}

impl ShowError {
    /// Whether the error is the input's fault (exit status 2) rather than the machine's.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, ShowError::Write { .. })
    }
}

/// A show read from a file, with the limits it carries and, for a storyboard, what
/// the compiler did.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The show.
    pub show: Show,
    /// The storyboard's limits, or Skybrush Studio's defaults.
    pub limits: Limits,
    /// The compiler's per-entry report (storyboards only).
    pub entries: Vec<EntryReport>,
}

/// Compile a storyboard file (its CSV formations relative to it) on `workers`.
pub fn design_file(
    path: &Path,
    workers: Workers<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Design, ShowError> {
    let board = load_storyboard(path)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let shown = path.display().to_string();
    let wrap = |error| ShowError::Design {
        path: shown.clone(),
        error: Box::new(error),
    };
    let files = load_formation_files(&board, base).map_err(wrap)?;
    design::compile(&board, &files, workers, progress).map_err(wrap)
}

/// Largest storyboard read: [`storyboard::MAX_FILE_BYTES`] (16 MiB); a storyboard of
/// 100,000 drones names its formations, it does not list their points.
const STORYBOARD_LIMIT: swarmshow_files::InputLimit =
    swarmshow_files::InputLimit::new(storyboard::MAX_FILE_BYTES, "a storyboard");

/// Read and validate a storyboard file: a regular file within 16 MiB
/// ([`storyboard::MAX_FILE_BYTES`]).
pub fn load_storyboard(path: &Path) -> Result<Storyboard, StoryboardError> {
    let origin = path.display().to_string();
    let text = swarmshow_files::read_input_to_string(path, STORYBOARD_LIMIT).map_err(|e| {
        if e.is_refused() {
            StoryboardError::Parse {
                path: origin.clone(),
                message: e.reason(),
            }
        } else {
            StoryboardError::Io {
                path: origin.clone(),
                reason: e.into_io_error(),
            }
        }
    })?;
    Storyboard::from_toml(&text, &origin)
}

/// Largest static-formation CSV part read: 64 MiB (100,000 points of a few dozen bytes
/// each is ≈ 5 MB).
const CSV_PART_LIMIT: swarmshow_files::InputLimit =
    swarmshow_files::InputLimit::new(64 << 20, "a CSV part");

/// The files a storyboard reads: itself and every CSV part it names. A storyboard that
/// cannot be read names only itself (reading it will fail with the reason).
pub fn storyboard_inputs(path: &Path) -> Vec<PathBuf> {
    let mut files = vec![path.to_path_buf()];
    let Ok(board) = load_storyboard(path) else {
        return files;
    };
    let base = path.parent().unwrap_or(Path::new("."));
    for step in &board.steps {
        if let StepConfig::Formation(f) = step {
            files.extend(
                f.parts
                    .iter()
                    .filter_map(|p| p.file.as_deref())
                    .map(|file| Storyboard::resolve(base, file)),
            );
        }
    }
    files
}

/// Read every static-formation CSV the storyboard names (paths relative to `base`).
pub fn load_formation_files(
    board: &Storyboard,
    base: &Path,
) -> Result<FormationFiles, DesignError> {
    let mut files = FormationFiles::new();
    for (k, step) in board.steps.iter().enumerate() {
        let StepConfig::Formation(f) = step else {
            continue;
        };
        for (j, part) in f.parts.iter().enumerate() {
            let Some(file) = &part.file else { continue };
            if files.contains_key(file) {
                continue;
            }
            let field = format!("steps[{k}].parts[{j}].file");
            let path = Storyboard::resolve(base, file);
            let shown = path.display().to_string();
            let err = |message: String| DesignError::Formation {
                field: field.clone(),
                message,
            };
            let text = swarmshow_files::read_input_to_string(&path, CSV_PART_LIMIT)
                .map_err(|e| err(e.to_string()))?;
            let points = parse_formation_csv(&shown, &text).map_err(|error| DesignError::Csv {
                field: field.clone(),
                error: Box::new(error),
            })?;
            files.insert(file.clone(), points);
        }
    }
    Ok(files)
}

/// Read a show: a storyboard (`.toml`, compiled on `workers`) or a Skybrush zipped CSV
/// (`.zip`).
pub fn load(
    path: &Path,
    workers: Workers<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Loaded, ShowError> {
    let shown = path.display().to_string();
    if !path.exists() {
        return Err(ShowError::Unsupported {
            path: shown,
            message: "no such file or directory".into(),
        });
    }
    if path.is_dir() {
        return Err(ShowError::Unsupported {
            path: shown,
            message: "a run directory is a flown show: read it with FlownShow::from_run".into(),
        });
    }
    match path.extension().and_then(|e| e.to_str()) {
        Some("toml") => {
            let d = design_file(path, workers, progress)?;
            Ok(Loaded {
                limits: d.show.limits.clone(),
                show: d.show,
                entries: d.entries,
            })
        }
        Some("zip") => {
            let drones = skybrush::read_zip(path)?;
            let name = path
                .file_stem()
                .map_or("show".into(), |s| s.to_string_lossy().into_owned());
            let show =
                Show::from_samples(&name, &drones).ok_or_else(|| ShowError::Unsupported {
                    path: shown.clone(),
                    message: "a drone has no samples or mismatched columns".into(),
                })?;
            Ok(Loaded {
                show,
                limits: Limits::default(),
                entries: Vec::new(),
            })
        }
        _ => Err(ShowError::Unsupported {
            path: shown,
            message: "not a show: give a storyboard (.toml) or a Skybrush zipped CSV (.zip)".into(),
        }),
    }
}

/// Check a sample rate given on the command line: (0, 1000] frames per second.
pub fn validate_fps(option: &str, fps: f64) -> Result<(), ShowError> {
    if fps.is_finite() && fps > 0.0 && fps <= 1000.0 {
        Ok(())
    } else {
        Err(ShowError::Invalid {
            field: option.to_string(),
            message: format!("{fps}; allowed above 0 up to 1000 frames per second"),
        })
    }
}

/// Sample rates `design` writes a Skybrush zip at, frames per second: 4 to 50. Below 4
/// (Skybrush's default, and the quarter-second quantum of every transition's timing)
/// the samples no longer carry the designed moves: the shortest moves fall between two
/// samples and the curve through the samples strays from the design. Above 50 (a
/// 20 ms frame, Skybrush's light-program unit) nothing is gained: the check reads
/// velocities and accelerations over a 0.25 s window, whatever the rate, and the
/// files only grow. Within the range the millimetre rounding of the positions moves
/// what the check measures by at most its stated slack (docs/design.md, "Checking a
/// sampled show").
pub const DESIGN_FPS: std::ops::RangeInclusive<f64> = 4.0..=50.0;

/// Check the sample rate `design` writes at ([`DESIGN_FPS`]).
pub fn validate_design_fps(option: &str, fps: f64) -> Result<(), ShowError> {
    if fps.is_finite() && DESIGN_FPS.contains(&fps) {
        Ok(())
    } else {
        Err(ShowError::Invalid {
            field: option.to_string(),
            message: format!(
                "{fps}; a designed show is written at {} to {} frames per second: fewer \
                 samples cannot carry its shortest moves, more add only size",
                DESIGN_FPS.start(),
                DESIGN_FPS.end()
            ),
        })
    }
}

/// Create the directory an output file goes into.
fn ensure_parent(path: &Path) -> Result<(), ShowError> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => {
            std::fs::create_dir_all(dir).map_err(|e| ShowError::Write {
                path: dir.display().to_string(),
                reason: e.to_string(),
            })
        }
        _ => Ok(()),
    }
}

/// Most samples (drones × sample times) a Skybrush zip is written with: 2·10⁸ (about
/// 9 GB of CSV before compression); a 10,000-drone show of 20 minutes at 4 fps is 4.8·10⁷.
pub const MAX_WRITTEN_SAMPLES: f64 = 2e8;

/// Write a show as a Skybrush zipped CSV sampled at `fps`, refusing (before sampling) a
/// show that would make more than [`MAX_WRITTEN_SAMPLES`] samples. Streamed: the drones
/// are sampled, formatted and compressed a few at a time on `workers`, never the whole
/// show at once; the archive takes its name only once complete
/// ([`skybrush::write_zip_streamed`]).
pub fn write_skybrush(
    show: &Show,
    path: &Path,
    fps: f64,
    workers: Workers<'_>,
) -> Result<(), ShowError> {
    validate_fps("--fps", fps)?;
    let per_drone = (show.duration_s * fps).floor() + 2.0;
    let samples = per_drone * show.drones.len() as f64;
    if !samples.is_finite() || samples > MAX_WRITTEN_SAMPLES {
        return Err(ShowError::Invalid {
            field: "--fps".into(),
            message: format!(
                "{fps} frames per second over {:.2} s for {} drones is {samples:.0} samples, \
                 more than the {MAX_WRITTEN_SAMPLES:.0} a show file is written with: lower \
                 the fps",
                show.duration_s,
                show.drones.len()
            ),
        });
    }
    ensure_parent(path)?;
    let samples = skybrush::ShowSamples::new(show, fps);
    skybrush::write_zip_streamed(path, &samples, workers).map_err(|e| ShowError::Write {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

/// Run the safety check on `workers` with a progress callback.
pub fn check_show(
    show: &Show,
    limits: &Limits,
    fps: f64,
    workers: Workers<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Report, ShowError> {
    validate_fps("--fps", fps)?;
    Ok(check::check(show, limits, fps, workers, progress)?)
}

/// The safety check (on `workers`) and the drift from the design of a flown show (a run
/// directory).
pub fn check_run(
    dir: &Path,
    limits: impl FnOnce(Limits) -> Limits,
    fps: f64,
    workers: Workers<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<(Report, crate::show::flown::DriftReport), ShowError> {
    validate_fps("--fps", fps)?;
    let flown = crate::show::flown::FlownShow::from_run(dir)?;
    let lim = limits(flown.design.limits.clone());
    let report = check::check(&flown, &lim, fps, workers, progress)?;
    let mut drift = flown.drift();
    drift.close_in_failsafe = flown.failsafe_in(&report);
    Ok((report, drift))
}

/// Write the flown (or, with `designed`, the designed) show of a run directory as a
/// Skybrush zipped CSV sampled at `fps`, with the LED colours; streamed one drone at a
/// time, as [`write_skybrush`]. The number of drones written.
pub fn export_run(dir: &Path, out: &Path, fps: f64, designed: bool) -> Result<usize, ShowError> {
    use skybrush::DroneSamples;
    validate_fps("--fps", fps)?;
    let flown = crate::show::flown::FlownShow::from_run(dir)?;
    let samples = flown.samples(fps, designed);
    ensure_parent(out)?;
    skybrush::write_zip_streamed(out, &samples, Workers::Here).map_err(|e| ShowError::Write {
        path: out.display().to_string(),
        reason: e.to_string(),
    })?;
    Ok(samples.drones())
}

/// The JSON of `check RUN_DIR`: the check report's keys plus `drift`.
pub fn flown_json(report: &Report, drift: &crate::show::flown::DriftReport) -> String {
    report_json_with(report, "drift", drift)
}

/// The check report's JSON with one more top-level key.
fn report_json_with(report: &Report, key: &str, extra: &impl serde::Serialize) -> String {
    let mut v: serde_json::Value =
        serde_json::from_str(&report.to_json()).unwrap_or(serde_json::Value::Null);
    if let serde_json::Value::Object(map) = &mut v {
        map.insert(
            key.into(),
            serde_json::to_value(extra).unwrap_or(serde_json::Value::Null),
        );
    }
    serde_json::to_string_pretty(&v).unwrap_or_default()
}

/// The design summary printed by `swarmshow design`.
pub fn design_summary(show: &Show, entries: &[EntryReport]) -> String {
    let formations = entries
        .iter()
        .filter(|e| e.kind == EntryKind::Formation)
        .count();
    let travels = entries
        .iter()
        .filter(|e| e.kind == EntryKind::Travel)
        .count();
    let plural = |n: usize, one: &str| format!("{n} {one}{}", if n == 1 { "" } else { "s" });
    let mut out = format!(
        "show              {} ({} drones, {}, {})\n\
         duration          {:.2} s\n\
         timeline          start      move      hold   plan              extra   Σd² / lower bound   closest\n",
        show.name,
        show.drones.len(),
        plural(formations, "formation"),
        plural(travels, "travel"),
        show.duration_s
    );
    let mut unsafe_pairs = 0;
    for e in entries {
        let ratio = match (e.assignment_cost_m2, e.assignment_lower_bound_m2) {
            (Some(c), Some(lb)) if lb > 0.0 => format!("{:>12.0} m² ×{:.4}", c, c / lb),
            (Some(c), _) => format!("{c:>12.0} m²       "),
            _ => format!("{:>20}", "-"),
        };
        let closest = e
            .min_distance_m
            .filter(|d| d.is_finite())
            .map_or("-".to_string(), |d| format!("{d:.2} m"));
        out += &format!(
            "  {:<16}{:>7.2} s {:>7.2} s {:>7.2} s   {:<16}{:>7}   {ratio}   {closest}\n",
            e.name,
            e.t_start_s,
            e.move_s,
            e.hold_s,
            entry_plan(e),
            e.extra_s.map_or("-".to_string(), |x| format!("+{x:.2} s"))
        );
        unsafe_pairs += e.close_pairs;
    }
    if unsafe_pairs > 0 {
        out += &format!(
            "                  {unsafe_pairs} pairs no plan kept apart: written with the best plan; \
             the check lists them\n"
        );
    }
    out
}

/// What a timeline entry needed, in words: `synchronised`, `staggered (k)`,
/// `detoured`, `layered ×L` for a takeoff from a tight home grid.
fn entry_plan(e: &EntryReport) -> String {
    let layered = e.layers.filter(|&l| l > 1);
    match (e.kind, e.plan, layered) {
        (EntryKind::Takeoff, _, Some(l)) => format!("layered ×{l}"),
        (EntryKind::Takeoff, _, None) => "synchronised".into(),
        (_, Some(PlanKind::Staggered), _) => format!("staggered ({})", e.staggered),
        (_, Some(k), _) => k.as_str().into(),
        (_, None, _) => "-".into(),
    }
}

/// The JSON written by `design --json`: the check report's keys plus the timeline.
pub fn design_json(report: &Report, entries: &[EntryReport]) -> String {
    report_json_with(report, "timeline", &entries)
}

/// Default output of `swarmshow design`: `runs/<show name>/show.zip`.
pub fn default_output(show: &Show) -> PathBuf {
    Path::new("runs").join(&show.name).join("show.zip")
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmshow_core::Vec3;
    use swarmshow_core::show::ShowDrone;
    use swarmshow_core::show::track::{ColourTrack, Track};

    /// A show too large to sample at the rate asked is refused before it is sampled,
    /// naming the flag and the sample count; the output is never created.
    #[test]
    fn a_zip_of_too_many_samples_is_refused_before_sampling() {
        let drones = (0..1000)
            .map(|i| ShowDrone {
                name: format!("Drone {}", i + 1),
                home: Vec3::new(i as f64, 0.0, 0.0),
                track: Track::at_rest(Vec3::new(i as f64, 0.0, 0.0)),
                colour: ColourTrack::constant([255, 255, 255]),
            })
            .collect();
        let show = Show {
            name: "big".into(),
            drones,
            timeline: Vec::new(),
            limits: Limits::default(),
            obstacles: Vec::new(),
            airspace: None,
            duration_s: 86_400.0,
        };
        let out = std::env::temp_dir().join(format!("swarmshow-big-{}.zip", std::process::id()));
        match write_skybrush(&show, &out, 50.0, Workers::Here) {
            Err(ShowError::Invalid { field, message }) => {
                assert_eq!(field, "--fps");
                assert!(message.contains("4320002000 samples"), "{message}");
            }
            other => panic!("{other:?}"),
        }
        assert!(!out.exists());
    }
}
