//! `losses.toml`: the losses outside a run's fault schedule, as the inputs that
//! replay them (docs/design.md §5.4, §8).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{RunError, io_err, write_atomic};

/// The drones a run lost to something outside its fault schedule (killed or stopped
/// from outside, too slow to answer), each recorded as the input it was: a crash of
/// that drone at the tick it did not answer. A scheduled crash at tick k and a loss
/// noticed while collecting tick k are the same event for the flight (the drone's
/// tick-k command never counts, its neighbours drop it from frame k + 1 on), so flying
/// the scenario with these as faults replays the run (`swarmshow replay`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Losses {
    /// One `kind = "crash"` fault per loss, in loss order.
    #[serde(default)]
    pub faults: Vec<swarmshow_core::faults::Fault>,
}

impl Losses {
    /// Largest `losses.toml` read: 64 MiB (a loss is ≈ 40 bytes; a run of 65,536 drones
    /// losing every one is 3 MB).
    pub const MAX_BYTES: u64 = 64 << 20;

    /// Write `losses.toml` atomically, with a header saying what it is.
    pub fn save(&self, path: &Path) -> Result<(), RunError> {
        let body = toml::to_string(self).map_err(|e| RunError::Invalid(e.to_string()))?;
        let text = format!(
            "# Drones this run lost to something outside its fault schedule, as the \
             scheduled\n# crashes that replay them: `swarmshow replay RUN_DIR`. Empty \
             when there were none.\n{body}"
        );
        write_atomic(path, text.as_bytes())
    }

    /// Read `losses.toml` (bounded); a run directory without one lost nothing
    /// unscheduled.
    pub fn load(path: &Path) -> Result<Self, RunError> {
        let limit = swarmshow_files::InputLimit::new(Self::MAX_BYTES, "a losses.toml");
        let text = match swarmshow_files::read_input_to_string(path, limit) {
            Ok(t) => t,
            Err(e) if e.is_not_found() => return Ok(Self::default()),
            Err(e) if e.is_refused() => return Err(RunError::Invalid(e.to_string())),
            Err(e) => return Err(io_err(path)(e.into_io_error())),
        };
        let losses: Self = toml::from_str(&text)
            .map_err(|e| RunError::Invalid(format!("{}: {e}", path.display())))?;
        if let Some(f) = losses
            .faults
            .iter()
            .find(|f| !matches!(f, swarmshow_core::faults::Fault::Crash { .. }))
        {
            return Err(RunError::Invalid(format!(
                "{}: a loss is recorded as kind = \"crash\", found {}",
                path.display(),
                f.describe()
            )));
        }
        Ok(losses)
    }
}
