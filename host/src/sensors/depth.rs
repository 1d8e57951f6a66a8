//! Depth cameras (V-REP's vision sensors, depth only) by ray casting.
//!
//! The camera looks along its frame's +z, x to the right of the image and
//! y down (the optical-frame convention). A pixel's value is the depth of
//! the first surface along its ray, measured along +z (not along the ray),
//! in metres; `f32::INFINITY` where nothing lies within [near, far].
//!
//! Speed: shapes, not pixels, are the outer loop. Each shape is moved into
//! the camera frame once, its bounding sphere projected to a pixel
//! rectangle, and only the rays of that rectangle are tested against it,
//! in closed form in the shape's own frame (for a perspective camera the
//! ray origin there is the same for every pixel). Thin bands of image
//! rows are dealt to the threads round-robin.

use nalgebra::{Isometry3, Point3, Vector3};

use super::raycast::{RayScene, Target, bounding_radius, f32s, intersect};
use crate::scene::sensors::{DepthCamera, Projection};

/// A depth image, row-major from the top-left pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Depth per pixel, m (`f32::INFINITY`: nothing seen).
    pub depth: Vec<f32>,
}

/// One shape moved into the camera frame for a frame.
struct Prepared<'a> {
    target: &'a Target,
    /// Camera-to-shape rotation, rows.
    rotation: [[f32; 3]; 3],
    /// The camera origin in the shape frame.
    origin: [f32; 3],
    /// Pixel rectangle [u0, u1) × [v0, v1) its rays may hit.
    columns: (usize, usize),
    rows: (usize, usize),
}

impl DepthCamera {
    /// Focal lengths and centre (pixels) for perspective, or metres per
    /// pixel for orthographic.
    fn scale(&self) -> f64 {
        match self.projection {
            Projection::Perspective { fov_y } => self.height as f64 / 2.0 / (fov_y / 2.0).tan(),
            Projection::Orthographic { height } => height / self.height as f64,
        }
    }

    /// The camera-frame ray of pixel (u, v): origin and direction with
    /// direction z = 1 (so that the ray parameter is the depth).
    pub fn pixel_ray(&self, u: usize, v: usize) -> ([f64; 3], [f64; 3]) {
        let (cx, cy) = (self.width as f64 / 2.0, self.height as f64 / 2.0);
        let (x, y) = (u as f64 + 0.5 - cx, v as f64 + 0.5 - cy);
        match self.projection {
            Projection::Perspective { .. } => {
                let f = self.scale();
                ([0.0; 3], [x / f, y / f, 1.0])
            }
            Projection::Orthographic { .. } => {
                let s = self.scale();
                ([x * s, y * s, 0.0], [0.0, 0.0, 1.0])
            }
        }
    }

    /// The pixel rectangle a sphere (camera frame) may cover, clipped to
    /// the image; `None` when it is wholly out of the depth range.
    fn footprint(&self, c: Vector3<f64>, r: f64) -> Option<((usize, usize), (usize, usize))> {
        if c.z + r < self.near || c.z - r > self.far {
            return None;
        }
        let (w, h) = (self.width as f64, self.height as f64);
        let (cx, cy) = (w / 2.0, h / 2.0);
        let (u0, u1, v0, v1) = match self.projection {
            Projection::Perspective { .. } => {
                let zmin = c.z - r;
                if zmin <= 1e-9 {
                    (0.0, w, 0.0, h)
                } else {
                    // The projection of the sphere's bounding cube holds
                    // the sphere's.
                    let f = self.scale();
                    let (mut u0, mut u1, mut v0, mut v1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
                    for (dx, dy, dz) in [
                        (-r, -r, -r),
                        (r, r, -r),
                        (-r, r, -r),
                        (r, -r, -r),
                        (-r, -r, r),
                        (r, r, r),
                        (-r, r, r),
                        (r, -r, r),
                    ] {
                        let (x, y, z) = (c.x + dx, c.y + dy, c.z + dz);
                        let (u, v) = (cx + f * x / z, cy + f * y / z);
                        (u0, u1, v0, v1) = (u0.min(u), u1.max(u), v0.min(v), v1.max(v));
                    }
                    (u0, u1, v0, v1)
                }
            }
            Projection::Orthographic { .. } => {
                let s = self.scale();
                (
                    cx + (c.x - r) / s,
                    cx + (c.x + r) / s,
                    cy + (c.y - r) / s,
                    cy + (c.y + r) / s,
                )
            }
        };
        let clip = |a: f64, b: f64, n: f64| {
            let (a, b) = (a.floor().clamp(0.0, n), (b.ceil() + 1.0).clamp(0.0, n));
            (a as usize, b as usize)
        };
        let (columns, rows) = (clip(u0, u1, w), clip(v0, v1, h));
        (columns.0 < columns.1 && rows.0 < rows.1).then_some((columns, rows))
    }

    /// Renders the depth image of `scene` seen from `pose` (the camera
    /// frame in the world) into `out`, on `threads` threads (at least 1).
    pub fn render(
        &self,
        pose: &Isometry3<f64>,
        scene: &RayScene,
        threads: usize,
        out: &mut DepthImage,
    ) {
        out.width = self.width;
        out.height = self.height;
        out.depth.clear();
        out.depth.resize(self.width * self.height, f32::INFINITY);
        let to_camera = pose.inverse();
        let prepared: Vec<Prepared<'_>> = scene
            .shapes
            .iter()
            .filter_map(|s| {
                let in_camera = to_camera * s.pose;
                let c = in_camera.translation.vector;
                let (columns, rows) = self.footprint(c, f64::from(bounding_radius(&s.target)))?;
                let back = in_camera.inverse();
                let m = back.rotation.to_rotation_matrix();
                let m = m.matrix();
                let rotation = [0, 1, 2].map(|r| [0, 1, 2].map(|k| m[(r, k)] as f32));
                Some(Prepared {
                    target: &s.target,
                    rotation,
                    origin: f32s(&back.translation.vector),
                    columns,
                    rows,
                })
            })
            .collect();
        // Thin bands dealt round-robin, so that each thread gets rows from
        // the whole image (robots rarely fill it evenly).
        let threads = threads.clamp(1, self.height.max(1));
        let band = self.height.div_ceil(threads * 8).max(1);
        let mut work: Vec<Vec<(usize, &mut [f32])>> = (0..threads).map(|_| Vec::new()).collect();
        for (k, rows) in out.depth.chunks_mut(band * self.width).enumerate() {
            work[k % threads].push((k * band, rows));
        }
        let prepared = &prepared;
        std::thread::scope(|scope| {
            let mut jobs = work.into_iter();
            let own = jobs.next().unwrap_or_default();
            for job in jobs {
                scope.spawn(move || {
                    for (first, rows) in job {
                        self.render_rows(first, rows, prepared);
                    }
                });
            }
            for (first, rows) in own {
                self.render_rows(first, rows, prepared);
            }
        });
    }

    /// Renders image rows `first..` into `rows` (whole rows).
    fn render_rows(&self, first: usize, rows: &mut [f32], prepared: &[Prepared<'_>]) {
        let last = first + rows.len() / self.width;
        let (near, far) = (self.near as f32, self.far as f32);
        let (cx, cy) = (self.width as f32 / 2.0, self.height as f32 / 2.0);
        let scale = self.scale() as f32;
        let perspective = matches!(self.projection, Projection::Perspective { .. });
        for p in prepared {
            let (v0, v1) = (p.rows.0.max(first), p.rows.1.min(last));
            let r = &p.rotation;
            let turn = |x: f32, y: f32, z: f32| {
                [
                    r[0][0] * x + r[0][1] * y + r[0][2] * z,
                    r[1][0] * x + r[1][1] * y + r[1][2] * z,
                    r[2][0] * x + r[2][1] * y + r[2][2] * z,
                ]
            };
            // Orthographic rays all share a direction.
            let axis = turn(0.0, 0.0, 1.0);
            for v in v0..v1 {
                let y = v as f32 + 0.5 - cy;
                let row = &mut rows[(v - first) * self.width..(v - first + 1) * self.width];
                for (u, pixel) in row
                    .iter_mut()
                    .enumerate()
                    .take(p.columns.1)
                    .skip(p.columns.0)
                {
                    let x = u as f32 + 0.5 - cx;
                    let (o, d) = if perspective {
                        (p.origin, turn(x / scale, y / scale, 1.0))
                    } else {
                        let o = turn(x * scale, y * scale, 0.0);
                        (
                            [o[0] + p.origin[0], o[1] + p.origin[1], o[2] + p.origin[2]],
                            axis,
                        )
                    };
                    if let Some(t) = intersect(p.target, o, d, (*pixel).min(far))
                        && t >= near
                        && t < *pixel
                    {
                        *pixel = t;
                    }
                }
            }
        }
    }
}

impl DepthImage {
    /// An empty image (filled by [`DepthCamera::render`]).
    pub fn new() -> Self {
        DepthImage {
            width: 0,
            height: 0,
            depth: Vec::new(),
        }
    }

    /// The world points of every pixel that saw something (camera at
    /// `pose`), row by row.
    pub fn point_cloud(&self, camera: &DepthCamera, pose: &Isometry3<f64>) -> Vec<Vector3<f64>> {
        let mut points = Vec::new();
        for v in 0..self.height {
            for u in 0..self.width {
                let depth = f64::from(self.depth[v * self.width + u]);
                if depth.is_finite() {
                    let (o, d) = camera.pixel_ray(u, v);
                    let p = Point3::new(
                        o[0] + d[0] * depth,
                        o[1] + d[1] * depth,
                        o[2] + d[2] * depth,
                    );
                    points.push((pose * p).coords);
                }
            }
        }
        points
    }
}

impl Default for DepthImage {
    fn default() -> Self {
        DepthImage::new()
    }
}
