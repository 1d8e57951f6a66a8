//! Collision detection and minimum distance (parry3d): a robot's links
//! against obstacles (evaluated at a given time, so moving obstacles are
//! where their trajectories put them) and against each other (parent–child
//! pairs and pairs the scene excludes skipped), with a world-AABB broad
//! phase in front of every exact test. Meshes are triangle meshes with a
//! BVH, tested against convex shapes by the traversals of [`mesh`] — or, by
//! the scene's choice, their convex hulls.
//!
//! Other robots are obstacles too: each robot's links follow its known
//! joint path ([`JointPath`]: a scene trajectory, a plan a plugin
//! published, or standing still where it is), so a robot's checks at time
//! `t` see the others where they will be at `t`.

mod convert;
pub mod gjk;
pub mod mesh;
#[cfg(test)]
mod tests;
mod world;

use std::cell::{Cell, RefCell, RefMut};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::bounding_volume::{Aabb, BoundingVolume};
use parry3d::query::{self, ClosestPoints};
use parry3d::shape::{Segment, SharedShape};

use crate::kinematics::{Frame, Workspace};
use crate::scene::format::ShapeSpec;
use crate::scene::geometry::{MAX_EXTENT, representable_coordinate};
use crate::scene::keyframes::{Interpolation, JointPath, Keyframes};
use crate::scene::urdf::Motion as JointMotion;
use crate::scene::{CollisionOptions, RobotModel, Scene, Shape};

pub use world::{CollisionWorld, Contents};

/// A shape ready for parry, with its fixed offset in its owner's frame.
#[derive(Clone)]
struct Placed {
    /// Offset from the owner's frame (a link frame, or an obstacle's pose).
    local: Isometry3<f64>,
    /// The same offset as a rotation-matrix frame, for link shapes.
    local_frame: Frame,
    shape: SharedShape,
    /// For a triangle mesh, the capsule (segment, radius) holding it.
    swept: Option<(Segment, f32)>,
}

impl Placed {
    fn new(local: Isometry3<f64>, shape: SharedShape) -> Self {
        let local_frame = Frame::from_parts(local.translation, local.rotation.to_rotation_matrix());
        Placed {
            local,
            local_frame,
            swept: shape.as_trimesh().map(mesh::swept_bound),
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

/// A shape's world placement at one instant: its world AABB at once, its
/// parry pose (a quaternion, costly to take from the kinematics' rotation
/// matrix) only when an exact test needs it.
struct Posed {
    frame: Frame,
    aabb: Aabb,
    pose: Cell<Option<parry3d::math::Pose>>,
}

impl Posed {
    fn new(frame: Frame, shape: &SharedShape) -> Self {
        let (aabb, pose) = match world_aabb(shape, &frame) {
            Some(aabb) => (aabb, None),
            None => {
                let pose = convert::frame(&frame);
                (shape.compute_aabb(&pose), Some(pose))
            }
        };
        Posed {
            frame,
            aabb,
            pose: Cell::new(pose),
        }
    }

    fn pose(&self) -> parry3d::math::Pose {
        self.pose.get().unwrap_or_else(|| {
            let pose = convert::frame(&self.frame);
            self.pose.set(Some(pose));
            pose
        })
    }
}

/// World AABB of a box, ball, capsule or cylinder straight from its f64
/// frame (`None` for other shapes).
fn world_aabb(shape: &SharedShape, frame: &Frame) -> Option<Aabb> {
    let r = frame.rotation.matrix();
    let centre = frame.translation.vector;
    let extent: Vector3<f64> = if let Some(c) = shape.as_cuboid() {
        let h = gjk::to_f64(c.half_extents);
        r.abs() * h
    } else if let Some(b) = shape.as_ball() {
        Vector3::repeat(f64::from(b.radius))
    } else if let Some(c) = shape.as_capsule() {
        // A capsule centred on its frame (Gantry builds them so).
        let half = r * (gjk::to_f64(c.segment.b) - gjk::to_f64(c.segment.a)) / 2.0;
        let centre = centre + r * (gjk::to_f64(c.segment.a) + gjk::to_f64(c.segment.b)) / 2.0;
        let extent = half.abs().add_scalar(f64::from(c.radius));
        return Some(aabb_of(centre - extent, centre + extent));
    } else if let Some(c) = shape.as_cylinder() {
        // Along the local y axis.
        let axis = r.column(1);
        let (h, radius) = (f64::from(c.half_height), f64::from(c.radius));
        axis.map(|a| h * a.abs() + radius * (1.0 - a * a).max(0.0).sqrt())
    } else {
        return None;
    };
    Some(aabb_of(centre - extent, centre + extent))
}

/// An f64 box as a parry AABB, widened by f32 rounding.
fn aabb_of(mins: Vector3<f64>, maxs: Vector3<f64>) -> Aabb {
    let f = |v: Vector3<f64>| parry3d::math::Vector::new(v.x as f32, v.y as f32, v.z as f32);
    Aabb::new(f(mins), f(maxs)).loosened(1e-6)
}

/// World placements of shapes.
type Snapshot = Vec<Posed>;

/// Loads each mesh file once, scaled (and as a convex hull, if asked). A
/// clone shares the same cache: a process reads each mesh once, whichever
/// of the world, the verifier, the sensors or the viewer asks first.
#[derive(Default, Clone)]
pub struct MeshCache {
    meshes: Arc<Mutex<HashMap<MeshKey, SharedShape>>>,
}

/// A mesh file, its scale (as bits) and whether it is taken as its hull.
type MeshKey = (PathBuf, [u64; 3], bool);

impl std::fmt::Debug for MeshCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "MeshCache({} meshes)", self.lock().len())
    }
}

impl MeshCache {
    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<MeshKey, SharedShape>> {
        // A panic while holding the lock leaves whole entries only.
        self.meshes.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The triangle mesh of `file` scaled by `scale` (all sub-meshes
    /// merged), or its convex hull.
    pub fn mesh(
        &mut self,
        file: &std::path::Path,
        scale: &Vector3<f64>,
        convex_hull: bool,
    ) -> Result<SharedShape, String> {
        let key = (
            file.to_path_buf(),
            [scale.x.to_bits(), scale.y.to_bits(), scale.z.to_bits()],
            convex_hull,
        );
        if let Some(shape) = self.lock().get(&key) {
            return Ok(shape.clone());
        }
        let bytes =
            std::fs::read(file).map_err(|e| format!("cannot read mesh {}: {e}", file.display()))?;
        let mut shape = triangle_mesh(&bytes, file, scale)?;
        if convex_hull {
            let vertices = shape.as_trimesh().map_or(&[][..], |m| m.vertices());
            shape = SharedShape::convex_hull(vertices).ok_or_else(|| {
                format!(
                    "mesh {}: its convex hull is degenerate (flat?)",
                    file.display()
                )
            })?;
        }
        self.lock().insert(key, shape.clone());
        Ok(shape)
    }
}

/// The triangle mesh in `bytes` (STL, COLLADA or OBJ, told by `file`'s
/// extension) scaled by `scale`, all sub-meshes merged. Refuses meshes with
/// no triangles, non-finite vertices or faces naming missing vertices.
pub fn triangle_mesh(
    bytes: &[u8],
    file: &std::path::Path,
    scale: &Vector3<f64>,
) -> Result<SharedShape, String> {
    let fail = |what: String| format!("mesh {}: {what}", file.display());
    let extension = file
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    if !matches!(extension.as_deref(), Some("stl" | "dae" | "obj")) {
        return Err(fail(
            "is in no format Gantry reads (STL, COLLADA .dae or OBJ, told by the file's extension)"
                .to_owned(),
        ));
    }
    // mesh-loader 0.1.13 indexes out of bounds on some malformed COLLADA
    // files (found by fuzzing): its panic becomes this file's error.
    let loaded =
        std::panic::catch_unwind(|| mesh_loader::Loader::default().load_from_slice(bytes, file))
            .map_err(|panic| {
                let why = panic
                    .downcast_ref::<String>()
                    .map(String::as_str)
                    .or_else(|| panic.downcast_ref::<&str>().copied())
                    .unwrap_or("no message");
                fail(format!("the mesh reader failed on it ({why})"))
            })?;
    let scene = loaded.map_err(|e| fail(format!("cannot read: {e}")))?;
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for (m, mesh) in scene.meshes.iter().enumerate() {
        let base = vertices.len() as u32;
        if let Some(v) = mesh
            .vertices
            .iter()
            .find(|v| !v.iter().all(|x| x.is_finite()))
        {
            return Err(fail(format!("sub-mesh {m} has a non-finite vertex {v:?}")));
        }
        let far =
            |v: &[f32; 3]| (0..3).any(|k| !representable_coordinate(f64::from(v[k]) * scale[k]));
        if let Some(v) = mesh.vertices.iter().find(|v| far(v)) {
            return Err(fail(format!(
                "sub-mesh {m} has a vertex {v:?} that, scaled by {scale:?}, is over {MAX_EXTENT} m from its origin"
            )));
        }
        let count = mesh.vertices.len() as u32;
        if let Some(f) = mesh.faces.iter().find(|f| f.iter().any(|&i| i >= count)) {
            return Err(fail(format!(
                "sub-mesh {m}: face {f:?} names a vertex beyond its {count}"
            )));
        }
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
        return Err(fail("no triangles".to_owned()));
    }
    SharedShape::trimesh(vertices, triangles)
        .map_err(|e| fail(format!("not a valid triangle mesh: {e:?}")))
}

/// A parry shape for a Gantry shape; cylinders and capsules are along z.
/// With `hulls`, every mesh becomes its convex hull.
pub fn parry_shape(
    shape: &Shape,
    meshes: &mut MeshCache,
    hulls: bool,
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
        Shape::Mesh {
            file,
            scale,
            convex_hull,
        } => (
            meshes.mesh(file, scale, *convex_hull || hulls)?,
            Isometry3::identity(),
        ),
    })
}

/// A scene obstacle as a Gantry shape.
/// The parry shape of an obstacle's shape spec and its fixed offset from
/// the obstacle's pose (meshes as their convex hulls with `hull`), for the
/// dynamics engine's colliders.
pub fn obstacle_collider(
    spec: &ShapeSpec,
    meshes: &mut MeshCache,
    hull: bool,
) -> Result<(SharedShape, Isometry3<f64>), String> {
    parry_shape(&obstacle_shape(spec), meshes, hull)
}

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
        ShapeSpec::Mesh {
            file,
            scale,
            convex_hull,
        } => Shape::Mesh {
            file: file.into(),
            scale: Vector3::from(*scale),
            convex_hull: *convex_hull,
        },
    }
}

/// A robot's collision shapes and the link pairs checked for self-collision.
pub struct RobotCollision {
    /// The robot's scene index, when its own links are among the
    /// obstacles (and must be skipped).
    owner: Option<usize>,
    /// (body index, link name, shape) for every `<collision>` element.
    links: Vec<(usize, String, Placed)>,
    /// Pairs of indices into `links` tested for self-collision.
    self_pairs: Vec<(usize, usize)>,
    /// World pose and AABB of every link shape at the last check, kept so
    /// that checks do not allocate.
    placed: RefCell<Snapshot>,
    /// (distance bound, link shape, obstacle) pairs of the last distance
    /// query.
    candidates: RefCell<Vec<(f64, usize, usize)>>,
    /// Per joint, how far a link shape point it moves can be from its axis
    /// ([`RobotCollision::sweep_bounds`]).
    sweep_bounds: Vec<f64>,
    /// Spheres holding the link shapes ([`RobotCollision::spheres`]).
    spheres: Vec<LinkSphere>,
}

/// A sphere fixed to a link, one of those holding its collision shapes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkSphere {
    /// The link's body index.
    pub body: usize,
    /// Centre in the link frame, m.
    pub center: Vector3<f64>,
    /// Radius, m.
    pub radius: f64,
}

/// Spheres that together hold a link shape `shape` (its own frame),
/// placed at `local` in its link `body`. A ball is its own sphere; a
/// capsule is held by spheres centred along its segment, from end to end
/// ([`spheres_along`]); any other shape by the pieces of its bounding box
/// ([`spheres_holding`]).
fn spheres_of_shape(body: usize, local: &Isometry3<f64>, shape: &SharedShape) -> Vec<LinkSphere> {
    let v = |p: parry3d::math::Vector| Vector3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z));
    let place = |center: Vector3<f64>, radius: f64| LinkSphere {
        body,
        center: (local * Point3::from(center)).coords,
        radius,
    };
    if let Some(ball) = shape.as_ball() {
        vec![place(Vector3::zeros(), f64::from(ball.radius))]
    } else if let Some(capsule) = shape.as_capsule() {
        let (a, b) = (v(capsule.segment.a), v(capsule.segment.b));
        spheres_along(a, b, f64::from(capsule.radius))
            .map(|(c, r)| place(c, r))
            .collect()
    } else {
        let aabb = shape.compute_local_aabb();
        spheres_holding(v(aabb.mins), v(aabb.maxs))
            .map(|(c, r)| place(c, r))
            .collect()
    }
}

/// Spheres (centre, radius) that together hold the capsule of segment
/// `a`–`b` and radius `r`: centres at both ends and evenly between, no
/// more than r/2 apart, so each radius is √(r² + (s/2)²) ≤ 1.031 r for a
/// spacing s. A point of the capsule is within r of its nearest segment
/// point p: beyond an end, p is that end, a centre; else x − p is normal
/// to the segment and p is within s/2 of a centre along it.
fn spheres_along(
    a: Vector3<f64>,
    b: Vector3<f64>,
    r: f64,
) -> impl Iterator<Item = (Vector3<f64>, f64)> {
    let length = (b - a).norm();
    let gaps = ((2.0 * length / r).ceil() as usize).max(1);
    let spacing = length / gaps as f64;
    let radius = (r * r + spacing * spacing / 4.0).sqrt();
    (0..=gaps).map(move |i| (a + (b - a) * (i as f64 / gaps as f64), radius))
}

/// Spheres (centre, radius) that together hold the box `mins`–`maxs`: the
/// box is cut into near-cubic pieces, each held by the sphere through its
/// corners. Pieces are no smaller than the box's thinnest side, an eighth
/// of its longest, or 1 cm (so a box needs at most 512).
fn spheres_holding(
    mins: Vector3<f64>,
    maxs: Vector3<f64>,
) -> impl Iterator<Item = (Vector3<f64>, f64)> {
    let size = maxs - mins;
    let piece = size.min().max(size.max() / 8.0).max(0.01);
    let n = size.map(|e| ((e / piece).ceil() as usize).max(1));
    let step = size.component_div(&n.map(|k| k as f64));
    let radius = step.norm() / 2.0;
    (0..n.z).flat_map(move |k| {
        (0..n.y).flat_map(move |j| {
            (0..n.x).map(move |i| {
                let at = mins
                    + step.component_mul(&Vector3::new(
                        i as f64 + 0.5,
                        j as f64 + 0.5,
                        k as f64 + 0.5,
                    ));
                (at, radius)
            })
        })
    })
}

/// One colliding pair, by name.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Collision {
    /// The robot's link.
    pub link: String,
    /// What it touches: an obstacle, another robot's `robot/link`, or one
    /// of its own links.
    pub other: String,
    /// How deep the shapes overlap, m (`None` where parry has no contact
    /// query for the pair, as between two triangle meshes).
    pub depth: Option<f64>,
}

/// One colliding pair, as indices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Contact {
    /// Link shape `i` touches obstacle `k`.
    Obstacle(usize, usize),
    /// Link shapes `i` and `j` touch.
    SelfPair(usize, usize),
}

/// A lower bound of the distance between two placed shapes when one of
/// them is a mesh, from the capsule around each mesh (a convex shape
/// stands for itself); `f64::INFINITY` once it exceeds `max_distance`.
fn swept_gap(
    pose_a: &parry3d::math::Pose,
    a: &Placed,
    pose_b: &parry3d::math::Pose,
    b: &Placed,
    max_distance: f64,
) -> Option<f64> {
    if a.swept.is_none() && b.swept.is_none() {
        return None;
    }
    let ((core_a, ra), (core_b, rb)) = (core(a), core(b));
    let convex_a = gjk::Convex::new(core_a, pose_a)?;
    let convex_b = gjk::Convex::new(core_b, pose_b)?;
    Some(
        match gjk::separation(&convex_a, &convex_b, max_distance + ra + rb) {
            gjk::Separation::Intersecting => 0.0,
            gjk::Separation::Apart { distance, .. } => (distance - ra - rb).max(0.0),
            gjk::Separation::Beyond => f64::INFINITY,
        },
    )
}

/// The convex core of a placed shape and the radius around it: a mesh's
/// capsule, or a convex shape itself.
fn core(p: &Placed) -> (&dyn parry3d::shape::Shape, f64) {
    match &p.swept {
        Some((segment, radius)) => (segment, f64::from(*radius)),
        None => (p.shape.as_ref(), 0.0),
    }
}

/// Whether two placed shapes touch: world AABBs first, then the capsules
/// around meshes, then a mesh's BVH against a convex shape or another
/// mesh, or the convex test.
fn touching(a: &Posed, placed_a: &Placed, b: &Posed, placed_b: &Placed) -> bool {
    if !a.aabb.intersects(&b.aabb) {
        return false;
    }
    let (pose_a, pose_b) = (a.pose(), b.pose());
    if swept_gap(&pose_a, placed_a, &pose_b, placed_b, 0.0).is_some_and(|gap| gap > 0.0) {
        return false;
    }
    let (shape_a, shape_b) = (&placed_a.shape, &placed_b.shape);
    match (shape_a.as_trimesh(), shape_b.as_trimesh()) {
        (Some(ma), Some(mb)) => mesh::meshes_intersect(ma, &pose_a, mb, &pose_b),
        (Some(m), None) if shape_b.is_convex() => {
            mesh::touching_triangle(m, &pose_a, shape_b.as_ref(), &pose_b).is_some()
        }
        (None, Some(m)) if shape_a.is_convex() => {
            mesh::touching_triangle(m, &pose_b, shape_a.as_ref(), &pose_a).is_some()
        }
        _ => mesh::convex_intersect(&pose_a, shape_a.as_ref(), &pose_b, shape_b.as_ref()),
    }
}

/// The closest points of two placed shapes nearer than `max_distance`
/// (a mesh against a convex shape by branch and bound on its BVH).
fn nearest(
    a: &parry3d::math::Pose,
    shape_a: &SharedShape,
    b: &parry3d::math::Pose,
    shape_b: &SharedShape,
    max_distance: f32,
) -> ClosestPoints {
    match (shape_a.as_trimesh(), shape_b.as_trimesh()) {
        (Some(m), None) if shape_b.is_convex() => {
            mesh::closest_points(m, a, shape_b.as_ref(), b, max_distance)
        }
        (None, Some(m)) if shape_a.is_convex() => {
            match mesh::closest_points(m, b, shape_a.as_ref(), a, max_distance) {
                ClosestPoints::WithinMargin(pb, pa) => ClosestPoints::WithinMargin(pa, pb),
                other => other,
            }
        }
        _ => mesh::convex_closest_points(a, shape_a.as_ref(), b, shape_b.as_ref(), max_distance),
    }
}

/// One obstacle: a scene obstacle on its keyframes, or a link shape of a
/// robot on that robot's joint path.
struct Obstacle {
    name: String,
    placed: Placed,
    motion: Motion,
    /// The scene index of the robot whose link this is.
    owner: Option<usize>,
}

/// How an obstacle moves.
enum Motion {
    /// On keyframes in time.
    Keyframes(Keyframes),
    /// With body `body` of `Obstacles::robots[robot]`.
    Link { robot: usize, body: usize },
}

/// A robot seen by the others: its model and joint path, and scratch for
/// its kinematics.
struct MovingRobot {
    model: RobotModel,
    base: Isometry3<f64>,
    path: JointPath,
    /// Scratch for its kinematics, and its joint positions at the last
    /// time asked for (or where it is pinned).
    workspace: RefCell<(Workspace, Vec<f64>)>,
    /// Whether it stands at the positions in `workspace` whatever the
    /// time ([`Obstacles::pin_robot`]).
    pinned: bool,
}

/// The scene's collidable obstacles and, in a [`CollisionWorld`] of several
/// robots, the robots' links.
pub struct Obstacles {
    items: Vec<Obstacle>,
    /// The scene index of each scene obstacle (the first items).
    scene_indices: Vec<usize>,
    /// The robots whose links are among the items, by scene index.
    robots: Vec<MovingRobot>,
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
    /// The collidable obstacles of a scene (with `known_only`, those the
    /// controllers know of).
    pub(super) fn from_scene(
        scene: &Scene,
        meshes: &mut MeshCache,
        known_only: bool,
    ) -> Result<Self, String> {
        Self::matching(scene, meshes, |o| o.known || !known_only)
    }

    /// The collidable obstacles of a scene that are not free bodies (those
    /// move under the dynamics, not on their keyframes).
    pub(super) fn not_free(scene: &Scene, meshes: &mut MeshCache) -> Result<Self, String> {
        Self::matching(scene, meshes, |o| o.free.is_none())
    }

    fn matching(
        scene: &Scene,
        meshes: &mut MeshCache,
        keep: impl Fn(&crate::scene::SceneObstacle) -> bool,
    ) -> Result<Self, String> {
        let mut items = Vec::new();
        let mut scene_indices = Vec::new();
        for (k, o) in scene
            .obstacles
            .iter()
            .enumerate()
            .filter(|(_, o)| o.collidable && keep(o))
        {
            scene_indices.push(k);
            let (shape, local) = parry_shape(&obstacle_shape(&o.shape), meshes, false)
                .map_err(|e| format!("obstacle `{}`: {e}", o.name))?;
            items.push(Obstacle {
                name: o.name.clone(),
                placed: Placed::new(local, shape),
                motion: Motion::Keyframes(o.motion.clone()),
                owner: None,
            });
        }
        Ok(Obstacles {
            items,
            scene_indices,
            robots: Vec::new(),
            cache: RefCell::new(None),
        })
    }

    /// Adds the links of the scene's robots (their collision models
    /// `robots`, by scene index) as obstacles, each robot standing at its
    /// initial configuration until [`Obstacles::set_robot_path`] moves it.
    /// Each `RobotCollision` then skips its own links.
    pub(super) fn with_robots(mut self, scene: &Scene, robots: &mut [RobotCollision]) -> Self {
        for (r, (spec, collision)) in scene.robots.iter().zip(robots.iter_mut()).enumerate() {
            collision.owner = Some(r);
            for (body, link, placed) in &collision.links {
                self.items.push(Obstacle {
                    name: format!("{}/{link}", spec.name),
                    placed: placed.clone(),
                    motion: Motion::Link {
                        robot: r,
                        body: *body,
                    },
                    owner: Some(r),
                });
            }
            self.robots.push(MovingRobot {
                model: spec.model.clone(),
                base: spec.base,
                path: JointPath::still(&spec.initial),
                workspace: RefCell::new((Workspace::new(&spec.model), spec.initial.clone())),
                pinned: false,
            });
        }
        self
    }

    /// Pins robot `r` (scene index) at `q` for every time, over its path,
    /// until [`Obstacles::unpin_robots`] (a query about a group of robots
    /// at once); no effect unless the robots' links are among the obstacles (a
    /// [`CollisionWorld`] of several robots) or with a `q`
    /// of the wrong length.
    pub fn pin_robot(&mut self, r: usize, q: &[f64]) {
        if let Some(robot) = self.robots.get_mut(r) {
            let (_, pinned) = robot.workspace.get_mut();
            if pinned.len() == q.len() {
                pinned.copy_from_slice(q);
                robot.pinned = true;
                *self.cache.get_mut() = None;
            }
        }
    }

    /// Returns every pinned robot to its path.
    pub fn unpin_robots(&mut self) {
        for robot in &mut self.robots {
            robot.pinned = false;
        }
        *self.cache.get_mut() = None;
    }

    /// Makes robot `r` (scene index) stand at `q` (reusing its path's
    /// buffers); no effect unless the robots' links are among the obstacles (a
    /// [`CollisionWorld`] of several robots).
    pub fn hold_robot(&mut self, r: usize, base: Isometry3<f64>, q: &[f64]) {
        if let Some(robot) = self.robots.get_mut(r) {
            robot.base = base;
            robot.path.hold(q);
            *self.cache.get_mut() = None;
        }
    }

    /// Moves robot `r` (scene index) along `path` (with base pose `base`)
    /// as other robots see it; no effect unless the robots' links are among the obstacles (a
    /// [`CollisionWorld`] of several robots).
    pub fn set_robot_path(&mut self, r: usize, base: Isometry3<f64>, path: JointPath) {
        if let Some(robot) = self.robots.get_mut(r) {
            robot.base = base;
            robot.path = path;
            *self.cache.get_mut() = None;
        }
    }

    /// Puts scene obstacle `k` at `pose` for every time from now on (a free
    /// body where the dynamics left it); no effect if it is not among
    /// these obstacles.
    pub fn place(&mut self, k: usize, pose: Isometry3<f64>) {
        if let Some(i) = self.scene_indices.iter().position(|&s| s == k) {
            self.items[i].motion = Motion::Keyframes(Keyframes::new(
                vec![0.0],
                vec![pose],
                Interpolation::Linear,
                false,
            ));
            *self.cache.get_mut() = None;
        }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// World pose and AABB of every obstacle at time `t`.
    fn at(&self, t: f64) -> std::cell::Ref<'_, Snapshot> {
        let fresh =
            matches!(&*self.cache.borrow(), Some((time, _)) if time.to_bits() == t.to_bits());
        if !fresh {
            for robot in &self.robots {
                let (workspace, q) = &mut *robot.workspace.borrow_mut();
                if !robot.pinned {
                    robot.path.sample_into(t, q);
                }
                workspace
                    .forward(&robot.model, &robot.base, q)
                    .expect("a path as long as the robot's joints");
            }
            let mut cache = self.cache.borrow_mut();
            let mut snapshot = cache.take().map(|(_, s)| s).unwrap_or_default();
            snapshot.clear();
            snapshot.extend(self.items.iter().map(|item| {
                let frame = match &item.motion {
                    Motion::Keyframes(motion) => {
                        let world = motion.sample(t) * item.placed.local;
                        Frame::from_parts(world.translation, world.rotation.to_rotation_matrix())
                    }
                    Motion::Link { robot, body } => {
                        let (workspace, _) = &*self.robots[*robot].workspace.borrow();
                        workspace.frames[*body] * item.placed.local_frame
                    }
                };
                Posed::new(frame, &item.placed.shape)
            }));
            *cache = Some((t, snapshot));
        }
        std::cell::Ref::map(self.cache.borrow(), |c| {
            &c.as_ref().expect("filled above").1
        })
    }

    /// Whether item `k` is a link of the robot `owner` (which then does
    /// not collide with it).
    fn owned_by(&self, k: usize, owner: Option<usize>) -> bool {
        owner.is_some() && self.items[k].owner == owner
    }
}

/// [`RobotCollision::sweep_bounds`] of `model` with link shapes `links`,
/// by the triangle inequality along the chain: the joint origins' offsets
/// down to each link (plus the travel of prismatic joints on the way), then
/// the shape's own bounding sphere.
fn sweep_bounds(model: &RobotModel, links: &[(usize, String, Placed)]) -> Vec<f64> {
    let mut bounds = vec![0.0; model.dof()];
    for (body, _, placed) in links {
        let sphere = placed.shape.compute_local_bounding_sphere();
        let mut reach = placed.local.translation.vector.norm()
            + f64::from(sphere.center().length() + sphere.radius());
        // Up the chain from the shape's link: at each joint, the reach
        // so far is how far the shape can be from that joint's axis.
        let mut at = Some(*body);
        while let Some(b) = at {
            let link = &model.bodies[b];
            if let Some(dof) = link.dof {
                let travel = model.joints[dof].limits;
                bounds[dof] = f64::max(
                    bounds[dof],
                    match link.motion {
                        JointMotion::Prismatic => 1.0,
                        JointMotion::Screw { pitch } => reach + pitch.abs(),
                        _ => reach,
                    },
                );
                if matches!(link.motion, JointMotion::Prismatic) {
                    reach += travel.lower.abs().max(travel.upper.abs());
                }
            }
            reach += link.origin.translation.vector.norm();
            at = link.parent;
        }
    }
    bounds
}

impl RobotCollision {
    /// The collision shapes of `model` (meshes loaded through `meshes`),
    /// with the scene's collision settings for it.
    pub fn new(
        model: &RobotModel,
        options: &CollisionOptions,
        meshes: &mut MeshCache,
    ) -> Result<Self, String> {
        let mut links = Vec::new();
        for (b, body) in model.bodies.iter().enumerate() {
            if options.disabled || options.ignored_links.contains(&body.name) {
                continue;
            }
            for geometry in &body.collisions {
                let (shape, fix) = parry_shape(&geometry.shape, meshes, options.convex_hulls)
                    .map_err(|e| {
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
        let ignored = |a: &str, b: &str| {
            options
                .ignored_pairs
                .iter()
                .any(|[x, y]| (x == a && y == b) || (x == b && y == a))
        };
        let mut self_pairs = Vec::new();
        for i in 0..links.len() {
            for j in i + 1..links.len() {
                if !adjacent(links[i].0, links[j].0) && !ignored(&links[i].1, &links[j].1) {
                    self_pairs.push((i, j));
                }
            }
        }
        let placed = RefCell::new(Vec::with_capacity(links.len()));
        let sweep_bounds = sweep_bounds(model, &links);
        let spheres = links
            .iter()
            .flat_map(|(body, _, shape)| spheres_of_shape(*body, &shape.local, &shape.shape))
            .collect();
        Ok(RobotCollision {
            owner: None,
            links,
            self_pairs,
            placed,
            candidates: RefCell::new(Vec::new()),
            sweep_bounds,
            spheres,
        })
    }

    /// For each joint of the model (by its index in joint vectors), a bound
    /// on how far any point of the link shapes it moves can be from its
    /// axis — so that a joint step Δq moves no shape point further than
    /// Σ_i bound_i |Δq_i| (m per rad for revolute joints, 1 for prismatic
    /// ones; a screw adds its pitch). Worked out once, with the shapes.
    pub fn sweep_bounds(&self) -> &[f64] {
        &self.sweep_bounds
    }

    /// Spheres fixed to the links that together hold every link shape
    /// (a ball itself, a capsule's along its segment, any other shape's
    /// from its bounding box; worked out once): for
    /// checking the robot against geometry held as points or cells.
    pub fn spheres(&self) -> &[LinkSphere] {
        &self.spheres
    }

    /// Calls `visit(body, key, point)` with the world points of the link
    /// shapes reaching below the height `z` (after `ws.forward`): the
    /// contact points of the links with a ground at that height — every
    /// corner below it of a box (a sole rests on four), the lowest point of
    /// any other shape. `key` tells the points apart from step to step:
    /// the same shape's same corner has the same key.
    pub fn points_below(
        &self,
        ws: &Workspace,
        z: f64,
        mut visit: impl FnMut(usize, u32, Vector3<f64>),
    ) {
        /// Keys per shape: eight corners, then the lowest point.
        const PER_SHAPE: u32 = 9;
        for (i, (body, _, placed)) in self.links.iter().enumerate() {
            let frame = ws.frames[*body] * placed.local_frame;
            let below = match world_aabb(&placed.shape, &frame) {
                Some(aabb) => f64::from(aabb.mins.z) < z,
                None => true,
            };
            if !below {
                continue;
            }
            let key = i as u32 * PER_SHAPE;
            if let Some(cuboid) = placed.shape.as_cuboid() {
                // In f64 from the link frame: resting depths to the nm.
                let h = convert::from_vector(cuboid.half_extents);
                for corner in 0..8u32 {
                    let sign = |bit: u32| if corner & bit == 0 { -1.0 } else { 1.0 };
                    let local = nalgebra::Point3::new(h.x * sign(1), h.y * sign(2), h.z * sign(4));
                    let point = (frame * local).coords;
                    if point.z < z {
                        visit(*body, key + corner, point);
                    }
                }
                continue;
            }
            let pose = convert::frame(&frame);
            let down = parry3d::math::Vector::NEG_Z;
            let lowest = if let Some(mesh) = placed.shape.as_trimesh() {
                mesh.vertices()
                    .iter()
                    .map(|v| pose.transform_point(*v))
                    .min_by(|a, b| a.z.total_cmp(&b.z))
            } else {
                placed
                    .shape
                    .as_support_map()
                    .map(|convex| convex.support_point(&pose, down))
            };
            if let Some(point) = lowest.filter(|p| f64::from(p.z) < z) {
                visit(*body, key + 8, convert::from_vector(point));
            }
        }
    }

    /// Calls `visit(body, key, point, push, depth)` for every link shape
    /// that penetrates an obstacle at time `t` (after `ws.forward`): the
    /// deepest point on the link, the unit direction the obstacle pushes it
    /// along and the depth, m. `key` names the (shape, obstacle) pair, the
    /// same from step to step and apart from [`RobotCollision::points_below`]'s.
    pub fn obstacle_contacts(
        &self,
        ws: &Workspace,
        obstacles: &Obstacles,
        t: f64,
        mut visit: impl FnMut(usize, u32, Vector3<f64>, Vector3<f64>, f64),
    ) {
        /// Where the pair keys start (past every ground key).
        const FIRST_KEY: u32 = 1 << 24;
        let links = self.place(ws);
        let others = obstacles.at(t);
        for (i, (body, _, placed)) in self.links.iter().enumerate() {
            for (k, item) in obstacles.items.iter().enumerate() {
                let o_placed = &item.placed;
                if obstacles.owned_by(k, self.owner) || !links[i].aabb.intersects(&others[k].aabb) {
                    continue;
                }
                let (pa, pb) = (links[i].pose(), others[k].pose());
                if let Ok(Some(c)) = query::contact(
                    &pa,
                    placed.shape.as_ref(),
                    &pb,
                    o_placed.shape.as_ref(),
                    0.0,
                ) && c.dist < 0.0
                {
                    let push = -convert::from_vector(c.normal1);
                    let key = FIRST_KEY + (i * obstacles.items.len() + k) as u32;
                    visit(
                        *body,
                        key,
                        convert::from_vector(c.point1),
                        push,
                        -f64::from(c.dist),
                    );
                }
            }
        }
    }

    /// World pose and AABB of every link shape (after `ws.forward`), in the
    /// kept buffer.
    fn place(&self, ws: &Workspace) -> RefMut<'_, Snapshot> {
        let mut placed = self.placed.borrow_mut();
        placed.clear();
        placed.extend(self.links.iter().map(|(body, _, shape)| {
            Posed::new(ws.frames[*body] * shape.local_frame, &shape.shape)
        }));
        placed
    }

    /// Calls `visit` on each colliding pair at the last `ws.forward` and
    /// time `t`, obstacles first (with `obstacles`), then self-collision
    /// (with `itself`), with the two shapes as placed, until it returns
    /// false.
    fn contacts(
        &self,
        ws: &Workspace,
        obstacles: &Obstacles,
        t: f64,
        itself: bool,
        mut visit: impl FnMut(Contact, (&Posed, &Placed), (&Posed, &Placed)) -> bool,
    ) {
        let links = self.place(ws);
        let others = obstacles.at(t);
        for (i, (_, _, placed)) in self.links.iter().enumerate() {
            for (k, item) in obstacles.items.iter().enumerate() {
                if !obstacles.owned_by(k, self.owner)
                    && touching(&links[i], placed, &others[k], &item.placed)
                    && !visit(
                        Contact::Obstacle(i, k),
                        (&links[i], placed),
                        (&others[k], &item.placed),
                    )
                {
                    return;
                }
            }
        }
        for &(i, j) in self.self_pairs.iter().filter(|_| itself) {
            let (a, b) = (&self.links[i].2, &self.links[j].2);
            if touching(&links[i], a, &links[j], b)
                && !visit(Contact::SelfPair(i, j), (&links[i], a), (&links[j], b))
            {
                return;
            }
        }
    }

    /// Whether anything touches at the last `ws.forward` and time `t` (the
    /// planners' check: stops at the first contact, allocates nothing).
    pub fn in_collision(&self, ws: &Workspace, obstacles: &Obstacles, t: f64) -> bool {
        self.any_contact(ws, obstacles, t, true)
    }

    /// Whether a link touches an obstacle at the last `ws.forward` and time
    /// `t`, self-collision left out (allocates nothing).
    pub fn touches_obstacles(&self, ws: &Workspace, obstacles: &Obstacles, t: f64) -> bool {
        self.any_contact(ws, obstacles, t, false)
    }

    fn any_contact(&self, ws: &Workspace, obstacles: &Obstacles, t: f64, itself: bool) -> bool {
        let mut hit = false;
        self.contacts(ws, obstacles, t, itself, |_, _, _| {
            hit = true;
            false
        });
        hit
    }

    /// The colliding pairs at the configuration of the last `ws.forward`
    /// and time `t`, with their penetration depths. With `first_only`,
    /// stops at the first contact.
    pub fn collisions(
        &self,
        ws: &Workspace,
        obstacles: &Obstacles,
        t: f64,
        first_only: bool,
    ) -> Vec<Collision> {
        let mut pairs = Vec::new();
        self.contacts(ws, obstacles, t, true, |contact, (pa, a), (pb, b)| {
            let (link, other) = match contact {
                Contact::Obstacle(i, k) => {
                    (self.links[i].1.clone(), obstacles.items[k].name.clone())
                }
                Contact::SelfPair(i, j) => (self.links[i].1.clone(), self.links[j].1.clone()),
            };
            let depth = match query::contact(
                &pa.pose(),
                a.shape.as_ref(),
                &pb.pose(),
                b.shape.as_ref(),
                0.0,
            ) {
                Ok(Some(c)) => Some(f64::from(-c.dist).max(0.0)),
                _ => None,
            };
            pairs.push(Collision { link, other, depth });
            !first_only
        });
        pairs
    }

    /// The closest (link, obstacle) pair at the last `ws.forward` and time
    /// `t`, or `None` without obstacles or link shapes.
    ///
    /// Cheapest bound first: pairs ranked by the gap between their world
    /// AABBs; the nearest of them by that bound get the tighter bound of the
    /// capsules around meshes and are searched exactly in that order, so the
    /// first exact search usually finds the closest pair and the bounds of
    /// the others then rule them out. Allocates only the names of the pair
    /// it returns.
    pub fn min_distance(&self, ws: &Workspace, obstacles: &Obstacles, t: f64) -> Option<Proximity> {
        let links = self.place(ws);
        let others = obstacles.at(t);
        let mut candidates = self.candidates.borrow_mut();
        candidates.clear();
        for (i, a) in links.iter().enumerate() {
            for (k, b) in others.iter().enumerate() {
                if obstacles.owned_by(k, self.owner) {
                    continue;
                }
                candidates.push((f64::from(aabb_gap(&a.aabb, &b.aabb)), i, k));
            }
        }
        candidates.sort_by(|x, y| x.0.total_cmp(&y.0));
        // The capsule bound for the leading pairs, until the AABB bound of
        // the next is no better than the best capsule bound so far; those
        // pairs first, by that bound.
        let mut promising = f64::INFINITY;
        let mut ranked = 0;
        for candidate in candidates.iter_mut() {
            if candidate.0 >= promising {
                break;
            }
            let (gap, i, k) = *candidate;
            let (pa, pb) = (&links[i].pose(), &others[k].pose());
            let (placed, o_placed) = (&self.links[i].2, &obstacles.items[k].placed);
            let capsule_gap = swept_gap(pa, placed, pb, o_placed, f64::INFINITY).unwrap_or(gap);
            candidate.0 = capsule_gap.max(gap);
            promising = promising.min(candidate.0);
            ranked += 1;
        }
        candidates[..ranked].sort_by(|x, y| x.0.total_cmp(&y.0));
        // (distance, link shape, obstacle, closest points)
        let mut best: Option<(f64, usize, usize, PointPair)> = None;
        for (n, &(lower, i, k)) in candidates.iter().enumerate() {
            let bound = best.as_ref().map_or(f64::from(f32::MAX), |b| b.0);
            if lower >= bound {
                if n < ranked {
                    // The ranked rest are no nearer; on to the unranked.
                    continue;
                }
                break;
            }
            let placed = &self.links[i].2;
            let o_placed = &obstacles.items[k].placed;
            let (pa, pb) = (&links[i].pose(), &others[k].pose());
            // Unranked pairs: the capsule bound now, against the best.
            if n >= ranked
                && swept_gap(pa, placed, pb, o_placed, bound).is_some_and(|gap| gap >= bound)
            {
                continue;
            }
            let found = nearest(pa, &placed.shape, pb, &o_placed.shape, bound as f32);
            let Some((distance, points)) = closest_pair(found, placed, pa, o_placed, pb) else {
                continue;
            };
            if distance < bound {
                best = Some((distance, i, k, points));
            }
        }
        best.map(|(distance, i, k, points)| Proximity {
            distance,
            pair: (self.links[i].1.clone(), obstacles.items[k].name.clone()),
            points,
        })
    }
}

/// Two world points: the closest points of a pair.
type PointPair = (Vector3<f64>, Vector3<f64>);

/// The distance and world closest points of one (link, obstacle) pair from
/// what [`nearest`] found; `None` when it found nothing nearer than asked.
fn closest_pair(
    found: ClosestPoints,
    placed: &Placed,
    pa: &parry3d::math::Pose,
    o_placed: &Placed,
    pb: &parry3d::math::Pose,
) -> Option<(f64, PointPair)> {
    match found {
        ClosestPoints::Intersecting => {
            // Touching or overlapping: the deepest contact points (of a
            // mesh, at the first triangle found touching).
            let triangle = placed.shape.as_trimesh().and_then(|m| {
                mesh::touching_triangle(m, pa, o_placed.shape.as_ref(), pb).map(|t| m.triangle(t))
            });
            let shape_a: &dyn parry3d::shape::Shape = match &triangle {
                Some(t) => t,
                None => placed.shape.as_ref(),
            };
            let points = match query::contact(pa, shape_a, pb, o_placed.shape.as_ref(), 0.0) {
                Ok(Some(c)) => (
                    convert::from_vector(c.point1),
                    convert::from_vector(c.point2),
                ),
                _ => (
                    convert::from_vector(pa.translation),
                    convert::from_vector(pb.translation),
                ),
            };
            Some((0.0, points))
        }
        ClosestPoints::WithinMargin(a, b) => {
            let (a, b) = (convert::from_vector(a), convert::from_vector(b));
            Some(((a - b).norm(), (a, b)))
        }
        ClosestPoints::Disjoint => None,
    }
}
