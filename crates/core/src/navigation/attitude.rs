//! The attitude a drone will fly on: a complementary filter on SO(3) (Mahony, Hamel,
//! Pflimlin, "Nonlinear complementary filters on the special orthogonal group", IEEE
//! TAC 53(5), 2008: the "explicit complementary filter with bias correction"),
//! integrating the gyroscope and pulling the estimate toward what the accelerometer and
//! a heading measurement say (docs/sensors.md §5).
//!
//! With R̂ the estimated body-to-world rotation, b̂ the gyro bias, ω̃ and f̃ the measured
//! body rate and specific force, and a the world acceleration the translational filter
//! estimates (so that the accelerometer's reference is not gravity alone while the
//! drone accelerates: f = Rᵀ(a − g)):
//!
//! ```text
//! f̂ = R̂ᵀ (a − g)                                   the specific force R̂ expects
//! e  = (f̃ / |f̃|) × (f̂ / |f̂|)  +  k_ψ (ψ̃ − ψ̂) (Δt_ψ/Δt) R̂ᵀ e_z   tilt and heading errors, body frame
//! ω  = ω̃ − b̂ + k_p e
//! R̂' = R̂ exp([ω Δt]×)        b̂' = b̂ − k_i e Δt
//! ```
//!
//! The accelerometer fixes roll and pitch; gravity says nothing of yaw, so a heading
//! ψ̃ (a compass, or a dual-antenna GNSS) corrects it when given, weighted by the time
//! Δt_ψ since the previous one (a 10 Hz heading then corrects as a continuous one
//! would; at most the whole error at once). The plant's attitude
//! is the Euler angles Θ = (φ, θ, ψ) with R = R_z(ψ) R_y(θ) R_x(φ) and their rates Θ̇;
//! [`AttitudeFilter::euler`] and [`AttitudeFilter::euler_rates`] give them back.

use nalgebra::Rotation3;

use crate::Vec3;

/// Gains of the filter (`[navigation.attitude]`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AttitudeGains {
    /// Proportional gain k_p, rad/s: the crossover between gyro and accelerometer
    /// (1 rad/s: the gyro rules above about 0.16 Hz).
    pub kp: f64,
    /// Integral gain k_i, rad/s²: how fast the gyro bias is learned.
    pub ki: f64,
    /// Weight of the heading error against the tilt error.
    pub k_heading: f64,
}

impl Default for AttitudeGains {
    fn default() -> Self {
        Self {
            kp: 1.0,
            ki: 0.05,
            k_heading: 1.0,
        }
    }
}

/// The filter's state.
#[derive(Debug, Clone, PartialEq)]
pub struct AttitudeFilter {
    rotation: Rotation3<f64>,
    bias: Vec3,
    rate: Vec3,
    gains: AttitudeGains,
    gravity: Vec3,
    /// Time since the last heading measurement, s.
    since_heading: f64,
}

impl AttitudeFilter {
    /// A filter starting at the Euler angles `theta` with no bias, gravity `g` m/s².
    pub fn new(theta: Vec3, gains: AttitudeGains, g: f64) -> Self {
        Self {
            rotation: Rotation3::from_euler_angles(theta.x, theta.y, theta.z),
            bias: Vec3::zeros(),
            rate: Vec3::zeros(),
            gains,
            gravity: Vec3::new(0.0, 0.0, -g),
            since_heading: 0.0,
        }
    }

    /// One step of `dt` with the measured body rate `gyro` and specific force
    /// `specific_force` (body frame), the estimated world acceleration `accel_world`
    /// and, when there is one, a heading measurement `heading` (rad).
    pub fn step(
        &mut self,
        gyro: Vec3,
        specific_force: Vec3,
        accel_world: Vec3,
        heading: Option<f64>,
        dt: f64,
    ) {
        let expected = self.rotation.inverse() * (accel_world - self.gravity);
        let mut e = Vec3::zeros();
        let (nm, ne) = (specific_force.norm(), expected.norm());
        if nm > 1e-6 && ne > 1e-6 {
            e += (specific_force / nm).cross(&(expected / ne));
        }
        self.since_heading += dt;
        if let Some(psi) = heading {
            // A heading comes less often than the gyro: its correction stands for the
            // whole interval since the last one (at most a full correction at once).
            let k = self.gains.kp * self.gains.k_heading;
            let weight = (self.since_heading / dt).min(1.0 / (k * dt).max(1e-12));
            self.since_heading = 0.0;
            let err = wrap(psi - self.euler().z);
            e += self.rotation.inverse() * Vec3::new(0.0, 0.0, self.gains.k_heading * weight * err);
        }
        let omega = gyro - self.bias + e * self.gains.kp;
        self.rate = gyro - self.bias;
        self.bias -= e * (self.gains.ki * dt);
        self.rotation *= Rotation3::new(omega * dt);
        self.rotation.renormalize();
    }

    /// A tilt correction from a GNSS interval (docs/sensors.md §6): over the same
    /// stretch of time, the mean specific force the IMU measured, rotated by the
    /// estimate into the world frame (`measured_world`), against the one the GNSS
    /// velocities imply, a − g (`reference_world`). A tilt error rotates the first
    /// away from the second; the estimate is rotated back about their cross product by
    /// the fraction k_p Δt of the angle between them (at most all of it), as the
    /// continuous correction would over the interval Δt, and the gyro bias is pulled
    /// by k_i Δt.
    pub fn correct_tilt(&mut self, measured_world: Vec3, reference_world: Vec3, interval_s: f64) {
        let (nm, nr) = (measured_world.norm(), reference_world.norm());
        if nm < 1e-6 || nr < 1e-6 || interval_s <= 0.0 {
            return;
        }
        // Small-angle rotation vector taking the measured direction onto the reference.
        let e_world = (measured_world / nm).cross(&(reference_world / nr));
        let fraction = (self.gains.kp * interval_s).min(1.0);
        self.rotation = Rotation3::new(e_world * fraction) * self.rotation;
        self.rotation.renormalize();
        let e_body = self.rotation.inverse() * e_world;
        self.bias -= e_body * (self.gains.ki * interval_s);
    }

    /// The estimated body-to-world rotation.
    pub fn rotation(&self) -> &Rotation3<f64> {
        &self.rotation
    }

    /// The estimated gyro bias, rad/s, body frame.
    pub fn gyro_bias(&self) -> Vec3 {
        self.bias
    }

    /// The estimate as the plant's Euler angles Θ = (φ, θ, ψ), rad.
    pub fn euler(&self) -> Vec3 {
        let (r, p, y) = self.rotation.euler_angles();
        Vec3::new(r, p, y)
    }

    /// The Euler-angle rates Θ̇ of the bias-corrected gyro rate: the inverse of
    /// [`crate::sensors::imu::body_rates`] at the estimated angles (φ̇ = p + (q sφ +
    /// r cφ) tθ, θ̇ = q cφ − r sφ, ψ̇ = (q sφ + r cφ)/cθ), rad/s.
    pub fn euler_rates(&self) -> Vec3 {
        let th = self.euler();
        let (sp, cp) = th.x.sin_cos();
        let (st, ct) = th.y.sin_cos();
        let (p, q, r) = (self.rate.x, self.rate.y, self.rate.z);
        let yaw_part = (q * sp + r * cp) / ct;
        Vec3::new(p + yaw_part * st, q * cp - r * sp, yaw_part)
    }
}

/// An angle wrapped into (−π, π].
fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let w = a - t * (a / t).round();
    if w <= -std::f64::consts::PI { w + t } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensors::imu::{Imu, ImuConfig, ImuTruth, attitude_from_euler, body_rates};

    /// The tilt the accelerometer bias of the test's IMU (seed 5, drone 0) implies at
    /// power-on, rad: its horizontal part over g.
    fn imu_accel_bias_tilt(cfg: &ImuConfig) -> f64 {
        let b = Imu::new(cfg, 5, 0).accel_bias();
        (b.x * b.x + b.y * b.y).sqrt() / cfg.gravity_mps2
    }

    /// The rotation angle between two rotations, rad.
    fn angle(a: &Rotation3<f64>, b: &Rotation3<f64>) -> f64 {
        (a.inverse() * b).angle()
    }

    /// A drone rocking (φ, θ up to 0.1 rad) and turning slowly while it accelerates
    /// sideways, measured by the iris IMU (with its turn-on gyro bias of 0.5°/s) at
    /// 500 Hz, heading measured at 10 Hz with 0.02 rad of noise, the filter started
    /// 0.3 rad off: with the world acceleration known (as the translational filter gives
    /// it) the attitude error after 60 s stays within 0.01 rad of the tilt the
    /// accelerometer's own bias implies (|b_a|/g: the filter cannot tell the two apart),
    /// and the gyro bias is learned; given gravity alone while the drone accelerates at
    /// 2 m/s² the tilt is wrong by about a/g ≈ 0.2 rad.
    #[test]
    fn the_filter_settles_on_the_attitude_with_the_acceleration_known() {
        let cfg = ImuConfig::default();
        let dt = 0.002;
        let truth = |t: f64| {
            let theta = Vec3::new(0.1 * (0.7 * t).sin(), 0.08 * (0.5 * t).cos(), 0.05 * t);
            let theta_dot = Vec3::new(0.07 * (0.7 * t).cos(), -0.04 * (0.5 * t).sin(), 0.05);
            let accel = Vec3::new(2.0 * (0.2 * t).signum(), 1.0 * (0.3 * t).sin(), 0.0);
            (theta, theta_dot, accel)
        };
        let run = |aided: bool| {
            let mut imu = Imu::new(&cfg, 5, 0);
            let (theta0, _, _) = truth(0.0);
            let mut f = AttitudeFilter::new(
                theta0 + Vec3::new(0.3, -0.2, 0.1),
                AttitudeGains::default(),
                cfg.gravity_mps2,
            );
            let mut heading_noise = crate::rng::SplitMix64(9);
            let mut worst_late = 0.0f64;
            for tick in 0..(120.0 / dt) as u64 {
                let t = tick as f64 * dt;
                let (theta, theta_dot, accel) = truth(t);
                let r = attitude_from_euler(theta);
                let s = imu.step(
                    tick,
                    dt,
                    &ImuTruth {
                        accel_world_mps2: accel,
                        attitude: r,
                        omega_body_radps: body_rates(theta, theta_dot),
                    },
                );
                let u = heading_noise.uniform() - 0.5;
                let heading = (tick % 50 == 0).then_some(theta.z + 0.02 * 3f64.sqrt() * 2.0 * u);
                let a_est = if aided { accel } else { Vec3::zeros() };
                f.step(
                    s.angular_velocity_radps,
                    s.specific_force_mps2,
                    a_est,
                    heading,
                    dt,
                );
                if t > 60.0 {
                    worst_late = worst_late.max(angle(&r, f.rotation()));
                }
            }
            (worst_late, f.gyro_bias(), imu.gyro_bias())
        };
        let (aided, learned, actual) = run(true);
        eprintln!("aided: worst {aided:.5} rad after 60 s; bias {learned} vs {actual}");
        // The accelerometer's turn-on bias (σ 0.196 m/s²) tilts the gravity reference
        // by b/g ≈ 0.02 rad: the filter cannot tell it from a tilt.
        let tilt_of_bias = imu_accel_bias_tilt(&cfg);
        assert!(
            aided < tilt_of_bias + 0.01,
            "aided: {aided} rad (bias tilt {tilt_of_bias})"
        );
        // The bias was learned: within 30 % of the turn-on σ.
        assert!(
            (learned - actual).norm() < 0.3 * cfg.gyroscope.turn_on_bias_sigma,
            "{learned} vs {actual}"
        );
        let (unaided, _, _) = run(false);
        eprintln!("unaided: worst {unaided:.4} rad after 60 s");
        assert!(unaided > 0.1, "unaided: {unaided} rad");
    }

    /// The Euler rates given back are the inverse of the body rates the IMU measures.
    #[test]
    fn euler_rates_invert_the_body_rates() {
        let theta = Vec3::new(0.2, -0.15, 1.1);
        let theta_dot = Vec3::new(0.3, -0.2, 0.5);
        let mut f = AttitudeFilter::new(theta, AttitudeGains::default(), 9.81);
        f.rate = body_rates(theta, theta_dot);
        assert!((f.euler() - theta).norm() < 1e-12);
        assert!(
            (f.euler_rates() - theta_dot).norm() < 1e-12,
            "{}",
            f.euler_rates()
        );
    }
}
