//! The scene graph at run time: robots' joint state, obstacles and paths,
//! queried by name and at a given time.

pub mod keyframes;

use std::collections::HashMap;

use gantry_plugin_api::abi::{HostErrorKind, ObjectKind, ObjectRef, RobotId};
use gantry_plugin_api::sdk::HostError;
use nalgebra::{DMatrix, Isometry3, Matrix3xX, Matrix6xX, Vector3};

use crate::collision::{MeshCache, Obstacles, RobotCollision};
use crate::kinematics::{SizeMismatch, Workspace};
use crate::physics::Physics;
use crate::scene::{RobotModel, Scene};
use crate::sensors::raycast::RayScene;
use crate::sensors::{DepthCamera, DepthImage, Detection, SensorKind};
use keyframes::JointPath;

/// The joint state of one robot.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotState {
    /// Joint positions, rad or m, in model order.
    pub positions: Vec<f64>,
    /// Joint velocities, rad/s or m/s.
    pub velocities: Vec<f64>,
    /// Position targets set by the robot's controller.
    pub targets: Vec<f64>,
    /// Velocity targets of the joint motors (dynamic robots; 0 unless set).
    pub velocity_targets: Vec<f64>,
    /// Motor efforts over the last step, N·m or N (dynamic robots; 0 for
    /// kinematic ones).
    pub efforts: Vec<f64>,
    /// Whether the joints follow `velocity_targets` (velocity control)
    /// rather than `targets` (position control).
    pub velocity_control: bool,
    /// Joint accelerations over the last step (change of velocity / dt).
    pub accelerations: Vec<f64>,
    /// The base pose now: the scene's, or where a plugin set a floating
    /// base (`set_base_pose`).
    pub base: Isometry3<f64>,
}

/// Line segments a plugin drew for the replay viewer.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Overlay {
    /// Colour, RGB from 0 to 1.
    pub color: [f32; 3],
    /// x, y, z of both ends of each segment, world frame, m.
    pub segments: Vec<f64>,
}

/// A robot's kinematics workspace and output matrices, reused by every
/// kinematics call of the host API.
#[derive(Debug, Clone)]
pub struct KinematicsBuffers {
    /// Frames, axes and dynamics scratch.
    pub workspace: Workspace,
    /// A 6×nv frame Jacobian (or its derivative).
    pub jacobian: Matrix6xX<f64>,
    /// The 3×nv centre-of-mass Jacobian.
    pub com_jacobian: Matrix3xX<f64>,
    /// The nv×nv mass matrix.
    pub mass_matrix: DMatrix<f64>,
}

impl KinematicsBuffers {
    fn new(model: &RobotModel) -> Self {
        // One column per velocity variable (a floating base adds six).
        let n = model.nv();
        KinematicsBuffers {
            workspace: Workspace::new(model),
            jacobian: Matrix6xX::zeros(n),
            com_jacobian: Matrix3xX::zeros(n),
            mass_matrix: DMatrix::zeros(n, n),
        }
    }
}

/// The simulated world: the scene plus the state that changes over time.
#[derive(Debug)]
pub struct World {
    /// The scene this world was built from.
    pub scene: Scene,
    /// Each robot's joint state, indexed like `scene.robots`.
    pub robots: Vec<RobotState>,
    /// Each robot's kinematics buffers, for queries at any configuration.
    kinematics: Vec<KinematicsBuffers>,
    /// Collision models, built on the first collision query.
    collision: Option<CollisionWorld>,
    /// The dynamics, with `physics = true`.
    physics: Option<Physics>,
    /// Graph values written during the current step, by stream name.
    pub graphs: std::collections::BTreeMap<String, f64>,
    /// Viewer overlays drawn during the current step, by name: colour and
    /// segment end points (x, y, z, x, y, z per segment).
    pub overlays: std::collections::BTreeMap<String, Overlay>,
    /// Each robot's known joint path, by robot index: its scene
    /// `trajectory`, or the plan its controller shared. Other robots'
    /// collision checks see it there at any time; a robot without one is
    /// seen where it is.
    paths: Vec<Option<JointPath>>,
    /// The shapes sensors see, built once per step (at that step's index).
    ray_scene: Option<(u64, RayScene)>,
    /// Meshes read for the sensors.
    sensor_meshes: MeshCache,
    step: u64,
    by_name: HashMap<String, ObjectRef>,
}

/// Every robot's collision model and the collidable obstacles.
pub struct CollisionWorld {
    /// By robot index.
    pub robots: Vec<RobotCollision>,
    /// The scene's collidable obstacles.
    pub obstacles: Obstacles,
}

impl std::fmt::Debug for CollisionWorld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "CollisionWorld({} robots)", self.robots.len())
    }
}

/// What a collision query on one robot works with.
pub struct CollisionView<'a> {
    /// The robot's model.
    pub model: &'a RobotModel,
    /// Its base pose.
    pub base: Isometry3<f64>,
    /// Its kinematics buffers, after forward kinematics at the query's `q`.
    pub buffers: &'a mut KinematicsBuffers,
    /// Its collision model.
    pub robot: &'a RobotCollision,
    /// The obstacles.
    pub obstacles: &'a Obstacles,
}

impl World {
    /// A world at time 0 with every robot at its initial configuration,
    /// with the dynamics when the scene asks for physics (reading the
    /// meshes the free bodies and the ground contacts need).
    pub fn with_physics(scene: Scene) -> Result<Self, String> {
        let physics = if scene.settings.physics {
            Some(Physics::new(&scene, &mut MeshCache::default())?)
        } else {
            None
        };
        let mut world = World::new(scene);
        world.physics = physics;
        Ok(world)
    }

    /// A world at time 0 with every robot at its initial configuration,
    /// moved kinematically (no dynamics, whatever the scene says).
    pub fn new(scene: Scene) -> Self {
        let robots = scene
            .robots
            .iter()
            .map(|r| {
                let n = r.initial.len();
                RobotState {
                    positions: r.initial.clone(),
                    velocities: vec![0.0; n],
                    targets: r.initial.clone(),
                    velocity_targets: vec![0.0; n],
                    efforts: vec![0.0; n],
                    velocity_control: false,
                    accelerations: vec![0.0; n],
                    base: r.base,
                }
            })
            .collect();
        let mut by_name = HashMap::new();
        let kinds = [
            (
                ObjectKind::Robot,
                scene.robots.iter().map(|r| &r.name).collect::<Vec<_>>(),
            ),
            (
                ObjectKind::Obstacle,
                scene.obstacles.iter().map(|o| &o.name).collect(),
            ),
            (
                ObjectKind::Path,
                scene.paths.iter().map(|p| &p.name).collect(),
            ),
        ];
        for (kind, names) in kinds {
            for (index, name) in names.into_iter().enumerate() {
                by_name.insert(
                    name.clone(),
                    ObjectRef {
                        kind,
                        index: index as u32,
                    },
                );
            }
        }
        World {
            paths: scene.robots.iter().map(|r| r.trajectory.clone()).collect(),
            kinematics: scene
                .robots
                .iter()
                .map(|r| KinematicsBuffers::new(&r.model))
                .collect(),
            scene,
            robots,
            collision: None,
            physics: None,
            graphs: std::collections::BTreeMap::new(),
            overlays: std::collections::BTreeMap::new(),
            ray_scene: None,
            sensor_meshes: MeshCache::default(),
            step: 0,
            by_name,
        }
    }

    /// Index of the current step.
    pub fn step_index(&self) -> u64 {
        self.step
    }

    /// Simulation time at the start of the current step, s.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.scene.settings.dt
    }

    /// Advances time by one step: kinematic robots move every joint toward
    /// its target, at most at its velocity limit; with physics, dynamic
    /// robots and free bodies move under their dynamics.
    pub fn advance(&mut self) {
        let dt = self.scene.settings.dt;
        for state in &mut self.robots {
            state.accelerations.clone_from(&state.velocities);
        }
        // Robots on a scene trajectory are driven along it.
        let t_next = (self.step + 1) as f64 * dt;
        for (state, robot) in self.robots.iter_mut().zip(&self.scene.robots) {
            if let Some(path) = &robot.trajectory {
                path.sample_into(t_next, &mut state.targets);
            }
        }
        for (r, (state, robot)) in self.robots.iter_mut().zip(&self.scene.robots).enumerate() {
            if self.physics.as_ref().is_some_and(|p| p.is_dynamic(r)) {
                continue;
            }
            for (i, joint) in robot.model.joints.iter().enumerate() {
                let l = &joint.limits;
                let max_move = l.velocity * dt;
                let wanted = if state.velocity_control {
                    state.velocity_targets[i] * dt
                } else {
                    state.targets[i] - state.positions[i]
                };
                let next = (state.positions[i] + wanted.clamp(-max_move, max_move))
                    .clamp(l.lower, l.upper);
                state.velocities[i] = (next - state.positions[i]) / dt;
                state.positions[i] = next;
            }
        }
        if let Some(physics) = &mut self.physics {
            if let Err(error) = physics.step(&self.scene, t_next, &mut self.robots) {
                log::error!("dynamics: {error}");
            }
            // Collision queries see free bodies where they are now.
            if let Some(collision) = &mut self.collision {
                for k in 0..self.scene.obstacles.len() {
                    if let Some(pose) = physics.free_pose(k) {
                        collision.obstacles.place(k, pose);
                    }
                }
            }
        }
        for state in &mut self.robots {
            for (a, v) in state.accelerations.iter_mut().zip(&state.velocities) {
                *a = (v - *a) / dt;
            }
        }
        // Robots without a known path are seen by the others where they are.
        if let Some(collision) = &mut self.collision {
            for (r, state) in self.robots.iter().enumerate() {
                if self.paths[r].is_none() {
                    collision
                        .obstacles
                        .hold_robot(r, state.base, &state.positions);
                }
            }
        }
        self.step += 1;
    }

    /// Looks up any object by name.
    pub fn find_object(&self, name: &str) -> Option<ObjectRef> {
        self.by_name.get(name).copied()
    }

    /// The scene name of an object.
    pub fn object_name(&self, object: ObjectRef) -> Result<&str, HostError> {
        let index = object.index as usize;
        let name = match object.kind {
            ObjectKind::Robot => self.scene.robots.get(index).map(|r| &r.name),
            ObjectKind::Obstacle => self.scene.obstacles.get(index).map(|o| &o.name),
            ObjectKind::Path => self.scene.paths.get(index).map(|p| &p.name),
        };
        name.map(String::as_str).ok_or_else(|| unknown(object))
    }

    /// The world pose of an object at time `time`.
    pub fn object_pose(&self, object: ObjectRef, time: f64) -> Result<Isometry3<f64>, HostError> {
        let index = object.index as usize;
        let pose = match object.kind {
            ObjectKind::Robot => self.robots.get(index).map(|r| r.base),
            // A free body is where the dynamics put it (now, whatever
            // `time` says); other obstacles where their trajectory says.
            ObjectKind::Obstacle => self.scene.obstacles.get(index).map(|o| {
                self.physics
                    .as_ref()
                    .and_then(|p| p.free_pose(index))
                    .unwrap_or_else(|| o.motion.sample(time))
            }),
            ObjectKind::Path => self.scene.paths.get(index).map(|p| p.points.sample(0.0)),
        };
        pose.ok_or_else(|| unknown(object))
    }

    /// Where obstacle `k` is now: a free body where the dynamics put it,
    /// any other where its trajectory says at the current time.
    pub fn obstacle_pose(&self, k: usize) -> Isometry3<f64> {
        self.physics
            .as_ref()
            .and_then(|p| p.free_pose(k))
            .unwrap_or_else(|| self.scene.obstacles[k].motion.sample(self.time()))
    }

    /// The sensor named `name`, by index.
    fn sensor(&self, name: &str) -> Result<usize, HostError> {
        self.scene
            .sensors
            .iter()
            .position(|s| s.name == name)
            .ok_or_else(|| {
                let known: Vec<&str> = self.scene.sensors.iter().map(|s| s.name.as_str()).collect();
                HostError {
                    kind: HostErrorKind::UnknownObject,
                    message: format!(
                        "no sensor `{name}`; the scene's sensors: [{}]",
                        known.join(", ")
                    ),
                }
            })
    }

    /// The world pose of sensor `k` now.
    pub fn sensor_pose(&mut self, k: usize) -> Isometry3<f64> {
        let mount = self.scene.sensors[k].mount;
        match mount.link {
            None => mount.offset,
            Some((r, b)) => {
                let robot = &self.scene.robots[r];
                let ws = &mut self.kinematics[r].workspace;
                // Sizes match by construction (the state is the model's).
                let _ = ws.forward(
                    &robot.model,
                    &self.robots[r].base,
                    &self.robots[r].positions,
                );
                ws.pose(b) * mount.offset
            }
        }
    }

    /// The shapes the sensors see now (built once per step).
    fn ray_scene(&mut self) -> Result<&RayScene, HostError> {
        let fresh = matches!(&self.ray_scene, Some((step, _)) if *step == self.step);
        if !fresh {
            for (r, robot) in self.scene.robots.iter().enumerate() {
                let _ = self.kinematics[r].workspace.forward(
                    &robot.model,
                    &self.robots[r].base,
                    &self.robots[r].positions,
                );
            }
            let poses: Vec<Isometry3<f64>> = (0..self.scene.obstacles.len())
                .map(|k| self.obstacle_pose(k))
                .collect();
            let workspaces: Vec<&Workspace> =
                self.kinematics.iter().map(|k| &k.workspace).collect();
            let scene = RayScene::build(
                &self.scene,
                &workspaces,
                |k| poses[k],
                &mut self.sensor_meshes,
            )
            .map_err(|message| HostError {
                kind: HostErrorKind::InvalidValue,
                message,
            })?;
            self.ray_scene = Some((self.step, scene));
        }
        Ok(&self.ray_scene.as_ref().expect("built above").1)
    }

    /// Renders depth camera `name` into `out` (on every core); returns the
    /// camera and its world pose.
    pub fn depth_image(
        &mut self,
        name: &str,
        out: &mut DepthImage,
    ) -> Result<(DepthCamera, Isometry3<f64>), HostError> {
        let k = self.sensor(name)?;
        let SensorKind::DepthCamera(camera) = self.scene.sensors[k].kind else {
            return Err(HostError {
                kind: HostErrorKind::InvalidValue,
                message: format!("sensor `{name}` is not a depth camera"),
            });
        };
        let pose = self.sensor_pose(k);
        let threads = std::thread::available_parallelism().map_or(1, usize::from);
        camera.render(&pose, self.ray_scene()?, threads, out);
        Ok((camera, pose))
    }

    /// What proximity sensor `name` detects now.
    pub fn proximity(&mut self, name: &str) -> Result<Option<Detection>, HostError> {
        let k = self.sensor(name)?;
        let SensorKind::Proximity(sensor) = self.scene.sensors[k].kind else {
            return Err(HostError {
                kind: HostErrorKind::InvalidValue,
                message: format!("sensor `{name}` is not a proximity sensor"),
            });
        };
        let pose = self.sensor_pose(k);
        Ok(sensor.detect(&pose, self.ray_scene()?))
    }

    /// What force/torque sensor `name` measures now: (force, torque about
    /// the sensor origin), in the sensor frame — the wrench the parent side
    /// of its link's joint exerts on the link, from the robot's inverse
    /// dynamics at its current positions, velocities and accelerations.
    pub fn force_torque(&mut self, name: &str) -> Result<(Vector3<f64>, Vector3<f64>), HostError> {
        let k = self.sensor(name)?;
        let sensor = &self.scene.sensors[k];
        let (SensorKind::ForceTorque, Some((r, b))) = (sensor.kind, sensor.mount.link) else {
            return Err(HostError {
                kind: HostErrorKind::InvalidValue,
                message: format!("sensor `{name}` is not a force/torque sensor"),
            });
        };
        let offset = sensor.mount.offset;
        let robot = &self.scene.robots[r];
        let state = &self.robots[r];
        let gravity = Vector3::from(self.scene.settings.gravity);
        let buffers = &mut self.kinematics[r];
        let n = robot.model.dof();
        let mut tau = vec![0.0; n];
        let ws = &mut buffers.workspace;
        ws.forward(&robot.model, &state.base, &state.positions)
            .and_then(|()| {
                ws.inverse_dynamics(
                    &robot.model,
                    &state.velocities,
                    &state.accelerations,
                    &gravity,
                    &mut tau,
                )
            })
            .map_err(|e| size_error(&robot.name, &e))?;
        let (force, moment) = ws.joint_wrench(b);
        let link = ws.pose(b);
        let sensor_pose = link * offset;
        // About the sensor's origin, then in its axes.
        let arm = link.translation.vector - sensor_pose.translation.vector;
        let torque = moment + arm.cross(&force);
        let to_sensor = sensor_pose.rotation.inverse();
        Ok((to_sensor * force, to_sensor * torque))
    }

    /// Draws (or redraws) the viewer overlay `name` from this step on.
    pub fn draw_lines(&mut self, name: &str, segments: &[f64], rgb: [f32; 3]) {
        self.overlays.insert(
            name.to_owned(),
            Overlay {
                color: rgb,
                segments: segments.to_vec(),
            },
        );
    }

    /// Records `value` in the graph stream `name` for the current step
    /// (a later write in the same step replaces it).
    pub fn record_value(&mut self, name: &str, value: f64) {
        match self.graphs.get_mut(name) {
            Some(slot) => *slot = value,
            None => {
                self.graphs.insert(name.to_owned(), value);
            }
        }
    }

    /// The pose on a path at arc-length fraction `s` (clamped to [0, 1]).
    pub fn path_pose(&self, path: ObjectRef, s: f64) -> Result<Isometry3<f64>, HostError> {
        match (path.kind, self.scene.paths.get(path.index as usize)) {
            (ObjectKind::Path, Some(p)) if s.is_finite() => Ok(p.points.sample(s.clamp(0.0, 1.0))),
            (ObjectKind::Path, Some(_)) => Err(HostError {
                kind: HostErrorKind::InvalidValue,
                message: format!("path parameter must be finite, not {s}"),
            }),
            _ => Err(unknown(path)),
        }
    }

    /// The state of a robot, or an error naming the bad handle.
    pub fn robot(&self, robot: RobotId) -> Result<&RobotState, HostError> {
        self.robots
            .get(robot.0 as usize)
            .ok_or_else(|| unknown_robot(robot))
    }

    /// A robot's model, base pose and kinematics buffers, with forward
    /// kinematics done at `q` (checked: the right length, finite). For a
    /// floating-base robot `q` may lead with a base pose (x, y, z, qx, qy,
    /// qz, qw; 7 + n values): the answer is then for the robot standing
    /// there, its simulated base untouched.
    pub fn kinematics_at(
        &mut self,
        robot: RobotId,
        q: &[f64],
    ) -> Result<(&RobotModel, &mut KinematicsBuffers), HostError> {
        let index = robot.0 as usize;
        let scene_robot = self
            .scene
            .robots
            .get(index)
            .ok_or_else(|| unknown_robot(robot))?;
        let model = &scene_robot.model;
        if let Some(bad) = q.iter().find(|v| !v.is_finite()) {
            return Err(HostError {
                kind: HostErrorKind::InvalidValue,
                message: format!("q for robot `{}` holds {bad}", scene_robot.name),
            });
        }
        let (base, q) = match split_base(model, q) {
            Some((base, joints)) => (base, joints),
            None => (self.robots[index].base, q),
        };
        let buffers = &mut self.kinematics[index];
        buffers
            .workspace
            .forward(model, &base, q)
            .map_err(|e| size_error(&scene_robot.name, &e))?;
        Ok((model, buffers))
    }

    /// Like [`World::kinematics_at`], with the robot's collision model and
    /// the obstacles (built on first use; a mesh that cannot be read is an
    /// error naming it).
    pub fn collision_at(
        &mut self,
        robot: RobotId,
        q: &[f64],
    ) -> Result<CollisionView<'_>, HostError> {
        if self.collision.is_none() {
            let mut meshes = MeshCache::default();
            let failed = |message: String| HostError {
                kind: HostErrorKind::InvalidValue,
                message,
            };
            let robots = self
                .scene
                .robots
                .iter()
                .map(|r| RobotCollision::new(&r.model, &r.collision, &mut meshes))
                .collect::<Result<_, _>>()
                .map_err(failed)?;
            let mut robots: Vec<RobotCollision> = robots;
            let mut obstacles = Obstacles::from_scene(&self.scene, &mut meshes).map_err(failed)?;
            if robots.len() > 1 {
                obstacles = obstacles.with_robots(&self.scene, &mut robots);
                for (r, state) in self.robots.iter().enumerate() {
                    match &self.paths[r] {
                        Some(path) => obstacles.set_robot_path(r, state.base, path.clone()),
                        None => obstacles.hold_robot(r, state.base, &state.positions),
                    }
                }
            }
            for k in 0..self.scene.obstacles.len() {
                if let Some(pose) = self.physics.as_ref().and_then(|p| p.free_pose(k)) {
                    obstacles.place(k, pose);
                }
            }
            self.collision = Some(CollisionWorld { robots, obstacles });
        }
        self.kinematics_at(robot, q)?;
        let index = robot.0 as usize;
        let collision = self.collision.as_ref().expect("built above");
        Ok(CollisionView {
            model: &self.scene.robots[index].model,
            base: self.robots[index].base,
            buffers: &mut self.kinematics[index],
            robot: &collision.robots[index],
            obstacles: &collision.obstacles,
        })
    }

    /// The clearance of a group of robots at once, each at its slice of
    /// `q` (the robots' joint vectors one after another) at time `time`:
    /// the smallest distance of any of them to an obstacle or another
    /// robot (the group's own members where `q` puts them), 0 when one
    /// touches anything or itself, infinite with nothing to measure to.
    pub fn group_clearance(
        &mut self,
        robots: &[RobotId],
        q: &[f64],
        time: f64,
    ) -> Result<f64, HostError> {
        let mut slices = Vec::with_capacity(robots.len());
        let mut at = 0;
        for &robot in robots {
            let n = self
                .scene
                .robots
                .get(robot.0 as usize)
                .ok_or_else(|| unknown_robot(robot))?
                .model
                .joints
                .len();
            q.get(at..at + n).ok_or_else(|| HostError {
                kind: HostErrorKind::SizeMismatch,
                message: format!(
                    "the group's joint vectors need more than the {} values given",
                    q.len()
                ),
            })?;
            slices.push((robot, at..at + n));
            at += n;
        }
        if at != q.len() {
            return Err(HostError {
                kind: HostErrorKind::SizeMismatch,
                message: format!(
                    "the group has {at} joints but {} values were given",
                    q.len()
                ),
            });
        }
        // Builds the collision world (and checks the values) first.
        for (robot, range) in &slices {
            self.collision_at(*robot, &q[range.clone()])?;
        }
        let collision = self.collision.as_mut().expect("built above");
        for (robot, range) in &slices {
            collision
                .obstacles
                .pin_robot(robot.0 as usize, &q[range.clone()]);
        }
        let mut least = f64::INFINITY;
        for (robot, range) in &slices {
            let index = robot.0 as usize;
            let spec = &self.scene.robots[index];
            let workspace = &mut self.kinematics[index].workspace;
            workspace
                .forward(&spec.model, &self.robots[index].base, &q[range.clone()])
                .map_err(|e| size_error(&spec.name, &e))?;
            let model = &collision.robots[index];
            if model.in_collision(workspace, &collision.obstacles, time) {
                least = 0.0;
                break;
            }
            if let Some(p) = model.min_distance(workspace, &collision.obstacles, time) {
                least = least.min(p.distance);
            }
        }
        collision.obstacles.unpin_robots();
        Ok(least)
    }

    /// Shares a plan of `robot`: from now on the other robots' collision
    /// checks see it on `path` (checked: as long as its joints, inside
    /// its joint limits).
    pub fn share_plan(&mut self, robot: RobotId, path: JointPath) -> Result<(), HostError> {
        let index = robot.0 as usize;
        let spec = self
            .scene
            .robots
            .get(index)
            .ok_or_else(|| unknown_robot(robot))?;
        let invalid = |message: String| HostError {
            kind: HostErrorKind::InvalidValue,
            message,
        };
        let n = spec.model.joints.len();
        if path.joints() != n {
            return Err(HostError {
                kind: HostErrorKind::SizeMismatch,
                message: format!(
                    "robot `{}` has {n} joints but the plan has {} per time",
                    spec.name,
                    path.joints()
                ),
            });
        }
        if let Some((joint, q)) = path.rows().find_map(|row| {
            spec.model
                .joints
                .iter()
                .zip(row)
                .find(|(j, q)| **q < j.limits.lower || **q > j.limits.upper)
        }) {
            return Err(invalid(format!(
                "the plan puts joint `{}` of robot `{}` at {q}, outside its limits [{}, {}]",
                joint.name, spec.name, joint.limits.lower, joint.limits.upper
            )));
        }
        if let Some(collision) = &mut self.collision {
            collision
                .obstacles
                .set_robot_path(index, self.robots[index].base, path.clone());
        }
        self.paths[index] = Some(path);
        Ok(())
    }

    /// Makes a robot hold its current configuration (targets := positions),
    /// used when its controller is disabled or has no plan.
    pub fn hold(&mut self, robot: RobotId) {
        if let Some(state) = self.robots.get_mut(robot.0 as usize) {
            state.targets.clone_from(&state.positions);
        }
    }

    /// Checks and sets a robot's joint targets: the length must match, and
    /// every value must be finite and inside its joint's limits; otherwise
    /// nothing changes.
    pub fn set_targets(&mut self, robot: RobotId, targets: &[f64]) -> Result<(), HostError> {
        let index = robot.0 as usize;
        let model = &self
            .scene
            .robots
            .get(index)
            .ok_or_else(|| unknown_robot(robot))?
            .model;
        let name = &self.scene.robots[index].name;
        if targets.len() != model.joints.len() {
            return Err(HostError {
                kind: HostErrorKind::SizeMismatch,
                message: format!(
                    "robot `{name}` has {} joints but {} targets were given",
                    model.joints.len(),
                    targets.len()
                ),
            });
        }
        for (joint, &q) in model.joints.iter().zip(targets) {
            let l = &joint.limits;
            if !(q.is_finite() && l.lower <= q && q <= l.upper) {
                return Err(HostError {
                    kind: HostErrorKind::InvalidValue,
                    message: format!(
                        "target {q} for joint `{}` of robot `{name}` is outside its limits [{}, {}]; targets unchanged",
                        joint.name, l.lower, l.upper
                    ),
                });
            }
        }
        let state = &mut self.robots[index];
        state.targets.copy_from_slice(targets);
        state.velocity_targets.fill(0.0);
        state.velocity_control = false;
        Ok(())
    }

    /// Moves a floating-base robot's base to `pose` (kinematic execution of
    /// a plan: it is there from now on).
    pub fn set_base_pose(&mut self, robot: RobotId, pose: Isometry3<f64>) -> Result<(), HostError> {
        let index = robot.0 as usize;
        let spec = self
            .scene
            .robots
            .get(index)
            .ok_or_else(|| unknown_robot(robot))?;
        let fail = |message: String| {
            Err(HostError {
                kind: HostErrorKind::InvalidValue,
                message,
            })
        };
        if !spec.model.floating_base {
            return fail(format!(
                "robot `{}` has a fixed base; its base cannot be moved",
                spec.name
            ));
        }
        let t = pose.translation.vector;
        let q = pose.rotation.quaternion();
        if !(t.iter().chain(q.coords.iter()).all(|x| x.is_finite())) {
            return fail(format!("base pose of robot `{}` is not finite", spec.name));
        }
        self.robots[index].base = pose;
        Ok(())
    }

    /// Switches `robot` to velocity control toward `velocities` (one per
    /// joint, within each joint's velocity limit) from the next step on.
    pub fn set_velocity_targets(
        &mut self,
        robot: RobotId,
        velocities: &[f64],
    ) -> Result<(), HostError> {
        let index = robot.0 as usize;
        let robot_spec = self
            .scene
            .robots
            .get(index)
            .ok_or_else(|| unknown_robot(robot))?;
        let (model, name) = (&robot_spec.model, &robot_spec.name);
        if velocities.len() != model.joints.len() {
            return Err(HostError {
                kind: HostErrorKind::SizeMismatch,
                message: format!(
                    "robot `{name}` has {} joints but {} velocity targets were given",
                    model.joints.len(),
                    velocities.len()
                ),
            });
        }
        for (joint, &v) in model.joints.iter().zip(velocities) {
            if !(v.is_finite() && v.abs() <= joint.limits.velocity) {
                return Err(HostError {
                    kind: HostErrorKind::InvalidValue,
                    message: format!(
                        "velocity target {v} for joint `{}` of robot `{name}` is over its limit {}; targets unchanged",
                        joint.name, joint.limits.velocity
                    ),
                });
            }
        }
        let state = &mut self.robots[index];
        state.velocity_targets.copy_from_slice(velocities);
        state.velocity_control = true;
        Ok(())
    }
}

/// A wrong-length argument of a kinematics call, naming the robot.
pub fn size_error(robot: &str, error: &SizeMismatch) -> HostError {
    HostError {
        kind: HostErrorKind::SizeMismatch,
        message: format!("robot `{robot}`: {error}"),
    }
}

fn unknown(object: ObjectRef) -> HostError {
    HostError {
        kind: HostErrorKind::UnknownObject,
        message: format!(
            "no {:?} with index {} in the scene",
            object.kind, object.index
        ),
    }
}

/// A floating-base robot's `q` that leads with its base pose (x, y, z, qx,
/// qy, qz, qw, then the joints), split into the pose (its quaternion
/// normalised) and the joints; `None` for any other `q`.
pub fn split_base<'q>(model: &RobotModel, q: &'q [f64]) -> Option<(Isometry3<f64>, &'q [f64])> {
    if !model.floating_base || q.len() != model.dof() + 7 {
        return None;
    }
    let rotation = nalgebra::Quaternion::new(q[6], q[3], q[4], q[5]);
    if rotation.norm() < 1e-9 {
        return None;
    }
    let pose = Isometry3::from_parts(
        nalgebra::Translation3::new(q[0], q[1], q[2]),
        nalgebra::UnitQuaternion::from_quaternion(rotation),
    );
    Some((pose, &q[7..]))
}

fn unknown_robot(robot: RobotId) -> HostError {
    unknown(ObjectRef {
        kind: ObjectKind::Robot,
        index: robot.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::parse_scene;

    fn world() -> World {
        let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/robots/planar3.urdf");
        let text = format!(
            "[simulation]\ndt = 0.1\n[[robot]]\nname = \"arm\"\nurdf = \"{urdf}\"\n\
             [[obstacle]]\nname = \"ball\"\nshape = {{ type = \"sphere\", radius = 0.1 }}\n\
             [obstacle.trajectory]\nwaypoints = [{{ t = 0.0, position = [0, 0, 0] }}, {{ t = 2.0, position = [2, 0, 0] }}]\n"
        );
        World::new(parse_scene(std::path::Path::new("test.toml"), &text).unwrap())
    }

    #[test]
    fn joints_move_toward_targets_at_most_at_their_velocity_limits() {
        let mut w = world();
        // planar3's limits: shoulder 2.0 rad/s, elbow 2.5, wrist 3.0; dt = 0.1.
        w.set_targets(RobotId(0), &[1.0, -0.1, 0.0]).unwrap();
        w.advance();
        let s = &w.robots[0];
        assert!(
            (s.positions[0] - 0.2).abs() < 1e-12,
            "clamped to 2.0 rad/s × 0.1 s"
        );
        assert!(
            (s.positions[1] + 0.1).abs() < 1e-12,
            "reached within one step"
        );
        assert!((s.velocities[0] - 2.0).abs() < 1e-12);
        assert!((s.velocities[1] + 1.0).abs() < 1e-12);
        assert!((w.time() - 0.1).abs() < 1e-15);
    }

    /// Robot `a` at the origin, and `b` facing it from x = 1.2 on a
    /// trajectory that swings its shoulder from 1.5 rad (clear) at t = 0
    /// to 0 (its links over a's at q = 0) at t = 2.
    fn facing_arms() -> World {
        let arm = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/robots/planar3.urdf");
        let text = format!(
            "[simulation]\ndt = 0.1\n\
             [[robot]]\nname = \"a\"\nurdf = \"{arm}\"\n\
             [[robot]]\nname = \"b\"\nurdf = \"{arm}\"\nposition = [1.2, 0, 0]\nrpy = [0, 0, 3.141592653589793]\n\
             initial = {{ shoulder = 1.5 }}\n\
             [robot.trajectory]\nwaypoints = [{{ t = 0.0, q = {{ shoulder = 1.5 }} }}, {{ t = 2.0, q = {{ shoulder = 0.0 }} }}]\n"
        );
        World::new(parse_scene(std::path::Path::new("test.toml"), &text).unwrap())
    }

    fn collides(w: &mut World, robot: u32, q: &[f64], t: f64) -> bool {
        let view = w.collision_at(RobotId(robot), q).unwrap();
        view.robot
            .in_collision(&view.buffers.workspace, view.obstacles, t)
    }

    #[test]
    fn other_robots_are_obstacles_where_their_paths_put_them() {
        let mut w = facing_arms();
        let straight = [0.0; 3];
        // b follows its scene trajectory: clear of a at first, over it at 2 s.
        assert!(!collides(&mut w, 0, &straight, 0.0));
        assert!(collides(&mut w, 0, &straight, 2.0));
        let view = w.collision_at(RobotId(0), &straight).unwrap();
        let pairs = view
            .robot
            .collisions(&view.buffers.workspace, view.obstacles, 2.0, false);
        assert!(
            pairs.iter().all(|(_, other)| other.starts_with("b/")),
            "{pairs:?}"
        );
        // Halfway (shoulder 0.75 rad) b's arm points from (1.2, 0) toward
        // (0.54, −0.61): 0.2 m from the tip of a's links, which end at
        // (0.9, 0).
        assert!(!collides(&mut w, 0, &straight, 1.0));
        // The host drives b along its trajectory.
        for _ in 0..10 {
            w.advance();
        }
        assert!((w.robots[1].positions[0] - 0.75).abs() < 1e-9);
        // A shared plan replaces what the others see: b held at 1.5 rad.
        let held = JointPath::new(vec![0.0], vec![1.5, 0.0, 0.0], 3).unwrap();
        w.share_plan(RobotId(1), held).unwrap();
        assert!(!collides(&mut w, 0, &straight, 2.0));
        // a has no path: b's checks see it where it is, at every time.
        assert!(collides(&mut w, 1, &straight, 5.0));
        w.set_targets(RobotId(0), &[-1.5, 0.0, 0.0]).unwrap();
        for _ in 0..10 {
            w.advance();
        }
        assert!(!collides(&mut w, 1, &straight, 5.0));
        // A plan outside the joint limits is refused.
        let wild = JointPath::new(vec![0.0], vec![9.0, 0.0, 0.0], 3).unwrap();
        let error = w.share_plan(RobotId(1), wild).unwrap_err();
        assert!(
            error.message.contains("outside its limits"),
            "{}",
            error.message
        );
    }

    #[test]
    fn a_group_is_checked_with_its_members_where_the_query_puts_them() {
        let mut w = facing_arms();
        let (a, b) = (RobotId(0), RobotId(1));
        // b stretched over a: contact, whatever b's trajectory says.
        assert_eq!(w.group_clearance(&[a, b], &[0.0; 6], 0.0).unwrap(), 0.0);
        // b turned away by 1.5 rad: clear, by more than the bases' gap.
        let apart = [0.0, 0.0, 0.0, 1.5, 0.0, 0.0];
        let clearance = w.group_clearance(&[a, b], &apart, 2.0).unwrap();
        assert!(clearance > 0.1 && clearance.is_finite(), "{clearance}");
        // Afterwards b is back on its trajectory for everyone else.
        assert!(collides(&mut w, 0, &[0.0; 3], 2.0));
        let error = w.group_clearance(&[a, b], &[0.0; 5], 0.0).unwrap_err();
        assert!(
            error.message.contains("more than the 5 values"),
            "{}",
            error.message
        );
    }

    #[test]
    fn a_floating_base_moves_where_it_is_set_and_a_fixed_one_is_refused() {
        let nao = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenes/robots/nao_like.urdf"
        );
        let arm = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/robots/planar3.urdf");
        let text = format!(
            "[[robot]]\nname = \"nao\"\nurdf = \"{nao}\"\nfloating_base = true\nposition = [0, 0, 0.33]\n\
             [[robot]]\nname = \"arm\"\nurdf = \"{arm}\"\n"
        );
        let mut w = World::new(parse_scene(std::path::Path::new("test.toml"), &text).unwrap());
        let nao = w.find_object("nao").unwrap();
        assert!((w.object_pose(nao, 0.0).unwrap().translation.z - 0.33).abs() < 1e-12);
        let moved = Isometry3::translation(0.1, 0.0, 0.3);
        w.set_base_pose(RobotId(0), moved).unwrap();
        assert_eq!(w.object_pose(nao, 0.0).unwrap(), moved);
        // Queries at a configuration use the moved base.
        let q = vec![0.0; w.scene.robots[0].model.dof()];
        let (_, buffers) = w.kinematics_at(RobotId(0), &q).unwrap();
        assert!(
            (buffers.workspace.frames[0].translation.vector - moved.translation.vector).norm()
                < 1e-12
        );
        let error = w.set_base_pose(RobotId(1), moved).unwrap_err();
        assert!(
            error.message.contains("robot `arm` has a fixed base"),
            "{}",
            error.message
        );
    }

    #[test]
    fn an_obstacle_can_follow_a_path_in_a_given_time() {
        let text = "[[path]]\nname = \"loop\"\npoints = [{ position = [0, 0, 0] }, { position = [2, 0, 0] }, { position = [2, 1, 0] }]\n\
                    [[obstacle]]\nname = \"cart\"\nshape = { type = \"sphere\", radius = 0.1 }\n\
                    [obstacle.trajectory]\npath = \"loop\"\nduration = 6.0\n";
        let w = World::new(parse_scene(std::path::Path::new("test.toml"), text).unwrap());
        let cart = w.find_object("cart").unwrap();
        let path = w.find_object("loop").unwrap();
        // Arc length 3 m in 6 s: at t = 2 s, s = 1/3 of the way: (1, 0, 0).
        for (t, s) in [(0.0, 0.0), (2.0, 1.0 / 3.0), (5.0, 5.0 / 6.0), (9.0, 1.0)] {
            let at = w.object_pose(cart, t).unwrap().translation.vector;
            let on = w.path_pose(path, s).unwrap().translation.vector;
            assert!((at - on).norm() < 1e-9, "t = {t}: {at:?} vs {on:?}");
        }
        let bad = text.replace("duration = 6.0\n", "");
        let error = parse_scene(std::path::Path::new("test.toml"), &bad)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("a `path` to follow with its `duration`"),
            "{error}"
        );
    }

    #[test]
    fn velocity_targets_move_joints_at_that_speed_until_position_targets_return() {
        let mut w = world();
        w.set_velocity_targets(RobotId(0), &[1.5, -0.5, 0.0])
            .unwrap();
        for _ in 0..4 {
            w.advance();
        }
        let s = &w.robots[0];
        assert!((s.positions[0] - 0.6).abs() < 1e-12, "{:?}", s.positions);
        assert!((s.positions[1] + 0.2).abs() < 1e-12, "{:?}", s.positions);
        assert!((s.velocities[0] - 1.5).abs() < 1e-12);
        // Over the shoulder's 2.0 rad/s limit: refused, targets kept.
        let error = w
            .set_velocity_targets(RobotId(0), &[2.5, 0.0, 0.0])
            .unwrap_err();
        assert!(
            error.message.contains("over its limit 2"),
            "{}",
            error.message
        );
        assert!(w.robots[0].velocity_control);
        // Position targets take over again.
        w.set_targets(RobotId(0), &[0.6, -0.2, 0.0]).unwrap();
        w.advance();
        assert!(!w.robots[0].velocity_control);
        assert!(w.robots[0].velocities[0].abs() < 1e-12);
    }

    #[test]
    fn refused_targets_leave_the_world_unchanged() {
        let mut w = world();
        for bad in [&[f64::NAN, 0.0, 0.0][..], &[3.0, 0.0, 0.0], &[0.0, 0.0]] {
            assert!(w.set_targets(RobotId(0), bad).is_err());
            assert_eq!(w.robots[0].targets, [0.0, 0.0, 0.0]);
        }
        assert_eq!(
            w.set_targets(RobotId(9), &[0.0; 3]).unwrap_err().kind,
            HostErrorKind::UnknownObject
        );
    }

    #[test]
    fn moving_obstacles_are_where_their_trajectory_says() {
        let w = world();
        let ball = w.find_object("ball").unwrap();
        assert_eq!(ball.kind, ObjectKind::Obstacle);
        assert!((w.object_pose(ball, 0.5).unwrap().translation.x - 0.5).abs() < 1e-12);
        assert_eq!(w.object_name(ball).unwrap(), "ball");
        assert!(w.find_object("nothing").is_none());
    }
}
