//! Every `gantry run` checks the motion it executed: collisions with
//! obstacles, other robots and self, joint limits, and the scene's task
//! checks; a failure is `verification_failed` (exit code 3) with the first
//! failure named, in the summary and in the report.

use gantry_tests::{repo_root, run_scene, scratch_dir, write_scene};

/// Two arms facing each other, mirrored, swing their shoulders from
/// ±1.2 to ∓1.2 rad in 2 s (on scene trajectories, no plugin), through a
/// thin wall between them and through each other.
const CROSSING: &str = r#"
[simulation]
dt = 0.01
duration = 2.0

[[robot]]
name = "a"
urdf = "@ROBOTS@/planar3.urdf"
position = [-0.5, 0.0, 0.0]
initial = { shoulder = 1.2 }
[robot.trajectory]
waypoints = [{ t = 0.0, q = { shoulder = 1.2 } }, { t = 2.0, q = { shoulder = -1.2 } }]

[[robot]]
name = "b"
urdf = "@ROBOTS@/planar3.urdf"
position = [0.5, 0.0, 0.0]
rpy = [0.0, 0.0, 3.14159265]
initial = { shoulder = -1.2 }
[robot.trajectory]
waypoints = [{ t = 0.0, q = { shoulder = -1.2 } }, { t = 2.0, q = { shoulder = 1.2 } }]

[[obstacle]]
name = "wall"
shape = { type = "box", size = [0.04, 2.0, 0.4] }
position = [0.0, 0.0, 0.1]
"#;

#[test]
fn arms_swinging_through_a_wall_fail_verification_at_the_first_contact() {
    let dir = scratch_dir("verify-crossing");
    let scene = write_scene(&dir, "crossing.toml", CROSSING);
    let (run, report) = run_scene(&scene, &[]);
    assert_eq!(run.code, 3, "{}\n{}", run.stdout, run.stderr);
    assert_eq!(report["outcome"], "verification_failed");
    let v = &report["verification"];
    assert_eq!(v["passed"], false);
    let first = &v["first_failure"];
    assert_eq!(first["kind"], "collision", "{first}");
    assert_eq!(first["robot"], "a", "{first}");
    assert_eq!(first["other"], "wall", "{first}");
    // Arm a's tip (0.9 m out from x = −0.5, its hand 5 cm wide) reaches the
    // wall's face at x = −0.02 once cos(shoulder) ≥ 0.48 / 0.95, that is
    // |shoulder| ≤ 1.04 rad, which the trajectory passes at t ≈ 0.13 s.
    let t = first["time"].as_f64().unwrap();
    assert!((0.05..0.3).contains(&t), "{first}");
    assert!(first["depth_m"].as_f64().unwrap() >= 0.0, "{first}");
    for robot in v["robots"].as_array().unwrap() {
        assert!(robot["collisions"].as_u64().unwrap() > 0, "{robot}");
    }
    assert!(
        run.stdout.contains("first failure: t = ") && run.stdout.contains("`a/"),
        "{}",
        run.stdout
    );
    assert!(run.stdout.contains("outcome: verification_failed"));
}

#[test]
fn the_old_demo_fails_with_the_touching_hands_named_and_no_verify_skips_it() {
    let scene = repo_root().join("tests/scenes/arms-touching.toml");
    let (run, report) = run_scene(&scene, &[]);
    assert_eq!(run.code, 3, "{}\n{}", run.stdout, run.stderr);
    let first = &report["verification"]["first_failure"];
    assert_eq!(first["time"], 0.0, "{first}");
    assert_eq!(first["robot"], "arm_west", "{first}");
    assert_eq!(first["link"], "hand", "{first}");
    assert_eq!(first["other"], "arm_east/hand", "{first}");
    let (run, report) = run_scene(&scene, &["--no-verify"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(report["outcome"], "success");
    assert!(report.get("verification").is_none());
}

#[test]
fn what_a_robot_may_touch_is_a_contact_not_a_failure() {
    let dir = scratch_dir("verify-may-touch");
    let allowed = CROSSING.replace(
        "position = [-0.5, 0.0, 0.0]",
        "position = [-0.5, 0.0, 0.0]\nmay_touch = [\"wall\", \"b\"]",
    );
    let allowed = allowed.replace(
        "position = [0.5, 0.0, 0.0]",
        "position = [0.5, 0.0, 0.0]\nmay_touch = [\"wall\", \"a\"]",
    );
    let scene = write_scene(&dir, "allowed.toml", &allowed);
    let (run, report) = run_scene(&scene, &[]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    let v = &report["verification"];
    assert_eq!(v["passed"], true);
    for robot in v["robots"].as_array().unwrap() {
        assert_eq!(robot["collisions"], 0, "{robot}");
        assert!(robot["contacts"].as_u64().unwrap() > 0, "{robot}");
    }
    // A name that is nothing in the scene is refused where it is written.
    let wrong = allowed.replace("[\"wall\", \"b\"]", "[\"wal\"]");
    let scene = write_scene(&dir, "wrong.toml", &wrong);
    let run = gantry_tests::gantry(&["run", scene.to_str().unwrap()]);
    assert_eq!(run.code, 2);
    assert!(
        run.stderr.contains("wrong.toml:") && run.stderr.contains("`wal`"),
        "{}",
        run.stderr
    );
}

#[test]
fn a_failed_task_check_fails_the_run() {
    let dir = scratch_dir("verify-task");
    // Arm a alone on its trajectory, its tool asked to stay on a circle it
    // never goes near.
    let text = CROSSING
        .split("[[robot]]\nname = \"b\"")
        .next()
        .unwrap()
        .to_owned()
        + "[[task_check]]\nrobots = [\"a\"]\nlink = \"tool_tip\"\ncircle = { center = [2.0, 2.0, 0.5], radius = 0.1, normal = [0.0, 0.0, 1.0] }\ntolerance = 0.001\n";
    let scene = write_scene(&dir, "task.toml", &text);
    let (run, report) = run_scene(&scene, &[]);
    assert_eq!(run.code, 3, "{}\n{}", run.stdout, run.stderr);
    let v = &report["verification"];
    assert_eq!(v["tasks"][0]["passed"], false, "{v}");
    let first = &v["first_failure"];
    assert_eq!(first["kind"], "task", "{first}");
    assert_eq!(first["time"], 0.0, "{first}");
}

#[test]
fn a_point_task_passes_where_the_link_ends_and_fails_where_it_only_passed() {
    // Arm a alone swings its shoulder from 1.2 to −1.2 rad: the tool tip
    // (0.9 m from the shoulder, 0.1 m up, base at x = −0.5) ends at
    // (−0.5 + 0.9 cos 1.2, −0.9 sin 1.2, 0.1) and starts mirrored in y.
    let (c, s) = (0.9 * 1.2f64.cos(), 0.9 * 1.2f64.sin());
    for (y, passes) in [(-s, true), (s, false)] {
        let dir = scratch_dir(&format!("verify-point-{passes}"));
        let text = CROSSING
            .split("[[robot]]\nname = \"b\"")
            .next()
            .unwrap()
            .to_owned()
            + &format!(
                "[[task_check]]\nrobots = [\"a\"]\nlink = \"tool_tip\"\npoint = [{}, {y}, 0.1]\ntolerance = 0.001\n",
                -0.5 + c
            );
        let scene = write_scene(&dir, "point.toml", &text);
        let (run, report) = run_scene(&scene, &[]);
        let v = &report["verification"];
        assert_eq!(v["tasks"][0]["passed"], passes, "{v}");
        if passes {
            assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
        } else {
            // Where it started, not where it ended: failed at the end.
            assert_eq!(run.code, 3, "{}", run.stdout);
            assert_eq!(v["first_failure"]["kind"], "task", "{v}");
            assert_eq!(v["first_failure"]["time"], 2.0, "{v}");
        }
    }
}

/// The NAO-sized humanoid standing still (no controller, no physics) with
/// its soles 0.5 mm over `height`, above a 5 cm platform whose near edge
/// lies at x = `edge` (the soles span about x = −0.07 to 0.09).
fn standing_over_a_platform(height: f64, edge: f64) -> String {
    format!(
        r#"
[simulation]
dt = 0.01
duration = 0.5

[[robot]]
name = "nao"
urdf = "@ROBOTS@/nao_like.urdf"
floating_base = true
position = [0.00152, 0.0, {z}]
initial = {{ LHipPitch = -0.55, LKneePitch = 1.1, LAnklePitch = -0.55, RHipPitch = -0.55, RKneePitch = 1.1, RAnklePitch = -0.55, LShoulderPitch = 1.45, RShoulderPitch = 1.45 }}

[[obstacle]]
name = "platform"
shape = {{ type = "box", size = [0.6, 0.6, 0.05] }}
position = [{x}, 0.0, 0.025]

[[balance_check]]
robot = "nao"
feet = ["l_foot", "r_foot"]
"#,
        z = 0.30317 + height + 0.0005,
        x = edge + 0.3,
    )
}

#[test]
fn soles_stand_on_a_box_top_as_on_the_ground_and_not_across_its_edge() {
    // On the platform: balanced, every sole wholly on its top face.
    let dir = scratch_dir("verify-platform");
    let scene = write_scene(&dir, "on.toml", &standing_over_a_platform(0.05, -0.2));
    let (run, report) = run_scene(&scene, &[]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    let b = &report["verification"]["balance"][0];
    assert_eq!(b["passed"], true, "{b}");
    assert_eq!(b["off_surface"], 0, "{b}");
    assert_eq!(b["airborne"], 0, "{b}");
    // Over the platform's edge (its toes on it, heels in the air): the
    // soles are not wholly on one surface.
    let scene = write_scene(&dir, "edge.toml", &standing_over_a_platform(0.05, 0.0));
    let (run, report) = run_scene(&scene, &[]);
    assert_eq!(run.code, 3, "{}\n{}", run.stdout, run.stderr);
    let b = &report["verification"]["balance"][0];
    assert_eq!(b["passed"], false, "{b}");
    assert!(b["off_surface"].as_u64().unwrap() > 0, "{b}");
    assert!(
        run.stdout.contains("not wholly on one surface"),
        "{}",
        run.stdout
    );
    // 5 cm up with the platform away: nothing under the soles.
    let scene = write_scene(&dir, "air.toml", &standing_over_a_platform(0.05, 1.0));
    let (run, report) = run_scene(&scene, &[]);
    assert_eq!(run.code, 3, "{}\n{}", run.stdout, run.stderr);
    let b = &report["verification"]["balance"][0];
    assert!(b["airborne"].as_u64().unwrap() > 0, "{b}");
}
