//! The scene file format (TOML), as written by users.
//!
//! These types mirror the file one to one; [`super::load`] validates them and
//! resolves file references into a [`super::Scene`]. Unknown keys are errors,
//! so a typo is reported with its line and column instead of being ignored.
//! `scenes/README.md` documents the format with examples.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use toml::Spanned;

use super::urdf::JointOverride;

/// A whole scene file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Simulation settings (all optional).
    #[serde(default)]
    pub simulation: SimulationSpec,
    /// The robots, each loaded from a URDF file.
    #[serde(default)]
    pub robot: Vec<Spanned<RobotSpec>>,
    /// Plugin instances and the robots each one controls.
    #[serde(default)]
    pub controller: Vec<Spanned<ControllerSpec>>,
    /// Static and moving obstacles.
    #[serde(default)]
    pub obstacle: Vec<Spanned<ObstacleSpec>>,
    /// Path objects (6D control points).
    #[serde(default)]
    pub path: Vec<Spanned<PathSpec>>,
    /// `[[sensor]]` entries.
    #[serde(default)]
    pub sensor: Vec<Spanned<SensorSpec>>,
    /// `[[task_check]]` entries: tasks the host checks on executed runs.
    #[serde(default)]
    pub task_check: Vec<Spanned<TaskCheckSpec>>,
    /// `[[balance_check]]` entries: legged robots' equilibrium, checked on
    /// executed runs.
    #[serde(default)]
    pub balance_check: Vec<Spanned<BalanceCheckSpec>>,
    /// `[[torque_check]]` entries: joint torques within their effort
    /// limits, checked on executed runs.
    #[serde(default)]
    pub torque_check: Vec<Spanned<TorqueCheckSpec>>,
    /// `[[push]]` entries: external forces on robots' links for a while.
    #[serde(default)]
    pub push: Vec<Spanned<PushSpec>>,
}

/// `[[push]]`: a force on a robot's link from `at` for `duration` s (a
/// push on the torso), which the host's balance check counts in the
/// ground wrench and plugins read with `external_wrench`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushSpec {
    /// The robot.
    pub robot: Spanned<String>,
    /// The link pushed.
    pub link: Spanned<String>,
    /// The force, world axes, N.
    pub force: Spanned<[f64; 3]>,
    /// Where it acts, in the link frame, m.
    #[serde(default)]
    pub point: [f64; 3],
    /// When it starts, s.
    pub at: Spanned<f64>,
    /// How long it lasts, s.
    #[serde(default = "default_push_duration")]
    pub duration: Spanned<f64>,
}

fn default_push_duration() -> Spanned<f64> {
    Spanned::new(0..0, 0.1)
}

/// `[[torque_check]]`: a fixed-base robot's joint torques within the
/// effort limits of its URDF, checked on an executed run — the motors'
/// torques under `physics`, else the inverse dynamics of the executed
/// motion.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueCheckSpec {
    /// The robot.
    pub robot: Spanned<String>,
}

/// `[[balance_check]]`: a legged robot's equilibrium, checked on an
/// executed run apart from any planner: the ZMP of the recorded motion
/// inside the support polygon of the feet on the ground, and the feet on
/// the ground not sliding.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct BalanceCheckSpec {
    /// The robot.
    pub robot: Spanned<String>,
    /// Its feet: links whose collision box's bottom face is the sole.
    pub feet: Vec<Spanned<String>>,
    /// A sole corner is on the ground when it is at most this high above
    /// it (or below it, pressed in under physics), m.
    #[serde(default = "default_contact_height")]
    pub contact_height: f64,
    /// Largest movement of a sole on the ground between two steps, m.
    #[serde(default = "default_slide_tolerance")]
    pub slide_tolerance: f64,
}

fn default_contact_height() -> f64 {
    1e-3
}

fn default_slide_tolerance() -> f64 {
    1e-4
}

/// `[[task_check]]`: a path-following task the host checks on an executed
/// run (`gantry run`, `gantry bench --planners`), apart from any planner:
/// the link of the robots (their centroid, for several) must stay within
/// `tolerance` of a circle or a scene path and reach its end.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct TaskCheckSpec {
    /// The robots whose link is checked (their centroid, for several).
    pub robots: Vec<Spanned<String>>,
    /// The link, by name, on every one of them.
    pub link: Spanned<String>,
    /// A circle: `{ center = [x, y, z], radius = r, normal = [x, y, z] }`,
    /// gone round once.
    pub circle: Option<CircleSpec>,
    /// Or a `[[path]]` by name, followed from its start to its end.
    pub path: Option<Spanned<String>>,
    /// Or a point `[x, y, z]` to reach: the link within `tolerance` of it
    /// at the end of the run.
    pub point: Option<[f64; 3]>,
    /// Largest distance from the circle or path, m.
    #[serde(default = "default_task_tolerance")]
    pub tolerance: f64,
    /// Paths: a per-axis tolerance instead, `[Δx, Δy, Δz]` m: the link
    /// within Δ on each world axis of some point y_d(s) of the path (the
    /// soft task of a planner such as STCMP; s taken at the path's 512
    /// steps and its nearest point).
    pub tolerance_box: Option<[f64; 3]>,
    /// Paths: a per-axis tolerance varying along the path, `[s, Δx, Δy,
    /// Δz, s, …]` at increasing s (the path's parameter, 0 to 1), linear in
    /// between and held beyond the ends.
    pub tolerance_profile: Option<Spanned<Vec<f64>>>,
}

/// A circle in space.
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct CircleSpec {
    /// Centre, m.
    pub center: [f64; 3],
    /// Radius, m.
    pub radius: f64,
    /// The normal of its plane.
    pub normal: [f64; 3],
}

fn default_task_tolerance() -> f64 {
    1e-3
}

/// `[simulation]`: time step, duration, gravity, physics, seed.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationSpec {
    /// Step length in seconds.
    pub dt: Spanned<f64>,
    /// Simulated duration in seconds.
    pub duration: Spanned<f64>,
    /// Gravity vector in m/s².
    pub gravity: Spanned<[f64; 3]>,
    /// Whether the dynamics engine runs (otherwise joints follow their
    /// targets kinematically, at most at their velocity limits).
    pub physics: bool,
    /// A ground plane at z = 0 (with `physics`): robots' links and free
    /// bodies rest on it.
    pub ground: bool,
    /// Dynamics steps per simulation step for the robots (with `physics`):
    /// the motors hold their targets over them, the contacts are resolved
    /// at dt / substeps.
    pub substeps: Spanned<u32>,
    /// Seed from which every plugin instance's seed is derived.
    pub seed: u64,
    /// Default offline planning budget per controller, in seconds.
    pub planning_budget: Spanned<f64>,
    /// Default per-step budget per controller, in seconds.
    pub step_budget: Spanned<f64>,
    /// How the budgets are counted: `"wall_clock"` (default) or `"work"`.
    pub budget: BudgetClock,
}

/// How a message's budget is counted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BudgetClock {
    /// Wall-clock seconds: a busy machine cuts a search shorter.
    #[default]
    WallClock,
    /// Seconds of work as the host counts it, each host call costing a
    /// fixed time by its kind: the same seed gives the same run on any
    /// machine, idle or busy (a wall-clock safety limit stays).
    Work,
}

impl Default for SimulationSpec {
    fn default() -> Self {
        SimulationSpec {
            dt: Spanned::new(0..0, 0.01),
            duration: Spanned::new(0..0, 10.0),
            gravity: Spanned::new(0..0, [0.0, 0.0, -9.81]),
            physics: false,
            ground: false,
            substeps: Spanned::new(0..0, 1),
            seed: 0,
            planning_budget: Spanned::new(0..0, 10.0),
            step_budget: Spanned::new(0..0, 0.01),
            budget: BudgetClock::WallClock,
        }
    }
}

/// A placement in the world: position plus either roll-pitch-yaw (radians,
/// URDF convention: about fixed x, then y, then z) or a quaternion `[x,y,z,w]`.
#[derive(Debug, Deserialize, Default, Clone)]
#[serde(deny_unknown_fields)]
pub struct PlacementSpec {
    /// Position in metres.
    #[serde(default)]
    pub position: [f64; 3],
    /// Orientation as roll, pitch, yaw in radians.
    pub rpy: Option<[f64; 3]>,
    /// Orientation as a quaternion `[x, y, z, w]` (normalised on load).
    pub quaternion: Option<[f64; 4]>,
}

/// `[[robot]]`: one robot loaded from a URDF file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Unique object name.
    pub name: Spanned<String>,
    /// URDF file, relative to the scene file.
    pub urdf: Spanned<String>,
    /// Base position in the world (metres).
    #[serde(default)]
    pub position: [f64; 3],
    /// Base orientation as roll, pitch, yaw (radians).
    pub rpy: Option<[f64; 3]>,
    /// Base orientation as a quaternion `[x, y, z, w]`.
    pub quaternion: Option<[f64; 4]>,
    /// Initial joint positions by joint name; unnamed joints start at 0
    /// (clamped into their limits).
    pub initial: Option<Spanned<toml::Table>>,
    /// A known joint trajectory the host drives the robot along (no
    /// controller may drive it); other robots' checks see it on it.
    pub trajectory: Option<Spanned<RobotTrajectorySpec>>,
    /// Give the robot a free 6-DOF base (humanoids). Without it a base is
    /// floating only when the URDF joins its root to an empty link by a
    /// floating joint.
    #[serde(default)]
    pub floating_base: bool,
    /// Joint types URDF cannot express, by joint name:
    /// `{ type = "screw", pitch = 0.01 }` (m/rad) or `{ type = "spherical" }`.
    #[serde(default)]
    pub joint_types: BTreeMap<String, JointOverride>,
    /// Whether collision checks consider the robot at all (default true).
    #[serde(default = "yes")]
    pub collidable: bool,
    /// Mesh links collide as `"triangles"` (default) or `"convex_hull"`s.
    #[serde(default)]
    pub mesh_collision: MeshCollision,
    /// Links left out of every collision check, by link name.
    #[serde(default)]
    pub ignore_links: Vec<String>,
    /// Link pairs never checked against each other (parent–child pairs
    /// never are).
    #[serde(default)]
    pub ignore_pairs: Vec<[String; 2]>,
    /// Obstacles and other robots this robot is meant to touch (a box it
    /// pushes, a table it leans on): the run's checks count its contacts
    /// with them as contacts, not collisions.
    #[serde(default)]
    pub may_touch: Vec<Spanned<String>>,
    /// A load the robot carries, rigidly fixed to one of its links: its
    /// mass adds to the link's in kinematics' CoM and in the dynamics.
    pub payload: Option<Spanned<PayloadSpec>>,
    /// With `physics`: `"dynamic"` (default: joint motors under dynamics)
    /// or `"kinematic"` (joints follow their targets exactly, at most at
    /// their velocity limits, as planners' plans are executed).
    pub mode: Option<Spanned<DriveMode>>,
    /// The joint motors of a dynamic robot.
    #[serde(default)]
    pub control: ControlSpec,
}

/// How a robot is driven when physics runs.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum DriveMode {
    /// Joint motors under the robot's dynamics.
    Dynamic,
    /// Joints set from the targets, no dynamics.
    Kinematic,
}

/// `[robot.control]`: joint motor gains (PD on position, or on velocity
/// for joints given velocity targets).
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields, default)]
pub struct ControlSpec {
    /// Natural frequency (Hz) of the default gains: each joint a critically
    /// damped oscillator about its target for the inertia it sees at the
    /// initial configuration.
    pub frequency: f64,
    /// Position gains by joint name (N·m/rad or N/m), overriding the
    /// defaults; a name may hold `*` for any run of characters (`"*Knee*"`,
    /// `"*"`), and a joint's own name wins over patterns.
    pub kp: BTreeMap<String, f64>,
    /// Velocity gains by joint name (N·m·s/rad or N·s/m).
    pub kd: BTreeMap<String, f64>,
    /// Whether the motors add the gravity torque (default true).
    pub gravity_compensation: bool,
}

impl Default for ControlSpec {
    fn default() -> Self {
        ControlSpec {
            frequency: 10.0,
            kp: BTreeMap::new(),
            kd: BTreeMap::new(),
            gravity_compensation: true,
        }
    }
}

/// How mesh collision geometry is used.
#[derive(Debug, Deserialize, Clone, Copy, Default, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum MeshCollision {
    /// The triangles themselves, in a BVH: exact.
    #[default]
    Triangles,
    /// The convex hull of the vertices: faster, and larger than the mesh
    /// where it is concave.
    ConvexHull,
}

/// `[[controller]]`: one plugin instance and the robots it controls.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Unique instance name (reports and logs use it).
    pub name: Spanned<String>,
    /// Name of the plugin (as the plugin library declares it).
    pub plugin: Spanned<String>,
    /// Names of the robots this instance controls.
    #[serde(default)]
    pub robots: Vec<Spanned<String>>,
    /// Step order: lower first; ties keep scene order. Default: the plugin's.
    pub priority: Option<i32>,
    /// Offline planning budget in seconds (default: `[simulation]`'s).
    pub planning_budget: Option<Spanned<f64>>,
    /// Per-step budget in seconds (default: `[simulation]`'s).
    pub step_budget: Option<Spanned<f64>>,
    /// Parameters, checked against those the plugin declares.
    pub parameters: Option<Spanned<toml::Table>>,
    /// Where the instance runs: `"in_process"` (default) or `"process"`
    /// (a child process of its own, which may crash or hang without taking
    /// the host or the other plugins down).
    #[serde(default)]
    pub isolation: Isolation,
}

/// `payload = { link = "tool", mass = 3.0, com = [0, 0, 0.05] }`: a point
/// mass fixed to a link.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct PayloadSpec {
    /// The link that carries it.
    pub link: String,
    /// Its mass, kg.
    pub mass: f64,
    /// Its centre of mass in the link's frame, m.
    #[serde(default)]
    pub com: [f64; 3],
    /// Its inertia about its centre of mass `[ixx, iyy, izz]` in the link's
    /// axes, kg·m² (default: a point mass).
    #[serde(default)]
    pub inertia: [f64; 3],
}

/// Where a plugin instance runs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Isolation {
    /// In the host's process: the fastest; a crash ends the run.
    #[default]
    InProcess,
    /// In a child process: a crash or a hang disables only this instance.
    Process,
}

/// A collision shape. Sizes are full extents, as in URDF.
#[derive(Debug, Deserialize, Serialize, Clone, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeSpec {
    /// A box with the given full sizes along x, y, z.
    Box {
        /// Full sizes in metres.
        size: [f64; 3],
    },
    /// A sphere.
    Sphere {
        /// Radius in metres.
        radius: f64,
    },
    /// A cylinder along the local z axis.
    Cylinder {
        /// Radius in metres.
        radius: f64,
        /// Full length in metres.
        length: f64,
    },
    /// A capsule along the local z axis.
    Capsule {
        /// Radius in metres.
        radius: f64,
        /// Distance between the two hemisphere centres, in metres.
        length: f64,
    },
    /// A triangle mesh file (STL, OBJ, DAE), relative to the scene file.
    Mesh {
        /// Mesh file path.
        file: String,
        /// Scale per axis.
        #[serde(default = "unit_scale")]
        scale: [f64; 3],
        /// Collide as the mesh's convex hull instead of its triangles.
        #[serde(default)]
        convex_hull: bool,
    },
}

fn unit_scale() -> [f64; 3] {
    [1.0; 3]
}

/// `[[obstacle]]`: a static obstacle, or a moving one with a trajectory.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Unique object name.
    pub name: Spanned<String>,
    /// Its collision shape.
    pub shape: ShapeSpec,
    /// Position (static obstacles, or before a trajectory's first waypoint).
    #[serde(default)]
    pub position: [f64; 3],
    /// Orientation as roll, pitch, yaw (radians).
    pub rpy: Option<[f64; 3]>,
    /// Orientation as a quaternion `[x, y, z, w]`.
    pub quaternion: Option<[f64; 4]>,
    /// Whether collision checks consider it (default true).
    #[serde(default = "yes")]
    pub collidable: bool,
    /// Whether the controllers know of it (default true). An unknown
    /// obstacle is simulated, sensed and checked like any other, but the
    /// plugins' queries (objects, collision, distance, planning) do not see
    /// it: a sensor-based planner must find it.
    #[serde(default = "yes")]
    pub known: bool,
    /// Makes the obstacle move: waypoints with times.
    pub trajectory: Option<Spanned<TrajectorySpec>>,
    /// With `physics`: a free rigid body of this mass (kg) instead of a
    /// fixed obstacle; it falls, slides and is pushed by robots.
    pub mass: Option<Spanned<f64>>,
    /// Friction coefficient of its surface with physics (default 0.5).
    #[serde(default = "half")]
    pub friction: f64,
    /// Restitution (bounciness, 0 to 1) with physics (default 0).
    #[serde(default)]
    pub restitution: f64,
}

fn half() -> f64 {
    0.5
}

fn yes() -> bool {
    true
}

/// How poses between waypoints are computed.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum InterpolationSpec {
    /// Straight lines and constant-rate rotation (slerp).
    #[default]
    Linear,
    /// C¹ cubic positions (Catmull-Rom tangents) and eased rotation.
    Smooth,
}

/// A waypoint of a moving obstacle.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct WaypointSpec {
    /// Time in seconds.
    pub t: f64,
    /// Position in metres.
    #[serde(default)]
    pub position: [f64; 3],
    /// Orientation as roll, pitch, yaw in radians.
    pub rpy: Option<[f64; 3]>,
    /// Orientation as a quaternion `[x, y, z, w]`.
    pub quaternion: Option<[f64; 4]>,
}

/// `[robot.trajectory]`: joint positions at strictly increasing times,
/// linear in between.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct RobotTrajectorySpec {
    /// `{ t = 2.0, q = { a1 = 0.5 } }`: joints a waypoint does not name
    /// keep the robot's initial value.
    pub waypoints: Vec<RobotWaypointSpec>,
}

/// One waypoint of a robot's trajectory.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct RobotWaypointSpec {
    /// Time, s.
    pub t: f64,
    /// Joint positions by joint name.
    #[serde(default)]
    pub q: toml::Table,
}

/// `[obstacle.trajectory]`: a time-parameterised motion.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySpec {
    /// Interpolation between waypoints.
    #[serde(default)]
    pub interpolation: InterpolationSpec,
    /// Whether the motion repeats after the last waypoint (period = last
    /// time − first time); otherwise the obstacle rests at the ends.
    #[serde(default, rename = "loop")]
    pub looping: bool,
    /// At least two waypoints with strictly increasing times (or none,
    /// with `path`).
    #[serde(default)]
    pub waypoints: Vec<WaypointSpec>,
    /// Follow this `[[path]]` instead, start to end in `duration` seconds
    /// (at constant arc-length speed; `loop` repeats it).
    pub path: Option<String>,
    /// Seconds to follow `path` from start to end.
    pub duration: Option<f64>,
}

/// `[[path]]`: 6D control points, parameterised by arc length s in [0, 1].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSpec {
    /// Unique object name.
    pub name: Spanned<String>,
    /// Interpolation between control points.
    #[serde(default)]
    pub interpolation: InterpolationSpec,
    /// Whether the path returns to its first point.
    #[serde(default)]
    pub closed: bool,
    /// At least two control points.
    pub points: Vec<PlacementSpec>,
}

/// What a `[[sensor]]` measures.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SensorType {
    /// A depth camera (vision sensor): depth image and point cloud.
    DepthCamera,
    /// A proximity sensor: the nearest surface in a volume.
    Proximity,
    /// A force/torque sensor in the joint of `link` (of `robot`).
    ForceTorque,
}

/// A proximity sensor's detection volume.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum VolumeSpec {
    /// One ray.
    #[default]
    Ray,
    /// A cone of half-angle `angle`.
    Cone,
    /// A square pyramid of half-angle `angle`.
    Pyramid,
}

/// `[[sensor]]`: a depth camera or proximity sensor, in the world or on a
/// robot link. It looks along its frame's +z (for cameras x is to the
/// right of the image, y down).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Unique object name.
    pub name: Spanned<String>,
    /// `"depth_camera"`, `"proximity"` or `"force_torque"`.
    #[serde(rename = "type")]
    pub kind: SensorType,
    /// Mount on this robot's `link` (with `link`); in the world otherwise.
    pub robot: Option<String>,
    /// The link it is mounted on.
    pub link: Option<String>,
    /// Position in the link frame (or the world), m.
    #[serde(default)]
    pub position: [f64; 3],
    /// Orientation as roll, pitch, yaw (radians).
    pub rpy: Option<[f64; 3]>,
    /// Orientation as a quaternion `[x, y, z, w]`.
    pub quaternion: Option<[f64; 4]>,
    /// Depth camera: image width and height, pixels (default 320 × 240).
    pub resolution: Option<[usize; 2]>,
    /// Depth camera: vertical field of view, degrees (default 60).
    pub fov: Option<f64>,
    /// Depth camera: orthographic instead, over an image this high, m.
    pub ortho_height: Option<f64>,
    /// Depth camera: nearest depth, m (default 0.05).
    pub near: Option<f64>,
    /// Depth camera: farthest depth, m (default 10).
    pub far: Option<f64>,
    /// Proximity: `"ray"` (default), `"cone"` or `"pyramid"`.
    #[serde(default)]
    pub volume: VolumeSpec,
    /// Proximity: range, m (default 1).
    pub range: Option<f64>,
    /// Proximity: half-angle of a cone or pyramid, degrees (default 20).
    pub angle: Option<f64>,
    /// Proximity: rays across the volume (default 8).
    pub rays: Option<usize>,
}
