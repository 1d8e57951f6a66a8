//! TCMP-MO (PLANNERS.md §1): task-constrained motion planning with moving
//! obstacles, as a Gantry plugin; the kinematic case below, the dynamic
//! case (`dynamic`) in `Search::dynamic_motion`.
//!
//! Offline (`start`), within the host's budget, it grows a tree in the
//! task-constrained state-time space: each iteration takes a random task
//! sample y_d(s_j), a random IK solution of it and a random time, finds the
//! vertex nearest to that state among those earlier in time, and from it
//! integrates a forward motion (to the next sample) and a backward one (to
//! the previous) with random path speeds ṡ and random null-space
//! residuals w̃ (or, every `exploit_every`-th time, the descent direction
//! −∇H of the chosen cost: joint-range centring, clearance or
//! manipulability):
//!
//! q' = J#(±y_d' + k_p e_y) + (I − J#J) w̃, with q̇ = ṡ q'.
//!
//! A motion is kept when every substep is collision-free against the
//! obstacles *at its own time*, inside the joint limits and under the
//! velocity limits. The plan is found when a vertex reaches the last
//! sample. Online (`step`) it plays the timed joint path back.
//!
//! Task: the position of `link` along a circle (`center`, `radius`,
//! `normal`) or a scene `[[path]]` (`path`), in `samples` pieces. The
//! robot must start on the task (its link at y_d(0)).

mod settings;

use gantry_planning_kit::SplitMix64;
use gantry_planning_kit::playback::position_at;
use gantry_planning_kit::step::task_step;
use gantry_planning_kit::task::{OrientationPath, TaskPath};
use gantry_planning_kit::tree::Tree;
use gantry_plugin_api::prelude::nalgebra::{
    DMatrix, DVector, Isometry3, Matrix6xX, Translation3, Vector3,
};
use gantry_plugin_api::prelude::*;
use gantry_plugin_api::termination::Termination;
use settings::TcmpMoSettings;

/// The task is met when the link is this close to y_d(s), m.
const TASK_TOLERANCE: f64 = 1e-3;

/// An orientation task is met within this angle, rad.
const ORIENTATION_TOLERANCE: f64 = 1e-3;

/// The plugin's settings and, after `start`, its plan.
pub struct TcmpMo {
    settings: TcmpMoSettings,
    rng: SplitMix64,
    plan: Option<Plan>,
}

/// The state a dynamic-case vertex adds to (q, t): joint velocities and
/// path speed (signed), and the largest torque ratio on the way there.
#[derive(Debug, Clone, Default)]
struct Motion {
    qd: Vec<f64>,
    sdot: f64,
    torque_ratio: f64,
}

/// The dynamic case's random velocities are within this share of the
/// velocity limits.
const RANDOM_VELOCITY_SHARE: f64 = 0.2;

/// The chance that a dynamic motion ends at rest on its sample (from
/// where the next may go either way, or wait).
const REST_CHANCE: f64 = 0.2;

/// Dynamic case: the longest the arm may take to come to rest at the
/// task's end, s.
const SETTLE_S: f64 = 3.0;

/// Dynamic case: at rest means every joint slower than this, rad/s.
const REST_SPEED: f64 = 1e-3;

/// The cost H(q) whose negative gradient the exploitation motions follow
/// in the null space.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cost {
    /// Σ ((q_i − c_i) / range_i)²: distance from the joint-range centres.
    Centring,
    /// −(distance to the nearest obstacle or other robot).
    Clearance,
    /// −√det(J Jᵀ) of the task rows: Yoshikawa's manipulability.
    Manipulability,
    /// The formation's centroidal variance (mean squared distance of the
    /// members from their centroid).
    CentroidalVariance,
}

choice_setting!(Cost {
    Cost::Centring => "centring",
    Cost::Clearance => "clearance",
    Cost::Manipulability => "manipulability",
    Cost::CentroidalVariance => "centroidal_variance",
});

/// The naive baselines of the ablations, which ignore the obstacles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Baseline {
    /// No baseline: the search.
    None,
    /// The task followed from t = 0 at one constant path speed.
    ConstantSpeed,
    /// The start pose held all along (no welding).
    HoldStill,
}

choice_setting!(Baseline {
    Baseline::None => "none",
    Baseline::ConstantSpeed => "constant_speed",
    Baseline::HoldStill => "hold_still",
});

/// A scene path task is sampled this many times finer than the task
/// samples.
const PATH_PIECES_PER_SAMPLE: usize = 16;

/// Newton steps of a formation's random IK solution.
const FORMATION_IK_STEPS: usize = 20;

/// A timed joint path and what the search cost.
struct Plan {
    /// The planned robots and their joints in the samples.
    members: Vec<Member>,
    /// (t, s, q) in time order.
    samples: TimedPath,
    tree_size: usize,
    iterations: u64,
    /// Samples of the plan in collision (the baseline's; 0 otherwise).
    collisions: usize,
    planning_s: f64,
    max_task_error: f64,
    /// The largest orientation error of an orientation task, rad.
    max_orientation_error: f64,
    max_velocity_ratio: f64,
    /// The largest |τ_i| / effort limit over the plan (dynamic case).
    max_torque_ratio: Option<f64>,
    /// Motions the search refused for a torque over its limit (dynamic
    /// case).
    torque_refusals: Option<u64>,
    /// The smallest obstacle (and other robot) distance over its samples, m.
    min_clearance: f64,
    /// Dynamic case: each sample's joint velocities and the torques of the
    /// step that starts there, sent with the positions as trajectory points
    /// (the torques as the motors' feed-forward under physics).
    feed_forward: Option<FeedForward>,
}

/// Wall-clock figures of a plan (the report's `timing`, which the host
/// keeps apart from the deterministic report).
#[derive(serde::Serialize)]
struct PlanTiming {
    planning_s: f64,
}

/// What a `tcmp-mo` controller reports about its plan.
#[derive(serde::Serialize)]
struct PlanReport {
    timing: PlanTiming,
    tree_size: usize,
    iterations: u64,
    path_duration_s: f64,
    max_task_error_m: f64,
    /// With an orientation task.
    #[serde(skip_serializing_if = "Option::is_none")]
    max_orientation_error_rad: Option<f64>,
    max_velocity_ratio: f64,
    /// In the dynamic case.
    #[serde(skip_serializing_if = "Option::is_none")]
    max_torque_ratio: Option<f64>,
    /// In the dynamic case.
    #[serde(skip_serializing_if = "Option::is_none")]
    torque_refusals: Option<u64>,
    /// The plan's clearance at its own samples from what the planner saw
    /// (the obstacles, and the robots planned before it on their shared
    /// plans, the others where they start); what the run executed, against
    /// everything that moved, is the host's verification's `min_distance_m`.
    /// With anything to measure to.
    #[serde(skip_serializing_if = "Option::is_none")]
    planned_min_clearance_m: Option<f64>,
    samples: usize,
    collisions: usize,
}

/// (time, path parameter s, joint positions), in time order.
type TimedPath = Vec<(f64, f64, Vec<f64>)>;

/// Dynamic case: per sample of a plan, (time, joint velocities, torques).
type FeedForward = Vec<(f64, Vec<f64>, Vec<f64>)>;

/// One robot of the planned system: its joints are `joints` of the
/// stacked joint vector.
#[derive(Debug, Clone)]
struct Member {
    robot: RobotId,
    frame: FrameId,
    joints: std::ops::Range<usize>,
}

/// The planned system's view for the search: one robot, or a formation of
/// robots whose task is the centroid of their links (their joint vectors
/// stacked); host calls with scratch buffers.
struct Search<'a, 'h, 'w> {
    host: &'a mut Host<'h, 'w>,
    members: Vec<Member>,
    /// The members' robots, for the group queries.
    robots: Vec<RobotId>,
    limits: Vec<JointLimits>,
    /// The end of the simulation: a plan must be done by then, s.
    deadline: f64,
    task: TaskPath,
    /// With an orientation task: R_d(s).
    orientation: Option<OrientationPath>,
    /// One 6 × n_i Jacobian per member.
    jacobians: Vec<Matrix6xX<f64>>,
    /// Scratch for J̇ and torques (dynamic case, one robot).
    jacobian_rate: Matrix6xX<f64>,
    torques: Vec<f64>,
    /// Dynamic case: motions refused for a torque over its limit.
    torque_refusals: u64,
}

impl Search<'_, '_, '_> {
    /// The position of each member's link at q.
    fn member_positions(&mut self, q: &[f64]) -> Result<Vec<Vector3<f64>>, PluginError> {
        let Search { host, members, .. } = self;
        members
            .iter()
            .map(|m| {
                Ok(host
                    .frame_pose(m.robot, m.frame, &q[m.joints.clone()])?
                    .translation
                    .vector)
            })
            .collect()
    }

    /// The task position at q: the link's, or the formation's centroid.
    fn position(&mut self, q: &[f64]) -> Result<Vector3<f64>, PluginError> {
        let positions = self.member_positions(q)?;
        Ok(positions.iter().sum::<Vector3<f64>>() / positions.len() as f64)
    }

    /// The task rows of the Jacobian at q: the link's position rows (3 × n),
    /// and angular velocity below them with an orientation task (6 × n);
    /// for a formation, each member's position rows over its joints, over
    /// the member count.
    fn jacobian(&mut self, q: &[f64]) -> Result<DMatrix<f64>, PluginError> {
        let rows = if self.orientation.is_some() { 6 } else { 3 };
        let share = 1.0 / self.members.len() as f64;
        let mut j = DMatrix::zeros(rows, q.len());
        let Search {
            host,
            members,
            jacobians,
            ..
        } = self;
        for (m, scratch) in members.iter().zip(jacobians.iter_mut()) {
            host.frame_jacobian(m.robot, m.frame, &q[m.joints.clone()], scratch)?;
            for r in 0..rows {
                for (c, column) in m.joints.clone().enumerate() {
                    j[(r, column)] = scratch[(r, c)] * share;
                }
            }
        }
        Ok(j)
    }

    /// The orientation error at q and path parameter s, rad (the rotation
    /// vector taking the link's orientation to R_d(s); zero without an
    /// orientation task, which only one robot has).
    fn orientation_error(&mut self, q: &[f64], s: f64) -> Result<Vector3<f64>, PluginError> {
        let Some(wanted) = self.orientation.as_ref().map(|o| o.at(s)) else {
            return Ok(Vector3::zeros());
        };
        let m = &self.members[0];
        let now = self.host.frame_pose(m.robot, m.frame, q)?.rotation;
        Ok((wanted * now.inverse()).scaled_axis())
    }

    /// A random configuration on the task at path parameter `s`: the
    /// host's IK from a random seed for one robot (position, or pose with
    /// an orientation task); for a formation, damped Newton steps on the
    /// centroid from the random seed.
    fn random_solution(&mut self, s: f64, rng: &mut SplitMix64) -> Result<Vec<f64>, PluginError> {
        let y = self.task.position(s);
        let seed: Vec<f64> = self
            .limits
            .iter()
            .map(|l| {
                rng.range(
                    l.lower.max(-std::f64::consts::PI),
                    l.upper.min(std::f64::consts::PI),
                )
            })
            .collect();
        if self.members.len() == 1 {
            let (target, kind) = match &self.orientation {
                Some(r) => (
                    Isometry3::from_parts(Translation3::from(y), r.at(s)),
                    IkGoalKind::Pose,
                ),
                None => (Isometry3::translation(y.x, y.y, y.z), IkGoalKind::Position),
            };
            let m = &self.members[0];
            let ik = self.host.inverse_kinematics(
                m.robot,
                m.frame,
                &target,
                kind,
                &seed,
                &IkOptions {
                    restarts: 0,
                    seed: rng.next_u64(),
                },
            )?;
            return Ok(ik.q);
        }
        let mut q = DVector::from_vec(seed);
        let zero = DVector::zeros(q.len());
        for _ in 0..FORMATION_IK_STEPS {
            let error = y - self.position(q.as_slice())?;
            if error.norm() < 1e-9 {
                break;
            }
            let j = self.jacobian(q.as_slice())?;
            let rhs = DVector::from_column_slice(error.as_slice());
            let Some(dq) = task_step(&j, &rhs, &zero, 1e-4) else {
                break;
            };
            q += dq;
            for (x, l) in q.iter_mut().zip(&self.limits) {
                *x = x.clamp(l.lower, l.upper);
            }
        }
        Ok(q.as_slice().to_vec())
    }

    /// The formation's centroidal variance at q: the mean squared distance
    /// of the members' links from their centroid, m².
    fn centroidal_variance(&mut self, q: &[f64]) -> Result<f64, PluginError> {
        let positions = self.member_positions(q)?;
        let centroid = positions.iter().sum::<Vector3<f64>>() / positions.len() as f64;
        Ok(positions
            .iter()
            .map(|p| (p - centroid).norm_squared())
            .sum::<f64>()
            / positions.len() as f64)
    }

    /// The unit direction of −∇H(q) at time `t` (zero where H is flat).
    fn descent(&mut self, cost: Cost, q: &[f64], t: f64) -> Result<DVector<f64>, PluginError> {
        let gradient = match cost {
            Cost::Centring => self.centring_gradient(q),
            Cost::Clearance => self.numeric_gradient(q, |search, q| {
                let clearance = search.clearance(q, t)?;
                Ok(if clearance.is_finite() {
                    -clearance
                } else {
                    0.0
                })
            })?,
            Cost::CentroidalVariance => {
                self.numeric_gradient(q, |search, q| search.centroidal_variance(q))?
            }
            Cost::Manipulability => self.numeric_gradient(q, |search, q| {
                let j = search.jacobian(q)?;
                Ok(-(&j * j.transpose()).determinant().max(0.0).sqrt())
            })?,
        };
        let norm = gradient.norm();
        Ok(if norm > 1e-12 {
            -gradient / norm
        } else {
            DVector::zeros(q.len())
        })
    }

    /// ∇H at q by central differences (1e-5 rad).
    fn numeric_gradient(
        &mut self,
        q: &[f64],
        mut cost: impl FnMut(&mut Self, &[f64]) -> Result<f64, PluginError>,
    ) -> Result<DVector<f64>, PluginError> {
        const H: f64 = 1e-5;
        let mut x = q.to_vec();
        let mut gradient = DVector::zeros(q.len());
        for i in 0..q.len() {
            x[i] = q[i] + H;
            let up = cost(self, &x)?;
            x[i] = q[i] - H;
            let down = cost(self, &x)?;
            x[i] = q[i];
            gradient[i] = (up - down) / (2.0 * H);
        }
        Ok(gradient)
    }

    /// The gradient of H(q) = Σ ((q_i − c_i) / range_i)², the distance from
    /// the joint-range centres (finite ranges only).
    fn centring_gradient(&self, q: &[f64]) -> DVector<f64> {
        DVector::from_iterator(
            q.len(),
            q.iter().zip(&self.limits).map(|(x, l)| {
                let range = l.upper - l.lower;
                if range.is_finite() && range > 0.0 {
                    2.0 * (x - (l.upper + l.lower) / 2.0) / (range * range)
                } else {
                    0.0
                }
            }),
        )
    }

    /// The system's clearance at `q` and `time`: the smallest distance of
    /// any member to an obstacle or another robot (members included), 0 on
    /// contact with anything or itself, infinite with nothing to measure to.
    fn clearance(&mut self, q: &[f64], time: f64) -> Result<f64, PluginError> {
        Ok(self.host.group_clearance(&self.robots, q, time)?)
    }

    /// Whether `q` at `time` is free of collision and more than `margin`
    /// from every obstacle and other robot.
    fn clear(&mut self, q: &[f64], time: f64, margin: f64) -> Result<bool, PluginError> {
        Ok(self.clearance(q, time)? > margin)
    }

    /// The smallest clearance over `samples`, m (infinite with nothing to
    /// measure to).
    fn min_clearance(&mut self, samples: &TimedPath) -> Result<f64, PluginError> {
        let mut least = f64::INFINITY;
        for (t, _, q) in samples {
            least = least.min(self.clearance(q, *t)?);
        }
        Ok(least)
    }

    /// The dynamic case: integrates from (q, q̇, t) at sample `from`, with
    /// signed path speed `start.sdot`, to sample `to` (±1), at constant
    /// path acceleration s̈ so that |ṡ| is `end_speed` on arrival:
    ///
    /// q̈ = J#(ÿ_d − J̇q̇ + k_p e + k_d ė) + (I − J#J) z̃, z̃ = w̃ − d q̇,
    ///
    /// with ÿ_d = y_d''ṡ² + y_d's̈ (the time form of the slides' s-domain
    /// equation) and d = `null_damping`, by semi-implicit Euler in steps
    /// of at most `check_dt`. Every step is checked like the kinematic
    /// case's, and its torques τ = B(q)q̈ + n(q, q̇) (the host's inverse
    /// dynamics) against the effort limits. `None` when the speeds do not
    /// fit (|s̈| over `acceleration`, or a reversal without stopping) or a
    /// check fails.
    fn dynamic_motion(
        &mut self,
        settings: &TcmpMoSettings,
        (q, t): (&[f64], f64),
        start: &Motion,
        (from, to): (usize, usize),
        end_speed: f64,
        residual: &DVector<f64>,
    ) -> Result<Option<(TimedPath, Motion)>, PluginError> {
        let n_samples = settings.samples as f64;
        let (s0, s1) = (from as f64 / n_samples, to as f64 / n_samples);
        // `from == to`: coming to rest there (the path still, the joints
        // braked by the null-space damping), until every joint is slower
        // than REST_SPEED, within SETTLE_S.
        let settling = from == to;
        let sigma = if settling { 0.0 } else { (s1 - s0).signum() };
        let distance = (s1 - s0).abs();
        let u0 = start.sdot * sigma;
        let (accel, duration) = if settling {
            if start.sdot != 0.0 {
                return Ok(None);
            }
            (0.0, SETTLE_S.min(self.deadline - t))
        } else {
            if u0 < 0.0 || u0 + end_speed <= 0.0 {
                return Ok(None);
            }
            let accel = (end_speed * end_speed - u0 * u0) / (2.0 * distance);
            if accel.abs() > settings.acceleration {
                return Ok(None);
            }
            (accel, 2.0 * distance / (u0 + end_speed))
        };
        if duration <= 0.0 || t + duration > self.deadline {
            return Ok(None);
        }
        let m = ((duration / settings.check_dt).ceil() as usize).max(1);
        let h = duration / m as f64;
        let (kp, kd) = settings.task_gains;
        let n = q.len();
        let mut q = DVector::from_column_slice(q);
        let mut qd = DVector::from_column_slice(&start.qd);
        let mut out = Vec::with_capacity(m);
        let mut torque_ratio = start.torque_ratio;
        for k in 0..m {
            let elapsed = h * k as f64;
            let s = s0 + sigma * (u0 * elapsed + 0.5 * accel * elapsed * elapsed);
            let speed = u0 + accel * elapsed;
            let slope = self.task.derivative(s) * sigma;
            let wanted_velocity = slope * speed;
            let wanted_acceleration =
                self.task.second_derivative(s) * speed * speed + slope * accel;
            let error = self.task.position(s) - self.position(q.as_slice())?;
            let j = self.jacobian(q.as_slice())?;
            let m = &self.members[0];
            self.host.frame_jacobian_derivative(
                m.robot,
                m.frame,
                q.as_slice(),
                qd.as_slice(),
                &mut self.jacobian_rate,
            )?;
            let bias = DVector::from_fn(3, |r, _| {
                (0..n)
                    .map(|c| self.jacobian_rate[(r, c)] * qd[c])
                    .sum::<f64>()
            });
            let error_rate = DVector::from_column_slice(wanted_velocity.as_slice()) - &j * &qd;
            let rhs = DVector::from_column_slice(wanted_acceleration.as_slice()) - bias
                + DVector::from_column_slice(error.as_slice()) * kp
                + error_rate * kd;
            let z = residual - &qd * settings.null_damping;
            let Some(qdd) = task_step(&j, &rhs, &z, 1e-4) else {
                return Ok(None);
            };
            self.host.inverse_dynamics(
                self.members[0].robot,
                q.as_slice(),
                qd.as_slice(),
                qdd.as_slice(),
                &mut self.torques,
            )?;
            for (tau, l) in self.torques.iter().zip(&self.limits) {
                torque_ratio = torque_ratio.max(tau.abs() / l.effort);
            }
            if torque_ratio > 1.0 {
                self.torque_refusals += 1;
                return Ok(None);
            }
            qd += &qdd * h;
            q += &qd * h;
            let time = t + h * (k + 1) as f64;
            for (i, l) in self.limits.iter().enumerate() {
                if q[i] < l.lower || q[i] > l.upper || qd[i].abs() > l.velocity {
                    return Ok(None);
                }
            }
            if !self.clear(q.as_slice(), time, settings.margin)? {
                return Ok(None);
            }
            let elapsed = h * (k + 1) as f64;
            let s_next = s0 + sigma * (u0 * elapsed + 0.5 * accel * elapsed * elapsed);
            out.push((time, s_next, q.as_slice().to_vec()));
            if settling && qd.iter().all(|v| v.abs() < REST_SPEED) {
                break;
            }
        }
        if settling && qd.iter().any(|v| v.abs() >= REST_SPEED) {
            return Ok(None);
        }
        let end = self.position(q.as_slice())?;
        if (self.task.position(s1) - end).norm() > TASK_TOLERANCE {
            return Ok(None);
        }
        Ok(Some((
            out,
            Motion {
                qd: qd.as_slice().to_vec(),
                sdot: sigma * end_speed,
                torque_ratio,
            },
        )))
    }

    /// Integrates from (q, t) at sample `from` to sample `to` (±1) at path
    /// speed |ṡ| = `speed`, with null-space residual `residual`. Returns the
    /// substeps (t, s, q), the last on sample `to`, or `None` if any is
    /// invalid: with `checked`, in collision (at its own time), out of the
    /// joint limits or over a velocity limit (the naive baseline skips
    /// those checks).
    fn motion(
        &mut self,
        settings: &TcmpMoSettings,
        (q, t): (&[f64], f64),
        (from, to): (usize, usize),
        speed: f64,
        residual: &DVector<f64>,
        checked: bool,
    ) -> Result<Option<TimedPath>, PluginError> {
        let n_samples = settings.samples as f64;
        let (s0, s1) = (from as f64 / n_samples, to as f64 / n_samples);
        // Substeps: at least `substeps`, and no longer than `check_dt` each,
        // so that moving obstacles are checked finely enough.
        let m = settings
            .substeps
            .max(((s1 - s0).abs() / speed / settings.check_dt).ceil() as usize);
        let ds = (s1 - s0) / m as f64;
        let dt = ds.abs() / speed;
        if checked && t + dt * m as f64 > self.deadline {
            return Ok(None);
        }
        let mut q = DVector::from_column_slice(q);
        let mut out = Vec::with_capacity(m);
        // The fraction of the task error corrected per substep: k_p |ds|.
        let correction = (settings.kp * ds.abs()).min(1.0);
        let residual = residual * ds.abs();
        for k in 0..m {
            let s = s0 + ds * k as f64;
            let error = self.task.position(s) - self.position(q.as_slice())?;
            // Δq = J#(Δy_d + k_p |ds| e) + (I − J#J) w̃ |ds|: the
            // integration of q' = J#(±y_d' + k_p e) + (I − J#J) w̃ over one
            // substep, with the path's own chord for ±y_d' |ds|.
            let wanted = self.task.position(s + ds) - self.task.position(s) + error * correction;
            let j = self.jacobian(q.as_slice())?;
            let mut rhs = DVector::from_column_slice(wanted.as_slice());
            if let Some(chord) = self.orientation.as_ref().map(|o| o.turn(s, s + ds)) {
                // The same for orientation: R_d's own turn over the
                // substep, plus the correction of the error.
                let turn = chord + self.orientation_error(q.as_slice(), s)? * correction;
                rhs = rhs.push(turn.x).push(turn.y).push(turn.z);
            }
            let Some(dq) = task_step(&j, &rhs, &residual, 1e-4) else {
                return Ok(None);
            };
            let next = &q + dq;
            let time = t + dt * (k + 1) as f64;
            if checked {
                for (i, l) in self.limits.iter().enumerate() {
                    let v = (next[i] - q[i]) / dt;
                    if next[i] < l.lower || next[i] > l.upper || v.abs() > l.velocity {
                        return Ok(None);
                    }
                }
                if !self.clear(next.as_slice(), time, settings.margin)? {
                    return Ok(None);
                }
            }
            q = next;
            out.push((time, s + ds, q.as_slice().to_vec()));
        }
        // It must end on the task.
        let end = self.position(q.as_slice())?;
        if (self.task.position(s1) - end).norm() > TASK_TOLERANCE
            || self.orientation_error(q.as_slice(), s1)?.norm() > ORIENTATION_TOLERANCE
        {
            return Ok(None);
        }
        Ok(Some(out))
    }
}

impl Plugin for TcmpMo {
    fn manifest() -> Manifest {
        Manifest::new("tcmp-mo")
            .description("Task-constrained motion planning with moving obstacles, kinematic and dynamic cases (PLANNERS.md §1).")
            .robots(1, 64)
            .settings::<TcmpMoSettings>()
    }

    fn create(context: &CreateContext) -> Result<Self, PluginError> {
        let settings: TcmpMoSettings = context.settings()?;
        if settings.speed.0 > settings.speed.1 {
            return Err(PluginError::new(format!(
                "`speed` needs [min, max], not {:?}",
                settings.speed
            )));
        }
        if settings.dynamic && settings.orientation {
            return Err(PluginError::new(
                "the dynamic case follows position tasks only; `orientation` needs `dynamic = false`",
            ));
        }
        if settings.normal.norm() < 1e-9 {
            return Err(PluginError::new("`normal` must not be zero"));
        }
        Ok(TcmpMo {
            settings,
            rng: SplitMix64::new(context.seed),
            plan: None,
        })
    }

    fn start(&mut self, host: &mut Host<'_, '_>) -> Result<Outcome, PluginError> {
        let started = std::time::Instant::now();
        let settings = self.settings.clone();
        let robots = host.robots();
        if robots.len() > 1 && (settings.dynamic || settings.orientation) {
            return Err(PluginError::new(
                "a formation (several robots) follows a position task in the kinematic case only; set `dynamic` and `orientation` to false",
            ));
        }
        let system = System::of(host, &settings, &robots)?;
        let (task, orientation) = task_of(host, &settings, &system)?;
        let horizon = if settings.horizon > 0.0 {
            settings.horizon
        } else {
            host.duration()
        };
        let System {
            members,
            limits,
            q0,
            jacobians,
        } = system;
        let n = limits.len();
        let deadline = host.duration();
        let mut search = Search {
            host,
            members,
            robots,
            limits,
            deadline,
            task,
            orientation,
            jacobians,
            jacobian_rate: Matrix6xX::zeros(n),
            torques: vec![0.0; n],
            torque_refusals: 0,
        };
        if let Some(refused) = search.refuse_start(&settings, &q0)? {
            return Ok(refused);
        }
        if settings.baseline != Baseline::None {
            return naive_baseline(&mut search, &settings, q0, started, &mut self.plan);
        }
        let grown = match search.grow(&settings, &q0, horizon, &mut self.rng)? {
            Ok(grown) => grown,
            Err(timeout) => return Ok(timeout),
        };
        let mut samples = vec![(0.0, 0.0, q0)];
        for v in grown.tree.path_to(grown.goal).into_iter().skip(1) {
            samples.extend(grown.subpaths[v].iter().cloned());
        }
        let figures = search.figures(&samples)?;
        let feed_forward = if settings.dynamic {
            Some(search.feed_forward(&samples)?)
        } else {
            None
        };
        search.draw(&settings, &grown.tree)?;
        let duration = samples.last().map_or(0.0, |s| s.0);
        let min_clearance = search.min_clearance(&samples)?;
        if settings.share {
            for m in &search.members {
                let rows = samples.iter().map(|(t, _, q)| (*t, &q[m.joints.clone()]));
                search.host.share_plan(m.robot, rows)?;
            }
        }
        let tree_size = grown.tree.vertices().len();
        let message = format!(
            "plan of {duration:.2} s, {tree_size} vertices, {} iterations",
            grown.iterations
        );
        self.plan = Some(Plan {
            members: search.members.clone(),
            samples,
            tree_size,
            iterations: grown.iterations,
            collisions: 0,
            planning_s: started.elapsed().as_secs_f64(),
            max_task_error: figures.max_task_error,
            max_orientation_error: figures.max_orientation_error,
            max_velocity_ratio: figures.max_velocity_ratio,
            max_torque_ratio: settings
                .dynamic
                .then(|| grown.states[grown.goal].torque_ratio),
            torque_refusals: settings.dynamic.then_some(search.torque_refusals),
            min_clearance,
            feed_forward,
        });
        Ok(Outcome::new(PlanStatus::ExactSolution, message))
    }

    fn step(&mut self, host: &mut Host<'_, '_>) -> Result<(), PluginError> {
        let Some(plan) = &self.plan else {
            return Ok(());
        };
        // Where the plan is at the end of this step.
        let t = host.time() + host.dt();
        let q = position_at(&plan.samples, t, |(t, _, q)| (*t, q.as_slice()));
        let Some(feed_forward) = &plan.feed_forward else {
            for m in &plan.members {
                host.set_joint_targets(m.robot, &q[m.joints.clone()])?;
            }
            return Ok(());
        };
        // The dynamic case (one robot): its velocity there, and the
        // torques of the plan's step under way when this step starts.
        let qd = position_at(feed_forward, t, |(t, qd, _)| (*t, qd.as_slice()));
        let now = host.time();
        let under_way = feed_forward
            .partition_point(|row| row.0 <= now)
            .saturating_sub(1);
        let tau = &feed_forward[under_way].2;
        host.set_joint_trajectory_point(plan.members[0].robot, &q, &qd, tau)?;
        Ok(())
    }

    fn end(&mut self, _host: &mut Host<'_, '_>) -> Result<Report, PluginError> {
        match &self.plan {
            Some(plan) => report(&PlanReport {
                timing: PlanTiming {
                    planning_s: plan.planning_s,
                },
                tree_size: plan.tree_size,
                iterations: plan.iterations,
                path_duration_s: plan.samples.last().map_or(0.0, |s| s.0),
                max_task_error_m: plan.max_task_error,
                max_orientation_error_rad: self
                    .settings
                    .orientation
                    .then_some(plan.max_orientation_error),
                max_velocity_ratio: plan.max_velocity_ratio,
                max_torque_ratio: plan.max_torque_ratio,
                torque_refusals: plan.torque_refusals,
                planned_min_clearance_m: plan
                    .min_clearance
                    .is_finite()
                    .then_some(plan.min_clearance),
                samples: plan.samples.len(),
                collisions: plan.collisions,
            }),
            None => Ok(Report::new()),
        }
    }
}

/// The planned system: its robots' joint vectors one after another.
struct System {
    members: Vec<Member>,
    limits: Vec<JointLimits>,
    /// Where the system starts.
    q0: Vec<f64>,
    /// One 6 × n_i Jacobian buffer per member.
    jacobians: Vec<Matrix6xX<f64>>,
}

impl System {
    /// The system of `robots`, each following `settings.link`, where they
    /// stand now.
    fn of(
        host: &mut Host<'_, '_>,
        settings: &TcmpMoSettings,
        robots: &[RobotId],
    ) -> Result<Self, PluginError> {
        let (mut members, mut limits, mut q0, mut jacobians) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for &robot in robots {
            let frame = host.find_frame(robot, &settings.link)?;
            let own = host.joint_limits(robot)?;
            let mut q = vec![0.0; own.len()];
            host.joint_positions(robot, &mut q)?;
            members.push(Member {
                robot,
                frame,
                joints: limits.len()..limits.len() + own.len(),
            });
            jacobians.push(Matrix6xX::zeros(own.len()));
            limits.extend(own);
            q0.extend(q);
        }
        Ok(System {
            members,
            limits,
            q0,
            jacobians,
        })
    }
}

/// The task path (the scene path, or the circle from where the first
/// member's link starts) and, with `orientation`, the orientation task:
/// the path's rotations, or (for a circle) the link's starting
/// orientation, kept.
fn task_of(
    host: &mut Host<'_, '_>,
    settings: &TcmpMoSettings,
    system: &System,
) -> Result<(TaskPath, Option<OrientationPath>), PluginError> {
    let first = &system.members[0];
    let (robot, frame) = (first.robot, first.frame);
    let mut path_rotations = None;
    let task = if settings.path.is_empty() {
        let here = host
            .frame_pose(robot, frame, &system.q0[first.joints.clone()])?
            .translation
            .vector;
        TaskPath::circle(
            settings.center,
            settings.radius,
            settings.normal,
            here - settings.center,
        )
    } else {
        let path = host.find_object(&settings.path)?;
        // Finer than the task samples, so that a smooth path stays smooth
        // between them.
        let pieces = settings.samples * PATH_PIECES_PER_SAMPLE;
        let poses = (0..=pieces)
            .map(|i| host.path_pose(path, i as f64 / pieces as f64))
            .collect::<Result<Vec<_>, _>>()?;
        path_rotations = Some(poses.iter().map(|p| p.rotation).collect());
        TaskPath::polyline(poses.iter().map(|p| p.translation.vector).collect())
    };
    let orientation = match (settings.orientation, path_rotations) {
        (false, _) => None,
        (true, Some(rotations)) => Some(OrientationPath::through(rotations)),
        (true, None) => Some(OrientationPath::constant(
            host.frame_pose(robot, frame, &system.q0)?.rotation,
        )),
    };
    Ok((task, orientation))
}

/// A search tree that reached the end of the task.
struct Grown {
    tree: Tree,
    /// The subpath leading to each vertex (the root has none).
    subpaths: Vec<TimedPath>,
    /// Each vertex's velocities and path speed (dynamic case).
    states: Vec<Motion>,
    /// The vertex at the end of the task.
    goal: usize,
    iterations: u64,
}

/// Figures of a plan, checked on its own samples.
struct Figures {
    max_task_error: f64,
    max_orientation_error: f64,
    max_velocity_ratio: f64,
}

impl Search<'_, '_, '_> {
    /// Why the system cannot start at `q0` (off the task, turned from it,
    /// or in collision), if it cannot.
    fn refuse_start(
        &mut self,
        settings: &TcmpMoSettings,
        q0: &[f64],
    ) -> Result<Option<Outcome>, PluginError> {
        let start_error = (self.task.position(0.0) - self.position(q0)?).norm();
        if start_error > TASK_TOLERANCE {
            return Ok(Some(Outcome::new(
                PlanStatus::InvalidStart,
                format!(
                    "`{}` starts {start_error:.4} m from the task's first point",
                    settings.link
                ),
            )));
        }
        let start_turn = self.orientation_error(q0, 0.0)?.norm();
        if start_turn > ORIENTATION_TOLERANCE {
            return Ok(Some(Outcome::new(
                PlanStatus::InvalidStart,
                format!(
                    "`{}` starts {start_turn:.4} rad from the task's first orientation",
                    settings.link
                ),
            )));
        }
        if !self.clear(q0, 0.0, 0.0)? {
            return Ok(Some(Outcome::new(
                PlanStatus::InvalidStart,
                "the start is in collision",
            )));
        }
        Ok(None)
    }

    /// Grows the state-time tree from `q0` (PLANNERS.md §1, steps 1–6)
    /// until a vertex reaches the task's end, or a termination condition
    /// ends the search (then the timeout outcome).
    fn grow(
        &mut self,
        settings: &TcmpMoSettings,
        q0: &[f64],
        horizon: f64,
        rng: &mut SplitMix64,
    ) -> Result<Result<Grown, Outcome>, PluginError> {
        let n = q0.len();
        // Tree vertices: q, and in the dynamic case also `velocity_weight`·q̇
        // (so that the nearest vertex is nearest in velocity too).
        let weight = settings.velocity_weight;
        let vertex_state = |q: &[f64], qd: &[f64]| -> Vec<f64> {
            if settings.dynamic {
                q.iter()
                    .copied()
                    .chain(qd.iter().map(|v| v * weight))
                    .collect()
            } else {
                q.to_vec()
            }
        };
        let mut tree = Tree::new(vertex_state(q0, &vec![0.0; n]), 0.0, 0);
        let mut subpaths: Vec<TimedPath> = vec![Vec::new()];
        // At rest at the root.
        let mut states = vec![Motion {
            qd: vec![0.0; n],
            ..Motion::default()
        }];
        let limit = (settings.max_iterations > 0).then_some(settings.max_iterations);
        let mut stop = Termination::new(None, limit);
        let mut motions = 0u64;
        let mut goal = None;
        let mut frontier = 0;
        while goal.is_none() && !stop.next(self.host.caller()) {
            // 1–3: a random task sample, a random IK solution of it, a
            // random time.
            let j = 1 + rng.index(settings.samples);
            let q_rand = self.random_solution(j as f64 / settings.samples as f64, rng)?;
            let t_rand = rng.range(0.0, horizon);
            // The dynamic case: a random velocity too, within a fraction of
            // the limits.
            let qd_rand: Vec<f64> = if settings.dynamic {
                self.limits
                    .iter()
                    .map(|l| rng.range(-1.0, 1.0) * RANDOM_VELOCITY_SHARE * l.velocity)
                    .collect()
            } else {
                Vec::new()
            };
            let state_rand = vertex_state(&q_rand, &qd_rand);
            // 4: the nearest vertex that can reach it in time (or, with
            // probability `frontier_bias`, the vertex furthest along the
            // task: our addition, to make progress along long tasks).
            let near = if rng.unit() < settings.frontier_bias {
                frontier
            } else {
                match tree.nearest(&state_rand, t_rand, settings.time_weight, true) {
                    Some(near) => near,
                    None => continue,
                }
            };
            let (q_near, t_near, k) = {
                let v = &tree.vertices()[near];
                (v.q[..n].to_vec(), v.t, v.sample)
            };
            // 5–6: a forward and a backward motion.
            let mut directions = vec![(k + 1).min(settings.samples)];
            if settings.backward && k > 0 {
                directions.push(k - 1);
            }
            for to in directions {
                if to == k {
                    continue;
                }
                motions += 1;
                let exploit =
                    settings.exploit_every > 0 && motions.is_multiple_of(settings.exploit_every);
                let residual = if exploit {
                    self.descent(settings.cost, &q_near, t_near)? * settings.residual
                } else {
                    DVector::from_fn(n, |_, _| rng.normal() * settings.residual)
                };
                let speed = rng.range(settings.speed.0, settings.speed.1);
                let found = if settings.dynamic {
                    // The task's end is reached at rest, and the joints
                    // come to rest there.
                    let last = to == settings.samples;
                    // Going forward, never faster than it can still stop
                    // by the task's end (|s̈| within `acceleration`).
                    let stoppable = if to > k {
                        let left = (settings.samples - to) as f64 / settings.samples as f64;
                        (2.0 * settings.acceleration * left).sqrt()
                    } else {
                        f64::INFINITY
                    };
                    let end_speed = if last || rng.unit() < REST_CHANCE {
                        0.0
                    } else {
                        speed.min(stoppable)
                    };
                    let motion = self.dynamic_motion(
                        settings,
                        (&q_near, t_near),
                        &states[near],
                        (k, to),
                        end_speed,
                        &residual,
                    )?;
                    match motion {
                        Some((mut sub, state)) if last => {
                            let (t_end, _, q_end) = sub.last().cloned().expect("a substep");
                            let zero = DVector::zeros(n);
                            let rest = self.dynamic_motion(
                                settings,
                                (&q_end, t_end),
                                &state,
                                (to, to),
                                0.0,
                                &zero,
                            )?;
                            rest.map(|(settle, state)| {
                                sub.extend(settle);
                                (sub, state)
                            })
                        }
                        other => other,
                    }
                } else {
                    self.motion(settings, (&q_near, t_near), (k, to), speed, &residual, true)?
                        .map(|sub| (sub, Motion::default()))
                };
                if let Some((sub, state)) = found {
                    let (t_new, _, q_new) = sub.last().cloned().expect("at least one substep");
                    let id = tree.add(vertex_state(&q_new, &state.qd), t_new, to, near);
                    subpaths.push(sub);
                    states.push(state);
                    // The frontier: furthest along the task, and earliest
                    // there (leaving the most time for the rest).
                    let front = &tree.vertices()[frontier];
                    if to > front.sample || (to == front.sample && t_new < front.t) {
                        frontier = id;
                    }
                    // The end is a goal only if the robot may stay there
                    // to the scene's end: nothing that moves runs into it
                    // later.
                    if to == settings.samples
                        && self.clear_until_the_end(settings, &q_new, t_new)?
                    {
                        goal = Some(id);
                        break;
                    }
                }
            }
        }
        let Some(goal) = goal else {
            return Ok(Err(Outcome::new(
                PlanStatus::Timeout,
                format!(
                    "no plan after {} iterations, stopped by {} ({} vertices, up to sample {} of {}, first reached at t = {:.2} s of {:.2})",
                    stop.iterations(),
                    stop.stopped_by().as_str(),
                    tree.vertices().len(),
                    tree.vertices()[frontier].sample,
                    settings.samples,
                    tree.vertices()[frontier].t,
                    self.deadline
                ),
            )));
        };
        Ok(Ok(Grown {
            tree,
            subpaths,
            states,
            goal,
            iterations: stop.iterations(),
        }))
    }

    /// The instants after `t` to the scene's end, every `check_dt` (the
    /// last at the end).
    fn instants_to_the_end(&self, t: f64, check_dt: f64) -> impl Iterator<Item = f64> + use<> {
        let end = self.deadline;
        let steps = ((end - t) / check_dt).ceil().max(0.0) as usize;
        (1..=steps).map(move |k| (t + k as f64 * check_dt).min(end))
    }

    /// Whether `q`, held from `t` to the scene's end, keeps the margin from
    /// everything that moves (checked every `check_dt`).
    fn clear_until_the_end(
        &mut self,
        settings: &TcmpMoSettings,
        q: &[f64],
        t: f64,
    ) -> Result<bool, PluginError> {
        for at in self.instants_to_the_end(t, settings.check_dt) {
            if !self.clear(q, at, settings.margin)? {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// Dynamic case: each sample's joint velocity and the inverse-dynamics
    /// torques of the step that starts there, from the plan's own
    /// integration (semi-implicit Euler: q̇ at a sample is its position
    /// step over its time step; q̈ is the next sample's velocity change over
    /// the next time step). After the last sample the arm is at rest: its
    /// torques hold it against gravity.
    fn feed_forward(&mut self, samples: &TimedPath) -> Result<FeedForward, PluginError> {
        let n = self.limits.len();
        let mut velocities = vec![vec![0.0; n]];
        velocities.extend(samples.windows(2).map(|w| {
            let ((t0, _, a), (t1, _, b)) = (&w[0], &w[1]);
            a.iter().zip(b).map(|(x, y)| (y - x) / (t1 - t0)).collect()
        }));
        let robot = self.members[0].robot;
        let mut out = Vec::with_capacity(samples.len());
        for (i, (t, _, q)) in samples.iter().enumerate() {
            let qdd: Vec<f64> = match (samples.get(i + 1), velocities.get(i + 1)) {
                (Some((t1, _, _)), Some(next)) => next
                    .iter()
                    .zip(&velocities[i])
                    .map(|(next, now)| (next - now) / (t1 - t))
                    .collect(),
                _ => vec![0.0; n],
            };
            let mut tau = vec![0.0; n];
            self.host
                .inverse_dynamics(robot, q, &velocities[i], &qdd, &mut tau)?;
            // At rest after the last sample: no velocity.
            let qd = if i + 1 == samples.len() {
                vec![0.0; n]
            } else {
                velocities[i].clone()
            };
            out.push((*t, qd, tau));
        }
        Ok(out)
    }

    /// The plan's largest task, orientation and velocity-ratio errors.
    fn figures(&mut self, samples: &TimedPath) -> Result<Figures, PluginError> {
        let mut max_velocity_ratio: f64 = 0.0;
        for w in samples.windows(2) {
            let ((t0, _, a), (t1, _, b)) = (&w[0], &w[1]);
            for (i, l) in self.limits.iter().enumerate() {
                max_velocity_ratio =
                    max_velocity_ratio.max((b[i] - a[i]).abs() / (t1 - t0) / l.velocity);
            }
        }
        let (mut max_task_error, mut max_orientation_error): (f64, f64) = (0.0, 0.0);
        for (_, s, q) in samples {
            let error = (self.task.position(*s) - self.position(q)?).norm();
            max_task_error = max_task_error.max(error);
            max_orientation_error =
                max_orientation_error.max(self.orientation_error(q, *s)?.norm());
        }
        Ok(Figures {
            max_task_error,
            max_orientation_error,
            max_velocity_ratio,
        })
    }

    /// For the replay viewer: the task path and the tree (the link's
    /// positions at each vertex joined to its parent's).
    fn draw(&mut self, settings: &TcmpMoSettings, tree: &Tree) -> Result<(), PluginError> {
        let pieces = settings.samples * 4;
        let task_points: Vec<Vector3<f64>> = (0..=pieces)
            .map(|i| self.task.position(i as f64 / pieces as f64))
            .collect();
        let task_lines: Vec<_> = task_points.windows(2).map(|w| (w[0], w[1])).collect();
        self.host.draw_lines("task", &task_lines, [0.3, 0.8, 1.0])?;
        let n = self.limits.len();
        let mut at = Vec::with_capacity(tree.vertices().len());
        for v in tree.vertices() {
            at.push(self.position(&v.q[..n])?);
        }
        let edges: Vec<_> = tree
            .vertices()
            .iter()
            .enumerate()
            .filter_map(|(i, v)| v.parent.map(|p| (at[p], at[i])))
            .collect();
        self.host
            .draw_lines("tree", &edges, [0.9, 0.5, 0.9])
            .map_err(PluginError::from)
    }
}

/// A naive baseline of the ablations, ignoring the obstacles, its plan's
/// samples in collision (at their times) counted:
/// - constant_speed: integrate along the whole task from t = 0 at
///   `baseline_speed` with no residual and no search;
/// - hold_still: stay at the start pose to the scene's end, sampled every
///   `check_dt`.
fn naive_baseline(
    search: &mut Search<'_, '_, '_>,
    settings: &TcmpMoSettings,
    q0: Vec<f64>,
    started: std::time::Instant,
    plan: &mut Option<Plan>,
) -> Result<Outcome, PluginError> {
    let speed = if settings.baseline_speed > 0.0 {
        settings.baseline_speed
    } else {
        (settings.speed.0 + settings.speed.1) / 2.0
    };
    let n = q0.len();
    let (mut samples, mut q, mut t) = (vec![(0.0, 0.0, q0.clone())], q0, 0.0);
    let zero = DVector::zeros(n);
    if settings.baseline == Baseline::HoldStill {
        let held = search.instants_to_the_end(0.0, settings.check_dt);
        samples.extend(held.map(|ti| (ti, 0.0, q.clone())));
    } else {
        for k in 0..settings.samples {
            let Some(sub) = search.motion(settings, (&q, t), (k, k + 1), speed, &zero, false)?
            else {
                return Ok(Outcome::new(
                    PlanStatus::Infeasible,
                    format!("the task integration failed at sample {k}"),
                ));
            };
            let (t_end, _, q_end) = sub.last().cloned().expect("at least one substep");
            (t, q) = (t_end, q_end);
            samples.extend(sub);
        }
    }
    let mut collisions = 0;
    for (ti, _, qi) in &samples {
        collisions += usize::from(!search.clear(qi, *ti, 0.0)?);
    }
    let min_clearance = search.min_clearance(&samples)?;
    *plan = Some(Plan {
        members: search.members.clone(),
        samples,
        tree_size: 0,
        iterations: 0,
        collisions,
        planning_s: started.elapsed().as_secs_f64(),
        max_task_error: 0.0,
        max_orientation_error: 0.0,
        max_velocity_ratio: 0.0,
        max_torque_ratio: None,
        torque_refusals: None,
        min_clearance,
        feed_forward: None,
    });
    Ok(Outcome::new(
        PlanStatus::ExactSolution,
        format!("naive baseline: {collisions} samples in collision"),
    ))
}

export_plugin!(TcmpMo);
