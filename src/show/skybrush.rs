//! Skybrush's zipped-CSV show format and its static-formation CSV.
//!
//! **Sampled show** (what Skybrush Studio's CSV exporter writes and its importer reads):
//! a ZIP archive with one CSV file per drone; the file name without `.csv` is the
//! drone's name. Each row is `time_ms,x,y,z[,Red,Green,Blue]`: time in integer
//! milliseconds from the show start, position in metres in the show frame (NWU: x
//! north, y west, z up, origin at the show's home), LED colour as integers 0–255.
//!
//! Reading follows Studio's importer where it is lenient and is stricter where a
//! silent guess would change the show:
//! - a first row whose first cell starts (case-insensitively) with `time_msec` or
//!   `time [msec]` is a header and is skipped; a UTF-8 byte-order mark is skipped;
//! - blank lines are ignored, `\r\n` is accepted, cells may be padded with spaces
//!   or double-quoted;
//! - a file has 4 columns (no colour: white) or 7, the same in every row;
//! - times are whole milliseconds (`250`, also `250.0`), strictly increasing;
//!   coordinates are finite and within [`MAX_ABS_COORD_M`]; colours are whole
//!   numbers 0–255; negative zero is read as zero (so state hashes over
//!   `f64::to_bits` do not depend on how a tool printed `0`);
//! - entries in sub-folders are fine (the name is the file stem), `__MACOSX/`
//!   folders, dot-files, folders and files not ending in `.csv` are ignored; two
//!   entries with the same stem are an error, as is an archive without CSV or a
//!   CSV without data rows;
//! - drones come back in natural order of their names ([`natural_cmp`]:
//!   "Drone 2" before "Drone 10").
//!
//! **Bounded decoding.** A hostile or broken archive is refused with the cap it
//! broke ([`SkybrushError::TooLarge`]) before it can allocate much: the declared
//! uncompressed size of each entry and their sum are checked before decompressing,
//! and decompression stops one byte past the cap whatever the header said. The
//! default caps ([`ReadLimits::default`]) are far above a real show: the record
//! show (15,947 drones, about 20 minutes) sampled at 25 fps is 30,000 rows of about
//! 45 bytes per drone, 1.4 MB per CSV, about 21 GB of CSV in all (3.4 GB at 4 fps).
//!
//! **Writing** is deterministic: entries in natural order of the names at the archive
//! root as `<name>.csv`, deflate level 2, fixed timestamps (1980-01-01) and
//! permissions, header `Time [msec],x [m],y [m],z [m],Red,Green,Blue`, coordinates
//! rounded to millimetres with trailing zeros trimmed (`-2.5`, `-10`, `0.01`), one
//! `\n` after every row. Write → read → write gives the same bytes, and read →
//! write → read the same samples; the writer refuses anything the reader would refuse.
//!
//! **Static formation** (`Name,x_m,y_m,z_m,Red,Green,Blue`): one point per row, the
//! header (a first row whose first cell starts with `name`) and the colour columns
//! optional, names unique.

use std::borrow::Cow;
use std::cmp::Ordering;
use std::collections::BTreeMap;
use std::fmt::{self, Write as _};
use std::fs;
use std::io::{self, BufReader, BufWriter, Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering as AtomicOrdering};

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, System, ZipArchive, ZipWriter};

/// Result of this module's operations.
pub type Result<T, E = SkybrushError> = std::result::Result<T, E>;

/// Header row the writer puts at the top of every drone CSV (Skybrush Studio's).
pub const CSV_HEADER: &str = "Time [msec],x [m],y [m],z [m],Red,Green,Blue";

/// Header of a static-formation CSV.
pub const FORMATION_HEADER: &str = "Name,x_m,y_m,z_m,Red,Green,Blue";

/// Deflate level of the writer's entries (fixed, so the bytes are reproducible).
pub const DEFLATE_LEVEL: i64 = 2;

/// Decimals the writer keeps in coordinates: 3 (millimetres), trailing zeros trimmed.
/// Describes the fixed format; it is not a setting.
pub const POSITION_DECIMALS: u32 = 3;

/// Largest coordinate magnitude read or written, metres (10,000 km). A show frame
/// spans a few km; a larger value is a unit or column mix-up. The bound also keeps
/// millimetre rounding exact in integer arithmetic, which makes the round trip hold.
pub const MAX_ABS_COORD_M: f64 = 1.0e7;

/// Default cap on one CSV entry's uncompressed size, bytes (256 MiB): 190 times a
/// 20-minute drone track at 25 fps (1.4 MB).
pub const MAX_ENTRY_BYTES: u64 = 256 << 20;

/// Default cap on the summed uncompressed size of the CSV entries, bytes (64 GiB):
/// three times the record show (15,947 drones, 20 min, 25 fps ≈ 21 GB of CSV).
pub const MAX_TOTAL_BYTES: u64 = 64 << 30;

/// Default cap on the number of entries in the archive (1,000,000): 60 times the
/// record show, 10 times the 100,000 drones the simulator must accept.
pub const MAX_ENTRIES: usize = 1_000_000;

/// Default cap on one CSV line, bytes (4096): a row is about 45 bytes, and even 17
/// significant digits per number stay under 100.
pub const MAX_LINE_BYTES: usize = 4096;

/// Default cap on the data rows of one CSV (10,000,000): a 27-hour track at 100 fps.
pub const MAX_ROWS: usize = 10_000_000;

/// Longest drone name the writer accepts, bytes (251: `<name>.csv` fits the 255-byte
/// file-name limit of common file systems).
pub const MAX_NAME_BYTES: usize = 251;

/// One drone of a sampled show.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledDrone {
    /// The drone's name (CSV file name without `.csv`), e.g. `Drone 1`.
    pub name: String,
    /// Sample times, ms from show start, strictly increasing (250 ms apart at 4 fps).
    pub times_ms: Vec<u64>,
    /// Positions (x, y, z), m, in the show frame (NWU: x north, y west, z up).
    pub positions: Vec<[f64; 3]>,
    /// LED colours (R, G, B), 0–255; white when the file has no colour columns.
    pub colours: Vec<[u8; 3]>,
}

/// One point of a static formation (`Name,x_m,y_m,z_m,Red,Green,Blue`).
#[derive(Debug, Clone, PartialEq)]
pub struct FormationPoint {
    /// The point's (drone's) name, unique within the file.
    pub name: String,
    /// Position (x, y, z), m, in the show frame (NWU).
    pub position: [f64; 3],
    /// LED colour (R, G, B), 0–255; `None` when the file has no colour columns.
    pub colour: Option<[u8; 3]>,
}

/// Caps on what a reader decodes; see the module docs for why the defaults never
/// bother a real show.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadLimits {
    /// Largest uncompressed size of one CSV entry, bytes ([`MAX_ENTRY_BYTES`]).
    pub max_entry_bytes: u64,
    /// Largest summed uncompressed size of all CSV entries, bytes ([`MAX_TOTAL_BYTES`]).
    pub max_total_bytes: u64,
    /// Most entries (of any kind) in the archive ([`MAX_ENTRIES`]).
    pub max_entries: usize,
    /// Longest line of a CSV, bytes, without its line ending ([`MAX_LINE_BYTES`]).
    pub max_line_bytes: usize,
    /// Most data rows in one CSV ([`MAX_ROWS`]).
    pub max_rows: usize,
}

impl Default for ReadLimits {
    fn default() -> Self {
        Self {
            max_entry_bytes: MAX_ENTRY_BYTES,
            max_total_bytes: MAX_TOTAL_BYTES,
            max_entries: MAX_ENTRIES,
            max_line_bytes: MAX_LINE_BYTES,
            max_rows: MAX_ROWS,
        }
    }
}

/// Which cap of [`ReadLimits`] an input broke.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    /// Uncompressed bytes of one CSV entry.
    EntryBytes,
    /// Summed uncompressed bytes of the CSV entries.
    TotalBytes,
    /// Entries in the archive.
    Entries,
    /// Bytes of one line.
    LineBytes {
        /// 1-based line number.
        line: usize,
    },
    /// Data rows of one CSV.
    Rows,
}

impl fmt::Display for Limit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::EntryBytes => f.write_str("uncompressed size of the entry (bytes)"),
            Self::TotalBytes => f.write_str("total uncompressed size of the CSV entries (bytes)"),
            Self::Entries => f.write_str("number of archive entries"),
            Self::LineBytes { line } => write!(f, "length of line {line} (bytes)"),
            Self::Rows => f.write_str("number of data rows"),
        }
    }
}

/// What can go wrong reading or writing a Skybrush show. `file` is always where:
/// a path, a caller's origin string, or `archive:entry` for an entry of a ZIP
/// (e.g. `show.zip:Drone_1.csv`); lines are 1-based.
#[derive(Debug, thiserror::Error)]
pub enum SkybrushError {
    /// The file could not be read, created, written or renamed.
    #[error("{file}: {reason}")]
    Io {
        /// The path.
        file: String,
        /// The operating system's error.
        reason: io::Error,
    },
    /// The bytes are not a ZIP archive this reader understands.
    #[error("{file}: not a readable ZIP archive: {message}")]
    NotZip {
        /// The archive.
        file: String,
        /// What the ZIP decoder said.
        message: String,
    },
    /// One entry cannot be decoded (corrupt data, unsupported compression or
    /// encryption, a size that differs from its header), or the archive lists
    /// one entry name twice.
    #[error("{file}: cannot read: {message}")]
    BadEntry {
        /// `archive:entry`, or the archive.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// The archive holds no `.csv` file (outside `__MACOSX/` and dot-files).
    #[error("{file}: no .csv file in the archive (expected one CSV per drone)")]
    NoCsv {
        /// The archive.
        file: String,
    },
    /// A row cannot be parsed.
    #[error("{file}, line {line}: {message}")]
    BadRow {
        /// `archive:entry` or the origin.
        file: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong, with the offending text.
        message: String,
    },
    /// A row's time is not after the previous row's.
    #[error(
        "{file}, line {line}: time {time_ms} ms is not after the previous row's \
         {previous_ms} ms (times must strictly increase)"
    )]
    NotIncreasing {
        /// `archive:entry` or the origin.
        file: String,
        /// 1-based line number of the offending row.
        line: usize,
        /// Its time, ms.
        time_ms: u64,
        /// The previous row's time, ms.
        previous_ms: u64,
    },
    /// A CSV holds no data row (only blank lines or a header).
    #[error("{file}: no data rows")]
    Empty {
        /// `archive:entry` or the origin.
        file: String,
    },
    /// Two CSV files give the same drone name (e.g. `a/Drone 1.csv` and `b/Drone 1.csv`,
    /// or two drones passed to the writer with one name).
    #[error("{file}: drone name `{name}` is used twice: by `{first}` and by `{second}`")]
    DuplicateName {
        /// The archive.
        file: String,
        /// The drone name.
        name: String,
        /// Entry (or drone position) that used it first.
        first: String,
        /// Entry (or drone position) that used it again.
        second: String,
    },
    /// An input is over one of the [`ReadLimits`].
    #[error("{file}: {what} is at least {found}, over the cap of {limit}")]
    TooLarge {
        /// The archive, or `archive:entry`.
        file: String,
        /// Which cap.
        what: Limit,
        /// The size found (declared, or counted up to where reading stopped).
        found: u64,
        /// The cap.
        limit: u64,
    },
    /// The writer was given a drone it cannot write so that it reads back the same.
    #[error("{file}: cannot write drone `{name}`: {message}")]
    InvalidDrone {
        /// The entry it would have been written to, `<name>.csv`.
        file: String,
        /// The drone's name.
        name: String,
        /// What is wrong.
        message: String,
    },
}

// ---------------------------------------------------------------------------
// Natural order
// ---------------------------------------------------------------------------

/// Natural order of names: runs of ASCII digits compare as numbers, the rest as
/// text, so "Drone 2" < "Drone 10" and "a9b" < "a10a". Names equal in that order
/// but spelled differently ("Drone 01", "Drone 1") fall back to plain string order,
/// so the result is a total order that is `Equal` only for equal strings.
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (mut runs_a, mut runs_b) = (Runs::new(a), Runs::new(b));
    loop {
        match (runs_a.next(), runs_b.next()) {
            (None, None) => return a.cmp(b),
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some((x, digits)), Some((y, _))) => {
                // Runs alternate text, digits, text, ... in both strings (the first text
                // run may be empty), so run i is of the same kind on both sides.
                let order = if digits {
                    cmp_digit_runs(x, y)
                } else {
                    x.cmp(y)
                };
                if order != Ordering::Equal {
                    return order;
                }
            }
        }
    }
}

/// Alternating text and digit runs of a string, starting with a (maybe empty) text run.
struct Runs<'a> {
    rest: &'a str,
    digits_next: bool,
}

impl<'a> Runs<'a> {
    fn new(s: &'a str) -> Self {
        Self {
            rest: s,
            digits_next: false,
        }
    }
}

impl<'a> Iterator for Runs<'a> {
    type Item = (&'a str, bool);

    fn next(&mut self) -> Option<Self::Item> {
        if self.rest.is_empty() {
            return None;
        }
        let digits = self.digits_next;
        self.digits_next = !digits;
        let end = self
            .rest
            .find(|c: char| c.is_ascii_digit() != digits)
            .unwrap_or(self.rest.len());
        let (run, rest) = self.rest.split_at(end);
        self.rest = rest;
        Some((run, digits))
    }
}

/// Compares two runs of ASCII digits by value, of any length (no overflow).
fn cmp_digit_runs(x: &str, y: &str) -> Ordering {
    let x = x.trim_start_matches('0');
    let y = y.trim_start_matches('0');
    x.len().cmp(&y.len()).then_with(|| x.cmp(y))
}

// ---------------------------------------------------------------------------
// CSV cells and numbers
// ---------------------------------------------------------------------------

/// The non-blank lines of a text: (1-based line number, line without `\r`).
/// Refuses a line over `max_line_bytes`.
fn data_lines<'a>(
    file: &'a str,
    text: &'a str,
    max_line_bytes: usize,
) -> impl Iterator<Item = Result<(usize, &'a str)>> + 'a {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    text.split('\n')
        .enumerate()
        .filter_map(move |(index, raw)| {
            let line = raw.strip_suffix('\r').unwrap_or(raw);
            let number = index + 1;
            if line.len() > max_line_bytes {
                return Some(Err(SkybrushError::TooLarge {
                    file: file.to_owned(),
                    what: Limit::LineBytes { line: number },
                    found: line.len() as u64,
                    limit: max_line_bytes as u64,
                }));
            }
            if line.trim().is_empty() {
                None
            } else {
                Some(Ok((number, line)))
            }
        })
}

fn is_pad(c: char) -> bool {
    c == ' ' || c == '\t'
}

/// Splits one CSV line into `cells` (cleared first). Cells are trimmed of spaces and
/// tabs; a cell may be double-quoted (`"Drone, 1"`, `""` for a quote inside).
/// Quoted cells cannot span lines (no row of these formats needs that).
fn split_cells<'a>(line: &'a str, cells: &mut Vec<Cow<'a, str>>) -> Result<(), String> {
    cells.clear();
    let mut rest = line;
    loop {
        let start = rest.trim_start_matches(is_pad);
        if let Some(quoted) = start.strip_prefix('"') {
            let mut value = String::new();
            let mut escaped = false;
            let mut tail = quoted;
            let content_end;
            loop {
                let Some(q) = tail.find('"') else {
                    return Err(format!("unterminated quoted cell in `{line}`"));
                };
                if tail[q + 1..].starts_with('"') {
                    value.push_str(&tail[..=q]);
                    tail = &tail[q + 2..];
                    escaped = true;
                } else {
                    value.push_str(&tail[..q]);
                    content_end = quoted.len() - tail.len() + q;
                    tail = &tail[q + 1..];
                    break;
                }
            }
            cells.push(if escaped {
                Cow::Owned(value)
            } else {
                Cow::Borrowed(&quoted[..content_end])
            });
            let after = tail.trim_start_matches(is_pad);
            if after.is_empty() {
                return Ok(());
            }
            match after.strip_prefix(',') {
                Some(next) => rest = next,
                None => return Err(format!("text after a closing quote in `{line}`")),
            }
        } else {
            match start.find(',') {
                Some(comma) => {
                    cells.push(Cow::Borrowed(start[..comma].trim_end_matches(is_pad)));
                    rest = &start[comma + 1..];
                }
                None => {
                    cells.push(Cow::Borrowed(start.trim_end_matches(is_pad)));
                    return Ok(());
                }
            }
        }
    }
}

/// A whole non-negative number: ASCII digits, optionally followed by `.` and zeros
/// (`250`, `250.0`), as tools that store times as floats print them.
fn parse_whole(cell: &str) -> Option<u64> {
    let (int, frac) = match cell.split_once('.') {
        Some((int, frac)) => (int, Some(frac)),
        None => (cell, None),
    };
    if int.is_empty() || !int.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    if frac.is_some_and(|f| !f.bytes().all(|b| b == b'0')) {
        return None;
    }
    int.parse().ok()
}

fn parse_time(cell: &str) -> Result<u64, String> {
    parse_whole(cell)
        .ok_or_else(|| format!("time `{cell}` is not a whole, non-negative number of milliseconds"))
}

fn parse_coord(cell: &str, axis: &str) -> Result<f64, String> {
    let value: f64 = cell
        .parse()
        .map_err(|_| format!("{axis} `{cell}` is not a number (metres)"))?;
    if !value.is_finite() || value.abs() > MAX_ABS_COORD_M {
        return Err(format!(
            "{axis} `{cell}` is not a finite coordinate within ±{MAX_ABS_COORD_M} m"
        ));
    }
    // Adding +0.0 turns -0.0 into +0.0 and changes nothing else.
    Ok(value + 0.0)
}

fn parse_channel(cell: &str, channel: &str) -> Result<u8, String> {
    parse_whole(cell)
        .and_then(|v| u8::try_from(v).ok())
        .ok_or_else(|| format!("{channel} `{cell}` is not a whole number from 0 to 255"))
}

fn parse_colour(cells: &[Cow<'_, str>]) -> Result<[u8; 3], String> {
    Ok([
        parse_channel(&cells[0], "Red")?,
        parse_channel(&cells[1], "Green")?,
        parse_channel(&cells[2], "Blue")?,
    ])
}

fn parse_position(cells: &[Cow<'_, str>]) -> Result<[f64; 3], String> {
    Ok([
        parse_coord(&cells[0], "x")?,
        parse_coord(&cells[1], "y")?,
        parse_coord(&cells[2], "z")?,
    ])
}

/// Checks the column count of a row against 4 or 7 and the file's first data row.
fn check_columns(
    found: usize,
    first: &mut Option<(usize, usize)>,
    line: usize,
    columns: &str,
) -> Result<(), String> {
    if found != 4 && found != 7 {
        return Err(format!(
            "expected 4 columns ({columns}) or 7 (with Red, Green, Blue), found {found}"
        ));
    }
    match *first {
        None => *first = Some((found, line)),
        Some((n, first_line)) if n != found => {
            return Err(format!(
                "{found} columns, but the first data row (line {first_line}) has {n}"
            ));
        }
        Some(_) => {}
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Drone CSV
// ---------------------------------------------------------------------------

/// Parses one drone's CSV (`text`) as Skybrush's importer does (see the module docs);
/// `name` becomes the drone's name and names the file in errors. Default
/// [`ReadLimits`] apply to lines and rows.
pub fn parse_drone_csv(name: &str, text: &str) -> Result<SampledDrone> {
    parse_drone_at(name, name, text, &ReadLimits::default())
}

fn parse_drone_at(name: &str, file: &str, text: &str, limits: &ReadLimits) -> Result<SampledDrone> {
    let bad = |line: usize, message: String| SkybrushError::BadRow {
        file: file.to_owned(),
        line,
        message,
    };
    // One pass to size the vectors exactly: no doubling slack on a 16,000-drone show.
    let capacity = (memchr_count(text.as_bytes(), b'\n') + 1).min(limits.max_rows);
    let mut drone = SampledDrone {
        name: name.to_owned(),
        times_ms: Vec::with_capacity(capacity),
        positions: Vec::with_capacity(capacity),
        colours: Vec::with_capacity(capacity),
    };
    let mut cells = Vec::with_capacity(8);
    let mut first_row = true;
    let mut columns = None;
    let mut previous: Option<(u64, usize)> = None;
    for item in data_lines(file, text, limits.max_line_bytes) {
        let (line, row) = item?;
        split_cells(row, &mut cells).map_err(|m| bad(line, m))?;
        if std::mem::take(&mut first_row) {
            let head = cells[0].to_ascii_lowercase();
            if head.starts_with("time_msec") || head.starts_with("time [msec]") {
                continue;
            }
        }
        check_columns(cells.len(), &mut columns, line, "time, x, y, z")
            .map_err(|m| bad(line, m))?;
        let time_ms = parse_time(&cells[0]).map_err(|m| bad(line, m))?;
        if let Some((previous_ms, _)) = previous
            && time_ms <= previous_ms
        {
            return Err(SkybrushError::NotIncreasing {
                file: file.to_owned(),
                line,
                time_ms,
                previous_ms,
            });
        }
        let position = parse_position(&cells[1..4]).map_err(|m| bad(line, m))?;
        let colour = if cells.len() == 7 {
            parse_colour(&cells[4..7]).map_err(|m| bad(line, m))?
        } else {
            [255, 255, 255]
        };
        if drone.times_ms.len() == limits.max_rows {
            return Err(SkybrushError::TooLarge {
                file: file.to_owned(),
                what: Limit::Rows,
                found: limits.max_rows as u64 + 1,
                limit: limits.max_rows as u64,
            });
        }
        drone.times_ms.push(time_ms);
        drone.positions.push(position);
        drone.colours.push(colour);
        previous = Some((time_ms, line));
    }
    if drone.times_ms.is_empty() {
        return Err(SkybrushError::Empty {
            file: file.to_owned(),
        });
    }
    Ok(drone)
}

fn memchr_count(bytes: &[u8], needle: u8) -> usize {
    bytes.iter().filter(|&&b| b == needle).count()
}

/// Appends a coordinate rounded to millimetres, trailing zeros trimmed: `-2.5`,
/// `-10`, `0.001`, `0` (never `-0`). Integer arithmetic on the rounded millimetres
/// makes the text the same for a value and for the value read back from it.
fn push_coord(out: &mut String, x: f64) {
    let mm = (x * 1000.0).round();
    // Only a caller bypassing validation gets here with such a value; print it
    // plainly and the reader will refuse it.
    if !mm.is_finite() || mm.abs() >= 1.0e15 {
        let _ = write!(out, "{x}");
        return;
    }
    let mm = mm as i64;
    if mm < 0 {
        out.push('-');
    }
    let abs = mm.unsigned_abs();
    let _ = write!(out, "{}", abs / 1000);
    let frac = abs % 1000;
    if frac != 0 {
        let digits = [frac / 100, frac / 10 % 10, frac % 10];
        let keep = if digits[2] != 0 {
            3
        } else if digits[1] != 0 {
            2
        } else {
            1
        };
        out.push('.');
        for d in &digits[..keep] {
            out.push(char::from(b'0' + *d as u8));
        }
    }
}

/// Formats one drone's CSV as the writer stores it: [`CSV_HEADER`], then one
/// `time,x,y,z,R,G,B` row per sample, each ending in `\n`, coordinates to the
/// millimetre with trailing zeros trimmed. Pure; it formats what it is given
/// (rows up to the shortest of the three vectors) — [`validate_drone`] first if
/// the drone is not known to be valid ([`zip_bytes`] and [`write_zip`] do).
pub fn format_drone_csv(drone: &SampledDrone) -> String {
    let mut out = String::new();
    push_drone_csv(&mut out, drone);
    out
}

fn push_drone_csv(out: &mut String, drone: &SampledDrone) {
    out.clear();
    // About 45 bytes a row; reserving avoids regrowth for typical shows.
    out.reserve(CSV_HEADER.len() + 1 + drone.times_ms.len() * 48);
    out.push_str(CSV_HEADER);
    out.push('\n');
    for ((t, p), c) in drone
        .times_ms
        .iter()
        .zip(&drone.positions)
        .zip(&drone.colours)
    {
        let _ = write!(out, "{t},");
        push_coord(out, p[0]);
        out.push(',');
        push_coord(out, p[1]);
        out.push(',');
        push_coord(out, p[2]);
        let _ = writeln!(out, ",{},{},{}", c[0], c[1], c[2]);
    }
}

/// Checks that a drone can be written and read back unchanged: a name that is a
/// plain file name (not empty, no `/`, `\` or control characters, not starting
/// with `.`, at most [`MAX_NAME_BYTES`]); at least one sample and at most
/// [`MAX_ROWS`]; equally long vectors; strictly increasing times; finite
/// coordinates within [`MAX_ABS_COORD_M`].
pub fn validate_drone(drone: &SampledDrone) -> Result<()> {
    let fail = |message: String| SkybrushError::InvalidDrone {
        file: format!("{}.csv", drone.name),
        name: drone.name.clone(),
        message,
    };
    let name = &drone.name;
    if name.is_empty() {
        return Err(fail("the name is empty".into()));
    }
    if name.len() > MAX_NAME_BYTES {
        return Err(fail(format!(
            "the name is {} bytes, over the cap of {MAX_NAME_BYTES}",
            name.len()
        )));
    }
    if name.starts_with('.') {
        return Err(fail(
            "a name starting with `.` would be read as a hidden file".into(),
        ));
    }
    if let Some(c) = name
        .chars()
        .find(|&c| c == '/' || c == '\\' || c.is_control())
    {
        return Err(fail(format!(
            "the name contains {c:?}; it must be a plain file name"
        )));
    }
    let n = drone.times_ms.len();
    if drone.positions.len() != n || drone.colours.len() != n {
        return Err(fail(format!(
            "{n} times but {} positions and {} colours",
            drone.positions.len(),
            drone.colours.len()
        )));
    }
    if n == 0 {
        return Err(fail("no samples".into()));
    }
    if n > MAX_ROWS {
        return Err(fail(format!(
            "{n} samples, over the reader's cap of {MAX_ROWS}"
        )));
    }
    if let Some(i) = drone.times_ms.windows(2).position(|w| w[1] <= w[0]) {
        return Err(fail(format!(
            "sample {}: time {} ms is not after {} ms",
            i + 1,
            drone.times_ms[i + 1],
            drone.times_ms[i]
        )));
    }
    if let Some(i) = drone.positions.iter().position(|p| {
        p.iter()
            .any(|v| !v.is_finite() || v.abs() > MAX_ABS_COORD_M)
    }) {
        return Err(fail(format!(
            "sample {i}: position {:?} is not finite within ±{MAX_ABS_COORD_M} m",
            drone.positions[i]
        )));
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// ZIP reading
// ---------------------------------------------------------------------------

/// Reads a Skybrush zipped-CSV show from a file, with default [`ReadLimits`];
/// drones in natural order of their names.
pub fn read_zip(path: &Path) -> Result<Vec<SampledDrone>> {
    read_zip_with(path, &ReadLimits::default())
}

/// [`read_zip`] with caller-chosen caps.
pub fn read_zip_with(path: &Path, limits: &ReadLimits) -> Result<Vec<SampledDrone>> {
    let origin = path.display().to_string();
    let file = fs::File::open(path).map_err(|source| SkybrushError::Io {
        file: origin.clone(),
        reason: source,
    })?;
    read_archive(BufReader::new(file), &origin, limits)
}

/// Reads a Skybrush zipped-CSV show from memory; `origin` names it in errors.
pub fn read_zip_bytes(bytes: &[u8], origin: &str) -> Result<Vec<SampledDrone>> {
    read_zip_bytes_with(bytes, origin, &ReadLimits::default())
}

/// [`read_zip_bytes`] with caller-chosen caps.
pub fn read_zip_bytes_with(
    bytes: &[u8],
    origin: &str,
    limits: &ReadLimits,
) -> Result<Vec<SampledDrone>> {
    read_archive(io::Cursor::new(bytes), origin, limits)
}

/// The drone name of an entry, or `None` for entries that are not drone CSVs:
/// folders, anything under `__MACOSX/`, dot-files, names not ending in `.csv`.
fn drone_name_of(entry: &str) -> Option<&str> {
    if entry.ends_with('/') || entry.ends_with('\\') {
        return None;
    }
    // Some Windows tools write `\` between folders.
    let mut parts = entry.split(['/', '\\']);
    let base = parts.next_back()?;
    if parts.any(|folder| folder == "__MACOSX") || base.starts_with('.') {
        return None;
    }
    let split = base.len().checked_sub(4)?;
    let (stem, ext) = (base.get(..split)?, base.get(split..)?);
    (ext.eq_ignore_ascii_case(".csv") && !stem.is_empty()).then_some(stem)
}

struct CsvEntry {
    index: usize,
    entry: String,
    name: String,
}

fn read_archive<R: Read + Seek>(
    reader: R,
    origin: &str,
    limits: &ReadLimits,
) -> Result<Vec<SampledDrone>> {
    // The central directory is parsed here; the zip crate sizes its tables by the
    // directory's real byte length, so a lying entry count cannot allocate much.
    let mut archive = ZipArchive::new(reader).map_err(|e| match e {
        zip::result::ZipError::Io(source)
            if !matches!(
                source.kind(),
                io::ErrorKind::UnexpectedEof | io::ErrorKind::InvalidData
            ) =>
        {
            SkybrushError::Io {
                file: origin.to_owned(),
                reason: source,
            }
        }
        other => SkybrushError::NotZip {
            file: origin.to_owned(),
            message: other.to_string(),
        },
    })?;
    if archive.len() > limits.max_entries {
        return Err(SkybrushError::TooLarge {
            file: origin.to_owned(),
            what: Limit::Entries,
            found: archive.len() as u64,
            limit: limits.max_entries as u64,
        });
    }
    if archive.has_duplicate_names() {
        return Err(SkybrushError::BadEntry {
            file: origin.to_owned(),
            message: "the archive lists the same entry name twice".into(),
        });
    }

    let mut entries = Vec::new();
    let mut by_name: BTreeMap<String, String> = BTreeMap::new();
    let mut declared_total: u64 = 0;
    for index in 0..archive.len() {
        let data = archive
            .by_index_data(index)
            .map_err(|e| SkybrushError::BadEntry {
                file: format!("{origin}: entry {index}"),
                message: e.to_string(),
            })?;
        let entry = data
            .name()
            .map_err(|e| SkybrushError::BadEntry {
                file: format!("{origin}: entry {index}"),
                message: e.to_string(),
            })?
            .into_owned();
        if data.is_dir() {
            continue;
        }
        let Some(name) = drone_name_of(&entry) else {
            continue;
        };
        let name = name.to_owned();
        let declared = data.size();
        if declared > limits.max_entry_bytes {
            return Err(SkybrushError::TooLarge {
                file: format!("{origin}:{entry}"),
                what: Limit::EntryBytes,
                found: declared,
                limit: limits.max_entry_bytes,
            });
        }
        declared_total = declared_total.saturating_add(declared);
        if let Some(first) = by_name.get(&name) {
            return Err(SkybrushError::DuplicateName {
                file: origin.to_owned(),
                name,
                first: first.clone(),
                second: entry,
            });
        }
        by_name.insert(name.clone(), entry.clone());
        entries.push(CsvEntry { index, entry, name });
    }
    if entries.is_empty() {
        return Err(SkybrushError::NoCsv {
            file: origin.to_owned(),
        });
    }
    if declared_total > limits.max_total_bytes {
        return Err(SkybrushError::TooLarge {
            file: origin.to_owned(),
            what: Limit::TotalBytes,
            found: declared_total,
            limit: limits.max_total_bytes,
        });
    }
    entries.sort_by(|a, b| natural_cmp(&a.name, &b.name));

    let mut drones = Vec::with_capacity(entries.len());
    let mut buffer = Vec::new();
    let mut total: u64 = 0;
    for entry in &entries {
        let file = format!("{origin}:{}", entry.entry);
        let bad_entry = |e: &dyn fmt::Display| SkybrushError::BadEntry {
            file: file.clone(),
            message: e.to_string(),
        };
        let mut zipped = archive.by_index(entry.index).map_err(|e| bad_entry(&e))?;
        buffer.clear();
        // Whatever the header declared, stop one byte past the cap.
        let cap = limits.max_entry_bytes.min(limits.max_total_bytes - total);
        let read = (&mut zipped)
            .take(cap.saturating_add(1))
            .read_to_end(&mut buffer)
            .map_err(|e| bad_entry(&e))? as u64;
        drop(zipped);
        if read > limits.max_entry_bytes {
            return Err(SkybrushError::TooLarge {
                file,
                what: Limit::EntryBytes,
                found: read,
                limit: limits.max_entry_bytes,
            });
        }
        total += read;
        if total > limits.max_total_bytes {
            return Err(SkybrushError::TooLarge {
                file: origin.to_owned(),
                what: Limit::TotalBytes,
                found: total,
                limit: limits.max_total_bytes,
            });
        }
        let text = std::str::from_utf8(&buffer).map_err(|e| SkybrushError::BadRow {
            file: file.clone(),
            line: memchr_count(&buffer[..e.valid_up_to()], b'\n') + 1,
            message: "not UTF-8 text".into(),
        })?;
        drones.push(parse_drone_at(&entry.name, &file, text, limits)?);
    }
    Ok(drones)
}

// ---------------------------------------------------------------------------
// ZIP writing
// ---------------------------------------------------------------------------

/// Validates every drone ([`validate_drone`]), unique names, and what the reader's
/// default caps allow; returns the drones in natural order of their names.
fn checked_order<'a>(drones: &'a [SampledDrone], origin: &str) -> Result<Vec<&'a SampledDrone>> {
    if drones.is_empty() {
        return Err(SkybrushError::NoCsv {
            file: origin.to_owned(),
        });
    }
    if drones.len() > MAX_ENTRIES {
        return Err(SkybrushError::TooLarge {
            file: origin.to_owned(),
            what: Limit::Entries,
            found: drones.len() as u64,
            limit: MAX_ENTRIES as u64,
        });
    }
    let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, drone) in drones.iter().enumerate() {
        validate_drone(drone)?;
        if let Some(first) = seen.insert(&drone.name, i) {
            return Err(SkybrushError::DuplicateName {
                file: origin.to_owned(),
                name: drone.name.clone(),
                first: format!("drone {first}"),
                second: format!("drone {i}"),
            });
        }
    }
    let mut ordered: Vec<&SampledDrone> = drones.iter().collect();
    ordered.sort_by(|a, b| natural_cmp(&a.name, &b.name));
    Ok(ordered)
}

fn write_archive<W: Write + Seek>(writer: W, ordered: &[&SampledDrone], origin: &str) -> Result<W> {
    let zip_error = |e: zip::result::ZipError| match e {
        zip::result::ZipError::Io(source) => SkybrushError::Io {
            file: origin.to_owned(),
            reason: source,
        },
        other => SkybrushError::Io {
            file: origin.to_owned(),
            reason: io::Error::other(other),
        },
    };
    let io_error = |source: io::Error| SkybrushError::Io {
        file: origin.to_owned(),
        reason: source,
    };
    // Everything that could vary between runs or machines is fixed: timestamp
    // (1980-01-01 00:00, the DOS epoch), host system, permissions, level.
    let options = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        // miniz_oxide level 2: 8x faster than level 6 on these rows (64 vs 7 MB/s of
        // CSV) for an archive 4 % larger.
        .compression_level(Some(DEFLATE_LEVEL))
        .last_modified_time(DateTime::default())
        .system(System::Unix)
        .unix_permissions(0o644);
    let mut zip = ZipWriter::new(writer);
    let mut text = String::new();
    let mut total: u64 = 0;
    for drone in ordered {
        push_drone_csv(&mut text, drone);
        let entry = format!("{}.csv", drone.name);
        let size = text.len() as u64;
        total = total.saturating_add(size);
        if size > MAX_ENTRY_BYTES || total > MAX_TOTAL_BYTES {
            return Err(SkybrushError::InvalidDrone {
                file: entry,
                name: drone.name.clone(),
                message: format!(
                    "its CSV ({size} bytes, {total} so far) is over the reader's caps \
                     ({MAX_ENTRY_BYTES} per entry, {MAX_TOTAL_BYTES} in all)"
                ),
            });
        }
        zip.start_file(entry, options).map_err(zip_error)?;
        zip.write_all(text.as_bytes()).map_err(io_error)?;
    }
    zip.finish().map_err(zip_error)
}

/// The bytes of a Skybrush zipped-CSV show: deterministic (same drones, same bytes),
/// entries `<name>.csv` at the root in natural order of the names. Refuses invalid
/// drones ([`validate_drone`]), duplicate names and an empty show.
pub fn zip_bytes(drones: &[SampledDrone]) -> Result<Vec<u8>> {
    let ordered = checked_order(drones, "(in memory)")?;
    let cursor = write_archive(io::Cursor::new(Vec::new()), &ordered, "(in memory)")?;
    Ok(cursor.into_inner())
}

/// Distinguishes temporary files of concurrent writers in one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes [`zip_bytes`]' archive to `path` atomically: into a temporary file in the
/// same folder, flushed to disk, then renamed over `path`. On any error the
/// temporary file is removed and `path` is left as it was (absent, or its old file).
pub fn write_zip(path: &Path, drones: &[SampledDrone]) -> Result<()> {
    let origin = path.display().to_string();
    let io_error = |source: io::Error| SkybrushError::Io {
        file: origin.clone(),
        reason: source,
    };
    // Validate before touching the disk.
    let ordered = checked_order(drones, &origin)?;
    let file_name = path.file_name().ok_or_else(|| {
        io_error(io::Error::new(
            io::ErrorKind::InvalidInput,
            "the path has no file name",
        ))
    })?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let (temp_path, file) = loop {
        let n = TEMP_COUNTER.fetch_add(1, AtomicOrdering::Relaxed);
        let mut temp_name = std::ffi::OsString::from(".");
        temp_name.push(file_name);
        temp_name.push(format!(".{}.{n}.tmp", std::process::id()));
        let temp_path = dir.join(temp_name);
        match fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp_path)
        {
            Ok(file) => break (temp_path, file),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(SkybrushError::Io {
                    file: temp_path.display().to_string(),
                    reason: e,
                });
            }
        }
    };
    let written = (|| {
        let buffered = write_archive(BufWriter::new(file), &ordered, &origin)?;
        let file = buffered
            .into_inner()
            .map_err(|e| io_error(e.into_error()))?;
        file.sync_all().map_err(io_error)?;
        drop(file);
        fs::rename(&temp_path, path).map_err(io_error)
    })();
    if written.is_err() {
        // Best effort: the error being reported is the one that matters.
        let _ = fs::remove_file(&temp_path);
    }
    written
}

// ---------------------------------------------------------------------------
// Static formation CSV
// ---------------------------------------------------------------------------

/// Parses a static-formation CSV (`Name,x_m,y_m,z_m[,Red,Green,Blue]`, header
/// optional); `origin` names the file in errors. Points in file order; names must
/// be non-empty and unique.
pub fn parse_formation_csv(origin: &str, text: &str) -> Result<Vec<FormationPoint>> {
    let limits = ReadLimits::default();
    let bad = |line: usize, message: String| SkybrushError::BadRow {
        file: origin.to_owned(),
        line,
        message,
    };
    let mut points = Vec::new();
    let mut lines_of: BTreeMap<String, usize> = BTreeMap::new();
    let mut cells = Vec::with_capacity(8);
    let mut first_row = true;
    let mut columns = None;
    for item in data_lines(origin, text, limits.max_line_bytes) {
        let (line, row) = item?;
        split_cells(row, &mut cells).map_err(|m| bad(line, m))?;
        if std::mem::take(&mut first_row) && cells[0].to_ascii_lowercase().starts_with("name") {
            continue;
        }
        check_columns(cells.len(), &mut columns, line, "name, x, y, z")
            .map_err(|m| bad(line, m))?;
        let name = cells[0].to_string();
        if name.is_empty() {
            return Err(bad(line, "empty name".into()));
        }
        if let Some(first) = lines_of.get(&name) {
            return Err(bad(
                line,
                format!("name `{name}` already used on line {first}"),
            ));
        }
        let position = parse_position(&cells[1..4]).map_err(|m| bad(line, m))?;
        let colour = if cells.len() == 7 {
            Some(parse_colour(&cells[4..7]).map_err(|m| bad(line, m))?)
        } else {
            None
        };
        if points.len() == limits.max_rows {
            return Err(SkybrushError::TooLarge {
                file: origin.to_owned(),
                what: Limit::Rows,
                found: limits.max_rows as u64 + 1,
                limit: limits.max_rows as u64,
            });
        }
        lines_of.insert(name.clone(), line);
        points.push(FormationPoint {
            name,
            position,
            colour,
        });
    }
    if points.is_empty() {
        return Err(SkybrushError::Empty {
            file: origin.to_owned(),
        });
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    //! Contract: the reader accepts what Skybrush Studio writes (fixture written by
    //! Python's zipfile the way Studio's exporter does), every refusal names the file
    //! (and line), caps hold against lying headers, and write → read → write is
    //! byte-identical with identical samples.

    use super::*;
    use proptest::prelude::*;

    const FIXTURE: &[u8] = include_bytes!("../../tests/fixtures/skybrush/skybrush_3drones.zip");

    /// Builds a ZIP the way other tools might: given entry names and raw contents.
    fn raw_zip(entries: &[(&str, &[u8])]) -> Vec<u8> {
        let mut zip = ZipWriter::new(io::Cursor::new(Vec::new()));
        let options = SimpleFileOptions::default().compression_method(CompressionMethod::Deflated);
        for (name, body) in entries {
            if name.ends_with('/') {
                zip.add_directory(*name, options).unwrap();
            } else {
                zip.start_file(*name, options).unwrap();
                zip.write_all(body).unwrap();
            }
        }
        zip.finish().unwrap().into_inner()
    }

    fn drone(name: &str, n: usize) -> SampledDrone {
        SampledDrone {
            name: name.into(),
            times_ms: (0..n as u64).map(|i| i * 250).collect(),
            positions: (0..n)
                .map(|i| [i as f64 * 0.5, -2.25, 1.0 + i as f64])
                .collect(),
            colours: (0..n).map(|i| [(i % 256) as u8, 0, 255]).collect(),
        }
    }

    fn temp_dir(test: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("skybrush-{test}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn reads_the_studio_style_fixture_in_natural_order() {
        let drones = read_zip_bytes(FIXTURE, "skybrush_3drones.zip").unwrap();
        let names: Vec<_> = drones.iter().map(|d| d.name.as_str()).collect();
        // Stored as Drone_1, Drone_10, Drone_2: natural sort puts 10 last.
        assert_eq!(names, ["Drone_1", "Drone_2", "Drone_10"]);
        let counts: Vec<_> = drones.iter().map(|d| d.times_ms.len()).collect();
        assert_eq!(counts, [41, 41, 21]);
        // Drone_2, line 6: `1000,-4.9,-8.718,1.5,230,26,196`.
        let d2 = &drones[1];
        assert_eq!(d2.times_ms[4], 1000);
        assert_eq!(d2.positions[4], [-4.9, -8.718, 1.5]);
        assert_eq!(d2.colours[4], [230, 26, 196]);
        // Last row, no trailing newline: `10000,-4.0,-8.764,6.0,0,255,21`.
        assert_eq!(d2.times_ms[40], 10_000);
        assert_eq!(d2.positions[40], [-4.0, -8.764, 6.0]);
        assert_eq!(d2.colours[40], [0, 255, 21]);
        // Python's `-0.0` reads as +0.0.
        assert_eq!(drones[0].positions[0][2].to_bits(), 0.0f64.to_bits());
        // Drone_10: no header, no colours (white), CRLF, a blank line, 2 fps.
        let d10 = &drones[2];
        assert!(d10.colours.iter().all(|c| *c == [255, 255, 255]));
        assert_eq!(d10.times_ms[10], 5000);
        assert_eq!(d10.positions[10], [6.25, -10.0, 6.0]);
        assert!(d10.times_ms.windows(2).all(|w| w[1] - w[0] == 500));
    }

    #[test]
    fn fixture_round_trip_is_stable() {
        let drones = read_zip_bytes(FIXTURE, "fixture").unwrap();
        let first = zip_bytes(&drones).unwrap();
        let again = read_zip_bytes(&first, "first").unwrap();
        assert_eq!(
            again, drones,
            "fixture has mm coordinates, so samples survive"
        );
        assert_eq!(zip_bytes(&again).unwrap(), first);
    }

    #[test]
    fn writer_format_is_studio_like() {
        let d = SampledDrone {
            name: "Drone 1".into(),
            times_ms: vec![0, 250],
            positions: vec![[-2.5, -10.0, 0.0097], [1e-4, -0.0004, 12.3456]],
            colours: vec![[0, 255, 253], [1, 2, 3]],
        };
        assert_eq!(
            format_drone_csv(&d),
            "Time [msec],x [m],y [m],z [m],Red,Green,Blue\n\
             0,-2.5,-10,0.01,0,255,253\n\
             250,0,0,12.346,1,2,3\n"
        );
        let bytes = zip_bytes(std::slice::from_ref(&d)).unwrap();
        let mut archive = ZipArchive::new(io::Cursor::new(&bytes)).unwrap();
        assert_eq!(archive.len(), 1);
        let entry = archive.by_index(0).unwrap();
        assert_eq!(entry.name().unwrap(), "Drone 1.csv");
        assert_eq!(entry.compression(), CompressionMethod::Deflated);
    }

    #[test]
    fn zip_bytes_is_deterministic_and_sorted() {
        let drones = [
            drone("Drone 10", 3),
            drone("Drone 2", 5),
            drone("Drone 1", 4),
        ];
        let a = zip_bytes(&drones).unwrap();
        let mut reversed = drones.clone();
        reversed.reverse();
        assert_eq!(a, zip_bytes(&reversed).unwrap());
        let names: Vec<_> = ZipArchive::new(io::Cursor::new(&a))
            .unwrap()
            .file_names()
            .map(|n| n.unwrap().into_owned())
            .collect();
        assert_eq!(names, ["Drone 1.csv", "Drone 2.csv", "Drone 10.csv"]);
    }

    #[test]
    fn header_optional_blank_lines_crlf_bom_quotes() {
        let with = "\u{feff}time_msec,x,y,z\r\n\r\n0, 1.5 ,\"2\",3\r\n250,1,2,3.0";
        let d = parse_drone_csv("a", with).unwrap();
        assert_eq!(d.times_ms, [0, 250]);
        assert_eq!(d.positions[0], [1.5, 2.0, 3.0]);
        assert_eq!(d.colours, [[255; 3]; 2]);
        let upper = parse_drone_csv("b", "TIME [MSEC],X\n0,0,0,0,1,2,3\n").unwrap();
        assert_eq!(upper.colours, [[1, 2, 3]]);
        let none = parse_drone_csv("c", "0,0,0,0\n250.0,1,1,1\n").unwrap();
        assert_eq!(none.times_ms, [0, 250]);
    }

    fn bad_row<T: fmt::Debug>(result: Result<T>) -> (String, usize, String) {
        match result {
            Err(SkybrushError::BadRow {
                file,
                line,
                message,
            }) => (file, line, message),
            other => panic!("expected BadRow, got {other:?}"),
        }
    }

    #[test]
    fn bad_rows_name_file_and_line() {
        let (file, line, message) = bad_row(parse_drone_csv(
            "Drone 3",
            "Time [msec],x [m],y [m],z [m]\n0,0,0,0\n\n250,abc,0,0\n",
        ));
        assert_eq!((file.as_str(), line), ("Drone 3", 4));
        assert!(message.contains("x `abc`"), "{message}");
        for (text, what) in [
            ("0,0,0", "found 3"),
            ("0,0,0,0,1,2", "found 6"),
            ("-5,0,0,0", "time `-5`"),
            ("2.5,0,0,0", "time `2.5`"),
            ("0,NaN,0,0", "finite"),
            ("0,0,inf,0", "finite"),
            ("0,0,0,2e7", "finite"),
            ("0,0,0,0,256,0,0", "Red `256`"),
            ("0,0,0,0,0,-1,0", "Green `-1`"),
            ("0,0,0,0,0,0,1.5", "Blue `1.5`"),
            ("0,\"1,0,0", "unterminated"),
        ] {
            let (_, line, message) = bad_row(parse_drone_csv("d", text));
            assert_eq!(line, 1);
            assert!(message.contains(what), "{text}: {message}");
        }
        let (_, line, message) = bad_row(parse_drone_csv("d", "0,0,0,0\n250,0,0,0,1,2,3\n"));
        assert_eq!(line, 2);
        assert!(
            message.contains("first data row (line 1) has 4"),
            "{message}"
        );
    }

    #[test]
    fn bad_row_inside_zip_names_archive_entry_and_line() {
        let zip = raw_zip(&[
            ("ok.csv", b"0,0,0,0\n"),
            (
                "show/Drone 7.csv",
                b"Time [msec],x,y,z,R,G,B\n0,0,0,0,0,0,0\n250,0,0,0,0,300,0\n",
            ),
        ]);
        let err = read_zip_bytes(&zip, "show.zip").unwrap_err();
        let text = err.to_string();
        assert!(
            text.starts_with("show.zip:show/Drone 7.csv, line 3: Green `300`"),
            "{text}"
        );
    }

    #[test]
    fn non_increasing_time_is_refused() {
        let err = parse_drone_csv("Drone 5", "0,0,0,0\n250,0,0,0\n250,0,0,0\n").unwrap_err();
        match err {
            SkybrushError::NotIncreasing {
                file,
                line,
                time_ms,
                previous_ms,
            } => assert_eq!(
                (file.as_str(), line, time_ms, previous_ms),
                ("Drone 5", 3, 250, 250)
            ),
            other => panic!("{other:?}"),
        }
        let err = parse_drone_csv("x", "500,0,0,0\n\n250,0,0,0\n").unwrap_err();
        assert!(
            err.to_string().contains("line 3: time 250 ms is not after"),
            "{err}"
        );
    }

    #[test]
    fn empty_csv_is_refused() {
        for text in ["", "\n\n", "Time [msec],x [m],y [m],z [m]\n"] {
            assert!(matches!(
                parse_drone_csv("e", text),
                Err(SkybrushError::Empty { file }) if file == "e"
            ));
        }
    }

    #[test]
    fn zip_without_csv_is_refused() {
        let zip = raw_zip(&[
            ("readme.txt", b"hello"),
            ("folder/", b""),
            ("__MACOSX/._Drone 1.csv", b"\x00\x05\x16\x07"),
            (".hidden.csv", b"0,0,0,0\n"),
        ]);
        let err = read_zip_bytes(&zip, "empty.zip").unwrap_err();
        assert!(
            matches!(&err, SkybrushError::NoCsv { file } if file == "empty.zip"),
            "{err:?}"
        );
        let err = read_zip_bytes(b"PK not really", "junk.zip").unwrap_err();
        assert!(
            matches!(&err, SkybrushError::NotZip { file, .. } if file == "junk.zip"),
            "{err:?}"
        );
    }

    #[test]
    fn subfolders_and_junk_are_handled() {
        let zip = raw_zip(&[
            ("show/", b""),
            ("show/Drone 10.csv", b"0,1,1,1\n"),
            ("show/Drone 9.CSV", b"0,2,2,2\n"),
            ("__MACOSX/show/._Drone 9.csv", b"\x00\x05\x16\x07junk"),
            ("show/.DS_Store", b"\x00\x00"),
            ("notes.txt", b"not a drone"),
        ]);
        let drones = read_zip_bytes(&zip, "show.zip").unwrap();
        let names: Vec<_> = drones.iter().map(|d| d.name.as_str()).collect();
        assert_eq!(names, ["Drone 9", "Drone 10"]);
    }

    #[test]
    fn duplicate_names_are_refused() {
        let zip = raw_zip(&[
            ("a/Drone 1.csv", b"0,0,0,0\n"),
            ("b/Drone 1.csv", b"0,0,0,0\n"),
        ]);
        let err = read_zip_bytes(&zip, "dup.zip").unwrap_err();
        match &err {
            SkybrushError::DuplicateName {
                file,
                name,
                first,
                second,
            } => assert_eq!(
                (
                    file.as_str(),
                    name.as_str(),
                    first.as_str(),
                    second.as_str()
                ),
                ("dup.zip", "Drone 1", "a/Drone 1.csv", "b/Drone 1.csv")
            ),
            other => panic!("{other:?}"),
        }
        let err = zip_bytes(&[drone("x", 1), drone("x", 2)]).unwrap_err();
        assert!(
            matches!(err, SkybrushError::DuplicateName { .. }),
            "{err:?}"
        );
    }

    #[test]
    fn over_cap_entry_is_refused_by_declared_size() {
        let body: String = (0..200)
            .map(|i| format!("{:07},0,0,0\n", i * 250))
            .collect();
        let zip = raw_zip(&[("big.csv", body.as_bytes())]);
        let limits = ReadLimits {
            max_entry_bytes: 1000,
            ..ReadLimits::default()
        };
        let err = read_zip_bytes_with(&zip, "big.zip", &limits).unwrap_err();
        match &err {
            SkybrushError::TooLarge {
                file,
                what,
                found,
                limit,
            } => {
                assert_eq!(file, "big.zip:big.csv");
                assert_eq!((*what, *found, *limit), (Limit::EntryBytes, 2800, 1000));
            }
            other => panic!("{other:?}"),
        }
        assert!(err.to_string().contains("over the cap of 1000"), "{err}");
        // The same file with the default cap is fine.
        assert_eq!(
            read_zip_bytes(&zip, "big.zip").unwrap()[0].times_ms.len(),
            200
        );
    }

    /// Overwrites the uncompressed-size field of every local and central header.
    fn lie_about_size(zip: &mut [u8], size: u32) {
        for i in 0..zip.len().saturating_sub(30) {
            let offset = match &zip[i..i + 4] {
                b"PK\x03\x04" => 22,
                b"PK\x01\x02" => 24,
                _ => continue,
            };
            zip[i + offset..i + offset + 4].copy_from_slice(&size.to_le_bytes());
        }
    }

    #[test]
    fn lying_headers_do_not_get_past_the_caps() {
        // 4 MiB of text that deflates to a few KiB, declared as 10 bytes.
        let body = vec![b'0'; 4 << 20];
        let mut zip = raw_zip(&[("bomb.csv", &body)]);
        assert!(zip.len() < 64 << 10);
        lie_about_size(&mut zip, 10);
        let limits = ReadLimits {
            max_entry_bytes: 1 << 20,
            ..ReadLimits::default()
        };
        let err = read_zip_bytes_with(&zip, "bomb.zip", &limits).unwrap_err();
        match &err {
            // Either we stop at the cap or the zip crate stops at the declared size.
            SkybrushError::TooLarge {
                what: Limit::EntryBytes,
                found,
                ..
            } => assert_eq!(*found, (1 << 20) + 1),
            SkybrushError::BadEntry { file, .. } => assert_eq!(file, "bomb.zip:bomb.csv"),
            other => panic!("{other:?}"),
        }
        // Declared far larger than the cap: refused before decompressing.
        let mut zip = raw_zip(&[("huge.csv", b"0,0,0,0\n")]);
        lie_about_size(&mut zip, u32::MAX - 1);
        let err = read_zip_bytes(&zip, "huge.zip").unwrap_err();
        assert!(
            matches!(err, SkybrushError::TooLarge { what: Limit::EntryBytes, found, .. } if found == u64::from(u32::MAX - 1)),
            "{err:?}"
        );
    }

    #[test]
    fn total_entries_lines_and_rows_caps() {
        let zip = raw_zip(&[("a.csv", b"0,0,0,0\n"), ("b.csv", b"0,0,0,0\n250,0,0,0\n")]);
        let total = ReadLimits {
            max_total_bytes: 20,
            ..ReadLimits::default()
        };
        let err = read_zip_bytes_with(&zip, "t.zip", &total).unwrap_err();
        assert!(
            matches!(
                err,
                SkybrushError::TooLarge {
                    what: Limit::TotalBytes,
                    found: 26,
                    limit: 20,
                    ..
                }
            ),
            "{err:?}"
        );
        let entries = ReadLimits {
            max_entries: 1,
            ..ReadLimits::default()
        };
        let err = read_zip_bytes_with(&zip, "t.zip", &entries).unwrap_err();
        assert!(
            matches!(
                err,
                SkybrushError::TooLarge {
                    what: Limit::Entries,
                    found: 2,
                    limit: 1,
                    ..
                }
            ),
            "{err:?}"
        );
        let rows = ReadLimits {
            max_rows: 1,
            ..ReadLimits::default()
        };
        let err = read_zip_bytes_with(&zip, "t.zip", &rows).unwrap_err();
        assert!(
            matches!(&err, SkybrushError::TooLarge { what: Limit::Rows, file, .. } if file == "t.zip:b.csv"),
            "{err:?}"
        );
        let long = format!("0,0,0,{}\n", "1".repeat(5000));
        let err = parse_drone_csv("long", &long).unwrap_err();
        assert!(
            matches!(
                err,
                SkybrushError::TooLarge {
                    what: Limit::LineBytes { line: 1 },
                    found: 5006,
                    limit: 4096,
                    ..
                }
            ),
            "{err:?}"
        );
    }

    #[test]
    fn not_utf8_names_the_line() {
        let zip = raw_zip(&[("a.csv", b"0,0,0,0\n250,\xff,0,0\n")]);
        let (file, line, _) = bad_row(read_zip_bytes(&zip, "u.zip"));
        assert_eq!((file.as_str(), line), ("u.zip:a.csv", 2));
    }

    #[test]
    fn writer_refuses_what_the_reader_would_refuse() {
        let mut cases = Vec::new();
        for name in ["", ".hidden", "a/b", "a\\b", "tab\tname", &"n".repeat(252)] {
            cases.push(SampledDrone {
                name: name.to_owned(),
                ..drone("x", 1)
            });
        }
        cases.push(drone("empty", 0));
        let mut d = drone("back", 3);
        d.times_ms[2] = 250;
        cases.push(d);
        let mut d = drone("nan", 2);
        d.positions[1][0] = f64::NAN;
        cases.push(d);
        let mut d = drone("short", 2);
        d.colours.pop();
        cases.push(d);
        for case in cases {
            let err = zip_bytes(std::slice::from_ref(&case)).unwrap_err();
            assert!(
                matches!(err, SkybrushError::InvalidDrone { .. }),
                "{case:?}: {err:?}"
            );
        }
        assert!(matches!(zip_bytes(&[]), Err(SkybrushError::NoCsv { .. })));
    }

    #[test]
    fn write_zip_is_atomic() {
        let dir = temp_dir("atomic");
        let path = dir.join("show.zip");
        let drones = vec![drone("Drone 1", 3), drone("Drone 2", 2)];
        write_zip(&path, &drones).unwrap();
        assert_eq!(fs::read(&path).unwrap(), zip_bytes(&drones).unwrap());
        assert_eq!(read_zip(&path).unwrap(), drones);
        // A refused write leaves the old file and no temporary behind.
        let before = fs::read(&path).unwrap();
        assert!(write_zip(&path, &[drone("bad", 0)]).is_err());
        assert_eq!(fs::read(&path).unwrap(), before);
        let new_path = dir.join("never.zip");
        assert!(write_zip(&new_path, &[drone("a", 1), drone("a", 1)]).is_err());
        assert!(!new_path.exists());
        // Writing into a missing folder fails with an Io error naming the path.
        let missing = dir.join("no/such/dir/show.zip");
        let err = write_zip(&missing, &drones).unwrap_err();
        assert!(matches!(&err, SkybrushError::Io { .. }), "{err:?}");
        let listing: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(listing, ["show.zip"]);
        let err = read_zip(&dir.join("absent.zip")).unwrap_err();
        assert!(err.to_string().contains("absent.zip"), "{err}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn hundred_thousand_drones_round_trip() {
        let drones: Vec<_> = (1..=100_001)
            .map(|i| SampledDrone {
                name: format!("Drone {i}"),
                times_ms: vec![0],
                positions: vec![[i as f64 / 1000.0, 0.0, 0.0]],
                colours: vec![[1, 2, 3]],
            })
            .collect();
        let bytes = zip_bytes(&drones).unwrap();
        let back = read_zip_bytes(&bytes, "many.zip").unwrap();
        assert_eq!(back.len(), drones.len());
        assert_eq!(back, drones);
    }

    #[test]
    fn natural_order() {
        let mut names = vec![
            "Drone 10", "Drone 2", "Drone 1", "drone 3", "Drone 01", "Drone", "10", "9", "",
            "a10b", "a9c", "a9b", "Drone 2a", "Drone 2 ",
        ];
        names.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(
            names,
            [
                "", "9", "10", "Drone", "Drone 01", "Drone 1", "Drone 2", "Drone 2 ", "Drone 2a",
                "Drone 10", "a9b", "a9c", "a10b", "drone 3"
            ]
        );
        assert_eq!(
            natural_cmp("x99999999999999999999999", "x100000000000000000000000"),
            Ordering::Less
        );
        assert_eq!(natural_cmp("Drone 7", "Drone 7"), Ordering::Equal);
    }

    #[test]
    fn formation_csv() {
        let text = "Name,x_m,y_m,z_m,Red,Green,Blue\r\n\"Drone, 1\",1.5,-2,3,255,0,0\r\n\r\nDrone 2,0,0,10,0,0,255\r\n";
        let points = parse_formation_csv("f.csv", text).unwrap();
        assert_eq!(
            points,
            [
                FormationPoint {
                    name: "Drone, 1".into(),
                    position: [1.5, -2.0, 3.0],
                    colour: Some([255, 0, 0])
                },
                FormationPoint {
                    name: "Drone 2".into(),
                    position: [0.0, 0.0, 10.0],
                    colour: Some([0, 0, 255])
                },
            ]
        );
        let plain = parse_formation_csv("g.csv", "p1,0,0,1\np2,1,0,1\n").unwrap();
        assert_eq!(plain[1].colour, None);
        let bad = |text: &str| match parse_formation_csv("h.csv", text) {
            Err(SkybrushError::BadRow {
                file,
                line,
                message,
            }) => {
                assert_eq!(file, "h.csv");
                (line, message)
            }
            other => panic!("{other:?}"),
        };
        let (line, message) = bad("name,x,y,z\na,0,0,0\n\na,1,1,1\n");
        assert_eq!(line, 4);
        assert!(message.contains("already used on line 2"), "{message}");
        assert_eq!(bad("a,0,0,0\nb,0,0\n").0, 2);
        assert!(bad("a,0,0,0,1,2,999\n").1.contains("Blue `999`"));
        assert!(bad(",0,0,0\n").1.contains("empty name"));
        assert!(matches!(
            parse_formation_csv("e.csv", "Name,x_m\n"),
            Err(SkybrushError::Empty { .. })
        ));
    }

    fn arb_show() -> impl Strategy<Value = Vec<SampledDrone>> {
        let sample = (
            1u64..5000,
            prop::array::uniform3(-2000.0f64..2000.0),
            prop::array::uniform3(any::<u8>()),
        );
        let drone = (prop::collection::vec(sample, 1..40), 0u64..100_000);
        prop::collection::btree_map(1u32..100_000, drone, 1..12).prop_map(|map| {
            map.into_iter()
                .map(|(id, (samples, start))| {
                    let mut t = start;
                    let mut d = SampledDrone {
                        name: format!("Drone {id}"),
                        times_ms: Vec::new(),
                        positions: Vec::new(),
                        colours: Vec::new(),
                    };
                    for (dt, p, c) in samples {
                        t += dt;
                        d.times_ms.push(t);
                        d.positions.push(p);
                        d.colours.push(c);
                    }
                    d
                })
                .collect()
        })
    }

    proptest! {
        /// Property "round trip": for any show, write → read → write is byte-identical,
        /// the second read gives the first read's samples, times and colours are exact,
        /// positions are within half a millimetre, and drones come back in natural order.
        #[test]
        fn round_trip(show in arb_show()) {
            let first = zip_bytes(&show).unwrap();
            let read = read_zip_bytes(&first, "p").unwrap();
            let second = zip_bytes(&read).unwrap();
            prop_assert_eq!(&first, &second);
            prop_assert_eq!(&read_zip_bytes(&second, "p").unwrap(), &read);
            let mut expected: Vec<&SampledDrone> = show.iter().collect();
            expected.sort_by(|a, b| natural_cmp(&a.name, &b.name));
            prop_assert_eq!(read.len(), expected.len());
            for (got, want) in read.iter().zip(expected) {
                prop_assert_eq!(&got.name, &want.name);
                prop_assert_eq!(&got.times_ms, &want.times_ms);
                prop_assert_eq!(&got.colours, &want.colours);
                for (g, w) in got.positions.iter().zip(&want.positions) {
                    for k in 0..3 {
                        prop_assert!((g[k] - w[k]).abs() <= 0.0005 + 1e-9, "{} vs {}", g[k], w[k]);
                    }
                }
            }
        }

        /// Property "natural order is a total order": antisymmetric, Equal only for
        /// equal strings, and transitive on triples.
        #[test]
        fn natural_cmp_is_total(a in "[a0-2 ]{0,6}", b in "[a0-2 ]{0,6}", c in "[a0-2 ]{0,6}") {
            prop_assert_eq!(natural_cmp(&a, &b), natural_cmp(&b, &a).reverse());
            prop_assert_eq!(natural_cmp(&a, &b) == Ordering::Equal, a == b);
            if natural_cmp(&a, &b) != Ordering::Greater && natural_cmp(&b, &c) != Ordering::Greater {
                prop_assert_ne!(natural_cmp(&a, &c), Ordering::Greater);
            }
        }

        /// Property "the parser never panics": arbitrary text gives Ok or an error.
        #[test]
        fn parser_total(text in "[0-9a-z,.\"\r\n -]{0,200}") {
            let _ = parse_drone_csv("fuzz", &text);
            let _ = parse_formation_csv("fuzz", &text);
        }
    }
}
