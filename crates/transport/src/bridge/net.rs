//! The Zenoh side of the bridge: one session per host, explicit TCP endpoints (no
//! multicast or gossip scouting), reliable delivery with blocking congestion control,
//! and a liveliness token per host whose disappearance tells the others it is gone.
//! Callbacks run on Zenoh's threads; they only decode and hand the message to the
//! host's loop through a channel.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use crossbeam_channel::{Receiver, Sender, unbounded};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Config, Session, Wait};

use super::{BridgeError, Down, Up, alive_key, decode, down_key, host_of_key, up_key};
use crate::TransportError;
use crate::hosts::HostsFile;

/// What arrived from another host.
#[derive(Debug)]
pub enum Inbound {
    /// An agent's message (on host 0).
    Up {
        /// The host it came from.
        host: usize,
        /// The message.
        msg: Up,
    },
    /// Host 0's message (on an agent).
    Down(Down),
    /// A host's liveliness token went away: its agent (or host 0's plant) is gone.
    Gone(usize),
    /// A message that does not decode or belongs elsewhere.
    Bad(BridgeError),
}

/// Bytes that crossed hosts through this session.
#[derive(Debug, Default)]
pub struct Traffic {
    /// Bytes sent.
    pub sent: AtomicU64,
    /// Bytes received.
    pub received: AtomicU64,
    /// Messages sent.
    pub messages_sent: AtomicU64,
}

/// One host's Zenoh session and its declared keys.
pub struct Net {
    /// `(host, publisher)` for every host this one sends to.
    publishers: Vec<(usize, zenoh::pubsub::Publisher<'static>)>,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    _token: zenoh::liveliness::LivelinessToken,
    /// What arrived, in arrival order.
    pub rx: Receiver<Inbound>,
    /// What crossed hosts.
    pub traffic: Arc<Traffic>,
    // Declared last: closed after everything declared on it.
    session: Session,
}

fn zerr(what: &str) -> impl Fn(zenoh::Error) -> BridgeError + '_ {
    move |e| BridgeError::Zenoh {
        what: what.to_string(),
        detail: e.to_string(),
    }
}

/// A JSON5 list of strings.
fn json_list(items: &[&str]) -> String {
    let quoted: Vec<String> = items.iter().map(|e| format!("{e:?}")).collect();
    format!("[{}]", quoted.join(","))
}

/// The session config of `host`: host 0 listens on its endpoint, the others connect
/// to it (retrying while it starts); no scouting, TCP only, a 2 s lease so a dead
/// host is noticed soon even without a TCP reset.
fn config(hosts: &HostsFile, host: usize) -> Result<Config, BridgeError> {
    let endpoint = hosts.hosts[0].listen.clone().unwrap_or_default();
    let mut c = Config::default();
    let set = |c: &mut Config, key: &str, value: &str| {
        c.insert_json5(key, value).map_err(|e| BridgeError::Zenoh {
            what: format!("config {key} = {value}"),
            detail: e.to_string(),
        })
    };
    set(&mut c, "mode", r#""peer""#)?;
    if host == 0 {
        set(&mut c, "listen/endpoints", &json_list(&[&endpoint]))?;
        set(&mut c, "connect/endpoints", "[]")?;
    } else {
        set(&mut c, "listen/endpoints", "[]")?;
        set(&mut c, "connect/endpoints", &json_list(&[&endpoint]))?;
        // Retry quickly while host 0 starts, for at most a minute (then the agent's
        // own startup bound reports what is missing).
        set(
            &mut c,
            "connect/retry",
            "{period_init_ms: 50, period_max_ms: 500, period_increase_factor: 2}",
        )?;
        set(&mut c, "connect/timeout_ms", "60000")?;
    }
    set(&mut c, "scouting/multicast/enabled", "false")?;
    set(&mut c, "scouting/gossip/enabled", "false")?;
    set(&mut c, "transport/link/tx/lease", "2000")?;
    Ok(c)
}

impl Net {
    /// Host `host`'s session. Host 0: a publisher of [`Down`] per other host, a
    /// subscriber to every host's [`Up`], and a watch on the other hosts' liveliness.
    /// Host h ≥ 1: a subscriber to its [`Down`] messages, a publisher of its [`Up`]
    /// messages, and a watch on host 0's liveliness.
    pub fn open(
        run: &str,
        host: usize,
        hosts: &HostsFile,
        n_drones: usize,
    ) -> Result<Self, BridgeError> {
        let session = zenoh::open(config(hosts, host)?)
            .wait()
            .map_err(zerr(&format!("opening host {host}'s Zenoh session")))?;
        let (tx, rx) = unbounded();
        let traffic = Arc::new(Traffic::default());
        let limit = super::max_message_bytes(n_drones);
        let plant = host == 0;
        // Host 0 hears every agent on `up/*` (the sender is the key's host); an agent
        // hears host 0 on its own `down/<host>`.
        let inbound_key = if plant {
            format!("swarmshow/{run}/up/*")
        } else {
            down_key(run, host)
        };
        let receiver = {
            let (tx, traffic, run) = (tx.clone(), traffic.clone(), run.to_string());
            session
                .declare_subscriber(inbound_key.clone())
                .callback(move |s: Sample| {
                    let bytes = s.payload().to_bytes();
                    traffic
                        .received
                        .fetch_add(bytes.len() as u64, Ordering::Relaxed);
                    let msg = if plant {
                        let Some(from) = host_of_key(s.key_expr().as_str(), &run, "up") else {
                            return;
                        };
                        decode::<Up>(&bytes, &run, from, limit)
                            .map(|msg| Inbound::Up { host: from, msg })
                    } else {
                        decode::<Down>(&bytes, &run, 0, limit).map(Inbound::Down)
                    };
                    let _ = tx.send(msg.unwrap_or_else(Inbound::Bad));
                })
                .wait()
                .map_err(zerr(&format!("subscribing to {inbound_key}")))?
        };
        let watched = if plant {
            format!("swarmshow/{run}/alive/*")
        } else {
            alive_key(run, 0)
        };
        let watch = watch_liveliness(&session, run, &watched, tx)?;
        let publishers = if plant {
            (1..hosts.hosts.len())
                .map(|to| Ok((to, publisher(&session, down_key(run, to))?)))
                .collect::<Result<Vec<_>, BridgeError>>()?
        } else {
            vec![(0, publisher(&session, up_key(run, host))?)]
        };
        let token = session
            .liveliness()
            .declare_token(alive_key(run, host))
            .wait()
            .map_err(zerr(&format!("declaring host {host}'s liveliness")))?;
        Ok(Self {
            publishers,
            _subscribers: vec![receiver, watch],
            _token: token,
            rx,
            traffic,
            session,
        })
    }

    /// Send `bytes` to host `to` (blocking while Zenoh's queue is full: nothing is
    /// dropped under congestion).
    pub fn put(&self, to: usize, bytes: Vec<u8>) -> Result<(), TransportError> {
        let Some((_, p)) = self.publishers.iter().find(|(h, _)| *h == to) else {
            return Err(TransportError::Middleware(format!(
                "no Zenoh publisher towards host {to}"
            )));
        };
        let len = bytes.len() as u64;
        p.put(bytes)
            .wait()
            .map_err(|e| TransportError::Middleware(format!("Zenoh put to host {to}: {e}")))?;
        self.traffic.sent.fetch_add(len, Ordering::Relaxed);
        self.traffic.messages_sent.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }

    /// Whether host `to` has declared its subscriber for what this host sends it (a
    /// message sent before would be lost: there is no history).
    pub fn matching(&self, to: usize) -> bool {
        self.publishers
            .iter()
            .find(|(h, _)| *h == to)
            .and_then(|(_, p)| p.matching_status().wait().ok())
            .is_some_and(|m| m.matching())
    }

    /// Close the session (its liveliness token goes with it).
    pub fn close(self) {
        let Net {
            publishers,
            _subscribers,
            _token,
            session,
            ..
        } = self;
        drop(publishers);
        drop(_subscribers);
        drop(_token);
        let _ = session.close().wait();
    }
}

/// One publisher: reliable (Zenoh's default), blocking when the queue is full, all
/// lockstep traffic on one priority (so one stream stays in order), not batched (the
/// bridge batches a whole tick itself).
fn publisher(
    session: &Session,
    key: String,
) -> Result<zenoh::pubsub::Publisher<'static>, BridgeError> {
    session
        .declare_publisher(key.clone())
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(|e| BridgeError::Zenoh {
            what: format!("declaring the publisher {key}"),
            detail: e.to_string(),
        })
}

/// Report every host whose liveliness token under `pattern` goes away.
fn watch_liveliness(
    session: &Session,
    run: &str,
    pattern: &str,
    tx: Sender<Inbound>,
) -> Result<zenoh::pubsub::Subscriber<()>, BridgeError> {
    let run = run.to_string();
    session
        .liveliness()
        .declare_subscriber(pattern)
        .callback(move |s: Sample| {
            if s.kind() == SampleKind::Delete
                && let Some(h) = host_of_key(s.key_expr().as_str(), &run, "alive")
            {
                let _ = tx.send(Inbound::Gone(h));
            }
        })
        .wait()
        .map_err(|e| BridgeError::Zenoh {
            what: format!("watching the liveliness of {pattern}"),
            detail: e.to_string(),
        })
}
