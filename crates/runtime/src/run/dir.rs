//! The run directory (docs/design.md §8) and what is checked before anything is
//! written into it: the ticks of the flight, its faults, and the size of its log
//! against the budget and the free disk.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use swarmshow_core::planning::Plan;

use super::{RunError, io_err, write_atomic};
use crate::config::{MAX_TICKS, Scenario, ValidScenario};
use crate::files::PlanFile;
use crate::show::fly::{ShowFile, ShowFlight};

/// The files of one run.
#[derive(Debug, Clone)]
pub struct RunDir {
    /// The directory.
    pub dir: PathBuf,
}

/// The files a run directory holds as the record of its run, which the commands that
/// read a run read (and none may write over): the scenario, plan and show flown, the
/// log (and the partial log of a run that did not finish), the summary, the losses,
/// the processes' statistics and a multi-host run's hosts file.
pub const RECORD_FILES: [&str; 9] = [
    "scenario.toml",
    "plan.bin",
    "show.bin",
    "log.bin",
    "log.bin.partial",
    "summary.json",
    "losses.toml",
    "processes.json",
    "hosts.toml",
];

impl RunDir {
    /// The paths of [`RECORD_FILES`] in this directory, whether they exist or not.
    pub fn records(&self) -> Vec<PathBuf> {
        RECORD_FILES.iter().map(|f| self.dir.join(f)).collect()
    }

    /// Create `dir` (and parents) and write the scenario and the plan into it.
    /// Faults scheduled after the last tick are refused here, before any file is
    /// written or any process started.
    pub fn create(dir: &Path, scenario: &ValidScenario, plan: &Plan) -> Result<Self, RunError> {
        let ticks = tick_count(scenario, plan);
        check_flight(scenario, ticks)?;
        check_writable(dir)?;
        check_log_size(scenario, ticks, dir)?;
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let rd = Self {
            dir: dir.to_path_buf(),
        };
        write_atomic(&rd.scenario(), scenario.to_toml().as_bytes())?;
        plan.save(rd.plan())?;
        if let Some(show) = &scenario.show_flight {
            show.save(&rd.show())
                .map_err(|e| RunError::Show(e.to_string()))?;
        }
        Ok(rd)
    }

    /// `show.bin`: the designed show of a show scenario.
    pub fn show(&self) -> PathBuf {
        self.dir.join("show.bin")
    }

    /// The designed show a show scenario flies: the one it carries, or `show.bin` of
    /// this directory (as the plant and drone processes read it). `None` for a scenario
    /// without `[show]`.
    pub fn show_of(&self, scenario: &Scenario) -> Result<Option<Arc<ShowFlight>>, RunError> {
        if scenario.show.is_none() {
            return Ok(None);
        }
        let show = match &scenario.show_flight {
            Some(s) => s.clone(),
            None => {
                Arc::new(ShowFlight::load(&self.show()).map_err(|e| RunError::Show(e.to_string()))?)
            }
        };
        if show.len() != scenario.n() {
            return Err(RunError::Show(format!(
                "{}: {} drones, the scenario has {}",
                self.show().display(),
                show.len(),
                scenario.n()
            )));
        }
        Ok(Some(show))
    }

    /// `scenario.toml`.
    pub fn scenario(&self) -> PathBuf {
        self.dir.join("scenario.toml")
    }
    /// `plan.bin`.
    pub fn plan(&self) -> PathBuf {
        self.dir.join("plan.bin")
    }
    /// `log.bin`.
    pub fn log(&self) -> PathBuf {
        self.dir.join("log.bin")
    }
    /// `summary.json`.
    pub fn summary(&self) -> PathBuf {
        self.dir.join("summary.json")
    }

    /// `losses.toml`: the drones the run lost to something outside its fault schedule,
    /// as the scheduled crashes that replay them ([`super::Losses`]).
    pub fn losses(&self) -> PathBuf {
        self.dir.join("losses.toml")
    }
}

/// Number of ticks a scenario flies with a given plan.
pub fn tick_count(scenario: &Scenario, plan: &Plan) -> u64 {
    (scenario.duration(plan.duration()) / scenario.simulation.dt).ceil() as u64
}

/// Check the number of ticks actually flown (known only once the leader's path, and so
/// the duration, is planned) against [`MAX_TICKS`], and the scenario's faults against it.
pub(super) fn check_flight(scenario: &Scenario, ticks: u64) -> Result<(), RunError> {
    if ticks > MAX_TICKS {
        let dt = scenario.simulation.dt;
        return Err(RunError::Invalid(format!(
            "the flight would be {ticks} ticks ({:.0} s at dt = {dt} s); allowed at most \
             {MAX_TICKS} ticks: shorten simulation.duration_s or simulation.hold_s, or \
             raise the leader's speed limits",
            ticks as f64 * dt
        )));
    }
    swarmshow_core::faults::validate(
        &scenario.faults,
        &scenario.graph(),
        Some(ticks),
        scenario.simulation.comm_delay_ticks,
    )
    .map_err(|e| RunError::Invalid(format!("{e}")))
}

/// The size of the log a flight of `ticks` ticks will write, bytes (an upper estimate).
pub fn log_size(scenario: &Scenario, ticks: u64) -> u64 {
    let frames = ticks.div_ceil(scenario.simulation.log_every.max(1));
    frames.saturating_mul(crate::log::LogFrame::encoded_bytes(scenario.n()))
}

/// Free bytes on the file system that holds `dir` (or its nearest existing ancestor).
fn free_bytes(dir: &Path) -> Option<u64> {
    let mut at = Some(dir);
    while let Some(d) = at {
        if d.exists() || d.as_os_str().is_empty() {
            let d = if d.as_os_str().is_empty() {
                Path::new(".")
            } else {
                d
            };
            let c = std::ffi::CString::new(d.as_os_str().as_encoded_bytes()).ok()?;
            // SAFETY: a valid NUL-terminated path and a zeroed struct for the result.
            let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
            if unsafe { libc::statvfs(c.as_ptr(), &mut st) } != 0 {
                return None;
            }
            return Some(st.f_bavail as u64 * st.f_frsize as u64);
        }
        at = d.parent();
    }
    None
}

/// Refuse a run directory that cannot be written, naming it, before the disk check
/// (which would take the zero free blocks of a file system that takes no files, such
/// as /proc, for a full disk) and before anything is flown: a file is created and
/// removed in `dir`, or, when it does not exist yet, a directory in its nearest
/// existing ancestor (which `create_dir_all` will need to write).
fn check_writable(dir: &Path) -> Result<(), RunError> {
    let mut at = dir;
    while !at.exists() {
        match at.parent() {
            Some(p) if !p.as_os_str().is_empty() => at = p,
            _ => {
                at = Path::new(".");
                break;
            }
        }
    }
    let refuse = |what: String| {
        RunError::Invalid(format!(
            "the run directory {} cannot be written: {what}; give --out a directory \
             that can",
            dir.display()
        ))
    };
    if !at.is_dir() {
        return Err(refuse(format!("{} is not a directory", at.display())));
    }
    // Unique per call: runs created at once on several threads (`compare`) each probe
    // with their own name.
    static PROBES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = PROBES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let probe = at.join(format!(".swarmshow-write-probe-{}-{n}", std::process::id()));
    let made = if at == dir {
        std::fs::File::create(&probe).and_then(|_| std::fs::remove_file(&probe))
    } else {
        std::fs::create_dir(&probe).and_then(|_| std::fs::remove_dir(&probe))
    };
    made.map_err(|e| {
        let what = if at == dir { "file" } else { "directory" };
        refuse(format!("{} takes no new {what} ({e})", at.display()))
    })
}

/// Refuse, before anything is written, a flight whose log would exceed
/// `simulation.log_budget_mb` or the free space of the disk, naming the `log_every`
/// that would fit.
fn check_log_size(scenario: &Scenario, ticks: u64, dir: &Path) -> Result<(), RunError> {
    let bytes = log_size(scenario, ticks);
    let budget = scenario.simulation.log_budget_mb.saturating_mul(1_000_000);
    let free = free_bytes(dir);
    let (limit, what) = match free {
        Some(f) if f < budget => (f, format!("the {:.0} MB free on its disk", f as f64 / 1e6)),
        _ => (
            budget,
            format!(
                "simulation.log_budget_mb = {}",
                scenario.simulation.log_budget_mb
            ),
        ),
    };
    if bytes <= limit {
        return Ok(());
    }
    let every = scenario.simulation.log_every;
    let fits = (every as f64 * bytes as f64 / limit.max(1) as f64).ceil() as u64;
    let per_s = bytes as f64 / 1e6 / (ticks as f64 * scenario.simulation.dt);
    Err(RunError::Invalid(format!(
        "the log of {} drones over {ticks} ticks would be {:.0} MB ({per_s:.1} MB per \
         simulated second, recording every {every} ticks), more than {what}; set \
         simulation.log_every to {fits} or more (`--log-every {fits}`), or raise \
         simulation.log_budget_mb",
        scenario.n(),
        bytes as f64 / 1e6,
    )))
}
