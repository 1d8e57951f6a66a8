//! `gantry run --record`: the record holds every step, survives the run
//! being killed, and `gantry replay` reads it back.

use std::process::{Command, Stdio};

use gantry_tests::{gantry, repo_root, scratch_dir, write_scene};

/// A sine-driven arm and a ball moving along a trajectory.
const SCENE: &str = r#"
[simulation]
dt = 0.01
duration = 1.0

[[robot]]
name = "arm"
urdf = "@ROBOTS@/planar3.urdf"

[[controller]]
name = "driver"
plugin = "sine"
robots = ["arm"]

[[obstacle]]
name = "ball"
shape = { type = "sphere", radius = 0.1 }
[obstacle.trajectory]
waypoints = [{ t = 0.0, position = [1, 0, 0] }, { t = 1.0, position = [1, 1, 0] }]
"#;

fn lines(file: &std::path::Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(file)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn a_record_holds_every_step_and_replays_as_columns() {
    let dir = scratch_dir("record-full");
    let scene = write_scene(&dir, "scene.toml", SCENE);
    let record = dir.join("run.rec");
    let run = gantry(&[
        "-q",
        "run",
        scene.to_str().unwrap(),
        "--record",
        record.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let lines = lines(&record);
    // The header, then t = 0 and each of the 100 steps.
    assert_eq!(lines.len(), 1 + 101);
    assert_eq!(lines[0]["format"], "gantry-record");
    assert_eq!(
        lines[0]["robots"][0]["joints"],
        serde_json::json!(["shoulder", "elbow", "wrist"])
    );
    for (k, sample) in lines[1..].iter().enumerate() {
        let t = sample["t"].as_f64().unwrap();
        assert!((t - k as f64 * 0.01).abs() < 1e-9, "sample {k} at {t}");
        assert_eq!(sample["robots"][0]["q"].as_array().unwrap().len(), 3);
    }
    // The ball is where its trajectory says: (1, t, 0) at t.
    let last = &lines[101];
    let ball = last["objects"]["ball"].as_array().unwrap();
    assert!((ball[1].as_f64().unwrap() - 1.0).abs() < 1e-9, "{ball:?}");
    // The sine plugin moves the arm: positions change over time.
    assert_ne!(lines[1]["robots"][0]["q"], last["robots"][0]["q"]);

    let columns = dir.join("run.json");
    let replay = gantry(&[
        "replay",
        record.to_str().unwrap(),
        "--json",
        columns.to_str().unwrap(),
    ]);
    assert_eq!(replay.code, 0, "{}", replay.stderr);
    assert!(replay.stdout.contains("101 samples"), "{}", replay.stdout);
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&columns).unwrap()).unwrap();
    assert_eq!(doc["time"].as_array().unwrap().len(), 101);
    let shoulder = &doc["robots"][0]["positions"][0];
    assert_eq!(shoulder.as_array().unwrap().len(), 101);
    assert_eq!(shoulder[100], last["robots"][0]["q"][0]);
}

#[cfg(unix)]
#[test]
fn a_killed_run_leaves_a_record_that_loads_up_to_its_last_step() {
    let dir = scratch_dir("record-killed");
    let scene = write_scene(
        &dir,
        "scene.toml",
        &SCENE.replace("duration = 1.0", "duration = 1e6"),
    );
    let record = dir.join("run.rec");
    let mut child = Command::new(gantry_tests::gantry_exe())
        .args([
            "-q",
            "run",
            scene.to_str().unwrap(),
            "--record",
            record.to_str().unwrap(),
        ])
        .current_dir(repo_root())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    // SIGKILL: no handler runs, nothing is flushed on the way out.
    child.kill().unwrap();
    child.wait().unwrap();
    let replay = gantry(&["replay", record.to_str().unwrap()]);
    assert_eq!(replay.code, 0, "{}", replay.stderr);
    let text = std::fs::read_to_string(&record).unwrap();
    let complete: Vec<&str> = text
        .split_inclusive('\n')
        .filter(|l| l.ends_with('\n'))
        .collect();
    let samples = complete.len() - 1;
    assert!(samples > 10, "only {samples} samples after 0.7 s");
    assert!(
        replay.stdout.contains(&format!("{samples} samples")),
        "{samples} complete lines; replay says: {}",
        replay.stdout
    );
    // The samples are consecutive steps: nothing missing before the end.
    let last: serde_json::Value = serde_json::from_str(complete[samples]).unwrap();
    let t = last["t"].as_f64().unwrap();
    assert!(
        (t - (samples - 1) as f64 * 0.01).abs() < 1e-6,
        "{t} after {samples} samples"
    );
}

#[test]
fn plot_draws_joints_against_limits_distances_and_graph_streams() {
    let dir = scratch_dir("record-plot");
    let record = dir.join("demo.rec");
    let scene = repo_root().join("scenes/demo.toml");
    let run = gantry(&[
        "-q",
        "run",
        scene.to_str().unwrap(),
        "--duration",
        "2",
        "--record",
        record.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    // The waypoints plugin drew its tool's path (100 segments) in `start`:
    // it is in the record's first sample.
    let first = &lines(&record)[1];
    let overlay = &first["overlays"]["tour/arm_south/path"];
    assert_eq!(
        overlay["segments"].as_array().map(Vec::len),
        Some(600),
        "{first}"
    );
    let out = dir.join("plots");
    let plot = gantry(&[
        "plot",
        record.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(plot.code, 0, "{}", plot.stderr);
    let svg = |name: &str| {
        std::fs::read_to_string(out.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
    };
    let positions = svg("arm_south-positions.svg");
    for text in [
        "arm_south: joint positions",
        "shoulder",
        "elbow",
        "wrist",
        "time (s)",
    ] {
        assert!(
            positions.contains(text),
            "no `{text}` in the positions figure"
        );
    }
    // The waypoints plugin's tracking error, recorded through the host API.
    let graph = svg("graph-tour_arm_south_tracking_error.svg");
    assert!(graph.contains("tour/arm_south/tracking_error"));
    assert!(svg("arm_south-distance.svg").contains("minimum distance"));
    let index = svg("index.html");
    assert_eq!(
        index.matches("<img").count(),
        plot.stdout.lines().count() - 1
    );
}
