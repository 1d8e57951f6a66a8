//! Humanoid motion generation in a world of stairs (Cipriano, Ferrari,
//! Scianca, Lanari, Oriolo, RAS 2023; PLANNERS.md §5), as a Gantry plugin:
//!
//! - **mapping**: every `camera_period` the head camera's depth image goes
//!   into an elevation map (the robot's own body left out), segmented into
//!   horizontal patches;
//! - **footstep planning**: at the start and at every landing, an RRT*
//!   over footsteps on the patches (R1–R3) from the current stance toward
//!   the goal, or toward the footstep nearest it while the goal is not
//!   seen;
//! - **plan adaptation** (`fapa`, off by default): before each QP, when
//!   the gait's state nears the edge of IS-MPC's feasibility region (after
//!   a push, read through `external_wrench`), FAPA moves the next
//!   footsteps and retimes the swing under way or next (PLANNERS.md §6);
//! - **gait generation**: IS-MPC with the 3D model, one QP per control
//!   step, its moving box carried along the timed footsteps;
//! - **whole-body motion**: both soles (the swing one lifted, carried and
//!   put down on the footstep), the CoM and an upright base tracked by
//!   damped least squares, executed kinematically.
//!
//! The robot is localised by its known base pose, and knows the ground
//! round its start (the camera cannot see its own feet).

mod body;

use std::time::Instant;

use gantry_planning_kit::SplitMix64;
use gantry_planning_kit::elevation::{ElevationMap, PatchSettings, Patches};
use gantry_planning_kit::fapa::{self, FapaSettings, PatchChoice, Situation};
use gantry_planning_kit::footsteps::{
    Footstep, FootstepPlanner, FootstepSettings, Objective, Side, wrap_angle,
};
use gantry_planning_kit::ismpc::{
    GaitState, IsMpc, MpcSettings, Phase, Resume, Schedule, SolePose, Timing, disturbance,
};
use gantry_planning_kit::occupancy::{Pinhole, own_body};
use gantry_plugin_api::prelude::nalgebra::{
    Isometry3, Rotation2, Translation3, UnitQuaternion, Vector2, Vector3,
};
use gantry_plugin_api::prelude::*;

use body::{Targets, WholeBody};

/// Gravity, m/s².
const GRAVITY: f64 = 9.81;

/// Camera points this close to the robot's own spheres are its body, m.
const SELF_PAD: f64 = 0.03;

/// The whole body's largest task error before the walk is stopped, m or
/// rad: beyond it the executed motion is not the gait's.
const TRACKING_LIMIT: f64 = 0.03;

/// The gait's CoM and ZMP paths keep a point every this many control
/// steps (drawn at every landing).
const PATH_STEPS: u64 = 10;

/// The patches are drawn every this many images.
const PATCH_DRAW_IMAGES: u64 = 30;

/// Share of a swing spent lifting the sole (and as much putting it down):
/// the less, the slower the carry between, whose accelerations of the
/// heavy leg move the ZMP the most.
const LIFT_SHARE: f64 = 0.2;

/// The least time a swing keeps after FAPA changes it, and the least of
/// its carry left for FAPA to move its landing, s.
const FAPA_SWING_LEFT: f64 = 0.3;

/// Height added to the planned swing apex, m.
const SWING_MARGIN: f64 = 0.01;

/// Cells round each sole on the ground held at its height in the map
/// (the camera cannot see under the robot's feet, and a sole's own cells
/// are flat only with flat neighbours).
const KNOWN_ROUND_SOLES: f64 = 2.0;

settings! {
    /// What a `stairs` controller is tuned by (PLANNERS.md §5).
    pub struct StairsSettings {
        /// The head-mounted depth camera.
        camera: String = "head_camera".into();
        /// Time between images, s.
        camera_period: f64 = 0.1, range(1e-3, 100.0);
        /// Depth beyond which images are not mapped, m.
        camera_range: f64 = 3.0, range(0.05, 100.0);
        /// The goal: where the robot is to stand, (x, y), or (x, y, z)
        /// with the height it stands at there, m. The height ranks the
        /// plans that end short of the goal (by the steps they still need
        /// at the least, rising `step_height` a step): not the floor by
        /// a block the goal stands on.
        goal: Vec<f64> = vec![1.0, 0.0], range(-1e3, 1e3);
        /// The robot stands at the goal with the point between its soles
        /// this close to it, m.
        goal_radius: f64 = 0.15, range(0.01, 10.0);
        /// The left sole frame (its origin on the sole, z up).
        left_sole: String = "l_sole".into();
        /// The right sole frame.
        right_sole: String = "r_sole".into();
        /// Sole length and width, m (the defaults are those of
        /// `scenes/robots/hrp4_like.urdf`).
        sole: (f64, f64) = (0.23, 0.13), range(0.01, 1.0);
        /// The sole rectangle's centre in the sole frame (x, y), m.
        sole_center: (f64, f64) = (0.02, 0.0), range(-1.0, 1.0);
        /// Height of the soles over the patches they stand on, m (the
        /// map's heights are f32).
        sole_lift: f64 = 0.0005, range(0.0, 0.01);
        /// The elevation map's lowest corner (x, y), m.
        map_min: (f64, f64) = (-1.0, -1.5), range(-1e3, 1e3);
        /// Its highest corner (x, y), m.
        map_max: (f64, f64) = (4.0, 1.5), range(-1e3, 1e3);
        /// Heights the map holds (lowest, highest), m.
        map_heights: (f64, f64) = (-0.1, 0.6), range(-1e3, 1e3);
        /// Elevation map cell edge, m.
        map_resolution: f64 = 0.01, range(0.002, 0.1);
        /// Radius round the start whose ground the robot knows, m.
        start_known: f64 = 0.35, range(0.0, 10.0);
        /// Forward placement range of a foot from the other on level
        /// ground (min, max), m.
        forward: (f64, f64) = (-0.1, 0.35), range(-1.0, 1.0);
        /// How far back a foot may go from the other when no footstep
        /// onward is feasible from the stance (a dead end, such as a
        /// landing's edge reached at an angle), m: the plan from there may
        /// start with steps back; every later landing plans with `forward`.
        step_back: f64 = 0.25, range(0.0, 1.0);
        /// Greatest forward placement with the feet `step_height` apart in
        /// height (between, it shrinks linearly), m: up a step, the rear leg
        /// must still reach its sole with the CoM raised over the front one.
        forward_at_step_height: f64 = 0.27, range(-1.0, 1.0);
        /// Lateral placement range, centre to centre (min, max), m.
        lateral: (f64, f64) = (0.16, 0.24), range(0.0, 1.0);
        /// Greatest turn between the feet, rad.
        turn: f64 = 0.25, range(0.0, 1.5);
        /// Greatest height change of a step, m.
        step_height: f64 = 0.1, range(0.0, 1.0);
        /// Room the legs need round a sole: nothing within this of a
        /// footstep's sole may rise more than `knee_height` above it (the
        /// thigh would meet a tall block beside it), m.
        leg_room: f64 = 0.05, range(0.0, 1.0);
        /// The lowest the knee comes over its sole, m (HRP-4's 0.30 m
        /// shank, bent).
        knee_height: f64 = 0.25, range(0.0, 10.0);
        /// Greatest swing apex over the higher end, m.
        swing_height: f64 = 0.08, range(0.0, 1.0);
        /// Least clearance of the swing sole over the terrain, m.
        clearance: f64 = 0.03, range(0.0, 1.0);
        /// What the footstep plan minimises besides steps: steps, height
        /// or clearance.
        objective: String = "steps".into();
        /// Footstep RRT* samples per plan (work, not time).
        iterations: u64 = 3000, range(1, 1u64 << 30);
        /// Single support (a swing), s (faster swings of the heavy legs
        /// move the ZMP of the whole body off the gait's).
        single: f64 = 1.0, range(0.05, 10.0);
        /// Double support, s.
        double: f64 = 0.4, range(0.02, 10.0);
        /// The swing foot's greatest mean speed over its travel, m/s: a
        /// longer swing gets a longer single support than `single`.
        swing_speed: f64 = 0.55, range(0.01, 100.0);
        /// The first weight shift, s.
        shift: f64 = 1.0, range(0.05, 10.0);
        /// IS-MPC's weight β on the ZMP's distance from the sole's centre
        /// (low: the ZMP keeps to the inner side of the box, and the CoM
        /// sways less).
        zmp_tracking: f64 = 1.0, range(0.0, 1e6);
        /// The ZMP box is the sole shrunk by this along and across it, m
        /// (more along: the swing leg's carry moves the whole body's ZMP
        /// forward and back).
        zmp_margin: (f64, f64) = (0.04, 0.03), range(0.0, 0.5);
        /// Feasibility-aware plan adaptation before each QP (PLANNERS.md §6):
        /// `off`, `fixed` (F-FAPA: footsteps keep their patches) or
        /// `variable` (V-FAPA).
        fapa: String = "off".into();
        /// FAPA's shortest single support, s.
        fapa_single_min: f64 = 0.7, range(0.05, 10.0);
        /// Footsteps FAPA may move, from the first that can.
        fapa_footsteps: u64 = 2, range(0, 10);
        /// FAPA's weight of a change of a single support's duration against
        /// a footstep's displacement, m²/s².
        fapa_timing_weight: f64 = 1.0, range(0.0, 1e6);
        /// Correction passes of the whole body per step.
        ik_iterations: u64 = 3, range(1, 100);
        /// Damping of the whole-body least squares.
        damping: f64 = 1e-6, range(0.0, 1.0);
    }
}

/// How far the soles may stand from a goal's height, m (the map's heights
/// are f32, a footstep stands on its patch's).
const GOAL_HEIGHT_TOLERANCE: f64 = 0.01;

/// What a `stairs` controller reports.
#[derive(serde::Serialize, Default)]
struct StairsReport {
    /// Whether the robot stopped with the point between its soles within
    /// the goal radius.
    reached: bool,
    /// Footsteps taken.
    footsteps_taken: u64,
    /// Footstep plans made: the first, one grown during each swing (from
    /// the footstep swung to), and one at a landing where neither that
    /// nor the rest of the plan holds or reaches the goal.
    footstep_plans: u64,
    /// Landings where the rest of the plan held on the new map and was
    /// kept (no fresh plan was better).
    kept_plans: u64,
    /// Plans made from a dead end (no footstep onward within `forward`),
    /// with steps back as far as `step_back`.
    dead_ends: u64,
    /// Footsteps in the tree per plan, median.
    tree_median: u64,
    /// Depth images mapped.
    images: u64,
    /// Patches in the last map.
    patches: usize,
    /// Heights of the patches in the last map, m.
    patch_heights: Vec<f64>,
    /// The highest footstep planned, m.
    highest_planned: f64,
    /// The largest whole-body task error left after a step, m or rad.
    max_tracking_error: f64,
    /// Why the walk stopped early, if it did.
    stopped: Option<String>,
    /// Control steps at which FAPA changed the plan.
    adaptations: u64,
    /// Control steps at which the gait's state was outside IS-MPC's
    /// feasibility region (by FAPA's margin) and FAPA found no plan that
    /// brings it back.
    unadapted: u64,
    /// The largest push felt (the external force's norm), N.
    largest_push: f64,
    /// Wall-clock figures, which the host keeps apart from the
    /// deterministic report (`gantry run --timing`, `gantry bench`).
    timing: StairsTiming,
}

/// The wall-clock side of a `stairs` run.
#[derive(serde::Serialize, Default)]
struct StairsTiming {
    /// Each footstep plan's time, s.
    footstep_planning_s: Vec<f64>,
    /// Each control step's IS-MPC QP solve, s.
    qp_s: Vec<f64>,
    /// Each depth image's integration into the map (its points, the
    /// robot's own body left out, and the visibility check), s.
    mapping_s: Vec<f64>,
    /// Each segmentation of the map into patches after an image, s.
    segmentation_s: Vec<f64>,
    /// Each FAPA solve's time, s.
    fapa_s: Vec<f64>,
}

/// The walking robot and everything it carries.
struct Walker {
    body: WholeBody,
    sole_center: Vector2<f64>,
    sole_lift: f64,
    camera: Pinhole,
    camera_name: String,
    range: f64,
    depth: Vec<f32>,
    spheres: Vec<f64>,
    map: ElevationMap,
    patches: Patches,
    planner: FootstepSettings,
    /// How far back a footstep may go from a dead end, m.
    step_back: f64,
    goal: Vector2<f64>,
    iterations: u64,
    rng: SplitMix64,
    mpc: IsMpc,
    timing: Timing,
    schedule: Schedule,
    /// Where the schedule starts, to build it again for an adapted plan.
    resume: Resume,
    /// The single support of each footstep of the plan, s.
    singles: Vec<f64>,
    fapa: Option<FapaSettings>,
    /// The robot's mass, kg.
    mass: f64,
    /// The swing under way, as adapted: its landing moved and its end
    /// changed by FAPA.
    swing: SwingAdjust,
    state: GaitState,
    /// The footsteps of the plan being walked.
    plan: Vec<Footstep>,
    /// The soles on the ground now (or last), left and right.
    feet: [Footstep; 2],
    /// The phase being walked.
    phase: usize,
    /// The tree grown during the swing, rooted at the footstep being
    /// swung to: at the landing, its plan is the fresh one (anytime).
    growing: Option<FootstepPlanner>,
    /// Wall-clock time spent growing it, s.
    growing_s: f64,
    /// The soles where they landed, the start's first.
    walked: Vec<Footstep>,
    /// The gait's CoM and ZMP every [`PATH_STEPS`] control steps.
    com_path: Vec<Vector3<f64>>,
    zmp_path: Vec<Vector3<f64>>,
    next_image: f64,
    stopped: bool,
}

impl Walker {
    /// Walks `plan` from the schedule's start (`resume`), each swing's
    /// single support by the timing.
    fn follow(&mut self, plan: Vec<Footstep>) {
        self.singles = Schedule::singles(
            &self.resume.swing,
            &self.resume.support,
            &plan,
            &self.timing,
        );
        self.schedule = self.resume.schedule(&plan, &self.singles);
        self.plan = plan;
        self.phase = 0;
    }
}

/// The plugin: settings until the start, then the walker.
pub struct Stairs {
    settings: StairsSettings,
    seed: u64,
    walker: Option<Walker>,
    report: StairsReport,
    trees: Vec<u64>,
}

impl Plugin for Stairs {
    fn manifest() -> Manifest {
        Manifest::new("stairs")
            .description("Humanoid walking in a world of stairs: elevation map, RRT* footsteps, IS-MPC (PLANNERS.md §5).")
            .robots(1, 1)
            .settings::<StairsSettings>()
    }

    fn create(context: &CreateContext) -> Result<Self, PluginError> {
        let settings: StairsSettings = context.settings()?;
        objective(&settings.objective)?;
        Ok(Stairs {
            settings,
            seed: context.seed,
            walker: None,
            report: StairsReport::default(),
            trees: Vec::new(),
        })
    }

    fn start(&mut self, host: &mut Host<'_, '_>) -> Result<Outcome, PluginError> {
        let mut walker = self.build(host)?;
        self.observe(host, &mut walker)?;
        let plan = self.plan(&mut walker, 0)?;
        let message = format!("first footstep plan: {} footsteps", plan.len());
        walker.follow(plan);
        draw_plan(host, &walker)?;
        self.walker = Some(walker);
        Ok(Outcome::new(PlanStatus::ApproximateSolution, message))
    }

    fn step(&mut self, host: &mut Host<'_, '_>) -> Result<(), PluginError> {
        let Some(mut walker) = self.walker.take() else {
            return Ok(());
        };
        let result = self.walk(host, &mut walker);
        self.walker = Some(walker);
        result
    }

    fn end(&mut self, _host: &mut Host<'_, '_>) -> Result<Report, PluginError> {
        let r = &mut self.report;
        let mut trees: Vec<f64> = self.trees.iter().map(|&t| t as f64).collect();
        r.tree_median = quantile(&mut trees, 0.5) as u64;
        if let Some(w) = &self.walker {
            r.patches = w.patches.patches.len();
            r.patch_heights = w.patches.patches.iter().map(|p| p.height).collect();
        }
        report(&*r)
    }
}

impl Stairs {
    /// The walker from the robot as it stands.
    fn build(&self, host: &mut Host<'_, '_>) -> Result<Walker, PluginError> {
        let s = &self.settings;
        let robot = *host
            .robots()
            .first()
            .ok_or_else(|| PluginError::new("a stairs controller drives one robot"))?;
        let soles = [
            host.find_frame(robot, &s.left_sole)?,
            host.find_frame(robot, &s.right_sole)?,
        ];
        let q = host.floating_configuration(robot)?;
        let sole_center = Vector2::new(s.sole_center.0, s.sole_center.1);
        let sole = [s.sole.0, s.sole.1];
        let mut feet = [Side::Left, Side::Right].map(|side| Footstep {
            position: Vector3::zeros(),
            heading: 0.0,
            side,
            patch: 0,
            apex: 0.0,
        });
        for (k, foot) in feet.iter_mut().enumerate() {
            let pose = host.frame_pose(robot, soles[k], &q)?;
            let heading = yaw(&pose.rotation);
            let centre = pose
                * gantry_plugin_api::prelude::nalgebra::Point3::new(
                    sole_center.x,
                    sole_center.y,
                    0.0,
                );
            foot.position =
                Vector3::new(centre.x, centre.y, pose.translation.vector.z - s.sole_lift);
            foot.heading = heading;
            foot.apex = foot.position.z;
        }
        let camera = host.depth_camera(&s.camera)?;
        if camera.fov_y <= 0.0 {
            return Err(PluginError::new(format!(
                "camera `{}` is orthographic: mapping needs a perspective depth camera",
                s.camera
            )));
        }
        let mut map = ElevationMap::new(
            Vector2::new(s.map_min.0, s.map_min.1),
            Vector2::new(s.map_max.0, s.map_max.1),
            s.map_resolution,
            [s.map_heights.0, s.map_heights.1],
        );
        // The ground round the start is known (the camera does not see it).
        let middle = (feet[0].position + feet[1].position) / 2.0;
        map.set_height_where(middle.z, |p| (p - middle.xy()).norm() <= s.start_known);
        let com_now = host.center_of_mass(robot, &q)?;
        let com = com_now.position;
        let height = com.z - middle.z;
        if height <= 0.05 {
            return Err(PluginError::new(format!(
                "the CoM stands {height:.3} m over the soles: too low to walk"
            )));
        }
        let (goal, goal_height) = match s.goal[..] {
            [x, y] => (Vector2::new(x, y), None),
            [x, y, z] => (Vector2::new(x, y), Some(z)),
            _ => {
                return Err(PluginError::new(format!(
                    "`goal` takes [x, y] or [x, y, z], not {} numbers",
                    s.goal.len()
                )));
            }
        };
        let [length, width] = sole;
        let mpc_settings = MpcSettings {
            eta: (GRAVITY / height).sqrt(),
            gravity: GRAVITY,
            half_box: [
                (length / 2.0 - s.zmp_margin.0).max(0.005),
                (width / 2.0 - s.zmp_margin.1).max(0.005),
            ],
            beta: s.zmp_tracking,
            ..MpcSettings::default()
        };
        if (host.dt() - mpc_settings.delta).abs() > 1e-9 {
            return Err(PluginError::new(format!(
                "the gait runs at δ = {} s: the scene's dt is {} s",
                mpc_settings.delta,
                host.dt()
            )));
        }
        let state = GaitState {
            com,
            velocity: Vector3::zeros(),
            zmp: Vector3::new(com.x, com.y, middle.z),
        };
        let patch_settings = PatchSettings::default();
        let patches = map.patches(&patch_settings);
        Ok(Walker {
            body: WholeBody::new(host, robot, soles, q, s.damping, s.ik_iterations as usize)?,
            sole_center,
            sole_lift: s.sole_lift,
            camera: Pinhole {
                width: camera.width,
                height: camera.height,
                fov_y: camera.fov_y,
            },
            camera_name: s.camera.clone(),
            range: s.camera_range.min(camera.far),
            depth: Vec::new(),
            spheres: Vec::new(),
            map,
            patches,
            planner: FootstepSettings {
                sole,
                forward: [s.forward.0, s.forward.1],
                forward_at_step_height: s.forward_at_step_height,
                lateral: [s.lateral.0, s.lateral.1],
                turn: s.turn,
                step_height: s.step_height,
                leg_room: s.leg_room,
                knee_height: s.knee_height,
                swing_height: s.swing_height,
                clearance: s.clearance,
                objective: objective(&s.objective)?,
                goal_radius: s.goal_radius,
                goal_height,
                ..FootstepSettings::default()
            },
            step_back: s.step_back,
            goal,
            iterations: s.iterations,
            rng: SplitMix64::new(self.seed),
            mpc: IsMpc::new(mpc_settings),
            timing: Timing {
                single: s.single,
                double: s.double,
                shift: s.shift,
                swing_speed: s.swing_speed,
            },
            schedule: Schedule { phases: Vec::new() },
            // The first schedule: the weight shifted from between the feet
            // onto the left one, the right foot swinging first.
            resume: Resume {
                from: gantry_planning_kit::ismpc::middle(&feet[0], &feet[1]),
                first: s.shift,
                support: feet[0],
                swing: feet[1],
                start: 0.0,
                double: s.double,
            },
            singles: Vec::new(),
            fapa: fapa_settings(s)?,
            mass: com_now.mass,
            swing: SwingAdjust::default(),
            state,
            plan: Vec::new(),
            feet,
            phase: 0,
            growing: None,
            growing_s: 0.0,
            walked: feet.to_vec(),
            com_path: Vec::new(),
            zmp_path: Vec::new(),
            next_image: 0.0,
            stopped: false,
        })
    }

    /// One control step: map when an image is due, replan at a landing,
    /// the gait's next δ, the whole body after it.
    fn walk(&mut self, host: &mut Host<'_, '_>, w: &mut Walker) -> Result<(), PluginError> {
        if w.stopped {
            return Ok(());
        }
        let t = host.time();
        if t + 1e-9 >= w.next_image {
            self.observe(host, w)?;
        }
        // A swing that ends by the time this step's targets are for: the
        // foot is down, plan again (the schedule goes on from the landing).
        let next = t + host.dt();
        let phase = w.schedule.phases.partition_point(|p| p.end <= next + 1e-9);
        if phase != w.phase {
            let ended = w.schedule.phases[w.phase];
            w.phase = phase;
            if let Some((side, _, to)) = ended.swing {
                let k = side_index(side);
                let landed = w.plan.remove(0);
                debug_assert_eq!(landed.position, to.position);
                w.swing = SwingAdjust::default();
                w.feet[k] = landed;
                w.walked.push(landed);
                self.report.footsteps_taken += 1;
                self.replan(host, w, &ended)?;
                draw_walked(host, w)?;
            }
        }
        self.grow_next_plan(w, host.dt());
        let push = host.external_wrench(w.body.robot)?;
        self.report.largest_push = self.report.largest_push.max(push.force.norm());
        let disturbed = disturbance(&w.state, &push.force, &push.torque, w.mass);
        if self.adapt(w, t) {
            draw_plan(host, w)?;
        }
        let started = Instant::now();
        let v = match w.mpc.step(&w.state, t, &w.schedule) {
            Ok(v) => v,
            Err(e) => return self.stop(host, w, e.to_string()),
        };
        self.report
            .timing
            .qp_s
            .push(started.elapsed().as_secs_f64());
        w.state = w
            .state
            .advance_disturbed(&v, &disturbed, host.dt(), w.mpc.settings());
        if host.step_index().is_multiple_of(PATH_STEPS) {
            w.com_path.push(w.state.com);
            w.zmp_path.push(w.state.zmp);
        }
        let targets = self.targets(w, next);
        let error = w.body.track(host, &targets)?;
        self.report.max_tracking_error = self.report.max_tracking_error.max(error);
        if error > TRACKING_LIMIT {
            return self.stop(
                host,
                w,
                format!(
                    "at t = {next:.2} s the body cannot follow the gait: {}",
                    w.body.diagnosis()
                ),
            );
        }
        host.set_base_pose(w.body.robot, &w.body.base())?;
        host.set_joint_targets(w.body.robot, &w.body.q[7..])?;
        if w.plan.is_empty() && next >= w.schedule.end() + 0.5 && w.state.velocity.norm() < 0.01 {
            let between = (w.feet[0].position.xy() + w.feet[1].position.xy()) / 2.0;
            let height = (w.feet[0].position.z + w.feet[1].position.z) / 2.0;
            self.report.reached = (between - w.goal).norm() <= w.planner.goal_radius
                && w.planner
                    .goal_height
                    .is_none_or(|z| (height - z).abs() <= GOAL_HEIGHT_TOLERANCE);
            w.stopped = true;
            draw_walked(host, w)?;
            info!(
                "stairs: the walk ended after {} footsteps (goal reached: {})",
                self.report.footsteps_taken, self.report.reached
            );
        }
        Ok(())
    }

    /// FAPA before the QP at time `t`: when the gait's state is outside
    /// IS-MPC's feasibility region by less than FAPA's margin, the next
    /// footsteps (the one being swung to while early enough in the swing)
    /// and the single support under way or next are adapted. True when the
    /// plan changed.
    fn adapt(&mut self, w: &mut Walker, t: f64) -> bool {
        let Some(settings) = w.fapa else {
            return false;
        };
        let bounds = w.mpc.dcm_bounds(&w.state.zmp, t, &w.schedule);
        let margin = bounds.margin(&w.state.dcm(w.mpc.settings()));
        trace!("stairs: t = {t:.2} s, the DCM {margin:.4} m inside IS-MPC's feasibility region");
        if w.plan.is_empty() || margin >= settings.trigger {
            return false;
        }
        let started = Instant::now();
        let phase = w.schedule.phases[w.phase.min(w.schedule.phases.len() - 1)];
        // The swing to plan[0] under way (its sole's targets were set up to
        // t), or not yet started.
        let swing = phase.swing.filter(|_| t > phase.start + 1e-9);
        let (movable_from, first_move, shortest, progress) = match swing {
            None => (0, f64::INFINITY, 0.0, 0.0),
            Some((_, from, to)) => {
                let s = w.swing.progress(&phase, t);
                let (_, descent) = swing_shares(&from, &to, w.plan[0].apex + SWING_MARGIN);
                let carry_left = (1.0 - descent - s) * (phase.end - phase.start);
                let shortest = t - phase.start + FAPA_SWING_LEFT;
                if carry_left > FAPA_SWING_LEFT {
                    (0, settings.swing_speed * carry_left, shortest, s)
                } else {
                    (1, f64::INFINITY, shortest, s)
                }
            }
        };
        let situation = Situation {
            state: &w.state,
            time: t,
            resume: &w.resume,
            plan: &w.plan,
            singles: &w.singles,
            movable_from,
            first_move,
            timed_from: 0,
            shortest,
        };
        let adapted = fapa::adapt(&w.mpc, &w.planner, &w.patches, &settings, &situation);
        self.report
            .timing
            .fapa_s
            .push(started.elapsed().as_secs_f64());
        let Some(a) = adapted else {
            self.report.unadapted += 1;
            return false;
        };
        if swing.is_some() {
            if (a.singles[0] - w.singles[0]).abs() > 1e-12 {
                w.swing.retime(&phase, t, phase.start + a.singles[0]);
            }
            let shift = a.plan[0].position.xy() - w.plan[0].position.xy();
            if shift.norm() > 1e-12 {
                w.swing.shifts.push((progress, shift));
            }
        }
        w.plan = a.plan;
        w.singles = a.singles;
        w.schedule = w.resume.schedule(&w.plan, &w.singles);
        // The tree grown during the swing is rooted at the footstep as it
        // was.
        w.growing = None;
        self.report.adaptations += 1;
        true
    }

    /// Stops walking where the robot is, saying why.
    fn stop(
        &mut self,
        host: &mut Host<'_, '_>,
        w: &mut Walker,
        why: String,
    ) -> Result<(), PluginError> {
        warn!("stairs: {why}; the robot stops");
        self.report.stopped = Some(why);
        w.stopped = true;
        draw_walked(host, w)
    }

    /// After a landing ending phase `ended`: a new plan from the stance on
    /// the map as it is, the gait resumed from the landing with no jump.
    fn replan(
        &mut self,
        host: &mut Host<'_, '_>,
        w: &mut Walker,
        ended: &Phase,
    ) -> Result<(), PluginError> {
        let Some((side, _, _)) = ended.swing else {
            return Ok(());
        };
        segment(w);
        let support = w.feet[side_index(side)];
        let other = w.feet[side_index(side.other())];
        let goal = w.goal;
        let settings = w.planner.clone();
        let reaches = |plan: &[Footstep]| settings.reaches(plan, &goal);
        let grown = self.grown_plan(w, &support, &other);
        let at_goal = |f: &Footstep| settings.stands_at(f, &goal);
        if at_goal(&support) || (at_goal(&other) && w.plan.is_empty()) {
            // At the goal: only the other foot set beside, if it still can
            // be (or it just was).
            let holds = w
                .planner
                .revalidate(&w.patches, &support, &other, &mut w.plan);
            if !holds {
                w.plan.clear();
            }
        } else {
            // The rest of the plan is kept while it holds on the new map,
            // unless a new one reaches the goal or ends nearer it.
            let mut rest = std::mem::take(&mut w.plan);
            let holds = w
                .planner
                .revalidate(&w.patches, &support, &other, &mut rest);
            // The plan of the tree grown during the swing, if it holds on
            // the map as it is now; else, where the rest does not hold or
            // reach the goal, one planned now.
            let fresh = match grown {
                Some(plan) => Some(plan),
                None if holds && reaches(&rest) => None,
                None => Some(self.plan(w, side_index(side))?),
            };
            let gap = |plan: &[Footstep]| {
                plan.last()
                    .map_or(f64::INFINITY, |f| settings.steps_to(f, &goal))
            };
            // The fresh plan unless the rest is as good: it reaches the
            // goal in no more footsteps, or ends as near it.
            let better = |new: &[Footstep]| match (reaches(new), reaches(&rest)) {
                (true, true) => new.len() < rest.len(),
                (true, false) => true,
                (false, true) => false,
                (false, false) => gap(new) < gap(&rest),
            };
            w.plan = match fresh {
                Some(new) if !holds || better(&new) => new,
                _ => {
                    self.report.kept_plans += 1;
                    rest
                }
            };
        }
        w.resume = Resume {
            from: SolePose::from(&other),
            first: w.timing.double,
            support,
            swing: other,
            start: ended.end,
            double: w.timing.double,
        };
        let plan = std::mem::take(&mut w.plan);
        w.follow(plan);
        draw_plan(host, w)
    }

    /// During a swing, grows the tree rooted at the footstep being swung
    /// to (with the stance foot to swing next) by this step's share of
    /// `iterations`: the plan is refined while the robot walks, and is
    /// ready at the landing.
    fn grow_next_plan(&mut self, w: &mut Walker, dt: f64) {
        let phase = w.schedule.phases[w.phase.min(w.schedule.phases.len() - 1)];
        let Some((side, _, _)) = phase.swing else {
            return;
        };
        let Some(target) = w.plan.first().copied() else {
            return;
        };
        let started = Instant::now();
        if w.growing.is_none() {
            let stance = w.feet[side_index(side.other())];
            w.growing = FootstepPlanner::new(w.planner.clone(), &w.patches, target, stance).ok();
            w.growing_s = 0.0;
        }
        if let Some(planner) = &mut w.growing {
            let steps = ((phase.end - phase.start) / dt).round().max(1.0);
            let share = (w.iterations as f64 / steps).ceil() as u64;
            let left = w.iterations.saturating_sub(planner.iterations());
            planner.grow(&w.patches, &w.goal, share.min(left), &mut w.rng);
        }
        w.growing_s += started.elapsed().as_secs_f64();
    }

    /// The plan of the tree grown during the swing that just landed on
    /// `support`, re-checked on the map as it is now (its footsteps were
    /// checked on the maps of their time), if it holds.
    fn grown_plan(
        &mut self,
        w: &mut Walker,
        support: &Footstep,
        other: &Footstep,
    ) -> Option<Vec<Footstep>> {
        let planner = w.growing.take()?;
        let mut plan = planner.plan(&w.patches, &w.goal);
        self.record_plan(w, w.growing_s, &planner, support, &plan);
        let holds = w.planner.revalidate(&w.patches, support, other, &mut plan);
        (holds && !plan.is_empty()).then_some(plan)
    }

    /// A footstep plan from the stance (`support` stays, the other foot
    /// swings first) on the current map; from a dead end (no footstep
    /// onward), one that may step back as far as `step_back`.
    fn plan(&mut self, w: &mut Walker, support: usize) -> Result<Vec<Footstep>, PluginError> {
        let started = Instant::now();
        let mut grown = |settings: FootstepSettings| {
            let mut planner =
                FootstepPlanner::new(settings, &w.patches, w.feet[support], w.feet[1 - support])
                    .map_err(|e| PluginError::new(format!("footstep planning: {e}")))?;
            planner.grow(&w.patches, &w.goal, w.iterations, &mut w.rng);
            Ok::<_, PluginError>(planner)
        };
        let mut planner = grown(w.planner.clone())?;
        if planner.len() == 1 && w.step_back > -w.planner.forward[0] {
            let mut settings = w.planner.clone();
            settings.forward[0] = -w.step_back;
            planner = grown(settings)?;
            self.report.dead_ends += 1;
            debug!(
                "stairs: no footstep onward from {:?}; planning with steps back",
                w.feet[support].position.as_slice()
            );
        }
        let plan = planner.plan(&w.patches, &w.goal);
        let seconds = started.elapsed().as_secs_f64();
        self.record_plan(w, seconds, &planner, &w.feet[support], &plan);
        Ok(plan)
    }

    /// Counts a footstep plan made from `support` in `seconds` into the
    /// report, and logs it.
    fn record_plan(
        &mut self,
        w: &Walker,
        seconds: f64,
        planner: &FootstepPlanner,
        support: &Footstep,
        plan: &[Footstep],
    ) {
        self.report.timing.footstep_planning_s.push(seconds);
        self.trees.push(planner.len() as u64);
        self.report.footstep_plans += 1;
        debug!(
            "stairs: footstep plan from {:?}: {} footsteps ({} in the tree, {} patches)",
            support.position.as_slice(),
            plan.len(),
            planner.len(),
            w.patches.patches.len()
        );
        for f in plan {
            trace!(
                "stairs:   {:?} at ({:.3}, {:.3}, {:.3}), heading {:.3}",
                f.side, f.position.x, f.position.y, f.position.z, f.heading
            );
        }
        self.report.highest_planned = plan
            .iter()
            .map(|f| f.position.z)
            .fold(self.report.highest_planned, f64::max);
    }

    /// Takes an image into the map and segments it; draws the camera.
    fn observe(&mut self, host: &mut Host<'_, '_>, w: &mut Walker) -> Result<(), PluginError> {
        let camera = host.depth_camera(&w.camera_name)?;
        host.depth_image(&w.camera_name, &mut w.depth)?;
        // The body as the camera sees it (as executed, not as commanded).
        let seen = host.floating_configuration(w.body.robot)?;
        host.collision_spheres(w.body.robot, &seen, &mut w.spheres)?;
        let started = Instant::now();
        {
            let own = own_body(&w.spheres, SELF_PAD);
            w.map
                .integrate(&w.camera, &camera.pose, &w.depth, w.range, |p| !own(p));
        }
        self.report
            .timing
            .mapping_s
            .push(started.elapsed().as_secs_f64());
        let started = Instant::now();
        segment(w);
        self.report
            .timing
            .segmentation_s
            .push(started.elapsed().as_secs_f64());
        self.report.images += 1;
        w.next_image += self.settings.camera_period;
        if self.report.images % PATCH_DRAW_IMAGES == 1 {
            draw_patches(host, w)?;
        }
        host.draw_lines(
            "camera",
            &w.camera.frustum(&camera.pose, w.range),
            [0.6, 0.6, 0.95],
        )?;
        Ok(())
    }

    /// Where the body should be at `t`: the soles (the swinging one on its
    /// path), the gait's CoM, the base facing between the feet.
    fn targets(&self, w: &Walker, t: f64) -> Targets {
        let mut poses = w.feet.map(|f| SolePose::from(&f));
        let phase = w.schedule.phase(t);
        if let Some((side, from, to)) = phase.swing {
            let s = w.swing.progress(phase, t);
            let apex = w.plan.first().map_or(to.position.z, |f| f.apex) + SWING_MARGIN;
            poses[side_index(side)] = swing_at(&from, &to, apex, s, &w.swing.shifts);
        }
        // Facing between the soles as they are now (no jump at a landing).
        let heading = poses[0].heading + wrap_angle(poses[1].heading - poses[0].heading) / 2.0;
        let soles = poses.map(|p| sole_frame(&p, w.sole_center, w.sole_lift));
        Targets {
            soles,
            com: w.state.com,
            heading,
        }
    }
}

/// The swing sole at phase `s` ∈ [0, 1] from `from` to `to`: lifted to
/// `apex`, carried level, put down, each by a minimum-jerk profile (no
/// jump in acceleration, which the ZMP would show). The lift and the
/// descent take `LIFT_SHARE` of the phase each, the longer of the two up
/// to half as much again by its height over the other's (down a step, the
/// descent is the longer), the carry the rest. Each of FAPA's `shifts` of
/// the landing, (progress when made, displacement), is blended in by a
/// minimum-jerk profile from then to the carry's end, so that the sole's
/// path stays smooth.
fn swing_at(
    from: &SolePose,
    to: &SolePose,
    apex: f64,
    s: f64,
    shifts: &[(f64, Vector2<f64>)],
) -> SolePose {
    let (up, down) = (apex - from.position.z, apex - to.position.z);
    let (lift, descent) = swing_shares(from, to, apex);
    let carry_end = 1.0 - descent;
    let carry = smooth((s - lift) / (carry_end - lift));
    let moved: Vector2<f64> = shifts.iter().map(|(_, d)| d).sum();
    let planned = to.position.xy() - moved;
    let mut xy = from.position.xy() + (planned - from.position.xy()) * carry;
    for (since, d) in shifts {
        xy += d * smooth((s - since) / (carry_end - since).max(1e-9));
    }
    let z = if s < lift + (carry_end - lift) / 2.0 {
        from.position.z + up * smooth(s / lift)
    } else {
        to.position.z + down * smooth((1.0 - s) / descent)
    };
    SolePose {
        position: Vector3::new(xy.x, xy.y, z),
        heading: from.heading + wrap_angle(to.heading - from.heading) * carry,
    }
}

/// The minimum-jerk profile from 0 to 1 over [0, 1] (clamped outside).
fn smooth(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 + x * (6.0 * x - 15.0))
}

/// The shares of a swing from `from` to `to` over `apex` spent lifting
/// and putting the sole down (see [`swing_at`]).
fn swing_shares(from: &SolePose, to: &SolePose, apex: f64) -> (f64, f64) {
    let (up, down) = (apex - from.position.z, apex - to.position.z);
    let share = |a: f64, b: f64| LIFT_SHARE * (a / b.max(1e-9)).clamp(1.0, 1.5);
    (share(up, down), share(down, up))
}

/// FAPA's changes to the swing under way.
#[derive(Debug, Clone, Default)]
struct SwingAdjust {
    /// The landing's moves: (the swing's progress when made, displacement).
    shifts: Vec<(f64, Vector2<f64>)>,
    /// The swing's progress since its end was changed.
    warp: Option<Warp>,
}

/// A swing's progress s(t) after its end was moved at t0: the cubic from
/// (s0, its rate then) to (1, the mean rate left) at the new end t1, so the
/// sole's velocity does not jump.
#[derive(Debug, Clone, Copy)]
struct Warp {
    t0: f64,
    s0: f64,
    rate0: f64,
    t1: f64,
    rate1: f64,
}

impl Warp {
    /// s and ds/dt at `t`.
    fn at(&self, t: f64) -> (f64, f64) {
        let span = self.t1 - self.t0;
        let x = ((t - self.t0) / span).clamp(0.0, 1.0);
        let (x2, x3) = (x * x, x * x * x);
        let s = (2.0 * x3 - 3.0 * x2 + 1.0) * self.s0
            + (x3 - 2.0 * x2 + x) * span * self.rate0
            + (-2.0 * x3 + 3.0 * x2)
            + (x3 - x2) * span * self.rate1;
        let rate = ((6.0 * x2 - 6.0 * x) * self.s0
            + (3.0 * x2 - 4.0 * x + 1.0) * span * self.rate0
            + (-6.0 * x2 + 6.0 * x)
            + (3.0 * x2 - 2.0 * x) * span * self.rate1)
            / span;
        (s.clamp(0.0, 1.0), rate)
    }
}

impl SwingAdjust {
    /// The swing's progress and its rate at `t` in `phase`.
    fn progress_and_rate(&self, phase: &Phase, t: f64) -> (f64, f64) {
        match &self.warp {
            Some(w) => w.at(t),
            None => {
                let d = phase.end - phase.start;
                (((t - phase.start) / d).clamp(0.0, 1.0), 1.0 / d)
            }
        }
    }

    /// The swing's progress at `t` in `phase`.
    fn progress(&self, phase: &Phase, t: f64) -> f64 {
        self.progress_and_rate(phase, t).0
    }

    /// The swing of `phase` ends at `end` instead, from `t` on.
    fn retime(&mut self, phase: &Phase, t: f64, end: f64) {
        let (s0, rate0) = self.progress_and_rate(phase, t);
        self.warp = Some(Warp {
            t0: t,
            s0,
            rate0,
            t1: end,
            rate1: (1.0 - s0) / (end - t),
        });
    }
}

/// FAPA's settings from the plugin's (`None`: off).
fn fapa_settings(s: &StairsSettings) -> Result<Option<FapaSettings>, PluginError> {
    let patch = match s.fapa.as_str() {
        "off" => return Ok(None),
        "fixed" => PatchChoice::Fixed,
        "variable" => PatchChoice::Variable,
        other => {
            return Err(PluginError::new(format!(
                "`fapa` is off, fixed or variable, not `{other}`"
            )));
        }
    };
    Ok(Some(FapaSettings {
        patch,
        footsteps: s.fapa_footsteps as usize,
        single_min: s.fapa_single_min,
        timing_weight: s.fapa_timing_weight,
        swing_speed: s.swing_speed,
        ..FapaSettings::default()
    }))
}

/// The sole frame's pose for a sole centred at `pose` (the frame sits
/// `centre` behind the rectangle's centre, `lift` over the surface).
fn sole_frame(pose: &SolePose, centre: Vector2<f64>, lift: f64) -> Isometry3<f64> {
    let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), pose.heading);
    let offset = rotation * Vector3::new(centre.x, centre.y, 0.0);
    let p = pose.position - offset + Vector3::new(0.0, 0.0, lift);
    Isometry3::from_parts(Translation3::from(p), rotation)
}

/// The map's patches, the cells under and round the soles on the ground
/// held at their heights first (the robot knows where it stands; the
/// camera cannot see under its feet).
fn segment(w: &mut Walker) {
    let grow = KNOWN_ROUND_SOLES * w.map.resolution();
    let half = Vector2::new(w.planner.sole[0], w.planner.sole[1]) / 2.0 + Vector2::repeat(grow);
    for f in &w.feet {
        let (lo, hi) = f.sole_bounds(w.planner.sole, grow);
        let to_local = Rotation2::new(-f.heading);
        w.map.set_height_over(&lo, &hi, f.position.z, |p| {
            let local = to_local * (p - f.position.xy());
            local.x.abs() <= half.x && local.y.abs() <= half.y
        });
    }
    w.patches = w.map.patches(&PatchSettings::default());
}

/// Draws the map's patches: a segment along every run of border cells in
/// a row, at the patch's height.
fn draw_patches(host: &mut Host<'_, '_>, w: &Walker) -> Result<(), PluginError> {
    let half = w.map.resolution() / 2.0;
    let mut lines: Vec<(Vector3<f64>, Vector3<f64>)> = Vec::new();
    for (k, patch) in w.patches.patches.iter().enumerate() {
        let z = patch.height + 0.001;
        // The border cells come row by row: neighbours in a row are one
        // segment.
        for c in w.patches.outline(k) {
            let (from, to) = (c.x - half, c.x + half);
            match lines.last_mut() {
                Some((a, b)) if a.y == c.y && a.z == z && (b.x - from).abs() < 1e-9 => b.x = to,
                _ => lines.push((Vector3::new(from, c.y, z), Vector3::new(to, c.y, z))),
            }
        }
    }
    host.draw_lines("patches", &lines, [0.9, 0.6, 0.1])?;
    Ok(())
}

/// Draws the footsteps planned ahead.
fn draw_plan(host: &mut Host<'_, '_>, w: &Walker) -> Result<(), PluginError> {
    host.draw_lines(
        "footsteps",
        &sole_outlines(&w.plan, w.planner.sole),
        [0.2, 0.7, 0.3],
    )?;
    Ok(())
}

/// Draws what has been walked: the soles where they landed, and the
/// gait's CoM and ZMP paths (IS-MPC's, which the whole body follows).
fn draw_walked(host: &mut Host<'_, '_>, w: &Walker) -> Result<(), PluginError> {
    host.draw_lines(
        "walked footsteps",
        &sole_outlines(&w.walked, w.planner.sole),
        [0.2, 0.4, 0.9],
    )?;
    let path = |points: &[Vector3<f64>]| -> Vec<(Vector3<f64>, Vector3<f64>)> {
        points.windows(2).map(|p| (p[0], p[1])).collect()
    };
    host.draw_lines("CoM", &path(&w.com_path), [0.9, 0.2, 0.2])?;
    host.draw_lines("ZMP", &path(&w.zmp_path), [0.8, 0.2, 0.8])?;
    Ok(())
}

/// The outlines of `steps`' soles, just over the patches they stand on.
fn sole_outlines(steps: &[Footstep], sole: [f64; 2]) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let mut lines = Vec::with_capacity(4 * steps.len());
    for f in steps {
        let c = f.corners(sole, 0.0);
        let z = f.position.z + 0.002;
        for k in 0..4 {
            let (a, b) = (c[k], c[(k + 1) % 4]);
            lines.push((Vector3::new(a.x, a.y, z), Vector3::new(b.x, b.y, z)));
        }
    }
    lines
}

/// The index of a side in `[left, right]`.
fn side_index(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}

/// The objective named `name`.
fn objective(name: &str) -> Result<Objective, PluginError> {
    match name {
        "steps" => Ok(Objective::Steps),
        "height" => Ok(Objective::HeightVariation),
        "clearance" => Ok(Objective::Clearance),
        other => Err(PluginError::new(format!(
            "`objective` is steps, height or clearance, not `{other}`"
        ))),
    }
}

/// The heading (rotation about the vertical) of a rotation.
fn yaw(r: &UnitQuaternion<f64>) -> f64 {
    let x = r * Vector3::x();
    x.y.atan2(x.x)
}

/// The `q` quantile of `v` (sorting it; 0.5 the median, 1 the largest),
/// 0 when empty.
fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

export_plugin!(Stairs);
