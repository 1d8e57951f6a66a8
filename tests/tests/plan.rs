//! `gantry plan`: RRT-Connect on the LWR4 through the 30 cm window of
//! `scenes/planning/lwr_window.toml`. The path it returns is re-checked
//! here, independently of the planner, with `gantry query collide` at 0.01
//! rad steps, and must start and end where asked.

use gantry_tests::gantry;

/// Through the window (found with `gantry query ik`): tool at (0.75, 0, 0.6)
/// pointing along +x.
const GOAL: [f64; 7] = [
    0.0,
    -0.6833209315459555,
    0.0,
    0.940557952184358,
    0.0,
    0.0530825590995373,
    0.0,
];
const JOINTS: [&str; 7] = ["a1", "a2", "e1", "a3", "a4", "a5", "a6"];

fn collides(configurations: &[Vec<f64>]) -> Vec<bool> {
    let requests: Vec<String> = configurations
        .iter()
        .map(|q| {
            let map: serde_json::Map<String, serde_json::Value> = JOINTS
                .iter()
                .zip(q)
                .map(|(k, v)| ((*k).to_owned(), serde_json::json!(v)))
                .collect();
            serde_json::json!({"op": "collide", "q": map}).to_string()
        })
        .collect();
    gantry_tests::query(&["scenes/planning/lwr_window.toml"], &requests)
        .iter()
        .map(|answer| answer["collision"].as_bool().expect("a collide answer"))
        .collect()
}

#[test]
fn rrt_connect_finds_a_path_through_the_window_that_checks_out() {
    let goal: Vec<String> = GOAL.iter().map(f64::to_string).collect();
    // The straight line from the start (all zeros) to the goal hits the wall.
    let midway: Vec<f64> = GOAL.iter().map(|g| g / 2.0).collect();
    assert_eq!(
        collides(&[vec![0.0; 7], midway, GOAL.to_vec()]),
        [false, true, false]
    );
    for seed in ["1", "2"] {
        let run = gantry(&[
            "plan",
            "scenes/planning/lwr_window.toml",
            "--robot",
            "lwr",
            "--goal",
            &goal.join(","),
            "--seed",
            seed,
            "--time",
            "20",
            "--json",
        ]);
        assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
        let result: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
        assert_eq!(result["status"], "exact_solution");
        assert_eq!(result["validated"], true);
        let path: Vec<Vec<f64>> = serde_json::from_value(result["path"].clone()).unwrap();
        assert_eq!(path.first().unwrap(), &vec![0.0; 7]);
        assert_eq!(path.last().unwrap(), &GOAL.to_vec());
        // Every 0.01 rad along every segment is collision-free.
        let mut samples = Vec::new();
        for w in path.windows(2) {
            let d = w[0]
                .iter()
                .zip(&w[1])
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let steps = (d / 0.01).ceil() as usize;
            for i in 0..=steps {
                let u = i as f64 / steps.max(1) as f64;
                samples.push(
                    w[0].iter()
                        .zip(&w[1])
                        .map(|(a, b)| a + (b - a) * u)
                        .collect(),
                );
            }
        }
        assert!(
            collides(&samples).iter().all(|c| !c),
            "seed {seed}: the path collides"
        );
    }
}

#[test]
fn bad_goals_are_refused() {
    let run = gantry(&[
        "plan",
        "scenes/planning/lwr_window.toml",
        "--robot",
        "lwr",
        "--goal",
        "0,0",
    ]);
    assert_eq!(run.code, 2);
    assert!(
        run.stderr
            .contains("--goal has 2 values; robot `lwr` has 7 joints"),
        "{}",
        run.stderr
    );
    // Inside the wall: an invalid goal, exit 1.
    let run = gantry(&[
        "plan",
        "scenes/planning/lwr_window.toml",
        "--robot",
        "lwr",
        "--goal",
        "0,-0.34,0,0.47,0,0.026,0",
    ]);
    assert_eq!(run.code, 1);
    assert!(run.stdout.contains("invalid_goal"), "{}", run.stdout);
}

#[test]
fn rrt_solves_an_open_goal_and_times_out_cleanly_on_the_window() {
    let run = gantry(&[
        "plan",
        "scenes/planning/lwr_window.toml",
        "--robot",
        "lwr",
        "--planner",
        "rrt",
        "--goal",
        "1.5,-0.5,0.5,1.0,0,0.5,0",
        "--json",
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let result: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(result["status"], "exact_solution");
    assert_eq!(result["validated"], true);
    let goal: Vec<String> = GOAL.iter().map(f64::to_string).collect();
    let run = gantry(&[
        "plan",
        "scenes/planning/lwr_window.toml",
        "--robot",
        "lwr",
        "--planner",
        "rrt",
        "--goal",
        &goal.join(","),
        "--time",
        "0.2",
        "--json",
    ]);
    assert_eq!(run.code, 1);
    let result: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(result["status"], "timeout");
    assert!(result["seconds"].as_f64().unwrap() < 1.0);
}
