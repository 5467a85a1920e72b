//! Closed-loop checks of the attitude inner loop: 6-DOF plant + command filter +
//! backstepping, with and without the ESO's D̂, under D(t) = bias + sinusoid.
//!
//! Contract checked: (1) without D̂ a constant D leaves the static error D/(K1(1+K2))
//! predicted by the closed-loop matrix of `attitude.rs`; (2) with the ESO in the loop, D̂
//! converges to a constant D at the rate of the slowest pole from `error_poles`
//! (≈ 37 % error left after one time constant τ ≈ 9.9 s, ≤ 2 % after 5τ); (3) under
//! bias + sinusoid the ESO lowers the RMS attitude error once it has converged, because
//! it removes the bias; (4) with Table 2's gains it does not reduce the error of a
//! 1 rad/s sinusoid (the ESO's bandwidth is ≈ 0.1 rad/s), which is asserted as well.

use super::{BacksteppingAttitude, CommandFilter, ExtendedStateObserver, slowest_time_constant};
use crate::Vec3;
use crate::dynamics::{
    Actuation, AttitudeDisturbance, BodyState, Model, Quadrotor, QuadrotorParams,
};

const DT: f64 = 0.002;

/// A constant attitude command (rad) away from level, on all three axes.
fn target() -> Vec3 {
    Vec3::new(0.1, -0.05, 0.2)
}

/// Per recorded tick: time after the step (s), Θ − target (rad), D̂ (rad/s²).
struct Trace {
    t: Vec<f64>,
    err: Vec<Vec3>,
    d_hat: Vec<Vec3>,
}

impl Trace {
    /// RMS of |Θ − target| over t ∈ [from, to].
    fn rms(&self, from: f64, to: f64) -> f64 {
        let (mut sum, mut n) = (0.0, 0.0);
        for (t, e) in self.t.iter().zip(&self.err) {
            if *t >= from && *t <= to {
                sum += e.norm_squared();
                n += 1.0;
            }
        }
        (sum / n).sqrt()
    }

    /// Index of the first sample at or after time `t`.
    fn at(&self, t: f64) -> usize {
        self.t
            .iter()
            .position(|&x| x >= t)
            .unwrap_or(self.t.len() - 1)
    }
}

/// Fly the attitude loop for `duration` s. With `use_eso` the law gets D̂, else D̂ = 0
/// (the observer still runs, so its estimate is recorded either way).
fn fly(disturbance: &AttitudeDisturbance, use_eso: bool, duration: f64) -> Trace {
    let params = QuadrotorParams::paper();
    let quad = Quadrotor {
        params,
        model: Model::EulerSixDof,
    };
    let mut s = BodyState::at_rest(Vec3::new(0.0, 0.0, 1000.0));
    let mut filter = CommandFilter::new(20.0, 1.0, s.theta);
    let law = BacksteppingAttitude::paper(params.inertia);
    let mut eso = ExtendedStateObserver::paper(params.inertia, s.theta);
    let n = (duration / DT).round() as u32;
    let mut trace = Trace {
        t: Vec::new(),
        err: Vec::new(),
        d_hat: Vec::new(),
    };
    for k in 0..n {
        let t = f64::from(k) * DT;
        let cmd = filter.step(target(), DT);
        let d_hat = if use_eso {
            eso.estimate()
        } else {
            Vec3::zeros()
        };
        let moments = law.control(s.theta, s.omega, &cmd, d_hat);
        // Hold altitude roughly so the run stays airborne; it does not affect attitude.
        let thrust = quad.hover_thrust() / (s.theta.x.cos() * s.theta.y.cos());
        let applied = quad.clamp(&Actuation {
            thrust,
            moments,
            accel: Vec3::zeros(),
        });
        eso.step(s.theta, applied.moments, DT);
        quad.step(&mut s, &applied, Vec3::zeros(), disturbance, t, DT, 4);
        trace.t.push(t + DT);
        trace.err.push(s.theta - target());
        trace.d_hat.push(eso.estimate());
    }
    trace
}

fn constant(bias: Vec3) -> AttitudeDisturbance {
    AttitudeDisturbance {
        bias,
        ..AttitudeDisturbance::none()
    }
}

fn bias_plus_sinusoid(bias: Vec3) -> AttitudeDisturbance {
    AttitudeDisturbance {
        bias,
        amplitude: Vec3::new(0.3, 0.3, 0.2),
        omega: 1.0,
        phase: Vec3::new(0.0, 1.0, 2.0),
    }
}

#[test]
fn without_estimate_a_constant_disturbance_leaves_the_predicted_static_error() {
    let d = Vec3::new(0.5, -0.3, 0.2);
    let trace = fly(&constant(d), false, 5.0);
    // Θ̃ = δ / (K1 (1 + K2)) = D / 600 (attitude.rs); the fast poles (−6.1, −98.9) have settled.
    let err = *trace.err.last().unwrap_or(&Vec3::zeros());
    for axis in 0..3 {
        let predicted = d[axis] / 600.0;
        assert!(
            ((err[axis] - predicted) / predicted).abs() < 0.01,
            "axis {axis}: {} vs {predicted}",
            err[axis]
        );
    }
}

#[test]
fn eso_estimate_converges_to_a_constant_disturbance_at_the_slow_pole() {
    let d = Vec3::new(0.5, -0.3, 0.2);
    let tau = slowest_time_constant(10.0, 100.0, 10.0); // ≈ 9.90 s
    let trace = fly(&constant(d), true, 5.0 * tau + DT);
    // After one τ: the slow mode (residue ≈ −1.01) leaves ≈ 1.01 e⁻¹ ≈ 37 % of D.
    let one_tau = trace.d_hat[trace.at(tau)];
    // After 5τ: ≈ 1.01 e⁻⁵ ≈ 0.7 %; tolerance 2 % of D per axis.
    let five_tau = trace.d_hat[trace.at(5.0 * tau)];
    for axis in 0..3 {
        let rel1 = ((one_tau[axis] - d[axis]) / d[axis]).abs();
        let rel5 = ((five_tau[axis] - d[axis]) / d[axis]).abs();
        assert!(
            (0.30..0.45).contains(&rel1),
            "axis {axis}: {rel1} left after one tau"
        );
        assert!(rel5 <= 0.02, "axis {axis}: {rel5} left after 5 tau");
    }
    // And the attitude error is then far below the no-ESO static error D/600.
    let err = trace.err[trace.at(5.0 * tau)];
    assert!(
        err.norm() < 0.05 * d.norm() / 600.0,
        "residual attitude error {err:?}"
    );
}

#[test]
fn eso_improves_tracking_under_bias_plus_sinusoid() {
    let dist = bias_plus_sinusoid(Vec3::new(0.5, -0.4, 0.3));
    let tau = slowest_time_constant(10.0, 100.0, 10.0);
    // Measure after the ESO has converged (5τ ≈ 50 s) over 5τ more.
    let (from, to) = (5.0 * tau, 10.0 * tau);
    let with = fly(&dist, true, to + DT).rms(from, to);
    let without = fly(&dist, false, to + DT).rms(from, to);
    eprintln!(
        "bias + 1 rad/s sinusoid, RMS |Θ − Θ^d| over [{from:.1}, {to:.1}] s: with ESO {with:.3e} rad, without {without:.3e} rad"
    );
    // Predicted: without ≈ √(|bias|² + |amplitude|²/2)/600 ≈ 1.30e-3 rad, with ≈ the sinusoid
    // part alone ≈ 5.5e-4 rad (measured 5.48e-4 vs 1.30e-3, ratio 0.42): the bias goes, the
    // sinusoid stays.
    assert!(
        with < 0.6 * without,
        "with ESO {with:e}, without {without:e}"
    );
}

#[test]
fn table2_eso_does_not_reject_a_one_rad_per_second_sinusoid() {
    // |D − D̂|/|D| ≈ 1.005 at 1 rad/s for β = (10, 100, 10) (eso.rs): the ESO leaves the
    // sinusoid in, even slightly amplified (measured RMS ratio 1.0055).
    let dist = bias_plus_sinusoid(Vec3::zeros());
    let tau = slowest_time_constant(10.0, 100.0, 10.0);
    let (from, to) = (5.0 * tau, 10.0 * tau);
    let with = fly(&dist, true, to + DT).rms(from, to);
    let without = fly(&dist, false, to + DT).rms(from, to);
    eprintln!("1 rad/s sinusoid only: with ESO {with:.3e} rad, without {without:.3e} rad");
    assert!(
        (1.0..1.015).contains(&(with / without)),
        "ratio {}",
        with / without
    );
}
