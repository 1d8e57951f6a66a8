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
    let obstacles = Obstacles::from_scene(&scene, &mut meshes, false).unwrap();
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
    assert_eq!(pairs.len(), 1);
    assert_eq!(
        (pairs[0].link.as_str(), pairs[0].other.as_str()),
        ("hand", "wall")
    );
    // The hand's face is 5 cm into the wall.
    let depth = pairs[0].depth.expect("box against box has a contact query");
    assert!((depth - 0.05).abs() < 1e-5, "{depth}");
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
    let error =
        super::triangle_mesh(&input[1..], file, &Vector3::new(1.0, 1.0, 1.0)).expect_err("refused");
    assert!(
        error.starts_with("mesh robots/meshes/broken.dae:"),
        "{error}"
    );
}

fn fixture(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenes/robots/meshes/fixtures")
        .join(name)
}

#[test]
fn mesh_fixtures_load_alike_in_every_format() {
    let mut meshes = MeshCache::default();
    for name in ["cube.stl", "cube_ascii.stl", "cube.obj", "cube.dae"] {
        let shape = meshes
            .mesh(&fixture(name), &Vector3::new(2.0, 1.0, 0.5), false)
            .unwrap();
        let mesh = shape.as_trimesh().expect("a triangle mesh");
        assert_eq!(mesh.indices().len(), 12, "{name}");
        let aabb = mesh.local_aabb();
        assert_eq!(
            (aabb.mins.to_array(), aabb.maxs.to_array()),
            ([0.0; 3], [2.0, 1.0, 0.5]),
            "{name}: scaled by (2, 1, 0.5)"
        );
    }
}

#[test]
fn a_mesh_and_a_rotated_box_touch_only_where_the_geometry_says() {
    use parry3d::math::{Pose, Rotation, Vector};
    use parry3d::query::ClosestPoints;
    use parry3d::shape::Cuboid;
    let mut meshes = MeshCache::default();
    let cube = meshes
        .mesh(&fixture("cube.stl"), &Vector3::new(1.0, 1.0, 1.0), false)
        .unwrap();
    let mesh = cube.as_trimesh().unwrap();
    // A bar turned 45° about z, pointing at the cube's vertical edge at
    // x = y = 1 from (1.2, 1.2): its end is 0.2√2 − a from the edge. Its
    // axis-aligned bound overlaps the cube either way.
    let pose = Pose::from_parts(
        Vector::new(1.2, 1.2, 0.5),
        Rotation::from_rotation_z(std::f32::consts::FRAC_PI_4),
    );
    for (a, expected) in [(0.25_f32, 0.2 * 2f32.sqrt() - 0.25), (0.3, 0.0)] {
        let bar = Cuboid::new(Vector::new(a, 0.05, 0.05));
        let touching = super::mesh::touching_triangle(mesh, &Pose::IDENTITY, &bar, &pose).is_some();
        assert_eq!(touching, expected == 0.0, "half length {a}");
        match super::mesh::closest_points(mesh, &Pose::IDENTITY, &bar, &pose, 1.0) {
            ClosestPoints::WithinMargin(p, q) => {
                assert!((p.distance(q) - expected).abs() < 1e-5, "{a}: {p} {q}");
                assert!(
                    (p - Vector::new(1.0, 1.0, p.z)).length() < 1e-5,
                    "on the edge: {p}"
                );
            }
            ClosestPoints::Intersecting => assert_eq!(expected, 0.0),
            ClosestPoints::Disjoint => panic!("within 1 m"),
        }
    }
}

#[test]
fn ignored_links_and_robots_that_do_not_collide_are_left_out() {
    // The wall's face at x = 1.5 and the hand box reaching x = q + 0.55.
    let touching_hand = [1.0, 0.0];
    let (model, robot, obstacles) = setup(WALL);
    assert!(robot.in_collision(&at(&model, &touching_hand), &obstacles, 0.0));
    for settings in ["ignore_links = [\"hand\"]", "collidable = false"] {
        let text = format!("{settings}\n{WALL}");
        let (model, robot, obstacles) = setup(&text);
        assert!(
            !robot.in_collision(&at(&model, &touching_hand), &obstacles, 0.0),
            "{settings}"
        );
    }
}

#[test]
fn a_convex_hull_is_never_farther_than_its_mesh() {
    // The LWR4 mesh links ripple by 3 % of their 0.06 m radius: their hulls
    // are up to ~2 mm larger, never smaller.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
    let scene = crate::scene::load_scene(&root.join("planning/lwr_window.toml")).unwrap();
    let model = RobotModel::from_file(&root.join("robots/lwr4_mesh.urdf")).unwrap();
    let mut meshes = MeshCache::default();
    let obstacles = Obstacles::from_scene(&scene, &mut meshes, false).unwrap();
    let hulls = crate::scene::CollisionOptions {
        convex_hulls: true,
        ..Default::default()
    };
    let exact = RobotCollision::new(&model, &Default::default(), &mut meshes).unwrap();
    let hull = RobotCollision::new(&model, &hulls, &mut meshes).unwrap();
    let mut rng = crate::rng::SplitMix64::new(3);
    let mut compared = 0;
    for _ in 0..40 {
        let q: Vec<f64> = (0..7).map(|_| rng.range(-1.5, 1.5)).collect();
        let ws = at(&model, &q);
        let (Some(e), Some(h)) = (
            exact.min_distance(&ws, &obstacles, 0.0),
            hull.min_distance(&ws, &obstacles, 0.0),
        ) else {
            continue;
        };
        // GJK on the hulls stops within ~1e-3 of the distance (f32).
        assert!(h.distance <= e.distance * 1.001, "{q:?}: {h:?} vs {e:?}");
        assert!(e.distance - h.distance < 0.0025, "{q:?}: {h:?} vs {e:?}");
        compared += 1;
    }
    assert!(compared > 30);
}

#[test]
fn parry_triangle_cuboid_closest_points_are_not_trusted() {
    // parry 0.31's `closest_points` on this triangle (a face of the unit
    // cube) and the 45° bar of the test above returns a pair 0.45 m apart
    // although `distance` says 0.0328 m; Gantry's GJK route gives the pair.
    use parry3d::math::{Pose, Rotation, Vector};
    use parry3d::query::{self, ClosestPoints};
    use parry3d::shape::{Cuboid, Triangle};
    let triangle = Triangle::new(
        Vector::new(1.0, 1.0, 0.0),
        Vector::new(0.0, 1.0, 1.0),
        Vector::new(1.0, 1.0, 1.0),
    );
    let pose = Pose::from_parts(
        Vector::new(1.2, 1.2, 0.5),
        Rotation::from_rotation_z(std::f32::consts::FRAC_PI_4),
    );
    let bar = Cuboid::new(Vector::new(0.25, 0.05, 0.05));
    let exact = 0.2 * 2f32.sqrt() - 0.25;
    let reached = |found| match found {
        ClosestPoints::WithinMargin(p, q) => p.distance(q),
        other => panic!("{other:?}"),
    };
    let stock = query::closest_points(&Pose::IDENTITY, &triangle, &pose, &bar, 1.0).unwrap();
    assert!(reached(stock) > 0.4, "parry fixed? then drop the GJK route");
    let ours = super::mesh::convex_closest_points(&Pose::IDENTITY, &triangle, &pose, &bar, 1.0);
    assert!((reached(ours) - exact).abs() < 1e-5);
}

#[test]
fn thin_triangles_five_millimetres_apart_do_not_touch() {
    // Two triangles of the Panda's link1 and link6 meshes (example-robot-
    // data, link1's frame) at a configuration coal measures 3.3 mm apart:
    // parry 0.31's `intersection_test` (GJK) said they intersect, its
    // `distance` says 4.75 mm.
    use parry3d::math::{Pose, Vector};
    use parry3d::shape::Triangle;
    let a = Triangle::new(
        Vector::new(-0.053404752, 0.013622073, -0.11847576),
        Vector::new(-0.054942023, 0.004025678, -0.19200045),
        Vector::new(-0.05476839, -0.00060218846, 0.007516771),
    );
    let b = Triangle::new(
        Vector::new(-0.053761166, -0.00054261275, -0.19537273),
        Vector::new(-0.048294462, 0.012960378, -0.19888486),
        Vector::new(-0.071166635, 0.008161871, -0.19404952),
    );
    let distance = parry3d::query::distance(&Pose::IDENTITY, &a, &Pose::IDENTITY, &b).unwrap();
    assert!(distance.distance > 0.004);
    let points = |t: &Triangle| [t.a, t.b, t.c].map(|v| Vector3::new(v.x, v.y, v.z).cast::<f64>());
    assert!(!super::mesh::triangles_intersect(points(&a), points(&b)));
    // Moved onto each other they do touch, also when coplanar.
    let shifted = points(&b).map(|p| p + Vector3::new(0.0, 0.0, 0.01));
    assert!(super::mesh::triangles_intersect(points(&a), shifted));
    let flat = |x: f64| {
        [
            Vector3::new(x, 0.0, 0.0),
            Vector3::new(x + 1.0, 0.0, 0.0),
            Vector3::new(x, 1.0, 0.0),
        ]
    };
    assert!(super::mesh::triangles_intersect(flat(0.0), flat(0.5)));
    assert!(!super::mesh::triangles_intersect(flat(0.0), flat(1.01)));
}
#[test]
fn a_triangle_near_a_cylinder_is_not_touching_it() {
    // A triangle of the Talos arm_6 collision mesh and the wrist F/T
    // cylinder (example-robot-data) at a configuration coal measures 4.1 mm
    // apart; a dense sampling of the triangle gives 4.637 mm to the solid
    // cylinder. parry 0.31's GJK said they intersect (in the mesh's frame).
    use parry3d::math::{Pose, Rotation, Vector};
    use parry3d::shape::{Cylinder, Triangle};
    let triangle = Triangle::new(
        Vector::new(0.016197938, 0.5490647, -0.31565365),
        Vector::new(0.017346218, 0.54656404, -0.31250066),
        Vector::new(0.023409918, 0.535901, -0.32627714),
    );
    let cylinder = Cylinder::new(0.00785, 0.0225);
    let pose = Pose::from_parts(
        Vector::new(0.02470589, 0.56085664, -0.32323575),
        Rotation::from_xyzw(-0.41753167, 0.002101996, 0.8731498, 0.25153992),
    );
    assert!(!super::mesh::convex_intersect(
        &Pose::IDENTITY,
        &triangle,
        &pose,
        &cylinder
    ));
    match super::mesh::convex_closest_points(&Pose::IDENTITY, &triangle, &pose, &cylinder, 1.0) {
        parry3d::query::ClosestPoints::WithinMargin(p, q) => {
            assert!((p.distance(q) - 0.004637).abs() < 2e-6, "{}", p.distance(q));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_capsule_around_a_mesh_holds_every_vertex_and_is_tight() {
    use parry3d::query::PointQuery;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/robots/meshes");
    let mut meshes = MeshCache::default();
    // The lumpy capsule of an LWR4 link: radius 0.06 plus its 3 % ripple.
    // The unit cube: no wider than the ball through its corners.
    for (file, widest) in [
        ("lwr4/link2.stl", 0.06 * 1.03 + 1e-4),
        ("fixtures/cube.stl", 0.8661),
    ] {
        let shape = meshes
            .mesh(&root.join(file), &Vector3::new(1.0, 1.0, 1.0), false)
            .unwrap();
        let mesh = shape.as_trimesh().unwrap();
        let (segment, r) = super::mesh::swept_bound(mesh);
        for v in mesh.vertices() {
            let projected = segment.project_local_point(*v, true).point;
            assert!(projected.distance(*v) <= r, "{file}: {v} outside");
        }
        assert!(r <= widest, "{file}: radius {r}");
    }
}

#[test]
fn closed_form_world_aabbs_match_parrys() {
    use parry3d::shape::SharedShape;
    let shapes = [
        SharedShape::cuboid(0.3, 0.1, 0.05),
        SharedShape::ball(0.2),
        SharedShape::capsule_z(0.15, 0.06),
        SharedShape::cylinder(0.2, 0.07),
    ];
    let mut rng = crate::rng::SplitMix64::new(9);
    for _ in 0..200 {
        let iso = Isometry3::new(
            Vector3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            ),
            Vector3::new(
                rng.range(-3.0, 3.0),
                rng.range(-3.0, 3.0),
                rng.range(-3.0, 3.0),
            ),
        );
        let frame = crate::kinematics::Frame::from_parts(
            iso.translation,
            iso.rotation.to_rotation_matrix(),
        );
        for shape in &shapes {
            let ours = super::world_aabb(shape, &frame).unwrap();
            let parry = shape.compute_aabb(&super::convert::frame(&frame));
            for (a, b) in [(ours.mins, parry.mins), (ours.maxs, parry.maxs)] {
                assert!(
                    (a - b).abs().max_element() < 1e-5,
                    "{:?}: {a} vs {b}",
                    shape.shape_type()
                );
            }
        }
    }
}

#[test]
fn mesh_box_distance_matches_an_exhaustive_search_over_every_triangle() {
    // The branch and bound (with its exact corner-over-face shortcut) must
    // find what GJK on each of the mesh's triangles in turn finds.
    use parry3d::math::{Pose, Rotation, Vector};
    use parry3d::query::ClosestPoints;
    use parry3d::shape::Cuboid;
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenes/robots/meshes/lwr4/link5.stl");
    let shape = MeshCache::default()
        .mesh(&file, &Vector3::repeat(1.0), false)
        .unwrap();
    let mesh = shape.as_trimesh().unwrap();
    let mut rng = crate::rng::SplitMix64::new(11);
    let mut r = |lo: f64, hi: f64| rng.range(lo, hi) as f32;
    let mut over_a_face = 0;
    for _ in 0..100 {
        let cuboid = Cuboid::new(Vector::new(r(0.02, 0.3), r(0.02, 0.3), r(0.02, 0.3)));
        let axis = Vector::new(r(-1.0, 1.0), r(-1.0, 1.0), r(-1.0, 1.0)).normalize();
        let pose = Pose::from_parts(
            Vector::new(r(-0.5, 0.5), r(-0.5, 0.5), r(-0.4, 0.6)),
            Rotation::from_scaled_axis(axis * r(0.0, 3.0)),
        );
        let other = super::gjk::Convex::rounded(&cuboid, &pose).unwrap();
        let exhaustive = (0..mesh.num_triangles() as u32)
            .map(|i| {
                let t = mesh.triangle(i);
                let triangle =
                    super::gjk::Convex::Triangle([t.a, t.b, t.c].map(super::gjk::to_f64));
                match super::gjk::rounded_separation(&(triangle, 0.0), &other, 10.0) {
                    super::gjk::Separation::Apart { distance, .. } => distance,
                    _ => 0.0,
                }
            })
            .fold(f64::INFINITY, f64::min);
        let found = super::mesh::closest_points(mesh, &Pose::IDENTITY, &cuboid, &pose, 10.0);
        match found {
            ClosestPoints::WithinMargin(a, b) => {
                let d = f64::from(a.distance(b));
                assert!((d - exhaustive).abs() < 2e-6, "{d} vs {exhaustive}");
                // The box's point is on its surface.
                let local = pose.inverse_transform_point(b).abs();
                let surface = (local - cuboid.half_extents).max_element();
                assert!(
                    surface.abs() < 1e-5,
                    "{local:?} vs {:?}",
                    cuboid.half_extents
                );
                over_a_face += usize::from(
                    (0..3)
                        .filter(|&k| (local[k] - cuboid.half_extents[k]).abs() < 1e-6)
                        .count()
                        == 1,
                );
            }
            ClosestPoints::Intersecting => assert_eq!(exhaustive, 0.0),
            ClosestPoints::Disjoint => panic!("nothing within 10 m"),
        }
    }
    // Both kinds of nearest feature were met: box faces and box edges.
    eprintln!("{over_a_face} of 100 nearest points inside a box face");
    assert!((10..90).contains(&over_a_face), "{over_a_face}");
}

#[test]
fn spheres_hold_a_capsule_from_end_to_end_and_overhang_it_by_at_most_3_percent() {
    // A head-sized capsule (radius 5.5 cm, segment 3 cm along y) raised
    // 6.4 cm in its link: spacing at most r/2 makes 2 gaps of 1.5 cm, so 3
    // spheres of radius √(5.5² + 0.75²) cm centred at y = −1.5, 0, 1.5 cm.
    let (r, half) = (0.055, 0.015);
    let capsule = parry3d::shape::SharedShape::capsule_y(half as f32, r as f32);
    let local = Isometry3::translation(0.0, 0.0, 0.064);
    let spheres = super::spheres_of_shape(5, &local, &capsule);
    assert_eq!(spheres.len(), 3);
    let radius = (r * r + 0.0075f64 * 0.0075).sqrt();
    for (s, y) in spheres.iter().zip([-0.015, 0.0, 0.015]) {
        assert_eq!(s.body, 5);
        assert!(
            (s.center - Vector3::new(0.0, y, 0.064)).norm() < 1e-7,
            "{:?}",
            s.center
        );
        assert!((s.radius - radius).abs() < 1e-7 && s.radius <= 1.031 * r);
    }
    // Every point of the capsule, by hand: a point of the segment plus an
    // offset of length at most r (the caps' tips among them).
    let mut rng = crate::rng::SplitMix64::new(11);
    for k in 0..3000 {
        let along = if k < 2 {
            [-half, half][k]
        } else {
            half * (2.0 * rng.unit() - 1.0)
        };
        let offset = if k < 2 {
            Vector3::new(0.0, [-r, r][k], 0.0)
        } else {
            let d = Vector3::new(
                2.0 * rng.unit() - 1.0,
                2.0 * rng.unit() - 1.0,
                2.0 * rng.unit() - 1.0,
            );
            d.normalize() * r * rng.unit().cbrt()
        };
        let p = Vector3::new(0.0, along, 0.064) + offset;
        assert!(
            spheres
                .iter()
                .any(|s| (p - s.center).norm() <= s.radius + 1e-7),
            "{p:?} is in no sphere"
        );
    }
}

#[test]
fn spheres_hold_a_sole_sized_box_in_pieces_of_its_thinnest_side() {
    // A 16 × 8 × 1.5 cm box turned and moved in its link: pieces of
    // max(1.5 cm, 16/8 cm, 1 cm) = 2 cm, so 8 × 4 × 1 spheres of radius
    // |(2, 2, 1.5)| / 2 cm, and every point of the box in one of them.
    let (mins, maxs) = (
        Vector3::new(-0.08, -0.04, -0.0075),
        Vector3::new(0.08, 0.04, 0.0075),
    );
    let local = Isometry3::new(Vector3::new(0.01, 0.0, -0.03), Vector3::new(0.0, 0.0, 0.4));
    let cuboid = parry3d::shape::SharedShape::cuboid(0.08, 0.04, 0.0075);
    let spheres = super::spheres_of_shape(3, &local, &cuboid);
    assert_eq!(spheres.len(), 32);
    let radius = (0.02f64.powi(2) * 2.0 + 0.015f64.powi(2)).sqrt() / 2.0;
    for s in &spheres {
        assert_eq!(s.body, 3);
        // The shape is held in f32.
        assert!((s.radius - radius).abs() < 1e-7, "{}", s.radius);
    }
    let mut rng = crate::rng::SplitMix64::new(7);
    for k in 0..2000 {
        // The corners first, then points throughout.
        let t = if k < 8 {
            Vector3::new((k & 1) as f64, ((k >> 1) & 1) as f64, (k >> 2) as f64)
        } else {
            Vector3::new(rng.unit(), rng.unit(), rng.unit())
        };
        // The point in the link frame, by hand: turned 0.4 rad about z,
        // then moved by the offset.
        let b = mins + (maxs - mins).component_mul(&t);
        let (sin, cos) = 0.4f64.sin_cos();
        let p = Vector3::new(
            cos * b.x - sin * b.y + 0.01,
            sin * b.x + cos * b.y,
            b.z - 0.03,
        );
        assert!(
            spheres
                .iter()
                .any(|s| (p - s.center).norm() <= s.radius + 1e-7),
            "{p:?} is in no sphere"
        );
    }
}
