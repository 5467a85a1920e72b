//! `swarmshow compare`: fly one scenario with each strategy (the rows of the paper's
//! Table 3) and tabulate them with [`crate::analysis::compare`], which only reads logs.

use std::path::Path;

use crate::analysis::RunData;
use crate::analysis::compare::{Comparison, VerdictRules, comparison};
use crate::analysis::report::{AnalysisError, Result};
use swarmshow_core::control::strategy::Strategy;
use swarmshow_runtime::config::ValidScenario;
use swarmshow_runtime::run::{plan_scenario, run_in_process};
use swarmshow_transport::Layout;

/// Fly `scenario` once with each of `strategies` (in parallel threads, sequential
/// layout, each into `out_root/<strategy>/`) and measure Table 3 with the default
/// [`VerdictRules`].
pub fn compare(
    scenario: &ValidScenario,
    strategies: &[Strategy],
    out_root: &Path,
) -> Result<Comparison> {
    compare_with(scenario, strategies, out_root, VerdictRules::default())
}

/// [`compare`] with explicit verdict thresholds.
pub fn compare_with(
    scenario: &ValidScenario,
    strategies: &[Strategy],
    out_root: &Path,
    rules: VerdictRules,
) -> Result<Comparison> {
    if strategies.is_empty() {
        return Err(AnalysisError::Invalid("no strategy to compare".into()));
    }
    for (k, s) in strategies.iter().enumerate() {
        if strategies[..k].contains(s) {
            return Err(AnalysisError::Invalid(format!(
                "strategy {s} given twice: each needs its own run directory"
            )));
        }
    }
    // One plan for every row: the comparison is of the controllers, not the planner.
    let plan = plan_scenario(scenario, false)?;
    let flights: Vec<Result<RunData>> = std::thread::scope(|scope| {
        let handles: Vec<_> = strategies
            .iter()
            .map(|&strategy| {
                let mut s = scenario.clone().into_inner();
                s.control.strategy = strategy;
                let plan = plan.clone();
                let dir = out_root.join(strategy.name());
                scope.spawn(move || -> Result<RunData> {
                    let s = s.validated().map_err(|e| {
                        AnalysisError::Invalid(format!("with strategy {}: {e}", strategy.name()))
                    })?;
                    run_in_process(&s, Some(plan), Layout::Sequential, &dir, false).map_err(
                        |source| AnalysisError::Run {
                            strategy: strategy.name().to_string(),
                            source,
                        },
                    )?;
                    RunData::load(&dir)
                })
            })
            .collect();
        handles
            .into_iter()
            .zip(strategies)
            .map(|(h, s)| {
                h.join().unwrap_or_else(|_| {
                    Err(AnalysisError::Panicked {
                        strategy: s.name().to_string(),
                    })
                })
            })
            .collect()
    });
    let flights = flights.into_iter().collect::<Result<Vec<_>>>()?;
    comparison(&scenario.name, scenario.apf.r_s, flights, rules)
}
