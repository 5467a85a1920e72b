//! The machines of a multi-host run (`hosts.toml`) and the placement of drones on them.
//!
//! A multi-host run (issue 16, `docs/notes/multi-host-research.md`) spans H machines.
//! Host 0 runs the plant; every other host connects to host 0's `listen` endpoint and
//! flies its share of the drones. This module has the two pieces every layout of such a
//! run needs before anything is started:
//!
//! - [`HostsFile`]: the hosts file, one `[[host]]` table per machine, validated on load
//!   (names, the `tcp/<address>:<port>` endpoint, the iceoryx2 root of each host);
//! - [`Placement`]: which drone flies on which host. A graph edge whose two drones are on
//!   different hosts (a *cut edge*) costs cross-host traffic every tick, so the placement
//!   keeps graph neighbours together while giving each host exactly its capacity.
//!
//! ```toml
//! # Host 0 runs the plant; every other host connects to host 0's `listen` endpoint.
//! [[host]]
//! name = "a"                        # 1..=32 characters of A-Z a-z 0-9 -, unique
//! listen = "tcp/127.0.0.1:17447"    # required on host 0; allowed (and unused) elsewhere
//! drones = 8                        # optional; if given on one host, give it on all
//! iox_root = "/tmp/iceoryx2-a/"     # optional: absolute root of this host's iceoryx2 domain
//! [[host]]
//! name = "b"
//! ```
//!
//! The placement is deterministic (no hash-map iteration, no randomness) and
//! near-linear in the number of graph edges: see [`Placement::new`].

mod file;
mod placement;

pub use file::{HostSpec, HostsFile};
pub use placement::Placement;

/// Most hosts in one run.
pub const MAX_HOSTS: usize = 64;
/// Largest hosts file read, bytes (1 MiB; a file of [`MAX_HOSTS`] hosts is a few kB).
pub const MAX_FILE_BYTES: u64 = 1 << 20;
/// Longest host name, characters.
pub const MAX_NAME_CHARS: usize = 32;

/// Why a hosts file or a placement is refused.
#[derive(Debug, thiserror::Error)]
pub enum HostsError {
    /// The hosts file could not be read.
    #[error("{path}: cannot read: {reason}")]
    Io {
        /// The hosts file.
        path: String,
        /// The underlying error.
        reason: std::io::Error,
    },
    /// The hosts file is larger than [`MAX_FILE_BYTES`].
    #[error("{path}: larger than {limit} bytes (a hosts file of {MAX_HOSTS} hosts is a few kB)")]
    TooLarge {
        /// The hosts file.
        path: String,
        /// The limit, bytes.
        limit: u64,
    },
    /// The text is not UTF-8, or not TOML for a hosts file (syntax, unknown field, type).
    #[error("{path}: {message}")]
    Parse {
        /// The hosts file.
        path: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// The file lists no host, or more than [`MAX_HOSTS`].
    #[error("{path}: host: {count} [[host]] tables, must be 1..={MAX_HOSTS}")]
    HostCount {
        /// The hosts file.
        path: String,
        /// How many `[[host]]` tables it has.
        count: usize,
    },
    /// One field of one host is out of its allowed range.
    #[error("{path}: host {index} ({name:?}): {field}{}: {message}", shown(.value))]
    Host {
        /// The hosts file.
        path: String,
        /// The host's index (its position in the file, from 0).
        index: usize,
        /// The host's name, as written.
        name: String,
        /// The field: `name`, `listen`, `drones` or `iox_root`.
        field: &'static str,
        /// The offending value, quoted as in TOML (`None` for a missing field).
        value: Option<String>,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A placement over no host, or more than [`MAX_HOSTS`].
    #[error("placement: {count} hosts, must be 1..={MAX_HOSTS}")]
    Hosts {
        /// How many hosts were asked for.
        count: usize,
    },
    /// The hosts' capacities do not sum to the number of drones.
    #[error(
        "placement: the hosts' capacities sum to {sum} drones, but the swarm has {n}; they must sum to {n}"
    )]
    CapacitySum {
        /// The sum of the capacities (saturated at `usize::MAX`).
        sum: usize,
        /// The number of drones N.
        n: usize,
    },
    /// `drones` is given on some hosts of a hosts file but not on all.
    #[error(
        "hosts file: host {index} ({name:?}): drones: not given, but host {given_index} \
         ({given_name:?}) gives it; give `drones` on every host or on none"
    )]
    DronesMissing {
        /// The first host without `drones`.
        index: usize,
        /// Its name.
        name: String,
        /// The first host with `drones`.
        given_index: usize,
        /// Its name.
        given_name: String,
    },
    /// The hosts' `drones` do not sum to the number of drones.
    #[error(
        "hosts file: the hosts' `drones` sum to {sum}, but the swarm has {n} drones; they must sum to {n}"
    )]
    DronesSum {
        /// The sum of the hosts' `drones` (saturated at `usize::MAX`).
        sum: usize,
        /// The number of drones N.
        n: usize,
    },
    /// A drone's neighbour list is not part of an undirected graph on `0..N`.
    #[error("placement: drone {drone}: neighbours: {message}")]
    Graph {
        /// The drone whose list is wrong.
        drone: usize,
        /// What is wrong and what is required.
        message: String,
    },
    /// An explicit assignment puts a drone on a host that does not exist.
    #[error("placement: drone {drone}: host {host} is outside 0..{hosts}")]
    Assignment {
        /// The drone.
        drone: usize,
        /// The host it was given.
        host: usize,
        /// The number of hosts.
        hosts: usize,
    },
}

/// Result of this module's operations.
pub type Result<T, E = HostsError> = std::result::Result<T, E>;

/// ` = <value>` for an error naming a value, nothing for a missing field.
fn shown(value: &Option<String>) -> String {
    value
        .as_ref()
        .map(|v| format!(" = {v}"))
        .unwrap_or_default()
}
