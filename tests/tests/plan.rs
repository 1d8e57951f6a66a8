//! `gantry plan`: the built-in planners on the LWR4 of
//! `scenes/planning/lwr_window.toml`, through its 30 cm window (RRT-Connect,
//! PRM) and to open goals (RRT, RRT*). Every path is re-checked here,
//! independently of the planner, with `gantry query collide` at 0.01 rad
//! steps, and must start and end where asked.

use gantry_tests::{Run, gantry};

/// `gantry plan` on the LWR4 of the window scene, with these arguments.
fn plan_window(args: &[&str]) -> Run {
    let mut all = vec!["plan", "scenes/planning/lwr_window.toml", "--robot", "lwr"];
    all.extend_from_slice(args);
    gantry(&all)
}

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

/// Runs `gantry plan` and checks the path independently: it starts at the
/// start (all zeros), ends at `goal`, and every 0.01 rad along every segment
/// is collision-free. Returns the path's max-norm length.
fn plan_and_check(planner: &str, goal: &[f64], seed: &str, time: &str) -> f64 {
    let goal_text: Vec<String> = goal.iter().map(f64::to_string).collect();
    let run = plan_window(&[
        "--planner",
        planner,
        "--goal",
        &goal_text.join(","),
        "--seed",
        seed,
        "--time",
        time,
        "--json",
    ]);
    assert_eq!(run.code, 0, "{planner}: {}\n{}", run.stdout, run.stderr);
    let result: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(result["status"], "exact_solution", "{planner}");
    assert_eq!(result["validated"], true, "{planner}");
    let path: Vec<Vec<f64>> = serde_json::from_value(result["path"].clone()).unwrap();
    assert_eq!(path.first().unwrap(), &vec![0.0; 7], "{planner}");
    assert_eq!(path.last().unwrap(), &goal.to_vec(), "{planner}");
    let mut samples = Vec::new();
    let mut length = 0.0;
    for w in path.windows(2) {
        let d = w[0]
            .iter()
            .zip(&w[1])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        length += d;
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
        "{planner}, seed {seed}: the path collides"
    );
    length
}

#[test]
fn rrt_connect_and_prm_find_paths_through_the_window_that_check_out() {
    // The straight line from the start (all zeros) to the goal hits the wall.
    let midway: Vec<f64> = GOAL.iter().map(|g| g / 2.0).collect();
    assert_eq!(
        collides(&[vec![0.0; 7], midway, GOAL.to_vec()]),
        [false, true, false]
    );
    for seed in ["1", "2"] {
        plan_and_check("rrt-connect", &GOAL, seed, "20");
    }
    plan_and_check("prm", &GOAL, "3", "30");
}

#[test]
fn rrt_star_reaches_an_open_goal_using_its_whole_budget() {
    // Turned to the side (a1 = 1.5 rad), away from the wall in front.
    let open = [1.5, -0.5, 0.3, 0.8, 0.0, 0.3, 0.0];
    // RRT* is anytime: it spends its whole budget improving the path.
    let started = std::time::Instant::now();
    plan_and_check("rrt-star", &open, "1", "1");
    assert!(started.elapsed().as_secs_f64() >= 1.0);
}

#[test]
fn bad_goals_are_refused() {
    let run = plan_window(&["--goal", "0,0"]);
    assert_eq!(run.code, 2);
    assert!(
        run.stderr
            .contains("--goal has 2 values; robot `lwr` has 7 joints"),
        "{}",
        run.stderr
    );
    // Inside the wall: an invalid goal, exit 1.
    let run = plan_window(&["--goal", "0,-0.34,0,0.47,0,0.026,0"]);
    assert_eq!(run.code, 1);
    assert!(run.stdout.contains("invalid_goal"), "{}", run.stdout);
    assert!(
        run.stderr
            .contains("the goal is refused: it is in collision: link6–wall_above"),
        "{}",
        run.stderr
    );
    // Outside a joint's range (a2 within ±2.094 rad): named with its limits.
    let run = plan_window(&["--goal", "0,2.5,0,0,0,0,0"]);
    assert_eq!(run.code, 1);
    assert!(
        run.stderr
            .contains("the goal is refused: joint `a2` = 2.5 is outside its limits"),
        "{}",
        run.stderr
    );
}

#[test]
fn rrt_solves_an_open_goal_and_times_out_cleanly_on_the_window() {
    let run = plan_window(&[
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
    let run = plan_window(&[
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

#[test]
fn a_planner_limited_by_iterations_gives_the_same_path_whatever_the_load() {
    // RRT* spends its whole budget: limited to 300 iterations (with a
    // time limit it never reaches), it stops on them, and two runs side
    // by side — the machine busier than for one — give the same path.
    let goal = "1.5,-0.5,0.5,1.0,0,0.5,0";
    let args = [
        "--planner",
        "rrt-star",
        "--goal",
        goal,
        "--iterations",
        "300",
        "--time",
        "600",
        "--seed",
        "3",
        "--json",
    ];
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(|| plan_window(&args));
        let b = s.spawn(|| plan_window(&args));
        (a.join().unwrap(), b.join().unwrap())
    });
    let alone = plan_window(&args);
    let results: Vec<serde_json::Value> = [&a, &b, &alone]
        .iter()
        .map(|run| {
            assert_eq!(run.code, 0, "{}", run.stderr);
            serde_json::from_str(&run.stdout).unwrap()
        })
        .collect();
    for result in &results {
        assert_eq!(result["status"], "exact_solution", "{result}");
        assert_eq!(result["stopped_by"], "iteration_limit", "{result}");
        assert_eq!(result["iterations"], 300, "{result}");
        assert_eq!(result["path"], results[0]["path"]);
        assert_eq!(result["collision_checks"], results[0]["collision_checks"]);
    }
    // The time limit, when it comes first, is named too.
    let run = plan_window(&[
        "--planner",
        "rrt-star",
        "--goal",
        goal,
        "--time",
        "0.2",
        "--json",
    ]);
    let result: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(result["stopped_by"], "time_limit", "{result}");
    // A time limit a Duration cannot hold is refused, not a panic.
    let run = plan_window(&["--goal", goal, "--time", "1e20"]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(
        run.stderr
            .contains("--time must be a positive, finite number of seconds"),
        "{}",
        run.stderr
    );
}

/// Two planar arms facing each other: `a` at the origin, `b` at x = 1.2
/// turned to face it, stretched over a's reach at t = 0 and turning its
/// shoulder away to 1.5 rad by t = 2 on a scene trajectory.
fn facing_arms() -> std::path::PathBuf {
    let dir = gantry_tests::scratch_dir("plan-facing-arms");
    gantry_tests::write_scene(
        &dir,
        "facing.toml",
        "[[robot]]\nname = \"a\"\nurdf = \"@ROBOTS@/planar3.urdf\"\n\
         [[robot]]\nname = \"b\"\nurdf = \"@ROBOTS@/planar3.urdf\"\nposition = [1.2, 0, 0]\n\
         rpy = [0, 0, 3.141592653589793]\n\
         [robot.trajectory]\nwaypoints = [{ t = 0.0, q = { shoulder = 0.0 } }, { t = 2.0, q = { shoulder = 1.5 } }]\n",
    )
}

#[test]
fn gantry_plan_and_gantry_query_see_the_other_robots_where_their_trajectories_put_them() {
    let scene = facing_arms();
    let scene = scene.to_str().unwrap();
    let plan = |at: &str| {
        gantry(&[
            "plan", scene, "--robot", "a", "--start", "1.5,0,0", "--goal", "0,0,0", "--at", at,
            "--json",
        ])
    };
    // At t = 0 b lies over a's stretched goal: the goal is refused, naming b.
    let blocked = plan("0");
    assert_eq!(blocked.code, 1, "{}", blocked.stdout);
    assert!(
        blocked
            .stderr
            .contains("the goal is refused: it is in collision"),
        "{}",
        blocked.stderr
    );
    assert!(blocked.stderr.contains("b/"), "{}", blocked.stderr);
    // At t = 2 b has turned away: the same goal is reached.
    let clear = plan("2");
    assert_eq!(clear.code, 0, "{}\n{}", clear.stdout, clear.stderr);
    // gantry query answers the same at both times.
    let requests: Vec<String> = ["0", "2"]
        .iter()
        .map(|t| format!(r#"{{"op":"collide","robot":"a","q":{{}},"t":{t}}}"#))
        .collect();
    let answers = gantry_tests::query(&[scene], &requests);
    assert_eq!(answers[0]["collision"], true, "{}", answers[0]);
    let pairs = answers[0]["pairs"].as_array().unwrap();
    assert!(
        pairs
            .iter()
            .all(|p| p[1].as_str().unwrap().starts_with("b/")),
        "{pairs:?}"
    );
    assert_eq!(answers[1]["collision"], false, "{}", answers[1]);
}
