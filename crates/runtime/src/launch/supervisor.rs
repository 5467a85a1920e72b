//! The launcher's children: spawned into one process group, their stderr echoed with
//! their names, reaped with `wait4` so each one's peak memory comes from the kernel
//! (`ru_maxrss`), and stopped by PID (SIGTERM, then SIGKILL) when the run ends early.

use std::io::{BufRead, BufReader, Write};
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::{LaunchError, Result, read_summary};

/// How one child process ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProcessExit {
    /// `plant`, `drone 3`.
    pub name: String,
    /// Its process id.
    pub pid: u32,
    /// Exit code, when it exited.
    pub code: Option<i32>,
    /// Signal, when one killed it.
    pub signal: Option<i32>,
    /// Its peak resident set, kB: `ru_maxrss` from `wait4` when it was reaped. Linux
    /// counts the launcher's resident set at the moment of the spawn into it (the exec
    /// leaves the vfork-shared memory's high-water mark to the child), so this is
    /// max(the child's own peak, [`super::LaunchReport::launcher_rss_kb`]).
    pub peak_rss_kb: Option<u64>,
    /// The last lines it wrote to stderr.
    pub last_stderr: Vec<String>,
}

impl ProcessExit {
    /// Exited with status 0.
    pub fn success(&self) -> bool {
        self.code == Some(0)
    }
}

impl std::fmt::Display for ProcessExit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} (pid {}) ", self.name, self.pid)?;
        match (self.code, self.signal) {
            (Some(c), _) => write!(f, "exited with status {c}")?,
            (None, Some(s)) => write!(f, "was killed by signal {s}")?,
            (None, None) => write!(f, "ended in an unknown way")?,
        }
        if let Some(kb) = self.peak_rss_kb {
            write!(f, ", peak RSS {:.1} MB", kb as f64 / 1024.0)?;
        }
        if !self.success()
            && let Some(l) = self.last_stderr.last()
        {
            write!(f, ": {l}")?;
        }
        Ok(())
    }
}

/// One spawned child and the thread echoing its stderr.
pub(crate) struct Supervised {
    pub(crate) name: String,
    child: Child,
    pub(crate) exit: Option<ProcessExit>,
    echo: Option<JoinHandle<Vec<String>>>,
}

const TAIL_LINES: usize = 8;

/// The children of one launch, in one process group (the plant's pid is its id), so
/// that a terminal's SIGINT reaches the launcher alone and the launcher decides how the
/// run ends.
pub(crate) struct Children {
    pub(crate) list: Vec<Supervised>,
    group: Option<libc::pid_t>,
    /// The launcher's resident set when it spawned the first child, kB.
    pub(crate) launcher_rss_kb: Option<u64>,
}

/// Forget this process's resident-set high-water mark (`/proc/self/clear_refs`, 5), so
/// that what a child inherits into its `ru_maxrss` at exec is the launcher's current
/// resident set, not the peak of its planning; returns the current set, kB.
fn reset_peak_rss() -> Option<u64> {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

impl Children {
    pub(crate) fn with_capacity(n: usize) -> Self {
        Self {
            list: Vec::with_capacity(n),
            group: None,
            launcher_rss_kb: None,
        }
    }

    /// Start `exe ARGS` as child `name` (stdin and stdout closed, stderr piped and
    /// echoed as `[name] line` when `echo`).
    pub(crate) fn spawn(
        &mut self,
        name: &str,
        exe: &Path,
        args: &[String],
        env: &[(String, String)],
        echo: bool,
    ) -> Result<()> {
        if self.list.is_empty() {
            self.launcher_rss_kb = reset_peak_rss();
        }
        let mut child = Command::new(exe)
            .args(args)
            .envs(env.iter().map(|(k, v)| (k, v)))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            // The first child founds the group, the others join it.
            .process_group(self.group.unwrap_or(0))
            .spawn()
            .map_err(|reason| LaunchError::Spawn {
                what: name.to_string(),
                path: exe.display().to_string(),
                reason,
            })?;
        self.group.get_or_insert(child.id() as libc::pid_t);
        let stderr = child.stderr.take();
        let tag = format!("[{name}]");
        let echo = stderr.map(|err| {
            std::thread::spawn(move || {
                let mut tail: Vec<String> = Vec::new();
                for line in BufReader::new(err).lines().map_while(|l| l.ok()) {
                    if echo {
                        let mut e = std::io::stderr().lock();
                        let _ = writeln!(e, "{tag} {line}");
                    }
                    if tail.len() == TAIL_LINES {
                        tail.remove(0);
                    }
                    tail.push(line);
                }
                tail
            })
        });
        self.list.push(Supervised {
            name: name.to_string(),
            child,
            exit: None,
            echo,
        });
        Ok(())
    }

    /// Reap every child that has exited; true when all have.
    pub(crate) fn poll_all(&mut self) -> bool {
        let mut all = true;
        for c in self.list.iter_mut() {
            all &= c.poll();
        }
        all
    }

    /// Stop every child still running: SIGTERM, then SIGKILL after `grace`; every
    /// child is reaped on return.
    pub(crate) fn stop_all(&mut self, grace: Duration) {
        self.signal_all(libc::SIGTERM);
        let started = Instant::now();
        while started.elapsed() < grace {
            if self.poll_all() {
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        self.signal_all(libc::SIGKILL);
        for c in self.list.iter_mut() {
            c.reap(true);
        }
    }

    /// `sig` to every unreaped child, by PID. (The group id would reach them in one
    /// call, but also any process a child started: the launcher signals only what it
    /// started itself.)
    fn signal_all(&mut self, sig: libc::c_int) {
        for c in self.list.iter_mut() {
            c.signal(sig);
        }
    }

    pub(crate) fn exits(&self) -> Vec<ProcessExit> {
        self.list.iter().filter_map(|c| c.exit.clone()).collect()
    }

    /// Once the plant has exited after a completed flight, a drone it declared lost
    /// must not outlive the run: one that never answers again (stopped, hung) cannot
    /// act on its stop frame, so it is killed by PID and reaped here.
    pub(crate) fn kill_lost_drones(&mut self, summary: &Path) {
        if !self.list[0].exit.as_ref().is_some_and(ProcessExit::success) {
            return;
        }
        let lost = lost_drone_names(summary);
        for c in self.list.iter_mut().skip(1) {
            if lost.contains(&c.name) && !c.poll() {
                c.signal(libc::SIGKILL);
                c.reap(true);
            }
        }
    }
}

/// `drone I` for every drone the plant declared lost, from the `summary.json` it
/// wrote after a completed flight; empty when there is none.
pub(crate) fn lost_drone_names(summary: &Path) -> Vec<String> {
    read_summary(summary)
        .map(|s| s.lost_drones.iter().map(|d| format!("drone {d}")).collect())
        .unwrap_or_default()
}

impl Supervised {
    /// Reap the child if it has exited.
    fn poll(&mut self) -> bool {
        self.reap(false)
    }

    /// Reap the child with `wait4` (blocking when `block`), recording its status and
    /// peak memory; true once it has been reaped.
    fn reap(&mut self, block: bool) -> bool {
        if self.exit.is_some() {
            return true;
        }
        let pid = self.child.id() as libc::pid_t;
        let mut status: libc::c_int = 0;
        // SAFETY: a zeroed rusage for wait4 to fill, on the pid of our own child that
        // has not been reaped yet (`exit` is None); the `Child` handle is never waited
        // on, so the pid is reaped exactly once.
        let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
        let flags = if block { 0 } else { libc::WNOHANG };
        let got = loop {
            let r = unsafe { libc::wait4(pid, &mut status, flags, &mut usage) };
            if r == -1 && std::io::Error::last_os_error().raw_os_error() == Some(libc::EINTR) {
                continue;
            }
            break r;
        };
        if got != pid {
            return false;
        }
        let tail = self
            .echo
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        let exited = libc::WIFEXITED(status);
        let signalled = libc::WIFSIGNALED(status);
        self.exit = Some(ProcessExit {
            name: self.name.clone(),
            pid: pid as u32,
            code: exited.then(|| libc::WEXITSTATUS(status)),
            signal: signalled.then(|| libc::WTERMSIG(status)),
            // Linux reports ru_maxrss in kB.
            peak_rss_kb: (usage.ru_maxrss > 0).then_some(usage.ru_maxrss as u64),
            last_stderr: tail,
        });
        true
    }

    /// Send `sig` to this child, by PID, unless it has been reaped (then its PID may
    /// belong to someone else).
    fn signal(&mut self, sig: libc::c_int) {
        if !self.poll() {
            // SAFETY: kill(2) on the PID of our own unreaped child.
            unsafe {
                libc::kill(self.child.id() as libc::pid_t, sig);
            }
        }
    }
}
