//! Free rigid bodies through rapier3d: the scene's obstacles with a mass
//! fall, slide, stack and are pushed by robots; the ground and fixed
//! obstacles are fixed bodies, moving obstacles and every robot link are
//! kinematic bodies placed where the trajectory and the robot's state say.
//! (Robots are not pushed back by free bodies: their dynamics are Gantry's
//! own, see [`super::articulated`].)

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::{ColliderBuilder, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle};

use crate::collision::{MeshCache, obstacle_collider, parry_shape};
use crate::kinematics::Workspace;
use crate::scene::Scene;

/// Half thickness of the ground slab under z = 0 (a finite box rather than
/// a half-space), m.
const GROUND_HALF_THICKNESS: f64 = 0.5;
/// Half width of the ground slab, m.
const GROUND_HALF_WIDTH: f64 = 100.0;

/// The rapier world of the free bodies and what they touch.
pub struct RigidWorld {
    world: PhysicsWorld,
    /// (obstacle index, body) of each free body.
    free: Vec<(usize, RigidBodyHandle)>,
    /// (obstacle index, body) of each moving obstacle.
    moving: Vec<(usize, RigidBodyHandle)>,
    /// Per robot: (body index, rapier body) of each link with shapes.
    links: Vec<Vec<(usize, RigidBodyHandle)>>,
}

impl std::fmt::Debug for RigidWorld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RigidWorld({} free bodies)", self.free.len())
    }
}

/// An f64 isometry as a rapier (parry) pose.
fn pose(p: &Isometry3<f64>) -> rapier3d::math::Pose {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    rapier3d::math::Pose::from_parts(
        rapier3d::math::Vector::new(t.x as f32, t.y as f32, t.z as f32),
        rapier3d::math::Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32)
            .normalize(),
    )
}

/// A rapier pose as an f64 isometry.
fn isometry(p: &rapier3d::math::Pose) -> Isometry3<f64> {
    let (t, r) = (p.translation, p.rotation);
    Isometry3::from_parts(
        Translation3::new(f64::from(t.x), f64::from(t.y), f64::from(t.z)),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            f64::from(r.w),
            f64::from(r.x),
            f64::from(r.y),
            f64::from(r.z),
        )),
    )
}

impl RigidWorld {
    /// The rapier world of `scene` when it has free bodies (`None`
    /// otherwise: nothing would move in it).
    pub fn new(scene: &Scene, meshes: &mut MeshCache) -> Result<Option<Self>, String> {
        if scene.obstacles.iter().all(|o| o.free.is_none()) {
            return Ok(None);
        }
        let mut world = PhysicsWorld::new();
        let [gx, gy, gz] = scene.settings.gravity;
        world.gravity = rapier3d::math::Vector::new(gx as f32, gy as f32, gz as f32);
        world.integration_parameters.dt = scene.settings.dt as f32;
        if scene.settings.ground {
            let slab = Isometry3::translation(0.0, 0.0, -GROUND_HALF_THICKNESS);
            let w = GROUND_HALF_WIDTH as f32;
            world.insert(
                RigidBodyBuilder::fixed().pose(pose(&slab)),
                ColliderBuilder::cuboid(w, w, GROUND_HALF_THICKNESS as f32).friction(0.8),
            );
        }
        let (mut free, mut moving) = (Vec::new(), Vec::new());
        for (k, o) in scene.obstacles.iter().enumerate() {
            if !o.collidable && o.free.is_none() {
                continue;
            }
            let start = o.motion.sample(0.0);
            let (shape, offset) = obstacle_collider(&o.shape, meshes, o.free.is_some())
                .map_err(|e| format!("obstacle `{}`: {e}", o.name))?;
            let mut collider = ColliderBuilder::new(shape).position(pose(&offset));
            let body = match o.free {
                Some(free_body) => {
                    collider = collider
                        .mass(free_body.mass as f32)
                        .friction(free_body.friction as f32)
                        .restitution(free_body.restitution as f32);
                    RigidBodyBuilder::dynamic().can_sleep(false)
                }
                None if o.moving => RigidBodyBuilder::kinematic_position_based(),
                None => RigidBodyBuilder::fixed(),
            };
            let (handle, _) = world.insert(body.pose(pose(&start)), collider);
            if o.free.is_some() {
                free.push((k, handle));
            } else if o.moving {
                moving.push((k, handle));
            }
        }
        let mut links = Vec::new();
        for robot in &scene.robots {
            let mut bodies = Vec::new();
            if !robot.collision.disabled {
                for (b, body) in robot.model.bodies.iter().enumerate() {
                    if body.collisions.is_empty()
                        || robot.collision.ignored_links.contains(&body.name)
                    {
                        continue;
                    }
                    let handle = world.insert_body(RigidBodyBuilder::kinematic_position_based());
                    for geometry in &body.collisions {
                        let (shape, fix) =
                            parry_shape(&geometry.shape, meshes, false).map_err(|e| {
                                format!("robot `{}` link `{}`: {e}", robot.name, body.name)
                            })?;
                        world.insert_collider(
                            ColliderBuilder::new(shape).position(pose(&(geometry.origin * fix))),
                            Some(handle),
                        );
                    }
                    bodies.push((b, handle));
                }
            }
            links.push(bodies);
        }
        Ok(Some(RigidWorld {
            world,
            free,
            moving,
            links,
        }))
    }

    /// Advances the free bodies by one step to time `t_next`, with robot
    /// `r`'s links where `robots(r)` places them and the moving obstacles on
    /// their trajectories.
    pub fn step<'a>(
        &mut self,
        scene: &Scene,
        t_next: f64,
        robots: impl Fn(usize) -> &'a Workspace,
    ) {
        for &(k, handle) in &self.moving {
            let at = pose(&scene.obstacles[k].motion.sample(t_next));
            self.world.bodies[handle].set_next_kinematic_position(at);
        }
        for (r, links) in self.links.iter().enumerate() {
            let ws = robots(r);
            for &(b, handle) in links {
                let frame = &ws.frames[b];
                let at = Isometry3::from_parts(
                    frame.translation,
                    UnitQuaternion::from_rotation_matrix(&frame.rotation),
                );
                self.world.bodies[handle].set_next_kinematic_position(pose(&at));
            }
        }
        self.world.step();
    }

    /// The pose of obstacle `k` if it is a free body.
    pub fn free_pose(&self, k: usize) -> Option<Isometry3<f64>> {
        self.free
            .iter()
            .find(|(index, _)| *index == k)
            .map(|&(_, handle)| isometry(self.world.bodies[handle].position()))
    }

    /// The linear velocity of obstacle `k` if it is a free body, m/s.
    pub fn free_velocity(&self, k: usize) -> Option<Vector3<f64>> {
        self.free
            .iter()
            .find(|(index, _)| *index == k)
            .map(|&(_, handle)| {
                let v = self.world.bodies[handle].linvel();
                Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
            })
    }
}
