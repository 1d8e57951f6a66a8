//! Questions plugins ask the world: objects by name and their poses, a
//! robot's state, kinematics at any configuration, and collision queries
//! against the one collision world (`crate::collision::world` says what
//! they see of the other robots).

use gantry_plugin_api::abi::{ObjectKind, ObjectRef, RobotId};
use nalgebra::Isometry3;

use super::{Error, KinematicsBuffers, World};
use crate::collision::{Obstacles, RobotCollision};
use crate::kinematics::RobotState;
use crate::scene::RobotModel;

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
    /// Looks up any object by name.
    pub fn find_object(&self, name: &str) -> Option<ObjectRef> {
        self.by_name
            .get(name)
            .copied()
            .filter(|o| !self.unknown_to_controllers(*o))
    }

    /// Whether `object` is an obstacle the controllers do not know of
    /// (`known = false`): the object queries answer as if it did not exist.
    fn unknown_to_controllers(&self, object: ObjectRef) -> bool {
        object.kind == ObjectKind::Obstacle
            && self
                .scene
                .obstacles
                .get(object.index as usize)
                .is_some_and(|o| !o.known)
    }

    /// The scene name of an object.
    pub fn object_name(&self, object: ObjectRef) -> Result<&str, Error> {
        if self.unknown_to_controllers(object) {
            return Err(Error::unknown(object));
        }
        let index = object.index as usize;
        let name = match object.kind {
            ObjectKind::Robot => self.scene.robots.get(index).map(|r| &r.name),
            ObjectKind::Obstacle => self.scene.obstacles.get(index).map(|o| &o.name),
            ObjectKind::Path => self.scene.paths.get(index).map(|p| &p.name),
        };
        name.map(String::as_str)
            .ok_or_else(|| Error::unknown(object))
    }

    /// The world pose of an object at time `time`.
    pub fn object_pose(&self, object: ObjectRef, time: f64) -> Result<Isometry3<f64>, Error> {
        if self.unknown_to_controllers(object) {
            return Err(Error::unknown(object));
        }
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
        pose.ok_or_else(|| Error::unknown(object))
    }

    /// The pose of obstacle `k` when it is a free body under the dynamics.
    pub fn free_body_pose(&self, k: usize) -> Option<Isometry3<f64>> {
        self.physics.as_ref().and_then(|p| p.free_pose(k))
    }

    /// Where obstacle `k` is now: a free body where the dynamics put it,
    /// any other where its trajectory says at the current time.
    pub fn obstacle_pose(&self, k: usize) -> Isometry3<f64> {
        self.physics
            .as_ref()
            .and_then(|p| p.free_pose(k))
            .unwrap_or_else(|| self.scene.obstacles[k].motion.sample(self.time()))
    }

    /// The pose on a path at arc-length fraction `s` (clamped to [0, 1]).
    pub fn path_pose(&self, path: ObjectRef, s: f64) -> Result<Isometry3<f64>, Error> {
        match (path.kind, self.scene.paths.get(path.index as usize)) {
            (ObjectKind::Path, Some(p)) if s.is_finite() => Ok(p.points.sample(s.clamp(0.0, 1.0))),
            (ObjectKind::Path, Some(_)) => Err(Error::InvalidValue(format!(
                "path parameter must be finite, not {s}"
            ))),
            _ => Err(Error::unknown(path)),
        }
    }

    /// The state of a robot, or an error naming the bad handle.
    pub fn robot(&self, robot: RobotId) -> Result<&RobotState, Error> {
        self.robots
            .get(robot.0 as usize)
            .ok_or_else(|| Error::unknown_robot(robot))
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
    ) -> Result<(&RobotModel, &mut KinematicsBuffers), Error> {
        self.scene_robot(robot)?;
        let index = robot.0 as usize;
        // Borrowed apart from the kinematics buffers below.
        let scene_robot = &self.scene.robots[index];
        let model = &scene_robot.model;
        if let Some(bad) = q.iter().find(|v| !v.is_finite()) {
            return Err(Error::InvalidValue(format!(
                "q for robot `{}` holds {bad}",
                scene_robot.name
            )));
        }
        let (base, q) = match split_base(model, q) {
            Some((base, joints)) => (base, joints),
            None => (self.robots[index].base, q),
        };
        let buffers = &mut self.kinematics[index];
        buffers
            .workspace
            .forward(model, &base, q)
            .map_err(|e| Error::size(&scene_robot.name, &e))?;
        Ok((model, buffers))
    }

    /// Like [`World::kinematics_at`], with the robot's collision model and
    /// the obstacles (built on first use; a mesh that cannot be read is an
    /// error naming it).
    pub fn collision_at(&mut self, robot: RobotId, q: &[f64]) -> Result<CollisionView<'_>, Error> {
        self.collision_world()?;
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
    ) -> Result<f64, Error> {
        if robots.is_empty() {
            // Found by fuzzing the host calls: an empty group has no
            // collision world to measure in.
            return Err(Error::InvalidValue(
                "group_clearance needs at least one robot".to_owned(),
            ));
        }
        let mut slices = Vec::with_capacity(robots.len());
        let mut at = 0;
        for &robot in robots {
            let n = self.scene_robot(robot)?.model.joints.len();
            q.get(at..at + n).ok_or_else(|| {
                Error::SizeMismatch(format!(
                    "the group's joint vectors need more than the {} values given",
                    q.len()
                ))
            })?;
            slices.push((robot, at..at + n));
            at += n;
        }
        if at != q.len() {
            return Err(Error::SizeMismatch(format!(
                "the group has {at} joints but {} values were given",
                q.len()
            )));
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
                .map_err(|e| Error::size(&spec.name, &e))?;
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
}

/// A floating-base robot's `q` that leads with its base pose (x, y, z, qx,
/// qy, qz, qw, then the joints), split into the pose (its quaternion
/// normalised) and the joints; `None` for any other `q`.
fn split_base<'q>(model: &RobotModel, q: &'q [f64]) -> Option<(Isometry3<f64>, &'q [f64])> {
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
