//! The stable ABI between the Gantry host and its plugins.
//!
//! What each host call does is documented once, on the SDK's
//! [`Host`](crate::sdk::Host) (the README's table is made from those
//! docs); the docs here say what crosses the boundary.
//!
//! Everything in this module crosses the dynamic-library boundary, so every
//! type is `#[repr(C)]` (or `#[repr(u8)]`), derives [`StableAbi`] and uses
//! abi_stable's `R*` containers instead of `std` ones. Plugin authors do not
//! use this module directly: the safe SDK in [`crate::sdk`] wraps it.
//!
//! # Evolving the ABI
//!
//! * [`PluginModule`] is a prefix type: functions may be appended after the
//!   one marked `#[sabi(last_prefix_field)]` in a patch version; the host
//!   reads appended ones as `Option`s (`missing_field(option)`), so older
//!   plugins that lack them still load. New per-plugin declarations are
//!   added that way too (a new function), since [`PluginInfo`] itself is a
//!   plain `#[repr(C)]` struct.
//! * [`HostApi`] and [`PluginInstance`] are `#[sabi_trait]` objects whose
//!   vtables are prefix types too: methods may be appended after the one
//!   marked `#[sabi(last_prefix_field)]`, and each appended method must have
//!   a default body, which runs when the other side was built without it.
//! * Anything else (reordering, changing a field's type, a new enum variant)
//!   is a breaking change and requires a new minor (0.x) version, which
//!   abi_stable then refuses to load against the old one.

// `#[sabi_trait]` expands to impls inside a generated constant.
#![allow(non_local_definitions)]

use abi_stable::{
    StableAbi, declare_root_module_statics,
    library::RootModule,
    package_version_strings, sabi_trait,
    sabi_types::{RMut, VersionStrings},
    std_types::{RBox, ROption, RResult, RSlice, RSliceMut, RStr, RString, RVec},
};

/// A robot in the scene, as seen by the plugins it is assigned to.
#[repr(transparent)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RobotId(pub u32);

/// A link frame of a robot, from [`HostApi::find_frame`].
#[repr(transparent)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FrameId(pub u32);

/// A robot's centre of mass.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq)]
pub struct CenterOfMass {
    /// World position, m.
    pub position: [f64; 3],
    /// Total mass, kg.
    pub mass: f64,
}

/// What kind of scene object an [`ObjectRef`] points to.
#[repr(u8)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ObjectKind {
    /// A robot (its base frame).
    Robot,
    /// A static or moving obstacle.
    Obstacle,
    /// A path object (6D control points).
    Path,
}

/// A handle on any named scene object.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ObjectRef {
    /// The object's kind.
    pub kind: ObjectKind,
    /// Index among the objects of that kind, in scene order.
    pub index: u32,
}

/// A rigid transform: position in metres and a unit quaternion `[x, y, z, w]`.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Translation `[x, y, z]` in metres.
    pub position: [f64; 3],
    /// Rotation as a unit quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
}

/// The type of a robot joint.
#[repr(u8)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JointKind {
    /// Rotation about an axis, within limits.
    Revolute,
    /// Rotation about an axis, unbounded.
    Continuous,
    /// Translation along an axis.
    Prismatic,
}

/// Limits of one actuated joint, in SI units (rad or m).
#[repr(C)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// The joint's type.
    pub kind: JointKind,
    /// Lowest position (`-inf` for continuous joints).
    pub lower: f64,
    /// Highest position (`+inf` for continuous joints).
    pub upper: f64,
    /// Largest speed magnitude (`+inf` when the model gives none).
    pub velocity: f64,
    /// Largest effort magnitude, N·m or N (`+inf` when the model gives none).
    pub effort: f64,
}

/// Why a host API call failed.
#[repr(u8)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HostErrorKind {
    /// The robot or object handle does not exist.
    UnknownObject,
    /// The robot exists but is not assigned to the calling plugin instance.
    NotAssigned,
    /// A slice had the wrong length.
    SizeMismatch,
    /// A value was NaN, infinite or outside its limits.
    InvalidValue,
}

/// An error returned by a host API call.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct HostError {
    /// The category of the failure.
    pub kind: HostErrorKind,
    /// A human-readable explanation naming the object and the value.
    pub message: RString,
}

/// The value of a plugin parameter.
#[repr(u8)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// A real number.
    Number(f64),
    /// A whole number.
    Integer(i64),
    /// A flag.
    Bool(bool),
    /// A string.
    Text(RString),
    /// A list of real numbers.
    Numbers(RVec<f64>),
}

/// A parameter a plugin declares: name, documentation, default and range.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct ParamSpec {
    /// The parameter's key in the scene's `[controller.parameters]` table.
    pub name: RString,
    /// One line saying what it does and in what unit.
    pub doc: RString,
    /// The value used when the scene does not set it; also fixes its type.
    pub default: ParamValue,
    /// Smallest allowed value (numbers and integers; every element of a list).
    pub min: f64,
    /// Largest allowed value (numbers and integers; every element of a list).
    pub max: f64,
}

/// A parameter value given to a plugin instance.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct Param {
    /// The parameter's name.
    pub name: RString,
    /// Its value (from the scene, or the declared default).
    pub value: ParamValue,
}

/// What a plugin library declares about itself when loaded.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct PluginInfo {
    /// The name scenes use to pick this plugin (`plugin = "..."`).
    pub name: RString,
    /// The plugin's own version.
    pub version: RString,
    /// The `gantry-plugin-api` version the plugin was built against.
    pub api_version: RString,
    /// One paragraph saying what the plugin does.
    pub description: RString,
    /// The parameters it accepts.
    pub parameters: RVec<ParamSpec>,
    /// Step priority used when the scene does not set one (lower steps first).
    pub default_priority: i32,
    /// Fewest robots one instance can drive (a capability the host checks).
    pub min_robots: u32,
    /// Most robots one instance can drive (`u32::MAX`: any number).
    pub max_robots: u32,
}

/// Everything a plugin instance is created with.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct InstanceConfig {
    /// The instance's name in the scene (`[[controller]] name`).
    pub instance_name: RString,
    /// The seed this instance must draw all its randomness from.
    pub seed: u64,
    /// Every declared parameter, with the scene's value or the default.
    pub parameters: RVec<Param>,
}

/// Outcome of offline planning, modelled on OMPL's `PlannerStatus`.
#[repr(u8)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PlanStatus {
    /// The plugin plans nothing offline and is ready to step.
    Ready,
    /// A plan that meets the goal exactly.
    ExactSolution,
    /// A plan that gets close to the goal but does not meet it.
    ApproximateSolution,
    /// The time budget ran out before a plan was found.
    Timeout,
    /// The start state is invalid (in collision, out of limits, off the task).
    InvalidStart,
    /// The goal is invalid or unreachable by construction.
    InvalidGoal,
    /// The problem was proven to have no solution.
    Infeasible,
    /// The planner failed unexpectedly.
    Crashed,
}

impl PlanStatus {
    /// Whether the plugin can go on to the online phase with this status.
    pub fn is_success(self) -> bool {
        matches!(
            self,
            PlanStatus::Ready | PlanStatus::ExactSolution | PlanStatus::ApproximateSolution
        )
    }

    /// The status as a snake_case word, as written in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            PlanStatus::Ready => "ready",
            PlanStatus::ExactSolution => "exact_solution",
            PlanStatus::ApproximateSolution => "approximate_solution",
            PlanStatus::Timeout => "timeout",
            PlanStatus::InvalidStart => "invalid_start",
            PlanStatus::InvalidGoal => "invalid_goal",
            PlanStatus::Infeasible => "infeasible",
            PlanStatus::Crashed => "crashed",
        }
    }
}

/// Status and explanation returned by the offline phase.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct PlanOutcome {
    /// How planning ended.
    pub status: PlanStatus,
    /// A short explanation (may be empty).
    pub message: RString,
}

/// The time the host grants for one call.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    /// Wall-clock seconds the call may take; [`HostApi::should_stop`] turns
    /// true once they are spent.
    pub seconds: f64,
}

/// Severity of a log record, as in the `log` crate.
#[repr(u8)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LogLevel {
    /// Logging disabled.
    Off,
    /// Errors.
    Error,
    /// Warnings.
    Warn,
    /// Information.
    Info,
    /// Debugging detail.
    Debug,
    /// Very verbose detail.
    Trace,
}

impl LogLevel {
    /// The level matching a `log` filter.
    pub fn from_filter(filter: log::LevelFilter) -> Self {
        match filter {
            log::LevelFilter::Off => LogLevel::Off,
            log::LevelFilter::Error => LogLevel::Error,
            log::LevelFilter::Warn => LogLevel::Warn,
            log::LevelFilter::Info => LogLevel::Info,
            log::LevelFilter::Debug => LogLevel::Debug,
            log::LevelFilter::Trace => LogLevel::Trace,
        }
    }

    /// The `log` filter matching this level.
    pub fn to_filter(self) -> log::LevelFilter {
        match self {
            LogLevel::Off => log::LevelFilter::Off,
            LogLevel::Error => log::LevelFilter::Error,
            LogLevel::Warn => log::LevelFilter::Warn,
            LogLevel::Info => log::LevelFilter::Info,
            LogLevel::Debug => log::LevelFilter::Debug,
            LogLevel::Trace => log::LevelFilter::Trace,
        }
    }
}

/// Where a plugin's `log` records go: a function of the host's.
#[repr(C)]
#[derive(StableAbi, Clone, Copy)]
pub struct LogSink {
    /// Called for each record: level, target (module path), message.
    pub log: extern "C" fn(LogLevel, RStr<'_>, RStr<'_>),
    /// Records above this level are dropped inside the plugin.
    pub max_level: LogLevel,
}

/// The host's services, handed to a plugin instance in every message.
///
/// All calls are cheap and allocation-free unless they return a vector.
/// Robot handles come from [`HostApi::robots`] (the robots assigned to the
/// calling instance) or [`HostApi::find_object`].
#[sabi_trait]
pub trait HostApi {
    /// [`Host::time`](crate::sdk::Host::time), across the boundary.
    fn time(&self) -> f64;

    /// [`Host::dt`](crate::sdk::Host::dt), across the boundary.
    fn dt(&self) -> f64;

    /// [`Host::step_index`](crate::sdk::Host::step_index), across the boundary.
    fn step_index(&self) -> u64;

    /// [`Host::duration`](crate::sdk::Host::duration), across the boundary.
    fn duration(&self) -> f64;

    /// [`Host::should_stop`](crate::sdk::Host::should_stop), across the boundary.
    fn should_stop(&self) -> bool;

    /// [`Host::remaining_budget`](crate::sdk::Host::remaining_budget), across the boundary.
    fn remaining_budget(&self) -> f64;

    /// [`Host::robots`](crate::sdk::Host::robots), across the boundary.
    fn robots(&self) -> RVec<RobotId>;

    /// [`Host::find_object`](crate::sdk::Host::find_object), across the boundary.
    fn find_object(&self, name: RStr<'_>) -> ROption<ObjectRef>;

    /// [`Host::object_name`](crate::sdk::Host::object_name), across the boundary.
    fn object_name(&self, object: ObjectRef) -> RResult<RString, HostError>;

    /// [`Host::object_pose`](crate::sdk::Host::object_pose), across the boundary.
    fn object_pose(&self, object: ObjectRef, time: f64) -> RResult<Pose, HostError>;

    /// [`Host::path_pose`](crate::sdk::Host::path_pose), across the boundary.
    fn path_pose(&self, path: ObjectRef, s: f64) -> RResult<Pose, HostError>;

    /// [`Host::joint_names`](crate::sdk::Host::joint_names), across the boundary.
    fn joint_names(&self, robot: RobotId) -> RResult<RVec<RString>, HostError>;

    /// [`Host::joint_limits`](crate::sdk::Host::joint_limits), across the boundary.
    fn joint_limits(&self, robot: RobotId) -> RResult<RVec<JointLimits>, HostError>;

    /// [`Host::joint_positions`](crate::sdk::Host::joint_positions), across the boundary.
    fn joint_positions(&self, robot: RobotId, out: RSliceMut<'_, f64>) -> RResult<(), HostError>;

    /// [`Host::joint_velocities`](crate::sdk::Host::joint_velocities), across the boundary.
    fn joint_velocities(&self, robot: RobotId, out: RSliceMut<'_, f64>) -> RResult<(), HostError>;

    /// [`Host::joint_targets`](crate::sdk::Host::joint_targets), across the boundary.
    fn joint_targets(&self, robot: RobotId, out: RSliceMut<'_, f64>) -> RResult<(), HostError>;

    /// [`Host::set_joint_targets`](crate::sdk::Host::set_joint_targets), across the boundary.
    fn set_joint_targets(
        &mut self,
        robot: RobotId,
        targets: RSlice<'_, f64>,
    ) -> RResult<(), HostError>;

    /// [`Host::find_frame`](crate::sdk::Host::find_frame), across the boundary.
    fn find_frame(&self, robot: RobotId, link: RStr<'_>) -> RResult<FrameId, HostError>;

    /// [`Host::frame_pose`](crate::sdk::Host::frame_pose), across the boundary.
    fn frame_pose(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        q: RSlice<'_, f64>,
    ) -> RResult<Pose, HostError>;

    /// [`Host::frame_jacobian`](crate::sdk::Host::frame_jacobian), across the boundary.
    fn frame_jacobian(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        q: RSlice<'_, f64>,
        out: RSliceMut<'_, f64>,
    ) -> RResult<(), HostError>;

    /// [`Host::frame_jacobian_derivative`](crate::sdk::Host::frame_jacobian_derivative), across the boundary.
    fn frame_jacobian_derivative(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        q: RSlice<'_, f64>,
        qd: RSlice<'_, f64>,
        out: RSliceMut<'_, f64>,
    ) -> RResult<(), HostError>;

    /// [`Host::center_of_mass`](crate::sdk::Host::center_of_mass), across the boundary.
    fn center_of_mass(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        jacobian: RSliceMut<'_, f64>,
    ) -> RResult<CenterOfMass, HostError>;

    /// [`Host::inverse_dynamics`](crate::sdk::Host::inverse_dynamics), across the boundary.
    fn inverse_dynamics(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        qd: RSlice<'_, f64>,
        qdd: RSlice<'_, f64>,
        tau: RSliceMut<'_, f64>,
    ) -> RResult<(), HostError>;

    /// [`Host::mass_matrix`](crate::sdk::Host::mass_matrix), across the boundary.
    #[sabi(last_prefix_field)]
    fn mass_matrix(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        out: RSliceMut<'_, f64>,
    ) -> RResult<(), HostError>;

    // Calculation modules added after the kinematics (optional in the
    // prefix layout: a host without them answers with a panic the plugin's
    // guard turns into an error).

    /// [`Host::in_collision`](crate::sdk::Host::in_collision), across the boundary.
    fn in_collision(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        time: f64,
    ) -> RResult<bool, HostError>;

    /// [`Host::min_distance`](crate::sdk::Host::min_distance), across the boundary.
    fn min_distance(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        time: f64,
    ) -> RResult<ROption<Proximity>, HostError>;

    /// [`Host::motion_valid`](crate::sdk::Host::motion_valid), across the boundary.
    fn motion_valid(
        &mut self,
        robot: RobotId,
        from: RSlice<'_, f64>,
        to: RSlice<'_, f64>,
        resolution: f64,
        time: f64,
    ) -> RResult<bool, HostError>;

    /// [`Host::plan_motion`](crate::sdk::Host::plan_motion), across the boundary.
    fn plan_motion(
        &mut self,
        robot: RobotId,
        start: RSlice<'_, f64>,
        goal: RSlice<'_, f64>,
        settings: MotionPlanSettings,
    ) -> RResult<PlannedPath, HostError>;

    /// [`Host::inverse_kinematics`](crate::sdk::Host::inverse_kinematics), across the boundary.
    fn inverse_kinematics(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        request: IkRequest,
        q0: RSlice<'_, f64>,
    ) -> RResult<IkReply, HostError>;

    // Dynamics, added after the calculation modules (optional in the prefix
    // layout, as above).

    /// [`Host::set_joint_velocity_targets`](crate::sdk::Host::set_joint_velocity_targets), across the boundary.
    fn set_joint_velocity_targets(
        &mut self,
        robot: RobotId,
        targets: RSlice<'_, f64>,
    ) -> RResult<(), HostError>;

    /// [`Host::joint_efforts`](crate::sdk::Host::joint_efforts), across the boundary.
    fn joint_efforts(&self, robot: RobotId, out: RSliceMut<'_, f64>) -> RResult<(), HostError>;

    /// [`Host::record_value`](crate::sdk::Host::record_value), across the boundary.
    fn record_value(&mut self, name: RStr<'_>, value: f64) -> RResult<(), HostError>;

    // Sensors (scene `[[sensor]]` objects), added after the dynamics.

    /// [`Host::depth_image`](crate::sdk::Host::depth_image), across the boundary.
    fn depth_image(
        &mut self,
        sensor: RStr<'_>,
        out: &mut RVec<f32>,
    ) -> RResult<ImageSize, HostError>;

    /// [`Host::point_cloud`](crate::sdk::Host::point_cloud), across the boundary.
    fn point_cloud(&mut self, sensor: RStr<'_>, out: &mut RVec<f64>) -> RResult<u32, HostError>;

    /// [`Host::proximity`](crate::sdk::Host::proximity), across the boundary.
    fn proximity(&mut self, sensor: RStr<'_>) -> RResult<ROption<SensorDetection>, HostError>;

    /// [`Host::force_torque`](crate::sdk::Host::force_torque), across the boundary.
    fn force_torque(&mut self, sensor: RStr<'_>) -> RResult<Wrench, HostError>;

    /// [`Host::draw_lines`](crate::sdk::Host::draw_lines), across the boundary.
    fn draw_lines(
        &mut self,
        name: RStr<'_>,
        segments: RSlice<'_, f64>,
        rgb: Rgb,
    ) -> RResult<(), HostError>;

    /// [`Host::set_base_pose`](crate::sdk::Host::set_base_pose), across the boundary.
    fn set_base_pose(&mut self, robot: RobotId, pose: Pose) -> RResult<(), HostError>;

    /// [`Host::share_plan`](crate::sdk::Host::share_plan), across the boundary.
    fn share_plan(
        &mut self,
        robot: RobotId,
        times: RSlice<'_, f64>,
        positions: RSlice<'_, f64>,
    ) -> RResult<(), HostError>;

    /// [`Host::group_clearance`](crate::sdk::Host::group_clearance), across the boundary.
    fn group_clearance(
        &mut self,
        robots: RSlice<'_, RobotId>,
        q: RSlice<'_, f64>,
        time: f64,
    ) -> RResult<f64, HostError>;

    /// [`HostApi::plan_motion`] that also stops after `max_iterations`
    /// samples (0: no iteration limit) and says what ended the search
    /// (added in 0.1.1).
    fn plan_motion_limited(
        &mut self,
        robot: RobotId,
        start: RSlice<'_, f64>,
        goal: RSlice<'_, f64>,
        settings: MotionPlanSettings,
        max_iterations: u64,
    ) -> RResult<LimitedPlan, HostError>;

    /// [`Host::motion_clear`](crate::sdk::Host::motion_clear), across the boundary.
    fn motion_clear(
        &mut self,
        robot: RobotId,
        from: RSlice<'_, f64>,
        to: RSlice<'_, f64>,
        margin: f64,
        time: f64,
    ) -> RResult<bool, HostError>;

    /// [`Host::set_joint_trajectory_point`](crate::sdk::Host::set_joint_trajectory_point), across the boundary.
    fn set_joint_trajectory_point(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        qd: RSlice<'_, f64>,
        tau: RSlice<'_, f64>,
    ) -> RResult<(), HostError>;

    /// [`Host::contact_wrench`](crate::sdk::Host::contact_wrench), across the boundary.
    fn contact_wrench(&mut self, robot: RobotId, frame: FrameId) -> RResult<Wrench, HostError>;

    /// [`Host::center_of_pressure`](crate::sdk::Host::center_of_pressure), across the boundary.
    fn center_of_pressure(&mut self, robot: RobotId) -> RResult<ROption<[f64; 3]>, HostError>;

    /// [`Host::depth_camera`](crate::sdk::Host::depth_camera), across the boundary.
    fn depth_camera(&mut self, sensor: RStr<'_>) -> RResult<DepthCameraInfo, HostError>;

    /// [`Host::collision_spheres`](crate::sdk::Host::collision_spheres), across the boundary.
    fn collision_spheres(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        out: &mut RVec<f64>,
    ) -> RResult<u32, HostError>;

    /// [`Host::draw_voxels`](crate::sdk::Host::draw_voxels), across the boundary.
    fn draw_voxels(
        &mut self,
        name: RStr<'_>,
        centres: RSlice<'_, f64>,
        size: f64,
        color: Rgb,
    ) -> RResult<(), HostError>;

    /// [`Host::external_wrench`](crate::sdk::Host::external_wrench), across the boundary.
    fn external_wrench(&mut self, robot: RobotId) -> RResult<Wrench, HostError>;
}

/// A colour, each channel from 0 to 1.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq)]
pub struct Rgb {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
}

/// A force and a torque, N and N·m.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Force.
    pub force: [f64; 3],
    /// Torque about the sensor origin.
    pub torque: [f64; 3],
}

/// A depth camera as it is now: where it is and how it images.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq)]
pub struct DepthCameraInfo {
    /// The camera's optical frame in the world (+z forward, x right, y
    /// down).
    pub pose: Pose,
    /// Image columns.
    pub width: u32,
    /// Image rows.
    pub height: u32,
    /// Vertical field of view of a perspective camera, rad (0 for an
    /// orthographic one).
    pub fov_y: f64,
    /// Height of the area an orthographic camera images, m (0 for a
    /// perspective one).
    pub ortho_height: f64,
    /// Nearest depth seen, m.
    pub near: f64,
    /// Farthest depth seen, m.
    pub far: f64,
}

/// The size of a depth image, pixels.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageSize {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
}

/// What a proximity sensor detects.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct SensorDetection {
    /// Distance from the sensor to the detected point, m.
    pub distance: f64,
    /// The detected point, world frame, m.
    pub point: [f64; 3],
    /// The detected object: `robot/link` or the obstacle's name.
    pub object: RString,
}

/// The closest pair between a robot and the obstacles.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct Proximity {
    /// Distance, m (0 when touching).
    pub distance: f64,
    /// The robot link.
    pub link: RString,
    /// The obstacle.
    pub obstacle: RString,
    /// The closest point on the link, world frame.
    pub link_point: [f64; 3],
    /// The closest point on the obstacle, world frame.
    pub obstacle_point: [f64; 3],
}

/// The host's built-in sampling planners.
#[repr(u8)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BuiltinPlanner {
    /// RRT with a 5 % goal bias.
    Rrt,
    /// RRT-Connect.
    RrtConnect,
    /// Probabilistic roadmap (single query).
    Prm,
    /// RRT* (uses its whole time limit).
    RrtStar,
}

/// How [`HostApi::plan_motion`] plans.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq)]
pub struct MotionPlanSettings {
    /// The planner.
    pub planner: BuiltinPlanner,
    /// Wall-clock limit, s.
    pub time_limit: f64,
    /// Longest extension (max joint change), rad or m.
    pub range: f64,
    /// Edge-check resolution (max joint change), rad or m.
    pub resolution: f64,
    /// Sampler seed.
    pub seed: u64,
    /// Simulation time at which moving obstacles are taken, s.
    pub time: f64,
}

/// A planned path and how it was found.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct PlannedPath {
    /// OMPL-style status.
    pub status: PlanStatus,
    /// Waypoints, start to goal, one row of n joint values each (empty
    /// without a solution).
    pub waypoints: RVec<f64>,
    /// Configurations checked for collision.
    pub collision_checks: u64,
    /// Wall time, s.
    pub seconds: f64,
}

/// What ended a built-in planner's search.
#[repr(u8)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PlanStop {
    /// It stopped by itself: found a path, or refused the start or goal.
    Finished,
    /// Its time limit (or the message's budget) ran out.
    TimeLimit,
    /// Its iteration limit was reached.
    IterationLimit,
    /// The user stopped the run.
    Cancelled,
}

impl PlanStop {
    /// The reason as reports spell it.
    pub fn as_str(self) -> &'static str {
        match self {
            PlanStop::Finished => "finished",
            PlanStop::TimeLimit => "time_limit",
            PlanStop::IterationLimit => "iteration_limit",
            PlanStop::Cancelled => "cancelled",
        }
    }
}

/// A planned path, its iterations and what ended the search, from
/// [`HostApi::plan_motion_limited`].
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct LimitedPlan {
    /// The path and how it was found.
    pub path: PlannedPath,
    /// Samples drawn.
    pub iterations: u64,
    /// What ended the search.
    pub stopped_by: PlanStop,
}

/// What an IK target asks of the frame.
#[repr(u8)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum IkGoalKind {
    /// The target's position only.
    Position,
    /// The target's orientation only.
    Orientation,
    /// Both.
    Pose,
}

/// What [`HostApi::inverse_kinematics`] solves for.
#[repr(C)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq)]
pub struct IkRequest {
    /// The world pose the frame should reach.
    pub target: Pose,
    /// Which part of it: position, orientation or both.
    pub goal: IkGoalKind,
    /// Extra attempts from random configurations when one fails.
    pub restarts: u32,
    /// Seed of those configurations.
    pub seed: u64,
}

/// How an IK solve ended.
#[repr(u8)]
#[derive(StableAbi, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum IkOutcome {
    /// The target is met within tolerance.
    Converged,
    /// No more progress, with joints at their limits in the way.
    LimitBound,
    /// No more progress (a singularity, or an unreachable target).
    Stalled,
    /// The iteration budget ran out while still progressing.
    MaxIterations,
}

/// The result of [`HostApi::inverse_kinematics`].
#[repr(C)]
#[derive(StableAbi, Debug, Clone, PartialEq)]
pub struct IkReply {
    /// The joint positions reached (inside the limits).
    pub q: RVec<f64>,
    /// How it ended.
    pub outcome: IkOutcome,
    /// The remaining error, m or rad.
    pub error: f64,
    /// Iterations used.
    pub iterations: u32,
}

/// A borrowed host API object, as passed to each plugin message.
pub type HostRef<'a> = HostApi_TO<'a, RMut<'a, ()>>;

/// One plugin instance: the messages of the lifecycle, host to plugin.
///
/// Errors are plain messages; the host prefixes them with the plugin and
/// instance name.
#[sabi_trait]
pub trait PluginInstance {
    /// The scene is loaded and the instance's robots are assigned.
    fn scene_loaded(&mut self, host: HostRef<'_>) -> RResult<(), RString>;

    /// The simulation is about to start: plan offline within `budget`.
    fn start(&mut self, host: HostRef<'_>, budget: Budget) -> RResult<PlanOutcome, RString>;

    /// One simulation step: read state, write joint targets.
    fn step(&mut self, host: HostRef<'_>) -> RResult<(), RString>;

    /// The simulation has ended: return the report as a JSON object.
    fn end(&mut self, host: HostRef<'_>) -> RResult<RString, RString>;

    /// Free resources; no other message follows.
    #[sabi(last_prefix_field)]
    fn cleanup(&mut self) -> RResult<(), RString>;
}

/// An owned plugin instance created by a plugin library.
pub type PluginInstanceBox = PluginInstance_TO<'static, RBox<()>>;

/// The root module every plugin library exports (via `export_plugin!`).
#[repr(C)]
#[derive(StableAbi)]
#[sabi(kind(Prefix(prefix_ref = PluginModuleRef)))]
#[sabi(missing_field(option))]
pub struct PluginModule {
    /// Returns what the plugin declares about itself.
    pub info: extern "C" fn() -> RResult<PluginInfo, RString>,
    /// Routes the plugin's `log` records to the host.
    pub set_log_sink: extern "C" fn(LogSink),
    /// Creates an instance for one `[[controller]]` of a scene.
    #[sabi(last_prefix_field)]
    pub create: extern "C" fn(InstanceConfig) -> RResult<PluginInstanceBox, RString>,
}

impl RootModule for PluginModuleRef {
    declare_root_module_statics! {PluginModuleRef}
    const BASE_NAME: &'static str = "gantry_plugin";
    const NAME: &'static str = "gantry_plugin";
    const VERSION_STRINGS: VersionStrings = package_version_strings!();
}
