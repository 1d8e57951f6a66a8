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
use parry3d::shape::{Segment, Shape, TriMesh, Triangle};

use super::{aabb_gap, gjk};

/// A convex shape's extent in the mesh frame, for tests against BVH nodes.
enum Bound {
    /// An oriented box.
    Oriented {
        /// Its centre.
        center: Vector,
        /// Its axes (columns).
        axes: Mat3,
        /// The transposed axes (rows), to project on them.
        axes_t: Mat3,
        /// |axes|ᵀ, to project a node's extents on its axes.
        abs_axes_t: Mat3,
        /// Its half extents along its axes.
        half: Vector,
        /// Its radius along the mesh frame's axes, |axes| half.
        radius: Vector,
    },
    /// Any other convex shape, by its AABB in the mesh frame.
    Aligned(Aabb),
}

impl Bound {
    fn new(shape: &dyn Shape, pose: &Pose) -> Self {
        match shape.as_cuboid() {
            Some(cuboid) => {
                let axes = Mat3::from_quat(pose.rotation);
                let abs_axes =
                    Mat3::from_cols(axes.x_axis.abs(), axes.y_axis.abs(), axes.z_axis.abs());
                let half = cuboid.half_extents;
                Bound::Oriented {
                    center: pose.translation,
                    axes,
                    axes_t: axes.transpose(),
                    abs_axes_t: abs_axes.transpose(),
                    half,
                    radius: abs_axes * half,
                }
            }
            None => Bound::Aligned(shape.compute_aabb(pose)),
        }
    }

    /// What the box's face planes tell of the distance between a triangle
    /// (corners in the mesh frame) and the shape.
    fn face_test(&self, corners: &[Vector; 3]) -> FaceTest {
        let Bound::Oriented {
            center, axes, half, ..
        } = self
        else {
            return FaceTest::AtLeast(0.0);
        };
        let center = gjk::to_f64(*center);
        let axes = [0, 1, 2].map(|k| gjk::to_f64(axes.col(k)));
        let half = gjk::to_f64(*half);
        let local = corners.map(|c| {
            let d = gjk::to_f64(c) - center;
            Vector3::new(d.dot(&axes[0]), d.dot(&axes[1]), d.dot(&axes[2]))
        });
        let mut gap = 0.0_f64;
        for k in 0..3 {
            for side in [1.0, -1.0] {
                // Heights over the plane of face (k, side), outward.
                let heights = local.map(|p| side * p[k] - half[k]);
                let nearest = if heights[0] <= heights[1] { 0 } else { 1 };
                let nearest = if heights[2] < heights[nearest] {
                    2
                } else {
                    nearest
                };
                let height = heights[nearest];
                if height <= 0.0 {
                    continue;
                }
                // The whole triangle is beyond the plane; with its nearest
                // corner over the face, that corner's height is the distance.
                let corner = local[nearest];
                if (0..3).all(|j| j == k || corner[j].abs() <= half[j]) {
                    let mut foot = corner;
                    foot[k] = side * half[k];
                    let world = |p: Vector3<f64>| {
                        to_f32(center + axes[0] * p.x + axes[1] * p.y + axes[2] * p.z)
                    };
                    return FaceTest::Exact(height, world(corner), world(foot));
                }
                gap = gap.max(height);
            }
        }
        FaceTest::AtLeast(gap)
    }

    /// A lower bound of the distance between `node` and the shape: the
    /// largest separation along the six face normals of the two boxes (0
    /// when no face normal separates them).
    #[inline]
    fn gap(&self, node: &Aabb) -> f32 {
        match self {
            Bound::Aligned(aabb) => aabb_gap(aabb, node),
            Bound::Oriented {
                center,
                axes_t,
                abs_axes_t,
                half,
                radius,
                ..
            } => {
                let extent = node.half_extents();
                let offset = *center - node.center();
                let along_node = offset.abs() - extent - *radius;
                let along_box = (*axes_t * offset).abs() - *half - *abs_axes_t * extent;
                along_node.max(along_box).max_element().max(0.0)
            }
        }
    }
}

/// See [`Bound::face_test`].
enum FaceTest {
    /// The distance and the closest points (triangle, shape; mesh frame):
    /// the triangle lies wholly beyond a face plane of the box with its
    /// corner nearest that plane over the face — the common case of a
    /// tessellated surface near a box face, which then needs no GJK.
    Exact(f64, Vector, Vector),
    /// A lower bound of the distance: the largest height of the triangle
    /// over a face plane (0 when none separates, or the shape is no box).
    AtLeast(f64),
}

/// The first triangle of `mesh` at `mesh_pose` found touching the convex
/// `shape` at `pose`, if any.
pub fn touching_triangle(
    mesh: &TriMesh,
    mesh_pose: &Pose,
    shape: &dyn Shape,
    pose: &Pose,
) -> Option<u32> {
    let relative = mesh_pose.inverse() * *pose;
    let bound = Bound::new(shape, &relative);
    let mut hit = None;
    mesh.bvh().traverse(|node| {
        if bound.gap(&node.aabb()) > 0.0 {
            return TraversalAction::Prune;
        }
        if let Some(i) = node.leaf_data()
            && convex_intersect(&Pose::IDENTITY, &mesh.triangle(i), &relative, shape)
        {
            hit = Some(i);
            return TraversalAction::EarlyExit;
        }
        TraversalAction::Continue
    });
    hit
}

/// A capsule holding every vertex of a mesh, in the mesh's frame: along
/// the vertices' principal axis, as short and thin as that axis allows. A
/// cheap first test before a mesh's BVH: shapes farther from this capsule
/// than nothing cannot touch the mesh, and the distance to it bounds the
/// distance to the mesh from below.
pub fn swept_bound(mesh: &TriMesh) -> (Segment, f32) {
    let points: Vec<Vector3<f64>> = mesh
        .vertices()
        .iter()
        .map(|v| Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z)))
        .collect();
    let n = points.len().max(1) as f64;
    let centre = points.iter().sum::<Vector3<f64>>() / n;
    let covariance = points
        .iter()
        .map(|p| (p - centre) * (p - centre).transpose())
        .sum::<nalgebra::Matrix3<f64>>();
    let eigen = covariance.symmetric_eigen();
    let axis = eigen
        .eigenvectors
        .column(eigen.eigenvalues.imax())
        .into_owned();
    let along = |p: &Vector3<f64>| (p - centre).dot(&axis);
    let radial = |p: &Vector3<f64>| ((p - centre) - axis * along(p)).norm();
    let radius = points.iter().map(radial).fold(0.0, f64::max);
    // Each vertex is inside if the segment reaches within √(r² − ρ²) of it.
    let reach = |p: &Vector3<f64>| (radius * radius - radial(p).powi(2)).max(0.0).sqrt();
    let start = points
        .iter()
        .map(|p| along(p) + reach(p))
        .fold(f64::INFINITY, f64::min);
    let end = points
        .iter()
        .map(|p| along(p) - reach(p))
        .fold(f64::NEG_INFINITY, f64::max);
    let (start, end, radius) = if start <= end {
        (start, end, radius)
    } else {
        // Shorter than it is wide: a ball about the middle.
        let middle = (start + end) / 2.0;
        let c = centre + axis * middle;
        let r = points.iter().map(|p| (p - c).norm()).fold(0.0, f64::max);
        (middle, middle, r)
    };
    let point = |t: f64| {
        let p = centre + axis * t;
        Vector::new(p.x as f32, p.y as f32, p.z as f32)
    };
    // Rounding to f32 must not leave a vertex outside.
    (
        Segment::new(point(start), point(end)),
        (radius * (1.0 + 1e-6) + 1e-6) as f32,
    )
}

/// Whether two triangle meshes touch: a simultaneous traversal of their
/// BVHs, each node of `b` tested as an oriented box against the nodes of
/// `a`, then triangle pairs.
pub fn meshes_intersect(a: &TriMesh, pose_a: &Pose, b: &TriMesh, pose_b: &Pose) -> bool {
    let relative = pose_a.inverse() * *pose_b;
    let axes = Mat3::from_quat(relative.rotation);
    let abs_axes = Mat3::from_cols(axes.x_axis.abs(), axes.y_axis.abs(), axes.z_axis.abs());
    // |R| padded against rounding, as Gottschalk et al. do for OBB trees.
    let padded = Mat3::from_cols(
        abs_axes.x_axis + Vector::splat(1e-6),
        abs_axes.y_axis + Vector::splat(1e-6),
        abs_axes.z_axis + Vector::splat(1e-6),
    );
    let mut pairs = a.bvh().leaf_pairs(b.bvh(), |node_a, node_b| {
        let (box_a, box_b) = (node_a.aabb(), node_b.aabb());
        boxes_overlap(
            box_a.half_extents(),
            relative.transform_point(box_b.center()) - box_a.center(),
            &axes,
            &padded,
            box_b.half_extents(),
        )
    });
    pairs.any(|(i, j)| {
        let [p, q, r] = triangle_points(&a.triangle(i), &Pose::IDENTITY);
        triangles_intersect([p, q, r], triangle_points(&b.triangle(j), &relative))
    })
}

/// The 15-axis separating-axis test of two boxes (Gottschalk, Lin and
/// Manocha 1996): box A axis-aligned with half extents `a`, box B at offset
/// `t` with axes `r` (columns), `abs_r` = |r| padded, half extents `b`.
fn boxes_overlap(a: Vector, t: Vector, r: &Mat3, abs_r: &Mat3, b: Vector) -> bool {
    let col = |m: &Mat3, j: usize| m.col(j);
    // R[i][j] = component i of B's axis j.
    let (ra, rb) = (
        |i: usize, j: usize| col(abs_r, j)[i],
        |i: usize, j: usize| col(r, j)[i],
    );
    for i in 0..3 {
        let extent = b.x * ra(i, 0) + b.y * ra(i, 1) + b.z * ra(i, 2);
        if t[i].abs() > a[i] + extent {
            return false;
        }
    }
    for j in 0..3 {
        let extent = a.x * ra(0, j) + a.y * ra(1, j) + a.z * ra(2, j);
        if col(r, j).dot(t).abs() > extent + b[j] {
            return false;
        }
    }
    for i in 0..3 {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        for j in 0..3 {
            let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
            let extent_a = a[i1] * ra(i2, j) + a[i2] * ra(i1, j);
            let extent_b = b[j1] * ra(i, j2) + b[j2] * ra(i, j1);
            let distance = (t[i2] * rb(i1, j) - t[i1] * rb(i2, j)).abs();
            if distance > extent_a + extent_b {
                return false;
            }
        }
    }
    true
}

/// A triangle's corners placed by `pose`, in f64.
fn triangle_points(t: &Triangle, pose: &Pose) -> [Vector3<f64>; 3] {
    [t.a, t.b, t.c].map(|v| gjk::to_f64(pose.transform_point(v)))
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
    let Some(other) = gjk::Convex::rounded(shape, &relative) else {
        return query::closest_points(mesh_pose, mesh, pose, shape, max_distance)
            .unwrap_or(ClosestPoints::Disjoint);
    };
    // Branch and bound, nearer child first: a subtree whose bound is no
    // nearer than the best triangle so far cannot hold a nearer one.
    let best = mesh.bvh().find_best(
        max_distance,
        |node, _| bound.gap(&node.aabb()),
        |i, best| {
            let t = mesh.triangle(i);
            let corners = [t.a, t.b, t.c];
            match bound.face_test(&corners) {
                FaceTest::Exact(distance, a, b) => {
                    return (distance < f64::from(best))
                        .then_some(Candidate(ClosestPoints::WithinMargin(a, b)));
                }
                FaceTest::AtLeast(gap) if gap >= f64::from(best) => return None,
                FaceTest::AtLeast(_) => {}
            }
            let triangle = (gjk::Convex::Triangle([t.a, t.b, t.c].map(gjk::to_f64)), 0.0);
            match gjk::rounded_separation(&triangle, &other, f64::from(best)) {
                gjk::Separation::Intersecting => Some(Candidate(ClosestPoints::Intersecting)),
                gjk::Separation::Apart { distance, a, b } if distance < f64::from(best) => {
                    Some(Candidate(ClosestPoints::WithinMargin(to_f32(a), to_f32(b))))
                }
                _ => None,
            }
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

/// An f64 point in f32.
fn to_f32(p: Vector3<f64>) -> Vector {
    Vector::new(p.x as f32, p.y as f32, p.z as f32)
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
/// nearer than `max_distance`, by Gantry's f64 GJK ([`super::gjk`]) on
/// their cores (balls as points, capsules as segments) for every pair of
/// support-mapped shapes, by parry otherwise. (parry 0.31's dedicated
/// triangle–cuboid routine can return a pair that is not the closest, see
/// `parry_triangle_cuboid_closest_points_are_not_trusted`, and its f32 GJK
/// stops within ~1e-3 of the distance.)
pub fn convex_closest_points(
    pose_a: &Pose,
    a: &dyn Shape,
    pose_b: &Pose,
    b: &dyn Shape,
    max_distance: f32,
) -> ClosestPoints {
    match (
        gjk::Convex::rounded(a, pose_a),
        gjk::Convex::rounded(b, pose_b),
    ) {
        (Some(convex_a), Some(convex_b)) => {
            match gjk::rounded_separation(&convex_a, &convex_b, f64::from(max_distance)) {
                gjk::Separation::Intersecting => ClosestPoints::Intersecting,
                gjk::Separation::Apart { distance, a, b }
                    if distance <= f64::from(max_distance) =>
                {
                    ClosestPoints::WithinMargin(to_f32(a), to_f32(b))
                }
                _ => ClosestPoints::Disjoint,
            }
        }
        _ => query::closest_points(pose_a, a, pose_b, b, max_distance)
            .unwrap_or(ClosestPoints::Disjoint),
    }
}

/// Whether two convex shapes touch: boxes against boxes and triangles by
/// parry's separating-axis tests, triangle pairs by [`triangles_intersect`],
/// every other pair by Gantry's f64 GJK on their cores. (parry 0.31's GJK
/// reports thin triangles millimetres from a cylinder or another triangle
/// as touching: found against coal on the Talos arm and the Panda.)
pub fn convex_intersect(pose_a: &Pose, a: &dyn Shape, pose_b: &Pose, b: &dyn Shape) -> bool {
    let polytope = |s: &dyn Shape| s.as_cuboid().is_some() || s.as_triangle().is_some();
    if let (Some(ta), Some(tb)) = (a.as_triangle(), b.as_triangle()) {
        return triangles_intersect(triangle_points(ta, pose_a), triangle_points(tb, pose_b));
    }
    let boxes = a.as_cuboid().is_some() || b.as_cuboid().is_some();
    if boxes && polytope(a) && polytope(b) {
        return query::intersection_test(pose_a, a, pose_b, b).is_ok_and(|r| r.intersecting);
    }
    match (
        gjk::Convex::rounded(a, pose_a),
        gjk::Convex::rounded(b, pose_b),
    ) {
        (Some(convex_a), Some(convex_b)) => {
            match gjk::rounded_separation(&convex_a, &convex_b, 0.0) {
                gjk::Separation::Intersecting => true,
                gjk::Separation::Apart { distance, .. } => distance <= 1e-9,
                gjk::Separation::Beyond => false,
            }
        }
        _ => query::intersection_test(pose_a, a, pose_b, b).is_ok_and(|r| r.intersecting),
    }
}
