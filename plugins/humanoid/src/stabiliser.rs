//! Whole-body execution under physics: the plan's floating base cannot be
//! set on a robot the dynamics move, so the joints must put it there.
//! Every step the stabiliser takes the planned configuration and corrects
//! each leg by a damped least-squares step on its sole's Jacobian (leg
//! columns only), from the base where it actually is: a swinging sole's
//! leg so that the sole reaches its planned world pose (it lands where
//! the plan puts it); a leg on the ground the other way, against the
//! base's error (its sole cannot move, so the leg pushes the base back
//! toward the plan); the two blended over the first millimetres of a
//! sole's planned lift (`lift_blend`) and the last of its descent
//! (`landing_blend`) so that targets never jump. The motors then track
//! those targets with the plan's joint velocities as velocity targets (PD
//! on position and velocity, `set_joint_trajectory_point`) and a
//! feed-forward of the whole-body inverse dynamics of the plan's motion
//! (its velocities and accelerations by central differences of the
//! planned configurations):
//! the torques that move the planned posture as planned with the ground
//! carrying the robot through the soles on the ground, the base's wrench
//! shared between two soles by where the centre of mass is between them
//! (each sole's wrench mapped to the joints by its Jacobian's transpose).
//! With the static inverse dynamics instead (the plan at rest) the soles
//! rested 1.9 mm from their planned places (median over a walk of
//! `humanoid-reach-dynamic.toml`); with the motion's, 0.6–0.8 mm.

use gantry_plugin_api::prelude::nalgebra::{
    DMatrix, DVector, Isometry3, Matrix6xX, Quaternion, UnitQuaternion, Vector3, Vector6,
};
use gantry_plugin_api::prelude::*;

use crate::body::Body;

/// Damping of the least-squares step, m (keeps a stretched leg tame).
const DAMPING: f64 = 1e-3;

/// Newton steps per sole and step.
const ITERATIONS: usize = 2;

/// How strongly a leg on the ground pushes the base toward its plan: the
/// share of the base's error it adds against it.
const BASE_FEEDBACK: f64 = 1.0;

/// A planned sole this high above the ground (m) is swinging (carries no
/// load in the feed-forward).
const SWINGING: f64 = 2e-3;

/// Over how much of a sole's planned height its leg goes from pushing the
/// base to placing the sole, m.
#[derive(Debug, Clone, Copy)]
pub struct Blend {
    /// The first this many metres of the lift.
    pub lift: f64,
    /// The last this many metres of the descent.
    pub landing: f64,
}

/// The stabiliser's buffers and what it knows of the legs.
#[derive(Debug, Clone)]
pub struct Stabiliser {
    /// How each leg goes between pushing the base and placing its sole.
    blend: Blend,
    /// Per sole, the joints (by joint index) that move it.
    legs: [Vec<usize>; 2],
    jacobian: Matrix6xX<f64>,
    /// The planned configuration with the actual base.
    at: Vec<f64>,
    targets: Vec<f64>,
    velocities: Vec<f64>,
    /// The inverse dynamics and the feed-forward torques.
    bias: Vec<f64>,
    torques: Vec<f64>,
    /// Per sole, whether the plan had it on the ground at the last step.
    planted: [bool; 2],
    /// The planned configuration one step before (none at the start).
    previous: Option<Vec<f64>>,
    /// The plan's velocity and acceleration now (base in world axes).
    plan_velocity: Vec<f64>,
    plan_acceleration: Vec<f64>,
    /// How far each sole rested from its planned place (horizontally),
    /// measured as the plan lifts it, m.
    pub rest_errors: Vec<f64>,
}

/// A pose's error from `from` to `to`: translation, then rotation vector
/// (world axes).
fn pose_error(from: &Isometry3<f64>, to: &Isometry3<f64>) -> Vector6<f64> {
    let d = to.translation.vector - from.translation.vector;
    let r = (to.rotation * from.rotation.inverse()).scaled_axis();
    Vector6::new(d.x, d.y, d.z, r.x, r.y, r.z)
}

impl Stabiliser {
    /// The stabiliser for `body` standing at `q` (x, y, z, qx, qy, qz, qw,
    /// joints): each leg is the joints the sole's Jacobian depends on; a
    /// leg goes from pushing the base to placing its sole as `blend` says.
    pub fn new(
        host: &mut Host<'_, '_>,
        body: &Body,
        q: &[f64],
        blend: Blend,
    ) -> Result<Self, PluginError> {
        let n = q.len() - 7;
        let mut jacobian = Matrix6xX::zeros(n + 6);
        let mut legs = [Vec::new(), Vec::new()];
        for (side, leg) in legs.iter_mut().enumerate() {
            host.frame_jacobian(body.robot, body.soles[side], q, &mut jacobian)?;
            leg.extend((0..n).filter(|&j| jacobian.column(6 + j).norm() > 0.0));
            if leg.is_empty() {
                return Err(PluginError::new(format!(
                    "no joint moves sole {side} relative to the base: cannot stabilise the robot"
                )));
            }
        }
        Ok(Stabiliser {
            blend,
            legs,
            jacobian,
            at: q.to_vec(),
            targets: vec![0.0; n],
            velocities: vec![0.0; n],
            bias: vec![0.0; n + 6],
            torques: vec![0.0; n],
            planted: [true; 2],
            previous: None,
            plan_velocity: vec![0.0; n + 6],
            plan_acceleration: vec![0.0; n + 6],
            rest_errors: Vec::new(),
        })
    }

    /// Drives `body` toward the planned configuration `planned` (now) and
    /// `next` (one step `dt` later) from the base where it is now.
    pub fn command(
        &mut self,
        host: &mut Host<'_, '_>,
        body: &Body,
        planned: &[f64],
        next: &[f64],
        dt: f64,
    ) -> Result<(), PluginError> {
        let time = host.time();
        let base = host.object_pose(gantry_plugin_api::sdk::robot_object(body.robot), time)?;
        let t = base.translation.vector;
        let r = base.rotation.coords;
        self.at.copy_from_slice(planned);
        self.at[..7].copy_from_slice(&[t.x, t.y, t.z, r.x, r.y, r.z, r.w]);
        let wanted = [
            host.frame_pose(body.robot, body.soles[0], planned)?,
            host.frame_pose(body.robot, body.soles[1], planned)?,
        ];
        self.differentiate(planned, next, dt);
        self.feed_forward(host, body, &wanted)?;
        self.measure_rest(host, body, &wanted)?;
        for (side, leg) in self.legs.iter().enumerate() {
            let (sole, wanted) = (body.soles[side], &wanted[side]);
            // A swing sole goes to its planned pose from the actual base;
            // a sole on the ground stays, so its leg's correction would
            // only follow the base's error: the leg moves against it
            // instead, pushing the base back toward the plan.
            // Blended by the planned sole's height (the targets must not
            // jump when a sole lifts or lands).
            let descending =
                host.frame_pose(body.robot, sole, next)?.translation.z < wanted.translation.z;
            let height = if descending {
                self.blend.landing
            } else {
                self.blend.lift
            };
            let lift = (wanted.translation.z / height).clamp(0.0, 1.0);
            let gain = -BASE_FEEDBACK + lift * (1.0 + BASE_FEEDBACK);
            for _ in 0..ITERATIONS {
                let now = host.frame_pose(body.robot, sole, &self.at)?;
                let error = pose_error(&now, wanted);
                host.frame_jacobian(body.robot, sole, &self.at, &mut self.jacobian)?;
                let k = leg.len();
                let j = DMatrix::from_fn(6, k, |row, c| self.jacobian[(row, 6 + leg[c])]);
                // Δ = Jᵀ (J Jᵀ + λ² I)⁻¹ e.
                let mut system = &j * j.transpose();
                for d in 0..6 {
                    system[(d, d)] += DAMPING * DAMPING;
                }
                let Some(solved) = system.cholesky() else {
                    break;
                };
                let step: DVector<f64> =
                    j.transpose() * solved.solve(&DVector::from_column_slice(error.as_slice()));
                for (c, &joint) in leg.iter().enumerate() {
                    self.at[7 + joint] += gain * step[c];
                }
                if lift < 1.0 {
                    break;
                }
            }
        }
        for (j, limits) in body.limits.iter().enumerate() {
            self.targets[j] = self.at[7 + j].clamp(limits.lower, limits.upper);
            let speed = (next[7 + j] - planned[7 + j]) / dt;
            self.velocities[j] = speed.clamp(-limits.velocity, limits.velocity);
            self.torques[j] = self.torques[j].clamp(-limits.effort, limits.effort);
        }
        host.set_joint_trajectory_point(
            body.robot,
            &self.targets,
            &self.velocities,
            &self.torques,
        )?;
        Ok(())
    }

    /// The plan's velocity and acceleration at `planned` by central
    /// differences over the last step's planned configuration and `next`
    /// (forward, at rest, on the first step); then `planned` becomes the
    /// last step's.
    fn differentiate(&mut self, planned: &[f64], next: &[f64], dt: f64) {
        let previous = self.previous.get_or_insert_with(|| planned.to_vec());
        let n = planned.len() - 7;
        let position = |q: &[f64]| Vector3::new(q[0], q[1], q[2]);
        let rotation =
            |q: &[f64]| UnitQuaternion::from_quaternion(Quaternion::new(q[6], q[3], q[4], q[5]));
        let (p0, p1, p2) = (position(previous), position(planned), position(next));
        let (r0, r1, r2) = (rotation(previous), rotation(planned), rotation(next));
        let w01 = (r1 * r0.inverse()).scaled_axis() / dt;
        let w12 = (r2 * r1.inverse()).scaled_axis() / dt;
        let (v01, v12) = ((p1 - p0) / dt, (p2 - p1) / dt);
        for k in 0..3 {
            self.plan_velocity[k] = (v01[k] + v12[k]) / 2.0;
            self.plan_acceleration[k] = (v12[k] - v01[k]) / dt;
            self.plan_velocity[3 + k] = (w01[k] + w12[k]) / 2.0;
            self.plan_acceleration[3 + k] = (w12[k] - w01[k]) / dt;
        }
        for j in 0..n {
            let (a, b, c) = (previous[7 + j], planned[7 + j], next[7 + j]);
            self.plan_velocity[6 + j] = (c - a) / (2.0 * dt);
            self.plan_acceleration[6 + j] = (c - 2.0 * b + a) / (dt * dt);
        }
        previous.copy_from_slice(planned);
    }

    /// Where a sole the plan lifts now rested, against its planned place
    /// (into `rest_errors`).
    fn measure_rest(
        &mut self,
        host: &mut Host<'_, '_>,
        body: &Body,
        wanted: &[Isometry3<f64>; 2],
    ) -> Result<(), PluginError> {
        for (side, wanted) in wanted.iter().enumerate() {
            let planted = wanted.translation.z < SWINGING;
            if self.planted[side] && !planted {
                let q = host.floating_configuration(body.robot)?;
                let actual = host.frame_pose(body.robot, body.soles[side], &q)?;
                let off = actual.translation.vector - wanted.translation.vector;
                self.rest_errors.push(off.xy().norm());
            }
            self.planted[side] = planted;
        }
        Ok(())
    }

    /// The feed-forward torques into `self.torques`: the inverse dynamics
    /// of the planned posture on the actual base (`self.at`) at the plan's
    /// velocity and acceleration, less what the soles on the ground carry.
    fn feed_forward(
        &mut self,
        host: &mut Host<'_, '_>,
        body: &Body,
        wanted: &[Isometry3<f64>; 2],
    ) -> Result<(), PluginError> {
        let robot = body.robot;
        host.inverse_dynamics(
            robot,
            &self.at,
            &self.plan_velocity,
            &self.plan_acceleration,
            &mut self.bias,
        )?;
        // The base's force and moment (about its origin) the ground must
        // supply, and where the soles on the ground in the plan (`wanted`)
        // are from the actual base.
        let force = Vector3::new(self.bias[0], self.bias[1], self.bias[2]);
        let moment = Vector3::new(self.bias[3], self.bias[4], self.bias[5]);
        let origin = Vector3::new(self.at[0], self.at[1], self.at[2]);
        let mut on_ground = [None; 2];
        for side in 0..2 {
            if wanted[side].translation.z < SWINGING {
                let at = host.frame_pose(robot, body.soles[side], &self.at)?;
                on_ground[side] = Some(at.translation.vector);
            }
        }
        // Each sole's share of the load: by where the centre of mass is
        // along the line between them.
        let shares = match on_ground {
            [Some(a), Some(b)] => {
                let com = Vector3::from(host.center_of_mass(robot, &self.at)?.position);
                let line = b - a;
                let s = ((com - a).xy().dot(&line.xy()) / line.xy().norm_squared().max(1e-12))
                    .clamp(0.0, 1.0);
                [1.0 - s, s]
            }
            [a, b] => [a, b].map(|sole| if sole.is_some() { 1.0 } else { 0.0 }),
        };
        for (j, t) in self.torques.iter_mut().enumerate() {
            *t = self.bias[6 + j];
        }
        // Forces by share; the moment left over, about each sole, by share.
        let mut residual = moment;
        for side in 0..2 {
            if let Some(at) = on_ground[side] {
                residual -= (at - origin).cross(&(force * shares[side]));
            }
        }
        for side in 0..2 {
            if on_ground[side].is_none() {
                continue;
            }
            let share = shares[side];
            let wrench = Vector6::new(
                force.x * share,
                force.y * share,
                force.z * share,
                residual.x * share,
                residual.y * share,
                residual.z * share,
            );
            host.frame_jacobian(robot, body.soles[side], &self.at, &mut self.jacobian)?;
            for (j, t) in self.torques.iter_mut().enumerate() {
                *t -= self.jacobian.column(6 + j).dot(&wrench);
            }
        }
        Ok(())
    }
}
