//! The example plugins do what their documentation says, checked against
//! values derived by hand.

use gantry_tests::{controller, run_scene, scratch_dir, write_scene};

fn one_arm(plugin: &str, parameters: &str, duration: f64) -> String {
    format!(
        "[simulation]\ndt = 0.01\nduration = {duration}\n\n[[robot]]\nname = \"arm\"\nurdf = \"@ROBOTS@/planar3.urdf\"\n\n\
         [[controller]]\nname = \"c\"\nplugin = \"{plugin}\"\nrobots = [\"arm\"]\n[controller.parameters]\n{parameters}\n"
    )
}

fn final_positions(report: &serde_json::Value) -> Vec<f64> {
    report["robots"][0]["final_positions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|q| q.as_f64().unwrap())
        .collect()
}

#[test]
fn sine_follows_its_formula() {
    let dir = scratch_dir("example-sine");
    // amplitude 0.3, 0.5 Hz, phase step 0.5 (defaults), from q = 0, after
    // 0.5 s: q_i = 0.3 sin(2π·0.5·0.5 + 0.5 i) = 0.3 sin(π/2 + 0.5 i). The
    // peak speed 0.3·π ≈ 0.94 rad/s is under every velocity limit.
    let scene = write_scene(&dir, "sine.toml", &one_arm("sine", "", 0.5));
    let (run, report) = run_scene(&scene, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let q = final_positions(&report);
    let expected = [0.3, 0.3 * 0.5f64.cos(), 0.3 * 1.0f64.cos()];
    for (got, want) in q.iter().zip(expected) {
        assert!((got - want).abs() < 1e-12, "{q:?} vs {expected:?}");
    }
}

#[test]
fn waypoints_times_its_path_by_the_slowest_joint_and_ends_on_the_last_point() {
    let dir = scratch_dir("example-waypoints");
    // From 0 to (1, -1.2, 0.5) at half speed: shoulder 1 / (0.5·2.0) = 1.0 s,
    // elbow 1.2 / (0.5·2.5) = 0.96 s, wrist 0.5 / (0.5·3.0) = 0.33 s → 1.0 s.
    let params = "waypoints = [1.0, -1.2, 0.5]\nspeed_scale = 0.5";
    let scene = write_scene(&dir, "ok.toml", &one_arm("waypoints", params, 0.5));
    let (run, report) = run_scene(&scene, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let c = controller(&report, "c");
    assert_eq!(c["status"], "exact_solution");
    assert_eq!(c["report"]["path_duration_s"], 1.0);
    assert_eq!(c["report"]["finished"], false);
    // Halfway through the segment at 0.5 s.
    let q = final_positions(&report);
    for (got, want) in q.iter().zip([0.5, -0.6, 0.25]) {
        assert!((got - want).abs() < 1e-12, "{q:?}");
    }
    let scene = write_scene(&dir, "done.toml", &one_arm("waypoints", params, 1.5));
    let (_, report) = run_scene(&scene, &[]);
    assert_eq!(final_positions(&report), [1.0, -1.2, 0.5]);
    assert_eq!(controller(&report, "c")["report"]["finished"], true);
}

#[test]
fn waypoints_refuses_unreachable_goals_like_a_planner() {
    let dir = scratch_dir("example-waypoints-bad");
    for (params, expected) in [
        (
            "waypoints = [3.0, 0.0, 0.0]",
            "waypoint 1 puts joint 0 of `arm` at 3, outside [-2.6, 2.6]",
        ),
        (
            "waypoints = [0.0, 0.0]",
            "2 waypoint values are not a multiple of `arm`'s 3 joints",
        ),
    ] {
        let scene = write_scene(&dir, "bad.toml", &one_arm("waypoints", params, 0.2));
        let (run, report) = run_scene(&scene, &[]);
        assert_eq!(run.code, 1, "no solution exits 1");
        assert_eq!(report["outcome"], "no_solution");
        let c = controller(&report, "c");
        assert_eq!(c["status"], "invalid_goal");
        assert_eq!(c["message"], expected);
        assert_eq!(
            final_positions(&report),
            [0.0, 0.0, 0.0],
            "its robot held still"
        );
    }
}
