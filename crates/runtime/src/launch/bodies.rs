//! The bodies of the two process binaries, `swarmshow-plant` ([`run_plant_process`])
//! and `swarmshow-drone` ([`run_drone_process`]), so the binaries only parse arguments
//! and map errors to exit codes.

use crate::files::PlanFile;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use super::{Result, invalid};
use crate::config::{Scenario, ValidScenario};
use crate::run::{Flight, RunDir, plan_scenario};
use crate::summary::Summary;
use swarmshow_core::node::DroneNode;
use swarmshow_core::planning::Plan;
use swarmshow_transport::iox::{
    self, IoxDroneLink, IoxError, IoxPlantLink, PlantTimeouts, Topology, WaitPolicy,
};
use swarmshow_transport::{DroneExit, Layout, drone_loop};

/// What `swarmshow-plant` is asked to do.
#[derive(Debug, Clone)]
pub struct PlantProcessOptions {
    /// Run id (iceoryx2 prefix and service names).
    pub run_id: String,
    /// Run directory holding `scenario.toml` and `plan.bin`.
    pub dir: PathBuf,
    /// A live drone silent for this long is declared lost; default the scenario's
    /// `simulation.answer_timeout_ms`.
    pub answer_timeout: Option<Duration>,
    /// Longest wait for every drone to report ready.
    pub startup_timeout: Duration,
    /// Draw a progress bar (only visible when stderr is a terminal).
    pub progress: bool,
    /// The run spans the hosts of `RUN_DIR/hosts.toml`: this plant runs on host 0 and
    /// reaches the other hosts' drones through their agents (feature `multi-host`).
    pub hosts: bool,
}

/// What the process layout measured in the plant, written to
/// `RUN_DIR/processes.json` for benchmarks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantStats {
    /// Number of drones.
    pub drones: usize,
    /// Ticks flown.
    pub ticks: u64,
    /// From the plant's first look at the ports to every drone ready, ms.
    pub startup_ms: f64,
    /// Wall time of the flight proper (first frame to last command), µs per tick.
    pub us_per_tick: f64,
    /// File descriptors the plant held after the barrier.
    pub plant_fds: Option<usize>,
    /// The plant's file descriptors per drone (fds after the barrier minus fds before
    /// creating the link, over N).
    pub plant_fds_per_drone: Option<f64>,
    /// Blocking waits the plant entered while collecting commands.
    #[serde(default)]
    pub blocking_waits: u64,
    /// Of those, waits that ended by their slice, without a wake-up: each one a wake-up
    /// that was lost or never due, recovered by polling.
    #[serde(default)]
    pub slice_timeouts: u64,
    /// Wake-ups the plant sent to sleeping drones.
    #[serde(default)]
    pub wakeups_sent: u64,
    /// What crossed hosts (multi-host runs only).
    #[serde(default)]
    pub bridge: Option<BridgeStats>,
}

pub use swarmshow_transport::bridge::BridgeStats;

/// A plant link the plant process can fly with and report on.
trait MeasuredLink: swarmshow_transport::PlantLink {
    fn wait_stats(&self) -> iox::WaitStats;
    fn bridge_stats(&self) -> Option<BridgeStats> {
        None
    }
}

impl MeasuredLink for IoxPlantLink {
    fn wait_stats(&self) -> iox::WaitStats {
        IoxPlantLink::wait_stats(self)
    }
}

#[cfg(feature = "multi-host")]
impl MeasuredLink for swarmshow_transport::bridge::plant::BridgedPlantLink {
    fn wait_stats(&self) -> iox::WaitStats {
        swarmshow_transport::bridge::plant::BridgedPlantLink::wait_stats(self)
    }
    fn bridge_stats(&self) -> Option<BridgeStats> {
        Some(self.stats())
    }
}

/// The error of a multi-host request (`field`: the option asking for it) in a build
/// without the `multi-host` feature.
pub fn multi_host_not_built(field: &str) -> super::LaunchError {
    invalid(
        field,
        "this build has no multi-host support: build with `cargo build --release \
         --features multi-host` (docs/multi-host.md)",
    )
}

/// The body of `swarmshow-plant`: load the run directory, raise RLIMIT_NOFILE (refusing
/// an N it cannot carry), create the plant's link, wait for every drone, fly, write the
/// log and `summary.json`, and remove every resource of the run once the drones are gone.
pub fn run_plant_process(opts: &PlantProcessOptions) -> Result<(Summary, PlantStats)> {
    iox::validate_run_id(&opts.run_id)?;
    let flown = fly_plant(opts);
    // Every drone has exited (finish waited for them): nothing of the run may remain,
    // not even iceoryx2's per-prefix management segment. A drone still alive (one
    // declared lost, or any after a failure) keeps the files; the launcher or the next
    // run of this id cleans them. A drone that has dropped its ports may still be
    // tearing down its node: after a good flight, give the drones a moment (bounded).
    // Stopped by a signal (the launcher's, or the kernel's when the launcher died:
    // `terminate_with_parent`), the drones are being stopped too: wait for them a
    // little longer, since no launcher may be left to clean up.
    let patience = match &flown {
        Ok(_) => Duration::from_millis(500),
        Err(e) if e.exit_code() == 130 => Duration::from_secs(2),
        Err(_) => Duration::ZERO,
    };
    let started = Instant::now();
    while let Err(IoxError::StillRunning { .. }) = iox::cleanup_run(&opts.run_id) {
        if started.elapsed() >= patience {
            break;
        }
        // Each look lists every node of the run: not too often while they exit.
        std::thread::sleep(Duration::from_millis(if flown.is_ok() { 10 } else { 50 }));
    }
    flown
}

fn fly_plant(opts: &PlantProcessOptions) -> Result<(Summary, PlantStats)> {
    let dir = RunDir {
        dir: opts.dir.clone(),
    };
    let scenario = Scenario::load(&dir.scenario())?;
    let plan = Plan::load(dir.plan())?;
    let n = scenario.n();
    iox::raise_file_limit(n)?;
    let fds_before = iox::open_fds();
    let timeouts = PlantTimeouts {
        startup: opts.startup_timeout,
        answer: opts
            .answer_timeout
            .unwrap_or(Duration::from_millis(scenario.simulation.answer_timeout_ms)),
        ..PlantTimeouts::default()
    };
    let policy = WaitPolicy::plant().with_env(true)?;
    let topology = Topology::of(&scenario.graph());
    if opts.hosts {
        #[cfg(feature = "multi-host")]
        {
            let hosts = swarmshow_transport::bridge::HostsRun::load(&dir.dir, &topology)?;
            let mut link = swarmshow_transport::bridge::plant::BridgedPlantLink::create(
                &opts.run_id,
                topology,
                hosts,
                policy,
                timeouts,
            )?;
            let startup = link.wait_for_hosts()?;
            let flown = fly_link(&mut link, startup, fds_before, &scenario, plan, &dir, opts);
            swarmshow_transport::bridge::plant::close(link);
            return flown;
        }
        #[cfg(not(feature = "multi-host"))]
        return Err(multi_host_not_built("--hosts"));
    }
    let mut link = IoxPlantLink::create(&opts.run_id, topology, policy, timeouts)?;
    let startup = link.wait_for_drones()?;
    fly_link(&mut link, startup, fds_before, &scenario, plan, &dir, opts)
}

/// Fly the run over `link`, once every drone is up, and write `processes.json`.
fn fly_link<L: MeasuredLink>(
    link: &mut L,
    startup: iox::Startup,
    fds_before: Option<usize>,
    scenario: &ValidScenario,
    plan: Plan,
    dir: &RunDir,
    opts: &PlantProcessOptions,
) -> Result<(Summary, PlantStats)> {
    let n = scenario.n();
    let fds = iox::open_fds();
    let flight = Flight::new(scenario, Arc::new(plan), Layout::Processes, dir)?;
    let ticks = flight.ticks();
    let bar = opts
        .progress
        .then(|| crate::run::progress_bar(ticks, "flying"));
    let mut flown_from: Option<Instant> = None;
    let mut flown = Duration::ZERO;
    let mut progress = |done: u64, total: u64| {
        let start = *flown_from.get_or_insert_with(Instant::now);
        if done == total {
            flown = start.elapsed();
        }
        if let Some(b) = &bar
            && (done.is_multiple_of(256) || done == total)
        {
            b.set_position(done);
        }
    };
    let summary = flight.fly(link, &mut progress)?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let waits = link.wait_stats();
    let bridge = link.bridge_stats();
    // The first tick's progress call comes after its exchange: count one tick less.
    let per_tick = if ticks > 1 {
        flown.as_secs_f64() * 1e6 / (ticks - 1) as f64
    } else {
        0.0
    };
    let stats = PlantStats {
        drones: n,
        ticks,
        startup_ms: startup.waited.as_secs_f64() * 1e3,
        us_per_tick: per_tick,
        plant_fds: fds,
        plant_fds_per_drone: match (fds, fds_before) {
            (Some(a), Some(b)) if n > 0 => Some(a.saturating_sub(b) as f64 / n as f64),
            _ => None,
        },
        blocking_waits: waits.blocking_waits,
        slice_timeouts: waits.slice_timeouts,
        wakeups_sent: waits.wakeups_sent,
        bridge,
    };
    let path = dir.dir.join("processes.json");
    let json = serde_json::to_string_pretty(&stats).unwrap_or_default();
    crate::run::write_atomic(&path, json.as_bytes())?;
    Ok((summary, stats))
}

/// What `swarmshow-drone` is asked to do.
#[derive(Debug, Clone)]
pub struct DroneProcessOptions {
    /// Run id.
    pub run_id: String,
    /// This drone's id.
    pub drone: usize,
    /// Run directory holding `scenario.toml` and `plan.bin`.
    pub dir: PathBuf,
    /// Longest wait for the plant's first frame (60 s).
    pub startup_timeout: Duration,
}

/// Ask the kernel to send SIGTERM to this process when its parent dies (the launcher
/// or the shell of `scripts/launch.sh`), so a killed launcher leaves no drones behind.
/// The plant's death is noticed separately, through its node and pid.
pub fn terminate_with_parent() {
    // SAFETY: prctl(PR_SET_PDEATHSIG) only sets a per-process attribute.
    unsafe {
        let parent = libc::getppid();
        libc::prctl(
            libc::PR_SET_PDEATHSIG,
            libc::SIGTERM as libc::c_ulong,
            0,
            0,
            0,
        );
        // The parent may have died before prctl: then nobody will signal us.
        if libc::getppid() != parent {
            libc::raise(libc::SIGTERM);
        }
    }
}

/// Put this process under `SCHED_BATCH`: a woken batch task does not preempt the
/// running one. The plant wakes the drones one by one after sending their frames; under
/// `SCHED_OTHER` each woken drone preempted the plant in mid-loop on a 2-core machine,
/// so the last drones were woken late. Unprivileged and harmless when refused.
pub fn batch_scheduling() {
    // SAFETY: sched_setscheduler on this process with a valid, zeroed sched_param.
    unsafe {
        let param: libc::sched_param = std::mem::zeroed();
        libc::sched_setscheduler(0, libc::SCHED_BATCH, &param);
    }
}

/// The body of `swarmshow-drone`: validate the drone id against the run's scenario,
/// load the plan, create the drone's node and link, and run the drone loop until the
/// plant's stop frame (or a scheduled fault of this drone). Fails with
/// [`swarmshow_transport::TransportError::PeerGone`] (exit code 3) when the plant dies, within about a
/// second.
pub fn run_drone_process(opts: &DroneProcessOptions) -> Result<DroneExit> {
    iox::validate_run_id(&opts.run_id)?;
    let dir = RunDir {
        dir: opts.dir.clone(),
    };
    let scenario = Scenario::load(&dir.scenario())?;
    let n = scenario.n();
    if opts.drone >= n {
        return Err(invalid(
            "--drone",
            format!(
                "{} is not a drone of {}: its ids are 0..={}",
                opts.drone,
                dir.scenario().display(),
                n - 1
            ),
        ));
    }
    let plan = Plan::load(dir.plan())?;
    iox::raise_file_limit(0)?;
    if std::env::var("SWARMSHOW_DRONE_BATCH").map_or(true, |v| v != "0") {
        batch_scheduling();
    }
    let topology = Topology::of(&scenario.graph());
    // The whole show is read, but only a spare keeps it (it may take any slot): any
    // other drone keeps its own track and colours, and the rest is freed before the
    // flight instead of staying resident in every drone process.
    let mut node = {
        let show = dir.show_of(&scenario)?;
        crate::run::with_show(
            DroneNode::new(&scenario.params(), Arc::new(plan), opts.drone),
            show.as_ref(),
            opts.drone,
        )
    };
    let link = IoxDroneLink::create(
        &opts.run_id,
        &topology,
        opts.drone,
        WaitPolicy::drone().with_env(false)?,
        opts.startup_timeout,
    );
    let (flown, saw_plant) = match link {
        Ok(mut link) => {
            let flown = drone_loop(&mut node, &mut link).map_err(super::LaunchError::from);
            (flown, link.plant_pid().is_some())
        }
        Err(e) => (Err(e.into()), false),
    };
    // Stopped (or timed out) before any plant came: no plant will remove the run's
    // files (its bell, iceoryx2's management segment), so the drone does, once its
    // node is gone (the link was dropped above). `cleanup_run` refuses while any
    // process of the run is alive, so only the last one out removes anything.
    if !saw_plant && flown.as_ref().is_err_and(stopped_before_the_plant) {
        let _ = iox::cleanup_run(&opts.run_id);
    }
    flown
}

/// Whether a drone's error is a termination request or the end of its wait for a
/// plant that never came.
fn stopped_before_the_plant(e: &super::LaunchError) -> bool {
    use swarmshow_transport::TransportError;
    matches!(
        e,
        super::LaunchError::Iox(IoxError::Terminated)
            | super::LaunchError::Transport(TransportError::Terminated)
            | super::LaunchError::Transport(TransportError::PeerGone { .. })
    )
}

/// Plan `scenario` and write its run directory (`scenario.toml`, `plan.bin`), as the
/// processes read it; `scripts/launch.sh` uses this through `swarmshow-plant --prepare`.
pub fn prepare_run_dir(scenario: &ValidScenario, out: &Path, progress: bool) -> Result<RunDir> {
    let plan = plan_scenario(scenario, progress)?;
    Ok(RunDir::create(out, scenario, &plan)?)
}

/// Remove everything of run `run_id` from /dev/shm and the iceoryx2 root (stale
/// resources of dead processes, and iceoryx2's per-prefix management segment); refuses
/// while a process of the run is alive.
pub fn cleanup_run(run_id: &str) -> Result<iox::CleanupReport> {
    Ok(iox::cleanup_run(run_id)?)
}
