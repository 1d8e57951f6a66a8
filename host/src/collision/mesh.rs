//! A triangle mesh against a convex shape, by traversing the mesh's BVH
//! (parry's public `Bvh`) with the convex shape as it is placed: a box is
//! tested as an oriented box (separating axes), not as its axis-aligned
//! bound in the mesh frame, which for a large rotated box would cover the
//! whole mesh and visit every triangle. Triangles reached at the leaves get
//! parry's exact triangle–shape tests.

use parry3d::bounding_volume::Aabb;
use parry3d::math::{Mat3, Pose, Vector};
use parry3d::partitioning::TraversalAction;
use parry3d::query::{self, ClosestPoints};
use parry3d::shape::{Shape, TriMesh};

use super::aabb_gap;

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
            if query::intersection_test(&Pose::IDENTITY, &triangle, &relative, shape)
                .is_ok_and(|r| r.intersecting)
            {
                hit = true;
                return TraversalAction::EarlyExit;
            }
        }
        TraversalAction::Continue
    });
    hit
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
    let mut best = max_distance;
    let mut found = ClosestPoints::Disjoint;
    // Branch and bound: a subtree whose bound is no nearer than the best
    // triangle so far cannot hold a nearer one.
    mesh.bvh().traverse(|node| {
        if bound.gap(&node.aabb()) >= best {
            return TraversalAction::Prune;
        }
        if let Some(i) = node.leaf_data() {
            let triangle = mesh.triangle(i);
            match query::closest_points(&Pose::IDENTITY, &triangle, &relative, shape, best) {
                Ok(ClosestPoints::Intersecting) => {
                    found = ClosestPoints::Intersecting;
                    return TraversalAction::EarlyExit;
                }
                Ok(ClosestPoints::WithinMargin(a, b)) => {
                    let distance = a.distance(b);
                    if distance < best {
                        best = distance;
                        found = ClosestPoints::WithinMargin(
                            mesh_pose.transform_point(a),
                            mesh_pose.transform_point(b),
                        );
                    }
                }
                _ => {}
            }
        }
        TraversalAction::Continue
    });
    found
}
