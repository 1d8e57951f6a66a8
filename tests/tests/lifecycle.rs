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
    for fault in [
        "nan_target",
        "out_of_limits",
        "unknown_robot",
        "other_robot",
    ] {
        let params = format!(
            "fail_in = \"step\"\nfault = \"{fault}\"\nat_step = 5\nother_robot = \"healthy\""
        );
        let path = write_scene(&dir, &format!("{fault}.toml"), &scene(&params));
        let (run, report) = run_scene(&path, &[]);
        assert_eq!(run.code, 1, "{fault}: {}", run.stderr);
        let faulty = controller(&report, "faulty");
        assert_eq!(faulty["rejected_targets"], 1, "{fault}");
        let why = faulty["first_rejection"].as_str().unwrap();
        let expected = match fault {
            "unknown_robot" => "no Robot with index",
            "other_robot" => "robot `healthy` is not assigned to this controller",
            "nan_target" => "is not finite",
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
fn the_robots_of_a_failed_controller_stop_where_they_are() {
    let dir = scratch_dir("lifecycle-hold");
    // The probe drives `victim` toward 0.9 × 2.6 rad; the shoulder moves at
    // its 2 rad/s limit, 0.02 rad per 0.01 s step. It fails at step 10,
    // after 10 steps of motion: the shoulder must stay at 0.2 rad, not go on
    // to 1.0 rad (50 steps) toward the last target it set.
    let params = "drive = true\nfail_in = \"step\"\nfault = \"error\"\nat_step = 10";
    let path = write_scene(&dir, "hold.toml", &scene(params));
    let (run, report) = run_scene(&path, &[]);
    assert_eq!(run.code, 1);
    let victim = &report["robots"][1]["final_positions"][0];
    assert!((victim.as_f64().unwrap() - 0.2).abs() < 1e-12, "{victim}");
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
    // The summary does not call it "ok".
    let line = run
        .stdout
        .lines()
        .find(|l| l.starts_with("faulty"))
        .unwrap();
    assert!(line.contains("NO PLAN"), "{line}");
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
    // The demo scene plus a robot-less probe that reports numbers it draws
    // from its seed.
    let demo = gantry_tests::repo_root().join("scenes/demo.toml");
    let dir = scratch_dir("lifecycle-determinism");
    let text = std::fs::read_to_string(&demo)
        .unwrap()
        .replace("robots/", "@ROBOTS@/")
        + "\n[[controller]]\nname = \"dice\"\nplugin = \"probe\"\n";
    let scene = write_scene(&dir, "demo.toml", &text);
    let report_file = scene.with_extension("report.json");
    let run_bytes = |seed: &str| {
        let (run, report) = run_scene(&scene, &["--seed", seed]);
        assert_eq!(run.code, 0, "{}", run.stderr);
        (std::fs::read(&report_file).unwrap(), report)
    };
    let (first, a) = run_bytes("11");
    let (second, _) = run_bytes("11");
    let (_, c) = run_bytes("12");
    assert!(
        first == second,
        "same scene and seed: byte-identical reports"
    );
    let draws = |r: &serde_json::Value| controller(r, "dice")["report"]["draws"].clone();
    assert_eq!(draws(&a).as_array().map(Vec::len), Some(3));
    assert_ne!(draws(&a), draws(&c), "plugin randomness follows the seed");
    // Step order: priority first (sine_fast has -1), then scene order.
    let order: Vec<&str> = a["controllers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(order, ["sine_fast", "sine_pair", "tour", "dice"]);
}

#[test]
fn a_panic_while_a_plugin_declares_itself_skips_only_that_library() {
    let output = std::process::Command::new(gantry_tests::gantry_exe())
        .args(["plugins", "--json"])
        .env("GANTRY_PROBE_PANIC_IN_MANIFEST", "1")
        .output()
        .unwrap();
    assert!(output.status.success());
    let list: Vec<serde_json::Value> = serde_json::from_slice(&output.stdout).unwrap();
    let probe = gantry_tests::library_file_name("gantry-fixture-probe");
    let entry = |end: &str| {
        list.iter()
            .find(|e| e["path"].as_str().is_some_and(|p| p.ends_with(end)))
            .unwrap_or_else(|| panic!("{end} not listed"))
    };
    let e = entry(&probe);
    assert_eq!(e["status"], "error");
    let error = e["error"].as_str().unwrap();
    assert!(
        error.contains("panicked in `info`: probe fault injected in manifest at"),
        "{error}"
    );
    let sine = gantry_tests::library_file_name("gantry-plugin-sine");
    assert_eq!(entry(&sine)["status"], "loaded");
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

#[cfg(unix)]
#[test]
fn ctrl_c_ends_the_run_cleanly_and_the_report_is_written() {
    use std::process::{Command, Stdio};
    let dir = scratch_dir("lifecycle-interrupt");
    let text = scene("").replace("duration = 0.5", "duration = 1e6");
    let path = write_scene(&dir, "long.toml", &text);
    let report = dir.join("long.report.json");
    let child = Command::new(gantry_tests::gantry_exe())
        .args([
            "-q",
            "run",
            path.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(500));
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let output = child.wait_with_output().unwrap();
    assert_eq!(
        output.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(report["outcome"], "interrupted");
    let steps = report["steps"].as_u64().unwrap();
    assert!(steps > 0 && steps < 100_000_000, "{steps}");
    // Every controller got `end`: the sine plugin reports the steps it took.
    assert_eq!(
        controller(&report, "driver")["report"]["steps"].as_u64(),
        Some(steps)
    );
}

/// A plugin that ends the process in-process (abort, a segfault, a stack
/// overflow, `exit`) cannot be survived there, but the host names the
/// instance, the message and the step, exits with its crash code, and the
/// record holds every step finished before.
#[cfg(unix)]
#[test]
fn a_plugin_ending_the_process_in_process_is_named_and_the_record_kept() {
    let dir = scratch_dir("lifecycle-crash");
    for fault in ["abort", "segfault", "stack_overflow", "exit"] {
        let params = format!("fail_in = \"step\"\nfault = \"{fault}\"\nat_step = 10");
        let path = write_scene(&dir, &format!("{fault}.toml"), &scene(&params));
        let record = dir.join(format!("{fault}.rec"));
        let run = gantry_tests::gantry(&[
            "run",
            path.to_str().unwrap(),
            "--record",
            record.to_str().unwrap(),
        ]);
        let context = format!("{fault}: stdout:\n{}\nstderr:\n{}", run.stdout, run.stderr);
        assert_eq!(run.code, 4, "{context}");
        assert!(
            run.stderr
                .contains("while controller `faulty` (plugin `probe`) in `step` ran, at step 10"),
            "{context}"
        );
        let lines = std::fs::read_to_string(&record).unwrap().lines().count();
        // The header, the initial state and the ten steps before.
        assert!(lines >= 11, "{context}: {lines} record lines");
    }
}

/// A plugin stuck in `start`: the watchdog says so once it is past its
/// budget; Ctrl-C says whom it waits for; a second Ctrl-C exits.
#[cfg(unix)]
#[test]
fn a_stuck_plugin_is_named_by_the_watchdog_and_a_second_ctrl_c_exits() {
    use std::process::{Command, Stdio};
    let dir = scratch_dir("lifecycle-stuck");
    let text = scene("fail_in = \"start\"\nfault = \"hang\"")
        .replace("planning_budget = 1.0", "planning_budget = 0.2");
    let path = write_scene(&dir, "stuck.toml", &text);
    let child = Command::new(gantry_tests::gantry_exe())
        .args(["-q", "run", path.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let interrupt = || {
        let killed = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
    };
    std::thread::sleep(std::time::Duration::from_millis(1200));
    interrupt();
    std::thread::sleep(std::time::Duration::from_millis(300));
    interrupt();
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    for said in [
        "controller `faulty` (plugin `probe`) in `start` at step 0 has run for",
        "past its budget of 0.200 s",
        "waiting for controller `faulty` (plugin `probe`) in `start`",
        "exiting while controller `faulty`",
    ] {
        assert!(stderr.contains(said), "`{said}` missing: {stderr}");
    }
}

/// With `isolation = "process"`, every way a plugin can end its process,
/// and an endless loop, disables only that instance: the report names it,
/// the message, the step and how its process ended; the other plugin runs
/// to the end, and the report and the record are written.
#[cfg(unix)]
#[test]
fn an_isolated_plugin_that_crashes_or_hangs_disables_only_itself() {
    let dir = scratch_dir("lifecycle-isolated");
    for (fault, phase, said) in [
        ("panic", "step", "panicked in `step`"),
        ("error", "step", "failed in `step`"),
        ("abort", "step", "killed by signal 6 (SIGABRT"),
        ("segfault", "step", "killed by signal 11 (SIGSEGV"),
        ("stack_overflow", "step", "has overflowed its stack"),
        ("exit", "step", "it exited with status 42"),
        ("hang", "step", "was killed 1.0 s into the message"),
        ("hang", "start", "past its budget and 1 s of grace"),
    ] {
        let params = format!("fail_in = \"{phase}\"\nfault = \"{fault}\"\nat_step = 10");
        let text = scene(&params)
            .replace(
                "plugin = \"probe\"",
                "plugin = \"probe\"\nisolation = \"process\"",
            )
            .replace("planning_budget = 1.0", "planning_budget = 0.5");
        let path = write_scene(&dir, &format!("{fault}-{phase}.toml"), &text);
        let record = dir.join(format!("{fault}-{phase}.rec"));
        let (run, report) = run_scene(&path, &["--record", record.to_str().unwrap()]);
        let context = format!(
            "{fault} in {phase}: stdout:\n{}\nstderr:\n{}",
            run.stdout, run.stderr
        );
        assert_eq!(run.code, 1, "{context}");
        assert_eq!(report["outcome"], "plugin_failed", "{context}");
        assert_eq!(report["steps"], 50, "{context}");
        assert_eq!(
            controller(&report, "driver")["report"]["steps"],
            50,
            "{context}"
        );
        let failure = &controller(&report, "faulty")["failure"];
        assert_eq!(failure["phase"], phase, "{context}");
        let message = failure["message"].as_str().unwrap();
        assert!(
            message.contains("plugin `probe` (instance `faulty`)") && message.contains(said),
            "{context}: {message}"
        );
        if phase == "step" {
            assert_eq!(failure["step"], 10, "{context}");
        }
        let lines = std::fs::read_to_string(&record).unwrap().lines().count();
        assert_eq!(lines, 52, "{context}: the header and 51 samples");
    }
}

/// The same scene and seed give the same report and record, bit for bit,
/// with its plugins in-process and isolated.
#[test]
fn isolated_and_in_process_runs_are_bit_for_bit_the_same() {
    let dir = scratch_dir("lifecycle-isolation-determinism");
    let text = scene("kinematics_frame = \"hand\"\ncalculations = true");
    let path = write_scene(&dir, "same.toml", &text);
    let mut outputs = Vec::new();
    for mode in [&[][..], &["--isolate"][..]] {
        let record = dir.join("same.rec");
        let mut args = vec!["--record", record.to_str().unwrap()];
        args.extend_from_slice(mode);
        let (run, report) = run_scene(&path, &args);
        assert_eq!(run.code, 0, "{mode:?}: {}", run.stderr);
        assert!(
            controller(&report, "faulty")["report"]["calculations"].is_object(),
            "the probe made its host calls: {report}"
        );
        outputs.push((report, std::fs::read(&record).unwrap()));
    }
    assert_eq!(outputs[0].0, outputs[1].0, "reports differ");
    assert!(outputs[0].1 == outputs[1].1, "records differ");
}
