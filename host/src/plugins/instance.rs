//! One running plugin instance and the fault containment around it: every
//! message goes through one private dispatch function that builds the host
//! context and, on an error (a panic arrives as an error too, caught inside
//! the plugin by the SDK), disables the instance for the rest of the run and
//! makes its robots hold still.

use std::cell::RefCell;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use abi_stable::sabi_trait::TD_Opaque;
use abi_stable::sabi_types::RMut;
use abi_stable::std_types::{RErr, ROk, RResult, RString};
use gantry_plugin_api::abi::{
    Budget, HostApi_TO, InstanceConfig, PlanStatus, PluginInstanceBox, RobotId,
};

use super::budget::{self, CallBudget};
use super::host_api::{HostContext, Rejections};
use super::isolation::{Done, Message, PluginProcess};
use super::watch;
use crate::world::World;

/// A lifecycle message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Instance creation (with its parameters and seed).
    Create,
    /// The scene is loaded, robots assigned.
    SceneLoaded,
    /// Offline planning before the simulation.
    Start,
    /// One simulation step.
    Step,
    /// The simulation ended; the report is collected.
    End,
    /// Resources are freed.
    Cleanup,
}

impl Phase {
    /// The message's name, as in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::Create => "create",
            Phase::SceneLoaded => "scene_loaded",
            Phase::Start => "start",
            Phase::Step => "step",
            Phase::End => "end",
            Phase::Cleanup => "cleanup",
        }
    }
}

/// Why and where an instance was disabled.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// The message it failed in.
    pub phase: Phase,
    /// The step it failed at, for `step` failures.
    pub step: Option<u64>,
    /// The plugin's error or panic message, naming the plugin.
    pub message: String,
}

/// Wall-clock figures of one instance (not part of deterministic reports).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Timing {
    /// Seconds spent in `scene_loaded`.
    pub scene_loaded: f64,
    /// Seconds spent in `start` (offline planning).
    pub start: f64,
    /// Steps taken.
    pub steps: u64,
    /// Total seconds spent in `step`.
    pub step_total: f64,
    /// Longest `step`, in seconds.
    pub step_max: f64,
    /// Steps that took longer than the step budget.
    pub step_overruns: u64,
    /// Seconds spent in `end`.
    pub end: f64,
}

/// The outcome of the offline phase.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// OMPL-like status.
    pub status: PlanStatus,
    /// The plugin's explanation.
    pub message: String,
}

/// A plugin instance driving a group of robots.
pub struct Instance {
    /// Instance name, from the scene.
    pub name: String,
    /// Plugin name.
    pub plugin: String,
    /// Plugin version.
    pub plugin_version: String,
    /// The library it comes from.
    pub library: PathBuf,
    /// Its robots.
    pub robots: Vec<RobotId>,
    /// Step priority (lower first).
    pub priority: i32,
    /// The seed it was given.
    pub seed: u64,
    /// Offline budget, s.
    pub planning_budget: f64,
    /// Per-step budget, s.
    pub step_budget: f64,
    /// The plugin object, in this process or a child; `None` when
    /// creation failed.
    object: Option<Backend>,
    /// Set when the instance failed; no more messages but `cleanup` follow.
    pub failure: Option<Failure>,
    /// The offline phase's outcome.
    pub outcome: Option<Outcome>,
    /// The plugin's end-of-run report.
    pub report: Option<serde_json::Value>,
    /// Wall-clock figures.
    pub timing: Timing,
    /// The `timing` object of the plugin's report (its own wall-clock
    /// figures), kept apart from the deterministic report.
    pub plugin_timing: Option<serde_json::Value>,
    /// Refused joint targets.
    pub rejections: Rejections,
}

/// Where an instance runs.
enum Backend {
    /// In the host's process, called directly.
    InProcess(PluginInstanceBox),
    /// In a child process (`isolation = "process"`).
    Process(PluginProcess),
}

/// What a scene controller assigns to its instance.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// Instance name.
    pub name: String,
    /// The robots it drives.
    pub robots: Vec<RobotId>,
    /// Step priority (lower first).
    pub priority: i32,
    /// Its seed.
    pub seed: u64,
    /// Offline budget, s.
    pub planning_budget: f64,
    /// Per-step budget, s.
    pub step_budget: f64,
}

/// What the host needs to run one message.
pub struct CallContext<'a> {
    /// The world.
    pub world: &'a mut World,
    /// The user's interrupt flag.
    pub cancel: &'a AtomicBool,
}

impl Instance {
    /// Wraps a freshly created plugin object (or a creation failure).
    pub fn new(
        assignment: Assignment,
        plugin: &super::LoadedPlugin,
        created: RResult<PluginInstanceBox, RString>,
    ) -> Self {
        let (object, failure) = match created {
            ROk(object) => (Some(Backend::InProcess(object)), None),
            RErr(message) => (None, Some(message.into_string())),
        };
        Self::with_backend(assignment, plugin, object, failure)
    }

    /// Starts the instance in a child process and creates it there with
    /// `config` (a failure to start or to create gives a disabled
    /// instance).
    pub fn isolated(
        assignment: Assignment,
        plugin: &super::LoadedPlugin,
        config: &InstanceConfig,
        ctx: &mut CallContext<'_>,
    ) -> Self {
        let label = assignment.name.clone();
        let budget = assignment.planning_budget;
        let mut instance = match PluginProcess::spawn(&plugin.path, &label) {
            Ok(process) => {
                Self::with_backend(assignment, plugin, Some(Backend::Process(process)), None)
            }
            Err(why) => Self::with_backend(
                assignment,
                plugin,
                None,
                Some(format!(
                    "plugin `{}` (instance `{label}`): {why}",
                    plugin.name()
                )),
            ),
        };
        let create = Message::Create {
            name: config.instance_name.to_string(),
            seed: config.seed,
            parameters: config.parameters.to_vec(),
        };
        instance.call(Phase::Create, ctx, budget, create);
        instance
    }

    fn with_backend(
        assignment: Assignment,
        plugin: &super::LoadedPlugin,
        object: Option<Backend>,
        failure: Option<String>,
    ) -> Self {
        let Assignment {
            name,
            robots,
            priority,
            seed,
            planning_budget,
            step_budget,
        } = assignment;
        Instance {
            name,
            plugin: plugin.name().to_owned(),
            plugin_version: plugin.info.version.to_string(),
            library: plugin.path.clone(),
            robots,
            priority,
            seed,
            planning_budget,
            step_budget,
            object,
            failure: failure.map(|message| Failure {
                phase: Phase::Create,
                step: None,
                message,
            }),
            outcome: None,
            report: None,
            timing: Timing::default(),
            plugin_timing: None,
            rejections: Rejections::default(),
        }
    }

    /// Whether the instance still receives lifecycle messages.
    pub fn is_alive(&self) -> bool {
        self.object.is_some() && self.failure.is_none()
    }

    /// Whether the instance takes part in the online phase: alive, and its
    /// offline phase succeeded.
    pub fn is_stepping(&self) -> bool {
        self.is_alive() && self.outcome.as_ref().is_none_or(|o| o.status.is_success())
    }

    /// Sends one message with a budget of `budget` seconds from now,
    /// counted as the scene says. Returns the result, or `None` if the
    /// instance is disabled or failed now (then [`Instance::failure`] says
    /// why).
    fn call(
        &mut self,
        phase: Phase,
        ctx: &mut CallContext<'_>,
        budget: f64,
        message: Message,
    ) -> Option<Done> {
        let budget = CallBudget::new(ctx.world.scene.settings.budget, Instant::now(), budget);
        self.call_with(phase, ctx, budget, message)
    }

    /// [`Instance::call`] with the budget given.
    fn call_with(
        &mut self,
        phase: Phase,
        ctx: &mut CallContext<'_>,
        budget: CallBudget,
        message: Message,
    ) -> Option<Done> {
        if self.failure.is_some() {
            return None;
        }
        let object = self.object.as_mut()?;
        let step = ctx.world.step_index();
        let deadline = budget.deadline;
        let mut host = HostContext {
            world: ctx.world,
            instance: &self.name,
            assigned: &self.robots,
            budget,
            cancel: ctx.cancel,
            rejections: &mut self.rejections,
            host_bug: RefCell::new(None),
        };
        let running = watch::enter(
            &self.name,
            &self.plugin,
            phase.as_str(),
            step,
            (Instant::now(), deadline),
            matches!(object, Backend::Process(_)),
        );
        let sent = match object {
            Backend::InProcess(object) => Ok(send(object, &message, &mut host)),
            Backend::Process(process) => process.exchange(&message, Some(&mut host), deadline),
        };
        drop(running);
        if host.budget.safety_limit_reached() {
            log::warn!(
                "controller `{}`: `{}` ran past the wall-clock safety limit of its work budget; this run depends on the machine's speed",
                self.name,
                phase.as_str()
            );
        }
        let failed = match sent {
            Err(died) => {
                // A child that is gone takes no more messages, not even
                // `cleanup`.
                self.object = None;
                format!(
                    "plugin `{}` (instance `{}`) died in `{}`: {died}",
                    self.plugin,
                    self.name,
                    phase.as_str()
                )
            }
            Ok(done) => {
                // A host-side panic served as an error disables the
                // instance: the world it saw may be half-updated.
                if let Some(bug) = host.host_bug.into_inner() {
                    bug
                } else {
                    match done.error() {
                        None => return Some(done),
                        Some(message) => message,
                    }
                }
            }
        };
        log::error!("controller `{}` disabled: {failed}", self.name);
        self.failure = Some(Failure {
            phase,
            step: (phase == Phase::Step).then_some(step),
            message: failed,
        });
        self.hold_robots(ctx.world);
        None
    }

    /// Makes this instance's robots hold where they are (after a failure or
    /// without a plan, nobody drives them any more).
    fn hold_robots(&self, world: &mut World) {
        for &robot in &self.robots {
            world.hold(robot);
        }
    }

    /// Sends a message with a budget of `budget` seconds from now, and
    /// returns its result and the wall time it took.
    fn timed_call(
        &mut self,
        phase: Phase,
        ctx: &mut CallContext<'_>,
        budget: f64,
        message: Message,
    ) -> Option<(Done, f64)> {
        let started = Instant::now();
        let done = self.call(phase, ctx, budget, message)?;
        Some((done, started.elapsed().as_secs_f64()))
    }

    /// Sends `scene_loaded`.
    pub fn scene_loaded(&mut self, ctx: &mut CallContext<'_>) {
        let budget = self.planning_budget;
        if let Some((_, t)) = self.timed_call(Phase::SceneLoaded, ctx, budget, Message::SceneLoaded)
        {
            self.timing.scene_loaded = t;
        }
    }

    /// Sends `start` (offline planning) with the instance's planning budget.
    pub fn start(&mut self, ctx: &mut CallContext<'_>) {
        let budget = self.planning_budget;
        let sent = self.timed_call(Phase::Start, ctx, budget, Message::Start { budget });
        if let Some((Done::Outcome(ROk(outcome)), t)) = sent {
            self.timing.start = t;
            if !outcome.status.is_success() {
                self.hold_robots(ctx.world);
                log::warn!(
                    "controller `{}` found no plan ({}): {}; its robots hold still",
                    self.name,
                    outcome.status.as_str(),
                    outcome.message
                );
            }
            self.outcome = Some(Outcome {
                status: outcome.status,
                message: outcome.message.into_string(),
            });
        }
    }

    /// Sends `step` with the instance's step budget, if it is stepping, and
    /// accounts its wall time. `started` is when the call begins (the
    /// previous call's end, so that a step of N instances reads the clock
    /// N + 1 times); returns when it ended.
    pub fn step(&mut self, ctx: &mut CallContext<'_>, started: Instant) -> Instant {
        let budget = CallBudget::new(ctx.world.scene.settings.budget, started, self.step_budget);
        if !self.send_step(ctx, budget) {
            return started;
        }
        let ended = Instant::now();
        let t = (ended - started).as_secs_f64();
        let timing = &mut self.timing;
        timing.steps += 1;
        timing.step_total += t;
        timing.step_max = timing.step_max.max(t);
        timing.step_overruns += u64::from(t > self.step_budget);
        ended
    }

    /// The bare `step` message, without wall-clock accounting: what
    /// [`Instance::step`] sends. Returns whether it was sent and succeeded.
    pub fn send_step(&mut self, ctx: &mut CallContext<'_>, budget: CallBudget) -> bool {
        self.is_stepping()
            && self
                .call_with(Phase::Step, ctx, budget, Message::Step)
                .is_some()
    }

    /// Sends `end` and keeps the plugin's report (a JSON object).
    pub fn end(&mut self, ctx: &mut CallContext<'_>) {
        let budget = self.planning_budget;
        let Some((Done::Report(ROk(text)), t)) =
            self.timed_call(Phase::End, ctx, budget, Message::End)
        else {
            return;
        };
        self.timing.end = t;
        match serde_json::from_str::<serde_json::Value>(&text) {
            Ok(mut value) => {
                // Wall-clock figures are not part of the deterministic
                // report: they go with the host's own, under `--timing`.
                self.plugin_timing = value.as_object_mut().and_then(|o| o.remove("timing"));
                self.report = Some(value);
            }
            Err(e) => {
                self.failure = Some(Failure {
                    phase: Phase::End,
                    step: None,
                    message: format!(
                        "plugin `{}` returned a report that is not JSON: {e}",
                        self.plugin
                    ),
                })
            }
        }
    }

    /// Sends `cleanup` to every created instance, failed or not (a plugin
    /// that panicked earlier refuses it itself), then drops the object (a
    /// child process ends).
    pub fn cleanup(&mut self) {
        let Some(object) = self.object.take() else {
            return;
        };
        let result = match object {
            Backend::InProcess(mut object) => match object.cleanup() {
                ROk(()) => Ok(()),
                RErr(message) => Err(message.into_string()),
            },
            Backend::Process(mut process) => {
                let ended = budget::deadline(Instant::now(), self.planning_budget);
                let done = process.exchange(&Message::Cleanup, None, ended);
                process.finish();
                match done {
                    Ok(done) => done.error().map_or(Ok(()), Err),
                    Err(died) => Err(format!(
                        "plugin `{}` (instance `{}`) died in `cleanup`: {died}",
                        self.plugin, self.name
                    )),
                }
            }
        };
        if let Err(message) = result {
            if self.failure.is_none() {
                self.failure = Some(Failure {
                    phase: Phase::Cleanup,
                    step: None,
                    message,
                });
            } else {
                log::debug!("cleanup of failed controller `{}`: {message}", self.name);
            }
        }
    }
}

/// Sends a lifecycle message to an instance in this process.
fn send(object: &mut PluginInstanceBox, message: &Message, host: &mut HostContext<'_>) -> Done {
    let host = HostApi_TO::from_ptr(RMut::new(host), TD_Opaque);
    match message {
        Message::SceneLoaded => Done::Unit(object.scene_loaded(host)),
        Message::Start { budget } => Done::Outcome(object.start(host, Budget { seconds: *budget })),
        Message::Step => Done::Unit(object.step(host)),
        Message::End => Done::Report(object.end(host)),
        Message::Create { .. } | Message::Cleanup => {
            Done::Unit(RErr("create and cleanup are not sent with a host".into()))
        }
    }
}
