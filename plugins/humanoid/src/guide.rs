//! The walking guide: a grid over the floor marking where the robot's
//! occupancy volume fits, and each free cell's walking distance to the goal
//! region (Dijkstra, 8-connected). The task compatibility γ uses it so that
//! the tree is drawn around obstacles rather than into them.

use gantry_plugin_api::prelude::nalgebra::Vector2;

/// Distances to the goal over a floor grid.
#[derive(Debug, Clone)]
pub struct Guide {
    origin: Vector2<f64>,
    resolution: f64,
    width: usize,
    height: usize,
    distance: Vec<f64>,
}

impl Guide {
    /// A guide over the rectangle `[low, high]` at `resolution`: `free`
    /// tells whether the robot fits at a point, `goal` whether a point is
    /// in the goal region.
    pub fn new(
        low: Vector2<f64>,
        high: Vector2<f64>,
        resolution: f64,
        mut free: impl FnMut(Vector2<f64>) -> bool,
        goal: impl Fn(Vector2<f64>) -> bool,
    ) -> Self {
        let width = ((high.x - low.x) / resolution).ceil() as usize + 1;
        let height = ((high.y - low.y) / resolution).ceil() as usize + 1;
        let centre = |i: usize, j: usize| low + Vector2::new(i as f64, j as f64) * resolution;
        let mut open = vec![false; width * height];
        for j in 0..height {
            for i in 0..width {
                open[j * width + i] = free(centre(i, j));
            }
        }
        let mut distance = vec![f64::INFINITY; width * height];
        let mut heap = std::collections::BinaryHeap::new();
        for j in 0..height {
            for i in 0..width {
                // The goal region counts whether or not the body fits there:
                // the hand reaches into it.
                if goal(centre(i, j)) {
                    distance[j * width + i] = 0.0;
                    heap.push(Entry(0.0, j * width + i));
                }
            }
        }
        while let Some(Entry(d, cell)) = heap.pop() {
            if d > distance[cell] {
                continue;
            }
            let (i, j) = ((cell % width) as i64, (cell / width) as i64);
            for (di, dj) in [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (1, 1),
                (1, -1),
                (-1, 1),
                (-1, -1),
            ] {
                let (ni, nj) = (i + di, j + dj);
                if ni < 0 || nj < 0 || ni >= width as i64 || nj >= height as i64 {
                    continue;
                }
                let next = nj as usize * width + ni as usize;
                // Cells where the robot does not fit cost BLOCKED times
                // more: the distance stays finite (a robot standing too
                // close still has a way out) but leads around obstacles.
                let cost = if open[next] { 1.0 } else { BLOCKED };
                let nd = d + cost * resolution * ((di * di + dj * dj) as f64).sqrt();
                if nd < distance[next] {
                    distance[next] = nd;
                    heap.push(Entry(nd, next));
                }
            }
        }
        Guide {
            origin: low,
            resolution,
            width,
            height,
            distance,
        }
    }

    /// The walking distance from `p` to the goal region (crossing cells
    /// where the robot does not fit costs 50 times more; outside the grid,
    /// the straight distance to it plus the border cell's).
    pub fn distance(&self, p: Vector2<f64>) -> f64 {
        let top = Vector2::new(
            self.origin.x + (self.width - 1) as f64 * self.resolution,
            self.origin.y + (self.height - 1) as f64 * self.resolution,
        );
        let clamped = Vector2::new(
            p.x.clamp(self.origin.x, top.x),
            p.y.clamp(self.origin.y, top.y),
        );
        // Bilinear between the four cells around the point (a distance
        // constant over each cell would reward moving across a border).
        let f = (clamped - self.origin) / self.resolution;
        let (i, j) = (
            (f.x.floor() as usize).min(self.width.saturating_sub(2)),
            (f.y.floor() as usize).min(self.height.saturating_sub(2)),
        );
        let (u, v) = (
            (f.x - i as f64).clamp(0.0, 1.0),
            (f.y - j as f64).clamp(0.0, 1.0),
        );
        let at = |i: usize, j: usize| {
            self.distance[j.min(self.height - 1) * self.width + i.min(self.width - 1)]
        };
        let inside = at(i, j) * (1.0 - u) * (1.0 - v)
            + at(i + 1, j) * u * (1.0 - v)
            + at(i, j + 1) * (1.0 - u) * v
            + at(i + 1, j + 1) * u * v;
        (p - clamped).norm() + inside
    }
}

/// The cost factor of crossing a cell where the robot does not fit.
const BLOCKED: f64 = 50.0;

/// A heap entry ordered by smallest distance first.
#[derive(Debug, PartialEq)]
struct Entry(f64, usize);

impl Eq for Entry {}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}
