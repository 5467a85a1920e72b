//! Keyed, order-independent randomness (docs/design.md §5).
//!
//! Every random value is a pure function of `(seed, purpose, drone, tick)`: the
//! ChaCha8 stream is selected by `(purpose, drone)` and the word position by `tick`,
//! so no evaluation order, thread or process layout can change a draw. ChaCha8 is
//! portable and specified, unlike `std`'s hashers or a thread RNG.

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

/// What a random draw is for; each purpose owns its own ChaCha stream family.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Purpose {
    /// Ornstein–Uhlenbeck wind gusts, three normals per drone per tick.
    WindGust = 1,
    /// The per-drone phase of the sinusoidal attitude disturbance.
    DisturbancePhase = 2,
    /// Packet loss on a link; `drone` is the link id.
    PacketLoss = 3,
    /// Sensor noise, six normals per drone per tick.
    SensorNoise = 4,
    /// Q-learning exploration; `drone` is the episode, `tick` the step.
    Exploration = 5,
    /// Generated formations and scenario randomisation.
    Scenario = 6,
    /// The field-common GNSS error ([`crate::sensors::gnss::GnssCommon`]): nine normals
    /// per epoch (three axes for each of the three modes); `drone` is 0.
    GnssCommon = 7,
    /// A receiver's own Gauss–Markov GNSS error ([`crate::sensors::gnss::GnssReceiver`]):
    /// nine normals per drone per epoch (three axes for each mode).
    GnssDrone = 8,
    /// A receiver's white position and velocity noise: six normals per drone per epoch.
    GnssNoise = 9,
    /// IMU white noise and bias innovations ([`crate::sensors::imu::Imu`]): twelve
    /// normals per drone per sample.
    Imu = 10,
    /// The IMU's turn-on biases: six normals per drone, drawn once at tick 0.
    ImuTurnOn = 11,
    /// The heading delivered with a GNSS solution: one normal per drone per epoch.
    Heading = 12,
    /// Random correction outages: a uniform (does one start?) and an exponential (how
    /// long) per drone per epoch; `drone` = [`BASE_STATION`] for the base station.
    RtkOutage = 13,
    /// A turbulence field's Fourier modes ([`crate::dynamics::turbulence`]): four
    /// uniforms per mode, drawn once; `drone` is the field, `tick` the mode.
    Turbulence = 14,
}

/// The `drone` key of draws that belong to the base station, not to a drone.
pub const BASE_STATION: u32 = u32::MAX;

/// Words reserved for one tick in a stream: enough for 16 normals (Box–Muller uses two
/// 64-bit draws per pair) with room to spare.
const WORDS_PER_TICK: u128 = 64;

/// A short deterministic stream of draws for one key.
#[derive(Debug, Clone)]
pub struct KeyedRng {
    inner: ChaCha8Rng,
}

impl KeyedRng {
    /// The stream for `(seed, purpose, drone, tick)`.
    pub fn new(seed: u64, purpose: Purpose, drone: u32, tick: u64) -> Self {
        let mut inner = ChaCha8Rng::seed_from_u64(seed);
        inner.set_stream(((purpose as u64) << 32) | u64::from(drone));
        inner.set_word_pos(u128::from(tick) * WORDS_PER_TICK);
        Self { inner }
    }

    /// A uniform draw in `[0, 1)` with 53 bits of precision.
    pub fn uniform(&mut self) -> f64 {
        (self.inner.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal draw (Box–Muller; the second value of the pair is discarded so
    /// the number of words consumed per draw is fixed).
    pub fn normal(&mut self) -> f64 {
        // 1 - u lies in (0, 1], so the logarithm is finite.
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// A uniform integer in `0..n` (`n > 0`), by rejection so it is unbiased.
    pub fn below(&mut self, n: u64) -> u64 {
        debug_assert!(n > 0);
        let zone = u64::MAX - (u64::MAX % n);
        loop {
            let x = self.inner.next_u64();
            if x < zone {
                return x % n;
            }
        }
    }
}

/// splitmix64: a tiny seeded sequence for tests and fixtures (random clouds, fault
/// times to replay), not for simulation randomness, which is keyed ([`KeyedRng`]).
#[derive(Debug, Clone)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform draw in `[0, 1)` with 53 bits of precision.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// One uniform draw in `[0, 1)` for a key.
pub fn uniform(seed: u64, purpose: Purpose, drone: u32, tick: u64) -> f64 {
    KeyedRng::new(seed, purpose, drone, tick).uniform()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_depend_only_on_the_key() {
        let a = uniform(7, Purpose::WindGust, 3, 1000);
        // Interleave unrelated draws: the keyed value must not move.
        let _ = uniform(7, Purpose::WindGust, 2, 1000);
        let _ = uniform(7, Purpose::PacketLoss, 3, 999);
        assert_eq!(
            a.to_bits(),
            uniform(7, Purpose::WindGust, 3, 1000).to_bits()
        );
    }

    #[test]
    fn splitmix64_is_the_reference_sequence() {
        // The published splitmix64 outputs for seed 0.
        let mut r = SplitMix64(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        let u = SplitMix64(0).uniform();
        assert!((0.0..1.0).contains(&u));
    }

    #[test]
    fn different_keys_give_different_draws() {
        let base = uniform(7, Purpose::WindGust, 3, 1000);
        assert_ne!(base, uniform(8, Purpose::WindGust, 3, 1000));
        assert_ne!(base, uniform(7, Purpose::SensorNoise, 3, 1000));
        assert_ne!(base, uniform(7, Purpose::WindGust, 4, 1000));
        assert_ne!(base, uniform(7, Purpose::WindGust, 3, 1001));
    }

    #[test]
    fn normals_have_unit_variance() {
        let n = 20_000;
        let xs: Vec<f64> = (0..n)
            .map(|t| KeyedRng::new(1, Purpose::SensorNoise, 0, t).normal())
            .collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "variance {var}");
    }

    #[test]
    fn below_stays_in_range() {
        let mut r = KeyedRng::new(3, Purpose::Exploration, 0, 0);
        for _ in 0..1000 {
            assert!(r.below(26) < 26);
        }
    }
}
