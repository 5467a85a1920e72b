//! Contract: big swarms. A 1,000-drone flight is bit-identical in the sequential and
//! the parallel layout (the worker pool in use); a frame that cannot carry every drone
//! within R_d is recorded as an event; a swarm beyond the simulator's cap or beyond
//! what the machine allows is refused with exit status 2 before anything is written;
//! so is a run whose log would exceed its budget.

mod common;
mod flying;

use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

use swarmshow::config::{Scenario, ValidScenario};
use swarmshow::log::EventKind;
use swarmshow::run::PARALLEL_MIN_DRONES;

use flying::{Parallel, same_as_sequential, sequential};

fn paper() -> ValidScenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/paper.toml");
    Scenario::load(&path).expect("config/paper.toml is valid")
}

#[test]
fn a_thousand_drones_fly_the_same_bits_sequential_and_parallel() {
    let n = 1000;
    assert!(n >= PARALLEL_MIN_DRONES, "the pool must be in use");
    let s = paper()
        .with_generated_swarm(n)
        .expect("1000 generated drones")
        .edited(|s| {
            s.simulation.duration_s = Some(0.3);
            s.simulation.log_every = 50;
        })
        .expect("valid");
    let dir = common::scratch(&common::run_id("scale1000"));
    // The same recorded frames, hash, losses and events; the layout is named (`fly`).
    let c = same_as_sequential::<Parallel>(&s, &dir, "");
    let (seq, par) = (&c.reference.summary, &c.flown.summary);
    assert_eq!(seq.ticks, 150);
    assert_eq!(seq.drones, 1000);
    assert_eq!(par.layout, "parallel");
    assert_eq!(seq.hash, par.hash, "parallel must fly the same bits");
    assert_eq!(seq.events, par.events);
    assert_eq!(
        seq.min_separation_m.to_bits(),
        par.min_separation_m.to_bits()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_faulted_big_swarm_flies_the_same_bits_on_the_pool() {
    // Crash, freeze, lossy and delayed links, on the parallel layout's worker pool.
    let mut s = paper()
        .with_generated_swarm(200)
        .expect("200 drones")
        .into_inner();
    for f in [
        "crash:drone=5,tick=20",
        "freeze:drone=77,tick=30",
        "packet_loss:p=0.3",
        "delay:from=0,to=1,extra=3,ticks=10..60,both",
        "link_drop:from=2,to=3,ticks=5..40",
    ] {
        s.faults
            .push(swarmshow::faults::Fault::parse(f).expect("fault"));
    }
    s.simulation.duration_s = Some(0.2);
    let s = s.validated().expect("valid");
    let dir = common::scratch(&common::run_id("scalefaults"));
    let c = same_as_sequential::<Parallel>(&s, &dir, "");
    let (seq, par) = (&c.reference.summary, &c.flown.summary);
    assert_eq!(seq.lost_drones, vec![5, 77]);
    assert_eq!(seq.lost_drones, par.lost_drones);
    assert_eq!(seq.hash, par.hash);
    assert_eq!(seq.events, par.events);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn perception_cut_short_is_recorded_once_per_drone() {
    // 64 drones on a 4 × 4 × 4 lattice 0.5 m apart: every drone has the 63 others
    // within R_d = 3 m, more than the 32 a frame carries.
    let mut s = paper()
        .with_generated_swarm(64)
        .expect("64 drones")
        .into_inner();
    for (i, d) in s.drones.iter_mut().enumerate() {
        let (x, y, z) = (i % 4, (i / 4) % 4, i / 16);
        d.offset = [-0.5 * x as f64, -0.5 * y as f64, -(0.5 * z as f64) - 2.0];
    }
    s.simulation.duration_s = Some(0.02);
    let s = s.validated().expect("valid");
    let dir = common::scratch(&common::run_id("truncated"));
    let summary = sequential(&s, None, &dir);
    let cut: Vec<_> = summary
        .events
        .iter()
        .filter(|e| e.kind == EventKind::PerceptionTruncated)
        .collect();
    assert_eq!(
        cut.len(),
        64,
        "one event per drone when its frame is first cut"
    );
    assert!(cut.iter().all(|e| e.tick == 0));
    assert!(
        cut[0].detail.contains("63 drones within R_d"),
        "{}",
        cut[0].detail
    );
    let mut drones: Vec<u32> = cut.iter().filter_map(|e| e.drone).collect();
    drones.sort_unstable();
    assert_eq!(drones, (0..64).collect::<Vec<u32>>());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Run `swarmshow ARGS` in `dir` (bounded), with an optional RLIMIT_NOFILE for the
/// child; returns (exit code, stderr).
fn swarmshow(dir: &Path, args: &[&str], nofile: Option<u64>) -> (Option<i32>, String) {
    swarmshow_env(dir, args, nofile, &[])
}

/// [`swarmshow`] with extra environment variables.
fn swarmshow_env(
    dir: &Path,
    args: &[&str],
    nofile: Option<u64>,
    env: &[(&str, &str)],
) -> (Option<i32>, String) {
    let mut cmd = Command::new(common::swarmshow_exe());
    cmd.envs(env.iter().copied());
    cmd.current_dir(dir)
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped());
    if let Some(limit) = nofile {
        // SAFETY: setrlimit is async-signal-safe; nothing else runs in the child
        // between fork and exec.
        unsafe {
            cmd.pre_exec(move || {
                let lim = libc::rlimit {
                    rlim_cur: limit,
                    rlim_max: limit,
                };
                if libc::setrlimit(libc::RLIMIT_NOFILE, &lim) == 0 {
                    Ok(())
                } else {
                    Err(std::io::Error::last_os_error())
                }
            });
        }
    }
    let mut child = cmd.spawn().expect("start swarmshow");
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut err);
    }
    let status = common::wait_child(&mut child, "swarmshow", Duration::from_secs(60));
    (status.code(), err)
}

#[test]
fn a_swarm_beyond_the_cap_or_the_machine_is_refused_before_anything_is_written() {
    let dir = common::scratch(&common::run_id("refused"));
    let paper = common::repo().join("config/paper.toml");
    let paper = paper.to_str().expect("utf-8 path");

    let (code, err) = swarmshow(
        &dir,
        &[
            "launch",
            paper,
            "--drones",
            "10000000000",
            "--layout",
            "sequential",
            "--out",
            "huge",
        ],
        None,
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("allowed 1..=65536"), "{err}");
    assert!(!dir.join("huge").exists(), "nothing may be written");

    // 200 drone processes need 12 × 200 + 64 plant descriptors; allow 1024.
    let (code, err) = swarmshow(
        &dir,
        &[
            "launch",
            paper,
            "--drones",
            "200",
            "--layout",
            "processes",
            "--out",
            "fds",
        ],
        Some(1024),
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("RLIMIT_NOFILE"), "{err}");
    assert!(
        err.contains("needs 2464 descriptors, allowed 1024"),
        "{err}"
    );
    assert!(!dir.join("fds").exists(), "nothing may be written");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_log_beyond_its_budget_is_refused_with_the_log_every_that_fits() {
    let dir = common::scratch(&common::run_id("logbudget"));
    let toml =
        common::tiny_toml(2000).replace("log_every = 1\n", "log_every = 1\nlog_budget_mb = 1\n");
    let path = dir.join("budget.toml");
    std::fs::write(&path, toml).expect("write the scenario");
    let (code, err) = swarmshow(
        &dir,
        &[
            "launch",
            path.to_str().expect("utf-8"),
            "--layout",
            "sequential",
            "--out",
            "run",
        ],
        None,
    );
    // 4 drones × ≈ 450 bytes × 2000 frames ≈ 3.6 MB > 1 MB.
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("simulation.log_budget_mb = 1"), "{err}");
    let fits: u64 = err
        .split("`--log-every ")
        .nth(1)
        .and_then(|r| r.split('`').next())
        .and_then(|k| k.parse().ok())
        .unwrap_or_else(|| panic!("no suggested log_every in: {err}"));
    assert!(fits > 1, "{err}");
    assert!(!dir.join("run").join("log.bin").exists());
    // With the suggested log_every it flies, and its log fits the budget.
    let (code, err) = swarmshow(
        &dir,
        &[
            "launch",
            path.to_str().expect("utf-8"),
            "--layout",
            "sequential",
            "--out",
            "run",
            "--log-every",
            &fits.to_string(),
        ],
        None,
    );
    assert_eq!(code, Some(0), "{err}");
    let log = std::fs::metadata(dir.join("run").join("log.bin")).expect("log written");
    assert!(log.len() <= 1_000_000, "log of {} bytes", log.len());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_benchmark_measures_each_in_process_run_in_its_own_child() {
    let dir = common::scratch(&common::run_id("bench"));
    let paper = common::repo().join("config/paper.toml");
    let json = dir.join("bench.json");
    let (code, err) = swarmshow(
        &dir,
        &[
            "bench",
            "--config",
            paper.to_str().expect("utf-8"),
            "--drones",
            "16,200",
            "--layouts",
            "sequential,parallel",
            "--ticks",
            "20",
            "--out",
            dir.join("runs").to_str().expect("utf-8"),
            "--json",
            json.to_str().expect("utf-8"),
        ],
        None,
    );
    assert_eq!(code, Some(0), "{err}");
    let rows: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("bench.json")).expect("json");
    let got: Vec<(String, u64)> = rows
        .iter()
        .map(|r| {
            (
                r["layout"].as_str().unwrap_or("").to_string(),
                r["drones"].as_u64().unwrap_or(0),
            )
        })
        .collect();
    assert_eq!(
        got,
        vec![
            ("sequential".to_string(), 16),
            ("parallel".to_string(), 16),
            ("sequential".to_string(), 200),
            ("parallel".to_string(), 200),
        ]
    );
    for r in &rows {
        assert_eq!(r["ticks"].as_u64(), Some(20), "{r}");
        // The child's own peak resident set, from wait4: a few MB, never the parent's.
        let kb = r["plant_rss_kb"].as_u64().unwrap_or(0);
        assert!((1_000..2_000_000).contains(&kb), "{r}");
        let per = r["us_per_drone_tick"].as_f64().unwrap_or(0.0);
        let per_tick = r["us_per_tick"].as_f64().unwrap_or(0.0);
        let n = r["drones"].as_f64().unwrap_or(1.0);
        assert!(
            per > 0.0 && (per * n - per_tick).abs() <= 1e-6 * per_tick,
            "{r}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_tuning_variables_and_answer_timeouts_are_refused_before_any_process_starts() {
    let dir = common::scratch(&common::run_id("tuning"));
    let path = dir.join("tiny.toml");
    std::fs::write(&path, common::tiny_toml(50)).expect("write the scenario");
    let path = path.to_str().expect("utf-8");
    for (var, value) in [
        ("SWARMSHOW_IOX_YIELD_US", "abc"),
        ("SWARMSHOW_IOX_YIELD_US", "-5"),
        ("SWARMSHOW_IOX_SPINS_PLANT", "99999999999"),
    ] {
        let (code, err) = swarmshow_env(
            &dir,
            &["launch", path, "--out", "run"],
            None,
            &[(var, value)],
        );
        assert_eq!(code, Some(2), "{var}={value}: {err}");
        assert!(err.contains(var) && err.contains("allowed values"), "{err}");
        assert!(!dir.join("run").exists(), "nothing may be written");
    }
    for ms in ["0", "9", "600001"] {
        let (code, err) = swarmshow(
            &dir,
            &["launch", path, "--out", "run", "--answer-timeout-ms", ms],
            None,
        );
        assert_eq!(code, Some(2), "--answer-timeout-ms {ms}: {err}");
        assert!(
            err.contains("--answer-timeout-ms") && err.contains("[10, 600000]"),
            "{err}"
        );
        assert!(!dir.join("run").exists(), "nothing may be written");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_flight_beyond_the_tick_limit_is_refused_before_anything_is_written() {
    let dir = common::scratch(&common::run_id("ticks"));
    let fly = |name: &str, toml: String| {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, toml).expect("write the scenario");
        let args = [
            "launch",
            path.to_str().expect("utf-8"),
            "--layout",
            "sequential",
            "--out",
            name,
        ];
        swarmshow(&dir, &args, None)
    };
    // Asked for directly: 86,000 s at dt = 0.1 ms is 8.6 × 10⁸ ticks.
    let toml = common::tiny_toml(10)
        .replace("dt = 0.002", "dt = 0.0001")
        .replace("duration_s = 0.02", "duration_s = 86000.0");
    let (code, err) = fly("asked", toml);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("simulation.duration_s"), "{err}");
    assert!(err.contains("allowed at most 100000000 ticks"), "{err}");
    assert!(!dir.join("asked").exists(), "nothing may be written");
    // Known only once planned: the path plus an hour's hold at dt = 10 µs.
    let toml = common::tiny_toml(10)
        .replace("dt = 0.002", "dt = 0.00001\nhold_s = 3600.0")
        .replace("duration_s = 0.02\n", "");
    let (code, err) = fly("planned", toml);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("allowed at most 100000000 ticks"), "{err}");
    assert!(!dir.join("planned").exists(), "nothing may be written");
    let _ = std::fs::remove_dir_all(&dir);
}
