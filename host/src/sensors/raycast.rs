//! Ray casting against the world's shapes, for the vision and proximity
//! sensors: robot links (collision geometry, at the robots' current joint
//! positions) and obstacles (at the current time). Boxes, spheres,
//! capsules and cylinders are intersected in closed form in their own
//! frames; meshes through parry's BVH.

use nalgebra::{Isometry3, Vector3};
use parry3d::shape::SharedShape;

use crate::collision::{MeshCache, obstacle_collider, parry_shape};
use crate::kinematics::Workspace;
use crate::scene::{Scene, Shape};

/// A shape rays can hit, in its own frame.
#[derive(Clone)]
pub enum Target {
    /// Half extents.
    Box([f32; 3]),
    /// Radius.
    Sphere(f32),
    /// Radius and half length (between the hemisphere centres), along z.
    Capsule(f32, f32),
    /// Radius and half length, along z.
    Cylinder(f32, f32),
    /// A triangle mesh (parry, with its BVH).
    Mesh(SharedShape),
}

impl std::fmt::Debug for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Target::Box(h) => write!(f, "Box({h:?})"),
            Target::Sphere(r) => write!(f, "Sphere({r})"),
            Target::Capsule(r, h) => write!(f, "Capsule({r}, {h})"),
            Target::Cylinder(r, h) => write!(f, "Cylinder({r}, {h})"),
            Target::Mesh(_) => write!(f, "Mesh"),
        }
    }
}

/// One shape placed in the world, and what it belongs to.
#[derive(Debug, Clone)]
pub struct Placed {
    /// World pose of the shape's frame.
    pub pose: Isometry3<f64>,
    /// The shape.
    pub target: Target,
    /// Index into [`RayScene::owners`].
    pub owner: usize,
}

/// The shapes of the world at one instant.
#[derive(Debug, Clone, Default)]
pub struct RayScene {
    /// Every shape.
    pub shapes: Vec<Placed>,
    /// Names of what the shapes belong to: `robot/link` or the obstacle.
    pub owners: Vec<String>,
}

/// A Gantry shape as a ray target, with the offset to apply (parry's
/// cylinders run along y; Gantry's along z).
fn target(shape: &Shape, meshes: &mut MeshCache) -> Result<Target, String> {
    Ok(match shape {
        Shape::Box { half_extents: h } => Target::Box([h.x, h.y, h.z].map(|x| x as f32)),
        Shape::Sphere { radius } => Target::Sphere(*radius as f32),
        Shape::Capsule {
            radius,
            half_length,
        } => Target::Capsule(*radius as f32, *half_length as f32),
        Shape::Cylinder {
            radius,
            half_length,
        } => Target::Cylinder(*radius as f32, *half_length as f32),
        Shape::Mesh { .. } => Target::Mesh(parry_shape(shape, meshes, false)?.0),
    })
}

impl RayScene {
    /// The shapes of `scene` with each robot where `robots[r]` (after
    /// forward kinematics) places its links and each obstacle where
    /// `obstacle_pose(k)` says.
    pub fn build(
        scene: &Scene,
        robots: &[&Workspace],
        obstacle_pose: impl Fn(usize) -> Isometry3<f64>,
        meshes: &mut MeshCache,
    ) -> Result<Self, String> {
        let mut out = RayScene::default();
        for (robot, ws) in scene.robots.iter().zip(robots) {
            for (b, body) in robot.model.bodies.iter().enumerate() {
                if body.collisions.is_empty() {
                    continue;
                }
                out.owners.push(format!("{}/{}", robot.name, body.name));
                let frame = ws.frames[b];
                let link = Isometry3::from_parts(
                    frame.translation,
                    nalgebra::UnitQuaternion::from_rotation_matrix(&frame.rotation),
                );
                for g in &body.collisions {
                    let target = target(&g.shape, meshes)
                        .map_err(|e| format!("robot `{}` link `{}`: {e}", robot.name, body.name))?;
                    out.shapes.push(Placed {
                        pose: link * g.origin,
                        target,
                        owner: out.owners.len() - 1,
                    });
                }
            }
        }
        for (k, o) in scene.obstacles.iter().enumerate() {
            out.owners.push(o.name.clone());
            let pose = obstacle_pose(k);
            let target = match &o.shape {
                crate::scene::format::ShapeSpec::Box { size } => {
                    Target::Box(size.map(|s| (s / 2.0) as f32))
                }
                crate::scene::format::ShapeSpec::Sphere { radius } => {
                    Target::Sphere(*radius as f32)
                }
                crate::scene::format::ShapeSpec::Capsule { radius, length } => {
                    Target::Capsule(*radius as f32, (*length / 2.0) as f32)
                }
                crate::scene::format::ShapeSpec::Cylinder { radius, length } => {
                    Target::Cylinder(*radius as f32, (*length / 2.0) as f32)
                }
                spec @ crate::scene::format::ShapeSpec::Mesh { .. } => {
                    let (shape, offset) = obstacle_collider(spec, meshes, false)
                        .map_err(|e| format!("obstacle `{}`: {e}", o.name))?;
                    out.shapes.push(Placed {
                        pose: pose * offset,
                        target: Target::Mesh(shape),
                        owner: out.owners.len() - 1,
                    });
                    continue;
                }
            };
            out.shapes.push(Placed {
                pose,
                target,
                owner: out.owners.len() - 1,
            });
        }
        Ok(out)
    }
}

/// The first ray parameter t ≥ 0 at which `origin + t dir` (shape frame)
/// enters the shape, if any (`dir` need not be a unit vector).
#[inline]
pub fn intersect(target: &Target, o: [f32; 3], d: [f32; 3], max: f32) -> Option<f32> {
    let hit = match target {
        Target::Box(h) => ray_box(o, d, *h),
        Target::Sphere(r) => ray_sphere(o, d, [0.0; 3], *r),
        Target::Capsule(r, h) => ray_capsule(o, d, *r, *h),
        Target::Cylinder(r, h) => ray_cylinder(o, d, *r, *h),
        Target::Mesh(shape) => {
            let ray = parry3d::query::Ray::new(
                parry3d::math::Vector::from_array(o),
                parry3d::math::Vector::from_array(d),
            );
            shape.cast_local_ray(&ray, max, false)
        }
    };
    hit.filter(|t| *t <= max)
}

/// Slab test of an axis-aligned box of half extents `h` at the origin.
#[inline]
fn ray_box(o: [f32; 3], d: [f32; 3], h: [f32; 3]) -> Option<f32> {
    let (mut enter, mut exit) = (f32::NEG_INFINITY, f32::INFINITY);
    for k in 0..3 {
        if d[k].abs() < 1e-12 {
            if o[k].abs() > h[k] {
                return None;
            }
        } else {
            let inv = 1.0 / d[k];
            let (a, b) = ((-h[k] - o[k]) * inv, (h[k] - o[k]) * inv);
            enter = enter.max(a.min(b));
            exit = exit.min(a.max(b));
        }
    }
    (enter <= exit && enter >= 0.0).then_some(enter)
}

/// Entering root of |o + t d − c|² = r².
#[inline]
fn ray_sphere(o: [f32; 3], d: [f32; 3], c: [f32; 3], r: f32) -> Option<f32> {
    let m = [o[0] - c[0], o[1] - c[1], o[2] - c[2]];
    let a = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    let b = m[0] * d[0] + m[1] * d[1] + m[2] * d[2];
    let cc = m[0] * m[0] + m[1] * m[1] + m[2] * m[2] - r * r;
    let disc = b * b - a * cc;
    if disc < 0.0 || a <= 0.0 {
        return None;
    }
    let t = (-b - disc.sqrt()) / a;
    (t >= 0.0).then_some(t)
}

/// Entering root on the side of the infinite cylinder x² + y² = r² whose
/// z lies within ±h.
#[inline]
fn ray_tube(o: [f32; 3], d: [f32; 3], r: f32, h: f32) -> Option<f32> {
    let a = d[0] * d[0] + d[1] * d[1];
    if a < 1e-12 {
        return None;
    }
    let b = o[0] * d[0] + o[1] * d[1];
    let c = o[0] * o[0] + o[1] * o[1] - r * r;
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let t = (-b - disc.sqrt()) / a;
    let z = o[2] + t * d[2];
    (t >= 0.0 && z.abs() <= h).then_some(t)
}

#[inline]
fn ray_capsule(o: [f32; 3], d: [f32; 3], r: f32, h: f32) -> Option<f32> {
    let candidates = [
        ray_tube(o, d, r, h),
        ray_sphere(o, d, [0.0, 0.0, h], r),
        ray_sphere(o, d, [0.0, 0.0, -h], r),
    ];
    candidates.into_iter().flatten().reduce(f32::min)
}

#[inline]
fn ray_cylinder(o: [f32; 3], d: [f32; 3], r: f32, h: f32) -> Option<f32> {
    let mut best = ray_tube(o, d, r, h);
    if d[2].abs() > 1e-12 {
        for cap in [h, -h] {
            let t = (cap - o[2]) / d[2];
            let (x, y) = (o[0] + t * d[0], o[1] + t * d[1]);
            if t >= 0.0 && x * x + y * y <= r * r {
                best = Some(best.map_or(t, |b: f32| b.min(t)));
            }
        }
    }
    best
}

/// The radius of a sphere about the shape's frame origin holding it.
pub fn bounding_radius(target: &Target) -> f32 {
    match target {
        Target::Box(h) => (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt(),
        Target::Sphere(r) => *r,
        Target::Capsule(r, h) => r + h,
        Target::Cylinder(r, h) => (r * r + h * h).sqrt(),
        Target::Mesh(shape) => {
            let aabb = shape.compute_local_aabb();
            aabb.mins.length().max(aabb.maxs.length())
        }
    }
}

/// A world vector in f32.
pub fn f32s(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}
