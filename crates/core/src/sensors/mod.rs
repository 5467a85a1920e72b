//! Sensor measurement models (docs/sensors.md): what a show drone's navigation sees.
//!
//! - [`gnss`]: a GNSS receiver in RTK fixed, RTK float or plain 3D fix mode. Its
//!   position error is a part common to the whole field plus a part per drone, each a
//!   first-order Gauss–Markov process per axis, plus white noise per fix; the mode
//!   follows the correction link through an outage state machine; a fix is delivered a
//!   latency after its time of validity.
//! - [`imu`]: accelerometer and gyroscope with white noise of a given noise density, a
//!   bias random walk (optionally Gauss–Markov) and a turn-on bias.
//!
//! Pure and keyed like the rest of the core: every normal draw is a function of
//! `(seed, purpose, drone, epoch)` through [`crate::rng::KeyedRng`], so the order in
//! which drones are stepped cannot change a bit. Nothing here is wired into the plant
//! or the drone node yet; existing runs are unchanged.
//!
//! The shared piece is [`gauss_markov_step`], the exact discretisation of a
//! first-order Gauss–Markov process (docs/sensors.md, eq. GM).

pub mod gnss;
pub mod imu;

#[cfg(test)]
mod tests;

pub use gnss::{
    GnssCommon, GnssConfig, GnssFix, GnssMode, GnssModeErrors, GnssReceiver, RtkOutage,
    RtkOutageConfig,
};
pub use imu::{Imu, ImuConfig, ImuSample, ImuTruth, InertialNoise};

/// A sensor parameter outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensorConfigError {
    /// `field` holds `value`, which is outside `allowed`.
    #[error("{field} = {}: must be {allowed}", crate::validation::number(*value))]
    OutOfRange {
        /// Dotted field name as in the TOML section, e.g. `gnss.rtk_fixed.tau_common_s`.
        field: String,
        /// The refused value.
        value: f64,
        /// The allowed range, in words.
        allowed: String,
    },
}

/// The same failure as the crate's field-and-range [`crate::validation::Invalid`].
impl From<SensorConfigError> for crate::validation::Invalid {
    fn from(e: SensorConfigError) -> Self {
        match e {
            SensorConfigError::OutOfRange {
                field,
                value,
                allowed,
            } => Self::new(
                field,
                format!(
                    "{} is outside the allowed range: {allowed}",
                    crate::validation::number(value)
                ),
            ),
        }
    }
}

/// Result of validating a sensor configuration.
pub type Result<T> = std::result::Result<T, SensorConfigError>;

/// `value` of `field` must be finite and within `[lo, hi]` (`unit` for the message).
pub(crate) fn within(field: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(SensorConfigError::OutOfRange {
            field: field.to_string(),
            value,
            allowed: format!(
                "finite, from {} to {} {unit}",
                crate::validation::number(lo),
                crate::validation::number(hi)
            ),
        })
    }
}

/// The exact one-step gains `(φ, q)` of a first-order Gauss–Markov process with
/// stationary standard deviation `sigma` and correlation time `tau_s` over a step
/// `dt_s`: `x_{k+1} = φ x_k + q w_k`, `φ = e^{−Δt/τ}`, `q = σ √(1 − φ²)`, `w_k ~ N(0, 1)`.
///
/// The same exact discretisation as the wind gust
/// ([`crate::dynamics::OrnsteinUhlenbeck::step`]); `1 − φ²` is written with `exp_m1`
/// so it stays accurate for `Δt ≪ τ`. The stationary variance is kept exactly:
/// `φ² σ² + q² = σ²`.
pub fn gauss_markov_gains(sigma: f64, tau_s: f64, dt_s: f64) -> (f64, f64) {
    debug_assert!(
        tau_s > 0.0 && dt_s >= 0.0,
        "GM gains: tau {tau_s}, dt {dt_s}"
    );
    let phi = (-dt_s / tau_s).exp();
    let q = sigma * (-(-2.0 * dt_s / tau_s).exp_m1()).max(0.0).sqrt();
    (phi, q)
}

/// One exact Gauss–Markov step per axis: `x ← φ ∘ x + q ∘ w` with per-axis gains from
/// [`gauss_markov_gains`] and three standard normals `w`.
pub fn gauss_markov_step(x: &mut crate::Vec3, gains: &[(f64, f64); 3], w: [f64; 3]) {
    for axis in 0..3 {
        let (phi, q) = gains[axis];
        x[axis] = phi * x[axis] + q * w[axis];
    }
}
