//! One drone's designed trajectory P_i^d(t) and LED colour c_i(t) (docs/shows.md).
//!
//! A designed [`Track`] is a chain of [`Segment`]s that meet at rest: holds, straight
//! moves on the quintic smoothstep, rigid travels along a leader [`Plan`], and cubic
//! Hermite pieces through imported samples. Every segment starts and ends with the
//! position and velocity its neighbours have there, so P_i^d is continuous in position
//! and velocity (the quintic and the leader's time map make it C² as well; Hermite
//! pieces are C¹). Before the first segment the drone is at rest at the first point,
//! after the last at rest at the last one.
//!
//! A [`ColourTrack`] is a list of keys (t, RGB) with linear fades between consecutive
//! keys; two keys at the same time make a jump.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::Vec3;
use crate::planning::Plan;
use crate::show::check::Kinematics;

/// Peak of ṡ for the quintic smoothstep s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on τ ∈ [0, 1] (at τ = ½).
pub const QUINTIC_PEAK_VEL: f64 = 1.875;
/// Peak of |s̈| for the quintic smoothstep: 10/√3, at τ = (3 ± √3)/6.
pub const QUINTIC_PEAK_ACC: f64 = 5.773_502_691_896_258;

/// Window of the finite differences that give a sampled path's velocity and
/// acceleration as the safety check sees them ([`SampledPath::eval_windowed`]), s: a
/// Skybrush frame at its default 4 fps. Every difference spans at least this on each
/// side of a sample, so the ±q rounding of the samples' positions contributes at most
/// q / W to a velocity component and 4q / W² to an acceleration component, however
/// densely the file is sampled (docs/design.md, "Checking a sampled show").
pub const SAMPLED_WINDOW_S: f64 = 0.25;

/// The quintic smoothstep s(τ) and its derivatives ds/dτ, d²s/dτ² at τ ∈ [0, 1].
pub fn quintic(tau: f64) -> (f64, f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    let t2 = t * t;
    let t3 = t2 * t;
    let s = t3 * (10.0 - 15.0 * t + 6.0 * t2);
    let ds = 30.0 * t2 * (1.0 - 2.0 * t + t2);
    let dds = 60.0 * t * (1.0 - 3.0 * t + 2.0 * t2);
    (s, ds, dds)
}

/// One piece of a designed trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Segment {
    /// At rest at `p` from `t0` to `t1`.
    Hold {
        /// Start, s from show start.
        t0: f64,
        /// End, s.
        t1: f64,
        /// Position, m, world frame.
        p: Vec3,
    },
    /// Straight line from `from` to `to` on the quintic smoothstep, starting at rest at
    /// `t0` and arriving at rest at `t0 + duration`.
    Move {
        /// Departure, s.
        t0: f64,
        /// Duration T, s (> 0).
        duration: f64,
        /// Start point, m.
        from: Vec3,
        /// End point, m.
        to: Vec3,
    },
    /// A rigid translation along the leader's path: P(t) = start + P_0(t − t0) − P_0(0).
    Travel {
        /// Start, s.
        t0: f64,
        /// Position at `t0`, m.
        start: Vec3,
        /// The leader's start P_0(0), m (kept so that evaluating never re-samples it).
        origin: Vec3,
        /// The leader's timed path (shared by every drone of the formation).
        plan: Arc<Plan>,
    },
    /// Cubic Hermite between two samples (positions and velocities at both ends).
    Hermite {
        /// Start, s.
        t0: f64,
        /// End, s (> t0).
        t1: f64,
        /// Position at t0, m.
        p0: Vec3,
        /// Velocity at t0, m/s.
        v0: Vec3,
        /// Position at t1, m.
        p1: Vec3,
        /// Velocity at t1, m/s.
        v1: Vec3,
    },
    /// An imported path: C¹ cubic Hermite interpolation through its samples.
    Sampled(Arc<SampledPath>),
}

/// Samples of an imported trajectory, interpolated by cubic Hermite pieces whose
/// tangents are the mean of the neighbouring secants (zero at both ends and next to
/// a sample equal to its neighbour, so holds stay still).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampledPath {
    times: Vec<f64>,
    positions: Vec<Vec3>,
}

impl SampledPath {
    /// A path through `positions` at `times` (s, strictly increasing, same length ≥ 1).
    pub fn new(times: Vec<f64>, positions: Vec<Vec3>) -> Option<Self> {
        let path = Self { times, positions };
        path.is_valid().then_some(path)
    }

    /// Non-empty, as many positions as times, times strictly increasing.
    fn is_valid(&self) -> bool {
        !self.times.is_empty()
            && self.times.len() == self.positions.len()
            && self.times.windows(2).all(|w| w[0] < w[1])
    }

    /// The sample times, s.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The sampled positions, m.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    fn tangent(&self, k: usize) -> Vec3 {
        let n = self.times.len();
        if k == 0 || k + 1 >= n {
            return Vec3::zeros();
        }
        let (pl, p, pr) = (
            self.positions[k - 1],
            self.positions[k],
            self.positions[k + 1],
        );
        if pl == p || p == pr {
            return Vec3::zeros();
        }
        let left = (p - pl) / (self.times[k] - self.times[k - 1]);
        let right = (pr - p) / (self.times[k + 1] - self.times[k]);
        (left + right) * 0.5
    }

    /// The sample at or before `times[k] − w`, or the first position held at that time
    /// when the path starts later (before its start a drone is at rest there).
    fn before(&self, k: usize, w: f64) -> (f64, Vec3) {
        let t = self.times[k] - w;
        match self.times.partition_point(|&x| x <= t) {
            0 => (t, self.positions[0]),
            c => (self.times[c - 1], self.positions[c - 1]),
        }
    }

    /// The sample at or after `times[k] + w`, or the last position held at that time.
    fn after(&self, k: usize, w: f64) -> (f64, Vec3) {
        let t = self.times[k] + w;
        let c = self.times.partition_point(|&x| x < t);
        match self.positions.get(c) {
            Some(p) => (self.times[c], *p),
            None => (t, self.positions[self.positions.len() - 1]),
        }
    }

    /// Velocity and acceleration at sample k: the secant over [t_j, t_l] and the second
    /// divided difference 2·p[t_j, t_k, t_l], with t_k − t_j ≥ W and t_l − t_k ≥ W
    /// ([`SAMPLED_WINDOW_S`]). Both are weighted means of the sampled curve's
    /// derivatives over [t_j, t_l], so they never exceed its peaks.
    fn knot_rates(&self, k: usize) -> (Vec3, Vec3) {
        let (tj, pj) = self.before(k, SAMPLED_WINDOW_S);
        let (tl, pl) = self.after(k, SAMPLED_WINDOW_S);
        let (tk, pk) = (self.times[k], self.positions[k]);
        let (h1, h2) = (tk - tj, tl - tk);
        let v = (pl - pj) / (tl - tj);
        let a = ((pl - pk) / h2 - (pk - pj) / h1) * (2.0 / (h1 + h2));
        (v, a)
    }

    /// Position (the Hermite curve) with the velocity and acceleration the safety check
    /// uses: the windowed differences at the samples, linear in between (so bounded by their
    /// values at the two samples). At rest outside the samples' time span.
    pub fn eval_windowed(&self, t: f64) -> Kinematics {
        let n = self.times.len();
        if n == 1 || !(t >= self.times[0] && t <= self.times[n - 1]) {
            return Kinematics {
                p: self.eval(t).p,
                ..Kinematics::default()
            };
        }
        let k = (self.times.partition_point(|&x| x <= t) - 1).min(n - 2);
        let u = ((t - self.times[k]) / (self.times[k + 1] - self.times[k])).clamp(0.0, 1.0);
        let (v0, a0) = self.knot_rates(k);
        let (v1, a1) = self.knot_rates(k + 1);
        Kinematics {
            p: self.eval(t).p,
            v: v0 + (v1 - v0) * u,
            a: a0 + (a1 - a0) * u,
        }
    }

    fn eval(&self, t: f64) -> Kinematics {
        let n = self.times.len();
        if n == 1 || t <= self.times[0] {
            return Kinematics {
                p: self.positions[0],
                ..Kinematics::default()
            };
        }
        if t >= self.times[n - 1] {
            return Kinematics {
                p: self.positions[n - 1],
                ..Kinematics::default()
            };
        }
        let k = self.times.partition_point(|&x| x <= t) - 1;
        Segment::Hermite {
            t0: self.times[k],
            t1: self.times[k + 1],
            p0: self.positions[k],
            v0: self.tangent(k),
            p1: self.positions[k + 1],
            v1: self.tangent(k + 1),
        }
        .eval(t)
    }
}

impl Segment {
    /// Start time, s.
    pub fn t0(&self) -> f64 {
        match self {
            Segment::Hold { t0, .. }
            | Segment::Move { t0, .. }
            | Segment::Travel { t0, .. }
            | Segment::Hermite { t0, .. } => *t0,
            Segment::Sampled(s) => s.times[0],
        }
    }

    /// End time, s.
    pub fn t1(&self) -> f64 {
        match self {
            Segment::Hold { t1, .. } | Segment::Hermite { t1, .. } => *t1,
            Segment::Move { t0, duration, .. } => t0 + duration,
            Segment::Travel { t0, plan, .. } => t0 + plan.duration(),
            Segment::Sampled(s) => s.times[s.times.len() - 1],
        }
    }

    /// Position at the start, m.
    pub fn start(&self) -> Vec3 {
        match self {
            Segment::Hold { p, .. } => *p,
            Segment::Move { from, .. } => *from,
            Segment::Travel { start, .. } => *start,
            Segment::Hermite { p0, .. } => *p0,
            Segment::Sampled(s) => s.positions[0],
        }
    }

    /// Position at the end, m.
    pub fn end(&self) -> Vec3 {
        match self {
            Segment::Hold { p, .. } => *p,
            Segment::Move { to, .. } => *to,
            Segment::Travel {
                start,
                origin,
                plan,
                ..
            } => start + (plan.sample(plan.duration()).p - origin),
            Segment::Hermite { p1, .. } => *p1,
            Segment::Sampled(s) => s.positions[s.positions.len() - 1],
        }
    }

    /// Position, velocity and acceleration at `t` (clamped to the segment).
    pub fn eval(&self, t: f64) -> Kinematics {
        match self {
            Segment::Sampled(s) => s.eval(t),
            Segment::Hold { p, .. } => Kinematics {
                p: *p,
                ..Kinematics::default()
            },
            Segment::Move {
                t0,
                duration,
                from,
                to,
            } => {
                let d = to - from;
                let (s, ds, dds) = quintic((t - t0) / duration);
                Kinematics {
                    p: from + d * s,
                    v: d * (ds / duration),
                    a: d * (dds / (duration * duration)),
                }
            }
            Segment::Travel {
                t0,
                start,
                origin,
                plan,
            } => {
                let s = plan.sample(t - t0);
                Kinematics {
                    p: start + (s.p - origin),
                    v: s.v,
                    a: s.a,
                }
            }
            Segment::Hermite {
                t0,
                t1,
                p0,
                v0,
                p1,
                v1,
            } => {
                let h = t1 - t0;
                let u = ((t - t0) / h).clamp(0.0, 1.0);
                let (u2, u3) = (u * u, u * u * u);
                // Hermite basis and its derivatives in u; tangents scale by h.
                let (h10, h01, h11) = (u3 - 2.0 * u2 + u, -2.0 * u3 + 3.0 * u2, u3 - u2);
                let (d00, d10, d01, d11) = (
                    6.0 * u2 - 6.0 * u,
                    3.0 * u2 - 4.0 * u + 1.0,
                    -6.0 * u2 + 6.0 * u,
                    3.0 * u2 - 2.0 * u,
                );
                let (e00, e10, e01, e11) = (
                    12.0 * u - 6.0,
                    6.0 * u - 4.0,
                    -12.0 * u + 6.0,
                    6.0 * u - 2.0,
                );
                let (m0, m1) = (v0 * h, v1 * h);
                // Written as p0 + (p1 − p0) h01 + … (h00 = 1 − h01): the stored samples
                // come back exactly at the sample times, and a piece between equal
                // samples with zero tangents stays exactly at them.
                let p = if u == 0.0 {
                    *p0
                } else if u == 1.0 {
                    *p1
                } else {
                    p0 + (p1 - p0) * h01 + m0 * h10 + m1 * h11
                };
                Kinematics {
                    p,
                    v: (p0 * d00 + m0 * d10 + p1 * d01 + m1 * d11) / h,
                    a: (p0 * e00 + m0 * e10 + p1 * e01 + m1 * e11) / (h * h),
                }
            }
        }
    }
}

/// A drone's designed trajectory: segments in time order, each starting where and when
/// the previous one ended.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Track {
    segments: Vec<Segment>,
}

impl Track {
    /// A track starting at rest at `p` at time 0.
    pub fn at_rest(p: Vec3) -> Self {
        Self {
            segments: vec![Segment::Hold {
                t0: 0.0,
                t1: 0.0,
                p,
            }],
        }
    }

    /// A track from its segments (in time order, contiguous); `None` when empty.
    pub fn from_segments(segments: Vec<Segment>) -> Option<Self> {
        (!segments.is_empty()).then_some(Self { segments })
    }

    /// Whether the track can be evaluated: at least one segment, finite times and
    /// points, segments in time order, positive move durations, valid samples (a track
    /// read from a file is checked with this before it is flown).
    pub fn is_well_formed(&self) -> bool {
        let finite = |v: &Vec3| v.iter().all(|c| c.is_finite());
        let mut last = f64::NEG_INFINITY;
        !self.segments.is_empty()
            && self.segments.iter().all(|s| {
                let ok = match s {
                    Segment::Hold { t0, t1, p } => t0 <= t1 && finite(p),
                    Segment::Move {
                        duration, from, to, ..
                    } => *duration > 0.0 && finite(from) && finite(to),
                    Segment::Travel {
                        start,
                        origin,
                        plan,
                        ..
                    } => {
                        finite(start)
                            && *origin == plan.sample(0.0).p
                            && plan.duration().is_finite()
                    }
                    Segment::Hermite {
                        t0,
                        t1,
                        p0,
                        v0,
                        p1,
                        v1,
                    } => t0 < t1 && finite(p0) && finite(v0) && finite(p1) && finite(v1),
                    Segment::Sampled(sp) => sp.is_valid() && sp.positions.iter().all(finite),
                };
                let t0 = s.t0();
                let in_order = t0.is_finite() && s.t1().is_finite() && t0 >= last - 1e-9;
                last = s.t1();
                ok && in_order
            })
    }

    /// The segments in time order.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Where and when the track currently ends.
    pub fn end(&self) -> (f64, Vec3) {
        self.segments
            .last()
            .map_or((0.0, Vec3::zeros()), |s| (s.t1(), s.end()))
    }

    /// Append a segment starting at the current end; a hold of zero length is merged.
    pub fn push(&mut self, segment: Segment) {
        debug_assert!((segment.t0() - self.end().0).abs() < 1e-9);
        if let Some(Segment::Hold { t0, t1, .. }) = self.segments.last()
            && t0 == t1
        {
            self.segments.pop();
        }
        self.segments.push(segment);
    }

    /// Hold at the current end position until `t` (nothing when `t` is not later).
    pub fn hold_until(&mut self, t: f64) {
        let (t_end, p) = self.end();
        if t > t_end {
            if let Some(Segment::Hold { t1, .. }) = self.segments.last_mut() {
                *t1 = t;
            } else {
                self.segments.push(Segment::Hold {
                    t0: t_end,
                    t1: t,
                    p,
                });
            }
        }
    }

    /// Whether the track holds imported samples (positions rounded by their file).
    pub fn is_sampled(&self) -> bool {
        self.segments
            .iter()
            .any(|s| matches!(s, Segment::Sampled(_)))
    }

    /// As [`Self::eval`], with the velocity and acceleration of imported samples taken
    /// from windowed differences ([`SampledPath::eval_windowed`]): what the safety check
    /// reads, robust to the rounding of the file.
    pub fn eval_checked(&self, t: f64) -> Kinematics {
        // An imported show's track is one sampled segment (`Show::from_samples`).
        match self.segments.as_slice() {
            [Segment::Sampled(s)] => s.eval_windowed(t),
            _ => self.eval(t),
        }
    }

    /// Position, velocity and acceleration at `t`, s (at rest outside the track).
    pub fn eval(&self, t: f64) -> Kinematics {
        let Some(first) = self.segments.first() else {
            return Kinematics::default();
        };
        if t <= first.t0() {
            return Kinematics {
                p: first.start(),
                ..Kinematics::default()
            };
        }
        // The last segment starting at or before t.
        let k = self.segments.partition_point(|s| s.t0() <= t) - 1;
        let s = &self.segments[k];
        if t >= s.t1() && k + 1 == self.segments.len() {
            return Kinematics {
                p: s.end(),
                ..Kinematics::default()
            };
        }
        s.eval(t)
    }
}

/// An RGB colour, 0–255 per channel.
pub type Rgb = [u8; 3];

/// A drone's LED colour over time: keys with linear fades between them.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ColourTrack {
    keys: Vec<(f64, Rgb)>,
}

impl ColourTrack {
    /// A constant colour.
    pub fn constant(c: Rgb) -> Self {
        Self {
            keys: vec![(0.0, c)],
        }
    }

    /// The keys (t, colour) in time order.
    pub fn keys(&self) -> &[(f64, Rgb)] {
        &self.keys
    }

    /// Add a key at `t` (not before the last key).
    pub fn push(&mut self, t: f64, c: Rgb) {
        debug_assert!(self.keys.last().is_none_or(|k| k.0 <= t));
        if let Some(&(tl, cl)) = self.keys.last()
            && tl == t
            && cl == c
        {
            return;
        }
        self.keys.push((t, c));
    }

    /// Hold the current colour until `t0`, then fade to `c` by `t1` (a jump when t1 ≤ t0).
    pub fn fade(&mut self, t0: f64, t1: f64, c: Rgb) {
        let now = self.at(t0);
        self.push(t0, now);
        self.push(t1.max(t0), c);
    }

    /// The colour at `t`: the latest key at or before t, faded linearly toward the next.
    pub fn at(&self, t: f64) -> Rgb {
        let Some(first) = self.keys.first() else {
            return [0, 0, 0];
        };
        if t < first.0 {
            return first.1;
        }
        let k = self.keys.partition_point(|key| key.0 <= t) - 1;
        let (ta, ca) = self.keys[k];
        let Some(&(tb, cb)) = self.keys.get(k + 1) else {
            return ca;
        };
        let w = ((t - ta) / (tb - ta)).clamp(0.0, 1.0);
        let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * w).round() as u8;
        [mix(ca[0], cb[0]), mix(ca[1], cb[1]), mix(ca[2], cb[2])]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 20 m quintic move over 8 s (peak |a| = 5.774·20/64 = 1.80 m/s², peak |v| =
    /// 4.69 m/s) after a 1 s hold, sampled at `fps` at whole milliseconds, positions
    /// rounded to millimetres as a Skybrush CSV holds them.
    fn rounded_move(fps: f64) -> (SampledPath, f64, f64) {
        let mv = Segment::Move {
            t0: 1.0,
            duration: 8.0,
            from: Vec3::new(0.3, -1.7, 5.0),
            to: Vec3::new(12.1, 9.9, 15.3),
        };
        let end_ms = 10_000u64;
        let mut times = Vec::new();
        let mut points = Vec::new();
        let mut k = 0u64;
        loop {
            let ms = (k as f64 * 1000.0 / fps).round() as u64;
            if ms > end_ms {
                break;
            }
            let t = ms as f64 / 1000.0;
            let p = mv.eval(t.clamp(1.0, 9.0)).p;
            times.push(t);
            points.push(p.map(|c| (c * 1000.0).round() / 1000.0));
            k += 1;
        }
        let d = (Vec3::new(12.1, 9.9, 15.3) - Vec3::new(0.3, -1.7, 5.0)).norm();
        let path = SampledPath::new(times, points).expect("a path");
        (
            path,
            QUINTIC_PEAK_VEL * d / 8.0,
            QUINTIC_PEAK_ACC * d / 64.0,
        )
    }

    /// Property "the check's kinematics do not depend on the sample rate": at 4 to
    /// 1000 fps, the windowed velocity and acceleration of a millimetre-rounded move
    /// stay within its true peaks plus the stated rounding bounds (√3·q/W and
    /// 4√3·q/W², q = 0.5 mm), while the Hermite curve's own acceleration at 100 fps
    /// is noise many times the true peak.
    #[test]
    fn windowed_kinematics_are_robust_to_millimetre_rounding() {
        let q = 0.0005;
        let w = SAMPLED_WINDOW_S;
        for fps in [4.0, 10.0, 25.0, 50.0, 100.0, 1000.0] {
            let (path, v_peak, a_peak) = rounded_move(fps);
            let (mut v_max, mut a_max) = (0.0f64, 0.0f64);
            for k in 0..=20_000 {
                let s = path.eval_windowed(k as f64 * 0.0005);
                v_max = v_max.max(s.v.norm());
                a_max = a_max.max(s.a.norm());
            }
            let v_bound = v_peak + 3f64.sqrt() * q / w;
            let a_bound = a_peak + 4.0 * 3f64.sqrt() * q / (w * w);
            assert!(v_max <= v_bound, "{fps} fps: |v| {v_max} > {v_bound}");
            assert!(a_max <= a_bound, "{fps} fps: |a| {a_max} > {a_bound}");
            // The windows average little away: the peaks are still seen.
            assert!(a_max > 0.9 * a_peak, "{fps} fps: |a| {a_max} of {a_peak}");
            assert!(v_max > 0.99 * v_peak, "{fps} fps: |v| {v_max} of {v_peak}");
        }
        let (path, _, a_peak) = rounded_move(100.0);
        let hermite = (0..=20_000)
            .map(|k| path.eval(k as f64 * 0.0005).a.norm())
            .fold(0.0f64, f64::max);
        assert!(hermite > 5.0 * a_peak, "Hermite |a| {hermite}");
    }

    /// The quintic's peaks are the constants the durations are computed from.
    #[test]
    fn quintic_peaks_match_constants() {
        let (mut pv, mut pa) = (0.0f64, 0.0f64);
        for k in 0..=100_000 {
            let (_, ds, dds) = quintic(k as f64 / 100_000.0);
            pv = pv.max(ds);
            pa = pa.max(dds.abs());
        }
        assert!((pv - QUINTIC_PEAK_VEL).abs() < 1e-9, "{pv}");
        assert!((pa - QUINTIC_PEAK_ACC).abs() < 1e-6, "{pa}");
        assert_eq!(quintic(0.0), (0.0, 0.0, 0.0));
        assert_eq!(quintic(1.0), (1.0, 0.0, 0.0));
    }

    /// Position and velocity are continuous across segment boundaries.
    #[test]
    fn track_is_continuous_in_position_and_velocity() {
        let a = Vec3::new(0.0, 0.0, 0.0);
        let b = Vec3::new(0.0, 0.0, 5.0);
        let c = Vec3::new(10.0, -4.0, 12.0);
        let mut tr = Track::at_rest(a);
        tr.push(Segment::Move {
            t0: 0.0,
            duration: 4.0,
            from: a,
            to: b,
        });
        tr.hold_until(6.0);
        tr.push(Segment::Move {
            t0: 6.0,
            duration: 7.5,
            from: b,
            to: c,
        });
        tr.push(Segment::Hermite {
            t0: 13.5,
            t1: 15.0,
            p0: c,
            v0: Vec3::zeros(),
            p1: c + Vec3::new(1.0, 0.0, 0.0),
            v1: Vec3::zeros(),
        });
        for &t in &[4.0, 6.0, 13.5, 15.0] {
            let (l, r) = (tr.eval(t - 1e-7), tr.eval(t + 1e-7));
            assert!((l.p - r.p).norm() < 1e-5, "p jumps at {t}");
            assert!(
                (l.v - r.v).norm() < 1e-4,
                "v jumps at {t}: {:?} {:?}",
                l.v,
                r.v
            );
        }
        assert_eq!(tr.eval(-1.0).p, a);
        assert_eq!(tr.eval(99.0).p, c + Vec3::new(1.0, 0.0, 0.0));
        assert_eq!(tr.eval(99.0).v, Vec3::zeros());
    }

    /// The Hermite velocity is the derivative of its position.
    #[test]
    fn hermite_derivatives_match_finite_differences() {
        let s = Segment::Hermite {
            t0: 1.0,
            t1: 1.25,
            p0: Vec3::new(1.0, 2.0, 3.0),
            v0: Vec3::new(0.5, -1.0, 2.0),
            p1: Vec3::new(1.2, 1.5, 3.7),
            v1: Vec3::new(0.0, -2.0, 1.0),
        };
        let h = 1e-6;
        for k in 1..10 {
            let t = 1.0 + 0.025 * k as f64;
            let fd = (s.eval(t + h).p - s.eval(t - h).p) / (2.0 * h);
            assert!((fd - s.eval(t).v).norm() < 1e-5);
            let fa = (s.eval(t + h).v - s.eval(t - h).v) / (2.0 * h);
            assert!((fa - s.eval(t).a).norm() < 1e-3);
        }
        assert_eq!(s.eval(1.0).v, Vec3::new(0.5, -1.0, 2.0));
    }

    /// Fades interpolate linearly; a jump switches at its time.
    #[test]
    fn colour_fades_and_jumps() {
        let mut c = ColourTrack::constant([0, 0, 0]);
        c.fade(10.0, 20.0, [200, 100, 0]);
        assert_eq!(c.at(5.0), [0, 0, 0]);
        assert_eq!(c.at(15.0), [100, 50, 0]);
        assert_eq!(c.at(25.0), [200, 100, 0]);
        c.fade(30.0, 30.0, [1, 2, 3]);
        assert_eq!(c.at(29.9), [200, 100, 0]);
        assert_eq!(c.at(30.0), [1, 2, 3]);
    }
}
