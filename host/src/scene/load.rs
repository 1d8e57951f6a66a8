//! Reads a scene file, validates it and resolves its references.

use std::collections::HashMap;
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Quaternion, Translation3, UnitQuaternion, Vector3};
use toml::Spanned;

use super::format::{
    BudgetClock, DriveMode, InterpolationSpec, Isolation, MeshCollision, ObstacleSpec, PathSpec,
    PayloadSpec, PlacementSpec, RobotSpec, SceneFile, SensorSpec, SensorType, ShapeSpec,
    SimulationSpec, TrajectorySpec, VolumeSpec,
};
use super::geometry::{
    MAX_EXTENT, MIN_SIZE, PackagePath, representable_coordinate, representable_size,
};
use super::urdf::{ModelOptions, RobotModel};
use crate::scene::keyframes::{Interpolation, JointPath, Keyframes, rpy_to_rotation};

/// A place in a scene file, printed as `file:line:column`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The scene file.
    pub file: PathBuf,
    /// 1-based line (0 when unknown).
    pub line: usize,
    /// 1-based column (0 when unknown).
    pub column: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}", self.file.display())
        } else {
            write!(f, "{}:{}:{}", self.file.display(), self.line, self.column)
        }
    }
}

/// Why a scene cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{}: cannot read the scene file: {error}", file.display())]
    Read {
        /// The scene file.
        file: PathBuf,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The file is malformed or inconsistent.
    #[error("{at}: {message}")]
    Invalid {
        /// Where the problem is.
        at: Location,
        /// What is wrong and what is expected.
        message: String,
    },
}

impl SceneError {
    /// The same error, its message prefixed with `what: ` (say, which
    /// waypoint of a trajectory).
    fn prefixed(self, what: &str) -> Self {
        match self {
            SceneError::Invalid { at, message } => SceneError::Invalid {
                at,
                message: format!("{what}: {message}"),
            },
            other => other,
        }
    }
}

/// A per-axis task tolerance: (s, [Δx, Δy, Δz]) keys at increasing s.
pub type AxisTolerance = Vec<(f64, Vector3<f64>)>;

/// The heaviest payload a robot may carry, kg.
pub const MAX_PAYLOAD: f64 = 1e4;

/// The most dynamics steps per simulation step (`[simulation] substeps`).
pub const MAX_SUBSTEPS: u32 = 100;

/// Settings from `[simulation]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Step length, s.
    pub dt: f64,
    /// Simulated duration, s.
    pub duration: f64,
    /// Gravity, m/s².
    pub gravity: [f64; 3],
    /// Whether dynamics run.
    pub physics: bool,
    /// Whether a ground plane at z = 0 takes part in the dynamics.
    pub ground: bool,
    /// Dynamics steps of the robots per simulation step.
    pub substeps: u32,
    /// The scene seed.
    pub seed: u64,
    /// Default offline budget per controller, s.
    pub planning_budget: f64,
    /// Default per-step budget per controller, s.
    pub step_budget: f64,
    /// How the budgets are counted.
    pub budget: BudgetClock,
}

/// A robot of the scene.
#[derive(Debug, Clone)]
pub struct SceneRobot {
    /// Unique name.
    pub name: String,
    /// The model read from its URDF.
    pub model: RobotModel,
    /// Base pose in the world.
    pub base: Isometry3<f64>,
    /// Initial joint positions, in model joint order.
    pub initial: Vec<f64>,
    /// How its links collide.
    pub collision: CollisionOptions,
    /// How its joints are driven.
    pub drive: Drive,
    /// The joint trajectory the host drives it along, if the scene gives
    /// one.
    pub trajectory: Option<JointPath>,
}

/// How a robot's joints are driven.
#[derive(Debug, Clone, PartialEq)]
pub enum Drive {
    /// Joints follow their targets at most at their velocity limits, no
    /// dynamics (always so without physics).
    Kinematic,
    /// Joint motors under the robot's dynamics, tuned by these settings.
    Dynamic(MotorSettings),
}

/// How a dynamic robot's joint motors are tuned (the `control` table).
#[derive(Debug, Clone, PartialEq)]
pub struct MotorSettings {
    /// Natural frequency of each joint about its target, Hz: the gains
    /// make it a critically damped oscillator for the inertia it sees at
    /// the initial configuration.
    pub frequency: f64,
    /// Whether the motors add the gravity torque of the current
    /// configuration.
    pub gravity_compensation: bool,
    /// Position gains the scene sets, per joint (`None`: from `frequency`).
    pub kp: Vec<Option<f64>>,
    /// Velocity gains the scene sets, per joint (`None`: from `frequency`).
    pub kd: Vec<Option<f64>>,
}

/// A free rigid body (an obstacle with a mass, under physics).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeBody {
    /// Mass, kg.
    pub mass: f64,
    /// Friction coefficient.
    pub friction: f64,
    /// Restitution, 0 to 1.
    pub restitution: f64,
}

/// How a robot's links collide (its scene entry's collision settings).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CollisionOptions {
    /// False: no collision check considers the robot.
    pub disabled: bool,
    /// Mesh links collide as their convex hulls.
    pub convex_hulls: bool,
    /// Links left out of every check.
    pub ignored_links: Vec<String>,
    /// Link pairs never checked against each other.
    pub ignored_pairs: Vec<[String; 2]>,
    /// Obstacles and robots, by name, it is meant to touch: the run's
    /// checks report touching them as contacts, not failures.
    pub may_touch: Vec<String>,
}

/// A plugin instance the scene asks for.
#[derive(Debug, Clone)]
pub struct SceneController {
    /// Unique instance name.
    pub name: String,
    /// Plugin name, as the library declares it.
    pub plugin: String,
    /// Indices into [`Scene::robots`].
    pub robots: Vec<usize>,
    /// Step priority (lower first); `None` uses the plugin's default.
    pub priority: Option<i32>,
    /// Offline planning budget, s.
    pub planning_budget: f64,
    /// Per-step budget, s.
    pub step_budget: f64,
    /// Raw parameters, checked later against the plugin's declaration.
    pub parameters: toml::Table,
    /// Where the controller is written (for errors about it).
    pub at: Location,
    /// Where its parameters are written.
    pub parameters_at: Location,
    /// Where it runs (`isolation`).
    pub isolation: Isolation,
}

/// A static or moving obstacle.
#[derive(Debug, Clone)]
pub struct SceneObstacle {
    /// Unique name.
    pub name: String,
    /// Collision shape; mesh paths are resolved against the scene file.
    pub shape: ShapeSpec,
    /// Its pose over time (a single pose for static obstacles).
    pub motion: Keyframes,
    /// Whether it has a trajectory.
    pub moving: bool,
    /// Whether collision checks consider it.
    pub collidable: bool,
    /// Whether the controllers' queries see it (`known = false`: only
    /// sensors, the dynamics and the run's checks do).
    pub known: bool,
    /// Under physics, a free rigid body rather than a fixed (or
    /// trajectory-following) obstacle.
    pub free: Option<FreeBody>,
}

/// A path object.
#[derive(Debug, Clone)]
pub struct ScenePath {
    /// Unique name.
    pub name: String,
    /// Control points keyed by arc-length fraction in [0, 1].
    pub points: Keyframes,
}

/// A validated scene, ready to simulate.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The scene file.
    pub file: PathBuf,
    /// `[simulation]` settings.
    pub settings: Settings,
    /// Robots, in file order.
    pub robots: Vec<SceneRobot>,
    /// Controllers (plugin instances), in file order.
    pub controllers: Vec<SceneController>,
    /// Obstacles, in file order.
    pub obstacles: Vec<SceneObstacle>,
    /// Paths, in file order.
    pub paths: Vec<ScenePath>,
    /// Sensors, in file order.
    pub sensors: Vec<super::sensors::SceneSensor>,
    /// Tasks the host checks on executed runs, in file order.
    pub task_checks: Vec<TaskCheck>,
    /// Legged robots' equilibrium, checked on executed runs.
    pub balance_checks: Vec<BalanceCheck>,
    /// Robots whose joint torques are checked on executed runs, by scene
    /// index (`[[torque_check]]`).
    pub torque_checks: Vec<usize>,
    /// External forces on robots' links (`[[push]]`), in file order.
    pub pushes: Vec<Push>,
}

/// A force on a robot's link for a while (`[[push]]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Push {
    /// The robot, by scene index.
    pub robot: usize,
    /// The link's body.
    pub body: usize,
    /// Where it acts, in the link frame, m.
    pub point: Vector3<f64>,
    /// The force, world axes, N.
    pub force: Vector3<f64>,
    /// When it starts, s.
    pub start: f64,
    /// How long it lasts, s.
    pub duration: f64,
}

impl Push {
    /// Whether it acts over the step that starts at `t` (whole steps: a
    /// 0.1 s push at dt = 0.01 s acts over ten).
    pub fn acts_at(&self, t: f64) -> bool {
        const EPSILON: f64 = 1e-9;
        t + EPSILON >= self.start && t + EPSILON < self.start + self.duration
    }
}

impl Scene {
    /// A scene of one robot, `model`, at the origin at its zero
    /// configuration (clamped into its limits), with the default settings
    /// and nothing else: what `gantry query --urdf` answers about.
    pub fn of_robot(model: RobotModel) -> Scene {
        let defaults = SimulationSpec::default();
        let initial = model
            .joints
            .iter()
            .map(|j| 0.0f64.clamp(j.limits.lower, j.limits.upper))
            .collect();
        Scene {
            file: model.file.clone(),
            settings: Settings {
                dt: *defaults.dt.get_ref(),
                duration: *defaults.duration.get_ref(),
                gravity: *defaults.gravity.get_ref(),
                physics: false,
                ground: false,
                substeps: 1,
                seed: 0,
                planning_budget: *defaults.planning_budget.get_ref(),
                step_budget: *defaults.step_budget.get_ref(),
                budget: defaults.budget,
            },
            robots: vec![SceneRobot {
                name: model.name.clone(),
                base: Isometry3::identity(),
                initial,
                collision: CollisionOptions::default(),
                drive: Drive::Kinematic,
                trajectory: None,
                model,
            }],
            controllers: Vec::new(),
            obstacles: Vec::new(),
            paths: Vec::new(),
            sensors: Vec::new(),
            task_checks: Vec::new(),
            balance_checks: Vec::new(),
            torque_checks: Vec::new(),
            pushes: Vec::new(),
        }
    }
}

/// A legged robot's equilibrium, checked on an executed run
/// (`[[balance_check]]`).
#[derive(Debug, Clone, PartialEq)]
pub struct BalanceCheck {
    /// The robot, by scene index.
    pub robot: usize,
    /// Each foot: its body and its sole's corners in the body frame (the
    /// bottom face of its collision box), counter-clockwise seen from above.
    pub feet: Vec<(usize, [Vector3<f64>; 4])>,
    /// A sole is on the ground when its corners are this close to it, m.
    pub contact_height: f64,
    /// Largest movement of a sole on the ground between two steps, m.
    pub slide_tolerance: f64,
}

/// A path-following task the host checks on an executed run
/// (`[[task_check]]`).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskCheck {
    /// (robot index, body index of the link) of each robot checked.
    pub links: Vec<(usize, usize)>,
    /// The curve the link (or the links' centroid) must stay on.
    pub curve: TaskCurve,
    /// Largest distance from the curve, m.
    pub tolerance: f64,
    /// Paths: a per-axis tolerance (`tolerance_box` or
    /// `tolerance_profile`) as (s, [Δx, Δy, Δz]) keys at increasing s,
    /// which replaces `tolerance`.
    pub per_axis: Option<AxisTolerance>,
    /// "robot/link" (or "a+b+c/link"), for messages.
    pub label: String,
}

impl TaskCheck {
    /// The per-axis tolerance at path parameter `s`: linear between the
    /// keys, held beyond the ends.
    pub fn per_axis_at(keys: &[(f64, Vector3<f64>)], s: f64) -> Vector3<f64> {
        let i = keys.partition_point(|(k, _)| *k <= s);
        match (i, keys.get(i)) {
            (0, _) => keys[0].1,
            (_, None) => keys[keys.len() - 1].1,
            (i, Some((s1, d1))) => {
                let (s0, d0) = keys[i - 1];
                d0 + (d1 - d0) * ((s - s0) / (s1 - s0))
            }
        }
    }
}

/// The curve of a [`TaskCheck`].
#[derive(Debug, Clone, PartialEq)]
pub enum TaskCurve {
    /// A circle (unit `normal`), gone round once.
    Circle {
        /// Centre, m.
        center: Vector3<f64>,
        /// Radius, m.
        radius: f64,
        /// Unit normal of its plane.
        normal: Vector3<f64>,
    },
    /// A point to be at when the run ends (reached, and stayed at).
    Point(Vector3<f64>),
    /// Scene path `index`, start to end, as a polyline of its samples.
    Path {
        /// Index into `Scene::paths`.
        index: usize,
        /// Its positions at 512 equal steps of s.
        points: Vec<Vector3<f64>>,
    },
}

/// Reads and validates a scene file, parsing the URDFs it refers to
/// (`package://` URIs through `ROS_PACKAGE_PATH` and the URDFs' folders).
pub fn load_scene(file: &Path) -> Result<Scene, SceneError> {
    load_scene_with(file, &PackagePath::new(&[]))
}

/// [`load_scene`] with an explicit package search path.
pub fn load_scene_with(file: &Path, packages: &PackagePath) -> Result<Scene, SceneError> {
    let text = std::fs::read_to_string(file).map_err(|error| SceneError::Read {
        file: file.to_path_buf(),
        error,
    })?;
    parse_scene_with(file, &text, packages)
}

/// Validates scene `text`, resolving relative paths against `file`'s folder.
pub fn parse_scene(file: &Path, text: &str) -> Result<Scene, SceneError> {
    parse_scene_with(file, text, &PackagePath::new(&[]))
}

/// [`parse_scene`] with an explicit package search path.
pub fn parse_scene_with(
    file: &Path,
    text: &str,
    packages: &PackagePath,
) -> Result<Scene, SceneError> {
    let ctx = Ctx {
        file,
        text,
        packages,
    };
    let raw: SceneFile = toml::from_str(text).map_err(|e| SceneError::Invalid {
        at: ctx.locate(e.span().unwrap_or(0..0)),
        message: e.message().to_owned(),
    })?;
    let settings = ctx.settings(&raw)?;
    let mut names: HashMap<String, Location> = HashMap::new();
    let mut claim = |name: &Spanned<String>, what: &str| -> Result<(), SceneError> {
        let at = ctx.locate(name.span());
        if name.get_ref().trim().is_empty() {
            return Err(ctx.error(name.span(), format!("{what} name must not be empty")));
        }
        match names.insert(name.get_ref().clone(), at.clone()) {
            Some(first) => Err(SceneError::Invalid {
                at,
                message: format!(
                    "the name `{}` is already used at {first}; object names must be unique",
                    name.get_ref()
                ),
            }),
            None => Ok(()),
        }
    };
    let mut robots = Vec::new();
    for spec in &raw.robot {
        claim(&spec.get_ref().name, "robot")?;
        robots.push(ctx.robot(spec, &settings)?);
    }
    // Paths first: an obstacle's trajectory may follow one.
    let mut paths = Vec::new();
    for spec in &raw.path {
        claim(&spec.get_ref().name, "path")?;
        paths.push(ctx.path(spec)?);
    }
    let mut obstacles = Vec::new();
    for spec in &raw.obstacle {
        claim(&spec.get_ref().name, "obstacle")?;
        obstacles.push(ctx.obstacle(spec, &settings, &paths)?);
    }
    let mut sensors = Vec::new();
    for spec in &raw.sensor {
        claim(&spec.get_ref().name, "sensor")?;
        sensors.push(ctx.sensor(spec, &robots)?);
    }
    for spec in &raw.robot {
        ctx.check_may_touch(spec.get_ref(), &robots, &obstacles)?;
    }
    let controllers = ctx.controllers(&raw, &robots, &settings)?;
    let task_checks = raw
        .task_check
        .iter()
        .map(|spec| ctx.task_check(spec, &robots, &paths))
        .collect::<Result<_, _>>()?;
    let balance_checks = raw
        .balance_check
        .iter()
        .map(|spec| ctx.balance_check(spec, &robots))
        .collect::<Result<_, _>>()?;
    let torque_checks = raw
        .torque_check
        .iter()
        .map(|spec| ctx.torque_check(spec, &robots))
        .collect::<Result<_, _>>()?;
    let pushes = raw
        .push
        .iter()
        .map(|spec| ctx.push(spec, &robots))
        .collect::<Result<_, _>>()?;
    Ok(Scene {
        file: file.to_path_buf(),
        settings,
        robots,
        controllers,
        obstacles,
        paths,
        sensors,
        task_checks,
        balance_checks,
        torque_checks,
        pushes,
    })
}

/// The file being validated, for locating errors.
struct Ctx<'a> {
    file: &'a Path,
    text: &'a str,
    packages: &'a PackagePath,
}

impl Ctx<'_> {
    /// The 1-based line and column of a byte offset.
    fn locate(&self, span: Range<usize>) -> Location {
        if span == (0..0) && !self.text.is_empty() {
            return Location {
                file: self.file.to_path_buf(),
                line: 0,
                column: 0,
            };
        }
        let offset = span.start.min(self.text.len());
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        Location {
            file: self.file.to_path_buf(),
            line,
            column,
        }
    }

    fn error(&self, span: Range<usize>, message: String) -> SceneError {
        SceneError::Invalid {
            at: self.locate(span),
            message,
        }
    }

    /// Resolves a path written in the scene against the scene's folder.
    fn resolve(&self, relative: &str) -> PathBuf {
        self.file.parent().unwrap_or(Path::new(".")).join(relative)
    }

    fn positive(&self, value: &Spanned<f64>, what: &str) -> Result<f64, SceneError> {
        let v = *value.get_ref();
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.error(
                value.span(),
                format!("{what} must be a positive number of seconds, not {v}"),
            ))
        }
    }

    fn settings(&self, raw: &SceneFile) -> Result<Settings, SceneError> {
        let s = &raw.simulation;
        let duration = *s.duration.get_ref();
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(self.error(
                s.duration.span(),
                format!("`duration` must be ≥ 0 s, not {duration}"),
            ));
        }
        if s.gravity.get_ref().iter().any(|g| !g.is_finite()) {
            return Err(self.error(
                s.gravity.span(),
                "`gravity` must be three finite numbers".to_owned(),
            ));
        }
        Ok(Settings {
            dt: self.positive(&s.dt, "`dt`")?,
            duration,
            gravity: *s.gravity.get_ref(),
            physics: s.physics,
            ground: s.ground,
            substeps: match *s.substeps.get_ref() {
                n @ 1..=MAX_SUBSTEPS => n,
                n => {
                    return Err(self.error(
                        s.substeps.span(),
                        format!("`substeps` must be from 1 to {MAX_SUBSTEPS}, not {n}"),
                    ));
                }
            },
            seed: s.seed,
            planning_budget: self.positive(&s.planning_budget, "`planning_budget`")?,
            step_budget: self.positive(&s.step_budget, "`step_budget`")?,
            budget: s.budget,
        })
    }

    /// A pose from a position and an optional rpy or quaternion.
    fn placement(
        &self,
        span: Range<usize>,
        position: [f64; 3],
        rpy: Option<[f64; 3]>,
        quaternion: Option<[f64; 4]>,
    ) -> Result<Isometry3<f64>, SceneError> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !position.iter().all(|x| representable_coordinate(*x)) {
            return Err(self.error(
                span,
                format!(
                    "`position` {position:?} must be finite and within {MAX_EXTENT} m of the origin"
                ),
            ));
        }
        let rotation = match (rpy, quaternion) {
            (Some(_), Some(_)) => {
                return Err(self.error(
                    span,
                    "give either `rpy` or `quaternion`, not both".to_owned(),
                ));
            }
            (Some(rpy), None) if finite(&rpy) => rpy_to_rotation(rpy),
            (None, Some([x, y, z, w]))
                if finite(&[x, y, z, w]) && (x * x + y * y + z * z + w * w) > 1e-12 =>
            {
                UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
            }
            (None, None) => UnitQuaternion::identity(),
            _ => {
                return Err(self.error(
                    span,
                    "orientation must be finite (and a quaternion must not be zero)".to_owned(),
                ));
            }
        };
        Ok(Isometry3::from_parts(
            Translation3::from(position),
            rotation,
        ))
    }

    /// Joint values by joint name from `table` (at `at`), over `values`
    /// for the joints it does not name; each must be inside its limits.
    fn joint_values(
        &self,
        model: &RobotModel,
        robot: &str,
        table: &toml::Table,
        at: std::ops::Range<usize>,
        mut values: Vec<f64>,
        what: &str,
    ) -> Result<Vec<f64>, SceneError> {
        for (joint, value) in table {
            let Some(index) = model.joints.iter().position(|j| &j.name == joint) else {
                let known: Vec<&str> = model.joints.iter().map(|j| j.name.as_str()).collect();
                return Err(self.error(
                    at,
                    format!(
                        "robot `{robot}` has no actuated joint `{joint}`; its joints are: {}",
                        known.join(", ")
                    ),
                ));
            };
            let q = match value {
                toml::Value::Float(x) => *x,
                toml::Value::Integer(i) => *i as f64,
                other => {
                    return Err(self.error(
                        at,
                        format!("{what} of `{joint}` must be a number, not {other}"),
                    ));
                }
            };
            let l = &model.joints[index].limits;
            if !(q.is_finite() && l.lower <= q && q <= l.upper) {
                return Err(self.error(
                    at,
                    format!(
                        "{what} {q} of joint `{joint}` is outside its limits [{}, {}]",
                        l.lower, l.upper
                    ),
                ));
            }
            values[index] = q;
        }
        Ok(values)
    }

    /// A robot's `[robot.trajectory]`, waypoints over its initial values.
    fn robot_trajectory(
        &self,
        model: &RobotModel,
        robot: &str,
        spec: &Spanned<crate::scene::format::RobotTrajectorySpec>,
        initial: &[f64],
    ) -> Result<JointPath, SceneError> {
        let mut times = Vec::new();
        let mut positions = Vec::new();
        for w in &spec.get_ref().waypoints {
            let q = self.joint_values(
                model,
                robot,
                &w.q,
                spec.span(),
                initial.to_vec(),
                "trajectory value",
            )?;
            times.push(w.t);
            positions.extend(q);
        }
        JointPath::new(times, positions, model.joints.len())
            .map_err(|e| self.error(spec.span(), format!("robot `{robot}` trajectory: {e}")))
    }

    /// A `[[torque_check]]`: its robot, which has a fixed base.
    fn torque_check(
        &self,
        spec: &Spanned<crate::scene::format::TorqueCheckSpec>,
        robots: &[SceneRobot],
    ) -> Result<usize, SceneError> {
        let name = spec.get_ref().robot.get_ref();
        let span = spec.get_ref().robot.span();
        let Some(robot) = robots.iter().position(|r| &r.name == name) else {
            return Err(self.error(
                span,
                format!("`torque_check` names robot `{name}`, which the scene does not define"),
            ));
        };
        if robots[robot].model.floating_base {
            return Err(self.error(
                span,
                format!(
                    "`torque_check` needs a fixed-base robot; `{name}` has a floating base (use a `balance_check`)"
                ),
            ));
        }
        Ok(robot)
    }

    /// A `[[balance_check]]`: its robot and the soles of its feet.
    fn balance_check(
        &self,
        spec: &Spanned<crate::scene::format::BalanceCheckSpec>,
        robots: &[SceneRobot],
    ) -> Result<BalanceCheck, SceneError> {
        let c = spec.get_ref();
        let name = c.robot.get_ref();
        let Some(robot) = robots.iter().position(|r| &r.name == name) else {
            return Err(self.error(
                c.robot.span(),
                format!("`balance_check` names robot `{name}`, which the scene does not define"),
            ));
        };
        let model = &robots[robot].model;
        if !model.floating_base {
            return Err(self.error(
                c.robot.span(),
                format!("`balance_check` needs a floating-base robot; `{name}` has a fixed base"),
            ));
        }
        if c.feet.is_empty() {
            return Err(self.error(spec.span(), "`balance_check` needs `feet`".to_owned()));
        }
        let mut feet = Vec::new();
        for foot in &c.feet {
            let link = foot.get_ref();
            let Some(body) = model.body_index(link) else {
                return Err(self.error(foot.span(), format!("robot `{name}` has no link `{link}`")));
            };
            let sole = model.bodies[body]
                .collisions
                .iter()
                .find_map(|g| match g.shape {
                    crate::scene::geometry::Shape::Box { half_extents: h } => Some(
                        [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                            .map(|(x, y)| g.origin * nalgebra::Point3::new(x * h.x, y * h.y, -h.z))
                            .map(|p| p.coords),
                    ),
                    _ => None,
                });
            let Some(sole) = sole else {
                return Err(self.error(
                    foot.span(),
                    format!(
                        "link `{link}` of robot `{name}` has no collision box to take its sole from"
                    ),
                ));
            };
            feet.push((body, sole));
        }
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !(positive(c.contact_height) && positive(c.slide_tolerance)) {
            return Err(self.error(
                spec.span(),
                "`contact_height` and `slide_tolerance` must be positive".to_owned(),
            ));
        }
        Ok(BalanceCheck {
            robot,
            feet,
            contact_height: c.contact_height,
            slide_tolerance: c.slide_tolerance,
        })
    }

    /// A `[[push]]`: its robot, link, force and time.
    fn push(
        &self,
        spec: &Spanned<crate::scene::format::PushSpec>,
        robots: &[SceneRobot],
    ) -> Result<Push, SceneError> {
        let p = spec.get_ref();
        let name = p.robot.get_ref();
        let Some(robot) = robots.iter().position(|r| &r.name == name) else {
            return Err(self.error(
                p.robot.span(),
                format!("`push` names robot `{name}`, which the scene does not define"),
            ));
        };
        if matches!(robots[robot].drive, Drive::Dynamic(_)) {
            return Err(self.error(
                p.robot.span(),
                format!(
                    "`push` acts on kinematically executed robots only (its force enters the \
                     balance check's ground wrench); `{name}` runs under physics"
                ),
            ));
        }
        let link = p.link.get_ref();
        let Some(body) = robots[robot].model.body_index(link) else {
            return Err(self.error(
                p.link.span(),
                format!("robot `{name}` has no link `{link}`"),
            ));
        };
        if !(p.force.get_ref().iter().all(|f| f.is_finite())
            && p.point.iter().all(|x| x.is_finite()))
        {
            return Err(self.error(
                spec.span(),
                "`push` needs a finite `force` and `point`".to_owned(),
            ));
        }
        let at = *p.at.get_ref();
        if !(at.is_finite() && at >= 0.0) {
            return Err(self.error(p.at.span(), format!("`at` must be a time ≥ 0 s, not {at}")));
        }
        Ok(Push {
            robot,
            body,
            point: Vector3::from(p.point),
            force: Vector3::from(*p.force.get_ref()),
            start: at,
            duration: self.positive(&p.duration, "`duration`")?,
        })
    }

    /// A `[[task_check]]`: its robots, their link and its curve.
    fn task_check(
        &self,
        spec: &Spanned<crate::scene::format::TaskCheckSpec>,
        robots: &[SceneRobot],
        paths: &[ScenePath],
    ) -> Result<TaskCheck, SceneError> {
        let c = spec.get_ref();
        let link = c.link.get_ref();
        let mut links = Vec::new();
        for name in &c.robots {
            let Some(r) = robots.iter().position(|r| &r.name == name.get_ref()) else {
                return Err(self.error(
                    name.span(),
                    format!(
                        "`task_check` lists robot `{}`, which the scene does not define",
                        name.get_ref()
                    ),
                ));
            };
            let Some(body) = robots[r].model.body_index(link) else {
                return Err(self.error(
                    c.link.span(),
                    format!("robot `{}` has no link `{link}`", name.get_ref()),
                ));
            };
            links.push((r, body));
        }
        if links.is_empty() {
            return Err(self.error(
                spec.span(),
                "`task_check` needs at least one robot in `robots`".to_owned(),
            ));
        }
        if !(c.tolerance.is_finite() && c.tolerance > 0.0) {
            return Err(self.error(
                spec.span(),
                format!("`tolerance` must be positive, not {}", c.tolerance),
            ));
        }
        let curve = match (&c.circle, &c.path, c.point) {
            (None, None, Some(point)) => TaskCurve::Point(Vector3::from(point)),
            (Some(circle), None, None) => {
                let normal = Vector3::from(circle.normal);
                if !(circle.radius > 0.0 && normal.norm() > 1e-9) {
                    return Err(self.error(
                        spec.span(),
                        "a `circle` needs a positive radius and a non-zero normal".to_owned(),
                    ));
                }
                TaskCurve::Circle {
                    center: Vector3::from(circle.center),
                    radius: circle.radius,
                    normal: normal.normalize(),
                }
            }
            (None, Some(name), None) => {
                let Some(index) = paths.iter().position(|p| &p.name == name.get_ref()) else {
                    return Err(self.error(
                        name.span(),
                        format!("no `[[path]]` named `{}`", name.get_ref()),
                    ));
                };
                let points = (0..=512)
                    .map(|i| {
                        paths[index]
                            .points
                            .sample(i as f64 / 512.0)
                            .translation
                            .vector
                    })
                    .collect();
                TaskCurve::Path { index, points }
            }
            _ => {
                return Err(self.error(
                    spec.span(),
                    "a `task_check` has one of a `circle`, a `path` or a `point`".to_owned(),
                ));
            }
        };
        let per_axis = self.per_axis_tolerance(c, spec.span(), &curve)?;
        let names: Vec<&str> = c.robots.iter().map(|n| n.get_ref().as_str()).collect();
        Ok(TaskCheck {
            links,
            curve,
            tolerance: c.tolerance,
            per_axis,
            label: format!("{}/{link}", names.join("+")),
        })
    }

    /// A task check's `tolerance_box` or `tolerance_profile` (paths only)
    /// as (s, Δ) keys.
    fn per_axis_tolerance(
        &self,
        c: &crate::scene::format::TaskCheckSpec,
        span: Range<usize>,
        curve: &TaskCurve,
    ) -> Result<Option<AxisTolerance>, SceneError> {
        let keys: Vec<f64> = match (&c.tolerance_box, &c.tolerance_profile) {
            (None, None) => return Ok(None),
            (Some(_), Some(_)) => {
                return Err(self.error(
                    span,
                    "a `task_check` has a `tolerance_box` or a `tolerance_profile`, not both"
                        .to_owned(),
                ));
            }
            (Some(b), None) => vec![0.0, b[0], b[1], b[2]],
            (None, Some(profile)) => profile.get_ref().clone(),
        };
        if !matches!(curve, TaskCurve::Path { .. }) {
            return Err(self.error(
                span,
                "a per-axis tolerance needs a `path` (its parameter s)".to_owned(),
            ));
        }
        let bad = |why: &str| {
            let at = c
                .tolerance_profile
                .as_ref()
                .map_or(span.clone(), Spanned::span);
            self.error(at, format!("`tolerance_profile`/`tolerance_box`: {why}"))
        };
        if keys.is_empty() || !keys.len().is_multiple_of(4) {
            return Err(bad("expected groups of four numbers: s, Δx, Δy, Δz"));
        }
        let keys: Vec<(f64, Vector3<f64>)> = keys
            .chunks(4)
            .map(|k| (k[0], Vector3::new(k[1], k[2], k[3])))
            .collect();
        if keys.iter().any(|(s, d)| {
            !(0.0..=1.0).contains(s) || d.iter().any(|x| !(x.is_finite() && *x >= 0.0))
        }) {
            return Err(bad(
                "s must be within [0, 1] and every Δ finite and not negative",
            ));
        }
        if keys.windows(2).any(|w| w[1].0 <= w[0].0) {
            return Err(bad("s must increase from key to key"));
        }
        Ok(Some(keys))
    }

    fn robot(
        &self,
        spec: &Spanned<RobotSpec>,
        settings: &Settings,
    ) -> Result<SceneRobot, SceneError> {
        let r = spec.get_ref();
        let base = self.placement(spec.span(), r.position, r.rpy, r.quaternion)?;
        // `package://` URIs through the package path, like a URDF's meshes.
        let urdf_path = if r.urdf.get_ref().starts_with("package://") {
            self.packages
                .resolve(r.urdf.get_ref(), self.file)
                .map_err(|e| {
                    self.error(r.urdf.span(), format!("robot `{}`: {e}", r.name.get_ref()))
                })?
        } else {
            self.resolve(r.urdf.get_ref())
        };
        let options = ModelOptions {
            floating_base: r.floating_base,
            joint_types: r.joint_types.clone(),
        };
        let mut model = RobotModel::load(&urdf_path, self.packages, &options)
            .map_err(|e| self.error(r.urdf.span(), format!("robot `{}`: {e}", r.name.get_ref())))?;
        // Every message about the robot names it as the scene does.
        model.name = r.name.get_ref().clone();
        let zero: Vec<f64> = model
            .joints
            .iter()
            .map(|j| 0.0_f64.clamp(j.limits.lower, j.limits.upper))
            .collect();
        let name = r.name.get_ref();
        let initial = match &r.initial {
            Some(table) => self.joint_values(
                &model,
                name,
                table.get_ref(),
                table.span(),
                zero,
                "initial value",
            )?,
            None => zero,
        };
        let trajectory = match &r.trajectory {
            Some(spec) => Some(self.robot_trajectory(&model, name, spec, &initial)?),
            None => None,
        };
        let links = r.ignore_links.iter().chain(r.ignore_pairs.iter().flatten());
        if let Some(unknown) = links.clone().find(|l| model.body_index(l).is_none()) {
            return Err(self.error(
                spec.span(),
                format!(
                    "robot `{}` has no link `{unknown}` (in `ignore_links` or `ignore_pairs`)",
                    r.name.get_ref()
                ),
            ));
        }
        if let Some(payload) = &r.payload {
            self.add_payload(&mut model, name, payload)?;
        }
        let drive = self.drive(r, &model, settings)?;
        Ok(SceneRobot {
            name: r.name.get_ref().clone(),
            drive,
            model,
            base,
            initial,
            trajectory,
            collision: CollisionOptions {
                disabled: !r.collidable,
                convex_hulls: r.mesh_collision == MeshCollision::ConvexHull,
                ignored_links: r.ignore_links.clone(),
                ignored_pairs: r.ignore_pairs.clone(),
                may_touch: r.may_touch.iter().map(|n| n.get_ref().clone()).collect(),
            },
        })
    }

    /// Adds a robot's `payload` to its link's mass, centre of mass and
    /// inertia (the parallel-axis theorem about the combined centre).
    fn add_payload(
        &self,
        model: &mut RobotModel,
        robot: &str,
        spec: &Spanned<PayloadSpec>,
    ) -> Result<(), SceneError> {
        let p = spec.get_ref();
        let bad = |why: String| self.error(spec.span(), format!("robot `{robot}`: payload: {why}"));
        let Some(index) = model.body_index(&p.link) else {
            return Err(bad(format!("the robot has no link `{}`", p.link)));
        };
        if !(p.mass.is_finite() && p.mass > 0.0 && p.mass <= MAX_PAYLOAD) {
            return Err(bad(format!(
                "`mass` must be in (0, {MAX_PAYLOAD}] kg, not {}",
                p.mass
            )));
        }
        let finite = |v: &[f64; 3]| v.iter().all(|x| x.is_finite() && x.abs() <= MAX_EXTENT);
        if !finite(&p.com) || !finite(&p.inertia) || p.inertia.iter().any(|i| *i < 0.0) {
            return Err(bad(
                "`com` must be finite and within 10 km, `inertia` finite and not negative"
                    .to_owned(),
            ));
        }
        let body = &mut model.bodies[index];
        let (m1, m2) = (body.mass, p.mass);
        let c2 = Vector3::from(p.com);
        let com = (body.com * m1 + c2 * m2) / (m1 + m2);
        // Each part's inertia moved to the combined centre: I + m (|d|² 1 − d dᵀ).
        let shifted = |inertia: Matrix3<f64>, m: f64, d: Vector3<f64>| {
            inertia + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m
        };
        body.inertia = shifted(body.inertia, m1, body.com - com)
            + shifted(
                Matrix3::from_diagonal(&Vector3::from(p.inertia)),
                m2,
                c2 - com,
            );
        body.com = com;
        body.mass = m1 + m2;
        Ok(())
    }

    /// Every name in a robot's `may_touch` is another robot or an obstacle.
    fn check_may_touch(
        &self,
        spec: &RobotSpec,
        robots: &[SceneRobot],
        obstacles: &[SceneObstacle],
    ) -> Result<(), SceneError> {
        let own = spec.name.get_ref();
        for name in &spec.may_touch {
            let known = robots
                .iter()
                .any(|r| r.name == *name.get_ref() && r.name != *own)
                || obstacles.iter().any(|o| o.name == *name.get_ref());
            if !known {
                return Err(self.error(
                    name.span(),
                    format!(
                        "robot `{own}` may touch `{}`, which is neither an obstacle nor another robot",
                        name.get_ref()
                    ),
                ));
            }
        }
        Ok(())
    }

    fn shape(&self, span: Range<usize>, shape: &ShapeSpec) -> Result<ShapeSpec, SceneError> {
        let ok = |v: &[f64]| v.iter().all(|x| representable_size(*x));
        let valid = match shape {
            ShapeSpec::Box { size } => ok(size),
            ShapeSpec::Sphere { radius } => ok(&[*radius]),
            ShapeSpec::Cylinder { radius, length } | ShapeSpec::Capsule { radius, length } => {
                ok(&[*radius, *length])
            }
            ShapeSpec::Mesh {
                file,
                scale,
                convex_hull,
            } => {
                let resolved = self.resolve(file);
                if !resolved.is_file() {
                    return Err(self.error(
                        span,
                        format!("mesh file {} does not exist", resolved.display()),
                    ));
                }
                if !ok(scale) {
                    return Err(self.error(
                        span,
                        format!("mesh `scale` must be from {MIN_SIZE} to {MAX_EXTENT}"),
                    ));
                }
                return Ok(ShapeSpec::Mesh {
                    file: resolved.to_string_lossy().into_owned(),
                    scale: *scale,
                    convex_hull: *convex_hull,
                });
            }
        };
        if valid {
            Ok(shape.clone())
        } else {
            Err(self.error(
                span,
                format!("shape sizes must be from {MIN_SIZE} to {MAX_EXTENT} m: {shape:?}"),
            ))
        }
    }

    /// How robot `r` is driven: kinematic without physics or when asked;
    /// otherwise motors with the default gains and the scene's overrides.
    fn drive(
        &self,
        r: &RobotSpec,
        model: &RobotModel,
        settings: &Settings,
    ) -> Result<Drive, SceneError> {
        let name = r.name.get_ref();
        let asked = r.mode.as_ref().map(|m| (*m.get_ref(), m.span()));
        let dynamic = match asked {
            Some((DriveMode::Dynamic, span)) if !settings.physics => {
                return Err(self.error(
                    span,
                    format!(
                        "robot `{name}`: `mode = \"dynamic\"` needs `physics = true` in [simulation]"
                    ),
                ));
            }
            Some((mode, _)) => mode == DriveMode::Dynamic,
            None => settings.physics,
        };
        if !dynamic {
            return Ok(Drive::Kinematic);
        }
        let control = &r.control;
        if !(control.frequency.is_finite() && control.frequency > 0.0) {
            return Err(self.error(
                r.name.span(),
                format!("robot `{name}`: `control.frequency` must be positive"),
            ));
        }
        let n = model.joints.len();
        let mut motors = MotorSettings {
            frequency: control.frequency,
            gravity_compensation: control.gravity_compensation,
            kp: vec![None; n],
            kd: vec![None; n],
        };
        for (table, values) in [(&control.kp, &mut motors.kp), (&control.kd, &mut motors.kd)] {
            // Patterns (`*` for any run of characters) first, so that a
            // joint's own name wins over them.
            let (patterns, names): (Vec<_>, Vec<_>) =
                table.iter().partition(|(k, _)| k.contains('*'));
            for (joint, gain) in patterns.into_iter().chain(names) {
                let matching: Vec<usize> = (0..n)
                    .filter(|&i| name_matches(joint, &model.joints[i].name))
                    .collect();
                if matching.is_empty() {
                    return Err(self.error(
                        r.name.span(),
                        format!("robot `{name}`: `control` names no joint of it: `{joint}`"),
                    ));
                }
                if !(gain.is_finite() && *gain >= 0.0) {
                    return Err(self.error(
                        r.name.span(),
                        format!("robot `{name}`: gain {gain} of `{joint}` must be ≥ 0"),
                    ));
                }
                for i in matching {
                    values[i] = Some(*gain);
                }
            }
        }
        Ok(Drive::Dynamic(motors))
    }

    fn obstacle(
        &self,
        spec: &Spanned<ObstacleSpec>,
        settings: &Settings,
        paths: &[ScenePath],
    ) -> Result<SceneObstacle, SceneError> {
        let o = spec.get_ref();
        let name = o.name.get_ref();
        let free = match &o.mass {
            None => None,
            Some(mass) => {
                let fail =
                    |why: &str| Err(self.error(mass.span(), format!("obstacle `{name}`: {why}")));
                if !settings.physics {
                    return fail(
                        "`mass` makes it a free body, which needs `physics = true` in [simulation]",
                    );
                }
                if o.trajectory.is_some() {
                    return fail("a free body (`mass`) cannot also follow a `trajectory`");
                }
                if !(mass.get_ref().is_finite() && *mass.get_ref() > 0.0) {
                    return fail("`mass` must be positive");
                }
                if !(o.friction >= 0.0 && (0.0..=1.0).contains(&o.restitution)) {
                    return fail("`friction` must be ≥ 0 and `restitution` within [0, 1]");
                }
                Some(FreeBody {
                    mass: *mass.get_ref(),
                    friction: o.friction,
                    restitution: o.restitution,
                })
            }
        };
        let shape = self.shape(spec.span(), &o.shape)?;
        let (motion, moving) = match &o.trajectory {
            Some(trajectory) => (self.trajectory(trajectory, paths)?, true),
            None => {
                let pose = self.placement(spec.span(), o.position, o.rpy, o.quaternion)?;
                (
                    Keyframes::new(vec![0.0], vec![pose], Interpolation::Linear, false),
                    false,
                )
            }
        };
        Ok(SceneObstacle {
            name: o.name.get_ref().clone(),
            shape,
            motion,
            moving,
            collidable: o.collidable,
            known: o.known,
            free,
        })
    }

    fn trajectory(
        &self,
        spec: &Spanned<TrajectorySpec>,
        paths: &[ScenePath],
    ) -> Result<Keyframes, SceneError> {
        let t = spec.get_ref();
        match (&t.path, t.duration) {
            (Some(name), Some(duration)) if t.waypoints.is_empty() => {
                let Some(path) = paths.iter().find(|p| &p.name == name) else {
                    let known: Vec<&str> = paths.iter().map(|p| p.name.as_str()).collect();
                    return Err(self.error(
                        spec.span(),
                        format!(
                            "no path `{name}` to follow; the scene's paths: [{}]",
                            known.join(", ")
                        ),
                    ));
                };
                if !(duration.is_finite() && duration > 0.0) {
                    return Err(self.error(
                        spec.span(),
                        format!("`duration` must be positive, not {duration}"),
                    ));
                }
                return Ok(path.points.retimed(duration, t.looping));
            }
            (None, None) => {}
            _ => {
                return Err(self.error(
                    spec.span(),
                    "a trajectory has either `waypoints`, or a `path` to follow with its `duration` (s)".to_owned(),
                ));
            }
        }
        if t.waypoints.len() < 2 {
            return Err(self.error(
                spec.span(),
                "a trajectory needs at least two waypoints".to_owned(),
            ));
        }
        let mut keys = Vec::new();
        let mut poses = Vec::new();
        for (i, w) in t.waypoints.iter().enumerate() {
            if !w.t.is_finite() || keys.last().is_some_and(|&prev| w.t <= prev) {
                return Err(self.error(
                    spec.span(),
                    format!(
                        "waypoint {} has time {}: times must be finite and strictly increasing",
                        i + 1,
                        w.t
                    ),
                ));
            }
            keys.push(w.t);
            let pose = self.placement(spec.span(), w.position, w.rpy, w.quaternion);
            poses.push(pose.map_err(|e| e.prefixed(&format!("waypoint {}", i + 1)))?);
        }
        Ok(Keyframes::new(
            keys,
            poses,
            interpolation(t.interpolation),
            t.looping,
        ))
    }

    fn sensor(
        &self,
        spec: &Spanned<SensorSpec>,
        robots: &[SceneRobot],
    ) -> Result<super::sensors::SceneSensor, SceneError> {
        use super::sensors::{DepthCamera, Mount, Projection, ProximitySensor, SensorKind, Volume};
        let s = spec.get_ref();
        let name = s.name.get_ref();
        let fail =
            |message: String| Err(self.error(spec.span(), format!("sensor `{name}`: {message}")));
        let offset = self.placement(spec.span(), s.position, s.rpy, s.quaternion)?;
        let link = match (&s.robot, &s.link) {
            (None, None) => None,
            (Some(robot), Some(link)) => {
                let Some(r) = robots.iter().position(|x| &x.name == robot) else {
                    return fail(format!("no robot `{robot}` in the scene"));
                };
                let Some(b) = robots[r].model.body_index(link) else {
                    return fail(format!("robot `{robot}` has no link `{link}`"));
                };
                Some((r, b))
            }
            _ => {
                return fail(
                    "`robot` and `link` go together (or neither, for a sensor in the world)"
                        .to_owned(),
                );
            }
        };
        let positive = |value: Option<f64>, default: f64, what: &str| -> Result<f64, SceneError> {
            let v = value.unwrap_or(default);
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(self.error(
                    spec.span(),
                    format!("sensor `{name}`: `{what}` must be positive, not {v}"),
                ))
            }
        };
        let kind = match s.kind {
            SensorType::DepthCamera => {
                let [width, height] = s.resolution.unwrap_or([320, 240]);
                if width == 0 || height == 0 || width * height > 16_000_000 {
                    return fail(format!(
                        "resolution {width} × {height} must be 1 to 16 million pixels"
                    ));
                }
                let projection = match s.ortho_height {
                    Some(h) => Projection::Orthographic {
                        height: positive(Some(h), 1.0, "ortho_height")?,
                    },
                    None => {
                        let fov = positive(s.fov, 60.0, "fov")?;
                        if fov >= 180.0 {
                            return fail(format!("`fov` must be under 180 degrees, not {fov}"));
                        }
                        Projection::Perspective {
                            fov_y: fov.to_radians(),
                        }
                    }
                };
                let near = positive(s.near, 0.05, "near")?;
                let far = positive(s.far, 10.0, "far")?;
                if far <= near {
                    return fail(format!("`far` ({far}) must exceed `near` ({near})"));
                }
                SensorKind::DepthCamera(DepthCamera {
                    width,
                    height,
                    projection,
                    near,
                    far,
                })
            }
            SensorType::Proximity => {
                let angle = positive(s.angle, 20.0, "angle")?;
                if angle >= 90.0 {
                    return fail(format!("`angle` must be under 90 degrees, not {angle}"));
                }
                let half = angle.to_radians();
                let volume = match s.volume {
                    VolumeSpec::Ray => Volume::Ray,
                    VolumeSpec::Cone => Volume::Cone { half_angle: half },
                    VolumeSpec::Pyramid => Volume::Pyramid {
                        half_x: half,
                        half_y: half,
                    },
                };
                let rays = s.rays.unwrap_or(8);
                if !(2..=256).contains(&rays) {
                    return fail(format!("`rays` must be 2 to 256, not {rays}"));
                }
                SensorKind::Proximity(ProximitySensor {
                    volume,
                    range: positive(s.range, 1.0, "range")?,
                    rays,
                })
            }
            SensorType::ForceTorque => {
                if link.is_none() {
                    return fail(
                        "a force/torque sensor needs the `robot` and `link` whose joint it is in"
                            .to_owned(),
                    );
                }
                SensorKind::ForceTorque
            }
        };
        Ok(super::sensors::SceneSensor {
            name: name.clone(),
            kind,
            mount: Mount { link, offset },
        })
    }

    fn path(&self, spec: &Spanned<PathSpec>) -> Result<ScenePath, SceneError> {
        let p = spec.get_ref();
        if p.points.len() < 2 {
            return Err(self.error(
                spec.span(),
                "a path needs at least two control points".to_owned(),
            ));
        }
        let mut poses = p
            .points
            .iter()
            .enumerate()
            .map(|(i, c): (usize, &PlacementSpec)| {
                self.placement(spec.span(), c.position, c.rpy, c.quaternion)
                    .map_err(|e| e.prefixed(&format!("control point {}", i + 1)))
            })
            .collect::<Result<Vec<_>, _>>()?;
        if p.closed {
            poses.push(poses[0]);
        }
        // Key each point by its cumulative chord length, normalised to [0, 1].
        let mut keys = vec![0.0];
        for w in poses.windows(2) {
            let d = (w[1].translation.vector - w[0].translation.vector).norm();
            keys.push(keys.last().copied().unwrap_or(0.0) + d);
        }
        let total = keys.last().copied().unwrap_or(0.0);
        if keys.windows(2).any(|w| w[1] <= w[0]) {
            return Err(self.error(
                spec.span(),
                "consecutive control points must be at different positions".to_owned(),
            ));
        }
        keys.iter_mut().for_each(|k| *k /= total);
        Ok(ScenePath {
            name: p.name.get_ref().clone(),
            points: Keyframes::new(keys, poses, interpolation(p.interpolation), p.closed),
        })
    }

    fn controllers(
        &self,
        raw: &SceneFile,
        robots: &[SceneRobot],
        settings: &Settings,
    ) -> Result<Vec<SceneController>, SceneError> {
        let mut names: HashMap<&str, ()> = HashMap::new();
        let mut owner: HashMap<usize, &str> = HashMap::new();
        let mut controllers = Vec::new();
        for spec in &raw.controller {
            let c = spec.get_ref();
            let name = c.name.get_ref();
            if names.insert(name, ()).is_some() {
                return Err(self.error(
                    c.name.span(),
                    format!("controller name `{name}` is used twice"),
                ));
            }
            if c.plugin.get_ref().trim().is_empty() {
                return Err(self.error(c.plugin.span(), "`plugin` must name a plugin".to_owned()));
            }
            let mut indices = Vec::new();
            for robot in &c.robots {
                let Some(index) = robots.iter().position(|r| &r.name == robot.get_ref()) else {
                    return Err(self.error(
                        robot.span(),
                        format!(
                            "controller `{name}` lists robot `{}`, which the scene does not define",
                            robot.get_ref()
                        ),
                    ));
                };
                if robots[index].trajectory.is_some() {
                    return Err(self.error(
                        robot.span(),
                        format!("robot `{}` follows its scene `trajectory`; a controller cannot drive it too", robot.get_ref()),
                    ));
                }
                if let Some(other) = owner.insert(index, name) {
                    let message = if other == name {
                        format!(
                            "controller `{name}` lists robot `{}` twice",
                            robot.get_ref()
                        )
                    } else {
                        format!(
                            "robot `{}` is already controlled by `{other}`; a robot has one controller",
                            robot.get_ref()
                        )
                    };
                    return Err(self.error(robot.span(), message));
                }
                indices.push(index);
            }
            let budget = |value: &Option<Spanned<f64>>, default: f64, what: &str| match value {
                Some(v) => self.positive(v, what),
                None => Ok(default),
            };
            controllers.push(SceneController {
                name: name.clone(),
                plugin: c.plugin.get_ref().clone(),
                robots: indices,
                priority: c.priority,
                planning_budget: budget(
                    &c.planning_budget,
                    settings.planning_budget,
                    "`planning_budget`",
                )?,
                step_budget: budget(&c.step_budget, settings.step_budget, "`step_budget`")?,
                parameters: c
                    .parameters
                    .as_ref()
                    .map(|p| p.get_ref().clone())
                    .unwrap_or_default(),
                at: self.locate(c.name.span()),
                parameters_at: self
                    .locate(c.parameters.as_ref().map_or(c.name.span(), |p| p.span())),
                isolation: c.isolation,
            });
        }
        Ok(controllers)
    }
}

fn interpolation(spec: InterpolationSpec) -> Interpolation {
    match spec {
        InterpolationSpec::Linear => Interpolation::Linear,
        InterpolationSpec::Smooth => Interpolation::Smooth,
    }
}

/// Whether `name` matches `pattern`, where `*` stands for any run of
/// characters (`"L*Pitch"` matches `LHipPitch`); without `*`, equality.
fn name_matches(pattern: &str, name: &str) -> bool {
    let mut parts = pattern.split('*');
    let first = parts.next().unwrap_or_default();
    let Some(mut rest) = name.strip_prefix(first) else {
        return false;
    };
    let parts: Vec<&str> = parts.collect();
    let Some((last, middle)) = parts.split_last() else {
        return rest.is_empty();
    };
    for part in middle {
        match rest.find(part) {
            Some(at) => rest = &rest[at + part.len()..],
            None => return false,
        }
    }
    rest.len() >= last.len() && rest.ends_with(last)
}

#[cfg(test)]
mod tests {
    use super::name_matches;

    #[test]
    fn gain_patterns_match_runs_of_characters() {
        for (pattern, name, matches) in [
            ("*", "LKneePitch", true),
            ("LKneePitch", "LKneePitch", true),
            ("LKnee", "LKneePitch", false),
            ("L*Pitch", "LHipPitch", true),
            ("L*Pitch", "RHipPitch", false),
            ("*Knee*", "RKneePitch", true),
            ("*Roll", "LHipPitch", false),
            ("a*b*a", "aba", true),
            ("a*b*a", "ab", false),
            ("a*b*a", "abba", true),
        ] {
            assert_eq!(name_matches(pattern, name), matches, "{pattern} ~ {name}");
        }
    }
}
