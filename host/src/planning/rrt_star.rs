//! RRT* (Karaman & Frazzoli 2011): RRT whose new vertices take the cheapest
//! parent among their neighbours and rewire those neighbours through
//! themselves when that is cheaper, so that the path cost (joint-space
//! length, max-norm) keeps falling. Anytime: it searches until its
//! termination condition (time limit, iteration limit or the caller's stop)
//! and returns the cheapest path to the goal found by then.

use super::nearest::{Neighbours, max_norm};
use super::{
    Checker, PlanResult, PlanStatus, PlannerSettings, Termination, outcome, path_back, prepare,
    shortcut,
};

/// A tree with costs-to-come and children, for rewiring.
struct CostTree {
    nodes: Vec<Vec<f64>>,
    parents: Vec<usize>,
    children: Vec<Vec<usize>>,
    costs: Vec<f64>,
    index: Neighbours,
}

impl CostTree {
    fn new(root: &[f64]) -> Self {
        let mut index = Neighbours::new(root.len());
        index.add(root, 0);
        CostTree {
            nodes: vec![root.to_vec()],
            parents: vec![0],
            children: vec![Vec::new()],
            costs: vec![0.0],
            index,
        }
    }

    fn add(&mut self, q: Vec<f64>, parent: usize) -> usize {
        let i = self.nodes.len();
        self.index.add(&q, i);
        self.costs
            .push(self.costs[parent] + max_norm(&self.nodes[parent], &q));
        self.nodes.push(q);
        self.parents.push(parent);
        self.children.push(Vec::new());
        self.children[parent].push(i);
        i
    }

    /// Makes `parent` the parent of `node`, updating the subtree's costs.
    fn rewire(&mut self, node: usize, parent: usize) {
        let old = self.parents[node];
        self.children[old].retain(|&c| c != node);
        self.parents[node] = parent;
        self.children[parent].push(node);
        let mut stack = vec![node];
        while let Some(i) = stack.pop() {
            let p = self.parents[i];
            self.costs[i] = self.costs[p] + max_norm(&self.nodes[p], &self.nodes[i]);
            stack.extend_from_slice(&self.children[i]);
        }
    }

    fn path_to(&self, node: usize) -> Vec<Vec<f64>> {
        path_back(node, 0, |i| self.parents[i], |i| &self.nodes[i])
    }
}

/// Plans from `start` to `goal`, improving the path until the time budget
/// runs out.
pub fn rrt_star(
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
    let dof = start.len() as f64;
    let mut tree = CostTree::new(start);
    // (cost, vertex joined to the goal) of the best solution so far.
    let mut best: Option<(f64, usize)> = None;
    while !stop.should_stop() {
        let sample = sampler.toward(goal);
        let Some(nearest) = tree.index.nearest(&sample) else {
            break;
        };
        let from = &tree.nodes[nearest];
        let d = max_norm(from, &sample);
        let q: Vec<f64> = if d <= settings.range {
            sample
        } else {
            let u = settings.range / d;
            from.iter()
                .zip(&sample)
                .map(|(a, b)| a + (b - a) * u)
                .collect()
        };
        if !checker.edge_valid(&tree.nodes[nearest].clone(), &q, settings.resolution) {
            continue;
        }
        // The shrinking neighbourhood of RRT*, never wider than the range.
        let n = tree.nodes.len() as f64 + 1.0;
        let radius = (settings.range * 2.0 * (n.ln() / n).powf(1.0 / dof)).min(settings.range);
        let near = tree.index.within(&q, radius);
        let cost_via = |tree: &CostTree, i: usize| tree.costs[i] + max_norm(&tree.nodes[i], &q);
        // Cheapest valid parent, trying candidates cheapest first.
        let mut candidates: Vec<(f64, usize)> =
            near.iter().map(|&i| (cost_via(&tree, i), i)).collect();
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut parent = nearest;
        for &(cost, i) in &candidates {
            if cost >= cost_via(&tree, nearest) {
                break;
            }
            if checker.edge_valid(&tree.nodes[i].clone(), &q, settings.resolution) {
                parent = i;
                break;
            }
        }
        let new = tree.add(q, parent);
        for &i in &near {
            let through = tree.costs[new] + max_norm(&tree.nodes[new], &tree.nodes[i]);
            if i != parent
                && through < tree.costs[i]
                && checker.edge_valid(
                    &tree.nodes[new].clone(),
                    &tree.nodes[i].clone(),
                    settings.resolution,
                )
            {
                tree.rewire(i, new);
            }
        }
        let to_goal = max_norm(&tree.nodes[new], goal);
        if to_goal <= settings.range
            && best.is_none_or(|(cost, _)| tree.costs[new] + to_goal < cost)
            && checker.edge_valid(&tree.nodes[new].clone(), goal, settings.resolution)
        {
            best = Some((tree.costs[new] + to_goal, new));
        }
    }
    let size = tree.nodes.len();
    match best {
        Some((_, joined)) => {
            let mut path = tree.path_to(joined);
            path.push(goal.to_vec());
            let path = shortcut(path, checker, settings, &mut sampler.rng);
            outcome(checker, stop, PlanStatus::ExactSolution, path, size)
        }
        None => outcome(checker, stop, PlanStatus::Timeout, Vec::new(), size),
    }
}
