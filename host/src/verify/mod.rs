//! Independent checks of an executed run, apart from any planner: every
//! robot's distance to the obstacles and to the other robots, where the run
//! actually put them, at every step and at instants in between, and its
//! joint position and velocity limits; and the scene's `[[task_check]]`s
//! (`tasks`), `[[balance_check]]`s (`balance`) and `[[torque_check]]`s
//! (`torques`). `report` turns
//! what they found into the run report's `verification` section.

mod balance;
mod report;
mod tasks;
mod torques;

use nalgebra::Isometry3;

use crate::collision::{Collision, CollisionWorld, MeshCache, Obstacles, RobotCollision};
use crate::kinematics::{RobotState, Workspace};
use crate::scene::Scene;
use crate::world::World;

pub use balance::BalanceVerdict;
pub use report::{Failure, FailureKind, VerificationReport};
pub use tasks::TaskVerdict;
pub use torques::TorqueVerdict;

/// Instants checked between two steps of a run (linear in joint space, as
/// the robots move between steps), besides the steps themselves.
pub const CHECKS_BETWEEN_STEPS: usize = 3;

/// What the checks found for one robot.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotVerdict {
    /// The smallest distance to an obstacle or another robot, m
    /// (infinite when there is nothing to measure to).
    pub min_distance: f64,
    /// Where that was: (time, its link, the nearest other thing).
    pub nearest: Option<(f64, String, String)>,
    /// Instants checked.
    pub instants: u64,
    /// Instants at which it touched an obstacle, another robot or itself
    /// (other than what it may touch).
    pub collisions: u64,
    /// The first of them.
    pub first_collision: Option<(f64, Collision)>,
    /// Instants at which it touched only what the scene says it may touch
    /// (its `may_touch` list): contacts, not failures.
    pub contacts: u64,
    /// The first of them: (time, its link, what it touched).
    pub first_contact: Option<(f64, String, String)>,
    /// Steps with a joint outside its position or velocity limits.
    pub limit_violations: u64,
    /// The first of them: (time, what was exceeded).
    pub first_limit: Option<(f64, FailureKind)>,
}

impl RobotVerdict {
    fn new() -> Self {
        RobotVerdict {
            min_distance: f64::INFINITY,
            nearest: None,
            instants: 0,
            collisions: 0,
            first_collision: None,
            contacts: 0,
            first_contact: None,
            limit_violations: 0,
            first_limit: None,
        }
    }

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
    /// The links in a failing collision at the last instant checked:
    /// (robot, link).
    touching: Vec<(usize, String)>,
    /// By robot index.
    pub verdicts: Vec<RobotVerdict>,
    /// By `[[task_check]]`, in scene order.
    pub tasks: Vec<TaskVerdict>,
    /// By `[[balance_check]]`, in scene order.
    pub balance: Vec<BalanceVerdict>,
    /// By `[[torque_check]]`, in scene order.
    pub torques: Vec<TorqueVerdict>,
    /// Robot names, by scene index.
    names: Vec<String>,
}

/// Whether `other` (an obstacle's name or another robot's `robot/link`)
/// is among the names a robot may touch.
fn may_touch(allowed: &[String], other: &str) -> bool {
    allowed.iter().any(|name| {
        other == name
            || other
                .strip_prefix(name.as_str())
                .is_some_and(|rest| rest.starts_with('/'))
    })
}

impl Verifier {
    /// A verifier for `scene`'s robots that also checks `between` instants
    /// between consecutive observations (linear in joint space, as the
    /// robots move between steps); a mesh that cannot be read is an error
    /// naming it.
    pub fn new(scene: &Scene, between: usize, meshes: &mut MeshCache) -> Result<Self, String> {
        let CollisionWorld {
            robots: models,
            obstacles,
        } = CollisionWorld::from_scene(scene, meshes)?;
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
            touching: Vec::new(),
            verdicts: vec![RobotVerdict::new(); n],
            tasks: scene.task_checks.iter().map(TaskVerdict::new).collect(),
            balance: scene
                .balance_checks
                .iter()
                .map(|c| BalanceVerdict::new(scene, c))
                .collect(),
            torques: scene
                .torque_checks
                .iter()
                .map(|&r| TorqueVerdict::new(scene, r))
                .collect(),
            names: scene.robots.iter().map(|r| r.name.clone()).collect(),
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
        self.touching.clear();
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
            if let Some(p) = &found
                && p.distance < verdict.min_distance
            {
                verdict.min_distance = p.distance;
                verdict.nearest = Some((t, p.pair.0.clone(), p.pair.1.clone()));
            }
            // Contact (self-contact too) is decided by the exact test, not
            // a zero distance; the cheap test first, the names only then.
            if model.in_collision(ws, &self.obstacles, t) {
                let pairs = model.collisions(ws, &self.obstacles, t, false);
                let failing: Vec<&Collision> = pairs
                    .iter()
                    .filter(|c| !may_touch(&robot.collision.may_touch, &c.other))
                    .collect();
                match failing.first() {
                    Some(&first) => {
                        verdict.collisions += 1;
                        if verdict.first_collision.is_none() {
                            verdict.first_collision = Some((t, first.clone()));
                        }
                        self.touching
                            .extend(failing.iter().map(|c| (r, c.link.clone())));
                    }
                    None => {
                        verdict.contacts += 1;
                        if verdict.first_contact.is_none()
                            && let Some(c) = pairs.first()
                        {
                            verdict.first_contact = Some((t, c.link.clone(), c.other.clone()));
                        }
                    }
                }
            }
            distances.push(found.map(|p| p.distance));
        }
        for (check, verdict) in scene.task_checks.iter().zip(&mut self.tasks) {
            let sum: nalgebra::Vector3<f64> = check
                .links
                .iter()
                .map(|&(r, body)| self.workspaces[r].frames[body].translation.vector)
                .sum();
            verdict.observe(check, t, sum / check.links.len() as f64);
        }
        distances
    }

    /// The links in a failing collision at the last instant checked, as
    /// (robot, link).
    pub fn touching(&self) -> &[(usize, String)] {
        &self.touching
    }

    /// Puts free body `k` (a scene obstacle under the dynamics) at `pose`
    /// for the checks from now on.
    pub fn place_free_body(&mut self, k: usize, pose: Isometry3<f64>) {
        self.obstacles.place(k, pose);
    }

    /// Checks the world after a step: free bodies where the dynamics put
    /// them, then [`Verifier::observe`].
    pub fn observe_world(&mut self, world: &World) {
        for k in 0..world.scene.obstacles.len() {
            if let Some(pose) = world.free_body_pose(k) {
                self.place_free_body(k, pose);
            }
        }
        self.observe(&world.scene, world.time(), &world.robots);
    }

    /// Checks the robots after a step: the instants since the last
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
        self.observe_balance(scene, t, &now);
        for verdict in &mut self.torques {
            verdict.observe(scene, t, &robots[verdict.robot]);
        }
        for ((verdict, state), robot) in self.verdicts.iter_mut().zip(robots).zip(&scene.robots) {
            let exceeded = first_exceeded(&robot.model, state);
            if let Some(kind) = exceeded {
                verdict.limit_violations += 1;
                verdict.first_limit.get_or_insert((t, kind));
            }
        }
        self.previous = Some((t, now));
    }

    /// Takes the robots' states at step time `t` (base pose and joints,
    /// by scene robot) into the balance checks.
    pub fn observe_balance(
        &mut self,
        scene: &Scene,
        t: f64,
        states: &[(Isometry3<f64>, Vec<f64>)],
    ) {
        for (check, verdict) in scene.balance_checks.iter().zip(&mut self.balance) {
            let (base, q) = &states[check.robot];
            verdict.observe(scene, check, t, *base, q);
        }
    }

    /// The first failure in time among the checks of `robots` (scene
    /// indices; all with `None`), task checks that involve them included.
    pub fn first_failure(&self, robots: Option<&[usize]>) -> Option<Failure> {
        let wanted = |r: usize| robots.is_none_or(|rs| rs.contains(&r));
        let mut found: Vec<Failure> = Vec::new();
        for (r, v) in self.verdicts.iter().enumerate().filter(|(r, _)| wanted(*r)) {
            let robot = &self.names[r];
            if let Some((time, c)) = &v.first_collision {
                found.push(Failure {
                    time: *time,
                    robot: robot.clone(),
                    kind: FailureKind::Collision {
                        link: c.link.clone(),
                        other: c.other.clone(),
                        depth_m: c.depth,
                    },
                });
            }
            if let Some((time, kind)) = &v.first_limit {
                found.push(Failure {
                    time: *time,
                    robot: robot.clone(),
                    kind: kind.clone(),
                });
            }
        }
        for task in &self.tasks {
            if task.robots.iter().any(|&r| wanted(r))
                && let Some(time) = task.failed_at()
            {
                found.push(Failure {
                    time,
                    robot: task.label.clone(),
                    kind: FailureKind::Task {
                        max_error_m: task.max_error,
                        tolerance_m: task.tolerance,
                        progress: task.progress,
                    },
                });
            }
        }
        for b in self
            .balance
            .iter()
            .filter(|b| wanted(b.robot) && !b.passed())
        {
            found.push(Failure {
                time: b.first_failure.unwrap_or(b.worst_at),
                robot: b.label.clone(),
                kind: FailureKind::Balance {
                    outside: b.outside,
                    airborne: b.airborne,
                    slides: b.slides,
                    off_surface: b.off_surface,
                },
            });
        }
        for v in self.torques.iter().filter(|v| wanted(v.robot)) {
            if let Some((time, joint, torque, limit)) = &v.first_over {
                found.push(Failure {
                    time: *time,
                    robot: v.label.clone(),
                    kind: FailureKind::Torque {
                        joint: joint.clone(),
                        torque_nm: *torque,
                        limit_nm: *limit,
                        motors: v.motors,
                    },
                });
            }
        }
        found.into_iter().min_by(|a, b| a.time.total_cmp(&b.time))
    }

    /// What the checks found, for the run report.
    pub fn report(&self, scene: &Scene) -> VerificationReport {
        VerificationReport::new(self, scene)
    }
}

/// The velocities and accelerations at the middle of three consecutive
/// joint vectors, `h0` and `h1` apart, by central differences (for the
/// inverse dynamics of a recorded motion), into `v` and `a`.
fn central_differences(
    (q0, q1, q2): (&[f64], &[f64], &[f64]),
    (h0, h1): (f64, f64),
    v: &mut [f64],
    a: &mut [f64],
) {
    for i in 0..q1.len() {
        v[i] = (q2[i] - q0[i]) / (h0 + h1);
        a[i] = ((q2[i] - q1[i]) / h1 - (q1[i] - q0[i]) / h0) * 2.0 / (h0 + h1);
    }
}

/// The first joint of `state` outside its position or velocity limits
/// (allowing for rounding), if any.
fn first_exceeded(model: &crate::scene::RobotModel, state: &RobotState) -> Option<FailureKind> {
    let slack = 1e-9;
    model.joints.iter().enumerate().find_map(|(i, j)| {
        let l = &j.limits;
        let (q, v) = (state.positions[i], state.velocities[i]);
        if !(q >= l.lower - slack && q <= l.upper + slack) {
            Some(FailureKind::JointLimit {
                joint: j.name.clone(),
                value: q,
                lower: l.lower,
                upper: l.upper,
            })
        } else if v.is_nan() || v.abs() > l.velocity * (1.0 + slack) + slack {
            Some(FailureKind::VelocityLimit {
                joint: j.name.clone(),
                value: v,
                limit: l.velocity,
            })
        } else {
            None
        }
    })
}
