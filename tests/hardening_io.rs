//! Contract (issue 24, deliverables 2 and 3), checked on the real `swarmshow` binary:
//!
//! - only regular files are read: a FIFO nobody writes to, or a symlink to `/dev/zero`,
//!   given as a storyboard, a scenario, a show zip, a CSV part or any file of a run
//!   directory, makes the command exit 2 at once with a message naming the path (each
//!   child has a watchdog: a hang is killed by PID and fails the test);
//! - no command writes over its inputs: an output path that is, aliases (symlink, hard
//!   link) or lies in what the command reads exits 2 naming both paths, and every input
//!   byte is unchanged afterwards; `replay` never writes into the run it replays.

mod common;

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

/// Longest a refused command may take on a quiet machine before the watchdog kills it.
const PROMPT: Duration = Duration::from_secs(30);

/// Run `swarmshow args…` in `cwd` (so default outputs stay in the scratch directory),
/// with a watchdog; returns the exit status and stderr.
fn swarmshow<S: AsRef<OsStr>>(cwd: &Path, args: &[S]) -> (Option<i32>, String) {
    let shown: Vec<String> = args
        .iter()
        .map(|a| a.as_ref().to_string_lossy().into_owned())
        .collect();
    let mut child = Command::new(common::swarmshow_exe())
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start swarmshow");
    let status = common::wait_child(
        &mut child,
        &format!("swarmshow {}", shown.join(" ")),
        PROMPT,
    );
    let mut err = String::new();
    use std::io::Read;
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut err);
    }
    (status.code(), err)
}

/// Make `path` a FIFO that nobody ever opens for writing.
fn fifo(path: &Path) {
    let _ = std::fs::remove_file(path);
    let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes()).expect("a path");
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(
        unsafe { libc::mkfifo(c.as_ptr(), 0o600) },
        0,
        "mkfifo {}",
        path.display()
    );
}

/// Make `path` a symlink to `/dev/zero`.
fn dev_zero(path: &Path) {
    let _ = std::fs::remove_file(path);
    std::os::unix::fs::symlink("/dev/zero", path).expect("symlink to /dev/zero");
}

/// Turns a path into one hostile kind of input.
type MakeHostile = fn(&Path);

/// The two hostile kinds of input, by name.
const HOSTILE: [(&str, MakeHostile); 2] = [("a FIFO", fifo), ("a /dev/zero symlink", dev_zero)];

/// Assert a refusal of a hostile input: exit 2, the path named, said not to be a
/// regular file.
fn assert_refused_input(what: &str, (code, err): (Option<i32>, String), path: &Path) {
    assert_eq!(code, Some(2), "{what}: {err}");
    assert!(
        err.contains(&*path.to_string_lossy()),
        "{what}: the message does not name {}: {err}",
        path.display()
    );
    assert!(err.contains("not a regular file"), "{what}: {err}");
    assert!(
        !err.contains("Error {") && !err.contains("kind:"),
        "{what}: Debug text: {err}"
    );
}

/// A storyboard of two drones whose one formation is the CSV part `part.csv`.
fn csv_storyboard(dir: &Path) -> PathBuf {
    std::fs::write(
        dir.join("part.csv"),
        "Name,x_m,y_m,z_m,Red,Green,Blue\nA,0,0,20,255,0,0\nB,6,0,20,0,0,255\n",
    )
    .expect("write the CSV part");
    let board = dir.join("board.toml");
    std::fs::write(
        &board,
        "name = \"csvshow\"\n[home]\nrows = 1\ncols = 2\nspacing_m = 6.0\n[[steps]]\n\
         kind = \"formation\"\nname = \"c\"\n[[steps.parts]]\nshape = \"csv\"\nfile = \"part.csv\"\n",
    )
    .expect("write the storyboard");
    board
}

/// Fly the tiny scenario for a few ticks into `dir/name`: a complete run directory.
fn tiny_run(dir: &Path, name: &str) -> PathBuf {
    let scenario = dir.join(format!("{name}.toml"));
    std::fs::write(&scenario, common::tiny_toml(40)).expect("write the scenario");
    let run = dir.join(name);
    let (code, err) = swarmshow(
        dir,
        &[
            OsStr::new("run"),
            scenario.as_os_str(),
            OsStr::new("--out"),
            run.as_os_str(),
        ],
    );
    assert_eq!(code, Some(0), "the tiny run: {err}");
    for f in ["scenario.toml", "plan.bin", "log.bin", "summary.json"] {
        assert!(run.join(f).is_file(), "the run has {f}");
    }
    run
}

/// Fly a two-drone show of one formation into `dir/name`: a show run directory, with
/// its `show.bin`.
fn tiny_show_run(dir: &Path, name: &str) -> PathBuf {
    std::fs::write(
        dir.join("tinyshow.toml"),
        "name = \"tinyshow\"\n[home]\nrows = 1\ncols = 2\nspacing_m = 6.0\n[[steps]]\n\
         kind = \"formation\"\nname = \"line\"\nhold_s = 1.0\n[[steps.parts]]\nshape = \"grid\"\n\
         rows = 1\ncols = 2\nspacing_m = 6.0\ncenter = [0.0, 0.0, 6.0]\n",
    )
    .expect("write the storyboard");
    let scenario = dir.join(format!("{name}.toml"));
    std::fs::write(
        &scenario,
        "name = \"tinyshow_run\"\n[show]\nfile = \"tinyshow.toml\"\n[simulation]\nlog_every = 25\n",
    )
    .expect("write the scenario");
    let run = dir.join(name);
    let (code, err) = swarmshow(
        dir,
        &[
            OsStr::new("run"),
            scenario.as_os_str(),
            OsStr::new("--out"),
            run.as_os_str(),
        ],
    );
    assert!(matches!(code, Some(0 | 4)), "the tiny show run: {err}");
    assert!(run.join("show.bin").is_file(), "the show run has show.bin");
    run
}

/// Copy the files of the run directory `from` into `to`.
fn copy_run(from: &Path, to: &Path) {
    let _ = std::fs::remove_dir_all(to);
    std::fs::create_dir_all(to).expect("mkdir");
    for entry in std::fs::read_dir(from).expect("read the run") {
        let p = entry.expect("entry").path();
        if p.is_file() {
            std::fs::copy(&p, to.join(p.file_name().expect("name"))).expect("copy");
        }
    }
}

/// Every regular file under `dir` (not following symlinks), with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut files = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).expect("read a directory") {
            let p = entry.expect("entry").path();
            let meta = std::fs::symlink_metadata(&p).expect("stat");
            if meta.is_dir() {
                stack.push(p);
            } else if meta.is_file() {
                files.insert(p.clone(), std::fs::read(&p).expect("read"));
            }
        }
    }
    files
}

#[test]
fn fifos_and_dev_zero_given_as_any_input_are_refused_at_once_naming_the_path() {
    let base = common::scratch(&common::run_id("hostilein"));
    let good_run = tiny_run(&base, "good");
    let show_run = tiny_show_run(&base, "show");
    for (kind, make) in HOSTILE {
        let d = base.join(kind.replace(['/', ' '], "_"));
        std::fs::create_dir_all(&d).expect("mkdir");
        let out = d.join("out");

        // A storyboard: design and check.
        let board = d.join("hostile_board.toml");
        make(&board);
        let zip = out.join("show.zip");
        for args in [
            vec![
                OsStr::new("design"),
                board.as_os_str(),
                OsStr::new("-o"),
                zip.as_os_str(),
            ],
            vec![OsStr::new("check"), board.as_os_str()],
            vec![
                OsStr::new("view"),
                board.as_os_str(),
                OsStr::new("-o"),
                out.join("v.html").as_os_str(),
            ],
        ] {
            assert_refused_input(
                &format!("{kind} as a storyboard"),
                swarmshow(&d, &args),
                &board,
            );
        }
        assert!(!zip.exists(), "nothing is written");

        // A scenario: run, plan.
        let scenario = d.join("hostile_scenario.toml");
        make(&scenario);
        for args in [
            vec![
                OsStr::new("run"),
                scenario.as_os_str(),
                OsStr::new("--out"),
                out.join("run").as_os_str(),
            ],
            vec![OsStr::new("plan"), scenario.as_os_str()],
        ] {
            assert_refused_input(
                &format!("{kind} as a scenario"),
                swarmshow(&d, &args),
                &scenario,
            );
        }
        // A show scenario naming a hostile show file.
        let show_scenario = d.join("show_scenario.toml");
        std::fs::write(
            &show_scenario,
            "name = \"s\"\n[show]\nfile = \"hostile_show.zip\"\n",
        )
        .expect("write");
        let zip_in = d.join("hostile_show.zip");
        make(&zip_in);
        assert_refused_input(
            &format!("{kind} as a scenario's show"),
            swarmshow(
                &d,
                &[
                    OsStr::new("run"),
                    show_scenario.as_os_str(),
                    OsStr::new("--out"),
                    out.join("run").as_os_str(),
                ],
            ),
            &zip_in,
        );

        // A show zip: check.
        assert_refused_input(
            &format!("{kind} as a show zip"),
            swarmshow(&d, &[OsStr::new("check"), zip_in.as_os_str()]),
            &zip_in,
        );

        // A CSV part of a storyboard.
        let csv_board = csv_storyboard(&d);
        let part = d.join("part.csv");
        make(&part);
        assert_refused_input(
            &format!("{kind} as a CSV part"),
            swarmshow(
                &d,
                &[
                    OsStr::new("design"),
                    csv_board.as_os_str(),
                    OsStr::new("-o"),
                    zip.as_os_str(),
                ],
            ),
            &part,
        );

        // Each file of a run directory, under each command that reads it.
        let cases: [(&Path, &str, &[&str]); 7] = [
            (
                &good_run,
                "log.bin",
                &["analyze", "export --format csv", "view"],
            ),
            (&good_run, "plan.bin", &["analyze", "replay", "view"]),
            // (The view of a run without a show takes its events from the log.)
            (&good_run, "summary.json", &["analyze", "replay"]),
            (&good_run, "scenario.toml", &["replay", "view"]),
            (&good_run, "losses.toml", &["replay"]),
            (
                &show_run,
                "show.bin",
                &["check", "replay", "analyze", "view", "export"],
            ),
            (&show_run, "summary.json", &["view"]),
        ];
        for (k, (source, file, commands)) in cases.into_iter().enumerate() {
            let run = d.join(format!("run-{k}"));
            copy_run(source, &run);
            let hostile = run.join(file);
            make(&hostile);
            for command in commands {
                let mut args: Vec<&OsStr> = Vec::new();
                let mut words = command.split(' ');
                args.push(OsStr::new(words.next().expect("a command")));
                args.push(run.as_os_str());
                args.extend(words.map(OsStr::new));
                let replay_out = d.join("replay-out");
                let view_out = d.join("view.html");
                let csv_out = d.join("flight.csv");
                match *command {
                    "replay" => args.extend([OsStr::new("-o"), replay_out.as_os_str()]),
                    "view" => args.extend([OsStr::new("-o"), view_out.as_os_str()]),
                    "export --format csv" => args.extend([OsStr::new("-o"), csv_out.as_os_str()]),
                    "export" => args.extend([OsStr::new("-o"), zip.as_os_str()]),
                    _ => {}
                }
                assert_refused_input(
                    &format!("{kind} as {file} for {command}"),
                    swarmshow(&d, &args),
                    &hostile,
                );
            }
        }
    }
    let _ = std::fs::remove_dir_all(&base);
}

/// One output-over-input attempt: `args` must exit 2 with a message naming `output`
/// and `input`, and leave every file under `dir` as it was.
fn assert_refused_output(dir: &Path, args: &[&OsStr], output: &Path, input: &Path) {
    let before = snapshot(dir);
    let shown: Vec<String> = args
        .iter()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    let what = shown.join(" ");
    let (code, err) = swarmshow(dir, args);
    assert_eq!(code, Some(2), "{what}: {err}");
    assert!(err.contains("refusing to write"), "{what}: {err}");
    for p in [output, input] {
        assert!(
            err.contains(&*p.to_string_lossy()),
            "{what}: the message does not name {}: {err}",
            p.display()
        );
    }
    let after = snapshot(dir);
    assert_eq!(
        before.keys().collect::<Vec<_>>(),
        after.keys().collect::<Vec<_>>(),
        "{what}: no file may appear or vanish"
    );
    for (p, bytes) in &before {
        assert!(after[p] == *bytes, "{what}: {} changed", p.display());
    }
}

#[test]
fn no_command_writes_over_its_inputs_and_replay_never_writes_into_its_run() {
    let base = common::scratch(&common::run_id("overwrite"));
    let run = tiny_run(&base, "run");
    let scenario = base.join("run.toml");
    let zip = base.join("w.zip");
    std::fs::copy(
        common::repo().join("tests/fixtures/skybrush/skybrush_3drones.zip"),
        &zip,
    )
    .expect("copy the zip");
    let board = base.join("b.toml");
    std::fs::copy(common::repo().join("config/shows/small.toml"), &board).expect("copy");
    let csv_dir = base.join("csv");
    std::fs::create_dir_all(&csv_dir).expect("mkdir");
    let csv_board = csv_storyboard(&csv_dir);
    let part = csv_dir.join("part.csv");
    // Aliases of the storyboard: a symlink and a hard link.
    let symlink = base.join("link.zip");
    std::os::unix::fs::symlink(&board, &symlink).expect("symlink");
    let hardlink = base.join("hard.zip");
    std::fs::hard_link(&board, &hardlink).expect("hard link");
    // A run directory reached through a symlink.
    let run_alias = base.join("alias");
    std::os::unix::fs::symlink(&run, &run_alias).expect("symlink");

    let os = |s: &'static str| OsStr::new(s);
    let summary = run.join("summary.json");
    let log = run.join("log.bin");
    let run_scenario = run.join("scenario.toml");
    let alias_summary = run_alias.join("summary.json");
    let sub = run.join("sub");
    let cases: Vec<(Vec<&OsStr>, &Path, &Path)> = vec![
        // check --json over the show it checks, and over a run's summary.
        (
            vec![os("check"), zip.as_os_str(), os("--json"), zip.as_os_str()],
            &zip,
            &zip,
        ),
        (
            vec![
                os("check"),
                board.as_os_str(),
                os("--json"),
                board.as_os_str(),
            ],
            &board,
            &board,
        ),
        // design -o / --json over the storyboard, its CSV part, its aliases.
        (
            vec![os("design"), board.as_os_str(), os("-o"), board.as_os_str()],
            &board,
            &board,
        ),
        (
            vec![
                os("design"),
                board.as_os_str(),
                os("--json"),
                board.as_os_str(),
            ],
            &board,
            &board,
        ),
        (
            vec![
                os("design"),
                csv_board.as_os_str(),
                os("-o"),
                part.as_os_str(),
            ],
            &part,
            &part,
        ),
        (
            vec![
                os("design"),
                board.as_os_str(),
                os("-o"),
                symlink.as_os_str(),
            ],
            &symlink,
            &board,
        ),
        (
            vec![
                os("design"),
                board.as_os_str(),
                os("-o"),
                hardlink.as_os_str(),
            ],
            &hardlink,
            &board,
        ),
        // export over the run's own files, in every format, also through a symlink.
        (
            vec![
                os("export"),
                run.as_os_str(),
                os("--format"),
                os("parquet"),
                os("-o"),
                summary.as_os_str(),
            ],
            &summary,
            &summary,
        ),
        (
            vec![
                os("export"),
                run.as_os_str(),
                os("--format"),
                os("csv"),
                os("-o"),
                log.as_os_str(),
            ],
            &log,
            &log,
        ),
        (
            vec![
                os("export"),
                run.as_os_str(),
                os("-o"),
                run_scenario.as_os_str(),
            ],
            &run_scenario,
            &run_scenario,
        ),
        (
            vec![
                os("export"),
                run.as_os_str(),
                os("--format"),
                os("csv"),
                os("-o"),
                alias_summary.as_os_str(),
            ],
            &alias_summary,
            &summary,
        ),
        // replay into the run it replays, or a directory inside it.
        (
            vec![os("replay"), run.as_os_str(), os("-o"), run.as_os_str()],
            &run,
            &run,
        ),
        (
            vec![os("replay"), run.as_os_str(), os("-o"), sub.as_os_str()],
            &sub,
            &run,
        ),
        // plot and view over the run's files.
        (
            vec![os("plot"), run.as_os_str(), os("-o"), run.as_os_str()],
            &run,
            &run,
        ),
        (
            vec![os("view"), run.as_os_str(), os("-o"), summary.as_os_str()],
            &summary,
            &summary,
        ),
        (
            vec![os("view"), board.as_os_str(), os("-o"), board.as_os_str()],
            &board,
            &board,
        ),
        // run / launch into the run directory holding the scenario they fly.
        (
            vec![
                os("run"),
                run_scenario.as_os_str(),
                os("--out"),
                run.as_os_str(),
            ],
            &run,
            &run_scenario,
        ),
        (
            vec![
                os("launch"),
                run_scenario.as_os_str(),
                os("--layout"),
                os("sequential"),
                os("--out"),
                run.as_os_str(),
            ],
            &run,
            &run_scenario,
        ),
        // plan, compare and bench over their scenario.
        (
            vec![
                os("plan"),
                scenario.as_os_str(),
                os("-o"),
                scenario.as_os_str(),
            ],
            &scenario,
            &scenario,
        ),
        (
            vec![
                os("compare"),
                scenario.as_os_str(),
                os("--json"),
                scenario.as_os_str(),
            ],
            &scenario,
            &scenario,
        ),
        (
            vec![
                os("compare"),
                scenario.as_os_str(),
                os("--out"),
                base.as_os_str(),
            ],
            &base,
            &scenario,
        ),
        (
            vec![
                os("bench"),
                os("--config"),
                scenario.as_os_str(),
                os("--json"),
                scenario.as_os_str(),
            ],
            &scenario,
            &scenario,
        ),
    ];
    for (args, output, input) in &cases {
        assert_refused_output(&base, args, output, input);
    }

    // The default replay goes beside the run and leaves the run as it was.
    let before = snapshot(&run);
    let (code, err) = swarmshow(&base, &[os("replay"), run.as_os_str()]);
    assert_eq!(code, Some(0), "replay: {err}");
    assert!(
        base.join("run-replay-sequential/summary.json").is_file(),
        "the replay's run"
    );
    assert_eq!(snapshot(&run), before, "the replayed run is unchanged");
    let _ = std::fs::remove_dir_all(&base);
}
