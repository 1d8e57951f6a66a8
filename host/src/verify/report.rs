//! What the checks found, as the run report carries it: every robot's,
//! task's, balance check's and torque check's figures, and the first
//! failure.

use std::fmt;

use serde::Serialize;

use super::Verifier;
use crate::scene::Scene;

/// The first thing that went wrong in a run, in time order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Failure {
    /// When, s.
    pub time: f64,
    /// The robot (or task label) it concerns.
    pub robot: String,
    /// What it was.
    #[serde(flatten)]
    pub kind: FailureKind,
}

/// The kinds of failure the checks find.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FailureKind {
    /// A link touched something it may not touch.
    Collision {
        /// The robot's link.
        link: String,
        /// An obstacle, `robot/link` of another robot, or its own link.
        other: String,
        /// Penetration depth, m (absent where the pair has no contact query).
        depth_m: Option<f64>,
    },
    /// A joint outside its position limits.
    JointLimit {
        /// The joint.
        joint: String,
        /// Its position.
        value: f64,
        /// Its limits.
        lower: f64,
        /// See `lower`.
        upper: f64,
    },
    /// A joint faster than its velocity limit.
    VelocityLimit {
        /// The joint.
        joint: String,
        /// Its velocity.
        value: f64,
        /// Its limit (absolute).
        limit: f64,
    },
    /// A `[[task_check]]` failed: off its curve, or not done.
    Task {
        /// Largest distance from the curve, m.
        max_error_m: f64,
        /// The tolerance, m.
        tolerance_m: f64,
        /// How much was done (1 = all).
        progress: f64,
    },
    /// A `[[torque_check]]` failed: a joint at or over its effort limit.
    Torque {
        /// The joint.
        joint: String,
        /// Its torque, N·m (or N).
        torque_nm: f64,
        /// Its effort limit.
        limit_nm: f64,
        /// Whether it is a motor's torque (physics: the motor saturated)
        /// rather than the inverse dynamics of the executed motion.
        motors: bool,
    },
    /// A `[[balance_check]]` failed.
    Balance {
        /// Steps with the ZMP outside the support polygon.
        outside: u64,
        /// Steps with no sole on the ground.
        airborne: u64,
        /// Steps with a sole on the ground sliding.
        slides: u64,
        /// Steps with a sole down but not wholly on one surface.
        off_surface: u64,
    },
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (t, robot) = (self.time, &self.robot);
        match &self.kind {
            FailureKind::Collision {
                link,
                other,
                depth_m,
            } => {
                write!(f, "t = {t:.3} s: `{robot}/{link}` touches `{other}`")?;
                match depth_m {
                    // Surfaces that meet without overlapping (to f32).
                    Some(depth) if *depth < 1e-6 => write!(f, " (surfaces touching)")?,
                    Some(depth) => write!(f, " ({:.3} mm deep)", depth * 1e3)?,
                    None => {}
                }
                Ok(())
            }
            FailureKind::JointLimit {
                joint,
                value,
                lower,
                upper,
            } => write!(
                f,
                "t = {t:.3} s: `{robot}` joint `{joint}` at {value:.6} is outside [{lower}, {upper}]"
            ),
            FailureKind::VelocityLimit {
                joint,
                value,
                limit,
            } => write!(
                f,
                "t = {t:.3} s: `{robot}` joint `{joint}` moves at {value:.4}, over its limit {limit}"
            ),
            FailureKind::Task {
                max_error_m,
                tolerance_m,
                progress,
            } => write!(
                f,
                "t = {t:.3} s: task `{robot}` {max_error_m:.2e} m off (tolerance {tolerance_m:.0e}), {:.1} % done",
                100.0 * progress
            ),
            FailureKind::Torque {
                joint,
                torque_nm,
                limit_nm,
                motors,
            } => {
                if *motors {
                    write!(
                        f,
                        "t = {t:.3} s: `{robot}` joint `{joint}`'s motor saturates at {torque_nm:.2} (limit {limit_nm})"
                    )
                } else {
                    write!(
                        f,
                        "t = {t:.3} s: `{robot}` joint `{joint}` needs {torque_nm:.2}, over its effort limit {limit_nm}"
                    )
                }
            }
            FailureKind::Balance {
                outside,
                airborne,
                slides,
                off_surface,
            } => write!(
                f,
                "t = {t:.3} s: `{robot}` loses balance: ZMP outside the support polygon at {outside} steps, \
                 {airborne} steps airborne, {slides} steps with a sliding sole, \
                 {off_surface} steps with a sole not wholly on one surface"
            ),
        }
    }
}

/// One robot's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotChecks {
    /// The robot.
    pub name: String,
    /// Instants checked.
    pub instants: u64,
    /// Instants in collision.
    pub collisions: u64,
    /// Instants touching only what it may touch (`may_touch`).
    pub contacts: u64,
    /// The first such contact: (time, link, other).
    pub first_contact: Option<(f64, String, String)>,
    /// Steps with a joint outside its position or velocity limits.
    pub limit_violations: u64,
    /// The smallest distance to an obstacle or another robot, m (absent
    /// with nothing to measure to).
    pub min_distance_m: Option<f64>,
    /// Where that was: (time, its link, the other thing).
    pub nearest: Option<(f64, String, String)>,
}

/// One `[[task_check]]`'s figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskChecks {
    /// "robot/link", or "a+b/link" for a centroid.
    pub label: String,
    /// Whether it passed.
    pub passed: bool,
    /// Largest distance from the curve, m.
    pub max_error_m: f64,
    /// The tolerance, m.
    pub tolerance_m: f64,
    /// With a per-axis tolerance (`tolerance_box`, `tolerance_profile`):
    /// the largest offset over its axis's tolerance (1 = at it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_axis_ratio: Option<f64>,
    /// How much was done (1 = all).
    pub progress: f64,
}

/// One `[[balance_check]]`'s figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BalanceChecks {
    /// The robot.
    pub label: String,
    /// Whether it passed.
    pub passed: bool,
    /// Steps whose ZMP was checked.
    pub steps: u64,
    /// Steps with the ZMP outside the support polygon.
    pub outside: u64,
    /// The ZMP's least distance inside the polygon, m (negative: outside).
    pub min_margin_m: Option<f64>,
    /// When that was, s.
    pub worst_at: f64,
    /// Steps with no sole on the ground.
    pub airborne: u64,
    /// The largest slide of a sole on the ground between two steps, m.
    pub max_slide_m: f64,
    /// Steps with a sole down but not wholly on one surface (the ground
    /// or a box's top face).
    pub off_surface: u64,
}

/// One `[[torque_check]]`'s figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TorqueChecks {
    /// The robot.
    pub label: String,
    /// Whether it passed.
    pub passed: bool,
    /// `"motors"` (physics) or `"inverse_dynamics"` (of the executed motion).
    pub source: &'static str,
    /// Steps checked.
    pub steps: u64,
    /// Steps with a joint at or over its limit.
    pub over: u64,
    /// The largest |τ| / limit.
    pub max_ratio: f64,
    /// Where that was: (time, joint, torque).
    pub worst: Option<(f64, String, f64)>,
}

/// The verification of a run, as its report carries it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VerificationReport {
    /// Whether everything passed.
    pub passed: bool,
    /// Instants checked between two steps (besides the steps themselves).
    pub checks_between_steps: usize,
    /// Failing instants and checks in all: collisions, steps outside the
    /// limits, failed task and balance checks.
    pub failures: u64,
    /// The first failure in time.
    pub first_failure: Option<Failure>,
    /// By robot, in scene order.
    pub robots: Vec<RobotChecks>,
    /// By `[[task_check]]`, in scene order.
    pub tasks: Vec<TaskChecks>,
    /// By `[[balance_check]]`, in scene order.
    pub balance: Vec<BalanceChecks>,
    /// By `[[torque_check]]`, in scene order.
    pub torques: Vec<TorqueChecks>,
}

impl VerificationReport {
    /// The report of what `verifier` found in `scene`'s run.
    pub fn new(verifier: &Verifier, scene: &Scene) -> Self {
        let finite = |x: f64| x.is_finite().then_some(x);
        let failures = verifier
            .verdicts
            .iter()
            .map(|v| v.collisions + v.limit_violations)
            .sum::<u64>()
            + verifier.tasks.iter().filter(|t| !t.passed()).count() as u64
            + verifier.balance.iter().filter(|b| !b.passed()).count() as u64
            + verifier.torques.iter().filter(|v| !v.passed()).count() as u64;
        VerificationReport {
            passed: failures == 0,
            checks_between_steps: verifier.between,
            failures,
            first_failure: verifier.first_failure(None),
            robots: verifier
                .verdicts
                .iter()
                .zip(&scene.robots)
                .map(|(v, r)| RobotChecks {
                    name: r.name.clone(),
                    instants: v.instants,
                    collisions: v.collisions,
                    contacts: v.contacts,
                    first_contact: v.first_contact.clone(),
                    limit_violations: v.limit_violations,
                    min_distance_m: finite(v.min_distance),
                    nearest: v.nearest.clone(),
                })
                .collect(),
            tasks: verifier
                .tasks
                .iter()
                .map(|t| TaskChecks {
                    label: t.label.clone(),
                    passed: t.passed(),
                    max_error_m: t.max_error,
                    tolerance_m: t.tolerance,
                    max_axis_ratio: t.max_axis_ratio,
                    progress: t.progress,
                })
                .collect(),
            balance: verifier
                .balance
                .iter()
                .map(|b| BalanceChecks {
                    label: b.label.clone(),
                    passed: b.passed(),
                    steps: b.steps,
                    outside: b.outside,
                    min_margin_m: finite(b.min_margin),
                    worst_at: b.worst_at,
                    airborne: b.airborne,
                    max_slide_m: b.max_slide,
                    off_surface: b.off_surface,
                })
                .collect(),
            torques: verifier
                .torques
                .iter()
                .map(|v| TorqueChecks {
                    label: v.label.clone(),
                    passed: v.passed(),
                    source: if v.motors {
                        "motors"
                    } else {
                        "inverse_dynamics"
                    },
                    steps: v.steps,
                    over: v.over,
                    max_ratio: v.max_ratio,
                    worst: v.worst.clone(),
                })
                .collect(),
        }
    }
}
