//! Dynamics (`physics = true`): how robots and free bodies move from one
//! step to the next. [`Physics`] is the one boundary the world steps
//! through; behind it, each dynamic robot runs on Gantry's own
//! reduced-coordinate dynamics ([`articulated`]: the CRBA/RNEA of
//! `kinematics`, implicit PD motors with torque limits, ground contact as
//! implicit spring-dampers) and the free bodies on rapier3d ([`rigid`]).
//! Another engine would implement the same [`Physics::step`].

pub mod articulated;
pub mod rigid;

use nalgebra::{Isometry3, Matrix6xX, Vector3};

pub use articulated::{Articulated, Contact, Gains, JointState, Targets};

#[cfg(test)]
pub(crate) mod tests;
use rigid::RigidWorld;

use crate::collision::{CollisionWorld, Contents, MeshCache, Obstacles, RobotCollision};
use crate::kinematics::RobotState;
use crate::kinematics::Workspace;
use crate::scene::{Drive, Scene};

/// Stiffness of the ground and obstacles under robot links, N/m.
pub const GROUND_STIFFNESS: f64 = 5.0e4;
/// Damping of the ground and obstacles under robot links, N·s/m.
pub const GROUND_DAMPING: f64 = 1.0e3;
/// Friction coefficient between robot links and the ground or obstacles.
pub const CONTACT_FRICTION: f64 = 0.8;

/// A dynamic robot's engine, gains and scratch.
struct DynamicRobot {
    engine: Articulated,
    gains: Gains,
    /// Its links' shapes, for ground contact (with a ground).
    collision: Option<RobotCollision>,
    contacts: Vec<Contact>,
    /// How many of `contacts` are touching this step.
    active: usize,
    /// (body, world point, push direction, depth) of the contacts found
    /// this step.
    touching: Vec<(usize, Vector3<f64>, Vector3<f64>, f64)>,
    jacobian: Matrix6xX<f64>,
}

/// The dynamics of a scene.
pub struct Physics {
    /// By robot index: `None` for kinematic robots.
    robots: Vec<Option<DynamicRobot>>,
    rigid: Option<RigidWorld>,
    gravity: Vector3<f64>,
    /// Whether the ground at z = 0 takes part.
    ground: bool,
    /// The fixed and moving obstacles robots touch (free bodies are
    /// rapier's).
    obstacles: Obstacles,
    /// Forward kinematics of the kinematic robots, for placing their links
    /// among the free bodies.
    kinematic: Vec<Option<Workspace>>,
}

impl std::fmt::Debug for Physics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let dynamic = self.robots.iter().filter(|r| r.is_some()).count();
        write!(f, "Physics({dynamic} dynamic robots, {:?})", self.rigid)
    }
}

impl Physics {
    /// The dynamics of `scene` (meshes read through `meshes`).
    pub fn new(scene: &Scene, meshes: &mut MeshCache) -> Result<Self, String> {
        let CollisionWorld {
            robots: models,
            obstacles,
        } = CollisionWorld::build(scene, meshes, Contents::FixedObstacles)?;
        let mut robots = Vec::new();
        let mut kinematic = Vec::new();
        for (robot, model) in scene.robots.iter().zip(models) {
            match &robot.drive {
                Drive::Kinematic => {
                    robots.push(None);
                    kinematic.push(Some(Workspace::new(&robot.model)));
                }
                Drive::Dynamic(motors) => {
                    let gains = Gains::from_settings(&robot.model, &robot.initial, motors)
                        .map_err(|e| format!("robot `{}`: {e}", robot.name))?;
                    robots.push(Some(DynamicRobot {
                        engine: Articulated::new(&robot.model),
                        gains,
                        collision: (!robot.collision.disabled).then_some(model),
                        contacts: Vec::new(),
                        active: 0,
                        touching: Vec::new(),
                        jacobian: Matrix6xX::zeros(robot.model.nv()),
                    }));
                    kinematic.push(None);
                }
            }
        }
        Ok(Physics {
            ground: scene.settings.ground,
            obstacles,
            robots,
            rigid: RigidWorld::new(scene, meshes)?,
            gravity: Vector3::from(scene.settings.gravity),
            kinematic,
        })
    }

    /// Whether robot `r` runs under dynamics.
    pub fn is_dynamic(&self, r: usize) -> bool {
        self.robots.get(r).is_some_and(Option::is_some)
    }

    /// Advances every dynamic robot of `states` (kinematic robots are
    /// moved by the caller beforehand) and every free body by one step of
    /// the scene's `dt`, ending at time `t_next`.
    pub fn step(
        &mut self,
        scene: &Scene,
        t_next: f64,
        states: &mut [RobotState],
    ) -> Result<(), String> {
        let h = scene.settings.dt;
        for (r, slot) in self.robots.iter_mut().enumerate() {
            let robot = &scene.robots[r];
            let s = &mut states[r];
            let fail = |e: crate::kinematics::SizeMismatch| format!("robot `{}`: {e}", robot.name);
            match slot {
                Some(dynamic) => {
                    let (ground, obstacles) = (self.ground, &self.obstacles);
                    dynamic.find_contacts(robot, &s.positions, ground, obstacles, t_next - h)?;
                    let state = JointState {
                        q: &mut s.positions,
                        v: &mut s.velocities,
                        effort: &mut s.efforts,
                    };
                    let targets = Targets {
                        q: &s.targets,
                        v: &s.velocity_targets,
                        velocity_only: s.velocity_control,
                        feed_forward: s.feed_forward_on.then_some(&s.feed_forward[..]),
                    };
                    let contacts = &dynamic.contacts[..dynamic.active];
                    dynamic
                        .engine
                        .step(
                            &robot.model,
                            &robot.base,
                            &self.gravity,
                            &dynamic.gains,
                            targets,
                            contacts,
                            h,
                            state,
                        )
                        .map_err(fail)?;
                }
                None => {
                    if let (Some(ws), true) = (&mut self.kinematic[r], self.rigid.is_some()) {
                        ws.forward(&robot.model, &s.base, &s.positions)
                            .map_err(fail)?;
                    }
                }
            }
        }
        if let Some(rigid) = &mut self.rigid {
            let (robots, kinematic) = (&self.robots, &self.kinematic);
            rigid.step(scene, t_next, |r| match (&robots[r], &kinematic[r]) {
                (Some(dynamic), _) => dynamic.engine.workspace(),
                (None, Some(ws)) => ws,
                (None, None) => unreachable!("every robot is dynamic or kinematic"),
            });
        }
        Ok(())
    }

    /// The pose of obstacle `k` when it is a free body.
    pub fn free_pose(&self, k: usize) -> Option<Isometry3<f64>> {
        self.rigid.as_ref().and_then(|r| r.free_pose(k))
    }

    /// The linear velocity of obstacle `k` when it is a free body, m/s.
    pub fn free_velocity(&self, k: usize) -> Option<Vector3<f64>> {
        self.rigid.as_ref().and_then(|r| r.free_velocity(k))
    }
}

impl DynamicRobot {
    /// The links' points below the ground (with `ground`) or inside an
    /// obstacle at time `t`, at `q`, as the first `self.active` of
    /// `self.contacts` (their buffers reused step to step).
    fn find_contacts(
        &mut self,
        robot: &crate::scene::SceneRobot,
        q: &[f64],
        ground: bool,
        obstacles: &Obstacles,
        t: f64,
    ) -> Result<(), String> {
        self.active = 0;
        let Some(collision) = &self.collision else {
            return Ok(());
        };
        let fail = |e: crate::kinematics::SizeMismatch| format!("robot `{}`: {e}", robot.name);
        self.engine
            .forward(&robot.model, &robot.base, q)
            .map_err(fail)?;
        let ws = self.engine.workspace();
        self.touching.clear();
        let touching = &mut self.touching;
        if ground {
            collision.points_below(ws, 0.0, |body, point| {
                touching.push((body, point, Vector3::z(), -point.z));
            });
        }
        if !obstacles.is_empty() {
            collision.obstacle_contacts(ws, obstacles, t, |body, point, push, depth| {
                touching.push((body, point, push, depth));
            });
        }
        let n = robot.model.dof();
        for &(body, point, push, depth) in &self.touching {
            ws.point_jacobian(&robot.model, body, &point, &mut self.jacobian)
                .map_err(fail)?;
            if self.active == self.contacts.len() {
                self.contacts.push(Contact {
                    normal_row: vec![0.0; n],
                    tangent_rows: [vec![0.0; n], vec![0.0; n]],
                    depth: 0.0,
                    stiffness: GROUND_STIFFNESS,
                    damping: GROUND_DAMPING,
                    friction: CONTACT_FRICTION,
                });
            }
            let contact = &mut self.contacts[self.active];
            // The rows of the point Jacobian along the push and two tangents.
            let side = if push.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            let t1 = push.cross(&side).normalize();
            let t2 = push.cross(&t1);
            let jacobian = &self.jacobian;
            let project = |d: &Vector3<f64>, row: &mut [f64]| {
                for (c, value) in row.iter_mut().enumerate() {
                    *value =
                        d.x * jacobian[(0, c)] + d.y * jacobian[(1, c)] + d.z * jacobian[(2, c)];
                }
            };
            project(&push, &mut contact.normal_row);
            let [r1, r2] = &mut contact.tangent_rows;
            project(&t1, r1);
            project(&t2, r2);
            contact.depth = depth;
            self.active += 1;
        }
        Ok(())
    }
}
