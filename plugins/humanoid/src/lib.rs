//! Anytime whole-body planning for humanoids (PLANNERS.md §3), as a Gantry
//! plugin: walking emerges from a tree of CoM movement primitives
//! ([`primitives`]) realised by whole-body motion generation ([`body`]),
//! planned while executing ([`planner`]).
//!
//! Offline (`start`) it plans the first local plan from the standing
//! robot. Online, at every step it plays the current local plan back
//! (floating base and joints set from the plan for a kinematic robot;
//! under physics, joint targets, velocities and torques from the
//! [`stabiliser`]) and spends
//! a share of the budget on the next local plan, which starts where the
//! current one ends. When the current plan ends the next takes over, once
//! re-checked against the obstacles as they are then; without a valid one
//! the robot stops in double support (the free-CoM primitive) and replans.

pub mod body;
pub mod guide;
pub mod planner;
pub mod primitives;
pub mod sensing;
pub mod stabiliser;
pub mod task;

mod settings;

use gantry_planning_kit::SplitMix64;
use gantry_planning_kit::occupancy::Unknown;
use gantry_planning_kit::playback::position_at;
use gantry_planning_kit::task::TaskPath;
use gantry_plugin_api::prelude::nalgebra::{UnitQuaternion, Vector2, Vector3};
use gantry_plugin_api::prelude::*;

use body::{Body, BodyState};
use guide::Guide;
use planner::{
    BudgetWatch, Context, Frontier, LocalPlan, LocalPlanner, PlannerSettings, REFUSALS, nominal_at,
    stop_motion,
};
use primitives::{ComState, Foot, Gait, Kind, LEFT, RIGHT, Sole, Stance};
use sensing::{MapSettings, Sensing};
use settings::HumanoidSettings;
use stabiliser::{Blend, Stabiliser};
use task::{Progress, Task, TaskKind};

/// Gravity of the pendulum, m/s².
const GRAVITY: f64 = 9.81;

/// A local plan must bring the task this much closer (in the cost to go,
/// s) not to count as stagnating.
const STAGNATION: f64 = 0.05;

/// The plugin: its context, what runs now, what is being planned.
pub struct Humanoid {
    context: Option<Context>,
    setup: Setup,
    current: Option<LocalPlan>,
    next: Option<LocalPlanner>,
    history: History,
    /// Under physics: what turns the plan into joint targets.
    stabiliser: Option<Stabiliser>,
}

/// What `create` reads that `start` needs.
#[derive(Debug, Clone)]
struct Setup {
    seed: u64,
    params: Params,
}

/// The scene's parameters.
#[derive(Debug, Clone)]
struct Params {
    hand: String,
    soles: [String; 2],
    task: String,
    target: Vector3<f64>,
    path: String,
    start_time: f64,
    path_duration: f64,
    tolerance: f64,
    hand_speed: f64,
    engage: f64,
    reach: f64,
    /// The primitives' parameters; a CoM height of 0 and the feet's
    /// separation are filled in from the standing robot at `start`.
    gait: Gait,
    body_zmp_margin: f64,
    /// Under physics, the stabiliser's blends from pushing to placing.
    blend: Blend,
    dt: f64,
    posture_gain: f64,
    upper_scale: f64,
    damping: f64,
    margin: f64,
    planner: PlannerSettings,
    /// Sensor-based planning: the camera and the map.
    sensing: Option<MapSettings>,
}

/// What happened, for the report and the replay.
#[derive(Debug, Clone, Default)]
struct History {
    plans: u64,
    planning_s: Vec<f64>,
    budget_used: Vec<f64>,
    capped: u64,
    steps: u64,
    stops: u64,
    invalidated: u64,
    frozen: u64,
    tree_sizes: Vec<usize>,
    stagnant: u32,
    refusals: [u64; 5],
    clearance: f64,
    zmp_margin: f64,
    hand_error: f64,
    reached_at: Option<f64>,
    final_error: f64,
    footholds: Vec<(Foot, usize)>,
    com: Vec<Vector3<f64>>,
    zmp: Vec<Vector2<f64>>,
    /// Running plans cut short where a newly seen obstacle blocked them.
    cut: u64,
    /// Newly seen obstacles that blocked the running plan with no
    /// primitive end before them to stop at (too late to stop).
    too_late: u64,
}

impl Plugin for Humanoid {
    fn manifest() -> Manifest {
        Manifest::new("humanoid")
            .description("Anytime whole-body planning for humanoids with CoM movement primitives (PLANNERS.md §3).")
            .robots(1, 1)
            .settings::<HumanoidSettings>()
    }

    fn create(context: &CreateContext) -> Result<Self, PluginError> {
        let p: HumanoidSettings = context.settings()?;
        let pair = |(a, b): (f64, f64)| Vector2::new(a, b);
        if !["point", "path", "trajectory"].contains(&p.task.as_str()) {
            return Err(PluginError::new(format!(
                "`task` is point, path or trajectory, not `{}`",
                p.task
            )));
        }
        if p.task != "point" && p.path.is_empty() {
            return Err(PluginError::new(format!(
                "a {} task needs `path`, a scene path",
                p.task
            )));
        }
        if p.step_lengths.is_empty() || p.turns.is_empty() {
            return Err(PluginError::new(
                "`step_lengths` and `turns` need at least one value each",
            ));
        }
        let params = Params {
            soles: [p.left_sole, p.right_sole],
            target: p.target,
            start_time: p.start_time,
            path_duration: p.path_duration,
            tolerance: p.tolerance,
            hand_speed: p.hand_speed,
            engage: p.engage,
            reach: p.reach,
            gait: Gait {
                com_height: p.com_height,
                gravity: GRAVITY,
                sole: Sole {
                    size: pair(p.sole),
                    center: pair(p.sole_center),
                },
                separation: 0.0,
                step_height: p.step_height,
                lengths: p.step_lengths,
                turns: p.turns,
                static_hold: p.static_hold,
                static_shift: p.static_shift,
                static_swing: p.static_swing,
                dynamic_swing: p.dynamic_swing,
                dynamic_double: p.dynamic_double,
                capture: p.capture,
                free_time: p.free_time,
                zmp_margin: p.zmp_margin,
                foot_gap: p.foot_gap,
            },
            body_zmp_margin: p.body_zmp_margin,
            blend: Blend {
                lift: p.lift_blend,
                landing: p.landing_blend,
            },
            dt: p.dt,
            posture_gain: p.posture_gain,
            upper_scale: p.upper_scale,
            damping: p.damping,
            margin: p.margin,
            planner: PlannerSettings {
                zone: p.zone,
                iterations: p.iterations,
                validations: p.validations,
                generation_units: p.generation_units,
                budget: p.budget,
                gamma_scale: p.gamma_scale,
                walk_speed: p.walk_speed,
                turn_speed: p.turn_speed,
                lazy_margin: p.lazy_margin,
                ds_max: p.ds_max,
                greedy: p.greedy,
                time_weight: p.time_weight,
                reach_offset: pair(p.reach_offset),
                guide_margin: p.guide_margin,
                guide_resolution: p.guide_resolution,
            },
            sensing: (!p.camera.is_empty()).then_some(MapSettings {
                camera: p.camera,
                period: p.camera_period,
                range: p.camera_range,
                min: p.map_min,
                max: p.map_max,
                resolution: p.map_resolution,
                start_free: p.start_free,
            }),
            hand: p.hand,
            task: p.task,
            path: p.path,
        };
        Ok(Humanoid {
            stabiliser: None,
            context: None,
            setup: Setup {
                seed: context.seed,
                params,
            },
            current: None,
            next: None,
            history: History {
                clearance: f64::INFINITY,
                zmp_margin: f64::INFINITY,
                ..History::default()
            },
        })
    }

    fn start(&mut self, host: &mut Host<'_, '_>) -> Result<Outcome, PluginError> {
        let (mut ctx, from) = self.build(host)?;
        if let Some(settings) = self.setup.params.sensing.clone() {
            let sensing = Sensing::new(host, settings, &from.body.q)?;
            ctx.body.sensing = Some(sensing);
            observe(host, &mut ctx, &from.body.q, true)?;
        }
        // A robot the dynamics move answers for its contact forces.
        if host.center_of_pressure(ctx.body.robot).is_ok() {
            let blend = self.setup.params.blend;
            self.stabiliser = Some(Stabiliser::new(host, &ctx.body, &from.body.q, blend)?);
        }
        draw_task(host, &ctx)?;
        let mut planner = LocalPlanner::new(&ctx, &from, 0.0, 1.0);
        refresh_guide(&mut ctx, host, &mut planner, 0.0)?;
        planner.work(&mut ctx, host, u64::MAX, false)?;
        planner.work(&mut ctx, host, 0, true)?;
        let first = self.finish_planning(planner);
        self.context = Some(ctx);
        match first {
            Some(plan) => {
                let message = format!(
                    "first local plan: {} primitives, {:.2} s",
                    plan.primitives.len(),
                    plan.end.t
                );
                self.begin(host, plan)?;
                Ok(Outcome::new(PlanStatus::ApproximateSolution, message))
            }
            None => {
                // Stand and keep planning online.
                let stand = self.stop_plan(host, &from)?;
                self.begin(host, stand)?;
                Ok(Outcome::new(
                    PlanStatus::ApproximateSolution,
                    "no first local plan: standing, replanning online",
                ))
            }
        }
    }

    fn step(&mut self, host: &mut Host<'_, '_>) -> Result<(), PluginError> {
        let (t, dt) = (host.time(), host.dt());
        let t_next = t + dt;
        if self.current.is_none() {
            return Ok(());
        }
        self.sense(host)?;
        let Some(current) = &self.current else {
            return Ok(());
        };
        // Done: the stop that ends at rest, then holding still.
        let done = current.end.progress.reached;
        if t_next > current.end.t + 1e-9 {
            if !done {
                self.switch(host, t)?;
            } else if let Some(stop) = self.current.as_mut().and_then(|c| c.stop.take()) {
                self.begin(host, *stop)?;
            }
        }
        let Some(current) = &self.current else {
            return Ok(());
        };
        let sample = |t: f64| position_at(&current.samples, t, |(t, q)| (*t, q.as_slice()));
        let q = sample(t_next);
        let ctx = self.context.as_ref().expect("started");
        match &mut self.stabiliser {
            Some(stabiliser) => {
                stabiliser.command(host, &ctx.body, &q, &sample(t_next + dt), dt)?
            }
            None => {
                let body = BodyState { q, v: Vec::new() };
                host.set_base_pose(ctx.body.robot, &body.base())?;
                host.set_joint_targets(ctx.body.robot, &body.q[7..])?;
            }
        }
        if let Some(i) = current
            .traces
            .iter()
            .position(|(tt, _, _)| *tt >= t_next - 1e-9)
        {
            let (_, c, z) = current.traces[i];
            host.record_value("com_x", c.x)?;
            host.record_value("com_y", c.y)?;
            host.record_value("zmp_x", z.x)?;
            host.record_value("zmp_y", z.y)?;
        }
        // Plan the next local plan, a share of the work at every step.
        let end = current.end.t;
        let steps_left = ((end - t_next) / dt).round().max(1.0);
        let finish = t_next + dt > end - 1e-9;
        if let (Some(planner), Some(ctx)) = (self.next.as_mut(), self.context.as_mut()) {
            let s = &ctx.settings;
            let total = s.iterations + 6 * s.generation_units;
            let units = (total as f64 / steps_left).ceil() as u64;
            planner.work(ctx, host, units, finish)?;
        }
        Ok(())
    }

    fn end(&mut self, _host: &mut Host<'_, '_>) -> Result<Report, PluginError> {
        let h = &self.history;
        let budget = self.setup.params.planner.budget;
        let mapping = self
            .context
            .as_ref()
            .and_then(|c| c.body.sensing.as_ref())
            .map(|s| &s.stats);
        report(&RunReport {
            reached: h.reached_at.is_some(),
            task_error_m: h.final_error,
            max_task_error_m: h.hand_error,
            time_to_complete_s: h.reached_at,
            local_plans: h.plans,
            timing: PlanningTiming {
                planning_s: h.planning_s.clone(),
                max_planning_s: h.planning_s.iter().copied().fold(0.0, f64::max),
                budget_s: budget,
                plans_within_budget: h.planning_s.iter().filter(|s| **s <= budget).count(),
                max_budget_used_s: h.budget_used.iter().copied().fold(0.0, f64::max),
                mapping_s: mapping.map(|m| m.seconds.clone()),
            },
            sensing: mapping.map(|m| SensingReport {
                images: m.images,
                cut_plans: h.cut,
                blocked_too_late: h.too_late,
            }),
            budget_cuts: h.capped,
            steps: h.steps,
            stops: h.stops,
            invalidated_plans: h.invalidated,
            frozen: h.frozen,
            min_clearance_m: finite_or_null(h.clearance),
            min_zmp_margin_m: finite_or_null(h.zmp_margin),
            max_zmp_violation_m: (-h.zmp_margin).max(0.0),
            max_tree_size: h.tree_sizes.iter().copied().max().unwrap_or(0),
            refusals: REFUSALS.iter().copied().zip(h.refusals).collect(),
            physics: self
                .stabiliser
                .as_ref()
                .map(|s| PhysicsReport::of(&s.rest_errors)),
        })
    }
}

/// The wall-clock side of a `humanoid` run: each local plan's planning
/// time against the budget ΔT_P (the report's `timing`).
#[derive(serde::Serialize)]
struct PlanningTiming {
    /// The wall-clock time of each local plan, s.
    planning_s: Vec<f64>,
    max_planning_s: f64,
    budget_s: f64,
    plans_within_budget: usize,
    /// The most budget a local plan used, s, as the host counts it
    /// (wall-clock, or work with `budget = "work"`).
    max_budget_used_s: f64,
    /// Sensor-based planning: the time each depth image took to map, s.
    mapping_s: Option<Vec<f64>>,
}

/// What sensor-based planning did in a run.
#[derive(serde::Serialize)]
struct SensingReport {
    /// Depth images mapped.
    images: u64,
    /// Running plans cut short at a primitive's end because a newly seen
    /// obstacle blocked what followed.
    cut_plans: u64,
    /// Times a newly seen obstacle blocked the running plan with no
    /// primitive end before it to stop at.
    blocked_too_late: u64,
}

/// What a `humanoid` controller reports about its run.
#[derive(serde::Serialize)]
struct RunReport {
    /// Whether the task was done (the point reached, the path followed).
    reached: bool,
    task_error_m: f64,
    max_task_error_m: f64,
    time_to_complete_s: Option<f64>,
    local_plans: u64,
    /// Wall-clock figures, which the host keeps apart from the
    /// deterministic report.
    timing: PlanningTiming,
    /// Local plans the budget cut short.
    budget_cuts: u64,
    steps: u64,
    stops: u64,
    invalidated_plans: u64,
    frozen: u64,
    min_clearance_m: Option<f64>,
    min_zmp_margin_m: Option<f64>,
    max_zmp_violation_m: f64,
    max_tree_size: usize,
    /// Edge generations refused, by reason.
    refusals: std::collections::BTreeMap<&'static str, u64>,
    /// Sensor-based planning (with a `camera`).
    sensing: Option<SensingReport>,
    /// Execution under physics (the robot on the host's dynamics).
    physics: Option<PhysicsReport>,
}

/// How the stabiliser's execution kept to the plan under physics.
#[derive(serde::Serialize)]
struct PhysicsReport {
    /// Stances measured: each time the plan lifted a sole.
    stances: usize,
    /// How far a sole rested from its planned place, horizontally, as the
    /// plan lifted it: median and largest, m.
    sole_off_plan_median_m: Option<f64>,
    sole_off_plan_max_m: Option<f64>,
}

impl PhysicsReport {
    /// The report of the soles' rest errors `errors` (m).
    fn of(errors: &[f64]) -> Self {
        let mut sorted = errors.to_vec();
        sorted.sort_by(f64::total_cmp);
        PhysicsReport {
            stances: sorted.len(),
            sole_off_plan_median_m: sorted.get(sorted.len() / 2).copied(),
            sole_off_plan_max_m: sorted.last().copied(),
        }
    }
}

fn finite_or_null(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

impl Humanoid {
    /// Reads the robot and the task from the host: the context and the
    /// standing start.
    fn build(&mut self, host: &mut Host<'_, '_>) -> Result<(Context, Frontier), PluginError> {
        let p = self.setup.params.clone();
        let robot = host.robots()[0];
        let frame = |host: &Host<'_, '_>, name: &str| host.find_frame(robot, name);
        let soles = [frame(host, &p.soles[0])?, frame(host, &p.soles[1])?];
        let hand = frame(host, &p.hand)?;
        let limits = host.joint_limits(robot)?;
        let n = limits.len();
        let q = host.floating_configuration(robot)?;
        let joints = q[7..].to_vec();
        let base = BodyState {
            q: q.clone(),
            v: Vec::new(),
        }
        .base();
        let mut feet = [Foot {
            at: Vector2::zeros(),
            yaw: 0.0,
        }; 2];
        for side in [LEFT, RIGHT] {
            let pose = host.frame_pose(robot, soles[side], &q)?;
            if pose.translation.z.abs() > 2e-3 {
                return Err(PluginError::new(format!(
                    "the robot must start standing: sole `{}` is {:.4} m above the ground",
                    p.soles[side], pose.translation.z
                )));
            }
            let (_, _, yaw) = pose.rotation.euler_angles();
            feet[side] = Foot {
                at: pose.translation.vector.xy(),
                yaw,
            };
        }
        let stance = Stance { feet };
        let com = host.center_of_mass(robot, &q)?.position;
        let com_height = if p.gait.com_height > 0.0 {
            p.gait.com_height
        } else {
            com.z
        };
        let heading = stance.heading();
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), heading);
        let middle = stance.middle(&p.gait.sole);
        let base_offset =
            rotation.inverse() * (base.translation.vector - Vector3::new(middle.x, middle.y, 0.0));
        let separation = {
            let d = feet[LEFT].at - feet[RIGHT].at;
            let lateral = Vector2::new(-heading.sin(), heading.cos());
            d.dot(&lateral)
        };
        let gait = Gait {
            com_height,
            separation,
            ..p.gait.clone()
        };
        let path = if p.task == "point" {
            None
        } else {
            let object = host.find_object(&p.path)?;
            let points = (0..=400)
                .map(|i| {
                    host.path_pose(object, i as f64 / 400.0)
                        .map(|x| x.translation.vector)
                })
                .collect::<Result<Vec<_>, _>>()?;
            Some(TaskPath::polyline(points))
        };
        let kind = match p.task.as_str() {
            "point" => TaskKind::Point,
            "path" => TaskKind::Path,
            _ => TaskKind::Trajectory {
                start: p.start_time,
                duration: p.path_duration,
            },
        };
        let task = Task {
            kind,
            target: p.target,
            path,
            tolerance: p.tolerance,
            hand_speed: p.hand_speed,
            engage: p.engage,
            reach: p.reach,
        };
        let body = Body::new(
            robot,
            soles,
            hand,
            limits,
            joints,
            p.dt,
            p.posture_gain,
            p.damping,
            p.margin,
            p.body_zmp_margin,
        );
        let mut body = body;
        body.weigh(host, &q, p.upper_scale)?;
        let ctx = Context {
            catalogue: gait.catalogue(),
            gait,
            body,
            task,
            guide: None,
            base_offset,
            settings: p.planner.clone(),
            rng: SplitMix64::new(self.setup.seed),
        };
        let from = Frontier {
            stance,
            com: ComState {
                p: com.xy(),
                v: Vector2::zeros(),
            },
            body: BodyState {
                q,
                v: vec![0.0; n + 6],
            },
            t: 0.0,
            progress: Progress {
                s: None,
                reached: false,
            },
        };
        Ok((ctx, from))
    }

    /// Takes a finished planner's result into the history.
    fn finish_planning(&mut self, planner: LocalPlanner) -> Option<LocalPlan> {
        let h = &mut self.history;
        h.planning_s.push(planner.effort.seconds);
        h.budget_used.push(planner.effort.budget_used);
        h.capped += u64::from(planner.effort.capped);
        h.tree_sizes.push(planner.tree_size());
        for (total, n) in h.refusals.iter_mut().zip(planner.effort.refusals) {
            *total += n;
        }
        planner.result.flatten()
    }

    /// Starts running `plan` and planning the next one from its end.
    fn begin(&mut self, host: &mut Host<'_, '_>, plan: LocalPlan) -> Result<(), PluginError> {
        let h = &mut self.history;
        h.plans += 1;
        h.steps += plan
            .primitives
            .iter()
            .filter(|p| !matches!(p.kind, Kind::Free { .. }))
            .count() as u64;
        h.clearance = h.clearance.min(plan.clearance);
        h.zmp_margin = h.zmp_margin.min(plan.zmp_margin);
        h.hand_error = h.hand_error.max(plan.hand_error);
        h.footholds.extend(plan.footholds.iter().copied());
        h.com.extend(plan.traces.iter().map(|(_, c, _)| *c));
        h.zmp.extend(plan.traces.iter().map(|(_, _, z)| *z));
        let ctx = self.context.as_mut().expect("started");
        if plan.end.progress.reached && h.reached_at.is_none() {
            h.reached_at = Some(plan.end.t);
        }
        let hand = host
            .frame_pose(ctx.body.robot, ctx.body.hand, &plan.end.body.q)?
            .translation
            .vector;
        h.final_error = (hand - ctx.task.goal(&plan.end.progress)).norm();
        draw_history(host, ctx, h)?;
        // A plan that brought the task no closer widens the next one's
        // zone and work (up to three times).
        let before = self
            .current
            .as_ref()
            .map(|c| planner::remaining(ctx, &c.end));
        let after = planner::remaining(ctx, &plan.end);
        h.stagnant = match before {
            Some(before) if after >= before - STAGNATION => (h.stagnant + 1).min(2),
            _ => 0,
        };
        let widen = 1.0 + h.stagnant as f64;
        self.next = (!plan.end.progress.reached)
            .then(|| LocalPlanner::new(ctx, &plan.end, host.time(), widen));
        if let Some(planner) = self.next.as_mut() {
            refresh_guide(ctx, host, planner, host.time())?;
        }
        self.current = Some(plan);
        Ok(())
    }

    /// The current plan has ended: the next takes over, re-checked against
    /// the obstacles now, or the robot stops.
    fn switch(&mut self, host: &mut Host<'_, '_>, now: f64) -> Result<(), PluginError> {
        let from = self.current.as_ref().expect("running").end.clone();
        let result = match self.next.take() {
            Some(mut planner) => {
                let ctx = self.context.as_mut().expect("started");
                planner.work(ctx, host, 0, true)?;
                self.finish_planning(planner)
            }
            None => None,
        };
        // The plan is re-checked, and the stop it ends with.
        let ctx = self.context.as_mut().expect("started");
        let free = match &result {
            Some(plan) => {
                still_free(&mut ctx.body, host, plan, now)?
                    && match &plan.stop {
                        Some(stop) => still_free(&mut ctx.body, host, stop, now)?,
                        None => true,
                    }
            }
            None => false,
        };
        let plan = match result {
            Some(plan) if free => plan,
            Some(_) => {
                self.history.invalidated += 1;
                self.history.stops += 1;
                self.stop_plan(host, &from)?
            }
            None => {
                self.history.stops += 1;
                self.stop_plan(host, &from)?
            }
        };
        self.begin(host, plan)
    }

    /// A stop in double support from `from`: the free-CoM primitive to the
    /// middle, the hand held; if even that fails, the robot holds still.
    fn stop_plan(
        &mut self,
        host: &mut Host<'_, '_>,
        from: &Frontier,
    ) -> Result<LocalPlan, PluginError> {
        let ctx = self.context.as_mut().expect("started");
        let now = host.time();
        // The stop validated with the plan that just ended, if still free;
        // else one made now.
        let stored = self.current.as_mut().and_then(|c| c.stop.take());
        if let Some(stop) = stored {
            let stop = *stop;
            if still_free(&mut ctx.body, host, &stop, now)? {
                return Ok(stop);
            }
        }
        if let Some(stop) = stop_motion(ctx, host, from, now)? {
            return Ok(stop);
        }
        self.history.frozen += 1;
        let hold = 0.5;
        let k = (hold / ctx.body.dt).round() as usize;
        let mut still = from.clone();
        still.t += hold;
        still.body.v.iter_mut().for_each(|v| *v = 0.0);
        still.com.v = Vector2::zeros();
        Ok(LocalPlan {
            samples: (1..=k)
                .map(|i| (from.t + i as f64 * ctx.body.dt, from.body.q.clone()))
                .collect(),
            traces: Vec::new(),
            primitives: Vec::new(),
            footholds: Vec::new(),
            stop: None,
            end: still,
            hand_error: 0.0,
            clearance: f64::INFINITY,
            zmp_margin: f64::INFINITY,
            ends: Vec::new(),
        })
    }
}

impl Humanoid {
    /// Sensor-based planning, at every step: every camera period an image
    /// goes into the map, and what runs and what is planned is re-checked
    /// against it. A next plan that is no longer clear is dropped (and
    /// planned again from the running plan's end); a running plan that is
    /// no longer clear is cut short at the latest end of a primitive before
    /// the blocked part from which a stop is clear, and stops there (then
    /// replans).
    fn sense(&mut self, host: &mut Host<'_, '_>) -> Result<(), PluginError> {
        let ctx = self.context.as_mut().expect("started");
        let Some(sensing) = &ctx.body.sensing else {
            return Ok(());
        };
        let every = (sensing.period() / host.dt()).round().max(1.0) as u64;
        if !host.step_index().is_multiple_of(every) {
            return Ok(());
        }
        let now = host.time();
        let q = host.floating_configuration(ctx.body.robot)?;
        let draw_map = host.step_index().is_multiple_of(every * MAP_DRAWN_EVERY);
        observe(host, ctx, &q, draw_map)?;
        // The next plan, once planned.
        let stale = match self.next.as_ref().and_then(LocalPlanner::plan) {
            Some(plan) => {
                !still_free(&mut ctx.body, host, plan, now)?
                    || match &plan.stop {
                        Some(stop) => !still_free(&mut ctx.body, host, stop, now)?,
                        None => false,
                    }
            }
            None => false,
        };
        let current = self.current.as_mut().expect("running");
        if stale {
            self.history.invalidated += 1;
            let mut planner = LocalPlanner::new(ctx, &current.end, now, 1.0);
            refresh_guide(ctx, host, &mut planner, now)?;
            self.next = Some(planner);
        }
        // The running plan, from now on.
        let mut blocked = None;
        for (t, q) in current.samples.iter().filter(|(t, _)| *t > now) {
            if ctx.body.clearance(host, q, now, Unknown::NoEntry, 1e-3)? <= 0.0 {
                blocked = Some(*t);
                break;
            }
        }
        if blocked.is_none()
            && let Some(stop) = &current.stop
            && !still_free(&mut ctx.body, host, stop, now)?
        {
            current.stop = None;
            // With no stop at its end any more and no next plan ready to
            // follow, the running plan is cut short as if blocked at its
            // end (else the robot might have to halt there at once).
            if self.next.as_ref().and_then(LocalPlanner::plan).is_none() {
                blocked = Some(current.end.t);
            }
        }
        let Some(blocked) = blocked else {
            return Ok(());
        };
        // The latest primitive end before the blocked part from which the
        // robot can stop (a stop validated against the map now).
        let mut stop_at = None;
        for k in (0..current.ends.len()).rev() {
            let end = &current.ends[k].0;
            if end.t <= now + 1e-9 || end.t >= blocked {
                continue;
            }
            if let Some(stop) = stop_motion(ctx, host, end, now)? {
                stop_at = Some((k, stop));
                break;
            }
        }
        let h = &mut self.history;
        match stop_at {
            Some((k, stop)) => {
                let (steps, footholds, traces) = current.cut(k + 1);
                current.stop = Some(Box::new(stop));
                h.steps -= steps as u64;
                h.footholds.truncate(h.footholds.len() - footholds);
                h.com.truncate(h.com.len() - traces);
                h.zmp.truncate(h.zmp.len() - traces);
                h.cut += 1;
                h.invalidated += 1;
                // Nothing planned from the old end can follow.
                self.next = None;
            }
            None => {
                if h.too_late == 0 {
                    warn!(
                        "a newly seen obstacle blocks the running plan at t = {blocked:.2} s, and it has no primitive end before it to stop at"
                    );
                }
                h.too_late += 1;
            }
        }
        Ok(())
    }
}

/// The map is drawn every this many images.
const MAP_DRAWN_EVERY: u64 = 20;

/// Cells per side of the voxels the map is drawn in.
const MAP_VOXEL_CELLS: usize = 2;

/// Takes a camera image with the robot at `q` into the map, and draws the
/// camera's frustum (and the map, when `draw_map`).
fn observe(
    host: &mut Host<'_, '_>,
    ctx: &mut Context,
    q: &[f64],
    draw_map: bool,
) -> Result<(), PluginError> {
    let sensing = ctx.body.sensing.as_mut().expect("sensing");
    let pose = sensing.observe(host, ctx.body.robot, q)?;
    host.draw_lines("camera", &sensing.frustum(&pose), [0.6, 0.6, 0.95])?;
    if draw_map {
        let (voxels, size) = sensing.occupied_voxels(MAP_VOXEL_CELLS);
        host.draw_voxels("map", &voxels, size, [0.85, 0.45, 0.2])?;
    }
    Ok(())
}

/// Whether `plan` is still collision-free with the obstacles as they are
/// at `now` and clear of what the map now holds unknown or occupied (its
/// margins were checked when it was validated).
fn still_free(
    body: &mut Body,
    host: &mut Host<'_, '_>,
    plan: &LocalPlan,
    now: f64,
) -> Result<bool, PluginError> {
    for (_, q) in &plan.samples {
        if body.clearance(host, q, now, Unknown::NoEntry, 1e-3)? <= 0.0 {
            return Ok(false);
        }
    }
    Ok(true)
}

/// Recomputes the walking guide toward the point being approached, with
/// the obstacles as they are at `seen` (part of the local plan's effort).
fn refresh_guide(
    ctx: &mut Context,
    host: &mut Host<'_, '_>,
    planner: &mut LocalPlanner,
    seen: f64,
) -> Result<(), PluginError> {
    let started = std::time::Instant::now();
    let watch = BudgetWatch::start(host);
    let from = planner.start_com();
    let progress = planner.start_progress();
    if progress.s.is_some() {
        ctx.guide = None;
        return Ok(());
    }
    let goal = ctx.task.goal(&progress).xy();
    let pad = 1.5;
    let low = Vector2::new(from.x.min(goal.x) - pad, from.y.min(goal.y) - pad);
    let high = Vector2::new(from.x.max(goal.x) + pad, from.y.max(goal.y) + pad);
    let mut failure = None;
    let engage = ctx.task.engage;
    let (resolution, clearance) = (ctx.settings.guide_resolution, ctx.settings.guide_margin);
    let guide = Guide::new(
        low,
        high,
        resolution,
        |p| {
            // Unknown space is taken to be passable: the guide only points
            // the way; plans keep to space seen free.
            let q = nominal_at(ctx, p, 0.0);
            match ctx
                .body
                .clearance(host, &q, seen, Unknown::Passes, clearance)
            {
                Ok(found) => found >= clearance,
                Err(e) => {
                    failure.get_or_insert(e);
                    false
                }
            }
        },
        |p| (p - goal).norm() <= engage,
    );
    if let Some(e) = failure {
        return Err(e);
    }
    ctx.guide = Some(guide);
    planner.effort.seconds += started.elapsed().as_secs_f64();
    planner.effort.budget_used += watch.used(host);
    Ok(())
}

/// The task in the replay: the target's cross or the path (blue).
fn draw_task(host: &mut Host<'_, '_>, ctx: &Context) -> Result<(), PluginError> {
    let lines: Vec<(Vector3<f64>, Vector3<f64>)> = match &ctx.task.path {
        Some(path) => (0..100)
            .map(|i| {
                (
                    path.position(i as f64 / 100.0),
                    path.position((i + 1) as f64 / 100.0),
                )
            })
            .collect(),
        None => {
            let t = ctx.task.target;
            let d = 0.03;
            vec![
                (t - Vector3::x() * d, t + Vector3::x() * d),
                (t - Vector3::y() * d, t + Vector3::y() * d),
                (t - Vector3::z() * d, t + Vector3::z() * d),
            ]
        }
    };
    host.draw_lines("task", &lines, [0.3, 0.8, 1.0])?;
    Ok(())
}

/// The footsteps (green soles), CoM (red) and ZMP (yellow) traces so far.
fn draw_history(host: &mut Host<'_, '_>, ctx: &Context, h: &History) -> Result<(), PluginError> {
    let mut soles = Vec::new();
    for (foot, side) in &h.footholds {
        let c = ctx.gait.sole.corners(foot, *side, 0.0);
        for i in 0..4 {
            let (a, b) = (c[i], c[(i + 1) % 4]);
            soles.push((Vector3::new(a.x, a.y, 0.001), Vector3::new(b.x, b.y, 0.001)));
        }
    }
    host.draw_lines("footsteps", &soles, [0.2, 0.8, 0.3])?;
    let com: Vec<_> = h.com.windows(2).step_by(2).map(|w| (w[0], w[1])).collect();
    host.draw_lines("com", &com, [0.9, 0.2, 0.2])?;
    let zmp: Vec<_> = h
        .zmp
        .windows(2)
        .step_by(2)
        .map(|w| {
            (
                Vector3::new(w[0].x, w[0].y, 0.002),
                Vector3::new(w[1].x, w[1].y, 0.002),
            )
        })
        .collect();
    host.draw_lines("zmp", &zmp, [0.95, 0.85, 0.1])?;
    Ok(())
}

export_plugin!(Humanoid);
