//! `swarmshow bench`: the flight's wall time per tick, per drone and tick, and peak
//! memory, per layout and swarm size ([`bench_layout`], [`bench_in_child`],
//! [`bench_table`]).

use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::{LaunchError, LaunchOptions, Result, invalid, launch, with_drones};
use crate::config::Scenario;
use crate::run::{RunDir, plan_scenario};
use swarmshow_transport::Layout;

/// One measurement of [`bench_layout`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchMeasurement {
    /// `sequential`, `threads` or `processes`.
    pub layout: String,
    /// Number of drones.
    pub drones: usize,
    /// Ticks flown.
    pub ticks: u64,
    /// Wall time per tick of the flight proper, µs.
    pub us_per_tick: f64,
    /// Ticks per second.
    pub ticks_per_s: f64,
    /// Simulated time over wall time at the scenario's dt.
    pub real_time_factor: f64,
    /// Startup of the processes (barrier), ms.
    pub startup_ms: Option<f64>,
    /// Plant file descriptors per drone.
    pub plant_fds_per_drone: Option<f64>,
    /// Peak resident set of the plant process, kB.
    pub plant_rss_kb: Option<u64>,
    /// Largest peak resident set of one drone process, kB (processes layout).
    pub drone_rss_kb: Option<u64>,
    /// Wall time per drone and tick, µs.
    #[serde(default)]
    pub us_per_drone_tick: f64,
    /// Hosts the drones were spread over (processes layout; 1 = one iceoryx2 domain).
    #[serde(default = "one")]
    pub hosts: usize,
    /// Bytes that crossed hosts per tick, both directions (multi-host runs).
    #[serde(default)]
    pub cross_host_bytes_per_tick: Option<f64>,
}

fn one() -> usize {
    1
}

/// Fly `scenario` with a generated formation of `drones` for `ticks` ticks in `layout`
/// and measure the flight's wall time per tick (for `swarmshow bench`). The run
/// directory goes to `out`. With `hosts` > 1 (processes layout, feature `multi-host`)
/// the drones are spread over that many "hosts" on this machine, each its own
/// iceoryx2 domain, bridged over Zenoh on loopback (docs/multi-host.md).
pub fn bench_layout(
    scenario: &Scenario,
    layout: Layout,
    drones: usize,
    ticks: u64,
    out: &Path,
    bin_dir: Option<&Path>,
    hosts: usize,
) -> Result<BenchMeasurement> {
    if hosts == 0
        || hosts > swarmshow_transport::hosts::MAX_HOSTS
        || (hosts > 1 && layout != Layout::Processes)
    {
        return Err(invalid(
            "--hosts",
            format!(
                "{hosts}: 1..={} hosts, and more than one only with the processes layout",
                swarmshow_transport::hosts::MAX_HOSTS
            ),
        ));
    }
    let mut s = with_drones(scenario, drones)?.into_inner();
    let dt = s.simulation.dt;
    s.simulation.duration_s = Some(ticks as f64 * dt);
    s.simulation.log_every = ticks.max(1);
    let s = s
        .validated()
        .map_err(|e| invalid("--ticks", format!("{ticks}: {e}")))?;
    let mut drone_rss_kb = None;
    let mut cross_host = None;
    let (us_per_tick, ticks, startup_ms, fds, rss) = match layout {
        Layout::Processes => {
            let mut o = LaunchOptions::new(s);
            o.out = Some(out.to_path_buf());
            o.bin_dir = bin_dir.map(Path::to_path_buf);
            o.echo_stderr = false;
            if hosts > 1 {
                o.hosts = Some(swarmshow_transport::hosts::HostsFile::loopback(
                    hosts,
                    free_port()?,
                ));
            }
            let r = launch(&o)?;
            // Peak memory of each process as the kernel counted it (wait4's rusage).
            let rss = |drones: bool| {
                r.processes
                    .iter()
                    .filter(|p| p.name.starts_with("drone") == drones)
                    .filter_map(|p| p.peak_rss_kb)
                    .max()
            };
            drone_rss_kb = rss(true);
            let st = r.stats.as_ref().ok_or_else(|| LaunchError::Io {
                path: r.dir.join("processes.json").display().to_string(),
                reason: std::io::Error::new(std::io::ErrorKind::NotFound, "no plant statistics"),
            })?;
            cross_host = st
                .bridge
                .map(|b| b.bytes_down_per_tick + b.bytes_up_per_tick);
            (
                st.us_per_tick,
                st.ticks,
                Some(st.startup_ms),
                st.plant_fds_per_drone,
                rss(false),
            )
        }
        Layout::Threads | Layout::Sequential | Layout::Parallel => {
            swarmshow_transport::capacity::check(drones, layout)?;
            let plan = plan_scenario(&s, false)?;
            let dir = RunDir::create(out, &s, &plan)?;
            let ticks = crate::run::tick_count(&s, &plan);
            let bar = crate::run::progress_bar(ticks, &format!("{} N={drones}", layout.name()));
            let t0 = Instant::now();
            // Time from the first finished tick, so thread start-up is not counted.
            let mut first: Option<Instant> = None;
            let mut progress = |done: u64, total: u64| {
                first.get_or_insert_with(Instant::now);
                if done.is_multiple_of(64) || done == total {
                    bar.set_position(done);
                }
            };
            crate::run::fly_in_process(&s, plan, layout, &dir, &mut progress)?;
            let end = Instant::now();
            bar.finish_and_clear();
            let from = first.unwrap_or(t0);
            let per = if ticks > 1 {
                (end - from).as_secs_f64() * 1e6 / (ticks - 1) as f64
            } else {
                0.0
            };
            // The peak memory of an in-process run is its child's (bench_in_child).
            (per, ticks, None, None, None)
        }
    };
    let ticks_per_s = if us_per_tick > 0.0 {
        1e6 / us_per_tick
    } else {
        0.0
    };
    Ok(BenchMeasurement {
        layout: layout.name().to_string(),
        drones,
        ticks,
        us_per_tick,
        ticks_per_s,
        real_time_factor: ticks_per_s * dt,
        startup_ms,
        plant_fds_per_drone: fds,
        plant_rss_kb: rss,
        drone_rss_kb,
        us_per_drone_tick: us_per_tick / drones.max(1) as f64,
        hosts,
        cross_host_bytes_per_tick: cross_host,
    })
}

/// A free TCP port on loopback for a benchmark's hosts (bound, read, released).
fn free_port() -> Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0").map_err(|reason| LaunchError::Io {
        path: "127.0.0.1:0".into(),
        reason,
    })?;
    l.local_addr()
        .map(|a| a.port())
        .map_err(|reason| LaunchError::Io {
            path: "127.0.0.1:0".into(),
            reason,
        })
}

/// [`bench_layout`] of an in-process layout in a child process (`exe bench --child`),
/// so that the peak memory reported is the run's own — the child's `ru_maxrss` from
/// `wait4` — and not the high-water mark of a benchmark that has flown bigger swarms
/// before. The child draws its progress bar on the inherited stderr.
pub fn bench_in_child(
    exe: &Path,
    config: &Path,
    layout: Layout,
    drones: usize,
    ticks: u64,
    out: &Path,
) -> Result<BenchMeasurement> {
    use std::io::Read;
    let spawn_err = |reason| LaunchError::Spawn {
        what: format!("bench {} N={drones}", layout.name()),
        path: exe.display().to_string(),
        reason,
    };
    let mut child = std::process::Command::new(exe)
        .arg("bench")
        .arg("--config")
        .arg(config)
        .arg("--drones")
        .arg(drones.to_string())
        .arg("--layouts")
        .arg(layout.name())
        .arg("--ticks")
        .arg(ticks.to_string())
        .arg("--out")
        .arg(out)
        .arg("--child")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::inherit())
        .spawn()
        .map_err(spawn_err)?;
    let mut text = String::new();
    if let Some(mut o) = child.stdout.take() {
        o.read_to_string(&mut text).map_err(spawn_err)?;
    }
    let mut status: libc::c_int = 0;
    // SAFETY: a zeroed rusage for wait4 to fill; the pid is our own child, reaped here
    // exactly once (the Child handle is not waited on afterwards).
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = child.id() as libc::pid_t;
    if unsafe { libc::wait4(pid, &mut status, 0, &mut usage) } != pid {
        return Err(spawn_err(std::io::Error::last_os_error()));
    }
    if !libc::WIFEXITED(status) || libc::WEXITSTATUS(status) != 0 {
        return Err(LaunchError::Failed {
            run_id: format!("bench {} N={drones}", layout.name()),
            failed: Vec::new(),
            processes: Vec::new(),
        });
    }
    let mut m: BenchMeasurement =
        serde_json::from_str(text.trim()).map_err(|e| LaunchError::Io {
            path: format!("output of {}", exe.display()),
            reason: std::io::Error::other(e),
        })?;
    // Linux reports ru_maxrss in kB.
    m.plant_rss_kb = Some(usage.ru_maxrss as u64);
    Ok(m)
}

/// The benchmark table, with the process layout's cost relative to threads.
pub fn bench_table(rows: &[BenchMeasurement], dt: f64) -> String {
    let mb = |v: Option<u64>| v.map_or("-".to_string(), |k| format!("{:.1}", k as f64 / 1024.0));
    let multi = rows.iter().any(|m| m.hosts > 1);
    let mut out = format!(
        "{:<13} {:>6} {:>10} {:>14} {:>9} {:>10} {:>12} {:>12}{}\n",
        "layout",
        "drones",
        "µs/tick",
        "µs/drone-tick",
        "× real",
        "ticks/s",
        "peak MB",
        "drone MB",
        if multi { "  cross-host B/tick" } else { "" }
    );
    for m in rows {
        let layout = if m.hosts > 1 {
            format!("{} ×{}h", m.layout, m.hosts)
        } else {
            m.layout.clone()
        };
        let cross = if multi {
            m.cross_host_bytes_per_tick
                .map_or("  -".to_string(), |b| format!("  {b:>17.0}"))
        } else {
            String::new()
        };
        out += &format!(
            "{:<13} {:>6} {:>10.1} {:>14.3} {:>9.3} {:>10.0} {:>12} {:>12}{cross}\n",
            layout,
            m.drones,
            m.us_per_tick,
            m.us_per_drone_tick,
            m.real_time_factor,
            m.ticks_per_s,
            mb(m.plant_rss_kb),
            mb(m.drone_rss_kb),
        );
    }
    out += &format!(
        "(real-time factor at dt = {} ms; peak MB is the peak resident set of the run's \
         process (in-process layouts) or of the plant (processes), drone MB the largest \
         drone process, both from wait4)",
        dt * 1e3
    );
    out
}
