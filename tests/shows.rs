//! Contract of the show tools: a storyboard compiles into the same show bytes every
//! time; the example show passes the safety check and stays within its limits at
//! every sample; the failing example fails with the violations its comments list;
//! Skybrush zips round-trip byte for byte, also from a file written the way Skybrush
//! Studio writes it; and every kind of bad input exits 2 with a message naming the
//! file and the field, line or glyph, writing nothing.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{TempDir, repo, swarmshow_exe};
use swarmshow::run::worker_pool;
use swarmshow::show::check::{Limits, ShowFrames, check};
use swarmshow::show::files::{design_file, load};
use swarmshow::show::skybrush::{read_zip, zip_bytes};
use swarmshow::show::{EntryKind, Show};
use swarmshow::workers::Workers;

fn example() -> PathBuf {
    repo().join("config/shows/example.toml")
}

fn no_progress() -> impl FnMut(u64, u64) {
    |_, _| {}
}

/// Run the CLI; (exit code, stdout, stderr).
fn cli(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(swarmshow_exe())
        .args(args)
        .output()
        .expect("run swarmshow");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn example_show_is_large_enough_and_passes_the_check() {
    let d = design_file(&example(), Workers::Here, &mut no_progress()).expect("example compiles");
    let show = &d.show;
    assert!(show.drones.len() >= 100, "{} drones", show.drones.len());
    let formations = d
        .entries
        .iter()
        .filter(|e| e.kind == EntryKind::Formation)
        .count();
    assert!(formations >= 4, "{formations} formations");
    assert!(
        d.entries.iter().any(|e| e.kind == EntryKind::Travel),
        "the example has a travel segment"
    );
    assert!(
        (120.0..=240.0).contains(&show.duration_s),
        "duration {} s",
        show.duration_s
    );
    let report = check(show, &show.limits, 4.0, Workers::Here, &mut no_progress()).expect("check");
    assert!(report.passed(), "{report}");
    // The same report, to the bit, on a pool of one thread per core.
    let pool = worker_pool().expect("worker threads");
    let pooled = check(
        show,
        &show.limits,
        4.0,
        Workers::Pool(&pool),
        &mut no_progress(),
    )
    .expect("check");
    assert_eq!(format!("{pooled:?}"), format!("{report:?}"));
    assert!(report.min_distance_m.is_some_and(|d| d >= 3.0));
}

/// Sampled at 50 Hz, no drone of the example exceeds a speed or acceleration limit
/// and its position and velocity never jump.
#[test]
fn example_show_stays_within_its_limits_at_every_sample() {
    let d = design_file(&example(), Workers::Here, &mut no_progress()).expect("example compiles");
    let show = &d.show;
    let lim = &show.limits;
    let tol = 1.0 + 1e-9;
    let n = show.drones();
    let mut now = vec![Default::default(); n];
    let mut prev = vec![Default::default(); n];
    let dt = 0.02;
    let steps = (show.duration_s / dt).ceil() as usize;
    show.fill(0.0, &mut prev);
    let mut max_jump: f64 = 0.0;
    for k in 1..=steps {
        let t = (k as f64 * dt).min(show.duration_s);
        show.fill(t, &mut now);
        for (i, s) in now.iter().enumerate() {
            let vxy = (s.v.x * s.v.x + s.v.y * s.v.y).sqrt();
            assert!(
                vxy <= lim.max_speed_xy_mps * tol,
                "drone {i} t {t}: vxy {vxy}"
            );
            assert!(
                s.v.z.abs() <= lim.max_speed_z_mps * tol,
                "drone {i} t {t}: vz {}",
                s.v.z
            );
            assert!(
                s.a.norm() <= lim.max_accel_mps2 * tol,
                "drone {i} t {t}: a {}",
                s.a.norm()
            );
            // Between 20 ms samples a drone moves at most v_max·dt (+ slack): no jumps.
            let moved = (s.p - prev[i].p).norm();
            max_jump = max_jump.max(moved);
            assert!(moved <= 10.5 * dt, "drone {i} jumps {moved} m at t {t}");
        }
        std::mem::swap(&mut now, &mut prev);
    }
    assert!(max_jump > 0.0);
    // Every drone ends on the ground at a home position, at rest.
    show.fill(show.duration_s, &mut now);
    for s in &now {
        assert!(s.p.z.abs() < 1e-9 && s.v.norm() < 1e-9);
    }
}

#[test]
fn the_failing_example_fails_with_the_violations_it_lists() {
    let path = repo().join("config/shows/fails_check.toml");
    let loaded = load(&path, Workers::Here, &mut no_progress()).expect("compiles");
    let report = check(
        &loaded.show,
        &loaded.limits,
        4.0,
        Workers::Here,
        &mut no_progress(),
    )
    .expect("check");
    assert!(!report.passed());
    let count = |c: &str| report.violations.iter().filter(|v| v.check == c).count();
    assert_eq!(count("min_distance"), 23, "{report}");
    assert_eq!(count("max_altitude"), 9, "{report}");
    for c in ["max_speed_xy", "max_speed_z", "max_speed_z_up", "max_accel"] {
        assert_eq!(count(c), 0, "{c}: {report}");
    }
    let first = report
        .violations
        .iter()
        .find(|v| v.check == "min_distance")
        .expect("a close pair");
    // In the mirrored line's transition (20 s to 40.75 s), not before.
    assert!(
        first.t_first_s > 20.0 && first.t_first_s < 40.75,
        "{first:?}"
    );
    let alt = report
        .violations
        .iter()
        .find(|v| v.check == "max_altitude")
        .expect("too high");
    assert!(
        (alt.worst - 35.0).abs() < 1e-9 && alt.limit == 30.0,
        "{alt:?}"
    );

    // The CLI exits 4 and still lists them.
    let (code, out, _) = cli(&["check", path.to_str().expect("utf-8")]);
    assert_eq!(code, 4, "{out}");
    assert!(out.contains("FAILED"), "{out}");
}

#[test]
fn the_same_storyboard_gives_the_same_bytes() {
    // Once on this thread, once on a pool: the threads a compilation is handed change
    // nothing.
    let pool = worker_pool().expect("worker threads");
    let a = design_file(&example(), Workers::Here, &mut no_progress()).expect("compiles");
    let b = design_file(&example(), Workers::Pool(&pool), &mut no_progress()).expect("compiles");
    let za = zip_bytes(&a.show.to_samples(4.0)).expect("zip");
    let zb = zip_bytes(&b.show.to_samples(4.0)).expect("zip");
    assert!(za == zb, "two compilations of one storyboard differ");
}

/// write → read → write gives identical files, and reading gives the written samples;
/// the streamed write (on any threads) gives the bytes of the samples held whole.
#[test]
fn skybrush_round_trip_is_byte_identical() {
    let tmp = TempDir::new("show-roundtrip");
    std::fs::create_dir_all(&tmp.0).expect("mkdir");
    let d = design_file(&example(), Workers::Here, &mut no_progress()).expect("compiles");
    let first = tmp.0.join("first.zip");
    let second = tmp.0.join("second.zip");
    let pooled = tmp.0.join("pooled.zip");
    swarmshow::show::files::write_skybrush(&d.show, &first, 4.0, Workers::Here).expect("write");
    let pool = worker_pool().expect("worker threads");
    swarmshow::show::files::write_skybrush(&d.show, &pooled, 4.0, Workers::Pool(&pool))
        .expect("write");
    let whole = zip_bytes(&d.show.to_samples(4.0)).expect("zip");
    assert!(
        std::fs::read(&first).expect("read") == whole,
        "streamed != whole"
    );
    assert!(
        std::fs::read(&pooled).expect("read") == whole,
        "on a pool != whole"
    );
    let read = read_zip(&first).expect("read back");
    assert_eq!(read.len(), d.show.drones.len());
    let again = Show::from_samples("again", &read).expect("a show");
    let resampled = again.to_samples(4.0);
    for (a, b) in resampled.iter().zip(&read) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.times_ms, b.times_ms, "{}", a.name);
        assert_eq!(a.colours, b.colours, "{}", a.name);
        if let Some(k) = (0..a.positions.len()).find(|&k| a.positions[k] != b.positions[k]) {
            panic!(
                "{} at {} ms: read {:?}, resampled {:?}",
                a.name, a.times_ms[k], b.positions[k], a.positions[k]
            );
        }
    }
    swarmshow::show::files::write_skybrush(&again, &second, 4.0, Workers::Here).expect("write");
    let (a, b) = (
        std::fs::read(&first).expect("read"),
        std::fs::read(&second).expect("read"),
    );
    assert!(a == b, "write → read → write changed the file");
}

/// A zip as Skybrush Studio writes one (its header, number format, file naming;
/// made by `tests/fixtures/skybrush/make_skybrush_fixture.py`) is read and checked.
#[test]
fn a_skybrush_studio_zip_is_read_and_checked() {
    let fixture = repo().join("tests/fixtures/skybrush/skybrush_3drones.zip");
    let loaded = load(&fixture, Workers::Here, &mut no_progress()).expect("read the fixture");
    let names: Vec<String> = (0..loaded.show.drones())
        .map(|i| loaded.show.name(i))
        .collect();
    assert_eq!(names, ["Drone_1", "Drone_2", "Drone_10"]);
    let (code, out, err) = cli(&["check", fixture.to_str().expect("utf-8")]);
    assert!(code == 0 || code == 4, "{code}: {out} {err}");
}

#[test]
fn design_writes_the_zip_and_json_report_with_the_documented_keys() {
    let tmp = TempDir::new("show-design-cli");
    std::fs::create_dir_all(&tmp.0).expect("mkdir");
    let zip = tmp.0.join("show.zip");
    let json = tmp.0.join("report.json");
    let (code, out, err) = cli(&[
        "design",
        example().to_str().expect("utf-8"),
        "-o",
        zip.to_str().expect("utf-8"),
        "--json",
        json.to_str().expect("utf-8"),
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("PASSED"), "{out}");
    let drones = read_zip(&zip).expect("zip readable");
    assert!(drones.len() >= 100);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
    for key in [
        "drones",
        "duration_s",
        "min_distance_m",
        "min_distance_pair",
        "min_distance_t_s",
        "max_altitude_m",
        "max_speed_xy_mps",
        "max_speed_z_mps",
        "max_accel_mps2",
        "violations",
        "passed",
        "timeline",
    ] {
        assert!(v.get(key).is_some(), "report lacks {key}: {v}");
    }
    assert_eq!(v["passed"], true);
    assert_eq!(v["drones"].as_u64(), Some(drones.len() as u64));
}

/// One bad storyboard: the example's home grid and one formation given as `steps`.
fn storyboard(dir: &Path, name: &str, steps: &str) -> PathBuf {
    let text = format!("name = \"{name}\"\n[home]\nrows = 2\ncols = 5\nspacing_m = 4.0\n{steps}");
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).expect("write storyboard");
    p
}

/// Each bad input exits 2, names what is wrong, and writes no output file.
#[test]
fn bad_input_exits_2_naming_the_problem_and_writes_nothing() {
    let tmp = TempDir::new("show-bad-input");
    std::fs::create_dir_all(&tmp.0).expect("mkdir");
    let d = &tmp.0;
    std::fs::write(
        d.join("bad_row.csv"),
        "Name,x_m,y_m,z_m,Red,Green,Blue\nA,0,0,20,255,0,0\nB,4,0,twenty,255,0,0\n",
    )
    .expect("csv");
    let ring = |count: &str| {
        format!(
            "[[steps]]\nkind = \"formation\"\nname = \"r\"\n[[steps.parts]]\nshape = \
             \"ring\"\n{count}radius_m = 20.0\ncenter = [0.0, 0.0, 30.0]\n"
        )
    };
    let cases: Vec<(PathBuf, Vec<&str>)> = vec![
        (
            storyboard(d, "too_few_points", &ring("count = 7\n")),
            vec!["steps[0]", "7 points", "10 drones"],
        ),
        (
            storyboard(
                d,
                "too_close",
                "[[steps]]\nkind = \"formation\"\nname = \"tight\"\n[[steps.parts]]\n\
                 shape = \"grid\"\nrows = 2\ncols = 5\nspacing_m = 1.0\ncenter = [0.0, 0.0, 30.0]\n",
            ),
            vec!["steps[0]", "below limits.min_distance_m"],
        ),
        (
            storyboard(
                d,
                "impossible",
                "[[steps]]\nkind = \"formation\"\nname = \"r\"\ntransition = { duration_s = 2.0 }\n\
                 [[steps.parts]]\nshape = \"ring\"\nradius_m = 20.0\ncenter = [0.0, 0.0, 30.0]\n",
            ),
            vec!["steps[0]", "needs at least", "fixed at 2.00 s"],
        ),
        (
            storyboard(
                d,
                "csv_row",
                "[[steps]]\nkind = \"formation\"\nname = \"c\"\n[[steps.parts]]\n\
                 shape = \"csv\"\nfile = \"bad_row.csv\"\n",
            ),
            vec!["bad_row.csv", "line 3"],
        ),
        (
            storyboard(
                d,
                "glyph",
                "[[steps]]\nkind = \"formation\"\nname = \"t\"\n[[steps.parts]]\n\
                 shape = \"text\"\ntext = \"HI~\"\npixel_m = 4.0\ncenter = [0.0, 0.0, 30.0]\n",
            ),
            vec!["steps[0].parts[0]", "'~'"],
        ),
        (
            storyboard(d, "unknown_field", &ring("count = 10\ncolor = \"red\"\n")),
            vec!["unknown field", "color"],
        ),
    ];
    for (file, expect) in &cases {
        let out = d.join("out.zip");
        let (code, stdout, err) = cli(&[
            "design",
            file.to_str().expect("utf-8"),
            "-o",
            out.to_str().expect("utf-8"),
        ]);
        assert_eq!(code, 2, "{}: {stdout}\n{err}", file.display());
        let name = file.file_name().expect("name").to_string_lossy();
        assert!(err.contains(&*name), "error does not name the file: {err}");
        for e in expect {
            assert!(
                err.contains(e),
                "{}: expected {e:?} in: {err}",
                file.display()
            );
        }
        assert!(!out.exists(), "{}: wrote {}", file.display(), out.display());
    }
    // A zip with no CSV inside.
    let empty = d.join("no_csv.zip");
    {
        let f = std::fs::File::create(&empty).expect("zip");
        let mut w = zip::ZipWriter::new(f);
        w.start_file("README.txt", zip::write::SimpleFileOptions::default())
            .expect("entry");
        std::io::Write::write_all(&mut w, b"no drones here").expect("write");
        w.finish().expect("finish");
    }
    let (code, _, err) = cli(&["check", empty.to_str().expect("utf-8")]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no_csv.zip"), "{err}");
    // A limit out of range on the command line.
    let (code, _, err) = cli(&[
        "check",
        example().to_str().expect("utf-8"),
        "--min-distance=-1",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("min_distance_m"), "{err}");
}

/// Limits from the command line override the storyboard's: a tighter altitude limit
/// turns the passing example into a failing one.
#[test]
fn command_line_limits_override_the_storyboard() {
    let (code, out, _) = cli(&[
        "check",
        example().to_str().expect("utf-8"),
        "--max-altitude",
        "40",
    ]);
    assert_eq!(code, 4, "{out}");
    assert!(out.contains("max_altitude"), "{out}");
    let lim = Limits::default();
    assert_eq!(lim.min_distance_m, 3.0);
}
