//! Independent checks of an executed run, apart from any planner: every
//! robot's distance to the obstacles and to the other robots, where the run
//! actually put them, at every step and at instants in between, and its
//! joint position and velocity limits; and the scene's `[[task_check]]`s:
//! how far a link (or the centroid of several robots' links) strays from
//! its circle or path, and how much of it was done; and the scene's
//! `[[balance_check]]`s: the ZMP of the recorded motion — the ground
//! wrench the robot's inverse dynamics needs at its free base, for the
//! central-difference velocities and accelerations of three consecutive
//! steps — inside the support polygon of the soles on the ground, and the
//! soles on the ground not sliding.

use nalgebra::{Isometry3, Vector2, Vector3};

use crate::collision::{CollisionWorld, MeshCache, Obstacles, RobotCollision};
use crate::kinematics::RobotState;
use crate::kinematics::Workspace;
use crate::scene::{BalanceCheck, Scene, TaskCheck, TaskCurve};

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

/// What the checks found for one `[[balance_check]]`.
#[derive(Debug, Clone)]
pub struct BalanceVerdict {
    /// The robot's name.
    pub label: String,
    /// The robot, by scene index.
    pub robot: usize,
    /// Steps whose ZMP was checked.
    pub steps: u64,
    /// Steps with the ZMP outside the support polygon.
    pub outside: u64,
    /// The ZMP's smallest distance inside the support polygon, m
    /// (negative: outside).
    pub min_margin: f64,
    /// When that was, s.
    pub worst_at: f64,
    /// Steps with no sole on the ground (or the ground not pushing).
    pub airborne: u64,
    /// The largest movement of a sole on the ground between two steps, m.
    pub max_slide: f64,
    /// Steps on which a sole on the ground moved more than the tolerance.
    pub slides: u64,
    /// The tolerance, m.
    slide_tolerance: f64,
    /// The last three observations: time, base, q.
    window: Vec<(f64, Isometry3<f64>, Vec<f64>)>,
    /// Each foot's sole corners at the last evaluated step, if on the ground.
    soles: Vec<Option<[Vector3<f64>; 4]>>,
    workspace: Workspace,
}

impl BalanceVerdict {
    /// Whether the robot kept its balance: the ZMP always inside, never
    /// airborne, no sole sliding (and something was checked).
    pub fn passed(&self) -> bool {
        self.steps > 0 && self.outside == 0 && self.airborne == 0 && self.slides == 0
    }

    fn new(scene: &Scene, check: &BalanceCheck) -> Self {
        let robot = &scene.robots[check.robot];
        BalanceVerdict {
            label: robot.name.clone(),
            robot: check.robot,
            steps: 0,
            outside: 0,
            min_margin: f64::INFINITY,
            worst_at: 0.0,
            airborne: 0,
            max_slide: 0.0,
            slides: 0,
            slide_tolerance: check.slide_tolerance,
            window: Vec::with_capacity(3),
            soles: vec![None; check.feet.len()],
            workspace: Workspace::new(&robot.model),
        }
    }

    /// Takes the robot's state at `t`; with three in hand, checks the
    /// middle one.
    fn observe(
        &mut self,
        scene: &Scene,
        check: &BalanceCheck,
        t: f64,
        base: Isometry3<f64>,
        q: &[f64],
    ) {
        if self.window.len() == 3 {
            self.window.remove(0);
        }
        self.window.push((t, base, q.to_vec()));
        if self.window.len() < 3 {
            return;
        }
        let model = &scene.robots[check.robot].model;
        let [(t0, b0, q0), (t1, b1, q1), (t2, b2, q2)] =
            [&self.window[0], &self.window[1], &self.window[2]];
        let (h0, h1) = (t1 - t0, t2 - t1);
        if !(h0 > 0.0 && h1 > 0.0) {
            return;
        }
        // Central differences: base origin, base rotation (world angular
        // velocity from the relative rotations), joints.
        let (p0, p1, p2) = (
            b0.translation.vector,
            b1.translation.vector,
            b2.translation.vector,
        );
        let w01 = (b1.rotation * b0.rotation.inverse()).scaled_axis() / h0;
        let w12 = (b2.rotation * b1.rotation.inverse()).scaled_axis() / h1;
        let mut v = Vec::with_capacity(q1.len() + 6);
        let mut a = Vec::with_capacity(q1.len() + 6);
        v.extend(((p2 - p0) / (h0 + h1)).iter());
        v.extend(((w01 + w12) / 2.0).iter());
        a.extend((((p2 - p1) / h1 - (p1 - p0) / h0) * (2.0 / (h0 + h1))).iter());
        a.extend(((w12 - w01) * (2.0 / (h0 + h1))).iter());
        for i in 0..q1.len() {
            v.push((q2[i] - q0[i]) / (h0 + h1));
            a.push(((q2[i] - q1[i]) / h1 - (q1[i] - q0[i]) / h0) * 2.0 / (h0 + h1));
        }
        let ws = &mut self.workspace;
        let mut tau = vec![0.0; v.len()];
        let gravity = Vector3::from(scene.settings.gravity);
        if ws.forward(model, b1, q1).is_err()
            || ws
                .inverse_dynamics(model, &v, &a, &gravity, &mut tau)
                .is_err()
        {
            return;
        }
        self.steps += 1;
        // The soles on the ground (z = 0) and their polygon.
        let mut corners = Vec::new();
        for (k, (body, sole)) in check.feet.iter().enumerate() {
            let frame = ws.frames[*body];
            let world = sole
                .map(|c| frame * nalgebra::Point3::from(c))
                .map(|p| p.coords);
            let down = world.iter().all(|c| c.z.abs() <= check.contact_height);
            if down {
                if let Some(before) = &self.soles[k] {
                    let slide = world
                        .iter()
                        .zip(before)
                        .map(|(a, b)| (a.xy() - b.xy()).norm())
                        .fold(0.0, f64::max);
                    self.max_slide = self.max_slide.max(slide);
                    self.slides += u64::from(slide > self.slide_tolerance);
                }
                corners.extend(world.iter().map(|c| c.xy()));
            }
            self.soles[k] = down.then_some(world);
        }
        let (force, moment) = (
            Vector3::new(tau[0], tau[1], tau[2]),
            Vector3::new(tau[3], tau[4], tau[5]),
        );
        if corners.len() < 3 || force.z <= 0.0 {
            self.airborne += 1;
            return;
        }
        // The point on the ground about which the wrench has no horizontal
        // moment.
        let o = p1;
        let zmp = Vector2::new(
            o.x - (moment.y + o.z * force.x) / force.z,
            o.y + (moment.x - o.z * force.y) / force.z,
        );
        let margin = margin_in_hull(&corners, &zmp);
        if margin < self.min_margin {
            self.min_margin = margin;
            self.worst_at = *t1;
        }
        self.outside += u64::from(margin < 0.0);
    }
}

/// The signed distance of `p` inside the convex hull of `points`
/// (negative outside), by Andrew's monotone chain.
fn margin_in_hull(points: &[Vector2<f64>], p: &Vector2<f64>) -> f64 {
    let mut sorted = points.to_vec();
    sorted.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let cross = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| (a - o).perp(&(b - o));
    let mut hull: Vec<Vector2<f64>> = Vec::new();
    for pass in [false, true] {
        let start = hull.len();
        let ordered: Vec<&Vector2<f64>> = if pass {
            sorted.iter().rev().collect()
        } else {
            sorted.iter().collect()
        };
        for q in ordered {
            while hull.len() >= start + 2
                && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(*q);
        }
        hull.pop();
    }
    if hull.len() < 3 {
        return f64::NEG_INFINITY;
    }
    (0..hull.len())
        .map(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            (b - a).normalize().perp(&(p - a))
        })
        .fold(f64::INFINITY, f64::min)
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
    /// By `[[balance_check]]`, in scene order.
    pub balance: Vec<BalanceVerdict>,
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
            balance: scene
                .balance_checks
                .iter()
                .map(|c| BalanceVerdict::new(scene, c))
                .collect(),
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
        for (check, verdict) in scene.balance_checks.iter().zip(&mut self.balance) {
            let state = &robots[check.robot];
            verdict.observe(scene, check, t, state.base, &state.positions);
        }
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
