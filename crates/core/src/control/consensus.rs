//! Distributed consensus law with pinning (docs/design.md §3, "Translational law"):
//!
//! ```text
//! U_i^P = −Σ_{j∈N_i} a_ij [K1 (P̃_i − P̃_j) + K2 (Ṽ_i − Ṽ_j)] − b_i (K1 P̃_i + K2 Ṽ_i)
//! ```
//!
//! with P̃ = P − P^d, Ṽ = V − Ṗ^d, `k1` = K1^P, `k2` = K2^P (diagonals), `pinning` = b_i
//! and one [`NeighbourError`] (a_ij, P̃_j, Ṽ_j) per neighbour. The APF force and the
//! optional acceleration feed-forward are added by the caller.

use serde::{Deserialize, Serialize};

use crate::Vec3;

/// One neighbour's contribution: its adjacency weight and its shared tracking errors.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct NeighbourError {
    /// Adjacency weight a_ij ≥ 0, dimensionless (1 for an unweighted graph).
    pub weight: f64,
    /// Neighbour j's position error P̃_j = P_j − P_j^d, m.
    pub p_err: Vec3,
    /// Neighbour j's velocity error Ṽ_j = V_j − Ṗ_j^d, m/s.
    pub v_err: Vec3,
}

/// The consensus law's gains K1^P and K2^P (diagonal matrices stored as vectors).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ConsensusLaw {
    /// Position gain K1^P per axis, 1/s² (paper: 5).
    pub k1: Vec3,
    /// Velocity gain K2^P per axis, 1/s (paper: 1).
    pub k2: Vec3,
}

impl ConsensusLaw {
    /// The paper's Table 2 gains: K1^P = diag(5, 5, 5), K2^P = diag(1, 1, 1).
    pub fn paper() -> Self {
        Self {
            k1: Vec3::new(5.0, 5.0, 5.0),
            k2: Vec3::new(1.0, 1.0, 1.0),
        }
    }

    /// The consensus part of U_i^P, m/s², world frame.
    ///
    /// `own_p_err` = P̃_i (m), `own_v_err` = Ṽ_i (m/s), `pinning` = b_i ≥ 0 (1 for a drone
    /// that sees the leader's plan, else 0). The neighbour sum runs in slice order
    /// (callers pass drone-id order, which keeps the floating-point sum deterministic).
    pub fn control(
        &self,
        own_p_err: Vec3,
        own_v_err: Vec3,
        pinning: f64,
        neighbours: &[NeighbourError],
    ) -> Vec3 {
        let mut u = Vec3::zeros();
        for n in neighbours {
            let term = self.k1.component_mul(&(own_p_err - n.p_err))
                + self.k2.component_mul(&(own_v_err - n.v_err));
            u -= term * n.weight;
        }
        u - (self.k1.component_mul(&own_p_err) + self.k2.component_mul(&own_v_err)) * pinning
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_errors_give_zero_control() {
        let law = ConsensusLaw::paper();
        let n = [NeighbourError {
            weight: 1.0,
            ..NeighbourError::default()
        }; 3];
        assert_eq!(
            law.control(Vec3::zeros(), Vec3::zeros(), 1.0, &n),
            Vec3::zeros()
        );
    }

    #[test]
    fn single_pinned_drone_is_a_pd_law() {
        let law = ConsensusLaw {
            k1: Vec3::new(5.0, 4.0, 3.0),
            k2: Vec3::new(1.0, 2.0, 0.5),
        };
        let p = Vec3::new(0.3, -0.2, 1.0);
        let v = Vec3::new(-1.0, 0.5, 0.25);
        let u = law.control(p, v, 1.0, &[]);
        assert_eq!(
            u,
            Vec3::new(
                -5.0 * 0.3 + 1.0 * 1.0,
                -4.0 * -0.2 - 2.0 * 0.5,
                -3.0 * 1.0 - 0.5 * 0.25
            )
        );
        // Unpinned and alone: no control at all.
        assert_eq!(law.control(p, v, 0.0, &[]), Vec3::zeros());
    }

    #[test]
    fn symmetric_neighbours_cancel() {
        let law = ConsensusLaw::paper();
        let own_p = Vec3::new(0.1, 0.2, 0.3);
        let own_v = Vec3::new(-0.1, 0.0, 0.1);
        let d_p = Vec3::new(0.5, -0.25, 0.125);
        let d_v = Vec3::new(0.25, 0.5, -0.5);
        let n = [
            NeighbourError {
                weight: 1.0,
                p_err: own_p + d_p,
                v_err: own_v + d_v,
            },
            NeighbourError {
                weight: 1.0,
                p_err: own_p - d_p,
                v_err: own_v - d_v,
            },
        ];
        assert!(law.control(own_p, own_v, 0.0, &n).norm() < 1e-15);
        // A neighbour ahead pulls this drone towards it.
        let ahead = [NeighbourError {
            weight: 2.0,
            p_err: own_p + Vec3::new(1.0, 0.0, 0.0),
            v_err: own_v,
        }];
        assert_eq!(
            law.control(own_p, own_v, 0.0, &ahead),
            Vec3::new(10.0, 0.0, 0.0)
        );
    }
}
