//! Depth images per second: a 320 × 240 perspective depth camera looking
//! at the LWR4 and the window wall of `scenes/planning/lwr_window.toml`,
//! on one core and on every core, with capsule links and with the
//! 15k-triangle mesh links: `cargo bench -p gantry-host --bench sensors`.

use std::path::Path;
use std::time::Instant;

use gantry_host::collision::MeshCache;
use gantry_host::kinematics::Workspace;
use gantry_host::scene::{RobotModel, load_scene};
use gantry_host::sensors::raycast::RayScene;
use gantry_host::sensors::{DepthCamera, DepthImage, Projection, look_at};
use nalgebra::Vector3;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
    let mut scene =
        load_scene(&root.join("planning/lwr_window.toml")).expect("the window scene loads");
    let camera = DepthCamera {
        width: 320,
        height: 240,
        projection: Projection::Perspective {
            fov_y: 60f64.to_radians(),
        },
        near: 0.05,
        far: 10.0,
    };
    let pose = look_at(Vector3::new(-1.2, 1.0, 1.1), Vector3::new(0.25, 0.0, 0.55));
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    println!("320x240 depth images of the LWR4 and the window wall:");
    let mesh_arm = RobotModel::from_file(&root.join("robots/lwr4_mesh.urdf")).expect("mesh arm");
    for (label, model) in [
        ("capsule links", scene.robots[0].model.clone()),
        ("mesh links", mesh_arm),
    ] {
        scene.robots[0].model = model;
        let robot = &scene.robots[0];
        let mut ws = Workspace::new(&robot.model);
        let q = [0.3, 0.6, 0.0, -1.2, 0.2, 0.7, 0.0];
        ws.forward(&robot.model, &robot.base, &q).expect("FK");
        let poses: Vec<_> = scene
            .obstacles
            .iter()
            .map(|o| o.motion.sample(0.0))
            .collect();
        let rays = RayScene::build(&scene, &[&ws], |k| poses[k], &mut MeshCache::default())
            .expect("shapes");
        let mut image = DepthImage::new();
        for threads in [1, cores] {
            camera.render(&pose, &rays, threads, &mut image); // warm-up
            let (start, mut frames) = (Instant::now(), 0);
            while start.elapsed().as_secs_f64() < 3.0 {
                camera.render(&pose, &rays, threads, &mut image);
                frames += 1;
            }
            let rate = f64::from(frames) / start.elapsed().as_secs_f64();
            let seen = image.depth.iter().filter(|d| d.is_finite()).count();
            println!(
                "  {label:<13} {threads} thread{}: {rate:>7.0} images/s ({:.2} ms each; {:.0} % of pixels see a surface)",
                if threads == 1 { " " } else { "s" },
                1e3 / rate,
                100.0 * seen as f64 / image.depth.len() as f64
            );
        }
    }
}
