//! Gantry's own reduced-coordinate dynamics for a robot on a fixed or a
//! floating base: the mass matrix by CRBA and the bias forces by RNEA
//! (both checked against Pinocchio, see `kinematics`), joint motors as
//! implicit PD controllers with torque limits, semi-implicit Euler, hard
//! joint stops.
//!
//! One step, with h the time step, ν the velocity (a floating base's six
//! first: its origin's linear and its angular velocity, world axes; then
//! the joints'), B the mass matrix, b = C(q, ν) ν + g(q) the bias and the
//! motor torque τ = Kp (q* − q′) + Kd (v* − v′) taken at the end of the
//! step (q′ = q + h v′, ν′ = ν + h ν̇), so that stiff gains stay stable at
//! large steps:
//!
//! (B + h Kd + h² Kp) ν̇ = Kp (q* − q − h v) + Kd (v* − v) + τ_ff − b,
//!
//! where the motor terms sit on the joints' rows only (a floating base is
//! unactuated) and τ_ff is a planned trajectory's feed-forward torque when
//! given, else the gravity torque when compensation is asked for. A joint
//! whose torque would exceed its effort limit is saturated at the limit
//! and the system solved again without its motor terms. A floating base
//! then moves by ν′: its origin by h times the linear part, its rotation
//! by the rotation vector h ω′ (world axes).
//!
//! Contacts (a link point below the ground or inside an obstacle) push
//! back along their normal as implicit spring-dampers in the same way: a
//! contact of depth d and normal Jacobian row jₙ adds (c h + k h²) jₙᵀ jₙ
//! to the left side and jₙᵀ (k (d − h jₙ ν) − c jₙ ν) to the right; a
//! contact that would pull is dropped and the system solved again.
//! Friction is Coulomb's, with sticking as an implicit tangential
//! spring-damper about the point where the contact stuck (so a resting
//! body does not creep) and sliding as the force μ N against the sliding
//! direction: a contact whose sticking force would exceed μ N slides and
//! the system is solved again.

use nalgebra::{DMatrix, DVector, Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::kinematics::{SizeMismatch, Workspace};
use crate::scene::{MotorSettings, RobotModel};

/// A speed no robot reaches (rad/s or m/s): a step that would give one has
/// diverged.
pub const MAX_SPEED: f64 = 1e3;

/// Why a dynamics step failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StepError {
    /// An input of the wrong length.
    #[error(transparent)]
    Size(#[from] SizeMismatch),
    /// A velocity came out non-finite or over [`MAX_SPEED`] (the robot was
    /// left where it was).
    #[error(
        "the dynamics diverged (velocity variable {variable} came out non-finite or over {MAX_SPEED}); the robot stays where it was"
    )]
    Diverged {
        /// The first non-finite one, by index in the velocity vector.
        variable: usize,
    },
}

/// How a robot's joint motors follow their targets.
#[derive(Debug, Clone, PartialEq)]
pub struct Gains {
    /// Position gain per joint, N·m/rad or N/m.
    pub kp: Vec<f64>,
    /// Velocity gain per joint, N·m·s/rad or N·s/m.
    pub kd: Vec<f64>,
    /// Whether the motors add the gravity torque of the current
    /// configuration (PD with gravity compensation, as arm controllers do).
    pub gravity_compensation: bool,
}

impl Gains {
    /// Gains that make each joint a critically damped oscillator of natural
    /// frequency `hertz` about its target, for the inertia it sees at `q`
    /// (the mass matrix's diagonal, at least `min_inertia`).
    pub fn critically_damped(
        model: &RobotModel,
        q: &[f64],
        hertz: f64,
    ) -> Result<Self, SizeMismatch> {
        const MIN_INERTIA: f64 = 1e-3;
        let (n, nv, offset) = (model.dof(), model.nv(), model.base_dof());
        let mut ws = Workspace::new(model);
        let mut mass = DMatrix::zeros(nv, nv);
        ws.forward(model, &Isometry3::identity(), q)?;
        ws.mass_matrix(model, &mut mass)?;
        let omega = 2.0 * std::f64::consts::PI * hertz;
        let inertia: Vec<f64> = (0..n)
            .map(|i| mass[(offset + i, offset + i)].max(MIN_INERTIA))
            .collect();
        Ok(Gains {
            kp: inertia.iter().map(|m| m * omega * omega).collect(),
            kd: inertia.iter().map(|m| 2.0 * m * omega).collect(),
            gravity_compensation: true,
        })
    }

    /// The gains a scene's motor settings give `model` standing at
    /// `initial`: critically damped at their frequency, with the gains the
    /// scene sets per joint in place of those.
    pub fn from_settings(
        model: &RobotModel,
        initial: &[f64],
        settings: &MotorSettings,
    ) -> Result<Self, SizeMismatch> {
        let mut gains = Gains::critically_damped(model, initial, settings.frequency)?;
        gains.gravity_compensation = settings.gravity_compensation;
        for (set, gain) in settings.kp.iter().zip(&mut gains.kp) {
            *gain = set.unwrap_or(*gain);
        }
        for (set, gain) in settings.kd.iter().zip(&mut gains.kd) {
            *gain = set.unwrap_or(*gain);
        }
        Ok(gains)
    }
}

/// The state of a robot and the motor torques of its last step, borrowed
/// from wherever the caller keeps them.
#[derive(Debug)]
pub struct JointState<'a> {
    /// Joint positions, rad or m.
    pub q: &'a mut [f64],
    /// Joint velocities, rad/s or m/s.
    pub v: &'a mut [f64],
    /// Motor torques (forces) applied over the last step, N·m or N.
    pub effort: &'a mut [f64],
    /// A floating base's pose and velocity (`None` for a fixed base).
    pub base: Option<BaseState<'a>>,
}

/// The pose and velocity of a floating base.
#[derive(Debug)]
pub struct BaseState<'a> {
    /// The base frame in the world.
    pub pose: &'a mut Isometry3<f64>,
    /// Linear velocity of its origin, then angular velocity (world axes).
    pub velocity: &'a mut [f64; 6],
}

/// A point contact pushing a robot along a world direction: the normal's
/// row of the point Jacobian, the penetration depth and the spring-damper,
/// and friction along two tangents.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// nᵀ J_p: the normal velocity per unit velocity variable.
    pub normal_row: Vec<f64>,
    /// t₁ᵀ J_p and t₂ᵀ J_p for two unit tangents orthogonal to n.
    pub tangent_rows: [Vec<f64>; 2],
    /// How deep the point is, m (> 0).
    pub depth: f64,
    /// How far the point is from where it stuck, along the two tangents, m
    /// (0 for a new or a sliding contact).
    pub tangent_offset: [f64; 2],
    /// Stiffness, N/m (normal and, while sticking, tangential).
    pub stiffness: f64,
    /// Damping, N·s/m (normal and, while sticking, tangential).
    pub damping: f64,
    /// Friction coefficient μ.
    pub friction: f64,
}

impl Contact {
    /// Its spring-damper's normal force, N, for a normal speed `speed`
    /// (m/s, positive away from the surface) held over a step of `h` s.
    fn normal_force(&self, speed: f64, h: f64) -> f64 {
        self.stiffness * (self.depth - h * speed) - self.damping * speed
    }

    /// Its sticking spring-damper's force along tangent `t`, N, for a
    /// tangential speed `speed` held over a step of `h` s.
    fn sticking_force(&self, t: usize, speed: f64, h: f64) -> f64 {
        -self.stiffness * (self.tangent_offset[t] + h * speed) - self.damping * speed
    }

    /// The implicit coefficient (c h + k h²) of its spring-dampers.
    fn implicit(&self, h: f64) -> f64 {
        self.damping * h + self.stiffness * h * h
    }
}

/// The force a contact exerted over the last step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactForce {
    /// Along the normal, N (≥ 0; 0 when it let go).
    pub normal: f64,
    /// Along the two tangents, N (within μ times `normal`).
    pub tangent: [f64; 2],
    /// Whether it slid (the tangential force at μ times the normal one).
    pub sliding: bool,
}

/// Σ a_i b_i.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Adds a constraint row's force `force` · rowᵀ to the right side and its
/// implicit term `implicit` · row rowᵀ to the matrix, visiting only the
/// row's nonzero entries (listed into `nonzero`: a contact row is zero
/// outside the chain from the base to its link).
fn add_row(
    mass: &mut DMatrix<f64>,
    rhs: &mut DVector<f64>,
    row: &[f64],
    force: f64,
    implicit: f64,
    nonzero: &mut Vec<usize>,
) {
    nonzero.clear();
    nonzero.extend((0..row.len()).filter(|&i| row[i] != 0.0));
    for &r in nonzero.iter() {
        rhs[r] += row[r] * force;
        let scaled = implicit * row[r];
        for &c in nonzero.iter() {
            mass[(r, c)] += scaled * row[c];
        }
    }
}

/// What the motors aim at in one step.
#[derive(Debug, Clone, Copy)]
pub struct Targets<'a> {
    /// Target positions (ignored under velocity control).
    pub q: &'a [f64],
    /// Target velocities.
    pub v: &'a [f64],
    /// Velocity control: the position gains are left out (τ = Kd (v* − v)).
    pub velocity_only: bool,
    /// Feed-forward torques of a planned trajectory, in place of gravity
    /// compensation.
    pub feed_forward: Option<&'a [f64]>,
}

/// Buffers for stepping one robot, made once: a step allocates nothing.
#[derive(Debug, Clone)]
pub struct Articulated {
    workspace: Workspace,
    /// B(q) of this step, and the system matrix each pass builds from it.
    mass: DMatrix<f64>,
    system: DMatrix<f64>,
    /// The whole velocity ν (base, then joints).
    velocity: Vec<f64>,
    bias: Vec<f64>,
    gravity_torque: Vec<f64>,
    acceleration: DVector<f64>,
    zeros: Vec<f64>,
    saturated: Vec<bool>,
    /// Per contact: still pushing (not dropped for pulling).
    pushing: Vec<bool>,
    /// Per contact: its force over the last step.
    forces: Vec<ContactForce>,
    /// Per sliding contact: the unit direction (along its tangents) of its
    /// friction force.
    slide_directions: Vec<[f64; 2]>,
    nonzero: Vec<usize>,
    /// The base and positions `workspace` holds the kinematics of, if any:
    /// a step ends with the kinematics of its new positions, which the next
    /// step (and a contact search before it) then reuses.
    kinematics_of: Option<(Isometry3<f64>, Vec<f64>)>,
}

/// The largest number of passes of one step (each saturates a joint, drops
/// a contact or lets one slide, or ends the step).
fn max_passes(joints: usize, contacts: usize) -> usize {
    1 + joints + 2 * contacts
}

impl Articulated {
    /// Buffers for `model`.
    pub fn new(model: &RobotModel) -> Self {
        let (n, nv) = (model.dof(), model.nv());
        Articulated {
            workspace: Workspace::new(model),
            mass: DMatrix::zeros(nv, nv),
            system: DMatrix::zeros(nv, nv),
            velocity: vec![0.0; nv],
            bias: vec![0.0; nv],
            gravity_torque: vec![0.0; nv],
            acceleration: DVector::zeros(nv),
            zeros: vec![0.0; nv],
            saturated: vec![false; n],
            pushing: Vec::new(),
            forces: Vec::new(),
            slide_directions: Vec::new(),
            nonzero: Vec::with_capacity(nv),
            kinematics_of: None,
        }
    }

    /// Advances `state` by `h` seconds under gravity `gravity` with the
    /// motors driving toward `targets` and `contacts` pushing; positions
    /// stop at the joint limits (the velocity into a limit is removed). A
    /// fixed-base robot stands on `base`; a floating base moves from
    /// `state.base`. Afterwards [`Articulated::workspace`] holds the
    /// forward kinematics of the new positions and
    /// [`Articulated::contact_forces`] what each contact exerted.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        model: &RobotModel,
        base: &Isometry3<f64>,
        gravity: &Vector3<f64>,
        gains: &Gains,
        targets: Targets<'_>,
        contacts: &[Contact],
        h: f64,
        mut state: JointState<'_>,
    ) -> Result<(), StepError> {
        let (n, nv, offset) = (model.dof(), model.nv(), model.base_dof());
        for (what, len) in [
            ("state velocities", state.v.len()),
            ("state efforts", state.effort.len()),
            ("target positions", targets.q.len()),
            ("target velocities", targets.v.len()),
            ("position gains", gains.kp.len()),
            ("velocity gains", gains.kd.len()),
        ] {
            if len != n {
                return Err(StepError::from(SizeMismatch {
                    what,
                    given: len,
                    needed: n,
                }));
            }
        }
        if model.floating_base != state.base.is_some() {
            return Err(StepError::from(SizeMismatch {
                what: "floating-base states",
                given: usize::from(state.base.is_some()),
                needed: usize::from(model.floating_base),
            }));
        }
        for (what, len) in contacts.iter().flat_map(|c| {
            [
                ("contact normal row", c.normal_row.len()),
                ("contact tangent row", c.tangent_rows[0].len()),
                ("contact tangent row", c.tangent_rows[1].len()),
            ]
        }) {
            if len != nv {
                return Err(StepError::from(SizeMismatch {
                    what,
                    given: len,
                    needed: nv,
                }));
            }
        }
        if let Some(tau) = targets.feed_forward
            && tau.len() != n
        {
            return Err(StepError::from(SizeMismatch {
                what: "feed-forward torques",
                given: tau.len(),
                needed: n,
            }));
        }
        let pose = state.base.as_ref().map_or(*base, |b| *b.pose);
        self.forward(model, &pose, state.q)?;
        if let Some(b) = &state.base {
            self.velocity[..6].copy_from_slice(&b.velocity[..]);
        }
        self.velocity[offset..].copy_from_slice(state.v);
        let ws = &mut self.workspace;
        let kp = |i: usize| {
            if targets.velocity_only {
                0.0
            } else {
                gains.kp[i]
            }
        };
        ws.inverse_dynamics(model, &self.velocity, &self.zeros, gravity, &mut self.bias)?;
        // The plan's torques, else the gravity torque when compensating.
        let feed_forward = |i: usize, gravity_torque: &[f64]| match targets.feed_forward {
            Some(tau) => tau[i],
            None if gains.gravity_compensation => gravity_torque[offset + i],
            None => 0.0,
        };
        if gains.gravity_compensation && targets.feed_forward.is_none() {
            ws.inverse_dynamics(
                model,
                &self.zeros,
                &self.zeros,
                gravity,
                &mut self.gravity_torque,
            )?;
        }
        ws.mass_matrix(model, &mut self.mass)?;
        self.saturated.fill(false);
        self.pushing.clear();
        self.pushing.resize(contacts.len(), true);
        self.forces.clear();
        self.forces.resize(contacts.len(), ContactForce::default());
        self.slide_directions.resize(contacts.len(), [0.0; 2]);
        let v = &self.velocity;
        for _ in 0..max_passes(n, contacts.len()) {
            self.system.copy_from(&self.mass);
            for r in 0..nv {
                self.acceleration[r] = -self.bias[r];
            }
            for i in 0..n {
                let row = offset + i;
                if self.saturated[i] {
                    self.acceleration[row] += state.effort[i];
                } else {
                    self.system[(row, row)] += h * gains.kd[i] + h * h * kp(i);
                    self.acceleration[row] += kp(i) * (targets.q[i] - state.q[i] - h * state.v[i])
                        + gains.kd[i] * (targets.v[i] - state.v[i])
                        + feed_forward(i, &self.gravity_torque);
                }
            }
            for (c, contact) in contacts.iter().enumerate() {
                if !self.pushing[c] {
                    continue;
                }
                let j = &contact.normal_row;
                let force = contact.normal_force(dot(j, v), h);
                let (system, rhs, nonzero) =
                    (&mut self.system, &mut self.acceleration, &mut self.nonzero);
                add_row(system, rhs, j, force, contact.implicit(h), nonzero);
                let sliding = &self.forces[c];
                for (t, row) in contact.tangent_rows.iter().enumerate() {
                    let speed = dot(row, v);
                    if sliding.sliding {
                        // μ N against the sliding direction, N as the last
                        // pass found it.
                        add_row(system, rhs, row, sliding.tangent[t], 0.0, nonzero);
                    } else {
                        // Stuck: a spring about where it stuck, and a damper.
                        let force = contact.sticking_force(t, speed, h);
                        add_row(system, rhs, row, force, contact.implicit(h), nonzero);
                    }
                }
            }
            let system = std::mem::replace(&mut self.system, DMatrix::zeros(0, 0));
            let Some(cholesky) = system.cholesky() else {
                // Not positive definite (a massless chain): no motion.
                self.acceleration.fill(0.0);
                self.system = DMatrix::zeros(nv, nv);
                break;
            };
            cholesky.solve_mut(&mut self.acceleration);
            self.system = cholesky.unpack();
            // The motor torques this acceleration implies; saturate those
            // over their limit and solve again.
            let mut changed = false;
            for i in 0..n {
                if self.saturated[i] {
                    continue;
                }
                let v_next = state.v[i] + h * self.acceleration[offset + i];
                let q_next = state.q[i] + h * v_next;
                let torque = kp(i) * (targets.q[i] - q_next)
                    + gains.kd[i] * (targets.v[i] - v_next)
                    + feed_forward(i, &self.gravity_torque);
                let limit = model.joints[i].limits.effort;
                if torque.abs() > limit {
                    self.saturated[i] = true;
                    state.effort[i] = limit.copysign(torque);
                    changed = true;
                } else {
                    state.effort[i] = torque;
                }
            }
            // A contact whose sticking force exceeds μ N slides; only when
            // none newly slides (a sticking guess moves the body quite
            // unlike a sliding one), a contact whose spring-damper would
            // pull lets go.
            let speed_after = |row: &[f64]| -> f64 {
                (0..nv)
                    .map(|r| row[r] * (v[r] + h * self.acceleration[r]))
                    .sum()
            };
            let normal_after =
                |contact: &Contact| contact.normal_force(speed_after(&contact.normal_row), h);
            let mut slid = false;
            for (c, contact) in contacts.iter().enumerate() {
                let force = &mut self.forces[c];
                if !self.pushing[c] || force.sliding {
                    continue;
                }
                // A sticking guess may lift a contact that sliding keeps
                // down: judged with N ≥ 0, it slides.
                let normal = normal_after(contact).max(0.0);
                let tangent = [0, 1]
                    .map(|t| contact.sticking_force(t, speed_after(&contact.tangent_rows[t]), h));
                let magnitude = tangent[0].hypot(tangent[1]);
                let cap = contact.friction * normal;
                if magnitude > cap {
                    // Slides against its sliding direction (or the way the
                    // sticking force pushed back, from rest), at μ N.
                    let slip = contact.tangent_rows.each_ref().map(|row| dot(row, v));
                    let slip_speed = slip[0].hypot(slip[1]);
                    let direction = if slip_speed > 1e-12 {
                        slip.map(|s| -s / slip_speed)
                    } else {
                        tangent.map(|f| f / magnitude)
                    };
                    *force = ContactForce {
                        normal,
                        tangent: direction.map(|x| x * cap),
                        sliding: true,
                    };
                    self.slide_directions[c] = direction;
                    slid = true;
                } else {
                    *force = ContactForce {
                        normal,
                        tangent,
                        sliding: false,
                    };
                }
            }
            changed |= slid;
            for (c, contact) in contacts.iter().enumerate() {
                if slid || !self.pushing[c] {
                    continue;
                }
                let normal = normal_after(contact);
                let force = &mut self.forces[c];
                if normal < 0.0 {
                    self.pushing[c] = false;
                    *force = ContactForce::default();
                    changed = true;
                } else if force.sliding {
                    // μ N along the same direction, N as this pass found it.
                    changed |= (normal - force.normal).abs() > 1e-6 * normal.max(1e-6);
                    let cap = contact.friction * normal;
                    force.tangent = self.slide_directions[c].map(|x| x * cap);
                    force.normal = normal;
                }
            }
            if !changed {
                break;
            }
        }
        // A step that diverged (non-finite accelerations, or speeds no
        // robot reaches) moves nothing.
        if let Some(variable) = (0..nv).find(|&r| {
            let speed = v[r] + h * self.acceleration[r];
            !speed.is_finite() || speed.abs() > MAX_SPEED
        }) {
            return Err(StepError::Diverged { variable });
        }
        for i in 0..n {
            let limits = &model.joints[i].limits;
            let mut v = state.v[i] + h * self.acceleration[offset + i];
            let mut q = state.q[i] + h * v;
            if q < limits.lower || q > limits.upper {
                q = q.clamp(limits.lower, limits.upper);
                v = 0.0;
            }
            state.q[i] = q;
            state.v[i] = v;
        }
        if let Some(b) = &mut state.base {
            for (r, v) in b.velocity.iter_mut().enumerate() {
                *v += h * self.acceleration[r];
            }
            let [vx, vy, vz, wx, wy, wz] = *b.velocity;
            let turn = UnitQuaternion::from_scaled_axis(Vector3::new(wx, wy, wz) * h);
            let origin = b.pose.translation.vector + Vector3::new(vx, vy, vz) * h;
            *b.pose = Isometry3::from_parts(
                Translation3::from(origin),
                UnitQuaternion::new_normalize((turn * b.pose.rotation).into_inner()),
            );
        }
        let base = state.base.as_ref().map_or(*base, |b| *b.pose);
        Ok(self.forward(model, &base, state.q)?)
    }

    /// What each contact of the last step exerted, in the order given.
    pub fn contact_forces(&self) -> &[ContactForce] {
        &self.forces
    }

    /// Forward kinematics at `q` into [`Articulated::workspace`], unless it
    /// already holds them (a step does it itself; this is for looking at
    /// the robot before one).
    pub fn forward(
        &mut self,
        model: &RobotModel,
        base: &Isometry3<f64>,
        q: &[f64],
    ) -> Result<(), SizeMismatch> {
        if let Some((at_base, at_q)) = &self.kinematics_of
            && at_base == base
            && at_q.as_slice() == q
        {
            return Ok(());
        }
        let result = self.workspace.forward(model, base, q);
        match (&result, &mut self.kinematics_of) {
            (Ok(()), Some((at_base, at_q))) if at_q.len() == q.len() => {
                *at_base = *base;
                at_q.copy_from_slice(q);
            }
            (Ok(()), slot) => *slot = Some((*base, q.to_vec())),
            (Err(_), slot) => *slot = None,
        }
        result
    }

    /// The forward kinematics of the positions after the last step.
    pub fn workspace(&self) -> &Workspace {
        &self.workspace
    }
}
