//! Per-call cost of the kinematics and dynamics on the 7-DOF LWR4 model,
//! over 64 pseudo-random configurations: `cargo bench -p gantry-host --bench
//! kinematics`.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use gantry_host::kinematics::Workspace;
use gantry_host::scene::RobotModel;
use nalgebra::{DMatrix, Isometry3, Matrix6xX, Vector3};

/// 64 configurations inside the joint limits, from a fixed LCG.
fn configurations(model: &RobotModel) -> Vec<Vec<f64>> {
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..64)
        .map(|_| {
            model
                .joints
                .iter()
                .map(|j| j.limits.lower + (j.limits.upper - j.limits.lower) * next())
                .collect()
        })
        .collect()
}

fn kinematics(c: &mut Criterion) {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/robots/lwr4.urdf");
    let model = RobotModel::from_file(&file).expect("the LWR4 model loads");
    let tool = model
        .body_index("tool")
        .expect("the model has a tool frame");
    let base = Isometry3::identity();
    let qs = configurations(&model);
    let n = model.dof();
    let mut ws = Workspace::new(&model);
    let mut jacobian = Matrix6xX::zeros(n);
    let mut mass = DMatrix::zeros(n, n);
    let mut tau = vec![0.0; n];
    let (qd, qdd) = (vec![0.3; n], vec![-0.2; n]);
    let gravity = Vector3::new(0.0, 0.0, -9.81);
    let mut i = 0;
    let mut next_q = move || {
        i = (i + 1) % 64;
        i
    };
    c.bench_function("lwr4 FK + tool Jacobian", |b| {
        b.iter(|| {
            let q = &qs[next_q()];
            ws.forward(&model, &base, black_box(q)).unwrap();
            ws.frame_jacobian(&model, tool, &mut jacobian).unwrap();
            black_box(&jacobian);
        })
    });
    c.bench_function("lwr4 FK + RNEA", |b| {
        b.iter(|| {
            let q = &qs[next_q()];
            ws.forward(&model, &base, black_box(q)).unwrap();
            ws.inverse_dynamics(&model, &qd, &qdd, &gravity, &mut tau)
                .unwrap();
            black_box(&tau);
        })
    });
    ws.forward(&model, &base, &qs[0]).unwrap();
    c.bench_function("lwr4 RNEA alone", |b| {
        b.iter(|| {
            ws.inverse_dynamics(&model, black_box(&qd), &qdd, &gravity, &mut tau)
                .unwrap();
            black_box(&tau);
        })
    });
    c.bench_function("lwr4 FK + mass matrix (CRBA)", |b| {
        b.iter(|| {
            let q = &qs[next_q()];
            ws.forward(&model, &base, black_box(q)).unwrap();
            ws.mass_matrix(&model, &mut mass).unwrap();
            black_box(&mass);
        })
    });
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
