//! Time parametrisation of the leader's B-spline (docs/design.md §4: "time-parametrised to
//! respect speed and acceleration limits").
//!
//! The map u(t) from seconds to the spline parameter is a chain of phases. Phase i
//! starts at time t_i and parameter u_i, lasts T_i, and blends the rate u̇ from r0_i to
//! r1_i with a half cosine; with τ = t − t_i ∈ [0, T_i] and w = π / T_i:
//!
//! ```text
//! u̇(t) = r0 + (r1 − r0) (1 − cos(w τ)) / 2
//! u(t)  = u_i + r0 τ + (r1 − r0) (τ − sin(w τ) / w) / 2
//! ü(t) = (r1 − r0) w sin(w τ) / 2
//! ```
//!
//! A cruise is a phase with r0 = r1. The first phase starts from rest (r0 = 0), the
//! last ends at rest (r1 = 0), each phase starts at the rate the previous one ended
//! with, t_{i+1} = t_i + T_i and u_{i+1} = u_i + (r0_i + r1_i) T_i / 2. ü is zero at
//! every phase boundary, so u̇ is C¹ and, on a C² spline, the leader's acceleration
//! P̈_0 = P''(u) u̇² + P'(u) ü has no jumps. Before the first phase u = 0, after the last
//! u = u_max, both at rest.
//!
//! Choosing the phases. On knot span j let M1_j ≥ max|P'| and M2_j ≥ max|P''|. The rate
//! cap c_j = min(v_max / M1_j, √(κ a_max / M2_j)) keeps |Ṗ_0| = |P'| u̇ ≤ v_max and
//! spends at most the share κ = ½ of a_max on |P''| u̇². Consecutive spans form
//! plateaus of one rate R_p ≤ min c_j; a change of rate from R to a slower r is a cosine
//! blend inside the faster plateau (rates in between stay under its caps), of duration
//! T = π (R − r) M1_p / (2 (1−κ) a_max), which keeps M1_p |ü| ≤ (1−κ) a_max, so
//! |P̈_0| ≤ a_max; it covers Δu = π M1_p (R² − r²) / (4 (1−κ) a_max). A plateau too short
//! for its blends is slowed until they fit, or merged with its slower neighbour.

use serde::{Deserialize, Serialize};

use super::bspline::BSpline;
use super::{PlanError, Result};

/// Samples per knot span used to measure max|P'| and max|P''|.
const SAMPLES_PER_SPAN: usize = 64;
/// Factor on the sampled maxima covering what falls between samples (the convex-hull
/// bound is used instead when it is smaller; it is a strict upper bound).
const SAMPLE_SAFETY: f64 = 1.02;
/// Share κ of a_max the centripetal term |P''| u̇² may take.
const KAPPA: f64 = 0.5;

/// One phase of the time map: the rate blends from `rate0` to `rate1` (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Phase {
    /// Start time t_i, s.
    pub t0: f64,
    /// Duration T_i, s (> 0).
    pub duration: f64,
    /// Spline parameter at the start, u_i.
    pub u0: f64,
    /// Rate u̇ at the start, 1/s.
    pub rate0: f64,
    /// Rate u̇ at the end, 1/s.
    pub rate1: f64,
}

impl Phase {
    fn eval(&self, t: f64) -> TimePoint {
        let tau = (t - self.t0).clamp(0.0, self.duration);
        let w = std::f64::consts::PI / self.duration;
        let dr = self.rate1 - self.rate0;
        TimePoint {
            u: self.u0 + self.rate0 * tau + 0.5 * dr * (tau - (w * tau).sin() / w),
            u_dot: self.rate0 + 0.5 * dr * (1.0 - (w * tau).cos()),
            u_ddot: 0.5 * dr * w * (w * tau).sin(),
        }
    }

    fn u_end(&self) -> f64 {
        self.u0 + 0.5 * (self.rate0 + self.rate1) * self.duration
    }
}

/// The time map u(t): phases of cosine rate blends (module docs give the formulas).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimeMap {
    /// Parameter value at the end of the path, u_max (spline parameter units).
    pub u_max: f64,
    /// The phases in time order.
    pub phases: Vec<Phase>,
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

/// A run of knot spans flown at one rate.
#[derive(Debug, Clone, Copy)]
struct Plateau {
    /// Length in u.
    len: f64,
    /// Rate R_p, 1/s.
    rate: f64,
    /// M1 over the plateau.
    m1: f64,
}

impl Plateau {
    /// Δu of a blend between `self.rate` and a slower `r` hosted here.
    fn blend_len(&self, r: f64, a_max: f64) -> f64 {
        std::f64::consts::PI * self.m1 * (self.rate * self.rate - r * r)
            / (4.0 * (1.0 - KAPPA) * a_max)
    }

    fn blend_time(&self, r: f64, a_max: f64) -> f64 {
        std::f64::consts::PI * (self.rate - r).abs() * self.m1 / (2.0 * (1.0 - KAPPA) * a_max)
    }
}

impl TimeMap {
    /// A map over `spline` with |Ṗ| ≤ `v_max` (m/s) and |P̈| ≤ `a_max` (m/s²) that
    /// slows down only where the curve needs it.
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
        let spans = span_maxima(spline);
        let u_max = spline.u_max() - spline.u_min();
        let m1_all = spans.iter().map(|s| s.1).fold(0.0, f64::max);
        if m1_all.is_nan() || m1_all <= 1e-12 || u_max.is_nan() || u_max <= 0.0 {
            return Err(PlanError::invalid(
                "leader.waypoints",
                "the path has zero length (all control points coincide)",
            ));
        }
        // Per-span caps; a span that does not move at all (M1 = 0) takes the largest cap.
        let caps: Vec<f64> = spans
            .iter()
            .map(|&(_, m1, m2)| cap(m1, m2, v_max, a_max))
            .collect();
        let finite_max = caps
            .iter()
            .copied()
            .filter(|c| c.is_finite())
            .fold(0.0, f64::max);
        let mut plateaus: Vec<Plateau> = spans
            .iter()
            .zip(&caps)
            .map(|(&(len, m1, _), &c)| Plateau {
                len,
                rate: if c.is_finite() { c } else { finite_max },
                m1,
            })
            .collect();
        merge_equal(&mut plateaus);
        if !settle(&mut plateaus, a_max) {
            // Did not settle (it always has in practice): one rate for the whole curve.
            let m1 = plateaus.iter().map(|p| p.m1).fold(0.0, f64::max);
            let rate = plateaus
                .iter()
                .map(|p| p.rate)
                .fold(f64::INFINITY, f64::min);
            plateaus = vec![Plateau {
                len: u_max,
                rate,
                m1,
            }];
            settle(&mut plateaus, a_max);
        }
        Ok(Self {
            u_max,
            phases: emit(&plateaus, a_max),
        })
    }

    /// Checks a map that came from a file: finite values, positive durations and
    /// non-negative rates, phases that follow each other without gaps, at rest at both
    /// ends, ending at `u_max`.
    pub fn check(&self) -> std::result::Result<(), String> {
        if !(self.u_max.is_finite() && self.u_max > 0.0) {
            return Err(format!("u_max {} must be finite and positive", self.u_max));
        }
        let (Some(first), Some(last)) = (self.phases.first(), self.phases.last()) else {
            return Err("time map without phases".into());
        };
        if first.t0 != 0.0 || first.u0 != 0.0 || first.rate0 != 0.0 || last.rate1 != 0.0 {
            return Err("time map does not start at t = 0, u = 0 at rest and end at rest".into());
        }
        for (i, p) in self.phases.iter().enumerate() {
            let finite = [p.t0, p.duration, p.u0, p.rate0, p.rate1]
                .iter()
                .all(|v| v.is_finite());
            if !finite || p.duration <= 0.0 || p.rate0 < 0.0 || p.rate1 < 0.0 {
                return Err(format!(
                    "phase {i} is not finite with a positive duration: {p:?}"
                ));
            }
            if let Some(n) = self.phases.get(i + 1) {
                let tol = 1e-9 * (1.0 + p.t0.abs() + p.u0.abs());
                if n.rate0 != p.rate1
                    || (n.t0 - (p.t0 + p.duration)).abs() > tol
                    || (n.u0 - p.u_end()).abs() > tol
                {
                    return Err(format!("phase {} does not continue phase {i}", i + 1));
                }
            }
        }
        if (last.u_end() - self.u_max).abs() > 1e-9 * self.u_max.max(1.0) {
            return Err(format!(
                "time map ends at u = {}, the spline at {}",
                last.u_end(),
                self.u_max
            ));
        }
        Ok(())
    }

    /// Total duration, s.
    pub fn duration(&self) -> f64 {
        self.phases.last().map_or(0.0, |p| p.t0 + p.duration)
    }

    /// u, u̇, ü at time `t` (s), at rest outside [0, duration].
    pub fn eval(&self, t: f64) -> TimePoint {
        if t.is_nan() || t <= 0.0 || self.phases.is_empty() {
            return TimePoint {
                u: 0.0,
                u_dot: 0.0,
                u_ddot: 0.0,
            };
        }
        if t >= self.duration() {
            return TimePoint {
                u: self.u_max,
                u_dot: 0.0,
                u_ddot: 0.0,
            };
        }
        let i = self.phases.partition_point(|p| p.t0 <= t).saturating_sub(1);
        let mut tp = self.phases[i].eval(t);
        tp.u = tp.u.clamp(0.0, self.u_max);
        tp
    }
}

fn cap(m1: f64, m2: f64, v_max: f64, a_max: f64) -> f64 {
    let cv = if m1 > 0.0 { v_max / m1 } else { f64::INFINITY };
    let ca = if m2 > 0.0 {
        (KAPPA * a_max / m2).sqrt()
    } else {
        f64::INFINITY
    };
    cv.min(ca)
}

/// Merges neighbouring plateaus of equal rate.
fn merge_equal(p: &mut Vec<Plateau>) {
    let mut out: Vec<Plateau> = Vec::with_capacity(p.len());
    for &q in p.iter() {
        match out.last_mut() {
            Some(last) if last.rate == q.rate => {
                last.len += q.len;
                last.m1 = last.m1.max(q.m1);
            }
            _ => out.push(q),
        }
    }
    *p = out;
}

/// Rates of the neighbours of plateau `i` (0 beyond the ends: the path starts and ends
/// at rest).
fn neighbours(p: &[Plateau], i: usize) -> (f64, f64) {
    let before = if i == 0 { 0.0 } else { p[i - 1].rate };
    let after = p.get(i + 1).map_or(0.0, |q| q.rate);
    (before, after)
}

/// Lowers and merges plateaus until every one holds the blends to its slower
/// neighbours. Returns false if it did not settle within its iteration budget.
fn settle(p: &mut Vec<Plateau>, a_max: f64) -> bool {
    let budget = 50 * p.len() + 100;
    for _ in 0..budget {
        let mut changed = false;
        for i in 0..p.len() {
            let (before, after) = neighbours(p, i);
            let q = p[i];
            let slower: Vec<f64> = [before, after]
                .into_iter()
                .filter(|&r| r < q.rate)
                .collect();
            let need: f64 = slower.iter().map(|&r| q.blend_len(r, a_max)).sum();
            if need <= q.len * (1.0 + 1e-12) {
                continue;
            }
            // Largest rate whose blends fit: Σ k (R² − r²) = len.
            let k = std::f64::consts::PI * q.m1 / (4.0 * (1.0 - KAPPA) * a_max);
            let sum_r2: f64 = slower.iter().map(|r| r * r).sum();
            let fit = ((q.len / k + sum_r2) / slower.len() as f64).sqrt();
            let floor = slower.iter().copied().fold(0.0, f64::max);
            if fit > floor {
                // Shave a hair off so rounding cannot leave the blends a bit too long.
                p[i].rate = fit * (1.0 - 1e-12);
            } else {
                p[i].rate = floor;
                merge_equal(p);
            }
            changed = true;
            break;
        }
        if !changed {
            return true;
        }
    }
    false
}

/// The phases of a settled chain of plateaus.
fn emit(p: &[Plateau], a_max: f64) -> Vec<Phase> {
    let mut phases = Vec::with_capacity(3 * p.len());
    let (mut t, mut u) = (0.0f64, 0.0f64);
    let mut push = |rate0: f64, rate1: f64, duration: f64, phases: &mut Vec<Phase>| {
        if duration > 0.0 {
            let ph = Phase {
                t0: t,
                duration,
                u0: u,
                rate0,
                rate1,
            };
            t += duration;
            u = ph.u_end();
            phases.push(ph);
        }
    };
    for (i, q) in p.iter().enumerate() {
        let (before, after) = neighbours(p, i);
        let mut cruise = q.len;
        if before < q.rate {
            push(before, q.rate, q.blend_time(before, a_max), &mut phases);
            cruise -= q.blend_len(before, a_max);
        }
        let out = if after < q.rate {
            q.blend_len(after, a_max)
        } else {
            0.0
        };
        cruise -= out;
        // A cruise shorter than rounding noise is dropped (its Δu is below 1e-9 of the plateau).
        if cruise > 1e-9 * q.len {
            push(q.rate, q.rate, cruise / q.rate, &mut phases);
        }
        if after < q.rate {
            push(q.rate, after, q.blend_time(after, a_max), &mut phases);
        }
    }
    phases
}

/// Per knot span: (length in u, M1 ≥ max|P'|, M2 ≥ max|P''|) from dense samples times a
/// safety factor, or the span's convex-hull bound of |P'| when that is smaller.
fn span_maxima(spline: &BSpline) -> Vec<(f64, f64, f64)> {
    spline
        .span_intervals()
        .map(|(k, a, b)| {
            let (mut s1, mut s2) = (0.0f64, 0.0f64);
            for i in 0..=SAMPLES_PER_SPAN {
                let u = a + (b - a) * i as f64 / SAMPLES_PER_SPAN as f64;
                // Just inside the span, so the one-sided values at both knots are seen.
                let e = spline.eval_derivs(u.clamp(a, b - (b - a) * 1e-12));
                s1 = s1.max(e.d1.norm());
                s2 = s2.max(e.d2.norm());
            }
            let hull1 = spline.span_speed_bound(k);
            (b - a, (s1 * SAMPLE_SAFETY).min(hull1), s2 * SAMPLE_SAFETY)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// Property "the limits hold": for random cubic splines and limits, the fitted
        /// map is consistent, starts and ends at rest, and |Ṗ| ≤ v_max and |P̈| ≤ a_max on
        /// 20 000 samples.
        #[test]
        fn limits_hold_for_random_splines(
            pts in proptest::collection::vec(proptest::array::uniform3(-20.0f64..20.0), 4..12),
            v in 0.3f64..6.0, a in 0.2f64..4.0,
        ) {
            let s = BSpline::clamped_uniform(pts, 3).unwrap();
            let m = TimeMap::fit(&s, v, a).unwrap();
            prop_assert!(m.check().is_ok(), "{:?}", m.check());
            let end = m.eval(m.duration());
            prop_assert!((end.u - m.u_max).abs() < 1e-9 && end.u_dot == 0.0);
            limits_hold(&s, &m, v, a);
        }
    }

    fn spline() -> BSpline {
        let pts = vec![
            [0.0, 0.0, 2.0],
            [4.0, 0.0, 2.0],
            [6.0, 3.0, 3.0],
            [6.0, 8.0, 3.0],
            [6.5, 8.5, 3.0],
            [7.0, 8.0, 3.0],
            [10.0, 9.0, 4.0],
            [24.0, 9.0, 4.0],
            [30.0, 9.0, 4.0],
        ];
        BSpline::clamped_uniform(pts, 3).unwrap()
    }

    fn limits_hold(s: &BSpline, m: &TimeMap, v_max: f64, a_max: f64) -> (f64, f64) {
        let n = 20_000;
        let (mut vm, mut am) = (0.0f64, 0.0f64);
        for i in 0..=n {
            let tp = m.eval(m.duration() * i as f64 / n as f64);
            let e = s.eval_derivs(tp.u);
            vm = vm.max((e.d1 * tp.u_dot).norm());
            am = am.max((e.d2 * (tp.u_dot * tp.u_dot) + e.d1 * tp.u_ddot).norm());
        }
        assert!(vm <= v_max * (1.0 + 1e-9), "speed {vm}");
        assert!(am <= a_max * (1.0 + 1e-9), "acceleration {am}");
        (vm, am)
    }

    #[test]
    fn map_is_continuous_and_covers_the_spline() {
        let m = TimeMap::fit(&spline(), 2.0, 1.0).unwrap();
        assert!(m.check().is_ok(), "{:?}", m.check());
        assert!(
            m.phases.len() > 3,
            "the sharp corner should get its own slow plateau"
        );
        let t_end = m.duration();
        assert_eq!(m.eval(-1.0).u, 0.0);
        assert!((m.eval(t_end).u - m.u_max).abs() < 1e-12);
        for ph in &m.phases[1..] {
            let tb = ph.t0;
            let (a, b) = (m.eval(tb - 1e-9), m.eval(tb + 1e-9));
            assert!((a.u - b.u).abs() < 1e-8);
            assert!((a.u_dot - b.u_dot).abs() < 1e-7);
            assert!((a.u_ddot - b.u_ddot).abs() < 1e-6);
        }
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
    fn limits_hold_and_the_straight_part_is_fast() {
        let s = spline();
        for (v, a) in [(2.0, 1.0), (5.0, 0.5), (0.5, 3.0)] {
            let m = TimeMap::fit(&s, v, a).unwrap();
            let (vm, _) = limits_hold(&s, &m, v, a);
            // 20 m of straight line: enough to reach v_max unless v²/a is large.
            if v * v / a < 10.0 {
                assert!(vm > 0.9 * v, "v_max {v}: peak speed only {vm}");
            }
        }
    }

    #[test]
    fn short_paths_never_reach_the_cap() {
        let s = BSpline::clamped_uniform(
            vec![[0.0; 3], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0], [0.3, 0.0, 0.0]],
            3,
        )
        .unwrap();
        let m = TimeMap::fit(&s, 10.0, 1.0).unwrap();
        assert!(m.check().is_ok());
        assert!(
            m.phases.iter().all(|p| p.rate0 != p.rate1),
            "no cruise: {:?}",
            m.phases
        );
        limits_hold(&s, &m, 10.0, 1.0);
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

    #[test]
    fn check_refuses_broken_maps() {
        let m = TimeMap::fit(&spline(), 2.0, 1.0).unwrap();
        let mut bad = m.clone();
        bad.phases[1].t0 += 0.5;
        assert!(bad.check().is_err());
        let mut bad = m.clone();
        bad.phases.last_mut().unwrap().rate1 = 0.1;
        assert!(bad.check().is_err());
        let mut bad = m;
        bad.u_max += 1.0;
        assert!(bad.check().is_err());
    }
}
