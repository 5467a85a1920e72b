//! A drone's navigation (docs/sensors.md §6): the state it flies on, estimated from its
//! frame's sensors by the attitude filter (`navigation::attitude`) and the
//! translational Kalman filter (`navigation`), run in the drone's own process.
//!
//! Each tick, with the IMU sample of the period that just ended:
//!
//! 1. the attitude filter steps with the gyro, the specific force and the world
//!    acceleration the translational filter estimated at the previous tick (and the
//!    heading, when a GNSS solution came);
//! 2. the measured acceleration in the world frame, a = R̂ f̃ + g, propagates the
//!    translational filter over dt (from the second tick on);
//! 3. a GNSS solution delivered at this tick updates it: when its mode differs from
//!    the last one the error states restart from the new mode's prior, then the
//!    position (valid `t − t_valid` ago) and the velocity are fused.
//!
//! The state handed to the controllers is (p̂, v̂, Θ̂, Θ̇̂).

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
    /// The world acceleration estimated at the last tick (the attitude filter's
    /// accelerometer reference).
    accel_world: Vec3,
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
    pub fn new(config: &NavigationConfig, start: Vec3, theta: Vec3, gravity: f64) -> Self {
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
            accel_world: Vec3::zeros(),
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
        self.attitude
            .step(v3(s.angular_velocity), f, self.accel_world, heading, dt);
        let a = self.attitude.rotation() * f + self.gravity;
        if self.stepped {
            self.filter.predict(a, dt);
        }
        self.stepped = true;
        self.accel_world = a - self.filter.accel_bias();
        if fix {
            let mode = s.gnss_mode as u8;
            if mode != self.mode
                && let Some(m) = mode_of(mode)
            {
                self.filter.set_mode(errors(&self.gnss, m));
            }
            self.mode = mode;
            let t = frame.tick as f64 * dt;
            self.filter
                .update_position(v3(s.gnss_position), (t - s.gnss_t_valid_s).max(0.0));
            self.filter.update_velocity(v3(s.gnss_velocity));
        }
        BodyState {
            p: self.filter.position(),
            v: self.filter.velocity(),
            theta: self.attitude.euler(),
            omega: self.attitude.euler_rates(),
        }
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
