//! `swarmshow compare`: the paper's Table 3 with measured columns (docs/design.md §3,
//! "Strategies", and its note on honest comparisons).
//!
//! One scenario is flown once per strategy — same plan, seed, wind and D(t) — each in
//! its own thread and run directory, and every row is filled from that flight:
//!
//! - **model fidelity**: the plant the strategy flies (point mass or Euler 6-DOF);
//! - **collisions**: the plant's every-tick R_s violations with obstacles and between
//!   drones, minimum drone separation and obstacle clearance (`summary.json`);
//! - **disturbance rejection**: RMS formation error |P̃| and attitude error |Θ̃| in the
//!   hold — from `settle_s` after the end of the leader's path on — where the swarm
//!   hovers in open air in steady state and only the wind and D(t) act (during the
//!   flight through the field, the repulsive field's detours would count as "error"
//!   against the strategies that avoid).
//!
//! The verdicts are computed from those numbers by [`VerdictRules`], the same rules for
//! every row:
//!
//! - *collision avoidance* — yes when the plant counted no entry into R_s at any tick;
//! - *disturbance rejection* — yes when (1) the plant models the attitude disturbance
//!   (the point-mass plant does not: a disturbance that is not simulated is not
//!   rejected), the scenario has one, and the hold lasts at least one period of its
//!   sinusoid (an RMS over less says little), (2) the attitude error left in the hold is at
//!   most `attitude_residual_max` of what the uncompensated loop would show: with the
//!   attitude law's static gain 1/(K1^Θ(1+K2^Θ)) from D to Θ̃, the residual
//!   ρ = RMS|K1^Θ(1+K2^Θ) Θ̃| / RMS|D| is ≈ 1 without an observer and falls as D̂ learns
//!   D, and (3) the hold RMS formation error is within `formation_tolerance_m`;
//!   *attitude only* when (1) and (2) hold but (3) does not: the observer removes the
//!   attitude disturbance, yet the formation still leaves its tolerance (the wind, the
//!   part of D(t) too fast for the observer);
//! - *suitability for a light show* — one step per full yes among {high-fidelity model,
//!   collision avoidance, disturbance rejection}: low, medium, high, very high (the
//!   scale of the paper's last column).

use std::fmt::Write as _;
use std::path::PathBuf;

use serde::Serialize;

use super::data::RunData;
use super::report::{AnalysisError, Result, analyze_data, attitude_error, num};
use swarmshow_core::control::strategy::Strategy;
use swarmshow_core::dynamics::Model;

/// The thresholds the verdicts apply, the same for every row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct VerdictRules {
    /// Largest hold RMS formation error that counts as holding the formation, m
    /// (0.1: a show drone that wanders more than a decimetre from its slot blurs the
    /// picture at a 2.5 m spacing).
    pub formation_tolerance_m: f64,
    /// Largest residual ρ = RMS|K1^Θ(1+K2^Θ) Θ̃| / RMS|D| in the hold that counts as
    /// rejecting the attitude disturbance (0.5: at least half of its effect removed).
    pub attitude_residual_max: f64,
}

impl Default for VerdictRules {
    fn default() -> Self {
        Self {
            formation_tolerance_m: 0.1,
            attitude_residual_max: 0.5,
        }
    }
}

/// A verdict with the numbers that earned it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// The verdict: every criterion met.
    pub yes: bool,
    /// As the table shows it: `yes`, `no`, or for disturbance rejection `attitude only`
    /// (the attitude disturbance is rejected but the formation is not held) and
    /// `untested` (the run cannot tell: no disturbance, or too short a hold).
    pub label: String,
    /// Why, in numbers.
    pub reason: String,
}

impl Verdict {
    fn new(yes: bool, reason: String) -> Self {
        Self {
            yes,
            label: if yes { "yes" } else { "no" }.to_string(),
            reason,
        }
    }
}

/// One measured row of Table 3.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// The strategy (config name).
    pub strategy: Strategy,
    /// The paper's row label.
    pub label: String,
    /// The plant flown: `high (Euler 6-DOF)` or `low (point mass)`.
    pub model_fidelity: String,
    /// Entries into R_s at any tick, obstacles and drones together.
    pub rs_violations: u64,
    /// Entries into an obstacle's R_s.
    pub rs_violations_obstacles: u64,
    /// Entries into R_s between two drones.
    pub rs_violations_drones: u64,
    /// Time with some pair inside R_s, s.
    pub rs_violation_time_s: f64,
    /// Minimum distance between two drones at any tick, m.
    pub min_separation_m: f64,
    /// Minimum obstacle clearance at any tick, m (null without obstacles).
    pub min_obstacle_clearance_m: Option<f64>,
    /// RMS formation error after the settling time, every tick, m.
    pub rms_formation_error_m: f64,
    /// RMS attitude error |Θ − Θ^d| after the settling time, rad (null for the point mass).
    pub rms_attitude_error_rad: Option<f64>,
    /// RMS formation error in the hold, m (null when the run has no hold).
    pub hold_rms_formation_error_m: Option<f64>,
    /// RMS attitude error in the hold, rad.
    pub hold_rms_attitude_error_rad: Option<f64>,
    /// Residual ρ of the attitude disturbance in the hold (see [`VerdictRules`]).
    pub hold_attitude_residual: Option<f64>,
    /// RMS |D − D̂| in the hold, rad/s² (strategies with the ESO).
    pub hold_rms_eso_error: Option<f64>,
    /// Collision avoidance verdict.
    pub collision_avoidance: Verdict,
    /// Disturbance rejection verdict.
    pub disturbance_rejection: Verdict,
    /// Suitability for a light show: low, medium, high or very high.
    pub suitability: String,
    /// Streaming state hash of the flight.
    pub hash: String,
    /// The flight's run directory.
    pub run_dir: PathBuf,
}

/// The measured Table 3.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Scenario name.
    pub scenario: String,
    /// Safety radius R_s, m.
    pub r_s: f64,
    /// Where the hold window starts (end of the leader's path + `settle_s`), s.
    pub hold_from_s: f64,
    /// Flight duration, s.
    pub duration_s: f64,
    /// The thresholds the verdicts applied.
    pub rules: VerdictRules,
    /// One row per strategy, in the order asked.
    pub rows: Vec<Row>,
}

/// The strategies of a `--strategies` list: config names separated by commas, e.g.
/// `proposed,backstepping_apf`; `all` (or an empty list) is every strategy in Table 3
/// order. An unknown name is refused with the names allowed.
pub fn parse_strategies(list: &str) -> Result<Vec<Strategy>> {
    let names: Vec<&str> = list
        .split(',')
        .map(str::trim)
        .filter(|n| !n.is_empty())
        .collect();
    if names.is_empty() || names == ["all"] {
        return Ok(Strategy::ALL.to_vec());
    }
    names
        .iter()
        .map(|n| {
            Strategy::ALL
                .into_iter()
                .find(|s| s.name() == *n)
                .ok_or_else(|| {
                    let allowed: Vec<&str> = Strategy::ALL.iter().map(|s| s.name()).collect();
                    AnalysisError::Invalid(format!(
                        "unknown strategy {n:?}: allowed are {} (or all)",
                        allowed.join(", ")
                    ))
                })
        })
        .collect()
}

/// Table 3 from the flights of one scenario with different strategies (each one's
/// [`RunData`], in row order), with verdicts by `rules`. Pure over the logs: flying the
/// rows is `launch::compare`.
pub fn comparison(
    scenario: &str,
    r_s: f64,
    flights: Vec<RunData>,
    rules: VerdictRules,
) -> Result<Comparison> {
    let mut rows = Vec::with_capacity(flights.len());
    let mut first: Option<(f64, f64)> = None;
    for data in &flights {
        first.get_or_insert((data.hold_start_s(), data.log.ticks as f64 * data.dt()));
        rows.push(row(data, &rules)?);
    }
    let (hold_from_s, duration_s) = first.unwrap_or_default();
    Ok(Comparison {
        scenario: scenario.to_string(),
        r_s,
        hold_from_s,
        duration_s,
        rules,
        rows,
    })
}

/// ρ = RMS|K1^Θ(1+K2^Θ) Θ̃| / RMS|D| over the hold frames of live drones.
fn hold_residual(data: &RunData) -> Option<f64> {
    let c = &data.scenario.control;
    let gain: [f64; 3] = std::array::from_fn(|a| c.k1_att[a] * (1.0 + c.k2_att[a]));
    let (mut equiv, mut dist, mut n) = (0.0, 0.0, 0u64);
    for k in (0..data.frames().len()).filter(|&k| data.is_hold(k)) {
        for i in data.live(k) {
            let e = attitude_error(data, k, i);
            let d = data.frames()[k].disturbance[i];
            for a in 0..3 {
                equiv += (gain[a] * e[a]).powi(2);
                dist += d[a] * d[a];
            }
            n += 1;
        }
    }
    (n > 0 && dist > 0.0).then(|| (equiv / dist).sqrt())
}

fn row(data: &RunData, rules: &VerdictRules) -> Result<Row> {
    let strategy = data.scenario.control.strategy;
    let every = data
        .every_tick
        .as_ref()
        .ok_or_else(|| AnalysisError::Format {
            path: data.source.join("summary.json").display().to_string(),
            message: "missing: the flight did not finish".into(),
        })?;
    let a = analyze_data(data);
    let six_dof = strategy.model() == Model::EulerSixDof;
    let hold_formation = a.formation.overall_m.hold.rms;
    let hold_attitude = a.attitude.as_ref().and_then(|s| s.overall_rad.hold.rms);
    let residual = if six_dof { hold_residual(data) } else { None };
    let hold_eso = a.eso.as_ref().and_then(|e| {
        let sq: Option<f64> = e
            .error
            .iter()
            .map(|w| w.hold.rms.map(|r| r * r))
            .sum::<Option<f64>>();
        sq.map(f64::sqrt)
    });

    let obstacles = every.obstacle_violations();
    let drones = every.drone_violations();
    let collision_avoidance = Verdict::new(
        every.rs_violations == 0,
        format!(
            "{} entries into R_s = {} m ({obstacles} obstacle, {drones} drone)",
            every.rs_violations, data.scenario.apf.r_s
        ),
    );
    let disturbance_rejection = rejection(data, rules, hold_formation, residual);
    let fidelity = if six_dof {
        "high (Euler 6-DOF)"
    } else {
        "low (point mass)"
    };
    let score = usize::from(six_dof)
        + usize::from(collision_avoidance.yes)
        + usize::from(disturbance_rejection.yes);
    Ok(Row {
        strategy,
        label: strategy.label().to_string(),
        model_fidelity: fidelity.to_string(),
        rs_violations: every.rs_violations,
        rs_violations_obstacles: obstacles,
        rs_violations_drones: drones,
        rs_violation_time_s: every.rs_violation_ticks as f64 * data.dt(),
        min_separation_m: every.min_separation_m,
        min_obstacle_clearance_m: every.min_obstacle_clearance_m,
        rms_formation_error_m: every.rms_formation_error_m,
        rms_attitude_error_rad: a.attitude.as_ref().and_then(|s| s.overall_rad.settled.rms),
        hold_rms_formation_error_m: hold_formation,
        hold_rms_attitude_error_rad: hold_attitude,
        hold_attitude_residual: residual,
        hold_rms_eso_error: hold_eso,
        collision_avoidance,
        disturbance_rejection,
        suitability: ["low", "medium", "high", "very high"][score].to_string(),
        hash: a.run.hash,
        run_dir: data.source.clone(),
    })
}

fn rejection(
    data: &RunData,
    rules: &VerdictRules,
    hold_formation: Option<f64>,
    residual: Option<f64>,
) -> Verdict {
    let no = |reason: String| Verdict::new(false, reason);
    let d = &data.scenario.disturbance;
    if data.scenario.control.strategy.model() != Model::EulerSixDof {
        return no("the point-mass plant does not model the attitude disturbance".into());
    }
    let untested = |reason: String| Verdict {
        label: "untested".into(),
        ..no(reason)
    };
    if d.bias.iter().chain(&d.amplitude).all(|x| *x == 0.0) {
        return untested("the scenario has no attitude disturbance".into());
    }
    let hold_s = data.log.ticks as f64 * data.dt() - data.hold_start_s();
    let period = if d.amplitude.iter().any(|a| *a != 0.0) && d.frequency_hz > 0.0 {
        1.0 / d.frequency_hz
    } else {
        0.0
    };
    if hold_s < period {
        return untested(format!(
            "the hold window lasts {:.2} s, less than one {period:.2} s period of D(t)",
            hold_s.max(0.0)
        ));
    }
    let (Some(formation), Some(rho)) = (hold_formation, residual) else {
        return untested("the run has no hold window after the leader's path".into());
    };
    let f_ok = formation <= rules.formation_tolerance_m;
    let r_ok = rho <= rules.attitude_residual_max;
    let mut v = Verdict::new(
        f_ok && r_ok,
        format!(
            "hold: attitude residual ρ = {rho:.2} {} {}, formation RMS {formation:.3} m {} {} m",
            if r_ok { "≤" } else { ">" },
            rules.attitude_residual_max,
            if f_ok { "≤" } else { ">" },
            rules.formation_tolerance_m,
        ),
    );
    if r_ok && !f_ok {
        v.label = "attitude only".into();
    }
    v
}

fn verdict_cell(v: &Verdict) -> String {
    if v.yes {
        format!("**{}**", v.label)
    } else {
        v.label.clone()
    }
}

impl Comparison {
    /// The table as Markdown, for the README: one row per strategy, then the rules.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "Scenario `{}`: R_s = {} m; hold window (leader stopped, settled) from {:.2} s to \
             {:.2} s.\n",
            self.scenario, self.r_s, self.hold_from_s, self.duration_s
        );
        s.push_str(
            "| Strategy | Model fidelity | R_s violations (obstacle / drone) | Min clearance (m) \
             | Min separation (m) | Collision avoidance | RMS formation error, settled / hold (m) \
             | RMS attitude error, settled / hold (rad) | Residual ρ (hold) | Disturbance rejection \
             | Suitability |\n",
        );
        s.push_str("|---|---|---|---|---|---|---|---|---|---|---|\n");
        for r in &self.rows {
            let _ = writeln!(
                s,
                "| {} | {} | {} ({} / {}) | {} | {:.3} | {} | {:.3} / {} | {} / {} | {} | {} | {} |",
                r.label,
                r.model_fidelity,
                r.rs_violations,
                r.rs_violations_obstacles,
                r.rs_violations_drones,
                num(r.min_obstacle_clearance_m, 3),
                r.min_separation_m,
                verdict_cell(&r.collision_avoidance),
                r.rms_formation_error_m,
                num(r.hold_rms_formation_error_m, 3),
                num(r.rms_attitude_error_rad, 4),
                num(r.hold_rms_attitude_error_rad, 4),
                num(r.hold_attitude_residual, 2),
                verdict_cell(&r.disturbance_rejection),
                r.suitability,
            );
        }
        let _ = writeln!(
            s,
            "\nVerdicts, the same rules for every row: collision avoidance = no entry into R_s \
             at any tick; disturbance rejection = the plant models D(t), the residual \
             ρ = RMS|K1^Θ(1+K2^Θ)Θ̃| / RMS|D| in the hold is ≤ {} (ρ ≈ 1: the attitude loop \
             feels the whole disturbance) and the hold RMS formation error is ≤ {} m; \
             *attitude only* when ρ passes but the formation error does not; suitability = one \
             step per full yes among {{6-DOF model, avoidance, rejection}}.",
            self.rules.attitude_residual_max, self.rules.formation_tolerance_m
        );
        for r in &self.rows {
            let _ = writeln!(
                s,
                "- {}: avoidance — {}; rejection — {}.",
                r.strategy, r.collision_avoidance.reason, r.disturbance_rejection.reason
            );
        }
        s
    }

    /// Pretty JSON: the scenario, the rules and one object per strategy.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strategy_lists_parse_by_config_name() {
        assert_eq!(parse_strategies("all").unwrap(), Strategy::ALL.to_vec());
        assert_eq!(parse_strategies("").unwrap(), Strategy::ALL.to_vec());
        assert_eq!(
            parse_strategies("proposed, backstepping_apf").unwrap(),
            vec![Strategy::Proposed, Strategy::BacksteppingApf]
        );
        let e = parse_strategies("proposed,eso").unwrap_err().to_string();
        assert!(
            e.contains("\"eso\"") && e.contains("consensus_point_mass"),
            "{e}"
        );
    }
}
