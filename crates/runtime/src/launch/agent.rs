//! A host's agent (`swarmshow host-agent`): on every host but host 0 it starts the
//! host's drone processes, plays the plant for them in the host's own iceoryx2 domain,
//! and carries their frames, shares and commands to and from host 0 over Zenoh.
//!
//! Per tick: take host 0's [`Down::Frames`]; publish the neighbour shares it carries
//! into the domain, then the frames (the lockstep's ordering); collect the drones'
//! commands as the plant would (same answer timeout, same loss rules); read the shares
//! they published for neighbours on other hosts; answer with one [`Up::Answers`].

use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::config::Scenario;
use crate::launch::{Children, LaunchError, ProcessExit, find_bin_dir};
use crate::run::RunDir;
use swarmshow_core::msg::{Command, Share};
use swarmshow_transport::bridge::net::{Inbound, Net};
use swarmshow_transport::bridge::{BridgeError, Down, HostsRun, Up, domain_id, encode};
use swarmshow_transport::iox::{self, IoxPlantLink, PlantTimeouts, Topology, WaitPolicy};
use swarmshow_transport::{PlantLink, TransportError};

/// What `swarmshow host-agent` is asked to do.
#[derive(Debug, Clone)]
pub struct HostAgentOptions {
    /// Run id (the same on every host).
    pub run_id: String,
    /// This host's index in the run directory's `hosts.toml` (≥ 1; host 0 runs the
    /// plant).
    pub host: usize,
    /// The run directory (a copy of host 0's: `scenario.toml`, `plan.bin`, `hosts.toml`).
    pub dir: PathBuf,
    /// Longest wait for the drones, and for host 0's first frames.
    pub startup_timeout: Duration,
    /// Where `swarmshow-drone` is; default as for `swarmshow launch`.
    pub bin_dir: Option<PathBuf>,
    /// Echo the drones' stderr lines, prefixed with their names.
    pub echo_stderr: bool,
}

/// How a host's part of the run went.
#[derive(Debug, Clone)]
pub struct AgentReport {
    /// Ticks flown on this host.
    pub ticks: u64,
    /// The host's drones as they ended.
    pub processes: Vec<ProcessExit>,
}

/// How long the agent waits for host 0's next message before it gives up on it (host
/// 0's death is normally seen at once, through its liveliness token).
fn plant_silence_limit(answer: Duration) -> Duration {
    3 * (answer + swarmshow_transport::bridge::plant::HOST_GRACE) + Duration::from_secs(10)
}

/// Run host `opts.host`'s part of a multi-host run: start its drones, pass the startup
/// barrier, fly until host 0 says stop (or is gone), stop the drones, and leave
/// nothing of the host's domain in shared memory.
pub fn run_host_agent(opts: &HostAgentOptions) -> Result<AgentReport, LaunchError> {
    iox::validate_run_id(&opts.run_id)?;
    let dir = RunDir {
        dir: opts.dir.clone(),
    };
    let scenario = Scenario::load(&dir.scenario())?;
    let topology = Topology::of(&scenario.graph());
    let run = HostsRun::load(&dir.dir, &topology)?;
    let h = run.routes.hosts();
    if opts.host == 0 || opts.host >= h {
        return Err(LaunchError::Invalid {
            field: "--host".into(),
            message: format!(
                "{}: the hosts of {} are 0..={} and host 0 runs the plant (swarmshow-plant \
                 --hosts), so an agent is one of 1..={}",
                opts.host,
                dir.dir
                    .join(swarmshow_transport::bridge::HOSTS_FILE)
                    .display(),
                h - 1,
                h - 1
            ),
        });
    }
    let domain = domain_id(&opts.run_id, opts.host);
    iox::validate_run_id(&domain)?;
    iox::cleanup_run(&domain)?;
    let bin_dir = find_bin_dir(opts.bin_dir.as_deref())?;
    let served = run.routes.served_on(opts.host);
    let mine: Vec<usize> = (0..served.len()).filter(|&i| served[i]).collect();
    iox::raise_file_limit(mine.len())?;
    let answer = Duration::from_millis(scenario.simulation.answer_timeout_ms);
    let timeouts = PlantTimeouts {
        startup: opts.startup_timeout,
        answer,
        ..PlantTimeouts::default()
    };
    let mut link = IoxPlantLink::create_serving(
        &domain,
        topology,
        served,
        WaitPolicy::plant().with_env(true)?,
        timeouts,
    )?;
    let net = Net::open(&opts.run_id, opts.host, &run.hosts, scenario.n())?;

    let mut children = Children::with_capacity(mine.len());
    let dir_arg = dir.dir.display().to_string();
    let spawned = (|| -> Result<(), LaunchError> {
        for &i in &mine {
            let args = [
                "--run",
                &domain,
                "--drone",
                &i.to_string(),
                "--dir",
                &dir_arg,
            ]
            .map(String::from);
            children.spawn(
                &format!("drone {i}"),
                &bin_dir.join("swarmshow-drone"),
                &args,
                &[],
                opts.echo_stderr,
            )?;
        }
        Ok(())
    })();
    let flown = spawned.and_then(|()| fly(&mut link, &net, opts, &mine, scenario.n(), answer));
    // Stop whatever is still running (nothing, after a clean stop), then let the
    // drones finish tearing down their nodes before the domain is cleaned.
    let deadline = Instant::now() + Duration::from_secs(5);
    while !children.poll_all() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(10));
    }
    children.stop_all(Duration::from_secs(2));
    drop(link);
    net.close();
    let started = Instant::now();
    while let Err(iox::IoxError::StillRunning { .. }) = iox::cleanup_run(&domain) {
        if started.elapsed() >= Duration::from_secs(2) {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let ticks = flown?;
    Ok(AgentReport {
        ticks,
        processes: children.exits(),
    })
}

/// The agent's loop; returns the ticks flown.
fn fly(
    link: &mut IoxPlantLink,
    net: &Net,
    opts: &HostAgentOptions,
    mine: &[usize],
    n: usize,
    answer: Duration,
) -> Result<u64, LaunchError> {
    link.wait_for_drones()?;
    let plant_gone = |detail: String| {
        LaunchError::Transport(TransportError::PeerGone {
            what: "the plant (host 0)".into(),
            detail,
        })
    };
    // Ready until host 0's first frames: a message sent before host 0's subscriber
    // exists is lost, so it is repeated.
    let started = Instant::now();
    let mut next = loop {
        if net.matching(0) {
            net.put(0, encode(&opts.run_id, opts.host, &Up::Ready))?;
        }
        match net.rx.recv_timeout(Duration::from_millis(20)) {
            Ok(Inbound::Down(d)) => break d,
            Ok(Inbound::Gone(0)) => return Err(plant_gone("it left before the start".into())),
            Ok(Inbound::Bad(e)) => return Err(e.into()),
            _ => {}
        }
        if started.elapsed() >= opts.startup_timeout {
            return Err(BridgeError::Startup {
                run: opts.run_id.clone(),
                detail: format!(
                    "host {}: no frames from host 0 within {} ms",
                    opts.host,
                    opts.startup_timeout.as_millis()
                ),
            }
            .into());
        }
    };
    let mut alive = vec![false; n];
    let mut commands = vec![Command::default(); alive.len()];
    let mut shares: Vec<Share> = Vec::new();
    let mut ticks = 0;
    let mut last_tick;
    let silence = plant_silence_limit(answer);
    loop {
        match next {
            Down::Frames {
                tick,
                shares: incoming,
                frames,
            } => {
                link.publish_remote_shares(&incoming)?;
                alive.iter_mut().for_each(|a| *a = false);
                for f in &frames {
                    if let Some(a) = alive.get_mut(f.drone as usize) {
                        *a = true;
                    }
                }
                link.send_frames(&frames)?;
                let lost = link.collect(tick, &alive, &mut commands)?;
                shares.clear();
                link.drain_bridged_shares(&mut shares)?;
                shares.retain(|s| s.tick == tick);
                let answered: Vec<Command> = mine
                    .iter()
                    .filter(|&&i| alive[i] && lost.binary_search(&i).is_err())
                    .map(|&i| commands[i])
                    .collect();
                for &i in &lost {
                    alive[i] = false;
                }
                let msg = Up::Answers {
                    tick,
                    shares: std::mem::take(&mut shares),
                    commands: answered,
                    lost: lost.iter().map(|&i| i as u32).collect(),
                };
                net.put(0, encode(&opts.run_id, opts.host, &msg))?;
                ticks += 1;
                last_tick = tick;
            }
            Down::Stop { tick } => {
                let r = link.finish(tick, &alive);
                let error = r.as_ref().err().map(|e| e.to_string());
                net.put(0, encode(&opts.run_id, opts.host, &Up::Done { error }))?;
                r?;
                return Ok(ticks);
            }
        }
        let deadline = Instant::now() + silence;
        next = loop {
            match net.rx.recv_deadline(deadline) {
                Ok(Inbound::Down(d)) => break d,
                Ok(Inbound::Gone(0)) => {
                    // Stop frames, so the drones exit cleanly rather than by noticing.
                    let _ = link.finish(last_tick, &alive);
                    return Err(plant_gone(format!(
                        "host 0 left Zenoh after tick {last_tick} without a stop"
                    )));
                }
                Ok(Inbound::Bad(e)) => return Err(e.into()),
                Ok(_) => {}
                Err(_) => {
                    let _ = link.finish(last_tick, &alive);
                    return Err(plant_gone(format!(
                        "nothing from host 0 for {} s after tick {last_tick}",
                        silence.as_secs()
                    )));
                }
            }
        };
    }
}
