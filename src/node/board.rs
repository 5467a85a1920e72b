//! The shares a drone has received from its graph neighbours, selected by tick stamp.
//!
//! A drone at tick k uses its neighbours' shares of tick w = k − delay (DESIGN.md §2).
//! Shares may arrive early (a faster neighbour has already published tick k), so the
//! board never uses "the latest" share: it folds every share stamped ≤ w into the held
//! value and leaves later ones pending. The lockstep protocol guarantees that every
//! share stamped ≤ k − 1 has been published before frame k arrives, so the selection
//! is the same in every layout. A missing share follows the `stale_neighbour` policy.

use crate::config::StalePolicy;
use crate::msg::Share;

/// Shares of one neighbour.
#[derive(Debug, Clone, Default)]
struct Slot {
    /// Newest share stamped ≤ the last wanted tick.
    held: Option<Share>,
    /// Shares stamped after the last wanted tick, in arrival order.
    pending: Vec<Share>,
}

/// What the board has for one neighbour at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Selected {
    /// The share of exactly the wanted tick.
    Fresh(Share),
    /// An older share kept by the `hold` policy; the age is in ticks.
    Held(Share, u64),
    /// Nothing usable: the neighbour is dropped from N_i at this tick.
    Missing,
}

/// Per-neighbour share buffers of one drone, in the order of its neighbour list.
#[derive(Debug, Clone)]
pub struct ShareBoard {
    ids: Vec<usize>,
    slots: Vec<Slot>,
    policy: StalePolicy,
    max_age: u64,
}

impl ShareBoard {
    /// A board for neighbours `ids` (sorted by id).
    pub fn new(ids: Vec<usize>, policy: StalePolicy, max_age: u64) -> Self {
        let slots = vec![Slot::default(); ids.len()];
        Self {
            ids,
            slots,
            policy,
            max_age,
        }
    }

    /// Accept a share; shares from drones that are not neighbours are ignored (a
    /// transport delivers only neighbours' shares, this is defence in depth).
    pub fn insert(&mut self, share: Share) {
        if let Ok(n) = self.ids.binary_search(&(share.drone as usize)) {
            self.slots[n].pending.push(share);
        }
    }

    /// The share of neighbour index `n` to use for wanted tick `wanted`.
    pub fn select(&mut self, n: usize, wanted: u64) -> Selected {
        let slot = &mut self.slots[n];
        let mut k = 0;
        while k < slot.pending.len() {
            if slot.pending[k].tick <= wanted {
                let s = slot.pending.swap_remove(k);
                if slot.held.is_none_or(|h| h.tick < s.tick) {
                    slot.held = Some(s);
                }
            } else {
                k += 1;
            }
        }
        match slot.held {
            Some(s) if s.tick == wanted => Selected::Fresh(s),
            Some(s) if self.policy == StalePolicy::Hold && wanted - s.tick <= self.max_age => {
                Selected::Held(s, wanted - s.tick)
            }
            _ => Selected::Missing,
        }
    }

    /// Neighbour ids, sorted.
    pub fn ids(&self) -> &[usize] {
        &self.ids
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn share(drone: u32, tick: u64) -> Share {
        Share {
            tick,
            drone,
            ..Share::default()
        }
    }

    #[test]
    fn selects_by_tick_not_by_arrival() {
        let mut b = ShareBoard::new(vec![1, 4], StalePolicy::Hold, 3);
        // Neighbour 1 is fast: its tick-6 share arrives before tick 5 is wanted.
        b.insert(share(1, 6));
        b.insert(share(1, 5));
        assert_eq!(b.select(0, 5), Selected::Fresh(share(1, 5)));
        assert_eq!(b.select(0, 6), Selected::Fresh(share(1, 6)));
        assert_eq!(b.select(1, 5), Selected::Missing);
    }

    #[test]
    fn hold_keeps_the_last_share_up_to_max_age() {
        let mut b = ShareBoard::new(vec![2], StalePolicy::Hold, 3);
        b.insert(share(2, 10));
        assert_eq!(b.select(0, 10), Selected::Fresh(share(2, 10)));
        assert_eq!(b.select(0, 13), Selected::Held(share(2, 10), 3));
        assert_eq!(b.select(0, 14), Selected::Missing);
    }

    #[test]
    fn drop_policy_drops_at_once() {
        let mut b = ShareBoard::new(vec![2], StalePolicy::Drop, 3);
        b.insert(share(2, 10));
        assert_eq!(b.select(0, 11), Selected::Missing);
    }

    #[test]
    fn strangers_are_ignored() {
        let mut b = ShareBoard::new(vec![2], StalePolicy::Hold, 3);
        b.insert(share(7, 1));
        assert_eq!(b.select(0, 1), Selected::Missing);
    }
}
