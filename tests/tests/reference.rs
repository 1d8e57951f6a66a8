//! Kinematics and dynamics against an independent library on published
//! robots: `tests/reference/pinocchio_reference.py` compares `gantry query`
//! with Pinocchio on every URDF of the `example-robot-data` package (arms,
//! hands, quadrupeds, humanoids; 66 load), to 1e-9.
//!
//! Needs Python with `pin` and `example-robot-data` (`.ci/run` installs
//! them). Without them the test says so and passes, unless
//! `GANTRY_REQUIRE_REFERENCES` is set (as CI does), when it fails.

use std::process::Command;

use gantry_tests::{gantry_exe, repo_root};

#[test]
fn kinematics_and_dynamics_agree_with_pinocchio_on_published_robots() {
    let script = repo_root().join("tests/reference/pinocchio_reference.py");
    let output = Command::new("python3")
        .arg(&script)
        .arg(gantry_exe())
        .args(["--samples", "3", "--tolerance", "1e-9"])
        .output();
    let required = std::env::var_os("GANTRY_REQUIRE_REFERENCES").is_some();
    let output = match output {
        Ok(output) => output,
        Err(e) if !required => {
            eprintln!("skipped: python3 is not available ({e})");
            return;
        }
        Err(e) => panic!("python3 is needed for the reference check: {e}"),
    };
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    if output.status.code() == Some(2) && !required {
        eprintln!("skipped: {}", stderr.trim());
        return;
    }
    assert!(output.status.success(), "{stdout}\n{stderr}");
    let summary: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert!(summary["agree"].as_u64().unwrap() >= 60, "{stdout}");
    assert_eq!(summary["disagree"], serde_json::json!([]), "{stdout}");
}
