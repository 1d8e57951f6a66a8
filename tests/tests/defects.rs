//! Smaller defects found by trying Gantry as a new user would, each kept
//! fixed here: bad input gets a clear error, and the answers say what they
//! mean.

use gantry_tests::{gantry, query, repo_root, scratch_dir, write_scene};

#[test]
fn ik_requests_refuse_bad_quaternions_and_endless_restarts_and_answer_in_joint_order() {
    let ik = |extra: &str| {
        format!(
            r#"{{"op":"ik","robot":"arm_west","frame":"hand","position":[-0.3,0.3,0.1]{extra}}}"#
        )
    };
    let answers = query(
        &["scenes/demo.toml"],
        &[
            ik(r#","quaternion":[0,0,0,0]"#),
            ik(r#","quaternion":[0,0,0,5]"#),
            ik(r#","restarts":4294967295"#),
            ik(""),
            r#"{"op":"rnea","robot":"arm_west","q":{},"v":{"shoulder":1e200},"a":{}}"#.to_owned(),
        ],
    );
    for (k, said) in [
        (0, "must be finite and of unit length"),
        (1, "must be finite and of unit length"),
        (2, "\"restarts\" must be at most 1000"),
        (4, "overflow"),
    ] {
        let error = answers[k]["error"].as_str().unwrap_or_default();
        assert!(error.contains(said), "{k}: {}", answers[k]);
    }
    // The solution lists the joints in the URDF's order, not alphabetically.
    let q: Vec<&String> = answers[3]["q"].as_object().unwrap().keys().collect();
    assert_eq!(q, ["shoulder", "elbow", "wrist"], "{}", answers[3]);
}

#[test]
fn a_robot_listed_twice_in_one_controller_is_named_as_such() {
    let dir = scratch_dir("defects-twice");
    let scene = write_scene(
        &dir,
        "twice.toml",
        "[[robot]]\nname = \"r\"\nurdf = \"@ROBOTS@/planar3.urdf\"\n\n[[controller]]\nname = \"c\"\nplugin = \"sine\"\nrobots = [\"r\", \"r\"]\n",
    );
    let run = gantry(&["check", scene.to_str().unwrap()]);
    assert_eq!(run.code, 2);
    assert!(
        run.stderr
            .contains("twice.toml:8:16: controller `c` lists robot `r` twice"),
        "{}",
        run.stderr
    );
}

#[test]
fn an_unwritable_report_is_refused_before_the_run() {
    let run = gantry(&[
        "run",
        "scenes/demo.toml",
        "--report",
        "/nonexistent-folder/report.json",
    ]);
    assert_eq!(run.code, 2, "{}", run.stderr);
    assert!(
        run.stderr
            .contains("cannot write /nonexistent-folder/report.json"),
        "{}",
        run.stderr
    );
    assert!(
        !run.stdout.contains("outcome:"),
        "it did not simulate first"
    );
}

#[test]
fn replay_and_plot_find_the_records_scene_from_any_folder() {
    let dir = scratch_dir("defects-record-scene");
    let record = dir.join("demo.rec");
    let run = gantry(&[
        "run",
        "scenes/demo.toml",
        "--duration",
        "0.2",
        "--record",
        record.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    // From the record's folder, where `scenes/demo.toml` does not exist.
    let output = std::process::Command::new(gantry_tests::gantry_exe())
        .args(["plot", "demo.rec", "--out", "figures"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(dir.join("figures/index.html").is_file());
}

#[test]
fn gantry_plan_takes_spaced_goals_the_only_robot_and_reports_no_refused_path() {
    let goal = "0, -0.6833209315459555, 0, 0.940557952184358, 0, 0.0530825590995373, 0";
    let window = "scenes/planning/lwr_window.toml";
    let run = gantry(&["plan", window, "--goal", goal]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stdout.starts_with("lwr: exact_solution"),
        "{}",
        run.stdout
    );
    // Edges checked every 1 rad step through the window's frame; the
    // re-validation at 0.5 rad finds the path in collision.
    let run = gantry(&[
        "plan",
        window,
        "--goal",
        goal,
        "--resolution",
        "1.0",
        "--range",
        "3",
        "--seed",
        "1",
        "--json",
    ]);
    assert_eq!(run.code, 1, "{}", run.stderr);
    let answer: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(answer["validated"], false, "{answer}");
    assert_eq!(answer["path"], serde_json::json!([]), "{answer}");
    // Several robots: --robot is needed, and the robots are listed.
    let run = gantry(&["plan", "scenes/demo.toml", "--goal", "0,0,0"]);
    assert_eq!(run.code, 2);
    assert!(
        run.stderr.contains("say which with --robot") && run.stderr.contains("arm_west"),
        "{}",
        run.stderr
    );
}

#[test]
fn gantry_plan_honours_its_time_limit_at_any_resolution() {
    let goal = "0, -0.6833209315459555, 0, 0.940557952184358, 0, 0.0530825590995373, 0";
    let started = std::time::Instant::now();
    let run = gantry(&[
        "plan",
        "scenes/planning/lwr_window.toml",
        "--goal",
        goal,
        "--resolution",
        "1e-9",
        "--time",
        "1",
    ]);
    assert_eq!(run.code, 1, "{}\n{}", run.stdout, run.stderr);
    assert!(run.stdout.contains("timeout"), "{}", run.stdout);
    // One second of planning, and the start-up; not minutes.
    assert!(started.elapsed().as_secs_f64() < 20.0);
    for bad in ["1e20", "inf", "0", "-1"] {
        let time = format!("--time={bad}");
        let run = gantry(&[
            "plan",
            "scenes/planning/lwr_window.toml",
            "--goal",
            goal,
            &time,
        ]);
        assert_eq!(run.code, 2, "--time {bad}: {}", run.stderr);
        assert!(run.stderr.contains("--time must be"), "{}", run.stderr);
    }
}

#[test]
fn scenes_refuse_sizes_and_positions_f32_geometry_cannot_hold_and_unknown_mesh_formats() {
    let dir = scratch_dir("defects-extents");
    let obstacle = |shape: &str, position: &str| {
        format!("[[obstacle]]\nname = \"o\"\nshape = {shape}\nposition = {position}\n")
    };
    for (text, said) in [
        (
            obstacle(
                "{ type = \"box\", size = [1e20, 1.0, 1.0] }",
                "[0.0, 0.0, 0.0]",
            ),
            "shape sizes must be from",
        ),
        (
            obstacle("{ type = \"sphere\", radius = 0.1 }", "[1e9, 0.0, 0.0]"),
            "must be finite and within 10000 m",
        ),
    ] {
        let scene = write_scene(&dir, "far.toml", &text);
        let run = gantry(&["check", scene.to_str().unwrap()]);
        assert_eq!(run.code, 2, "{text}");
        assert!(
            run.stderr.contains("far.toml:") && run.stderr.contains(said),
            "{}",
            run.stderr
        );
    }
    std::fs::write(dir.join("part.ply"), "ply\n").unwrap();
    let scene = write_scene(
        &dir,
        "ply.toml",
        &obstacle(
            "{ type = \"mesh\", file = \"part.ply\" }",
            "[0.0, 0.0, 0.0]",
        ),
    );
    let run = gantry(&["check", scene.to_str().unwrap()]);
    assert_eq!(run.code, 2);
    assert!(
        run.stderr
            .contains("part.ply: is in no format Gantry reads"),
        "{}",
        run.stderr
    );
    assert!(!run.stderr.contains("{path"), "{}", run.stderr);
}

#[test]
fn scene_robots_are_named_as_the_scene_names_them() {
    let scene = gantry_host::scene::load_scene(&repo_root().join("scenes/demo.toml")).unwrap();
    // planar3.urdf calls itself `planar3`; the scene's names win.
    assert_eq!(scene.robots[0].model.name, "arm_west");
}
