//! The sequential layout: every drone node stepped inline by the plant, in drone-id
//! order. It is the reference the other layouts are compared against.

use crate::msg::{Command, SensorFrame, Share};
use crate::node::DroneNode;
use crate::transport::{PlantLink, TransportError};

/// All drone nodes of a run, stepped in the plant's thread.
#[derive(Debug)]
pub struct SequentialLink {
    nodes: Vec<DroneNode>,
    /// Shares published in the previous tick, not yet delivered.
    outbox: Vec<Share>,
    commands: Vec<Option<Command>>,
    /// Nodes that crashed or froze: never stepped again.
    silent: Vec<bool>,
}

impl SequentialLink {
    /// A link over `nodes` (index = drone id).
    pub fn new(nodes: Vec<DroneNode>) -> Self {
        let n = nodes.len();
        Self {
            nodes,
            outbox: Vec::new(),
            commands: vec![None; n],
            silent: vec![false; n],
        }
    }
}

impl PlantLink for SequentialLink {
    fn send_frames(&mut self, frames: &[SensorFrame]) -> Result<(), TransportError> {
        // Deliver last tick's shares to the neighbours of their senders only.
        for node in &mut self.nodes {
            for s in &self.outbox {
                if node
                    .neighbour_ids()
                    .binary_search(&(s.drone as usize))
                    .is_ok()
                {
                    node.receive(*s);
                }
            }
        }
        self.outbox.clear();
        for frame in frames {
            let i = frame.drone as usize;
            // A crashed or frozen drone simply stops answering, as in the other layouts.
            if self.silent[i] || self.nodes[i].own_fault(frame.tick).is_some() {
                self.silent[i] = true;
                continue;
            }
            let (share, command) = self.nodes[frame.drone as usize].step(frame);
            self.outbox.push(share);
            self.commands[frame.drone as usize] = Some(command);
        }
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
