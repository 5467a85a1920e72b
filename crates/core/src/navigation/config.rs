//! The scenario's `[navigation]` section: what a drone flies on (docs/sensors.md §6).
//!
//! `mode = "truth"` (the default) hands each drone its measured state, as every run
//! before navigation existed did, and keeps their hashes. Any other mode turns the
//! plant's sensors on (GNSS with that mode as the best it reaches, an IMU, a heading)
//! and each drone's estimator: the drone then flies on its estimate only.

use serde::{Deserialize, Serialize};

use crate::navigation::attitude::AttitudeGains;
use crate::sensors::{GnssConfig, GnssMode, ImuConfig, SensorConfigError, within};

/// What the drones fly on.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NavMode {
    /// The measured state (the true state, plus a `sensor_noise` fault's noise).
    #[default]
    Truth,
    /// Sensors and estimator; the receiver reaches RTK fixed when corrections come.
    RtkFixed,
    /// Sensors and estimator; the receiver never does better than RTK float.
    RtkFloat,
    /// Sensors and estimator; no base station: a plain 3-D fix.
    Fix,
}

impl NavMode {
    /// The best GNSS mode of the receivers, `None` for `truth`.
    pub fn best_gnss(self) -> Option<GnssMode> {
        match self {
            NavMode::Truth => None,
            NavMode::RtkFixed => Some(GnssMode::RtkFixed),
            NavMode::RtkFloat => Some(GnssMode::RtkFloat),
            NavMode::Fix => Some(GnssMode::Fix),
        }
    }

    /// The mode's name as scenarios write it.
    pub fn name(self) -> &'static str {
        match self {
            NavMode::Truth => "truth",
            NavMode::RtkFixed => "rtk_fixed",
            NavMode::RtkFloat => "rtk_float",
            NavMode::Fix => "fix",
        }
    }
}

/// Random correction outages (`[navigation.outages]`): Poisson arrivals at a rate, each
/// lasting an exponentially distributed time. Off by default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutageRates {
    /// Base-station outages (every drone loses corrections), per hour (0).
    pub base_per_hour: f64,
    /// Outages of one drone's correction link, per drone-hour (0).
    pub drone_per_hour: f64,
    /// Mean length of an outage, s (20).
    pub mean_duration_s: f64,
}

impl Default for OutageRates {
    fn default() -> Self {
        Self {
            base_per_hour: 0.0,
            drone_per_hour: 0.0,
            mean_duration_s: 20.0,
        }
    }
}

/// The `[navigation]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavigationConfig {
    /// `truth` (default), `rtk_fixed`, `rtk_float` or `fix`.
    pub mode: NavMode,
    /// The GNSS receiver model (docs/sensors.md §1).
    pub gnss: GnssConfig,
    /// The IMU model (docs/sensors.md §2).
    pub imu: ImuConfig,
    /// Standard deviation of the heading delivered with each GNSS solution, rad (0.02:
    /// the magnetometer noise density of PX4's simulated magnetometer, 0.4 mG/√Hz (the
    /// ADIS16448 values of PX4-SITL_gazebo-classic's magnetometer plugin), over a
    /// horizontal field of 0.2 G is 0.002 rad/√Hz, or 0.02 rad per sample at its
    /// 100 Hz, taken unaveraged).
    pub heading_sigma_rad: f64,
    /// Random correction outages.
    pub outages: OutageRates,
    /// Gains of the attitude filter (docs/sensors.md §5).
    pub attitude: AttitudeGains,
}

impl Default for NavigationConfig {
    fn default() -> Self {
        Self {
            mode: NavMode::Truth,
            gnss: GnssConfig::default(),
            imu: ImuConfig::default(),
            heading_sigma_rad: 0.02,
            outages: OutageRates::default(),
            attitude: AttitudeGains::default(),
        }
    }
}

impl NavigationConfig {
    /// Whether the sensors and the estimators are on.
    pub fn sensors_on(&self) -> bool {
        self.mode != NavMode::Truth
    }

    /// Ticks between GNSS epochs at control period `dt`: the GNSS period must be a
    /// whole number of control periods.
    pub fn epoch_ticks(&self, dt: f64) -> Option<u64> {
        let ratio = self.gnss.period_s() / dt;
        let ticks = ratio.round();
        (ticks >= 1.0 && (ratio - ticks).abs() <= 1e-6 * ratio).then_some(ticks as u64)
    }

    /// Ticks from a GNSS solution's time of validity to its delivery (the latency
    /// rounded to the control period).
    pub fn latency_ticks(&self, dt: f64) -> u64 {
        (self.gnss.latency_s / dt).round() as u64
    }

    /// Checks every field; names are dotted from `navigation`.
    pub fn validate(&self, dt: f64) -> Result<(), SensorConfigError> {
        let prefixed = |e: SensorConfigError| match e {
            SensorConfigError::OutOfRange {
                field,
                value,
                allowed,
            } => SensorConfigError::OutOfRange {
                field: format!("navigation.{field}"),
                value,
                allowed,
            },
        };
        self.gnss.validate().map_err(prefixed)?;
        self.imu.validate().map_err(prefixed)?;
        if self.epoch_ticks(dt).is_none() {
            return Err(SensorConfigError::OutOfRange {
                field: "navigation.gnss.rate_hz".into(),
                value: self.gnss.rate_hz,
                allowed: format!(
                    "a rate whose period is a whole number of control periods \
                     (simulation.dt = {dt} s), at most 1/dt"
                ),
            });
        }
        within(
            "navigation.heading_sigma_rad",
            self.heading_sigma_rad,
            0.0,
            3.2,
            "rad",
        )?;
        let o = &self.outages;
        within(
            "navigation.outages.base_per_hour",
            o.base_per_hour,
            0.0,
            3600.0,
            "per hour",
        )?;
        within(
            "navigation.outages.drone_per_hour",
            o.drone_per_hour,
            0.0,
            3600.0,
            "per hour",
        )?;
        within(
            "navigation.outages.mean_duration_s",
            o.mean_duration_s,
            0.1,
            86_400.0,
            "s",
        )?;
        let a = &self.attitude;
        within("navigation.attitude.kp", a.kp, 0.0, 100.0, "rad/s")?;
        within("navigation.attitude.ki", a.ki, 0.0, 10.0, "rad/s²")?;
        within("navigation.attitude.k_heading", a.k_heading, 0.0, 100.0, "")
    }
}
