//! A 2.5-D elevation map that integrates depth images, and its segmentation
//! into horizontal patches — the mapping module of humanoid motion
//! generation in a world of stairs (Cipriano et al., RAS 2023).
//!
//! Each cell of a horizontal grid holds the height of the top surface seen
//! over it (or none yet). An image raises a cell to the highest point its
//! pixels put there; a cell whose surface an image's rays pass through —
//! the camera sees past the point just under the cell's top — is cleared
//! first (the visibility check: an obstacle that moved or vanished leaves
//! no stale height). The check projects each cell's top into the image
//! rather than walking rays, which tells the same for the rays through
//! the cells' centres.
//!
//! [`ElevationMap::patches`] grows regions of flat cells (every neighbour
//! within a tolerance) whose heights agree, and fits each a plane: its
//! height, extent and normal. A foot stands on a patch when every cell
//! under its sole belongs to it ([`Patches::under`]).
//!
//! The camera model is [`Pinhole`]'s (Gantry's depth cameras).

use nalgebra::{Isometry3, Matrix3, Point3, Vector2, Vector3};

use crate::occupancy::Pinhole;

/// A cell no image has seen.
const UNSEEN: f32 = f32::NAN;

/// How far under a cell's top the visibility check looks, in cells: a
/// ray that passes this point went through the surface the cell holds.
const UNDER_TOP: f64 = 1.0;

/// How much farther than the checked point a ray must reach to clear it,
/// in cells (rays that graze the top do not clear it).
const PAST_POINT: f64 = 1.5;

/// The greatest share of unseen cells in a rectangle whose highest
/// terrain [`Patches::max_height_in`] still gives.
const UNSEEN_SHARE: f64 = 0.5;

/// Seen neighbours (of eight) an unseen cell at a step's edge needs to
/// take their highest height (two unseen cells side by side each have
/// seven).
const EDGE_GAP_SEEN: usize = 6;

/// An elevation grid over an axis-aligned rectangle of the ground.
#[derive(Debug, Clone)]
pub struct ElevationMap {
    /// The rectangle's lowest corner, m.
    min: Vector2<f64>,
    /// Cell edge, m.
    resolution: f64,
    /// Cells along x and y.
    dims: [usize; 2],
    /// Heights seen, m, only between these (points above are taken for
    /// overhangs or the robot's own body, not for ground).
    z_range: [f64; 2],
    /// Top height per cell (NaN: not seen), x fastest.
    heights: Vec<f32>,
    /// This image's highest point per cell (−∞: none).
    seen: Vec<f32>,
    /// Cells this image put a point in, to merge and reset them.
    touched: Vec<u32>,
}

impl ElevationMap {
    /// An unseen map from `min` to `max` (x, y) with cells of `resolution`
    /// m, holding heights between `z_range[0]` and `z_range[1]`.
    pub fn new(min: Vector2<f64>, max: Vector2<f64>, resolution: f64, z_range: [f64; 2]) -> Self {
        let dims = [0, 1].map(|a| (((max[a] - min[a]) / resolution).ceil() as usize).max(1));
        let n = dims[0] * dims[1];
        ElevationMap {
            min,
            resolution,
            dims,
            z_range,
            heights: vec![UNSEEN; n],
            seen: vec![f32::NEG_INFINITY; n],
            touched: Vec::with_capacity(n),
        }
    }

    /// Cell edge, m.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Cells along x and y.
    pub fn dims(&self) -> [usize; 2] {
        self.dims
    }

    /// The cell holding the ground point (x, y), if in the map.
    pub fn index(&self, p: &Vector2<f64>) -> Option<[usize; 2]> {
        let c = [0, 1].map(|a| ((p[a] - self.min[a]) / self.resolution).floor());
        (0..2)
            .all(|a| c[a] >= 0.0 && (c[a] as usize) < self.dims[a])
            .then(|| c.map(|v| v as usize))
    }

    /// The centre of cell `c`, m.
    pub fn center(&self, c: [usize; 2]) -> Vector2<f64> {
        Vector2::new(
            self.min.x + (c[0] as f64 + 0.5) * self.resolution,
            self.min.y + (c[1] as f64 + 0.5) * self.resolution,
        )
    }

    /// The height seen over cell `c`, if any.
    pub fn height(&self, c: [usize; 2]) -> Option<f64> {
        let h = self.heights[c[1] * self.dims[0] + c[0]];
        (!h.is_nan()).then_some(h as f64)
    }

    /// The height seen over the ground point (x, y), if any.
    pub fn height_at(&self, p: &Vector2<f64>) -> Option<f64> {
        self.index(p).and_then(|c| self.height(c))
    }

    /// Cells seen so far.
    pub fn seen_cells(&self) -> usize {
        self.heights.iter().filter(|h| !h.is_nan()).count()
    }

    /// Every seen cell as (centre x, centre y, height).
    pub fn cells(&self) -> impl Iterator<Item = Vector3<f64>> + '_ {
        self.heights
            .iter()
            .enumerate()
            .filter(|(_, h)| !h.is_nan())
            .map(|(i, &h)| {
                let c = self.center([i % self.dims[0], i / self.dims[0]]);
                Vector3::new(c.x, c.y, h as f64)
            })
    }

    /// Sets the height of every cell whose centre `inside` holds (what the
    /// robot knows without seeing it: the ground under its own feet).
    pub fn set_height_where(&mut self, height: f64, inside: impl Fn(&Vector2<f64>) -> bool) {
        let (lo, hi) = (
            self.center([0, 0]),
            self.center([self.dims[0] - 1, self.dims[1] - 1]),
        );
        self.set_height_over(&lo, &hi, height, inside);
    }

    /// [`ElevationMap::set_height_where`] for the cells the rectangle
    /// `lo`–`hi` touches only (the part on the map).
    pub fn set_height_over(
        &mut self,
        lo: &Vector2<f64>,
        hi: &Vector2<f64>,
        height: f64,
        inside: impl Fn(&Vector2<f64>) -> bool,
    ) {
        let [i0, i1, j0, j1] = touched(self.min, self.resolution, lo, hi);
        let last = [self.dims[0] as i64 - 1, self.dims[1] as i64 - 1];
        for j in j0.max(0)..=j1.min(last[1]) {
            for i in i0.max(0)..=i1.min(last[0]) {
                let c = [i as usize, j as usize];
                if inside(&self.center(c)) {
                    self.heights[c[1] * self.dims[0] + c[0]] = height as f32;
                }
            }
        }
    }

    /// Integrates one depth image taken from `pose` (the camera's optical
    /// frame in the world): depths along the optical axis, row-major, `inf`
    /// where nothing is in view; depths beyond `range` are not trusted.
    /// Points `keep` refuses (the robot's own body) are left out (their
    /// rays still clear the cells they pass before them).
    ///
    /// Cells whose top the rays pass through are cleared, then every cell
    /// takes the highest point this image puts in it if higher than what
    /// it holds.
    pub fn integrate(
        &mut self,
        camera: &Pinhole,
        pose: &Isometry3<f64>,
        depth: &[f32],
        range: f64,
        keep: impl Fn(&Vector3<f64>) -> bool,
    ) {
        assert_eq!(
            depth.len(),
            camera.width * camera.height,
            "depth image size"
        );
        let f = camera.focal();
        let rotation = *pose.rotation.to_rotation_matrix().matrix();
        let origin = pose.translation.vector;
        self.clear_passed(camera, f, &rotation, &origin, depth, range);
        // The image's points, highest per cell.
        for v in 0..camera.height {
            for u in 0..camera.width {
                let d = depth[v * camera.width + u] as f64;
                if !(d.is_finite() && d <= range) {
                    continue;
                }
                let p = origin + rotation * (camera.direction_at(f, u, v) * d);
                if p.z < self.z_range[0] || p.z > self.z_range[1] || !keep(&p) {
                    continue;
                }
                if let Some(c) = self.index(&p.xy()) {
                    let i = c[1] * self.dims[0] + c[0];
                    if self.seen[i] == f32::NEG_INFINITY {
                        self.touched.push(i as u32);
                    }
                    self.seen[i] = self.seen[i].max(p.z as f32);
                }
            }
        }
        for &i in &self.touched {
            let i = i as usize;
            let h = self.heights[i];
            if h.is_nan() || self.seen[i] > h {
                self.heights[i] = self.seen[i];
            }
            self.seen[i] = f32::NEG_INFINITY;
        }
        self.touched.clear();
    }

    /// The visibility check of [`ElevationMap::integrate`]: clears every
    /// cell in view whose point just under its top lies on a ray that goes
    /// on past it.
    fn clear_passed(
        &mut self,
        camera: &Pinhole,
        f: f64,
        rotation: &Matrix3<f64>,
        origin: &Vector3<f64>,
        depth: &[f32],
        range: f64,
    ) {
        let Some((lo, hi)) = self.cells_in_view(camera, f, rotation, origin, range) else {
            return;
        };
        let to_camera = rotation.transpose();
        let (cx, cy) = (camera.width as f64 / 2.0, camera.height as f64 / 2.0);
        let under = UNDER_TOP * self.resolution;
        let past = PAST_POINT * self.resolution;
        for j in lo[1]..=hi[1] {
            for i in lo[0]..=hi[0] {
                let k = j * self.dims[0] + i;
                let h = self.heights[k];
                if h.is_nan() {
                    continue;
                }
                let c = self.center([i, j]);
                let p = to_camera * (Vector3::new(c.x, c.y, h as f64 - under) - origin);
                if p.z <= 0.0 || p.z > range {
                    continue;
                }
                let u = (p.x / p.z * f + cx).floor();
                let v = (p.y / p.z * f + cy).floor();
                if u < 0.0 || v < 0.0 || u >= camera.width as f64 || v >= camera.height as f64 {
                    continue;
                }
                let d = depth[v as usize * camera.width + u as usize] as f64;
                let reach = if d.is_finite() { d.min(range) } else { range };
                if reach > p.z + past {
                    self.heights[k] = UNSEEN;
                }
            }
        }
    }

    /// The cells under the camera's view out to `range` (the bounding
    /// rectangle of its frustum), if any.
    fn cells_in_view(
        &self,
        camera: &Pinhole,
        f: f64,
        rotation: &Matrix3<f64>,
        origin: &Vector3<f64>,
        range: f64,
    ) -> Option<([usize; 2], [usize; 2])> {
        let (w, h) = (camera.width as f64 / 2.0, camera.height as f64 / 2.0);
        let mut lo = origin.xy();
        let mut hi = origin.xy();
        for (x, y) in [(-w, -h), (w, -h), (-w, h), (w, h)] {
            let corner = origin + rotation * (Vector3::new(x / f, y / f, 1.0) * range);
            lo = lo.inf(&corner.xy());
            hi = hi.sup(&corner.xy());
        }
        let cell = |p: Vector2<f64>| {
            [0, 1].map(|a| ((p[a] - self.min[a]) / self.resolution).floor() as i64)
        };
        let (a, b) = (cell(lo), cell(hi));
        let last = [self.dims[0] as i64 - 1, self.dims[1] as i64 - 1];
        if (0..2).any(|k| b[k] < 0 || a[k] > last[k]) {
            return None;
        }
        Some((
            [0, 1].map(|k| a[k].max(0) as usize),
            [0, 1].map(|k| b[k].min(last[k]) as usize),
        ))
    }

    /// The map's horizontal patches: regions of flat cells (every one of
    /// the 8 neighbours seen and within `settings.step` in height; single
    /// unseen cells between two seen ones filled first) whose heights join
    /// within `settings.step`, of at least
    /// `settings.min_area`, tilted at most `settings.max_tilt`.
    pub fn patches(&self, settings: &PatchSettings) -> Patches {
        let [nx, ny] = self.dims;
        let step = settings.step as f32;
        let heights = self.filled(step);
        let flat: Vec<bool> = (0..nx * ny)
            .map(|k| {
                let (i, j) = (k % nx, k / nx);
                let h = heights[k];
                !h.is_nan()
                    && i > 0
                    && j > 0
                    && i + 1 < nx
                    && j + 1 < ny
                    && NEIGHBOURS.iter().all(|&(di, dj)| {
                        let n = heights[(j as i64 + dj) as usize * nx + (i as i64 + di) as usize];
                        (n - h).abs() <= step
                    })
            })
            .collect();
        let mut labels = vec![NO_PATCH; nx * ny];
        let mut patches = Vec::new();
        let mut region = Vec::new();
        for seed in 0..nx * ny {
            if !flat[seed] || labels[seed] != NO_PATCH {
                continue;
            }
            // Flood the region from the seed (labels mark the visited).
            let label = patches.len() as u32;
            region.clear();
            region.push(seed);
            labels[seed] = label;
            let mut next = 0;
            while next < region.len() {
                let k = region[next];
                next += 1;
                let (i, j) = (k % nx, k / nx);
                for &(di, dj) in &NEIGHBOURS[..4] {
                    let n = (j as i64 + dj) as usize * nx + (i as i64 + di) as usize;
                    if flat[n] && labels[n] == NO_PATCH && (heights[n] - heights[k]).abs() <= step {
                        labels[n] = label;
                        region.push(n);
                    }
                }
            }
            let patch = self.fit(&heights, &region);
            if patch.area >= settings.min_area && patch.tilt() <= settings.max_tilt {
                patches.push(patch);
            } else {
                for &k in &region {
                    labels[k] = REJECTED;
                }
            }
        }
        for l in &mut labels {
            if *l == REJECTED {
                *l = NO_PATCH;
            }
        }
        Patches {
            min: self.min,
            resolution: self.resolution,
            dims: self.dims,
            heights,
            labels,
            patches,
        }
    }

    /// The heights with single-cell gaps filled: an unseen cell between
    /// two seen opposite neighbours within `step` of each other takes their
    /// mean (far from the camera, the pixels' footprints on the ground
    /// leave such gaps between them); one with at least [`EDGE_GAP_SEEN`]
    /// of its eight neighbours seen but not flat (at a step's edge, where a
    /// pixel can see past the edge) takes the highest of them, so no swing
    /// passes lower over it.
    fn filled(&self, step: f32) -> Vec<f32> {
        let [nx, ny] = self.dims;
        let mut heights = self.heights.clone();
        for j in 1..ny.saturating_sub(1) {
            for i in 1..nx.saturating_sub(1) {
                let k = j * nx + i;
                if !self.heights[k].is_nan() {
                    continue;
                }
                let at = |(di, dj): (i64, i64)| {
                    self.heights[(j as i64 + dj) as usize * nx + (i as i64 + di) as usize]
                };
                // Opposite pairs: NEIGHBOURS holds them side by side.
                let flat = NEIGHBOURS.chunks(2).find_map(|pair| {
                    let (a, b) = (at(pair[0]), at(pair[1]));
                    ((a - b).abs() <= step).then_some((a + b) / 2.0)
                });
                heights[k] = flat.unwrap_or_else(|| {
                    let seen = NEIGHBOURS.iter().map(|&n| at(n)).filter(|h| !h.is_nan());
                    let (count, top) =
                        seen.fold((0, f32::NEG_INFINITY), |(c, m), h| (c + 1, m.max(h)));
                    if count >= EDGE_GAP_SEEN {
                        top
                    } else {
                        f32::NAN
                    }
                });
            }
        }
        heights
    }

    /// The least-squares plane z = a x + b y + c through a region's cells.
    fn fit(&self, heights: &[f32], region: &[usize]) -> Patch {
        let nx = self.dims[0];
        let mut lo = Vector2::repeat(f64::INFINITY);
        let mut hi = Vector2::repeat(f64::NEG_INFINITY);
        let mut mean = Vector3::zeros();
        for &k in region {
            let c = self.center([k % nx, k / nx]);
            lo = lo.inf(&c);
            hi = hi.sup(&c);
            mean += Vector3::new(c.x, c.y, heights[k] as f64);
        }
        let n = region.len() as f64;
        mean /= n;
        // Normal equations of the centred fit.
        let mut a = nalgebra::Matrix2::zeros();
        let mut b = Vector2::zeros();
        for &k in region {
            let c = self.center([k % nx, k / nx]);
            let d = Vector3::new(c.x, c.y, heights[k] as f64) - mean;
            a += d.xy() * d.xy().transpose();
            b += d.xy() * d.z;
        }
        let slope = a.try_inverse().map_or(Vector2::zeros(), |inv| inv * b);
        let half = self.resolution / 2.0;
        Patch {
            height: mean.z,
            center: Point3::from(mean),
            normal: Vector3::new(-slope.x, -slope.y, 1.0).normalize(),
            min: lo - Vector2::repeat(half),
            max: hi + Vector2::repeat(half),
            area: n * self.resolution * self.resolution,
            cells: region.len(),
        }
    }
}

/// The cells of a grid from `min` with cells of `resolution` that the
/// rectangle `lo`–`hi` touches: first and last along x, then along y
/// (unclipped: they may lie off the grid).
fn touched(min: Vector2<f64>, resolution: f64, lo: &Vector2<f64>, hi: &Vector2<f64>) -> [i64; 4] {
    let cell = |x: f64, a: usize| ((x - min[a]) / resolution).floor() as i64;
    [cell(lo.x, 0), cell(hi.x, 0), cell(lo.y, 1), cell(hi.y, 1)]
}

/// `span` ([`touched`]) when wholly on a grid of `dims` cells.
fn within(span: [i64; 4], dims: [usize; 2]) -> Option<[i64; 4]> {
    let [i0, i1, j0, j1] = span;
    (i0 >= 0 && j0 >= 0 && i1 < dims[0] as i64 && j1 < dims[1] as i64).then_some(span)
}

/// The 4 edge neighbours of a cell, then the 4 corner ones, each beside
/// its opposite.
const NEIGHBOURS: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (-1, -1),
    (1, -1),
    (-1, 1),
];

/// A cell in no patch.
const NO_PATCH: u32 = u32::MAX;

/// A cell of a region too small or tilted to be a patch (while segmenting).
const REJECTED: u32 = u32::MAX - 1;

/// What makes a region of the map a horizontal patch.
#[derive(Debug, Clone, Copy)]
pub struct PatchSettings {
    /// Height difference between neighbouring cells of one patch, m.
    pub step: f64,
    /// Least area, m².
    pub min_area: f64,
    /// Greatest tilt of the fitted plane, rad.
    pub max_tilt: f64,
}

impl Default for PatchSettings {
    fn default() -> Self {
        PatchSettings {
            step: 0.005,
            min_area: 0.01,
            max_tilt: 0.05,
        }
    }
}

/// A horizontal patch of the map.
#[derive(Debug, Clone, PartialEq)]
pub struct Patch {
    /// Mean height of its cells, m.
    pub height: f64,
    /// Mean of its cells' centres and heights.
    pub center: Point3<f64>,
    /// Unit normal of the least-squares plane through its cells (up).
    pub normal: Vector3<f64>,
    /// Its bounding rectangle's lowest corner (cell edges), m.
    pub min: Vector2<f64>,
    /// Its bounding rectangle's highest corner (cell edges), m.
    pub max: Vector2<f64>,
    /// Area of its cells, m².
    pub area: f64,
    /// Cells in it.
    pub cells: usize,
}

impl Patch {
    /// The angle between its normal and the vertical, rad.
    pub fn tilt(&self) -> f64 {
        self.normal.z.clamp(-1.0, 1.0).acos()
    }
}

/// The horizontal patches of an [`ElevationMap`] and which cell is in
/// which.
#[derive(Debug, Clone)]
pub struct Patches {
    min: Vector2<f64>,
    resolution: f64,
    dims: [usize; 2],
    /// The map's heights, single-cell gaps filled (NaN: unseen), x fastest.
    heights: Vec<f32>,
    /// Patch index per cell ([`NO_PATCH`]: none), x fastest.
    labels: Vec<u32>,
    /// The patches.
    pub patches: Vec<Patch>,
}

impl Patches {
    /// The map's cell edge, m.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// The patch holding the ground point (x, y), if any.
    pub fn at(&self, p: &Vector2<f64>) -> Option<usize> {
        let c = [0, 1].map(|a| ((p[a] - self.min[a]) / self.resolution).floor());
        if (0..2).any(|a| c[a] < 0.0 || c[a] as usize >= self.dims[a]) {
            return None;
        }
        let l = self.labels[c[1] as usize * self.dims[0] + c[0] as usize];
        (l != NO_PATCH).then_some(l as usize)
    }

    /// The one patch every cell under the convex polygon `corners` (a
    /// sole, in order round it) belongs to, if there is one: R1, the foot
    /// wholly on a single horizontal patch. Cells touched by the polygon
    /// count, not only those it covers.
    pub fn under(&self, corners: &[Vector2<f64>]) -> Option<usize> {
        let mut lo = Vector2::repeat(f64::INFINITY);
        let mut hi = Vector2::repeat(f64::NEG_INFINITY);
        for c in corners {
            lo = lo.inf(c);
            hi = hi.sup(c);
        }
        let [i0, i1, j0, j1] = within(touched(self.min, self.resolution, &lo, &hi), self.dims)?;
        let r = self.resolution;
        let mut found = None;
        for j in j0..=j1 {
            for i in i0..=i1 {
                let (x, y) = (self.min.x + i as f64 * r, self.min.y + j as f64 * r);
                let square = [
                    Vector2::new(x, y),
                    Vector2::new(x + r, y),
                    Vector2::new(x + r, y + r),
                    Vector2::new(x, y + r),
                ];
                if !convex_overlap(corners, &square) {
                    continue;
                }
                let l = self.labels[j as usize * self.dims[0] + i as usize];
                if l == NO_PATCH || found.is_some_and(|f| f != l) {
                    return None;
                }
                found = Some(l);
            }
        }
        found.map(|l| l as usize)
    }

    /// The highest terrain over the rectangle `lo`–`hi` (every cell it
    /// touches), or `None` when more than half of it is unseen
    /// or part of it is off the map. Unseen cells among seen ones (a gap
    /// the camera sees into only partly, the shadow of a step's edge) are
    /// taken to be no higher than the highest seen one: from the head's
    /// height, anything higher would have been seen.
    pub fn max_height_in(&self, lo: &Vector2<f64>, hi: &Vector2<f64>) -> Option<f64> {
        let [i0, i1, j0, j1] = within(touched(self.min, self.resolution, lo, hi), self.dims)?;
        let mut top = f32::NEG_INFINITY;
        let mut unseen = 0usize;
        for j in j0..=j1 {
            let row = &self.heights[j as usize * self.dims[0]..][i0 as usize..=i1 as usize];
            for &h in row {
                if h.is_nan() {
                    unseen += 1;
                } else {
                    top = top.max(h);
                }
            }
        }
        let cells = ((i1 - i0 + 1) * (j1 - j0 + 1)) as usize;
        (unseen as f64 <= UNSEEN_SHARE * cells as f64 && top.is_finite()).then_some(top as f64)
    }

    /// The centres of the cells on each patch's border (a cell of it with
    /// an edge neighbour outside it), for drawing.
    pub fn outline(&self, patch: usize) -> Vec<Vector2<f64>> {
        let [nx, ny] = self.dims;
        let l = patch as u32;
        let mut out = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                if self.labels[j * nx + i] != l {
                    continue;
                }
                let border = NEIGHBOURS[..4].iter().any(|&(di, dj)| {
                    let (a, b) = (i as i64 + di, j as i64 + dj);
                    a < 0
                        || b < 0
                        || a >= nx as i64
                        || b >= ny as i64
                        || self.labels[b as usize * nx + a as usize] != l
                });
                if border {
                    out.push(Vector2::new(
                        self.min.x + (i as f64 + 0.5) * self.resolution,
                        self.min.y + (j as f64 + 0.5) * self.resolution,
                    ));
                }
            }
        }
        out
    }
}

/// Whether two convex polygons (vertices in order) overlap with positive
/// area: no separating axis among their edges' normals.
fn convex_overlap(a: &[Vector2<f64>], b: &[Vector2<f64>]) -> bool {
    let separated_by = |p: &[Vector2<f64>], q: &[Vector2<f64>]| {
        (0..p.len()).any(|k| {
            let e = p[(k + 1) % p.len()] - p[k];
            let n = Vector2::new(-e.y, e.x);
            let project = |s: &[Vector2<f64>]| {
                s.iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                        let x = n.dot(v);
                        (lo.min(x), hi.max(x))
                    })
            };
            let (p0, p1) = project(p);
            let (q0, q1) = project(q);
            p1 <= q0 + 1e-12 || q1 <= p0 + 1e-12
        })
    };
    !separated_by(a, b) && !separated_by(b, a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_terrain::{Block, camera, head, render};

    /// Two steps up: 0.05 m from x = 1.0 to 1.3, 0.10 m from 1.3 to 1.6.
    fn stairs() -> Vec<Block> {
        vec![
            Block {
                min: Vector2::new(1.0, -0.5),
                max: Vector2::new(1.3, 0.5),
                top: 0.05,
            },
            Block {
                min: Vector2::new(1.3, -0.5),
                max: Vector2::new(1.6, 0.5),
                top: 0.10,
            },
        ]
    }

    fn map() -> ElevationMap {
        ElevationMap::new(
            Vector2::new(0.0, -1.0),
            Vector2::new(3.0, 1.0),
            0.01,
            [-0.1, 0.5],
        )
    }

    /// The map after one image of the stairs from 1.2 m up, 0.6 rad down.
    fn seen_stairs() -> ElevationMap {
        let camera = camera();
        let pose = head(0.6);
        let mut map = map();
        let depth = render(&camera, &pose, &stairs());
        map.integrate(&camera, &pose, &depth, 4.0, |_| true);
        map
    }

    #[test]
    fn heights_are_the_surfaces_the_camera_sees() {
        let map = seen_stairs();
        // Well inside each surface, every seen cell holds its true height.
        for (lo, hi, top) in [(0.7, 0.95, 0.0), (1.05, 1.25, 0.05), (1.35, 1.55, 0.10)] {
            let mut checked = 0;
            for c in map.cells() {
                if c.x > lo && c.x < hi && c.y.abs() < 0.3 {
                    assert!((c.z - top).abs() < 1e-4, "cell {c:?}: expected {top}");
                    checked += 1;
                }
            }
            assert!(
                checked > 100,
                "{checked} cells seen between x = {lo} and {hi}"
            );
        }
    }

    #[test]
    fn the_stairs_split_into_one_patch_per_tread() {
        let map = seen_stairs();
        let patches = map.patches(&PatchSettings::default());
        for (x, top) in [(1.15, 0.05), (1.45, 0.10)] {
            let k = patches
                .at(&Vector2::new(x, 0.0))
                .expect("a patch on the tread");
            let p = &patches.patches[k];
            assert!((p.height - top).abs() < 1e-4, "{p:?}");
            assert!(p.tilt() < 1e-3, "{p:?}");
            // The tread is 0.3 × 1.0 m; its edge cells hold the risers, not flat.
            assert!(
                p.max.x - p.min.x > 0.26 && p.max.x - p.min.x <= 0.3 + 1e-9,
                "{p:?}"
            );
            assert!(p.area > 0.2 && p.area <= 0.3, "{p:?}");
        }
        // A sole inside the first tread is on it; one across the riser is on none.
        let sole = |x: f64| {
            [
                Vector2::new(x - 0.08, -0.05),
                Vector2::new(x + 0.08, -0.05),
                Vector2::new(x + 0.08, 0.05),
                Vector2::new(x - 0.08, 0.05),
            ]
        };
        let tread = patches.at(&Vector2::new(1.15, 0.0));
        assert_eq!(patches.under(&sole(1.15)), tread);
        assert_eq!(patches.under(&sole(1.3)), None);
        assert!(!patches.outline(tread.unwrap()).is_empty());
    }

    #[test]
    fn a_block_that_vanishes_is_cleared_by_the_rays_that_pass_where_it_was() {
        let mut map = seen_stairs();
        let (camera, pose) = (camera(), head(0.6));
        let on_first = Vector2::new(1.15, 0.0);
        assert!((map.height_at(&on_first).unwrap() - 0.05).abs() < 1e-4);
        // The blocks gone, the ground shows where they stood.
        map.integrate(&camera, &pose, &render(&camera, &pose, &[]), 4.0, |_| true);
        assert!(map.height_at(&on_first).unwrap().abs() < 1e-4);
        assert!(
            map.cells().all(|c| c.z.abs() < 1e-4),
            "no stale height left"
        );
    }

    #[test]
    fn points_left_out_raise_no_cell() {
        let camera = camera();
        let pose = head(0.6);
        let mut map = map();
        let depth = render(&camera, &pose, &stairs());
        map.integrate(&camera, &pose, &depth, 4.0, |p| p.z < 0.07);
        // The second tread (0.10) is refused, the first kept.
        assert!(map.height_at(&Vector2::new(1.45, 0.0)).is_none());
        assert!(map.height_at(&Vector2::new(1.15, 0.0)).is_some());
    }

    #[test]
    fn polygons_overlap_when_no_edge_separates_them() {
        let square = |x: f64, y: f64| {
            [
                Vector2::new(x, y),
                Vector2::new(x + 1.0, y),
                Vector2::new(x + 1.0, y + 1.0),
                Vector2::new(x, y + 1.0),
            ]
        };
        assert!(convex_overlap(&square(0.0, 0.0), &square(0.5, 0.5)));
        assert!(
            !convex_overlap(&square(0.0, 0.0), &square(1.0, 0.0)),
            "touching edges"
        );
        // A diamond whose corner points between two squares' corners.
        let diamond = [
            Vector2::new(1.5, 1.45),
            Vector2::new(2.0, 1.95),
            Vector2::new(1.5, 2.45),
            Vector2::new(1.0, 1.95),
        ];
        assert!(!convex_overlap(&diamond, &square(0.0, 0.0)));
        assert!(convex_overlap(&diamond, &square(1.0, 1.0)));
    }
}
