//! Writing a sampled show, deterministically: one drone's CSV, and the ZIP archive of them
//! in memory or atomically to a file. The writer refuses anything the reader would refuse.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::{self, BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use swarmshow_files::AtomicFile;

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, System, ZipWriter};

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

/// Writes [`zip_bytes`]' archive to `path` atomically, through
/// [`swarmshow_files::AtomicFile`]: into `<path>.partial`, flushed to disk, then renamed
/// over `path`. On any error the partial file is removed and `path` is left as it was
/// (absent, or its old file).
pub fn write_zip(path: &Path, drones: &[SampledDrone]) -> Result<()> {
    let origin = path.display().to_string();
    let io_error = |(at, source): (PathBuf, io::Error)| SkybrushError::Io {
        file: at.display().to_string(),
        reason: source,
    };
    // Validate before touching the disk.
    let ordered = checked_order(drones, &origin)?;
    let file = AtomicFile::create(path).map_err(io_error)?;
    let partial = file.partial().to_path_buf();
    let buffered = write_archive(BufWriter::new(file), &ordered, &origin)?;
    let file = buffered
        .into_inner()
        .map_err(|e| io_error((partial, e.into_error())))?;
    file.commit().map(|_| ()).map_err(io_error)
}

#[cfg(test)]
mod tests {
    //! Contract: the writer's format is Studio-like and deterministic, it refuses what the
    //! reader would refuse, writes atomically, and write → read → write is byte-identical
    //! with identical samples.

    use super::*;
    use crate::skybrush::tests::{FIXTURE, drone};
    use crate::skybrush::{read_zip, read_zip_bytes};
    use proptest::prelude::*;
    use std::fs;
    use zip::ZipArchive;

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
    }
}
