//! The process swarm over several "hosts" on this machine (docs/multi-host.md): each
//! host its own iceoryx2 domain (prefix, root, bell), nothing shared between them but
//! the Zenoh connection on loopback. Behind the `multi-host` feature; without it, the
//! request is refused with exit status 2.
//!
//! The lockstep contracts (same flight, crash, freeze, link faults, stop) run over the
//! bridge in tests/conformance.rs, as for every backend. Here: bigger generated swarms
//! over two and three hosts are the sequential flight (the shared
//! `flying::same_as_sequential` with the `Bridge` backend), scheduled faults across
//! hosts, a host's agent killed in mid-flight, and the `swarmshow hosts` listing.

mod common;
#[cfg(feature = "multi-host")]
mod flying;

use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use common::*;
#[cfg(feature = "multi-host")]
use flying::{Bridge, assert_no_domain_leftovers, hosts_file};

#[cfg(feature = "multi-host")]
mod bridged {
    use super::*;
    use swarmshow::hosts::{HostsFile, Placement};
    use swarmshow::transport::iox::Topology;

    /// Fly a generated swarm of `n` over `HOSTS` hosts ([`Bridge`]) and sequentially,
    /// with the faults `faults(placement)` scheduled: the same flight frame by frame,
    /// no unscheduled loss, and the bridge backend's own checks (bytes crossed hosts
    /// over the cut edges, one agent per other host, nothing left on any domain).
    /// Returns the multi-host run's summary.
    fn same_as_one_host<const HOSTS: usize>(
        tag: &str,
        n: usize,
        faults: impl FnOnce(&Placement) -> Vec<swarmshow::faults::Fault>,
    ) -> swarmshow::analysis::Summary {
        let run = run_id(tag);
        let base = scratch(&run);
        let scenario = tiny(300)
            .with_generated_swarm(n)
            .expect("a generated swarm");
        let topology = Topology::of(&scenario.graph());
        // The placement depends on the number of hosts and the graph only, so any
        // loopback file of HOSTS hosts gives the one the flight will have.
        let placement = Placement::for_hosts(&hosts_file(HOSTS, &base), &topology.neighbours)
            .expect("placement");
        let faults = faults(&placement);
        let scenario = scenario
            .edited(|s| s.faults.extend(faults))
            .expect("the faults are valid");
        assert!(
            placement.cut_edges(&topology.neighbours) > 0,
            "the split must cut edges, or no share crosses hosts"
        );
        if HOSTS == 3 {
            // Shares between hosts 1 and 2 then travel through host 0.
            assert!(
                placement
                    .cut_between(&topology.neighbours)
                    .iter()
                    .any(|&(a, b, k)| (a, b) == (1, 2) && k > 0),
                "hosts 1 and 2 must share edges: {:?}",
                placement.cut_between(&topology.neighbours)
            );
        }
        let r2 = run.clone();
        let flown = watchdog(&run, Duration::from_secs(240), move || {
            let c = flying::same_as_sequential::<Bridge<HOSTS>>(&scenario, &base, &r2);
            let file = HostsFile::load(&c.flown.dir.join("hosts.toml")).expect("hosts.toml");
            let flown_placement =
                Placement::for_hosts(&file, &topology.neighbours).expect("placement");
            assert_eq!(
                flown_placement.as_slice(),
                placement.as_slice(),
                "the run's placement is the one its faults were chosen on"
            );
            let _ = std::fs::remove_dir_all(&base);
            c.flown.summary
        });
        assert_eq!(flown.drones as usize, n);
        assert!(flown.unscheduled_losses.is_empty());
        flown
    }

    #[test]
    fn two_hosts_fly_16_drones_as_one_host() {
        let s = same_as_one_host::<2>("mh2", 16, |_| Vec::new());
        assert!(s.events.is_empty(), "{:?}", s.events);
    }

    /// Three hosts: the shares between hosts 1 and 2 go through host 0.
    #[test]
    fn three_hosts_fly_24_drones_as_one_host() {
        same_as_one_host::<3>("mh3", 24, |_| Vec::new());
    }

    /// Scheduled faults on the far side of the bridge fly as on one host: a crash of a
    /// host 1 drone (lost at its tick, no unscheduled loss) and 30 % packet loss on
    /// every link, the cut ones included.
    #[test]
    fn faults_across_hosts_fly_as_on_one_host() {
        use swarmshow::faults::Fault;
        let mut crashed = 0;
        let s = same_as_one_host::<2>("mhfault", 16, |p| {
            crashed = p.drones_on(1)[2];
            vec![
                Fault::Crash {
                    drone: crashed,
                    tick: 120,
                },
                Fault::PacketLoss {
                    p: 0.3,
                    from: None,
                    to: None,
                    both: false,
                    ticks: None,
                },
            ]
        });
        let lost: Vec<_> = s
            .events
            .iter()
            .filter(|e| e.kind == swarmshow::log::EventKind::DroneLost)
            .map(|e| (e.drone, e.tick))
            .collect();
        assert_eq!(lost, vec![(Some(crashed as u32), 120)], "{:?}", s.events);
    }
}

/// Start `swarmshow launch` on a file-backed scenario with `args`; returns the child.
fn launch_cli(test_run: &str, config: &Path, out: &Path, args: &[&str]) -> std::process::Child {
    Command::new(swarmshow_exe())
        .arg("launch")
        .arg(config)
        .arg("--out")
        .arg(out)
        .args(args)
        .env("SWARMSHOW_TEST_LAUNCH_RUN", test_run)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start swarmshow launch")
}

/// The live children of `parent` whose arguments contain `word`.
#[cfg(feature = "multi-host")]
fn children_with(parent: i32, word: &str) -> Vec<i32> {
    children_of(parent)
        .into_iter()
        .filter(|&pid| cmdline(pid).is_some_and(|a| a.iter().any(|x| x == word)))
        .collect()
}

#[cfg(feature = "multi-host")]
#[test]
fn killing_a_hosts_agent_loses_its_drones_and_the_run_completes() {
    let run = run_id("mhkill");
    let base = scratch(&run);
    let file = hosts_file(2, &base.join("run"));
    let hosts_path = base.join("hosts.toml");
    std::fs::write(&hosts_path, file.to_toml()).expect("write hosts.toml");
    let config = base.join("tiny.toml");
    std::fs::write(&config, tiny_toml(4000)).expect("write the scenario");
    let out = base.join("run");
    let r2 = run.clone();
    let (status, stdout, stderr, host1) = watchdog(&run, Duration::from_secs(300), move || {
        let mut child = launch_cli(
            &r2,
            &config,
            &out,
            &[
                "--drones",
                "16",
                "--hosts",
                hosts_path.to_str().expect("utf-8"),
            ],
        );
        let launcher = child.id() as i32;
        let mut agent = Vec::new();
        wait_until("host 1's agent", Duration::from_secs(60), || {
            agent = children_with(launcher, "host-agent");
            !agent.is_empty()
        });
        let agent = agent[0];
        // Its drones, by their domain's run id, once the flight is under way.
        let run_id = arg_after(&cmdline(agent).expect("agent alive"), "--run").expect("--run");
        let domain = format!("{run_id}-h1");
        let partial = out.join("log.bin.partial");
        wait_until(
            "the flight to be under way",
            Duration::from_secs(120),
            || std::fs::metadata(&partial).is_ok_and(|m| m.len() > 200_000),
        );
        let drones = run_pids(&domain);
        assert_eq!(
            drones.len(),
            8,
            "host 1 flies 8 drone processes: {drones:?}"
        );
        // SAFETY: kill(2) on the agent this test's launcher started (its child).
        unsafe {
            libc::kill(agent, libc::SIGKILL);
        }
        let status = wait_child(&mut child, "swarmshow launch", Duration::from_secs(120));
        let mut stdout = String::new();
        let _ = child
            .stdout
            .take()
            .expect("piped")
            .read_to_string(&mut stdout);
        let mut stderr = String::new();
        let _ = child
            .stderr
            .take()
            .expect("piped")
            .read_to_string(&mut stderr);
        // The agent's drones are gone too (they follow their parent).
        wait_until("host 1's drones to exit", Duration::from_secs(10), || {
            drones
                .iter()
                .all(|&p| !pid_exists(p) || cmdline(p).is_none())
        });
        (status, stdout, stderr, run_id)
    });
    assert_eq!(
        status.code(),
        Some(3),
        "a lost host is an unscheduled loss: exit 3\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    let dir = base.join("run");
    let summary: swarmshow::analysis::Summary = serde_json::from_str(
        &std::fs::read_to_string(dir.join("summary.json")).expect("summary.json"),
    )
    .expect("summary parses");
    let file = swarmshow::hosts::HostsFile::load(&dir.join("hosts.toml")).expect("hosts.toml");
    let topology = swarmshow::transport::iox::Topology::of(
        &swarmshow::config::Scenario::load(&dir.join("scenario.toml"))
            .expect("scenario")
            .graph(),
    );
    let placement =
        swarmshow::hosts::Placement::for_hosts(&file, &topology.neighbours).expect("placement");
    let mut lost = summary.unscheduled_losses.clone();
    lost.sort_unstable();
    let expected: Vec<u32> = placement.drones_on(1).iter().map(|&i| i as u32).collect();
    assert_eq!(lost, expected, "exactly host 1's drones are lost");
    // All at one tick, and the run went on to its end.
    let ticks: Vec<u64> = summary
        .events
        .iter()
        .filter(|e| e.kind == swarmshow::log::EventKind::DroneLost)
        .map(|e| e.tick)
        .collect();
    assert_eq!(ticks.len(), 8, "{:?}", summary.events);
    assert!(ticks.iter().all(|&t| t == ticks[0]), "one tick: {ticks:?}");
    assert!(ticks[0] > 0 && ticks[0] < summary.ticks);
    assert_eq!(summary.ticks, 4000);
    assert!(stderr.contains("host 1"), "{stderr}");
    assert_no_domain_leftovers(&host1, &file);
}

#[cfg(not(feature = "multi-host"))]
#[test]
fn hosts_need_the_multi_host_feature() {
    let run = run_id("nomh");
    let base = scratch(&run);
    let config = base.join("tiny.toml");
    std::fs::write(&config, tiny_toml(50)).expect("write the scenario");
    let hosts = base.join("hosts.toml");
    std::fs::write(
        &hosts,
        "[[host]]\nname = \"a\"\nlisten = \"tcp/127.0.0.1:17999\"\n[[host]]\nname = \"b\"\n",
    )
    .expect("write hosts.toml");
    let mut child = launch_cli(
        &run,
        &config,
        &base.join("run"),
        &["--hosts", hosts.to_str().expect("utf-8")],
    );
    let status = wait_child(&mut child, "swarmshow launch", Duration::from_secs(60));
    let mut stderr = String::new();
    let _ = child
        .stderr
        .take()
        .expect("piped")
        .read_to_string(&mut stderr);
    assert_eq!(status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--features multi-host"), "{stderr}");
    assert!(
        !base.join("run").join("log.bin").exists(),
        "nothing is flown"
    );
}

/// `swarmshow hosts RUN_DIR` (in every build: it only reads files) prints where each
/// drone flies, `--host H` the drone ids `scripts/launch.sh` starts on host H, and a
/// host outside the run is refused with exit status 2 naming `--host` and the range.
#[test]
fn the_hosts_command_lists_each_hosts_drones() {
    let run = run_id("hostslist");
    let dir = scratch(&run);
    // tiny_toml's graph is the path 0-1-2-3: on two hosts {0, 1} and {2, 3}, one edge cut.
    std::fs::write(dir.join("scenario.toml"), tiny_toml(50)).expect("write the scenario");
    std::fs::write(
        dir.join("hosts.toml"),
        "[[host]]\nname = \"a\"\nlisten = \"tcp/127.0.0.1:17999\"\n[[host]]\nname = \"b\"\n",
    )
    .expect("write hosts.toml");
    let hosts = |args: &[&str]| {
        let out = Command::new(swarmshow_exe())
            .arg("hosts")
            .arg(&dir)
            .args(args)
            .stdin(Stdio::null())
            .output()
            .expect("run swarmshow hosts");
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, stdout, stderr) = hosts(&[]);
    assert_eq!(code, Some(0), "{stderr}");
    assert_eq!(
        stdout,
        "2 hosts: a 2 drones, b 2 drones; 1 of 3 graph edges cut (a–b 1)\n\
         host 0 (a): drones [0, 1]\n\
         host 1 (b): drones [2, 3]\n"
    );
    let (code, stdout, stderr) = hosts(&["--host", "1"]);
    assert_eq!((code, stdout.as_str()), (Some(0), "2 3\n"), "{stderr}");
    let (code, stdout, stderr) = hosts(&["--host", "2"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stdout.is_empty(), "{stdout}");
    assert!(
        stderr.contains("--host") && stderr.contains("0..=1"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).expect("remove the scratch directory");
}
