//! From grid waypoints to a safe B-spline (docs/design.md §4: "the waypoints become the
//! control points of a clamped uniform B-spline … checked for clearance ≥ R_s from every
//! obstacle along its whole length").
//!
//! The grid path's polyline keeps more than the margin from every obstacle (see
//! `grid.rs`), but a B-spline only passes through its end points: between them it lies
//! in the convex hull of l+1 consecutive control points and so cuts corners. Where the
//! sampled curve comes closer than the margin, every control-polygon segment of the
//! offending span is split at its midpoint and the curve is checked again. Denser
//! control points pull the curve onto the (safe) polygon, so the repair converges; it
//! gives up with an error after [`MAX_REPAIR_ROUNDS`] rounds.

use std::collections::BTreeSet;

use super::bspline::BSpline;
use super::{PlanError, Result};
use crate::Vec3;
use crate::geometry::Cylinder;

/// Longest control-polygon segment of a planned path, in grid cells (measured on the
/// city map: 4 cells gave a 15 % shorter flight than unsplit segments, and shorter
/// limits no further gain).
pub const MAX_SEGMENT_CELLS: f64 = 4.0;
/// Largest distance along the curve between two clearance samples, m.
pub const CLEARANCE_STEP_M: f64 = 0.005;
/// Rounds of control-point insertion before the planner gives up on a safe curve.
pub const MAX_REPAIR_ROUNDS: usize = 24;
/// Most control points the repair may create before it gives up.
pub const MAX_CONTROL_POINTS: usize = 20_000;
/// Points closer than this are the same waypoint, m.
const SAME_POINT_M: f64 = 1e-9;

/// `points` without consecutive duplicates.
pub fn dedupe(points: &[Vec3]) -> Vec<Vec3> {
    let mut out: Vec<Vec3> = Vec::with_capacity(points.len());
    for &p in points {
        if out
            .last()
            .is_none_or(|q: &Vec3| (p - q).norm() > SAME_POINT_M)
        {
            out.push(p);
        }
    }
    out
}

/// `points` without the interior points where the direction does not change.
pub fn prune_collinear(points: &[Vec3]) -> Vec<Vec3> {
    let points = dedupe(points);
    if points.len() <= 2 {
        return points;
    }
    let mut out = vec![points[0]];
    for i in 1..points.len() - 1 {
        let a = points[i] - *out.last().unwrap_or(&points[0]);
        let b = points[i + 1] - points[i];
        let straight = a.cross(&b).norm() <= 1e-9 * a.norm() * b.norm() && a.dot(&b) > 0.0;
        if !straight {
            out.push(points[i]);
        }
    }
    out.push(points[points.len() - 1]);
    out
}

/// `points` with points inserted along the segments until there are at least `n`: the
/// segment whose pieces are longest gets one more piece, and pieces are equal.
pub fn ensure_min_points(points: &[Vec3], n: usize) -> Vec<Vec3> {
    if points.len() >= n || points.len() < 2 {
        return points.to_vec();
    }
    let lens: Vec<f64> = points.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let mut pieces = vec![1usize; lens.len()];
    let mut total = points.len();
    while total < n {
        let mut best = 0;
        for i in 1..lens.len() {
            if lens[i] / pieces[i] as f64 > lens[best] / pieces[best] as f64 {
                best = i;
            }
        }
        pieces[best] += 1;
        total += 1;
    }
    let mut out = vec![points[0]];
    for (i, w) in points.windows(2).enumerate() {
        for k in 1..=pieces[i] {
            out.push(w[0] + (w[1] - w[0]) * (k as f64 / pieces[i] as f64));
        }
    }
    out
}

/// `points` with every segment longer than `max_len` split into equal pieces no longer
/// than `max_len`. On a uniform-knot spline the speed along a span follows the length
/// of its control-polygon segments; evening them out keeps |P'| nearly constant, so the
/// time map does not have to crawl where a short segment follows a long one.
pub fn split_long(points: &[Vec3], max_len: f64) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(points.len());
    if let Some(&first) = points.first() {
        out.push(first);
    }
    for w in points.windows(2) {
        let n = ((w[1] - w[0]).norm() / max_len).ceil().max(1.0) as usize;
        for k in 1..=n {
            out.push(w[0] + (w[1] - w[0]) * (k as f64 / n as f64));
        }
    }
    out
}

/// Smallest signed distance from the curve to any obstacle, m (+∞ without obstacles),
/// and the spans k whose samples come closer than `threshold`.
pub fn clearance(
    spline: &BSpline,
    obstacles: &[Cylinder],
    threshold: f64,
) -> (f64, BTreeSet<usize>) {
    let mut min = f64::INFINITY;
    let mut bad = BTreeSet::new();
    if obstacles.is_empty() {
        return (min, bad);
    }
    for (k, a, b) in spline.span_intervals() {
        let bound = spline.span_speed_bound(k) * (b - a);
        let n = ((bound / CLEARANCE_STEP_M).ceil() as usize).clamp(4, 1_000_000);
        for i in 0..=n {
            let p = spline.eval(a + (b - a) * i as f64 / n as f64);
            for c in obstacles {
                let d = c.signed_distance(p);
                min = min.min(d);
                if d < threshold {
                    bad.insert(k);
                }
            }
        }
    }
    (min, bad)
}

/// The spline of `degree` over `points` (at least 2), with control points inserted
/// until its sampled clearance is at least `margin` from every obstacle; also returns
/// the number of repair rounds used.
pub fn safe_spline(
    points: &[Vec3],
    degree: usize,
    obstacles: &[Cylinder],
    margin: f64,
) -> Result<(BSpline, usize)> {
    let mut ctrl = ensure_min_points(points, degree + 1);
    let mut round = 0;
    loop {
        let spline =
            BSpline::clamped_uniform(ctrl.iter().map(|p| [p.x, p.y, p.z]).collect(), degree)?;
        let (min, bad) = clearance(&spline, obstacles, margin);
        if bad.is_empty() {
            return Ok((spline, round));
        }
        if round == MAX_REPAIR_ROUNDS || ctrl.len() > MAX_CONTROL_POINTS {
            return Err(PlanError::NoSafeCurve {
                clearance_m: min,
                margin_m: margin,
                rounds: round,
                control_points: ctrl.len(),
            });
        }
        // Span k is shaped by control points k−l..=k: split the segments between them.
        let mut split = BTreeSet::new();
        for &k in &bad {
            for i in k - degree..k {
                split.insert(i);
            }
        }
        let mut next = Vec::with_capacity(ctrl.len() + split.len());
        for i in 0..ctrl.len() {
            next.push(ctrl[i]);
            if split.contains(&i) && i + 1 < ctrl.len() {
                next.push((ctrl[i] + ctrl[i + 1]) * 0.5);
            }
        }
        ctrl = next;
        round += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64, z: f64) -> Vec3 {
        Vec3::new(x, y, z)
    }

    #[test]
    fn prunes_only_collinear_points() {
        let pts = [
            v(0., 0., 0.),
            v(1., 0., 0.),
            v(2., 0., 0.),
            v(3., 1., 0.),
            v(4., 2., 0.),
            v(4., 2., 0.),
            v(4., 2., 1.),
        ];
        let out = prune_collinear(&pts);
        assert_eq!(
            out,
            vec![v(0., 0., 0.), v(2., 0., 0.), v(4., 2., 0.), v(4., 2., 1.)]
        );
        // A reversal is not collinear continuation.
        let out = prune_collinear(&[v(0., 0., 0.), v(1., 0., 0.), v(0.5, 0., 0.)]);
        assert_eq!(out.len(), 3);
    }

    #[test]
    fn splits_long_segments_evenly() {
        let out = split_long(&[v(0., 0., 0.), v(9., 0., 0.), v(9., 1., 0.)], 4.0);
        assert_eq!(
            out,
            vec![
                v(0., 0., 0.),
                v(3., 0., 0.),
                v(6., 0., 0.),
                v(9., 0., 0.),
                v(9., 1., 0.)
            ]
        );
    }

    #[test]
    fn inserts_evenly_when_short() {
        let out = ensure_min_points(&[v(0., 0., 0.), v(3., 0., 0.)], 4);
        assert_eq!(
            out,
            vec![v(0., 0., 0.), v(1., 0., 0.), v(2., 0., 0.), v(3., 0., 0.)]
        );
    }

    #[test]
    fn repair_pulls_a_corner_off_an_obstacle() {
        // An L-shaped polygon around a pillar near its inner corner.
        let pillar = Cylinder {
            center: [4.2, 0.8],
            radius: 0.3,
            z_min: 0.0,
            z_max: 5.0,
        };
        let pts = [v(0., 0., 1.), v(5., 0., 1.), v(5., 5., 1.)];
        let margin = 0.4;
        let plain = BSpline::clamped_uniform(
            ensure_min_points(&pts, 4)
                .iter()
                .map(|p| [p.x, p.y, p.z])
                .collect(),
            3,
        )
        .unwrap();
        assert!(
            clearance(&plain, &[pillar], margin).0 < margin,
            "the plain curve cuts the corner"
        );
        let (s, rounds) = safe_spline(&pts, 3, &[pillar], margin).unwrap();
        assert!(rounds > 0);
        assert!(clearance(&s, &[pillar], margin).0 >= margin);
    }

    #[test]
    fn hopeless_polygon_is_refused() {
        // The polygon itself passes through the pillar: no curve can be made safe.
        let pillar = Cylinder {
            center: [2.0, 0.0],
            radius: 0.5,
            z_min: 0.0,
            z_max: 5.0,
        };
        let e = safe_spline(&[v(0., 0., 1.), v(4., 0., 1.)], 3, &[pillar], 0.2).unwrap_err();
        assert!(matches!(e, PlanError::NoSafeCurve { .. }), "{e}");
    }
}
