//! The TCMP-MO plugin on its circle scene: every plan is re-verified
//! independently of the planner (through `gantry query` on the recorded
//! run: the host's own FK and collision), and the same seed gives the same
//! run, bit for bit.

use gantry_tests::{gantry, query, repo_root, scratch_dir};

/// Runs the circle scene with `seed`, recording; returns the record lines
/// and the report.
fn run(seed: u64, dir: &std::path::Path) -> (Vec<serde_json::Value>, serde_json::Value, String) {
    let scene = repo_root().join("scenes/tcmp-mo-circle.toml");
    let record = dir.join(format!("seed{seed}.rec"));
    let report = dir.join(format!("seed{seed}.json"));
    let run = gantry(&[
        "-q",
        "run",
        scene.to_str().unwrap(),
        "--seed",
        &seed.to_string(),
        "--record",
        record.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "seed {seed}: {}\n{}", run.stdout, run.stderr);
    let text = std::fs::read_to_string(&record).unwrap();
    let lines = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let report = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    (lines, report, text)
}

#[test]
fn plans_follow_the_circle_and_never_touch_the_sweeping_ball() {
    let dir = scratch_dir("tcmp-mo-circle");
    for seed in 1..=3 {
        let (lines, report, _) = run(seed, &dir);
        let controller = &report["controllers"][0];
        assert_eq!(
            controller["status"], "exact_solution",
            "seed {seed}: {controller}"
        );
        let joints: Vec<String> =
            serde_json::from_value(lines[0]["robots"][0]["joints"].clone()).unwrap();
        let mut requests = Vec::new();
        for sample in &lines[1..] {
            let q: serde_json::Map<String, serde_json::Value> = joints
                .iter()
                .cloned()
                .zip(sample["robots"][0]["q"].as_array().unwrap().iter().cloned())
                .collect();
            let t = sample["t"].as_f64().unwrap();
            requests.push(
                serde_json::json!({"op": "distance", "robot": "lwr", "q": q, "t": t}).to_string(),
            );
            requests.push(
                serde_json::json!({"op": "fk", "robot": "lwr", "frame": "tool", "q": q})
                    .to_string(),
            );
        }
        let scene = repo_root().join("scenes/tcmp-mo-circle.toml");
        let answers = query(&[scene.to_str().unwrap()], &requests);
        let mut clearance = f64::INFINITY;
        let mut off_circle: f64 = 0.0;
        for pair in answers.chunks(2) {
            clearance = clearance.min(pair[0]["distance"].as_f64().unwrap());
            let p: Vec<f64> = serde_json::from_value(pair[1]["position"].clone()).unwrap();
            // The circle: radius 0.1 about (0.6, 0, 0.6) in the plane x = 0.6.
            let radial = (p[1].powi(2) + (p[2] - 0.6).powi(2)).sqrt();
            off_circle = off_circle.max(((p[0] - 0.6).powi(2) + (radial - 0.1).powi(2)).sqrt());
        }
        assert!(
            clearance > 0.0,
            "seed {seed}: touches the ball (clearance {clearance})"
        );
        assert!(
            off_circle < 1e-3,
            "seed {seed}: the tool leaves the circle by {off_circle} m"
        );
        // The tool went all the way round: the run ends at the start point
        // after passing the top (z = 0.7).
        let reported = controller["report"]["max_task_error_m"].as_f64().unwrap();
        assert!(reported < 1e-3, "seed {seed}: reports {reported}");
        let tops = answers
            .chunks(2)
            .filter(|pair| pair[1]["position"][2].as_f64().unwrap() > 0.699)
            .count();
        assert!(tops > 0, "seed {seed}: never reached the top of the circle");
    }
}

#[test]
fn the_same_seed_gives_the_same_run_bit_for_bit() {
    let dir = scratch_dir("tcmp-mo-repeat");
    let (_, _, first) = run(7, &dir);
    let again = scratch_dir("tcmp-mo-repeat-again");
    let (_, _, second) = run(7, &again);
    assert!(first == second, "two runs with seed 7 differ");
}

#[test]
fn gantry_bench_reports_the_planners_success_rate_and_times() {
    let scene = repo_root().join("scenes/tcmp-mo-circle.toml");
    let run = gantry(&[
        "-q",
        "bench",
        "--planners",
        scene.to_str().unwrap(),
        "--seeds",
        "3",
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let line = run
        .stdout
        .lines()
        .find(|l| l.contains("welder"))
        .unwrap_or_else(|| panic!("{}", run.stdout));
    assert!(line.contains("solved   3/3"), "{line}");
    assert!(
        line.contains("90th percentile") && line.contains("median tree size"),
        "{line}"
    );
}

#[test]
fn the_naive_baseline_collides_with_the_sweeping_ball() {
    // Following the circle by pseudoinverse integration at constant speed,
    // ignoring the ball, runs into it: the case for planning at all. The
    // collisions are counted through the host's own collision check.
    let scene = repo_root().join("scenes/tcmp-mo-circle.toml");
    let run = gantry(&[
        "-q",
        "bench",
        "--planners",
        scene.to_str().unwrap(),
        "--seeds",
        "2",
        "--set",
        "welder.baseline=true",
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stdout.contains("with welder.baseline=true"),
        "{}",
        run.stdout
    );
    assert!(run.stdout.contains("2 plans collide"), "{}", run.stdout);
    let bad = gantry(&[
        "-q",
        "bench",
        "--planners",
        scene.to_str().unwrap(),
        "--set",
        "nobody.x=1",
    ]);
    assert_eq!(bad.code, 2);
    assert!(
        bad.stderr.contains("the scene has no controller `nobody`"),
        "{}",
        bad.stderr
    );
}
