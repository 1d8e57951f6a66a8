//! Sensors against closed forms: depths of planes and spheres, projected
//! areas, orthographic extents, mesh and analytic shapes alike, proximity
//! distances.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::raycast::{Placed, RayScene, Target};
use super::{DepthCamera, DepthImage, Projection, ProximitySensor, Volume};
use crate::collision::MeshCache;

fn scene(shapes: Vec<(Isometry3<f64>, Target)>) -> RayScene {
    let owners = (0..shapes.len()).map(|k| format!("shape{k}")).collect();
    let shapes = shapes
        .into_iter()
        .enumerate()
        .map(|(owner, (pose, target))| Placed {
            pose,
            target,
            owner,
        })
        .collect();
    RayScene { shapes, owners }
}

fn at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::translation(x, y, z)
}

fn camera(projection: Projection) -> DepthCamera {
    DepthCamera {
        width: 320,
        height: 240,
        projection,
        near: 0.05,
        far: 10.0,
    }
}

const PERSPECTIVE: Projection = Projection::Perspective {
    fov_y: std::f64::consts::FRAC_PI_3,
};

fn render(camera: &DepthCamera, scene: &RayScene, threads: usize) -> DepthImage {
    let mut image = DepthImage::new();
    camera.render(&Isometry3::identity(), scene, threads, &mut image);
    image
}

fn seen(image: &DepthImage) -> usize {
    image.depth.iter().filter(|d| d.is_finite()).count()
}

#[test]
fn a_box_face_has_one_depth_and_its_projected_area() {
    // A 1 m square face 1.9 m ahead, square to the optical axis.
    let cam = camera(PERSPECTIVE);
    let s = scene(vec![(at(0.0, 0.0, 2.0), Target::Box([0.5, 0.5, 0.1]))]);
    let image = render(&cam, &s, 1);
    for d in image.depth.iter().filter(|d| d.is_finite()) {
        assert!((d - 1.9).abs() < 1e-5, "{d}");
    }
    // f = 120 px / tan 30°: the face spans 2 f 0.5 / 1.9 pixels each way.
    let f = 120.0 / (std::f64::consts::PI / 6.0).tan();
    let side = 2.0 * f * 0.5 / 1.9;
    let expected = side * side;
    let got = seen(&image) as f64;
    assert!(
        (got / expected - 1.0).abs() < 0.02,
        "{got} pixels, {expected} expected"
    );
}

#[test]
fn a_sphere_shows_its_nearest_point_and_its_projected_disc() {
    let cam = camera(PERSPECTIVE);
    let s = scene(vec![(at(0.0, 0.0, 3.0), Target::Sphere(0.5))]);
    let image = render(&cam, &s, 1);
    let nearest = image.depth.iter().copied().fold(f32::INFINITY, f32::min);
    assert!((nearest - 2.5).abs() < 2e-3, "{nearest}");
    // The silhouette of a sphere of radius r at distance d on the axis is a
    // disc of angular radius asin(r/d): f tan(asin(r/d)) pixels.
    let f = 120.0 / (std::f64::consts::PI / 6.0).tan();
    let radius = f * (0.5_f64 / 3.0).asin().tan();
    let expected = std::f64::consts::PI * radius * radius;
    let got = seen(&image) as f64;
    assert!(
        (got / expected - 1.0).abs() < 0.03,
        "{got} pixels, {expected} expected"
    );
}

#[test]
fn an_orthographic_camera_sees_true_sizes() {
    // 2 m over 240 rows: a 1 m square covers 120 × 120 pixels.
    let cam = camera(Projection::Orthographic { height: 2.0 });
    let s = scene(vec![(at(0.3, -0.2, 4.0), Target::Box([0.5, 0.5, 0.5]))]);
    let image = render(&cam, &s, 1);
    assert!(
        (seen(&image) as f64 / 14_400.0 - 1.0).abs() < 0.02,
        "{}",
        seen(&image)
    );
    assert!(
        image
            .depth
            .iter()
            .filter(|d| d.is_finite())
            .all(|d| (d - 3.5).abs() < 1e-5)
    );
}

#[test]
fn capsules_and_cylinders_meet_rays_where_their_surfaces_are() {
    // Side-on, the capsule's nearest point is its radius short of its axis;
    // end-on, the cylinder's cap is a flat disc of its radius.
    let cam = camera(Projection::Orthographic { height: 2.0 });
    let side_on = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
    let capsule = scene(vec![(
        Isometry3::from_parts(Translation3::new(0.0, 0.0, 3.0), side_on),
        Target::Capsule(0.2, 0.3),
    )]);
    let image = render(&cam, &capsule, 1);
    let nearest = image.depth.iter().copied().fold(f32::INFINITY, f32::min);
    assert!((nearest - 2.8).abs() < 1e-3, "{nearest}");
    // Silhouette: a 0.4 × 0.6 rectangle plus a disc of radius 0.2, in
    // pixels of 1/120 m.
    let area = (0.4 * 0.6 + std::f64::consts::PI * 0.04) * 120.0 * 120.0;
    assert!(
        (seen(&image) as f64 / area - 1.0).abs() < 0.03,
        "{} vs {area}",
        seen(&image)
    );
    let cylinder = scene(vec![(at(0.0, 0.0, 3.0), Target::Cylinder(0.25, 0.5))]);
    let image = render(&cam, &cylinder, 1);
    assert!(
        image
            .depth
            .iter()
            .filter(|d| d.is_finite())
            .all(|d| (d - 2.5).abs() < 1e-5)
    );
    let disc = std::f64::consts::PI * 0.0625 * 120.0 * 120.0;
    assert!(
        (seen(&image) as f64 / disc - 1.0).abs() < 0.03,
        "{} vs {disc}",
        seen(&image)
    );
}

#[test]
fn a_mesh_cube_and_a_box_give_the_same_image() {
    // The unit-cube STL fixture (corners 0 and 1), shifted to centre it,
    // against the closed-form box: parry's BVH ray cast and the slab test.
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenes/robots/meshes/fixtures/cube.stl");
    let mesh = MeshCache::default()
        .mesh(&file, &Vector3::repeat(1.0), false)
        .unwrap();
    let turn = UnitQuaternion::from_euler_angles(0.3, -0.4, 0.5);
    let centre = Isometry3::from_parts(Translation3::new(0.2, 0.1, 3.0), turn);
    let cam = camera(PERSPECTIVE);
    let boxed = render(&cam, &scene(vec![(centre, Target::Box([0.5; 3]))]), 1);
    let meshed = render(
        &cam,
        &scene(vec![(centre * at(-0.5, -0.5, -0.5), Target::Mesh(mesh))]),
        1,
    );
    let mut differing = 0;
    for (a, b) in boxed.depth.iter().zip(&meshed.depth) {
        match (a.is_finite(), b.is_finite()) {
            (true, true) => assert!((a - b).abs() < 1e-4, "{a} vs {b}"),
            (false, false) => {}
            // Rays grazing an edge may fall either side.
            _ => differing += 1,
        }
    }
    assert!(seen(&boxed) > 5000);
    assert!(
        differing < seen(&boxed) / 100,
        "{differing} silhouette pixels differ"
    );
}

#[test]
fn more_threads_give_the_same_image_and_points_lie_on_the_surface() {
    let cam = camera(PERSPECTIVE);
    let s = scene(vec![
        (at(0.0, 0.0, 2.0), Target::Box([0.5, 0.5, 0.1])),
        (at(0.4, 0.3, 1.5), Target::Sphere(0.2)),
    ]);
    let one = render(&cam, &s, 1);
    assert_eq!(one, render(&cam, &s, 2));
    assert_eq!(one, render(&cam, &s, 7));
    // Seen from (1, 0, 0) turned: the cloud is in world coordinates.
    let pose = Isometry3::translation(1.0, 0.0, 0.0);
    let mut moved = DepthImage::new();
    let shifted = scene(vec![(at(1.0, 0.0, 2.0), Target::Box([0.5, 0.5, 0.1]))]);
    cam.render(&pose, &shifted, 2, &mut moved);
    let cloud = moved.point_cloud(&cam, &pose);
    assert_eq!(cloud.len(), seen(&moved));
    for p in &cloud {
        assert!(
            (p.z - 1.9).abs() < 1e-5 && (p.x - 1.0).abs() <= 0.5 + 1e-6 && p.y.abs() <= 0.5 + 1e-6,
            "{p:?}"
        );
    }
}

#[test]
fn proximity_sensors_find_the_nearest_surface_in_their_volume() {
    let s = scene(vec![
        (at(0.0, 0.0, 2.0), Target::Box([0.5, 0.5, 0.1])),
        (at(0.6, 0.0, 1.0), Target::Sphere(0.1)),
    ]);
    let ray = ProximitySensor {
        volume: Volume::Ray,
        range: 3.0,
        rays: 8,
    };
    let found = ray.detect(&Isometry3::identity(), &s).unwrap();
    assert!(
        (found.distance - 1.9).abs() < 1e-5 && found.object == "shape0",
        "{found:?}"
    );
    // A 40° cone also takes in the sphere, 31° off the axis, and its
    // nearest surface, |(0.6, 0, 1)| − 0.1 away.
    let cone = ProximitySensor {
        volume: Volume::Cone {
            half_angle: 40f64.to_radians(),
        },
        range: 3.0,
        rays: 32,
    };
    let found = cone.detect(&Isometry3::identity(), &s).unwrap();
    let exact = (0.36f64 + 1.0).sqrt() - 0.1;
    assert_eq!(found.object, "shape1");
    assert!(
        (found.distance - exact).abs() < 5e-3,
        "{} vs {exact}",
        found.distance
    );
    assert!((found.point - Vector3::new(0.6, 0.0, 1.0)).norm() - 0.1 < 1e-4);
    // Out of range, or looking away: nothing.
    let short = ProximitySensor { range: 1.5, ..ray };
    assert!(short.detect(&Isometry3::identity(), &s).is_none());
    let away = Isometry3::rotation(Vector3::x() * std::f64::consts::PI);
    assert!(cone.detect(&away, &s).is_none());
    let pyramid = ProximitySensor {
        volume: Volume::Pyramid {
            half_x: 0.3,
            half_y: 0.3,
        },
        range: 3.0,
        rays: 9,
    };
    assert_eq!(pyramid.directions().len(), 81);
    assert_eq!(
        pyramid.detect(&Isometry3::identity(), &s).unwrap().object,
        "shape0"
    );
}
