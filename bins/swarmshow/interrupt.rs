//! SIGINT, SIGTERM and SIGHUP for the commands that fly nothing (a launch stops its
//! processes through its own handler, `launch/signals.rs`). Their default action ends
//! the process without running a destructor, so an export, a design or a check cut
//! short would leave its `.partial` files: a thread waits for the signal instead,
//! removes every partial file alive in the process (`files::partials`; the run log's
//! kept partial is evidence and not among them) and exits 128 + the signal's number
//! (130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP), as the default action's status
//! reads in a shell. The handler `signal-hook` installs only writes to a pipe
//! (async-signal-safe); the removal runs on that ordinary thread.

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use signal_hook::iterator::Signals;

use swarmshow::files::partials;

/// Start the thread; a signal that cannot be registered keeps its default action.
pub fn remove_partials_on_termination() {
    let Ok(mut signals) = Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            let removed = partials::remove_all_and_hold();
            let name = match sig {
                SIGINT => "SIGINT",
                SIGTERM => "SIGTERM",
                _ => "SIGHUP",
            };
            let line = format!(
                "\nswarmshow: stopped by {name}; removed {} partial file(s)\n",
                removed.len()
            );
            // Straight to the descriptor: the main thread may hold the stderr lock.
            // SAFETY: write(2) of a live buffer to the standard error descriptor.
            unsafe {
                libc::write(2, line.as_ptr().cast(), line.len());
            }
            std::process::exit(128 + sig);
        }
    });
}
