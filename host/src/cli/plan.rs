//! `gantry plan SCENE --robot R --goal …`: a built-in sampling planner on
//! one robot of a scene, against its obstacles (at `--at` seconds) and
//! itself; prints the status, time, collision checks and the path, which is
//! re-validated at half the planning resolution before it is reported.

use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use serde_json::json;

use super::PackageDirs;
use crate::collision::{CollisionWorld, MeshCache};
use crate::planning::{Checker, PlanResult, PlanStatus, Planner, PlannerSettings};
use crate::scene::SceneRobot;
use crate::scene::load_scene_with;

/// Arguments of `gantry plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The scene.
    scene: PathBuf,
    /// The robot to plan for (may be left out when the scene has one).
    #[arg(long)]
    robot: Option<String>,
    /// The planner: rrt-connect, rrt (5 % goal bias), prm (single-query roadmap) or
    /// rrt-star (anytime: spends all of --time).
    #[arg(long, default_value = "rrt-connect", value_parser = parse_planner)]
    planner: Planner,
    /// Goal joint positions, comma-separated in joint order.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        required = true,
        value_parser = parse_number
    )]
    goal: Vec<f64>,
    /// Start joint positions (default: the robot's initial ones).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_parser = parse_number
    )]
    start: Option<Vec<f64>>,
    /// Time limit, s.
    #[arg(long, default_value_t = 5.0)]
    time: f64,
    /// Iteration limit (samples drawn): the planner stops at whichever of
    /// --time and --iterations comes first; with a generous --time the
    /// path is the same on any machine.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    iterations: Option<u64>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Longest extension, rad.
    #[arg(long, default_value_t = 0.5)]
    range: f64,
    /// Edge-check resolution, rad.
    #[arg(long, default_value_t = 0.02)]
    resolution: f64,
    /// Simulation time at which moving obstacles are taken, s.
    #[arg(long, default_value_t = 0.0)]
    at: f64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    packages: PackageDirs,
}

/// Plans and prints; exit 0 with a solution, 1 without.
pub fn plan(args: &PlanArgs) -> anyhow::Result<i32> {
    let scene = load_scene_with(&args.scene, &args.packages.search_path())?;
    let names: Vec<&str> = scene.robots.iter().map(|r| r.name.as_str()).collect();
    let index = match (&args.robot, names.len()) {
        (Some(name), _) => names.iter().position(|r| r == name).ok_or_else(|| {
            anyhow::anyhow!(
                "{}: no robot `{name}` (it has {})",
                scene.file.display(),
                names.join(", ")
            )
        })?,
        (None, 1) => 0,
        (None, _) => anyhow::bail!(
            "{} has {} robots ({}): say which with --robot",
            scene.file.display(),
            names.len(),
            names.join(", ")
        ),
    };
    let robot = &scene.robots[index];
    let n = robot.model.dof();
    let start = args.start.clone().unwrap_or_else(|| robot.initial.clone());
    for (what, q) in [("--start", &start), ("--goal", &args.goal)] {
        anyhow::ensure!(
            q.len() == n,
            "{what} has {} values; robot `{}` has {n} joints",
            q.len(),
            robot.name
        );
    }
    anyhow::ensure!(
        args.range > 0.0
            && args.resolution > 0.0
            && args.range.is_finite()
            && args.resolution.is_finite(),
        "--range and --resolution must be positive and finite"
    );
    let time_limit = Duration::try_from_secs_f64(args.time)
        .ok()
        .filter(|t| !t.is_zero())
        .ok_or_else(|| {
            anyhow::anyhow!(
                "--time must be a positive, finite number of seconds, not {}",
                args.time
            )
        })?;
    // The other robots are obstacles too, on their scene trajectories or
    // at their initial configurations (as `plan_motion` and `query` see
    // them).
    let world = CollisionWorld::from_scene(&scene, &mut MeshCache::default())
        .map_err(anyhow::Error::msg)?;
    let (collision, obstacles) = (&world.robots[index], &world.obstacles);
    let mut checker = Checker::new(&robot.model, robot.base, collision, obstacles, args.at);
    let settings = PlannerSettings {
        range: args.range,
        resolution: args.resolution,
        time_limit,
        max_iterations: args.iterations,
        seed: args.seed,
        ..PlannerSettings::default()
    };
    let result = args
        .planner
        .solve(&mut checker, &start, &args.goal, &settings);
    let checks = checker.checks;
    // Independent re-validation of the returned path, twice as fine, with
    // no deadline (the planner's has passed when it used all its time).
    checker.deadline = None;
    let validated = !result.path.is_empty()
        && result
            .path
            .windows(2)
            .all(|w| checker.edge_valid(&w[0], &w[1], args.resolution / 2.0));
    let solved = result.status == PlanStatus::ExactSolution && validated;
    let refused = match result.status {
        PlanStatus::InvalidStart => Some(("start", &start)),
        PlanStatus::InvalidGoal => Some(("goal", &args.goal)),
        _ => None,
    };
    if let Some((what, q)) = refused {
        eprintln!("the {what} is refused: {}", why_refused(&mut checker, q)?);
    }
    print_result(args, robot, &result, checks, validated);
    Ok(if solved { 0 } else { 1 })
}

/// Prints the result (as JSON with `--json`) and the path.
fn print_result(
    args: &PlanArgs,
    robot: &SceneRobot,
    result: &PlanResult,
    checks: u64,
    validated: bool,
) {
    if args.json {
        println!(
            "{}",
            json!({
                "status": result.status.as_str(),
                "seconds": result.seconds,
                "collision_checks": checks,
                "tree_size": result.tree_size,
                "iterations": result.iterations,
                "stopped_by": result.stopped_by.as_str(),
                "validated": validated,
                "resolution": args.resolution,
                "joints": robot.model.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>(),
                // A path its re-validation refused is not reported.
                "path": if validated { result.path.clone() } else { Vec::new() },
            })
        );
    } else {
        println!(
            "{}: {} in {:.4} s ({} iterations, stopped by {}), {checks} collision checks, {} tree vertices, {} waypoints{}",
            robot.name,
            result.status.as_str(),
            result.seconds,
            result.iterations,
            result.stopped_by.as_str().replace('_', " "),
            result.tree_size,
            result.path.len(),
            if validated {
                format!(", re-validated at {} rad", args.resolution / 2.0)
            } else {
                String::new()
            }
        );
        if result.status == PlanStatus::ExactSolution && !validated {
            println!(
                "  but its re-validation at {} rad found it in collision: no path is reported",
                args.resolution / 2.0
            );
            return;
        }
        for q in &result.path {
            println!(
                "  {}",
                q.iter()
                    .map(|v| format!("{v:.4}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
}

/// Why the planner refused `q`: a joint outside its limits, or the
/// colliding pairs.
fn why_refused(checker: &mut Checker<'_>, q: &[f64]) -> anyhow::Result<String> {
    let model = checker.model;
    let outside = model
        .joints
        .iter()
        .zip(q)
        .find(|(j, v)| !(j.limits.lower <= **v && **v <= j.limits.upper));
    Ok(match outside {
        Some((j, v)) => format!(
            "joint `{}` = {v} is outside its limits [{}, {}]",
            j.name, j.limits.lower, j.limits.upper
        ),
        None => {
            checker
                .workspace
                .forward(model, &checker.base, q)
                .map_err(anyhow::Error::msg)?;
            let pairs = checker.collision.collisions(
                &checker.workspace,
                checker.obstacles,
                checker.time,
                false,
            );
            let pairs: Vec<String> = pairs
                .iter()
                .map(|c| format!("{}–{}", c.link, c.other))
                .collect();
            format!("it is in collision: {}", pairs.join(", "))
        }
    })
}

/// A number of a comma-separated list, spaces around it allowed.
fn parse_number(text: &str) -> Result<f64, String> {
    text.trim()
        .parse()
        .map_err(|e| format!("`{}` is not a number: {e}", text.trim()))
}

/// A planner by its CLI name.
fn parse_planner(name: &str) -> Result<Planner, String> {
    Planner::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Planner::ALL.iter().map(|p| p.name()).collect();
        format!("unknown planner `{name}`; planners: {}", names.join(", "))
    })
}
