//! Anytime whole-body planning for humanoids (PLANNERS.md §3), as a Gantry
//! plugin: walking emerges from a tree of CoM movement primitives
//! ([`primitives`]) realised by whole-body motion generation ([`body`]),
//! planned while executing ([`planner`]).
//!
//! Offline (`start`) it plans the first local plan from the standing
//! robot. Online, at every step it plays the current local plan back
//! (floating base and joints set from the plan, kinematic mode) and spends
//! a share of the budget on the next local plan, which starts where the
//! current one ends. When the current plan ends the next takes over, once
//! re-checked against the obstacles as they are then; without a valid one
//! the robot stops in double support (the free-CoM primitive) and replans.

pub mod body;
pub mod guide;
pub mod planner;
pub mod primitives;
pub mod task;

use gantry_planning_kit::SplitMix64;
use gantry_planning_kit::playback::position_at;
use gantry_planning_kit::task::TaskPath;
use gantry_plugin_api::prelude::nalgebra::{UnitQuaternion, Vector2, Vector3};
use gantry_plugin_api::prelude::*;

use body::{Body, BodyState};
use guide::Guide;
use planner::{
    Context, Frontier, LocalPlan, LocalPlanner, PlannerSettings, REFUSALS, nominal_at, stop_motion,
};
use primitives::{ComState, Foot, Gait, Kind, LEFT, RIGHT, Sole, Stance};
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
    dt: f64,
    posture_gain: f64,
    upper_scale: f64,
    damping: f64,
    margin: f64,
    planner: PlannerSettings,
}

/// What happened, for the report and the replay.
#[derive(Debug, Clone, Default)]
struct History {
    plans: u64,
    planning_s: Vec<f64>,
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
}

impl Plugin for Humanoid {
    fn manifest() -> Manifest {
        Manifest::new("humanoid")
            .description("Anytime whole-body planning for humanoids with CoM movement primitives (PLANNERS.md §3).")
            .robots(1, 1)
            .text("hand", "the link whose origin does the task", "r_gripper")
            .text("left_sole", "the left sole frame (its origin on the ground, z up)", "l_sole")
            .text("right_sole", "the right sole frame", "r_sole")
            .text("task", "point (reach `target`), path (follow scene path `path`) or trajectory (follow it from `start_time` for `path_duration` s)", "point")
            .numbers("target", "the point task's target, m", &[0.0, 0.0, 0.0], -1e3, 1e3)
            .text("path", "the scene path of a path or trajectory task", "")
            .number("start_time", "trajectory: when the hand must be at the path's start, s", 5.0, 0.0, 1e6)
            .number("path_duration", "trajectory: how long the path takes, s", 10.0, 1e-3, 1e6)
            .number("tolerance", "the hand is on the task within this distance, m", 0.01, 1e-5, 1.0)
            .number("hand_speed", "the hand's speed toward a point, m/s", 0.15, 1e-3, 10.0)
            .number("engage", "the hand reaches for a point once the CoM is this close to it horizontally, m", 0.25, 0.01, 10.0)
            .number("reach", "... and once the hand is this close to it, m", 0.15, 0.001, 10.0)
            .number("com_height", "CoM height z_c of the primitives, m (0: as the robot stands)", 0.0, 0.0, 10.0)
            .numbers("step_lengths", "forward step lengths of the catalogue, m (negative: backward)", &[-0.02, 0.0, 0.02, 0.04, 0.06], -1.0, 1.0)
            .numbers("turns", "heading changes of a step, rad (each foot turns outward)", &[0.0, 0.25], 0.0, 1.5)
            .number("step_height", "swing-foot apex height, m", 0.02, 0.0, 1.0)
            .numbers("sole", "sole rectangle length and width, m", &[0.16, 0.088], 0.0, 10.0)
            .numbers("sole_center", "the rectangle's centre in the left sole frame (mirrored for the right), m", &[0.02, 0.005], -10.0, 10.0)
            .number("static_hold", "static step: where the CoM waits, from the double support's middle (0) to over the support sole (1); also the free CoM's side targets", 0.7, 0.0, 1.0)
            .number("static_shift", "static step: each CoM shift, s", 0.6, 0.01, 100.0)
            .number("static_swing", "static step: swing time, s", 0.6, 0.01, 100.0)
            .number("dynamic_swing", "dynamic step: single support, s", 0.4, 0.01, 100.0)
            .number("dynamic_double", "dynamic step: double support, s", 0.1, 0.01, 100.0)
            .number("capture", "dynamic step: ξ_T from the new double support's middle (0) to the new sole (1)", 0.9, 0.0, 1.0)
            .number("free_time", "free-CoM primitive duration, s", 1.0, 0.02, 100.0)
            .number("zmp_margin", "ZMP margin of the primitives' references inside the soles, m", 0.015, 0.0, 0.1)
            .number("body_zmp_margin", "ZMP margin the whole-body motion keeps, m", 0.002, 0.0, 0.1)
            .number("dt", "integration step of the whole-body motion, s", 0.01, 1e-4, 0.1)
            .number("posture_gain", "null-space gain toward the starting posture, 1/s", 2.0, 0.0, 1e3)
            .number("upper_scale", "W^(-1/2) of the joints that move neither sole (arms, head) in the weighted least-norm solution", 0.2, 1e-3, 1.0)
            .number("damping", "damping of the pseudoinverse", 5e-3, 0.0, 1.0)
            .number("margin", "clearance the body keeps from obstacles, m", 0.01, 0.0, 1.0)
            .number("lazy_margin", "clearance of the occupancy volume at lazy vertices, m", 0.06, 0.0, 1.0)
            .number("guide_margin", "clearance of the walking guide's cells, m", 0.15, 0.0, 1.0)
            .number("guide_resolution", "walking guide cell size, m", 0.1, 0.01, 1.0)
            .number("zone", "planning zone radius around the local plan's start, m", 0.4, 0.01, 100.0)
            .integer("iterations", "lazy iterations per local plan", 300, 1, 1 << 30)
            .integer("validations", "edge generations per local plan at most", 20, 1, 1 << 30)
            .integer("generation_units", "work units of an edge generation (a lazy iteration is one)", 20, 1, 1 << 20)
            .number("budget", "ΔT_P: wall-clock planning budget of a local plan, s", 0.5, 1e-3, 1e3)
            .number("gamma_scale", "λ of the task compatibility γ, s", 2.0, 1e-3, 1e3)
            .number("walk_speed", "walking speed of the time-to-go estimate, m/s", 0.1, 1e-3, 10.0)
            .number("turn_speed", "turning speed of the time-to-go estimate, rad/s", 0.25, 1e-3, 10.0)
            .numbers("reach_offset", "where the target should be in the stance frame (x forward, y left) for the hand to reach it, m", &[0.17, -0.1], -10.0, 10.0)
            .number("time_weight", "weight of a vertex's own time in its cost to go (below 1: of two vertices as far along, the earlier wins)", 0.25, 0.0, 1.0)
            .number("greedy", "probability of taking the primitive with the least cost to go instead of a random one", 0.3, 0.0, 1.0)
            .number("ds_max", "path task: the largest advance in s of one primitive", 0.1, 1e-4, 1.0)
    }

    fn create(context: &CreateContext) -> Result<Self, PluginError> {
        let p = &context.parameters;
        let pair = |name: &str| -> Result<Vector2<f64>, PluginError> {
            match p.numbers(name)? {
                [a, b] => Ok(Vector2::new(*a, *b)),
                other => Err(PluginError::new(format!(
                    "`{name}` needs 2 numbers, not {}",
                    other.len()
                ))),
            }
        };
        let target = match p.numbers("target")? {
            [x, y, z] => Vector3::new(*x, *y, *z),
            other => {
                return Err(PluginError::new(format!(
                    "`target` needs 3 numbers, not {}",
                    other.len()
                )));
            }
        };
        let task = p.text("task")?.to_owned();
        if !["point", "path", "trajectory"].contains(&task.as_str()) {
            return Err(PluginError::new(format!(
                "`task` is point, path or trajectory, not `{task}`"
            )));
        }
        if task != "point" && p.text("path")?.is_empty() {
            return Err(PluginError::new(format!(
                "a {task} task needs `path`, a scene path"
            )));
        }
        if p.numbers("step_lengths")?.is_empty() || p.numbers("turns")?.is_empty() {
            return Err(PluginError::new(
                "`step_lengths` and `turns` need at least one value each",
            ));
        }
        let params = Params {
            hand: p.text("hand")?.to_owned(),
            soles: [
                p.text("left_sole")?.to_owned(),
                p.text("right_sole")?.to_owned(),
            ],
            task,
            target,
            path: p.text("path")?.to_owned(),
            start_time: p.number("start_time")?,
            path_duration: p.number("path_duration")?,
            tolerance: p.number("tolerance")?,
            hand_speed: p.number("hand_speed")?,
            engage: p.number("engage")?,
            reach: p.number("reach")?,
            gait: Gait {
                com_height: p.number("com_height")?,
                gravity: GRAVITY,
                sole: Sole {
                    size: pair("sole")?,
                    center: pair("sole_center")?,
                },
                separation: 0.0,
                step_height: p.number("step_height")?,
                lengths: p.numbers("step_lengths")?.to_vec(),
                turns: p.numbers("turns")?.to_vec(),
                static_hold: p.number("static_hold")?,
                static_shift: p.number("static_shift")?,
                static_swing: p.number("static_swing")?,
                dynamic_swing: p.number("dynamic_swing")?,
                dynamic_double: p.number("dynamic_double")?,
                capture: p.number("capture")?,
                free_time: p.number("free_time")?,
                zmp_margin: p.number("zmp_margin")?,
            },
            body_zmp_margin: p.number("body_zmp_margin")?,
            dt: p.number("dt")?,
            posture_gain: p.number("posture_gain")?,
            upper_scale: p.number("upper_scale")?,
            damping: p.number("damping")?,
            margin: p.number("margin")?,
            planner: PlannerSettings {
                zone: p.number("zone")?,
                iterations: p.integer("iterations")? as u64,
                validations: p.integer("validations")? as u64,
                generation_units: p.integer("generation_units")? as u64,
                budget: p.number("budget")?,
                gamma_scale: p.number("gamma_scale")?,
                walk_speed: p.number("walk_speed")?,
                turn_speed: p.number("turn_speed")?,
                lazy_margin: p.number("lazy_margin")?,
                ds_max: p.number("ds_max")?,
                greedy: p.number("greedy")?,
                time_weight: p.number("time_weight")?,
                reach_offset: pair("reach_offset")?,
                guide_margin: p.number("guide_margin")?,
                guide_resolution: p.number("guide_resolution")?,
            },
        };
        Ok(Humanoid {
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
        let q = position_at(&current.samples, t_next, |(t, q)| (*t, q.as_slice()));
        let body = BodyState { q, v: Vec::new() };
        host.set_base_pose(
            self.context.as_ref().expect("started").body.robot,
            &body.base(),
        )?;
        let robot = self.context.as_ref().expect("started").body.robot;
        host.set_joint_targets(robot, &body.q[7..])?;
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
        let mut report = Report::new();
        let reached = h.reached_at.is_some();
        report.insert("reached".into(), json!(reached));
        report.insert("task_error_m".into(), json!(h.final_error));
        report.insert("max_task_error_m".into(), json!(h.hand_error));
        report.insert("time_to_complete_s".into(), json!(h.reached_at));
        report.insert("local_plans".into(), json!(h.plans));
        report.insert("planning_s".into(), json!(h.planning_s));
        report.insert(
            "max_planning_s".into(),
            json!(h.planning_s.iter().copied().fold(0.0, f64::max)),
        );
        report.insert("budget_s".into(), json!(budget));
        report.insert(
            "plans_within_budget".into(),
            json!(h.planning_s.iter().filter(|s| **s <= budget).count()),
        );
        report.insert("budget_cuts".into(), json!(h.capped));
        report.insert("steps".into(), json!(h.steps));
        report.insert("stops".into(), json!(h.stops));
        report.insert("invalidated_plans".into(), json!(h.invalidated));
        report.insert("frozen".into(), json!(h.frozen));
        report.insert("min_clearance_m".into(), json!(finite_or_null(h.clearance)));
        report.insert(
            "min_zmp_margin_m".into(),
            json!(finite_or_null(h.zmp_margin)),
        );
        report.insert(
            "max_zmp_violation_m".into(),
            json!((-h.zmp_margin).max(0.0)),
        );
        report.insert(
            "max_tree_size".into(),
            json!(h.tree_sizes.iter().copied().max().unwrap_or(0)),
        );
        let refusals: serde_json::Map<String, serde_json::Value> = REFUSALS
            .iter()
            .zip(h.refusals)
            .map(|(name, n)| ((*name).to_owned(), json!(n)))
            .collect();
        report.insert("refusals".into(), serde_json::Value::Object(refusals));
        Ok(report)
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
        let mut joints = vec![0.0; n];
        host.joint_positions(robot, &mut joints)?;
        let base = host.object_pose(gantry_plugin_api::sdk::robot_object(robot), 0.0)?;
        let mut q = Vec::with_capacity(7 + n);
        q.extend_from_slice(base.translation.vector.as_slice());
        q.extend_from_slice(base.rotation.coords.as_slice());
        q.extend_from_slice(&joints);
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
        let (_, com) = host.center_of_mass(robot, &q)?;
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
            let object = host
                .find_object(&p.path)
                .ok_or_else(|| PluginError::new(format!("no path `{}` in the scene", p.path)))?;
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
        let ctx = self.context.as_ref().expect("started");
        let free = match &result {
            Some(plan) => {
                still_free(ctx, host, plan, now)?
                    && match &plan.stop {
                        Some(stop) => still_free(ctx, host, stop, now)?,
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
            if still_free(ctx, host, &stop, now)? {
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
        })
    }
}

/// Whether `plan` is still collision-free with the obstacles as they are
/// at `now` (its margins were checked when it was validated).
fn still_free(
    ctx: &Context,
    host: &mut Host<'_, '_>,
    plan: &LocalPlan,
    now: f64,
) -> Result<bool, PluginError> {
    for (_, q) in &plan.samples {
        if host.in_collision(ctx.body.robot, q, now)? {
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
            let q = nominal_at(ctx, p, 0.0);
            match host.min_distance(ctx.body.robot, &q, seen) {
                Ok(found) => found.is_none_or(|d| d.distance >= clearance),
                Err(e) => {
                    failure.get_or_insert(e);
                    false
                }
            }
        },
        |p| (p - goal).norm() <= engage,
    );
    if let Some(e) = failure {
        return Err(e.into());
    }
    ctx.guide = Some(guide);
    planner.effort.seconds += started.elapsed().as_secs_f64();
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
