//! Sensor settings as the scene declares them: what each sensor measures
//! and where it is mounted. The sensors themselves (ray casting, readouts)
//! live in `crate::sensors`.

use nalgebra::Isometry3;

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

/// How rays leave the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// A pinhole camera with this vertical field of view, rad.
    Perspective {
        /// Vertical field of view, rad.
        fov_y: f64,
    },
    /// Parallel rays over an image this many metres high.
    Orthographic {
        /// Height of the imaged area, m.
        height: f64,
    },
}

/// A depth camera's intrinsics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthCamera {
    /// Image width, pixels.
    pub width: usize,
    /// Image height, pixels.
    pub height: usize,
    /// Perspective or orthographic.
    pub projection: Projection,
    /// Nearest depth seen, m.
    pub near: f64,
    /// Farthest depth seen, m.
    pub far: f64,
}

/// The shape of the detection volume.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Volume {
    /// One ray along +z.
    Ray,
    /// A cone about +z with this half-angle, rad.
    Cone {
        /// Half-angle, rad.
        half_angle: f64,
    },
    /// A pyramid about +z with these half-angles about y (x direction)
    /// and about x (y direction), rad.
    Pyramid {
        /// Half-angle in the x direction, rad.
        half_x: f64,
        /// Half-angle in the y direction, rad.
        half_y: f64,
    },
}

/// A proximity sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProximitySensor {
    /// The detection volume.
    pub volume: Volume,
    /// Range, m.
    pub range: f64,
    /// Rays across the volume (per side for a pyramid, per ring and ring
    /// count for a cone); at least 2 for a volume.
    pub rays: usize,
}
