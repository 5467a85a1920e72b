//! Contract (issue 24, deliverables 6 and 7): nothing is left behind, and environment
//! problems are found before anything starts.
//!
//! - SIGINT or SIGTERM during a CSV export (the signals' default action runs no
//!   destructor) leaves no `.partial` file; the export exits 130 / 143.
//! - A drone started by hand and interrupted before its plant appears leaves nothing
//!   of its run in /dev/shm or the iceoryx2 root.
//! - A launch of 100 drones SIGTERMed in mid-flight exits, with every process reaped
//!   and nothing left; the time it took is printed (measured, not asserted).
//! - What a SIGKILLed launch leaves is found by `swarmshow clean`, listed by run id
//!   (`--dry-run` removes nothing) and removed; a second `clean` finds nothing; a live
//!   run's files are listed as live and kept.
//! - An unwritable `--out` and an unusable iceoryx2 root exit 2 naming the path, before
//!   any process is started or anything written.
//!
//! Every test has its own run id and a watchdog that kills its processes by PID.

mod common;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::cli::{Cli, RunGuard};
use common::*;

/// `swarmshow ARGS` to completion, bounded by the caller's watchdog.
fn swarmshow(args: &[&str], env: &[(&str, &str)]) -> Output {
    Command::new(swarmshow_exe())
        .args(args)
        .envs(env.iter().copied())
        .stdin(Stdio::null())
        .output()
        .expect("run swarmshow")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Every `.partial` file under `dir`.
fn partials_in(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| p.to_string_lossy().ends_with(".partial"))
                .collect()
        })
        .unwrap_or_default()
}

/// Wait until the run's partial log holds at least `bytes`.
/// `swarmshow launch` of a long flight into `base/run`, once its log has grown past
/// 100 kB: the launcher, the run's real id, and the guard that removes its files.
fn launch_long(run: &str, base: &Path) -> (Cli, String, RunGuard) {
    let config = base.join("long.toml");
    std::fs::write(&config, long_toml(2_000_000)).expect("write the scenario");
    let out = base.join("run");
    let mut cli = Cli::start(
        run,
        &[
            "launch",
            &config.to_string_lossy(),
            "--out",
            &out.to_string_lossy(),
        ],
        &[],
    );
    let real = cli.run_id();
    let guard = RunGuard(Some(real.clone()));
    wait_for_log(&out, 100_000, Duration::from_secs(120));
    (cli, real, guard)
}

fn wait_for_log(dir: &Path, bytes: u64, quiet: Duration) {
    let partial = dir.join("log.bin.partial");
    wait_until("the run's log to grow", quiet, || {
        std::fs::metadata(&partial).is_ok_and(|m| m.len() >= bytes)
    });
}

#[test]
fn sigint_and_sigterm_during_a_csv_export_leave_no_partial_file() {
    let run = run_id("export");
    let base = scratch(&run);
    let run2 = run.clone();
    watchdog(&run, Duration::from_secs(300), move || {
        // A run whose log takes a while to export: 4 drones, every tick recorded.
        let config = base.join("tiny.toml");
        std::fs::write(&config, tiny_toml(40_000)).expect("write the scenario");
        let dir = base.join("run");
        let o = swarmshow(
            &[
                "run",
                &config.to_string_lossy(),
                "--out",
                &dir.to_string_lossy(),
            ],
            &[],
        );
        assert_eq!(o.status.code(), Some(0), "the run: {}", text(&o));
        for (sig, code) in [(libc::SIGINT, 130), (libc::SIGTERM, 143)] {
            let out = base.join(format!("csv-{sig}"));
            std::fs::create_dir_all(&out).expect("output directory");
            let mut cli = Cli::start(
                &run2,
                &[
                    "export",
                    &dir.to_string_lossy(),
                    "--format",
                    "csv",
                    "-o",
                    &out.to_string_lossy(),
                ],
                &[],
            );
            let mut seen = Vec::new();
            wait_until("the export's partial file", Duration::from_secs(60), || {
                seen = partials_in(&out);
                !seen.is_empty()
            });
            cli.signal(sig);
            let (status, stdout, err) = cli.wait(Duration::from_secs(60));
            assert_eq!(
                status.code(),
                Some(code),
                "export after signal {sig} (partials {seen:?}): {stdout}{err:?}"
            );
            let left = partials_in(&out);
            assert!(left.is_empty(), "signal {sig} left {left:?}");
            assert!(
                err.iter()
                    .any(|l| l.contains("removed") && l.contains("partial")),
                "{err:?}"
            );
            assert!(dir.join("log.bin").is_file(), "the run's log is untouched");
            assert!(
                !out.join("flight.csv").exists(),
                "an interrupted export leaves no file at its final name"
            );
        }
        let _ = std::fs::remove_dir_all(&base);
    });
}

#[test]
fn a_hand_started_drone_interrupted_before_its_plant_appears_leaves_nothing() {
    for (sig, tag) in [(libc::SIGINT, "droneint"), (libc::SIGTERM, "droneterm")] {
        let run = run_id(tag);
        let base = scratch(&run);
        let run2 = run.clone();
        watchdog(&run, Duration::from_secs(120), move || {
            let config = base.join("tiny.toml");
            std::fs::write(&config, tiny_toml(1000)).expect("write the scenario");
            let dir = base.join("run");
            let o = Command::new(plant_exe())
                .arg("--prepare")
                .arg(&config)
                .arg("--dir")
                .arg(&dir)
                .output()
                .expect("swarmshow-plant --prepare");
            assert!(o.status.success(), "{}", text(&o));
            let mut drone = Command::new(drone_exe())
                .args(["--run", &run2, "--drone", "1", "--dir"])
                .arg(&dir)
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .expect("start swarmshow-drone");
            // The bell is the last thing the drone opens before it waits for frames.
            let bell = PathBuf::from("/dev/shm").join(format!("{}bell", prefix(&run2)));
            wait_until("the drone's bell", Duration::from_secs(60), || {
                bell.exists()
            });
            assert!(
                !leftovers(&run2).is_empty(),
                "the drone holds its resources"
            );
            // SAFETY: a signal to the drone process this test started.
            unsafe {
                libc::kill(drone.id() as i32, sig);
            }
            let status = wait_child(&mut drone, "swarmshow-drone", Duration::from_secs(30));
            let mut err = String::new();
            if let Some(mut e) = drone.stderr.take() {
                let _ = e.read_to_string(&mut err);
            }
            assert_eq!(status.code(), Some(130), "drone after signal {sig}: {err}");
            assert_no_leftovers(&run2);
            let _ = std::fs::remove_dir_all(&base);
        });
    }
}

#[test]
fn a_launch_of_100_drones_sigtermed_in_mid_flight_exits_and_leaves_nothing() {
    let run = run_id("sigterm100");
    let base = scratch(&run);
    let run2 = run.clone();
    watchdog(&run, Duration::from_secs(600), move || {
        let n = 100;
        let config = base.join("long.toml");
        // Long enough to be interrupted; every 100th tick recorded.
        std::fs::write(&config, long_toml(200_000)).expect("write the scenario");
        let out = base.join("run");
        let mut cli = Cli::start(
            &run2,
            &[
                "launch",
                &config.to_string_lossy(),
                "--out",
                &out.to_string_lossy(),
                "--drones",
                &n.to_string(),
                "--log-every",
                "100",
            ],
            &[],
        );
        let real = cli.run_id();
        let _guard = RunGuard(Some(real.clone()));
        // Two recorded frames of 100 drones: flying.
        wait_for_log(&out, 60_000, Duration::from_secs(300));
        let children = run_pids(&real);
        assert_eq!(children.len(), n + 1, "the plant and {n} drones");
        let sent = Instant::now();
        cli.signal(libc::SIGTERM);
        let (status, _, err) = cli.wait(Duration::from_secs(120));
        let took = sent.elapsed();
        eprintln!("{n} drones: SIGTERM to launcher exit {took:?}");
        assert_eq!(
            status.code(),
            Some(130),
            "the launcher after SIGTERM: {err:?}"
        );
        let left = run_pids(&real);
        assert!(
            left.is_empty(),
            "processes of the run still alive: {left:?}"
        );
        for p in children {
            assert!(!pid_exists(p), "child {p} left behind");
        }
        assert_no_leftovers(&real);
        let _ = std::fs::remove_dir_all(&base);
    });
}

#[test]
fn clean_removes_what_a_sigkilled_launch_left_and_then_finds_nothing() {
    let run = run_id("killed");
    let base = scratch(&run);
    let run2 = run.clone();
    watchdog(&run, Duration::from_secs(300), move || {
        let (mut cli, real, _guard) = launch_long(&run2, &base);
        // Every process of the run at once, as a crash of the machine's session
        // would: nobody is left to clean.
        let mut victims = run_pids(&real);
        victims.push(cli.pid());
        for &p in &victims {
            // SAFETY: SIGKILL to this test's launcher and the processes carrying its
            // unique run id.
            unsafe {
                libc::kill(p, libc::SIGKILL);
            }
        }
        let (status, _, _) = cli.wait(Duration::from_secs(30));
        assert_eq!(status.code(), None, "killed");
        wait_until("the killed processes", Duration::from_secs(30), || {
            run_pids(&real).is_empty()
        });
        let before = leftovers(&real);
        assert!(!before.is_empty(), "a SIGKILLed run leaves files");

        // Found by scanning, without being told the run id; a dry run removes nothing.
        let dry = swarmshow(&["clean", "--dry-run"], &[]);
        let dry_text = text(&dry);
        assert_eq!(dry.status.code(), Some(0), "{dry_text}");
        let line = dry_text
            .lines()
            .find(|l| l.starts_with(&format!("run {real}:")))
            .unwrap_or_else(|| panic!("the dry run lists run {real}: {dry_text}"));
        assert!(
            line.contains("dead") && line.contains("would be removed"),
            "{line}"
        );
        assert!(line.contains("plant (pid"), "names its nodes: {line}");
        assert_eq!(leftovers(&real), before, "a dry run removes nothing");

        let done = swarmshow(&["clean", "--run", &real], &[]);
        let done_text = text(&done);
        assert_eq!(done.status.code(), Some(0), "{done_text}");
        assert!(
            done_text.contains(&format!("run {real}:")) && done_text.contains("removed"),
            "{done_text}"
        );
        assert_no_leftovers(&real);
        let again = swarmshow(&["clean", "--run", &real], &[]);
        assert!(
            text(&again).contains("nothing left by any run"),
            "a second clean finds nothing: {}",
            text(&again)
        );
        let _ = std::fs::remove_dir_all(&base);
    });
}

#[test]
fn clean_keeps_the_files_of_a_live_run() {
    let run = run_id("livekept");
    let base = scratch(&run);
    let run2 = run.clone();
    watchdog(&run, Duration::from_secs(300), move || {
        let (mut cli, real, _guard) = launch_long(&run2, &base);
        let out = base.join("run");
        let before = leftovers(&real);
        assert!(!before.is_empty(), "a flying run has files");
        let o = swarmshow(&["clean", "--run", &real], &[]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(0), "{t}");
        assert!(
            t.contains(&format!("run {real}:")) && t.contains("live"),
            "{t}"
        );
        assert!(t.contains("kept"), "{t}");
        for f in &before {
            assert!(f.exists(), "a live run's file was removed: {}", f.display());
        }
        let len = std::fs::metadata(out.join("log.bin.partial")).map_or(0, |m| m.len());
        wait_for_log(&out, len + 50_000, Duration::from_secs(60));
        cli.signal(libc::SIGINT);
        let (status, _, err) = cli.wait(Duration::from_secs(60));
        assert_eq!(status.code(), Some(130), "{err:?}");
        assert_no_leftovers(&real);
        let _ = std::fs::remove_dir_all(&base);
    });
}

#[test]
fn an_unwritable_out_exits_2_naming_it_before_anything_starts() {
    let run = run_id("unwritable");
    let base = scratch(&run);
    let run2 = run.clone();
    watchdog(&run, Duration::from_secs(120), move || {
        let config = base.join("tiny.toml");
        std::fs::write(&config, tiny_toml(500)).expect("write the scenario");
        let file = base.join("a-file");
        std::fs::write(&file, b"not a directory").expect("a file");
        // /proc takes no files (its zero free blocks once read as a full disk); a path
        // through a regular file cannot be a directory.
        let under_proc = PathBuf::from(format!("/proc/swarmshow-{run2}/run"));
        for out in [under_proc, file.join("run")] {
            for command in ["launch", "run"] {
                let o = swarmshow(
                    &[
                        command,
                        &config.to_string_lossy(),
                        "--out",
                        &out.to_string_lossy(),
                    ],
                    &[("SWARMSHOW_TEST_LAUNCH_RUN", &run2)],
                );
                let t = text(&o);
                assert_eq!(
                    o.status.code(),
                    Some(2),
                    "{command} --out {}: {t}",
                    out.display()
                );
                assert!(
                    t.contains(&out.display().to_string()),
                    "names the path: {t}"
                );
                assert!(t.contains("cannot be written"), "{t}");
                assert!(!t.contains("free on its disk"), "not a full disk: {t}");
                assert!(
                    !t.contains("[plant]") && !t.contains("[drone"),
                    "spawned: {t}"
                );
            }
        }
        let _ = std::fs::remove_dir_all(&base);
    });
}

#[test]
fn an_unusable_iceoryx2_root_exits_2_before_any_process_starts() {
    let run = run_id("badroot");
    let base = scratch(&run);
    let run2 = run.clone();
    watchdog(&run, Duration::from_secs(120), move || {
        let config = base.join("tiny.toml");
        std::fs::write(&config, tiny_toml(500)).expect("write the scenario");
        let file = base.join("a-file");
        std::fs::write(&file, b"not a directory").expect("a file");
        let roots = [
            file.join("iox"),
            PathBuf::from(format!("/proc/swarmshow-{run2}/iox")),
        ];
        for (k, root) in roots.iter().enumerate() {
            let out = base.join(format!("run-{k}"));
            let o = swarmshow(
                &[
                    "launch",
                    &config.to_string_lossy(),
                    "--out",
                    &out.to_string_lossy(),
                ],
                &[
                    ("SWARMSHOW_IOX_ROOT", &root.to_string_lossy()),
                    ("SWARMSHOW_TEST_LAUNCH_RUN", &run2),
                ],
            );
            let t = text(&o);
            assert_eq!(o.status.code(), Some(2), "root {}: {t}", root.display());
            assert!(
                t.contains(&root.display().to_string()),
                "names the root: {t}"
            );
            assert!(t.contains("SWARMSHOW_IOX_ROOT"), "{t}");
            assert!(
                !t.contains("[plant]") && !t.contains("[drone"),
                "spawned: {t}"
            );
            assert!(!out.exists(), "nothing written before the check: {t}");
        }
        let _ = std::fs::remove_dir_all(&base);
    });
}
