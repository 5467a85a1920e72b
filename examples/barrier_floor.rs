//! The cost of the lockstep barrier alone, with no physics, no control and no iceoryx2:
//! a "plant" wakes N "drones" through the run's [`Bell`] and waits until the last one
//! has answered, T times. Drones are either OS processes (this binary re-executed) or
//! threads of this process, so the difference between the two is the price of switching
//! address spaces on this machine.
//!
//! ```text
//! cargo run --release --example barrier_floor -- 64 5000
//! ```
//!
//! prints µs per tick for processes and threads at the given N (default 4, 16, 64).

use std::process::{Child, Command};
use std::time::{Duration, Instant};

use swarmshow::transport::iox::bell::{Bell, Rung, bell_name};

const SLICE: Duration = Duration::from_millis(2);

/// One drone: wait for each of `ticks` rings, answer each. A drone process whose
/// parent has gone exits instead of waiting for rings that will never come.
fn drone(run: &str, ticks: u64) {
    let parent = std::os::unix::process::parent_id();
    let bell = Bell::open(run, 1).expect("open the bell");
    let mut seen = bell.frame_gen();
    bell.wake_plant();
    for _ in 0..ticks {
        loop {
            let g = bell.frame_gen();
            if g != seen {
                seen = g;
                break;
            }
            if bell.drone_wait(seen, SLICE) == Rung::TimedOut
                && std::os::unix::process::parent_id() != parent
            {
                return;
            }
        }
        bell.answered();
    }
}

/// The plant: wait for every drone to be up, then ring and collect `ticks` times.
/// Returns µs per tick.
fn plant(bell: &Bell, n: usize, ticks: u64, ready_from: u32) -> f64 {
    let deadline = Instant::now() + Duration::from_secs(30);
    while bell.plant_seq().wrapping_sub(ready_from) < n as u32 {
        assert!(Instant::now() < deadline, "drones did not come up");
        std::thread::sleep(Duration::from_millis(1));
    }
    let started = Instant::now();
    for _ in 0..ticks {
        let before = bell.plant_seq();
        bell.expect_answers(n);
        bell.ring_drones();
        loop {
            let s = bell.plant_seq();
            if s != before {
                break;
            }
            bell.plant_wait(s, SLICE);
        }
    }
    started.elapsed().as_secs_f64() * 1e6 / ticks as f64
}

fn measure(n: usize, ticks: u64, processes: bool) -> f64 {
    let run = format!("floor-{}-{n}-{}", std::process::id(), u8::from(processes));
    let bell = Bell::open(&run, n).expect("open the bell");
    let ready_from = bell.plant_seq();
    let us = if processes {
        let exe = std::env::current_exe().expect("own path");
        let mut children: Vec<Child> = (0..n)
            .map(|_| {
                Command::new(&exe)
                    .args(["--drone", &run, &ticks.to_string()])
                    .spawn()
                    .expect("spawn a drone")
            })
            .collect();
        let us = plant(&bell, n, ticks, ready_from);
        for c in &mut children {
            c.wait().expect("reap a drone");
        }
        us
    } else {
        std::thread::scope(|s| {
            for _ in 0..n {
                let run = run.clone();
                s.spawn(move || drone(&run, ticks));
            }
            plant(&bell, n, ticks, ready_from)
        })
    };
    let _ = std::fs::remove_file(format!("/dev/shm/{}", bell_name(&run)));
    us
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("--drone") {
        drone(&args[2], args[3].parse().expect("ticks"));
        return;
    }
    let sizes: Vec<usize> = match args.get(1) {
        Some(n) => vec![n.parse().expect("N")],
        None => vec![4, 16, 64],
    };
    let ticks: u64 = args.get(2).map_or(5000, |t| t.parse().expect("ticks"));
    println!("drones   processes µs/tick   threads µs/tick   ratio");
    for n in sizes {
        let p = measure(n, ticks, true);
        let t = measure(n, ticks, false);
        println!("{n:6}   {p:17.1}   {t:15.1}   {:5.2}", p / t);
    }
}
