//! A triangle mesh against a convex shape, by traversing the mesh's BVH
//! (parry's public `Bvh`) with the convex shape as it is placed: a box is
//! tested as an oriented box (separating axes), not as its axis-aligned
//! bound in the mesh frame, which for a large rotated box would cover the
//! whole mesh and visit every triangle. Triangles reached at the leaves get
//! parry's exact triangle–shape tests.

use nalgebra::Vector3;
use parry3d::bounding_volume::Aabb;
use parry3d::math::{Mat3, Pose, Vector};
use parry3d::partitioning::{BvhLeafCost, TraversalAction};
use parry3d::query::{self, ClosestPoints};
use parry3d::shape::{Shape, TriMesh, Triangle};

use super::{aabb_gap, gjk};

/// A convex shape's extent in the mesh frame, for tests against BVH nodes.
enum Bound {
    /// An oriented box: centre, axes (columns) and their absolute values,
    /// half extents.
    Oriented {
        center: Vector,
        axes: Mat3,
        abs_axes: Mat3,
        half: Vector,
    },
    /// Any other convex shape, by its AABB in the mesh frame.
    Aligned(Aabb),
}

impl Bound {
    fn new(shape: &dyn Shape, pose: &Pose) -> Self {
        match shape.as_cuboid() {
            Some(cuboid) => {
                let axes = Mat3::from_quat(pose.rotation);
                Bound::Oriented {
                    center: pose.translation,
                    abs_axes: Mat3::from_cols(
                        axes.x_axis.abs(),
                        axes.y_axis.abs(),
                        axes.z_axis.abs(),
                    ),
                    axes,
                    half: cuboid.half_extents,
                }
            }
            None => Bound::Aligned(shape.compute_aabb(pose)),
        }
    }

    /// A lower bound of the distance between `node` and the shape: the
    /// largest separation along the six face normals of the two boxes (0
    /// when no face normal separates them).
    fn gap(&self, node: &Aabb) -> f32 {
        match self {
            Bound::Aligned(aabb) => aabb_gap(aabb, node),
            Bound::Oriented {
                center,
                axes,
                abs_axes,
                half,
            } => {
                let extent = node.half_extents();
                let offset = *center - node.center();
                // Along the node's axes: the box's projected radius is |A| h.
                let along_node = offset.abs() - extent - *abs_axes * *half;
                // Along the box's axes: the node's projected radius is |A|ᵀ e.
                let along_box =
                    (axes.transpose() * offset).abs() - *half - abs_axes.transpose() * extent;
                along_node.max(along_box).max_element().max(0.0)
            }
        }
    }
}

/// Whether `mesh` at `mesh_pose` touches the convex `shape` at `pose`.
pub fn intersects(mesh: &TriMesh, mesh_pose: &Pose, shape: &dyn Shape, pose: &Pose) -> bool {
    let relative = mesh_pose.inverse() * *pose;
    let bound = Bound::new(shape, &relative);
    let mut hit = false;
    mesh.bvh().traverse(|node| {
        if bound.gap(&node.aabb()) > 0.0 {
            return TraversalAction::Prune;
        }
        if let Some(i) = node.leaf_data() {
            let triangle = mesh.triangle(i);
            if convex_intersect(&Pose::IDENTITY, &triangle, &relative, shape) {
                hit = true;
                return TraversalAction::EarlyExit;
            }
        }
        TraversalAction::Continue
    });
    hit
}

/// Whether two triangle meshes touch: a simultaneous traversal of their
/// BVHs, each node of `b` tested as an oriented box against the nodes of
/// `a`, then triangle pairs.
pub fn meshes_intersect(a: &TriMesh, pose_a: &Pose, b: &TriMesh, pose_b: &Pose) -> bool {
    let relative = pose_a.inverse() * *pose_b;
    let axes = Mat3::from_quat(relative.rotation);
    let abs_axes = Mat3::from_cols(axes.x_axis.abs(), axes.y_axis.abs(), axes.z_axis.abs());
    let mut pairs = a.bvh().leaf_pairs(b.bvh(), |node_a, node_b| {
        let aabb = node_b.aabb();
        let bound = Bound::Oriented {
            center: relative.transform_point(aabb.center()),
            axes,
            abs_axes,
            half: aabb.half_extents(),
        };
        bound.gap(&node_a.aabb()) <= 0.0
    });
    pairs.any(|(i, j)| {
        let [p, q, r] = triangle_points(&a.triangle(i), &Pose::IDENTITY);
        triangles_intersect([p, q, r], triangle_points(&b.triangle(j), &relative))
    })
}

/// A triangle's corners placed by `pose`, in f64.
fn triangle_points(t: &Triangle, pose: &Pose) -> [Vector3<f64>; 3] {
    [t.a, t.b, t.c].map(|v| {
        let w = pose.transform_point(v);
        Vector3::new(f64::from(w.x), f64::from(w.y), f64::from(w.z))
    })
}

/// Whether two triangles touch, by separating axes in f64: the two normals,
/// the nine edge–edge cross products, and for coplanar triangles the six
/// in-plane edge normals. (parry 0.31 sends triangle pairs to GJK, which
/// reports thin triangles 5 mm apart as intersecting; see the regression
/// test `thin_triangles_five_millimetres_apart_do_not_touch`.)
pub fn triangles_intersect(a: [Vector3<f64>; 3], b: [Vector3<f64>; 3]) -> bool {
    let edges = |t: &[Vector3<f64>; 3]| [t[1] - t[0], t[2] - t[1], t[0] - t[2]];
    let (ea, eb) = (edges(&a), edges(&b));
    let (na, nb) = (ea[0].cross(&ea[1]), eb[0].cross(&eb[1]));
    let separates = |axis: Vector3<f64>| {
        let scale = axis.norm();
        if scale < 1e-18 {
            return false;
        }
        let project = |t: &[Vector3<f64>; 3]| {
            let d = t.map(|p| p.dot(&axis));
            (d[0].min(d[1]).min(d[2]), d[0].max(d[1]).max(d[2]))
        };
        let ((a_lo, a_hi), (b_lo, b_hi)) = (project(&a), project(&b));
        a_hi < b_lo || b_hi < a_lo
    };
    if separates(na) || separates(nb) {
        return false;
    }
    let mut coplanar = true;
    for x in &ea {
        for y in &eb {
            let axis = x.cross(y);
            coplanar &= axis.norm_squared() <= 1e-24 * x.norm_squared() * y.norm_squared();
            if separates(axis) {
                return false;
            }
        }
    }
    let parallel = na.cross(&nb).norm_squared() <= 1e-24 * na.norm_squared() * nb.norm_squared();
    if coplanar || parallel {
        // Same plane (the normal tests did not separate them): in-plane axes.
        for e in ea.iter().chain(&eb) {
            if separates(na.cross(e)) {
                return false;
            }
        }
    }
    true
}

/// The closest points between `mesh` at `mesh_pose` and the convex `shape`
/// at `pose`, in world coordinates, if they are nearer than `max_distance`;
/// `Intersecting` when they touch.
pub fn closest_points(
    mesh: &TriMesh,
    mesh_pose: &Pose,
    shape: &dyn Shape,
    pose: &Pose,
    max_distance: f32,
) -> ClosestPoints {
    let relative = mesh_pose.inverse() * *pose;
    let bound = Bound::new(shape, &relative);
    // Branch and bound, nearer child first: a subtree whose bound is no
    // nearer than the best triangle so far cannot hold a nearer one.
    let best = mesh.bvh().find_best(
        max_distance,
        |node, _| bound.gap(&node.aabb()),
        |i, best| {
            let triangle = mesh.triangle(i);
            let found = convex_closest_points(&Pose::IDENTITY, &triangle, &relative, shape, best);
            (!matches!(found, ClosestPoints::Disjoint)).then_some(Candidate(found))
        },
    );
    match best {
        Some((_, Candidate(ClosestPoints::WithinMargin(a, b)))) => {
            ClosestPoints::WithinMargin(mesh_pose.transform_point(a), mesh_pose.transform_point(b))
        }
        Some((_, Candidate(found))) => found,
        None => ClosestPoints::Disjoint,
    }
}

/// A triangle's closest points to the shape, ranked by their distance.
struct Candidate(ClosestPoints);

impl BvhLeafCost for Candidate {
    fn cost(&self) -> f32 {
        match self.0 {
            ClosestPoints::WithinMargin(a, b) => a.distance(b),
            _ => 0.0,
        }
    }
}

/// The closest points of two convex shapes, in world coordinates, if
/// nearer than `max_distance`: by Gantry's f64 GJK ([`super::gjk`]) for
/// every pair of support-mapped shapes without a ball, by parry otherwise.
/// (parry 0.31's dedicated triangle–cuboid routine can return a pair that
/// is not the closest, see `parry_triangle_cuboid_closest_points_are_not_trusted`,
/// and its f32 GJK stops within ~1e-3 of the distance.)
pub fn convex_closest_points(
    pose_a: &Pose,
    a: &dyn Shape,
    pose_b: &Pose,
    b: &dyn Shape,
    max_distance: f32,
) -> ClosestPoints {
    let balls = a.as_ball().is_some() || b.as_ball().is_some();
    match (a.as_support_map(), b.as_support_map()) {
        (Some(sa), Some(sb)) if !balls => {
            let (placed_a, placed_b) = (gjk::Placed::new(sa, pose_a), gjk::Placed::new(sb, pose_b));
            match gjk::separation(&placed_a, &placed_b, f64::from(max_distance)) {
                gjk::Separation::Intersecting => ClosestPoints::Intersecting,
                gjk::Separation::Apart { distance, a, b }
                    if distance <= f64::from(max_distance) =>
                {
                    let point =
                        |p: nalgebra::Vector3<f64>| Vector::new(p.x as f32, p.y as f32, p.z as f32);
                    ClosestPoints::WithinMargin(point(a), point(b))
                }
                _ => ClosestPoints::Disjoint,
            }
        }
        _ => query::closest_points(pose_a, a, pose_b, b, max_distance)
            .unwrap_or(ClosestPoints::Disjoint),
    }
}

/// Whether two convex shapes touch. Balls, and boxes against boxes and
/// triangles, take parry's dedicated tests; triangle pairs the separating
/// axes of [`triangles_intersect`]; every other pair Gantry's f64 GJK.
/// (parry 0.31's GJK reports thin triangles millimetres from a cylinder or
/// another triangle as touching: found against coal on the Talos arm and
/// the Panda.)
pub fn convex_intersect(pose_a: &Pose, a: &dyn Shape, pose_b: &Pose, b: &dyn Shape) -> bool {
    let polytope = |s: &dyn Shape| s.as_cuboid().is_some() || s.as_triangle().is_some();
    let boxes = a.as_cuboid().is_some() || b.as_cuboid().is_some();
    let dedicated =
        a.as_ball().is_some() || b.as_ball().is_some() || (boxes && polytope(a) && polytope(b));
    if let (Some(ta), Some(tb)) = (a.as_triangle(), b.as_triangle()) {
        return triangles_intersect(triangle_points(ta, pose_a), triangle_points(tb, pose_b));
    }
    match (a.as_support_map(), b.as_support_map()) {
        (Some(sa), Some(sb)) if !dedicated => {
            let (placed_a, placed_b) = (gjk::Placed::new(sa, pose_a), gjk::Placed::new(sb, pose_b));
            match gjk::separation(&placed_a, &placed_b, 0.0) {
                gjk::Separation::Intersecting => true,
                gjk::Separation::Apart { distance, .. } => distance <= 1e-9,
                gjk::Separation::Beyond => false,
            }
        }
        _ => query::intersection_test(pose_a, a, pose_b, b).is_ok_and(|r| r.intersecting),
    }
}
