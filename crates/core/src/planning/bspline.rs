//! Clamped uniform B-spline of degree l (docs/design.md §4; the paper's
//! P_0(u) = Σ_m P_0^m ℜ_{m,l}(u)), with analytic first and second derivatives.
//!
//! With `n` control points the knot vector is
//! `[0; l+1], 1, 2, …, n−l−1, [n−l; l+1]`: integer knots, so the parameter u runs over
//! `[0, n − l]` and span `j` (u ∈ [j, j+1)) is shaped by control points `j..=j+l`.
//! Values come from de Boor's algorithm; derivatives from the derivative control
//! points `Q_i = l (P_{i+1} − P_i) / (t_{i+l+1} − t_{i+1})` (a spline of degree l−1 on
//! the knots without their first and last entry), applied twice for P''. The curve
//! passes through its first and last control point, and is C^{l−1} at the knots.

use serde::{Deserialize, Serialize};

use super::{PlanError, Result};
use crate::Vec3;

/// Smallest supported degree: l = 1 would make the velocity jump at every control point.
pub const MIN_DEGREE: usize = 2;
/// Largest supported degree.
pub const MAX_DEGREE: usize = 5;

/// A clamped B-spline curve in 3D (degree, knot vector, control points in m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BSpline {
    degree: usize,
    knots: Vec<f64>,
    control_points: Vec<[f64; 3]>,
}

/// Position and the first two parameter derivatives of a spline at one parameter u.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplinePoint {
    /// P(u), m.
    pub p: Vec3,
    /// P'(u) = dP/du, m per unit of u.
    pub d1: Vec3,
    /// P''(u) = d²P/du², m per unit of u squared.
    pub d2: Vec3,
}

impl BSpline {
    /// The clamped uniform spline of `degree` over `control_points` (m). Needs
    /// `MIN_DEGREE ≤ degree ≤ MAX_DEGREE` and at least `degree + 1` finite points.
    pub fn clamped_uniform(control_points: Vec<[f64; 3]>, degree: usize) -> Result<Self> {
        let n = control_points.len();
        if !(MIN_DEGREE..=MAX_DEGREE).contains(&degree) {
            return Err(PlanError::invalid(
                "leader.degree",
                format!("{degree} is outside the allowed range [{MIN_DEGREE}, {MAX_DEGREE}]"),
            ));
        }
        if n < degree + 1 {
            return Err(PlanError::invalid(
                "leader.waypoints",
                format!(
                    "a degree-{degree} spline needs at least {} control points, got {n}",
                    degree + 1
                ),
            ));
        }
        if control_points.iter().flatten().any(|c| !c.is_finite()) {
            return Err(PlanError::invalid(
                "leader.waypoints",
                "every coordinate must be finite",
            ));
        }
        let spans = n - degree;
        let mut knots = Vec::with_capacity(n + degree + 1);
        knots.extend(std::iter::repeat_n(0.0, degree + 1));
        knots.extend((1..spans).map(|k| k as f64));
        knots.extend(std::iter::repeat_n(spans as f64, degree + 1));
        Ok(Self {
            degree,
            knots,
            control_points,
        })
    }

    /// Checks the invariants of a spline that came from a file: degree in range, enough
    /// control points, a knot vector of the right length that is non-decreasing, clamped
    /// and finite, finite control points.
    pub fn check(&self) -> std::result::Result<(), String> {
        let (l, n) = (self.degree, self.control_points.len());
        if !(MIN_DEGREE..=MAX_DEGREE).contains(&l) {
            return Err(format!("degree {l} outside [{MIN_DEGREE}, {MAX_DEGREE}]"));
        }
        if n < l + 1 {
            return Err(format!("{n} control points for degree {l}"));
        }
        if self.knots.len() != n + l + 1 {
            return Err(format!(
                "{} knots for {n} control points of degree {l}",
                self.knots.len()
            ));
        }
        if self.knots.iter().any(|k| !k.is_finite())
            || self.control_points.iter().flatten().any(|c| !c.is_finite())
        {
            return Err("non-finite knot or control point".into());
        }
        if self.knots.windows(2).any(|w| w[1] < w[0]) {
            return Err("knots decrease".into());
        }
        let (first, last) = (self.knots[0], self.knots[n + l]);
        if self.knots[..=l].iter().any(|&k| k != first)
            || self.knots[n..].iter().any(|&k| k != last)
            || last <= first
        {
            return Err("knot vector is not clamped".into());
        }
        // Interior knots of multiplicity ≤ l keep every derivative denominator positive.
        if (1..n).any(|i| self.knots[i + l] <= self.knots[i]) {
            return Err("an interior knot has multiplicity above the degree".into());
        }
        Ok(())
    }

    /// Degree l.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// The knot vector (length = control points + degree + 1).
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// Control points, m.
    pub fn control_points(&self) -> &[[f64; 3]] {
        &self.control_points
    }

    /// First parameter value (0 for splines built here).
    pub fn u_min(&self) -> f64 {
        self.knots[self.degree]
    }

    /// Last parameter value (number of spans for splines built here).
    pub fn u_max(&self) -> f64 {
        self.knots[self.control_points.len()]
    }

    /// Number of knot spans of non-zero length.
    pub fn spans(&self) -> usize {
        (self.degree..self.control_points.len())
            .filter(|&k| self.knots[k + 1] > self.knots[k])
            .count()
    }

    /// The span index k (t_k ≤ u < t_{k+1}, l ≤ k ≤ n−1) containing u; u is clamped.
    fn span(&self, u: f64) -> usize {
        let (l, n) = (self.degree, self.control_points.len());
        // Largest k in [l, n-1] with knots[k] <= u.
        let k = self.knots[..n].partition_point(|&t| t <= u);
        k.saturating_sub(1).clamp(l, n - 1)
    }

    /// P(u), m (u clamped to the parameter range).
    pub fn eval(&self, u: f64) -> Vec3 {
        self.eval_derivs(u).p
    }

    /// P(u), P'(u), P''(u) (u clamped to the parameter range).
    pub fn eval_derivs(&self, u: f64) -> SplinePoint {
        let u = u.clamp(self.u_min(), self.u_max());
        let l = self.degree;
        let k = self.span(u);
        let mut local = [Vec3::zeros(); MAX_DEGREE + 1];
        for (j, slot) in local.iter_mut().take(l + 1).enumerate() {
            let c = self.control_points[k - l + j];
            *slot = Vec3::new(c[0], c[1], c[2]);
        }
        let p = de_boor(&self.knots, l, k, &local[..=l], u);
        // Derivative control points, local to span k: Q_{k-l+j}, j = 0..l.
        let knots1 = &self.knots[1..self.knots.len() - 1];
        let q = derivative_points(&self.knots, l, k, &local[..=l]);
        let d1 = de_boor(knots1, l - 1, k - 1, &q[..l], u);
        let d2 = if l >= 2 {
            let r = derivative_points(knots1, l - 1, k - 1, &q[..l]);
            let knots2 = &knots1[1..knots1.len() - 1];
            de_boor(knots2, l - 2, k - 2, &r[..l - 1], u)
        } else {
            Vec3::zeros()
        };
        SplinePoint { p, d1, d2 }
    }

    /// Upper bounds of |P'(u)| and |P''(u)| over the whole curve from the convex-hull
    /// property of the derivative splines: the largest derivative control point norms.
    pub fn derivative_hull_bounds(&self) -> (f64, f64) {
        let l = self.degree;
        let pts: Vec<Vec3> = self
            .control_points
            .iter()
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
        let q: Vec<Vec3> = (0..pts.len() - 1)
            .map(|i| {
                (pts[i + 1] - pts[i]) * (l as f64 / (self.knots[i + l + 1] - self.knots[i + 1]))
            })
            .collect();
        let m1 = q.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let m2 = if l >= 2 {
            (0..q.len() - 1)
                .map(|i| {
                    let dt = self.knots[i + l + 1] - self.knots[i + 2];
                    ((q[i + 1] - q[i]) * ((l - 1) as f64 / dt)).norm()
                })
                .fold(0.0, f64::max)
        } else {
            0.0
        };
        (m1, m2)
    }

    /// Upper bound of |P'(u)| over span `[t_k, t_{k+1})` (k = l..n−1): the largest
    /// derivative control point of that span.
    pub(crate) fn span_speed_bound(&self, k: usize) -> f64 {
        let l = self.degree;
        (k - l..k)
            .map(|i| {
                let a = self.control_points[i];
                let b = self.control_points[i + 1];
                let d = Vec3::new(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
                d.norm() * l as f64 / (self.knots[i + l + 1] - self.knots[i + 1])
            })
            .fold(0.0, f64::max)
    }

    /// The parameter intervals `[t_k, t_{k+1}]` of non-zero length, with their span index k.
    pub(crate) fn span_intervals(&self) -> impl Iterator<Item = (usize, f64, f64)> + '_ {
        (self.degree..self.control_points.len())
            .filter(|&k| self.knots[k + 1] > self.knots[k])
            .map(|k| (k, self.knots[k], self.knots[k + 1]))
    }
}

/// de Boor's algorithm for span `k` of a spline of degree `p` with knot vector `t`;
/// `d` holds the control points `k−p..=k`.
fn de_boor(t: &[f64], p: usize, k: usize, d: &[Vec3], u: f64) -> Vec3 {
    let mut d = {
        let mut a = [Vec3::zeros(); MAX_DEGREE + 1];
        a[..=p].copy_from_slice(&d[..=p]);
        a
    };
    for r in 1..=p {
        for j in (r..=p).rev() {
            let lo = t[j + k - p];
            let hi = t[j + 1 + k - r];
            let alpha = (u - lo) / (hi - lo);
            d[j] = d[j - 1] * (1.0 - alpha) + d[j] * alpha;
        }
    }
    d[p]
}

/// Local derivative control points for span `k` of a degree-`p` spline on knots `t`:
/// from `c = P_{k−p..=k}` gives `Q_{k−p..k}` (p points) of the degree-(p−1) derivative.
fn derivative_points(t: &[f64], p: usize, k: usize, c: &[Vec3]) -> [Vec3; MAX_DEGREE + 1] {
    let mut q = [Vec3::zeros(); MAX_DEGREE + 1];
    for j in 0..p {
        let i = k - p + j;
        q[j] = (c[j + 1] - c[j]) * (p as f64 / (t[i + p + 1] - t[i + 1]));
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        /// Property "clamped and C^{l−1}": for random control points and every degree,
        /// the curve starts at the first and ends at the last control point, and P and
        /// its derivatives up to order l−1 (at most 2) do not jump at the interior knots.
        #[test]
        fn ends_and_continuity_hold_for_random_splines(
            degree in MIN_DEGREE..=MAX_DEGREE,
            pts in proptest::collection::vec(proptest::array::uniform3(-10.0f64..10.0), 6..14),
        ) {
            let s = BSpline::clamped_uniform(pts.clone(), degree).unwrap();
            let (first, last) = (Vec3::from(pts[0]), Vec3::from(pts[pts.len() - 1]));
            prop_assert!((s.eval(s.u_min()) - first).norm() < 1e-12);
            prop_assert!((s.eval(s.u_max()) - last).norm() < 1e-12);
            let eps = 1e-9;
            for &k in &s.knots()[degree + 1..s.knots().len() - degree - 1] {
                let (a, b) = (s.eval_derivs(k - eps), s.eval_derivs(k + eps));
                prop_assert!((a.p - b.p).norm() < 1e-6);
                prop_assert!((a.d1 - b.d1).norm() < 1e-5, "P' jumps at {k}");
                if degree >= 3 {
                    prop_assert!((a.d2 - b.d2).norm() < 1e-4, "P'' jumps at {k}");
                }
            }
        }
    }

    fn zigzag() -> BSpline {
        let pts = vec![
            [0.0, 0.0, 1.0],
            [2.0, 0.5, 1.5],
            [3.0, 3.0, 2.0],
            [5.0, 2.0, 2.5],
            [6.0, 5.0, 2.0],
            [8.0, 6.0, 1.0],
            [9.0, 4.0, 3.0],
        ];
        BSpline::clamped_uniform(pts, 3).unwrap()
    }

    #[test]
    fn passes_through_its_end_points() {
        let s = zigzag();
        assert!((s.eval(0.0) - Vec3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
        assert!((s.eval(s.u_max()) - Vec3::new(9.0, 4.0, 3.0)).norm() < 1e-12);
        assert_eq!(s.u_max(), 4.0);
        assert_eq!(
            s.knots(),
            &[0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 4.0, 4.0, 4.0]
        );
    }

    #[test]
    fn derivatives_match_finite_differences() {
        for l in MIN_DEGREE..=MAX_DEGREE {
            let pts: Vec<[f64; 3]> = (0..9)
                .map(|i| {
                    let x = i as f64;
                    [x, (x * 1.3).sin() * 3.0, (x * 0.7).cos()]
                })
                .collect();
            let s = BSpline::clamped_uniform(pts, l).unwrap();
            let h = 1e-5;
            let mut u = 0.013;
            while u < s.u_max() - 0.01 {
                let e = s.eval_derivs(u);
                let fd1 = (s.eval(u + h) - s.eval(u - h)) / (2.0 * h);
                let fd2 = (s.eval_derivs(u + h).d1 - s.eval_derivs(u - h).d1) / (2.0 * h);
                assert!(
                    (e.d1 - fd1).norm() < 1e-6 * (1.0 + e.d1.norm()),
                    "l={l} u={u}"
                );
                assert!(
                    (e.d2 - fd2).norm() < 1e-5 * (1.0 + e.d2.norm()),
                    "l={l} u={u}"
                );
                u += 0.0937;
            }
        }
    }

    #[test]
    fn cubic_is_c2_at_the_knots() {
        let s = zigzag();
        let eps = 1e-9;
        for k in 1..4 {
            let u = k as f64;
            let a = s.eval_derivs(u - eps);
            let b = s.eval_derivs(u + eps);
            assert!((a.p - b.p).norm() < 1e-7);
            assert!((a.d1 - b.d1).norm() < 1e-7, "P' jumps at knot {k}");
            assert!((a.d2 - b.d2).norm() < 1e-6, "P'' jumps at knot {k}");
        }
    }

    #[test]
    fn hull_bounds_dominate_samples() {
        let s = zigzag();
        let (m1, m2) = s.derivative_hull_bounds();
        for i in 0..=4000 {
            let e = s.eval_derivs(s.u_max() * i as f64 / 4000.0);
            assert!(e.d1.norm() <= m1 + 1e-12);
            assert!(e.d2.norm() <= m2 + 1e-12);
        }
    }

    #[test]
    fn rejects_bad_degree_and_too_few_points() {
        let e = BSpline::clamped_uniform(vec![[0.0; 3]; 8], 9)
            .unwrap_err()
            .to_string();
        assert!(e.contains("leader.degree"), "{e}");
        let e = BSpline::clamped_uniform(vec![[0.0; 3]; 3], 3)
            .unwrap_err()
            .to_string();
        assert!(e.contains("leader.waypoints"), "{e}");
    }

    #[test]
    fn check_accepts_built_splines_and_rejects_broken_ones() {
        let s = zigzag();
        assert!(s.check().is_ok());
        let mut bad = s.clone();
        bad.knots.pop();
        assert!(bad.check().is_err());
        let mut bad = s;
        bad.knots[5] = 0.5;
        assert!(bad.check().is_err());
    }
}
