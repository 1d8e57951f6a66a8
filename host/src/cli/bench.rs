//! `gantry bench`: the figures the plugin host is judged on.
//!
//! * host→plugin overhead per lifecycle message, measured on the `probe`
//!   fixture plugin (whose handlers do nothing), through the same dispatch
//!   path the simulation uses (host context, fault containment, timing);
//! * start-up time of `gantry run` on a 3-robot, 4-controller scene with
//!   zero duration, as whole processes (exec, plugin scan and load, scene and
//!   URDF parsing, instance creation, `scene_loaded`, `start`, report);
//! * with `--planners SCENE`, instead: the scene's offline planning over
//!   `--seeds` seeds, per controller the success rate, the median and 90th
//!   percentile planning time and the median tree size (a planner's
//!   `tree_size` report entry), OMPL-benchmark style; every plan is then
//!   executed and checked by the host apart from the planner (a plan that
//!   fails the checks is not counted as verified). `--variant` adds the
//!   same figures for changed parameters, side by side (ablations);
//! * with `--push-frontier SCENE`: the largest push the scene's robots
//!   recover from, for the scene and every `--variant`, by bisection over
//!   the force of its `[[push]]`es.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;

use super::PluginDirs;
use crate::collision::MeshCache;
use crate::plugins::budget::CallBudget;
use crate::plugins::instance::CallContext;
use crate::plugins::{PluginRegistry, plugin_dirs};
use crate::scene::{Scene, load_scene};
use crate::sim::{Session, SessionOptions};
use crate::verify::{CHECKS_BETWEEN_STEPS, Verifier};

/// Arguments of `gantry bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(flatten)]
    dirs: PluginDirs,
    /// The start-up scene (default: `scenes/bench/startup.toml` of the
    /// source tree this `gantry` was built from).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Messages sent per measurement.
    #[arg(long, default_value_t = 2_000_000)]
    calls: u64,
    /// Start-up runs (the median is reported).
    #[arg(long, default_value_t = 21)]
    runs: usize,
    /// Benchmark the planners of this scene instead (offline planning only).
    #[arg(long, value_name = "SCENE")]
    planners: Option<PathBuf>,
    /// Seeds 1..=N for `--planners`.
    #[arg(long, default_value_t = 20)]
    seeds: u64,
    /// With `--planners`: override a controller parameter,
    /// `CONTROLLER.KEY=VALUE` (VALUE in TOML: `false`, `3`, `[0.1, 0.5]`),
    /// or its `priority` (`CONTROLLER.priority=2`); `obstacles.known=true`
    /// makes every obstacle known to the controllers; repeatable. For
    /// ablations.
    #[arg(long = "set", value_name = "CONTROLLER.KEY=VALUE")]
    overrides: Vec<String>,
    /// With `--planners`: also benchmark the scene with these overrides
    /// (`;`-separated `CONTROLLER.KEY=VALUE`s), printed side by side with
    /// the scene as it is, under an optional `LABEL:` prefix; repeatable.
    /// For ablations.
    #[arg(long = "variant", value_name = "[LABEL:]CONTROLLER.KEY=VALUE[;…]")]
    variants: Vec<String>,
    /// Find the push-recovery frontier of this scene instead: for the
    /// scene as it is and every `--variant`, over `--seeds`, the largest
    /// force of its `[[push]]`es (their directions and times kept) after
    /// which the run still passes every check and its controllers reach
    /// their goals, by bisection to `--push-resolution`.
    #[arg(long, value_name = "SCENE")]
    push_frontier: Option<PathBuf>,
    /// With `--push-frontier`: the largest force tried, N.
    #[arg(long, default_value_t = 200.0)]
    push_max: f64,
    /// With `--push-frontier`: the frontier's resolution, N.
    #[arg(long, default_value_t = 5.0)]
    push_resolution: f64,
    /// With `--planners`: run every controller in a process of its own.
    #[arg(long)]
    isolate: bool,
    /// With `--planners`: run every seed a second time while busy threads
    /// load every core, and say whether the two runs were the same, bit for
    /// bit (every robot's joints at every step, and the report): what a
    /// scene's `budget = "work"` is for.
    #[arg(long)]
    under_load: bool,
}

/// Runs both benchmarks and prints their figures.
pub fn bench(args: &BenchArgs) -> anyhow::Result<()> {
    let scene_path = args.scene.clone().unwrap_or_else(|| {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/bench/startup.toml")
    });
    if args.calls == 0 || args.runs == 0 || args.seeds == 0 {
        bail!("--calls, --runs and --seeds must be positive");
    }
    if let Some(scene) = &args.planners {
        return planners(args, scene);
    }
    if let Some(scene) = &args.push_frontier {
        return push_frontier(args, scene);
    }
    message_overhead(args, &scene_path)?;
    isolation_overhead(args, &scene_path)?;
    startup(args, &scene_path)
}

/// The bench scene's first `probe` controller, in a session of its own
/// (in a child process with `isolate`), ready to step; `frame_pose_calls`
/// sets the probe's host calls per step.
fn probe_session(
    args: &BenchArgs,
    scene_path: &Path,
    isolate: bool,
    frame_pose_calls: u64,
) -> anyhow::Result<(Session, usize)> {
    let registry = PluginRegistry::scan(&plugin_dirs(&args.dirs.dirs));
    let mut scene = load_scene(scene_path)?;
    let Some(probe) = scene
        .controllers
        .iter_mut()
        .find(|c| c.plugin == "probe" && !c.robots.is_empty())
    else {
        bail!(
            "the bench scene {} needs a controller with a robot using the `probe` plugin",
            scene_path.display()
        );
    };
    let name = probe.name.clone();
    if frame_pose_calls > 0 {
        probe
            .parameters
            .insert("frame_pose_calls".into(), (frame_pose_calls as i64).into());
        probe
            .parameters
            .insert("kinematics_frame".into(), "hand".into());
    }
    let options = SessionOptions {
        isolate,
        ..SessionOptions::default()
    };
    let mut session = Session::new(scene, &registry, &options)?;
    session.prepare();
    let index = session
        .instances
        .iter()
        .position(|i| i.name == name)
        .expect("the probe controller has an instance");
    Ok((session, index))
}

/// The mean wall time of `calls` bare `step` messages to the probe, s.
fn mean_step(session: &mut Session, index: usize, calls: u64) -> anyhow::Result<f64> {
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let Session {
        world, instances, ..
    } = session;
    let instance = &mut instances[index];
    let mut ctx = CallContext {
        world,
        cancel: &cancel,
    };
    let far = Instant::now() + std::time::Duration::from_secs(3600);
    let started = Instant::now();
    for _ in 0..calls {
        instance.send_step(&mut ctx, CallBudget::until(far));
    }
    let mean = started.elapsed().as_secs_f64() / calls as f64;
    if let Some(failure) = &instance.failure {
        bail!(
            "the probe plugin failed during the benchmark: {}",
            failure.message
        );
    }
    Ok(mean)
}

fn message_overhead(args: &BenchArgs, scene_path: &Path) -> anyhow::Result<()> {
    let (mut session, index) = probe_session(args, scene_path, false, 0)?;
    let Session {
        world, instances, ..
    } = &mut session;
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let instance = &mut instances[index];
    let mut ctx = CallContext {
        world,
        cancel: &cancel,
    };
    println!(
        "host→plugin message overhead (probe plugin, {} calls each):",
        args.calls
    );
    let mut measure =
        |label: &str, send: &mut dyn FnMut(&mut crate::plugins::Instance, &mut CallContext<'_>)| {
            let started = Instant::now();
            for _ in 0..args.calls {
                send(instance, &mut ctx);
            }
            let ns = started.elapsed().as_secs_f64() * 1e9 / args.calls as f64;
            println!("  {label:<14} {ns:8.1} ns/call");
        };
    let far = Instant::now() + std::time::Duration::from_secs(3600);
    measure("step (bare)", &mut |i, c| {
        i.send_step(c, CallBudget::until(far));
    });
    // As in a run: each step's end time is the next one's start.
    let mut now = Instant::now();
    measure("step (timed)", &mut |i, c| {
        now = i.step(c, now);
    });
    measure("start", &mut |i, c| i.start(c));
    measure("scene_loaded", &mut |i, c| i.scene_loaded(c));
    measure("end", &mut |i, c| i.end(c));
    if let Some(failure) = &instance.failure {
        bail!(
            "the probe plugin failed during the benchmark: {}",
            failure.message
        );
    }
    Ok(())
}

/// The cost of process isolation: a `step` message's round trip to a
/// probe in a child process, and one `frame_pose` host call's, against the
/// same in-process.
fn isolation_overhead(args: &BenchArgs, scene_path: &Path) -> anyhow::Result<()> {
    const HOST_CALLS: u64 = 100;
    let calls = args.calls.min(200_000);
    println!(
        "process isolation (probe plugin; {calls} steps each, {HOST_CALLS} frame_pose calls per step for the host call):"
    );
    for isolate in [false, true] {
        let (mut bare, index) = probe_session(args, scene_path, isolate, 0)?;
        let step = mean_step(&mut bare, index, calls)?;
        let (mut busy, index) = probe_session(args, scene_path, isolate, HOST_CALLS)?;
        let with_calls = mean_step(&mut busy, index, calls / 10)?;
        let per_call = (with_calls - step) / HOST_CALLS as f64;
        println!(
            "  {:<12} step round trip {:8.2} µs   frame_pose round trip {:6.2} µs",
            if isolate { "isolated" } else { "in-process" },
            step * 1e6,
            per_call * 1e6
        );
        bare.finish(false);
        busy.finish(false);
    }
    Ok(())
}

fn startup(args: &BenchArgs, scene_path: &Path) -> anyhow::Result<()> {
    let exe = std::env::current_exe().context("cannot locate the gantry executable")?;
    let scene = load_scene(scene_path)?;
    let mut times = Vec::with_capacity(args.runs);
    for _ in 0..args.runs {
        let mut command = Command::new(&exe);
        command
            .args(["--quiet", "run"])
            .arg(scene_path)
            .args(["--duration", "0"]);
        for dir in &args.dirs.dirs {
            command.arg("--plugin-dir").arg(dir);
        }
        let started = Instant::now();
        let output = command.output().context("cannot start gantry run")?;
        times.push(started.elapsed().as_secs_f64() * 1e3);
        if !output.status.success() {
            bail!(
                "gantry run {} failed during the start-up benchmark:\n{}",
                scene_path.display(),
                String::from_utf8_lossy(&output.stderr)
            );
        }
    }
    times.sort_by(f64::total_cmp);
    println!(
        "start-up of `gantry run` ({} robots, {} controllers, duration 0), {} runs: median {:.1} ms, min {:.1} ms, max {:.1} ms",
        scene.robots.len(),
        scene.controllers.len(),
        args.runs,
        times[times.len() / 2],
        times[0],
        times[times.len() - 1]
    );
    Ok(())
}

/// The value at fraction `p` of sorted `values` (nearest rank).
fn percentile(values: &mut [f64], p: f64) -> f64 {
    values.sort_by(f64::total_cmp);
    let rank = ((p * values.len() as f64).ceil() as usize).clamp(1, values.len());
    values[rank - 1]
}

/// Parses `CONTROLLER.KEY=VALUE` (VALUE in TOML) and sets it in `scene`
/// (or `obstacles.known=BOOL`, for every obstacle).
pub(super) fn apply_override(scene: &mut Scene, set: &str) -> anyhow::Result<()> {
    let parsed = set.split_once('=').and_then(|(path, value)| {
        let (controller, key) = path.trim().split_once('.')?;
        let value: toml::Table = toml::from_str(&format!("v = {value}")).ok()?;
        Some((controller, key, value.get("v")?.clone()))
    });
    let Some((controller, key, value)) = parsed else {
        bail!("`{set}`: expected CONTROLLER.KEY=VALUE with a TOML value");
    };
    // `obstacles.known`: every obstacle known to the controllers, or
    // none (a sensor-based scene against the same scene known in advance).
    if (controller, key) == ("obstacles", "known") {
        let Some(known) = value.as_bool() else {
            bail!("`{set}`: `obstacles.known` is true or false");
        };
        scene.obstacles.iter_mut().for_each(|o| o.known = known);
        return Ok(());
    }
    let Some(c) = scene.controllers.iter_mut().find(|c| c.name == controller) else {
        bail!("`{set}`: the scene has no controller `{controller}`");
    };
    // `priority` is the controller's own (the order of planning and
    // stepping), every other key a plugin parameter.
    if key == "priority" {
        let Some(priority) = value.as_integer().and_then(|p| i32::try_from(p).ok()) else {
            bail!("`{set}`: a priority is an integer");
        };
        c.priority = Some(priority);
    } else {
        c.parameters.insert(key.to_owned(), value);
    }
    Ok(())
}

/// The scene with the `--set`s, labelled "as in the scene", then every
/// `--variant` of it, labelled.
fn variants(args: &BenchArgs, scene_path: &Path) -> anyhow::Result<Vec<(String, Scene)>> {
    let mut scene = load_scene(scene_path)?;
    for set in &args.overrides {
        apply_override(&mut scene, set).with_context(|| format!("--set {set}"))?;
    }
    let mut variants = vec![("as in the scene".to_owned(), scene.clone())];
    for variant in &args.variants {
        // An optional `LABEL:` names the variant in the table.
        let (label, sets) = match variant.split_once(':') {
            Some((label, sets)) if !label.contains('=') => (label.trim(), sets),
            _ => (variant.as_str(), variant.as_str()),
        };
        let mut changed = scene.clone();
        for set in sets.split(';').filter(|s| !s.trim().is_empty()) {
            apply_override(&mut changed, set).with_context(|| format!("--variant {variant}"))?;
        }
        variants.push((label.to_owned(), changed));
    }
    Ok(variants)
}

/// `gantry bench --planners SCENE`: each controller's offline planning
/// over seeds 1..=N, each plan then executed and checked by the host, for
/// the scene as it is and for every `--variant`, side by side.
fn planners(args: &BenchArgs, scene_path: &Path) -> anyhow::Result<()> {
    let registry = PluginRegistry::scan(&plugin_dirs(&args.dirs.dirs));
    let variants = variants(args, scene_path)?;
    let with = if args.overrides.is_empty() {
        String::new()
    } else {
        format!(" with {}", args.overrides.join(", "))
    };
    println!(
        "{}{with}: offline planning over seeds 1-{}; every plan is then executed, and the host checks each robot at every step and {CHECKS_BETWEEN_STEPS} instants between (collision with obstacles, other robots and itself; joint limits; the scene's task and balance checks)",
        scene_path.display(),
        args.seeds
    );
    println!(
        "  {:<30} {:<12} {:>7} {:>9} {:>9} {:>9} {:>6} {:>10} {:>10} {:>7}",
        "variant",
        "controller",
        "solved",
        "verified",
        "median s",
        "p90 s",
        "tree",
        "clearance",
        "task err",
        "on hard"
    );
    let runs = if args.under_load { 2 } else { 1 };
    let progress = indicatif::ProgressBar::new(args.seeds * variants.len() as u64 * runs);
    for (label, scene) in &variants {
        let (figures, same) = planner_figures(scene, &registry, args, &progress)?;
        progress.suspend(|| {
            for mut f in figures {
                let tree = if f.sizes.is_empty() {
                    "-".to_owned()
                } else {
                    format!("{:.0}", percentile(&mut f.sizes, 0.5))
                };
                let clearance = if f.clearance.is_finite() {
                    format!("{:.4} m", f.clearance)
                } else {
                    "-".to_owned()
                };
                let task = f.task_error.map_or("-".to_owned(), |e| format!("{e:.1e} m"));
                let hard = if f.hard.is_empty() {
                    "-".to_owned()
                } else {
                    format!("{:.0} %", 100.0 * percentile(&mut f.hard, 0.5))
                };
                let seeds = args.seeds;
                println!(
                    "  {label:<30} {:<12} {:>4}/{seeds:<2} {:>6}/{seeds:<2} {:>9.3} {:>9.3} {tree:>6} {clearance:>10} {task:>10} {hard:>7}{}",
                    f.name,
                    f.solved,
                    f.verified,
                    percentile(&mut f.times, 0.5),
                    percentile(&mut f.times, 0.9),
                    f.failure
                        .map(|why| format!("   first failure: {why}"))
                        .or_else(|| {
                            // A clearance under a millimetre: say where.
                            (f.clearance < 1e-3)
                                .then(|| f.nearest.map(|at| format!("   closest: {at}")))
                                .flatten()
                        })
                        .unwrap_or_default(),
                );
                if f.local_plans > 0 {
                    let complete = if f.complete.is_empty() {
                        "-".to_owned()
                    } else {
                        format!(
                            "median {:.1} s, p90 {:.1} s",
                            percentile(&mut f.complete, 0.5),
                            percentile(&mut f.complete, 0.9)
                        )
                    };
                    println!(
                        "  {:<30} {:<12} anytime: the times above are the {} local plans' (max {:.3} s); {}/{} within ΔT_P = {} s ({:.0} %); time to complete {complete}",
                        "",
                        "",
                        f.local_plans,
                        f.times.iter().copied().fold(0.0, f64::max),
                        f.within_budget,
                        f.local_plans,
                        f.budget,
                        100.0 * f.within_budget as f64 / f.local_plans as f64,
                    );
                }
                let median = |v: &mut Vec<f64>| {
                    if v.is_empty() { f64::NAN } else { percentile(v, 0.5) }
                };
                let g = &mut f.gait;
                if !g.footsteps.is_empty() {
                    let max = |v: &[f64]| 1e3 * v.iter().copied().fold(0.0, f64::max);
                    println!(
                        "  {:<30} {:<12} gait: per run, median {:.0} footsteps, {:.0} footstep plans ({:.0} kept at landings); a footstep plan median {:.1} ms, max {:.1} ms; IS-MPC QP median {:.3} ms, p99 {:.3} ms, max {:.3} ms ({} solves)",
                        "",
                        "",
                        median(&mut g.footsteps),
                        median(&mut g.plans),
                        median(&mut g.kept),
                        1e3 * median(&mut g.planning),
                        max(&g.planning),
                        1e3 * median(&mut g.qp),
                        1e3 * if g.qp.is_empty() { f64::NAN } else { percentile(&mut g.qp, 0.99) },
                        max(&g.qp),
                        g.qp.len(),
                    );
                    if !g.adaptation.is_empty() {
                        println!(
                            "  {:<30} {:<12} plan adaptation (FAPA): median {:.2} ms, max {:.2} ms ({} solves)",
                            "",
                            "",
                            1e3 * median(&mut g.adaptation),
                            max(&g.adaptation),
                            g.adaptation.len(),
                        );
                    }
                }
                if !f.mapping.is_empty() {
                    let plans = if f.plans_per_run.is_empty() {
                        String::new()
                    } else {
                        format!(
                            "per run, median {:.0} local plans, {:.0} dropped ({:.0} running plans cut short); ",
                            median(&mut f.plans_per_run),
                            median(&mut f.invalidated),
                            median(&mut f.cut),
                        )
                    };
                    println!(
                        "  {:<30} {:<12} sensing: {plans}mapping a depth image median {:.2} ms, p90 {:.2} ms, max {:.2} ms ({} images)",
                        "",
                        "",
                        1e3 * percentile(&mut f.mapping, 0.5),
                        1e3 * percentile(&mut f.mapping, 0.9),
                        1e3 * f.mapping.iter().copied().fold(0.0, f64::max),
                        f.mapping.len(),
                    );
                }
                if !f.gait.segmentation.is_empty() {
                    let s = &mut f.gait.segmentation;
                    println!(
                        "  {:<30} {:<12} segmenting the map into patches after an image median {:.2} ms, max {:.2} ms",
                        "",
                        "",
                        1e3 * percentile(s, 0.5),
                        1e3 * s.iter().copied().fold(0.0, f64::max),
                    );
                }
            }
        });
        if let Some((same, differing)) = same {
            progress.suspend(|| {
                println!(
                    "  {label}: {same}/{} seeds ran the same, bit for bit, idle and with every core loaded{}",
                    args.seeds,
                    differing
                        .map(|seed| format!(" (first that differed: seed {seed})"))
                        .unwrap_or_default()
                )
            });
        }
    }
    progress.finish_and_clear();
    Ok(())
}

/// Each controller's figures for `scene` over the seeds; with
/// `--under-load`, also how many seeds ran the same idle and loaded, and
/// the first that did not.
fn planner_figures(
    scene: &Scene,
    registry: &PluginRegistry,
    args: &BenchArgs,
    progress: &indicatif::ProgressBar,
) -> anyhow::Result<(Vec<PlannerFigures>, Option<UnderLoad>)> {
    let mut figures: Vec<PlannerFigures> = scene
        .controllers
        .iter()
        .map(|c| PlannerFigures {
            name: c.name.clone(),
            clearance: f64::INFINITY,
            ..PlannerFigures::default()
        })
        .collect();
    let meshes = MeshCache::default();
    let mut same = args.under_load.then_some((0, None));
    for seed in 1..=args.seeds {
        let options = SessionOptions {
            seed: Some(seed),
            duration: None,
            meshes: meshes.clone(),
            isolate: args.isolate,
        };
        let mut verifier = Verifier::new(scene, CHECKS_BETWEEN_STEPS, &mut meshes.clone())
            .map_err(anyhow::Error::msg)?;
        let mut digest = RunDigest::default();
        let (report, timing) = run_session(scene, registry, &options, |world| {
            verifier.observe_world(world);
            if args.under_load {
                digest.observe(world);
            }
        })?;
        if let Some((count, first_differing)) = &mut same {
            digest.add_report(&report)?;
            progress.inc(1);
            let loaded = while_every_core_is_busy(|| {
                let mut loaded = RunDigest::default();
                let (report, _) =
                    run_session(scene, registry, &options, |world| loaded.observe(world))?;
                loaded.add_report(&report)?;
                anyhow::Ok(loaded.finish())
            })?;
            if loaded == digest.finish() {
                *count += 1;
            } else {
                first_differing.get_or_insert(seed);
            }
        }
        // The report lists controllers in priority order, the scene in
        // file order: matched by name.
        for (figure, spec) in figures.iter_mut().zip(&scene.controllers) {
            let mut by_name = report.controllers.iter().zip(&timing.controllers);
            let Some((c, t)) = by_name.find(|(c, _)| c.name == spec.name) else {
                bail!("controller `{}` is missing from the run report", spec.name);
            };
            let entry = |key: &str| c.report.get(key).and_then(serde_json::Value::as_f64);
            // An anytime planner says whether it reached its task.
            let reached = c.report.get("reached").and_then(serde_json::Value::as_bool);
            let solved = reached
                .unwrap_or(matches!(c.status, Some("exact_solution") | Some("ready")))
                && c.failure.is_none();
            let verdicts: Vec<_> = spec.robots.iter().map(|&r| &verifier.verdicts[r]).collect();
            let tasks: Vec<_> = verifier
                .tasks
                .iter()
                .filter(|t| t.robots.iter().any(|r| spec.robots.contains(r)))
                .collect();
            let failed = verifier.first_failure(Some(&spec.robots));
            let passed = failed.is_none();
            for task in &tasks {
                figure.task_error = Some(figure.task_error.unwrap_or(0.0).max(task.max_error));
            }
            figure.solved += u64::from(solved);
            figure.verified += u64::from(solved && passed);
            // An anytime planner's local plans, each against its budget
            // (wall-clock figures: the `timing` of its report).
            let timed = |key: &str| t.plugin.as_ref().and_then(|p| p.get(key)).cloned();
            match timed("planning_s")
                .as_ref()
                .and_then(serde_json::Value::as_array)
            {
                Some(plans) => {
                    let budget = timed("budget_s")
                        .and_then(|b| b.as_f64())
                        .or_else(|| entry("budget_s"))
                        .unwrap_or(f64::INFINITY);
                    for s in plans.iter().filter_map(serde_json::Value::as_f64) {
                        figure.times.push(s);
                        figure.local_plans += 1;
                        figure.within_budget += u64::from(s <= budget);
                        figure.budget = budget;
                    }
                }
                None => figure.times.push(t.start_s),
            }
            if let Some(images) = timed("mapping_s")
                .as_ref()
                .and_then(serde_json::Value::as_array)
            {
                figure
                    .mapping
                    .extend(images.iter().filter_map(serde_json::Value::as_f64));
                figure.plans_per_run.extend(entry("local_plans"));
                figure.invalidated.extend(entry("invalidated_plans"));
                let sensing = c.report.get("sensing");
                let cut = sensing
                    .and_then(|s| s.get("cut_plans"))
                    .and_then(serde_json::Value::as_f64);
                figure.cut.extend(cut);
            }
            if let Some(taken) = entry("footsteps_taken") {
                let gait = &mut figure.gait;
                gait.footsteps.push(taken);
                gait.plans.extend(entry("footstep_plans"));
                gait.kept.extend(entry("kept_plans"));
                for (key, into) in [
                    ("footstep_planning_s", &mut gait.planning),
                    ("qp_s", &mut gait.qp),
                    ("fapa_s", &mut gait.adaptation),
                    ("segmentation_s", &mut gait.segmentation),
                ] {
                    if let Some(values) = timed(key).as_ref().and_then(serde_json::Value::as_array)
                    {
                        into.extend(values.iter().filter_map(serde_json::Value::as_f64));
                    }
                }
            }
            if solved {
                figure.complete.extend(entry("time_to_complete_s"));
            }
            figure.sizes.extend(entry("tree_size"));
            figure.hard.extend(entry("hard_fraction"));
            for v in &verdicts {
                if v.min_distance < figure.clearance {
                    figure.clearance = v.min_distance;
                    figure.nearest = v
                        .nearest
                        .as_ref()
                        .map(|(t, a, b)| format!("seed {seed}: `{a}` to `{b}` at t = {t:.3} s"));
                }
            }
            if figure.failure.is_none() {
                // A walk that stopped says why in its report.
                let stopped = c.report.get("stopped").and_then(serde_json::Value::as_str);
                figure.failure = if !solved {
                    Some(format!("seed {seed}: {}", stopped.unwrap_or(&c.message)))
                } else {
                    failed.map(|f| format!("seed {seed}: {f}"))
                };
            }
        }
        progress.inc(1);
    }
    Ok((figures, same))
}

/// `gantry bench --push-frontier SCENE`: per variant and seed, the largest
/// push recovered (see [`BenchArgs::push_frontier`]), and its spread over
/// the seeds.
fn push_frontier(args: &BenchArgs, scene_path: &Path) -> anyhow::Result<()> {
    let registry = PluginRegistry::scan(&plugin_dirs(&args.dirs.dirs));
    let variants = variants(args, scene_path)?;
    if variants[0].1.pushes.is_empty() {
        bail!("{}: the scene has no `[[push]]`", scene_path.display());
    }
    if let Some(k) = variants[0]
        .1
        .pushes
        .iter()
        .position(|p| p.force.norm() == 0.0)
    {
        bail!(
            "{}: push {} has no force to scale (the frontier keeps each push's direction)",
            scene_path.display(),
            k + 1
        );
    }
    if !(args.push_resolution > 0.0 && args.push_max > args.push_resolution) {
        bail!("--push-resolution must be positive and below --push-max");
    }
    println!(
        "{}: push-recovery frontier over seeds 1-{}: the largest force of the scene's pushes (directions and times kept) after which the run passes every check (collisions, limits, the ZMP of the recorded motion less the push inside the support polygon, the task checks) and its controllers reach their goals, to {} N",
        scene_path.display(),
        args.seeds,
        args.push_resolution
    );
    println!(
        "  {:<30} {:>10} {:>10} {:>10} {:>6}",
        "variant", "least N", "median N", "most N", "runs"
    );
    let meshes = MeshCache::default();
    for (label, scene) in &variants {
        let mut frontiers = Vec::new();
        let mut runs = 0;
        let progress = indicatif::ProgressBar::new(args.seeds);
        for seed in 1..=args.seeds {
            let mut recovers = |force: f64| -> anyhow::Result<bool> {
                runs += 1;
                let mut pushed = scene.clone();
                for p in &mut pushed.pushes {
                    p.force = p.force.normalize() * force;
                }
                let options = SessionOptions {
                    seed: Some(seed),
                    duration: None,
                    meshes: meshes.clone(),
                    isolate: args.isolate,
                };
                let mut verifier =
                    Verifier::new(&pushed, CHECKS_BETWEEN_STEPS, &mut meshes.clone())
                        .map_err(anyhow::Error::msg)?;
                let (report, _) = run_session(&pushed, &registry, &options, |world| {
                    verifier.observe_world(world)
                })?;
                let reached = report.controllers.iter().all(|c| {
                    c.failure.is_none()
                        && c.report.get("reached").and_then(serde_json::Value::as_bool)
                            != Some(false)
                });
                Ok(reached && verifier.first_failure(None).is_none())
            };
            // Bisection between a force recovered and one that is not.
            let frontier = if !recovers(args.push_resolution)? {
                0.0
            } else if recovers(args.push_max)? {
                args.push_max
            } else {
                let (mut lo, mut hi) = (args.push_resolution, args.push_max);
                while hi - lo > args.push_resolution {
                    let mid = (lo + hi) / 2.0;
                    if recovers(mid)? {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                lo
            };
            frontiers.push(frontier);
            progress.inc(1);
        }
        progress.finish_and_clear();
        let least = frontiers.iter().copied().fold(f64::INFINITY, f64::min);
        let most = frontiers.iter().copied().fold(0.0, f64::max);
        println!(
            "  {label:<30} {least:>10.1} {:>10.1} {most:>10.1} {runs:>6}",
            percentile(&mut frontiers, 0.5)
        );
    }
    Ok(())
}

/// With `--under-load`: the seeds that ran the same idle and loaded, and
/// the first that did not.
type UnderLoad = (u64, Option<u64>);

/// A digest of a run: every robot's joint positions at every step, then
/// the report (what `gantry run --record` and `--report` would write).
#[derive(Default)]
struct RunDigest(std::collections::hash_map::DefaultHasher);

impl RunDigest {
    /// Adds the world as it is after a step.
    fn observe(&mut self, world: &crate::world::World) {
        use std::hash::Hasher;
        for robot in &world.robots {
            for q in &robot.positions {
                self.0.write_u64(q.to_bits());
            }
        }
    }

    /// Adds the run report.
    fn add_report(&mut self, report: &crate::sim::RunReport) -> anyhow::Result<()> {
        use std::hash::Hasher;
        self.0.write(serde_json::to_string(report)?.as_bytes());
        Ok(())
    }

    fn finish(&self) -> u64 {
        std::hash::Hasher::finish(&self.0)
    }
}

/// Runs `scene` with `options` to its end, calling `observe` with the
/// world before the first step and after every step.
fn run_session(
    scene: &Scene,
    registry: &PluginRegistry,
    options: &SessionOptions,
    mut observe: impl FnMut(&crate::world::World),
) -> anyhow::Result<(crate::sim::RunReport, crate::sim::TimingReport)> {
    let mut session = Session::new(scene.clone(), registry, options)?;
    session.prepare();
    observe(&session.world);
    session.run(observe);
    Ok(session.finish(false))
}

/// Runs `work` while one busy thread per core spins (a fully loaded
/// machine), for `--under-load` and the tests.
pub fn while_every_core_is_busy<T>(work: impl FnOnce() -> T) -> T {
    let stop = std::sync::atomic::AtomicBool::new(false);
    let cores = std::thread::available_parallelism().map_or(2, usize::from);
    std::thread::scope(|scope| {
        for _ in 0..cores {
            scope.spawn(|| {
                let mut x = 0u64;
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            });
        }
        let done = work();
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        done
    })
}

/// One controller's figures over the seeds of `gantry bench --planners`.
#[derive(Debug, Default)]
struct PlannerFigures {
    name: String,
    /// Seeds the planner reports solved.
    solved: u64,
    /// Seeds solved whose executed plan passed the host's checks.
    verified: u64,
    /// Offline planning times, s.
    times: Vec<f64>,
    /// Tree sizes (from the planner's `tree_size` report entry).
    sizes: Vec<f64>,
    /// Fractions of the path on the hard task (a soft-task planner's
    /// `hard_fraction` report entry).
    hard: Vec<f64>,
    /// The smallest distance of its robots to an obstacle or another robot
    /// over every executed plan, m.
    clearance: f64,
    /// Where the smallest clearance was.
    nearest: Option<String>,
    /// Why the first failing seed failed.
    failure: Option<String>,
    /// The largest distance from its `[[task_check]]` curves over every
    /// executed plan, m (none without task checks).
    task_error: Option<f64>,
    /// Anytime planners: local plans made, and how many kept the budget.
    local_plans: u64,
    /// See `local_plans`.
    within_budget: u64,
    /// The local plans' budget ΔT_P, s.
    budget: f64,
    /// Anytime planners: the time to complete of each solved seed, s.
    complete: Vec<f64>,
    /// Anytime planners: local plans made in each run.
    plans_per_run: Vec<f64>,
    /// Anytime planners: plans dropped in each run (a `invalidated_plans`
    /// report entry).
    invalidated: Vec<f64>,
    /// Sensor-based planners: running plans cut short in each run (the
    /// `sensing.cut_plans` entry).
    cut: Vec<f64>,
    /// Sensor-based planners: the time to map each depth image, s (the
    /// `mapping_s` of the report's timing).
    mapping: Vec<f64>,
    /// Footstep planners: the gait's figures.
    gait: GaitFigures,
}

/// A footstep planner's figures over the seeds (the `stairs` plugin's
/// report entries and timing).
#[derive(Debug, Default)]
struct GaitFigures {
    /// Footsteps taken in each run (`footsteps_taken`).
    footsteps: Vec<f64>,
    /// Footstep plans made in each run (`footstep_plans`).
    plans: Vec<f64>,
    /// Of them, landings where the rest of the plan held (`kept_plans`).
    kept: Vec<f64>,
    /// Each footstep plan's time, s (`footstep_planning_s` of the timing).
    planning: Vec<f64>,
    /// Each IS-MPC QP solve, s (`qp_s` of the timing).
    qp: Vec<f64>,
    /// Each plan adaptation's solve, s (`fapa_s` of the timing).
    adaptation: Vec<f64>,
    /// Each segmentation of the map into patches, s (`segmentation_s`).
    segmentation: Vec<f64>,
}
