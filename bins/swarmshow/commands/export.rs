//! `swarmshow export`: a run's log as tables, or its show as a Skybrush zip.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

use swarmshow::export::{ExportError, ExportOptions, Format};
use swarmshow::show::files as show_files;

use super::shared::{refuse_over, run_inputs, show_progress};

/// Write a run's log as tables (`--format csv|parquet`: one row per recorded tick
/// and drone, and the events), or the flown show of a show run (or, with
/// --designed, the show it was designed as) as a Skybrush zipped CSV with the LED
/// colours (`--format skybrush`, the default). docs/export.md has the columns.
///
/// Exit status: 0 when written; 2 for bad input (no log, a log of another format
/// version, an unknown drone or field); 1 when a file cannot be written.
#[derive(clap::Args)]
pub struct ExportArgs {
    /// Run directory.
    run_dir: PathBuf,
    /// skybrush (a show flight's zip), csv or parquet; default skybrush, or the
    /// format -o's extension names (.csv, .parquet).
    #[arg(long, value_enum)]
    format: Option<ExportFormat>,
    /// File to write; default RUN_DIR/flown.zip (designed.zip with --designed), or
    /// RUN_DIR/flight.<ext> and RUN_DIR/events.<ext>; the events table of
    /// `-o a.csv` is a.events.csv; `-o DIR` writes flight and events into DIR.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Skybrush: samples per second (4).
    #[arg(long)]
    fps: Option<f64>,
    /// Skybrush: export the designed show instead of the flight.
    #[arg(long)]
    designed: bool,
    /// Tables: keep every N-th recorded frame, starting with the first.
    #[arg(long, value_name = "N")]
    every: Option<u64>,
    /// Tables: only these drones, e.g. 0,3,7.
    #[arg(long, value_delimiter = ',', value_name = "ID,...")]
    drones: Option<Vec<u32>>,
    /// Tables: only these columns or groups after tick, time_s and drone, e.g.
    /// position,thrust_n,d_hat (docs/export.md lists them).
    #[arg(long, value_delimiter = ',', value_name = "NAME,...")]
    fields: Option<Vec<String>>,
}

/// The output formats of `swarmshow export`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ExportFormat {
    /// The flown (or designed) show as a Skybrush zipped CSV.
    Skybrush,
    /// The log as CSV tables.
    Csv,
    /// The log as Parquet tables.
    Parquet,
}

/// The format named, or the one `-o`'s extension names, or Skybrush (what `export`
/// wrote before it wrote tables); options of the other kind of export are refused.
pub fn export(args: ExportArgs) -> Result<ExitCode> {
    let ExportArgs {
        run_dir,
        format,
        output,
        fps,
        designed,
        every,
        drones,
        fields,
    } = args;
    let by_extension =
        output
            .as_deref()
            .and_then(|o| o.extension())
            .and_then(|e| match e.to_str() {
                Some("csv") => Some(ExportFormat::Csv),
                Some("parquet") => Some(ExportFormat::Parquet),
                _ => None,
            });
    let format = format.or(by_extension).unwrap_or(ExportFormat::Skybrush);
    let refuse = |option: &str, applies: &str| -> Result<ExitCode> {
        Err(ExportError::Invalid {
            option: option.into(),
            message: format!("applies to {applies} only, not to --format {format:?}")
                .to_lowercase(),
        }
        .into())
    };
    let format = match format {
        ExportFormat::Skybrush => {
            for (given, option) in [
                (every.is_some(), "--every"),
                (drones.is_some(), "--drones"),
                (fields.is_some(), "--fields"),
            ] {
                if given {
                    return refuse(option, "--format csv or parquet");
                }
            }
            let fps = fps.unwrap_or(swarmshow::show::DEFAULT_FPS);
            let out = output.unwrap_or_else(|| {
                run_dir.join(if designed {
                    "designed.zip"
                } else {
                    "flown.zip"
                })
            });
            refuse_over(&out, &run_inputs(&run_dir))?;
            let n = show_files::export_run(&run_dir, &out, fps, designed)?;
            println!("{} ({n} drones at {fps} fps)", out.display());
            return Ok(ExitCode::SUCCESS);
        }
        ExportFormat::Csv => Format::Csv,
        ExportFormat::Parquet => Format::Parquet,
    };
    if fps.is_some() {
        return refuse("--fps", "--format skybrush");
    }
    if designed {
        return refuse("--designed", "--format skybrush");
    }
    // Both tables, wherever -o puts them, stay off the run's own files.
    let (flight, events) = swarmshow::export::output_paths(&run_dir, output.as_deref(), format);
    for p in [&flight, &events] {
        refuse_over(p, &run_inputs(&run_dir))?;
    }
    let opts = ExportOptions {
        format,
        output,
        every: every.unwrap_or(1),
        drones,
        fields,
    };
    let started = std::time::Instant::now();
    let (bar, mut progress) = show_progress("export");
    let done = swarmshow::export::export(&run_dir, &opts, &mut progress);
    bar.finish_and_clear();
    let done = done?;
    let seconds = started.elapsed().as_secs_f64();
    println!(
        "written           {} ({} rows: {} of {} recorded frames × {} drones, {} columns; {:.1} MB)",
        done.flight.display(),
        done.rows,
        done.frames,
        done.log_frames,
        done.drones,
        done.columns,
        done.flight_bytes as f64 / 1e6
    );
    println!(
        "written           {} ({} events; {:.1} kB)",
        done.events.display(),
        done.events_count,
        done.events_bytes as f64 / 1e3
    );
    println!(
        "export            {seconds:.2} s, {:.0} rows/s, {:.1} kB per drone-second",
        done.rows as f64 / seconds.max(1e-9),
        done.flight_bytes as f64 / 1e3 / (done.drones as f64 * done.simulated_s).max(1e-9)
    );
    Ok(ExitCode::SUCCESS)
}
