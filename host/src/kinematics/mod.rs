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
//! column per actuated joint in joint-vector order.
//!
//! Usage: [`Workspace::forward`] (positions), then any of the queries; the
//! velocity-dependent ones need [`Workspace::forward_velocity`] too.

mod dynamics;
mod jacobian;
#[cfg(test)]
mod tests;

use nalgebra::{Isometry3, Point3, Quaternion, UnitQuaternion, Vector3};

use crate::scene::RobotModel;
use crate::scene::urdf::Motion;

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
fn world_com(frame: &Isometry3<f64>, body: &crate::scene::urdf::Body) -> Vector3<f64> {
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
    pub frames: Vec<Isometry3<f64>>,
    /// World direction of every body's joint axis.
    pub axes: Vec<Vector3<f64>>,
    /// Angular velocity of every body (after `forward_velocity`).
    pub angular: Vec<Vector3<f64>>,
    /// Linear velocity of every body's frame origin (after `forward_velocity`).
    pub linear: Vec<Vector3<f64>>,
    /// Scratch space for the dynamics.
    scratch: Scratch,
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
            frames: vec![Isometry3::identity(); n],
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
        for (i, body) in model.bodies.iter().enumerate() {
            let parent = match body.parent {
                Some(p) => &self.frames[p],
                None => base,
            };
            let mut frame = parent * body.origin;
            match (body.motion, body.dof) {
                (Motion::Revolute, Some(k)) => {
                    // The unit quaternion of a rotation by q about the unit axis.
                    let (sin, cos) = (0.5 * q[k]).sin_cos();
                    let a = body.axis * sin;
                    frame.rotation *=
                        UnitQuaternion::new_unchecked(Quaternion::new(cos, a.x, a.y, a.z));
                }
                (Motion::Prismatic, Some(k)) => {
                    frame.translation.vector += frame.rotation * (body.axis * q[k]);
                }
                _ => {}
            }
            self.axes[i] = frame.rotation * body.axis;
            self.frames[i] = frame;
        }
        Ok(())
    }

    /// Body velocities for joint velocities `qd` at the configuration of the
    /// last [`Workspace::forward`] (the base is at rest).
    pub fn forward_velocity(&mut self, model: &RobotModel, qd: &[f64]) -> Result<(), SizeMismatch> {
        check("qd", qd.len(), model.dof())?;
        for (i, body) in model.bodies.iter().enumerate() {
            let (w_parent, v_parent, p_parent) = match body.parent {
                Some(p) => (
                    self.angular[p],
                    self.linear[p],
                    self.frames[p].translation.vector,
                ),
                None => (
                    Vector3::zeros(),
                    Vector3::zeros(),
                    self.frames[i].translation.vector,
                ),
            };
            let r = self.frames[i].translation.vector - p_parent;
            let rate = body.dof.map_or(0.0, |k| qd[k]);
            let z = self.axes[i];
            let (w, v) = match body.motion {
                Motion::Revolute => (w_parent + z * rate, v_parent + w_parent.cross(&r)),
                Motion::Prismatic => (w_parent, v_parent + w_parent.cross(&r) + z * rate),
                Motion::Fixed => (w_parent, v_parent + w_parent.cross(&r)),
            };
            self.angular[i] = w;
            self.linear[i] = v;
        }
        Ok(())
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
