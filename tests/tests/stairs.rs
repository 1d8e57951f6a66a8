//! The `stairs` plugin on its scene: from the head camera alone, the
//! elevation map finds the floor, the three unseen steps and the landing
//! at their true heights (the scene's boxes), and the footstep plan puts
//! soles on the steps. (Walking them is not done yet: the whole body
//! cannot follow the gait past the first step, and the run fails its
//! checks — the scene's header says why.)

use gantry_tests::{repo_root, run_scene};

#[test]
fn the_unseen_steps_are_mapped_at_their_heights_and_planned_onto() {
    let scene = repo_root().join("scenes/stairs-up.toml");
    let (run, report) = run_scene(&scene, &["--duration", "1.5"]);
    let controller = &report["controllers"][0]["report"];
    assert!(
        controller["images"].as_u64().unwrap() >= 10,
        "{controller}\n{}",
        run.stderr
    );
    // The true tops: floor, step 1, step 2, landing.
    let heights: Vec<f64> = controller["patch_heights"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| h.as_f64().unwrap())
        .collect();
    let tops = [0.0, 0.025, 0.05, 0.075];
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
    // The first plan climbs onto the unseen steps.
    assert!(
        controller["highest_planned"].as_f64().unwrap() > 0.025 - 1e-3,
        "{controller}"
    );
    assert!(controller["plans"].as_u64().unwrap() >= 1);
}
