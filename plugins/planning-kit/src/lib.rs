//! What Gantry's research planner plugins (TCMP-MO, opportunistic STCMP,
//! anytime whole-body planning) share, in one place:
//!
//! - [`task`]: task paths y_d(s), s ∈ [0, 1] (line, circle, polyline, or
//!   samples of a scene path), their derivatives, and tolerances Δy(s);
//! - [`step`]: the damped pseudoinverse and the task-space integration
//!   step q' = J#(rhs) + (I − J#J) w with its null-space projector;
//! - [`tree`]: search trees over (q, t) states with nearest-vertex queries
//!   that respect the direction of time;
//! - [`SplitMix64`]: the seeded, reproducible generator of the plugin API;
//! - [`playback`]: a timed joint path's positions at any time;
//! - [`occupancy`]: a 3D occupancy grid integrating depth images (the
//!   mapping module of sensor-based planning);
//! - [`elevation`]: a 2.5-D elevation map integrating depth images and its
//!   horizontal patches (the mapping module of walking on stairs);
//! - [`footsteps`]: RRT* footstep planning on those patches (R1–R3);
//! - [`ismpc`]: IS-MPC gait generation with the 3D motion model (a QP per
//!   control step, by Clarabel);
//! - [`fapa`]: feasibility-aware adaptation of the footsteps and their
//!   timing ahead of IS-MPC (after a push).
//!
//! Their searches stop with the plugin API's
//! [`Termination`](gantry_plugin_api::termination::Termination), as the
//! host's built-in planners do.
//!
//! Plain Rust and nalgebra (and the plugin API's generator), no host
//! calls, so that every piece is tested on its own.

#![warn(missing_docs)]

pub mod elevation;
pub mod fapa;
pub mod footsteps;
pub mod ismpc;
pub mod occupancy;
pub mod playback;
pub mod step;
pub mod task;
#[cfg(test)]
mod test_terrain;
pub mod tree;

pub use gantry_plugin_api::rng::SplitMix64;
