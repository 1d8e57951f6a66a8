//! Terrain for the tests: blocks on the ground, and the depth images a
//! camera takes of them, ray cast in closed form.

use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3};

use crate::elevation::{ElevationMap, PatchSettings, Patches};
use crate::occupancy::Pinhole;

/// An axis-aligned box standing on the ground (z from 0 to `top`).
pub struct Block {
    /// Lowest corner (x, y), m.
    pub min: Vector2<f64>,
    /// Highest corner (x, y), m.
    pub max: Vector2<f64>,
    /// Top face height, m.
    pub top: f64,
}

/// The depth along the optical axis of the first surface the ray from
/// `o` along `d` meets: the ground z = 0 or a block (slab method).
pub fn ray_depth(o: Vector3<f64>, d: Vector3<f64>, blocks: &[Block]) -> f64 {
    let mut t_best = if d.z < 0.0 { -o.z / d.z } else { f64::INFINITY };
    for b in blocks {
        let lo = Vector3::new(b.min.x, b.min.y, 0.0);
        let hi = Vector3::new(b.max.x, b.max.y, b.top);
        let (mut t0, mut t1) = (0.0_f64, f64::INFINITY);
        for a in 0..3 {
            let (ta, tb) = ((lo[a] - o[a]) / d[a], (hi[a] - o[a]) / d[a]);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
        if t0 <= t1 && t0 < t_best {
            t_best = t0;
        }
    }
    t_best
}

/// The image a camera at `pose` takes of the ground and `blocks`
/// (ray casting in closed form; `d` has z = 1 in the camera frame, so
/// the ray parameter is the depth).
pub fn render(camera: &Pinhole, pose: &Isometry3<f64>, blocks: &[Block]) -> Vec<f32> {
    let mut depth = Vec::with_capacity(camera.width * camera.height);
    for v in 0..camera.height {
        for u in 0..camera.width {
            let d = pose.rotation * camera.direction(u, v);
            depth.push(ray_depth(pose.translation.vector, d, blocks) as f32);
        }
    }
    depth
}

/// A camera 1.2 m up at the origin, looking along +x and `pitch` down.
pub fn head(pitch: f64) -> Isometry3<f64> {
    let look = Rotation3::from_basis_unchecked(&[-Vector3::y(), -Vector3::z(), Vector3::x()]);
    let down = Rotation3::from_axis_angle(&Vector3::y_axis(), pitch);
    Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 1.2),
        UnitQuaternion::from_rotation_matrix(&(down * look)),
    )
}

pub fn camera() -> Pinhole {
    Pinhole {
        width: 320,
        height: 240,
        fov_y: 60f64.to_radians(),
    }
}

/// A block from its x and y ranges and its top.
pub fn block(x: [f64; 2], y: [f64; 2], top: f64) -> Block {
    Block {
        min: Vector2::new(x[0], y[0]),
        max: Vector2::new(x[1], y[1]),
        top,
    }
}

/// The patches of a map (1 cm cells, x from −0.5 to 2.5 m, y from −1 to
/// 1 m) seen everywhere: the ground at 0 and the blocks' tops.
pub fn known(blocks: &[Block]) -> Patches {
    let mut map = ElevationMap::new(
        Vector2::new(-0.5, -1.0),
        Vector2::new(2.5, 1.0),
        0.01,
        [-0.1, 1.0],
    );
    map.set_height_where(0.0, |_| true);
    for b in blocks {
        map.set_height_where(b.top, |p| {
            p.x >= b.min.x && p.x <= b.max.x && p.y >= b.min.y && p.y <= b.max.y
        });
    }
    map.patches(&PatchSettings::default())
}
