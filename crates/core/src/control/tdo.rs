//! Translational disturbance observer (docs/design.md §9, last bullet — an extension, not the
//! paper's): an extended state observer on the position loop, one per world axis, that
//! estimates the unmodelled acceleration w so the translational law can cancel it,
//! U^P ← U^P − ŵ.
//!
//! # Model and observer
//!
//! Per axis (x, y, z of the world frame), with the position p measured:
//!
//! ```text
//! ṗ = v,   v̇ = u + w,   ẇ = 0                      (plant as the observer assumes it)
//! e = p − p̂
//! dp̂ = v̂ + l1 e,   dv̂ = u + ŵ + l2 e,   dŵ = l3 e     (observer)
//! ```
//!
//! `p_hat` = p̂, `v_hat` = v̂, `w_hat` = ŵ, `l1..l3` = l1..l3. u is the commanded
//! acceleration in V̇ = u + w: the U^P of §3, or, when the thrust mapping's lift floor,
//! tilt limit or the thrust limit binds, the acceleration of the limited command (the
//! drone computes it; a command the drone cannot deliver is not wind, and counting it as
//! wind winds ŵ up). w lumps the wind of §3 with whatever the real loop does differently
//! from V̇ = u, chiefly the lag of the attitude loop between the commanded u and the
//! acceleration it delivers.
//!
//! # Gains and poles
//!
//! The errors ẽ = (p − p̂, v − v̂, w − ŵ) obey ẽ' = M ẽ (+ ẇ on the third row) with
//! M = [[−l1, 1, 0], [−l2, 0, 1], [−l3, 0, 0]], characteristic polynomial
//! s³ + l1 s² + l2 s + l3 ([`ObserverGains::poles`]). [`ObserverGains::from_bandwidth`]
//! sets l1 = 3ω_o, l2 = 3ω_o², l3 = ω_o³, i.e. (s + ω_o)³: all three poles at −ω_o.
//! Then ŵ/w = ω_o³/(s + ω_o)³, and after a step in w the error is
//! w e^(−ω_o t) (1 + ω_o t + (ω_o t)²/2): 1 % at ω_o t = 8.406. Measured at dt = 0.002 s
//! (test `w_hat_converges_…`): ω_o t = 8.408, 8.412, 8.416, 8.448 for ω_o = 1, 2, 4, 8 with
//! u = 0, at most 8.496 with a time-varying u (the held measurement lags by dt/2).
//!
//! # Discretisation
//!
//! eso.rs integrates the attitude ESO with one RK4 step per period, measurement and input
//! held. This observer is linear and time-invariant, so it is discretised exactly for
//! inputs held over the period (zero-order hold) instead: x̂* = (p, 0, −u) is an
//! equilibrium of the observer for held p and u (for any gains), hence over one period
//!
//! ```text
//! x̂(t + dt) = x̂* + Φ (x̂(t) − x̂*),   Φ = exp(M dt)     ([`ObserverGains::transition`])
//! ```
//!
//! Φ is computed by scaling and squaring of a degree-10 Taylor polynomial (units balanced
//! by a power-of-two similarity, scaled ‖M dt‖₁ ≤ 1/8, truncation < 3e-18), with +, −, ×
//! and ÷ on f64 only: no libm call, no fused multiply-add, so it is bit-identical on every IEEE
//! platform. It is cached per period: a step costs 18 ns (Φ alone 150 ns; release, 2 vCPU).
//! The eigenvalues of Φ are e^(−ω_o dt): the discrete observer is stable for every
//! dt > 0, and a step has no truncation error to reason about. For comparison, forward
//! Euler (I + M dt, eigenvalue 1 − ω_o dt, triple) is stable only for ω_o dt < 2, and
//! eso.rs's RK4 for ω_o dt < 2.785 — ω_o < 1000 and < 1392 rad/s at dt = 0.002 s, so
//! neither would bind here; exactness and cost decided.
//!
//! # Use in the translational law
//!
//! Tick k: measure p_k; u_k = U^P_k − ŵ_k (ŵ from the previous step); apply u_k; then
//! `step(p_k, u_k, dt)`. Give `step` the acceleration actually commanded — after the −ŵ
//! and after any limit: given the law's U^P before −ŵ, the observer would see its own
//! correction as disturbance and settle at ŵ = w/2. The z component is U^P_z as in §3
//! (V̇_z = U^P_z + w_z; the thrust mapping adds g itself), so no g is added here.
//!
//! # Choice of bandwidth
//!
//! Noise. Position noise enters ŵ through ω_o³ s²/(s + ω_o)³; for white noise of σ per
//! sample the RMS of ŵ is σ √(3 dt/16) ω_o^(5/2). With σ = 1 cm at dt = 0.002 s the tests
//! measure 1.98e-4, 5.32e-4, 1.08e-3, 6.17e-3 and 3.48e-2 m/s² for ω_o = 1, 1.5, 2, 4,
//! 8 rad/s, against K1 σ = 0.02 m/s² that the PD law (K1 = 2) injects itself: noise does
//! not bind below ω_o ≈ 5.
//!
//! Attitude lag. Model the delivered acceleration as U^P through
//! 6/(s+6) · 99/(s+99) · (40/(s+40))² (attitude poles −6 and −99 rad/s, the 40 rad/s
//! command filter) with K1 = 2, K2 = 2.5. By linear analysis the loop's phase margin is
//! 41° without the observer and 40°, 34°, 28°, 14°, 4° with ω_o = 1, 1.5, 2, 4, 8 (delay
//! margins 300, 260, 205, 86, 19 ms); its least damped pole has ζ = 0.61 without and
//! 0.66, 0.53, 0.39, 0.18, 0.05 with. Simulated on that model under a step of wind (test
//! `default_bandwidth_survives_the_attitude_lag`), the offset stays below 1 % of w/K1
//! from 9.8, 7.4, 6.1, 6.7 and 15.9 s. [`DEFAULT_BANDWIDTH`] = 1.5 rad/s, a quarter of
//! the attitude loop's slow pole: it costs 7° of phase margin, keeps ζ > 0.5 and a
//! quarter second of delay margin for what the linear model leaves out, and removes a
//! constant wind to 1 % in 5.6 s. ω_o = 2 settles a little faster at 28° margin; ω_o ≥ 4
//! rings.

use thiserror::Error;

use crate::Vec3;

/// Recommended observer bandwidth ω_o, rad/s (1.5): about a quarter of the attitude loop's
/// slow pole (−6 rad/s); see the module doc for the damping and noise figures behind it.
pub const DEFAULT_BANDWIDTH: f64 = 1.5;

/// Degree of the Taylor polynomial of exp(M dt / 2^s) in [`ObserverGains::transition`].
const TAYLOR_DEGREE: u32 = 10;
/// ‖M dt / 2^s‖₁ bound below which the Taylor polynomial is used; 0.125^11/11! < 3e-18.
const TAYLOR_NORM: f64 = 0.125;
/// Cap on the squarings, so a non-finite dt ends in NaN instead of looping.
const MAX_SQUARINGS: u32 = 64;

/// A 3×3 matrix, row-major.
type Mat3 = [[f64; 3]; 3];

const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Errors of building [`ObserverGains`].
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ObserverGainsError {
    /// The bandwidth is not a finite positive number.
    #[error("observer bandwidth ω_o = {omega_o} rad/s must be finite and > 0")]
    Bandwidth {
        /// The refused bandwidth, rad/s.
        omega_o: f64,
    },
}

/// Result of building [`ObserverGains`].
pub type Result<T> = std::result::Result<T, ObserverGainsError>;

/// Gains of the translational observer from its bandwidth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObserverGains {
    /// Position-error gain l1 on dp̂, 1/s (3ω_o: 4.5 at ω_o = 1.5).
    pub l1: f64,
    /// Position-error gain l2 on dv̂, 1/s² (3ω_o²: 6.75 at ω_o = 1.5).
    pub l2: f64,
    /// Position-error gain l3 on dŵ, 1/s³ (ω_o³: 3.375 at ω_o = 1.5).
    pub l3: f64,
}

impl ObserverGains {
    /// Gains placing all three error poles at −`omega_o` (rad/s): l1 = 3ω_o, l2 = 3ω_o²,
    /// l3 = ω_o³. A non-positive ω_o gives an unstable or blind observer; configuration
    /// code should use [`try_from_bandwidth`](Self::try_from_bandwidth).
    pub fn from_bandwidth(omega_o: f64) -> Self {
        debug_assert!(omega_o.is_finite() && omega_o > 0.0, "ω_o = {omega_o}");
        Self {
            l1: 3.0 * omega_o,
            l2: 3.0 * omega_o * omega_o,
            l3: omega_o * omega_o * omega_o,
        }
    }

    /// [`from_bandwidth`](Self::from_bandwidth), refusing a bandwidth that is not finite
    /// and positive.
    pub fn try_from_bandwidth(omega_o: f64) -> Result<Self> {
        if omega_o.is_finite() && omega_o > 0.0 {
            Ok(Self::from_bandwidth(omega_o))
        } else {
            Err(ObserverGainsError::Bandwidth { omega_o })
        }
    }

    /// The error dynamics' characteristic polynomial roots (complex as (re, im)) for
    /// documentation/tests: the roots of s³ + l1 s² + l2 s + l3, rad/s, slowest first
    /// (largest real part first, then by imaginary part).
    ///
    /// Cardano's formula on the depressed cubic; a triple root is ill-conditioned (a
    /// coefficient error ε moves it by ~ε^(1/3)), so for gains whose l's are not exact in
    /// f64 the three roots of `from_bandwidth` scatter by ~1e-5 ω_o around −ω_o. For ω_o a
    /// power of two the coefficients are exact and so are the roots.
    pub fn poles(&self) -> [(f64, f64); 3] {
        let (a, b, c) = (self.l1, self.l2, self.l3);
        // s = t − a/3 turns the cubic into t³ + p t + q.
        let shift = a / 3.0;
        let p = b - a * a / 3.0;
        let q = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c;
        let half_q = q / 2.0;
        let third_p = p / 3.0;
        let discriminant = half_q * half_q + third_p * third_p * third_p;
        let mut roots = if discriminant > 0.0 {
            // One real root and a complex pair; the sign choice avoids cancellation.
            let big = -half_q.signum() * (half_q.abs() + discriminant.sqrt()).cbrt();
            let small = if big == 0.0 { 0.0 } else { -third_p / big };
            let real = big + small;
            let im = 0.5 * 3.0_f64.sqrt() * (big - small).abs();
            [
                (real - shift, 0.0),
                (-0.5 * real - shift, -im),
                (-0.5 * real - shift, im),
            ]
        } else if p == 0.0 {
            // discriminant ≤ 0 with p = 0 forces q = 0: a triple root.
            [(-shift, 0.0); 3]
        } else {
            // Three real roots (p < 0 here).
            let r = 2.0 * (-third_p).sqrt();
            let cos_arg = (3.0 * q / (2.0 * p) * (-3.0 / p).sqrt()).clamp(-1.0, 1.0);
            let angle = cos_arg.acos() / 3.0;
            let k = std::f64::consts::TAU / 3.0;
            [
                (r * angle.cos() - shift, 0.0),
                (r * (angle - k).cos() - shift, 0.0),
                (r * (angle - 2.0 * k).cos() - shift, 0.0),
            ]
        };
        roots.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.total_cmp(&y.1)));
        roots
    }

    /// The transition matrix Φ = exp(M dt) of one period `dt` (s), row-major over
    /// (p̂, v̂, ŵ), with M = [[−l1, 1, 0], [−l2, 0, 1], [−l3, 0, 0]]: the exact zero-order-hold
    /// discretisation used by [`TranslationalObserver::step`]. Plain f64 arithmetic only
    /// (scaling and squaring of a degree-10 Taylor polynomial).
    pub fn transition(&self, dt: f64) -> [[f64; 3]; 3] {
        // Balance the units first: with S = diag(1, 1/c, 1/c²), M̃ = S M S⁻¹ has entries
        // M_ij c^(j−i), all of size ~ω_o for c ~ ω_o, where ‖M dt‖₁ is dominated by l3 dt
        // and would cost needless squarings. c is a power of two, so this is exact.
        let c = balancing_scale(self);
        let m = [
            [-self.l1, c, 0.0],
            [-self.l2 / c, 0.0, c],
            [-self.l3 / (c * c), 0.0, 0.0],
        ];
        // ‖M̃‖₁: the largest column sum of |M̃|.
        let mut norm = (m[0][0].abs() + m[1][0].abs() + m[2][0].abs()).max(c) * dt.abs();
        let mut scaled_dt = dt;
        let mut squarings = 0;
        // Halving is exact in binary, so the scaling adds no rounding.
        while (norm > TAYLOR_NORM || norm.is_nan()) && squarings < MAX_SQUARINGS {
            norm *= 0.5;
            scaled_dt *= 0.5;
            squarings += 1;
        }
        let a = m.map(|row| row.map(|x| x * scaled_dt));
        // Horner: e^A ≈ I + A (I + A/2 (I + A/3 (… (I + A/10)))).
        let mut phi = IDENTITY;
        for k in (1..=TAYLOR_DEGREE).rev() {
            let ap = mat_mul(&a, &phi);
            let k = f64::from(k);
            phi = add(&IDENTITY, &ap.map(|row| row.map(|x| x / k)));
        }
        for _ in 0..squarings {
            phi = mat_mul(&phi, &phi);
        }
        // Undo the balancing: Φ = S⁻¹ exp(M̃ dt) S, i.e. Φ_ij = Φ̃_ij c^(i−j).
        let unit = [1.0, c, c * c];
        std::array::from_fn(|i| std::array::from_fn(|j| phi[i][j] * unit[i] / unit[j]))
    }
}

/// A power of two near the observer's characteristic frequency (ω_o for the triple pole,
/// within a factor of 2), from the binary exponents of l1/4, √l2/2 and ∛l3.
fn balancing_scale(g: &ObserverGains) -> f64 {
    // floor(log2 |x|) for normal x; None for 0, subnormals and non-finite values.
    let exponent = |x: f64| {
        let biased = ((x.to_bits() >> 52) & 0x7ff) as i32;
        (biased != 0 && biased != 0x7ff).then_some(biased - 1023)
    };
    let k = [
        exponent(g.l1).map(|e| e - 2),
        exponent(g.l2).map(|e| e.div_euclid(2) - 1),
        exponent(g.l3).map(|e| e.div_euclid(3)),
    ]
    .into_iter()
    .flatten()
    .max()
    .unwrap_or(0)
    .clamp(-300, 300);
    f64::from_bits(((k + 1023) as u64) << 52)
}

fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    std::array::from_fn(|i| {
        std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j])
    })
}

fn add(a: &Mat3, b: &Mat3) -> Mat3 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] + b[i][j]))
}

/// One observer per axis (x, y, z), world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TranslationalObserver {
    /// Estimated position p̂, m, world frame.
    pub p_hat: Vec3,
    /// Estimated velocity v̂, m/s, world frame.
    pub v_hat: Vec3,
    /// Estimated unmodelled acceleration ŵ, m/s², world frame (0 at start).
    pub w_hat: Vec3,
    gains: ObserverGains,
    transition: TransitionCache,
}

/// Φ of the last period used, keyed by the period's bits: Φ is ~90 % of a step's cost and
/// the period rarely changes. Derived from the (private, fixed) gains, so equality of
/// observers ignores it.
#[derive(Debug, Clone, Copy)]
struct TransitionCache(Option<(u64, Mat3)>);

impl PartialEq for TransitionCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl TranslationalObserver {
    /// An observer with `gains`, started at the measured position `p0` (m) and velocity
    /// `v0` (m/s), with ŵ = 0.
    pub fn new(gains: ObserverGains, p0: Vec3, v0: Vec3) -> Self {
        Self {
            p_hat: p0,
            v_hat: v0,
            w_hat: Vec3::zeros(),
            gains,
            transition: TransitionCache(None),
        }
    }

    /// The gains the observer runs with.
    pub fn gains(&self) -> ObserverGains {
        self.gains
    }

    /// Advance one control period `dt` (s) with the measured position `p` (m, world frame)
    /// and the U^P `u` that was applied during the period (the acceleration command, m/s²,
    /// world frame: the same u as in v̇ = u + w, after −ŵ and after limits), both held over
    /// the period. Exact for held inputs; see the module doc.
    pub fn step(&mut self, p: Vec3, u: Vec3, dt: f64) {
        debug_assert!(dt.is_finite() && dt >= 0.0, "dt = {dt}");
        let phi = match self.transition.0 {
            Some((bits, phi)) if bits == dt.to_bits() => phi,
            _ => {
                let phi = self.gains.transition(dt);
                self.transition.0 = Some((dt.to_bits(), phi));
                phi
            }
        };
        for axis in 0..3 {
            // Deviation from the equilibrium (p, 0, −u) of the held-input observer.
            let d = [
                self.p_hat[axis] - p[axis],
                self.v_hat[axis],
                self.w_hat[axis] + u[axis],
            ];
            let row = |r: &[f64; 3]| r[0] * d[0] + r[1] * d[1] + r[2] * d[2];
            self.p_hat[axis] = p[axis] + row(&phi[0]);
            self.v_hat[axis] = row(&phi[1]);
            self.w_hat[axis] = row(&phi[2]) - u[axis];
        }
    }

    /// The estimate ŵ of the unmodelled acceleration, m/s², world frame; subtract it from
    /// U^P.
    pub fn estimate(&self) -> Vec3 {
        self.w_hat
    }
}

#[cfg(test)]
mod tests {
    //! Contract: the gains put all error poles at −ω_o; Φ is exp(M dt) (closed form and
    //! fine RK4 agree); ŵ converges to a constant w as e^(−ω_o t)(1 + ω_o t + (ω_o t)²/2);
    //! in closed loop the observer removes the PD law's w/K1 offset, also behind an
    //! attitude-loop lag at the default bandwidth; ŵ's noise follows σ √(3 dt/16) ω_o^(5/2).

    use super::*;
    use proptest::prelude::*;

    const DT: f64 = 0.002;
    const K1: f64 = 2.0;
    const K2: f64 = 2.5;

    fn wind() -> Vec3 {
        Vec3::new(0.5, -0.3, 0.1)
    }

    /// Exact point-mass step under an acceleration held over `dt`.
    fn point_mass(p: &mut Vec3, v: &mut Vec3, acc: Vec3, dt: f64) {
        *p += *v * dt + acc * (0.5 * dt * dt);
        *v += acc * dt;
    }

    /// splitmix64 with Box–Muller: a tiny seeded normal source for the noise test.
    struct Normal(crate::rng::SplitMix64);
    impl Normal {
        fn sample(&mut self) -> f64 {
            let u1 = 1.0 - self.0.uniform();
            let u2 = self.0.uniform();
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        }
    }

    /// Closed form of exp(M dt) for the triple pole: e^(−ω dt)(I + N dt + N² dt²/2),
    /// N = M + ω I (nilpotent, N³ = 0).
    fn closed_form(omega: f64, dt: f64) -> Mat3 {
        let g = ObserverGains::from_bandwidth(omega);
        let n = [
            [-g.l1 + omega, 1.0, 0.0],
            [-g.l2, omega, 1.0],
            [-g.l3, 0.0, omega],
        ];
        let n2 = mat_mul(&n, &n);
        let e = (-omega * dt).exp();
        std::array::from_fn(|i| {
            std::array::from_fn(|j| e * (IDENTITY[i][j] + n[i][j] * dt + n2[i][j] * dt * dt / 2.0))
        })
    }

    #[test]
    fn gains_place_all_poles_at_minus_omega() {
        for omega in [0.5, 1.0, 1.5, 2.0, 2.5, 4.0, 8.0, 0.1, 30.0] {
            let g = ObserverGains::from_bandwidth(omega);
            assert_eq!(
                (g.l1, g.l2, g.l3),
                (3.0 * omega, 3.0 * omega * omega, omega.powi(3))
            );
            for (re, im) in g.poles() {
                assert!(
                    (re + omega).abs() <= 1e-4 * omega,
                    "ω {omega}: {:?}",
                    g.poles()
                );
                assert!(im.abs() <= 1e-4 * omega, "ω {omega}: {:?}", g.poles());
            }
        }
        // Exact coefficients (ω a power of two) give exact roots.
        assert_eq!(ObserverGains::from_bandwidth(2.0).poles(), [(-2.0, 0.0); 3]);
        assert!(ObserverGains::try_from_bandwidth(0.0).is_err());
        assert!(ObserverGains::try_from_bandwidth(f64::NAN).is_err());
        assert_eq!(
            ObserverGains::try_from_bandwidth(1.5),
            Ok(ObserverGains::from_bandwidth(1.5))
        );
    }

    #[test]
    fn poles_of_known_cubics() {
        let close = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() + (a.1 - b.1).abs() < 1e-12;
        // (s + 1)(s + 2)(s + 3).
        let r = ObserverGains {
            l1: 6.0,
            l2: 11.0,
            l3: 6.0,
        }
        .poles();
        for (root, expected) in r.iter().zip([(-1.0, 0.0), (-2.0, 0.0), (-3.0, 0.0)]) {
            assert!(close(*root, expected), "{r:?}");
        }
        // (s + 1)(s² + 2 s + 5): −1 and −1 ± 2i.
        let r = ObserverGains {
            l1: 3.0,
            l2: 7.0,
            l3: 5.0,
        }
        .poles();
        for (root, expected) in r.iter().zip([(-1.0, -2.0), (-1.0, 0.0), (-1.0, 2.0)]) {
            assert!(close(*root, expected), "{r:?}");
        }
        // (s + 10)(s² + 0.2 s + 1).
        let r = ObserverGains {
            l1: 10.2,
            l2: 3.0,
            l3: 10.0,
        }
        .poles();
        let im = (1.0_f64 - 0.01).sqrt();
        for (root, expected) in r.iter().zip([(-0.1, -im), (-0.1, im), (-10.0, 0.0)]) {
            assert!(close(*root, expected), "{r:?}");
        }
    }

    #[test]
    fn transition_is_the_exact_zero_order_hold() {
        for (omega, dt) in [(2.0, DT), (1.5, DT), (8.0, DT), (3.0, 1.7), (50.0, 0.3)] {
            let phi = ObserverGains::from_bandwidth(omega).transition(dt);
            let exact = closed_form(omega, dt);
            for i in 0..3 {
                for j in 0..3 {
                    // Φ_ij has units ω^(i−j); compare the dimensionless entries.
                    let unit = omega.powi(i as i32 - j as i32);
                    let err = (phi[i][j] - exact[i][j]).abs() / unit;
                    assert!(err < 1e-12, "ω {omega} dt {dt} [{i}][{j}]: {err:e}");
                }
            }
        }
        assert_eq!(ObserverGains::from_bandwidth(2.0).transition(0.0), IDENTITY);
    }

    #[test]
    fn step_matches_fine_rk4_of_the_continuous_observer() {
        // Any gains, including a complex pair: the equilibrium form must hold for all.
        let gains = ObserverGains {
            l1: 3.0,
            l2: 7.0,
            l3: 5.0,
        };
        let (p, u) = (Vec3::new(1.0, -2.0, 0.5), Vec3::new(0.3, 0.0, -0.7));
        let mut obs =
            TranslationalObserver::new(gains, Vec3::new(0.9, -2.2, 0.4), Vec3::new(0.1, 0.2, -0.3));
        obs.w_hat = Vec3::new(0.05, -0.1, 0.2);
        let dt = 0.05;
        let mut x = [obs.p_hat, obs.v_hat, obs.w_hat];
        let f = |x: &[Vec3; 3]| {
            let e = p - x[0];
            [x[1] + e * gains.l1, u + x[2] + e * gains.l2, e * gains.l3]
        };
        let h = dt / 1000.0;
        for _ in 0..1000 {
            let add = |x: &[Vec3; 3], k: &[Vec3; 3], s: f64| {
                [x[0] + k[0] * s, x[1] + k[1] * s, x[2] + k[2] * s]
            };
            let k1 = f(&x);
            let k2 = f(&add(&x, &k1, h / 2.0));
            let k3 = f(&add(&x, &k2, h / 2.0));
            let k4 = f(&add(&x, &k3, h));
            x = std::array::from_fn(|i| {
                x[i] + (k1[i] + k2[i] * 2.0 + k3[i] * 2.0 + k4[i]) * (h / 6.0)
            });
        }
        obs.step(p, u, dt);
        for (got, want) in [obs.p_hat, obs.v_hat, obs.w_hat].iter().zip(x) {
            assert!((got - want).norm() < 1e-12, "{got} vs {want}");
        }
    }

    /// Time from which |ŵ − w| stays ≤ 1 % of |w| on every axis, s, for a drone under the
    /// wind and a known command (`varying_u`: a time-varying one, else 0).
    fn settling_time(omega: f64, varying_u: bool) -> f64 {
        let w = wind();
        let (mut p, mut v) = (Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.2, -0.1, 0.0));
        let mut obs = TranslationalObserver::new(ObserverGains::from_bandwidth(omega), p, v);
        let mut last_outside = 0.0;
        for k in 0..(20.0 / omega / DT).round() as usize {
            let t = k as f64 * DT;
            let u = if varying_u {
                Vec3::new(0.3 * t.sin(), 0.2 * (0.5 * t).cos(), -0.1)
            } else {
                Vec3::zeros()
            };
            obs.step(p, u, DT);
            point_mass(&mut p, &mut v, u + w, DT);
            // The observer now holds its estimate for t + DT.
            if (obs.estimate() - w).component_div(&w).amax() > 0.01 {
                last_outside = t + DT;
            }
        }
        last_outside + DT
    }

    #[test]
    fn w_hat_converges_to_a_constant_wind_within_ten_over_omega() {
        for omega in [1.0, DEFAULT_BANDWIDTH, 2.0, 4.0, 8.0] {
            for varying_u in [false, true] {
                let t = settling_time(omega, varying_u);
                eprintln!(
                    "ω_o {omega}, varying u {varying_u}: ŵ within 1 % of w from t = {t:.3} s \
                     (ω_o t = {:.3})",
                    t * omega
                );
                assert!(t <= 10.0 / omega, "ω_o {omega}: settled at {t} s");
                // Theory 8.406; the held measurement lags by dt/2, which against a
                // varying u reads as a small extra disturbance.
                assert!((t * omega - 8.406).abs() < 0.1, "ω_o t = {}", t * omega);
            }
        }
    }

    /// PD regulation to the origin on the point mass under the wind for `seconds`;
    /// `omega` None runs without the observer. Returns the final position.
    fn closed_loop(omega: Option<f64>, seconds: f64) -> Vec3 {
        let w = wind();
        let (mut p, mut v) = (Vec3::zeros(), Vec3::zeros());
        let mut obs =
            omega.map(|o| TranslationalObserver::new(ObserverGains::from_bandwidth(o), p, v));
        for _ in 0..(seconds / DT).round() as usize {
            let mut u = -p * K1 - v * K2;
            if let Some(obs) = &mut obs {
                u -= obs.estimate();
                obs.step(p, u, DT);
            }
            point_mass(&mut p, &mut v, u + w, DT);
        }
        p
    }

    #[test]
    fn observer_removes_the_pd_wind_offset() {
        let expected = wind() / K1;
        let without = closed_loop(None, 20.0);
        eprintln!("no observer: offset after 20 s = {without:?} (w/K1 = {expected:?})");
        assert!((without - expected).amax() < 1e-6 * expected.amax());
        for omega in [1.0, DEFAULT_BANDWIDTH, 2.0, 4.0, 8.0] {
            let with = closed_loop(Some(omega), 20.0);
            let rel = with.component_div(&expected).amax();
            eprintln!("ω_o {omega}: offset after 20 s = {with:?}, {rel:.2e} of w/K1");
            assert!(rel < 0.01, "ω_o {omega}: {rel}");
        }
    }

    #[test]
    fn w_hat_noise_follows_the_bandwidth() {
        let sigma = 0.01;
        for (omega, seed) in [
            (1.0, 11),
            (DEFAULT_BANDWIDTH, 12),
            (2.0, 13),
            (4.0, 14),
            (8.0, 15),
        ] {
            let w = wind();
            let p = Vec3::new(3.0, -4.0, 10.0);
            // u = −w holds the drone still, so p is constant and only the noise moves ŵ.
            let u = -w;
            let mut rng = Normal(crate::rng::SplitMix64(seed));
            let mut obs =
                TranslationalObserver::new(ObserverGains::from_bandwidth(omega), p, Vec3::zeros());
            obs.w_hat = w;
            let (warmup, steps) = ((20.0 / omega / DT) as usize, (300.0 / DT) as usize);
            let (mut sum_sq, mut n) = (0.0, 0.0);
            for k in 0..warmup + steps {
                let noise = Vec3::new(rng.sample(), rng.sample(), rng.sample()) * sigma;
                obs.step(p + noise, u, DT);
                if k >= warmup {
                    sum_sq += (obs.estimate() - w).norm_squared();
                    n += 3.0;
                }
            }
            let rms = (sum_sq / n).sqrt();
            let theory = sigma * (3.0 * DT / 16.0).sqrt() * omega.powf(2.5);
            eprintln!("ω_o {omega}: RMS(ŵ − w) = {rms:.3e} m/s² (theory {theory:.3e})");
            assert!(
                (rms / theory - 1.0).abs() < 0.1,
                "ω_o {omega}: {rms} vs {theory}"
            );
        }
    }

    /// The PD loop with the observer when the delivered acceleration lags U^P through
    /// 6/(s+6) · 99/(s+99) · (40/(s+40))² (attitude poles and command filter). Returns
    /// (peak |p_x|, time after which |p| stays below 1 % of |w/K1|, final |p|).
    fn lagged_loop(omega: Option<f64>, seconds: f64) -> (f64, f64, f64) {
        let w = wind();
        let poles = [6.0, 99.0, 40.0, 40.0];
        let sub = 10;
        let h = DT / f64::from(sub);
        let decay = poles.map(|a: f64| 1.0 - (-a * h).exp());
        let (mut p, mut v) = (Vec3::zeros(), Vec3::zeros());
        let mut stages = [Vec3::zeros(); 4];
        let mut obs =
            omega.map(|o| TranslationalObserver::new(ObserverGains::from_bandwidth(o), p, v));
        let (mut peak, mut last_outside) = (0.0_f64, 0.0);
        let limit = 0.01 * (w / K1).norm();
        let steps = (seconds / DT).round() as usize;
        for k in 0..steps {
            let mut u = -p * K1 - v * K2;
            if let Some(obs) = &mut obs {
                u -= obs.estimate();
                obs.step(p, u, DT);
            }
            for _ in 0..sub {
                let mut input = u;
                for (stage, d) in stages.iter_mut().zip(decay) {
                    *stage += (input - *stage) * d;
                    input = *stage;
                }
                point_mass(&mut p, &mut v, stages[3] + w, h);
            }
            peak = peak.max(p.x.abs());
            if p.norm() > limit {
                last_outside = (k + 1) as f64 * DT;
            }
        }
        (peak, last_outside, p.norm())
    }

    #[test]
    fn default_bandwidth_survives_the_attitude_lag() {
        let (peak, _, final_offset) = lagged_loop(None, 60.0);
        eprintln!("lagged, no observer: peak |p_x| {peak:.4} m, final |p| {final_offset:.4} m");
        for omega in [1.0, DEFAULT_BANDWIDTH, 2.0, 4.0, 8.0] {
            let (peak, settled, final_offset) = lagged_loop(Some(omega), 60.0);
            eprintln!(
                "lagged, ω_o {omega}: peak |p_x| {peak:.4} m, |p| < 1 % of |w/K1| from {settled:.2} s, final |p| {final_offset:.2e} m"
            );
            if omega == DEFAULT_BANDWIDTH {
                assert!(
                    settled < 30.0 && final_offset < 1e-6,
                    "{settled} s, {final_offset} m"
                );
            }
        }
    }

    #[test]
    fn cached_transition_follows_the_period() {
        let gains = ObserverGains::from_bandwidth(DEFAULT_BANDWIDTH);
        let (p, u) = (Vec3::new(0.1, -0.2, 0.3), Vec3::new(0.5, 0.0, -0.5));
        let mut cached = TranslationalObserver::new(gains, Vec3::zeros(), Vec3::zeros());
        let mut fresh = cached.clone();
        for dt in [DT, DT, 0.004, DT, 0.0] {
            cached.step(p, u, dt);
            // Rebuilt every period: an empty cache, so a freshly computed Φ.
            let mut f = TranslationalObserver::new(gains, fresh.p_hat, fresh.v_hat);
            f.w_hat = fresh.w_hat;
            f.step(p, u, dt);
            fresh = f;
            assert_eq!(cached, fresh);
            assert_eq!(
                cached.estimate().map(f64::to_bits),
                fresh.estimate().map(f64::to_bits)
            );
        }
    }

    #[test]
    fn step_is_deterministic() {
        let run = || {
            let mut obs = TranslationalObserver::new(
                ObserverGains::from_bandwidth(DEFAULT_BANDWIDTH),
                Vec3::zeros(),
                Vec3::zeros(),
            );
            let mut rng = Normal(crate::rng::SplitMix64(7));
            for _ in 0..1000 {
                let p = Vec3::new(rng.sample(), rng.sample(), rng.sample());
                obs.step(p, Vec3::new(0.1, 0.2, 0.3), DT);
            }
            obs.estimate().map(f64::to_bits)
        };
        assert_eq!(run(), run());
    }

    proptest! {
        /// Property: for any bandwidth and period, `transition` equals the closed form
        /// e^(−ω dt)(I + N dt + N² dt²/2) of the triple pole, entry by entry in units of
        /// ω^(i−j), and every entry is finite.
        #[test]
        fn transition_matches_the_closed_form(omega in 0.05f64..100.0, dt in 1e-4f64..1.0) {
            let phi = ObserverGains::from_bandwidth(omega).transition(dt);
            let exact = closed_form(omega, dt);
            for i in 0..3 {
                for j in 0..3 {
                    let unit = omega.powi(i as i32 - j as i32);
                    prop_assert!(phi[i][j].is_finite());
                    prop_assert!((phi[i][j] - exact[i][j]).abs() / unit < 1e-11,
                        "[{}][{}] {} vs {}", i, j, phi[i][j], exact[i][j]);
                }
            }
        }
    }
}
