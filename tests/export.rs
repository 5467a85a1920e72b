//! Contract of `swarmshow export --format csv|parquet`: the flight table holds the
//! log's values bit for bit (every column; every row of a small flight, a sample of a
//! show flight) in both formats, its slot columns are the analysis's and the show
//! check's P_i^d(t), and the Parquet file read back with the same crate has the
//! columns and types docs/export.md documents; `--every`, `--drones` and `--fields`
//! select exactly what they say; the events table lists every event of the run's
//! summary; bad input (no log, a log of another version, an unknown drone or field)
//! exits with status 2 naming what is wrong and what is allowed, and a failed export
//! leaves no file behind.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use swarmshow::Vec3;
use swarmshow::analysis::{RunData, Summary};
use swarmshow::config::ValidScenario;
use swarmshow::export::{ExportOptions, Format, export};
use swarmshow::faults::Fault;
use swarmshow::log::{Event, LogFrame, RunLog};
use swarmshow::msg::{failsafe, nav_mode};
use swarmshow::run::run_in_process;
use swarmshow::show::flown::FlownShow;
use swarmshow::transport::Layout;

/// Generous: every flight here takes a few seconds in a release build.
const DEADLINE: Duration = Duration::from_secs(300);

/// The tiny scenario of tests/common (4 drones, every tick logged, disturbances and
/// gusts), with drone 3 moved within R_d of drones 0 and 1 so the repulsive field
/// acts, the translational observer on, a desired yaw, and faults that give events of
/// several kinds.
fn tiny_with_faults() -> ValidScenario {
    let mut s = common::tiny(600).into_inner();
    s.drones[3].offset = [-1.0, 0.0, 0.0];
    s.drones[3].start = None;
    s.control.translational_observer_rad_s = Some(1.5);
    // A desired yaw, so ψ^d is not zero all along.
    s.leader.yaw_deg = 10.0;
    for f in [
        "link_drop:from=0,to=1,ticks=50..150,both",
        "packet_loss:p=0.3",
        "crash:drone=2,tick=400",
    ] {
        s.faults.push(Fault::parse(f).expect("a valid fault"));
    }
    s.validated().expect("valid scenario")
}

fn fly(s: &ValidScenario, dir: &Path) -> Summary {
    run_in_process(s, None, Layout::Sequential, dir, false).expect("flight completes")
}

fn opts(format: Format, out: &Path) -> ExportOptions {
    let mut o = ExportOptions::new(format);
    o.output = Some(out.to_path_buf());
    o
}

/// A minimal RFC 4180 reader: the header and the rows, quoted fields unquoted.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).expect("CSV reads");
    let mut lines = text.lines();
    let split = |line: &str| -> Vec<String> {
        let mut out = vec![String::new()];
        let mut quoted = false;
        let mut chars = line.chars().peekable();
        while let Some(c) = chars.next() {
            match (c, quoted) {
                ('"', false) => quoted = true,
                ('"', true) if chars.peek() == Some(&'"') => {
                    chars.next();
                    out.last_mut().expect("a field").push('"');
                }
                ('"', true) => quoted = false,
                (',', false) => out.push(String::new()),
                (c, _) => out.last_mut().expect("a field").push(c),
            }
        }
        out
    };
    let header = split(lines.next().expect("a header line"));
    let rows = lines.map(split).collect();
    (header, rows)
}

/// What column `name` must hold for drone `i` of frame `f`, restated here from the
/// log's types (not from the exporter's table), as an f64 (ids, counts, flags and
/// colours are small integers, exact in f64). `slot` is P_i^d from the analysis.
fn expected(name: &str, f: &LogFrame, i: usize, dt: f64, slot: Vec3) -> f64 {
    let s = &f.states[i];
    let c = &f.commands[i];
    let t = &c.telemetry;
    let axis = |prefix: &str, names: [&str; 3]| names.iter().position(|n| *n == prefix);
    let xyz = |base: &str, unit: &str| -> Option<usize> {
        axis(
            name,
            [
                &format!("{base}x{unit}"),
                &format!("{base}y{unit}"),
                &format!("{base}z{unit}"),
            ]
            .map(|x| x.as_str()),
        )
    };
    let angles = |pre: &str, post: &str| -> Option<usize> {
        axis(
            name,
            [
                &format!("{pre}phi{post}"),
                &format!("{pre}theta{post}"),
                &format!("{pre}psi{post}"),
            ]
            .map(|x| x.as_str()),
        )
    };
    if let Some(k) = xyz("", "_m") {
        return s[k];
    }
    if let Some(k) = xyz("v", "_mps") {
        return s[3 + k];
    }
    if let Some(k) = angles("", "_rad") {
        return s[6 + k];
    }
    if let Some(k) = angles("", "_dot_radps") {
        return s[9 + k];
    }
    if let Some(k) = axis(name, ["x_ref_m", "y_ref_m", "z_ref_m"]) {
        return slot[k];
    }
    if let Some(k) = angles("tau_", "_nm") {
        return c.moments[k];
    }
    if let Some(k) = xyz("u_p_", "_mps2") {
        return t.u_p[k];
    }
    if let Some(k) = xyz("f_apf_", "_mps2") {
        return t.f_apf[k];
    }
    if let Some(k) = xyz("w_hat_", "_mps2") {
        return t.w_hat[k];
    }
    if let Some(k) = angles("d_", "_radps2") {
        return f.disturbance[i][k];
    }
    if let Some(k) = angles("d_hat_", "_radps2") {
        return t.d_hat[k];
    }
    if let Some(k) = angles("", "_d_rad") {
        return t.theta_d[k];
    }
    if let Some(k) = angles("", "_dot_r_radps") {
        return t.omega_r[k];
    }
    if let Some(k) = angles("", "_hat_rad") {
        return t.theta_hat[k];
    }
    if let Some(k) = angles("", "_dot_hat_radps") {
        return t.omega_hat[k];
    }
    if let Some(k) = xyz("p_err_", "_m") {
        return t.p_err[k];
    }
    if let Some(k) = xyz("v_err_", "_mps") {
        return t.v_err[k];
    }
    if let Some(k) = axis(name, ["led_r", "led_g", "led_b"]) {
        return f64::from(t.led[k]);
    }
    if let Some(k) = xyz("est_", "_m") {
        return t.nav_p[k];
    }
    if let Some(k) = xyz("est_v", "_mps") {
        return t.nav_v[k];
    }
    if let Some(k) = angles("est_", "_rad") {
        return t.nav_theta[k];
    }
    if let Some(k) = xyz("est_sigma_", "_m") {
        return t.nav_sigma_p[k];
    }
    match name {
        "est_error_m" => {
            let d: Vec<f64> = (0..3).map(|k| t.nav_p[k] - s[k]).collect();
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        }
        // The name columns read back as their codes (`code_of`).
        "nav_mode" => f64::from(t.nav_mode),
        "failsafe" => f64::from(t.failsafe),
        "failsafe_action" => f64::from(t.failsafe_action),
        _ => expected_scalar(name, f, i, dt),
    }
}

fn expected_scalar(name: &str, f: &LogFrame, i: usize, dt: f64) -> f64 {
    let c = &f.commands[i];
    let t = &c.telemetry;
    match name {
        "tick" => f.tick as f64,
        "time_s" => f.tick as f64 * dt,
        "drone" => i as f64,
        "alive" => f64::from(u8::from(f.alive[i])),
        "thrust_n" => c.thrust,
        "neighbours_used" => f64::from(t.neighbours_used),
        "apf_capped" => f64::from(t.apf_capped),
        other => panic!("column {other} is not in this test's restatement of the log"),
    }
}

/// The code a name column's text names: `nav_mode` and `failsafe_action` are written as
/// names; the table holds their code so that every column compares with the log as a
/// number. A text that is no code's name fails the test.
fn code_of(column: &str, text: &str) -> f64 {
    let name: fn(u8) -> &'static str = match column {
        "nav_mode" => nav_mode::name,
        "failsafe_action" => failsafe::action_name,
        other => panic!("column {other}: {text:?} is not a number"),
    };
    let code = (0..=u8::MAX)
        .find(|c| name(*c) == text && text != "unknown")
        .unwrap_or_else(|| panic!("column {column}: {text:?} names no code"));
    f64::from(code)
}

/// Bit-exact equality, NaN included.
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
}

/// A table read back: column names and rows of values as f64.
struct Table {
    columns: Vec<String>,
    rows: Vec<Vec<f64>>,
}

fn csv_table(path: &Path) -> Table {
    let (columns, rows) = read_csv(path);
    let rows = rows
        .into_iter()
        .map(|r| {
            assert_eq!(
                r.len(),
                columns.len(),
                "{}: a row of another width",
                path.display()
            );
            r.iter()
                .zip(&columns)
                .map(|(v, c)| v.parse::<f64>().unwrap_or_else(|_| code_of(c, v)))
                .collect()
        })
        .collect();
    Table { columns, rows }
}

#[cfg(feature = "parquet")]
mod pq {
    use std::fs::File;
    use std::path::Path;

    use parquet::basic::{LogicalType, Type as Physical};
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;

    pub fn reader(path: &Path) -> SerializedFileReader<File> {
        SerializedFileReader::new(File::open(path).expect("parquet file")).expect("parquet reads")
    }

    /// Column names and their types as docs/export.md names them.
    pub fn schema(path: &Path) -> Vec<(String, String)> {
        let r = reader(path);
        r.metadata()
            .file_metadata()
            .schema_descr()
            .columns()
            .iter()
            .map(|c| {
                let ty = match (c.physical_type(), c.logical_type_ref()) {
                    (Physical::DOUBLE, None) => "float64",
                    (Physical::INT64, None) => "int64",
                    (Physical::INT32, None) => "int32",
                    (Physical::BOOLEAN, None) => "bool",
                    (
                        Physical::INT32,
                        Some(LogicalType::Integer(parquet::basic::IntType {
                            bit_width: 8,
                            is_signed: false,
                        })),
                    ) => "uint8",
                    (Physical::BYTE_ARRAY, Some(LogicalType::String)) => "string",
                    other => panic!("{}: unexpected type {other:?}", c.name()),
                };
                (c.name().to_string(), ty.to_string())
            })
            .collect()
    }

    /// The file's key-value metadata.
    pub fn metadata(path: &Path) -> Vec<(String, String)> {
        let r = reader(path);
        r.metadata()
            .file_metadata()
            .key_value_metadata()
            .map(|kv| {
                kv.iter()
                    .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
                    .collect()
            })
            .unwrap_or_default()
    }

    /// One value read back: a number (as f64), a text, or neither (null).
    pub type Value = (Option<f64>, Option<String>);

    /// Every row, each value as f64 (numbers) or its text (strings, None for null).
    pub fn rows(path: &Path) -> (Vec<String>, Vec<Vec<Value>>) {
        let columns = schema(path).into_iter().map(|(n, _)| n).collect();
        let r = reader(path);
        let rows = r
            .get_row_iter(None)
            .expect("row iterator")
            .map(|row| {
                row.expect("a row")
                    .get_column_iter()
                    .map(|(_, f)| match f {
                        Field::Double(x) => (Some(*x), None),
                        Field::Long(x) => (Some(*x as f64), None),
                        Field::Int(x) => (Some(f64::from(*x)), None),
                        Field::UByte(x) => (Some(f64::from(*x)), None),
                        Field::Bool(b) => (Some(f64::from(u8::from(*b))), None),
                        Field::Str(s) => (None, Some(s.clone())),
                        Field::Null => (None, None),
                        other => panic!("unexpected value {other:?}"),
                    })
                    .collect()
            })
            .collect();
        (columns, rows)
    }

    pub fn table(path: &Path) -> super::Table {
        let (columns, rows) = rows(path);
        let rows = rows
            .into_iter()
            .map(|r| {
                r.into_iter()
                    .zip(&columns)
                    .map(|(v, c)| match v {
                        (Some(x), _) => x,
                        (None, Some(text)) => super::code_of(c, &text),
                        (None, None) => panic!("column {c}: a null"),
                    })
                    .collect()
            })
            .collect();
        super::Table { columns, rows }
    }
}

/// Every `every`-th row of `table` (and its last) equals the log: the row of frame k
/// and drone i is row k · n + i. Returns the columns that held a non-zero value.
fn check_against_log(
    table: &Table,
    log: &RunLog,
    slot: &dyn Fn(usize, usize) -> Vec3,
    every: usize,
    what: &str,
) -> Vec<String> {
    let n = log.header.drones as usize;
    assert_eq!(table.rows.len(), log.frames.len() * n, "{what}: rows");
    let mut nonzero = vec![false; table.columns.len()];
    let last = table.rows.len() - 1;
    for (r, row) in table.rows.iter().enumerate() {
        if r % every != 0 && r != last {
            continue;
        }
        let (k, i) = (r / n, r % n);
        let f = &log.frames[k];
        for (c, name) in table.columns.iter().enumerate() {
            let want = expected(name, f, i, log.header.dt, slot(k, i));
            assert!(
                same(row[c], want),
                "{what}: row {r} (tick {}, drone {i}) column {name}: {} in the table, {want} in the log",
                f.tick,
                row[c]
            );
            nonzero[c] |= row[c] != 0.0;
        }
    }
    table
        .columns
        .iter()
        .zip(nonzero)
        .filter(|(_, z)| *z)
        .map(|(c, _)| c.clone())
        .collect()
}

/// The events of a table (CSV or Parquet) as (tick, time_s, kind, drone, other, detail).
type EventRow = (u64, f64, String, Option<u32>, Option<u32>, String);

fn summary_events(s: &Summary, dt: f64) -> Vec<EventRow> {
    s.events
        .iter()
        .map(|e: &Event| {
            let kind = serde_json::to_value(e.kind).expect("kind");
            (
                e.tick,
                e.tick as f64 * dt,
                kind.as_str().expect("a name").to_string(),
                e.drone,
                e.other,
                e.detail.clone(),
            )
        })
        .collect()
}

fn csv_events(path: &Path) -> Vec<EventRow> {
    let (header, rows) = read_csv(path);
    assert_eq!(
        header,
        ["tick", "time_s", "kind", "drone", "other", "detail"]
    );
    let id = |s: &str| (!s.is_empty()).then(|| s.parse::<u32>().expect("an id"));
    rows.into_iter()
        .map(|r| {
            (
                r[0].parse().expect("tick"),
                r[1].parse().expect("time"),
                r[2].clone(),
                id(&r[3]),
                id(&r[4]),
                r[5].clone(),
            )
        })
        .collect()
}

#[cfg(feature = "parquet")]
fn parquet_events(path: &Path) -> Vec<EventRow> {
    let (columns, rows) = pq::rows(path);
    assert_eq!(
        columns,
        ["tick", "time_s", "kind", "drone", "other", "detail"]
    );
    rows.into_iter()
        .map(|r| {
            let num = |k: usize| r[k].0;
            (
                num(0).expect("tick") as u64,
                num(1).expect("time"),
                r[2].1.clone().expect("kind"),
                num(3).map(|x| x as u32),
                num(4).map(|x| x as u32),
                r[5].1.clone().expect("detail"),
            )
        })
        .collect()
}

/// No `.partial` file left in `dir`.
fn assert_no_partial(dir: &Path) {
    let left: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("dir")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.to_string_lossy().ends_with(".partial"))
        .collect();
    assert!(left.is_empty(), "half-written files left: {left:?}");
}

fn summary(dir: &Path) -> Summary {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary"))
        .expect("a summary")
}

#[test]
fn a_small_flight_exports_the_log_bit_for_bit_with_every_event() {
    let id = common::run_id("export-tiny");
    let dir = common::scratch(&id);
    common::watchdog(&id, DEADLINE, move || {
        let run = dir.join("run");
        let s = tiny_with_faults();
        let flown = fly(&s, &run);
        let data = RunData::load(&run).expect("the run analyses");
        let log = &data.log;
        assert!(log.frames.len() >= 600, "every tick recorded");
        let slot = |k: usize, i: usize| data.desired_position(k, i);

        let csv =
            export(&run, &opts(Format::Csv, &dir.join("t.csv")), &mut |_, _| {}).expect("csv");
        assert_eq!(
            (csv.flight.clone(), csv.events.clone()),
            (dir.join("t.csv"), dir.join("t.events.csv"))
        );
        let table = csv_table(&csv.flight);
        let nonzero = check_against_log(&table, log, &slot, 1, "csv");
        // Every column is checked against something that moves: a column of zeros
        // compared with zeros would prove nothing. The count of capped repulsion terms
        // stays zero (no drone comes within R_s here), and so do the navigation state
        // of a flight on the truth (σ = 0, mode `truth` = 0, no failsafe), which
        // `a_flight_on_sensors_exports_the_estimate_its_error_and_the_failsafe_state`
        // sees move.
        let zero: Vec<&String> = table
            .columns
            .iter()
            .filter(|c| !nonzero.contains(c))
            .collect();
        assert_eq!(
            zero,
            [
                "apf_capped",
                "est_sigma_x_m",
                "est_sigma_y_m",
                "est_sigma_z_m",
                "nav_mode",
                "failsafe",
                "failsafe_action"
            ],
            "columns that never left zero"
        );
        assert!(
            table.columns.iter().any(|c| c == "w_hat_x_mps2"),
            "the observer flies"
        );
        assert!(
            !table.columns.iter().any(|c| c.starts_with("led_")),
            "not a show"
        );
        let want = summary_events(&flown, s.simulation.dt);
        let kinds: std::collections::BTreeSet<&str> = want.iter().map(|e| e.2.as_str()).collect();
        assert!(
            ["fault", "drone_lost", "graph_change"]
                .iter()
                .all(|k| kinds.contains(k)),
            "{kinds:?}"
        );
        assert_eq!(csv.events_count as usize, want.len());
        assert_eq!(csv_events(&csv.events), want, "csv events = summary events");
        assert_eq!(summary_events(&summary(&run), s.simulation.dt), want);

        #[cfg(feature = "parquet")]
        {
            let pq_out = export(
                &run,
                &opts(Format::Parquet, &dir.join("t.parquet")),
                &mut |_, _| {},
            )
            .expect("parquet");
            let table = pq::table(&pq_out.flight);
            check_against_log(&table, log, &slot, 1, "parquet");
            assert_eq!(
                parquet_events(&pq_out.events),
                want,
                "parquet events = summary events"
            );
            let meta = pq::metadata(&pq_out.flight);
            assert!(
                meta.contains(&("swarmshow.hash".into(), flown.hash.clone())),
                "{meta:?}"
            );
            assert!(
                meta.contains(&("swarmshow.dt_s".into(), "0.002".into())),
                "{meta:?}"
            );
        }
        assert_no_partial(&dir);
    });
}

/// The tiny scenario flying on its sensors with the base station down from the start:
/// the receivers fall to float at 0.1 s and to a plain fix at 0.2 s, and the
/// positioning failsafe, which wants RTK fixed, fires 0.2 s after the first float
/// solution and holds every drone.
fn tiny_on_sensors(ticks: u64) -> ValidScenario {
    let toml = common::tiny_toml(ticks)
        + "\n[navigation]\nmode = \"rtk_fixed\"\n\n[navigation.gnss.outage]\n\
           fixed_to_float_s = 0.1\nfloat_to_fix_s = 0.2\n\n[failsafe.positioning]\n\
           require = \"rtk_fixed\"\ngrace_s = 0.2\naction = \"hold\"\n\n[[faults]]\n\
           kind = \"rtk_loss\"\nticks = [0, 100000]\n";
    swarmshow::config::Scenario::from_toml(&toml, "tiny on sensors").expect("valid scenario")
}

#[test]
fn a_flight_on_sensors_exports_the_estimate_its_error_and_the_failsafe_state() {
    let id = common::run_id("export-nav");
    let dir = common::scratch(&id);
    common::watchdog(&id, DEADLINE, move || {
        let run = dir.join("run");
        let s = tiny_on_sensors(400);
        fly(&s, &run);
        let data = RunData::load(&run).expect("the run analyses");
        let log = &data.log;
        let slot = |k: usize, i: usize| data.desired_position(k, i);
        // The log itself: the drones flew on an estimate, and the failsafe held them.
        let last = log.frames.last().expect("frames");
        for (i, c) in last.commands.iter().enumerate() {
            let t = &c.telemetry;
            assert_eq!(t.nav_mode, nav_mode::FIX, "drone {i}");
            assert_eq!(t.failsafe_action, failsafe::ACTION_HOLD, "drone {i}");
            assert_ne!(t.failsafe & failsafe::POSITIONING, 0, "drone {i}");
            assert!(t.nav_sigma_p.iter().all(|x| *x > 0.0), "drone {i}");
        }

        let csv =
            export(&run, &opts(Format::Csv, &dir.join("n.csv")), &mut |_, _| {}).expect("csv");
        let (header, text_rows) = read_csv(&csv.flight);
        let col = |name: &str| {
            header
                .iter()
                .position(|c| c == name)
                .unwrap_or_else(|| panic!("no column {name}"))
        };
        // The names as names.
        let actions: std::collections::BTreeSet<&str> = text_rows
            .iter()
            .map(|r| r[col("failsafe_action")].as_str())
            .collect();
        assert_eq!(
            actions,
            ["hold", "none"].into_iter().collect(),
            "failsafe_action texts"
        );
        let modes: std::collections::BTreeSet<&str> = text_rows
            .iter()
            .map(|r| r[col("nav_mode")].as_str())
            .collect();
        assert!(
            modes.contains("fix") && !modes.contains("truth"),
            "{modes:?}"
        );

        let table = csv_table(&csv.flight);
        let nonzero = check_against_log(&table, log, &slot, 1, "csv");
        for c in [
            "est_x_m",
            "est_vz_mps",
            "est_psi_rad",
            "est_sigma_z_m",
            "est_error_m",
            "nav_mode",
            "failsafe",
            "failsafe_action",
        ] {
            assert!(nonzero.iter().any(|n| n == c), "{c} never left zero");
        }
        // est_error_m is the distance between the table's own estimate and truth
        // columns, and on sensors it is a real error: not zero, not absurd.
        let (ex, x) = (col("est_x_m"), col("x_m"));
        let err = col("est_error_m");
        let mut worst: f64 = 0.0;
        for r in &table.rows {
            let d: Vec<f64> = (0..3).map(|k| r[ex + k] - r[x + k]).collect();
            let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            assert!(same(r[err], norm), "est_error_m {} ≠ {norm}", r[err]);
            worst = worst.max(r[err]);
        }
        assert!(
            worst > 1e-3 && worst < 50.0,
            "worst estimate error {worst} m"
        );
        // A held drone's row says so with its bit.
        let held = table
            .rows
            .iter()
            .filter(|r| r[col("failsafe_action")] == f64::from(failsafe::ACTION_HOLD))
            .count();
        assert!(held > 0);
        assert!(table.rows.iter().all(|r| {
            r[col("failsafe_action")] != f64::from(failsafe::ACTION_HOLD)
                || (r[col("failsafe")] as u8) & failsafe::POSITIONING != 0
        }));

        #[cfg(feature = "parquet")]
        {
            let p = export(
                &run,
                &opts(Format::Parquet, &dir.join("n.parquet")),
                &mut |_, _| {},
            )
            .expect("parquet");
            let schema = pq::schema(&p.flight);
            for (name, ty) in [
                ("nav_mode", "string"),
                ("failsafe", "uint8"),
                ("failsafe_action", "string"),
                ("est_error_m", "float64"),
            ] {
                assert!(
                    schema.contains(&(name.to_string(), ty.to_string())),
                    "{name}: {schema:?}"
                );
            }
            let (_, values) = pq::rows(&p.flight);
            let k = col("failsafe_action");
            assert!(
                values
                    .iter()
                    .any(|r| r[k] == (None, Some("hold".to_string())))
            );
            check_against_log(&pq::table(&p.flight), log, &slot, 1, "parquet");
        }
        assert_no_partial(&dir);
    });
}

/// The documented columns and types: the Markdown table of docs/export.md between
/// its schema markers, as (column, type).
fn documented_schema() -> (String, Vec<(String, String)>) {
    let doc =
        std::fs::read_to_string(common::repo().join("docs/export.md")).expect("docs/export.md");
    let start = doc
        .find("<!-- flight schema -->")
        .expect("schema start marker");
    let end = doc
        .find("<!-- end flight schema -->")
        .expect("schema end marker");
    let table = doc[start..end].to_string();
    let rows = table
        .lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            (cells[1].trim_matches('`').to_string(), cells[2].to_string())
        })
        .collect();
    (table, rows)
}

#[test]
fn a_show_flight_exports_the_design_the_leds_and_the_documented_schema() {
    let id = common::run_id("export-show");
    let dir = common::scratch(&id);
    common::watchdog(&id, DEADLINE, move || {
        let run = dir.join("run");
        let (s, _) = swarmshow::show::fly::load_scenario(
            &common::repo().join("config/shows/small_spare.toml"),
            swarmshow::workers::Workers::Here,
        )
        .expect("show scenario");
        let s = s
            .edited(|s| s.control.translational_observer_rad_s = Some(1.5))
            .expect("valid");
        let flown = fly(&s, &run);
        let log = RunLog::read(&run.join("log.bin")).expect("log");
        let show = FlownShow::from_run(&run).expect("the flown show");
        assert!(
            show.takeovers.iter().any(Option::is_some),
            "a spare took a slot"
        );
        let slot = |k: usize, i: usize| show.designed(i, show.times[k]);

        // Every documented column, in the documented order and type, is in the file
        // of a show flight with the observer; and the doc is the code's own table.
        let (doc_table, documented) = documented_schema();
        assert!(
            doc_table.contains(&swarmshow::export::fields::schema_markdown()),
            "docs/export.md's schema is not fields::schema_markdown(); paste it again"
        );
        let csv =
            export(&run, &opts(Format::Csv, &dir.join("s.csv")), &mut |_, _| {}).expect("csv");
        let table = csv_table(&csv.flight);
        let names: Vec<&String> = documented.iter().map(|(n, _)| n).collect();
        assert_eq!(
            table.columns.iter().collect::<Vec<_>>(),
            names,
            "CSV header = documented columns"
        );
        let nonzero = check_against_log(&table, &log, &slot, 13, "csv");
        for c in ["led_r", "led_g", "led_b", "x_ref_m", "w_hat_x_mps2"] {
            assert!(nonzero.iter().any(|n| n == c), "{c} never left zero");
        }
        let want = summary_events(&flown, s.simulation.dt);
        assert!(want.iter().any(|e| e.2 == "spare_takeover"), "{want:?}");
        assert_eq!(csv_events(&csv.events), want);

        #[cfg(feature = "parquet")]
        {
            let p = export(
                &run,
                &opts(Format::Parquet, &dir.join("s.parquet")),
                &mut |_, _| {},
            )
            .expect("parquet");
            assert_eq!(
                pq::schema(&p.flight),
                documented,
                "Parquet schema = documented schema"
            );
            let events_schema: Vec<(String, String)> = pq::schema(&p.events);
            assert_eq!(
                events_schema,
                [
                    ("tick", "int64"),
                    ("time_s", "float64"),
                    ("kind", "string"),
                    ("drone", "int32"),
                    ("other", "int32"),
                    ("detail", "string")
                ]
                .map(|(a, b)| (a.to_string(), b.to_string()))
            );
            check_against_log(&pq::table(&p.flight), &log, &slot, 13, "parquet");
            assert_eq!(parquet_events(&p.events), want);
        }
        assert_no_partial(&dir);
    });
}

#[test]
fn every_drones_and_fields_select_exactly_what_they_say() {
    let id = common::run_id("export-select");
    let dir = common::scratch(&id);
    common::watchdog(&id, DEADLINE, move || {
        let run = dir.join("run");
        fly(&tiny_with_faults(), &run);
        let log = RunLog::read(&run.join("log.bin")).expect("log");
        let mut formats = vec![Format::Csv];
        if cfg!(feature = "parquet") {
            formats.push(Format::Parquet);
        }
        for format in formats {
            let mut o = opts(format, &dir.join(format!("sel.{}", format.extension())));
            o.every = 7;
            o.drones = Some(vec![3, 0]);
            o.fields = Some(
                ["position", "thrust_n", "alive", "d_hat_psi_radps2"]
                    .map(String::from)
                    .to_vec(),
            );
            let done = export(&run, &o, &mut |_, _| {}).expect("export");
            #[cfg(feature = "parquet")]
            let table = match format {
                Format::Csv => csv_table(&done.flight),
                Format::Parquet => pq::table(&done.flight),
            };
            #[cfg(not(feature = "parquet"))]
            let table = csv_table(&done.flight);
            assert_eq!(
                table.columns,
                [
                    "tick",
                    "time_s",
                    "drone",
                    "x_m",
                    "y_m",
                    "z_m",
                    "thrust_n",
                    "alive",
                    "d_hat_psi_radps2"
                ],
                "{format:?}"
            );
            let frames: Vec<&LogFrame> = log.frames.iter().step_by(7).collect();
            assert_eq!(table.rows.len(), frames.len() * 2, "{format:?}");
            assert_eq!(done.frames as usize, frames.len());
            for (r, row) in table.rows.iter().enumerate() {
                let f = frames[r / 2];
                let i = [0, 3][r % 2];
                for (c, name) in table.columns.iter().enumerate() {
                    let want = expected(name, f, i, log.header.dt, Vec3::zeros());
                    assert!(
                        same(row[c], want),
                        "{format:?} row {r} {name}: {} vs {want}",
                        row[c]
                    );
                }
            }
        }
    });
}

/// `swarmshow export ARGS…`: exit status, stderr.
fn cli(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(common::swarmshow_exe())
        .arg("export")
        .args(args)
        .output()
        .expect("swarmshow runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn bad_input_exits_2_naming_what_is_wrong_and_writes_nothing() {
    let id = common::run_id("export-bad");
    let dir = common::scratch(&id);
    common::watchdog(&id, DEADLINE, move || {
        let run = dir.join("run");
        fly(&tiny_with_faults(), &run);
        let r = run.to_str().expect("utf-8 path").to_string();
        let out = dir.join("out");
        std::fs::create_dir_all(&out).expect("out dir");
        let o = out.join("x.csv");
        let o = o.to_str().expect("utf-8 path");

        // A directory without a log.
        let empty = dir.join("empty");
        std::fs::create_dir_all(&empty).expect("dir");
        let (code, err) = cli(&[empty.to_str().expect("utf-8"), "--format", "csv", "-o", o]);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("no log.bin") && err.contains("empty"), "{err}");

        // A log of another format version.
        let other = dir.join("other-version");
        std::fs::create_dir_all(&other).expect("dir");
        let mut bytes = std::fs::read(run.join("log.bin")).expect("log");
        let v = swarmshow::log::LOG_FORMAT_VERSION + 1;
        bytes[8..12].copy_from_slice(&v.to_le_bytes());
        std::fs::write(other.join("log.bin"), bytes).expect("write");
        let (code, err) = cli(&[other.to_str().expect("utf-8"), "--format", "csv", "-o", o]);
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains(&format!("log format {v}"))
                && err.contains(&format!(
                    "reads format {}",
                    swarmshow::log::LOG_FORMAT_VERSION
                )),
            "{err}"
        );

        // A drone the run does not have.
        let (code, err) = cli(&[&r, "--format", "csv", "-o", o, "--drones", "0,4"]);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("drone 4") && err.contains("0 to 3"), "{err}");

        // An unknown field, and one this run does not have.
        let (code, err) = cli(&[&r, "--format", "csv", "-o", o, "--fields", "x_m,speed"]);
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains("`speed`") && err.contains("x_m") && err.contains("position"),
            "{err}"
        );
        let (code, err) = cli(&[&r, "--format", "csv", "-o", o, "--fields", "led"]);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("led") && err.contains("show"), "{err}");

        // Out-of-range and mismatched options.
        let (code, err) = cli(&[&r, "--format", "csv", "-o", o, "--every", "0"]);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("--every"), "{err}");
        let (code, err) = cli(&[&r, "--format", "csv", "-o", o, "--fps", "4"]);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("--fps") && err.contains("skybrush"), "{err}");
        // The default is still the Skybrush zip of a show flight, which this is not.
        let (code, err) = cli(&[&r]);
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains("no show") && err.contains("--format csv"),
            "{err}"
        );
        let (code, err) = cli(&[&r, "--every", "2"]);
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains("--every") && err.contains("csv or parquet"),
            "{err}"
        );

        let written: Vec<_> = std::fs::read_dir(&out)
            .expect("out")
            .flatten()
            .map(|e| e.path())
            .collect();
        assert!(written.is_empty(), "bad input wrote {written:?}");
        assert!(!run.join("flight.csv").exists() && !run.join("flown.zip").exists());

        // And good input through the same binary: -o's extension picks the format.
        let (code, err) = cli(&[&r, "-o", o, "--drones", "1", "--fields", "alive"]);
        assert_eq!(code, Some(0), "{err}");
        let (cols, rows) = read_csv(Path::new(o));
        assert_eq!(cols, ["tick", "time_s", "drone", "alive"]);
        assert!(rows.iter().all(|r| r[2] == "1") && rows.len() >= 600);
        assert!(out.join("x.events.csv").is_file());
    });
}

#[test]
fn a_failed_export_leaves_no_file_behind() {
    let id = common::run_id("export-fail");
    let dir = common::scratch(&id);
    common::watchdog(&id, DEADLINE, move || {
        let run = dir.join("run");
        fly(&tiny_with_faults(), &run);
        // Cut the log in the middle of its frames: the export reads half of it, then
        // fails; neither table may be left, under its name or as .partial.
        let bytes = std::fs::read(run.join("log.bin")).expect("log");
        std::fs::write(run.join("log.bin"), &bytes[..bytes.len() / 2]).expect("cut");
        let mut formats = vec![Format::Csv];
        if cfg!(feature = "parquet") {
            formats.push(Format::Parquet);
        }
        for format in formats {
            let e = export(&run, &ExportOptions::new(format), &mut |_, _| {})
                .expect_err("a log cut short does not export");
            assert!(
                e.is_bad_input() && e.to_string().contains("truncated"),
                "{e}"
            );
        }
        let left: Vec<_> = std::fs::read_dir(&run)
            .expect("run")
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("flight") || n.starts_with("events"))
            .collect();
        assert!(left.is_empty(), "a failed export left {left:?}");
    });
}

#[cfg(not(feature = "parquet"))]
#[test]
fn without_the_feature_parquet_is_refused_naming_it() {
    let id = common::run_id("export-nopq");
    let dir = common::scratch(&id);
    common::watchdog(&id, DEADLINE, move || {
        let run = dir.join("run");
        fly(&common::tiny(50), &run);
        let (code, err) = cli(&[run.to_str().expect("utf-8"), "--format", "parquet"]);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("`parquet` cargo feature"), "{err}");
        assert!(!run.join("flight.parquet").exists());
    });
}
