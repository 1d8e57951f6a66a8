//! The safe SDK: what a plugin author implements and calls.
//!
//! Implement [`Plugin`] for a type, then export it with
//! [`export_plugin!`](crate::export_plugin). No `unsafe`, no `R*` types.

use crate::termination::{Caller, Stop};
use std::fmt;

use abi_stable::std_types::{RSlice, RSliceMut, RStr, RString, RVec};
use nalgebra::{
    DMatrix, Isometry3, Matrix3xX, Matrix6xX, Quaternion, Translation3, UnitQuaternion, Vector3,
};

use crate::abi::{
    self, FrameId, HostErrorKind, HostRef, ObjectRef, ParamValue, PlanStatus, RobotId,
};
use crate::settings::{Settings, Value};

pub use crate::abi::{BuiltinPlanner, IkGoalKind, IkOutcome, JointKind, JointLimits, PlanStop};

/// An error a plugin returns from a message; the host disables the instance
/// and reports the message with the plugin's name.
#[derive(Debug, Clone, PartialEq)]
pub struct PluginError(pub String);

impl PluginError {
    /// An error with this message.
    pub fn new(message: impl Into<String>) -> Self {
        PluginError(message.into())
    }
}

impl fmt::Display for PluginError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for PluginError {}

impl From<String> for PluginError {
    fn from(message: String) -> Self {
        PluginError(message)
    }
}

impl From<&str> for PluginError {
    fn from(message: &str) -> Self {
        PluginError(message.to_owned())
    }
}

impl From<Stop> for abi::PlanStop {
    fn from(stop: Stop) -> Self {
        match stop {
            Stop::Finished => abi::PlanStop::Finished,
            Stop::TimeLimit => abi::PlanStop::TimeLimit,
            Stop::IterationLimit => abi::PlanStop::IterationLimit,
            Stop::Cancelled => abi::PlanStop::Cancelled,
        }
    }
}

impl From<HostError> for PluginError {
    fn from(error: HostError) -> Self {
        PluginError(error.to_string())
    }
}

/// An error returned by a [`Host`] call.
#[derive(Debug, Clone, PartialEq)]
pub struct HostError {
    /// The category of the failure.
    pub kind: HostErrorKind,
    /// What was wrong, naming the object and the value.
    pub message: String,
}

impl From<HostError> for abi::HostError {
    fn from(error: HostError) -> Self {
        abi::HostError {
            kind: error.kind,
            message: error.message.into(),
        }
    }
}

impl fmt::Display for HostError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for HostError {}

impl From<abi::HostError> for HostError {
    fn from(error: abi::HostError) -> Self {
        HostError {
            kind: error.kind,
            message: error.message.into_string(),
        }
    }
}

/// What a plugin declares about itself: name, description, parameters.
#[derive(Debug, Clone)]
pub struct Manifest {
    pub(crate) name: String,
    pub(crate) description: String,
    pub(crate) parameters: Vec<abi::ParamSpec>,
    pub(crate) default_priority: i32,
    pub(crate) robots: (u32, u32),
}

impl Manifest {
    /// A manifest for the plugin that scenes call `name`.
    pub fn new(name: &str) -> Self {
        Manifest {
            name: name.to_owned(),
            description: String::new(),
            parameters: Vec::new(),
            default_priority: 0,
            robots: (0, u32::MAX),
        }
    }

    /// Declares how many robots one instance can drive; the host refuses a
    /// scene controller that lists fewer or more.
    pub fn robots(mut self, min: u32, max: u32) -> Self {
        self.robots = (min, max);
        self
    }

    /// Sets the one-paragraph description shown by `gantry plugins`.
    pub fn description(mut self, text: &str) -> Self {
        self.description = text.to_owned();
        self
    }

    /// Sets the step priority used when a scene gives none (lower first).
    pub fn default_priority(mut self, priority: i32) -> Self {
        self.default_priority = priority;
        self
    }

    /// Declares a real-valued parameter with its default and allowed range.
    pub fn number(self, name: &str, doc: &str, default: f64, min: f64, max: f64) -> Self {
        self.param(name, doc, ParamValue::Number(default), min, max)
    }

    /// Declares an integer parameter with its default and allowed range.
    pub fn integer(self, name: &str, doc: &str, default: i64, min: i64, max: i64) -> Self {
        self.param(
            name,
            doc,
            ParamValue::Integer(default),
            min as f64,
            max as f64,
        )
    }

    /// Declares a boolean parameter.
    pub fn flag(self, name: &str, doc: &str, default: bool) -> Self {
        let inf = f64::INFINITY;
        self.param(name, doc, ParamValue::Bool(default), -inf, inf)
    }

    /// Declares a string parameter.
    pub fn text(self, name: &str, doc: &str, default: &str) -> Self {
        let inf = f64::INFINITY;
        self.param(name, doc, ParamValue::Text(default.into()), -inf, inf)
    }

    /// Declares a list-of-numbers parameter; the range bounds every element.
    pub fn numbers(self, name: &str, doc: &str, default: &[f64], min: f64, max: f64) -> Self {
        self.param(name, doc, ParamValue::Numbers(default.into()), min, max)
    }

    fn param(self, name: &str, doc: &str, default: ParamValue, min: f64, max: f64) -> Self {
        self.param_spec(name, doc, default, (min, max))
    }

    /// Declares a parameter of any type with its allowed range (what
    /// [`settings!`](macro@crate::settings) writes for each field).
    pub fn parameter(self, name: &str, doc: &str, default: Value, range: (f64, f64)) -> Self {
        let default = match default {
            Value::Number(x) => ParamValue::Number(x),
            Value::Integer(i) => ParamValue::Integer(i),
            Value::Flag(b) => ParamValue::Bool(b),
            Value::Text(s) => ParamValue::Text(s.into()),
            Value::Numbers(v) => ParamValue::Numbers(v.into()),
        };
        self.param_spec(name, doc, default, range)
    }

    fn param_spec(
        mut self,
        name: &str,
        doc: &str,
        default: ParamValue,
        (min, max): (f64, f64),
    ) -> Self {
        self.parameters.push(abi::ParamSpec {
            name: name.into(),
            doc: doc.into(),
            default,
            min,
            max,
        });
        self
    }

    /// Declares every parameter of the settings struct `S` (see
    /// [`settings!`](macro@crate::settings)).
    pub fn settings<S: Settings>(self) -> Self {
        S::declare(self)
    }

    /// The declared parameters' names, in order.
    pub fn parameter_names(&self) -> Vec<&str> {
        self.parameters.iter().map(|p| p.name.as_str()).collect()
    }
}

/// The parameter values of one plugin instance, validated by the host
/// against the plugin's [`Manifest`] (types, ranges, defaults filled in).
#[derive(Debug, Clone, Default)]
pub struct Parameters {
    values: Vec<(String, ParamValue)>,
}

impl Parameters {
    pub(crate) fn from_abi(params: &[abi::Param]) -> Self {
        Parameters {
            values: params
                .iter()
                .map(|p| (p.name.to_string(), p.value.clone()))
                .collect(),
        }
    }

    fn get(&self, name: &str) -> Result<&ParamValue, PluginError> {
        self.values
            .iter()
            .find(|(key, _)| key == name)
            .map(|(_, value)| value)
            .ok_or_else(|| {
                PluginError(format!(
                    "parameter `{name}` is not declared in the manifest"
                ))
            })
    }

    fn wrong_type(name: &str, wanted: &str, found: &ParamValue) -> PluginError {
        PluginError(format!("parameter `{name}` is {found:?}, not {wanted}"))
    }

    /// A real-valued parameter (integers are widened).
    pub fn number(&self, name: &str) -> Result<f64, PluginError> {
        match self.get(name)? {
            ParamValue::Number(x) => Ok(*x),
            ParamValue::Integer(i) => Ok(*i as f64),
            other => Err(Self::wrong_type(name, "a number", other)),
        }
    }

    /// An integer parameter.
    pub fn integer(&self, name: &str) -> Result<i64, PluginError> {
        match self.get(name)? {
            ParamValue::Integer(i) => Ok(*i),
            other => Err(Self::wrong_type(name, "an integer", other)),
        }
    }

    /// A boolean parameter.
    pub fn flag(&self, name: &str) -> Result<bool, PluginError> {
        match self.get(name)? {
            ParamValue::Bool(b) => Ok(*b),
            other => Err(Self::wrong_type(name, "a boolean", other)),
        }
    }

    /// A string parameter.
    pub fn text(&self, name: &str) -> Result<&str, PluginError> {
        match self.get(name)? {
            ParamValue::Text(s) => Ok(s.as_str()),
            other => Err(Self::wrong_type(name, "a string", other)),
        }
    }

    /// A list-of-numbers parameter.
    pub fn numbers(&self, name: &str) -> Result<&[f64], PluginError> {
        match self.get(name)? {
            ParamValue::Numbers(v) => Ok(v.as_slice()),
            other => Err(Self::wrong_type(name, "a list of numbers", other)),
        }
    }
}

/// What an instance is created with.
#[derive(Debug, Clone)]
pub struct CreateContext {
    /// The instance's name in the scene.
    pub instance_name: String,
    /// The seed to draw all randomness from (same seed, same run).
    pub seed: u64,
    /// The instance's parameters.
    pub parameters: Parameters,
}

impl CreateContext {
    /// The instance's settings, read from its parameters (`S` is the
    /// struct the plugin's manifest declared with [`Manifest::settings`]).
    pub fn settings<S: Settings>(&self) -> Result<S, PluginError> {
        S::read(&self.parameters)
    }
}

/// The outcome of [`Plugin::start`]: an OMPL-like status and a message.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// How offline planning ended.
    pub status: PlanStatus,
    /// A short explanation.
    pub message: String,
}

impl Outcome {
    /// Nothing to plan offline; ready to step.
    pub fn ready() -> Self {
        Outcome::new(PlanStatus::Ready, "")
    }

    /// An outcome with this status and message.
    pub fn new(status: PlanStatus, message: impl Into<String>) -> Self {
        Outcome {
            status,
            message: message.into(),
        }
    }
}

/// A plugin's end-of-run report: a JSON object the host embeds in the run
/// report under the instance's name. Build it from a struct that derives
/// `serde::Serialize` with [`report`]. Wall-clock figures (planning times)
/// go in a `timing` object inside it: the host moves that to the run
/// report's `timing` section (written with `--timing` only), so that the
/// report of a seed is the same on any machine.
pub type Report = serde_json::Map<String, serde_json::Value>;

/// The report of a serializable struct (its fields, by name); a value that
/// is not a struct or map is refused.
pub fn report<T: serde::Serialize>(value: &T) -> Result<Report, PluginError> {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::Object(map)) => Ok(map),
        Ok(other) => Err(PluginError(format!(
            "a report must be a struct or a map, not {other}"
        ))),
        Err(e) => Err(PluginError(format!("the report cannot be serialized: {e}"))),
    }
}

/// The host, as a plugin sees it during one message.
pub struct Host<'a, 'h> {
    api: &'a mut HostRef<'h>,
}

impl<'a, 'h> Host<'a, 'h> {
    pub(crate) fn new(api: &'a mut HostRef<'h>) -> Self {
        Host { api }
    }

    /// Simulation time in seconds at the start of the current step.
    pub fn time(&self) -> f64 {
        self.api.time()
    }

    /// Simulation step length in seconds.
    pub fn dt(&self) -> f64 {
        self.api.dt()
    }

    /// Index of the current step.
    pub fn step_index(&self) -> u64 {
        self.api.step_index()
    }

    /// Planned duration of the simulation in seconds.
    pub fn duration(&self) -> f64 {
        self.api.duration()
    }

    /// True once the current call's time budget is spent or the user
    /// interrupted the run: the termination condition planners poll.
    pub fn should_stop(&self) -> bool {
        self.api.should_stop()
    }

    /// Wall-clock seconds left in the current call's budget.
    pub fn remaining_budget(&self) -> f64 {
        self.api.remaining_budget()
    }

    /// What the host says about going on, for a search's
    /// [`Termination`](crate::termination::Termination): go on, the
    /// message's budget is spent, or the user stopped the run
    /// ([`Host::should_stop`] told apart by the budget left).
    pub fn caller(&self) -> Caller {
        if !self.should_stop() {
            Caller::Go
        } else if self.remaining_budget() > 0.0 {
            Caller::Cancelled
        } else {
            Caller::BudgetSpent
        }
    }

    /// The robots assigned to this instance, in scene order.
    pub fn robots(&self) -> Vec<RobotId> {
        self.api.robots().into_vec()
    }

    /// Looks up a robot, obstacle or path by name (an error naming it
    /// when the scene has no such object).
    pub fn find_object(&self, name: &str) -> Result<ObjectRef, HostError> {
        self.api
            .find_object(RStr::from_str(name))
            .into_option()
            .ok_or_else(|| HostError {
                kind: HostErrorKind::UnknownObject,
                message: format!("the scene has no object `{name}`"),
            })
    }

    /// The scene name of an object.
    pub fn object_name(&self, object: ObjectRef) -> Result<String, HostError> {
        Ok(self.api.object_name(object).into_result()?.into_string())
    }

    /// The robot's scene name.
    pub fn robot_name(&self, robot: RobotId) -> Result<String, HostError> {
        self.object_name(robot_object(robot))
    }

    /// The world pose of an object at simulation time `time`.
    pub fn object_pose(&self, object: ObjectRef, time: f64) -> Result<Isometry3<f64>, HostError> {
        Ok(pose_to_isometry(
            self.api.object_pose(object, time).into_result()?,
        ))
    }

    /// The pose on a path at arc-length fraction `s` in [0, 1].
    pub fn path_pose(&self, path: ObjectRef, s: f64) -> Result<Isometry3<f64>, HostError> {
        Ok(pose_to_isometry(self.api.path_pose(path, s).into_result()?))
    }

    /// Names of the robot's actuated joints, in joint-vector order.
    pub fn joint_names(&self, robot: RobotId) -> Result<Vec<String>, HostError> {
        let names = self.api.joint_names(robot).into_result()?;
        Ok(names.into_iter().map(RString::into_string).collect())
    }

    /// Limits of the robot's actuated joints.
    pub fn joint_limits(&self, robot: RobotId) -> Result<Vec<JointLimits>, HostError> {
        Ok(self.api.joint_limits(robot).into_result()?.into_vec())
    }

    /// Writes the current joint positions into `out` (allocation-free).
    pub fn joint_positions(&self, robot: RobotId, out: &mut [f64]) -> Result<(), HostError> {
        Ok(self
            .api
            .joint_positions(robot, RSliceMut::from_mut_slice(out))
            .into_result()?)
    }

    /// A floating-base robot's configuration now, as the kinematics calls
    /// take it: base position, base quaternion (x, y, z, w), then the
    /// joints.
    pub fn floating_configuration(&self, robot: RobotId) -> Result<Vec<f64>, HostError> {
        let n = self.joint_names(robot)?.len();
        let base = self.object_pose(robot_object(robot), self.time())?;
        let mut q = Vec::with_capacity(7 + n);
        q.extend_from_slice(base.translation.vector.as_slice());
        q.extend_from_slice(base.rotation.coords.as_slice());
        q.resize(7 + n, 0.0);
        self.joint_positions(robot, &mut q[7..])?;
        Ok(q)
    }

    /// Writes the current joint velocities into `out` (allocation-free).
    pub fn joint_velocities(&self, robot: RobotId, out: &mut [f64]) -> Result<(), HostError> {
        Ok(self
            .api
            .joint_velocities(robot, RSliceMut::from_mut_slice(out))
            .into_result()?)
    }

    /// Writes the current joint position targets into `out`.
    pub fn joint_targets(&self, robot: RobotId, out: &mut [f64]) -> Result<(), HostError> {
        Ok(self
            .api
            .joint_targets(robot, RSliceMut::from_mut_slice(out))
            .into_result()?)
    }

    /// A link frame of a robot, by link name, for the kinematics calls.
    pub fn find_frame(&self, robot: RobotId, link: &str) -> Result<FrameId, HostError> {
        Ok(self
            .api
            .find_frame(robot, RStr::from_str(link))
            .into_result()?)
    }

    /// World pose of a link frame at joint positions `q`, the base where
    /// it is now; for a floating-base robot `q` may lead with a base pose
    /// (x, y, z, qx, qy, qz, qw, then the joints) and this call, the other
    /// kinematics and dynamics calls, `in_collision` and `min_distance` then
    /// answer for the robot standing there. Like every kinematics call, it
    /// works at any `q` and leaves the simulation alone.
    pub fn frame_pose(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        q: &[f64],
    ) -> Result<Isometry3<f64>, HostError> {
        let pose = self
            .api
            .frame_pose(robot, frame, RSlice::from_slice(q))
            .into_result()?;
        Ok(pose_to_isometry(pose))
    }

    /// The frame's Jacobian at `q` (world-aligned at the frame origin, linear
    /// rows first) into `out`, which must have one column per velocity
    /// variable: a floating base's six first (world linear velocity of the
    /// base origin, then world angular velocity), then one per joint.
    pub fn frame_jacobian(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        q: &[f64],
        out: &mut Matrix6xX<f64>,
    ) -> Result<(), HostError> {
        let out = RSliceMut::from_mut_slice(out.as_mut_slice());
        Ok(self
            .api
            .frame_jacobian(robot, frame, RSlice::from_slice(q), out)
            .into_result()?)
    }

    /// The time derivative J̇ of the frame's Jacobian at (`q`, `qd`).
    pub fn frame_jacobian_derivative(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        q: &[f64],
        qd: &[f64],
        out: &mut Matrix6xX<f64>,
    ) -> Result<(), HostError> {
        let out = RSliceMut::from_mut_slice(out.as_mut_slice());
        let (q, qd) = (RSlice::from_slice(q), RSlice::from_slice(qd));
        Ok(self
            .api
            .frame_jacobian_derivative(robot, frame, q, qd, out)
            .into_result()?)
    }

    /// The robot's total mass and world centre of mass at `q`.
    pub fn center_of_mass(&mut self, robot: RobotId, q: &[f64]) -> Result<CenterOfMass, HostError> {
        let com = self
            .api
            .center_of_mass(
                robot,
                RSlice::from_slice(q),
                RSliceMut::from_mut_slice(&mut []),
            )
            .into_result()?;
        Ok(CenterOfMass {
            mass: com.mass,
            position: Vector3::from(com.position),
        })
    }

    /// The 3×n Jacobian of the centre of mass at `q` into `out`.
    pub fn com_jacobian(
        &mut self,
        robot: RobotId,
        q: &[f64],
        out: &mut Matrix3xX<f64>,
    ) -> Result<(), HostError> {
        let out = RSliceMut::from_mut_slice(out.as_mut_slice());
        self.api
            .center_of_mass(robot, RSlice::from_slice(q), out)
            .into_result()?;
        Ok(())
    }

    /// Inverse dynamics τ = B(q) q̈ + n(q, q̇) under the scene's gravity.
    pub fn inverse_dynamics(
        &mut self,
        robot: RobotId,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        tau: &mut [f64],
    ) -> Result<(), HostError> {
        let (q, qd, qdd) = (
            RSlice::from_slice(q),
            RSlice::from_slice(qd),
            RSlice::from_slice(qdd),
        );
        Ok(self
            .api
            .inverse_dynamics(robot, q, qd, qdd, RSliceMut::from_mut_slice(tau))
            .into_result()?)
    }

    /// The mass matrix B(q) into `out` (n×n).
    pub fn mass_matrix(
        &mut self,
        robot: RobotId,
        q: &[f64],
        out: &mut DMatrix<f64>,
    ) -> Result<(), HostError> {
        let out = RSliceMut::from_mut_slice(out.as_mut_slice());
        Ok(self
            .api
            .mass_matrix(robot, RSlice::from_slice(q), out)
            .into_result()?)
    }

    /// Whether the robot at `q` touches an obstacle (as placed at
    /// simulation time `time`) or itself.
    pub fn in_collision(
        &mut self,
        robot: RobotId,
        q: &[f64],
        time: f64,
    ) -> Result<bool, HostError> {
        Ok(self
            .api
            .in_collision(robot, RSlice::from_slice(q), time)
            .into_result()?)
    }

    /// The robot's closest link–obstacle pair at `q` and `time` (the
    /// other robots included, where the collision world puts them); `None`
    /// with nothing to measure to.
    pub fn min_distance(
        &mut self,
        robot: RobotId,
        q: &[f64],
        time: f64,
    ) -> Result<Option<Proximity>, HostError> {
        let found = self
            .api
            .min_distance(robot, RSlice::from_slice(q), time)
            .into_result()?
            .into_option();
        Ok(found.map(|p| Proximity {
            distance: p.distance,
            link: p.link.into_string(),
            obstacle: p.obstacle.into_string(),
            link_point: Vector3::from(p.link_point),
            obstacle_point: Vector3::from(p.obstacle_point),
        }))
    }

    /// Whether `robot` moving straight in joint space from `from` to `to`
    /// keeps more than `margin` (m) from the obstacles and the other robots
    /// (as they are at simulation time `time`) all along the motion, not
    /// only at samples: the host walks the motion in steps no larger than
    /// its geometry proves safe (a bound on how far any link point moves
    /// per joint step), so the margin holds between the checked points too.
    /// Joint limits are not checked. Errors on a size mismatch, a
    /// non-finite value or a negative margin.
    pub fn motion_clear(
        &mut self,
        robot: RobotId,
        from: &[f64],
        to: &[f64],
        margin: f64,
        time: f64,
    ) -> Result<bool, HostError> {
        Ok(self
            .api
            .motion_clear(
                robot,
                RSlice::from_slice(from),
                RSlice::from_slice(to),
                margin,
                time,
            )
            .into_result()?)
    }

    /// Whether the straight motion `from` → `to` is collision-free at
    /// `time`, checked at least every `resolution` (largest joint change).
    pub fn motion_valid(
        &mut self,
        robot: RobotId,
        from: &[f64],
        to: &[f64],
        resolution: f64,
        time: f64,
    ) -> Result<bool, HostError> {
        let (from, to) = (RSlice::from_slice(from), RSlice::from_slice(to));
        Ok(self
            .api
            .motion_valid(robot, from, to, resolution, time)
            .into_result()?)
    }

    /// Plans a collision-free joint-space path from `start` to `goal` with
    /// one of the host's planners, stopping at the first of the options'
    /// time limit, their iteration limit, this message's budget and the
    /// user's stop (needs a host of plugin-api 0.1.1 or later).
    pub fn plan_motion(
        &mut self,
        robot: RobotId,
        start: &[f64],
        goal: &[f64],
        options: &MotionPlanOptions,
    ) -> Result<MotionPlan, HostError> {
        let (from, to) = (RSlice::from_slice(start), RSlice::from_slice(goal));
        let settings = abi::MotionPlanSettings {
            planner: options.planner,
            time_limit: options.time_limit,
            range: options.range,
            resolution: options.resolution,
            seed: options.seed,
            time: options.time,
        };
        let max_iterations = match options.max_iterations {
            None => 0,
            Some(0) => {
                return Err(HostError {
                    kind: HostErrorKind::InvalidValue,
                    message: "plan_motion: max_iterations must be at least 1 (None: no limit)"
                        .to_owned(),
                });
            }
            Some(n) => n,
        };
        let reply = self
            .api
            .plan_motion_limited(robot, from, to, settings, max_iterations)
            .into_result()?;
        let n = start.len().max(1);
        Ok(MotionPlan {
            status: reply.path.status,
            waypoints: reply
                .path
                .waypoints
                .chunks(n)
                .map(<[f64]>::to_vec)
                .collect(),
            collision_checks: reply.path.collision_checks,
            seconds: reply.path.seconds,
            iterations: reply.iterations,
            stopped_by: reply.stopped_by,
        })
    }

    /// Inverse kinematics of `frame` from the seed `q0`: its position,
    /// orientation or both (`goal`) reach `target`, with the options'
    /// random restarts.
    pub fn inverse_kinematics(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        target: &Isometry3<f64>,
        goal: IkGoalKind,
        q0: &[f64],
        options: &IkOptions,
    ) -> Result<IkSolution, HostError> {
        let request = abi::IkRequest {
            target: isometry_to_pose(target),
            goal,
            restarts: options.restarts,
            seed: options.seed,
        };
        let reply = self
            .api
            .inverse_kinematics(robot, frame, request, RSlice::from_slice(q0))
            .into_result()?;
        Ok(IkSolution {
            q: reply.q.into_vec(),
            outcome: reply.outcome,
            error: reply.error,
            iterations: reply.iterations,
        })
    }

    /// Sets the joint position targets of one of this instance's robots.
    /// NaN, infinite or out-of-limit values are refused (the previous targets
    /// stay) with an error naming the joint.
    pub fn set_joint_targets(&mut self, robot: RobotId, targets: &[f64]) -> Result<(), HostError> {
        Ok(self
            .api
            .set_joint_targets(robot, RSlice::from_slice(targets))
            .into_result()?)
    }

    /// Sets one point of a planned trajectory for one of this instance's
    /// robots: position targets `q`, velocity targets `qd` and feed-forward
    /// torques `tau` (N·m or N, as the plan's inverse dynamics gave them;
    /// empty for none). Under `physics`, a dynamic robot's motors then
    /// apply τ = Kp (q − q_now) + Kd (q̇ − q̇_now) + τ_ff, the feed-forward
    /// taking the place of gravity compensation, until the next call or
    /// [`Host::set_joint_targets`]; a kinematic robot moves toward `q` as
    /// with [`Host::set_joint_targets`]. NaN, out-of-limit positions,
    /// velocities over a joint's limit and torques over its effort limit are
    /// refused (nothing changes) with an error naming the joint.
    pub fn set_joint_trajectory_point(
        &mut self,
        robot: RobotId,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
    ) -> Result<(), HostError> {
        Ok(self
            .api
            .set_joint_trajectory_point(
                robot,
                RSlice::from_slice(q),
                RSlice::from_slice(qd),
                RSlice::from_slice(tau),
            )
            .into_result()?)
    }

    /// Switches one of this instance's robots to velocity control toward
    /// `velocities` (rad/s or m/s) until the next
    /// [`Host::set_joint_targets`]. NaN or values over a joint's velocity
    /// limit are refused with an error naming the joint.
    pub fn set_joint_velocity_targets(
        &mut self,
        robot: RobotId,
        velocities: &[f64],
    ) -> Result<(), HostError> {
        Ok(self
            .api
            .set_joint_velocity_targets(robot, RSlice::from_slice(velocities))
            .into_result()?)
    }

    /// Appends `value` to this instance's graph stream `name` (recorded as
    /// `<instance>/<name>` with `gantry run --record`, plotted by `gantry
    /// plot`): task errors, costs, anything worth a curve over time.
    pub fn record_value(&mut self, name: &str, value: f64) -> Result<(), HostError> {
        Ok(self
            .api
            .record_value(RStr::from_str(name), value)
            .into_result()?)
    }

    /// Renders depth camera `sensor` into `out` (resized; row-major from the
    /// top-left pixel; depth along the camera's +z in m, `inf` for nothing
    /// in range) and returns its size.
    pub fn depth_image(
        &mut self,
        sensor: &str,
        out: &mut Vec<f32>,
    ) -> Result<ImageSize, HostError> {
        let mut buffer = RVec::from(std::mem::take(out));
        let size = self
            .api
            .depth_image(RStr::from_str(sensor), &mut buffer)
            .into_result();
        *out = buffer.into_vec();
        let size = size?;
        Ok(ImageSize {
            width: size.width as usize,
            height: size.height as usize,
        })
    }

    /// The world points depth camera `sensor` sees now.
    pub fn point_cloud(&mut self, sensor: &str) -> Result<Vec<nalgebra::Vector3<f64>>, HostError> {
        let mut buffer = RVec::new();
        self.api
            .point_cloud(RStr::from_str(sensor), &mut buffer)
            .into_result()?;
        Ok(buffer
            .chunks_exact(3)
            .map(|p| nalgebra::Vector3::new(p[0], p[1], p[2]))
            .collect())
    }

    /// The nearest surface proximity sensor `sensor` detects now, if any.
    pub fn proximity(&mut self, sensor: &str) -> Result<Option<Detection>, HostError> {
        let found = self.api.proximity(RStr::from_str(sensor)).into_result()?;
        Ok(found.into_option().map(|d| Detection {
            distance: d.distance,
            point: Vector3::from(d.point),
            object: d.object.into_string(),
        }))
    }

    /// What force/torque sensor `sensor` measures now, in its own frame
    /// (the torque about its origin).
    pub fn force_torque(&mut self, sensor: &str) -> Result<Wrench, HostError> {
        let w = self
            .api
            .force_torque(RStr::from_str(sensor))
            .into_result()?;
        Ok(Wrench {
            force: Vector3::from(w.force),
            torque: Vector3::from(w.torque),
        })
    }

    /// What the ground and the obstacles exert on link `frame` of a robot
    /// under physics, over the last step: the sum of its contact forces and
    /// their moment about the link frame's origin, world axes (zero when the
    /// link touches nothing). Errors for a robot that runs kinematically.
    pub fn contact_wrench(&mut self, robot: RobotId, frame: FrameId) -> Result<Wrench, HostError> {
        let w = self.api.contact_wrench(robot, frame).into_result()?;
        Ok(Wrench {
            force: Vector3::from(w.force),
            torque: Vector3::from(w.torque),
        })
    }

    /// The centre of pressure of all of a robot's contacts over the last
    /// step — its measured ZMP: the point of the horizontal plane at the
    /// contacts' mean height (weighted by their vertical force) about which
    /// their moment has no horizontal part; `None` when the robot is in the
    /// air. Errors for a robot that runs kinematically.
    pub fn center_of_pressure(
        &mut self,
        robot: RobotId,
    ) -> Result<Option<Vector3<f64>>, HostError> {
        let p = self.api.center_of_pressure(robot).into_result()?;
        Ok(p.into_option().map(Vector3::from))
    }

    /// The scene's pushes (`[[push]]`) on `robot` over the step being
    /// taken now — what a disturbance observer would measure: their total
    /// force and their moment about the robot's centre of mass at its
    /// configuration now, world axes (both zero when no push acts).
    pub fn external_wrench(&mut self, robot: RobotId) -> Result<Wrench, HostError> {
        let w = self.api.external_wrench(robot).into_result()?;
        Ok(Wrench {
            force: Vector3::from(w.force),
            torque: Vector3::from(w.torque),
        })
    }

    /// Depth camera `sensor` as it is now: its optical frame in the world
    /// and its intrinsics — what turns a [`Host::depth_image`] taken this
    /// step into world points.
    pub fn depth_camera(&mut self, sensor: &str) -> Result<DepthCamera, HostError> {
        let c = self
            .api
            .depth_camera(RStr::from_str(sensor))
            .into_result()?;
        Ok(DepthCamera {
            pose: pose_to_isometry(c.pose),
            width: c.width as usize,
            height: c.height as usize,
            fov_y: c.fov_y,
            ortho_height: c.ortho_height,
            near: c.near,
            far: c.far,
        })
    }

    /// Spheres that together hold every collision shape of `robot` at
    /// configuration `q` (a ball itself, a capsule's along its segment, a
    /// few per other shape from its bounding box), written
    /// to `out` as `[x, y, z, radius]` per sphere (world frame, m; `out`'s
    /// allocation is reused); returns how many. For checking a robot
    /// against geometry the host does not have, such as an occupancy map.
    pub fn collision_spheres(
        &mut self,
        robot: RobotId,
        q: &[f64],
        out: &mut Vec<f64>,
    ) -> Result<usize, HostError> {
        let mut buffer = RVec::from(std::mem::take(out));
        let count = self
            .api
            .collision_spheres(robot, RSlice::from_slice(q), &mut buffer)
            .into_result();
        *out = buffer.into_vec();
        Ok(count? as usize)
    }

    /// Shows voxels in the replay viewer as overlay `name` (drawn or
    /// redrawn from this step on): axis-aligned cubes of edge `size` (m)
    /// centred at `centres` (world frame), in colour `rgb` (0 to 1); none
    /// clears it. For occupancy maps.
    pub fn draw_voxels(
        &mut self,
        name: &str,
        centres: &[Vector3<f64>],
        size: f64,
        rgb: [f32; 3],
    ) -> Result<(), HostError> {
        let flat: Vec<f64> = centres.iter().flat_map(|c| [c.x, c.y, c.z]).collect();
        Ok(self
            .api
            .draw_voxels(
                RStr::from_str(name),
                RSlice::from_slice(&flat),
                size,
                abi::Rgb {
                    r: rgb[0],
                    g: rgb[1],
                    b: rgb[2],
                },
            )
            .into_result()?)
    }

    /// Draws (or redraws) the replay viewer's overlay `name` from this step
    /// on: line segments as pairs of world points, in colour `rgb` (0 to
    /// 1); none clears it. For planned trees and paths.
    pub fn draw_lines(
        &mut self,
        name: &str,
        segments: &[(Vector3<f64>, Vector3<f64>)],
        rgb: [f32; 3],
    ) -> Result<(), HostError> {
        let flat: Vec<f64> = segments
            .iter()
            .flat_map(|(a, b)| [a.x, a.y, a.z, b.x, b.y, b.z])
            .collect();
        Ok(self
            .api
            .draw_lines(
                RStr::from_str(name),
                RSlice::from_slice(&flat),
                abi::Rgb {
                    r: rgb[0],
                    g: rgb[1],
                    b: rgb[2],
                },
            )
            .into_result()?)
    }

    /// Moves the floating base of one of this instance's robots to `pose`
    /// from this step on (kinematic execution of a whole-body plan).
    pub fn set_base_pose(
        &mut self,
        robot: RobotId,
        pose: &Isometry3<f64>,
    ) -> Result<(), HostError> {
        Ok(self
            .api
            .set_base_pose(robot, isometry_to_pose(pose))
            .into_result()?)
    }

    /// Shares a plan of one of this instance's robots, as (time, joint
    /// positions) in time order: the other robots' collision queries see
    /// the robot on it from now on (prioritised multi-robot planning).
    pub fn share_plan<'q>(
        &mut self,
        robot: RobotId,
        plan: impl IntoIterator<Item = (f64, &'q [f64])>,
    ) -> Result<(), HostError> {
        let (mut times, mut positions) = (Vec::new(), Vec::new());
        for (t, q) in plan {
            times.push(t);
            positions.extend_from_slice(q);
        }
        Ok(self
            .api
            .share_plan(robot, times.as_slice().into(), positions.as_slice().into())
            .into_result()?)
    }

    /// The clearance of a group of robots at once, each at its slice of
    /// `q` (joint vectors one after another, in `robots` order): the
    /// smallest distance of any to an obstacle or another robot (members
    /// where `q` puts them), 0 on contact, +inf with nothing to measure to.
    pub fn group_clearance(
        &mut self,
        robots: &[RobotId],
        q: &[f64],
        time: f64,
    ) -> Result<f64, HostError> {
        Ok(self
            .api
            .group_clearance(RSlice::from_slice(robots), RSlice::from_slice(q), time)
            .into_result()?)
    }

    /// Writes the motor efforts of the last step (N·m or N; 0 for a
    /// kinematic robot) into `out` (length = joint count).
    pub fn joint_efforts(&self, robot: RobotId, out: &mut [f64]) -> Result<(), HostError> {
        Ok(self
            .api
            .joint_efforts(robot, RSliceMut::from_mut_slice(out))
            .into_result()?)
    }
}

/// A path from [`Host::plan_motion`].
#[derive(Debug, Clone, PartialEq)]
pub struct MotionPlan {
    /// OMPL-style status.
    pub status: PlanStatus,
    /// Waypoints from start to goal (empty without a solution).
    pub waypoints: Vec<Vec<f64>>,
    /// Configurations checked for collision.
    pub collision_checks: u64,
    /// Wall time, s.
    pub seconds: f64,
    /// Samples drawn.
    pub iterations: u64,
    /// What ended the search.
    pub stopped_by: PlanStop,
}

/// How [`Host::plan_motion`] plans.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionPlanOptions {
    /// The planner.
    pub planner: BuiltinPlanner,
    /// Wall-clock limit, s.
    pub time_limit: f64,
    /// Iteration limit (samples drawn, at least 1); `None`: the time limit
    /// alone. A plan limited by iterations is the same on any machine.
    pub max_iterations: Option<u64>,
    /// Longest extension (max joint change), rad or m.
    pub range: f64,
    /// Edge-check resolution (max joint change), rad or m.
    pub resolution: f64,
    /// Sampler seed.
    pub seed: u64,
    /// Simulation time at which moving obstacles (and other robots on
    /// their paths) are taken, s.
    pub time: f64,
}

impl Default for MotionPlanOptions {
    /// RRT-Connect, 5 s, no iteration limit, range 0.5, resolution 0.02,
    /// seed 0, at time 0.
    fn default() -> Self {
        MotionPlanOptions {
            planner: BuiltinPlanner::RrtConnect,
            time_limit: 5.0,
            max_iterations: None,
            range: 0.5,
            resolution: 0.02,
            seed: 0,
            time: 0.0,
        }
    }
}

/// How [`Host::inverse_kinematics`] searches.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct IkOptions {
    /// Random restarts after the first attempt from the seed.
    pub restarts: u32,
    /// Seed of the restarts' random configurations.
    pub seed: u64,
}

/// An answer of [`Host::inverse_kinematics`].
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// The joint positions reached (inside the limits).
    pub q: Vec<f64>,
    /// How it ended.
    pub outcome: IkOutcome,
    /// The remaining error, m or rad.
    pub error: f64,
    /// Iterations used.
    pub iterations: u32,
}

/// The total mass and centre of mass from [`Host::center_of_mass`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CenterOfMass {
    /// Total mass, kg.
    pub mass: f64,
    /// World position, m.
    pub position: Vector3<f64>,
}

/// A depth camera's pose and intrinsics, from [`Host::depth_camera`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthCamera {
    /// The optical frame in the world (+z forward, x right, y down).
    pub pose: Isometry3<f64>,
    /// Image columns.
    pub width: usize,
    /// Image rows.
    pub height: usize,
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

/// The size of an image from [`Host::depth_image`], pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageSize {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
}

/// What a proximity sensor detects, from [`Host::proximity`].
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// Distance from the sensor's origin, m.
    pub distance: f64,
    /// The detected point, world frame.
    pub point: Vector3<f64>,
    /// The detected object: `robot/link` or the obstacle's name.
    pub object: String,
}

/// A force and a torque, from [`Host::force_torque`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3<f64>,
    /// Torque, N·m.
    pub torque: Vector3<f64>,
}

/// The closest link–obstacle pair from [`Host::min_distance`].
#[derive(Debug, Clone, PartialEq)]
pub struct Proximity {
    /// Distance, m (0 when touching).
    pub distance: f64,
    /// The robot link.
    pub link: String,
    /// The obstacle (`robot/link` for another robot's link).
    pub obstacle: String,
    /// The closest point on the link, world frame.
    pub link_point: Vector3<f64>,
    /// The closest point on the obstacle, world frame.
    pub obstacle_point: Vector3<f64>,
}

/// The scene-object handle of a robot.
pub fn robot_object(robot: RobotId) -> ObjectRef {
    ObjectRef {
        kind: abi::ObjectKind::Robot,
        index: robot.0,
    }
}

/// Converts an ABI pose into a nalgebra isometry.
pub fn pose_to_isometry(pose: abi::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.position;
    let [qx, qy, qz, qw] = pose.orientation;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz)),
    )
}

/// Converts a nalgebra isometry into an ABI pose.
pub fn isometry_to_pose(iso: &Isometry3<f64>) -> abi::Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    abi::Pose {
        position: [t.x, t.y, t.z],
        orientation: [q.i, q.j, q.k, q.w],
    }
}

/// A Gantry plugin: implement this, then `export_plugin!(YourType);`.
///
/// The host calls, in order: [`Plugin::create`] once per scene controller,
/// [`Plugin::scene_loaded`], [`Plugin::start`] (offline), [`Plugin::step`]
/// at every step (online), [`Plugin::end`] and [`Plugin::cleanup`]. An
/// error or a panic in any of them disables this instance (only this one)
/// for the rest of the run, and the run's report says why.
pub trait Plugin: Sized + 'static {
    /// What the plugin declares: name, description, parameters.
    fn manifest() -> Manifest;

    /// Creates an instance for one scene controller.
    fn create(context: &CreateContext) -> Result<Self, PluginError>;

    /// The scene is loaded and this instance's robots are assigned.
    fn scene_loaded(&mut self, host: &mut Host<'_, '_>) -> Result<(), PluginError> {
        let _ = host;
        Ok(())
    }

    /// Offline phase before the simulation starts: plan here, polling
    /// [`Host::should_stop`] so the host keeps control of time.
    fn start(&mut self, host: &mut Host<'_, '_>) -> Result<Outcome, PluginError> {
        let _ = host;
        Ok(Outcome::ready())
    }

    /// Online phase, once per simulation step: read state, set targets.
    fn step(&mut self, host: &mut Host<'_, '_>) -> Result<(), PluginError>;

    /// The simulation has ended: return figures for the run report.
    fn end(&mut self, host: &mut Host<'_, '_>) -> Result<Report, PluginError> {
        let _ = host;
        Ok(Report::new())
    }

    /// Frees resources; no other message follows.
    fn cleanup(&mut self) -> Result<(), PluginError> {
        Ok(())
    }
}
