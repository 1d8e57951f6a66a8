//! Sensors of a scene as the world reads them: mounted on links, moving
//! with the robot, and force/torque from the robot's inverse dynamics.

use nalgebra::Vector3;

use crate::sensors::DepthImage;

#[test]
fn scene_sensors_mounted_on_links_move_with_the_robot() {
    use crate::scene::parse_scene;
    use crate::world::World;
    // planar3: three 0.3 m-ish links in the xy plane. A proximity ray on
    // the base looking along +x sees the wall 1 m away; one on the wrist
    // looking down (+z of its frame turned to −z) sees the floor box.
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/robots/planar3.urdf");
    let text = format!(
        "[[robot]]\nname = \"arm\"\nurdf = \"{urdf}\"\n\
         [[obstacle]]\nname = \"wall\"\nshape = {{ type = \"box\", size = [0.1, 4, 4] }}\nposition = [1.05, 0, 0]\n\
         [[sensor]]\nname = \"ahead\"\ntype = \"proximity\"\nposition = [0, 0, 0.5]\nrpy = [0, 1.5707963267948966, 0]\nrange = 3\n\
         [[sensor]]\nname = \"cam\"\ntype = \"depth_camera\"\nrobot = \"arm\"\nlink = \"base\"\nrpy = [0, 1.5707963267948966, 0]\n\
         resolution = [64, 48]\nposition = [0, 0, 0.5]\n"
    );
    let mut world = World::new(parse_scene(std::path::Path::new("test.toml"), &text).unwrap());
    let found = world.proximity("ahead").unwrap().unwrap();
    assert_eq!(found.object, "wall");
    assert!((found.distance - 1.0).abs() < 1e-5, "{found:?}");
    let mut image = DepthImage::new();
    let (camera, pose) = world.depth_image("cam", &mut image).unwrap();
    assert_eq!((image.width, image.height), (64, 48));
    // Every pixel sees the wall, the centre one at depth 1.
    assert!(image.depth.iter().all(|d| d.is_finite()));
    assert!((image.depth[24 * 64 + 32] - 1.0).abs() < 1e-3);
    assert_eq!(image.point_cloud(&camera, &pose).len(), 64 * 48);
    // Errors name what is wrong.
    let error = world.proximity("nope").unwrap_err();
    assert!(
        error
            .to_string()
            .contains("no sensor `nope`; the scene's sensors: [ahead, cam]"),
        "{error}"
    );
    assert!(
        world
            .depth_image("ahead", &mut image)
            .unwrap_err()
            .to_string()
            .contains("not a depth camera")
    );
    let bad = text.replace("link = \"base\"", "link = \"nose\"");
    let error = parse_scene(std::path::Path::new("test.toml"), &bad)
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("sensor `cam`: robot `arm` has no link `nose`"),
        "{error}"
    );
}

#[test]
fn a_force_torque_sensor_measures_the_weight_and_the_centripetal_pull_beyond_its_joint() {
    use crate::scene::parse_scene;
    use crate::world::World;
    use gantry_plugin_api::abi::RobotId;
    // planar3 stretched along x: beyond the shoulder, 0.8 kg at 0.2 m,
    // 0.6 kg at 0.55 m and 0.3 kg at 0.8 m (Σm = 1.7 kg, Σmx = 0.73 kg·m).
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/robots/planar3.urdf");
    let text = format!(
        "[simulation]\ndt = 0.01\n[[robot]]\nname = \"arm\"\nurdf = \"{urdf}\"\n\
         [[sensor]]\nname = \"ft\"\ntype = \"force_torque\"\nrobot = \"arm\"\nlink = \"upper\"\n"
    );
    let mut world = World::new(parse_scene(std::path::Path::new("test.toml"), &text).unwrap());
    let g = 9.81;
    let (force, torque) = world.force_torque("ft").unwrap();
    // At rest the joint holds the weight up and its moment, −g Σmx about y.
    assert!(
        (force - Vector3::new(0.0, 0.0, 1.7 * g)).norm() < 1e-9,
        "{force:?}"
    );
    assert!(
        (torque - Vector3::new(0.0, -0.73 * g, 0.0)).norm() < 1e-9,
        "{torque:?}"
    );
    // Spinning at 1 rad/s about z (steady), it also pulls the links in:
    // −ω² Σmx along the arm, in the link's own axes.
    world
        .set_velocity_targets(RobotId(0), &[1.0, 0.0, 0.0])
        .unwrap();
    for _ in 0..5 {
        world.advance();
    }
    let (force, torque) = world.force_torque("ft").unwrap();
    assert!(
        (force - Vector3::new(-0.73, 0.0, 1.7 * g)).norm() < 1e-9,
        "{force:?}"
    );
    assert!(
        (torque - Vector3::new(0.0, -0.73 * g, 0.0)).norm() < 1e-9,
        "{torque:?}"
    );
}
