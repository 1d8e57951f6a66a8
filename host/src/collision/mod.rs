//! Collision detection and minimum distance (parry3d): a robot's links
//! against obstacles (evaluated at a given time, so moving obstacles are
//! where their trajectories put them) and against each other (parent–child
//! pairs skipped), with a world-AABB broad phase in front of every exact
//! test. Meshes are triangle meshes with a BVH.

mod convert;
#[cfg(test)]
mod tests;

use std::cell::RefCell;
use std::collections::HashMap;
use std::path::PathBuf;

use nalgebra::{Isometry3, Vector3};
use parry3d::bounding_volume::{Aabb, BoundingVolume};
use parry3d::query::{self, ClosestPoints};
use parry3d::shape::SharedShape;

use crate::kinematics::{Frame, Workspace};
use crate::scene::format::ShapeSpec;
use crate::scene::{RobotModel, Scene, Shape};
use crate::world::keyframes::Keyframes;

/// A shape ready for parry, with its fixed offset in its owner's frame.
#[derive(Clone)]
struct Placed {
    /// Offset from the owner's frame (a link frame, or an obstacle's pose).
    local: Isometry3<f64>,
    /// The same offset as a rotation-matrix frame, for link shapes.
    local_frame: Frame,
    shape: SharedShape,
}

impl Placed {
    fn new(local: Isometry3<f64>, shape: SharedShape) -> Self {
        let local_frame = Frame::from_parts(local.translation, local.rotation.to_rotation_matrix());
        Placed {
            local,
            local_frame,
            shape,
        }
    }
}

/// The distance between two AABBs (0 when they overlap): a lower bound of
/// the distance between the shapes inside.
fn aabb_gap(a: &Aabb, b: &Aabb) -> f32 {
    let gap = (a.mins - b.maxs)
        .max(b.mins - a.maxs)
        .max(parry3d::math::Vector::ZERO);
    gap.length()
}

/// World poses and AABBs of shapes.
type Snapshot = Vec<(parry3d::math::Pose, Aabb)>;

/// Loads each mesh file once, scaled.
#[derive(Default)]
pub struct MeshCache {
    meshes: HashMap<(PathBuf, [u64; 3]), SharedShape>,
}

impl MeshCache {
    /// The triangle mesh of `file` scaled by `scale` (all sub-meshes merged).
    pub fn mesh(
        &mut self,
        file: &std::path::Path,
        scale: &Vector3<f64>,
    ) -> Result<SharedShape, String> {
        let key = (
            file.to_path_buf(),
            [scale.x.to_bits(), scale.y.to_bits(), scale.z.to_bits()],
        );
        if let Some(shape) = self.meshes.get(&key) {
            return Ok(shape.clone());
        }
        let scene = mesh_loader::Loader::default()
            .load(file)
            .map_err(|e| format!("cannot read mesh {}: {e}", file.display()))?;
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for mesh in &scene.meshes {
            let base = vertices.len() as u32;
            vertices.extend(mesh.vertices.iter().map(|v| {
                parry3d::math::Vector::new(
                    v[0] * scale.x as f32,
                    v[1] * scale.y as f32,
                    v[2] * scale.z as f32,
                )
            }));
            triangles.extend(
                mesh.faces
                    .iter()
                    .map(|f| [f[0] + base, f[1] + base, f[2] + base]),
            );
        }
        if triangles.is_empty() {
            return Err(format!("mesh {} has no triangles", file.display()));
        }
        let shape = SharedShape::trimesh(vertices, triangles).map_err(|e| {
            format!(
                "mesh {} is not a valid triangle mesh: {e:?}",
                file.display()
            )
        })?;
        self.meshes.insert(key, shape.clone());
        Ok(shape)
    }
}

/// A parry shape for a Gantry shape; cylinders and capsules are along z.
fn parry_shape(
    shape: &Shape,
    meshes: &mut MeshCache,
) -> Result<(SharedShape, Isometry3<f64>), String> {
    // parry's cylinders run along y: turn them onto z.
    let y_to_z = Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2);
    Ok(match shape {
        Shape::Box { half_extents: h } => (
            SharedShape::cuboid(h.x as f32, h.y as f32, h.z as f32),
            Isometry3::identity(),
        ),
        Shape::Sphere { radius } => (SharedShape::ball(*radius as f32), Isometry3::identity()),
        Shape::Cylinder {
            radius,
            half_length,
        } => (
            SharedShape::cylinder(*half_length as f32, *radius as f32),
            y_to_z,
        ),
        Shape::Capsule {
            radius,
            half_length,
        } => (
            SharedShape::capsule_z(*half_length as f32, *radius as f32),
            Isometry3::identity(),
        ),
        Shape::Mesh { file, scale } => (meshes.mesh(file, scale)?, Isometry3::identity()),
    })
}

/// A scene obstacle as a Gantry shape.
fn obstacle_shape(spec: &ShapeSpec) -> Shape {
    match spec {
        ShapeSpec::Box { size } => Shape::Box {
            half_extents: Vector3::from(*size) / 2.0,
        },
        ShapeSpec::Sphere { radius } => Shape::Sphere { radius: *radius },
        ShapeSpec::Cylinder { radius, length } => Shape::Cylinder {
            radius: *radius,
            half_length: length / 2.0,
        },
        ShapeSpec::Capsule { radius, length } => Shape::Capsule {
            radius: *radius,
            half_length: length / 2.0,
        },
        ShapeSpec::Mesh { file, scale } => Shape::Mesh {
            file: file.into(),
            scale: Vector3::from(*scale),
        },
    }
}

/// A robot's collision shapes and the link pairs checked for self-collision.
pub struct RobotCollision {
    /// (body index, link name, shape) for every `<collision>` element.
    links: Vec<(usize, String, Placed)>,
    /// Pairs of indices into `links` tested for self-collision.
    self_pairs: Vec<(usize, usize)>,
}

/// The scene's collidable obstacles.
pub struct Obstacles {
    items: Vec<(String, Placed, Keyframes)>,
    /// Their poses at the last time asked for (planners ask for one time
    /// many times over).
    cache: RefCell<Option<(f64, Snapshot)>>,
}

/// The closest pair between a robot and the obstacles.
#[derive(Debug, Clone, PartialEq)]
pub struct Proximity {
    /// Distance, m (0 when touching or overlapping).
    pub distance: f64,
    /// The robot link and the obstacle.
    pub pair: (String, String),
    /// The closest points on each, in world coordinates.
    pub points: (Vector3<f64>, Vector3<f64>),
}

impl Obstacles {
    /// The collidable obstacles of a scene.
    pub fn from_scene(scene: &Scene, meshes: &mut MeshCache) -> Result<Self, String> {
        let mut items = Vec::new();
        for o in scene.obstacles.iter().filter(|o| o.collidable) {
            let (shape, local) = parry_shape(&obstacle_shape(&o.shape), meshes)
                .map_err(|e| format!("obstacle `{}`: {e}", o.name))?;
            items.push((o.name.clone(), Placed::new(local, shape), o.motion.clone()));
        }
        Ok(Obstacles {
            items,
            cache: RefCell::new(None),
        })
    }

    /// No obstacles.
    pub fn none() -> Self {
        Obstacles {
            items: Vec::new(),
            cache: RefCell::new(None),
        }
    }

    /// World pose and AABB of every obstacle at time `t`.
    fn at(&self, t: f64) -> std::cell::Ref<'_, Snapshot> {
        let fresh =
            matches!(&*self.cache.borrow(), Some((time, _)) if time.to_bits() == t.to_bits());
        if !fresh {
            let snapshot = self
                .items
                .iter()
                .map(|(_, placed, motion)| {
                    let pose = convert::pose(&(motion.sample(t) * placed.local));
                    (pose, placed.shape.compute_aabb(&pose))
                })
                .collect();
            *self.cache.borrow_mut() = Some((t, snapshot));
        }
        std::cell::Ref::map(self.cache.borrow(), |c| {
            &c.as_ref().expect("filled above").1
        })
    }
}

impl RobotCollision {
    /// The collision shapes of `model` (meshes loaded through `meshes`).
    pub fn new(model: &RobotModel, meshes: &mut MeshCache) -> Result<Self, String> {
        let mut links = Vec::new();
        for (b, body) in model.bodies.iter().enumerate() {
            for geometry in &body.collisions {
                let (shape, fix) = parry_shape(&geometry.shape, meshes).map_err(|e| {
                    format!(
                        "{}: <link name=\"{}\"> <collision>: {e}",
                        model.file.display(),
                        body.name
                    )
                })?;
                links.push((
                    b,
                    body.name.clone(),
                    Placed::new(geometry.origin * fix, shape),
                ));
            }
        }
        let adjacent = |a: usize, b: usize| {
            a == b || model.link_parent(a) == Some(b) || model.link_parent(b) == Some(a)
        };
        let mut self_pairs = Vec::new();
        for i in 0..links.len() {
            for j in i + 1..links.len() {
                if !adjacent(links[i].0, links[j].0) {
                    self_pairs.push((i, j));
                }
            }
        }
        Ok(RobotCollision { links, self_pairs })
    }

    /// World pose and AABB of every link shape (after `ws.forward`).
    fn placed(&self, ws: &Workspace) -> Snapshot {
        self.links
            .iter()
            .map(|(body, _, placed)| {
                let pose = convert::frame(&(ws.frames[*body] * placed.local_frame));
                (pose, placed.shape.compute_aabb(&pose))
            })
            .collect()
    }

    /// The colliding pairs at the configuration of the last `ws.forward`
    /// and time `t`: (link, obstacle) and (link, link) names. With
    /// `first_only`, stops at the first contact.
    pub fn collisions(
        &self,
        ws: &Workspace,
        obstacles: &Obstacles,
        t: f64,
        first_only: bool,
    ) -> Vec<(String, String)> {
        let links = self.placed(ws);
        let others = obstacles.at(t);
        let mut pairs = Vec::new();
        let hit = |a: &(parry3d::math::Pose, Aabb),
                   sa: &SharedShape,
                   b: &(parry3d::math::Pose, Aabb),
                   sb: &SharedShape| {
            a.1.intersects(&b.1)
                && query::intersection_test(&a.0, sa.as_ref(), &b.0, sb.as_ref())
                    .is_ok_and(|r| r.intersecting)
        };
        for (i, (_, name, placed)) in self.links.iter().enumerate() {
            for (k, (obstacle, o_placed, _)) in obstacles.items.iter().enumerate() {
                if hit(&links[i], &placed.shape, &others[k], &o_placed.shape) {
                    pairs.push((name.clone(), obstacle.clone()));
                    if first_only {
                        return pairs;
                    }
                }
            }
        }
        for &(i, j) in &self.self_pairs {
            if hit(
                &links[i],
                &self.links[i].2.shape,
                &links[j],
                &self.links[j].2.shape,
            ) {
                pairs.push((self.links[i].1.clone(), self.links[j].1.clone()));
                if first_only {
                    return pairs;
                }
            }
        }
        pairs
    }

    /// The closest (link, obstacle) pair at the last `ws.forward` and time
    /// `t`, or `None` without obstacles or link shapes.
    pub fn min_distance(&self, ws: &Workspace, obstacles: &Obstacles, t: f64) -> Option<Proximity> {
        let links = self.placed(ws);
        let others = obstacles.at(t);
        // Cheapest bound first: visit pairs by the distance between their
        // world AABBs, and stop once that bound exceeds the best distance.
        let mut candidates: Vec<(f32, usize, usize)> =
            Vec::with_capacity(links.len() * others.len());
        for (i, (_, a)) in links.iter().enumerate() {
            for (k, (_, b)) in others.iter().enumerate() {
                candidates.push((aabb_gap(a, b), i, k));
            }
        }
        candidates.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut best: Option<Proximity> = None;
        for (gap, i, k) in candidates {
            if best.as_ref().is_some_and(|b| f64::from(gap) >= b.distance) {
                break;
            }
            let (name, placed) = (&self.links[i].1, &self.links[i].2);
            let (obstacle, o_placed) = (&obstacles.items[k].0, &obstacles.items[k].1);
            let bound = best.as_ref().map_or(f32::MAX, |b| b.distance as f32);
            let ((pa, _), (pb, _)) = (&links[i], &others[k]);
            let found = query::closest_points(
                pa,
                placed.shape.as_ref(),
                pb,
                o_placed.shape.as_ref(),
                bound,
            );
            let (distance, points) = match found {
                Ok(ClosestPoints::Intersecting) => {
                    // Touching or overlapping: the deepest contact points.
                    match query::contact(
                        pa,
                        placed.shape.as_ref(),
                        pb,
                        o_placed.shape.as_ref(),
                        0.0,
                    ) {
                        Ok(Some(c)) => (
                            0.0,
                            (
                                convert::from_vector(c.point1),
                                convert::from_vector(c.point2),
                            ),
                        ),
                        _ => (
                            0.0,
                            (
                                convert::from_vector(pa.translation),
                                convert::from_vector(pb.translation),
                            ),
                        ),
                    }
                }
                Ok(ClosestPoints::WithinMargin(a, b)) => {
                    let (a, b) = (convert::from_vector(a), convert::from_vector(b));
                    ((a - b).norm(), (a, b))
                }
                _ => continue,
            };
            if best.as_ref().is_none_or(|b| distance < b.distance) {
                best = Some(Proximity {
                    distance,
                    pair: (name.clone(), obstacle.clone()),
                    points,
                });
            }
        }
        best
    }
}
