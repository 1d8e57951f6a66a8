//! Whole-body motion from the gait: every control step, the robot's
//! configuration (floating base and joints) is moved so that both soles
//! reach their poses, the CoM its position and the base stays upright
//! facing between the feet — one damped least-squares correction of all
//! the tasks at once, the posture pulled toward the start's in the null
//! space, a few times per step.

use gantry_plugin_api::prelude::nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3xX, Matrix6xX, Translation3, UnitQuaternion, Vector3,
};
use gantry_plugin_api::prelude::*;

/// Task rows: two sole poses, the CoM, the base's orientation.
const ROWS: usize = 18;

/// Weight of the joints outside the legs (arms, head) against the base
/// and the legs': the CoM moves with the legs, not by swinging the arms.
const UPPER_SCALE: f64 = 0.2;

/// Joints closer than this to a limit move less, rad.
const LIMIT_ZONE: f64 = 0.2;

/// Share of the posture's offset from the start's taken back per pass.
const POSTURE_GAIN: f64 = 0.1;

/// The robot and the buffers of its corrections.
pub struct WholeBody {
    /// The robot.
    pub robot: RobotId,
    /// The sole frames, left and right.
    pub soles: [FrameId; 2],
    /// Configuration: base position, quaternion (x, y, z, w), joints.
    pub q: Vec<f64>,
    limits: Vec<JointLimits>,
    names: Vec<String>,
    nominal: Vec<f64>,
    damping: f64,
    iterations: usize,
    /// W^(-1/2) per velocity variable, and with the limits' weighting.
    scale: DVector<f64>,
    scaled: DVector<f64>,
    sole_jacobian: Matrix6xX<f64>,
    com_jacobian: Matrix3xX<f64>,
    jacobian: DMatrix<f64>,
    error: DVector<f64>,
}

/// Where the whole body should be.
pub struct Targets {
    /// The sole frames' poses, left and right.
    pub soles: [Isometry3<f64>; 2],
    /// The CoM, m.
    pub com: Vector3<f64>,
    /// The base's heading, rad.
    pub heading: f64,
}

impl WholeBody {
    /// The robot as it stands at `q` (its posture kept as the nominal one).
    pub fn new(
        host: &mut Host<'_, '_>,
        robot: RobotId,
        soles: [FrameId; 2],
        q: Vec<f64>,
        damping: f64,
        iterations: usize,
    ) -> Result<Self, PluginError> {
        let limits = host.joint_limits(robot)?;
        let names = host.joint_names(robot)?;
        let nv = 6 + limits.len();
        // The legs: the columns either sole's Jacobian moves.
        let mut sole_jacobian = Matrix6xX::zeros(nv);
        let mut scale = DVector::from_element(nv, UPPER_SCALE);
        for sole in soles {
            host.frame_jacobian(robot, sole, &q, &mut sole_jacobian)?;
            for c in 0..nv {
                if c < 6 || sole_jacobian.column(c).norm() > 1e-9 {
                    scale[c] = 1.0;
                }
            }
        }
        Ok(WholeBody {
            scaled: scale.clone(),
            scale,
            robot,
            soles,
            nominal: q[7..].to_vec(),
            q,
            limits,
            names,
            damping,
            iterations,
            sole_jacobian,
            com_jacobian: Matrix3xX::zeros(nv),
            jacobian: DMatrix::zeros(ROWS, nv),
            error: DVector::zeros(ROWS),
        })
    }

    /// The base pose.
    pub fn base(&self) -> Isometry3<f64> {
        let q = &self.q;
        Isometry3::from_parts(
            Translation3::new(q[0], q[1], q[2]),
            UnitQuaternion::from_quaternion(gantry_plugin_api::prelude::nalgebra::Quaternion::new(
                q[6], q[3], q[4], q[5],
            )),
        )
    }

    /// Moves the configuration toward `targets`; returns the largest task
    /// error left (position, m, or orientation, rad).
    pub fn track(
        &mut self,
        host: &mut Host<'_, '_>,
        targets: &Targets,
    ) -> Result<f64, PluginError> {
        let n = self.limits.len();
        let nv = 6 + n;
        let upright = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), targets.heading);
        let mut left = f64::INFINITY;
        for _ in 0..=self.iterations {
            for (side, target) in targets.soles.iter().enumerate() {
                let now = host.frame_pose(self.robot, self.soles[side], &self.q)?;
                host.frame_jacobian(
                    self.robot,
                    self.soles[side],
                    &self.q,
                    &mut self.sole_jacobian,
                )?;
                let p = target.translation.vector - now.translation.vector;
                let r = (target.rotation * now.rotation.inverse()).scaled_axis();
                for k in 0..3 {
                    self.error[6 * side + k] = p[k];
                    self.error[6 * side + 3 + k] = r[k];
                }
                self.jacobian
                    .view_mut((6 * side, 0), (6, nv))
                    .copy_from(&self.sole_jacobian);
            }
            let com = host.center_of_mass(self.robot, &self.q)?.position;
            host.com_jacobian(self.robot, &self.q, &mut self.com_jacobian)?;
            self.jacobian
                .view_mut((12, 0), (3, nv))
                .copy_from(&self.com_jacobian);
            let base_error = (upright * self.base().rotation.inverse()).scaled_axis();
            let mut base_rows = self.jacobian.view_mut((15, 0), (3, nv));
            base_rows.fill(0.0);
            for k in 0..3 {
                base_rows[(k, 3 + k)] = 1.0;
                self.error[12 + k] = targets.com[k] - com[k];
                self.error[15 + k] = base_error[k];
            }
            left = self.error.amax();
            if left < 1e-7 {
                break;
            }
            // Weighted damped least squares (columns scaled by W^(-1/2):
            // the base and the legs 1, the rest `UPPER_SCALE`, a joint near
            // a limit less), the posture in the null space.
            for (i, l) in self.limits.iter().enumerate() {
                let room = (self.q[7 + i] - l.lower).min(l.upper - self.q[7 + i]);
                self.scaled[6 + i] = self.scale[6 + i] * (room / LIMIT_ZONE).clamp(0.05, 1.0);
            }
            let mut j = self.jacobian.clone();
            for (c, w) in self.scaled.iter().enumerate() {
                j.column_mut(c).scale_mut(*w);
            }
            let jjt = &j * j.transpose() + DMatrix::identity(ROWS, ROWS) * self.damping;
            let Some(solve) = jjt.cholesky() else {
                return Err(PluginError::new("the whole-body tasks are singular"));
            };
            let mut posture = DVector::zeros(nv);
            for i in 0..n {
                posture[6 + i] =
                    POSTURE_GAIN * (self.nominal[i] - self.q[7 + i]) / self.scaled[6 + i];
            }
            let projected = &posture - j.transpose() * solve.solve(&(&j * &posture));
            let mut dq = j.transpose() * solve.solve(&self.error) + projected;
            dq.component_mul_assign(&self.scaled);
            self.apply(&dq);
        }
        Ok(left)
    }

    /// What the last correction left furthest off: the task and its error,
    /// and the joints at a limit.
    pub fn diagnosis(&self) -> String {
        const TASKS: [&str; 6] = [
            "left sole position",
            "left sole orientation",
            "right sole position",
            "right sole orientation",
            "CoM",
            "base orientation",
        ];
        let (worst, _) = (0..TASKS.len())
            .map(|t| (t, self.error.rows(3 * t, 3).norm()))
            .fold((0, -1.0), |a, b| if b.1 > a.1 { b } else { a });
        let e = self.error.rows(3 * worst, 3);
        let at_limit: Vec<&str> = self
            .limits
            .iter()
            .enumerate()
            .filter(|(i, l)| {
                let q = self.q[7 + i];
                q - l.lower < 1e-6 || l.upper - q < 1e-6
            })
            .map(|(i, _)| self.names[i].as_str())
            .collect();
        format!(
            "{} off by ({:.1}, {:.1}, {:.1}) mm or mrad; joints at a limit: {}",
            TASKS[worst],
            e[0] * 1e3,
            e[1] * 1e3,
            e[2] * 1e3,
            if at_limit.is_empty() {
                "none".to_string()
            } else {
                at_limit.join(", ")
            }
        )
    }

    /// Moves the base by its twist and the joints, within their limits.
    fn apply(&mut self, dq: &DVector<f64>) {
        let mut base = self.base();
        base.translation.vector += Vector3::new(dq[0], dq[1], dq[2]);
        base.rotation =
            UnitQuaternion::from_scaled_axis(Vector3::new(dq[3], dq[4], dq[5])) * base.rotation;
        self.q[..3].copy_from_slice(base.translation.vector.as_slice());
        self.q[3..7].copy_from_slice(base.rotation.coords.as_slice());
        for (i, l) in self.limits.iter().enumerate() {
            self.q[7 + i] = (self.q[7 + i] + dq[6 + i]).clamp(l.lower, l.upper);
        }
    }
}
