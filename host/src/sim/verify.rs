//! Independent checks of an executed run, apart from any planner: every
//! robot's distance to the obstacles and to the other robots, where the run
//! actually put them, at every step and at instants in between, and its
//! joint position and velocity limits; and the scene's `[[task_check]]`s:
//! how far a link (or the centroid of several robots' links) strays from
//! its circle or path, and how much of it was done.

use nalgebra::{Isometry3, Vector3};

use crate::collision::{MeshCache, Obstacles, RobotCollision};
use crate::kinematics::Workspace;
use crate::scene::{Scene, TaskCheck, TaskCurve};
use crate::world::RobotState;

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

/// What the checks found for one `[[task_check]]`.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskVerdict {
    /// "robot/link", or "a+b+c/link" for a centroid.
    pub label: String,
    /// The robots it checks, by scene index.
    pub robots: Vec<usize>,
    /// The largest distance from the curve, m.
    pub max_error: f64,
    /// The tolerance, m.
    pub tolerance: f64,
    /// How much of the task was done at the last instant: the fraction of
    /// the circle gone round (net), or of the path's length reached.
    pub progress: f64,
    /// Circles: the angle at the last instant, rad.
    last_angle: Option<f64>,
    /// Circles: the net angle gone round, rad.
    turned: f64,
    /// Paths: the distance from the path's end at the last instant, m
    /// (infinite for circles).
    end_distance: f64,
}

impl TaskVerdict {
    /// Whether the task was met: within the tolerance all along, and done
    /// (all the way round, or at the path's end within the tolerance).
    pub fn passed(&self) -> bool {
        self.max_error <= self.tolerance
            && (self.progress >= 1.0 - 1e-3 || self.end_distance <= self.tolerance)
    }

    fn new(check: &TaskCheck) -> Self {
        TaskVerdict {
            label: check.label.clone(),
            robots: check.links.iter().map(|(r, _)| *r).collect(),
            max_error: 0.0,
            tolerance: check.tolerance,
            progress: 0.0,
            last_angle: None,
            turned: 0.0,
            end_distance: f64::INFINITY,
        }
    }

    /// Takes the task point `p` at one instant.
    fn observe(&mut self, curve: &TaskCurve, p: Vector3<f64>) {
        match curve {
            TaskCurve::Circle {
                center,
                radius,
                normal,
            } => {
                let d = p - center;
                let axial = d.dot(normal);
                let radial = d - normal * axial;
                let error = (axial * axial + (radial.norm() - radius).powi(2)).sqrt();
                self.max_error = self.max_error.max(error);
                // The angle in the circle's plane, unwrapped.
                let u = normal.cross(&Vector3::x());
                let u = if u.norm() > 1e-6 {
                    u
                } else {
                    normal.cross(&Vector3::y())
                }
                .normalize();
                let v = normal.cross(&u);
                let angle = radial.dot(&v).atan2(radial.dot(&u));
                if let Some(last) = self.last_angle {
                    let tau = std::f64::consts::TAU;
                    self.turned += (angle - last + std::f64::consts::PI).rem_euclid(tau)
                        - std::f64::consts::PI;
                }
                self.last_angle = Some(angle);
                self.progress = self.turned.abs() / std::f64::consts::TAU;
            }
            TaskCurve::Path { points, .. } => {
                let (error, fraction) = nearest_on_polyline(points, &p);
                self.max_error = self.max_error.max(error);
                self.progress = fraction;
                self.end_distance = (points[points.len() - 1] - p).norm();
            }
        }
    }
}

/// The distance from `p` to a polyline and the arc-length fraction of its
/// nearest point.
fn nearest_on_polyline(points: &[Vector3<f64>], p: &Vector3<f64>) -> (f64, f64) {
    let lengths: Vec<f64> = points.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let total: f64 = lengths.iter().sum();
    let (mut best, mut fraction, mut walked) = (f64::INFINITY, 0.0, 0.0);
    for (w, length) in points.windows(2).zip(&lengths) {
        let along = if *length > 0.0 {
            ((p - w[0]).dot(&(w[1] - w[0])) / (length * length)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let distance = (w[0] + (w[1] - w[0]) * along - p).norm();
        if distance < best {
            best = distance;
            fraction = if total > 0.0 {
                (walked + along * length) / total
            } else {
                1.0
            };
        }
        walked += length;
    }
    (best, fraction)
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
    /// By `[[task_check]]`, in scene order.
    pub tasks: Vec<TaskVerdict>,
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
                    nearest: None,
                    instants: 0,
                    collisions: 0,
                    first_collision: None,
                    limit_violations: 0,
                };
                n
            ],
            tasks: scene.task_checks.iter().map(TaskVerdict::new).collect(),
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
            if let Some(p) = &found
                && p.distance < verdict.min_distance
            {
                verdict.min_distance = p.distance;
                verdict.nearest = Some((t, p.pair.0.clone(), p.pair.1.clone()));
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
        for (check, verdict) in scene.task_checks.iter().zip(&mut self.tasks) {
            let sum: Vector3<f64> = check
                .links
                .iter()
                .map(|&(r, body)| self.workspaces[r].frames[body].translation.vector)
                .sum();
            verdict.observe(&check.curve, sum / check.links.len() as f64);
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
