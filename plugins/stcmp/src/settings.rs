//! What an `stcmp` controller is tuned by: one struct, the manifest's
//! parameters and their values.

use gantry_plugin_api::prelude::nalgebra::Vector3;
use gantry_plugin_api::prelude::*;

use crate::Mode;

settings! {
    /// What an `stcmp` controller is tuned by (PLANNERS.md §2).
    pub struct StcmpSettings {
        /// The link that follows the task path.
        link: String = "tool".into();
        /// The scene path y_d(s) the link follows.
        path: String = String::new();
        /// Δy per component (x, y, z), m, all along the path (unless
        /// `tolerance_profile`).
        tolerance: Vector3<f64> = Vector3::new(0.03, 0.03, 0.03), range(0.0, 10.0);
        /// Δy varying along the path: s, Δx, Δy, Δz, then the next s…, at
        /// increasing s, linear in between (empty: `tolerance`).
        tolerance_profile: Vec<f64> = Vec::new(), range(0.0, 10.0);
        /// Task samples N.
        samples: usize = 40, range(2, 10_000);
        /// Hard planner: integration substeps per sample interval.
        substeps: usize = 8, range(1, 1000);
        /// Hard planner: task error gain K per unit of s (K |ds| ≥ 1 corrects
        /// the whole error at each substep).
        kp: f64 = 1000.0, range(0.0, 1e6);
        /// Hard planner: scale of the random null-space residual w̃, rad.
        residual: f64 = 0.5, range(0.0, 100.0);
        /// Obstruction: failures m_fail^max of every vertex on L_h.
        m_fail_max: u32 = 5, range(1, 1_000_000);
        /// Obstruction: hard-planner iterations m_fron^max without frontier
        /// progress.
        m_fron_max: u32 = 60, range(1, 1_000_000);
        /// Soft planner: collision-free IK solutions m_free^min that end an
        /// obstruction at a sample.
        m_free_min: usize = 3, range(1, 1000);
        /// Soft planner: IK tries per sample when looking for the
        /// obstruction's end.
        free_trials: usize = 12, range(1, 10_000);
        /// Soft planner: step η, rad.
        eta: f64 = 0.05, range(1e-4, 1.0);
        /// Soft planner: path-parameter step δs of each extension.
        delta_s: f64 = 0.01, range(1e-6, 0.5);
        /// Soft planner: iterations before it gives up on an obstruction.
        soft_iterations: usize = 3000, range(1, 10_000_000);
        /// Validity: smallest √det(J Jᵀ) of a state (singularity avoidance).
        manipulability_min: f64 = 1e-3, range(0.0, 10.0);
        /// Validity: largest joint step between checked states of an edge,
        /// rad.
        resolution: f64 = 0.01, range(1e-5, 1.0);
        /// Validity: clearance every state keeps from the obstacles and other
        /// robots, m.
        margin: f64 = 0.005, range(0.0, 1.0);
        /// Hard planner: probability of extending a vertex on L_h instead of
        /// the nearest.
        frontier_bias: f64 = 0.2, range(0.0, 1.0);
        /// Playback speed, a fraction of each joint's velocity limit.
        joint_speed: f64 = 0.3, range(1e-3, 1.0);
        /// Iteration limit (0: only the time budget).
        max_iterations: u64 = 0, range(0, 1u64 << 40);
        /// Opportunistic (both planners), hard (the hard planner alone) or
        /// soft (the soft planner alone).
        mode: Mode = Mode::Opportunistic;
    }
}
