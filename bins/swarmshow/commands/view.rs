//! `swarmshow view`: a show or run as one self-contained HTML page.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;

use swarmshow::workers::Workers;

/// Write a show or run as one self-contained HTML page (no network at view time):
/// the drones in their LED colours in 3D, the design as ghosts and the drift, the
/// checks broken at each moment, events and violations on the time line, charts.
/// INPUT is a storyboard (.toml), a Skybrush zip (.zip) or a run directory.
///
/// Exit status: 0 when written; 2 for bad input; 1 when the page cannot be written.
#[derive(clap::Args)]
pub struct ViewArgs {
    /// A storyboard, a Skybrush zipped CSV, or a run directory (show or not).
    input: PathBuf,
    /// Page to write; default RUN_DIR/view.html, or runs/<file stem>/view.html.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Frames per second sampled into the page (it interpolates between them).
    #[arg(long, default_value_t = swarmshow::view::DEFAULT_FPS)]
    fps: f64,
}

/// Write the page and say what it holds.
pub fn view(args: ViewArgs) -> Result<ExitCode> {
    let ViewArgs { input, output, fps } = args;
    let out = output.unwrap_or_else(|| {
        if input.is_dir() {
            input.join("view.html")
        } else {
            let stem = input.file_stem().unwrap_or(input.as_os_str());
            Path::new("runs").join(stem).join("view.html")
        }
    });
    super::shared::refuse_over(&out, &super::shared::show_inputs(&input))?;
    let pool = swarmshow::run::worker_pool()?;
    let s = swarmshow::view::view(&input, &out, fps, Workers::Pool(&pool))?;
    println!(
        "written           {} ({} drones, {} frames at {fps} fps, {:.1} kB; data {:.1} kB \
         deflated from {:.1} kB; positions within {:.2} mm)",
        out.display(),
        s.drones,
        s.frames,
        s.page_bytes as f64 / 1024.0,
        s.compressed_bytes as f64 / 1024.0,
        s.raw_bytes as f64 / 1024.0,
        s.max_error_m * 1e3
    );
    Ok(ExitCode::SUCCESS)
}
