//! PRM (Kavraki, Švestka, Latombe & Overmars 1996), single-query: the start
//! and goal are the first milestones; each new collision-free sample is
//! joined to its nearest milestones in other connected components, until
//! the start and goal share one; the path is then the shortest through the
//! roadmap (Dijkstra), shortcut.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::nearest::{Neighbours, max_norm};
use super::{
    Checker, PlanResult, PlanStatus, PlannerSettings, Termination, outcome, path_back, prepare,
    shortcut,
};

/// Milestones tried per new sample.
const NEIGHBOURS: usize = 10;

/// The roadmap: milestones, edges and connected components.
struct Roadmap {
    milestones: Vec<Vec<f64>>,
    edges: Vec<Vec<(usize, f64)>>,
    /// Union–find parents of the components.
    component: Vec<usize>,
    index: Neighbours,
}

impl Roadmap {
    fn new(dof: usize) -> Self {
        Roadmap {
            milestones: Vec::new(),
            edges: Vec::new(),
            component: Vec::new(),
            index: Neighbours::new(dof),
        }
    }

    fn add(&mut self, q: Vec<f64>) -> usize {
        let i = self.milestones.len();
        self.index.add(&q, i);
        self.milestones.push(q);
        self.edges.push(Vec::new());
        self.component.push(i);
        i
    }

    fn root(&mut self, mut i: usize) -> usize {
        while self.component[i] != i {
            self.component[i] = self.component[self.component[i]];
            i = self.component[i];
        }
        i
    }

    fn join(&mut self, a: usize, b: usize) {
        let length = max_norm(&self.milestones[a], &self.milestones[b]);
        self.edges[a].push((b, length));
        self.edges[b].push((a, length));
        let (ra, rb) = (self.root(a), self.root(b));
        self.component[ra] = rb;
    }

    /// The shortest milestone sequence from `from` to `to` (Dijkstra).
    fn shortest(&self, from: usize, to: usize) -> Vec<Vec<f64>> {
        #[derive(PartialEq)]
        struct Entry(f64, usize);
        impl Eq for Entry {}
        impl PartialOrd for Entry {
            fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
                Some(self.cmp(other))
            }
        }
        impl Ord for Entry {
            fn cmp(&self, other: &Self) -> Ordering {
                // Smallest cost first, ties by index: deterministic.
                other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
            }
        }
        let mut cost = vec![f64::INFINITY; self.milestones.len()];
        let mut previous = vec![usize::MAX; self.milestones.len()];
        let mut queue = BinaryHeap::from([Entry(0.0, from)]);
        cost[from] = 0.0;
        while let Some(Entry(c, i)) = queue.pop() {
            if i == to {
                break;
            }
            if c > cost[i] {
                continue;
            }
            for &(j, length) in &self.edges[i] {
                if c + length < cost[j] {
                    cost[j] = c + length;
                    previous[j] = i;
                    queue.push(Entry(cost[j], j));
                }
            }
        }
        path_back(to, from, |i| previous[i], |i| &self.milestones[i])
    }
}

/// Plans from `start` to `goal` with a probabilistic roadmap.
pub fn prm(
    checker: &mut Checker<'_>,
    start: &[f64],
    goal: &[f64],
    settings: &PlannerSettings,
    stop: &mut Termination<'_>,
) -> PlanResult {
    let mut sampler = match prepare(checker, start, goal, settings) {
        Ok(sampler) => sampler,
        Err(status) => return outcome(checker, stop, status, Vec::new(), 0),
    };
    let mut map = Roadmap::new(start.len());
    let (s, g) = (map.add(start.to_vec()), map.add(goal.to_vec()));
    if checker.edge_valid(start, goal, settings.resolution) {
        map.join(s, g);
    }
    while map.root(s) != map.root(g) && !stop.should_stop() {
        let sample = sampler.uniform();
        if !checker.valid(&sample) {
            continue;
        }
        let near = map.index.nearest_n(&sample, NEIGHBOURS);
        let new = map.add(sample);
        for other in near {
            if map.root(other) != map.root(new)
                && checker.edge_valid(
                    &map.milestones[other].clone(),
                    &map.milestones[new].clone(),
                    settings.resolution,
                )
            {
                map.join(other, new);
            }
        }
    }
    let size = map.milestones.len();
    if map.root(s) != map.root(g) {
        return outcome(checker, stop, PlanStatus::Timeout, Vec::new(), size);
    }
    let path = shortcut(map.shortest(s, g), checker, settings, &mut sampler.rng);
    outcome(checker, stop, PlanStatus::ExactSolution, path, size)
}
