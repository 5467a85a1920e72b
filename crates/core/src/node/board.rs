//! The shares a drone has received from its graph neighbours, selected by tick stamp.
//!
//! A drone at tick k uses each neighbour's share of tick w = k − delay, where the delay
//! is the base communication delay plus any scheduled extra delay on that link
//! (docs/design.md §2, §7). Shares may arrive early (a faster neighbour has already
//! published tick k), so the board never uses "the latest arrival": it keeps a short
//! history per neighbour and picks the newest share stamped ≤ w. The lockstep protocol
//! guarantees that every share stamped ≤ k − 1 has been published before frame k
//! arrives, so the selection is the same in every layout. A missing share follows the
//! `stale_neighbour` policy.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::msg::{MAX_DELAY_TICKS, Share};

/// What a drone does with a neighbour whose share of the wanted tick is missing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StalePolicy {
    /// Keep using the last share received, up to `max_age_ticks` old; then drop it.
    Hold,
    /// Drop the neighbour from N_i at once.
    Drop,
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

/// Per-neighbour share histories of one drone, in the order of its neighbour list.
#[derive(Debug, Clone)]
pub struct ShareBoard {
    ids: Vec<usize>,
    /// Shares of each neighbour sorted by tick: every share newer than k − `horizon`,
    /// plus the newest older one (the `hold` fallback).
    history: Vec<VecDeque<Share>>,
    policy: StalePolicy,
    max_age: u64,
    /// The longest delay, in ticks, any selection of this drone can ask for (base
    /// delay plus the largest scheduled extra delay): older shares can never be
    /// selected, so keeping them would only cost memory and cache misses.
    horizon: u64,
}

impl ShareBoard {
    /// A board for neighbours `ids` (sorted by id) whose selections never reach back
    /// more than `horizon` ticks (at most [`MAX_DELAY_TICKS`]).
    pub fn new(ids: Vec<usize>, policy: StalePolicy, max_age: u64, horizon: u64) -> Self {
        let horizon = horizon.min(MAX_DELAY_TICKS as u64);
        let history = vec![VecDeque::with_capacity(horizon as usize + 3); ids.len()];
        Self {
            ids,
            history,
            policy,
            max_age,
            horizon,
        }
    }

    /// Index of neighbour `id` in the neighbour list.
    pub fn index(&self, id: usize) -> Option<usize> {
        self.ids.binary_search(&id).ok()
    }

    /// Accept a share; shares from drones that are not neighbours are ignored (a
    /// transport delivers only neighbours' shares: this is defence in depth).
    pub fn insert(&mut self, share: Share) {
        let Some(n) = self.index(share.drone as usize) else {
            return;
        };
        let h = &mut self.history[n];
        // Shares almost always arrive in tick order: a newer share goes at the back.
        if h.back().is_none_or(|b| b.tick < share.tick) {
            h.push_back(share);
            return;
        }
        // Otherwise keep the deque sorted.
        let at = h
            .iter()
            .rposition(|s| s.tick <= share.tick)
            .map_or(0, |p| p + 1);
        if at > 0 && h[at - 1].tick == share.tick {
            h[at - 1] = share;
        } else {
            h.insert(at, share);
        }
    }

    /// The share of neighbour index `n` to use for wanted tick `wanted`, at current
    /// tick `now` (≥ wanted; `now − wanted` never exceeds the board's horizon).
    pub fn select(&mut self, n: usize, wanted: u64, now: u64) -> Selected {
        let h = &mut self.history[n];
        // Forget what no future tick can want, but keep the newest old share.
        let horizon = now.saturating_sub(self.horizon);
        while h.len() >= 2 && h[1].tick <= horizon {
            h.pop_front();
        }
        match h.iter().rev().find(|s| s.tick <= wanted) {
            Some(s) if s.tick == wanted => Selected::Fresh(*s),
            Some(s) if self.policy == StalePolicy::Hold && wanted - s.tick <= self.max_age => {
                Selected::Held(*s, wanted - s.tick)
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
        let mut b = ShareBoard::new(vec![1, 4], StalePolicy::Hold, 3, MAX_DELAY_TICKS as u64);
        // Neighbour 1 is fast: its tick-6 share arrives before tick 5 is wanted.
        b.insert(share(1, 6));
        b.insert(share(1, 5));
        assert_eq!(b.select(0, 5, 6), Selected::Fresh(share(1, 5)));
        assert_eq!(b.select(0, 6, 7), Selected::Fresh(share(1, 6)));
        assert_eq!(b.select(1, 5, 6), Selected::Missing);
    }

    #[test]
    fn hold_keeps_the_last_share_up_to_max_age() {
        let mut b = ShareBoard::new(vec![2], StalePolicy::Hold, 3, MAX_DELAY_TICKS as u64);
        b.insert(share(2, 10));
        assert_eq!(b.select(0, 10, 11), Selected::Fresh(share(2, 10)));
        assert_eq!(b.select(0, 13, 14), Selected::Held(share(2, 10), 3));
        assert_eq!(b.select(0, 14, 15), Selected::Missing);
    }

    #[test]
    fn hold_survives_pruning_of_old_history() {
        let mut b = ShareBoard::new(vec![2], StalePolicy::Hold, 1000, MAX_DELAY_TICKS as u64);
        for t in 0..100 {
            b.insert(share(2, t));
        }
        let now = 100 + 2 * MAX_DELAY_TICKS as u64;
        assert_eq!(
            b.select(0, now - 1, now),
            Selected::Held(share(2, 99), now - 100)
        );
    }

    #[test]
    fn a_delay_that_starts_reaches_back_in_history() {
        let mut b = ShareBoard::new(vec![2], StalePolicy::Drop, 0, MAX_DELAY_TICKS as u64);
        for t in 0..=20 {
            b.insert(share(2, t));
            assert_eq!(b.select(0, t, t + 1), Selected::Fresh(share(2, t)));
        }
        // An extra delay of 5 ticks begins: tick 16 is wanted again, and still there.
        assert_eq!(b.select(0, 16, 22), Selected::Fresh(share(2, 16)));
    }

    #[test]
    fn drop_policy_drops_at_once() {
        let mut b = ShareBoard::new(vec![2], StalePolicy::Drop, 3, MAX_DELAY_TICKS as u64);
        b.insert(share(2, 10));
        assert_eq!(b.select(0, 11, 12), Selected::Missing);
    }

    #[test]
    fn strangers_are_ignored() {
        let mut b = ShareBoard::new(vec![2], StalePolicy::Hold, 3, MAX_DELAY_TICKS as u64);
        b.insert(share(7, 1));
        assert_eq!(b.select(0, 1, 2), Selected::Missing);
    }
}
