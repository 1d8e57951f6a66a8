//! Jacobians: of a frame, of a point fixed to a body, their time
//! derivatives, and of the centre of mass.

use nalgebra::{Matrix3xX, Matrix6xX, Vector3};

use super::{SizeMismatch, Workspace, check};
use crate::scene::RobotModel;
use crate::scene::urdf::Motion;

/// The motion one velocity variable gives at unit rate, in world
/// coordinates: angular velocity `angular`, and linear velocity `linear` at
/// the point `origin` (a point of its axis).
#[derive(Debug, Clone, Copy)]
pub(super) struct UnitTwist {
    /// Its column in velocity vectors and Jacobians.
    pub column: usize,
    pub angular: Vector3<f64>,
    pub linear: Vector3<f64>,
    pub origin: Vector3<f64>,
    /// The body whose joint it is (the root for the floating base's six).
    pub body: usize,
    /// True when the axis turns with its body (joints), false when it is
    /// fixed in the world (the floating base's).
    pub moving_axis: bool,
}

impl UnitTwist {
    /// Linear velocity of the world point `x` it gives.
    #[inline]
    pub fn velocity_at(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.linear + self.angular.cross(&(x - self.origin))
    }

    /// The generalised force of a wrench (force, moment about `origin`).
    #[inline]
    pub fn work(&self, force: &Vector3<f64>, moment: &Vector3<f64>) -> f64 {
        self.linear.dot(force) + self.angular.dot(moment)
    }
}

/// Shares of rotation and translation per unit rate of a joint's motion
/// along its axis (rotation rad, translation m).
#[inline]
pub(super) fn motion_shares(motion: Motion) -> (f64, f64) {
    match motion {
        Motion::Fixed => (0.0, 0.0),
        Motion::Revolute => (1.0, 0.0),
        Motion::Prismatic => (0.0, 1.0),
        Motion::Screw { pitch } => (1.0, pitch),
    }
}

impl Workspace {
    /// The unit twist of the joint of body `b` (after `forward`), if it is
    /// actuated.
    #[inline]
    pub(super) fn joint_twist(&self, model: &RobotModel, b: usize) -> Option<UnitTwist> {
        let joint = &self.joints[b];
        let k = joint.dof?;
        let (turn, slide) = motion_shares(joint.motion);
        let z = self.axes[b];
        Some(UnitTwist {
            column: model.base_dof() + k,
            angular: z * turn,
            linear: z * slide,
            origin: self.frames[b].translation.vector,
            body: b,
            moving_axis: true,
        })
    }

    /// The six unit twists of the floating base (none for a fixed base).
    pub(super) fn base_twists(&self, model: &RobotModel) -> impl Iterator<Item = UnitTwist> {
        let origin = self.frames[0].translation.vector;
        (0..model.base_dof()).map(move |c| {
            let e = Vector3::ith(c % 3, 1.0);
            let (angular, linear) = if c < 3 {
                (Vector3::zeros(), e)
            } else {
                (e, Vector3::zeros())
            };
            UnitTwist {
                column: c,
                angular,
                linear,
                origin,
                body: 0,
                moving_axis: false,
            }
        })
    }

    /// Every velocity variable that moves body `body`: the actuated joints
    /// from it up to the root, then the floating base's.
    pub(super) fn chain<'a>(
        &'a self,
        model: &'a RobotModel,
        body: usize,
    ) -> impl Iterator<Item = UnitTwist> + 'a {
        std::iter::successors(Some(body), |&b| self.joints[b].parent)
            .filter_map(|b| self.joint_twist(model, b))
            .chain(self.base_twists(model))
    }

    /// The 6×nv Jacobian of body `body`'s frame (after `forward`): linear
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

    /// The 6×nv Jacobian of a point fixed to body `body`, at world position
    /// `point` (after `forward`).
    pub fn point_jacobian(
        &self,
        model: &RobotModel,
        body: usize,
        point: &Vector3<f64>,
        out: &mut Matrix6xX<f64>,
    ) -> Result<(), SizeMismatch> {
        check_body(model, body)?;
        check("jacobian columns", out.ncols(), model.nv())?;
        // A memset (nalgebra's `fill` walks element by element: half the
        // cost of this call).
        out.as_mut_slice().fill(0.0);
        // The hot path of the planners and IK: a plain walk up the chain
        // (the same columns as `chain`), writing the column-major storage
        // directly, column c at out[6c..6c + 6].
        let data = out.as_mut_slice();
        let mut column = |c: usize, linear: &Vector3<f64>, angular: &Vector3<f64>| {
            let slot = &mut data[6 * c..6 * c + 6];
            slot[..3].copy_from_slice(linear.as_slice());
            slot[3..].copy_from_slice(angular.as_slice());
        };
        let offset = model.base_dof();
        let mut next = Some(body);
        while let Some(b) = next {
            let joint = &self.joints[b];
            if let Some(k) = joint.dof {
                let z = self.axes[b];
                let arm = point - self.frames[b].translation.vector;
                match joint.motion {
                    Motion::Revolute => column(offset + k, &z.cross(&arm), &z),
                    Motion::Prismatic => column(offset + k, &z, &Vector3::zeros()),
                    Motion::Screw { pitch } => column(offset + k, &(z.cross(&arm) + z * pitch), &z),
                    Motion::Fixed => {}
                }
            }
            next = joint.parent;
        }
        for twist in self.base_twists(model) {
            column(twist.column, &twist.velocity_at(point), &twist.angular);
        }
        Ok(())
    }

    /// The time derivative J̇ of [`Workspace::point_jacobian`] (after
    /// `forward` and `forward_velocity`), so that the point's acceleration
    /// is J v̇ + J̇ v.
    pub fn point_jacobian_derivative(
        &self,
        model: &RobotModel,
        body: usize,
        point: &Vector3<f64>,
        out: &mut Matrix6xX<f64>,
    ) -> Result<(), SizeMismatch> {
        check_body(model, body)?;
        check("jacobian columns", out.ncols(), model.nv())?;
        out.as_mut_slice().fill(0.0);
        let origin = self.frames[body].translation.vector;
        let point_velocity = self.linear[body] + self.angular[body].cross(&(point - origin));
        for twist in self.chain(model, body) {
            // A joint's axis turns with its body; the base's stay put.
            let spin = if twist.moving_axis {
                self.angular[twist.body]
            } else {
                Vector3::zeros()
            };
            let angular_dot = spin.cross(&twist.angular);
            let arm = point - twist.origin;
            let arm_dot = point_velocity - self.linear[twist.body];
            let linear_dot =
                spin.cross(&twist.linear) + angular_dot.cross(&arm) + twist.angular.cross(&arm_dot);
            let mut column = out.column_mut(twist.column);
            column.fixed_rows_mut::<3>(0).copy_from(&linear_dot);
            column.fixed_rows_mut::<3>(3).copy_from(&angular_dot);
        }
        Ok(())
    }

    /// The 3×nv Jacobian of the centre of mass (after `forward`).
    pub fn com_jacobian(
        &self,
        model: &RobotModel,
        out: &mut Matrix3xX<f64>,
    ) -> Result<(), SizeMismatch> {
        check("jacobian columns", out.ncols(), model.nv())?;
        out.as_mut_slice().fill(0.0);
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
            for twist in self.chain(model, i) {
                let mut target = out.column_mut(twist.column);
                target += twist.velocity_at(&com) * weight;
            }
        }
        Ok(())
    }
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
