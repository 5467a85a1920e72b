//! Contract (issue 24, logs and exit codes): every reader of a run directory —
//! `analyze`, `export`, `replay`, `view` — refuses a damaged `log.bin` with exit status 2 naming
//! the record and its byte offset, and writes no output that looks complete; it refuses
//! a `log.bin` copied from another run with exit status 2 naming the file of the
//! directory that does not match; `analyze` of an empty directory is bad input (2);
//! `replay` of a run whose `show.bin` or `plan.bin` is damaged exits 2 saying what is
//! wrong in words, never in Rust Debug text. Every child process runs under a watchdog
//! that kills it by PID and fails the test.

mod common;

use std::ffi::OsStr;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Longest any one `swarmshow` command of these tests may take (scaled by
/// `SWARMSHOW_TEST_TIME_SCALE`).
const DEADLINE: Duration = Duration::from_secs(60);

/// What a finished `swarmshow` command left: exit status, stdout, stderr.
struct Outcome {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

/// Run `swarmshow ARGS…`; kill it by PID and fail the test if it is still running
/// after [`DEADLINE`].
fn swarmshow<S: AsRef<OsStr>>(args: &[S]) -> Outcome {
    let mut child = Command::new(common::swarmshow_exe())
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("swarmshow starts");
    let drain = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut s = String::new();
            let _ = r.read_to_string(&mut s);
            s
        })
    };
    let out = drain(Box::new(child.stdout.take().expect("stdout")));
    let err = drain(Box::new(child.stderr.take().expect("stderr")));
    let limit = common::bound(DEADLINE);
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait for swarmshow") {
            break s;
        }
        if started.elapsed() > limit {
            let pid = child.id();
            let _ = child.kill();
            let _ = child.wait();
            panic!("watchdog: swarmshow (pid {pid}) still running after {limit:?}; killed it");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Outcome {
        code: status.code(),
        stdout: out.join().unwrap_or_default(),
        stderr: err.join().unwrap_or_default(),
    }
}

/// Fly the tiny scenario (200 ticks, every 10th logged) with `seed` into `dir/name`.
fn fly(dir: &Path, name: &str, seed: u64) -> PathBuf {
    let toml = dir.join(format!("{name}.toml"));
    std::fs::write(&toml, common::long_toml(200)).expect("scenario");
    fly_file(&toml, &dir.join(name), seed)
}

fn fly_file(toml: &Path, run: &Path, seed: u64) -> PathBuf {
    let o = swarmshow(&[
        OsStr::new("run"),
        toml.as_os_str(),
        OsStr::new("--out"),
        run.as_os_str(),
        OsStr::new("--seed"),
        OsStr::new(&seed.to_string()),
    ]);
    assert_eq!(o.code, Some(0), "the flight completes: {}", o.stderr);
    assert!(run.join("log.bin").is_file() && run.join("summary.json").is_file());
    run.to_path_buf()
}

/// The message is in words: no Rust Debug formatting of an error.
fn in_words(stderr: &str) {
    for debug in ["Error {", "kind:", "Io {", "UnexpectedEnd", "UnexpectedEof"] {
        assert!(!stderr.contains(debug), "Debug text `{debug}` in: {stderr}");
    }
}

/// The readers of a run directory, as command lines, with where `export` and `view`
/// write.
fn readers(run: &Path, export_to: &Path) -> Vec<(&'static str, Vec<PathBuf>)> {
    vec![
        ("analyze", vec!["analyze".into(), run.into()]),
        (
            "export",
            vec![
                "export".into(),
                run.into(),
                "--format".into(),
                "csv".into(),
                "-o".into(),
                export_to.join("flight.csv"),
            ],
        ),
        ("replay", vec!["replay".into(), run.into()]),
        (
            "view",
            vec![
                "view".into(),
                run.into(),
                "-o".into(),
                export_to.join("view.html"),
            ],
        ),
    ]
}

/// `dir` holds no file (it may be absent).
fn holds_nothing(dir: &Path) -> bool {
    std::fs::read_dir(dir).map_or(true, |mut d| d.next().is_none())
}

#[test]
fn a_flipped_byte_in_the_log_is_refused_by_every_reader_naming_the_record() {
    let id = common::run_id("flip");
    let dir = common::scratch(&id);
    let run = fly(&dir, "run", 1);
    let log = run.join("log.bin");
    let mut bytes = std::fs::read(&log).expect("log");
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0x01;
    std::fs::write(&log, &bytes).expect("damage the log");
    let out = dir.join("out");
    for (what, args) in readers(&run, &out) {
        let o = swarmshow(&args);
        assert_eq!(o.code, Some(2), "{what}: {}", o.stderr);
        assert!(
            o.stderr.contains("log.bin")
                && o.stderr.contains("record ")
                && o.stderr.contains(" at byte ")
                && o.stderr.contains("of tick ")
                && o.stderr.contains("damaged"),
            "{what} names the record: {}",
            o.stderr
        );
        in_words(&o.stderr);
        assert!(o.stdout.trim().is_empty(), "{what} printed: {}", o.stdout);
    }
    assert!(
        holds_nothing(&out),
        "export or view left files behind: {:?}",
        std::fs::read_dir(&out).map(|d| d.flatten().map(|e| e.file_name()).collect::<Vec<_>>())
    );
    assert!(
        !run.join("replay-sequential").exists(),
        "replay flew anyway"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_log_copied_from_another_run_is_refused_naming_the_file_that_differs() {
    let id = common::run_id("foreign");
    let dir = common::scratch(&id);
    let run = fly(&dir, "run", 1);
    let other = fly(&dir, "other", 2);
    std::fs::copy(other.join("log.bin"), run.join("log.bin")).expect("copy the log");
    let out = dir.join("out");
    for (what, args) in readers(&run, &out) {
        let o = swarmshow(&args);
        assert_eq!(o.code, Some(2), "{what}: {}", o.stderr);
        assert!(
            o.stderr.contains("not the log of this run directory")
                && o.stderr.contains("scenario.toml"),
            "{what} names the file: {}",
            o.stderr
        );
        in_words(&o.stderr);
    }
    assert!(
        holds_nothing(&out),
        "export or view wrote output for a foreign log"
    );
    assert!(
        !run.join("replay-sequential").exists(),
        "replay flew anyway"
    );

    // A plan changed after the flight is named too.
    std::fs::copy(other.join("log.bin"), run.join("log.bin")).expect("copy");
    std::fs::copy(other.join("scenario.toml"), run.join("scenario.toml")).expect("copy");
    let mut plan = std::fs::read(run.join("plan.bin")).expect("plan");
    plan.push(0);
    std::fs::write(run.join("plan.bin"), plan).expect("plan");
    let o = swarmshow(&[OsStr::new("analyze"), run.as_os_str()]);
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(o.stderr.contains("plan.bin"), "{}", o.stderr);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn analyze_of_an_empty_run_directory_is_bad_input() {
    let id = common::run_id("empty");
    let dir = common::scratch(&id);
    let o = swarmshow(&[OsStr::new("analyze"), dir.as_os_str()]);
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(o.stderr.contains("log.bin"), "{}", o.stderr);
    in_words(&o.stderr);
    // So is a log cut short.
    let run = fly(&dir, "run", 1);
    let bytes = std::fs::read(run.join("log.bin")).expect("log");
    std::fs::write(run.join("log.bin"), &bytes[..bytes.len() - 5]).expect("cut");
    let o = swarmshow(&[OsStr::new("analyze"), run.as_os_str()]);
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(o.stderr.contains("truncated"), "{}", o.stderr);
    in_words(&o.stderr);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn replay_of_a_damaged_plan_or_show_exits_2_in_words() {
    let id = common::run_id("replaydamage");
    let dir = common::scratch(&id);

    let run = fly(&dir, "run", 1);
    let plan = std::fs::read(run.join("plan.bin")).expect("plan");
    std::fs::write(run.join("plan.bin"), &plan[..plan.len() / 2]).expect("cut the plan");
    let o = swarmshow(&[OsStr::new("replay"), run.as_os_str()]);
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(
        o.stderr.contains("plan.bin") && o.stderr.contains("truncated"),
        "{}",
        o.stderr
    );
    in_words(&o.stderr);

    // A show run: three drones of the Skybrush fixture, a fifth of a second of it.
    let show = dir.join("show.toml");
    std::fs::write(
        &show,
        format!(
            "name = \"tinyshow\"\n[show]\nfile = \"{}\"\n[simulation]\nduration_s = 0.2\n\
             log_every = 10\n",
            common::repo()
                .join("tests/fixtures/skybrush/skybrush_3drones.zip")
                .display()
        ),
    )
    .expect("show scenario");
    let run = dir.join("show");
    let o = swarmshow(&[
        OsStr::new("run"),
        show.as_os_str(),
        OsStr::new("--out"),
        run.as_os_str(),
    ]);
    assert!(run.join("show.bin").is_file(), "{}", o.stderr);
    let bytes = std::fs::read(run.join("show.bin")).expect("show.bin");
    std::fs::write(run.join("show.bin"), &bytes[..bytes.len() - 9]).expect("cut the show");
    let o = swarmshow(&[OsStr::new("replay"), run.as_os_str()]);
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(
        o.stderr.contains("show.bin") && o.stderr.contains("truncated"),
        "{}",
        o.stderr
    );
    in_words(&o.stderr);
    let mut flipped = bytes.clone();
    flipped[8] ^= 0x40;
    std::fs::write(run.join("show.bin"), &flipped).expect("damage the show");
    let o = swarmshow(&[OsStr::new("replay"), run.as_os_str()]);
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(o.stderr.contains("show.bin"), "{}", o.stderr);
    in_words(&o.stderr);
    let _ = std::fs::remove_dir_all(&dir);
}
