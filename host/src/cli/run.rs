//! `gantry run SCENE`: load plugins, plan offline, simulate, report.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use super::{PackageDirs, PluginDirs};
use crate::collision::MeshCache;
use crate::plugins::{PluginRegistry, plugin_dirs, watch};
use crate::record::plots::write_plots;
use crate::record::{Record, Recorder, viewer};
use crate::scene::load_scene_with;
use crate::sim::{RunOutcome, RunReport, Session, SessionOptions, TimingReport};
use crate::verify::{CHECKS_BETWEEN_STEPS, VerificationReport, Verifier};

/// Arguments of `gantry run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scene file.
    scene: PathBuf,
    /// Seed for this run (replaces the scene's).
    #[arg(long)]
    seed: Option<u64>,
    /// Simulated duration in seconds (replaces the scene's).
    #[arg(long)]
    duration: Option<f64>,
    /// Override a controller parameter, `CONTROLLER.KEY=VALUE` (VALUE in
    /// TOML: `false`, `3`, `"off"`, `[0.1, 0.5]`), or its `priority`;
    /// `obstacles.known=true` makes every obstacle known to the
    /// controllers; repeatable (as `gantry bench --set`).
    #[arg(long = "set", value_name = "CONTROLLER.KEY=VALUE")]
    overrides: Vec<String>,
    #[command(flatten)]
    dirs: PluginDirs,
    #[command(flatten)]
    packages: PackageDirs,
    /// Write the run report (JSON) to this file.
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// Include wall-clock timings in the report (they differ between runs).
    #[arg(long)]
    timing: bool,
    /// Record every step (joint states, moving objects, graph streams) to
    /// this file as the run goes (JSON Lines; see `gantry replay`).
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// Write the 3D replay viewer of the run (one self-contained HTML file;
    /// records the run, to a temporary file without `--record`).
    #[arg(long, value_name = "FILE.html")]
    html: Option<PathBuf>,
    /// Write the run's figures (SVG, with an index.html) into this folder,
    /// as `gantry plot` does (records the run, to a temporary file without
    /// `--record`).
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,
    /// Run every controller in a process of its own (as `isolation =
    /// "process"` does for one): a plugin that crashes or hangs is
    /// disabled, the others run to the end.
    #[arg(long)]
    isolate: bool,
    /// Skip the checks of the executed motion (collisions, limits, the
    /// scene's task and balance checks), which every run makes otherwise.
    #[arg(long)]
    no_verify: bool,
}

/// Runs the scene and returns the exit code.
pub fn run(args: &RunArgs, quiet: bool) -> anyhow::Result<i32> {
    let wall = Instant::now();
    let mut scene = load_scene_with(&args.scene, &args.packages.search_path())?;
    for set in &args.overrides {
        super::bench::apply_override(&mut scene, set)
            .map_err(|e| anyhow::anyhow!("--set {set}: {e}"))?;
    }
    if let Some(d) = args.duration
        && !(d.is_finite() && d >= 0.0)
    {
        anyhow::bail!("--duration must be a number of seconds ≥ 0, not {d}");
    }
    // Where the results go is checked before the simulation, not after.
    for file in [&args.report, &args.html, &args.record]
        .into_iter()
        .flatten()
    {
        check_writable(file)?;
    }
    if let Some(dir) = &args.plots {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the --plots folder {}", dir.display()))?;
    }
    let registry = PluginRegistry::scan(&plugin_dirs(&args.dirs.dirs));
    let options = SessionOptions {
        seed: args.seed,
        duration: args.duration,
        meshes: MeshCache::default(),
        isolate: args.isolate,
    };
    let mut session = Session::new(scene, &registry, &options)?;
    let cancel = session.cancel_flag();
    // The first Ctrl-C stops the run at the next message; a second, while
    // a plugin does not return, exits at once. Both say who is running.
    let _ = ctrlc::set_handler(move || {
        let running = watch::current();
        if cancel.swap(true, std::sync::atomic::Ordering::Relaxed) {
            if let Some((label, step, elapsed)) = running {
                eprintln!(
                    "gantry: exiting while {label} at step {step} has run {elapsed:.1} s without returning"
                );
            }
            watch::host_exiting();
            std::process::exit(RunOutcome::Interrupted.exit_code());
        }
        match running {
            Some((label, step, _)) => eprintln!(
                "gantry: interrupted; waiting for {label} at step {step} to return (Ctrl-C again exits at once)"
            ),
            None => eprintln!("gantry: interrupted; ending the run"),
        }
    });
    let record_file = match &args.record {
        Some(file) => Some(file.clone()),
        None if args.html.is_some() || args.plots.is_some() => {
            Some(std::env::temp_dir().join(format!("gantry-{}-run.rec", std::process::id())))
        }
        None => None,
    };
    watch::install_crash_handlers(record_file.as_deref());
    watch::start_watchdog(std::time::Duration::from_secs(5));
    session.prepare();
    let mut recorder = match &record_file {
        Some(file) => Some(
            Recorder::create(file, &session.world)
                .with_context(|| format!("cannot write the record {}", file.display()))?,
        ),
        None => None,
    };
    let total = session.total_steps();
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(total)
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} steps, {elapsed} elapsed, ETA {eta}")
            .expect("the progress template is valid"),
    );
    // The executed motion, checked at every step and between steps.
    let mut verifier = if args.no_verify {
        None
    } else {
        let world = &session.world;
        let mut verifier = Verifier::new(&world.scene, CHECKS_BETWEEN_STEPS, &mut world.meshes())
            .map_err(anyhow::Error::msg)?;
        verifier.observe_world(world);
        Some(verifier)
    };
    let interrupted = session.run(|world| {
        if let Some(verifier) = &mut verifier {
            verifier.observe_world(world);
        }
        let step = world.step_index();
        if step % 64 == 0 {
            bar.set_position(step);
        }
        if let Some(r) = &mut recorder
            && let Err(error) = r.write(world, &world.graphs)
        {
            // Keep simulating: what was written stays readable.
            log::error!(
                "recording to {} stopped at step {step}: {error}",
                r.file().display()
            );
            recorder = None;
        }
    });
    bar.finish_and_clear();
    let scene = session.world.scene.clone();
    let (mut report, mut timing) = session.finish(interrupted);
    if let Some(verifier) = &verifier {
        report.verified(verifier.report(&scene));
    }
    timing.wall_s = wall.elapsed().as_secs_f64();
    print_summary(&report, &timing);
    if let Some(verification) = &report.verification {
        print_verification(verification);
    }
    println!(
        "outcome: {}",
        serde_json::to_value(report.outcome)
            .unwrap_or_default()
            .as_str()
            .unwrap_or("")
    );
    if args.timing {
        report.timing = Some(timing);
    }
    drop(recorder);
    if let Some(file) = &record_file {
        write_views(args, file, &scene, &options.meshes)?;
    }
    if let Some(path) = &args.report {
        let text = serde_json::to_string_pretty(&report)?;
        std::fs::write(path, text + "\n")
            .with_context(|| format!("cannot write the report to {}", path.display()))?;
    }
    Ok(report.outcome.exit_code())
}

/// Refuses a results file that cannot be written (its folder missing or
/// read-only), leaving an existing file as it is.
fn check_writable(file: &std::path::Path) -> anyhow::Result<()> {
    let existed = file.exists();
    std::fs::OpenOptions::new()
        .append(true)
        .create(true)
        .open(file)
        .with_context(|| format!("cannot write {}", file.display()))?;
    if !existed {
        let _ = std::fs::remove_file(file);
    }
    Ok(())
}

/// What the checks of the executed motion found.
fn print_verification(v: &VerificationReport) {
    let instants: u64 = v.robots.iter().map(|r| r.instants).sum();
    let collisions: u64 = v.robots.iter().map(|r| r.collisions).sum();
    let limits: u64 = v.robots.iter().map(|r| r.limit_violations).sum();
    println!(
        "verification: {instants} robot instants checked ({} between steps), {collisions} in collision, \
         {limits} steps outside the joint limits: {}",
        v.checks_between_steps,
        if v.passed { "passed" } else { "FAILED" }
    );
    // What the run executed came this close to anything, robot by robot
    // (the planners' own clearances are of what they saw).
    for r in &v.robots {
        if let (Some(d), Some((t, link, other))) = (r.min_distance_m, &r.nearest) {
            println!(
                "  `{}` came within {:.1} mm of anything (`{link}` to `{other}` at t = {t:.2} s)",
                r.name,
                d * 1e3
            );
        }
    }
    for r in v.robots.iter().filter(|r| r.contacts > 0) {
        if let Some((t, link, other)) = &r.first_contact {
            println!(
                "  `{}` touched what it may touch at {} instants, first `{link}` on `{other}` at t = {t:.3} s",
                r.name, r.contacts
            );
        }
    }
    for task in &v.tasks {
        let within = match task.max_axis_ratio {
            Some(ratio) => format!(
                "at most {:.2e} m off, {:.1} % of its per-axis tolerance",
                task.max_error_m,
                100.0 * ratio
            ),
            None => format!(
                "at most {:.2e} m off (tolerance {:.0e})",
                task.max_error_m, task.tolerance_m
            ),
        };
        println!(
            "  task check {}: {within}, {:.1} % done: {}",
            task.label,
            100.0 * task.progress,
            if task.passed { "passed" } else { "FAILED" }
        );
    }
    for b in &v.balance {
        println!(
            "  balance check {}: ZMP inside the support polygon at {}/{} steps (least margin {}), \
             {} steps airborne, soles on the ground slid at most {:.3} mm per step, \
             {} steps with a sole not wholly on one surface: {}",
            b.label,
            b.steps - b.outside - b.airborne,
            b.steps,
            b.min_margin_m.map_or("-".to_owned(), |m| format!(
                "{:.1} mm at t = {:.2} s",
                m * 1e3,
                b.worst_at
            )),
            b.airborne,
            b.max_slide_m * 1e3,
            b.off_surface,
            if b.passed { "passed" } else { "FAILED" }
        );
    }
    for c in &v.torques {
        println!(
            "  torque check {} ({}): at most {:.1} % of an effort limit{}, {}/{} steps at or over one: {}",
            c.label,
            if c.source == "motors" {
                "motor torques"
            } else {
                "inverse dynamics of the executed motion"
            },
            100.0 * c.max_ratio,
            c.worst
                .as_ref()
                .map_or(String::new(), |(t, joint, _)| format!(
                    " (`{joint}` at t = {t:.2} s)"
                )),
            c.over,
            c.steps,
            if c.passed { "passed" } else { "FAILED" }
        );
    }
    if let Some(first) = &v.first_failure {
        println!("  first failure: {first}");
    }
}

/// The viewer (`--html`) and the figures (`--plots`) of the run recorded
/// in `file` (removed afterwards unless the user asked for `--record`).
fn write_views(
    args: &RunArgs,
    file: &std::path::Path,
    scene: &crate::scene::Scene,
    meshes: &MeshCache,
) -> anyhow::Result<()> {
    if args.html.is_none() && args.plots.is_none() {
        return Ok(());
    }
    let record = Record::read(file)?;
    if args.record.is_none() {
        let _ = std::fs::remove_file(file);
    }
    if let Some(html) = &args.html {
        viewer::write_html(&record, scene, html, meshes).map_err(anyhow::Error::msg)?;
        println!("viewer written to {}", html.display());
    }
    if let Some(dir) = &args.plots {
        let files =
            write_plots(&record, scene, dir, &mut meshes.clone()).map_err(anyhow::Error::msg)?;
        println!(
            "{} figures written to {} (open {})",
            files.len().saturating_sub(1),
            dir.display(),
            dir.join("index.html").display()
        );
    }
    Ok(())
}

/// Prints one line per controller and the outcome.
fn print_summary(report: &RunReport, timing: &TimingReport) {
    println!(
        "{}: seed {}, {} steps ({:.3} s simulated) in {:.3} s",
        report.scene, report.seed, report.steps, report.simulated_time, timing.wall_s
    );
    println!(
        "{:<18} {:<10} {:<24} {:<22} {:>16}  result",
        "controller", "plugin", "robots", "status", "step µs mean/max"
    );
    for (c, t) in report.controllers.iter().zip(&timing.controllers) {
        let result = match (&c.failure, c.rejected_targets) {
            (Some(f), _) => format!("FAILED in {}: {}", f.phase, f.message),
            (None, _) if !c.planned => "NO PLAN: its robots held still".to_owned(),
            (None, 0) => "ok".to_owned(),
            (None, n) => format!(
                "ok ({n} target writes refused: {})",
                c.first_rejection.as_deref().unwrap_or("")
            ),
        };
        println!(
            "{:<18} {:<10} {:<24} {:<22} {:>8.1}/{:<7.1}  {}",
            c.name,
            c.plugin,
            c.robots.join(","),
            c.status.unwrap_or("-"),
            t.step_mean_us,
            t.step_max_us,
            result
        );
    }
    for t in timing.controllers.iter().filter(|t| t.step_overruns > 0) {
        println!(
            "{}: {} steps over the step budget of {:.0} µs (longest {:.0} µs; wall-clock, not in the report without --timing)",
            t.name, t.step_overruns, t.step_budget_us, t.step_max_us
        );
    }
    for (c, t) in report.controllers.iter().zip(&timing.controllers) {
        let entries = c.report.as_object().filter(|r| !r.is_empty());
        // The plugin's wall-clock figures are shown, though the report
        // keeps them only with --timing.
        let timed = t.plugin.as_ref().and_then(|p| p.as_object());
        if entries.is_none() && timed.is_none() && c.message.is_empty() {
            continue;
        }
        println!("{}: {}", c.name, c.message);
        for (key, value) in entries
            .into_iter()
            .flatten()
            .chain(timed.into_iter().flatten())
        {
            println!("  {key:<24} {value}");
        }
    }
}
