//! The scene's `[[torque_check]]`s on an executed run: every joint's torque
//! within the effort limit of its URDF. Under `physics` a dynamic robot's
//! torques are its motors' (a motor held at its limit is saturated: the
//! motion needed more); otherwise they are the inverse dynamics
//! τ = B(q)q̈ + C(q, q̇)q̇ + g(q) of the executed motion, with q̇ and q̈ the
//! central differences of three consecutive steps.

use nalgebra::Vector3;

use crate::kinematics::{RobotState, Workspace};
use crate::scene::{Drive, Scene};

/// A torque this close to the limit (relative) counts as at the limit.
const AT_LIMIT: f64 = 1e-9;

/// What the checks found for one `[[torque_check]]`.
#[derive(Debug, Clone)]
pub struct TorqueVerdict {
    /// The robot's name.
    pub label: String,
    /// The robot, by scene index.
    pub robot: usize,
    /// Whether its torques are its motors' (physics) rather than the
    /// inverse dynamics of its motion.
    pub motors: bool,
    /// Steps checked.
    pub steps: u64,
    /// Steps with a joint at or over its effort limit.
    pub over: u64,
    /// The largest |τ| / limit over the run.
    pub max_ratio: f64,
    /// Where that was: time, joint, torque.
    pub worst: Option<(f64, String, f64)>,
    /// The first step over: time, joint, torque, limit.
    pub first_over: Option<(f64, String, f64, f64)>,
    /// The last three observations (time, q), for the inverse dynamics.
    window: Vec<(f64, Vec<f64>)>,
    workspace: Workspace,
    velocity: Vec<f64>,
    acceleration: Vec<f64>,
    torque: Vec<f64>,
}

impl TorqueVerdict {
    /// Whether every torque stayed inside its limit (and something was
    /// checked).
    pub fn passed(&self) -> bool {
        self.steps > 0 && self.over == 0
    }

    pub(super) fn new(scene: &Scene, robot: usize) -> Self {
        let r = &scene.robots[robot];
        let n = r.model.dof();
        TorqueVerdict {
            label: r.name.clone(),
            robot,
            motors: scene.settings.physics && matches!(r.drive, Drive::Dynamic(_)),
            steps: 0,
            over: 0,
            max_ratio: 0.0,
            worst: None,
            first_over: None,
            window: Vec::with_capacity(3),
            workspace: Workspace::new(&r.model),
            velocity: vec![0.0; n],
            acceleration: vec![0.0; n],
            torque: vec![0.0; n],
        }
    }

    /// Takes the robot's state after the step that ended at `t`.
    pub(super) fn observe(&mut self, scene: &Scene, t: f64, state: &RobotState) {
        let robot = &scene.robots[self.robot];
        let at = if self.motors {
            self.torque.copy_from_slice(&state.efforts);
            t
        } else {
            if self.window.len() == 3 {
                self.window.remove(0);
            }
            self.window.push((t, state.positions.clone()));
            let [(t0, q0), (t1, q1), (t2, q2)] = match &self.window[..] {
                [a, b, c] => [a, b, c],
                _ => return,
            };
            let (h0, h1) = (t1 - t0, t2 - t1);
            if !(h0 > 0.0 && h1 > 0.0) {
                return;
            }
            super::central_differences(
                (q0, q1, q2),
                (h0, h1),
                &mut self.velocity,
                &mut self.acceleration,
            );
            let gravity = Vector3::from(scene.settings.gravity);
            let ws = &mut self.workspace;
            if ws.forward(&robot.model, &robot.base, q1).is_err()
                || ws
                    .inverse_dynamics(
                        &robot.model,
                        &self.velocity,
                        &self.acceleration,
                        &gravity,
                        &mut self.torque,
                    )
                    .is_err()
            {
                return;
            }
            *t1
        };
        self.steps += 1;
        let mut over = None;
        for (joint, tau) in robot.model.joints.iter().zip(&self.torque) {
            let limit = joint.limits.effort;
            let ratio = tau.abs() / limit;
            if ratio > self.max_ratio {
                self.max_ratio = ratio;
                self.worst = Some((at, joint.name.clone(), *tau));
            }
            if ratio >= 1.0 - AT_LIMIT && over.is_none() {
                over = Some((at, joint.name.clone(), *tau, limit));
            }
        }
        if let Some(first) = over {
            self.over += 1;
            self.first_over.get_or_insert(first);
        }
    }
}
