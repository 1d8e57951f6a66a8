//! What plugins do to the world: joint targets, base poses, shared plans,
//! overlays and graph values. Every joint vector is checked the same way
//! ([`World::joints_of`]); a refused command changes nothing.

use gantry_plugin_api::abi::RobotId;
use nalgebra::Isometry3;

use super::{Error, Overlay, World};
use crate::scene::keyframes::JointPath;
use crate::scene::{JointModel, SceneRobot};

impl World {
    /// Robot `robot`'s scene entry, checked to have `given` joints
    /// (`what` says what was given, for the message).
    fn joints_of(&self, robot: RobotId, given: usize, what: &str) -> Result<&SceneRobot, Error> {
        let spec = self.scene_robot(robot)?;
        let n = spec.model.joints.len();
        if given != n {
            return Err(Error::SizeMismatch(format!(
                "robot `{}` has {n} joints but {what}",
                spec.name
            )));
        }
        Ok(spec)
    }

    /// Makes a robot hold its current configuration (targets := positions),
    /// used when its controller is disabled or has no plan.
    pub fn hold(&mut self, robot: RobotId) {
        if let Some(state) = self.robots.get_mut(robot.0 as usize) {
            state.targets.clone_from(&state.positions);
        }
    }

    /// Checks and sets a robot's joint targets: the length must match, and
    /// every value must be finite and inside its joint's limits; otherwise
    /// nothing changes.
    pub fn set_targets(&mut self, robot: RobotId, targets: &[f64]) -> Result<(), Error> {
        let given = format!("{} targets were given", targets.len());
        let spec = self.joints_of(robot, targets.len(), &given)?;
        positions_within_limits(spec, targets)?;
        let state = &mut self.robots[robot.0 as usize];
        state.targets.copy_from_slice(targets);
        state.velocity_targets.fill(0.0);
        state.velocity_control = false;
        state.feed_forward_on = false;
        Ok(())
    }

    /// Sets a point of a planned trajectory: position targets `q`,
    /// velocity targets `qd` and feed-forward torques `tau` (empty: none),
    /// each checked against its joint's limits (position, velocity,
    /// effort); otherwise nothing changes.
    pub fn set_trajectory_point(
        &mut self,
        robot: RobotId,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
    ) -> Result<(), Error> {
        let given = format!("{} targets were given", q.len());
        let spec = self.joints_of(robot, q.len(), &given)?;
        for (what, values, needed) in [
            ("velocity targets", qd, q.len()),
            (
                "feed-forward torques",
                tau,
                if tau.is_empty() { 0 } else { q.len() },
            ),
        ] {
            if values.len() != needed {
                return Err(Error::SizeMismatch(format!(
                    "{} {what} were given, robot `{}` has {} joints",
                    values.len(),
                    spec.name,
                    q.len()
                )));
            }
        }
        positions_within_limits(spec, q)?;
        velocities_within_limits(spec, qd)?;
        if let Some((joint, v)) = first_outside(&spec.model.joints, tau, |j, v| {
            v.is_finite() && v.abs() <= j.limits.effort
        }) {
            return Err(Error::InvalidValue(format!(
                "feed-forward torque {v} for joint `{}` of robot `{}` is over its effort limit {}; targets unchanged",
                joint.name, spec.name, joint.limits.effort
            )));
        }
        let state = &mut self.robots[robot.0 as usize];
        state.targets.copy_from_slice(q);
        state.velocity_targets.copy_from_slice(qd);
        state.velocity_control = false;
        state.feed_forward_on = !tau.is_empty();
        if state.feed_forward_on {
            state.feed_forward.copy_from_slice(tau);
        }
        Ok(())
    }

    /// Switches `robot` to velocity control toward `velocities` (one per
    /// joint, within each joint's velocity limit) from the next step on.
    pub fn set_velocity_targets(
        &mut self,
        robot: RobotId,
        velocities: &[f64],
    ) -> Result<(), Error> {
        let given = format!("{} velocity targets were given", velocities.len());
        let spec = self.joints_of(robot, velocities.len(), &given)?;
        velocities_within_limits(spec, velocities)?;
        let state = &mut self.robots[robot.0 as usize];
        state.velocity_targets.copy_from_slice(velocities);
        state.velocity_control = true;
        state.feed_forward_on = false;
        Ok(())
    }

    /// Moves a floating-base robot's base to `pose` (kinematic execution of
    /// a plan: it is there from now on).
    pub fn set_base_pose(&mut self, robot: RobotId, pose: Isometry3<f64>) -> Result<(), Error> {
        let spec = self.scene_robot(robot)?;
        if !spec.model.floating_base {
            return Err(Error::InvalidValue(format!(
                "robot `{}` has a fixed base; its base cannot be moved",
                spec.name
            )));
        }
        if self
            .physics
            .as_ref()
            .is_some_and(|p| p.is_dynamic(robot.0 as usize))
        {
            return Err(Error::InvalidValue(format!(
                "robot `{}` runs under physics: its base moves by its dynamics, not by \
                 `set_base_pose` (drive its joints)",
                spec.name
            )));
        }
        let t = pose.translation.vector;
        let q = pose.rotation.quaternion();
        if !(t.iter().chain(q.coords.iter()).all(|x| x.is_finite())) {
            return Err(Error::InvalidValue(format!(
                "base pose of robot `{}` is not finite",
                spec.name
            )));
        }
        self.robots[robot.0 as usize].base = pose;
        Ok(())
    }

    /// Shares a plan of `robot`: from now on the other robots' collision
    /// checks see it on `path` (checked: as long as its joints, inside
    /// its joint limits).
    pub fn share_plan(&mut self, robot: RobotId, path: JointPath) -> Result<(), Error> {
        let given = format!("the plan has {} per time", path.joints());
        let spec = self.joints_of(robot, path.joints(), &given)?;
        let within = |j: &JointModel, q: f64| j.limits.lower <= q && q <= j.limits.upper;
        if let Some((joint, q)) = path
            .rows()
            .find_map(|row| first_outside(&spec.model.joints, row, within))
        {
            return Err(Error::InvalidValue(format!(
                "the plan puts joint `{}` of robot `{}` at {q}, outside its limits [{}, {}]",
                joint.name, spec.name, joint.limits.lower, joint.limits.upper
            )));
        }
        let index = robot.0 as usize;
        if let Some(collision) = &mut self.collision {
            collision.set_robot_path(index, self.robots[index].base, path.clone());
        }
        self.paths[index] = Some(path);
        Ok(())
    }

    /// Draws (or redraws) the viewer overlay `name` from this step on.
    pub fn draw(&mut self, name: &str, overlay: Overlay) {
        self.overlays.insert(name.to_owned(), overlay);
    }

    /// Records `value` in the graph stream `name` for the current step
    /// (a later write in the same step replaces it).
    pub fn record_value(&mut self, name: &str, value: f64) {
        match self.graphs.get_mut(name) {
            Some(slot) => *slot = value,
            None => {
                self.graphs.insert(name.to_owned(), value);
            }
        }
    }
}

/// Refuses position targets that are not finite or outside their joints'
/// limits.
fn positions_within_limits(spec: &SceneRobot, targets: &[f64]) -> Result<(), Error> {
    let Some((joint, q)) = first_outside(&spec.model.joints, targets, |j, q| {
        q.is_finite() && j.limits.lower <= q && q <= j.limits.upper
    }) else {
        return Ok(());
    };
    let l = &joint.limits;
    let why = if q.is_finite() {
        format!("is outside its limits [{}, {}]", l.lower, l.upper)
    } else {
        "is not finite".to_owned()
    };
    Err(Error::InvalidValue(format!(
        "target {q} for joint `{}` of robot `{}` {why}; targets unchanged",
        joint.name, spec.name
    )))
}

/// Refuses velocity targets that are not finite or over their joints'
/// velocity limits.
fn velocities_within_limits(spec: &SceneRobot, velocities: &[f64]) -> Result<(), Error> {
    match first_outside(&spec.model.joints, velocities, |j, v| {
        v.is_finite() && v.abs() <= j.limits.velocity
    }) {
        Some((joint, v)) => Err(Error::InvalidValue(format!(
            "velocity target {v} for joint `{}` of robot `{}` is over its limit {}; targets unchanged",
            joint.name, spec.name, joint.limits.velocity
        ))),
        None => Ok(()),
    }
}

/// The first joint whose value fails `valid`, with that value.
fn first_outside<'j>(
    joints: &'j [JointModel],
    values: &[f64],
    valid: impl Fn(&JointModel, f64) -> bool,
) -> Option<(&'j JointModel, f64)> {
    joints
        .iter()
        .zip(values)
        .find(|(j, v)| !valid(j, **v))
        .map(|(j, v)| (j, *v))
}
