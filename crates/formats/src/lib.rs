//! swarmshow-formats: the show files swarmshow reads and writes (docs/shows.md).
//!
//! - [`skybrush`]: Skybrush's zipped CSV (one `Drone N.csv` per drone) and the
//!   static-formation CSV.
//!
//! Shows are [`swarmshow_core::show::Show`]s; this crate turns them into bytes and
//! files and back.

pub mod skybrush;
