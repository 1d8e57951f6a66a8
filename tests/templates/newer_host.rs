//! A minimal host, built by `tests/tests/out_of_tree.rs` against an
//! extended copy of gantry-plugin-api (0.1.1: a host call, a lifecycle
//! message and a root-module function appended after the
//! `last_prefix_field` markers). It loads a plugin built against the older
//! API, sends it every message, and prints what happened: a plugin built
//! before the API grew must keep loading and running.

use abi_stable::library::lib_header_from_path;
use abi_stable::sabi_trait::TD_Opaque;
use abi_stable::sabi_types::RMut;
use abi_stable::std_types::{RErr, RNone, ROption, RResult, RSlice, RSliceMut, RStr, RString, RVec};
use gantry_plugin_api::abi::{
    Budget, CenterOfMass, DepthCameraInfo, FrameId, HostApi, HostApi_TO, HostError, HostErrorKind, InstanceConfig, JointLimits, ObjectRef,
    IkReply, IkRequest, ImageSize, LimitedPlan, MotionPlanSettings, Param, PlannedPath, Pose, Proximity, Rgb, RobotId, SensorDetection, Wrench,
};

/// A host with no robots and no objects.
struct EmptyHost;

fn none<T>() -> RResult<T, HostError> {
    RErr(HostError {
        kind: HostErrorKind::UnknownObject,
        message: "the mini host has no objects".into(),
    })
}

impl HostApi for EmptyHost {
    fn time(&self) -> f64 {
        0.0
    }
    fn dt(&self) -> f64 {
        0.01
    }
    fn step_index(&self) -> u64 {
        0
    }
    fn duration(&self) -> f64 {
        1.0
    }
    fn should_stop(&self) -> bool {
        false
    }
    fn remaining_budget(&self) -> f64 {
        1.0
    }
    fn robots(&self) -> RVec<RobotId> {
        RVec::new()
    }
    fn find_object(&self, _: RStr<'_>) -> ROption<ObjectRef> {
        RNone
    }
    fn object_name(&self, _: ObjectRef) -> RResult<RString, HostError> {
        none()
    }
    fn object_pose(&self, _: ObjectRef, _: f64) -> RResult<Pose, HostError> {
        none()
    }
    fn path_pose(&self, _: ObjectRef, _: f64) -> RResult<Pose, HostError> {
        none()
    }
    fn joint_names(&self, _: RobotId) -> RResult<RVec<RString>, HostError> {
        none()
    }
    fn joint_limits(&self, _: RobotId) -> RResult<RVec<JointLimits>, HostError> {
        none()
    }
    fn joint_positions(&self, _: RobotId, _: RSliceMut<'_, f64>) -> RResult<(), HostError> {
        none()
    }
    fn joint_velocities(&self, _: RobotId, _: RSliceMut<'_, f64>) -> RResult<(), HostError> {
        none()
    }
    fn joint_targets(&self, _: RobotId, _: RSliceMut<'_, f64>) -> RResult<(), HostError> {
        none()
    }
    fn set_joint_targets(&mut self, _: RobotId, _: RSlice<'_, f64>) -> RResult<(), HostError> {
        none()
    }
    fn find_frame(&self, _: RobotId, _: RStr<'_>) -> RResult<FrameId, HostError> {
        none()
    }
    fn frame_pose(&mut self, _: RobotId, _: FrameId, _: RSlice<'_, f64>) -> RResult<Pose, HostError> {
        none()
    }
    fn frame_jacobian(&mut self, _: RobotId, _: FrameId, _: RSlice<'_, f64>, _: RSliceMut<'_, f64>) -> RResult<(), HostError> {
        none()
    }
    fn frame_jacobian_derivative(
        &mut self,
        _: RobotId,
        _: FrameId,
        _: RSlice<'_, f64>,
        _: RSlice<'_, f64>,
        _: RSliceMut<'_, f64>,
    ) -> RResult<(), HostError> {
        none()
    }
    fn center_of_mass(&mut self, _: RobotId, _: RSlice<'_, f64>, _: RSliceMut<'_, f64>) -> RResult<CenterOfMass, HostError> {
        none()
    }
    fn inverse_dynamics(
        &mut self,
        _: RobotId,
        _: RSlice<'_, f64>,
        _: RSlice<'_, f64>,
        _: RSlice<'_, f64>,
        _: RSliceMut<'_, f64>,
    ) -> RResult<(), HostError> {
        none()
    }
    fn mass_matrix(&mut self, _: RobotId, _: RSlice<'_, f64>, _: RSliceMut<'_, f64>) -> RResult<(), HostError> {
        none()
    }
    fn in_collision(&mut self, _: RobotId, _: RSlice<'_, f64>, _: f64) -> RResult<bool, HostError> {
        none()
    }
    fn min_distance(&mut self, _: RobotId, _: RSlice<'_, f64>, _: f64) -> RResult<ROption<Proximity>, HostError> {
        none()
    }
    fn motion_valid(&mut self, _: RobotId, _: RSlice<'_, f64>, _: RSlice<'_, f64>, _: f64, _: f64) -> RResult<bool, HostError> {
        none()
    }
    fn plan_motion(&mut self, _: RobotId, _: RSlice<'_, f64>, _: RSlice<'_, f64>, _: MotionPlanSettings) -> RResult<PlannedPath, HostError> {
        none()
    }
    fn inverse_kinematics(&mut self, _: RobotId, _: FrameId, _: IkRequest, _: RSlice<'_, f64>) -> RResult<IkReply, HostError> {
        none()
    }
    fn set_joint_velocity_targets(&mut self, _: RobotId, _: RSlice<'_, f64>) -> RResult<(), HostError> {
        none()
    }
    fn joint_efforts(&self, _: RobotId, _: RSliceMut<'_, f64>) -> RResult<(), HostError> {
        none()
    }
    fn record_value(&mut self, _: RStr<'_>, _: f64) -> RResult<(), HostError> {
        none()
    }
    fn depth_image(&mut self, _: RStr<'_>, _: &mut RVec<f32>) -> RResult<ImageSize, HostError> {
        none()
    }
    fn point_cloud(&mut self, _: RStr<'_>, _: &mut RVec<f64>) -> RResult<u32, HostError> {
        none()
    }
    fn proximity(&mut self, _: RStr<'_>) -> RResult<ROption<SensorDetection>, HostError> {
        none()
    }
    fn force_torque(&mut self, _: RStr<'_>) -> RResult<Wrench, HostError> {
        none()
    }
    fn draw_lines(&mut self, _: RStr<'_>, _: RSlice<'_, f64>, _: Rgb) -> RResult<(), HostError> {
        none()
    }
    fn set_base_pose(&mut self, _: RobotId, _: Pose) -> RResult<(), HostError> {
        none()
    }
    fn share_plan(&mut self, _: RobotId, _: RSlice<'_, f64>, _: RSlice<'_, f64>) -> RResult<(), HostError> {
        none()
    }
    fn group_clearance(&mut self, _: RSlice<'_, RobotId>, _: RSlice<'_, f64>, _: f64) -> RResult<f64, HostError> {
        none()
    }
    fn plan_motion_limited(&mut self, _: RobotId, _: RSlice<'_, f64>, _: RSlice<'_, f64>, _: MotionPlanSettings, _: u64) -> RResult<LimitedPlan, HostError> {
        none()
    }
    fn motion_clear(&mut self, _: RobotId, _: RSlice<'_, f64>, _: RSlice<'_, f64>, _: f64, _: f64) -> RResult<bool, HostError> {
        none()
    }
    fn set_joint_trajectory_point(&mut self, _: RobotId, _: RSlice<'_, f64>, _: RSlice<'_, f64>, _: RSlice<'_, f64>) -> RResult<(), HostError> {
        none()
    }
    fn contact_wrench(&mut self, _: RobotId, _: FrameId) -> RResult<Wrench, HostError> {
        none()
    }
    fn center_of_pressure(&mut self, _: RobotId) -> RResult<ROption<[f64; 3]>, HostError> {
        none()
    }
    fn depth_camera(&mut self, _: RStr<'_>) -> RResult<DepthCameraInfo, HostError> {
        none()
    }
    fn collision_spheres(&mut self, _: RobotId, _: RSlice<'_, f64>, _: &mut RVec<f64>) -> RResult<u32, HostError> {
        none()
    }
    fn draw_voxels(&mut self, _: RStr<'_>, _: RSlice<'_, f64>, _: f64, _: Rgb) -> RResult<(), HostError> {
        none()
    }
    fn external_wrench(&mut self, _: RobotId) -> RResult<Wrench, HostError> {
        none()
    }
    fn added_later(&self) -> u32 {
        7
    }
}

fn main() {
    let path = std::env::args().nth(1).expect("usage: newer-host LIBRARY");
    let header = lib_header_from_path(path.as_ref()).expect("the library opens");
    let module = match gantry_plugin_api::host::init_plugin_module(header) {
        Ok(module) => module,
        Err(e) => {
            println!("refused: {e}");
            std::process::exit(1);
        }
    };
    let info = (module.info())().unwrap();
    let parameters = info
        .parameters
        .iter()
        .map(|s| Param {
            name: s.name.clone(),
            value: s.default.clone(),
        })
        .collect();
    let config = InstanceConfig {
        instance_name: "old".into(),
        seed: 1,
        parameters,
    };
    let mut instance = (module.create())(config).unwrap();
    let mut host = EmptyHost;
    macro_rules! host {
        () => {
            HostApi_TO::from_ptr(RMut::new(&mut host), TD_Opaque)
        };
    }
    instance.scene_loaded(host!()).unwrap();
    let outcome = instance.start(host!(), Budget { seconds: 1.0 }).unwrap();
    for _ in 0..3 {
        instance.step(host!()).unwrap();
    }
    let added_message = instance.added_message();
    let report = instance.end(host!()).unwrap();
    instance.cleanup().unwrap();
    println!(
        "loaded {} built against {}; start {}; added_message {}; added_function present {}; report {}",
        info.name,
        info.api_version,
        outcome.status.as_str(),
        added_message,
        module.added_function().is_some(),
        report
    );
}
