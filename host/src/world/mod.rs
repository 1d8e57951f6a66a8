//! The simulated world: the scene plus what changes over time — the
//! robots' joint state, free bodies, shared plans, what plugins drew and
//! recorded this step. World is the one owner of the time index: the
//! collision world and the dynamics are advanced from it, here.
//!
//! By concern: [`World::advance`] and construction here; plugin commands
//! (targets, base poses, shared plans, drawing) in `commands`; queries by
//! name, pose and configuration (kinematics, collision) in `queries`;
//! sensor readouts in `sensing`.

mod commands;
mod error;
mod queries;
mod sensing;
#[cfg(test)]
mod tests;

use std::collections::{BTreeMap, HashMap};

use gantry_plugin_api::abi::{ObjectKind, ObjectRef, RobotId};
use nalgebra::{DMatrix, Matrix3xX, Matrix6xX};

use crate::collision::{CollisionWorld, Contents, MeshCache};
use crate::kinematics::{RobotState, Workspace};
use crate::physics::Physics;
use crate::scene::keyframes::JointPath;
use crate::scene::{RobotModel, Scene, SceneRobot};
use crate::sensors::raycast::RayScene;

pub use error::Error;
pub use queries::CollisionView;

/// Line segments or voxels a plugin drew for the replay viewer.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Overlay {
    /// Colour, RGB from 0 to 1.
    pub color: [f32; 3],
    /// x, y, z of both ends of each segment, world frame, m.
    pub segments: Vec<f64>,
    /// x, y, z of the centre of each voxel (an axis-aligned cube of
    /// `voxel_size`), world frame, m.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub voxels: Vec<f64>,
    /// The voxels' edge, m.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub voxel_size: f64,
}

/// For serde: whether a size is left out.
fn is_zero(x: &f64) -> bool {
    *x == 0.0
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
    /// Whether the last dynamics step failed (its error was logged).
    dynamics_failing: bool,
    /// Graph values written during the current step, by stream name.
    pub graphs: BTreeMap<String, f64>,
    /// Viewer overlays drawn during the current step, by name: colour and
    /// segment end points (x, y, z, x, y, z per segment).
    pub overlays: BTreeMap<String, Overlay>,
    /// Each robot's known joint path, by robot index: its scene
    /// `trajectory`, or the plan its controller shared. Other robots'
    /// collision checks see it there at any time; a robot without one is
    /// seen where it is.
    paths: Vec<Option<JointPath>>,
    /// The shapes sensors see, built once per step (at that step's index).
    ray_scene: Option<(u64, RayScene)>,
    /// The meshes of collision, dynamics and sensors, each read once.
    meshes: MeshCache,
    step: u64,
    by_name: HashMap<String, ObjectRef>,
}

impl World {
    /// A world at time 0 with every robot at its initial configuration,
    /// with the dynamics when the scene asks for physics (reading the
    /// meshes the free bodies and the ground contacts need).
    /// Meshes are read through `meshes` (a handle to the process's cache).
    pub fn with_physics(scene: Scene, meshes: MeshCache) -> Result<Self, String> {
        let mut world = World::new(scene);
        world.meshes = meshes;
        if world.scene.settings.physics {
            world.physics = Some(Physics::new(&world.scene, &mut world.meshes)?);
        }
        Ok(world)
    }

    /// A world at time 0 with every robot at its initial configuration,
    /// moved kinematically (no dynamics, whatever the scene says).
    pub fn new(scene: Scene) -> Self {
        let robots = scene
            .robots
            .iter()
            .map(|r| RobotState::at_rest(&r.initial, r.base))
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
            dynamics_failing: false,
            graphs: BTreeMap::new(),
            overlays: BTreeMap::new(),
            ray_scene: None,
            meshes: MeshCache::default(),
            step: 0,
            by_name,
        }
    }

    /// The world's mesh cache (a handle to it: clones share it), for
    /// whatever else reads the scene's meshes in this process.
    pub fn meshes(&self) -> MeshCache {
        self.meshes.clone()
    }

    /// Robot `robot`'s scene entry, or an error naming the bad handle.
    pub fn scene_robot(&self, robot: RobotId) -> Result<&SceneRobot, Error> {
        self.scene
            .robots
            .get(robot.0 as usize)
            .ok_or_else(|| Error::unknown_robot(robot))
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
            if !self.physics.as_ref().is_some_and(|p| p.is_dynamic(r)) {
                state.move_toward_targets(&robot.model, dt);
            }
        }
        if let Some(physics) = &mut self.physics {
            match physics.step(&self.scene, t_next, &mut self.robots) {
                // Once per spell of failing steps, not at every step.
                Err(error) if !self.dynamics_failing => {
                    log::error!("dynamics: {error} (and so on until it recovers)");
                    self.dynamics_failing = true;
                }
                Err(_) => {}
                Ok(()) => self.dynamics_failing = false,
            }
        }
        for state in &mut self.robots {
            for (a, v) in state.accelerations.iter_mut().zip(&state.velocities) {
                *a = (v - *a) / dt;
            }
        }
        self.step += 1;
        self.sync_collision();
    }

    /// Brings the collision world up to now: free bodies where the
    /// dynamics put them, robots without a known path where they are.
    fn sync_collision(&mut self) {
        let Some(collision) = &mut self.collision else {
            return;
        };
        if let Some(physics) = &self.physics {
            for k in 0..self.scene.obstacles.len() {
                if let Some(pose) = physics.free_pose(k) {
                    collision.obstacles.place(k, pose);
                }
            }
        }
        for (r, state) in self.robots.iter().enumerate() {
            if self.paths[r].is_none() {
                collision.hold_robot(r, state.base, &state.positions);
            }
        }
    }

    /// The collision world, built from the scene on first use and brought
    /// up to now (a mesh that cannot be read is an error naming it).
    fn collision_world(&mut self) -> Result<&mut CollisionWorld, Error> {
        if self.collision.is_none() {
            // What the controllers' queries see: not the unknown obstacles.
            let mut collision =
                CollisionWorld::build(&self.scene, &mut self.meshes, Contents::Known)
                    .map_err(Error::InvalidValue)?;
            for (r, path) in self.paths.iter().enumerate() {
                if let Some(path) = path {
                    collision.set_robot_path(r, self.robots[r].base, path.clone());
                }
            }
            self.collision = Some(collision);
            self.sync_collision();
        }
        Ok(self.collision.as_mut().expect("built above"))
    }
}
