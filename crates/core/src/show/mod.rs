//! Drone light shows (docs/shows.md): a show is N drones, each with a designed
//! trajectory P_i^d(t) (position, velocity, acceleration at any t, continuous in
//! position and velocity) and a designed LED colour c_i(t).
//!
//! - [`storyboard`]: the TOML file a show is designed in (home grid, formations,
//!   transitions, travels, landing) and its validation;
//! - [`design`]: compiles a storyboard into a [`Show`];
//! - [`shapes`]: generated formations (grid, ring, sphere, cube lattice, line, text in
//!   a built-in dot font);
//! - [`assign`]: the drone → point matching minimising Σ d²;
//! - [`transition`]: shortest durations within the limits and staggered departures;
//! - [`track`]: the trajectory and colour of one drone;
//! - [`check`]: the safety check of any show, designed or flown;
//! - [`energy`]: what a show would take from each drone's battery;
//! - [`samples`]: a show as the samples a show file holds (the formats crate reads and
//!   writes them: Skybrush's zipped CSV and static-formation CSV);
//! - [`flight`]: the designed show as a run's drones carry it (`show.bin`'s bytes).
//!
//! Frames: the world frame is z up; a Skybrush show's NWU frame (x north, y west, z up,
//! origin at the show's home) maps to it as the identity, so x is north and y west in
//! every show swarmshow reads or writes.
//!
//! Everything here is computation without I/O: the files are the runtime's
//! (`swarmshow_runtime::show`).

pub mod assign;
pub mod check;
pub mod design;
pub mod energy;
pub mod flight;
pub mod samples;
pub mod shapes;
pub mod storyboard;
pub mod track;
pub mod transition;

use crate::Vec3;
use check::{Kinematics, Limits, ShowFrames};
use samples::SampledDrone;
use track::{ColourTrack, Rgb, SampledPath, Segment, Track};

/// One drone of a show.
#[derive(Debug, Clone, PartialEq)]
pub struct ShowDrone {
    /// Name (a Skybrush CSV's file name), e.g. `Drone 7`.
    pub name: String,
    /// Home position on the ground grid, m.
    pub home: Vec3,
    /// The designed trajectory P_i^d(t).
    pub track: Track,
    /// The designed LED colour c_i(t).
    pub colour: ColourTrack,
}

/// What a stretch of the show's timeline is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EntryKind {
    /// The climb from the home grid.
    Takeoff,
    /// A transition into a formation and its hold.
    Formation,
    /// A travel along a planned path and its hold.
    Travel,
    /// The return to the home grid and the descent.
    Landing,
}

/// One stretch of the timeline: moving from `t_start` to `t_arrive`, then holding
/// until `t_end`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Entry {
    /// Name of the formation or travel (`takeoff`, `landing` for those).
    pub name: String,
    /// What it is.
    pub kind: EntryKind,
    /// Start of the move, s.
    pub t_start_s: f64,
    /// Arrival (start of the hold), s.
    pub t_arrive_s: f64,
    /// End of the hold, s.
    pub t_end_s: f64,
}

/// A show: drones with designed trajectories and colours, and its timeline.
#[derive(Debug, Clone, PartialEq)]
pub struct Show {
    /// Name.
    pub name: String,
    /// The drones, in drone order.
    pub drones: Vec<ShowDrone>,
    /// The timeline (empty for an imported show).
    pub timeline: Vec<Entry>,
    /// The limits it was designed for (defaults for an imported show).
    pub limits: Limits,
    /// Obstacles of the storyboard.
    pub obstacles: Vec<crate::geometry::Cylinder>,
    /// Airspace of the storyboard.
    pub airspace: Option<crate::geometry::Airspace>,
    /// Duration, s: the end of the last drone's trajectory.
    pub duration_s: f64,
}

/// Default sample rate of a Skybrush export, frames per second.
pub const DEFAULT_FPS: f64 = 4.0;

/// Sample times of an export, whole ms: every 1/fps s from 0 to `end_s`, plus the end
/// when it is not on the grid.
pub fn sample_times_ms(end_s: f64, fps: f64) -> Vec<u64> {
    let end_ms = (end_s * 1000.0).round() as u64;
    let mut times: Vec<u64> = (0u64..)
        .map(|k| (k as f64 * 1000.0 / fps).round() as u64)
        .take_while(|&ms| ms <= end_ms)
        .collect();
    if times.last() != Some(&end_ms) {
        times.push(end_ms);
    }
    times
}

impl Show {
    /// A show from Skybrush samples: each drone's path is the C¹ Hermite curve through
    /// its samples, its colour fades linearly between them. Runs of identical samples
    /// are stored once (lossless: the curve and colour are unchanged at every t).
    pub fn from_samples(name: &str, drones: &[SampledDrone]) -> Option<Self> {
        let mut out = Vec::with_capacity(drones.len());
        let mut duration = 0.0f64;
        for d in drones {
            let n = d.times_ms.len();
            if n == 0 || d.positions.len() != n || d.colours.len() != n {
                return None;
            }
            let (mut times, mut points) = (Vec::new(), Vec::new());
            let mut colour = ColourTrack::default();
            for k in 0..n {
                let t = d.times_ms[k] as f64 / 1000.0;
                let p = Vec3::from(d.positions[k]);
                let same_p = |j: usize| Vec3::from(d.positions[j]) == p;
                let interior = k > 0 && k + 1 < n;
                if !(interior && same_p(k - 1) && same_p(k + 1)) {
                    times.push(t);
                    points.push(p);
                }
                let c = d.colours[k];
                if !(interior && d.colours[k - 1] == c && d.colours[k + 1] == c) {
                    colour.push(t, c);
                }
            }
            duration = duration.max(*times.last()?);
            let home = points[0];
            let path = SampledPath::new(times, points)?;
            out.push(ShowDrone {
                name: d.name.clone(),
                home,
                track: Track::from_segments(vec![Segment::Sampled(std::sync::Arc::new(path))])?,
                colour,
            });
        }
        Some(Self {
            name: name.to_string(),
            drones: out,
            timeline: Vec::new(),
            limits: Limits::default(),
            obstacles: Vec::new(),
            airspace: None,
            duration_s: duration,
        })
    }

    /// Sample every drone at `fps` (times rounded to whole milliseconds) from 0 to the
    /// end, plus the last instant when it is not on the grid: what a Skybrush export holds.
    ///
    /// Every drone's samples at once (about 35 bytes a sample: 1.7 GB for 10,000 drones
    /// over 20 minutes at 4 fps); a writer that takes one drone at a time samples with
    /// [`Self::sample_drone`] instead.
    pub fn to_samples(&self, fps: f64) -> Vec<SampledDrone> {
        let times = sample_times_ms(self.duration_s, fps);
        (0..self.drones.len())
            .map(|i| self.sample_drone(i, &times))
            .collect()
    }

    /// Drone i's samples at `times_ms` (ms from the show's start, e.g.
    /// [`sample_times_ms`]): one drone of [`Self::to_samples`].
    pub fn sample_drone(&self, i: usize, times_ms: &[u64]) -> SampledDrone {
        let d = &self.drones[i];
        SampledDrone {
            name: d.name.clone(),
            times_ms: times_ms.to_vec(),
            positions: times_ms
                .iter()
                .map(|&ms| {
                    let p = d.track.eval(ms as f64 / 1000.0).p;
                    [p.x, p.y, p.z]
                })
                .collect(),
            colours: times_ms
                .iter()
                .map(|&ms| d.colour.at(ms as f64 / 1000.0))
                .collect(),
        }
    }

    /// Drone i's LED colour at `t`.
    pub fn colour(&self, i: usize, t: f64) -> Rgb {
        self.drones[i].colour.at(t)
    }
}

impl ShowFrames for Show {
    fn drones(&self) -> usize {
        self.drones.len()
    }

    fn name(&self, i: usize) -> String {
        self.drones[i].name.clone()
    }

    fn duration_s(&self) -> f64 {
        self.duration_s
    }

    fn fill(&self, t: f64, out: &mut [Kinematics]) {
        for (d, k) in self.drones.iter().zip(out.iter_mut()) {
            *k = d.track.eval_checked(t);
        }
    }

    /// z = 0 (a Skybrush show's origin is on the ground), or the lowest home position
    /// when one is below it (a storyboard's `home.altitude_m`).
    fn ground_m(&self) -> Option<f64> {
        Some(self.drones.iter().map(|d| d.home.z).fold(0.0, f64::min))
    }

    /// Half of [`samples::POSITION_RESOLUTION_M`] when any drone flies imported samples.
    fn rounding_m(&self) -> f64 {
        if self.drones.iter().any(|d| d.track.is_sampled()) {
            0.5 * samples::POSITION_RESOLUTION_M
        } else {
            0.0
        }
    }
}
