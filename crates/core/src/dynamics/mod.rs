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
//!   power-law shear (not wired into the plant yet).

pub mod disturbance;
pub mod quadrotor;
pub mod rk4;
pub mod turbulence;

pub use disturbance::{AttitudeDisturbance, OrnsteinUhlenbeck};
pub use quadrotor::{
    Actuation, BodyState, Model, Quadrotor, QuadrotorParams, rotational_coupling,
    translational_accel,
};
