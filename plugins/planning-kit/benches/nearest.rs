//! Nearest-vertex queries of a state-time tree, forward in time, as
//! TCMP-MO asks them (7 joints and time, time weight 0.2), by the tree's
//! kd-tree and by the scan of every vertex it replaced, for trees of 300,
//! 3 000 and 30 000 vertices: `cargo bench -p gantry-planning-kit --bench nearest`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use gantry_planning_kit::SplitMix64;
use gantry_planning_kit::tree::Tree;

/// The scan the kd-tree replaced.
fn scan(tree: &Tree, q: &[f64], t: f64, weight: f64) -> Option<usize> {
    let mut best = (f64::INFINITY, None);
    for (i, v) in tree.vertices().iter().enumerate() {
        if v.t >= t {
            continue;
        }
        let dt = weight * (t - v.t);
        let mut d = dt * dt;
        for (a, b) in v.q.iter().zip(q) {
            d += (a - b) * (a - b);
            if d >= best.0 {
                break;
            }
        }
        if d < best.0 {
            best = (d, Some(i));
        }
    }
    best.1
}

fn nearest(c: &mut Criterion) {
    let mut rng = SplitMix64::new(3);
    for size in [300, 3_000, 30_000] {
        // A tree grown like a planner's: each vertex near a random earlier
        // one, a little later in time.
        let mut tree = Tree::new(vec![0.0; 7], 0.0, 0);
        for k in 1..size {
            let parent = rng.index(k);
            let from = tree.vertices()[parent].clone();
            let q: Vec<f64> = from.q.iter().map(|x| x + rng.range(-0.3, 0.3)).collect();
            tree.add(q, from.t + rng.range(0.0, 0.5), 0, parent);
        }
        let horizon = tree.vertices().iter().map(|v| v.t).fold(0.0, f64::max);
        let queries: Vec<(Vec<f64>, f64)> = (0..256)
            .map(|_| {
                let q = (0..7).map(|_| rng.range(-2.0, 2.0)).collect();
                (q, rng.range(0.0, horizon))
            })
            .collect();
        for (q, t) in &queries {
            assert_eq!(tree.nearest(q, *t, 0.2, true), scan(&tree, q, *t, 0.2));
        }
        let mut i = 0;
        c.bench_function(&format!("nearest of {size} vertices: Tree::nearest"), |b| {
            b.iter(|| {
                i = (i + 1) % queries.len();
                let (q, t) = &queries[i];
                black_box(tree.nearest(black_box(q), *t, 0.2, true))
            })
        });
        c.bench_function(&format!("nearest of {size} vertices: scan"), |b| {
            b.iter(|| {
                i = (i + 1) % queries.len();
                let (q, t) = &queries[i];
                black_box(scan(&tree, black_box(q), *t, 0.2))
            })
        });
    }
}

criterion_group!(benches, nearest);
criterion_main!(benches);
