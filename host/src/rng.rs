//! Seeded random numbers for the host's randomised algorithms (IK restarts,
//! sampling planners): the plugin API's SplitMix64, so host and plugins
//! draw the same way.

pub use gantry_plugin_api::rng::SplitMix64;
