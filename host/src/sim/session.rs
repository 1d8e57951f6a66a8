//! A simulation session: a world, the plugin instances that drive it, and
//! the lifecycle messages in deterministic order.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use gantry_plugin_api::abi::{InstanceConfig, RobotId};

use super::report::{RunOutcome, RunReport, TimingReport};
use crate::collision::MeshCache;
use crate::plugins::instance::{Assignment, CallContext};
use crate::plugins::params::resolve_parameters;
use crate::plugins::{Instance, PluginRegistry};
use crate::rng::SplitMix64;
use crate::scene::format::Isolation;
use crate::scene::{Location, Scene, SceneController};
use crate::world::World;

/// Overrides of the scene's settings.
#[derive(Debug, Clone, Default)]
pub struct SessionOptions {
    /// Replaces `[simulation] seed`.
    pub seed: Option<u64>,
    /// Replaces `[simulation] duration`, s.
    pub duration: Option<f64>,
    /// The mesh cache the world reads through (one per process: pass a
    /// clone of the same cache to every session and verifier).
    pub meshes: MeshCache,
    /// Runs every controller in a process of its own, whatever the scene
    /// says (`--isolate`).
    pub isolate: bool,
}

/// A scene that cannot run with the plugins at hand (bad input, exit 2).
#[derive(Debug, thiserror::Error)]
#[error("{at}: {message}")]
pub struct SessionError {
    /// The controller at fault.
    pub at: Location,
    /// What is wrong.
    pub message: String,
}

/// A running simulation.
pub struct Session {
    /// The world being simulated.
    pub world: World,
    /// Plugin instances in step order: ascending priority, then scene order.
    pub instances: Vec<Instance>,
    cancel: Arc<AtomicBool>,
}

/// The 64-bit FNV-1a hash of `bytes`.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |hash, &byte| {
        (hash ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The seed of an instance: SplitMix64's output function applied to the
/// scene seed xor the FNV-1a hash of the instance name, so that it does not
/// change when other controllers are added or reordered.
pub fn instance_seed(scene_seed: u64, instance_name: &str) -> u64 {
    SplitMix64::new(scene_seed ^ fnv1a(instance_name.as_bytes())).next_u64()
}

/// Checks one controller against its plugin's declarations and creates its
/// instance (a plugin failing in `create` gives a disabled instance).
fn create_instance(
    controller: &SceneController,
    registry: &PluginRegistry,
    isolate: bool,
    ctx: &mut CallContext<'_>,
) -> Result<Instance, SessionError> {
    let scene_seed = ctx.world.scene.settings.seed;
    let Some(plugin) = registry.find(&controller.plugin) else {
        let known: Vec<&str> = registry.loaded.iter().map(|p| p.name()).collect();
        return Err(SessionError {
            at: controller.at.clone(),
            message: format!(
                "controller `{}` uses plugin `{}`, which is not among the loaded plugins ({}); \
                     searched: {}",
                controller.name,
                controller.plugin,
                if known.is_empty() {
                    "none".to_owned()
                } else {
                    known.join(", ")
                },
                registry.dirs_text()
            ),
        });
    };
    let (min, max) = (plugin.info.min_robots, plugin.info.max_robots);
    let count = controller.robots.len() as u32;
    if !(min..=max).contains(&count) {
        let allowed = if max == u32::MAX {
            format!("at least {min}")
        } else {
            format!("{min} to {max}")
        };
        return Err(SessionError {
            at: controller.at.clone(),
            message: format!(
                "controller `{}` lists {count} robots, but plugin `{}` drives {allowed} per instance",
                controller.name,
                plugin.name()
            ),
        });
    }
    let parameters =
        resolve_parameters(plugin.parameters(), &controller.parameters).map_err(|message| {
            SessionError {
                at: controller.parameters_at.clone(),
                message: format!(
                    "controller `{}` (plugin `{}`): {message}",
                    controller.name,
                    plugin.name()
                ),
            }
        })?;
    let seed = instance_seed(scene_seed, &controller.name);
    let config = InstanceConfig {
        instance_name: controller.name.as_str().into(),
        seed,
        parameters,
    };
    let assignment = Assignment {
        name: controller.name.clone(),
        robots: controller
            .robots
            .iter()
            .map(|&i| RobotId(i as u32))
            .collect(),
        priority: controller.priority.unwrap_or(plugin.info.default_priority),
        seed,
        planning_budget: controller.planning_budget,
        step_budget: controller.step_budget,
    };
    Ok(if isolate || controller.isolation == Isolation::Process {
        Instance::isolated(assignment, plugin, &config, ctx)
    } else {
        Instance::new(assignment, plugin, (plugin.module.create())(config))
    })
}

impl Session {
    /// Creates every controller's instance. A plugin the registry lacks or a
    /// bad parameter is an error; a plugin failing in `create` is not (the
    /// instance is disabled and the run goes on without it).
    pub fn new(
        mut scene: Scene,
        registry: &PluginRegistry,
        options: &SessionOptions,
    ) -> Result<Self, SessionError> {
        if let Some(seed) = options.seed {
            scene.settings.seed = seed;
        }
        if let Some(duration) = options.duration {
            scene.settings.duration = duration;
        }
        let at = Location {
            file: scene.file.clone(),
            line: 0,
            column: 0,
        };
        let mut world = World::with_physics(scene, options.meshes.clone())
            .map_err(|message| SessionError { at, message })?;
        let cancel = Arc::new(AtomicBool::new(false));
        let controllers = world.scene.controllers.clone();
        let mut instances: Vec<Instance> = Vec::new();
        let mut ctx = CallContext {
            world: &mut world,
            cancel: &cancel,
        };
        for controller in &controllers {
            match create_instance(controller, registry, options.isolate, &mut ctx) {
                Ok(instance) => instances.push(instance),
                Err(error) => {
                    // The scene is refused: those already created still get
                    // their `cleanup`.
                    for instance in &mut instances {
                        instance.cleanup();
                    }
                    return Err(error);
                }
            }
        }
        // A stable sort keeps scene order among equal priorities.
        instances.sort_by_key(|i| i.priority);
        Ok(Session {
            world,
            instances,
            cancel,
        })
    }

    /// The flag that interrupts the run when set (from a Ctrl-C handler).
    pub fn cancel_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.cancel)
    }

    /// The number of steps the run takes: duration / dt, rounded.
    pub fn total_steps(&self) -> u64 {
        let s = &self.world.scene.settings;
        (s.duration / s.dt).round() as u64
    }

    /// Sends one message to every instance, in step order.
    fn broadcast(&mut self, send: impl Fn(&mut Instance, &mut CallContext<'_>)) {
        let mut ctx = CallContext {
            world: &mut self.world,
            cancel: &self.cancel,
        };
        for instance in &mut self.instances {
            send(instance, &mut ctx);
        }
    }

    /// Sends `scene_loaded`, then `start` (offline planning), to every instance.
    pub fn prepare(&mut self) {
        self.broadcast(Instance::scene_loaded);
        self.broadcast(Instance::start);
    }

    /// One simulation step: every stepping instance, then the world advances.
    pub fn step(&mut self) {
        self.world.graphs.clear();
        self.world.overlays.clear();
        let mut ctx = CallContext {
            world: &mut self.world,
            cancel: &self.cancel,
        };
        let mut now = Instant::now();
        for instance in &mut self.instances {
            now = instance.step(&mut ctx, now);
        }
        self.world.advance();
    }

    /// Runs the remaining steps, calling `progress` after each; stops early
    /// when the cancel flag is set. Returns whether it was interrupted.
    pub fn run(&mut self, mut progress: impl FnMut(&World)) -> bool {
        let total = self.total_steps();
        while self.world.step_index() < total {
            if self.cancel.load(Ordering::Relaxed) {
                return true;
            }
            self.step();
            progress(&self.world);
        }
        false
    }

    /// Sends `end` and `cleanup` to every instance and builds the report
    /// and the wall-clock figures.
    pub fn finish(mut self, interrupted: bool) -> (RunReport, TimingReport) {
        self.broadcast(Instance::end);
        for instance in &mut self.instances {
            instance.cleanup();
        }
        let outcome = if interrupted {
            RunOutcome::Interrupted
        } else if self.instances.iter().any(|i| i.failure.is_some()) {
            RunOutcome::PluginFailed
        } else if self
            .instances
            .iter()
            .any(|i| i.outcome.as_ref().is_some_and(|o| !o.status.is_success()))
        {
            RunOutcome::NoSolution
        } else {
            RunOutcome::Success
        };
        (
            RunReport::new(&self.world, &self.instances, outcome),
            TimingReport::of(&self.instances),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_the_published_test_vectors() {
        // From the FNV reference test suite (Fowler, Noll, Vo).
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn splitmix64_matches_its_reference_output() {
        // SplitMix64 seeded with 0 first returns 0xe220a8397b1dcdaf
        // (Vigna's reference implementation); with an empty name the hash
        // term is FNV's offset basis, which we cancel out here.
        assert_eq!(
            instance_seed(0xcbf2_9ce4_8422_2325, ""),
            0xe220_a839_7b1d_cdaf
        );
    }

    #[test]
    fn seeds_depend_on_the_scene_seed_and_the_name_only() {
        assert_eq!(instance_seed(7, "left"), instance_seed(7, "left"));
        assert_ne!(instance_seed(7, "left"), instance_seed(7, "right"));
        assert_ne!(instance_seed(7, "left"), instance_seed(8, "left"));
    }
}
