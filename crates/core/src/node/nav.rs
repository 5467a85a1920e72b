//! A drone's navigation (docs/sensors.md §6): the state it flies on, estimated from its
//! frame's sensors by the attitude filter (`navigation::attitude`) and the
//! translational Kalman filter (`navigation`), run in the drone's own process.
//!
//! Each tick, with the IMU sample of the period that just ended:
//!
//! 1. the attitude filter steps with the gyro (and the heading, when a solution
//!    came); the tilt is corrected at each solution from the interval since the last:
//!    the mean specific force the IMU measured over it, rotated by R̂, against the
//!    a − g the two solutions' velocities imply over the same stretch of time (not
//!    the accelerometer's reading against itself rotated by R̂, which agrees with any
//!    R̂ and would hide every tilt error);
//! 2. the measured acceleration in the world frame, a = R̂ f̃ + g, propagates the
//!    translational filter over dt (from the second tick on);
//! 3. a GNSS solution delivered at this tick updates it: when its mode differs from
//!    the last one the error states restart from the new mode's prior, then the
//!    position (valid `t − t_valid` ago) and the velocity are fused.
//!
//! The state handed to the controllers is (p̂, v̂, Θ̂, Θ̇̂).

use std::collections::VecDeque;

use crate::Vec3;
use crate::dynamics::quadrotor::BodyState;
use crate::geometry::v3;
use crate::msg::{NavSample, SensorFrame, nav_mode};
use crate::navigation::attitude::AttitudeFilter;
use crate::navigation::config::NavigationConfig;
use crate::navigation::{AccelModel, ErrorModel, NavFilter};
use crate::sensors::{GnssConfig, GnssMode};

/// Standard deviation of the start velocity the filter assumes, m/s (a drone standing
/// on the ground, or hovering at its start).
const START_SIGMA_V: f64 = 0.05;

/// The estimators of one drone.
#[derive(Debug, Clone)]
pub struct Navigator {
    gnss: GnssConfig,
    gravity: Vec3,
    filter: NavFilter,
    attitude: AttitudeFilter,
    /// Running sum of the world specific force R̂ f̃ per tick, for the last
    /// [`SUM_TICKS`] ticks: (tick, Σ up to and including it).
    sf_sums: VecDeque<(u64, Vec3)>,
    sf_total: Vec3,
    /// How many ticks `sf_sums` keeps: a GNSS interval plus the latency, and two more.
    sum_ticks: usize,
    /// The last delivered GNSS velocity and the tick of its time of validity.
    last_gnss_v: Option<(Vec3, u64)>,
    /// Mode of the last delivered solution ([`nav_mode`]).
    mode: u8,
    stepped: bool,
}

fn errors(gnss: &GnssConfig, mode: GnssMode) -> ErrorModel {
    ErrorModel::from_gnss(gnss.errors(mode))
}

impl Navigator {
    /// The navigation of a drone starting at rest at `start` with attitude `theta`
    /// (what it knows of itself before the first solution: its start, to within the
    /// best mode's σ).
    pub fn new(config: &NavigationConfig, start: Vec3, theta: Vec3, gravity: f64, dt: f64) -> Self {
        let best = config.mode.best_gnss().unwrap_or(GnssMode::RtkFixed);
        let e = config.gnss.errors(best);
        let sigma_p =
            (e.sigma_common_h_m.powi(2) + e.sigma_drone_h_m.powi(2) + e.sigma_white_h_m.powi(2))
                .sqrt()
                .max(1e-3);
        Self {
            gnss: config.gnss,
            gravity: Vec3::new(0.0, 0.0, -gravity),
            filter: NavFilter::new(
                start,
                Vec3::zeros(),
                sigma_p,
                START_SIGMA_V,
                AccelModel::from_imu(&config.imu.accelerometer),
                errors(&config.gnss, best),
            ),
            attitude: AttitudeFilter::new(theta, config.attitude, gravity),
            sf_sums: VecDeque::new(),
            sf_total: Vec3::zeros(),
            sum_ticks: (config.epoch_ticks(dt).unwrap_or(1) + config.latency_ticks(dt) + 2)
                as usize,
            last_gnss_v: None,
            mode: nav_mode::NO_FIX,
            stepped: false,
        }
    }

    /// Estimate the state at `frame`'s tick (control period `dt`).
    pub fn step(&mut self, frame: &SensorFrame, dt: f64) -> BodyState {
        let s: &NavSample = &frame.nav;
        let fix = frame.flags & SensorFrame::FLAG_GNSS_FIX != 0;
        let f = v3(s.specific_force);
        let heading = fix.then_some(s.heading_rad);
        // The gyro and the heading every tick; the tilt from each GNSS interval below.
        self.attitude.step(
            v3(s.angular_velocity),
            Vec3::zeros(),
            Vec3::zeros(),
            heading,
            dt,
        );
        let sf_world = self.attitude.rotation() * f;
        self.sf_total += sf_world;
        self.sf_sums.push_back((frame.tick, self.sf_total));
        while self.sf_sums.len() > self.sum_ticks {
            self.sf_sums.pop_front();
        }
        if fix {
            self.tilt_from_gnss(s, dt);
        }
        let a = self.attitude.rotation() * f + self.gravity;
        if self.stepped {
            self.filter.predict(a, dt);
        }
        self.stepped = true;
        // A solution of a mode this drone does not know (a damaged frame) is not used.
        let mode = u8::try_from(s.gnss_mode)
            .ok()
            .filter(|&m| mode_of(m).is_some());
        if fix && let Some(mode) = mode {
            if mode != self.mode
                && let Some(m) = mode_of(mode)
            {
                self.filter.set_mode(errors(&self.gnss, m));
            }
            self.mode = mode;
            let t = frame.tick as f64 * dt;
            let lag = (t - s.gnss_t_valid_s).max(0.0);
            self.filter.update_position(v3(s.gnss_position), lag);
            // The velocity is fused as current (it was valid `lag` ago: at 1 m/s² and
            // 0.12 s, 0.12 m/s off; carrying it to now by the IMU's Δv since made RTK
            // float estimates worse here, for a reason not yet found: docs/sensors.md §6).
            self.filter.update_velocity(v3(s.gnss_velocity));
        }
        BodyState {
            p: self.filter.position(),
            v: self.filter.velocity(),
            theta: self.attitude.euler(),
            omega: self.attitude.euler_rates(),
        }
    }

    /// The tilt correction of a GNSS interval: the mean world specific force the IMU
    /// says over [t_prev, t_valid] against a − g from the two solutions' velocities.
    fn tilt_from_gnss(&mut self, s: &NavSample, dt: f64) {
        let v = v3(s.gnss_velocity);
        let k = (s.gnss_t_valid_s / dt).round() as u64;
        let previous = self.last_gnss_v.replace((v, k));
        let Some((v0, k0)) = previous else {
            return;
        };
        let sum_at = |tick: u64| {
            self.sf_sums
                .binary_search_by_key(&tick, |e| e.0)
                .ok()
                .map(|i| self.sf_sums[i].1)
        };
        if k <= k0 {
            return;
        }
        let (Some(c1), Some(c0)) = (sum_at(k), sum_at(k0)) else {
            return;
        };
        let span = (k - k0) as f64 * dt;
        let measured = (c1 - c0) / (k - k0) as f64;
        let reference = (v - v0) / span - self.gravity;
        self.attitude.correct_tilt(measured, reference, span);
    }

    /// Mode of the last delivered solution ([`nav_mode`]; `NO_FIX` before the first).
    pub fn mode(&self) -> u8 {
        self.mode
    }

    /// Standard deviation of the position estimate per axis, m.
    pub fn position_sigma(&self) -> Vec3 {
        self.filter.position_sigma()
    }
}

/// The GNSS mode of a [`nav_mode`] code.
fn mode_of(code: u8) -> Option<GnssMode> {
    match code {
        nav_mode::RTK_FIXED => Some(GnssMode::RtkFixed),
        nav_mode::RTK_FLOAT => Some(GnssMode::RtkFloat),
        nav_mode::FIX => Some(GnssMode::Fix),
        _ => None,
    }
}
