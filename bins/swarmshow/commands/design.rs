//! `swarmshow design`: compile a storyboard, check it and write it for Skybrush.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

use swarmshow::show::files as show_files;
use swarmshow::workers::Workers;

use super::shared::{refuse_over, show_progress, write_json};
use crate::exit::EXIT_VIOLATIONS;

/// Compile a show storyboard (formations, transitions, colours), check it against
/// its limits and write it as a Skybrush zipped CSV.
///
/// Exit status: 0 when the show passes the safety check; 4 when it was written but
/// breaks a limit (the violations are listed); 2 for bad input (nothing is
/// written); 1 when a file cannot be written.
#[derive(clap::Args)]
pub struct DesignArgs {
    /// Storyboard file (TOML), e.g. config/shows/example.toml.
    storyboard: PathBuf,
    /// Skybrush zipped CSV to write; default runs/<show name>/show.zip.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Also write the check report and the timeline as JSON here.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Samples per second of the written show, 4 to 50 (Skybrush's default is 4).
    #[arg(long, default_value_t = swarmshow::show::DEFAULT_FPS)]
    fps: f64,
}

/// Design, check, write; the exit status says whether the show breaks a limit.
pub fn design(args: DesignArgs) -> Result<ExitCode> {
    let DesignArgs {
        storyboard,
        output,
        json,
        fps,
    } = args;
    show_files::validate_design_fps("--fps", fps)?;
    // The storyboard and its CSV parts stay as they are: refused before any work when
    // -o or --json names one of them, and the default output checked once it is known.
    let inputs = show_files::storyboard_inputs(&storyboard);
    for p in output.iter().chain(&json) {
        refuse_over(p, &inputs)?;
    }
    let pool = swarmshow::run::worker_pool()?;
    let workers = Workers::Pool(&pool);
    let (bar, mut progress) = show_progress("planning");
    let d = show_files::design_file(&storyboard, workers, &mut progress);
    bar.finish_and_clear();
    let d = d?;
    print!("{}", show_files::design_summary(&d.show, &d.entries));
    let (bar, mut progress) = show_progress("checking");
    let report = show_files::check_show(&d.show, &d.show.limits, fps, workers, &mut progress);
    bar.finish_and_clear();
    let report = report?;
    println!("{report}");
    let out = output.unwrap_or_else(|| show_files::default_output(&d.show));
    refuse_over(&out, &inputs)?;
    show_files::write_skybrush(&d.show, &out, fps, workers)?;
    let bytes = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
    println!(
        "written           {} ({} drones at {fps} fps, {:.1} kB)",
        out.display(),
        d.show.drones.len(),
        bytes as f64 / 1024.0
    );
    if let Some(p) = json {
        write_json(&p, &show_files::design_json(&report, &d.entries))?;
        println!("report            {}", p.display());
    }
    Ok(if report.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_VIOLATIONS)
    })
}
