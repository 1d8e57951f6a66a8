//! The `gantry` command line.
//!
//! Exit codes:
//!
//! | code | meaning |
//! |---|---|
//! | 0 | success |
//! | 1 | a plugin failed, or a planner found no solution |
//! | 2 | bad input (scene, arguments, files, plugin libraries) |
//! | 3 | the executed motion failed verification (collision, limit, task or balance check) |
//! | 4 | the host crashed: a bug in Gantry, or a plugin that crashed the process in-process |
//! | 130 | interrupted (Ctrl-C) |

mod bench;
mod new_plugin;
mod plan;
mod plot;
mod plugins_cmd;
pub mod query;
mod replay;
mod run;

pub use bench::while_every_core_is_busy;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// Gantry: a robot simulator that hosts motion-planner plugins.
#[derive(Debug, Parser)]
#[command(name = "gantry", version, about, long_about = None)]
pub struct Cli {
    /// Show only warnings and errors.
    #[arg(short, long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

/// Where to look for plugin libraries.
#[derive(Debug, Clone, Args)]
pub struct PluginDirs {
    /// A plugin directory to scan (repeatable); scanned before
    /// `GANTRY_PLUGIN_PATH` and the folder of the `gantry` executable.
    #[arg(long = "plugin-dir", value_name = "DIR")]
    dirs: Vec<PathBuf>,
}

/// Where `package://` URIs of URDFs are looked up.
#[derive(Debug, Clone, Args)]
pub struct PackageDirs {
    /// A folder holding ROS packages (repeatable); searched before
    /// `ROS_PACKAGE_PATH` and the folders above each URDF.
    #[arg(long = "package-path", value_name = "DIR")]
    package_dirs: Vec<PathBuf>,
}

impl PackageDirs {
    /// The package search path these options give.
    pub fn search_path(&self) -> crate::scene::PackagePath {
        crate::scene::PackagePath::new(&self.package_dirs)
    }
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a scene: load plugins, plan offline, simulate, report.
    Run(run::RunArgs),
    /// List every plugin library found, with its status.
    Plugins {
        #[command(flatten)]
        dirs: PluginDirs,
        /// Print a JSON array instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Validate a scene file and the URDFs it uses, without loading plugins.
    Check {
        /// The scene file.
        scene: PathBuf,
        #[command(flatten)]
        packages: PackageDirs,
    },
    /// Create a new plugin crate from the example plugin.
    NewPlugin(new_plugin::NewPluginArgs),
    /// Measure message overhead and start-up time.
    Bench(bench::BenchArgs),
    /// Answer kinematics and dynamics requests (JSON Lines on stdin).
    Query(query::QueryArgs),
    /// Plan a collision-free joint-space path with a built-in planner.
    Plan(plan::PlanArgs),
    /// Read a run's record (`gantry run --record`) and convert it.
    Replay(replay::ReplayArgs),
    /// Draw a record's figures (joints against limits, distances, graphs).
    Plot(plot::PlotArgs),
    /// Run one plugin instance for a host over shared memory (what `gantry
    /// run` starts for `isolation = "process"`; not for direct use).
    #[command(hide = true)]
    PluginProcess {
        /// The plugin library.
        #[arg(long)]
        library: PathBuf,
        /// The host's shared-memory descriptor.
        #[arg(long)]
        fd: i32,
    },
}

/// Parses the arguments, runs the command and returns the exit code (an
/// error from a command is bad input: exit code 2).
pub fn main() -> i32 {
    // Like other command-line tools, end quietly when the reader of our
    // output goes away (`gantry plan … | head`), instead of panicking.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE at start-up,
    // before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let default_level = if cli.quiet { "warn" } else { "info" };
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(default_level))
        .format_timestamp(None)
        .init();
    // A panic in the host is a bug: it ends the command with its own code.
    let caught = crate::plugins::panics::catch(|| run_command(cli));
    match caught {
        Ok(code) => code,
        Err(why) => {
            eprintln!("gantry: internal error, a bug in Gantry (please report it): {why}");
            crate::plugins::watch::CRASH_EXIT_CODE
        }
    }
}

/// Runs the parsed command and returns its exit code.
fn run_command(cli: Cli) -> i32 {
    let result = match cli.command {
        Command::Run(args) => run::run(&args, cli.quiet),
        Command::Plugins { dirs, json } => plugins_cmd::list(&dirs, json),
        Command::Check { scene, packages } => check(&scene, &packages),
        Command::NewPlugin(args) => new_plugin::scaffold(&args).map(|()| 0),
        Command::Bench(args) => bench::bench(&args).map(|()| 0),
        Command::Query(args) => query::query(&args),
        Command::Plan(args) => plan::plan(&args),
        Command::Replay(args) => replay::replay(&args),
        Command::Plot(args) => plot::plot(&args),
        Command::PluginProcess { library, fd } => {
            Ok(crate::plugins::isolation::child::run(&library, fd))
        }
    };
    match result {
        Ok(code) => code,
        Err(error) => {
            eprintln!("error: {error:#}");
            2
        }
    }
}

/// `gantry check SCENE`.
fn check(scene: &std::path::Path, packages: &PackageDirs) -> anyhow::Result<i32> {
    use crate::collision::{CollisionWorld, MeshCache};
    let scene = crate::scene::load_scene_with(scene, &packages.search_path())?;
    // Read every collision mesh too, so that a broken one is reported now,
    // naming its file and link, not at the first collision query of a run.
    CollisionWorld::from_scene(&scene, &mut MeshCache::default()).map_err(anyhow::Error::msg)?;
    let joints: usize = scene.robots.iter().map(|r| r.model.joints.len()).sum();
    println!(
        "{}: ok — {} robots ({} joints, collision geometry read), {} controllers, {} obstacles ({} moving), {} paths, {} steps of {} s",
        scene.file.display(),
        scene.robots.len(),
        joints,
        scene.controllers.len(),
        scene.obstacles.len(),
        scene.obstacles.iter().filter(|o| o.moving).count(),
        scene.paths.len(),
        (scene.settings.duration / scene.settings.dt).round(),
        scene.settings.dt
    );
    Ok(0)
}

#[cfg(test)]
mod tests {
    /// clap's own consistency checks of every subcommand's arguments.
    #[test]
    fn the_command_line_definition_is_consistent() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }
}
