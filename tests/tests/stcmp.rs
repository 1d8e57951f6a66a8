//! The opportunistic STCMP plugin on its scenes: plans re-verified
//! independently through `gantry query` (the host's FK and collision) on
//! the recorded runs, the hard-task share of each scene, the comparison
//! with the hard and soft planners alone, and the same run for the same
//! seed.

use gantry_tests::{bench_row, gantry, query, record_run, repo_root, scratch_dir};
use serde_json::{Map, Value, json};

/// Runs `scene` with `seed`, recording; returns the record lines, the
/// controller's report and the record's text.
fn run(scene: &str, seed: u64) -> (Vec<Value>, Value, String) {
    let dir = scratch_dir(&format!("stcmp-{scene}-{seed}"));
    let run = record_run(&repo_root().join("scenes").join(scene), seed, &dir);
    (run.lines, run.report["controllers"][0].clone(), run.record)
}

/// The link's position and its distance to the obstacles at every
/// recorded sample, from the host's own FK and collision.
fn positions_and_clearances(scene: &str, lines: &[Value], link: &str) -> Vec<([f64; 3], f64)> {
    let robot = lines[0]["robots"][0]["name"].as_str().unwrap().to_owned();
    let joints: Vec<String> =
        serde_json::from_value(lines[0]["robots"][0]["joints"].clone()).unwrap();
    let mut requests = Vec::new();
    for sample in &lines[1..] {
        let q: Map<String, Value> = joints
            .iter()
            .cloned()
            .zip(sample["robots"][0]["q"].as_array().unwrap().iter().cloned())
            .collect();
        requests.push(json!({"op": "fk", "robot": robot, "frame": link, "q": q}).to_string());
        requests.push(json!({"op": "distance", "robot": robot, "q": q}).to_string());
    }
    let scene = repo_root().join("scenes").join(scene);
    query(&[scene.to_str().unwrap()], &requests)
        .chunks(2)
        .map(|pair| {
            (
                serde_json::from_value(pair[0]["position"].clone()).unwrap(),
                // No obstacle at all: nothing to touch.
                pair[1]["distance"].as_f64().unwrap_or(f64::INFINITY),
            )
        })
        .collect()
}

#[test]
fn the_tool_passes_the_block_inside_the_tolerance_and_keeps_mostly_to_the_seam() {
    // Scene (a): the seam runs along y at x = 0.6, z = 0.5, from y = −0.3
    // to 0.3; the tolerance is 3 cm per axis.
    let (lines, controller, _) = run("stcmp-slot.toml", 1);
    assert_eq!(controller["status"], "exact_solution", "{controller}");
    let checked = positions_and_clearances("stcmp-slot.toml", &lines, "tool");
    let (mut worst, mut on_seam) = (0.0_f64, 0);
    for (p, clearance) in &checked {
        assert!(*clearance > 0.0, "touches the block at {p:?}");
        assert!(
            (-0.3 - 1e-6..=0.3 + 1e-6).contains(&p[1]),
            "past the seam's ends: {p:?}"
        );
        let off = (p[0] - 0.6).abs().max((p[2] - 0.5).abs());
        worst = worst.max(off);
        on_seam += usize::from(off < 1e-3);
    }
    assert!(worst <= 0.03 + 1e-6, "leaves the tolerance by {worst} m");
    assert!(
        worst > 0.005,
        "never left the seam ({worst} m): the block was not in the way"
    );
    let end = checked[checked.len() - 1].0;
    assert!((end[1] - 0.3).abs() <= 0.03, "ends at {end:?}");
    let report = &controller["report"];
    assert!(report["obstructions"].as_u64().unwrap() >= 1, "{report}");
    assert!(report["hard_fraction"].as_f64().unwrap() >= 0.8, "{report}");
    assert!(
        report["max_error_ratio"].as_f64().unwrap() <= 1.0,
        "{report}"
    );
    // Most recorded steps are on the exact seam.
    assert!(
        on_seam * 10 > checked.len() * 6,
        "{on_seam} of {} on the seam",
        checked.len()
    );
}

#[test]
fn a_tolerance_that_varies_along_the_seam_is_kept_where_it_is_tight() {
    // Scene (a) with Δy = 5 mm except around the block (3 cm for s in
    // [0.35, 0.65], ramping over 0.1 on each side).
    let robots = repo_root().join("scenes/robots");
    let text = std::fs::read_to_string(repo_root().join("scenes/stcmp-slot.toml"))
        .unwrap()
        .replace("\"robots/", &format!("\"{}/", robots.display()))
        .replace(
            "tolerance = [0.03, 0.03, 0.03]",
            "tolerance_profile = [0.0, 0.005, 0.005, 0.005, 0.25, 0.005, 0.005, 0.005, 0.35, 0.03, 0.03, 0.03, \
             0.65, 0.03, 0.03, 0.03, 0.75, 0.005, 0.005, 0.005]",
        );
    let dir = scratch_dir("stcmp-profile");
    let scene = dir.join("profile.toml");
    std::fs::write(&scene, text).unwrap();
    let record = dir.join("run.rec");
    let run = gantry(&[
        "-q",
        "run",
        scene.to_str().unwrap(),
        "--record",
        record.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    assert!(run.stdout.contains("trace: plan of"), "{}", run.stdout);
    let lines: Vec<Value> = std::fs::read_to_string(&record)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let tolerance = |s: f64| -> f64 {
        let ramp = |a: f64, b: f64| ((s - a) / (b - a)).clamp(0.0, 1.0);
        0.005 + 0.025 * (ramp(0.25, 0.35) - ramp(0.65, 0.75))
    };
    for (p, clearance) in positions_and_clearances(scene.to_str().unwrap(), &lines, "tool") {
        assert!(clearance > 0.0, "touches at {p:?}");
        // On the straight seam the point's own s is where its y is.
        let s = (p[1] + 0.3) / 0.6;
        let off = (p[0] - 0.6).abs().max((p[2] - 0.5).abs());
        assert!(
            off <= tolerance(s) + 1e-6,
            "{off} m off at s = {s} (Δy {})",
            tolerance(s)
        );
    }
}

#[test]
fn where_the_hard_task_is_feasible_the_planner_never_leaves_it() {
    // Scene (c): the same seam with nothing in the way.
    let (lines, controller, _) = run("stcmp-free.toml", 1);
    assert_eq!(controller["status"], "exact_solution", "{controller}");
    let report = &controller["report"];
    assert_eq!(report["obstructions"], 0, "{report}");
    assert!(
        report["hard_fraction"].as_f64().unwrap() > 1.0 - 1e-9,
        "{report}"
    );
    for (p, _) in positions_and_clearances("stcmp-free.toml", &lines, "tool") {
        let off = (p[0] - 0.6).abs().max((p[2] - 0.5).abs());
        assert!(off < 1e-3, "off the seam by {off} m at {p:?}");
    }
}

#[test]
fn the_planners_alone_fail_or_leave_the_task_where_the_opportunistic_one_does_not() {
    // Scene (b), the planar arm and the post, side by side.
    let scene = repo_root().join("scenes/stcmp-post.toml");
    let bench = gantry(&[
        "-q",
        "bench",
        "--planners",
        scene.to_str().unwrap(),
        "--seeds",
        "2",
        "--variant",
        "hard only:trace.mode=\"hard\";trace.max_iterations=2000",
        "--variant",
        "soft only:trace.mode=\"soft\"",
    ]);
    assert_eq!(bench.code, 0, "{}", bench.stderr);
    let row = |label: &str| bench_row(&bench.stdout, label);
    let hard_share = |line: &str| -> f64 {
        let (before, _) = line.rsplit_once(" %").unwrap();
        before.rsplit(' ').next().unwrap().parse().unwrap()
    };
    let both = row("as in the scene");
    assert_eq!(both.matches("2/2").count(), 2, "{}", bench.stdout);
    assert!(hard_share(&both) >= 70.0, "{both}");
    assert!(row("hard only").contains("0/2"), "{}", bench.stdout);
    let soft = row("soft only");
    assert_eq!(soft.matches("2/2").count(), 2, "{}", bench.stdout);
    assert!(hard_share(&soft) < 10.0, "{soft}");
}

#[test]
fn the_planar_tip_goes_round_the_post_inside_the_tolerance() {
    // Scene (b): the line x = 0.75 in the plane z = 0.1, Δy = 5 cm.
    let (lines, controller, _) = run("stcmp-post.toml", 2);
    assert_eq!(controller["status"], "exact_solution", "{controller}");
    let checked = positions_and_clearances("stcmp-post.toml", &lines, "tool_tip");
    let mut worst: f64 = 0.0;
    for (p, clearance) in &checked {
        assert!(*clearance > 0.0, "touches the post at {p:?}");
        assert!((p[2] - 0.1).abs() < 1e-9, "left its plane: {p:?}");
        worst = worst.max((p[0] - 0.75).abs());
    }
    assert!(
        worst <= 0.05 + 1e-6 && worst > 0.01,
        "{worst} m off the line at most"
    );
    let end = checked[checked.len() - 1].0;
    assert!((end[1] - 0.3).abs() <= 0.05, "ends at {end:?}");
}

#[test]
fn the_same_seed_gives_the_same_run_bit_for_bit() {
    let (_, _, first) = run("stcmp-post.toml", 5);
    let (_, _, second) = run("stcmp-post.toml", 5);
    assert!(first == second, "two runs with seed 5 differ");
}

/// Scene (d): two posts on the line and a tolerance that is 5 cm only round
/// them. The tip leaves the line twice and comes back in between; our own
/// re-check (the host's FK and distance through `gantry query`, on the
/// recorded run) finds it within 1 cm of the line where the tolerance is
/// 1 cm, between the posts included, touching nothing and keeping the
/// 5 mm margin between the planned states too; a constant 1 cm tolerance,
/// or the hard planner alone, finds no way past the first post.
#[test]
fn two_posts_make_two_departures_inside_a_tolerance_that_widens_only_round_them() {
    let (lines, controller, _) = run("stcmp-posts.toml", 3);
    assert_eq!(controller["status"], "exact_solution", "{controller}");
    assert_eq!(controller["report"]["departures"], 2, "{controller}");
    let checked = positions_and_clearances("stcmp-posts.toml", &lines, "tool_tip");
    // The profile: 1 cm up to s = 0.08, between 0.42 and 0.58, from 0.92
    // (y = −0.3 + 0.6 s); 5 cm from 0.13 to 0.37 and 0.63 to 0.87.
    let tight = |y: f64| {
        let s = (y + 0.3) / 0.6;
        s <= 0.08 || (0.42..=0.58).contains(&s) || s >= 0.92
    };
    // Off the line: at most, where it is tight; round each post.
    let (mut off_tight, mut nearest): (f64, f64) = (0.0, f64::INFINITY);
    let mut off_round = [0.0_f64; 2];
    for (p, clearance) in &checked {
        nearest = nearest.min(*clearance);
        let off = (p[0] - 0.75).abs();
        if tight(p[1]) {
            off_tight = off_tight.max(off);
        } else {
            let post = usize::from(p[1] > 0.0);
            off_round[post] = off_round[post].max(off);
        }
    }
    assert!(
        off_tight <= 0.01 + 1e-6,
        "{off_tight} m off where 1 cm is allowed"
    );
    // A departure round each post, each back within 1 cm between them.
    for off in off_round {
        assert!(
            off > 0.02 && off <= 0.05 + 1e-6,
            "{off_round:?} m off round the posts"
        );
    }
    // The 5 mm margin, executed (the host replays linearly between states).
    assert!(nearest >= 0.005 - 1e-6, "{nearest} m from a post");
    let scene = repo_root().join("scenes/stcmp-posts.toml");
    let bench = gantry(&[
        "-q",
        "bench",
        "--planners",
        scene.to_str().unwrap(),
        "--seeds",
        "1",
        "--variant",
        "constant 1 cm:trace.tolerance_profile=[];trace.max_iterations=1500",
        "--variant",
        "hard only:trace.mode=\"hard\";trace.max_iterations=1500",
    ]);
    assert_eq!(bench.code, 0, "{}", bench.stderr);
    for label in ["constant 1 cm", "hard only"] {
        let row = bench_row(&bench.stdout, label);
        assert!(row.contains("0/1") && row.contains("no plan"), "{row}");
    }
}
