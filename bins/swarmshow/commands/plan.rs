//! `swarmshow plan`: plan a scenario's leader path and report it.

use std::path::PathBuf;
use std::process::ExitCode;
use swarmshow::files::PlanFile;

use anyhow::{Context, Result};

use super::shared::{load, refuse_over, with_overrides};

/// Plan the virtual leader's path (Q-learning or A*, then a B-spline) and report it.
#[derive(clap::Args)]
pub struct PlanArgs {
    /// Scenario file (TOML) with a [planner] section or explicit [leader] waypoints.
    config: PathBuf,
    /// Write the plan (bincode, versioned) here.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Write the plan as JSON (degree, knots, control points, time map) here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write samples t,x,y,z,vx,vy,vz,ax,ay,az at the scenario's dt here.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Override the scenario's seed.
    #[arg(long)]
    seed: Option<u64>,
}

/// Plan, print the report and write the files asked for.
pub fn plan(args: PlanArgs) -> Result<ExitCode> {
    let PlanArgs {
        config,
        output,
        json,
        csv,
        seed,
    } = args;
    let inputs = swarmshow::show::fly::scenario_inputs(&config);
    for p in output.iter().chain(&json).chain(&csv) {
        refuse_over(p, &inputs)?;
    }
    let scenario = with_overrides(load(&config)?, seed, None, Vec::new(), &config)?;
    let started = std::time::Instant::now();
    let plan = swarmshow::run::plan_scenario(&scenario, true)
        .with_context(|| format!("planning {}", config.display()))?;
    let elapsed = started.elapsed().as_secs_f64();
    println!("scenario:             {}", scenario.name);
    println!("planning time:        {elapsed:.3} s");
    println!("{}", plan.report(&scenario.obstacles));
    if let Some(p) = output {
        plan.save(&p)
            .with_context(|| format!("writing {}", p.display()))?;
        println!("plan written to       {}", p.display());
    }
    if let Some(p) = json {
        plan.write_json(&p)
            .with_context(|| format!("writing {}", p.display()))?;
        println!("JSON written to       {}", p.display());
    }
    if let Some(p) = csv {
        plan.write_csv(&p, scenario.simulation.dt)
            .with_context(|| format!("writing {}", p.display()))?;
        println!("CSV written to        {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}
