//! Whole-body motion generation: a realised CoM primitive (and the part of
//! the hand task it carries) turned into joint and floating-base motion by
//! integrating
//!
//! v = J_a#(ẏ*_a + K e) + (I − J_a#J_a) ω,
//!
//! where y_a stacks both soles (the support sole held where it is, the
//! swing sole on z*_swg), the CoM on z*_CoM at constant height, the torso
//! upright on the stance heading, and the hand on its reference; v is the
//! base twist and the joint velocities; ω pulls the joints toward a
//! nominal posture in the null space. Every step checks the joint position
//! and velocity limits, collisions (obstacles and self) and equilibrium:
//! the ZMP is computed from the motion itself — the ground wrench the
//! host's inverse dynamics needs at the free base for the finite-difference
//! velocities and accelerations — and must lie in the support polygon.

use gantry_planning_kit::occupancy::Unknown;
use gantry_planning_kit::step::{damped_pseudoinverse, task_step};
use gantry_plugin_api::prelude::nalgebra;
use gantry_plugin_api::prelude::nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3xX, Matrix6xX, Translation3, UnitQuaternion, Vector2,
    Vector3,
};
use gantry_plugin_api::prelude::*;

use crate::primitives::{Gait, LEFT, Polygons, RIGHT, Realised, margin_inside};
use crate::sensing::Sensing;

/// Damping of the soles' (first-priority) pseudoinverse: as good as none.
const FEET_DAMPING: f64 = 1e-6;

/// Joints closer than this to a limit move less, rad (or m).
const LIMIT_ZONE: f64 = 0.2;

/// The robot's frames and the generator's settings.
pub struct Body {
    /// The robot.
    pub robot: RobotId,
    /// Sole frames, left and right.
    pub soles: [FrameId; 2],
    /// The task point's frame.
    pub hand: FrameId,
    /// Joint limits.
    pub limits: Vec<JointLimits>,
    /// The posture ω pulls toward.
    pub nominal: Vec<f64>,
    /// Integration step, s.
    pub dt: f64,
    /// ω's gain, 1/s.
    pub posture_gain: f64,
    /// Damping of J_a#.
    pub damping: f64,
    /// Clearance every state keeps from the obstacles, m.
    pub margin: f64,
    /// ZMP margin kept inside the support polygon by the whole body, m.
    pub zmp_margin: f64,
    /// W^(-1/2) of the weighted least-norm solution, per velocity
    /// variable: 1 for the base and the legs, `upper_scale` for the rest
    /// (arms and head), so the CoM moves with the legs, not by swinging
    /// the arms.
    pub scale: DVector<f64>,
    /// The camera and the occupancy map, when planning from what the robot
    /// sees (else the host's known obstacles only).
    pub sensing: Option<Sensing>,
    six: Matrix6xX<f64>,
    three: Matrix3xX<f64>,
}

/// A whole-body state: base pose then joints (7 + n), and the velocity
/// that brought it there (6 + n).
#[derive(Debug, Clone, PartialEq)]
pub struct BodyState {
    /// x, y, z, qx, qy, qz, qw, joints.
    pub q: Vec<f64>,
    /// Base linear and angular velocity, joint velocities.
    pub v: Vec<f64>,
}

impl BodyState {
    /// The base pose.
    pub fn base(&self) -> Isometry3<f64> {
        let q = &self.q;
        Isometry3::from_parts(
            Translation3::new(q[0], q[1], q[2]),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[6], q[3], q[4], q[5])),
        )
    }

    /// The state `dt` later at velocity `v`: the base by its twist (its
    /// rotation by the angular velocity's exponential), then the joints.
    pub fn integrate(&self, v: &DVector<f64>, dt: f64) -> BodyState {
        let n = self.q.len() - 7;
        let mut base = self.base();
        base.translation.vector += Vector3::new(v[0], v[1], v[2]) * dt;
        base.rotation =
            UnitQuaternion::from_scaled_axis(Vector3::new(v[3], v[4], v[5]) * dt) * base.rotation;
        let mut next = Vec::with_capacity(7 + n);
        next.extend_from_slice(base.translation.vector.as_slice());
        next.extend_from_slice(base.rotation.coords.as_slice());
        next.extend((0..n).map(|i| self.q[7 + i] + v[6 + i] * dt));
        BodyState {
            q: next,
            v: v.as_slice().to_vec(),
        }
    }
}

/// The hand's reference position at one instant (none: the hand is free).
pub type HandTarget = Option<Vector3<f64>>;

/// A generated motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// (time, q) every `dt`, the start excluded.
    pub samples: Vec<(f64, Vec<f64>)>,
    /// (time, CoM, ZMP) at every sample.
    pub traces: Vec<(f64, Vector3<f64>, Vector2<f64>)>,
    /// The state at the end.
    pub end: BodyState,
    /// The hand's largest distance from its reference, m.
    pub hand_error: f64,
    /// The hand's distance from its reference at the end, m.
    pub final_hand_error: f64,
    /// The smallest clearance to the obstacles, m.
    pub clearance: f64,
    /// The smallest distance of the ZMP inside the support polygon, m.
    pub zmp_margin: f64,
}

/// Why a motion was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// A joint left its range or went faster than its limit.
    Limits,
    /// A link touched an obstacle or the body itself.
    Collision,
    /// The ZMP left the support polygon (or the feet left the ground).
    Balance,
    /// The hand strayed from its reference by more than the tolerance.
    Task,
    /// The pseudoinverse did not exist.
    Singular,
}

impl Body {
    /// A generator for `robot`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        robot: RobotId,
        soles: [FrameId; 2],
        hand: FrameId,
        limits: Vec<JointLimits>,
        nominal: Vec<f64>,
        dt: f64,
        posture_gain: f64,
        damping: f64,
        margin: f64,
        zmp_margin: f64,
    ) -> Self {
        let nv = limits.len() + 6;
        Body {
            robot,
            soles,
            hand,
            limits,
            nominal,
            dt,
            posture_gain,
            damping,
            margin,
            zmp_margin,
            scale: DVector::from_element(nv, 1.0),
            sensing: None,
            six: Matrix6xX::zeros(nv),
            three: Matrix3xX::zeros(nv),
        }
    }

    /// Sets the weights: joints that move neither sole at `q` (arms, head)
    /// get `upper_scale`.
    pub fn weigh(
        &mut self,
        host: &mut Host<'_, '_>,
        q: &[f64],
        upper_scale: f64,
    ) -> Result<(), PluginError> {
        let mut leg = vec![false; self.scale.len()];
        for sole in self.soles {
            host.frame_jacobian(self.robot, sole, q, &mut self.six)?;
            for (c, flag) in leg.iter_mut().enumerate() {
                *flag |= c < 6 || self.six.column(c).norm() > 1e-9;
            }
        }
        for (c, flag) in leg.iter().enumerate() {
            self.scale[c] = if *flag { 1.0 } else { upper_scale };
        }
        Ok(())
    }

    /// How far the robot at `q` is from what it must not touch, as the
    /// planner knows it: 0 in collision with itself or a known obstacle
    /// (as placed at `seen`), else the distance to the nearest known
    /// obstacle, and with sensing no more than the map's clearance (unknown
    /// cells as `unknown` says, measured no further than `cap`; infinite
    /// with nothing to measure to).
    pub fn clearance(
        &mut self,
        host: &mut Host<'_, '_>,
        q: &[f64],
        seen: f64,
        unknown: Unknown,
        cap: f64,
    ) -> Result<f64, PluginError> {
        if host.in_collision(self.robot, q, seen)? {
            return Ok(0.0);
        }
        let known = host
            .min_distance(self.robot, q, seen)?
            .map_or(f64::INFINITY, |p| p.distance);
        Ok(match &mut self.sensing {
            Some(sensing) if known > 0.0 => {
                known.min(sensing.clearance(host, self.robot, q, unknown, cap)?)
            }
            _ => known,
        })
    }

    /// Realises `r` from `start` at simulation time `t0`: the hand follows
    /// `hand(τ)` (τ in the primitive), within `tolerance` when given;
    /// obstacles as they are at `seen` (the planner's view of the world).
    #[allow(clippy::too_many_arguments)]
    pub fn generate(
        &mut self,
        host: &mut Host<'_, '_>,
        gait: &Gait,
        r: &Realised,
        start: &BodyState,
        t0: f64,
        hand: &dyn Fn(f64) -> HandTarget,
        tolerance: Option<f64>,
        seen: f64,
    ) -> Result<Result<Motion, Refusal>, PluginError> {
        let n = self.limits.len();
        let nv = n + 6;
        let omega = gait.omega();
        let steps = (r.duration() / self.dt).round().max(1.0) as usize;
        let dt = r.duration() / steps as f64;
        let mut state = start.clone();
        let mut motion = Motion {
            samples: Vec::with_capacity(steps),
            traces: Vec::with_capacity(steps),
            end: start.clone(),
            hand_error: 0.0,
            final_hand_error: 0.0,
            clearance: f64::INFINITY,
            zmp_margin: f64::INFINITY,
        };
        // The map is measured out to twice the margin (known obstacles
        // exactly).
        let cap = 2.0 * self.margin;
        let start_clearance = self.clearance(host, &start.q, seen, Unknown::NoEntry, cap)?;
        let polygons = Polygons::new(gait, r);
        let mut scale = self.scale.clone();
        let rows_max = 21;
        let mut j = DMatrix::zeros(rows_max, nv);
        let mut rhs = DVector::zeros(rows_max);
        let mut tau = vec![0.0; nv];
        let mut posture = DVector::zeros(nv);
        // The CoM and the hand where the state is, carried from each step
        // to the next.
        let mut com = host.center_of_mass(self.robot, &state.q)?.position;
        let mut hand_now = host
            .frame_pose(self.robot, self.hand, &state.q)?
            .translation
            .vector;
        for k in 0..steps {
            let tau_next = (k + 1) as f64 * dt;
            let wanted = hand(tau_next);
            let rows = self.task_rows(
                host,
                (gait, r, omega),
                (&state, com, hand_now),
                (tau_next, dt),
                wanted,
                (&mut j, &mut rhs),
            )?;
            for i in 0..n {
                posture[6 + i] = -self.posture_gain * (state.q[7 + i] - self.nominal[i]);
            }
            // Weighted least norm: columns scaled by W^(-1/2), the residual
            // by W^(1/2), the solution back by W^(-1/2).
            // A joint near a limit weighs more (moves less), down to 5 %
            // of its weight at the limit.
            for (i, l) in self.limits.iter().enumerate() {
                let room = (state.q[7 + i] - l.lower).min(l.upper - state.q[7 + i]);
                scale[6 + i] = self.scale[6 + i] * (room / LIMIT_ZONE).clamp(0.05, 1.0);
            }
            let Some(v) = self.velocity(&j, &rhs, rows, &scale, &posture) else {
                return Ok(Err(Refusal::Singular));
            };
            // Limits.
            for (i, l) in self.limits.iter().enumerate() {
                let next = state.q[7 + i] + v[6 + i] * dt;
                if v[6 + i].abs() > l.velocity || next < l.lower || next > l.upper {
                    return Ok(Err(Refusal::Limits));
                }
            }
            // Equilibrium at the current state, from the velocities before
            // and after it.
            if k > 0 || start.v.iter().any(|x| *x != 0.0) {
                let mid: Vec<f64> = (0..nv).map(|i| (v[i] + state.v[i]) / 2.0).collect();
                let acc: Vec<f64> = (0..nv).map(|i| (v[i] - state.v[i]) / dt).collect();
                host.inverse_dynamics(self.robot, &state.q, &mid, &acc, &mut tau)?;
                let Some(zmp) = zmp_of(&tau, &state.base()) else {
                    return Ok(Err(Refusal::Balance));
                };
                // The polygons are shrunk by the gait's (planning) margin;
                // the body keeps its own, smaller one.
                let inside = margin_inside(polygons.at(r, k as f64 * dt), &zmp) + gait.zmp_margin;
                if inside < self.zmp_margin {
                    return Ok(Err(Refusal::Balance));
                }
                motion.zmp_margin = motion.zmp_margin.min(inside);
                if let Some(last) = motion.traces.last_mut() {
                    last.2 = zmp;
                }
            }
            state = state.integrate(&v, dt);
            let clearance = self.clearance(host, &state.q, seen, Unknown::NoEntry, cap)?;
            // Within the margin only while moving away from where it
            // started (a robot that stands too close can leave).
            if clearance <= 0.0 || clearance < self.margin.min(start_clearance - 1e-4) {
                return Ok(Err(Refusal::Collision));
            }
            motion.clearance = motion.clearance.min(clearance);
            hand_now = host
                .frame_pose(self.robot, self.hand, &state.q)?
                .translation
                .vector;
            if let Some(p) = wanted {
                let error = (hand_now - p).norm();
                if tolerance.is_some_and(|tol| error > tol) {
                    return Ok(Err(Refusal::Task));
                }
                motion.hand_error = motion.hand_error.max(error);
                motion.final_hand_error = error;
            }
            com = host.center_of_mass(self.robot, &state.q)?.position;
            motion
                .traces
                .push((t0 + tau_next, com, Vector2::new(com.x, com.y)));
            motion.samples.push((t0 + tau_next, state.q.clone()));
        }
        motion.end = state;
        Ok(Ok(motion))
    }

    /// The rows of the whole-body task at step end `tau_next` into `j` and
    /// `rhs` (returns how many): each sole on its reference (6 rows each,
    /// first), the CoM at constant height, the torso upright on the heading
    /// blended from stance to stance, and the hand on `wanted` if any.
    fn task_rows(
        &mut self,
        host: &mut Host<'_, '_>,
        (gait, r, omega): (&Gait, &Realised, f64),
        (state, com, hand_now): (&BodyState, Vector3<f64>, Vector3<f64>),
        (tau_next, dt): (f64, f64),
        wanted: HandTarget,
        (j, rhs): (&mut DMatrix<f64>, &mut DVector<f64>),
    ) -> Result<usize, PluginError> {
        let mut rows = 0;
        // The soles: swinging on z*_swg, else where the stance has them.
        for side in [LEFT, RIGHT] {
            let reference = match r.swing_foot(tau_next, gait.step_height) {
                Some(pose) if r.swing.is_some_and(|s| s.side == side) => pose,
                _ => {
                    let landed = r.swing.is_some_and(|s| tau_next >= s.land);
                    let stance = if landed { &r.after } else { &r.before };
                    stance.feet[side].pose(0.0)
                }
            };
            let now = host.frame_pose(self.robot, self.soles[side], &state.q)?;
            host.frame_jacobian(self.robot, self.soles[side], &state.q, &mut self.six)?;
            let dp = (reference.translation.vector - now.translation.vector) / dt;
            let dr = (reference.rotation * now.rotation.inverse()).scaled_axis() / dt;
            for i in 0..6 {
                j.row_mut(rows + i).copy_from(&self.six.row(i));
                rhs[rows + i] = if i < 3 { dp[i] } else { dr[i - 3] };
            }
            rows += 6;
        }
        // The CoM at constant height.
        let (c_ref, _) = r.com(tau_next, omega);
        host.com_jacobian(self.robot, &state.q, &mut self.three)?;
        let target = Vector3::new(c_ref.x, c_ref.y, gait.com_height);
        for i in 0..3 {
            j.row_mut(rows + i).copy_from(&self.three.row(i));
            rhs[rows + i] = (target[i] - com[i]) / dt;
        }
        rows += 3;
        // The torso upright, on the heading blended from stance to stance.
        let u = (tau_next / r.duration()).clamp(0.0, 1.0);
        let h0 = r.before.heading();
        let heading = h0 + crate::primitives::wrap(r.after.heading() - h0) * u;
        let upright = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), heading);
        let dr = (upright * state.base().rotation.inverse()).scaled_axis() / dt;
        for i in 0..3 {
            j.row_mut(rows + i).fill(0.0);
            j[(rows + i, 3 + i)] = 1.0;
            rhs[rows + i] = dr[i];
        }
        rows += 3;
        // The hand.
        if let Some(p) = wanted {
            host.frame_jacobian(self.robot, self.hand, &state.q, &mut self.six)?;
            for i in 0..3 {
                j.row_mut(rows + i).copy_from(&self.six.row(i));
                rhs[rows + i] = (p[i] - hand_now[i]) / dt;
            }
            rows += 3;
        }
        Ok(rows)
    }

    /// The velocity of the weighted least-norm, two-priority solution of
    /// the task rows: columns scaled by W^(-1/2) (`scale`), the soles
    /// exactly, then the CoM, torso and hand (damped) in the soles' null
    /// space N_f, with ω (`posture`) in what is left:
    /// v = J_f# ẏ_f + N_f [(J_r N_f)#(ẏ_r − J_r J_f# ẏ_f) + (I − (J_r N_f)#(J_r N_f)) ω];
    /// `None` when a pseudoinverse is singular.
    fn velocity(
        &self,
        j: &DMatrix<f64>,
        rhs: &DVector<f64>,
        rows: usize,
        scale: &DVector<f64>,
        posture: &DVector<f64>,
    ) -> Option<DVector<f64>> {
        let nv = j.ncols();
        let mut ja = j.rows(0, rows).into_owned();
        for (c, factor) in scale.iter().enumerate() {
            ja.column_mut(c).scale_mut(*factor);
        }
        let b = rhs.rows(0, rows).into_owned();
        let residual = posture.component_div(scale);
        let (jf, jr) = (
            ja.rows(0, 12).into_owned(),
            ja.rows(12, rows - 12).into_owned(),
        );
        let jf_pinv = damped_pseudoinverse(&jf, FEET_DAMPING)?;
        let feet = &jf_pinv * b.rows(0, 12);
        let null = DMatrix::identity(nv, nv) - &jf_pinv * &jf;
        let rest = b.rows(12, rows - 12) - &jr * &feet;
        let w = task_step(&(&jr * &null), &rest, &residual, self.damping)?;
        let mut v = feet + &null * w;
        v.component_mul_assign(scale);
        Some(v)
    }
}

/// The ZMP on the ground (z = 0) of the wrench `tau[..6]` (force, moment
/// about the base origin) the ground must supply; `None` when it does not
/// push up.
pub fn zmp_of(tau: &[f64], base: &Isometry3<f64>) -> Option<Vector2<f64>> {
    let f = Vector3::new(tau[0], tau[1], tau[2]);
    let m = Vector3::new(tau[3], tau[4], tau[5]);
    if f.z <= 1e-6 {
        return None;
    }
    let o = base.translation.vector;
    Some(Vector2::new(
        o.x - (m.y + o.z * f.x) / f.z,
        o.y + (m.x - o.z * f.y) / f.z,
    ))
}
