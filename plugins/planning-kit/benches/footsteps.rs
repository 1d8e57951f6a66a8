//! Footstep planning time: the RRT* over footsteps (R1–R3 checked on
//! every candidate) grown by 2000 samples from a stance at the foot of
//! three 4 cm steps (treads 0.3 m deep) toward a landing 1.6 m ahead, on a
//! 1 cm map seen everywhere: `cargo bench -p gantry-planning-kit --bench
//! footsteps`.

use criterion::{Criterion, criterion_group, criterion_main};
use gantry_planning_kit::SplitMix64;
use gantry_planning_kit::elevation::{ElevationMap, PatchSettings};
use gantry_planning_kit::footsteps::{Footstep, FootstepPlanner, FootstepSettings, Side};
use nalgebra::{Vector2, Vector3};

fn footsteps(c: &mut Criterion) {
    let mut map = ElevationMap::new(
        Vector2::new(-0.5, -1.0),
        Vector2::new(2.5, 1.0),
        0.01,
        [-0.1, 1.0],
    );
    map.set_height_where(0.0, |_| true);
    for (k, x) in [0.5, 0.8, 1.1].into_iter().enumerate() {
        map.set_height_where(0.04 * (k + 1) as f64, |p| p.x >= x);
    }
    let patches = map.patches(&PatchSettings::default());
    let foot = |y: f64, side: Side| Footstep {
        position: Vector3::new(0.0, y, 0.0),
        heading: 0.0,
        side,
        patch: 0,
        apex: 0.0,
    };
    let goal = Vector2::new(1.6, 0.0);
    let (mut runs, mut reached) = (0, 0);
    c.bench_function("grow a footstep RRT* by 2000 samples up three steps", |b| {
        b.iter(|| {
            let mut planner = FootstepPlanner::new(
                FootstepSettings::default(),
                &patches,
                foot(0.06, Side::Left),
                foot(-0.06, Side::Right),
            )
            .expect("the start stands on the ground");
            planner.grow(&patches, &goal, 2000, &mut SplitMix64::new(7));
            runs += 1;
            reached += usize::from(planner.cost(&goal).is_some());
            planner
        })
    });
    println!("trees reaching the landing: {reached} of {runs}");
}

criterion_group!(benches, footsteps);
criterion_main!(benches);
