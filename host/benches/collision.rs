//! Per-call cost of collision checking on the 7-DOF LWR4 among the four
//! boxes of `scenes/planning/lwr_window.toml`, over 64 pseudo-random
//! configurations, with capsule links (`lwr4.urdf`) and with triangle-mesh
//! links (`lwr4_mesh.urdf`, 15 040 triangles): the full check (obstacles,
//! then self-collision, stopping at the first contact), the check against
//! the boxes alone, and the exact minimum distance to the boxes:
//! `cargo bench -p gantry-host --bench collision`.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use gantry_host::collision::{CollisionWorld, MeshCache, RobotCollision};
use gantry_host::kinematics::Workspace;
use gantry_host::rng::SplitMix64;
use gantry_host::scene::{RobotModel, load_scene};

fn collision(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
    let scene = load_scene(&root.join("planning/lwr_window.toml")).expect("the window scene loads");
    let robot = &scene.robots[0];
    let mut meshes = MeshCache::default();
    let obstacles = CollisionWorld::from_scene(&scene, &mut meshes)
        .expect("obstacles")
        .obstacles;
    let mesh_arm = RobotModel::from_file(&root.join("robots/lwr4_mesh.urdf")).expect("mesh arm");
    let mut rng = SplitMix64::new(7);
    let qs: Vec<Vec<f64>> = (0..64)
        .map(|_| {
            robot
                .model
                .joints
                .iter()
                .map(|j| rng.range(j.limits.lower, j.limits.upper))
                .collect()
        })
        .collect();
    for (label, model) in [("capsules", &robot.model), ("meshes", &mesh_arm)] {
        let shapes =
            RobotCollision::new(model, &robot.collision, &mut meshes).expect("collision shapes");
        let mut ws = Workspace::new(model);
        let mut i = 0;
        let mut next = move || {
            i = (i + 1) % 64;
            i
        };
        c.bench_function(
            &format!("lwr4 ({label}) FK + full collision check (first contact)"),
            |b| {
                b.iter(|| {
                    ws.forward(model, &robot.base, black_box(&qs[next()]))
                        .unwrap();
                    black_box(shapes.in_collision(&ws, &obstacles, 0.0));
                })
            },
        );
        c.bench_function(
            &format!("lwr4 ({label}) FK + check against the boxes only"),
            |b| {
                b.iter(|| {
                    ws.forward(model, &robot.base, black_box(&qs[next()]))
                        .unwrap();
                    black_box(shapes.touches_obstacles(&ws, &obstacles, 0.0));
                })
            },
        );
        c.bench_function(
            &format!("lwr4 ({label}) FK + minimum distance to the boxes"),
            |b| {
                b.iter(|| {
                    ws.forward(model, &robot.base, black_box(&qs[next()]))
                        .unwrap();
                    black_box(shapes.min_distance(&ws, &obstacles, 0.0));
                })
            },
        );
    }
}

criterion_group!(benches, collision);
criterion_main!(benches);
