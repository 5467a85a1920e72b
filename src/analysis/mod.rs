//! Metrics of a flight: computed online by the plant loop for the summary, and from a
//! run log by `swarmshow analyze`.

pub mod metrics;
pub mod summary;

pub use metrics::FlightMetrics;
pub use summary::Summary;
