//! Rigid-body dynamics: inverse dynamics by the recursive Newton–Euler
//! algorithm and the joint-space mass matrix by the composite rigid-body
//! algorithm, both in world coordinates.

use nalgebra::{DMatrix, Matrix3, Vector3};

use super::{SizeMismatch, Workspace, check, world_com};
use crate::scene::RobotModel;
use crate::scene::urdf::Motion;

/// The inertia of a point mass at offset `d`: |d|² I − d dᵀ (per kg).
fn parallel_axis(d: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::identity() * d.norm_squared() - d * d.transpose()
}

impl Workspace {
    /// Inverse dynamics τ = B(q) v̇ + n(q, v) at the configuration of the
    /// last `forward`, in a field of acceleration `gravity` (say
    /// `[0, 0, -9.81]`). `v`, `a` and `tau` have one entry per velocity
    /// variable: for a floating base first its six (`a` holding the base
    /// origin's linear and the base's angular acceleration, `tau` the force
    /// and the moment about the base origin it needs), then one torque (or
    /// force) per actuated joint. A fixed base is at rest.
    pub fn inverse_dynamics(
        &mut self,
        model: &RobotModel,
        v: &[f64],
        a: &[f64],
        gravity: &Vector3<f64>,
        tau: &mut [f64],
    ) -> Result<(), SizeMismatch> {
        let nv = model.nv();
        check("v", v.len(), nv)?;
        check("a", a.len(), nv)?;
        check("tau", tau.len(), nv)?;
        let (base_v, qd) = v.split_at(model.base_dof());
        let (base_a, qdd) = a.split_at(model.base_dof());
        let triple = |x: &[f64], at: usize| {
            x.get(at..at + 3)
                .map_or(Vector3::zeros(), |s| Vector3::new(s[0], s[1], s[2]))
        };
        let s = &mut self.scratch;
        // The previous body's state, kept in registers for the chain case
        // (reading it back from the scratch vectors just after writing them
        // stalls on store-to-load forwarding).
        let mut previous = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        // The compact per-body data: the model's bodies also carry names
        // and geometry, which the loops do not need.
        for (i, body) in self.joints.iter().enumerate() {
            let p = self.frames[i].translation.vector;
            // The world accelerates upward at -gravity: gravity for free.
            let (w_p, al_p, a_p, p_p) = match body.parent {
                Some(q) if q + 1 == i => {
                    let (w, al, a) = previous;
                    (w, al, a, self.frames[q].translation.vector)
                }
                Some(q) => (s.a[q], s.b[q], s.c[q], self.frames[q].translation.vector),
                None => (
                    triple(base_v, 3),
                    triple(base_a, 3),
                    triple(base_a, 0) - gravity,
                    p,
                ),
            };
            let r = p - p_p;
            let z = self.axes[i];
            let (rate, accel) = body.dof.map_or((0.0, 0.0), |k| (qd[k], qdd[k]));
            // The frame origin's acceleration carried from the parent, then
            // what the joint adds (z q̈ and the Coriolis term ω × z q̇).
            let carried = a_p + al_p.cross(&r) + w_p.cross(&w_p.cross(&r));
            let (w, al, a) = match body.motion {
                Motion::Fixed => (w_p, al_p, carried),
                Motion::Revolute => {
                    let spin = z * rate;
                    (w_p + spin, al_p + z * accel + w_p.cross(&spin), carried)
                }
                Motion::Prismatic => {
                    let slide = z * rate;
                    (w_p, al_p, carried + z * accel + w_p.cross(&slide) * 2.0)
                }
                Motion::Screw { pitch } => {
                    let spin = z * rate;
                    let drive = z * accel + w_p.cross(&spin);
                    (
                        w_p + spin,
                        al_p + drive,
                        carried + (drive + w_p.cross(&spin)) * pitch,
                    )
                }
            };
            if body.inert {
                s.force[i] = Vector3::zeros();
                s.moment[i] = Vector3::zeros();
            } else {
                let c = self.frames[i].rotation * body.com;
                let a_com = a + al.cross(&c) + w.cross(&w.cross(&c));
                // Euler's equation in the body's own axes, where its inertia
                // is constant, then back to world axes.
                let rotation = self.frames[i].rotation.matrix();
                let (w_body, al_body) = (rotation.tr_mul(&w), rotation.tr_mul(&al));
                let euler = body.inertia * al_body + w_body.cross(&(body.inertia * w_body));
                let force = a_com * body.mass;
                s.force[i] = force;
                s.moment[i] = rotation * euler + c.cross(&force);
            }
            s.a[i] = w;
            s.b[i] = al;
            s.c[i] = a;
            previous = (w, al, a);
        }
        // Children have higher indices: by the time a body is reached going
        // backwards, its force and moment include its whole subtree.
        // What the previous (child) body passed to body i - 1, in registers.
        let mut passed = (Vector3::zeros(), Vector3::zeros());
        for (i, body) in self.joints.iter().enumerate().rev() {
            let (mut f, mut m) = (s.force[i], s.moment[i]);
            if i + 1 < self.joints.len() && self.joints[i + 1].parent == Some(i) {
                f += passed.0;
                m += passed.1;
            }
            if let Some(k) = body.dof {
                let (turn, slide) = super::jacobian::motion_shares(body.motion);
                let z = self.axes[i];
                tau[model.base_dof() + k] = z.dot(&m) * turn + z.dot(&f) * slide;
            }
            s.force[i] = f;
            s.moment[i] = m;
            match body.parent {
                Some(q) => {
                    let arm = self.frames[i].translation.vector - self.frames[q].translation.vector;
                    let moment = m + arm.cross(&f);
                    if q + 1 == i {
                        passed = (f, moment);
                    } else {
                        s.force[q] += f;
                        s.moment[q] += moment;
                    }
                }
                None => passed = (Vector3::zeros(), Vector3::zeros()),
            }
        }
        if model.floating_base {
            tau[..3].copy_from_slice(s.force[0].as_slice());
            tau[3..6].copy_from_slice(s.moment[0].as_slice());
        }
        Ok(())
    }

    /// The wrench body `body`'s parent exerts on it through its joint, as
    /// found by the last [`Workspace::inverse_dynamics`]: (force, moment
    /// about the body frame's origin), world axes — what a force/torque
    /// sensor in that joint measures (external contacts aside).
    pub fn joint_wrench(&self, body: usize) -> (Vector3<f64>, Vector3<f64>) {
        (self.scratch.force[body], self.scratch.moment[body])
    }

    /// The mass matrix B(q) at the configuration of the last `forward`,
    /// written into `out` (nv×nv, symmetric; velocity variables ordered as
    /// in [`Workspace::inverse_dynamics`]).
    pub fn mass_matrix(
        &mut self,
        model: &RobotModel,
        out: &mut DMatrix<f64>,
    ) -> Result<(), SizeMismatch> {
        let n = model.nv();
        check("mass matrix rows", out.nrows(), n)?;
        check("mass matrix columns", out.ncols(), n)?;
        let s = &mut self.scratch;
        // Each body's own mass, centre of mass and world-axes inertia ...
        for (i, body) in model.bodies.iter().enumerate() {
            let rotation = self.frames[i].rotation.matrix();
            s.mass[i] = body.mass;
            s.a[i] = world_com(&self.frames[i], body);
            s.inertia[i] = rotation * body.inertia * rotation.transpose();
        }
        // ... merged into composites of whole subtrees, leaves first.
        for (i, body) in model.bodies.iter().enumerate().rev() {
            let Some(q) = body.parent else { continue };
            let (m1, c1, i1) = (s.mass[q], s.a[q], s.inertia[q]);
            let (m2, c2, i2) = (s.mass[i], s.a[i], s.inertia[i]);
            let m = m1 + m2;
            let c = if m > 0.0 { (c1 * m1 + c2 * m2) / m } else { c1 };
            s.mass[q] = m;
            s.a[q] = c;
            s.inertia[q] = i1 + parallel_axis(&(c1 - c)) * m1 + i2 + parallel_axis(&(c2 - c)) * m2;
        }
        out.as_mut_slice().fill(0.0);
        let s = &self.scratch;
        let own = (0..model.bodies.len()).filter_map(|i| self.joint_twist(model, i));
        for twist in self.base_twists(model).chain(own) {
            // The force and moment (about the twist's origin) that give the
            // subtree a unit acceleration of this variable from rest ...
            let i = twist.body;
            let offset = s.a[i] - twist.origin;
            let force = twist.velocity_at(&s.a[i]) * s.mass[i];
            let moment = s.inertia[i] * twist.angular + offset.cross(&force);
            // ... projected on this variable and every one above it.
            for other in self.chain(model, i) {
                let arm = twist.origin - other.origin;
                let value = other.work(&force, &(moment + arm.cross(&force)));
                out[(other.column, twist.column)] = value;
                out[(twist.column, other.column)] = value;
            }
        }
        Ok(())
    }
}
