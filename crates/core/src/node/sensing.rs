//! The plant's navigation sensors (docs/sensors.md §6): each tick every live drone's
//! IMU measures the period that just ended; every GNSS epoch its receiver measures the
//! truth, and the solution is delivered a latency later. Only with
//! `navigation.mode` other than `truth`; otherwise the plant has none of this.
//!
//! - **IMU** at tick k: the mean acceleration of the period [k − 1, k],
//!   (V_k − V_{k−1}) / dt, as a delta-velocity IMU reports it, and the body rates at
//!   k from Θ and Θ̇ (`sensors::imu`).
//! - **GNSS** every `epoch_ticks` (the GNSS period must be a whole number of control
//!   periods): the field-common error steps, then each live drone's receiver measures
//!   P_k and V_k (`sensors::gnss`); the solution is valid at k·dt and delivered at tick
//!   k + round(latency / dt), with a heading ψ + N(0, σ_ψ²) (`Purpose::Heading`).
//! - **Corrections** reach drone i at epoch e unless an `rtk_loss` fault covers it or a
//!   random outage (`navigation.outages`) is under way: at each epoch without one, an
//!   outage starts with probability rate·Δt and lasts an exponential time of the
//!   configured mean (`Purpose::RtkOutage`, keyed by drone, or by
//!   `rng::BASE_STATION` for the base station's).
//!
//! Every draw is keyed by (seed, purpose, drone, epoch or tick), so the sensing is the
//! same whatever the layout; it costs O(N) per tick.

use std::collections::VecDeque;

use crate::Vec3;
use crate::dynamics::quadrotor::BodyState;
use crate::faults::FaultSchedule;
use crate::msg::{NavSample, nav_mode};
use crate::navigation::config::NavigationConfig;
use crate::rng::{BASE_STATION, KeyedRng, Purpose};
use crate::sensors::imu::{attitude_from_euler, body_rates};
use crate::sensors::{GnssCommon, GnssFix, GnssMode, GnssReceiver, Imu, ImuTruth};

/// A solution on its way to the flight controller.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending {
    deliver_tick: u64,
    fix: GnssFix,
    heading: f64,
}

/// One drone's sensors.
#[derive(Debug, Clone, PartialEq)]
struct DroneSensors {
    receiver: GnssReceiver,
    imu: Imu,
    prev_v: Vec3,
    pending: VecDeque<Pending>,
    /// Epoch before which this drone's correction link is down (random outages).
    outage_until: u64,
}

/// The sensors of every drone, and this tick's samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensing {
    seed: u64,
    dt: f64,
    epoch_ticks: u64,
    latency_ticks: u64,
    heading_sigma: f64,
    /// Probability that a base-station outage, or one drone's, starts at an epoch.
    p_base: f64,
    p_drone: f64,
    mean_outage_epochs: f64,
    base_outage_until: u64,
    common: GnssCommon,
    drones: Vec<DroneSensors>,
    samples: Vec<NavSample>,
    fix_now: Vec<bool>,
}

impl Sensing {
    /// The sensors of `n` drones at rest, for `config` (validated with `dt`).
    pub fn new(config: &NavigationConfig, seed: u64, dt: f64, n: usize) -> Self {
        let best = config.mode.best_gnss().unwrap_or(GnssMode::RtkFixed);
        let epoch_ticks = config.epoch_ticks(dt).unwrap_or(1);
        let period_h = epoch_ticks as f64 * dt / 3600.0;
        let drones = (0..n)
            .map(|i| DroneSensors {
                receiver: GnssReceiver::new(&config.gnss, seed, i as u32, best).capped(best),
                imu: Imu::new(&config.imu, seed, i as u32),
                prev_v: Vec3::zeros(),
                pending: VecDeque::new(),
                outage_until: 0,
            })
            .collect();
        Self {
            seed,
            dt,
            epoch_ticks,
            latency_ticks: config.latency_ticks(dt),
            heading_sigma: config.heading_sigma_rad,
            // A Poisson arrival within one epoch: 1 − e^(−rate Δt).
            p_base: -(-config.outages.base_per_hour * period_h).exp_m1(),
            p_drone: -(-config.outages.drone_per_hour * period_h).exp_m1(),
            mean_outage_epochs: config.outages.mean_duration_s / (epoch_ticks as f64 * dt),
            base_outage_until: 0,
            common: GnssCommon::new(&config.gnss, seed),
            drones,
            samples: vec![
                NavSample {
                    gnss_mode: u32::from(nav_mode::NO_FIX),
                    ..NavSample::default()
                };
                n
            ],
            fix_now: vec![false; n],
        }
    }

    /// Drone `i`'s sample of the tick last sensed, and whether it carries a GNSS
    /// solution delivered at that tick.
    pub fn sample(&self, i: usize) -> (&NavSample, bool) {
        (&self.samples[i], self.fix_now[i])
    }

    /// An outage starting at `epoch` under key `who`: its end (exclusive), or `None`.
    fn outage(&self, who: u32, epoch: u64, p: f64) -> Option<u64> {
        let mut r = KeyedRng::new(self.seed, Purpose::RtkOutage, who, epoch);
        if r.uniform() >= p {
            return None;
        }
        let u = r.uniform();
        let epochs = (-self.mean_outage_epochs * (-u).ln_1p()).ceil().max(1.0);
        Some(epoch.saturating_add(epochs as u64))
    }

    /// Sense tick `tick`: `bodies` are the true states at it, `alive` who answers.
    pub fn sense(
        &mut self,
        tick: u64,
        bodies: &[BodyState],
        alive: &[bool],
        faults: &FaultSchedule,
    ) {
        let dt = self.dt;
        let epoch = tick
            .is_multiple_of(self.epoch_ticks)
            .then_some(tick / self.epoch_ticks);
        if let Some(e) = epoch {
            if e > 0 {
                self.common.step();
            }
            if self.p_base > 0.0
                && e >= self.base_outage_until
                && let Some(end) = self.outage(BASE_STATION, e, self.p_base)
            {
                self.base_outage_until = end;
            }
        }
        for i in 0..bodies.len() {
            self.fix_now[i] = false;
            if !alive[i] {
                continue;
            }
            let b = &bodies[i];
            let accel = if tick == 0 {
                Vec3::zeros()
            } else {
                (b.v - self.drones[i].prev_v) / dt
            };
            self.drones[i].prev_v = b.v;
            let truth = ImuTruth {
                accel_world_mps2: accel,
                attitude: attitude_from_euler(b.theta),
                omega_body_radps: body_rates(b.theta, b.omega),
            };
            let imu = self.drones[i].imu.step(tick, dt, &truth);
            let s = &mut self.samples[i];
            s.specific_force = imu.specific_force_mps2.into();
            s.angular_velocity = imu.angular_velocity_radps.into();

            if let Some(e) = epoch {
                if self.p_drone > 0.0
                    && e >= self.drones[i].outage_until
                    && let Some(end) = self.outage(i as u32, e, self.p_drone)
                {
                    self.drones[i].outage_until = end;
                }
                let corrections = !faults.rtk_lost(i, tick)
                    && e >= self.base_outage_until
                    && e >= self.drones[i].outage_until;
                let d = &mut self.drones[i];
                let mut fix = d.receiver.step(&self.common, corrections, b.p, b.v);
                fix.t_valid_s = tick as f64 * dt;
                let mut r = KeyedRng::new(self.seed, Purpose::Heading, i as u32, e);
                let heading = b.theta.z + self.heading_sigma * r.normal();
                d.pending.push_back(Pending {
                    deliver_tick: tick + self.latency_ticks,
                    fix,
                    heading,
                });
            }
            let d = &mut self.drones[i];
            if d.pending.front().is_some_and(|p| p.deliver_tick <= tick)
                && let Some(p) = d.pending.pop_front()
            {
                let s = &mut self.samples[i];
                s.gnss_position = p.fix.position.into();
                s.gnss_velocity = p.fix.velocity.into();
                s.gnss_t_valid_s = p.fix.t_valid_s;
                s.heading_rad = p.heading;
                s.gnss_mode = u32::from(nav_mode::RTK_FIXED + p.fix.mode as u8);
                self.fix_now[i] = true;
            }
        }
    }
}
