//! The built-in planners on the LWR4 through the 30 cm window of
//! `scenes/planning/lwr_window.toml`, run the same way (OMPL's benchmark
//! style): seeds 1–10 each, printing per planner how many solved, the
//! median time and the median number of collision checks:
//! `cargo bench -p gantry-host --bench planning`.
//! (RRT and RRT* are expected to time out here: the window is a narrow
//! passage that RRT-Connect and PRM are built for.)

use std::path::Path;
use std::time::Duration;

use gantry_host::collision::{CollisionWorld, MeshCache};
use gantry_host::planning::{Checker, PlanStatus, Planner, PlannerSettings};
use gantry_host::scene::load_scene;

/// Through the window: the tool at (0.75, 0, 0.6) pointing along +x.
const GOAL: [f64; 7] = [
    0.0,
    -0.6833209315459555,
    0.0,
    0.940557952184358,
    0.0,
    0.0530825590995373,
    0.0,
];

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        (values[n / 2 - 1] + values[n / 2]) / 2.0
    }
}

fn main() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/planning/lwr_window.toml");
    let scene = load_scene(&file).expect("the window scene loads");
    let robot = &scene.robots[0];
    let world = CollisionWorld::from_scene(&scene, &mut MeshCache::default()).expect("shapes");
    let (collision, obstacles) = (&world.robots[0], &world.obstacles);
    println!("LWR4 through the 30 cm window, seeds 1-10:");
    for planner in Planner::ALL {
        let budget = match planner {
            Planner::RrtConnect | Planner::Prm => 10.0,
            Planner::Rrt | Planner::RrtStar => 1.0,
        };
        let (mut seconds, mut checks, mut solved) = (Vec::new(), Vec::new(), 0);
        for seed in 1..=10 {
            let mut checker = Checker::new(&robot.model, robot.base, collision, obstacles, 0.0);
            let settings = PlannerSettings {
                seed,
                time_limit: Duration::from_secs_f64(budget),
                ..PlannerSettings::default()
            };
            let result = planner.solve(&mut checker, &robot.initial, &GOAL, &settings);
            solved += usize::from(result.status == PlanStatus::ExactSolution);
            seconds.push(result.seconds);
            checks.push(result.collision_checks as f64);
        }
        println!(
            "  {:<12} solved {solved:>2}/10   median {:>8.4} s   median {:>9.0} collision checks   (budget {budget} s)",
            planner.name(),
            median(seconds),
            median(checks),
        );
    }
}
