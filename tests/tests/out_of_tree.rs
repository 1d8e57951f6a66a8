//! Plugins built outside this workspace, the way users build them: a crate
//! scaffolded by `gantry new-plugin` loads and drives a robot; the same
//! crate built against a changed copy of gantry-plugin-api is refused with
//! a short error (another minor version, or a changed ABI layout), and one
//! built against a compatible extension of the API (a host call appended
//! with a default body, a patch release) still loads and runs.
//!
//! All builds share one target folder (`target/fixture-builds`), so the
//! dependencies compile once; a lock serialises them.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

use gantry_tests::{
    controller, gantry, library_file_name, profile_dir, repo_root, run_scene, scratch_dir,
    write_scene,
};

static BUILD_LOCK: Mutex<()> = Mutex::new(());

fn fixture_target() -> PathBuf {
    profile_dir().parent().unwrap().join("fixture-builds")
}

/// How a fixture crate is built.
#[derive(Clone, Copy, PartialEq)]
enum Profile {
    Debug,
    /// `cargo build --release`, as the scaffold's README says.
    Release,
}

/// Scaffolds plugin `name` with `gantry new-plugin` (against `api`, or the
/// workspace's plugin-api), builds it, and returns the crate's folder and
/// the folder holding the library (alone, so other fixtures do not
/// interfere).
fn scaffold_and_build(name: &str, api: Option<&Path>, profile: Profile) -> (PathBuf, PathBuf) {
    let root = scratch_dir(&format!("out-of-tree-{name}"));
    let mut args = vec!["new-plugin", name, "--dir", root.to_str().unwrap()];
    if let Some(api) = api {
        args.extend(["--api-path", api.to_str().unwrap()]);
    }
    let run = gantry(&args);
    assert_eq!(run.code, 0, "new-plugin failed: {}", run.stderr);
    let crate_dir = root.join(name);
    // Reuse the workspace's resolved versions: no registry look-up, same code.
    std::fs::copy(repo_root().join("Cargo.lock"), crate_dir.join("Cargo.lock")).unwrap();
    let _guard = BUILD_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let mut cargo = Command::new(env!("CARGO"));
    cargo.args(["build", "--quiet"]);
    if profile == Profile::Release {
        cargo.arg("--release");
    }
    let output = cargo
        .current_dir(&crate_dir)
        .env("CARGO_TARGET_DIR", fixture_target())
        .output()
        .expect("cargo runs");
    assert!(
        output.status.success(),
        "building {name} failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let folder = if profile == Profile::Release {
        "release"
    } else {
        "debug"
    };
    let built = fixture_target().join(folder).join(library_file_name(name));
    let alone = root.join("lib");
    std::fs::create_dir_all(&alone).unwrap();
    std::fs::copy(&built, alone.join(library_file_name(name))).unwrap();
    (crate_dir, alone)
}

/// A copy of plugin-api with the first `from` in `file` replaced by `to`.
fn changed_api(label: &str, file: &str, from: &str, to: &str) -> PathBuf {
    edited_api(label, file, |text| {
        text.contains(from).then(|| text.replacen(from, to, 1))
    })
}

/// A copy of plugin-api with `edit` applied to one of its files (`None`
/// means the edit no longer applies and the test must be updated).
fn edited_api(label: &str, file: &str, edit: impl Fn(&str) -> Option<String>) -> PathBuf {
    let dir = scratch_dir(&format!("api-{label}"));
    let source = repo_root().join("plugin-api");
    std::fs::create_dir_all(dir.join("src")).unwrap();
    std::fs::copy(source.join("Cargo.toml"), dir.join("Cargo.toml")).unwrap();
    for entry in std::fs::read_dir(source.join("src")).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, dir.join("src").join(path.file_name().unwrap())).unwrap();
    }
    edit_file(&dir, file, edit);
    dir
}

/// Applies `edit` to `file` under `dir`.
fn edit_file(dir: &Path, file: &str, edit: impl Fn(&str) -> Option<String>) {
    let target = dir.join(file);
    let text = std::fs::read_to_string(&target).unwrap();
    let edited = edit(&text)
        .unwrap_or_else(|| panic!("the edit of {file} no longer applies; update this test"));
    std::fs::write(&target, edited).unwrap();
}

fn list(dir: &Path) -> Vec<serde_json::Value> {
    let run = gantry(&["plugins", "--json", "--plugin-dir", dir.to_str().unwrap()]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    serde_json::from_str(&run.stdout).unwrap()
}

fn entry_for(dir: &Path, name: &str) -> serde_json::Value {
    let file = library_file_name(name);
    list(dir)
        .into_iter()
        .find(|e| e["path"].as_str().is_some_and(|p| p.ends_with(&file)))
        .unwrap_or_else(|| panic!("{file} is not listed"))
}

/// Runs a one-robot scene whose controller uses plugin `name` from `dir`.
fn drive(dir: &Path, name: &str) -> serde_json::Value {
    let scenes = scratch_dir(&format!("out-of-tree-scene-{name}"));
    let body = format!(
        "[simulation]\nduration = 0.3\n\n[[robot]]\nname = \"arm\"\nurdf = \"@ROBOTS@/planar3.urdf\"\n\n\
         [[controller]]\nname = \"mine\"\nplugin = \"{name}\"\nrobots = [\"arm\"]\n"
    );
    let scene = write_scene(&scenes, "scene.toml", &body);
    let (run, report) = run_scene(&scene, &["--plugin-dir", dir.to_str().unwrap()]);
    assert_eq!(run.code, 0, "{}\n{}", run.stdout, run.stderr);
    report
}

#[test]
fn a_scaffolded_plugin_builds_out_of_tree_loads_and_drives_a_robot() {
    let (crate_dir, dir) = scaffold_and_build("hello-planner", None, Profile::Release);
    let e = entry_for(&dir, "hello-planner");
    assert_eq!(e["status"], "loaded", "{e}");
    assert_eq!(e["name"], "hello-planner");
    let report = drive(&dir, "hello-planner");
    assert_eq!(controller(&report, "mine")["report"]["steps"], 30);
    let q = report["robots"][0]["final_positions"][0].as_f64().unwrap();
    assert!(q.abs() > 1e-3, "the plugin moved the arm: {q}");
    // The scene the scaffold wrote runs as its README says.
    let (run, report) = run_scene(
        &crate_dir.join("scene.toml"),
        &["--plugin-dir", dir.to_str().unwrap()],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(controller(&report, "hello-planner")["report"]["steps"], 200);
}

#[test]
fn a_plugin_built_against_another_minor_version_is_refused() {
    let api = changed_api(
        "0.2",
        "Cargo.toml",
        "version = \"0.1.1\"",
        "version = \"0.2.0\"",
    );
    let (_, dir) = scaffold_and_build("stale-version", Some(&api), Profile::Debug);
    let e = entry_for(&dir, "stale-version");
    assert_eq!(e["status"], "error");
    assert_eq!(e["api_version"], "0.2.0");
    let error = e["error"].as_str().unwrap();
    assert!(
        error.contains("built against gantry-plugin-api 0.2.0") && error.contains("0.1.1"),
        "{error}"
    );
    assert!(error.len() < 400, "short: {error}");
}

#[test]
fn a_plugin_built_against_a_changed_layout_is_refused_briefly() {
    let api = changed_api(
        "layout",
        "src/abi.rs",
        "    /// A value was NaN, infinite or outside its limits.\n    InvalidValue,\n",
        "    /// A value was NaN, infinite or outside its limits.\n    InvalidValue,\n    /// Changed.\n    Changed,\n",
    );
    let (_, dir) = scaffold_and_build("changed-layout", Some(&api), Profile::Debug);
    let e = entry_for(&dir, "changed-layout");
    assert_eq!(e["status"], "error");
    let error = e["error"].as_str().unwrap();
    assert!(
        error.contains("incompatible gantry-plugin-api (the ABI layouts differ)"),
        "{error}"
    );
    assert!(
        error.len() < 1500,
        "the last lines of abi_stable's report, not all of it: {} chars",
        error.len()
    );
}

/// A copy of plugin-api 0.1.2 that grew in every way the ABI allows: a
/// host call, a lifecycle message (with a default body) and a root-module
/// function, each appended after its `last_prefix_field`.
fn extended_api() -> PathBuf {
    static API: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    API.get_or_init(write_extended_api).clone()
}

fn write_extended_api() -> PathBuf {
    let append = |text: &str, anchor: &str, added: &str| -> Option<String> {
        let at = text.find(anchor)?;
        let end = at + text[at..].find("\n")? + 1;
        Some(format!("{}{added}{}", &text[..end], &text[end..]))
    };
    let api = edited_api("extended", "src/abi.rs", |text| {
        // At the end of the HostApi trait, after its last prefix method.
        let host_api = text.find("pub trait HostApi {")?;
        let end = host_api + text[host_api..].find("\n}\n")? + 1;
        let text = format!(
            "{}\n    /// A host call added in a later patch release.\n    fn added_later(&self) -> u32 {{\n        0\n    }}\n{}",
            &text[..end],
            &text[end..]
        );
        let text = append(
            &text,
            "    fn cleanup(&mut self) -> RResult<(), RString>;",
            "\n    /// A message added in a later patch release.\n    fn added_message(&mut self) -> u32 {\n        41\n    }\n",
        )?;
        append(
            &text,
            "    pub create: extern \"C\" fn(InstanceConfig)",
            "    /// A function added in a later patch release.\n    pub added_function: extern \"C\" fn() -> u32,\n",
        )
    });
    edit_file(&api, "src/export.rs", |text| {
        let text = append(
            text,
            "        create: create::<P>,",
            "        added_function,\n",
        )?;
        Some(text + "\nextern \"C\" fn added_function() -> u32 {\n    1\n}\n")
    });
    edit_file(&api, "Cargo.toml", |text| {
        Some(text.replacen("version = \"0.1.1\"", "version = \"0.1.2\"", 1))
    });
    api
}

#[test]
fn a_plugin_built_before_the_api_grew_still_loads_and_runs() {
    // The newer host: a small binary against the extended API.
    let api = extended_api();
    let root = scratch_dir("out-of-tree-newer-host");
    std::fs::create_dir_all(root.join("src")).unwrap();
    std::fs::copy(
        repo_root().join("tests/templates/newer_host.rs"),
        root.join("src/main.rs"),
    )
    .unwrap();
    std::fs::copy(repo_root().join("Cargo.lock"), root.join("Cargo.lock")).unwrap();
    let manifest = format!(
        "[package]\nname = \"newer-host\"\nversion = \"0.1.0\"\nedition = \"2024\"\n\n[dependencies]\n\
         gantry-plugin-api = {{ path = {:?} }}\nabi_stable = {{ version = \"0.11.3\", default-features = false }}\n\n[workspace]\n",
        api.display().to_string()
    );
    std::fs::write(root.join("Cargo.toml"), manifest).unwrap();
    {
        let _guard = BUILD_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let output = Command::new(env!("CARGO"))
            .args(["build", "--quiet"])
            .current_dir(&root)
            .env("CARGO_TARGET_DIR", fixture_target())
            .output()
            .expect("cargo runs");
        assert!(
            output.status.success(),
            "building the newer host failed:\n{}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
    let host = fixture_target()
        .join("debug")
        .join(format!("newer-host{}", std::env::consts::EXE_SUFFIX));
    // The old plugin: the workspace's probe, built against plugin-api 0.1.1.
    let old = gantry_tests::workspace_plugin("gantry-fixture-probe");
    let output = Command::new(host)
        .arg(&old)
        .output()
        .expect("the newer host runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        stdout.contains("loaded probe built against 0.1.1; start ready"),
        "{stdout}"
    );
    assert!(
        stdout.contains("added_message 41"),
        "the new message falls back to its default body: {stdout}"
    );
    assert!(
        stdout.contains("added_function present false"),
        "the new function reads as absent: {stdout}"
    );
    assert!(stdout.contains("\"steps\":3"), "{stdout}");
}

#[test]
fn a_plugin_built_against_an_extended_api_still_loads() {
    let (_, dir) = scaffold_and_build("newer-patch", Some(&extended_api()), Profile::Debug);
    let e = entry_for(&dir, "newer-patch");
    assert_eq!(e["status"], "loaded", "{e}");
    assert_eq!(e["api_version"], "0.1.2");
    let report = drive(&dir, "newer-patch");
    assert_eq!(controller(&report, "mine")["report"]["steps"], 30);
}

#[test]
fn an_older_plugin_loaded_first_does_not_keep_newer_ones_out() {
    // A plugin built against plugin-api as it was before the host calls
    // appended since 0.1.0 (`plan_motion_limited`, then `motion_clear`,
    // `set_joint_trajectory_point`, `contact_wrench`, `center_of_pressure`,
    // `depth_camera`, `collision_spheres`, `draw_voxels` and
    // `external_wrench`), named to be
    // found first, beside the
    // workspace's current `sine`: abi_stable records the first layout it
    // checks process-wide, so the host must initialise the older one last,
    // or `sine` is refused ("too many fields"). The scaffold calls none of
    // them, so the SDK's wrappers go with them.
    let api = edited_api("before-plan-motion-limited", "src/abi.rs", |text| {
        // Every method from `plan_motion_limited` to the trait's end.
        let start = text.find("    /// [`HostApi::plan_motion`] that also stops after")?;
        let end = text[start..].find("\n}\n")? + start + 1;
        Some(format!("{}{}", &text[..start], &text[end..]))
    });
    let cut = |text: &str, from: &str, to: &str| -> Option<String> {
        let start = text.find(from)?;
        let end = text[start..].find(to)? + start;
        Some(format!("{}{}", &text[..start], &text[end..]))
    };
    edit_file(&api, "src/sdk.rs", |text| {
        let text = cut(
            text,
            "    /// Plans a collision-free joint-space path from `start` to `goal`",
            "    /// Inverse kinematics of `frame`",
        )?;
        let text = cut(
            &text,
            "    /// Whether `robot` moving straight in joint space",
            "    /// Whether the straight motion",
        )?;
        let text = cut(
            &text,
            "    /// Sets one point of a planned trajectory",
            "    /// Switches one of this instance's robots to velocity control",
        )?;
        cut(
            &text,
            "    /// What the ground and the obstacles exert on link",
            "    /// Draws (or redraws) the replay viewer's overlay",
        )
    });
    edit_file(&api, "Cargo.toml", |text| {
        Some(text.replacen("version = \"0.1.1\"", "version = \"0.1.0\"", 1))
    });
    let (_, dir) = scaffold_and_build("aaa-older", Some(&api), Profile::Debug);
    let sine = gantry_tests::workspace_plugin("gantry-plugin-sine");
    std::fs::copy(&sine, dir.join(sine.file_name().unwrap())).unwrap();
    for name in ["aaa-older", "gantry-plugin-sine"] {
        let e = entry_for(&dir, name);
        assert_eq!(e["status"], "loaded", "{e}");
    }
    let report = drive(&dir, "aaa-older");
    assert_eq!(controller(&report, "mine")["report"]["steps"], 30);
}
