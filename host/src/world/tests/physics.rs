//! The world under dynamics: free bodies falling and resting, robot links
//! on the ground and against obstacles, and collision queries that see
//! free bodies where they fell.

use std::path::PathBuf;

use crate::physics::tests::{ball_pendulum, pendulum_urdf};
use crate::scene::parse_scene;
use crate::world::World;

/// A scene file in a fresh temporary folder, with `urdf` beside it.
pub(super) fn scene_with(name: &str, urdf: &str, scene: &str) -> World {
    let folder: PathBuf =
        std::env::temp_dir().join(format!("gantry-physics-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(folder.join("robot.urdf"), urdf).unwrap();
    let file = folder.join("scene.toml");
    let scene = parse_scene(&file, scene).unwrap();
    World::with_physics(scene, Default::default()).unwrap()
}

#[test]
fn a_dropped_box_falls_in_the_free_fall_time_and_rests_on_the_ground() {
    let (height, half) = (1.0, 0.05);
    let text = format!(
        "[simulation]\ndt = {dt}\nphysics = true\nground = true\n\
         [[obstacle]]\nname = \"box\"\nshape = {{ type = \"box\", size = [0.1, 0.1, 0.1] }}\n\
         position = [0, 0, {z}]\nmass = 1.0\n",
        dt = 1.0 / 240.0,
        z = height + half
    );
    let mut world = scene_with("box", &pendulum_urdf(1.0, 1.0, ""), &text);
    let box_ref = world.find_object("box").unwrap();
    let mut previous = (0.0, height + half);
    let mut landed = None;
    for _ in 0..480 {
        world.advance();
        let z = world
            .object_pose(box_ref, world.time())
            .unwrap()
            .translation
            .z;
        let t = world.time();
        if landed.is_none() && z - half <= 0.0 && previous.1 - half > 0.0 {
            let (t0, z0) = previous;
            landed = Some(t0 + (t - t0) * (z0 - half) / (z0 - z));
        }
        previous = (t, z);
    }
    let exact = (2.0 * height / 9.81_f64).sqrt();
    let landed = landed.expect("the box reached the ground");
    assert!(
        (landed / exact - 1.0).abs() < 0.01,
        "landed at {landed} s, closed form {exact} s"
    );
    let rest = world
        .object_pose(box_ref, world.time())
        .unwrap()
        .translation
        .z;
    assert!((rest - half).abs() < 0.005, "rests at z = {rest}");
}

#[test]
fn a_pendulum_bob_rests_on_the_ground_instead_of_passing_through() {
    // Hinge 0.5 m up, bob (a 0.1 m ball) 0.8 m below it: it hangs into the
    // ground, which must hold it up at its surface.
    let urdf = ball_pendulum();
    let text = "[simulation]\ndt = 0.004166666666666667\nphysics = true\nground = true\n\
                [[robot]]\nname = \"p\"\nurdf = \"robot.urdf\"\nposition = [0, 0, 0.5]\n\
                initial = { swing = 1.2 }\ncontrol = { gravity_compensation = false, kp = { swing = 0.0 }, kd = { swing = 0.5 } }\n";
    let mut world = scene_with("bob", &urdf, text);
    for _ in 0..(3.0 * 240.0) as usize {
        world.advance();
    }
    // Resting where the ball touches the ground: 0.5 − 0.8 cos q = 0.1.
    let q = world.robots[0].positions[0].abs();
    let resting = ((0.5_f64 - 0.1) / 0.8).acos();
    assert!(
        (q - resting).abs() < 0.02,
        "rests at {q} rad, the ground contact at {resting} rad"
    );
}

#[test]
fn a_robot_link_stops_at_an_obstacle_instead_of_passing_through() {
    // A pendulum released at 1 rad swings to −1 rad; a wall whose face is
    // at x = 0.5 stops its bob (a 0.1 m ball 0.8 m below the hinge) where
    // 0.8 sin|q| + 0.1 = 0.5, at q = −asin(0.5) = −0.524 rad.
    let urdf = ball_pendulum();
    let scene = |wall: &str| {
        format!(
            "[simulation]\ndt = 0.001\nphysics = true\n\
             [[robot]]\nname = \"p\"\nurdf = \"robot.urdf\"\n\
             initial = {{ swing = 1.0 }}\ncontrol = {{ gravity_compensation = false, kp = {{ swing = 0.0 }}, kd = {{ swing = 0.0 }} }}\n{wall}"
        )
    };
    let lowest = |name: &str, text: &str| {
        let mut world = scene_with(name, &urdf, text);
        let mut lowest = f64::INFINITY;
        for _ in 0..2500 {
            world.advance();
            lowest = lowest.min(world.robots[0].positions[0]);
        }
        lowest
    };
    let free = lowest("swing-free", &scene(""));
    assert!(
        (free + 1.0).abs() < 0.01,
        "without the wall it swings to {free}"
    );
    let wall = "[[obstacle]]\nname = \"wall\"\nshape = { type = \"box\", size = [0.2, 1, 2] }\nposition = [0.6, 0, 0]\n";
    let stopped = lowest("swing-wall", &scene(wall));
    let contact = -(0.5_f64).asin();
    assert!(
        stopped > contact - 0.03 && stopped < contact + 0.01,
        "stopped at {stopped}, the wall at {contact}"
    );
}

#[test]
fn collision_queries_see_a_free_body_where_it_fell() {
    // A box dropped from 1.5 m lands on the ground, away from the robot
    // (swung aside at q = 1.5); queried at q = 0, the robot's ball (z from
    // 0.05 to 0.25 at x = 1) is inside the box where it fell, and was clear
    // of it where it started.
    use gantry_plugin_api::abi::RobotId;
    let urdf = ball_pendulum();
    // The hinge 0.95 m up: the ball spans z 0.05..0.25 at x = 1 (q = 0).
    let text = "[simulation]\ndt = 0.004166666666666667\nphysics = true\nground = true\n\
                [[robot]]\nname = \"p\"\nurdf = \"robot.urdf\"\nposition = [1, 0, 0.95]\nmode = \"kinematic\"\ninitial = { swing = 1.5 }\n\
                [[obstacle]]\nname = \"box\"\nshape = { type = \"box\", size = [0.3, 0.3, 0.3] }\n\
                position = [1, 0, 1.5]\nmass = 1.0\n";
    let mut world = scene_with("free-collision", &urdf, text);
    let q = [0.0];
    let before = world.collision_at(RobotId(0), &q).unwrap();
    assert!(
        !before
            .robot
            .in_collision(&before.buffers.workspace, before.obstacles, 0.0)
    );
    for _ in 0..480 {
        world.advance();
    }
    let view = world.collision_at(RobotId(0), &q).unwrap();
    assert!(
        view.robot
            .in_collision(&view.buffers.workspace, view.obstacles, 0.0)
    );
}

/// A 3 kg payload 0.2 m out on a link of 2 kg whose centre of mass is
/// 0.1 m out (the test URDF below): 5 kg whose centre is at
/// (2 · 0.1 + 3 · 0.2) / 5 = 0.16 m, and an inertia about it larger by the
/// parallel-axis terms 2 · 0.06² + 3 · 0.04² = 0.012 kg·m² about x and y
/// (hand-derived); a payload on a link the robot lacks is refused naming
/// it.
#[test]
fn a_payload_adds_its_mass_to_its_link_by_the_parallel_axis_theorem() {
    let dir = std::env::temp_dir().join(format!("gantry-payload-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("rod.urdf");
    std::fs::write(
        &urdf,
        r#"<robot name="rod"><link name="base"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="rod"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="rod"><inertial><origin xyz="0 0 0.1"/><mass value="2.0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>"#,
    )
    .unwrap();
    let scene = |payload: &str| {
        let text = format!(
            "[[robot]]\nname = \"arm\"\nurdf = \"{}\"\n{payload}",
            urdf.display()
        );
        parse_scene(std::path::Path::new("test.toml"), &text)
    };
    let carried =
        scene("payload = { link = \"rod\", mass = 3.0, com = [0.0, 0.0, 0.2] }\n").unwrap();
    let body = &carried.robots[0].model.bodies[carried.robots[0].model.body_index("rod").unwrap()];
    assert!((body.mass - 5.0).abs() < 1e-12);
    assert!((body.com.z - 0.16).abs() < 1e-12, "{}", body.com);
    assert!(
        (body.inertia[(0, 0)] - 0.022).abs() < 1e-12,
        "{}",
        body.inertia
    );
    assert!((body.inertia[(1, 1)] - 0.022).abs() < 1e-12);
    assert!((body.inertia[(2, 2)] - 0.001).abs() < 1e-12);
    let error = scene("payload = { link = \"hand\", mass = 3.0 }\n")
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("payload") && error.contains("no link `hand`"),
        "{error}"
    );
    let error = scene("payload = { link = \"rod\", mass = -1.0 }\n")
        .unwrap_err()
        .to_string();
    assert!(error.contains("`mass`"), "{error}");
}
