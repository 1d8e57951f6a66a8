//! Kinematics, dynamics and collision against independent libraries on
//! published robots (the URDFs and meshes of the `example-robot-data`
//! package):
//! - `tests/reference/pinocchio_reference.py` compares `gantry query` with
//!   Pinocchio on every loadable robot (66), with a fixed and with a
//!   floating base: FK, Jacobians, CoM, RNEA and CRBA, to 1e-9;
//! - `tests/reference/coal_collision_reference.py` compares collision
//!   verdicts against a box, minimum distances to it and self-collision
//!   pairs with coal (hpp-fcl) on 6 published robots with mesh collision
//!   geometry and Gantry's 15k-triangle LWR4, on thousands of random
//!   configurations;
//! - `tests/reference/stairs_recheck.py` re-checks the recorded walks of
//!   the stairs scenes and the pushed walk with Pinocchio and the scenes'
//!   true boxes: every stance sole wholly on one surface, the ZMP (less the
//!   push) inside the soles, the pelvis at the goal.
//!
//! They need Python with `pin` and `example-robot-data` (`.ci/run` installs
//! them). Without them each test says so and passes, unless
//! `GANTRY_REQUIRE_REFERENCES` is set (as CI does), when it fails.

use std::process::Command;

use gantry_tests::{gantry_exe, repo_root};

/// Runs a reference script and returns its JSON summary (its last line), or
/// `None` when the reference libraries are missing and not required.
fn reference(script: &str, args: &[&str]) -> Option<serde_json::Value> {
    let required = std::env::var_os("GANTRY_REQUIRE_REFERENCES").is_some();
    let output = match Command::new("python3")
        .arg(repo_root().join("tests/reference").join(script))
        .arg(gantry_exe())
        .args(args)
        .output()
    {
        Ok(output) => output,
        Err(e) if !required => {
            eprintln!("skipped: python3 is not available ({e})");
            return None;
        }
        Err(e) => panic!("python3 is needed for the reference checks: {e}"),
    };
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    if output.status.code() == Some(2) && !required {
        eprintln!("skipped: {}", stderr.trim());
        return None;
    }
    assert!(output.status.success(), "{script}:\n{stdout}\n{stderr}");
    Some(
        serde_json::from_str(stdout.lines().last().expect("a summary line"))
            .expect("a JSON summary"),
    )
}

#[test]
fn kinematics_and_dynamics_agree_with_pinocchio_on_published_robots() {
    let Some(summary) = reference(
        "pinocchio_reference.py",
        &["--samples", "3", "--tolerance", "1e-9"],
    ) else {
        return;
    };
    assert!(summary["agree"].as_u64().unwrap() >= 60, "{summary}");
    assert_eq!(summary["disagree"], serde_json::json!([]), "{summary}");
}

#[test]
fn floating_base_kinematics_and_dynamics_agree_with_pinocchio() {
    // Humanoids and quadrupeds as they walk: a free-flyer base at a random
    // pose, its six velocity variables in every Jacobian, torque and B.
    let Some(summary) = reference(
        "pinocchio_reference.py",
        &["--samples", "3", "--tolerance", "1e-9", "--floating-base"],
    ) else {
        return;
    };
    assert!(summary["agree"].as_u64().unwrap() >= 60, "{summary}");
    assert_eq!(summary["disagree"], serde_json::json!([]), "{summary}");
}

#[test]
fn collision_verdicts_agree_with_coal_on_published_meshes() {
    let Some(summary) = reference(
        "coal_collision_reference.py",
        &["--samples", "500", "--margin", "1e-3"],
    ) else {
        return;
    };
    assert!(
        summary["configurations"].as_u64().unwrap() >= 3000,
        "{summary}"
    );
    assert_eq!(summary["disagree"], serde_json::json!([]), "{summary}");
}

#[test]
fn stairs_walks_pass_an_independent_recheck_with_pinocchio() {
    // Each stairs scene's recorded walk (seed 1), and the pushed walk with
    // FAPA, re-checked outside Gantry: Pinocchio's FK for the soles on the
    // scene's true boxes, its RNEA for the ZMP (less the push), the pelvis
    // at the goal.
    for scene in ["stairs-up", "stairs-up-down", "stairs-turn", "push-walk"] {
        let path = repo_root().join(format!("scenes/{scene}.toml"));
        let Some(summary) = reference(
            "stairs_recheck.py",
            &[path.to_str().expect("utf-8 path"), "--seed", "1"],
        ) else {
            return;
        };
        assert_eq!(summary["passed"], true, "{scene}: {summary}");
        assert!(
            summary["steps"].as_u64().unwrap() > 1000,
            "{scene}: {summary}"
        );
        assert!(
            summary["min_zmp_margin_m"].as_f64().unwrap() >= 0.0,
            "{scene}: {summary}"
        );
    }
}
