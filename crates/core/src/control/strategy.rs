//! The four control strategies of the paper's Table 3 (docs/design.md §3, "Strategies"),
//! selected by one switch in the config:
//!
//! | strategy               | plant        | consensus | mapping + backstepping | APF | ESO |
//! |------------------------|--------------|-----------|------------------------|-----|-----|
//! | `consensus_point_mass` | point mass   | yes       | no                     | no  | no  |
//! | `backstepping`         | Euler 6-DOF  | yes       | yes                    | no  | no  |
//! | `backstepping_apf`     | Euler 6-DOF  | yes       | yes                    | yes | no  |
//! | `proposed`             | Euler 6-DOF  | yes       | yes                    | yes | yes |

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::dynamics::Model;

/// One row of the paper's Table 3. In TOML: `consensus_point_mass`, `backstepping`,
/// `backstepping_apf` or `proposed`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// Point-mass plant driven directly by the consensus law; no APF, no ESO.
    ConsensusPointMass,
    /// 6-DOF plant: consensus, thrust/attitude mapping and backstepping; no APF, no ESO.
    Backstepping,
    /// As [`Strategy::Backstepping`] with the repulsive potential field.
    BacksteppingApf,
    /// The paper's method: backstepping with the APF and the attitude ESO.
    Proposed,
}

impl Strategy {
    /// Every strategy, in Table 3 order.
    pub const ALL: [Strategy; 4] = [
        Strategy::ConsensusPointMass,
        Strategy::Backstepping,
        Strategy::BacksteppingApf,
        Strategy::Proposed,
    ];

    /// The plant model this strategy flies.
    pub fn model(self) -> Model {
        match self {
            Strategy::ConsensusPointMass => Model::PointMass,
            Strategy::Backstepping | Strategy::BacksteppingApf | Strategy::Proposed => {
                Model::EulerSixDof
            }
        }
    }

    /// Whether F_i^APF is added to U_i^P.
    pub fn uses_apf(self) -> bool {
        matches!(self, Strategy::BacksteppingApf | Strategy::Proposed)
    }

    /// Whether the attitude ESO runs and its D̂ enters the backstepping law.
    pub fn uses_eso(self) -> bool {
        matches!(self, Strategy::Proposed)
    }

    /// The config name (the serde spelling), e.g. `backstepping_apf`.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::ConsensusPointMass => "consensus_point_mass",
            Strategy::Backstepping => "backstepping",
            Strategy::BacksteppingApf => "backstepping_apf",
            Strategy::Proposed => "proposed",
        }
    }

    /// The row label of the paper's Table 3, for tables and plots.
    pub fn label(self) -> &'static str {
        match self {
            Strategy::ConsensusPointMass => "Consensus (point mass)",
            Strategy::Backstepping => "Backstepping (full 6-DOF)",
            Strategy::BacksteppingApf => "Backstepping + APF (no ESO)",
            Strategy::Proposed => "Proposed (ESO + APF + consensus)",
        }
    }
}

impl fmt::Display for Strategy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table3_switches() {
        let rows: Vec<(Model, bool, bool)> = Strategy::ALL
            .iter()
            .map(|s| (s.model(), s.uses_apf(), s.uses_eso()))
            .collect();
        assert_eq!(
            rows,
            vec![
                (Model::PointMass, false, false),
                (Model::EulerSixDof, false, false),
                (Model::EulerSixDof, true, false),
                (Model::EulerSixDof, true, true),
            ]
        );
    }

    #[test]
    fn name_is_the_serde_spelling() {
        use serde::de::IntoDeserializer;
        use serde::de::value::Error;
        for s in Strategy::ALL {
            let back: Result<Strategy, Error> = Strategy::deserialize(s.name().into_deserializer());
            assert_eq!(back.ok(), Some(s));
            assert_eq!(s.to_string(), s.name());
        }
        let unknown: Result<Strategy, Error> =
            Strategy::deserialize("BacksteppingApf".into_deserializer());
        assert!(unknown.is_err());
    }
}
