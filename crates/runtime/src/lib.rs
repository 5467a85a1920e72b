//! swarmshow-runtime: flying a validated scenario (docs/design.md §1, §6, §8).
//!
//! - [`config`]: the scenario file (TOML), its validation, and the parameter structs
//!   of the core it yields ([`config::ValidScenario`]);
//! - [`run`]: the run directory and the flight loop over any
//!   [`swarmshow_transport::PlantLink`], reporting through sinks;
//! - [`launch`]: the process layout (spawn, supervise, stop), replays, benchmarks;
//! - [`log`], [`summary`]: the run log with its streaming state hash, and the summary;
//! - [`show`]: show scenarios and files: `show.bin`, designing and checking show files;
//! - [`files`]: files written whole (temporary name, fsync, rename).

pub mod config;
pub mod files;
pub mod launch;
pub mod log;
pub mod run;
pub mod show;
pub mod summary;
