mod floating;
mod physics;
mod sensing;

use gantry_plugin_api::abi::{ObjectKind, RobotId};
use nalgebra::Isometry3;

use super::*;
use crate::scene::keyframes::JointPath;
use crate::scene::parse_scene;

fn world() -> World {
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/robots/planar3.urdf");
    let text = format!(
        "[simulation]\ndt = 0.1\n[[robot]]\nname = \"arm\"\nurdf = \"{urdf}\"\n\
         [[obstacle]]\nname = \"ball\"\nshape = {{ type = \"sphere\", radius = 0.1 }}\n\
         [obstacle.trajectory]\nwaypoints = [{{ t = 0.0, position = [0, 0, 0] }}, {{ t = 2.0, position = [2, 0, 0] }}]\n"
    );
    World::new(parse_scene(std::path::Path::new("test.toml"), &text).unwrap())
}

#[test]
fn joints_move_toward_targets_at_most_at_their_velocity_limits() {
    let mut w = world();
    // planar3's limits: shoulder 2.0 rad/s, elbow 2.5, wrist 3.0; dt = 0.1.
    w.set_targets(RobotId(0), &[1.0, -0.1, 0.0]).unwrap();
    w.advance();
    let s = &w.robots[0];
    assert!(
        (s.positions[0] - 0.2).abs() < 1e-12,
        "clamped to 2.0 rad/s × 0.1 s"
    );
    assert!(
        (s.positions[1] + 0.1).abs() < 1e-12,
        "reached within one step"
    );
    assert!((s.velocities[0] - 2.0).abs() < 1e-12);
    assert!((s.velocities[1] + 1.0).abs() < 1e-12);
    assert!((w.time() - 0.1).abs() < 1e-15);
}

/// Robot `a` at the origin, and `b` facing it from x = 1.2 on a
/// trajectory that swings its shoulder from 1.5 rad (clear) at t = 0
/// to 0 (its links over a's at q = 0) at t = 2.
fn facing_arms() -> World {
    let arm = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/robots/planar3.urdf");
    let text = format!(
        "[simulation]\ndt = 0.1\n\
         [[robot]]\nname = \"a\"\nurdf = \"{arm}\"\n\
         [[robot]]\nname = \"b\"\nurdf = \"{arm}\"\nposition = [1.2, 0, 0]\nrpy = [0, 0, 3.141592653589793]\n\
         initial = {{ shoulder = 1.5 }}\n\
         [robot.trajectory]\nwaypoints = [{{ t = 0.0, q = {{ shoulder = 1.5 }} }}, {{ t = 2.0, q = {{ shoulder = 0.0 }} }}]\n"
    );
    World::new(parse_scene(std::path::Path::new("test.toml"), &text).unwrap())
}

fn collides(w: &mut World, robot: u32, q: &[f64], t: f64) -> bool {
    let view = w.collision_at(RobotId(robot), q).unwrap();
    view.robot
        .in_collision(&view.buffers.workspace, view.obstacles, t)
}

#[test]
fn other_robots_are_obstacles_where_their_paths_put_them() {
    let mut w = facing_arms();
    let straight = [0.0; 3];
    // b follows its scene trajectory: clear of a at first, over it at 2 s.
    assert!(!collides(&mut w, 0, &straight, 0.0));
    assert!(collides(&mut w, 0, &straight, 2.0));
    let view = w.collision_at(RobotId(0), &straight).unwrap();
    let pairs = view
        .robot
        .collisions(&view.buffers.workspace, view.obstacles, 2.0, false);
    assert!(pairs.iter().all(|c| c.other.starts_with("b/")), "{pairs:?}");
    // Halfway (shoulder 0.75 rad) b's arm points from (1.2, 0) toward
    // (0.54, −0.61): 0.2 m from the tip of a's links, which end at
    // (0.9, 0).
    assert!(!collides(&mut w, 0, &straight, 1.0));
    // The host drives b along its trajectory.
    for _ in 0..10 {
        w.advance();
    }
    assert!((w.robots[1].positions[0] - 0.75).abs() < 1e-9);
    // A shared plan replaces what the others see: b held at 1.5 rad.
    let held = JointPath::new(vec![0.0], vec![1.5, 0.0, 0.0], 3).unwrap();
    w.share_plan(RobotId(1), held).unwrap();
    assert!(!collides(&mut w, 0, &straight, 2.0));
    // a has no path: b's checks see it where it is, at every time.
    assert!(collides(&mut w, 1, &straight, 5.0));
    w.set_targets(RobotId(0), &[-1.5, 0.0, 0.0]).unwrap();
    for _ in 0..10 {
        w.advance();
    }
    assert!(!collides(&mut w, 1, &straight, 5.0));
    // A plan outside the joint limits is refused.
    let wild = JointPath::new(vec![0.0], vec![9.0, 0.0, 0.0], 3).unwrap();
    let error = w.share_plan(RobotId(1), wild).unwrap_err();
    assert!(error.to_string().contains("outside its limits"), "{error}");
}

#[test]
fn a_group_is_checked_with_its_members_where_the_query_puts_them() {
    let mut w = facing_arms();
    let (a, b) = (RobotId(0), RobotId(1));
    // b stretched over a: contact, whatever b's trajectory says.
    assert_eq!(w.group_clearance(&[a, b], &[0.0; 6], 0.0).unwrap(), 0.0);
    // b turned away by 1.5 rad: clear, by more than the bases' gap.
    let apart = [0.0, 0.0, 0.0, 1.5, 0.0, 0.0];
    let clearance = w.group_clearance(&[a, b], &apart, 2.0).unwrap();
    assert!(clearance > 0.1 && clearance.is_finite(), "{clearance}");
    // Afterwards b is back on its trajectory for everyone else.
    assert!(collides(&mut w, 0, &[0.0; 3], 2.0));
    let error = w.group_clearance(&[a, b], &[0.0; 5], 0.0).unwrap_err();
    assert!(
        error.to_string().contains("more than the 5 values"),
        "{error}"
    );
}

#[test]
fn a_floating_base_moves_where_it_is_set_and_a_fixed_one_is_refused() {
    let nao = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/robots/nao_like.urdf"
    );
    let arm = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/robots/planar3.urdf");
    let text = format!(
        "[[robot]]\nname = \"nao\"\nurdf = \"{nao}\"\nfloating_base = true\nposition = [0, 0, 0.33]\n\
         [[robot]]\nname = \"arm\"\nurdf = \"{arm}\"\n"
    );
    let mut w = World::new(parse_scene(std::path::Path::new("test.toml"), &text).unwrap());
    let nao = w.find_object("nao").unwrap();
    assert!((w.object_pose(nao, 0.0).unwrap().translation.z - 0.33).abs() < 1e-12);
    let moved = Isometry3::translation(0.1, 0.0, 0.3);
    w.set_base_pose(RobotId(0), moved).unwrap();
    assert_eq!(w.object_pose(nao, 0.0).unwrap(), moved);
    // Queries at a configuration use the moved base.
    let q = vec![0.0; w.scene.robots[0].model.dof()];
    let (_, buffers) = w.kinematics_at(RobotId(0), &q).unwrap();
    assert!(
        (buffers.workspace.frames[0].translation.vector - moved.translation.vector).norm() < 1e-12
    );
    let error = w.set_base_pose(RobotId(1), moved).unwrap_err();
    assert!(
        error.to_string().contains("robot `arm` has a fixed base"),
        "{error}"
    );
}

#[test]
fn an_obstacle_can_follow_a_path_in_a_given_time() {
    let text = "[[path]]\nname = \"loop\"\npoints = [{ position = [0, 0, 0] }, { position = [2, 0, 0] }, { position = [2, 1, 0] }]\n\
                [[obstacle]]\nname = \"cart\"\nshape = { type = \"sphere\", radius = 0.1 }\n\
                [obstacle.trajectory]\npath = \"loop\"\nduration = 6.0\n";
    let w = World::new(parse_scene(std::path::Path::new("test.toml"), text).unwrap());
    let cart = w.find_object("cart").unwrap();
    let path = w.find_object("loop").unwrap();
    // Arc length 3 m in 6 s: at t = 2 s, s = 1/3 of the way: (1, 0, 0).
    for (t, s) in [(0.0, 0.0), (2.0, 1.0 / 3.0), (5.0, 5.0 / 6.0), (9.0, 1.0)] {
        let at = w.object_pose(cart, t).unwrap().translation.vector;
        let on = w.path_pose(path, s).unwrap().translation.vector;
        assert!((at - on).norm() < 1e-9, "t = {t}: {at:?} vs {on:?}");
    }
    let bad = text.replace("duration = 6.0\n", "");
    let error = parse_scene(std::path::Path::new("test.toml"), &bad)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("a `path` to follow with its `duration`"),
        "{error}"
    );
}

#[test]
fn velocity_targets_move_joints_at_that_speed_until_position_targets_return() {
    let mut w = world();
    w.set_velocity_targets(RobotId(0), &[1.5, -0.5, 0.0])
        .unwrap();
    for _ in 0..4 {
        w.advance();
    }
    let s = &w.robots[0];
    assert!((s.positions[0] - 0.6).abs() < 1e-12, "{:?}", s.positions);
    assert!((s.positions[1] + 0.2).abs() < 1e-12, "{:?}", s.positions);
    assert!((s.velocities[0] - 1.5).abs() < 1e-12);
    // Over the shoulder's 2.0 rad/s limit: refused, targets kept.
    let error = w
        .set_velocity_targets(RobotId(0), &[2.5, 0.0, 0.0])
        .unwrap_err();
    assert!(error.to_string().contains("over its limit 2"), "{error}");
    assert!(w.robots[0].velocity_control);
    // Position targets take over again.
    w.set_targets(RobotId(0), &[0.6, -0.2, 0.0]).unwrap();
    w.advance();
    assert!(!w.robots[0].velocity_control);
    assert!(w.robots[0].velocities[0].abs() < 1e-12);
}

#[test]
fn refused_targets_leave_the_world_unchanged() {
    let mut w = world();
    for bad in [&[f64::NAN, 0.0, 0.0][..], &[3.0, 0.0, 0.0], &[0.0, 0.0]] {
        assert!(w.set_targets(RobotId(0), bad).is_err());
        assert_eq!(w.robots[0].targets, [0.0, 0.0, 0.0]);
    }
    assert!(matches!(
        w.set_targets(RobotId(9), &[0.0; 3]).unwrap_err(),
        Error::UnknownObject(_)
    ));
}

#[test]
fn moving_obstacles_are_where_their_trajectory_says() {
    let w = world();
    let ball = w.find_object("ball").unwrap();
    assert_eq!(ball.kind, ObjectKind::Obstacle);
    assert!((w.object_pose(ball, 0.5).unwrap().translation.x - 0.5).abs() < 1e-12);
    assert_eq!(w.object_name(ball).unwrap(), "ball");
    assert!(w.find_object("nothing").is_none());
}

#[test]
fn parallel_cylinders_side_by_side_are_as_far_apart_as_their_axes_say() {
    // The three holonomic discs of the formation scene (cylinders r 0.15,
    // 0.3 tall, end faces level) at an instant where our GJK once ended on
    // a flat tetrahedron and called two of them intersecting: base_a and
    // base_c are 7.14 mm apart, the distance between their axes less both
    // radii.
    let scene = crate::scene::load_scene(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/tcmp-mo-formation.toml"
    )))
    .unwrap();
    let mut world = World::new(scene);
    let before = [
        0.0667752584732418,
        0.16463523640253522,
        0.023332511562455,
        -0.1910832078146427,
        -0.2074923361937368,
        0.026447971402793438,
    ];
    let after = [
        0.06978574544157257,
        0.16499039882187128,
        0.026838949132321707,
        -0.1910611302308989,
        -0.20416885358704906,
        0.026070731399713613,
    ];
    let q: Vec<f64> = before
        .iter()
        .zip(&after)
        .map(|(a, b)| a + (b - a) * 0.25)
        .collect();
    let robots = [0, 1, 2].map(RobotId);
    let axes = ((q[0] - q[4]).powi(2) + (q[1] - q[5]).powi(2)).sqrt();
    let clearance = world.group_clearance(&robots, &q, 24.8525).unwrap();
    assert!(
        (clearance - (axes - 0.3)).abs() < 1e-5,
        "{clearance} vs {}",
        axes - 0.3
    );
}

/// A one-link arm swinging about z with a 5 cm ball 1 m out, and a 5 cm
/// ball 1.12 m out on the x axis: over the swing from −0.5 to 0.6 rad the
/// gap is least, 2 cm, at 0 rad (hand-derived: 0.12 − 2 × 0.05). Sampled
/// every 0.11 rad the swing comes no nearer than 3.11 cm (at 0.05 rad), so
/// samples would pass a 2.5 cm margin; the certified walk does not, and
/// passes a 1.5 cm one. The sweep bound is the ball's reach, 1.05 m.
#[test]
fn a_certified_edge_check_finds_the_margin_broken_between_samples() {
    let dir = std::env::temp_dir().join(format!("gantry-edge-clear-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("swing.urdf");
    std::fs::write(
        &urdf,
        r#"<robot name="swing"><link name="base"/>
  <joint name="swing" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="arm"><collision><origin xyz="1 0 0"/><geometry><sphere radius="0.05"/></geometry></collision></link>
</robot>"#,
    )
    .unwrap();
    let text = format!(
        "[[robot]]\nname = \"arm\"\nurdf = \"{}\"\n[[obstacle]]\nname = \"ball\"\n\
         shape = {{ type = \"sphere\", radius = 0.05 }}\nposition = [1.12, 0, 0]\n",
        urdf.display()
    );
    let mut w = World::new(parse_scene(std::path::Path::new("test.toml"), &text).unwrap());
    let view = w.collision_at(RobotId(0), &[0.0]).unwrap();
    let bounds = view.robot.sweep_bounds();
    assert!((bounds[0] - 1.05).abs() < 1e-6, "{bounds:?}");
    let mut checker =
        crate::planning::Checker::new(view.model, view.base, view.robot, view.obstacles, 0.0);
    let gap_at = |checker: &mut crate::planning::Checker<'_>, q: f64| {
        checker
            .workspace
            .forward(checker.model, &checker.base, &[q])
            .unwrap();
        checker
            .collision
            .min_distance(&checker.workspace, checker.obstacles, 0.0)
            .unwrap()
            .distance
    };
    let sampled = (0..=10)
        .map(|k| gap_at(&mut checker, -0.5 + 0.11 * k as f64))
        .fold(f64::INFINITY, f64::min);
    assert!((sampled - 0.0311).abs() < 1e-3, "sampled gap {sampled}");
    assert!(!checker.edge_clear(&[-0.5], &[0.6], 0.025));
    assert!(checker.edge_clear(&[-0.5], &[0.6], 0.015));
    // The least gap is where the hand derivation puts it.
    assert!((gap_at(&mut checker, 0.0) - 0.02).abs() < 1e-6);
}

#[test]
fn an_unknown_obstacle_is_hidden_from_the_controllers_but_not_from_the_checks() {
    // planar3 stretched along x at q = 0 passes through the `hidden` box
    // (`known = false`); the `seen` one stands aside.
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/robots/planar3.urdf");
    let text = format!(
        "[[robot]]\nname = \"arm\"\nurdf = \"{urdf}\"\n\
         [[obstacle]]\nname = \"seen\"\nshape = {{ type = \"box\", size = [0.05, 0.05, 0.05] }}\nposition = [0.3, 0.5, 0.1]\n\
         [[obstacle]]\nname = \"hidden\"\nknown = false\nshape = {{ type = \"box\", size = [0.05, 0.05, 0.05] }}\nposition = [0.3, 0, 0.1]\n"
    );
    let scene = parse_scene(std::path::Path::new("test.toml"), &text).unwrap();
    let mut w = World::new(scene.clone());
    assert!(w.find_object("seen").is_some());
    assert!(
        w.find_object("hidden").is_none(),
        "the controllers do not know it"
    );
    let hidden = ObjectRef {
        kind: ObjectKind::Obstacle,
        index: 1,
    };
    assert!(w.object_pose(hidden, 0.0).is_err());
    assert!(w.object_name(hidden).is_err());
    let q = [0.0, 0.0, 0.0];
    assert!(
        !collides(&mut w, 0, &q, 0.0),
        "the controllers' queries do not see it"
    );
    // What the run's checks build from the scene sees it.
    let mut meshes = crate::collision::MeshCache::default();
    let everything = crate::collision::CollisionWorld::from_scene(&scene, &mut meshes).unwrap();
    let model = &scene.robots[0].model;
    let mut ws = crate::kinematics::Workspace::new(model);
    ws.forward(model, &scene.robots[0].base, &q).unwrap();
    assert!(everything.robots[0].in_collision(&ws, &everything.obstacles, 0.0));
}
