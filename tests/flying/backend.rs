//! The backends of the lockstep contract, one factory each, for the generic tests.
//!
//! The contract itself is the transport crate's two traits, `PlantLink` and
//! `DroneLink` (docs/design.md §2.2). A backend is one way of putting a plant and N
//! drones on either end of them: the sequential loop, the worker pool, a thread per
//! drone, a process per drone over iceoryx2, and (feature `multi-host`) processes on
//! several "hosts" joined by the Zenoh bridge. [`Backend`] is the factory a generic test
//! is written against: it says how to fly a run in that backend and what the backend
//! guarantees at the end of every run, so a contract is one function
//! `fn contract<B: Backend>()` and each backend an instantiation.
//!
//! Why here, in the test support, and not in the transport crate: two of the five
//! backends are real OS processes started by the launcher (`swarmshow-plant`,
//! `swarmshow-drone`, `swarmshow host-agent`), so their factory cannot live below the
//! runtime, and the runtime already has the one entry point for every backend,
//! [`launch`] (a [`Layout`], and a hosts file for the bridge). What a factory adds on
//! top of it is test fixture: the test build's binaries, the run id and bounds of one
//! test, loopback hosts with their own iceoryx2 roots, and the backend's own checks
//! (exit statuses, peak memory, nothing left in any domain), all of which read the
//! machine directly rather than trusting the code under test. A library trait would
//! only re-export `launch` under another name.

use std::path::Path;
use std::time::Duration;

use swarmshow::config::ValidScenario;
use swarmshow::faults::Fault;
use swarmshow::launch::{LaunchError, LaunchOptions, LaunchReport, launch};
use swarmshow::planning::Plan;
use swarmshow::transport::Layout;

use crate::common::{assert_no_leftovers, bin_dir, bound};

/// One flight a test asks of a backend.
#[derive(Clone, Copy)]
pub struct Flight<'a> {
    /// The scenario, as flown (after [`Backend::shape`] when the test uses it).
    pub scenario: &'a ValidScenario,
    /// The leader's plan: every flight of a comparison flies the same one.
    pub plan: &'a Plan,
    /// The run directory to write.
    pub dir: &'a Path,
    /// The test's run id (the iceoryx2 prefix of the process backends; the in-process
    /// backends have none and ignore it).
    pub run: &'a str,
}

/// A factory for one backend of the lockstep contract.
pub trait Backend {
    /// The backend's name: the `#[test]` of each contract, the run directory, messages.
    const NAME: &'static str;

    /// The launch that flies `flight` in this backend.
    fn options(flight: &Flight<'_>) -> LaunchOptions;

    /// What this backend guarantees at the end of every completed run of `flight`,
    /// beyond its summary (which the tests compare with the reference's).
    fn check(flight: &Flight<'_>, report: &LaunchReport);

    /// A contract scenario as this backend must fly it to exercise itself (the parallel
    /// layout needs a swarm big enough for its pool); the scenario itself by default.
    fn shape(scenario: ValidScenario) -> ValidScenario {
        scenario
    }

    /// Fly `flight`; the backend's checks are the caller's to run ([`crate::flying::fly`]
    /// runs them).
    fn fly(flight: &Flight<'_>) -> Result<LaunchReport, LaunchError> {
        launch(&Self::options(flight))
    }
}

/// The options every backend starts from: `flight` in `layout`, quietly, bounded.
fn base_options(flight: &Flight<'_>, layout: Layout) -> LaunchOptions {
    let mut o = LaunchOptions::new(flight.scenario.clone());
    o.plan = Some(flight.plan.clone());
    o.layout = layout;
    o.out = Some(flight.dir.to_path_buf());
    o.echo_stderr = false;
    o
}

/// The options of a process backend: [`base_options`] with the test's run id, the test
/// build's binaries and a bound that turns a hang into a failure.
fn process_options(flight: &Flight<'_>) -> LaunchOptions {
    let mut o = base_options(flight, Layout::Processes);
    o.run_id = Some(flight.run.to_string());
    o.bin_dir = Some(bin_dir());
    o.timeout = Some(bound(Duration::from_secs(240)));
    o
}

/// What every in-process backend guarantees: no processes, nothing left, the summary
/// names the layout.
fn check_in_process(name: &str, report: &LaunchReport) {
    assert!(report.leftovers.is_empty(), "{:?}", report.leftovers);
    assert!(report.processes.is_empty(), "{:?}", report.processes);
    assert_eq!(report.summary.layout, name);
}

/// Whether `name` is the process of a drone with a scheduled crash in `scenario`.
fn crashes(scenario: &ValidScenario, name: &str) -> bool {
    scenario
        .faults
        .iter()
        .any(|f| matches!(f, Fault::Crash { drone, .. } if name == format!("drone {drone}")))
}

/// Every process the launcher reaped exited 0, but a drone with a scheduled crash,
/// which aborts; and `wait4` gave each one's peak resident set.
fn check_exits(scenario: &ValidScenario, report: &LaunchReport) {
    for p in &report.processes {
        assert!(
            p.success() || (crashes(scenario, &p.name) && p.signal == Some(libc::SIGABRT)),
            "{p}"
        );
        assert!(p.peak_rss_kb.is_some(), "wait4 gives every peak: {p}");
    }
}

/// The reference: plant and every drone node in one loop, in drone-id order.
pub struct Sequential;

impl Backend for Sequential {
    const NAME: &'static str = "sequential";
    fn options(flight: &Flight<'_>) -> LaunchOptions {
        base_options(flight, Layout::Sequential)
    }
    fn check(_: &Flight<'_>, report: &LaunchReport) {
        check_in_process(Self::NAME, report);
    }
}

/// One process, the drone nodes and the plant's per-drone work on a worker pool.
pub struct Parallel;

/// Drones of the parallel backend's contract scenarios: enough for the pool.
pub const POOL_DRONES: usize = 160;

impl Backend for Parallel {
    const NAME: &'static str = "parallel";
    fn options(flight: &Flight<'_>) -> LaunchOptions {
        base_options(flight, Layout::Parallel)
    }
    fn check(_: &Flight<'_>, report: &LaunchReport) {
        check_in_process(Self::NAME, report);
    }
    /// The pool steps only from `run::PARALLEL_MIN_DRONES` drones on (below, the layout
    /// is the sequential loop), so a contract flies a generated swarm of
    /// [`POOL_DRONES`] in place of the scenario's own (its faults kept).
    fn shape(scenario: ValidScenario) -> ValidScenario {
        let s = scenario
            .with_generated_swarm(POOL_DRONES)
            .expect("a generated swarm for the pool");
        assert!(s.n() >= swarmshow::run::PARALLEL_MIN_DRONES);
        s
    }
}

/// One thread per drone over crossbeam channels, the plant on the calling thread.
pub struct Threads;

impl Backend for Threads {
    const NAME: &'static str = "threads";
    fn options(flight: &Flight<'_>) -> LaunchOptions {
        base_options(flight, Layout::Threads)
    }
    fn check(_: &Flight<'_>, report: &LaunchReport) {
        check_in_process(Self::NAME, report);
    }
}

/// One `swarmshow-plant` and one `swarmshow-drone` process per drone, iceoryx2 shared
/// memory, started and reaped by the launcher.
pub struct Processes;

impl Backend for Processes {
    const NAME: &'static str = "processes";
    fn options(flight: &Flight<'_>) -> LaunchOptions {
        process_options(flight)
    }
    /// The plant and every drone ran as a process and ended cleanly (a scheduled crash
    /// aborts), and nothing of the run is left in /dev/shm or the iceoryx2 root, by the
    /// launcher's account and by this test's own look.
    fn check(flight: &Flight<'_>, report: &LaunchReport) {
        assert!(report.leftovers.is_empty(), "{:?}", report.leftovers);
        assert_eq!(
            report.processes.len(),
            flight.scenario.n() + 1,
            "plant and every drone: {:?}",
            report.processes
        );
        check_exits(flight.scenario, report);
        assert_eq!(report.summary.layout, "processes");
        assert_no_leftovers(flight.run);
    }
}

// Each test binary uses a part of these helpers (hence `dead_code` allowed in the
// module), and most of them none of the bridge's.
#[cfg(feature = "multi-host")]
#[allow(unused_imports)]
pub use bridge::*;

#[cfg(feature = "multi-host")]
mod bridge {
    use super::*;
    use std::path::PathBuf;
    use swarmshow::hosts::{HostsFile, Placement};
    use swarmshow::transport::iox::Topology;

    use crate::common::leftovers_at;

    /// The process backend spread over `HOSTS` "hosts" on loopback (docs/multi-host.md):
    /// each host its own iceoryx2 domain (run id, prefix, bell) and, but host 0, its own
    /// iceoryx2 root; nothing shared between them but the Zenoh connection.
    pub struct Bridge<const HOSTS: usize>;

    /// A free TCP port on loopback (bound, read, released).
    fn free_port() -> u16 {
        let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind a loopback port");
        l.local_addr().expect("its address").port()
    }

    /// The iceoryx2 root of host `h` ≥ 1 of the run written to `dir`: beside the run
    /// directory, not in it (what is in it is the launcher's to write).
    fn root_of(dir: &Path, h: usize) -> PathBuf {
        let name = dir
            .file_name()
            .map_or_else(|| "run".to_string(), |n| n.to_string_lossy().into_owned());
        dir.with_file_name(format!("{name}-iox-h{h}"))
    }

    /// A hosts file of `hosts` hosts on loopback for the run written to `dir`, every
    /// host but 0 under its own iceoryx2 root.
    pub fn hosts_file(hosts: usize, dir: &Path) -> HostsFile {
        let mut file = HostsFile::loopback(hosts, free_port());
        for (h, spec) in file.hosts.iter_mut().enumerate().skip(1) {
            spec.iox_root = Some(root_of(dir, h));
        }
        file
    }

    /// Nothing of any host's domain of run `run` is left in /dev/shm or in that host's
    /// iceoryx2 root. Host h's domain is `<run>-h<h>`, spelled out here so the check does
    /// not depend on the code under test.
    pub fn assert_no_domain_leftovers(run: &str, file: &HostsFile) {
        assert_no_leftovers(run);
        for (h, spec) in file.hosts.iter().enumerate().skip(1) {
            let root = spec.iox_root.clone().expect("own root");
            let left = leftovers_at(&format!("{run}-h{h}"), &root);
            assert!(
                left.is_empty(),
                "host {h} left shared memory behind: {left:?}"
            );
        }
    }

    impl<const HOSTS: usize> Backend for Bridge<HOSTS> {
        const NAME: &'static str = match HOSTS {
            2 => "bridge-2",
            3 => "bridge-3",
            _ => "bridge",
        };
        fn options(flight: &Flight<'_>) -> LaunchOptions {
            let mut o = process_options(flight);
            o.hosts = Some(hosts_file(HOSTS, flight.dir));
            o
        }
        /// The launcher started the plant, host 0's drones and one agent per other host,
        /// each ended cleanly; the plant measured bytes crossing hosts both ways over the
        /// placement's cut edges; and nothing is left in any host's domain.
        fn check(flight: &Flight<'_>, report: &LaunchReport) {
            let s = flight.scenario;
            assert!(report.leftovers.is_empty(), "{:?}", report.leftovers);
            assert_eq!(report.summary.drones as usize, s.n());
            let file = HostsFile::load(&report.dir.join("hosts.toml")).expect("hosts.toml");
            assert_eq!(file.hosts.len(), HOSTS);
            let topology = Topology::of(&s.graph());
            let placement = Placement::for_hosts(&file, &topology.neighbours).expect("placement");
            let agents = report
                .processes
                .iter()
                .filter(|p| p.name.starts_with("host "))
                .count();
            assert_eq!(agents, HOSTS - 1, "{:?}", report.processes);
            assert_eq!(
                report.processes.len(),
                1 + (HOSTS - 1) + placement.drones_on(0).len(),
                "{:?}",
                report.processes
            );
            check_exits(s, report);
            assert_eq!(report.summary.layout, "processes");
            let stats = report.stats.as_ref().expect("processes.json");
            let bridge = stats.bridge.as_ref().expect("bridge statistics");
            assert_eq!(bridge.hosts, HOSTS);
            assert_eq!(bridge.cut_edges, placement.cut_edges(&topology.neighbours));
            assert!(bridge.bytes_down_per_tick > 0.0 && bridge.bytes_up_per_tick > 0.0);
            assert_no_domain_leftovers(flight.run, &file);
        }
    }
}
