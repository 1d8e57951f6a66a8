//! The `stairs` plugin on its scene: from the head camera alone, the
//! elevation map finds the floor, the three unseen steps and the landing
//! at their true heights (the scene's boxes), and the robot walks up onto
//! the landing — every sole wholly on one surface, the ZMP of the recorded
//! motion inside the soles, nothing touched, the pelvis over the goal, as
//! the host's checks find from the record. Pushed sideways, it walks on
//! with FAPA and stops without.

use gantry_tests::{gantry, repo_root, run_scene};

#[test]
fn the_unseen_steps_are_mapped_at_their_heights_and_climbed() {
    let scene = repo_root().join("scenes/stairs-up.toml");
    let (run, report) = run_scene(&scene, &[]);
    let controller = &report["controllers"][0]["report"];
    let context = format!("{controller}\n{}", run.stderr);
    assert!(controller["images"].as_u64().unwrap() >= 100, "{context}");
    // The true tops: floor, step 1, step 2, landing.
    let heights: Vec<f64> = controller["patch_heights"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| h.as_f64().unwrap())
        .collect();
    let tops = [0.0, 0.08, 0.16, 0.24];
    for top in tops {
        assert!(
            heights.iter().any(|h| (h - top).abs() < 1e-3),
            "no patch at {top} m: {heights:?}"
        );
    }
    // And no patch at a height that is not a true top (the floor may be
    // in pieces where the robot's legs hide it).
    assert!(
        heights
            .iter()
            .all(|h| tops.iter().any(|t| (h - t).abs() < 1e-3)),
        "{heights:?}"
    );
    // The walk reached the goal on the landing, and the host's checks of
    // the executed motion passed: balance (soles on one surface each, ZMP
    // inside), collisions, limits, the pelvis over the goal.
    assert_eq!(controller["reached"], true, "{context}");
    assert!(controller["stopped"].is_null(), "{context}");
    assert!(
        (controller["highest_planned"].as_f64().unwrap() - 0.24).abs() < 1e-3,
        "{context}"
    );
    let verification = &report["verification"];
    assert_eq!(verification["passed"], true, "{verification}\n{context}");
    let balance = &verification["balance"][0];
    assert_eq!(balance["outside"], 0, "{balance}");
    assert_eq!(balance["off_surface"], 0, "{balance}");
    assert_eq!(report["outcome"], "success", "{context}");
}

#[test]
fn pushed_sideways_the_walk_goes_on_with_fapa_and_stops_without() {
    // scenes/push-walk.toml: 50 N on the torso for 0.1 s, 0.1 s into the
    // first swing. Plain IS-MPC's QP has no solution two steps into the
    // push; with F-FAPA the swing is shortened and its landing moved out,
    // and the walk reaches the goal with every check of the executed motion
    // passed — the ZMP of the recorded motion less the push inside the
    // soles.
    let scene = repo_root().join("scenes/push-walk.toml");
    let (run, report) = run_scene(&scene, &[]);
    let controller = &report["controllers"][0]["report"];
    let context = format!("{controller}\n{}", run.stderr);
    assert_eq!(controller["largest_push"], 50.0, "{context}");
    assert!(controller["adaptations"].as_u64().unwrap() > 0, "{context}");
    assert_eq!(controller["reached"], true, "{context}");
    assert_eq!(report["verification"]["passed"], true, "{context}");
    assert_eq!(report["outcome"], "success", "{context}");

    let (run, report) = run_scene(&scene, &["--set", "walker.fapa=\"off\""]);
    let controller = &report["controllers"][0]["report"];
    let context = format!("{controller}\n{}", run.stderr);
    assert_eq!(controller["adaptations"], 0, "{context}");
    assert_eq!(controller["reached"], false, "{context}");
    let stopped = controller["stopped"].as_str().unwrap();
    assert!(
        stopped.contains("IS-MPC QP is infeasible at t = 1.1")
            || stopped.contains("IS-MPC QP is infeasible at t = 1.2"),
        "{context}"
    );
    assert_eq!(report["outcome"], "verification_failed", "{context}");
}

#[test]
fn the_push_frontier_needs_a_scene_with_pushes() {
    let scene = repo_root().join("scenes/stairs-up.toml");
    let run = gantry(&[
        "bench",
        "--push-frontier",
        scene.to_str().unwrap(),
        "--seeds",
        "1",
    ]);
    assert_ne!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stderr.contains("the scene has no `[[push]]`"),
        "{}",
        run.stderr
    );
}

#[test]
fn a_goal_of_four_numbers_is_refused_naming_the_setting() {
    let run = gantry(&[
        "run",
        repo_root().join("scenes/stairs-up.toml").to_str().unwrap(),
        "--duration",
        "0.1",
        "--set",
        "climber.goal=[2.4, 0.0, 0.24, 1.0]",
    ]);
    assert_ne!(run.code, 0, "{}", run.stderr);
    let printed = format!("{}{}", run.stdout, run.stderr);
    assert!(
        printed.contains("`goal` takes [x, y] or [x, y, z], not 4 numbers"),
        "{printed}"
    );
    assert!(printed.contains("climber"), "{printed}");
}
