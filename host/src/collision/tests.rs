//! Collision verdicts and distances against hand-computed geometry.

use nalgebra::{Isometry3, Vector3};

use super::{MeshCache, Obstacles, RobotCollision};
use crate::kinematics::Workspace;
use crate::scene::{RobotModel, parse_scene};

const SLIDER: &str = r#"<robot name="slider">
  <link name="base"/>
  <joint name="x" type="prismatic"><parent link="base"/><child link="ball"/>
    <axis xyz="1 0 0"/><limit lower="-5" upper="5" velocity="1" effort="1"/></joint>
  <link name="ball"><collision><geometry><sphere radius="0.1"/></geometry></collision></link>
  <joint name="bend" type="revolute"><parent link="ball"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <link name="arm"/>
  <joint name="reach" type="fixed"><parent link="arm"/><child link="hand"/><origin xyz="0.5 0 0"/></joint>
  <link name="hand"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
</robot>"#;

fn setup(obstacles: &str) -> (RobotModel, RobotCollision, Obstacles) {
    let dir = std::env::temp_dir().join(format!(
        "gantry-collision-{}-{}",
        std::process::id(),
        obstacles.len()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("slider.urdf"), SLIDER).unwrap();
    let text = format!("[[robot]]\nname = \"s\"\nurdf = \"slider.urdf\"\n{obstacles}");
    let scene = parse_scene(&dir.join("scene.toml"), &text).unwrap();
    let mut meshes = MeshCache::default();
    let model = scene.robots[0].model.clone();
    let robot = RobotCollision::new(&model, &scene.robots[0].collision, &mut meshes).unwrap();
    let obstacles = Obstacles::from_scene(&scene, &mut meshes).unwrap();
    (model, robot, obstacles)
}

fn at(model: &RobotModel, q: &[f64]) -> Workspace {
    let mut ws = Workspace::new(model);
    ws.forward(model, &Isometry3::identity(), q).unwrap();
    ws
}

const WALL: &str = "[[obstacle]]\nname = \"wall\"\nshape = { type = \"box\", size = [1.0, 1.0, 1.0] }\nposition = [2.0, 0.0, 0.0]\n";

#[test]
fn distance_to_a_box_is_the_gap_between_the_surfaces() {
    let (model, robot, obstacles) = setup(WALL);
    // The sphere (r 0.1) at x = q, the wall's face at x = 1.5; the hand box
    // (half 0.05) at x = q + 0.5 with the arm straight.
    for q in [-1.0, 0.0, 0.4] {
        let p = robot
            .min_distance(&at(&model, &[q, 0.0]), &obstacles, 0.0)
            .unwrap();
        let expected = 1.5 - (q + 0.55);
        assert!((p.distance - expected).abs() < 1e-5, "q {q}: {p:?}");
        assert_eq!(p.pair, ("hand".to_owned(), "wall".to_owned()));
        assert!(
            (p.points.0.x - (q + 0.55)).abs() < 1e-5 && (p.points.1.x - 1.5).abs() < 1e-5,
            "{p:?}"
        );
    }
    // Bent back by 180°, the hand is behind: the ball is closest.
    let p = robot
        .min_distance(&at(&model, &[0.2, std::f64::consts::PI]), &obstacles, 0.0)
        .unwrap();
    assert_eq!(p.pair.0, "ball");
    assert!((p.distance - (1.5 - 0.3)).abs() < 1e-5, "{p:?}");
}

#[test]
fn contacts_are_found_and_named() {
    let (model, robot, obstacles) = setup(WALL);
    assert!(
        robot
            .collisions(&at(&model, &[0.9, 0.0]), &obstacles, 0.0, false)
            .is_empty()
    );
    // Hand reaches x = 1.0 + 0.55 > 1.5: contact.
    let pairs = robot.collisions(&at(&model, &[1.0, 0.0]), &obstacles, 0.0, false);
    assert_eq!(pairs, [("hand".to_owned(), "wall".to_owned())]);
    // Deeper: both the ball and the hand, or only the first with first_only.
    let pairs = robot.collisions(&at(&model, &[1.45, 0.0]), &obstacles, 0.0, false);
    assert_eq!(pairs.len(), 2);
    assert_eq!(
        robot
            .collisions(&at(&model, &[1.45, 0.0]), &obstacles, 0.0, true)
            .len(),
        1
    );
}

#[test]
fn moving_obstacles_are_checked_where_they_are_at_the_given_time() {
    let moving = "[[obstacle]]\nname = \"ball\"\nshape = { type = \"sphere\", radius = 0.2 }\n\
                  [obstacle.trajectory]\nwaypoints = [{ t = 0.0, position = [3.0, 0.0, 0.0] }, { t = 2.0, position = [1.0, 0.0, 0.0] }]\n";
    let (model, robot, obstacles) = setup(moving);
    let ws = at(&model, &[0.0, 0.0]);
    // At t the obstacle is at x = 3 - t; gap to the hand's face (x 0.55).
    for t in [0.0, 1.0, 1.5] {
        let p = robot.min_distance(&ws, &obstacles, t).unwrap();
        let expected = (3.0 - t) - 0.2 - 0.55;
        assert!((p.distance - expected).abs() < 1e-5, "t {t}: {p:?}");
    }
    assert!(robot.collisions(&ws, &obstacles, 1.0, true).is_empty());
    // Hand face at 0.7 + 0.55 = 1.25, the ball's surface at 1.5 - 0.2 = 1.3.
    assert!(
        robot
            .collisions(&at(&model, &[0.7, 0.0]), &obstacles, 1.5, true)
            .is_empty()
    );
    // Hand face at 1.35: they overlap.
    assert!(
        !robot
            .collisions(&at(&model, &[0.8, 0.0]), &obstacles, 1.5, true)
            .is_empty()
    );
}

#[test]
fn self_collision_pairs_skip_parent_and_child_links() {
    let (model, robot, obstacles) = setup("");
    // ball and hand are not adjacent (the shapeless `arm` link sits
    // between them): their pair is checked; they are 0.35 m apart.
    assert_eq!(robot.self_pairs, [(0, 1)]);
    assert!(
        robot
            .collisions(&at(&model, &[0.0, 0.0]), &obstacles, 0.0, false)
            .is_empty()
    );
}

#[test]
fn a_collada_file_that_crashed_mesh_loader_is_an_error_naming_the_file() {
    // Found by `cargo fuzz run mesh`: mesh-loader 0.1.13 indexes out of
    // bounds on it. The first byte picked the format (1 = COLLADA).
    let input = include_bytes!("../../fuzz/regressions/collada-index-out-of-bounds.bin");
    let file = std::path::Path::new("robots/meshes/broken.dae");
    let error = super::triangle_mesh(&input[1..], file, &Vector3::new(1.0, 1.0, 1.0))
        .expect_err("refused");
    assert!(
        error.starts_with("mesh robots/meshes/broken.dae:"),
        "{error}"
    );
}
