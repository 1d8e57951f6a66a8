//! Nearest-neighbour queries over a planner's vertices in the max-norm
//! (Chebyshev) joint-space metric: a kd-tree (kiddo) for robots with up to
//! 16 joints (kiddo fixes the dimension at compile time, so one tree type
//! per joint count), a linear scan beyond.

use kiddo::{Chebyshev, KdTree};

/// Vertices by index, for nearest-neighbour and radius queries. (kiddo
/// refuses more than a bucket of identical points, so exact repeats are
/// kept out of the tree: a query finds the first of them.)
pub struct Neighbours {
    index: Index,
}

/// Generates the per-dimension kd-tree variants and the dispatch over them.
macro_rules! trees {
    ($($k:literal => $variant:ident),* $(,)?) => {
        /// The tree for the robot's joint count.
        enum Index {
            $($variant(Box<KdTree<f64, $k>>),)*
            /// More joints than any tree: flat rows, scanned.
            Scan { dof: usize, rows: Vec<(usize, Vec<f64>)> },
        }

        impl Index {
            fn new(dof: usize) -> Self {
                match dof {
                    $($k => Index::$variant(Box::new(KdTree::new())),)*
                    _ => Index::Scan { dof, rows: Vec::new() },
                }
            }

            fn add(&mut self, q: &[f64], item: usize) {
                match self {
                    $(Index::$variant(tree) => tree.add(&point::<$k>(q), item as u64),)*
                    Index::Scan { rows, .. } => rows.push((item, q.to_vec())),
                }
            }

            /// (item, distance) of the nearest vertex.
            fn nearest(&self, q: &[f64]) -> Option<(usize, f64)> {
                match self {
                    $(Index::$variant(tree) => {
                        if tree.size() == 0 {
                            return None;
                        }
                        let found = tree.nearest_one::<Chebyshev>(&point::<$k>(q));
                        Some((found.item as usize, found.distance))
                    })*
                    Index::Scan { rows, .. } => rows
                        .iter()
                        .map(|(i, row)| (*i, max_norm(row, q)))
                        .min_by(|a, b| a.1.total_cmp(&b.1)),
                }
            }

            /// Items within `radius` (max-norm) of `q`, nearest first.
            fn within(&self, q: &[f64], radius: f64) -> Vec<usize> {
                match self {
                    $(Index::$variant(tree) => tree
                        .within::<Chebyshev>(&point::<$k>(q), radius)
                        .into_iter()
                        .map(|n| n.item as usize)
                        .collect(),)*
                    Index::Scan { rows, .. } => {
                        let mut found: Vec<(usize, f64)> = rows
                            .iter()
                            .map(|(i, row)| (*i, max_norm(row, q)))
                            .filter(|(_, d)| *d <= radius)
                            .collect();
                        found.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
                        found.into_iter().map(|(i, _)| i).collect()
                    }
                }
            }

            /// The `n` nearest items, nearest first.
            fn nearest_n(&self, q: &[f64], n: usize) -> Vec<usize> {
                match self {
                    $(Index::$variant(tree) => tree
                        .nearest_n::<Chebyshev>(&point::<$k>(q), n)
                        .into_iter()
                        .map(|n| n.item as usize)
                        .collect(),)*
                    Index::Scan { rows, .. } => {
                        let mut found: Vec<(usize, f64)> =
                            rows.iter().map(|(i, row)| (*i, max_norm(row, q))).collect();
                        found.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
                        found.into_iter().take(n).map(|(i, _)| i).collect()
                    }
                }
            }

            fn dof(&self) -> usize {
                match self {
                    $(Index::$variant(_) => $k,)*
                    Index::Scan { dof, .. } => *dof,
                }
            }
        }
    };
}

trees!(
    1 => D1, 2 => D2, 3 => D3, 4 => D4, 5 => D5, 6 => D6, 7 => D7, 8 => D8,
    9 => D9, 10 => D10, 11 => D11, 12 => D12, 13 => D13, 14 => D14, 15 => D15, 16 => D16,
);

/// A joint vector as a fixed-size point (its length was checked on entry).
fn point<const K: usize>(q: &[f64]) -> [f64; K] {
    let mut p = [0.0; K];
    p.copy_from_slice(q);
    p
}

/// Max-norm distance.
pub fn max_norm(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

impl Neighbours {
    /// An empty index for `dof`-joint vectors.
    pub fn new(dof: usize) -> Self {
        Neighbours {
            index: Index::new(dof),
        }
    }

    /// Adds vertex `item` at `q` (`q.len()` must be the index's joint count).
    pub fn add(&mut self, q: &[f64], item: usize) {
        debug_assert_eq!(q.len(), self.index.dof());
        if self.index.nearest(q).is_some_and(|(_, d)| d == 0.0) {
            return;
        }
        self.index.add(q, item);
    }

    /// The vertex nearest `q`, if any was added.
    pub fn nearest(&self, q: &[f64]) -> Option<usize> {
        self.index.nearest(q).map(|(i, _)| i)
    }

    /// Vertices within `radius` of `q`, nearest first.
    pub fn within(&self, q: &[f64], radius: f64) -> Vec<usize> {
        self.index.within(q, radius)
    }

    /// The `n` vertices nearest `q`, nearest first.
    pub fn nearest_n(&self, q: &[f64], n: usize) -> Vec<usize> {
        self.index.nearest_n(q, n)
    }
}

#[cfg(test)]
mod tests {
    use super::{Neighbours, max_norm};
    use crate::rng::SplitMix64;

    /// The kd-tree (7 joints) and the scan (20 joints) against brute force.
    #[test]
    fn queries_agree_with_a_brute_force_scan() {
        for dof in [7, 20] {
            let mut rng = SplitMix64::new(dof as u64);
            let points: Vec<Vec<f64>> = (0..600)
                .map(|_| (0..dof).map(|_| rng.range(-3.0, 3.0)).collect())
                .collect();
            let mut index = Neighbours::new(dof);
            for (i, p) in points.iter().enumerate() {
                index.add(p, i);
            }
            for _ in 0..100 {
                let q: Vec<f64> = (0..dof).map(|_| rng.range(-3.0, 3.0)).collect();
                let mut by_distance: Vec<(f64, usize)> = points
                    .iter()
                    .enumerate()
                    .map(|(i, p)| (max_norm(p, &q), i))
                    .collect();
                by_distance.sort_by(|a, b| a.0.total_cmp(&b.0));
                let nearest = index.nearest(&q).unwrap();
                assert_eq!(max_norm(&points[nearest], &q), by_distance[0].0, "{dof}");
                let five: Vec<f64> = index
                    .nearest_n(&q, 5)
                    .iter()
                    .map(|&i| max_norm(&points[i], &q))
                    .collect();
                let expected: Vec<f64> = by_distance[..5].iter().map(|d| d.0).collect();
                assert_eq!(five, expected, "{dof}");
                let radius = by_distance[20].0;
                let mut inside = index.within(&q, radius);
                inside.sort();
                let mut expected: Vec<usize> = by_distance
                    .iter()
                    .filter(|d| d.0 <= radius)
                    .map(|d| d.1)
                    .collect();
                expected.sort();
                assert_eq!(inside, expected, "{dof}");
            }
        }
    }

    #[test]
    fn repeated_points_do_not_overflow_a_bucket() {
        let mut index = Neighbours::new(3);
        for i in 0..100 {
            index.add(&[1.0, 2.0, 3.0], i);
        }
        assert_eq!(index.nearest(&[1.0, 2.0, 3.1]), Some(0));
    }
}
