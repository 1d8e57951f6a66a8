//! IS-MPC QP solve time: the gait generator (3D model, C = 100 steps of
//! δ = 0.01 s, Clarabel) walking a NAO-sized robot up four 3 cm steps and
//! on, 8 footsteps 0.2 m apart: `cargo bench -p gantry-planning-kit
//! --bench ismpc`. Prints the median, p99 and largest solve over the whole
//! walk (target: median under 1 ms, never over the 10 ms control period),
//! then criterion's figure for one control step.

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use gantry_planning_kit::footsteps::{Footstep, Side};
use gantry_planning_kit::ismpc::{GaitState, IsMpc, MpcSettings, Schedule, Timing};
use nalgebra::Vector3;

fn ismpc(c: &mut Criterion) {
    let foot = |k: usize, side: Side| Footstep {
        position: Vector3::new(
            0.1 * k as f64,
            0.06 * side.sign(),
            0.03 * (k / 2).min(4) as f64,
        ),
        heading: 0.0,
        side,
        patch: 0,
        apex: 0.0,
    };
    let plan: Vec<Footstep> = (1..=8)
        .map(|k| foot(2 * k, if k % 2 == 1 { Side::Right } else { Side::Left }))
        .collect();
    let s = MpcSettings::default();
    let schedule = Schedule::walk(
        &foot(0, Side::Left),
        &foot(0, Side::Right),
        &plan,
        0.0,
        &Timing::default(),
    );
    let mut mpc = IsMpc::new(s);
    let h = s.gravity / (s.eta * s.eta);
    let mut state = GaitState {
        com: Vector3::new(0.0, 0.0, h),
        velocity: Vector3::zeros(),
        zmp: Vector3::zeros(),
    };
    let steps = ((schedule.end() + 0.5) / s.delta) as usize;
    let mut walk = Vec::with_capacity(steps);
    let mut seconds = Vec::with_capacity(steps);
    let mut iterations = 0;
    for k in 0..steps {
        let t = k as f64 * s.delta;
        walk.push((state, t));
        let started = Instant::now();
        let v = mpc.step(&state, t, &schedule).expect("a feasible gait");
        seconds.push(started.elapsed().as_secs_f64());
        iterations += mpc.iterations();
        state = state.advance(&v, s.delta, &s);
    }
    seconds.sort_by(f64::total_cmp);
    let at = |q: f64| seconds[((seconds.len() - 1) as f64 * q).round() as usize] * 1e3;
    println!(
        "IS-MPC over a walk of {} control steps (ends at {:.2?}; {:.1} interior-point iterations per solve): median {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        steps,
        state.com.as_slice(),
        iterations as f64 / steps as f64,
        at(0.5),
        at(0.99),
        at(1.0)
    );
    let mut k = 0;
    c.bench_function("one IS-MPC control step (QP by Clarabel)", |b| {
        b.iter(|| {
            let (state, t) = walk[k % walk.len()];
            k += 1;
            mpc.step(black_box(&state), t, &schedule)
        })
    });
}

criterion_group!(benches, ismpc);
criterion_main!(benches);
