//! A 3D occupancy grid that integrates depth images — the mapping module
//! of sensor-based planning: every image marks the voxel of each pixel's
//! surface point occupied and the voxels its ray crossed on the way free
//! (so obstacles that move or vanish clear as the camera sees through
//! where they were), localised by the camera's known pose.
//!
//! Cells hold log-odds of occupancy (one byte each, in steps of
//! [`LOG_ODDS_STEP`]), clamped so that a cell can change its mind within a
//! few images: a hit adds [`HIT`], a pass [`MISS`]; a cell is occupied
//! above 0, free at or below, unknown until a ray reaches it.
//! Rays are walked voxel by voxel (Amanatides and Woo's 3D DDA). A pixel
//! with nothing in range (`inf`) clears its ray up to the range.
//!
//! The camera model is Gantry's depth cameras' (perspective, optical
//! frame: +z forward, x right, y down; depth measured along +z; pixel
//! (u, v) row-major from the top-left, its ray through its centre).

use nalgebra::{Isometry3, Vector3};

/// Log-odds are kept in steps of 0.05, one byte per cell.
pub const LOG_ODDS_STEP: f32 = 0.05;
/// Log-odds added by a hit, in steps (0.85: p ≈ 0.7).
pub const HIT: i8 = 17;
/// Log-odds added by a ray passing through, in steps (−0.4: p ≈ 0.4).
pub const MISS: i8 = -8;
/// Log-odds bounds, in steps (−2 and 3.5).
pub const CLAMP: (i8, i8) = (-40, 70);
/// A cell no ray has reached.
const UNKNOWN: i8 = i8::MIN;
/// Cells per brick edge: cells are stored brick by brick (8 × 8 × 8 bytes)
/// so that a ray's next cell is mostly in the same cache lines.
const BRICK: usize = 8;

/// What the map says of a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cell {
    /// No ray has reached it.
    Unknown,
    /// Seen through more than seen.
    Free,
    /// Seen more than seen through.
    Occupied,
}

/// A perspective depth camera: image size and vertical field of view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    /// Image width, pixels.
    pub width: usize,
    /// Image height, pixels.
    pub height: usize,
    /// Vertical field of view, rad.
    pub fov_y: f64,
}

impl Pinhole {
    /// Focal length, pixels.
    fn focal(&self) -> f64 {
        self.height as f64 / 2.0 / (self.fov_y / 2.0).tan()
    }

    /// The camera-frame direction of pixel (u, v), z = 1.
    pub fn direction(&self, u: usize, v: usize) -> Vector3<f64> {
        self.direction_at(self.focal(), u, v)
    }

    /// [`Pinhole::direction`] with the focal length `f` worked out once.
    fn direction_at(&self, f: f64, u: usize, v: usize) -> Vector3<f64> {
        let x = u as f64 + 0.5 - self.width as f64 / 2.0;
        let y = v as f64 + 0.5 - self.height as f64 / 2.0;
        Vector3::new(x / f, y / f, 1.0)
    }
}

/// An occupancy grid over an axis-aligned box.
#[derive(Debug, Clone)]
pub struct OccupancyGrid {
    /// The box's lowest corner, m.
    min: Vector3<f64>,
    /// Cell edge, m.
    resolution: f64,
    dims: [usize; 3],
    /// Bricks per axis.
    bricks: [usize; 3],
    /// Log-odds per cell in steps ([`UNKNOWN`]: none yet), brick by brick,
    /// x fastest within and across bricks.
    cells: Vec<i8>,
}

impl OccupancyGrid {
    /// An unknown grid over the box `min`–`max` with cells of `resolution`
    /// m (at least one cell per axis).
    pub fn new(min: Vector3<f64>, max: Vector3<f64>, resolution: f64) -> Self {
        let dims = [0, 1, 2].map(|a| (((max[a] - min[a]) / resolution).ceil() as usize).max(1));
        let bricks = dims.map(|d| d.div_ceil(BRICK));
        let n = bricks[0] * bricks[1] * bricks[2] * BRICK * BRICK * BRICK;
        OccupancyGrid {
            min,
            resolution,
            dims,
            bricks,
            cells: vec![UNKNOWN; n],
        }
    }

    /// Cell edge, m.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Cells per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The cell holding world point `p` (`None` outside the grid).
    pub fn index(&self, p: &Vector3<f64>) -> Option<[usize; 3]> {
        let mut cell = [0; 3];
        for a in 0..3 {
            let c = ((p[a] - self.min[a]) / self.resolution).floor();
            if !(c >= 0.0 && c < self.dims[a] as f64) {
                return None;
            }
            cell[a] = c as usize;
        }
        Some(cell)
    }

    /// The centre of cell `c`, m.
    pub fn center(&self, c: [usize; 3]) -> Vector3<f64> {
        self.min
            + Vector3::new(c[0] as f64 + 0.5, c[1] as f64 + 0.5, c[2] as f64 + 0.5)
                * self.resolution
    }

    fn flat(&self, c: [usize; 3]) -> usize {
        let [bx, by, bz] = c.map(|x| x / BRICK);
        let [lx, ly, lz] = c.map(|x| x % BRICK);
        let brick = bx + self.bricks[0] * (by + self.bricks[1] * bz);
        brick * BRICK * BRICK * BRICK + lx + BRICK * (ly + BRICK * lz)
    }

    /// The cell of flat index `i` (the inverse of `flat`).
    fn unflat(&self, i: usize) -> [usize; 3] {
        let (brick, local) = (i / (BRICK * BRICK * BRICK), i % (BRICK * BRICK * BRICK));
        let [nx, ny, _] = self.bricks;
        let b = [brick % nx, (brick / nx) % ny, brick / (nx * ny)];
        let l = [
            local % BRICK,
            (local / BRICK) % BRICK,
            local / (BRICK * BRICK),
        ];
        [0, 1, 2].map(|a| b[a] * BRICK + l[a])
    }

    /// What the map says of the cell holding `p` (outside the grid:
    /// unknown).
    pub fn cell_at(&self, p: &Vector3<f64>) -> Cell {
        self.index(p).map_or(Cell::Unknown, |c| self.cell(c))
    }

    /// What the map says of cell `c`.
    pub fn cell(&self, c: [usize; 3]) -> Cell {
        self.state(self.flat(c))
    }

    /// What the map says of the cell of flat index `i`.
    fn state(&self, i: usize) -> Cell {
        match self.cells[i] {
            UNKNOWN => Cell::Unknown,
            v if v > 0 => Cell::Occupied,
            _ => Cell::Free,
        }
    }

    /// The cells inside the grid (bricks pad it to whole bricks), by flat
    /// index.
    fn inside(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.cells.len()).filter(|&i| {
            let c = self.unflat(i);
            (0..3).all(|a| c[a] < self.dims[a])
        })
    }

    /// How many cells the map says are `state`.
    pub fn count(&self, state: Cell) -> usize {
        self.inside().filter(|&i| self.state(i) == state).count()
    }

    /// The occupied cells, as centres (for drawing the map).
    pub fn occupied(&self) -> impl Iterator<Item = Vector3<f64>> + '_ {
        self.inside()
            .filter(|&i| self.state(i) == Cell::Occupied)
            .map(|i| self.center(self.unflat(i)))
    }

    fn update_flat(&mut self, i: usize, delta: i8) {
        let v = match self.cells[i] {
            UNKNOWN => 0,
            v => v,
        };
        self.cells[i] = v.saturating_add(delta).clamp(CLAMP.0, CLAMP.1);
    }

    /// Integrates depth image `depth` (row-major, m along the optical
    /// axis, `inf` for nothing in range) of `camera` at pose `pose` (the
    /// optical frame in the world): each pixel's surface point's cell is
    /// hit, and the rays clear the cells they cross up to their surface
    /// point, or up to `range` m along the axis when they saw nothing
    /// nearer.
    ///
    /// Rays share the work of clearing by distance: near the camera a
    /// sparse lattice of rays already passes through every cell. A pixel
    /// whose coordinates are both multiples of 2^k (k largest) clears only
    /// from the depth where the lattice of spacing 2^(k+1) pixels grows
    /// wider than a cell, r = resolution / (2^(k+1) α) with α the angle of
    /// one pixel; the coarsest lattice clears from the camera. Every cell
    /// a ray of the full image would clear is then crossed by some ray
    /// within a cell of it, at a fraction of the walking.
    pub fn integrate(
        &mut self,
        camera: &Pinhole,
        pose: &Isometry3<f64>,
        depth: &[f32],
        range: f64,
    ) {
        let origin = pose.translation.vector;
        let focal = camera.focal();
        let alpha = 1.0 / focal;
        let coarsest = camera.width.min(camera.height).max(1).ilog2();
        for v in 0..camera.height {
            for u in 0..camera.width {
                let d = f64::from(depth[v * camera.width + u]);
                let seen = d.is_finite() && d <= range;
                let ray = pose.rotation * camera.direction_at(focal, u, v);
                let end = origin + ray * if seen { d } else { range };
                let end_cell = self.index(&end);
                // Compared as a flat index (an array compare per cell stalls).
                let end_flat = match (seen, end_cell) {
                    (true, Some(c)) => self.flat(c),
                    _ => usize::MAX,
                };
                let level = (u | v).trailing_zeros().min(coarsest);
                let from = if level == coarsest {
                    0.0
                } else {
                    self.resolution / (f64::from(2u32 << level) * alpha)
                };
                if from < if seen { d } else { range } {
                    self.walk(&(origin + ray * from), &end, |grid, c| {
                        let i = grid.flat(c);
                        if i != end_flat {
                            grid.update_flat(i, MISS);
                        }
                    });
                }
                if end_flat != usize::MAX {
                    self.update_flat(end_flat, HIT);
                }
            }
        }
    }

    /// Calls `visit` with every cell the segment `a`–`b` crosses inside the
    /// grid, in order from `a` (3D DDA).
    fn walk(
        &mut self,
        a: &Vector3<f64>,
        b: &Vector3<f64>,
        mut visit: impl FnMut(&mut Self, [usize; 3]),
    ) {
        // Clip the segment to the grid box (slabs).
        let max = self.min
            + Vector3::new(
                self.dims[0] as f64,
                self.dims[1] as f64,
                self.dims[2] as f64,
            ) * self.resolution;
        let d = b - a;
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        for k in 0..3 {
            if d[k].abs() < 1e-15 {
                if a[k] < self.min[k] || a[k] >= max[k] {
                    return;
                }
                continue;
            }
            let (ta, tb) = ((self.min[k] - a[k]) / d[k], (max[k] - a[k]) / d[k]);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
        if t0 > t1 {
            return;
        }
        let start = a + d * t0;
        let h = self.resolution;
        let mut cell = [0i64; 3];
        let mut step = [0i64; 3];
        let mut t_max = [f64::INFINITY; 3];
        let mut t_delta = [f64::INFINITY; 3];
        for k in 0..3 {
            let c = ((start[k] - self.min[k]) / h).floor() as i64;
            cell[k] = c.clamp(0, self.dims[k] as i64 - 1);
            if d[k] > 0.0 {
                step[k] = 1;
                let boundary = self.min[k] + (cell[k] + 1) as f64 * h;
                t_max[k] = (boundary - a[k]) / d[k];
                t_delta[k] = h / d[k];
            } else if d[k] < 0.0 {
                step[k] = -1;
                let boundary = self.min[k] + cell[k] as f64 * h;
                t_max[k] = (boundary - a[k]) / d[k];
                t_delta[k] = -h / d[k];
            }
        }
        // In scalars, one branch per axis: indexing the arrays by a
        // computed axis keeps them in memory and stalls every step.
        let [mut x, mut y, mut z] = cell;
        let [mut tx, mut ty, mut tz] = t_max;
        let [sx, sy, sz] = step;
        let [dx, dy, dz] = t_delta;
        let [nx, ny, nz] = self.dims.map(|n| n as i64);
        loop {
            visit(self, [x as usize, y as usize, z as usize]);
            // Across the boundary that comes first.
            if tx < ty && tx < tz {
                x += sx;
                if tx > t1 || !(0..nx).contains(&x) {
                    return;
                }
                tx += dx;
            } else if ty < tz {
                y += sy;
                if ty > t1 || !(0..ny).contains(&y) {
                    return;
                }
                ty += dy;
            } else {
                z += sz;
                if tz > t1 || !(0..nz).contains(&z) {
                    return;
                }
                tz += dz;
            }
        }
    }

    /// Whether every cell within `radius` of `p` is free (the cells whose
    /// centres lie within `radius` plus half a cell diagonal).
    pub fn is_free_around(&self, p: &Vector3<f64>, radius: f64) -> bool {
        let reach = radius + self.resolution * 0.87;
        let lo = p - Vector3::repeat(reach);
        let hi = p + Vector3::repeat(reach);
        let (Some(a), Some(b)) = (self.index(&lo), self.index(&hi)) else {
            return false;
        };
        for z in a[2]..=b[2] {
            for y in a[1]..=b[1] {
                for x in a[0]..=b[0] {
                    let c = [x, y, z];
                    if (self.center(c) - p).norm() <= reach && self.cell(c) != Cell::Free {
                        return false;
                    }
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    /// A camera at the origin looking along world +x (optical z → x, x →
    /// −y, y → −z).
    fn looking_along_x() -> Isometry3<f64> {
        let rotation = nalgebra::Rotation3::from_basis_unchecked(&[
            -Vector3::y(),
            -Vector3::z(),
            Vector3::x(),
        ]);
        Isometry3::from_parts(
            nalgebra::Translation3::new(0.0, 0.0, 0.5),
            UnitQuaternion::from_rotation_matrix(&rotation),
        )
    }

    const CAMERA: Pinhole = Pinhole {
        width: 64,
        height: 48,
        fov_y: 0.8,
    };

    fn grid() -> OccupancyGrid {
        OccupancyGrid::new(
            Vector3::new(-0.5, -1.0, 0.0),
            Vector3::new(2.5, 1.0, 1.0),
            0.02,
        )
    }

    #[test]
    fn a_wall_ahead_is_occupied_the_space_before_it_free_and_behind_it_unknown() {
        // A wall 1.51 m ahead (mid-cell), square to the optical axis.
        let mut map = grid();
        let depth = vec![1.51_f32; CAMERA.width * CAMERA.height];
        map.integrate(&CAMERA, &looking_along_x(), &depth, 3.0);
        let on_axis = |x: f64| map.cell_at(&Vector3::new(x, 0.0, 0.5));
        assert_eq!(on_axis(1.51), Cell::Occupied);
        for x in [0.1, 0.5, 1.0, 1.45] {
            assert_eq!(on_axis(x), Cell::Free, "x = {x}");
        }
        assert_eq!(on_axis(1.7), Cell::Unknown, "behind the wall");
        // Outside the field of view (±0.4 rad vertically, wider across):
        // above the camera 1 m ahead at 45°, unknown.
        assert_eq!(
            map.cell_at(&Vector3::new(1.0, 0.0, 1.0 - 0.01)),
            Cell::Unknown
        );
        // The wall's occupied cells lie in the image's footprint at 1.51 m
        // (half-height 1.51 · tan(0.4) = 0.63 m tall, 0.84 m wide), in the
        // wall's cell layer, and reach its edges (clipped by the grid).
        let (half_tall, half_wide) = (1.51 * 0.4_f64.tan(), 1.51 * 0.4_f64.tan() * 64.0 / 48.0);
        let mut extent = (f64::INFINITY, f64::NEG_INFINITY);
        for c in map.occupied() {
            assert!((c.x - 1.51).abs() < 0.011, "{c:?} off the wall");
            assert!(
                (c.z - 0.5).abs() <= half_tall + 0.02 && c.y.abs() <= half_wide + 0.02,
                "{c:?}"
            );
            extent = (extent.0.min(c.y), extent.1.max(c.y));
        }
        assert!(
            extent.0 < -half_wide + 0.04 && extent.1 > half_wide - 0.04,
            "{extent:?}"
        );
    }

    #[test]
    fn a_wall_that_goes_away_clears_within_a_few_images() {
        let mut map = grid();
        let pose = looking_along_x();
        let wall = vec![1.5_f32; CAMERA.width * CAMERA.height];
        map.integrate(&CAMERA, &pose, &wall, 3.0);
        let at = Vector3::new(1.51, 0.0, 0.5);
        assert_eq!(map.cell_at(&at), Cell::Occupied);
        // Then nothing within 2 m: each image clears the rays to 2 m. The
        // hit's log-odds 0.85 falls to 0 or below after three misses of 0.4.
        let nothing = vec![f32::INFINITY; CAMERA.width * CAMERA.height];
        for k in 1..=3 {
            map.integrate(&CAMERA, &pose, &nothing, 2.0);
            let expected = if k < 3 { Cell::Occupied } else { Cell::Free };
            assert_eq!(map.cell_at(&at), expected, "after {k} empty images");
        }
    }

    #[test]
    fn a_ray_visits_every_cell_it_crosses_once_in_order() {
        // A diagonal in the plane z = const crosses as many cells as the x
        // and y boundaries it passes, plus one.
        let mut map = OccupancyGrid::new(Vector3::zeros(), Vector3::new(1.0, 1.0, 1.0), 0.1);
        let (a, b) = (
            Vector3::new(0.05, 0.05, 0.55),
            Vector3::new(0.95, 0.45, 0.55),
        );
        let mut cells = Vec::new();
        map.walk(&a, &b, |_, c| cells.push(c));
        assert_eq!(cells.first(), Some(&[0, 0, 5]));
        assert_eq!(cells.last(), Some(&[9, 4, 5]));
        assert_eq!(cells.len(), 1 + 9 + 4);
        for w in cells.windows(2) {
            let moved: usize = (0..3).map(|k| w[0][k].abs_diff(w[1][k])).sum();
            assert_eq!(moved, 1, "{w:?}");
        }
    }

    #[test]
    fn free_space_around_a_point_needs_every_nearby_cell_seen_free() {
        let mut map = grid();
        let depth = vec![1.5_f32; CAMERA.width * CAMERA.height];
        map.integrate(&CAMERA, &looking_along_x(), &depth, 3.0);
        assert!(map.is_free_around(&Vector3::new(0.8, 0.0, 0.5), 0.05));
        assert!(
            !map.is_free_around(&Vector3::new(1.45, 0.0, 0.5), 0.1),
            "the wall is near"
        );
        assert!(
            !map.is_free_around(&Vector3::new(2.0, 0.0, 0.5), 0.05),
            "unknown"
        );
    }

    #[test]
    fn rays_sharing_the_clearing_reach_every_cell_all_rays_would() {
        // The reference clears along every pixel's ray from the camera.
        // Every cell it frees is free in the shared-work map too, or lies
        // next to a cell that is (the lattices' rays pass within a cell).
        let pose = looking_along_x();
        let depth = vec![2.01_f32; CAMERA.width * CAMERA.height];
        let mut shared = grid();
        shared.integrate(&CAMERA, &pose, &depth, 3.0);
        let mut reference = grid();
        let origin = pose.translation.vector;
        for v in 0..CAMERA.height {
            for u in 0..CAMERA.width {
                let end = origin + pose.rotation * CAMERA.direction(u, v) * 2.01;
                let end_cell = reference.index(&end);
                reference.walk(&origin, &end, |g, c| {
                    if Some(c) != end_cell {
                        g.update_flat(g.flat(c), MISS);
                    }
                });
            }
        }
        let [nx, ny, nz] = reference.dims();
        let (mut freed, mut missed) = (0, 0);
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    if reference.cell([x, y, z]) != Cell::Free {
                        continue;
                    }
                    freed += 1;
                    let near = (-1i64..=1).any(|dz| {
                        (-1i64..=1).any(|dy| {
                            (-1i64..=1).any(|dx| {
                                let c = [x as i64 + dx, y as i64 + dy, z as i64 + dz];
                                (0..3).all(|a| c[a] >= 0 && (c[a] as usize) < [nx, ny, nz][a])
                                    && shared.cell(c.map(|v| v as usize)) == Cell::Free
                            })
                        })
                    });
                    missed += usize::from(!near);
                }
            }
        }
        assert!(freed > 10_000, "{freed}");
        assert_eq!(missed, 0, "{missed} of {freed} cells");
    }
}
