//! Reading a sampled show: one drone's CSV, and the ZIP archive of them, within the
//! [`ReadLimits`] (see the parent module for what the reader accepts).

use std::collections::BTreeMap;
use std::fmt;
use std::io::{self, BufReader, Read, Seek};
use std::path::Path;

use zip::ZipArchive;

use super::csv::{
    check_columns, data_lines, parse_colour, parse_position, parse_time, split_cells,
};
use super::{Limit, ReadLimits, Result, SampledDrone, SkybrushError, natural_cmp};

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

/// Reads a Skybrush zipped-CSV show from a file, with default [`ReadLimits`];
/// drones in natural order of their names.
pub fn read_zip(path: &Path) -> Result<Vec<SampledDrone>> {
    read_zip_with(path, &ReadLimits::default())
}

/// A zip archive is opened as a regular file; what is read of it is bounded by the
/// [`ReadLimits`] of its entries, not by this.
const ZIP_FILE: swarmshow_files::InputLimit =
    swarmshow_files::InputLimit::new(u64::MAX, "a Skybrush zip");

/// [`read_zip`] with caller-chosen caps.
pub fn read_zip_with(path: &Path, limits: &ReadLimits) -> Result<Vec<SampledDrone>> {
    let origin = path.display().to_string();
    // A regular file only; the archive is read by seeking, within the entry caps of
    // `limits`, so the file itself needs no byte limit.
    let file = swarmshow_files::open_input(path, ZIP_FILE)
        .map_err(|e| {
            if e.is_refused() {
                SkybrushError::BadEntry {
                    file: origin.clone(),
                    message: e.reason(),
                }
            } else {
                SkybrushError::Io {
                    file: origin.clone(),
                    reason: e.into_io_error(),
                }
            }
        })?
        .into_file();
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

#[cfg(test)]
mod tests {
    //! Contract: the reader accepts what Skybrush Studio writes (fixture written by
    //! Python's zipfile the way Studio's exporter does), every refusal names the file
    //! (and line), caps hold against lying headers, and the parsers never panic.

    use super::*;
    use crate::skybrush::tests::{FIXTURE, drone};
    use crate::skybrush::{MAX_TIME_MS, parse_formation_csv, zip_bytes};
    use proptest::prelude::*;
    use std::io::Write;
    use zip::write::SimpleFileOptions;
    use zip::{CompressionMethod, ZipWriter};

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

    /// A sample after [`MAX_TIME_MS`] is refused on its own row, naming the file, the
    /// line and the bound, whatever comes after it: the reader returns before the
    /// show exists, so nothing can sample it over its duration.
    #[test]
    fn sample_after_a_day_is_refused_on_its_row() {
        for t in [MAX_TIME_MS + 1, 10 * MAX_TIME_MS, u64::MAX] {
            let text = format!("0,0,0,0\n1000,0,0,5\n{t},0,0,0\n2,0,0,0\n");
            let (file, line, message) = bad_row(parse_drone_csv("Drone 1", &text));
            assert_eq!((file.as_str(), line), ("Drone 1", 3));
            assert!(message.contains(&MAX_TIME_MS.to_string()), "{message}");
        }
        let at_bound = format!("0,0,0,0\n{MAX_TIME_MS},0,0,0\n");
        assert!(parse_drone_csv("Drone 1", &at_bound).is_ok());
        let bytes = raw_zip(&[("Drone 1.csv", b"0,0,0,0\n999999999999999,0,0,0\n")]);
        let err = read_zip_bytes(&bytes, "far.zip").expect_err("refused");
        assert!(
            matches!(&err, SkybrushError::BadRow { line: 2, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("Drone 1"), "{err}");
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

    proptest! {
        /// Property "the parser never panics": arbitrary text gives Ok or an error.
        #[test]
        fn parser_total(text in "[0-9a-z,.\"\r\n -]{0,200}") {
            let _ = parse_drone_csv("fuzz", &text);
            let _ = parse_formation_csv("fuzz", &text);
        }
    }
}
