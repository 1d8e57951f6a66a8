//! What a `humanoid` controller is tuned by: one struct, the manifest's
//! parameters and their values (`create` arranges them for the gait, the
//! body and the planner).

use gantry_plugin_api::prelude::nalgebra::Vector3;
use gantry_plugin_api::prelude::*;

settings! {
    /// What a `humanoid` controller is tuned by (PLANNERS.md §3).
    pub struct HumanoidSettings {
        /// The link whose origin does the task.
        hand: String = "r_gripper".into();
        /// The left sole frame (its origin on the ground, z up).
        left_sole: String = "l_sole".into();
        /// The right sole frame.
        right_sole: String = "r_sole".into();
        /// Point (reach `target`), path (follow scene path `path`) or
        /// trajectory (follow it from `start_time` for `path_duration` s).
        task: String = "point".into();
        /// The point task's target, m.
        target: Vector3<f64> = Vector3::new(0.0, 0.0, 0.0), range(-1e3, 1e3);
        /// The scene path of a path or trajectory task.
        path: String = String::new();
        /// Trajectory: when the hand must be at the path's start, s.
        start_time: f64 = 5.0, range(0.0, 1e6);
        /// Trajectory: how long the path takes, s.
        path_duration: f64 = 10.0, range(1e-3, 1e6);
        /// The hand is on the task within this distance, m.
        tolerance: f64 = 0.01, range(1e-5, 1.0);
        /// The hand's speed toward a point, m/s.
        hand_speed: f64 = 0.15, range(1e-3, 10.0);
        /// The hand reaches for a point once the CoM is this close to it
        /// horizontally, m.
        engage: f64 = 0.25, range(0.01, 10.0);
        /// The hand reaches for a point once it is this close to it too, m.
        reach: f64 = 0.15, range(0.001, 10.0);
        /// CoM height z_c of the primitives, m (0: as the robot stands).
        com_height: f64 = 0.0, range(0.0, 10.0);
        /// Forward step lengths of the catalogue, m (negative: backward).
        step_lengths: Vec<f64> = vec![-0.02, 0.0, 0.02, 0.04, 0.06], range(-1.0, 1.0);
        /// Heading changes of a step, rad (each foot turns outward).
        turns: Vec<f64> = vec![0.0, 0.25], range(0.0, 1.5);
        /// Swing-foot apex height, m.
        step_height: f64 = 0.02, range(0.0, 1.0);
        /// Sole rectangle length and width, m.
        sole: (f64, f64) = (0.16, 0.088), range(0.0, 10.0);
        /// The rectangle's centre in the left sole frame (mirrored for the
        /// right), m.
        sole_center: (f64, f64) = (0.02, 0.005), range(-10.0, 10.0);
        /// Static step: where the CoM waits, from the double support's middle
        /// (0) to over the support sole (1); also the free CoM's side targets.
        static_hold: f64 = 0.7, range(0.0, 1.0);
        /// Static step: each CoM shift, s.
        static_shift: f64 = 0.6, range(0.01, 100.0);
        /// Static step: swing time, s.
        static_swing: f64 = 0.6, range(0.01, 100.0);
        /// Dynamic step: single support, s.
        dynamic_swing: f64 = 0.4, range(0.01, 100.0);
        /// Dynamic step: double support, s.
        dynamic_double: f64 = 0.1, range(0.01, 100.0);
        /// Dynamic step: ξ_T from the new double support's middle (0) to the
        /// new sole (1).
        capture: f64 = 0.9, range(0.0, 1.0);
        /// Free-CoM primitive duration, s.
        free_time: f64 = 1.0, range(0.02, 100.0);
        /// ZMP margin of the primitives' references inside the soles, m.
        zmp_margin: f64 = 0.015, range(0.0, 0.1);
        /// Horizontal gap the sole rectangles keep from each other along
        /// every step (0: only their collision is refused), m. Under
        /// physics the soles land a millimetre or two off the plan.
        foot_gap: f64 = 0.0, range(0.0, 0.1);
        /// Under physics: over the last this many metres of a sole's
        /// planned descent the stabiliser goes from placing the sole to
        /// pushing the base with that leg, m. Low, so that a landing sole
        /// is placed until it is all but down: blended over 1 cm, the
        /// placing faded out during the descent and soles landed sliding
        /// on `humanoid-reach-dynamic.toml`.
        landing_blend: f64 = 0.003, range(1e-4, 0.1);
        /// Under physics: over the first this many metres of a sole's
        /// planned lift the stabiliser goes from pushing the base with
        /// that leg to placing the sole, m (higher in a deep crouch: the
        /// duck's soles slid with 3 mm).
        lift_blend: f64 = 0.003, range(1e-4, 0.1);
        /// ZMP margin the whole-body motion keeps, m.
        body_zmp_margin: f64 = 0.002, range(0.0, 0.1);
        /// Integration step of the whole-body motion, s.
        dt: f64 = 0.01, range(1e-4, 0.1);
        /// Null-space gain toward the starting posture, 1/s.
        posture_gain: f64 = 2.0, range(0.0, 1e3);
        /// W^(-1/2) of the joints that move neither sole (arms, head) in the
        /// weighted least-norm solution.
        upper_scale: f64 = 0.2, range(1e-3, 1.0);
        /// Damping of the pseudoinverse.
        damping: f64 = 5e-3, range(0.0, 1.0);
        /// Clearance the body keeps from obstacles, m.
        margin: f64 = 0.01, range(0.0, 1.0);
        /// Clearance of the occupancy volume at lazy vertices, m.
        lazy_margin: f64 = 0.06, range(0.0, 1.0);
        /// Clearance of the walking guide's cells, m.
        guide_margin: f64 = 0.15, range(0.0, 1.0);
        /// Walking guide cell size, m.
        guide_resolution: f64 = 0.1, range(0.01, 1.0);
        /// Planning zone radius around the local plan's start, m.
        zone: f64 = 0.4, range(0.01, 100.0);
        /// Lazy iterations per local plan.
        iterations: u64 = 300, range(1, 1u64 << 30);
        /// Edge generations per local plan at most.
        validations: u64 = 20, range(1, 1u64 << 30);
        /// Work units of an edge generation (a lazy iteration is one).
        generation_units: u64 = 20, range(1, 1u64 << 20);
        /// ΔT_P: planning budget of a local plan, s (wall-clock, or work with
        /// the scene's `budget = "work"`).
        budget: f64 = 0.5, range(1e-3, 1e3);
        /// Λ of the task compatibility γ, s.
        gamma_scale: f64 = 2.0, range(1e-3, 1e3);
        /// Walking speed of the time-to-go estimate, m/s.
        walk_speed: f64 = 0.1, range(1e-3, 10.0);
        /// Turning speed of the time-to-go estimate, rad/s.
        turn_speed: f64 = 0.25, range(1e-3, 10.0);
        /// Where the target should be in the stance frame (x forward, y left)
        /// for the hand to reach it, m.
        reach_offset: (f64, f64) = (0.17, -0.1), range(-10.0, 10.0);
        /// Weight of a vertex's own time in its cost to go (below 1: of two
        /// vertices as far along, the earlier wins).
        time_weight: f64 = 0.25, range(0.0, 1.0);
        /// Probability of taking the primitive with the least cost to go
        /// instead of a random one.
        greedy: f64 = 0.3, range(0.0, 1.0);
        /// Path task: the largest advance in s of one primitive.
        ds_max: f64 = 0.1, range(1e-4, 1.0);
        /// Sensor-based planning: the depth camera whose images are mapped
        /// and planned against (the obstacles the scene marks `known =
        /// false` are seen only through it); empty: the known obstacles only.
        camera: String = String::new();
        /// Time between camera images, s.
        camera_period: f64 = 0.1, range(1e-3, 100.0);
        /// Depth beyond which images are not mapped, m.
        camera_range: f64 = 3.0, range(0.05, 100.0);
        /// The occupancy map's lowest corner, m; its floor is the ground's
        /// clearance (below it the ground is known flat).
        map_min: Vector3<f64> = Vector3::new(-2.0, -3.0, 0.03), range(-1e3, 1e3);
        /// The occupancy map's highest corner, m.
        map_max: Vector3<f64> = Vector3::new(6.0, 3.0, 1.0), range(-1e3, 1e3);
        /// Occupancy map cell edge, m.
        map_resolution: f64 = 0.02, range(0.005, 1.0);
        /// Radius of the cylinder round the standing robot (as high as the
        /// map) known free at the start: the camera sees neither the
        /// robot's feet nor over its head, m.
        start_free: f64 = 0.3, range(0.0, 10.0);
    }
}
