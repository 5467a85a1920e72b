//! Transitions that always fly (issue 25): between any two formations that keep the
//! minimum distance, the planner returns a plan, and the plan keeps d_min — judged by
//! the safety check sampling the planned tracks at 25 fps, not by the planner's own
//! samples; and the storyboard a new designer writes (a home grid at d_min, a sphere, a
//! text beside a sphere, a cube, all spaced below √2·d_min) designs and passes.
//!
//! `SWARMSHOW_TRANSITION_CASES` (default 10) sets the number of random formation pairs,
//! `SWARMSHOW_TRANSITION_SEED` (default 25) their seed.

mod common;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

use common::{TempDir, repo, swarmshow_exe};
use swarmshow::Vec3;
use swarmshow::show::check::{Limits, check};
use swarmshow::show::track::{ColourTrack, Track};
use swarmshow::show::transition::{self, Options, PlanKind};
use swarmshow::show::{Entry, EntryKind, Show, ShowDrone, assign};
use swarmshow::workers::Workers;

/// The rate the independent check samples the planned tracks at, frames per second.
const CHECK_FPS: f64 = 25.0;

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .map(|v| {
            v.parse()
                .unwrap_or_else(|_| panic!("{name}={v:?}: a whole number"))
        })
        .unwrap_or(default)
}

/// SplitMix64: the test's own portable generator for shapes drawn from one seed.
struct Mix(u64);

impl Mix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Smallest distance between two points (brute force: the test's own measure).
fn spacing(p: &[Vec3]) -> f64 {
    let mut m = f64::INFINITY;
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            m = m.min((p[i] - p[j]).norm());
        }
    }
    m
}

/// A formation of `n` points whose closest pair is `s` apart (kinds: 0 grid, 1
/// sphere, 2 text, 3 ring, 4 cloud), its lowest point at z = 0, centred on the z axis.
fn formation(kind: u8, n: usize, s: f64, rng: &mut Mix) -> Vec<Vec3> {
    let mut p: Vec<Vec3> = match kind {
        // A wall in the xz plane, four times as wide as tall.
        0 => {
            let rows = ((n as f64 / 4.0).sqrt().ceil() as usize).max(1);
            let cols = n.div_ceil(rows);
            (0..n)
                .map(|i| Vec3::new((i % cols) as f64 * s, 0.0, (i / cols) as f64 * s))
                .collect()
        }
        // A Fibonacci sphere, rescaled so that its closest pair is s apart.
        1 => {
            let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
            let pts: Vec<Vec3> = (0..n)
                .map(|i| {
                    let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                    let r = (1.0 - z * z).sqrt();
                    let a = golden * i as f64;
                    Vec3::new(r * a.cos(), r * a.sin(), z)
                })
                .collect();
            let k = s / spacing(&pts);
            pts.iter().map(|q| q * k).collect()
        }
        // Text: a random half of the pixels of a wide xz raster lit.
        2 => {
            let rows = ((n as f64 / 2.0).sqrt().ceil() as usize).max(2);
            let cols = (2 * n).div_ceil(rows);
            let mut cells: Vec<usize> = (0..rows * cols).collect();
            for i in (1..cells.len()).rev() {
                let j = (rng.next() % (i as u64 + 1)) as usize;
                cells.swap(i, j);
            }
            cells[..n]
                .iter()
                .map(|&c| Vec3::new((c % cols) as f64 * s, 0.0, (c / cols) as f64 * s))
                .collect()
        }
        // A horizontal ring whose neighbours are s apart.
        3 => {
            let r = s / (2.0 * (std::f64::consts::PI / n as f64).sin());
            (0..n)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / n as f64;
                    Vec3::new(r * a.cos(), r * a.sin(), 0.0)
                })
                .collect()
        }
        // A cloud: random points in a box, none closer than s (a CSV formation).
        _ => {
            let side = (n as f64 * 4.0).cbrt() * s;
            let mut pts: Vec<Vec3> = Vec::with_capacity(n);
            while pts.len() < n {
                let q = Vec3::new(
                    rng.unit() * side,
                    rng.unit() * side,
                    0.5 * rng.unit() * side,
                );
                if pts.iter().all(|o| (o - q).norm() >= s) {
                    pts.push(q);
                }
            }
            let k = s / spacing(&pts);
            pts.iter().map(|q| q * k).collect()
        }
    };
    let lo = p.iter().fold(Vec3::repeat(f64::INFINITY), |a, q| a.inf(q));
    let hi = p
        .iter()
        .fold(Vec3::repeat(f64::NEG_INFINITY), |a, q| a.sup(q));
    let c = Vec3::new(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), lo.z);
    for q in &mut p {
        *q -= c;
    }
    p
}

/// The planned transition as a show: every drone at rest at its start, then the plan.
fn show_of(from: &[Vec3], plan: &transition::TransitionPlan, lim: &Limits) -> Show {
    let drones = from
        .iter()
        .enumerate()
        .map(|(i, &p)| ShowDrone {
            name: format!("Drone {}", i + 1),
            home: Vec3::new(p.x, p.y, 0.0),
            track: Track::at_rest(p),
            colour: ColourTrack::constant([255, 255, 255]),
        })
        .collect::<Vec<_>>();
    let mut tracks: Vec<Track> = drones.iter().map(|d| d.track.clone()).collect();
    transition::append(plan, &mut tracks);
    let end = plan.t0 + plan.duration_s;
    Show {
        name: "transition".into(),
        drones: drones
            .into_iter()
            .zip(tracks)
            .map(|(d, track)| ShowDrone { track, ..d })
            .collect(),
        timeline: vec![Entry {
            name: "to".into(),
            kind: EntryKind::Formation,
            t_start_s: 0.0,
            t_arrive_s: end,
            t_end_s: end,
        }],
        limits: lim.clone(),
        obstacles: Vec::new(),
        airspace: None,
        duration_s: end,
    }
}

/// Property "a transition between formations that keep d_min always keeps d_min": for
/// random pairs of grids, spheres, texts, rings and clouds of 50 to 1,000 drones,
/// spaced from d_min to √2·d_min, matched optimally, the planner returns a plan with no
/// close pair, and the safety check of its tracks at 25 fps finds no violation of any
/// limit. Some of the cases must have needed help (else the test proves nothing).
#[test]
fn any_two_valid_formations_are_joined_without_a_close_pair() {
    let lim = Limits::default();
    let d = lim.min_distance_m;
    let seed = env_u64("SWARMSHOW_TRANSITION_SEED", 25);
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    let config = Config {
        cases: env_u64("SWARMSHOW_TRANSITION_CASES", 10) as u32,
        failure_persistence: None,
        max_shrink_iters: 0,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &key));
    let pool = swarmshow::run::worker_pool().unwrap();
    let helped = std::cell::Cell::new(0usize);
    let strategy = (
        50usize..=1000,
        0u8..5,
        0u8..5,
        1.0f64..=std::f64::consts::SQRT_2,
        1.0f64..=std::f64::consts::SQRT_2,
        -40.0f64..40.0,
        -40.0f64..40.0,
        (10.0f64..30.0, 10.0f64..30.0),
        any::<u64>(),
    );
    let result = runner.run(
        &strategy,
        |(n, ka, kb, sa, sb, dx, dy, (za, zb), shape_seed)| {
            let mut rng = Mix(shape_seed);
            let lift = |p: Vec<Vec3>, off: Vec3| p.into_iter().map(|q| q + off).collect::<Vec<_>>();
            let from = lift(formation(ka, n, sa * d, &mut rng), Vec3::new(0.0, 0.0, za));
            let points = lift(formation(kb, n, sb * d, &mut rng), Vec3::new(dx, dy, zb));
            let a = assign::optimal(&from, &points, Workers::Pool(&pool))
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            let to: Vec<Vec3> = a.target_of.iter().map(|&j| points[j]).collect();
            let plan = transition::plan(&from, &to, 0.0, &lim, Options::new(&lim))
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            let case = format!(
                "{n} drones, kinds {ka} → {kb}, spacing {:.3} → {:.3} m: {} (+{:.2} s)",
                sa * d,
                sb * d,
                plan.kind.as_str(),
                plan.extra_s()
            );
            eprintln!("{case}");
            prop_assert!(
                plan.close_pairs.is_empty(),
                "{case}: {:?}",
                plan.close_pairs
            );
            if plan.kind != PlanKind::Synchronised {
                helped.set(helped.get() + 1);
            }
            let show = show_of(&from, &plan, &lim);
            let report = check(&show, &lim, CHECK_FPS, Workers::Pool(&pool), &mut |_, _| {})
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            prop_assert!(
                report.passed(),
                "{case}: {:?}",
                &report.violations[..report.violations.len().min(5)]
            );
            // Every drone ends at its point.
            for (i, tr) in show.drones.iter().enumerate() {
                let end = tr.track.eval(show.duration_s).p;
                prop_assert!((end - to[plan.goal[i]]).norm() < 1e-9, "{case}: drone {i}");
            }
            Ok(())
        },
    );
    if let Err(e) = result {
        panic!("{e}");
    }
    assert!(helped.get() > 0, "no case needed staggering or a detour");
}

/// `swarmshow design BOARD --fps FPS --json` into `dir`: it must exit 0; its stdout and
/// the JSON report.
fn design(board: &std::path::Path, fps: u32, dir: &TempDir) -> (String, serde_json::Value) {
    let json = dir.0.join("report.json");
    let run = std::process::Command::new(swarmshow_exe())
        .arg("design")
        .arg(board)
        .args(["--fps", &fps.to_string(), "-o"])
        .arg(dir.0.join("show.zip"))
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout).into_owned();
    assert_eq!(
        run.status.code(),
        Some(0),
        "{stdout}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    (stdout, report)
}

/// `config/shows/dense.toml`, the storyboard a new designer writes: 500 drones on a home
/// grid 3 m apart (the minimum distance) into a sphere, into a text 3.5 m a pixel with a
/// sphere beside it, into a cube 4 m apart — every spacing below √2·d_min. It designs
/// (exit 0), every transition without a close pair, and the check at 10 fps passes.
#[test]
fn the_designers_storyboard_designs_without_a_close_pair() {
    let dir = TempDir::new("designer");
    std::fs::create_dir_all(&dir.0).unwrap();
    let (stdout, report) = design(&repo().join("config/shows/dense.toml"), 10, &dir);
    assert!(stdout.contains("PASSED"), "{stdout}");
    assert_eq!(report["close_pairs"], 0, "{report}");
    let timeline = report["timeline"].as_array().unwrap();
    let kinds: Vec<&str> = timeline.iter().filter_map(|e| e["plan"].as_str()).collect();
    // Every transition needed help, and none left a close pair.
    assert_eq!(kinds.len(), 4, "{timeline:?}");
    assert!(kinds.iter().all(|k| *k != "synchronised"), "{kinds:?}");
    assert!(
        timeline.iter().all(|e| e["close_pairs"] == 0),
        "{timeline:?}"
    );
    assert!(report["min_distance_m"].as_f64().unwrap() >= 3.0 * (1.0 - 1e-9));
}

/// A home grid tighter than the minimum distance (1.5 m, as real fleets stand) takes
/// off in layers and lands in them: the show passes the check with no close pair above
/// the minimum navigation altitude, and the report says how many layers it took.
#[test]
fn a_tight_home_grid_takes_off_and_lands_in_layers() {
    let dir = TempDir::new("tight-home");
    std::fs::create_dir_all(&dir.0).unwrap();
    let board = dir.0.join("tight.toml");
    std::fs::write(&board, TIGHT_HOME).unwrap();
    let (stdout, report) = design(&board, 20, &dir);
    assert!(stdout.contains("layered ×4"), "{stdout}");
    assert_eq!(report["close_pairs"], 0, "{report}");
    let timeline = report["timeline"].as_array().unwrap();
    assert_eq!(timeline[0]["layers"], 4, "{:?}", timeline[0]);
    assert_eq!(timeline.last().unwrap()["layers"], 4);
}

const TIGHT_HOME: &str = r#"
name = "tight-home"

[home]
rows = 8
cols = 8
spacing_m = 1.5

[takeoff]
altitude_m = 6.0

[[steps]]
kind = "formation"
name = "wall"
hold_s = 5.0
[[steps.parts]]
shape = "grid"
rows = 4
cols = 16
spacing_m = 3.0
center = [0.0, 0.0, 30.0]
"#;
