//! A run's iceoryx2 resources seen from outside the lockstep: its nodes and the owners of
//! its share subscribers as iceoryx2 lists them, the files it leaves in /dev/shm and the
//! iceoryx2 root, and their removal (docs/design.md §6).

use std::path::PathBuf;

use iceoryx2::config::Config;
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use super::{
    IoxError, Names, PsFactory, Result, create_node, env_root, run_config, run_config_at,
    run_prefix, service_name,
};

/// A node of a run as iceoryx2 lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeEntry {
    /// iceoryx2's unique node id.
    pub id: u128,
    /// Node name (`plant`, `drone-3`), empty when its details are unreadable.
    pub name: String,
    /// Owner process, when known.
    pub pid: Option<i32>,
    /// Whether its process is alive (false: dead, stale resources).
    pub alive: bool,
}

/// Every node of a run, as iceoryx2's `Node::list` sees it. Dead nodes are listed with
/// `alive = false` and, when `clean` is set, their stale resources are removed.
pub fn list_nodes(cfg: &Config, clean: bool) -> Result<Vec<NodeEntry>> {
    let mut out = Vec::new();
    let mut dead = Vec::new();
    let entry = |view: &dyn NodeView, alive: bool| NodeEntry {
        id: view.id().value(),
        name: view
            .details()
            .as_ref()
            .map(|d| d.name().as_str().to_string())
            .unwrap_or_default(),
        pid: view.details().as_ref().map(|d| d.process_id().value()),
        alive,
    };
    Node::<ipc::Service>::list(cfg, |state| {
        match state {
            NodeState::Alive(v) => out.push(entry(&v, true)),
            NodeState::Dead(v) => {
                out.push(entry(&v, false));
                dead.push(v);
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
        }
        CallbackProgression::Continue
    })
    .map_err(|e| IoxError::Middleware(format!("listing the nodes: {e:?}")))?;
    if clean {
        for v in dead {
            // Another process may be cleaning the same node: that is fine.
            let _ = v.try_remove_stale_resources();
        }
    }
    Ok(out)
}

/// The drone id a node name stands for.
pub(super) fn drone_of_name(name: &str) -> Option<usize> {
    name.strip_prefix("drone-")?.parse().ok()
}

/// What [`cleanup_run`] found and removed.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Dead nodes whose stale resources were removed.
    pub dead_nodes: usize,
    /// Files removed from /dev/shm and the iceoryx2 root (including the per-prefix
    /// `..._global_mgmt` segment iceoryx2 leaves after clean exits).
    pub files: Vec<PathBuf>,
}

/// Where iceoryx2 keeps a run's shared-memory objects and files.
fn resource_dirs(cfg: &Config) -> Vec<PathBuf> {
    let root = PathBuf::from(cfg.global.root_path().to_string());
    vec![
        PathBuf::from("/dev/shm"),
        root.clone(),
        PathBuf::from(cfg.global.service_dir().to_string()),
        PathBuf::from(cfg.global.node_dir().to_string()),
    ]
}

/// Every file of a run left in /dev/shm or the iceoryx2 root (its name starts with the
/// run's prefix). Empty after a clean run.
pub fn leftover_files(run_id: &str) -> Result<Vec<PathBuf>> {
    leftover_files_at(run_id, env_root()?.as_deref())
}

/// The entries of one of iceoryx2's directories; `None` when it does not exist (no run
/// has made it yet).
fn entries_of(dir: &std::path::Path) -> Result<Option<std::fs::ReadDir>> {
    match std::fs::read_dir(dir) {
        Ok(e) => Ok(Some(e)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(reason) => Err(IoxError::Io {
            path: dir.display().to_string(),
            reason,
        }),
    }
}

/// [`leftover_files`] of a domain under an explicit iceoryx2 root.
pub fn leftover_files_at(run_id: &str, root: Option<&std::path::Path>) -> Result<Vec<PathBuf>> {
    let cfg = run_config_at(run_id, root)?;
    let prefix = run_prefix(run_id);
    let node_dir = PathBuf::from(cfg.global.node_dir().to_string());
    let mut out = Vec::new();
    for dir in resource_dirs(&cfg) {
        let Some(entries) = entries_of(&dir)? else {
            continue;
        };
        for e in entries.flatten() {
            let path = e.path();
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                out.push(path);
            } else if dir == node_dir && path.is_dir() && holds_prefixed(&path, &prefix) {
                // A node's directory is named by its id; its files carry the run's
                // prefix. One whose node died without a trace that iceoryx2 recognises
                // as dead (killed while its monitor was being set up or torn down) is
                // not removed by the dead-node cleanup and must go with the run.
                out.push(path);
            }
        }
    }
    out.sort();
    out.dedup();
    Ok(out)
}

/// The run ids that have files in /dev/shm or under the iceoryx2 root `root` (`None`:
/// iceoryx2's default), sorted: every name of the form `swarmshow_<run id>_...`
/// ([`run_prefix`]), and the run ids of the files inside node directories. What a run
/// killed before its cleanup left behind is found here by [`leftover_files_at`] and
/// removed by [`cleanup_run_at`].
pub fn runs_with_files_at(root: Option<&std::path::Path>) -> Result<Vec<String>> {
    // The directories depend on the root only, not on the run's prefix.
    let cfg = run_config_at("any", root)?;
    let node_dir = PathBuf::from(cfg.global.node_dir().to_string());
    let mut ids = Vec::new();
    let mut note = |name: &std::ffi::OsStr| {
        let name = name.to_string_lossy();
        if let Some(id) = name
            .strip_prefix("swarmshow_")
            .and_then(|rest| rest.split_once('_'))
            .map(|(id, _)| id)
            .filter(|id| super::validate_run_id(id).is_ok())
        {
            ids.push(id.to_string());
        }
    };
    for dir in resource_dirs(&cfg) {
        let Some(entries) = entries_of(&dir)? else {
            continue;
        };
        for e in entries.flatten() {
            note(&e.file_name());
            if dir == node_dir && e.path().is_dir() {
                for f in std::fs::read_dir(e.path()).into_iter().flatten().flatten() {
                    note(&f.file_name());
                }
            }
        }
    }
    ids.sort();
    ids.dedup();
    Ok(ids)
}

/// Check that iceoryx2 can keep a run's files under the root `root` (`None`: iceoryx2's
/// default) and its shared memory in /dev/shm, before any process relies on it: the
/// root is created if missing (as iceoryx2 would), and a file is created and removed in
/// each. The error names the directory and what failed.
pub fn check_root_at(
    root: Option<&std::path::Path>,
) -> std::result::Result<(), (PathBuf, std::io::Error)> {
    let cfg = run_config_at("any", root)
        .map_err(|e| (PathBuf::from("/"), std::io::Error::other(e.to_string())))?;
    let root = PathBuf::from(cfg.global.root_path().to_string());
    std::fs::create_dir_all(&root).map_err(|e| (root.clone(), e))?;
    for dir in [root, PathBuf::from("/dev/shm")] {
        if !dir.is_dir() {
            let e = std::io::Error::new(std::io::ErrorKind::NotADirectory, "not a directory");
            return Err((dir, e));
        }
        // Not the run prefix: `swarmshow clean` must never take it for a run's file.
        let probe = dir.join(format!(".swarmshow-probe-{}", std::process::id()));
        std::fs::File::create(&probe).map_err(|e| (dir.clone(), e))?;
        let _ = std::fs::remove_file(&probe);
    }
    Ok(())
}

/// Whether directory `dir` holds a file whose name starts with `prefix`.
fn holds_prefixed(dir: &std::path::Path, prefix: &str) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| {
        entries
            .flatten()
            .any(|e| e.file_name().to_string_lossy().starts_with(prefix))
    })
}

/// Remove everything of run `run_id` from /dev/shm and the iceoryx2 root: when no node
/// of the run is alive, every file with the run's prefix: a killed run's dead nodes'
/// files with the rest, among them the small `..._global_mgmt` segment iceoryx2 leaves
/// even after clean exits. Refuses with [`IoxError::StillRunning`] to touch the files
/// of a run that has live processes (and then removes only the stale resources of its
/// dead nodes, through iceoryx2).
pub fn cleanup_run(run_id: &str) -> Result<CleanupReport> {
    cleanup_run_at(run_id, env_root()?.as_deref())
}

/// [`cleanup_run`] of a domain under an explicit iceoryx2 root.
pub fn cleanup_run_at(run_id: &str, root: Option<&std::path::Path>) -> Result<CleanupReport> {
    let cfg = run_config_at(run_id, root)?;
    // Once every node is dead, removing each one's stale resources through iceoryx2
    // (it opens every service the node used: seconds for a swarm of hundreds) is work
    // for nothing, since every file of the run goes next; only while the run lives
    // are the dead nodes' resources released one by one.
    let mut nodes = list_nodes(&cfg, false)?;
    if nodes.iter().any(|n| n.alive) {
        nodes = list_nodes(&cfg, true)?;
    }
    let mut report = CleanupReport {
        dead_nodes: nodes.iter().filter(|n| !n.alive).count(),
        files: Vec::new(),
    };
    let live: Vec<String> = nodes
        .iter()
        .filter(|n| n.alive)
        .map(|n| match n.pid {
            Some(p) => format!("{} (pid {p})", n.name),
            None => n.name.clone(),
        })
        .collect();
    if !live.is_empty() {
        return Err(IoxError::StillRunning {
            run: run_id.to_string(),
            live: live.join(", "),
        });
    }
    for path in leftover_files_at(run_id, root)? {
        let r = if path.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        match r {
            Ok(()) => report.files.push(path),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(reason) => {
                return Err(IoxError::Io {
                    path: path.display().to_string(),
                    reason,
                });
            }
        }
    }
    Ok(report)
}

/// Subscribers of every share service of a run, as iceoryx2 lists its ports: entry `i`
/// holds the drone ids (from their node names) owning a subscriber of drone i's share
/// service, sorted; `None` when that service does not exist (yet). Nodes whose name is
/// not a drone's are reported as `usize::MAX`.
pub fn share_subscribers(run_id: &str, n: usize) -> Result<Vec<Option<Vec<usize>>>> {
    let cfg = run_config(run_id)?;
    let names = Names {
        run: run_id.to_string(),
    };
    let nodes = list_nodes(&cfg, false)?;
    let node = create_node(&cfg, run_id, "inspector")?;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let sname = service_name(&names.share(i))?;
        let Ok(f) = node
            .service_builder(&sname)
            .publish_subscribe::<crate::wire::Wire<swarmshow_core::msg::Share>>()
            .open()
        else {
            out.push(None);
            continue;
        };
        out.push(Some(subscriber_drones(&f, &nodes)));
    }
    Ok(out)
}

/// Drone ids owning the subscribers of a service (via node names), sorted.
fn subscriber_drones<T: std::fmt::Debug>(f: &PsFactory<T>, nodes: &[NodeEntry]) -> Vec<usize>
where
    crate::wire::Wire<T>: ZeroCopySend,
{
    let mut ids = Vec::new();
    f.dynamic_config().list_subscribers(|d| {
        let owner = nodes.iter().find(|e| e.id == d.node_id.value());
        ids.push(
            owner
                .and_then(|e| drone_of_name(&e.name))
                .unwrap_or(usize::MAX),
        );
        CallbackProgression::Continue
    });
    ids.sort_unstable();
    ids
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::iox::{PLANT_NODE_NAME, drone_node_name};

    #[test]
    fn cleanup_removes_a_node_directory_that_iceoryx2_no_longer_lists() {
        // What a node SIGKILLed at the wrong moment leaves: its directory under the
        // node dir, named by its id, holding files with the run's prefix.
        let run = format!("u{}-orphan", std::process::id());
        let cfg = run_config(&run).expect("config");
        let dir = PathBuf::from(cfg.global.node_dir().to_string()).join(format!(
            "9{}{}",
            std::process::id(),
            run.len()
        ));
        std::fs::create_dir_all(&dir).expect("node dir");
        let file = dir.join(format!("{}1234.port_tag", run_prefix(&run)));
        std::fs::write(&file, b"").expect("tag");
        assert!(leftover_files(&run).expect("listing").contains(&dir));
        let report = cleanup_run(&run).expect("cleanup");
        assert!(report.files.contains(&dir), "{:?}", report.files);
        assert!(!dir.exists(), "the orphaned node directory is removed");
        assert!(leftover_files(&run).expect("listing").is_empty());
    }

    #[test]
    fn the_runs_with_files_are_found_by_their_prefix() {
        let run = format!("u{}-found", std::process::id());
        let shm = PathBuf::from("/dev/shm").join(format!("{}test", run_prefix(&run)));
        std::fs::write(&shm, b"").expect("a segment");
        let found = runs_with_files_at(None).expect("listing");
        let _ = std::fs::remove_file(&shm);
        assert!(found.contains(&run), "{found:?}");
        assert!(
            found
                .iter()
                .all(|id| crate::iox::validate_run_id(id).is_ok()),
            "{found:?}"
        );
    }

    #[test]
    fn drone_names_round_trip() {
        assert_eq!(drone_of_name(&drone_node_name(17)), Some(17));
        assert_eq!(drone_of_name(PLANT_NODE_NAME), None);
    }
}
