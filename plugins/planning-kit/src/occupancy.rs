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
//! A ray crosses a cell when the cell's centre projects into the image in
//! front of its pixel's depth (cells are projected, not rays walked); a
//! pixel with nothing in range (`inf`) clears its ray up to the range.
//!
//! The camera model is Gantry's depth cameras' (perspective, optical
//! frame: +z forward, x right, y down; depth measured along +z; pixel
//! (u, v) row-major from the top-left, its ray through its centre).

use nalgebra::{Isometry3, Vector2, Vector3};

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
/// Half a cube's diagonal over its edge (√3/2, rounded up).
const HALF_DIAGONAL: f64 = 0.87;
/// Pixels per tile edge: the least and greatest depth are kept per tile
/// to decide a brick from its image footprint.
const TILE: usize = 8;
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

/// How a query treats the cells no ray has reached yet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unknown {
    /// As blocking, at its distance like an occupied cell (margins kept
    /// from it too).
    Blocks,
    /// As space a body may not enter but may come right up to: it counts
    /// (as clearance 0) only where the ball reaches it, and margins are
    /// kept from occupied cells alone. What a plan must keep out of: an
    /// obstacle hidden in unknown space is no nearer than its border.
    NoEntry,
    /// As passable (an optimistic guide).
    Passes,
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
    pub(crate) fn focal(&self) -> f64 {
        self.height as f64 / 2.0 / (self.fov_y / 2.0).tan()
    }

    /// The camera-frame direction of pixel (u, v), z = 1.
    pub fn direction(&self, u: usize, v: usize) -> Vector3<f64> {
        self.direction_at(self.focal(), u, v)
    }

    /// The frustum out to `range` seen from `pose` (the optical frame in
    /// the world), as line segments: the four edges from the camera and
    /// the far rectangle.
    pub fn frustum(&self, pose: &Isometry3<f64>, range: f64) -> Vec<(Vector3<f64>, Vector3<f64>)> {
        let (w, h) = (self.width as f64 / 2.0, self.height as f64 / 2.0);
        let f = self.focal();
        let origin = pose.translation.vector;
        let corners = [(-w, -h), (w, -h), (w, h), (-w, h)]
            .map(|(x, y)| origin + pose.rotation * (Vector3::new(x / f, y / f, 1.0) * range));
        let mut lines: Vec<_> = corners.iter().map(|&p| (origin, p)).collect();
        lines.extend((0..4).map(|i| (corners[i], corners[(i + 1) % 4])));
        lines
    }

    /// [`Pinhole::direction`] with the focal length `f` worked out once.
    pub(crate) fn direction_at(&self, f: f64, u: usize, v: usize) -> Vector3<f64> {
        let x = u as f64 + 0.5 - self.width as f64 / 2.0;
        let y = v as f64 + 0.5 - self.height as f64 / 2.0;
        Vector3::new(x / f, y / f, 1.0)
    }
}

/// Whether a point belongs to the robot's own body: within `pad` of one
/// of its spheres (`[x, y, z, radius]` each, as
/// `Host::collision_spheres` gives them), for keeping the camera's view of
/// the robot out of a map.
pub fn own_body(spheres: &[f64], pad: f64) -> impl Fn(&Vector3<f64>) -> bool + use<> {
    // The spheres binned on a grid of the plane round them: a point is
    // tested only against those whose disc reaches its cell, and most
    // points are off the grid.
    const CELL: f64 = 0.1;
    let grown: Vec<(Vector3<f64>, f64)> = spheres
        .chunks(4)
        .map(|s| (Vector3::new(s[0], s[1], s[2]), s[3] + pad))
        .collect();
    let mut lo = Vector2::repeat(f64::INFINITY);
    let mut hi = Vector2::repeat(f64::NEG_INFINITY);
    for (c, r) in &grown {
        lo = lo.inf(&(c.xy() - Vector2::repeat(*r)));
        hi = hi.sup(&(c.xy() + Vector2::repeat(*r)));
    }
    let dims = if grown.is_empty() {
        [0, 0]
    } else {
        [0, 1].map(|a| ((hi[a] - lo[a]) / CELL).floor() as usize + 1)
    };
    let cell_of = move |x: f64, a: usize| ((x - lo[a]) / CELL).floor();
    // Each cell's spheres, as ranges of one list (counted, then filled).
    let cells_of = |(c, r): &(Vector3<f64>, f64)| {
        let [i0, i1, j0, j1] = [
            cell_of(c.x - r, 0),
            cell_of(c.x + r, 0),
            cell_of(c.y - r, 1),
            cell_of(c.y + r, 1),
        ]
        .map(|v| v.max(0.0) as usize);
        (j0..=j1.min(dims[1].saturating_sub(1))).flat_map(move |j| {
            (i0..=i1.min(dims[0].saturating_sub(1))).map(move |i| j * dims[0] + i)
        })
    };
    let mut start = vec![0u32; dims[0] * dims[1] + 1];
    for g in &grown {
        for k in cells_of(g) {
            start[k + 1] += 1;
        }
    }
    for k in 1..start.len() {
        start[k] += start[k - 1];
    }
    let mut fill = start.clone();
    let mut items = vec![(Vector3::zeros(), 0.0); *start.last().unwrap_or(&0) as usize];
    for g in &grown {
        for k in cells_of(g) {
            items[fill[k] as usize] = (g.0, g.1 * g.1);
            fill[k] += 1;
        }
    }
    move |p: &Vector3<f64>| {
        let (i, j) = (cell_of(p.x, 0), cell_of(p.y, 1));
        if i < 0.0 || j < 0.0 || i as usize >= dims[0] || j as usize >= dims[1] {
            return false;
        }
        let k = j as usize * dims[0] + i as usize;
        items[start[k] as usize..start[k + 1] as usize]
            .iter()
            .any(|(c, r2)| (p - c).norm_squared() <= *r2)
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
    /// Per brick, what its cells are at most ([`Summary`]: queries pass
    /// over bricks with nothing they look for at once).
    summaries: Vec<Summary>,
    /// Per-image buffers, kept to integrate without allocating.
    scratch: Scratch,
}

impl OccupancyGrid {
    /// An unknown grid from `min` over the box `min`–`max` with cells of
    /// `resolution` m, the box grown on each axis to whole bricks of 8
    /// cells.
    pub fn new(min: Vector3<f64>, max: Vector3<f64>, resolution: f64) -> Self {
        let bricks = [0, 1, 2].map(|a| {
            (((max[a] - min[a]) / resolution).ceil() as usize)
                .div_ceil(BRICK)
                .max(1)
        });
        let dims = bricks.map(|b| b * BRICK);
        let n = bricks[0] * bricks[1] * bricks[2] * BRICK * BRICK * BRICK;
        OccupancyGrid {
            min,
            resolution,
            dims,
            bricks,
            cells: vec![UNKNOWN; n],
            summaries: vec![Summary::UNKNOWN; bricks[0] * bricks[1] * bricks[2]],
            scratch: Scratch::default(),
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
            // Truncation is the floor here: c ≥ 0.
            let c = (p[a] - self.min[a]) / self.resolution;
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

    /// How many cells the map says are `state`.
    pub fn count(&self, state: Cell) -> usize {
        (0..self.cells.len())
            .filter(|&i| self.state(i) == state)
            .count()
    }

    /// The occupied cells, as centres (for drawing the map).
    pub fn occupied(&self) -> impl Iterator<Item = Vector3<f64>> + '_ {
        (0..self.cells.len())
            .filter(|&i| self.state(i) == Cell::Occupied)
            .map(|i| self.center(self.unflat(i)))
    }

    fn update_flat(&mut self, i: usize, delta: i8) {
        self.cells[i] = updated(self.cells[i], delta);
    }

    /// Integrates depth image `depth` (row-major, m along the optical
    /// axis, `inf` for nothing in range) of `camera` at pose `pose` (the
    /// optical frame in the world): each pixel's surface point's cell is
    /// hit, and every cell whose centre lies in the field of view in front
    /// of what its pixel saw (by more than half a cell diagonal, so the
    /// surface's own cell is not cleared), or nearer than `range` m along
    /// the axis where the pixel saw nothing nearer, is passed through.
    /// Surface points `keep` refuses (the robot's own body, say) are not
    /// hits; their rays still pass through the cells before them.
    ///
    /// Free space is found by projecting cells into the image rather than
    /// by walking rays (the result a ray through every cell centre would
    /// give): brick by brick, a brick wholly in view and nearer than the
    /// nearest depth its image footprint holds is cleared at once, one
    /// wholly behind the farthest is skipped, and only bricks at surfaces
    /// and at the view's edges are projected cell by cell.
    pub fn integrate(
        &mut self,
        camera: &Pinhole,
        pose: &Isometry3<f64>,
        depth: &[f32],
        range: f64,
        keep: impl Fn(&Vector3<f64>) -> bool,
    ) {
        let view = View::new(camera, pose, depth, range, &mut self.scratch);
        let Some((lo, hi)) = self.bricks_in_view(&view) else {
            return;
        };
        // Brick layers (one z index each) are contiguous: split among the
        // cores, each writes its own (the result does not depend on how).
        let layer = self.bricks[0] * self.bricks[1] * BRICK * BRICK * BRICK;
        let layers = hi[2] + 1 - lo[2];
        let threads = std::thread::available_parallelism()
            .map_or(1, usize::from)
            .min(layers);
        let per_thread = layers.div_ceil(threads);
        let lattice = Lattice {
            min: self.min,
            resolution: self.resolution,
            bricks: self.bricks,
            lo,
            hi,
        };
        let (view, scratch) = (&view, &self.scratch);
        let cells = &mut self.cells[lo[2] * layer..(hi[2] + 1) * layer];
        let bricks_per_layer = self.bricks[0] * self.bricks[1];
        let free = &mut self.summaries[lo[2] * bricks_per_layer..(hi[2] + 1) * bricks_per_layer];
        std::thread::scope(|scope| {
            let chunks = cells
                .chunks_mut(per_thread * layer)
                .zip(free.chunks_mut(per_thread * bricks_per_layer));
            for (k, (cells, free)) in chunks.enumerate() {
                let first = lo[2] + k * per_thread;
                scope.spawn(move || lattice.pass_through(view, scratch, cells, free, first));
            }
        });
        // Hits after passes: a cell both seen and seen through in one image
        // (a grazing surface) ends up occupied.
        let focal = camera.focal();
        let origin = pose.translation.vector;
        let rotation = pose.rotation.to_rotation_matrix();
        let across = rotation * Vector3::x() / focal;
        for v in 0..camera.height {
            // Pixel (0, v)'s ray in the world, then a pixel's step across.
            let mut ray = rotation * camera.direction_at(focal, 0, v);
            for &d in &depth[v * camera.width..(v + 1) * camera.width] {
                let d = f64::from(d);
                let point = origin + ray * d;
                if d.is_finite()
                    && d <= range
                    && let Some(c) = self.index(&point)
                    && keep(&point)
                {
                    self.update_flat(self.flat(c), HIT);
                    let brick = self.brick_index(c.map(|x| x / BRICK));
                    self.summaries[brick] = Summary::MIXED;
                }
                ray += across;
            }
        }
    }

    /// The range of bricks (lowest, highest, inclusive) that the view's
    /// frustum (out to its range) may reach; `None` when it misses the
    /// grid.
    fn bricks_in_view(&self, view: &View) -> Option<([usize; 3], [usize; 3])> {
        let (mut lo, mut hi) = (view.origin, view.origin);
        for corner in &view.far_corners {
            lo = lo.inf(corner);
            hi = hi.sup(corner);
        }
        let edge = self.resolution * BRICK as f64;
        let mut range = ([0; 3], [0; 3]);
        for a in 0..3 {
            let (l, h) = ((lo[a] - self.min[a]) / edge, (hi[a] - self.min[a]) / edge);
            let last = self.bricks[a] as f64 - 1.0;
            if h < 0.0 || l.floor() > last {
                return None;
            }
            range.0[a] = l.floor().clamp(0.0, last) as usize;
            range.1[a] = h.floor().clamp(0.0, last) as usize;
        }
        Some(range)
    }
    /// How far a ball of `radius` at `p` is from the nearest cell the
    /// map does not hold free, m (0 when it reaches one), looking no
    /// further than `cap`: a lower bound, to the cell's bounding sphere.
    /// Unknown cells, and the space beyond the grid's sides and top, count
    /// as `unknown` says; the space below the grid is the ground's, not
    /// the map's.
    pub fn clearance(&self, p: &Vector3<f64>, radius: f64, cap: f64, unknown: Unknown) -> f64 {
        let h = self.resolution;
        let pad = h * HALF_DIAGONAL;
        let reach = radius + cap + pad;
        let brick_edge = h * BRICK as f64;
        let brick_of = |x: f64, a: usize| ((x - self.min[a]) / brick_edge).floor() as i64;
        let lo = [0, 1, 2].map(|a| brick_of(p[a] - reach, a));
        let hi = [0, 1, 2].map(|a| brick_of(p[a] + reach, a));
        let blocks_unknown = unknown != Unknown::Passes;
        let at_a_distance = unknown == Unknown::Blocks;
        // Distances from p are compared before the cell's pad and the ball.
        let mut best = cap;
        for bz in lo[2].max(0)..=hi[2] {
            for by in lo[1]..=hi[1] {
                for bx in lo[0]..=hi[0] {
                    let b = [bx, by, bz];
                    let inside = (0..3).all(|a| b[a] >= 0 && (b[a] as usize) < self.bricks[a]);
                    if !inside && !blocks_unknown {
                        continue;
                    }
                    // No cell of the brick can be nearer than its box.
                    let low = self.min + Vector3::new(bx as f64, by as f64, bz as f64) * brick_edge;
                    let outside = (low - p).sup(&(p - low - Vector3::repeat(brick_edge)));
                    let gap = outside.sup(&Vector3::zeros()).norm();
                    if gap - radius >= best {
                        continue;
                    }
                    if inside {
                        let index = self.brick_index(b.map(|v| v as usize));
                        let summary = &self.summaries[index];
                        // Under NoEntry, unknown cells no ball can reach
                        // do not count.
                        let unknown_here = if gap - pad - radius > 0.0 && !at_a_distance {
                            Unknown::Passes
                        } else {
                            unknown
                        };
                        if summary.passable(unknown_here) {
                            continue;
                        }
                        let size = BRICK * BRICK * BRICK;
                        let cells = &self.cells[index * size..(index + 1) * size];
                        for (i, &v) in cells.iter().enumerate() {
                            let blocking = match v {
                                UNKNOWN => blocks_unknown,
                                v => v > 0,
                            };
                            if !blocking {
                                continue;
                            }
                            let local = [i % BRICK, (i / BRICK) % BRICK, i / (BRICK * BRICK)];
                            let c = [0, 1, 2].map(|a| b[a] as usize * BRICK + local[a]);
                            let gap = (self.center(c) - p).norm() - pad - radius;
                            if v == UNKNOWN && !at_a_distance && gap > 0.0 {
                                continue;
                            }
                            best = best.min(gap.max(0.0));
                        }
                    } else if at_a_distance || gap - radius <= 0.0 {
                        // Beyond the grid's sides or top: unknown, as near
                        // as the brick's box (less the pad the cells would
                        // have had).
                        best = best.min((gap - radius).max(0.0));
                    }
                    if best <= 0.0 {
                        return 0.0;
                    }
                }
            }
        }
        best
    }

    /// Marks every cell whose centre `inside` holds as free (what the robot
    /// knows without seeing it, such as the ground it stands on at the
    /// start).
    pub fn set_free_where(&mut self, inside: impl Fn(&Vector3<f64>) -> bool) {
        for i in 0..self.cells.len() {
            if inside(&self.center(self.unflat(i))) {
                self.cells[i] = CLAMP.0;
            }
        }
        self.refresh_bricks(0..self.summaries.len());
    }

    /// The index of brick `b` (brick coordinates).
    fn brick_index(&self, b: [usize; 3]) -> usize {
        b[0] + self.bricks[0] * (b[1] + self.bricks[1] * b[2])
    }

    /// Works out again what each brick of `bricks` holds.
    fn refresh_bricks(&mut self, bricks: std::ops::Range<usize>) {
        let size = BRICK * BRICK * BRICK;
        for b in bricks {
            self.summaries[b] = Summary::of(&self.cells[b * size..(b + 1) * size]);
        }
    }
}

/// Log-odds `v` (in steps, or [`UNKNOWN`]) after adding `delta`.
fn updated(v: i8, delta: i8) -> i8 {
    let v = if v == UNKNOWN { 0 } else { v };
    v.saturating_add(delta).clamp(CLAMP.0, CLAMP.1)
}

/// The grid's bricks in view, for passing through them apart from the
/// grid (a share of the layers on each core).
#[derive(Debug, Clone, Copy)]
struct Lattice {
    min: Vector3<f64>,
    resolution: f64,
    bricks: [usize; 3],
    /// The bricks in view, lowest and highest (inclusive).
    lo: [usize; 3],
    hi: [usize; 3],
}

impl Lattice {
    /// Passes the rays of `view` through the cells of brick layers
    /// `first`… held in `cells` (whole layers, brick layout), and sums up
    /// in `free` (one per brick of those layers) the bricks it changed.
    fn pass_through(
        &self,
        view: &View,
        scratch: &Scratch,
        cells: &mut [i8],
        free: &mut [Summary],
        first: usize,
    ) {
        let margin = self.resolution * HALF_DIAGONAL;
        let edge = self.resolution * BRICK as f64;
        let size = BRICK * BRICK * BRICK;
        let layers = cells.len() / (self.bricks[0] * self.bricks[1] * size);
        for bz in first..first + layers {
            for by in self.lo[1]..=self.hi[1] {
                for bx in self.lo[0]..=self.hi[0] {
                    let corner = self.min + Vector3::new(bx as f64, by as f64, bz as f64) * edge;
                    let brick = bx + self.bricks[0] * (by + self.bricks[1] * (bz - first));
                    let cells = &mut cells[brick * size..(brick + 1) * size];
                    match view.classify(&corner, edge, margin, scratch) {
                        Brick::Behind => continue,
                        Brick::Free => cells.iter_mut().for_each(pass),
                        Brick::Mixed => {
                            // Octant by octant, then cell by cell.
                            for octant in 0..8 {
                                let at = [octant & 1, (octant >> 1) & 1, octant >> 2]
                                    .map(|k| k * BRICK / 2);
                                let low = corner
                                    + Vector3::new(at[0] as f64, at[1] as f64, at[2] as f64)
                                        * self.resolution;
                                let class = view.classify(&low, edge / 2.0, margin, scratch);
                                if class != Brick::Behind {
                                    view.pass_through(
                                        cells,
                                        at,
                                        &low,
                                        self.resolution,
                                        class == Brick::Free,
                                        scratch,
                                    );
                                }
                            }
                        }
                    }
                    free[brick] = Summary::of(cells);
                }
            }
        }
    }
}

/// A ray passes through `cell`: [`updated`] by [`MISS`], written so that
/// whole bricks vectorise.
fn pass(cell: &mut i8) {
    let v = if *cell == UNKNOWN { 0 } else { *cell };
    // No overflow: v is within the clamp, MISS small and negative.
    *cell = v.wrapping_add(MISS).max(CLAMP.0);
}

/// What a brick's cells are at most.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Summary {
    /// Every cell is free.
    all_free: bool,
    /// Some cell may be occupied.
    any_occupied: bool,
}

impl Summary {
    /// Nothing seen yet.
    const UNKNOWN: Summary = Summary {
        all_free: false,
        any_occupied: false,
    };
    /// Anything may be there.
    const MIXED: Summary = Summary {
        all_free: false,
        any_occupied: true,
    };

    /// The summary of a brick's `cells`.
    fn of(cells: &[i8]) -> Self {
        // Unknown is i8::MIN: free cells are those in CLAMP.0..=0.
        Summary {
            all_free: cells.iter().all(|&v| (CLAMP.0..=0).contains(&v)),
            any_occupied: cells.iter().any(|&v| v > 0),
        }
    }

    /// Whether a query treating unknown cells as `unknown` can pass over
    /// the brick: nothing in it blocks.
    fn passable(self, unknown: Unknown) -> bool {
        match unknown {
            Unknown::Blocks | Unknown::NoEntry => self.all_free,
            Unknown::Passes => !self.any_occupied,
        }
    }
}

/// Per-image buffers of [`OccupancyGrid::integrate`].
#[derive(Debug, Clone, Default)]
struct Scratch {
    /// Per pixel: the depth up to which its ray is free, m (what it saw,
    /// or the range where it saw nothing nearer).
    free: Vec<f32>,
    /// Per tile of [`TILE`]² pixels: the least `free`.
    tile_min: Vec<f32>,
    /// Per tile: the greatest `free`.
    tile_max: Vec<f32>,
}

/// What one image can say of a brick's cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Brick {
    /// No cell is passed through (out of view, or behind what was seen).
    Behind,
    /// Every cell is passed through.
    Free,
    /// To be decided cell by cell.
    Mixed,
}

/// A camera in the world, for one image.
struct View {
    origin: Vector3<f64>,
    to_camera: nalgebra::UnitQuaternion<f64>,
    /// The world's x, y and z axes in the camera frame.
    axes: [Vector3<f64>; 3],
    focal: f64,
    width: usize,
    height: usize,
    /// Tiles per image row.
    tiles_across: usize,
    range: f64,
    /// The four corners of the image at the range, world frame.
    far_corners: [Vector3<f64>; 4],
    /// The view's side planes |x| = k z and |y| = k z, camera frame: k and
    /// 1/√(1 + k²) (from the plane's equation to distances).
    slopes: [(f64, f64); 2],
}

impl View {
    /// The view of `camera` at `pose`, its per-pixel free depths and their
    /// per-tile bounds written to `scratch`.
    fn new(
        camera: &Pinhole,
        pose: &Isometry3<f64>,
        depth: &[f32],
        range: f64,
        scratch: &mut Scratch,
    ) -> Self {
        let (w, h) = (camera.width, camera.height);
        let range32 = range as f32;
        scratch.free.clear();
        scratch.free.extend(
            depth[..w * h]
                .iter()
                .map(|&d| if d.is_nan() { 0.0 } else { d.min(range32) }),
        );
        let (across, down) = (w.div_ceil(TILE), h.div_ceil(TILE));
        scratch.tile_min.clear();
        scratch.tile_min.resize(across * down, f32::INFINITY);
        scratch.tile_max.clear();
        scratch.tile_max.resize(across * down, f32::NEG_INFINITY);
        for v in 0..h {
            for u in 0..w {
                let (t, d) = ((v / TILE) * across + u / TILE, scratch.free[v * w + u]);
                scratch.tile_min[t] = scratch.tile_min[t].min(d);
                scratch.tile_max[t] = scratch.tile_max[t].max(d);
            }
        }
        let to_camera = pose.rotation.inverse();
        let focal = camera.focal();
        let far_corners = [(0, 0), (w, 0), (0, h), (w, h)].map(|(u, v)| {
            let x = (u as f64 - w as f64 / 2.0) / focal;
            let y = (v as f64 - h as f64 / 2.0) / focal;
            pose.translation.vector + pose.rotation * Vector3::new(x, y, 1.0) * range
        });
        View {
            origin: pose.translation.vector,
            to_camera,
            axes: [Vector3::x(), Vector3::y(), Vector3::z()].map(|a| to_camera * a),
            focal,
            width: w,
            height: h,
            tiles_across: across,
            range,
            far_corners,
            slopes: [w, h].map(|n| {
                let k = n as f64 / 2.0 / focal;
                (k, 1.0 / (1.0 + k * k).sqrt())
            }),
        }
    }

    /// World point `p` in the camera frame.
    fn to_camera(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.to_camera * (p - self.origin)
    }

    /// The image point (u, v) of camera-frame point `p` (z > 0).
    fn project(&self, p: &Vector3<f64>) -> (f64, f64) {
        (
            self.focal * p.x / p.z + self.width as f64 / 2.0,
            self.focal * p.y / p.z + self.height as f64 / 2.0,
        )
    }

    /// The free depth of the pixel camera-frame point `p` projects to;
    /// `None` out of view.
    fn free_depth(&self, p: &Vector3<f64>, scratch: &Scratch) -> Option<f64> {
        if p.z <= 1e-9 {
            return None;
        }
        let (u, v) = self.project(p);
        let inside =
            (0.0..self.width as f64).contains(&u) && (0.0..self.height as f64).contains(&v);
        inside.then(|| f64::from(scratch.free[v as usize * self.width + u as usize]))
    }

    /// Passes through the cells of the octant of a brick (`cells`, brick
    /// layout) whose first cell is `at` and lowest corner `low` (world):
    /// all of them when `all`, else those whose centre lies more than half
    /// a cell diagonal (of `resolution`) in front of their pixel's free
    /// depth.
    fn pass_through(
        &self,
        cells: &mut [i8],
        at: [usize; 3],
        low: &Vector3<f64>,
        resolution: f64,
        all: bool,
        scratch: &Scratch,
    ) {
        let margin = resolution * HALF_DIAGONAL;
        let first = self.to_camera(&(low + Vector3::repeat(resolution / 2.0)));
        let [sx, sy, sz] = self.axes.map(|a| a * resolution);
        for z in 0..BRICK / 2 {
            for y in 0..BRICK / 2 {
                let row = first + sy * y as f64 + sz * z as f64;
                let start = at[0] + BRICK * (at[1] + y + BRICK * (at[2] + z));
                let run = &mut cells[start..start + BRICK / 2];
                if all {
                    run.iter_mut().for_each(pass);
                    continue;
                }
                for (x, cell) in run.iter_mut().enumerate() {
                    let p = row + sx * x as f64;
                    if self
                        .free_depth(&p, scratch)
                        .is_some_and(|e| p.z + margin < e)
                    {
                        pass(cell);
                    }
                }
            }
        }
    }

    /// What this image says of the cells of the cube with lowest corner
    /// `corner` (world) and edge `edge`, a cell passed through when its
    /// centre lies more than `margin` in front of its pixel's free depth.
    fn classify(&self, corner: &Vector3<f64>, edge: f64, margin: f64, scratch: &Scratch) -> Brick {
        let base = self.to_camera(corner);
        let [ax, ay, az] = self.axes.map(|a| a * edge);
        // Wholly outside one of the view's side planes (its bounding
        // sphere is).
        let centre = base + (ax + ay + az) / 2.0;
        let radius = edge * HALF_DIAGONAL;
        let [(kx, nx), (ky, ny)] = self.slopes;
        if (centre.z * kx - centre.x.abs()) * nx < -radius
            || (centre.z * ky - centre.y.abs()) * ny < -radius
        {
            return Brick::Behind;
        }
        let corners = [
            base,
            base + ax,
            base + ay,
            base + ax + ay,
            base + az,
            base + ax + az,
            base + ay + az,
            base + ax + ay + az,
        ];
        let (mut z0, mut z1) = (f64::INFINITY, f64::NEG_INFINITY);
        for c in &corners {
            (z0, z1) = (z0.min(c.z), z1.max(c.z));
        }
        if z1 <= 0.0 || z0 + margin >= self.range {
            return Brick::Behind;
        }
        if z0 <= 1e-9 {
            return Brick::Mixed;
        }
        // The projections of the corners bound those of every point inside.
        let (mut u0, mut u1, mut v0, mut v1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for c in &corners {
            let (u, v) = self.project(c);
            (u0, u1, v0, v1) = (u0.min(u), u1.max(u), v0.min(v), v1.max(v));
        }
        let (w, h) = (self.width as f64, self.height as f64);
        if u1 < 0.0 || v1 < 0.0 || u0 >= w || v0 >= h {
            return Brick::Behind;
        }
        let tile = |x: f64, n: f64| (x.clamp(0.0, n - 1.0) as usize) / TILE;
        let (mut least, mut most) = (f32::INFINITY, f32::NEG_INFINITY);
        for tv in tile(v0, h)..=tile(v1, h) {
            for tu in tile(u0, w)..=tile(u1, w) {
                let t = tv * self.tiles_across + tu;
                least = least.min(scratch.tile_min[t]);
                most = most.max(scratch.tile_max[t]);
            }
        }
        let in_view = u0 >= 0.0 && v0 >= 0.0 && u1 < w && v1 < h;
        if z0 + margin >= f64::from(most) {
            Brick::Behind
        } else if in_view && z1 + margin < f64::from(least) {
            Brick::Free
        } else {
            Brick::Mixed
        }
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
        map.integrate(&CAMERA, &looking_along_x(), &depth, 3.0, |_| true);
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
        map.integrate(&CAMERA, &pose, &wall, 3.0, |_| true);
        let at = Vector3::new(1.51, 0.0, 0.5);
        assert_eq!(map.cell_at(&at), Cell::Occupied);
        // Then nothing within 2 m: each image clears the rays to 2 m. The
        // hit's log-odds 0.85 falls to 0 or below after three misses of 0.4.
        let nothing = vec![f32::INFINITY; CAMERA.width * CAMERA.height];
        for k in 1..=3 {
            map.integrate(&CAMERA, &pose, &nothing, 2.0, |_| true);
            let expected = if k < 3 { Cell::Occupied } else { Cell::Free };
            assert_eq!(map.cell_at(&at), expected, "after {k} empty images");
        }
    }

    #[test]
    fn clearance_agrees_with_every_cell_measured_by_hand() {
        // A ragged wall (depths 1–2 m per pixel) seen from two poses: free,
        // occupied and unknown cells mixed. Balls well inside the grid
        // (its sides and top not reached), every mode, against a scan of
        // every cell: distance from the ball to the cell's bounding
        // sphere, unknown cells per the mode.
        let mut map = grid();
        let mut rng = crate::SplitMix64::new(3);
        for z in [0.45, 0.6] {
            let mut pose = looking_along_x();
            pose.translation.vector.z = z;
            let depth: Vec<f32> = (0..CAMERA.width * CAMERA.height)
                .map(|_| rng.range(1.0, 2.0) as f32)
                .collect();
            map.integrate(&CAMERA, &pose, &depth, 3.0, |_| true);
        }
        let pad = map.resolution() * HALF_DIAGONAL;
        let dims = map.dims();
        let cap: f64 = 0.3;
        // Balls where the modes differ: unknown nearer than anything
        // occupied, and unknown reached.
        let (mut margins_differ, mut unknown_reached) = (0, 0);
        for _ in 0..60 {
            let p = Vector3::new(
                rng.range(0.2, 1.9),
                rng.range(-0.5, 0.5),
                rng.range(0.35, 0.65),
            );
            let radius = rng.range(0.0, 0.08);
            for unknown in [Unknown::Blocks, Unknown::NoEntry, Unknown::Passes] {
                let mut expected = cap;
                for i in 0..dims[0] {
                    for j in 0..dims[1] {
                        for k in 0..dims[2] {
                            let gap = ((map.center([i, j, k]) - p).norm() - pad - radius).max(0.0);
                            let counts = match (map.cell([i, j, k]), unknown) {
                                (Cell::Occupied, _) => true,
                                (Cell::Unknown, Unknown::Blocks) => true,
                                (Cell::Unknown, Unknown::NoEntry) => gap == 0.0,
                                _ => false,
                            };
                            if counts {
                                expected = expected.min(gap);
                            }
                        }
                    }
                }
                let found = map.clearance(&p, radius, cap, unknown);
                assert!(
                    (found - expected).abs() < 1e-12,
                    "{unknown:?} at {p:?}, r {radius}: {found} vs {expected}"
                );
            }
            let [blocks, no_entry, passes] = [Unknown::Blocks, Unknown::NoEntry, Unknown::Passes]
                .map(|u| map.clearance(&p, radius, cap, u));
            margins_differ += usize::from(blocks < no_entry);
            unknown_reached += usize::from(no_entry == 0.0 && passes > 0.0);
        }
        assert!(
            margins_differ >= 5 && unknown_reached >= 5,
            "{margins_differ}, {unknown_reached}"
        );
    }

    #[test]
    fn clearance_is_to_the_nearest_cell_not_seen_free() {
        let mut map = grid();
        let depth = vec![1.51_f32; CAMERA.width * CAMERA.height];
        map.integrate(&CAMERA, &looking_along_x(), &depth, 3.0, |_| true);
        let clearance = |x: f64, radius: f64, unknown| {
            map.clearance(&Vector3::new(x, 0.0, 0.5), radius, 0.2, unknown)
        };
        // The nearest wall cells (centres at x = 1.51, y = ±0.01, z =
        // 0.5 ± 0.01) are |(0.71, 0.01, 0.01)| − 0.05 − half a cell diagonal
        // (0.0174) from a 5 cm ball at (0.8, 0, 0.5) (the unknown above and
        // below the view is nearer).
        let expected = (0.71f64.powi(2) + 2.0 * 0.01f64.powi(2)).sqrt() - 0.05 - 0.02 * 0.87;
        assert!(
            (clearance(0.8, 0.05, Unknown::Blocks) - 0.2).abs() < 1e-12,
            "capped"
        );
        let far = map.clearance(&Vector3::new(0.8, 0.0, 0.5), 0.05, 1.0, Unknown::Passes);
        assert!((far - expected).abs() < 1e-9, "{far} vs {expected}");
        assert_eq!(
            clearance(1.45, 0.1, Unknown::Blocks),
            0.0,
            "the wall is near"
        );
        assert_eq!(clearance(2.0, 0.05, Unknown::Blocks), 0.0, "unknown");
        // Unknown space a body may not enter: the unknown above and below
        // the view does not reach a 5 cm ball at (0.8, 0, 0.5), so only the
        // wall counts; inside the unknown behind the wall, 0.
        let no_entry = map.clearance(&Vector3::new(0.8, 0.0, 0.5), 0.05, 1.0, Unknown::NoEntry);
        assert!(
            (no_entry - expected).abs() < 1e-9,
            "{no_entry} vs {expected}"
        );
        assert!(clearance(0.8, 0.05, Unknown::Blocks) < no_entry);
        assert_eq!(
            clearance(2.0, 0.05, Unknown::NoEntry),
            0.0,
            "in the unknown"
        );
        assert_eq!(
            clearance(1.56, 0.05, Unknown::Passes),
            0.0,
            "at the wall's back"
        );
        assert!(
            clearance(2.2, 0.05, Unknown::Passes) > 0.1,
            "unknown passed over"
        );
    }

    #[test]
    fn bricks_decided_at_once_agree_with_every_cell_projected_by_hand() {
        // The reference projects every cell centre into the image by the
        // pinhole formula and frees it when it lies more than half a cell
        // diagonal in front of its pixel's depth (or of the range).
        // A tilted camera over a floor, a box and open sky exercises
        // bricks cleared whole, skipped and mixed.
        let tilt = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.3);
        let pose = Isometry3::from_parts(
            looking_along_x().translation,
            tilt * looking_along_x().rotation,
        );
        let (w, h) = (CAMERA.width, CAMERA.height);
        let mut depth = vec![f32::INFINITY; w * h];
        for v in 0..h {
            for u in 0..w {
                depth[v * w + u] = match (u, v) {
                    (20..40, 10..30) => 0.9,
                    (_, 30..) => 1.2 + (48 - v) as f32 * 0.02,
                    _ => f32::INFINITY,
                };
            }
        }
        let range = 1.8;
        let mut map = grid();
        map.integrate(&CAMERA, &pose, &depth, range, |_| true);
        let f = (h as f64 / 2.0) / (CAMERA.fov_y / 2.0).tan();
        let inverse = pose.inverse();
        let [nx, ny, nz] = map.dims();
        let (mut freed, mut wrong) = (0, 0);
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let c = [x, y, z];
                    let p = inverse * nalgebra::Point3::from(map.center(c));
                    let (u, v) = (
                        f * p.x / p.z + w as f64 / 2.0,
                        f * p.y / p.z + h as f64 / 2.0,
                    );
                    let seen = p.z > 0.0 && u >= 0.0 && v >= 0.0 && u < w as f64 && v < h as f64;
                    let free = seen && {
                        let d = f64::from(depth[v as usize * w + u as usize]).min(range);
                        p.z + 0.02 * 0.87 < d
                    };
                    let occupied = map.cell(c) == Cell::Occupied;
                    // Hits are applied after passes: a hit cell is occupied
                    // whatever the passes said.
                    if !occupied {
                        freed += usize::from(free);
                        wrong += usize::from(free != (map.cell(c) == Cell::Free));
                    }
                }
            }
        }
        assert!(freed > 50_000, "{freed}");
        assert_eq!(wrong, 0, "{wrong} of {freed} cells");
    }

    #[test]
    fn the_own_body_filter_keeps_exactly_the_points_near_a_sphere() {
        // Spheres stacked like a leg and a torso, and points on a grid
        // through them: the filter against every sphere, one by one.
        let spheres = [
            0.0, 0.1, 0.05, 0.05, 0.0, 0.1, 0.3, 0.06, 0.05, 0.0, 0.8, 0.15, -0.1, -0.1, 1.2, 0.1,
        ];
        let pad = 0.03;
        let own = own_body(&spheres, pad);
        let mut inside = 0;
        for i in -10..=10 {
            for j in -10..=10 {
                for k in -2..=30 {
                    let p = Vector3::new(i as f64 * 0.03, j as f64 * 0.03, k as f64 * 0.05);
                    let near = spheres
                        .chunks(4)
                        .any(|s| (p - Vector3::new(s[0], s[1], s[2])).norm() <= s[3] + pad);
                    assert_eq!(own(&p), near, "{p:?}");
                    inside += usize::from(near);
                }
            }
        }
        assert!(inside > 100, "{inside}");
    }
}
