//! The events of a flight: what happened at which tick to which drone. The flight
//! loop reports them; the log records them (`log.bin`), analysis reads them.

use serde::{Deserialize, Serialize};

/// What kind of thing happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// Two drones came within R_s of each other (`drone`, `other`).
    DroneProximity,
    /// A drone came within R_s of an obstacle surface (`drone`, `other` = obstacle).
    ObstacleProximity,
    /// The plant declared a drone lost.
    DroneLost,
    /// A scheduled fault took effect.
    Fault,
    /// A drone's perception had more drones, or more obstacle surfaces, within R_d than
    /// a frame carries (the detail says which and how many).
    PerceptionTruncated,
    /// The live communication graph changed (a drone was lost).
    GraphChange,
    /// A show's spare (`drone`) took the slot of a lost drone (`other`).
    SpareTakeover,
    /// A drone's failsafe fired (the detail names the kind, the reason and the action).
    Failsafe,
}

/// One event of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Tick at which it happened.
    pub tick: u64,
    /// What happened.
    pub kind: EventKind,
    /// The drone concerned.
    pub drone: Option<u32>,
    /// The other party: a drone or an obstacle index.
    pub other: Option<u32>,
    /// Human-readable detail.
    pub detail: String,
}
