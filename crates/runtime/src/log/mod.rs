//! The run log, its readers (whole, or one record at a time) and the streaming state
//! hash (docs/design.md §5, §8).
//!
//! A log file is a magic string and format version, then a sequence of records, each
//! framed as its length (u32 LE), the CRC-32 of that length and the payload (u32 LE),
//! and the payload: one bincode [`Record`]. The records are one [`LogHeader`] (which
//! binds the log to the `scenario.toml`, `plan.bin` and `show.bin` beside it by their
//! content hashes, [`LogOrigin`]), a [`LogFrame`] every `log_every` ticks, an [`Event`]
//! whenever something happens, and a final [`Record::End`] carrying the hash over every
//! tick. A reader refuses a record whose checksum, length or encoding is wrong, naming
//! it and its byte offset; [`LogReader::open_run`] and [`RunLog::read_run`] also refuse
//! a log whose header does not match the files of its run directory. Everything that
//! knows the byte format lives in this module, so the format (bincode 2 is frozen
//! upstream) can change in one place.

use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use swarmshow_core::hash::StateHash;

use crate::files::AtomicFile;
use swarmshow_core::codec::{describe_decode, describe_encode};
use swarmshow_core::msg::{Command, StateVector};

/// First bytes of every log file.
pub const LOG_MAGIC: &[u8; 8] = b"SWSHLOG\0";
/// Version of the record layout; bumped on any change of [`Record`] or its framing
/// (3: records framed with their length and CRC-32, the header's [`LogOrigin`]; 4: the
/// commands' telemetry carries the navigation estimate and the failsafe state).
pub const LOG_FORMAT_VERSION: u32 = 4;

/// Bytes in front of every record's payload: its length and its CRC-32 (u32 LE each).
pub const RECORD_PREFIX_BYTES: u64 = 8;

/// Why a log could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// File system error.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        reason: std::io::Error,
    },
    /// Encoding failed.
    #[error("{path}: cannot encode: {message}")]
    Encode {
        /// The file.
        path: String,
        /// The encoder's message.
        message: String,
    },
    /// Not a swarmshow log, or of another format version.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A record is damaged: its checksum, its length or its encoding is wrong, or the
    /// file ends inside it or before the end record.
    #[error(
        "{path}: record {record} at byte {offset}{}: {message}; the log is damaged",
        place(*.after)
    )]
    Damaged {
        /// The file.
        path: String,
        /// Index of the record (0 is the header).
        record: u64,
        /// Byte offset of the record's start in the file.
        offset: u64,
        /// The last frame read before it: its index among the frames and its tick.
        after: Option<(u64, u64)>,
        /// What is wrong.
        message: String,
    },
    /// The log belongs to another run: its header's content hash of `file` differs
    /// from the file of that name in the run directory.
    #[error("{path}: not the log of this run directory: {message}")]
    Foreign {
        /// The log.
        path: String,
        /// `scenario.toml`, `plan.bin` or `show.bin`.
        file: String,
        /// What differs.
        message: String,
    },
}

fn place(after: Option<(u64, u64)>) -> String {
    match after {
        None => String::new(),
        Some((frame, tick)) => format!(" (after frame {frame}, of tick {tick})"),
    }
}

impl LogError {
    /// Whether the log itself is at fault (damaged, foreign, not a log: exit status
    /// 2) rather than the machine (a read or write that failed).
    pub fn is_bad_input(&self) -> bool {
        match self {
            LogError::Io { reason, .. } => reason.kind() == std::io::ErrorKind::NotFound,
            LogError::Encode { .. } => false,
            LogError::Format { .. } | LogError::Damaged { .. } | LogError::Foreign { .. } => true,
        }
    }
}

pub use swarmshow_core::events::{Event, EventKind};

/// What the log says about the run that produced it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LogHeader {
    /// The scenario as TOML, exactly as flown.
    pub scenario_toml: String,
    /// Seed of every random draw.
    pub seed: u64,
    /// Number of drones.
    pub drones: u32,
    /// Control period, s.
    pub dt: f64,
    /// Ticks that will be flown.
    pub ticks: u64,
    /// A frame is recorded every `log_every` ticks.
    pub log_every: u64,
    /// `sequential`, `threads` or `processes`.
    pub layout: String,
    /// swarmshow version that wrote the log.
    pub software_version: String,
    /// The files beside the log when it was written, by content hash.
    pub origin: LogOrigin,
}

/// The run directory a log was written into: the content hash (FNV-1a, 64 bits) of
/// each of its `scenario.toml`, `plan.bin` and `show.bin` when the log was started,
/// `None` for a file that was not there. A log copied into another run directory, or
/// a file of the directory changed after the flight, no longer matches.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LogOrigin {
    /// Content hash of `scenario.toml`.
    pub scenario_toml: Option<u64>,
    /// Content hash of `plan.bin`.
    pub plan_bin: Option<u64>,
    /// Content hash of `show.bin` (a show run).
    pub show_bin: Option<u64>,
}

/// The files of a run directory a log is bound to, as [`LogOrigin`] names them.
pub const ORIGIN_FILES: [&str; 3] = ["scenario.toml", "plan.bin", "show.bin"];

impl LogOrigin {
    /// The content hashes of the files of run directory `dir` now.
    pub fn of_run_dir(dir: &Path) -> Result<Self, LogError> {
        let [scenario_toml, plan_bin, show_bin] =
            ORIGIN_FILES.map(|name| content_hash(&dir.join(name)));
        Ok(Self {
            scenario_toml: scenario_toml?,
            plan_bin: plan_bin?,
            show_bin: show_bin?,
        })
    }

    fn hashes(&self) -> [Option<u64>; 3] {
        [self.scenario_toml, self.plan_bin, self.show_bin]
    }

    /// Refuse, naming the first file that differs, a run directory `dir` whose files
    /// are not those this origin records; `log` names the log in the error.
    pub fn check(&self, dir: &Path, log: &Path) -> Result<(), LogError> {
        let now = Self::of_run_dir(dir)?;
        for ((name, was), is) in ORIGIN_FILES.iter().zip(self.hashes()).zip(now.hashes()) {
            let message = match (was, is) {
                (Some(a), Some(b)) if a != b => format!(
                    "its {name} differs from the one the log was written beside (content \
                     hash {b:016x}, the log's header says {a:016x}): the log comes from \
                     another run, or {name} was changed or damaged after the flight"
                ),
                (Some(a), None) => format!(
                    "{name} is missing; the log was written beside one (content hash {a:016x})"
                ),
                (None, Some(_)) => {
                    format!("{name} is here, but the log was written without one")
                }
                _ => continue,
            };
            return Err(LogError::Foreign {
                path: log.display().to_string(),
                file: name.to_string(),
                message,
            });
        }
        Ok(())
    }
}

/// FNV-1a (64 bits) of the bytes of the file at `path`, `None` when there is none.
fn content_hash(path: &Path) -> Result<Option<u64>, LogError> {
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io(path)(e)),
    };
    if !meta.is_file() {
        return Err(LogError::Format {
            path: path.display().to_string(),
            message: "not a regular file".into(),
        });
    }
    let mut input = File::open(path).map_err(io(path))?;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let got = match input.read(&mut buf) {
            Ok(0) => return Ok(Some(h)),
            Ok(got) => got,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(io(path)(e)),
        };
        for &b in &buf[..got] {
            h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// The state of the swarm at one recorded tick, before that tick's physics step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogFrame {
    /// The tick.
    pub tick: u64,
    /// True states in drone-id order.
    pub states: Vec<StateVector>,
    /// The commands of this tick in drone-id order (zero for lost drones).
    pub commands: Vec<Command>,
    /// Liveness in drone-id order.
    pub alive: Vec<bool>,
    /// The true attitude disturbance D_i(t) of each drone, rad/s².
    pub disturbance: Vec<[f64; 3]>,
}

impl LogFrame {
    /// Whether this frame carries one state, command, liveness flag and disturbance per
    /// drone of a run of `n`; the error says what it carries instead.
    pub fn check_width(&self, n: usize) -> Result<(), String> {
        let lens = [
            self.states.len(),
            self.commands.len(),
            self.alive.len(),
            self.disturbance.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return Err(format!(
                "frame of tick {}: {lens:?} states/commands/liveness/disturbances for {n} drones",
                self.tick
            ));
        }
        Ok(())
    }

    /// Bytes of one recorded frame of `n` drones in the file, its length and checksum
    /// included (an upper estimate: integers are encoded with their widest
    /// variable-length form, floats are 8 bytes).
    pub fn encoded_bytes(n: usize) -> u64 {
        let size = |drones: usize| {
            let wide = Command {
                tick: u64::MAX,
                drone: u32::MAX,
                ..Command::default()
            };
            let mut command = wide;
            command.telemetry.neighbours_used = u32::MAX;
            command.telemetry.apf_capped = u32::MAX;
            let frame = Record::Frame(LogFrame {
                tick: u64::MAX,
                states: vec![[1.0; 12]; drones],
                commands: vec![command; drones],
                alive: vec![true; drones],
                disturbance: vec![[1.0; 3]; drones],
            });
            bincode::serde::encode_to_vec(&frame, bincode::config::standard())
                .map_or(0, |v| v.len() as u64)
        };
        let (one, two) = (size(1), size(2));
        let per_drone = two.saturating_sub(one);
        RECORD_PREFIX_BYTES + one.saturating_sub(per_drone) + per_drone * n as u64
    }
}

/// Most bytes one decoded log record may claim (1 GiB).
pub const RECORD_LIMIT: usize = 1 << 30;

/// One entry of the log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Record {
    /// First record.
    Header(LogHeader),
    /// A recorded tick.
    Frame(LogFrame),
    /// Something happened.
    Event(Event),
    /// Last record: ticks flown and the hash over all of them.
    End {
        /// Ticks flown.
        ticks: u64,
        /// Streaming state hash over every tick.
        hash: u64,
    },
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> LogError + '_ {
    move |reason| LogError::Io {
        path: path.display().to_string(),
        reason,
    }
}

/// Writes a log to `<path>.partial` and renames it to `<path>` on [`Recorder::finish`],
/// so a file at the final name is always complete.
#[derive(Debug)]
pub struct Recorder {
    partial: PathBuf,
    out: BufWriter<AtomicFile>,
    /// The record being framed, kept to reuse its allocation.
    payload: Vec<u8>,
}

impl Recorder {
    /// Start a log at `path` with its header.
    pub fn create(path: &Path, header: LogHeader) -> Result<Self, LogError> {
        // A run that does not finish keeps its partial log: the evidence of how far it got.
        let file = AtomicFile::create(path)
            .map_err(|(at, e)| io(&at)(e))?
            .keep_partial();
        let partial = file.partial().to_path_buf();
        let mut out = BufWriter::new(file);
        out.write_all(LOG_MAGIC).map_err(io(&partial))?;
        out.write_all(&LOG_FORMAT_VERSION.to_le_bytes())
            .map_err(io(&partial))?;
        let mut r = Self {
            partial,
            out,
            payload: Vec::new(),
        };
        r.write(&Record::Header(header))?;
        Ok(r)
    }

    /// Append one record: its length, its CRC-32, then its bincode payload.
    pub fn write(&mut self, record: &Record) -> Result<(), LogError> {
        let encode = |message: String| LogError::Encode {
            path: self.partial.display().to_string(),
            message,
        };
        self.payload.clear();
        bincode::serde::encode_into_std_write(
            record,
            &mut self.payload,
            bincode::config::standard(),
        )
        .map_err(|e| encode(describe_encode(&e)))?;
        if self.payload.len() > RECORD_LIMIT {
            return Err(encode(format!(
                "a record of {} bytes; allowed at most {RECORD_LIMIT}",
                self.payload.len()
            )));
        }
        let len = (self.payload.len() as u32).to_le_bytes();
        let crc = record_crc(len, &self.payload).to_le_bytes();
        let out = &mut self.out;
        out.write_all(&len)
            .and_then(|()| out.write_all(&crc))
            .and_then(|()| out.write_all(&self.payload))
            .map_err(io(&self.partial))
    }

    /// Write the end record, flush, and move the file to its final name.
    pub fn finish(mut self, ticks: u64, hash: u64) -> Result<PathBuf, LogError> {
        self.write(&Record::End { ticks, hash })?;
        let file = self
            .out
            .into_inner()
            .map_err(|e| io(&self.partial)(e.into_error()))?;
        file.commit().map_err(|(at, e)| io(&at)(e))
    }
}

/// Where a log is written until it is complete.
pub use crate::files::partial_path;

/// The CRC-32 (IEEE) of a record: over its length bytes, then its payload, so a
/// damaged length is caught as surely as a damaged payload.
fn record_crc(len: [u8; 4], payload: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(&len);
    h.update(payload);
    h.finalize()
}

/// A whole log read back.
#[derive(Debug, Clone, PartialEq)]
pub struct RunLog {
    /// The header.
    pub header: LogHeader,
    /// Recorded frames in tick order.
    pub frames: Vec<LogFrame>,
    /// Events in tick order.
    pub events: Vec<Event>,
    /// Ticks flown.
    pub ticks: u64,
    /// The streaming hash over every tick.
    pub hash: u64,
}

impl RunLog {
    /// Read the complete log of run directory `dir` (its `log.bin`), refusing a damaged
    /// log and one whose header does not match the directory's files
    /// ([`LogOrigin::check`]). Every reader of a run directory reads it this way.
    pub fn read_run(dir: &Path) -> Result<Self, LogError> {
        Self::collect(LogReader::open_run(dir)?)
    }

    /// Read a complete log file; a truncated or damaged file is an error. The log is
    /// not checked against the files beside it ([`RunLog::read_run`] does that).
    pub fn read(path: &Path) -> Result<Self, LogError> {
        Self::collect(LogReader::open(path)?)
    }

    fn collect(mut reader: LogReader) -> Result<Self, LogError> {
        let mut frames = Vec::new();
        let mut events = Vec::new();
        loop {
            match reader.next_entry()? {
                Entry::Frame(f) => frames.push(f),
                Entry::Event(e) => events.push(e),
                Entry::End { ticks, hash } => {
                    return Ok(Self {
                        header: reader.header,
                        frames,
                        events,
                        ticks,
                        hash,
                    });
                }
            }
        }
    }
}

/// One record after the header, as [`LogReader`] hands it out.
#[derive(Debug, Clone, PartialEq)]
pub enum Entry {
    /// A recorded tick.
    Frame(LogFrame),
    /// Something happened.
    Event(Event),
    /// The last record: ticks flown and the hash over all of them.
    End {
        /// Ticks flown.
        ticks: u64,
        /// Streaming state hash over every tick.
        hash: u64,
    },
}

/// A log read one record at a time: a run of any size is read in the memory of one
/// frame. [`RunLog::read`] is this reader collecting every record.
#[derive(Debug)]
pub struct LogReader {
    path: String,
    input: BufReader<File>,
    header: LogHeader,
    ended: bool,
    /// Index and byte offset of the next record.
    record: u64,
    offset: u64,
    /// Frames read so far, and the tick of the last one.
    frames: u64,
    last_tick: Option<u64>,
    /// The payload being read, kept to reuse its allocation.
    payload: Vec<u8>,
}

impl LogReader {
    /// Open the log of run directory `dir` (its `log.bin`) and check its header
    /// against the directory's `scenario.toml`, `plan.bin` and `show.bin`
    /// ([`LogOrigin::check`]): a log copied from another run is refused naming the file
    /// that differs.
    pub fn open_run(dir: &Path) -> Result<Self, LogError> {
        let path = dir.join("log.bin");
        let reader = Self::open(&path)?;
        reader.header.origin.check(dir, &path)?;
        Ok(reader)
    }

    /// Open a log and read its magic, format version and header; a file that is not a
    /// swarmshow log, or one of another format version, is an error naming both. The
    /// header is not checked against the files beside the log ([`Self::open_run`]).
    pub fn open(path: &Path) -> Result<Self, LogError> {
        let shown = path.display().to_string();
        let format = |message: String| LogError::Format {
            path: shown.clone(),
            message,
        };
        // Only a regular file (a FIFO or a device is refused, naming it); no byte limit:
        // a log is read one bounded record at a time and may be terabytes.
        let file = swarmshow_files::open_input(path, crate::files::STREAMED)
            .map_err(|e| match e.is_refused() {
                true => format(e.reason()),
                false => io(path)(e.into_io_error()),
            })?
            .into_file();
        let mut input = BufReader::with_capacity(1 << 20, file);
        let mut magic = [0u8; 8];
        input
            .read_exact(&mut magic)
            .map_err(|_| format("too short for a log".into()))?;
        if &magic != LOG_MAGIC {
            return Err(format("not a swarmshow log (bad magic)".into()));
        }
        let mut version = [0u8; 4];
        input
            .read_exact(&mut version)
            .map_err(|_| format("too short for a log".into()))?;
        let version = u32::from_le_bytes(version);
        if version != LOG_FORMAT_VERSION {
            let hint = if version < LOG_FORMAT_VERSION {
                " (an older swarmshow wrote it; fly the run again to get a log this build reads)"
            } else {
                ""
            };
            return Err(format(format!(
                "log format {version}; this swarmshow reads format {LOG_FORMAT_VERSION}{hint}"
            )));
        }
        let mut reader = Self {
            path: shown.clone(),
            input,
            header: LogHeader::default(),
            ended: false,
            record: 0,
            offset: (LOG_MAGIC.len() + 4) as u64,
            frames: 0,
            last_tick: None,
            payload: Vec::new(),
        };
        reader.header = match reader.read_record()? {
            Record::Header(h) => h,
            _ => return Err(format("first record is not a header".into())),
        };
        Ok(reader)
    }

    /// The log's header.
    pub fn header(&self) -> &LogHeader {
        &self.header
    }

    /// The next record: frames and events in the order the plant wrote them (an
    /// event of tick k before the frame of tick k), then [`Entry::End`]. Asking again
    /// after the end, a second header or a file cut short before its end record is
    /// an error.
    pub fn next_entry(&mut self) -> Result<Entry, LogError> {
        if self.ended {
            return Err(self.format("read past the end record".into()));
        }
        let at = (self.record, self.offset);
        match self.read_record()? {
            Record::Frame(f) => {
                self.frames += 1;
                self.last_tick = Some(f.tick);
                Ok(Entry::Frame(f))
            }
            Record::Event(e) => Ok(Entry::Event(e)),
            Record::End { ticks, hash } => {
                self.ended = true;
                let rest = self.input.fill_buf().map_err(io(Path::new(&self.path)))?;
                if !rest.is_empty() {
                    return Err(self.damaged(
                        (self.record, self.offset),
                        "bytes after the end record".into(),
                    ));
                }
                Ok(Entry::End { ticks, hash })
            }
            Record::Header(_) => Err(self.damaged(at, "a second header".into())),
        }
    }

    /// Read the rest of the log, checking every record, and return its end record's
    /// ticks and hash: a damaged log is refused without keeping its frames.
    pub fn verify(mut self) -> Result<(u64, u64), LogError> {
        loop {
            if let Entry::End { ticks, hash } = self.next_entry()? {
                return Ok((ticks, hash));
            }
        }
    }

    /// The error for record `at` (index, byte offset).
    fn damaged(&self, at: (u64, u64), message: String) -> LogError {
        LogError::Damaged {
            path: self.path.clone(),
            record: at.0,
            offset: at.1,
            after: self.last_tick.map(|t| (self.frames - 1, t)),
            message,
        }
    }

    /// The next record: its length and checksum, then its payload, checked and decoded.
    fn read_record(&mut self) -> Result<Record, LogError> {
        let at = (self.record, self.offset);
        let mut prefix = [0u8; RECORD_PREFIX_BYTES as usize];
        let got = read_up_to(&mut self.input, &mut prefix).map_err(io(Path::new(&self.path)))?;
        if got == 0 {
            return Err(self.damaged(
                at,
                "the file ends here, before its end record (truncated)".into(),
            ));
        }
        if got < prefix.len() {
            return Err(self.damaged(
                at,
                "the file ends inside the record's length and checksum (truncated)".into(),
            ));
        }
        let len_bytes = [prefix[0], prefix[1], prefix[2], prefix[3]];
        let len = u32::from_le_bytes(len_bytes);
        let stored = u32::from_le_bytes([prefix[4], prefix[5], prefix[6], prefix[7]]);
        // Every record is bounded: a damaged length is an error, never an allocation of
        // whatever size it claims (the payload grows only as bytes arrive). The largest
        // real record, a frame of MAX_DRONES drones, is ≈ 30 MB.
        if len as usize > RECORD_LIMIT {
            return Err(self.damaged(
                at,
                format!("a length of {len} bytes exceeds the limit of {RECORD_LIMIT} bytes"),
            ));
        }
        self.payload.clear();
        (&mut self.input)
            .take(u64::from(len))
            .read_to_end(&mut self.payload)
            .map_err(io(Path::new(&self.path)))?;
        if self.payload.len() < len as usize {
            return Err(self.damaged(
                at,
                format!(
                    "the file ends early (truncated): the record claims {len} bytes, {} are left",
                    self.payload.len()
                ),
            ));
        }
        let computed = record_crc(len_bytes, &self.payload);
        if computed != stored {
            return Err(self.damaged(
                at,
                format!(
                    "checksum mismatch: the record stores CRC-32 {stored:08x}, its bytes \
                     give {computed:08x}"
                ),
            ));
        }
        let config = bincode::config::standard().with_limit::<RECORD_LIMIT>();
        let (record, used): (Record, usize) =
            bincode::serde::decode_from_slice(&self.payload, config).map_err(|e| {
                self.damaged(at, format!("does not decode: {}", describe_decode(&e)))
            })?;
        if used != self.payload.len() {
            return Err(self.damaged(
                at,
                format!(
                    "{} trailing bytes after the record",
                    self.payload.len() - used
                ),
            ));
        }
        self.record += 1;
        self.offset += RECORD_PREFIX_BYTES + u64::from(len);
        Ok(record)
    }

    fn format(&self, message: String) -> LogError {
        LogError::Format {
            path: self.path.clone(),
            message,
        }
    }
}

/// Fill `buf` from `input` as far as it goes: the bytes read, fewer at the end of file.
fn read_up_to(input: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match input.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

/// The first recorded tick and drone where two logs' states differ, if any.
pub fn first_difference(a: &RunLog, b: &RunLog) -> Option<(u64, usize)> {
    for (fa, fb) in a.frames.iter().zip(&b.frames) {
        if fa.tick != fb.tick {
            return Some((fa.tick.min(fb.tick), 0));
        }
        for (i, (sa, sb)) in fa.states.iter().zip(&fb.states).enumerate() {
            if sa.iter().zip(sb).any(|(x, y)| x.to_bits() != y.to_bits())
                || fa.commands.get(i) != fb.commands.get(i)
            {
                return Some((fa.tick, i));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests;
