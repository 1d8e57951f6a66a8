//! Mapping time per depth image: a 320×240 image (60° vertical field of
//! view) of a room — a wall 3 m ahead, a box 1.5 m ahead in the middle —
//! integrated into a 2 cm occupancy grid of 6 × 6 × 2 m, out to a 4 m range
//! (bricks of cells projected into the image, on every core; see
//! `OccupancyGrid::integrate`): `cargo bench -p gantry-planning-kit --bench
//! occupancy`. Target: under 5 ms per image.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use gantry_planning_kit::occupancy::{OccupancyGrid, Pinhole};
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

fn occupancy(c: &mut Criterion) {
    let camera = Pinhole {
        width: 320,
        height: 240,
        fov_y: 60f64.to_radians(),
    };
    // The camera 1 m up, looking along world +x.
    let rotation = Rotation3::from_basis_unchecked(&[-Vector3::y(), -Vector3::z(), Vector3::x()]);
    let pose = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 1.0),
        UnitQuaternion::from_rotation_matrix(&rotation),
    );
    let mut depth = vec![3.0_f32; camera.width * camera.height];
    for v in 80..160 {
        for u in 110..210 {
            depth[v * camera.width + u] = 1.5;
        }
    }
    let mut map = OccupancyGrid::new(
        Vector3::new(-1.0, -3.0, 0.0),
        Vector3::new(5.0, 3.0, 2.0),
        0.02,
    );
    c.bench_function("integrate a 320x240 depth image into a 2 cm grid", |b| {
        b.iter(|| map.integrate(&camera, &pose, black_box(&depth), 4.0, |_| true))
    });
}

criterion_group!(benches, occupancy);
criterion_main!(benches);
