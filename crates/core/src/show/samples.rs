//! Shows as samples: the plain data a show file holds (a drone's timed positions and
//! colours, a static formation's points), read and written by the formats crate.

/// Resolution of the positions of a sampled show, m: a Skybrush CSV holds millimetres
/// (the formats crate writes 3 decimals), so a position read back is within half of it.
pub const POSITION_RESOLUTION_M: f64 = 0.001;

/// One drone of a sampled show.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledDrone {
    /// The drone's name (CSV file name without `.csv`), e.g. `Drone 1`.
    pub name: String,
    /// Sample times, ms from show start, strictly increasing (250 ms apart at 4 fps).
    pub times_ms: Vec<u64>,
    /// Positions (x, y, z), m, in the show frame (NWU: x north, y west, z up).
    pub positions: Vec<[f64; 3]>,
    /// LED colours (R, G, B), 0–255; white when the file has no colour columns.
    pub colours: Vec<[u8; 3]>,
}

/// One point of a static formation (`Name,x_m,y_m,z_m,Red,Green,Blue`).
#[derive(Debug, Clone, PartialEq)]
pub struct FormationPoint {
    /// The point's (drone's) name, unique within the file.
    pub name: String,
    /// Position (x, y, z), m, in the show frame (NWU).
    pub position: [f64; 3],
    /// LED colour (R, G, B), 0–255; `None` when the file has no colour columns.
    pub colour: Option<[u8; 3]>,
}
