//! One phase of a transition in motion: every drone on its straight line on the
//! quintic profile, and the search for pairs that come closer than the minimum distance.

use std::collections::BTreeMap;

use super::{ClosePair, Phase, TIGHT_PAIR_SHARE, TIME_QUANTUM_S};
use crate::Vec3;
use crate::show::track::{QUINTIC_PEAK_VEL, quintic};

impl Phase {
    /// Drone i's position at `t` when it leaves `delay` after the phase starts.
    pub(super) fn at(&self, i: usize, delay: f64, t: f64) -> Vec3 {
        let (s, _, _) = quintic((t - self.t0 - delay) / self.move_s);
        self.from[i] + (self.to[i] - self.from[i]) * s
    }

    /// The largest ṡ(τ) over [ta, tb] for a drone leaving at `delay`: at an end of the
    /// interval or at the profile's peak τ = ½.
    fn profile_peak(&self, delay: f64, ta: f64, tb: f64) -> f64 {
        let ua = ((ta - self.t0 - delay) / self.move_s).clamp(0.0, 1.0);
        let ub = ((tb - self.t0 - delay) / self.move_s).clamp(0.0, 1.0);
        if ua <= 0.5 && ub >= 0.5 {
            QUINTIC_PEAK_VEL
        } else {
            quintic(ua).1.max(quintic(ub).1)
        }
    }

    /// An upper bound of drone i's speed over [ta, tb]: |d_i| ṡ(τ)/T.
    fn speed_bound(&self, i: usize, delay: f64, ta: f64, tb: f64) -> f64 {
        let len = (self.to[i] - self.from[i]).norm() / self.move_s;
        len * self.profile_peak(delay, ta, tb)
    }

    /// An upper bound of ṡ(τ)/T over [ta, tb] for a drone leaving at `delay`, 1/s.
    fn rate_bound(&self, delay: f64, ta: f64, tb: f64) -> f64 {
        self.profile_peak(delay, ta, tb) / self.move_s
    }

    /// An upper bound of how fast drones i and j close in over [ta, tb], m/s: the sum of
    /// their speeds, or, when they leave together (one profile s for both, so
    /// p_i − p_j = a_i − a_j + (d_i − d_j) s), |d_i − d_j| ṡ/T — small for drones that
    /// move side by side.
    fn closing_bound(&self, i: usize, j: usize, ta: f64, tb: f64) -> f64 {
        let (di, dj) = (self.delays[i], self.delays[j]);
        if di == dj {
            let rel = (self.to[i] - self.from[i]) - (self.to[j] - self.from[j]);
            rel.norm() * self.rate_bound(di, ta, tb)
        } else {
            self.speed_bound(i, di, ta, tb) + self.speed_bound(j, dj, ta, tb)
        }
    }

    /// Fastest drone of the phase at the profile's peak, m/s.
    pub(super) fn peak_speed(&self) -> f64 {
        (0..self.from.len())
            .map(|i| QUINTIC_PEAK_VEL * (self.to[i] - self.from[i]).norm() / self.move_s)
            .fold(0.0f64, f64::max)
    }

    /// The conflict search's sample step, s: between samples two drones close in by at
    /// most 2·v_peak·h/2 = half the minimum distance.
    pub(super) fn sample_step(&self, d_min: f64) -> f64 {
        let v = self.peak_speed();
        if v > 0.0 {
            (0.5 * d_min / v).min(TIME_QUANTUM_S)
        } else {
            TIME_QUANTUM_S
        }
    }

    /// Distance of drones i and j (with their delays) at `t`, +∞ unless both are at or
    /// above the floor.
    fn distance_above(
        &self,
        (i, di): (usize, f64),
        (j, dj): (usize, f64),
        t: f64,
        floor: f64,
    ) -> f64 {
        let (a, b) = (self.at(i, di, t), self.at(j, dj, t));
        if a.z >= floor && b.z >= floor {
            (a - b).norm()
        } else {
            f64::INFINITY
        }
    }

    /// Closest approach of drones i and j (with their delays) over [ta, tb] above the
    /// altitude floor: 8 coarse samples, then a golden-section refinement.
    pub(super) fn pair_min(
        &self,
        i: (usize, f64),
        j: (usize, f64),
        ta: f64,
        tb: f64,
        floor: f64,
    ) -> (f64, f64) {
        sampled_min(|t| self.distance_above(i, j, t, floor), ta, tb, 8, 32)
    }
}

/// The minimum of `f` over [ta, tb]: the lowest of `coarse` + 1 even samples, refined by
/// `rounds` of golden-section search within a sample step of it (a local minimum near
/// the lowest sample: the callers bound what can hide between samples). (t, f(t)).
pub(super) fn sampled_min(
    f: impl Fn(f64) -> f64,
    ta: f64,
    tb: f64,
    coarse: usize,
    rounds: usize,
) -> (f64, f64) {
    let h = (tb - ta) / coarse as f64;
    let (mut best_t, mut best) = (ta, f(ta));
    for k in 1..=coarse {
        let t = ta + h * k as f64;
        let d = f(t);
        if d < best {
            (best_t, best) = (t, d);
        }
    }
    if !best.is_finite() || h <= 0.0 {
        return (best_t, best);
    }
    let (mut lo, mut hi) = ((best_t - h).max(ta), (best_t + h).min(tb));
    const PHI: f64 = 0.618_033_988_749_895;
    for _ in 0..rounds {
        let m1 = hi - PHI * (hi - lo);
        let m2 = lo + PHI * (hi - lo);
        if f(m1) < f(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    let t = 0.5 * (lo + hi);
    let d = f(t);
    if d < best { (t, d) } else { (best_t, best) }
}

impl Phase {
    /// Whether drones i and j (with their delays) come closer than `limit` over
    /// [ta, tb] above the floor, and if so how close a sample saw them (m). Sampled at a
    /// step over which the two close in by at most half the minimum distance `d_min`,
    /// stopping at the first sample below the limit; a sample less than what they can
    /// close in within half a step above it is refined (golden section).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn pair_clash(
        &self,
        (i, di): (usize, f64),
        (j, dj): (usize, f64),
        ta: f64,
        tb: f64,
        floor: f64,
        limit: f64,
        d_min: f64,
        evaluations: &mut u64,
    ) -> Option<f64> {
        let dist = |t: f64| self.distance_above((i, di), (j, dj), t, floor);
        let v = QUINTIC_PEAK_VEL
            * ((self.to[i] - self.from[i]).norm() + (self.to[j] - self.from[j]).norm())
            / self.move_s;
        let span = (tb - ta).max(0.0);
        let k = ((span * v / (0.5 * d_min)).ceil() as usize).clamp(8, 4096);
        let h = span / k as f64;
        let mut near: Option<(f64, f64)> = None;
        for s in 0..=k {
            let t = ta + h * s as f64;
            let d = dist(t);
            *evaluations += 1;
            if d < limit {
                return Some(d);
            }
            if d < limit + v * h * 0.5 && near.is_none_or(|n| d < n.1) {
                near = Some((t, d));
            }
        }
        // The closest near sample is refined (a second dip this close would be rare;
        // the plan is scanned again before it is used).
        let (t, _) = near?;
        *evaluations += 72;
        let (_, d) = self.pair_min((i, di), (j, dj), (t - h).max(ta), (t + h).min(tb), floor);
        (d < limit).then_some(d)
    }
}

/// What a pair of drones must keep: d_min (less a part in 10⁹, so two drones exactly
/// d_min apart are not a conflict whatever the last bit of their distance says), or,
/// for a pair already closer than d_min where the phase starts or ends (both above the
/// floor: the formations' fault, which timing cannot change and the check reports),
/// [`TIGHT_PAIR_SHARE`] of that end gap.
#[derive(Debug, Clone, Copy)]
pub(super) struct Keep {
    pub d_min: f64,
    pub floor: f64,
}

impl Keep {
    /// The distance below which drones i and j of `phase` conflict.
    pub fn limit(&self, phase: &Phase, i: usize, j: usize) -> f64 {
        let d_bad = self.d_min * (1.0 - 1e-9);
        let gap = |a: Vec3, b: Vec3| {
            if a.z >= self.floor && b.z >= self.floor {
                (a - b).norm()
            } else {
                f64::INFINITY
            }
        };
        let ends = gap(phase.from[i], phase.from[j]).min(gap(phase.to[i], phase.to[j]));
        if ends < d_bad {
            TIGHT_PAIR_SHARE * ends
        } else {
            d_bad
        }
    }
}

/// The result of scanning a phase: the pairs that break their [`Keep::limit`] (closest
/// first), the closest approach of any pair seen (m) and the work done.
#[derive(Debug, Clone, Default)]
pub(super) struct Scan {
    pub conflicts: Vec<ClosePair>,
    pub closest: f64,
    pub work: u64,
}

/// Reused buffers of the conflict search.
#[derive(Default)]
pub(super) struct Scratch {
    grid: crate::spatial::SpatialGrid,
    points: Vec<Vec3>,
    pairs: Vec<(u32, u32, f64)>,
}

/// Every pair of `phase` (with its delays) that comes closer than its [`Keep::limit`]
/// between the phase's start and `t0 + span`, by its refined closest approach. Drones
/// are sampled every [`Phase::sample_step`]; a pair is refined when its sampled distance
/// is below d_min plus what the two can close in within one sample step
/// ([`Phase::closing_bound`]), so no conflict falls between samples.
pub(super) fn scan(phase: &Phase, span: f64, keep: Keep, scratch: &mut Scratch) -> Scan {
    let n = phase.from.len();
    let d_min = keep.d_min;
    let h = phase.sample_step(d_min);
    let v_peak = phase.peak_speed();
    let radius = d_min + v_peak * h;
    let mut refined: BTreeMap<(usize, usize), (f64, f64)> = BTreeMap::new();
    let mut work = 0u64;
    let mut closest = f64::INFINITY;
    scratch.points.resize(n, Vec3::zeros());
    let samples = (span / h).ceil() as usize;
    // More points than this in one grid cell cannot all be d_min apart: split the cell
    // into m³ cubes of diagonal below d_min, m = ⌈√3·c/d_min⌉ + 1; two of more than m³
    // points share one.
    let crowd = {
        let m = (3f64.sqrt() * radius / d_min).ceil() as usize + 1;
        m * m * m
    };
    for k in 0..=samples {
        work += 1;
        let t = phase.t0 + (k as f64 * h).min(span);
        for i in 0..n {
            scratch.points[i] = phase.at(i, phase.delays[i], t);
        }
        let pts: &[Vec3] = &scratch.points;
        // Drones just below the floor too: one can rise through it between samples
        // while close to another (pair_min applies the floor itself).
        let floor = keep.floor - v_peak * h;
        scratch
            .grid
            .rebuild_for_pairs(pts, radius, |i| pts[i].z >= floor);
        // A cell holding more drones than can stand d_min apart in it certainly has a
        // close pair: report the closest of its first `crowd` drones and do not list
        // this sample's pairs (a manual assignment through one point would otherwise
        // list O(N²) of them).
        let above: Vec<u32> = if scratch.grid.max_cell_len() > crowd {
            let cell = scratch.grid.most_crowded_cell();
            cell.into_iter()
                .filter(|&i| pts[i as usize].z >= keep.floor)
                .take(crowd + 1)
                .collect()
        } else {
            Vec::new()
        };
        if above.len() > crowd {
            let mut worst: Option<(usize, usize, f64)> = None;
            for (a, &i) in above.iter().enumerate() {
                for &j in &above[a + 1..] {
                    let (i, j) = ((i as usize).min(j as usize), (i as usize).max(j as usize));
                    let d = (pts[i] - pts[j]).norm();
                    if worst.is_none_or(|w| d < w.2) {
                        worst = Some((i, j, d));
                    }
                }
            }
            work += (crowd * crowd) as u64;
            if let Some((i, j, d)) = worst {
                closest = closest.min(d);
                let e = refined.entry((i, j)).or_insert((t, d));
                if d < e.1 {
                    *e = (t, d);
                }
            }
            continue;
        }
        scratch.grid.pairs(&mut scratch.pairs);
        for &(i, j, d) in scratch.pairs.iter() {
            let (i, j) = (i as usize, j as usize);
            if d >= d_min + phase.closing_bound(i, j, t - h, t + h) * h {
                closest = closest.min(d);
                continue;
            }
            let lo = (t - h).max(phase.t0);
            let hi = (t + h).min(phase.t0 + span);
            let (tm, d) = phase.pair_min(
                (i, phase.delays[i]),
                (j, phase.delays[j]),
                lo,
                hi,
                keep.floor,
            );
            work += 1;
            closest = closest.min(d);
            let e = refined.entry((i, j)).or_insert((tm, d));
            if d < e.1 {
                *e = (tm, d);
            }
        }
    }
    let mut conflicts: Vec<ClosePair> = refined
        .into_iter()
        .filter(|&((i, j), (_, d))| d < keep.limit(phase, i, j))
        .map(|((a, b), (t_s, distance_m))| ClosePair {
            a,
            b,
            t_s,
            distance_m,
        })
        .collect();
    conflicts.sort_by(|x, y| {
        x.distance_m
            .total_cmp(&y.distance_m)
            .then((x.a, x.b).cmp(&(y.a, y.b)))
    });
    Scan {
        conflicts,
        closest,
        work,
    }
}

/// The shortest distance between the segments [p0, p1] and [q0, q1] (the paths of two
/// drones, whatever their timing), m.
pub(super) fn segment_distance(p0: Vec3, p1: Vec3, q0: Vec3, q1: Vec3) -> f64 {
    let (d1, d2, r) = (p1 - p0, q1 - q0, p0 - q0);
    let (a, e, f) = (d1.dot(&d1), d2.dot(&d2), d2.dot(&r));
    let eps = 1e-12;
    let (s, t) = if a <= eps && e <= eps {
        (0.0, 0.0)
    } else if a <= eps {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= eps {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s = if denom > eps {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p0 + d1 * s) - (q0 + d2 * t)).norm()
}
