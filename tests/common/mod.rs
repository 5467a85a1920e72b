//! Shared helpers of the multi-process tests: unique run ids, scratch directories, the
//! sibling binaries, a watchdog that turns a hang into a failure (and kills the run's
//! processes by PID), and the check that a run left nothing in /dev/shm or the
//! iceoryx2 root. The leftover check reads the directories itself rather than trusting
//! the library's own cleanup code.
#![allow(dead_code)]

pub mod cli;

use std::path::{Path, PathBuf};
use std::process::Child;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use swarmshow::config::{Scenario, ValidScenario};

/// A run id unique to this test process and call: `t<pid>-<n>-<tag>`.
pub fn run_id(tag: &str) -> String {
    static N: AtomicU32 = AtomicU32::new(0);
    let tag: String = tag
        .chars()
        .filter(|c| c.is_ascii_alphanumeric())
        .take(16)
        .collect::<String>();
    format!(
        "t{}-{}-{tag}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// A fresh scratch directory for one test (removed first if it exists).
pub fn scratch(run_id: &str) -> PathBuf {
    let p = std::env::temp_dir().join("swarmshow-tests").join(run_id);
    let _ = std::fs::remove_dir_all(&p);
    std::fs::create_dir_all(&p).expect("create a scratch directory");
    p
}

/// The directory holding the package's binaries.
pub fn bin_dir() -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_swarmshow-plant"))
        .parent()
        .expect("binaries live in a directory")
        .to_path_buf()
}

/// `swarmshow-plant`.
pub fn plant_exe() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_swarmshow-plant"))
}

/// `swarmshow-drone`.
pub fn drone_exe() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_swarmshow-drone"))
}

/// `swarmshow`.
pub fn swarmshow_exe() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_swarmshow"))
}

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A short test scenario: 4 drones on a path graph, `ticks` ticks, every tick logged,
/// wind gusts on (so the keyed randomness is exercised), no obstacles.
pub fn tiny_toml(ticks: u64) -> String {
    include_str!("../fixtures/tiny.toml").replace("DURATION_S", &(ticks as f64 * 0.002).to_string())
}

/// [`tiny_toml`] for a flight that a test interrupts in mid-flight: every 10th tick
/// logged, so that its whole log (which the launcher checks against the free disk
/// before it starts anything: 3.6 GB at every tick for 2,000,000 ticks) stays small.
pub fn long_toml(ticks: u64) -> String {
    tiny_toml(ticks).replace("log_every = 1\n", "log_every = 10\n")
}

/// [`long_toml`] parsed.
pub fn long(ticks: u64) -> ValidScenario {
    Scenario::from_toml(&long_toml(ticks), "long test scenario")
        .expect("the long scenario is valid")
}

/// [`tiny_toml`] parsed.
pub fn tiny(ticks: u64) -> ValidScenario {
    Scenario::from_toml(&tiny_toml(ticks), "tiny test scenario")
        .expect("the tiny scenario is valid")
}

/// How much longer than on a quiet machine every bounded wait of the tests may take:
/// `SWARMSHOW_TEST_TIME_SCALE` (≥ 1), default 4. The bounds only catch hangs; a test
/// never fails because a loaded machine made it slow (its assertions are about what
/// happened, not when), so the default leaves room for both cores busy with other work.
pub fn time_scale() -> f64 {
    match std::env::var("SWARMSHOW_TEST_TIME_SCALE") {
        Ok(v) => match v.parse::<f64>() {
            Ok(x) if x.is_finite() && x >= 1.0 => x,
            _ => panic!("SWARMSHOW_TEST_TIME_SCALE={v:?}: give a number ≥ 1"),
        },
        Err(_) => 4.0,
    }
}

/// `quiet`, the bound on a quiet machine, scaled by [`time_scale`].
pub fn bound(quiet: Duration) -> Duration {
    quiet.mul_f64(time_scale())
}

/// Run `body` on its own thread; if it has not finished within `deadline` (scaled by
/// [`time_scale`]), kill every process of `run_id` by PID, remove the run's shared
/// memory, and fail the test instead of hanging.
pub fn watchdog<T: Send + 'static>(
    run_id: &str,
    deadline: Duration,
    body: impl FnOnce() -> T + Send + 'static,
) -> T {
    let deadline = bound(deadline);
    let (tx, rx) = std::sync::mpsc::channel();
    let handle = std::thread::spawn(move || {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(body));
        let _ = tx.send(());
        r
    });
    match rx.recv_timeout(deadline) {
        Ok(()) => match handle.join() {
            Ok(Ok(v)) => v,
            Ok(Err(panic)) | Err(panic) => {
                // A failed test must not leave its processes or shared memory behind.
                kill_run(run_id);
                std::panic::resume_unwind(panic)
            }
        },
        Err(_) => {
            let pids = kill_run(run_id);
            panic!("watchdog: run {run_id} still going after {deadline:?}; killed pids {pids:?}");
        }
    }
}

/// Kill every process of `run_id` by PID and remove the run's shared memory; returns
/// the PIDs killed.
pub fn kill_run(run_id: &str) -> Vec<i32> {
    let pids = run_pids(run_id);
    for &p in &pids {
        // SAFETY: kill(2) on processes whose command line carries this test's unique
        // run id: only processes this test started.
        unsafe {
            libc::kill(p, libc::SIGKILL);
        }
    }
    if !pids.is_empty() {
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = swarmshow::launch::cleanup_run(run_id);
    pids
}

/// PIDs of the live processes whose command line holds `--run <run_id>` (or runs this
/// run's launcher, which carries it in its environment): only this test's processes,
/// since the id is unique.
pub fn run_pids(run_id: &str) -> Vec<i32> {
    let mut out = Vec::new();
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return out;
    };
    for e in dir.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<i32>().ok()) else {
            continue;
        };
        if pid == std::process::id() as i32 {
            continue;
        }
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<&[u8]> = cmd.split(|&b| b == 0).collect();
        let ours = args
            .windows(2)
            .any(|w| w[0] == b"--run" && w[1] == run_id.as_bytes());
        let launcher = std::fs::read(e.path().join("environ")).is_ok_and(|env| {
            env.split(|&b| b == 0)
                .any(|v| v == format!("SWARMSHOW_TEST_LAUNCH_RUN={run_id}").as_bytes())
        });
        if (ours || launcher) && !is_zombie(pid) {
            out.push(pid);
        }
    }
    out
}

fn is_zombie(pid: i32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| {
            s.rsplit(')')
                .next()
                .map(|r| r.trim_start().starts_with('Z'))
        })
        .unwrap_or(true)
}

/// The iceoryx2 prefix of a run, spelled out here so the check does not depend on the
/// code under test.
pub fn prefix(run_id: &str) -> String {
    format!("swarmshow_{run_id}_")
}

/// Every file or shared-memory object with the run's prefix in /dev/shm or anywhere
/// under the iceoryx2 root (/tmp/iceoryx2).
pub fn leftovers(run_id: &str) -> Vec<PathBuf> {
    leftovers_at(run_id, Path::new("/tmp/iceoryx2"))
}

/// [`leftovers`] with the iceoryx2 root `root` (a host of a multi-host run has its own).
pub fn leftovers_at(run_id: &str, root: &Path) -> Vec<PathBuf> {
    let p = prefix(run_id);
    let mut out = Vec::new();
    let mut stack = vec![PathBuf::from("/dev/shm"), root.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let path = e.path();
            if e.file_name().to_string_lossy().contains(&p) {
                out.push(path.clone());
            }
            if d != Path::new("/dev/shm") && path.is_dir() {
                stack.push(path);
            }
        }
    }
    out.sort();
    out
}

/// Fail when the run left anything in /dev/shm or the iceoryx2 root.
pub fn assert_no_leftovers(run_id: &str) {
    let left = leftovers(run_id);
    assert!(
        left.is_empty(),
        "run {run_id} left shared memory behind: {left:?}"
    );
}

/// Wait for a child, bounded ([`bound`] of `quiet`); kill it and fail on timeout.
pub fn wait_child(child: &mut Child, what: &str, quiet: Duration) -> std::process::ExitStatus {
    let bound = self::bound(quiet);
    let started = Instant::now();
    loop {
        if let Ok(Some(status)) = child.try_wait() {
            return status;
        }
        if started.elapsed() >= bound {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what} still running after {bound:?}; killed it");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Poll `cond` every few milliseconds until it holds or [`bound`] of `quiet` passes.
pub fn wait_until(what: &str, quiet: Duration, mut cond: impl FnMut() -> bool) {
    let bound = self::bound(quiet);
    let started = Instant::now();
    while !cond() {
        assert!(
            started.elapsed() < bound,
            "timed out after {bound:?} waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The arguments of a live process, or `None` when it is gone.
pub fn cmdline(pid: i32) -> Option<Vec<String>> {
    let raw = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
    Some(
        raw.split(|&b| b == 0)
            .filter(|a| !a.is_empty())
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect(),
    )
}

/// The value following `flag` in a process's arguments.
pub fn arg_after(args: &[String], flag: &str) -> Option<String> {
    args.windows(2).find(|w| w[0] == flag).map(|w| w[1].clone())
}

/// The live children of PID `parent` (from each process's `/proc/<pid>/stat`).
pub fn children_of(parent: i32) -> Vec<i32> {
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for e in dir.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<i32>().ok()) else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // Fields after the command name: state, ppid, ...
        let ppid = stat
            .rsplit(')')
            .next()
            .and_then(|r| r.split_whitespace().nth(1))
            .and_then(|p| p.parse::<i32>().ok());
        if ppid == Some(parent) {
            out.push(pid);
        }
    }
    out
}

/// The run id a launcher (PID `parent`) gave its children, read from the `--run`
/// argument of a live child of it; `None` before the children exist.
pub fn run_id_of_children(parent: i32) -> Option<String> {
    children_of(parent)
        .into_iter()
        .find_map(|pid| cmdline(pid).and_then(|a| arg_after(&a, "--run")))
}

/// The PID of drone `i` of run `run_id` (a live `swarmshow-drone --run ID --drone I`).
pub fn drone_pid(run_id: &str, i: usize) -> Option<i32> {
    run_pids(run_id).into_iter().find(|&p| {
        cmdline(p).is_some_and(|a| {
            arg_after(&a, "--run").as_deref() == Some(run_id)
                && arg_after(&a, "--drone") == Some(i.to_string())
        })
    })
}

/// Whether PID `pid` exists at all (a zombie counts: it has not been reaped).
pub fn pid_exists(pid: i32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

/// A fresh scratch directory for one test, removed when dropped (for the tests that
/// fly in process and need no run id).
pub struct TempDir(pub PathBuf);

impl TempDir {
    /// `<tmp>/swarmshow-<name>-<pid>`, emptied first.
    pub fn new(name: &str) -> Self {
        let p = std::env::temp_dir().join(format!("swarmshow-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        Self(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
