//! Independent checks of an executed run, apart from any planner: every
//! robot's distance to the obstacles and to the other robots, where the run
//! actually put them, at every step and at instants in between, and its
//! joint position and velocity limits.

use nalgebra::Isometry3;

use crate::collision::{MeshCache, Obstacles, RobotCollision};
use crate::kinematics::Workspace;
use crate::scene::Scene;
use crate::world::RobotState;

/// What the checks found for one robot.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotVerdict {
    /// The smallest distance to an obstacle or another robot, m
    /// (infinite when there is nothing to measure to).
    pub min_distance: f64,
    /// Instants checked.
    pub instants: u64,
    /// Instants at which it touched an obstacle, another robot or itself.
    pub collisions: u64,
    /// The first of them: (time, its link, what it touched).
    pub first_collision: Option<(f64, String, String)>,
    /// Steps with a joint outside its position or velocity limits.
    pub limit_violations: u64,
}

impl RobotVerdict {
    /// Whether the robot passed: no collision, no limit violated.
    pub fn passed(&self) -> bool {
        self.collisions == 0 && self.limit_violations == 0
    }
}

/// Every robot's base pose and joint positions at one instant.
pub type RobotPoses = Vec<(Isometry3<f64>, Vec<f64>)>;

/// Checks robots' states through a run, with its own collision models.
pub struct Verifier {
    models: Vec<RobotCollision>,
    obstacles: Obstacles,
    workspaces: Vec<Workspace>,
    /// Instants checked between two consecutive observations.
    between: usize,
    /// The last observation: time, and each robot's base and q.
    previous: Option<(f64, RobotPoses)>,
    /// Scratch: each robot's interpolated state.
    instant: RobotPoses,
    /// By robot index.
    pub verdicts: Vec<RobotVerdict>,
}

impl Verifier {
    /// A verifier for `scene`'s robots that also checks `between` instants
    /// between consecutive observations (linear in joint space, as the
    /// robots move between steps); a mesh that cannot be read is an error
    /// naming it.
    pub fn new(scene: &Scene, between: usize) -> Result<Self, String> {
        let mut meshes = MeshCache::default();
        let mut models = scene
            .robots
            .iter()
            .map(|r| RobotCollision::new(&r.model, &r.collision, &mut meshes))
            .collect::<Result<Vec<_>, _>>()?;
        let mut obstacles = Obstacles::from_scene(scene, &mut meshes)?;
        if models.len() > 1 {
            obstacles = obstacles.with_robots(scene, &mut models);
        }
        let n = scene.robots.len();
        Ok(Verifier {
            models,
            obstacles,
            workspaces: scene
                .robots
                .iter()
                .map(|r| Workspace::new(&r.model))
                .collect(),
            between,
            previous: None,
            instant: scene
                .robots
                .iter()
                .map(|r| (r.base, r.initial.clone()))
                .collect(),
            verdicts: vec![
                RobotVerdict {
                    min_distance: f64::INFINITY,
                    instants: 0,
                    collisions: 0,
                    first_collision: None,
                    limit_violations: 0,
                };
                n
            ],
        })
    }

    /// Checks one instant `t` with every robot at `states` (base, q):
    /// returns each robot's distance to the nearest obstacle or other
    /// robot (`None` with nothing to measure to).
    pub fn check(
        &mut self,
        scene: &Scene,
        t: f64,
        states: &[(Isometry3<f64>, Vec<f64>)],
    ) -> Vec<Option<f64>> {
        for (r, (base, q)) in states.iter().enumerate() {
            self.obstacles.hold_robot(r, *base, q);
        }
        let mut distances = Vec::with_capacity(states.len());
        for (r, (robot, (base, q))) in scene.robots.iter().zip(states).enumerate() {
            let ws = &mut self.workspaces[r];
            if ws.forward(&robot.model, base, q).is_err() {
                distances.push(None);
                continue;
            }
            let model = &self.models[r];
            let verdict = &mut self.verdicts[r];
            verdict.instants += 1;
            let found = model.min_distance(ws, &self.obstacles, t);
            if let Some(p) = &found {
                verdict.min_distance = verdict.min_distance.min(p.distance);
            }
            // Contact (self-contact too) is decided by the exact test, not
            // a zero distance.
            if model.in_collision(ws, &self.obstacles, t) {
                verdict.collisions += 1;
                if verdict.first_collision.is_none() {
                    let pair = model
                        .collisions(ws, &self.obstacles, t, true)
                        .into_iter()
                        .next()
                        .unwrap_or_default();
                    verdict.first_collision = Some((t, pair.0, pair.1));
                }
            }
            distances.push(found.map(|p| p.distance));
        }
        distances
    }

    /// Checks the world after a step: the instants since the last
    /// observation, then this one, and every joint's limits.
    pub fn observe(&mut self, scene: &Scene, t: f64, robots: &[RobotState]) {
        let now: RobotPoses = robots
            .iter()
            .map(|s| (s.base, s.positions.clone()))
            .collect();
        if let Some((t0, before)) = self.previous.take() {
            for k in 1..=self.between {
                let u = k as f64 / (self.between + 1) as f64;
                let mut instant = std::mem::take(&mut self.instant);
                for ((slot, (base0, q0)), (base1, q1)) in instant.iter_mut().zip(&before).zip(&now)
                {
                    slot.0 = base0.lerp_slerp(base1, u);
                    slot.1.clear();
                    slot.1
                        .extend(q0.iter().zip(q1).map(|(a, b)| a + (b - a) * u));
                }
                self.check(scene, t0 + (t - t0) * u, &instant);
                self.instant = instant;
            }
        }
        self.check(scene, t, &now);
        for ((verdict, state), robot) in self.verdicts.iter_mut().zip(robots).zip(&scene.robots) {
            let slack = 1e-9;
            let outside = robot.model.joints.iter().enumerate().any(|(i, j)| {
                let l = &j.limits;
                state.positions[i] < l.lower - slack
                    || state.positions[i] > l.upper + slack
                    || state.velocities[i].abs() > l.velocity * (1.0 + slack) + slack
            });
            verdict.limit_violations += u64::from(outside);
        }
        self.previous = Some((t, now));
    }
}
