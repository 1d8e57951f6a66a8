//! The joint state of a robot as the simulation advances it: positions,
//! velocities, the controller's targets and the motors' efforts.

use nalgebra::Isometry3;

use crate::scene::RobotModel;

/// The joint state of one robot.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotState {
    /// Joint positions, rad or m, in model order.
    pub positions: Vec<f64>,
    /// Joint velocities, rad/s or m/s.
    pub velocities: Vec<f64>,
    /// Position targets set by the robot's controller.
    pub targets: Vec<f64>,
    /// Velocity targets of the joint motors (dynamic robots; 0 unless set).
    pub velocity_targets: Vec<f64>,
    /// Motor efforts over the last step, N·m or N (dynamic robots; 0 for
    /// kinematic ones).
    pub efforts: Vec<f64>,
    /// Whether the joints follow `velocity_targets` (velocity control)
    /// rather than `targets` (position control).
    pub velocity_control: bool,
    /// Feed-forward motor torques of a planned trajectory (dynamic robots;
    /// used when `feed_forward_on`), N·m or N.
    pub feed_forward: Vec<f64>,
    /// Whether the motors add `feed_forward` (in place of gravity
    /// compensation).
    pub feed_forward_on: bool,
    /// Joint accelerations over the last step (change of velocity / dt).
    pub accelerations: Vec<f64>,
    /// The base pose now: the scene's, or where a plugin set a floating
    /// base (`set_base_pose`).
    pub base: Isometry3<f64>,
    /// A floating base's velocity under physics: its origin's linear
    /// velocity, then its angular velocity (world axes; 0 otherwise).
    pub base_velocity: [f64; 6],
}

impl RobotState {
    /// A robot standing still at `q` on `base`, its targets where it is.
    pub fn at_rest(q: &[f64], base: Isometry3<f64>) -> Self {
        let n = q.len();
        RobotState {
            positions: q.to_vec(),
            velocities: vec![0.0; n],
            targets: q.to_vec(),
            velocity_targets: vec![0.0; n],
            efforts: vec![0.0; n],
            velocity_control: false,
            feed_forward: vec![0.0; n],
            feed_forward_on: false,
            accelerations: vec![0.0; n],
            base,
            base_velocity: [0.0; 6],
        }
    }

    /// One kinematic step of `dt`: every joint moves toward its target (or
    /// at its velocity target), at most at its velocity limit, and stays
    /// inside its position limits.
    pub fn move_toward_targets(&mut self, model: &RobotModel, dt: f64) {
        for (i, joint) in model.joints.iter().enumerate() {
            let l = &joint.limits;
            let max_move = l.velocity * dt;
            let wanted = if self.velocity_control {
                self.velocity_targets[i] * dt
            } else {
                self.targets[i] - self.positions[i]
            };
            let next =
                (self.positions[i] + wanted.clamp(-max_move, max_move)).clamp(l.lower, l.upper);
            self.velocities[i] = (next - self.positions[i]) / dt;
            self.positions[i] = next;
        }
    }
}
