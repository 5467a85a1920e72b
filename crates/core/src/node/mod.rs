//! The pure drone and plant state machines (docs/design.md §2).
//!
//! Every layout — the sequential loop, crossbeam threads, iceoryx2 processes — runs
//! exactly this code; the layouts differ only in how the messages of `msg.rs` move.

pub mod airframe;
pub mod board;
pub mod drone;
pub mod failsafe;
pub mod nav;
pub mod params;
pub mod plant;
pub mod sensing;

pub use board::ShareBoard;
pub use drone::DroneNode;
pub use params::SwarmParams;
pub use plant::{Plant, PlantView};
