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
    /// Inverse dynamics τ = B(q) q̈ + n(q, q̇) at the configuration of the
    /// last `forward`, with the base at rest in a field of acceleration
    /// `gravity` (say `[0, 0, -9.81]`). Writes one torque (or force) per
    /// actuated joint into `tau`.
    pub fn inverse_dynamics(
        &mut self,
        model: &RobotModel,
        qd: &[f64],
        qdd: &[f64],
        gravity: &Vector3<f64>,
        tau: &mut [f64],
    ) -> Result<(), SizeMismatch> {
        let n = model.dof();
        check("qd", qd.len(), n)?;
        check("qdd", qdd.len(), n)?;
        check("tau", tau.len(), n)?;
        let s = &mut self.scratch;
        for (i, body) in model.bodies.iter().enumerate() {
            let p = self.frames[i].translation.vector;
            // The base accelerates upward at -gravity: gravity for free.
            let (w_p, al_p, a_p, p_p) = match body.parent {
                Some(q) => (s.a[q], s.b[q], s.c[q], self.frames[q].translation.vector),
                None => (Vector3::zeros(), Vector3::zeros(), -gravity, p),
            };
            let r = p - p_p;
            let z = self.axes[i];
            let (rate, accel) = body.dof.map_or((0.0, 0.0), |k| (qd[k], qdd[k]));
            let mut a = a_p + al_p.cross(&r) + w_p.cross(&w_p.cross(&r));
            let (w, al) = match body.motion {
                Motion::Revolute => (w_p + z * rate, al_p + z * accel + w_p.cross(&(z * rate))),
                Motion::Prismatic => {
                    a += z * accel + 2.0 * w_p.cross(&(z * rate));
                    (w_p, al_p)
                }
                Motion::Fixed => (w_p, al_p),
            };
            if body.mass == 0.0 && body.inertia == Matrix3::zeros() {
                s.force[i] = Vector3::zeros();
                s.moment[i] = Vector3::zeros();
            } else {
                let c = world_com(&self.frames[i], body) - p;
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
        }
        // Children have higher indices: by the time a body is reached going
        // backwards, its force and moment include its whole subtree.
        for (i, body) in model.bodies.iter().enumerate().rev() {
            if let Some(k) = body.dof {
                tau[k] = match body.motion {
                    Motion::Prismatic => self.axes[i].dot(&s.force[i]),
                    _ => self.axes[i].dot(&s.moment[i]),
                };
            }
            if let Some(q) = body.parent {
                let arm = self.frames[i].translation.vector - self.frames[q].translation.vector;
                let (f, m) = (s.force[i], s.moment[i]);
                s.force[q] += f;
                s.moment[q] += m + arm.cross(&f);
            }
        }
        Ok(())
    }

    /// The joint-space mass matrix B(q) at the configuration of the last
    /// `forward`, written into `out` (n×n, symmetric).
    pub fn mass_matrix(
        &mut self,
        model: &RobotModel,
        out: &mut DMatrix<f64>,
    ) -> Result<(), SizeMismatch> {
        let n = model.dof();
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
        out.fill(0.0);
        for (i, body) in model.bodies.iter().enumerate() {
            let Some(k) = body.dof else { continue };
            // The force and moment (about this joint's origin) that give the
            // subtree a unit acceleration of joint k from rest ...
            let z = self.axes[i];
            let p = self.frames[i].translation.vector;
            let offset = s.a[i] - p;
            let (force, moment) = match body.motion {
                Motion::Revolute => {
                    let force = z.cross(&offset) * s.mass[i];
                    (force, s.inertia[i] * z + offset.cross(&force))
                }
                _ => {
                    let force = z * s.mass[i];
                    (force, offset.cross(&force))
                }
            };
            // ... projected on this joint and every actuated ancestor.
            let mut b = Some(i);
            while let Some(a) = b {
                let ancestor = &model.bodies[a];
                if let Some(l) = ancestor.dof {
                    let arm = p - self.frames[a].translation.vector;
                    let value = match ancestor.motion {
                        Motion::Prismatic => self.axes[a].dot(&force),
                        _ => self.axes[a].dot(&(moment + arm.cross(&force))),
                    };
                    out[(l, k)] = value;
                    out[(k, l)] = value;
                }
                b = ancestor.parent;
            }
        }
        Ok(())
    }
}
