//! Flying a show: a scenario whose `[show]` section names a storyboard or a Skybrush
//! zip, and the designed trajectories every drone of the run carries (`show.bin`).
//!
//! A show scenario leaves out `drones`, `graph` and (optionally) `airspace`: they come
//! from the show. Drone i starts at rest at its home, tracks its own designed
//! trajectory P_i^d(t), and is pinned with gain `show.pinning` (1 by default: every
//! show drone carries its own trajectory, as a real show drone carries its show file,
//! so every drone knows where it must be and none depends on a neighbour chain for
//! it; the consensus terms then only make neighbours correct their errors together).
//! The communication graph joins every drone to its `show.k_nearest` nearest drones in
//! the first formation (ties by id), symmetrised. The virtual leader of the paper has
//! no part in a show whose drones are all pinned to their own trajectories; the
//! scenario keeps a stationary leader at the show's origin for the code that plans one.
//!
//! The resolved scenario (with its drones and graph) and `show.bin` are written into
//! the run directory, so the plant and every drone process read the same show.

use std::path::Path;

use crate::config::{ConfigError, Scenario, ValidScenario};
use crate::show::files::{ShowError, load as load_show};
use swarmshow_core::Vec3;

use swarmshow_core::show::Show;
use swarmshow_core::workers::Workers;

pub use swarmshow_core::formation::k_nearest_edges;
pub use swarmshow_core::show::flight::{MAX_BYTES, ShowFlight, Takeover, nearest_spare};

/// Largest `show.bin` read: [`MAX_BYTES`] (4 GiB), the bound its decoder keeps.
const SHOW_FILE_LIMIT: swarmshow_files::InputLimit =
    swarmshow_files::InputLimit::new(MAX_BYTES, "a show.bin");

/// `show.bin`'s file ([`ShowFlight::to_bytes`], written whole). A trait, because
/// [`ShowFlight`] lives in the pure core, which reads and writes no file.
pub trait ShowFile: Sized {
    /// Write `show.bin` (versioned bincode) through a temporary name.
    fn save(&self, path: &Path) -> Result<(), ShowError>;
    /// Read `show.bin`, refusing another format, a file over 4 GiB and a decoded show
    /// whose tracks are not well formed.
    fn load(path: &Path) -> Result<Self, ShowError>;
}

impl ShowFile for ShowFlight {
    fn save(&self, path: &Path) -> Result<(), ShowError> {
        let fail = |reason: String| ShowError::Write {
            path: path.display().to_string(),
            reason,
        };
        let bytes = self.to_bytes().map_err(fail)?;
        crate::files::write_atomic(path, &bytes)
            .map_err(|(at, e)| fail(format!("{}: {e}", at.display())))
    }

    fn load(path: &Path) -> Result<Self, ShowError> {
        let shown = path.display().to_string();
        let bad = |message: String| ShowError::Unsupported {
            path: shown.clone(),
            message,
        };
        let bytes =
            swarmshow_files::read_input(path, SHOW_FILE_LIMIT).map_err(|e| bad(e.reason()))?;
        ShowFlight::from_bytes(&bytes).map_err(bad)
    }
}

/// The files a scenario reads: itself and, for a show scenario, the show it names (a
/// storyboard with its CSV parts, or a zip). A scenario that cannot be read names only
/// itself (loading it will fail with the reason).
pub fn scenario_inputs(path: &Path) -> Vec<std::path::PathBuf> {
    let mut files = vec![path.to_path_buf()];
    let show = crate::config::read_scenario_text(path)
        .ok()
        .and_then(|text| toml::from_str::<toml::Table>(&text).ok())
        .and_then(|t| t.get("show")?.get("file")?.as_str().map(String::from));
    if let Some(file) = show {
        let base = path.parent().unwrap_or(Path::new("."));
        let show_path = swarmshow_core::show::storyboard::Storyboard::resolve(base, &file);
        if show_path.extension().is_some_and(|e| e == "toml") {
            files.extend(crate::show::files::storyboard_inputs(&show_path));
        } else {
            files.push(show_path);
        }
    }
    files
}

/// Read a scenario file; when it flies a show (`[show]` without `drones`), load the
/// show it names (relative to the scenario file), fill the drones, graph, airspace and
/// duration from it, and return the show too (a storyboard is compiled on `workers`). A
/// scenario already resolved (as written into a run directory) is read as it is.
pub fn load_scenario(
    path: &Path,
    workers: Workers<'_>,
) -> Result<(ValidScenario, Option<std::sync::Arc<ShowFlight>>), ShowError> {
    let shown = path.display().to_string();
    let text = crate::config::read_scenario_text(path)?;
    let value: toml::Table = match toml::from_str(&text) {
        Ok(v) => v,
        // Let the scenario parser report the syntax error with its line.
        Err(_) => return Ok((Scenario::from_toml(&text, &shown)?, None)),
    };
    let Some(show_table) = value.get("show") else {
        return Ok((Scenario::from_toml(&text, &shown)?, None));
    };
    if value.contains_key("drones") || value.contains_key("graph") {
        return Ok((Scenario::from_toml(&text, &shown)?, None));
    }
    let cfg: crate::config::ShowConfig =
        show_table
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| ConfigError::Parse {
                path: shown.clone(),
                message: format!("show: {e}"),
            })?;
    let invalid = |e: swarmshow_core::validation::Invalid| ConfigError::Invalid {
        path: shown.clone(),
        field: e.field,
        message: e.message,
    };
    // Every number of `[show]` that sizes work is bounded before the show is loaded,
    // laid out with its spares or sampled over its duration.
    cfg.validate().map_err(invalid)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let show_path = swarmshow_core::show::storyboard::Storyboard::resolve(base, &cfg.file);
    let loaded = load_show(&show_path, workers, &mut |_, _| {})?;
    cfg.validate_spares(loaded.show.drones.len())
        .map_err(invalid)?;
    cfg.validate_duration(loaded.show.duration_s)
        .map_err(invalid)?;
    let flight = ShowFlight::from_show(&loaded.show).with_spares(cfg.spares);
    let mut scenario = resolve(value, &cfg, &loaded.show, &flight, &shown)?.into_inner();
    let flight = std::sync::Arc::new(flight);
    scenario.show_flight = Some(flight.clone());
    let scenario = scenario.validated().map_err(|e| ConfigError::Invalid {
        path: shown.clone(),
        field: e.field,
        message: e.message,
    })?;
    Ok((scenario, Some(flight)))
}

/// Fill a show scenario's drones, graph, airspace, leader and duration.
fn resolve(
    mut value: toml::Table,
    cfg: &crate::config::ShowConfig,
    show: &Show,
    flight: &ShowFlight,
    origin: &str,
) -> Result<ValidScenario, ShowError> {
    use toml::Value;
    let n = flight.len();
    let arr = |v: Vec3| Value::Array(vec![v.x.into(), v.y.into(), v.z.into()]);
    let drones: Vec<Value> = flight
        .homes
        .iter()
        .map(|home| {
            let mut t = toml::Table::new();
            t.insert("offset".into(), arr(Vec3::zeros()));
            t.insert("start".into(), arr(*home));
            Value::Table(t)
        })
        .collect();
    value.insert("drones".into(), Value::Array(drones));
    let edges: Vec<Value> = k_nearest_edges(&flight.first_formation(), cfg.k_nearest)
        .into_iter()
        .map(|(a, b)| {
            let mut t = toml::Table::new();
            t.insert("a".into(), Value::Integer(a as i64));
            t.insert("b".into(), Value::Integer(b as i64));
            Value::Table(t)
        })
        .collect();
    let mut graph = toml::Table::new();
    graph.insert("edges".into(), Value::Array(edges));
    graph.insert(
        "pinning".into(),
        Value::Array(vec![Value::Float(cfg.pinning); n]),
    );
    value.insert("graph".into(), Value::Table(graph));
    // The box every drone's designed trajectory stays in, with a margin.
    let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
    let steps = (show.duration_s.ceil() as usize).max(1);
    for track in &flight.tracks {
        for k in 0..=steps {
            let p = track.eval(show.duration_s * k as f64 / steps as f64).p;
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
    }
    if !value.contains_key("airspace") {
        let (min, max) = match &show.airspace {
            Some(a) => (Vec3::from(a.min).inf(&lo), Vec3::from(a.max).sup(&hi)),
            None => (lo - Vec3::new(20.0, 20.0, 0.0), hi + Vec3::repeat(20.0)),
        };
        let mut a = toml::Table::new();
        a.insert("min".into(), arr(Vec3::new(min.x, min.y, min.z.min(0.0))));
        a.insert("max".into(), arr(max));
        value.insert("airspace".into(), Value::Table(a));
    }
    if !value.contains_key("obstacles") && !show.obstacles.is_empty() {
        let obstacles = Value::try_from(&show.obstacles).map_err(|e| ShowError::Unsupported {
            path: origin.to_string(),
            message: format!("obstacles: {e}"),
        })?;
        value.insert("obstacles".into(), obstacles);
    }
    // A stationary virtual leader at the show's origin (module docs).
    let centre = (lo + hi) * 0.5;
    let leader = value
        .entry("leader")
        .or_insert_with(|| Value::Table(toml::Table::new()));
    if let Value::Table(t) = leader {
        t.insert(
            "waypoints".into(),
            Value::Array(vec![
                arr(Vec3::new(centre.x, centre.y, hi.z + 1.0)),
                arr(Vec3::new(centre.x, centre.y, hi.z + 1.5)),
            ]),
        );
    }
    let sim = value
        .entry("simulation")
        .or_insert_with(|| Value::Table(toml::Table::new()));
    if let Value::Table(t) = sim
        && !t.contains_key("duration_s")
    {
        t.insert(
            "duration_s".into(),
            Value::Float(show.duration_s + cfg.hold_after_s),
        );
    }
    let text = toml::to_string(&value).map_err(|e| ShowError::Unsupported {
        path: origin.to_string(),
        message: format!("cannot resolve the show scenario: {e}"),
    })?;
    Ok(Scenario::from_toml(&text, origin)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every drone gets at least k neighbours, the nearest ones, each edge once.
    #[test]
    fn k_nearest_edges_join_the_nearest() {
        let points: Vec<Vec3> = (0..30)
            .map(|i| Vec3::new((i % 6) as f64 * 3.0, (i / 6) as f64 * 4.0, 10.0))
            .collect();
        let edges = k_nearest_edges(&points, 4);
        let mut degree = vec![0usize; points.len()];
        for &(a, b) in &edges {
            assert!(a < b);
            degree[a] += 1;
            degree[b] += 1;
        }
        assert!(degree.iter().all(|&d| d >= 4), "{degree:?}");
        // Drone 0's nearest: 1 (3 m), 6 (4 m), 7 (5 m), 2 (6 m).
        for j in [1, 6, 7, 2] {
            assert!(edges.contains(&(0, j)), "0–{j} missing");
        }
        let mut sorted = edges.clone();
        sorted.dedup();
        assert_eq!(sorted, edges);
    }
}
