//! What a `tcmp-mo` controller is tuned by: one struct, the manifest's
//! parameters and their values.

use gantry_plugin_api::prelude::nalgebra::Vector3;
use gantry_plugin_api::prelude::*;

use crate::{Baseline, Cost};

settings! {
    /// What a `tcmp-mo` controller is tuned by (PLANNERS.md §1).
    pub struct TcmpMoSettings {
        /// The link that follows the task path.
        link: String = "tool".into();
        /// Follow this scene path (else the circle below).
        path: String = String::new();
        /// Circle centre, m.
        center: Vector3<f64> = Vector3::new(0.5, 0.0, 0.5), range(-100.0, 100.0);
        /// Circle radius, m.
        radius: f64 = 0.1, range(1e-3, 10.0);
        /// Circle plane normal.
        normal: Vector3<f64> = Vector3::new(1.0, 0.0, 0.0), range(-1.0, 1.0);
        /// Task samples N.
        samples: usize = 40, range(2, 10_000);
        /// Integration substeps per sample interval.
        substeps: usize = 8, range(1, 1000);
        /// Task error gain, per unit of s (k_p |ds| ≥ 1 corrects the whole error
        /// at each substep).
        kp: f64 = 1000.0, range(0.0, 1e6);
        /// Range of path speeds |ds/dt|, 1/s.
        speed: (f64, f64) = (0.02, 0.3), range(1e-4, 100.0);
        /// Scale of the random null-space residual, rad.
        residual: f64 = 0.5, range(0.0, 100.0);
        /// Latest random time t_rand, s (0: the scene's duration).
        horizon: f64 = 0.0, range(0.0, 1e6);
        /// Also grow backward motions along the task.
        backward: bool = true;
        /// Every k-th motion follows −∇H of `cost` in the null space instead of a
        /// random residual (0: never).
        exploit_every: u64 = 4, range(0, 1_000_000);
        /// Iteration limit (0: only the time budget).
        max_iterations: u64 = 0, range(0, 1u64 << 40);
        /// Weight of time against joint distance (rad per s) in the
        /// nearest-vertex metric.
        time_weight: f64 = 0.2, range(0.0, 100.0);
        /// Probability of extending the vertex furthest along the task instead of
        /// the nearest.
        frontier_bias: f64 = 0.2, range(0.0, 1.0);
        /// Longest time between two collision checks of a motion, s.
        check_dt: f64 = 0.01, range(1e-4, 10.0);
        /// Clearance every checked state keeps from the obstacles and other
        /// robots, m.
        margin: f64 = 0.005, range(0.0, 1.0);
        /// Share the plan with the host, so that robots planned later see this
        /// one as a moving obstacle.
        share: bool = true;
        /// Also keep the link's initial orientation all along the task (a 6-D
        /// task).
        orientation: bool = false;
        /// The dynamic case: states (q, q̇, t), path accelerations, torque limits
        /// checked on the host's inverse dynamics.
        dynamic: bool = false;
        /// Dynamic case: largest path acceleration |s̈|, 1/s².
        acceleration: f64 = 0.5, range(1e-6, 1e3);
        /// Dynamic case: task error gains [k_p, k_d], 1/s² and 1/s.
        task_gains: (f64, f64) = (400.0, 40.0), range(0.0, 1e6);
        /// Dynamic case: joint velocity damping d in the null-space term z̃ = w̃
        /// − d q̇, 1/s.
        null_damping: f64 = 4.0, range(0.0, 1e3);
        /// Dynamic case: weight of joint velocity (s) against joint position in
        /// the nearest-vertex metric.
        velocity_weight: f64 = 0.5, range(0.0, 100.0);
        /// H for the exploitation motions: centring (joint-range centres),
        /// clearance (from obstacles and robots), manipulability, or
        /// centroidal_variance (a formation's spread).
        cost: Cost = Cost::Centring;
        /// A naive baseline instead of the search, ignoring the obstacles (it
        /// reports its collisions): none, constant_speed (follow the task by
        /// pseudoinverse integration from t = 0 at `baseline_speed`) or
        /// hold_still (stay at the start pose).
        baseline: Baseline = Baseline::None;
        /// The constant_speed baseline's path speed |ds/dt|, 1/s (0: the middle
        /// of `speed`).
        baseline_speed: f64 = 0.0, range(0.0, 100.0);
    }
}
