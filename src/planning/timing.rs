//! Time parametrisation of the leader's B-spline (DESIGN.md §4: "time-parametrised to
//! respect speed and acceleration limits").
//!
//! A closed-form map u(t) from seconds to the spline parameter with a cosine ramp of
//! the rate u̇ from rest up to a cruise rate ċ, a cruise, and the mirror-image ramp down
//! to rest. With ramp time T_r, cruise time T_c, w = π / T_r, u_max = ċ (T_r + T_c) and
//! total duration T = 2 T_r + T_c:
//!
//! ```text
//! t ≤ 0:              u = 0,                               u̇ = 0,                 ü = 0
//! 0 < t < T_r:        u = ċ/2 (t − sin(w t)/w),            u̇ = ċ/2 (1 − cos(w t)), ü = ċ w/2 sin(w t)
//! T_r ≤ t ≤ T_r+T_c:  u = ċ T_r/2 + ċ (t − T_r),           u̇ = ċ,                 ü = 0
//! T_r+T_c < t < T:    τ = T − t, u = u_max − ċ/2 (τ − sin(w τ)/w),
//!                                                          u̇ = ċ/2 (1 − cos(w τ)), ü = −ċ w/2 sin(w τ)
//! t ≥ T:              u = u_max,                           u̇ = 0,                 ü = 0
//! ```
//!
//! u̇ is C¹ (ü is continuous and zero at both ends), so with a C² spline the leader's
//! acceleration P̈_0 = P''(u) u̇² + P'(u) ü has no jumps, and the leader starts and ends
//! at rest. With M1 ≥ max|P'| and M2 ≥ max|P''|:
//! |Ṗ_0| ≤ M1 ċ ≤ v_max and |P̈_0| ≤ M2 ċ² + M1 ċ w/2 ≤ a_max, which fixes
//! ċ = min(v_max / M1, √(a_max / (2 M2))) and T_r = π M1 ċ / (2 (a_max − M2 ċ²)).

use serde::{Deserialize, Serialize};

use super::bspline::BSpline;
use super::{PlanError, Result};

/// Samples per knot span used to measure max|P'| and max|P''|.
const SAMPLES_PER_SPAN: usize = 64;
/// Factor on the sampled maxima covering what falls between samples (the hull bound is
/// used instead when it is smaller; it is a strict upper bound).
const SAMPLE_SAFETY: f64 = 1.02;
/// Share of a_max the cruise's centripetal term M2 ċ² may take at most.
const CRUISE_ACCEL_SHARE: f64 = 0.5;

/// The cosine-ramp time map u(t) (module docs give the formulas).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimeMap {
    /// Parameter value at the end of the path, u_max (spline parameter units).
    pub u_max: f64,
    /// Cruise rate ċ, spline parameter units per second.
    pub cruise_rate: f64,
    /// Ramp time T_r of each of the two ramps, s.
    pub ramp_s: f64,
    /// Cruise time T_c, s (0 on short paths).
    pub cruise_s: f64,
}

/// u, u̇, ü at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimePoint {
    /// Spline parameter u(t).
    pub u: f64,
    /// u̇(t), 1/s.
    pub u_dot: f64,
    /// ü(t), 1/s².
    pub u_ddot: f64,
}

impl TimeMap {
    /// The fastest cosine-ramp map over `spline` with |Ṗ| ≤ `v_max` (m/s) and
    /// |P̈| ≤ `a_max` (m/s²).
    pub fn fit(spline: &BSpline, v_max: f64, a_max: f64) -> Result<Self> {
        if !(v_max.is_finite() && v_max > 0.0) {
            return Err(PlanError::invalid(
                "leader.v_max",
                format!("{v_max} must be finite and > 0 m/s"),
            ));
        }
        if !(a_max.is_finite() && a_max > 0.0) {
            return Err(PlanError::invalid(
                "leader.a_max",
                format!("{a_max} must be finite and > 0 m/s²"),
            ));
        }
        let (m1, m2) = derivative_maxima(spline);
        let u_max = spline.u_max() - spline.u_min();
        if m1.is_nan() || m1 <= 1e-12 || u_max.is_nan() || u_max <= 0.0 {
            return Err(PlanError::invalid(
                "leader.waypoints",
                "the path has zero length (all control points coincide)",
            ));
        }
        let rate_v = v_max / m1;
        let rate_a = if m2 > 0.0 {
            (CRUISE_ACCEL_SHARE * a_max / m2).sqrt()
        } else {
            f64::INFINITY
        };
        let mut rate = rate_v.min(rate_a);
        let mut ramp = std::f64::consts::PI * m1 * rate / (2.0 * (a_max - m2 * rate * rate));
        if rate * ramp > u_max {
            // Too short to reach the cruise rate: the largest rate whose two ramps exactly
            // cover the path, ċ² = 2 u_max a_max / (π M1 + 2 u_max M2), which keeps both bounds.
            rate = (2.0 * u_max * a_max / (std::f64::consts::PI * m1 + 2.0 * u_max * m2)).sqrt();
            ramp = u_max / rate;
            return Ok(Self {
                u_max,
                cruise_rate: rate,
                ramp_s: ramp,
                cruise_s: 0.0,
            });
        }
        let cruise = (u_max / rate - ramp).max(0.0);
        Ok(Self {
            u_max,
            cruise_rate: rate,
            ramp_s: ramp,
            cruise_s: cruise,
        })
    }

    /// Checks a map that came from a file: finite, positive rate and ramp, non-negative
    /// cruise, consistent with `u_max`.
    pub fn check(&self) -> std::result::Result<(), String> {
        let ok = [self.u_max, self.cruise_rate, self.ramp_s, self.cruise_s]
            .iter()
            .all(|v| v.is_finite())
            && self.u_max > 0.0
            && self.cruise_rate > 0.0
            && self.ramp_s > 0.0
            && self.cruise_s >= 0.0;
        if !ok {
            return Err(format!("time map {self:?} is not finite and positive"));
        }
        let covered = self.cruise_rate * (self.ramp_s + self.cruise_s);
        if (covered - self.u_max).abs() > 1e-9 * self.u_max.max(1.0) {
            return Err(format!(
                "time map covers u = {covered}, the spline ends at {}",
                self.u_max
            ));
        }
        Ok(())
    }

    /// Total duration T = 2 T_r + T_c, s.
    pub fn duration(&self) -> f64 {
        2.0 * self.ramp_s + self.cruise_s
    }

    /// u, u̇, ü at time `t` (s), clamped to rest outside [0, T].
    pub fn eval(&self, t: f64) -> TimePoint {
        let (c, tr, tc) = (self.cruise_rate, self.ramp_s, self.cruise_s);
        let total = self.duration();
        let w = std::f64::consts::PI / tr;
        if t.is_nan() || t <= 0.0 {
            return TimePoint {
                u: 0.0,
                u_dot: 0.0,
                u_ddot: 0.0,
            };
        }
        if t >= total {
            return TimePoint {
                u: self.u_max,
                u_dot: 0.0,
                u_ddot: 0.0,
            };
        }
        if t < tr {
            return TimePoint {
                u: 0.5 * c * (t - (w * t).sin() / w),
                u_dot: 0.5 * c * (1.0 - (w * t).cos()),
                u_ddot: 0.5 * c * w * (w * t).sin(),
            };
        }
        if t <= tr + tc {
            return TimePoint {
                u: 0.5 * c * tr + c * (t - tr),
                u_dot: c,
                u_ddot: 0.0,
            };
        }
        let tau = total - t;
        TimePoint {
            u: self.u_max - 0.5 * c * (tau - (w * tau).sin() / w),
            u_dot: 0.5 * c * (1.0 - (w * tau).cos()),
            u_ddot: -0.5 * c * w * (w * tau).sin(),
        }
    }
}

/// M1 ≥ max|P'| and M2 ≥ max|P''|: dense samples times a safety factor, or the
/// convex-hull bound when that is smaller (it is strict, the samples are not).
pub(crate) fn derivative_maxima(spline: &BSpline) -> (f64, f64) {
    let (mut s1, mut s2) = (0.0f64, 0.0f64);
    for (_, a, b) in spline.span_intervals() {
        for i in 0..=SAMPLES_PER_SPAN {
            let u = a + (b - a) * i as f64 / SAMPLES_PER_SPAN as f64;
            // Evaluate just inside the span so one-sided values at the knots are both seen.
            let u = u.clamp(a, b - (b - a) * 1e-12);
            let e = spline.eval_derivs(u);
            s1 = s1.max(e.d1.norm());
            s2 = s2.max(e.d2.norm());
        }
    }
    let (h1, h2) = spline.derivative_hull_bounds();
    ((s1 * SAMPLE_SAFETY).min(h1), (s2 * SAMPLE_SAFETY).min(h2))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spline() -> BSpline {
        let pts = vec![
            [0.0, 0.0, 2.0],
            [4.0, 0.0, 2.0],
            [6.0, 3.0, 3.0],
            [6.0, 8.0, 3.0],
            [10.0, 9.0, 4.0],
            [14.0, 9.0, 4.0],
        ];
        BSpline::clamped_uniform(pts, 3).unwrap()
    }

    #[test]
    fn map_is_continuous_and_covers_the_spline() {
        let m = TimeMap::fit(&spline(), 2.0, 1.0).unwrap();
        assert!(m.check().is_ok());
        let t_end = m.duration();
        assert_eq!(m.eval(-1.0).u, 0.0);
        assert!((m.eval(t_end).u - m.u_max).abs() < 1e-12);
        // Continuity of u, u̇, ü across the phase boundaries.
        for tb in [m.ramp_s, m.ramp_s + m.cruise_s] {
            let (a, b) = (m.eval(tb - 1e-9), m.eval(tb + 1e-9));
            assert!((a.u - b.u).abs() < 1e-8);
            assert!((a.u_dot - b.u_dot).abs() < 1e-7);
            assert!((a.u_ddot - b.u_ddot).abs() < 1e-6);
        }
        // ü is the derivative of u̇ (finite differences).
        let h = 1e-6;
        let mut t = 0.01;
        while t < t_end {
            let fd = (m.eval(t + h).u_dot - m.eval(t - h).u_dot) / (2.0 * h);
            assert!((fd - m.eval(t).u_ddot).abs() < 1e-5, "t={t}");
            let fd = (m.eval(t + h).u - m.eval(t - h).u) / (2.0 * h);
            assert!((fd - m.eval(t).u_dot).abs() < 1e-6, "t={t}");
            t += 0.173;
        }
    }

    #[test]
    fn short_paths_skip_the_cruise() {
        let s = BSpline::clamped_uniform(
            vec![[0.0; 3], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0], [0.3, 0.0, 0.0]],
            3,
        )
        .unwrap();
        let m = TimeMap::fit(&s, 10.0, 1.0).unwrap();
        assert_eq!(m.cruise_s, 0.0);
        assert!(m.check().is_ok());
    }

    #[test]
    fn rejects_zero_length_and_bad_limits() {
        let s = BSpline::clamped_uniform(vec![[1.0; 3]; 4], 3).unwrap();
        assert!(
            TimeMap::fit(&s, 1.0, 1.0)
                .unwrap_err()
                .to_string()
                .contains("leader.waypoints")
        );
        assert!(
            TimeMap::fit(&spline(), 0.0, 1.0)
                .unwrap_err()
                .to_string()
                .contains("leader.v_max")
        );
        assert!(
            TimeMap::fit(&spline(), 1.0, -1.0)
                .unwrap_err()
                .to_string()
                .contains("leader.a_max")
        );
    }
}
