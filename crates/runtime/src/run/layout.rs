//! The in-process layouts (docs/design.md §1): the drone nodes they step, the link
//! each uses, and the worker pool of the parallel layout.

use std::path::Path;
use std::sync::Arc;

use std::time::Duration;

use swarmshow_core::node::DroneNode;
use swarmshow_core::planning::Plan;
use swarmshow_transport::local::ThreadedSwarm;
use swarmshow_transport::sequential::SequentialLink;
use swarmshow_transport::{Layout, PlantLink};

use super::{RunError, io_err};
use crate::config::ValidScenario;
use crate::show::fly::ShowFlight;

/// Smallest swarm the parallel layout hands to its worker pool: below it, waking the
/// workers several times a tick costs more than the drones' work (measured: 64 drones
/// took 330 µs a tick on the pool, 124 µs in id order), so smaller swarms are stepped
/// in id order on the plant's thread — the same bits either way.
pub const PARALLEL_MIN_DRONES: usize = 128;

/// A pool of one worker thread per core: the parallel layout's, and the threads the
/// callers of the core's show design and check hand it ([`Workers::Pool`](swarmshow_core::workers::Workers::Pool)).
pub fn worker_pool() -> Result<Arc<rayon::ThreadPool>, RunError> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|k| format!("swarmshow-worker-{k}"))
        .build()
        .map(Arc::new)
        .map_err(|e| RunError::Io {
            path: "worker threads".into(),
            reason: std::io::Error::other(e),
        })
}

/// Drone `i` of a show tracks its own designed trajectory and colour.
pub fn with_show(node: DroneNode, show: Option<&Arc<ShowFlight>>, i: usize) -> DroneNode {
    match show {
        Some(s) => {
            let node = node.with_reference(swarmshow_core::node::drone::Reference::Show {
                track: Arc::new(s.tracks[i].clone()),
                colour: Arc::new(s.colours[i].clone()),
            });
            if s.is_spare(i) {
                node.as_spare(s.clone())
            } else {
                node
            }
        }
        None => node,
    }
}

/// Every drone node of `scenario`, in id order, flying `plan` (or its show).
pub(super) fn drone_nodes(
    scenario: &ValidScenario,
    plan: &Arc<Plan>,
    show: Option<&Arc<ShowFlight>>,
) -> Vec<DroneNode> {
    let swarm = scenario.params();
    (0..scenario.n())
        .map(|i| {
            let node = DroneNode::new(&swarm, plan.clone(), i);
            with_show(node, show, i)
        })
        .collect()
}

/// The link of an in-process layout over `nodes`; the parallel layout steps them on
/// `pool` when the flight made one (at least [`PARALLEL_MIN_DRONES`] drones).
pub(super) fn in_process_link(
    scenario: &ValidScenario,
    layout: Layout,
    nodes: Vec<DroneNode>,
    pool: Option<&Arc<rayon::ThreadPool>>,
) -> Result<Box<dyn PlantLink>, RunError> {
    let link: Box<dyn PlantLink> = match layout {
        Layout::Sequential => Box::new(SequentialLink::new(nodes)),
        Layout::Parallel => match pool {
            Some(pool) => Box::new(SequentialLink::parallel(nodes, pool.clone())),
            None => Box::new(SequentialLink::new(nodes)),
        },
        Layout::Threads => {
            let timeout = Duration::from_millis(scenario.simulation.answer_timeout_ms);
            Box::new(
                ThreadedSwarm::spawn(nodes, timeout).map_err(io_err(Path::new("drone threads")))?,
            )
        }
        Layout::Processes => {
            return Err(RunError::Unsupported(
                "the processes layout is started by `swarmshow launch`".into(),
            ));
        }
    };
    Ok(link)
}
