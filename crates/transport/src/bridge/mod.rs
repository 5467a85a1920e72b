//! One process swarm over several hosts (docs/multi-host.md).
//!
//! iceoryx2 carries everything that stays on a host; between hosts a thin bridge over
//! Zenoh (cargo feature `multi-host`) carries only what crosses: host 0 runs the plant
//! and sends each other host, once per tick, one [`Down`] message with the frames of
//! its drones and the neighbour shares they need; each other host's agent plays the
//! plant for its drones in its own iceoryx2 domain and answers with one [`Up`] message:
//! their commands, their shares that leave the host, and the drones it saw die.
//!
//! Lockstep stays exact because every message carries its tick and the shares of
//! tick k travel *with* the frames of tick k + 1: an agent publishes them into its
//! domain before the frames, and the plant's host publishes the shares it receives
//! before it sends the next frames — the ordering of docs/design.md §2.2, across hosts.
//! Shares between two hosts other than host 0 go through host 0 (a star): one hop more,
//! no ordering question at all.
//!
//! This module (messages, their encoding, routes, domain names) is in every build so
//! that it is tested without Zenoh; `net`, `plant` and `agent` need the feature.

#[cfg(feature = "multi-host")]
pub mod net;
#[cfg(feature = "multi-host")]
pub mod plant;

use serde::{Deserialize, Serialize, de::DeserializeOwned};

use crate::hosts::Placement;
use crate::iox::Topology;
use swarmshow_core::msg::{Command, SensorFrame, Share};

/// First field of every bridge message: `SWB1`.
pub const MAGIC: u32 = u32::from_le_bytes(*b"SWB1");

/// Version of the bridge protocol; both ends must agree.
pub const PROTOCOL: u32 = 1;

/// What host 0 sends one other host per tick.
// Frames are ≈ 1.9 kB each and sent once per drone and tick: boxing would allocate.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Serialize, Deserialize)]
pub enum Down {
    /// Tick `tick`: the shares of tick − 1 that the host's drones take from drones on
    /// other hosts, then the frame of each of its live drones.
    Frames {
        /// The tick of the frames.
        tick: u64,
        /// Shares stamped `tick − 1` from the neighbours on other hosts.
        shares: Vec<Share>,
        /// One frame per live drone of the host, in drone-id order.
        frames: Vec<SensorFrame>,
    },
    /// The run is over: stop the host's drones and report [`Up::Done`].
    Stop {
        /// The last tick flown.
        tick: u64,
    },
}

/// What a host's agent sends host 0.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub enum Up {
    /// Every drone of the host holds its ports and the agent's own are up: the host
    /// passed its part of the startup barrier (repeated until the first frames come).
    Ready,
    /// Tick `tick`'s answers of the host.
    Answers {
        /// The tick answered.
        tick: u64,
        /// The shares of `tick` that neighbours on other hosts take.
        shares: Vec<Share>,
        /// The command of every drone that answered, in drone-id order.
        commands: Vec<Command>,
        /// Drones of this tick's frames that will never answer (crashed, frozen, gone).
        lost: Vec<u32>,
    },
    /// The host's drones have stopped (`error`: what went wrong there, if anything).
    Done {
        /// Why the host could not stop cleanly.
        error: Option<String>,
    },
}

/// A bridge message as it crosses hosts.
#[derive(Debug, Serialize, Deserialize)]
struct Envelope<T> {
    magic: u32,
    protocol: u32,
    /// Hash of the run id: a message of another run is refused.
    run: u64,
    /// The sending host.
    host: u16,
    body: T,
}

/// Why a bridge message or setup was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BridgeError {
    /// A message that does not decode, or belongs to another run or protocol.
    #[error("bridge message from host {host}: {detail}")]
    Malformed {
        /// The sending host, when known (else the key's).
        host: usize,
        /// What is wrong.
        detail: String,
    },
    /// Zenoh refused a setup step or a send.
    #[error("Zenoh: {what}: {detail}")]
    Zenoh {
        /// The step.
        what: String,
        /// Zenoh's error.
        detail: String,
    },
    /// The hosts did not come together within the startup timeout.
    #[error("run {run}: {detail}")]
    Startup {
        /// Run id.
        run: String,
        /// Which hosts are missing and what each lacked.
        detail: String,
    },
    /// The run directory's hosts file or placement does not fit this run.
    #[error("{0}")]
    Hosts(String),
}

/// FNV-1a of a run id (the run's tag in every message).
pub fn run_tag(run_id: &str) -> u64 {
    run_id.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The largest message a run of `n` drones can need, bytes: every frame and share of
/// the swarm with room to spare. Decoding refuses anything claiming more.
pub fn max_message_bytes(n: usize) -> usize {
    let per_drone = std::mem::size_of::<SensorFrame>()
        + std::mem::size_of::<Command>()
        + swarmshow_core::msg::MAX_NEIGHBOURS * std::mem::size_of::<Share>();
    4096 + 2 * n * per_drone
}

/// Encode a message of run `run_id` sent by `host`.
pub fn encode<T: Serialize>(run_id: &str, host: usize, body: &T) -> Vec<u8> {
    let env = Envelope {
        magic: MAGIC,
        protocol: PROTOCOL,
        run: run_tag(run_id),
        host: host as u16,
        body,
    };
    // Encoding plain data into a Vec cannot fail.
    bincode::serde::encode_to_vec(&env, bincode::config::standard().with_fixed_int_encoding())
        .unwrap_or_default()
}

/// Decode a message of run `run_id` that came on `from_host`'s key, refusing one of
/// another run, protocol or sender, one longer than `limit` bytes, and trailing bytes.
pub fn decode<T: DeserializeOwned>(
    bytes: &[u8],
    run_id: &str,
    from_host: usize,
    limit: usize,
) -> Result<T, BridgeError> {
    let bad = |detail: String| BridgeError::Malformed {
        host: from_host,
        detail,
    };
    if bytes.len() > limit {
        return Err(bad(format!(
            "{} bytes; allowed at most {limit} for this run",
            bytes.len()
        )));
    }
    let (env, used): (Envelope<T>, usize) = bincode::serde::decode_from_slice(
        bytes,
        bincode::config::standard()
            .with_fixed_int_encoding()
            .with_limit::<{ 1 << 30 }>(),
    )
    .map_err(|e| {
        bad(format!(
            "does not decode: {}",
            swarmshow_core::codec::describe_decode(&e)
        ))
    })?;
    if env.magic != MAGIC {
        return Err(bad(format!("magic {:#x}, expected {MAGIC:#x}", env.magic)));
    }
    if env.protocol != PROTOCOL {
        return Err(bad(format!(
            "protocol {}, this build speaks {PROTOCOL}",
            env.protocol
        )));
    }
    if env.run != run_tag(run_id) {
        return Err(bad(format!("belongs to another run than {run_id}")));
    }
    if usize::from(env.host) != from_host {
        return Err(bad(format!(
            "sent by host {} on host {from_host}'s key",
            env.host
        )));
    }
    if used != bytes.len() {
        return Err(bad(format!("{} trailing bytes", bytes.len() - used)));
    }
    Ok(env.body)
}

/// The iceoryx2 domain (run id of the prefix, services and bell) of `host` in run
/// `run_id`: the run id itself on host 0, `<run>-h<host>` elsewhere, so that two
/// "hosts" on one machine share nothing.
pub fn domain_id(run_id: &str, host: usize) -> String {
    if host == 0 {
        run_id.to_string()
    } else {
        format!("{run_id}-h{host}")
    }
}

/// Zenoh key of the [`Down`] messages to `host`.
pub fn down_key(run_id: &str, host: usize) -> String {
    format!("swarmshow/{run_id}/down/{host}")
}

/// Zenoh key of the [`Up`] messages from `host`.
pub fn up_key(run_id: &str, host: usize) -> String {
    format!("swarmshow/{run_id}/up/{host}")
}

/// Zenoh liveliness key of `host`'s agent (or host 0's plant).
pub fn alive_key(run_id: &str, host: usize) -> String {
    format!("swarmshow/{run_id}/alive/{host}")
}

/// The host a key of run `run_id` and `kind` (`up`, `down`, `alive`) names.
pub fn host_of_key(key: &str, run_id: &str, kind: &str) -> Option<usize> {
    key.strip_prefix("swarmshow/")?
        .strip_prefix(run_id)?
        .strip_prefix('/')?
        .strip_prefix(kind)?
        .strip_prefix('/')?
        .parse()
        .ok()
}

/// The file in a run directory that makes it a multi-host run: a copy of the hosts
/// file it was launched with (the placement is computed from it and the scenario, the
/// same on every host).
pub const HOSTS_FILE: &str = "hosts.toml";

/// Make this process use `host`'s iceoryx2 root from the run directory's hosts file:
/// set [`crate::iox::ROOT_VAR`] (which `run_config` and every child
/// process read) when the file gives one. An environment that already names a different
/// root is refused. Call it before any thread starts (it changes the environment).
pub fn adopt_host_root(dir: &std::path::Path, host: usize) -> Result<(), BridgeError> {
    let path = dir.join(HOSTS_FILE);
    let hosts =
        crate::hosts::HostsFile::load(&path).map_err(|e| BridgeError::Hosts(e.to_string()))?;
    let Some(spec) = hosts.hosts.get(host) else {
        return Err(BridgeError::Hosts(format!(
            "{}: no host {host}; its hosts are 0..={}",
            path.display(),
            hosts.hosts.len().saturating_sub(1)
        )));
    };
    let Some(root) = &spec.iox_root else {
        return Ok(());
    };
    let var = crate::iox::ROOT_VAR;
    match std::env::var_os(var) {
        Some(v) if !v.is_empty() && std::path::Path::new(&v) != root.as_path() => {
            Err(BridgeError::Hosts(format!(
                "{}: host {host}'s iox_root is {}, but {var} = {}",
                path.display(),
                root.display(),
                std::path::Path::new(&v).display()
            )))
        }
        _ => {
            // SAFETY: called by the binaries before they start any thread, so nothing
            // reads the environment concurrently.
            unsafe { std::env::set_var(var, root) };
            Ok(())
        }
    }
}

/// A multi-host run as every host sees it: the hosts, the placement, the routes.
#[derive(Debug, Clone)]
pub struct HostsRun {
    /// The hosts file of the run directory.
    pub hosts: crate::hosts::HostsFile,
    /// Which drone flies where.
    pub placement: Placement,
    /// Whose shares go where.
    pub routes: Routes,
}

impl HostsRun {
    /// Read `RUN_DIR/hosts.toml` and place the drones of `topology` on its hosts.
    pub fn load(dir: &std::path::Path, topology: &Topology) -> Result<Self, BridgeError> {
        let path = dir.join(HOSTS_FILE);
        let hosts =
            crate::hosts::HostsFile::load(&path).map_err(|e| BridgeError::Hosts(e.to_string()))?;
        Self::new(hosts, topology)
    }

    /// Place the drones of `topology` on `hosts`.
    pub fn new(hosts: crate::hosts::HostsFile, topology: &Topology) -> Result<Self, BridgeError> {
        let placement = Placement::for_hosts(&hosts, &topology.neighbours)
            .map_err(|e| BridgeError::Hosts(e.to_string()))?;
        // A host without drones would have nothing to fly and nothing to wait for.
        if let Some(h) = (0..placement.hosts()).find(|&h| placement.drones_on(h).is_empty()) {
            return Err(BridgeError::Hosts(format!(
                "host {h} ({}) gets no drones: {} drones over {} hosts; give every host at \
                 least one (fewer hosts, or `drones = …` per host)",
                hosts.hosts[h].name,
                topology.n(),
                placement.hosts()
            )));
        }
        let routes = Routes::new(&placement, topology);
        Ok(Self {
            hosts,
            placement,
            routes,
        })
    }

    /// The host's name in the hosts file.
    pub fn name(&self, host: usize) -> &str {
        &self.hosts.hosts[host].name
    }

    /// What `swarmshow hosts RUN_DIR [--host H]` prints. With `host`, the ids of the drones
    /// that host flies on one line, separated by spaces (what `scripts/launch.sh` starts
    /// there); without, the placement's summary line and then one line per host with its
    /// drones. A host outside the run is refused, naming `--host` and the allowed range.
    pub fn listing(
        &self,
        topology: &Topology,
        host: Option<usize>,
    ) -> Result<String, swarmshow_core::validation::Invalid> {
        let hosts = self.routes.hosts();
        match host {
            Some(h) if h < hosts => {
                let ids: Vec<String> = self
                    .placement
                    .drones_on(h)
                    .iter()
                    .map(|i| i.to_string())
                    .collect();
                Ok(format!("{}\n", ids.join(" ")))
            }
            Some(h) => Err(swarmshow_core::validation::Invalid::new(
                "--host",
                format!("{h}: the run's hosts are 0..={}", hosts - 1),
            )),
            None => {
                let names: Vec<String> = self.hosts.hosts.iter().map(|h| h.name.clone()).collect();
                let mut out = format!(
                    "{}\n",
                    self.placement.describe(&topology.neighbours, &names)
                );
                for (h, name) in names.iter().enumerate() {
                    out.push_str(&format!(
                        "host {h} ({name}): drones {:?}\n",
                        self.placement.drones_on(h)
                    ));
                }
                Ok(out)
            }
        }
    }
}

/// Who needs whose shares: for each drone, the hosts other than its own where one of
/// its graph neighbours flies.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Routes {
    host_of: Vec<u16>,
    hosts: usize,
    share_dests: Vec<Vec<u16>>,
}

impl Routes {
    /// The routes of `placement` over the communication graph `topology`.
    pub fn new(placement: &Placement, topology: &Topology) -> Self {
        let n = topology.n();
        let host_of: Vec<u16> = (0..n).map(|i| placement.host_of(i) as u16).collect();
        let share_dests = (0..n)
            .map(|j| {
                let mut d: Vec<u16> = topology.neighbours[j]
                    .iter()
                    .map(|&k| host_of[k])
                    .filter(|&h| h != host_of[j])
                    .collect();
                d.sort_unstable();
                d.dedup();
                d
            })
            .collect();
        Self {
            host_of,
            hosts: placement.hosts(),
            share_dests,
        }
    }

    /// Number of hosts.
    pub fn hosts(&self) -> usize {
        self.hosts
    }

    /// Number of drones.
    pub fn n(&self) -> usize {
        self.host_of.len()
    }

    /// The host drone `i` flies on.
    pub fn host_of(&self, i: usize) -> usize {
        usize::from(self.host_of[i])
    }

    /// Which drones fly on `host`.
    pub fn served_on(&self, host: usize) -> Vec<bool> {
        self.host_of
            .iter()
            .map(|&h| usize::from(h) == host)
            .collect()
    }

    /// The hosts other than its own that take drone `j`'s shares.
    pub fn share_dests(&self, j: usize) -> &[u16] {
        &self.share_dests[j]
    }
}

/// What crossed hosts in a multi-host run, per tick flown.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BridgeStats {
    /// Hosts of the run.
    pub hosts: usize,
    /// Graph edges whose ends fly on different hosts.
    pub cut_edges: usize,
    /// Bytes host 0 sent the other hosts, per tick.
    pub bytes_down_per_tick: f64,
    /// Bytes the other hosts sent host 0, per tick.
    pub bytes_up_per_tick: f64,
    /// Messages host 0 sent, per tick.
    pub messages_down_per_tick: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn share(drone: u32, tick: u64) -> Share {
        Share {
            tick,
            drone,
            p_err: [1.0, -2.5, f64::MIN_POSITIVE],
            v_err: [0.1, 0.2, -0.0],
            ..Share::default()
        }
    }

    #[test]
    fn messages_round_trip_bit_for_bit() {
        let mut f = SensorFrame::stop(7, 3);
        f.flags = 0;
        f.state[4] = -1.0e-300;
        f.n_drones = 2;
        f.drones[1].position = [1.0, 2.0, 3.0];
        let down = Down::Frames {
            tick: 7,
            shares: vec![share(1, 6), share(9, 6)],
            frames: vec![f],
        };
        let bytes = encode("run-a", 0, &down);
        let back: Down = decode(&bytes, "run-a", 0, max_message_bytes(16)).expect("decodes");
        let Down::Frames {
            tick,
            shares,
            frames,
        } = back
        else {
            panic!("kind changed");
        };
        assert_eq!(tick, 7);
        assert_eq!(shares, vec![share(1, 6), share(9, 6)]);
        assert_eq!(frames.len(), 1);
        assert_eq!(frames[0].state.map(f64::to_bits), f.state.map(f64::to_bits));
        assert_eq!(frames[0].drones[1].position, [1.0, 2.0, 3.0]);
        assert_eq!(frames[0].n_drones, 2);

        let up = Up::Answers {
            tick: 7,
            shares: vec![share(4, 7)],
            commands: vec![Command {
                tick: 7,
                drone: 4,
                thrust: 9.81,
                ..Command::default()
            }],
            lost: vec![5],
        };
        let bytes = encode("run-a", 2, &up);
        let Up::Answers { commands, lost, .. } =
            decode::<Up>(&bytes, "run-a", 2, max_message_bytes(16)).expect("decodes")
        else {
            panic!("kind changed");
        };
        assert_eq!(commands[0].thrust, 9.81);
        assert_eq!(lost, vec![5]);
    }

    #[test]
    fn foreign_or_damaged_messages_are_refused() {
        let bytes = encode("run-a", 1, &Up::Ready);
        let limit = max_message_bytes(4);
        assert!(decode::<Up>(&bytes, "run-a", 1, limit).is_ok());
        let err = |r: Result<Up, BridgeError>| r.expect_err("refused").to_string();
        assert!(err(decode(&bytes, "run-b", 1, limit)).contains("another run"));
        assert!(err(decode(&bytes, "run-a", 2, limit)).contains("sent by host 1"));
        assert!(err(decode(&bytes[..bytes.len() - 1], "run-a", 1, limit)).contains("decode"));
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(err(decode(&longer, "run-a", 1, limit)).contains("trailing"));
        let mut wrong = bytes.clone();
        wrong[0] ^= 1;
        assert!(err(decode(&wrong, "run-a", 1, limit)).contains("magic"));
        assert!(err(decode(&bytes, "run-a", 1, 3)).contains("allowed at most 3"));
        // A length field claiming far more than is there fails without allocating it.
        let mut huge = encode(
            "run-a",
            1,
            &Up::Answers {
                tick: 0,
                shares: vec![],
                commands: vec![],
                lost: vec![],
            },
        );
        let at = huge.len() - 24; // the first Vec's u64 length
        huge[at..at + 8].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(decode::<Up>(&huge, "run-a", 1, limit).is_err());
    }

    #[test]
    fn keys_name_their_host() {
        assert_eq!(host_of_key(&up_key("r1", 3), "r1", "up"), Some(3));
        assert_eq!(host_of_key(&down_key("r1", 3), "r1", "up"), None);
        assert_eq!(host_of_key(&alive_key("r1", 0), "r1", "alive"), Some(0));
        assert_eq!(host_of_key(&up_key("r12", 3), "r1", "up"), None);
        assert_eq!(domain_id("r1", 0), "r1");
        assert_eq!(domain_id("r1", 2), "r1-h2");
    }

    #[test]
    fn a_host_without_drones_is_refused() {
        let topology = Topology {
            neighbours: vec![vec![1], vec![0, 2], vec![1]],
        };
        let ok = HostsRun::new(crate::hosts::HostsFile::loopback(3, 17000), &topology);
        assert_eq!(
            ok.expect("3 drones on 3 hosts")
                .placement
                .drones_on(2)
                .len(),
            1
        );
        let err = HostsRun::new(crate::hosts::HostsFile::loopback(4, 17000), &topology)
            .expect_err("4 hosts for 3 drones")
            .to_string();
        assert!(
            err.contains("host 3") && err.contains("gets no drones"),
            "{err}"
        );
    }

    #[test]
    fn the_listing_names_each_hosts_drones_and_refuses_a_host_outside_the_run() {
        // A path 0-1-2-3 on two hosts: drones {0, 1} and {2, 3}, one edge cut.
        let topology = Topology {
            neighbours: vec![vec![1], vec![0, 2], vec![1, 3], vec![2]],
        };
        let run = HostsRun::new(crate::hosts::HostsFile::loopback(2, 17000), &topology)
            .expect("4 drones on 2 hosts");
        let all = run.listing(&topology, None).expect("whole listing");
        let lines: Vec<&str> = all.lines().collect();
        assert_eq!(lines.len(), 3, "{all}");
        assert!(lines[0].contains("1 of 3 graph edges cut"), "{all}");
        assert_eq!(lines[1], format!("host 0 ({}): drones [0, 1]", run.name(0)));
        assert_eq!(lines[2], format!("host 1 ({}): drones [2, 3]", run.name(1)));
        assert_eq!(run.listing(&topology, Some(1)).expect("host 1"), "2 3\n");
        let err = run.listing(&topology, Some(2)).expect_err("no host 2");
        assert!(
            err.to_string().contains("--host") && err.to_string().contains("0..=1"),
            "{err}"
        );
    }

    #[test]
    fn shares_go_to_every_other_host_with_a_neighbour() {
        // A path 0-1-2-3 over hosts [0, 0, 1, 2].
        let topology = Topology {
            neighbours: vec![vec![1], vec![0, 2], vec![1, 3], vec![2]],
        };
        let placement = Placement::from_hosts(vec![0, 0, 1, 2], 3).expect("placement");
        let r = Routes::new(&placement, &topology);
        assert_eq!(r.share_dests(0), &[] as &[u16]);
        assert_eq!(r.share_dests(1), &[1]);
        assert_eq!(r.share_dests(2), &[0, 2]);
        assert_eq!(r.share_dests(3), &[1]);
        assert_eq!(r.served_on(0), vec![true, true, false, false]);
    }
}
