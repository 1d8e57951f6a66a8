//! Helpers shared by the end-to-end tests: locating the built `gantry`
//! binary and plugin libraries, writing scenes, running commands.
//!
//! The tests use what `cargo build --workspace` produced (cold `cargo test`
//! does not build `cdylib`s): run that first, as the README says.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository's root folder.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// The cargo profile folder the tests run from (`target/debug`).
pub fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test binary has a path");
    // target/debug/deps/<test> → target/debug
    exe.parent()
        .and_then(Path::parent)
        .expect("test binaries live in target/<profile>/deps")
        .to_path_buf()
}

/// The `gantry` binary built by `cargo build --workspace`.
pub fn gantry_exe() -> PathBuf {
    let exe = profile_dir().join(format!("gantry{}", std::env::consts::EXE_SUFFIX));
    assert!(
        exe.is_file(),
        "{} is missing: run `cargo build --workspace` before `cargo test`",
        exe.display()
    );
    exe
}

/// The file name of a library crate's `cdylib` on this platform.
pub fn library_file_name(crate_name: &str) -> String {
    use std::env::consts::{DLL_PREFIX, DLL_SUFFIX};
    format!("{DLL_PREFIX}{}{DLL_SUFFIX}", crate_name.replace('-', "_"))
}

/// A workspace plugin library, asserting it was built.
pub fn workspace_plugin(crate_name: &str) -> PathBuf {
    let path = profile_dir().join(library_file_name(crate_name));
    assert!(
        path.is_file(),
        "{} is missing: run `cargo build --workspace` before `cargo test`",
        path.display()
    );
    path
}

/// A fresh temporary folder under `target/`, removed and recreated.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = profile_dir().join("test-scratch").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("can create a scratch folder");
    dir
}

/// The result of a `gantry` invocation.
pub struct Run {
    /// Exit code (-1 if killed by a signal).
    pub code: i32,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
}

impl From<Output> for Run {
    fn from(output: Output) -> Self {
        Run {
            code: output.status.code().unwrap_or(-1),
            stdout: String::from_utf8_lossy(&output.stdout).into_owned(),
            stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
        }
    }
}

/// Runs `gantry ARGS` with plugin discovery limited to the workspace build
/// folder (the default next to the binary) plus `GANTRY_PLUGIN_PATH` unset.
pub fn gantry(args: &[&str]) -> Run {
    Command::new(gantry_exe())
        .args(args)
        .env_remove("GANTRY_PLUGIN_PATH")
        .env("RUST_LOG", "info")
        .current_dir(repo_root())
        .output()
        .expect("gantry starts")
        .into()
}

/// Sends JSON Lines `requests` to `gantry query ARGS` and returns its
/// answers, one per request.
pub fn query(args: &[&str], requests: &[String]) -> Vec<serde_json::Value> {
    use std::io::Write;
    use std::process::Stdio;
    let mut child = Command::new(gantry_exe())
        .arg("query")
        .args(args)
        .current_dir(repo_root())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("gantry query starts");
    let mut stdin = child.stdin.take().expect("a piped stdin");
    // Written from another thread: with many requests the answers fill the
    // output pipe before the input is all written.
    let input: Vec<String> = requests.to_vec();
    let writer = std::thread::spawn(move || {
        for request in input {
            writeln!(stdin, "{request}").expect("gantry query reads its input");
        }
    });
    let output = child.wait_with_output().expect("gantry query ends");
    writer.join().expect("the writer thread ends");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout)
        .expect("UTF-8 answers")
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON answer per line"))
        .collect()
}

/// Writes a scene file into `dir` that refers to the repository's robots.
pub fn write_scene(dir: &Path, name: &str, body: &str) -> PathBuf {
    let robots = repo_root().join("scenes/robots");
    let text = body.replace("@ROBOTS@", &robots.display().to_string());
    let path = dir.join(name);
    std::fs::write(&path, text).expect("can write the scene");
    path
}

/// Runs a scene and returns the run and its JSON report.
pub fn run_scene(scene: &Path, extra: &[&str]) -> (Run, serde_json::Value) {
    let report = scene.with_extension("report.json");
    let _ = std::fs::remove_file(&report);
    let mut args = vec![
        "run",
        scene.to_str().expect("utf-8 path"),
        "--report",
        report.to_str().expect("utf-8 path"),
    ];
    args.extend_from_slice(extra);
    let run = gantry(&args);
    let text = std::fs::read_to_string(&report).unwrap_or_else(|e| {
        panic!(
            "no report at {} ({e}); stderr:\n{}",
            report.display(),
            run.stderr
        )
    });
    (
        run,
        serde_json::from_str(&text).expect("the report is JSON"),
    )
}

/// The controller named `name` in a run report.
pub fn controller<'a>(report: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    report["controllers"]
        .as_array()
        .and_then(|cs| cs.iter().find(|c| c["name"] == name))
        .unwrap_or_else(|| panic!("no controller `{name}` in {report:#}"))
}

/// A recorded run: every record line, the whole report, the record's text
/// and what the run printed.
pub struct RecordedRun {
    /// The record, line by line (the header first).
    pub lines: Vec<serde_json::Value>,
    /// The run report.
    pub report: serde_json::Value,
    /// The record as written.
    pub record: String,
    /// The run's standard output.
    pub printed: String,
}

/// Runs `scene` with `seed`, recording into `dir`, and asserts it exits 0.
pub fn record_run(scene: &Path, seed: u64, dir: &Path) -> RecordedRun {
    record_run_exiting(scene, seed, dir, 0)
}

/// [`record_run`], asserting exit code `code` instead (3: a check failed).
pub fn record_run_exiting(scene: &Path, seed: u64, dir: &Path, code: i32) -> RecordedRun {
    let record = dir.join(format!("seed{seed}.rec"));
    let report = dir.join(format!("seed{seed}.json"));
    let run = gantry(&[
        "-q",
        "run",
        scene.to_str().expect("scene paths are UTF-8"),
        "--seed",
        &seed.to_string(),
        "--record",
        record.to_str().expect("scratch paths are UTF-8"),
        "--report",
        report.to_str().expect("scratch paths are UTF-8"),
    ]);
    assert_eq!(
        run.code, code,
        "seed {seed}: {}\n{}",
        run.stdout, run.stderr
    );
    let text = std::fs::read_to_string(&record).expect("the run wrote its record");
    let lines = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("record lines are JSON"))
        .collect();
    let report = std::fs::read_to_string(&report).expect("the run wrote its report");
    RecordedRun {
        lines,
        report: serde_json::from_str(&report).expect("the report is JSON"),
        record: text,
        printed: run.stdout,
    }
}

/// The row of `gantry bench --planners` output `stdout` labelled `label`
/// (a variant's), panicking with the output when there is none.
pub fn bench_row(stdout: &str, label: &str) -> String {
    stdout
        .lines()
        .find(|l| l.starts_with(&format!("  {label} ")))
        .unwrap_or_else(|| panic!("no `{label}` row in {stdout}"))
        .to_owned()
}

/// Runs a closure while one busy thread per core spins (a fully loaded
/// machine): the host's own, as `gantry bench --under-load` uses it.
pub use gantry_host::cli::while_every_core_is_busy;
