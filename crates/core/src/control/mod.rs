//! Controllers and observers (docs/design.md §3): consensus with pinning, the repulsive
//! potential field, the thrust/attitude mapping, the extended state observer, the
//! command filter and the backstepping attitude law.
//!
//! One tick of a 6-DOF drone composes them in this order: [`ConsensusLaw`] (+
//! [`RepulsiveField`]) gives U^P; [`thrust_attitude`] maps it to T^d, φ^d, θ^d;
//! [`CommandFilter`] smooths Θ^d into Θ^d, Θ̇^d, Θ̈^d; [`BacksteppingAttitude`] gives U^Θ
//! using D̂ from [`ExtendedStateObserver::estimate`]; then the ESO is stepped with the
//! measured Θ and the applied U^Θ. [`Strategy`] says which pieces are on.

pub mod apf;
pub mod attitude;
pub mod consensus;
pub mod eso;
pub mod strategy;
pub mod tdo;
pub mod thrust;

#[cfg(test)]
mod closed_loop_tests;

pub use apf::{Repulsion, RepulsiveField};
pub use attitude::{BacksteppingAttitude, CommandFilter, FilteredCommand};
pub use consensus::{ConsensusLaw, NeighbourError};
pub use eso::{ExtendedStateObserver, error_poles, slowest_time_constant};
pub use strategy::Strategy;
pub use thrust::{ThrustAttitude, thrust_attitude};
