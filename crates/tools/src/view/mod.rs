//! `swarmshow view`: a flown or designed show, or any run, as one self-contained HTML
//! page (docs/viewer.md): the drones in their LED colours in a WebGL2 3D view, the
//! designed positions and the drift, the checks broken at each moment, the events and
//! violations on a time slider, and charts of altitude, speeds, closest pair and drift
//! against their limits.
//!
//! - [`scene`]: what is shown, sampled at the viewer's frame rate from a storyboard, a
//!   Skybrush zip, a flown show's run directory or any run directory;
//! - [`encode`]: the quantised, delta-coded, deflated data embedded in the page, and
//!   its decoder;
//! - [`page`]: the HTML, JavaScript and CSS of `assets/viewer/` inlined with the data.
//!
//! The page loads nothing: no network, no file beside it.

pub mod encode;
pub mod page;
pub mod scene;

use std::path::Path;

use swarmshow_core::workers::Workers;

pub use scene::Scene;

/// Why a view could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The show could not be read (storyboard, Skybrush zip, show run directory).
    #[error(transparent)]
    Show(#[from] swarmshow_runtime::show::files::ShowError),
    /// A run directory's scenario is unreadable or invalid.
    #[error(transparent)]
    Config(#[from] swarmshow_runtime::config::ConfigError),
    /// A run directory's log is unreadable.
    #[error(transparent)]
    Log(#[from] swarmshow_runtime::log::LogError),
    /// The safety check refused its inputs.
    #[error(transparent)]
    Check(#[from] swarmshow_core::show::check::CheckError),
    /// Something in the input is inconsistent (the message names the file).
    #[error("{0}")]
    Input(String),
    /// The scene would hold too many drone-frames.
    #[error("{drones} drones × {frames} frames is more than {max} drone-frames: lower --fps")]
    TooBig {
        /// Drones of the show.
        drones: usize,
        /// Frames at the requested rate.
        frames: u64,
        /// The largest accepted.
        max: u64,
    },
    /// Embedded data could not be encoded or decoded.
    #[error("view data: {0}")]
    Decode(String),
    /// The page could not be written.
    #[error("{path}: cannot write: {reason}")]
    Write {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
}

impl ViewError {
    /// Whether the error is the input's fault (exit status 2) rather than the machine's.
    pub fn is_bad_input(&self) -> bool {
        match self {
            ViewError::Show(e) => e.is_bad_input(),
            ViewError::Write { .. } | ViewError::Decode(_) => false,
            _ => true,
        }
    }
}

/// Result of this module's operations.
pub type Result<T, E = ViewError> = std::result::Result<T, E>;

/// Default frames per second of a view.
pub const DEFAULT_FPS: f64 = 10.0;

/// The scene of `input`: a storyboard (`.toml`) or Skybrush zip (`.zip`) as designed, a
/// flown show's run directory with its design, or any other run directory. A show is
/// compiled and checked on `workers`.
pub fn scene_of(input: &Path, fps: f64, workers: Workers<'_>) -> Result<Scene> {
    swarmshow_runtime::show::files::validate_fps("--fps", fps)?;
    if input.is_dir() {
        let scenario = input.join("scenario.toml");
        if !scenario.exists() {
            return Err(ViewError::Input(format!(
                "{}: not a run directory (no scenario.toml)",
                input.display()
            )));
        }
        let s = swarmshow_runtime::config::Scenario::load(&scenario)?;
        if s.show.is_some() {
            Scene::from_flown_run(input, fps, workers)
        } else {
            Scene::from_run(input, fps)
        }
    } else {
        let loaded = swarmshow_runtime::show::files::load(input, workers, &mut |_, _| {})?;
        Scene::from_show(&loaded.show, &loaded.limits, fps, workers)
    }
}

/// Make the page of `input` and write it to `out` (through a temporary name); a show is
/// compiled and checked on `workers`.
pub fn view(input: &Path, out: &Path, fps: f64, workers: Workers<'_>) -> Result<page::PageStats> {
    let scene = scene_of(input, fps, workers)?;
    page::write(&scene, out)
}
