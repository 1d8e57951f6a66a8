//! The one place robots and obstacles are assembled into what collision
//! and distance queries see: [`CollisionWorld::from_scene`].
//!
//! What a query sees of the other robots, everywhere (the simulation's
//! host API, `gantry plan`, `gantry query`, the verifier): each other
//! robot on its known joint path at the query's time — its scene
//! `trajectory`, or a plan its controller shared — and a robot without
//! one standing where it is now (at its initial configuration before a
//! run). A query may pin robots elsewhere ([`Obstacles::pin_robot`],
//! [`CollisionWorld::hold_robot`]) to ask about them at once.

use nalgebra::Isometry3;

use super::{MeshCache, Obstacles, RobotCollision};
use crate::scene::Scene;
use crate::scene::keyframes::JointPath;

/// Which of a scene's things a collision world holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contents {
    /// Every collidable obstacle, and with several robots each robot's
    /// links as obstacles to the others.
    Everything,
    /// [`Contents::Everything`] but the obstacles unknown to the
    /// controllers (`known = false`): what plugins' queries see.
    Known,
    /// The collidable obstacles that are not free bodies, and no robot
    /// links: what the dynamics' robot contacts are computed against
    /// (free bodies are the rigid-body engine's).
    FixedObstacles,
}

/// Every robot's collision model and the obstacles its queries see.
pub struct CollisionWorld {
    /// By robot index.
    pub robots: Vec<RobotCollision>,
    /// The obstacles (and, with several robots, the robots' links).
    pub obstacles: Obstacles,
}

impl std::fmt::Debug for CollisionWorld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "CollisionWorld({} robots)", self.robots.len())
    }
}

impl CollisionWorld {
    /// The collision world of `scene`, meshes read through `meshes`: every
    /// obstacle, and every robot among the others' obstacles, on its scene
    /// trajectory or at its initial configuration. A mesh that cannot be
    /// read is an error naming the file and the link or obstacle.
    pub fn from_scene(scene: &Scene, meshes: &mut MeshCache) -> Result<Self, String> {
        Self::build(scene, meshes, Contents::Everything)
    }

    /// The collision world of `scene` holding `contents`.
    pub fn build(
        scene: &Scene,
        meshes: &mut MeshCache,
        contents: Contents,
    ) -> Result<Self, String> {
        let mut robots = scene
            .robots
            .iter()
            .map(|r| {
                RobotCollision::new(&r.model, &r.collision, meshes)
                    .map_err(|e| format!("robot `{}`: {e}", r.name))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let obstacles = match contents {
            Contents::Everything | Contents::Known => {
                let known_only = contents == Contents::Known;
                let mut obstacles = Obstacles::from_scene(scene, meshes, known_only)?;
                if robots.len() > 1 {
                    obstacles = obstacles.with_robots(scene, &mut robots);
                    for (r, robot) in scene.robots.iter().enumerate() {
                        if let Some(path) = &robot.trajectory {
                            obstacles.set_robot_path(r, robot.base, path.clone());
                        }
                    }
                }
                obstacles
            }
            Contents::FixedObstacles => Obstacles::not_free(scene, meshes)?,
        };
        Ok(CollisionWorld { robots, obstacles })
    }

    /// Shows robot `r` to the others standing at `q` with its base at
    /// `base`, at every time (no effect with a single robot).
    pub fn hold_robot(&mut self, r: usize, base: Isometry3<f64>, q: &[f64]) {
        self.obstacles.hold_robot(r, base, q);
    }

    /// Shows robot `r` to the others on `path` with its base at `base`
    /// (no effect with a single robot).
    pub fn set_robot_path(&mut self, r: usize, base: Isometry3<f64>, path: JointPath) {
        self.obstacles.set_robot_path(r, base, path);
    }
}
