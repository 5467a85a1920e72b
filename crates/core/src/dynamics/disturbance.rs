//! Disturbances acting on a quadrotor (docs/design.md §3).
//!
//! - [`AttitudeDisturbance`] is the paper's D(t) of the rotational plant
//!   `Ω̇ = F(Θ,Ω) + G U^Θ + D(t)`: per axis a constant `bias` plus
//!   `amplitude · sin(omega · t + phase)`, an angular acceleration in rad/s².
//! - [`OrnsteinUhlenbeck`] is a wind gust w (an acceleration, m/s², added to the
//!   translational plant `V̇ = … + w`) modelled as a stationary Ornstein–Uhlenbeck
//!   process per axis with standard deviation `sigma` and correlation time `tau`.
//!
//! Both are pure functions of their inputs: the gust's normal draws are supplied by
//! the caller (from the keyed RNG of `rng.rs`), so this module never draws randomness.

use serde::{Deserialize, Serialize};

use crate::{Vec3, trig};

/// Attitude disturbance D(t) = bias + amplitude ∘ sin(omega t + phase), per axis (φ, θ, ψ).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct AttitudeDisturbance {
    /// Constant part of D per axis, rad/s² (e.g. 0.5).
    pub bias: Vec3,
    /// Amplitude of the sinusoidal part per axis, rad/s² (e.g. 0.3).
    pub amplitude: Vec3,
    /// Angular frequency ω of the sinusoid, shared by the three axes, rad/s (e.g. 1.0).
    pub omega: f64,
    /// Phase of the sinusoid per axis, rad (seeded per drone, in [0, 2π)).
    pub phase: Vec3,
}

impl AttitudeDisturbance {
    /// No disturbance: D(t) = 0 for all t.
    pub fn none() -> Self {
        Self::default()
    }

    /// Whether D(t) is +0 at every t: a bias of +0.0 (its bits, so that skipping the
    /// sum keeps the sign of zero) and no amplitude.
    pub fn is_zero(&self) -> bool {
        self.bias.iter().all(|b| b.to_bits() == 0) && self.amplitude.iter().all(|a| *a == 0.0)
    }

    /// D(t), rad/s², at simulation time `t` (s): the [`DisturbanceWave`] at
    /// (sin ωt, cos ωt), so that the plant, which takes the sines of a period's stage
    /// times once for all drones, gets the same bits.
    pub fn at(&self, t: f64) -> Vec3 {
        self.wave().at(trig::sin_cos(self.omega * t))
    }

    /// The parts of D(t) that do not depend on time.
    pub fn wave(&self) -> DisturbanceWave {
        let (sx, cx) = trig::sin_cos(self.phase.x);
        let (sy, cy) = trig::sin_cos(self.phase.y);
        let (sz, cz) = trig::sin_cos(self.phase.z);
        DisturbanceWave {
            bias: self.bias,
            amplitude_cos: self.amplitude.component_mul(&Vec3::new(cx, cy, cz)),
            amplitude_sin: self.amplitude.component_mul(&Vec3::new(sx, sy, sz)),
            zero: self.is_zero(),
        }
    }
}

/// D(t) = bias + amplitude ∘ sin(ωt + φ) rewritten with sin(ωt + φ) =
/// sin ωt cos φ + cos ωt sin φ: bias + (amplitude ∘ cos φ) sin ωt + (amplitude ∘ sin φ)
/// cos ωt. Only sin ωt and cos ωt depend on time, and they are the same for every
/// drone (ω is the swarm's), so a period's sines are taken once per tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DisturbanceWave {
    /// Constant part of D per axis, rad/s².
    pub bias: Vec3,
    /// amplitude ∘ cos φ, rad/s².
    pub amplitude_cos: Vec3,
    /// amplitude ∘ sin φ, rad/s².
    pub amplitude_sin: Vec3,
    /// D is +0 at every t ([`AttitudeDisturbance::is_zero`]).
    pub zero: bool,
}

impl DisturbanceWave {
    /// D at a time whose (sin ωt, cos ωt) are `sin_cos`, rad/s².
    #[inline]
    pub fn at(&self, (s, c): (f64, f64)) -> Vec3 {
        if self.zero {
            // bias + 0 ∘ … is +0 with a +0 bias: skip the sum.
            return Vec3::zeros();
        }
        self.bias + (self.amplitude_cos * s + self.amplitude_sin * c)
    }
}

/// (sin ω t_j, cos ω t_j) at the stage times t_j of one period's RK4 substeps
/// ([`crate::dynamics::quadrotor::stage_time`]), filled once per tick for all drones.
#[derive(Debug, Clone, Default)]
pub struct StageWaves {
    values: Vec<(f64, f64)>,
}

impl StageWaves {
    /// Fill for ω = `omega` and the period [t, t + dt] in `substeps` substeps.
    pub fn fill(&mut self, omega: f64, t: f64, dt: f64, substeps: u32) {
        let n = substeps.max(1);
        let h = dt / f64::from(n);
        self.values.clear();
        self.values.extend(
            (0..=2 * n as usize)
                .map(|j| trig::sin_cos(omega * super::quadrotor::stage_time(t, h, j))),
        );
    }

    /// (sin, cos) of ω at stage time j.
    #[inline]
    pub fn get(&self, j: usize) -> (f64, f64) {
        self.values[j]
    }
}

/// Wind gust as a stationary Ornstein–Uhlenbeck process, independent per axis.
///
/// The process `dg = −g/τ dt + σ √(2/τ) dW` has stationary standard deviation σ and
/// autocorrelation `e^{−|Δt|/τ}`. [`OrnsteinUhlenbeck::step`] uses its exact
/// discretisation, so the statistics do not depend on the step `dt`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct OrnsteinUhlenbeck {
    /// Stationary standard deviation σ of the gust per axis (x, y, z world), m/s² (e.g. 0.5, 0.5, 0.2).
    pub sigma: Vec3,
    /// Correlation time τ, s (e.g. 2.0). τ ≤ 0 disables the gusts.
    pub tau: f64,
}

impl OrnsteinUhlenbeck {
    /// No gusts (σ = 0, τ = 0).
    pub fn none() -> Self {
        Self::default()
    }

    /// Whether this process produces any gust at all.
    pub fn is_active(&self) -> bool {
        self.tau > 0.0 && self.sigma != Vec3::zeros()
    }

    /// A draw from the stationary distribution, σ ∘ n, to start a gust without a
    /// transient. `normals` are three standard normal draws from the caller.
    pub fn stationary_sample(&self, normals: [f64; 3]) -> Vec3 {
        if !self.is_active() {
            return Vec3::zeros();
        }
        self.sigma.component_mul(&Vec3::from(normals))
    }

    /// Advance the gust `gust` (m/s²) by `dt` seconds with the exact discretisation
    /// `g ← g e^{−dt/τ} + σ √(1 − e^{−2dt/τ}) n`, where `normals` are three standard
    /// normal draws supplied by the caller.
    ///
    /// An inactive process (τ ≤ 0 or σ = 0) sets the gust to zero.
    pub fn step(&self, gust: &mut Vec3, normals: [f64; 3], dt: f64) {
        match self.factors(dt) {
            Some(f) => Self::step_with(&self.sigma, gust, normals, f),
            None => *gust = Vec3::zeros(),
        }
    }

    /// The step's factors for period `dt`, (e^{−dt/τ}, √(1 − e^{−2dt/τ})), which depend
    /// on dt and τ only (the plant computes them once, not per drone and tick); None
    /// when the process is inactive.
    pub fn factors(&self, dt: f64) -> Option<(f64, f64)> {
        debug_assert!(dt >= 0.0, "OU step with negative dt {dt}");
        if !self.is_active() {
            return None;
        }
        let decay = (-dt / self.tau).exp();
        // 1 − e^{−2dt/τ} written with exp_m1 so it stays accurate for dt ≪ τ.
        let diffusion = (-(-2.0 * dt / self.tau).exp_m1()).max(0.0).sqrt();
        Some((decay, diffusion))
    }

    /// [`OrnsteinUhlenbeck::step`] with its `factors` given: the same bits.
    pub fn step_with(
        sigma: &Vec3,
        gust: &mut Vec3,
        normals: [f64; 3],
        (decay, diffusion): (f64, f64),
    ) {
        let n = Vec3::from(normals);
        *gust = *gust * decay + sigma.component_mul(&n) * diffusion;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shortcuts_give_the_bits_of_the_full_formulas() {
        // A zero disturbance skips its sines: the full sum is +0 too.
        let zero = AttitudeDisturbance {
            bias: Vec3::zeros(),
            amplitude: Vec3::new(0.0, -0.0, 0.0),
            omega: 2.0,
            phase: Vec3::new(0.1, 4.0, 2.5),
        };
        assert!(zero.is_zero());
        for &t in &[0.0, 0.37, 1.9, 123.4] {
            let wave = Vec3::new(
                (zero.omega * t + zero.phase.x).sin(),
                (zero.omega * t + zero.phase.y).sin(),
                (zero.omega * t + zero.phase.z).sin(),
            );
            let full = zero.bias + zero.amplitude.component_mul(&wave);
            let fast = zero.at(t);
            for k in 0..3 {
                assert_eq!(fast[k].to_bits(), full[k].to_bits(), "t = {t}, axis {k}");
            }
        }
        // A −0 bias is not taken as zero (its sum could keep the sign).
        let negative = AttitudeDisturbance {
            bias: Vec3::new(-0.0, 0.0, 0.0),
            ..zero
        };
        assert!(!negative.is_zero());
        // The gust's precomputed factors step it to the same bits.
        let ou = OrnsteinUhlenbeck {
            sigma: Vec3::new(0.1, 0.2, 0.05),
            tau: 2.0,
        };
        let (mut a, mut b) = (Vec3::new(0.3, -0.1, 0.0), Vec3::new(0.3, -0.1, 0.0));
        let f = ou.factors(0.002).expect("active");
        for k in 0..100 {
            let n = [0.01 * k as f64, -0.5, 1.5];
            ou.step(&mut a, n, 0.002);
            OrnsteinUhlenbeck::step_with(&ou.sigma, &mut b, n, f);
            assert_eq!(a, b);
        }
        assert_eq!(OrnsteinUhlenbeck::none().factors(0.002), None);
    }

    #[test]
    fn attitude_disturbance_is_bias_plus_sinusoid() {
        let d = AttitudeDisturbance {
            bias: Vec3::new(0.5, -0.4, 0.1),
            amplitude: Vec3::new(0.3, 0.2, 0.0),
            omega: 2.0,
            phase: Vec3::new(0.0, std::f64::consts::FRAC_PI_2, 1.0),
        };
        let at0 = d.at(0.0);
        assert!((at0.x - 0.5).abs() < 1e-15);
        assert!((at0.y - (-0.4 + 0.2)).abs() < 1e-15);
        assert!((at0.z - 0.1).abs() < 1e-15);
        let t = 0.3;
        assert!((d.at(t).x - (0.5 + 0.3 * (2.0 * t).sin())).abs() < 1e-15);
        assert_eq!(AttitudeDisturbance::none().at(12.3), Vec3::zeros());
    }

    #[test]
    fn inactive_gust_stays_zero() {
        let mut g = Vec3::new(1.0, 2.0, 3.0);
        OrnsteinUhlenbeck {
            sigma: Vec3::new(1.0, 1.0, 1.0),
            tau: 0.0,
        }
        .step(&mut g, [1.0; 3], 0.01);
        assert_eq!(g, Vec3::zeros());
        OrnsteinUhlenbeck {
            sigma: Vec3::zeros(),
            tau: 2.0,
        }
        .step(&mut g, [1.0; 3], 0.01);
        assert_eq!(g, Vec3::zeros());
    }

    #[test]
    fn gust_decays_with_correlation_time_without_noise() {
        let ou = OrnsteinUhlenbeck {
            sigma: Vec3::new(1.0, 1.0, 1.0),
            tau: 2.0,
        };
        let mut g = Vec3::new(1.0, -2.0, 0.5);
        for _ in 0..1000 {
            ou.step(&mut g, [0.0; 3], 0.002);
        }
        // After t = 2 s = τ the mean has decayed by e^{-1}.
        let e = (-1.0f64).exp();
        assert!((g - Vec3::new(1.0, -2.0, 0.5) * e).norm() < 1e-12);
    }

    #[test]
    fn gust_variance_is_stationary_for_any_step() {
        // With g ~ N(0, σ²), one exact step keeps Var = σ² e^{-2dt/τ} + σ²(1 - e^{-2dt/τ}) = σ².
        let ou = OrnsteinUhlenbeck {
            sigma: Vec3::new(0.7, 0.7, 0.7),
            tau: 1.5,
        };
        for dt in [1e-4, 0.002, 0.5, 10.0] {
            let a = (-dt / ou.tau).exp();
            let b = (1.0 - (-2.0 * dt / ou.tau).exp()).sqrt() * 0.7;
            let var = 0.49 * a * a + b * b;
            assert!((var - 0.49).abs() < 1e-12, "dt {dt}: var {var}");
            // And the implementation uses exactly that gain for the noise.
            let mut g = Vec3::zeros();
            ou.step(&mut g, [1.0, 0.0, 0.0], dt);
            assert!((g.x - b).abs() < 1e-12 * b.max(1.0));
        }
    }
}
