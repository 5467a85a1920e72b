//! Files written whole: every file swarmshow writes goes through the `swarmshow-files`
//! crate ([`AtomicFile`] for streams, [`write_atomic`] for buffers: a temporary
//! `<path>.partial`, flushed to disk, then renamed), so a file at its final name is
//! complete; a failed write leaves no half file behind. The
//! plan's file I/O lives here too ([`PlanFile`]), so that `planning` stays pure
//! computation (it only turns a plan into bytes and back).

use std::path::{Path, PathBuf};

use swarmshow_core::planning::{Plan, PlanError};

pub use swarmshow_files::{AtomicFile, partial_path, partials, write_atomic};
pub use swarmshow_files::{
    InputError, InputLimit, OverwriteError, read_input, read_input_to_string,
    refuse_output_dir_over_inputs, refuse_output_over_inputs,
};

/// A file read one bounded record at a time, the run log: no limit on the whole.
pub const STREAMED: InputLimit = InputLimit::new(u64::MAX, "a streamed file");

/// Largest `plan.bin` read: 1 GiB, the bound its decoder keeps (a plan is a B-spline of
/// a few hundred control points: kilobytes).
const PLAN_FILE_LIMIT: InputLimit = InputLimit::new((1 << 30) + 12, "a plan.bin");

fn plan_io((path, source): (PathBuf, std::io::Error)) -> PlanError {
    PlanError::Io { path, source }
}

/// The plan's files: `plan.bin` ([`Plan::to_bytes`], written whole) and its JSON and
/// CSV exports. A trait, because [`Plan`] lives in the pure core, which writes no file.
pub trait PlanFile: Sized {
    /// Write the plan file ([`Plan::to_bytes`]) atomically.
    fn save(&self, path: impl AsRef<Path>) -> Result<(), PlanError>;
    /// Read a plan file written by [`PlanFile::save`] ([`Plan::from_bytes`]).
    fn load(path: impl AsRef<Path>) -> Result<Self, PlanError>;
    /// Write the JSON export ([`Plan::to_json`]) atomically.
    fn write_json(&self, path: impl AsRef<Path>) -> Result<(), PlanError>;
    /// Write the CSV of samples every `dt` seconds ([`Plan::to_csv`]) atomically.
    fn write_csv(&self, path: impl AsRef<Path>, dt: f64) -> Result<(), PlanError>;
}

impl PlanFile for Plan {
    fn save(&self, path: impl AsRef<Path>) -> Result<(), PlanError> {
        write_atomic(path.as_ref(), &self.to_bytes()?).map_err(plan_io)
    }

    fn load(path: impl AsRef<Path>) -> Result<Self, PlanError> {
        let path = path.as_ref();
        let bytes = swarmshow_files::read_input(path, PLAN_FILE_LIMIT).map_err(|e| {
            if e.is_refused() {
                PlanError::Format {
                    path: path.to_path_buf(),
                    reason: e.reason(),
                }
            } else {
                PlanError::Io {
                    path: path.to_path_buf(),
                    source: e.into_io_error(),
                }
            }
        })?;
        Self::from_bytes(&bytes, path)
    }

    fn write_json(&self, path: impl AsRef<Path>) -> Result<(), PlanError> {
        let path = path.as_ref();
        let mut text =
            serde_json::to_string_pretty(&self.to_json()).map_err(|e| PlanError::Format {
                path: path.to_path_buf(),
                reason: format!("cannot encode: {e}"),
            })?;
        text.push('\n');
        write_atomic(path, text.as_bytes()).map_err(plan_io)
    }

    fn write_csv(&self, path: impl AsRef<Path>, dt: f64) -> Result<(), PlanError> {
        write_atomic(path.as_ref(), self.to_csv(dt)?.as_bytes()).map_err(plan_io)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmshow_core::geometry::Airspace;
    use swarmshow_core::planning::{LeaderConfig, make_plan};

    #[test]
    fn a_saved_plan_loads_and_saves_again_byte_for_byte() {
        let leader = LeaderConfig {
            waypoints: vec![
                [0.0, 0.0, 2.0],
                [5.0, 1.0, 3.0],
                [8.0, 6.0, 3.0],
                [12.0, 6.0, 4.0],
            ],
            ..LeaderConfig::default()
        };
        let air = Airspace {
            min: [-5.0, -5.0, 0.0],
            max: [20.0, 20.0, 10.0],
        };
        let p = make_plan(&leader, None, &[], &air, 1, &mut |_, _| {}).unwrap();
        let dir = std::env::temp_dir().join(format!("swarmshow-plan-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("roundtrip.plan");
        p.save(&path).unwrap();
        let first = std::fs::read(&path).unwrap();
        let back = Plan::load(&path).unwrap();
        assert_eq!(back, p);
        back.save(&path).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), first);
        assert!(!partial_path(&path).exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
