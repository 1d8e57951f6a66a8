//! # gantry-plugin-api
//!
//! The contract between the Gantry simulator and its motion-planner plugins.
//!
//! * [`abi`] is the stable ABI (abi_stable root module, `#[sabi_trait]`
//!   objects, `#[repr(C)]` values) that crosses the `cdylib` boundary.
//! * [`sdk`] is the safe layer plugin authors use: implement
//!   [`Plugin`](sdk::Plugin), then export it with [`export_plugin!`]. No
//!   `unsafe`, no `R*` types.
//! * [`host`] is what a host needs to load plugin libraries of any
//!   compatible API patch version.
//!
//! ```no_run
//! use gantry_plugin_api::prelude::*;
//!
//! struct Hold;
//!
//! impl Plugin for Hold {
//!     fn manifest() -> Manifest {
//!         Manifest::new("hold").description("Keeps every joint where it is.")
//!     }
//!     fn create(_: &CreateContext) -> Result<Self, PluginError> {
//!         Ok(Hold)
//!     }
//!     fn step(&mut self, _host: &mut Host<'_, '_>) -> Result<(), PluginError> {
//!         Ok(())
//!     }
//! }
//!
//! export_plugin!(Hold);
//! ```
//!
//! Every entry point the macro exports runs inside `catch_unwind`: a panic
//! becomes an error naming the plugin, the instance, the lifecycle message
//! and the panic's message and location, and the host disables that instance
//! only. `log` macros inside the plugin reach the host's logger.

#![warn(missing_docs)]

pub mod abi;
#[doc(hidden)]
pub mod export;
pub mod host;
pub mod rng;
pub mod sdk;
pub mod settings;
pub mod termination;

/// The version of this API crate a plugin is built against; plugins built
/// against an incompatible version (another 0.x minor) are refused at load.
pub const API_VERSION: &str = env!("CARGO_PKG_VERSION");

/// Everything a plugin author needs, in one import.
pub mod prelude {
    pub use crate::abi::{
        BuiltinPlanner, FrameId, IkGoalKind, IkOutcome, JointKind, JointLimits, ObjectKind,
        ObjectRef, PlanStatus, PlanStop, RobotId,
    };
    pub use crate::rng::SplitMix64;
    pub use crate::sdk::{
        CenterOfMass, CreateContext, DepthCamera, Detection, Host, HostError, IkOptions,
        IkSolution, ImageSize, Manifest, MotionPlan, MotionPlanOptions, Outcome, Parameters,
        Plugin, PluginError, Proximity, Report, Wrench, isometry_to_pose, pose_to_isometry, report,
        robot_object,
    };
    pub use crate::settings::{SettingValue, Settings, Value};
    pub use crate::termination::{Caller, Stop, Termination};
    pub use crate::{choice_setting, export_plugin, settings};
    pub use log::{debug, error, info, trace, warn};
    pub use nalgebra;
    pub use serde_json::{self, json};
}

/// Exports a [`Plugin`](sdk::Plugin) type as this library's Gantry plugin.
///
/// Use it once per `cdylib` crate: `export_plugin!(MyPlanner);`.
#[macro_export]
macro_rules! export_plugin {
    ($plugin:ty) => {
        impl $crate::export::PluginVersion for $plugin {
            const VERSION: &'static str = env!("CARGO_PKG_VERSION");
        }

        /// The header abi_stable's loader looks for (what abi_stable's own
        /// `#[export_root_module]` generates, spelled out so that plugin
        /// crates need no direct dependency on abi_stable).
        #[unsafe(export_name = "_1as_0lib_1header_0root_bmodule_bloader")]
        pub static GANTRY_PLUGIN_HEADER: $crate::export::abi_stable::library::LibHeader = {
            extern "C" fn load() -> $crate::export::abi_stable::library::RootModuleResult {
                $crate::export::abi_stable::library::__call_root_module_loader(
                    $crate::export::root_module::<$plugin>,
                )
            }
            // SAFETY: `load` returns the root module of type `PluginModuleRef`
            // and the layout of that type is checked at load time.
            unsafe {
                $crate::export::abi_stable::library::LibHeader::from_constructor::<
                    $crate::abi::PluginModuleRef,
                >(
                    load,
                    $crate::export::abi_stable::library::CheckTypeLayout::Yes,
                )
            }
        };
    };
}

#[cfg(test)]
mod tests {
    /// `export_plugin!` spells out the symbol abi_stable's loader looks for;
    /// this fails if an abi_stable upgrade renames it.
    #[test]
    fn exported_symbol_matches_abi_stable_loader_name() {
        let source = include_str!("lib.rs");
        let quoted = format!("\"{}\"", abi_stable::library::ROOT_MODULE_LOADER_NAME);
        assert!(
            source.contains(&quoted),
            "export_plugin! must export {quoted}"
        );
    }
}
