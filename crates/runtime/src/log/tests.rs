//! The log format's tests: records round-trip, and every damaged, cut, foreign or
//! old log is refused naming what is wrong.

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
        origin: LogOrigin::default(),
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

/// A log of three frames and an end record at `path`; the byte offset of each
/// record after the header.
fn three_frames(path: &Path, h: LogHeader) -> Vec<u64> {
    let mut r = Recorder::create(path, h).expect("create");
    for t in 0..3 {
        r.write(&Record::Frame(frame(t * 10))).expect("frame");
    }
    r.finish(30, 5).expect("finish");
    let bytes = std::fs::read(path).expect("read");
    let mut at = vec![12u64];
    while let Some(&o) = at.last() {
        let o = o as usize;
        if o >= bytes.len() {
            at.pop();
            break;
        }
        let len = u32::from_le_bytes(bytes[o..o + 4].try_into().expect("4 bytes"));
        at.push((o + 8 + len as usize) as u64);
    }
    assert_eq!(at.len(), 5, "header, three frames, end");
    at.remove(0);
    at
}

#[test]
fn a_flipped_byte_in_a_record_is_refused_naming_the_record_and_its_offset() {
    let dir = scratch("flip");
    let path = dir.join("log.bin");
    let at = three_frames(&path, header(2));
    let whole = std::fs::read(&path).expect("read");
    // Every byte of the second frame (record 2), length and checksum included.
    for o in at[1]..at[2] {
        let mut bytes = whole.clone();
        bytes[o as usize] ^= 0x10;
        std::fs::write(&path, &bytes).expect("write");
        let err = RunLog::read(&path).expect_err("a flipped byte must be refused");
        match &err {
            LogError::Damaged {
                record,
                offset,
                after,
                ..
            } => {
                assert_eq!(
                    (*record, *offset, *after),
                    (2, at[1], Some((0, 0))),
                    "{err}"
                );
            }
            other => panic!("byte {o}: {other}"),
        }
        let text = err.to_string();
        assert!(
            text.contains(&format!("record 2 at byte {}", at[1]))
                && text.contains("of tick 0")
                && text.contains("damaged"),
            "{text}"
        );
        assert!(
            !text.contains("Error {") && !text.contains("kind:"),
            "{text}"
        );
    }
    // A flipped payload byte is a checksum mismatch, said with both values.
    let mut bytes = whole.clone();
    bytes[at[1] as usize + 20] ^= 1;
    std::fs::write(&path, &bytes).expect("write");
    let text = RunLog::read(&path).expect_err("damaged").to_string();
    assert!(text.contains("checksum mismatch"), "{text}");
    // The streaming reader hands out the frames before the damage, then refuses.
    let mut reader = LogReader::open(&path).expect("header is whole");
    assert_eq!(
        reader.next_entry().expect("frame 0"),
        Entry::Frame(frame(0))
    );
    assert!(matches!(
        reader.next_entry(),
        Err(LogError::Damaged { record: 2, .. })
    ));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_log_cut_anywhere_is_refused_as_truncated() {
    let dir = scratch("truncated");
    let path = dir.join("log.bin");
    let at = three_frames(&path, header(2));
    let whole = std::fs::read(&path).expect("read");
    for cut in (at[0] as usize..whole.len()).step_by(7) {
        std::fs::write(&path, &whole[..cut]).expect("cut");
        let text = RunLog::read(&path).expect_err("cut short").to_string();
        assert!(
            text.contains("truncated") && text.contains("record"),
            "{cut}: {text}"
        );
    }
    // Bytes after the end record are damage too.
    let mut longer = whole.clone();
    longer.push(0);
    std::fs::write(&path, &longer).expect("write");
    let text = RunLog::read(&path).expect_err("trailing bytes").to_string();
    assert!(text.contains("after the end record"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_record_claiming_more_than_the_limit_is_refused_without_allocating_it() {
    let dir = scratch("limit");
    let path = dir.join("log.bin");
    let mut bytes = LOG_MAGIC.to_vec();
    bytes.extend_from_slice(&LOG_FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&u32::MAX.to_le_bytes());
    bytes.extend_from_slice(&[0; 64]);
    std::fs::write(&path, &bytes).expect("write");
    let text = LogReader::open(&path).expect_err("refused").to_string();
    assert!(
        text.contains("record 0 at byte 12") && text.contains("exceeds the limit"),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_version_2_log_gets_the_version_message() {
    let dir = scratch("v2");
    let path = dir.join("log.bin");
    let mut bytes = LOG_MAGIC.to_vec();
    bytes.extend_from_slice(&2u32.to_le_bytes());
    // A version-2 header record: bincode straight after the version, no framing.
    bytes.extend(
        bincode::serde::encode_to_vec(
            Record::End { ticks: 1, hash: 2 },
            bincode::config::standard(),
        )
        .expect("encode"),
    );
    std::fs::write(&path, &bytes).expect("write");
    let text = LogReader::open(&path).expect_err("refused").to_string();
    assert!(
        text.contains("log format 2")
            && text.contains(&format!("reads format {LOG_FORMAT_VERSION}")),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_log_foreign_to_its_run_directory_is_refused_naming_the_file() {
    let dir = scratch("foreign");
    std::fs::write(dir.join("scenario.toml"), "name = \"t\"\n").expect("scenario");
    std::fs::write(dir.join("plan.bin"), b"plan one").expect("plan");
    let mut h = header(2);
    h.origin = LogOrigin::of_run_dir(&dir).expect("origin");
    assert!(h.origin.scenario_toml.is_some() && h.origin.plan_bin.is_some());
    assert_eq!(h.origin.show_bin, None);
    three_frames(&dir.join("log.bin"), h);
    RunLog::read_run(&dir).expect("the log of this directory reads");

    let refused = |file: &str| {
        let err = RunLog::read_run(&dir).expect_err("foreign");
        let text = err.to_string();
        assert!(
            matches!(&err, LogError::Foreign { file: f, .. } if f == file),
            "{text}"
        );
        assert!(text.contains(file) && text.contains("log.bin"), "{text}");
        assert!(LogReader::open_run(&dir).is_err());
        text
    };
    std::fs::write(dir.join("plan.bin"), b"plan two").expect("plan");
    assert!(refused("plan.bin").contains("differs"));
    std::fs::write(dir.join("plan.bin"), b"plan one").expect("plan");
    std::fs::write(dir.join("show.bin"), b"a show").expect("show");
    assert!(refused("show.bin").contains("without one"));
    std::fs::remove_file(dir.join("show.bin")).expect("show");
    std::fs::remove_file(dir.join("scenario.toml")).expect("scenario");
    assert!(refused("scenario.toml").contains("missing"));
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
