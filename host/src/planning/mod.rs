//! Built-in sampling planners in joint space (V-REP's path-planning
//! module, OMPL-like): RRT, RRT-Connect, PRM and RRT* for any robot of a
//! scene, against its obstacles at a fixed time and itself, with a
//! termination condition (time limit, iteration limit, the caller's stop),
//! a seed, a range (longest extension) and a resolution (edge-check step),
//! path shortcutting, and an OMPL-style status. The baseline the research
//! planners are compared with.

use std::time::{Duration, Instant};

use nalgebra::Isometry3;

use crate::collision::{Obstacles, RobotCollision};
use crate::kinematics::Workspace;
use crate::rng::SplitMix64;
use crate::scene::RobotModel;

mod nearest;
mod prm;
mod rrt_star;
mod termination;

pub use prm::prm;
pub use rrt_star::rrt_star;
pub use termination::{PlanStatus, Stop, Termination};

use nearest::{Neighbours, max_norm as distance};

/// Planner parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerSettings {
    /// Longest joint-space step of one extension (max-norm), rad or m.
    pub range: f64,
    /// Edge-check resolution: the largest joint change between two checked
    /// configurations, rad or m.
    pub resolution: f64,
    /// Wall-clock budget.
    pub time_limit: Duration,
    /// Iteration limit (`None`: the time limit alone). An iteration draws
    /// one sample; a run limited by iterations is the same on any machine.
    pub max_iterations: Option<u64>,
    /// Seed of the sampler.
    pub seed: u64,
    /// Shortcutting attempts on the found path (0: none).
    pub shortcut_attempts: usize,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        PlannerSettings {
            range: 0.5,
            resolution: 0.02,
            time_limit: Duration::from_secs(5),
            max_iterations: None,
            seed: 0,
            shortcut_attempts: 100,
        }
    }
}

/// The outcome of a planning call.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanResult {
    /// OMPL-style status.
    pub status: PlanStatus,
    /// The path, start to goal (empty without a solution).
    pub path: Vec<Vec<f64>>,
    /// Configurations checked for collision.
    pub collision_checks: u64,
    /// Vertices in both trees.
    pub tree_size: usize,
    /// Iterations (samples drawn).
    pub iterations: u64,
    /// What ended the search.
    pub stopped_by: Stop,
    /// Wall time, s.
    pub seconds: f64,
}

/// The built-in planners, run the same way by [`Planner::solve`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Planner {
    /// RRT with a 5 % goal bias.
    Rrt,
    /// RRT-Connect (bidirectional, greedy connection).
    RrtConnect,
    /// Probabilistic roadmap, single query.
    Prm,
    /// RRT* (asymptotically optimal; uses the whole time budget).
    RrtStar,
}

impl Planner {
    /// Every planner.
    pub const ALL: [Planner; 4] = [
        Planner::Rrt,
        Planner::RrtConnect,
        Planner::Prm,
        Planner::RrtStar,
    ];

    /// The planner's name as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            Planner::Rrt => "rrt",
            Planner::RrtConnect => "rrt-connect",
            Planner::Prm => "prm",
            Planner::RrtStar => "rrt-star",
        }
    }

    /// The planner the CLI calls `name`.
    pub fn from_name(name: &str) -> Option<Planner> {
        Planner::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Plans from `start` to `goal` within the settings' time and
    /// iteration limits.
    pub fn solve(
        self,
        checker: &mut Checker<'_>,
        start: &[f64],
        goal: &[f64],
        settings: &PlannerSettings,
    ) -> PlanResult {
        self.solve_until(checker, start, goal, settings, &|| false)
    }

    /// Like [`Planner::solve`], also stopping as soon as `cancelled` says
    /// so (polled once per iteration).
    pub fn solve_until(
        self,
        checker: &mut Checker<'_>,
        start: &[f64],
        goal: &[f64],
        settings: &PlannerSettings,
        cancelled: &dyn Fn() -> bool,
    ) -> PlanResult {
        let mut stop = Termination::new(settings.time_limit, settings.max_iterations, cancelled);
        checker.deadline = Instant::now().checked_add(settings.time_limit);
        let plan = match self {
            Planner::Rrt => rrt,
            Planner::RrtConnect => rrt_connect,
            Planner::Prm => prm,
            Planner::RrtStar => rrt_star,
        };
        plan(checker, start, goal, settings, &mut stop)
    }
}

/// What a planner needs to check configurations of one robot.
pub struct Checker<'a> {
    /// The robot.
    pub model: &'a RobotModel,
    /// Its base pose.
    pub base: Isometry3<f64>,
    /// Its collision shapes.
    pub collision: &'a RobotCollision,
    /// The obstacles.
    pub obstacles: &'a Obstacles,
    /// The time at which obstacles are taken.
    pub time: f64,
    /// Kinematics buffers.
    pub workspace: Workspace,
    /// Configurations checked so far.
    pub checks: u64,
    /// When edge checks give up (a planner's time limit, a message's
    /// budget): an edge still being checked then counts as invalid and
    /// [`Checker::expired`] is set.
    pub deadline: Option<Instant>,
    /// Set when an edge check gave up at the deadline.
    pub expired: bool,
}

impl<'a> Checker<'a> {
    /// A checker for `model` at `base` against `obstacles` as they are at
    /// simulation time `time`, with its own kinematics buffers.
    pub fn new(
        model: &'a RobotModel,
        base: Isometry3<f64>,
        collision: &'a RobotCollision,
        obstacles: &'a Obstacles,
        time: f64,
    ) -> Self {
        Checker {
            model,
            base,
            collision,
            obstacles,
            time,
            workspace: Workspace::new(model),
            checks: 0,
            deadline: None,
            expired: false,
        }
    }

    /// Whether `q` is inside the joint limits and collision-free.
    pub fn valid(&mut self, q: &[f64]) -> bool {
        self.checks += 1;
        let inside = q
            .iter()
            .zip(&self.model.joints)
            .all(|(v, j)| j.limits.lower <= *v && *v <= j.limits.upper);
        inside
            && self.workspace.forward(self.model, &self.base, q).is_ok()
            && !self
                .collision
                .in_collision(&self.workspace, self.obstacles, self.time)
    }

    /// Whether the straight joint-space segment a → b is valid at
    /// `resolution` (b itself included, a assumed valid). The end is checked
    /// first, then the samples level by level of a bisection (the midpoint,
    /// then the quarter points, …), so that a blocked segment is usually
    /// rejected after a few checks; no memory is needed for the order, and
    /// past the [`Checker::deadline`] the segment counts as invalid, so a
    /// fine resolution costs time, never memory or the time limit.
    pub fn edge_valid(&mut self, a: &[f64], b: &[f64], resolution: f64) -> bool {
        /// Samples checked between two looks at the clock.
        const CLOCK_EVERY: u64 = 256;
        // At most 2^62 samples (a resolution of 1e-300 would overflow).
        let steps = (distance(a, b) / resolution)
            .ceil()
            .clamp(1.0, 2f64.powi(62)) as u64;
        let mut q = vec![0.0; a.len()];
        let mut at = |checker: &mut Self, i: u64| {
            let u = i as f64 / steps as f64;
            for (k, v) in q.iter_mut().enumerate() {
                *v = a[k] + (b[k] - a[k]) * u;
            }
            checker.valid(&q)
        };
        if !at(self, steps) {
            return false;
        }
        // Every index in 1..steps exactly once: at each level the odd
        // multiples of `half`, halving it from the largest power of two
        // below `steps`.
        let mut stride = steps.next_power_of_two();
        let mut checked = 0u64;
        while stride > 1 {
            let half = stride / 2;
            let mut i = half;
            while i < steps {
                if !at(self, i) {
                    return false;
                }
                checked += 1;
                if checked.is_multiple_of(CLOCK_EVERY)
                    && self.deadline.is_some_and(|d| Instant::now() >= d)
                {
                    self.expired = true;
                    return false;
                }
                i += stride;
            }
            stride = half;
        }
        true
    }
}

impl Checker<'_> {
    /// Whether the straight joint-space segment a → b keeps more than
    /// `margin` from the obstacles and other robots all along, not only at
    /// samples: from each checked point at distance d the walk advances by
    /// the fraction (d − margin) / D of the segment, where D = Σ_i bound_i
    /// |b_i − a_i| bounds how far any shape point moves over the whole
    /// segment ([`RobotCollision::sweep_bounds`]), so no point
    /// in between can come nearer than `margin`. A point in collision, one
    /// nearer than `margin` (+1 µm, so that the walk advances), or the
    /// deadline makes it invalid. Joint limits are the caller's.
    pub fn edge_clear(&mut self, a: &[f64], b: &[f64], margin: f64) -> bool {
        /// How much nearer than the certified distance a point may be and
        /// still advance the walk, m.
        const SLACK: f64 = 1e-6;
        /// Points walked at most (an edge that creeps along the margin
        /// beyond them is refused).
        const MAX_POINTS: u32 = 100_000;
        let sweep: f64 = a
            .iter()
            .zip(b)
            .zip(self.collision.sweep_bounds())
            .map(|((x, y), k)| (y - x).abs() * k)
            .sum();
        let mut q = a.to_vec();
        let mut u = 0.0_f64;
        for _ in 0..MAX_POINTS {
            for (k, v) in q.iter_mut().enumerate() {
                *v = a[k] + (b[k] - a[k]) * u;
            }
            self.checks += 1;
            if self.workspace.forward(self.model, &self.base, &q).is_err()
                || self
                    .collision
                    .in_collision(&self.workspace, self.obstacles, self.time)
            {
                return false;
            }
            let d = self
                .collision
                .min_distance(&self.workspace, self.obstacles, self.time)
                .map_or(f64::INFINITY, |p| p.distance);
            if d <= margin + SLACK {
                return false;
            }
            if u >= 1.0 || sweep == 0.0 {
                return true;
            }
            if self.deadline.is_some_and(|t| Instant::now() >= t) {
                self.expired = true;
                return false;
            }
            u = (u + (d - margin) / sweep).min(1.0);
        }
        false
    }
}

/// A tree of configurations with parent links, stored flat (one row of
/// `dof` values per vertex), with a kd-tree for nearest-neighbour queries.
struct Tree {
    dof: usize,
    values: Vec<f64>,
    parents: Vec<usize>,
    neighbours: Neighbours,
}

impl Tree {
    fn new(root: Vec<f64>) -> Self {
        let mut neighbours = Neighbours::new(root.len());
        neighbours.add(&root, 0);
        Tree {
            dof: root.len(),
            values: root,
            parents: vec![0],
            neighbours,
        }
    }

    fn len(&self) -> usize {
        self.parents.len()
    }

    fn node(&self, i: usize) -> &[f64] {
        &self.values[i * self.dof..(i + 1) * self.dof]
    }

    /// The vertex nearest to `q` (max-norm).
    fn nearest(&self, q: &[f64]) -> usize {
        self.neighbours.nearest(q).unwrap_or(0)
    }

    fn add(&mut self, q: &[f64], parent: usize) -> usize {
        self.values.extend_from_slice(q);
        self.parents.push(parent);
        let node = self.len() - 1;
        self.neighbours.add(q, node);
        node
    }

    /// The configurations from the root to `node`.
    fn path_to(&self, node: usize) -> Vec<Vec<f64>> {
        path_back(node, 0, |i| self.parents[i], |i| self.node(i))
    }
}

/// The configurations from `root` to `node`, following `parent` links back
/// from `node`.
fn path_back<'a>(
    mut node: usize,
    root: usize,
    parent: impl Fn(usize) -> usize,
    point: impl Fn(usize) -> &'a [f64],
) -> Vec<Vec<f64>> {
    let mut path = vec![point(node).to_vec()];
    while node != root {
        node = parent(node);
        path.push(point(node).to_vec());
    }
    path.reverse();
    path
}

/// How an extension towards a target ended.
enum Extension {
    Reached(usize),
    Advanced(usize),
    Trapped,
}

/// Extends `tree` from its nearest node towards `target` by at most `range`.
fn extend(
    tree: &mut Tree,
    target: &[f64],
    checker: &mut Checker<'_>,
    settings: &PlannerSettings,
) -> Extension {
    let near = tree.nearest(target);
    let from = tree.node(near).to_vec();
    let d = distance(&from, target);
    let (q, reached) = if d <= settings.range {
        (target.to_vec(), true)
    } else {
        let u = settings.range / d;
        (
            from.iter()
                .zip(target)
                .map(|(a, b)| a + (b - a) * u)
                .collect(),
            false,
        )
    };
    if !checker.edge_valid(&from, &q, settings.resolution) {
        return Extension::Trapped;
    }
    let node = tree.add(&q, near);
    if reached {
        Extension::Reached(node)
    } else {
        Extension::Advanced(node)
    }
}

/// The result of a planning call that `stop` ended.
fn outcome(
    checker: &Checker<'_>,
    stop: &Termination<'_>,
    status: PlanStatus,
    path: Vec<Vec<f64>>,
    tree_size: usize,
) -> PlanResult {
    PlanResult {
        status,
        path,
        collision_checks: checker.checks,
        tree_size,
        iterations: stop.iterations(),
        stopped_by: stop.stopped_by(),
        seconds: stop.seconds(),
    }
}

/// Uniform joint-space samples inside the sampling box (the joint limits,
/// at most ±π), from the planner's seed.
struct Sampler {
    limits: Vec<(f64, f64)>,
    rng: SplitMix64,
}

impl Sampler {
    fn uniform(&mut self) -> Vec<f64> {
        let rng = &mut self.rng;
        self.limits
            .iter()
            .map(|&(lo, hi)| rng.range(lo, hi))
            .collect()
    }

    /// The goal one time in twenty, else a uniform sample.
    fn toward(&mut self, goal: &[f64]) -> Vec<f64> {
        if self.rng.unit() < 0.05 {
            goal.to_vec()
        } else {
            self.uniform()
        }
    }
}

/// Checks the start and the goal (every planner's first step) and returns
/// the sampler.
fn prepare(
    checker: &mut Checker<'_>,
    start: &[f64],
    goal: &[f64],
    settings: &PlannerSettings,
) -> Result<Sampler, PlanStatus> {
    if !checker.valid(start) {
        return Err(PlanStatus::InvalidStart);
    }
    if !checker.valid(goal) {
        return Err(PlanStatus::InvalidGoal);
    }
    let pi = std::f64::consts::PI;
    Ok(Sampler {
        limits: checker
            .model
            .joints
            .iter()
            .map(|j| (j.limits.lower.max(-pi), j.limits.upper.min(pi)))
            .collect(),
        rng: SplitMix64::new(settings.seed),
    })
}

/// RRT (LaValle 1998) with a 5 % goal bias: one tree from the start,
/// connected to the goal whenever a new vertex is within range of it.
pub fn rrt(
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
    let mut tree = Tree::new(start.to_vec());
    while !stop.should_stop() {
        let sample = sampler.toward(goal);
        if let Extension::Reached(new) | Extension::Advanced(new) =
            extend(&mut tree, &sample, checker, settings)
        {
            let vertex = tree.node(new).to_vec();
            if distance(&vertex, goal) <= settings.range
                && checker.edge_valid(&vertex, goal, settings.resolution)
            {
                let end = tree.add(goal, new);
                let path = shortcut(tree.path_to(end), checker, settings, &mut sampler.rng);
                return outcome(checker, stop, PlanStatus::ExactSolution, path, tree.len());
            }
        }
    }
    outcome(checker, stop, PlanStatus::Timeout, Vec::new(), tree.len())
}

/// RRT-Connect (Kuffner & LaValle 2000): two trees, one extended towards a
/// random sample, the other connected greedily towards the new vertex.
pub fn rrt_connect(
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
    let (mut a, mut b) = (Tree::new(start.to_vec()), Tree::new(goal.to_vec()));
    let mut a_is_start = true;
    while !stop.should_stop() {
        let sample = sampler.uniform();
        if let Extension::Reached(new) | Extension::Advanced(new) =
            extend(&mut a, &sample, checker, settings)
        {
            let target = a.node(new).to_vec();
            loop {
                match extend(&mut b, &target, checker, settings) {
                    Extension::Advanced(_) => continue,
                    Extension::Reached(joined) => {
                        let (mut from_a, from_b) = (a.path_to(new), b.path_to(joined));
                        from_a.extend(from_b.into_iter().rev().skip(1));
                        if !a_is_start {
                            from_a.reverse();
                        }
                        let size = a.len() + b.len();
                        let path = shortcut(from_a, checker, settings, &mut sampler.rng);
                        return outcome(checker, stop, PlanStatus::ExactSolution, path, size);
                    }
                    Extension::Trapped => break,
                }
            }
        }
        std::mem::swap(&mut a, &mut b);
        a_is_start = !a_is_start;
    }
    let size = a.len() + b.len();
    outcome(checker, stop, PlanStatus::Timeout, Vec::new(), size)
}

/// Random shortcutting: replaces the part between two random waypoints by a
/// straight segment when that segment is valid.
fn shortcut(
    mut path: Vec<Vec<f64>>,
    checker: &mut Checker<'_>,
    settings: &PlannerSettings,
    rng: &mut SplitMix64,
) -> Vec<Vec<f64>> {
    for _ in 0..settings.shortcut_attempts {
        if path.len() < 3 {
            break;
        }
        let i = (rng.unit() * path.len() as f64) as usize % path.len();
        let j = (rng.unit() * path.len() as f64) as usize % path.len();
        let (i, j) = (i.min(j), i.max(j));
        if j > i + 1 && checker.edge_valid(&path[i].clone(), &path[j].clone(), settings.resolution)
        {
            path.drain(i + 1..j);
        }
    }
    path
}
