//! IMU model (docs/sensors.md §2): accelerometer and gyroscope with white noise, a
//! bias random walk and a turn-on bias, per body axis.
//!
//! At sample k with period Δt, body frame (x forward, y left, z up), R the body-to-world
//! rotation, g_world = (0, 0, −g):
//!
//! ```text
//! f̃_k = Rᵀ (a_world − g_world) + b_a,k + n_a,k      n ~ N(0, (N_a / √Δt)² I)
//! ω̃_k = ω_b + b_g,k + n_g,k                         n ~ N(0, (N_g / √Δt)² I)
//! b_{k+1} = b_k + B √Δt w_k                          (pure random walk, τ_b = None)
//! b_{k+1} = φ b_k + B √(τ_b/2 (1 − φ²)) w_k, φ = e^{−Δt/τ_b}   (τ_b = Some)
//! b_0 = σ_on w_on
//! ```
//!
//! N is the noise density, B the bias random walk, τ_b the bias correlation time and
//! σ_on the turn-on bias sigma, as in PX4's Gazebo IMU plugin
//! (PX4-SITL_gazebo-classic `src/gazebo_imu_plugin.cpp`, `GazeboImuPlugin::addNoise`,
//! which uses the same discretisation "[Maybeck 4-114]"); for τ_b → ∞ the second bias
//! equation becomes the first. The defaults are that repository's iris model.
//!
//! Randomness: sample k draws from `(seed, Imu, drone, k)`, the turn-on bias from
//! `(seed, ImuTurnOn, drone, 0)`.

use nalgebra::Rotation3;
use serde::{Deserialize, Serialize};

use super::{Result, within};
use crate::Vec3;
use crate::rng::{KeyedRng, Purpose};

/// Noise parameters of one three-axis inertial sensor. Units are the sensor's: rad/s
/// for the gyroscope, m/s² for the accelerometer (written `u` below).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InertialNoise {
    /// White-noise density N, u/√Hz (gyro 1.8665e-4 rad/s/√Hz, accel 1.86e-3 m/s²/√Hz).
    pub noise_density: f64,
    /// Bias random walk B, u/s/√Hz (gyro 3.8785e-5, accel 6e-3).
    pub random_walk: f64,
    /// Bias correlation time τ_b, s, or none for a pure random walk (gyro 1000,
    /// accel 300).
    pub bias_correlation_time_s: Option<f64>,
    /// σ of the bias at power-on, u (gyro 0.0087 rad/s, accel 0.196 m/s²).
    pub turn_on_bias_sigma: f64,
}

impl InertialNoise {
    /// PX4-SITL_gazebo-classic iris gyroscope (models/iris/iris.sdf.jinja at commit
    /// 75781141, the last before #1065 removed the model's IMU noise parameters):
    /// gyroscopeNoiseDensity 0.00018665, gyroscopeRandomWalk 3.8785e-05,
    /// gyroscopeBiasCorrelationTime 1000.0, gyroscopeTurnOnBiasSigma 0.0087.
    pub fn iris_gyroscope() -> Self {
        Self {
            noise_density: 0.000_186_65,
            random_walk: 3.8785e-5,
            bias_correlation_time_s: Some(1000.0),
            turn_on_bias_sigma: 0.0087,
        }
    }

    /// PX4-SITL_gazebo-classic iris accelerometer (same file and commit):
    /// accelerometerNoiseDensity 0.00186, accelerometerRandomWalk 0.006,
    /// accelerometerBiasCorrelationTime 300.0, accelerometerTurnOnBiasSigma 0.196.
    pub fn iris_accelerometer() -> Self {
        Self {
            noise_density: 0.00186,
            random_walk: 0.006,
            bias_correlation_time_s: Some(300.0),
            turn_on_bias_sigma: 0.196,
        }
    }

    /// σ_d = N / √Δt of the white noise at sample period `dt_s`.
    pub fn white_sigma(&self, dt_s: f64) -> f64 {
        self.noise_density / dt_s.sqrt()
    }

    /// Gains (φ, q) of one bias step over `dt_s`: `b ← φ b + q w`.
    pub fn bias_gains(&self, dt_s: f64) -> (f64, f64) {
        match self.bias_correlation_time_s {
            None => (1.0, self.random_walk * dt_s.sqrt()),
            Some(tau) => {
                let phi = (-dt_s / tau).exp();
                // τ/2 (1 − φ²), with exp_m1 for Δt ≪ τ.
                let var = -0.5 * tau * (-2.0 * dt_s / tau).exp_m1();
                (phi, self.random_walk * var.max(0.0).sqrt())
            }
        }
    }

    fn validate(
        &self,
        prefix: &str,
        density_max: f64,
        walk_max: f64,
        bias_max: f64,
        unit: &str,
    ) -> Result<()> {
        within(
            &format!("{prefix}.noise_density"),
            self.noise_density,
            0.0,
            density_max,
            &format!("{unit}/√Hz"),
        )?;
        within(
            &format!("{prefix}.random_walk"),
            self.random_walk,
            0.0,
            walk_max,
            &format!("{unit}/s/√Hz"),
        )?;
        if let Some(tau) = self.bias_correlation_time_s {
            within(
                &format!("{prefix}.bias_correlation_time_s"),
                tau,
                1.0,
                1e7,
                "s",
            )?;
        }
        within(
            &format!("{prefix}.turn_on_bias_sigma"),
            self.turn_on_bias_sigma,
            0.0,
            bias_max,
            unit,
        )
    }
}

/// IMU configuration: the two sensors and gravity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImuConfig {
    /// Gyroscope noise, rad/s units (PX4 iris).
    pub gyroscope: InertialNoise,
    /// Accelerometer noise, m/s² units (PX4 iris).
    pub accelerometer: InertialNoise,
    /// Gravity g, m/s², acting along −z world (9.81, the plant's value; PX4's plugin
    /// takes Gazebo's world gravity, 9.8068 by its header).
    pub gravity_mps2: f64,
}

impl Default for ImuConfig {
    fn default() -> Self {
        Self {
            gyroscope: InertialNoise::iris_gyroscope(),
            accelerometer: InertialNoise::iris_accelerometer(),
            gravity_mps2: 9.81,
        }
    }
}

impl ImuConfig {
    /// Checks every field: densities, walks and turn-on σ ≥ 0 and bounded (far above
    /// any MEMS part: gyro density ≤ 0.1 rad/s/√Hz, accel ≤ 1 m/s²/√Hz), τ_b from 1 s to
    /// 10⁷ s, g from 9 to 10.5 m/s². Field names are dotted from `imu`.
    pub fn validate(&self) -> Result<()> {
        self.gyroscope
            .validate("imu.gyroscope", 0.1, 0.1, 1.0, "rad/s")?;
        self.accelerometer
            .validate("imu.accelerometer", 1.0, 1.0, 10.0, "m/s²")?;
        within("imu.gravity_mps2", self.gravity_mps2, 9.0, 10.5, "m/s²")
    }
}

/// The truth an IMU sample measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuTruth {
    /// Acceleration of the body a_world = P̈, m/s², world frame (0 in hover).
    pub accel_world_mps2: Vec3,
    /// Body-to-world rotation R ([`attitude_from_euler`] builds it from the plant's Θ).
    pub attitude: Rotation3<f64>,
    /// Angular velocity in the body frame ω_b, rad/s ([`body_rates`] from Θ, Θ̇).
    pub omega_body_radps: Vec3,
}

/// One IMU sample, body frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[repr(C)]
pub struct ImuSample {
    /// Measured specific force f̃, m/s², body frame ((0, 0, +g) at rest, level).
    pub specific_force_mps2: Vec3,
    /// Measured angular velocity ω̃, rad/s, body frame.
    pub angular_velocity_radps: Vec3,
}

/// The body-to-world rotation of the plant's Euler angles Θ = (φ, θ, ψ):
/// R = R_z(ψ) R_y(θ) R_x(φ), whose third column is the thrust direction of
/// [`crate::dynamics::translational_accel`].
pub fn attitude_from_euler(theta: Vec3) -> Rotation3<f64> {
    Rotation3::from_euler_angles(theta.x, theta.y, theta.z)
}

/// Body rates ω_b = (p, q, r) from Euler angles Θ and their rates Θ̇ (the plant's Ω):
/// p = φ̇ − ψ̇ sθ, q = θ̇ cφ + ψ̇ sφ cθ, r = −θ̇ sφ + ψ̇ cφ cθ.
pub fn body_rates(theta: Vec3, theta_dot: Vec3) -> Vec3 {
    let (sp, cp) = theta.x.sin_cos();
    let (st, ct) = theta.y.sin_cos();
    Vec3::new(
        theta_dot.x - theta_dot.z * st,
        theta_dot.y * cp + theta_dot.z * sp * ct,
        -theta_dot.y * sp + theta_dot.z * cp * ct,
    )
}

/// One drone's IMU: its accelerometer and gyroscope biases.
#[derive(Debug, Clone, PartialEq)]
pub struct Imu {
    config: ImuConfig,
    seed: u64,
    drone: u32,
    accel_bias: Vec3,
    gyro_bias: Vec3,
}

impl Imu {
    /// The IMU of `drone` at power-on: biases drawn with the turn-on σ. `config` must
    /// have passed [`ImuConfig::validate`].
    pub fn new(config: &ImuConfig, seed: u64, drone: u32) -> Self {
        let mut rng = KeyedRng::new(seed, Purpose::ImuTurnOn, drone, 0);
        let mut draw = |sigma: f64| Vec3::new(rng.normal(), rng.normal(), rng.normal()) * sigma;
        let accel_bias = draw(config.accelerometer.turn_on_bias_sigma);
        let gyro_bias = draw(config.gyroscope.turn_on_bias_sigma);
        Self {
            config: *config,
            seed,
            drone,
            accel_bias,
            gyro_bias,
        }
    }

    /// Sample `tick` of period `dt_s` (> 0) measuring `truth`: the measurement uses the
    /// current biases, then the biases step to the next sample.
    pub fn step(&mut self, tick: u64, dt_s: f64, truth: &ImuTruth) -> ImuSample {
        debug_assert!(dt_s > 0.0, "IMU step with dt {dt_s}");
        let mut rng = KeyedRng::new(self.seed, Purpose::Imu, self.drone, tick);
        let mut normals = || Vec3::new(rng.normal(), rng.normal(), rng.normal());
        let n_a = normals();
        let n_g = normals();
        let w_a = normals();
        let w_g = normals();
        let g_world = Vec3::new(0.0, 0.0, -self.config.gravity_mps2);
        let f_body = truth.attitude.inverse() * (truth.accel_world_mps2 - g_world);
        let sample = ImuSample {
            specific_force_mps2: f_body
                + self.accel_bias
                + n_a * self.config.accelerometer.white_sigma(dt_s),
            angular_velocity_radps: truth.omega_body_radps
                + self.gyro_bias
                + n_g * self.config.gyroscope.white_sigma(dt_s),
        };
        let (phi_a, q_a) = self.config.accelerometer.bias_gains(dt_s);
        let (phi_g, q_g) = self.config.gyroscope.bias_gains(dt_s);
        self.accel_bias = self.accel_bias * phi_a + w_a * q_a;
        self.gyro_bias = self.gyro_bias * phi_g + w_g * q_g;
        sample
    }

    /// Current accelerometer bias b_a, m/s², body frame.
    pub fn accel_bias(&self) -> Vec3 {
        self.accel_bias
    }

    /// Current gyroscope bias b_g, rad/s, body frame.
    pub fn gyro_bias(&self) -> Vec3 {
        self.gyro_bias
    }
}
