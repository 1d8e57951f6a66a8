//! Opportunistic STCMP (PLANNERS.md §2): motion planning with a soft task
//! constraint, as a Gantry plugin.
//!
//! The link `link` should follow the scene path `path`, y_d(s), exactly,
//! but may stray from it by up to Δy per component (`tolerance`). The
//! plugin grows one tree T in C_soft ∩ C_free, alternating two planners:
//!
//! - the hard planner (HP) integrates ṽ = J#(y_d' + K e) + (I − J#J) w̃
//!   from a vertex on L_j to L_{j+1}, keeping the frontier index h, a
//!   failure counter per vertex and a no-progress counter; it declares an
//!   obstruction when the no-progress counter reaches `m_fron_max` and
//!   every vertex on L_h has failed `m_fail_max` times;
//! - the soft planner (SP) then finds s_k, the first sample past s_h with
//!   at least `m_free_min` collision-free IK solutions, and grows T_soft
//!   from a random vertex on L_h: a step η toward a random configuration,
//!   then steps along Jᵀe at s + δs until S_k is reached or the state is
//!   invalid or leaves the soft task; from S_k the HP resumes.
//!
//! Every state is checked for collisions and self-collisions, joint
//! limits, a manipulability threshold and |e| ≤ Δy, and every edge at
//! `resolution` rad. `mode` = `hard` or `soft` runs one planner alone (the
//! comparisons of the issue). Obstacles are fixed (checked at time 0). The
//! plan is played back at `joint_speed` of the velocity limits.

mod settings;

use gantry_planning_kit::SplitMix64;
use gantry_planning_kit::playback::position_at;
use gantry_planning_kit::step::task_step;
use gantry_planning_kit::task::{TaskPath, ToleranceProfile};
use gantry_planning_kit::tree::Tree;
use gantry_plugin_api::prelude::nalgebra::{DMatrix, DVector, Isometry3, Matrix6xX, Vector3};
use gantry_plugin_api::prelude::*;
use gantry_plugin_api::termination::Termination;
use settings::StcmpSettings;

/// A state is on the hard task (L(s)) within this error, m.
const ON_TASK: f64 = 1e-3;

/// An obstruction is also declared after this many times `m_fron_max`
/// iterations without frontier progress.
const STAGNATION: u32 = 4;

/// The soft planner's correction steps toward the tolerance, at most.
const PROJECTION_STEPS: usize = 50;

/// The plugin's settings and, after `start`, its plan.
pub struct Stcmp {
    settings: StcmpSettings,
    /// Δy along the path, from `tolerance` or `tolerance_profile`.
    tolerance: ToleranceProfile,
    rng: SplitMix64,
    plan: Option<Plan>,
}

/// Which planners run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// The hard planner, and the soft planner on obstructions.
    Opportunistic,
    /// The hard planner alone.
    Hard,
    /// The soft planner alone, from the start to the end of the task.
    Soft,
}

choice_setting!(Mode {
    Mode::Opportunistic => "opportunistic",
    Mode::Hard => "hard",
    Mode::Soft => "soft",
});

/// A geometric joint path, timed for playback, and what the search cost.
struct Plan {
    robot: RobotId,
    /// (t, q) in time order.
    samples: Vec<(f64, Vec<f64>)>,
    tree_size: usize,
    soft_tree_size: usize,
    obstructions: usize,
    iterations: u64,
    planning_s: f64,
    hard_fraction: f64,
    /// Stretches of the plan off the hard task.
    departures: usize,
    max_ratio: f64,
    mean_ratio: f64,
}

/// One planned state: path parameter and configuration.
#[derive(Debug, Clone)]
struct State {
    s: f64,
    q: Vec<f64>,
}

/// A vertex's bookkeeping beside the tree: its path parameter, how often
/// an extension from it failed, and the states leading to it from its
/// parent.
struct Info {
    s: f64,
    fails: u32,
    subpath: Vec<State>,
}

/// The robot's view for the search: host calls and the task.
struct Search<'a, 'h, 'w> {
    host: &'a mut Host<'h, 'w>,
    robot: RobotId,
    frame: FrameId,
    limits: Vec<JointLimits>,
    task: TaskPath,
    tolerance: ToleranceProfile,
    manipulability_min: f64,
    resolution: f64,
    margin: f64,
    jacobian: Matrix6xX<f64>,
}

impl Search<'_, '_, '_> {
    /// The task error e = y_d(s) − y(q).
    fn error(&mut self, q: &[f64], s: f64) -> Result<Vector3<f64>, PluginError> {
        let y = self
            .host
            .frame_pose(self.robot, self.frame, q)?
            .translation
            .vector;
        Ok(self.task.position(s) - y)
    }

    /// The link's position Jacobian at q (3 × n).
    fn jacobian(&mut self, q: &[f64]) -> Result<DMatrix<f64>, PluginError> {
        self.host
            .frame_jacobian(self.robot, self.frame, q, &mut self.jacobian)?;
        Ok(DMatrix::from_fn(3, q.len(), |r, c| self.jacobian[(r, c)]))
    }

    /// Whether q is a valid state at s: inside the joint limits, free of
    /// collision, away from singularities (√det(J Jᵀ) over the threshold)
    /// and compliant with the soft task.
    fn valid(&mut self, q: &[f64], s: f64) -> Result<bool, PluginError> {
        if !self.valid_for_the_task(q, s)? {
            return Ok(false);
        }
        if self.host.in_collision(self.robot, q, 0.0)? {
            return Ok(false);
        }
        Ok(self.margin <= 0.0
            || self
                .host
                .min_distance(self.robot, q, 0.0)?
                .is_none_or(|p| p.distance > self.margin))
    }

    /// The validity of q at s apart from collision: inside the joint
    /// limits, compliant with the soft task, away from singularities.
    fn valid_for_the_task(&mut self, q: &[f64], s: f64) -> Result<bool, PluginError> {
        if q.iter()
            .zip(&self.limits)
            .any(|(x, l)| *x < l.lower || *x > l.upper)
        {
            return Ok(false);
        }
        let error = self.error(q, s)?;
        if !self.tolerance.at(s).admits(&error) {
            return Ok(false);
        }
        Ok(manipulability(&self.jacobian(q)?) >= self.manipulability_min)
    }

    /// Whether the straight edge from (a, s_a) to (b, s_b) is valid: the
    /// task, limits and singularities at `resolution` rad (q and s
    /// interpolated together; b itself checked), and the clearance `margin`
    /// all along it, between the checked points too (the host's
    /// [`Host::motion_clear`]).
    fn edge_valid(&mut self, a: &State, b: &State) -> Result<bool, PluginError> {
        let longest =
            a.q.iter()
                .zip(&b.q)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
        let steps = ((longest / self.resolution).ceil() as usize).max(1);
        let mut q = vec![0.0; a.q.len()];
        for k in 1..=steps {
            let u = k as f64 / steps as f64;
            for (x, (p, r)) in q.iter_mut().zip(a.q.iter().zip(&b.q)) {
                *x = p + (r - p) * u;
            }
            if !self.valid_for_the_task(&q, a.s + (b.s - a.s) * u)? {
                return Ok(false);
            }
        }
        Ok(self
            .host
            .motion_clear(self.robot, &a.q, &b.q, self.margin, 0.0)?)
    }

    /// A random configuration within the limits (turns within ±π).
    fn random_configuration(&self, rng: &mut SplitMix64) -> Vec<f64> {
        self.limits
            .iter()
            .map(|l| {
                rng.range(
                    l.lower.max(-std::f64::consts::PI),
                    l.upper.min(std::f64::consts::PI),
                )
            })
            .collect()
    }

    /// A random IK solution of y_d(s) (the host's, from a random seed),
    /// if it converged.
    fn random_solution(
        &mut self,
        s: f64,
        rng: &mut SplitMix64,
    ) -> Result<Option<Vec<f64>>, PluginError> {
        let y = self.task.position(s);
        let seed = self.random_configuration(rng);
        let ik = self.host.inverse_kinematics(
            self.robot,
            self.frame,
            &Isometry3::translation(y.x, y.y, y.z),
            IkGoalKind::Position,
            &seed,
            &IkOptions {
                restarts: 0,
                seed: rng.next_u64(),
            },
        )?;
        Ok((ik.outcome == IkOutcome::Converged).then_some(ik.q))
    }

    /// The hard planner's motion: from `from` to s_to by substeps of
    /// Δq = J#(Δy_d + k_p |ds| e) + (I − J#J) w̃ |ds|, every state and
    /// edge checked; it must end on the hard task. The states after
    /// `from`, or `None`.
    fn hard_motion(
        &mut self,
        settings: &StcmpSettings,
        from: &State,
        s_to: f64,
        residual: &DVector<f64>,
    ) -> Result<Option<Vec<State>>, PluginError> {
        let m = settings.substeps;
        let ds = (s_to - from.s) / m as f64;
        let correction = (settings.kp * ds.abs()).min(1.0);
        let residual = residual * ds.abs();
        let mut here = from.clone();
        let mut out = Vec::with_capacity(m);
        for _ in 0..m {
            let error = self.error(&here.q, here.s)?;
            let wanted =
                self.task.position(here.s + ds) - self.task.position(here.s) + error * correction;
            let j = self.jacobian(&here.q)?;
            let rhs = DVector::from_column_slice(wanted.as_slice());
            let Some(dq) = task_step(&j, &rhs, &residual, 1e-4) else {
                return Ok(None);
            };
            let next = State {
                s: here.s + ds,
                q: here.q.iter().zip(dq.iter()).map(|(a, b)| a + b).collect(),
            };
            if !self.edge_valid(&here, &next)? {
                return Ok(None);
            }
            out.push(next.clone());
            here = next;
        }
        if self.error(&here.q, here.s)?.norm() > ON_TASK {
            return Ok(None);
        }
        Ok(Some(out))
    }

    /// The soft planner: grows T_soft from `root` (on L_h) until it reaches
    /// S(s_k); returns the states from the root to there, or `None` after
    /// `soft_iterations`. Adds the vertices it grew to `grown`.
    fn soft_phase(
        &mut self,
        settings: &StcmpSettings,
        root: &State,
        s_k: f64,
        rng: &mut SplitMix64,
        grown: &mut usize,
        stop: &mut dyn FnMut(&mut Self) -> bool,
    ) -> Result<Option<Vec<State>>, PluginError> {
        let mut tree = Tree::new(root.q.clone(), 0.0, 0);
        let mut states = vec![root.clone()];
        for _ in 0..settings.soft_iterations {
            if stop(self) {
                return Ok(None);
            }
            let q_rand = self.random_configuration(rng);
            let Some(near) = tree.nearest(&q_rand, 0.0, 0.0, false) else {
                continue;
            };
            let start = states[near].clone();
            // One step η toward q_rand, then steps q ← q + η Jᵀe/‖Jᵀe‖
            // (e = y_d − y) toward the task at s + δs until the state is
            // compliant with the soft task there: anywhere in the
            // tolerance, not on the exact task.
            let toward: Vec<f64> = q_rand.iter().zip(&start.q).map(|(r, q)| r - q).collect();
            let length = toward.iter().map(|x| x * x).sum::<f64>().sqrt();
            if length < 1e-12 {
                continue;
            }
            let step = settings.eta.min(length) / length;
            let mut q: Vec<f64> = start
                .q
                .iter()
                .zip(&toward)
                .map(|(q, d)| q + d * step)
                .collect();
            let s = (start.s + settings.delta_s).min(s_k);
            let mut compliant = false;
            for _ in 0..PROJECTION_STEPS {
                let e = self.error(&q, s)?;
                if self.tolerance.at(s).admits(&e) {
                    compliant = true;
                    break;
                }
                let j = self.jacobian(&q)?;
                let g = j.transpose() * DVector::from_column_slice(e.as_slice());
                if g.norm() < 1e-12 {
                    break;
                }
                let along = settings.eta.min(e.norm()) / g.norm();
                for (x, d) in q.iter_mut().zip(g.iter()) {
                    *x += d * along;
                }
            }
            let next = State { s, q };
            if !compliant || !self.edge_valid(&start, &next)? {
                continue;
            }
            let id = tree.add(next.q.clone(), 0.0, 0, near);
            states.push(next.clone());
            *grown += 1;
            if next.s >= s_k {
                let path = tree.path_to(id);
                return Ok(Some(
                    path.into_iter()
                        .skip(1)
                        .map(|i| states[i].clone())
                        .collect(),
                ));
            }
        }
        Ok(None)
    }

    /// The first sample index past `h` with at least `m_free_min`
    /// collision-free IK solutions (out of `free_trials` tries), if any.
    fn obstruction_end(
        &mut self,
        settings: &StcmpSettings,
        h: usize,
        rng: &mut SplitMix64,
    ) -> Result<Option<usize>, PluginError> {
        for k in h + 1..=settings.samples {
            let s = k as f64 / settings.samples as f64;
            let mut free = 0;
            for _ in 0..settings.free_trials {
                if let Some(q) = self.random_solution(s, rng)?
                    && self.valid(&q, s)?
                {
                    free += 1;
                    if free >= settings.m_free_min {
                        return Ok(Some(k));
                    }
                }
            }
        }
        Ok(None)
    }
}

impl Plugin for Stcmp {
    fn manifest() -> Manifest {
        Manifest::new("stcmp")
            .description(
                "Opportunistic STCMP: motion planning with soft task constraints (PLANNERS.md §2).",
            )
            .robots(1, 1)
            .settings::<StcmpSettings>()
    }

    fn create(context: &CreateContext) -> Result<Self, PluginError> {
        let settings: StcmpSettings = context.settings()?;
        let profile = &settings.tolerance_profile;
        let tolerance = if profile.is_empty() {
            ToleranceProfile::constant(settings.tolerance)
        } else {
            if !profile.len().is_multiple_of(4) {
                return Err(PluginError::new(format!(
                    "`tolerance_profile` holds s, Δx, Δy, Δz groups: {} numbers is not a multiple of 4",
                    profile.len()
                )));
            }
            let keys = profile
                .chunks(4)
                .map(|k| (k[0], Vector3::new(k[1], k[2], k[3])))
                .collect();
            ToleranceProfile::through(keys)
                .map_err(|e| PluginError::new(format!("`tolerance_profile`: {e}")))?
        };
        if settings.path.is_empty() {
            return Err(PluginError::new(
                "`path` must name the scene path to follow",
            ));
        }
        Ok(Stcmp {
            settings,
            tolerance,
            rng: SplitMix64::new(context.seed),
            plan: None,
        })
    }

    fn start(&mut self, host: &mut Host<'_, '_>) -> Result<Outcome, PluginError> {
        let started = std::time::Instant::now();
        let settings = self.settings.clone();
        let robot = host.robots()[0];
        let frame = host.find_frame(robot, &settings.link)?;
        let limits = host.joint_limits(robot)?;
        let n = limits.len();
        let mut q0 = vec![0.0; n];
        host.joint_positions(robot, &mut q0)?;
        let path = host.find_object(&settings.path)?;
        let pieces = settings.samples * 16;
        let points = (0..=pieces)
            .map(|i| {
                host.path_pose(path, i as f64 / pieces as f64)
                    .map(|p| p.translation.vector)
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut search = Search {
            host,
            robot,
            frame,
            limits,
            task: TaskPath::polyline(points),
            tolerance: self.tolerance.clone(),
            manipulability_min: settings.manipulability_min,
            resolution: settings.resolution,
            margin: settings.margin,
            jacobian: Matrix6xX::zeros(n),
        };
        let root = State { s: 0.0, q: q0 };
        if search.error(&root.q, 0.0)?.norm() > ON_TASK {
            return Ok(Outcome::new(
                PlanStatus::InvalidStart,
                format!(
                    "`{}` does not start on the task's first point",
                    settings.link
                ),
            ));
        }
        if !search.valid(&root.q, 0.0)? {
            return Ok(Outcome::new(
                PlanStatus::InvalidStart,
                "the start is in collision, out of its limits or singular",
            ));
        }
        let grown = match search.grow(&settings, &root, &mut self.rng)? {
            Ok(grown) => grown,
            Err(refused) => return Ok(refused),
        };
        let mut states = vec![root];
        for v in grown.tree.path_to(grown.goal).into_iter().skip(1) {
            states.extend(grown.info[v].subpath.iter().cloned());
        }
        let figures = search.figures(&states)?;
        let timed = timed(&states, &search.limits, settings.joint_speed);
        let t = timed.last().map_or(0.0, |(t, _)| *t);
        draw(&mut search, &settings, &states)?;
        let tree_size = grown.tree.vertices().len();
        let message = format!(
            "plan of {t:.2} s, {tree_size} vertices (+{} in soft trees), {} obstructions, {:.0} % on the hard task",
            grown.soft_size,
            grown.obstructions,
            100.0 * figures.hard
        );
        self.plan = Some(Plan {
            robot,
            samples: timed,
            tree_size,
            soft_tree_size: grown.soft_size,
            obstructions: grown.obstructions,
            iterations: grown.iterations,
            planning_s: started.elapsed().as_secs_f64(),
            hard_fraction: figures.hard,
            departures: figures.departures,
            max_ratio: figures.max_ratio,
            mean_ratio: figures.mean_ratio,
        });
        Ok(Outcome::new(PlanStatus::ExactSolution, message))
    }

    fn step(&mut self, host: &mut Host<'_, '_>) -> Result<(), PluginError> {
        let Some(plan) = &self.plan else {
            return Ok(());
        };
        let t = host.time() + host.dt();
        let q = position_at(&plan.samples, t, |(t, q)| (*t, q.as_slice()));
        host.set_joint_targets(plan.robot, &q)?;
        Ok(())
    }

    fn end(&mut self, _host: &mut Host<'_, '_>) -> Result<Report, PluginError> {
        match &self.plan {
            Some(plan) => report(&PlanReport {
                timing: PlanTiming {
                    planning_s: plan.planning_s,
                },
                tree_size: plan.tree_size,
                soft_tree_size: plan.soft_tree_size,
                obstructions: plan.obstructions,
                iterations: plan.iterations,
                hard_fraction: plan.hard_fraction,
                departures: plan.departures,
                max_error_ratio: plan.max_ratio,
                mean_error_ratio: plan.mean_ratio,
                path_duration_s: plan.samples.last().map_or(0.0, |s| s.0),
            }),
            None => Ok(Report::new()),
        }
    }
}

/// Wall-clock figures of a plan (the report's `timing`, which the host
/// keeps apart from the deterministic report).
#[derive(serde::Serialize)]
struct PlanTiming {
    planning_s: f64,
}

/// What an `stcmp` controller reports about its plan.
#[derive(serde::Serialize)]
struct PlanReport {
    timing: PlanTiming,
    tree_size: usize,
    soft_tree_size: usize,
    obstructions: usize,
    iterations: u64,
    /// The share of the path parameter planned on the hard task.
    hard_fraction: f64,
    /// Stretches of the plan off the hard task (into the tolerance).
    departures: usize,
    /// The largest and mean |e_i| / Δy_i over the plan.
    max_error_ratio: f64,
    mean_error_ratio: f64,
    path_duration_s: f64,
}

/// A search tree that reached the end of the task.
struct Grown {
    tree: Tree,
    /// Each vertex's path parameter, failures and the states leading to it.
    info: Vec<Info>,
    /// The vertex at the end of the task.
    goal: usize,
    /// Vertices of the soft planner's trees.
    soft_size: usize,
    obstructions: usize,
    iterations: u64,
}

/// Figures of a plan: the share of s on the hard task, |e|/Δy.
struct Figures {
    hard: f64,
    /// Stretches of the plan off the hard task.
    departures: usize,
    max_ratio: f64,
    mean_ratio: f64,
}

/// The states timed at `joint_speed` of the velocity limits: (t, q).
fn timed(states: &[State], limits: &[JointLimits], joint_speed: f64) -> Vec<(f64, Vec<f64>)> {
    let mut t = 0.0;
    let mut timed = vec![(0.0, states[0].q.clone())];
    for w in states.windows(2) {
        let dt = w[0]
            .q
            .iter()
            .zip(&w[1].q)
            .zip(limits)
            .map(|((a, b), l)| (b - a).abs() / (joint_speed * l.velocity))
            .fold(0.0, f64::max);
        t += dt.max(1e-6);
        timed.push((t, w[1].q.clone()));
    }
    timed
}

impl Search<'_, '_, '_> {
    /// Grows the tree from `root` with the hard planner, handing each
    /// obstruction to the soft planner (PLANNERS.md §2), until a vertex
    /// reaches the task's end; else the outcome that ended the search (a
    /// termination condition: timeout; an obstruction with no end:
    /// infeasible).
    fn grow(
        &mut self,
        settings: &StcmpSettings,
        root: &State,
        rng: &mut SplitMix64,
    ) -> Result<Result<Grown, Outcome>, PluginError> {
        let n = self.limits.len();
        let mut tree = Tree::new(root.q.clone(), 0.0, 0);
        let mut info = vec![Info {
            s: 0.0,
            fails: 0,
            subpath: Vec::new(),
        }];
        let limit = (settings.max_iterations > 0).then_some(settings.max_iterations);
        let mut stop = Termination::new(None, limit);
        let (mut h, mut m_fron, mut obstructions, mut soft_size) = (0, 0, 0, 0);
        let mut goal = None;
        let n_samples = settings.samples;
        let sample_s = |k: usize| k as f64 / n_samples as f64;
        while goal.is_none() && !stop.next(self.host.caller()) {
            let on_frontier: Vec<usize> = (0..tree.vertices().len())
                .filter(|&i| tree.vertices()[i].sample == h)
                .collect();
            // (Or a long stagnation, our addition: new vertices keep
            // arriving on L_h with no failures yet, which would put the
            // obstruction off for ever.)
            let exhausted = on_frontier
                .iter()
                .all(|&i| info[i].fails >= settings.m_fail_max);
            let obstructed = settings.mode == Mode::Soft
                || (settings.mode == Mode::Opportunistic
                    && m_fron >= settings.m_fron_max
                    && (exhausted || m_fron >= STAGNATION * settings.m_fron_max));
            if obstructed {
                // The soft planner, from a random vertex on L_h to S_k (to
                // the task's end when it plans alone).
                obstructions += 1;
                m_fron = 0;
                let k = if settings.mode == Mode::Soft {
                    Some(n_samples)
                } else {
                    self.obstruction_end(settings, h, rng)?
                };
                let Some(k) = k else {
                    return Ok(Err(Outcome::new(
                        PlanStatus::Infeasible,
                        format!(
                            "no sample past {h} has {} collision-free IK solutions",
                            settings.m_free_min
                        ),
                    )));
                };
                let from = on_frontier[rng.index(on_frontier.len())];
                let root = State {
                    s: info[from].s,
                    q: tree.vertices()[from].q.clone(),
                };
                let mut halt = |s: &mut Search<'_, '_, '_>| s.host.should_stop();
                if let Some(states) =
                    self.soft_phase(settings, &root, sample_s(k), rng, &mut soft_size, &mut halt)?
                {
                    let end = states.last().cloned().expect("at least one state");
                    let id = tree.add(end.q.clone(), 0.0, k, from);
                    info.push(Info {
                        s: end.s,
                        fails: 0,
                        subpath: states,
                    });
                    h = k;
                    if k == n_samples {
                        goal = Some(id);
                    }
                } else {
                    // Try again from elsewhere on L_h.
                    for &i in &on_frontier {
                        info[i].fails = 0;
                    }
                }
                continue;
            }
            // The hard planner: a random IK solution of a random sample,
            // the nearest vertex (or one on L_h), one motion to the next
            // sample.
            let j = 1 + rng.index(n_samples);
            let Some(q_rand) = self.random_solution(sample_s(j), rng)? else {
                continue;
            };
            let near = if rng.unit() < settings.frontier_bias {
                on_frontier[rng.index(on_frontier.len())]
            } else {
                tree.nearest(&q_rand, 0.0, 0.0, false).unwrap_or(0)
            };
            let k = tree.vertices()[near].sample;
            if k >= n_samples {
                continue;
            }
            let from = State {
                s: info[near].s,
                q: tree.vertices()[near].q.clone(),
            };
            let residual = DVector::from_fn(n, |_, _| rng.normal() * settings.residual);
            m_fron += 1;
            match self.hard_motion(settings, &from, sample_s(k + 1), &residual)? {
                Some(states) => {
                    let end = states.last().cloned().expect("at least one substep");
                    let id = tree.add(end.q.clone(), 0.0, k + 1, near);
                    info.push(Info {
                        s: end.s,
                        fails: 0,
                        subpath: states,
                    });
                    if k + 1 > h {
                        h = k + 1;
                        m_fron = 0;
                    }
                    if k + 1 == n_samples {
                        goal = Some(id);
                    }
                }
                None => info[near].fails += 1,
            }
        }
        let Some(goal) = goal else {
            return Ok(Err(Outcome::new(
                PlanStatus::Timeout,
                format!(
                    "no plan after {} iterations, stopped by {} ({} vertices, up to sample {h} of {n_samples}, {obstructions} obstructions)",
                    stop.iterations(),
                    stop.stopped_by().as_str(),
                    tree.vertices().len()
                ),
            )));
        };
        Ok(Ok(Grown {
            tree,
            info,
            goal,
            soft_size,
            obstructions,
            iterations: stop.iterations(),
        }))
    }

    /// The plan's share of the path parameter on the hard task and its
    /// largest and mean |e_i| / Δy_i.
    fn figures(&mut self, states: &[State]) -> Result<Figures, PluginError> {
        let (mut hard, mut ratio_sum, mut max_ratio) = (0.0, 0.0, 0.0_f64);
        let mut errors = Vec::with_capacity(states.len());
        for st in states {
            errors.push(self.error(&st.q, st.s)?);
        }
        for (w, e) in states.windows(2).zip(errors.windows(2)) {
            if e[0].norm() <= ON_TASK && e[1].norm() <= ON_TASK {
                hard += (w[1].s - w[0].s).abs();
            }
        }
        // Departures: each stretch of states off the hard task.
        let departures = errors
            .windows(2)
            .filter(|e| e[0].norm() <= ON_TASK && e[1].norm() > ON_TASK)
            .count();
        for (e, st) in errors.iter().zip(states) {
            let r = self.tolerance.at(st.s).ratio(e);
            ratio_sum += r;
            max_ratio = max_ratio.max(r);
        }
        Ok(Figures {
            hard,
            departures,
            max_ratio,
            mean_ratio: ratio_sum / errors.len() as f64,
        })
    }
}

/// √det(J Jᵀ) over the rows of J that are not zero (a planar arm cannot
/// move its link out of its plane at all; that is not a singularity).
fn manipulability(j: &DMatrix<f64>) -> f64 {
    let rows: Vec<usize> = (0..j.nrows()).filter(|&r| j.row(r).norm() > 1e-9).collect();
    let moving = j.select_rows(rows.iter());
    (&moving * moving.transpose()).determinant().max(0.0).sqrt()
}

/// The replay overlays: the task path (blue), the tolerance box around
/// each sample (grey) and the planned link path (pink).
fn draw(
    search: &mut Search<'_, '_, '_>,
    settings: &StcmpSettings,
    states: &[State],
) -> Result<(), PluginError> {
    let n = settings.samples;
    let path: Vec<Vector3<f64>> = (0..=4 * n)
        .map(|i| search.task.position(i as f64 / (4 * n) as f64))
        .collect();
    let lines: Vec<_> = path.windows(2).map(|w| (w[0], w[1])).collect();
    search.host.draw_lines("task", &lines, [0.3, 0.8, 1.0])?;
    let mut tube = Vec::new();
    for k in 0..=n {
        let s = k as f64 / n as f64;
        let c = search.task.position(s);
        let d = search.tolerance.at(s).per_component;
        let corner = |x: f64, y: f64, z: f64| c + Vector3::new(x * d.x, y * d.y, z * d.z);
        for (a, b) in [
            ((-1., -1., -1.), (1., -1., -1.)),
            ((-1., 1., -1.), (1., 1., -1.)),
            ((-1., -1., 1.), (1., -1., 1.)),
            ((-1., 1., 1.), (1., 1., 1.)),
            ((-1., -1., -1.), (-1., 1., -1.)),
            ((1., -1., -1.), (1., 1., -1.)),
            ((-1., -1., 1.), (-1., 1., 1.)),
            ((1., -1., 1.), (1., 1., 1.)),
            ((-1., -1., -1.), (-1., -1., 1.)),
            ((1., -1., -1.), (1., -1., 1.)),
            ((-1., 1., -1.), (-1., 1., 1.)),
            ((1., 1., -1.), (1., 1., 1.)),
        ] {
            tube.push((corner(a.0, a.1, a.2), corner(b.0, b.1, b.2)));
        }
    }
    search
        .host
        .draw_lines("tolerance", &tube, [0.6, 0.6, 0.6])?;
    let mut at = Vec::with_capacity(states.len());
    for st in states {
        at.push(search.task.position(st.s) - search.error(&st.q, st.s)?);
    }
    let planned: Vec<_> = at.windows(2).map(|w| (w[0], w[1])).collect();
    search.host.draw_lines("plan", &planned, [0.9, 0.5, 0.9])?;
    Ok(())
}

export_plugin!(Stcmp);
