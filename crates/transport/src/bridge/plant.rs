//! Host 0's end of the bridge: the plant's [`PlantLink`] over the drones of every host.
//! The drones of host 0 go through an [`IoxPlantLink`] as in a one-host run; the
//! others' frames and answers cross to their agents in one message per host and tick.

use std::time::{Duration, Instant};

use super::net::{Inbound, Net};
use super::{BridgeError, BridgeStats, Down, HostsRun, Up, encode};
use crate::iox::{IoxPlantLink, PlantTimeouts, Startup, Topology, WaitPolicy};
use crate::{PlantLink, TransportError};
use swarmshow_core::msg::{Command, SensorFrame, Share};

/// Why host 0's bridged link could not be set up: its own iceoryx2 link, or the bridge.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// Host 0's own iceoryx2 link failed.
    #[error(transparent)]
    Iox(#[from] crate::iox::IoxError),
    /// The bridge failed (Zenoh, the cross-host barrier).
    #[error(transparent)]
    Bridge(#[from] BridgeError),
}

/// How long host 0 waits for a host's answers of one tick beyond the answer timeout its
/// agent applies to its own drones before it declares all of them lost.
pub const HOST_GRACE: Duration = Duration::from_secs(5);

/// The plant's link over several hosts (docs/multi-host.md).
pub struct BridgedPlantLink {
    run: String,
    hosts: HostsRun,
    local: IoxPlantLink,
    net: Net,
    /// Per host: its agent is still there (host 0: always).
    host_up: Vec<bool>,
    /// Per host: its agent left Zenoh (no stop to wait for).
    gone: Vec<bool>,
    /// Per host: it was sent frames of the tick being collected.
    sent_to: Vec<bool>,
    /// Per host: the shares of the last tick to carry with its next frames.
    pending: Vec<Vec<Share>>,
    /// Per host: the frames of the tick being sent.
    outgoing: Vec<Vec<SensorFrame>>,
    local_alive: Vec<bool>,
    answered: Vec<bool>,
    drained: Vec<Share>,
    /// How long one host's answers may take.
    host_timeout: Duration,
    startup_timeout: Duration,
    finish_timeout: Duration,
    ticks: u64,
    cut_edges: usize,
}

impl std::fmt::Debug for BridgedPlantLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BridgedPlantLink")
            .field("run", &self.run)
            .field("hosts", &self.hosts.routes.hosts())
            .finish_non_exhaustive()
    }
}

impl BridgedPlantLink {
    /// Host 0's iceoryx2 link for its own drones and the Zenoh session to the others.
    pub fn create(
        run_id: &str,
        topology: Topology,
        hosts: HostsRun,
        policy: WaitPolicy,
        timeouts: PlantTimeouts,
    ) -> Result<Self, LinkError> {
        let n = topology.n();
        let h = hosts.routes.hosts();
        let cut_edges = hosts.placement.cut_edges(&topology.neighbours);
        let local = IoxPlantLink::create_serving(
            run_id,
            topology,
            hosts.routes.served_on(0),
            policy,
            timeouts,
        )?;
        let net = Net::open(run_id, 0, &hosts.hosts, n)?;
        Ok(Self {
            run: run_id.to_string(),
            local,
            net,
            host_up: vec![true; h],
            gone: vec![false; h],
            sent_to: vec![false; h],
            pending: vec![Vec::new(); h],
            outgoing: vec![Vec::new(); h],
            local_alive: vec![false; n],
            answered: vec![false; n],
            drained: Vec::new(),
            host_timeout: timeouts.answer + HOST_GRACE,
            startup_timeout: timeouts.startup,
            finish_timeout: timeouts.finish + HOST_GRACE,
            ticks: 0,
            cut_edges,
            hosts,
        })
    }

    /// The startup barrier over every host: host 0's drones hold their ports, and
    /// every other host has reported [`Up::Ready`] (its drones and agent are up) and
    /// subscribed to its frames. Bounded by the startup timeout; the error names the
    /// hosts missing and what each lacked.
    pub fn wait_for_hosts(&mut self) -> Result<Startup, LinkError> {
        let started = Instant::now();
        let local = self.local.wait_for_drones()?;
        let h = self.hosts.routes.hosts();
        let mut ready = vec![false; h];
        ready[0] = true;
        loop {
            let all = (1..h).all(|g| ready[g] && self.net.matching(g));
            if all {
                return Ok(Startup {
                    waited: started.elapsed(),
                    drone_pids: local.drone_pids,
                });
            }
            if started.elapsed() >= self.startup_timeout {
                let missing: Vec<String> = (1..h)
                    .filter(|&g| !(ready[g] && self.net.matching(g)))
                    .map(|g| {
                        let lacked = if ready[g] {
                            "reported ready but its subscriber never reached host 0"
                        } else {
                            "never reported ready (agent not started, unreachable, or its \
                             drones not up)"
                        };
                        format!("host {g} ({}) {lacked}", self.hosts.name(g))
                    })
                    .collect();
                return Err(BridgeError::Startup {
                    run: self.run.clone(),
                    detail: format!(
                        "after {} ms: {}",
                        started.elapsed().as_millis(),
                        missing.join("; ")
                    ),
                }
                .into());
            }
            match self.net.rx.recv_timeout(Duration::from_millis(20)) {
                Ok(Inbound::Up {
                    host,
                    msg: Up::Ready,
                }) if host < h => ready[host] = true,
                Ok(Inbound::Gone(g)) if g > 0 && g < h => {
                    return Err(BridgeError::Startup {
                        run: self.run.clone(),
                        detail: format!(
                            "host {g} ({}) went away before the start",
                            self.hosts.name(g)
                        ),
                    }
                    .into());
                }
                Ok(Inbound::Bad(e)) => return Err(e.into()),
                _ => {}
            }
        }
    }

    /// What crossed hosts so far, per tick.
    pub fn stats(&self) -> BridgeStats {
        use std::sync::atomic::Ordering::Relaxed;
        let t = self.ticks.max(1) as f64;
        BridgeStats {
            hosts: self.hosts.routes.hosts(),
            cut_edges: self.cut_edges,
            bytes_down_per_tick: self.net.traffic.sent.load(Relaxed) as f64 / t,
            bytes_up_per_tick: self.net.traffic.received.load(Relaxed) as f64 / t,
            messages_down_per_tick: self.net.traffic.messages_sent.load(Relaxed) as f64 / t,
        }
    }

    /// How host 0's own collection waited.
    pub fn wait_stats(&self) -> crate::iox::WaitStats {
        self.local.wait_stats()
    }

    /// `local_alive`: the drones of `alive` that fly on host 0.
    fn mask_local(&mut self, alive: &[bool]) {
        let routes = &self.hosts.routes;
        for (i, a) in self.local_alive.iter_mut().enumerate() {
            *a = alive[i] && routes.host_of(i) == 0;
        }
    }

    /// Every live drone of `host` not yet answered is lost.
    fn lose_host(&mut self, host: usize, alive: &[bool], lost: &mut Vec<usize>, why: &str) {
        let routes = &self.hosts.routes;
        let drones: Vec<usize> = (0..routes.n())
            .filter(|&i| routes.host_of(i) == host && alive[i] && !self.answered[i])
            .collect();
        if !drones.is_empty() {
            eprintln!(
                "host {host} ({}) {why}: its drones {} are lost",
                self.hosts.name(host),
                crate::iox::abbreviated(&drones, 12)
            );
        }
        self.host_up[host] = false;
        lost.extend(drones);
    }

    /// Take host `host`'s answers of `tick`.
    #[allow(clippy::too_many_arguments)]
    fn take_answers(
        &mut self,
        host: usize,
        tick: u64,
        alive: &[bool],
        shares: Vec<Share>,
        answers: Vec<Command>,
        host_lost: Vec<u32>,
        commands: &mut [Command],
        lost: &mut Vec<usize>,
    ) -> Result<(), TransportError> {
        let n = self.hosts.routes.n();
        let routes = &self.hosts.routes;
        let bad = |detail: String| TransportError::Malformed {
            what: format!("host {host}'s answers of tick {tick}"),
            detail,
        };
        let mine = |i: usize| i < n && routes.host_of(i) == host && alive[i];
        for c in &answers {
            let i = c.drone as usize;
            if !mine(i) || c.tick != tick {
                return Err(bad(format!(
                    "a command of drone {i} for tick {}: not a live drone of host {host} \
                     in this tick",
                    c.tick
                )));
            }
            commands[i] = *c;
            self.answered[i] = true;
        }
        for &i in &host_lost {
            let i = i as usize;
            if !mine(i) {
                return Err(bad(format!(
                    "drone {i} reported lost is not a drone of host {host}"
                )));
            }
            lost.push(i);
            self.answered[i] = true;
        }
        // A live drone of the host that the agent neither answered for nor reported.
        for i in 0..n {
            if mine(i) && !self.answered[i] {
                lost.push(i);
                self.answered[i] = true;
            }
        }
        for s in &shares {
            let j = s.drone as usize;
            if j >= n || routes.host_of(j) != host || s.tick != tick {
                return Err(bad(format!(
                    "a share of drone {j} for tick {}: not a drone of host {host} in this tick",
                    s.tick
                )));
            }
        }
        // Into host 0's domain now, before the next frames; to the other hosts with
        // the next frames.
        self.local.publish_remote_shares(&shares)?;
        for s in shares {
            for &g in self.hosts.routes.share_dests(s.drone as usize) {
                if g != 0 {
                    self.pending[usize::from(g)].push(s);
                }
            }
        }
        Ok(())
    }
}

impl PlantLink for BridgedPlantLink {
    fn send_frames(&mut self, frames: &[SensorFrame]) -> Result<(), TransportError> {
        // The shares host 0's drones published last tick, for their remote neighbours:
        // all are in, since every command of that tick has come.
        self.drained.clear();
        self.local.drain_bridged_shares(&mut self.drained)?;
        for s in &self.drained {
            for &g in self.hosts.routes.share_dests(s.drone as usize) {
                self.pending[usize::from(g)].push(*s);
            }
        }
        let mut local_frames = Vec::new();
        for f in frames {
            let i = f.drone as usize;
            if i >= self.hosts.routes.n() {
                return Err(TransportError::Malformed {
                    what: format!("the frame of drone {i}"),
                    detail: format!("ids are 0..{}", self.hosts.routes.n()),
                });
            }
            match self.hosts.routes.host_of(i) {
                0 => local_frames.push(*f),
                h => self.outgoing[h].push(*f),
            }
        }
        let tick = frames.first().map_or(self.ticks, |f| f.tick);
        for h in 1..self.hosts.routes.hosts() {
            let frames = std::mem::take(&mut self.outgoing[h]);
            let shares = std::mem::take(&mut self.pending[h]);
            self.sent_to[h] = self.host_up[h] && !frames.is_empty();
            if !self.sent_to[h] {
                continue;
            }
            let msg = Down::Frames {
                tick,
                shares,
                frames,
            };
            self.net.put(h, encode(&self.run, 0, &msg))?;
        }
        self.local.send_frames(&local_frames)?;
        self.ticks = tick + 1;
        Ok(())
    }

    fn collect(
        &mut self,
        tick: u64,
        alive: &[bool],
        commands: &mut [Command],
    ) -> Result<Vec<usize>, TransportError> {
        self.mask_local(alive);
        self.answered.iter_mut().for_each(|a| *a = false);
        let mut lost = self.local.collect(tick, &self.local_alive, commands)?;
        let hosts = self.hosts.routes.hosts();
        // A host given up on earlier gets no frames: its drones still alive are lost.
        for h in 1..hosts {
            if !self.host_up[h] {
                self.lose_host(h, alive, &mut lost, "is gone");
            }
        }
        let mut waiting: Vec<usize> = (1..hosts).filter(|&h| self.sent_to[h]).collect();
        let deadline = Instant::now() + self.host_timeout;
        while !waiting.is_empty() {
            match self.net.rx.recv_deadline(deadline) {
                Ok(Inbound::Up {
                    host,
                    msg:
                        Up::Answers {
                            tick: t,
                            shares,
                            commands: answers,
                            lost: host_lost,
                        },
                }) if t == tick && waiting.contains(&host) => {
                    self.take_answers(
                        host, tick, alive, shares, answers, host_lost, commands, &mut lost,
                    )?;
                    waiting.retain(|&h| h != host);
                }
                Ok(Inbound::Gone(host)) => {
                    if waiting.contains(&host) {
                        self.lose_host(host, alive, &mut lost, "is gone (its agent left Zenoh)");
                        waiting.retain(|&h| h != host);
                    }
                    if host > 0 && host < self.host_up.len() {
                        self.host_up[host] = false;
                        self.gone[host] = true;
                    }
                }
                Ok(Inbound::Bad(e)) => {
                    return Err(TransportError::Malformed {
                        what: "a bridge message".into(),
                        detail: e.to_string(),
                    });
                }
                // A late Ready, or answers of a tick already given up on.
                Ok(_) => {}
                Err(_) => {
                    for h in std::mem::take(&mut waiting) {
                        let why = format!(
                            "sent no answers of tick {tick} within {} ms",
                            self.host_timeout.as_millis()
                        );
                        self.lose_host(h, alive, &mut lost, &why);
                    }
                }
            }
        }
        lost.sort_unstable();
        lost.dedup();
        Ok(lost)
    }

    fn finish(&mut self, tick: u64, alive: &[bool]) -> Result<(), TransportError> {
        let h = self.hosts.routes.hosts();
        // Every host whose agent is still there stops, lost drones or not.
        let mut waiting: Vec<usize> = Vec::new();
        for g in 1..h {
            if !self.gone[g] {
                let bytes = encode(&self.run, 0, &Down::Stop { tick });
                if self.net.put(g, bytes).is_ok() {
                    waiting.push(g);
                }
            }
        }
        self.mask_local(alive);
        let local = self.local.finish(tick, &self.local_alive);
        let deadline = Instant::now() + self.finish_timeout;
        let mut failures = Vec::new();
        while !waiting.is_empty() {
            match self.net.rx.recv_deadline(deadline) {
                Ok(Inbound::Up {
                    host,
                    msg: Up::Done { error },
                }) => {
                    waiting.retain(|&g| g != host);
                    if let Some(e) = error {
                        failures.push(format!("host {host}: {e}"));
                    }
                }
                Ok(Inbound::Gone(host)) => {
                    if host < h {
                        self.gone[host] = true;
                    }
                    waiting.retain(|&g| g != host);
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
        local?;
        if !waiting.is_empty() {
            return Err(TransportError::Timeout {
                what: format!("hosts {waiting:?} to stop their drones"),
                waited_ms: self.finish_timeout.as_millis() as u64,
            });
        }
        if !failures.is_empty() {
            return Err(TransportError::Middleware(failures.join("; ")));
        }
        Ok(())
    }
}

/// Close the link's Zenoh session (its liveliness token goes with it).
pub fn close(link: BridgedPlantLink) {
    let BridgedPlantLink { net, local, .. } = link;
    drop(local);
    net.close();
}
