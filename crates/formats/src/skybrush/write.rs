//! Writing a sampled show, deterministically: one drone's CSV, and the ZIP archive of them
//! in memory or atomically to a file, from samples in memory or streamed from a show one
//! drone at a time ([`DroneSamples`]). The writer refuses anything the reader would refuse.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::{self, BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use swarmshow_core::show::{Show, sample_times_ms};
use swarmshow_core::workers::Workers;
use swarmshow_files::AtomicFile;

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, PreparedZipFile, System, ZipWriter};

use super::{
    CSV_HEADER, DEFLATE_LEVEL, Limit, MAX_ABS_COORD_M, MAX_ENTRIES, MAX_ENTRY_BYTES,
    MAX_NAME_BYTES, MAX_ROWS, MAX_TIME_MS, MAX_TOTAL_BYTES, Result, SampledDrone, SkybrushError,
    natural_cmp,
};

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
    out.push_str(itoa::Buffer::new().format(abs / 1000));
    let frac = abs % 1000;
    if frac != 0 {
        let digits = [frac / 100, frac / 10 % 10, frac % 10].map(|d| b'0' + d as u8);
        let keep = if digits[2] != b'0' {
            3
        } else if digits[1] != b'0' {
            2
        } else {
            1
        };
        out.push('.');
        for &d in &digits[..keep] {
            out.push(char::from(d));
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
        // itoa: the digits `Display` gives, without the `fmt` machinery.
        let mut digits = itoa::Buffer::new();
        out.push_str(digits.format(*t));
        out.push(',');
        push_coord(out, p[0]);
        out.push(',');
        push_coord(out, p[1]);
        out.push(',');
        push_coord(out, p[2]);
        for channel in c {
            out.push(',');
            out.push_str(digits.format(*channel));
        }
        out.push('\n');
    }
}

/// Checks that a drone can be written and read back unchanged: a name that is a
/// plain file name ([`validate_name`]); at least one sample and at most
/// [`MAX_ROWS`]; equally long vectors; strictly increasing times; finite
/// coordinates within [`MAX_ABS_COORD_M`].
pub fn validate_drone(drone: &SampledDrone) -> Result<()> {
    validate_name(&drone.name)?;
    let fail = |message: String| invalid(&drone.name, message);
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
    if let Some(&last) = drone.times_ms.last()
        && last > MAX_TIME_MS
    {
        return Err(fail(format!(
            "last sample at {last} ms, after the latest the reader accepts, {MAX_TIME_MS} ms"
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

/// Checks that a drone name is a plain file name the reader gives back: not empty,
/// no `/`, `\` or control characters, not starting with `.`, at most
/// [`MAX_NAME_BYTES`].
pub fn validate_name(name: &str) -> Result<()> {
    let fail = |message: String| invalid(name, message);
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
    Ok(())
}

fn invalid(name: &str, message: String) -> SkybrushError {
    SkybrushError::InvalidDrone {
        file: format!("{name}.csv"),
        name: name.to_owned(),
        message,
    }
}

/// A show the writer takes one drone at a time ([`write_zip_to`],
/// [`write_zip_streamed`]): each drone is sampled when its turn comes, formatted,
/// compressed into the archive and dropped, so the whole show's samples are never held
/// at once. `Sync`, because drones are sampled on the threads of the caller's
/// [`Workers`].
pub trait DroneSamples: Sync {
    /// Number of drones.
    fn drones(&self) -> usize;
    /// Name of drone i (0 ≤ i < `drones()`), known before it is sampled: the entries
    /// are written in natural order of the names.
    fn name(&self, i: usize) -> &str;
    /// The samples of drone i, named [`DroneSamples::name`].
    fn sample(&self, i: usize) -> Cow<'_, SampledDrone>;
}

/// Drones already sampled, in memory.
impl DroneSamples for [SampledDrone] {
    fn drones(&self) -> usize {
        self.len()
    }
    fn name(&self, i: usize) -> &str {
        &self[i].name
    }
    fn sample(&self, i: usize) -> Cow<'_, SampledDrone> {
        Cow::Borrowed(&self[i])
    }
}

/// A [`Show`] sampled every 1/fps s from 0 to its end, plus the last instant
/// ([`sample_times_ms`]), drone by drone: [`Show::to_samples`] one drone at a time.
#[derive(Debug, Clone)]
pub struct ShowSamples<'a> {
    show: &'a Show,
    times_ms: Vec<u64>,
}

impl<'a> ShowSamples<'a> {
    /// `show` sampled at `fps` frames per second.
    pub fn new(show: &'a Show, fps: f64) -> Self {
        Self {
            show,
            times_ms: sample_times_ms(show.duration_s, fps),
        }
    }

    /// The sample times of every drone, ms.
    pub fn times_ms(&self) -> &[u64] {
        &self.times_ms
    }
}

impl DroneSamples for ShowSamples<'_> {
    fn drones(&self) -> usize {
        self.show.drones.len()
    }
    fn name(&self, i: usize) -> &str {
        &self.show.drones[i].name
    }
    fn sample(&self, i: usize) -> Cow<'_, SampledDrone> {
        Cow::Owned(self.show.sample_drone(i, &self.times_ms))
    }
}

/// Checks the names (`check(i)` on each drone, in drone order, and unique names) and
/// what the reader's default caps allow; returns the drone indices in natural order of
/// their names.
fn checked_order<S: DroneSamples + ?Sized>(
    show: &S,
    origin: &str,
    check: impl Fn(usize) -> Result<()>,
) -> Result<Vec<usize>> {
    let n = show.drones();
    if n == 0 {
        return Err(SkybrushError::NoCsv {
            file: origin.to_owned(),
        });
    }
    if n > MAX_ENTRIES {
        return Err(SkybrushError::TooLarge {
            file: origin.to_owned(),
            what: Limit::Entries,
            found: n as u64,
            limit: MAX_ENTRIES as u64,
        });
    }
    let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
    for i in 0..n {
        check(i)?;
        if let Some(first) = seen.insert(show.name(i), i) {
            return Err(SkybrushError::DuplicateName {
                file: origin.to_owned(),
                name: show.name(i).to_owned(),
                first: format!("drone {first}"),
                second: format!("drone {i}"),
            });
        }
    }
    let mut ordered: Vec<usize> = (0..n).collect();
    ordered.sort_by(|&a, &b| natural_cmp(show.name(a), show.name(b)));
    Ok(ordered)
}

/// Drones sampled, formatted and compressed per job of a batch: enough to keep the
/// threads busy, few enough that a batch's compressed entries stay small (about 45 kB
/// each for a 20-minute drone at 4 fps).
const DRONES_PER_JOB: usize = 4;

/// Everything that could vary between runs or machines is fixed: timestamp (1980-01-01
/// 00:00, the DOS epoch), host system, permissions, level.
fn entry_options() -> SimpleFileOptions {
    SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        // miniz_oxide level 2: 8x faster than level 6 on these rows (64 vs 7 MB/s of
        // CSV) for an archive 4 % larger.
        .compression_level(Some(DEFLATE_LEVEL))
        .last_modified_time(DateTime::default())
        .system(System::Unix)
        .unix_permissions(0o644)
}

/// One drone's entry, compressed; `None` when its CSV is over the reader's cap of an
/// entry (refused in order, with the running total).
struct Compressed {
    entry: String,
    name: String,
    csv_bytes: u64,
    file: Option<PreparedZipFile>,
}

/// Drone i sampled, checked (unless `checked` already), formatted and compressed.
fn compress_drone<S: DroneSamples + ?Sized>(
    show: &S,
    i: usize,
    checked: bool,
    origin: &str,
) -> Result<Compressed> {
    let drone = show.sample(i);
    let name = show.name(i);
    if !checked {
        validate_drone(&drone)?;
        if drone.name != name {
            return Err(invalid(
                name,
                format!("its samples are named `{}`", drone.name),
            ));
        }
    }
    let mut text = String::new();
    push_drone_csv(&mut text, &drone);
    drop(drone);
    let entry = format!("{name}.csv");
    let csv_bytes = text.len() as u64;
    let file = if csv_bytes > MAX_ENTRY_BYTES {
        None
    } else {
        Some(
            PreparedZipFile::from_data(&entry, entry_options(), text.as_bytes())
                .map_err(|e| zip_error(origin, e))?,
        )
    };
    Ok(Compressed {
        entry,
        name: name.to_owned(),
        csv_bytes,
        file,
    })
}

fn zip_error(origin: &str, e: zip::result::ZipError) -> SkybrushError {
    match e {
        zip::result::ZipError::Io(source) => SkybrushError::Io {
            file: origin.to_owned(),
            reason: source,
        },
        other => SkybrushError::Io {
            file: origin.to_owned(),
            reason: io::Error::other(other),
        },
    }
}

/// Writes the archive of `show`'s drones in `ordered` order: batches of drones are
/// sampled, formatted and compressed on `workers`, then appended in order, so only a
/// batch is held at once and the bytes do not depend on the threads. `checked`: the
/// samples were validated already.
fn write_archive<W: Write + Seek, S: DroneSamples + ?Sized>(
    writer: W,
    show: &S,
    ordered: &[usize],
    checked: bool,
    origin: &str,
    workers: Workers<'_>,
) -> Result<W> {
    let mut zip = ZipWriter::new(writer);
    let mut total: u64 = 0;
    let batch = workers.threads() * DRONES_PER_JOB;
    for drones in ordered.chunks(batch) {
        let compressed = workers.map(drones.len(), |k| {
            compress_drone(show, drones[k], checked, origin)
        });
        for c in compressed {
            let c = c?;
            total = total.saturating_add(c.csv_bytes);
            let file = match c.file {
                Some(file) if total <= MAX_TOTAL_BYTES => file,
                _ => {
                    return Err(SkybrushError::InvalidDrone {
                        file: c.entry,
                        name: c.name,
                        message: format!(
                            "its CSV ({} bytes, {total} so far) is over the reader's caps \
                             ({MAX_ENTRY_BYTES} per entry, {MAX_TOTAL_BYTES} in all)",
                            c.csv_bytes
                        ),
                    });
                }
            };
            zip.add_prepared_file(file)
                .map_err(|e| zip_error(origin, e))?;
        }
    }
    zip.finish().map_err(|e| zip_error(origin, e))
}

/// The bytes of a Skybrush zipped-CSV show: deterministic (same drones, same bytes),
/// entries `<name>.csv` at the root in natural order of the names. Refuses invalid
/// drones ([`validate_drone`]), duplicate names and an empty show.
pub fn zip_bytes(drones: &[SampledDrone]) -> Result<Vec<u8>> {
    let ordered = checked_order(drones, "(in memory)", |i| validate_drone(&drones[i]))?;
    let cursor = write_archive(
        io::Cursor::new(Vec::new()),
        drones,
        &ordered,
        true,
        "(in memory)",
        Workers::Here,
    )?;
    Ok(cursor.into_inner())
}

/// Writes [`zip_bytes`]' archive to `path` atomically, through
/// [`swarmshow_files::AtomicFile`]: into `<path>.partial`, flushed to disk, then renamed
/// over `path`. On any error the partial file is removed and `path` is left as it was
/// (absent, or its old file).
pub fn write_zip(path: &Path, drones: &[SampledDrone]) -> Result<()> {
    let origin = path.display().to_string();
    // Validate before touching the disk.
    let ordered = checked_order(drones, &origin, |i| validate_drone(&drones[i]))?;
    write_file(path, drones, &ordered, true, Workers::Here)
}

/// The archive [`zip_bytes`] would give for the drones of `show`, written into
/// `writer` one drone at a time on `workers` (the same bytes on any): the names are
/// checked first ([`validate_name`], unique), each drone's samples as it is written
/// ([`validate_drone`]). Memory: a few drones per thread, and what `writer` keeps.
/// `origin` names the destination in errors.
pub fn write_zip_to<W: Write + Seek, S: DroneSamples + ?Sized>(
    writer: W,
    show: &S,
    origin: &str,
    workers: Workers<'_>,
) -> Result<W> {
    let ordered = checked_order(show, origin, |i| validate_name(show.name(i)))?;
    write_archive(writer, show, &ordered, false, origin, workers)
}

/// [`write_zip_to`] into `path`, atomically as [`write_zip`]: the archive grows at
/// `<path>.partial` and takes its name only once complete and on disk. A drone refused
/// midway (or any error) removes the partial file and leaves `path` as it was; names
/// are checked before the disk is touched.
pub fn write_zip_streamed<S: DroneSamples + ?Sized>(
    path: &Path,
    show: &S,
    workers: Workers<'_>,
) -> Result<()> {
    let origin = path.display().to_string();
    let ordered = checked_order(show, &origin, |i| validate_name(show.name(i)))?;
    write_file(path, show, &ordered, false, workers)
}

fn write_file<S: DroneSamples + ?Sized>(
    path: &Path,
    show: &S,
    ordered: &[usize],
    checked: bool,
    workers: Workers<'_>,
) -> Result<()> {
    let origin = path.display().to_string();
    let io_error = |(at, source): (PathBuf, io::Error)| SkybrushError::Io {
        file: at.display().to_string(),
        reason: source,
    };
    let file = AtomicFile::create(path).map_err(io_error)?;
    let partial = file.partial().to_path_buf();
    let buffered = write_archive(
        BufWriter::new(file),
        show,
        ordered,
        checked,
        &origin,
        workers,
    )?;
    let file = buffered
        .into_inner()
        .map_err(|e| io_error((partial, e.into_error())))?;
    file.commit().map(|_| ()).map_err(io_error)
}

#[cfg(test)]
mod tests {
    //! Contract: the writer's format is Studio-like and deterministic, it refuses what the
    //! reader would refuse, writes atomically, and write → read → write is byte-identical
    //! with identical samples; the streamed writer gives the bytes of the whole-file
    //! writer it replaced (`whole_file_zip`), on any number of threads, and a drone refused
    //! midway leaves nothing behind.

    use super::*;
    use crate::skybrush::tests::{FIXTURE, drone};
    use crate::skybrush::{read_zip, read_zip_bytes};
    use proptest::prelude::*;
    use std::fs;
    use swarmshow_core::show::design::{Design, FormationFiles, compile};
    use swarmshow_core::show::storyboard::Storyboard;
    use zip::ZipArchive;

    /// A coordinate as the whole-file writer formatted it (`write!` of the whole
    /// metres, then the trimmed millimetre digits).
    fn whole_file_coord(out: &mut String, x: f64) {
        let mm = (x * 1000.0).round();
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

    /// A drone's CSV as the whole-file writer formatted it.
    fn whole_file_csv(out: &mut String, drone: &SampledDrone) {
        out.clear();
        out.push_str(CSV_HEADER);
        out.push('\n');
        for ((t, p), c) in drone
            .times_ms
            .iter()
            .zip(&drone.positions)
            .zip(&drone.colours)
        {
            let _ = write!(out, "{t},");
            whole_file_coord(out, p[0]);
            out.push(',');
            whole_file_coord(out, p[1]);
            out.push(',');
            whole_file_coord(out, p[2]);
            let _ = writeln!(out, ",{},{},{}", c[0], c[1], c[2]);
        }
    }

    /// The whole-file writer as it was before the streamed one: every drone's CSV
    /// (formatted with `write!`) through `ZipWriter::start_file` and `write_all`, in
    /// natural order. The reference the streamed writer's bytes are compared with.
    fn whole_file_zip(drones: &[SampledDrone]) -> Vec<u8> {
        let mut ordered: Vec<&SampledDrone> = drones.iter().collect();
        ordered.sort_by(|a, b| natural_cmp(&a.name, &b.name));
        let options = SimpleFileOptions::default()
            .compression_method(CompressionMethod::Deflated)
            .compression_level(Some(DEFLATE_LEVEL))
            .last_modified_time(DateTime::default())
            .system(System::Unix)
            .unix_permissions(0o644);
        let mut zip = ZipWriter::new(io::Cursor::new(Vec::new()));
        let mut text = String::new();
        for drone in ordered {
            whole_file_csv(&mut text, drone);
            zip.start_file(format!("{}.csv", drone.name), options)
                .unwrap();
            zip.write_all(text.as_bytes()).unwrap();
        }
        zip.finish().unwrap().into_inner()
    }

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    }

    /// `config/shows/small.toml` designed: 16 drones, three formations, about 75 s.
    fn small_show() -> Show {
        let text = include_str!("../../../../config/shows/small.toml");
        let board = Storyboard::from_toml(text, "small.toml").unwrap();
        let Design { show, .. } = compile(
            &board,
            &FormationFiles::new(),
            Workers::Here,
            &mut |_, _| {},
        )
        .unwrap();
        show
    }

    #[test]
    fn the_streamed_zip_of_a_show_is_the_whole_file_zip() {
        let show = small_show();
        for fps in [4.0, 25.0] {
            let whole = whole_file_zip(&show.to_samples(fps));
            assert_eq!(
                zip_bytes(&show.to_samples(fps)).unwrap(),
                whole,
                "{fps} fps"
            );
            let samples = ShowSamples::new(&show, fps);
            for threads in [1, 2, 3] {
                let pool = pool(threads);
                let streamed = write_zip_to(
                    io::Cursor::new(Vec::new()),
                    &samples,
                    "(test)",
                    Workers::Pool(&pool),
                )
                .unwrap()
                .into_inner();
                assert!(
                    streamed == whole,
                    "{fps} fps, {threads} threads: the streamed zip differs"
                );
            }
            let here = write_zip_to(io::Cursor::new(Vec::new()), &samples, "t", Workers::Here)
                .unwrap()
                .into_inner();
            assert!(here == whole, "{fps} fps on the calling thread");
        }
        let dir = temp_dir("streamed");
        let path = dir.join("show.zip");
        let pool = pool(2);
        write_zip_streamed(&path, &ShowSamples::new(&show, 4.0), Workers::Pool(&pool)).unwrap();
        let whole = whole_file_zip(&show.to_samples(4.0));
        assert!(fs::read(&path).unwrap() == whole);
        assert!(read_zip(&path).unwrap() == read_zip_bytes(&whole, "whole").unwrap());
        fs::remove_dir_all(&dir).unwrap();
    }

    /// Drones sampled on demand; drone `bad` comes out with times that go back.
    struct Lazy {
        names: Vec<String>,
        bad: Option<usize>,
        misnamed: Option<usize>,
    }

    impl DroneSamples for Lazy {
        fn drones(&self) -> usize {
            self.names.len()
        }
        fn name(&self, i: usize) -> &str {
            &self.names[i]
        }
        fn sample(&self, i: usize) -> Cow<'_, SampledDrone> {
            let mut d = drone(&self.names[i], 5);
            if self.bad == Some(i) {
                d.times_ms[3] = d.times_ms[2];
            }
            if self.misnamed == Some(i) {
                d.name = "someone else".into();
            }
            Cow::Owned(d)
        }
    }

    #[test]
    fn a_drone_refused_midway_leaves_the_old_file_and_no_partial() {
        let dir = temp_dir("midway");
        let path = dir.join("show.zip");
        let names: Vec<String> = (1..=40).map(|i| format!("Drone {i}")).collect();
        let good = Lazy {
            names: names.clone(),
            bad: None,
            misnamed: None,
        };
        let pool = pool(2);
        write_zip_streamed(&path, &good, Workers::Pool(&pool)).unwrap();
        let before = fs::read(&path).unwrap();
        let in_memory: Vec<SampledDrone> = (0..40).map(|i| good.sample(i).into_owned()).collect();
        assert!(before == whole_file_zip(&in_memory));
        for (bad, misnamed, what) in [
            (Some(30), None, "sample 3: time"),
            (None, Some(25), "named `someone else`"),
        ] {
            let show = Lazy {
                names: names.clone(),
                bad,
                misnamed,
            };
            let err = write_zip_streamed(&path, &show, Workers::Pool(&pool)).unwrap_err();
            let drone = format!("Drone {}", bad.or(misnamed).unwrap() + 1);
            assert!(
                matches!(&err, SkybrushError::InvalidDrone { name, message, .. }
                    if *name == drone && message.contains(what)),
                "{err:?}"
            );
            assert!(fs::read(&path).unwrap() == before, "the old file stands");
        }
        // Bad names are refused before the disk is touched.
        let mut dup = names.clone();
        dup[7] = "Drone 3".into();
        let show = Lazy {
            names: dup,
            bad: None,
            misnamed: None,
        };
        let never = dir.join("never.zip");
        let err = write_zip_streamed(&never, &show, Workers::Here).unwrap_err();
        assert!(
            matches!(err, SkybrushError::DuplicateName { .. }),
            "{err:?}"
        );
        let listing: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(listing, ["show.zip"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    fn temp_dir(test: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("skybrush-{test}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn fixture_round_trip_is_stable() {
        let drones = read_zip_bytes(FIXTURE, "fixture").unwrap();
        let first = zip_bytes(&drones).unwrap();
        assert!(first == whole_file_zip(&drones));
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
        // Over 65,535 entries: ZIP64 end records, the same as the whole-file writer's.
        assert!(bytes == whole_file_zip(&drones));
        let back = read_zip_bytes(&bytes, "many.zip").unwrap();
        assert_eq!(back.len(), drones.len());
        assert_eq!(back, drones);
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
        /// Property "round trip": for any show, the bytes are the whole-file writer's
        /// and write → read → write is byte-identical,
        /// the second read gives the first read's samples, times and colours are exact,
        /// positions are within half a millimetre, and drones come back in natural order.
        #[test]
        fn round_trip(show in arb_show()) {
            let first = zip_bytes(&show).unwrap();
            prop_assert!(first == whole_file_zip(&show), "not the whole-file writer's bytes");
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
    }
}
