//! Attitude inner loop (docs/design.md §3, "Attitude law"): the command filter that produces
//! Θ^d, Θ̇^d, Θ̈^d and the backstepping law
//!
//! ```text
//! Θ̃ = Θ − Θ^d,   Ω^r = Θ̇^d − K1 Θ̃,   Ω̃ = Ω − Ω^r,   Ω̇^r = Θ̈^d − K1 (Ω − Θ̇^d)
//! U^Θ = G⁻¹ (−K1 Θ̃ − K2 Ω̃ − F(Θ,Ω) − D̂ + Ω̇^r),   G = diag(1/J)
//! ```
//!
//! with `k1` = K1^Θ, `k2` = K2^Θ, `inertia` = J and D̂ from the ESO (or 0 without it).
//! Ω̇^r is the exact time derivative of Ω^r (Θ̇ = Ω), so no finite difference is taken.
//!
//! Closed loop: substituting U^Θ into Ω̇ = F + G U^Θ + D gives, per axis,
//!
//! ```text
//! d/dt [Θ̃, Ω̃] = [[−K1, 1], [−K1, −K2]] [Θ̃, Ω̃] + [0, D − D̂]
//! ```
//!
//! with characteristic polynomial s² + (K1 + K2) s + K1 (1 + K2). For Table 2
//! (K1 = 100, K2 = 5) the poles are −6.065 and −98.935 rad/s, and a constant estimate
//! error δ = D − D̂ leaves a static attitude error Θ̃ = δ / (K1 (1 + K2)) = δ / 600.
//!
//! Note on the paper's proof: the law uses −K1 Θ̃ where textbook backstepping uses −Θ̃,
//! so with L_attitude = ½(Θ̃ᵀΘ̃ + Ω̃ᵀΩ̃) the derivative has an uncancelled cross term
//! (1 − K1) Θ̃ᵀΩ̃ and L_attitude is not monotone for Table 2's gains; the loop is still
//! exponentially stable (the poles above). The law is implemented as the paper writes it.

use serde::{Deserialize, Serialize};

use crate::Vec3;
use crate::dynamics::rotational_coupling;

/// The command filter's output after a step: Θ^d, Θ̇^d and Θ̈^d.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FilteredCommand {
    /// Filtered desired attitude Θ^d, rad.
    pub value: Vec3,
    /// Its rate Θ̇^d, rad/s.
    pub rate: Vec3,
    /// Its acceleration Θ̈^d, rad/s².
    pub accel: Vec3,
}

impl FilteredCommand {
    /// A constant command: value `theta_d` (rad), zero rate and acceleration.
    pub fn constant(theta_d: Vec3) -> Self {
        Self {
            value: theta_d,
            ..Self::default()
        }
    }
}

/// Second-order command filter per axis: ẍ_f = ωn² (x_cmd − x_f) − 2 ζ ωn ẋ_f.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CommandFilter {
    /// Natural frequency ωn, rad/s (e.g. 20; keep ωn · dt well below 2.8 for RK4 stability).
    pub wn: f64,
    /// Damping ratio ζ, dimensionless (e.g. 1.0, critically damped).
    pub zeta: f64,
    /// Filter state x_f = Θ^d, rad.
    pub x: Vec3,
    /// Filter state ẋ_f = Θ̇^d, rad/s.
    pub xd: Vec3,
}

impl CommandFilter {
    /// A filter with natural frequency `wn` (rad/s) and damping `zeta`, at rest at `x0` (rad).
    pub fn new(wn: f64, zeta: f64, x0: Vec3) -> Self {
        Self {
            wn,
            zeta,
            x: x0,
            xd: Vec3::zeros(),
        }
    }

    /// ẍ_f for the state (x, xd) and the command `cmd`.
    fn accel(&self, cmd: Vec3, x: Vec3, xd: Vec3) -> Vec3 {
        (cmd - x) * (self.wn * self.wn) - xd * (2.0 * self.zeta * self.wn)
    }

    /// Advance by `dt` (s) with one RK4 step, `cmd` (rad) held, and return Θ^d, Θ̇^d, Θ̈^d
    /// at the new state.
    pub fn step(&mut self, cmd: Vec3, dt: f64) -> FilteredCommand {
        debug_assert!(
            self.wn * dt < 2.5,
            "command filter too stiff for dt: wn·dt = {}",
            self.wn * dt
        );
        let [x, xd] = crate::dynamics::rk4::step(&[self.x, self.xd], dt, |_, s| {
            [s[1], self.accel(cmd, s[0], s[1])]
        });
        (self.x, self.xd) = (x, xd);
        FilteredCommand {
            value: self.x,
            rate: self.xd,
            accel: self.accel(cmd, self.x, self.xd),
        }
    }
}

/// The backstepping attitude law with gains K1^Θ, K2^Θ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BacksteppingAttitude {
    /// Gain K1^Θ per axis, 1/s (paper: 100).
    pub k1: Vec3,
    /// Gain K2^Θ per axis, 1/s (paper: 5).
    pub k2: Vec3,
    /// Inertia (J_x, J_y, J_z) used in F and G⁻¹, kg·m² (Table 1: (6.23e-3, 6.23e-3, 1.12e-3)).
    pub inertia: Vec3,
}

impl BacksteppingAttitude {
    /// The paper's Table 2 gains K1^Θ = diag(100), K2^Θ = diag(5) with the given inertia.
    pub fn paper(inertia: Vec3) -> Self {
        Self {
            k1: Vec3::new(100.0, 100.0, 100.0),
            k2: Vec3::new(5.0, 5.0, 5.0),
            inertia,
        }
    }

    /// The moments U^Θ (N·m) for the measured attitude `theta` (rad) and rates `omega`
    /// (rad/s), the filtered command `cmd` and the disturbance estimate `d_hat` (rad/s²;
    /// pass zero without an ESO).
    pub fn control(&self, theta: Vec3, omega: Vec3, cmd: &FilteredCommand, d_hat: Vec3) -> Vec3 {
        let theta_err = theta - cmd.value;
        let omega_r = cmd.rate - self.k1.component_mul(&theta_err);
        let omega_err = omega - omega_r;
        let omega_r_dot = cmd.accel - self.k1.component_mul(&(omega - cmd.rate));
        let angular_accel = -self.k1.component_mul(&theta_err)
            - self.k2.component_mul(&omega_err)
            - rotational_coupling(omega, self.inertia)
            - d_hat
            + omega_r_dot;
        // G⁻¹ = diag(J).
        angular_accel.component_mul(&self.inertia)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const J: Vec3 = Vec3::new(6.23e-3, 6.23e-3, 1.12e-3);

    #[test]
    fn filter_reaches_a_constant_command_with_zero_steady_state_error() {
        let target = Vec3::new(0.2, -0.1, 0.5);
        let mut f = CommandFilter::new(20.0, 1.0, Vec3::zeros());
        let mut out = FilteredCommand::default();
        for _ in 0..2000 {
            out = f.step(target, 0.002);
        }
        assert!((out.value - target).norm() < 1e-12, "{:?}", out.value);
        assert!(out.rate.norm() < 1e-10 && out.accel.norm() < 1e-8);
    }

    #[test]
    fn filter_rate_and_accel_match_finite_differences() {
        let dt = 1e-3;
        let mut f = CommandFilter::new(15.0, 0.7, Vec3::new(0.1, 0.0, -0.2));
        let cmd = Vec3::new(0.3, -0.2, 0.4);
        let outs: Vec<FilteredCommand> = (0..400).map(|_| f.step(cmd, dt)).collect();
        let mut worst_rate: f64 = 0.0;
        let mut worst_accel: f64 = 0.0;
        for k in 1..outs.len() - 1 {
            let fd_rate = (outs[k + 1].value - outs[k - 1].value) / (2.0 * dt);
            let fd_accel = (outs[k + 1].rate - outs[k - 1].rate) / (2.0 * dt);
            worst_rate = worst_rate.max((fd_rate - outs[k].rate).norm());
            worst_accel = worst_accel.max((fd_accel - outs[k].accel).norm());
        }
        // Central differences are O(dt²): rates reach ~2 rad/s and accelerations ~100 rad/s².
        assert!(worst_rate < 1e-3, "rate mismatch {worst_rate}");
        assert!(worst_accel < 2e-2, "accel mismatch {worst_accel}");
    }

    #[test]
    fn closed_loop_error_obeys_the_documented_matrix() {
        // At Θ̃ = 0.01, Ω = Θ̇^d (so Ω̃ = K1 Θ̃), the law must produce exactly the angular
        // acceleration that makes d/dt [Θ̃, Ω̃] = [[−K1, 1], [−K1, −K2]] [Θ̃, Ω̃] + [0, D − D̂].
        let law = BacksteppingAttitude::paper(J);
        let cmd = FilteredCommand {
            value: Vec3::new(0.1, 0.0, 0.0),
            rate: Vec3::new(0.2, 0.0, 0.0),
            accel: Vec3::new(1.0, 0.0, 0.0),
        };
        let theta = Vec3::new(0.11, 0.0, 0.0);
        let omega = cmd.rate;
        let u = law.control(theta, omega, &cmd, Vec3::zeros());
        let omega_dot = u.component_div(&J) + rotational_coupling(omega, J);
        let theta_err = 0.01;
        let omega_err = omega.x - (cmd.rate.x - 100.0 * theta_err);
        let omega_r_dot = cmd.accel.x - 100.0 * (omega.x - cmd.rate.x);
        let omega_err_dot = omega_dot.x - omega_r_dot;
        assert!((omega_err_dot - (-100.0 * theta_err - 5.0 * omega_err)).abs() < 1e-9);
    }
}
