//! Search trees over state-time vertices (q, t) with the index of the task
//! sample each lies on, and nearest-vertex queries that respect the
//! direction of time (a vertex can only reach states after its own time).

/// One vertex.
#[derive(Debug, Clone, PartialEq)]
pub struct Vertex {
    /// Configuration (or state: positions then velocities).
    pub q: Vec<f64>,
    /// Time, s.
    pub t: f64,
    /// Index of the task sample it lies on.
    pub sample: usize,
    /// Its parent (`None` for the root).
    pub parent: Option<usize>,
}

/// A tree of vertices, the root first.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tree {
    /// Every vertex; parents come before children.
    pub vertices: Vec<Vertex>,
}

impl Tree {
    /// A tree holding only `root`.
    pub fn new(q: Vec<f64>, t: f64, sample: usize) -> Self {
        Tree {
            vertices: vec![Vertex {
                q,
                t,
                sample,
                parent: None,
            }],
        }
    }

    /// Adds a vertex and returns its index.
    pub fn add(&mut self, q: Vec<f64>, t: f64, sample: usize, parent: usize) -> usize {
        self.vertices.push(Vertex {
            q,
            t,
            sample,
            parent: Some(parent),
        });
        self.vertices.len() - 1
    }

    /// The vertex nearest to (q, t) by ‖Δq‖² + (time_weight·Δt)² among
    /// those earlier than `t` (all of them when `forward_in_time` is
    /// false), if any.
    pub fn nearest(
        &self,
        q: &[f64],
        t: f64,
        time_weight: f64,
        forward_in_time: bool,
    ) -> Option<usize> {
        let mut best = (f64::INFINITY, None);
        for (i, v) in self.vertices.iter().enumerate() {
            if forward_in_time && v.t >= t {
                continue;
            }
            let dt = time_weight * (t - v.t);
            let mut d = dt * dt;
            for (a, b) in v.q.iter().zip(q) {
                d += (a - b) * (a - b);
                if d >= best.0 {
                    break;
                }
            }
            if d < best.0 {
                best = (d, Some(i));
            }
        }
        best.1
    }

    /// The vertices from the root to `leaf`, in that order.
    pub fn path_to(&self, leaf: usize) -> Vec<usize> {
        let mut path: Vec<usize> =
            std::iter::successors(Some(leaf), |&i| self.vertices[i].parent).collect();
        path.reverse();
        path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_respects_time_and_matches_a_plain_scan() {
        let mut tree = Tree::new(vec![0.0, 0.0], 0.0, 0);
        let a = tree.add(vec![1.0, 0.0], 1.0, 1, 0);
        let b = tree.add(vec![1.1, 0.0], 3.0, 2, a);
        let _c = tree.add(vec![5.0, 5.0], 0.5, 1, 0);
        // Nearest in q is b, but b is later than t = 2: a it is.
        assert_eq!(tree.nearest(&[1.1, 0.0], 2.0, 0.0, true), Some(a));
        assert_eq!(tree.nearest(&[1.1, 0.0], 2.0, 0.0, false), Some(b));
        // Nothing is earlier than the root's time.
        assert_eq!(tree.nearest(&[0.0, 0.0], 0.0, 1.0, true), None);
        // Time weight trades configuration distance for time.
        assert_eq!(tree.nearest(&[1.05, 0.0], 10.0, 10.0, false), Some(b));
        assert_eq!(tree.path_to(b), vec![0, a, b]);
    }

    #[test]
    fn nearest_equals_an_exhaustive_search_on_random_trees() {
        let mut rng = crate::SplitMix64::new(5);
        let mut tree = Tree::new(vec![0.0; 4], 0.0, 0);
        for k in 1..500 {
            let q: Vec<f64> = (0..4).map(|_| rng.range(-2.0, 2.0)).collect();
            let parent = rng.index(k);
            tree.add(q, rng.range(0.0, 10.0), 0, parent);
        }
        for _ in 0..100 {
            let q: Vec<f64> = (0..4).map(|_| rng.range(-2.0, 2.0)).collect();
            let t = rng.range(0.0, 10.0);
            let distance = |v: &Vertex| {
                v.q.iter()
                    .zip(&q)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
                    + (0.5 * (t - v.t)).powi(2)
            };
            let exhaustive = (0..tree.vertices.len())
                .filter(|&i| tree.vertices[i].t < t)
                .min_by(|&i, &j| {
                    distance(&tree.vertices[i]).total_cmp(&distance(&tree.vertices[j]))
                });
            assert_eq!(tree.nearest(&q, t, 0.5, true), exhaustive);
        }
    }
}
