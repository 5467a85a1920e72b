//! The translational estimator a drone flies on: a Kalman filter per axis fusing the
//! accelerometer (at the control rate) with GNSS positions and velocities (when they
//! come), with the GNSS error modelled as the receiver produces it (docs/sensors.md).
//!
//! Per world axis the state is x = [p, v, b, e_c, e_d]ᵀ: position, velocity, the
//! accelerometer's bias along the axis, and the GNSS error's part common to the field
//! (e_c) and the drone's own part (e_d), each a first-order Gauss–Markov process. With
//! u the measured acceleration along the axis (the specific force rotated into the world
//! frame, plus gravity) over a step Δt:
//!
//! ```text
//! p' = p + v Δt + ½ (u − b) Δt²      v' = v + (u − b) Δt      b' = b
//! e_c' = φ_c e_c                      e_d' = φ_d e_d           φ = exp(−Δt/τ)
//! ```
//!
//! with process noise from the accelerometer's white noise (σ_a² = N_a²/Δt per sample,
//! entering p and v as a constant-acceleration step: σ_a² [Δt⁴/4, Δt³/2; Δt³/2, Δt²]),
//! the bias random walk (B² Δt) and the Gauss–Markov drives (σ² (1 − φ²)). A GNSS
//! position valid L seconds ago measures z = p − L v + e_c + e_d + w (the position L ago
//! at the current velocity; exact for a constant velocity over L, and L ≪ τ), w white
//! with σ_w; a GNSS velocity measures z = v + w_v. When the receiver changes mode the
//! error states restart from the new mode's prior (zero mean, its σ², no correlation),
//! as a receiver's error jumps when its solution does. The three axes are independent
//! (the bias is taken along world axes: a show drone flies nearly level, so its body
//! axes are the world's up to yaw, which a bias of a few mg barely couples).
//!
//! The e states are not observable from GNSS alone (nothing else tells where the field
//! is); they are carried so that the covariance is honest: the filter knows that its
//! position is no better than the receiver's slowly varying error.

pub mod attitude;
pub mod config;

use nalgebra::{SMatrix, SVector};

use crate::Vec3;

type Mat5 = SMatrix<f64, 5, 5>;

fn sq(x: f64) -> f64 {
    x * x
}
type Vec5 = SVector<f64, 5>;

/// One Gauss–Markov error process as the filter models it: σ (stationary) and τ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussMarkov {
    /// Stationary standard deviation, m.
    pub sigma_m: f64,
    /// Correlation time, s.
    pub tau_s: f64,
}

/// What the filter assumes of the GNSS error along one axis in the receiver's current
/// mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisErrorModel {
    /// The part common to the field.
    pub common: GaussMarkov,
    /// The drone's own part.
    pub drone: GaussMarkov,
    /// White noise of one position fix, m.
    pub white_m: f64,
}

/// What the filter assumes of the GNSS error in one mode: horizontal (x, y) and
/// vertical (z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorModel {
    /// Along x and y.
    pub horizontal: AxisErrorModel,
    /// Along z.
    pub vertical: AxisErrorModel,
    /// White noise of one velocity fix, m/s (every axis).
    pub velocity_mps: f64,
}

impl ErrorModel {
    /// What the receiver model of [`crate::sensors::gnss`] does in one mode.
    pub fn from_gnss(e: &crate::sensors::gnss::GnssModeErrors) -> Self {
        let axis = |common: f64, drone: f64, white: f64| AxisErrorModel {
            common: GaussMarkov {
                sigma_m: common,
                tau_s: e.tau_common_s,
            },
            drone: GaussMarkov {
                sigma_m: drone,
                tau_s: e.tau_drone_s,
            },
            white_m: white,
        };
        Self {
            horizontal: axis(e.sigma_common_h_m, e.sigma_drone_h_m, e.sigma_white_h_m),
            vertical: axis(e.sigma_common_v_m, e.sigma_drone_v_m, e.sigma_white_v_m),
            velocity_mps: e.sigma_velocity_mps,
        }
    }

    fn axis(&self, k: usize) -> &AxisErrorModel {
        if k == 2 {
            &self.vertical
        } else {
            &self.horizontal
        }
    }
}

/// What the filter assumes of the accelerometer (every axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelModel {
    /// White-noise density N_a, m/s²/√Hz.
    pub noise_density: f64,
    /// Bias random walk B, m/s³/√Hz.
    pub bias_random_walk: f64,
    /// Standard deviation of the bias when the filter starts, m/s².
    pub initial_bias_sigma: f64,
}

/// The Kalman filter of one axis.
#[derive(Debug, Clone, PartialEq)]
struct AxisFilter {
    x: Vec5,
    p: Mat5,
}

impl AxisFilter {
    fn new(
        p0: f64,
        v0: f64,
        sigma_p: f64,
        sigma_v: f64,
        accel: &AccelModel,
        e: &AxisErrorModel,
    ) -> Self {
        let mut p = Mat5::zeros();
        p[(0, 0)] = sigma_p * sigma_p;
        p[(1, 1)] = sigma_v * sigma_v;
        p[(2, 2)] = sq(accel.initial_bias_sigma);
        p[(3, 3)] = sq(e.common.sigma_m);
        p[(4, 4)] = sq(e.drone.sigma_m);
        Self {
            x: Vec5::new(p0, v0, 0.0, 0.0, 0.0),
            p,
        }
    }

    fn predict(&mut self, u: f64, dt: f64, accel: &AccelModel, e: &AxisErrorModel) {
        let phi_c = (-dt / e.common.tau_s).exp();
        let phi_d = (-dt / e.drone.tau_s).exp();
        let mut f = Mat5::identity();
        f[(0, 1)] = dt;
        f[(0, 2)] = -0.5 * dt * dt;
        f[(1, 2)] = -dt;
        f[(3, 3)] = phi_c;
        f[(4, 4)] = phi_d;
        let (p, v, b) = (self.x[0], self.x[1], self.x[2]);
        let a = u - b;
        self.x[0] = p + v * dt + 0.5 * a * dt * dt;
        self.x[1] = v + a * dt;
        self.x[3] *= phi_c;
        self.x[4] *= phi_d;
        let sa2 = sq(accel.noise_density) / dt;
        let mut q = Mat5::zeros();
        q[(0, 0)] = sa2 * sq(dt * dt) / 4.0;
        q[(0, 1)] = sa2 * dt * dt * dt / 2.0;
        q[(1, 0)] = q[(0, 1)];
        q[(1, 1)] = sa2 * dt * dt;
        q[(2, 2)] = sq(accel.bias_random_walk) * dt;
        q[(3, 3)] = sq(e.common.sigma_m) * (1.0 - phi_c * phi_c);
        q[(4, 4)] = sq(e.drone.sigma_m) * (1.0 - phi_d * phi_d);
        self.p = f * self.p * f.transpose() + q;
    }

    /// A scalar measurement z = h·x + w, var(w) = r (Joseph form, so the covariance
    /// stays symmetric and positive).
    fn update(&mut self, h: Vec5, z: f64, r: f64) {
        let ph = self.p * h;
        let s = h.dot(&ph) + r;
        let k = ph / s;
        self.x += k * (z - h.dot(&self.x));
        let i_kh = Mat5::identity() - k * h.transpose();
        self.p = i_kh * self.p * i_kh.transpose() + k * k.transpose() * r;
    }

    /// Restart the error states from the prior of a new mode.
    fn reset_errors(&mut self, e: &AxisErrorModel) {
        for i in 3..5 {
            self.x[i] = 0.0;
            for j in 0..5 {
                self.p[(i, j)] = 0.0;
                self.p[(j, i)] = 0.0;
            }
        }
        self.p[(3, 3)] = sq(e.common.sigma_m);
        self.p[(4, 4)] = sq(e.drone.sigma_m);
    }
}

/// A drone's translational estimate: three independent axis filters (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct NavFilter {
    axes: [AxisFilter; 3],
    accel: AccelModel,
    errors: ErrorModel,
}

impl AccelModel {
    /// What the accelerometer model of [`crate::sensors::imu`] does (its bias taken as
    /// a random walk: with a correlation time, the model's bias varies less, so the
    /// filter is a little cautious).
    pub fn from_imu(a: &crate::sensors::imu::InertialNoise) -> Self {
        Self {
            noise_density: a.noise_density,
            bias_random_walk: a.random_walk,
            initial_bias_sigma: a.turn_on_bias_sigma,
        }
    }
}

impl NavFilter {
    /// A filter that starts at `position` and `velocity` known to within `sigma_p` (m)
    /// and `sigma_v` (m/s) per axis, with the receiver in the mode `errors` describes.
    pub fn new(
        position: Vec3,
        velocity: Vec3,
        sigma_p: f64,
        sigma_v: f64,
        accel: AccelModel,
        errors: ErrorModel,
    ) -> Self {
        let axes = std::array::from_fn(|k| {
            AxisFilter::new(
                position[k],
                velocity[k],
                sigma_p,
                sigma_v,
                &accel,
                errors.axis(k),
            )
        });
        Self {
            axes,
            accel,
            errors,
        }
    }

    /// Propagate over `dt` with the measured world-frame acceleration `accel_world`
    /// (the accelerometer's specific force rotated into the world frame, plus gravity).
    pub fn predict(&mut self, accel_world: Vec3, dt: f64) {
        for (k, ax) in self.axes.iter_mut().enumerate() {
            ax.predict(accel_world[k], dt, &self.accel, self.errors.axis(k));
        }
    }

    /// The receiver changed mode: its error model is now `errors`, and the error states
    /// restart from its prior.
    pub fn set_mode(&mut self, errors: ErrorModel) {
        self.errors = errors;
        for (k, ax) in self.axes.iter_mut().enumerate() {
            ax.reset_errors(self.errors.axis(k));
        }
    }

    /// A GNSS position valid `latency_s` ago.
    pub fn update_position(&mut self, z: Vec3, latency_s: f64) {
        for (k, ax) in self.axes.iter_mut().enumerate() {
            let e = self.errors.axis(k);
            let h = Vec5::new(1.0, -latency_s, 0.0, 1.0, 1.0);
            ax.update(h, z[k], e.white_m * e.white_m);
        }
    }

    /// A GNSS velocity (treated as current: it changes little over the latency).
    pub fn update_velocity(&mut self, z: Vec3) {
        let r = sq(self.errors.velocity_mps);
        for (k, ax) in self.axes.iter_mut().enumerate() {
            ax.update(Vec5::new(0.0, 1.0, 0.0, 0.0, 0.0), z[k], r);
        }
    }

    /// The estimated position, m.
    pub fn position(&self) -> Vec3 {
        Vec3::from_fn(|k, _| self.axes[k].x[0])
    }

    /// The estimated velocity, m/s.
    pub fn velocity(&self) -> Vec3 {
        Vec3::from_fn(|k, _| self.axes[k].x[1])
    }

    /// The estimated accelerometer bias along the world axes, m/s².
    pub fn accel_bias(&self) -> Vec3 {
        Vec3::from_fn(|k, _| self.axes[k].x[2])
    }

    /// Standard deviation of the position estimate per axis, m.
    pub fn position_sigma(&self) -> Vec3 {
        Vec3::from_fn(|k, _| self.axes[k].p[(0, 0)].sqrt())
    }

    /// The normalised estimation error squared of position and velocity against the
    /// truth: Σ over axes of eᵀ P⁻¹ e with e = (p̂ − p, v̂ − v) and P the 2 × 2 block;
    /// χ²-distributed with 6 degrees of freedom when the filter is consistent.
    pub fn nees(&self, position: Vec3, velocity: Vec3) -> f64 {
        self.axes
            .iter()
            .enumerate()
            .map(|(k, ax)| {
                let e = nalgebra::Vector2::new(ax.x[0] - position[k], ax.x[1] - velocity[k]);
                let p =
                    nalgebra::Matrix2::new(ax.p[(0, 0)], ax.p[(0, 1)], ax.p[(1, 0)], ax.p[(1, 1)]);
                p.try_inverse()
                    .map_or(f64::INFINITY, |inv| e.dot(&(inv * e)))
            })
            .sum()
    }
}

#[cfg(test)]
mod tests;
