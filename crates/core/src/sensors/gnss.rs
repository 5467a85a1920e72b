//! GNSS receiver model (docs/sensors.md §1): RTK fixed / RTK float / 3D fix, correlated
//! errors, correction outages and latency.
//!
//! At epoch k (time of validity `t_k = k / rate_hz`, world frame, z up) a receiver in
//! mode m reports
//!
//! ```text
//! p̃_k = p(t_k) + c_k^m + d_k^m + n_k^m      n_k^m ~ N(0, diag(σw_h², σw_h², σw_v²))
//! ṽ_k = v(t_k) + u_k^m                      u_k^m ~ N(0, σ_vel² I)
//! ```
//!
//! where `c^m` is the error common to the whole field ([`GnssCommon`]: atmosphere, the
//! base station), `d^m` the receiver's own ([`GnssReceiver`]: multipath, receiver
//! noise), each a first-order Gauss–Markov process per axis with σ_h on x, y and σ_v on
//! z, stepped exactly (eq. GM, [`super::gauss_markov_gains`]):
//!
//! ```text
//! x_{k+1} = φ x_k + σ √(1 − φ²) w_k,   φ = e^{−Δt/τ},   x_0 = σ w_0   (stationary)
//! ```
//!
//! Every mode's processes run all the time, so a mode change jumps the error to that
//! mode's current value, as a real receiver's position jumps when it loses its fix.
//! The mode follows the correction link through [`RtkOutage`]; the fix of epoch k is
//! delivered `latency_s` after `t_k` ([`GnssConfig::delivery_time_s`]).
//!
//! Randomness: the common part draws from `(seed, GnssCommon, 0, k)`, a receiver's
//! part from `(seed, GnssDrone, drone, k)` and its white noise from
//! `(seed, GnssNoise, drone, k)`, so no stepping order changes a bit.

use serde::{Deserialize, Serialize};

use super::{Result, gauss_markov_gains, gauss_markov_step, within};
use crate::Vec3;
use crate::rng::{KeyedRng, Purpose};

/// CEP / σ for a circular 2-D Gaussian with σ per axis: the median radius is
/// σ √(2 ln 2) ≈ 1.1774 σ, so σ = CEP / 1.1774.
pub const CEP_PER_SIGMA: f64 = 1.177_410_022_515_474_7;

/// R50 / σ for a 1-D Gaussian (the median of |z|, the vertical "50 %" figure of u-blox
/// data sheets): R50 ≈ 0.6745 σ.
pub const R50_PER_SIGMA: f64 = 0.674_489_750_196_081_7;

/// Baseline to the base station assumed by the RTK fixed defaults, km (1): a show's
/// base stands at the field, so the "1 ppm" term adds 1 mm.
pub const DEFAULT_BASELINE_KM: f64 = 1.0;

/// Shares of each mode's total position variance in the defaults: common, per drone,
/// white. Chosen (no published split was found): half moves the whole show together,
/// 40 % eats separation, 10 % is fix-to-fix noise.
pub const DEFAULT_VARIANCE_SHARES: [f64; 3] = [0.5, 0.4, 0.1];

/// A receiver's positioning mode (NMEA GGA quality 4, 5 and 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum GnssMode {
    /// RTK with integer ambiguities fixed: centimetres; what shows fly on.
    RtkFixed = 0,
    /// RTK with float ambiguities: centimetres to a metre and a half.
    RtkFloat = 1,
    /// Standalone 3D fix without corrections: metres.
    Fix = 2,
}

impl GnssMode {
    /// The three modes, in index order.
    pub const ALL: [GnssMode; 3] = [GnssMode::RtkFixed, GnssMode::RtkFloat, GnssMode::Fix];

    /// Index 0, 1, 2 of this mode in per-mode arrays.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The snake_case name used in configuration files.
    pub fn name(self) -> &'static str {
        match self {
            GnssMode::RtkFixed => "rtk_fixed",
            GnssMode::RtkFloat => "rtk_float",
            GnssMode::Fix => "fix",
        }
    }
}

/// Error statistics of one mode. σ_h applies to each horizontal axis (x, y), σ_v to z.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GnssModeErrors {
    /// Field-common Gauss–Markov σ per horizontal axis, m (RTK fixed 0.0066).
    pub sigma_common_h_m: f64,
    /// Field-common Gauss–Markov σ, vertical, m (RTK fixed 0.0115).
    pub sigma_common_v_m: f64,
    /// Per-drone Gauss–Markov σ per horizontal axis, m (RTK fixed 0.0059).
    pub sigma_drone_h_m: f64,
    /// Per-drone Gauss–Markov σ, vertical, m (RTK fixed 0.0103).
    pub sigma_drone_v_m: f64,
    /// Correlation time τ of the common part, s (300).
    pub tau_common_s: f64,
    /// Correlation time τ of the per-drone part, s (60).
    pub tau_drone_s: f64,
    /// White position noise σ per horizontal axis, per fix, m (RTK fixed 0.0030).
    pub sigma_white_h_m: f64,
    /// White position noise σ, vertical, per fix, m (RTK fixed 0.0052).
    pub sigma_white_v_m: f64,
    /// White velocity noise σ per axis, per fix, m/s (0.05).
    pub sigma_velocity_mps: f64,
}

impl GnssModeErrors {
    /// Errors whose total σ per horizontal axis is `sigma_h_m` and vertical `sigma_v_m`,
    /// split by [`DEFAULT_VARIANCE_SHARES`], with the default correlation times
    /// (τ_common 300 s, chosen; τ_drone 60 s, PX4's simulated GPS) and velocity σ.
    pub fn from_totals(sigma_h_m: f64, sigma_v_m: f64, sigma_velocity_mps: f64) -> Self {
        let [common, drone, white] = DEFAULT_VARIANCE_SHARES.map(f64::sqrt);
        Self {
            sigma_common_h_m: sigma_h_m * common,
            sigma_common_v_m: sigma_v_m * common,
            sigma_drone_h_m: sigma_h_m * drone,
            sigma_drone_v_m: sigma_v_m * drone,
            tau_common_s: 300.0,
            tau_drone_s: 60.0,
            sigma_white_h_m: sigma_h_m * white,
            sigma_white_v_m: sigma_v_m * white,
            sigma_velocity_mps,
        }
    }

    /// RTK fixed: u-blox ZED-F9P data sheet, horizontal 0.01 m + 1 ppm CEP, vertical
    /// 0.01 m + 1 ppm R50, at [`DEFAULT_BASELINE_KM`]: σ_h = 0.011 / 1.1774 = 9.3 mm,
    /// σ_v = 0.011 / 0.6745 = 16.3 mm (1.75 × σ_h, inside the usual 1.5–2×); velocity
    /// 0.05 m/s (data sheet velocity accuracy, taken as σ per axis).
    pub fn rtk_fixed_default() -> Self {
        let cm = 0.01 + 1e-6 * DEFAULT_BASELINE_KM * 1000.0;
        Self::from_totals(cm / CEP_PER_SIGMA, cm / R50_PER_SIGMA, 0.05)
    }

    /// RTK float: Verge Aero's RTK page gives "1.5 m to ~3 cm"; chosen 0.2 m CEP
    /// horizontal (about the geometric middle, √(0.03 · 1.5) = 0.21), vertical 2 × σ_h.
    pub fn rtk_float_default() -> Self {
        let sigma_h = 0.2 / CEP_PER_SIGMA;
        Self::from_totals(sigma_h, 2.0 * sigma_h, 0.05)
    }

    /// 3D fix: ZED-F9P data sheet PVT 1.5 m CEP horizontal, 2.0 m R50 vertical:
    /// σ_h = 1.27 m, σ_v = 2.97 m.
    pub fn fix_default() -> Self {
        Self::from_totals(1.5 / CEP_PER_SIGMA, 2.0 / R50_PER_SIGMA, 0.05)
    }

    /// Stationary σ of the common part per axis (x, y, z).
    pub fn sigma_common(&self) -> Vec3 {
        Vec3::new(
            self.sigma_common_h_m,
            self.sigma_common_h_m,
            self.sigma_common_v_m,
        )
    }

    /// Stationary σ of the per-drone part per axis (x, y, z).
    pub fn sigma_drone(&self) -> Vec3 {
        Vec3::new(
            self.sigma_drone_h_m,
            self.sigma_drone_h_m,
            self.sigma_drone_v_m,
        )
    }

    /// σ of the white position noise per axis (x, y, z).
    pub fn sigma_white(&self) -> Vec3 {
        Vec3::new(
            self.sigma_white_h_m,
            self.sigma_white_h_m,
            self.sigma_white_v_m,
        )
    }

    fn validate(&self, prefix: &str) -> Result<()> {
        let f = |name: &str| format!("{prefix}.{name}");
        for (name, value) in [
            ("sigma_common_h_m", self.sigma_common_h_m),
            ("sigma_common_v_m", self.sigma_common_v_m),
            ("sigma_drone_h_m", self.sigma_drone_h_m),
            ("sigma_drone_v_m", self.sigma_drone_v_m),
            ("sigma_white_h_m", self.sigma_white_h_m),
            ("sigma_white_v_m", self.sigma_white_v_m),
        ] {
            within(&f(name), value, 0.0, MAX_SIGMA_M, "m")?;
        }
        within(
            &f("tau_common_s"),
            self.tau_common_s,
            MIN_TAU_S,
            MAX_TAU_S,
            "s",
        )?;
        within(
            &f("tau_drone_s"),
            self.tau_drone_s,
            MIN_TAU_S,
            MAX_TAU_S,
            "s",
        )?;
        within(
            &f("sigma_velocity_mps"),
            self.sigma_velocity_mps,
            0.0,
            MAX_SIGMA_VELOCITY_MPS,
            "m/s",
        )
    }
}

/// The correction-outage timeline of [`RtkOutage`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RtkOutageConfig {
    /// Seconds after the last correction until RTK fixed degrades to float, s (15).
    /// u-blox publishes no such figure for the F9P; NavCom's Sapphire stops fixed-
    /// ambiguity RTK at a correction age of 15 s (its RTKTIMEOUT default).
    pub fixed_to_float_s: f64,
    /// Seconds after the last correction until the receiver falls back to a plain fix,
    /// s (60): u-blox F9 CFG-NAVSPG-CONSTR_DGNSSTO, default 60 s (range 1–255 s).
    pub float_to_fix_s: f64,
    /// Seconds after corrections return until the receiver is fixed again, s (10):
    /// ZED-F9P data sheet RTK convergence time < 10 s.
    pub refix_s: f64,
}

impl Default for RtkOutageConfig {
    fn default() -> Self {
        Self {
            fixed_to_float_s: 15.0,
            float_to_fix_s: 60.0,
            refix_s: 10.0,
        }
    }
}

impl RtkOutageConfig {
    fn validate(&self) -> Result<()> {
        within(
            "gnss.outage.fixed_to_float_s",
            self.fixed_to_float_s,
            0.0,
            MAX_OUTAGE_S,
            "s",
        )?;
        // Float→fix is counted from the same instant, so it cannot come first.
        within(
            "gnss.outage.float_to_fix_s",
            self.float_to_fix_s,
            self.fixed_to_float_s.max(0.0),
            MAX_OUTAGE_S,
            "s (not before gnss.outage.fixed_to_float_s)",
        )?;
        within("gnss.outage.refix_s", self.refix_s, 0.0, MAX_OUTAGE_S, "s")
    }
}

/// Largest accepted position σ, m.
pub const MAX_SIGMA_M: f64 = 100.0;
/// Largest accepted velocity σ, m/s.
pub const MAX_SIGMA_VELOCITY_MPS: f64 = 10.0;
/// Shortest accepted correlation time, s.
pub const MIN_TAU_S: f64 = 0.01;
/// Longest accepted correlation time, s (a day).
pub const MAX_TAU_S: f64 = 86_400.0;
/// Longest accepted outage-timeline entry, s (an hour).
pub const MAX_OUTAGE_S: f64 = 3600.0;

/// GNSS receiver configuration: rate, latency, the three modes' errors, the outage
/// timeline. Missing fields and tables take the defaults; a mode's table, when given,
/// gives all its fields (the modes' defaults differ); unknown fields are refused.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GnssConfig {
    /// Navigation rate, Hz (10). The ZED-F9P outputs RTK at 7 Hz with four
    /// constellations and up to 20 Hz with fewer (data sheet); shows use 5–10 Hz.
    pub rate_hz: f64,
    /// Delay from a fix's time of validity to its delivery, s (0.12): PX4's simulated
    /// GPS (PX4-SITL_gazebo-classic `gazebo_gps_plugin`, `gps_delay_ = 0.12`).
    pub latency_s: f64,
    /// Errors in RTK fixed mode.
    pub rtk_fixed: GnssModeErrors,
    /// Errors in RTK float mode.
    pub rtk_float: GnssModeErrors,
    /// Errors in plain 3D fix mode.
    pub fix: GnssModeErrors,
    /// The correction-outage timeline.
    pub outage: RtkOutageConfig,
}

impl Default for GnssConfig {
    fn default() -> Self {
        Self {
            rate_hz: 10.0,
            latency_s: 0.12,
            rtk_fixed: GnssModeErrors::rtk_fixed_default(),
            rtk_float: GnssModeErrors::rtk_float_default(),
            fix: GnssModeErrors::fix_default(),
            outage: RtkOutageConfig::default(),
        }
    }
}

impl GnssConfig {
    /// Checks every field: rate 0.1–100 Hz, latency 0–2 s, σ ≥ 0 and bounded, τ from
    /// [`MIN_TAU_S`] to [`MAX_TAU_S`], the outage timeline in order. Field names in
    /// errors are dotted from `gnss`, e.g. `gnss.rtk_float.tau_drone_s`.
    pub fn validate(&self) -> Result<()> {
        within("gnss.rate_hz", self.rate_hz, 0.1, 100.0, "Hz")?;
        within("gnss.latency_s", self.latency_s, 0.0, 2.0, "s")?;
        for mode in GnssMode::ALL {
            self.errors(mode)
                .validate(&format!("gnss.{}", mode.name()))?;
        }
        self.outage.validate()
    }

    /// The error statistics of `mode`.
    pub fn errors(&self, mode: GnssMode) -> &GnssModeErrors {
        match mode {
            GnssMode::RtkFixed => &self.rtk_fixed,
            GnssMode::RtkFloat => &self.rtk_float,
            GnssMode::Fix => &self.fix,
        }
    }

    /// The epoch period Δt = 1 / rate_hz, s.
    pub fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// Time of validity of epoch `epoch`, s: `epoch / rate_hz` (not accumulated, so it
    /// does not drift).
    pub fn epoch_time_s(&self, epoch: u64) -> f64 {
        epoch as f64 / self.rate_hz
    }

    /// When `fix` reaches the flight controller: its time of validity plus `latency_s`.
    pub fn delivery_time_s(&self, fix: &GnssFix) -> f64 {
        fix.t_valid_s + self.latency_s
    }
}

/// One GNSS solution: what the receiver says about the truth at `t_valid_s`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[repr(C)]
pub struct GnssFix {
    /// Time of validity t_k of the solution, s of simulation time. It is delivered
    /// [`GnssConfig::latency_s`] later ([`GnssConfig::delivery_time_s`]).
    pub t_valid_s: f64,
    /// Measured position, m, world frame, z up.
    pub position: Vec3,
    /// Measured velocity, m/s, world frame.
    pub velocity: Vec3,
    /// The mode the solution was computed in.
    pub mode: GnssMode,
}

/// Per-mode, per-axis Gauss–Markov gains (φ, q).
type ModeGains = [[(f64, f64); 3]; 3];

fn mode_gains(
    sigma: impl Fn(&GnssModeErrors) -> Vec3,
    tau: impl Fn(&GnssModeErrors) -> f64,
    config: &GnssConfig,
) -> ModeGains {
    GnssMode::ALL.map(|mode| {
        let e = config.errors(mode);
        let s = sigma(e);
        let dt = config.period_s();
        [0, 1, 2].map(|axis| gauss_markov_gains(s[axis], tau(e), dt))
    })
}

/// Nine standard normals of one key, as three per mode.
fn nine_normals(seed: u64, purpose: Purpose, drone: u32, epoch: u64) -> [[f64; 3]; 3] {
    let mut rng = KeyedRng::new(seed, purpose, drone, epoch);
    let mut out = [[0.0; 3]; 3];
    for mode in &mut out {
        for w in mode.iter_mut() {
            *w = rng.normal();
        }
    }
    out
}

/// Stationary start x_0 = σ ∘ w_0, per mode.
fn stationary(
    config: &GnssConfig,
    sigma: impl Fn(&GnssModeErrors) -> Vec3,
    w: [[f64; 3]; 3],
) -> [Vec3; 3] {
    GnssMode::ALL.map(|mode| sigma(config.errors(mode)).component_mul(&Vec3::from(w[mode.index()])))
}

/// The field-common GNSS error: one per show, stepped once per epoch before the
/// receivers read it. Holds one Gauss–Markov vector per mode.
#[derive(Debug, Clone, PartialEq)]
pub struct GnssCommon {
    seed: u64,
    epoch: u64,
    gains: ModeGains,
    error_m: [Vec3; 3],
}

impl GnssCommon {
    /// The common error at epoch 0, drawn from its stationary distribution. `config`
    /// must have passed [`GnssConfig::validate`].
    pub fn new(config: &GnssConfig, seed: u64) -> Self {
        let w = nine_normals(seed, Purpose::GnssCommon, 0, 0);
        Self {
            seed,
            epoch: 0,
            gains: mode_gains(GnssModeErrors::sigma_common, |e| e.tau_common_s, config),
            error_m: stationary(config, GnssModeErrors::sigma_common, w),
        }
    }

    /// Advance to the next epoch with the draws keyed by that epoch.
    pub fn step(&mut self) {
        self.epoch += 1;
        let w = nine_normals(self.seed, Purpose::GnssCommon, 0, self.epoch);
        for mode in GnssMode::ALL {
            let m = mode.index();
            gauss_markov_step(&mut self.error_m[m], &self.gains[m], w[m]);
        }
    }

    /// The epoch the common error currently describes.
    pub fn epoch(&self) -> u64 {
        self.epoch
    }

    /// The common error c^m of `mode` at this epoch, m, world frame.
    pub fn error_m(&self, mode: GnssMode) -> Vec3 {
        self.error_m[mode.index()]
    }
}

/// The RTK mode as the correction link comes and goes (docs/sensors.md §1.3).
///
/// Corrections missing since epoch k₀: fixed holds until `fixed_to_float_s` after k₀,
/// then float until `float_to_fix_s` after k₀, then fix. Corrections present: a fixed
/// receiver stays fixed (a gap shorter than `fixed_to_float_s` is bridged); a fix
/// becomes float at once; float becomes fixed `refix_s` after the corrections returned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RtkOutage {
    config: RtkOutageConfig,
    rate_hz: f64,
    mode: GnssMode,
    /// The best mode the receiver reaches with corrections (a float-only receiver, or
    /// one with no base station at all).
    best: GnssMode,
    lost_since: Option<u64>,
    back_since: Option<u64>,
}

impl RtkOutage {
    /// A link in `mode`, corrections assumed present before the first epoch.
    pub fn new(config: &GnssConfig, mode: GnssMode) -> Self {
        Self {
            config: config.outage,
            rate_hz: config.rate_hz,
            mode,
            best: GnssMode::RtkFixed,
            lost_since: None,
            back_since: None,
        }
    }

    /// The same link for a receiver that never does better than `best` (RTK float
    /// for one that cannot resolve its ambiguities, fix without a base station).
    pub fn capped(mut self, best: GnssMode) -> Self {
        self.best = best;
        self.mode = self.mode.max(best);
        self
    }

    /// The mode at `epoch`, given whether corrections are available at this epoch.
    pub fn step(&mut self, epoch: u64, corrections: bool) -> GnssMode {
        // Ages in whole epochs, so a 15 s threshold at 10 Hz is exactly 150 epochs;
        // the epsilon absorbs the rounding of k / rate.
        let age_s = |since: u64| epoch.saturating_sub(since) as f64 / self.rate_hz + 1e-9;
        if corrections {
            self.lost_since = None;
            if self.mode == GnssMode::RtkFixed {
                self.back_since = None;
            } else {
                let since = *self.back_since.get_or_insert(epoch);
                self.mode = if age_s(since) >= self.config.refix_s {
                    self.back_since = None;
                    GnssMode::RtkFixed
                } else {
                    GnssMode::RtkFloat
                };
            }
        } else {
            self.back_since = None;
            let since = *self.lost_since.get_or_insert(epoch);
            let age = age_s(since);
            if age >= self.config.float_to_fix_s {
                self.mode = GnssMode::Fix;
            } else if age >= self.config.fixed_to_float_s && self.mode == GnssMode::RtkFixed {
                self.mode = GnssMode::RtkFloat;
            }
        }
        self.mode = self.mode.max(self.best);
        self.mode
    }

    /// The current mode.
    pub fn mode(&self) -> GnssMode {
        self.mode
    }
}

/// One drone's GNSS receiver: its own Gauss–Markov errors (one vector per mode), its
/// white noise, its mode and outage state machine.
#[derive(Debug, Clone, PartialEq)]
pub struct GnssReceiver {
    seed: u64,
    drone: u32,
    next_epoch: u64,
    rate_hz: f64,
    gains: ModeGains,
    sigma_white: [Vec3; 3],
    sigma_velocity_mps: [f64; 3],
    error_m: [Vec3; 3],
    outage: RtkOutage,
}

impl GnssReceiver {
    /// Receiver of `drone`, starting in `mode` at epoch 0 with its errors drawn from
    /// their stationary distribution. `config` must have passed [`GnssConfig::validate`].
    pub fn new(config: &GnssConfig, seed: u64, drone: u32, mode: GnssMode) -> Self {
        let w = nine_normals(seed, Purpose::GnssDrone, drone, 0);
        Self {
            seed,
            drone,
            next_epoch: 0,
            rate_hz: config.rate_hz,
            gains: mode_gains(GnssModeErrors::sigma_drone, |e| e.tau_drone_s, config),
            sigma_white: GnssMode::ALL.map(|m| config.errors(m).sigma_white()),
            sigma_velocity_mps: GnssMode::ALL.map(|m| config.errors(m).sigma_velocity_mps),
            error_m: stationary(config, GnssModeErrors::sigma_drone, w),
            outage: RtkOutage::new(config, mode),
        }
    }

    /// The same receiver, never better than `best` ([`RtkOutage::capped`]).
    pub fn capped(mut self, best: GnssMode) -> Self {
        self.outage = self.outage.capped(best);
        self
    }

    /// The fix of the epoch `common` is at. `corrections`: whether RTK corrections
    /// are available at this epoch; `position_m`, `velocity_mps`: the truth at the
    /// epoch's time of validity, world frame.
    ///
    /// Epochs must be stepped in order, one call per epoch, with `common` stepped to
    /// the same epoch first (`debug_assert`ed).
    pub fn step(
        &mut self,
        common: &GnssCommon,
        corrections: bool,
        position_m: Vec3,
        velocity_mps: Vec3,
    ) -> GnssFix {
        let epoch = common.epoch();
        debug_assert_eq!(
            epoch, self.next_epoch,
            "GNSS receiver {} out of step",
            self.drone
        );
        // Epoch 0's draws made the stationary start; later epochs' draws step it.
        if epoch > 0 {
            let w = nine_normals(self.seed, Purpose::GnssDrone, self.drone, epoch);
            for mode in GnssMode::ALL {
                let m = mode.index();
                gauss_markov_step(&mut self.error_m[m], &self.gains[m], w[m]);
            }
        }
        self.next_epoch = epoch + 1;
        let mode = self.outage.step(epoch, corrections);
        let m = mode.index();
        let mut rng = KeyedRng::new(self.seed, Purpose::GnssNoise, self.drone, epoch);
        let white = Vec3::new(rng.normal(), rng.normal(), rng.normal());
        let vel = Vec3::new(rng.normal(), rng.normal(), rng.normal());
        GnssFix {
            t_valid_s: epoch as f64 / self.rate_hz,
            position: position_m
                + common.error_m(mode)
                + self.error_m[m]
                + self.sigma_white[m].component_mul(&white),
            velocity: velocity_mps + vel * self.sigma_velocity_mps[m],
            mode,
        }
    }

    /// The mode of the last fix (the initial mode before the first).
    pub fn mode(&self) -> GnssMode {
        self.outage.mode()
    }

    /// The receiver's own error d^m of `mode` at the last stepped epoch, m.
    pub fn drone_error_m(&self, mode: GnssMode) -> Vec3 {
        self.error_m[mode.index()]
    }

    /// The epoch the next call to [`GnssReceiver::step`] expects.
    pub fn next_epoch(&self) -> u64 {
        self.next_epoch
    }
}
