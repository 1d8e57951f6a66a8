//! Every host call, both ways, from one table: the child's [`ProxyHost`]
//! implements [`HostApi`] by sending each call to the host, and [`serve`]
//! answers it there with the real host context. Each argument is of a kind
//! that says how it crosses: `plain` values as they are, `text` and
//! `slice`s (`ids` for robots) by value, `out` slices the host fills as
//! their length (they come back filled), `grow` vectors the host fills from
//! empty.

use abi_stable::std_types::{ROption, RResult, RSlice, RSliceMut, RStr, RString, RVec};
use gantry_plugin_api::abi::{
    CenterOfMass, DepthCameraInfo, FrameId, HostApi, HostError, IkReply, IkRequest, ImageSize,
    JointLimits, LimitedPlan, MotionPlanSettings, ObjectRef, PlannedPath, Pose, Proximity, Rgb,
    RobotId, SensorDetection, Wrench,
};

use super::child::ProxyHost;
use super::wire::{Malformed, Reader, Writer};

/// The Rust type of an argument of a kind.
macro_rules! arg_type {
    ([plain $ty:ty]) => { $ty };
    ([text]) => { RStr<'_> };
    ([slice]) => { RSlice<'_, f64> };
    ([ids]) => { RSlice<'_, RobotId> };
    ([out]) => { RSliceMut<'_, f64> };
    ([grow $ty:ty]) => { &mut RVec<$ty> };
}

/// Child side: what an argument sends.
macro_rules! put {
    ([plain] $w:ident $x:ident) => {
        $w.put(&$x);
    };
    ([text] $w:ident $x:ident) => {
        $w.put($x.as_str());
    };
    ([slice] $w:ident $x:ident) => {
        $w.put($x.as_slice());
    };
    ([ids] $w:ident $x:ident) => {
        $w.put($x.as_slice());
    };
    ([out] $w:ident $x:ident) => {
        $w.put(&($x.len() as u64));
    };
    ([grow] $w:ident $x:ident) => {};
}

/// Child side: what comes back into an argument.
macro_rules! fill {
    ([out] $r:ident $x:ident) => {
        let filled: Vec<f64> = $r.get()?;
        if filled.len() == $x.len() {
            $x.copy_from_slice(&filled);
        }
    };
    ([grow] $r:ident $x:ident) => {
        *$x = $r.get()?;
    };
    ([$other:ident] $r:ident $x:ident) => {};
}

/// Host side: an argument read back (an `out` slice as a zeroed buffer).
macro_rules! take {
    ([plain $ty:ty] $r:ident) => {
        $r.get::<$ty>()?
    };
    ([text] $r:ident) => {
        $r.get::<String>()?
    };
    ([slice] $r:ident) => {
        $r.get::<Vec<f64>>()?
    };
    ([ids] $r:ident) => {
        $r.get::<Vec<RobotId>>()?
    };
    ([out] $r:ident) => {
        out_buffer($r)?
    };
    ([grow $ty:ty] $r:ident) => {
        RVec::<$ty>::new()
    };
}

/// Host side: an argument as the call takes it.
macro_rules! pass {
    ([plain] $x:ident) => {
        $x
    };
    ([text] $x:ident) => {
        $x.as_str().into()
    };
    ([slice] $x:ident) => {
        $x.as_slice().into()
    };
    ([ids] $x:ident) => {
        $x.as_slice().into()
    };
    ([out] $x:ident) => {
        $x.as_mut_slice().into()
    };
    ([grow] $x:ident) => {
        &mut $x
    };
}

/// Host side: what an argument sends back after the call.
macro_rules! give {
    ([out] $w:ident $x:ident) => {
        $w.put(&$x);
    };
    ([grow] $w:ident $x:ident) => {
        $w.put(&$x);
    };
    ([$other:ident] $w:ident $x:ident) => {};
}

/// One proxy method, `&self` (`ref`) or `&mut self` (`mut`).
macro_rules! proxy {
    (ref $name:ident $method:ident($($arg:ident: [$kind:ident $($ty:ty)?]),*) -> $ret:ty) => {
        // A call without arguments leaves `w` unused; `mut` is for `out`.
        #[allow(unused_mut, unused_variables)]
        fn $method(&self, $(mut $arg: arg_type!([$kind $($ty)?])),*) -> $ret {
            self.request(Call::$name, |w| { $(put!([$kind] w $arg);)* });
            self.reply(|r| {
                let result = r.get()?;
                $(fill!([$kind] r $arg);)*
                Ok(result)
            })
        }
    };
    (mut $name:ident $method:ident($($arg:ident: [$kind:ident $($ty:ty)?]),*) -> $ret:ty) => {
        #[allow(unused_mut, unused_variables)]
        fn $method(&mut self, $(mut $arg: arg_type!([$kind $($ty)?])),*) -> $ret {
            self.request(Call::$name, |w| { $(put!([$kind] w $arg);)* });
            self.reply(|r| {
                let result = r.get()?;
                $(fill!([$kind] r $arg);)*
                Ok(result)
            })
        }
    };
}

/// The call table: the wire numbers, the proxy and the server.
macro_rules! host_calls {
    ($($name:ident => $receiver:ident $method:ident($($arg:ident: [$kind:ident $($ty:ty)?]),*) -> $ret:ty;)*) => {
        /// The host calls, by number on the wire.
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        #[repr(u32)]
        pub enum Call {
            $(
                #[doc = concat!("[`HostApi::", stringify!($method), "`].")]
                $name,
            )*
        }

        impl Call {
            /// All of them, in wire order.
            const ALL: &[Call] = &[$(Call::$name),*];

            /// The call numbered `n`.
            pub fn from_wire(n: u32) -> Option<Call> {
                Call::ALL.get(n as usize).copied()
            }
        }

        impl HostApi for ProxyHost<'_> {
            $(proxy!($receiver $name $method($($arg: [$kind $($ty)?]),*) -> $ret);)*
        }

        /// Answers host call `call`, its arguments in `r`, on `host`;
        /// writes the reply into `w`.
        pub fn serve(
            host: &mut dyn HostApi,
            call: Call,
            r: &mut Reader<'_>,
            w: &mut Writer<'_>,
        ) -> Result<(), Malformed> {
            match call {
                $(Call::$name => {
                    $(#[allow(unused_mut)] let mut $arg = take!([$kind $($ty)?] r);)*
                    let result = host.$method($(pass!([$kind] $arg)),*);
                    w.put(&result);
                    $(give!([$kind] w $arg);)*
                })*
            }
            Ok(())
        }
    };
}

host_calls! {
    Time => ref time() -> f64;
    Dt => ref dt() -> f64;
    StepIndex => ref step_index() -> u64;
    Duration => ref duration() -> f64;
    ShouldStop => ref should_stop() -> bool;
    RemainingBudget => ref remaining_budget() -> f64;
    Robots => ref robots() -> RVec<RobotId>;
    FindObject => ref find_object(name: [text]) -> ROption<ObjectRef>;
    ObjectName => ref object_name(object: [plain ObjectRef]) -> RResult<RString, HostError>;
    ObjectPose => ref object_pose(object: [plain ObjectRef], time: [plain f64]) -> RResult<Pose, HostError>;
    PathPose => ref path_pose(path: [plain ObjectRef], s: [plain f64]) -> RResult<Pose, HostError>;
    JointNames => ref joint_names(robot: [plain RobotId]) -> RResult<RVec<RString>, HostError>;
    JointLimitsOf => ref joint_limits(robot: [plain RobotId]) -> RResult<RVec<JointLimits>, HostError>;
    JointPositions => ref joint_positions(robot: [plain RobotId], out: [out]) -> RResult<(), HostError>;
    JointVelocities => ref joint_velocities(robot: [plain RobotId], out: [out]) -> RResult<(), HostError>;
    JointTargets => ref joint_targets(robot: [plain RobotId], out: [out]) -> RResult<(), HostError>;
    SetJointTargets => mut set_joint_targets(robot: [plain RobotId], targets: [slice]) -> RResult<(), HostError>;
    FindFrame => ref find_frame(robot: [plain RobotId], link: [text]) -> RResult<FrameId, HostError>;
    FramePose => mut frame_pose(robot: [plain RobotId], frame: [plain FrameId], q: [slice]) -> RResult<Pose, HostError>;
    FrameJacobian => mut frame_jacobian(robot: [plain RobotId], frame: [plain FrameId], q: [slice], out: [out]) -> RResult<(), HostError>;
    FrameJacobianDerivative => mut frame_jacobian_derivative(robot: [plain RobotId], frame: [plain FrameId], q: [slice], qd: [slice], out: [out]) -> RResult<(), HostError>;
    CenterOfMassOf => mut center_of_mass(robot: [plain RobotId], q: [slice], jacobian: [out]) -> RResult<CenterOfMass, HostError>;
    InverseDynamics => mut inverse_dynamics(robot: [plain RobotId], q: [slice], qd: [slice], qdd: [slice], tau: [out]) -> RResult<(), HostError>;
    MassMatrix => mut mass_matrix(robot: [plain RobotId], q: [slice], out: [out]) -> RResult<(), HostError>;
    InCollision => mut in_collision(robot: [plain RobotId], q: [slice], time: [plain f64]) -> RResult<bool, HostError>;
    MinDistance => mut min_distance(robot: [plain RobotId], q: [slice], time: [plain f64]) -> RResult<ROption<Proximity>, HostError>;
    MotionValid => mut motion_valid(robot: [plain RobotId], from: [slice], to: [slice], resolution: [plain f64], time: [plain f64]) -> RResult<bool, HostError>;
    PlanMotion => mut plan_motion(robot: [plain RobotId], start: [slice], goal: [slice], settings: [plain MotionPlanSettings]) -> RResult<PlannedPath, HostError>;
    InverseKinematics => mut inverse_kinematics(robot: [plain RobotId], frame: [plain FrameId], request: [plain IkRequest], q0: [slice]) -> RResult<IkReply, HostError>;
    SetJointVelocityTargets => mut set_joint_velocity_targets(robot: [plain RobotId], targets: [slice]) -> RResult<(), HostError>;
    JointEfforts => ref joint_efforts(robot: [plain RobotId], out: [out]) -> RResult<(), HostError>;
    RecordValue => mut record_value(name: [text], value: [plain f64]) -> RResult<(), HostError>;
    DepthImage => mut depth_image(sensor: [text], out: [grow f32]) -> RResult<ImageSize, HostError>;
    PointCloud => mut point_cloud(sensor: [text], out: [grow f64]) -> RResult<u32, HostError>;
    ProximityOf => mut proximity(sensor: [text]) -> RResult<ROption<SensorDetection>, HostError>;
    ForceTorque => mut force_torque(sensor: [text]) -> RResult<Wrench, HostError>;
    DrawLines => mut draw_lines(name: [text], segments: [slice], rgb: [plain Rgb]) -> RResult<(), HostError>;
    SetBasePose => mut set_base_pose(robot: [plain RobotId], pose: [plain Pose]) -> RResult<(), HostError>;
    SharePlan => mut share_plan(robot: [plain RobotId], times: [slice], positions: [slice]) -> RResult<(), HostError>;
    GroupClearance => mut group_clearance(robots: [ids], q: [slice], time: [plain f64]) -> RResult<f64, HostError>;
    PlanMotionLimited => mut plan_motion_limited(robot: [plain RobotId], start: [slice], goal: [slice], settings: [plain MotionPlanSettings], max_iterations: [plain u64]) -> RResult<LimitedPlan, HostError>;
    MotionClear => mut motion_clear(robot: [plain RobotId], from: [slice], to: [slice], margin: [plain f64], time: [plain f64]) -> RResult<bool, HostError>;
    SetJointTrajectoryPoint => mut set_joint_trajectory_point(robot: [plain RobotId], q: [slice], qd: [slice], tau: [slice]) -> RResult<(), HostError>;
    ContactWrench => mut contact_wrench(robot: [plain RobotId], frame: [plain FrameId]) -> RResult<Wrench, HostError>;
    CenterOfPressure => mut center_of_pressure(robot: [plain RobotId]) -> RResult<ROption<[f64; 3]>, HostError>;
    DepthCameraOf => mut depth_camera(sensor: [text]) -> RResult<DepthCameraInfo, HostError>;
    CollisionSpheres => mut collision_spheres(robot: [plain RobotId], q: [slice], out: [grow f64]) -> RResult<u32, HostError>;
    DrawVoxels => mut draw_voxels(name: [text], centres: [slice], size: [plain f64], rgb: [plain Rgb]) -> RResult<(), HostError>;
    ExternalWrench => mut external_wrench(robot: [plain RobotId]) -> RResult<Wrench, HostError>;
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
