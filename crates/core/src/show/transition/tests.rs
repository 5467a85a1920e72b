use super::*;
use crate::show::track::quintic;

fn limits() -> Limits {
    Limits::default()
}

fn opts() -> Options<'static> {
    Options::new(&limits())
}

/// The plan's tracks from `from`, starting at rest at t0.
fn tracks_of(p: &TransitionPlan, from: &[Vec3]) -> Vec<Track> {
    let mut tracks: Vec<Track> = from.iter().map(|&p| Track::at_rest(p)).collect();
    for t in &mut tracks {
        t.hold_until(p.t0);
    }
    append(p, &mut tracks);
    tracks
}

/// Closest approach of two drones above the floor, sampled every `dt` (independently of
/// the planner's own samples), all pairs.
fn closest_by_brute_force(tracks: &[Track], t0: f64, t1: f64, dt: f64, floor: f64) -> f64 {
    let mut closest = f64::INFINITY;
    let steps = ((t1 - t0) / dt).ceil() as usize;
    for k in 0..=steps {
        let t = (t0 + k as f64 * dt).min(t1);
        let p: Vec<Vec3> = tracks.iter().map(|tr| tr.eval(t).p).collect();
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                if p[i].z >= floor && p[j].z >= floor {
                    closest = closest.min((p[i] - p[j]).norm());
                }
            }
        }
    }
    closest
}

/// Every drone's move stays within the limits less the design margin at every sample,
/// and the binding one is nearly reached: the duration is the shortest.
#[test]
fn synchronised_transition_stays_within_the_design_limits() {
    let from: Vec<Vec3> = (0..20)
        .map(|i| Vec3::new(3.0 * (i % 5) as f64, 3.0 * (i / 5) as f64, 5.0))
        .collect();
    // The grid, spread out, tilted and moved: straight paths that never cross.
    let to: Vec<Vec3> = from
        .iter()
        .map(|p| Vec3::new(40.0 + 1.5 * p.x, -10.0 + 1.5 * p.y, 20.0 + 0.5 * p.x))
        .collect();
    let lim = limits();
    let p = plan(&from, &to, 10.0, &lim, opts()).expect("plan");
    assert_eq!(p.kind, PlanKind::Synchronised);
    assert_eq!(p.extra_s(), 0.0);
    let tracks = tracks_of(&p, &from);
    let mut peak = [0.0f64; 3];
    for k in 0..=4000 {
        let t = 10.0 + p.duration_s * k as f64 / 4000.0;
        for tr in &tracks {
            let s = tr.eval(t);
            peak[0] = peak[0].max((s.v.x * s.v.x + s.v.y * s.v.y).sqrt());
            peak[1] = peak[1].max(s.v.z.abs());
            peak[2] = peak[2].max(s.a.norm());
        }
    }
    let d = lim.for_design();
    assert!(d.max_speed_xy_mps < lim.max_speed_xy_mps);
    assert!(peak[0] <= d.max_speed_xy_mps, "xy {peak:?}");
    assert!(peak[1] <= d.max_speed_z_mps, "z {peak:?}");
    assert!(peak[2] <= d.max_accel_mps2, "a {peak:?}");
    let binding = [
        peak[0] / d.max_speed_xy_mps,
        peak[1] / d.max_speed_z_mps,
        peak[2] / d.max_accel_mps2,
    ];
    let most = binding.iter().copied().fold(0.0, f64::max);
    assert!(most > 0.9, "slack: {binding:?} over {} s", p.duration_s);
    for (i, tr) in tracks.iter().enumerate() {
        assert_eq!(tr.eval(10.0 + p.duration_s).p, to[i]);
    }
}

/// With a margin of 0 the design rides at the limits themselves; with 10 % the same
/// move takes longer by the inverse ratio of the binding limit.
#[test]
fn the_design_margin_slows_the_binding_limit() {
    let from = vec![Vec3::new(0.0, 0.0, 10.0)];
    let to = vec![Vec3::new(0.0, 0.0, 40.0)];
    let none = Limits {
        design_margin: 0.0,
        ..limits()
    };
    let ten = Limits {
        design_margin: 0.1,
        ..limits()
    };
    let a = plan(&from, &to, 0.0, &none, Options::new(&none)).unwrap();
    let b = plan(&from, &to, 0.0, &ten, Options::new(&ten)).unwrap();
    // 1.875 · 30 m / 2 m/s = 28.125 s → 28.25; / 1.8 m/s = 31.25 s.
    assert_eq!(a.duration_s, 28.25);
    assert_eq!(b.duration_s, 31.25);
}

/// Two drones crossing at the midpoint when synchronised: one leaves late and the pair
/// keeps d_min, sampled densely.
#[test]
fn staggering_repairs_a_crossing() {
    let from = vec![Vec3::new(0.0, 10.0, 20.0), Vec3::new(10.0, 0.0, 20.0)];
    let to = vec![Vec3::new(20.0, 10.0, 20.0), Vec3::new(10.0, 20.0, 20.0)];
    let lim = limits();
    let o = Options {
        may_swap: false,
        ..opts()
    };
    let p = plan(&from, &to, 0.0, &lim, o).expect("plan");
    assert_eq!(p.kind, PlanKind::Staggered, "{p:?}");
    assert_eq!(p.staggered, 1);
    assert!(p.close_pairs.is_empty());
    assert!(p.extra_s() > 0.0);
    let tracks = tracks_of(&p, &from);
    let closest = closest_by_brute_force(&tracks, 0.0, p.duration_s, 0.001, 0.0);
    assert!(closest >= lim.min_distance_m, "{closest}");
    assert!(
        (closest - p.min_distance_m).abs() < 1e-3,
        "{closest} {}",
        p.min_distance_m
    );
}

/// A fixed duration below the limits' minimum is refused naming the drone and limit
/// (the check's limits, not the margin's: 18.75 s is 1.875 · 100 m / 10 m/s).
#[test]
fn too_short_fixed_duration_is_refused() {
    let from = vec![Vec3::new(0.0, 0.0, 10.0)];
    let to = vec![Vec3::new(100.0, 0.0, 10.0)];
    let o = Options {
        fixed_s: Some(5.0),
        ..opts()
    };
    match plan(&from, &to, 0.0, &limits(), o) {
        Err(TransitionError::TooShort {
            drone: 0,
            needed_s,
            binding,
            ..
        }) => {
            assert!((needed_s - 18.75).abs() < 1e-9, "{needed_s}");
            assert_eq!(binding, "horizontal speed");
        }
        other => panic!("{other:?}"),
    }
    // At 18.75 s it flies (within the check's limits, above the margin's).
    let o = Options {
        fixed_s: Some(18.75),
        ..opts()
    };
    let p = plan(&from, &to, 0.0, &limits(), o).unwrap();
    assert_eq!(p.duration_s, 18.75);
}

/// A drone overtaking another on its line: the goals, swapped, lower Σd² and make the
/// move synchronised and safe; a manual assignment may not swap, so no plan keeps d_min
/// and the best one is still returned with the pair.
#[test]
fn a_pair_on_one_line_is_swapped_or_reported() {
    let from = vec![Vec3::new(0.0, 0.0, 10.0), Vec3::new(8.0, 0.0, 10.0)];
    let to = vec![Vec3::new(20.0, 0.0, 10.0), Vec3::new(12.0, 0.0, 10.0)];
    let p = plan(&from, &to, 0.0, &limits(), opts()).unwrap();
    assert_eq!(p.goal, vec![1, 0]);
    assert_eq!(p.kind, PlanKind::Synchronised);
    assert!(p.close_pairs.is_empty());
    let manual = Options {
        may_swap: false,
        ..opts()
    };
    let p = plan(&from, &to, 0.0, &limits(), manual).unwrap();
    assert_eq!(p.goal, vec![0, 1]);
    assert_eq!(p.close_pair_count, 1, "{p:?}");
    let c = p.close_pairs[0];
    assert_eq!((c.a, c.b), (0, 1));
    assert!(c.distance_m < 3.0);
    // What the plan says is what its tracks do.
    let tracks = tracks_of(&p, &from);
    let closest = closest_by_brute_force(&tracks, 0.0, p.duration_s, 0.001, 0.0);
    assert!((closest - c.distance_m).abs() < 1e-2, "{closest} {c:?}");
}

/// A 10 × 10 wall at d_min in the xz plane turning into the same wall in the yz plane
/// (straight paths meet at the axis): a plan that keeps d_min, checked by brute force at
/// a step ten times finer than the planner's, ends where it should.
#[test]
fn a_wall_turning_at_d_min_keeps_the_minimum_distance() {
    let lim = limits();
    let d = lim.min_distance_m;
    let wall = |plane_x: bool| -> Vec<Vec3> {
        (0..100)
            .map(|i| {
                let u = ((i % 10) as f64 - 4.5) * d;
                let z = 20.0 + (i / 10) as f64 * d;
                if plane_x {
                    Vec3::new(u, 0.0, z)
                } else {
                    Vec3::new(0.0, u, z)
                }
            })
            .collect()
    };
    let (from, to) = (wall(true), wall(false));
    // The optimal assignment: drone i to point i (the same row and column offset).
    let p = plan(&from, &to, 0.0, &lim, opts()).unwrap();
    assert!(p.close_pairs.is_empty(), "{:?}", p.close_pairs);
    assert_ne!(p.kind, PlanKind::Synchronised);
    let tracks = tracks_of(&p, &from);
    let closest = closest_by_brute_force(&tracks, 0.0, p.duration_s, 0.01, lim.min_nav_altitude_m);
    assert!(closest >= d * (1.0 - 1e-9), "{closest}");
    for (i, tr) in tracks.iter().enumerate() {
        assert!((tr.eval(p.duration_s).p - to[p.goal[i]]).norm() < 1e-9);
    }
}

/// The detour's first and last phases only scale: every pairwise distance grows by
/// exactly λ, and along the shared profile never drops below the formation's; the
/// scaled formation stays within the bounds.
#[test]
fn scaling_a_formation_never_brings_two_drones_closer() {
    let lim = limits();
    let pts: Vec<Vec3> = (0..27)
        .map(|i| {
            Vec3::new(
                (i % 3) as f64 * 3.0,
                (i / 3 % 3) as f64 * 3.0,
                10.0 + (i / 9) as f64 * 3.0,
            )
        })
        .collect();
    let scaled = expand::scale(&pts, 1.5, &Bounds::of_limits(&lim)).unwrap();
    for i in 0..pts.len() {
        for j in i + 1..pts.len() {
            let d0 = (pts[i] - pts[j]).norm();
            let d1 = (scaled[i] - scaled[j]).norm();
            assert!((d1 - 1.5 * d0).abs() < 1e-9, "{d0} {d1}");
            for k in 0..=100 {
                let s = quintic(k as f64 / 100.0).0;
                let (a, b) = (
                    pts[i] + (scaled[i] - pts[i]) * s,
                    pts[j] + (scaled[j] - pts[j]) * s,
                );
                assert!((a - b).norm() >= d0 - 1e-12);
            }
        }
    }
    // Within the bounds: the lowest point stays above the floor.
    let low: Vec<Vec3> = pts.iter().map(|p| p - Vec3::new(0.0, 0.0, 7.0)).collect();
    let scaled = expand::scale(&low, 1.5, &Bounds::of_limits(&lim)).unwrap();
    assert!(scaled.iter().all(|p| p.z >= lim.min_nav_altitude_m - 1e-12));
}

/// A move that would take more than a day within the limits is refused naming the
/// binding limit's field and value, before any sampling.
#[test]
fn a_move_longer_than_a_day_is_refused_naming_the_limit() {
    let from = vec![Vec3::new(0.0, 0.0, 10.0)];
    let to = vec![Vec3::new(0.0, 0.0, 10_000.0)];
    let lim = Limits {
        max_speed_z_mps: 0.1,
        ..limits()
    };
    match plan(&from, &to, 0.0, &lim, Options::new(&lim)) {
        Err(e @ TransitionError::TooLong { field, .. }) => {
            assert_eq!(field, "max_speed_z_mps");
            let text = e.describe(|i| format!("Drone {}", i + 1));
            assert!(text.contains("limits.max_speed_z_mps = 0.1"), "{text}");
            assert!(text.contains("86400"), "{text}");
        }
        other => panic!("{other:?}"),
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(32))]

    /// Property "the planner's work is bounded": for any limits at the low end of their
    /// allowed ranges and any crossing moves of a few drones, `plan` returns (a plan or
    /// a refusal of the limits) after at most its stated budget: per scan at most
    /// MAX_TRANSITION_SAMPLES / n frames plus n² refinements each, at most
    /// 2·MAX_REPAIR_ROUNDS + 16 scans, and per staggering attempt (at most nine) the
    /// budget plus one last drone's candidates.
    #[test]
    fn planner_work_is_bounded_for_small_limits(
        d_min in 0.1f64..0.5,
        v_xy in 0.1f64..0.5,
        v_z in 0.1f64..0.5,
        a in 0.1f64..0.5,
        spread in 1.0f64..20.0,
    ) {
        let lim = Limits {
            min_distance_m: d_min,
            max_speed_xy_mps: v_xy,
            max_speed_z_mps: v_z,
            max_accel_mps2: a,
            ..limits()
        };
        proptest::prop_assert!(lim.validate().is_ok());
        // Four drones crossing through one point (conflicts to stagger).
        let from: Vec<Vec3> = (0..4)
            .map(|i| {
                let ang = std::f64::consts::FRAC_PI_2 * i as f64;
                Vec3::new(spread * ang.cos(), spread * ang.sin(), 10.0)
            })
            .collect();
        let to: Vec<Vec3> = from.iter().map(|p| Vec3::new(-p.x, -p.y, p.z + 1.0)).collect();
        let n = from.len() as u64;
        let scans = 2 * MAX_REPAIR_ROUNDS as u64 + 16;
        let per_scan = MAX_TRANSITION_SAMPLES / n + 1 + (MAX_TRANSITION_SAMPLES / n + 1) * n * n;
        let per_attempt = STAGGER_BUDGET + (MAX_DELAY_CANDIDATES + 2) * (1 + n) + n;
        let budget = scans * per_scan + 9 * per_attempt;
        match plan(&from, &to, 0.0, &lim, Options::new(&lim)) {
            Ok(p) => proptest::prop_assert!(p.iterations <= budget, "{} > {budget}", p.iterations),
            Err(TransitionError::TooLong { .. }) | Err(TransitionError::TooManySamples { .. }) => {}
            Err(other) => proptest::prop_assert!(false, "{other:?}"),
        }
    }
}

/// The segment distance the staggering's prefilter uses is the minimum over both
/// segments, checked against dense sampling for random segments (parallel, crossing,
/// degenerate to points).
#[test]
fn segment_distance_is_the_minimum_over_both_segments() {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 20.0 - 10.0
    };
    for case in 0..300 {
        let mut v = || Vec3::new(next(), next(), next());
        let (p0, mut p1, q0, mut q1) = (v(), v(), v(), v());
        match case % 5 {
            0 => p1 = p0,
            1 => q1 = q0 + (p1 - p0) * 0.7,
            2 => q1 = q0,
            _ => {}
        }
        let d = motion::segment_distance(p0, p1, q0, q1);
        let mut brute = f64::INFINITY;
        for a in 0..=200 {
            for b in 0..=200 {
                let (s, t) = (a as f64 / 200.0, b as f64 / 200.0);
                brute = brute.min(((p0 + (p1 - p0) * s) - (q0 + (q1 - q0) * t)).norm());
            }
        }
        assert!(d <= brute + 1e-9, "case {case}: {d} > {brute}");
        let step = ((p1 - p0).norm() + (q1 - q0).norm()) / 200.0;
        assert!(d >= brute - step, "case {case}: {d} < {brute} - {step}");
    }
}

/// Swapping the goals of a pair lowers Σd² exactly when the test says so, and the test
/// does not change when either formation is scaled or moved.
#[test]
fn the_swap_test_is_the_change_in_the_sum_of_squares() {
    let a = [Vec3::new(0.0, 0.0, 10.0), Vec3::new(4.0, 1.0, 12.0)];
    let b = [Vec3::new(9.0, 2.0, 15.0), Vec3::new(3.0, -1.0, 11.0)];
    let cost = |b0: Vec3, b1: Vec3| (a[0] - b0).norm_squared() + (a[1] - b1).norm_squared();
    let lowers = cost(b[1], b[0]) < cost(b[0], b[1]);
    assert!(lowers, "the example is one a swap improves");
    assert_eq!(expand::swap_lowers_cost(&a, &b, 0, 1), lowers);
    let scaled_a: Vec<Vec3> = a
        .iter()
        .map(|p| p * 1.4 + Vec3::new(5.0, 0.0, 1.0))
        .collect();
    let scaled_b: Vec<Vec3> = b
        .iter()
        .map(|p| p * 1.2 - Vec3::new(0.0, 3.0, 0.0))
        .collect();
    assert!(expand::swap_lowers_cost(&scaled_a, &scaled_b, 0, 1));
    let swapped = [b[1], b[0]];
    assert!(!expand::swap_lowers_cost(&a, &swapped, 0, 1));
}

/// Four hundred drones sent by hand through one point (a grid mirrored about its
/// centre): at the crossing every drone is within a metre of the others. The scan
/// reports the crowd's closest pair instead of listing its ~80,000 pairs, and the
/// planner returns its best plan, with close pairs, within bounded work.
#[test]
fn a_crowd_through_one_point_is_reported_not_enumerated() {
    let lim = limits();
    let from: Vec<Vec3> = (0..400)
        .map(|i| {
            Vec3::new(
                ((i % 20) as f64 - 9.5) * 3.0,
                ((i / 20) as f64 - 9.5) * 3.0,
                30.0,
            )
        })
        .collect();
    let to: Vec<Vec3> = from.iter().map(|p| Vec3::new(-p.x, -p.y, p.z)).collect();
    let o = Options {
        may_swap: false,
        ..opts()
    };
    let p = plan(&from, &to, 0.0, &lim, o).unwrap();
    assert!(p.close_pair_count > 0);
    assert!(p.close_pairs[0].distance_m < 1.0, "{:?}", p.close_pairs[0]);
    assert!(p.iterations < 200_000_000, "{}", p.iterations);
}
