//! Metrics of a flight: computed online by the plant loop for the summary, and from a
//! run log by `swarmshow analyze`.

pub mod compare;
pub mod data;
pub mod lyapunov;
pub mod plot;
pub mod report;

pub use compare::{Comparison, comparison, parse_strategies};
pub use data::RunData;
pub use plot::plot_run;
pub use report::{Analysis, AnalysisError, Reference, analyze, analyze_data};
pub use swarmshow_core::metrics::FlightMetrics;
pub use swarmshow_runtime::summary::Summary;
