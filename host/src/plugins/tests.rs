//! Every host call with NaN, infinite, huge, tiny and negative arguments,
//! slices of every wrong length and unknown handles, on the physics scene's
//! world: each answers (an error where the input is bad) and none panics,
//! not even into the guard that would report a host bug.

use std::cell::RefCell;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use abi_stable::std_types::RVec;
use gantry_plugin_api::abi::{
    BuiltinPlanner, FrameId, HostApi, IkGoalKind, IkRequest, MotionPlanSettings, ObjectKind,
    ObjectRef, Pose, Rgb, RobotId,
};

use super::budget::CallBudget;
use super::host_api::{HostContext, Rejections};
use crate::collision::MeshCache;
use crate::world::World;

/// The arguments tried for every number.
const EXTREMES: [f64; 9] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e300,
    -1e300,
    1e20,
    -1.0,
    0.0,
    1e-300,
];

fn physics_world() -> World {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/physics.toml");
    let scene = crate::scene::load_scene(&file).expect("the physics scene loads");
    World::with_physics(scene, MeshCache::default()).expect("its world builds")
}

/// Calls `call` on a fresh host context with a short budget, then checks
/// that no host-side panic was caught.
fn with_host(world: &mut World, what: &str, call: impl FnOnce(&mut HostContext<'_>)) {
    let cancel = AtomicBool::new(false);
    let mut rejections = Rejections::default();
    let assigned = [RobotId(0)];
    let mut host = HostContext {
        world,
        instance: "extremes",
        assigned: &assigned,
        budget: CallBudget::until(Instant::now() + Duration::from_millis(30)),
        cancel: &cancel,
        rejections: &mut rejections,
        host_bug: RefCell::new(None),
    };
    call(&mut host);
    if let Some(bug) = host.host_bug.into_inner() {
        panic!("{what}: {bug}");
    }
}

#[test]
fn no_host_call_panics_whatever_its_arguments() {
    let mut world = physics_world();
    let n = world.robots[0].positions.len();
    let obstacle = ObjectRef {
        kind: ObjectKind::Obstacle,
        index: 0,
    };
    let unknown = ObjectRef {
        kind: ObjectKind::Path,
        index: 77,
    };
    for x in EXTREMES {
        let pose = Pose {
            position: [x, 0.0, x],
            orientation: [x, 0.0, 0.0, x],
        };
        for robot in [RobotId(0), RobotId(9)] {
            for frame in [FrameId(0), FrameId(4), FrameId(999)] {
                for len in [0, n - 1, n, n + 1, 1000] {
                    let v = vec![x; len];
                    let what = format!(
                        "x = {x}, robot {}, frame {}, {len} values",
                        robot.0, frame.0
                    );
                    with_host(&mut world, &what, |host| {
                        let mut out = vec![0.0; len];
                        let _ = host.object_pose(obstacle, x);
                        let _ = host.object_pose(unknown, x);
                        let _ = host.path_pose(unknown, x);
                        let _ = host.joint_positions(robot, out.as_mut_slice().into());
                        let _ = host.joint_efforts(robot, out.as_mut_slice().into());
                        let _ = host.set_joint_targets(robot, v.as_slice().into());
                        let _ = host.set_joint_velocity_targets(robot, v.as_slice().into());
                        let _ = host.frame_pose(robot, frame, v.as_slice().into());
                        let _ = host.frame_jacobian(
                            robot,
                            frame,
                            v.as_slice().into(),
                            out.as_mut_slice().into(),
                        );
                        let _ = host.frame_jacobian_derivative(
                            robot,
                            frame,
                            v.as_slice().into(),
                            v.as_slice().into(),
                            out.as_mut_slice().into(),
                        );
                        let _ = host.center_of_mass(
                            robot,
                            v.as_slice().into(),
                            out.as_mut_slice().into(),
                        );
                        let _ = host.inverse_dynamics(
                            robot,
                            v.as_slice().into(),
                            v.as_slice().into(),
                            v.as_slice().into(),
                            out.as_mut_slice().into(),
                        );
                        let _ =
                            host.mass_matrix(robot, v.as_slice().into(), out.as_mut_slice().into());
                        let _ = host.in_collision(robot, v.as_slice().into(), x);
                        let _ = host.min_distance(robot, v.as_slice().into(), x);
                        let _ = host.motion_valid(
                            robot,
                            v.as_slice().into(),
                            v.as_slice().into(),
                            x,
                            x,
                        );
                        let request = IkRequest {
                            target: pose,
                            goal: IkGoalKind::Pose,
                            restarts: u32::MAX,
                            seed: 1,
                        };
                        let _ = host.inverse_kinematics(robot, frame, request, v.as_slice().into());
                        let _ = host.set_base_pose(robot, pose);
                        let _ = host.share_plan(robot, v.as_slice().into(), v.as_slice().into());
                        let _ =
                            host.group_clearance([robot].as_slice().into(), v.as_slice().into(), x);
                        let _ = host.record_value("stream".into(), x);
                        let color = Rgb {
                            r: x as f32,
                            g: 0.5,
                            b: 0.5,
                        };
                        let _ = host.draw_lines("lines".into(), v.as_slice().into(), color);
                        let _ = host.draw_voxels("map".into(), v.as_slice().into(), x, color);
                        let _ =
                            host.collision_spheres(robot, v.as_slice().into(), &mut RVec::new());
                    });
                }
            }
            // Planning, with a valid start and goal of the right length.
            let q = world.robots[0].positions.clone();
            let settings = MotionPlanSettings {
                planner: BuiltinPlanner::RrtConnect,
                time_limit: x,
                range: x,
                resolution: x,
                seed: 3,
                time: x,
            };
            with_host(&mut world, &format!("planning, x = {x}"), |host| {
                let _ = host.plan_motion(robot, q.as_slice().into(), q.as_slice().into(), settings);
                let _ = host.plan_motion_limited(
                    robot,
                    q.as_slice().into(),
                    q.as_slice().into(),
                    settings,
                    u64::MAX,
                );
            });
        }
    }
    with_host(&mut world, "sensors", |host| {
        for sensor in ["camera", "floor_radar", "wrist", "nonesuch", ""] {
            let (mut depth, mut cloud) = (RVec::new(), RVec::new());
            let _ = host.depth_image(sensor.into(), &mut depth);
            let _ = host.point_cloud(sensor.into(), &mut cloud);
            let _ = host.proximity(sensor.into());
            let _ = host.force_torque(sensor.into());
            let _ = host.depth_camera(sensor.into());
        }
    });
}

#[test]
fn the_collision_spheres_hold_the_robot_where_its_links_are() {
    // Through the host call: a sphere per piece of each link shape (how
    // they hold the shapes is checked in `collision::tests`), finite and
    // placed by the joints; a wrong-sized q is refused by name.
    let mut world = physics_world();
    let q0 = world.robots[0].positions.clone();
    let mut q1 = q0.clone();
    q1.iter_mut().for_each(|x| *x += 0.3);
    let mut spheres = [RVec::new(), RVec::new()];
    with_host(&mut world, "spheres", |host| {
        for (q, out) in [&q0, &q1].into_iter().zip(&mut spheres) {
            let n = host
                .collision_spheres(RobotId(0), q.as_slice().into(), out)
                .into_result()
                .expect("answers");
            assert_eq!(out.len(), 4 * n as usize);
            assert!(n > 0);
            assert!(
                out.chunks(4)
                    .all(|s| s.iter().all(|x| x.is_finite()) && s[3] > 0.0)
            );
        }
        let error = host
            .collision_spheres(RobotId(0), [0.0].as_slice().into(), &mut RVec::new())
            .into_result()
            .expect_err("wrong size");
        assert!(error.message.contains("7 needed"), "{}", error.message);
    });
    assert_eq!(spheres[0].len(), spheres[1].len());
    assert_ne!(spheres[0], spheres[1], "the joints moved the spheres");
}

#[test]
fn the_clearance_of_an_empty_group_is_an_error() {
    // The host-call fuzzer's first find: it panicked on the collision
    // world it had not built.
    let mut world = physics_world();
    with_host(&mut world, "empty group", |host| {
        let answer = host.group_clearance([].as_slice().into(), [].as_slice().into(), 0.0);
        let error = answer.into_result().expect_err("refused");
        assert!(
            error.message.contains("at least one robot"),
            "{}",
            error.message
        );
    });
}

#[test]
fn a_nan_ik_target_and_a_zero_quaternion_are_errors_not_answers() {
    let mut world = physics_world();
    let q = world.robots[0].positions.clone();
    for target in [
        Pose {
            position: [f64::NAN, 0.0, 0.5],
            orientation: [0.0, 0.0, 0.0, 1.0],
        },
        Pose {
            position: [0.3, 0.0, 0.5],
            orientation: [0.0, 0.0, 0.0, 0.0],
        },
    ] {
        with_host(&mut world, "ik", |host| {
            let request = IkRequest {
                target,
                goal: IkGoalKind::Pose,
                restarts: 0,
                seed: 1,
            };
            let answer =
                host.inverse_kinematics(RobotId(0), FrameId(4), request, q.as_slice().into());
            let error = answer.into_result().expect_err("refused");
            assert!(
                error.message.contains("must be finite"),
                "{}",
                error.message
            );
        });
    }
}

#[test]
fn extreme_plan_settings_are_refused_or_bounded_by_the_budget() {
    let mut world = physics_world();
    let q = world.robots[0].positions.clone();
    let mut goal = q.clone();
    goal[0] += 0.5;
    for (time_limit, resolution) in [(1e20, 0.02), (1.0, 1e-9), (f64::INFINITY, 0.02)] {
        let settings = MotionPlanSettings {
            planner: BuiltinPlanner::RrtConnect,
            time_limit,
            range: 0.5,
            resolution,
            seed: 3,
            time: 0.0,
        };
        let started = Instant::now();
        with_host(&mut world, "bounded planning", |host| {
            let _ = host.plan_motion(
                RobotId(0),
                q.as_slice().into(),
                goal.as_slice().into(),
                settings,
            );
        });
        // The message's 30 ms budget bounds it, whatever the settings say.
        assert!(
            started.elapsed() < Duration::from_secs(2),
            "time limit {time_limit}, resolution {resolution}: {:?}",
            started.elapsed()
        );
    }
}
