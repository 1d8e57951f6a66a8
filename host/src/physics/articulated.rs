//! Gantry's own reduced-coordinate dynamics for a fixed-base robot: the
//! mass matrix by CRBA and the bias forces by RNEA (both checked against
//! Pinocchio, see `kinematics`), joint motors as implicit PD controllers
//! with torque limits, semi-implicit Euler, hard joint stops.
//!
//! One step, with h the time step, B the mass matrix, b = C(q, v) v + g(q)
//! the bias and the motor torque τ = Kp (q* − q′) + Kd (v* − v′) taken at
//! the end of the step (q′ = q + h v′, v′ = v + h q̈), so that stiff gains
//! stay stable at large steps:
//!
//! (B + h Kd + h² Kp) q̈ = Kp (q* − q − h v) + Kd (v* − v) + τ_ff − b,
//!
//! where τ_ff is a planned trajectory's feed-forward torque when given,
//! else the gravity torque when compensation is asked for. A joint whose
//! torque would exceed its effort limit is saturated at the limit and the
//! system solved again without its motor terms.
//!
//! Contacts (a link point below the ground) push back along their normal
//! as implicit spring-dampers in the same way: a contact of depth d and
//! normal Jacobian row jₙ adds (c h + k h²) jₙᵀ jₙ to the left side and
//! jₙᵀ (k (d − h jₙ v) − c jₙ v) to the right; a contact that would pull
//! is dropped and the system solved again. Friction acts along two
//! tangents as implicit dampers whose coefficient is capped so that the
//! force stays within μ k d (regularised Coulomb friction).

use nalgebra::{DMatrix, DVector, Isometry3, Vector3};

use crate::kinematics::{SizeMismatch, Workspace};
use crate::scene::{MotorSettings, RobotModel};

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
        let n = model.dof();
        let mut ws = Workspace::new(model);
        let mut mass = DMatrix::zeros(n, n);
        ws.forward(model, &Isometry3::identity(), q)?;
        ws.mass_matrix(model, &mut mass)?;
        let omega = 2.0 * std::f64::consts::PI * hertz;
        let inertia: Vec<f64> = (0..n).map(|i| mass[(i, i)].max(MIN_INERTIA)).collect();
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

/// The joint-space state of a robot and the motor torques of its last
/// step, borrowed from wherever the caller keeps them.
#[derive(Debug)]
pub struct JointState<'a> {
    /// Positions, rad or m.
    pub q: &'a mut [f64],
    /// Velocities, rad/s or m/s.
    pub v: &'a mut [f64],
    /// Motor torques (forces) applied over the last step, N·m or N.
    pub effort: &'a mut [f64],
}

/// A point contact pushing a robot along a world direction: the normal's
/// row of the point Jacobian, the penetration depth and the spring-damper,
/// and friction along two tangents.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// nᵀ J_p: the normal velocity per unit joint velocity (one per joint).
    pub normal_row: Vec<f64>,
    /// t₁ᵀ J_p and t₂ᵀ J_p for two unit tangents orthogonal to n.
    pub tangent_rows: [Vec<f64>; 2],
    /// How deep the point is, m (> 0).
    pub depth: f64,
    /// Stiffness, N/m.
    pub stiffness: f64,
    /// Damping, N·s/m (also the friction damper's largest coefficient).
    pub damping: f64,
    /// Friction coefficient μ.
    pub friction: f64,
}

/// Σ a_i b_i.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Adds a constraint row's force `force` · rowᵀ to the right side and its
/// implicit term `implicit` · row rowᵀ to the matrix.
fn add_row(
    mass: &mut DMatrix<f64>,
    rhs: &mut DVector<f64>,
    row: &[f64],
    force: f64,
    implicit: f64,
) {
    let n = row.len();
    for r in 0..n {
        rhs[r] += row[r] * force;
        for c in 0..n {
            mass[(r, c)] += implicit * row[r] * row[c];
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
    mass: DMatrix<f64>,
    bias: Vec<f64>,
    gravity_torque: Vec<f64>,
    acceleration: DVector<f64>,
    zeros: Vec<f64>,
    saturated: Vec<bool>,
    /// Per contact: still pushing (not dropped for pulling).
    pushing: Vec<bool>,
    /// The base and positions `workspace` holds the kinematics of, if any:
    /// a step ends with the kinematics of its new positions, which the next
    /// step (and a contact search before it) then reuses.
    kinematics_of: Option<(Isometry3<f64>, Vec<f64>)>,
}

impl Articulated {
    /// Buffers for `model` (a fixed-base robot).
    pub fn new(model: &RobotModel) -> Self {
        let n = model.dof();
        Articulated {
            workspace: Workspace::new(model),
            mass: DMatrix::zeros(n, n),
            bias: vec![0.0; n],
            gravity_torque: vec![0.0; n],
            acceleration: DVector::zeros(n),
            zeros: vec![0.0; n],
            saturated: vec![false; n],
            pushing: Vec::new(),
            kinematics_of: None,
        }
    }

    /// Advances `state` by `h` seconds under gravity `gravity` with the
    /// motors driving toward `targets` and `contacts` pushing; positions
    /// stop at the joint limits (the velocity into a limit is removed).
    /// Afterwards [`Articulated::workspace`] holds the forward kinematics
    /// of the new positions.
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
        state: JointState<'_>,
    ) -> Result<(), SizeMismatch> {
        let n = model.dof();
        for (what, len) in [
            ("state velocities", state.v.len()),
            ("state efforts", state.effort.len()),
            ("target positions", targets.q.len()),
            ("target velocities", targets.v.len()),
            ("position gains", gains.kp.len()),
            ("velocity gains", gains.kd.len()),
        ] {
            if len != n {
                return Err(SizeMismatch {
                    what,
                    given: len,
                    needed: n,
                });
            }
        }
        self.forward(model, base, state.q)?;
        let ws = &mut self.workspace;
        let kp = |i: usize| {
            if targets.velocity_only {
                0.0
            } else {
                gains.kp[i]
            }
        };
        ws.inverse_dynamics(model, state.v, &self.zeros, gravity, &mut self.bias)?;
        if let Some(tau) = targets.feed_forward
            && tau.len() != n
        {
            return Err(SizeMismatch {
                what: "feed-forward torques",
                given: tau.len(),
                needed: n,
            });
        }
        // The plan's torques, else the gravity torque when compensating.
        let feed_forward = |i: usize, gravity_torque: &[f64]| match targets.feed_forward {
            Some(tau) => tau[i],
            None if gains.gravity_compensation => gravity_torque[i],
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
        self.saturated.fill(false);
        self.pushing.clear();
        self.pushing.resize(contacts.len(), true);
        // At most one re-solve per joint or contact: each pass saturates a
        // joint or drops a contact, or ends.
        for _ in 0..=n + contacts.len() {
            ws.mass_matrix(model, &mut self.mass)?;
            for i in 0..n {
                let feed_forward = feed_forward(i, &self.gravity_torque);
                let rhs = if self.saturated[i] {
                    state.effort[i] - self.bias[i]
                } else {
                    self.mass[(i, i)] += h * gains.kd[i] + h * h * kp(i);
                    kp(i) * (targets.q[i] - state.q[i] - h * state.v[i])
                        + gains.kd[i] * (targets.v[i] - state.v[i])
                        + feed_forward
                        - self.bias[i]
                };
                self.acceleration[i] = rhs;
            }
            for (contact, _) in contacts.iter().zip(&self.pushing).filter(|(_, p)| **p) {
                let j = &contact.normal_row;
                let (k, c) = (contact.stiffness, contact.damping);
                let normal_speed = dot(j, state.v);
                let force = k * (contact.depth - h * normal_speed) - c * normal_speed;
                add_row(
                    &mut self.mass,
                    &mut self.acceleration,
                    j,
                    force,
                    c * h + k * h * h,
                );
                // Friction: an implicit tangential damper whose coefficient
                // is capped so that its force stays within μ k d (Coulomb,
                // regularised: sticking below the cap, sliding at it).
                let limit = contact.friction * k * contact.depth;
                for t in &contact.tangent_rows {
                    let speed = dot(t, state.v);
                    let damping = c.min(limit / speed.abs().max(1e-9));
                    add_row(
                        &mut self.mass,
                        &mut self.acceleration,
                        t,
                        -damping * speed,
                        damping * h,
                    );
                }
            }
            let mass = std::mem::replace(&mut self.mass, DMatrix::zeros(0, 0));
            let Some(cholesky) = mass.cholesky() else {
                // Not positive definite (a massless chain): no motion.
                self.acceleration.fill(0.0);
                self.mass = DMatrix::zeros(n, n);
                break;
            };
            cholesky.solve_mut(&mut self.acceleration);
            self.mass = cholesky.unpack();
            // The motor torques this acceleration implies; saturate those
            // over their limit and solve again.
            let mut changed = false;
            for i in 0..n {
                if self.saturated[i] {
                    continue;
                }
                let v_next = state.v[i] + h * self.acceleration[i];
                let q_next = state.q[i] + h * v_next;
                let feed_forward = feed_forward(i, &self.gravity_torque);
                let torque = kp(i) * (targets.q[i] - q_next)
                    + gains.kd[i] * (targets.v[i] - v_next)
                    + feed_forward;
                let limit = model.joints[i].limits.effort;
                if torque.abs() > limit {
                    self.saturated[i] = true;
                    state.effort[i] = limit.copysign(torque);
                    changed = true;
                } else {
                    state.effort[i] = torque;
                }
            }
            // A contact whose spring-damper would pull lets go.
            for (contact, pushing) in contacts.iter().zip(self.pushing.iter_mut()) {
                if !*pushing {
                    continue;
                }
                let j = &contact.normal_row;
                let speed: f64 = (0..n)
                    .map(|r| j[r] * (state.v[r] + h * self.acceleration[r]))
                    .sum();
                let force =
                    contact.stiffness * (contact.depth - h * speed) - contact.damping * speed;
                if force < 0.0 {
                    *pushing = false;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        for i in 0..n {
            let limits = &model.joints[i].limits;
            let mut v = state.v[i] + h * self.acceleration[i];
            let mut q = state.q[i] + h * v;
            if q < limits.lower || q > limits.upper {
                q = q.clamp(limits.lower, limits.upper);
                v = 0.0;
            }
            state.q[i] = q;
            state.v[i] = v;
        }
        self.forward(model, base, state.q)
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
