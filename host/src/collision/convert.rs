//! The one place where Gantry's nalgebra f64 types meet parry3d's glam f32
//! types. Kinematics and planning stay in f64; collision queries run in f32.

use nalgebra::{IsometryMatrix3, Vector3};
use parry3d::math::{Mat3, Pose, Rotation, Vector};

/// A rotation-matrix isometry (a kinematics frame) as a parry pose.
pub fn frame(f: &IsometryMatrix3<f64>) -> Pose {
    let t = f.translation.vector;
    let m = f.rotation.matrix();
    let column = |c: usize| Vector::new(m[(0, c)] as f32, m[(1, c)] as f32, m[(2, c)] as f32);
    let rotation =
        Rotation::from_mat3(&Mat3::from_cols(column(0), column(1), column(2))).normalize();
    Pose::from_parts(Vector::new(t.x as f32, t.y as f32, t.z as f32), rotation)
}

/// A parry vector as a nalgebra vector.
pub fn from_vector(v: Vector) -> Vector3<f64> {
    Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}
