//! The run report: what happened to every controller and robot, as JSON.
//!
//! Everything in it is deterministic (same scene and seed, same bytes)
//! except the optional `timing` section, which holds wall-clock figures and
//! is only filled when asked for (`gantry run --timing`).

use serde::Serialize;

use crate::plugins::Instance;
use crate::verify::VerificationReport;
use crate::world::World;

/// How the run ended, which also decides the exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RunOutcome {
    /// Every controller ran to the end.
    Success,
    /// A controller failed (error or panic) and was disabled.
    PluginFailed,
    /// A planner returned no solution, so its robots held still.
    NoSolution,
    /// The checks of the executed motion failed: a collision, a limit, a
    /// task or balance check.
    VerificationFailed,
    /// The user stopped the run.
    Interrupted,
}

impl RunOutcome {
    /// The process exit code for this outcome (see [`crate::cli`]): 0 on
    /// success, 1 a plugin failed or found no plan, 3 verification failed,
    /// 130 interrupted.
    pub fn exit_code(self) -> i32 {
        match self {
            RunOutcome::Success => 0,
            RunOutcome::PluginFailed | RunOutcome::NoSolution => 1,
            RunOutcome::VerificationFailed => 3,
            RunOutcome::Interrupted => 130,
        }
    }
}

/// Where and why a controller was disabled.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailureReport {
    /// The lifecycle message it failed in.
    pub phase: &'static str,
    /// The step index, for failures in `step`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<u64>,
    /// The plugin's error or panic message.
    pub message: String,
}

/// One controller (plugin instance).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerReport {
    /// Instance name.
    pub name: String,
    /// Plugin name.
    pub plugin: String,
    /// Plugin version.
    pub plugin_version: String,
    /// Its robots' names.
    pub robots: Vec<String>,
    /// Step priority.
    pub priority: i32,
    /// The seed it received.
    pub seed: u64,
    /// The offline phase's status (absent if it never got there).
    pub status: Option<&'static str>,
    /// The offline phase's message.
    pub message: String,
    /// Whether the offline phase gave it a plan (or it never got there):
    /// the status is one the online phase runs with.
    #[serde(skip)]
    pub planned: bool,
    /// Set when the controller was disabled.
    pub failure: Option<FailureReport>,
    /// How many joint-target writes the host refused.
    pub rejected_targets: u64,
    /// The first refused write's explanation.
    pub first_rejection: Option<String>,
    /// The plugin's own report.
    pub report: serde_json::Value,
}

/// One robot's final state.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotReport {
    /// Robot name.
    pub name: String,
    /// Actuated joint names.
    pub joints: Vec<String>,
    /// Joint positions at the end of the run.
    pub final_positions: Vec<f64>,
}

/// Wall-clock figures of one controller.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerTiming {
    /// Instance name.
    pub name: String,
    /// Offline planning time, s.
    pub start_s: f64,
    /// Mean step time, µs.
    pub step_mean_us: f64,
    /// Longest step, µs.
    pub step_max_us: f64,
    /// Steps over the step budget.
    pub step_overruns: u64,
    /// Step budget, µs.
    pub step_budget_us: f64,
    /// The plugin's own wall-clock figures (the `timing` object of its
    /// report).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plugin: Option<serde_json::Value>,
}

/// Wall-clock figures of the run (not deterministic).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimingReport {
    /// Per controller.
    pub controllers: Vec<ControllerTiming>,
    /// Whole run (load to report), s.
    pub wall_s: f64,
}

/// The report of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    /// The Gantry version that produced it.
    pub gantry_version: &'static str,
    /// The scene file, as given.
    pub scene: String,
    /// The scene seed used.
    pub seed: u64,
    /// Step length, s.
    pub dt: f64,
    /// Simulated time reached, s.
    pub simulated_time: f64,
    /// Steps taken.
    pub steps: u64,
    /// How the run ended.
    pub outcome: RunOutcome,
    /// Every controller, in step order.
    pub controllers: Vec<ControllerReport>,
    /// Every robot, in scene order.
    pub robots: Vec<RobotReport>,
    /// The checks of the executed motion (absent with `--no-verify`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub verification: Option<VerificationReport>,
    /// Wall-clock figures, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timing: Option<TimingReport>,
}

impl RunReport {
    /// Builds the report from the final world and instances.
    pub fn new(world: &World, instances: &[Instance], outcome: RunOutcome) -> Self {
        let scene = &world.scene;
        let robot_name =
            |id: &gantry_plugin_api::abi::RobotId| scene.robots[id.0 as usize].name.clone();
        RunReport {
            gantry_version: env!("CARGO_PKG_VERSION"),
            scene: scene.file.display().to_string(),
            seed: scene.settings.seed,
            dt: scene.settings.dt,
            simulated_time: world.time(),
            steps: world.step_index(),
            outcome,
            controllers: instances
                .iter()
                .map(|i| ControllerReport {
                    name: i.name.clone(),
                    plugin: i.plugin.clone(),
                    plugin_version: i.plugin_version.clone(),
                    robots: i.robots.iter().map(robot_name).collect(),
                    priority: i.priority,
                    seed: i.seed,
                    status: i.outcome.as_ref().map(|o| o.status.as_str()),
                    planned: i.outcome.as_ref().is_none_or(|o| o.status.is_success()),
                    message: i
                        .outcome
                        .as_ref()
                        .map(|o| o.message.clone())
                        .unwrap_or_default(),
                    failure: i.failure.as_ref().map(|f| FailureReport {
                        phase: f.phase.as_str(),
                        step: f.step,
                        message: f.message.clone(),
                    }),
                    rejected_targets: i.rejections.count,
                    first_rejection: i.rejections.first.clone(),
                    report: i.report.clone().unwrap_or(serde_json::Value::Null),
                })
                .collect(),
            robots: scene
                .robots
                .iter()
                .zip(&world.robots)
                .map(|(r, s)| RobotReport {
                    name: r.name.clone(),
                    joints: r.model.joints.iter().map(|j| j.name.clone()).collect(),
                    final_positions: s.positions.clone(),
                })
                .collect(),
            verification: None,
            timing: None,
        }
    }

    /// Adds the checks of the executed motion; a failed check turns a
    /// success (or a planner's "no solution") into `verification_failed`.
    pub fn verified(&mut self, verification: VerificationReport) {
        if !verification.passed
            && matches!(self.outcome, RunOutcome::Success | RunOutcome::NoSolution)
        {
            self.outcome = RunOutcome::VerificationFailed;
        }
        self.verification = Some(verification);
    }
}

impl TimingReport {
    /// The wall-clock figures of `instances`; `wall_s` is left for the caller.
    pub fn of(instances: &[Instance]) -> Self {
        TimingReport {
            controllers: instances
                .iter()
                .map(|i| ControllerTiming {
                    name: i.name.clone(),
                    start_s: i.timing.start,
                    step_mean_us: if i.timing.steps > 0 {
                        i.timing.step_total / i.timing.steps as f64 * 1e6
                    } else {
                        0.0
                    },
                    step_max_us: i.timing.step_max * 1e6,
                    step_overruns: i.timing.step_overruns,
                    step_budget_us: i.step_budget * 1e6,
                    plugin: i.plugin_timing.clone(),
                })
                .collect(),
            wall_s: 0.0,
        }
    }
}
