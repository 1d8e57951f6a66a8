//! Search trees over state-time vertices (q, t) with the index of the task
//! sample each lies on, and nearest-vertex queries that respect the
//! direction of time (a vertex can only reach states after its own time).
//!
//! Nearest-vertex queries go through a kd-tree over the vertices' states:
//! each node keeps the bounding box of its states and the range of their
//! times, so a query skips every subtree that is too far away or, forward
//! in time, too late. It answers exactly what a scan of every vertex would:
//! the same distance, summed in the same order, and the lowest index among
//! equally near vertices. A tree grown lopsided (vertices drifting along
//! one axis keep splitting the same leaf) is rebuilt balanced.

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

/// A tree of vertices, the root first, with its nearest-vertex index.
#[derive(Debug, Clone, PartialEq)]
pub struct Tree {
    /// Every vertex; parents come before children.
    vertices: Vec<Vertex>,
    index: StateIndex,
}

impl Tree {
    /// A tree holding only `root`.
    pub fn new(q: Vec<f64>, t: f64, sample: usize) -> Self {
        let mut tree = Tree {
            index: StateIndex::new(q.len()),
            vertices: Vec::new(),
        };
        tree.push(Vertex {
            q,
            t,
            sample,
            parent: None,
        });
        tree
    }

    /// Adds a vertex and returns its index.
    pub fn add(&mut self, q: Vec<f64>, t: f64, sample: usize, parent: usize) -> usize {
        self.push(Vertex {
            q,
            t,
            sample,
            parent: Some(parent),
        })
    }

    fn push(&mut self, vertex: Vertex) -> usize {
        self.vertices.push(vertex);
        let i = self.vertices.len() - 1;
        self.index.insert(i, &self.vertices);
        i
    }

    /// Every vertex, in the order they were added (parents first).
    pub fn vertices(&self) -> &[Vertex] {
        &self.vertices
    }

    /// The vertex nearest to (q, t) by ‖Δq‖² + (time_weight·Δt)² among
    /// those earlier than `t` (all of them when `forward_in_time` is
    /// false), if any; of equally near ones, the first added.
    pub fn nearest(
        &self,
        q: &[f64],
        t: f64,
        time_weight: f64,
        forward_in_time: bool,
    ) -> Option<usize> {
        let query = Query {
            q,
            t,
            weight: time_weight,
            forward: forward_in_time,
        };
        self.index.nearest(&query, &self.vertices)
    }

    /// The vertices from the root to `leaf`, in that order.
    pub fn path_to(&self, leaf: usize) -> Vec<usize> {
        let mut path: Vec<usize> =
            std::iter::successors(Some(leaf), |&i| self.vertices[i].parent).collect();
        path.reverse();
        path
    }
}

/// States per leaf of the kd-tree before it splits.
const LEAF_SIZE: usize = 12;

/// Trees up to this size are scanned: with 7 joints and time, the
/// kd-tree's pruning pays only beyond (measured before this threshold,
/// `benches/nearest.rs`: at 300 vertices a scan took 3.8 µs and the
/// kd-tree 4.7 µs; at 3 000, 33 µs and 17 µs).
const SCAN_UP_TO: usize = 1000;

/// A kd-tree over vertex states that grows as vertices are added.
#[derive(Debug, Clone, PartialEq)]
struct StateIndex {
    dof: usize,
    /// The root first.
    nodes: Vec<Node>,
}

/// A node: the bounds of every state below it, and its children or its
/// vertices.
#[derive(Debug, Clone, PartialEq)]
struct Node {
    lower: Vec<f64>,
    upper: Vec<f64>,
    earliest: f64,
    latest: f64,
    kind: NodeKind,
}

#[derive(Debug, Clone, PartialEq)]
enum NodeKind {
    /// Vertex indices.
    Leaf(Vec<usize>),
    /// States with `q[axis] < value` on the left, the others on the right.
    Split {
        axis: usize,
        value: f64,
        left: usize,
        right: usize,
    },
}

/// A nearest-vertex question.
struct Query<'q> {
    q: &'q [f64],
    t: f64,
    weight: f64,
    forward: bool,
}

impl Query<'_> {
    /// The squared distance to `v`, summed as a plain scan sums it (the
    /// time term first, then each coordinate), stopping once over `limit`.
    fn distance(&self, v: &Vertex, limit: f64) -> f64 {
        let dt = self.weight * (self.t - v.t);
        let mut d = dt * dt;
        for (a, b) in v.q.iter().zip(self.q) {
            d += (a - b) * (a - b);
            if d > limit {
                break;
            }
        }
        d
    }

    /// Makes vertex `i` the best if it is eligible and nearer, or as near
    /// and added earlier.
    fn offer(&self, i: usize, v: &Vertex, best: &mut (f64, Option<usize>)) {
        if self.forward && v.t >= self.t {
            return;
        }
        let d = self.distance(v, best.0);
        if d < best.0 || (d == best.0 && best.1.is_some_and(|b| i < b)) {
            *best = (d, Some(i));
        }
    }

    /// A lower bound of the distance to any state within `node`'s bounds,
    /// summed in the same order (so it never exceeds a computed distance).
    fn bound(&self, node: &Node) -> f64 {
        let gap_t = if self.t > node.latest {
            self.t - node.latest
        } else if self.t < node.earliest {
            node.earliest - self.t
        } else {
            0.0
        };
        let dt = self.weight * gap_t;
        let mut d = dt * dt;
        for ((lo, hi), x) in node.lower.iter().zip(&node.upper).zip(self.q) {
            let gap = if *x < *lo {
                lo - x
            } else if *x > *hi {
                x - hi
            } else {
                0.0
            };
            d += gap * gap;
        }
        d
    }
}

impl StateIndex {
    /// An empty index of `dof`-dimensional states.
    fn new(dof: usize) -> Self {
        StateIndex {
            dof,
            nodes: Vec::new(),
        }
    }

    fn leaf(&self, items: Vec<usize>, vertices: &[Vertex]) -> Node {
        let mut node = Node {
            lower: vec![f64::INFINITY; self.dof],
            upper: vec![f64::NEG_INFINITY; self.dof],
            earliest: f64::INFINITY,
            latest: f64::NEG_INFINITY,
            kind: NodeKind::Leaf(Vec::new()),
        };
        for &i in &items {
            node.include(&vertices[i]);
        }
        node.kind = NodeKind::Leaf(items);
        node
    }

    /// Adds vertex `i` (already in `vertices`).
    fn insert(&mut self, i: usize, vertices: &[Vertex]) {
        let vertex = &vertices[i];
        if self.nodes.is_empty() {
            let root = self.leaf(vec![i], vertices);
            self.nodes.push(root);
            return;
        }
        let (mut at, mut depth) = (0, 0);
        loop {
            let node = &mut self.nodes[at];
            node.include(vertex);
            match &mut node.kind {
                NodeKind::Split {
                    axis,
                    value,
                    left,
                    right,
                } => {
                    at = if vertex.q[*axis] < *value {
                        *left
                    } else {
                        *right
                    }
                }
                NodeKind::Leaf(items) => {
                    items.push(i);
                    if items.len() > LEAF_SIZE {
                        self.split(at, vertices);
                    }
                    break;
                }
            }
            depth += 1;
        }
        // A balanced tree of n states is about log2(n / LEAF_SIZE) deep;
        // three times that and more means one side keeps growing: rebuild.
        // (Not sooner: leaves grown in insertion order hold vertices of
        // similar times, which the forward-in-time pruning likes.)
        let balanced = (vertices.len() / LEAF_SIZE + 1).ilog2() as usize;
        if depth > 3 * balanced + 16 {
            self.rebuild(vertices);
        }
    }

    /// Rebuilds the tree over every vertex, split at medians from the top.
    fn rebuild(&mut self, vertices: &[Vertex]) {
        self.nodes.clear();
        let root = self.leaf((0..vertices.len()).collect(), vertices);
        self.nodes.push(root);
        let mut pending = vec![0];
        while let Some(at) = pending.pop() {
            if matches!(&self.nodes[at].kind, NodeKind::Leaf(items) if items.len() > LEAF_SIZE) {
                self.split(at, vertices);
                if let NodeKind::Split { left, right, .. } = self.nodes[at].kind {
                    pending.extend([left, right]);
                }
            }
        }
    }

    /// Splits leaf `at` at the median of its widest axis (a leaf of equal
    /// states stays whole).
    fn split(&mut self, at: usize, vertices: &[Vertex]) {
        let node = &self.nodes[at];
        let NodeKind::Leaf(items) = &node.kind else {
            return;
        };
        let Some(axis) = (0..self.dof)
            .filter(|&k| node.upper[k] > node.lower[k])
            .max_by(|&a, &b| {
                (node.upper[a] - node.lower[a]).total_cmp(&(node.upper[b] - node.lower[b]))
            })
        else {
            return;
        };
        let mut values: Vec<f64> = items.iter().map(|&i| vertices[i].q[axis]).collect();
        values.sort_by(f64::total_cmp);
        let mut value = values[values.len() / 2];
        if value <= values[0] {
            // Too many equal to the least: split just above it.
            value = values
                .iter()
                .copied()
                .find(|v| *v > values[0])
                .unwrap_or(value);
        }
        let (left, right): (Vec<usize>, Vec<usize>) =
            items.iter().partition(|&&i| vertices[i].q[axis] < value);
        let (left, right) = (self.leaf(left, vertices), self.leaf(right, vertices));
        let n = self.nodes.len();
        self.nodes.push(left);
        self.nodes.push(right);
        self.nodes[at].kind = NodeKind::Split {
            axis,
            value,
            left: n,
            right: n + 1,
        };
    }

    /// The nearest eligible vertex, as a scan of `vertices` would find it.
    fn nearest(&self, query: &Query<'_>, vertices: &[Vertex]) -> Option<usize> {
        let mut best = (f64::INFINITY, None);
        if vertices.len() <= SCAN_UP_TO {
            for (i, v) in vertices.iter().enumerate() {
                query.offer(i, v, &mut best);
            }
        } else if !self.nodes.is_empty() {
            self.search(0, query, vertices, &mut best);
        }
        best.1
    }

    fn search(
        &self,
        at: usize,
        query: &Query<'_>,
        vertices: &[Vertex],
        best: &mut (f64, Option<usize>),
    ) {
        let node = &self.nodes[at];
        if query.forward && node.earliest >= query.t {
            return;
        }
        match &node.kind {
            NodeKind::Leaf(items) => {
                for &i in items {
                    query.offer(i, &vertices[i], best);
                }
            }
            NodeKind::Split { left, right, .. } => {
                let (a, b) = (
                    query.bound(&self.nodes[*left]),
                    query.bound(&self.nodes[*right]),
                );
                let order = if a <= b {
                    [(*left, a), (*right, b)]
                } else {
                    [(*right, b), (*left, a)]
                };
                for (child, bound) in order {
                    // Equal bounds are searched: an equally near vertex
                    // added earlier must win.
                    if bound <= best.0 {
                        self.search(child, query, vertices, best);
                    }
                }
            }
        }
    }
}

impl StateIndex {
    /// The deepest leaf's depth (the root's is 0).
    #[cfg(test)]
    fn depth(&self) -> usize {
        let mut deepest = 0;
        let mut pending = vec![(0, 0)];
        while let Some((at, depth)) = pending.pop() {
            deepest = deepest.max(depth);
            if let NodeKind::Split { left, right, .. } = self.nodes[at].kind {
                pending.extend([(left, depth + 1), (right, depth + 1)]);
            }
        }
        deepest
    }
}

impl Node {
    /// Widens the bounds to hold `v`.
    fn include(&mut self, v: &Vertex) {
        for ((lo, hi), x) in self.lower.iter_mut().zip(&mut self.upper).zip(&v.q) {
            *lo = lo.min(*x);
            *hi = hi.max(*x);
        }
        self.earliest = self.earliest.min(v.t);
        self.latest = self.latest.max(v.t);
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

    /// The plain scan the index replaces: the first vertex of the least
    /// distance, summed the same way.
    fn scan(tree: &Tree, q: &[f64], t: f64, weight: f64, forward: bool) -> Option<usize> {
        let mut best = (f64::INFINITY, None);
        for (i, v) in tree.vertices().iter().enumerate() {
            if forward && v.t >= t {
                continue;
            }
            let dt = weight * (t - v.t);
            let mut d = dt * dt;
            for (a, b) in v.q.iter().zip(q) {
                d += (a - b) * (a - b);
            }
            if d < best.0 {
                best = (d, Some(i));
            }
        }
        best.1
    }

    #[test]
    fn nearest_equals_a_scan_of_every_vertex_on_random_trees() {
        let mut rng = crate::SplitMix64::new(5);
        for dof in [1, 4, 9] {
            let mut tree = Tree::new(vec![0.0; dof], 0.0, 0);
            for k in 1..3000 {
                // Coarse values, so that ties and repeated states occur.
                let q: Vec<f64> = (0..dof)
                    .map(|_| (rng.range(-2.0, 2.0) * 4.0).round() / 4.0)
                    .collect();
                let parent = rng.index(k);
                tree.add(q, (rng.range(0.0, 10.0) * 2.0).round() / 2.0, 0, parent);
            }
            for _ in 0..300 {
                let q: Vec<f64> = (0..dof).map(|_| rng.range(-2.5, 2.5)).collect();
                let t = rng.range(0.0, 11.0);
                for (weight, forward) in [(0.5, true), (0.0, false), (0.2, false), (0.0, true)] {
                    assert_eq!(
                        tree.nearest(&q, t, weight, forward),
                        scan(&tree, &q, t, weight, forward),
                        "dof {dof}, t {t}, weight {weight}, forward {forward}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_tree_drifting_along_one_axis_is_rebuilt_balanced_and_still_exact() {
        // Each vertex a little further along x: without rebuilding, every
        // one lands in the same edge leaf and the tree grows a level per
        // few vertices.
        let mut tree = Tree::new(vec![0.0, 0.0], 0.0, 0);
        for k in 1..20_000 {
            let x = k as f64 * 1e-3;
            tree.add(vec![x, (x * 7.0).sin()], x, 0, k - 1);
        }
        let depth = tree.index.depth();
        assert!(depth < 70, "depth {depth} for 20 000 vertices");
        for k in 0..50 {
            let q = [k as f64 * 0.4, 0.3];
            let t = k as f64 * 0.4;
            assert_eq!(
                tree.nearest(&q, t, 0.5, true),
                scan(&tree, &q, t, 0.5, true)
            );
        }
    }

    #[test]
    fn identical_states_stay_in_one_leaf_and_the_first_is_nearest() {
        let mut tree = Tree::new(vec![1.0, 1.0], 0.0, 0);
        for k in 1..100 {
            tree.add(vec![1.0, 1.0], 0.0, 0, k - 1);
        }
        assert_eq!(tree.nearest(&[1.0, 1.0], 1.0, 0.0, true), Some(0));
        assert_eq!(tree.vertices().len(), 100);
    }
}
