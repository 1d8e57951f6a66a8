//! The distance between two convex shapes by GJK (Gilbert, Johnson and
//! Keerthi 1988), run in f64 over parry's support maps, with the closest
//! point of each simplex found by Ericson's Voronoi-region tests
//! ("Real-Time Collision Detection", §5.1.5–5.1.6).
//!
//! parry 0.31 ships a GJK too, but in f32 with a stopping gap of
//! √(10 ε) ≈ 1e-3 of the distance; on a triangle against a cylinder it can
//! even answer "intersecting" 4.6 mm apart (the regression test
//! `a_triangle_near_a_cylinder_is_not_touching_it`). Here the iteration
//! stops when the lower and upper bounds on the distance agree to 1e-9 of
//! it, when no support point makes progress, or after 128 iterations.

use nalgebra::{Matrix3, Vector3};
use parry3d::math::{Pose, Vector};
use parry3d::shape::{Shape, SupportMap};

/// A convex shape placed in the world, with its support points in f64:
/// triangles and boxes exactly, other shapes through parry's support map.
pub enum Convex<'a> {
    /// One point (a ball's centre).
    Point(Vector3<f64>),
    /// A segment's ends (a capsule's axis).
    Segment([Vector3<f64>; 2]),
    /// A triangle's corners.
    Triangle([Vector3<f64>; 3]),
    /// A box: its rotation (axes as columns), centre and half extents.
    Cuboid {
        /// Axes as columns.
        rotation: Matrix3<f64>,
        /// Centre.
        translation: Vector3<f64>,
        /// Half extents along its axes.
        half: Vector3<f64>,
    },
    /// Any other support-mapped shape at a pose.
    Other {
        /// The shape.
        shape: &'a dyn SupportMap,
        /// Its rotation.
        rotation: Matrix3<f64>,
        /// Its position.
        translation: Vector3<f64>,
    },
}

/// A parry vector in f64.
pub fn to_f64(v: Vector) -> Vector3<f64> {
    Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

impl<'a> Convex<'a> {
    /// `shape` at `pose` as a core and the radius around it: a ball as its
    /// centre, a capsule as its axis (GJK then works on polytopes, which it
    /// solves exactly, instead of curved surfaces), anything else as itself
    /// with radius 0.
    pub fn rounded(shape: &'a dyn Shape, pose: &Pose) -> Option<(Self, f64)> {
        if let Some(ball) = shape.as_ball() {
            return Some((
                Convex::Point(to_f64(pose.translation)),
                f64::from(ball.radius),
            ));
        }
        if let Some(capsule) = shape.as_capsule() {
            let ends =
                [capsule.segment.a, capsule.segment.b].map(|v| to_f64(pose.transform_point(v)));
            return Some((Convex::Segment(ends), f64::from(capsule.radius)));
        }
        Some((Convex::new(shape, pose)?, 0.0))
    }

    /// `shape` at `pose`, if it has a support map.
    pub fn new(shape: &'a dyn Shape, pose: &Pose) -> Option<Self> {
        if let Some(t) = shape.as_triangle() {
            return Some(Convex::Triangle(
                [t.a, t.b, t.c].map(|v| to_f64(pose.transform_point(v))),
            ));
        }
        let m = parry3d::math::Mat3::from_quat(pose.rotation);
        let rotation =
            Matrix3::from_columns(&[to_f64(m.x_axis), to_f64(m.y_axis), to_f64(m.z_axis)]);
        let translation = to_f64(pose.translation);
        if let Some(c) = shape.as_cuboid() {
            return Some(Convex::Cuboid {
                rotation,
                translation,
                half: to_f64(c.half_extents),
            });
        }
        Some(Convex::Other {
            shape: shape.as_support_map()?,
            rotation,
            translation,
        })
    }

    /// A point inside, to start from.
    fn centre(&self) -> Vector3<f64> {
        match self {
            Convex::Point(p) => *p,
            Convex::Segment(p) => (p[0] + p[1]) / 2.0,
            Convex::Triangle(p) => (p[0] + p[1] + p[2]) / 3.0,
            Convex::Cuboid { translation, .. } | Convex::Other { translation, .. } => *translation,
        }
    }

    /// The shape's farthest point in world direction `direction`.
    #[inline]
    fn support(&self, direction: &Vector3<f64>) -> Vector3<f64> {
        match self {
            Convex::Point(p) => *p,
            Convex::Segment([a, b]) => {
                if a.dot(direction) >= b.dot(direction) {
                    *a
                } else {
                    *b
                }
            }
            Convex::Triangle(p) => {
                let d = p.map(|v| v.dot(direction));
                let i = if d[0] >= d[1] && d[0] >= d[2] {
                    0
                } else if d[1] >= d[2] {
                    1
                } else {
                    2
                };
                p[i]
            }
            Convex::Cuboid {
                rotation,
                translation,
                half,
            } => {
                let local = rotation.tr_mul(direction);
                let corner = Vector3::new(
                    half.x.copysign(local.x),
                    half.y.copysign(local.y),
                    half.z.copysign(local.z),
                );
                rotation * corner + translation
            }
            Convex::Other {
                shape,
                rotation,
                translation,
            } => {
                let local = rotation.tr_mul(direction);
                let p = shape.local_support_point(Vector::new(
                    local.x as f32,
                    local.y as f32,
                    local.z as f32,
                ));
                rotation * to_f64(p) + translation
            }
        }
    }
}

/// What GJK found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Separation {
    /// The shapes touch or overlap.
    Intersecting,
    /// They are `distance` apart; `a` and `b` are the closest points.
    Apart {
        /// The distance, m.
        distance: f64,
        /// The closest point on the first shape (world).
        a: Vector3<f64>,
        /// The closest point on the second shape (world).
        b: Vector3<f64>,
    },
    /// They are farther apart than the distance asked about.
    Beyond,
}

/// One simplex vertex: a point of the Minkowski difference A − B and the
/// support points of A and B it came from.
#[derive(Debug, Clone, Copy)]
struct Vertex {
    w: Vector3<f64>,
    a: Vector3<f64>,
    b: Vector3<f64>,
}

/// The separation of rounded shapes: cores `a` and `b` with radii
/// `ra`, `rb` around them (see [`Convex::rounded`]), closest points moved
/// out onto the rounded surfaces; `Beyond` past `max_distance`.
pub fn rounded_separation(
    (a, ra): &(Convex, f64),
    (b, rb): &(Convex, f64),
    max_distance: f64,
) -> Separation {
    let radii = ra + rb;
    match separation(a, b, max_distance + radii) {
        Separation::Apart { distance, .. } if distance <= radii => Separation::Intersecting,
        Separation::Apart { distance, a, b } => {
            let direction = (b - a) / distance;
            Separation::Apart {
                distance: distance - radii,
                a: a + direction * *ra,
                b: b - direction * *rb,
            }
        }
        other => other,
    }
}

/// The separation of `a` and `b`; `Beyond` as soon as they are proved to
/// be farther apart than `max_distance`.
pub fn separation(a: &Convex, b: &Convex, max_distance: f64) -> Separation {
    let start = a.centre() - b.centre();
    let direction = if start.norm_squared() > 1e-24 {
        start
    } else {
        Vector3::x()
    };
    let first = vertex(a, b, &-direction);
    let mut simplex = [first; 4];
    let mut count = 1;
    let mut v = first.w;
    for _ in 0..128 {
        let v2 = v.norm_squared();
        if v2 <= 1e-24 {
            return Separation::Intersecting;
        }
        let next = vertex(a, b, &-v);
        let lower = v.dot(&next.w);
        // v·w / |v| bounds the distance from below.
        if lower > 0.0 && lower * lower > max_distance * max_distance * v2 {
            return Separation::Beyond;
        }
        let repeated = simplex[..count]
            .iter()
            .any(|s| (s.w - next.w).norm_squared() <= 1e-24);
        if v2 - lower <= 1e-9 * v2 || repeated {
            break;
        }
        simplex[count] = next;
        count += 1;
        let Some((closest, kept)) = reduce(&mut simplex, count) else {
            return Separation::Intersecting;
        };
        count = kept;
        if closest.norm_squared() >= v2 {
            // Rounding: no progress is possible.
            break;
        }
        v = closest;
    }
    let (mut pa, mut pb) = (Vector3::zeros(), Vector3::zeros());
    let weights = barycentric(&simplex[..count]);
    for (s, w) in simplex[..count].iter().zip(weights) {
        pa += s.a * w;
        pb += s.b * w;
    }
    Separation::Apart {
        distance: v.norm(),
        a: pa,
        b: pb,
    }
}

/// The Minkowski-difference vertex in direction `direction`.
fn vertex(a: &Convex, b: &Convex, direction: &Vector3<f64>) -> Vertex {
    let (pa, pb) = (a.support(direction), b.support(&-direction));
    Vertex {
        w: pa - pb,
        a: pa,
        b: pb,
    }
}

/// Replaces the simplex by the smallest face holding its point closest to
/// the origin, returning that point and the new vertex count; `None` when
/// the origin is inside the tetrahedron.
fn reduce(simplex: &mut [Vertex; 4], count: usize) -> Option<(Vector3<f64>, usize)> {
    let weights = closest_weights(&simplex[..count])?;
    let mut kept = 0;
    let mut point = Vector3::zeros();
    for i in 0..count {
        if weights[i] > 0.0 {
            point += simplex[i].w * weights[i];
            simplex[kept] = simplex[i];
            kept += 1;
        }
    }
    Some((point, kept))
}

/// The weights of the simplex's point closest to the origin (for the final
/// witness points).
fn barycentric(simplex: &[Vertex]) -> [f64; 4] {
    closest_weights(simplex).unwrap_or([1.0, 0.0, 0.0, 0.0])
}

/// Barycentric weights (zero for unused vertices) of the point of the
/// simplex nearest the origin; `None` for a tetrahedron holding the origin.
fn closest_weights(simplex: &[Vertex]) -> Option<[f64; 4]> {
    Some(match simplex {
        [_] => [1.0, 0.0, 0.0, 0.0],
        [p, q] => {
            let [u, v] = segment(&p.w, &q.w);
            [u, v, 0.0, 0.0]
        }
        [p, q, r] => {
            let [u, v, w] = triangle(&p.w, &q.w, &r.w);
            [u, v, w, 0.0]
        }
        [p, q, r, s] => tetrahedron(&p.w, &q.w, &r.w, &s.w)?,
        _ => [1.0, 0.0, 0.0, 0.0],
    })
}

/// Weights of the point of segment ab nearest the origin.
fn segment(a: &Vector3<f64>, b: &Vector3<f64>) -> [f64; 2] {
    let ab = b - a;
    let length2 = ab.norm_squared();
    if length2 <= 0.0 {
        return [1.0, 0.0];
    }
    let t = (-a.dot(&ab) / length2).clamp(0.0, 1.0);
    [1.0 - t, t]
}

/// Weights of the point of triangle abc nearest the origin (Ericson's
/// `ClosestPtPointTriangle`).
fn triangle(a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>) -> [f64; 3] {
    let (ab, ac) = (b - a, c - a);
    let (d1, d2) = (-ab.dot(a), -ac.dot(a));
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let (d3, d4) = (-ab.dot(b), -ac.dot(b));
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [1.0 - v, v, 0.0];
    }
    let (d5, d6) = (-ab.dot(c), -ac.dot(c));
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [1.0 - w, 0.0, w];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [0.0, 1.0 - w, w];
    }
    let sum = va + vb + vc;
    if sum <= 0.0 {
        // Degenerate (collinear) triangle: its best edge.
        return best_edge(a, b, c);
    }
    let (v, w) = (vb / sum, vc / sum);
    [1.0 - v - w, v, w]
}

/// The nearest of a degenerate triangle's three edges.
fn best_edge(a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>) -> [f64; 3] {
    let candidates = [
        ([0, 1], segment(a, b)),
        ([0, 2], segment(a, c)),
        ([1, 2], segment(b, c)),
    ];
    let points = [a, b, c];
    let mut best = ([1.0, 0.0, 0.0], f64::INFINITY);
    for (ends, [u, v]) in candidates {
        let p = points[ends[0]] * u + points[ends[1]] * v;
        if p.norm_squared() < best.1 {
            let mut w = [0.0; 3];
            w[ends[0]] = u;
            w[ends[1]] = v;
            best = (w, p.norm_squared());
        }
    }
    best.0
}

/// Weights of the point of tetrahedron abcd nearest the origin, `None` when
/// it holds the origin (Ericson's `ClosestPtPointTetrahedron`).
fn tetrahedron(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    c: &Vector3<f64>,
    d: &Vector3<f64>,
) -> Option<[f64; 4]> {
    // Each face, with the vertex it leaves out.
    let faces = [
        ([0, 1, 2], 3),
        ([0, 2, 3], 1),
        ([0, 3, 1], 2),
        ([1, 3, 2], 0),
    ];
    let points = [a, b, c, d];
    let mut best: Option<([f64; 4], f64)> = None;
    let mut outside_any = false;
    for (face, opposite) in faces {
        let [i, j, k] = face.map(|f| points[f]);
        let normal = (j - i).cross(&(k - i));
        let origin_side = -i.dot(&normal);
        let opposite_side = (points[opposite] - i).dot(&normal);
        // A flat tetrahedron (its height over this face a rounding error of
        // its size) holds no volume, so nothing is inside it: every face is
        // tried. Deciding by the sign of that rounding error once called
        // shapes millimetres apart intersecting.
        let size = (points[opposite] - i).norm() * normal.norm();
        let flat = opposite_side.abs() <= 1e-9 * size;
        // The origin beyond this face (or a flat tetrahedron): try the face.
        let outside = flat || origin_side * opposite_side < 0.0;
        if !outside {
            continue;
        }
        outside_any = true;
        let [u, v, w] = triangle(i, j, k);
        let p = i * u + j * v + k * w;
        let mut weights = [0.0; 4];
        weights[face[0]] = u;
        weights[face[1]] = v;
        weights[face[2]] = w;
        if best.is_none_or(|(_, d2)| p.norm_squared() < d2) {
            best = Some((weights, p.norm_squared()));
        }
    }
    if !outside_any {
        return None;
    }
    best.map(|(w, _)| w)
}
