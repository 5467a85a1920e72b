//! `swarmshow clean`: what runs killed before their cleanup (a SIGKILLed launcher, a
//! crashed host) left in /dev/shm and the iceoryx2 root, found by the run prefix
//! iceoryx2's files carry (`swarmshow_<run id>_`), grouped by run id, and removed for
//! the runs that are dead.
//!
//! A run is live, and nothing of it is touched, when any of these holds: iceoryx2 lists
//! a live node of it; a live process carries `--run <id>` in its arguments (its plant,
//! a drone, a host agent); or its id is one [`super::new_run_id`] made, `r<pid>-…`, and
//! that launcher's process is alive and a swarmshow binary.

use std::path::{Path, PathBuf};

use swarmshow_transport::iox::{self, NodeEntry};

use super::Result;

/// One run's files and whether it is alive.
#[derive(Debug, Clone)]
pub struct RunLeftovers {
    /// The run id (for a host of a multi-host run, its domain id).
    pub run_id: String,
    /// Its files in /dev/shm (shared-memory segments) and under the iceoryx2 root.
    pub files: Vec<PathBuf>,
    /// Its nodes as iceoryx2 lists them, with their owners' PIDs and liveness.
    pub nodes: Vec<NodeEntry>,
    /// Live processes of the run: nodes' owners, processes carrying `--run <id>`, and
    /// its launcher.
    pub live_pids: Vec<i32>,
    /// What was removed (empty for a live run and with `dry_run`).
    pub removed: Vec<PathBuf>,
}

impl RunLeftovers {
    /// Whether any process of the run is alive: then nothing of it is removed.
    pub fn live(&self) -> bool {
        !self.live_pids.is_empty() || self.nodes.iter().any(|n| n.alive)
    }

    /// How many of its files are shared-memory segments in /dev/shm.
    pub fn segments(&self) -> usize {
        self.files
            .iter()
            .filter(|f| f.starts_with("/dev/shm"))
            .count()
    }
}

/// Find every run with files in /dev/shm or under the iceoryx2 root `root` (`None`:
/// [`iox::env_root`], else iceoryx2's default), or only run `only`; remove the files
/// of the dead ones unless `dry_run`. Live runs are listed and kept.
pub fn clean(root: Option<&Path>, only: Option<&str>, dry_run: bool) -> Result<Vec<RunLeftovers>> {
    let env = iox::env_root()?;
    let root = root.or(env.as_deref());
    let ids = match only {
        Some(id) => {
            iox::validate_run_id(id)?;
            vec![id.to_string()]
        }
        None => iox::runs_with_files_at(root)?,
    };
    let mut out = Vec::new();
    for run_id in ids {
        let files = iox::leftover_files_at(&run_id, root)?;
        if files.is_empty() {
            continue;
        }
        let cfg = iox::run_config_at(&run_id, root)?;
        let mut nodes = iox::list_nodes(&cfg, false)?;
        // In an order a reader expects, not iceoryx2's directory order: the plant (or a
        // host's agent) first, then the drones by number, then anything else by name.
        nodes.sort_by_key(|n| {
            let drone = n
                .name
                .strip_prefix("drone-")
                .and_then(|k| k.parse::<u64>().ok());
            (n.name.starts_with("drone-"), drone, n.name.clone())
        });
        let mut live_pids: Vec<i32> = nodes
            .iter()
            .filter(|n| n.alive)
            .filter_map(|n| n.pid)
            .collect();
        live_pids.extend(processes_of(&run_id));
        live_pids.sort_unstable();
        live_pids.dedup();
        let mut run = RunLeftovers {
            run_id,
            files,
            nodes,
            live_pids,
            removed: Vec::new(),
        };
        if !run.live() && !dry_run {
            run.removed = iox::cleanup_run_at(&run.run_id, root)?.files;
        }
        out.push(run);
    }
    Ok(out)
}

/// Live processes of run `run_id` not seen through iceoryx2: those carrying
/// `--run <run_id>` in their arguments, and the launcher that named the run
/// (`r<pid>-…`) while it runs a swarmshow binary.
fn processes_of(run_id: &str) -> Vec<i32> {
    let me = std::process::id() as i32;
    let launcher: Option<i32> = run_id
        .strip_prefix('r')
        .and_then(|rest| rest.split('-').next())
        .and_then(|pid| pid.parse().ok());
    let mut out = Vec::new();
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return out;
    };
    for e in dir.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<i32>().ok()) else {
            continue;
        };
        if pid == me || zombie(pid) {
            continue;
        }
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<&[u8]> = cmd.split(|&b| b == 0).collect();
        let carries = args
            .windows(2)
            .any(|w| w[0] == b"--run" && w[1] == run_id.as_bytes());
        let names_it = Some(pid) == launcher
            && args.first().is_some_and(|exe| {
                Path::new(&*String::from_utf8_lossy(exe))
                    .file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with("swarmshow"))
            });
        if carries || names_it {
            out.push(pid);
        }
    }
    out
}

/// Whether `pid` is a zombie (or gone): it holds nothing any more.
fn zombie(pid: i32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| {
            s.rsplit(')')
                .next()
                .map(|r| r.trim_start().starts_with('Z'))
        })
        .unwrap_or(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dead_runs_segment_is_removed_and_a_dry_run_removes_nothing() {
        let run = format!("u{}-dead", std::process::id());
        let seg = PathBuf::from("/dev/shm").join(format!("{}bell", iox::run_prefix(&run)));
        std::fs::write(&seg, b"").expect("a segment");
        let dry = clean(None, Some(&run), true).expect("dry run");
        assert_eq!(dry.len(), 1, "{dry:?}");
        assert!(!dry[0].live() && dry[0].removed.is_empty() && seg.exists());
        assert_eq!(dry[0].segments(), 1);
        let done = clean(None, Some(&run), false).expect("clean");
        assert_eq!(done[0].removed, vec![seg.clone()]);
        assert!(!seg.exists());
        assert!(clean(None, Some(&run), false).expect("again").is_empty());
    }

    #[test]
    fn a_run_whose_process_is_alive_is_kept() {
        // This test process plays the run's launcher: `r<its pid>-…`, a swarmshow
        // test binary.
        let run = format!("r{}-0-live", std::process::id());
        let seg = PathBuf::from("/dev/shm").join(format!("{}bell", iox::run_prefix(&run)));
        std::fs::write(&seg, b"").expect("a segment");
        // `processes_of` skips its caller; a child carrying `--run` stands in.
        let mut child = std::process::Command::new("sh")
            .args(["-c", "sleep 30; :", "--run", &run])
            .spawn()
            .expect("sleep");
        // Until the child has exec'd, its command line is this test binary's: wait for
        // `--run` to show (a loaded machine can take a while), at most 10 s.
        let cmdline = PathBuf::from(format!("/proc/{}/cmdline", child.id()));
        let started = std::time::Instant::now();
        while !std::fs::read(&cmdline)
            .map(|c| c.split(|b| *b == 0).any(|a| a == run.as_bytes()))
            .unwrap_or(false)
        {
            assert!(
                started.elapsed() < std::time::Duration::from_secs(10),
                "the child never showed `--run {run}`"
            );
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let found = clean(None, Some(&run), false).expect("clean");
        let _ = child.kill();
        let _ = child.wait();
        let left = seg.exists();
        let _ = std::fs::remove_file(&seg);
        assert_eq!(found.len(), 1, "{found:?}");
        assert!(found[0].live(), "{found:?}");
        assert!(found[0].live_pids.contains(&(child.id() as i32)));
        assert!(
            left && found[0].removed.is_empty(),
            "a live run's files stay"
        );
    }
}
