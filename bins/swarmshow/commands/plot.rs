//! `swarmshow plot`: SVG plots of a finished run.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

/// SVG plots of a finished run: trajectories, formation error, separation,
/// attitude, ESO estimate, Lyapunov terms.
#[derive(clap::Args)]
pub struct PlotArgs {
    /// Run directory.
    run_dir: PathBuf,
    /// Where to write the SVG files; default RUN_DIR/plots.
    #[arg(short, long)]
    out: Option<PathBuf>,
}

/// Draw the plots and print their paths.
pub fn plot(args: PlotArgs) -> Result<ExitCode> {
    let PlotArgs { run_dir, out } = args;
    let out = out.unwrap_or_else(|| run_dir.join("plots"));
    super::shared::refuse_dir_over(&out, &super::shared::run_inputs(&run_dir))?;
    let files = swarmshow::analysis::plot_run(&run_dir, &out)?;
    for f in files {
        println!("{}", f.display());
    }
    Ok(ExitCode::SUCCESS)
}
