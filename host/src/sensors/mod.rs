//! Sensors, as scene objects plugins read through the host API: depth
//! cameras ([`depth`]) and proximity sensors ([`proximity`]), both by ray
//! casting against the world's shapes ([`raycast`]), mounted in the world
//! or on a robot link; and force/torque sensors in a link's joint, from
//! the robot's inverse dynamics.

pub mod depth;
pub mod proximity;
pub mod raycast;

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

pub use crate::scene::sensors::{
    DepthCamera, Mount, Projection, ProximitySensor, SceneSensor, SensorKind, Volume,
};
pub use depth::DepthImage;
pub use proximity::Detection;

#[cfg(test)]
mod tests;

/// The pose of a sensor at `eye` looking at `target` with the world's +z
/// up in its image (its +z toward the target, x to the right, y down).
/// Looking straight up or down, the image's up is the world's +x.
pub fn look_at(eye: Vector3<f64>, target: Vector3<f64>) -> Isometry3<f64> {
    let forward = (target - eye).normalize();
    let up = if forward.cross(&Vector3::z()).norm() < 1e-9 {
        Vector3::x()
    } else {
        Vector3::z()
    };
    let right = forward.cross(&up).normalize();
    let down = forward.cross(&right);
    let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[right, down, forward]));
    Isometry3::from_parts(
        Translation3::from(eye),
        UnitQuaternion::from_rotation_matrix(&rotation),
    )
}
