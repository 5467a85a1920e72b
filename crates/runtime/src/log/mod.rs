//! The run log, its readers (whole, or one record at a time) and the streaming state
//! hash (docs/design.md §5, §8).
//!
//! A log file is a magic string and format version, then a sequence of bincode
//! [`Record`]s: one [`LogHeader`], a [`LogFrame`] every `log_every` ticks, an [`Event`]
//! whenever something happens, and a final [`Record::End`] carrying the hash over every
//! tick. Everything that knows the byte format lives in this module, so the format
//! (bincode 2 is frozen upstream) can change in one place.

use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use swarmshow_core::hash::StateHash;

use crate::files::AtomicFile;
use swarmshow_core::msg::{Command, StateVector};

/// First bytes of every log file.
pub const LOG_MAGIC: &[u8; 8] = b"SWSHLOG\0";
/// Version of the record layout; bumped on any change of [`Record`].
pub const LOG_FORMAT_VERSION: u32 = 2;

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
    /// Not a swarmshow log, a newer format, or damaged.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
}

pub use swarmshow_core::events::{Event, EventKind};

/// What the log says about the run that produced it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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

    /// Encoded bytes of one recorded frame of `n` drones (an upper estimate: integers
    /// are encoded with their widest variable-length form, floats are 8 bytes).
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
        one.saturating_sub(per_drone) + per_drone * n as u64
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
        let mut r = Self { partial, out };
        r.write(&Record::Header(header))?;
        Ok(r)
    }

    /// Append one record.
    pub fn write(&mut self, record: &Record) -> Result<(), LogError> {
        bincode::serde::encode_into_std_write(record, &mut self.out, bincode::config::standard())
            .map(|_| ())
            .map_err(|e| LogError::Encode {
                path: self.partial.display().to_string(),
                message: e.to_string(),
            })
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
    /// Read a complete log; a truncated or damaged file is an error.
    pub fn read(path: &Path) -> Result<Self, LogError> {
        let mut reader = LogReader::open(path)?;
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
}

impl LogReader {
    /// Open a log and read its magic, format version and header; a file that is not a
    /// swarmshow log, or one of another format version, is an error naming both.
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
            return Err(format(format!(
                "log format {version}; this swarmshow reads format {LOG_FORMAT_VERSION}"
            )));
        }
        let header = match decode(&mut input, &shown)? {
            Record::Header(h) => h,
            _ => return Err(format("first record is not a header".into())),
        };
        Ok(Self {
            path: shown,
            input,
            header,
            ended: false,
        })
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
        match decode(&mut self.input, &self.path)? {
            Record::Frame(f) => Ok(Entry::Frame(f)),
            Record::Event(e) => Ok(Entry::Event(e)),
            Record::End { ticks, hash } => {
                self.ended = true;
                Ok(Entry::End { ticks, hash })
            }
            Record::Header(_) => Err(self.format("second header".into())),
        }
    }

    fn format(&self, message: String) -> LogError {
        LogError::Format {
            path: self.path.clone(),
            message,
        }
    }
}

/// The next bincode record of `input` (the log at `path`).
fn decode(input: &mut BufReader<File>, path: &str) -> Result<Record, LogError> {
    // Every record is bounded: a damaged length prefix is an error, never an
    // allocation of whatever size it claims. The largest real record, a frame of
    // MAX_DRONES drones, is ≈ 30 MB.
    let config = bincode::config::standard().with_limit::<RECORD_LIMIT>();
    bincode::serde::decode_from_std_read(input, config).map_err(|e| LogError::Format {
        path: path.to_string(),
        message: format!("damaged or truncated: {e}"),
    })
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
mod tests {
    use super::*;

    fn header(drones: u32) -> LogHeader {
        LogHeader {
            scenario_toml: "name = \"t\"".into(),
            seed: 7,
            drones,
            dt: 0.002,
            ticks: 3,
            log_every: 1,
            layout: "sequential".into(),
            software_version: "test".into(),
        }
    }

    fn frame(tick: u64) -> LogFrame {
        LogFrame {
            tick,
            states: vec![[tick as f64; 12]; 2],
            commands: vec![Command::default(); 2],
            alive: vec![true, tick < 2],
            disturbance: vec![[0.5; 3]; 2],
        }
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("swarmshow-log-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("scratch directory");
        d
    }

    #[test]
    fn the_streaming_reader_hands_out_every_record_in_order() {
        let dir = scratch("stream");
        let path = dir.join("log.bin");
        let mut r = Recorder::create(&path, header(2)).expect("create");
        let event = Event {
            tick: 1,
            kind: EventKind::Fault,
            drone: Some(1),
            other: None,
            detail: "d".into(),
        };
        r.write(&Record::Frame(frame(0))).expect("frame");
        r.write(&Record::Event(event.clone())).expect("event");
        r.write(&Record::Frame(frame(1))).expect("frame");
        r.finish(3, 0xabc).expect("finish");

        let mut reader = LogReader::open(&path).expect("open");
        assert_eq!(reader.header(), &header(2));
        let mut got = Vec::new();
        loop {
            let e = reader.next_entry().expect("entry");
            let end = matches!(e, Entry::End { .. });
            got.push(e);
            if end {
                break;
            }
        }
        assert_eq!(
            got,
            vec![
                Entry::Frame(frame(0)),
                Entry::Event(event),
                Entry::Frame(frame(1)),
                Entry::End {
                    ticks: 3,
                    hash: 0xabc
                }
            ]
        );
        assert!(reader.next_entry().is_err(), "nothing after the end");
        let whole = RunLog::read(&path).expect("read");
        assert_eq!(whole.frames, vec![frame(0), frame(1)]);
        assert_eq!((whole.ticks, whole.hash), (3, 0xabc));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn another_format_version_is_refused_with_both_versions() {
        let dir = scratch("version");
        let path = dir.join("log.bin");
        let mut bytes = LOG_MAGIC.to_vec();
        bytes.extend_from_slice(&(LOG_FORMAT_VERSION + 1).to_le_bytes());
        std::fs::write(&path, bytes).expect("write");
        let text = LogReader::open(&path).expect_err("refused").to_string();
        assert!(
            text.contains(&format!("log format {}", LOG_FORMAT_VERSION + 1))
                && text.contains(&format!("reads format {LOG_FORMAT_VERSION}")),
            "{text}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_log_cut_short_is_an_error_not_an_end() {
        let dir = scratch("cut");
        let path = dir.join("log.bin");
        let mut r = Recorder::create(&path, header(2)).expect("create");
        r.write(&Record::Frame(frame(0))).expect("frame");
        r.finish(1, 1).expect("finish");
        let bytes = std::fs::read(&path).expect("read");
        std::fs::write(&path, &bytes[..bytes.len() - 3]).expect("cut");
        let mut reader = LogReader::open(&path).expect("header is whole");
        assert!(matches!(reader.next_entry(), Ok(Entry::Frame(_))));
        let text = reader.next_entry().expect_err("cut short").to_string();
        assert!(text.contains("truncated"), "{text}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
