//! The host side of [`HostApi`]: what a plugin instance may read and do
//! during one message.

use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use abi_stable::std_types::{RErr, ROk, ROption, RResult, RSlice, RSliceMut, RStr, RString, RVec};
use gantry_plugin_api::abi::{
    self, CenterOfMass, FrameId, HostApi, HostErrorKind, JointLimits, ObjectRef, Pose, RobotId,
};
use gantry_plugin_api::sdk::{HostError, isometry_to_pose};

use super::budget::{CallBudget, PLAN_ITERATION_SECONDS, Work};
use super::panics;
use crate::kinematics::RobotState;
use crate::kinematics::ik::{IkGoal, IkOptions, IkStatus, IkTask, MAX_RESTARTS, unit_quaternion};
use crate::planning::{Checker, PlanResult, PlanStatus, Planner, PlannerSettings};
use crate::scene::geometry::{MAX_EXTENT, representable_coordinate};
use crate::scene::keyframes::JointPath;
use crate::scene::sensors::Projection;
use crate::world::{self, Overlay, World};

/// Targets a plugin tried to set and the host refused.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Rejections {
    /// How many `set_joint_targets` calls were refused.
    pub count: u64,
    /// The first refusal's message.
    pub first: Option<String>,
}

/// One instance's view of the world during one message.
pub struct HostContext<'a> {
    /// The world (read, and targets written).
    pub world: &'a mut World,
    /// The calling instance's name (the prefix of its graph streams).
    pub instance: &'a str,
    /// Robots assigned to the calling instance.
    pub assigned: &'a [RobotId],
    /// The current call's budget: when it runs out, and with `budget =
    /// "work"` the work clock each heavy call below advances.
    pub budget: CallBudget,
    /// Set when the user interrupts the run.
    pub cancel: &'a AtomicBool,
    /// Where refused targets are counted.
    pub rejections: &'a mut Rejections,
    /// A host-side panic while serving this message: the call, where and
    /// why (the instance is disabled after the message).
    pub host_bug: RefCell<Option<String>>,
}

/// A host call's result as the ABI carries it.
fn to_abi<T, E: Into<HostError>>(result: Result<T, E>) -> RResult<T, abi::HostError> {
    match result {
        Ok(value) => ROk(value),
        Err(error) => RErr(error.into().into()),
    }
}

impl From<world::Error> for HostError {
    fn from(error: world::Error) -> Self {
        let kind = match &error {
            world::Error::UnknownObject(_) => HostErrorKind::UnknownObject,
            world::Error::SizeMismatch(_) => HostErrorKind::SizeMismatch,
            world::Error::InvalidValue(_) => HostErrorKind::InvalidValue,
        };
        HostError {
            kind,
            message: error.to_string(),
        }
    }
}

impl HostContext<'_> {
    /// Runs host call `call`, a host-side panic becoming an error for the
    /// call (logged as a host bug, kept in `host_bug`) instead of
    /// unwinding into the plugin.
    fn guard<T>(
        &self,
        call: &str,
        serve: impl FnOnce(&Self) -> RResult<T, abi::HostError>,
    ) -> RResult<T, abi::HostError> {
        panics::catch(|| serve(self)).unwrap_or_else(|why| self.host_bug(call, why))
    }

    /// [`HostContext::guard`] for calls that change the world.
    fn guard_mut<T>(
        &mut self,
        call: &str,
        serve: impl FnOnce(&mut Self) -> RResult<T, abi::HostError>,
    ) -> RResult<T, abi::HostError> {
        let caught = panics::catch(|| serve(self));
        caught.unwrap_or_else(|why| self.host_bug(call, why))
    }

    /// Logs a panic in host call `call` and returns its error.
    fn host_bug<T>(&self, call: &str, why: String) -> RResult<T, abi::HostError> {
        let message = format!("host bug in `{call}` (please report it): {why}");
        log::error!("controller `{}`: {message}", self.instance);
        self.host_bug.borrow_mut().get_or_insert(message.clone());
        RErr(abi::HostError {
            kind: HostErrorKind::InvalidValue,
            message: message.into(),
        })
    }

    /// The robot's scene name (or its index, if it has none).
    fn robot_name(&self, robot: RobotId) -> String {
        self.world
            .scene
            .robots
            .get(robot.0 as usize)
            .map_or_else(|| format!("#{}", robot.0), |r| r.name.clone())
    }

    /// Forward kinematics of `robot` at `q`, with its buffers.
    fn at(
        &mut self,
        robot: RobotId,
        q: &[f64],
    ) -> Result<
        (
            &crate::scene::RobotModel,
            &mut crate::world::KinematicsBuffers,
        ),
        HostError,
    > {
        Ok(self.world.kinematics_at(robot, q)?)
    }

    /// Copies one of a robot's joint vectors into the caller's buffer,
    /// refusing a length mismatch.
    fn read_joints(
        &self,
        robot: RobotId,
        mut out: RSliceMut<'_, f64>,
        field: fn(&RobotState) -> &Vec<f64>,
        call: &str,
    ) -> RResult<(), abi::HostError> {
        let copy = |state: &RobotState| {
            let name = &self.world.scene.robots[robot.0 as usize].name;
            copy_out(&mut out, field(state), name, call)
        };
        to_abi(
            self.world
                .robot(robot)
                .map_err(HostError::from)
                .and_then(copy),
        )
    }

    /// Sets `what` of an assigned robot through `set`; refusals (another
    /// controller's robot, bad values) are counted for the report.
    fn drive(
        &mut self,
        robot: RobotId,
        what: &str,
        set: impl FnOnce(&mut World) -> Result<(), world::Error>,
    ) -> RResult<(), abi::HostError> {
        let result = if self.assigned.contains(&robot) {
            set(self.world).map_err(HostError::from)
        } else {
            let name = self
                .world
                .object_name(gantry_plugin_api::sdk::robot_object(robot))
                .map(str::to_owned);
            Err(match name {
                Ok(name) => HostError {
                    kind: HostErrorKind::NotAssigned,
                    message: format!(
                        "robot `{name}` is not assigned to this controller; it cannot set its {what}"
                    ),
                },
                Err(unknown) => unknown.into(),
            })
        };
        if let Err(error) = &result {
            self.rejections.count += 1;
            self.rejections
                .first
                .get_or_insert_with(|| error.message.clone());
        }
        to_abi(result)
    }

    fn model(&self, robot: RobotId) -> Result<&crate::scene::RobotModel, HostError> {
        self.world.robot(robot)?;
        Ok(&self.world.scene.robots[robot.0 as usize].model)
    }

    /// A viewer overlay (`draw_lines`: `per_item` 6 numbers a segment;
    /// `draw_voxels`: 3 a centre, with a `voxel` size), checked — a name,
    /// finite numbers in whole items, a positive size, a colour within 0..1
    /// — and drawn under the instance's name.
    fn draw_overlay(
        &mut self,
        call: &'static str,
        name: RStr<'_>,
        numbers: &[f64],
        per_item: usize,
        voxel: Option<f64>,
        color: abi::Rgb,
    ) -> RResult<(), abi::HostError> {
        self.guard_mut(call, |this| {
            let rgb = [color.r, color.g, color.b];
            let valid = !name.trim().is_empty()
                && numbers.len().is_multiple_of(per_item)
                && numbers.iter().all(|x| x.is_finite())
                && voxel.is_none_or(|size| size.is_finite() && size > 0.0)
                && rgb.iter().all(|c| (0.0..=1.0).contains(c));
            if !valid {
                let size = voxel.map_or(String::new(), |s| format!(", a positive size ({s})"));
                return to_abi(Err(HostError {
                    kind: HostErrorKind::InvalidValue,
                    message: format!(
                        "{call} `{name}`: needs a name, {per_item} finite numbers per item ({} given){size} and a colour within 0..1",
                        numbers.len()
                    ),
                }));
            }
            let overlay = format!("{}/{}", this.instance, name.as_str());
            let (segments, voxels) = match voxel {
                Some(_) => (Vec::new(), numbers.to_vec()),
                None => (numbers.to_vec(), Vec::new()),
            };
            this.world.draw(
                &overlay,
                Overlay {
                    color: rgb,
                    segments,
                    voxels,
                    voxel_size: voxel.unwrap_or(0.0),
                },
            );
            ROk(())
        })
    }
}

impl HostContext<'_> {
    /// An edge check of `robot` from `from` to `to` against the world at
    /// `time` (`motion_valid`, `motion_clear`): both ends checked for size
    /// and finiteness, `check` run on a checker that gives up at the
    /// message's deadline, the configurations it checked charged to the
    /// budget.
    fn edge_check(
        &mut self,
        call: &str,
        robot: RobotId,
        (from, to): (&[f64], &[f64]),
        time: f64,
        check: impl FnOnce(&mut Checker<'_>) -> bool,
    ) -> Result<bool, HostError> {
        finite_time(time)?;
        let deadline = self.budget.deadline;
        let view = self.world.collision_at(robot, to)?;
        if from.len() != to.len() || from.iter().chain(to).any(|v| !v.is_finite()) {
            return Err(invalid(format!(
                "{call}: `from` has {} values and `to` {}; they must match and be finite",
                from.len(),
                to.len()
            )));
        }
        let mut checker = Checker::new(view.model, view.base, view.robot, view.obstacles, time);
        checker.deadline = Some(deadline);
        let passed = check(&mut checker);
        self.budget.charge(Work::Checks(checker.checks));
        if checker.expired {
            return Err(invalid(format!(
                "{call}: {} checks did not finish within the message's budget",
                checker.checks
            )));
        }
        Ok(passed)
    }

    /// Runs a built-in planner for `robot` from `start` to `goal` against
    /// the collision world at `settings.time`, within the settings' time
    /// limit, this message's budget, `max_iterations` and the user's stop.
    fn plan(
        &mut self,
        robot: RobotId,
        start: &[f64],
        goal: &[f64],
        settings: &abi::MotionPlanSettings,
        max_iterations: Option<u64>,
    ) -> Result<PlanResult, HostError> {
        let name = self.robot_name(robot);
        finite_time(settings.time)?;
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !(positive(settings.time_limit)
            && positive(settings.range)
            && positive(settings.resolution))
        {
            return Err(invalid(format!(
                "plan_motion: time_limit {}, range {} and resolution {} must be positive and finite",
                settings.time_limit, settings.range, settings.resolution
            )));
        }
        let view = self.world.collision_at(robot, start)?;
        let n = view.model.dof();
        if start.len() != n || goal.len() != n {
            return Err(HostError {
                kind: HostErrorKind::SizeMismatch,
                message: format!(
                    "plan_motion: the start has {} values and the goal {}, robot `{name}` has {n} joints",
                    start.len(),
                    goal.len(),
                ),
            });
        }
        if let Some(bad) = goal.iter().find(|v| !v.is_finite()) {
            return Err(invalid(format!(
                "plan_motion: the goal of robot `{name}` holds {bad}"
            )));
        }
        // The time limit and the message's budget, both counted in work
        // (as iterations) with `budget = "work"`; the wall clock then only
        // keeps the safety limit.
        let wall_left = self
            .budget
            .deadline
            .saturating_duration_since(Instant::now());
        let (time_limit, max_iterations) = if self.budget.counts_work() {
            let seconds = settings.time_limit.min(self.budget.remaining());
            let affordable = (seconds / PLAN_ITERATION_SECONDS) as u64;
            (
                wall_left,
                Some(max_iterations.map_or(affordable, |m| m.min(affordable))),
            )
        } else {
            let limit = Duration::try_from_secs_f64(settings.time_limit).unwrap_or(Duration::MAX);
            (limit.min(wall_left), max_iterations)
        };
        let planner_settings = PlannerSettings {
            range: settings.range,
            resolution: settings.resolution,
            time_limit,
            max_iterations,
            seed: settings.seed,
            ..PlannerSettings::default()
        };
        let mut checker = Checker::new(
            view.model,
            view.base,
            view.robot,
            view.obstacles,
            settings.time,
        );
        let cancel = self.cancel;
        let result = builtin_planner(settings.planner).solve_until(
            &mut checker,
            start,
            goal,
            &planner_settings,
            &|| cancel.load(Ordering::Relaxed),
        );
        self.budget.charge(Work::PlanIterations(result.iterations));
        Ok(result)
    }
}

impl HostApi for HostContext<'_> {
    fn time(&self) -> f64 {
        self.world.time()
    }

    fn dt(&self) -> f64 {
        self.world.scene.settings.dt
    }

    fn step_index(&self) -> u64 {
        self.world.step_index()
    }

    fn duration(&self) -> f64 {
        self.world.scene.settings.duration
    }

    fn remaining_budget(&self) -> f64 {
        self.budget.remaining()
    }

    fn should_stop(&self) -> bool {
        self.cancel.load(Ordering::Relaxed) || self.budget.spent()
    }

    fn robots(&self) -> RVec<RobotId> {
        self.assigned.into()
    }

    fn find_object(&self, name: RStr<'_>) -> ROption<ObjectRef> {
        self.world.find_object(name.as_str()).into()
    }

    fn object_name(&self, object: ObjectRef) -> RResult<RString, abi::HostError> {
        self.guard("object_name", |this| {
            to_abi(this.world.object_name(object).map(RString::from))
        })
    }

    fn object_pose(&self, object: ObjectRef, time: f64) -> RResult<Pose, abi::HostError> {
        self.guard("object_pose", |this| {
            to_abi(
                this.world
                    .object_pose(object, time)
                    .map(|p| isometry_to_pose(&p)),
            )
        })
    }

    fn path_pose(&self, path: ObjectRef, s: f64) -> RResult<Pose, abi::HostError> {
        self.guard("path_pose", |this| {
            to_abi(this.world.path_pose(path, s).map(|p| isometry_to_pose(&p)))
        })
    }

    fn joint_names(&self, robot: RobotId) -> RResult<RVec<RString>, abi::HostError> {
        self.guard("joint_names", |this| {
            to_abi(this.model(robot).map(|m| {
                m.joints
                    .iter()
                    .map(|j| RString::from(j.name.as_str()))
                    .collect()
            }))
        })
    }

    fn joint_limits(&self, robot: RobotId) -> RResult<RVec<JointLimits>, abi::HostError> {
        self.guard("joint_limits", |this| {
            to_abi(
                this.model(robot)
                    .map(|m| m.joints.iter().map(|j| joint_limits(&j.limits)).collect()),
            )
        })
    }

    fn joint_positions(
        &self,
        robot: RobotId,
        out: RSliceMut<'_, f64>,
    ) -> RResult<(), abi::HostError> {
        self.guard("joint_positions", |this| {
            this.read_joints(robot, out, |s| &s.positions, "joint_positions")
        })
    }

    fn joint_velocities(
        &self,
        robot: RobotId,
        out: RSliceMut<'_, f64>,
    ) -> RResult<(), abi::HostError> {
        self.guard("joint_velocities", |this| {
            this.read_joints(robot, out, |s| &s.velocities, "joint_velocities")
        })
    }

    fn joint_targets(
        &self,
        robot: RobotId,
        out: RSliceMut<'_, f64>,
    ) -> RResult<(), abi::HostError> {
        self.guard("joint_targets", |this| {
            this.read_joints(robot, out, |s| &s.targets, "joint_targets")
        })
    }

    fn set_joint_targets(
        &mut self,
        robot: RobotId,
        targets: RSlice<'_, f64>,
    ) -> RResult<(), abi::HostError> {
        self.guard_mut("set_joint_targets", |this| {
            this.drive(robot, "targets", |world| world.set_targets(robot, &targets))
        })
    }

    fn set_joint_trajectory_point(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        qd: RSlice<'_, f64>,
        tau: RSlice<'_, f64>,
    ) -> RResult<(), abi::HostError> {
        self.guard_mut("set_joint_trajectory_point", |this| {
            this.drive(robot, "trajectory point", |world| {
                world.set_trajectory_point(robot, &q, &qd, &tau)
            })
        })
    }

    fn set_joint_velocity_targets(
        &mut self,
        robot: RobotId,
        targets: RSlice<'_, f64>,
    ) -> RResult<(), abi::HostError> {
        self.guard_mut("set_joint_velocity_targets", |this| {
            this.drive(robot, "velocity targets", |world| {
                world.set_velocity_targets(robot, &targets)
            })
        })
    }

    fn joint_efforts(
        &self,
        robot: RobotId,
        out: RSliceMut<'_, f64>,
    ) -> RResult<(), abi::HostError> {
        self.guard("joint_efforts", |this| {
            this.read_joints(robot, out, |s| &s.efforts, "joint_efforts")
        })
    }

    fn record_value(&mut self, name: RStr<'_>, value: f64) -> RResult<(), abi::HostError> {
        self.guard_mut("record_value", |this| {
            if name.trim().is_empty() || !value.is_finite() {
                return to_abi(Err(HostError {
                    kind: HostErrorKind::InvalidValue,
                    message: format!(
                        "record_value: a graph stream needs a name and a finite value (got `{name}` = {value})"
                    ),
                }));
            }
            let stream = format!("{}/{}", this.instance, name.as_str());
            this.world.record_value(&stream, value);
            ROk(())
        })
    }

    fn depth_image(
        &mut self,
        sensor: RStr<'_>,
        out: &mut RVec<f32>,
    ) -> RResult<abi::ImageSize, abi::HostError> {
        self.guard_mut("depth_image", |this| {
            let mut image = crate::sensors::DepthImage::new();
            to_abi(
                this.world
                    .depth_image(sensor.as_str(), &mut image)
                    .map(|_| {
                        this.budget.charge(Work::Rays(image.depth.len() as u64));
                        out.clear();
                        out.extend_from_slice(&image.depth);
                        abi::ImageSize {
                            width: image.width as u32,
                            height: image.height as u32,
                        }
                    }),
            )
        })
    }

    fn point_cloud(
        &mut self,
        sensor: RStr<'_>,
        out: &mut RVec<f64>,
    ) -> RResult<u32, abi::HostError> {
        self.guard_mut("point_cloud", |this| {
            let mut image = crate::sensors::DepthImage::new();
            to_abi(
                this.world
                    .depth_image(sensor.as_str(), &mut image)
                    .map(|(camera, pose)| {
                        this.budget.charge(Work::Rays(image.depth.len() as u64));
                        let points = image.point_cloud(&camera, &pose);
                        out.clear();
                        for p in &points {
                            out.extend_from_slice(&[p.x, p.y, p.z]);
                        }
                        points.len() as u32
                    }),
            )
        })
    }

    fn proximity(
        &mut self,
        sensor: RStr<'_>,
    ) -> RResult<ROption<abi::SensorDetection>, abi::HostError> {
        self.guard_mut("proximity", |this| {
            this.budget.charge(Work::Rays(1));
            to_abi(this.world.proximity(sensor.as_str()).map(|found| {
                ROption::from(found.map(|d| abi::SensorDetection {
                    distance: d.distance,
                    point: [d.point.x, d.point.y, d.point.z],
                    object: d.object.into(),
                }))
            }))
        })
    }

    fn force_torque(&mut self, sensor: RStr<'_>) -> RResult<abi::Wrench, abi::HostError> {
        self.guard_mut("force_torque", |this| {
            to_abi(
                this.world
                    .force_torque(sensor.as_str())
                    .map(|(f, t)| abi::Wrench {
                        force: [f.x, f.y, f.z],
                        torque: [t.x, t.y, t.z],
                    }),
            )
        })
    }

    fn contact_wrench(
        &mut self,
        robot: RobotId,
        frame: FrameId,
    ) -> RResult<abi::Wrench, abi::HostError> {
        self.guard_mut("contact_wrench", |this| {
            this.budget.charge(Work::Kinematics);
            let body = match this.model(robot).and_then(|m| frame_body(m, frame)) {
                Ok(body) => body,
                Err(error) => return RErr(error.into()),
            };
            to_abi(
                this.world
                    .contact_wrench(robot, body)
                    .map(|(f, t)| abi::Wrench {
                        force: [f.x, f.y, f.z],
                        torque: [t.x, t.y, t.z],
                    })
                    .map_err(HostError::from),
            )
        })
    }

    fn center_of_pressure(&mut self, robot: RobotId) -> RResult<ROption<[f64; 3]>, abi::HostError> {
        self.guard_mut("center_of_pressure", |this| {
            to_abi(
                this.world
                    .center_of_pressure(robot)
                    .map(|p| ROption::from(p.map(|p| [p.x, p.y, p.z])))
                    .map_err(HostError::from),
            )
        })
    }

    fn external_wrench(&mut self, robot: RobotId) -> RResult<abi::Wrench, abi::HostError> {
        self.guard_mut("external_wrench", |this| {
            this.budget.charge(Work::Kinematics);
            to_abi(
                this.world
                    .external_wrench(robot)
                    .map(|(f, t)| abi::Wrench {
                        force: [f.x, f.y, f.z],
                        torque: [t.x, t.y, t.z],
                    })
                    .map_err(HostError::from),
            )
        })
    }

    fn depth_camera(&mut self, sensor: RStr<'_>) -> RResult<abi::DepthCameraInfo, abi::HostError> {
        self.guard_mut("depth_camera", |this| {
            to_abi(
                this.world
                    .depth_camera(sensor.as_str())
                    .map(|(camera, pose)| {
                        let (fov_y, ortho_height) = match camera.projection {
                            Projection::Perspective { fov_y } => (fov_y, 0.0),
                            Projection::Orthographic { height } => (0.0, height),
                        };
                        abi::DepthCameraInfo {
                            pose: isometry_to_pose(&pose),
                            width: camera.width as u32,
                            height: camera.height as u32,
                            fov_y,
                            ortho_height,
                            near: camera.near,
                            far: camera.far,
                        }
                    }),
            )
        })
    }

    fn collision_spheres(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        out: &mut RVec<f64>,
    ) -> RResult<u32, abi::HostError> {
        self.guard_mut("collision_spheres", |this| {
            this.budget.charge(Work::Kinematics);
            to_abi(this.world.collision_at(robot, &q).map(|view| {
                out.clear();
                let spheres = view.robot.spheres();
                for s in spheres {
                    let c = view.buffers.workspace.pose(s.body) * nalgebra::Point3::from(s.center);
                    out.extend_from_slice(&[c.x, c.y, c.z, s.radius]);
                }
                spheres.len() as u32
            }))
        })
    }

    fn draw_lines(
        &mut self,
        name: RStr<'_>,
        segments: RSlice<'_, f64>,
        color: abi::Rgb,
    ) -> RResult<(), abi::HostError> {
        self.draw_overlay("draw_lines", name, &segments, 6, None, color)
    }

    fn draw_voxels(
        &mut self,
        name: RStr<'_>,
        centres: RSlice<'_, f64>,
        size: f64,
        color: abi::Rgb,
    ) -> RResult<(), abi::HostError> {
        self.draw_overlay("draw_voxels", name, &centres, 3, Some(size), color)
    }

    fn set_base_pose(&mut self, robot: RobotId, pose: Pose) -> RResult<(), abi::HostError> {
        self.guard_mut("set_base_pose", |this| {
            match checked_pose(pose, "set_base_pose") {
                Ok(pose) => {
                    this.drive(robot, "base pose", |world| world.set_base_pose(robot, pose))
                }
                Err(error) => RErr(error.into()),
            }
        })
    }

    fn share_plan(
        &mut self,
        robot: RobotId,
        times: RSlice<'_, f64>,
        positions: RSlice<'_, f64>,
    ) -> RResult<(), abi::HostError> {
        self.guard_mut("share_plan", |this| {
            let joints = match this.model(robot) {
                Ok(model) => model.joints.len(),
                Err(error) => return RErr(error.into()),
            };
            let name = this.robot_name(robot);
            this.drive(robot, "plan", |world| {
                let path =
                    JointPath::new(times.to_vec(), positions.to_vec(), joints).map_err(|e| {
                        world::Error::InvalidValue(format!("share_plan for robot `{name}`: {e}"))
                    })?;
                world.share_plan(robot, path)
            })
        })
    }

    fn group_clearance(
        &mut self,
        robots: RSlice<'_, RobotId>,
        q: RSlice<'_, f64>,
        time: f64,
    ) -> RResult<f64, abi::HostError> {
        self.guard_mut("group_clearance", |this| {
            this.budget.charge(Work::Collision);
            to_abi(
                finite_time(time)
                    .and_then(|()| Ok(this.world.group_clearance(&robots, &q, time)?)),
            )
        })
    }

    fn find_frame(&self, robot: RobotId, link: RStr<'_>) -> RResult<FrameId, abi::HostError> {
        self.guard("find_frame", |this| {
            to_abi(this.model(robot).and_then(|m| {
                m.body_index(link.as_str())
                    .map(|i| FrameId(i as u32))
                    .ok_or_else(|| HostError {
                        kind: HostErrorKind::UnknownObject,
                        message: format!("robot `{}` has no link `{link}`", this.robot_name(robot)),
                    })
            }))
        })
    }

    fn frame_pose(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        q: RSlice<'_, f64>,
    ) -> RResult<Pose, abi::HostError> {
        self.guard_mut("frame_pose", |this| {
            this.budget.charge(Work::Kinematics);
            to_abi(this.at(robot, &q).and_then(|(model, k)| {
                let body = frame_body(model, frame)?;
                Ok(isometry_to_pose(&k.workspace.pose(body)))
            }))
        })
    }

    fn frame_jacobian(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        q: RSlice<'_, f64>,
        mut out: RSliceMut<'_, f64>,
    ) -> RResult<(), abi::HostError> {
        self.guard_mut("frame_jacobian", |this| {
            this.budget.charge(Work::Kinematics);
            to_abi(this.at(robot, &q).and_then(|(model, k)| {
                let body = frame_body(model, frame)?;
                k.workspace
                    .frame_jacobian(model, body, &mut k.jacobian)
                    .map_err(|e| HostError::from(world::Error::size(&model.name, &e)))?;
                copy_out(&mut out, k.jacobian.as_slice(), &model.name, "jacobian")
            }))
        })
    }

    fn frame_jacobian_derivative(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        q: RSlice<'_, f64>,
        qd: RSlice<'_, f64>,
        mut out: RSliceMut<'_, f64>,
    ) -> RResult<(), abi::HostError> {
        self.guard_mut("frame_jacobian_derivative", |this| {
            this.budget.charge(Work::Kinematics);
            to_abi(this.at(robot, &q).and_then(|(model, k)| {
                let body = frame_body(model, frame)?;
                let ws = &mut k.workspace;
                ws.forward_velocity(model, &qd)
                    .map_err(|e| HostError::from(world::Error::size(&model.name, &e)))?;
                let origin = ws.frames[body].translation.vector;
                ws.point_jacobian_derivative(model, body, &origin, &mut k.jacobian)
                    .map_err(|e| HostError::from(world::Error::size(&model.name, &e)))?;
                copy_out(
                    &mut out,
                    k.jacobian.as_slice(),
                    &model.name,
                    "jacobian derivative",
                )
            }))
        })
    }

    fn center_of_mass(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        mut jacobian: RSliceMut<'_, f64>,
    ) -> RResult<CenterOfMass, abi::HostError> {
        self.guard_mut("center_of_mass", |this| {
            this.budget.charge(Work::Kinematics);
            to_abi(this.at(robot, &q).and_then(|(model, k)| {
                let (mass, com) = k.workspace.center_of_mass(model);
                if !jacobian.is_empty() {
                    k.workspace
                        .com_jacobian(model, &mut k.com_jacobian)
                        .map_err(|e| HostError::from(world::Error::size(&model.name, &e)))?;
                    copy_out(
                        &mut jacobian,
                        k.com_jacobian.as_slice(),
                        &model.name,
                        "centre-of-mass jacobian",
                    )?;
                }
                Ok(CenterOfMass {
                    position: [com.x, com.y, com.z],
                    mass,
                })
            }))
        })
    }

    fn inverse_dynamics(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        qd: RSlice<'_, f64>,
        qdd: RSlice<'_, f64>,
        mut tau: RSliceMut<'_, f64>,
    ) -> RResult<(), abi::HostError> {
        self.guard_mut("inverse_dynamics", |this| {
            this.budget.charge(Work::Dynamics);
            let gravity = nalgebra::Vector3::from(this.world.scene.settings.gravity);
            to_abi(this.at(robot, &q).and_then(|(model, k)| {
                k.workspace
                    .inverse_dynamics(model, &qd, &qdd, &gravity, &mut tau)
                    .map_err(|e| HostError::from(world::Error::size(&model.name, &e)))
            }))
        })
    }

    fn mass_matrix(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        mut out: RSliceMut<'_, f64>,
    ) -> RResult<(), abi::HostError> {
        self.guard_mut("mass_matrix", |this| {
            this.budget.charge(Work::Dynamics);
            to_abi(this.at(robot, &q).and_then(|(model, k)| {
                k.workspace
                    .mass_matrix(model, &mut k.mass_matrix)
                    .map_err(|e| HostError::from(world::Error::size(&model.name, &e)))?;
                copy_out(
                    &mut out,
                    k.mass_matrix.as_slice(),
                    &model.name,
                    "mass matrix",
                )
            }))
        })
    }

    fn in_collision(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        time: f64,
    ) -> RResult<bool, abi::HostError> {
        self.guard_mut("in_collision", |this| {
            this.budget.charge(Work::Collision);
            to_abi(finite_time(time).and_then(|()| {
                let view = this.world.collision_at(robot, &q)?;
                Ok(view
                    .robot
                    .in_collision(&view.buffers.workspace, view.obstacles, time))
            }))
        })
    }

    fn min_distance(
        &mut self,
        robot: RobotId,
        q: RSlice<'_, f64>,
        time: f64,
    ) -> RResult<ROption<abi::Proximity>, abi::HostError> {
        self.guard_mut("min_distance", |this| {
            this.budget.charge(Work::Collision);
            to_abi(finite_time(time).and_then(|()| {
                let view = this.world.collision_at(robot, &q)?;
                let found = view
                    .robot
                    .min_distance(&view.buffers.workspace, view.obstacles, time);
                Ok(found
                    .map(|p| abi::Proximity {
                        distance: p.distance,
                        link: p.pair.0.into(),
                        obstacle: p.pair.1.into(),
                        link_point: p.points.0.into(),
                        obstacle_point: p.points.1.into(),
                    })
                    .into())
            }))
        })
    }

    fn motion_valid(
        &mut self,
        robot: RobotId,
        from: RSlice<'_, f64>,
        to: RSlice<'_, f64>,
        resolution: f64,
        time: f64,
    ) -> RResult<bool, abi::HostError> {
        self.guard_mut("motion_valid", |this| {
            to_abi(if resolution.is_finite() && resolution > 0.0 {
                this.edge_check("motion_valid", robot, (&from, &to), time, |checker| {
                    checker.valid(&from) && checker.edge_valid(&from, &to, resolution)
                })
            } else {
                Err(invalid(format!(
                    "motion_valid: resolution {resolution} must be positive"
                )))
            })
        })
    }

    fn motion_clear(
        &mut self,
        robot: RobotId,
        from: RSlice<'_, f64>,
        to: RSlice<'_, f64>,
        margin: f64,
        time: f64,
    ) -> RResult<bool, abi::HostError> {
        self.guard_mut("motion_clear", |this| {
            to_abi(if margin.is_finite() && margin >= 0.0 {
                this.edge_check("motion_clear", robot, (&from, &to), time, |checker| {
                    checker.edge_clear(&from, &to, margin)
                })
            } else {
                Err(invalid(format!(
                    "motion_clear: margin {margin} must be finite and not negative"
                )))
            })
        })
    }

    fn plan_motion(
        &mut self,
        robot: RobotId,
        start: RSlice<'_, f64>,
        goal: RSlice<'_, f64>,
        settings: abi::MotionPlanSettings,
    ) -> RResult<abi::PlannedPath, abi::HostError> {
        self.guard_mut("plan_motion", |this| {
            to_abi(
                this.plan(robot, &start, &goal, &settings, None)
                    .map(|result| planned_path(&result)),
            )
        })
    }

    fn plan_motion_limited(
        &mut self,
        robot: RobotId,
        start: RSlice<'_, f64>,
        goal: RSlice<'_, f64>,
        settings: abi::MotionPlanSettings,
        max_iterations: u64,
    ) -> RResult<abi::LimitedPlan, abi::HostError> {
        self.guard_mut("plan_motion_limited", |this| {
            let limit = (max_iterations > 0).then_some(max_iterations);
            to_abi(
                this.plan(robot, &start, &goal, &settings, limit)
                    .map(|result| abi::LimitedPlan {
                        path: planned_path(&result),
                        iterations: result.iterations,
                        stopped_by: result.stopped_by.into(),
                    }),
            )
        })
    }

    fn inverse_kinematics(
        &mut self,
        robot: RobotId,
        frame: FrameId,
        request: abi::IkRequest,
        q0: RSlice<'_, f64>,
    ) -> RResult<abi::IkReply, abi::HostError> {
        self.guard_mut("inverse_kinematics", |this| {
            let base = this.world.robots.get(robot.0 as usize).map(|r| r.base);
            let mut iterations = 0;
            let reply = this.at(robot, &q0).and_then(|(model, k)| {
                let body = frame_body(model, frame)?;
                let target = checked_pose(request.target, "inverse_kinematics")?;
                if request.restarts as usize > MAX_RESTARTS {
                    return Err(invalid(format!(
                        "inverse_kinematics: at most {MAX_RESTARTS} restarts, not {}",
                        request.restarts
                    )));
                }
                let goal = match request.goal {
                    abi::IkGoalKind::Position => IkGoal::Position(target.translation.vector),
                    abi::IkGoalKind::Orientation => IkGoal::Orientation(target.rotation),
                    abi::IkGoalKind::Pose => IkGoal::Pose(target),
                };
                goal.check()
                    .map_err(|e| invalid(format!("inverse_kinematics: {e}")))?;
                let task = IkTask {
                    body,
                    point: nalgebra::Vector3::zeros(),
                    goal,
                };
                let options = IkOptions {
                    restarts: request.restarts as usize,
                    seed: request.seed,
                    ..IkOptions::default()
                };
                let base = base.unwrap_or_default();
                let solution = k
                    .workspace
                    .inverse_kinematics(model, &base, &[task], &q0, &options)
                    .map_err(|e| HostError::from(world::Error::size(&model.name, &e)))?;
                iterations = solution.iterations as u64;
                Ok(abi::IkReply {
                    q: solution.q.into(),
                    outcome: match solution.status {
                        IkStatus::Converged => abi::IkOutcome::Converged,
                        IkStatus::LimitBound => abi::IkOutcome::LimitBound,
                        IkStatus::Stalled => abi::IkOutcome::Stalled,
                        IkStatus::MaxIterations => abi::IkOutcome::MaxIterations,
                    },
                    error: solution.error,
                    iterations: solution.iterations as u32,
                })
            });
            this.budget.charge(Work::IkIterations(iterations));
            to_abi(reply)
        })
    }
}

/// The body of a frame handle, checked.
/// Refuses a non-finite simulation time.
fn finite_time(time: f64) -> Result<(), HostError> {
    if time.is_finite() {
        Ok(())
    } else {
        Err(invalid(format!("time {time} must be finite")))
    }
}

/// A pose from the ABI, refused unless its position is finite and its
/// quaternion finite and of unit length.
fn checked_pose(pose: Pose, call: &str) -> Result<nalgebra::Isometry3<f64>, HostError> {
    let [x, y, z] = pose.position;
    if ![x, y, z].iter().all(|v| representable_coordinate(*v)) {
        return Err(invalid(format!(
            "{call}: the position [{x}, {y}, {z}] must be finite and within {MAX_EXTENT} m of the origin"
        )));
    }
    let rotation =
        unit_quaternion(pose.orientation).map_err(|e| invalid(format!("{call}: {e}")))?;
    Ok(nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(x, y, z),
        rotation,
    ))
}

/// An error for a non-finite or non-positive setting.
fn invalid(message: String) -> HostError {
    HostError {
        kind: HostErrorKind::InvalidValue,
        message,
    }
}

fn frame_body(model: &crate::scene::RobotModel, frame: FrameId) -> Result<usize, HostError> {
    let body = frame.0 as usize;
    if body < model.bodies.len() {
        Ok(body)
    } else {
        Err(HostError {
            kind: HostErrorKind::UnknownObject,
            message: format!("robot `{}` has no frame {}", model.name, frame.0),
        })
    }
}

/// Copies a result into the caller's buffer, refusing a length mismatch.
fn copy_out(out: &mut [f64], values: &[f64], robot: &str, what: &str) -> Result<(), HostError> {
    if out.len() != values.len() {
        return Err(HostError {
            kind: HostErrorKind::SizeMismatch,
            message: format!(
                "robot `{robot}`: the {what} buffer holds {} values, {} needed",
                out.len(),
                values.len()
            ),
        });
    }
    out.copy_from_slice(values);
    Ok(())
}

/// A joint's limits as the ABI carries them.
fn joint_limits(limits: &crate::scene::urdf::JointLimits) -> JointLimits {
    use crate::scene::urdf::JointKind as Kind;
    JointLimits {
        kind: match limits.kind {
            Kind::Revolute => abi::JointKind::Revolute,
            Kind::Continuous => abi::JointKind::Continuous,
            Kind::Prismatic => abi::JointKind::Prismatic,
        },
        lower: limits.lower,
        upper: limits.upper,
        velocity: limits.velocity,
        effort: limits.effort,
    }
}

/// The built-in planner an ABI value names.
fn builtin_planner(planner: abi::BuiltinPlanner) -> Planner {
    match planner {
        abi::BuiltinPlanner::Rrt => Planner::Rrt,
        abi::BuiltinPlanner::RrtConnect => Planner::RrtConnect,
        abi::BuiltinPlanner::Prm => Planner::Prm,
        abi::BuiltinPlanner::RrtStar => Planner::RrtStar,
    }
}

/// A planning result as the ABI carries it.
fn planned_path(result: &PlanResult) -> abi::PlannedPath {
    abi::PlannedPath {
        status: match result.status {
            PlanStatus::ExactSolution => abi::PlanStatus::ExactSolution,
            PlanStatus::InvalidStart => abi::PlanStatus::InvalidStart,
            PlanStatus::InvalidGoal => abi::PlanStatus::InvalidGoal,
            PlanStatus::Timeout => abi::PlanStatus::Timeout,
        },
        waypoints: result.path.concat().into(),
        collision_checks: result.collision_checks,
        seconds: result.seconds,
    }
}
