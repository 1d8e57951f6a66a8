//! # gantry-host
//!
//! The Gantry simulator as a library: scenes and robot models, the world,
//! the plugin host and the simulation lifecycle. The `gantry` binary
//! (`src/main.rs`, [`cli`]) is a thin layer over it.

#![warn(missing_docs)]

pub mod cli;
pub mod collision;
pub mod kinematics;
pub mod physics;
pub mod planning;
pub mod plugins;
pub mod record;
pub mod rng;
pub mod scene;
pub mod sensors;
pub mod sim;
pub mod verify;
pub mod world;
