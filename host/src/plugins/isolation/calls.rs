//! Every host call, both ways: the child's [`ProxyHost`] implements
//! [`HostApi`] by sending each call to the host, and [`serve`] answers it
//! there with the real host context. Slices the plugin fills are sent as
//! their length and come back filled.

use abi_stable::std_types::{ROption, RResult, RSlice, RSliceMut, RStr, RString, RVec};
use gantry_plugin_api::abi::{
    CenterOfMass, FrameId, HostApi, HostError, IkReply, IkRequest, ImageSize, JointLimits,
    LimitedPlan, MotionPlanSettings, ObjectRef, PlannedPath, Pose, Proximity, Rgb, RobotId,
    SensorDetection, Wrench,
};

use super::child::ProxyHost;
use super::wire::{Malformed, Reader, Writer};

/// The host calls, by number on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Call {
    /// [`HostApi::time`].
    Time,
    /// [`HostApi::dt`].
    Dt,
    /// [`HostApi::step_index`].
    StepIndex,
    /// [`HostApi::duration`].
    Duration,
    /// [`HostApi::should_stop`].
    ShouldStop,
    /// [`HostApi::remaining_budget`].
    RemainingBudget,
    /// [`HostApi::robots`].
    Robots,
    /// [`HostApi::find_object`].
    FindObject,
    /// [`HostApi::object_name`].
    ObjectName,
    /// [`HostApi::object_pose`].
    ObjectPose,
    /// [`HostApi::path_pose`].
    PathPose,
    /// [`HostApi::joint_names`].
    JointNames,
    /// [`HostApi::joint_limits`].
    JointLimitsOf,
    /// [`HostApi::joint_positions`].
    JointPositions,
    /// [`HostApi::joint_velocities`].
    JointVelocities,
    /// [`HostApi::joint_targets`].
    JointTargets,
    /// [`HostApi::set_joint_targets`].
    SetJointTargets,
    /// [`HostApi::find_frame`].
    FindFrame,
    /// [`HostApi::frame_pose`].
    FramePose,
    /// [`HostApi::frame_jacobian`].
    FrameJacobian,
    /// [`HostApi::frame_jacobian_derivative`].
    FrameJacobianDerivative,
    /// [`HostApi::center_of_mass`].
    CenterOfMassOf,
    /// [`HostApi::inverse_dynamics`].
    InverseDynamics,
    /// [`HostApi::mass_matrix`].
    MassMatrix,
    /// [`HostApi::in_collision`].
    InCollision,
    /// [`HostApi::min_distance`].
    MinDistance,
    /// [`HostApi::motion_valid`].
    MotionValid,
    /// [`HostApi::plan_motion`].
    PlanMotion,
    /// [`HostApi::inverse_kinematics`].
    InverseKinematics,
    /// [`HostApi::set_joint_velocity_targets`].
    SetJointVelocityTargets,
    /// [`HostApi::joint_efforts`].
    JointEfforts,
    /// [`HostApi::record_value`].
    RecordValue,
    /// [`HostApi::depth_image`].
    DepthImage,
    /// [`HostApi::point_cloud`].
    PointCloud,
    /// [`HostApi::proximity`].
    ProximityOf,
    /// [`HostApi::force_torque`].
    ForceTorque,
    /// [`HostApi::draw_lines`].
    DrawLines,
    /// [`HostApi::set_base_pose`].
    SetBasePose,
    /// [`HostApi::share_plan`].
    SharePlan,
    /// [`HostApi::group_clearance`].
    GroupClearance,
    /// [`HostApi::plan_motion_limited`].
    PlanMotionLimited,
}

impl Call {
    /// All of them, in wire order.
    const ALL: [Call; 41] = [
        Call::Time,
        Call::Dt,
        Call::StepIndex,
        Call::Duration,
        Call::ShouldStop,
        Call::RemainingBudget,
        Call::Robots,
        Call::FindObject,
        Call::ObjectName,
        Call::ObjectPose,
        Call::PathPose,
        Call::JointNames,
        Call::JointLimitsOf,
        Call::JointPositions,
        Call::JointVelocities,
        Call::JointTargets,
        Call::SetJointTargets,
        Call::FindFrame,
        Call::FramePose,
        Call::FrameJacobian,
        Call::FrameJacobianDerivative,
        Call::CenterOfMassOf,
        Call::InverseDynamics,
        Call::MassMatrix,
        Call::InCollision,
        Call::MinDistance,
        Call::MotionValid,
        Call::PlanMotion,
        Call::InverseKinematics,
        Call::SetJointVelocityTargets,
        Call::JointEfforts,
        Call::RecordValue,
        Call::DepthImage,
        Call::PointCloud,
        Call::ProximityOf,
        Call::ForceTorque,
        Call::DrawLines,
        Call::SetBasePose,
        Call::SharePlan,
        Call::GroupClearance,
        Call::PlanMotionLimited,
    ];

    /// The call numbered `n`.
    pub fn from_wire(n: u32) -> Option<Call> {
        Call::ALL.get(n as usize).copied()
    }
}

impl HostApi for ProxyHost<'_> {
    fn time(&self) -> f64 {
        self.call(Call::Time, |_| {}, |r| r.get())
    }

    fn dt(&self) -> f64 {
        self.call(Call::Dt, |_| {}, |r| r.get())
    }

    fn step_index(&self) -> u64 {
        self.call(Call::StepIndex, |_| {}, |r| r.get())
    }

    fn duration(&self) -> f64 {
        self.call(Call::Duration, |_| {}, |r| r.get())
    }

    fn should_stop(&self) -> bool {
        self.call(Call::ShouldStop, |_| {}, |r| r.get())
    }

    fn remaining_budget(&self) -> f64 {
        self.call(Call::RemainingBudget, |_| {}, |r| r.get())
    }

    fn robots(&self) -> RVec<RobotId> {
        self.call(Call::Robots, |_| {}, |r| r.get())
    }

    fn find_object(&self, name: RStr<'_>) -> ROption<ObjectRef> {
        self.call(
            Call::FindObject,
            |w| {
                w.put(name.as_str());
            },
            |r| r.get(),
        )
    }

    fn object_name(&self, object: ObjectRef) -> RResult<RString, HostError> {
        self.call(
            Call::ObjectName,
            |w| {
                w.put(&object);
            },
            |r| r.get(),
        )
    }

    fn object_pose(&self, object: ObjectRef, time: f64) -> RResult<Pose, HostError> {
        self.call(
            Call::ObjectPose,
            |w| {
                w.put(&object);
                w.put(&time);
            },
            |r| r.get(),
        )
    }

    fn path_pose(&self, path: ObjectRef, s: f64) -> RResult<Pose, HostError> {
        self.call(
            Call::PathPose,
            |w| {
                w.put(&path);
                w.put(&s);
            },
            |r| r.get(),
        )
    }

    fn joint_names(&self, robot: RobotId) -> RResult<RVec<RString>, HostError> {
        self.call(
            Call::JointNames,
            |w| {
                w.put(&robot);
            },
            |r| r.get(),
        )
    }

    fn joint_limits(&self, robot: RobotId) -> RResult<RVec<JointLimits>, HostError> {
        self.call(
            Call::JointLimitsOf,
            |w| {
                w.put(&robot);
            },
            |r| r.get(),
        )
    }

    fn joint_positions(
        &self,
        robot: RobotId,
        mut out: RSliceMut<'_, f64>,
    ) -> RResult<(), HostError> {
        let out_len = out.len() as u64;
        self.call(
            Call::JointPositions,
            |w| {
                w.put(&robot);
                w.put(&out_len);
            },
            |r| {
                let result = r.get()?;
                let filled: Vec<f64> = r.get()?;
                if filled.len() == out.len() {
                    out.copy_from_slice(&filled);
                }
                Ok(result)
            },
        )
    }

    fn joint_velocities(
        &self,
        robot: RobotId,
        mut out: RSliceMut<'_, f64>,
    ) -> RResult<(), HostError> {
        let out_len = out.len() as u64;
        self.call(
            Call::JointVelocities,
            |w| {
                w.put(&robot);
                w.put(&out_len);
            },
            |r| {
                let result = r.get()?;
                let filled: Vec<f64> = r.get()?;
                if filled.len() == out.len() {
                    out.copy_from_slice(&filled);
                }
                Ok(result)
            },
        )
    }

    fn joint_targets(&self, robot: RobotId, mut out: RSliceMut<'_, f64>) -> RResult<(), HostError> {
        let out_len = out.len() as u64;
        self.call(
            Call::JointTargets,
            |w| {
                w.put(&robot);
                w.put(&out_len);
            },
            |r| {
                let result = r.get()?;
                let filled: Vec<f64> = r.get()?;
                if filled.len() == out.len() {
                    out.copy_from_slice(&filled);
                }
                Ok(result)
            },
        )
    }

    fn set_joint_targets(
        &mut self,
        robot: RobotId,
        targets: RSlice<'_, f64>,
    ) -> RResult<(), HostError> {
        self.call(
            Call::SetJointTargets,
            |w| {
                w.put(&robot);
                w.put(targets.as_slice());
            },
            |r| r.get(),
        )
    }

    fn find_frame(&self, robot: RobotId, link: RStr<'_>) -> RResult<FrameId, HostError> {
        self.call(
            Call::FindFrame,
            |w| {
                w.put(&robot);
                w.put(link.as_str());
            },
            |r| r.get(),
        )
    }

    fn frame_pose(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        q: RSlice<'_, f64>,
    ) -> RResult<Pose, HostError> {
        self.call(
            Call::FramePose,
            |w| {
                w.put(&robot);
                w.put(&frame);
                w.put(q.as_slice());
            },
            |r| r.get(),
        )
    }

    fn frame_jacobian(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        q: RSlice<'_, f64>,
        mut out: RSliceMut<'_, f64>,
    ) -> RResult<(), HostError> {
        let out_len = out.len() as u64;
        self.call(
            Call::FrameJacobian,
            |w| {
                w.put(&robot);
                w.put(&frame);
                w.put(q.as_slice());
                w.put(&out_len);
            },
            |r| {
                let result = r.get()?;
                let filled: Vec<f64> = r.get()?;
                if filled.len() == out.len() {
                    out.copy_from_slice(&filled);
                }
                Ok(result)
            },
        )
    }

    fn frame_jacobian_derivative(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        q: RSlice<'_, f64>,
        qd: RSlice<'_, f64>,
        mut out: RSliceMut<'_, f64>,
    ) -> RResult<(), HostError> {
        let out_len = out.len() as u64;
        self.call(
            Call::FrameJacobianDerivative,
            |w| {
                w.put(&robot);
                w.put(&frame);
                w.put(q.as_slice());
                w.put(qd.as_slice());
                w.put(&out_len);
            },
            |r| {
                let result = r.get()?;
                let filled: Vec<f64> = r.get()?;
                if filled.len() == out.len() {
                    out.copy_from_slice(&filled);
                }
                Ok(result)
            },
        )
    }

    fn center_of_mass(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        mut jacobian: RSliceMut<'_, f64>,
    ) -> RResult<CenterOfMass, HostError> {
        let jacobian_len = jacobian.len() as u64;
        self.call(
            Call::CenterOfMassOf,
            |w| {
                w.put(&robot);
                w.put(q.as_slice());
                w.put(&jacobian_len);
            },
            |r| {
                let result = r.get()?;
                let filled: Vec<f64> = r.get()?;
                if filled.len() == jacobian.len() {
                    jacobian.copy_from_slice(&filled);
                }
                Ok(result)
            },
        )
    }

    fn inverse_dynamics(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        qd: RSlice<'_, f64>,
        qdd: RSlice<'_, f64>,
        mut tau: RSliceMut<'_, f64>,
    ) -> RResult<(), HostError> {
        let tau_len = tau.len() as u64;
        self.call(
            Call::InverseDynamics,
            |w| {
                w.put(&robot);
                w.put(q.as_slice());
                w.put(qd.as_slice());
                w.put(qdd.as_slice());
                w.put(&tau_len);
            },
            |r| {
                let result = r.get()?;
                let filled: Vec<f64> = r.get()?;
                if filled.len() == tau.len() {
                    tau.copy_from_slice(&filled);
                }
                Ok(result)
            },
        )
    }

    fn mass_matrix(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        mut out: RSliceMut<'_, f64>,
    ) -> RResult<(), HostError> {
        let out_len = out.len() as u64;
        self.call(
            Call::MassMatrix,
            |w| {
                w.put(&robot);
                w.put(q.as_slice());
                w.put(&out_len);
            },
            |r| {
                let result = r.get()?;
                let filled: Vec<f64> = r.get()?;
                if filled.len() == out.len() {
                    out.copy_from_slice(&filled);
                }
                Ok(result)
            },
        )
    }

    fn in_collision(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        time: f64,
    ) -> RResult<bool, HostError> {
        self.call(
            Call::InCollision,
            |w| {
                w.put(&robot);
                w.put(q.as_slice());
                w.put(&time);
            },
            |r| r.get(),
        )
    }

    fn min_distance(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        time: f64,
    ) -> RResult<ROption<Proximity>, HostError> {
        self.call(
            Call::MinDistance,
            |w| {
                w.put(&robot);
                w.put(q.as_slice());
                w.put(&time);
            },
            |r| r.get(),
        )
    }

    fn motion_valid(
        &mut self,
        robot: RobotId,
        from: RSlice<'_, f64>,
        to: RSlice<'_, f64>,
        resolution: f64,
        time: f64,
    ) -> RResult<bool, HostError> {
        self.call(
            Call::MotionValid,
            |w| {
                w.put(&robot);
                w.put(from.as_slice());
                w.put(to.as_slice());
                w.put(&resolution);
                w.put(&time);
            },
            |r| r.get(),
        )
    }

    fn plan_motion(
        &mut self,
        robot: RobotId,
        start: RSlice<'_, f64>,
        goal: RSlice<'_, f64>,
        settings: MotionPlanSettings,
    ) -> RResult<PlannedPath, HostError> {
        self.call(
            Call::PlanMotion,
            |w| {
                w.put(&robot);
                w.put(start.as_slice());
                w.put(goal.as_slice());
                w.put(&settings);
            },
            |r| r.get(),
        )
    }

    fn inverse_kinematics(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        request: IkRequest,
        q0: RSlice<'_, f64>,
    ) -> RResult<IkReply, HostError> {
        self.call(
            Call::InverseKinematics,
            |w| {
                w.put(&robot);
                w.put(&frame);
                w.put(&request);
                w.put(q0.as_slice());
            },
            |r| r.get(),
        )
    }

    fn set_joint_velocity_targets(
        &mut self,
        robot: RobotId,
        targets: RSlice<'_, f64>,
    ) -> RResult<(), HostError> {
        self.call(
            Call::SetJointVelocityTargets,
            |w| {
                w.put(&robot);
                w.put(targets.as_slice());
            },
            |r| r.get(),
        )
    }

    fn joint_efforts(&self, robot: RobotId, mut out: RSliceMut<'_, f64>) -> RResult<(), HostError> {
        let out_len = out.len() as u64;
        self.call(
            Call::JointEfforts,
            |w| {
                w.put(&robot);
                w.put(&out_len);
            },
            |r| {
                let result = r.get()?;
                let filled: Vec<f64> = r.get()?;
                if filled.len() == out.len() {
                    out.copy_from_slice(&filled);
                }
                Ok(result)
            },
        )
    }

    fn record_value(&mut self, name: RStr<'_>, value: f64) -> RResult<(), HostError> {
        self.call(
            Call::RecordValue,
            |w| {
                w.put(name.as_str());
                w.put(&value);
            },
            |r| r.get(),
        )
    }

    fn depth_image(
        &mut self,
        sensor: RStr<'_>,
        out: &mut RVec<f32>,
    ) -> RResult<ImageSize, HostError> {
        self.call(
            Call::DepthImage,
            |w| {
                w.put(sensor.as_str());
            },
            |r| {
                let result = r.get()?;
                *out = r.get()?;
                Ok(result)
            },
        )
    }

    fn point_cloud(&mut self, sensor: RStr<'_>, out: &mut RVec<f64>) -> RResult<u32, HostError> {
        self.call(
            Call::PointCloud,
            |w| {
                w.put(sensor.as_str());
            },
            |r| {
                let result = r.get()?;
                *out = r.get()?;
                Ok(result)
            },
        )
    }

    fn proximity(&mut self, sensor: RStr<'_>) -> RResult<ROption<SensorDetection>, HostError> {
        self.call(
            Call::ProximityOf,
            |w| {
                w.put(sensor.as_str());
            },
            |r| r.get(),
        )
    }

    fn force_torque(&mut self, sensor: RStr<'_>) -> RResult<Wrench, HostError> {
        self.call(
            Call::ForceTorque,
            |w| {
                w.put(sensor.as_str());
            },
            |r| r.get(),
        )
    }

    fn draw_lines(
        &mut self,
        name: RStr<'_>,
        segments: RSlice<'_, f64>,
        rgb: Rgb,
    ) -> RResult<(), HostError> {
        self.call(
            Call::DrawLines,
            |w| {
                w.put(name.as_str());
                w.put(segments.as_slice());
                w.put(&rgb);
            },
            |r| r.get(),
        )
    }

    fn set_base_pose(&mut self, robot: RobotId, pose: Pose) -> RResult<(), HostError> {
        self.call(
            Call::SetBasePose,
            |w| {
                w.put(&robot);
                w.put(&pose);
            },
            |r| r.get(),
        )
    }

    fn share_plan(
        &mut self,
        robot: RobotId,
        times: RSlice<'_, f64>,
        positions: RSlice<'_, f64>,
    ) -> RResult<(), HostError> {
        self.call(
            Call::SharePlan,
            |w| {
                w.put(&robot);
                w.put(times.as_slice());
                w.put(positions.as_slice());
            },
            |r| r.get(),
        )
    }

    fn group_clearance(
        &mut self,
        robots: RSlice<'_, RobotId>,
        q: RSlice<'_, f64>,
        time: f64,
    ) -> RResult<f64, HostError> {
        self.call(
            Call::GroupClearance,
            |w| {
                w.put(robots.as_slice());
                w.put(q.as_slice());
                w.put(&time);
            },
            |r| r.get(),
        )
    }

    fn plan_motion_limited(
        &mut self,
        robot: RobotId,
        start: RSlice<'_, f64>,
        goal: RSlice<'_, f64>,
        settings: MotionPlanSettings,
        max_iterations: u64,
    ) -> RResult<LimitedPlan, HostError> {
        self.call(
            Call::PlanMotionLimited,
            |w| {
                w.put(&robot);
                w.put(start.as_slice());
                w.put(goal.as_slice());
                w.put(&settings);
                w.put(&max_iterations);
            },
            |r| r.get(),
        )
    }
}

/// Answers host call `call`, its arguments in `r`, on `host`; writes the
/// reply into `w`.
pub fn serve(
    host: &mut dyn HostApi,
    call: Call,
    r: &mut Reader<'_>,
    w: &mut Writer<'_>,
) -> Result<(), Malformed> {
    match call {
        Call::Time => {
            let result = host.time();
            w.put(&result);
        }
        Call::Dt => {
            let result = host.dt();
            w.put(&result);
        }
        Call::StepIndex => {
            let result = host.step_index();
            w.put(&result);
        }
        Call::Duration => {
            let result = host.duration();
            w.put(&result);
        }
        Call::ShouldStop => {
            let result = host.should_stop();
            w.put(&result);
        }
        Call::RemainingBudget => {
            let result = host.remaining_budget();
            w.put(&result);
        }
        Call::Robots => {
            let result = host.robots();
            w.put(&result);
        }
        Call::FindObject => {
            let name: String = r.get()?;
            let result = host.find_object(name.as_str().into());
            w.put(&result);
        }
        Call::ObjectName => {
            let object: ObjectRef = r.get()?;
            let result = host.object_name(object);
            w.put(&result);
        }
        Call::ObjectPose => {
            let object: ObjectRef = r.get()?;
            let time: f64 = r.get()?;
            let result = host.object_pose(object, time);
            w.put(&result);
        }
        Call::PathPose => {
            let path: ObjectRef = r.get()?;
            let s: f64 = r.get()?;
            let result = host.path_pose(path, s);
            w.put(&result);
        }
        Call::JointNames => {
            let robot: RobotId = r.get()?;
            let result = host.joint_names(robot);
            w.put(&result);
        }
        Call::JointLimitsOf => {
            let robot: RobotId = r.get()?;
            let result = host.joint_limits(robot);
            w.put(&result);
        }
        Call::JointPositions => {
            let robot: RobotId = r.get()?;
            let mut out = out_buffer(r)?;
            let result = host.joint_positions(robot, out.as_mut_slice().into());
            w.put(&result).put(&out);
        }
        Call::JointVelocities => {
            let robot: RobotId = r.get()?;
            let mut out = out_buffer(r)?;
            let result = host.joint_velocities(robot, out.as_mut_slice().into());
            w.put(&result).put(&out);
        }
        Call::JointTargets => {
            let robot: RobotId = r.get()?;
            let mut out = out_buffer(r)?;
            let result = host.joint_targets(robot, out.as_mut_slice().into());
            w.put(&result).put(&out);
        }
        Call::SetJointTargets => {
            let robot: RobotId = r.get()?;
            let targets: Vec<f64> = r.get()?;
            let result = host.set_joint_targets(robot, targets.as_slice().into());
            w.put(&result);
        }
        Call::FindFrame => {
            let robot: RobotId = r.get()?;
            let link: String = r.get()?;
            let result = host.find_frame(robot, link.as_str().into());
            w.put(&result);
        }
        Call::FramePose => {
            let robot: RobotId = r.get()?;
            let frame: FrameId = r.get()?;
            let q: Vec<f64> = r.get()?;
            let result = host.frame_pose(robot, frame, q.as_slice().into());
            w.put(&result);
        }
        Call::FrameJacobian => {
            let robot: RobotId = r.get()?;
            let frame: FrameId = r.get()?;
            let q: Vec<f64> = r.get()?;
            let mut out = out_buffer(r)?;
            let result =
                host.frame_jacobian(robot, frame, q.as_slice().into(), out.as_mut_slice().into());
            w.put(&result).put(&out);
        }
        Call::FrameJacobianDerivative => {
            let robot: RobotId = r.get()?;
            let frame: FrameId = r.get()?;
            let q: Vec<f64> = r.get()?;
            let qd: Vec<f64> = r.get()?;
            let mut out = out_buffer(r)?;
            let result = host.frame_jacobian_derivative(
                robot,
                frame,
                q.as_slice().into(),
                qd.as_slice().into(),
                out.as_mut_slice().into(),
            );
            w.put(&result).put(&out);
        }
        Call::CenterOfMassOf => {
            let robot: RobotId = r.get()?;
            let q: Vec<f64> = r.get()?;
            let mut jacobian = out_buffer(r)?;
            let result =
                host.center_of_mass(robot, q.as_slice().into(), jacobian.as_mut_slice().into());
            w.put(&result).put(&jacobian);
        }
        Call::InverseDynamics => {
            let robot: RobotId = r.get()?;
            let q: Vec<f64> = r.get()?;
            let qd: Vec<f64> = r.get()?;
            let qdd: Vec<f64> = r.get()?;
            let mut tau = out_buffer(r)?;
            let result = host.inverse_dynamics(
                robot,
                q.as_slice().into(),
                qd.as_slice().into(),
                qdd.as_slice().into(),
                tau.as_mut_slice().into(),
            );
            w.put(&result).put(&tau);
        }
        Call::MassMatrix => {
            let robot: RobotId = r.get()?;
            let q: Vec<f64> = r.get()?;
            let mut out = out_buffer(r)?;
            let result = host.mass_matrix(robot, q.as_slice().into(), out.as_mut_slice().into());
            w.put(&result).put(&out);
        }
        Call::InCollision => {
            let robot: RobotId = r.get()?;
            let q: Vec<f64> = r.get()?;
            let time: f64 = r.get()?;
            let result = host.in_collision(robot, q.as_slice().into(), time);
            w.put(&result);
        }
        Call::MinDistance => {
            let robot: RobotId = r.get()?;
            let q: Vec<f64> = r.get()?;
            let time: f64 = r.get()?;
            let result = host.min_distance(robot, q.as_slice().into(), time);
            w.put(&result);
        }
        Call::MotionValid => {
            let robot: RobotId = r.get()?;
            let from: Vec<f64> = r.get()?;
            let to: Vec<f64> = r.get()?;
            let resolution: f64 = r.get()?;
            let time: f64 = r.get()?;
            let result = host.motion_valid(
                robot,
                from.as_slice().into(),
                to.as_slice().into(),
                resolution,
                time,
            );
            w.put(&result);
        }
        Call::PlanMotion => {
            let robot: RobotId = r.get()?;
            let start: Vec<f64> = r.get()?;
            let goal: Vec<f64> = r.get()?;
            let settings: MotionPlanSettings = r.get()?;
            let result = host.plan_motion(
                robot,
                start.as_slice().into(),
                goal.as_slice().into(),
                settings,
            );
            w.put(&result);
        }
        Call::InverseKinematics => {
            let robot: RobotId = r.get()?;
            let frame: FrameId = r.get()?;
            let request: IkRequest = r.get()?;
            let q0: Vec<f64> = r.get()?;
            let result = host.inverse_kinematics(robot, frame, request, q0.as_slice().into());
            w.put(&result);
        }
        Call::SetJointVelocityTargets => {
            let robot: RobotId = r.get()?;
            let targets: Vec<f64> = r.get()?;
            let result = host.set_joint_velocity_targets(robot, targets.as_slice().into());
            w.put(&result);
        }
        Call::JointEfforts => {
            let robot: RobotId = r.get()?;
            let mut out = out_buffer(r)?;
            let result = host.joint_efforts(robot, out.as_mut_slice().into());
            w.put(&result).put(&out);
        }
        Call::RecordValue => {
            let name: String = r.get()?;
            let value: f64 = r.get()?;
            let result = host.record_value(name.as_str().into(), value);
            w.put(&result);
        }
        Call::DepthImage => {
            let sensor: String = r.get()?;
            let mut out = RVec::<f32>::new();
            let result = host.depth_image(sensor.as_str().into(), &mut out);
            w.put(&result).put(&out);
        }
        Call::PointCloud => {
            let sensor: String = r.get()?;
            let mut out = RVec::<f64>::new();
            let result = host.point_cloud(sensor.as_str().into(), &mut out);
            w.put(&result).put(&out);
        }
        Call::ProximityOf => {
            let sensor: String = r.get()?;
            let result = host.proximity(sensor.as_str().into());
            w.put(&result);
        }
        Call::ForceTorque => {
            let sensor: String = r.get()?;
            let result = host.force_torque(sensor.as_str().into());
            w.put(&result);
        }
        Call::DrawLines => {
            let name: String = r.get()?;
            let segments: Vec<f64> = r.get()?;
            let rgb: Rgb = r.get()?;
            let result = host.draw_lines(name.as_str().into(), segments.as_slice().into(), rgb);
            w.put(&result);
        }
        Call::SetBasePose => {
            let robot: RobotId = r.get()?;
            let pose: Pose = r.get()?;
            let result = host.set_base_pose(robot, pose);
            w.put(&result);
        }
        Call::SharePlan => {
            let robot: RobotId = r.get()?;
            let times: Vec<f64> = r.get()?;
            let positions: Vec<f64> = r.get()?;
            let result =
                host.share_plan(robot, times.as_slice().into(), positions.as_slice().into());
            w.put(&result);
        }
        Call::GroupClearance => {
            let robots: Vec<RobotId> = r.get()?;
            let q: Vec<f64> = r.get()?;
            let time: f64 = r.get()?;
            let result = host.group_clearance(robots.as_slice().into(), q.as_slice().into(), time);
            w.put(&result);
        }
        Call::PlanMotionLimited => {
            let robot: RobotId = r.get()?;
            let start: Vec<f64> = r.get()?;
            let goal: Vec<f64> = r.get()?;
            let settings: MotionPlanSettings = r.get()?;
            let max_iterations: u64 = r.get()?;
            let result = host.plan_motion_limited(
                robot,
                start.as_slice().into(),
                goal.as_slice().into(),
                settings,
                max_iterations,
            );
            w.put(&result);
        }
    }
    Ok(())
}

/// A buffer of the length the plugin's slice has, for the host to fill
/// (refused beyond what one reply can carry).
fn out_buffer(r: &mut Reader<'_>) -> Result<Vec<f64>, Malformed> {
    let len = r.get::<u64>()? as usize;
    if len > super::channel::CAPACITY / 8 {
        return Err(Malformed);
    }
    Ok(vec![0.0; len])
}
