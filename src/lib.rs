//! swarmshow: a shared-memory, multi-process simulator for formation drone light shows.
//!
//! The crate implements the framework of `shared/reference/paper.txt` as specified in
//! `docs/design.md`, the design of record:
//!
//! - [`planning`]: the virtual leader's path (Q-learning or A* on a 26-connected grid,
//!   smoothed into a clamped B-spline and time-parametrised);
//! - [`control`]: the followers' consensus law with pinning, the repulsive potential
//!   field, the thrust/attitude mapping, the extended state observer and the
//!   backstepping attitude law;
//! - [`dynamics`]: point-mass and Euler-angle 6-DOF quadrotors, RK4, wind and
//!   attitude disturbances;
//! - [`node`]: the pure [`node::DroneNode`] and [`node::Plant`] state machines that
//!   every layout runs;
//! - [`transport`]: the lockstep contract and its backends (sequential loop, crossbeam
//!   threads, iceoryx2 processes);
//! - [`show`]: light shows: storyboards of formations compiled into per-drone
//!   trajectories and colours, optimal transitions, the safety check, Skybrush files;
//! - [`log`] and [`analysis`]: the run log with its streaming state hash, and the
//!   metrics computed from it;
//! - [`view`]: a show or run as one self-contained HTML page with a WebGL2 3D view;
//! - [`run`] and [`launch`]: flying a validated scenario ([`config::ValidScenario`]) in
//!   one process, or as processes; replays, comparisons, benchmarks;
//! - leaves used everywhere: [`geometry`] (obstacles, airspace), [`validation`] (the
//!   error naming a field and its range), [`files`] (files written whole).
//! - [`export`]: a run's log as CSV or Parquet tables for pandas, polars or MATLAB.
//! - [`bridge`]: the process layout over several hosts, Zenoh between them (feature
//!   `multi-host`).
//! - [`hosts`]: the machines of a multi-host run (`hosts.toml`) and the placement of
//!   drones on them that keeps graph neighbours on the same host.
//!
//! `dynamics`, `control`, `planning` and `node` are pure computation: explicit inputs
//! and `dt`, no clock, no I/O, no threads, no global state (the plan's file I/O is in
//! [`files`]). `analysis` only reads logs: the comparison runs are flown by
//! [`launch::compare`].
#![deny(missing_docs)]

pub mod analysis;
pub mod bridge;
pub mod capacity;
pub mod config;
pub mod control;
pub mod dynamics;
pub mod export;
pub mod faults;
pub mod files;
pub mod formation;
pub mod geometry;
pub mod hosts;
pub mod launch;
pub mod log;
pub mod msg;
pub mod node;
pub mod planning;
pub mod rng;
pub mod run;
pub mod show;
pub mod showbench;
pub mod spatial;
pub mod transport;
pub mod validation;
pub mod view;

/// 3-vector of `f64` used for positions (m), velocities (m/s), angles (rad) and so on.
pub type Vec3 = nalgebra::Vector3<f64>;
