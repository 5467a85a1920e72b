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
//! A show too large to hold sampled ([`DroneSamples`], e.g. a [`ShowSamples`]) is
//! written streaming: each drone is sampled, formatted and compressed into the archive
//! in turn, a few drones per thread at once, giving the same bytes.
//!
//! **Static formation** (`Name,x_m,y_m,z_m,Red,Green,Blue`): one point per row, the
//! header (a first row whose first cell starts with `name`) and the colour columns
//! optional, names unique.
//!
//! Files: `csv` holds the cell and number parsing both formats share, `read` and `write`
//! the sampled show (drone CSVs and the ZIP archive), `formation` the static-formation CSV,
//! which needs neither `zip` nor the file system; this module holds the types, the errors,
//! the caps and the natural order of names.

use std::cmp::Ordering;
use std::fmt;
use std::io;

mod csv;
mod formation;
mod read;
mod write;

pub use formation::{FORMATION_HEADER, FormationPoint, parse_formation_csv};
pub use read::{parse_drone_csv, read_zip, read_zip_bytes, read_zip_bytes_with, read_zip_with};
pub use write::{
    DroneSamples, ShowSamples, format_drone_csv, validate_drone, validate_name, write_zip,
    write_zip_streamed, write_zip_to, zip_bytes,
};

/// Result of this module's operations.
pub type Result<T, E = SkybrushError> = std::result::Result<T, E>;

/// Header row the writer puts at the top of every drone CSV (Skybrush Studio's).
pub const CSV_HEADER: &str = "Time [msec],x [m],y [m],z [m],Red,Green,Blue";

/// Deflate level of the writer's entries (fixed, so the bytes are reproducible).
pub const DEFLATE_LEVEL: i64 = 2;

/// Decimals the writer keeps in coordinates: 3 (millimetres), trailing zeros trimmed.
/// Describes the fixed format; it is not a setting.
pub const POSITION_DECIMALS: u32 = 3;

/// Latest sample time read or written, ms (a day; the longest record shows last about
/// 20 minutes). A show is flown and checked over its whole duration, so the bound is
/// checked on every row, before anything samples the show.
pub const MAX_TIME_MS: u64 = 86_400_000;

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

pub use swarmshow_core::show::samples::SampledDrone;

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

#[cfg(test)]
mod tests {
    //! Contract: natural order compares digit runs by value and is a total order that is
    //! `Equal` only for equal strings.

    use super::*;
    use proptest::prelude::*;

    pub(super) const FIXTURE: &[u8] =
        include_bytes!("../../../../tests/fixtures/skybrush/skybrush_3drones.zip");

    pub(super) fn drone(name: &str, n: usize) -> SampledDrone {
        SampledDrone {
            name: name.into(),
            times_ms: (0..n as u64).map(|i| i * 250).collect(),
            positions: (0..n)
                .map(|i| [i as f64 * 0.5, -2.25, 1.0 + i as f64])
                .collect(),
            colours: (0..n).map(|i| [(i % 256) as u8, 0, 255]).collect(),
        }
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

    proptest! {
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
    }
}
