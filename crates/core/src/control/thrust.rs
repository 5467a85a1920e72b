//! Thrust and attitude from the virtual control U^P (docs/design.md §3, "Thrust and attitude"):
//!
//! ```text
//! T^d = m √(u_x² + u_y² + (u_z+g)²)
//! φ^d = asin( clamp( m/T^d (u_x sψ^d − u_y cψ^d), −1, 1 ) )
//! θ^d = atan( (u_x cψ^d + u_y sψ^d) / (u_z+g) )
//! ```
//!
//! with `u` = U^P = (u_x, u_y, u_z) (m/s²), `psi_d` = ψ^d, `mass` = m, `gravity` = g.
//! It inverts the translational model: with T^d, φ^d, θ^d, ψ^d substituted,
//! `translational_accel` returns U^P exactly, as long as no limit below is active.
//!
//! Two limits the paper does not state, each resolved here:
//! - u_z + g ≤ 0 (a commanded downward acceleration beyond free fall) cannot be produced
//!   by a thrust that only pushes up. The vertical term is floored at
//!   [`MIN_LIFT_FRACTION`]·g, so the drone never commands inverted flight and
//!   θ^d never divides by zero.
//! - |φ^d|, |θ^d| are clamped to `tilt_max`. When a clamp acts the horizontal part of U^P
//!   is unreachable anyway; the thrust is then chosen to keep the vertical component
//!   T cφ cθ / m = u_z + g (altitude has priority over horizontal acceleration, so a
//!   saturated drone neither climbs nor sinks into its neighbours' layer).

use serde::{Deserialize, Serialize};

use crate::Vec3;

/// Floor on u_z + g as a fraction of g (0.05 g ≈ 0.49 m/s²): the least upward specific
/// thrust the mapping commands.
pub const MIN_LIFT_FRACTION: f64 = 0.05;

/// Desired thrust and roll/pitch produced by [`thrust_attitude`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ThrustAttitude {
    /// Desired collective thrust T^d, N (hover: m g ≈ 12.75), before actuator limits.
    pub thrust: f64,
    /// Desired roll φ^d, rad, |φ^d| ≤ tilt_max.
    pub phi: f64,
    /// Desired pitch θ^d, rad, |θ^d| ≤ tilt_max.
    pub theta: f64,
    /// Whether the lift floor or the tilt limit changed the command: then thrust and
    /// attitude do not deliver U^P (the thrust limit T_max is the caller's to apply).
    pub saturated: bool,
}

/// Map U^P (`u`, m/s², world frame) and the desired yaw ψ^d (`psi_d`, rad) to the desired
/// thrust (N) and roll/pitch (rad), for a drone of `mass` kg under `gravity` m/s²,
/// with roll and pitch limited to `tilt_max` rad (e.g. 0.6).
pub fn thrust_attitude(
    u: Vec3,
    psi_d: f64,
    mass: f64,
    gravity: f64,
    tilt_max: f64,
) -> ThrustAttitude {
    debug_assert!(mass > 0.0 && gravity >= 0.0 && tilt_max > 0.0);
    // Never ask for less than a small upward specific thrust (no inverted flight).
    let floored = u.z + gravity < MIN_LIFT_FRACTION * gravity;
    let lift = (u.z + gravity).max(MIN_LIFT_FRACTION * gravity);
    let thrust = mass * (u.x * u.x + u.y * u.y + lift * lift).sqrt();
    let (s_psi, c_psi) = psi_d.sin_cos();
    // sin φ^d = (m/T^d)(u_x sψ − u_y cψ); T^d = 0 only if U^P = (0, 0, −g) with g = 0.
    let sin_phi = if thrust > 0.0 {
        mass / thrust * (u.x * s_psi - u.y * c_psi)
    } else {
        0.0
    };
    let phi = sin_phi.clamp(-1.0, 1.0).asin();
    // lift ≥ 0.05 g > 0 keeps atan's argument finite; atan2 covers g = 0 as well.
    let theta = (u.x * c_psi + u.y * s_psi).atan2(lift);

    let phi_c = phi.max(-tilt_max).min(tilt_max);
    let theta_c = theta.max(-tilt_max).min(tilt_max);
    if phi_c == phi && theta_c == theta {
        return ThrustAttitude {
            thrust,
            phi,
            theta,
            saturated: floored,
        };
    }
    // Tilt saturated: keep the vertical component T cφ cθ / m = lift.
    let thrust = mass * lift / (phi_c.cos() * theta_c.cos());
    ThrustAttitude {
        thrust,
        phi: phi_c,
        theta: theta_c,
        saturated: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::translational_accel;
    use proptest::prelude::*;

    const M: f64 = 1.3;
    const G: f64 = 9.81;

    #[test]
    fn zero_command_is_level_hover() {
        let ta = thrust_attitude(Vec3::zeros(), 0.3, M, G, 0.6);
        assert!((ta.thrust - M * G).abs() < 1e-12);
        assert_eq!((ta.phi, ta.theta), (0.0, 0.0));
        assert!(!ta.saturated);
    }

    #[test]
    fn saturation_is_reported_when_the_command_is_not_delivered() {
        // Within the limits: delivered exactly, not saturated.
        let u = Vec3::new(1.0, -0.5, 0.3);
        let ta = thrust_attitude(u, 0.2, M, G, 0.6);
        assert!(!ta.saturated);
        let got = translational_accel(ta.thrust, M, G, Vec3::new(ta.phi, ta.theta, 0.2));
        assert!((got - u).norm() < 1e-12, "{got:?}");
        // Beyond the tilt limit (g·tan 0.1 rad ≈ 0.98 m/s² sideways at most).
        assert!(thrust_attitude(Vec3::new(3.0, 0.0, 0.0), 0.0, M, G, 0.1).saturated);
        // Below the lift floor.
        assert!(thrust_attitude(Vec3::new(0.0, 0.0, -2.0 * G), 0.0, M, G, 0.6).saturated);
    }

    #[test]
    fn downward_beyond_gravity_commands_minimal_upright_thrust() {
        let ta = thrust_attitude(Vec3::new(0.0, 0.0, -3.0 * G), 0.0, M, G, 0.6);
        assert!((ta.thrust - M * MIN_LIFT_FRACTION * G).abs() < 1e-12);
        assert_eq!((ta.phi, ta.theta), (0.0, 0.0));
        // With a horizontal component too: finite, within the tilt limit, no inversion.
        let ta = thrust_attitude(Vec3::new(4.0, -2.0, -2.0 * G), 0.0, M, G, 0.6);
        assert!(ta.thrust.is_finite() && ta.thrust > 0.0);
        assert!(ta.phi.abs() <= 0.6 && ta.theta.abs() <= 0.6);
        // Degenerate g = 0 and u = 0: no division by zero.
        let ta = thrust_attitude(Vec3::zeros(), 0.0, M, 0.0, 0.6);
        assert_eq!((ta.thrust, ta.phi, ta.theta), (0.0, 0.0, 0.0));
    }

    #[test]
    fn tilt_clamp_keeps_vertical_component() {
        let tilt_max = 0.3;
        let u = Vec3::new(15.0, 0.0, 1.0);
        let ta = thrust_attitude(u, 0.0, M, G, tilt_max);
        assert_eq!(ta.theta, tilt_max);
        let a = translational_accel(ta.thrust, M, G, Vec3::new(ta.phi, ta.theta, 0.0));
        assert!((a.z - u.z).abs() < 1e-12, "vertical accel {}", a.z);
        assert!(a.x > 0.0 && a.x < u.x);
    }

    proptest! {
        /// Property "the mapping inverts the translational model": for |U^P| < 5 m/s² and any
        /// ψ^d, the Euler-angle model driven by (T^d, φ^d, θ^d, ψ^d) accelerates at U^P.
        #[test]
        fn mapping_inverts_translational_model(
            ux in -2.8f64..2.8, uy in -2.8f64..2.8, uz in -2.8f64..2.8, psi in -3.2f64..3.2,
        ) {
            let u = Vec3::new(ux, uy, uz);
            let ta = thrust_attitude(u, psi, M, G, 1.5);
            let a = translational_accel(ta.thrust, M, G, Vec3::new(ta.phi, ta.theta, psi));
            prop_assert!((a - u).norm() < 1e-9, "u {:?} gives {:?}", u, a);
        }
    }
}
