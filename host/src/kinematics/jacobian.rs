//! Jacobians: of a frame, of a point fixed to a body, their time
//! derivatives, and of the centre of mass.

use nalgebra::{Matrix3xX, Matrix6xX, Vector3};

use super::{SizeMismatch, Workspace, check};
use crate::scene::RobotModel;
use crate::scene::urdf::Motion;

/// The ancestors of `body` (itself included) that carry an actuated joint:
/// (body index, joint-vector index, motion).
fn actuated_chain(
    model: &RobotModel,
    body: usize,
) -> impl Iterator<Item = (usize, usize, Motion)> + '_ {
    std::iter::successors(Some(body), |&b| model.bodies[b].parent)
        .filter_map(|b| model.bodies[b].dof.map(|k| (b, k, model.bodies[b].motion)))
}

fn check_body(model: &RobotModel, body: usize) -> Result<(), SizeMismatch> {
    if body < model.bodies.len() {
        Ok(())
    } else {
        Err(SizeMismatch {
            what: "body index",
            given: body,
            needed: model.bodies.len(),
        })
    }
}

impl Workspace {
    /// The 6×n Jacobian of body `body`'s frame (after `forward`): linear
    /// velocity of its origin, then angular velocity, world-aligned.
    pub fn frame_jacobian(
        &self,
        model: &RobotModel,
        body: usize,
        out: &mut Matrix6xX<f64>,
    ) -> Result<(), SizeMismatch> {
        check_body(model, body)?;
        self.point_jacobian(model, body, &self.frames[body].translation.vector, out)
    }

    /// The 6×n Jacobian of a point fixed to body `body`, at world position
    /// `point` (after `forward`).
    pub fn point_jacobian(
        &self,
        model: &RobotModel,
        body: usize,
        point: &Vector3<f64>,
        out: &mut Matrix6xX<f64>,
    ) -> Result<(), SizeMismatch> {
        check_body(model, body)?;
        check("jacobian columns", out.ncols(), model.dof())?;
        out.fill(0.0);
        for (b, k, motion) in actuated_chain(model, body) {
            let z = self.axes[b];
            let mut column = out.column_mut(k);
            match motion {
                Motion::Revolute => {
                    let arm = point - self.frames[b].translation.vector;
                    column.fixed_rows_mut::<3>(0).copy_from(&z.cross(&arm));
                    column.fixed_rows_mut::<3>(3).copy_from(&z);
                }
                Motion::Prismatic => column.fixed_rows_mut::<3>(0).copy_from(&z),
                Motion::Fixed => {}
            }
        }
        Ok(())
    }

    /// The time derivative J̇ of [`Workspace::point_jacobian`] (after
    /// `forward` and `forward_velocity`), so that the point's acceleration
    /// is J q̈ + J̇ q̇.
    pub fn point_jacobian_derivative(
        &self,
        model: &RobotModel,
        body: usize,
        point: &Vector3<f64>,
        out: &mut Matrix6xX<f64>,
    ) -> Result<(), SizeMismatch> {
        check_body(model, body)?;
        check("jacobian columns", out.ncols(), model.dof())?;
        out.fill(0.0);
        let origin = self.frames[body].translation.vector;
        let point_velocity = self.linear[body] + self.angular[body].cross(&(point - origin));
        for (b, k, motion) in actuated_chain(model, body) {
            let z = self.axes[b];
            let z_dot = self.angular[b].cross(&z);
            let mut column = out.column_mut(k);
            match motion {
                Motion::Revolute => {
                    let arm = point - self.frames[b].translation.vector;
                    let arm_dot = point_velocity - self.linear[b];
                    column
                        .fixed_rows_mut::<3>(0)
                        .copy_from(&(z_dot.cross(&arm) + z.cross(&arm_dot)));
                    column.fixed_rows_mut::<3>(3).copy_from(&z_dot);
                }
                Motion::Prismatic => column.fixed_rows_mut::<3>(0).copy_from(&z_dot),
                Motion::Fixed => {}
            }
        }
        Ok(())
    }

    /// The 3×n Jacobian of the centre of mass (after `forward`).
    pub fn com_jacobian(
        &self,
        model: &RobotModel,
        out: &mut Matrix3xX<f64>,
    ) -> Result<(), SizeMismatch> {
        check("jacobian columns", out.ncols(), model.dof())?;
        out.fill(0.0);
        let (total, _) = self.center_of_mass(model);
        if total <= 0.0 {
            return Ok(());
        }
        for (i, body) in model.bodies.iter().enumerate() {
            if body.mass == 0.0 {
                continue;
            }
            let weight = body.mass / total;
            let com = self.com(model, i);
            for (b, k, motion) in actuated_chain(model, i) {
                let z = self.axes[b];
                let column = match motion {
                    Motion::Revolute => z.cross(&(com - self.frames[b].translation.vector)),
                    Motion::Prismatic => z,
                    Motion::Fixed => continue,
                };
                let mut target = out.column_mut(k);
                target += column * weight;
            }
        }
        Ok(())
    }
}
