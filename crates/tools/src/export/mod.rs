//! `swarmshow export --format csv|parquet`: a run's log as two tables that pandas,
//! polars, MATLAB or a spreadsheet read (`docs/export.md` is the reference).
//!
//! The flight table has one row per recorded tick and drone, in tick then drone-id
//! order: the true state, the command, the drone's telemetry (U^P, F^APF, the ESO's
//! estimates, …), the disturbance the plant applied, the LED colour of a show drone,
//! liveness, and the slot P_i^d(t) rebuilt as the plant computes it ([`fields`] lists
//! every column). The events table has one row per event of the run (faults, losses,
//! R_s violations, perception truncation, graph changes, spare takeovers).
//!
//! Both tables stream: the log is read one record at a time ([`LogReader`]) and each
//! row is written as it is read (Parquet: one row group of 65,536 rows at a time), so
//! a run of any size is exported in the memory of one frame and one row group. Both
//! files are written under a `.partial` name and renamed when complete; a failed
//! export removes them.

pub mod fields;

mod csv;
#[cfg(feature = "parquet")]
mod parquet;

use std::path::{Path, PathBuf};
use swarmshow_runtime::files::PlanFile;
use swarmshow_runtime::show::fly::ShowFile;

use fields::{Field, Row, RunTraits};
use swarmshow_core::Vec3;
use swarmshow_core::planning::{Plan, PlanError};
use swarmshow_files::AtomicFile;
use swarmshow_runtime::config::{ConfigError, Scenario, v3};
use swarmshow_runtime::log::{
    Entry, Event, EventKind, LogError, LogReader, StateHash, partial_path,
};
use swarmshow_runtime::show::files::ShowError;
use swarmshow_runtime::show::fly::{ShowFlight, Takeover};

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The run directory does not exist.
    #[error("{path}: no such run directory")]
    NoRunDir {
        /// The path given.
        path: String,
    },
    /// The run directory holds no log.
    #[error("{path}: no log.bin in this run directory{hint}")]
    NoLog {
        /// The run directory.
        path: String,
        /// Why, when it can be told (a run that did not finish).
        hint: String,
    },
    /// The log is not a swarmshow log, of another format version, or damaged.
    #[error(transparent)]
    Log(#[from] LogError),
    /// The scenario stored in the log header does not read.
    #[error(transparent)]
    Scenario(#[from] ConfigError),
    /// The run's plan (for the slot columns) does not read.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The run's show (for the slot columns of a show flight) does not read.
    #[error(transparent)]
    Show(#[from] ShowError),
    /// `--drones` names a drone the run does not have.
    #[error("--drones: drone {drone} is not in this run; it has drones 0 to {last}", last = .drones.saturating_sub(1))]
    UnknownDrone {
        /// The id given.
        drone: u32,
        /// Drones in the run.
        drones: u32,
    },
    /// `--fields` names no column or group.
    #[error(
        "--fields: unknown field `{field}`; allowed: a group ({groups}) or a column ({columns})"
    )]
    UnknownField {
        /// The name given.
        field: String,
        /// The group names.
        groups: String,
        /// The column names.
        columns: String,
    },
    /// `--fields` names a column this run does not have.
    #[error("--fields: `{field}` is not in this run: {reason}")]
    NotInRun {
        /// The name given.
        field: String,
        /// Which runs have it.
        reason: &'static str,
    },
    /// An option is out of range or does not fit the others.
    #[error("{option}: {message}")]
    Invalid {
        /// The option.
        option: String,
        /// What is allowed.
        message: String,
    },
    /// Parquet output was asked of a build without it.
    #[error(
        "--format parquet: this swarmshow was built without the `parquet` cargo feature; \
         rebuild with `cargo build --release --features parquet`, or use --format csv"
    )]
    ParquetDisabled,
    /// An output file could not be written.
    #[error("{path}: cannot write: {reason}")]
    Write {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
}

impl ExportError {
    /// Whether the error is the input's fault (exit status 2) rather than the machine's.
    pub fn is_bad_input(&self) -> bool {
        match self {
            ExportError::Write { .. } => false,
            ExportError::Log(e) => e.is_bad_input(),
            _ => true,
        }
    }
}

/// Result of an export step.
pub type Result<T> = std::result::Result<T, ExportError>;

fn write_error(path: &Path) -> impl Fn(std::io::Error) -> ExportError + '_ {
    move |e| ExportError::Write {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

/// A table file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Comma-separated text.
    Csv,
    /// Apache Parquet (needs the `parquet` cargo feature, on by default).
    Parquet,
}

impl Format {
    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Csv => "csv",
            Format::Parquet => "parquet",
        }
    }

    /// Whether this build can write the format.
    pub fn available(self) -> bool {
        match self {
            Format::Csv => true,
            Format::Parquet => cfg!(feature = "parquet"),
        }
    }
}

/// What to export and where.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportOptions {
    /// The file format.
    pub format: Format,
    /// The flight table's file; the events table is named from it
    /// ([`output_paths`]). Default: `RUN_DIR/flight.<ext>` and `RUN_DIR/events.<ext>`.
    pub output: Option<PathBuf>,
    /// Keep every n-th recorded frame, starting with the first (1: every frame).
    pub every: u64,
    /// The drones to write, by id (default every drone); rows stay in drone-id order.
    pub drones: Option<Vec<u32>>,
    /// Columns or groups to write after the key columns (default every column the run
    /// has), in the order given.
    pub fields: Option<Vec<String>>,
}

impl ExportOptions {
    /// Every column of every drone at every recorded frame, beside the log.
    pub fn new(format: Format) -> Self {
        Self {
            format,
            output: None,
            every: 1,
            drones: None,
            fields: None,
        }
    }
}

/// What an export wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Exported {
    /// The flight table.
    pub flight: PathBuf,
    /// The events table.
    pub events: PathBuf,
    /// Rows of the flight table.
    pub rows: u64,
    /// Recorded frames written (of those in the log).
    pub frames: u64,
    /// Recorded frames in the log.
    pub log_frames: u64,
    /// Drones written.
    pub drones: usize,
    /// Columns of the flight table.
    pub columns: usize,
    /// Rows of the events table.
    pub events_count: u64,
    /// Size of the flight table, bytes.
    pub flight_bytes: u64,
    /// Size of the events table, bytes.
    pub events_bytes: u64,
    /// Simulated time of the run, s.
    pub simulated_s: f64,
}

/// Columns of the events table, in order.
pub const EVENT_COLUMNS: [&str; 6] = ["tick", "time_s", "kind", "drone", "other", "detail"];

/// An event kind as the events table writes it (the names of `summary.json`).
pub fn event_kind(kind: EventKind) -> &'static str {
    match kind {
        EventKind::DroneProximity => "drone_proximity",
        EventKind::ObstacleProximity => "obstacle_proximity",
        EventKind::DroneLost => "drone_lost",
        EventKind::Fault => "fault",
        EventKind::PerceptionTruncated => "perception_truncated",
        EventKind::GraphChange => "graph_change",
        EventKind::SpareTakeover => "spare_takeover",
        EventKind::Failsafe => "failsafe",
    }
}

/// Where the run came from, for the files' metadata (Parquet key-value metadata,
/// each key prefixed `swarmshow.`).
#[derive(Debug, Clone, PartialEq)]
pub struct Meta {
    /// swarmshow version that exported.
    pub exported_by: String,
    /// swarmshow version that flew and logged the run.
    pub logged_by: String,
    /// Scenario name.
    pub scenario: String,
    /// Layout flown.
    pub layout: String,
    /// Seed.
    pub seed: u64,
    /// Control period dt, s.
    pub dt_s: f64,
    /// The log recorded every this many ticks.
    pub log_every: u64,
    /// The export kept every this many recorded frames.
    pub every: u64,
    /// Ticks flown.
    pub ticks: u64,
    /// The run's state hash, 16 hex digits.
    pub hash: String,
}

impl Meta {
    /// Key, value pairs.
    pub fn pairs(&self) -> Vec<(&'static str, String)> {
        vec![
            ("exported_by", self.exported_by.clone()),
            ("logged_by", self.logged_by.clone()),
            ("scenario", self.scenario.clone()),
            ("layout", self.layout.clone()),
            ("seed", self.seed.to_string()),
            ("dt_s", format!("{:?}", self.dt_s)),
            ("log_every", self.log_every.to_string()),
            ("every", self.every.to_string()),
            ("ticks", self.ticks.to_string()),
            ("hash", self.hash.clone()),
        ]
    }
}

/// Where the flight table's rows go: CSV or Parquet.
trait FlightSink {
    /// Append one row.
    fn row(&mut self, row: &Row) -> Result<()>;
    /// Write what is buffered; the file, still at its partial name, is committed by
    /// the caller.
    fn finish(self: Box<Self>, meta: &Meta) -> Result<AtomicFile>;
}

/// Where the events table's rows go: CSV or Parquet.
trait EventSink {
    /// Append one event that happened at `time_s`.
    fn event(&mut self, e: &Event, time_s: f64) -> Result<()>;
    /// Write what is buffered; the file, still at its partial name, is committed by
    /// the caller.
    fn finish(self: Box<Self>, meta: &Meta) -> Result<AtomicFile>;
}

/// The slot P_i^d(t) of each drone, as the plant computes it for its formation-error
/// metrics: P_0(t) − Δ_i0 from the plan (docs/design.md §3), or in a show flight the
/// designed position, a spare that took a lost drone's slot following its way in
/// ([`swarmshow_runtime::show::flown::designed_position`]).
enum Reference {
    Leader {
        plan: Box<Plan>,
        offsets: Vec<Vec3>,
    },
    Show {
        design: Box<ShowFlight>,
        takeovers: Vec<Option<Takeover>>,
        dt: f64,
    },
}

impl Reference {
    fn load(run_dir: &Path, scenario: &Scenario, dt: f64) -> Result<Self> {
        let n = scenario.n();
        if scenario.show.is_some() {
            let path = run_dir.join("show.bin");
            let design = ShowFlight::load(&path)?;
            if design.len() != n {
                return Err(ExportError::Show(ShowError::Unsupported {
                    path: path.display().to_string(),
                    message: format!("{} drones, the log has {n}", design.len()),
                }));
            }
            Ok(Reference::Show {
                design: Box::new(design),
                takeovers: vec![None; n],
                dt,
            })
        } else {
            Ok(Reference::Leader {
                plan: Box::new(Plan::load(run_dir.join("plan.bin"))?),
                offsets: scenario.drones.iter().map(|d| v3(d.offset)).collect(),
            })
        }
    }

    /// A spare's takeover changes its slot from the tick after the loss on; the log
    /// writes the event before that tick's frame.
    fn event(&mut self, e: &Event) {
        if let Reference::Show {
            design,
            takeovers,
            dt,
        } = self
            && let Some((s, tk)) = swarmshow_runtime::show::flown::takeover_of(design, e, *dt)
        {
            takeovers[s] = Some(tk);
        }
    }

    /// The slots of `drones` at `t`, into `out`.
    fn fill(&self, t: f64, drones: &[usize], out: &mut [Vec3]) {
        match self {
            Reference::Leader { plan, offsets } => {
                let leader = plan.sample(t).p;
                for (o, &i) in out.iter_mut().zip(drones) {
                    *o = leader - offsets[i];
                }
            }
            Reference::Show {
                design, takeovers, ..
            } => {
                for (o, &i) in out.iter_mut().zip(drones) {
                    *o = swarmshow_runtime::show::flown::designed_position(
                        design,
                        takeovers[i].as_ref(),
                        i,
                        t,
                    );
                }
            }
        }
    }
}

/// The files an export writes: `-o FILE` and `FILE`'s stem + `.events.<ext>` beside
/// it (`-o out/a.csv`: `out/a.csv`, `out/a.events.csv`); `-o DIR` (an existing
/// directory) or no `-o`: `flight.<ext>` and `events.<ext>` in DIR or the run directory.
pub fn output_paths(run_dir: &Path, output: Option<&Path>, format: Format) -> (PathBuf, PathBuf) {
    let ext = format.extension();
    let in_dir = |d: &Path| {
        (
            d.join(format!("flight.{ext}")),
            d.join(format!("events.{ext}")),
        )
    };
    match output {
        None => in_dir(run_dir),
        Some(o) if o.is_dir() => in_dir(o),
        Some(o) => {
            let stem = if o.extension().is_some_and(|e| e == ext) {
                o.file_stem()
            } else {
                o.file_name()
            }
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "flight".into());
            (
                o.to_path_buf(),
                o.with_file_name(format!("{stem}.events.{ext}")),
            )
        }
    }
}

/// Commit a finished table (sync, rename) and say how many bytes it has.
fn commit(file: AtomicFile) -> Result<u64> {
    let path = file.commit().map_err(|(at, e)| write_error(&at)(e))?;
    Ok(std::fs::metadata(&path).map_or(0, |m| m.len()))
}

/// Whether `a` and `b` name the same file (both must exist to be the same).
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

fn flight_sink(
    format: Format,
    path: &Path,
    fields: &[&'static Field],
) -> Result<Box<dyn FlightSink>> {
    match format {
        Format::Csv => Ok(Box::new(csv::CsvFlight::create(path, fields)?)),
        #[cfg(feature = "parquet")]
        Format::Parquet => Ok(Box::new(parquet::ParquetFlight::create(path, fields)?)),
        #[cfg(not(feature = "parquet"))]
        Format::Parquet => Err(ExportError::ParquetDisabled),
    }
}

fn event_sink(format: Format, path: &Path) -> Result<Box<dyn EventSink>> {
    match format {
        Format::Csv => Ok(Box::new(csv::CsvEvents::create(path)?)),
        #[cfg(feature = "parquet")]
        Format::Parquet => Ok(Box::new(parquet::ParquetEvents::create(path)?)),
        #[cfg(not(feature = "parquet"))]
        Format::Parquet => Err(ExportError::ParquetDisabled),
    }
}

/// The drones to write, in id order: every drone, or the ids given (each checked).
fn drone_list(given: Option<&[u32]>, n: u32) -> Result<Vec<usize>> {
    let Some(given) = given else {
        return Ok((0..n as usize).collect());
    };
    if given.is_empty() {
        return Err(ExportError::Invalid {
            option: "--drones".into(),
            message: format!(
                "no drone given; this run has drones 0 to {}",
                n.saturating_sub(1)
            ),
        });
    }
    let mut out = Vec::with_capacity(given.len());
    for &d in given {
        if d >= n {
            return Err(ExportError::UnknownDrone {
                drone: d,
                drones: n,
            });
        }
        out.push(d as usize);
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

/// Export the log of `run_dir` as a flight table and an events table (module docs).
/// `progress` is called with (ticks read, ticks of the run) as the log is read.
pub fn export(
    run_dir: &Path,
    opts: &ExportOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Exported> {
    if opts.every == 0 {
        return Err(ExportError::Invalid {
            option: "--every".into(),
            message: "0; allowed: 1 (every recorded frame) or more".into(),
        });
    }
    if !opts.format.available() {
        return Err(ExportError::ParquetDisabled);
    }
    if !run_dir.is_dir() {
        return Err(ExportError::NoRunDir {
            path: run_dir.display().to_string(),
        });
    }
    let log_path = run_dir.join("log.bin");
    if !log_path.exists() {
        let hint = if partial_path(&log_path).exists() {
            " (only log.bin.partial: the run did not finish)".to_string()
        } else {
            String::new()
        };
        return Err(ExportError::NoLog {
            path: run_dir.display().to_string(),
            hint,
        });
    }
    let mut reader = LogReader::open_run(run_dir)?;
    let header = reader.header().clone();
    let origin = format!("{} (header)", log_path.display());
    let scenario = Scenario::from_toml(&header.scenario_toml, &origin)?;
    let n = header.drones as usize;
    let bad_log = |message: String| {
        ExportError::Log(LogError::Format {
            path: log_path.display().to_string(),
            message,
        })
    };
    if scenario.n() != n {
        return Err(bad_log(format!(
            "the header says {n} drones, its scenario has {}",
            scenario.n()
        )));
    }
    let traits = RunTraits {
        observer: scenario.control.translational_observer_rad_s.is_some(),
        show: scenario.show.is_some(),
    };
    let columns = fields::select(opts.fields.as_deref(), traits)?;
    let drones = drone_list(opts.drones.as_deref(), header.drones)?;
    let dt = header.dt;
    let mut reference = if columns.iter().any(|f| f.group == "reference") {
        Some(Reference::load(run_dir, &scenario, dt)?)
    } else {
        None
    };

    let (flight_path, events_path) = output_paths(run_dir, opts.output.as_deref(), opts.format);
    for p in [&flight_path, &events_path] {
        if same_file(p, &log_path) {
            return Err(ExportError::Invalid {
                option: "-o".into(),
                message: format!("{} is the run's log; choose another file", p.display()),
            });
        }
    }
    if let Some(parent) = flight_path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(write_error(parent))?;
    }
    let mut flight = flight_sink(opts.format, &flight_path, &columns)?;
    let mut events = event_sink(opts.format, &events_path)?;

    let mut slots = vec![Vec3::zeros(); drones.len()];
    let (mut frames, mut log_frames, mut rows, mut events_count) = (0u64, 0u64, 0u64, 0u64);
    let (ticks, hash) = loop {
        match reader.next_entry()? {
            Entry::Event(e) => {
                if let Some(r) = &mut reference {
                    r.event(&e);
                }
                events.event(&e, e.tick as f64 * dt)?;
                events_count += 1;
            }
            Entry::Frame(f) => {
                f.check_width(n).map_err(bad_log)?;
                log_frames += 1;
                if (log_frames - 1) % opts.every != 0 {
                    continue;
                }
                let t = f.tick as f64 * dt;
                if let Some(r) = &reference {
                    r.fill(t, &drones, &mut slots);
                }
                for (&i, slot) in drones.iter().zip(&slots) {
                    flight.row(&Row {
                        tick: f.tick,
                        time_s: t,
                        drone: i as u32,
                        state: &f.states[i],
                        command: &f.commands[i],
                        alive: f.alive[i],
                        disturbance: &f.disturbance[i],
                        reference: *slot,
                    })?;
                }
                rows += drones.len() as u64;
                frames += 1;
                progress(f.tick + 1, header.ticks);
            }
            Entry::End { ticks, hash } => break (ticks, hash),
        }
    };
    progress(header.ticks, header.ticks);
    let meta = Meta {
        exported_by: env!("CARGO_PKG_VERSION").to_string(),
        logged_by: header.software_version.clone(),
        scenario: scenario.name.clone(),
        layout: header.layout.clone(),
        seed: header.seed,
        dt_s: dt,
        log_every: header.log_every,
        every: opts.every,
        ticks,
        hash: StateHash::hex(hash),
    };
    let flight_file = flight.finish(&meta)?;
    let events_file = events.finish(&meta)?;
    // The events table first: a flight table at its final name means both are whole.
    let events_bytes = commit(events_file)?;
    let flight_bytes = commit(flight_file)?;
    Ok(Exported {
        flight: flight_path,
        events: events_path,
        rows,
        frames,
        log_frames,
        drones: drones.len(),
        columns: columns.len(),
        events_count,
        flight_bytes,
        events_bytes,
        simulated_s: ticks as f64 * dt,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_events_table_is_named_from_the_flight_table() {
        let run = Path::new("runs/x");
        let (f, e) = output_paths(run, None, Format::Csv);
        assert_eq!(
            (f.as_path(), e.as_path()),
            (
                Path::new("runs/x/flight.csv"),
                Path::new("runs/x/events.csv")
            )
        );
        let (f, e) = output_paths(run, Some(Path::new("out/a.parquet")), Format::Parquet);
        assert_eq!(
            (f.as_path(), e.as_path()),
            (
                Path::new("out/a.parquet"),
                Path::new("out/a.events.parquet")
            )
        );
        let (f, e) = output_paths(run, Some(Path::new("out/a")), Format::Csv);
        assert_eq!(
            (f.as_path(), e.as_path()),
            (Path::new("out/a"), Path::new("out/a.events.csv"))
        );
    }

    #[test]
    fn drones_are_checked_and_kept_in_id_order() {
        assert_eq!(
            drone_list(Some(&[7, 0, 3, 3]), 8).expect("valid"),
            [0, 3, 7]
        );
        assert_eq!(drone_list(None, 3).expect("all"), [0, 1, 2]);
        let e = drone_list(Some(&[0, 8]), 8).expect_err("8 of 8");
        assert!(
            e.to_string().contains("drone 8") && e.to_string().contains("0 to 7"),
            "{e}"
        );
        assert!(e.is_bad_input());
    }

    #[test]
    fn every_event_kind_has_its_summary_name() {
        for kind in [
            EventKind::DroneProximity,
            EventKind::ObstacleProximity,
            EventKind::DroneLost,
            EventKind::Fault,
            EventKind::PerceptionTruncated,
            EventKind::GraphChange,
            EventKind::SpareTakeover,
            EventKind::Failsafe,
        ] {
            let json = serde_json::to_string(&kind).expect("serialises");
            assert_eq!(json, format!("\"{}\"", event_kind(kind)));
        }
    }
}
