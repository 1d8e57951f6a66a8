//! Elevation mapping per depth image: a 320×240 image (60° vertical field
//! of view, from 1.2 m up, looking 35° down) of a staircase — treads 0.3 m
//! deep, risers 5 cm, the camera's whole view on them — integrated into a
//! 1 cm elevation map of 4 × 4 m out to a 3 m range, with the visibility
//! check (and again with the robot's own body — 40 spheres standing under
//! the camera — filtered out of the image, as the `stairs` plugin does);
//! and the map's segmentation into horizontal patches:
//! `cargo bench -p gantry-planning-kit --bench elevation`. Target: under
//! 5 ms per image.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use gantry_planning_kit::elevation::{ElevationMap, PatchSettings};
use gantry_planning_kit::occupancy::{Pinhole, own_body};
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3};

/// Depth along the optical axis to the staircase (tread k from
/// x = 0.6 + 0.3 k, at 0.05 (k + 1) m) or the ground, by marching the ray
/// tread by tread.
fn stairs_depth(o: Vector3<f64>, d: Vector3<f64>) -> f32 {
    let mut best = if d.z < 0.0 { -o.z / d.z } else { f64::INFINITY };
    for k in 0..8 {
        let (x0, top) = (0.6 + 0.3 * k as f64, 0.05 * (k + 1) as f64);
        // The tread's top and its riser's face.
        if d.z < 0.0 {
            let t = (top - o.z) / d.z;
            let x = o.x + t * d.x;
            if x >= x0 && x <= x0 + 0.3 && t < best {
                best = t;
            }
        }
        if d.x > 0.0 {
            let t = (x0 - o.x) / d.x;
            let z = o.z + t * d.z;
            if z <= top && z >= 0.0 && t < best {
                best = t;
            }
        }
    }
    best as f32
}

fn elevation(c: &mut Criterion) {
    let camera = Pinhole {
        width: 320,
        height: 240,
        fov_y: 60f64.to_radians(),
    };
    let look = Rotation3::from_basis_unchecked(&[-Vector3::y(), -Vector3::z(), Vector3::x()]);
    let down = Rotation3::from_axis_angle(&Vector3::y_axis(), 35f64.to_radians());
    let pose = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 1.2),
        UnitQuaternion::from_rotation_matrix(&(down * look)),
    );
    let mut depth = Vec::with_capacity(camera.width * camera.height);
    for v in 0..camera.height {
        for u in 0..camera.width {
            let d = pose.rotation * camera.direction(u, v);
            depth.push(stairs_depth(pose.translation.vector, d));
        }
    }
    let mut map = ElevationMap::new(
        Vector2::new(-0.5, -2.0),
        Vector2::new(3.5, 2.0),
        0.01,
        [-0.1, 1.0],
    );
    c.bench_function(
        "integrate a 320x240 depth image into a 1 cm elevation map",
        |b| b.iter(|| map.integrate(&camera, &pose, black_box(&depth), 3.0, |_| true)),
    );
    // Two legs of ten spheres each up to the hips, a torso and arms of
    // twenty more, 0.2 m behind the camera's foot point.
    let mut spheres = Vec::new();
    for k in 0..10 {
        for y in [-0.1, 0.1] {
            spheres.extend([-0.2, y, 0.05 + 0.075 * k as f64, 0.07]);
        }
    }
    for k in 0..10 {
        for y in [-0.2, 0.2] {
            spheres.extend([
                -0.2,
                y * (1.0 + 0.1 * k as f64).min(1.5),
                0.8 + 0.05 * k as f64,
                0.09,
            ]);
        }
    }
    c.bench_function(
        "integrate a 320x240 depth image, the robot's 40 spheres filtered out",
        |b| {
            b.iter(|| {
                let own = own_body(black_box(&spheres), 0.03);
                map.integrate(&camera, &pose, black_box(&depth), 3.0, |p| !own(p))
            })
        },
    );
    let settings = PatchSettings::default();
    let found = map.patches(&settings).patches.len();
    println!("patches found: {found}");
    c.bench_function("segment the 1 cm map into horizontal patches", |b| {
        b.iter(|| map.patches(black_box(&settings)))
    });
}

criterion_group!(benches, elevation);
criterion_main!(benches);
