//! Extended state observer on the attitude (docs/design.md §3, "ESO"), per axis:
//!
//! ```text
//! dΘ̂ = Ω̂ + β1 e
//! dΩ̂ = F(Θ̂,Ω̂) + G U^Θ + D̂ + β2 e          e = Θ − Θ̂,  G = diag(1/J)
//! dD̂ = β3 e
//! ```
//!
//! with `theta_hat` = Θ̂, `omega_hat` = Ω̂, `d_hat` = D̂, `beta1..3` = β1..β3 and
//! `inertia` = J. D̂ is the estimate of the lumped disturbance D(t) of the rotational plant.
//!
//! Linearised error dynamics (F(Ω) − F(Ω̂) neglected), errors e1 = Θ − Θ̂, e2 = Ω − Ω̂,
//! e3 = D − D̂:  ė1 = e2 − β1 e1,  ė2 = e3 − β2 e1,  ė3 = Ḋ − β3 e1, with characteristic
//! polynomial s³ + β1 s² + β2 s + β3 ([`error_poles`]). The estimate follows
//! D̂/D = β3 / (s³ + β1 s² + β2 s + β3).
//!
//! With the paper's Table 2 gains β = (10, 100, 10) the poles are
//! −0.10101 and −4.9495 ± 8.6315 i. The real pole is slow: D̂ converges to a constant D
//! with a time constant of 1/0.10101 ≈ 9.90 s (the slow mode carries a residue of about
//! −1.01, so the error is ≈ 37 % of D after 9.9 s and ≈ 0.7 % after 49.5 s).
//! Against a sinusoidal D of frequency ω the residual |D − D̂|/|D| =
//! |s(s² + β1 s + β2)/(s³ + β1 s² + β2 s + β3)| at s = iω is 0.71 at 0.1 rad/s, 0.99 at
//! 0.5 rad/s and 1.005 at 1 rad/s: with these gains the ESO removes constant biases and
//! very slow drifts but not the sinusoidal part of a typical disturbance.

use nalgebra::Complex;
use serde::{Deserialize, Serialize};

use crate::Vec3;
use crate::dynamics::rotational_coupling;

/// The attitude ESO: its gains, the inertia it assumes and its state (Θ̂, Ω̂, D̂).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExtendedStateObserver {
    /// Gain β1 per axis, 1/s (paper: 10).
    pub beta1: Vec3,
    /// Gain β2 per axis, 1/s² (paper: 100).
    pub beta2: Vec3,
    /// Gain β3 per axis, 1/s³ (paper: 10).
    pub beta3: Vec3,
    /// Inertia (J_x, J_y, J_z) used in F and G, kg·m² (Table 1: (6.23e-3, 6.23e-3, 1.12e-3)).
    pub inertia: Vec3,
    /// Estimated Euler angles Θ̂, rad.
    pub theta_hat: Vec3,
    /// Estimated Euler-angle rates Ω̂, rad/s.
    pub omega_hat: Vec3,
    /// Estimated lumped disturbance D̂, rad/s².
    pub d_hat: Vec3,
}

impl ExtendedStateObserver {
    /// An observer with gains β1, β2, β3 (per axis), assuming `inertia` (kg·m²), started
    /// at the measured attitude `theta0` (rad) with Ω̂ = 0 and D̂ = 0.
    pub fn new(beta1: Vec3, beta2: Vec3, beta3: Vec3, inertia: Vec3, theta0: Vec3) -> Self {
        Self {
            beta1,
            beta2,
            beta3,
            inertia,
            theta_hat: theta0,
            omega_hat: Vec3::zeros(),
            d_hat: Vec3::zeros(),
        }
    }

    /// The paper's Table 2 gains β = (10, 100, 10) on every axis.
    pub fn paper(inertia: Vec3, theta0: Vec3) -> Self {
        let b = |x: f64| Vec3::new(x, x, x);
        Self::new(b(10.0), b(100.0), b(10.0), inertia, theta0)
    }

    /// The disturbance estimate D̂, rad/s².
    pub fn estimate(&self) -> Vec3 {
        self.d_hat
    }

    /// Advance the observer over one control period `dt` (s) with one RK4 step, holding
    /// the measured attitude `theta_meas` (rad) and the applied moments `u_theta`
    /// (N·m, after actuator limits) constant over the period.
    ///
    /// Call order per tick: compute the control from [`estimate`](Self::estimate), then
    /// call `step` with this tick's measurement and the moment about to be applied.
    pub fn step(&mut self, theta_meas: Vec3, u_theta: Vec3, dt: f64) {
        let x0 = [self.theta_hat, self.omega_hat, self.d_hat];
        let f = |x: &[Vec3; 3]| -> [Vec3; 3] {
            let [theta_hat, omega_hat, d_hat] = *x;
            let e = theta_meas - theta_hat;
            [
                omega_hat + self.beta1.component_mul(&e),
                rotational_coupling(omega_hat, self.inertia)
                    + u_theta.component_div(&self.inertia)
                    + d_hat
                    + self.beta2.component_mul(&e),
                self.beta3.component_mul(&e),
            ]
        };
        let [theta_hat, omega_hat, d_hat] = crate::dynamics::rk4::step(&x0, dt, |_, x| f(x));
        (self.theta_hat, self.omega_hat, self.d_hat) = (theta_hat, omega_hat, d_hat);
    }
}

/// The roots of the ESO's linearised error polynomial s³ + β1 s² + β2 s + β3, rad/s,
/// sorted slowest first (largest real part first, then by imaginary part).
///
/// Computed with Durand–Kerner iterations; imaginary parts below 1e-12 of the root's
/// size are set to zero so that real roots print as real. For the Table 2 gains
/// (10, 100, 10): [−0.10101, −4.9495 − 8.6315 i, −4.9495 + 8.6315 i].
pub fn error_poles(beta1: f64, beta2: f64, beta3: f64) -> [Complex<f64>; 3] {
    let p = |s: Complex<f64>| ((s + beta1) * s + beta2) * s + beta3;
    // Start on a spiral scaled to the Cauchy bound of the roots.
    let radius = 1.0 + beta1.abs().max(beta2.abs()).max(beta3.abs());
    let seed = Complex::new(0.4, 0.9);
    let mut z = [
        Complex::new(radius, 0.0),
        seed * radius,
        seed * seed * radius,
    ];
    for _ in 0..500 {
        let mut largest_update: f64 = 0.0;
        for i in 0..3 {
            let (j, k) = ((i + 1) % 3, (i + 2) % 3);
            let denominator = (z[i] - z[j]) * (z[i] - z[k]);
            if denominator.norm() == 0.0 {
                continue;
            }
            let update = p(z[i]) / denominator;
            z[i] -= update;
            largest_update = largest_update.max(update.norm());
        }
        if largest_update <= 1e-15 * radius {
            break;
        }
    }
    for r in &mut z {
        if r.im.abs() <= 1e-12 * r.norm().max(1e-300) {
            r.im = 0.0;
        }
    }
    z.sort_by(|a, b| b.re.total_cmp(&a.re).then(a.im.total_cmp(&b.im)));
    z
}

/// Time constant of the slowest ESO error mode, 1/|Re p_slow| in seconds (≈ 9.90 s for
/// Table 2's gains); infinite when a pole is not in the open left half-plane.
pub fn slowest_time_constant(beta1: f64, beta2: f64, beta3: f64) -> f64 {
    let slowest = error_poles(beta1, beta2, beta3)[0].re;
    if slowest < 0.0 {
        -1.0 / slowest
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poles_of_a_known_cubic() {
        // (s + 1)(s + 2)(s + 3) = s³ + 6 s² + 11 s + 6.
        let r = error_poles(6.0, 11.0, 6.0);
        for (root, expected) in r.iter().zip([-1.0, -2.0, -3.0]) {
            assert!((root - Complex::new(expected, 0.0)).norm() < 1e-12, "{r:?}");
        }
    }

    #[test]
    fn table2_poles_match_vieta_and_the_documented_values() {
        let (b1, b2, b3) = (10.0, 100.0, 10.0);
        let r = error_poles(b1, b2, b3);
        let sum = r[0] + r[1] + r[2];
        let pairs = r[0] * r[1] + r[0] * r[2] + r[1] * r[2];
        let product = r[0] * r[1] * r[2];
        assert!((sum - Complex::new(-b1, 0.0)).norm() < 1e-10);
        assert!((pairs - Complex::new(b2, 0.0)).norm() < 1e-10);
        assert!((product - Complex::new(-b3, 0.0)).norm() < 1e-10);
        // Slow real pole near −β3/β2 and a well-damped complex pair.
        assert_eq!(r[0].im, 0.0);
        assert!((r[0].re + 0.101_01).abs() < 1e-5, "{:?}", r[0]);
        assert!(
            (r[1].re + 4.9495).abs() < 1e-4 && (r[1].im + 8.6315).abs() < 1e-4,
            "{:?}",
            r[1]
        );
        assert_eq!(r[2], r[1].conj());
        let tau = slowest_time_constant(b1, b2, b3);
        assert!((tau - 9.900).abs() < 1e-3, "tau {tau}");
        assert!(slowest_time_constant(-1.0, 1.0, 1.0).is_infinite());
    }

    #[test]
    fn open_loop_observer_tracks_constant_disturbance_at_the_slow_pole() {
        // A body at rest under a constant D about one axis and zero moments: Θ = ½ D t²,
        // and F = 0 because only one rate is non-zero. The ESO sees only Θ; its estimate
        // error follows the linear error dynamics, so after 5τ it is ≈ 1.01 e⁻⁵ ≈ 0.7 %.
        let j = Vec3::new(6.23e-3, 6.23e-3, 1.12e-3);
        let dt = 0.002;
        let tau = slowest_time_constant(10.0, 100.0, 10.0);
        let n = (5.0 * tau / dt).round() as usize;
        for (axis, value) in [(0, 0.5), (1, -0.3), (2, 0.2)] {
            let mut d = Vec3::zeros();
            d[axis] = value;
            let mut eso = ExtendedStateObserver::paper(j, Vec3::zeros());
            for k in 0..n {
                let t = k as f64 * dt;
                eso.step(d * (0.5 * t * t), Vec3::zeros(), dt);
            }
            let rel = ((eso.estimate()[axis] - value) / value).abs();
            assert!(rel < 0.02, "axis {axis}: relative error {rel} after 5 tau");
            assert!(eso.estimate().norm() - eso.estimate()[axis].abs() < 1e-12);
        }
    }
}
