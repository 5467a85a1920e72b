//! Quadrotor models (docs/design.md §3): point mass and Euler-angle 6-DOF, RK4 with
//! substeps, attitude disturbance and wind.
//!
//! - [`quadrotor`]: the plant equations ẍ = (T/m)(…) + w, Θ̇ = Ω,
//!   Ω̇ = F(Θ,Ω) + G U^Θ + D(t), the point-mass baseline Ṗ = V, V̇ = U^P + w, actuator
//!   limits and the ground plane;
//! - [`disturbance`]: D(t) = bias + amplitude ∘ sin(ω t + phase) and the
//!   Ornstein–Uhlenbeck wind gust;
//! - [`rk4`]: the one Runge–Kutta step every integrated state uses;
//! - [`turbulence`]: the Dryden low-altitude field sampled in space and time, and the
//!   power-law shear;
//! - [`air`]: `[air]`, the mean wind with shear plus turbulence a drone flies through;
//! - [`wake`]: the rotor wake of a drone above;
//! - [`rotors`]: the mixer, per-rotor saturation and motor lag of a quadrotor X;
//! - [`energy`]: power by momentum theory and the battery.

pub mod air;
pub mod disturbance;
pub mod energy;
pub mod quadrotor;
pub mod rk4;
pub mod rotors;
pub mod turbulence;
pub mod wake;

pub use disturbance::{AttitudeDisturbance, DisturbanceWave, OrnsteinUhlenbeck, StageWaves};
pub use quadrotor::{
    Actuation, AirInputs, Airframe, BodyState, Model, Quadrotor, QuadrotorParams,
    rotational_coupling, translational_accel,
};
