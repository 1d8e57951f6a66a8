//! One local plan of the anytime planner (PLANNERS.md §3): a tree grown
//! from q̄_i inside the planning zone, in two stages.
//!
//! - Lazy stage: vertices are partial configurations — stance, CoM state,
//!   time and task progress, no joints. Each iteration takes a random task
//!   sample y*_rand and draws q_near with probability proportional to the
//!   task compatibility γ(q, y*_rand) = exp(−T_go/λ) (λ = `gamma_scale`).
//!   T_go is the estimated time to bring the hand there (`cost_toward`):
//!   - far from a point being approached, the guide's walking distance
//!     from a point just ahead of the robot, over `walk_speed`;
//!   - near it, how far the hand in its nominal posture is from it;
//!   - on a path, the CoM's distance to the sample, plus the heading's
//!     angle from the path over `turn_speed`.
//!
//!   It then applies a primitive (a random one of those that exist from
//!   q_near, or with probability `greedy` the one with the least cost to
//!   go) and keeps the new vertex when it ends in the zone and the
//!   occupancy volume (the robot in its nominal posture on the new stance,
//!   inflated by `lazy_margin`) is free — or, where q_near's own is within
//!   the margin (an obstacle moved in on the robot), no nearer than it.
//! - Validation stage: the best vertex (least cost to go) gets its joint
//!   motion, edge after edge from the root, with the real body checked at
//!   every integration step; a failing edge drops its vertex (and
//!   subtree) and the next best is tried. The end must also admit a stop.
//!
//! The work is counted in units (a lazy iteration is one, generating an
//! edge `generation_units`); the budget ΔT_P is a cap on top, counted as
//! the host counts the message's budget: wall-clock seconds, or with the
//! scene's `budget = "work"` seconds of work, so that a plan comes out the
//! same on any machine, idle or busy.

use gantry_planning_kit::SplitMix64;
use gantry_planning_kit::occupancy::Unknown;
use gantry_plugin_api::prelude::nalgebra::{
    Isometry3, Translation3, UnitQuaternion, Vector2, Vector3,
};
use gantry_plugin_api::prelude::*;

use crate::body::{Body, BodyState, HandTarget, Motion, Refusal};
use crate::guide::Guide;
use crate::primitives::{ComState, Foot, Gait, Kind, LEFT, Primitive, Realised, Stance, wrap};
use crate::task::{Progress, Task};

/// What the planner needs besides the tree.
pub struct Context {
    /// The primitives' parameters.
    pub gait: Gait,
    /// The catalogue U.
    pub catalogue: Vec<Primitive>,
    /// The whole-body generator.
    pub body: Body,
    /// The task.
    pub task: Task,
    /// The walking guide toward the point being approached.
    pub guide: Option<Guide>,
    /// The nominal posture's base relative to the stance middle (x, y, z
    /// in the stance frame), for the occupancy volume.
    pub base_offset: Vector3<f64>,
    /// Settings.
    pub settings: PlannerSettings,
    /// The generator of everything random.
    pub rng: SplitMix64,
}

/// The planner's numbers.
#[derive(Debug, Clone)]
pub struct PlannerSettings {
    /// Planning zone radius around q̄_i's CoM, m.
    pub zone: f64,
    /// Lazy iterations per local plan.
    pub iterations: u64,
    /// Edge generations per local plan at most.
    pub validations: u64,
    /// Work units of one edge generation.
    pub generation_units: u64,
    /// The budget ΔT_P, s (as the host counts the message's budget).
    pub budget: f64,
    /// λ of γ, s.
    pub gamma_scale: f64,
    /// Walking speed of the time-to-go estimate, m/s.
    pub walk_speed: f64,
    /// Turning speed of the time-to-go estimate, rad/s.
    pub turn_speed: f64,
    /// Clearance of the occupancy volume, m.
    pub lazy_margin: f64,
    /// Probability of taking the primitive with the least cost to go
    /// rather than a random one.
    pub greedy: f64,
    /// Largest path advance of one primitive.
    pub ds_max: f64,
    /// Where the target should be in the stance frame to be reached, m.
    pub reach_offset: Vector2<f64>,
    /// Weight of a vertex's own time in its cost to go (below 1).
    pub time_weight: f64,
    /// Clearance of the walking guide's cells, m.
    pub guide_margin: f64,
    /// Walking guide cell size, m.
    pub guide_resolution: f64,
}

/// A planner vertex.
#[derive(Debug, Clone)]
struct Vertex {
    parent: Option<usize>,
    edge: Option<(Realised, f64)>,
    stance: Stance,
    com: ComState,
    t: f64,
    progress: Progress,
    /// The validated whole-body state, and the edge's motion.
    body: Option<(BodyState, Motion)>,
    /// The validated stop from here (the end of a plan).
    stop: Option<Box<LocalPlan>>,
    dead: bool,
    /// The occupancy volume's clearance on its stance, up to the lazy
    /// margin (computed when first needed).
    clearance: Option<f64>,
    /// Cached: [`cost_toward`] its goal, and [`cost_to_go`].
    toward: f64,
    /// See `toward`.
    cost: f64,
}

impl Vertex {
    /// A vertex with no parent, no motion and no costs yet.
    fn at(stance: Stance, com: ComState, t: f64, progress: Progress) -> Self {
        Vertex {
            parent: None,
            edge: None,
            stance,
            com,
            t,
            progress,
            body: None,
            stop: None,
            dead: false,
            clearance: None,
            toward: 0.0,
            cost: 0.0,
        }
    }

    /// Fills the cached costs in.
    fn costed(mut self, ctx: &Context) -> Self {
        self.recost(ctx);
        self
    }

    /// Recomputes the cached costs (after its progress changed).
    fn recost(&mut self, ctx: &Context) {
        self.toward = cost_toward(ctx, self, &ctx.task.goal(&self.progress));
        self.cost = cost_to_go(ctx, self);
    }
}

/// A validated local plan, ready to run.
#[derive(Debug, Clone)]
pub struct LocalPlan {
    /// (time, q) every integration step.
    pub samples: Vec<(f64, Vec<f64>)>,
    /// (time, CoM, ZMP).
    pub traces: Vec<(f64, Vector3<f64>, Vector2<f64>)>,
    /// The primitives, in order.
    pub primitives: Vec<Primitive>,
    /// Footholds taken (foot, side).
    pub footholds: Vec<(Foot, usize)>,
    /// The state at its end.
    pub end: Frontier,
    /// The hand's largest error while on the task, m.
    pub hand_error: f64,
    /// Smallest clearance, m.
    pub clearance: f64,
    /// Smallest ZMP margin inside the support polygon, m.
    pub zmp_margin: f64,
    /// A validated stop in double support from its end, for when no next
    /// plan is ready.
    pub stop: Option<Box<LocalPlan>>,
    /// After each primitive: where the robot is, and how many footholds
    /// it has taken by then (a plan can be cut short there).
    pub ends: Vec<(Frontier, usize)>,
}

impl LocalPlan {
    /// Keeps only the first `k` primitives (at least one), the plan
    /// ending where the k-th does; its stop goes (it was made for the old
    /// end). Returns what was dropped: (stepping primitives, footholds,
    /// traces).
    pub fn cut(&mut self, k: usize) -> (usize, usize, usize) {
        let (end, footholds) = self.ends[k - 1].clone();
        let stepping = |p: &[Primitive]| {
            p.iter()
                .filter(|p| !matches!(p.kind, Kind::Free { .. }))
                .count()
        };
        let dropped_steps = stepping(&self.primitives[k..]);
        let dropped_footholds = self.footholds.len() - footholds;
        let kept_traces = self.traces.partition_point(|(t, _, _)| *t <= end.t + 1e-9);
        let dropped_traces = self.traces.len() - kept_traces;
        self.samples.retain(|(t, _)| *t <= end.t + 1e-9);
        self.traces.truncate(kept_traces);
        self.primitives.truncate(k);
        self.footholds.truncate(footholds);
        self.ends.truncate(k);
        self.end = end;
        self.stop = None;
        (dropped_steps, dropped_footholds, dropped_traces)
    }
}

/// Where a local plan ends (and the next one starts).
#[derive(Debug, Clone)]
pub struct Frontier {
    /// The stance.
    pub stance: Stance,
    /// The CoM state.
    pub com: ComState,
    /// The whole body.
    pub body: BodyState,
    /// The time, s.
    pub t: f64,
    /// The task progress.
    pub progress: Progress,
}

/// How planning one local plan went.
#[derive(Debug, Clone, Default)]
pub struct Effort {
    /// Wall-clock time spent, s.
    pub seconds: f64,
    /// Budget spent, s, as the host counts it: wall-clock, or work with
    /// `budget = "work"` (what the budget ΔT_P caps).
    pub budget_used: f64,
    /// Lazy iterations done.
    pub iterations: u64,
    /// Edge generations done.
    pub generations: u64,
    /// Refusals by reason: limits, collision, balance, task, singular.
    pub refusals: [u64; 5],
    /// Whether the budget ΔT_P cut it short.
    pub capped: bool,
    /// The longest edge generation, budget s.
    pub longest_generation: f64,
    /// The longest lazy iteration, budget s.
    pub longest_iteration: f64,
}

/// The planner of one local plan, resumable step by step.
pub struct LocalPlanner {
    vertices: Vec<Vertex>,
    widen: f64,
    zone_centre: Vector2<f64>,
    /// Obstacles as seen at this time.
    seen: f64,
    /// What it has cost so far.
    pub effort: Effort,
    /// The result, once done: `None` inside means no valid plan.
    pub result: Option<Option<LocalPlan>>,
}

impl LocalPlanner {
    /// A planner of the local plan that starts at `from`, seeing the
    /// obstacles as they are at `seen`, its zone and lazy iterations
    /// `widen` times the settings' (after plans that made no progress).
    pub fn new(ctx: &Context, from: &Frontier, seen: f64, widen: f64) -> Self {
        LocalPlanner {
            widen,
            vertices: vec![
                Vertex {
                    body: Some((from.body.clone(), empty_motion(&from.body))),
                    ..Vertex::at(from.stance, from.com, from.t, from.progress)
                }
                .costed(ctx),
            ],
            zone_centre: from.com.p,
            seen,
            effort: Effort::default(),
            result: None,
        }
    }

    /// The plan, once planned and found.
    pub fn plan(&self) -> Option<&LocalPlan> {
        self.result.as_ref().and_then(Option::as_ref)
    }

    /// The CoM where the plan starts.
    pub fn start_com(&self) -> Vector2<f64> {
        self.vertices[0].com.p
    }

    /// The task progress where the plan starts.
    pub fn start_progress(&self) -> Progress {
        self.vertices[0].progress
    }

    /// Vertices in the tree.
    pub fn tree_size(&self) -> usize {
        self.vertices.len()
    }

    /// Does up to `units` of work; `finish` forces the validation of the
    /// best candidate so far and ends planning.
    pub fn work(
        &mut self,
        ctx: &mut Context,
        host: &mut Host<'_, '_>,
        units: u64,
        finish: bool,
    ) -> Result<(), PluginError> {
        if self.result.is_some() {
            return Ok(());
        }
        let started = std::time::Instant::now();
        let watch = BudgetWatch::start(host);
        let mut left = units;
        // Stop when one more edge generation (the longest so far) could
        // overrun the budget, as the host counts it (wall-clock, or work
        // with the scene's `budget = "work"`).
        let budget = ctx.settings.budget;
        let over_budget = |effort: &Effort, host: &Host<'_, '_>| {
            let longest = effort.longest_generation.max(effort.longest_iteration);
            effort.budget_used + watch.used(host) + longest >= budget * BUDGET_USE
        };
        let iterations = (ctx.settings.iterations as f64 * self.widen) as u64;
        while left > 0 && self.effort.iterations < iterations && !finish {
            if over_budget(&self.effort, host) {
                self.effort.capped = true;
                break;
            }
            let iteration = BudgetWatch::start(host);
            self.grow(ctx, host)?;
            let took = iteration.used(host);
            self.effort.longest_iteration = self.effort.longest_iteration.max(took);
            self.effort.iterations += 1;
            left -= 1;
        }
        let lazy_done = self.effort.iterations >= iterations || self.effort.capped || finish;
        // Validation, edge by edge, within the units left (all of them when
        // finishing).
        if lazy_done {
            loop {
                let capped = over_budget(&self.effort, host);
                if capped || self.effort.generations >= ctx.settings.validations {
                    self.effort.capped |= capped;
                    self.result = Some(self.best_validated());
                    break;
                }
                if !finish && left < ctx.settings.generation_units {
                    break;
                }
                let Some(best) = self.best() else {
                    self.result = Some(self.best_validated());
                    break;
                };
                let generation = BudgetWatch::start(host);
                let validated = self.validate_next_edge(ctx, host, best)?;
                let took = generation.used(host);
                self.effort.longest_generation = self.effort.longest_generation.max(took);
                if validated == Some(true) {
                    self.result = Some(Some(self.plan_to(best)));
                    break;
                }
                left = left.saturating_sub(ctx.settings.generation_units);
            }
        }
        self.effort.budget_used += watch.used(host);
        self.effort.seconds += started.elapsed().as_secs_f64();
        Ok(())
    }

    /// One lazy iteration.
    fn grow(&mut self, ctx: &mut Context, host: &mut Host<'_, '_>) -> Result<(), PluginError> {
        // A random task sample y*_rand.
        let sample_s = ctx.rng.unit();
        // q_near with probability ∝ γ(q, y*_rand).
        let weights: Vec<f64> = self
            .vertices
            .iter()
            .map(|v| {
                if v.dead || v.progress.reached {
                    0.0
                } else {
                    // On a path, toward the sample (within reach of one
                    // primitive); approaching a point, toward it (the
                    // vertex's own cached cost: the guide is costlier).
                    let toward = match (&ctx.task.path, v.progress.s) {
                        (Some(path), Some(s)) => {
                            let target =
                                path.position(s.max(sample_s.min(s + ctx.settings.ds_max)));
                            cost_toward(ctx, v, &target)
                        }
                        _ => v.toward,
                    };
                    (-toward / ctx.settings.gamma_scale).exp()
                }
            })
            .collect();
        let total: f64 = weights.iter().sum();
        if total <= 0.0 || !total.is_finite() {
            return Ok(());
        }
        let mut pick = ctx.rng.unit() * total;
        let mut near = 0;
        for (i, w) in weights.iter().enumerate() {
            if *w > 0.0 {
                near = i;
                if pick < *w {
                    break;
                }
                pick -= w;
            }
        }
        // A random primitive, among those that exist from q_near (a
        // dynamic step exists only from a CoM state it can capture).
        let v = &self.vertices[near];
        let mut feasible: Vec<Realised> = ctx
            .catalogue
            .iter()
            .filter_map(|p| ctx.gait.realise(p, &v.stance, &v.com))
            .collect();
        if feasible.is_empty() {
            return Ok(());
        }
        // With probability `greedy`, the one whose end has the least cost
        // to go instead (exploitation, as in TCMP-MO).
        let pick = if ctx.rng.unit() < ctx.settings.greedy {
            let score = |r: &Realised| {
                let probe = Vertex::at(
                    r.after,
                    r.end_state(ctx.gait.omega()),
                    v.t + r.duration(),
                    v.progress,
                );
                cost_to_go(ctx, &probe)
            };
            (0..feasible.len())
                .min_by(|&a, &b| score(&feasible[a]).total_cmp(&score(&feasible[b])))
                .expect("not empty")
        } else {
            ctx.rng.index(feasible.len())
        };
        let realised = feasible.swap_remove(pick);
        let ds = if matches!(ctx.task.kind, crate::task::TaskKind::Path) {
            ctx.rng.unit() * ctx.settings.ds_max
        } else {
            0.0
        };
        let end = realised.end_state(ctx.gait.omega());
        if (end.p - self.zone_centre).norm() > ctx.settings.zone * self.widen {
            return Ok(());
        }
        let (start_t, start_progress) = (v.t, v.progress);
        let after = realised.after;
        // Within the margin only while moving away from where q_near
        // stands: a robot stopped close to an obstacle that moved in on
        // it can still step away.
        let clearance = self.occupancy_clearance(ctx, host, &after)?;
        if clearance < ctx.settings.lazy_margin
            && (clearance <= 0.0 || clearance < self.vertex_clearance(ctx, host, near)?)
        {
            return Ok(());
        }
        // The task estimate: the hand keeps up when the CoM stays near the
        // hand's goal.
        let t = start_t + realised.duration();
        let mut progress = start_progress;
        let goal_after = {
            let mut p = progress;
            if let Some(s) = p.s.as_mut() {
                *s = (*s + ds).min(1.0);
            }
            ctx.task.goal(&p)
        };
        let near_goal = (end.p - goal_after.xy()).norm() <= ctx.task.engage;
        if progress.s.is_some() && !near_goal {
            return Ok(());
        }
        // A point is only reached once validated (the hand's real error);
        // a path is taken to be joined and followed when the CoM is near.
        if near_goal && ctx.task.path.is_some() {
            progress = ctx.task.after(&progress, t, ds, Some(0.0));
        }
        self.vertices.push(
            Vertex {
                parent: Some(near),
                edge: Some((realised, ds)),
                clearance: Some(clearance),
                ..Vertex::at(after, end, t, progress)
            }
            .costed(ctx),
        );
        Ok(())
    }

    /// The occupancy volume's clearance on vertex `i`'s stance (computed
    /// once).
    fn vertex_clearance(
        &mut self,
        ctx: &mut Context,
        host: &mut Host<'_, '_>,
        i: usize,
    ) -> Result<f64, PluginError> {
        if let Some(c) = self.vertices[i].clearance {
            return Ok(c);
        }
        let stance = self.vertices[i].stance;
        let c = self.occupancy_clearance(ctx, host, &stance)?;
        self.vertices[i].clearance = Some(c);
        Ok(c)
    }

    /// The occupancy volume's clearance on `stance`, up to the lazy
    /// margin (0 where it reaches space the map has never seen).
    fn occupancy_clearance(
        &self,
        ctx: &mut Context,
        host: &mut Host<'_, '_>,
        stance: &Stance,
    ) -> Result<f64, PluginError> {
        let q = nominal_at(ctx, stance.middle(&ctx.gait.sole), stance.heading());
        let need = ctx.settings.lazy_margin;
        Ok(ctx
            .body
            .clearance(host, &q, self.seen, Unknown::NoEntry, need)?
            .min(need))
    }

    /// The live vertex with the least cost to go (the root excluded).
    fn best(&self) -> Option<usize> {
        (1..self.vertices.len())
            .filter(|&i| self.alive(i))
            .min_by(|&a, &b| {
                let (ca, cb) = (self.vertices[a].cost, self.vertices[b].cost);
                ca.total_cmp(&cb).then(a.cmp(&b))
            })
    }

    fn alive(&self, mut i: usize) -> bool {
        loop {
            if self.vertices[i].dead {
                return false;
            }
            match self.vertices[i].parent {
                Some(p) => i = p,
                None => return true,
            }
        }
    }

    /// The validated vertex (not the root) with the least cost to go.
    fn best_validated(&self) -> Option<LocalPlan> {
        (1..self.vertices.len())
            .filter(|&i| self.vertices[i].stop.is_some() && self.alive(i))
            .min_by(|&a, &b| self.vertices[a].cost.total_cmp(&self.vertices[b].cost))
            .map(|i| self.plan_to(i))
    }

    /// Generates the first edge toward `best` not yet validated: `Some(true)`
    /// when the whole branch is valid, `Some(false)` when that edge failed
    /// (its vertex dropped), `None` when it was valid but more remain.
    fn validate_next_edge(
        &mut self,
        ctx: &mut Context,
        host: &mut Host<'_, '_>,
        best: usize,
    ) -> Result<Option<bool>, PluginError> {
        let mut branch = vec![best];
        while let Some(p) = self.vertices[*branch.last().expect("not empty")].parent {
            branch.push(p);
        }
        branch.reverse();
        let Some(&next) = branch.iter().find(|&&i| self.vertices[i].body.is_none()) else {
            // Validated on the way to another vertex: its stop is still to
            // be found.
            return self.ensure_stop(ctx, host, best);
        };
        let parent = self.vertices[next].parent.expect("the root is validated");
        let (start, progress, t0) = {
            let p = &self.vertices[parent];
            (
                p.body.as_ref().expect("validated").0.clone(),
                p.progress,
                p.t,
            )
        };
        let (realised, ds) = self.vertices[next].edge.clone().expect("not the root");
        let hand0 = host
            .frame_pose(ctx.body.robot, ctx.body.hand, &start.q)?
            .translation
            .vector;
        let com0 = self.vertices[parent].com.p;
        let duration = realised.duration();
        self.effort.generations += 1;
        let (outcome, engaged) = {
            let (reference, tolerance) =
                ctx.task.reference(&progress, t0, duration, ds, hand0, com0);
            let outcome = ctx.body.generate(
                host,
                &ctx.gait,
                &realised,
                &start,
                t0,
                &*reference,
                tolerance,
                self.seen,
            )?;
            (outcome, reference(duration).is_some())
        };
        match outcome {
            Ok(motion) => {
                // On the path: the error from the reference; approaching a
                // point: the distance still to go to it.
                let hand_end = host
                    .frame_pose(ctx.body.robot, ctx.body.hand, &motion.end.q)?
                    .translation
                    .vector;
                let final_error = engaged.then(|| match progress.s {
                    Some(_) => motion.final_hand_error,
                    None => (hand_end - ctx.task.goal(&progress)).norm(),
                });
                let progress = ctx.task.after(&progress, t0 + duration, ds, final_error);
                let v = &mut self.vertices[next];
                v.progress = progress;
                v.recost(ctx);
                v.body = Some((motion.end.clone(), motion));
                if next != best {
                    return Ok(None);
                }
                self.ensure_stop(ctx, host, best)
            }
            Err(refusal) => {
                self.effort.refusals[refusal as usize] += 1;
                self.vertices[next].dead = true;
                Ok(Some(false))
            }
        }
    }

    /// A plan's end must leave a way to stop: finds (once) the stop from
    /// validated vertex `best`, or drops it.
    fn ensure_stop(
        &mut self,
        ctx: &mut Context,
        host: &mut Host<'_, '_>,
        best: usize,
    ) -> Result<Option<bool>, PluginError> {
        if self.vertices[best].stop.is_some() {
            return Ok(Some(true));
        }
        let end = self.frontier(best);
        match stop_motion(ctx, host, &end, self.seen)? {
            Some(stop) => {
                self.vertices[best].stop = Some(Box::new(stop));
                Ok(Some(true))
            }
            None => {
                self.effort.refusals[Refusal::Balance as usize] += 1;
                self.vertices[best].dead = true;
                Ok(Some(false))
            }
        }
    }

    /// Where vertex `i` (validated) stands.
    fn frontier(&self, i: usize) -> Frontier {
        let v = &self.vertices[i];
        Frontier {
            stance: v.stance,
            com: v.com,
            body: v.body.as_ref().expect("validated").0.clone(),
            t: v.t,
            progress: v.progress,
        }
    }

    /// The local plan along the validated branch to `end`.
    fn plan_to(&self, end: usize) -> LocalPlan {
        let mut branch = vec![end];
        while let Some(p) = self.vertices[*branch.last().expect("not empty")].parent {
            branch.push(p);
        }
        branch.reverse();
        let mut plan = LocalPlan {
            samples: Vec::new(),
            traces: Vec::new(),
            primitives: Vec::new(),
            footholds: Vec::new(),
            end: self.frontier(end),
            hand_error: 0.0,
            clearance: f64::INFINITY,
            zmp_margin: f64::INFINITY,
            stop: self.vertices[end].stop.clone(),
            ends: Vec::new(),
        };
        for &i in &branch[1..] {
            let v = &self.vertices[i];
            let (realised, _) = v.edge.as_ref().expect("not the root");
            let (_, motion) = v.body.as_ref().expect("validated");
            plan.samples.extend(motion.samples.iter().cloned());
            plan.traces.extend(motion.traces.iter().cloned());
            plan.primitives.push(realised.primitive);
            if let Some(s) = &realised.swing {
                plan.footholds.push((s.to, s.side));
            }
            plan.ends.push((self.frontier(i), plan.footholds.len()));
            if v.progress.s.is_some() || v.progress.reached {
                plan.hand_error = plan.hand_error.max(motion.hand_error);
            }
            plan.clearance = plan.clearance.min(motion.clearance);
            plan.zmp_margin = plan.zmp_margin.min(motion.zmp_margin);
        }
        plan
    }
}

/// A motion of no length at `state`.
fn empty_motion(state: &BodyState) -> Motion {
    Motion {
        samples: Vec::new(),
        traces: Vec::new(),
        end: state.clone(),
        hand_error: 0.0,
        final_hand_error: 0.0,
        clearance: f64::INFINITY,
        zmp_margin: f64::INFINITY,
    }
}

/// The robot in its nominal posture with its stance middle at `middle`,
/// facing `heading`: base pose then joints.
pub fn nominal_at(ctx: &Context, middle: Vector2<f64>, heading: f64) -> Vec<f64> {
    let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), heading);
    let base = Isometry3::from_parts(
        Translation3::from(Vector3::new(middle.x, middle.y, 0.0) + rotation * ctx.base_offset),
        rotation,
    );
    let mut q = Vec::with_capacity(7 + ctx.body.nominal.len());
    q.extend_from_slice(base.translation.vector.as_slice());
    q.extend_from_slice(base.rotation.coords.as_slice());
    q.extend_from_slice(&ctx.body.nominal);
    q
}

/// The time to go of a vertex toward the point `target`: d / v_walk +
/// e_h / ω_turn, s.
fn cost_toward(ctx: &Context, v: &Vertex, target: &Vector3<f64>) -> f64 {
    let c = v.com.p;
    let straight = (target.xy() - c).norm();
    let approaching = v.progress.s.is_none();
    let offset = ctx.settings.reach_offset;
    let heading = v.stance.heading();
    // The hand's place in the nominal posture: `reach_offset` in the
    // stance frame.
    let (sin, cos) = heading.sin_cos();
    let nominal_hand = c + Vector2::new(
        cos * offset.x - sin * offset.y,
        sin * offset.x + cos * offset.y,
    );
    let (distance, way) = match (&ctx.guide, approaching) {
        (Some(_), true) if straight <= ctx.task.engage => {
            // Near: how far the hand, where it is in the nominal posture,
            // is from the target.
            ((target.xy() - nominal_hand).norm(), None)
        }

        // Far: the walking distance from a point `CARROT` ahead of the
        // robot, so that facing the way to go (around obstacles) and going
        // there both count, smoothly.
        (Some(guide), true) => {
            let carrot = c + Vector2::new(heading.cos(), heading.sin()) * CARROT;
            (guide.distance(carrot) + CARROT + ctx.task.engage, None)
        }
        // On a path: the CoM within half the engage radius of the hand's
        // target costs nothing, facing along the path.
        (_, false) => (
            (straight - ctx.task.engage / 2.0).max(0.0),
            ctx.task
                .path
                .as_ref()
                .map(|path| path.derivative(v.progress.s.unwrap_or(0.0)).xy()),
        ),
        (None, true) => (
            (straight - ctx.task.engage / 2.0).max(0.0),
            Some(target.xy() - c),
        ),
    };
    let heading_error = way
        .filter(|w| w.norm() > 1e-9)
        .map_or(0.0, |w| wrap(w.y.atan2(w.x) - heading).abs());
    distance / ctx.settings.walk_speed + heading_error / ctx.settings.turn_speed
}

/// Budget seconds spent since it started, as the host counts them
/// (wall-clock, or work with the scene's `budget = "work"`).
pub struct BudgetWatch {
    left: f64,
}

impl BudgetWatch {
    /// Starts watching the current message's budget.
    pub fn start(host: &Host<'_, '_>) -> Self {
        BudgetWatch {
            left: host.remaining_budget(),
        }
    }

    /// Budget seconds spent since [`BudgetWatch::start`].
    pub fn used(&self, host: &Host<'_, '_>) -> f64 {
        (self.left - host.remaining_budget()).max(0.0)
    }
}

/// The share of the budget ΔT_P the planner plans to use (the rest is
/// slack for the unit of work under way when it looks at the clock).
const BUDGET_USE: f64 = 0.9;

/// How far ahead of the robot [`cost_toward`] measures the walking
/// distance, m.
const CARROT: f64 = 0.2;

/// The cost to go from `f` (see `cost_to_go`), without the time term.
pub fn remaining(ctx: &Context, f: &Frontier) -> f64 {
    cost_to_go(ctx, &Vertex::at(f.stance, f.com, 0.0, f.progress))
}

/// The cost to go of a vertex: the time it would still take (the rest of
/// the path at `walk_speed`, then [`cost_toward`]), plus `time_weight`
/// times its own time (so that, of two vertices as far along, the earlier
/// wins), s.
fn cost_to_go(ctx: &Context, v: &Vertex) -> f64 {
    if v.progress.reached {
        return -1.0;
    }
    let rest = match v.progress.s {
        Some(s) => (1.0 - s) * ctx.task.length(),
        None => ctx.task.length(),
    };
    rest / ctx.settings.walk_speed
        + cost_toward(ctx, v, &ctx.task.goal(&v.progress))
        + ctx.settings.time_weight * v.t
}

/// The refusal counters' names, in [`Effort::refusals`] order.
pub const REFUSALS: [&str; 5] = ["limits", "collision", "balance", "task", "singular"];

/// A stop in double support from `from`: the free-CoM primitive to the
/// middle, the hand held on a path it follows or a point it reached (else
/// the arms free); `None`
/// when it does not exist or its motion is refused.
pub fn stop_motion(
    ctx: &mut Context,
    host: &mut Host<'_, '_>,
    from: &Frontier,
    seen: f64,
) -> Result<Option<LocalPlan>, PluginError> {
    let primitive = Primitive {
        kind: Kind::Free { toward: 0.0 },
        swing: LEFT,
        length: 0.0,
        turn: 0.0,
    };
    let Some(realised) = ctx.gait.realise(&primitive, &from.stance, &from.com) else {
        return Ok(None);
    };
    let hand0 = host
        .frame_pose(ctx.body.robot, ctx.body.hand, &from.body.q)?
        .translation
        .vector;
    let duration = realised.duration();
    let (reference, tolerance) =
        ctx.task
            .reference(&from.progress, from.t, duration, 0.0, hand0, from.com.p);
    let free = |_: f64| None;
    let reference: &dyn Fn(f64) -> HandTarget =
        if from.progress.s.is_some() || from.progress.reached {
            &*reference
        } else {
            &free
        };
    let generated = ctx.body.generate(
        host, &ctx.gait, &realised, &from.body, from.t, reference, tolerance, seen,
    )?;
    let Ok(motion) = generated else {
        return Ok(None);
    };
    let end = Frontier {
        stance: realised.after,
        com: realised.end_state(ctx.gait.omega()),
        body: motion.end.clone(),
        t: from.t + duration,
        progress: from.progress,
    };
    Ok(Some(LocalPlan {
        ends: vec![(end.clone(), 0)],
        end,
        samples: motion.samples,
        traces: motion.traces,
        primitives: vec![primitive],
        footholds: Vec::new(),
        hand_error: 0.0,
        clearance: motion.clearance,
        zmp_margin: motion.zmp_margin,
        stop: None,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives::RIGHT;

    /// A frontier at time `t` (only the time matters to a cut).
    fn at(t: f64) -> Frontier {
        let foot = Foot {
            at: Vector2::zeros(),
            yaw: 0.0,
        };
        Frontier {
            stance: Stance { feet: [foot; 2] },
            com: ComState {
                p: Vector2::new(t, 0.0),
                v: Vector2::zeros(),
            },
            body: BodyState {
                q: vec![t],
                v: vec![0.0],
            },
            t,
            progress: Progress {
                s: None,
                reached: false,
            },
        }
    }

    #[test]
    fn a_plan_cut_after_its_first_two_primitives_ends_where_the_second_does() {
        // Three primitives of 1 s from t = 0 (a step, a free CoM, a step),
        // sampled and traced every 0.25 s, a foothold per step.
        let step = |kind| Primitive {
            kind,
            swing: LEFT,
            length: 0.02,
            turn: 0.0,
        };
        let foot = Foot {
            at: Vector2::zeros(),
            yaw: 0.0,
        };
        let times: Vec<f64> = (1..=12).map(|k| k as f64 * 0.25).collect();
        let mut plan = LocalPlan {
            samples: times.iter().map(|&t| (t, vec![t])).collect(),
            traces: times
                .iter()
                .map(|&t| (t, Vector3::zeros(), Vector2::zeros()))
                .collect(),
            primitives: vec![
                step(Kind::Dynamic),
                step(Kind::Free { toward: 0.0 }),
                step(Kind::Static),
            ],
            footholds: vec![(foot, LEFT), (foot, RIGHT)],
            end: at(3.0),
            hand_error: 0.0,
            clearance: f64::INFINITY,
            zmp_margin: f64::INFINITY,
            stop: Some(Box::new(LocalPlan {
                samples: Vec::new(),
                traces: Vec::new(),
                primitives: Vec::new(),
                footholds: Vec::new(),
                end: at(4.0),
                hand_error: 0.0,
                clearance: f64::INFINITY,
                zmp_margin: f64::INFINITY,
                stop: None,
                ends: Vec::new(),
            })),
            ends: vec![(at(1.0), 1), (at(2.0), 1), (at(3.0), 2)],
        };
        let dropped = plan.cut(2);
        // The third primitive went: one step, its foothold, its 4 traces.
        assert_eq!(dropped, (1, 1, 4));
        assert_eq!(plan.primitives.len(), 2);
        assert_eq!(plan.end.t, 2.0);
        assert_eq!(plan.samples.last().map(|s| s.0), Some(2.0));
        assert_eq!(plan.samples.len(), 8);
        assert_eq!(plan.traces.len(), 8);
        assert_eq!(plan.footholds.len(), 1);
        assert_eq!(plan.ends.len(), 2);
        assert!(plan.stop.is_none(), "the stop was made for the old end");
    }
}
