//! The partial files alive in this process: every [`crate::AtomicFile`] not yet
//! committed, dropped or kept ([`crate::AtomicFile::keep_partial`]) is listed here, so
//! that a process ended by a signal — whose default action runs no destructor — can
//! remove them first ([`remove_all_and_hold`], called by the `swarmshow` binary's
//! signal thread before it exits).
//!
//! One mutex guards the list, and a partial is listed before its file is created, so a
//! file is never on disk unlisted; [`remove_all_and_hold`] keeps the mutex locked for
//! the rest of the process, so no partial can appear after it.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The list, even if a thread panicked while holding it (a list of paths stays valid).
fn live() -> MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// Run `create` (which creates the partial file at `path`) with `path` listed; it stays
/// listed when `create` succeeds.
pub(crate) fn register_while<T, E>(
    path: &Path,
    create: impl FnOnce() -> Result<T, E>,
) -> Result<T, E> {
    let mut list = live();
    list.push(path.to_path_buf());
    let r = create();
    if r.is_err() {
        list.pop();
    }
    r
}

/// Take `path` off the list: committed, removed, or kept as evidence.
pub(crate) fn forget(path: &Path) {
    let mut list = live();
    if let Some(k) = list.iter().rposition(|p| p == path) {
        list.swap_remove(k);
    }
}

/// The partial files alive now.
pub fn live_partials() -> Vec<PathBuf> {
    live().clone()
}

/// Remove every live partial file and keep the list locked until the process ends, so
/// no new partial can be created after this (a thread that tries blocks). For a
/// process about to exit on a termination signal; returns the files removed.
pub fn remove_all_and_hold() -> Vec<PathBuf> {
    let list = live();
    let removed = list
        .iter()
        .filter(|p| std::fs::remove_file(p).is_ok())
        .cloned()
        .collect();
    // Held on purpose: the process exits next, and nothing may be written meanwhile.
    std::mem::forget(list);
    removed
}
