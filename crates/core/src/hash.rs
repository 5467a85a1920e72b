//! The streaming state hash (docs/design.md §5): every tick's states and commands, in
//! drone-id order, as `f64::to_bits`, folded into one 64-bit value.
//!
//! The mixing step is FxHash's (rotate, xor, multiply), finished with SplitMix64's
//! avalanche. It is not cryptographic; it detects any bit that differs between runs.

use crate::msg::{Command, StateVector};

const K: u64 = 0x517c_c1b7_2722_0a95;

/// Streaming hash over a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateHash {
    h: u64,
}

impl Default for StateHash {
    fn default() -> Self {
        Self::new()
    }
}

impl StateHash {
    /// The hash of an empty run.
    pub fn new() -> Self {
        Self {
            h: 0xcbf2_9ce4_8422_2325,
        }
    }

    fn word(&mut self, w: u64) {
        self.h = (self.h.rotate_left(5) ^ w).wrapping_mul(K);
    }

    fn floats(&mut self, xs: &[f64]) {
        for x in xs {
            self.word(x.to_bits());
        }
    }

    /// Fold in one tick: its number, then each drone's liveness, state and command.
    pub fn tick(&mut self, tick: u64, alive: &[bool], states: &[StateVector], cmds: &[Command]) {
        self.word(tick);
        for ((a, s), c) in alive.iter().zip(states).zip(cmds) {
            self.word(u64::from(*a));
            self.floats(s);
            self.word(c.thrust.to_bits());
            self.floats(&c.moments);
            self.floats(&c.accel);
        }
    }

    /// The hash so far.
    pub fn value(&self) -> u64 {
        let mut z = self.h;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// The hash as the 16-digit hex string used in summaries.
    pub fn hex(value: u64) -> String {
        format!("{value:016x}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn any_bit_changes_the_hash() {
        let states = vec![[1.0; 12], [2.0; 12]];
        let cmds = vec![Command::default(); 2];
        let mut a = StateHash::new();
        a.tick(0, &[true, true], &states, &cmds);
        let mut other = states.clone();
        other[1][7] = f64::from_bits(2.0f64.to_bits() ^ 1);
        let mut b = StateHash::new();
        b.tick(0, &[true, true], &other, &cmds);
        assert_ne!(a.value(), b.value());
        let mut c = StateHash::new();
        c.tick(0, &[true, false], &states, &cmds);
        assert_ne!(a.value(), c.value());
        let mut d = StateHash::new();
        d.tick(0, &[true, true], &states, &cmds);
        assert_eq!(a.value(), d.value());
    }
}
