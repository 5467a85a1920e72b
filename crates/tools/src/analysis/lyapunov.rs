//! The Lyapunov terms of docs/design.md §3, evaluated on a flight log:
//!
//! ```text
//! L_formation = ½ Σ_i (P̃_iᵀ K1^P P̃_i + Ṽ_iᵀ Ṽ_i) + Σ U_rep
//! L_attitude  = ½ Σ_i (Θ̃_iᵀ Θ̃_i + Ω̃_iᵀ Ω̃_i)
//! L_observer  = ½ Σ_i |X̃_i|²,   X̃_i = (Θ_i − Θ̂_i, Ω_i − Ω̂_i, D_i − D̂_i)
//! ```
//!
//! with P̃_i = P_i − P_i^d, Ṽ_i = V_i − Ṗ_i^d, Θ̃_i = Θ_i − Θ^d_i, Ω̃_i = Ω_i − Ω^r_i
//! (Θ^d, Ω^r, Θ̂, Ω̂, D̂ from the drone's telemetry, D from the plant), summed over the
//! live drones of a frame. Σ U_rep counts each pair of live drones once and each live
//! drone–obstacle pair once, with U_rep = [`RepulsiveField::potential`] of the distance
//! between centres or the signed clearance: that sum is the potential whose negative
//! gradient with respect to P_i is drone i's F^APF. It enters L_formation only for the
//! strategies that fly the APF; it is reported separately either way.
//!
//! L_attitude exists for the 6-DOF strategies, L_observer only with the ESO. None of
//! them is expected to decrease monotonically in a flight: the leader moves, the wind
//! and D(t) push, and (see `control::attitude`) with the paper's −K1^Θ Θ̃ law the
//! derivative of L_attitude keeps a cross term (1 − K1^Θ) Θ̃ᵀΩ̃ that no gain choice of
//! Table 2 dominates. [`TermStats`] measures how often and how much each term rises.

use std::fmt;

use serde::Serialize;

use super::data::RunData;
use super::report::attitude_error;
use swarmshow_core::Vec3;
use swarmshow_core::control::apf::RepulsiveField;
use swarmshow_core::dynamics::Model;
use swarmshow_core::geometry::v3;

/// The Lyapunov terms at every frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LyapunovSeries {
    /// Frame times, s.
    pub t_s: Vec<f64>,
    /// L_formation (including Σ U_rep when the strategy flies the APF).
    pub formation: Vec<f64>,
    /// Σ U_rep alone, m²/s² (whether or not the strategy flies the APF).
    pub repulsive: Vec<f64>,
    /// L_attitude (6-DOF strategies only).
    pub attitude: Option<Vec<f64>>,
    /// L_observer (strategies with the ESO only).
    pub observer: Option<Vec<f64>>,
}

/// ½ Σ (P̃ᵀ K1 P̃ + ṼᵀṼ) over the given drones' errors, with K1 = diag(`k1`).
pub fn formation_quadratic(k1: Vec3, errors: impl Iterator<Item = (Vec3, Vec3)>) -> f64 {
    errors
        .map(|(p, v)| 0.5 * (p.dot(&k1.component_mul(&p)) + v.dot(&v)))
        .sum()
}

/// ½ Σ (Θ̃ᵀΘ̃ + Ω̃ᵀΩ̃) over the given drones' (Θ̃, Ω̃).
pub fn attitude_term(errors: impl Iterator<Item = (Vec3, Vec3)>) -> f64 {
    errors
        .map(|(t, w)| 0.5 * (t.norm_squared() + w.norm_squared()))
        .sum()
}

/// ½ Σ |X̃|² over the given drones' X̃ = (Θ − Θ̂, Ω − Ω̂, D − D̂).
pub fn observer_term(errors: impl Iterator<Item = [Vec3; 3]>) -> f64 {
    errors
        .map(|x| 0.5 * x.iter().map(|e| e.norm_squared()).sum::<f64>())
        .sum()
}

fn field(data: &RunData) -> RepulsiveField {
    let a = &data.scenario.apf;
    RepulsiveField {
        eta: a.eta,
        r_s: a.r_s,
        r_d: a.r_d,
        epsilon: a.epsilon,
        force_max: a.force_max,
    }
}

/// Σ U_rep over the live pairs of frame `k`.
fn repulsive(data: &RunData, field: &RepulsiveField, k: usize) -> f64 {
    let live: Vec<usize> = data.live(k).collect();
    let mut sum = 0.0;
    for (a, &i) in live.iter().enumerate() {
        let p = data.position(k, i);
        for &j in &live[a + 1..] {
            sum += field.potential((p - data.position(k, j)).norm());
        }
        for o in &data.scenario.obstacles {
            sum += field.potential(o.signed_distance(p));
        }
    }
    sum
}

/// The three terms at every frame of a flight.
pub fn series(data: &RunData) -> LyapunovSeries {
    let strategy = data.scenario.control.strategy;
    let k1 = v3(data.scenario.control.k1_p);
    let field = field(data);
    let frames = data.frames();
    let mut s = LyapunovSeries {
        t_s: Vec::with_capacity(frames.len()),
        formation: Vec::with_capacity(frames.len()),
        repulsive: Vec::with_capacity(frames.len()),
        attitude: (strategy.model() == Model::EulerSixDof).then(Vec::new),
        observer: strategy.uses_eso().then(Vec::new),
    };
    for (k, frame) in frames.iter().enumerate() {
        s.t_s.push(data.time(k));
        let quad = formation_quadratic(k1, data.live(k).map(|i| data.tracking_error(k, i)));
        let rep = repulsive(data, &field, k);
        s.formation
            .push(quad + if strategy.uses_apf() { rep } else { 0.0 });
        s.repulsive.push(rep);
        if let Some(att) = s.attitude.as_mut() {
            att.push(attitude_term(data.live(k).map(|i| {
                let omega_r = Vec3::from(frame.commands[i].telemetry.omega_r);
                (attitude_error(data, k, i), data.attitude(k, i).1 - omega_r)
            })));
        }
        if let Some(obs) = s.observer.as_mut() {
            obs.push(observer_term(data.live(k).map(|i| {
                let t = &frame.commands[i].telemetry;
                let (theta, omega) = data.attitude(k, i);
                [
                    theta - Vec3::from(t.theta_hat),
                    omega - Vec3::from(t.omega_hat),
                    Vec3::from(frame.disturbance[i]) - Vec3::from(t.d_hat),
                ]
            })));
        }
    }
    s
}

/// How one Lyapunov term behaved over a flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TermStats {
    /// Value at the first frame.
    pub initial: f64,
    /// Value at the last frame.
    pub last: f64,
    /// Largest value.
    pub max: f64,
    /// When the largest value occurred, s.
    pub max_t_s: f64,
    /// Mean over the frames after the settling time (none if the run is shorter).
    pub settled_mean: Option<f64>,
    /// Frame-to-frame intervals over which the term rose.
    pub rises: usize,
    /// Frame-to-frame intervals in all.
    pub intervals: usize,
    /// Largest rise over one interval.
    pub largest_rise: f64,
    /// When that rise ended, s.
    pub largest_rise_t_s: f64,
    /// True when the term never rose: it was non-increasing over the whole flight.
    pub non_increasing: bool,
}

impl TermStats {
    /// Statistics of the values `l` at times `t_s` (s), with the settled window from
    /// `settle_s`. A rise is an increase larger than 1e-12 relative to the value (so
    /// rounding noise on a constant does not count). `None` for an empty series.
    pub fn of(t_s: &[f64], l: &[f64], settle_s: f64) -> Option<Self> {
        let (&initial, &last) = (l.first()?, l.last()?);
        let mut s = Self {
            initial,
            last,
            max: initial,
            max_t_s: t_s[0],
            settled_mean: None,
            rises: 0,
            intervals: l.len() - 1,
            largest_rise: 0.0,
            largest_rise_t_s: t_s[0],
            non_increasing: true,
        };
        for k in 1..l.len() {
            if l[k] > s.max || l[k].is_nan() {
                s.max = l[k];
                s.max_t_s = t_s[k];
            }
            let rise = l[k] - l[k - 1];
            if rise > 1e-12 * l[k - 1].abs().max(1e-300) || rise.is_nan() {
                s.rises += 1;
                s.non_increasing = false;
                if rise > s.largest_rise || rise.is_nan() {
                    s.largest_rise = rise;
                    s.largest_rise_t_s = t_s[k];
                }
            }
        }
        let settled: Vec<f64> = t_s
            .iter()
            .zip(l)
            .filter(|(t, _)| **t >= settle_s)
            .map(|(_, v)| *v)
            .collect();
        if !settled.is_empty() {
            s.settled_mean = Some(settled.iter().sum::<f64>() / settled.len() as f64);
        }
        Some(s)
    }
}

/// The three terms' statistics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LyapunovStats {
    /// L_formation.
    pub formation: Option<TermStats>,
    /// Σ U_rep alone.
    pub repulsive: Option<TermStats>,
    /// L_attitude (6-DOF only).
    pub attitude: Option<TermStats>,
    /// L_observer (ESO only).
    pub observer: Option<TermStats>,
}

/// Statistics of a flight's Lyapunov series.
pub fn stats(data: &RunData, s: &LyapunovSeries) -> LyapunovStats {
    let settle = data.scenario.simulation.settle_s;
    let of = |l: &[f64]| TermStats::of(&s.t_s, l, settle);
    LyapunovStats {
        formation: of(&s.formation),
        repulsive: of(&s.repulsive),
        attitude: s.attitude.as_deref().and_then(of),
        observer: s.observer.as_deref().and_then(of),
    }
}

impl fmt::Display for LyapunovStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{:<24} {:>10} {:>10} {:>10} {:>8} {:>10} {:>12} {:>9}",
            "Lyapunov terms", "initial", "max", "last", "at (s)", "mean set.", "rises", "monotone"
        )?;
        for (name, t) in [
            ("L_formation", &self.formation),
            ("  of which Σ U_rep", &self.repulsive),
            ("L_attitude", &self.attitude),
            ("L_observer", &self.observer),
        ] {
            match t {
                Some(t) => writeln!(
                    f,
                    "  {name:<22} {:>10} {:>10} {:>10} {:>8.2} {:>10} {:>12} {:>9}",
                    sci(t.initial),
                    sci(t.max),
                    sci(t.last),
                    t.max_t_s,
                    t.settled_mean.map_or_else(|| "-".to_string(), sci),
                    format!("{}/{}", t.rises, t.intervals),
                    if t.non_increasing { "yes" } else { "no" }
                )?,
                None => writeln!(f, "  {name:<22} - (not part of this strategy)")?,
            }
        }
        Ok(())
    }
}

/// A value in 4 significant digits, scientific when far from 1 (a Lyapunov term
/// spans decades).
fn sci(v: f64) -> String {
    if v == 0.0 || (1e-3..1e4).contains(&v.abs()) {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadratic_terms_have_known_values() {
        // ½ (5·1² + 2·2² … ) with K1 = diag(5, 5, 2).
        let k1 = Vec3::new(5.0, 5.0, 2.0);
        let e = [(Vec3::new(1.0, 0.0, 2.0), Vec3::new(0.0, 3.0, 0.0))];
        let l = formation_quadratic(k1, e.into_iter());
        assert!((l - 0.5 * (5.0 + 2.0 * 4.0 + 9.0)).abs() < 1e-12);
        let a = attitude_term([(Vec3::new(0.1, 0.0, 0.0), Vec3::new(0.0, 0.2, 0.0))].into_iter());
        assert!((a - 0.5 * (0.01 + 0.04)).abs() < 1e-15);
        let o = observer_term([[Vec3::x(), Vec3::y() * 2.0, Vec3::z() * 3.0]].into_iter());
        assert!((o - 7.0).abs() < 1e-12);
    }

    #[test]
    fn term_stats_count_rises() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let s = TermStats::of(&t, &[4.0, 3.0, 3.5, 1.0, 1.0], 2.0).unwrap();
        assert_eq!(s.rises, 1);
        assert_eq!(s.intervals, 4);
        assert!(!s.non_increasing);
        assert!((s.largest_rise - 0.5).abs() < 1e-12);
        assert_eq!(s.largest_rise_t_s, 2.0);
        assert_eq!(s.max, 4.0);
        assert!((s.settled_mean.unwrap() - 5.5 / 3.0).abs() < 1e-12);
        let mono = TermStats::of(&t, &[4.0, 3.0, 2.0, 1.0, 1.0], 0.0).unwrap();
        assert!(mono.non_increasing);
        assert!(TermStats::of(&[], &[], 0.0).is_none());
    }

    /// The paper's attitude error loop per axis, d/dt [Θ̃, Ω̃] = [[−K1, 1], [−K1, −K2]]
    /// [Θ̃, Ω̃], with Table 2's K1 = 100, K2 = 5: stable (poles −6.07, −98.9), yet
    /// L_attitude = ½(Θ̃² + Ω̃²) rises on the way down from a pure attitude error, as the cross term
    /// (1 − K1) Θ̃ Ω̃ predicts. This is the measurement behind the module's note.
    #[test]
    fn paper_attitude_loop_is_stable_but_its_lyapunov_term_rises() {
        let (k1, k2, dt) = (100.0, 5.0, 1e-4);
        let (mut th, mut om) = (1.0f64, 0.0f64);
        let mut l = Vec::new();
        let mut t = Vec::new();
        for n in 0..20_000 {
            t.push(n as f64 * dt);
            l.push(attitude_term(
                [(Vec3::x() * th, Vec3::x() * om)].into_iter(),
            ));
            let (dth, dom) = (-k1 * th + om, -k1 * th - k2 * om);
            th += dth * dt;
            om += dom * dt;
        }
        let s = TermStats::of(&t, &l, 0.0).unwrap();
        assert!(!s.non_increasing, "{s:?}");
        assert!(s.rises > 10 && s.largest_rise > 0.0, "{s:?}");
        assert!(s.last < 1e-6 * s.initial, "{s:?}");
    }
}
