//! SIGINT/SIGTERM for a launch, through `signal-hook`.
//!
//! Each launch registers its own flag: two launches in one process (tests, a benchmark)
//! each see the signal and neither resets the other's. The handler that `signal-hook`
//! installs only stores to the flags (async-signal-safe); the launcher polls its flag
//! and stops every child it started. Dropping [`StopSignals`] unregisters the flag.
//! (`signal-hook` does not restore the default action once its handler is installed: a
//! SIGINT arriving after the last launch of a process has ended is ignored. The
//! `swarmshow` binary exits right after its launch.)

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use signal_hook::SigId;
use signal_hook::consts::{SIGINT, SIGTERM};

/// One launch's termination flag, set by SIGINT or SIGTERM while it is alive.
pub(crate) struct StopSignals {
    flag: Arc<AtomicBool>,
    ids: Vec<SigId>,
}

impl StopSignals {
    /// Register a fresh flag for SIGINT and SIGTERM. A registration that fails (it can
    /// only for a forbidden signal) leaves that signal to its previous handling.
    pub(crate) fn install() -> Self {
        let flag = Arc::new(AtomicBool::new(false));
        let ids = [SIGINT, SIGTERM]
            .into_iter()
            .filter_map(|sig| signal_hook::flag::register(sig, flag.clone()).ok())
            .collect();
        Self { flag, ids }
    }

    /// Whether SIGINT or SIGTERM arrived since [`StopSignals::install`].
    pub(crate) fn requested(&self) -> bool {
        self.flag.load(Ordering::SeqCst)
    }
}

impl Drop for StopSignals {
    fn drop(&mut self) {
        for id in self.ids.drain(..) {
            signal_hook::low_level::unregister(id);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_launches_see_the_same_signal_and_one_ending_does_not_blind_the_other() {
        let a = StopSignals::install();
        let b = StopSignals::install();
        // SAFETY: raise(2) on this process; the registered handler only sets flags.
        unsafe {
            libc::raise(libc::SIGTERM);
        }
        assert!(a.requested() && b.requested());
        drop(a);
        let c = StopSignals::install();
        assert!(
            !c.requested(),
            "a new launch starts with its own, clear flag"
        );
        // SAFETY: as above.
        unsafe {
            libc::raise(libc::SIGINT);
        }
        assert!(
            c.requested(),
            "the ended launch took nobody's handler with it"
        );
        drop((b, c));
    }
}
