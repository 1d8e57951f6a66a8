//! The lifecycle end to end, with the real `sine` and `probe` plugin
//! libraries: fault containment in every message, refused targets,
//! statuses, seeds and determinism, logging, the planning budget.

use gantry_tests::{controller, run_scene, scratch_dir, write_scene};

/// Two robots: `healthy` driven by `sine`, `victim` by a `probe` configured
/// with `probe_params` (a TOML table body).
fn scene(probe_params: &str) -> String {
    format!(
        r#"
[simulation]
dt = 0.01
duration = 0.5
seed = 3
planning_budget = 1.0

[[robot]]
name = "healthy"
urdf = "@ROBOTS@/planar3.urdf"

[[robot]]
name = "victim"
urdf = "@ROBOTS@/planar3.urdf"
position = [1.0, 0.0, 0.0]

[[controller]]
name = "faulty"
plugin = "probe"
robots = ["victim"]
priority = -5
[controller.parameters]
{probe_params}

[[controller]]
name = "driver"
plugin = "sine"
robots = ["healthy"]
"#
    )
}

#[test]
fn a_fault_in_any_message_disables_only_that_plugin() {
    let dir = scratch_dir("lifecycle-faults");
    for phase in ["create", "scene_loaded", "start", "step", "end", "cleanup"] {
        for fault in ["panic", "error"] {
            let params = format!("fail_in = \"{phase}\"\nfault = \"{fault}\"\nat_step = 10");
            let path = write_scene(&dir, &format!("{phase}-{fault}.toml"), &scene(&params));
            let (run, report) = run_scene(&path, &[]);
            let context = format!(
                "{phase}/{fault}: stdout:\n{}\nstderr:\n{}",
                run.stdout, run.stderr
            );
            assert_eq!(run.code, 1, "{context}");
            assert_eq!(report["outcome"], "plugin_failed", "{context}");
            // The run went to the end and the healthy plugin kept stepping.
            assert_eq!(report["steps"], 50, "{context}");
            let driver = controller(&report, "driver");
            assert!(driver["failure"].is_null(), "{context}");
            assert_eq!(driver["report"]["steps"], 50, "{context}");
            // The faulty one is named, with the message and what happened.
            let failure = &controller(&report, "faulty")["failure"];
            assert_eq!(failure["phase"], phase, "{context}");
            let message = failure["message"].as_str().unwrap();
            assert!(
                message.contains("plugin `probe` (instance `faulty`)"),
                "{context}: {message}"
            );
            let verb = if fault == "panic" {
                "panicked in"
            } else {
                "failed in"
            };
            assert!(
                message.contains(&format!("{verb} `{phase}`")),
                "{context}: {message}"
            );
            assert!(
                message.contains(&format!("injected in {phase}")),
                "{context}: {message}"
            );
            if fault == "panic" {
                assert!(
                    message.contains("src/lib.rs:"),
                    "a panic names its location: {message}"
                );
            }
            if phase == "step" {
                assert_eq!(failure["step"], 10, "{context}");
            }
            // The summary says it too.
            assert!(run.stdout.contains("FAILED in"), "{context}");
        }
    }
}

#[test]
fn bad_joint_targets_are_refused_and_the_world_stays_valid() {
    let dir = scratch_dir("lifecycle-targets");
    for fault in ["nan_target", "out_of_limits", "foreign_robot"] {
        let params = format!("fail_in = \"step\"\nfault = \"{fault}\"\nat_step = 5");
        let path = write_scene(&dir, &format!("{fault}.toml"), &scene(&params));
        let (run, report) = run_scene(&path, &[]);
        assert_eq!(run.code, 1, "{fault}: {}", run.stderr);
        let faulty = controller(&report, "faulty");
        assert_eq!(faulty["rejected_targets"], 1, "{fault}");
        let why = faulty["first_rejection"].as_str().unwrap();
        let expected = match fault {
            "foreign_robot" => "no Robot with index",
            _ => "outside its limits",
        };
        assert!(why.contains(expected), "{fault}: {why}");
        // The victim never moved from its initial configuration.
        let victim = &report["robots"][1];
        assert_eq!(victim["name"], "victim");
        for q in victim["final_positions"].as_array().unwrap() {
            assert_eq!(q.as_f64(), Some(0.0), "{fault}: {victim}");
        }
    }
}

#[test]
fn a_planner_without_a_solution_exits_1_and_its_robots_hold() {
    let dir = scratch_dir("lifecycle-status");
    let path = write_scene(&dir, "infeasible.toml", &scene("status = \"infeasible\""));
    let (run, report) = run_scene(&path, &[]);
    assert_eq!(run.code, 1);
    assert_eq!(report["outcome"], "no_solution");
    let faulty = controller(&report, "faulty");
    assert_eq!(faulty["status"], "infeasible");
    assert_eq!(
        faulty["report"]["steps"], 0,
        "a planner with no plan is not stepped"
    );
    assert!(faulty["failure"].is_null());
    let path = write_scene(
        &dir,
        "approximate.toml",
        &scene("status = \"approximate_solution\""),
    );
    let (run, report) = run_scene(&path, &[]);
    assert_eq!(run.code, 0, "an approximate solution is a solution");
    assert_eq!(controller(&report, "faulty")["report"]["steps"], 50);
}

#[test]
fn same_seed_same_report_bit_for_bit() {
    let demo = gantry_tests::repo_root().join("scenes/demo.toml");
    let dir = scratch_dir("lifecycle-determinism");
    let copies: Vec<_> = ["a", "b", "c"]
        .iter()
        .map(|n| {
            let path = dir.join(format!("{n}.toml"));
            let text = std::fs::read_to_string(&demo)
                .unwrap()
                .replace("robots/", "@ROBOTS@/");
            write_scene(&dir, &format!("{n}.toml"), &text);
            path
        })
        .collect();
    let (first, a) = run_scene(&copies[0], &["--seed", "11"]);
    let (second, b) = run_scene(&copies[1], &["--seed", "11"]);
    let (_, c) = run_scene(&copies[2], &["--seed", "12"]);
    assert_eq!(first.code, 0, "{}", first.stderr);
    assert_eq!(second.code, 0);
    let strip = |mut r: serde_json::Value| {
        r["scene"] = serde_json::Value::Null;
        serde_json::to_string(&r).unwrap()
    };
    assert_eq!(strip(a.clone()), strip(b), "same seed, same report");
    assert_ne!(
        a["controllers"][0]["seed"], c["controllers"][0]["seed"],
        "the seed reaches the plugins"
    );
    // Step order: priority first (sine_fast has -1), then scene order.
    let order: Vec<&str> = a["controllers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(order, ["sine_fast", "sine_pair", "tour"]);
}

#[test]
fn plugin_log_records_reach_the_host_logger() {
    let dir = scratch_dir("lifecycle-log");
    let path = write_scene(&dir, "log.toml", &scene("log = \"hello from the probe\""));
    let (run, _) = run_scene(&path, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stderr
            .contains("gantry_fixture_probe] hello from the probe"),
        "{}",
        run.stderr
    );
}

#[test]
fn the_host_ends_offline_planning_at_the_budget() {
    let dir = scratch_dir("lifecycle-budget");
    let text =
        scene("wait_for_budget = true").replace("planning_budget = 1.0", "planning_budget = 0.2");
    let path = write_scene(&dir, "budget.toml", &text);
    let started = std::time::Instant::now();
    let (run, report) = run_scene(&path, &["--timing"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let spent = report["timing"]["controllers"][0]["start_s"]
        .as_f64()
        .unwrap();
    assert!(
        (0.2..1.0).contains(&spent),
        "start ran {spent} s for a 0.2 s budget"
    );
    assert!(started.elapsed().as_secs_f64() < 10.0);
}
