//! `swarmshow`: the command-line interface. Each subcommand parses its arguments,
//! loads the scenario and calls one library function.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use swarmshow::config::ValidScenario;
use swarmshow::faults::Fault;
use swarmshow::launch::{
    LaunchError, LaunchOptions, bench_in_child, bench_layout, bench_table, launch,
};
use swarmshow::show::check::Limits;
use swarmshow::show::files as show_files;
use swarmshow::transport::Layout;

#[derive(Parser)]
#[command(
    name = "swarmshow",
    version,
    about = "Formation drone light-show simulator: \
    Q-learning leader path, consensus + APF followers, ESO-backstepping attitude control, \
    one process per drone over iceoryx2 shared memory"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// What `run` and `launch` share.
#[derive(clap::Args)]
struct FlightArgs {
    /// Scenario file (TOML), e.g. config/paper.toml.
    config: PathBuf,
    /// Run directory to write; default runs/<scenario name>.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override the scenario's seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Add a fault, e.g. `crash:drone=3,tick=1500` or
    /// `link_drop:from=2,to=3,ticks=1000..2000,both`; repeatable.
    #[arg(long = "fault", value_name = "KIND:K=V,...", value_parser = Fault::parse)]
    faults: Vec<Fault>,
    /// Override simulation.log_every: record every N-th tick in the log (the state
    /// hash covers every tick). The log is ≈ 450 bytes per drone and recorded frame.
    #[arg(long, value_name = "N")]
    log_every: Option<u64>,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// Safety limits given on the command line (each overrides the show's own).
#[derive(clap::Args)]
struct LimitArgs {
    /// Minimum distance between two drones above the minimum navigation altitude, m (3.0).
    #[arg(long, value_name = "M")]
    min_distance: Option<f64>,
    /// Minimum navigation altitude, m (2.5).
    #[arg(long, value_name = "M")]
    min_nav_altitude: Option<f64>,
    /// Maximum altitude, m (150).
    #[arg(long, value_name = "M")]
    max_altitude: Option<f64>,
    /// Maximum horizontal speed, m/s (10).
    #[arg(long, value_name = "M/S")]
    max_speed_xy: Option<f64>,
    /// Maximum vertical speed, m/s (2).
    #[arg(long, value_name = "M/S")]
    max_speed_z: Option<f64>,
    /// Maximum vertical speed going up, m/s (as --max-speed-z).
    #[arg(long, value_name = "M/S")]
    max_speed_z_up: Option<f64>,
    /// Maximum acceleration, m/s² (4).
    #[arg(long, value_name = "M/S²")]
    max_accel: Option<f64>,
}

impl LimitArgs {
    fn apply(&self, mut l: Limits) -> Limits {
        let set = |v: &mut f64, o: Option<f64>| {
            if let Some(o) = o {
                *v = o;
            }
        };
        set(&mut l.min_distance_m, self.min_distance);
        set(&mut l.min_nav_altitude_m, self.min_nav_altitude);
        set(&mut l.max_altitude_m, self.max_altitude);
        set(&mut l.max_speed_xy_mps, self.max_speed_xy);
        set(&mut l.max_speed_z_mps, self.max_speed_z);
        set(&mut l.max_accel_mps2, self.max_accel);
        if self.max_speed_z_up.is_some() {
            l.max_speed_z_up_mps = self.max_speed_z_up;
        }
        l
    }
}

#[derive(Subcommand)]
enum Command {
    /// Plan the virtual leader's path (Q-learning or A*, then a B-spline) and report it.
    Plan {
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
    },
    /// Fly a scenario and write its run directory: in this process by default (one
    /// loop, or threads); `--layout processes` is `swarmshow launch`.
    Run {
        #[command(flatten)]
        flight: FlightArgs,
        /// Where the drones run.
        #[arg(long, value_enum, default_value = "sequential")]
        layout: Layout,
    },
    /// Fly a scenario as real processes: one clock/plant process and one process per
    /// drone over iceoryx2 shared memory (or, with --layout, threads or one loop).
    ///
    /// Exit status: 0 when the run completed and every lost drone was lost to a
    /// scheduled fault; 3 when it completed but drones were lost to faults that were
    /// not scheduled (a process killed from outside, a drone that stopped answering);
    /// 1 when the run could not complete; 2 for bad input (nothing is flown); 130 when
    /// interrupted (every child is stopped and the shared memory removed).
    Launch {
        #[command(flatten)]
        flight: FlightArgs,
        /// Where the drones run.
        #[arg(long, value_enum, default_value = "processes")]
        layout: Layout,
        /// Replace the scenario's drones by a generated grid formation of N drones
        /// (4-neighbour grid graph, front row pinned).
        #[arg(long)]
        drones: Option<usize>,
        /// Override simulation.answer_timeout_ms: a drone silent this long is lost.
        #[arg(long, value_name = "MS")]
        answer_timeout_ms: Option<u64>,
        /// Spread the drone processes over the hosts of this file (docs/multi-host.md),
        /// keeping graph neighbours together; Zenoh carries what crosses hosts. Every
        /// host is started on this machine, each in its own iceoryx2 domain; to span
        /// machines, start each host by hand (scripts/launch.sh --hosts). Needs a build
        /// with `--features multi-host`.
        #[arg(long, value_name = "HOSTS_TOML")]
        hosts: Option<PathBuf>,
    },
    /// One host's agent of a multi-host run (docs/multi-host.md): starts the host's
    /// drone processes, plays the plant for them in the host's own iceoryx2 domain, and
    /// bridges them to host 0 over Zenoh. `swarmshow launch --hosts` starts it; on a
    /// real cluster run it on each host but host 0 (scripts/launch.sh --hosts).
    ///
    /// Exit status: 0 when host 0 stopped the run; 3 when host 0 went away; 2 for bad
    /// input; 1 otherwise.
    HostAgent {
        /// Run id, the same on every host.
        #[arg(long)]
        run: String,
        /// This host's index in RUN_DIR/hosts.toml (1 or more).
        #[arg(long)]
        host: usize,
        /// The run directory (copied from host 0: scenario.toml, plan.bin, hosts.toml).
        #[arg(long)]
        dir: PathBuf,
        /// Longest wait for the drones and for host 0's first frames, ms.
        #[arg(long, default_value_t = 60_000)]
        startup_timeout_ms: u64,
    },
    /// Where the drones of a multi-host run directory fly (its hosts.toml and scenario):
    /// each host's drones and the graph edges the split cuts; with --host, only that
    /// host's drone ids, one line (for scripts/launch.sh).
    Hosts {
        /// Run directory holding scenario.toml and hosts.toml.
        run_dir: PathBuf,
        /// Print only this host's drone ids, space-separated.
        #[arg(long)]
        host: Option<usize>,
    },
    /// Fly a recorded run again: its scenario, plan and show, with every drone it lost to
    /// something outside its fault schedule (losses.toml: a process killed or stopped
    /// from outside, an answer timeout) as a scheduled crash at that tick, and compare
    /// the state hash with the recorded one.
    ///
    /// Exit status: 0 when the replay gives the recorded hash; 1 when it differs or the
    /// replay cannot fly; 2 for a directory that is not a completed run.
    Replay {
        /// Run directory of a completed run (with summary.json).
        run_dir: PathBuf,
        /// Where the replay's drones run.
        #[arg(long, value_enum, default_value = "sequential")]
        layout: Layout,
        /// Run directory of the replay; default RUN_DIR/replay-<layout>.
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
    /// Measure every layout: µs per tick, ticks per second, real-time factor,
    /// drone-steps per second and peak memory, for generated swarms of N drones.
    Bench {
        /// Scenario whose world, gains and dt are used (its drones are replaced).
        #[arg(long, default_value = "config/paper.toml")]
        config: PathBuf,
        /// Swarm sizes, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "4,16,64")]
        drones: Vec<usize>,
        /// Layouts, comma-separated.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "sequential,threads,processes"
        )]
        layouts: Vec<Layout>,
        /// Ticks flown per measurement.
        #[arg(long, default_value_t = 3000)]
        ticks: u64,
        /// Also write one JSON object per measurement here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Scratch directory for the benchmark runs; default runs/bench.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Instead of flying, time the show tools (design, check, Skybrush write) on a
        /// generated show of each size, e.g. `--shows 100,1000,10000`.
        #[arg(long, value_delimiter = ',', value_name = "N,...")]
        shows: Vec<usize>,
        /// Internal: fly one in-process measurement and print it as JSON (the parent
        /// benchmark reads this child's peak memory from wait4).
        #[arg(long, hide = true)]
        child: bool,
        /// Also fly the processes layout spread over each of these numbers of "hosts"
        /// on this machine (each its own iceoryx2 domain, Zenoh on loopback between
        /// them), e.g. `--hosts 2`: the cost of crossing hosts, per tick. Needs a build
        /// with `--features multi-host`.
        #[arg(long, value_delimiter = ',')]
        hosts: Vec<usize>,
    },
    /// Compile a show storyboard (formations, transitions, colours), check it against
    /// its limits and write it as a Skybrush zipped CSV.
    ///
    /// Exit status: 0 when the show passes the safety check; 4 when it was written but
    /// breaks a limit (the violations are listed); 2 for bad input (nothing is
    /// written); 1 when a file cannot be written.
    Design {
        /// Storyboard file (TOML), e.g. config/shows/example.toml.
        storyboard: PathBuf,
        /// Skybrush zipped CSV to write; default runs/<show name>/show.zip.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Also write the check report and the timeline as JSON here.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
        /// Samples per second of the written show (Skybrush's default is 4).
        #[arg(long, default_value_t = swarmshow::show::DEFAULT_FPS)]
        fps: f64,
    },
    /// Safety check of a show as Skybrush Studio checks one: minimum distance above
    /// the minimum navigation altitude, maximum altitude, horizontal and vertical
    /// speed, acceleration. SHOW is a storyboard (.toml), a Skybrush zipped CSV (.zip),
    /// or the run directory of a flown show (then also its drift from the design).
    ///
    /// Limits come from the storyboard (Skybrush Studio's defaults for a zip); the
    /// options override them. Exit status: 0 when the show passes; 4 when it breaks a
    /// limit; 2 for bad input; 1 when the report cannot be written.
    Check {
        /// The show: a storyboard (.toml), a Skybrush zipped CSV (.zip) or a run directory.
        show: PathBuf,
        /// Also write the report as JSON here.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
        /// Frames per second the show is sampled at.
        #[arg(long, default_value_t = swarmshow::show::DEFAULT_FPS)]
        fps: f64,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Write a run's log as tables (`--format csv|parquet`: one row per recorded tick
    /// and drone, and the events), or the flown show of a show run (or, with
    /// --designed, the show it was designed as) as a Skybrush zipped CSV with the LED
    /// colours (`--format skybrush`, the default). docs/export.md has the columns.
    ///
    /// Exit status: 0 when written; 2 for bad input (no log, a log of another format
    /// version, an unknown drone or field); 1 when a file cannot be written.
    Export {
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
    },
    /// Write a show or run as one self-contained HTML page (no network at view time):
    /// the drones in their LED colours in 3D, the design as ghosts and the drift, the
    /// checks broken at each moment, events and violations on the time line, charts.
    /// INPUT is a storyboard (.toml), a Skybrush zip (.zip) or a run directory.
    ///
    /// Exit status: 0 when written; 2 for bad input; 1 when the page cannot be written.
    View {
        /// A storyboard, a Skybrush zipped CSV, or a run directory (show or not).
        input: PathBuf,
        /// Page to write; default RUN_DIR/view.html, or runs/<file stem>/view.html.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Frames per second sampled into the page (it interpolates between them).
        #[arg(long, default_value_t = swarmshow::view::DEFAULT_FPS)]
        fps: f64,
    },
    /// Metrics of a finished run, from its log: a table, or JSON for scripts.
    Analyze {
        /// Run directory (holds scenario.toml, plan.bin, log.bin).
        run_dir: PathBuf,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// SVG plots of a finished run: trajectories, formation error, separation,
    /// attitude, ESO estimate, Lyapunov terms.
    Plot {
        /// Run directory.
        run_dir: PathBuf,
        /// Where to write the SVG files; default RUN_DIR/plots.
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
    /// Fly a scenario with each control strategy (in parallel threads) and print the
    /// paper's Table 3 with measured columns, as Markdown.
    Compare {
        /// Scenario file (TOML).
        config: PathBuf,
        /// Comma-separated strategies, or `all`: consensus_point_mass, backstepping,
        /// backstepping_apf, proposed.
        #[arg(long, default_value = "all")]
        strategies: String,
        /// Also write the table as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Directory for the strategies' run directories; default runs/<name>-compare.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// A scenario file; a show scenario (`[show]`) also loads the show it names.
fn load(path: &Path) -> Result<ValidScenario> {
    Ok(swarmshow::show::fly::load_scenario(path)?.0)
}

/// Apply command-line overrides and validate the result again.
fn with_overrides(
    scenario: ValidScenario,
    seed: Option<u64>,
    log_every: Option<u64>,
    faults: Vec<Fault>,
    origin: &Path,
) -> Result<ValidScenario> {
    let scenario = scenario
        .edited(|scenario| {
            if let Some(s) = seed {
                scenario.simulation.seed = s;
            }
            if let Some(n) = log_every {
                scenario.simulation.log_every = n;
            }
            scenario.faults.extend(faults);
        })
        .with_context(|| format!("{} with the command-line options", origin.display()))?;
    Ok(scenario)
}

/// `run` and `launch`: fly a scenario in `layout` and print its summary. The exit
/// status tells a completed run with drones lost to unscheduled faults apart.
fn fly(
    args: FlightArgs,
    layout: Layout,
    drones: Option<usize>,
    answer_timeout_ms: Option<u64>,
    hosts: Option<PathBuf>,
) -> Result<ExitCode> {
    let FlightArgs {
        config,
        out,
        seed,
        faults,
        log_every,
        json,
    } = args;
    let config = config.as_path();
    let scenario = with_overrides(load(config)?, seed, log_every, faults, config)?;
    if scenario.show.is_some() && drones.is_some() {
        return Err(swarmshow::config::Invalid::new(
            "--drones",
            "a show scenario's drones come from its show; leave --drones out",
        )
        .into());
    }
    let mut opts = LaunchOptions::new(scenario);
    opts.drones = drones;
    opts.layout = layout;
    opts.out = out;
    opts.answer_timeout = answer_timeout_ms.map(std::time::Duration::from_millis);
    opts.progress = true;
    if let Some(path) = &hosts {
        opts.hosts = Some(swarmshow::hosts::HostsFile::load(path)?);
    }
    let report = launch(&opts).with_context(|| format!("flying {}", config.display()))?;
    if json {
        println!("{}", report.summary.to_json());
    } else {
        println!("{}", report.summary);
        println!("run directory     {}", report.dir.display());
        for p in &report.processes {
            println!("process           {p}");
        }
        if let Some(kb) = report.launcher_rss_kb {
            println!(
                "memory            peak RSS from wait4; each includes the launcher's {:.1} MB \
                 resident at spawn",
                kb as f64 / 1024.0
            );
        }
    }
    let unscheduled = &report.summary.unscheduled_losses;
    if !unscheduled.is_empty() {
        eprintln!(
            "swarmshow: the run completed, but drones {unscheduled:?} were lost to faults that \
             were not scheduled; `swarmshow replay {}` flies it again with them scheduled",
            report.dir.display()
        );
        return Ok(ExitCode::from(EXIT_UNSCHEDULED_LOSS));
    }
    Ok(ExitCode::SUCCESS)
}

/// `swarmshow host-agent`: one host's part of a multi-host run.
#[cfg(feature = "multi-host")]
fn host_agent(run: String, host: usize, dir: PathBuf, startup_timeout_ms: u64) -> Result<ExitCode> {
    use swarmshow::bridge::agent::{HostAgentOptions, run_host_agent};
    // A killed launcher must not leave the agent (and so its drones) running.
    swarmshow::launch::terminate_with_parent();
    // This host's iceoryx2 root, for the agent and its drones (no thread runs yet).
    swarmshow::bridge::adopt_host_root(&dir, host)?;
    let opts = HostAgentOptions {
        run_id: run.clone(),
        host,
        dir,
        startup_timeout: std::time::Duration::from_millis(startup_timeout_ms),
        bin_dir: None,
        echo_stderr: true,
    };
    match run_host_agent(&opts) {
        Ok(report) => {
            eprintln!(
                "host {host} of run {run}: {} ticks; {} drone process(es) stopped",
                report.ticks,
                report.processes.len()
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("swarmshow host-agent: error: host {host} of run {run}: {e}");
            Ok(ExitCode::from(e.exit_code()))
        }
    }
}

/// `swarmshow host-agent` in a build without the feature.
#[cfg(not(feature = "multi-host"))]
fn host_agent(_: String, _: usize, _: PathBuf, _: u64) -> Result<ExitCode> {
    Err(swarmshow::launch::multi_host_not_built("host-agent").into())
}

/// `swarmshow replay`: fly the run again and say whether the hash is the recorded one.
fn replay(run_dir: &Path, layout: Layout, out: Option<PathBuf>) -> Result<ExitCode> {
    let mut opts = swarmshow::launch::replay::ReplayOptions::new(run_dir);
    opts.layout = layout;
    opts.out = out;
    opts.progress = true;
    let r = swarmshow::launch::replay::replay(&opts)
        .with_context(|| format!("replaying {}", run_dir.display()))?;
    println!("{}", r.replay.summary);
    println!("replay directory  {}", r.replay.dir.display());
    let losses: Vec<String> = r.losses.iter().map(|f| f.describe()).collect();
    println!(
        "replayed losses   {}",
        if losses.is_empty() {
            "none".to_string()
        } else {
            losses.join("; ")
        }
    );
    println!("recorded hash     {}", r.recorded_hash);
    println!("replayed hash     {}", r.replay.summary.hash);
    if r.same() {
        println!("record == replay  yes");
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "swarmshow: the replay diverged: recorded hash {}, replayed {} (layout {})",
            r.recorded_hash,
            r.replay.summary.hash,
            layout.name()
        );
        Ok(ExitCode::from(1))
    }
}

/// Exit status of a run that completed with drones lost to unscheduled faults.
const EXIT_UNSCHEDULED_LOSS: u8 = 3;
/// Exit status of `design` and `check` when the show breaks a limit.
const EXIT_VIOLATIONS: u8 = 4;

/// A progress bar over `what` for the show commands' long steps.
fn show_progress(what: &'static str) -> (indicatif::ProgressBar, impl FnMut(u64, u64)) {
    let bar = swarmshow::run::progress_bar(0, what);
    let b = bar.clone();
    (bar, move |done: u64, total: u64| {
        b.set_length(total);
        b.set_position(done);
    })
}

/// Write a JSON report next to the show commands' output.
fn write_json(path: &Path, text: &str) -> Result<()> {
    swarmshow::run::write_atomic(path, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

fn design(
    storyboard: &Path,
    output: Option<PathBuf>,
    json: Option<PathBuf>,
    fps: f64,
) -> Result<ExitCode> {
    show_files::validate_fps("--fps", fps)?;
    let (bar, mut progress) = show_progress("planning");
    let d = show_files::design_file(storyboard, &mut progress);
    bar.finish_and_clear();
    let d = d?;
    print!("{}", show_files::design_summary(&d.show, &d.entries));
    let (bar, mut progress) = show_progress("checking");
    let report = show_files::check_show(&d.show, &d.show.limits, fps, &mut progress);
    bar.finish_and_clear();
    let report = report?;
    println!("{report}");
    let out = output.unwrap_or_else(|| show_files::default_output(&d.show));
    show_files::write_skybrush(&d.show, &out, fps)?;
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

fn bench_shows(sizes: &[usize], json: Option<PathBuf>) -> Result<ExitCode> {
    let max = swarmshow::show::storyboard::MAX_SHOW_DRONES;
    if let Some(&n) = sizes.iter().find(|&&n| n == 0 || n > max) {
        return Err(show_files::ShowError::Invalid {
            field: "--shows".into(),
            message: format!("{n}; allowed 1 to {max} drones"),
        }
        .into());
    }
    let bar = swarmshow::run::progress_bar(sizes.len() as u64, "shows");
    let mut rows = Vec::new();
    for &n in sizes {
        bar.set_message(format!("N={n}"));
        rows.push(
            swarmshow::showbench::measure(n).with_context(|| format!("show bench, {n} drones"))?,
        );
        bar.inc(1);
    }
    bar.finish_and_clear();
    print!("{}", swarmshow::showbench::table(&rows));
    if let Some(p) = json {
        write_json(&p, &serde_json::to_string_pretty(&rows)?)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn check(show: &Path, json: Option<PathBuf>, fps: f64, limits: &LimitArgs) -> Result<ExitCode> {
    show_files::validate_fps("--fps", fps)?;
    let (report, drift) = if show.is_dir() {
        let (bar, mut progress) = show_progress("checking");
        let r = show_files::check_run(show, |l| limits.apply(l), fps, &mut progress);
        bar.finish_and_clear();
        let (report, drift) = r?;
        (report, Some(drift))
    } else {
        let (bar, mut progress) = show_progress("reading");
        let loaded = show_files::load(show, &mut progress);
        bar.finish_and_clear();
        let loaded = loaded?;
        let lim = limits.apply(loaded.limits.clone());
        let (bar, mut progress) = show_progress("checking");
        let report = show_files::check_show(&loaded.show, &lim, fps, &mut progress);
        bar.finish_and_clear();
        (report?, None)
    };
    println!("{report}");
    if let Some(d) = &drift {
        println!("{d}");
    }
    if let Some(p) = json {
        let text = match &drift {
            Some(d) => show_files::flown_json(&report, d),
            None => report.to_json(),
        };
        write_json(&p, &text)?;
        println!("report            {}", p.display());
    }
    Ok(if report.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_VIOLATIONS)
    })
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

/// The table options of `swarmshow export`.
struct ExportTable {
    every: Option<u64>,
    drones: Option<Vec<u32>>,
    fields: Option<Vec<String>>,
}

/// `swarmshow export`: the format named, or the one `-o`'s extension names, or
/// Skybrush (what `export` wrote before it wrote tables); options of the other kind
/// of export are refused.
fn export(
    run_dir: &Path,
    format: Option<ExportFormat>,
    output: Option<PathBuf>,
    fps: Option<f64>,
    designed: bool,
    table: ExportTable,
) -> Result<()> {
    use swarmshow::export::{ExportError, ExportOptions, Format};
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
    let refuse = |option: &str, applies: &str| -> Result<()> {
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
                (table.every.is_some(), "--every"),
                (table.drones.is_some(), "--drones"),
                (table.fields.is_some(), "--fields"),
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
            let n = show_files::export_run(run_dir, &out, fps, designed)?;
            println!("{} ({n} drones at {fps} fps)", out.display());
            return Ok(());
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
    let opts = ExportOptions {
        format,
        output,
        every: table.every.unwrap_or(1),
        drones: table.drones,
        fields: table.fields,
    };
    let started = std::time::Instant::now();
    let (bar, mut progress) = show_progress("export");
    let done = swarmshow::export::export(run_dir, &opts, &mut progress);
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
    Ok(())
}

/// `swarmshow view`: write the page and say what it holds.
fn view(input: &Path, output: Option<PathBuf>, fps: f64) -> Result<()> {
    let out = output.unwrap_or_else(|| {
        if input.is_dir() {
            input.join("view.html")
        } else {
            let stem = input.file_stem().unwrap_or(input.as_os_str());
            Path::new("runs").join(stem).join("view.html")
        }
    });
    let s = swarmshow::view::view(input, &out, fps)?;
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
    Ok(())
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Plan {
            config,
            output,
            json,
            csv,
            seed,
        } => {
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
        }
        Command::Run { flight, layout } => return fly(flight, layout, None, None, None),
        Command::Launch {
            flight,
            layout,
            drones,
            answer_timeout_ms,
            hosts,
        } => return fly(flight, layout, drones, answer_timeout_ms, hosts),
        Command::Hosts { run_dir, host } => {
            let scenario = load(&run_dir.join("scenario.toml"))?;
            let topology = swarmshow::transport::iox::Topology::of(&scenario);
            let run = swarmshow::bridge::HostsRun::load(&run_dir, &topology)?;
            print!("{}", run.listing(&topology, host)?);
        }
        Command::HostAgent {
            run,
            host,
            dir,
            startup_timeout_ms,
        } => return host_agent(run, host, dir, startup_timeout_ms),
        Command::Replay {
            run_dir,
            layout,
            out,
        } => return replay(&run_dir, layout, out),
        Command::Bench {
            config,
            drones,
            layouts,
            ticks,
            json,
            out,
            shows,
            child,
            hosts,
        } => {
            if !shows.is_empty() {
                return bench_shows(&shows, json);
            }
            let scenario = load(&config)?;
            let out = out.unwrap_or_else(|| Path::new("runs").join("bench"));
            if child {
                let (Some(&n), Some(&layout)) = (drones.first(), layouts.first()) else {
                    anyhow::bail!("bench --child needs one --drones and one --layouts");
                };
                let m = bench_layout(&scenario, layout, n, ticks, &out, None, 1)?;
                println!("{}", serde_json::to_string(&m)?);
                return Ok(ExitCode::SUCCESS);
            }
            // Every size must fit before the first measurement starts.
            for &n in &drones {
                for &layout in &layouts {
                    swarmshow::capacity::check(n, layout)
                        .with_context(|| format!("bench {} with {n} drones", layout.name()))?;
                }
            }
            let exe = std::env::current_exe().context("finding the swarmshow binary")?;
            let mut rows = Vec::new();
            for &n in &drones {
                for &layout in &layouts {
                    eprintln!("bench: {} with {n} drones, {ticks} ticks", layout.name());
                    let dir = out.join(format!("{}-{n}", layout.name()));
                    let m = match layout {
                        Layout::Processes => {
                            bench_layout(&scenario, layout, n, ticks, &dir, None, 1)
                        }
                        _ => bench_in_child(&exe, &config, layout, n, ticks, &dir),
                    }
                    .with_context(|| format!("bench {} with {n} drones", layout.name()))?;
                    rows.push(m);
                    if layout != Layout::Processes {
                        continue;
                    }
                    for &h in hosts.iter().filter(|&&h| h > 1) {
                        eprintln!("bench: processes over {h} hosts with {n} drones, {ticks} ticks");
                        let dir = out.join(format!("processes-{h}h-{n}"));
                        let m = bench_layout(&scenario, layout, n, ticks, &dir, None, h)
                            .with_context(|| {
                                format!("bench processes over {h} hosts, {n} drones")
                            })?;
                        rows.push(m);
                    }
                }
            }
            println!("{}", bench_table(&rows, scenario.simulation.dt));
            if let Some(p) = json {
                write_json(&p, &serde_json::to_string_pretty(&rows)?)?;
            }
        }
        Command::Design {
            storyboard,
            output,
            json,
            fps,
        } => return design(&storyboard, output, json, fps),
        Command::Check {
            show,
            json,
            fps,
            limits,
        } => return check(&show, json, fps, &limits),
        Command::Export {
            run_dir,
            format,
            output,
            fps,
            designed,
            every,
            drones,
            fields,
        } => {
            let table = ExportTable {
                every,
                drones,
                fields,
            };
            export(&run_dir, format, output, fps, designed, table)?;
        }
        Command::View { input, output, fps } => view(&input, output, fps)?,
        Command::Analyze { run_dir, json } => {
            let analysis = swarmshow::analysis::analyze(&run_dir)?;
            if json {
                println!("{}", analysis.to_json());
            } else {
                println!("{analysis}");
            }
        }
        Command::Plot { run_dir, out } => {
            let out = out.unwrap_or_else(|| run_dir.join("plots"));
            let files = swarmshow::analysis::plot_run(&run_dir, &out)?;
            for f in files {
                println!("{}", f.display());
            }
        }
        Command::Compare {
            config,
            strategies,
            json,
            out,
        } => {
            let scenario = load(&config)?;
            let list = swarmshow::analysis::parse_strategies(&strategies)?;
            let out =
                out.unwrap_or_else(|| Path::new("runs").join(format!("{}-compare", scenario.name)));
            let table = swarmshow::launch::compare::compare(&scenario, &list, &out)
                .with_context(|| format!("comparing strategies on {}", config.display()))?;
            print!("{}", table.to_markdown());
            if let Some(p) = json {
                swarmshow::run::write_atomic(&p, table.to_json().as_bytes())
                    .with_context(|| format!("writing {}", p.display()))?;
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // A report piped into `head` ends quietly when the pipe closes, as other Unix
    // tools do, instead of panicking on the write. Not for the commands that fly: a
    // launcher must outlive a closed stdout to stop its processes and remove the run's
    // shared memory.
    if !matches!(
        cli.command,
        Command::Run { .. }
            | Command::Launch { .. }
            | Command::Replay { .. }
            | Command::Bench { .. }
            | Command::HostAgent { .. }
    ) {
        // SAFETY: restores the default action of one signal before any thread starts.
        unsafe {
            libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        }
    }
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("swarmshow: error: {e:#}");
            // 2: bad input; 130: interrupted; 1: the run could not complete.
            let code = if let Some(l) = e.downcast_ref::<LaunchError>() {
                match l.exit_code() {
                    c @ (2 | 130) => c,
                    _ => 1,
                }
            } else if let Some(s) = e.downcast_ref::<show_files::ShowError>() {
                if s.is_bad_input() { 2 } else { 1 }
            } else if let Some(x) = e.downcast_ref::<swarmshow::export::ExportError>() {
                if x.is_bad_input() { 2 } else { 1 }
            } else if let Some(v) = e.downcast_ref::<swarmshow::view::ViewError>() {
                if v.is_bad_input() { 2 } else { 1 }
            } else if let Some(a) = e.downcast_ref::<swarmshow::analysis::AnalysisError>() {
                if a.is_bad_input() { 2 } else { 1 }
            } else if e.downcast_ref::<swarmshow::config::ConfigError>().is_some()
                || e.downcast_ref::<swarmshow::config::Invalid>().is_some()
                || e.downcast_ref::<swarmshow::hosts::HostsError>().is_some()
                || matches!(
                    e.downcast_ref::<swarmshow::bridge::BridgeError>(),
                    Some(swarmshow::bridge::BridgeError::Hosts(_))
                )
                || matches!(
                    e.downcast_ref::<swarmshow::run::RunError>(),
                    Some(swarmshow::run::RunError::Invalid(_))
                )
            {
                2
            } else {
                1
            };
            ExitCode::from(code)
        }
    }
}
