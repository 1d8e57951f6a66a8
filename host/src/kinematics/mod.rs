//! Kinematics and dynamics of any kinematic tree (nalgebra, f64): forward
//! kinematics of every frame, frame and point Jacobians and their time
//! derivatives, centre of mass and its Jacobian, inverse dynamics by the
//! recursive Newton–Euler algorithm and the mass matrix by the composite
//! rigid-body algorithm.
//!
//! Everything works on a [`RobotModel`] and a [`Workspace`] made once per
//! model: the hot paths write into the workspace and into caller-provided
//! outputs and never allocate. Quantities are in the world frame; Jacobians
//! are world-aligned at the frame (or point) origin, linear rows first, one
//! column per velocity variable: for a floating base first its six (the
//! world linear velocity of the base origin, then the world angular
//! velocity), then one per actuated joint in joint-vector order.
//!
//! Usage: [`Workspace::forward`] (positions), then any of the queries; the
//! velocity-dependent ones need [`Workspace::forward_velocity`] too.

mod dynamics;
pub mod ik;
mod jacobian;
mod state;
#[cfg(test)]
mod tests;
mod trig;

use nalgebra::{
    Isometry3, IsometryMatrix3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3,
};

use crate::scene::RobotModel;
use crate::scene::urdf::Motion;

pub use state::RobotState;

/// A wrong-length input or output, naming what was given and what was needed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{what}: {given} values given, {needed} needed")]
pub struct SizeMismatch {
    /// Which argument.
    pub what: &'static str,
    /// Its length.
    pub given: usize,
    /// The length the model needs.
    pub needed: usize,
}

/// World position of a body's centre of mass, its frame being at `frame`.
fn world_com(frame: &Frame, body: &crate::scene::urdf::Body) -> Vector3<f64> {
    frame.transform_point(&Point3::from(body.com)).coords
}

/// Checks that `given` matches `needed`.
fn check(what: &'static str, given: usize, needed: usize) -> Result<(), SizeMismatch> {
    if given == needed {
        Ok(())
    } else {
        Err(SizeMismatch {
            what,
            given,
            needed,
        })
    }
}

/// Reusable buffers for one robot model: the state of the last
/// [`Workspace::forward`] (and [`Workspace::forward_velocity`]) call, and
/// scratch space for the dynamics.
#[derive(Debug, Clone)]
pub struct Workspace {
    /// World pose of every body's frame.
    pub frames: Vec<Frame>,
    /// World direction of every body's joint axis.
    pub axes: Vec<Vector3<f64>>,
    /// Angular velocity of every body (after `forward_velocity`).
    pub angular: Vec<Vector3<f64>>,
    /// Linear velocity of every body's frame origin (after `forward_velocity`).
    pub linear: Vec<Vector3<f64>>,
    /// Per-body constants of the model, prepared for fast forward kinematics.
    joints: Vec<PreparedJoint>,
    /// (sin, cos) of every joint position of the last `forward`.
    sin_cos: Vec<(f64, f64)>,
    /// Scratch space for the dynamics.
    scratch: Scratch,
}

/// A world pose as a rotation matrix and a translation (cheaper to compose
/// and to apply than quaternions in the kinematics loops).
pub type Frame = IsometryMatrix3<f64>;

/// The direction of a joint axis, special-cased when it is a coordinate
/// axis (the common case), so that turning a frame about it touches two
/// columns only.
#[derive(Debug, Clone, Copy)]
enum Axis {
    /// ±x, ±y or ±z: the column index and the sign.
    Coordinate(usize, f64),
    /// Any other unit direction.
    General(Vector3<f64>),
}

/// A body's joint in the compact form the hot loops read (the model's
/// `Body` also carries names and geometry).
#[derive(Debug, Clone, Copy)]
struct PreparedJoint {
    parent: Option<usize>,
    dof: Option<usize>,
    motion: Motion,
    /// The body's mass, centre of mass and inertia (as in the model).
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
    /// No mass and no inertia: the dynamics skip it.
    inert: bool,
    origin_rotation: Matrix3<f64>,
    origin_translation: Vector3<f64>,
    /// True when the origin has no rotation (most URDF joints).
    origin_unrotated: bool,
    axis: Axis,
}

impl PreparedJoint {
    fn new(body: &crate::scene::urdf::Body) -> Self {
        let origin_rotation = *body.origin.rotation.to_rotation_matrix().matrix();
        let a = body.axis;
        let axis = (0..3)
            .find(|&k| {
                (a[k].abs() - 1.0).abs() < 1e-15
                    && a.iter().enumerate().all(|(j, v)| j == k || *v == 0.0)
            })
            .map_or(Axis::General(a), |k| Axis::Coordinate(k, a[k].signum()));
        PreparedJoint {
            parent: body.parent,
            dof: body.dof,
            motion: body.motion,
            mass: body.mass,
            com: body.com,
            inertia: body.inertia,
            inert: body.mass == 0.0 && body.inertia == Matrix3::zeros(),
            origin_unrotated: origin_rotation == Matrix3::identity(),
            origin_rotation,
            origin_translation: body.origin.translation.vector,
            axis,
        }
    }
}

/// `r` turned by angle `q` (sine, cosine) about its own `axis`: r · R_axis(q).
///
/// Built column by column as values so that the result stays in registers:
/// writing it element by element and reading it back as columns would
/// stall store-to-load forwarding in the forward-kinematics chain.
#[inline]
fn turned(r: &Matrix3<f64>, axis: Axis, sin: f64, cos: f64) -> Matrix3<f64> {
    match axis {
        Axis::Coordinate(k, sign) => {
            // Columns i, j with (i, j, k) cyclic: c_i' = c_i cos + c_j sin,
            // c_j' = c_j cos − c_i sin.
            let sin = sin * sign;
            let [c0, c1, c2] = [r.column(0), r.column(1), r.column(2)].map(|c| c.into_owned());
            let columns = match k {
                0 => [c0, c1 * cos + c2 * sin, c2 * cos - c1 * sin],
                1 => [c0 * cos - c2 * sin, c1, c2 * cos + c0 * sin],
                _ => [c0 * cos + c1 * sin, c1 * cos - c0 * sin, c2],
            };
            Matrix3::from_columns(&columns)
        }
        Axis::General(a) => {
            // Rodrigues: R = cos I + sin [a]× + (1 − cos) a aᵀ.
            let cross = Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0);
            r * (Matrix3::identity() * cos + cross * sin + a * a.transpose() * (1.0 - cos))
        }
    }
}

/// Per-body scratch vectors of the dynamics algorithms.
#[derive(Debug, Clone)]
struct Scratch {
    /// RNEA: angular velocity; CRBA: composite centre of mass.
    a: Vec<Vector3<f64>>,
    /// RNEA: angular acceleration.
    b: Vec<Vector3<f64>>,
    /// RNEA: frame-origin acceleration.
    c: Vec<Vector3<f64>>,
    /// RNEA: force on the body from its parent.
    force: Vec<Vector3<f64>>,
    /// RNEA: moment about the frame origin from the parent.
    moment: Vec<Vector3<f64>>,
    /// CRBA: composite inertia about the composite centre of mass.
    inertia: Vec<nalgebra::Matrix3<f64>>,
    /// CRBA: composite mass.
    mass: Vec<f64>,
}

impl Workspace {
    /// Buffers sized for `model`.
    pub fn new(model: &RobotModel) -> Self {
        let n = model.bodies.len();
        let zeros = vec![Vector3::zeros(); n];
        Workspace {
            frames: vec![Frame::identity(); n],
            joints: model.bodies.iter().map(PreparedJoint::new).collect(),
            sin_cos: vec![(0.0, 1.0); model.dof()],
            axes: zeros.clone(),
            angular: zeros.clone(),
            linear: zeros.clone(),
            scratch: Scratch {
                a: zeros.clone(),
                b: zeros.clone(),
                c: zeros.clone(),
                force: zeros.clone(),
                moment: zeros,
                inertia: vec![nalgebra::Matrix3::zeros(); n],
                mass: vec![0.0; n],
            },
        }
    }

    /// Forward kinematics: the world pose of every body for joint positions
    /// `q`, with the root at `base`.
    pub fn forward(
        &mut self,
        model: &RobotModel,
        base: &Isometry3<f64>,
        q: &[f64],
    ) -> Result<(), SizeMismatch> {
        check("q", q.len(), model.dof())?;
        check("model bodies", self.joints.len(), model.bodies.len())?;
        check("model joints", self.sin_cos.len(), model.dof())?;
        trig::sin_cos_all(q, &mut self.sin_cos);
        let base_rotation = *base.rotation.to_rotation_matrix().matrix();
        let base_translation = base.translation.vector;
        // The previous body's pose, kept in registers: it is the parent in
        // a chain, and reading it back from `frames` just after writing it
        // would stall on store-to-load forwarding.
        let (mut previous_rotation, mut previous_translation) = (base_rotation, base_translation);
        for (i, joint) in self.joints.iter().enumerate() {
            let (parent_rotation, parent_translation) = match joint.parent {
                Some(p) if p + 1 == i => (previous_rotation, previous_translation),
                Some(p) => (
                    *self.frames[p].rotation.matrix(),
                    self.frames[p].translation.vector,
                ),
                None => (base_rotation, base_translation),
            };
            let mut translation = parent_translation + parent_rotation * joint.origin_translation;
            let mut rotation = if joint.origin_unrotated {
                parent_rotation
            } else {
                parent_rotation * joint.origin_rotation
            };
            let turns = matches!(joint.motion, Motion::Revolute | Motion::Screw { .. });
            if let (Some(k), true) = (joint.dof, turns) {
                let (sin, cos) = self.sin_cos[k];
                rotation = turned(&rotation, joint.axis, sin, cos);
            }
            // Turning about the axis leaves it where it is.
            // (Constant column indices keep the matrix in registers.)
            let axis = match joint.axis {
                Axis::Coordinate(0, sign) => rotation.column(0) * sign,
                Axis::Coordinate(1, sign) => rotation.column(1) * sign,
                Axis::Coordinate(_, sign) => rotation.column(2) * sign,
                Axis::General(a) => rotation * a,
            };
            match (joint.motion, joint.dof) {
                (Motion::Prismatic, Some(k)) => translation += axis * q[k],
                (Motion::Screw { pitch }, Some(k)) => translation += axis * (pitch * q[k]),
                _ => {}
            }
            self.axes[i] = axis;
            (previous_rotation, previous_translation) = (rotation, translation);
            self.frames[i] = Frame::from_parts(
                Translation3::from(translation),
                Rotation3::from_matrix_unchecked(rotation),
            );
        }
        Ok(())
    }

    /// Body velocities for the velocity vector `v` (the floating base's
    /// six, if any, then one per joint) at the configuration of the last
    /// [`Workspace::forward`]. A fixed base is at rest.
    pub fn forward_velocity(&mut self, model: &RobotModel, v: &[f64]) -> Result<(), SizeMismatch> {
        check("v", v.len(), model.nv())?;
        let (base, qd) = v.split_at(model.base_dof());
        let (base_linear, base_angular) = match base {
            [x, y, z, wx, wy, wz] => (Vector3::new(*x, *y, *z), Vector3::new(*wx, *wy, *wz)),
            _ => (Vector3::zeros(), Vector3::zeros()),
        };
        for (i, body) in model.bodies.iter().enumerate() {
            let (w_parent, v_parent, p_parent) = match body.parent {
                Some(p) => (
                    self.angular[p],
                    self.linear[p],
                    self.frames[p].translation.vector,
                ),
                None => (base_angular, base_linear, self.frames[i].translation.vector),
            };
            let r = self.frames[i].translation.vector - p_parent;
            let rate = body.dof.map_or(0.0, |k| qd[k]);
            let (turn, slide) = jacobian::motion_shares(body.motion);
            let z = self.axes[i];
            self.angular[i] = w_parent + z * (turn * rate);
            self.linear[i] = v_parent + w_parent.cross(&r) + z * (slide * rate);
        }
        Ok(())
    }

    /// World pose of body `body`'s frame as an isometry with a unit
    /// quaternion (after `forward`).
    pub fn pose(&self, body: usize) -> Isometry3<f64> {
        let frame = &self.frames[body];
        Isometry3::from_parts(
            frame.translation,
            UnitQuaternion::from_rotation_matrix(&frame.rotation),
        )
    }

    /// World position of body `body`'s centre of mass (after `forward`).
    pub fn com(&self, model: &RobotModel, body: usize) -> Vector3<f64> {
        self.frames[body]
            .transform_point(&Point3::from(model.bodies[body].com))
            .coords
    }

    /// Total mass and world centre of mass (after `forward`); the centre is
    /// the root frame's origin for a massless robot.
    pub fn center_of_mass(&self, model: &RobotModel) -> (f64, Vector3<f64>) {
        let mut mass = 0.0;
        let mut moment = Vector3::zeros();
        for (i, body) in model.bodies.iter().enumerate() {
            mass += body.mass;
            moment += self.com(model, i) * body.mass;
        }
        if mass > 0.0 {
            (mass, moment / mass)
        } else {
            (0.0, self.frames[0].translation.vector)
        }
    }
}
