//! A `swarmshow` process a test starts and talks to: its output collected on threads,
//! its run's real id found from its children, its exit waited for within a bound; and
//! the guard that kills what is left of a run when a test fails.

use std::io::{BufRead, BufReader, Read};
use std::process::{Child, Command, Stdio};
use std::thread::JoinHandle;
use std::time::Duration;

use super::{kill_run, run_id_of_children, swarmshow_exe, wait_child, wait_until};

/// A running `swarmshow` child and the threads collecting its output.
pub struct Cli {
    child: Child,
    stdout: Option<JoinHandle<String>>,
    stderr: Option<JoinHandle<Vec<String>>>,
}

impl Cli {
    /// Start `swarmshow ARGS...`; `test_run` goes into its environment so the
    /// watchdog's [`kill_run`] finds it.
    pub fn start(test_run: &str, args: &[&str], env: &[(&str, &str)]) -> Self {
        let mut child = Command::new(swarmshow_exe())
            .args(args)
            .envs(env.iter().copied())
            .env("SWARMSHOW_TEST_LAUNCH_RUN", test_run)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start swarmshow");
        let mut so = child.stdout.take().expect("piped");
        let se = child.stderr.take().expect("piped");
        let stdout = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = so.read_to_string(&mut s);
            s
        });
        let stderr = std::thread::spawn(move || {
            BufReader::new(se)
                .lines()
                .map_while(|l| l.ok())
                .collect::<Vec<_>>()
        });
        Self {
            child,
            stdout: Some(stdout),
            stderr: Some(stderr),
        }
    }

    pub fn pid(&self) -> i32 {
        self.child.id() as i32
    }

    pub fn signal(&self, sig: libc::c_int) {
        // SAFETY: kill(2) on the swarmshow process this test started (not yet waited
        // for, so its PID is still its own).
        unsafe {
            libc::kill(self.pid(), sig);
        }
    }

    /// The run id the launcher gave its processes, once they exist.
    pub fn run_id(&mut self) -> String {
        let mut id = None;
        let mut exited = None;
        let pid = self.pid();
        let child = &mut self.child;
        wait_until("the launcher's children", Duration::from_secs(120), || {
            id = run_id_of_children(pid);
            if id.is_none() {
                exited = child.try_wait().ok().flatten();
            }
            id.is_some() || exited.is_some()
        });
        if let Some(status) = exited {
            let (_, out, err) = self.wait(Duration::from_secs(10));
            panic!("the launcher exited ({status}) before starting its processes: {out}{err:?}");
        }
        id.expect("found")
    }

    /// Wait (bounded) and return the exit status, stdout and stderr lines.
    pub fn wait(&mut self, bound: Duration) -> (std::process::ExitStatus, String, Vec<String>) {
        let status = wait_child(&mut self.child, "swarmshow", bound);
        let out = self
            .stdout
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        let err = self
            .stderr
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        (status, out, err)
    }
}

/// On unwinding, kill what is left of a run the test discovered and remove its files.
pub struct RunGuard(pub Option<String>);

impl Drop for RunGuard {
    fn drop(&mut self) {
        if std::thread::panicking()
            && let Some(run) = &self.0
        {
            kill_run(run);
        }
    }
}
