//! The in-process inline layouts: every drone node stepped by the plant's own call,
//! either in drone-id order on the plant's thread (`sequential`, the reference the other
//! layouts are compared against) or on a fixed pool of worker threads, one per core
//! (`parallel`, for big swarms).
//!
//! Both deliver a tick's shares the same way: each drone publishes into its own slot of
//! an outbox indexed by drone id, and at the next tick each node reads the slots of its
//! graph neighbours, in id order. That is O(edges) per tick, and it makes every node's
//! step a function of its own state, its frame and the previous tick's outbox only, so
//! the pool may step the nodes in any order on any thread and still produce the same
//! bits as the sequential loop.

use std::sync::Arc;

use rayon::prelude::*;

use crate::{DroneTick, PlantLink, TransportError, drone_tick};
use swarmshow_core::msg::{Command, SensorFrame, Share};
use swarmshow_core::node::DroneNode;

/// Nodes handed to one worker task at least: below this the pool's hand-off costs more
/// than the nodes' work.
const MIN_NODES_PER_TASK: usize = 16;

/// All drone nodes of a run, stepped by the plant's call.
#[derive(Debug)]
pub struct SequentialLink {
    nodes: Vec<DroneNode>,
    /// The share each drone published in the previous tick, by drone id.
    outbox: Vec<Option<Share>>,
    /// This tick's shares, being written (swapped with `outbox` after the tick).
    next: Vec<Option<Share>>,
    commands: Vec<Option<Command>>,
    /// Nodes that crashed or froze: never stepped again.
    silent: Vec<bool>,
    /// Index into the tick's frames of each drone's frame (`u32::MAX`: none).
    frame_of: Vec<u32>,
    /// The worker pool of the parallel layout; `None` steps in drone-id order.
    pool: Option<Arc<rayon::ThreadPool>>,
}

impl SequentialLink {
    /// A link over `nodes` (index = drone id), stepped in drone-id order.
    pub fn new(nodes: Vec<DroneNode>) -> Self {
        let n = nodes.len();
        Self {
            nodes,
            outbox: vec![None; n],
            next: vec![None; n],
            commands: vec![None; n],
            silent: vec![false; n],
            frame_of: vec![u32::MAX; n],
            pool: None,
        }
    }

    /// A link over `nodes` stepped on `pool`'s worker threads.
    pub fn parallel(nodes: Vec<DroneNode>, pool: Arc<rayon::ThreadPool>) -> Self {
        Self {
            pool: Some(pool),
            ..Self::new(nodes)
        }
    }
}

/// One drone's tick: [`drone_tick`] with the neighbours' shares of the previous tick
/// (a drone that has crashed or frozen stays silent, as in the other layouts).
fn step_node(
    node: &mut DroneNode,
    frame: Option<&SensorFrame>,
    outbox: &[Option<Share>],
    silent: &mut bool,
    share: &mut Option<Share>,
    command: &mut Option<Command>,
) {
    *share = None;
    let (Some(frame), false) = (frame, *silent) else {
        return;
    };
    // The shares go in first (indexing by id keeps this allocation-free); a drone that
    // crashes or freezes now never steps again, so they change nothing for it.
    for k in 0..node.neighbour_ids().len() {
        if let Some(s) = outbox[node.neighbour_ids()[k]] {
            node.receive(s);
        }
    }
    match drone_tick(node, frame, std::iter::empty()) {
        DroneTick::Answer(s, c) => {
            *share = Some(s);
            *command = Some(c);
        }
        DroneTick::Crash | DroneTick::Freeze => *silent = true,
    }
}

impl PlantLink for SequentialLink {
    fn send_frames(&mut self, frames: &[SensorFrame]) -> Result<(), TransportError> {
        let Self {
            nodes,
            outbox,
            next,
            commands,
            silent,
            frame_of,
            pool,
        } = self;
        frame_of.fill(u32::MAX);
        for (k, f) in frames.iter().enumerate() {
            if let Some(slot) = frame_of.get_mut(f.drone as usize) {
                *slot = k as u32;
            }
        }
        let frame_of = &*frame_of;
        let frame = |i: usize| frames.get(frame_of[i] as usize);
        let outbox_ref = &*outbox;
        match pool {
            None => {
                let work = nodes
                    .iter_mut()
                    .zip(silent.iter_mut())
                    .zip(next.iter_mut().zip(commands.iter_mut()))
                    .enumerate();
                for (i, ((node, silent), (share, command))) in work {
                    step_node(node, frame(i), outbox_ref, silent, share, command);
                }
            }
            Some(pool) => pool.install(|| {
                nodes
                    .par_iter_mut()
                    .zip(silent.par_iter_mut())
                    .zip(next.par_iter_mut().zip(commands.par_iter_mut()))
                    .enumerate()
                    .with_min_len(MIN_NODES_PER_TASK)
                    .for_each(|(i, ((node, silent), (share, command)))| {
                        step_node(node, frame(i), outbox_ref, silent, share, command);
                    });
            }),
        }
        std::mem::swap(outbox, next);
        Ok(())
    }

    fn collect(
        &mut self,
        tick: u64,
        alive: &[bool],
        commands: &mut [Command],
    ) -> Result<Vec<usize>, TransportError> {
        let mut lost = Vec::new();
        for (i, slot) in self.commands.iter_mut().enumerate() {
            match slot.take() {
                Some(c) if c.tick == tick => commands[i] = c,
                _ if alive[i] => lost.push(i),
                _ => {}
            }
        }
        Ok(lost)
    }

    fn finish(&mut self, _tick: u64, _alive: &[bool]) -> Result<(), TransportError> {
        Ok(())
    }
}
