//! The plugin host: finding and loading libraries, checking parameters, the
//! host API handed to plugins, and fault containment around every message.

pub mod budget;
mod elf;
pub mod host_api;
pub mod instance;
pub mod isolation;
pub mod loader;
pub mod panics;
pub mod params;
#[cfg(test)]
mod tests;
pub mod watch;

pub use instance::{Failure, Instance, Phase};
pub use loader::{
    LoadFailure, LoadedPlugin, PLUGIN_PATH_ENV, PluginRegistry, load_library, plugin_dirs,
};
