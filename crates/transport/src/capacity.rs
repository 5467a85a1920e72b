//! What a run of N drones needs from the machine, checked before anything is started.
//!
//! A swarm size the machine cannot carry must be refused up front with the limit named
//! and how to raise it, not found out by an allocation failure, a hung barrier or the
//! out-of-memory killer halfway through a launch. [`check`] compares a layout's needs
//! for N drones — memory, file descriptors, processes and threads, memory maps — with
//! what this process and machine allow:
//!
//! | layout | memory | descriptors | tasks |
//! |---|---|---|---|
//! | sequential, parallel | N × [`IN_PROCESS_BYTES_PER_DRONE`] | — | one thread per core |
//! | threads | N × [`THREAD_BYTES_PER_DRONE`] | — | N threads, 2 maps each |
//! | processes | N × [`PROCESS_BYTES_PER_DRONE`] + plant | plant: 12 per drone + 64 | N + 1 processes |
//!
//! The per-drone figures are peak resident memory measured with `swarmshow bench` on
//! the development machine (docs/scale.md), rounded up with margin; they are
//! estimates, so the check refuses only what clearly does not fit.
//!
//! Limits read: `MemAvailable` (/proc/meminfo) and RLIMIT_AS / RLIMIT_DATA for memory,
//! RLIMIT_NOFILE's hard limit (the plant raises its soft limit to it), RLIMIT_NPROC
//! (not enforced for root), /proc/sys/kernel/threads-max and pid_max, and
//! /proc/sys/vm/max_map_count. A limit that cannot be read is not checked.

use crate::Layout;
use crate::iox::{PLANT_FDS_BASE, PLANT_FDS_PER_DRONE};
use swarmshow_core::msg::MAX_DRONES;

/// Resident memory per drone in one process (sequential, parallel), bytes: measured
/// ≈ 6.5 kB per drone from 1,000 to 10,000 drones, taken as 32 kB.
pub const IN_PROCESS_BYTES_PER_DRONE: u64 = 32 << 10;
/// Resident memory per drone thread (its node, channels and the touched part of its
/// stack), bytes.
pub const THREAD_BYTES_PER_DRONE: u64 = 256 << 10;
/// Resident memory per drone process (measured ≈ 8.3 MB), bytes.
pub const PROCESS_BYTES_PER_DRONE: u64 = 12 << 20;
/// The plant process's resident memory per drone (its iceoryx2 ports and mappings),
/// bytes (measured 140 MB at 256 drones).
pub const PLANT_BYTES_PER_DRONE: u64 = 1 << 20;
/// Fixed memory of any run (binary, plan, buffers), bytes.
pub const BASE_BYTES: u64 = 64 << 20;

/// A limit the run would exceed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Shortfall {
    /// The limit, as the user knows it ("memory (MemAvailable)", "RLIMIT_NOFILE").
    pub limit: String,
    /// What the run needs, in the limit's unit.
    pub needed: u64,
    /// What the limit allows.
    pub allowed: u64,
    /// The unit of `needed` and `allowed`.
    pub unit: &'static str,
    /// How to raise the limit.
    pub raise: String,
}

/// Why a swarm size is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CapacityError {
    /// Beyond the simulator's own maximum.
    #[error("{n} drones: allowed 1..={max} (fault streams key a link by two 16-bit drone ids)")]
    TooMany {
        /// Drones asked for.
        n: usize,
        /// The maximum.
        max: usize,
    },
    /// Beyond what this machine or process allows.
    #[error("{}", describe(*.n, *.layout, .short))]
    Machine {
        /// Drones asked for.
        n: usize,
        /// The layout.
        layout: Layout,
        /// Every limit the run would exceed.
        short: Vec<Shortfall>,
    },
}

fn describe(n: usize, layout: Layout, short: &[Shortfall]) -> String {
    let mut s = format!(
        "{n} drones do not fit this machine in the {} layout:",
        layout.name()
    );
    for f in short {
        s.push_str(&format!(
            "\n  {}: needs {} {unit}, allowed {} {unit}; {}",
            f.limit,
            f.needed,
            f.allowed,
            f.raise,
            unit = f.unit
        ));
    }
    s
}

/// What a run of `n` drones in `layout` needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Needs {
    /// Resident memory, bytes.
    pub memory: u64,
    /// File descriptors of the most demanding process (the plant).
    pub fds: u64,
    /// Processes started.
    pub processes: u64,
    /// Threads, over all processes.
    pub threads: u64,
    /// Memory maps of the most demanding process.
    pub maps: u64,
}

impl Needs {
    /// The needs of `n` drones in `layout`.
    pub fn of(n: usize, layout: Layout) -> Self {
        let n = n as u64;
        match layout {
            Layout::Sequential | Layout::Parallel => Self {
                memory: BASE_BYTES + n * IN_PROCESS_BYTES_PER_DRONE,
                fds: 0,
                processes: 0,
                threads: 0,
                maps: 0,
            },
            Layout::Threads => Self {
                memory: BASE_BYTES + n * THREAD_BYTES_PER_DRONE,
                fds: 0,
                processes: 0,
                threads: n,
                // A thread's stack and its guard page.
                maps: 2 * n + 1024,
            },
            Layout::Processes => Self {
                memory: BASE_BYTES + n * (PROCESS_BYTES_PER_DRONE + PLANT_BYTES_PER_DRONE),
                fds: PLANT_FDS_PER_DRONE * n + PLANT_FDS_BASE,
                processes: n + 1,
                // iceoryx2 and a few threads per process.
                threads: 4 * (n + 1),
                // The plant maps a few segments per drone.
                maps: 8 * n + 1024,
            },
        }
    }
}

/// What this process and machine allow (`None`: not known, not checked).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Limits {
    /// Memory available to new work, bytes (`MemAvailable`).
    pub mem_available: Option<u64>,
    /// RLIMIT_AS or RLIMIT_DATA, whichever is lower, bytes.
    pub address_space: Option<u64>,
    /// RLIMIT_NOFILE hard limit.
    pub nofile_hard: Option<u64>,
    /// RLIMIT_NPROC soft limit (`None` for root, for whom it is not enforced).
    pub nproc: Option<u64>,
    /// kernel.threads-max.
    pub threads_max: Option<u64>,
    /// kernel.pid_max.
    pub pid_max: Option<u64>,
    /// vm.max_map_count.
    pub max_map_count: Option<u64>,
}

/// The soft limit of `resource`, `None` when unlimited or unreadable.
fn rlimit_soft(resource: libc::__rlimit_resource_t) -> Option<u64> {
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit only writes the struct passed by pointer.
    let ok = unsafe { libc::getrlimit(resource, &mut lim) } == 0;
    (ok && lim.rlim_cur != libc::RLIM_INFINITY).then_some(lim.rlim_cur)
}

fn read_number(path: &str) -> Option<u64> {
    std::fs::read_to_string(path).ok()?.trim().parse().ok()
}

impl Limits {
    /// The limits of this process on this machine.
    pub fn current() -> Self {
        let mem_available = std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
            let line = m.lines().find(|l| l.starts_with("MemAvailable:"))?;
            let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kb * 1024)
        });
        let address_space = [libc::RLIMIT_AS, libc::RLIMIT_DATA]
            .into_iter()
            .filter_map(rlimit_soft)
            .min();
        let nofile_hard = {
            let mut lim = libc::rlimit {
                rlim_cur: 0,
                rlim_max: 0,
            };
            // SAFETY: getrlimit only writes the struct passed by pointer.
            let ok = unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim) } == 0;
            (ok && lim.rlim_max != libc::RLIM_INFINITY).then_some(lim.rlim_max)
        };
        // SAFETY: geteuid has no preconditions.
        let root = unsafe { libc::geteuid() } == 0;
        let nproc = if root {
            None
        } else {
            rlimit_soft(libc::RLIMIT_NPROC)
        };
        Self {
            mem_available,
            address_space,
            nofile_hard,
            nproc,
            threads_max: read_number("/proc/sys/kernel/threads-max"),
            pid_max: read_number("/proc/sys/kernel/pid_max"),
            max_map_count: read_number("/proc/sys/vm/max_map_count"),
        }
    }
}

/// Check that `n` drones fit the simulator and this machine in `layout`.
pub fn check(n: usize, layout: Layout) -> Result<Needs, CapacityError> {
    check_against(n, layout, &Limits::current())
}

/// [`check`] against given limits.
pub fn check_against(n: usize, layout: Layout, limits: &Limits) -> Result<Needs, CapacityError> {
    if n == 0 || n > MAX_DRONES {
        return Err(CapacityError::TooMany { n, max: MAX_DRONES });
    }
    let needs = Needs::of(n, layout);
    let mut short = Vec::new();
    let mib = |b: u64| b.div_ceil(1 << 20);
    let mut over = |limit: &str, needed: u64, allowed: Option<u64>, unit, raise: &str| {
        if let Some(allowed) = allowed
            && needed > allowed
        {
            short.push(Shortfall {
                limit: limit.to_string(),
                needed,
                allowed,
                unit,
                raise: raise.to_string(),
            });
        }
    };
    over(
        "memory (MemAvailable in /proc/meminfo)",
        mib(needs.memory),
        limits.mem_available.map(mib),
        "MiB",
        "fly fewer drones, free memory, or use a layout that needs less (sequential, parallel)",
    );
    over(
        "address space (RLIMIT_AS / RLIMIT_DATA)",
        mib(needs.memory),
        limits.address_space.map(mib),
        "MiB",
        "raise it with `ulimit -v` / `ulimit -d`",
    );
    if needs.fds > 0 {
        over(
            "file descriptors of the plant (RLIMIT_NOFILE hard limit)",
            needs.fds,
            limits.nofile_hard,
            "descriptors",
            "raise the hard limit (`ulimit -Hn`, /etc/security/limits.conf, or systemd's LimitNOFILE)",
        );
    }
    if needs.threads > 0 {
        over(
            "threads and processes of this user (RLIMIT_NPROC)",
            needs.threads,
            limits.nproc,
            "tasks",
            "raise it with `ulimit -u`",
        );
        over(
            "threads of the system (kernel.threads-max)",
            needs.threads,
            limits.threads_max,
            "threads",
            "raise it with `sysctl kernel.threads-max=…`",
        );
    }
    if needs.processes > 0 {
        over(
            "process ids (kernel.pid_max)",
            needs.threads,
            limits.pid_max,
            "ids",
            "raise it with `sysctl kernel.pid_max=…`",
        );
    }
    if needs.maps > 0 {
        over(
            "memory maps of one process (vm.max_map_count)",
            needs.maps,
            limits.max_map_count,
            "maps",
            "raise it with `sysctl vm.max_map_count=…`",
        );
    }
    if short.is_empty() {
        Ok(needs)
    } else {
        Err(CapacityError::Machine { n, layout, short })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roomy() -> Limits {
        Limits {
            mem_available: Some(24 << 30),
            address_space: None,
            nofile_hard: Some(1 << 20),
            nproc: None,
            threads_max: Some(190_000),
            pid_max: Some(4_194_304),
            max_map_count: Some(65_530),
        }
    }

    #[test]
    fn sizes_beyond_the_cap_are_refused_by_name() {
        let e = check_against(MAX_DRONES + 1, Layout::Sequential, &roomy()).unwrap_err();
        assert_eq!(
            e,
            CapacityError::TooMany {
                n: MAX_DRONES + 1,
                max: MAX_DRONES
            }
        );
        assert!(check_against(0, Layout::Sequential, &roomy()).is_err());
        assert!(check_against(10_000, Layout::Parallel, &roomy()).is_ok());
    }

    #[test]
    fn each_limit_is_named_when_exceeded() {
        let tight = Limits {
            mem_available: Some(1 << 30),
            nofile_hard: Some(1024),
            max_map_count: Some(65_530),
            ..roomy()
        };
        let e = check_against(2000, Layout::Processes, &tight).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("RLIMIT_NOFILE"), "{text}");
        assert!(text.contains("MemAvailable"), "{text}");
        assert!(text.contains("ulimit -Hn"), "{text}");
        // 2000 × 12 + 64 descriptors.
        assert!(
            text.contains("needs 24064 descriptors, allowed 1024"),
            "{text}"
        );
        // Threads: 40,000 drone threads need 80,000+ maps.
        let e = check_against(40_000, Layout::Threads, &roomy()).unwrap_err();
        assert!(e.to_string().contains("vm.max_map_count"), "{e}");
        // The same swarm fits in one process.
        assert!(check_against(40_000, Layout::Parallel, &roomy()).is_ok());
    }
}
