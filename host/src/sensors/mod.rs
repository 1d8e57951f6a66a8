//! Sensors, as scene objects plugins read through the host API: depth
//! cameras ([`depth`]) and proximity sensors ([`proximity`]), both by ray
//! casting against the world's shapes ([`raycast`]), mounted in the world
//! or on a robot link; and force/torque sensors in a link's joint, from
//! the robot's inverse dynamics.

pub mod depth;
pub mod proximity;
pub mod raycast;

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

pub use depth::{DepthCamera, DepthImage, Projection};
pub use proximity::{Detection, ProximitySensor, Volume};

#[cfg(test)]
mod tests;

/// What a sensor measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SensorKind {
    /// A depth image (and the point cloud from it).
    DepthCamera(DepthCamera),
    /// The nearest surface in a detection volume.
    Proximity(ProximitySensor),
    /// The force and torque a robot link's joint transmits (from the
    /// robot's inverse dynamics at its current motion; external contacts
    /// aside).
    ForceTorque,
}

/// Where a sensor sits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mount {
    /// On a robot's link (robot index, body index), or in the world.
    pub link: Option<(usize, usize)>,
    /// The sensor frame in the link's frame (or the world).
    pub offset: Isometry3<f64>,
}

/// A sensor of the scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneSensor {
    /// Unique name.
    pub name: String,
    /// What it measures.
    pub kind: SensorKind,
    /// Where it is.
    pub mount: Mount,
}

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
