//! Repulsive artificial potential field (docs/design.md §3, "APF"):
//!
//! ```text
//! U_rep(d) = ½ η (1/(d−R_s) − 1/(R_d−R_s))²                    for R_s < d ≤ R_d, else 0
//! F_rep    = −∇_{P_i} U_rep = η (1/(d−R_s) − 1/(R_d−R_s)) (1/(d−R_s)²) (P_i − P_k)/d
//! ```
//!
//! with `eta` = η, `r_s` = R_s, `r_d` = R_d and d the distance from drone i to the nearest
//! point P_k of an obstacle or to another drone's centre. The unit vector
//! `away` = (P_i − P_k)/d points from the obstacle to the drone.
//!
//! Sign: the paper writes F = Σ ∂U_rep/∂P_i but then defines the force as −∇U_rep;
//! docs/design.md resolves this to F_rep = −∇U_rep, which points along `away` (it repels).
//!
//! Saturation: U_rep is undefined for d ≤ R_s and unbounded as d → R_s⁺. Every quantity
//! here is evaluated at d_eff = max(d, R_s + ε) with `epsilon` = ε_apf, so potential and
//! force stay finite and are flat inside R_s + ε, and the force magnitude is capped at
//! `force_max`. [`Repulsion::capped`] reports either saturation so that the plant can
//! record a safety violation.

use serde::{Deserialize, Serialize};

use crate::Vec3;

/// Parameters of the repulsive potential field.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RepulsiveField {
    /// Repulsion gain η, m³/s² so that the force is an acceleration (paper: 0.7).
    pub eta: f64,
    /// Safety radius R_s, metres (paper: 0.5).
    pub r_s: f64,
    /// Detection radius R_d > R_s, metres; no repulsion beyond it (paper: 3.0).
    pub r_d: f64,
    /// Saturation offset ε_apf > 0, metres: inside R_s + ε the field is evaluated at R_s + ε (0.01).
    pub epsilon: f64,
    /// Cap on the magnitude of one repulsion term, m/s² (20).
    pub force_max: f64,
}

/// One repulsion term of F_i^APF.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Repulsion {
    /// The repulsive acceleration, m/s², world frame, along `away`.
    pub force: Vec3,
    /// True when the term saturated: evaluated at or inside R_s + ε, or clipped by `force_max`.
    pub capped: bool,
}

impl RepulsiveField {
    /// The paper's Table 2 field (η = 0.7, R_s = 0.5 m, R_d = 3.0 m) with ε_apf = 0.01 m
    /// and a 20 m/s² cap (the latter two are not in the paper).
    pub fn paper() -> Self {
        Self {
            eta: 0.7,
            r_s: 0.5,
            r_d: 3.0,
            epsilon: 0.01,
            force_max: 20.0,
        }
    }

    /// The distance R_s + ε below which the field is saturated, metres.
    pub fn saturation_distance(&self) -> f64 {
        self.r_s + self.epsilon
    }

    /// 1/(d_eff − R_s) − 1/(R_d − R_s) and d_eff − R_s, for d ≤ R_d.
    fn terms(&self, d: f64) -> (f64, f64) {
        debug_assert!(
            self.epsilon > 0.0 && self.r_s >= 0.0 && self.saturation_distance() < self.r_d,
            "APF needs 0 ≤ R_s, ε > 0, R_s + ε < R_d: {self:?}"
        );
        let gap = d.max(self.saturation_distance()) - self.r_s;
        (1.0 / gap - 1.0 / (self.r_d - self.r_s), gap)
    }

    /// Whether `d` (m) is outside the detection range; a NaN distance counts as "not perceived".
    fn out_of_range(&self, d: f64) -> bool {
        d.is_nan() || d > self.r_d
    }

    /// U_rep(d), m²/s² (the potential whose negative gradient is the repulsive acceleration).
    ///
    /// 0 beyond R_d; for d ≤ R_s + ε the value at R_s + ε (finite).
    pub fn potential(&self, d: f64) -> f64 {
        if self.out_of_range(d) {
            return 0.0;
        }
        let (a, _) = self.terms(d);
        0.5 * self.eta * a * a
    }

    /// |F_rep(d)| = η (1/(d−R_s) − 1/(R_d−R_s)) / (d−R_s)², m/s², with d evaluated at
    /// max(d, R_s + ε), 0 beyond R_d, and never more than `force_max`.
    pub fn magnitude(&self, d: f64) -> f64 {
        self.raw_magnitude(d).min(self.force_max)
    }

    /// The magnitude before the `force_max` cap.
    fn raw_magnitude(&self, d: f64) -> f64 {
        if self.out_of_range(d) {
            return 0.0;
        }
        let (a, gap) = self.terms(d);
        self.eta * a / (gap * gap)
    }

    /// The repulsion from one obstacle point or drone at distance `d` (m); `away` is the
    /// unit vector from it to this drone. Coincident points (d = 0) have no direction:
    /// the caller passes the direction it chooses; a zero `away` gives zero force but
    /// `capped` still reports the violation.
    pub fn force(&self, d: f64, away: Vec3) -> Repulsion {
        if self.out_of_range(d) {
            return Repulsion::default();
        }
        let raw = self.raw_magnitude(d);
        let capped = d <= self.saturation_distance() || raw > self.force_max;
        Repulsion {
            force: away * raw.min(self.force_max),
            capped,
        }
    }

    /// F_i^APF: the sum of the repulsions of all `(d, away)` terms, in iteration order,
    /// and how many of them were capped.
    pub fn total(&self, terms: impl Iterator<Item = (f64, Vec3)>) -> (Vec3, u32) {
        let mut sum = Vec3::zeros();
        let mut capped = 0;
        for (d, away) in terms {
            let r = self.force(d, away);
            sum += r.force;
            capped += u32::from(r.capped);
        }
        (sum, capped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn uncapped() -> RepulsiveField {
        RepulsiveField {
            force_max: 1e15,
            ..RepulsiveField::paper()
        }
    }

    /// −∇_P U_rep(|P − P_k|) by central differences, P_k at the origin.
    fn minus_fd_gradient(field: &RepulsiveField, p: Vec3) -> Vec3 {
        let h = 1e-5 * (p.norm() - field.r_s);
        let mut g = Vec3::zeros();
        for axis in 0..3 {
            let mut e = Vec3::zeros();
            e[axis] = h;
            g[axis] =
                -(field.potential((p + e).norm()) - field.potential((p - e).norm())) / (2.0 * h);
        }
        g
    }

    #[test]
    fn force_is_minus_finite_difference_gradient() {
        let field = uncapped();
        let dir = Vec3::new(0.3, -0.5, 0.8).normalize();
        let lo = field.saturation_distance() + 1e-3;
        let hi = field.r_d - 1e-3;
        for k in 0..=400 {
            let d = lo + (hi - lo) * f64::from(k) / 400.0;
            let p = dir * d;
            let fd = minus_fd_gradient(&field, p);
            let r = field.force(d, dir);
            assert!(!r.capped, "d = {d}");
            let err = (r.force - fd).norm();
            assert!(
                err <= 1e-6 * r.force.norm() + 1e-12,
                "d = {d}: force {:?}, fd {:?}",
                r.force,
                fd
            );
            // It repels: along `away`.
            assert!(r.force.dot(&dir) > 0.0 || d >= field.r_d);
        }
    }

    #[test]
    fn zero_at_and_beyond_detection_radius() {
        let field = RepulsiveField::paper();
        assert_eq!(field.magnitude(field.r_d), 0.0);
        assert_eq!(field.potential(field.r_d), 0.0);
        for d in [3.0001, 4.0, 100.0, f64::INFINITY, f64::NAN] {
            assert_eq!(field.potential(d), 0.0);
            let r = field.force(d, Vec3::x());
            assert_eq!(r, Repulsion::default());
        }
    }

    #[test]
    fn finite_and_capped_at_and_inside_safety_radius() {
        let field = RepulsiveField::paper();
        let at_eps = field.potential(field.saturation_distance());
        for d in [field.r_s, 0.9 * field.r_s, 0.0] {
            let r = field.force(d, Vec3::z());
            assert!(r.capped, "d = {d}");
            assert!(r.force.iter().all(|x| x.is_finite()));
            assert_eq!(r.force, Vec3::z() * field.force_max);
            assert_eq!(field.potential(d), at_eps);
            assert!(at_eps.is_finite() && at_eps > 0.0);
        }
        // Even without the force_max clip, the saturation keeps it finite and flags it.
        let r = uncapped().force(0.0, Vec3::x());
        assert!(r.capped && r.force.x.is_finite() && r.force.x > 1e5);
    }

    #[test]
    fn total_sums_terms_and_counts_caps() {
        let field = RepulsiveField::paper();
        let terms = [
            (1.0, Vec3::x()),
            (0.2, -Vec3::x()),
            (5.0, Vec3::y()),
            (1.0, Vec3::y()),
        ];
        let (sum, capped) = field.total(terms.into_iter());
        let m1 = field.magnitude(1.0);
        assert!((sum - Vec3::new(m1 - field.force_max, m1, 0.0)).norm() < 1e-12);
        assert_eq!(capped, 1);
    }

    proptest! {
        /// Property "repulsion is bounded and never attracts": for any distance the force
        /// points along `away`, is finite, and is no larger than `force_max`.
        #[test]
        fn repulsion_is_bounded_and_repels(d in 0.0f64..5.0, x in -1.0f64..1.0, y in -1.0f64..1.0, z in 0.1f64..1.0) {
            let field = RepulsiveField::paper();
            let away = Vec3::new(x, y, z).normalize();
            let r = field.force(d, away);
            prop_assert!(r.force.iter().all(|c| c.is_finite()));
            prop_assert!(r.force.norm() <= field.force_max * (1.0 + 1e-12));
            prop_assert!(r.force.dot(&away) >= 0.0);
        }

        /// Property "closer means stronger": the magnitude and the potential never
        /// increase with the distance.
        #[test]
        fn magnitude_is_non_increasing(d in 0.0f64..4.0, step in 0.0f64..1.0) {
            let field = uncapped();
            prop_assert!(field.magnitude(d + step) <= field.magnitude(d));
            prop_assert!(field.potential(d + step) <= field.potential(d));
        }
    }
}
