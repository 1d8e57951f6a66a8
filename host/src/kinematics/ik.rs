//! Inverse kinematics for any chain of a tree: damped least squares on a
//! stack of prioritised tasks (each lower task works in the null space of
//! those above it), joint limits, a joint-centring secondary objective in
//! the remaining null space, a convergence status, and seeded random
//! restarts for "a random IK solution of y". A floating base moves too:
//! its six velocity variables join the joints' (so a humanoid can keep its
//! feet planted while its centre of mass shifts).

use nalgebra::{DMatrix, DVector, Isometry3, Matrix6xX, UnitQuaternion, Vector3};

use super::{SizeMismatch, Workspace, check};
use crate::rng::SplitMix64;
use crate::scene::RobotModel;

/// What a task asks of a point fixed to a body.
#[derive(Debug, Clone, PartialEq)]
pub enum IkGoal {
    /// Reach this world position.
    Position(Vector3<f64>),
    /// Take this world orientation.
    Orientation(UnitQuaternion<f64>),
    /// Both: reach the position with this orientation.
    Pose(Isometry3<f64>),
    /// Bring the robot's centre of mass to this world position (the task's
    /// body and point are not used): balance for a humanoid.
    CenterOfMass(Vector3<f64>),
}

impl IkGoal {
    /// Refuses a goal that is not finite (a NaN target has no answer).
    pub fn check(&self) -> Result<(), String> {
        let finite = match self {
            IkGoal::Position(p) | IkGoal::CenterOfMass(p) => p.iter().all(|x| x.is_finite()),
            IkGoal::Orientation(r) => r.coords.iter().all(|x| x.is_finite()),
            IkGoal::Pose(pose) => pose
                .translation
                .vector
                .iter()
                .chain(pose.rotation.coords.iter())
                .all(|x| x.is_finite()),
        };
        if finite {
            Ok(())
        } else {
            Err(format!("the IK target must be finite, not {self:?}"))
        }
    }
}

/// The most random restarts one IK request may ask for.
pub const MAX_RESTARTS: usize = 1000;

/// A rotation from a quaternion `[x, y, z, w]`, refused unless it is finite
/// and of unit length within 1e-3 (a zero or huge quaternion is a mistake,
/// not the identity); normalised exactly.
pub fn unit_quaternion([x, y, z, w]: [f64; 4]) -> Result<UnitQuaternion<f64>, String> {
    let norm = (x * x + y * y + z * z + w * w).sqrt();
    if norm.is_finite() && (norm - 1.0).abs() <= 1e-3 {
        Ok(UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            w, x, y, z,
        )))
    } else {
        Err(format!(
            "the quaternion [{x}, {y}, {z}, {w}] must be finite and of unit length (it has length {norm})"
        ))
    }
}

/// One task: a point on a body and its goal.
#[derive(Debug, Clone, PartialEq)]
pub struct IkTask {
    /// The body (link) index.
    pub body: usize,
    /// The controlled point, in the body's frame.
    pub point: Vector3<f64>,
    /// Its goal.
    pub goal: IkGoal,
}

/// Solver settings.
#[derive(Debug, Clone, PartialEq)]
pub struct IkOptions {
    /// Damping λ of the damped least-squares pseudoinverse (0: plain
    /// pseudoinverse).
    pub damping: f64,
    /// Iterations per attempt.
    pub max_iterations: usize,
    /// Position tolerance, m.
    pub tolerance: f64,
    /// Orientation tolerance, rad.
    pub angle_tolerance: f64,
    /// Largest joint change per iteration, rad or m.
    pub max_step: f64,
    /// Gain of the joint-centring objective in the null space (0: off).
    pub centring: f64,
    /// Extra attempts from random configurations when one fails.
    pub restarts: usize,
    /// Seed of those random configurations.
    pub seed: u64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            damping: 1e-3,
            max_iterations: 200,
            tolerance: 1e-6,
            angle_tolerance: 1e-6,
            max_step: 0.3,
            centring: 0.0,
            restarts: 0,
            seed: 0,
        }
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IkStatus {
    /// Every task is met within tolerance.
    Converged,
    /// No more progress, with joints at their limits in the way.
    LimitBound,
    /// No more progress (a singularity, or an unreachable goal).
    Stalled,
    /// The iteration budget ran out while still progressing.
    MaxIterations,
}

impl IkStatus {
    /// The status as a snake_case word.
    pub fn as_str(self) -> &'static str {
        match self {
            IkStatus::Converged => "converged",
            IkStatus::LimitBound => "limit_bound",
            IkStatus::Stalled => "stalled",
            IkStatus::MaxIterations => "max_iterations",
        }
    }
}

/// The result of a solve.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// The joint positions reached (inside the limits).
    pub q: Vec<f64>,
    /// The base pose reached (the given one unless the base floats).
    pub base: Isometry3<f64>,
    /// How it ended.
    pub status: IkStatus,
    /// Iterations used, all attempts together.
    pub iterations: usize,
    /// The largest remaining task error (m or rad).
    pub error: f64,
}

/// Rows of one task's error and Jacobian at the current configuration.
fn task_rows(
    ws: &Workspace,
    model: &RobotModel,
    task: &IkTask,
    jacobian: &mut Matrix6xX<f64>,
) -> (DVector<f64>, DMatrix<f64>, f64, f64) {
    if let IkGoal::CenterOfMass(target) = &task.goal {
        let mut com_jacobian = nalgebra::Matrix3xX::zeros(model.nv());
        // The Jacobian's size is the model's: this cannot fail.
        let _ = ws.com_jacobian(model, &mut com_jacobian);
        let e = target - ws.center_of_mass(model).1;
        let rows = DMatrix::from_fn(3, model.nv(), |r, c| com_jacobian[(r, c)]);
        return (
            DVector::from_column_slice(e.as_slice()),
            rows,
            e.norm(),
            0.0,
        );
    }
    let frame = ws.pose(task.body);
    let point = frame * nalgebra::Point3::from(task.point);
    // A body index from the caller was checked before the first call.
    let _ = ws.point_jacobian(model, task.body, &point.coords, jacobian);
    let position_error = |target: &Vector3<f64>| target - point.coords;
    let angle_error =
        |target: &UnitQuaternion<f64>| (target * frame.rotation.inverse()).scaled_axis();
    let rows = |start: usize, count: usize| {
        DMatrix::from_fn(count, model.nv(), |r, c| jacobian[(start + r, c)])
    };
    match &task.goal {
        IkGoal::Position(target) => {
            let e = position_error(target);
            (
                DVector::from_column_slice(e.as_slice()),
                rows(0, 3),
                e.norm(),
                0.0,
            )
        }
        IkGoal::Orientation(target) => {
            let e = angle_error(target);
            (
                DVector::from_column_slice(e.as_slice()),
                rows(3, 3),
                0.0,
                e.norm(),
            )
        }
        IkGoal::Pose(target) => {
            let (ep, ea) = (
                position_error(&target.translation.vector),
                angle_error(&target.rotation),
            );
            let e = DVector::from_iterator(6, ep.iter().chain(ea.iter()).copied());
            (e, rows(0, 6), ep.norm(), ea.norm())
        }
        IkGoal::CenterOfMass(_) => unreachable!("answered above"),
    }
}

/// The damped least-squares pseudoinverse Jᵀ (J Jᵀ + λ² I)⁻¹.
fn damped_pinv(j: &DMatrix<f64>, damping: f64) -> DMatrix<f64> {
    let rows = j.nrows();
    let jjt = j * j.transpose() + DMatrix::identity(rows, rows) * (damping * damping);
    match jjt.clone().cholesky() {
        Some(c) => j.transpose() * c.inverse(),
        None => {
            j.transpose()
                * jjt
                    .pseudo_inverse(1e-12)
                    .unwrap_or_else(|_| DMatrix::zeros(rows, rows))
        }
    }
}

impl Workspace {
    /// Solves `tasks` (highest priority first) from `q0`, with the robot's
    /// base at `base`. Leaves the workspace at the solution's configuration.
    pub fn inverse_kinematics(
        &mut self,
        model: &RobotModel,
        base: &Isometry3<f64>,
        tasks: &[IkTask],
        q0: &[f64],
        options: &IkOptions,
    ) -> Result<IkSolution, SizeMismatch> {
        let n = model.dof();
        check("q0", q0.len(), n)?;
        if let Some(task) = tasks.iter().find(|t| t.body >= model.bodies.len()) {
            return Err(SizeMismatch {
                what: "task body index",
                given: task.body,
                needed: model.bodies.len(),
            });
        }
        // The floating base's six variables (if any) are free.
        let free = (f64::NEG_INFINITY, f64::INFINITY);
        let limits: Vec<(f64, f64)> = std::iter::repeat_n(free, model.base_dof())
            .chain(
                model
                    .joints
                    .iter()
                    .map(|j| (j.limits.lower, j.limits.upper)),
            )
            .collect();
        let mut rng = SplitMix64::new(options.seed);
        let mut random_q = || -> Vec<f64> {
            let pi = std::f64::consts::PI;
            limits[model.base_dof()..]
                .iter()
                .map(|&(lo, hi)| rng.range(lo.max(-pi), hi.min(pi)))
                .collect()
        };
        let mut best: Option<IkSolution> = None;
        let mut used = 0;
        for attempt in 0..=options.restarts {
            let start = if attempt == 0 {
                q0.to_vec()
            } else {
                random_q()
            };
            let mut solution = self.descend(model, *base, tasks, start, &limits, options)?;
            // When the whole stack cannot be met, meet as many of the highest
            // tasks as can be: polish with the lowest tasks dropped.
            for keep in (1..tasks.len()).rev() {
                if solution.status == IkStatus::Converged {
                    break;
                }
                let polished = self.descend(
                    model,
                    solution.base,
                    &tasks[..keep],
                    solution.q.clone(),
                    &limits,
                    options,
                )?;
                used += polished.iterations;
                if polished.status == IkStatus::Converged {
                    solution.q = polished.q;
                    solution.base = polished.base;
                    solution.error = self.task_error(model, &solution.base, tasks, &solution.q)?;
                    break;
                }
            }
            used += solution.iterations;
            solution.iterations = used;
            let done = solution.status == IkStatus::Converged;
            if best.as_ref().is_none_or(|b| solution.error < b.error) || done {
                best = Some(solution);
            }
            if done {
                break;
            }
        }
        let mut best = best.expect("at least one attempt runs");
        best.iterations = used;
        self.forward(model, &best.base, &best.q)?;
        Ok(best)
    }

    /// The largest task error (m or rad) at `q`.
    fn task_error(
        &mut self,
        model: &RobotModel,
        base: &Isometry3<f64>,
        tasks: &[IkTask],
        q: &[f64],
    ) -> Result<f64, SizeMismatch> {
        self.forward(model, base, q)?;
        let mut jacobian = Matrix6xX::zeros(model.nv());
        Ok(tasks
            .iter()
            .map(|t| {
                let (_, _, position, angle) = task_rows(self, model, t, &mut jacobian);
                position.max(angle)
            })
            .fold(0.0, f64::max))
    }

    /// One damped least-squares descent from `q` and `base`, over the
    /// velocity variables (`limits` has one interval per variable).
    fn descend(
        &mut self,
        model: &RobotModel,
        mut base: Isometry3<f64>,
        tasks: &[IkTask],
        mut q: Vec<f64>,
        limits: &[(f64, f64)],
        options: &IkOptions,
    ) -> Result<IkSolution, SizeMismatch> {
        let n = model.nv();
        let offset = model.base_dof();
        for (value, &(lo, hi)) in q.iter_mut().zip(&limits[offset..]) {
            *value = value.clamp(lo, hi);
        }
        let mut jacobian = Matrix6xX::zeros(n);
        let mut status = IkStatus::MaxIterations;
        let mut error = f64::INFINITY;
        let mut iterations = 0;
        while iterations < options.max_iterations {
            self.forward(model, &base, &q)?;
            // Stacked tasks: each correction acts in the null space of those above.
            let mut dq = DVector::zeros(n);
            let mut null = DMatrix::identity(n, n);
            let mut met = true;
            error = 0.0;
            for task in tasks {
                let (e, j, position, angle) = task_rows(self, model, task, &mut jacobian);
                met &= position <= options.tolerance && angle <= options.angle_tolerance;
                error = error.max(position).max(angle);
                let jn = &j * &null;
                let pinv = damped_pinv(&jn, options.damping);
                // Each task's increment is limited on its own, so that a
                // lower task pulling hard cannot shrink a higher one's step.
                let mut increment = &pinv * (e - &j * &dq);
                let largest = increment.amax();
                if largest > options.max_step {
                    increment *= options.max_step / largest;
                }
                dq += increment;
                // The projector uses the exact pseudoinverse: a damped one
                // would leak lower tasks into higher ones.
                let exact = jn
                    .clone()
                    .pseudo_inverse(1e-9)
                    .unwrap_or_else(|_| DMatrix::zeros(n, jn.nrows()));
                null -= exact * jn;
            }
            if met {
                status = IkStatus::Converged;
                break;
            }
            if options.centring > 0.0 {
                let centre = DVector::from_iterator(
                    n,
                    std::iter::repeat_n(0.0, offset).chain(q.iter().zip(&limits[offset..]).map(
                        |(value, &(lo, hi))| {
                            if lo.is_finite() && hi.is_finite() {
                                (lo + hi) / 2.0 - value
                            } else {
                                0.0
                            }
                        },
                    )),
                );
                dq += &null * centre * options.centring;
            }
            let mut moved = 0.0_f64;
            let mut blocked = false;
            if offset == 6 {
                // The base moves by the twist: its origin by the linear part,
                // its orientation turned (in world axes) by the angular part.
                let (linear, angular) = (dq.fixed_rows::<3>(0), dq.fixed_rows::<3>(3));
                base.translation.vector += linear;
                base.rotation =
                    UnitQuaternion::from_scaled_axis(angular.into_owned()) * base.rotation;
                moved = dq.rows(0, 6).amax();
            }
            for (k, value) in q.iter_mut().enumerate() {
                let (lo, hi) = limits[offset + k];
                let next = (*value + dq[offset + k]).clamp(lo, hi);
                blocked |= next != *value + dq[offset + k];
                moved = moved.max((next - *value).abs());
                *value = next;
            }
            iterations += 1;
            if moved < 1e-12 {
                status = if blocked {
                    IkStatus::LimitBound
                } else {
                    IkStatus::Stalled
                };
                break;
            }
        }
        if status == IkStatus::MaxIterations {
            error = self.task_error(model, &base, tasks, &q)?;
        }
        Ok(IkSolution {
            q,
            base,
            status,
            iterations,
            error,
        })
    }
}
