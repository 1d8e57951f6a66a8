//! The TCMP-MO plugin on scene (a), the welder and the two bars that come
//! in across its circle, and scene (d), three arms planned in priority
//! order. Every plan is
//! re-verified independently of the planner, through `gantry query` on the
//! recorded run (the host's own FK and collision, with every other robot
//! where the record has it) at every step and halfway between steps; the
//! same seed gives the same run, bit for bit; `gantry bench` prints the
//! ablations side by side.

use gantry_tests::{bench_row, gantry, query, record_run, repo_root, scratch_dir};
use serde_json::{Map, Value, json};

/// Runs `scene` with `seed`, recording; returns the record lines, the
/// report and the record's text.
fn run(scene: &str, seed: u64, dir: &std::path::Path) -> (Vec<Value>, Value, String) {
    let run = record_run(&repo_root().join("scenes").join(scene), seed, dir);
    (run.lines, run.report, run.record)
}

/// Scene (a) changed by `edit`, written to a scratch folder `name` with
/// its robot paths made absolute; returns the new scene file.
fn weld_variant(name: &str, edit: impl FnOnce(&str) -> String) -> std::path::PathBuf {
    scene_variant("tcmp-mo-weld.toml", name, edit)
}

/// Scene file `scene` (of `scenes/`) changed by `edit`, written to a
/// scratch folder `name` with its robot paths made absolute; returns the
/// new scene file.
fn scene_variant(scene: &str, name: &str, edit: impl FnOnce(&str) -> String) -> std::path::PathBuf {
    let text = std::fs::read_to_string(repo_root().join("scenes").join(scene)).unwrap();
    let robots = repo_root().join("scenes/robots");
    let text = edit(&text).replace("\"robots/", &format!("\"{}/", robots.display()));
    let scene = scratch_dir(name).join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    scene
}

/// Runs `scene` with a record; returns the record's lines and stdout.
fn run_recorded(scene: &std::path::Path) -> (Vec<Value>, String) {
    let record = scene.with_extension("rec");
    let run = gantry(&[
        "-q",
        "run",
        scene.to_str().unwrap(),
        "--record",
        record.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    let lines = std::fs::read_to_string(&record)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    (lines, run.stdout)
}

/// The host's FK answers (`position`, `rotation`) for the welder's tool at
/// every recorded sample.
fn tool_poses(scene: &std::path::Path, lines: &[Value]) -> Vec<Value> {
    let joints: Vec<String> =
        serde_json::from_value(lines[0]["robots"][0]["joints"].clone()).unwrap();
    let requests: Vec<String> = lines[1..]
        .iter()
        .map(|sample| {
            let q: Map<String, Value> = joints
                .iter()
                .cloned()
                .zip(sample["robots"][0]["q"].as_array().unwrap().iter().cloned())
                .collect();
            json!({"op": "fk", "robot": "welder", "frame": "tool", "q": q}).to_string()
        })
        .collect();
    query(&[scene.to_str().unwrap()], &requests)
}

/// A circle task: centre, unit normal, radius.
struct Circle {
    center: [f64; 3],
    normal: [f64; 3],
    radius: f64,
}

impl Circle {
    /// The distance of `p` from the circle.
    fn error(&self, p: &[f64]) -> f64 {
        let d: Vec<f64> = (0..3).map(|i| p[i] - self.center[i]).collect();
        let axial: f64 = (0..3).map(|i| d[i] * self.normal[i]).sum();
        let radial = (0..3)
            .map(|i| (d[i] - axial * self.normal[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        (axial.powi(2) + (radial - self.radius).powi(2)).sqrt()
    }
}

/// What the independent check found for one robot.
struct Verified {
    clearance: f64,
    /// Where its `link` was at each instant checked.
    positions: Vec<[f64; 3]>,
}

impl Verified {
    /// The largest distance of the link from `circle`.
    fn off(&self, circle: &Circle) -> f64 {
        self.positions
            .iter()
            .map(|p| circle.error(p))
            .fold(0.0, f64::max)
    }

    /// The highest the link went, m.
    fn highest(&self) -> f64 {
        self.positions
            .iter()
            .map(|p| p[2])
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// Checks robot `robot` of the recorded run of `scene` at every sample and
/// halfway between samples (joint positions of every robot interpolated):
/// its distance to the obstacles and the other robots (where the record
/// has them), that it touches nothing, and where its `link` is.
fn verify(scene: &str, lines: &[Value], robot: usize, link: &str) -> Verified {
    let robots = lines[0]["robots"].as_array().unwrap();
    let names: Vec<String> = robots
        .iter()
        .map(|r| r["name"].as_str().unwrap().to_owned())
        .collect();
    let joints: Vec<Vec<String>> = robots
        .iter()
        .map(|r| serde_json::from_value(r["joints"].clone()).unwrap())
        .collect();
    let q_of = |sample: &Value, r: usize| -> Vec<f64> {
        serde_json::from_value(sample["robots"][r]["q"].clone()).unwrap()
    };
    let named = |r: usize, q: &[f64]| -> Map<String, Value> {
        joints[r]
            .iter()
            .cloned()
            .zip(q.iter().map(|v| json!(v)))
            .collect()
    };
    let mut requests = Vec::new();
    let samples = &lines[1..];
    for (k, sample) in samples.iter().enumerate() {
        let t1 = sample["t"].as_f64().unwrap();
        let mut instants = vec![(t1, 1.0)];
        if k > 0 {
            let t0 = samples[k - 1]["t"].as_f64().unwrap();
            instants.push(((t0 + t1) / 2.0, 0.5));
        }
        for (t, u) in instants {
            let at = |r: usize| -> Vec<f64> {
                let now = q_of(sample, r);
                if u == 1.0 {
                    return now;
                }
                let before = q_of(&samples[k - 1], r);
                before
                    .iter()
                    .zip(&now)
                    .map(|(a, b)| a + (b - a) * u)
                    .collect()
            };
            let others: Map<String, Value> = (0..names.len())
                .filter(|&r| r != robot)
                .map(|r| (names[r].clone(), Value::Object(named(r, &at(r)))))
                .collect();
            let q = named(robot, &at(robot));
            requests.push(
                json!({"op": "distance", "robot": names[robot], "q": q, "t": t, "others": others})
                    .to_string(),
            );
            requests.push(
                json!({"op": "collide", "robot": names[robot], "q": q, "t": t, "others": others})
                    .to_string(),
            );
            requests.push(
                json!({"op": "fk", "robot": names[robot], "frame": link, "q": q}).to_string(),
            );
        }
    }
    let scene = repo_root().join("scenes").join(scene);
    let answers = query(&[scene.to_str().unwrap()], &requests);
    let mut verified = Verified {
        clearance: f64::INFINITY,
        positions: Vec::new(),
    };
    for answer in answers.chunks(3) {
        verified.clearance = verified
            .clearance
            .min(answer[0]["distance"].as_f64().unwrap());
        assert_eq!(
            answer[1]["collision"], false,
            "{}: {}",
            names[robot], answer[1]
        );
        verified
            .positions
            .push(serde_json::from_value(answer[2]["position"].clone()).unwrap());
    }
    verified
}

#[test]
fn welding_plans_follow_the_circle_and_never_touch_the_moving_bars() {
    let dir = scratch_dir("tcmp-mo-weld");
    let circle = Circle {
        center: [0.6, 0.0, 0.6],
        normal: [1.0, 0.0, 0.0],
        radius: 0.1,
    };
    for seed in 1..=3 {
        let (lines, report, _) = run("tcmp-mo-weld.toml", seed, &dir);
        let controller = &report["controllers"][0];
        assert_eq!(
            controller["status"], "exact_solution",
            "seed {seed}: {controller}"
        );
        let v = verify("tcmp-mo-weld.toml", &lines, 0, "tool");
        assert!(
            v.positions.len() > 3000,
            "seed {seed}: {} instants",
            v.positions.len()
        );
        assert!(
            v.clearance > 0.0,
            "seed {seed}: touches (clearance {})",
            v.clearance
        );
        assert!(
            v.off(&circle) < 1e-3,
            "seed {seed}: the tool leaves the circle by {} m",
            v.off(&circle)
        );
        // It went all the way round: past the top of the circle (z = 0.7).
        assert!(
            v.highest() > 0.699,
            "seed {seed}: never reached the top ({})",
            v.highest()
        );
        let reported = &controller["report"];
        assert!(
            reported["max_task_error_m"].as_f64().unwrap() < 1e-3,
            "{reported}"
        );
        // The planner keeps its 5 mm margin at its own instants.
        let own = reported["planned_min_clearance_m"].as_f64().unwrap();
        assert!(own >= 0.005 - 1e-9, "reports {own}");
    }
}

#[test]
fn a_seam_path_is_followed_in_position_and_orientation() {
    // Scene (a)'s welder on a straight 22 cm seam, a scene path from the
    // tool's start pose, whose orientation turns by 0.5 rad about world z
    // along it: R_d(s) = Rz(0.5 s) R₀.
    let pitch: f64 = 1.4369573554602506;
    let scene = weld_variant("tcmp-mo-seam", |text| {
        let (scene, _) = text.split_once("[[task_check]]").unwrap();
        scene.replace(
            "samples = 40",
            "samples = 40\npath = \"seam\"\norientation = true",
        ) + &format!(
            "[[path]]\nname = \"seam\"\ninterpolation = \"linear\"\npoints = [\n\
             {{ position = [0.6, 0.0, 0.5], rpy = [0.0, {pitch}, 0.0] }},\n\
             {{ position = [0.6, 0.2, 0.6], rpy = [0.0, {pitch}, 0.5] }},\n]\n"
        )
    });
    let (lines, stdout) = run_recorded(&scene);
    assert!(stdout.contains("weld: plan of"), "{stdout}");
    let v = verify(scene.to_str().unwrap(), &lines, 0, "tool");
    assert!(v.clearance > 0.0, "clearance {}", v.clearance);
    let answers = tool_poses(&scene, &lines);
    let (start, end) = ([0.6, 0.0, 0.5], [0.6, 0.2, 0.6]);
    let axis: Vec<f64> = (0..3).map(|i| end[i] - start[i]).collect();
    let length2: f64 = axis.iter().map(|a| a * a).sum();
    let (mut off_seam, mut off_turn, mut furthest): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for answer in &answers {
        let p: Vec<f64> = serde_json::from_value(answer["position"].clone()).unwrap();
        let s =
            ((0..3).map(|i| (p[i] - start[i]) * axis[i]).sum::<f64>() / length2).clamp(0.0, 1.0);
        furthest = furthest.max(s);
        off_seam = off_seam.max(
            (0..3)
                .map(|i| (p[i] - start[i] - s * axis[i]).powi(2))
                .sum::<f64>()
                .sqrt(),
        );
        // R_d(s) = Rz(0.5 s) Ry(pitch), against the tool's R by the trace
        // of R_dᵀ R.
        let (c, sn) = ((0.5 * s).cos(), (0.5 * s).sin());
        let (cp, sp) = (pitch.cos(), pitch.sin());
        let wanted = [[c * cp, -sn, c * sp], [sn * cp, c, sn * sp], [-sp, 0.0, cp]];
        let r: Vec<Vec<f64>> = serde_json::from_value(answer["rotation"].clone()).unwrap();
        let trace: f64 = (0..3)
            .map(|i| (0..3).map(|k| wanted[k][i] * r[k][i]).sum::<f64>())
            .sum();
        off_turn = off_turn.max(((trace - 1.0) / 2.0).clamp(-1.0, 1.0).acos());
    }
    assert!(off_seam < 1e-3, "the tool leaves the seam by {off_seam} m");
    assert!(off_turn < 2e-3, "the tool is {off_turn} rad from R_d(s)");
    assert!(furthest > 0.999, "the tool reached only s = {furthest}");
}

/// Scene (b): scene (a) with a 10 kg welding head, planned in the dynamic
/// case and executed under the host's dynamics (the plan's torques as the
/// motors' feed-forward): the executed tool stays within 0.5 mm of the
/// circle, the motors within their limits, and the plan ends at rest; a
/// kinematic plan of the same scene needs more torque than the joints
/// have when executed exactly, and lags past 0.5 mm under the motors.
#[test]
fn dynamic_plans_executed_under_physics_keep_the_torque_limits_a_kinematic_plan_breaks() {
    let dir = scratch_dir("tcmp-mo-dynamic");
    let circle = Circle {
        center: [0.6, 0.0, 0.6],
        normal: [1.0, 0.0, 0.0],
        radius: 0.1,
    };
    let (lines, report, _) = run("tcmp-mo-weld-dynamic.toml", 2, &dir);
    let controller = &report["controllers"][0];
    assert_eq!(controller["status"], "exact_solution", "{controller}");
    let torques = &report["verification"]["torques"][0];
    assert_eq!(torques["source"], "motors", "{torques}");
    assert_eq!(torques["passed"], true, "{torques}");
    // The head makes the torques count: over half of a limit somewhere.
    let motor_ratio = torques["max_ratio"].as_f64().unwrap();
    assert!(motor_ratio > 0.5 && motor_ratio < 1.0, "{torques}");
    let v = verify("tcmp-mo-weld-dynamic.toml", &lines, 0, "tool");
    assert!(v.clearance > 0.0, "clearance {}", v.clearance);
    assert!(
        v.off(&circle) < 5e-4,
        "off the circle by {} m",
        v.off(&circle)
    );
    // At rest at the end (the plan ends at rest; the motors hold it).
    let last: Vec<f64> =
        serde_json::from_value(lines.last().unwrap()["robots"][0]["v"].clone()).unwrap();
    assert!(
        last.iter().all(|v| v.abs() < 1e-3),
        "still moving at the end: {last:?}"
    );
    assert!(
        v.highest() > 0.699,
        "never reached the top ({})",
        v.highest()
    );
    let ratio = controller["report"]["max_torque_ratio"].as_f64().unwrap();
    assert!(
        ratio > 0.0 && ratio <= 1.0,
        "reports a torque ratio of {ratio}"
    );
    // Our own torques of the executed motion: the host's RNEA through
    // `gantry query` at the recorded q and q̇, with q̈ by central
    // differences, against the LWR4's effort limits (its URDF).
    let effort = [176.0, 176.0, 100.0, 100.0, 100.0, 30.0, 30.0];
    let joints: Vec<String> =
        serde_json::from_value(lines[0]["robots"][0]["joints"].clone()).unwrap();
    let dt = 0.01;
    let series = |k: usize, what: &str| -> Vec<f64> {
        serde_json::from_value(lines[k]["robots"][0][what].clone()).unwrap()
    };
    let named = |values: &[f64]| -> Value {
        Value::Object(
            joints
                .iter()
                .cloned()
                .zip(values.iter().map(|x| json!(x)))
                .collect(),
        )
    };
    let requests: Vec<String> = (2..lines.len() - 1)
        .map(|k| {
            let (before, after) = (series(k - 1, "v"), series(k + 1, "v"));
            let a: Vec<f64> = before.iter().zip(&after).map(|(b, c)| (c - b) / (2.0 * dt)).collect();
            json!({"op": "rnea", "robot": "welder", "q": named(&series(k, "q")), "v": named(&series(k, "v")), "a": named(&a)})
                .to_string()
        })
        .collect();
    let answers = query(
        &[repo_root()
            .join("scenes/tcmp-mo-weld-dynamic.toml")
            .to_str()
            .unwrap()],
        &requests,
    );
    let mut worst: f64 = 0.0;
    for answer in &answers {
        for (name, limit) in joints.iter().zip(effort) {
            worst = worst.max(answer["tau"][name].as_f64().unwrap().abs() / limit);
        }
    }
    assert!(
        worst > 0.5 && worst < 1.0,
        "the executed motion needs {worst} of a torque limit"
    );

    // The kinematic plan of the same scene, executed exactly (physics
    // off): the inverse dynamics of its motion breaks a torque limit.
    let kinematic = scene_variant("tcmp-mo-weld-dynamic.toml", "tcmp-mo-kinematic", |text| {
        text.replace("dynamic = true", "dynamic = false")
            .replace("physics = true", "physics = false")
    });
    let exact = gantry(&["-q", "run", kinematic.to_str().unwrap(), "--seed", "2"]);
    assert_eq!(exact.code, 3, "{}", exact.stdout);
    assert!(
        exact.stdout.contains("over its effort limit")
            && exact
                .stdout
                .contains("torque check welder (inverse dynamics"),
        "{}",
        exact.stdout
    );
    // Under physics the motors cannot follow it within the tolerance.
    let lagging = scene_variant(
        "tcmp-mo-weld-dynamic.toml",
        "tcmp-mo-kinematic-physics",
        |text| text.replace("dynamic = true", "dynamic = false"),
    );
    let under_physics = gantry(&["-q", "run", lagging.to_str().unwrap(), "--seed", "2"]);
    assert_eq!(under_physics.code, 3, "{}", under_physics.stdout);
    assert!(
        under_physics.stdout.contains("task check welder/tool")
            && under_physics.stdout.contains("FAILED"),
        "{}",
        under_physics.stdout
    );
}

#[test]
fn an_orientation_task_keeps_the_tools_initial_orientation() {
    // Scene (a) with `orientation = true`.
    let scene = weld_variant("tcmp-mo-orientation", |text| {
        text.replace("samples = 40", "samples = 40\norientation = true")
    });
    let (lines, stdout) = run_recorded(&scene);
    assert!(stdout.contains("max_orientation_error_rad"), "{stdout}");
    let answers = tool_poses(&scene, &lines);
    let rotation =
        |a: &Value| -> Vec<Vec<f64>> { serde_json::from_value(a["rotation"].clone()).unwrap() };
    let first = rotation(&answers[0]);
    let circle = Circle {
        center: [0.6, 0.0, 0.6],
        normal: [1.0, 0.0, 0.0],
        radius: 0.1,
    };
    let (mut worst_turn, mut worst_offset): (f64, f64) = (0.0, 0.0);
    for answer in &answers {
        let r = rotation(answer);
        // The angle of R₀ᵀR from its trace.
        let trace: f64 = (0..3)
            .map(|i| (0..3).map(|k| first[k][i] * r[k][i]).sum::<f64>())
            .sum();
        worst_turn = worst_turn.max(((trace - 1.0) / 2.0).clamp(-1.0, 1.0).acos());
        let p: Vec<f64> = serde_json::from_value(answer["position"].clone()).unwrap();
        worst_offset = worst_offset.max(circle.error(&p));
    }
    assert!(worst_turn < 2e-3, "the tool turns by {worst_turn} rad");
    assert!(
        worst_offset < 1e-3,
        "the tool leaves the circle by {worst_offset} m"
    );
}

#[test]
fn arms_planned_in_priority_order_avoid_each_others_plans_and_the_order_matters() {
    let dir = scratch_dir("tcmp-mo-cell");
    let (lines, report, _) = run("tcmp-mo-cell.toml", 4, &dir);
    // Scene robots: west (a circle), east (the long seam), south (a circle).
    let west = Circle {
        center: [0.55, 0.15, 0.35],
        normal: [0.0, 0.0, 1.0],
        radius: 0.15,
    };
    let south = Circle {
        center: [0.6, -0.6, 0.5],
        normal: [0.0, 1.0, 0.0],
        radius: 0.1,
    };
    for controller in report["controllers"].as_array().unwrap() {
        assert_eq!(controller["status"], "exact_solution", "{controller}");
    }
    for (r, circle) in [(0, Some(&west)), (1, None), (2, Some(&south))] {
        let v = verify("tcmp-mo-cell.toml", &lines, r, "tool");
        assert!(v.clearance > 0.0, "arm {r}: clearance {}", v.clearance);
        let off = match circle {
            Some(circle) => v.off(circle),
            // The seam: x = 0.6, z = 0.35, y from 0.45 to −0.5.
            None => v
                .positions
                .iter()
                .map(|p| {
                    let y = p[1].clamp(-0.5, 0.45);
                    ((p[0] - 0.6).powi(2) + (p[1] - y).powi(2) + (p[2] - 0.35).powi(2)).sqrt()
                })
                .fold(0.0, f64::max),
        };
        assert!(off < 1e-3, "arm {r}: off its task by {off}");
    }

    // With the same (smaller) budget: planned in the reverse order, west
    // goes round at once and east, planned last, cannot get past it in
    // time; without sharing their plans, west and east meet — the host's
    // check of the executed run catches it.
    let scene = scene_variant("tcmp-mo-cell.toml", "tcmp-mo-cell-orders", |text| {
        text.replace("planning_budget = 10.0", "planning_budget = 3.0")
    });
    let bench = gantry(&[
        "-q",
        "bench",
        "--planners",
        scene.to_str().unwrap(),
        "--seeds",
        "1",
        "--variant",
        "reversed:weld_east.priority=3;weld_south.priority=1",
        "--variant",
        "no sharing:weld_west.share=false;weld_east.share=false;weld_south.share=false",
    ]);
    assert_eq!(bench.code, 0, "{}", bench.stderr);
    let row = |label: &str, controller: &str| {
        bench
            .stdout
            .lines()
            .find(|l| l.contains(label) && l.contains(controller))
            .unwrap_or_else(|| panic!("no {label} {controller} row in {}", bench.stdout))
            .to_owned()
    };
    for arm in ["weld_west", "weld_east", "weld_south"] {
        assert_eq!(
            row("as in the scene", arm).matches("1/1").count(),
            2,
            "solved and verified: {}",
            bench.stdout
        );
    }
    let reversed = row("reversed", "weld_east");
    assert!(
        reversed.contains("0/1") && reversed.contains("no plan"),
        "{}",
        bench.stdout
    );
    assert_eq!(row("reversed", "weld_west").matches("1/1").count(), 2);
    let unshared = row("no sharing", "weld_west");
    assert!(
        unshared.contains(" 0/1 ") && unshared.contains("touches `east/"),
        "{}",
        bench.stdout
    );
}

#[test]
fn a_formation_keeps_its_centroid_on_the_lane_through_the_gate() {
    // Scene (c): three discs planned as one system; the task is their
    // centroid on the line y = 0, z = 0.15 from x = −2.13 to 2.
    let dir = scratch_dir("tcmp-mo-formation");
    let (lines, report, _) = run("tcmp-mo-formation.toml", 4, &dir);
    let controller = &report["controllers"][0];
    assert_eq!(controller["status"], "exact_solution", "{controller}");
    let members: Vec<Verified> = (0..3)
        .map(|r| verify("tcmp-mo-formation.toml", &lines, r, "center"))
        .collect();
    for (r, m) in members.iter().enumerate() {
        assert!(m.clearance > 0.0, "base {r}: clearance {}", m.clearance);
    }
    let (mut off_lane, mut narrowest): (f64, f64) = (0.0, f64::INFINITY);
    for k in 0..members[0].positions.len() {
        let c: Vec<f64> = (0..3)
            .map(|i| members.iter().map(|m| m.positions[k][i]).sum::<f64>() / 3.0)
            .collect();
        off_lane = off_lane.max((c[1].powi(2) + (c[2] - 0.15).powi(2)).sqrt());
        // Through the gate (x = 0) the bases must be within its 0.7 m.
        let spread = |i: usize| {
            let values = members.iter().map(|m| m.positions[k][i]);
            values.clone().fold(f64::NEG_INFINITY, f64::max) - values.fold(f64::INFINITY, f64::min)
        };
        if c[0].abs() < 0.01 {
            narrowest = narrowest.min(spread(1));
        }
    }
    assert!(
        off_lane < 1e-3,
        "the centroid leaves the lane by {off_lane} m"
    );
    assert!(
        narrowest < 0.4,
        "the formation spans {narrowest} m in y at the gate"
    );
    let end = &members[0].positions[members[0].positions.len() - 1];
    let end_x = (0..3)
        .map(|r| members[r].positions[members[r].positions.len() - 1][0])
        .sum::<f64>()
        / 3.0;
    assert!(
        (end_x - 2.0).abs() < 1e-3,
        "the centroid ends at x = {end_x} ({end:?})"
    );
}

#[test]
fn the_hosts_task_check_fails_a_welder_that_never_moves() {
    // Scene (a) without its planner: the host's check of the executed run
    // sees the tool stay at the circle's bottom, 0 % of the way round.
    let scene = weld_variant("tcmp-mo-task-check", |text| {
        let (before, rest) = text.split_once("[[controller]]").unwrap();
        let (_, after) = rest.split_once("[[task_check]]").unwrap();
        format!("{before}[[task_check]]{after}")
    });
    let run = gantry(&["-q", "run", scene.to_str().unwrap(), "--duration", "2"]);
    // A failed task check fails the run.
    assert_eq!(run.code, 3, "{}", run.stderr);
    assert!(
        run.stdout.contains("task check welder/tool:")
            && run.stdout.contains("0.0 % done: FAILED")
            && run.stdout.contains("outcome: verification_failed"),
        "{}",
        run.stdout
    );
}

/// Scene (a) needs waiting or backing along the circle: holding the start
/// pose, and following the circle from t = 0 at any one path speed the
/// planner may use (0.02–0.3 /s), all run into the clamp or the probe,
/// as the host's check of the executed motion finds; the planner's own
/// plan passes it.
#[test]
fn no_constant_path_speed_and_no_holding_still_gets_past_the_clamp_and_the_probe() {
    let scene = repo_root().join("scenes/tcmp-mo-weld.toml");
    let speeds = [0.02, 0.03, 0.05, 0.08, 0.1, 0.12, 0.15, 0.2, 0.25, 0.3];
    let mut args = vec![
        "-q".to_owned(),
        "bench".to_owned(),
        "--planners".to_owned(),
        scene.to_str().unwrap().to_owned(),
        "--seeds".to_owned(),
        "1".to_owned(),
        "--variant".to_owned(),
        "hold still:weld.baseline=\"hold_still\"".to_owned(),
    ];
    for v in speeds {
        args.push("--variant".to_owned());
        args.push(format!(
            "speed {v}:weld.baseline=\"constant_speed\";weld.baseline_speed={v}"
        ));
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let run = gantry(&args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let row = |label: &str| bench_row(&run.stdout, label);
    // The planner: solved and verified.
    assert_eq!(
        row("as in the scene").matches("1/1").count(),
        2,
        "{}",
        run.stdout
    );
    let mut labels = vec!["hold still".to_owned()];
    labels.extend(speeds.iter().map(|v| format!("speed {v}")));
    for label in &labels {
        let baseline = row(label);
        // Its plan is executed, and the host finds the collision.
        assert!(baseline.contains(" 0/1 "), "not failed: {baseline}");
        assert!(
            baseline.contains("`welder/link7` touches `clamp`")
                || baseline.contains("`welder/link7` touches `probe`"),
            "{baseline}"
        );
    }
    // The slowest run into the clamp, the fastest into the probe.
    assert!(row("hold still").contains("touches `clamp`"));
    assert!(row("speed 0.3").contains("touches `probe`"));
}

#[test]
fn the_same_seed_gives_the_same_run_bit_for_bit() {
    let dir = scratch_dir("tcmp-mo-repeat");
    let (_, _, first) = run("tcmp-mo-weld.toml", 7, &dir);
    let again = scratch_dir("tcmp-mo-repeat-again");
    let (_, _, second) = run("tcmp-mo-weld.toml", 7, &again);
    assert!(first == second, "two runs with seed 7 differ");
}

#[test]
fn gantry_bench_prints_the_ablations_side_by_side_and_the_baseline_collides() {
    // Following the circle by pseudoinverse integration at constant speed,
    // ignoring the bars, runs into the probe: the case for planning at all.
    // The host's check of the executed plan finds the contact.
    let scene = repo_root().join("scenes/tcmp-mo-weld.toml");
    let run = gantry(&[
        "-q",
        "bench",
        "--planners",
        scene.to_str().unwrap(),
        "--seeds",
        "2",
        "--variant",
        "manipulability:weld.cost=\"manipulability\"",
        "--variant",
        "naive baseline:weld.baseline=\"constant_speed\"",
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let row = |label: &str| bench_row(&run.stdout, label);
    for label in ["as in the scene", "manipulability"] {
        assert_eq!(row(label).matches("2/2").count(), 2, "{}", run.stdout);
    }
    let baseline = row("naive baseline");
    assert!(
        baseline.contains("2/2") && baseline.contains("0/2"),
        "solved, not verified: {baseline}"
    );
    assert!(baseline.contains("touches `probe`"), "{baseline}");
    let bad = gantry(&[
        "-q",
        "bench",
        "--planners",
        scene.to_str().unwrap(),
        "--variant",
        "nobody.x=1",
    ]);
    assert_eq!(bad.code, 2);
    assert!(
        bad.stderr.contains("the scene has no controller `nobody`"),
        "{}",
        bad.stderr
    );
}

/// The report is deterministic: the planner's wall-clock planning time is
/// kept apart, under `timing` (with `--timing` only), so two runs of the
/// same seed write the same report, byte for byte.
#[test]
fn the_same_seed_writes_the_same_report_and_wall_clock_figures_go_to_timing() {
    let dir = scratch_dir("tcmp-mo-report-repeat");
    let scene = repo_root().join("scenes/tcmp-mo-weld.toml");
    let reports: Vec<String> = (0..2)
        .map(|k| {
            let report = dir.join(format!("run{k}.json"));
            let run = gantry(&[
                "-q",
                "run",
                scene.to_str().unwrap(),
                "--report",
                report.to_str().unwrap(),
            ]);
            assert_eq!(run.code, 0, "{}", run.stderr);
            std::fs::read_to_string(&report).unwrap()
        })
        .collect();
    assert_eq!(
        reports[0], reports[1],
        "two runs of one seed wrote different reports"
    );
    assert!(!reports[0].contains("planning_s"));
    let timed = dir.join("timed.json");
    let run = gantry(&[
        "-q",
        "run",
        scene.to_str().unwrap(),
        "--report",
        timed.to_str().unwrap(),
        "--timing",
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let timed: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&timed).unwrap()).unwrap();
    let planning = &timed["timing"]["controllers"][0]["plugin"]["planning_s"];
    assert!(planning.as_f64().is_some_and(|s| s > 0.0), "{timed}");
}
