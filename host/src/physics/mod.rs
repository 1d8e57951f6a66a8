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

pub use articulated::{Articulated, BaseState, Contact, ContactForce, Gains, JointState, Targets};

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
/// How close above the ground a point already touches it, m.
const TOUCHING: f64 = 1e-4;
/// Friction coefficient between robot links and the ground or obstacles.
pub const CONTACT_FRICTION: f64 = 0.8;

/// A contact point found at the start of a step.
#[derive(Debug, Clone, Copy)]
struct Touch {
    body: usize,
    /// Which shape point or (shape, obstacle) pair it is, step to step.
    key: u32,
    point: Vector3<f64>,
    /// The unit direction the ground or obstacle pushes along.
    push: Vector3<f64>,
    /// Two unit tangents orthogonal to `push`.
    tangents: [Vector3<f64>; 2],
    depth: f64,
    /// Where it stuck over the last step, if it did.
    anchor: Option<Vector3<f64>>,
}

/// The force one contact exerted on a robot link over the last step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AppliedForce {
    /// The link's body index.
    pub body: usize,
    /// Where it acted (world, m).
    pub point: Vector3<f64>,
    /// The force, N (world axes).
    pub force: Vector3<f64>,
    /// Whether the contact slid.
    pub sliding: bool,
}

/// A dynamic robot's engine, gains and scratch.
struct DynamicRobot {
    engine: Articulated,
    gains: Gains,
    /// Its links' shapes, for ground contact (with a ground).
    collision: Option<RobotCollision>,
    contacts: Vec<Contact>,
    /// How many of `contacts` are touching this step.
    active: usize,
    /// The contacts found this step.
    touching: Vec<Touch>,
    /// (key, world point) where each contact that stuck over the last step
    /// stuck; the next step's list is built in `next_anchors`.
    anchors: Vec<(u32, Vector3<f64>)>,
    next_anchors: Vec<(u32, Vector3<f64>)>,
    /// What each contact exerted over the last step.
    applied: Vec<AppliedForce>,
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
                        anchors: Vec::new(),
                        next_anchors: Vec::new(),
                        applied: Vec::new(),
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
        let dt = scene.settings.dt;
        let substeps = scene.settings.substeps.max(1);
        let h = dt / f64::from(substeps);
        for (r, slot) in self.robots.iter_mut().enumerate() {
            let robot = &scene.robots[r];
            let s = &mut states[r];
            let fail = |e: crate::kinematics::SizeMismatch| format!("robot `{}`: {e}", robot.name);
            match slot {
                Some(dynamic) => {
                    for k in 0..substeps {
                        let t = t_next - dt + f64::from(k) * h;
                        let world = (self.ground, &self.obstacles, &self.gravity);
                        dynamic.advance(robot, s, world, t, h)?;
                    }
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

    /// The forces robot `r`'s contacts exerted over the last step (empty
    /// for a kinematic robot or one touching nothing).
    pub fn contact_forces(&self, r: usize) -> &[AppliedForce] {
        match self.robots.get(r) {
            Some(Some(dynamic)) => &dynamic.applied,
            _ => &[],
        }
    }

    /// The wrench robot `r`'s contacts exerted on body `body` over the
    /// last step: (force, moment about `origin`), world axes.
    pub fn contact_wrench(
        &self,
        r: usize,
        body: usize,
        origin: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let on_body = self.contact_forces(r).iter().filter(|a| a.body == body);
        on_body.fold((Vector3::zeros(), Vector3::zeros()), |(f, m), a| {
            (f + a.force, m + (a.point - origin).cross(&a.force))
        })
    }

    /// The centre of pressure of robot `r`'s contacts over the last step
    /// (the measured ZMP): the point of the horizontal plane at their mean
    /// height (weighted by the vertical force) where their moment has no
    /// horizontal part. `None` when they carry less than 1 mN vertically.
    pub fn center_of_pressure(&self, r: usize) -> Option<Vector3<f64>> {
        center_of_pressure(self.contact_forces(r))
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

/// The centre of pressure of `forces`: see [`Physics::center_of_pressure`].
fn center_of_pressure(forces: &[AppliedForce]) -> Option<Vector3<f64>> {
    const MIN_VERTICAL_FORCE: f64 = 1e-3;
    let (mut force, mut moment, mut height) = (Vector3::zeros(), Vector3::zeros(), 0.0);
    for a in forces {
        force += a.force;
        moment += a.point.cross(&a.force);
        height += a.point.z * a.force.z;
    }
    if force.z < MIN_VERTICAL_FORCE {
        return None;
    }
    let z = height / force.z;
    // The moment about (x, y, z) is M − p × F; its x and y parts vanish.
    let x = (z * force.x - moment.y) / force.z;
    let y = (moment.x + z * force.y) / force.z;
    Some(Vector3::new(x, y, z))
}

impl DynamicRobot {
    /// One dynamics step of `h` s from time `t` for robot `robot` in state
    /// `s`, in a world of (ground, obstacles, gravity).
    fn advance(
        &mut self,
        robot: &crate::scene::SceneRobot,
        s: &mut RobotState,
        (ground, obstacles, gravity): (bool, &Obstacles, &Vector3<f64>),
        t: f64,
        h: f64,
    ) -> Result<(), String> {
        let fail =
            |e: articulated::StepError| format!("robot `{}` at t = {t:.3} s: {e}", robot.name);
        self.find_contacts(robot, &s.base, &s.positions, ground, obstacles, t)?;
        let state = JointState {
            q: &mut s.positions,
            v: &mut s.velocities,
            effort: &mut s.efforts,
            base: robot.model.floating_base.then_some(BaseState {
                pose: &mut s.base,
                velocity: &mut s.base_velocity,
            }),
        };
        let targets = Targets {
            q: &s.targets,
            v: &s.velocity_targets,
            velocity_only: s.velocity_control,
            feed_forward: s.feed_forward_on.then_some(&s.feed_forward[..]),
        };
        let contacts = &self.contacts[..self.active];
        self.engine
            .step(
                &robot.model,
                &robot.base,
                gravity,
                &self.gains,
                targets,
                contacts,
                h,
                state,
            )
            .map_err(fail)?;
        self.keep_forces();
        Ok(())
    }

    /// The links' points below the ground (with `ground`) or inside an
    /// obstacle at time `t`, with the robot on `base` (its state's: the
    /// scene's for a fixed base) at `q`, as the first
    /// `self.active` of `self.contacts` (their buffers reused step to step).
    fn find_contacts(
        &mut self,
        robot: &crate::scene::SceneRobot,
        base: &Isometry3<f64>,
        q: &[f64],
        ground: bool,
        obstacles: &Obstacles,
        t: f64,
    ) -> Result<(), String> {
        self.active = 0;
        self.touching.clear();
        let Some(collision) = &self.collision else {
            return Ok(());
        };
        let fail = |e: crate::kinematics::SizeMismatch| format!("robot `{}`: {e}", robot.name);
        self.engine.forward(&robot.model, base, q).map_err(fail)?;
        let ws = self.engine.workspace();
        let (touching, anchors) = (&mut self.touching, &self.anchors);
        let mut touch = |body, key, point, push: Vector3<f64>, depth| {
            // Two tangents orthogonal to the push.
            let side = if push.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            let t1 = push.cross(&side).normalize();
            let t2 = push.cross(&t1);
            let anchor = anchors.iter().find(|(k, _)| *k == key).map(|(_, at)| *at);
            touching.push(Touch {
                body,
                key,
                point,
                push,
                tangents: [t1, t2],
                depth,
                anchor,
            });
        };
        if ground {
            // Points touching the ground count from the start (a robot
            // standing at z = 0 is held from its first step); one that
            // would pull lets go in the step.
            collision.points_below(ws, TOUCHING, |body, key, point| {
                touch(body, key, point, Vector3::z(), -point.z);
            });
        }
        if !obstacles.is_empty() {
            collision.obstacle_contacts(ws, obstacles, t, |body, key, point, push, depth| {
                touch(body, key, point, push, depth);
            });
        }
        let nv = robot.model.nv();
        for touch in &self.touching {
            ws.point_jacobian(&robot.model, touch.body, &touch.point, &mut self.jacobian)
                .map_err(fail)?;
            if self.active == self.contacts.len() {
                self.contacts.push(Contact {
                    normal_row: vec![0.0; nv],
                    tangent_rows: [vec![0.0; nv], vec![0.0; nv]],
                    depth: 0.0,
                    tangent_offset: [0.0; 2],
                    stiffness: GROUND_STIFFNESS,
                    damping: GROUND_DAMPING,
                    friction: CONTACT_FRICTION,
                });
            }
            let contact = &mut self.contacts[self.active];
            // The rows of the point Jacobian along the push and the tangents.
            let jacobian = &self.jacobian;
            let project = |d: &Vector3<f64>, row: &mut [f64]| {
                for (c, value) in row.iter_mut().enumerate() {
                    *value =
                        d.x * jacobian[(0, c)] + d.y * jacobian[(1, c)] + d.z * jacobian[(2, c)];
                }
            };
            project(&touch.push, &mut contact.normal_row);
            let [r1, r2] = &mut contact.tangent_rows;
            project(&touch.tangents[0], r1);
            project(&touch.tangents[1], r2);
            contact.depth = touch.depth;
            // How far it is from where it stuck (0 when new or sliding).
            let away = touch.anchor.map_or(Vector3::zeros(), |at| touch.point - at);
            contact.tangent_offset = touch.tangents.map(|t| t.dot(&away));
            self.active += 1;
        }
        Ok(())
    }

    /// After a step: the world force of every contact, and where the
    /// contacts that stuck stay anchored.
    fn keep_forces(&mut self) {
        self.applied.clear();
        self.next_anchors.clear();
        for (touch, force) in self.touching.iter().zip(self.engine.contact_forces()) {
            let [t1, t2] = touch.tangents;
            self.applied.push(AppliedForce {
                body: touch.body,
                point: touch.point,
                force: touch.push * force.normal + t1 * force.tangent[0] + t2 * force.tangent[1],
                sliding: force.sliding,
            });
            if force.normal > 0.0 && !force.sliding {
                self.next_anchors
                    .push((touch.key, touch.anchor.unwrap_or(touch.point)));
            }
        }
        std::mem::swap(&mut self.anchors, &mut self.next_anchors);
    }
}
