//! The anytime whole-body humanoid planner on its reach scene, re-verified
//! independently from the recorded motion through `gantry query` (the
//! host's FK and collision, at the recorded floating base): the robot
//! walks, its soles do not slide while on the ground, it touches nothing,
//! and the ZMP of the cart-table model (from the recorded CoM, by finite
//! differences here) stays in the support polygon; and the same seed
//! gives the same run.

use gantry_tests::{
    gantry, query, record_run_exiting, repo_root, scratch_dir, while_every_core_is_busy,
};
use serde_json::{Map, Value, json};

/// Runs scene `humanoid-NAME.toml` for `duration` s with `seed`: the
/// record lines, the controller's report and the run's printout.
fn run(name: &str, duration: f64, seed: u64) -> (Vec<Value>, Value, String) {
    let (lines, controller, printed, _) = run_edited(name, duration, seed, &|t| t.to_owned());
    (lines, controller, printed)
}

/// [`run`] with the scene text changed by `edit`; also returns the scene
/// file run.
fn run_edited(
    name: &str,
    duration: f64,
    seed: u64,
    edit: &dyn Fn(&str) -> String,
) -> (Vec<Value>, Value, String, std::path::PathBuf) {
    run_edited_exiting(name, duration, seed, edit, 0)
}

/// [`run_edited`] for a run that exits with `code` (3: a check failed).
fn run_edited_exiting(
    name: &str,
    duration: f64,
    seed: u64,
    edit: &dyn Fn(&str) -> String,
    code: i32,
) -> (Vec<Value>, Value, String, std::path::PathBuf) {
    let dir = scratch_dir(&format!("humanoid-{name}-{duration}-{seed}"));
    let robots = repo_root().join("scenes").join("robots");
    let text =
        std::fs::read_to_string(repo_root().join(format!("scenes/humanoid-{name}.toml"))).unwrap();
    // The scenes count their budgets in work, so the test build (slower,
    // sharing the machine with other tests) runs what the release build
    // runs.
    let text = regex_free_duration(&edit(&text), duration)
        .replace("\"robots/", &format!("\"{}/", robots.display()));
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let run = record_run_exiting(&scene, seed, &dir, code);
    (
        run.lines,
        run.report["controllers"][0].clone(),
        run.printed,
        scene,
    )
}

/// The scene text with its `[simulation]` duration set to `duration`.
fn regex_free_duration(text: &str, duration: f64) -> String {
    text.lines()
        .map(|l| {
            if l.starts_with("duration = ") {
                format!("duration = {duration}")
            } else {
                l.to_owned()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// A recorded robot's joint values by name, for `gantry query`.
fn named_q(joints: &[String], robot: &Value) -> Map<String, Value> {
    joints
        .iter()
        .cloned()
        .zip(robot["q"].as_array().unwrap().iter().cloned())
        .collect()
}

/// Asks `gantry query` on `scene` one request per recorded sample (after
/// the header), made by `request` from the robot's named joints, its
/// recorded base and the sample: the answers, in sample order.
fn query_samples(
    scene: &std::path::Path,
    lines: &[Value],
    request: impl Fn(Map<String, Value>, &Value, &Value) -> Value,
) -> Vec<Value> {
    let joints: Vec<String> =
        serde_json::from_value(lines[0]["robots"][0]["joints"].clone()).unwrap();
    let requests: Vec<String> = lines[1..]
        .iter()
        .map(|sample| {
            let robot = &sample["robots"][0];
            request(named_q(&joints, robot), &robot["base"], sample).to_string()
        })
        .collect();
    query(&[scene.to_str().unwrap()], &requests)
}

/// The right hand's position at every recorded sample (the host's FK at
/// the recorded base), with the sample's time.
fn hand(name: &str, lines: &[Value]) -> Vec<(f64, [f64; 3])> {
    let scene = repo_root().join(format!("scenes/humanoid-{name}.toml"));
    query_samples(&scene, lines, |q, base, _| {
        json!({"op": "fk", "robot": "nao", "frame": "r_gripper", "q": q, "base": base})
    })
    .iter()
    .zip(&lines[1..])
    .map(|(a, s)| {
        (
            s["t"].as_f64().unwrap(),
            serde_json::from_value(a["position"].clone()).unwrap(),
        )
    })
    .collect()
}

/// The rail of the path and trajectory scenes: start and end.
const RAIL: ([f64; 3], [f64; 3]) = ([0.17157, -0.12962, 0.28729], [1.37157, -0.12962, 0.28729]);

/// The distance from `p` to the rail, and how far along it (0 to 1) `p` is.
fn on_rail(p: &[f64; 3]) -> (f64, f64) {
    let (a, b) = RAIL;
    let u = ((p[0] - a[0]) / (b[0] - a[0])).clamp(0.0, 1.0);
    let q = [a[0] + u * (b[0] - a[0]), a[1], a[2]];
    (
        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt(),
        u,
    )
}

/// Per recorded sample: both soles' positions, the CoM, and whether the
/// body touches anything — from the host's query at the recorded base.
fn observe(scene: &std::path::Path, lines: &[Value]) -> Vec<([[f64; 3]; 2], [f64; 3], bool)> {
    let joints: Vec<String> =
        serde_json::from_value(lines[0]["robots"][0]["joints"].clone()).unwrap();
    let mut requests = Vec::new();
    for sample in &lines[1..] {
        let robot = &sample["robots"][0];
        let q = named_q(&joints, robot);
        let base = robot["base"].clone();
        for frame in ["l_sole", "r_sole"] {
            requests.push(
                json!({"op": "fk", "robot": "nao", "frame": frame, "q": q, "base": base})
                    .to_string(),
            );
        }
        requests.push(json!({"op": "com", "robot": "nao", "q": q, "base": base}).to_string());
        requests.push(
            json!({"op": "collide", "robot": "nao", "q": q, "base": base, "t": sample["t"]})
                .to_string(),
        );
    }
    query(&[scene.to_str().unwrap()], &requests)
        .chunks(4)
        .map(|a| {
            let p = |v: &Value| serde_json::from_value::<[f64; 3]>(v.clone()).unwrap();
            (
                [p(&a[0]["position"]), p(&a[1]["position"])],
                p(&a[2]["com"]),
                a[3]["collision"].as_bool().unwrap(),
            )
        })
        .collect()
}

#[test]
fn the_humanoid_walks_without_sliding_touching_or_losing_balance() {
    // 20 s: the point is not reached yet (its task check fails, exit 3).
    let (lines, report, printed, _) = run_edited_exiting("reach", 20.0, 1, &|t| t.to_owned(), 3);
    let seen = observe(&repo_root().join("scenes/humanoid-reach.toml"), &lines);
    let dt = lines[0]["dt"].as_f64().unwrap();
    // It walks: the CoM goes forward, soles leave the ground.
    let (first, last) = (seen[0].1, seen[seen.len() - 1].1);
    assert!(
        last[0] - first[0] > 0.15,
        "the CoM went from {first:?} to {last:?}"
    );
    let lifted = seen
        .iter()
        .filter(|s| s.0.iter().any(|sole| sole[2] > 0.005))
        .count();
    assert!(
        lifted > 100,
        "soles were off the ground at only {lifted} samples"
    );
    // Soles on the ground do not slide.
    let on = |sole: &[f64; 3]| sole[2].abs() < 5e-4;
    for w in seen.windows(2) {
        for side in 0..2 {
            let (a, b) = (w[0].0[side], w[1].0[side]);
            if on(&a) && on(&b) {
                let slide = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
                assert!(slide < 5e-4, "sole {side} slid {slide} m in one step");
            }
        }
    }
    assert!(seen.iter().all(|s| !s.2), "the body touched something");
    // The cart-table ZMP p = c − z c̈ / g from the recorded CoM stays in
    // the support polygon: here a box around the soles on the ground
    // (their 16 × 8.8 cm rectangles, 1 cm allowed for the angular momentum
    // the cart-table model leaves out).
    let mut worst: f64 = f64::INFINITY;
    for w in seen.windows(3) {
        let (c0, c1, c2) = (w[0].1, w[1].1, w[2].1);
        let zmp: Vec<f64> = (0..2)
            .map(|i| c1[i] - c1[2] * (c2[i] - 2.0 * c1[i] + c0[i]) / (dt * dt) / 9.81)
            .collect();
        let soles: Vec<[f64; 3]> = w[1].0.iter().copied().filter(on).collect();
        assert!(!soles.is_empty(), "no sole on the ground");
        // Distance outside the union of the soles' bounding discs (half
        // the rectangle's diagonal) around their rectangles' centres —
        // conservative for the hull of both.
        let inside = soles
            .iter()
            .map(|s| {
                let centre = [s[0] + 0.02, s[1]];
                let d = ((zmp[0] - centre[0]).powi(2) + (zmp[1] - centre[1]).powi(2)).sqrt();
                0.0913 - d
            })
            .fold(f64::NEG_INFINITY, f64::max);
        let between = if soles.len() == 2 {
            // In double support the segment between the soles' centres.
            let (a, b) = (
                [soles[0][0] + 0.02, soles[0][1]],
                [soles[1][0] + 0.02, soles[1][1]],
            );
            let ab = [b[0] - a[0], b[1] - a[1]];
            let u = (((zmp[0] - a[0]) * ab[0] + (zmp[1] - a[1]) * ab[1])
                / (ab[0] * ab[0] + ab[1] * ab[1]))
                .clamp(0.0, 1.0);
            let d =
                ((zmp[0] - a[0] - u * ab[0]).powi(2) + (zmp[1] - a[1] - u * ab[1]).powi(2)).sqrt();
            0.044 - d
        } else {
            f64::NEG_INFINITY
        };
        worst = worst.min(inside.max(between));
    }
    assert!(
        worst > -0.01,
        "the cart-table ZMP left the support area by {} m",
        -worst
    );
    // The plugin's own account.
    assert_eq!(report["report"]["max_zmp_violation_m"], json!(0.0));
    // Its wall-clock figures are not in the deterministic report; the
    // summary prints them.
    assert!(report["report"].get("timing").is_none());
    let printed_value = |key: &str| -> Value {
        printed
            .lines()
            .find_map(|l| l.trim_start().strip_prefix(key))
            .map(|rest| serde_json::from_str(rest.trim()).unwrap())
            .unwrap_or_else(|| panic!("`{key}` not printed:\n{printed}"))
    };
    // Every local plan within ΔT_P as the work clock counts it (a test
    // build's wall-clock times are longer: the budget does not count
    // them).
    let budget = printed_value("budget_s").as_f64().unwrap();
    let used = printed_value("max_budget_used_s").as_f64().unwrap();
    assert!(
        used > 0.0 && used <= budget,
        "a local plan used {used} s of {budget}"
    );
    assert!(!printed_value("planning_s").as_array().unwrap().is_empty());
    assert!(report["report"]["local_plans"].as_u64().unwrap() >= 2);
    // The host's own balance check (inverse dynamics of the recorded
    // motion) agrees.
    assert!(
        printed.contains("balance check nao:") && printed.contains(": passed"),
        "{printed}"
    );
}

#[test]
fn the_hand_follows_the_rail_to_its_end_while_the_robot_walks() {
    let (lines, report, printed) = run("path", 30.0, 1);
    assert_eq!(report["report"]["reached"], json!(true), "{report}");
    let track = hand("path", &lines);
    let mut furthest: f64 = 0.0;
    for (t, p) in &track {
        let (off, along) = on_rail(p);
        assert!(off < 0.01, "at t = {t} the hand is {off} m off the rail");
        furthest = furthest.max(along);
    }
    assert!(furthest > 0.99, "the hand got {furthest} of the way");
    // The base went along too: the rail is longer than the arm.
    let base = |l: &Value| l["robots"][0]["base"][0].as_f64().unwrap();
    assert!(base(&lines[lines.len() - 1]) - base(&lines[1]) > 0.8);
    assert!(
        printed.contains("task check nao/r_gripper") && !printed.contains("FAILED"),
        "{printed}"
    );
}

#[test]
fn the_hand_keeps_to_the_clock_on_the_rail() {
    let (lines, report, printed) = run("trajectory", 64.0, 1);
    assert_eq!(report["report"]["reached"], json!(true), "{report}");
    // y*(t): the rail's start at t = 2 s, its end at t = 62 s.
    let (a, b) = RAIL;
    for (t, p) in hand("trajectory", &lines) {
        let u = ((t - 2.0) / 60.0).clamp(0.0, 1.0);
        let want = [a[0] + u * (b[0] - a[0]), a[1], a[2]];
        let off =
            ((p[0] - want[0]).powi(2) + (p[1] - want[1]).powi(2) + (p[2] - want[2]).powi(2)).sqrt();
        assert!(off < 0.011, "at t = {t} the hand is {off} m from y*(t)");
    }
    assert!(!printed.contains("FAILED"), "{printed}");
}

#[test]
fn the_same_seed_gives_the_same_run_bit_for_bit() {
    let unfinished = |t: &str| t.to_owned();
    let (a, _, _, _) = run_edited_exiting("reach", 6.0, 4, &unfinished, 3);
    let (b, _, _, _) = run_edited_exiting("reach", 6.0, 4, &unfinished, 3);
    assert!(a == b, "two runs of seed 4 differ");
}

#[test]
fn a_box_that_appears_on_the_route_drops_the_plan_made_before_and_the_robot_replans() {
    // The replanning scene with, instead of its slider, a box that appears
    // at t = 9 s 1.35 m ahead: where the local plan made before it (seed 1)
    // leads, but not yet where the robot is.
    let popup = |text: &str| {
        let start = text.find("[[obstacle]]").unwrap();
        let end = text.find("# The host checks").unwrap();
        format!(
            "{}[[obstacle]]\nname = \"popup\"\nshape = {{ type = \"box\", size = [0.3, 0.6, 0.5] }}\n\
             [obstacle.trajectory]\nwaypoints = [\n  {{ t = 0.0, position = [1.35, 3.0, 0.25] }},\n  \
             {{ t = 9.0, position = [1.35, 3.0, 0.25] }},\n  {{ t = 9.01, position = [1.35, 0.0, 0.25] }},\n]\n\n{}",
            &text[..start],
            &text[end..]
        )
    };
    let (lines, report, printed, scene) = run_edited("replan", 90.0, 1, &popup);
    let r = &report["report"];
    assert!(r["invalidated_plans"].as_u64().unwrap() >= 1, "{r}");
    assert!(r["stops"].as_u64().unwrap() >= 1, "{r}");
    assert_eq!(r["reached"], json!(true), "{r}");
    // Nothing touched, the box where it was at each instant.
    assert!(
        observe(&scene, &lines).iter().all(|s| !s.2),
        "the body touched something"
    );
    assert!(!printed.contains("FAILED"), "{printed}");
}

/// The budget ΔT_P counts work (the scene's `budget = "work"`), not
/// wall-clock time: with every core loaded by busy threads the run is the
/// same, bit for bit, as on an idle machine — with the scene's ΔT_P, and
/// with one so small that it cuts the local plans short.
#[test]
fn a_work_budget_gives_the_same_run_on_a_busy_machine() {
    for budget in [None, Some(0.04)] {
        let edit = |text: &str| match budget {
            Some(b) => text.replace(
                "[controller.parameters]\n",
                &format!("[controller.parameters]\nbudget = {b}\n"),
            ),
            None => text.to_owned(),
        };
        let text = std::fs::read_to_string(repo_root().join("scenes/humanoid-path.toml")).unwrap();
        let robots = repo_root().join("scenes").join("robots");
        let text = edit(&text).replace("\"robots/", &format!("\"{}/", robots.display()));
        let dir = scratch_dir(&format!("humanoid-work-budget-{budget:?}"));
        let scene = dir.join("scene.toml");
        std::fs::write(&scene, text).unwrap();
        // The first 8 s (the task is not done by then: the run's outcome
        // is a failed check, the same both times).
        let run = |name: &str| {
            let record = dir.join(format!("{name}.rec"));
            let report = dir.join(format!("{name}.json"));
            let run = gantry(&[
                "-q",
                "run",
                scene.to_str().unwrap(),
                "--duration",
                "8",
                "--record",
                record.to_str().unwrap(),
                "--report",
                report.to_str().unwrap(),
            ]);
            let read = |f: &std::path::Path| std::fs::read_to_string(f).unwrap();
            (run.code, read(&record), read(&report))
        };
        let idle = run("idle");
        let busy = while_every_core_is_busy(|| run("busy"));
        assert!(idle == busy, "budget {budget:?}: the loaded run differs");
        let report: Value = serde_json::from_str(&idle.2).unwrap();
        let report = &report["controllers"][0];
        let cuts = report["report"]["budget_cuts"].as_u64().unwrap();
        match budget {
            Some(_) => assert!(cuts > 0, "the small budget cut nothing: {report}"),
            None => assert!(report["report"]["steps"].as_u64().unwrap() > 0, "{report}"),
        }
    }
}

#[test]
fn under_physics_the_stabiliser_walks_the_robot_without_a_fall() {
    // scenes/humanoid-path-dynamic.toml's first 5 s (its first steps,
    // the rail's end out of reach: no task check): the base is never set,
    // only the joints driven, and the host's balance check (the ZMP of the
    // executed motion inside the sole corners on the ground, no corner
    // sliding over 1 mm in a step) and collision check pass. Outside them:
    // the base within 0.05 rad of level and 2 cm of its standing height,
    // and the contacts carry the robot at every step (the record's centre
    // of pressure under the soles). And the soles rest within 5 mm of
    // their planned places (the plugin's own measure; over seeds 1-20 of
    // the whole scene at most 3.6 mm).
    let without_task = |text: &str| {
        let start = text
            .find("[[task_check]]")
            .expect("the scene has a task check");
        let end = start + text[start..].find("\n\n").expect("a blank line after it");
        format!("{}{}", &text[..start], &text[end + 2..])
    };
    let (lines, controller, printed, _) = run_edited("path-dynamic", 5.0, 1, &without_task);
    assert_eq!(controller["status"], "approximate_solution", "{printed}");
    assert!(printed.contains(" 0 in collision"), "{printed}");
    let physics = &controller["report"]["physics"];
    assert!(physics["stances"].as_u64().unwrap() > 0, "{physics}");
    let off = physics["sole_off_plan_max_m"].as_f64().unwrap();
    assert!(off < 0.005, "a sole rested {off} m off its plan");
    for line in &lines[1..] {
        let robot = &line["robots"][0];
        let base: Vec<f64> = serde_json::from_value(robot["base"].clone()).unwrap();
        let tilt = 2.0 * base[6].abs().min(1.0).acos();
        assert!(tilt < 0.05, "t = {}: tilted {tilt} rad", line["t"]);
        assert!(
            (base[2] - 0.30317).abs() < 0.02,
            "t = {}: base at {} m",
            line["t"],
            base[2]
        );
        if line["t"].as_f64().unwrap() > 0.0 {
            let cop = robot["cop"].as_array().expect("on the ground");
            let x = cop[0].as_f64().unwrap();
            assert!(
                (-0.07..0.2).contains(&x),
                "t = {}: centre of pressure {cop:?}",
                line["t"]
            );
        }
    }
}

/// The robot's closest approach to the obstacles over a recorded run, from
/// the host's query (the true geometry, every obstacle known to it).
fn min_distance(scene: &std::path::Path, lines: &[Value]) -> f64 {
    query_samples(scene, lines, |q, base, sample| {
        json!({"op": "distance", "robot": "nao", "q": q, "base": base, "t": sample["t"]})
    })
    .iter()
    .map(|a| a["distance"].as_f64().unwrap_or(f64::INFINITY))
    .fold(f64::INFINITY, f64::min)
}

#[test]
fn seeing_only_through_its_camera_the_robot_replans_round_a_box_that_slides_into_its_way() {
    // The moved scene, seed 4, its first 40 s: the box slides in at
    // 2-4 s through space the camera has seen free and the running plan
    // goes through; the plan is cut short where the robot can stop, and
    // the robot walks on round it. The planner's queries never see the
    // obstacles (`known = false`): only the map does. (Seed 1 did this
    // until the camera's own-body filter had the robot's limbs where they
    // are: its walk no longer meets the box's path.)
    let (lines, report, printed, scene) =
        run_edited_exiting("unknown-moved", 40.0, 4, &|t| t.to_owned(), 3);
    let r = &report["report"];
    assert!(r["invalidated_plans"].as_u64().unwrap() >= 1, "{r}");
    assert_eq!(
        r["sensing"]["images"],
        json!(401),
        "an image every 0.1 s: {r}"
    );
    assert!(
        r["sensing"]["cut_plans"].as_u64().unwrap() + r["stops"].as_u64().unwrap() >= 1,
        "{r}"
    );
    assert_eq!(r["sensing"]["blocked_too_late"], json!(0), "{r}");
    // Nothing touched, by the true geometry at every recorded instant.
    let clearance = min_distance(&scene, &lines);
    assert!(
        clearance > 0.005,
        "came within {clearance} m of an obstacle"
    );
    let seen = observe(&scene, &lines);
    let (first, last) = (seen[0].1, seen[seen.len() - 1].1);
    // It walked on, round the box (sideways as well as forward).
    let walked = ((last[0] - first[0]).powi(2) + (last[1] - first[1]).powi(2)).sqrt();
    assert!(walked > 0.2, "it walked on: {first:?} to {last:?}");
    // Balance and no collision by the host's own checks (the task is not
    // done in 40 s: only its check may fail).
    assert!(printed.contains(" 0 in collision"), "{printed}");
    assert_balance_passed(&printed);
}

/// Asserts that the run's printout has the balance check of `nao` passed.
fn assert_balance_passed(printed: &str) {
    let balance = printed
        .lines()
        .find(|l| l.trim_start().starts_with("balance check nao"))
        .unwrap_or_else(|| panic!("no balance check: {printed}"));
    assert!(balance.ends_with("passed"), "{balance}");
}

#[test]
fn a_running_plan_whose_stop_a_newly_seen_box_blocks_is_cut_short_where_the_robot_can_stop() {
    // The moved scene, seed 20: the box comes to rest 2-4 cm from where
    // the first local plan ends (4.35 s), so the stop validated with that
    // plan no longer clears the map, and no next plan is ready. The plan
    // is cut short at an earlier primitive end, where the robot stops.
    // (It used to run to its end and hold still there at once, its CoM
    // moving: the ZMP left the soles by 0.4 m.)
    let (_, report, printed, _) =
        run_edited_exiting("unknown-moved", 8.0, 20, &|t| t.to_owned(), 3);
    let r = &report["report"];
    assert_eq!(r["frozen"], json!(0), "{r}");
    assert!(r["sensing"]["cut_plans"].as_u64().unwrap() >= 1, "{r}");
    assert_eq!(r["sensing"]["blocked_too_late"], json!(0), "{r}");
    assert!(printed.contains(" 0 in collision"), "{printed}");
    assert_balance_passed(&printed);
}

#[test]
fn a_robot_that_a_box_came_to_rest_beside_steps_away_from_it() {
    // The moved scene, seed 12: the box comes to rest 2-3 cm from the
    // robot's hand, inside the lazy margin (6 cm) of every stance around
    // where it stands. The tree keeps stances within the margin that are
    // no nearer than the one they step from, so the robot steps back and
    // on. (It used to stand there re-planning stops: 7 steps and 71 stops
    // in 40 s.)
    let (lines, report, printed, _) =
        run_edited_exiting("unknown-moved", 25.0, 12, &|t| t.to_owned(), 3);
    let r = &report["report"];
    assert!(r["steps"].as_u64().unwrap() >= 15, "{r}");
    assert!(r["stops"].as_u64().unwrap() <= 2, "{r}");
    assert!(printed.contains(" 0 in collision"), "{printed}");
    assert_balance_passed(&printed);
    // It stepped back from the box (5 cm or more from its nearest).
    let x: Vec<f64> = lines
        .iter()
        .filter_map(|l| l["robots"][0]["base"][0].as_f64())
        .collect();
    let nearest = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let last = x[x.len() - 1];
    assert!(last < nearest - 0.05, "from x = {nearest} to {last}");
}

#[test]
fn seeing_only_through_its_camera_the_robot_walks_round_the_box_to_the_point_in_the_room() {
    // The room, seed 1: everything unseen at the start. The robot's head
    // and hands pass next to space its camera never saw (above the head,
    // beside the hands): a plan may come right up to unknown space but not
    // enter it, and keeps its margins from what was seen occupied. (With
    // the margins kept from unknown space too, the robot stalled 0.4 m
    // from the start.)
    let (lines, report, printed, scene) =
        run_edited_exiting("unknown-room", 70.0, 1, &|t| t.to_owned(), 0);
    let r = &report["report"];
    assert_eq!(r["reached"], json!(true), "{r}");
    assert!(r["sensing"]["images"].as_u64().unwrap() >= 600, "{r}");
    assert!(printed.contains(" 0 in collision"), "{printed}");
    assert!(printed.contains("outcome: success"), "{printed}");
    // By the true geometry (the host's query, every obstacle known to it):
    // nothing touched.
    let clearance = min_distance(&scene, &lines);
    assert!(
        clearance > 0.005,
        "came within {clearance} m of an obstacle"
    );
    // Round the box (x from 1.1 to 1.5 m): the base went past it.
    let last = &lines[lines.len() - 1]["robots"][0]["base"];
    assert!(last[0].as_f64().unwrap() > 2.3, "{last}");
}

#[test]
fn without_its_camera_the_robot_walks_into_the_room_it_has_not_seen() {
    // The naive baseline the unknown room defeats: the same planner with
    // no camera plans as if the room were empty (its obstacles are
    // `known = false`) and walks into the box in the middle.
    let blind = |text: &str| text.replace("camera = \"head_camera\"\n", "");
    let (lines, report, printed, scene) = run_edited_exiting("unknown-room", 60.0, 1, &blind, 3);
    assert!(report["report"]["sensing"].is_null(), "{report}");
    assert!(printed.contains("FAILED"), "{printed}");
    assert!(printed.contains("touches `box`"), "{printed}");
    assert_eq!(min_distance(&scene, &lines), 0.0);
}
